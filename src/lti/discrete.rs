//! Discrete-time systems ([`DiscreteStateSpace`]) and the bilinear (Tustin) transform.
//!
//! The exact zero-order-hold sampling `(e^{AT}, ∫_0^T e^{As} ds B, C, D)` that produces the
//! same type is `crate::sim::zoh`.
//!
//! With the substitution
//!
//! ```text
//!   s = c (z − 1)/(z + 1),   c = 2/T   (or, prewarped at ω_p, c = ω_p / tan(ω_p T/2)),
//! ```
//!
//! and `α = 1/c`, `E = I − αA`, the transfer function `H(s) = C (sI − A)⁻¹ B + D` becomes
//! `H_d(z) = C_d (zI − A_d)⁻¹ B_d + D_d` with
//!
//! ```text
//!   A_d = E⁻¹ (I + αA),   B_d = √(2α) E⁻¹ B,   C_d = √(2α) C E⁻¹,   D_d = D + α C E⁻¹ B.
//! ```
//!
//! Derivation: `sI − A = c E (zI − A_d)/(z + 1)` and `(z + 1)(zI − A_d)⁻¹ = I + 2E⁻¹(zI −
//! A_d)⁻¹` (because `A_d + I = 2E⁻¹`); `E⁻¹` commutes with `A_d`, which splits the factor
//! `2α` evenly between `B_d` and `C_d` (the realization of SLICOT's `AB04MD`; other tools,
//! e.g. SciPy's `cont2discrete`, put all of it in `B_d`: same transfer function, states
//! scaled by `√(2α)`).
//! On the unit circle `z = e^{jωT}` the substitution gives `s = j c tan(ωT/2)`, so
//! `H_d(e^{jωT}) = H(j c tan(ωT/2))`: the response is exact at `ω = 0` (the DC gain is
//! kept) and, with prewarping, at `ω = ω_p`; in between the frequency axis is warped. A
//! pole `λ` of `H` maps to `(1 + αλ)/(1 − αλ)`, inside the unit circle exactly when
//! `Re λ < 0`, so stability is preserved both ways.
//!
//! References: G. F. Franklin, J. D. Powell, M. L. Workman, *Digital Control of Dynamic
//! Systems*, 3rd ed., Addison-Wesley 1998, §6.3 (Tustin's method, prewarping);
//! K. J. Åström, B. Wittenmark, *Computer-Controlled Systems*, 3rd ed., Prentice Hall
//! 1997, ch. 8 (approximating continuous-time controllers); W. W. Hager, "Condition
//! estimates", SIAM J. Sci. Stat. Comput. 5(2), 1984, and N. J. Higham, "FORTRAN codes for
//! estimating the one-norm of a real or complex matrix", ACM TOMS 14(4), 1988 (the
//! condition estimate).

