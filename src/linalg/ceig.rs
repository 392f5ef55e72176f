//! Eigenvalues (only) of a complex square matrix.
//!
//! The μ lower bound asks for the spectrum of `Δ M` (a few to a few dozen rows) hundreds of
//! times per frequency; a complex Schur decomposition that accumulates its unitary factor
//! does about twice the work this needs. Here no factor is accumulated and each QR step
//! touches only the active (undeflated) window of the Hessenberg matrix, whose eigenvalues
//! do not depend on the entries outside it.
//!
//! Method: scaling by a power of two near the largest entry modulus (exact), unitary
//! (Householder) reduction to upper Hessenberg form, then the single-shift complex QR
//! iteration with an explicit Wilkinson shift (the eigenvalue of the trailing `2×2` of
//! the window nearer its last diagonal entry) applied by Givens rotations, deflation on
//! negligible subdiagonal entries
//! (`|h_{k,k−1}| ≤ ε (|h_{k−1,k−1}| + |h_{kk}|)`, moduli in the `|re| + |im|` norm),
//! exceptional shifts after every 10 stagnant steps, and a hard limit of
//! [`CEIG_MAX_STEPS_PER_EIGENVALUE`] steps per eigenvalue (an error, never a hang).
//!
//! References: G. H. Golub & C. F. Van Loan, *Matrix Computations*, 4th ed., §7.4–7.5
//! (Hessenberg reduction, shifted QR, deflation); B. T. Smith et al., *Matrix Eigensystem
//! Routines — EISPACK Guide*, Springer, 1976 (`comqr`: explicit-shift complex QR and its
//! exceptional shifts).

use super::LinalgError;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Step limit per eigenvalue of the QR iteration.
pub const CEIG_MAX_STEPS_PER_EIGENVALUE: usize = 60;

/// Steps without deflation after which an exceptional shift is used.
const EXCEPTIONAL_EVERY: usize = 10;

/// The `|re| + |im|` modulus (cheap, within `√2` of `|z|`; the deflation test's norm).
fn cabs1(z: Complex64) -> f64 {
    z.re.abs() + z.im.abs()
}

/// Eigenvalues of the complex square matrix `m`, in no particular order.
///
/// # Errors
/// [`LinalgError::NotSquare`], [`LinalgError::NonFinite`], or
/// [`LinalgError::SchurNoConvergence`] if the QR iteration exceeds its step limit.
pub fn complex_eigenvalues(m: &DMatrix<Complex64>) -> Result<Vec<Complex64>, LinalgError> {
    let n = m.nrows();
    if m.ncols() != n {
        return Err(LinalgError::NotSquare {
            rows: n,
            cols: m.ncols(),
        });
    }
    if m.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err(LinalgError::NonFinite);
    }
    let amax = m.iter().fold(0.0f64, |a, z| a.max(cabs1(*z)));
    if n == 0 || amax == 0.0 {
        return Ok(vec![Complex64::new(0.0, 0.0); n]);
    }
    // A power of two near the largest modulus: exact scaling, no overflow in the steps.
    let scale = 2f64.powi(amax.log2().round() as i32);
    let mut h = m.map(|z| z.unscale(scale));
    hessenberg(&mut h);
    let mut eig = hessenberg_eigenvalues(&mut h)?;
    for z in &mut eig {
        *z = z.scale(scale);
    }
    Ok(eig)
}

/// Reduces `h` to upper Hessenberg form by the Householder similarity
/// `H ← (I − 2vv*) H (I − 2vv*)` per column (`‖v‖ = 1`), zeros written explicitly.
fn hessenberg(h: &mut DMatrix<Complex64>) {
    let n = h.nrows();
    let mut v = vec![Complex64::new(0.0, 0.0); n];
    for k in 0..n.saturating_sub(2) {
        let norm = (k + 1..n).map(|i| h[(i, k)].norm_sqr()).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        let x0 = h[(k + 1, k)];
        // α = −e^{j arg x₀} ‖x‖ avoids cancellation in v₁ = x₀ − α.
        let phase = if x0.norm() > 0.0 {
            x0 / x0.norm()
        } else {
            Complex64::new(1.0, 0.0)
        };
        let alpha = -phase * norm;
        for i in k + 1..n {
            v[i] = h[(i, k)];
        }
        v[k + 1] -= alpha;
        let vn = (k + 1..n).map(|i| v[i].norm_sqr()).sum::<f64>().sqrt();
        if vn == 0.0 {
            continue;
        }
        for vi in &mut v[k + 1..n] {
            *vi /= vn;
        }
        // Left: rows k+1.. of columns k..: H ← H − 2 v (v* H).
        for j in k..n {
            let s: Complex64 = (k + 1..n).map(|i| v[i].conj() * h[(i, j)]).sum();
            let s2 = s * 2.0;
            for i in k + 1..n {
                h[(i, j)] -= v[i] * s2;
            }
        }
        // Right: columns k+1.. of every row: H ← H − 2 (H v) v*.
        for i in 0..n {
            let s: Complex64 = (k + 1..n).map(|j| h[(i, j)] * v[j]).sum();
            let s2 = s * 2.0;
            for j in k + 1..n {
                h[(i, j)] -= s2 * v[j].conj();
            }
        }
        h[(k + 1, k)] = alpha;
        for i in k + 2..n {
            h[(i, k)] = Complex64::new(0.0, 0.0);
        }
    }
}

