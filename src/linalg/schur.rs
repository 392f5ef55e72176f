//! Real Schur form with 1×1/2×2 block bookkeeping, and its reordering.
//!
//! For a real square `M` the real Schur form is `M = Q T Qᵀ` with `Q` orthogonal and `T`
//! upper quasi-triangular: 1×1 diagonal blocks carry real eigenvalues, 2×2 blocks carry
//! complex-conjugate pairs. [`RealSchur::new`] takes nalgebra's Francis QR result (or,
//! where that iteration does not converge, that of `linalg::hqr`), splits
//! any 2×2 block whose eigenvalues are real (so that every 2×2 block holds a complex pair)
//! and records the block partition. [`RealSchur::reorder`] then moves the blocks whose
//! eigenvalues satisfy a predicate to the top-left by swapping adjacent blocks, which
//! yields an orthonormal basis `Q[:, ..k]` of the invariant subspace of those eigenvalues.
//!
//! Swapping adjacent blocks `[T11 T12; 0 T22]` (sizes `p`, `q`) solves the small Sylvester
//! equation `T11 X − X T22 = −T12`, so that the columns of `[X; I]` span the invariant
//! subspace of `T22`; an orthogonal `G` from the QR factorization of `[X; I]` gives
//! `Gᵀ [T11 T12; 0 T22] G = [T22' *; E T11']`, and the swap is accepted only if
//! `‖E‖` is at the level of rounding (`≤ 100·eps·‖T‖`), exactly as the direct swapping
//! of Bai & Demmel.
//!
//! References: Z. Bai & J. W. Demmel, "On swapping diagonal blocks in real Schur form",
//! Linear Algebra Appl. 186 (1993) 73–95; G. H. Golub & C. F. Van Loan, *Matrix
//! Computations*, 4th ed., §7.6.2 (ordering the Schur form), §7.4.1.

use super::LinalgError;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Maximum Francis QR sweeps per eigenvalue passed to nalgebra.
const SCHUR_MAX_ITER_PER_DIM: usize = 60;

/// A real Schur decomposition `M = Q T Qᵀ` with its diagonal-block partition.
#[derive(Debug, Clone)]
pub struct RealSchur {
    /// Orthogonal factor.
    pub q: DMatrix<f64>,
    /// Upper quasi-triangular factor; every 2×2 diagonal block holds a complex pair.
    pub t: DMatrix<f64>,
    /// Block sizes (1 or 2) from the top-left corner down.
    pub blocks: Vec<usize>,
}

/// Eigenvalue(s) of a 1×1 or 2×2 diagonal block starting at `k`.
fn block_eigs(t: &DMatrix<f64>, k: usize, size: usize) -> (Complex64, Complex64) {
    if size == 1 {
        let l = Complex64::new(t[(k, k)], 0.0);
        return (l, l);
    }
    let (a, b, c, d) = (t[(k, k)], t[(k, k + 1)], t[(k + 1, k)], t[(k + 1, k + 1)]);
    let half_tr = 0.5 * (a + d);
    let disc = 0.25 * (a - d) * (a - d) + b * c;
    if disc >= 0.0 {
        let s = disc.sqrt();
        (
            Complex64::new(half_tr + s, 0.0),
            Complex64::new(half_tr - s, 0.0),
        )
    } else {
        let s = (-disc).sqrt();
        (Complex64::new(half_tr, s), Complex64::new(half_tr, -s))
    }
}

/// Applies the plane rotation `[c s; -s c]` acting on coordinates `i`, `i+1` as a
/// similarity `T ← Gᵀ T G`, `Q ← Q G`, for a quasi-triangular `T` (rows `i, i+1` vanish
/// left of column `i`, columns `i, i+1` below row `i+1`).
fn rotate(t: &mut DMatrix<f64>, q: &mut DMatrix<f64>, i: usize, c: f64, s: f64) {
    let n = t.nrows();
    for j in i..n {
        let (x, y) = (t[(i, j)], t[(i + 1, j)]);
        t[(i, j)] = c * x - s * y;
        t[(i + 1, j)] = s * x + c * y;
    }
    for r in 0..(i + 2).min(n) {
        let (x, y) = (t[(r, i)], t[(r, i + 1)]);
        t[(r, i)] = c * x - s * y;
        t[(r, i + 1)] = s * x + c * y;
    }
    for r in 0..n {
        let (x, y) = (q[(r, i)], q[(r, i + 1)]);
        q[(r, i)] = c * x - s * y;
        q[(r, i + 1)] = s * x + c * y;
    }
}

