//! `[synthesis] objective = "max_performance"`: the μ design at the largest performance
//! level `α` on the comfort weights `w_p1`, `w_p2` that it still certifies
//! ([`crate::synth::alpha`]), each level a D–K / D,G–K run warm-started from the best
//! certified design so far.

use crate::app::floors::design_floor;
use crate::app::plants::{plant_spec, structure_of};
use crate::app::{AppError, Console};
use crate::config::{AlphaSpec, DesignMethod, Spec};
use crate::lti::StateSpace;
use crate::plant::{self, GeneralizedPlant, Structure};
use crate::synth::alpha::{
    bisect_alpha, AlphaSearch, AlphaSettings, FloorProof, TrialFailure, TrialKind, TrialResult,
};
use crate::synth::dk::{dk_iteration, DkObserver, DkResult, DkRow, DkSettings, DkStatus};

/// Relative margin by which the floor must exceed the target to prove a level
/// infeasible: the floor's singular values are computed to a few rounding errors, and a
/// floor that only touches the target leaves the level to the synthesis.
pub const FLOOR_PROOF_MARGIN: f64 = 1e-6;

/// Largest relative excess of a trial's D–K run over its level for which its controller
/// is polished ([`DkSettings::controller_polish_reach`]): the largest gain of a polish
/// measured on the ride config's trials is 9 % (1.0895 → 0.9909).
pub const TRIAL_POLISH_REACH: f64 = 0.10;

/// The spec with the comfort weights `w_p1`, `w_p2` (heave and pitch acceleration)
/// multiplied by `alpha`.
pub fn at_level(spec: &Spec, alpha: f64) -> Spec {
    let mut s = spec.clone();
    for w in s.weights.w_p.iter_mut().take(2) {
        w.num.iter_mut().for_each(|c| *c *= alpha);
    }
    s
}

/// The generalized plant of `spec` at level `alpha` for `structure`.
///
/// # Errors
/// [`AppError::BadInput`] if the scaled weights make the plant impossible.
pub fn plant_at(
    spec: &Spec,
    alpha: f64,
    structure: Structure,
) -> Result<GeneralizedPlant, AppError> {
    let s = at_level(spec, alpha);
    plant::build(&plant_spec(&s, structure), structure)
        .map_err(|e| AppError::BadInput(format!("plant at alpha = {alpha}: {e}")))
}

/// One certified level: its plant and D–K result.
pub struct LevelDesign {
    /// The generalized plant at the level.
    pub plant: GeneralizedPlant,
    /// The D–K / D,G–K run at the level (for an analysis probe, its one iteration: the
    /// certified μ of the probed controller).
    pub dk: DkResult,
    /// The level whose synthesis designed the controller (the level itself unless the
    /// design is an analysis probe).
    pub designed_at: f64,
    /// The controller-independent floor at the level, when the trial computed it (its
    /// synthesis trials do, before the synthesis; analysis probes do not).
    pub floor: Option<crate::synth::floor::Floor>,
}

fn status_words(dk: &DkResult) -> String {
    format!(
        "{}; best iteration {} of {}",
        dk.reason,
        dk.best + 1,
        dk.rows.len()
    )
}

/// An observer of a trial's D–K run that applies the design's admissibility test
/// ([`DkObserver::admissible`]) to every iterate that reaches the target.
struct Admissibility<'a>(&'a dyn Fn(&StateSpace) -> Result<(), String>);

impl DkObserver for Admissibility<'_> {
    fn admissible(&mut self, controller: &StateSpace) -> Result<(), String> {
        (self.0)(controller)
    }
}

