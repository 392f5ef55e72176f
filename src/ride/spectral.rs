//! Exact (spectral) ride metrics of a closed loop on an ISO 8608 road.
//!
//! For each ride output `i` with closed-loop transfer functions `h_{i,f}, h_{i,r}` from the
//! front and rear road inputs,
//!
//! ```text
//!   RMS_i² = ∫_{f_lo}^{f_hi} |W_i(j2πf)|² |h_{i,f}(j2πf) + h_{i,r}(j2πf) e^{−j2πfτ}|² S(f) df,
//! ```
//!
//! `W_0 = W_k` (heave acceleration), `W_i = 1` otherwise, `τ = (l_f + l_r)/v`, `S` the
//! ISO 8608 PSD and `[f_lo, f_hi] = [0.011 v, 2.83 v]` Hz. This is `∫ h Φ h* df` with the
//! rank-one road spectrum `Φ = S [[1, e^{jωτ}], [e^{−jωτ}, 1]]` (DESIGN.md §5).
//!
//! # Method
//! Globally adaptive Gauss–Kronrod quadrature (7-point Gauss, 15-point Kronrod; Piessens
//! et al., *QUADPACK*, 1983) in `u = ln f`, vector-valued: every output is integrated on
//! the same panels, and the panel whose error estimate `|K₁₅ − G₇|` is largest relative to
//! its output's total is bisected until, for every output, the summed error estimate is at
//! most `rtol` times the integral. The initial panels are [`INITIAL_PANELS`] equal
//! intervals in `ln f`, further split at every closed-loop pole's natural frequency `|p|`
//! and, for the lightly damped ones (ζ ≤ 0.05), at `|Im p| ± 4^j |Re p|` (`j = 0 … 7`,
//! from the half-power points outwards) inside the band, so that no lightly damped
//! resonance (the flexible body's bending modes, one of them at ζ ≈ 2·10⁻⁴ on the paper's
//! car) can fall between the nodes unseen. The
//! transfer functions come from the modal form `D + Σ_k (C v_k)(w_kᵀ B)/(jω − λ_k)`
//! ([`ModalEvaluator`], `O(n)` per frequency and output) when its eigenvector matrix has
//! `κ(V) ≤ 10⁸` and it agrees with the Hessenberg evaluation ([`FrequencyEvaluator`],
//! `O(n²)` per frequency) to a hundredth of the tolerance on the initial panels' nodes and
//! at the resonances, from the Hessenberg form otherwise; W_k from its factors.
//!
//! Convergence check (tested): halving `rtol` changes no metric by more than 10⁻⁴
//! relative; the result agrees with a dense trapezoid rule and, for a rational input
//! spectrum over a wide band, with the H2 norm from the controllability Gramian.

use super::model::{closed_loop, RideModel, RIDE_OUTPUTS};
use super::road::RoadSpec;
use super::weighting::wk_response;
use super::{positive, RideError, RideMetrics};
use crate::lti::{CMatrix, FrequencyEvaluator, LtiError, ModalEvaluator, StateSpace};
use num_complex::Complex64;
use std::f64::consts::PI;

/// Default relative tolerance of the adaptive quadrature (on each mean square).
pub const DEFAULT_RTOL: f64 = 1e-7;
/// Default cap on the number of panels.
pub const DEFAULT_MAX_PANELS: usize = 20_000;
/// Equal panels in `ln f` before adaptation.
pub const INITIAL_PANELS: usize = 32;
/// Breakpoints placed either side of each resonance `Im p`, at offsets
/// `|Re p|·4^j`, `j < POLE_BREAK_LEVELS`: graded panels that follow the Lorentzian peak of a
/// lightly damped pole and its tails down to the initial panel size.
const POLE_BREAK_LEVELS: usize = 8;
/// Ratio of successive breakpoint offsets around a resonance.
const POLE_BREAK_RATIO: f64 = 4.0;
/// Damping ratio `|Re p|/|p|` above which a pole gets only its breakpoint at `|p|`: its
/// half-power width `2|Re p|` is then at least a tenth of `|p|`, comparable to the
/// initial panels (a factor `(f_hi/f_lo)^(1/32) ≈ 1.19` in frequency).
const GRADED_DAMPING: f64 = 0.05;
/// Panel breaks closer than this fraction of the log-frequency span are merged: a panel
/// that short adds quadrature work and nothing else.
const BREAK_MERGE_FRACTION: f64 = 1e-9;
/// Gauss–Kronrod abscissae on `[−1, 1]` (non-negative half, descending; the odd-indexed
/// ones are the 7-point Gauss nodes).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod weights for [`XGK`].
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_18,
    0.140_653_259_715_525_92,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];
