//! Frequency responses on a grid in `O(n²)` per frequency (Laub 1981).
//!
//! With the orthogonal Hessenberg reduction `A = Q H Qᵀ`, done once,
//!
//! ```text
//!   G(jω) = (C Q) (jωI − H)⁻¹ (Qᵀ B) + D,
//! ```
//!
//! and `(jωI − H) X = Qᵀ B` is solved by Gaussian elimination on the upper Hessenberg
//! matrix, pivoting only between neighbouring rows: `O(n²)` flops per right-hand side
//! instead of the `O(n³)` of a dense LU.
//!
//! The states are balanced first ([`StateSpace::balance_states`], powers-of-two diagonal
//! scaling, exact in floating point): the orthogonal reduction and the elimination are
//! backward stable relative to ‖A‖, so on a badly scaled realization (the D–K controllers
//! and their closed loops) they would lose digits that the scaling recovers.
//!
//! Reference: A. J. Laub, "Efficient multivariable frequency response computations",
//! IEEE Trans. Automat. Control 26(2), 1981.

use super::{CMatrix, LtiError, StateSpace};
use crate::linalg::schur::RealSchur;
use nalgebra::DMatrix;
use num_complex::Complex64;

thread_local! {
    /// The `n × n` work array of [`FrequencyEvaluator::eval_at`], kept per thread: the
    /// closed loops of the D–K designs have 60–110 states, and a fresh array of that size
    /// per frequency is an allocation above the allocator's mapping threshold.
    static ELIMINATION_WORK: std::cell::RefCell<Vec<Complex64>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// Precomputed Hessenberg form of a system for repeated frequency evaluations.
#[derive(Debug, Clone)]
pub struct FrequencyEvaluator {
    /// `H`, row-major (the elimination works on rows).
    h: Vec<f64>,
    /// `max |h_ij|`.
    h_amax: f64,
    n: usize,
    /// `Qᵀ B`, row-major.
    qb: Vec<Complex64>,
    m: usize,
    cq: CMatrix,
    d: CMatrix,
}

impl FrequencyEvaluator {
    /// Balances the states, then reduces `A` to Hessenberg form once.
    pub fn new(sys: &StateSpace) -> Self {
        let sys = &sys.balance_states();
        let n = sys.nstates();
        let to_c = |m: &DMatrix<f64>| m.map(|x| Complex64::new(x, 0.0));
        let m = sys.ninputs();
        if n == 0 {
            return Self {
                h: Vec::new(),
                h_amax: 0.0,
                n,
                qb: Vec::new(),
                m,
                cq: CMatrix::zeros(sys.noutputs(), 0),
                d: to_c(&sys.d),
            };
        }
        let (q, h) = nalgebra::linalg::Hessenberg::new(sys.a.clone()).unpack();
        let qb = q.transpose() * &sys.b;
        Self {
            h: h.transpose().as_slice().to_vec(),
            h_amax: h.amax(),
            n,
            qb: qb
                .transpose()
                .as_slice()
                .iter()
                .map(|&x| Complex64::new(x, 0.0))
                .collect(),
            m,
            cq: to_c(&(&sys.c * &q)),
            d: to_c(&sys.d),
        }
    }

    /// `G(s)` at a complex point `s` (use `s = jω` for the frequency response).
    ///
    /// # Errors
    /// [`LtiError::SingularFrequency`] (with `ω = Im s`) if `sI − A` is singular.
    pub fn eval_at(&self, s: Complex64) -> Result<CMatrix, LtiError> {
        let n = self.n;
        if n == 0 {
            return Ok(self.d.clone());
        }
        ELIMINATION_WORK.with(|work| {
            let mut t = work.borrow_mut();
            if t.len() < n * n {
                t.resize(n * n, Complex64::new(0.0, 0.0));
            }
            self.solve_with(s, &mut t[..n * n])
        })
    }

    /// [`Self::eval_at`] with `t` (`n²` entries, any contents) as the elimination's work.
    fn solve_with(&self, s: Complex64, t: &mut [Complex64]) -> Result<CMatrix, LtiError> {
        let (n, m) = (self.n, self.m);
        // Working copies, row-major: T = sI − H (upper Hessenberg; entries left of the
        // subdiagonal are never read, so never written), X = Qᵀ B.
        for i in 0..n {
            for j in i.saturating_sub(1)..n {
                let v = Complex64::new(-self.h[i * n + j], 0.0);
                t[i * n + j] = if i == j { v + s } else { v };
            }
        }
        let mut x = self.qb.clone();
        let scale = self.h_amax.max(s.norm()).max(1.0);
        for k in 0..n {
            let (upper, lower) = t.split_at_mut((k + 1) * n);
            let row_k = &mut upper[k * n + k..];
            let (xu, xl) = x.split_at_mut((k + 1) * m);
            let x_k = &mut xu[k * m..];
            if k + 1 < n {
                let row_k1 = &mut lower[k..n];
                let x_k1 = &mut xl[..m];
                if row_k1[0].norm_sqr() > row_k[0].norm_sqr() {
                    row_k.swap_with_slice(row_k1);
                    x_k.swap_with_slice(x_k1);
                }
                let piv = row_k[0];
                if piv.norm() <= f64::EPSILON * scale {
                    return Err(LtiError::SingularFrequency(s.im));
                }
                let l = row_k1[0] / piv;
                if l.re != 0.0 || l.im != 0.0 {
                    for (a, b) in row_k1.iter_mut().zip(row_k.iter()) {
                        *a -= l * b;
                    }
                    for (a, b) in x_k1.iter_mut().zip(x_k.iter()) {
                        *a -= l * b;
                    }
                }
            } else if row_k[0].norm() <= f64::EPSILON * scale {
                return Err(LtiError::SingularFrequency(s.im));
            }
        }
        // Back substitution with the upper triangular factor.
        for j in 0..m {
            for i in (0..n).rev() {
                let mut acc = x[i * m + j];
                let row = &t[i * n..(i + 1) * n];
                for l in i + 1..n {
                    acc -= row[l] * x[l * m + j];
                }
                x[i * m + j] = acc / row[i];
            }
        }
        Ok(&self.cq * CMatrix::from_row_slice(n, m, &x) + &self.d)
    }

    /// Frequency response `G(jω)`.
    ///
    /// # Errors
    /// [`LtiError::SingularFrequency`] at a pole on the imaginary axis.
    pub fn eval(&self, omega: f64) -> Result<CMatrix, LtiError> {
        self.eval_at(Complex64::new(0.0, omega))
    }

    /// Frequency responses at every point of `omegas`.
    ///
    /// # Errors
    /// The first [`LtiError::SingularFrequency`] met.
    pub fn eval_grid(&self, omegas: &[f64]) -> Result<Vec<CMatrix>, LtiError> {
        omegas.iter().map(|&w| self.eval(w)).collect()
    }
}

/// `count` logarithmically spaced frequencies from `lo` to `hi` (both included).
pub fn logspace(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    match count {
        0 => Vec::new(),
        1 => vec![lo],
        _ => {
            let (a, b) = (lo.log10(), hi.log10());
            (0..count)
                .map(|i| 10f64.powf(a + (b - a) * i as f64 / (count - 1) as f64))
                .collect()
        }
    }
}

/// Frequency responses in modal coordinates, `O(n·p·m)` per frequency: with the
/// eigendecomposition `A = V Λ V⁻¹` (from the real Schur form, [`RealSchur::eigenvectors`]),
///
/// ```text
///   G(s) = D + Σ_k (C v_k)(w_kᵀ B) / (s − λ_k),   W = V⁻¹,
/// ```
///
/// against the `O(n²)` per frequency of [`FrequencyEvaluator`]. Its rounding errors grow
/// with `κ(V)`, so it is built only when `κ(V) = ‖V‖_F ‖V⁻¹‖_F` is at most the caller's
/// bound, and callers check it against [`FrequencyEvaluator`] on their own frequencies
/// ([`ModalEvaluator::agrees_with`]) before trusting it. The states are balanced first, as
/// for [`FrequencyEvaluator`].
///
/// Reference: T. Kailath, *Linear Systems*, Prentice-Hall 1980, §6.2 (the modal, or
/// partial-fraction, form of a transfer matrix).
#[derive(Debug, Clone)]
pub struct ModalEvaluator {
    lambda: Vec<Complex64>,
    /// `C V` (`p × n`).
    cv: CMatrix,
    /// `V⁻¹ B` (`n × m`).
    wb: CMatrix,
    d: CMatrix,
}

impl ModalEvaluator {
    /// The modal form of `sys`, or `None` when its eigenvector matrix is singular, its
    /// condition number `‖V‖_F ‖V⁻¹‖_F` exceeds `max_condition`, or a result is not finite.
    ///
    /// # Errors
    /// [`LtiError::Eigenvalues`] if the Schur form fails.
    pub fn new(sys: &StateSpace, max_condition: f64) -> Result<Option<Self>, LtiError> {
        let sys = &sys.balance_states();
        let to_c = |m: &DMatrix<f64>| m.map(|x| Complex64::new(x, 0.0));
        let n = sys.nstates();
        let schur = RealSchur::new(&sys.a).map_err(|e| LtiError::Eigenvalues(e.to_string()))?;
        let mut lambda = Vec::with_capacity(n);
        let mut y = CMatrix::zeros(n, n);
        for (b, &size) in schur.blocks.iter().enumerate() {
            let Some((l, z, _)) = schur.eigenvectors(b) else {
                return Ok(None);
            };
            let norm = z.norm();
            if !(norm.is_finite() && norm > 0.0) {
                return Ok(None);
            }
            let col = lambda.len();
            y.set_column(col, &(z / Complex64::new(norm, 0.0)));
            lambda.push(l);
            if size == 2 {
                let conj = y.column(col).map(|x| x.conj());
                y.set_column(col + 1, &conj);
                lambda.push(l.conj());
            }
        }
        let v = to_c(&schur.q) * y;
        let Some(w) = v.clone().try_inverse() else {
            return Ok(None);
        };
        let condition = v.norm() * w.norm();
        if !(condition.is_finite() && condition <= max_condition) {
            return Ok(None);
        }
        Ok(Some(Self {
            lambda,
            cv: to_c(&sys.c) * &v,
            wb: w * to_c(&sys.b),
            d: to_c(&sys.d),
        }))
    }

    /// `G(s)` at a complex point `s`.
    ///
    /// # Errors
    /// [`LtiError::SingularFrequency`] (with `ω = Im s`) if `s` is an eigenvalue.
    pub fn eval_at(&self, s: Complex64) -> Result<CMatrix, LtiError> {
        let mut g = self.d.clone();
        let (p, m) = g.shape();
        for (k, &l) in self.lambda.iter().enumerate() {
            let den = s - l;
            if den.re == 0.0 && den.im == 0.0 {
                return Err(LtiError::SingularFrequency(s.im));
            }
            let r = den.inv();
            for j in 0..m {
                let wr = self.wb[(k, j)] * r;
                for i in 0..p {
                    g[(i, j)] += self.cv[(i, k)] * wr;
                }
            }
        }
        Ok(g)
    }

    /// Frequency response `G(jω)`.
    ///
    /// # Errors
    /// As [`Self::eval_at`].
    pub fn eval(&self, omega: f64) -> Result<CMatrix, LtiError> {
        self.eval_at(Complex64::new(0.0, omega))
    }

    /// Whether every row of `G(jω)` agrees with [`FrequencyEvaluator`]'s to `rtol` of that
    /// row's norm at each of `omegas` (a row of zeros: exactly).
    ///
    /// # Errors
    /// As [`Self::eval_at`] and [`FrequencyEvaluator::eval`].
    pub fn agrees_with(
        &self,
        reference: &FrequencyEvaluator,
        omegas: &[f64],
        rtol: f64,
    ) -> Result<bool, LtiError> {
        for &w in omegas {
            let (g, h) = (self.eval(w)?, reference.eval(w)?);
            for i in 0..g.nrows() {
                let (row, diff) = (h.row(i).norm(), (g.row(i) - h.row(i)).norm());
                // A non-finite value counts as disagreement.
                if !(diff.is_finite() && row.is_finite()) || diff > rtol * row {
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::random_stable as random_system;

    #[test]
    fn modal_response_equals_dense_formula_and_refuses_a_defective_matrix() {
        for (seed, n) in [(5u64, 1usize), (6, 7), (7, 20), (8, 45)] {
            let g = random_system(seed, n, 3, 2);
            let ev = ModalEvaluator::new(&g, 1e8)
                .unwrap()
                .expect("well conditioned");
            let reference = FrequencyEvaluator::new(&g);
            let omegas = [0.0, 0.01, 0.9, 3.3, 140.0];
            for &w in &omegas {
                let dense = g.freq_response(w).unwrap();
                let err = (&ev.eval(w).unwrap() - &dense).norm() / (1.0 + dense.norm());
                assert!(err < 1e-10, "n={n} w={w} err={err}");
            }
            assert!(ev.agrees_with(&reference, &omegas, 1e-9).unwrap());
        }
        // A Jordan block has no basis of eigenvectors: no modal form.
        let jordan = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[-1.0, 1.0, 0.0, -1.0]),
            DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
            DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        assert!(ModalEvaluator::new(&jordan, 1e8).unwrap().is_none());
    }

    #[test]
    fn hessenberg_response_equals_dense_formula() {
        for (seed, n) in [(5u64, 1usize), (6, 7), (7, 20), (8, 45)] {
            let g = random_system(seed, n, 3, 2);
            let ev = FrequencyEvaluator::new(&g);
            for &w in &[0.0, 0.01, 0.9, 3.3, 140.0] {
                let dense = g.freq_response(w).unwrap();
                let fast = ev.eval(w).unwrap();
                let err = (&fast - &dense).norm() / (1.0 + dense.norm());
                assert!(err < 1e-10, "n={n} w={w} err={err}");
            }
        }
    }

    /// A state scaling changes no transfer function: `T = diag(10^{±4})` makes `A` badly
    /// scaled (as the D–K controllers are), and the response must stay that of the
    /// unscaled system to the accuracy of a well-scaled evaluation.
    #[test]
    fn badly_scaled_states_keep_the_response_accurate() {
        for (seed, n) in [(11u64, 6usize), (12, 16), (13, 30)] {
            let g = random_system(seed, n, 2, 2);
            let t: Vec<f64> = (0..n)
                .map(|i| 10f64.powf(8.0 * i as f64 / (n - 1) as f64 - 4.0))
                .collect();
            let scaled = StateSpace::new(
                DMatrix::from_fn(n, n, |i, j| t[i] * g.a[(i, j)] / t[j]),
                DMatrix::from_fn(n, 2, |i, j| t[i] * g.b[(i, j)]),
                DMatrix::from_fn(2, n, |i, j| g.c[(i, j)] / t[j]),
                g.d.clone(),
            )
            .unwrap();
            let reference = FrequencyEvaluator::new(&g);
            let ev = FrequencyEvaluator::new(&scaled);
            for &w in &[0.0, 0.03, 0.3, 2.0, 17.0, 900.0] {
                let want = reference.eval(w).unwrap();
                let got = ev.eval(w).unwrap();
                let err = (&got - &want).norm() / want.norm().max(1e-300);
                assert!(err < 1e-11, "n={n} w={w} err={err:e}");
            }
        }
    }

    #[test]
    fn pole_on_axis_is_reported() {
        let g = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -4.0, 0.0]),
            DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
            DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        let ev = FrequencyEvaluator::new(&g);
        assert!(matches!(ev.eval(2.0), Err(LtiError::SingularFrequency(_))));
        assert!(ev.eval(1.0).is_ok());
    }

    #[test]
    fn logspace_ends() {
        let w = logspace(0.1, 1000.0, 5);
        assert_eq!(w.len(), 5);
        assert!((w[0] - 0.1).abs() < 1e-15 && (w[4] - 1000.0).abs() < 1e-9);
        assert!((w[2] - 10.0).abs() < 1e-12);
    }
}
