//! Rational fits of frequency-wise μ scalings: D-scale magnitudes and G-scales.
//!
//! - [`magnitude`]: [`fit_magnitude`], a stable, minimum-phase, biproper `d(s)` with
//!   `|d(jω)|` close to sampled D-scale magnitudes in the weighted log-Chebyshev sense;
//! - [`g_scale`]: [`fit_g`], a real-rational `G_h(s)` with `G_h(jω) ≈ j g(ω)` for the
//!   G-scales of real blocks (para-skew or stable form, [`GMethod`]);
//! - [`spectral`]: the spectral factors `G_s` with `G_s~ G_s = (1 + G_h~ G_h)⁻¹`
//!   ([`g_spectral_factor`]) and the Hurwitz factor of an even polynomial
//!   ([`even_spectral_factor`]).
//!
//! Polynomials are in descending coefficients throughout ([`crate::lti::poly`]).
//!
//! References: C. K. Sanathanan & J. Koerner, "Transfer function synthesis as a ratio of
//! two complex polynomials", IEEE TAC 8(1), 1963; C. L. Lawson, *Contributions to the
//! theory of linear least maximum approximation*, PhD thesis, UCLA, 1961; G. J. Balas,
//! J. C. Doyle, K. Glover, A. Packard & R. Smith, *μ-Analysis and Synthesis Toolbox*,
//! MUSYN/MathWorks, 1991; P. M. Young, Int. J. Control 65(3), 1996; G. T. Wilson,
//! "Factorization of the covariance generating function of a pure moving average
//! process", SIAM J. Numer. Anal. 6(1), 1969 (Newton refinement of spectral factors).

pub mod g_scale;
pub mod magnitude;
pub mod spectral;

pub use crate::lti::poly::{is_hurwitz, poly_from_roots, poly_roots, PolyError};
pub use g_scale::{fit_g, g_states, is_para_skew, GFit, GFitOptions, GMethod};
pub use magnitude::{fit_magnitude, MagnitudeFit};
pub use spectral::{even_spectral_factor, g_spectral_factor};

use crate::lti::TransferFunction;
use nalgebra::{DMatrix, DVector};

/// Default highest order tried by [`fit_magnitude`] and [`fit_g`].
pub const DEFAULT_MAX_ORDER: usize = 4;
/// Default tolerance of the weighted log10 error of a D fit (factor ≈ 1.12).
pub const DEFAULT_LOG_TOL: f64 = 0.05;
/// Default tolerance of the relative G fit error `|G_h − jg| / √(1 + g²)`.
pub const DEFAULT_G_TOL: f64 = 0.05;
/// Default relative improvement below which a higher order is not worth its states.
pub const DEFAULT_REL_IMPROVEMENT: f64 = 0.2;
/// Highest order accepted in the options (the fits are meant for low orders).
pub const MAX_SUPPORTED_ORDER: usize = 10;

/// Sanathanan–Koerner iterations of a linear start (the iteration typically settles in a
/// handful; later Lawson rounds restart from the previous denominator with fewer).
const SK_ITERATIONS: usize = 25;
/// Levenberg–Marquardt iterations per start.
const LM_ITERATIONS: usize = 80;
/// Lawson reweighting rounds toward the weighted minimax fit.
const LAWSON_ROUNDS: usize = 12;
/// Bound on the log-parameters of a section (normalised frequency e^±25).
const LOG_PARAM_BOUND: f64 = 25.0;
/// Smallest damping ratio of a fitted pole or zero pair (D- and G-scales).
pub const MIN_DAMPING: f64 = 0.05;
/// Corner frequencies of a fit stay within this factor of the data's frequency range
/// (1: inside it — there are no data to justify corners outside).
pub const CORNER_SPAN: f64 = 1.0;

