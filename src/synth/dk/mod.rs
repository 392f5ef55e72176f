//! μ synthesis by D–K iteration (complex structures) and D,G–K iteration (mixed
//! structures).
//!
//! Each iteration `i`:
//!
//! 1. **K-step**: H∞ synthesis on the scaled plant. Iteration 1 uses `D = I, G = 0`, so
//!    its controller has the plant's order. Later iterations use `P_D = D P D⁻¹` (D–K) or
//!    `P_DG` with `F_l(P_DG, K) = (D F_l(P, K) D⁻¹/β − G_h) G_s` (D,G–K; Young 1996, and
//!    [`super::scale`]); with G-scales the K-step searches the smallest level `β` at which
//!    `γ ≤ 1` ([`BETA_BISECTIONS`], the note reports it), since `P_DG` is not homogeneous
//!    in `β`. The K-steps run `hinfsyn` without its warm-started Riccati retries
//!    ([`HinfOptions::warm_start`]): on the paper's example they let iteration 3's G-scaled
//!    K-step succeed, and its controller took over the fitted scalings' lightly damped pair
//!    at 0.0105 rad/s (a decade below the grid, where a polished root may lie), a pole at
//!    −2.1·10⁻⁴ ± 0.0105j, for a peak μ of 1.03972. The sign-function retry of a failed
//!    Schur solve ([`crate::linalg::care_sign`]) does run.
//! 2. **Analysis**: the *unscaled* closed loop `M = F_l(P, K)` is swept with the certified
//!    μ upper bound of [`crate::analysis::mu`] on the design's own structure; its peak is
//!    the table's "Peak μ value".
//! 3. **Fit**, to the objective rather than to the data: per block, the frequency-wise
//!    scaling `d_i(ω)` is fitted by a stable minimum-phase transfer function and, for real
//!    blocks, `g_i(ω)` (converted to the common level `β = (1 + beta_margin)·μ̄_peak`) by
//!    `G_h`, `G_s`, with weights from the sensitivity of `Γ(ω)` to each datum; the fits
//!    are then judged by `max_ω Γ_fit(ω)` of the *current* closed loop (the `γ` the
//!    current controller reaches on the next scaled plant), refitted with Lawson-style
//!    weights where it is exceeded; the polish and the choice among candidates take that
//!    maximum also at `ω = 0` and half a decade and a decade beyond the grid's ends
//!    (`scalings::check_frequencies`), where a fit is otherwise free to rise: on the
//!    paper's example a set of grid bound 1.0002 left the current controller at 1.72
//!    at 0.0105 rad/s, and that iteration's K-step was lost. Candidates whose bound still misses the peak level
//!    are *polished*: their poles, zeros and G numerators are optimised against
//!    `max_ω Γ_fit(ω)` itself ([`super::polish`]), and for mixed structures a G-scaled
//!    set is also polished from the polished D-scales with `G = 0` (so it is never worse
//!    than D alone). The best candidate (with or without its G-scales, or the previous
//!    iteration's G-scaled set) is used. The row's note states
//!    that bound (`fit bound`, in μ units), the bounds of the best candidate with and
//!    without G-scales and the peak μ they were fitted to, and every fallback: a G fit
//!    that fails, or a G-scaled K-step that fails, falls back to `G = 0` for that
//!    iteration.
//! 4. **Safeguard**: the fit bound is only checked on the current closed loop, so a
//!    K-step can still make peak μ regress. When the new peak exceeds the best so far by
//!    more than [`REGRESSION_TOLERANCE`], the K-step is retried with the best candidate
//!    of the other kind (D only instead of D and G, or the reverse) and the smaller peak
//!    is kept; the note records both. If the kept peak (after the retry, when there is
//!    another kind to retry with) still exceeds the best by more than
//!    [`REGRESSION_TOLERANCE`], the iteration stops (stalled) at the best iterate: the
//!    next scalings would be fitted to a worse closed loop than the best one's.
//!
//! The iteration stops when peak μ reaches the target, when it improves by less than the
//! stall tolerance (relative) on two consecutive iterations, after such a regression,
//! when it is within the stall tolerance of a known controller-independent floor
//! ([`DkSettings::mu_floor`]: no controller can improve it by more), at the iteration
//! limit, at a deadline, or when a K-step fails; the best iterate is returned with a status naming which. An iterate that
//! reaches the target but fails the observer's admissibility test
//! ([`DkObserver::admissible`]) does not stop the iteration.
//!
//! Layout: this module holds the settings, the table and the iteration; `scalings` the
//! fit step (the D,G fits, their bound and the polish), `kstep` the K-step on the scaled
//! plant with its β search.
//!
//! References: Balas, Doyle, Glover, Packard & Smith, *μ-Analysis and Synthesis
//! Toolbox* (1991); Young, "Controller design with real parametric uncertainty", Int. J.
//! Control 65(3), 1996; Gáspár, Szászi & Bokor §3.

use super::hinf::{hinfsyn, HinfOptions};
use crate::analysis::mu::{mu_sweep, MuOptions, MuSweep, SweepOptions};
use crate::lti::{FrequencyEvaluator, StateSpace, StructuredPlant};
use std::time::Instant;

pub mod kpolish;
mod kstep;
mod scalings;

use kstep::scaled_k_step;
use scalings::{check_frequencies, fit_scalings, CheckPoints, Scalings};

