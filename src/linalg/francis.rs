//! The Francis double-shift QR iteration for the real Schur form, written for nalgebra's
//! column-major storage, behind a Hessenberg reduction.
//!
//! - [`reduce_hessenberg`]: `A = Q H Qᵀ` by Householder reflections (nalgebra's
//!   `Hessenberg`, Golub & Van Loan, *Matrix Computations*, 4th ed., Alg. 7.4.2), measured
//!   faster than a column-oriented rewrite.
//! - [`hessenberg_schur`]: the implicit double-shift QR iteration of Francis on an upper
//!   Hessenberg `H` (EISPACK `hqr2` without the eigenvector back-substitution; Martin,
//!   Peters & Wilkinson, Numer. Math. 14, 1970), updating the whole of `T` (`wantt` in
//!   LAPACK `dlahqr`) and accumulating the Schur vectors `Z ← Z P`. Each bulge-chasing
//!   step applies a 3×3 reflection to three consecutive rows (contiguous in every column)
//!   and to three columns (contiguous in every row range). Exceptional shifts
//!   (Wilkinson's ad-hoc shifts of `hqr`/`dlahqr`) are taken after every 10 sweeps
//!   without deflation, computed from the current window without modifying the matrix;
//!   nalgebra's own Schur iteration has none and cycles on some Hamiltonians.
//!
//! Deflation sets `h_{k,k−1} = 0` when `|h_{k,k−1}| ≤ tol · (|h_{k−1,k−1}| + |h_{kk}|)`;
//! the caller chooses `tol` (a few ε; [`super::schur`] relaxes it on its last attempt) and
//! the sweep budget, and an exhausted budget is an error, never a hang.

use nalgebra::DMatrix;

/// Sweep budget of [`hessenberg_schur`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct SweepLimits {
    /// Relative deflation tolerance (a multiple of ε).
    pub deflate_tol: f64,
    /// Sweeps allowed without a deflation.
    pub per_eigenvalue: usize,
    /// Sweeps allowed in all.
    pub total: usize,
}

/// `|a|` with the sign of `b`.
fn sign(a: f64, b: f64) -> f64 {
    if b >= 0.0 {
        a.abs()
    } else {
        -a.abs()
    }
}

/// Reduces the square `a` to upper Hessenberg form in place, `a ← Qᵀ a Q`, and returns `Q`
/// when `want_q` (entries below the subdiagonal are exactly zero).
pub(crate) fn reduce_hessenberg(a: &mut DMatrix<f64>, want_q: bool) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    if n < 3 {
        return want_q.then(|| DMatrix::identity(n, n));
    }
    let hess = nalgebra::linalg::Hessenberg::new(std::mem::replace(a, DMatrix::zeros(0, 0)));
    if want_q {
        let (q, h) = hess.unpack();
        *a = h;
        Some(q)
    } else {
        *a = hess.unpack_h();
        None
    }
}

