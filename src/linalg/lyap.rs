//! Sylvester and Lyapunov equations (Bartels–Stewart) and the Gramians of `(A, B, C)`.
//!
//! - Sylvester: `A X + X B = C` (unique solution iff `λ_i(A) + λ_j(B) ≠ 0` for all i, j);
//! - Lyapunov: `A X + X Aᵀ + Q = 0` (the case `B = Aᵀ`, `C = −Q`, solution symmetric);
//! - Gramians of a stable `ẋ = A x + B u, y = C x`: controllability `Wc`,
//!   `A Wc + Wc Aᵀ + B Bᵀ = 0`, and observability `Wo`, `Aᵀ Wo + Wo A + Cᵀ C = 0`
//!   (their Cholesky factors and the Hankel singular values `σ_i = sqrt(λ_i(Wc Wo))` are
//!   in [`hammarling`](super::hammarling)).
//!
//! Method (Bartels & Stewart 1972): with the real Schur forms `A = U S Uᵀ`, `B = V T Vᵀ`
//! the equation becomes `S Y + Y T = Uᵀ C V`, `X = U Y Vᵀ`; `Y` is found one 1×1 or 2×2
//! column block of `T` at a time, each by back substitution over the 1×1/2×2 row blocks
//! of `S`, where every step is a Sylvester equation of size at most 2×2 solved through its
//! Kronecker form. For Lyapunov equations one Schur form serves both sides (`T = Sᵀ`,
//! lower quasi-triangular, processed from the last block). Every solution is checked by
//! its relative residual `‖A X + X B − C‖_F / ((‖A‖_F + ‖B‖_F) ‖X‖_F + ‖C‖_F)`.
//!
//! References: R. H. Bartels & G. W. Stewart, "Solution of the matrix equation
//! AX + XB = C", Comm. ACM 15(9), 1972; K. Zhou, J. C. Doyle & K. Glover, *Robust and
//! Optimal Control*, 1996, §3.8 and ch. 7.

use super::schur::RealSchur;
use super::LinalgError;
use nalgebra::DMatrix;

/// Largest accepted relative residual of a Sylvester/Lyapunov solution (a sanity bound:
/// Bartels–Stewart is backward stable, so healthy solves sit near `n·eps`).
pub const SYLVESTER_RESIDUAL_TOL: f64 = 1e-8;

/// Solves the small Sylvester equation `S Z + Z T = R` with `S` p×p, `T` q×q (p, q ≤ 2).
pub(super) fn small_sylvester(
    s: &DMatrix<f64>,
    t: &DMatrix<f64>,
    r: &DMatrix<f64>,
    scale: f64,
) -> Result<DMatrix<f64>, LinalgError> {
    let (p, q) = (s.nrows(), t.nrows());
    if p == 1 && q == 1 {
        let den = s[(0, 0)] + t[(0, 0)];
        if den.abs() <= f64::EPSILON * scale {
            return Err(LinalgError::SingularSylvester);
        }
        return Ok(DMatrix::from_element(1, 1, r[(0, 0)] / den));
    }
    let k = super::sylvester_kron(s, t, 1.0);
    let (kinv, rcond) = super::inverse_with_rcond(&k).ok_or(LinalgError::SingularSylvester)?;
    if rcond <= f64::EPSILON {
        return Err(LinalgError::SingularSylvester);
    }
    let v = DMatrix::from_fn(p * q, 1, |idx, _| r[(idx % p, idx / p)]);
    let z = kinv * v;
    Ok(DMatrix::from_fn(p, q, |i, j| z[(i + j * p, 0)]))
}

pub(super) fn block_starts(blocks: &[usize]) -> Vec<usize> {
    let mut out = Vec::with_capacity(blocks.len());
    let mut k = 0;
    for &b in blocks {
        out.push(k);
        k += b;
    }
    out
}

