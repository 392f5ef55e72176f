//! Eigenvalues (only) of a real square matrix.
//!
//! Computes the spectrum `λ(M)` without Schur vectors, which is what stability tests and
//! the Hamiltonian test of the H∞ norm need; it is several times cheaper than a full real
//! Schur decomposition because each double-shift QR sweep touches only the active
//! (undeflated) window of the Hessenberg matrix and no orthogonal factor is accumulated.
//!
//! Method: exact power-of-two balancing (Parlett & Reinsch), orthogonal reduction to upper
//! Hessenberg form, then the implicit double-shift QR iteration of Francis with deflation on
//! negligible subdiagonal entries (`|h_{k,k−1}| ≤ eps·(|h_{k−1,k−1}| + |h_{kk}|)`),
//! Wilkinson's ad-hoc exceptional shifts after every 10 stagnant sweeps, and a hard limit
//! of [`EIG_MAX_SWEEPS_PER_EIGENVALUE`] sweeps per eigenvalue (an error, never a hang).
//!
//! References: J. G. F. Francis, "The QR transformation, parts I and II", Computer J. 4,
//! 1961–62; R. S. Martin, G. Peters & J. H. Wilkinson, "The QR algorithm for real
//! Hessenberg matrices", Numer. Math. 14, 1970 (EISPACK `hqr`); G. H. Golub &
//! C. F. Van Loan, *Matrix Computations*, 4th ed., §7.5.

use super::LinalgError;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Sweep limit per eigenvalue of the QR iteration.
pub const EIG_MAX_SWEEPS_PER_EIGENVALUE: usize = 60;

/// `|a|` with the sign of `b`.
fn sign(a: f64, b: f64) -> f64 {
    if b >= 0.0 {
        a.abs()
    } else {
        -a.abs()
    }
}

/// Eigenvalues of `m` (complex pairs as `λ`, `λ̄`, in no particular order).
///
/// # Errors
/// [`LinalgError::NotSquare`], [`LinalgError::NonFinite`], or
/// [`LinalgError::SchurNoConvergence`] if the QR iteration exceeds its sweep limit.
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex64>, LinalgError> {
    let n = super::square_finite(m)?;
    if n == 0 {
        return Ok(Vec::new());
    }
    let mut b = m.clone();
    crate::linalg::balance(&mut b);
    let h = if n > 2 {
        nalgebra::linalg::Hessenberg::new(b).unpack_h()
    } else {
        b
    };
    hessenberg_eigenvalues(&h)
}

/// [`eigenvalues`], and where its iteration does not converge, the eigenvalues of the real
/// Schur form of the balanced matrix ([`super::schur::eigenvalues`]: nalgebra's Francis QR,
/// then the LAPACK-style iteration with exceptional shifts and the Ahues–Tisseur deflation
/// test of `linalg::hqr`).
///
/// The iteration of [`eigenvalues`] (EISPACK `hqr`'s deflation test, a hard sweep limit)
/// gives up on some state matrices of designs with high-order notch weights (the 68×68
/// closed loops and a 34×34 generalized plant of the ride plant with such weights,
/// `tests/data/linalg/notched_closed_loop_n34.json`), whose spectra hold nearly defective
/// clusters. Where it converges, the result is that of [`eigenvalues`], bit for bit.
///
/// # Errors
/// Those of [`eigenvalues`] other than [`LinalgError::SchurNoConvergence`], or those of
/// [`super::schur::eigenvalues`].
pub fn eigenvalues_or_schur(m: &DMatrix<f64>) -> Result<Vec<Complex64>, LinalgError> {
    match eigenvalues(m) {
        Err(LinalgError::SchurNoConvergence { .. }) => super::schur::eigenvalues(m),
        r => r,
    }
}

/// Leading dimension of the QR iteration's copy of an `n×n` matrix: `n` rounded up to an
/// odd number.
fn padded_leading_dim(n: usize) -> usize {
    n | 1
}

