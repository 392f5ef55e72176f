//! H∞ output-feedback synthesis by γ-iteration for the general plant.
//!
//! The generalized plant, a [`Partitioned`] (last `n_ctrl` inputs are `u`, last `n_meas`
//! outputs are `y`)
//!
//! ```text
//!        ┌─────────┐
//!   w ──►│         ├──► z        ẋ = A x + B1 w + B2 u
//!        │    P    │             z = C1 x + D11 w + D12 u
//!   u ──►│         ├──► y        y = C2 x + D21 w + D22 u
//!        └─────────┘
//! ```
//!
//! is closed by `u = K y`; [`hinfsyn`] finds (to a relative tolerance) the smallest `γ` for
//! which a stabilizing `K` with `‖F_l(P, K)‖∞ < γ` exists, and returns such a controller,
//! *verified* by an independent closed-loop H∞-norm computation ([`crate::lti::norm`]).
//!
//! **Assumptions**, each checked and reported by its own [`HinfError`]: `(A, B2)`
//! stabilizable, `(C2, A)` detectable, `D12` of full column rank, `D21` of full row rank,
//! and `P12 = (A, B2, C1, D12)`, `P21 = (A, B1, C2, D21)` without zeros on the imaginary
//! axis. The last two are checked through the H2 Riccati equations, whose Hamiltonians have
//! imaginary-axis eigenvalues exactly at such zeros.
//!
//! **Method.** (1) `D22` is set aside: the controller `K0` of the plant with `D22 = 0` gives
//! `K = (I + K0 D22)⁻¹ K0` for the true plant (loop shifting, Safonov, Limebeer & Chiang
//! 1989). (2) Orthogonal output/input rotations `Θ12`, `Θ21` and nonsingular scalings
//! `R12`, `R21` make `D12 = [0; I]`, `D21 = [0 I]`; norms are unchanged. (3) For given
//! `γ`, with `D1• = [D11 D12]`, `D•1 = [D11; D21]`, `R = D1•ᵀD1• − diag(γ²I, 0)`,
//! `R̃ = D•1 D•1ᵀ − diag(γ²I, 0)`, the X and Y Riccati equations
//!
//! ```text
//!   X: (A − B R⁻¹ D1•ᵀ C1)ᵀ X + X (…) − X B R⁻¹ Bᵀ X + C1ᵀ (I − D1• R⁻¹ D1•ᵀ) C1 = 0
//!   Y: (Aᵀ − Cᵀ R̃⁻¹ D•1 B1ᵀ)ᵀ Y + Y (…) − Y Cᵀ R̃⁻¹ C Y + B1 (I − D•1ᵀ R̃⁻¹ D•1) B1ᵀ = 0
//! ```
//!
//! must have stabilizing solutions `X ≥ 0`, `Y ≥ 0` with `ρ(X Y) < γ²`, and `γ` must exceed
//! the Parrott bound `max(σ̄[D1111 D1112], σ̄[D1111; D1121])` (Glover & Doyle 1988; Zhou,
//! Doyle & Glover 1996, Thm. 17.1 and §17.2). The central controller is, with
//! `F = −R⁻¹(D1•ᵀ C1 + Bᵀ X)`, `L = −(B1 D•1ᵀ + Y Cᵀ) R̃⁻¹`, `Z = (I − γ⁻² Y X)⁻¹` and
//! `D̂11 = −D1121 D1111ᵀ (γ² I − D1111 D1111ᵀ)⁻¹ D1112 − D1122`,
//!
//! ```text
//!   Dk = D̂11,  Bk = Z (−L2 + (B2 + L12) D̂11),  Ck = F2 − D̂11 (C2 + F12),
//!   Ak = A + B F − Bk (C2 + F12).
//! ```
//!
//! (4) The γ iteration starts from the Parrott bound below and, above, from the H∞ norm
//! estimate of the closed loop with the H2 (LQG) controller. Every Riccati solution is
//! Newton-refined and carries a forward error estimate (the last Newton correction,
//! [`crate::linalg::CareSolution::forward_error`]); a rejection proves infeasibility only
//! beyond those errors (relative residuals of 10⁻¹⁰ have left `X` off by 2.5 % when
//! `D12` is nearly singular), and every feasible `γ` gives a certified lower bound
//! `sqrt(ρ(X Y) − e_ρ)` with `e_ρ` the error bound of `ρ(X Y)` (X and Y decrease
//! monotonically in γ); new trial
//! points come from secant steps on `1/ρ(X Y) − 1/γ²` over feasible points, safeguarded by
//! geometric bisection, until `γ_high / γ_low − 1 ≤ tol`. A Riccati equation whose Schur
//! solves fail without proof is solved from the matrix sign function of its Hamiltonian,
//! refined and certified by Newton's method ([`crate::linalg::care_sign`]), and, when that
//! fails too, by Newton's method from the Riccati solutions of the smallest feasible `γ`
//! so far ([`crate::linalg::care_newton`], with [`HinfOptions::warm_start`]).
//! (5) **Back-off.** The central
//! controller at γ → γ_opt is ill-conditioned (`Z = (I − γ⁻² Y X)⁻¹` blows up), so it is
//! built at `γ_controller = (1 + backoff) γ_high`: its closed-loop norm is then at most
//! `(1 + backoff) γ_high ≤ (1 + backoff)(1 + tol) γ_opt` (MATLAB's `hinfsyn` likewise
//! returns a controller within its relative tolerance, 1 % by default, of the optimum).
//! The closed loop with the *original* plant must be stable with
//! `‖F_l(P, K)‖∞ ≤ γ_controller (1 + verify_slack)`; only if that check fails (the
//! controller's conditioning forbids it) is the controller rebuilt with the back-off
//! `F_k = 10^k max(backoff, 10⁻⁴)`, and [`HinfSolution::backoff`] reports the `F_k` used.
//!
//! References: K. Glover & J. C. Doyle, "State-space formulae for all stabilizing
//! controllers that satisfy an H∞-norm bound and relations to risk sensitivity", Systems &
//! Control Letters 11, 1988; J. C. Doyle, K. Glover, P. P. Khargonekar & B. A. Francis,
//! "State-space solutions to standard H2 and H∞ control problems", IEEE TAC 34(8), 1989;
//! M. G. Safonov, D. J. N. Limebeer & R. Y. Chiang, "Simplifying the H∞ theory via loop
//! shifting, matrix pencil and descriptor concepts", Int. J. Control 50(6), 1989;
//! K. Zhou, J. C. Doyle & K. Glover, *Robust and Optimal Control*, 1996, ch. 14–17;
//! M. Green & D. J. N. Limebeer, *Linear Robust Control*, 1995, ch. 8.

