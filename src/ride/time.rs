//! Time-domain ride metrics on a seeded road realization, with actuator saturation and
//! bump stops.
//!
//! # The simulated loop
//! The vehicle (the ride model with its bump-stop force inputs, W_k appended to the heave
//! acceleration) and the controller are discretized separately by the exact zero-order
//! hold of [`sim::zoh`](crate::sim::zoh) with the same step `dt`, and coupled once per
//! step:
//!
//! ```text
//!   sd_k    = C_sd x_k                               (no feedthrough: checked)
//!   s_k     = k_bs (sd_k − clamp(sd_k, −L, L))       bump-stop force, in parallel with the actuator
//!   y_k     = C_y x_k + D_yw w_k + D_ys s_k          (no feedthrough from u: checked)
//!   u_k     = clamp(C_K ξ_k + D_K y_k, −f_max, f_max)
//!   x_{k+1} = Φ x_k + Γ [w_k; u_k; s_k],   ξ_{k+1} = Φ_K ξ_k + Γ_K y_k,
//! ```
//!
//! so road, command, stop force and measurement are each held over one step — the loop is
//! that of a controller sampled at `1/dt`, and each part is exact for its held input. The
//! coupling is consistent (no algebraic loop) because `sd` has no direct feedthrough and
//! `y` none from `u` (an actuator lies in between). Saturating the command bounds the force
//! too when the actuator's impulse response is non-negative with unit DC gain (the default
//! `75/(s + 75)`). The bump stop is a linear spring of stiffness `k_bs` engaged beyond
//! `|sd| ≥ L`, pushing the deflection back (positive force pulls body and axle together).
//! Passive (`u = 0`) runs without limits are linear and exact at the samples.
//!
//! # Metrics
//! After discarding `settle` seconds of start-up transient, over the remaining samples:
//! RMS of the ride outputs (as [`RideMetrics`]), the vibration dose value
//! `VDV = (Σ a_w(t_k)⁴ dt)^¼` of the W_k-weighted heave acceleration (ISO 2631-1:1997
//! §6.3.2), peak `|sd|`, the fraction of samples with a dynamic tyre load above the static
//! load (the wheel would lift off), the fraction with a saturated command on either
//! channel, and the number of entries into `|sd| ≥ L` (both wheels). The same settings and
//! seed give the same numbers, bit for bit.
//!
//! The realization's harmonics are `1/T_p` apart (`T_p ≥ settle + duration`, see
//! [`road`](super::road)), so the record's mean square of a stationary linear response is
//! a Riemann sum of the spectral integral with that spacing: with the default 120 s the
//! simulated RMS agrees with the spectral one within a few per cent (tested: 5 %).

use super::model::{check_controller, RideModel, MEASURED_OUTPUTS, RIDE_OUTPUTS};
use super::road::{realize, RoadSpec};
use super::weighting::wk;
use super::{positive, RideError, RideMetrics};
use crate::lti::{connect, StateSpace};
use crate::sim::{zoh, SimError, DEFAULT_DIVERGENCE_LIMIT};
use nalgebra::DVector;

/// Default time step, s: resolves the road band up to 2.83 v Hz for speeds below 170 m/s
/// and holds each input over a step short against the tyre-hop period (91 ms).
pub const DEFAULT_DT: f64 = 1e-3;
/// Default duration of the evaluated record, s (after [`DEFAULT_SETTLE`]).
pub const DEFAULT_DURATION: f64 = 120.0;
/// Default start-up time discarded from the metrics, s: many time constants of the
/// slowest body mode (≈ 1 Hz, damping ratio ≈ 0.2).
pub const DEFAULT_SETTLE: f64 = 5.0;
/// Default seed of the road realization.
pub const DEFAULT_SEED: u64 = 2003;
/// Default bump-stop stiffness, N/m (about ten times the suspension springs).
pub const DEFAULT_BUMP_STOP_STIFFNESS: f64 = 2.5e5;

/// Settings of [`time_metrics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeSettings {
    /// Time step, s. Default [`DEFAULT_DT`].
    pub dt: f64,
    /// Evaluated duration, s. Default [`DEFAULT_DURATION`].
    pub duration: f64,
    /// Start-up time discarded, s (`≥ 0`). Default [`DEFAULT_SETTLE`].
    pub settle: f64,
    /// Seed of the road realization. Default [`DEFAULT_SEED`].
    pub seed: u64,
    /// Actuator command limit `f_max`, N; `None` for no saturation.
    pub f_max: Option<f64>,
    /// Suspension travel limit `L` (bump stops at `±L`), m; `None` for no stops.
    pub travel_limit: Option<f64>,
    /// Bump-stop stiffness `k_bs`, N/m. Default [`DEFAULT_BUMP_STOP_STIFFNESS`].
    pub bump_stop_stiffness: f64,
}

