//! Orchestration of `suspmu design`: the only module that chains the stages
//! (DESIGN.md §1). Numerics never print; this module reports through the [`Console`].

use crate::analysis::robust::{robust_analysis, RobustAnalysis};
use crate::app::alpha;
use crate::app::{AppError, Console};
use crate::config::{DesignMethod, LqgCost, Objective, RawConfig, Spec};
use crate::io::summary::{AlphaSummary, DesignSummary, Summary};
use crate::io::{self, atomic_write, response_table, SystemJson, Table};
use crate::lti::StateSpace;
use crate::plant::{self, GeneralizedPlant, Structure};
use crate::reduce::order_search::{
    AdmissibilityCheck, NominalRideCheck, ReducedSummary, ReductionStatus,
};
use crate::report;
use crate::synth::dk::{dk_iteration, DkObserver, DkResult, DkRow, DkSettings, DkStage, DkStatus};
use crate::synth::floor::Floor;
use crate::synth::lqg::{lqg_design, lqg_for_cost, LqgDesign};
use crate::vehicle;
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// Options of a design run resolved from the command line.
#[derive(Debug, Clone)]
pub struct DesignOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Missing the μ target is an error (exit code 3).
    pub strict: bool,
    /// Show progress bars on a terminal.
    pub progress: bool,
    /// No D–K iteration starts after this instant (`--time-limit`).
    pub deadline: Option<Instant>,
    /// Write the SVG plots and `report.html` ([`report::render`]) after the data files.
    pub plots: bool,
    /// Wait for another run that holds the folder's lock instead of stopping (`--wait`).
    pub wait: bool,
}

use crate::app::floors::floor_cause;
pub use crate::app::floors::{analysis_grid, design_floor};
pub use crate::app::plants::{plant_spec, structure_of};
pub use crate::app::reduction::reduction_csv;
use crate::app::reduction::{ride_keep_check, sampled_flexible_check};
pub use crate::io::tables::mu_table;

/// Models and plants of one run, built once.
pub struct Models {
    /// Nominal rigid half-car.
    pub rigid: StateSpace,
    /// Flexible half-car.
    pub flexible: StateSpace,
    /// First elastic mode of the flexible body [Hz].
    pub bending_hz: f64,
    /// Generalized plant of the complex design.
    pub plant_complex: GeneralizedPlant,
    /// Generalized plant of the mixed design.
    pub plant_mixed: GeneralizedPlant,
}

fn model_error(stage: &str, e: impl std::fmt::Display) -> AppError {
    AppError::BadInput(format!("{stage}: {e}"))
}

/// `x` rounded to 6 significant digits (a bound in a message, not a value to read back).
fn significant(x: f64) -> f64 {
    format!("{x:.5e}").parse().unwrap_or(x)
}

/// A flexible-body failure as bad input naming the TOML keys that cause it.
fn flexible_error(car: &vehicle::HalfCar, e: vehicle::VehicleError) -> AppError {
    use crate::config::short_number as n;
    match e {
        vehicle::VehicleError::InertiaUnreachable { i_theta, min, max } => {
            AppError::BadInput(format!(
                "vehicle.i_theta: {} kg m^2 cannot be reproduced by positive nodal masses of the \
                 flexible body (m_s = {} kg on the layout of flexible.n_nodes, front_overhang, \
                 rear_overhang): reachable open interval ({}, {}) kg m^2",
                n(i_theta),
                n(car.m_s),
                n(significant(min)),
                n(significant(max))
            ))
        }
        vehicle::VehicleError::NodeLayout(m) => model_error("flexible.n_nodes", m),
        other => AppError::Vehicle {
            stage: "flexible",
            source: other,
        },
    }
}

/// Builds the vehicle models and both generalized plants.
///
/// # Errors
/// [`AppError::Vehicle`] or [`AppError::Plant`] when the data make a model impossible
/// (e.g. nodal masses that cannot reproduce I_θ with the chosen overhangs).
pub fn build_models(spec: &Spec) -> Result<Models, AppError> {
    let car = spec.vehicle;
    let body = spec.flexible;
    let rigid = vehicle::rigid(&car).map_err(|source| AppError::Vehicle {
        stage: "vehicle",
        source,
    })?;
    let flexible = vehicle::flexible(&car, &body).map_err(|e| flexible_error(&car, e))?;
    let bending_hz =
        vehicle::first_bending_frequency(&car, &body).map_err(|e| flexible_error(&car, e))?;
    let plant_complex = plant::build(&plant_spec(spec, Structure::Complex), Structure::Complex)
        .map_err(AppError::Plant)?;
    let plant_mixed = plant::build(&plant_spec(spec, Structure::Mixed), Structure::Mixed)
        .map_err(AppError::Plant)?;
    Ok(Models {
        rigid,
        flexible,
        bending_hz,
        plant_complex,
        plant_mixed,
    })
}

/// The exported JSON of a generalized plant (DESIGN.md §5).
pub fn plant_json(p: &GeneralizedPlant) -> SystemJson {
    let mut j = SystemJson::from_system(p.plant.sys());
    j.n_meas = Some(p.plant.n_meas());
    j.n_ctrl = Some(p.plant.n_ctrl());
    j.blocks = Some(p.plant.blocks().clone());
    j
}

