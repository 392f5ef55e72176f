//! Cholesky factors of stable Lyapunov solutions (Hammarling), Gramian square roots and
//! Hankel singular values of `(A, B, C)`.
//!
//! [`lyapunov_cholesky`]: `X = Uᵀ U` with `U` upper triangular solving
//! `A X + X Aᵀ + B Bᵀ = 0`, found directly from `B` by Hammarling's method on the real
//! Schur form (1×1 and 2×2 blocks) without forming `X`, so the square roots of the small
//! eigenvalues of `X` — and the small Hankel singular values computed from two such
//! factors ([`hankel_singular_values`], `crate::reduce::balanced_realization`) — keep
//! `eps`-level accuracy relative to `‖U‖` instead of `sqrt(eps)`.
//!
//! [`gramian_factor`] (kept for callers that hold a Gramian matrix) is the symmetric square
//! root from the eigen-decomposition `W = V Λ Vᵀ`: eigenvalues below `n·eps·λ_max` are
//! dropped and `L = V_r Λ_r^{1/2}` (n × r) satisfies `W ≈ L Lᵀ`; it cannot resolve
//! eigenvalues of `W` below `eps·λ_max`, i.e. factor singular values below `sqrt(eps)`.
//!
//! References: S. J. Hammarling, "Numerical solution of the stable, non-negative definite
//! Lyapunov equation", IMA J. Numer. Anal. 2, 1982; K. Zhou, J. C. Doyle & K. Glover,
//! *Robust and Optimal Control*, 1996, §3.8 and ch. 7.

use super::lyap::{block_starts, check_residual, relative_residual, small_sylvester, stable_schur};
use super::LinalgError;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Hammarling's recursion on a triangular Lyapunov equation `T Y + Y Tᴴ + G Gᴴ = 0`
/// (`T` upper triangular with `Re t_kk < 0`, `G` n×m): returns the upper triangular
/// `R` with real non-negative diagonal and `Y = R Rᴴ`.
///
/// Step `k = n−1, …, 0` on the leading `(k+1)×(k+1)` problem `T = [T₁ t; 0 τ]`,
/// `R = [R₁ r; 0 α]`: a Householder reflection from the right (which leaves `G Gᴴ`
/// unchanged) turns the last row of `G` into `(0 … 0 β)`, so `G = [G₁ u; 0 β]`. The
/// trailing equation `2 Re τ α² + |β|² = 0` gives `α = |β| / sqrt(−2 Re τ)`; with
/// `ν = β / α` (`|ν|² = −2 Re τ`) the off-diagonal equation is the triangular system
/// `(T₁ + τ̄ I) r = −(t α + u ν̄)`, and the leading problem keeps the form
/// `T₁ Y₁ + Y₁ T₁ᴴ + G₁' G₁'ᴴ = 0` with `G₁' = [G₁, u − r ν]` (Hammarling 1982, §§4–5).
/// Only reflections, square roots of positive numbers and triangular solves enter `R`:
/// it is found without forming `G Gᴴ` or `Y`.
fn hammarling_triangular(t: &DMatrix<Complex64>, g0: &DMatrix<Complex64>) -> DMatrix<Complex64> {
    let n = t.nrows();
    let m = g0.ncols();
    let zero = Complex64::new(0.0, 0.0);
    let mut g = g0.clone();
    let mut r = DMatrix::<Complex64>::zeros(n, n);
    if m == 0 {
        return r;
    }
    let last = m - 1;
    let mut x = vec![zero; n];
    let mut v = vec![zero; m];
    for k in (0..n).rev() {
        let norm = (0..m).map(|j| g[(k, j)].norm_sqr()).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        if m > 1 {
            // Reflection H = I − 2 v vᴴ / (vᴴ v) with H y = γ e_m for y = (row k of G)ᴴ.
            let ym = g[(k, last)].conj();
            let phase = if ym.norm() > 0.0 {
                ym / ym.norm()
            } else {
                Complex64::new(1.0, 0.0)
            };
            let gamma = -phase * norm;
            for (j, vj) in v.iter_mut().enumerate() {
                *vj = g[(k, j)].conj();
            }
            v[last] -= gamma;
            let vv: f64 = v.iter().map(|c| c.norm_sqr()).sum();
            for i in 0..=k {
                let gv: Complex64 = (0..m).map(|j| g[(i, j)] * v[j]).sum();
                let f = gv * (2.0 / vv);
                for (j, vj) in v.iter().enumerate() {
                    g[(i, j)] -= f * vj.conj();
                }
            }
            for j in 0..last {
                g[(k, j)] = zero;
            }
            g[(k, last)] = gamma.conj();
        }
        let tau = t[(k, k)];
        let alpha = norm / (-2.0 * tau.re).sqrt();
        let nu = g[(k, last)] / alpha;
        r[(k, k)] = Complex64::new(alpha, 0.0);
        for i in 0..k {
            x[i] = -(t[(i, k)] * alpha + g[(i, last)] * nu.conj());
        }
        let shift = tau.conj();
        for i in (0..k).rev() {
            let mut s = x[i];
            for j in i + 1..k {
                s -= t[(i, j)] * x[j];
            }
            x[i] = s / (t[(i, i)] + shift);
        }
        for i in 0..k {
            r[(i, k)] = x[i];
            g[(i, last)] -= x[i] * nu;
        }
    }
    r
}

