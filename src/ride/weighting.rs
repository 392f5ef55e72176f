//! The ISO 2631-1 frequency weighting W_k for vertical whole-body acceleration, as a
//! rational filter with the ISO 8041 parameters.
//!
//! ```text
//!   W_k(s) = H_h(s) H_l(s) H_t(s) H_s(s),
//!   H_h = s² / (s² + ω₁ s/Q₁ + ω₁²)                          band-limiting high pass,
//!   H_l = ω₂² / (s² + ω₂ s/Q₂ + ω₂²)                          band-limiting low pass,
//!   H_t = (1 + s/ω₃) / (1 + s/(Q₄ ω₄) + s²/ω₄²)               acceleration–velocity transition,
//!   H_s = (ω₅/ω₆)² (1 + s/(Q₅ ω₅) + s²/ω₅²) / (1 + s/(Q₆ ω₆) + s²/ω₆²)   upward step,
//! ```
//!
//! (so `H_s = (s² + ω₅ s/Q₅ + ω₅²)/(s² + ω₆ s/Q₆ + ω₆²)`, gain `(f₅/f₆)² ≈ 0.50` below the
//! step and 1 above it).
//!
//! `ωᵢ = 2π fᵢ`, f₁ = 0.4 Hz, f₂ = 100 Hz, Q₁ = Q₂ = 1/√2, f₃ = f₄ = 12.5 Hz, Q₄ = 0.63,
//! f₅ = 2.37 Hz, Q₅ = 0.91, f₆ = 3.35 Hz, Q₆ = 0.91 (ISO 2631-1:1997 Annex A, Table A.1;
//! ISO 8041:2005 Table A.1). The filter has 8 states; it is realized as the series of its
//! four second-order sections, each in companion form, which keeps the realization well
//! conditioned (a single degree-8 companion form spans coefficients of 10¹⁸).
//!
//! No weighting is applied to the pitch acceleration: ISO 2631-1's rotational weighting
//! W_e is not implemented, so pitch is reported unweighted.

use crate::lti::{LtiError, StateSpace, TransferFunction};
use num_complex::Complex64;
use std::f64::consts::{FRAC_1_SQRT_2, PI};

/// Band-limiting high-pass corner f₁, Hz.
pub const F1: f64 = 0.4;
/// Band-limiting low-pass corner f₂, Hz.
pub const F2: f64 = 100.0;
/// Quality factor of both band-limiting sections, Q₁ = Q₂.
pub const Q12: f64 = FRAC_1_SQRT_2;
/// Transition numerator corner f₃, Hz.
pub const F3: f64 = 12.5;
/// Transition denominator corner f₄, Hz.
pub const F4: f64 = 12.5;
/// Transition quality factor Q₄.
pub const Q4: f64 = 0.63;
/// Upward-step numerator corner f₅, Hz.
pub const F5: f64 = 2.37;
/// Upward-step numerator quality factor Q₅.
pub const Q5: f64 = 0.91;
/// Upward-step denominator corner f₆, Hz.
pub const F6: f64 = 3.35;
/// Upward-step denominator quality factor Q₆.
pub const Q6: f64 = 0.91;

/// The four sections `(num, den)` in descending powers of `s`.
fn sections() -> [(Vec<f64>, Vec<f64>); 4] {
    let w = |f: f64| 2.0 * PI * f;
    let (w1, w2, w3, w4, w5, w6) = (w(F1), w(F2), w(F3), w(F4), w(F5), w(F6));
    [
        (vec![1.0, 0.0, 0.0], vec![1.0, w1 / Q12, w1 * w1]),
        (vec![w2 * w2], vec![1.0, w2 / Q12, w2 * w2]),
        (vec![w4 * w4 / w3, w4 * w4], vec![1.0, w4 / Q4, w4 * w4]),
        (vec![1.0, w5 / Q5, w5 * w5], vec![1.0, w6 / Q6, w6 * w6]),
    ]
}

/// W_k as an 8-state system with input `heave_acc` and output `heave_acc_wk` (both m/s²).
///
/// # Errors
/// Never in practice (the sections are proper with finite coefficients); the
/// [`LtiError`] of a failed realization is passed on.
pub fn wk() -> Result<StateSpace, LtiError> {
    let mut sys: Option<StateSpace> = None;
    for (num, den) in sections() {
        let g = TransferFunction::new(&num, &den)?.to_state_space();
        sys = Some(match sys {
            None => g,
            Some(s) => s.series(&g)?,
        });
    }
    let sys = sys.unwrap_or_else(|| StateSpace::gain(nalgebra::DMatrix::identity(1, 1)));
    sys.named(&["heave_acc"], &["heave_acc_wk"])
}

/// `W_k(j 2π f)` evaluated from the factors (for tests and plots).
pub fn wk_response(f: f64) -> Complex64 {
    let s = Complex64::new(0.0, 2.0 * PI * f);
    sections()
        .iter()
        .map(|(num, den)| crate::lti::poly_eval(num, s) / crate::lti::poly_eval(den, s))
        .product()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |W_k| against the tabulated values of ISO 2631-1:1997 Table 3 (also ISO 8041:2005
    /// Table B.2, the exact values of the realizable filter), within 2 %.
    #[test]
    fn magnitude_matches_the_iso_table() {
        let table = [
            (0.5, 0.418),
            (1.0, 0.482),
            (2.0, 0.531),
            (4.0, 0.967),
            (5.0, 1.039),
            (6.3, 1.054),
            (8.0, 1.036),
            (10.0, 0.988),
            (16.0, 0.768),
            (31.5, 0.405),
            (63.0, 0.186),
        ];
        let sys = wk().unwrap();
        assert_eq!(sys.nstates(), 8);
        for (f, want) in table {
            let from_factors = wk_response(f).norm();
            let from_ss = sys.freq_response(2.0 * PI * f).unwrap()[(0, 0)].norm();
            assert!(
                (from_factors / want - 1.0).abs() < 0.02,
                "f = {f} Hz: |W_k| = {from_factors:.4}, ISO {want}"
            );
            assert!((from_ss / from_factors - 1.0).abs() < 1e-10, "f = {f}");
        }
        assert!(sys.is_stable(0.0));
    }
}
