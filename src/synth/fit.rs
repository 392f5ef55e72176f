//! Rational fits of frequency-wise μ scalings: D-scale magnitudes and G-scales.
//!
//! **D-scales.** Given samples `m(ωᵢ) > 0` of a scaling magnitude, [`fit_magnitude`]
//! finds a real-rational, stable, minimum-phase and biproper
//!
//! ```text
//!   d(s) = e^κ · Π_j (s² + a1ⱼ s + a0ⱼ)/(s² + b1ⱼ s + b0ⱼ) · [(s + a)/(s + b)],
//!   all of a1ⱼ, a0ⱼ, b1ⱼ, b0ⱼ, a, b > 0,
//! ```
//!
//! of the lowest order `k ∈ 0..=max_order` whose weighted log-Chebyshev error
//!
//! ```text
//!   E_k = max_i  ŵᵢ · | log10 |d(jωᵢ)| − log10 m(ωᵢ) |,      ŵᵢ = wᵢ / max w,
//! ```
//!
//! is at most `tol` (default 0.05, a factor 10^0.05 ≈ 1.12). If no order reaches `tol`,
//! the lowest order whose error is within a factor `1 + rel_improvement` of the best
//! order's error is returned and [`MagnitudeFit::met_tolerance`] is `false`. Because
//! every quadratic factor `s² + p s + q` with `p, q > 0` is Hurwitz, `d` and `d⁻¹` are
//! stable and proper whatever the numbers: a fit can be poor, never unstable.
//!
//! Method, per order `k` (frequencies normalised by `ω_c = √(ω_min ω_max)`):
//!
//! 1. *Linear start* (Sanathanan & Koerner 1963): fit `|d(jω)|² ≈ A(ω²)/B(ω²)` by
//!    iteratively reweighted linear least squares on `(A − m² B)/(m² B_prev)` (fitting
//!    the squared magnitude as a rational function of `ω²`, as magnitude fits for
//!    D-scales do, Balas et al. 1991), then spectrally factor: the roots `xᵣ` of `A` and
//!    `B` in `x = ω² = −s²` give `s = −√(−xᵣ)`, the left-half-plane root of each pair
//!    (polynomial roots by the eigenvalues of a balanced companion matrix with a Newton
//!    polish, [`poly_roots`]). Roots of `A` or `B` on the positive real `x` axis (a
//!    positivity failure) are moved to the negative axis.
//! 2. *Continuation start*: the order `k − 1` fit with one more (nearly cancelling)
//!    pole–zero pair placed at its worst frequency.
//! 3. From each start, Levenberg–Marquardt on the weighted log-magnitude residual in the
//!    parameters `ln a1, ln a0, ln b1, ln b0, ln a, ln b, κ` (the stable factored form
//!    above); from the better result, Lawson's iteratively reweighted least squares
//!    (Lawson 1961) toward the weighted minimax solution. The iterate with the smallest
//!    `E_k` is kept, and never one worse than order `k − 1` (an exactly cancelling pair
//!    reproduces it).
//!
//! **G-scales.** For a real scalar block the mixed-μ upper bound supplies a real
//! `g(ω)` (odd in ω), to be represented by a real-rational `G_h(s)` with
//! `G_h(jω) ≈ j g(ω)` and the spectral factor `G_s` with `G_s~ G_s = (1 + G_h~ G_h)⁻¹`,
//! so `|G_s(jω)|² (1 + |G_h(jω)|²) = 1` (Young 1996, "Controller design with real
//! parametric uncertainty", Int. J. Control 65(3); [`g_spectral_factor`]). [`fit_g`]
//! offers two forms ([`GMethod`]):
//!
//! * *Para-skew* (default, exact): `g(ω) ≈ ω P(ω²)/Q(ω²)` with `Q > 0`, a real-rational
//!   odd function of ω, fitted by Sanathanan–Koerner iteration (positive real roots of
//!   `Q` reflected, `P` re-solved for the final `Q`, Lawson reweighting). With
//!   `Q(ω²) = |d(jω)|²` (`d` Hurwitz, spectral factor of `Q`) and `n(s) = s P(−s²)`,
//!   `G_h = n/(d d~)` is purely imaginary on the axis (`G_h~ = −G_h`, its poles
//!   mirrored) and `G_s = d²/e`, `e e~ = (d d~)² − n²`. `G_h` itself is not stable, but
//!   with the all-pass `U = d~/d` both `U` and `U G_h G_s = n/e` are, so the scaled plant
//!   of [`scale`](super::scale) realizes `U Γ` — the bound `Γ(ω)` exactly, for the
//!   fitted `g`.
//! * *Stable* (approximate): a stable `G_h(jω) ≈ j g(ω)` by complex weighted least
//!   squares (Sanathanan–Koerner iteration, unstable poles reflected into the left
//!   half-plane at every step, numerator re-solved for the final denominator, Lawson
//!   reweighting), `G_s = d_h/e`. A stable real-rational `G_h` cannot be purely
//!   imaginary on the whole axis (it would be odd in `s`, with mirrored poles), so its
//!   real part on the axis counts as fit error and the bound is only approximate; it
//!   adds fewer states (`deg G_h` per channel instead of `3 deg d`).
//!
//! References: C. K. Sanathanan & J. Koerner, "Transfer function synthesis as a ratio of
//! two complex polynomials", IEEE TAC 8(1), 1963; C. L. Lawson, *Contributions to the
//! theory of linear least maximum approximation*, PhD thesis, UCLA, 1961; G. J. Balas,
//! J. C. Doyle, K. Glover, A. Packard & R. Smith, *μ-Analysis and Synthesis Toolbox*,
//! MUSYN/MathWorks, 1991; P. M. Young, Int. J. Control 65(3), 1996; G. T. Wilson,
//! "Factorization of the covariance generating function of a pure moving average
//! process", SIAM J. Numer. Anal. 6(1), 1969 (Newton refinement of spectral factors).

use crate::lti::{poly_mul, TransferFunction};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// Default highest order tried by [`fit_magnitude`] and [`fit_g`].
pub const DEFAULT_MAX_ORDER: usize = 4;
/// Default tolerance of the weighted log10 error of a D fit (factor ≈ 1.12).
pub const DEFAULT_LOG_TOL: f64 = 0.05;
/// Default tolerance of the relative G fit error `|G_h − jg| / √(1 + g²)`.
pub const DEFAULT_G_TOL: f64 = 0.05;
/// Default relative improvement below which a higher order is not worth its states.
pub const DEFAULT_REL_IMPROVEMENT: f64 = 0.2;
/// Highest order accepted in the options (the fits are meant for low orders).
pub const MAX_SUPPORTED_ORDER: usize = 10;

const SK_ITERATIONS: usize = 25;
const LM_ITERATIONS: usize = 80;
const LAWSON_ROUNDS: usize = 12;
/// Bound on the log-parameters of a section (normalised frequency e^±25).
const LOG_PARAM_BOUND: f64 = 25.0;
/// Smallest damping ratio of a fitted pole or zero pair (D- and G-scales).
pub const MIN_DAMPING: f64 = 0.05;
/// Corner frequencies of a fit stay within this factor of the data's frequency range
/// (1: inside it — there are no data to justify corners outside).
pub const CORNER_SPAN: f64 = 1.0;

/// Invalid input or a numerical failure in a fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// No data point (or no point with positive weight).
    #[error("no frequency point with positive weight to fit")]
    NoData,
    /// Input slices have different lengths.
    #[error("length mismatch: {what} has {found} entries, omega has {expected}")]
    Length {
        /// Which slice.
        what: &'static str,
        /// Entries expected.
        expected: usize,
        /// Entries found.
        found: usize,
    },
    /// A frequency is not positive and finite.
    #[error("omega[{index}] = {value} must be positive and finite")]
    BadFrequency {
        /// Index of the point.
        index: usize,
        /// Value found.
        value: f64,
    },
    /// A magnitude is not positive and finite.
    #[error("magnitude[{index}] = {value} must be positive and finite")]
    BadMagnitude {
        /// Index of the point.
        index: usize,
        /// Value found.
        value: f64,
    },
    /// A data value is not finite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// Which slice.
        what: &'static str,
        /// Index of the point.
        index: usize,
        /// Value found.
        value: f64,
    },
    /// A weight is negative or not finite.
    #[error("weight[{index}] = {value} must be finite and non-negative")]
    BadWeight {
        /// Index of the point.
        index: usize,
        /// Value found.
        value: f64,
    },
    /// An option is out of range.
    #[error("invalid fit option: {0}")]
    InvalidOption(String),
    /// A polynomial is identically zero.
    #[error("polynomial is identically zero")]
    ZeroPolynomial,
    /// The eigenvalue iteration for polynomial roots did not converge.
    #[error("polynomial root finding did not converge (degree {degree})")]
    RootsNotConverged {
        /// Degree of the polynomial.
        degree: usize,
    },
    /// The transfer function handed to a factorization is not usable.
    #[error("invalid transfer function: {0}")]
    InvalidTransferFunction(String),
    /// A computed fit failed its own stability or finiteness check (internal failure).
    #[error("numerical failure in fit: {0}")]
    Numerical(String),
}