/// Random orthogonal similarities tried when [`super::hqr`] exhausts its budget too.
const SCHUR_RESTARTS: usize = 2;

/// From this order on, [`super::hqr`] (with aggressive early deflation) goes first: there
/// it is faster than nalgebra's iteration — 1.15–1.3× at 192–256, 1.6× at 384 and 4.6×
/// at 512, where nalgebra's row sweeps also suffer the cache-set aliasing of a `2^k`
/// leading dimension (random and Hamiltonian matrices, timed in pairs); below it
/// nalgebra's keeps the decompositions the project's reference outputs were computed
/// with.
const HQR_FIRST_MIN_DIM: usize = 192;

/// `M = Q T Qᵀ`: below order [`HQR_FIRST_MIN_DIM`] nalgebra's Francis double-shift QR
/// first, then, if it does not converge, our LAPACK-style iteration
/// [`super::hqr::real_schur`]; from that order on the other way round.
///
/// nalgebra's iteration (`Schur::try_new` with deflation at 4ε and a budget of
/// [`SCHUR_MAX_ITER_PER_DIM`] sweeps per dimension) is kept as the first attempt so that
/// every matrix on which it converges gets exactly the decomposition it always got (the
/// project's reference outputs depend on it bit for bit). It has no exceptional shifts,
/// so it can cycle (the cyclic shifts of order 6 and 8 in the tests never deflate). The
/// fallback is the small-bulge double-shift QR of LAPACK `dlahqr` (exceptional shifts
/// after 10, 20, … steps without a deflation, the Ahues–Tisseur deflation test,
/// `30·max(10, n)` steps per deflation; Golub & Van Loan §7.5), with aggressive early
/// deflation on windows of 60 rows or more, which makes it the faster one on large
/// matrices.
///
/// Earlier versions retried nalgebra on random orthogonal similarities and then with a
/// deflation tolerance relaxed to 256ε. The relaxed tolerance perturbs the eigenvalues
/// by more than a backward-stable iteration does, and with exceptional shifts in the
/// fallback no matrix seen so far needs it, so it is gone. The random similarities are
/// kept, now for [`super::hqr`], in case it too exhausts its budget (not seen on any
/// matrix so far): up to [`SCHUR_RESTARTS`] similarities `M' = Wᵀ M W`, `W = H₁ H₂` a
/// product of two Householder reflections from random vectors (fixed seeds,
/// [`crate::rng::SplitMix64`]); `M' = Q' T Q'ᵀ` gives `M = (W Q') T (W Q')ᵀ`.
///
/// # Errors
/// [`LinalgError::SchurNoConvergence`] if every attempt fails.
fn francis_with_restarts(m: &DMatrix<f64>) -> Result<(DMatrix<f64>, DMatrix<f64>), LinalgError> {
    let n = m.nrows();
    if n >= HQR_FIRST_MIN_DIM {
        if let Some(qt) = super::hqr::real_schur(m) {
            return Ok(qt);
        }
    }
    let max_iter = SCHUR_MAX_ITER_PER_DIM * n.max(10);
    if let Some(s) = nalgebra::linalg::Schur::try_new(m.clone(), 4.0 * f64::EPSILON, max_iter) {
        return Ok(s.unpack());
    }
    if n < HQR_FIRST_MIN_DIM {
        if let Some(qt) = super::hqr::real_schur(m) {
            return Ok(qt);
        }
    }
    let mut rng = crate::rng::SplitMix64::new(0x5c4u64);
    for _ in 0..SCHUR_RESTARTS {
        let mut w = DMatrix::<f64>::identity(n, n);
        for _ in 0..2 {
            let v = nalgebra::DVector::<f64>::from_fn(n, |_, _| rng.normal());
            let vv = v.norm_squared();
            if vv > 0.0 {
                let wv = &w * &v;
                w -= (2.0 / vv) * wv * v.transpose();
            }
        }
        let mp = w.transpose() * m * &w;
        if let Some((q, t)) = super::hqr::real_schur(&mp) {
            return Ok((w * q, t));
        }
    }
    Err(LinalgError::SchurNoConvergence { n })
}