/// Unit eigenvector `v` of the real 2×2 block `B = [b11 b12; b21 b22]` for its eigenvalue
/// `λ` (non-real). Both columns of `adj(B − λI)` (up to sign), `(b12, λ − b11)` and
/// `(λ − b22, b21)`, are eigenvectors; the longer one is normalised, which avoids the
/// cancellation in the shorter.
fn unit_eigenvector_2x2(
    (b11, b12, b21, b22): (f64, f64, f64, f64),
    lambda: Complex64,
) -> (Complex64, Complex64) {
    let va = (Complex64::new(b12, 0.0), lambda - b11);
    let vb = (lambda - b22, Complex64::new(b21, 0.0));
    let na = (va.0.norm_sqr() + va.1.norm_sqr()).sqrt();
    let nb = (vb.0.norm_sqr() + vb.1.norm_sqr()).sqrt();
    let (v, nv) = if na >= nb { (va, na) } else { (vb, nb) };
    (v.0 / nv, v.1 / nv)
}

/// The 2×2 step of Hammarling's method: for a real 2×2 block `s` with eigenvalues
/// `λ, λ̄` (`Re λ < 0`, `Im λ ≠ 0`) and an upper triangular `β`, the upper triangular `r`
/// with `s r rᵀ + r rᵀ sᵀ + β βᵀ = 0`, together with `m = r⁻¹ s r` and `n = r⁻¹ β`
/// (`m + mᵀ = −n nᵀ`), or `None` if `β = 0` (then `r = 0`) or `r` underflows to
/// singular.
///
/// Method (Hammarling 1982, §6): the unitary `W = [v, w]` built from the unit eigenvector
/// `v` of `s` for `λ` triangularizes the block, `Wᴴ s W = [λ τ; 0 λ̄]`; the complex
/// recursion ([`hammarling_triangular`]) gives `ρ` with `Wᴴ Y W = ρ ρᴴ`; the real factor of
/// `Y = F Fᴴ = [Re F, Im F] [Re F, Im F]ᵀ`, `F = W ρ`, comes from the QR factorization of
/// the reversed rows, and `m`, `n` from triangular solves with the 2×2 `r` (nonsingular:
/// a block with non-real eigenvalues is controllable from any nonzero `β`).
fn block_step_2x2(
    s: &DMatrix<f64>,
    beta: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
    if beta.iter().all(|&x| x == 0.0) {
        return None;
    }
    let (b11, b12, b21, b22) = (s[(0, 0)], s[(0, 1)], s[(1, 0)], s[(1, 1)]);
    let half_tr = 0.5 * (b11 + b22);
    let disc = 0.25 * (b11 - b22) * (b11 - b22) + b12 * b21;
    let lambda = Complex64::new(half_tr, (-disc).max(0.0).sqrt());
    let (v1, v2) = unit_eigenvector_2x2((b11, b12, b21, b22), lambda);
    let w = DMatrix::from_row_slice(2, 2, &[v1, -v2.conj(), v2, v1.conj()]);
    let sc = s.map(|x| Complex64::new(x, 0.0));
    let mut t = w.adjoint() * &sc * &w;
    t[(1, 0)] = Complex64::new(0.0, 0.0);
    let g = w.adjoint() * beta.map(|x| Complex64::new(x, 0.0));
    let f = &w * hammarling_triangular(&t, &g);
    // Rows reversed: [Re F, Im F] reversed = J F_r; QR of (J F_r)ᵀ = Q L̃ gives
    // J Y J = L̃ᵀ L̃, so r = J L̃ᵀ J is upper triangular with r rᵀ = Y.
    let fr = DMatrix::from_fn(4, 2, |i, j| {
        let c = f[(1 - j, i % 2)];
        if i < 2 {
            c.re
        } else {
            c.im
        }
    });
    let l = fr.qr().r();
    let mut r = DMatrix::from_fn(2, 2, |i, j| l[(1 - j, 1 - i)]);
    for j in 0..2 {
        if r[(j, j)] < 0.0 {
            for i in 0..=j {
                r[(i, j)] = -r[(i, j)];
            }
        }
    }
    if r[(0, 0)] <= 0.0 || r[(1, 1)] <= 0.0 {
        return None;
    }
    let rinv = DMatrix::from_row_slice(
        2,
        2,
        &[
            1.0 / r[(0, 0)],
            -r[(0, 1)] / (r[(0, 0)] * r[(1, 1)]),
            0.0,
            1.0 / r[(1, 1)],
        ],
    );
    let m = &rinv * s * &r;
    let n = &rinv * beta;
    Some((r, m, n))
}

