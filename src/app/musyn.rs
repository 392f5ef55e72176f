//! `suspmu musyn`: complex (D–K) and mixed (D,G–K) μ synthesis on any uncertain plant.
//!
//! The plant `P` is read in the JSON system format with `n_meas`, `n_ctrl` and `blocks`:
//!
//! ```text
//!   ┌ z_Δ ┐   ┌ P_ΔΔ  P_Δw  P_Δu ┐ ┌ w_Δ ┐      w_Δ = Δ_u z_Δ   (uncertainty blocks)
//!   │ z   │ = │ P_zΔ  P_zw  P_zu │ │ w   │      w   = Δ_p z     (performance block, last)
//!   └ y   ┘   └ P_yΔ  P_yw  P_yu ┘ └ u   ┘      u   = K y
//! ```
//!
//! The μ design minimises `sup_ω μ_Δ(F_l(P, K)(jω))` over stabilising `K` with
//! `Δ = diag(Δ_u, Δ_p)` by the iteration of [`crate::synth::dk`]: D–K for complex
//! structures (`--method complex` treats every real block as complex, so its scalings
//! have no G), D,G–K for structures with real blocks (`--method mixed`, Young 1996).
//! Before the iteration the controller-independent floor of [`crate::synth::floor`]
//! (Parrott's bound at each frequency, moved by real perturbations for mixed
//! structures) says whether the target is reachable at all; after it, the best
//! controller is re-analysed on the dense analysis grid ([`robust_analysis`]) and,
//! with `--reduce`, reduced by the order search of [`crate::reduce::order_search`] with
//! its μ re-verified.
//!
//! `suspmu design` runs the same iteration ([`dk_iteration`]), its settings from the config,
//! through its own wrapper (`app::design`): its floors name the half-car's causes, its
//! timings split each iteration into stages, and its α search runs one D–K run per
//! level. The two wrappers are not yet one.

use crate::analysis::robust::{robust_analysis, RobustAnalysis};
use crate::analysis::wcgain::{worst_case_gain, WorstCaseGain};
use crate::analysis::MuOptions;
use crate::app::console::{progress_bar, table_line, TABLE_HEADER};
use crate::app::{AppError, Console};
use crate::io::summary::{DesignSummary, WorstCaseGainRecord};
use crate::io::system_json::{read_system, InputError};
use crate::io::{self, SystemJson};
use crate::lti::{BlockKind, BlockStructure, Partitioned, StateSpace, StructuredPlant};
use crate::plant::{GeneralizedPlant, Structure};
use crate::reduce::order_search::ReductionSpec;
use crate::reduce::order_search::{order_search_with, OrderSearchSettings, ReductionOutcome};
use crate::reduce::Method;
use crate::synth::dk::{dk_iteration, DkObserver, DkResult, DkRow, DkSettings, DkStatus};
use crate::synth::floor::{self, Floor};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// Longest ray (in units of the normalised real parameters, `|δ| ≤ 1`) searched by the
/// mixed floor of a user plant.
pub const FLOOR_RAY_CAP: f64 = 2.0;
/// Points per decade of the default frequency grid.
pub const DEFAULT_POINTS_PER_DECADE: f64 = 20.0;
/// Most points of the default frequency grid.
pub const MAX_DEFAULT_POINTS: usize = 200;
/// Lowest frequency of the default grid relative to the fastest plant pole.
pub const MIN_GRID_SPAN: f64 = 1e-7;
/// The default grid reaches a decade beyond the slowest and fastest plant poles.
pub const GRID_MARGIN: f64 = 10.0;
/// Largest number of grid points accepted.
pub const MAX_POINTS: usize = 2000;
/// Highest D/G fit order accepted.
pub const MAX_FIT_ORDER: usize = 12;
/// Most fit rounds per iteration accepted.
pub const MAX_REFIT_ROUNDS: usize = 20;

/// How the real blocks are treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MusynMethod {
    /// Every real block treated as complex; D–K with D-scalings only.
    Complex,
    /// Real blocks kept real; D,G–K.
    Mixed,
}