/// The bisection over `α` for one design. `first_start` (e.g. the LQG controller)
/// warm-starts the first level (its iteration 1 analyses it: a controller that already
/// certifies the level costs one μ sweep); the cold start runs only when that run does
/// not reach the target admissibly, and the better of the two is kept. `admissible` is
/// the design's admissibility test (the sampled flexible vehicles, as for a fixed-level
/// design): a level passes only with an iterate that reaches the target and passes it.
///
/// # Errors
/// [`AppError::BadInput`] if a plant cannot be built.
pub fn max_performance(
    spec: &Spec,
    method: DesignMethod,
    alpha: &AlphaSpec,
    base: &DkSettings,
    first_start: Option<&StateSpace>,
    admissible: &dyn Fn(&StateSpace) -> Result<(), String>,
    console: &Console,
) -> Result<AlphaSearch<LevelDesign>, AppError> {
    let name = method.name();
    let structure = structure_of(method);
    let settings = AlphaSettings {
        min: alpha.min,
        max: alpha.max,
        tolerance: alpha.tolerance,
        steps: alpha.steps,
        mu_target: spec.synthesis.mu_target,
    };
    // A D–K run at the plant's level; `analysis` stops it after its first iteration, the
    // certified μ of the warm-start controller (an analysis probe, no K-step).
    let run = |plant: &GeneralizedPlant, warm: Option<&StateSpace>, analysis: bool| {
        let mut s = base.clone();
        s.initial_controller = warm.cloned();
        // A trial is a probe of the bisection: a level its D,G–K run misses is bracketed
        // from above, not restarted (the restart would double the cost of every
        // infeasible trial), and a run stops once the level is out of its reach.
        s.complex_restart = false;
        // A synthesis trial that ends above its level polishes its best controller
        // (`dk_iteration`, "Controller polish"): on flat μ curves the D,G–K stalls a few
        // percent above a level that the controller and its frequency-wise scalings,
        // optimised together, still certify (the ride config: α 1.037 stalled at 1.0895,
        // polished to 0.9909), unless it ends more than `TRIAL_POLISH_REACH` above it. An
        // analysis probe is one μ sweep and stays one.
        s.controller_polish = !analysis;
        s.controller_polish_reach = Some(TRIAL_POLISH_REACH);
        s.stop_out_of_reach = true;
        if analysis {
            s.max_iterations = 1;
        }
        dk_iteration(&plant.plant, &s, &mut Admissibility(admissible)).map_err(|e| e.to_string())
    };
    let mut build_error = None;
    // Each trial's iteration table, in trial order (empty for a failed trial).
    let mut tables: Vec<Vec<DkRow>> = Vec::new();
    let mut search = bisect_alpha(&settings, |a, warm: Option<&LevelDesign>, kind| {
        let analysis = kind == TrialKind::Analysis;
        tables.push(Vec::new());
        let plant = match plant_at(spec, a, structure) {
            Ok(p) => p,
            Err(e) => {
                let msg = e.to_string();
                build_error.get_or_insert(e);
                return Err(msg.into());
            }
        };
        // The floor bounds the peak μ of every controller from below: above the target
        // it proves the level infeasible, and the synthesis is not run.
        let mut floor = None;
        if !analysis {
            if let Ok(fl) = design_floor(spec, &plant) {
                if fl.value > settings.mu_target * (1.0 + FLOOR_PROOF_MARGIN) {
                    let msg = format!(
                        "controller-independent floor mu >= {:.4} at {:.1} rad/s: no controller \
                         certifies this level, no synthesis",
                        fl.value, fl.omega
                    );
                    console.line(&format!(
                        "  {name}: alpha {a:.4}: {msg} -> above the target"
                    ));
                    return Err(TrialFailure {
                        note: msg,
                        floor: Some(FloorProof {
                            value: fl.value,
                            omega_rad_s: fl.omega,
                            delta: fl.delta,
                        }),
                    });
                }
                floor = Some(fl);
            }
        }
        let reached = |d: &DkResult| d.status == DkStatus::TargetReached;
        let dk = match (warm, first_start) {
            (Some(w), _) => run(&plant, Some(&w.dk.controller), analysis),
            (None, None) => run(&plant, None, false),
            (None, Some(k)) => {
                // The first level starts from `first_start`; the cold start runs only
                // when that does not reach the target admissibly. Reaching it ranks
                // first, then the smaller peak μ (the cold start on a tie).
                let started = run(&plant, Some(k), false);
                if started.as_ref().is_ok_and(reached) {
                    started
                } else {
                    let cold = run(&plant, None, false);
                    match (cold, started) {
                        (Ok(c), Ok(w)) if !reached(&c) && w.mu_peak() < c.mu_peak() => Ok(w),
                        (Err(_), Ok(w)) => Ok(w),
                        (cold, _) => cold,
                    }
                }
            }
        };
        let dk = dk?;
        if let Some(t) = tables.last_mut() {
            t.clone_from(&dk.rows);
        }
        let mu_peak = dk.mu_peak();
        let certified = mu_peak.is_finite() && dk.sweep.certified.iter().all(|&c| c);
        // An iterate that reaches the target ends the run (`TargetReached`) only when it
        // is admissible.
        let admissible = mu_peak > settings.mu_target || dk.status == DkStatus::TargetReached;
        let designed_at = match (analysis, warm) {
            (true, Some(w)) => w.designed_at,
            _ => a,
        };
        let note = if analysis {
            format!("analysis of the controller designed at alpha {designed_at:.4}, no synthesis")
        } else {
            status_words(&dk)
        };
        console.line(&format!(
            "  {name}: alpha {a:.4}: peak mu {mu_peak:.4} ({note}) -> {}",
            match (certified && mu_peak <= settings.mu_target, admissible) {
                (true, true) => "certified",
                (true, false) => "not admissible",
                (false, _) => "above the target",
            }
        ));
        Ok(TrialResult {
            design: LevelDesign {
                plant,
                dk,
                designed_at,
                floor,
            },
            mu_peak,
            certified,
            admissible,
            note,
        })
    });
    for (trial, rows) in search.trials.iter_mut().zip(tables) {
        trial.iterations = rows;
    }
    if let Some(e) = build_error {
        return Err(e);
    }
    Ok(search)
}