/// Eigenvalues of a real square matrix: the real Schur form ([`RealSchur::new`]) of the
/// balanced matrix `D⁻¹ M D` ([`super::balance`], a diagonal similarity, so the spectrum
/// is that of `M`).
///
/// A backward-stable QR iteration gives each eigenvalue with an error of about
/// `κ(λ) · ε · ‖M‖`, `κ(λ)` its condition number. Closed loops of a flexible vehicle and a
/// μ controller have `‖M‖ ≈ 10¹²` from the units alone (stiff beam states against slow
/// controller states); balancing brings `‖M‖` to ≈ 10⁴ and the error of a lightly damped
/// pole from ≈ 1 1/s to ≈ 10⁻¹⁰ 1/s, which decides whether a closed loop is stable
/// (Parlett & Reinsch 1969; LAPACK `dgeev` balances for the same reason).
///
/// # Errors
/// Those of [`RealSchur::new`].
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex64>, LinalgError> {
    let mut b = m.clone();
    super::balance(&mut b);
    Ok(RealSchur::new(&b)?.eigenvalues())
}

impl RealSchur {
    /// Real Schur decomposition of `m`.
    ///
    /// # Errors
    /// [`LinalgError::NotSquare`], [`LinalgError::NonFinite`], or
    /// [`LinalgError::SchurNoConvergence`] if the QR iteration does not converge.
    pub fn new(m: &DMatrix<f64>) -> Result<Self, LinalgError> {
        let n = super::square_finite(m)?;
        if n == 0 {
            return Ok(Self {
                q: DMatrix::zeros(0, 0),
                t: DMatrix::zeros(0, 0),
                blocks: Vec::new(),
            });
        }
        let (mut q, mut t) = francis_with_restarts(m)?;
        let scale = t.norm().max(f64::MIN_POSITIVE);
        let mut blocks = Vec::with_capacity(n);
        let mut k = 0;
        while k < n {
            if k + 1 == n || t[(k + 1, k)].abs() <= f64::EPSILON * scale {
                if k + 1 < n {
                    t[(k + 1, k)] = 0.0;
                }
                blocks.push(1);
                k += 1;
                continue;
            }
            let (l1, _) = block_eigs(&t, k, 2);
            if l1.im != 0.0 {
                blocks.push(2);
                k += 2;
                continue;
            }
            // Real pair in a 2×2 block [a b; c d]: rotate an eigenvector of l1 onto e1.
            // Both (b, l1 − a) and (l1 − d, c) are eigenvectors; the longer one is free of
            // cancellation (when l1 ≈ a, l1 − a is rounding noise against b).
            let (a, b, c, d) = (t[(k, k)], t[(k, k + 1)], t[(k + 1, k)], t[(k + 1, k + 1)]);
            let (first, second) = ((b, l1.re - a), (l1.re - d, c));
            let (mut v1, mut v2) = if first.0.hypot(first.1) >= second.0.hypot(second.1) {
                first
            } else {
                second
            };
            let nv = v1.hypot(v2);
            if nv == 0.0 {
                v1 = 1.0;
                v2 = 0.0;
            } else {
                v1 /= nv;
                v2 /= nv;
            }
            // G = [v1 -v2; v2 v1] has first column v.
            rotate(&mut t, &mut q, k, v1, -v2);
            t[(k + 1, k)] = 0.0;
            blocks.push(1);
            blocks.push(1);
            k += 2;
        }
        for j in 0..n {
            for i in (j + 2)..n {
                t[(i, j)] = 0.0;
            }
        }
        Ok(Self { q, t, blocks })
    }

    /// Eigenvalues in the order of the diagonal blocks (pairs as `λ`, `λ̄`).
    pub fn eigenvalues(&self) -> Vec<Complex64> {
        let mut out = Vec::with_capacity(self.t.nrows());
        let mut k = 0;
        for &s in &self.blocks {
            let (l1, l2) = block_eigs(&self.t, k, s);
            out.push(l1);
            if s == 2 {
                out.push(l2);
            }
            k += s;
        }
        out
    }