use super::{CMatrix, FrequencyEvaluator, LtiError, StateSpace};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Reciprocal condition number of `I − αA` below which the transform is refused (the
/// threshold of the crate's other checked solves).
const RCOND_MIN: f64 = 1e3 * f64::EPSILON;

/// Iterations of the one-norm estimator at most (Higham 1988 uses 5).
const NORM_EST_ITERATIONS: usize = 5;

/// Errors of the Tustin transform and of discrete-time evaluations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiscreteError {
    /// The sample time is not a positive finite number.
    #[error("the sample time must be a positive finite number of seconds, found {0}")]
    InvalidSampleTime(f64),
    /// The prewarp frequency is negative, non-finite or not below the Nyquist frequency.
    #[error("the prewarp frequency must lie in [0, pi/T) = [0, {nyquist}) rad/s, found {omega}")]
    InvalidPrewarp {
        /// The frequency given [rad/s].
        omega: f64,
        /// The Nyquist frequency `π/T` [rad/s].
        nyquist: f64,
    },
    /// `I − αA` is singular: `A` has an eigenvalue at (or numerically at) `c = 1/α`.
    #[error(
        "the Tustin transform is undefined: A has an eigenvalue at the transform constant c = {c} (2/T, or w/tan(wT/2) prewarped at w), so I - A/c is singular (rcond {rcond:.3e}); choose another sample time"
    )]
    Singular {
        /// The transform constant `c` (`2/T` without prewarping).
        c: f64,
        /// Estimated reciprocal condition number of `I − A/c`.
        rcond: f64,
    },
    /// The transformed matrices hold NaN or ±∞ (overflow).
    #[error("the Tustin transform overflowed: non-finite entry in {0}")]
    NonFinite(&'static str),
    /// A frequency response cannot be evaluated.
    #[error(transparent)]
    Lti(#[from] LtiError),
}

/// A discrete-time state-space realization `x[k+1] = A x[k] + B u[k]`,
/// `y[k] = C x[k] + D u[k]`, with its sample time and named signals.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteStateSpace {
    /// State matrix, `n × n`.
    pub a: DMatrix<f64>,
    /// Input matrix, `n × m`.
    pub b: DMatrix<f64>,
    /// Output matrix, `p × n`.
    pub c: DMatrix<f64>,
    /// Feedthrough, `p × m`.
    pub d: DMatrix<f64>,
    /// Sample time `T` [s].
    pub ts: f64,
    /// One name per input.
    pub input_names: Vec<String>,
    /// One name per output.
    pub output_names: Vec<String>,
}

/// Checks a sample time: positive and finite.
///
/// # Errors
/// [`DiscreteError::InvalidSampleTime`].
pub fn check_sample_time(ts: f64) -> Result<f64, DiscreteError> {
    if ts.is_finite() && ts > 0.0 {
        Ok(ts)
    } else {
        Err(DiscreteError::InvalidSampleTime(ts))
    }
}

/// The Tustin constant `c` of `s = c (z − 1)/(z + 1)`: `2/T`, or `ω_p / tan(ω_p T/2)` when
/// prewarping at `ω_p > 0` (`ω_p = 0` means no prewarping, as in MATLAB).
///
/// # Errors
/// [`DiscreteError::InvalidSampleTime`] for `T ≤ 0` or non-finite `T`;
/// [`DiscreteError::InvalidPrewarp`] unless `0 ≤ ω_p < π/T`.
pub fn tustin_constant(ts: f64, prewarp: Option<f64>) -> Result<f64, DiscreteError> {
    let ts = check_sample_time(ts)?;
    let nyquist = std::f64::consts::PI / ts;
    match prewarp {
        None => Ok(2.0 / ts),
        Some(w) if !(w.is_finite() && (0.0..nyquist).contains(&w)) => {
            Err(DiscreteError::InvalidPrewarp { omega: w, nyquist })
        }
        Some(0.0) => Ok(2.0 / ts),
        Some(w) => {
            let c = w / (0.5 * w * ts).tan();
            if c.is_finite() && c > 0.0 {
                Ok(c)
            } else {
                Err(DiscreteError::InvalidPrewarp { omega: w, nyquist })
            }
        }
    }
}