/// Inputs and outputs of the open-loop responses (Fig. 4).
pub const OPENLOOP_INPUTS: [&str; 4] = ["w_f", "w_r", "f_f", "f_r"];
/// Outputs of the open- and closed-loop responses (Figs. 4 and 6).
pub const RESPONSE_OUTPUTS: [&str; 4] = ["heave_acc", "pitch_acc", "sd_f", "sd_r"];

/// `openloop.csv`: rigid and flexible models from road and actuator forces (Fig. 4), SI.
///
/// # Errors
/// [`AppError::Internal`] if a model lacks a named signal.
pub fn openloop_table(models: &Models, omegas: &[f64]) -> Result<Table, AppError> {
    response_table(
        &[("rigid", &models.rigid), ("flexible", &models.flexible)],
        &OPENLOOP_INPUTS,
        &RESPONSE_OUTPUTS,
        omegas,
    )
    .map_err(|e| AppError::Internal(e.to_string()))
}

/// `weights.csv`: magnitudes of every weighting function (Fig. 5) in dB.
pub fn weights_table(spec: &Spec, omegas: &[f64]) -> Table {
    let w = &spec.weights;
    let named: Vec<(&str, &crate::lti::TransferFunction)> = vec![
        ("w_r_complex", &w.w_r_complex),
        ("w_r_mixed", &w.w_r_mixed),
        ("w_p1", &w.w_p[0]),
        ("w_p2", &w.w_p[1]),
        ("w_p3_f", &w.w_p[2]),
        ("w_p3_r", &w.w_p[3]),
        ("w_p4_f", &w.w_p[4]),
        ("w_p4_r", &w.w_p[5]),
        ("w_p5_f", &w.w_p[6]),
        ("w_p5_r", &w.w_p[7]),
        ("w_w_f", &w.w_w[0]),
        ("w_w_r", &w.w_w[1]),
        ("w_n_f", &w.w_n[0]),
        ("w_n_r", &w.w_n[1]),
        ("actuator", &spec.actuator),
    ];
    let mut header = vec!["omega_rad_s".to_string()];
    header.extend(named.iter().map(|(n, _)| format!("{n}_db")));
    let rows = omegas
        .iter()
        .map(|&om| {
            let s = num_complex::Complex64::new(0.0, om);
            let mut row = vec![om];
            row.extend(named.iter().map(|(_, tf)| io::db(tf.eval(s).norm())));
            row
        })
        .collect();
    Table { header, rows }
}

/// Robust-performance, nominal-performance and robust-stability analysis of `F_l(P, K)`
/// on the plant's structure ([`robust_analysis`]).
///
/// # Errors
/// [`AppError::Failed`] if the closed loop is unstable or the analysis fails;
/// [`AppError::Internal`] if the plant's structure does not fit its loop.
pub fn analyse(
    p: &GeneralizedPlant,
    k: &StateSpace,
    omegas: &[f64],
) -> Result<RobustAnalysis, AppError> {
    robust_analysis(p.plant.sys(), p.plant.blocks(), k, omegas).map_err(AppError::from)
}

/// `closedloop.csv`: the nominal rigid vehicle with actuators, closed by each controller
/// (`passive`: none), from the road inputs to heave and pitch acceleration and suspension
/// deflections (Fig. 6), in dB of SI units.
///
/// # Errors
/// [`AppError::Failed`] if a loop cannot be closed or has a pole on the imaginary axis.
pub fn closedloop_table(
    spec: &Spec,
    models: &Models,
    controllers: &[(String, StateSpace)],
    omegas: &[f64],
) -> Result<Table, AppError> {
    let veh = plant::actuated_vehicle(&plant_spec(spec, Structure::Complex), &models.rigid)
        .map_err(|e| AppError::Internal(e.to_string()))?;
    let zero = StateSpace::gain(DMatrix::zeros(2, 2));
    let mut loops = vec![(
        "passive".to_string(),
        veh.lft_lower(&zero)
            .map_err(|e| AppError::Internal(e.to_string()))?,
    )];
    for (name, k) in controllers {
        let cl = veh
            .lft_lower(k)
            .map_err(|e| AppError::Failed(format!("{name}: closing the loop: {e}")))?;
        loops.push((name.clone(), cl));
    }
    let refs: Vec<(&str, &StateSpace)> = loops.iter().map(|(n, s)| (n.as_str(), s)).collect();
    response_table(&refs, &["w_f", "w_r"], &RESPONSE_OUTPUTS, omegas)
        .map_err(|e| AppError::Failed(format!("closed-loop responses: {e}")))
}

/// Exported controller JSON.
pub fn controller_json(k: &StateSpace) -> SystemJson {
    SystemJson::from_system(k)
}

/// Writes `controller_<stem>_discrete.json`, the Tustin discretization of `k` for the
/// configured `[output] sample_time` (nothing when it is off). A controller with a pole at
/// `2/T` cannot be transformed: that is recorded in `failures` (exit code 3 at the end).
///
/// # Errors
/// [`AppError`] if the file cannot be written.
fn write_discrete(
    dir: &std::path::Path,
    spec: &Spec,
    stem: &str,
    k: &StateSpace,
    failures: &mut Vec<String>,
) -> Result<(), AppError> {
    let Some(ts) = spec.sample_time else {
        return Ok(());
    };
    let file = format!("controller_{stem}_discrete.json");
    match crate::lti::tustin(k, ts, None) {
        Ok(kd) => io::write_json(dir, &file, &io::discrete_system_json(&kd, None))?,
        Err(e) => failures.push(format!("{file}: {e}")),
    }
    Ok(())
}