/// Solves `S Y + Y T = F` with `S` upper quasi-triangular and `T` upper (or, with
/// `t_upper = false`, lower) quasi-triangular, given their block partitions.
fn quasi_triangular_sylvester(
    s: &DMatrix<f64>,
    s_blocks: &[usize],
    t: &DMatrix<f64>,
    t_blocks: &[usize],
    t_upper: bool,
    f: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    let (n, m) = (s.nrows(), t.nrows());
    let scale = s.norm() + t.norm();
    let mut y = DMatrix::<f64>::zeros(n, m);
    let s_starts = block_starts(s_blocks);
    let t_starts = block_starts(t_blocks);
    let order: Vec<usize> = if t_upper {
        (0..t_blocks.len()).collect()
    } else {
        (0..t_blocks.len()).rev().collect()
    };
    for jb in order {
        let (j, q) = (t_starts[jb], t_blocks[jb]);
        // Columns not yet solved are zero in y, so y * T[:, j..j+q] only sums solved ones.
        let rhs = f.columns(j, q) - &y * t.columns(j, q);
        let tjj = t.view((j, j), (q, q)).into_owned();
        let mut yj = DMatrix::<f64>::zeros(n, q);
        for ib in (0..s_blocks.len()).rev() {
            let (i, p) = (s_starts[ib], s_blocks[ib]);
            let r = rhs.rows(i, p) - s.rows(i, p) * &yj;
            let sii = s.view((i, i), (p, p)).into_owned();
            let z = small_sylvester(&sii, &tjj, &r, scale)?;
            yj.rows_mut(i, p).copy_from(&z);
        }
        y.columns_mut(j, q).copy_from(&yj);
    }
    Ok(y)
}

pub(super) fn relative_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    x: &DMatrix<f64>,
) -> f64 {
    let r = a * x + x * b - c;
    let den = (a.norm() + b.norm()) * x.norm() + c.norm();
    if den == 0.0 {
        0.0
    } else {
        r.norm() / den
    }
}

pub(super) fn check_residual(residual: f64) -> Result<(), LinalgError> {
    if residual.is_finite() && residual <= SYLVESTER_RESIDUAL_TOL {
        Ok(())
    } else {
        Err(LinalgError::Residual {
            residual,
            tol: SYLVESTER_RESIDUAL_TOL,
        })
    }
}

/// Solves the Sylvester equation `A X + X B = C` (`A` n×n, `B` m×m, `C` n×m).
///
/// # Errors
/// [`LinalgError::Dimension`] / [`LinalgError::NotSquare`] / [`LinalgError::NonFinite`] on
/// bad input; [`LinalgError::SingularSylvester`] if `A` and `−B` share an eigenvalue;
/// [`LinalgError::Residual`] if the residual check fails; Schur failures as in
/// [`RealSchur::new`].
pub fn sylvester(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    if c.nrows() != a.nrows() || c.ncols() != b.nrows() {
        return Err(LinalgError::Dimension(format!(
            "sylvester: A {}x{}, B {}x{}, C {}x{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            c.nrows(),
            c.ncols()
        )));
    }
    if !c.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    let sa = RealSchur::new(a)?;
    let sb = RealSchur::new(b)?;
    let f = sa.q.transpose() * c * &sb.q;
    let y = quasi_triangular_sylvester(&sa.t, &sa.blocks, &sb.t, &sb.blocks, true, &f)?;
    let x = &sa.q * y * sb.q.transpose();
    check_residual(relative_residual(a, b, c, &x))?;
    Ok(x)
}

/// Solves the Lyapunov equation `A X + X Aᵀ + Q = 0` for symmetric `Q`; the returned `X`
/// is symmetric. If `A` is stable and `Q ≥ 0` then `X ≥ 0`.
///
/// # Errors
/// As [`sylvester`]; [`LinalgError::SingularSylvester`] if `λ_i(A) + λ_j(A) = 0` for some
/// pair (for example an eigenvalue on the imaginary axis).
pub fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = a.nrows();
    if q.nrows() != n || q.ncols() != n {
        return Err(LinalgError::Dimension(format!(
            "lyapunov: A {}x{}, Q {}x{}",
            a.nrows(),
            a.ncols(),
            q.nrows(),
            q.ncols()
        )));
    }
    if !q.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    let sa = RealSchur::new(a)?;
    lyapunov_with_schur(a, &sa, q)
}

