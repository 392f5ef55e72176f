//! G-scale fits for real scalar blocks.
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
//! References: P. M. Young, Int. J. Control 65(3), 1996; C. K. Sanathanan & J. Koerner,
//! IEEE TAC 8(1), 1963; C. L. Lawson, PhD thesis, UCLA, 1961 (full citations in [`super`]).

use super::spectral::g_spectral_factor;
use super::*;
use crate::lti::poly::{is_hurwitz, poly_eval, poly_from_roots, poly_mul, poly_roots, reversed};
use num_complex::Complex64;

/// The Sanathanan–Koerner iteration has converged when no denominator coefficient changes
/// by more than this relative amount (`|a − b|/(1 + |b|)`).
const SK_COEFFICIENT_RTOL: f64 = 1e-12;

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

/// Reflects roots into the left half-plane and keeps them well damped
/// (`Re z ≤ −ζ_min |z|` with [`MIN_DAMPING`], and `|z|` at least `small`).
pub(super) fn stabilize_roots(roots: &mut [Complex64], small: f64) {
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
pub(super) fn numerator_for(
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
        let dv = poly_eval(&reversed(den_asc), s);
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
pub(super) fn g_sk(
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
    let mut best = BestFit::new();
    for round in 0..LAWSON_ROUNDS {
        let cw: Vec<f64> = c.iter().zip(&lambda).map(|(ci, l)| ci * l.sqrt()).collect();
        let iters = if round == 0 { SK_ITERATIONS } else { 6 };
        let (num_asc, den_asc) =
            g_sk_run(k, nu, target, &cw, &den, iters, lo * SMALL_CORNER_FRACTION)?;
        let errs: Vec<f64> = (0..n)
            .map(|i| {
                let s = Complex64::new(0.0, nu[i]);
                c[i] * (poly_eval(&reversed(&num_asc), s) / poly_eval(&reversed(&den_asc), s)
                    - target[i])
                    .norm()
            })
            .collect();
        let err = errs.iter().copied().fold(0.0, f64::max);
        if !err.is_finite() {
            break;
        }
        if !best.offer(num_asc, den_asc.clone(), err) {
            break;
        }
        den = den_asc;
        if !lawson_reweight(&mut lambda, &errs) {
            break;
        }
    }
    best.best
}

/// `iters` Sanathanan–Koerner steps from the ascending monic denominator `den0`, each
/// followed by pole reflection; returns the numerator re-solved for the last
/// denominator, and that denominator.
pub(super) fn g_sk_run(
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
            let wgt = c[i]
                / poly_eval(&reversed(&den_prev), s)
                    .norm()
                    .max(DIVISION_FLOOR);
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
        if change < SK_COEFFICIENT_RTOL {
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
pub(super) fn g_para_skew(
    k: usize,
    nu: &[f64],
    g: &[f64],
    c: &[f64],
) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let n = nu.len();
    let lo = nu.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = nu.iter().copied().fold(0.0, f64::max);
    let x: Vec<f64> = nu.iter().map(|v| v * v).collect();
    // Start: Q = Π (1 + x/x_j) with corners spread log-uniformly over the band.
    let mut q: Vec<f64> = vec![1.0];
    for j in 0..k {
        let t = (j as f64 + 0.5) / k as f64;
        let wj = (lo.ln() + t * (hi.ln() - lo.ln())).exp();
        // Q is held in ascending powers of x; the product is the same convolution.
        q = poly_mul(&q, &[1.0, 1.0 / (wj * wj)]);
    }
    let eval = |p: &[f64], xi: f64| p.iter().rev().fold(0.0, |acc, &cf| acc * xi + cf);
    let mut lambda = vec![1.0_f64; n];
    let mut best = BestFit::new();
    for round in 0..LAWSON_ROUNDS {
        let cw: Vec<f64> = c.iter().zip(&lambda).map(|(ci, l)| ci * l.sqrt()).collect();
        let iters = if round == 0 { SK_ITERATIONS } else { 6 };
        for _ in 0..iters {
            let mut a = DMatrix::<f64>::zeros(n, 2 * k);
            let mut b = DVector::<f64>::zeros(n);
            for i in 0..n {
                let wgt = cw[i] / eval(&q, x[i]).abs().max(DIVISION_FLOOR);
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
            if change < SK_COEFFICIENT_RTOL {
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
        if !best.offer(p_asc, q.clone(), err) || !lawson_reweight(&mut lambda, &errs) {
            break;
        }
    }
    best.best
}

/// Number of Lawson rounds in a row without a significant improvement after which the
/// iteration stops (the reweighting has settled; more rounds only wobble).
const LAWSON_STALL_ROUNDS: usize = 3;

/// The best rational fit (ascending numerator, denominator, weighted max error) met along
/// a Lawson iteration, with the count of rounds since the last significant improvement.
struct BestFit {
    best: Option<(Vec<f64>, Vec<f64>, f64)>,
    since_best: usize,
}

impl BestFit {
    fn new() -> Self {
        BestFit {
            best: None,
            since_best: 0,
        }
    }

    /// Offers the fit `(num, den)` of error `err`. It replaces the best one if its error is
    /// lower; a round that does not lower the best error by the relative margin
    /// `SIGNIFICANT_IMPROVEMENT` is a stall. Returns `false` once `LAWSON_STALL_ROUNDS`
    /// stalls in a row have been met (the iteration should stop).
    fn offer(&mut self, num: Vec<f64>, den: Vec<f64>, err: f64) -> bool {
        match &self.best {
            Some(b) if err >= b.2 * (1.0 - SIGNIFICANT_IMPROVEMENT) => {
                if err < b.2 {
                    self.best = Some((num, den, err));
                }
                self.since_best += 1;
                self.since_best < LAWSON_STALL_ROUNDS
            }
            _ => {
                self.best = Some((num, den, err));
                self.since_best = 0;
                true
            }
        }
    }
}

/// Lawson's reweighting toward the minimax fit: `λᵢ ← λᵢ eᵢ`, rescaled to mean 1
/// (`λᵢ ← n λᵢ / Σ λ`) and floored at `LAWSON_WEIGHT_FLOOR` so that no point is dropped for
/// good. Returns `false` (weights left unscaled) when `Σ λ` is zero or not finite: the
/// errors vanished or overflowed, and the iteration should stop.
fn lawson_reweight(lambda: &mut [f64], errs: &[f64]) -> bool {
    let n = lambda.len();
    let mut sum = 0.0;
    for (l, e) in lambda.iter_mut().zip(errs) {
        *l *= e;
        sum += *l;
    }
    if !(sum > 0.0 && sum.is_finite()) {
        return false;
    }
    for l in lambda.iter_mut() {
        *l = (*l * n as f64 / sum).max(LAWSON_WEIGHT_FLOOR);
    }
    true
}

/// Makes an ascending `Q(x)` with `Q(0) = 1` positive on `x ≥ 0` and of degree `k`:
/// its roots on the non-negative real axis are reflected to the negative axis (roots at
/// zero moved to `−(10⁻³ lo)²`), a lost degree is restored by roots at `−(10³ hi)²`.
pub(super) fn positive_q(q_asc: &[f64], k: usize, lo: f64, hi: f64) -> Option<Vec<f64>> {
    let desc: Vec<f64> = q_asc.iter().rev().copied().collect();
    let mut roots = poly_roots(&desc).ok()?;
    let small = (SMALL_CORNER_FRACTION * lo).powi(2);
    for r in roots.iter_mut() {
        if r.im.abs() <= REAL_ROOT_RTOL * r.norm() && r.re >= -small {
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

/// Rescales a normalised-frequency polynomial (ascending, in `ŝ = s / wc`) to
/// descending coefficients in `s` multiplied by `wc^deg`.
pub(super) fn denormalize(p_asc: &[f64], deg: usize, wc: f64) -> Vec<f64> {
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
    let (order, met) = select_order(&errs, opts.tol, opts.rel_improvement);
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
        met_tolerance: met && emax <= opts.tol * (1.0 + TOL_ROUNDING_SLACK),
        errors_by_order: errs,
    })
}