/// Streams the iteration table to the console and drives a progress bar.
struct TableObserver<'a> {
    console: &'a Console,
    bar: indicatif::ProgressBar,
    name: String,
    /// Wall time of each stage of each iteration (`timings_s` of `summary.json`).
    stages: Vec<(usize, DkStage, f64)>,
    /// The admissibility test of an iterate that reaches the target (the sampled flexible
    /// vehicles, as for a reduced controller).
    check: &'a dyn Fn(&StateSpace) -> Result<(), String>,
}

impl DkObserver for TableObserver<'_> {
    fn iteration_started(&mut self, iteration: usize) {
        self.bar
            .set_message(format!("{}: iteration {iteration}", self.name));
        self.bar.set_position(iteration as u64 - 1);
    }
    fn row(&mut self, r: &DkRow) {
        self.bar
            .suspend(|| self.console.line(&crate::app::console::table_line(r)));
    }
    fn stage(&mut self, iteration: usize, stage: DkStage, seconds: f64) {
        self.stages.push((iteration, stage, seconds));
    }
    fn admissible(&mut self, controller: &StateSpace) -> Result<(), String> {
        (self.check)(controller)
    }
}

fn progress_bar(opts: &DesignOptions, len: u64) -> indicatif::ProgressBar {
    crate::app::console::progress_bar(opts.progress, len)
}

/// The result of one μ design.
struct MuDesign {
    method: DesignMethod,
    floor: Floor,
    /// The generalized plant the design was made on (at its level `α` for the
    /// max-performance objective).
    plant: GeneralizedPlant,
    /// The α bisection (max-performance objective only).
    alpha: Option<AlphaSummary>,
    dk: DkResult,
    own: RobustAnalysis,
    mixed: RobustAnalysis,
    reduction: Option<crate::reduce::order_search::ReductionOutcome>,
    /// The order search did not run or did not end: the time limit had passed.
    reduction_skipped: bool,
    /// The order search's nominal-ride test, when it ran.
    nominal_ride: Option<NominalRideCheck>,
    /// The ride budget every accepted controller kept, if the config sets one.
    ride_budget: Option<crate::app::budget::RideBudgetRecord>,
}