/// Hammarling's recursion on the real Schur form: for `S` upper quasi-triangular (blocks
/// `blocks`, all eigenvalues in the open left half plane) and `G` (n×m, padded with zero
/// columns to at least 2), the upper triangular `R` with `S Y + Y Sᵀ + G Gᵀ = 0`,
/// `Y = R Rᵀ`.
///
/// Step over the diagonal blocks from the last, on the leading problem
/// `S = [S₁ s; 0 s_kk]`, `R = [R₁ r; 0 r_kk]` with `s_kk` p×p (p = 1, 2): reflections from
/// the right (which keep `G Gᵀ`) bring the last p rows of `G` to `[0 β]`, `β` p×p upper
/// triangular, `G = [G₁ u; 0 β]`. The trailing equation
/// `s_kk r_kk r_kkᵀ + r_kk r_kkᵀ s_kkᵀ + β βᵀ = 0` gives `r_kk` (p = 1:
/// `r_kk = |β| / sqrt(−2 s_kk)`; p = 2: [`block_step_2x2`]); with `M = r_kk⁻¹ s_kk r_kk`,
/// `N = r_kk⁻¹ β` the off-diagonal block solves the quasi-triangular Sylvester equation
/// `S₁ r + r Mᵀ = −(s r_kk + u Nᵀ)`, and since `M + Mᵀ = −N Nᵀ` the leading problem keeps
/// its form with `G₁' = [G₁, u − r N]` (Hammarling 1982, §§5–6).
fn hammarling_real(
    st: &DMatrix<f64>,
    blocks: &[usize],
    g0: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    let n = st.nrows();
    let mw = g0.ncols().max(2);
    let mut g = DMatrix::<f64>::zeros(n, mw);
    g.columns_mut(mw - g0.ncols(), g0.ncols()).copy_from(g0);
    let mut r = DMatrix::<f64>::zeros(n, n);
    let starts = block_starts(blocks);
    let scale = st.norm();
    let mut v = vec![0.0; mw];
    for bk in (0..blocks.len()).rev() {
        let (k, p) = (starts[bk], blocks[bk]);
        // Reflect row k + p − 1 into the last column, then row k (p = 2) into column mw − 2.
        for step in 0..p {
            let row = k + p - 1 - step;
            let width = mw - step;
            let norm = (0..width).map(|j| g[(row, j)].powi(2)).sum::<f64>().sqrt();
            if norm == 0.0 {
                continue;
            }
            let last = width - 1;
            let gamma = if g[(row, last)] >= 0.0 { -norm } else { norm };
            for j in 0..width {
                v[j] = g[(row, j)];
            }
            v[last] -= gamma;
            let vv: f64 = v[..width].iter().map(|x| x * x).sum();
            for i in 0..=row {
                let gv: f64 = (0..width).map(|j| g[(i, j)] * v[j]).sum();
                let f = 2.0 * gv / vv;
                for j in 0..width {
                    g[(i, j)] -= f * v[j];
                }
            }
            for j in 0..last {
                g[(row, j)] = 0.0;
            }
            g[(row, last)] = gamma;
        }
        let beta = g.view((k, mw - p), (p, p)).into_owned();
        let skk = st.view((k, k), (p, p)).into_owned();
        let (rkk, m, nn) = if p == 1 {
            let b = beta[(0, 0)];
            if b == 0.0 {
                continue;
            }
            let alpha = b.abs() / (-2.0 * skk[(0, 0)]).sqrt();
            (
                DMatrix::from_element(1, 1, alpha),
                skk.clone(),
                DMatrix::from_element(1, 1, b / alpha),
            )
        } else {
            match block_step_2x2(&skk, &beta) {
                Some(x) => x,
                None => continue,
            }
        };
        r.view_mut((k, k), (p, p)).copy_from(&rkk);
        if k == 0 {
            continue;
        }
        let u = g.view((0, mw - p), (k, p)).into_owned();
        let rhs = -(st.view((0, k), (k, p)) * &rkk + &u * nn.transpose());
        let mt = m.transpose();
        let mut x = DMatrix::<f64>::zeros(k, p);
        for ib in (0..bk).rev() {
            let (i, q) = (starts[ib], blocks[ib]);
            let ri = rhs.rows(i, q) - st.view((i, 0), (q, k)) * &x;
            let sii = st.view((i, i), (q, q)).into_owned();
            let z = small_sylvester(&sii, &mt, &ri, scale)?;
            x.rows_mut(i, q).copy_from(&z);
        }
        r.view_mut((0, k), (k, p)).copy_from(&x);
        let upd = u - &x * &nn;
        g.view_mut((0, mw - p), (k, p)).copy_from(&upd);
    }
    Ok(r)
}