/// Settings of [`fit_magnitude`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Highest order tried (default [`DEFAULT_MAX_ORDER`]).
    pub max_order: usize,
    /// Accept the lowest order whose weighted max |log10 error| is at most this
    /// (default [`DEFAULT_LOG_TOL`]).
    pub tol: f64,
    /// If no order meets `tol`: take the lowest order whose error is at most
    /// `(1 + rel_improvement)` times the best (default [`DEFAULT_REL_IMPROVEMENT`]).
    pub rel_improvement: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            max_order: DEFAULT_MAX_ORDER,
            tol: DEFAULT_LOG_TOL,
            rel_improvement: DEFAULT_REL_IMPROVEMENT,
        }
    }
}

fn validate_common(max_order: usize, tol: f64, rel: f64) -> Result<(), FitError> {
    if max_order > MAX_SUPPORTED_ORDER {
        return Err(FitError::InvalidOption(format!(
            "max_order = {max_order} exceeds {MAX_SUPPORTED_ORDER}"
        )));
    }
    if !(tol.is_finite() && tol > 0.0) {
        return Err(FitError::InvalidOption(format!(
            "tol = {tol} must be positive"
        )));
    }
    if !(rel.is_finite() && rel >= 0.0) {
        return Err(FitError::InvalidOption(format!(
            "rel_improvement = {rel} must be non-negative"
        )));
    }
    Ok(())
}

impl FitOptions {
    /// Checks the ranges of the settings.
    ///
    /// # Errors
    /// [`FitError::InvalidOption`] for `max_order > MAX_SUPPORTED_ORDER`, a non-positive
    /// `tol` or a negative `rel_improvement`.
    pub fn validate(&self) -> Result<(), FitError> {
        validate_common(self.max_order, self.tol, self.rel_improvement)
    }
}

/// Result of [`fit_magnitude`].
#[derive(Debug, Clone, PartialEq)]
pub struct MagnitudeFit {
    /// The fit `d(s)`: stable, minimum phase, biproper (`deg num = deg den = order`).
    pub tf: TransferFunction,
    /// Order chosen.
    pub order: usize,
    /// `max ŵᵢ |log10 |d(jωᵢ)| − log10 mᵢ|` of the chosen fit (`ŵ = w / max w`).
    pub max_log_error: f64,
    /// `√(Σ ŵᵢ eᵢ² / Σ ŵᵢ)` with `eᵢ` the log10 errors.
    pub rms_log_error: f64,
    /// Whether `max_log_error ≤ tol`; `false` means the fallback rule chose the order
    /// (or a higher order failed its stability certificate and a lower one is returned).
    pub met_tolerance: bool,
    /// Weighted max log10 error of the best fit found at each order `0..=max_order`
    /// (orders above the chosen one may be absent when the search stopped early).
    pub errors_by_order: Vec<f64>,
}

/// Checked, normalised data: positive-weight points only, frequencies divided by `wc`.
struct Data {
    nu: Vec<f64>,
    w: Vec<f64>,
    wc: f64,
}

fn check_data(
    omega: &[f64],
    vals: &[f64],
    what: &'static str,
    positive: bool,
    weight: Option<&[f64]>,
) -> Result<(Data, Vec<usize>), FitError> {
    let n = omega.len();
    if vals.len() != n {
        return Err(FitError::Length {
            what,
            expected: n,
            found: vals.len(),
        });
    }
    if let Some(w) = weight {
        if w.len() != n {
            return Err(FitError::Length {
                what: "weight",
                expected: n,
                found: w.len(),
            });
        }
    }
    for (index, &value) in omega.iter().enumerate() {
        if !(value.is_finite() && value > 0.0) {
            return Err(FitError::BadFrequency { index, value });
        }
    }
    for (index, &value) in vals.iter().enumerate() {
        if positive && !(value.is_finite() && value > 0.0) {
            return Err(FitError::BadMagnitude { index, value });
        }
        if !value.is_finite() {
            return Err(FitError::NonFinite { what, index, value });
        }
    }
    let raw: Vec<f64> = match weight {
        Some(w) => {
            for (index, &value) in w.iter().enumerate() {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(FitError::BadWeight { index, value });
                }
            }
            w.to_vec()
        }
        None => vec![1.0; n],
    };
    let wmax = raw.iter().copied().fold(0.0, f64::max);
    if wmax <= 0.0 {
        return Err(FitError::NoData);
    }
    let keep: Vec<usize> = (0..n).filter(|&i| raw[i] > 0.0).collect();
    let lo = keep.iter().map(|&i| omega[i]).fold(f64::INFINITY, f64::min);
    let hi = keep.iter().map(|&i| omega[i]).fold(0.0, f64::max);
    let wc = (lo * hi).sqrt();
    let data = Data {
        nu: keep.iter().map(|&i| omega[i] / wc).collect(),
        w: keep.iter().map(|&i| raw[i] / wmax).collect(),
        wc,
    };
    Ok((data, keep))
}

// ---------------------------------------------------------------------------------
// Polynomial roots
// ---------------------------------------------------------------------------------

/// Roots of a real polynomial `p(x) = p[0] xⁿ + … + p[n]` (descending coefficients).
///
/// Method: eigenvalues of the companion matrix after Parlett–Reinsch balancing (real
/// Schur form), then up to a few Newton steps on `p` for each root, kept only when they
/// reduce `|p(x)|`. Complex roots are returned in exactly conjugate pairs.
///
/// # Errors
/// [`FitError::ZeroPolynomial`] if every coefficient is zero,
/// [`FitError::NonFinite`] for a NaN or infinite coefficient,
/// [`FitError::RootsNotConverged`] if the Schur iteration fails.
pub fn poly_roots(p: &[f64]) -> Result<Vec<Complex64>, FitError> {
    if let Some((index, &value)) = p.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(FitError::NonFinite {
            what: "polynomial",
            index,
            value,
        });
    }
    let first = p
        .iter()
        .position(|&x| x != 0.0)
        .ok_or(FitError::ZeroPolynomial)?;
    let p = &p[first..];
    // Roots at zero: trailing zero coefficients.
    let last = p.iter().rposition(|&x| x != 0.0).unwrap_or(0);
    let zeros_at_origin = p.len() - 1 - last;
    let q = &p[..=last];
    let n = q.len() - 1;
    let mut roots = vec![Complex64::new(0.0, 0.0); zeros_at_origin];
    if n == 0 {
        return Ok(roots);
    }
    if n == 1 {
        roots.push(Complex64::new(-q[1] / q[0], 0.0));
        return Ok(roots);
    }
    let mut comp = DMatrix::zeros(n, n);
    for j in 0..n {
        comp[(0, j)] = -q[j + 1] / q[0];
    }
    for i in 1..n {
        comp[(i, i - 1)] = 1.0;
    }
    if !comp.iter().all(|v| v.is_finite()) {
        return Err(FitError::RootsNotConverged { degree: n });
    }
    nalgebra::linalg::balancing::balance_parlett_reinsch(&mut comp);
    let schur = nalgebra::linalg::Schur::try_new(comp, f64::EPSILON, 1000 * n)
        .ok_or(FitError::RootsNotConverged { degree: n })?;
    let eig = schur.complex_eigenvalues();
    let mut reals = Vec::new();
    let mut uppers = Vec::new();
    let mut lowers = 0usize;
    for z in eig.iter() {
        if !(z.re.is_finite() && z.im.is_finite()) {
            return Err(FitError::RootsNotConverged { degree: n });
        }
        if z.im == 0.0 {
            reals.push(z.re);
        } else if z.im > 0.0 {
            uppers.push(*z);
        } else {
            lowers += 1;
        }
    }
    if lowers != uppers.len() {
        return Err(FitError::RootsNotConverged { degree: n });
    }
    for r in reals {
        roots.push(newton_polish(q, Complex64::new(r, 0.0), true));
    }
    for z in uppers {
        let z = newton_polish(q, z, false);
        roots.push(z);
        roots.push(z.conj());
    }
    Ok(roots)
}

fn newton_polish(p: &[f64], z0: Complex64, real: bool) -> Complex64 {
    let eval = |z: Complex64| -> (Complex64, Complex64) {
        let mut v = Complex64::new(0.0, 0.0);
        let mut dv = Complex64::new(0.0, 0.0);
        for &c in p {
            dv = dv * z + v;
            v = v * z + c;
        }
        (v, dv)
    };
    let mut z = z0;
    let (mut v, _) = eval(z);
    for _ in 0..4 {
        let (vz, dz) = eval(z);
        if dz.norm() == 0.0 {
            break;
        }
        let mut step = vz / dz;
        if real {
            step.im = 0.0;
        }
        let cand = z - step;
        let (vc, _) = eval(cand);
        if vc.norm() < v.norm() {
            z = cand;
            v = vc;
        } else {
            break;
        }
    }
    z
}

/// Monic real polynomial (descending) with the given roots; complex roots must come in
/// conjugate pairs (the imaginary parts of the product are dropped).
pub fn poly_from_roots(roots: &[Complex64]) -> Vec<f64> {
    let mut acc = vec![Complex64::new(1.0, 0.0)];
    for &r in roots {
        let mut next = vec![Complex64::new(0.0, 0.0); acc.len() + 1];
        for (i, &a) in acc.iter().enumerate() {
            next[i] += a;
            next[i + 1] -= a * r;
        }
        acc = next;
    }
    acc.iter().map(|c| c.re).collect()
}