/// Lyapunov solve reusing a real Schur form of `A`.
pub(crate) fn lyapunov_with_schur(
    a: &DMatrix<f64>,
    sa: &RealSchur,
    q: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    let f = -(sa.q.transpose() * q * &sa.q);
    let st = sa.t.transpose();
    let y = quasi_triangular_sylvester(&sa.t, &sa.blocks, &st, &sa.blocks, false, &f)?;
    let x = super::symmetrize(&(&sa.q * y * sa.q.transpose()));
    check_residual(relative_residual(a, &a.transpose(), &(-q), &x))?;
    Ok(x)
}

pub(super) fn stable_schur(a: &DMatrix<f64>) -> Result<RealSchur, LinalgError> {
    let s = RealSchur::new(a)?;
    let abscissa = s
        .eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max);
    if abscissa >= 0.0 {
        return Err(LinalgError::Unstable { abscissa });
    }
    Ok(s)
}

/// Controllability Gramian of `(A, B)`, `Wc = ∫ e^{At} B Bᵀ e^{Aᵀt} dt`, the solution of
/// `A Wc + Wc Aᵀ + B Bᵀ = 0`.
///
/// # Errors
/// [`LinalgError::Unstable`] if `A` has an eigenvalue with `Re λ ≥ 0`; otherwise as
/// [`lyapunov`].
pub fn controllability_gramian(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    let q = b * b.transpose();
    match stable_schur(a) {
        Err(LinalgError::Unstable { .. }) if balanced_abscissa(a)? < 0.0 => {
            balanced_controllability_gramian(a, b, &q)
        }
        s => lyapunov_with_schur(a, &s?, &q),
    }
}

/// Largest real part of the spectrum of `a` after diagonal balancing.
fn balanced_abscissa(a: &DMatrix<f64>) -> Result<f64, LinalgError> {
    Ok(super::schur::eigenvalues(a)?
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max))
}

/// The controllability Gramian of a badly scaled stable `(A, B)` whose unbalanced Schur
/// form shows a spurious eigenvalue with `Re λ ≥ 0` (rounding of order `κ(λ) ε ‖A‖`): the
/// Lyapunov equation is solved for the balanced `A_b = D⁻¹ A D`, `B_b = D⁻¹ B` (`D` the
/// diagonal of [`super::balance_scaling`], powers of 2), and `W = D W_b D`, since
/// `A W + W Aᵀ = D (A_b W_b + W_b A_bᵀ) D`. The residual is checked again on `(A, B)`.
fn balanced_controllability_gramian(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    let mut ab = a.clone();
    let d = super::balance_scaling(&mut ab);
    let bb = DMatrix::from_fn(b.nrows(), b.ncols(), |i, j| b[(i, j)] / d[i]);
    let s = stable_schur(&ab)?;
    let wb = lyapunov_with_schur(&ab, &s, &(&bb * bb.transpose()))?;
    let w = super::symmetrize(&DMatrix::from_fn(wb.nrows(), wb.ncols(), |i, j| {
        d[i] * wb[(i, j)] * d[j]
    }));
    check_residual(relative_residual(a, &a.transpose(), &(-q), &w))?;
    Ok(w)
}

/// Observability Gramian of `(A, C)`, `Wo = ∫ e^{Aᵀt} Cᵀ C e^{At} dt`, the solution of
/// `Aᵀ Wo + Wo A + Cᵀ C = 0`.
///
/// # Errors
/// As [`controllability_gramian`].
pub fn observability_gramian(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    controllability_gramian(&a.transpose(), &c.transpose())
}

#[cfg(test)]
mod tests {
    use super::super::hammarling::{gramian_factor, hankel_singular_values};
    use super::*;
    use crate::lti::StateSpace;
    use crate::rng::SplitMix64;
    use crate::testkit::{normal_matrix, shift_stable};

