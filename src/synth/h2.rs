//! H2-optimal output feedback (LQG) for the generalized plant.
//!
//! For the plant of [`super::hinf`] (last `n_ctrl` inputs `u`, last `n_meas` outputs `y`,
//! `u = K y`) with `D11 = 0`, the stabilizing `K` minimizing `‖F_l(P, K)‖₂` is, after the
//! normalization `D12 = [0; I]`, `D21 = [0 I]` (orthogonal rotations of `z`, `w` and
//! rescalings of `u`, `y`, which change neither the norm nor the set of controllers),
//!
//! ```text
//!   X2 = Ric[A − B2 D12ᵀ C1, B2 B2ᵀ, C1ᵀ (I − D12 D12ᵀ) C1],   F2 = −(B2ᵀ X2 + D12ᵀ C1),
//!   Y2 = Ric[Aᵀ − C2ᵀ D21 B1ᵀ, C2ᵀ C2, B1 (I − D21ᵀ D21) B1ᵀ], L2 = −(Y2 C2ᵀ + B1 D21ᵀ),
//!   K  = (A + B2 F2 + L2 C2, −L2, F2, 0),
//! ```
//!
//! with optimal cost `‖F_l(P, K)‖₂² = trace(B1ᵀ X2 B1) + trace(F2 Y2 F2ᵀ)` (Zhou, Doyle &
//! Glover 1996, Thm. 14.7; Doyle, Glover, Khargonekar & Francis 1989). `D22 ≠ 0` is
//! handled as in H∞ synthesis (`K = (I + K0 D22)⁻¹ K0`). The assumptions (stabilizability,
//! detectability, rank of `D12`/`D21`, no jω-axis zeros of `P12`/`P21`) are checked with
//! the same named errors as [`super::hinf::hinfsyn`]. The result is verified: the closed
//! loop must be stable, and its H2 norm from the closed-loop Gramian must agree with the
//! Riccati formula to 10⁻⁶ plus the formula's error bound from the Riccati solutions'
//! forward errors ([`formula_error`]).
//!
//! The Gramian is computed on the state-balanced closed loop
//! ([`StateSpace::balance_states`], an exact powers-of-two diagonal similarity, so the
//! same transfer function). Weights of higher order realized in companion form (e.g. a
//! comfort weight notched at the tyre hop, denominator coefficients up to 10⁷) give a
//! plant, and an optimal controller, whose state matrices span ten decades; the Lyapunov
//! solution of such a closed loop loses about `eps·κ` of relative accuracy in the
//! unbalanced coordinates (measured: controllability and observability Gramians of the
//! same closed loop disagreeing by 3·10⁻³, against 10⁻¹⁰ once balanced), which failed
//! the verification of a controller that was in fact optimal.
//!
//! References: J. C. Doyle, K. Glover, P. P. Khargonekar & B. A. Francis, "State-space
//! solutions to standard H2 and H∞ control problems", IEEE TAC 34(8), 1989; K. Zhou,
//! J. C. Doyle & K. Glover, *Robust and Optimal Control*, 1996, ch. 14.

use super::hinf::{denormalize, h2_riccatis, normalize_rechecked, HinfError};
use crate::linalg::{CareOptions, CareSolution};
use crate::lti::norm::{h2_norm, NormError};
use crate::lti::StateSpace;
use nalgebra::DMatrix;

/// Relative agreement required between the Gramian and Riccati values of the H2 norm.
const H2_AGREEMENT_TOL: f64 = 1e-6;