impl Default for TimeSettings {
    fn default() -> Self {
        Self {
            dt: DEFAULT_DT,
            duration: DEFAULT_DURATION,
            settle: DEFAULT_SETTLE,
            seed: DEFAULT_SEED,
            f_max: None,
            travel_limit: None,
            bump_stop_stiffness: DEFAULT_BUMP_STOP_STIFFNESS,
        }
    }
}

impl TimeSettings {
    /// Checks every value.
    ///
    /// # Errors
    /// [`RideError::InvalidParameter`] naming the first bad value: `dt`, `duration`,
    /// `f_max`, `travel_limit`, `bump_stop_stiffness` must be finite and `> 0`, `settle`
    /// finite and `≥ 0`.
    pub fn validate(&self) -> Result<(), RideError> {
        positive("dt", self.dt)?;
        positive("duration", self.duration)?;
        if !(self.settle.is_finite() && self.settle >= 0.0) {
            return Err(RideError::InvalidParameter {
                name: "settle",
                expected: "finite and >= 0",
                value: self.settle,
            });
        }
        if let Some(f) = self.f_max {
            positive("f_max", f)?;
        }
        if let Some(l) = self.travel_limit {
            positive("travel_limit", l)?;
        }
        positive("bump_stop_stiffness", self.bump_stop_stiffness)?;
        Ok(())
    }
}

/// Time-domain ride metrics (the `time` block of `ride_summary.json`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TimeResult {
    /// RMS metrics of the record.
    #[serde(flatten)]
    pub metrics: RideMetrics,
    /// Vibration dose value of the W_k-weighted heave acceleration, m/s^1.75.
    pub heave_acc_wk_vdv: f64,
    /// Peak `|sd_f|`, m.
    pub sd_f_peak: f64,
    /// Peak `|sd_r|`, m.
    pub sd_r_peak: f64,
    /// Fraction of samples with front dynamic tyre load above the static load.
    pub liftoff_fraction_f: f64,
    /// Fraction of samples with rear dynamic tyre load above the static load.
    pub liftoff_fraction_r: f64,
    /// Fraction of samples with a saturated command on either channel.
    pub saturated_fraction: f64,
    /// Entries into `|sd| ≥ L`, front and rear together.
    pub bump_stop_hits: usize,
}

/// Output rows of the simulated vehicle.
const SD: [usize; 2] = [2, 3];
const TYRE: [usize; 2] = [4, 5];
const Y: [usize; 2] = [8, 9];
/// Input columns: road, commands, stop forces.
const W_COLS: [usize; 2] = [0, 1];
const U_COLS: [usize; 2] = [2, 3];
const S_COLS: [usize; 2] = [4, 5];

/// The ride model with stops and W_k on the heave acceleration: inputs `[w_f, w_r, u_f,
/// u_r, stop_f, stop_r]`, outputs `[heave_acc_wk, pitch_acc, …, force_r, y_f, y_r]`.
fn weighted_vehicle(model: &RideModel) -> Result<StateSpace, RideError> {
    let inputs: Vec<String> = model.with_stops.input_names.clone();
    let mut outputs: Vec<&str> = vec!["heave_acc_wk"];
    outputs.extend(&RIDE_OUTPUTS[1..]);
    outputs.extend(&MEASURED_OUTPUTS);
    let outputs: Vec<String> = outputs.iter().map(|s| s.to_string()).collect();
    let sys = connect(&[model.with_stops.clone(), wk()?], &inputs, &outputs)?;
    let zero_rows = |rows: &[usize], cols: &[usize]| {
        rows.iter()
            .all(|&i| cols.iter().all(|&j| sys.d[(i, j)] == 0.0))
    };
    if !zero_rows(&SD, &[0, 1, 2, 3, 4, 5]) {
        return Err(RideError::Feedthrough {
            from: "the inputs",
            to: "the suspension deflections",
        });
    }
    if !zero_rows(&Y, &U_COLS) {
        return Err(RideError::Feedthrough {
            from: "the commands",
            to: "the measurements",
        });
    }
    Ok(sys)
}

/// `true` if `v` is finite and within the divergence limit.
fn bounded(v: &DVector<f64>) -> bool {
    v.iter()
        .all(|x| x.is_finite() && x.abs() <= DEFAULT_DIVERGENCE_LIMIT)
}

