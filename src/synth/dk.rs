//! μ synthesis by D–K iteration (complex structures) and D,G–K iteration (mixed
//! structures).
//!
//! Each iteration `i`:
//!
//! 1. **K-step**: H∞ synthesis on the scaled plant. Iteration 1 uses `D = I, G = 0`, so
//!    its controller has the plant's order. Later iterations use `P_D = D P D⁻¹` (D–K) or
//!    `P_DG` with `F_l(P_DG, K) = (D F_l(P, K) D⁻¹/β − G_h) G_s` (D,G–K; Young 1996, and
//!    [`super::scale`]).
//! 2. **Analysis**: the *unscaled* closed loop `M = F_l(P, K)` is swept with the certified
//!    μ upper bound of [`crate::analysis::mu`] on the design's own structure; its peak is
//!    the table's "Peak μ value".
//! 3. **Fit**: per block, the frequency-wise scaling magnitude `d_i(ω)` is fitted by a
//!    stable minimum-phase transfer function of the lowest adequate order (weights favour
//!    frequencies where μ is near its peak); for real blocks the frequency-wise `g_i(ω)` is
//!    fitted by `G_h`, `G_s` at the level `β` = the current peak. A G fit that fails falls
//!    back to `G = 0` for that iteration, and the row says so.
//!
//! The iteration stops when peak μ reaches the target, when it improves by less than the
//! stall tolerance (relative) on two consecutive iterations, at the iteration limit, at a
//! deadline, or when a K-step fails; the best iterate is returned with a status naming
//! which. References: Balas, Doyle, Glover, Packard & Smith, *μ-Analysis and Synthesis
//! Toolbox* (1991); Young, "Controller design with real parametric uncertainty", Int. J.
//! Control 65(3), 1996; Gáspár, Szászi & Bokor §3.

use super::fit::{fit_g, fit_magnitude, FitOptions, GFitOptions};
use super::hinf::{hinfsyn, HinfOptions};
use super::scale::scaled_plant;
use crate::analysis::mu::{mu_sweep, MuSweep, SweepOptions};
use crate::analysis::{BlockKind, BlockStructure};
use crate::lti::{StateSpace, TransferFunction};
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
    /// Stop (status `TimeLimit`) when an iteration would start after this instant.
    pub deadline: Option<Instant>,
}

/// Cap on the real-block G scalings of the μ sweeps inside the iteration. The optimal G of
/// a real channel that hardly matters at some frequency is unbounded; such G data cannot be
/// fitted by a low-order G(s) and spoil the scaled plant. Capped G's cost nothing
/// measurable in the bound (the final analysis uses unbounded G) and on the paper's mixed
/// plant take D,G–K from a stall at 1.15 to its floor 1.04.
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
/// Exponent of the fit weights `(μ(ω)/μ_peak)^p`: the fit matters most near the peak.
pub const FIT_WEIGHT_EXPONENT: f64 = 1.0;
/// Smallest fit weight: every frequency keeps some say in the fit.
pub const FIT_WEIGHT_FLOOR: f64 = 0.05;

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
    /// γ achieved by the K-step on the scaled plant.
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
    /// Peak μ stopped improving.
    Stalled,
    /// The iteration limit was reached.
    IterationLimit,
    /// The deadline passed.
    TimeLimit,
    /// A K-step or an analysis failed after at least one successful iteration.
    Failed,
}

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

/// Receives progress of a run (the CLI turns it into a progress bar and table lines).
pub trait DkObserver {
    /// An iteration starts.
    fn iteration_started(&mut self, _iteration: usize) {}
    /// An iteration's row is complete.
    fn row(&mut self, _row: &DkRow) {}
}

/// An observer that ignores everything.
pub struct Silent;
impl DkObserver for Silent {}

/// Fitted scalings for the next K-step.
struct Scalings {
    d: Vec<TransferFunction>,
    g: Option<Vec<Option<(TransferFunction, TransferFunction)>>>,
    beta: f64,
    note: String,
}

/// Fit weights, zero at ω = 0 (the fits work on `ω > 0`; a DC point is analysed, and its
/// scaling is what the fitted transfer function gives there).
fn fit_weights(sweep: &MuSweep) -> Vec<f64> {
    let (_, peak) = sweep.peak_upper();
    sweep
        .upper
        .iter()
        .zip(&sweep.omega)
        .map(|(u, &w)| {
            if w > 0.0 {
                (u / peak).powf(FIT_WEIGHT_EXPONENT).max(FIT_WEIGHT_FLOOR)
            } else {
                0.0
            }
        })
        .collect()
}

/// `(ω, values)` restricted to `ω > 0`.
fn positive(omega: &[f64], values: &[f64]) -> (Vec<f64>, Vec<f64>) {
    omega
        .iter()
        .zip(values)
        .filter(|(w, _)| **w > 0.0)
        .map(|(w, v)| (*w, *v))
        .unzip()
}

