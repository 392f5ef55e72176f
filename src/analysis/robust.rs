//! Robust performance, nominal performance and robust stability of a closed loop.
//!
//! For a closed loop `M = F_l(P, K)` whose inputs and outputs follow a [`BlockStructure`]
//! `Δ = diag(Δ_u, Δ_p)` with the performance block `Δ_p` last (rows `z`, columns `w, n`),
//! partition
//!
//! ```text
//!       ┌ M_uu  M_up ┐   rows: the uncertainty outputs, then z
//!   M = │            │
//!       └ M_pu  M_pp ┘   columns: the uncertainty inputs, then w, n
//! ```
//!
//! and compute the three standard tests (Zhou, Doyle & Glover 1996, §11.3; Balas et al.,
//! *μ-Analysis and Synthesis Toolbox*, 1991):
//!
//! ```text
//!   μ_RP = sup_ω μ_Δ(M(jω))              robust performance,
//!   μ_NP = sup_ω σ̄(M_pp(jω))             nominal performance,
//!   μ_RS = sup_ω μ_Δu(M_uu(jω))          robust stability.
//! ```
//!
//! Both `μ_NP` and `μ_RS` are lower bounds of `μ_RP`: setting the other blocks of `Δ` to
//! zero gives a principal sub-structure, and μ of a principal sub-matrix never exceeds μ
//! of the matrix.
//!
//! [`RobustPartition`] holds the index ranges and the uncertainty-only structure `Δ_u`;
//! [`robust_analysis`] runs the three tests on a frequency grid with certified μ upper
//! bounds and checked lower bounds.

use crate::analysis::mu::SweepOptions;
use crate::analysis::mu::{mu_sweep, mu_upper_warm, MuError, MuOptions, MuScaling, MuSweep};
use crate::lti::{BlockError, BlockKind, BlockStructure};
use crate::lti::{CMatrix, FrequencyEvaluator, LtiError, StateSpace};

/// Relative distance below which two analysis frequencies are one
/// ([`analysis_omegas`]): a pole frequency within rounding of a grid point adds nothing.
pub const FREQUENCY_MERGE_TOLERANCE: f64 = 1e-12;