/// Cholesky factor of the solution of the stable Lyapunov equation
/// `A X + X Aᵀ + B Bᵀ = 0`: the upper triangular `U` (n×n, non-negative diagonal) with
/// `X = Uᵀ U`, computed without forming `X` (Hammarling 1982).
///
/// The observability Gramian of `(A, C)`, `Aᵀ Wo + Wo A + Cᵀ C = 0`, is
/// `lyapunov_cholesky(Aᵀ, Cᵀ)`. Because `U` is found directly from `B` by orthogonal
/// transformations and positive square roots, its singular values (the square roots of
/// the eigenvalues of `X`) carry errors of order `eps·‖U‖` rather than the `sqrt(eps)·‖U‖`
/// of a factor of a computed `X`; Hankel singular values far below `sqrt(eps)·σ_1` stay
/// resolved (Hammarling 1982, §1; Tombs & Postlethwaite 1987).
///
/// Method: the real Schur form `A = Q S Qᵀ` ([`RealSchur::new`](super::RealSchur::new), bounded iteration);
/// Hammarling's recursion over the 1×1 and 2×2 diagonal blocks of `S` (private
/// `hammarling_real`, 2×2 blocks by `block_step_2x2`) on
/// `S Y + Y Sᵀ + (Qᵀ B)(Qᵀ B)ᵀ = 0` gives the upper triangular `R` with `Y = R Rᵀ`; then
/// `X = (Q R)(Q R)ᵀ` and the Householder QR `(Q R)ᵀ = Q_f U` yields the triangular `U`.
/// Cost `O(n³ + n² m)`, in real arithmetic except for the 2×2 kernels.
/// The residual `‖A X + X Aᵀ + B Bᵀ‖_F / (2‖A‖_F ‖X‖_F + ‖B Bᵀ‖_F)` is checked.
///
/// # Errors
/// [`LinalgError::NotSquare`], [`LinalgError::Dimension`], [`LinalgError::NonFinite`] on
/// bad input; [`LinalgError::Unstable`] if some eigenvalue has `Re λ ≥ 0` (the equation is
/// then singular or its solution not positive semidefinite); Schur failures as in
/// [`RealSchur::new`](super::RealSchur::new); [`LinalgError::SingularSylvester`] if a block Sylvester step is
/// singular to working precision (eigenvalues `λ_i + λ_j` at rounding level of `‖A‖`);
/// [`LinalgError::Residual`] if the residual check fails.
///
/// References: S. J. Hammarling, "Numerical solution of the stable, non-negative definite
/// Lyapunov equation", IMA J. Numer. Anal. 2 (1982) 303–323; M. S. Tombs &
/// I. Postlethwaite, "Truncated balanced realization of a stable non-minimal state-space
/// system", Int. J. Control 46(4) (1987) 1319–1330.
pub fn lyapunov_cholesky(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(LinalgError::NotSquare {
            rows: n,
            cols: a.ncols(),
        });
    }
    if b.nrows() != n {
        return Err(LinalgError::Dimension(format!(
            "lyapunov_cholesky: A {}x{}, B {}x{}",
            n,
            n,
            b.nrows(),
            b.ncols()
        )));
    }
    if !b.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let s = stable_schur(a)?;
    let r = hammarling_real(&s.t, &s.blocks, &(s.q.transpose() * b))?;
    let real_factor = &s.q * r;
    let mut u = real_factor.transpose().qr().r();
    for i in 0..n {
        if u[(i, i)] < 0.0 {
            for j in i..n {
                u[(i, j)] = -u[(i, j)];
            }
        }
    }
    if !u.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    let x = u.transpose() * &u;
    let q = b * b.transpose();
    check_residual(relative_residual(a, &a.transpose(), &(-q), &x))?;
    Ok(u)
}