/// 7-point Gauss weights for `XGK[1], XGK[3], XGK[5], XGK[7]`.
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// Number of outputs integrated.
const N_OUT: usize = RIDE_OUTPUTS.len();

/// Settings of [`spectral_metrics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralSettings {
    /// Relative tolerance on each mean square. Default [`DEFAULT_RTOL`].
    pub rtol: f64,
    /// Largest number of panels; reaching it ends the integration unconverged.
    /// Default [`DEFAULT_MAX_PANELS`].
    pub max_panels: usize,
}

impl Default for SpectralSettings {
    fn default() -> Self {
        Self {
            rtol: DEFAULT_RTOL,
            max_panels: DEFAULT_MAX_PANELS,
        }
    }
}

/// Spectral ride metrics with the quadrature's diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralResult {
    /// The RMS metrics.
    pub metrics: RideMetrics,
    /// Mean squares of [`RIDE_OUTPUTS`] (heave W_k-weighted, tyre loads in N²).
    pub mean_square: [f64; N_OUT],
    /// Summed error estimates of the mean squares.
    pub error_estimate: [f64; N_OUT],
    /// The frequency range integrated, Hz.
    pub band_hz: (f64, f64),
    /// Panels used.
    pub panels: usize,
    /// Frequency-response evaluations.
    pub evaluations: usize,
    /// Whether every error estimate met the tolerance before `max_panels`.
    pub converged: bool,
}

/// Largest eigenvector condition number `‖V‖_F ‖V⁻¹‖_F` at which the closed loop's
/// responses are evaluated in modal form ([`ModalEvaluator`]).
const MODAL_MAX_CONDITION: f64 = 1e8;
/// Relative agreement (per output row) the modal form must show with the Hessenberg
/// evaluation on the check frequencies before it is used, as a fraction of the
/// quadrature's tolerance: an integrand off by that much moves no mean square by more
/// than a hundredth of the tolerance. (Measured on the ride config's sampled vehicles
/// with the full mixed controller, 80 states: `κ(V) = 3·10⁷` and a disagreement of
/// 10⁻⁸ at 1 rad/s, where the heave acceleration's partial fractions cancel.)
const MODAL_CHECK_FRACTION: f64 = 0.01;

/// The closed loop's frequency responses: in modal form, `O(n)` per frequency and
/// output, when its eigenvectors are well conditioned and it agrees with the Hessenberg
/// evaluation on the check frequencies; otherwise by the Hessenberg elimination.
enum Evaluator {
    Modal(ModalEvaluator),
    Hessenberg(FrequencyEvaluator),
}