fn column_norm1(m: &DMatrix<f64>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Lower estimate of `‖E⁻¹‖₁` from solves with `E` and `Eᵀ`: Hager's (1984) gradient
/// ascent over the unit 1-norm ball with Higham's (1988) stopping rules (without his extra
/// alternating-sign test vector).
fn inverse_norm1_estimate(
    solve: impl Fn(&DMatrix<f64>) -> Option<DMatrix<f64>>,
    solve_t: impl Fn(&DMatrix<f64>) -> Option<DMatrix<f64>>,
    n: usize,
) -> Option<f64> {
    let mut x = DMatrix::from_element(n, 1, 1.0 / n as f64);
    let mut est = 0.0f64;
    for _ in 0..NORM_EST_ITERATIONS {
        let y = solve(&x)?;
        let norm = y.iter().map(|v| v.abs()).sum::<f64>();
        if !norm.is_finite() {
            return Some(f64::INFINITY);
        }
        if norm <= est {
            break;
        }
        est = norm;
        let xi = y.map(|v| if v >= 0.0 { 1.0 } else { -1.0 });
        let z = solve_t(&xi)?;
        let (j, zmax) = z.iter().enumerate().map(|(i, v)| (i, v.abs())).fold(
            (0, f64::NEG_INFINITY),
            |acc, v| if v.1 > acc.1 { v } else { acc },
        );
        let ztx: f64 = z.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
        if zmax <= ztx {
            break;
        }
        x = DMatrix::zeros(n, 1);
        x[(j, 0)] = 1.0;
    }
    Some(est)
}

fn finite(m: DMatrix<f64>, name: &'static str) -> Result<DMatrix<f64>, DiscreteError> {
    if m.iter().all(|v| v.is_finite()) {
        Ok(m)
    } else {
        Err(DiscreteError::NonFinite(name))
    }
}

/// Discrete-time equivalent of `sys` for sample time `ts` by the bilinear (Tustin)
/// transform, optionally prewarped at `prewarp` rad/s; see the module documentation for
/// the formulas. The transfer function is that of MATLAB's `c2d(sys, ts, 'tustin')` (with
/// `c2dOptions('Method', 'tustin', 'PrewarpFrequency', w)` when prewarped).
///
/// Method: one LU factorization of `E = I − αA` (partial pivoting) and one of `Eᵀ`; `A_d`,
/// `B_d` and `D_d` come from solves with `E`, `C_d` from solves with `Eᵀ`, so no inverse
/// is formed. The reciprocal condition number of `E` is estimated from the same factors;
/// below `1e3·eps` the transform is refused.
///
/// # Errors
/// [`DiscreteError::InvalidSampleTime`], [`DiscreteError::InvalidPrewarp`] (see
/// [`tustin_constant`]); [`DiscreteError::Singular`] if `A` has an eigenvalue at `c`
/// (`2/T` without prewarping); [`DiscreteError::NonFinite`] on overflow.
pub fn tustin(
    sys: &StateSpace,
    ts: f64,
    prewarp: Option<f64>,
) -> Result<DiscreteStateSpace, DiscreteError> {
    let c = tustin_constant(ts, prewarp)?;
    let alpha = 1.0 / c;
    let n = sys.nstates();
    let names = |s: &StateSpace| (s.input_names.clone(), s.output_names.clone());
    let (input_names, output_names) = names(sys);
    if n == 0 {
        return Ok(DiscreteStateSpace {
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, sys.ninputs()),
            c: DMatrix::zeros(sys.noutputs(), 0),
            d: sys.d.clone(),
            ts,
            input_names,
            output_names,
        });
    }
    let scaled = &sys.a * alpha;
    let eye = DMatrix::<f64>::identity(n, n);
    let e = &eye - &scaled;
    let lu = e.clone().lu();
    let lu_t = e.transpose().lu();
    let singular = |rcond: f64| DiscreteError::Singular { c, rcond };
    let est = inverse_norm1_estimate(|r| lu.solve(r), |r| lu_t.solve(r), n)
        .ok_or_else(|| singular(0.0))?;
    let rcond = 1.0 / (column_norm1(&e) * est);
    if !(rcond.is_finite() && rcond >= RCOND_MIN) {
        return Err(singular(if rcond.is_finite() { rcond } else { 0.0 }));
    }
    let solve = |r: &DMatrix<f64>| lu.solve(r).ok_or_else(|| singular(0.0));
    let ad = finite(solve(&(&eye + &scaled))?, "A")?;
    let e_inv_b = solve(&sys.b)?;
    let root = (2.0 * alpha).sqrt();
    let bd = finite(&e_inv_b * root, "B")?;
    let c_e_inv = lu_t
        .solve(&sys.c.transpose())
        .ok_or_else(|| singular(0.0))?
        .transpose();
    let cd = finite(&c_e_inv * root, "C")?;
    let dd = finite(&sys.d + &sys.c * &e_inv_b * alpha, "D")?;
    Ok(DiscreteStateSpace {
        a: ad,
        b: bd,
        c: cd,
        d: dd,
        ts,
        input_names,
        output_names,
    })
}

