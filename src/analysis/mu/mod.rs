//! Structured singular value `μ_Δ(M)` for complex and mixed real/complex block structures.
//!
//! For `M ∈ C^{p×q}` (`p = Σ outputs`, `q = Σ inputs` of the blocks of a
//! [`BlockStructure`]) and `Δ = diag(Δ₁, …, Δ_N) ∈ C^{q×p}` in the structure,
//!
//! ```text
//!   μ_Δ(M) = 1 / min { σ̄(Δ) : Δ in the structure, det(I − M Δ) = 0 }
//! ```
//!
//! (`μ = 0` if no structured `Δ` makes `I − MΔ` singular). μ itself is NP-hard for mixed
//! structures; this module computes the standard bounds `lower ≤ μ ≤ upper`:
//!
//! * [`mu_upper`] computes the D,G-scaling bound of Fan, Tits & Doyle (1991) and Young, Newlin &
//!   Doyle (1995) with a checked certificate ([`MuCertificate`]);
//! * [`mu_lower`] runs a power iteration (Packard & Doyle 1993; Young & Doyle 1990) that returns
//!   an explicit destabilising `Δ`, checked;
//! * [`mu_bounds`] computes both;
//! * [`mu_sweep`] computes both on a frequency grid of a stable state-space system, in parallel.
//!
//! References:
//! * A. Packard, J. Doyle, "The complex structured singular value", Automatica 29(1), 1993.
//! * M. K. H. Fan, A. L. Tits, J. C. Doyle, "Robustness in the presence of mixed parametric
//!   uncertainty and unmodeled dynamics", IEEE Trans. Automat. Control 36(1), 1991.
//! * P. M. Young, M. P. Newlin, J. C. Doyle, "Computing bounds for the mixed μ problem",
//!   Int. J. Robust Nonlinear Control 5(6), 1995.
//! * P. M. Young, J. C. Doyle, "Computation of μ with real and complex uncertainties",
//!   Proc. 29th IEEE CDC, 1990.
//! * A. S. Lewis, M. L. Overton, "Nonsmooth optimization via quasi-Newton methods",
//!   Math. Programming 141, 2013 (BFGS on eigenvalue functions).

// Comparisons written as `!(x > 0.0)` are meant to reject NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod linalg;
pub mod lower;
pub mod sweep;
#[cfg(test)]
mod tests;
pub mod upper;

pub use lower::{mu_lower, MuLower};
pub use sweep::{mu_sweep, mu_sweep_observed, MuSweep, SweepOptions};
pub use upper::{
    gamma_condition, mu_upper, mu_upper_warm, CertificateCheck, MuCertificate, MuScaling, MuUpper,
    UpperStatus,
};

use crate::lti::{BlockError, BlockStructure};
use crate::lti::{CMatrix, LtiError};

/// Default BFGS iterations per smoothing stage of the upper bound.
pub const DEFAULT_UPPER_ITERATIONS: usize = 300;
/// Default relative stopping tolerance of the upper-bound optimisation.
pub const DEFAULT_UPPER_RTOL: f64 = 1e-7;
/// Default smoothing parameters (relative to the current `β²`) of the log-sum-exp stages.
pub const DEFAULT_SMOOTHING: [f64; 3] = [1e-2, 1e-4, 1e-6];
/// Default factor `c` of the certificate tolerance `c · ε · (p + q) · scale`.
pub const DEFAULT_CERTIFICATE_FACTOR: f64 = 1e3;
/// Default number of seeded restarts of the lower-bound power iteration.
pub const DEFAULT_LOWER_RESTARTS: usize = 6;
/// Cap on the real-block G scalings of the second, bounded-G candidate for structures with
/// real blocks: the unbounded optimum's `1×1` real-block G are held at this limit where they
/// exceed it and the other scalings re-optimised (the smaller certified bound of the two
/// candidates is reported). Without a cap the optimal G of a real channel that
/// hardly matters tends to infinity, and the LMI certificate of such a bound can fail by
/// rounding (seen on robust-stability sweeps of the paper's mixed structure between 4 and
/// 12 rad/s, where the bound fell back to σ̄(M), 20× too high); the capped optimum then
/// certifies.
pub const RETRY_G_MAX: f64 = 1e3;
/// Default iterations per power-iteration run.
pub const DEFAULT_LOWER_ITERATIONS: usize = 80;
/// Default seed of the lower-bound restarts.
pub const DEFAULT_SEED: u64 = 0x5EED_0F0C_u64;
/// Default relative tolerance of the lower-bound check `σ_min(I − MΔ) ≤ tol · (1 + σ̄(MΔ))`.
pub const DEFAULT_LOWER_CHECK_TOL: f64 = 1e-8;