    /// Start index of every diagonal block.
    fn block_starts(&self) -> Vec<usize> {
        let mut starts = Vec::with_capacity(self.blocks.len());
        let mut k = 0;
        for &s in &self.blocks {
            starts.push(k);
            k += s;
        }
        starts
    }

    /// The eigenvalue `λ` of diagonal block `b` (the one with `Im λ ≥ 0` of a pair) with
    /// its right eigenvector `z` of `T` (`T z = λ z`) and its left one `w` (`wᵀ T = λ wᵀ`),
    /// in Schur coordinates (those of `M` are `Q z` and `Q w`), by back and forward
    /// substitution through the quasi-triangular `T` in `O(n²)` (LAPACK `dtrevc`'s method;
    /// Golub & Van Loan §7.6.4). A singular diagonal block `T_jj − λI` (a repeated
    /// eigenvalue) is perturbed by `ε‖T‖` as `dtrevc` does. `None` for a block index out
    /// of range or a non-finite result.
    pub fn eigenvectors(
        &self,
        b: usize,
    ) -> Option<(
        Complex64,
        nalgebra::DVector<Complex64>,
        nalgebra::DVector<Complex64>,
    )> {
        let starts = self.block_starts();
        let (&k, &s) = (starts.get(b)?, self.blocks.get(b)?);
        let n = self.t.nrows();
        let t = &self.t;
        let (l1, l2) = block_eigs(t, k, s);
        let lam = if l1.im >= 0.0 { l1 } else { l2 };
        let c = |x: f64| Complex64::new(x, 0.0);
        let small = f64::EPSILON * t.norm().max(f64::MIN_POSITIVE);
        // Solves (B − λI) x = r for a 1×1 or 2×2 real block B at `j` (transposed when
        // `tr`), perturbing a singular pivot.
        let solve = |j: usize, sz: usize, r: &[Complex64], tr: bool| -> [Complex64; 2] {
            let e = |i: usize, l: usize| {
                if tr {
                    t[(j + l, j + i)]
                } else {
                    t[(j + i, j + l)]
                }
            };
            if sz == 1 {
                let mut d = c(e(0, 0)) - lam;
                if d.norm() < small {
                    d = c(small);
                }
                [r[0] / d, c(0.0)]
            } else {
                let (a, b2, c2, d) = (c(e(0, 0)) - lam, c(e(0, 1)), c(e(1, 0)), c(e(1, 1)) - lam);
                let mut det = a * d - b2 * c2;
                if det.norm() < small * small.max(1.0) {
                    det = c(small);
                }
                [(d * r[0] - b2 * r[1]) / det, (a * r[1] - c2 * r[0]) / det]
            }
        };
        // Eigenvectors of the block itself.
        let (mut z, mut w) = (
            nalgebra::DVector::from_element(n, c(0.0)),
            nalgebra::DVector::from_element(n, c(0.0)),
        );
        if s == 1 {
            z[k] = c(1.0);
            w[k] = c(1.0);
        } else {
            let (a, b2, c2, d) = (t[(k, k)], t[(k, k + 1)], t[(k + 1, k)], t[(k + 1, k + 1)]);
            // (B − λI) z = 0 and (Bᵀ − λI) w = 0, from the longer of the two candidate rows.
            let (za, zb) = ((c(b2), lam - a), (lam - d, c(c2)));
            let zz = if za.0.norm() + za.1.norm() >= zb.0.norm() + zb.1.norm() {
                za
            } else {
                zb
            };
            z[k] = zz.0;
            z[k + 1] = zz.1;
            let (wa, wb) = ((c(c2), lam - a), (lam - d, c(b2)));
            let ww = if wa.0.norm() + wa.1.norm() >= wb.0.norm() + wb.1.norm() {
                wa
            } else {
                wb
            };
            w[k] = ww.0;
            w[k + 1] = ww.1;
        }
        // Right: blocks above b, bottom to top.
        for (&st, &sz) in starts.iter().zip(&self.blocks).take(b).rev() {
            let mut r = [c(0.0); 2];
            for (i, ri) in r.iter_mut().enumerate().take(sz) {
                let mut acc = c(0.0);
                for l in (st + sz)..(k + s) {
                    acc += z[l] * t[(st + i, l)];
                }
                *ri = -acc;
            }
            let x = solve(st, sz, &r, false);
            z[st] = x[0];
            if sz == 2 {
                z[st + 1] = x[1];
            }
        }
        // Left (Tᵀ w = λ w): blocks below b, top to bottom.
        for (&st, &sz) in starts.iter().zip(&self.blocks).skip(b + 1) {
            let mut r = [c(0.0); 2];
            for (i, ri) in r.iter_mut().enumerate().take(sz) {
                let mut acc = c(0.0);
                for l in k..st {
                    acc += w[l] * t[(l, st + i)];
                }
                *ri = -acc;
            }
            let x = solve(st, sz, &r, true);
            w[st] = x[0];
            if sz == 2 {
                w[st + 1] = x[1];
            }
        }
        (z.iter().chain(w.iter()).all(|x| x.is_finite())).then_some((lam, z, w))
    }