impl DiscreteStateSpace {
    /// Number of states `n`.
    pub fn nstates(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs `m`.
    pub fn ninputs(&self) -> usize {
        self.d.ncols()
    }
    /// Number of outputs `p`.
    pub fn noutputs(&self) -> usize {
        self.d.nrows()
    }

    /// Eigenvalues of `A` (the poles in the z-plane).
    ///
    /// # Errors
    /// [`DiscreteError::Lti`] with [`LtiError::Eigenvalues`] if the QR iteration fails.
    pub fn try_poles(&self) -> Result<Vec<Complex64>, DiscreteError> {
        if self.nstates() == 0 {
            return Ok(Vec::new());
        }
        crate::linalg::schur::eigenvalues(&self.a)
            .map_err(|e| DiscreteError::Lti(LtiError::Eigenvalues(e.to_string())))
    }

    /// Spectral radius `max |λ(A)|` (0 for a static gain); below 1 for a stable system.
    ///
    /// # Errors
    /// As [`DiscreteStateSpace::try_poles`].
    pub fn spectral_radius(&self) -> Result<f64, DiscreteError> {
        Ok(self
            .try_poles()?
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max))
    }

    /// The matrices as a [`StateSpace`] (for the evaluators; the sample time is dropped).
    fn matrices(&self) -> StateSpace {
        StateSpace {
            a: self.a.clone(),
            b: self.b.clone(),
            c: self.c.clone(),
            d: self.d.clone(),
            input_names: self.input_names.clone(),
            output_names: self.output_names.clone(),
        }
    }

    /// An evaluator of `H(z) = C (zI − A)⁻¹ B + D` reusing one Hessenberg reduction of the
    /// state-balanced realization ([`StateSpace::balance_states`], an exact diagonal
    /// scaling). `O(n²)` per point; on badly scaled realizations (such as D–K controllers)
    /// its relative error can exceed that of [`DiscreteStateSpace::freq_response`] by
    /// orders of magnitude, since the orthogonal reduction's backward error is relative to
    /// `‖A‖`.
    pub fn evaluator(&self) -> DiscreteFrequencyEvaluator {
        DiscreteFrequencyEvaluator {
            inner: FrequencyEvaluator::new(&self.matrices().balance_states()),
            ts: self.ts,
        }
    }

    /// `H(z)` at one point `z` by a dense complex LU of `zI − A` (partial pivoting).
    ///
    /// # Errors
    /// [`LtiError::SingularFrequency`] (reporting `arg(z)/T`) if `zI − A` is singular.
    pub fn eval_at(&self, z: Complex64) -> Result<CMatrix, LtiError> {
        let n = self.nstates();
        let to_c = |m: &DMatrix<f64>| m.map(|x| Complex64::new(x, 0.0));
        if n == 0 {
            return Ok(to_c(&self.d));
        }
        let m = CMatrix::from_fn(n, n, |i, j| {
            let v = Complex64::new(-self.a[(i, j)], 0.0);
            if i == j {
                v + z
            } else {
                v
            }
        });
        let x = m
            .lu()
            .solve(&to_c(&self.b))
            .ok_or(LtiError::SingularFrequency(z.arg() / self.ts))?;
        Ok(to_c(&self.c) * x + to_c(&self.d))
    }