/// A symmetric square-root factor `W ≈ L Lᵀ` of a positive semidefinite matrix.
#[derive(Debug, Clone)]
pub struct GramianFactor {
    /// Factor, `n × r` with `r` the numerical rank.
    pub l: DMatrix<f64>,
    /// Eigenvalues of `W` kept (descending).
    pub eigenvalues: Vec<f64>,
    /// Number of eigenvalues dropped as numerically zero (or negative by rounding).
    pub dropped: usize,
}

/// Symmetric square-root factor of a positive semidefinite `W`: eigenvalues below
/// `n·eps·λ_max` are treated as zero and dropped, so `L` has full column rank.
///
/// # Errors
/// [`LinalgError::NotSquare`], [`LinalgError::NonFinite`].
pub fn gramian_factor(w: &DMatrix<f64>) -> Result<GramianFactor, LinalgError> {
    let n = super::square_finite(w)?;
    if n == 0 {
        return Ok(GramianFactor {
            l: DMatrix::zeros(0, 0),
            eigenvalues: Vec::new(),
            dropped: 0,
        });
    }
    let eig = nalgebra::linalg::SymmetricEigen::new(super::symmetrize(w));
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let lmax = eig.eigenvalues[idx[0]].max(0.0);
    let cut = n as f64 * f64::EPSILON * lmax;
    let keep: Vec<usize> = idx
        .iter()
        .copied()
        .filter(|&i| eig.eigenvalues[i] > cut)
        .collect();
    let mut l = DMatrix::<f64>::zeros(n, keep.len());
    for (c, &i) in keep.iter().enumerate() {
        let s = eig.eigenvalues[i].sqrt();
        l.column_mut(c).copy_from(&(eig.eigenvectors.column(i) * s));
    }
    Ok(GramianFactor {
        l,
        eigenvalues: keep.iter().map(|&i| eig.eigenvalues[i]).collect(),
        dropped: n - keep.len(),
    })
}