/// Settings of a D–K / D,G–K run. Defaults are the named constants below.
#[derive(Debug, Clone)]
pub struct DkSettings {
    /// Stop when peak μ ≤ this ([`DEFAULT_MU_TARGET`]).
    pub mu_target: f64,
    /// Iteration limit ([`DEFAULT_MAX_ITERATIONS`]).
    pub max_iterations: usize,
    /// Relative improvement of peak μ counted as a stall ([`DEFAULT_STALL_TOLERANCE`]).
    pub stall_tolerance: f64,
    /// Frequency grid of the μ sweeps [rad/s].
    pub omegas: Vec<f64>,
    /// Highest order of a fitted D or G scaling ([`DEFAULT_MAX_FIT_ORDER`]).
    pub max_fit_order: usize,
    /// Relative tolerance of each K-step's γ bisection ([`DEFAULT_GAMMA_TOLERANCE`]).
    pub gamma_tolerance: f64,
    /// Use G-scalings on real blocks (D,G–K); ignored for structures without real blocks.
    pub use_g: bool,
    /// Settings of the μ sweeps.
    pub sweep: SweepOptions,
    /// The time limit (status `TimeLimit`). An iteration after the first starts only if
    /// it is predicted to end, with the caller's final work ([`DkSettings::after_sweeps`]),
    /// by this instant: the prediction is the previous iteration's duration plus
    /// `after_sweeps` times its μ sweep's; an iteration fits its scalings only if the next
    /// one is predicted to end in time too (its K-step and sweep as long as the present
    /// one's, two fits as long as the last one). Its μ sweeps start no frequency after it (the
    /// unfinished iteration is dropped, the best iterate kept). The first iteration always
    /// runs to the end: without it there is no controller.
    pub deadline: Option<Instant>,
    /// The work the caller does after the iteration (final analyses), in units of one
    /// iteration's μ sweep; reserved before the deadline (default `0`).
    pub after_sweeps: f64,
    /// The G-scales are fitted at `β = (1 + beta_margin)·μ̄_peak`
    /// ([`DEFAULT_BETA_MARGIN`]).
    pub beta_margin: f64,
    /// Most fit rounds per iteration ([`DEFAULT_REFIT_ROUNDS`]).
    pub refit_rounds: usize,
    /// Stop refitting when the fitted scalings' bound on the current closed loop is within
    /// this relative margin of the data's ([`DEFAULT_REFIT_TOLERANCE`]).
    pub refit_tolerance: f64,
    /// A controller-independent lower bound of peak μ (e.g. [`super::floor`]), if known:
    /// the iteration stops (status `Stalled`) once peak μ is within the stall tolerance of
    /// it, since no controller can then improve peak μ by more than that tolerance.
    pub mu_floor: Option<f64>,
    /// Fit level relative to the data: at each frequency the fits must keep
    /// `Γ_fit(ω) ≤ (1 + refit_tolerance)·max(Γ_data(ω), fit_level_floor)`, where
    /// `Γ_data(ω) = μ̄(ω)/β ≤ 1` is the data's own value. `1` asks only for the peak
    /// level everywhere ([`DEFAULT_FIT_LEVEL_FLOOR`]); smaller values keep the scaled
    /// closed loop below the peak where μ̄ is, which leaves the next K-step room to lower
    /// the peak.
    pub fit_level_floor: f64,
    /// Warm start: iteration 1 analyses this controller (`u = K y`, it must stabilise the
    /// plant) instead of the H∞ design on the unscaled plant, and its μ scalings start
    /// the iteration; its row's `γ` is `‖F_l(P, K)‖∞`. `None`: the cold start above.
    pub initial_controller: Option<StateSpace>,
    /// Polish fitted scalings whose bound misses the level against the bound itself
    /// ([`super::polish`]; default `true`).
    pub polish: bool,
    /// Restart a D,G–K run that ends above the target from the complex D–K
    /// ([`dk_iteration`], "Restart"; default `true`).
    pub complex_restart: bool,
    /// Polish the best controller of a run that ends above the target
    /// ([`dk_iteration`], "Controller polish"; default `true`).
    pub controller_polish: bool,
    /// Largest relative excess `(μ_best − target)/target` of a run whose best controller
    /// is polished (default `None`: every run above the target). A polish lowers the
    /// certified peak by a few percent (1.4–9 % on the ride config's α trials, 8.5 % on
    /// the distillation column), so a probe of a performance-level bisection further above
    /// its level would not reach it and is answered without one.
    pub controller_polish_reach: Option<f64>,
    /// Stop a run above the target once the target is out of reach at its best rate so
    /// far: from iteration 2 on, when the relative gap `(μ_best − target)/μ_best`
    /// exceeds the largest relative improvement of the best peak seen in one iteration
    /// times the iterations left (default `false`; the probes of a performance-level
    /// bisection use it, where a level the run cannot reach is an answer, not a failure).
    pub stop_out_of_reach: bool,
}

/// Cap on the real-block G scalings of the μ sweeps inside the iteration. The optimal G of
/// a real channel that hardly matters at some frequency is unbounded; such G data (seen up
/// to 3·10⁴ between 5 and 10 rad/s on the paper's mixed plant) cannot be fitted by a
/// low-order G(s) and spoil the scaled plant. Capped G's cost nothing measurable in the
/// bound (the final analysis uses unbounded G).
pub const DK_G_MAX: f64 = 1e3;
/// Default μ target.
pub const DEFAULT_MU_TARGET: f64 = 1.0;
/// Default iteration limit.
pub const DEFAULT_MAX_ITERATIONS: usize = 8;
/// Default stall tolerance.
pub const DEFAULT_STALL_TOLERANCE: f64 = 0.005;
/// Default highest fit order.
pub const DEFAULT_MAX_FIT_ORDER: usize = 4;
/// Default γ tolerance of the K-steps.
pub const DEFAULT_GAMMA_TOLERANCE: f64 = 1e-4;
/// Bisection steps of the sensitivity of `Γ` to one datum.
pub const SENSITIVITY_BISECTIONS: usize = 8;
/// Rungs below `SENSITIVITY_MAX_LOG_STEP` of the sensitivity ladder (factors of 2).
pub const SENSITIVITY_LADDER: usize = 10;
/// Largest step (natural-log units for `d`, relative for `g`) the sensitivity looks at.
pub const SENSITIVITY_MAX_LOG_STEP: f64 = 4.0;
/// Smallest allowed step: bounds the fit weights.
pub const SENSITIVITY_MIN_STEP: f64 = 1e-3;
/// Default relative margin of `β` over the current peak for the G-scales: 0, the level of
/// Young (1996) and of the paper §3 (β* = the current peak). A margin makes the K-step
/// aim above what the current controller already certifies; on the paper's mixed plant
/// 0.02 stalled at 1.053, 0 reaches the floor 1.040.
pub const DEFAULT_BETA_MARGIN: f64 = 0.0;
/// Default number of fit rounds per iteration.
pub const DEFAULT_REFIT_ROUNDS: usize = 2;
/// Default relative tolerance of the fitted scalings' bound.
pub const DEFAULT_REFIT_TOLERANCE: f64 = 0.02;
/// Default [`DkSettings::fit_level_floor`]: the peak level everywhere.
pub const DEFAULT_FIT_LEVEL_FLOOR: f64 = 1.0;
/// Exponent of the Lawson-style weight update of the refits.
pub const REFIT_WEIGHT_EXPONENT: f64 = 2.0;
/// Largest ratio `Γ_fit/τ` counted by one weight update.
pub const REFIT_WEIGHT_STEP: f64 = 4.0;
/// A K-step whose closed loop has a peak μ above the best so far by more than this
/// (relative) is retried with the other candidate scalings (D only instead of D and G, or
/// the reverse), and the better of the two is kept; the row's note says so.
pub const REGRESSION_TOLERANCE: f64 = 0.05;
/// Factor by which the K-step's β search (`kstep::beta_search`) widens its bracket.
pub const BETA_WIDEN: f64 = 1.25;
/// Most widening steps of the K-step's β search.
pub const BETA_WIDEN_STEPS: usize = 6;
/// Most trials of the K-step's β search above `β₀` before it gives up (γ₀ > 1).
pub const BETA_UP_STEPS: usize = 2;
/// Bisections of the K-step's β bracket (each halves its logarithmic width).
pub const BETA_BISECTIONS: usize = 4;
/// Most controller-polish rounds of a mixed run ([`dk_iteration`], "Controller polish"),
/// each at the level of the previous round's certified peak.
pub const MIXED_POLISH_ROUNDS: usize = 3;
/// Order (`deg d`) of the G-scales polished from `G = 0` next to the polished D-scales
/// ([`super::polish::fresh_g`]).
pub const NEW_G_ORDER: usize = 2;