impl MusynMethod {
    /// The method's name in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            Self::Complex => "complex",
            Self::Mixed => "mixed",
        }
    }
}

/// A μ-synthesis problem and its settings.
#[derive(Debug, Clone)]
pub struct MusynRequest {
    /// The structure used in the design.
    pub method: MusynMethod,
    /// Iteration settings (grid, target, limits).
    pub settings: DkSettings,
    /// Controller reduction, if any.
    pub reduction: Option<ReductionSpec>,
    /// Show a progress bar.
    pub progress: bool,
    /// Longest ray of the mixed floor's search, in units of the normalised real
    /// parameters ([`FLOOR_RAY_CAP`] for a user plant).
    pub floor_ray_cap: f64,
}

/// The outcome of [`run_musyn`].
#[derive(Debug, Clone)]
pub struct MusynOutcome {
    /// The controller-independent floor on the design's structure (`None` for a structure
    /// without a performance block).
    pub floor: Option<Floor>,
    /// The iteration.
    pub dk: DkResult,
    /// The final analysis of the best controller on the analysis grid.
    pub analysis: RobustAnalysis,
    /// The same on the plant's own structure with real blocks kept real (equal to
    /// `analysis` for a mixed design or a structure without real blocks).
    pub analysis_mixed: RobustAnalysis,
    /// The order search, if asked for.
    pub reduction: Option<ReductionOutcome>,
    /// Bounds on the best controller's worst-case gain over the plant's own structure
    /// (real blocks real; `None` without a performance block), or why there are none.
    pub worst_case_gain: Option<Result<WorstCaseGain, String>>,
}

/// The structure a method designs for: `Complex` turns real blocks into complex ones of
/// the same size (a repeated real `δI` into a repeated complex one).
pub fn design_structure(blocks: &BlockStructure, method: MusynMethod) -> BlockStructure {
    match method {
        MusynMethod::Mixed => blocks.clone(),
        MusynMethod::Complex => blocks.reals_as_complex(),
    }
}

/// Streams the iteration table to the console.
struct TableObserver<'a> {
    console: &'a Console,
    bar: indicatif::ProgressBar,
    name: String,
}

impl DkObserver for TableObserver<'_> {
    fn iteration_started(&mut self, iteration: usize) {
        self.bar
            .set_message(format!("{}: iteration {iteration}", self.name));
        self.bar.set_position(iteration as u64 - 1);
    }
    fn row(&mut self, r: &DkRow) {
        self.bar.suspend(|| self.console.line(&table_line(r)));
    }
}

