//! Bump simulation and sampled vehicles on the flexible half-car.
//!
//! The flexible half-car `G` ([`vehicle::flexible`], the paper's Fig. 2) with the
//! actuators of the spec in front of its force inputs ([`plant::actuated_vehicle`]) has
//! inputs `[w_f, w_r, u_f, u_r]` and outputs `[heave_acc, pitch_acc, sd_f, sd_r, td_f, td_r,
//! force_f, force_r, acc_f, acc_r]`. A design's controller closes
//!
//! ```text
//!   u = K [acc_f, acc_r]          (closed loop F_l(G, K), inputs w_f, w_r),
//! ```
//!
//! the passive vehicle has `u = 0`. The controller was designed on the rigid model: the
//! flexible body is the unmodelled dynamics it must tolerate (paper §5, Fig. 7).
//!
//! * [`bump_run`]: the 1 − cos bump of the spec ([`sim::bump`], rear wheel delayed by
//!   `(l_f + l_r)/V`), exact ZOH simulation ([`sim::simulate`]) of each stable closed loop,
//!   per-signal [`Metrics`]; an unstable loop is a status of its design, never NaN.
//! * [`sampled_vehicles`]: closed-loop stability of each design over `N` perturbed
//!   vehicles drawn uniformly in the uncertainty box `δ ∈ [−1, 1]⁵` plus its 32 vertices.
//! * [`load_controllers`]: the controllers that `suspmu design` wrote.
//!
//! References: Gáspár, Szászi & Bokor, §2 and §5; C. F. Van Loan, "Computing integrals
//! involving the matrix exponential", IEEE Trans. Automat. Control 23(3), 1978.

use crate::app::design::plant_spec;
use crate::config::Spec;
use crate::io::contract::{BUMP_SIGNALS, MEASUREMENTS, PASSIVE};
use crate::io::{SystemJson, SystemJsonError, Table};
use crate::lti::{LtiError, StateSpace, DEFAULT_STABILITY_MARGIN};
use crate::plant::{self, PlantError, Structure};
use crate::rng::SplitMix64;
use crate::sim::{self, Metrics, SimError};
use crate::vehicle::{self, HalfCar, VehicleError};
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Number of vertices of the uncertainty box `[−1, 1]⁵`.
pub const VERTICES: usize = 32;

/// Failures of the simulation stage (bad input or a model that cannot be built).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulateError {
    /// The vehicle or flexible-body data are invalid.
    #[error("vehicle: {0}")]
    Vehicle(#[from] VehicleError),
    /// The actuated vehicle cannot be assembled.
    #[error("actuated vehicle: {0}")]
    Plant(#[from] PlantError),
    /// An interconnection failed.
    #[error("closed loop: {0}")]
    Lti(#[from] LtiError),
    /// The road profile or the discretization failed.
    #[error("simulation: {0}")]
    Sim(#[from] SimError),
    /// A controller does not have two inputs (accelerations) and two outputs (commands).
    #[error("controller '{name}' has {inputs} inputs and {outputs} outputs, expected 2 and 2")]
    ControllerShape {
        /// Design name.
        name: String,
        /// Inputs found.
        inputs: usize,
        /// Outputs found.
        outputs: usize,
    },
    /// Two controllers share a name (or one is called `passive`).
    #[error("design name '{0}' is used twice (or is the reserved name 'passive')")]
    DuplicateName(String),
    /// The folder holds no controller file.
    #[error(
        "no controller_<design>.json in '{}': run `suspmu design` first (or pass --design)",
        dir.display()
    )]
    NoDesign {
        /// The folder searched.
        dir: PathBuf,
    },
    /// A file cannot be read.
    #[error("cannot read '{}': {message}", path.display())]
    Read {
        /// The file or folder.
        path: PathBuf,
        /// OS message.
        message: String,
    },
    /// A controller file is malformed.
    #[error(transparent)]
    Json(#[from] SystemJsonError),
}

/// How a design's bump simulation ended.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum RunStatus {
    /// Simulated; its signals are in the table and the summary.
    Simulated,
    /// The closed loop on the flexible model is unstable (see
    /// [`DesignRun::max_real_part`]): not simulated.
    Unstable,
    /// The simulation left the divergence limit (a loop stable only to rounding).
    Diverged {
        /// Time of the divergence [s].
        time: f64,
    },
}

/// Peak, RMS and settling time of one signal (`bump_summary.json`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SignalSummary {
    /// `max |y|`.
    pub peak: f64,
    /// RMS over the record.
    pub rms: f64,
    /// 2 % settling time towards the static value 0 [s].
    pub settling_time_s: f64,
}