/// Floor of a magnitude that divides a residual or a weight (any positive number far below
/// the magnitudes that occur; it only keeps an exact zero from producing ∞ or NaN).
const DIVISION_FLOOR: f64 = 1e-300;
/// A root whose imaginary part is below this fraction of its modulus is taken as real:
/// companion-matrix eigenvalues of a real root carry an `O(eps·‖p‖)` imaginary part.
const REAL_ROOT_RTOL: f64 = 1e-12;
/// A root on or right of the imaginary axis is moved to the real part `−this·|z|`: just
/// stable, for the following optimisation to place.
const NUDGE_INTO_LHP: f64 = 1e-6;
/// Roots are kept at least this fraction of the lowest data frequency from the origin (a
/// corner three decades below the data has no effect on the fit).
const SMALL_CORNER_FRACTION: f64 = 1e-3;
/// A new iterate replaces the best one only if its error is smaller by more than this
/// relative amount (smaller gains are rounding-level wobble of the minimax iteration).
const SIGNIFICANT_IMPROVEMENT: f64 = 1e-3;
/// Floor of the Lawson weights relative to their mean (no point is dropped for good).
const LAWSON_WEIGHT_FLOOR: f64 = 1e-6;
/// A fit meets the tolerance if its error is at most `tol·(1 + this)`: the error is
/// recomputed from the transfer function's coefficients, which shifts it by rounding.
const TOL_ROUNDING_SLACK: f64 = 1e-9;
/// Singular values below this fraction of the largest are dropped in the equilibrated least
/// squares (about `500 eps`: after equilibration, smaller ones are numerical rank loss).
const LSTSQ_RCOND: f64 = 1e-13;

/// Invalid input or a numerical failure in a fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// No data point (or no point with positive weight).
    #[error("no frequency point with positive weight to fit")]
    NoData,
    /// Input slices have different lengths.
    #[error("length mismatch: {what} has {found} entries, omega has {expected}")]
    Length {
        /// Which slice.
        what: &'static str,
        /// Entries expected.
        expected: usize,
        /// Entries found.
        found: usize,
    },
    /// A frequency is not positive and finite.
    #[error("omega[{index}] = {value} must be positive and finite")]
    BadFrequency {
        /// Index of the point.
        index: usize,
        /// Value found.
        value: f64,
    },
    /// A magnitude is not positive and finite.
    #[error("magnitude[{index}] = {value} must be positive and finite")]
    BadMagnitude {
        /// Index of the point.
        index: usize,
        /// Value found.
        value: f64,
    },
    /// A data value is not finite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// Which slice.
        what: &'static str,
        /// Index of the point.
        index: usize,
        /// Value found.
        value: f64,
    },
    /// A weight is negative or not finite.
    #[error("weight[{index}] = {value} must be finite and non-negative")]
    BadWeight {
        /// Index of the point.
        index: usize,
        /// Value found.
        value: f64,
    },
    /// An option is out of range.
    #[error("invalid fit option: {0}")]
    InvalidOption(String),
    /// A polynomial is identically zero.
    #[error("polynomial is identically zero")]
    ZeroPolynomial,
    /// The eigenvalue iteration for polynomial roots did not converge.
    #[error("polynomial root finding did not converge (degree {degree})")]
    RootsNotConverged {
        /// Degree of the polynomial.
        degree: usize,
    },
    /// The transfer function handed to a factorization is not usable.
    #[error("invalid transfer function: {0}")]
    InvalidTransferFunction(String),
    /// A computed fit failed its own stability or finiteness check (internal failure).
    #[error("numerical failure in fit: {0}")]
    Numerical(String),
}

impl From<PolyError> for FitError {
    fn from(e: PolyError) -> Self {
        match e {
            PolyError::ZeroPolynomial => FitError::ZeroPolynomial,
            PolyError::NonFinite { index, value } => FitError::NonFinite {
                what: "polynomial",
                index,
                value,
            },
            PolyError::RootsNotConverged { degree } => FitError::RootsNotConverged { degree },
        }
    }
}

/// Settings of [`fit_magnitude`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Highest order tried (default [`DEFAULT_MAX_ORDER`]).
    pub max_order: usize,
    /// Accept the lowest order whose weighted max |log10 error| is at most this
    /// (default [`DEFAULT_LOG_TOL`]).
    pub tol: f64,
    /// If no order meets `tol`: take the lowest order whose error is at most
    /// `(1 + rel_improvement)` times the best (default [`DEFAULT_REL_IMPROVEMENT`]).
    pub rel_improvement: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            max_order: DEFAULT_MAX_ORDER,
            tol: DEFAULT_LOG_TOL,
            rel_improvement: DEFAULT_REL_IMPROVEMENT,
        }
    }
}

fn validate_common(max_order: usize, tol: f64, rel: f64) -> Result<(), FitError> {
    if max_order > MAX_SUPPORTED_ORDER {
        return Err(FitError::InvalidOption(format!(
            "max_order = {max_order} exceeds {MAX_SUPPORTED_ORDER}"
        )));
    }
    if !(tol.is_finite() && tol > 0.0) {
        return Err(FitError::InvalidOption(format!(
            "tol = {tol} must be positive"
        )));
    }
    if !(rel.is_finite() && rel >= 0.0) {
        return Err(FitError::InvalidOption(format!(
            "rel_improvement = {rel} must be non-negative"
        )));
    }
    Ok(())
}