fn run_mu_design(
    spec: &Spec,
    models: &Models,
    method: DesignMethod,
    opts: &DesignOptions,
    console: &Console,
    timings: &mut BTreeMap<String, f64>,
    lqg_start: Option<&StateSpace>,
) -> Result<MuDesign, AppError> {
    let name = method.name();
    let target = spec.synthesis.mu_target;
    let mut settings = DkSettings::new(spec.synthesis.grid.omegas());
    settings.mu_target = target;
    settings.max_iterations = spec.synthesis.max_iterations;
    settings.stall_tolerance = spec.synthesis.stall_tolerance;
    settings.max_fit_order = spec.synthesis.max_fit_order;
    settings.gamma_tolerance = spec.synthesis.gamma_tolerance;
    settings.deadline = opts.deadline;
    settings.after_sweeps = crate::app::floors::final_analysis_sweeps(
        spec,
        if method == DesignMethod::Mixed { 1 } else { 2 },
    );
    let budget = crate::app::budget::RideBudget::of(spec)
        .map_err(|e| AppError::Failed(format!("{name}: {e}")))?;
    if let Some(b) = &budget {
        let r = &b.record;
        console.line(&format!(
            "{name}: ride budget: every accepted controller keeps each comfort, travel and tyre-load RMS within {} x passive at {} m/s on {}",
            r.budget,
            r.speeds_m_s.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", "),
            r.vehicles
        ));
    }
    // The admissibility test of every controller the design accepts: the ride budget
    // (if any) on its 33 vehicles, then stability on the sampled flexible vehicles. Both
    // depend on the controller alone, and the α search's analysis probes ask again about
    // controllers designed at other levels: a verdict once given is remembered.
    let verdicts: std::sync::Mutex<Vec<(StateSpace, Result<(), String>)>> =
        std::sync::Mutex::new(Vec::new());
    let check = |k: &StateSpace| -> Result<(), String> {
        let known = verdicts.lock().ok().and_then(|v| {
            v.iter()
                .find(|(c, _)| c == k)
                .map(|(_, verdict)| verdict.clone())
        });
        if let Some(verdict) = known {
            return verdict;
        }
        let verdict = budget
            .as_ref()
            .map_or(Ok(()), |b| b.test(k))
            .and_then(|()| sampled_flexible_check(spec, k, opts.deadline));
        if let Ok(mut v) = verdicts.lock() {
            v.push((k.clone(), verdict.clone()));
        }
        verdict
    };
    let (p, p_mixed, mut dk, alpha, fl) = match spec.synthesis.objective {
        Objective::Fixed => {
            let p = match method {
                DesignMethod::Complex => &models.plant_complex,
                DesignMethod::Mixed => &models.plant_mixed,
            };
            let (dk, fl) =
                fixed_level_dk(spec, p, &settings, method, opts, &check, console, timings)?;
            (p.clone(), models.plant_mixed.clone(), dk, None, Some(fl))
        }
        Objective::MaxPerformance(a) => {
            console.line(&format!(
                "{name}: largest performance level alpha on w_p1, w_p2 in [{}, {}] with certified peak mu <= {target}:",
                a.min, a.max
            ));
            let t = Instant::now();
            let search =
                alpha::max_performance(spec, method, &a, &settings, lqg_start, &check, console)?;
            timings.insert(format!("{name}_synthesis"), t.elapsed().as_secs_f64());
            let summary = AlphaSummary::of(&search, |d| d.designed_at);
            console.line(&format!("{name}: {}", summary.sentence()));
            let Some((level, design)) = search.design else {
                return Err(AppError::Failed(format!(
                    "{name}: no level alpha could be designed"
                )));
            };
            let p_mixed = if method == DesignMethod::Mixed {
                design.plant.clone()
            } else {
                alpha::plant_at(spec, level, Structure::Mixed)?
            };
            // The synthesis trial at the level computed its floor (the same plant, grid
            // and ranges); an analysis probe did not.
            (
                design.plant,
                p_mixed,
                design.dk,
                Some(summary),
                design.floor,
            )
        }
    };
    let fl = match fl {
        Some(fl) => fl,
        None => {
            let t = Instant::now();
            let fl = design_floor(spec_at(spec, alpha.as_ref()).as_ref(), &p)?;
            timings.insert(format!("{name}_floor"), t.elapsed().as_secs_f64());
            fl
        }
    };
    if alpha.is_some() {
        console.line(&format!(
            "{name}: controller-independent floor at that level mu >= {:.4} at {:.1} rad/s",
            fl.value, fl.omega
        ));
    }
    let p = &p;
    let t = Instant::now();
    // The floor's frequency joins the analysis: there the certified bound is at least the
    // floor, so the peak (and a reduced controller's, verified on the same frequencies)
    // can never fall below the floor between grid points.
    let mut grid = analysis_grid(spec).omegas;
    grid.push(fl.omega);
    grid.sort_by(f64::total_cmp);
    let own = analyse(p, &dk.controller, &grid).map_err(|e| e.context(name))?;
    let (status, reason) = crate::app::verdict::reconcile(
        dk.status,
        &dk.reason,
        own.mu_peak <= target,
        own.mu_peak,
        own.mu_peak_omega,
        target,
    );
    if status != dk.status {
        console.line(&format!("{name}: status {status}: {reason}"));
        (dk.status, dk.reason) = (status, reason);
    }
    let mixed = if method == DesignMethod::Mixed {
        own.clone()
    } else {
        analyse(&p_mixed, &dk.controller, &grid)
            .map_err(|e| e.context(format!("{name} on the mixed structure")))?
    };
    timings.insert(format!("{name}_analysis"), t.elapsed().as_secs_f64());
    let t = Instant::now();
    let reduction_skipped = opts.deadline.is_some_and(|d| Instant::now() >= d);
    if reduction_skipped {
        console.line(&format!(
            "{name}: time limit reached: order search skipped (no reduced controller)"
        ));
    }
    let ride_keep = if reduction_skipped {
        None
    } else {
        ride_keep_check(spec, &dk.controller)
            .map_err(|e| AppError::Failed(format!("{name}: {e}")))?
    };
    let nominal_ride = ride_keep.as_ref().map(|r| r.record);
    let reduction = if reduction_skipped {
        None
    } else {
        match crate::reduce::order_search::order_search_admissible(
            p,
            &dk.controller,
            own.mu_peak,
            &spec.reduction,
            &grid,
            target,
            &crate::reduce::order_search::OrderSearchSettings {
                deadline: opts.deadline,
                ..Default::default()
            },
            &|k| {
                if let Some(keep) = &ride_keep {
                    (keep.test)(k)?;
                }
                check(k)
            },
        ) {
            Ok(r) => {
                match &r.chosen {
                Some(c) => console.line(&format!(
                    "{name}: reduced controller of order {} ({:?}), peak mu {:.4} re-verified; stable on all {} sampled flexible vehicles (closed-loop poles Re < -{:e} 1/s){}",
                    c.order, c.method, c.verification.mu_rp,
                    spec.simulation.samples + crate::sim::sampled::VERTICES,
                    crate::sim::bump::DEFAULT_STABILITY_MARGIN,
                    nominal_ride.map_or(String::new(), |r| format!(
                        "; every nominal ride metric at {} m/s within {} x passive of the full controller's",
                        r.speed_m_s, r.budget
                    ))
                )),
                None if r.status == ReductionStatus::TimeLimit => console.line(&format!(
                    "{name}: time limit reached during the order search (no reduced controller)"
                )),
                None => console.line(&format!(
                    "{name}: no reduced order up to {} keeps robust performance ({:?})",
                    spec.reduction.max_order, r.status
                )),
            }
                Some(r)
            }
            Err(e) => {
                console.line(&format!("{name}: reduction failed: {e}"));
                None
            }
        }
    };
    timings.insert(format!("{name}_reduction"), t.elapsed().as_secs_f64());
    let reduction_skipped = reduction_skipped
        || reduction
            .as_ref()
            .is_some_and(|r| r.status == ReductionStatus::TimeLimit);
    if reduction_skipped && dk.status != DkStatus::TimeLimit {
        dk.reason = format!(
            "{}; time limit reached before the order search ended",
            dk.reason
        );
        dk.status = DkStatus::TimeLimit;
    }
    Ok(MuDesign {
        reduction_skipped,
        method,
        floor: fl,
        plant: p.clone(),
        alpha,
        dk,
        own,
        mixed,
        reduction,
        nominal_ride,
        ride_budget: budget.map(|b| b.record),
    })
}

