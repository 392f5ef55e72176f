//! Optimal Hankel-norm approximation (Glover 1984).

use super::balanced::{balanced_realization, truncate, truncate_balanced, Balanced};
use super::split::stable_antistable_split;
use super::{tail_sum, ReduceError, Reduced, Reducer};
use crate::lti::{StateSpace, DEFAULT_STABILITY_MARGIN};
use nalgebra::DMatrix;

/// Singular values of `C2ᵀ` below this fraction of the largest are treated as zero in its
/// pseudo-inverse (the all-pass extension's `C2ᵀ` is rank deficient when σ_{r+1} is
/// repeated; the remaining ones are rounding).
const PINV_RCOND: f64 = 1e-10;

/// Hankel singular values within this fraction of `σ_1` of each other are treated as one
/// multiple value (the all-pass construction divides by `σ_i² − σ_{r+1}²`).
const MULTIPLICITY_TOL: f64 = 1e-8;

/// Hankel singular values at or below this fraction of `σ_1` are removed by truncation
/// before the all-pass construction (see [`hankel_norm_approx`]).
const HSV_RESOLUTION: f64 = 1e-8;

/// Iteration limit of the small SVDs.
const SVD_MAX_ITER: usize = 10_000;

/// Glover's all-pass extension `Ĝ` of a balanced `G` for the Hankel singular value
/// block `σ_{r+1} = … = σ_{r+l} = σ`.
///
/// With the states permuted so that `Σ = diag(Σ1, σ I_l)` and `A, B, C` partitioned
/// conformally, `U` (p × m) solving `B2 = −C2ᵀ U` (least-norm, `U = −(C2ᵀ)⁺ B2`) and
/// `Γ = Σ1² − σ² I`:
///
/// ```text
///   Â = Γ⁻¹ (σ² A11ᵀ + Σ1 A11 Σ1 − σ C1ᵀ U B1ᵀ),
///   B̂ = Γ⁻¹ (Σ1 B1 + σ C1ᵀ U),
///   Ĉ = C1 Σ1 + σ U B1ᵀ,
///   D̂ = D − σ U.
/// ```
///
/// Then `(G − Ĝ)/σ` is all-pass (co-isometric or isometric for `p ≠ m`), and `Â` has
/// exactly `r` stable and `k − r − l` antistable eigenvalues (Glover 1984, Thm 6.3;
/// Zhou, Doyle & Glover 1996, Thm 8.1 and §8.3).
fn allpass_extension(
    bal: &StateSpace,
    hsv: &[f64],
    r: usize,
    l: usize,
) -> Result<StateSpace, ReduceError> {
    let k = bal.nstates();
    let sigma = hsv[r];
    let idx1: Vec<usize> = (0..r).chain(r + l..k).collect();
    let idx2: Vec<usize> = (r..r + l).collect();
    let sub = |m: &DMatrix<f64>, rows: &[usize], cols: &[usize]| {
        DMatrix::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
    };
    let all_b: Vec<usize> = (0..bal.ninputs()).collect();
    let all_c: Vec<usize> = (0..bal.noutputs()).collect();
    let a11 = sub(&bal.a, &idx1, &idx1);
    let b1 = sub(&bal.b, &idx1, &all_b);
    let b2 = sub(&bal.b, &idx2, &all_b);
    let c1 = sub(&bal.c, &all_c, &idx1);
    let c2 = sub(&bal.c, &all_c, &idx2);
    let c2t = c2.transpose();
    let svd = nalgebra::linalg::SVD::try_new(c2t, true, true, f64::EPSILON, SVD_MAX_ITER)
        .ok_or(ReduceError::SvdNoConvergence("C2^T"))?;
    let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let pinv = svd
        .pseudo_inverse(smax * PINV_RCOND)
        .map_err(|e| ReduceError::Numerical(format!("pseudo-inverse of C2^T: {e}")))?;
    let u = -(pinv * &b2);
    let s1: Vec<f64> = idx1.iter().map(|&i| hsv[i]).collect();
    let sig1 = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&s1));
    let gamma_inv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        s1.len(),
        s1.iter().map(|s| 1.0 / (s * s - sigma * sigma)),
    ));
    let c1t_u = c1.transpose() * &u;
    let a_hat = &gamma_inv
        * (a11.transpose() * (sigma * sigma) + &sig1 * &a11 * &sig1
            - &c1t_u * b1.transpose() * sigma);
    let b_hat = &gamma_inv * (&sig1 * &b1 + &c1t_u * sigma);
    let c_hat = &c1 * &sig1 + &u * b1.transpose() * sigma;
    let d_hat = &bal.d - &u * sigma;
    Ok(StateSpace {
        a: a_hat,
        b: b_hat,
        c: c_hat,
        d: d_hat,
        input_names: bal.input_names.clone(),
        output_names: bal.output_names.clone(),
    })
}