/// Runs one μ design on `plant` (its blocks already the design's structure): floor, D–K or
/// D,G–K with the table streamed to `console`, the final analysis of the best controller
/// on `analysis_grid`, and the optional order search. `name` prefixes the console lines
/// and the timing keys (`<name>_floor`, `<name>_synthesis`, `<name>_analysis`,
/// `<name>_reduction`). With `mixed_blocks` (the structure with its real blocks kept
/// real, for a complex design) the best controller is also analysed on it.
///
/// # Errors
/// [`AppError::Failed`] if the iteration leaves no iterate or the best controller's
/// analysis fails; [`AppError::Internal`] if the structure does not fit the plant.
pub fn run_musyn(
    name: &str,
    plant: &StructuredPlant,
    mixed_blocks: Option<&BlockStructure>,
    req: &MusynRequest,
    analysis_grid: &[f64],
    console: &Console,
    timings: &mut BTreeMap<String, f64>,
) -> Result<MusynOutcome, AppError> {
    let target = req.settings.mu_target;
    let t = Instant::now();
    let has_perf = plant
        .blocks()
        .blocks
        .last()
        .is_some_and(|b| b.kind == BlockKind::Full);
    let fl = if !has_perf {
        None
    } else if plant.blocks().has_real() {
        Some(floor::mixed_floor(plant, analysis_grid, req.floor_ray_cap))
    } else {
        Some(floor::nominal_floor(plant, analysis_grid))
    }
    .transpose()
    .map_err(|e| AppError::Internal(format!("{name}: floor: {e}")))?;
    timings.insert(format!("{name}_floor"), t.elapsed().as_secs_f64());
    if let Some(f) = &fl {
        console.line(&format!(
            "{name}: controller-independent floor mu >= {:.4} at {:.4} rad/s",
            f.value, f.omega
        ));
        if f.value > target {
            console.line(&format!(
                "{name}: the mu target {target} is impossible: no controller can bring peak mu below {:.4} (at {:.4} rad/s)",
                f.value, f.omega
            ));
        }
    }
    console.line(&format!(
        "{} iteration ({name}):\n{TABLE_HEADER}",
        if plant.blocks().has_real() && req.settings.use_g {
            "D,G-K"
        } else {
            "D-K"
        }
    ));
    let mut obs = TableObserver {
        console,
        bar: progress_bar(req.progress, req.settings.max_iterations as u64),
        name: name.to_string(),
    };
    // As in `design`: an iterate within the stall tolerance of the floor ends the
    // iteration (no controller can improve it by more).
    let mut settings = req.settings.clone();
    settings.mu_floor = fl.as_ref().map(|f| f.value);
    let t = Instant::now();
    let mut dk = dk_iteration(plant, &settings, &mut obs)
        .map_err(|e| AppError::Failed(format!("{name}: {e}")))?;
    obs.bar.finish_and_clear();
    timings.insert(format!("{name}_synthesis"), t.elapsed().as_secs_f64());
    console.line(&format!(
        "{name}: {} — best iteration {} with peak mu {:.4}",
        dk.reason,
        dk.best + 1,
        dk.mu_peak()
    ));
    let t = Instant::now();
    // The floor's frequency joins the analysis (as in `design`): the certified peak is then
    // never below the floor.
    let mut grid = analysis_grid.to_vec();
    grid.extend(fl.as_ref().map(|f| f.omega));
    grid.sort_by(f64::total_cmp);
    let analysis_grid = &grid[..];
    let analysis = robust_analysis(plant.sys(), plant.blocks(), &dk.controller, analysis_grid)
        .map_err(|e| AppError::from(e).context(name))?;
    let analysis_mixed = match mixed_blocks.filter(|b| *b != plant.blocks()) {
        Some(b) => robust_analysis(plant.sys(), b, &dk.controller, analysis_grid)
            .map_err(|e| AppError::from(e).context(format!("{name} on the mixed structure")))?,
        None => analysis.clone(),
    };
    timings.insert(format!("{name}_analysis"), t.elapsed().as_secs_f64());
    let t = Instant::now();
    let worst_case_gain = has_perf.then(|| {
        let structure = mixed_blocks.unwrap_or(plant.blocks());
        plant
            .plant()
            .lft_lower(&dk.controller)
            .map_err(|e| e.to_string())
            .and_then(|cl| {
                worst_case_gain(&cl, structure, analysis_grid, &MuOptions::default())
                    .map_err(|e| e.to_string())
            })
    });
    timings.insert(format!("{name}_worst_case_gain"), t.elapsed().as_secs_f64());
    match &worst_case_gain {
        Some(Ok(w)) => console.line(&format!(
            "{name}: worst-case gain over the uncertainty between {:.4} and {:.4} (upper bound at {:.4} rad/s; nominal {:.4})",
            w.lower, w.upper, w.upper_omega, w.nominal
        )),
        Some(Err(e)) => console.line(&format!("{name}: worst-case gain: {e}")),
        None => {}
    }
    let (status, reason) = crate::app::verdict::reconcile(
        dk.status,
        &dk.reason,
        robust_performance(&analysis, target),
        analysis.mu_peak,
        analysis.mu_peak_omega,
        target,
    );
    if status != dk.status {
        console.line(&format!("{name}: status {status}: {reason}"));
        (dk.status, dk.reason) = (status, reason);
    }
    let t = Instant::now();
    let reduction = match &req.reduction {
        None => None,
        Some(spec) => {
            let mut spec = spec.clone();
            spec.max_order = spec
                .max_order
                .min(dk.controller.nstates().saturating_sub(1))
                .max(1);
            let structure = if plant.blocks().has_real() {
                Structure::Mixed
            } else {
                Structure::Complex
            };
            let gp = GeneralizedPlant {
                plant: plant.clone(),
                structure,
            };
            match order_search_with(
                &gp,
                &dk.controller,
                analysis.mu_peak,
                &spec,
                analysis_grid,
                target,
                &OrderSearchSettings {
                    deadline: req.settings.deadline,
                    ..OrderSearchSettings::default()
                },
            ) {
                Ok(r) => {
                    match &r.chosen {
                        Some(c) => console.line(&format!(
                            "{name}: reduced controller of order {} ({:?}), peak mu {:.4} re-verified",
                            c.order, c.method, c.verification.mu_rp
                        )),
                        None => console.line(&format!(
                            "{name}: no reduced order up to {} keeps robust performance ({:?})",
                            spec.max_order, r.status
                        )),
                    }
                    Some(r)
                }
                Err(e) => {
                    console.line(&format!("{name}: reduction failed: {e}"));
                    None
                }
            }
        }
    };
    timings.insert(format!("{name}_reduction"), t.elapsed().as_secs_f64());
    Ok(MusynOutcome {
        floor: fl,
        dk,
        analysis,
        analysis_mixed,
        reduction,
        worst_case_gain,
    })
}