impl Evaluator {
    /// The modal form of `cl` if it agrees with [`FrequencyEvaluator`] to
    /// [`MODAL_CHECK_FRACTION`]` · rtol` at the initial panels' nodes `2π e^u` and at every
    /// pole's `|Im p|` inside `[f_lo, f_hi]` Hz (the resonance peaks), else the Hessenberg
    /// form.
    fn new(
        cl: &StateSpace,
        poles: &[Complex64],
        (f_lo, f_hi): (f64, f64),
        rtol: f64,
    ) -> Result<Self, RideError> {
        let hessenberg = FrequencyEvaluator::new(cl);
        let Some(modal) = ModalEvaluator::new(cl, MODAL_MAX_CONDITION)? else {
            return Ok(Self::Hessenberg(hessenberg));
        };
        let (u_lo, u_hi) = (f_lo.ln(), f_hi.ln());
        let mut omegas: Vec<f64> = (0..=INITIAL_PANELS)
            .map(|i| 2.0 * PI * (u_lo + (u_hi - u_lo) * i as f64 / INITIAL_PANELS as f64).exp())
            .collect();
        omegas.extend(
            poles
                .iter()
                .map(|p| p.im.abs())
                .filter(|&w| w > 2.0 * PI * f_lo && w < 2.0 * PI * f_hi),
        );
        Ok(
            match modal.agrees_with(&hessenberg, &omegas, MODAL_CHECK_FRACTION * rtol) {
                Ok(true) => Self::Modal(modal),
                _ => Self::Hessenberg(hessenberg),
            },
        )
    }

    fn eval(&self, omega: f64) -> Result<CMatrix, LtiError> {
        match self {
            Self::Modal(m) => m.eval(omega),
            Self::Hessenberg(h) => h.eval(omega),
        }
    }
}

/// The integrand's pieces: closed-loop evaluator, delay, input spectrum, weighting.
struct Integrand<'a> {
    ev: &'a Evaluator,
    delay: f64,
    psd: &'a dyn Fn(f64) -> f64,
    weighted: bool,
}

impl Integrand<'_> {
    /// `f S(f) |W_i|² |h_f + h_r e^{−j2πfτ}|²` at `f = e^u` (the `df = f du` included).
    fn at(&self, u: f64) -> Result<[f64; N_OUT], RideError> {
        let f = u.exp();
        let w = 2.0 * PI * f;
        let g = self.ev.eval(w)?;
        let rot = Complex64::from_polar(1.0, -w * self.delay);
        let s = f * (self.psd)(f);
        let wk2 = if self.weighted {
            wk_response(f).norm_sqr()
        } else {
            1.0
        };
        let mut out = [0.0; N_OUT];
        for (i, o) in out.iter_mut().enumerate() {
            let y = g[(i, 0)] + g[(i, 1)] * rot;
            *o = y.norm_sqr() * s * if i == 0 { wk2 } else { 1.0 };
        }
        Ok(out)
    }
}

/// One Gauss–Kronrod panel `[a, b]` in `u = ln f`.
#[derive(Debug, Clone, Copy)]
struct Panel {
    a: f64,
    b: f64,
    value: [f64; N_OUT],
    error: [f64; N_OUT],
}

/// The integral over all panels and its error estimate, per output.
fn sums(panels: &[Panel]) -> ([f64; N_OUT], [f64; N_OUT]) {
    let mut total = [0.0; N_OUT];
    let mut err = [0.0; N_OUT];
    for p in panels {
        for i in 0..N_OUT {
            total[i] += p.value[i];
            err[i] += p.error[i];
        }
    }
    (total, err)
}

fn panel(g: &Integrand, a: f64, b: f64) -> Result<Panel, RideError> {
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    let mut kron = [0.0; N_OUT];
    let mut gauss = [0.0; N_OUT];
    for (j, (&x, &wk)) in XGK.iter().zip(&WGK).enumerate() {
        let points: &[f64] = if x == 0.0 { &[0.0] } else { &[-x, x] };
        for &t in points {
            let v = g.at(c + h * t)?;
            for i in 0..N_OUT {
                kron[i] += wk * v[i];
                if j % 2 == 1 {
                    gauss[i] += WG[j / 2] * v[i];
                }
            }
        }
    }
    let mut value = [0.0; N_OUT];
    let mut error = [0.0; N_OUT];
    for i in 0..N_OUT {
        value[i] = h * kron[i];
        error[i] = (h * (kron[i] - gauss[i])).abs();
    }
    Ok(Panel { a, b, value, error })
}