/// Number of Hankel singular values equal (within tolerance) to `hsv[i]`, and the first
/// index of that group.
fn multiplicity(hsv: &[f64], i: usize) -> (usize, usize) {
    let tol = MULTIPLICITY_TOL * hsv[0];
    let same = |j: usize| (hsv[j] - hsv[i]).abs() <= tol;
    let first = (0..=i).find(|&j| same(j)).unwrap_or(i);
    let count = (first..hsv.len()).take_while(|&j| same(j)).count();
    (first, count)
}

/// A constant `D0` with `‖F − D0‖∞ ≤ Σ_i τ_i + extra` for a stable `F` with Hankel singular
/// values `τ_i`: repeatedly remove the smallest Hankel singular value by the all-pass
/// extension (which then has no antistable part and the remaining `τ`'s as its Hankel
/// singular values) until no state is left (Glover 1984, §9). Values at or below `floor`
/// are removed by truncation instead (they are not resolved well enough for the all-pass
/// formulas); `extra` is twice their sum. Returns `(D0, extra)`.
fn constant_approximant(f: &StateSpace, floor: f64) -> Result<(DMatrix<f64>, f64), ReduceError> {
    let mut h = f.clone();
    let mut extra = 0.0;
    while h.nstates() > 0 {
        let bal = balanced_realization(&h)?;
        let keep = resolved(&bal.hsv, floor).min(bal.sys.nstates());
        extra += 2.0 * tail_sum(&bal.hsv, keep);
        if keep == 0 {
            return Ok((bal.sys.d, extra));
        }
        let work = truncate(&bal.sys, keep);
        let (first, l) = multiplicity(&bal.hsv[..keep], keep - 1);
        h = allpass_extension(&work, &bal.hsv[..keep], first, l)?;
        if h.nstates() > 0 && !h.is_stable(0.0) {
            return Err(ReduceError::Numerical(format!(
                "all-pass extension removing the smallest Hankel singular value is not \
                 stable (spectral abscissa {:.3e})",
                h.spectral_abscissa()
            )));
        }
    }
    Ok((h.d, extra))
}

/// Number of leading Hankel singular values above `floor`.
fn resolved(hsv: &[f64], floor: f64) -> usize {
    hsv.iter().take_while(|&&s| s > floor).count()
}

/// Optimal Hankel-norm approximation of total order `r`, with the constant term chosen
/// for an H∞ bound.
///
/// For the stable part `G_s` (Hankel singular values `σ_i`; the antistable part is kept
/// exactly, `r_s = r − n_u`), `G_r` is stable of order `r_s` and
///
/// ```text
///   ‖G − G_r‖_H = σ_{r_s+1},   σ_{r_s+1} ≤ ‖G − G_r‖∞ ≤ Σ_{i>r_s} σ_i.
/// ```
///
/// # Method
/// Balanced realization of `G_s` ([`super::balanced_realization`]); Glover's all-pass
/// extension `Ĝ` for `σ_{r_s+1}` (formulas in the source), split `Ĝ = G_h + F` into its
/// stable part (order `r_s`) and antistable part `F`; the constant `D0` of the H∞ bound
/// comes from reducing the reflected `F(−s)` to order zero by successive all-pass
/// extensions; `G_r = G_h + D0`. If `σ_{r_s} = σ_{r_s+1}` (within `1e-8·σ_1`) no
/// approximation of order `r_s` with error `σ_{r_s+1}` exists that is not also of lower
/// order, and the order drops to the start of that group of equal values (`order` in the
/// result). The stable-pole count of `Ĝ` is checked against the theory.
///
/// Hankel singular values below `1e-8·σ_1` are not resolved to relative accuracy by the
/// Gramian factors, and the all-pass formulas divide by `σ_i² − σ_{r+1}²`: such states are
/// removed by balanced truncation first, and each removal adds twice its `σ_i` to
/// `error_bound` (so the bound stays rigorous; the optimality holds for the truncated
/// system, within `2 Σ` of those `σ_i` of `G`). If every `σ_i` past `r_s` is below that
/// resolution, the result is the balanced truncation, with its bound `2 Σ_{i>r_s} σ_i`.
///
/// # Errors
/// [`ReduceError::OrderBelowUnstable`]; [`ReduceError::Numerical`] if `Ĝ` does not have
/// exactly `r_s` stable poles; kernel failures.
///
/// For several orders of one system use [`super::Reducer`], which balances once.
///
/// References: Glover (1984), Theorems 6.3 and 9.7; Zhou, Doyle & Glover (1996), ch. 8.
pub fn hankel_norm_approx(sys: &StateSpace, r: usize) -> Result<Reduced, ReduceError> {
    Reducer::new(sys)?.hankel_norm_approx(r)
}