/// Robust performance of a final analysis: every bound certified and peak μ at most the
/// target.
fn robust_performance(a: &RobustAnalysis, target: f64) -> bool {
    a.certified && a.mu_peak <= target
}

/// Options of the `musyn` command, resolved from its arguments.
#[derive(Debug, Clone)]
pub struct MusynArgs {
    /// The plant file.
    pub plant: PathBuf,
    /// Structure treatment.
    pub method: MusynMethod,
    /// A block structure overriding the file's (`--blocks`: JSON text or a file).
    pub blocks: Option<String>,
    /// Iteration limit.
    pub max_iterations: Option<usize>,
    /// Highest D/G fit order.
    pub fit_order: Option<usize>,
    /// μ target.
    pub mu_target: Option<f64>,
    /// `Some(None)`: reduce to the smallest order keeping robust performance;
    /// `Some(Some(r))`: to order `r`.
    pub reduce: Option<Option<usize>>,
    /// Relative improvement counted as a stall.
    pub stall_tolerance: Option<f64>,
    /// Relative tolerance of the fitted scalings' bound ([`DkSettings::refit_tolerance`]).
    pub fit_tolerance: Option<f64>,
    /// [`DkSettings::fit_level_floor`].
    pub fit_level: Option<f64>,
    /// Fit rounds per iteration.
    pub refit_rounds: Option<usize>,
    /// Lowest grid frequency.
    pub omega_min: Option<f64>,
    /// Highest frequency.
    pub omega_max: Option<f64>,
    /// Grid points.
    pub points: Option<usize>,
    /// A controller file to start the iteration from (`--initial-controller`).
    pub initial_controller: Option<PathBuf>,
    /// Restart a mixed run that ends above the target from the complex D–K
    /// ([`DkSettings::complex_restart`]; `--no-restart` clears it).
    pub restart: bool,
    /// Polish the best controller of a run on complex blocks that ends above the target
    /// ([`DkSettings::controller_polish`]; `--no-polish` clears it).
    pub polish: bool,
    /// Output folder.
    pub out: PathBuf,
    /// Print the summary as JSON on stdout.
    pub json: bool,
    /// Write plot_mu.svg and plot_iterations.svg.
    pub plots: bool,
    /// Show a progress bar.
    pub progress: bool,
    /// The time limit (`--time-limit`), see [`DkSettings::deadline`].
    pub deadline: Option<Instant>,
}