impl DkSettings {
    /// Default settings on a frequency grid.
    pub fn new(omegas: Vec<f64>) -> Self {
        let mut sweep = SweepOptions {
            lower: false,
            ..SweepOptions::default()
        };
        sweep.mu.g_max = DK_G_MAX;
        Self {
            mu_target: DEFAULT_MU_TARGET,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            stall_tolerance: DEFAULT_STALL_TOLERANCE,
            omegas,
            max_fit_order: DEFAULT_MAX_FIT_ORDER,
            gamma_tolerance: DEFAULT_GAMMA_TOLERANCE,
            use_g: true,
            sweep,
            deadline: None,
            after_sweeps: 0.0,
            beta_margin: DEFAULT_BETA_MARGIN,
            refit_rounds: DEFAULT_REFIT_ROUNDS,
            refit_tolerance: DEFAULT_REFIT_TOLERANCE,
            mu_floor: None,
            fit_level_floor: DEFAULT_FIT_LEVEL_FLOOR,
            initial_controller: None,
            polish: true,
            complex_restart: true,
            controller_polish: true,
            controller_polish_reach: None,
            stop_out_of_reach: false,
        }
    }
}

/// One row of the iteration table (the paper's Tables 1 and 2).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DkRow {
    /// Iteration number, from 1.
    pub iteration: usize,
    /// States of the controller.
    pub controller_order: usize,
    /// States the D-scalings add around the plant (D and D⁻¹).
    pub d_scale_order: usize,
    /// States the G-scalings add (G_h and G_s).
    pub g_scale_order: usize,
    /// γ achieved by the K-step on the scaled plant: the independently computed
    /// closed-loop norm `‖F_l(P_D, K)‖∞` (or `‖F_l(P_DG, K)‖∞`) of the controller it
    /// returns, which the controller's back-off can put above the bisection's `γ`. On the
    /// row of a controller polish ([`kpolish`]), the polish's own grid bound
    /// `max_i σ̄(D_i M(jω_i) D_i⁻¹)` with its frequency-wise D-scales.
    pub gamma: f64,
    /// Peak of the certified μ upper bound of the unscaled closed loop.
    pub mu_peak: f64,
    /// Frequency of the peak [rad/s].
    pub mu_peak_omega: f64,
    /// What happened besides the numbers (fallbacks), empty if nothing.
    pub note: String,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DkStatus {
    /// Peak μ reached the target.
    TargetReached,
    /// The iteration reached the target on its design grid, but the final certified
    /// analysis of the best controller (a denser grid with refinement) misses it. Set by
    /// the caller after that analysis, never by [`dk_iteration`].
    TargetMissedOnFinalGrid,
    /// Peak μ stopped improving.
    Stalled,
    /// The iteration limit was reached.
    IterationLimit,
    /// The deadline passed.
    TimeLimit,
    /// A K-step or an analysis failed after at least one successful iteration.
    Failed,
    /// A K-step's controller did not stabilise the unscaled plant (also with the D-scales
    /// alone); the best earlier iterate is kept.
    RejectedIterate,
}

crate::names::display_by_serde!(DkStatus);

/// The result of a run: the best iterate and the whole history.
#[derive(Debug, Clone)]
pub struct DkResult {
    /// How the run ended.
    pub status: DkStatus,
    /// Why, in words.
    pub reason: String,
    /// Every iteration.
    pub rows: Vec<DkRow>,
    /// Index (into `rows`) of the best iterate.
    pub best: usize,
    /// The best controller (`u = K y`).
    pub controller: StateSpace,
    /// The μ sweep of the best closed loop.
    pub sweep: MuSweep,
    /// Every iterate's controller with its index into `rows` (the controller polish
    /// chooses its start among them, [`polish_stage`]).
    pub iterates: Vec<(usize, StateSpace)>,
}

impl DkResult {
    /// Peak μ of the best iterate.
    pub fn mu_peak(&self) -> f64 {
        self.rows[self.best].mu_peak
    }
}

/// Errors that leave no iterate at all.
#[derive(Debug, thiserror::Error)]
pub enum DkError {
    /// The first K-step failed.
    #[error("iteration 1: H-infinity synthesis failed: {0}")]
    FirstSynthesis(String),
    /// The first analysis failed.
    #[error("iteration 1: mu analysis failed: {0}")]
    FirstAnalysis(String),
    /// Invalid settings.
    #[error("invalid D-K settings: {0}")]
    Settings(String),
}

/// The timed stages of one iteration ([`DkObserver::stage`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DkStage {
    /// The H∞ synthesis on the (scaled) plant, fallbacks included.
    KStep,
    /// Closing the loop and the μ sweep of the closed loop.
    MuSweep,
    /// The closed-loop frequency response and the fit of the next scalings.
    Fit,
}

impl DkStage {
    /// Short lowercase name (`kstep`, `mu_sweep`, `fit`).
    pub fn name(self) -> &'static str {
        match self {
            Self::KStep => "kstep",
            Self::MuSweep => "mu_sweep",
            Self::Fit => "fit",
        }
    }
}

/// Receives progress of a run (the CLI turns it into a progress bar and table lines).
pub trait DkObserver {
    /// An iteration starts.
    fn iteration_started(&mut self, _iteration: usize) {}
    /// An iteration's row is complete.
    fn row(&mut self, _row: &DkRow) {}
    /// A stage of an iteration took `seconds` of wall time.
    fn stage(&mut self, _iteration: usize, _stage: DkStage, _seconds: f64) {}
    /// Tests a controller whose peak μ reached the target on models the plant does not
    /// contain (the design's sampled flexible vehicles); `Err` says why it fails. Such an
    /// iterate does not end the iteration, and it is kept as the best only while no
    /// admissible iterate reaches the target. The default admits every controller.
    fn admissible(&mut self, _controller: &StateSpace) -> Result<(), String> {
        Ok(())
    }
}

/// An observer that ignores everything.
pub struct Silent;
impl DkObserver for Silent {}

/// Runs D–K (or D,G–K when the structure has real blocks and `settings.use_g`).
///
/// `p` is the generalized plant (last `n_ctrl` inputs `u`, last `n_meas` outputs `y`) with
/// the uncertainty structure of `F_l(P, K)`, the performance block last.
///
/// **Restart** ([`DkSettings::complex_restart`]). The D,G–K iteration is a local method
/// whose path depends on the fits (on the spring–mass–damper benchmark the fit order
/// alone moves its end point between 1.11 and 1.30, each a controller whose μ lower
/// bound meets its upper bound), while the complex D–K on the same plant, its real
/// blocks treated as complex, follows a smoother path. For any controller the mixed
/// bound is at most the complex one (D-scales with `G = 0` are admissible D,G-scales),
/// so the complex D–K's best controller is a mixed design whose mixed μ is at most its
/// complex μ. When a D,G–K run ends above the target without being within the stall
/// tolerance of a known floor, and before the deadline, the complex D–K is run on the
/// plant (silently, its own iteration limit, with its controller polish), and a second
/// D,G–K run starts from its best controller; its rows continue the table (the first of
/// them says where it started), and the better of the two runs is returned, the reason
/// naming both.
///
/// **Controller polish** ([`kpolish`], [`DkSettings::controller_polish`]). A run that
/// ends above the target has its best controller polished (of the iterates within the stall
/// tolerance of the best, the one of lowest order, `polish_start`): the controller and one D-scale
/// per block and frequency (and a G-scale per real block) optimised together against the
/// grid's μ upper bound, certified by the run's μ sweep (`polish_stage`).
///
/// # Errors
/// [`DkError`] only when not even the first iteration succeeds; every later failure is a
/// status of the returned [`DkResult`].
pub fn dk_iteration(
    p: &StructuredPlant,
    settings: &DkSettings,
    observer: &mut dyn DkObserver,
) -> Result<DkResult, DkError> {
    let started = Instant::now();
    let result = dk_restarted(p, settings, observer, started)?;
    Ok(polish_stage(p, settings, observer, result, started))
}