/// `|z|` from `|z|²` where that neither underflows nor overflows (the scaled Hessenberg
/// entries are of order one), else by `hypot`.
fn modulus(z: Complex64) -> f64 {
    let s = z.norm_sqr();
    if s > f64::MIN_POSITIVE && s < f64::MAX {
        s.sqrt()
    } else {
        z.norm()
    }
}

/// The Givens rotation `G = [[c, s], [−s̄, c]]` (`c` real) with `G [a; b] = [r; 0]`.
fn givens(a: Complex64, b: Complex64) -> (f64, Complex64) {
    let (na, nb) = (modulus(a), modulus(b));
    if nb == 0.0 {
        return (1.0, Complex64::new(0.0, 0.0));
    }
    if na == 0.0 {
        return (0.0, b.conj() / nb);
    }
    let r = (na * na + nb * nb).sqrt();
    (na / r, (a / na) * b.conj() / r)
}

/// Eigenvalue of `[[a, b], [c, d]]` nearer `d` (Wilkinson's shift).
fn wilkinson(a: Complex64, b: Complex64, c: Complex64, d: Complex64) -> Complex64 {
    let half = (a - d) * 0.5;
    let disc = (half * half + b * c).sqrt();
    // The two eigenvalues are (a + d)/2 ± disc; the one nearer d.
    let mid = (a + d) * 0.5;
    let (l1, l2) = (mid + disc, mid - disc);
    if (l1 - d).norm_sqr() <= (l2 - d).norm_sqr() {
        l1
    } else {
        l2
    }
}

