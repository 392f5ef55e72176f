//! `suspmu simulate --road`: ride evaluation of every design on an ISO 8608 road, and the
//! vehicle models `design` exports for it.
//!
//! (`design` exports the same ride models, [`crate::ride::ride_model`] of the rigid and the
//! flexible car, as `vehicle_rigid.json` and `vehicle_flexible.json`.)
//!
//! For the passive car (`u = 0`) and every controller in the folder (`controller_<d>.json`
//! and `controller_<d>_reduced.json`, `u = K y`), on the road `S(f) = G_d(f/v)/v` with the
//! rear wheel `τ = (l_f + l_r)/v` behind the front one ([`crate::ride`]):
//!
//! * exact spectral RMS metrics ([`ride::spectral_metrics`]) on the nominal rigid and the
//!   nominal flexible car, and on every sampled flexible vehicle — the `[simulation]`
//!   random draws and the 32 vertices of the uncertainty box, the same vehicles as the
//!   stability check of `simulate` — summarised by count, stable count, median and worst
//!   (largest) per metric over the stable ones;
//! * a time run on the nominal flexible car on the seeded realization
//!   ([`ride::time_metrics`]) with the actuator limit and the bump stops of `[ride]`;
//! * the ratio of each metric to the passive car's (nominal flexible; worst sampled over
//!   passive's worst sampled), and the verdict *idle* when every comfort, travel and
//!   tyre-load ratio on the nominal flexible car lies within [`IDLE_TOLERANCE`] of 1 — a
//!   controller that does not change the ride (DESIGN.md §3b);
//! * with an `lqg` controller, the LQG reference ([`LqgReferenceJson`]): the share
//!   `(a_p − a_d)/(a_p − a_lqg)` of LQG's W_k heave gain on the nominal rigid car (where
//!   the ride LQG is optimal) that each design keeps, and LQG's stable share, median and
//!   worst comfort ratio (per vehicle, to the passive car) over the sampled flexible
//!   vehicles — followed there even when its nominal flexible loop is unstable.
//!
//! The road realization is checked against its target PSD by Welch's method
//! ([`ride::psd_check`]); the verdict goes into `ride_summary.json`. Sampled vehicles are
//! evaluated in parallel (rayon) and collected in draw order, so the files are the same
//! bytes for any number of threads.

use crate::app::kernels::KernelRun;
use crate::app::{AppError, Console};
use crate::config::{RoadLevel, Spec};
use crate::io::contract::PASSIVE;
use crate::io::ride::{
    display_order, ride_ratios, write_ride, BudgetJson, DesignRideJson, LqgReferenceJson,
    LqgSampledJson, PsdBandJson, RatiosJson, RideSummary, RoadJson, SampledJson, SamplesJson,
    SelfCheckJson, TimeRunJson, IDLE_TOLERANCE,
};
use crate::io::system_json::parse_system;
use crate::lti::StateSpace;
use crate::ride::road::{BAND_N_MAX, BAND_N_MIN, N0};
use crate::ride::{
    self, psd_check, realize, ride_model, spectral_metrics, time_metrics, RideError, RideMetrics,
    RideModel, RoadSpec, SpectralSettings,
};
use crate::sim::sampled::{sample_deltas, VERTICES};
use crate::vehicle::{self, HalfCar};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Relative quadrature tolerance on the sampled vehicles' mean squares: the statistics
/// (median, worst) need three digits, not seven, and there are a thousand vehicles.
pub const SAMPLED_RTOL: f64 = 1e-5;
/// The LQG design's name, the nominal reference of `lqg_reference`.
const LQG: &str = "lqg";
/// Log-spaced bins per decade of the Welch estimate kept in `ride_summary.json`.
const WELCH_BINS_PER_DECADE: f64 = 40.0;

fn failed(stage: &str, e: impl std::fmt::Display) -> AppError {
    AppError::Failed(format!("ride: {stage}: {e}"))
}

/// The ride model of `car` around the unactuated vehicle model `g`, with the spec's
/// actuators.
fn model_of(spec: &Spec, car: &HalfCar, g: &StateSpace) -> Result<RideModel, RideError> {
    ride_model(car, g, &spec.actuator)
}