/// Time-domain ride metrics of `model` with controller `k` (`u = K y`; passive for
/// `None`) on a seeded realization of `road` (module docs).
///
/// # Errors
/// [`RideError::InvalidParameter`] for bad settings; [`RideError::ControllerShape`];
/// [`RideError::Aliasing`] if `dt` is too coarse for the road band;
/// [`RideError::Feedthrough`] for a model the one-step coupling cannot take;
/// [`RideError::Sim`] if a discretization fails or the loop diverges.
pub fn time_metrics(
    model: &RideModel,
    k: Option<&StateSpace>,
    road: &RoadSpec,
    settings: &TimeSettings,
) -> Result<TimeResult, RideError> {
    settings.validate()?;
    if let Some(k) = k {
        check_controller(model, k)?;
    }
    let dt = settings.dt;
    let profile = realize(
        road,
        model.wheelbase,
        dt,
        settings.settle + settings.duration,
        settings.seed,
    )?;
    let veh = zoh(&weighted_vehicle(model)?, dt)?;
    let ctrl = k.map(|k| zoh(k, dt)).transpose()?;
    let first = (settings.settle / dt).round() as usize;
    let steps = profile.len();
    if first >= steps {
        return Err(RideError::ShortRecord {
            len: steps,
            needed: first + 1,
        });
    }
    let mut x = DVector::zeros(veh.nstates());
    let mut xn = x.clone();
    let mut xi = DVector::zeros(ctrl.as_ref().map_or(0, |c| c.nstates()));
    let mut xin = xi.clone();
    let mut input = DVector::zeros(6);
    let mut y = DVector::zeros(2);
    let mut out = DVector::zeros(veh.c.nrows());
    let mut sum_sq = [0.0; 8];
    let mut fourth = 0.0;
    let mut peak = [0.0f64; 2];
    let mut lift = [0usize; 2];
    let mut saturated = 0usize;
    let mut hits = 0usize;
    let mut engaged = [false; 2];
    for step in 0..steps {
        let t = step as f64 * dt;
        if !bounded(&x) || !bounded(&xi) {
            let magnitude = x
                .iter()
                .chain(xi.iter())
                .fold(0.0f64, |m, v| m.max(v.abs()));
            return Err(SimError::Unstable {
                time: t,
                step,
                magnitude,
            }
            .into());
        }
        input[W_COLS[0]] = profile.front[step];
        input[W_COLS[1]] = profile.rear[step];
        let counted = step >= first;
        for (c, &row) in SD.iter().enumerate() {
            let sd = veh.c.row(row).dot(&x.transpose());
            let stop = match settings.travel_limit {
                Some(l) => {
                    let now = sd.abs() >= l;
                    if now && !engaged[c] && counted {
                        hits += 1;
                    }
                    engaged[c] = now;
                    settings.bump_stop_stiffness * (sd - sd.clamp(-l, l))
                }
                None => 0.0,
            };
            input[S_COLS[c]] = stop;
        }
        for (c, &row) in Y.iter().enumerate() {
            let mut v = veh.c.row(row).dot(&x.transpose());
            for j in W_COLS.iter().chain(&S_COLS) {
                v += veh.d[(row, *j)] * input[*j];
            }
            y[c] = v;
        }
        let mut any_saturated = false;
        if let Some(kd) = &ctrl {
            let command = &kd.c * &xi + &kd.d * &y;
            for c in 0..2 {
                let mut u = command[c];
                if let Some(f) = settings.f_max {
                    if u.abs() > f {
                        any_saturated = true;
                        u = u.clamp(-f, f);
                    }
                }
                input[U_COLS[c]] = u;
            }
        }
        if !input.iter().all(|v| v.is_finite()) {
            return Err(SimError::NonFiniteInput { step, input: 0 }.into());
        }
        if counted {
            out.gemv(1.0, &veh.c, &x, 0.0);
            out.gemv(1.0, &veh.d, &input, 1.0);
            for (i, s) in sum_sq.iter_mut().enumerate() {
                *s += out[i] * out[i];
            }
            fourth += out[0].powi(4);
            for c in 0..2 {
                peak[c] = peak[c].max(out[SD[c]].abs());
                if out[TYRE[c]] > model.static_load[c] {
                    lift[c] += 1;
                }
            }
            if any_saturated {
                saturated += 1;
            }
        }
        xn.gemv(1.0, &veh.a, &x, 0.0);
        xn.gemv(1.0, &veh.b, &input, 1.0);
        std::mem::swap(&mut x, &mut xn);
        if let Some(kd) = &ctrl {
            xin.gemv(1.0, &kd.a, &xi, 0.0);
            xin.gemv(1.0, &kd.b, &y, 1.0);
            std::mem::swap(&mut xi, &mut xin);
        }
    }
    let count = (steps - first) as f64;
    let ms = sum_sq.map(|s| s / count);
    Ok(TimeResult {
        metrics: RideMetrics::from_mean_squares(&ms, model.static_load),
        heave_acc_wk_vdv: (fourth * dt).powf(0.25),
        sd_f_peak: peak[0],
        sd_r_peak: peak[1],
        liftoff_fraction_f: lift[0] as f64 / count,
        liftoff_fraction_r: lift[1] as f64 / count,
        saturated_fraction: saturated as f64 / count,
        bump_stop_hits: hits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::TransferFunction;
    use crate::ride::model::ride_model;
    use crate::ride::road::RoadClass;
    use crate::ride::spectral::{spectral_metrics, SpectralSettings};
    use crate::vehicle::{self, FlexibleBody, HalfCar};

    fn flexible_model() -> RideModel {
        let car = HalfCar::paper();
        let sys = vehicle::flexible(&car, &FlexibleBody::default()).unwrap();
        let act = TransferFunction::new(&[75.0], &[1.0, 75.0]).unwrap();
        ride_model(&car, &sys, &act).unwrap()
    }

    fn skyhook() -> StateSpace {
        let g = TransferFunction::new(&[1500.0], &[1.0, 0.5]).unwrap();
        crate::lti::diag_tf(&[g.clone(), g])
    }

    #[test]
    fn simulated_rms_agrees_with_the_spectral_within_5_percent() {
        let model = flexible_model();
        let road = RoadSpec::from_class(RoadClass::C, 20.0).unwrap();
        let k = skyhook();
        for k in [None, Some(&k)] {
            let exact = spectral_metrics(&model, k, &road, &SpectralSettings::default())
                .unwrap()
                .metrics
                .as_array();
            let sim = time_metrics(&model, k, &road, &TimeSettings::default()).unwrap();
            for (i, (s, e)) in sim.metrics.as_array().iter().zip(exact).enumerate() {
                if e == 0.0 {
                    assert_eq!(*s, 0.0);
                    continue;
                }
                assert!(
                    (s / e - 1.0).abs() < 0.05,
                    "metric {i}: time {s} spectral {e}"
                );
            }
            assert!(sim.heave_acc_wk_vdv > 0.0);
            assert_eq!(sim.saturated_fraction, 0.0);
            assert_eq!(sim.bump_stop_hits, 0);
        }
    }

    #[test]
    fn same_seed_same_bytes_and_limits_are_reported() {
        let model = flexible_model();
        let road = RoadSpec::from_class(RoadClass::D, 20.0).unwrap();
        let k = skyhook();
        let short = TimeSettings {
            duration: 20.0,
            ..Default::default()
        };
        let a = time_metrics(&model, Some(&k), &road, &short).unwrap();
        let b = time_metrics(&model, Some(&k), &road, &short).unwrap();
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            serde_json::to_string(&b).unwrap()
        );
        let saturated = TimeSettings {
            f_max: Some(0.2 * a.metrics.force_f_rms),
            ..short
        };
        let c = time_metrics(&model, Some(&k), &road, &saturated).unwrap();
        assert!(c.saturated_fraction > 0.1, "{c:?}");
        assert_eq!(c.bump_stop_hits, 0);
        assert!(c.metrics.force_f_rms <= saturated.f_max.unwrap() * (1.0 + 1e-12));
        let stopped = TimeSettings {
            travel_limit: Some(0.5 * a.sd_f_peak),
            ..short
        };
        let d = time_metrics(&model, Some(&k), &road, &stopped).unwrap();
        assert!(d.bump_stop_hits > 0);
        assert_eq!(d.saturated_fraction, 0.0);
        assert!(
            d.sd_f_peak < a.sd_f_peak,
            "{} vs {}",
            d.sd_f_peak,
            a.sd_f_peak
        );
    }

    #[test]
    fn bad_settings_are_errors() {
        let model = flexible_model();
        let road = RoadSpec::from_class(RoadClass::C, 20.0).unwrap();
        for s in [
            TimeSettings {
                f_max: Some(0.0),
                ..Default::default()
            },
            TimeSettings {
                travel_limit: Some(-0.1),
                ..Default::default()
            },
            TimeSettings {
                dt: 0.0,
                ..Default::default()
            },
            TimeSettings {
                settle: f64::NAN,
                ..Default::default()
            },
        ] {
            assert!(matches!(
                time_metrics(&model, None, &road, &s),
                Err(RideError::InvalidParameter { .. })
            ));
        }
        let coarse = TimeSettings {
            dt: 0.02,
            ..Default::default()
        };
        assert!(matches!(
            time_metrics(&model, None, &road, &coarse),
            Err(RideError::Aliasing { .. })
        ));
    }
}