/// Shifted complex QR on an upper Hessenberg matrix, destroying it.
fn hessenberg_eigenvalues(h: &mut DMatrix<Complex64>) -> Result<Vec<Complex64>, LinalgError> {
    let n = h.nrows();
    let mut eig = vec![Complex64::new(0.0, 0.0); n];
    let mut rot: Vec<(f64, Complex64)> = Vec::with_capacity(n);
    let mut hi = n - 1;
    let mut its = 0usize;
    let mut total = 0usize;
    loop {
        if hi == 0 {
            eig[0] = h[(0, 0)];
            return Ok(eig);
        }
        // Start `l` of the active window: the last negligible subdiagonal entry.
        let mut l = hi;
        while l >= 1 {
            let s = cabs1(h[(l - 1, l - 1)]) + cabs1(h[(l, l)]);
            let s = if s == 0.0 {
                (0..=hi)
                    .map(|i| cabs1(h[(i, i)]))
                    .sum::<f64>()
                    .max(f64::MIN_POSITIVE)
            } else {
                s
            };
            if cabs1(h[(l, l - 1)]) <= f64::EPSILON * s {
                h[(l, l - 1)] = Complex64::new(0.0, 0.0);
                break;
            }
            l -= 1;
        }
        if l == hi {
            eig[hi] = h[(hi, hi)];
            hi -= 1;
            its = 0;
            continue;
        }
        its += 1;
        total += 1;
        if total > CEIG_MAX_STEPS_PER_EIGENVALUE * n {
            return Err(LinalgError::SchurNoConvergence { n });
        }
        let mu = if its % EXCEPTIONAL_EVERY == 0 {
            // EISPACK's exceptional shift: break a cycle with the subdiagonal magnitudes.
            let e = h[(hi, hi - 1)].re.abs()
                + if hi >= 2 {
                    h[(hi - 1, hi - 2)].re.abs()
                } else {
                    0.0
                };
            h[(hi, hi)] + Complex64::new(e, 0.0)
        } else {
            wilkinson(
                h[(hi - 1, hi - 1)],
                h[(hi - 1, hi)],
                h[(hi, hi - 1)],
                h[(hi, hi)],
            )
        };
        // One explicit-shift QR step on the window l..=hi: H − μI = QR, H ← RQ + μI.
        for k in l..=hi {
            h[(k, k)] -= mu;
        }
        rot.clear();
        for k in l..hi {
            let (c, s) = givens(h[(k, k)], h[(k + 1, k)]);
            for j in k..=hi {
                let (x, y) = (h[(k, j)], h[(k + 1, j)]);
                h[(k, j)] = x * c + s * y;
                h[(k + 1, j)] = y * c - s.conj() * x;
            }
            h[(k + 1, k)] = Complex64::new(0.0, 0.0);
            rot.push((c, s));
        }
        for (idx, &(c, s)) in rot.iter().enumerate() {
            let k = l + idx;
            for i in l..=(k + 1).min(hi) {
                let (x, y) = (h[(i, k)], h[(i, k + 1)]);
                h[(i, k)] = x * c + s.conj() * y;
                h[(i, k + 1)] = y * c - s * x;
            }
        }
        for k in l..=hi {
            h[(k, k)] += mu;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn random(rng: &mut SplitMix64, n: usize) -> DMatrix<Complex64> {
        DMatrix::from_fn(n, n, |_, _| Complex64::new(rng.normal(), rng.normal()))
    }

    /// Largest distance from an eigenvalue of `a` to the nearest of `b` (each of `b` used
    /// once).
    fn spectral_distance(a: &[Complex64], b: &[Complex64]) -> f64 {
        let mut left: Vec<Complex64> = b.to_vec();
        let mut worst = 0.0f64;
        for z in a {
            let (k, d) = left
                .iter()
                .enumerate()
                .map(|(k, w)| (k, (z - w).norm()))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .expect("same count");
            worst = worst.max(d);
            left.swap_remove(k);
        }
        worst
    }

    /// Prescribed spectra: `A = S diag(λ) S⁻¹` with a well-conditioned random `S`.
    #[test]
    fn recovers_prescribed_eigenvalues() {
        let mut rng = SplitMix64::new(7);
        for n in [1, 2, 3, 5, 8, 13, 21, 34] {
            let lam: Vec<Complex64> = (0..n)
                .map(|_| Complex64::new(rng.normal(), rng.normal()) * 3.0)
                .collect();
            let s =
                random(&mut rng, n) + DMatrix::identity(n, n) * Complex64::new(3.0 * n as f64, 0.0);
            let si = s.clone().try_inverse().expect("invertible");
            let a = &s * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(lam.clone())) * si;
            let ev = complex_eigenvalues(&a).expect("converges");
            assert_eq!(ev.len(), n);
            let d = spectral_distance(&ev, &lam);
            assert!(d <= 1e-10 * (1.0 + a.norm()), "n = {n}: distance {d}");
        }
    }

    /// Agrees with nalgebra's complex Schur form (an independent implementation) on random
    /// matrices, and the eigenvalues sum to the trace and multiply to the determinant.
    #[test]
    fn agrees_with_schur_trace_and_determinant() {
        let mut rng = SplitMix64::new(8);
        for n in 1..=24 {
            let a = random(&mut rng, n) * Complex64::new(10f64.powi(n as i32 % 5 - 2), 0.0);
            let ev = complex_eigenvalues(&a).expect("converges");
            let schur = nalgebra::linalg::Schur::try_new(a.clone(), f64::EPSILON, 10_000)
                .expect("schur")
                .eigenvalues()
                .expect("complex Schur is triangular");
            let reference: Vec<Complex64> = schur.iter().copied().collect();
            let scale = a.norm();
            assert!(
                spectral_distance(&ev, &reference) <= 1e-9 * scale,
                "n = {n}"
            );
            let tr: Complex64 = ev.iter().sum();
            assert!(
                (tr - a.trace()).norm() <= 1e-11 * scale * n as f64,
                "n = {n}"
            );
            if n <= 12 {
                let det: Complex64 = ev.iter().product();
                let d0 = a.clone().determinant();
                assert!((det - d0).norm() <= 1e-9 * d0.norm().max(1e-300), "n = {n}");
            }
        }
    }

    /// Structured cases: a Jordan-like shift matrix (all eigenvalues 0), a diagonal, a
    /// matrix of zeros, badly scaled entries and a non-finite entry.
    #[test]
    fn edge_cases() {
        let n = 6;
        let mut shift = DMatrix::<Complex64>::zeros(n, n);
        for i in 0..n - 1 {
            shift[(i, i + 1)] = Complex64::new(1.0, 0.0);
        }
        let ev = complex_eigenvalues(&shift).expect("converges");
        assert!(ev.iter().all(|z| z.norm() < 1e-2), "{ev:?}");
        let diag = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(n, |i, _| {
            Complex64::new(i as f64, -(i as f64))
        }));
        let mut ev = complex_eigenvalues(&diag).expect("converges");
        ev.sort_by(|a, b| a.re.total_cmp(&b.re));
        for (i, z) in ev.iter().enumerate() {
            assert_eq!(*z, Complex64::new(i as f64, -(i as f64)));
        }
        assert!(complex_eigenvalues(&DMatrix::zeros(3, 3))
            .expect("zero")
            .iter()
            .all(|z| z.norm() == 0.0));
        let mut big = DMatrix::<Complex64>::identity(4, 4) * Complex64::new(1e200, 0.0);
        big[(0, 3)] = Complex64::new(1e200, 1e200);
        assert!(complex_eigenvalues(&big)
            .expect("scaled")
            .iter()
            .all(|z| (z.re - 1e200).abs() <= 1e188 && z.im.abs() <= 1e188));
        let mut bad = DMatrix::<Complex64>::identity(3, 3);
        bad[(1, 2)] = Complex64::new(f64::NAN, 0.0);
        assert_eq!(complex_eigenvalues(&bad), Err(LinalgError::NonFinite));
        assert!(matches!(
            complex_eigenvalues(&DMatrix::zeros(2, 3)),
            Err(LinalgError::NotSquare { .. })
        ));
    }
}