/// The controller polish of [`dk_iteration`]: when a run ends above the target (stalled,
/// at its limit, or on a rejected or failed iterate; not within the stall tolerance of a
/// known floor, not more than [`DkSettings::controller_polish_reach`] above the target,
/// and with time left for one more iteration), its best controller (`polish_start`) is
/// polished ([`kpolish`]) and the result is certified by the run's μ sweep on the design
/// grid. Each round is one more row of the table (its `γ` is the polish's own grid bound,
/// its note says so) and the best iterate if its certified peak μ is smaller (and,
/// reaching the target, if it is admissible). Without real blocks one round polishes the
/// complex bound; with real blocks the mixed bound at the level `β` of the current peak,
/// a bound below one there proving μ < β, so up to [`MIXED_POLISH_ROUNDS`] rounds follow
/// the certified peak down while each improves it. A polished controller that reaches the
/// target but is not admissible gives way to the first admissible point of its path that
/// does (`polish_round`); and when the rounds leave the run above the target, they are
/// repeated from the lowest-order other iterate within [`REGRESSION_TOLERANCE`] of the
/// run's best. Measured on the ride config under five rounding-level perturbations of its
/// input: the mixed α 0.710–0.712 and the complex α 0.593 in every run, where without the
/// two the mixed α was 0.624 in one of them and the complex α 0.551 in all (README,
/// "Ride-shaped designs").
fn polish_stage(
    p: &StructuredPlant,
    settings: &DkSettings,
    observer: &mut dyn DkObserver,
    mut result: DkResult,
    started: Instant,
) -> DkResult {
    let mixed = p.blocks().has_real() && settings.use_g;
    let run_iterates = result.iterates.len();
    let mu_run = result.mu_peak();
    let first = polish_start(&result, settings.stall_tolerance);
    let ran = polish_rounds(p, settings, observer, &mut result, started, mixed, first);
    // A second start when the first one's rounds leave the run above the target: the
    // lowest-order other iterate of the run that it does not count as a regression
    // ([`REGRESSION_TOLERANCE`]).
    if ran && result.status != DkStatus::TargetReached {
        let second =
            lowest_order_iterate(&result, run_iterates, first, mu_run, REGRESSION_TOLERANCE);
        if let Some(second) = second {
            polish_rounds(
                p,
                settings,
                observer,
                &mut result,
                started,
                mixed,
                Some(second),
            );
        }
    }
    result
}

/// The rounds of [`polish_stage`] from iterate `start` (then, while each round improves
/// the best, from the polish start of the improved result); whether a round ran.
fn polish_rounds(
    p: &StructuredPlant,
    settings: &DkSettings,
    observer: &mut dyn DkObserver,
    result: &mut DkResult,
    started: Instant,
    mixed: bool,
    start: Option<usize>,
) -> bool {
    let rounds = if mixed { MIXED_POLISH_ROUNDS } else { 1 };
    let mut ran = false;
    for round in 0..rounds {
        let mu = result.mu_peak();
        let run = settings.controller_polish
            && mu > settings.mu_target
            && settings
                .controller_polish_reach
                .is_none_or(|r| mu <= settings.mu_target * (1.0 + r))
            && matches!(
                result.status,
                DkStatus::Stalled
                    | DkStatus::IterationLimit
                    | DkStatus::RejectedIterate
                    | DkStatus::Failed
            )
            && settings
                .mu_floor
                .is_none_or(|fl| mu - fl >= settings.stall_tolerance * mu)
            && settings.deadline.is_none_or(|d| {
                let per_iteration = started.elapsed().as_secs_f64() / result.rows.len() as f64;
                Instant::now()
                    + std::time::Duration::from_secs_f64(
                        per_iteration * (2.0 + settings.after_sweeps),
                    )
                    < d
            });
        if !run {
            break;
        }
        let beta = if mixed { mu } else { 1.0 };
        let from = if round == 0 {
            start
        } else {
            polish_start(result, settings.stall_tolerance)
        };
        ran = true;
        match polish_round(p, settings, observer, result, beta, from) {
            Some(improved) if improved && mixed => {}
            _ => break,
        }
    }
    ran
}

/// The iterate a polish round starts from (its index into `result.iterates`): of the
/// iterates whose peak μ is within the stall tolerance `tie` of the best one's, the one
/// of lowest order (then smallest μ, then earliest). Iterates that close are equally good
/// by the run's own measure, and which of them is the best by a hair is decided by the
/// last bits of the K-steps and fits; the polish, a local optimisation from its start,
/// would inherit that chance (measured on the ride config's α trial at 0.66: iteration 2,
/// 86 states, was better than iteration 1, 69 states, by 0.005 % and polished to 1.36,
/// iteration 1 to 0.92, after a change of the Lyapunov solver's rounding). Fewer states
/// are also fewer parameters for the polish. The best controller itself when no iterate
/// is recorded.
fn polish_start(result: &DkResult, tie: f64) -> Option<usize> {
    lowest_order_iterate(result, result.iterates.len(), None, result.mu_peak(), tie)
}

/// [`tied_lowest_order`] over the first `upto` of `result.iterates` but `exclude`: the
/// index of the lowest-order one with peak μ at most `best (1 + tie)`.
fn lowest_order_iterate(
    result: &DkResult,
    upto: usize,
    exclude: Option<usize>,
    best: f64,
    tie: f64,
) -> Option<usize> {
    let candidates: Vec<(f64, usize)> = result.iterates[..upto]
        .iter()
        .enumerate()
        .map(|(i, (row, k))| {
            let mu = result.rows[*row].mu_peak;
            (
                if Some(i) == exclude {
                    f64::INFINITY
                } else {
                    mu
                },
                k.nstates(),
            )
        })
        .collect();
    tied_lowest_order(&candidates, best, tie)
}

/// Index of the candidate `(peak μ, order)` of lowest order (then smallest μ, then
/// first) among those with `μ ≤ best (1 + tie)`; `None` when none is.
fn tied_lowest_order(candidates: &[(f64, usize)], best: f64, tie: f64) -> Option<usize> {
    candidates
        .iter()
        .enumerate()
        .filter(|(_, (mu, _))| *mu <= best * (1.0 + tie))
        .min_by(|(ia, (ma, na)), (ib, (mb, nb))| na.cmp(nb).then(ma.total_cmp(mb)).then(ia.cmp(ib)))
        .map(|(i, _)| i)
}