/// Relative changes of the ride metrics of a design against the passive car.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RideEffect {
    /// W_k-weighted RMS heave acceleration, `design/passive − 1`.
    pub comfort: f64,
    /// RMS pitch acceleration.
    pub pitch: f64,
    /// RMS suspension travel, the worse axle.
    pub travel: f64,
    /// Dynamic tyre load coefficient, the worse axle.
    pub tyre_load: f64,
}

/// Largest relative change of every ride metric counted as "idle".
pub const IDLE_TOLERANCE: f64 = 0.01;

impl RideEffect {
    /// The changes of `m` against `passive`.
    pub fn of(m: &crate::ride::RideMetrics, passive: &crate::ride::RideMetrics) -> Self {
        let r = |a: f64, b: f64| a / b - 1.0;
        Self {
            comfort: r(m.heave_acc_wk_rms, passive.heave_acc_wk_rms),
            pitch: r(m.pitch_acc_rms, passive.pitch_acc_rms),
            travel: r(m.sd_f_rms, passive.sd_f_rms).max(r(m.sd_r_rms, passive.sd_r_rms)),
            tyre_load: r(m.dlc_f, passive.dlc_f).max(r(m.dlc_r, passive.dlc_r)),
        }
    }

    /// Within [`IDLE_TOLERANCE`] of passive on every metric.
    pub fn is_idle(&self) -> bool {
        [self.comfort, self.pitch, self.travel, self.tyre_load]
            .iter()
            .all(|x| x.abs() <= IDLE_TOLERANCE)
    }

    /// `comfort −21 % vs passive, pitch …, travel +4 %, tyre load −3 %`.
    pub fn words(&self) -> String {
        let p = |x: f64| {
            let v = 100.0 * x;
            if v < 0.0 {
                format!("\u{2212}{:.0} %", -v)
            } else {
                format!("+{v:.0} %")
            }
        };
        format!(
            "comfort {} vs passive, pitch {}, travel {}, tyre load {}",
            p(self.comfort),
            p(self.pitch),
            p(self.travel),
            p(self.tyre_load)
        )
    }
}

/// The console lines of the ride effect of each controller on the nominal flexible
/// vehicle on `road` (exact spectral metrics, [`crate::ride::spectral_metrics`]), with
/// the share of LQG's comfort gain each other design keeps.
///
/// # Errors
/// A message if a model or a metric cannot be computed.
pub fn ride_effect_lines(
    spec: &Spec,
    flexible: &StateSpace,
    road: &crate::ride::RoadSpec,
    controllers: &[(String, StateSpace)],
) -> Result<Vec<String>, String> {
    use crate::ride::{ride_model, spectral_metrics, SpectralSettings};
    let model = ride_model(&spec.vehicle, flexible, &spec.actuator).map_err(|e| e.to_string())?;
    let settings = SpectralSettings::default();
    let passive = spectral_metrics(&model, None, road, &settings)
        .map_err(|e| format!("passive: {e}"))?
        .metrics;
    let mut effects = Vec::new();
    let mut unstable = Vec::new();
    for (name, k) in controllers {
        match spectral_metrics(&model, Some(k), road, &settings) {
            Ok(r) => effects.push((name.as_str(), RideEffect::of(&r.metrics, &passive))),
            Err(crate::ride::RideError::Unstable { abscissa }) => unstable.push(format!(
                "  {name}: unstable on the nominal flexible vehicle (spectral abscissa {abscissa:.3e} 1/s)"
            )),
            Err(e) => return Err(format!("{name}: {e}")),
        }
    }
    let lqg = effects
        .iter()
        .find(|e| e.0 == "lqg")
        .map(|e| e.1.comfort)
        .filter(|c| *c < 0.0);
    let mut lines = vec![format!(
        "ride on the nominal flexible vehicle, ISO 8608 G_d(n0) = {:e} m^3 at {} m/s:",
        road.gd_n0, road.speed
    )];
    for (name, e) in &effects {
        let mut line = format!("  {name}: {}", e.words());
        if e.is_idle() {
            line.push_str(" — idle: within 1 % of passive on every ride metric");
        } else if let Some(l) = lqg.filter(|_| *name != "lqg") {
            line.push_str(&format!(
                "; keeps {:.0} % of LQG's comfort gain",
                100.0 * e.comfort / l
            ));
        }
        lines.push(line);
    }
    lines.extend(unstable);
    Ok(lines)
}