mod normalize;
#[cfg(test)]
mod tests;

pub(crate) use normalize::{denormalize, h2_riccatis, normalize, normalize_rechecked};

use crate::linalg::{
    care_kleinman, care_newton, care_sign, care_with, CareOptions, CareSolution, LinalgError,
};
use crate::lti::norm::{hinf_norm, NormError};
use crate::lti::{FrequencyEvaluator, LtiError, Partitioned, StateSpace};
use nalgebra::{DMatrix, DVector};
use normalize::{
    build_and_verify, controller_care, gamma_test_care, rejection_text, sigma_max_real, Feasible,
    NormalizedPlant,
};
use num_complex::Complex64;

/// Default relative tolerance of the γ bracket.
pub const HINF_GAMMA_TOL: f64 = 1e-4;
/// Default back-off: the controller is built at `(1 + HINF_BACKOFF) γ_high`, so its
/// closed-loop norm is within 0.1 % (and the bracket's tolerance) of the optimum.
pub const HINF_BACKOFF: f64 = 1e-3;
/// Default largest γ tried before declaring the problem infeasible.
pub const HINF_GAMMA_MAX: f64 = 1e10;
/// Default maximum number of γ tests.
pub const HINF_MAX_ITER: usize = 80;
/// Default relative slack of the closed-loop norm check `‖F_l(P, K)‖∞ ≤ γ (1 + slack)`.
pub const HINF_VERIFY_SLACK: f64 = 1e-6;
/// Relative rank tolerance for `D12`, `D21` and the PBH tests.
const RANK_TOL: f64 = 1e-10;
/// Modes with `Re λ ≥ −UNSTABLE_TOL·max(1, ‖A‖_F)` count as not asymptotically stable.
const UNSTABLE_TOL: f64 = 1e-12;
/// Relative tolerance of the semidefiniteness tests `X ≥ 0`, `Y ≥ 0`.
const PSD_TOL: f64 = 1e-8;
/// Attempts at building a controller that passes verification (the first at the requested
/// back-off).
const VERIFY_ATTEMPTS: usize = 6;
/// Lowest frequency [rad/s] of the coarse grid that estimates the H2 closed loop's H∞ norm
/// (the first trial γ). With the plant's resonances and `ω = 0` added, the estimate is a
/// lower bound on the norm wherever the grid falls, so its span only affects how many
/// bisection steps follow: seven decades around 1 rad/s cover mechanical and actuator
/// dynamics.
const H2_ESTIMATE_OMEGA_MIN: f64 = 1e-3;
/// Highest frequency [rad/s] of that grid.
const H2_ESTIMATE_OMEGA_MAX: f64 = 1e4;
/// Points of that grid (log-spaced).
const H2_ESTIMATE_POINTS: usize = 30;
/// Back-off of the first verification retry when the requested back-off is below it (later
/// retries multiply the back-off by ten).
const FIRST_RETRY_BACKOFF: f64 = 1e-4;

/// Settings of [`hinfsyn`]; see the constants for defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct HinfOptions {
    /// Relative tolerance of the γ bracket `γ_high / γ_low − 1`.
    pub tol: f64,
    /// Back-off `F`: the controller is built at `(1 + F) γ_high`, so that
    /// `‖F_l(P, K)‖∞ ≤ (1 + F) γ_high ≤ (1 + F)(1 + tol) γ_opt` (enlarged only when the
    /// controller fails its check).
    pub backoff: f64,
    /// Largest γ tried.
    pub gamma_max: f64,
    /// Maximum number of γ tests.
    pub max_iter: usize,
    /// Slack of the closed-loop norm verification.
    pub verify_slack: f64,
    /// Wall-clock limit of the bisection (`None`: none): once a feasible γ is known, no
    /// further γ test starts after it (status [`HinfStatus::TimeLimit`]).
    pub deadline: Option<std::time::Instant>,
    /// Solve a γ test's Riccati equation whose Schur solve failed without proof by Newton's
    /// method from the smallest feasible γ's solutions ([`crate::linalg::care_newton`];
    /// default `true`). The D–K K-steps turn it off (the K-step of [`crate::synth::dk`] says why).
    pub warm_start: bool,
}

impl Default for HinfOptions {
    fn default() -> Self {
        Self {
            tol: HINF_GAMMA_TOL,
            backoff: HINF_BACKOFF,
            gamma_max: HINF_GAMMA_MAX,
            max_iter: HINF_MAX_ITER,
            verify_slack: HINF_VERIFY_SLACK,
            deadline: None,
            warm_start: true,
        }
    }
}