// ---------------------------------------------------------------------------------
// D-scale magnitude fit
// ---------------------------------------------------------------------------------

/// Parameter layout for order `k`: `[κ, (αn, βn, αd, βd) × ⌊k/2⌋, (γn, γd) if k odd]`,
/// section `s² + e^α s + e^β`, linear factor `s + e^γ`, in normalised frequency.
fn n_params(k: usize) -> usize {
    1 + 4 * (k / 2) + 2 * (k % 2)
}

/// `ln |d(jν)|` and, if `grad` is given, its gradient with respect to the parameters;
/// `ex[i] = e^{θ[i]}` is precomputed by the caller.
fn log_mag(theta: &[f64], ex: &[f64], k: usize, nu: f64, grad: Option<&mut [f64]>) -> f64 {
    let nu2 = nu * nu;
    let mut val = theta[0];
    let quad = |a1: f64, a0: f64| -> (f64, f64, f64) {
        let re = a0 - nu2;
        let im2 = a1 * a1 * nu2;
        let q = re * re + im2;
        (0.5 * q.ln(), im2 / q, re * a0 / q)
    };
    let lin = |a: f64| -> (f64, f64) {
        let a2 = a * a;
        let q = a2 + nu2;
        (0.5 * q.ln(), a2 / q)
    };
    let mut g = grad;
    if let Some(g) = g.as_deref_mut() {
        g[0] = 1.0;
    }
    for j in 0..k / 2 {
        let o = 1 + 4 * j;
        let (ln_n, da_n, db_n) = quad(ex[o], ex[o + 1]);
        let (ln_d, da_d, db_d) = quad(ex[o + 2], ex[o + 3]);
        val += ln_n - ln_d;
        if let Some(g) = g.as_deref_mut() {
            g[o] = da_n;
            g[o + 1] = db_n;
            g[o + 2] = -da_d;
            g[o + 3] = -db_d;
        }
    }
    if k % 2 == 1 {
        let o = 1 + 4 * (k / 2);
        let (ln_n, dn) = lin(ex[o]);
        let (ln_d, dd) = lin(ex[o + 1]);
        val += ln_n - ln_d;
        if let Some(g) = g {
            g[o] = dn;
            g[o + 1] = -dd;
        }
    }
    val
}

fn exps(theta: &[f64]) -> Vec<f64> {
    theta.iter().map(|t| t.exp()).collect()
}

/// Natural-log residuals `ln|d(jνᵢ)| − yᵢ`.
fn residuals(theta: &[f64], k: usize, nu: &[f64], y: &[f64]) -> Vec<f64> {
    let ex = exps(theta);
    nu.iter()
        .zip(y)
        .map(|(&v, &yi)| log_mag(theta, &ex, k, v, None) - yi)
        .collect()
}

fn weighted_max(r: &[f64], w: &[f64]) -> f64 {
    r.iter()
        .zip(w)
        .map(|(ri, wi)| (ri * wi).abs())
        .fold(0.0, f64::max)
}

/// Log of the largest normalised corner frequency a fit may use: the data's span
/// `max(ν_max, 1/ν_min)` widened by [`CORNER_SPAN`], at most [`LOG_PARAM_BOUND`].
fn log_span(nu: &[f64]) -> f64 {
    let r = nu.iter().fold(1.0f64, |acc, &v| acc.max(v).max(1.0 / v));
    (r * CORNER_SPAN).ln().min(LOG_PARAM_BOUND)
}

/// Keeps every factor well conditioned: quadratic sections `s² + e^α s + e^β` with natural
/// frequency `e^{β/2}` and both roots inside `[e^{−b}, e^{b}]` and damping ratio at least
/// [`MIN_DAMPING`] (`α ≥ ln(2ζ_min) + β/2`, `α ≤ b`, `α ≤ β + b`), linear factors
/// `s + e^γ` with `|γ| ≤ b`, where `b = span` (see [`log_span`]). Without this a fit may
/// place a nearly undamped zero where the weights are small, and `d⁻¹` then has a mode on
/// the imaginary axis that no controller can stabilize.
fn clamp_params(theta: &mut [f64], k: usize, span: f64) {
    let b = span;
    for j in 0..k / 2 {
        let o = 1 + 4 * j;
        for (ia, ib) in [(o, o + 1), (o + 2, o + 3)] {
            let beta = theta[ib].clamp(-2.0 * b, 2.0 * b);
            let lo = (2.0 * MIN_DAMPING).ln() + 0.5 * beta;
            let hi = b.min(beta + b);
            theta[ib] = beta;
            theta[ia] = theta[ia].clamp(lo, hi.max(lo));
        }
    }
    if k % 2 == 1 {
        let o = 1 + 4 * (k / 2);
        theta[o] = theta[o].clamp(-b, b);
        theta[o + 1] = theta[o + 1].clamp(-b, b);
    }
}

/// Levenberg–Marquardt on `Σ λᵢ wᵢ² rᵢ²`; returns the final objective.
fn levenberg_marquardt(theta: &mut Vec<f64>, k: usize, nu: &[f64], y: &[f64], w2l: &[f64]) -> f64 {
    let span = log_span(nu);
    let np = theta.len();
    let objective = |th: &[f64]| -> f64 {
        let ex = exps(th);
        nu.iter()
            .zip(y)
            .zip(w2l)
            .map(|((&v, &yi), &c)| {
                let r = log_mag(th, &ex, k, v, None) - yi;
                c * r * r
            })
            .sum()
    };
    let mut f = objective(theta);
    let mut mu = 1e-3;
    let mut grad = vec![0.0; np];
    let mut stalls = 0;
    for _ in 0..LM_ITERATIONS {
        let ex = exps(theta);
        let mut hf = vec![0.0; np * np];
        let mut g = DVector::<f64>::zeros(np);
        for ((&v, &yi), &c) in nu.iter().zip(y).zip(w2l) {
            let r = log_mag(theta, &ex, k, v, Some(&mut grad)) - yi;
            for a in 0..np {
                let ca = c * grad[a];
                g[a] += ca * r;
                let row = &mut hf[a * np..(a + 1) * np];
                for b in a..np {
                    row[b] += ca * grad[b];
                }
            }
        }
        let h = DMatrix::<f64>::from_fn(np, np, |a, b| {
            if b >= a {
                hf[a * np + b]
            } else {
                hf[b * np + a]
            }
        });
        let hmax = (0..np).map(|a| h[(a, a)]).fold(0.0, f64::max).max(1e-300);
        let mut improved = false;
        for _ in 0..12 {
            let mut m = h.clone();
            for a in 0..np {
                m[(a, a)] += mu * h[(a, a)] + mu * 1e-9 * hmax;
            }
            let step = match m.cholesky() {
                Some(ch) => ch.solve(&(-&g)),
                None => {
                    mu *= 10.0;
                    continue;
                }
            };
            let mut cand: Vec<f64> = theta.iter().zip(step.iter()).map(|(t, s)| t + s).collect();
            clamp_params(&mut cand, k, span);
            let fc = objective(&cand);
            if fc.is_finite() && fc < f {
                let rel = (f - fc) / f.max(1e-300);
                *theta = cand;
                f = fc;
                mu = (mu / 3.0).max(1e-12);
                improved = true;
                stalls = if rel < 1e-7 { stalls + 1 } else { 0 };
                break;
            }
            mu *= 4.0;
        }
        if !improved || stalls >= 2 || f == 0.0 {
            break;
        }
    }
    f
}

/// LM followed by Lawson reweighting toward the weighted minimax fit; returns the
/// parameters with the smallest weighted max residual and that residual (natural log).
fn minimax_refine(
    theta0: Vec<f64>,
    k: usize,
    d: &Data,
    y: &[f64],
    rounds: usize,
) -> (Vec<f64>, f64) {
    let n = d.nu.len();
    let mut lambda = vec![1.0 / n as f64; n];
    let mut theta = theta0;
    let mut best = (theta.clone(), f64::INFINITY);
    let mut since_best = 0;
    for _ in 0..rounds {
        let w2l: Vec<f64> = d.w.iter().zip(&lambda).map(|(w, l)| w * w * l).collect();
        levenberg_marquardt(&mut theta, k, &d.nu, y, &w2l);
        let r = residuals(&theta, k, &d.nu, y);
        let e = weighted_max(&r, &d.w);
        if e < best.1 * (1.0 - 1e-3) {
            best = (theta.clone(), e);
            since_best = 0;
        } else {
            if e < best.1 {
                best = (theta.clone(), e);
            }
            since_best += 1;
            if since_best >= 3 {
                break;
            }
        }
        let mut sum = 0.0;
        for i in 0..n {
            lambda[i] *= (r[i] * d.w[i]).abs();
            sum += lambda[i];
        }
        if !(sum > 0.0 && sum.is_finite()) {
            break;
        }
        // Keep a floor so that no point is dropped for good.
        let floor = 1e-6 / n as f64;
        for l in lambda.iter_mut() {
            *l = (*l / sum).max(floor);
        }
    }
    best
}