/// `summary.json` of `musyn`.
#[derive(Debug, Clone, Serialize)]
pub struct MusynSummary {
    /// The program that wrote it.
    pub suspmu_version: String,
    /// The plant file.
    pub plant: String,
    /// `complex` or `mixed`.
    pub method: MusynMethod,
    /// The design's record under its method's name, in the schema of `design`'s
    /// per-design entries.
    pub designs: BTreeMap<String, DesignSummary>,
    /// Wall time per stage [s] (the only field that changes between identical runs).
    pub timings_s: BTreeMap<String, f64>,
}

fn input_error(e: InputError) -> AppError {
    AppError::BadInput(e.to_string())
}

/// The default grid: a decade below the slowest and above the fastest plant pole (span at
/// most `1/MIN_GRID_SPAN`), [`DEFAULT_POINTS_PER_DECADE`] points per decade up to
/// [`MAX_DEFAULT_POINTS`].
pub fn default_grid(sys: &StateSpace) -> (f64, f64, usize) {
    let mags: Vec<f64> = sys
        .poles()
        .iter()
        .map(|p| p.norm())
        .filter(|m| *m > 0.0 && m.is_finite())
        .collect();
    let hi = mags.iter().copied().fold(0.0, f64::max);
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min);
    if hi <= 0.0 || !lo.is_finite() {
        return (1e-2, 1e2, 81);
    }
    let w_max = 10f64.powf((hi * GRID_MARGIN).log10().ceil());
    let w_min = 10f64
        .powf((lo / GRID_MARGIN).log10().floor())
        .max(w_max * MIN_GRID_SPAN);
    let decades = (w_max / w_min).log10();
    let points =
        ((decades * DEFAULT_POINTS_PER_DECADE).round() as usize + 1).min(MAX_DEFAULT_POINTS);
    (w_min, w_max, points)
}

/// Log-spaced grid of `n ≥ 2` points from `a` to `b`.
fn logspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    let (la, lb) = (a.log10(), b.log10());
    (0..n)
        .map(|i| 10f64.powf(la + (lb - la) * i as f64 / (n - 1) as f64))
        .collect()
}