impl HinfOptions {
    /// Checks that every setting is in range.
    ///
    /// # Errors
    /// [`HinfError::InvalidOption`] naming the offending field.
    pub fn validate(&self) -> Result<(), HinfError> {
        let bad = |what: &str| Err(HinfError::InvalidOption(what.to_string()));
        if !(self.tol > 0.0 && self.tol < 1.0) {
            return bad("tol must lie in (0, 1)");
        }
        if !(self.backoff >= 0.0 && self.backoff < 1.0) {
            return bad("backoff must lie in [0, 1)");
        }
        if !(self.gamma_max.is_finite() && self.gamma_max > 0.0) {
            return bad("gamma_max must be positive and finite");
        }
        if self.max_iter == 0 {
            return bad("max_iter must be at least 1");
        }
        if !(self.verify_slack >= 0.0 && self.verify_slack < 1.0) {
            return bad("verify_slack must lie in [0, 1)");
        }
        Ok(())
    }
}

/// Why a γ was rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum GammaRejection {
    /// `γ` does not exceed the Parrott bound of `D11`.
    BelowParrott,
    /// The X Riccati equation has no stabilizing solution.
    XRiccati(LinalgError),
    /// The Y Riccati equation has no stabilizing solution.
    YRiccati(LinalgError),
    /// `X` is not positive semidefinite beyond rounding and its forward error estimate
    /// (smallest eigenvalue given).
    XIndefinite(f64),
    /// `Y` is not positive semidefinite beyond rounding and its forward error estimate
    /// (smallest eigenvalue given).
    YIndefinite(f64),
    /// `ρ(X Y) ≥ γ²` beyond the error bound of `ρ(X Y)` (the value of `ρ(X Y)` given).
    Coupling(f64),
    /// `ρ(X Y) ≥ γ²` as computed, but not beyond its error bound (from the forward error
    /// estimates of `X` and `Y`): inconclusive.
    CouplingWithinError {
        /// The computed `ρ(X Y)`.
        rho: f64,
        /// Its error bound.
        error: f64,
    },
}

impl GammaRejection {
    /// Whether the rejection proves that γ is infeasible: γ at or below the Parrott bound,
    /// a Riccati equation whose Hamiltonian has an eigenvalue on the imaginary axis beyond
    /// its perturbation bound ([`normalize::proves_no_solution`]), `X` or `Y` indefinite beyond the
    /// rounding tolerance and their forward error estimates, or `ρ(X Y) ≥ γ²` beyond its
    /// error bound. A Riccati solve that failed numerically even after its retries, or a
    /// condition violated only within the error of the solutions, is *inconclusive*: it
    /// moves the search but never the certified lower bound `gamma_low`.
    pub fn proves_infeasibility(&self) -> bool {
        match self {
            Self::XRiccati(e) | Self::YRiccati(e) => normalize::proves_no_solution(e),
            Self::BelowParrott
            | Self::XIndefinite(_)
            | Self::YIndefinite(_)
            | Self::Coupling(_) => true,
            Self::CouplingWithinError { .. } => false,
        }
    }
}

/// One γ test of the iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct GammaTest {
    /// The γ tested.
    pub gamma: f64,
    /// `None` if feasible, else the reason for rejection.
    pub rejection: Option<GammaRejection>,
    /// `ρ(X Y)` if both Riccati solutions exist.
    pub rho_xy: Option<f64>,
}

/// Outcome of the γ iteration (a solution that ends without the requested accuracy is a
/// status, not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HinfStatus {
    /// `γ_high / γ_low − 1 ≤ tol`.
    Converged,
    /// The iteration limit was reached first; the controller is valid but γ less accurate.
    MaxIterations,
    /// The controller was built at a fixed γ ([`hinf_controller_at`]).
    FixedGamma,
    /// The bracket closed to `tol` only through inconclusive tests (Riccati solves that
    /// failed numerically): `gamma` is a valid upper bound, but only `gamma_low` is proven
    /// and the gap between them exceeds `tol`.
    Inconclusive,
    /// The time limit ([`HinfOptions::deadline`]) stopped the bisection: the controller
    /// is valid (built and verified as usual), `γ` less accurate.
    TimeLimit,
}

crate::names::display_by_serde!(HinfStatus);

