//! D-scale magnitude fits.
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
//! References: C. K. Sanathanan & J. Koerner, IEEE TAC 8(1), 1963; C. L. Lawson, PhD thesis, UCLA, 1961;
//! G. J. Balas et al., *μ-Analysis and Synthesis Toolbox*, 1991 (full citations in [`super`]).

use super::*;
use crate::lti::poly::{is_hurwitz, poly_mul, poly_roots};
use num_complex::Complex64;

/// Initial Levenberg–Marquardt damping `μ` (relative to the diagonal of `JᵀJ`): small, close
/// to a Gauss–Newton step from a good start.
const LM_INITIAL_DAMPING: f64 = 1e-3;
/// Smallest damping `μ` after successful steps.
const LM_MIN_DAMPING: f64 = 1e-12;
/// Damping added relative to the largest diagonal entry of `JᵀJ` (keeps the damped matrix
/// positive definite where a parameter has no influence).
const LM_DIAGONAL_FLOOR: f64 = 1e-9;
/// A step decreasing the objective by less than this relative amount counts as a stall.
const LM_STALL_RTOL: f64 = 1e-7;
/// Smallest modulus of a grouped root in normalised frequency (far below the data band).
const MIN_ROOT_MODULUS: f64 = 1e-9;
/// The linear start has converged when the denominator values `B(ωᵢ²)` change by less than
/// this (mean relative change per point).
const SK_MAGNITUDE_RTOL: f64 = 1e-10;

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

/// Parameter layout for order `k`: `[κ, (αn, βn, αd, βd) × ⌊k/2⌋, (γn, γd) if k odd]`,
/// section `s² + e^α s + e^β`, linear factor `s + e^γ`, in normalised frequency.
pub(super) fn n_params(k: usize) -> usize {
    1 + 4 * (k / 2) + 2 * (k % 2)
}