/// One round of [`polish_stage`] at level `beta` from iterate `start` (an index into
/// `result.iterates`; the best controller when `None`); `Some(true)` if it became the best
/// iterate, `None` if no row was made (the reason says why).
fn polish_round(
    p: &StructuredPlant,
    settings: &DkSettings,
    observer: &mut dyn DkObserver,
    result: &mut DkResult,
    beta: f64,
    start: Option<usize>,
) -> Option<bool> {
    let mu = result.mu_peak();
    let it = result.rows.len() + 1;
    let (from, start_k) = match start.map(|i| &result.iterates[i]) {
        Some((row, k)) => (result.rows[*row].iteration, k),
        None => (result.rows[result.best].iteration, &result.controller),
    };
    observer.iteration_started(it);
    let t_stage = Instant::now();
    let polished = kpolish::polish_controller(
        p,
        start_k,
        &settings.omegas,
        beta,
        Some(settings.mu_target / beta),
        settings.deadline,
    );
    observer.stage(it, DkStage::KStep, t_stage.elapsed().as_secs_f64());
    let polished = match polished {
        Ok(k) => k,
        Err(e) => {
            result.reason = format!("{}; {e}", result.reason);
            return None;
        }
    };
    let t_stage = Instant::now();
    let mut late = settings.clone();
    late.sweep.mu.deadline = settings.deadline;
    let analysed = analyse_step(p, &polished.controller, &late);
    observer.stage(it, DkStage::MuSweep, t_stage.elapsed().as_secs_f64());
    let sweep = match analysed {
        Ok((_, sweep)) => sweep,
        Err(e) => {
            result.reason = format!(
                "{}; the polished controller's mu analysis failed ({e})",
                result.reason
            );
            return None;
        }
    };
    let (omega, mu_p) = sweep.peak_upper();
    let what = if p.blocks().has_real() {
        format!("frequency-wise D,G-scales at the level {beta:.4} minimise the grid bound")
    } else {
        "frequency-wise D-scales minimise the grid bound".to_string()
    };
    let mut note = format!(
        "controller polish of iteration {from}'s controller: its block-diagonal realization and {what} {:.4} -> {:.4} (the gamma column; {} evaluations)",
        polished.start_bound, polished.bound, polished.evaluations
    );
    let (mut controller, mut sweep, mut mu_p, mut omega, mut bound) =
        (polished.controller, sweep, mu_p, omega, polished.bound);
    let reached = mu_p <= settings.mu_target;
    let mut rejected = if reached {
        match observer.admissible(&controller) {
            Ok(()) => None,
            Err(why) => {
                note = format!("{note}; target reached but not admissible: {why}");
                Some(why)
            }
        }
    } else {
        None
    };
    // A polished controller that reaches the target but breaks an admissibility test (a
    // ride budget) leaves the polish path's first points below the reach levels, nearer
    // the start (`Polished::earlier`): the first of them that reaches the target and is
    // admissible replaces it.
    if rejected.is_some() {
        for (b, k) in polished.earlier {
            let Ok((_, sw)) = analyse_step(p, &k, &late) else {
                continue;
            };
            let (w, m) = sw.peak_upper();
            if m > settings.mu_target {
                note = format!("{note}; the path point of grid bound {b:.4}: mu {m:.4}");
                continue;
            }
            match observer.admissible(&k) {
                Ok(()) => {
                    note = format!(
                        "{note}; the path point of grid bound {b:.4} reaches mu {m:.4} and is admissible"
                    );
                    (controller, sweep, mu_p, omega, bound) = (k, sw, m, w, b);
                    rejected = None;
                    break;
                }
                Err(why) => {
                    note = format!("{note}; the path point of grid bound {b:.4}: mu {m:.4}, not admissible: {why}");
                }
            }
        }
    }
    let admissible = rejected.is_none();
    let row = DkRow {
        iteration: it,
        controller_order: controller.nstates(),
        d_scale_order: 0,
        g_scale_order: 0,
        gamma: bound,
        mu_peak: mu_p,
        mu_peak_omega: omega,
        note,
    };
    observer.row(&row);
    result.rows.push(row);
    result
        .iterates
        .push((result.rows.len() - 1, controller.clone()));
    let improved = mu_p < mu && admissible;
    if improved {
        result.best = result.rows.len() - 1;
        result.controller = controller;
        result.sweep = sweep;
        if reached {
            result.status = DkStatus::TargetReached;
        }
        result.reason = format!(
            "{}; the controller polish (iteration {it}) lowered peak mu from {mu:.4} to {mu_p:.4}{}",
            result.reason,
            if reached { ", the target" } else { "" }
        );
    } else if let Some(why) = rejected {
        result.reason = format!(
            "{}; the controller polish (iteration {it}) reached {mu_p:.4}, the target, but is not admissible ({why})",
            result.reason
        );
    } else {
        result.reason = format!(
            "{}; the controller polish (iteration {it}) reached {mu_p:.4}, not better",
            result.reason
        );
    }
    Some(improved)
}

/// [`dk_iteration`] without its controller polish: one run and its restart.
fn dk_restarted(
    p: &StructuredPlant,
    settings: &DkSettings,
    observer: &mut dyn DkObserver,
    started: Instant,
) -> Result<DkResult, DkError> {
    let first = dk_run(p, settings, observer)?;
    let mu = first.mu_peak();
    let restart = settings.complex_restart
        && settings.use_g
        && p.blocks().has_real()
        && mu > settings.mu_target
        && matches!(
            first.status,
            DkStatus::Stalled | DkStatus::IterationLimit | DkStatus::RejectedIterate
        )
        && settings
            .mu_floor
            .is_none_or(|fl| mu - fl >= settings.stall_tolerance * mu)
        && settings
            .deadline
            .is_none_or(|d| Instant::now() + started.elapsed() < d);
    if !restart {
        return Ok(first);
    }
    let complex = match complexified(p) {
        Some(c) => c,
        None => return Ok(first),
    };
    let complex_settings = DkSettings {
        use_g: false,
        initial_controller: None,
        mu_floor: None,
        complex_restart: false,
        ..settings.clone()
    };
    let c = match dk_run(&complex, &complex_settings, &mut Silent) {
        Ok(c) => polish_stage(&complex, &complex_settings, &mut Silent, c, started),
        Err(e) => {
            let mut first = first;
            first.reason = format!("{}; the restart's complex D-K failed ({e})", first.reason);
            return Ok(first);
        }
    };
    let offset = first.rows.len();
    let mut obs = Continued {
        inner: observer,
        offset,
        note: format!(
            "restart from the complex D-K's best controller on this plant, real blocks as complex (complex mu {:.4} at its iteration {} of {})",
            c.mu_peak(),
            c.best + 1,
            c.rows.len()
        ),
    };
    let second_settings = DkSettings {
        initial_controller: Some(c.controller.clone()),
        complex_restart: false,
        ..settings.clone()
    };
    let mut second = match dk_run(p, &second_settings, &mut obs) {
        Ok(r) => r,
        Err(e) => {
            let mut first = first;
            first.reason = format!("{}; the restart failed ({e})", first.reason);
            return Ok(first);
        }
    };
    for r in &mut second.rows {
        obs.renumber(r);
    }
    let mu2 = second.mu_peak();
    let better = second.status == DkStatus::TargetReached || mu2 < mu;
    let mut rows = first.rows;
    rows.extend(second.rows);
    let mut iterates = first.iterates;
    iterates.extend(second.iterates.into_iter().map(|(i, k)| (offset + i, k)));
    Ok(if better {
        DkResult {
            status: second.status,
            reason: format!(
                "{}; restarted from the complex D-K: {}",
                first.reason, second.reason
            ),
            rows,
            best: offset + second.best,
            controller: second.controller,
            sweep: second.sweep,
            iterates,
        }
    } else {
        DkResult {
            status: first.status,
            reason: format!(
                "{}; the restart from the complex D-K reached {:.4}, not better",
                first.reason, mu2
            ),
            rows,
            best: first.best,
            controller: first.controller,
            sweep: first.sweep,
            iterates,
        }
    })
}

