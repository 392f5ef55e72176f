//! Additive stable/antistable decomposition.

use super::ReduceError;
use crate::linalg::{ordered_schur_stable, sylvester};
use crate::lti::StateSpace;
use nalgebra::DMatrix;

/// `G = G_s + G_u` from [`stable_antistable_split`].
#[derive(Debug, Clone, PartialEq)]
pub struct StableSplit {
    /// Stable part (every pole with `Re λ` below the margin); carries the whole `D`.
    pub stable: StateSpace,
    /// Antistable part (the other poles), strictly proper.
    pub unstable: StateSpace,
}

/// Splits `G(s) = C (sI − A)⁻¹ B + D` into `G_s + G_u` with `G_s` stable and `G_u`
/// antistable, `G_u(∞) = 0`.
///
/// An eigenvalue counts as stable when `Re λ < −margin · max(1, ‖A‖_F)` (a margin relative
/// to the size of `A`; callers pass
/// [`DEFAULT_STABILITY_MARGIN`](crate::lti::DEFAULT_STABILITY_MARGIN) unless they need another).
/// Eigenvalues on or within this distance of the imaginary axis go to the antistable part
/// and are never reduced (their Gramians would be unbounded).
///
/// # Method
/// Ordered real Schur form `A = Q [[T11, T12], [0, T22]] Qᵀ` with the stable eigenvalues
/// in `T11`, then the Sylvester equation `T11 X − X T22 = −T12`, so that
/// `W = [[I, X], [0, I]]` block-diagonalizes: `W⁻¹ Qᵀ A Q W = diag(T11, T22)`. The
/// state `x = Q W x̃` gives `G_s = (T11, B̃1, C̃1, D)`, `G_u = (T22, B̃2, C̃2, 0)` with
/// `B̃ = W⁻¹ Qᵀ B`, `C̃ = C Q W`. (Safonov, Jonckheere, Verma & Limebeer, "Synthesis of
/// positive real multivariable feedback systems", Int. J. Control 45(3), 1987; Zhou,
/// Doyle & Glover 1996, §3.3.)
///
/// # Errors
/// [`ReduceError::Linalg`] if the Schur form, its reordering or the Sylvester equation
/// fails (the latter when stable and antistable eigenvalues nearly mirror each other).
pub fn stable_antistable_split(sys: &StateSpace, margin: f64) -> Result<StableSplit, ReduceError> {
    let n = sys.nstates();
    let (m, p) = (sys.ninputs(), sys.noutputs());
    let tol = margin * sys.a.norm().max(1.0);
    let (schur, k) = ordered_schur_stable(&sys.a, tol)?;
    let q = &schur.q;
    let t = &schur.t;
    let nu = n - k;
    let t11 = t.view((0, 0), (k, k)).into_owned();
    let t12 = t.view((0, k), (k, nu)).into_owned();
    let t22 = t.view((k, k), (nu, nu)).into_owned();
    let x = if k == 0 || nu == 0 {
        DMatrix::zeros(k, nu)
    } else {
        sylvester(&t11, &(-&t22), &(-&t12))?
    };
    let qb = q.transpose() * &sys.b;
    let cq = &sys.c * q;
    // W⁻¹ = [[I, −X], [0, I]]:  B̃1 = (QᵀB)_1 − X (QᵀB)_2,  B̃2 = (QᵀB)_2.
    let b1 = qb.rows(0, k) - &x * qb.rows(k, nu);
    let b2 = qb.rows(k, nu).into_owned();
    // C̃ = C Q W:  C̃1 = (CQ)_1,  C̃2 = (CQ)_1 X + (CQ)_2.
    let c1 = cq.columns(0, k).into_owned();
    let c2 = cq.columns(0, k) * &x + cq.columns(k, nu);
    let stable = StateSpace {
        a: t11,
        b: b1,
        c: c1,
        d: sys.d.clone(),
        input_names: sys.input_names.clone(),
        output_names: sys.output_names.clone(),
    };
    let unstable = StateSpace {
        a: t22,
        b: b2,
        c: c2,
        d: DMatrix::zeros(p, m),
        input_names: sys.input_names.clone(),
        output_names: sys.output_names.clone(),
    };
    Ok(StableSplit { stable, unstable })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::DEFAULT_STABILITY_MARGIN;
    use crate::rng::SplitMix64;

    #[test]
    fn split_sums_back_to_the_system() {
        let mut r = SplitMix64::new(5);
        let n = 9;
        let a = DMatrix::from_fn(n, n, |_, _| r.normal());
        let b = DMatrix::from_fn(n, 2, |_, _| r.normal());
        let c = DMatrix::from_fn(3, n, |_, _| r.normal());
        let d = DMatrix::from_fn(3, 2, |_, _| r.normal());
        let sys = StateSpace::new(a, b, c, d).unwrap();
        let s = stable_antistable_split(&sys, DEFAULT_STABILITY_MARGIN).unwrap();
        let nstable = sys.poles().iter().filter(|l| l.re < 0.0).count();
        assert_eq!(s.stable.nstates(), nstable);
        assert!(s.stable.poles().iter().all(|l| l.re < 0.0));
        assert!(s.unstable.poles().iter().all(|l| l.re > 0.0));
        let sum = s.stable.parallel(&s.unstable).unwrap();
        for &w in &[0.0, 0.4, 3.0, 40.0] {
            let g = sys.freq_response(w).unwrap();
            let h = sum.freq_response(w).unwrap();
            assert!((g - &h).norm() <= 1e-12 * (1.0 + h.norm()), "omega {w}");
        }
    }
}