/// The D–K / D,G–K run of the fixed objective (the weights as given), with its floor
/// printed first.
#[allow(clippy::too_many_arguments)]
fn fixed_level_dk(
    spec: &Spec,
    p: &GeneralizedPlant,
    settings: &DkSettings,
    method: DesignMethod,
    opts: &DesignOptions,
    check: &dyn Fn(&StateSpace) -> Result<(), String>,
    console: &Console,
    timings: &mut BTreeMap<String, f64>,
) -> Result<(DkResult, Floor), AppError> {
    let name = method.name();
    let target = spec.synthesis.mu_target;
    let t = Instant::now();
    let fl = design_floor(spec, p)?;
    timings.insert(format!("{name}_floor"), t.elapsed().as_secs_f64());
    let what = floor_cause(spec, method, fl.omega);
    console.line(&format!(
        "{name}: controller-independent floor mu >= {:.4} at {:.1} rad/s ({what})",
        fl.value, fl.omega
    ));
    if fl.value > target {
        console.line(&format!(
            "{name}: the mu target {target} is impossible with these weights: no controller can bring peak mu below {:.4}; lower the road weight w_w or relax w_p1/w_p2 near {:.0} rad/s",
            fl.value, fl.omega
        ));
    }
    let mut settings = settings.clone();
    settings.mu_floor = Some(fl.value);
    console.line(&format!(
        "{} iteration ({name}):\n{}",
        if p.plant.blocks().has_real() {
            "D,G-K"
        } else {
            "D-K"
        },
        crate::app::console::TABLE_HEADER
    ));
    let mut obs = TableObserver {
        console,
        bar: progress_bar(opts, settings.max_iterations as u64),
        name: name.to_string(),
        stages: Vec::new(),
        check,
    };
    let t = Instant::now();
    let dk = dk_iteration(&p.plant, &settings, &mut obs).map_err(|source| AppError::Dk {
        design: name.to_string(),
        source,
    })?;
    obs.bar.finish_and_clear();
    timings.insert(format!("{name}_synthesis"), t.elapsed().as_secs_f64());
    for &(it, stage, secs) in &obs.stages {
        *timings
            .entry(format!("{name}_iteration{it:02}_{}", stage.name()))
            .or_insert(0.0) += secs;
    }
    console.line(&format!(
        "{name}: {} — best iteration {} with peak mu {:.4}",
        dk.reason,
        dk.best + 1,
        dk.mu_peak()
    ));
    Ok((dk, fl))
}

/// The spec at the level of a max-performance design (the spec itself otherwise).
fn spec_at<'a>(spec: &'a Spec, alpha: Option<&AlphaSummary>) -> std::borrow::Cow<'a, Spec> {
    match alpha.and_then(|a| a.alpha) {
        Some(level) => std::borrow::Cow::Owned(alpha::at_level(spec, level)),
        None => std::borrow::Cow::Borrowed(spec),
    }
}

/// Writes the SVG plots and `report.html` of `dir` from its files ([`report::render`]).
///
/// # Errors
/// [`AppError::BadInput`] if a file cannot be written; [`AppError::Internal`] if the
/// folder's own files cannot be read back (a bug or a concurrent writer).
pub fn write_plots(dir: &std::path::Path, console: &Console) -> Result<(), AppError> {
    match report::render(dir) {
        Ok(r) => {
            console.line(&format!(
                "plots: {} SVG files and report.html",
                r.files.len().saturating_sub(1)
            ));
            Ok(())
        }
        Err(report::ReportError::Output(e)) => Err(e.into()),
        Err(e) => Err(AppError::Internal(format!("report: {e}"))),
    }
}

/// The LQG design (on the complex plant, or on the ride cost of `[lqg] cost = "ride"`)
/// and its analyses on the complex and the mixed structure: `(K, closed-loop H2 norm, own
/// analysis, mixed analysis)`.
///
/// # Errors
/// [`AppError`] if the design or an analysis fails.
fn lqg_and_analyses(
    spec: &Spec,
    models: &Models,
) -> Result<(StateSpace, f64, RobustAnalysis, RobustAnalysis), AppError> {
    let pc = &models.plant_complex;
    let LqgDesign {
        controller: k,
        h2_norm: h2,
        ..
    } = match spec.lqg.cost {
        LqgCost::Paper => lqg_design(
            pc.plant.sys(),
            pc.plant.n_delta_inputs(),
            pc.plant.n_delta_outputs(),
            pc.plant.n_meas(),
            pc.plant.n_ctrl(),
            &spec.lqg,
        )?,
        LqgCost::Ride(cost) => {
            let p = crate::app::plants::ride_cost_plant(spec, &models.rigid, &cost)?;
            lqg_for_cost(&p.sys, p.n_meas, p.n_ctrl)?
        }
    };
    let grid = analysis_grid(spec).omegas;
    let own = analyse(&models.plant_complex, &k, &grid)?;
    let mixed = analyse(&models.plant_mixed, &k, &grid)?;
    Ok((k, h2, own, mixed))
}