impl From<Metrics> for SignalSummary {
    fn from(m: Metrics) -> Self {
        Self {
            peak: m.peak,
            rms: m.rms,
            settling_time_s: m.settling_time,
        }
    }
}

/// One design's bump response.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignRun {
    /// Design name ([`PASSIVE`] for the uncontrolled vehicle).
    pub name: String,
    /// Outcome.
    pub status: RunStatus,
    /// Largest real part of the closed-loop poles.
    pub max_real_part: f64,
    /// States of the closed loop.
    pub order: usize,
    /// Samples of [`BUMP_SIGNALS`], `N × 8` (`None` unless simulated).
    pub outputs: Option<DMatrix<f64>>,
    /// Metrics per signal, in [`BUMP_SIGNALS`] order (empty unless simulated).
    pub metrics: Vec<SignalSummary>,
}

impl DesignRun {
    /// The samples of one of [`BUMP_SIGNALS`], if simulated.
    pub fn signal(&self, name: &str) -> Option<Vec<f64>> {
        let j = BUMP_SIGNALS.iter().position(|s| *s == name)?;
        self.outputs
            .as_ref()
            .map(|y| y.column(j).iter().copied().collect())
    }
}

/// Bump parameters as run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BumpSettings {
    /// Height [m].
    pub height: f64,
    /// Length [m].
    pub length: f64,
    /// Vehicle speed [m/s].
    pub speed: f64,
    /// Wheelbase `l_f + l_r` [m].
    pub wheelbase: f64,
    /// Rear-wheel delay `wheelbase / speed` [s].
    pub rear_delay_s: f64,
    /// Time step [s].
    pub dt: f64,
    /// Simulated time [s].
    pub duration: f64,
}

/// Result of [`bump_run`].
#[derive(Debug, Clone, PartialEq)]
pub struct BumpRun {
    /// The bump.
    pub bump: BumpSettings,
    /// Sample times [s].
    pub time: Vec<f64>,
    /// Road under the front wheel [m].
    pub w_f: Vec<f64>,
    /// Road under the rear wheel [m].
    pub w_r: Vec<f64>,
    /// Passive first, then the controllers in the given order.
    pub designs: Vec<DesignRun>,
}

/// `bump_summary.json`: the bump and, per design, status and per-signal metrics.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BumpSummary {
    /// The bump.
    pub bump: BumpSettings,
    /// Per design name.
    pub designs: BTreeMap<String, DesignSummary>,
}

/// One design in `bump_summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DesignSummary {
    /// Outcome (`"status"`, and `time` when diverged).
    #[serde(flatten)]
    pub status: RunStatus,
    /// Largest real part of the closed-loop poles.
    pub max_real_part: f64,
    /// Closed-loop states.
    pub order: usize,
    /// Metrics per signal name (empty unless simulated).
    pub signals: BTreeMap<String, SignalSummary>,
}

impl BumpRun {
    /// `bump.csv`: `time_s, w_f, w_r`, then `<design>_<signal>` for every simulated design
    /// and every one of [`BUMP_SIGNALS`].
    pub fn table(&self) -> Table {
        let mut header = vec!["time_s".to_string(), "w_f".into(), "w_r".into()];
        let simulated: Vec<&DesignRun> = self
            .designs
            .iter()
            .filter(|d| d.outputs.is_some())
            .collect();
        for d in &simulated {
            header.extend(BUMP_SIGNALS.iter().map(|s| format!("{}_{s}", d.name)));
        }
        let rows = (0..self.time.len())
            .map(|k| {
                let mut row = vec![self.time[k], self.w_f[k], self.w_r[k]];
                for d in &simulated {
                    if let Some(y) = &d.outputs {
                        row.extend(y.row(k).iter().copied());
                    }
                }
                row
            })
            .collect();
        Table { header, rows }
    }