/// Francis double-shift QR on an upper Hessenberg matrix.
///
/// The iteration works on a copy whose leading dimension is odd ([`padded_leading_dim`]):
/// its row sweeps step through the columns, and with a stride of `2^k · 8` bytes every
/// column maps to the same cache sets (at `n = 512`, a 512×512 Hamiltonian of a 256-state
/// closed loop, the sweeps ran 3.7× slower than at `n = 520`). The arithmetic, and so every
/// eigenvalue, is the same for any leading dimension.
fn hessenberg_eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex64>, LinalgError> {
    let n = m.nrows();
    let ld = padded_leading_dim(n);
    let mut hs = vec![0.0; ld * n];
    for (j, col) in m.as_slice().chunks_exact(n.max(1)).enumerate().take(n) {
        hs[j * ld..j * ld + n].copy_from_slice(col);
    }
    let at = |i: usize, j: usize| i + j * ld;
    let mut eig = vec![Complex64::new(0.0, 0.0); n];
    let mut anorm = 0.0;
    for j in 0..n {
        for i in 0..n.min(j + 2) {
            anorm += hs[at(i, j)].abs();
        }
    }
    if anorm == 0.0 {
        return Ok(eig);
    }
    // Accumulated exceptional shift.
    let mut shift_acc = 0.0;
    let mut hi = n as isize - 1;
    let mut total_sweeps = 0usize;
    while hi >= 0 {
        let nn = hi as usize;
        let mut its = 0usize;
        loop {
            // Find the start `l` of the active block: a negligible subdiagonal entry.
            let mut l = nn;
            while l >= 1 {
                let mut s = hs[at(l - 1, l - 1)].abs() + hs[at(l, l)].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if hs[at(l, l - 1)].abs() <= f64::EPSILON * s {
                    hs[at(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let x = hs[at(nn, nn)];
            if l == nn {
                eig[nn] = Complex64::new(x + shift_acc, 0.0);
                hi -= 1;
                break;
            }
            let y = hs[at(nn - 1, nn - 1)];
            let w = hs[at(nn, nn - 1)] * hs[at(nn - 1, nn)];
            if l == nn - 1 {
                // Trailing 2×2 block.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                let xs = x + shift_acc;
                if q >= 0.0 {
                    let z = p + sign(z, p);
                    let second = if z != 0.0 { xs - w / z } else { xs + z };
                    eig[nn - 1] = Complex64::new(xs + z, 0.0);
                    eig[nn] = Complex64::new(second, 0.0);
                } else {
                    eig[nn - 1] = Complex64::new(xs + p, z);
                    eig[nn] = Complex64::new(xs + p, -z);
                }
                hi -= 2;
                break;
            }
            total_sweeps += 1;
            if its >= EIG_MAX_SWEEPS_PER_EIGENVALUE
                || total_sweeps > EIG_MAX_SWEEPS_PER_EIGENVALUE * n
            {
                return Err(LinalgError::SchurNoConvergence { n });
            }
            let (mut x, mut y, mut w) = (x, y, w);
            if its > 0 && its % 10 == 0 {
                // Exceptional shift.
                shift_acc += x;
                for i in 0..=nn {
                    hs[at(i, i)] -= x;
                }
                let s = hs[at(nn, nn - 1)].abs() + hs[at(nn - 1, nn - 2)].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            // Look for two consecutive small subdiagonal entries; form the first column of
            // (H − σ1 I)(H − σ2 I) there.
            let mut m = nn - 2;
            let (mut p, mut q, mut r);
            loop {
                let z = hs[at(m, m)];
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / hs[at(m + 1, m)] + hs[at(m, m + 1)];
                q = hs[at(m + 1, m + 1)] - z - rr - ss;
                r = hs[at(m + 2, m + 1)];
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let u = hs[at(m, m - 1)].abs() * (q.abs() + r.abs());
                let v =
                    p.abs() * (hs[at(m - 1, m - 1)].abs() + z.abs() + hs[at(m + 1, m + 1)].abs());
                if u <= f64::EPSILON * v {
                    break;
                }
                m -= 1;
            }
            for i in (m + 2)..=nn {
                hs[at(i, i - 2)] = 0.0;
                if i != m + 2 {
                    hs[at(i, i - 3)] = 0.0;
                }
            }
            // Double-shift QR sweep on rows/columns m..=nn of the active block l..=nn.
            let mut k = m;
            while k < nn {
                let mut xk = 0.0;
                if k != m {
                    p = hs[at(k, k - 1)];
                    q = hs[at(k + 1, k - 1)];
                    r = if k != nn - 1 {
                        hs[at(k + 2, k - 1)]
                    } else {
                        0.0
                    };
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
                            hs[at(k, k - 1)] = -hs[at(k, k - 1)];
                        }
                    } else {
                        hs[at(k, k - 1)] = -s * xk;
                    }
                    p += s;
                    let (hx, hy, hz) = (p / s, q / s, r / s);
                    q /= p;
                    r /= p;
                    if k != nn - 1 {
                        for j in k..=nn {
                            let c = j * ld + k;
                            let col = &mut hs[c..c + 3];
                            let pp = col[0] + q * col[1] + r * col[2];
                            col[2] -= pp * hz;
                            col[1] -= pp * hy;
                            col[0] -= pp * hx;
                        }
                    } else {
                        for j in k..=nn {
                            let c = j * ld + k;
                            let col = &mut hs[c..c + 2];
                            let pp = col[0] + q * col[1];
                            col[1] -= pp * hy;
                            col[0] -= pp * hx;
                        }
                    }
                    let imax = nn.min(k + 3);
                    let (c0, c1) = (k * ld, (k + 1) * ld);
                    if k != nn - 1 {
                        let c2 = (k + 2) * ld;
                        for i in l..=imax {
                            let pp = hx * hs[c0 + i] + hy * hs[c1 + i] + hz * hs[c2 + i];
                            hs[c2 + i] -= pp * r;
                            hs[c1 + i] -= pp * q;
                            hs[c0 + i] -= pp;
                        }
                    } else {
                        for i in l..=imax {
                            let pp = hx * hs[c0 + i] + hy * hs[c1 + i];
                            hs[c1 + i] -= pp * q;
                            hs[c0 + i] -= pp;
                        }
                    }
                }
                k += 1;
            }
        }
    }
    Ok(eig)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Every eigenvalue in `a` has a partner in `b` within `tol` (and counts agree).
    fn same_spectrum(a: &[Complex64], b: &[Complex64], tol: f64) {
        assert_eq!(a.len(), b.len());
        let mut used = vec![false; b.len()];
        for x in a {
            let (mut best, mut bi) = (f64::INFINITY, 0);
            for (i, y) in b.iter().enumerate() {
                if !used[i] && (x - y).norm() < best {
                    best = (x - y).norm();
                    bi = i;
                }
            }
            assert!(best <= tol, "eigenvalue {x} unmatched ({best:e})");
            used[bi] = true;
        }
    }

    #[test]
    fn matches_schur_on_random_matrices() {
        let mut r = SplitMix64::new(17);
        for &n in &[1usize, 2, 3, 7, 30, 64, 90] {
            let m = DMatrix::from_fn(n, n, |_, _| r.normal());
            let ours = eigenvalues(&m).unwrap();
            let reference: Vec<Complex64> = nalgebra::linalg::Schur::new(m.clone())
                .complex_eigenvalues()
                .iter()
                .copied()
                .collect();
            same_spectrum(&ours, &reference, 1e-9 * m.norm());
            // Trace and determinant-free identities: Σλ = trace(M).
            let sum: Complex64 = ours.iter().sum();
            assert!((sum.re - m.trace()).abs() <= 1e-10 * n as f64 * m.norm());
            assert!(sum.im.abs() <= 1e-10 * n as f64 * m.norm());
        }
    }

    #[test]
    fn schur_fallback_where_the_iteration_stalls() {
        // A notched-weight generalized plant (tests/data/linalg/README.md): the iteration
        // of `eigenvalues` gives up, `eigenvalues_or_schur` returns the Schur form's.
        let m = crate::testkit::notched_closed_loop_n34();
        assert!(matches!(
            eigenvalues(&m),
            Err(LinalgError::SchurNoConvergence { n: 34 })
        ));
        let got = eigenvalues_or_schur(&m).unwrap();
        assert_eq!(got, crate::linalg::schur::eigenvalues(&m).unwrap());
        let sum: Complex64 = got.iter().sum();
        assert!((sum.re - m.trace()).abs() <= 1e-9 * m.norm());
        // Where `eigenvalues` converges, the result is its own, bit for bit.
        let r = DMatrix::from_fn(12, 12, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
        assert_eq!(eigenvalues_or_schur(&r).unwrap(), eigenvalues(&r).unwrap());
    }

    #[test]
    fn hard_cases() {
        // Cyclic permutation: eigenvalues are the n-th roots of unity (stalls unshifted QR).
        let n = 6;
        let p = DMatrix::from_fn(n, n, |i, j| if i == (j + 1) % n { 1.0 } else { 0.0 });
        let roots: Vec<Complex64> = (0..n)
            .map(|k| Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * k as f64 / n as f64))
            .collect();
        same_spectrum(&eigenvalues(&p).unwrap(), &roots, 1e-12);
        // Zero matrix, and a Hamiltonian with eigenvalues ±j, ±2j.
        assert!(eigenvalues(&DMatrix::zeros(4, 4))
            .unwrap()
            .iter()
            .all(|l| l.norm() == 0.0));
        let h = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, -2.0, 0.0,
            ],
        );
        let expect = [
            Complex64::new(0.0, 1.0),
            Complex64::new(0.0, -1.0),
            Complex64::new(0.0, 2.0),
            Complex64::new(0.0, -2.0),
        ];
        same_spectrum(&eigenvalues(&h).unwrap(), &expect, 1e-14);
        assert!(matches!(
            eigenvalues(&DMatrix::from_element(2, 2, f64::NAN)),
            Err(LinalgError::NonFinite)
        ));
    }
}