/// `suspmu musyn`.
///
/// # Errors
/// [`AppError::BadInput`] for a malformed plant, blocks or options (nothing written);
/// [`AppError::Failed`] if the synthesis fails (the best iterate is written when there is
/// one); [`AppError::Output`] if the folder cannot be written.
pub fn musyn_command(args: &MusynArgs, console: &Console) -> Result<(), AppError> {
    let file = read_system(&args.plant).map_err(input_error)?;
    let src = args.plant.display().to_string();
    let (n_meas, n_ctrl) = file
        .json
        .plant_partition(&file.sys, &src)
        .map_err(|e| AppError::BadInput(e.to_string()))?;
    let file_blocks = file.json.blocks.clone();
    let blocks = match &args.blocks {
        Some(b) => crate::io::mu_matrix::parse_blocks_arg(b).map_err(input_error)?,
        None => file_blocks.ok_or_else(|| {
            AppError::BadInput(format!(
                "{src}: field 'blocks': missing; musyn needs the uncertainty and performance blocks (or --blocks)"
            ))
        })?,
    };
    let partitioned = Partitioned::new(file.sys.clone(), n_meas, n_ctrl)
        .map_err(|e| AppError::BadInput(format!("{src}: {e}")))?;
    let design_blocks = design_structure(&blocks, args.method);
    let plant = StructuredPlant::new(partitioned, design_blocks)
        .map_err(|e| AppError::BadInput(format!("{src}: field 'blocks': {e}")))?;
    let (dmin, dmax, dn) = default_grid(&file.sys);
    let w_min = args.omega_min.unwrap_or(dmin);
    let w_max = args.omega_max.unwrap_or(dmax);
    let points = args.points.unwrap_or(dn);
    if !(w_min > 0.0 && w_min.is_finite() && w_max.is_finite() && w_max > w_min) {
        return Err(AppError::BadInput(format!(
            "--omega-min {w_min} and --omega-max {w_max}: need 0 < omega-min < omega-max"
        )));
    }
    if !(2..=MAX_POINTS).contains(&points) {
        return Err(AppError::BadInput(format!(
            "--points {points}: must be in 2..={MAX_POINTS}"
        )));
    }
    let grid = logspace(w_min, w_max, points);
    let mut settings = DkSettings::new(grid.clone());
    settings.use_g = args.method == MusynMethod::Mixed;
    settings.complex_restart = args.restart;
    settings.controller_polish = args.polish;
    settings.deadline = args.deadline;
    if let Some(n) = args.max_iterations {
        if n == 0 {
            return Err(AppError::BadInput(
                "--max-iterations must be at least 1".into(),
            ));
        }
        settings.max_iterations = n;
    }
    if let Some(k) = args.fit_order {
        if !(1..=MAX_FIT_ORDER).contains(&k) {
            return Err(AppError::BadInput(format!(
                "--fit-order {k}: must be in 1..={MAX_FIT_ORDER}"
            )));
        }
        settings.max_fit_order = k;
    }
    if let Some(t) = args.stall_tolerance {
        if !(0.0..1.0).contains(&t) {
            return Err(AppError::BadInput(format!(
                "--stall-tolerance {t}: must be in [0, 1)"
            )));
        }
        settings.stall_tolerance = t;
    }
    if let Some(t) = args.fit_tolerance {
        if !(t > 0.0 && t < 1.0) {
            return Err(AppError::BadInput(format!(
                "--fit-tolerance {t}: must be in (0, 1)"
            )));
        }
        settings.refit_tolerance = t;
    }
    if let Some(f) = args.fit_level {
        if !(0.0..=1.0).contains(&f) {
            return Err(AppError::BadInput(format!(
                "--fit-level {f}: must be in [0, 1]"
            )));
        }
        settings.fit_level_floor = f;
    }
    if let Some(r) = args.refit_rounds {
        if !(1..=MAX_REFIT_ROUNDS).contains(&r) {
            return Err(AppError::BadInput(format!(
                "--refit-rounds {r}: must be in 1..={MAX_REFIT_ROUNDS}"
            )));
        }
        settings.refit_rounds = r;
    }
    if let Some(t) = args.mu_target {
        if !(t > 0.0 && t.is_finite()) {
            return Err(AppError::BadInput(format!(
                "--mu-target {t}: must be a positive number"
            )));
        }
        settings.mu_target = t;
    }
    if let Some(path) = &args.initial_controller {
        let k = read_system(path).map_err(input_error)?.sys;
        if k.ninputs() != n_meas || k.noutputs() != n_ctrl {
            return Err(AppError::BadInput(format!(
                "--initial-controller {}: {} inputs and {} outputs, the plant has n_meas = {n_meas} and n_ctrl = {n_ctrl}",
                path.display(),
                k.ninputs(),
                k.noutputs()
            )));
        }
        settings.initial_controller = Some(k);
    }
    let reduction = args.reduce.map(|order| ReductionSpec {
        methods: vec![Method::Balanced, Method::Hankel],
        max_order: crate::io::system_json::MAX_STATES,
        order,
    });
    let req = MusynRequest {
        method: args.method,
        settings,
        reduction,
        progress: args.progress,
        floor_ray_cap: FLOOR_RAY_CAP,
    };
    let analysis = crate::app::verdict::analysis_grid(&grid, "--points");
    let structures = if args.method == MusynMethod::Complex && blocks.has_real() {
        2
    } else {
        1
    };
    let mut req = req;
    req.settings.after_sweeps =
        crate::app::verdict::final_analysis_sweeps(grid.len(), analysis.omegas.len(), structures);
    io::ensure_dir(&args.out)?;
    if let Some(w) = &analysis.warning {
        console.line(w);
    }
    let mut timings = BTreeMap::new();
    let name = args.method.name();
    let out = run_musyn(
        name,
        &plant,
        Some(&blocks),
        &req,
        &analysis.omegas,
        console,
        &mut timings,
    )?;
    write_outputs(args, &out, &req, timings)?;
    console.line(&format!(
        "{name}: controller order {}, peak mu {:.4} (lower bound {:.4}); robust performance: {}",
        out.dk.controller.nstates(),
        out.analysis.mu_peak,
        out.analysis.mu_lower_peak,
        if robust_performance(&out.analysis, req.settings.mu_target) {
            "yes"
        } else {
            "no"
        }
    ));
    if out.dk.status == DkStatus::Failed {
        return Err(AppError::Failed(format!(
            "{name}: {} (the best iterate is written)",
            out.dk.reason
        )));
    }
    Ok(())
}

