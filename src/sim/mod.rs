//! Time simulation: exact zero-order-hold discretization, road profiles, response metrics.
//!
//! A continuous system `ẋ = A x + B u, y = C x + D u` driven by an input held constant
//! over each step `[t_k, t_k + dt)` (zero-order hold) is sampled *exactly* by
//!
//! ```text
//!   x_{k+1} = Φ x_k + Γ u_k,   y_k = C x_k + D u_k,
//!   Φ = e^{A dt},   Γ = ∫_0^dt e^{A s} ds · B,
//! ```
//!
//! where `Φ` and `Γ` are read off one matrix exponential of the augmented matrix
//! `[[A, B], [0, 0]]·dt` (Van Loan 1978). No integration error is committed: the only
//! approximation is the hold of the input itself.
//!
//! - [`zoh`] → [`crate::lti::DiscreteStateSpace`] `(Φ, Γ, C, D)`, [`simulate`] → [`Response`] (fixed step, divergence detected
//!   as a typed error, never NaN or infinity in an output);
//! - [`bump`] → [`RoadProfile`]: the 1 − cos bump met by the front and, `wheelbase/V`
//!   later, the rear wheel;
//! - [`Metrics`]: peak, RMS and 2 % settling time per signal;
//! - [`bump::bump_run`]: bump responses of closed loops on the flexible half-car;
//! - [`sampled::sampled_vehicles`]: closed-loop stability over sampled vehicles.
//!
//! References: C. F. Van Loan, "Computing integrals involving the matrix exponential",
//! IEEE Trans. Automat. Control 23(3), 1978; A. H. Al-Mohy & N. J. Higham, "A new scaling
//! and squaring algorithm for the matrix exponential", SIAM J. Matrix Anal. Appl. 31(3),
//! 2009 (the algorithm behind nalgebra's `exp`); G. F. Franklin, J. D. Powell &
//! M. Workman, *Digital Control of Dynamic Systems*, 3rd ed., 1998, §4.3.

pub mod bump;
mod metrics;
mod road;
pub mod sampled;
mod zoh;

pub use metrics::{Metrics, SETTLING_FRACTION};
pub use road::{bump, RoadProfile};
pub use zoh::{
    simulate, simulate_discrete, simulate_with, zoh, Response, SimSettings,
    DEFAULT_DIVERGENCE_LIMIT,
};

/// Errors of discretization, simulation and road-profile generation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The time step is not a positive finite number.
    #[error("time step must be positive and finite, got {0}")]
    InvalidStep(f64),
    /// Input data do not conform to the system.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// An input sample is NaN or infinite.
    #[error("input {input} is not finite at step {step}")]
    NonFiniteInput {
        /// Sample index (row of the input matrix).
        step: usize,
        /// Input index (column of the input matrix).
        input: usize,
    },
    /// The matrix exponential of `A·dt` overflowed or produced a non-finite entry.
    #[error(
        "discretization failed: e^(A dt) is not finite for dt = {dt} (1-norm of A·dt = {norm:.3e})"
    )]
    Discretization {
        /// The time step.
        dt: f64,
        /// 1-norm of the augmented matrix `[[A, B], [0, 0]]·dt`.
        norm: f64,
    },
    /// The state left the divergence limit (or became non-finite): the simulated system
    /// is unstable or the inputs drive it out of any meaningful range.
    #[error("simulation diverged at t = {time} s (step {step}): |x|_inf = {magnitude:.3e}")]
    Unstable {
        /// Time at which the divergence was detected.
        time: f64,
        /// Step index at which it was detected.
        step: usize,
        /// Largest state magnitude at that step (infinite if non-finite).
        magnitude: f64,
    },
    /// A road-profile or metric parameter is out of range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
}