    /// `bump_summary.json` data.
    pub fn summary(&self) -> BumpSummary {
        let designs = self
            .designs
            .iter()
            .map(|d| {
                let signals = BUMP_SIGNALS
                    .iter()
                    .zip(&d.metrics)
                    .map(|(s, m)| (s.to_string(), *m))
                    .collect();
                (
                    d.name.clone(),
                    DesignSummary {
                        status: d.status,
                        max_real_part: d.max_real_part,
                        order: d.order,
                        signals,
                    },
                )
            })
            .collect();
        BumpSummary {
            bump: self.bump,
            designs,
        }
    }
}

/// The flexible half-car of `car` with the spec's actuators: inputs `[w_f, w_r, u_f, u_r]`,
/// outputs [`plant::ACTUATED_OUTPUTS`].
fn actuated_flexible(spec: &Spec, car: &HalfCar) -> Result<StateSpace, SimulateError> {
    let model = vehicle::flexible(car, &spec.flexible)?;
    Ok(plant::actuated_vehicle(
        &plant_spec(spec, Structure::Complex),
        &model,
    )?)
}

fn index_of(names: &[String], name: &str) -> Result<usize, SimulateError> {
    names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| SimulateError::Lti(LtiError::UnknownSignal(name.to_string())))
}

/// `F_l(G, K)` with inputs `[w_f, w_r]` and outputs [`BUMP_SIGNALS`], or the passive
/// vehicle (`u = 0`) for `k = None`.
fn closed_loop(g: &StateSpace, k: Option<&StateSpace>) -> Result<StateSpace, SimulateError> {
    let ins = [
        index_of(&g.input_names, "w_f")?,
        index_of(&g.input_names, "w_r")?,
        index_of(&g.input_names, "u_f")?,
        index_of(&g.input_names, "u_r")?,
    ];
    let mut outs: Vec<usize> = BUMP_SIGNALS
        .iter()
        .map(|s| index_of(&g.output_names, s))
        .collect::<Result<_, _>>()?;
    match k {
        None => Ok(g.select(&ins[..2], &outs)?),
        Some(k) => {
            for m in MEASUREMENTS {
                outs.push(index_of(&g.output_names, m)?);
            }
            Ok(g.select(&ins, &outs)?.lft_lower(k)?)
        }
    }
}

fn check_controllers(controllers: &[(String, StateSpace)]) -> Result<(), SimulateError> {
    let mut seen = vec![PASSIVE.to_string()];
    for (name, k) in controllers {
        if k.ninputs() != 2 || k.noutputs() != 2 {
            return Err(SimulateError::ControllerShape {
                name: name.clone(),
                inputs: k.ninputs(),
                outputs: k.noutputs(),
            });
        }
        if seen.contains(name) {
            return Err(SimulateError::DuplicateName(name.clone()));
        }
        seen.push(name.clone());
    }
    Ok(())
}

/// Bump responses of the passive flexible vehicle and of each controller (see the module
/// documentation).
///
/// The road is [`sim::bump`] with `spec.simulation` (height, length, speed, `dt`,
/// duration) and wheelbase `l_f + l_r`; each stable closed loop is simulated by the exact
/// ZOH recursion from rest; metrics settle towards 0 (the static equilibrium after the
/// bump). A loop whose largest pole real part is not below [`DEFAULT_STABILITY_MARGIN`]
/// gets [`RunStatus::Unstable`] and no samples; the others are still simulated.
///
/// # Errors
/// [`SimulateError::ControllerShape`] or [`SimulateError::DuplicateName`] for bad
/// controllers; [`SimulateError::Vehicle`], [`SimulateError::Plant`],
/// [`SimulateError::Lti`] if the model cannot be built or closed; [`SimulateError::Sim`]
/// for invalid bump parameters or a failed discretization.
pub fn bump_run(
    spec: &Spec,
    controllers: &[(String, StateSpace)],
) -> Result<BumpRun, SimulateError> {
    check_controllers(controllers)?;
    let car = spec.vehicle;
    let g = actuated_flexible(spec, &car)?;
    let s = &spec.simulation;
    let wheelbase = car.l_f + car.l_r;
    let road = sim::bump(
        s.bump_height,
        s.bump_length,
        s.speed,
        wheelbase,
        s.dt,
        s.duration,
    )?;
    let inputs = road.displacements();
    let mut loops: Vec<(String, StateSpace)> = vec![(PASSIVE.to_string(), closed_loop(&g, None)?)];
    for (name, k) in controllers {
        loops.push((name.clone(), closed_loop(&g, Some(k))?));
    }
    let designs = loops
        .par_iter()
        .map(|(name, cl)| run_one(name, cl, s.dt, &road.time, &inputs))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(BumpRun {
        bump: BumpSettings {
            height: s.bump_height,
            length: s.bump_length,
            speed: s.speed,
            wheelbase,
            rear_delay_s: road.rear_delay,
            dt: s.dt,
            duration: s.duration,
        },
        time: road.time,
        w_f: road.front,
        w_r: road.rear,
        designs,
    })
}

