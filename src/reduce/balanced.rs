//! Square-root balanced realization and balanced truncation.

use super::{tail_sum, ReduceError, Reduced, Reducer};
use crate::linalg::lyapunov_cholesky;
use crate::lti::StateSpace;
use nalgebra::DMatrix;

/// Hankel singular values below `n·eps·σ_1` (times this factor) are treated as zero: the
/// corresponding states are uncontrollable or unobservable to working precision and are
/// removed from the balanced realization (the transfer function changes by at most
/// twice their sum, i.e. by rounding).
const MINIMALITY_FACTOR: f64 = 10.0;

/// Iteration limit of the SVD of `Loᵀ Lc` (nalgebra's implicit QR sweeps).
const SVD_MAX_ITER: usize = 10_000;

/// A balanced realization of the minimal part of a stable system.
#[derive(Debug, Clone, PartialEq)]
pub struct Balanced {
    /// Balanced realization of order `k` (the number of numerically non-zero Hankel
    /// singular values): both Gramians equal `diag(σ_1 … σ_k)`.
    pub sys: StateSpace,
    /// All `n` Hankel singular values, descending (zeros for the removed states).
    pub hsv: Vec<f64>,
    /// Left projection `T_l = Σ^{-1/2} Uᵀ Loᵀ`, `k × n`.
    pub t_left: DMatrix<f64>,
    /// Right projection `T_r = Lc V Σ^{-1/2}`, `n × k`; `T_l T_r = I_k`.
    pub t_right: DMatrix<f64>,
}

/// Square-root balanced realization of a stable system (Tombs & Postlethwaite 1987).
///
/// With Gramian factors `Wc = Lc Lcᵀ`, `Wo = Lo Loᵀ` — here `Lc = Ucᵀ`, `Lo = Uoᵀ` with
/// the triangular Cholesky factors of [`lyapunov_cholesky`] (Hammarling 1982), computed
/// without forming the Gramians so that small Hankel singular values are resolved to
/// `eps`-level accuracy in the factors — and the SVD `Loᵀ Lc = U Σ Vᵀ`, the
/// projections `T_l = Σ_k^{-1/2} U_kᵀ Loᵀ`, `T_r = Lc V_k Σ_k^{-1/2}` give
/// `(T_l A T_r, T_l B, C T_r, D)`, whose controllability and observability Gramians are
/// both `Σ_k`. `k` counts the singular values above `10·n·eps·σ_1`; the others belong
/// to states that are numerically uncontrollable or unobservable and are dropped, so a
/// non-minimal system is handled without forming an ill-conditioned full transformation.
///
/// # Errors
/// [`ReduceError::Linalg`] (`Unstable` for an unstable `A`, or a failed Lyapunov
/// solve); [`ReduceError::SvdNoConvergence`].
pub fn balanced_realization(sys: &StateSpace) -> Result<Balanced, ReduceError> {
    let n = sys.nstates();
    let lc = lyapunov_cholesky(&sys.a, &sys.b)?.transpose();
    let lo = lyapunov_cholesky(&sys.a.transpose(), &sys.c.transpose())?.transpose();
    let prod = lo.transpose() * &lc;
    let (u, sv, vt) = if prod.nrows() == 0 || prod.ncols() == 0 {
        (
            DMatrix::zeros(prod.nrows(), 0),
            Vec::new(),
            DMatrix::zeros(0, prod.ncols()),
        )
    } else {
        let svd = nalgebra::linalg::SVD::try_new(prod, true, true, f64::EPSILON, SVD_MAX_ITER)
            .ok_or(ReduceError::SvdNoConvergence("Lo^T Lc"))?;
        let u = svd.u.expect("SVD was asked for U");
        let vt = svd.v_t.expect("SVD was asked for V^T");
        (u, svd.singular_values.iter().copied().collect(), vt)
    };
    let s1 = sv.first().copied().unwrap_or(0.0);
    let cut = MINIMALITY_FACTOR * n as f64 * f64::EPSILON * s1;
    let k = sv.iter().take_while(|&&s| s > cut && s > 0.0).count();
    let mut hsv = sv.clone();
    hsv.resize(n, 0.0);
    let scale = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        k,
        sv.iter().take(k).map(|s| 1.0 / s.sqrt()),
    ));
    let t_left = &scale * u.columns(0, k).transpose() * lo.transpose();
    let t_right = &lc * vt.rows(0, k).transpose() * &scale;
    let bal = StateSpace {
        a: &t_left * &sys.a * &t_right,
        b: &t_left * &sys.b,
        c: &sys.c * &t_right,
        d: sys.d.clone(),
        input_names: sys.input_names.clone(),
        output_names: sys.output_names.clone(),
    };
    Ok(Balanced {
        sys: bal,
        hsv,
        t_left,
        t_right,
    })
}

/// The leading `r` states of a realization.
pub(super) fn truncate(sys: &StateSpace, r: usize) -> StateSpace {
    StateSpace {
        a: sys.a.view((0, 0), (r, r)).into_owned(),
        b: sys.b.rows(0, r).into_owned(),
        c: sys.c.columns(0, r).into_owned(),
        d: sys.d.clone(),
        input_names: sys.input_names.clone(),
        output_names: sys.output_names.clone(),
    }
}