/// `p` with its real blocks turned into complex ones of the same size
/// ([`crate::lti::BlockStructure::reals_as_complex`]; `None` if it cannot be rebuilt).
fn complexified(p: &StructuredPlant) -> Option<StructuredPlant> {
    StructuredPlant::new(p.plant().clone(), p.blocks().reals_as_complex()).ok()
}

/// The observer of a restart's second run: its iterations continue the first run's
/// numbering, and its first row (the warm start) says where it started.
struct Continued<'a> {
    inner: &'a mut dyn DkObserver,
    offset: usize,
    note: String,
}

impl Continued<'_> {
    fn renumber(&self, r: &mut DkRow) {
        if r.iteration == 1 {
            r.note = self.note.clone();
        }
        r.iteration += self.offset;
    }
}

impl DkObserver for Continued<'_> {
    fn iteration_started(&mut self, iteration: usize) {
        self.inner.iteration_started(iteration + self.offset);
    }
    fn row(&mut self, row: &DkRow) {
        let mut r = row.clone();
        self.renumber(&mut r);
        self.inner.row(&r);
    }
    fn stage(&mut self, iteration: usize, stage: DkStage, seconds: f64) {
        self.inner.stage(iteration + self.offset, stage, seconds);
    }
    fn admissible(&mut self, controller: &StateSpace) -> Result<(), String> {
        self.inner.admissible(controller)
    }
}