fn run_one(
    name: &str,
    cl: &StateSpace,
    dt: f64,
    time: &[f64],
    inputs: &DMatrix<f64>,
) -> Result<DesignRun, SimulateError> {
    let max_real_part = cl.spectral_abscissa();
    let mut run = DesignRun {
        name: name.to_string(),
        status: RunStatus::Unstable,
        max_real_part,
        order: cl.nstates(),
        outputs: None,
        metrics: Vec::new(),
    };
    let stable = max_real_part < -DEFAULT_STABILITY_MARGIN;
    if !stable {
        return Ok(run);
    }
    let response = match sim::simulate(cl, dt, inputs, None) {
        Ok(r) => r,
        Err(SimError::Unstable { time, .. }) => {
            run.status = RunStatus::Diverged { time };
            return Ok(run);
        }
        Err(e) => return Err(e.into()),
    };
    let mut metrics = Vec::with_capacity(BUMP_SIGNALS.len());
    for j in 0..BUMP_SIGNALS.len() {
        let y: Vec<f64> = response.outputs.column(j).iter().copied().collect();
        metrics.push(Metrics::compute(time, &y, Some(0.0))?.into());
    }
    run.status = RunStatus::Simulated;
    run.outputs = Some(response.outputs);
    run.metrics = metrics;
    Ok(run)
}

/// The worst sampled vehicle of a design.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WorstSample {
    /// Its normalised parameters `[δ_ms, δ_ksf, δ_ksr, δ_ktf, δ_ktr]`.
    pub delta: [f64; 5],
    /// Largest real part of its closed-loop poles [1/s].
    pub max_real_part: f64,
}

/// One design in `robustness.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DesignRobustness {
    /// Fraction of the checked vehicles (samples and vertices) with a stable closed loop.
    pub fraction_stable: f64,
    /// Number of stable vehicles.
    pub stable: usize,
    /// The vehicle with the largest closed-loop pole real part (the first on ties);
    /// `None` only if no vehicle could be built.
    pub worst: Option<WorstSample>,
}

/// A sampled vehicle whose flexible model could not be built (not counted in `samples`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModelFailure {
    /// Its normalised parameters.
    pub delta: [f64; 5],
    /// Why the model failed.
    pub message: String,
}

/// `robustness.json`: closed-loop stability of each design over sampled vehicles.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Robustness {
    /// Vehicles checked: the random samples plus the 32 vertices, less the model failures.
    pub samples: usize,
    /// Random samples drawn.
    pub random_samples: usize,
    /// Vertices of the box.
    pub vertices: usize,
    /// Seed of the random samples.
    pub seed: u64,
    /// Vehicles whose flexible model could not be built (a status, not an error: the
    /// others are still checked).
    pub model_failures: Vec<ModelFailure>,
    /// Per design name.
    pub designs: BTreeMap<String, DesignRobustness>,
}

/// The normalised parameters checked by [`sampled_vehicles`]: `n` draws uniform in
/// `[−1, 1]⁵` from [`SplitMix64`] with `seed` (five consecutive draws per vehicle, in
/// channel order), then the 32 vertices (vertex `v` has `δ_i = +1` where bit `i` of `v`
/// is set, `−1` elsewhere).
pub fn sample_deltas(n: usize, seed: u64) -> Vec<[f64; 5]> {
    let mut rng = SplitMix64::new(seed);
    let mut out: Vec<[f64; 5]> = (0..n)
        .map(|_| std::array::from_fn(|_| rng.uniform_in(-1.0, 1.0)))
        .collect();
    for v in 0..VERTICES {
        out.push(std::array::from_fn(|i| {
            if (v >> i) & 1 == 1 {
                1.0
            } else {
                -1.0
            }
        }));
    }
    out
}