/// Best gain `κ` (weighted least squares) for the shape given by the other parameters.
fn set_gain(theta: &mut [f64], k: usize, d: &Data, y: &[f64]) {
    theta[0] = 0.0;
    let ex = exps(theta);
    let (mut num, mut den) = (0.0, 0.0);
    for ((&v, &yi), &w) in d.nu.iter().zip(y).zip(&d.w) {
        let r = yi - log_mag(theta, &ex, k, v, None);
        num += w * w * r;
        den += w * w;
    }
    theta[0] = num / den;
}

/// Groups left-half-plane roots into `⌊k/2⌋` quadratic factors `(ln p, ln q)` of
/// `s² + p s + q` and, for odd `k`, one linear factor `ln a` of `s + a`.
fn group_roots(roots: &[Complex64]) -> (Vec<(f64, f64)>, Option<f64>) {
    let tiny = 1e-9;
    let mut reals: Vec<f64> = Vec::new();
    let mut quads = Vec::new();
    for z in roots {
        let mag = z.norm().max(tiny);
        if z.im.abs() > 1e-12 * mag {
            if z.im > 0.0 {
                let re = z.re.min(-1e-6 * mag);
                quads.push(((-2.0 * re).ln(), (re * re + z.im * z.im).ln()));
            }
        } else {
            reals.push(z.re.min(-1e-6 * mag).min(-tiny));
        }
    }
    reals.sort_by(f64::total_cmp);
    let mut lin = None;
    let mut it = reals.chunks(2);
    for ch in &mut it {
        if ch.len() == 2 {
            quads.push(((-(ch[0] + ch[1])).ln(), (ch[0] * ch[1]).ln()));
        } else {
            lin = Some((-ch[0]).ln());
        }
    }
    (quads, lin)
}

/// Map a root `x` of a polynomial in `x = ω²` to the left-half-plane root `s` of the
/// factor in `s` (`s² = −x`); roots on the positive `x` axis (which would put a root of
/// `|d|²` on the frequency axis) are reflected to the negative axis, roots at `x = 0`
/// moved to a small positive frequency.
fn x_root_to_s(x: Complex64, small: f64) -> Complex64 {
    let mut x = x;
    if x.im.abs() <= 1e-12 * x.norm() && x.re > 0.0 {
        x = Complex64::new(-x.re, 0.0);
    }
    if x.norm() < small * small {
        x = Complex64::new(-small * small, 0.0);
    }
    let s = -(-x).sqrt();
    if s.re >= 0.0 {
        Complex64::new(-1e-6 * s.norm().max(small), s.im)
    } else {
        s
    }
}

/// Sanathanan–Koerner start for order `k ≥ 1`: fit `|d|² ≈ A(x)/B(x)`, `x = ν²`,
/// `B(0) = 1`, spectrally factor, return the parameter vector.
fn sk_start(k: usize, d: &Data, y: &[f64]) -> Option<Vec<f64>> {
    let n = d.nu.len();
    let ybar = y.iter().sum::<f64>() / n as f64;
    let x: Vec<f64> = d.nu.iter().map(|v| v * v).collect();
    let q: Vec<f64> = y.iter().map(|yi| (2.0 * (yi - ybar)).exp()).collect();
    let nunk = 2 * k + 1;
    let mut bprev = vec![1.0_f64; n];
    let mut sol: Option<DVector<f64>> = None;
    for _ in 0..SK_ITERATIONS {
        let mut a = DMatrix::<f64>::zeros(n, nunk);
        let mut rhs = DVector::<f64>::zeros(n);
        for i in 0..n {
            let s = d.w[i] / (q[i] * bprev[i].abs().max(1e-300));
            let mut p = 1.0;
            for j in 0..=k {
                a[(i, j)] = s * p;
                if j >= 1 {
                    a[(i, k + j)] = -s * q[i] * p;
                }
                p *= x[i];
            }
            rhs[i] = s * q[i];
        }
        let z = scaled_lstsq(&a, &rhs)?;
        let mut change = 0.0;
        for i in 0..n {
            let mut b = 1.0;
            let mut p = 1.0;
            for j in 1..=k {
                p *= x[i];
                b += z[k + j] * p;
            }
            change += ((b - bprev[i]) / bprev[i]).abs();
            bprev[i] = b;
        }
        sol = Some(z);
        if change / (n as f64) < 1e-10 {
            break;
        }
    }
    let z = sol?;
    // Descending coefficients in x.
    let a_desc: Vec<f64> = (0..=k).rev().map(|j| z[j]).collect();
    let mut b_desc: Vec<f64> = (1..=k).rev().map(|j| z[k + j]).collect();
    b_desc.push(1.0);
    let small = d.nu.iter().copied().fold(f64::INFINITY, f64::min) * 1e-3;
    let big = d.nu.iter().copied().fold(0.0, f64::max) * 1e3;
    let s_roots = |p: &[f64]| -> Option<Vec<Complex64>> {
        let r = poly_roots(p).ok()?;
        let mut s: Vec<Complex64> = r.iter().map(|&x| x_root_to_s(x, small)).collect();
        // Missing degree (leading coefficients that vanished): roots at "infinity".
        while s.len() < k {
            s.push(Complex64::new(-big, 0.0));
        }
        Some(s)
    };
    let zeros = s_roots(&a_desc)?;
    let poles = s_roots(&b_desc)?;
    let (qz, lz) = group_roots(&zeros);
    let (qp, lp) = group_roots(&poles);
    if qz.len() != k / 2 || qp.len() != k / 2 || lz.is_some() != (k % 2 == 1) {
        return None;
    }
    let mut theta = vec![0.0; n_params(k)];
    for j in 0..k / 2 {
        let o = 1 + 4 * j;
        theta[o] = qz[j].0;
        theta[o + 1] = qz[j].1;
        theta[o + 2] = qp[j].0;
        theta[o + 3] = qp[j].1;
    }
    if let (Some(a), Some(b)) = (lz, lp) {
        let o = 1 + 4 * (k / 2);
        theta[o] = a;
        theta[o + 1] = b;
    }
    clamp_params(&mut theta, k, log_span(&d.nu));
    if theta.iter().any(|t| !t.is_finite()) {
        return None;
    }
    set_gain(&mut theta, k, d, y);
    Some(theta)
}

/// Least squares `min ‖A z − b‖` with column equilibration and a truncated SVD.
fn scaled_lstsq(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
    if !(a.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite())) {
        return None;
    }
    let nc = a.ncols();
    let scales: Vec<f64> = (0..nc)
        .map(|j| {
            let c = a.column(j).norm();
            if c > 0.0 && c.is_finite() {
                1.0 / c
            } else {
                1.0
            }
        })
        .collect();
    let mut a2 = a.clone();
    for (j, s) in scales.iter().enumerate() {
        a2.column_mut(j).scale_mut(*s);
    }
    let svd = a2.try_svd(true, true, f64::EPSILON, 1000 * (nc + 1))?;
    let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let z = svd.solve(b, 1e-13 * smax).ok()?;
    let out = DVector::from_fn(nc, |j, _| z[j] * scales[j]);
    if out.iter().all(|v| v.is_finite()) {
        Some(out)
    } else {
        None
    }
}

/// Order `k` start from the order `k − 1` parameters: one more pole–zero pair at the
/// normalised frequency `nu_w`, split by the factor `e^{2 split}` (`split = 0`: an exact
/// cancellation, the order `k − 1` function itself).
fn continuation_start(prev: &[f64], k: usize, nu_w: f64, split: f64, span: f64) -> Vec<f64> {
    let lw = nu_w.ln();
    let mut theta = prev.to_vec();
    if k % 2 == 1 {
        theta.push(lw + split);
        theta.push(lw - split);
    } else {
        // Previous order was odd: merge its linear factors with a new real root at nu_w.
        let gd = theta
            .pop()
            .expect("odd order has a linear denominator factor");
        let gn = theta
            .pop()
            .expect("odd order has a linear numerator factor");
        let (an, ad) = (gn.exp(), gd.exp());
        let (bn, bd) = (nu_w * split.exp(), nu_w / split.exp());
        theta.push((an + bn).ln());
        theta.push((an * bn).ln());
        theta.push((ad + bd).ln());
        theta.push((ad * bd).ln());
    }
    clamp_params(&mut theta, k, span);
    theta
}

/// Transfer function in physical frequency from normalised parameters.
fn theta_to_tf(theta: &[f64], k: usize, wc: f64) -> Result<TransferFunction, FitError> {
    let mut num = vec![theta[0].exp()];
    let mut den = vec![1.0];
    for j in 0..k / 2 {
        let o = 1 + 4 * j;
        num = poly_mul(
            &num,
            &[1.0, theta[o].exp() * wc, theta[o + 1].exp() * wc * wc],
        );
        den = poly_mul(
            &den,
            &[1.0, theta[o + 2].exp() * wc, theta[o + 3].exp() * wc * wc],
        );
    }
    if k % 2 == 1 {
        let o = 1 + 4 * (k / 2);
        num = poly_mul(&num, &[1.0, theta[o].exp() * wc]);
        den = poly_mul(&den, &[1.0, theta[o + 1].exp() * wc]);
    }
    TransferFunction::new(&num, &den).map_err(|e| FitError::Numerical(e.to_string()))
}

/// `true` if every root of `p` has a negative real part.
pub fn is_hurwitz(p: &[f64]) -> Result<bool, FitError> {
    Ok(poly_roots(p)?.iter().all(|z| z.re < 0.0))
}