/// The road `simulate` evaluates, if any: `--road` (a class letter or a `G_d(n₀)` in m³)
/// and `--speed` override `[ride]`; without `--road` and without `ride.class` /
/// `ride.gd_n0` there is none and `simulate` runs no ride evaluation.
///
/// # Errors
/// [`AppError::BadInput`] for a bad flag value (naming the flag), or `--speed` without a
/// road.
pub fn road_request(
    spec: &mut Spec,
    road: Option<&str>,
    speed: Option<f64>,
) -> Result<Option<RoadSpec>, AppError> {
    let bad = |flag: &str, e: crate::config::ConfigError| {
        AppError::BadInput(format!("{flag}: {}", message_of(&e)))
    };
    if let Some(r) = road {
        spec.ride.level = Some(RoadLevel::parse(r, "--road").map_err(|e| bad("--road", e))?);
    }
    if let Some(v) = speed {
        if !(v.is_finite() && v > 0.0) {
            return Err(AppError::BadInput(format!(
                "--speed: the speed must be a positive number of m/s, found {v}"
            )));
        }
        spec.ride.speed = v;
        crate::config::ride::check_nyquist(&spec.ride, "--speed").map_err(AppError::from)?;
    }
    let Some(level) = spec.ride.level else {
        if speed.is_some() {
            return Err(AppError::BadInput(
                "--speed: give a road too (--road CLASS or ride.class in the config)".into(),
            ));
        }
        return Ok(None);
    };
    spec.ride.road(level).map(Some).map_err(AppError::from)
}

fn message_of(e: &crate::config::ConfigError) -> String {
    match e {
        crate::config::ConfigError::Invalid { message, .. } => message.clone(),
        other => other.to_string(),
    }
}

/// Every controller in `dir` for the ride evaluation, by design name: `<d>` for
/// `controller_<d>.json`, `<d>_reduced` for `controller_<d>_reduced.json` (the
/// discrete-time twins are skipped), sorted by name.
///
/// # Errors
/// [`AppError::BadInput`] for an unreadable folder or file, a malformed file, or a folder
/// without controllers.
pub fn load_ride_controllers(dir: &Path) -> Result<Vec<(String, StateSpace)>, AppError> {
    let read_err = |p: &Path, e: std::io::Error| {
        AppError::BadInput(format!("cannot read '{}': {e}", p.display()))
    };
    let mut files = BTreeMap::new();
    for entry in std::fs::read_dir(dir).map_err(|e| read_err(dir, e))? {
        let entry = entry.map_err(|e| read_err(dir, e))?;
        let file = entry.file_name().to_string_lossy().into_owned();
        if let Some(name) = file
            .strip_prefix("controller_")
            .and_then(|s| s.strip_suffix(".json"))
            .filter(|s| !s.is_empty() && !s.ends_with("_discrete") && *s != PASSIVE)
        {
            files.insert(name.to_string(), entry.path());
        }
    }
    if files.is_empty() {
        return Err(AppError::BadInput(format!(
            "no controller_<design>.json in '{}': run `suspmu design` first (or pass --design)",
            dir.display()
        )));
    }
    files
        .into_iter()
        .map(|(name, path)| {
            let text = std::fs::read_to_string(&path).map_err(|e| read_err(&path, e))?;
            let src = path.display().to_string();
            let sys = parse_system(&text, &src)
                .map_err(|e| AppError::BadInput(e.to_string()))?
                .sys;
            Ok((name, sys))
        })
        .collect()
}

/// Median and largest of each metric over `values` (non-empty).
fn median_worst(values: &[RideMetrics]) -> (RideMetrics, RideMetrics) {
    let columns: Vec<[f64; 8]> = values.iter().map(RideMetrics::as_array).collect();
    let stat = |pick: &dyn Fn(&mut Vec<f64>) -> f64| -> [f64; 8] {
        std::array::from_fn(|i| {
            let mut c: Vec<f64> = columns.iter().map(|a| a[i]).collect();
            c.sort_by(f64::total_cmp);
            pick(&mut c)
        })
    };
    let median = stat(&|c| {
        let n = c.len();
        if n % 2 == 1 {
            c[n / 2]
        } else {
            0.5 * (c[n / 2 - 1] + c[n / 2])
        }
    });
    let worst = stat(&|c| c[c.len() - 1]);
    (
        RideMetrics::from_array(median),
        RideMetrics::from_array(worst),
    )
}