    /// Frequency response `H(e^{jωT})` at one frequency `ω` [rad/s], by a dense complex LU
    /// (`O(n³)`; for grids see [`DiscreteStateSpace::evaluator`]).
    ///
    /// # Errors
    /// [`LtiError::SingularFrequency`] if `e^{jωT}` is a pole.
    pub fn freq_response(&self, omega: f64) -> Result<CMatrix, LtiError> {
        self.eval_at(Complex64::from_polar(1.0, omega * self.ts))
            .map_err(|_| LtiError::SingularFrequency(omega))
    }
}

/// Repeated evaluations of a discrete system's transfer function, `O(n²)` per point after
/// one Hessenberg reduction ([`FrequencyEvaluator`]).
#[derive(Debug, Clone)]
pub struct DiscreteFrequencyEvaluator {
    inner: FrequencyEvaluator,
    ts: f64,
}

impl DiscreteFrequencyEvaluator {
    /// `H(z)` at a complex point `z`.
    ///
    /// # Errors
    /// [`LtiError::SingularFrequency`] (reporting `arg(z)/T` as the frequency) if `zI − A`
    /// is singular.
    pub fn eval_at(&self, z: Complex64) -> Result<CMatrix, LtiError> {
        self.inner.eval_at(z).map_err(|e| match e {
            LtiError::SingularFrequency(_) => LtiError::SingularFrequency(z.arg() / self.ts),
            other => other,
        })
    }