fn record(out: &MusynOutcome, req: &MusynRequest) -> DesignSummary {
    let (a, m) = (&out.analysis, &out.analysis_mixed);
    DesignSummary {
        status: out.dk.status.to_string(),
        reason: out.dk.reason.clone(),
        robust_performance: robust_performance(a, req.settings.mu_target),
        mu_target: req.settings.mu_target,
        mu_floor: out.floor.as_ref().map(|f| f.value),
        mu_floor_omega: out.floor.as_ref().map(|f| f.omega),
        iterations: out.dk.rows.clone(),
        controller_order: out.dk.controller.nstates(),
        mu_peak: a.mu_peak,
        mu_peak_omega: a.mu_peak_omega,
        mu_lower_peak: a.mu_lower_peak,
        mu_peak_mixed: m.mu_peak,
        mu_lower_peak_mixed: m.mu_lower_peak,
        nominal_performance_peak: a.nominal_performance_peak,
        robust_stability_peak: a.robust_stability_peak,
        robust_stability_peak_mixed: m.robust_stability_peak,
        certified: a.certified && m.certified,
        reduced: out.reduction.as_ref().map(|r| r.summary()),
        alpha: None,
        worst_case_gain: out.worst_case_gain.as_ref().map(|w| match w {
            Ok(b) => WorstCaseGainRecord::Bounds(b.clone()),
            Err(e) => WorstCaseGainRecord::NotAvailable { reason: e.clone() },
        }),
        ride_budget: None,
    }
}

fn write_outputs(
    args: &MusynArgs,
    out: &MusynOutcome,
    req: &MusynRequest,
    timings: BTreeMap<String, f64>,
) -> Result<(), AppError> {
    let dir = &args.out;
    io::write_json(
        dir,
        "controller.json",
        &SystemJson::from_system(&out.dk.controller),
    )?;
    if let Some(r) = &out.reduction {
        io::atomic_write(
            &dir.join("reduction.csv"),
            crate::app::reduction::reduction_csv(r).as_bytes(),
        )?;
    }
    if let Some(c) = out.reduction.as_ref().and_then(|r| r.chosen.as_ref()) {
        io::write_json(
            dir,
            "controller_reduced.json",
            &SystemJson::from_system(&c.controller),
        )?;
    }
    crate::io::tables::iterations_table(&out.dk.rows).write(dir, "iterations.csv")?;
    crate::io::tables::mu_table(&out.analysis).write(dir, "mu.csv")?;
    let summary = MusynSummary {
        suspmu_version: env!("CARGO_PKG_VERSION").to_string(),
        plant: args.plant.display().to_string(),
        method: args.method,
        designs: BTreeMap::from([(args.method.name().to_string(), record(out, req))]),
        timings_s: timings,
    };
    io::write_json(dir, "summary.json", &summary)?;
    if args.plots {
        let value = serde_json::to_value(&summary)
            .map_err(|e| AppError::Internal(format!("summary: {e}")))?;
        let figures = crate::report::figures::musyn_figures(dir, &value)
            .map_err(|e| AppError::Internal(format!("plots: {e}")))?;
        for (file, fig) in figures {
            io::atomic_write(&dir.join(file), fig.to_svg().as_bytes())?;
        }
    }
    if args.json {
        let text = serde_json::to_string_pretty(&summary)
            .map_err(|e| AppError::Internal(format!("summary: {e}")))?;
        println!("{text}");
    }
    Ok(())
}