/// Errors of H2 synthesis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum H2Error {
    /// A plant assumption fails (the same named errors as H∞ synthesis).
    #[error(transparent)]
    Plant(#[from] HinfError),
    /// `D11 ≠ 0`: the closed-loop H2 norm is infinite for every strictly proper controller.
    #[error("D11 is nonzero (max |d11| = {max_abs:.3e}): the closed-loop H2 norm is infinite; remove the direct feedthrough from w to z")]
    NonzeroD11 {
        /// Largest `|D11_ij|`.
        max_abs: f64,
    },
    /// The closed loop failed verification.
    #[error("H2 controller verification failed: {0}")]
    Verification(String),
    /// A norm computation failed.
    #[error("norm computation failure: {0}")]
    Norm(#[from] NormError),
}

/// Bound on the error of the Riccati formula `sqrt(trace(B1ᵀ X2 B1) + trace(F2 Y2 F2ᵀ))`
/// caused by errors `‖δX2‖_F ≤ e_x`, `‖δY2‖_F ≤ e_y` of the Riccati solutions (their
/// forward error estimates, [`CareSolution::forward_error`]). With `δF2 = −B2ᵀ δX2` and
/// `|trace(P Q Rᵀ)| ≤ ‖P‖_F ‖Q‖_F ‖R‖_F`, the squared formula moves by at most
///
/// ```text
///   ‖B1‖² e_x + 2 ‖δF2‖ ‖Y2‖ ‖F2‖ + ‖δF2‖² ‖Y2‖ + (‖F2‖ + ‖δF2‖)² e_y,   ‖δF2‖ ≤ ‖B2‖ e_x,
/// ```
///
/// and `|√a − √b| ≤ √|a − b|` bounds the formula itself. A Riccati solution of norm
/// 2.7·10²³ (a ride config with 6th-order comfort weights; relative forward error
/// 4·10⁻¹⁴) makes this bound far larger than the formula, so the agreement check then
/// certifies nothing beyond the closed loop's stability and its Gramian norm, rather than
/// rejecting an optimal controller whose two values agree to 3·10⁻⁶.
fn formula_error(
    b1: &DMatrix<f64>,
    b2: &DMatrix<f64>,
    f2: &DMatrix<f64>,
    y2: &DMatrix<f64>,
    e_x: f64,
    e_y: f64,
) -> f64 {
    let (nb1, nf2, ny) = (b1.norm(), f2.norm(), y2.norm());
    let df2 = b2.norm() * e_x;
    let squared =
        nb1 * nb1 * e_x + 2.0 * df2 * ny * nf2 + df2 * df2 * ny + (nf2 + df2).powi(2) * e_y;
    if squared.is_nan() {
        f64::INFINITY
    } else {
        squared.sqrt()
    }
}

/// H2-optimal (LQG) controller with its certificates.
#[derive(Debug, Clone)]
pub struct H2Solution {
    /// Controller `K` (inputs `y`, outputs `u`), `u = K y`.
    pub controller: StateSpace,
    /// `‖F_l(P, K)‖₂` from the closed-loop controllability Gramian.
    pub h2_norm: f64,
    /// The optimal cost from the Riccati formula, `sqrt(trace(B1ᵀX2B1) + trace(F2Y2F2ᵀ))`.
    pub h2_norm_formula: f64,
    /// Spectral abscissa of the closed loop (negative).
    pub closed_loop_abscissa: f64,
    /// Relative residual of the control Riccati equation.
    pub x_residual: f64,
    /// Relative residual of the filter Riccati equation.
    pub y_residual: f64,
}

/// H2-optimal output-feedback controller.
///
/// # Errors
/// [`H2Error::Plant`] with the named assumption errors of [`super::hinf::hinfsyn`];
/// [`H2Error::NonzeroD11`]; [`H2Error::Verification`] if the closed loop is unstable or
/// its H2 norm disagrees with the Riccati value.
pub fn h2syn(plant: &StateSpace, n_meas: usize, n_ctrl: usize) -> Result<H2Solution, H2Error> {
    let (_, np) = normalize_rechecked(plant, n_meas, n_ctrl)?;
    let max_abs = np.d11.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if max_abs > 0.0 {
        return Err(H2Error::NonzeroD11 { max_abs });
    }
    let (x2, y2): (CareSolution, CareSolution) = h2_riccatis(&np, &CareOptions::default())?;
    let f2 = -(np.b2.transpose() * &x2.x + np.d12.transpose() * &np.c1);
    let l2 = -(&y2.x * np.c2.transpose() + &np.b1 * np.d21.transpose());
    let ak = &np.a + &np.b2 * &f2 + &l2 * &np.c2;
    let formula = ((np.b1.transpose() * &x2.x * &np.b1).trace()
        + (&f2 * &y2.x * f2.transpose()).trace())
    .max(0.0)
    .sqrt();
    let formula_err = formula_error(
        &np.b1,
        &np.b2,
        &f2,
        &y2.x,
        x2.forward_error,
        y2.forward_error,
    );
    let k = denormalize(&np, ak, -l2, f2, DMatrix::zeros(np.m2, np.p2))?;
    let k = k
        .named(
            &plant.output_names[plant.noutputs() - n_meas..],
            &plant.input_names[plant.ninputs() - n_ctrl..],
        )
        .map_err(HinfError::from)?;
    let cl = plant.lft_lower(&k).map_err(HinfError::from)?;
    let abscissa = cl.spectral_abscissa();
    if !abscissa.is_finite() || !cl.a.iter().all(|v| v.is_finite()) {
        return Err(H2Error::Verification(format!(
            "numerical breakdown: the closed loop has non-finite entries or eigenvalues \
             (spectral abscissa {abscissa:.3e}); the plant is too badly scaled for the H2 \
             Riccati solutions"
        )));
    }
    if abscissa >= 0.0 {
        return Err(H2Error::Verification(format!(
            "closed loop unstable (spectral abscissa {abscissa:.3e})"
        )));
    }
    let norm = h2_norm(&cl.balance_states())?;
    let allowed = H2_AGREEMENT_TOL * formula.max(f64::MIN_POSITIVE) + formula_err;
    if (norm - formula).abs() > allowed {
        return Err(H2Error::Verification(format!(
            "closed-loop H2 norm {norm:.9e} disagrees with the Riccati value {formula:.9e}"
        )));
    }
    Ok(H2Solution {
        controller: k,
        h2_norm: norm,
        h2_norm_formula: formula,
        closed_loop_abscissa: abscissa,
        x_residual: x2.residual,
        y_residual: y2.residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::synth::hinf::normalize;

    /// A random plant with `(m1, m2, p1, p2) = (3, 2, 3, 2)` and `D11 = 0`.
    fn random_plant(seed: u64, n: usize, d22: bool) -> StateSpace {
        crate::testkit::random_plant(seed, n, (3, 2, 3, 2), false, d22)
    }

    #[test]
    fn formula_error_bounds_the_effect_of_riccati_errors() {
        // Perturbing X2 and Y2 by symmetric matrices of Frobenius norms e_x, e_y (F2 moves
        // with X2) changes the formula by at most the bound.
        let plant = random_plant(11, 6, false);
        let np = normalize(&plant, 2, 2).unwrap();
        let (x2, y2) = h2_riccatis(&np, &CareOptions::default()).unwrap();
        let formula = |x: &DMatrix<f64>, y: &DMatrix<f64>| {
            let f2 = -(np.b2.transpose() * x + np.d12.transpose() * &np.c1);
            ((np.b1.transpose() * x * &np.b1).trace() + (&f2 * y * f2.transpose()).trace())
                .max(0.0)
                .sqrt()
        };
        let f2 = -(np.b2.transpose() * &x2.x + np.d12.transpose() * &np.c1);
        let base = formula(&x2.x, &y2.x);
        let mut rng = SplitMix64::new(5);
        let n = x2.x.nrows();
        for scale in [1e-8, 1e-4, 1e-1] {
            let sym = |rng: &mut SplitMix64| {
                let m = crate::testkit::normal_matrix(rng, n, n);
                let m = &m + m.transpose();
                &m / m.norm()
            };
            let (dx, dy) = (sym(&mut rng) * scale, sym(&mut rng) * scale);
            let moved = (formula(&(&x2.x + &dx), &(&y2.x + &dy)) - base).abs();
            let bound = formula_error(&np.b1, &np.b2, &f2, &y2.x, scale, scale);
            assert!(
                moved <= bound,
                "scale {scale}: moved {moved:e}, bound {bound:e}"
            );
            assert!(bound.is_finite() && bound > 0.0);
        }
    }

    #[test]
    fn scalar_lqg_closed_form() {
        // ẋ = x + w1 + u, z = [x; u], y = x + w2: X2 = Y2 = 1 + √2, F2 = −X2, and the
        // optimal cost is trace(B1ᵀ X2 B1) + F2 Y2 F2ᵀ = X2 + X2³.
        let m = |r: usize, c: usize, v: &[f64]| DMatrix::from_row_slice(r, c, v);
        let plant = StateSpace::new(
            m(1, 1, &[1.0]),
            m(1, 3, &[1.0, 0.0, 1.0]),
            m(3, 1, &[1.0, 0.0, 1.0]),
            m(3, 3, &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0]),
        )
        .unwrap();
        let sol = h2syn(&plant, 1, 1).unwrap();
        let x = 1.0 + 2f64.sqrt();
        let exact = (x + x * x * x).sqrt();
        assert!(
            (sol.h2_norm - exact).abs() <= 1e-12 * exact,
            "{} vs {exact}",
            sol.h2_norm
        );
    }

    #[test]
    fn random_plants_optimal_and_verified() {
        for seed in 0..5u64 {
            let plant = random_plant(seed, 4 + 2 * seed as usize, seed % 2 == 1);
            let sol = h2syn(&plant, 2, 2).unwrap();
            assert!((sol.h2_norm - sol.h2_norm_formula).abs() <= 1e-9 * sol.h2_norm);
            assert!(sol.x_residual <= 1e-12 && sol.y_residual <= 1e-12);
            // Optimality: stabilizing perturbations of the controller cannot do better.
            let mut rng = SplitMix64::new(1000 + seed);
            for _ in 0..5 {
                let mut k = sol.controller.clone();
                k.c += DMatrix::from_fn(k.c.nrows(), k.c.ncols(), |_, _| 1e-3 * rng.normal());
                let cl = plant.lft_lower(&k).unwrap();
                if cl.spectral_abscissa() < 0.0 {
                    assert!(h2_norm(&cl).unwrap() >= sol.h2_norm * (1.0 - 1e-12));
                }
            }
        }
    }

    #[test]
    fn d11_and_assumptions_are_errors() {
        let mut plant = random_plant(9, 5, false);
        plant.d[(0, 0)] = 0.1;
        assert!(matches!(
            h2syn(&plant, 2, 2),
            Err(H2Error::NonzeroD11 { .. })
        ));
        let mut plant = random_plant(9, 5, false);
        plant.d.view_mut((0, 3), (3, 2)).fill(0.0);
        assert!(matches!(
            h2syn(&plant, 2, 2),
            Err(H2Error::Plant(HinfError::D12RankDeficient { .. }))
        ));
    }

    /// A first-order car seen through an eighth-order comfort weight in companion form
    /// (denominator constant 1.95·10¹³, stable poles from −12.8 ± 71.5j to −120): in
    /// these coordinates the stabilizability test's tolerance (relative to ‖A‖) counts every
    /// mode as not asymptotically stable and its rank test finds `[A − λI, B]` deficient;
    /// on the balanced realization the plant is stabilizable and detectable, and the H2
    /// controller is found and verified (closed loop stable, Gramian norm = Riccati value).
    #[test]
    fn companion_form_weight_is_rechecked_balanced() {
        let w = crate::lti::TransferFunction::new(
            &[
                1_152_000.0,
                65_664_000.0,
                1.284_023_808e10,
                4.118_314_752e11,
                2.950_942_003e13,
                3.908_655_821e14,
            ],
            &[
                1.0,
                398.0,
                70_618.44,
                7_878_020.0,
                604_769_008.0,
                3.093_872_736e10,
                1.054_142_669e12,
                1.954_327_91e13,
            ],
        )
        .unwrap()
        .to_state_space();
        let n = w.nstates();
        // A first-order car x₁' = −x₁ + w₁ + u seen through the weight: states [x₁, x_w],
        // x_w' = A_w x_w + B_w x₁; inputs [w₁, w₂, u], outputs [z₁ = C_w x_w + D_w x₁,
        // z₂ = u, y = x₁ + w₂].
        let mut a = DMatrix::zeros(n + 1, n + 1);
        a[(0, 0)] = -1.0;
        a.view_mut((1, 1), (n, n)).copy_from(&w.a);
        a.view_mut((1, 0), (n, 1)).copy_from(&w.b);
        let mut b = DMatrix::zeros(n + 1, 3);
        b[(0, 0)] = 1.0;
        b[(0, 2)] = 1.0;
        let mut c = DMatrix::zeros(3, n + 1);
        c[(0, 0)] = w.d[(0, 0)];
        c.view_mut((0, 1), (1, n)).copy_from(&w.c);
        c[(2, 0)] = 1.0;
        let mut d = DMatrix::zeros(3, 3);
        d[(1, 2)] = 1.0;
        d[(2, 1)] = 1.0;
        let plant = StateSpace::new(a, b, c, d).unwrap();
        assert!(matches!(
            normalize(&plant, 1, 1),
            Err(HinfError::NotStabilizable { .. } | HinfError::NotDetectable { .. })
        ));
        let sol = h2syn(&plant, 1, 1).unwrap();
        assert!(
            (sol.h2_norm - sol.h2_norm_formula).abs() <= 1e-6 * sol.h2_norm_formula,
            "{} vs {}",
            sol.h2_norm,
            sol.h2_norm_formula
        );
        assert!(
            plant
                .lft_lower(&sol.controller)
                .unwrap()
                .spectral_abscissa()
                < 0.0
        );
    }
}