/// Verified H∞ controller with its certificates.
#[derive(Debug, Clone)]
pub struct HinfSolution {
    /// Controller `K` (inputs: measurements `y`, outputs: controls `u`), `u = K y`.
    pub controller: StateSpace,
    /// Smallest γ found feasible by the Riccati test (`γ_high`): an upper bound on the
    /// optimum `γ_opt`.
    pub gamma: f64,
    /// Largest γ proven infeasible (`γ_low`): a γ rejected with proof
    /// ([`GammaRejection::proves_infeasibility`]) or the certified bound `sqrt(ρ(X Y))` of a
    /// feasible test; a lower bound on `γ_opt`, never above `closed_loop_norm`.
    pub gamma_low: f64,
    /// γ at which the controller was built: `(1 + backoff) gamma`.
    pub gamma_controller: f64,
    /// Back-off used: the requested [`HinfOptions::backoff`], or the enlarged one when the
    /// controller at it failed its check (0 for [`hinf_controller_at`]).
    pub backoff: f64,
    /// `‖F_l(P, K)‖∞` computed independently: `γ_opt ≤ closed_loop_norm ≤ gamma_controller`
    /// (to the verification slack).
    pub closed_loop_norm: f64,
    /// An upper bound on `‖F_l(P, K)‖∞` proven by the norm computation itself: its last
    /// Hamiltonian level (at most `2·10⁻⁹` above the value), with no eigenvalue near the axis on the scale of the balanced
    /// Hamiltonian ([`crate::lti::norm::HinfNorm::certified`]). `None` when eigenvalues
    /// near the axis, whose frequencies raise no singular value, remain — usual for
    /// near-optimal controllers of larger plants, whose closed loops are flat to ~10⁻⁷ of
    /// `γ` and carry clusters of nearly hidden plant modes; then `closed_loop_norm` is the
    /// Bruinsma–Steinbuch value (a lower bound, accurate to its `2·10⁻⁹` when no peak is
    /// missed) and [`Self::proven_closed_loop_upper`] may still prove the verification
    /// level.
    pub closed_loop_norm_upper: Option<f64>,
    /// Frequency of the closed-loop peak (rad/s).
    pub closed_loop_peak_omega: f64,
    /// Spectral abscissa of the closed loop (negative).
    pub closed_loop_abscissa: f64,
    /// Relative residual of the X Riccati equation at `gamma_controller`.
    pub x_residual: f64,
    /// Relative residual of the Y Riccati equation at `gamma_controller`.
    pub y_residual: f64,
    /// `ρ(X Y) / γ²` at `gamma_controller` (below 1).
    pub coupling: f64,
    /// Stable modes of the plant that are uncontrollable from every input or unobservable
    /// from every output to working precision, removed before the Riccati equations
    /// ([`crate::lti::minreal`]); the controller's closed loop is still verified with the
    /// plant as given.
    pub hidden_modes: usize,
    /// The largest change of the plant's frequency response by that removal
    /// (`‖ΔP(jω)‖_F` on its check frequencies, absolute; 0 without hidden modes): the
    /// verification allows `closed_loop_norm` up to `gamma_controller` (to the slack) plus
    /// this.
    pub hidden_response_error: f64,
    /// Number of γ tests.
    pub iterations: usize,
    /// How the iteration ended.
    pub status: HinfStatus,
    /// Every γ tested, in order.
    pub history: Vec<GammaTest>,
}