/// The Hankel-norm approximation of order `r_s` of a stable part in balanced form:
/// `(G_r, σ_{r_s+1}, bound)`; see [`hankel_norm_approx`].
pub(super) fn hankel_of_balanced(
    bal: &Balanced,
    rs: usize,
) -> Result<(StateSpace, f64, f64), ReduceError> {
    let k = bal.sys.nstates();
    let floor = HSV_RESOLUTION * bal.hsv.first().copied().unwrap_or(0.0);
    let kres = resolved(&bal.hsv, floor).min(k);
    if rs >= kres {
        return Ok(truncate_balanced(bal, rs));
    }
    let work = truncate(&bal.sys, kres);
    let hsv = &bal.hsv[..kres];
    let (rs, l) = multiplicity(hsv, rs);
    let g_hat = allpass_extension(&work, hsv, rs, l)?;
    let parts = stable_antistable_split(&g_hat, DEFAULT_STABILITY_MARGIN)?;
    if parts.stable.nstates() != rs {
        return Err(ReduceError::Numerical(format!(
            "all-pass extension has {} stable poles, theory says {rs}",
            parts.stable.nstates()
        )));
    }
    let f = &parts.unstable;
    let (d0, extra) = if f.nstates() > 0 {
        let reflected = StateSpace {
            a: -&f.a,
            c: -&f.c,
            ..f.clone()
        };
        constant_approximant(&reflected, floor)?
    } else {
        (DMatrix::zeros(f.noutputs(), f.ninputs()), 0.0)
    };
    let mut gr = parts.stable;
    gr.d += d0;
    let lower = bal.hsv[rs];
    let bound = tail_sum(hsv, rs) + 2.0 * tail_sum(&bal.hsv, kres) + extra;
    Ok((gr, lower, bound))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::random_stable as stable_random;

    fn sigma_max(m: &crate::lti::CMatrix) -> f64 {
        crate::linalg::sigma_max(m).unwrap()
    }

    #[test]
    fn allpass_error_has_flat_singular_value() {
        // Square (2×2) case: G − Ĝ = σ_{r+1} × (an all-pass), so σ̄ is flat at σ_{r+1}.
        let sys = stable_random(8, 10, 2, 2);
        let bal = balanced_realization(&sys).unwrap();
        let r = 3;
        let (r0, l) = multiplicity(&bal.hsv, r);
        assert_eq!((r0, l), (3, 1));
        let g_hat = allpass_extension(&bal.sys, &bal.hsv, r, l).unwrap();
        let neg = StateSpace {
            c: -&g_hat.c,
            d: -&g_hat.d,
            ..g_hat.clone()
        };
        let e = sys.parallel(&neg).unwrap();
        for &w in &[0.0, 0.1, 0.7, 2.0, 9.0, 100.0] {
            let s = sigma_max(&e.freq_response(w).unwrap());
            assert!(
                (s - bal.hsv[r]).abs() <= 1e-9 * bal.hsv[0],
                "omega {w}: {s} vs {}",
                bal.hsv[r]
            );
        }
    }

    #[test]
    fn constant_approximant_meets_its_bound() {
        let f = stable_random(9, 6, 1, 1);
        let hsv = balanced_realization(&f).unwrap().hsv;
        let (d0, extra) = constant_approximant(&f, 0.0).unwrap();
        assert_eq!(extra, 0.0);
        let fd = StateSpace {
            d: &f.d - &d0,
            ..f.clone()
        };
        let bound: f64 = hsv.iter().sum();
        for i in 0..400 {
            let w = 10f64.powf(-3.0 + 6.0 * i as f64 / 399.0);
            let s = sigma_max(&fd.freq_response(w).unwrap());
            assert!(s <= bound * (1.0 + 1e-10), "omega {w}: {s} > {bound}");
        }
    }
}