    /// Moves every block whose eigenvalue satisfies `select` to the top-left, keeping the
    /// relative order within each group. Returns the number of leading eigenvalues
    /// (counting a complex pair as two) that satisfy `select`.
    ///
    /// # Errors
    /// [`LinalgError::SwapFailed`] if a swap would perturb `T` by more than rounding
    /// (eigenvalues of two adjacent blocks too close to be separated).
    pub fn reorder<F: Fn(Complex64) -> bool>(&mut self, select: F) -> Result<usize, LinalgError> {
        let nb = self.blocks.len();
        let mut starts = Vec::with_capacity(nb);
        let mut k = 0;
        for &s in &self.blocks {
            starts.push(k);
            k += s;
        }
        let sel: Vec<bool> = self
            .blocks
            .iter()
            .zip(&starts)
            .map(|(&s, &st)| select(block_eigs(&self.t, st, s).0))
            .collect();
        // Work on a list of (size, selected) and bubble selected blocks upwards.
        let mut list: Vec<(usize, bool)> = self.blocks.iter().copied().zip(sel).collect();
        let tnorm = self.t.norm();
        let mut target = 0usize; // first block index not yet occupied by a selected block
        for idx in 0..nb {
            if !list[idx].1 {
                continue;
            }
            let mut cur = idx;
            while cur > target {
                let pos: usize = list[..cur - 1].iter().map(|b| b.0).sum();
                let (p, qs) = (list[cur - 1].0, list[cur].0);
                self.swap(pos, p, qs, tnorm)?;
                list.swap(cur - 1, cur);
                cur -= 1;
            }
            target += 1;
        }
        self.blocks = list.iter().map(|b| b.0).collect();
        Ok(list.iter().filter(|b| b.1).map(|b| b.0).sum())
    }