/// `ln |d(jν)|` and, if `grad` is given, its gradient with respect to the parameters;
/// `ex[i] = e^{θ[i]}` is precomputed by the caller.
pub(super) fn log_mag(
    theta: &[f64],
    ex: &[f64],
    k: usize,
    nu: f64,
    grad: Option<&mut [f64]>,
) -> f64 {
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

pub(super) fn exps(theta: &[f64]) -> Vec<f64> {
    theta.iter().map(|t| t.exp()).collect()
}

/// Natural-log residuals `ln|d(jνᵢ)| − yᵢ`.
pub(super) fn residuals(theta: &[f64], k: usize, nu: &[f64], y: &[f64]) -> Vec<f64> {
    let ex = exps(theta);
    nu.iter()
        .zip(y)
        .map(|(&v, &yi)| log_mag(theta, &ex, k, v, None) - yi)
        .collect()
}

pub(super) fn weighted_max(r: &[f64], w: &[f64]) -> f64 {
    r.iter()
        .zip(w)
        .map(|(ri, wi)| (ri * wi).abs())
        .fold(0.0, f64::max)
}

/// Log of the largest normalised corner frequency a fit may use: the data's span
/// `max(ν_max, 1/ν_min)` widened by [`CORNER_SPAN`], at most [`LOG_PARAM_BOUND`].
pub(super) fn log_span(nu: &[f64]) -> f64 {
    let r = nu.iter().fold(1.0f64, |acc, &v| acc.max(v).max(1.0 / v));
    (r * CORNER_SPAN).ln().min(LOG_PARAM_BOUND)
}

/// Keeps every factor well conditioned: quadratic sections `s² + e^α s + e^β` with natural
/// frequency `e^{β/2}` and both roots inside `[e^{−b}, e^{b}]` and damping ratio at least
/// [`MIN_DAMPING`] (`α ≥ ln(2ζ_min) + β/2`, `α ≤ b`, `α ≤ β + b`), linear factors
/// `s + e^γ` with `|γ| ≤ b`, where `b = span` (see [`log_span`]). Without this a fit may
/// place a nearly undamped zero where the weights are small, and `d⁻¹` then has a mode on
/// the imaginary axis that no controller can stabilize.
pub(super) fn clamp_params(theta: &mut [f64], k: usize, span: f64) {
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
pub(super) fn levenberg_marquardt(
    theta: &mut Vec<f64>,
    k: usize,
    nu: &[f64],
    y: &[f64],
    w2l: &[f64],
) -> f64 {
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
    let mut mu = LM_INITIAL_DAMPING;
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
        let hmax = (0..np)
            .map(|a| h[(a, a)])
            .fold(0.0, f64::max)
            .max(DIVISION_FLOOR);
        let mut improved = false;
        for _ in 0..12 {
            let mut m = h.clone();
            for a in 0..np {
                m[(a, a)] += mu * h[(a, a)] + mu * LM_DIAGONAL_FLOOR * hmax;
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
                let rel = (f - fc) / f.max(DIVISION_FLOOR);
                *theta = cand;
                f = fc;
                mu = (mu / 3.0).max(LM_MIN_DAMPING);
                improved = true;
                stalls = if rel < LM_STALL_RTOL { stalls + 1 } else { 0 };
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
pub(super) fn minimax_refine(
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
        if e < best.1 * (1.0 - SIGNIFICANT_IMPROVEMENT) {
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
        let floor = LAWSON_WEIGHT_FLOOR / n as f64;
        for l in lambda.iter_mut() {
            *l = (*l / sum).max(floor);
        }
    }
    best
}

/// Best gain `κ` (weighted least squares) for the shape given by the other parameters.
pub(super) fn set_gain(theta: &mut [f64], k: usize, d: &Data, y: &[f64]) {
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
pub(super) fn group_roots(roots: &[Complex64]) -> (Vec<(f64, f64)>, Option<f64>) {
    let tiny = MIN_ROOT_MODULUS;
    let mut reals: Vec<f64> = Vec::new();
    let mut quads = Vec::new();
    for z in roots {
        let mag = z.norm().max(tiny);
        if z.im.abs() > REAL_ROOT_RTOL * mag {
            if z.im > 0.0 {
                let re = z.re.min(-NUDGE_INTO_LHP * mag);
                quads.push(((-2.0 * re).ln(), (re * re + z.im * z.im).ln()));
            }
        } else {
            reals.push(z.re.min(-NUDGE_INTO_LHP * mag).min(-tiny));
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
pub(super) fn x_root_to_s(x: Complex64, small: f64) -> Complex64 {
    let mut x = x;
    if x.im.abs() <= REAL_ROOT_RTOL * x.norm() && x.re > 0.0 {
        x = Complex64::new(-x.re, 0.0);
    }
    if x.norm() < small * small {
        x = Complex64::new(-small * small, 0.0);
    }
    let s = -(-x).sqrt();
    if s.re >= 0.0 {
        Complex64::new(-NUDGE_INTO_LHP * s.norm().max(small), s.im)
    } else {
        s
    }
}

/// Sanathanan–Koerner start for order `k ≥ 1`: fit `|d|² ≈ A(x)/B(x)`, `x = ν²`,
/// `B(0) = 1`, spectrally factor, return the parameter vector.
pub(super) fn sk_start(k: usize, d: &Data, y: &[f64]) -> Option<Vec<f64>> {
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
            let s = d.w[i] / (q[i] * bprev[i].abs().max(DIVISION_FLOOR));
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
        if change / (n as f64) < SK_MAGNITUDE_RTOL {
            break;
        }
    }
    let z = sol?;
    // Descending coefficients in x.
    let a_desc: Vec<f64> = (0..=k).rev().map(|j| z[j]).collect();
    let mut b_desc: Vec<f64> = (1..=k).rev().map(|j| z[k + j]).collect();
    b_desc.push(1.0);
    let small = d.nu.iter().copied().fold(f64::INFINITY, f64::min) * SMALL_CORNER_FRACTION;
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

/// Order `k` start from the order `k − 1` parameters: one more pole–zero pair at the
/// normalised frequency `nu_w`, split by the factor `e^{2 split}` (`split = 0`: an exact
/// cancellation, the order `k − 1` function itself).
pub(super) fn continuation_start(
    prev: &[f64],
    k: usize,
    nu_w: f64,
    split: f64,
    span: f64,
) -> Vec<f64> {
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
pub(super) fn theta_to_tf(theta: &[f64], k: usize, wc: f64) -> Result<TransferFunction, FitError> {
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
    let (order, met) = select_order(&errs, tol_ln, opts.rel_improvement);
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
        met_tolerance: met && emax <= opts.tol * (1.0 + TOL_ROUNDING_SLACK),
        errors_by_order: errs.iter().map(|e| e / std::f64::consts::LN_10).collect(),
    })
}
