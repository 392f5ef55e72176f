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
//!    in `β`.
//! 2. **Analysis**: the *unscaled* closed loop `M = F_l(P, K)` is swept with the certified
//!    μ upper bound of [`crate::analysis::mu`] on the design's own structure; its peak is
//!    the table's "Peak μ value".
//! 3. **Fit**, to the objective rather than to the data: per block, the frequency-wise
//!    scaling `d_i(ω)` is fitted by a stable minimum-phase transfer function and, for real
//!    blocks, `g_i(ω)` (converted to the common level `β = (1 + beta_margin)·μ̄_peak`) by
//!    `G_h`, `G_s`, with weights from the sensitivity of `Γ(ω)` to each datum; the fits
//!    are then judged by `max_ω Γ_fit(ω)` of the *current* closed loop (the `γ` the
//!    current controller reaches on the next scaled plant), refitted with Lawson-style
//!    weights where it is exceeded. Candidates whose bound still misses the peak level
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
//!    is kept; the note records both.
//!
//! The iteration stops when peak μ reaches the target, when it improves by less than the
//! stall tolerance (relative) on two consecutive iterations, when it is within the stall
//! tolerance of a known controller-independent floor ([`DkSettings::mu_floor`]: no
//! controller can improve it by more), at the iteration limit, at a deadline, or when a
//! K-step fails; the best iterate is returned with a status naming which. References: Balas, Doyle, Glover, Packard & Smith, *μ-Analysis and Synthesis
//! Toolbox* (1991); Young, "Controller design with real parametric uncertainty", Int. J.
//! Control 65(3), 1996; Gáspár, Szászi & Bokor §3.

use super::fit::{fit_g, fit_magnitude, FitOptions, GFitOptions};
use super::hinf::{hinfsyn, HinfOptions, HinfSolution};
use super::scale::scaled_plant;
use crate::analysis::mu::{mu_sweep, MuOptions, MuSweep, SweepOptions};
use crate::linalg::sigma_max_to;
use crate::lti::{BlockKind, BlockStructure};
use crate::lti::{
    CMatrix, FrequencyEvaluator, Partitioned, StateSpace, StructuredPlant, TransferFunction,
};
use num_complex::Complex64;
use rayon::prelude::*;
use std::time::Instant;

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
    /// `after_sweeps` times its μ sweep's. Its μ sweeps start no frequency after it (the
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
/// Factor by which [`beta_search`] widens its bracket of levels.
pub const BETA_WIDEN: f64 = 1.25;
/// Most widening steps of [`beta_search`].
pub const BETA_WIDEN_STEPS: usize = 6;
/// Most trials of [`beta_search`] above `β₀` before it gives up (γ₀ > 1).
pub const BETA_UP_STEPS: usize = 2;
/// Bisections of [`beta_search`]'s bracket (each halves its logarithmic width).
pub const BETA_BISECTIONS: usize = 4;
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
    /// returns, which the controller's back-off can put above the bisection's `γ`.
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

/// `(G_h, G_s)` of one block, if any.
type GPair = Option<(TransferFunction, TransferFunction)>;

/// Fitted scalings for the next K-step.
struct Scalings {
    d: Vec<TransferFunction>,
    g: Option<Vec<Option<(TransferFunction, TransferFunction)>>>,
    beta: f64,
    /// `max_ω Γ_fit(ω)` of the chosen fits on the current closed loop (see
    /// [`scaled_objective`]): the `γ` the current controller already achieves on the
    /// next scaled plant.
    bound: f64,
    note: String,
    /// The best candidate of the other kind (D only if these carry G-scales, with G-scales
    /// otherwise), tried when the K-step on these makes peak μ regress
    /// ([`REGRESSION_TOLERANCE`]).
    alternative: Option<Box<Scalings>>,
}

/// Largest singular value of a complex matrix, converged to `eps` ([`sigma_max_to`]);
/// `NaN` for a non-finite matrix or a failed SVD, so a bad point shows in the maxima.
fn sigma_max(m: &CMatrix) -> f64 {
    sigma_max_to(m, f64::EPSILON).unwrap_or(f64::NAN)
}