/// Francis double-shift QR on the upper Hessenberg `h`, overwritten by the quasi-triangular
/// `T` of `h = Z₀ T Z₀ᵀ`; `z ← z Z₀`. Returns `false` when the sweep budget runs out (then
/// `h` and `z` hold a valid but unfinished similarity and must be discarded).
///
/// 2×2 diagonal blocks are left as the iteration finds them (their eigenvalues may be real
/// or a complex pair); [`super::schur::RealSchur::new`] standardises them.
pub(crate) fn hessenberg_schur(
    h: &mut DMatrix<f64>,
    z: &mut DMatrix<f64>,
    lim: SweepLimits,
) -> bool {
    let n = h.nrows();
    debug_assert_eq!(z.ncols(), n);
    let nz = z.nrows();
    if n < 3 {
        return true;
    }
    let mut anorm = 0.0;
    for j in 0..n {
        for i in 0..n.min(j + 2) {
            anorm += h[(i, j)].abs();
        }
    }
    if anorm == 0.0 {
        return true;
    }
    let eps = lim.deflate_tol;
    let mut hi = n as isize - 1;
    let mut total = 0usize;
    while hi >= 1 {
        let nn = hi as usize;
        let mut its = 0usize;
        loop {
            let mut l = nn;
            while l >= 1 {
                let mut s = h[(l - 1, l - 1)].abs() + h[(l, l)].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if h[(l, l - 1)].abs() <= eps * s {
                    h[(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            if l == nn {
                hi -= 1;
                break;
            }
            if l == nn - 1 {
                hi -= 2;
                break;
            }
            total += 1;
            if its >= lim.per_eigenvalue || total > lim.total {
                return false;
            }
            let (mut x, mut y, mut w) = (
                h[(nn, nn)],
                h[(nn - 1, nn - 1)],
                h[(nn, nn - 1)] * h[(nn - 1, nn)],
            );
            if its > 0 && its % 10 == 0 {
                // Ad-hoc shifts: the double shift of [x', −0.4375 s; s, x'] with
                // x' = h_nn + 0.75 s (EISPACK hqr, expressed without shifting H).
                let s = h[(nn, nn - 1)].abs() + h[(nn - 1, nn - 2)].abs();
                x += 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            let mut m = nn - 2;
            let (mut p, mut q, mut r);
            loop {
                let zz = h[(m, m)];
                let rr = x - zz;
                let ss = y - zz;
                p = (rr * ss - w) / h[(m + 1, m)] + h[(m, m + 1)];
                q = h[(m + 1, m + 1)] - zz - rr - ss;
                r = h[(m + 2, m + 1)];
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let u = h[(m, m - 1)].abs() * (q.abs() + r.abs());
                let v = p.abs() * (h[(m - 1, m - 1)].abs() + zz.abs() + h[(m + 1, m + 1)].abs());
                if u <= f64::EPSILON * v {
                    break;
                }
                m -= 1;
            }
            for i in (m + 2)..=nn {
                h[(i, i - 2)] = 0.0;
                if i != m + 2 {
                    h[(i, i - 3)] = 0.0;
                }
            }
            let mut k = m;
            while k < nn {
                let mut xk = 0.0;
                if k != m {
                    p = h[(k, k - 1)];
                    q = h[(k + 1, k - 1)];
                    r = if k != nn - 1 { h[(k + 2, k - 1)] } else { 0.0 };
                    xk = p.abs() + q.abs() + r.abs();
                    if xk != 0.0 {
                        p /= xk;
                        q /= xk;
                        r /= xk;
                    }
                }
                let s = sign((p * p + q * q + r * r).sqrt(), p);
                if s != 0.0 {
                    if k == m {
                        if l != m {
                            h[(k, k - 1)] = -h[(k, k - 1)];
                        }
                    } else {
                        h[(k, k - 1)] = -s * xk;
                    }
                    p += s;
                    let (hx, hy, hz) = (p / s, q / s, r / s);
                    q /= p;
                    r /= p;
                    let three = k != nn - 1;
                    let hs = h.as_mut_slice();
                    // Rows k..k+2 of columns k..n (the whole of T to the right).
                    for j in k..n {
                        let c = j * n + k;
                        if three {
                            let col = &mut hs[c..c + 3];
                            let pp = col[0] + q * col[1] + r * col[2];
                            col[2] -= pp * hz;
                            col[1] -= pp * hy;
                            col[0] -= pp * hx;
                        } else {
                            let col = &mut hs[c..c + 2];
                            let pp = col[0] + q * col[1];
                            col[1] -= pp * hy;
                            col[0] -= pp * hx;
                        }
                    }
                    // Columns k..k+2 of rows 0..=min(k+3, nn) (the whole of T above).
                    let imax = nn.min(k + 3);
                    apply_columns(hs, n, k, imax + 1, three, (hx, hy, hz), q, r);
                    apply_columns(z.as_mut_slice(), nz, k, nz, three, (hx, hy, hz), q, r);
                }
                k += 1;
            }
        }
    }
    // The bulge chase leaves the annihilated entries of column k−1 unwritten; they are
    // zero by construction.
    for j in 0..n {
        for i in (j + 2)..n {
            h[(i, j)] = 0.0;
        }
    }
    true
}

/// Columns `k, k+1 (, k+2)` of rows `0..rows` of the column-major `a` (leading dimension
/// `ld`) times the reflection of [`hessenberg_schur`]'s bulge step.
#[allow(clippy::too_many_arguments)]
fn apply_columns(
    a: &mut [f64],
    ld: usize,
    k: usize,
    rows: usize,
    three: bool,
    (hx, hy, hz): (f64, f64, f64),
    q: f64,
    r: f64,
) {
    let (left, right) = a.split_at_mut((k + 1) * ld);
    let c0 = &mut left[k * ld..k * ld + rows];
    if three {
        let (c1, c2) = right.split_at_mut(ld);
        let (c1, c2) = (&mut c1[..rows], &mut c2[..rows]);
        for ((a0, a1), a2) in c0.iter_mut().zip(c1.iter_mut()).zip(c2.iter_mut()) {
            let pp = hx * *a0 + hy * *a1 + hz * *a2;
            *a2 -= pp * r;
            *a1 -= pp * q;
            *a0 -= pp;
        }
    } else {
        let c1 = &mut right[..rows];
        for (a0, a1) in c0.iter_mut().zip(c1.iter_mut()) {
            let pp = hx * *a0 + hy * *a1;
            *a1 -= pp * q;
            *a0 -= pp;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn orthogonality(q: &DMatrix<f64>) -> f64 {
        let n = q.nrows();
        (q.transpose() * q - DMatrix::<f64>::identity(n, n)).norm()
    }

    #[test]
    fn hessenberg_is_an_orthogonal_similarity() {
        let mut r = SplitMix64::new(5);
        for &n in &[1usize, 2, 3, 4, 9, 40] {
            let m = DMatrix::from_fn(n, n, |_, _| r.normal());
            let mut h = m.clone();
            let q = reduce_hessenberg(&mut h, true).unwrap();
            assert!(orthogonality(&q) <= 1e-13 * n as f64, "n={n}");
            let back = &q * &h * q.transpose();
            assert!((back - &m).norm() <= 1e-13 * n as f64 * m.norm(), "n={n}");
            for j in 0..n {
                for i in (j + 2)..n {
                    assert_eq!(h[(i, j)], 0.0);
                }
            }
        }
    }

    #[test]
    fn schur_is_an_orthogonal_similarity_to_a_quasi_triangular_matrix() {
        let mut r = SplitMix64::new(8);
        let lim = SweepLimits {
            deflate_tol: 4.0 * f64::EPSILON,
            per_eigenvalue: 60,
            total: 6000,
        };
        for &n in &[3usize, 5, 17, 64] {
            let m = DMatrix::from_fn(n, n, |_, _| r.normal());
            let mut t = m.clone();
            let mut z = reduce_hessenberg(&mut t, true).unwrap();
            assert!(hessenberg_schur(&mut t, &mut z, lim));
            assert!(orthogonality(&z) <= 1e-13 * n as f64, "n={n}");
            assert!((&z * &t * z.transpose() - &m).norm() <= 1e-13 * n as f64 * m.norm());
            // Quasi-triangular: nothing below the subdiagonal, and no two consecutive
            // nonzero subdiagonal entries.
            for j in 0..n {
                for i in (j + 2)..n {
                    assert_eq!(t[(i, j)], 0.0);
                }
            }
            for k in 1..n - 1 {
                assert!(t[(k, k - 1)] == 0.0 || t[(k + 1, k)] == 0.0, "n={n} k={k}");
            }
        }
    }
}