/// Closed-loop stability of every controller over `spec.simulation.samples` random
/// vehicles and the 32 vertices of the uncertainty box ([`sample_deltas`] with
/// `spec.simulation.seed`): each vehicle is [`HalfCar::perturbed`] with the spec's ranges,
/// made flexible, actuated and closed by each controller; its stability measure is the
/// largest real part of the closed-loop poles (stable below `−`[`DEFAULT_STABILITY_MARGIN`]).
///
/// Vehicles are checked in parallel (rayon); the draws are made before and the results
/// collected in draw order, so the result is the same for any number of threads.
///
/// # Errors
/// [`SimulateError::ControllerShape`] or [`SimulateError::DuplicateName`] for bad
/// controllers; [`SimulateError::Plant`] or [`SimulateError::Lti`] if a loop cannot be
/// closed. A perturbed vehicle whose flexible model cannot be built (e.g. nodal masses
/// that cannot reproduce `I_θ`) is listed in [`Robustness::model_failures`].
pub fn sampled_vehicles(
    spec: &Spec,
    controllers: &[(String, StateSpace)],
) -> Result<Robustness, SimulateError> {
    check_controllers(controllers)?;
    let car = spec.vehicle;
    let unc = spec.uncertainty;
    let n = spec.simulation.samples;
    let deltas = sample_deltas(n, spec.simulation.seed);
    let results: Vec<Result<Vec<f64>, VehicleError>> = deltas
        .par_iter()
        .map(|delta| {
            let perturbed = car.perturbed(&unc, delta);
            let g = match actuated_flexible(spec, &perturbed) {
                Ok(g) => g,
                Err(SimulateError::Vehicle(e)) => return Ok(Err(e)),
                Err(e) => return Err(e),
            };
            controllers
                .iter()
                .map(|(_, k)| Ok(closed_loop(&g, Some(k))?.spectral_abscissa()))
                .collect::<Result<Vec<f64>, SimulateError>>()
                .map(Ok)
        })
        .collect::<Result<_, _>>()?;
    let mut model_failures = Vec::new();
    let mut checked: Vec<([f64; 5], Vec<f64>)> = Vec::with_capacity(deltas.len());
    for (delta, r) in deltas.iter().zip(results) {
        match r {
            Ok(a) => checked.push((*delta, a)),
            Err(e) => model_failures.push(ModelFailure {
                delta: *delta,
                message: e.to_string(),
            }),
        }
    }
    let mut designs = BTreeMap::new();
    for (j, (name, _)) in controllers.iter().enumerate() {
        let mut stable = 0;
        let mut worst: Option<WorstSample> = None;
        for (delta, a) in &checked {
            if a[j] < -DEFAULT_STABILITY_MARGIN {
                stable += 1;
            }
            if worst.is_none_or(|w| a[j] > w.max_real_part) {
                worst = Some(WorstSample {
                    delta: *delta,
                    max_real_part: a[j],
                });
            }
        }
        designs.insert(
            name.clone(),
            DesignRobustness {
                fraction_stable: if checked.is_empty() {
                    0.0
                } else {
                    stable as f64 / checked.len() as f64
                },
                stable,
                worst,
            },
        );
    }
    Ok(Robustness {
        samples: checked.len(),
        random_samples: n,
        vertices: VERTICES,
        seed: spec.simulation.seed,
        model_failures,
        designs,
    })
}

/// Which controller files [`load_controllers`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerChoice {
    /// `controller_<design>_reduced.json`, or `controller_<design>.json` for a design
    /// without a reduced controller (e.g. one that is never reduced).
    Reduced,
    /// `controller_<design>.json` only.
    Full,
}