/// Hankel singular values of a stable `(A, B, C)`, descending: `σ_i² = λ_i(Wc Wo)`, computed
/// as the singular values of `Uo Ucᵀ` with the Cholesky factors `Wc = Ucᵀ Uc`,
/// `Wo = Uoᵀ Uo` of [`lyapunov_cholesky`] (so the Gramians themselves are never formed
/// and values far below `sqrt(eps)·σ_1` are resolved). The length is always `n`.
///
/// # Errors
/// As [`lyapunov_cholesky`] (`Unstable` for an unstable `A`).
pub fn hankel_singular_values(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<Vec<f64>, LinalgError> {
    let uc = lyapunov_cholesky(a, b)?;
    let uo = lyapunov_cholesky(&a.transpose(), &c.transpose())?;
    let m = uo * uc.transpose();
    let mut sv: Vec<f64> = if m.nrows() == 0 {
        Vec::new()
    } else {
        m.singular_values().iter().copied().collect()
    };
    sv.sort_by(|a, b| b.total_cmp(a));
    Ok(sv)
}

#[cfg(test)]
mod tests {
    use super::super::lyap::lyapunov;
    use super::super::RealSchur;
    use super::*;
    use crate::lti::StateSpace;
    use crate::rng::SplitMix64;
    use crate::testkit::{normal_matrix, shift_stable};

    /// Complex Schur form `A = Z T Zᴴ` (`Z` unitary, `T` upper triangular) from a real Schur
    /// form `A = Q S Qᵀ`: each 2×2 diagonal block of `S`, holding the pair `λ, λ̄`
    /// (`Im λ > 0`), is triangularized by the 2×2 unitary `G = [v, w]` whose first column is
    /// the unit eigenvector `v` of the block for `λ` and `w = (−v̄₂, v̄₁)`; then
    /// `Gᴴ S_kk G = [λ ∗; 0 λ̄]`. The blocks are disjoint, so the rotations commute.
    fn complex_schur(s: &RealSchur) -> (DMatrix<Complex64>, DMatrix<Complex64>) {
        let n = s.t.nrows();
        let mut t = s.t.map(|x| Complex64::new(x, 0.0));
        let mut z = s.q.map(|x| Complex64::new(x, 0.0));
        let eigs = s.eigenvalues();
        let mut k = 0;
        for &size in &s.blocks {
            if size == 2 {
                let lambda = if eigs[k].im > 0.0 {
                    eigs[k]
                } else {
                    eigs[k + 1]
                };
                let (b11, b12, b21, b22) = (
                    s.t[(k, k)],
                    s.t[(k, k + 1)],
                    s.t[(k + 1, k)],
                    s.t[(k + 1, k + 1)],
                );
                let (v1, v2) = unit_eigenvector_2x2((b11, b12, b21, b22), lambda);
                let (w1, w2) = (-v2.conj(), v1.conj());
                for j in k..n {
                    let (x, y) = (t[(k, j)], t[(k + 1, j)]);
                    t[(k, j)] = v1.conj() * x + v2.conj() * y;
                    t[(k + 1, j)] = w1.conj() * x + w2.conj() * y;
                }
                for i in 0..k + 2 {
                    let (x, y) = (t[(i, k)], t[(i, k + 1)]);
                    t[(i, k)] = x * v1 + y * v2;
                    t[(i, k + 1)] = x * w1 + y * w2;
                }
                for i in 0..n {
                    let (x, y) = (z[(i, k)], z[(i, k + 1)]);
                    z[(i, k)] = x * v1 + y * v2;
                    z[(i, k + 1)] = x * w1 + y * w2;
                }
                t[(k + 1, k)] = Complex64::new(0.0, 0.0);
            }
            k += size;
        }
        (z, t)
    }

    /// `‖A X + X Aᵀ + B Bᵀ‖_F / (‖A‖_F ‖X‖_F + ‖B‖_F²)`.
    fn factor_residual(a: &DMatrix<f64>, b: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
        let r = a * x + x * a.transpose() + b * b.transpose();
        r.norm() / (a.norm() * x.norm() + b.norm_squared())
    }

    fn spectral_norm(m: &DMatrix<f64>) -> f64 {
        m.singular_values().iter().copied().fold(0.0, f64::max)
    }

    #[test]
    fn cholesky_factor_residual_triangularity_and_bartels_stewart() {
        let mut r = SplitMix64::new(2024);
        let mut pairs_seen = 0;
        for &(n, m) in &[
            (1usize, 1usize),
            (2, 1),
            (2, 3),
            (5, 2),
            (17, 1),
            (23, 3),
            (40, 2),
        ] {
            let a = shift_stable(normal_matrix(&mut r, n, n), 0.5);
            pairs_seen += RealSchur::new(&a)
                .unwrap()
                .blocks
                .iter()
                .filter(|&&b| b == 2)
                .count();
            let b = normal_matrix(&mut r, n, m);
            let u = lyapunov_cholesky(&a, &b).unwrap();
            assert_eq!(u.shape(), (n, n));
            for j in 0..n {
                assert!(u[(j, j)] >= 0.0);
                for i in j + 1..n {
                    assert_eq!(u[(i, j)], 0.0, "U not upper triangular at ({i},{j})");
                }
            }
            let x = u.transpose() * &u;
            let res = factor_residual(&a, &b, &x);
            assert!(
                res <= 10.0 * n as f64 * f64::EPSILON,
                "n={n} m={m}: residual {res:e}"
            );
            // Forward comparison with Bartels–Stewart: both solve the equation up to their
            // residuals E_1, E_2; since L⁻¹(E) ≤ ‖E‖₂ L⁻¹(I) in the Loewner order for the
            // Lyapunov operator L(X) = −(A X + X Aᵀ), ‖X_1 − X_2‖₂ ≤ ‖X_I‖₂ (‖E_1‖₂ + ‖E_2‖₂),
            // with X_I the solution for Q = I. The slack covers the rounding of the residuals
            // themselves (eps·n·‖A‖‖X‖ each).
            let q = &b * b.transpose();
            let xb = lyapunov(&a, &q).unwrap();
            let xi = lyapunov(&a, &DMatrix::identity(n, n)).unwrap();
            let e1 = spectral_norm(&(&a * &x + &x * a.transpose() + &q));
            let e2 = spectral_norm(&(&a * &xb + &xb * a.transpose() + &q));
            let slack = 2.0 * n as f64 * f64::EPSILON * a.norm() * x.norm();
            let bound = spectral_norm(&xi) * (e1 + e2 + slack);
            let diff = spectral_norm(&(&x - &xb));
            assert!(
                diff <= bound,
                "n={n}: |X_chol - X_bs| {diff:e} > bound {bound:e}"
            );
            assert!(diff <= 1e-10 * spectral_norm(&xb), "n={n}: {diff:e}");
        }
        assert!(
            pairs_seen >= 10,
            "only {pairs_seen} complex-pair blocks exercised"
        );
    }

    #[test]
    fn cholesky_factor_edge_cases() {
        // Zero input: X = 0. Uncontrollable mode: a zero row in U.
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, -3.0, -1.0, 0.0, 0.0, 0.0, -4.0]);
        let u0 = lyapunov_cholesky(&a, &DMatrix::zeros(3, 2)).unwrap();
        assert_eq!(u0, DMatrix::zeros(3, 3));
        let u = lyapunov_cholesky(&a, &DMatrix::zeros(3, 0)).unwrap();
        assert_eq!(u, DMatrix::zeros(3, 3));
        let b = DMatrix::from_column_slice(3, 1, &[1.0, 0.5, 0.0]);
        let u = lyapunov_cholesky(&a, &b).unwrap();
        let x = u.transpose() * &u;
        assert!(factor_residual(&a, &b, &x) <= 30.0 * f64::EPSILON);
        assert!(x[(2, 2)].abs() <= f64::EPSILON * x.norm());
        // Scalar: X = b² / (−2a).
        let u1 = lyapunov_cholesky(
            &DMatrix::from_element(1, 1, -0.25),
            &DMatrix::from_element(1, 1, 3.0),
        )
        .unwrap();
        assert!((u1[(0, 0)] - (9.0f64 / 0.5).sqrt()).abs() <= 4.0 * f64::EPSILON * u1[(0, 0)]);
        // Strongly non-normal 2×2 blocks (eigenvalues −1 ± i, ‖s‖ up to 1e6): the 2×2
        // kernel solves with its triangular factor; the residual must stay at eps level.
        for c in [1e2, 1e4, 1e6] {
            let a =
                DMatrix::from_row_slice(3, 3, &[-1.0, c, 0.3, -1.0 / c, -1.0, 0.2, 0.0, 0.0, -2.0]);
            assert_eq!(RealSchur::new(&a).unwrap().blocks, vec![2, 1]);
            let b = DMatrix::from_column_slice(3, 1, &[0.0, 1.0, 1.0]);
            let x = {
                let u = lyapunov_cholesky(&a, &b).unwrap();
                u.transpose() * &u
            };
            assert!(
                factor_residual(&a, &b, &x) <= 30.0 * f64::EPSILON,
                "c = {c:e}"
            );
        }
        // Errors.
        let unstable = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        assert!(matches!(
            lyapunov_cholesky(&unstable, &DMatrix::from_element(2, 1, 1.0)),
            Err(LinalgError::Unstable { .. })
        ));
        assert!(matches!(
            lyapunov_cholesky(&a, &DMatrix::zeros(2, 1)),
            Err(LinalgError::Dimension(_))
        ));
        assert!(matches!(
            lyapunov_cholesky(&DMatrix::zeros(2, 3), &DMatrix::zeros(2, 1)),
            Err(LinalgError::NotSquare { .. })
        ));
        let mut bad = b.clone();
        bad[(0, 0)] = f64::NAN;
        assert_eq!(lyapunov_cholesky(&a, &bad), Err(LinalgError::NonFinite));
    }

    /// A balanced realization with prescribed Gramians `Wc = Wo = Σ = diag(σ)`: for rows
    /// `b_i` of `B`, the symmetric `a_ij = −b_i b_jᵀ / (σ_i + σ_j)` satisfies
    /// `A Σ + Σ Aᵀ + B Bᵀ = 0` entrywise, and `C = Bᵀ` gives `Aᵀ Σ + Σ A + Cᵀ C = 0`.
    /// `A = −(Cauchy ∘ Gram)` is negative definite (Schur product theorem) when the rows
    /// `b_i` are nonzero, so the system is stable and its Hankel singular values are `σ`.
    fn graded_balanced(r: &mut SplitMix64, sigma: &[f64], m: usize) -> StateSpace {
        let n = sigma.len();
        let b = DMatrix::from_fn(n, m, |i, _| sigma[i].sqrt() * (1.0 + 0.5 * r.uniform()));
        let a = DMatrix::from_fn(n, n, |i, j| {
            -(b.row(i) * b.row(j).transpose())[(0, 0)] / (sigma[i] + sigma[j])
        });
        let c = b.transpose();
        StateSpace::new(a, b, c, DMatrix::zeros(m, m)).unwrap()
    }

    #[test]
    fn graded_hankel_singular_values_to_high_relative_accuracy() {
        let sigma: Vec<f64> = (0..=12).map(|i| 10f64.powi(-i)).collect();
        let mut r = SplitMix64::new(7);
        for m in [1usize, 2] {
            let sys = graded_balanced(&mut r, &sigma, m);
            // The construction is verified by its residual, not assumed.
            let s = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&sigma));
            let res = &sys.a * &s + &s * sys.a.transpose() + &sys.b * sys.b.transpose();
            assert!(res.amax() <= 4.0 * f64::EPSILON * sys.a.amax());
            // An orthogonal similarity makes the Gramians dense (Q Σ Qᵀ), with the same HSVs;
            // the diagonal similarity x = Σ^{1/2} x' gives the input-normal realization
            // (Wc = I, Wo = Σ², eigenvalues of Wo down to 1e-24·σ_1²).
            let n = sigma.len();
            let q = normal_matrix(&mut r, n, n).qr().q();
            let rotated = sys.similarity(&q).unwrap();
            let root = nalgebra::DVector::from_iterator(n, sigma.iter().map(|s| s.sqrt()));
            let input_normal = sys.similarity(&DMatrix::from_diagonal(&root)).unwrap();
            for test_sys in [&sys, &rotated, &input_normal] {
                let hsv = hankel_singular_values(&test_sys.a, &test_sys.b, &test_sys.c).unwrap();
                for (i, (h, s)) in hsv.iter().zip(&sigma).enumerate() {
                    let rel = (h - s).abs() / s;
                    assert!(
                        rel <= 1e-6,
                        "m={m}: sigma_{i} = {h:e}, exact {s:e}, rel {rel:e}"
                    );
                }
            }
        }
    }

    /// Independent factor by the complex recursion on the complex Schur form (every
    /// eigenvalue a 1×1 step): `A = Z T Zᴴ`, `Y = R Rᴴ`, `X = [Re F, Im F] [Re F, Im F]ᵀ`
    /// with `F = Z R`, and the triangular factor from a QR factorization.
    fn complex_path_factor(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
        let n = a.nrows();
        let (z, t) = complex_schur(&RealSchur::new(a).unwrap());
        let g = z.adjoint() * b.map(|x| Complex64::new(x, 0.0));
        let f = z * hammarling_triangular(&t, &g);
        let fr = DMatrix::from_fn(n, 2 * n, |i, j| {
            if j < n {
                f[(i, j)].re
            } else {
                f[(i, j - n)].im
            }
        });
        let mut u = fr.transpose().qr().r();
        for i in 0..n {
            if u[(i, i)] < 0.0 {
                for j in i..n {
                    u[(i, j)] = -u[(i, j)];
                }
            }
        }
        u
    }

    #[test]
    fn real_block_recursion_matches_the_complex_recursion() {
        // The factor with non-negative diagonal is unique for X > 0; the real 1×1/2×2
        // recursion and the complex 1×1 recursion must agree. For the Cholesky factor,
        // ‖δU‖_F ≤ κ₂(X) ‖δX‖_F / (√2 ‖U‖₂) to first order (Sun 1991); both factors have
        // residuals at eps level, so ‖δX‖ ≤ ‖X_I‖₂ (‖E_1‖ + ‖E_2‖) as in the test above.
        let mut r = SplitMix64::new(31);
        let mut pairs = 0;
        for &(n, m) in &[(2usize, 2usize), (6, 3), (11, 4), (16, 3)] {
            let a = shift_stable(normal_matrix(&mut r, n, n), 0.5);
            let b = normal_matrix(&mut r, n, m);
            let u1 = lyapunov_cholesky(&a, &b).unwrap();
            let u2 = complex_path_factor(&a, &b);
            let (x1, x2) = (u1.transpose() * &u1, u2.transpose() * &u2);
            let q = &b * b.transpose();
            let xi = lyapunov(&a, &DMatrix::identity(n, n)).unwrap();
            let e1 = spectral_norm(&(&a * &x1 + &x1 * a.transpose() + &q));
            let e2 = spectral_norm(&(&a * &x2 + &x2 * a.transpose() + &q));
            let slack = 2.0 * n as f64 * f64::EPSILON * a.norm() * x1.norm();
            let dx = spectral_norm(&xi) * (e1 + e2 + slack);
            let ev = x1.clone().symmetric_eigenvalues();
            let kappa = ev.max() / ev.min();
            let bound = kappa * dx / spectral_norm(&u1);
            let diff = (&u1 - &u2).norm();
            assert!(
                diff <= bound,
                "n={n}: |U_real - U_complex| {diff:e} > {bound:e}"
            );
            // In practice both are backward stable in the factor itself: agreement to
            // rounding, far inside the first-order bound.
            let close = 10.0 * n as f64 * f64::EPSILON * u1.norm();
            assert!(
                diff <= close,
                "n={n}: |U_real - U_complex| {diff:e} > {close:e}"
            );
            pairs += RealSchur::new(&a)
                .unwrap()
                .blocks
                .iter()
                .filter(|&&b| b == 2)
                .count();
        }
        assert!(pairs >= 5, "only {pairs} complex-pair blocks exercised");
    }
}