impl FitOptions {
    /// Checks the ranges of the settings.
    ///
    /// # Errors
    /// [`FitError::InvalidOption`] for `max_order > MAX_SUPPORTED_ORDER`, a non-positive
    /// `tol` or a negative `rel_improvement`.
    pub fn validate(&self) -> Result<(), FitError> {
        validate_common(self.max_order, self.tol, self.rel_improvement)
    }
}

/// Checked, normalised data: positive-weight points only, frequencies divided by `wc`.
struct Data {
    nu: Vec<f64>,
    w: Vec<f64>,
    wc: f64,
}

fn check_data(
    omega: &[f64],
    vals: &[f64],
    what: &'static str,
    positive: bool,
    weight: Option<&[f64]>,
) -> Result<(Data, Vec<usize>), FitError> {
    let n = omega.len();
    if vals.len() != n {
        return Err(FitError::Length {
            what,
            expected: n,
            found: vals.len(),
        });
    }
    if let Some(w) = weight {
        if w.len() != n {
            return Err(FitError::Length {
                what: "weight",
                expected: n,
                found: w.len(),
            });
        }
    }
    for (index, &value) in omega.iter().enumerate() {
        if !(value.is_finite() && value > 0.0) {
            return Err(FitError::BadFrequency { index, value });
        }
    }
    for (index, &value) in vals.iter().enumerate() {
        if positive && !(value.is_finite() && value > 0.0) {
            return Err(FitError::BadMagnitude { index, value });
        }
        if !value.is_finite() {
            return Err(FitError::NonFinite { what, index, value });
        }
    }
    let raw: Vec<f64> = match weight {
        Some(w) => {
            for (index, &value) in w.iter().enumerate() {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(FitError::BadWeight { index, value });
                }
            }
            w.to_vec()
        }
        None => vec![1.0; n],
    };
    let wmax = raw.iter().copied().fold(0.0, f64::max);
    if wmax <= 0.0 {
        return Err(FitError::NoData);
    }
    let keep: Vec<usize> = (0..n).filter(|&i| raw[i] > 0.0).collect();
    let lo = keep.iter().map(|&i| omega[i]).fold(f64::INFINITY, f64::min);
    let hi = keep.iter().map(|&i| omega[i]).fold(0.0, f64::max);
    let wc = (lo * hi).sqrt();
    let data = Data {
        nu: keep.iter().map(|&i| omega[i] / wc).collect(),
        w: keep.iter().map(|&i| raw[i] / wmax).collect(),
        wc,
    };
    Ok((data, keep))
}

/// The order a fit returns, from the errors `errs[k]` of the fits of order `k`: the lowest
/// order with `errs[k] ≤ tol` (and `true`, the tolerance is met), else the lowest order
/// within the factor `1 + rel_improvement` of the smallest error (and `false`).
fn select_order(errs: &[f64], tol: f64, rel_improvement: f64) -> (usize, bool) {
    let best_err = errs.iter().copied().fold(f64::INFINITY, f64::min);
    match errs.iter().position(|&e| e <= tol) {
        Some(k) => (k, true),
        None => (
            errs.iter()
                .position(|&e| e <= best_err * (1.0 + rel_improvement))
                .expect("the best order satisfies its own bound"),
            false,
        ),
    }
}

/// Least squares `min ‖A z − b‖` with column equilibration and a truncated SVD.
fn scaled_lstsq(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
    if !(a.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite())) {
        return None;
    }
    let nc = a.ncols();
    let scales: Vec<f64> = (0..nc)
        .map(|j| {
            let c = a.column(j).norm();
            if c > 0.0 && c.is_finite() {
                1.0 / c
            } else {
                1.0
            }
        })
        .collect();
    let mut a2 = a.clone();
    for (j, s) in scales.iter().enumerate() {
        a2.column_mut(j).scale_mut(*s);
    }
    let svd = a2.try_svd(true, true, f64::EPSILON, 1000 * (nc + 1))?;
    let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let z = svd.solve(b, LSTSQ_RCOND * smax).ok()?;
    let out = DVector::from_fn(nc, |j, _| z[j] * scales[j]);
    if out.iter().all(|v| v.is_finite()) {
        Some(out)
    } else {
        None
    }
}