/// Adaptive integration of the integrand over `[f_lo, f_hi]` (module docs).
fn integrate(
    g: &Integrand,
    poles: &[Complex64],
    f_lo: f64,
    f_hi: f64,
    settings: &SpectralSettings,
) -> Result<(Vec<Panel>, bool), RideError> {
    let (u_lo, u_hi) = (f_lo.ln(), f_hi.ln());
    let mut breaks: Vec<f64> = (0..=INITIAL_PANELS)
        .map(|i| u_lo + (u_hi - u_lo) * i as f64 / INITIAL_PANELS as f64)
        .collect();
    let mut omegas = Vec::new();
    for p in poles.iter().filter(|p| p.im > 0.0) {
        omegas.push(p.norm());
        // A well-damped pole's peak is as wide as the initial panels: the adaptive
        // bisection resolves it without graded breakpoints.
        if p.re.abs() > GRADED_DAMPING * p.norm() {
            continue;
        }
        let mut offset = p.re.abs();
        for _ in 0..POLE_BREAK_LEVELS {
            omegas.extend([p.im - offset, p.im + offset]);
            offset *= POLE_BREAK_RATIO;
        }
    }
    breaks.extend(
        omegas
            .into_iter()
            .map(|w| w / (2.0 * PI))
            .filter(|&f| f > f_lo && f < f_hi)
            .map(f64::ln),
    );
    breaks.sort_by(f64::total_cmp);
    breaks.dedup_by(|x, y| (*x - *y).abs() < BREAK_MERGE_FRACTION * (u_hi - u_lo));
    let mut panels = breaks
        .windows(2)
        .map(|w| panel(g, w[0], w[1]))
        .collect::<Result<Vec<_>, _>>()?;
    loop {
        let (total, err) = sums(&panels);
        let done = (0..N_OUT).all(|i| err[i] <= settings.rtol * total[i].abs());
        if done {
            return Ok((panels, true));
        }
        if panels.len() >= settings.max_panels {
            return Ok((panels, false));
        }
        let score = |p: &Panel| {
            (0..N_OUT)
                .map(|i| {
                    if total[i] > 0.0 {
                        p.error[i] / total[i]
                    } else {
                        0.0
                    }
                })
                .fold(0.0, f64::max)
        };
        let (worst, _) = panels
            .iter()
            .enumerate()
            .map(|(k, p)| (k, score(p)))
            .fold((0, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        let p = panels.swap_remove(worst);
        let mid = 0.5 * (p.a + p.b);
        panels.push(panel(g, p.a, mid)?);
        panels.push(panel(g, mid, p.b)?);
    }
}

/// The closed loop of `model` with `k` (passive for `None`), checked stable.
fn stable_loop(model: &RideModel, k: Option<&StateSpace>) -> Result<StateSpace, RideError> {
    let cl = closed_loop(model, k)?;
    let abscissa = cl.spectral_abscissa();
    if abscissa >= 0.0 {
        return Err(RideError::Unstable { abscissa });
    }
    Ok(cl)
}

/// An integral's mean squares, their summed error estimates, the panels used and whether
/// every estimate met the tolerance.
type Integral = ([f64; N_OUT], [f64; N_OUT], usize, bool);

/// Mean squares of the ride outputs of `cl` (inputs `[w_f, w_r]`, outputs
/// [`RIDE_OUTPUTS`]) under the input spectrum `psd` with rear delay `delay`, over
/// `[f_lo, f_hi]` Hz, W_k on the heave acceleration if `weighted`.
fn mean_squares(
    cl: &StateSpace,
    psd: &dyn Fn(f64) -> f64,
    delay: f64,
    band: (f64, f64),
    weighted: bool,
    settings: &SpectralSettings,
) -> Result<Integral, RideError> {
    positive("rtol", settings.rtol)?;
    let poles = cl.try_poles()?;
    let ev = Evaluator::new(cl, &poles, band, settings.rtol)?;
    integrate_with(&ev, &poles, psd, delay, band, weighted, settings)
}

/// [`mean_squares`] with the closed loop's evaluator and poles given (built once for
/// several roads by [`spectral_metrics_roads`]).
fn integrate_with(
    ev: &Evaluator,
    poles: &[Complex64],
    psd: &dyn Fn(f64) -> f64,
    delay: f64,
    band: (f64, f64),
    weighted: bool,
    settings: &SpectralSettings,
) -> Result<Integral, RideError> {
    let g = Integrand {
        ev,
        delay,
        psd,
        weighted,
    };
    let (panels, converged) = integrate(&g, poles, band.0, band.1, settings)?;
    let (total, err) = sums(&panels);
    Ok((total, err, panels.len(), converged))
}

impl SpectralResult {
    /// The result of [`mean_squares`] / [`integrate_with`] over `band` on `model`.
    fn of(
        model: &RideModel,
        (mean_square, error_estimate, panels, converged): Integral,
        band: (f64, f64),
    ) -> Self {
        Self {
            metrics: RideMetrics::from_mean_squares(&mean_square, model.static_load),
            mean_square,
            error_estimate,
            band_hz: band,
            panels,
            evaluations: panels * 15,
            converged,
        }
    }
}

/// Every RMS ride metric of `model` closed with `k` (`u = K y`; passive `u = 0` for
/// `None`) on `road`, exactly by spectral integration over the ISO 8608 band (module docs).
///
/// # Errors
/// [`RideError::ControllerShape`], [`RideError::Unstable`] for a closed loop with a pole in
/// the closed right half plane, [`RideError::InvalidParameter`] for a non-positive `rtol`,
/// [`RideError::Lti`] if the poles or a response cannot be computed. A quadrature that
/// reaches `max_panels` is reported by `converged = false`, not as an error.
pub fn spectral_metrics(
    model: &RideModel,
    k: Option<&StateSpace>,
    road: &RoadSpec,
    settings: &SpectralSettings,
) -> Result<SpectralResult, RideError> {
    spectral_metrics_between(model, k, road, road.band_hz(), settings)
}

/// [`spectral_metrics`] over a sub-band `[f_lo, f_hi]` Hz of the road's band (e.g. to see
/// where the comfort metric's mean square lies); the band is clipped to the road's.
///
/// # Errors
/// As [`spectral_metrics`], plus [`RideError::InvalidParameter`] for an empty band.
pub fn spectral_metrics_between(
    model: &RideModel,
    k: Option<&StateSpace>,
    road: &RoadSpec,
    band_hz: (f64, f64),
    settings: &SpectralSettings,
) -> Result<SpectralResult, RideError> {
    let (r_lo, r_hi) = road.band_hz();
    let band = (band_hz.0.max(r_lo), band_hz.1.min(r_hi));
    if band.0.is_nan() || band.1.is_nan() || band.0 >= band.1 {
        return Err(RideError::InvalidParameter {
            name: "band upper edge",
            expected: "above the lower edge, inside the road band",
            value: band_hz.1,
        });
    }
    let cl = stable_loop(model, k)?;
    let psd = |f: f64| road.psd(f);
    let delay = road.wheelbase_delay(model.wheelbase);
    let integral = mean_squares(&cl, &psd, delay, band, true, settings)?;
    Ok(SpectralResult::of(model, integral, band))
}

/// [`spectral_metrics`] of one closed loop on several roads (e.g. one road met at several
/// speeds): the closed loop, its poles and its evaluator are built once, the evaluator
/// checked on the union of the roads' bands (see [`Evaluator`]), and each road integrated
/// over its own band. The metrics agree with [`spectral_metrics`] per road to the
/// quadrature tolerance (the evaluator may differ: modal or Hessenberg form).
///
/// # Errors
/// As [`spectral_metrics`].
pub fn spectral_metrics_roads(
    model: &RideModel,
    k: Option<&StateSpace>,
    roads: &[RoadSpec],
    settings: &SpectralSettings,
) -> Result<Vec<SpectralResult>, RideError> {
    positive("rtol", settings.rtol)?;
    if roads.is_empty() {
        return Ok(Vec::new());
    }
    let cl = stable_loop(model, k)?;
    let poles = cl.try_poles()?;
    let union = roads
        .iter()
        .map(RoadSpec::band_hz)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (a, b)| {
            (lo.min(a), hi.max(b))
        });
    let ev = Evaluator::new(&cl, &poles, union, settings.rtol)?;
    roads
        .iter()
        .map(|road| {
            let psd = |f: f64| road.psd(f);
            let delay = road.wheelbase_delay(model.wheelbase);
            let band = road.band_hz();
            let integral = integrate_with(&ev, &poles, &psd, delay, band, true, settings)?;
            Ok(SpectralResult::of(model, integral, band))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::norm::h2_norm;
    use crate::lti::TransferFunction;
    use crate::ride::model::ride_model;
    use crate::ride::road::RoadClass;
    use crate::vehicle::{self, FlexibleBody, HalfCar};
    use nalgebra::DMatrix;

    fn actuator() -> TransferFunction {
        TransferFunction::new(&[75.0], &[1.0, 75.0]).unwrap()
    }

    fn flexible_model() -> RideModel {
        let car = HalfCar::paper();
        let sys = vehicle::flexible(&car, &FlexibleBody::default()).unwrap();
        ride_model(&car, &sys, &actuator()).unwrap()
    }

    /// A skyhook-like controller `u = c/(s + a) · acc`: positive force pulls body and axle
    /// together, so a force proportional to (low-passed) body velocity damps the body.
    pub(crate) fn skyhook() -> StateSpace {
        let g = TransferFunction::new(&[1500.0], &[1.0, 0.5]).unwrap();
        crate::lti::diag_tf(&[g.clone(), g])
    }

    #[test]
    fn halving_the_tolerance_changes_nothing_beyond_1e_4() {
        let model = flexible_model();
        let road = RoadSpec::from_class(RoadClass::C, 20.0).unwrap();
        let k = skyhook();
        for k in [None, Some(&k)] {
            let a = spectral_metrics(&model, k, &road, &SpectralSettings::default()).unwrap();
            let half = SpectralSettings {
                rtol: 0.5 * DEFAULT_RTOL,
                ..Default::default()
            };
            let b = spectral_metrics(&model, k, &road, &half).unwrap();
            assert!(a.converged && b.converged);
            for (x, y) in a.metrics.as_array().iter().zip(b.metrics.as_array()) {
                assert!(
                    (x - y).abs() <= 1e-4 * y.abs(),
                    "{x} vs {y} ({} panels)",
                    a.panels
                );
            }
        }
    }

    /// One closed loop on the road at three speeds, evaluator shared: each road's metrics
    /// as [`spectral_metrics`] gives them, to the quadrature tolerance.
    #[test]
    fn several_roads_agree_with_one_road_at_a_time() {
        let model = flexible_model();
        let roads: Vec<RoadSpec> = [15.0, 20.0, 25.0]
            .iter()
            .map(|&v| RoadSpec::from_class(RoadClass::C, v).unwrap())
            .collect();
        let k = skyhook();
        let s = SpectralSettings::default();
        for k in [None, Some(&k)] {
            let all = spectral_metrics_roads(&model, k, &roads, &s).unwrap();
            assert_eq!(all.len(), roads.len());
            for (road, a) in roads.iter().zip(&all) {
                let one = spectral_metrics(&model, k, road, &s).unwrap();
                assert!(a.converged && one.converged);
                assert_eq!(a.band_hz, one.band_hz);
                for (x, y) in a.metrics.as_array().iter().zip(one.metrics.as_array()) {
                    assert!((x - y).abs() <= 1e-6 * y.abs(), "{x} vs {y}");
                }
            }
        }
        assert!(spectral_metrics_roads(&model, None, &[], &s)
            .unwrap()
            .is_empty());
    }

    /// Against a dense trapezoid rule in ln f (2·10⁵ points, resolving every resonance and
    /// the e^{−jωτ} oscillation by brute force).
    #[test]
    fn agrees_with_dense_trapezoid_integration() {
        let model = flexible_model();
        let road = RoadSpec::from_class(RoadClass::C, 20.0).unwrap();
        let got = spectral_metrics(&model, None, &road, &SpectralSettings::default()).unwrap();
        let cl = closed_loop(&model, None).unwrap();
        let psd = |f: f64| road.psd(f);
        // The reference integrand evaluates by Hessenberg elimination, the quadrature (on
        // this well-conditioned loop) in modal form.
        let poles = cl.try_poles().unwrap();
        let settings = SpectralSettings::default();
        assert!(matches!(
            Evaluator::new(&cl, &poles, road.band_hz(), settings.rtol).unwrap(),
            Evaluator::Modal(_)
        ));
        let g = Integrand {
            ev: &Evaluator::Hessenberg(FrequencyEvaluator::new(&cl)),
            delay: road.wheelbase_delay(model.wheelbase),
            psd: &psd,
            weighted: true,
        };
        let (lo, hi) = road.band_hz();
        let n = 200_000;
        let h = (hi / lo).ln() / n as f64;
        let mut sum = [0.0; N_OUT];
        for j in 0..=n {
            let v = g.at(lo.ln() + h * j as f64).unwrap();
            let w = if j == 0 || j == n { 0.5 } else { 1.0 };
            for (s, x) in sum.iter_mut().zip(v) {
                *s += w * h * x;
            }
        }
        for (i, (&want, &have)) in sum.iter().zip(&got.mean_square).enumerate() {
            if want == 0.0 {
                assert_eq!(have, 0.0);
                continue;
            }
            let e = (have / want - 1.0).abs();
            assert!(e < 1e-5, "output {i}: {have} vs {want}");
        }
    }

    /// Without delay and with the rational input spectrum `S(f) = 2|F(j2πf)|²`,
    /// `F = 1/(s + 10)`, over `[10⁻⁵, 10⁵]` Hz, the integral is the squared H2 norm of
    /// `G [1; 1] F` from the Lyapunov equation (up to the tails outside the band). The rigid
    /// car is used: on the flexible one a bending mode with ζ ≈ 2·10⁻⁴ makes the Gramian
    /// lose digits (0.8 % on pitch, where a dense trapezoid rule of 4·10⁶ points agrees with
    /// the quadrature to 10⁻⁸).
    #[test]
    fn agrees_with_the_h2_norm_of_a_shaped_input() {
        let car = HalfCar::paper();
        let model = ride_model(&car, &vehicle::rigid(&car).unwrap(), &actuator()).unwrap();
        let cl = closed_loop(&model, Some(&skyhook())).unwrap();
        let sum = StateSpace::gain(DMatrix::from_row_slice(2, 1, &[1.0, 1.0]));
        let filter = TransferFunction::new(&[1.0], &[1.0, 10.0])
            .unwrap()
            .to_state_space();
        let shaped = filter.series(&sum).unwrap().series(&cl).unwrap();
        let psd = |f: f64| 2.0 / ((2.0 * PI * f).powi(2) + 100.0);
        let (ms, _, _, converged) = mean_squares(
            &cl,
            &psd,
            0.0,
            (1e-5, 1e5),
            false,
            &SpectralSettings::default(),
        )
        .unwrap();
        assert!(converged);
        for (i, m) in ms.iter().enumerate() {
            let one = shaped.select(&[0], &[i]).unwrap();
            let h2 = h2_norm(&one).unwrap().powi(2);
            assert!((m / h2 - 1.0).abs() < 1e-4, "output {i}: {m} vs {h2}");
        }
    }

    #[test]
    fn unstable_loop_is_an_error() {
        let model = flexible_model();
        let road = RoadSpec::from_class(RoadClass::C, 20.0).unwrap();
        // An unstable controller pole barely coupled to the car stays in the loop.
        let g = TransferFunction::new(&[1e-9], &[1.0, -1.0]).unwrap();
        let k = crate::lti::diag_tf(&[g.clone(), g]);
        let r = spectral_metrics(&model, Some(&k), &road, &SpectralSettings::default());
        assert!(matches!(r, Err(RideError::Unstable { .. })), "{r:?}");
    }
}