/// Fits a stable, minimum-phase, biproper `d(s)` to magnitudes `mag(ω) > 0`.
///
/// `|d(jω)| ≈ mag(ω)` in the weighted log-Chebyshev sense, at the lowest order meeting
/// `opts.tol` (see the module documentation for the criterion, the fallback rule and
/// the method). `weight` (non-negative, not all zero; `None` = all ones) sets the
/// relative importance of each frequency; zero-weight points are ignored.
///
/// # Errors
/// [`FitError`] for mismatched lengths, non-positive or non-finite frequencies or
/// magnitudes, bad weights or options. Numerical trouble at one order never fails
/// the fit: that order's start is skipped and the best order found is returned.
pub fn fit_magnitude(
    omega: &[f64],
    mag: &[f64],
    weight: Option<&[f64]>,
    opts: &FitOptions,
) -> Result<MagnitudeFit, FitError> {
    opts.validate()?;
    if omega.is_empty() {
        return Err(FitError::NoData);
    }
    let (data, keep) = check_data(omega, mag, "magnitude", true, weight)?;
    let y: Vec<f64> = keep.iter().map(|&i| mag[i].ln()).collect();
    let tol_ln = opts.tol * std::f64::consts::LN_10;

    let mut fits: Vec<(Vec<f64>, f64)> = Vec::new();
    // Order 0: the weighted minimax constant.
    let mut theta0 = vec![0.0];
    set_gain(&mut theta0, 0, &data, &y);
    fits.push(minimax_refine(theta0, 0, &data, &y, LAWSON_ROUNDS));
    for k in 1..=opts.max_order {
        if fits[k - 1].1 <= tol_ln {
            break;
        }
        let prev = &fits[k - 1].0;
        let r = residuals(prev, k - 1, &data.nu, &y);
        let worst = (0..r.len())
            .max_by(|&a, &b| {
                (r[a] * data.w[a])
                    .abs()
                    .total_cmp(&(r[b] * data.w[b]).abs())
            })
            .expect("at least one point");
        let mut starts = vec![continuation_start(
            prev,
            k,
            data.nu[worst],
            0.02,
            log_span(&data.nu),
        )];
        if let Some(t) = sk_start(k, &data, &y) {
            starts.push(t);
        }
        // Least squares from every start, then Lawson rounds from the best one.
        let mut best = (Vec::new(), f64::INFINITY);
        for s in starts {
            let cand = minimax_refine(s, k, &data, &y, 1);
            if cand.1 < best.1 {
                best = cand;
            }
        }
        let refined = minimax_refine(best.0.clone(), k, &data, &y, LAWSON_ROUNDS);
        if refined.1 < best.1 {
            best = refined;
        }
        // Never worse than the lower order (a cancelling pair reproduces it).
        if best.1 > fits[k - 1].1 {
            best = (
                continuation_start(prev, k, data.nu[worst], 0.0, log_span(&data.nu)),
                fits[k - 1].1,
            );
        }
        fits.push(best);
    }
    let errs: Vec<f64> = fits.iter().map(|f| f.1).collect();
    let best_err = errs.iter().copied().fold(f64::INFINITY, f64::min);
    let (order, met) = match errs.iter().position(|&e| e <= tol_ln) {
        Some(k) => (k, true),
        None => (
            errs.iter()
                .position(|&e| e <= best_err * (1.0 + opts.rel_improvement))
                .expect("the best order satisfies its own bound"),
            false,
        ),
    };
    // Certify stability and minimum phase of the polynomials actually returned; should
    // rounding push a root onto the axis (only conceivable for extremely lightly damped
    // factors), fall back to the next lower order and report the tolerance as not met.
    let mut chosen = None;
    for k in (0..=order).rev() {
        let tf = theta_to_tf(&fits[k].0, k, data.wc)?;
        let ok = k == 0
            || (is_hurwitz(&tf.num).unwrap_or(false) && is_hurwitz(&tf.den).unwrap_or(false));
        if ok {
            chosen = Some((k, tf));
            break;
        }
    }
    let (order, tf) = chosen.expect("order 0 is a positive constant");
    let met = met && errs[order] <= tol_ln;
    // Report errors of the transfer function itself, at the kept frequencies.
    let mut emax: f64 = 0.0;
    let (mut s2, mut sw) = (0.0, 0.0);
    for (idx, &i) in keep.iter().enumerate() {
        let v = tf.eval(Complex64::new(0.0, omega[i])).norm();
        let e = (v.log10() - mag[i].log10()).abs();
        let w = data.w[idx];
        emax = emax.max(w * e);
        s2 += w * e * e;
        sw += w;
    }
    if !emax.is_finite() {
        return Err(FitError::Numerical("non-finite fit error".into()));
    }
    Ok(MagnitudeFit {
        tf,
        order,
        max_log_error: emax,
        rms_log_error: (s2 / sw).sqrt(),
        met_tolerance: met && emax <= opts.tol * (1.0 + 1e-9),
        errors_by_order: errs.iter().map(|e| e / std::f64::consts::LN_10).collect(),
    })
}

// ---------------------------------------------------------------------------------
// G-scales
// ---------------------------------------------------------------------------------

/// How [`fit_g`] represents `j g(ω)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GMethod {
    /// Exact: `G_h = n/(d d~)` para-skew (`G_h(−s) = −G_h(s)`, purely imaginary on the
    /// axis, poles mirrored), fitted as the odd real-rational `g(ω) = ω P(ω²)/Q(ω²)` with
    /// `Q = |d|² > 0`; `G_s = d²/e`. The scaled plant then carries the all-pass
    /// `U = d~/d` on the real block's rows, and `U G_h G_s = n/e` is stable, so the
    /// K-step bounds `Γ(ω)` exactly for the fitted `g`. States per real channel: `3 deg d`.
    #[default]
    ParaSkew,
    /// Approximate: a stable `G_h` with `G_h(jω) ≈ j g(ω)` (its real part on the axis
    /// cannot vanish and counts as error); `G_s = d_h/e`. States per channel: `deg G_h`.
    Stable,
}

/// Settings of [`fit_g`].
#[derive(Debug, Clone, PartialEq)]
pub struct GFitOptions {
    /// Representation of the fit (default [`GMethod::ParaSkew`]).
    pub method: GMethod,
    /// Highest order tried: `deg G_h` for [`GMethod::Stable`], `deg d` (half the degree
    /// of `G_h`) for [`GMethod::ParaSkew`] (default [`DEFAULT_MAX_ORDER`]).
    pub max_order: usize,
    /// Accept the lowest order whose weighted max of `|G_h(jω) − j g| / √(1 + g²)` is at
    /// most this (default [`DEFAULT_G_TOL`]).
    pub tol: f64,
    /// Fallback rule as in [`FitOptions::rel_improvement`].
    pub rel_improvement: f64,
}

impl Default for GFitOptions {
    fn default() -> Self {
        Self {
            method: GMethod::default(),
            max_order: DEFAULT_MAX_ORDER,
            tol: DEFAULT_G_TOL,
            rel_improvement: DEFAULT_REL_IMPROVEMENT,
        }
    }
}

impl GFitOptions {
    /// Checks the ranges of the settings.
    ///
    /// # Errors
    /// As [`FitOptions::validate`].
    pub fn validate(&self) -> Result<(), FitError> {
        validate_common(self.max_order, self.tol, self.rel_improvement)
    }
}

/// Result of [`fit_g`]: `G_h(jω) ≈ j g(ω)` and its spectral factor `G_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct GFit {
    /// [`GMethod::ParaSkew`]: `G_h = n/(d d~)` with `n` odd, `d` Hurwitz.
    /// [`GMethod::Stable`]: stable, proper `G_h = n_h / d_h`.
    pub gh: TransferFunction,
    /// Stable, minimum-phase spectral factor with `|G_s|² (1 + |G_h|²) = 1` on the axis
    /// ([`g_spectral_factor`]).
    pub gs: TransferFunction,
    /// States the pair adds per real channel in the scaled plant ([`g_states`]).
    pub order: usize,
    /// Weighted max of `|G_h(jωᵢ) − j gᵢ| / √(1 + gᵢ²)` of the chosen fit.
    pub max_error: f64,
    /// Whether `max_error ≤ tol`; `false` means the fallback rule chose the order.
    pub met_tolerance: bool,
    /// Best error found at each order tried.
    pub errors_by_order: Vec<f64>,
}

/// Evaluates a polynomial given in ascending coefficients at a complex point.
fn eval_asc(p: &[f64], s: Complex64) -> Complex64 {
    p.iter()
        .rev()
        .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c)
}

/// Reflects roots into the left half-plane and keeps them well damped
/// (`Re z ≤ −ζ_min |z|` with [`MIN_DAMPING`], and `|z|` at least `small`).
fn stabilize_roots(roots: &mut [Complex64], small: f64) {
    for z in roots.iter_mut() {
        if z.re > 0.0 {
            z.re = -z.re;
        }
        let m = z.norm().max(small);
        if z.re > -MIN_DAMPING * m {
            z.re = -MIN_DAMPING * m;
        }
    }
}