    /// Swaps the adjacent diagonal blocks of sizes `p` (at `k`) and `q` (at `k + p`);
    /// `tnorm` is `‖T‖_F` (invariant under the orthogonal similarities).
    pub(crate) fn swap(
        &mut self,
        k: usize,
        p: usize,
        q: usize,
        tnorm: f64,
    ) -> Result<(), LinalgError> {
        let n = self.t.nrows();
        let m = p + q;
        if p == 1 && q == 1 {
            // Rotate the eigenvector of t22, (t12, t22 − t11), onto e1.
            let (t11, t12, t22) = (self.t[(k, k)], self.t[(k, k + 1)], self.t[(k + 1, k + 1)]);
            let (v1, v2) = (t12, t22 - t11);
            let nv = v1.hypot(v2);
            if nv == 0.0 {
                return Ok(());
            }
            rotate(&mut self.t, &mut self.q, k, v1 / nv, -v2 / nv);
            self.t[(k + 1, k)] = 0.0;
            return Ok(());
        }
        let t11 = self.t.view((k, k), (p, p)).into_owned();
        let t12 = self.t.view((k, k + p), (p, q)).into_owned();
        let t22 = self.t.view((k + p, k + p), (q, q)).into_owned();
        // Solve T11 X − X T22 = −T12 via the Kronecker form (at most 4×4).
        let kron = super::sylvester_kron(&t11, &t22, -1.0);
        let rhs = DMatrix::from_fn(p * q, 1, |r, _| -t12[(r % p, r / p)]);
        let x = kron
            .lu()
            .solve(&rhs)
            .ok_or(LinalgError::SwapFailed { index: k })?;
        // Basis [X; I] completed to a square nonsingular matrix, then orthogonalized.
        let mut basis = DMatrix::<f64>::zeros(m, m);
        for j in 0..q {
            for i in 0..p {
                basis[(i, j)] = x[(i + j * p, 0)];
            }
            basis[(p + j, j)] = 1.0;
        }
        for i in 0..p {
            basis[(i, q + i)] = 1.0;
        }
        let g = basis.qr().q();
        // Rows k..k+m are zero left of column k; columns k..k+m are zero below row k+m.
        let rows = self.t.view((k, k), (m, n - k)).into_owned();
        self.t
            .view_mut((k, k), (m, n - k))
            .copy_from(&(g.transpose() * rows));
        let cols = self.t.view((0, k), (k + m, m)).into_owned();
        self.t.view_mut((0, k), (k + m, m)).copy_from(&(cols * &g));
        let qc = self.q.columns(k, m).into_owned();
        self.q.columns_mut(k, m).copy_from(&(qc * &g));
        let e = self.t.view((k + q, k), (p, q)).norm();
        if e > 100.0 * f64::EPSILON * tnorm.max(f64::MIN_POSITIVE) {
            return Err(LinalgError::SwapFailed { index: k });
        }
        self.t.view_mut((k + q, k), (p, q)).fill(0.0);
        for j in k..k + m {
            for i in (j + 2)..(k + m) {
                self.t[(i, j)] = 0.0;
            }
        }
        if q == 1 {
            self.t[(k + 1, k)] = 0.0;
        }
        if p == 1 {
            self.t[(k + q, k + q - 1)] = 0.0;
        }
        Ok(())
    }
}

