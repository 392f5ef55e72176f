//! Bump responses of closed loops on the flexible half-car.
//!
//! The flexible half-car `G` with actuators in front of its force inputs (the caller
//! builds it, e.g. `plant::actuated_vehicle` of `vehicle::flexible`) has inputs
//! `[w_f, w_r, u_f, u_r]` and outputs including [`BUMP_SIGNALS`] and [`MEASUREMENTS`]. A
//! design's controller closes
//!
//! ```text
//!   u = K [acc_f, acc_r]          (closed loop F_l(G, K), inputs w_f, w_r),
//! ```
//!
//! the passive vehicle has `u = 0`. [`bump_run`] drives every loop with the 1 − cos bump
//! of [`super::bump`] (rear wheel delayed by `wheelbase / V`), simulates each stable loop
//! exactly by the ZOH recursion ([`super::simulate`]) and computes per-signal
//! [`Metrics`]; an unstable loop is a status of its design, never NaN.
//!
//! References: Gáspár, Szászi & Bokor, §2 and §5; C. F. Van Loan, "Computing integrals
//! involving the matrix exponential", IEEE Trans. Automat. Control 23(3), 1978.

use super::{Metrics, SimError};
use crate::lti::{LtiError, StateSpace};
use crate::plant::PlantError;
use crate::vehicle::VehicleError;
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Signals recorded per design, in column order of `bump.csv`.
pub const BUMP_SIGNALS: [&str; 8] = crate::plant::RECORDED_OUTPUTS;
/// Measurements fed to the controller, in its input order.
pub const MEASUREMENTS: [&str; 2] = crate::vehicle::BODY_ACCELERATIONS;
/// Name of the uncontrolled vehicle in the outputs.
pub const PASSIVE: &str = "passive";

/// Default stability margin: a closed loop is stable when its largest pole real part is
/// below `−margin` (rad/s).
pub const DEFAULT_STABILITY_MARGIN: f64 = 1e-9;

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
    /// The time limit passed before every vehicle was checked.
    #[error("time limit reached before every sampled vehicle was checked")]
    TimeLimit,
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
    pub designs: BTreeMap<String, BumpDesignSummary>,
}

/// One design in `bump_summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BumpDesignSummary {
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
                    BumpDesignSummary {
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

fn index_of(names: &[String], name: &str) -> Result<usize, SimulateError> {
    names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| SimulateError::Lti(LtiError::UnknownSignal(name.to_string())))
}

/// `F_l(G, K)` with inputs `[w_f, w_r]` and outputs [`BUMP_SIGNALS`], or the passive
/// vehicle (`u = 0`) for `k = None`.
pub(crate) fn closed_loop(
    g: &StateSpace,
    k: Option<&StateSpace>,
) -> Result<StateSpace, SimulateError> {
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

pub(crate) fn check_controllers(controllers: &[(String, StateSpace)]) -> Result<(), SimulateError> {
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
/// The bump and the time grid of [`bump_run`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BumpSpec {
    /// Bump height [m].
    pub bump_height: f64,
    /// Bump length [m].
    pub bump_length: f64,
    /// Vehicle speed [m/s].
    pub speed: f64,
    /// Time step [s].
    pub dt: f64,
    /// Simulated time [s].
    pub duration: f64,
}

/// `g` is the actuated flexible vehicle (module documentation). The road is
/// [`super::bump`] with `s` (height, length, speed, `dt`, duration) and `wheelbase`
/// (`l_f + l_r`); each stable closed loop is simulated by the exact
/// ZOH recursion from rest; metrics settle towards 0 (the static equilibrium after the
/// bump). A loop whose largest pole real part is not below [`DEFAULT_STABILITY_MARGIN`]
/// gets [`RunStatus::Unstable`] and no samples; the others are still simulated.
///
/// # Errors
/// [`SimulateError::ControllerShape`] or [`SimulateError::DuplicateName`] for bad
/// controllers; [`SimulateError::Lti`] if `g` lacks a signal or a loop cannot be closed; [`SimulateError::Sim`]
/// for invalid bump parameters or a failed discretization.
pub fn bump_run(
    g: &StateSpace,
    wheelbase: f64,
    s: &BumpSpec,
    controllers: &[(String, StateSpace)],
) -> Result<BumpRun, SimulateError> {
    check_controllers(controllers)?;
    let road = super::bump(
        s.bump_height,
        s.bump_length,
        s.speed,
        wheelbase,
        s.dt,
        s.duration,
    )?;
    let inputs = road.displacements();
    let mut loops: Vec<(String, StateSpace)> = vec![(PASSIVE.to_string(), closed_loop(g, None)?)];
    for (name, k) in controllers {
        loops.push((name.clone(), closed_loop(g, Some(k))?));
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
    let response = match super::simulate(cl, dt, inputs, None) {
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