/// Best numerator (ascending, degree `k`) for a fixed denominator (ascending, monic):
/// `min Σ cᵢ² |n(jνᵢ)/d(jνᵢ) − yᵢ|²`.
fn numerator_for(
    den_asc: &[f64],
    k: usize,
    nu: &[f64],
    target: &[Complex64],
    c: &[f64],
) -> Option<Vec<f64>> {
    let n = nu.len();
    let mut a = DMatrix::<f64>::zeros(2 * n, k + 1);
    let mut b = DVector::<f64>::zeros(2 * n);
    for i in 0..n {
        let s = Complex64::new(0.0, nu[i]);
        let dv = eval_asc(den_asc, s);
        let mut p = Complex64::new(1.0, 0.0);
        for j in 0..=k {
            let v = p / dv * c[i];
            a[(2 * i, j)] = v.re;
            a[(2 * i + 1, j)] = v.im;
            p *= s;
        }
        b[2 * i] = target[i].re * c[i];
        b[2 * i + 1] = target[i].im * c[i];
    }
    scaled_lstsq(&a, &b).map(|z| z.iter().copied().collect())
}

/// Sanathanan–Koerner iteration for `G_h` of order `k ≥ 1` in normalised frequency,
/// wrapped in Lawson reweighting toward the weighted minimax fit: returns the ascending
/// (numerator, monic denominator) with the smallest weighted max error
/// `max cᵢ |G_h(jνᵢ) − targetᵢ|` met along the iteration, and that error.
fn g_sk(
    k: usize,
    nu: &[f64],
    target: &[Complex64],
    c: &[f64],
) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let n = nu.len();
    let lo = nu.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = nu.iter().copied().fold(0.0, f64::max);
    // Start: poles spread log-uniformly over the band (all stable).
    let roots: Vec<Complex64> = (0..k)
        .map(|j| {
            let t = (j as f64 + 0.5) / k as f64;
            Complex64::new(-(lo.ln() + t * (hi.ln() - lo.ln())).exp(), 0.0)
        })
        .collect();
    let mut den: Vec<f64> = poly_from_roots(&roots).into_iter().rev().collect();
    let mut lambda = vec![1.0_f64; n];
    let mut best: Option<(Vec<f64>, Vec<f64>, f64)> = None;
    let mut since_best = 0;
    for round in 0..LAWSON_ROUNDS {
        let cw: Vec<f64> = c.iter().zip(&lambda).map(|(ci, l)| ci * l.sqrt()).collect();
        let iters = if round == 0 { SK_ITERATIONS } else { 6 };
        let (num_asc, den_asc) = g_sk_run(k, nu, target, &cw, &den, iters, lo * 1e-3)?;
        let errs: Vec<f64> = (0..n)
            .map(|i| {
                let s = Complex64::new(0.0, nu[i]);
                c[i] * (eval_asc(&num_asc, s) / eval_asc(&den_asc, s) - target[i]).norm()
            })
            .collect();
        let err = errs.iter().copied().fold(0.0, f64::max);
        if !err.is_finite() {
            break;
        }
        match &best {
            Some(b) if err >= b.2 * (1.0 - 1e-3) => {
                if err < b.2 {
                    best = Some((num_asc, den_asc.clone(), err));
                }
                since_best += 1;
                if since_best >= 3 {
                    break;
                }
            }
            _ => {
                best = Some((num_asc, den_asc.clone(), err));
                since_best = 0;
            }
        }
        den = den_asc;
        let mut sum = 0.0;
        for (l, e) in lambda.iter_mut().zip(&errs) {
            *l *= e;
            sum += *l;
        }
        if !(sum > 0.0 && sum.is_finite()) {
            break;
        }
        let floor = 1e-6;
        for l in lambda.iter_mut() {
            *l = (*l * n as f64 / sum).max(floor);
        }
    }
    best
}

/// `iters` Sanathanan–Koerner steps from the ascending monic denominator `den0`, each
/// followed by pole reflection; returns the numerator re-solved for the last
/// denominator, and that denominator.
fn g_sk_run(
    k: usize,
    nu: &[f64],
    target: &[Complex64],
    c: &[f64],
    den0: &[f64],
    iters: usize,
    small: f64,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = nu.len();
    let nunk = 2 * k + 1;
    let mut den_prev = den0.to_vec();
    for _ in 0..iters {
        let mut a = DMatrix::<f64>::zeros(2 * n, nunk);
        let mut b = DVector::<f64>::zeros(2 * n);
        for i in 0..n {
            let s = Complex64::new(0.0, nu[i]);
            let wgt = c[i] / eval_asc(&den_prev, s).norm().max(1e-300);
            let mut p = Complex64::new(1.0, 0.0);
            let mut powers = Vec::with_capacity(k + 1);
            for _ in 0..=k {
                powers.push(p);
                p *= s;
            }
            for j in 0..=k {
                let v = powers[j] * wgt;
                a[(2 * i, j)] = v.re;
                a[(2 * i + 1, j)] = v.im;
            }
            for j in 0..k {
                let v = -target[i] * powers[j] * wgt;
                a[(2 * i, k + 1 + j)] = v.re;
                a[(2 * i + 1, k + 1 + j)] = v.im;
            }
            let r = target[i] * powers[k] * wgt;
            b[2 * i] = r.re;
            b[2 * i + 1] = r.im;
        }
        let z = scaled_lstsq(&a, &b)?;
        let mut den_desc: Vec<f64> = vec![1.0];
        den_desc.extend((0..k).rev().map(|j| z[k + 1 + j]));
        let mut roots = poly_roots(&den_desc).ok()?;
        stabilize_roots(&mut roots, small);
        let den_asc: Vec<f64> = poly_from_roots(&roots).into_iter().rev().collect();
        let change = den_asc
            .iter()
            .zip(&den_prev)
            .map(|(a, b)| (a - b).abs() / (1.0 + b.abs()))
            .fold(0.0, f64::max);
        den_prev = den_asc;
        if change < 1e-12 {
            break;
        }
    }
    let num_asc = numerator_for(&den_prev, k, nu, target, c)?;
    Some((num_asc, den_prev))
}

/// Para-skew G fit of order `k ≥ 1` in normalised frequency: `g(ν) ≈ ν P(ν²)/Q(ν²)`,
/// `deg P ≤ k − 1`, `deg Q = k`, `Q(0) = 1`, `Q > 0` on `[0, ∞)`, by Sanathanan–Koerner
/// iteration (positive real roots of `Q` reflected to the negative axis at every step,
/// `P` re-solved for the final `Q`) inside Lawson reweighting. Returns ascending `P`,
/// `Q` and the weighted max error `max cᵢ |νᵢ P/Q − gᵢ|`.
fn g_para_skew(k: usize, nu: &[f64], g: &[f64], c: &[f64]) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let n = nu.len();
    let lo = nu.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = nu.iter().copied().fold(0.0, f64::max);
    let x: Vec<f64> = nu.iter().map(|v| v * v).collect();
    // Start: Q = Π (1 + x/x_j) with corners spread log-uniformly over the band.
    let mut q: Vec<f64> = vec![1.0];
    for j in 0..k {
        let t = (j as f64 + 0.5) / k as f64;
        let wj = (lo.ln() + t * (hi.ln() - lo.ln())).exp();
        q = poly_mul_asc(&q, &[1.0, 1.0 / (wj * wj)]);
    }
    let eval = |p: &[f64], xi: f64| p.iter().rev().fold(0.0, |acc, &cf| acc * xi + cf);
    let mut lambda = vec![1.0_f64; n];
    let mut best: Option<(Vec<f64>, Vec<f64>, f64)> = None;
    let mut since_best = 0;
    for round in 0..LAWSON_ROUNDS {
        let cw: Vec<f64> = c.iter().zip(&lambda).map(|(ci, l)| ci * l.sqrt()).collect();
        let iters = if round == 0 { SK_ITERATIONS } else { 6 };
        for _ in 0..iters {
            let mut a = DMatrix::<f64>::zeros(n, 2 * k);
            let mut b = DVector::<f64>::zeros(n);
            for i in 0..n {
                let wgt = cw[i] / eval(&q, x[i]).abs().max(1e-300);
                let mut p = 1.0;
                for j in 0..k {
                    a[(i, j)] = wgt * nu[i] * p;
                    a[(i, k + j)] = -wgt * g[i] * p * x[i];
                    p *= x[i];
                }
                b[i] = wgt * g[i];
            }
            let z = scaled_lstsq(&a, &b)?;
            let mut q_new = vec![1.0];
            q_new.extend((0..k).map(|j| z[k + j]));
            let q_new = positive_q(&q_new, k, lo, hi)?;
            let change = q_new
                .iter()
                .zip(&q)
                .map(|(u, v)| (u - v).abs() / (1.0 + v.abs()))
                .fold(0.0, f64::max);
            q = q_new;
            if change < 1e-12 {
                break;
            }
        }
        // P for the final Q.
        let mut a = DMatrix::<f64>::zeros(n, k);
        let mut b = DVector::<f64>::zeros(n);
        for i in 0..n {
            let wgt = cw[i] / eval(&q, x[i]);
            let mut p = 1.0;
            for j in 0..k {
                a[(i, j)] = wgt * nu[i] * p;
                p *= x[i];
            }
            b[i] = cw[i] * g[i];
        }
        let pz = scaled_lstsq(&a, &b)?;
        let p_asc: Vec<f64> = pz.iter().copied().collect();
        let errs: Vec<f64> = (0..n)
            .map(|i| c[i] * (nu[i] * eval(&p_asc, x[i]) / eval(&q, x[i]) - g[i]).abs())
            .collect();
        let err = errs.iter().copied().fold(0.0, f64::max);
        if !err.is_finite() {
            break;
        }
        match &best {
            Some(bst) if err >= bst.2 * (1.0 - 1e-3) => {
                if err < bst.2 {
                    best = Some((p_asc, q.clone(), err));
                }
                since_best += 1;
                if since_best >= 3 {
                    break;
                }
            }
            _ => {
                best = Some((p_asc, q.clone(), err));
                since_best = 0;
            }
        }
        let mut sum = 0.0;
        for (l, e) in lambda.iter_mut().zip(&errs) {
            *l *= e;
            sum += *l;
        }
        if !(sum > 0.0 && sum.is_finite()) {
            break;
        }
        for l in lambda.iter_mut() {
            *l = (*l * n as f64 / sum).max(1e-6);
        }
    }
    best
}