/// Ordered real Schur form `M = Q T Qᵀ` with the eigenvalues of negative real part
/// (strictly below `-tol`) first. Returns the decomposition and the dimension of the
/// stable invariant subspace, spanned by `Q[:, ..k]`.
///
/// # Errors
/// As [`RealSchur::new`] and [`RealSchur::reorder`].
pub fn ordered_schur_stable(m: &DMatrix<f64>, tol: f64) -> Result<(RealSchur, usize), LinalgError> {
    let mut s = RealSchur::new(m)?;
    let k = s.reorder(|l| l.re < -tol)?;
    Ok((s, k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn random(seed: u64, n: usize) -> DMatrix<f64> {
        crate::testkit::normal_matrix(&mut SplitMix64::new(seed), n, n)
    }

    fn check(m: &DMatrix<f64>, s: &RealSchur) {
        let n = m.nrows();
        let tol = 50.0 * f64::EPSILON * n as f64 * m.norm();
        let back = &s.q * &s.t * s.q.transpose();
        assert!((back - m).norm() <= tol, "Q T Qᵀ ≠ M");
        let orth = s.q.transpose() * &s.q - DMatrix::identity(n, n);
        assert!(orth.norm() <= 50.0 * f64::EPSILON * n as f64);
        let mut k = 0;
        for &b in &s.blocks {
            for j in 0..(k + b).min(n) {
                for i in (k + b)..n {
                    assert_eq!(s.t[(i, j)], 0.0);
                }
            }
            k += b;
        }
    }

    #[test]
    fn eigenvalues_of_a_badly_scaled_matrix_keep_their_real_parts() {
        // A lightly damped spectrum −ζω ± jω (ζ = 10⁻⁴, ω from 1 to 10⁴ rad/s) behind a
        // well-conditioned similarity and a diagonal scaling over twelve decades, as in
        // the closed loop of a flexible vehicle and a μ controller, where the real parts
        // decide stability (tests/eigen_scaling.rs has such a closed loop itself).
        let pairs = 8;
        let n = 2 * pairs;
        let mut blk = DMatrix::zeros(n, n);
        let mut want = Vec::new();
        for k in 0..pairs {
            let w = 10f64.powf(4.0 * k as f64 / (pairs - 1) as f64);
            let s = 1e-4 * w;
            blk[(2 * k, 2 * k)] = -s;
            blk[(2 * k, 2 * k + 1)] = w;
            blk[(2 * k + 1, 2 * k)] = -w;
            blk[(2 * k + 1, 2 * k + 1)] = -s;
            want.push(Complex64::new(-s, w));
        }
        let mut rng = SplitMix64::new(7);
        let t = DMatrix::identity(n, n)
            + crate::testkit::normal_matrix(&mut rng, n, n) * (0.3 / (n as f64).sqrt());
        let a0 = &t * blk * t.clone().try_inverse().unwrap();
        let d = |i: usize| 10f64.powf(-6.0 + 12.0 * i as f64 / (n - 1) as f64);
        let m = DMatrix::from_fn(n, n, |i, j| a0[(i, j)] * d(j) / d(i));
        assert!(m.norm() > 1e10);
        let got = eigenvalues(&m).unwrap();
        for w in &want {
            let err = got
                .iter()
                .map(|g| (g - w).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(err <= 1e-9 * w.norm(), "{w}: error {err:e}");
        }
    }

    #[test]
    fn cyclic_permutation_needs_restarts() {
        // Francis double shifts stagnate on the cyclic shift (eigenvalues: the n-th roots
        // of unity; nalgebra's iteration alone does not converge for n = 6, 8); the
        // fallback with exceptional shifts (`hqr`) must recover the form and the spectrum.
        for n in [4usize, 6, 8] {
            let m = DMatrix::from_fn(n, n, |i, j| if i == (j + 1) % n { 1.0 } else { 0.0 });
            let s = RealSchur::new(&m).unwrap();
            check(&m, &s);
            let mut args: Vec<f64> = s
                .eigenvalues()
                .iter()
                .map(|l| {
                    assert!((l.norm() - 1.0).abs() < 1e-12, "n={n} {l}");
                    l.arg().rem_euclid(std::f64::consts::TAU)
                })
                .collect();
            args.sort_by(f64::total_cmp);
            for (k, a) in args.iter().enumerate() {
                let want = std::f64::consts::TAU * k as f64 / n as f64;
                assert!(
                    (a - want).abs() < 1e-10
                        || (k == 0 && (a - std::f64::consts::TAU).abs() < 1e-10),
                    "n={n}: {args:?}"
                );
            }
        }
    }

    #[test]
    fn nalgebra_result_kept_bit_for_bit_where_it_converges() {
        // Small orders, and the largest below the switch to hqr.
        for seed in 0..5u64 {
            let n = if seed < 4 {
                6 + 9 * seed as usize
            } else {
                HQR_FIRST_MIN_DIM - 1
            };
            let m = random(seed + 90, n);
            let budget = SCHUR_MAX_ITER_PER_DIM * n.max(10);
            let (q0, t0) = nalgebra::linalg::Schur::try_new(m.clone(), 4.0 * f64::EPSILON, budget)
                .unwrap()
                .unpack();
            let (q, t) = francis_with_restarts(&m).unwrap();
            assert_eq!(q, q0);
            assert_eq!(t, t0);
        }
    }

    #[test]
    fn large_matrices_go_to_hqr_first() {
        // From the switch on the decomposition is hqr's (with early deflation).
        let m = random(7, HQR_FIRST_MIN_DIM);
        let (q, t) = francis_with_restarts(&m).unwrap();
        let (q1, t1) = super::super::hqr::real_schur(&m).unwrap();
        assert_eq!(q, q1);
        assert_eq!(t, t1);
    }

    #[test]
    fn reorders_the_fallback_form() {
        // The cyclic shift of order 8 goes through `hqr` (nalgebra does not converge on
        // it); its standardized 2×2 blocks must swap like nalgebra's.
        let n = 8;
        let m = DMatrix::from_fn(n, n, |i, j| if i == (j + 1) % n { 1.0 } else { 0.0 });
        let budget = SCHUR_MAX_ITER_PER_DIM * n.max(10);
        assert!(nalgebra::linalg::Schur::try_new(m.clone(), 4.0 * f64::EPSILON, budget).is_none());
        let (s, k) = ordered_schur_stable(&m, 1e-9).unwrap();
        check(&m, &s);
        // e^{2πik/8} with Re < 0: k = 3, 4, 5.
        assert_eq!(k, 3);
        let ev = s.eigenvalues();
        assert!(ev[..k].iter().all(|l| l.re < -1e-9));
        assert!(ev[k..].iter().all(|l| l.re >= -1e-9));
        let q1 = s.q.columns(0, k).into_owned();
        let t11 = s.t.view((0, 0), (k, k)).into_owned();
        assert!((&m * &q1 - &q1 * t11).norm() <= 1e-13);
    }

    #[test]
    fn eigenvectors_satisfy_their_equations() {
        for seed in 0..6u64 {
            let n = 5 + 3 * seed as usize;
            let m = random(seed + 40, n);
            let s = RealSchur::new(&m).unwrap();
            let mc = m.map(|x| Complex64::new(x, 0.0));
            for b in 0..s.blocks.len() {
                let (lam, z, w) = s.eigenvectors(b).unwrap();
                let qc = s.q.map(|x| Complex64::new(x, 0.0));
                let (v, u) = (&qc * z, &qc * w);
                let scale = m.norm() * v.norm();
                let right = (&mc * &v - &v * lam).norm() / scale;
                let left = (mc.transpose() * &u - &u * lam).norm() / (m.norm() * u.norm());
                assert!(
                    right < 1e-12 && left < 1e-12,
                    "seed {seed} block {b}: {right:e} {left:e}"
                );
            }
        }
    }

    #[test]
    fn reorder_stable_first_random() {
        for seed in 0..10u64 {
            let n = 5 + (seed as usize * 7) % 30;
            let m = random(seed, n);
            let ev0 = nalgebra::linalg::Schur::new(m.clone()).complex_eigenvalues();
            let (s, k) = ordered_schur_stable(&m, 0.0).unwrap();
            check(&m, &s);
            let ev = s.eigenvalues();
            let nstable = ev0.iter().filter(|l| l.re < 0.0).count();
            assert_eq!(k, nstable);
            assert!(ev[..k].iter().all(|l| l.re < 0.0));
            assert!(ev[k..].iter().all(|l| l.re >= 0.0));
            // Same spectrum after reordering.
            for l in ev0.iter() {
                let d = ev
                    .iter()
                    .map(|e| (e - l).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(d <= 1e-10 * m.norm(), "eigenvalue {l} lost ({d:e})");
            }
            // Q[:, ..k] spans an invariant subspace: M Q1 = Q1 T11.
            let q1 = s.q.columns(0, k).into_owned();
            let t11 = s.t.view((0, 0), (k, k)).into_owned();
            let r = &m * &q1 - &q1 * t11;
            assert!(r.norm() <= 1e-12 * n as f64 * m.norm());
        }
    }

    #[test]
    fn splits_real_pairs_and_handles_small() {
        let m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, -4.0]);
        let s = RealSchur::new(&m).unwrap();
        assert_eq!(s.blocks, vec![1, 1]);
        check(&m, &s);
        // A nearly decoupled real pair: for the eigenvalue next to a = t11 the textbook
        // eigenvector (b, λ − a) is rounding noise, and rotating by it gave a backward error
        // of 4·10⁻³ (seen with a Francis iteration that leaves such blocks to this split).
        for (b, c) in [(1.91e-14, 1.887e-14), (1.887e-14, 1.91e-14), (-3e-9, 2e-9)] {
            let m = DMatrix::from_row_slice(2, 2, &[-1.122, b, c, -1.505]);
            let s = RealSchur::new(&m).unwrap();
            assert_eq!(s.blocks, vec![1, 1]);
            let err = (&s.q * &s.t * s.q.transpose() - &m).norm();
            assert!(
                err <= 4.0 * f64::EPSILON * m.norm(),
                "b={b:e} c={c:e}: {err:e}"
            );
            assert_eq!(s.t[(1, 0)], 0.0);
        }
        let e = DMatrix::<f64>::zeros(0, 0);
        assert_eq!(ordered_schur_stable(&e, 0.0).unwrap().1, 0);
        assert!(matches!(
            RealSchur::new(&DMatrix::zeros(2, 3)),
            Err(LinalgError::NotSquare { .. })
        ));
    }
}