/// The controllers written by `suspmu design` into `dir`, sorted by design name: every
/// `controller_<design>.json` / `controller_<design>_reduced.json` read through
/// [`SystemJson`], the reduced file preferred with [`ControllerChoice::Reduced`].
///
/// # Errors
/// [`SimulateError::Read`] if the folder or a file cannot be read;
/// [`SimulateError::NoDesign`] if it holds no controller file (the message says to run
/// `suspmu design` first); [`SimulateError::Json`] for a malformed file.
pub fn load_controllers(
    dir: &Path,
    choice: ControllerChoice,
) -> Result<Vec<(String, StateSpace)>, SimulateError> {
    let read_err = |path: &Path, e: std::io::Error| SimulateError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let entries = std::fs::read_dir(dir).map_err(|e| read_err(dir, e))?;
    let mut full: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut reduced: BTreeMap<String, PathBuf> = BTreeMap::new();
    for entry in entries {
        let entry = entry.map_err(|e| read_err(dir, e))?;
        let file = entry.file_name().to_string_lossy().into_owned();
        // The discrete-time twins (`controller_<design>[_reduced]_discrete.json`) are for
        // ECUs, not for the continuous-time simulation.
        let Some(stem) = file
            .strip_prefix("controller_")
            .and_then(|s| s.strip_suffix(".json"))
            .filter(|s| !s.ends_with("_discrete"))
        else {
            continue;
        };
        match stem.strip_suffix("_reduced") {
            Some(design) if !design.is_empty() => {
                reduced.insert(design.to_string(), entry.path());
            }
            _ if !stem.is_empty() => {
                full.insert(stem.to_string(), entry.path());
            }
            _ => {}
        }
    }
    let mut chosen: BTreeMap<String, PathBuf> = full.clone();
    if choice == ControllerChoice::Reduced {
        chosen.extend(reduced);
    }
    if chosen.is_empty() {
        return Err(SimulateError::NoDesign {
            dir: dir.to_path_buf(),
        });
    }
    chosen
        .into_iter()
        .map(|(name, path)| {
            let text = std::fs::read_to_string(&path).map_err(|e| read_err(&path, e))?;
            let source = path.display().to_string();
            let sys = SystemJson::parse(&text, &source)?.to_system(&source)?;
            Ok((name, sys))
        })
        .collect()
}

/// `suspmu simulate`: loads the controllers in `from` (reduced ones unless `full`), runs
/// the bump and the sampled vehicles, and writes `bump.csv`, `bump_summary.json` and
/// `robustness.json` into `out`.
///
/// # Errors
/// [`crate::app::AppError::BadInput`] for a folder without a design or unreadable files,
/// [`crate::app::AppError::Failed`] if the simulation fails.
pub fn run_simulation(
    spec: &Spec,
    from: &Path,
    out: &Path,
    full: bool,
    console: &crate::app::Console,
) -> Result<(), crate::app::AppError> {
    use crate::app::AppError;
    let choice = if full {
        ControllerChoice::Full
    } else {
        ControllerChoice::Reduced
    };
    let ctrls = load_controllers(from, choice).map_err(|e| AppError::BadInput(e.to_string()))?;
    let run = bump_run(spec, &ctrls).map_err(|e| AppError::Failed(e.to_string()))?;
    let robustness = sampled_vehicles(spec, &ctrls).map_err(|e| AppError::Failed(e.to_string()))?;
    crate::io::ensure_dir(out)?;
    run.table().write(out, "bump.csv")?;
    crate::io::write_json(out, "bump_summary.json", &run.summary())?;
    crate::io::write_json(out, "robustness.json", &robustness)?;
    let mut unstable = Vec::new();
    for d in &run.designs {
        console.line(&format!("bump: {}: {:?}", d.name, d.status));
        if d.status != RunStatus::Simulated {
            unstable.push(format!(
                "{} ({:?}, largest closed-loop pole real part {:.3e})",
                d.name, d.status, d.max_real_part
            ));
        }
    }
    for (name, r) in &robustness.designs {
        console.line(&format!(
            "sampled vehicles: {name}: {:.1} % of {} stable",
            100.0 * r.fraction_stable,
            robustness.samples
        ));
    }
    console.line(&format!("wrote {}", out.display()));
    if !unstable.is_empty() {
        return Err(AppError::Failed(format!(
            "the flexible vehicle is not stable with: {}; the other designs were simulated",
            unstable.join(", ")
        )));
    }
    Ok(())
}