/// The open-loop vehicle files of a run: `vehicle_rigid.json`, `vehicle_flexible.json`.
pub type VehicleFiles = Vec<(&'static str, crate::ride::RideModel)>;

/// Every model a design builds before its numerics, from a validated spec: the vehicle
/// models, both generalized plants and the open-loop vehicle files. `check` and `design`
/// both run it, and `design` creates its folder only after it passed.
///
/// # Errors
/// [`AppError::BadInput`] naming the TOML key when the data make a model impossible.
pub fn validate_models(spec: &Spec) -> Result<(Models, VehicleFiles), AppError> {
    let models = build_models(spec)?;
    let mut vehicles = Vec::new();
    for (file, g) in [
        ("vehicle_rigid.json", &models.rigid),
        ("vehicle_flexible.json", &models.flexible),
    ] {
        let m = crate::ride::ride_model(&spec.vehicle, g, &spec.actuator)
            .map_err(|e| model_error(file, e))?;
        vehicles.push((file, m));
    }
    Ok((models, vehicles))
}

/// Runs the whole design and writes the outputs.
///
/// # Errors
/// [`AppError::BadInput`] if the output folder cannot be written or the data make a model
/// impossible; [`AppError::Failed`] for a design that failed (the outputs of the others are
/// still written) or, with `--strict`, missed its μ target.
pub fn run_design(
    raw: &RawConfig,
    spec: &Spec,
    opts: &DesignOptions,
    console: &Console,
) -> Result<(), AppError> {
    let start = Instant::now();
    let mut timings = BTreeMap::new();
    let manifest = raw
        .to_toml()
        .map_err(|e| AppError::Internal(e.to_string()))?;
    let run_id = crate::io::run_id(&manifest);
    let manifest = format!("{}{manifest}", crate::io::run_id_line(&manifest));
    let dir = &opts.out_dir;
    let (models, vehicles) = validate_models(spec)?;
    io::ensure_dir(dir)?;
    let _lock = crate::app::lock::lock_output(dir, opts.wait)?;
    timings.insert("models".to_string(), start.elapsed().as_secs_f64());
    console.line(&format!(
        "models: rigid {} states, flexible {} states (first bending mode {:.2} Hz); plants: complex {} states, mixed {} states",
        models.rigid.nstates(),
        models.flexible.nstates(),
        models.bending_hz,
        models.plant_complex.plant.sys().nstates(),
        models.plant_mixed.plant.sys().nstates()
    ));
    if let Some(w) = analysis_grid(spec).warning {
        console.line(&w);
    }
    let omegas = spec.output_grid.omegas();
    for f in io::contract::OUTPUT_FILES
        .iter()
        .chain(&io::ride::RIDE_FILES)
    {
        let stale = dir.join(f);
        if std::fs::symlink_metadata(&stale).is_err() {
            continue;
        }
        match std::fs::remove_file(&stale) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(AppError::BadInput(format!(
                    "cannot remove the stale simulation output '{}': {e}",
                    dir.join(f).display()
                )))
            }
            _ => {}
        }
    }
    atomic_write(&dir.join("manifest.toml"), manifest.as_bytes())?;
    openloop_table(&models, &omegas)?.write(dir, "openloop.csv")?;
    weights_table(spec, &omegas).write(dir, "weights.csv")?;
    io::write_json(
        dir,
        "plant_complex.json",
        &plant_json(&models.plant_complex),
    )?;
    io::write_json(dir, "plant_mixed.json", &plant_json(&models.plant_mixed))?;
    for (file, m) in &vehicles {
        io::write_json(dir, file, &io::ride::vehicle_json(m))?;
    }

    let mut failures = Vec::new();
    let mut failed = BTreeMap::new();
    let mut designs = Vec::new();
    // The μ designs and the LQG design are independent: they run side by side on the
    // thread pool (each one's results do not depend on the scheduling), so one's
    // sequential stages (K-steps, golden-section refinements) overlap the other's work.
    // The first design reports live; the others' console lines are buffered and replayed
    // after it, in the config's order, so the console reads as a sequential run.
    // A max-performance design starts its α bisection from the LQG controller, so there
    // the LQG design runs first.
    let methods = &spec.synthesis.designs;
    let run_lqg = || {
        let t = Instant::now();
        let r = lqg_and_analyses(spec, &models);
        (r, t.elapsed().as_secs_f64())
    };
    let early_lqg = matches!(spec.synthesis.objective, Objective::MaxPerformance(_)).then(run_lqg);
    let lqg_start = early_lqg
        .as_ref()
        .and_then(|(r, _)| r.as_ref().ok())
        .map(|l| &l.0);
    let run_first = || {
        methods.first().map(|&method| {
            let mut t = BTreeMap::new();
            let r = run_mu_design(spec, &models, method, opts, console, &mut t, lqg_start);
            (method, r, t, None)
        })
    };
    let run_rest = || {
        methods
            .get(1..)
            .unwrap_or(&[])
            .par_iter()
            .map(|&method| {
                let (buffered, lines) = Console::capture();
                let quiet_opts = DesignOptions {
                    progress: false,
                    ..opts.clone()
                };
                let mut t = BTreeMap::new();
                let r = run_mu_design(
                    spec,
                    &models,
                    method,
                    &quiet_opts,
                    &buffered,
                    &mut t,
                    lqg_start,
                );
                (method, r, t, Some(lines))
            })
            .collect::<Vec<_>>()
    };
    // Scheduling: `rayon::join(a, b)` runs `a` here and queues `b`, and an idle thread
    // steals the oldest queued job. The other μ designs (on the paper's example the mixed
    // D,G–K, the longest chain) are therefore queued first, so the second core starts on
    // them at once; the LQG design, the shortest, runs after the first design on this
    // thread unless a core is free earlier. (Queued the other way round, the mixed design
    // waited for the LQG design: 1.4 s of a 6.2 s run.)
    let ((first, late_lqg), rest) = rayon::join(
        || rayon::join(run_first, || early_lqg.is_none().then(run_lqg)),
        run_rest,
    );
    for (method, result, t, lines) in first.into_iter().chain(rest) {
        if let Some(lines) = lines {
            let text = match lines.lock() {
                Ok(b) => String::from_utf8_lossy(&b).into_owned(),
                Err(poisoned) => String::from_utf8_lossy(&poisoned.into_inner()).into_owned(),
            };
            for line in text.lines() {
                console.line(line);
            }
        }
        timings.extend(t);
        match result {
            Ok(d) => {
                if d.dk.status == DkStatus::Failed {
                    failures.push(format!("{}: {}", method.name(), d.dk.reason));
                }
                if !d.reduction_skipped && d.reduction.as_ref().is_none_or(|r| r.chosen.is_none()) {
                    failures.push(format!(
                        "{}: no reduced controller of order <= {} keeps robust performance (see reduction_{}.csv)",
                        method.name(),
                        spec.reduction.max_order,
                        method.name()
                    ));
                }
                designs.push(d);
            }
            Err(e) => {
                failed.insert(
                    method.name().to_string(),
                    crate::io::summary::FailedDesign {
                        status: "failed".into(),
                        reason: e.to_string(),
                    },
                );
                failures.push(e.to_string());
            }
        }
    }
    let (lqg, lqg_seconds) = early_lqg.or(late_lqg).unwrap_or_else(run_lqg);
    timings.insert("lqg".to_string(), lqg_seconds);

    let target = spec.synthesis.mu_target;
    let mut summary = BTreeMap::new();
    let mut controllers: Vec<(String, StateSpace)> = Vec::new();
    for d in &designs {
        let name = d.method.name();
        let rp = d.own.mu_peak <= target;
        summary.insert(
            name.to_string(),
            DesignSummary {
                status: d.dk.status.to_string(),
                reason: d.dk.reason.clone(),
                robust_performance: rp,
                mu_target: target,
                mu_floor: Some(d.floor.value),
                mu_floor_omega: Some(d.floor.omega),
                iterations: d.dk.rows.clone(),
                controller_order: d.dk.controller.nstates(),
                mu_peak: d.own.mu_peak,
                mu_peak_omega: d.own.mu_peak_omega,
                mu_lower_peak: d.own.mu_lower_peak,
                mu_peak_mixed: d.mixed.mu_peak,
                mu_lower_peak_mixed: d.mixed.mu_lower_peak,
                nominal_performance_peak: d.own.nominal_performance_peak,
                robust_stability_peak: d.own.robust_stability_peak,
                robust_stability_peak_mixed: d.mixed.robust_stability_peak,
                certified: d.own.certified && d.mixed.certified,
                reduced: d.reduction.as_ref().map(|r| ReducedSummary {
                    admissibility: Some(AdmissibilityCheck {
                        models: "sampled flexible vehicles".into(),
                        count: spec.simulation.samples + crate::sim::sampled::VERTICES,
                        stability_margin: crate::sim::bump::DEFAULT_STABILITY_MARGIN,
                        nominal_ride: d.nominal_ride,
                    }),
                    ..r.summary()
                }),
                alpha: d.alpha.clone(),
                worst_case_gain: None,
                ride_budget: d.ride_budget.clone(),
            },
        );
        if d.alpha.is_some() {
            io::write_json(dir, &format!("plant_{name}.json"), &plant_json(&d.plant))?;
        }
        if let Some(r) = &d.reduction {
            atomic_write(
                &dir.join(format!("reduction_{name}.csv")),
                reduction_csv(r).as_bytes(),
            )?;
            if let Some(c) = &r.chosen {
                io::write_json(
                    dir,
                    &format!("controller_{name}_reduced.json"),
                    &controller_json(&c.controller),
                )?;
                write_discrete(
                    dir,
                    spec,
                    &format!("{name}_reduced"),
                    &c.controller,
                    &mut failures,
                )?;
            }
        }
        crate::io::tables::iterations_table(&d.dk.rows)
            .write(dir, &format!("iterations_{name}.csv"))?;
        mu_table(&d.own).write(dir, &format!("mu_{name}.csv"))?;
        if d.method != DesignMethod::Mixed {
            mu_table(&d.mixed).write(dir, &format!("mu_{name}_mixed.csv"))?;
        }
        io::write_json(
            dir,
            &format!("controller_{name}.json"),
            &controller_json(&d.dk.controller),
        )?;
        write_discrete(dir, spec, name, &d.dk.controller, &mut failures)?;
        controllers.push((name.to_string(), d.dk.controller.clone()));
        console.line(&format!(
            "{name}: controller order {}, peak mu {:.4} (lower bound {:.4}) on its own structure, {:.4} on the mixed structure; robust performance: {}",
            d.dk.controller.nstates(),
            d.own.mu_peak,
            d.own.mu_lower_peak,
            d.mixed.mu_peak,
            if rp { "yes" } else { "no" }
        ));
    }
    match lqg {
        Ok((k, h2, own, mixed)) => {
            summary.insert(
                "lqg".to_string(),
                DesignSummary {
                    status: "ok".into(),
                    reason: match spec.lqg.cost {
                        LqgCost::Paper => {
                            format!("H2-optimal output feedback, closed-loop H2 norm {h2:.4}")
                        }
                        LqgCost::Ride(_) => format!(
                            "H2-optimal ride controller of the nominal rigid car, ride cost J = {:.4} (passive ≈ 1 + pitch + 2 travel + 2 tyre weights)",
                            h2 * h2
                        ),
                    },
                    robust_performance: own.mu_peak <= target,
                    mu_target: target,
                    mu_floor: None,
                    mu_floor_omega: None,
                    iterations: Vec::new(),
                    controller_order: k.nstates(),
                    mu_peak: own.mu_peak,
                    mu_peak_omega: own.mu_peak_omega,
                    mu_lower_peak: own.mu_lower_peak,
                    mu_peak_mixed: mixed.mu_peak,
                    mu_lower_peak_mixed: mixed.mu_lower_peak,
                    nominal_performance_peak: own.nominal_performance_peak,
                    robust_stability_peak: own.robust_stability_peak,
                    robust_stability_peak_mixed: mixed.robust_stability_peak,
                    certified: own.certified && mixed.certified,
                    reduced: None,
                    alpha: None,
                    worst_case_gain: None,
                    ride_budget: None,
                },
            );
            io::write_json(dir, "controller_lqg.json", &controller_json(&k))?;
            write_discrete(dir, spec, "lqg", &k, &mut failures)?;
            mu_table(&own).write(dir, "mu_lqg.csv")?;
            mu_table(&mixed).write(dir, "mu_lqg_mixed.csv")?;
            console.line(&format!(
                "lqg: controller order {}, peak mu {:.4} on the complex structure, {:.4} on the mixed structure",
                k.nstates(),
                own.mu_peak,
                mixed.mu_peak
            ));
            controllers.insert(0, ("lqg".to_string(), k));
        }
        Err(e) => {
            // Printed once, by the final error of the run.
            failed.insert(
                "lqg".to_string(),
                crate::io::summary::FailedDesign {
                    status: "failed".into(),
                    reason: e.to_string(),
                },
            );
            failures.push(format!("lqg: {e}"));
        }
    }
    closedloop_table(spec, &models, &controllers, &omegas)?.write(dir, "closedloop.csv")?;
    // The ride effect is printed for every design, so that an idle design says so: on the
    // config's road, else on ISO 8608 class C at the config's speed.
    let level = spec.ride.level.unwrap_or_else(|| {
        console.line("ride.class not set: the ride effect below is on ISO 8608 class C");
        crate::config::RoadLevel::Class(crate::ride::RoadClass::C)
    });
    let road = spec.ride.road(level).map_err(AppError::from)?;
    let mut all = controllers.clone();
    for d in &designs {
        if let Some(c) = d.reduction.as_ref().and_then(|r| r.chosen.as_ref()) {
            all.push((format!("{}_reduced", d.method.name()), c.controller.clone()));
        }
    }
    match alpha::ride_effect_lines(spec, &models.flexible, &road, &all) {
        Ok(lines) => lines.iter().for_each(|l| console.line(l)),
        Err(e) => console.line(&format!("ride effect not computed: {e}")),
    }
    timings.insert("total".to_string(), start.elapsed().as_secs_f64());
    let summary = Summary {
        suspmu_version: env!("CARGO_PKG_VERSION").to_string(),
        run_id,
        designs: summary,
        failed,
        timings_s: timings,
    };
    io::write_json(dir, "summary.json", &summary)?;
    if opts.plots {
        write_plots(dir, console)?;
    }
    console.line(&format!(
        "wrote {} in {:.2} s",
        dir.display(),
        start.elapsed().as_secs_f64()
    ));
    if !failures.is_empty() {
        return Err(AppError::Failed(failures.join("; ")));
    }
    if opts.strict {
        let missed: Vec<String> = designs
            .iter()
            .filter(|d| d.own.mu_peak > target)
            .map(|d| {
                format!(
                    "{} (peak mu {:.4} > {target})",
                    d.method.name(),
                    d.own.mu_peak
                )
            })
            .collect();
        if !missed.is_empty() {
            return Err(AppError::Failed(format!(
                "--strict: missed the mu target: {}",
                missed.join(", ")
            )));
        }
    }
    Ok(())
}