    #[test]
    fn sylvester_residual_random() {
        let mut r = SplitMix64::new(11);
        for &(n, m) in &[(1, 1), (3, 5), (12, 7), (40, 30)] {
            let a = normal_matrix(&mut r, n, n);
            let b = normal_matrix(&mut r, m, m) + DMatrix::identity(m, m) * 10.0;
            let c = normal_matrix(&mut r, n, m);
            let x = sylvester(&a, &b, &c).unwrap();
            let res = relative_residual(&a, &b, &c, &x);
            assert!(
                res <= 10.0 * f64::EPSILON * (n + m) as f64,
                "residual {res:e}"
            );
        }
    }

    #[test]
    fn lyapunov_residual_and_psd() {
        let mut r = SplitMix64::new(5);
        for &n in &[1usize, 2, 9, 35, 80] {
            let a = shift_stable(normal_matrix(&mut r, n, n), 0.5);
            let b = normal_matrix(&mut r, n, 2);
            let q = &b * b.transpose();
            let x = lyapunov(&a, &q).unwrap();
            let res = relative_residual(&a, &a.transpose(), &(-&q), &x);
            assert!(res <= 10.0 * f64::EPSILON * n as f64, "residual {res:e}");
            let min_eig = x.clone().symmetric_eigenvalues().min();
            assert!(min_eig >= -1e-12 * x.norm());
        }
    }

    #[test]
    fn singular_sylvester_is_an_error() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0]);
        let b = DMatrix::from_row_slice(1, 1, &[-2.0]);
        let c = DMatrix::from_element(2, 1, 1.0);
        assert_eq!(sylvester(&a, &b, &c), Err(LinalgError::SingularSylvester));
    }

    #[test]
    fn gramians_and_hankel_values() {
        let mut r = SplitMix64::new(99);
        let n = 10;
        let a = shift_stable(normal_matrix(&mut r, n, n), 0.5);
        let sys = StateSpace::new(
            a.clone(),
            normal_matrix(&mut r, n, 2),
            normal_matrix(&mut r, 3, n),
            DMatrix::zeros(3, 2),
        )
        .unwrap();
        let wc = controllability_gramian(&sys.a, &sys.b).unwrap();
        let wo = observability_gramian(&sys.a, &sys.c).unwrap();
        let rc = &a * &wc + &wc * a.transpose() + &sys.b * sys.b.transpose();
        let ro = a.transpose() * &wo + &wo * &a + sys.c.transpose() * &sys.c;
        assert!(rc.norm() <= 1e-12 * (a.norm() * wc.norm() + 1.0));
        assert!(ro.norm() <= 1e-12 * (a.norm() * wo.norm() + 1.0));
        let f = gramian_factor(&wc).unwrap();
        assert!((&f.l * f.l.transpose() - &wc).norm() <= 1e-12 * wc.norm());
        // σ_i² are the eigenvalues of Wc Wo; check them against the characteristic
        // identity trace(Wc Wo) = Σ σ_i² and against invariance under a similarity.
        let hsv = hankel_singular_values(&sys.a, &sys.b, &sys.c).unwrap();
        let tr = (&wc * &wo).trace();
        let s2: f64 = hsv.iter().map(|s| s * s).sum();
        assert!((tr - s2).abs() <= 1e-10 * tr);
        let t = normal_matrix(&mut r, n, n) + DMatrix::identity(n, n) * 4.0;
        let similar = sys.similarity(&t).unwrap();
        let hsv2 = hankel_singular_values(&similar.a, &similar.b, &similar.c).unwrap();
        for (x, y) in hsv.iter().zip(&hsv2) {
            assert!((x - y).abs() <= 1e-8 * hsv[0], "{x} vs {y}");
        }
        let unstable = StateSpace::new(
            DMatrix::identity(2, 2),
            DMatrix::zeros(2, 1),
            DMatrix::zeros(1, 2),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        assert!(matches!(
            controllability_gramian(&unstable.a, &unstable.b),
            Err(LinalgError::Unstable { .. })
        ));
    }
}