    /// Frequency response `H(e^{jωT})`.
    ///
    /// # Errors
    /// [`LtiError::SingularFrequency`] if `e^{jωT}` is a pole.
    pub fn eval(&self, omega: f64) -> Result<CMatrix, LtiError> {
        let z = Complex64::from_polar(1.0, omega * self.ts);
        self.inner.eval_at(z).map_err(|e| match e {
            LtiError::SingularFrequency(_) => LtiError::SingularFrequency(omega),
            other => other,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testkit::dissipative_system as random_stable;

    fn rel_err(a: &CMatrix, b: &CMatrix) -> f64 {
        (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
    }

    #[test]
    fn unit_circle_response_equals_the_warped_continuous_one() {
        let mut worst = 0.0f64;
        for (seed, n, scale, ts) in [
            (1u64, 1usize, 1.0, 0.1),
            (2, 4, 3.0, 0.01),
            (3, 9, 0.5, 0.2),
            (4, 16, 20.0, 0.005),
            (5, 30, 1.0, 0.05),
        ] {
            let g = random_stable(seed, n, 2, 3, scale);
            let kd = tustin(&g, ts, None).unwrap();
            assert_eq!((kd.ninputs(), kd.noutputs(), kd.nstates()), (2, 3, n));
            let ev = kd.evaluator();
            let evc = FrequencyEvaluator::new(&g);
            let nyquist = std::f64::consts::PI / ts;
            for k in 1..60 {
                // From 1e-4 of Nyquist to 0.98 of it.
                let w = nyquist * 10f64.powf(-4.0 + 4.0 * k as f64 / 60.0) * 0.98;
                let hd = ev.eval(w).unwrap();
                let hc = evc.eval(2.0 / ts * (0.5 * w * ts).tan()).unwrap();
                let e = rel_err(&hd, &hc);
                worst = worst.max(e);
                assert!(e <= 1e-12, "seed {seed} n {n} w {w}: {e:e}");
            }
        }
        assert!(worst > 0.0);
    }

    #[test]
    fn prewarped_response_is_exact_at_the_prewarp_frequency() {
        for (seed, ts, wp) in [(11u64, 0.01, 50.0), (12, 0.1, 30.0), (13, 0.002, 1000.0)] {
            let g = random_stable(seed, 6, 2, 2, 10.0);
            let kd = tustin(&g, ts, Some(wp)).unwrap();
            let hd = kd.freq_response(wp).unwrap();
            let hc = g.freq_response(wp).unwrap();
            assert!(
                rel_err(&hd, &hc) <= 1e-12,
                "seed {seed}: {:e}",
                rel_err(&hd, &hc)
            );
            // Without prewarping the same frequency is warped, visibly so near Nyquist.
            let plain = tustin(&g, ts, None).unwrap().freq_response(wp).unwrap();
            let c = tustin_constant(ts, Some(wp)).unwrap();
            assert!(c < 2.0 / ts);
            let warped = g.freq_response(2.0 / ts * (0.5 * wp * ts).tan()).unwrap();
            assert!(rel_err(&plain, &warped) <= 1e-12);
            // Elsewhere the prewarped map is s = j c tan(ωT/2).
            let w = 0.3 * wp;
            let hd = kd.freq_response(w).unwrap();
            let hc = g.freq_response(c * (0.5 * w * ts).tan()).unwrap();
            assert!(rel_err(&hd, &hc) <= 1e-12);
        }
        // ω_p = 0 is no prewarping (MATLAB's convention).
        let g = random_stable(14, 3, 1, 1, 1.0);
        assert_eq!(tustin(&g, 0.1, Some(0.0)), tustin(&g, 0.1, None));
    }

    #[test]
    fn dc_gain_is_preserved() {
        for seed in 21..26u64 {
            let g = random_stable(seed, 7, 3, 2, 5.0);
            let kd = tustin(&g, 0.03, None).unwrap();
            // H_d(1) against H(0) = D − C A⁻¹ B from an independent dense solve.
            let hd = kd.evaluator().eval_at(Complex64::new(1.0, 0.0)).unwrap();
            let x = g.a.clone().lu().solve(&g.b).unwrap();
            let h0 = (&g.d - &g.c * x).map(|v| Complex64::new(v, 0.0));
            assert!(rel_err(&hd, &h0) <= 1e-12, "{:e}", rel_err(&hd, &h0));
        }
    }

    #[test]
    fn poles_map_by_the_bilinear_formula_and_stability_is_kept() {
        for seed in 31..36u64 {
            let ts = 0.05;
            let g = random_stable(seed, 8, 1, 1, 4.0);
            let kd = tustin(&g, ts, None).unwrap();
            assert!(kd.spectral_radius().unwrap() < 1.0);
            let alpha = ts / 2.0;
            let one = Complex64::new(1.0, 0.0);
            let mut expect: Vec<Complex64> = g
                .try_poles()
                .unwrap()
                .iter()
                .map(|&l| (one + l * alpha) / (one - l * alpha))
                .collect();
            let mut got = kd.try_poles().unwrap();
            let key = |z: &Complex64| (z.re, z.im);
            expect.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
            got.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
            for (a, b) in got.iter().zip(&expect) {
                assert!((a - b).norm() <= 1e-12, "seed {seed}: {a} vs {b}");
            }
            // The mirrored (antistable) system maps outside the unit circle.
            let anti = StateSpace {
                a: -&g.a,
                ..g.clone()
            };
            let kd = tustin(&anti, ts, None).unwrap();
            let inner = kd
                .try_poles()
                .unwrap()
                .iter()
                .map(|z| z.norm())
                .fold(f64::INFINITY, f64::min);
            assert!(inner > 1.0, "seed {seed}: {inner}");
        }
    }

    #[test]
    fn first_order_lag_has_its_closed_form_coefficients() {
        // 1/(s+1) → (T/(2+T)) (z+1)/(z − (2−T)/(2+T)).
        let g = StateSpace::new(
            DMatrix::from_element(1, 1, -1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        for ts in [0.001, 0.1, 0.5, 3.0] {
            let kd = tustin(&g, ts, None).unwrap();
            let eps = 4.0 * f64::EPSILON;
            let pole = (2.0 - ts) / (2.0 + ts);
            let gain = ts / (2.0 + ts);
            let split = 2.0 * ts.sqrt() / (2.0 + ts);
            assert!((kd.a[(0, 0)] - pole).abs() <= eps, "{ts}");
            assert!((kd.d[(0, 0)] - gain).abs() <= eps * gain, "{ts}");
            assert!((kd.b[(0, 0)] - split).abs() <= eps * split, "{ts}");
            assert!((kd.c[(0, 0)] - split).abs() <= eps * split, "{ts}");
            assert_eq!(kd.ts, ts);
            // And at a point of the circle against the closed form.
            let z = Complex64::from_polar(1.0, 0.7);
            let h = kd.evaluator().eval_at(z).unwrap()[(0, 0)];
            let closed = (z + 1.0) * gain / (z - pole);
            assert!((h - closed).norm() <= 1e-14 * closed.norm());
        }
    }

    #[test]
    fn eigenvalue_at_two_over_t_and_bad_sample_times_are_errors() {
        let ts = 0.01;
        // A real eigenvalue exactly at 2/T = 200 in a 2-state system.
        let g = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[200.0, 1.0, 0.0, -3.0]),
            DMatrix::from_row_slice(2, 1, &[1.0, 1.0]),
            DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        assert!(matches!(
            tustin(&g, ts, None),
            Err(DiscreteError::Singular { c, .. }) if c == 200.0
        ));
        // A pole at the prewarped constant instead.
        let c = tustin_constant(ts, Some(100.0)).unwrap();
        let gp = StateSpace::new(
            DMatrix::from_element(1, 1, c),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        assert!(matches!(
            tustin(&gp, ts, Some(100.0)),
            Err(DiscreteError::Singular { .. })
        ));
        assert!(tustin(&gp, ts, None).is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                tustin(&g, bad, None),
                Err(DiscreteError::InvalidSampleTime(_))
            ));
        }
        let nyq = std::f64::consts::PI / ts;
        for bad in [-1.0, nyq, 2.0 * nyq, f64::NAN] {
            assert!(matches!(
                tustin(&gp, ts, Some(bad)),
                Err(DiscreteError::InvalidPrewarp { .. })
            ));
        }
    }

    #[test]
    fn published_prewarped_example_of_an_ab04md_based_c2d() {
        // Altair Compose's `c2d` documentation (based on SLICOT AB04MD): c2d(ss(A, B, C, D),
        // 2, 'prewarp', 0.5), printed to five decimals.
        let g = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[10.0, 5.0, 5.0, 10.0]),
            DMatrix::from_row_slice(2, 2, &[0.0, -10.0, 10.0, 0.0]),
            DMatrix::from_row_slice(2, 2, &[-10.0, 0.0, 0.0, 10.0]),
            DMatrix::from_row_slice(2, 2, &[10.0, 0.0, 0.0, -10.0]),
        )
        .unwrap();
        let kd = tustin(&g, 2.0, Some(0.5)).unwrap();
        let expect = [
            (&kd.a, [-1.28904, 0.15908, 0.15908, -1.28904]),
            (&kd.b, [1.17581, 2.13639, -2.13639, -1.17581]),
            (&kd.c, [2.13639, -1.17581, 1.17581, -2.13639]),
            (&kd.d, [1.30930, -15.79057, -15.79057, -18.69070]),
        ];
        for (m, e) in expect {
            let printed = DMatrix::from_row_slice(2, 2, &e);
            assert!((m - &printed).amax() <= 5e-6, "{m} vs {printed}");
        }
    }

    #[test]
    fn static_gain_and_names_are_kept() {
        let k = StateSpace::gain(DMatrix::from_row_slice(1, 2, &[3.0, -4.0]))
            .named(&["y_a", "y_b"], &["u_f"])
            .unwrap();
        let kd = tustin(&k, 0.1, None).unwrap();
        assert_eq!(kd.d, k.d);
        assert_eq!(kd.nstates(), 0);
        assert_eq!(kd.input_names, vec!["y_a", "y_b"]);
        assert_eq!(kd.output_names, vec!["u_f"]);
        assert_eq!(kd.spectral_radius().unwrap(), 0.0);
    }
}