/// Spectral metrics of one loop; an unstable loop is `None`.
fn spectral_or_unstable(
    model: &RideModel,
    k: Option<&StateSpace>,
    road: &RoadSpec,
    settings: &SpectralSettings,
) -> Result<Option<RideMetrics>, RideError> {
    match spectral_metrics(model, k, road, settings) {
        Ok(r) => Ok(Some(r.metrics)),
        Err(RideError::Unstable { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// The sampled flexible vehicles' metrics per design (`loops` order), over the vehicles
/// whose model could be built: per design, per vehicle, the metrics (`None`: unstable).
fn sampled(
    spec: &Spec,
    road: &RoadSpec,
    loops: &[(String, Option<&StateSpace>)],
    run: &KernelRun,
) -> Result<Vec<Vec<Option<RideMetrics>>>, AppError> {
    let late = std::sync::atomic::AtomicBool::new(false);
    let bar = crate::app::console::progress_bar(
        run.progress,
        (spec.simulation.samples + crate::sim::sampled::VERTICES) as u64,
    );
    bar.set_message("ride on the sampled flexible vehicles");
    let deltas = sample_deltas(spec.simulation.samples, spec.simulation.seed);
    let settings = SpectralSettings {
        rtol: SAMPLED_RTOL,
        ..SpectralSettings::default()
    };
    let per_vehicle: Result<Vec<Option<Vec<Option<RideMetrics>>>>, AppError> = deltas
        .par_iter()
        .map(|delta| {
            if run.deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                late.store(true, std::sync::atomic::Ordering::Relaxed);
                return Ok(None);
            }
            bar.inc(1);
            let car = spec.vehicle.perturbed(&spec.uncertainty, delta);
            let Ok(g) = vehicle::flexible(&car, &spec.flexible) else {
                return Ok(None);
            };
            let model = model_of(spec, &car, &g)?;
            loops
                .iter()
                .map(|(_, k)| spectral_or_unstable(&model, *k, road, &settings))
                .collect::<Result<Vec<_>, _>>()
                .map(Some)
        })
        .collect::<Result<_, RideError>>()
        .map_err(|e| failed("sampled vehicles", e));
    bar.finish_and_clear();
    let per_vehicle = per_vehicle?;
    if late.into_inner() {
        return Err(AppError::Failed(
            "ride: time limit reached before every sampled vehicle was evaluated; no ride files written".into(),
        ));
    }
    let built: Vec<&Vec<Option<RideMetrics>>> = per_vehicle.iter().flatten().collect();
    Ok((0..loops.len())
        .map(|j| built.iter().map(|v| v[j]).collect())
        .collect())
}

/// [`LqgReferenceJson`] from the passive car's and LQG's metrics on the nominal rigid car
/// and per sampled vehicle (`None`: unstable), and the designs' nominal rigid metrics.
fn lqg_reference(
    passive_rigid: &RideMetrics,
    lqg_rigid: Option<&RideMetrics>,
    nominal_flexible_stable: bool,
    passive_sampled: &[Option<RideMetrics>],
    lqg_sampled: &[Option<RideMetrics>],
    designs: &BTreeMap<String, DesignRideJson>,
) -> LqgReferenceJson {
    let a_p = passive_rigid.heave_acc_wk_rms;
    let a_lqg = lqg_rigid.map(|m| m.heave_acc_wk_rms);
    let share_of_lqg_gain = designs
        .iter()
        .filter(|(name, _)| name.as_str() != PASSIVE && name.as_str() != LQG)
        .map(|(name, d)| {
            let share = a_lqg
                .filter(|&l| l < a_p)
                .map(|l| (a_p - d.nominal_rigid.heave_acc_wk_rms) / (a_p - l));
            (name.clone(), share)
        })
        .collect();
    let mut ratios: Vec<f64> = passive_sampled
        .iter()
        .zip(lqg_sampled)
        .filter_map(|(p, l)| Some(l.as_ref()?.heave_acc_wk_rms / p.as_ref()?.heave_acc_wk_rms))
        .collect();
    ratios.sort_by(f64::total_cmp);
    let n = ratios.len();
    let median = (n > 0).then(|| {
        if n % 2 == 1 {
            ratios[n / 2]
        } else {
            0.5 * (ratios[n / 2 - 1] + ratios[n / 2])
        }
    });
    let count = lqg_sampled.len();
    let stable = lqg_sampled.iter().filter(|m| m.is_some()).count();
    LqgReferenceJson {
        passive_heave_acc_wk_rms: a_p,
        lqg_heave_acc_wk_rms: a_lqg,
        share_of_lqg_gain,
        nominal_flexible_stable,
        sampled: LqgSampledJson {
            count,
            stable,
            stable_share: if count > 0 {
                stable as f64 / count as f64
            } else {
                0.0
            },
            median_comfort_ratio: median,
            worst_comfort_ratio: ratios.last().copied(),
        },
    }
}

/// The Welch self-check of the time run's front road.
fn self_check(spec: &Spec, road: &RoadSpec, wheelbase: f64) -> Result<SelfCheckJson, AppError> {
    let t = &spec.ride.time;
    let profile = realize(road, wheelbase, t.dt, t.settle + t.duration, t.seed)
        .map_err(|e| failed("road", e))?;
    let check = psd_check(&profile.front, t.dt, road).map_err(|e| failed("road self-check", e))?;
    let (f_lo, f_hi) = road.band_hz();
    let mut welch_hz = Vec::new();
    let mut welch_psd = Vec::new();
    let mut next = f_lo;
    for (f, p) in check.welch.freq.iter().zip(&check.welch.psd) {
        if *f >= next && *f <= f_hi {
            welch_hz.push(*f);
            welch_psd.push(*p);
            next = f * 10f64.powf(1.0 / WELCH_BINS_PER_DECADE);
        }
    }
    Ok(SelfCheckJson {
        passed: check.passed,
        max_rel_error: check.max_rel_error,
        tolerance: check.tolerance,
        total_ratio: check.total_ratio,
        resolution_hz: check.welch.resolution,
        segments: check.welch.segments,
        bands: check
            .bands
            .iter()
            .map(|b| PsdBandJson {
                f_lo: b.f_lo,
                f_hi: b.f_hi,
                target: b.target,
                estimate: b.estimate,
            })
            .collect(),
        welch_hz,
        welch_psd,
    })
}

/// The whole ride evaluation (module docs) of the passive car and `controllers`.
///
/// # Errors
/// [`AppError::BadInput`] if the models cannot be built; [`AppError::Failed`] if the
/// passive car is unstable or a computation fails. A design whose nominal (rigid or
/// flexible) closed loop is unstable is listed in [`RideSummary::unstable`] and not
/// evaluated further.
pub fn ride_run(
    spec: &Spec,
    road: &RoadSpec,
    controllers: &[(String, StateSpace)],
    run: &KernelRun,
) -> Result<RideSummary, AppError> {
    let car = spec.vehicle;
    let bad = |e: RideError| AppError::BadInput(format!("ride model: {e}"));
    let rigid = model_of(
        spec,
        &car,
        &vehicle::rigid(&car).map_err(|e| bad(e.into()))?,
    )
    .map_err(bad)?;
    let flexible = model_of(
        spec,
        &car,
        &vehicle::flexible(&car, &spec.flexible).map_err(|e| bad(e.into()))?,
    )
    .map_err(bad)?;
    let mut loops: Vec<(String, Option<&StateSpace>)> = vec![(PASSIVE.to_string(), None)];
    loops.extend(controllers.iter().map(|(n, k)| (n.clone(), Some(k))));
    let exact = SpectralSettings::default();
    let time = &spec.ride.time;
    let nominal: Vec<Option<(RideMetrics, RideMetrics, ride::TimeResult)>> = loops
        .par_iter()
        .map(|(name, k)| {
            let what = |case: &str, e: RideError| failed(&format!("{name}, {case}"), e);
            let Some(flex) = spectral_or_unstable(&flexible, *k, road, &exact)
                .map_err(|e| what("nominal flexible car", e))?
            else {
                return Ok(None);
            };
            let Some(rig) = spectral_or_unstable(&rigid, *k, road, &exact)
                .map_err(|e| what("nominal rigid car", e))?
            else {
                return Ok(None);
            };
            let t = time_metrics(&flexible, *k, road, time).map_err(|e| what("time run", e))?;
            Ok(Some((flex, rig, t)))
        })
        .collect::<Result<_, AppError>>()?;
    let Some((passive_nominal, _, _)) = nominal[0] else {
        return Err(AppError::Failed(
            "ride: the passive car is not stable".into(),
        ));
    };
    let unstable: Vec<String> = loops
        .iter()
        .zip(&nominal)
        .filter(|(_, n)| n.is_none())
        .map(|((name, _), _)| name.clone())
        .collect();
    let stable_loops: Vec<(String, Option<&StateSpace>)> = loops
        .iter()
        .zip(&nominal)
        .filter(|(_, n)| n.is_some())
        .map(|(l, _)| l.clone())
        .collect();
    let nominal: Vec<_> = nominal.into_iter().flatten().collect();
    // LQG, the nominal reference, is also followed over the sampled vehicles when its
    // nominal loop is unstable (the fragility the reference shows).
    let lqg_loop = loops.iter().find(|(n, _)| n == LQG).cloned();
    let lqg_unstable = unstable.iter().any(|n| n == LQG);
    let mut sampled_loops = stable_loops.clone();
    if let (Some(l), true) = (&lqg_loop, lqg_unstable) {
        sampled_loops.push(l.clone());
    }
    let loops = stable_loops;
    let per_vehicle = sampled(spec, road, &sampled_loops, run)?;
    let count = per_vehicle.first().map_or(0, Vec::len);
    let summaries: Vec<SampledJson> = per_vehicle
        .iter()
        .zip(&loops)
        .map(|(v, (name, _))| {
            let v: Vec<RideMetrics> = v.iter().flatten().copied().collect();
            if v.is_empty() {
                return Err(AppError::Failed(format!(
                    "ride: {name}: no sampled vehicle has a stable closed loop"
                )));
            }
            let (median, worst) = median_worst(&v);
            Ok(SampledJson {
                count,
                stable: v.len(),
                median,
                worst,
            })
        })
        .collect::<Result<_, _>>()?;
    let passive_worst = summaries[0].worst;
    let mut designs = BTreeMap::new();
    for (j, (name, _)) in loops.iter().enumerate() {
        let (flex, rig, t) = nominal[j];
        let ratio = RatiosJson {
            nominal_flexible: ride_ratios(&flex, &passive_nominal),
            sampled_worst: ride_ratios(&summaries[j].worst, &passive_worst),
        };
        designs.insert(
            name.clone(),
            DesignRideJson {
                status: "evaluated".into(),
                idle: j > 0 && is_idle(&ratio),
                nominal_flexible: flex,
                nominal_rigid: rig,
                sampled: summaries[j],
                time: t,
                budget: spec
                    .ride
                    .budget
                    .as_ref()
                    .filter(|_| j > 0)
                    .map(|b| BudgetJson::of(b.ratio, &ratio)),
                ratio_to_passive: ratio,
            },
        );
    }
    let lqg_reference = match &lqg_loop {
        None => None,
        Some((_, k)) => {
            let j = sampled_loops
                .iter()
                .position(|(n, _)| n == LQG)
                .ok_or_else(|| AppError::Internal("ride: lqg loop missing".into()))?;
            let rigid_lqg = match designs.get(LQG) {
                Some(d) => Some(d.nominal_rigid),
                None => spectral_or_unstable(&rigid, *k, road, &exact)
                    .map_err(|e| failed("lqg, nominal rigid car", e))?,
            };
            let flexible_stable = !lqg_unstable
                || ride::closed_loop(&flexible, *k)
                    .map_err(|e| failed("lqg, nominal flexible car", e))?
                    .spectral_abscissa()
                    < 0.0;
            Some(lqg_reference(
                &nominal[0].1,
                rigid_lqg.as_ref(),
                flexible_stable,
                &per_vehicle[0],
                &per_vehicle[j],
                &designs,
            ))
        }
    };
    let wheelbase = car.l_f + car.l_r;
    Ok(RideSummary {
        road: RoadJson {
            class: road.class.map(|c| c.name().to_string()),
            gd_n0: road.gd_n0,
            n0: N0,
            waviness: road.waviness,
            speed: road.speed,
            wheelbase_delay: road.wheelbase_delay(wheelbase),
            band_cycles_per_m: [BAND_N_MIN, BAND_N_MAX],
            band_hz: [road.band_hz().0, road.band_hz().1],
            self_check: self_check(spec, road, wheelbase)?,
        },
        time_run: TimeRunJson {
            duration: time.duration,
            settle: time.settle,
            dt: time.dt,
            seed: time.seed,
            f_max: time.f_max,
            travel_limit: time.travel_limit,
            bump_stop_stiffness: time.bump_stop_stiffness,
        },
        samples: SamplesJson {
            random: spec.simulation.samples,
            vertices: VERTICES,
            seed: spec.simulation.seed,
        },
        designs,
        unstable,
        lqg_reference,
    })
}

/// Every comfort, travel and tyre-load ratio (all but the forces) of the nominal flexible
/// car within [`IDLE_TOLERANCE`] of 1. The worst sampled vehicle is not part of the
/// verdict: its worst tyre load comes from a vehicle whose lightly damped body-bending
/// mode meets the tyre hop, which any controller damps a little.
fn is_idle(r: &RatiosJson) -> bool {
    r.nominal_flexible.as_array()[..6]
        .iter()
        .all(|v| v.is_some_and(|v| (v - 1.0).abs() <= IDLE_TOLERANCE))
}

/// `+1.2 %` for a ratio 1.012.
fn percent(r: Option<f64>) -> String {
    r.map_or_else(|| "—".into(), |r| format!("{:+.1} %", 100.0 * (r - 1.0)))
        .replace('-', "−")
}

fn worse(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if (a - 1.0).abs() >= (b - 1.0).abs() {
            a
        } else {
            b
        }),
        (a, b) => a.or(b),
    }
}

/// The console lines of a ride summary: the road and its self-check, the passive car,
/// then per design its change against passive and the idle verdict.
pub fn console_lines(s: &RideSummary) -> Vec<String> {
    let r = &s.road;
    let mut lines = vec![format!(
        "ride: ISO 8608 {} (G_d(n0) = {:e} m^3, w = {}) at {} m/s; road realization {} its PSD self-check (worst band {:.1} % off, tolerance {:.0} %)",
        r.class.as_deref().map_or_else(|| "road".to_string(), |c| format!("class {c}")),
        r.gd_n0,
        r.waviness,
        r.speed,
        if r.self_check.passed { "passes" } else { "FAILS" },
        100.0 * r.self_check.max_rel_error,
        100.0 * r.self_check.tolerance
    )];
    let mut idle = Vec::new();
    for name in display_order(s) {
        let d = &s.designs[name];
        let m = &d.nominal_flexible;
        if name == PASSIVE {
            lines.push(format!(
                "passive: W_k heave {:.3} m/s^2 rms, pitch {:.3} rad/s^2, travel {:.1}/{:.1} mm, DLC {:.3}/{:.3} (front/rear, nominal flexible car)",
                m.heave_acc_wk_rms,
                m.pitch_acc_rms,
                1e3 * m.sd_f_rms,
                1e3 * m.sd_r_rms,
                m.dlc_f,
                m.dlc_r
            ));
        } else {
            let q = &d.ratio_to_passive.nominal_flexible;
            lines.push(format!(
                "{name}: comfort {} vs passive, travel {}, tyre load {}, force {:.0} N rms",
                percent(q.heave_acc_wk_rms),
                percent(worse(q.sd_f_rms, q.sd_r_rms)),
                percent(worse(q.dlc_f, q.dlc_r)),
                m.force_f_rms.max(m.force_r_rms)
            ));
            if let Some(b) = &d.budget {
                lines.push(format!(
                    "{name}: {} the ride budget {} x passive (largest ratio {:.3}: {} on the {})",
                    if b.within { "within" } else { "BREAKS" },
                    b.budget,
                    b.largest,
                    b.metric,
                    b.case.words()
                ));
            }
            if d.idle {
                idle.push(name);
                lines.push(format!(
                    "{name}: idle: within {:.0} % of passive on every ride metric",
                    100.0 * IDLE_TOLERANCE
                ));
            }
        }
        let t = &d.time;
        if t.saturated_fraction > 0.0 || t.bump_stop_hits > 0 {
            lines.push(format!(
                "{name}: time run saturated the actuators {:.2} % of the time and hit the bump stops {} times",
                100.0 * t.saturated_fraction,
                t.bump_stop_hits
            ));
        }
    }
    if let Some(r) = &s.lqg_reference {
        lines.extend(lqg_reference_lines(r));
    }
    if idle.len() + 1 == s.designs.len() && !idle.is_empty() {
        lines.push(
            "ride: every design is idle — it leaves the ride of the passive car unchanged (see DESIGN.md §3b)".into(),
        );
    }
    lines
}

/// The console lines of [`LqgReferenceJson`]: LQG's nominal gain, each design's share of
/// it, and LQG on the sampled vehicles.
fn lqg_reference_lines(r: &LqgReferenceJson) -> Vec<String> {
    let mut lines = Vec::new();
    match r.lqg_heave_acc_wk_rms {
        Some(l) => {
            let shares: Vec<String> = r
                .share_of_lqg_gain
                .iter()
                .map(|(name, v)| {
                    v.map_or_else(
                        || format!("{name} —"),
                        // `+ 0.0` turns a share that rounds to −0 into 0.
                        |v| format!("{name} {:.0} %", (100.0 * v).round() + 0.0).replace('-', "−"),
                    )
                })
                .collect();
            lines.push(format!(
                "lqg reference: W_k heave {:.3} x passive on the nominal rigid car; share of that gain kept: {}",
                l / r.passive_heave_acc_wk_rms,
                if shares.is_empty() { "no other design".to_string() } else { shares.join(", ") }
            ));
        }
        None => lines.push("lqg reference: unstable on the nominal rigid car".into()),
    }
    let q = &r.sampled;
    let ratio = |v: Option<f64>| v.map_or_else(|| "—".to_string(), |v| format!("{v:.3}"));
    lines.push(format!(
        "lqg reference: {} on the nominal flexible car; stable on {} of {} sampled flexible vehicles ({:.1} %), comfort vs passive median {}, worst {}",
        if r.nominal_flexible_stable { "stable" } else { "UNSTABLE" },
        q.stable,
        q.count,
        100.0 * q.stable_share,
        ratio(q.median_comfort_ratio),
        ratio(q.worst_comfort_ratio)
    ));
    lines
}

/// `simulate --road`: evaluates the controllers in `from` on `road` and writes
/// `ride_summary.json` and `ride.csv` into `out` (the plots come with the report).
///
/// # Errors
/// As [`load_ride_controllers`] and [`ride_run`], and an output error.
pub fn run_ride(
    spec: &Spec,
    road: &RoadSpec,
    from: &Path,
    out: &Path,
    console: &Console,
    run: &KernelRun,
) -> Result<(), AppError> {
    let controllers = load_ride_controllers(from)?;
    let summary = ride_run(spec, road, &controllers, run)?;
    crate::io::ensure_dir(out)?;
    write_ride(out, &summary)?;
    for line in console_lines(&summary) {
        console.line(&line);
    }
    if summary.unstable.is_empty() {
        Ok(())
    } else {
        Err(AppError::Failed(format!(
            "ride: the nominal car is not stable with: {}; the other designs were evaluated",
            summary.unstable.join(", ")
        )))
    }
}