/// Failures of H∞ synthesis: violated assumptions (with what they mean and what to try),
/// bad input and numerical breakdown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HinfError {
    /// Partition sizes do not fit the plant.
    #[error("plant partition: {0}")]
    Dimension(String),
    /// A setting is out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// A plant entry is NaN or infinite.
    #[error("plant has a non-finite entry")]
    NonFinite,
    /// `D12` lacks full column rank.
    #[error("D12 is not of full column rank (rank {rank} < n_ctrl = {n_ctrl}): the control input is not penalized at high frequency; add a control-effort weight with nonzero feedthrough on every control")]
    D12RankDeficient {
        /// Numerical rank.
        rank: usize,
        /// Number of controls.
        n_ctrl: usize,
    },
    /// `D21` lacks full row rank.
    #[error("D21 is not of full row rank (rank {rank} < n_meas = {n_meas}): some measurement is noise-free at high frequency; add a sensor-noise input with nonzero feedthrough to every measurement")]
    D21RankDeficient {
        /// Numerical rank.
        rank: usize,
        /// Number of measurements.
        n_meas: usize,
    },
    /// `(A, B2)` is not stabilizable.
    #[error("(A, B2) is not stabilizable: the mode at s = {eigenvalue} is not asymptotically stable and cannot be moved by the controls; make weights stable and check the actuator inputs")]
    NotStabilizable {
        /// The offending eigenvalue of `A`.
        eigenvalue: Complex64,
    },
    /// `(C2, A)` is not detectable.
    #[error("(C2, A) is not detectable: the mode at s = {eigenvalue} is not asymptotically stable and not seen by the measurements; make weights stable or measure that state")]
    NotDetectable {
        /// The offending eigenvalue of `A`.
        eigenvalue: Complex64,
    },
    /// `P12` has a zero on the imaginary axis.
    #[error("P12 (u -> z) has a zero on the imaginary axis: a performance weight or the plant has a pole/zero on the jω axis (e.g. a pure integrator or differentiator); move it slightly into the left half plane")]
    P12JwAxisZero,
    /// `P21` has a zero on the imaginary axis.
    #[error("P21 (w -> y) has a zero on the imaginary axis: a disturbance/noise weight or the plant has a pole/zero on the jω axis; move it slightly into the left half plane")]
    P21JwAxisZero,
    /// No γ up to `gamma_max` is feasible.
    #[error("H-infinity problem infeasible up to gamma_max = {gamma_max:.3e}; check weights and assumptions")]
    Infeasible {
        /// Largest γ tried.
        gamma_max: f64,
    },
    /// A fixed γ is infeasible.
    #[error("gamma = {gamma} is infeasible: {reason}")]
    GammaInfeasible {
        /// The γ.
        gamma: f64,
        /// Why.
        reason: String,
    },
    /// The built controller did not pass the independent verification.
    #[error("controller verification failed at gamma = {gamma:.6e}: closed loop {detail}")]
    VerificationFailed {
        /// γ at which the last controller was built.
        gamma: f64,
        /// What failed.
        detail: String,
    },
    /// A dense kernel failed.
    #[error("linear algebra failure: {0}")]
    Linalg(#[from] LinalgError),
    /// An interconnection failed.
    #[error("interconnection failure: {0}")]
    Lti(#[from] LtiError),
    /// A norm computation failed.
    #[error("norm computation failure: {0}")]
    Norm(#[from] NormError),
}

/// The plant of a fixed-γ problem and its channel split, after the checks its entry
/// points share: `γ` positive and finite, a plant with states (the static problem is a
/// Parrott dilation, which [`hinfsyn`] does not solve).
fn fixed_gamma_problem(
    partitioned: &Partitioned,
    gamma: f64,
) -> Result<(&StateSpace, usize, usize), HinfError> {
    if !(gamma.is_finite() && gamma > 0.0) {
        return Err(HinfError::InvalidOption(
            "gamma must be positive and finite".into(),
        ));
    }
    let plant = partitioned.sys();
    if plant.nstates() == 0 {
        return Err(HinfError::Dimension(
            "the plant has no states: the static problem is a Parrott matrix dilation, which hinfsyn does not solve".into(),
        ));
    }
    Ok((plant, partitioned.n_meas(), partitioned.n_ctrl()))
}

impl HinfSolution {
    /// A proven upper bound on `‖F_l(P, K)‖∞` for this solution's controller on
    /// `partitioned` (the plant it was synthesized for): [`Self::closed_loop_norm_upper`],
    /// else the verification level `gamma_controller (1 + verify_slack) +
    /// hidden_response_error` when one Hamiltonian test there proves it
    /// ([`crate::lti::norm::hinf_norm_certified_below`]); `None` when neither does.
    ///
    /// # Errors
    /// A closed loop that cannot be formed, or a failed norm computation.
    pub fn proven_closed_loop_upper(
        &self,
        partitioned: &Partitioned,
        verify_slack: f64,
    ) -> Result<Option<f64>, HinfError> {
        if self.closed_loop_norm_upper.is_some() {
            return Ok(self.closed_loop_norm_upper);
        }
        let level = self.gamma_controller * (1.0 + verify_slack) + self.hidden_response_error;
        let cl = partitioned.lft_lower(&self.controller)?;
        Ok(crate::lti::norm::hinf_norm_certified_below(&cl, level)?.then_some(level))
    }
}

/// The controller at one fixed γ (e.g. inside a D–K iteration with a known bracket),
/// verified like [`hinfsyn`]'s.
///
/// # Errors
/// Every assumption error of [`hinfsyn`]; [`HinfError::GammaInfeasible`] if the Riccati
/// test rejects `gamma`; [`HinfError::VerificationFailed`] if the closed loop is unstable
/// or its norm exceeds `gamma`.
pub fn hinf_controller_at(
    partitioned: &Partitioned,
    gamma: f64,
) -> Result<HinfSolution, HinfError> {
    let (plant, n_meas, n_ctrl) = fixed_gamma_problem(partitioned, gamma)?;
    let hidden = without_hidden_modes(plant)?;
    let riccati_plant = hidden.as_ref().map_or(plant, |h| &h.sys);
    let np = normalize(riccati_plant, n_meas, n_ctrl)?;
    h2_pair(&np)?;
    let feas = controller_riccatis(&np, gamma, None).map_err(|r| HinfError::GammaInfeasible {
        gamma,
        reason: rejection_text(&r),
    })?;
    let v = build_and_verify(
        plant,
        &np,
        gamma,
        &feas,
        HINF_VERIFY_SLACK,
        hidden.as_ref().map_or(0.0, |h| h.response_error),
    )?;
    Ok(HinfSolution {
        controller: v.controller,
        gamma,
        gamma_low: np.parrott,
        gamma_controller: gamma,
        backoff: 0.0,
        closed_loop_norm: v.norm,
        closed_loop_norm_upper: v.upper,
        closed_loop_peak_omega: v.peak,
        closed_loop_abscissa: v.abscissa,
        x_residual: feas.x.residual,
        y_residual: feas.y.residual,
        coupling: feas.rho / (gamma * gamma),
        hidden_modes: hidden
            .as_ref()
            .map_or(0, |h| h.uncontrollable + h.unobservable),
        hidden_response_error: hidden.as_ref().map_or(0.0, |h| h.response_error),
        iterations: 1,
        status: HinfStatus::FixedGamma,
        history: vec![GammaTest {
            gamma,
            rejection: None,
            rho_xy: Some(feas.rho),
        }],
    })
}

/// Whether the Riccati test of [`hinfsyn`] accepts `γ`: stabilizing `X∞` and `Y∞`
/// found, neither indefinite beyond rounding and its forward error estimate, and the
/// computed `ρ(X∞ Y∞)` below `γ²` (Doyle, Glover, Khargonekar & Francis 1989) — the
/// verdict [`hinfsyn`] takes for the upper end of its bracket. It is not a proof that
/// `γ_opt < γ`: the computed `ρ` carries an error bound `e_ρ` (from the solutions' forward
/// error estimates, which overestimate) that the test does not subtract, and [`hinfsyn`]
/// certifies its upper end by the measured closed-loop norm of its controller; so must a
/// caller (the D,G–K β search verifies the K-step at the level it chooses). Requiring
/// `ρ + e_ρ < γ²` instead rejects levels whose K-step reaches `γ ≤ 1` (measured on the
/// ride config when it was tried: the β searches ended elsewhere, mixed α 3.364 → 3.668,
/// its comfort ratio at 20 m/s 0.934 → 0.944). `false` for every rejection, including the inconclusive ones (a failed
/// solve proves nothing either way): use it to bracket, never to prove infeasibility. One
/// γ test, without the bisection, controller or closed-loop norm of [`hinfsyn`].
///
/// # Errors
/// The assumption errors of [`hinfsyn`]'s normalization (dimensions, stabilizability and
/// detectability, rank of `D12` and `D21`). The `jω`-axis conditions are not checked
/// separately: a plant that violates them has no stabilizing `X∞` or `Y∞`, so it is never
/// accepted.
pub fn gamma_feasible(partitioned: &Partitioned, gamma: f64) -> Result<bool, HinfError> {
    let (plant, n_meas, n_ctrl) = fixed_gamma_problem(partitioned, gamma)?;
    let hidden = without_hidden_modes(plant)?;
    let plant = hidden.as_ref().map_or(plant, |h| &h.sys);
    let (_, np) = normalize_rechecked(plant, n_meas, n_ctrl)?;
    Ok(np.test(gamma, &gamma_test_care()).is_ok())
}

/// Estimate of `‖F_l(P, K2)‖∞` for the H2 controller by a coarse frequency sweep (a log
/// grid and the plant's resonances; a lower bound on that norm, used only as the first
/// trial γ).
fn h2_closed_loop_estimate(
    plant: &StateSpace,
    np: &NormalizedPlant,
    h2: Option<&(CareSolution, CareSolution)>,
) -> Option<f64> {
    let (x2, y2) = h2?;
    let f2 = -(np.b2.transpose() * &x2.x + np.d12.transpose() * &np.c1);
    let l2 = -(&y2.x * np.c2.transpose() + &np.b1 * np.d21.transpose());
    let ak = &np.a + &np.b2 * &f2 + &l2 * &np.c2;
    let k = denormalize(np, ak, -l2, f2, DMatrix::zeros(np.m2, np.p2)).ok()?;
    let cl = plant.lft_lower(&k).ok()?;
    let ev = FrequencyEvaluator::new(&cl);
    let mut best = 0.0f64;
    let mut omegas = crate::lti::logspace(
        H2_ESTIMATE_OMEGA_MIN,
        H2_ESTIMATE_OMEGA_MAX,
        H2_ESTIMATE_POINTS,
    );
    omegas.push(0.0);
    for pole in &np.poles {
        if pole.im > 0.0 {
            omegas.push(pole.im);
        }
    }
    for w in omegas {
        let g = ev.eval(w).ok()?;
        best = best.max(crate::lti::norm::sigma_max(&g).ok()?);
    }
    let sd = sigma_max_real(&cl.d);
    Some(best.max(sd))
}

/// The H2 Riccati pair of the normalized plant, for the jω-axis-zero checks and the first
/// trial γ: a jω-axis zero of `P12` or `P21` (proven by the Hamiltonian's spectrum) is an
/// error, a solve that fails numerically even after its retries only costs the start
/// estimate (`None`): it proves nothing about the plant.
fn h2_pair(np: &NormalizedPlant) -> Result<Option<(CareSolution, CareSolution)>, HinfError> {
    match h2_riccatis(np, &gamma_test_care()) {
        Ok(pair) => Ok(Some(pair)),
        Err(HinfError::Linalg(_)) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Bracketing root finder for the γ iteration.
///
/// Where both Riccati solutions exist (feasible γ, or γ rejected only by the coupling
/// condition) `φ(γ) = γ − sqrt(ρ(X Y))` is known; it is positive exactly when the coupling
/// condition holds, and continuous across the optimum when that condition binds. Since
/// `sqrt(ρ(X Y))` varies slowly with γ there, regula falsi on `φ` is a secant step on the
/// fixed point `γ = sqrt(ρ(X(γ) Y(γ)))`.
/// Candidates come from Illinois-modified regula falsi on `φ` between the largest rejected
/// and the smallest feasible γ with known `φ`, shifted by `tol/3` towards the end not moved
/// last (so that an accurate prediction closes the bracket in two tests), and from
/// geometric bisection when `φ` is missing or the bracket shrinks too slowly. Every
/// feasible γ also raises the certified lower bound to `sqrt(ρ(X Y) − e_ρ)`, with `e_ρ`
/// the error bound of `ρ(X Y)`.
struct GammaSearch {
    /// Lower end of the search bracket: the largest rejected γ (proven or inconclusive),
    /// certified bound or Parrott bound.
    lo: f64,
    /// Largest *proven* lower bound on the optimal γ (see
    /// [`GammaRejection::proves_infeasibility`]); at most `lo`.
    proven: f64,
    /// Smallest feasible γ.
    hi: f64,
    /// Largest rejected γ with known φ.
    lo_pt: Option<(f64, f64)>,
    /// φ at `hi`.
    phi_hi: Option<f64>,
    tol: f64,
    last_moved_lo: bool,
    /// Whether the pending candidate came from regula falsi.
    pending_rf: bool,
    /// Consecutive regula-falsi steps that moved the same end.
    rf_streak: usize,
    lo_untested: bool,
    history: Vec<GammaTest>,
    /// The Riccati solutions at `hi`: the warm start of Newton's method for tests whose
    /// Schur solve fails ([`NormalizedPlant::test_warm`]).
    warm: Option<Feasible>,
}

impl GammaSearch {
    fn new(lo: f64, tol: f64) -> Self {
        Self {
            lo,
            proven: lo,
            hi: f64::INFINITY,
            lo_pt: None,
            phi_hi: None,
            tol,
            last_moved_lo: false,
            pending_rf: false,
            rf_streak: 0,
            lo_untested: false,
            history: Vec::new(),
            warm: None,
        }
    }

    fn converged(&self) -> bool {
        self.hi.is_finite() && self.hi / self.lo.max(f64::MIN_POSITIVE) - 1.0 <= self.tol
    }

    fn record(&mut self, gamma: f64, res: Result<Feasible, GammaRejection>) {
        let rho = match &res {
            Ok(f) => Some(f.rho),
            Err(
                GammaRejection::Coupling(r) | GammaRejection::CouplingWithinError { rho: r, .. },
            ) => Some(*r),
            Err(_) => None,
        };
        let phi = rho.map(|r| gamma - r.sqrt());
        let moved_lo = res.is_err();
        if !self.pending_rf {
            self.rf_streak = 0;
        } else if moved_lo == self.last_moved_lo {
            self.rf_streak += 1;
        } else {
            self.rf_streak = 1;
        }
        self.pending_rf = false;
        self.last_moved_lo = moved_lo;
        match &res {
            Ok(f) => {
                if gamma < self.hi {
                    self.hi = gamma;
                    self.phi_hi = phi;
                    self.warm = Some(f.clone());
                }
                // X, Y decrease with γ, so no γ ≤ sqrt(ρ(X Y)) can be feasible; ρ(X Y) is
                // known to within its error bound.
                let bound = (f.rho - f.rho_error).max(0.0).sqrt();
                self.proven = self.proven.max(bound);
                if bound > self.lo {
                    self.lo = bound;
                    self.lo_untested = self.lo_pt.is_none();
                }
            }
            Err(r) => {
                if r.proves_infeasibility() {
                    self.proven = self.proven.max(gamma);
                }
                self.lo_untested = false;
                self.lo = self.lo.max(gamma);
                if let Some(p) = phi {
                    if self.lo_pt.is_none_or(|(g, _)| gamma > g) {
                        self.lo_pt = Some((gamma, p));
                    }
                }
            }
        }
        self.history.push(GammaTest {
            gamma,
            rejection: res.err(),
            rho_xy: rho,
        });
    }

    fn next_candidate(&mut self) -> f64 {
        let (lo, hi) = (self.lo, self.hi);
        let bisect = if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * hi };
        if self.lo_untested {
            // Just above the certified bound sqrt(ρ(X Y)): usually rejected by the coupling
            // condition only, which gives φ at the lower end.
            self.lo_untested = false;
            return (lo * (1.0 + self.tol)).min(0.5 * (lo + hi));
        }
        let (Some((gl, mut fl)), Some(mut fh)) = (self.lo_pt, self.phi_hi) else {
            return bisect;
        };
        if self.rf_streak >= 4 {
            return bisect;
        }
        // Illinois: halve the weight of the retained end each time it is kept again.
        if self.rf_streak >= 2 {
            let damp = 0.5f64.powi(self.rf_streak as i32 - 1);
            if self.last_moved_lo {
                fh *= damp;
            } else {
                fl *= damp;
            }
        }
        if !(fl <= 0.0 && fh > 0.0) {
            return bisect;
        }
        self.pending_rf = true;
        let c = gl + (hi - gl) * (-fl) / (fh - fl);
        let shift = if self.last_moved_lo {
            1.0 + self.tol / 3.0
        } else {
            1.0 - self.tol / 3.0
        };
        let c = c * shift;
        let guard = 0.01 * self.tol * hi;
        if !c.is_finite() {
            bisect
        } else if c <= lo + guard {
            (lo * (1.0 + 0.5 * self.tol)).min(0.5 * (lo + hi))
        } else if c >= hi - guard {
            (hi * (1.0 - 0.5 * self.tol)).max(0.5 * (lo + hi))
        } else {
            c
        }
    }
}

/// γ-optimal H∞ synthesis: the smallest γ (to `opts.tol`) and a verified controller `K`
/// (inputs `y`, outputs `u`) with `‖F_l(P, K)‖∞ < γ_controller` for the partitioned plant
/// `P`.
///
/// # Errors
/// [`HinfError::Dimension`], [`HinfError::NonFinite`], [`HinfError::InvalidOption`] for bad
/// input; [`HinfError::D12RankDeficient`], [`HinfError::D21RankDeficient`],
/// [`HinfError::NotStabilizable`], [`HinfError::NotDetectable`],
/// [`HinfError::P12JwAxisZero`], [`HinfError::P21JwAxisZero`] for violated assumptions;
/// [`HinfError::Infeasible`] if no γ up to `opts.gamma_max` passes;
/// [`HinfError::VerificationFailed`] if no controller passes the independent check.
pub fn hinfsyn(partitioned: &Partitioned, opts: &HinfOptions) -> Result<HinfSolution, HinfError> {
    opts.validate()?;
    let plant = partitioned.sys();
    if plant.nstates() == 0 {
        return Err(HinfError::Dimension(
            "the plant has no states: the static problem is a Parrott matrix dilation, which hinfsyn does not solve".into(),
        ));
    }
    // Without its hidden stable modes when it has any; should that search fail (its
    // controller is verified on the plant as given), the plant as given is searched.
    if let Some(hidden) = without_hidden_modes(plant)? {
        let removed = hidden.uncontrollable + hidden.unobservable;
        let error = hidden.response_error;
        if let Ok(mut sol) = gamma_search(&hidden.sys, plant, error, partitioned, opts) {
            sol.hidden_modes = removed;
            sol.hidden_response_error = error;
            return Ok(sol);
        }
    }
    gamma_search(plant, plant, 0.0, partitioned, opts)
}

/// The realization of `plant` without its hidden stable modes ([`crate::lti::minreal`]),
/// `None` when it has none.
fn without_hidden_modes(
    plant: &StateSpace,
) -> Result<Option<crate::lti::minreal::WithoutHiddenModes>, HinfError> {
    Ok(crate::lti::minreal::without_hidden_stable_modes(plant)?)
}

/// The Riccati solutions a controller is built from at `gamma`: the γ test with the
/// explicit stability check of `A − R X` ([`controller_care`]), and where that check
/// alone rejects a solution ([`LinalgError::NotStabilizing`]), the γ test's own solutions
/// without it ([`gamma_test_care`]: stable as the Hamiltonian's stable subspace).
///
/// The explicit check computes the eigenvalues of `A − R X`, whose entries can exceed its
/// eigenvalues by many decades: with a nearly singular `D12` (`σ(D12) = 7·10⁻⁵` in
/// `tests/data/hinf/campaign_trap_near_singular_d12_n96.json`, `2.3·10⁻⁴` against 2.3 in
/// a 128-state plant of the same family) `R` holds `(D12ᵀD12)⁻¹`, and the computed
/// abscissa came out positive (`+0.004` to `+0.13`) at every γ tried up to `10⁹`, so
/// `hinfsyn` returned no controller at all — rounding of an ill-conditioned spectrum,
/// not a fact: the controllers built without the check stabilise the plant within the
/// contract. Whether a controller works is decided where it always is, by the closed
/// loop's own poles and norm ([`build_and_verify`]).
fn controller_riccatis(
    np: &normalize::NormalizedPlant,
    gamma: f64,
    warm: Option<&Feasible>,
) -> Result<Feasible, GammaRejection> {
    np.test_warm(gamma, &controller_care(), warm)
        .or_else(|r| match r {
            GammaRejection::XRiccati(LinalgError::NotStabilizing { .. })
            | GammaRejection::YRiccati(LinalgError::NotStabilizing { .. }) => {
                np.test_warm(gamma, &gamma_test_care(), warm)
            }
            r => Err(r),
        })
}

/// [`hinfsyn`]'s γ iteration with the Riccati equations of `riccati_plant` (the plant
/// or its realization without hidden modes, whose response differs by at most
/// `hidden_error`) and the controller verified in closed loop with `plant`.
fn gamma_search(
    riccati_plant: &StateSpace,
    plant: &StateSpace,
    hidden_error: f64,
    partitioned: &Partitioned,
    opts: &HinfOptions,
) -> Result<HinfSolution, HinfError> {
    let (n_meas, n_ctrl) = (partitioned.n_meas(), partitioned.n_ctrl());
    let verify_plant = plant;
    let plant = riccati_plant;
    let (balanced, np) = normalize_rechecked(plant, n_meas, n_ctrl)?;
    let plant = balanced.as_ref().unwrap_or(plant);
    let h2 = h2_pair(&np)?;
    let care_opts = gamma_test_care();
    let mut it = GammaSearch::new(np.parrott, opts.tol);
    // First trial: the H2 closed-loop norm estimate; grow geometrically until feasible.
    let est = h2_closed_loop_estimate(plant, &np, h2.as_ref()).unwrap_or(1.0);
    let mut g = (est * 1.05)
        .max(np.parrott * 1.1)
        .max(f64::MIN_POSITIVE.sqrt());
    while it.hi.is_infinite() {
        if g > opts.gamma_max || it.history.len() >= opts.max_iter {
            return Err(HinfError::Infeasible {
                gamma_max: opts.gamma_max,
            });
        }
        it.record(g, np.test(g, &care_opts));
        g *= 4.0;
    }
    let late = || {
        opts.deadline
            .is_some_and(|d| std::time::Instant::now() >= d)
    };
    while !it.converged() && it.history.len() < opts.max_iter && !late() {
        let c = it.next_candidate();
        let res = np.test_warm(c, &care_opts, it.warm.as_ref().filter(|_| opts.warm_start));
        it.record(c, res);
    }
    let proven_gap = it.hi / it.proven.max(f64::MIN_POSITIVE) - 1.0;
    let mut status = if !it.converged() && it.history.len() < opts.max_iter {
        HinfStatus::TimeLimit
    } else if !it.converged() {
        HinfStatus::MaxIterations
    } else if proven_gap > opts.tol {
        HinfStatus::Inconclusive
    } else {
        HinfStatus::Converged
    };
    let (proven, hi, history) = (it.proven, it.hi, it.history);
    let warm = it.warm.filter(|_| opts.warm_start);
    // Build at (1 + F) γ_high; if verification fails, retry with
    // F_k = 10^k max(F, FIRST_RETRY_BACKOFF).
    let mut backoff = opts.backoff;
    let mut last_err = None;
    for _ in 0..VERIFY_ATTEMPTS {
        let gc = hi * (1.0 + backoff);
        match controller_riccatis(&np, gc, warm.as_ref()) {
            Ok(feas) => match build_and_verify(
                verify_plant,
                &np,
                gc,
                &feas,
                opts.verify_slack,
                hidden_error,
            ) {
                Ok(v) => {
                    // The controller's measured norm bounds the optimum from above; one
                    // below a "proven" bound means a rounding-level proof failed.
                    if v.norm < proven {
                        status = HinfStatus::Inconclusive;
                    }
                    return Ok(HinfSolution {
                        controller: v.controller,
                        gamma: hi,
                        gamma_low: proven.min(v.norm),
                        gamma_controller: gc,
                        backoff,
                        closed_loop_norm: v.norm,
                        closed_loop_norm_upper: v.upper,
                        closed_loop_peak_omega: v.peak,
                        closed_loop_abscissa: v.abscissa,
                        x_residual: feas.x.residual,
                        y_residual: feas.y.residual,
                        coupling: feas.rho / (gc * gc),
                        hidden_modes: 0,
                        hidden_response_error: 0.0,
                        iterations: history.len(),
                        status,
                        history,
                    });
                }
                Err(e) => last_err = Some(e),
            },
            Err(r) => {
                last_err = Some(HinfError::VerificationFailed {
                    gamma: gc,
                    detail: format!(
                        "Riccati test failed at the controller gamma: {}",
                        rejection_text(&r)
                    ),
                })
            }
        }
        backoff = 10.0 * backoff.max(FIRST_RETRY_BACKOFF);
    }
    Err(last_err.unwrap_or(HinfError::VerificationFailed {
        gamma: hi,
        detail: "no attempt made".into(),
    }))
}