/// The scaled closed loop at every grid frequency, for given rational scalings:
///
/// ```text
///   Γ_fit(ω) = σ̄( (D_r(jω) M(jω) D_c(jω)⁻¹ / β − Ĝ_h(jω)) Ĝ_s(jω) ),
/// ```
///
/// with `D_r`, `D_c`, `Ĝ_h`, `Ĝ_s` placed as in [`super::scale`] (`Ĝ_h = 0`, `Ĝ_s = I`
/// without G-scales). This is `|F_l(P_DG, K)(jω)|` for the current controller `K`
/// (the all-pass factor `Û` of the para-skew form does not change `σ̄`), so
/// `max_ω Γ_fit(ω)` bounds the `γ` of the next K-step from above on the grid.
fn scaled_objective(
    ms: &[CMatrix],
    omega: &[f64],
    blocks: &BlockStructure,
    d: &[TransferFunction],
    g: Option<&[Option<(TransferFunction, TransferFunction)>]>,
    beta: f64,
) -> Vec<f64> {
    let (ro, co) = (blocks.row_offsets(), blocks.col_offsets());
    ms.par_iter()
        .zip(omega.par_iter())
        .map(|(m, &w)| {
            let s = Complex64::new(0.0, w);
            let mut k = m / Complex64::new(beta, 0.0);
            for (i, b) in blocks.blocks.iter().enumerate() {
                let di = d[i].eval(s);
                for a in 0..b.outputs {
                    k.row_mut(ro[i] + a).iter_mut().for_each(|x| *x *= di);
                }
                let dinv = Complex64::new(1.0, 0.0) / di;
                for a in 0..b.inputs {
                    k.column_mut(co[i] + a).iter_mut().for_each(|x| *x *= dinv);
                }
            }
            if let Some(g) = g {
                for (i, b) in blocks.blocks.iter().enumerate() {
                    if let Some((gh, gs)) = &g[i] {
                        let (h, f) = (gh.eval(s), gs.eval(s));
                        for a in 0..b.inputs.min(b.outputs) {
                            k[(ro[i] + a, co[i] + a)] -= h;
                        }
                        for a in 0..b.inputs {
                            k.column_mut(co[i] + a).iter_mut().for_each(|x| *x *= f);
                        }
                    }
                }
            }
            sigma_max(&k)
        })
        .collect()
}

/// Maximum of a series, `NaN` (and so never chosen) if any entry is `NaN`.
fn max_of(v: &[f64]) -> f64 {
    v.iter().fold(f64::NEG_INFINITY, |a, &x| {
        if x.is_nan() || a.is_nan() {
            f64::NAN
        } else {
            a.max(x)
        }
    })
}

/// `Γ(ω)` of one frequency for constant scalings: `d[i] > 0` per block and `g[i]` (the
/// value of `G_h(jω)/j`, `0` where none) per block.
fn gamma_point(m: &CMatrix, blocks: &BlockStructure, beta: f64, d: &[f64], g: &[f64]) -> f64 {
    let (ro, co) = (blocks.row_offsets(), blocks.col_offsets());
    let mut k = m / Complex64::new(beta, 0.0);
    for (i, b) in blocks.blocks.iter().enumerate() {
        for a in 0..b.outputs {
            k.row_mut(ro[i] + a).iter_mut().for_each(|x| *x *= d[i]);
        }
        for a in 0..b.inputs {
            k.column_mut(co[i] + a).iter_mut().for_each(|x| *x /= d[i]);
        }
    }
    for (i, b) in blocks.blocks.iter().enumerate() {
        if g[i] != 0.0 {
            let f = 1.0 / (1.0 + g[i] * g[i]).sqrt();
            for a in 0..b.inputs.min(b.outputs) {
                k[(ro[i] + a, co[i] + a)] -= Complex64::new(0.0, g[i]);
            }
            for a in 0..b.inputs {
                k.column_mut(co[i] + a).iter_mut().for_each(|x| *x *= f);
            }
        }
    }
    sigma_max(&k)
}