fn fit_scalings(sweep: &MuSweep, blocks: &BlockStructure, settings: &DkSettings) -> Scalings {
    let (omega, weights) = positive(&sweep.omega, &fit_weights(sweep));
    let nb = blocks.blocks.len();
    let opts = FitOptions {
        max_order: settings.max_fit_order,
        ..FitOptions::default()
    };
    let mut notes = Vec::new();
    let mut d = Vec::with_capacity(nb);
    for b in 0..nb {
        if b + 1 == nb {
            d.push(TransferFunction::constant(1.0));
            continue;
        }
        let mag: Vec<f64> = sweep.block_d.iter().map(|v| v[b]).collect();
        let (_, mag) = positive(&sweep.omega, &mag);
        match fit_magnitude(&omega, &mag, Some(&weights), &opts) {
            Ok(f) => d.push(f.tf),
            Err(e) => {
                notes.push(format!("D fit of block {} failed ({e}); D = 1 used", b + 1));
                d.push(TransferFunction::constant(1.0));
            }
        }
    }
    let (_, beta) = sweep.peak_upper();
    let g = if settings.use_g && blocks.has_real() {
        let gopts = GFitOptions {
            max_order: settings.max_fit_order,
            ..GFitOptions::default()
        };
        let mut list = Vec::with_capacity(nb);
        let mut failed = false;
        for (b, block) in blocks.blocks.iter().enumerate() {
            if block.kind != BlockKind::Real {
                list.push(None);
                continue;
            }
            let g: Vec<f64> = sweep.block_g.iter().map(|v| v[b]).collect();
            let (_, g) = positive(&sweep.omega, &g);
            match fit_g(&omega, &g, Some(&weights), &gopts) {
                Ok(f) if f.order == 0 => list.push(None),
                Ok(f) => list.push(Some((f.gh, f.gs))),
                Err(e) => {
                    notes.push(format!("G fit of block {} failed ({e})", b + 1));
                    failed = true;
                    list.push(None);
                }
            }
        }
        if failed {
            notes.push("G = 0 used in this iteration (D only)".into());
            None
        } else {
            Some(list)
        }
    } else {
        None
    };
    Scalings {
        d,
        g,
        beta,
        note: notes.join("; "),
    }
}

/// Runs D–K (or D,G–K when the structure has real blocks and `settings.use_g`).
///
/// `p` is the generalized plant (last `n_ctrl` inputs `u`, last `n_meas` outputs `y`),
/// `blocks` its uncertainty structure with the performance block last.
///
/// # Errors
/// [`DkError`] only when not even the first iteration succeeds; every later failure is a
/// status of the returned [`DkResult`].
pub fn dk_iteration(
    p: &StateSpace,
    n_meas: usize,
    n_ctrl: usize,
    blocks: &BlockStructure,
    settings: &DkSettings,
    observer: &mut dyn DkObserver,
) -> Result<DkResult, DkError> {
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
    let mut scalings: Option<Scalings> = None;
    let mut status = DkStatus::IterationLimit;
    let mut reason = format!("iteration limit ({}) reached", settings.max_iterations);
    for it in 1..=settings.max_iterations {
        if let Some(deadline) = settings.deadline {
            if it > 1 && Instant::now() >= deadline {
                status = DkStatus::TimeLimit;
                reason = format!("time limit reached before iteration {it}");
                break;
            }
        }
        observer.iteration_started(it);
        let (plant_k, d_order, g_order, note) = match &scalings {
            None => (p.clone(), 0, 0, String::new()),
            Some(s) => {
                match scaled_plant(p, n_meas, n_ctrl, blocks, &s.d, s.g.as_deref(), s.beta) {
                    Ok(sp) => (
                        sp.sys.balance_states(),
                        sp.d_order,
                        sp.g_order,
                        s.note.clone(),
                    ),
                    Err(e) => {
                        status = DkStatus::Failed;
                        reason = format!("iteration {it}: building the scaled plant failed: {e}");
                        break;
                    }
                }
            }
        };
        let sol = match hinfsyn(&plant_k, n_meas, n_ctrl, &hopts) {
            Ok(s) => s,
            Err(e) if it == 1 => return Err(DkError::FirstSynthesis(e.to_string())),
            Err(e) => {
                status = DkStatus::Failed;
                reason = format!("iteration {it}: H-infinity synthesis failed: {e}");
                break;
            }
        };
        let analysed = p
            .lft_lower(&sol.controller)
            .map_err(|e| e.to_string())
            .and_then(|cl| {
                mu_sweep(&cl, blocks, &settings.omegas, &settings.sweep).map_err(|e| e.to_string())
            });
        let sweep = match analysed {
            Ok(s) => s,
            Err(e) if it == 1 => return Err(DkError::FirstAnalysis(e)),
            Err(e) => {
                status = DkStatus::Failed;
                reason = format!("iteration {it}: mu analysis of the closed loop failed: {e}");
                break;
            }
        };
        let (omega, mu_peak) = sweep.peak_upper();
        let row = DkRow {
            iteration: it,
            controller_order: sol.controller.nstates(),
            d_scale_order: d_order,
            g_scale_order: g_order,
            gamma: sol.gamma,
            mu_peak,
            mu_peak_omega: omega,
            note,
        };
        observer.row(&row);
        rows.push(row);
        let prev_best = best.as_ref().map(|(i, _, _)| rows[*i].mu_peak);
        let stop = if mu_peak <= settings.mu_target {
            Some((
                DkStatus::TargetReached,
                format!(
                    "peak mu {mu_peak:.4} <= target {:.4} at iteration {it}",
                    settings.mu_target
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
            scalings = Some(fit_scalings(&sweep, blocks, settings));
        }
        if prev_best.is_none_or(|b| mu_peak < b) {
            best = Some((rows.len() - 1, sol.controller, sweep));
        }
        if let Some((st, why)) = stop {
            status = st;
            reason = why;
            break;
        }
    }
    let (best, controller, sweep) = best.ok_or_else(|| {
        DkError::Settings("no iteration completed (deadline before the first iteration)".into())
    })?;
    Ok(DkResult {
        status,
        reason,
        rows,
        best,
        controller,
        sweep,
    })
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