/// One D–K or D,G–K run ([`dk_iteration`] without its restart).
fn dk_run(
    p: &StructuredPlant,
    settings: &DkSettings,
    observer: &mut dyn DkObserver,
) -> Result<DkResult, DkError> {
    let blocks = p.blocks();
    if settings.max_iterations == 0 || settings.omegas.len() < 2 {
        return Err(DkError::Settings(
            "need at least one iteration and two frequencies".into(),
        ));
    }
    // Without the warm-started Riccati retries (module docs, K-step).
    let hopts = HinfOptions {
        tol: settings.gamma_tolerance,
        warm_start: false,
        ..HinfOptions::default()
    };
    let mut rows: Vec<DkRow> = Vec::new();
    let mut best: Option<(usize, StateSpace, MuSweep)> = None;
    // Whether the best iterate reached the target and passed `observer.admissible`.
    let mut best_accepted = false;
    let mut iterates: Vec<(usize, StateSpace)> = Vec::new();
    // The last iterate that reached the target but was not admissible, and why.
    let mut rejected: Option<(usize, String)> = None;
    let mut scalings: Option<Scalings> = None;
    // The controller whose closed loop `scalings` were fitted to.
    let mut fitted_to: Option<StateSpace> = None;
    let mut status = DkStatus::IterationLimit;
    let mut reason = format!("iteration limit ({}) reached", settings.max_iterations);
    // Iteration 1 always completes (its sweeps ignore the deadline); the later ones stop
    // their sweeps at it.
    let first_settings = DkSettings {
        sweep: SweepOptions {
            mu: MuOptions {
                deadline: None,
                ..settings.sweep.mu.clone()
            },
            ..settings.sweep.clone()
        },
        ..settings.clone()
    };
    let mut late = settings.clone();
    late.sweep.mu.deadline = settings.deadline;
    // Duration of the last iteration and of its μ sweep [s].
    let mut last_times: Option<(f64, f64)> = None;
    // Duration of the last fit of the scalings [s] (0 before the first).
    let mut last_fit = 0.0;
    for it in 1..=settings.max_iterations {
        let settings = if it == 1 { &first_settings } else { &late };
        if let (Some(deadline), Some((iteration, sweep))) = (settings.deadline, last_times) {
            let need = iteration + settings.after_sweeps * sweep;
            if Instant::now() + std::time::Duration::from_secs_f64(need) > deadline {
                status = DkStatus::TimeLimit;
                reason = format!(
                    "time limit: iteration {it} and the final analyses (predicted {need:.1} s) would end after it"
                );
                break;
            }
        }
        let t_iteration = Instant::now();
        let mut t_sweep = 0.0;
        observer.iteration_started(it);
        let t_stage = Instant::now();
        let step = match &scalings {
            None => match &settings.initial_controller {
                Some(k) => warm_start_step(p, k).map_err(DkError::FirstAnalysis)?,
                None => match hinfsyn(p.plant(), &hopts) {
                    Ok(sol) => (sol.controller, sol.closed_loop_norm, 0, 0, String::new()),
                    Err(e) => return Err(DkError::FirstSynthesis(e.to_string())),
                },
            },
            Some(s) => match scaled_k_step(p, s, &hopts, fitted_to.as_ref()) {
                Ok((sol, d, g, note)) => (sol.controller, sol.closed_loop_norm, d, g, note),
                Err(e) => {
                    status = DkStatus::Failed;
                    reason = format!("iteration {it}: {e}");
                    break;
                }
            },
        };
        observer.stage(it, DkStage::KStep, t_stage.elapsed().as_secs_f64());
        let t_stage = Instant::now();
        let analysed = analyse_step(p, &step.0, settings);
        let ((controller, gamma, d_order, g_order, note), (cl, sweep)) = match analysed {
            Ok(a) => (step, a),
            Err(e) if it == 1 => return Err(DkError::FirstAnalysis(e)),
            Err(_) if crate::analysis::mu::expired(settings.deadline) => {
                status = DkStatus::TimeLimit;
                reason = format!(
                    "time limit reached during iteration {it} (its mu sweep stopped); best iterate kept"
                );
                break;
            }
            Err(e) => {
                // A K-step whose controller does not stabilise the unscaled plant (seen
                // with G-scales on mixed plants) is rejected; the D-scales alone are tried
                // once before the run stops with the best iterate so far.
                let retry = scalings
                    .as_ref()
                    .filter(|s| s.g.is_some())
                    .map(|s| Scalings {
                        d: s.d.clone(),
                        g: None,
                        beta: s.beta,
                        bound: s.bound,
                        note: s.note.clone(),
                        alternative: None,
                    })
                    .and_then(|s| scaled_k_step(p, &s, &hopts, fitted_to.as_ref()).ok())
                    .and_then(|(sol, d, g, note)| {
                        let a = analyse_step(p, &sol.controller, settings).ok()?;
                        let note = format!(
                            "{note}; with G-scales the closed loop failed ({e}): G = 0 used (D only)"
                        );
                        Some(((sol.controller, sol.closed_loop_norm, d, g, note), a))
                    });
                match retry {
                    Some(r) => r,
                    None => {
                        status = DkStatus::RejectedIterate;
                        reason = format!(
                            "iteration {it}: the K-step's controller was rejected (mu analysis of the closed loop failed: {e}); best iterate kept"
                        );
                        break;
                    }
                }
            }
        };
        t_sweep += t_stage.elapsed().as_secs_f64();
        observer.stage(it, DkStage::MuSweep, t_stage.elapsed().as_secs_f64());
        let best_mu = best.as_ref().map(|(i, _, _)| rows[*i].mu_peak);
        let (mut controller, mut gamma, mut d_order, mut g_order, mut note) =
            (controller, gamma, d_order, g_order, note);
        let (mut cl, mut sweep) = (cl, sweep);
        let mu_first = sweep.peak_upper().1;
        let alternative = scalings
            .as_ref()
            .and_then(|s| s.alternative.as_deref())
            .filter(|_| best_mu.is_some_and(|b| mu_first > b * (1.0 + REGRESSION_TOLERANCE)));
        if let (Some(alt), Some(b)) = (alternative, best_mu) {
            let t_stage = Instant::now();
            let retried = scaled_k_step(p, alt, &hopts, fitted_to.as_ref()).and_then(|r| {
                let (cl, sw) = analyse_step(p, &r.0.controller, settings)?;
                Ok((r, cl, sw))
            });
            observer.stage(it, DkStage::KStep, t_stage.elapsed().as_secs_f64());
            let what = if alt.g.is_some() {
                "with G-scales"
            } else {
                "with D-scales only"
            };
            let head = format!(
                "peak mu {mu_first:.4} is more than {:.0} % above the best {b:.4}: K-step retried {what}",
                100.0 * REGRESSION_TOLERANCE
            );
            match retried {
                Ok(((sol2, d2, g2, note2), cl2, sweep2)) if sweep2.peak_upper().1 < mu_first => {
                    note = format!(
                        "{head} ({note2}), peak mu {:.4} kept; first K-step: {note}",
                        sweep2.peak_upper().1
                    );
                    (controller, gamma, d_order, g_order, cl, sweep) =
                        (sol2.controller, sol2.closed_loop_norm, d2, g2, cl2, sweep2);
                    if let Some(s) = scalings.as_mut() {
                        if let Some(a) = s.alternative.take() {
                            *s = *a;
                        }
                    }
                }
                Ok((_, _, sweep2)) => {
                    note = format!(
                        "{note}; {head}: peak mu {:.4}, not better",
                        sweep2.peak_upper().1
                    );
                }
                Err(e) => note = format!("{note}; {head}: {e}"),
            }
        }
        let (omega, mu_peak) = sweep.peak_upper();
        let accepted = mu_peak <= settings.mu_target
            && match observer.admissible(&controller) {
                Ok(()) => true,
                Err(why) => {
                    note = format!(
                        "{note}{}target reached but not admissible: {why}; the iteration goes on",
                        if note.is_empty() { "" } else { "; " }
                    );
                    rejected = Some((it, why));
                    false
                }
            };
        let row = DkRow {
            iteration: it,
            controller_order: controller.nstates(),
            d_scale_order: d_order,
            g_scale_order: g_order,
            gamma,
            mu_peak,
            mu_peak_omega: omega,
            note,
        };
        observer.row(&row);
        rows.push(row);
        iterates.push((rows.len() - 1, controller.clone()));
        let prev_best = best.as_ref().map(|(i, _, _)| rows[*i].mu_peak);
        // An iterate replaces the best if it is the first accepted one, or of the same
        // kind with a smaller peak μ.
        let improves = best.is_none()
            || (accepted && !best_accepted)
            || (accepted == best_accepted && prev_best.is_some_and(|b| mu_peak < b));
        let stop = if accepted {
            Some((
                DkStatus::TargetReached,
                format!(
                    "peak mu {mu_peak:.4} <= target {:.4} at iteration {it}",
                    settings.mu_target
                ),
            ))
        } else if mu_peak <= settings.mu_target {
            // Reached but not admissible: a further iterate may be; μ itself need not
            // improve, so the stall tests do not apply.
            None
        } else if let Some(b) = prev_best.filter(|&b| mu_peak > b * (1.0 + REGRESSION_TOLERANCE)) {
            Some((
                DkStatus::Stalled,
                format!(
                    "peak mu {mu_peak:.4} at iteration {it} is more than {:.0} % above the best {b:.4}: the iteration stops at the best",
                    100.0 * REGRESSION_TOLERANCE
                ),
            ))
        } else if let Some(fl) = settings
            .mu_floor
            .filter(|&fl| mu_peak - fl < settings.stall_tolerance * mu_peak)
        {
            Some((
                DkStatus::Stalled,
                format!(
                    "peak mu {mu_peak:.4} is within {:.2} % of the controller-independent floor {fl:.4}: no controller can improve it by more",
                    100.0 * settings.stall_tolerance
                ),
            ))
        } else if let Some(why) = settings
            .stop_out_of_reach
            .then(|| out_of_reach(&rows, settings.mu_target, settings.max_iterations))
            .flatten()
        {
            Some((DkStatus::Stalled, why))
        } else {
            prev_best.and_then(|b| {
                let gain = (b - mu_peak) / b;
                let stalled_before =
                    stall_gain(&rows).is_some_and(|g| g < settings.stall_tolerance);
                (gain < settings.stall_tolerance && stalled_before).then(|| {
                    (
                        DkStatus::Stalled,
                        format!(
                            "peak mu improved by less than {:.2} % on two consecutive iterations",
                            100.0 * settings.stall_tolerance
                        ),
                    )
                })
            })
        };
        let last = it == settings.max_iterations;
        // The fit serves only the next iteration, so it is made only if that iteration is
        // predicted to end in time as well: its K-step and sweep as long as this one's so
        // far, plus this fit and its own, each as long as the last fit (a lower bound: fits
        // grow with the scalings' orders, and a polished fit can cost more than the rest
        // of the iteration), plus the final analyses.
        let stop = match (stop, settings.deadline) {
            (None, Some(deadline)) if !last => {
                let need = t_iteration.elapsed().as_secs_f64()
                    + 2.0 * last_fit
                    + settings.after_sweeps * t_sweep;
                (Instant::now() + std::time::Duration::from_secs_f64(need) > deadline).then(|| {
                    (
                        DkStatus::TimeLimit,
                        format!(
                            "time limit: iteration {} and the final analyses (predicted {need:.1} s or more) would end after it; its scalings were not fitted",
                            it + 1
                        ),
                    )
                })
            }
            (stop, _) => stop,
        };
        if stop.is_none() && !last {
            let t_stage = Instant::now();
            let ev = FrequencyEvaluator::new(&cl);
            let fitted = ev.eval_grid(&sweep.omega);
            match fitted {
                Ok(ms) => {
                    let omega = check_frequencies(&sweep.omega);
                    let check = match ev.eval_grid(&omega) {
                        Ok(ms) => CheckPoints { omega, ms },
                        Err(_) => CheckPoints {
                            omega: Vec::new(),
                            ms: Vec::new(),
                        },
                    };
                    scalings = Some(fit_scalings(
                        &sweep,
                        &ms,
                        &check,
                        blocks,
                        settings,
                        scalings.as_ref(),
                    ));
                    fitted_to = Some(controller.clone());
                    last_fit = t_stage.elapsed().as_secs_f64();
                    observer.stage(it, DkStage::Fit, last_fit);
                }
                Err(e) => {
                    status = DkStatus::Failed;
                    reason = format!("iteration {it}: closed-loop frequency response failed: {e}");
                    if improves {
                        best = Some((rows.len() - 1, controller, sweep));
                        best_accepted = accepted;
                    }
                    break;
                }
            }
        }
        if improves {
            best = Some((rows.len() - 1, controller, sweep));
            best_accepted = accepted;
        }
        if let Some((st, why)) = stop {
            status = st;
            reason = why;
            break;
        }
        last_times = Some((t_iteration.elapsed().as_secs_f64(), t_sweep));
    }
    let (best, controller, sweep) = best.ok_or_else(|| {
        DkError::Settings("no iteration completed (deadline before the first iteration)".into())
    })?;
    if let (false, Some((it, why))) = (best_accepted, rejected) {
        reason = format!(
            "{reason}; no iterate that reached the target was admissible (last: iteration {it}, {why})"
        );
    }
    Ok(DkResult {
        status,
        reason,
        rows,
        best,
        controller,
        sweep,
        iterates,
    })
}