/// Largest `e ∈ [0, e_max]` such that `f(±e') ≤ level` for every `e'` on the ladder
/// `e_max 2^−j` (`j = SENSITIVITY_LADDER … 0`) up to `e`: the ladder is climbed from
/// below (`f` need not be monotone: a step of `g` may cross zero), and the first failing
/// rung is refined by bisection. `f(0)` is assumed to be within the level.
fn allowed_step(f: impl Fn(f64) -> f64, level: f64, e_max: f64) -> f64 {
    let ok = |e: f64| f(e) <= level && f(-e) <= level;
    let mut lo = 0.0;
    for j in (0..=SENSITIVITY_LADDER).rev() {
        let e = e_max * 0.5f64.powi(j as i32);
        if !ok(e) {
            let mut hi = e;
            for _ in 0..SENSITIVITY_BISECTIONS {
                let mid = 0.5 * (lo + hi);
                if ok(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return lo;
        }
        lo = e;
    }
    e_max
}

/// Fits the scalings for the next K-step *to the objective*, not only to the data.
///
/// The frequency-wise data of the μ upper bound (`d_i(ω)`, `g_i(ω)` in the Γ form at
/// `β_ω = μ̄(ω)`) are converted to the common level `β = (1 + beta_margin)·μ̄_peak`
/// (`d` unchanged, `g ← g β_ω/β`, which keeps the LMI of the bound feasible, so the data
/// satisfy `Γ(ω) ≤ 1`). The weights come from the sensitivity of `Γ` to each datum:
/// at every frequency and for every block, the largest relative change `e` of `d_i`
/// (and absolute change of `g_i`, relative to `√(1 + g_i²)`) that keeps `Γ ≤ L = 1 +
/// refit_tolerance` is found by bisection, and the block's fit gets weight `1/e` there
/// with tolerance `1/max w` (so every point is allowed its own error; a real block whose
/// `g` is large is insensitive to its `d`, and μ far below the peak leaves a wide
/// margin). Each round fits every block in parallel ([`fit_magnitude`], [`fit_g`]), then
/// evaluates `Γ_fit(ω)` on the current closed loop ([`scaled_objective`]); where it
/// exceeds `L` all weights at that frequency grow by `(Γ_fit/L)²` (capped,
/// Lawson-style), which also raises the order the fits need. Rounds stop when
/// `max_ω Γ_fit ≤ L` or after `refit_rounds`. Every round's fits are candidates with
/// and without their G-scales, and so are the previous iteration's scalings (`prev`,
/// re-evaluated at the new `β`) when they have G-scales; the smallest `max_ω Γ_fit` wins: the current
/// controller achieves that `γ` on the next scaled plant.
fn fit_scalings(
    sweep: &MuSweep,
    ms: &[CMatrix],
    blocks: &BlockStructure,
    settings: &DkSettings,
    prev: Option<&Scalings>,
) -> Scalings {
    let nb = blocks.blocks.len();
    let nw = sweep.omega.len();
    let (_, peak) = sweep.peak_upper();
    let beta = peak * (1.0 + settings.beta_margin);
    let level = 1.0 + settings.refit_tolerance;
    let use_g = settings.use_g && blocks.has_real();
    let is_real: Vec<bool> = blocks
        .blocks
        .iter()
        .map(|b| b.kind == BlockKind::Real)
        .collect();
    // Data at level β, normalised by the last block.
    let d_data: Vec<Vec<f64>> = (0..nb)
        .map(|b| {
            (0..nw)
                .map(|k| sweep.block_d[k][b] / sweep.block_d[k][nb - 1])
                .collect()
        })
        .collect();
    let g_data: Vec<Vec<f64>> = (0..nb)
        .map(|b| {
            (0..nw)
                .map(|k| {
                    if use_g && is_real[b] {
                        sweep.block_g[k][b] * sweep.upper[k] / beta
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    // Per-frequency levels and sensitivity weights per block and frequency.
    let levels: Vec<f64> = (0..nw)
        .into_par_iter()
        .map(|k| {
            let d: Vec<f64> = (0..nb).map(|b| d_data[b][k]).collect();
            let g: Vec<f64> = (0..nb).map(|b| g_data[b][k]).collect();
            let own = gamma_point(&ms[k], blocks, beta, &d, &g);
            level * own.max(settings.fit_level_floor)
        })
        .collect();
    let sens: Vec<(Vec<f64>, Vec<f64>)> = (0..nw)
        .into_par_iter()
        .map(|k| {
            let d: Vec<f64> = (0..nb).map(|b| d_data[b][k]).collect();
            let g: Vec<f64> = (0..nb).map(|b| g_data[b][k]).collect();
            let lev = levels[k];
            let mut wd = vec![0.0; nb];
            let mut wg = vec![0.0; nb];
            for b in 0..nb.saturating_sub(1) {
                let e = allowed_step(
                    |e| {
                        let mut dd = d.clone();
                        dd[b] *= e.exp();
                        gamma_point(&ms[k], blocks, beta, &dd, &g)
                    },
                    lev,
                    SENSITIVITY_MAX_LOG_STEP,
                );
                wd[b] = 1.0 / e.max(SENSITIVITY_MIN_STEP);
                if use_g && is_real[b] {
                    let scale = (1.0 + g[b] * g[b]).sqrt();
                    let e = allowed_step(
                        |e| {
                            let mut gg = g.clone();
                            gg[b] += e * scale;
                            gamma_point(&ms[k], blocks, beta, &d, &gg)
                        },
                        lev,
                        SENSITIVITY_MAX_LOG_STEP,
                    );
                    wg[b] = 1.0 / e.max(SENSITIVITY_MIN_STEP);
                }
            }
            (wd, wg)
        })
        .collect();
    let mut wd: Vec<Vec<f64>> = (0..nb)
        .map(|b| (0..nw).map(|k| sens[k].0[b]).collect())
        .collect();
    let mut wg: Vec<Vec<f64>> = (0..nb)
        .map(|b| (0..nw).map(|k| sens[k].1[b]).collect())
        .collect();
    let mut best: Option<Scalings> = None;
    let mut notes = Vec::new();
    let (mut cand_d, mut cand_g) = (f64::INFINITY, f64::INFINITY);
    let (mut best_d, mut best_g): (Option<Scalings>, Option<Scalings>) = (None, None);
    for round in 0..settings.refit_rounds.max(1) {
        let fitted: Vec<(TransferFunction, GPair, Option<String>)> = (0..nb)
            .into_par_iter()
            .map(|b| {
                if b + 1 == nb {
                    return (TransferFunction::constant(1.0), None, None);
                }
                let wmax = wd[b].iter().copied().fold(0.0, f64::max);
                let opts = FitOptions {
                    max_order: settings.max_fit_order,
                    tol: 1.0 / (wmax * std::f64::consts::LN_10),
                    ..FitOptions::default()
                };
                let mut err = None;
                let d = match fit_magnitude(&sweep.omega, &d_data[b], Some(&wd[b]), &opts) {
                    Ok(f) => f.tf,
                    Err(e) => {
                        err = Some(format!("D fit of block {} failed ({e})", b + 1));
                        TransferFunction::constant(1.0)
                    }
                };
                let g = if use_g && is_real[b] {
                    let wmax = wg[b].iter().copied().fold(0.0, f64::max);
                    let gopts = GFitOptions {
                        max_order: settings.max_fit_order,
                        tol: 1.0 / wmax,
                        ..GFitOptions::default()
                    };
                    match fit_g(&sweep.omega, &g_data[b], Some(&wg[b]), &gopts) {
                        Ok(f) if f.order > 0 => Some((f.gh, f.gs)),
                        Ok(_) => None,
                        Err(e) => {
                            err = Some(format!("G fit of block {} failed ({e})", b + 1));
                            None
                        }
                    }
                } else {
                    None
                };
                (d, g, err)
            })
            .collect();
        let d: Vec<TransferFunction> = fitted.iter().map(|f| f.0.clone()).collect();
        let g: Vec<Option<(TransferFunction, TransferFunction)>> =
            fitted.iter().map(|f| f.1.clone()).collect();
        if round == 0 {
            notes.extend(fitted.iter().filter_map(|f| f.2.clone()));
        }
        let obj_d = scaled_objective(ms, &sweep.omega, blocks, &d, None, beta);
        let mut obj = obj_d.clone();
        let mut chosen_g = None;
        let candidate = |g: Option<Vec<GPair>>, bound: f64| Scalings {
            d: d.clone(),
            g,
            beta,
            bound,
            note: String::new(),
            alternative: None,
        };
        if max_of(&obj_d) < cand_d {
            cand_d = max_of(&obj_d);
            best_d = Some(candidate(None, cand_d));
        }
        if g.iter().any(Option::is_some) {
            let obj_g = scaled_objective(ms, &sweep.omega, blocks, &d, Some(&g), beta);
            if max_of(&obj_g) < cand_g {
                cand_g = max_of(&obj_g);
                best_g = Some(candidate(Some(g.clone()), cand_g));
            }
            if max_of(&obj_g) <= max_of(&obj_d) || max_of(&obj_d).is_nan() {
                obj = obj_g;
                chosen_g = Some(g);
            }
        }
        let bound = max_of(&obj);
        if best
            .as_ref()
            .is_none_or(|b| bound < b.bound || b.bound.is_nan())
        {
            best = Some(Scalings {
                d,
                g: chosen_g,
                beta,
                bound,
                note: String::new(),
                alternative: None,
            });
        }
        if obj.iter().zip(&levels).all(|(o, l)| o <= l) || !bound.is_finite() {
            break;
        }
        for (k, o) in obj.iter().enumerate() {
            if *o > levels[k] {
                let f = (o / levels[k])
                    .min(REFIT_WEIGHT_STEP)
                    .powf(REFIT_WEIGHT_EXPONENT);
                for b in 0..nb {
                    wd[b][k] *= f;
                    wg[b][k] *= f;
                }
            }
        }
    }
    // Candidates whose bound misses the peak level (fits that do not reproduce the data's
    // own bound) are polished against the bound itself (super::polish); a polished set
    // replaces its candidate only if its bound, re-evaluated from the rebuilt transfer
    // functions, is smaller. Fits within the level are left alone, and so are the
    // data-level fits of `fit_level_floor < 1`: there the K-step gains from where the
    // fits follow the data, not from a smaller maximum (on the distillation column a
    // minimax polish stalls at 1.010 where the data-level fits reach 0.992).
    let mut unpolished: Vec<Scalings> = Vec::new();
    if settings.polish && settings.fit_level_floor >= 1.0 {
        let ratio = |d: &[TransferFunction], g: Option<&[GPair]>| {
            let b = max_of(&scaled_objective(ms, &sweep.omega, blocks, d, g, beta));
            (b / level, b)
        };
        let mut polished = Vec::new();
        for cand in [&mut best_d, &mut best_g].into_iter().flatten() {
            let (r0, _) = ratio(&cand.d, cand.g.as_deref());
            if r0.is_nan() || r0 <= 1.0 || !r0.is_finite() {
                continue;
            }
            let Some((d, g)) = super::polish::polish(
                ms,
                &sweep.omega,
                level,
                blocks,
                beta,
                &cand.d,
                super::polish::fitted_g(cand.g.as_deref()).as_deref(),
            ) else {
                continue;
            };
            let (r, bound) = ratio(&d, g.as_deref());
            if r < r0 {
                polished.push(format!(
                    "{} polished {:.4} -> {:.4}",
                    if g.is_some() { "D,G" } else { "D" },
                    cand.bound * beta,
                    bound * beta
                ));
                unpolished.push(Scalings {
                    d: std::mem::replace(&mut cand.d, d),
                    g: std::mem::replace(&mut cand.g, g),
                    beta,
                    bound: cand.bound,
                    note: String::new(),
                    alternative: None,
                });
                cand.bound = bound;
            }
        }
        // D and G together from the polished D-scales and G = 0: never worse than D alone.
        if let Some((bd, rd)) = best_d
            .as_ref()
            .filter(|_| use_g)
            .map(|bd| (bd, ratio(&bd.d, None).0))
            .filter(|(_, rd)| *rd > 1.0)
        {
            let fresh = super::polish::polish(
                ms,
                &sweep.omega,
                level,
                blocks,
                beta,
                &bd.d,
                Some(&super::polish::fresh_g(
                    blocks,
                    NEW_G_ORDER.min(settings.max_fit_order),
                )),
            );
            if let Some((d, Some(g))) = fresh {
                let (r, bound) = ratio(&d, Some(&g));
                let rg = best_g
                    .as_ref()
                    .map_or(f64::INFINITY, |b| ratio(&b.d, b.g.as_deref()).0);
                if g.iter().any(Option::is_some) && r < rd && r < rg {
                    polished.push(format!(
                        "D,G from polished D {:.4} -> {:.4}",
                        bd.bound * beta,
                        bound * beta
                    ));
                    best_g = Some(Scalings {
                        d,
                        g: Some(g),
                        beta,
                        bound,
                        note: String::new(),
                        alternative: None,
                    });
                }
            }
        }
        for cand in [&best_d, &best_g].into_iter().flatten() {
            if best
                .as_ref()
                .is_none_or(|b| cand.bound < b.bound || b.bound.is_nan())
            {
                best = Some(Scalings {
                    d: cand.d.clone(),
                    g: cand.g.clone(),
                    beta,
                    bound: cand.bound,
                    note: String::new(),
                    alternative: None,
                });
            }
        }
        cand_d = best_d.as_ref().map_or(cand_d, |c| c.bound);
        cand_g = best_g.as_ref().map_or(cand_g, |c| c.bound);
        if !polished.is_empty() {
            notes.push(polished.join(", "));
        }
    }
    // Reused D-only scalings would give the same scaled plant and so the same K-step
    // again: the previous scalings compete only when they carry G-scales (β moves).
    if let Some(p) = prev.filter(|p| p.g.is_some()) {
        let bound = max_of(&scaled_objective(
            ms,
            &sweep.omega,
            blocks,
            &p.d,
            p.g.as_deref(),
            beta,
        ));
        if best
            .as_ref()
            .is_none_or(|b| bound < b.bound || b.bound.is_nan())
        {
            notes.push(
                "previous iteration's scalings kept (smaller bound than the new fits)".into(),
            );
            best = Some(Scalings {
                d: p.d.clone(),
                g: p.g.clone(),
                beta,
                bound,
                note: String::new(),
                alternative: None,
            });
        }
    }
    let mut s = best.unwrap_or_else(|| Scalings {
        d: vec![TransferFunction::constant(1.0); nb],
        g: None,
        beta,
        bound: f64::NAN,
        note: String::new(),
        alternative: None,
    });
    // The alternative for a K-step that regresses: the best candidate of the other kind,
    // or else the best fit before its polish (a polished set can make the K-step's
    // controller need a larger back-off).
    let other = if s.g.is_some() { best_d } else { best_g };
    let before = unpolished
        .into_iter()
        .filter(|o| o.bound.is_finite())
        .min_by(|a, b| a.bound.total_cmp(&b.bound));
    s.alternative = other
        .filter(|o| o.bound.is_finite())
        .map(|o| (o, false))
        .or(before.map(|o| (o, true)))
        .map(|(mut o, raw)| {
            o.note = format!(
                "fit bound {:.4} for peak mu {peak:.4} ({}{})",
                o.bound * beta,
                if o.g.is_some() { "with G" } else { "D only" },
                if raw { ", not polished" } else { "" }
            );
            Box::new(o)
        });
    if use_g && s.g.is_none() {
        notes.push("G = 0 used in this iteration (D only)".into());
    }
    notes.push(format!(
        "fit bound {:.4} for peak mu {peak:.4} (D only {:.4}, with G {:.4})",
        s.bound * beta,
        cand_d * beta,
        cand_g * beta
    ));
    s.note = notes.join("; ");
    s
}

/// The K-step on the plant scaled by `s`: H∞ synthesis on `P_DG` (or `P_D`), and, if
/// that fails with G-scales, once more with the D-scales alone (the returned note says
/// so). Returns the solution, the D and G orders and the row's note.
fn scaled_k_step(
    p: &StructuredPlant,
    s: &Scalings,
    hopts: &HinfOptions,
) -> Result<(HinfSolution, usize, usize, String), String> {
    let attempt = |g: Option<&[Option<(TransferFunction, TransferFunction)>]>| {
        let sp = scaled_plant(p, &s.d, g, s.beta)
            .map_err(|e| format!("building the scaled plant failed: {e}"))?;
        let scaled = Partitioned::new(sp.sys.balance_states(), p.n_meas(), p.n_ctrl())
            .map_err(|e| format!("building the scaled plant failed: {e}"))?;
        let sol =
            hinfsyn(&scaled, hopts).map_err(|e| format!("H-infinity synthesis failed: {e}"))?;
        Ok::<_, String>((sol, sp.d_order, sp.g_order))
    };
    match s.g.as_deref() {
        None => attempt(None).map(|(sol, d, g)| (sol, d, g, s.note.clone())),
        Some(g) => match attempt(Some(g)) {
            Ok(first) => {
                let (sol, d, go, note) = beta_search(p, s, g, first, hopts);
                Ok((sol, d, go, format!("{}{note}", s.note)))
            }
            Err(e) => attempt(None).map(|(sol, d, go)| {
                (
                    sol,
                    d,
                    go,
                    format!("{}; with G-scales: {e}; G = 0 used (D only)", s.note),
                )
            }),
        },
    }
}

/// The G-scales of `g`, fitted at level `β₀`, moved to level `β`: the data scale as
/// `g ← g β₀/β` ([`fit_scalings`]), so `G_h ← G_h β₀/β`, and `G_s` is the spectral factor
/// of the new `G_h`. `None` if a factorisation fails.
fn g_at_level(g: &[GPair], ratio: f64) -> Option<Vec<GPair>> {
    g.iter()
        .map(|p| match p {
            None => Some(None),
            Some((gh, _)) => {
                let num: Vec<f64> = gh.num.iter().map(|c| c * ratio).collect();
                let gh = TransferFunction::new(&num, &gh.den).ok()?;
                let gs = super::fit::g_spectral_factor(&gh).ok()?;
                Some(Some((gh, gs)))
            }
        })
        .collect()
}

/// The K-step of D,G–K as a search over the level `β` (Young 1996, §4): with the fitted
/// `D`, `G` moved to level `β` ([`g_at_level`]), `γ(β) ≤ 1` certifies a controller with
/// `μ ≤ β` for those scalings, so the K-step's controller is the one at the smallest
/// such `β`. Unlike D alone, the G-scaled plant is not homogeneous in `β`: the K-step at
/// the fit's level `β₀` (`first`, with `γ₀ = γ(β₀)`) aims at the wrong level whenever
/// `γ₀` is far from one. From `β₀ γ₀` (where D alone would give `γ = 1`) the bracket is
/// widened by factors of [`BETA_WIDEN`] until it holds a feasible and an infeasible
/// level, then bisected [`BETA_BISECTIONS`] times; a K-step that fails counts as
/// infeasible. Returns the controller of the smallest feasible `β` found (the first one
/// if none is smaller), its orders, and a note.
fn beta_search(
    p: &StructuredPlant,
    s: &Scalings,
    g: &[GPair],
    first: (HinfSolution, usize, usize),
    hopts: &HinfOptions,
) -> (HinfSolution, usize, usize, String) {
    let beta0 = s.beta;
    let gamma0 = first.0.closed_loop_norm;
    if !(gamma0.is_finite() && gamma0 > 0.0 && beta0.is_finite()) {
        return (first.0, first.1, first.2, String::new());
    }
    let trial = |beta: f64| -> Option<(HinfSolution, usize, usize)> {
        let gb = g_at_level(g, beta0 / beta)?;
        let sp = scaled_plant(p, &s.d, Some(&gb), beta).ok()?;
        let scaled = Partitioned::new(sp.sys.balance_states(), p.n_meas(), p.n_ctrl()).ok()?;
        let sol = hinfsyn(&scaled, hopts).ok()?;
        Some((sol, sp.d_order, sp.g_order))
    };
    let feasible = |r: &Option<(HinfSolution, usize, usize)>| {
        r.as_ref()
            .is_some_and(|(sol, _, _)| sol.closed_loop_norm <= 1.0)
    };
    let mut steps = 0;
    // (level, solution) of the smallest feasible level, and the largest infeasible one.
    let mut best: Option<(f64, (HinfSolution, usize, usize))> =
        (gamma0 <= 1.0).then(|| (beta0, first.clone()));
    let mut infeasible: Option<f64> = (gamma0 > 1.0).then_some(beta0);
    let mut beta = beta0 * gamma0;
    for _ in 0..BETA_WIDEN_STEPS {
        let r = trial(beta);
        steps += 1;
        if feasible(&r) {
            let sol = r.expect("feasible");
            let next = beta * sol.0.closed_loop_norm.min(1.0 / BETA_WIDEN);
            best = Some((beta, sol));
            if infeasible.is_some() {
                break;
            }
            beta = next;
        } else {
            infeasible = Some(infeasible.map_or(beta, |b: f64| b.max(beta)));
            // Above β₀ the D part alone is feasible at β₀γ₀; a level that is not twice
            // in a row means the K-step fails there, not that β is too small.
            if best.is_some() || steps >= BETA_UP_STEPS {
                break;
            }
            beta *= BETA_WIDEN;
        }
    }
    if let (Some(mut lo), Some((mut hi, _))) = (infeasible, best.as_ref().map(|b| (b.0, ()))) {
        for _ in 0..BETA_BISECTIONS {
            if hi <= lo {
                break;
            }
            let mid = (lo * hi).sqrt();
            let r = trial(mid);
            steps += 1;
            if feasible(&r) {
                best = Some((mid, r.expect("feasible")));
                hi = mid;
            } else {
                lo = mid;
            }
        }
    }
    match best {
        Some((b, sol)) if b != beta0 => {
            let note = format!(
                "; beta search: gamma {gamma0:.4} at beta {beta0:.4}, gamma {:.4} at beta {b:.4} ({steps} K-steps)",
                sol.0.closed_loop_norm
            );
            (sol.0, sol.1, sol.2, note)
        }
        _ => (
            first.0,
            first.1,
            first.2,
            format!(
                "; beta search: no level with gamma <= 1 other than beta {beta0:.4} ({steps} K-steps)"
            ),
        ),
    }
}

/// Runs D–K (or D,G–K when the structure has real blocks and `settings.use_g`).
///
/// `p` is the generalized plant (last `n_ctrl` inputs `u`, last `n_meas` outputs `y`) with
/// the uncertainty structure of `F_l(P, K)`, the performance block last.
///
/// # Errors
/// [`DkError`] only when not even the first iteration succeeds; every later failure is a
/// status of the returned [`DkResult`].
pub fn dk_iteration(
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
    let hopts = HinfOptions {
        tol: settings.gamma_tolerance,
        ..HinfOptions::default()
    };
    let mut rows: Vec<DkRow> = Vec::new();
    let mut best: Option<(usize, StateSpace, MuSweep)> = None;
    // Whether the best iterate reached the target and passed `observer.admissible`.
    let mut best_accepted = false;
    // The last iterate that reached the target but was not admissible, and why.
    let mut rejected: Option<(usize, String)> = None;
    let mut scalings: Option<Scalings> = None;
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
            Some(s) => match scaled_k_step(p, s, &hopts) {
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
                    .and_then(|s| scaled_k_step(p, &s, &hopts).ok())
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
            let retried = scaled_k_step(p, alt, &hopts).and_then(|r| {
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
        if stop.is_none() && !last {
            let t_stage = Instant::now();
            let fitted = FrequencyEvaluator::new(&cl).eval_grid(&sweep.omega);
            match fitted {
                Ok(ms) => {
                    scalings = Some(fit_scalings(
                        &sweep,
                        &ms,
                        blocks,
                        settings,
                        scalings.as_ref(),
                    ));
                    observer.stage(it, DkStage::Fit, t_stage.elapsed().as_secs_f64());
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