/// Balanced truncation of a stable part already in balanced form: the leading `r_s`
/// states (at most the minimal order), with `(σ_{r_s+1}, 2 Σ_{i>r_s} σ_i)`.
pub(super) fn truncate_balanced(bal: &Balanced, rs: usize) -> (StateSpace, f64, f64) {
    let rs = rs.min(bal.sys.nstates());
    let lower = bal.hsv.get(rs).copied().unwrap_or(0.0);
    let bound = 2.0 * tail_sum(&bal.hsv, rs);
    (truncate(&bal.sys, rs), lower, bound)
}

/// Balanced truncation to total order `r`.
///
/// `G = G_s + G_u` ([`super::stable_antistable_split`]); `G_u` (order `n_u`) is kept
/// and `G_s` is replaced by the leading `r − n_u` states of its balanced realization
/// ([`balanced_realization`]), so that, with `σ_i` the Hankel singular values of `G_s`,
///
/// ```text
///   σ_{r_s+1} ≤ ‖G − G_r‖∞ ≤ 2 Σ_{i>r_s} σ_i,   r_s = r − n_u,
/// ```
///
/// and `G_r` is stable wherever `G_s` is (Pernebo & Silverman 1982) — strictly so when
/// `σ_{r_s} > σ_{r_s+1}`. If `r` is at least the order of `sys`, `sys` is returned
/// unchanged. If `G_s` has fewer than `r_s` numerically non-zero Hankel singular values,
/// its minimal part is returned and `order` says so. For several orders of one system use
/// [`super::Reducer`], which balances once.
///
/// # Errors
/// [`ReduceError::OrderBelowUnstable`] if `r < n_u`; kernel failures as
/// [`balanced_realization`] and [`super::stable_antistable_split`].
///
/// References: Moore (1981); Tombs & Postlethwaite (1987); Zhou, Doyle & Glover (1996),
/// Theorem 7.9.
pub fn balanced_truncation(sys: &StateSpace, r: usize) -> Result<Reduced, ReduceError> {
    Reducer::new(sys)?.balanced_truncation(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{controllability_gramian, observability_gramian};
    use crate::testkit::random_stable as stable_random;

    #[test]
    fn balanced_gramians_are_diagonal_hsv() {
        let sys = stable_random(3, 12, 2, 3);
        let bal = balanced_realization(&sys).unwrap();
        let k = bal.sys.nstates();
        assert_eq!(k, 12);
        let wc = controllability_gramian(&bal.sys.a, &bal.sys.b).unwrap();
        let wo = observability_gramian(&bal.sys.a, &bal.sys.c).unwrap();
        let sigma = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&bal.hsv));
        let tol = 1e-10 * bal.hsv[0];
        assert!((&wc - &sigma).amax() < tol, "{:e}", (&wc - &sigma).amax());
        assert!((&wo - &sigma).amax() < tol);
        let eye = &bal.t_left * &bal.t_right - DMatrix::<f64>::identity(k, k);
        assert!(eye.amax() < 1e-10);
    }

    #[test]
    fn nonminimal_states_are_dropped() {
        // Append an uncontrollable mode: its Hankel singular value is zero.
        let sys = stable_random(4, 6, 1, 1);
        let extra = StateSpace::new(
            DMatrix::from_element(1, 1, -2.0),
            DMatrix::zeros(1, 1),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        let big = sys.parallel(&extra).unwrap();
        let bal = balanced_realization(&big).unwrap();
        assert_eq!(bal.sys.nstates(), 6);
        assert_eq!(bal.hsv.len(), 7);
        assert!(bal.hsv[6] <= 1e-12 * bal.hsv[0]);
    }

    #[test]
    fn graded_hankel_singular_values_from_the_cholesky_factors() {
        // Balanced by construction with Σ = diag(10^0 … 10^−12): a_ij = −b_i b_j /
        // (σ_i + σ_j), c = bᵀ (A Σ + Σ Aᵀ + b bᵀ = 0 entrywise), then taken to the
        // input-normal realization x = Σ^{1/2} x' (Wc = I, Wo = Σ²), where a factor of
        // the computed Wo could not resolve σ_i below ~1e-8.
        let sigma: Vec<f64> = (0..=12).map(|i| 10f64.powi(-i)).collect();
        let n = sigma.len();
        let b = DMatrix::from_fn(n, 1, |i, _| sigma[i].sqrt() * (1.0 + 0.1 * i as f64));
        let a = DMatrix::from_fn(n, n, |i, j| -b[(i, 0)] * b[(j, 0)] / (sigma[i] + sigma[j]));
        let s = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&sigma));
        assert!((&a * &s + &s * a.transpose() + &b * b.transpose()).amax() <= 4.0 * f64::EPSILON);
        let sys = StateSpace::new(a, b.clone(), b.transpose(), DMatrix::zeros(1, 1)).unwrap();
        let root = nalgebra::DVector::from_iterator(n, sigma.iter().map(|s| s.sqrt()));
        let sys = sys.similarity(&DMatrix::from_diagonal(&root)).unwrap();
        let bal = balanced_realization(&sys).unwrap();
        assert_eq!(bal.sys.nstates(), n);
        for (i, (h, s)) in bal.hsv.iter().zip(&sigma).enumerate() {
            assert!((h - s).abs() <= 1e-6 * s, "sigma_{i}: {h:e} vs {s:e}");
        }
        let eye = &bal.t_left * &bal.t_right - DMatrix::<f64>::identity(n, n);
        // ‖T_l‖ ‖T_r‖ grows like sqrt(σ_1/σ_n): rounding in T_l T_r is of that order.
        let tol = n as f64 * f64::EPSILON * (sigma[0] / sigma[n - 1]).sqrt();
        assert!(eye.amax() < tol, "{:e}", eye.amax());
    }
}