/// Settings of the μ bounds. Every default is a named constant of this module.
#[derive(Debug, Clone, PartialEq)]
pub struct MuOptions {
    /// BFGS iterations per smoothing stage of the upper bound ([`DEFAULT_UPPER_ITERATIONS`]).
    pub upper_iterations: usize,
    /// Relative decrease of `β²` below which a stage stops ([`DEFAULT_UPPER_RTOL`]).
    pub upper_rtol: f64,
    /// Smoothing parameters `t/β²` of the successive stages, decreasing
    /// ([`DEFAULT_SMOOTHING`]).
    pub smoothing: Vec<f64>,
    /// Certificate tolerance factor ([`DEFAULT_CERTIFICATE_FACTOR`]).
    pub certificate_factor: f64,
    /// Seeded restarts of the power iteration ([`DEFAULT_LOWER_RESTARTS`]); the first run
    /// starts from the upper bound's scaled singular vector when available.
    pub lower_restarts: usize,
    /// Iterations per power-iteration run ([`DEFAULT_LOWER_ITERATIONS`]).
    pub lower_iterations: usize,
    /// Seed of the restarts ([`DEFAULT_SEED`]).
    pub seed: u64,
    /// Tolerance of the lower-bound singularity check ([`DEFAULT_LOWER_CHECK_TOL`]).
    pub lower_check_tol: f64,
    /// Limit on `|block_g|` of `1×1` real blocks in the upper bound (default `∞`; see also [`RETRY_G_MAX`]). The
    /// optimal G of a real channel that hardly matters can be huge, which is hard to fit
    /// by a low-order rational G(s) in D,G–K; a finite limit trades a slightly larger
    /// certified bound for bounded scalings.
    pub g_max: f64,
    /// Improve lower bounds of structures with real blocks by a projected ascent on the
    /// real parameters, and of purely real structures also by seeded random parameter
    /// starts (default `true`).
    pub lower_local_search: bool,
    /// Wall-clock limit (default none). A bound of one matrix stops improving at it: the
    /// upper bound's BFGS stages end and the best scalings so far are certified as usual,
    /// the lower bound keeps the candidates evaluated so far (each checked as usual), so
    /// both stay proven bounds, only looser. A sweep
    /// ([`sweep::mu_sweep`]) starts no frequency after it and fails with
    /// [`MuError::TimeLimit`].
    pub deadline: Option<std::time::Instant>,
}

/// `true` once `deadline` has passed.
pub(crate) fn expired(deadline: Option<std::time::Instant>) -> bool {
    deadline.is_some_and(|d| std::time::Instant::now() >= d)
}

impl Default for MuOptions {
    fn default() -> Self {
        Self {
            upper_iterations: DEFAULT_UPPER_ITERATIONS,
            upper_rtol: DEFAULT_UPPER_RTOL,
            smoothing: DEFAULT_SMOOTHING.to_vec(),
            certificate_factor: DEFAULT_CERTIFICATE_FACTOR,
            lower_restarts: DEFAULT_LOWER_RESTARTS,
            lower_iterations: DEFAULT_LOWER_ITERATIONS,
            seed: DEFAULT_SEED,
            lower_check_tol: DEFAULT_LOWER_CHECK_TOL,
            lower_local_search: true,
            g_max: f64::INFINITY,
            deadline: None,
        }
    }
}