fn poly_mul_asc(a: &[f64], b: &[f64]) -> Vec<f64> {
    // Ascending and descending products have the same coefficient sequence.
    poly_mul(a, b)
}

/// Makes an ascending `Q(x)` with `Q(0) = 1` positive on `x ≥ 0` and of degree `k`:
/// its roots on the non-negative real axis are reflected to the negative axis (roots at
/// zero moved to `−(10⁻³ lo)²`), a lost degree is restored by roots at `−(10³ hi)²`.
fn positive_q(q_asc: &[f64], k: usize, lo: f64, hi: f64) -> Option<Vec<f64>> {
    let desc: Vec<f64> = q_asc.iter().rev().copied().collect();
    let mut roots = poly_roots(&desc).ok()?;
    let small = (1e-3 * lo).powi(2);
    for r in roots.iter_mut() {
        if r.im.abs() <= 1e-12 * r.norm() && r.re >= -small {
            *r = Complex64::new(-r.re.abs().max(small), 0.0);
        } else if r.norm() < small {
            *r = Complex64::new(-small, 0.0);
        }
    }
    while roots.len() < k {
        roots.push(Complex64::new(-(1e3 * hi).powi(2), 0.0));
    }
    // Q(x) = Π (1 − x/r), Q(0) = 1.
    let mut acc = vec![Complex64::new(1.0, 0.0)];
    for r in &roots {
        let mut next = vec![Complex64::new(0.0, 0.0); acc.len() + 1];
        for (i, &a) in acc.iter().enumerate() {
            next[i] += a;
            next[i + 1] -= a / r;
        }
        acc = next;
    }
    let out: Vec<f64> = acc.iter().map(|z| z.re).collect();
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// `true` if `tf = n/m` is para-skew with `m` even and `n` odd (so `tf(−s) = −tf(s)` and
/// `tf(jω)` is purely imaginary), of positive order. The coefficients of the other
/// parity must be exactly zero, as [`fit_g`] builds them.
pub fn is_para_skew(tf: &TransferFunction) -> bool {
    let parity = |p: &[f64], odd: bool| {
        let deg = p.len() - 1;
        p.iter()
            .enumerate()
            .all(|(i, &c)| ((deg - i) % 2 == 1) == odd || c == 0.0)
    };
    tf.order() >= 2
        && tf.order() % 2 == 0
        && parity(&tf.den, false)
        && tf.num.iter().any(|&c| c != 0.0)
        && parity(&tf.num, true)
}

/// States a G pair `(G_h, G_s)` adds per real channel in the scaled plant: `deg G_h`
/// for a stable `G_h`, `3 deg d` for a para-skew `G_h = n/(d d~)` (the all-pass
/// `U = d~/d` on the row, `[G_s; U G_h G_s]` of degree `2 deg d` on the column).
pub fn g_states(gh: &TransferFunction) -> usize {
    if is_para_skew(gh) {
        3 * gh.order() / 2
    } else {
        gh.order()
    }
}

/// The Hurwitz factor `d` (descending) of an even polynomial `p(s) = d(s) d(−s)` that is
/// positive on the imaginary axis.
///
/// # Errors
/// [`FitError::InvalidTransferFunction`] if `p` has odd powers, is not positive on the
/// axis or has a root on it; root-finding errors.
pub fn even_spectral_factor(p: &[f64]) -> Result<Vec<f64>, FitError> {
    let first = p
        .iter()
        .position(|&x| x != 0.0)
        .ok_or(FitError::ZeroPolynomial)?;
    let p = &p[first..];
    let deg = p.len() - 1;
    if deg % 2 == 1 || p.iter().skip(1).step_by(2).any(|&c| c != 0.0) {
        return Err(FitError::InvalidTransferFunction(
            "polynomial is not even".into(),
        ));
    }
    let k = deg / 2;
    let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
    if p[0] * sign <= 0.0 || p[deg] <= 0.0 {
        return Err(FitError::InvalidTransferFunction(
            "even polynomial is not positive on the imaginary axis".into(),
        ));
    }
    let py: Vec<f64> = p.iter().step_by(2).copied().collect();
    let yroots = poly_roots(&py)?;
    let sroots: Vec<Complex64> = yroots.iter().map(|&y| -y.sqrt()).collect();
    if sroots.len() != k || sroots.iter().any(|z| z.re >= 0.0) {
        return Err(FitError::InvalidTransferFunction(
            "even polynomial has a root on the imaginary axis".into(),
        ));
    }
    let c = (p[0] * sign).sqrt();
    Ok(poly_from_roots(&sroots).iter().map(|x| x * c).collect())
}

/// Rescales a normalised-frequency polynomial (ascending, in `ŝ = s / wc`) to
/// descending coefficients in `s` multiplied by `wc^deg`.
fn denormalize(p_asc: &[f64], deg: usize, wc: f64) -> Vec<f64> {
    // Σ p_j (s/wc)^j · wc^deg = Σ p_j wc^(deg−j) s^j.
    let mut out = vec![0.0; deg + 1];
    for (j, &pj) in p_asc.iter().enumerate() {
        out[deg - j] = pj * wc.powi((deg - j) as i32);
    }
    out
}

/// Fits a real-rational `G_h(s)` with `G_h(jω) ≈ j g(ω)` in the form chosen by
/// `opts.method` and returns it with its spectral factor `G_s` (see the module
/// documentation).
///
/// The error measure is `|G_h(jωᵢ) − j gᵢ| / √(1 + gᵢ²)`, the perturbation this error
/// causes in the scaled matrix `Γ(ω)` relative to its size; weighted by `weight`
/// (normalised to a maximum of one). The order is chosen as in [`fit_magnitude`]
/// (lowest order meeting `tol`, else within `1 + rel_improvement` of the best); orders
/// count `deg G_h` ([`GMethod::Stable`]) or `deg d` ([`GMethod::ParaSkew`]). Order 0 is
/// `G_h = 0, G_s = 1`. A fit that fails its certificate (stability, factorization)
/// falls back to the next lower order.
///
/// # Errors
/// [`FitError`] for mismatched lengths, non-positive frequencies, non-finite `g`, bad
/// weights or options, or a failed spectral factorization.
pub fn fit_g(
    omega: &[f64],
    g: &[f64],
    weight: Option<&[f64]>,
    opts: &GFitOptions,
) -> Result<GFit, FitError> {
    opts.validate()?;
    if omega.is_empty() {
        return Err(FitError::NoData);
    }
    let (data, keep) = check_data(omega, g, "g", false, weight)?;
    let target: Vec<Complex64> = keep.iter().map(|&i| Complex64::new(0.0, g[i])).collect();
    let c: Vec<f64> = keep
        .iter()
        .zip(&data.w)
        .map(|(&i, &w)| w / (1.0 + g[i] * g[i]).sqrt())
        .collect();
    // Order 0: the best real constant for purely imaginary data is zero.
    let e0 = target
        .iter()
        .zip(&c)
        .map(|(t, ci)| ci * t.norm())
        .fold(0.0, f64::max);
    let mut fits: Vec<(Vec<f64>, Vec<f64>, f64)> = vec![(vec![0.0], vec![1.0], e0)];
    for k in 1..=opts.max_order {
        if fits[k - 1].2 <= opts.tol {
            break;
        }
        let fit = match opts.method {
            GMethod::Stable => g_sk(k, &data.nu, &target, &c),
            GMethod::ParaSkew => {
                let gk: Vec<f64> = keep.iter().map(|&i| g[i]).collect();
                g_para_skew(k, &data.nu, &gk, &c).map(|(p, q, e)| {
                    // n(ŝ) = ŝ P(−ŝ²), m(ŝ) = Q(−ŝ²), ascending, degree 2k.
                    let mut num = vec![0.0; 2 * k + 1];
                    let mut den = vec![0.0; 2 * k + 1];
                    for (j, &pj) in p.iter().enumerate() {
                        num[2 * j + 1] = if j % 2 == 0 { pj } else { -pj };
                    }
                    for (j, &qj) in q.iter().enumerate() {
                        den[2 * j] = if j % 2 == 0 { qj } else { -qj };
                    }
                    (num, den, e)
                })
            }
        };
        match fit {
            Some(f) => fits.push(f),
            None => {
                let prev = fits[k - 1].clone();
                fits.push((prev.0, prev.1, f64::INFINITY));
            }
        }
    }
    let errs: Vec<f64> = fits.iter().map(|f| f.2).collect();
    let best_err = errs.iter().copied().fold(f64::INFINITY, f64::min);
    let (order, met) = match errs.iter().position(|&e| e <= opts.tol) {
        Some(k) => (k, true),
        None => (
            errs.iter()
                .position(|&e| e <= best_err * (1.0 + opts.rel_improvement))
                .expect("the best order satisfies its own bound"),
            false,
        ),
    };
    // Certify the returned G_h and factor it; on a numerical failure fall back to the
    // next lower order (order 0, G_h = 0 and G_s = 1, always succeeds).
    let mut chosen = None;
    for k in (0..=order).rev() {
        let (num_asc, den_asc, err) = &fits[k];
        if k > 0 && !err.is_finite() {
            continue;
        }
        let deg = den_asc.len() - 1;
        let num = denormalize(num_asc, deg, data.wc);
        let den = denormalize(den_asc, deg, data.wc);
        let Ok(gh) = TransferFunction::new(&num, &den) else {
            continue;
        };
        if k > 0 && !is_para_skew(&gh) && !is_hurwitz(&gh.den).unwrap_or(false) {
            continue;
        }
        if let Ok(gs) = g_spectral_factor(&gh) {
            chosen = Some((k, gh, gs));
            break;
        }
    }
    let (order, gh, gs) = chosen.ok_or_else(|| {
        FitError::Numerical("G-scale spectral factorization failed at every order".into())
    })?;
    let met = met && errs[order] <= opts.tol;
    let mut emax: f64 = 0.0;
    for (idx, &i) in keep.iter().enumerate() {
        let v = gh.eval(Complex64::new(0.0, omega[i]));
        emax = emax.max(c[idx] * (v - target[idx]).norm());
    }
    Ok(GFit {
        order: g_states(&gh),
        gh,
        gs,
        max_error: emax,
        met_tolerance: met && emax <= opts.tol * (1.0 + 1e-9),
        errors_by_order: errs,
    })
}

/// Reverses the sign of the odd powers: coefficients of `p(−s)` (descending input).
fn para(p: &[f64]) -> Vec<f64> {
    let n = p.len();
    p.iter()
        .enumerate()
        .map(|(i, &c)| if (n - 1 - i) % 2 == 1 { -c } else { c })
        .collect()
}

fn poly_add(a: &[f64], b: &[f64]) -> Vec<f64> {
    let n = a.len().max(b.len());
    let mut out = vec![0.0; n];
    for (i, &c) in a.iter().enumerate() {
        out[n - a.len() + i] += c;
    }
    for (i, &c) in b.iter().enumerate() {
        out[n - b.len() + i] += c;
    }
    out
}

/// The stable, minimum-phase spectral factor of `1 + G_h~ G_h`, inverted:
///
/// ```text
///   G_h = n / m,    e(s) e(−s) = m(s) m(−s) + n(s) n(−s),
///   G_s = m / e          (G_h stable),
///   G_s = d² / e         (G_h para-skew, m = ± d d~ with d Hurwitz),
/// ```
///
/// so `G_s~ G_s = (1 + G_h~ G_h)⁻¹` and `|G_s(jω)|² (1 + |G_h(jω)|²) = 1`.
///
/// Assumptions: `G_h` proper, and stable or para-skew ([`is_para_skew`]); then `e` has
/// the degree of `m` and all its roots strictly in the left half-plane, since
/// `|m(jω)|² + |n(jω)|² > 0`.
///
/// Method: `q(s) = d d~ + n n~` is even; its roots in `y = s²` give `s = −√y` (the
/// left-half-plane root of each pair), `e = √(d₀² + n₀²) Π (s − sᵣ)` with `d₀, n₀` the
/// `s^k` coefficients; then Newton steps on the coefficient equations `e e~ = q`
/// (Wilson 1969), kept while they reduce the residual. Frequencies are normalised by
/// `|e(0)/e₀|^{1/k}` internally.
///
/// # Errors
/// [`FitError::InvalidTransferFunction`] for an improper `G_h`, or one that is neither
/// stable nor para-skew, [`FitError::RootsNotConverged`] if root finding fails.
pub fn g_spectral_factor(gh: &TransferFunction) -> Result<TransferFunction, FitError> {
    let k = gh.order();
    if gh.num.len() > gh.den.len() {
        return Err(FitError::InvalidTransferFunction("G_h is improper".into()));
    }
    if k == 0 {
        let c = gh.num[0] / gh.den[0];
        return TransferFunction::new(&[1.0 / (1.0 + c * c).sqrt()], &[1.0])
            .map_err(|e| FitError::Numerical(e.to_string()));
    }
    let skew = is_para_skew(gh);
    if !skew && !is_hurwitz(&gh.den)? {
        return Err(FitError::InvalidTransferFunction(
            "G_h is neither stable nor para-skew".into(),
        ));
    }
    // Normalise: den monic, frequency scale wc = |d(0)|^(1/k).
    let lead = gh.den[0];
    let den: Vec<f64> = gh.den.iter().map(|x| x / lead).collect();
    let mut num = vec![0.0; den.len() - gh.num.len()];
    num.extend(gh.num.iter().map(|x| x / lead));
    let wc = den[k].abs().powf(1.0 / k as f64).max(f64::MIN_POSITIVE);
    let scale = |p: &[f64]| -> Vec<f64> {
        // p(wc ŝ) / wc^k, descending.
        p.iter()
            .enumerate()
            .map(|(i, &c)| c * wc.powi(k as i32 - i as i32) / wc.powi(k as i32))
            .collect()
    };
    let dn = scale(&den);
    let nn = scale(&num);
    let q = poly_add(&poly_mul(&dn, &para(&dn)), &poly_mul(&nn, &para(&nn)));
    // q has degree 2k and only even powers: coefficients in y = s².
    let qy: Vec<f64> = q.iter().step_by(2).copied().collect();
    let yroots = poly_roots(&qy)?;
    if yroots.len() != k {
        return Err(FitError::Numerical(format!(
            "spectral factor: {} roots for degree {k}",
            yroots.len()
        )));
    }
    let sroots: Vec<Complex64> = yroots.iter().map(|&y| -y.sqrt()).collect();
    if sroots.iter().any(|z| z.re >= 0.0) {
        return Err(FitError::Numerical(
            "spectral factor has a root on the imaginary axis".into(),
        ));
    }
    let c0 = (dn[0] * dn[0] + nn[0] * nn[0]).sqrt();
    let mut e: Vec<f64> = poly_from_roots(&sroots).iter().map(|x| x * c0).collect();
    wilson_refine(&mut e, &q);
    if !is_hurwitz(&e)? {
        return Err(FitError::Numerical("spectral factor is not stable".into()));
    }
    // Numerator: dn itself for a stable G_h; for a para-skew G_h = n/(d d~) the
    // minimum-phase d² (|d(jω)|⁴ = dn(jω)², dn = ± d d~ after normalisation).
    let gs_num = if skew {
        let sign = if dn[k] > 0.0 { 1.0 } else { -1.0 };
        let pos: Vec<f64> = dn.iter().map(|x| x * sign).collect();
        let d = even_spectral_factor(&pos)?;
        poly_mul(&d, &d)
    } else {
        dn
    };
    // Back to physical frequency: G_s = num(ŝ)/e(ŝ) with ŝ = s/wc; multiply by wc^k.
    let unscale = |p: &[f64]| -> Vec<f64> {
        p.iter()
            .enumerate()
            .map(|(i, &c)| c * wc.powi(i as i32))
            .collect()
    };
    TransferFunction::new(&unscale(&gs_num), &unscale(&e))
        .map_err(|err| FitError::Numerical(err.to_string()))
}

/// Residual of the even coefficients of `e e~ − q` (descending `e`, degree k).
fn spectral_residual(e: &[f64], q: &[f64]) -> Vec<f64> {
    let p = poly_mul(e, &para(e));
    p.iter().zip(q).step_by(2).map(|(a, b)| a - b).collect()
}

/// Newton (Wilson) refinement of `e e~ = q`, keeping a step only if it lowers the
/// residual norm.
fn wilson_refine(e: &mut Vec<f64>, q: &[f64]) {
    let k = e.len() - 1;
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut r = spectral_residual(e, q);
    for _ in 0..3 {
        let rn = norm(&r);
        if rn == 0.0 {
            break;
        }
        // Jacobian of the even coefficients with respect to e: d(e e~) = de e~ + e de~.
        let mut jac = DMatrix::<f64>::zeros(k + 1, k + 1);
        for col in 0..=k {
            let mut unit = vec![0.0; k + 1];
            unit[col] = 1.0;
            let dp = poly_add(&poly_mul(&unit, &para(e)), &poly_mul(e, &para(&unit)));
            for (row, v) in dp.iter().step_by(2).enumerate() {
                jac[(row, col)] = *v;
            }
        }
        let rhs = DVector::from_iterator(k + 1, r.iter().map(|x| -x));
        let Some(step) = jac.lu().solve(&rhs) else {
            break;
        };
        let cand: Vec<f64> = e.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
        let rc = spectral_residual(&cand, q);
        if norm(&rc) < rn {
            *e = cand;
            r = rc;
        } else {
            break;
        }
    }
}