/// A failure of the closed-loop analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobustError {
    /// The structure has no uncertainty block besides the performance block.
    #[error("the plant's block structure needs uncertainty blocks besides the performance block")]
    NoUncertainty,
    /// The block structure does not fit the closed loop.
    #[error("block structure: {0}")]
    Blocks(#[from] BlockError),
    /// Closing the loop `F_l(P, K)` failed.
    #[error("closing the loop: {0}")]
    ClosedLoop(#[source] LtiError),
    /// Selecting a block of the closed loop failed.
    #[error("closed-loop partition: {0}")]
    Partition(#[source] LtiError),
    /// The μ sweep of robust performance failed.
    #[error("mu analysis: {0}")]
    Performance(#[source] MuError),
    /// The frequency response of the performance block failed.
    #[error("nominal performance: {0}")]
    NominalPerformance(#[source] LtiError),
    /// The μ sweep of robust stability failed.
    #[error("robust stability analysis: {0}")]
    Stability(#[source] MuError),
}

impl RobustError {
    /// True for a structure that does not fit the loop (a bug of the caller, not a
    /// numerical failure).
    pub fn is_internal(&self) -> bool {
        matches!(self, Self::Blocks(_) | Self::Partition(_))
    }

    /// True when a sweep stopped at its deadline ([`MuError::TimeLimit`]).
    pub fn is_time_limit(&self) -> bool {
        matches!(
            self,
            Self::Performance(MuError::TimeLimit { .. })
                | Self::Stability(MuError::TimeLimit { .. })
        )
    }
}

/// Index ranges of `M = F_l(P, K)` under a structure with the performance block last,
/// and the uncertainty-only structure `Δ_u`.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustPartition {
    delta_rows: Vec<usize>,
    delta_cols: Vec<usize>,
    perf_rows: Vec<usize>,
    perf_cols: Vec<usize>,
    rs_blocks: BlockStructure,
}

impl RobustPartition {
    /// The partition of `blocks` (performance block last).
    ///
    /// # Errors
    /// [`RobustError::NoUncertainty`] for a structure of fewer than two blocks.
    pub fn new(blocks: &BlockStructure) -> Result<Self, RobustError> {
        let all = &blocks.blocks;
        let Some(perf) = all.last().filter(|_| all.len() >= 2) else {
            return Err(RobustError::NoUncertainty);
        };
        let (rows, cols) = (blocks.rows(), blocks.cols());
        let (pr, pc) = (perf.outputs, perf.inputs);
        Ok(Self {
            delta_rows: (0..rows - pr).collect(),
            delta_cols: (0..cols - pc).collect(),
            perf_rows: (rows - pr..rows).collect(),
            perf_cols: (cols - pc..cols).collect(),
            rs_blocks: BlockStructure::new(all[..all.len() - 1].to_vec())?,
        })
    }

    /// The uncertainty-only structure `Δ_u`.
    pub fn rs_blocks(&self) -> &BlockStructure {
        &self.rs_blocks
    }

    /// `M_pp`, the performance block of a closed-loop frequency response.
    pub fn performance_block(&self, m: &CMatrix) -> CMatrix {
        sub(m, &self.perf_rows, &self.perf_cols)
    }

    /// `M_uu`, the uncertainty block of a closed-loop frequency response.
    pub fn uncertainty_block(&self, m: &CMatrix) -> CMatrix {
        sub(m, &self.delta_rows, &self.delta_cols)
    }

    /// The system `w, n → z` of a closed loop.
    ///
    /// # Errors
    /// [`LtiError`] if the closed loop is smaller than the structure.
    pub fn performance_system(&self, cl: &StateSpace) -> Result<StateSpace, LtiError> {
        cl.select(&self.perf_cols, &self.perf_rows)
    }

    /// The system of the uncertainty channels of a closed loop.
    ///
    /// # Errors
    /// [`LtiError`] if the closed loop is smaller than the structure.
    pub fn uncertainty_system(&self, cl: &StateSpace) -> Result<StateSpace, LtiError> {
        cl.select(&self.delta_cols, &self.delta_rows)
    }

    /// Upper bound of μ_RS at one frequency: the D,G bound of `M_uu` on `Δ_u`, capped by
    /// `σ̄(M_uu)` (itself an upper bound of μ for any structure); exactly `σ̄(M_uu)` when
    /// `Δ_u` is a single full block. `rp_scaling`, the scalings of the μ_RP bound at the
    /// same frequency, warm-starts the bound with its leading blocks.
    ///
    /// # Errors
    /// [`MuError`] if the bound fails.
    pub fn rs_upper(
        &self,
        m: &CMatrix,
        opts: &MuOptions,
        rp_scaling: Option<&MuScaling>,
    ) -> Result<f64, MuError> {
        let muu = self.uncertainty_block(m);
        let sigma = sigma_max(&muu);
        let n = self.rs_blocks.blocks.len();
        if n == 1 && self.rs_blocks.blocks[0].kind == BlockKind::Full {
            return Ok(sigma);
        }
        let warm = rp_scaling
            .filter(|sc| sc.dhat.len() > n && sc.h.len() > n)
            .map(|sc| MuScaling {
                dhat: sc.dhat[..n].to_vec(),
                h: sc.h[..n].to_vec(),
            });
        Ok(mu_upper_warm(&muu, &self.rs_blocks, opts, warm.as_ref())?
            .value
            .min(sigma))
    }
}

/// `σ̄(m)`, the largest singular value (0 for an empty matrix).
pub fn sigma_max(m: &CMatrix) -> f64 {
    if m.is_empty() {
        0.0
    } else {
        m.singular_values().iter().copied().fold(0.0, f64::max)
    }
}

fn sub(m: &CMatrix, rows: &[usize], cols: &[usize]) -> CMatrix {
    CMatrix::from_fn(rows.len(), cols.len(), |i, j| m[(rows[i], cols[j])])
}

/// Peaks of the three tests of one closed loop on one structure.
#[derive(Debug, Clone)]
pub struct RobustAnalysis {
    /// Peak of the certified μ upper bound (robust performance).
    pub mu_peak: f64,
    /// Its frequency [rad/s].
    pub mu_peak_omega: f64,
    /// Peak of the checked μ lower bound.
    pub mu_lower_peak: f64,
    /// Peak of σ̄ of the performance block (nominal performance).
    pub nominal_performance_peak: f64,
    /// Peak μ over the uncertainty blocks only (robust stability).
    pub robust_stability_peak: f64,
    /// Every bound on the sweep was certified.
    pub certified: bool,
    /// The robust-performance sweep (with its refinement points).
    pub sweep: MuSweep,
}

/// The analysis frequencies of a closed loop: the grid, ω = 0, and the damped natural
/// frequencies `|Im λ|` of its complex poles inside the grid's span (a peak between grid
/// points near a lightly damped or slow pole must not be missed; the sweep's refinement
/// then works around the largest value).
pub fn analysis_omegas(grid: &[f64], cl: &StateSpace) -> Vec<f64> {
    let hi = grid.iter().copied().fold(0.0, f64::max);
    let mut w: Vec<f64> = grid.to_vec();
    w.push(0.0);
    for p in cl.poles() {
        let f = p.im.abs();
        if p.im > 0.0 && f.is_finite() && f <= hi {
            w.push(f);
        }
    }
    w.sort_by(f64::total_cmp);
    w.dedup_by(|a, b| (*a - *b).abs() <= FREQUENCY_MERGE_TOLERANCE * b.abs().max(1e-300));
    w
}

/// Robust-performance (with lower bounds), nominal-performance and robust-stability
/// analysis of `M = F_l(plant, k)` on `blocks` (performance block last), on
/// [`analysis_omegas`] of `grid`. μ_NP is taken at the robust-performance sweep's
/// frequencies (grid and refinement); μ_RS is a sweep of upper bounds on the same
/// analysis frequencies.
///
/// # Errors
/// [`RobustError::ClosedLoop`] if the loop cannot be closed; [`RobustError::Performance`],
/// [`RobustError::NominalPerformance`], [`RobustError::Stability`] if a test fails (an
/// unstable closed loop among them); [`RobustError::NoUncertainty`],
/// [`RobustError::Blocks`], [`RobustError::Partition`] if `blocks` do not fit the loop.
pub fn robust_analysis(
    plant: &StateSpace,
    blocks: &BlockStructure,
    k: &StateSpace,
    grid: &[f64],
) -> Result<RobustAnalysis, RobustError> {
    robust_analysis_until(plant, blocks, k, grid, None)
}

/// [`robust_analysis`] whose sweeps start no frequency after `deadline`.
///
/// # Errors
/// As [`robust_analysis`]; a sweep stopped by the deadline is
/// [`RobustError::Performance`] or [`RobustError::Stability`] holding
/// [`MuError::TimeLimit`] (see [`RobustError::is_time_limit`]).
pub fn robust_analysis_until(
    plant: &StateSpace,
    blocks: &BlockStructure,
    k: &StateSpace,
    grid: &[f64],
    deadline: Option<std::time::Instant>,
) -> Result<RobustAnalysis, RobustError> {
    let cl = plant.lft_lower(k).map_err(RobustError::ClosedLoop)?;
    let omegas = analysis_omegas(grid, &cl);
    let mut opts = SweepOptions::default();
    opts.mu.deadline = deadline;
    let sweep = mu_sweep(&cl, blocks, &omegas, &opts).map_err(RobustError::Performance)?;
    let (mu_peak_omega, mu_peak) = sweep.peak_upper();
    let (_, mu_lower_peak) = sweep.peak_lower();
    let certified = sweep.certified.iter().all(|&c| c);
    let parts = RobustPartition::new(blocks)?;
    let np_sys = parts
        .performance_system(&cl)
        .map_err(RobustError::Partition)?;
    let ev = FrequencyEvaluator::new(&np_sys);
    let mut nominal_performance_peak = 0.0f64;
    for &w in &sweep.omega {
        let g = ev.eval(w).map_err(RobustError::NominalPerformance)?;
        nominal_performance_peak = nominal_performance_peak.max(sigma_max(&g));
    }
    let rs_sys = parts
        .uncertainty_system(&cl)
        .map_err(RobustError::Partition)?;
    let rs_opts = SweepOptions {
        lower: false,
        ..opts
    };
    let rs =
        mu_sweep(&rs_sys, parts.rs_blocks(), &omegas, &rs_opts).map_err(RobustError::Stability)?;
    Ok(RobustAnalysis {
        mu_peak,
        mu_peak_omega,
        mu_lower_peak,
        nominal_performance_peak,
        robust_stability_peak: rs.peak_upper().1,
        certified,
        sweep,
    })
}