impl MuOptions {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`MuError::InvalidOptions`] naming the first bad field.
    pub fn validate(&self) -> Result<(), MuError> {
        let bad = |s: &str| Err(MuError::InvalidOptions(s.to_string()));
        if self.upper_iterations == 0 {
            return bad("upper_iterations must be positive");
        }
        if !(self.upper_rtol > 0.0 && self.upper_rtol < 1.0) {
            return bad("upper_rtol must lie in (0, 1)");
        }
        if self.smoothing.iter().any(|t| !(t.is_finite() && *t > 0.0)) {
            return bad("smoothing parameters must be positive and finite");
        }
        if !(self.certificate_factor.is_finite() && self.certificate_factor >= 1.0) {
            return bad("certificate_factor must be finite and at least 1");
        }
        if !(self.g_max > 0.0) {
            return bad("g_max must be positive (use infinity for no limit)");
        }
        if self.lower_iterations == 0 {
            return bad("lower_iterations must be positive");
        }
        if !(self.lower_check_tol > 0.0 && self.lower_check_tol < 1.0) {
            return bad("lower_check_tol must lie in (0, 1)");
        }
        Ok(())
    }
}

/// Errors of the μ computations (bad input or a failed eigen/singular value solve).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MuError {
    /// The block structure is invalid or does not fit the matrix.
    #[error(transparent)]
    Block(#[from] BlockError),
    /// The matrix has a NaN or infinite entry.
    #[error("matrix has a non-finite entry")]
    NonFinite,
    /// An eigenvalue or singular value iteration did not converge.
    #[error("{0} did not converge")]
    NoConvergence(&'static str),
    /// Invalid settings.
    #[error("invalid mu options: {0}")]
    InvalidOptions(String),
    /// A frequency of a sweep is negative or not finite.
    #[error("frequency {0} rad/s is not a finite non-negative number")]
    InvalidFrequency(f64),
    /// Frequency response failure.
    #[error(transparent)]
    Lti(#[from] LtiError),
    /// The system of a sweep is not stable.
    #[error("system is not stable: spectral abscissa {abscissa:.3e}")]
    Unstable {
        /// Largest real part of the poles.
        abscissa: f64,
    },
    /// A warm start does not match the structure.
    #[error("warm-start scaling does not match the block structure: {0}")]
    WarmStart(String),
    /// The time limit ([`MuOptions::deadline`]) passed before a sweep had every frequency.
    #[error("time limit reached after {done} of {total} frequencies")]
    TimeLimit {
        /// Frequencies finished.
        done: usize,
        /// Frequencies of the grid.
        total: usize,
    },
}

/// Both bounds `lower.value ≤ μ_Δ(M) ≤ upper.value`.
#[derive(Debug, Clone)]
pub struct MuBounds {
    /// Certified upper bound with its D,G certificate.
    pub upper: MuUpper,
    /// Lower bound with its destabilising perturbation.
    pub lower: MuLower,
}

/// Upper and lower bounds of `μ_Δ(M)`.
///
/// The lower bound's first power-iteration run starts from the upper bound's scaled
/// worst-case vectors, then [`MuOptions::lower_restarts`] seeded runs follow.
///
/// # Errors
/// As [`mu_upper`] and [`mu_lower`].
pub fn mu_bounds(m: &CMatrix, s: &BlockStructure, opts: &MuOptions) -> Result<MuBounds, MuError> {
    let upper = mu_upper(m, s, opts)?;
    let lower = lower::mu_lower_with_hint(m, s, opts, Some(&upper))?;
    Ok(MuBounds { upper, lower })
}

/// Validates the matrix against the structure.
fn check_input(m: &CMatrix, s: &BlockStructure) -> Result<(), MuError> {
    s.check_matrix(m.nrows(), m.ncols())?;
    if m.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err(MuError::NonFinite);
    }
    Ok(())
}