/// One step's controller, its `γ`, the D and G orders and the row's note.
type Step = (StateSpace, f64, usize, usize, String);

/// Iteration 1 of a warm start: the given controller with `γ = ‖F_l(P, K)‖∞`.
fn warm_start_step(p: &StructuredPlant, k: &StateSpace) -> Result<Step, String> {
    let cl = p.lft_lower(k).map_err(|e| e.to_string())?;
    let norm = crate::lti::norm::hinf_norm(&cl).map_err(|e| format!("initial controller: {e}"))?;
    Ok((
        k.clone(),
        norm.value,
        0,
        0,
        "warm start from a given controller".into(),
    ))
}

/// The closed loop `F_l(P, K)` and its μ sweep on the plant's structure.
fn analyse_step(
    p: &StructuredPlant,
    k: &StateSpace,
    settings: &DkSettings,
) -> Result<(StateSpace, MuSweep), String> {
    let cl = p.lft_lower(k).map_err(|e| e.to_string())?;
    let sweep =
        mu_sweep(&cl, p.blocks(), &settings.omegas, &settings.sweep).map_err(|e| e.to_string())?;
    Ok((cl, sweep))
}

/// Relative improvement of the previous row over the best before it (`None` before the
/// third row).
/// [`DkSettings::stop_out_of_reach`]: the reason to stop after the last of `rows`, if the
/// target is farther than the best one-iteration improvement of the best peak so far
/// times the iterations left (from iteration 2 on).
fn out_of_reach(rows: &[DkRow], target: f64, max_iterations: usize) -> Option<String> {
    if rows.len() < 2 {
        return None;
    }
    let mut best = f64::INFINITY;
    let mut rate: f64 = 0.0;
    for r in rows {
        if best.is_finite() && r.mu_peak < best {
            rate = rate.max((best - r.mu_peak) / best);
        }
        best = best.min(r.mu_peak);
    }
    let gap = (best - target) / best;
    let left = max_iterations.saturating_sub(rows.len());
    (gap > 0.0 && gap > rate * left as f64).then(|| {
        format!(
            "the target {target:.4} is {:.1} % below the best peak mu {best:.4}: at the best improvement so far ({:.2} % in one iteration) the {left} iterations left cannot reach it",
            100.0 * gap,
            100.0 * rate
        )
    })
}

fn stall_gain(rows: &[DkRow]) -> Option<f64> {
    if rows.len() < 3 {
        return None;
    }
    let prev = rows[rows.len() - 2].mu_peak;
    let before = rows[..rows.len() - 2]
        .iter()
        .map(|r| r.mu_peak)
        .fold(f64::INFINITY, f64::min);
    Some((before - prev) / before)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(mu: &[f64]) -> Vec<DkRow> {
        mu.iter()
            .enumerate()
            .map(|(i, &m)| DkRow {
                iteration: i + 1,
                controller_order: 1,
                d_scale_order: 0,
                g_scale_order: 0,
                gamma: m,
                mu_peak: m,
                mu_peak_omega: 1.0,
                note: String::new(),
            })
            .collect()
    }

    /// The polish starts from the lowest-order iterate within the tie of the best (the
    /// ride trial at α 0.66: 69 states at 1.04093 against 86 at 1.04088), by μ then
    /// position among equal orders, and never from one outside the tie.
    #[test]
    fn polish_start_is_the_lowest_order_near_tie() {
        let c = [(1.04093, 69), (1.04088, 86), (1.2, 32)];
        assert_eq!(tied_lowest_order(&c, 1.04088, 0.005), Some(0));
        assert_eq!(tied_lowest_order(&c, 1.04088, 0.0), Some(1));
        assert_eq!(tied_lowest_order(&c, 1.04088, 0.2), Some(2));
        let equal = [(1.01, 40), (1.00, 40), (1.00, 40)];
        assert_eq!(tied_lowest_order(&equal, 1.0, 0.05), Some(1));
        assert_eq!(tied_lowest_order(&c, 0.5, 0.005), None);
    }

    /// The ride config's trial at α 1.037: 1.0896 → 1.0829 (0.61 %) leaves 7.7 % to
    /// the target with 6 iterations left: out of reach; a cold start's halving is not,
    /// and neither is a run whose best rate times the iterations left covers the gap.
    #[test]
    fn out_of_reach_extrapolates_the_best_rate() {
        assert!(out_of_reach(&rows(&[1.0896]), 1.0, 8).is_none(), "one row");
        let why = out_of_reach(&rows(&[1.0896, 1.0829]), 1.0, 8).expect("out of reach");
        assert!(why.contains("6 iterations left"), "{why}");
        assert!(
            out_of_reach(&rows(&[3.0, 1.5]), 1.0, 8).is_none(),
            "halving"
        );
        // Best rate 4 % (1.25 → 1.2), gap 16.7 % from 1.2, 5 left: 20 % ≥ 16.7 %.
        assert!(out_of_reach(&rows(&[1.25, 1.2, 1.21]), 1.0, 8).is_none());
        // No improvement at all: out of reach at once.
        assert!(out_of_reach(&rows(&[1.05, 1.06]), 1.0, 8).is_some());
        // At the target nothing is out of reach.
        assert!(out_of_reach(&rows(&[1.2, 0.99]), 1.0, 8).is_none());
    }
}
