//! H∞ output-feedback synthesis by γ-iteration for the general plant.
//!
//! The generalized plant (last `n_ctrl` inputs are `u`, last `n_meas` outputs are `y`)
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
//!   Dk = D̂11,  Bk = −Z L2 + (B2 + L12) D̂11,  Ck = F2 − D̂11 (C2 + F12),
//!   Ak = A + B F − Bk (C2 + F12).
//! ```
//!
//! (4) The γ iteration starts from the Parrott bound below and, above, from the H∞ norm
//! estimate of the closed loop with the H2 (LQG) controller. Every feasible `γ` gives a
//! certified lower bound `sqrt(ρ(X Y))` (X and Y decrease monotonically in γ); new trial
//! points come from secant steps on `1/ρ(X Y) − 1/γ²` over feasible points, safeguarded by
//! geometric bisection, until `γ_high / γ_low − 1 ≤ tol`. (5) The controller is built at
//! `γ_high (1 + margin)` for conditioning; the closed loop with the *original* plant must be
//! stable with `‖F_l(P, K)‖∞ ≤ γ_controller`, else the margin is enlarged.
//!
//! References: K. Glover & J. C. Doyle, "State-space formulae for all stabilizing
//! controllers that satisfy an H∞-norm bound and relations to risk sensitivity", Systems &
//! Control Letters 11, 1988; J. C. Doyle, K. Glover, P. P. Khargonekar & B. A. Francis,
//! "State-space solutions to standard H2 and H∞ control problems", IEEE TAC 34(8), 1989;
//! M. G. Safonov, D. J. N. Limebeer & R. Y. Chiang, "Simplifying the H∞ theory via loop
//! shifting, matrix pencil and descriptor concepts", Int. J. Control 50(6), 1989;
//! K. Zhou, J. C. Doyle & K. Glover, *Robust and Optimal Control*, 1996, ch. 14–17;
//! M. Green & D. J. N. Limebeer, *Linear Robust Control*, 1995, ch. 8.

use crate::linalg::{care_with, CareOptions, CareSolution, LinalgError};
use crate::lti::norm::{hinf_norm, NormError};
use crate::lti::{FrequencyEvaluator, LtiError, StateSpace};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

/// Default relative tolerance of the γ bracket.
pub const HINF_GAMMA_TOL: f64 = 1e-4;
/// Default relative margin above the best feasible γ at which the controller is built.
pub const HINF_CONTROLLER_MARGIN: f64 = 1e-3;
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
/// Attempts at enlarging the controller margin when verification fails.
const VERIFY_ATTEMPTS: usize = 6;

/// Settings of [`hinfsyn`]; see the constants for defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct HinfOptions {
    /// Relative tolerance of the γ bracket `γ_high / γ_low − 1`.
    pub tol: f64,
    /// The controller is built at `γ_high (1 + controller_margin)`.
    pub controller_margin: f64,
    /// Largest γ tried.
    pub gamma_max: f64,
    /// Maximum number of γ tests.
    pub max_iter: usize,
    /// Slack of the closed-loop norm verification.
    pub verify_slack: f64,
}

impl Default for HinfOptions {
    fn default() -> Self {
        Self {
            tol: HINF_GAMMA_TOL,
            controller_margin: HINF_CONTROLLER_MARGIN,
            gamma_max: HINF_GAMMA_MAX,
            max_iter: HINF_MAX_ITER,
            verify_slack: HINF_VERIFY_SLACK,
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
        if !(self.controller_margin >= 0.0 && self.controller_margin < 1.0) {
            return bad("controller_margin must lie in [0, 1)");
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
    /// `X` is not positive semidefinite (smallest eigenvalue given).
    XIndefinite(f64),
    /// `Y` is not positive semidefinite (smallest eigenvalue given).
    YIndefinite(f64),
    /// `ρ(X Y) ≥ γ²` (the value of `ρ(X Y)` given).
    Coupling(f64),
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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HinfStatus {
    /// `γ_high / γ_low − 1 ≤ tol`.
    Converged,
    /// The iteration limit was reached first; the controller is valid but γ less accurate.
    MaxIterations,
    /// The controller was built at a fixed γ ([`hinf_controller_at`]).
    FixedGamma,
}

/// Verified H∞ controller with its certificates.
#[derive(Debug, Clone)]
pub struct HinfSolution {
    /// Controller `K` (inputs: measurements `y`, outputs: controls `u`), `u = K y`.
    pub controller: StateSpace,
    /// Smallest γ found feasible by the Riccati test (`γ_high`).
    pub gamma: f64,
    /// Largest γ known infeasible (`γ_low`): a rejected γ or a certified lower bound.
    pub gamma_low: f64,
    /// γ at which the controller was built.
    pub gamma_controller: f64,
    /// `‖F_l(P, K)‖∞` computed independently (≤ `gamma_controller`).
    pub closed_loop_norm: f64,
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

/// The plant after removing `D22` and normalizing `D12 = [0; I]`, `D21 = [0 I]`.
#[derive(Debug, Clone)]
pub(crate) struct NormalizedPlant {
    pub a: DMatrix<f64>,
    pub b1: DMatrix<f64>,
    pub b2: DMatrix<f64>,
    pub c1: DMatrix<f64>,
    pub c2: DMatrix<f64>,
    pub d11: DMatrix<f64>,
    pub d12: DMatrix<f64>,
    pub d21: DMatrix<f64>,
    /// `u = r12 ũ`.
    pub r12: DMatrix<f64>,
    /// `ỹ = r21 y`.
    pub r21: DMatrix<f64>,
    /// Original `D22`.
    pub d22: DMatrix<f64>,
    pub m1: usize,
    pub m2: usize,
    pub p1: usize,
    pub p2: usize,
    /// Parrott lower bound on γ from `D11`.
    pub parrott: f64,
    /// Eigenvalues of `A`.
    pub poles: Vec<Complex64>,
}

fn hstack(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(a.nrows(), a.ncols() + b.ncols());
    out.columns_mut(0, a.ncols()).copy_from(a);
    out.columns_mut(a.ncols(), b.ncols()).copy_from(b);
    out
}

fn vstack(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(a.nrows() + b.nrows(), a.ncols());
    out.rows_mut(0, a.nrows()).copy_from(a);
    out.rows_mut(a.nrows(), b.nrows()).copy_from(b);
    out
}

fn sigma_max_real(m: &DMatrix<f64>) -> f64 {
    if m.nrows() == 0 || m.ncols() == 0 {
        0.0
    } else {
        m.singular_values().max()
    }
}

/// For `M` (p × m, p ≥ m) of full column rank: an orthogonal `Θ` (p × p) and nonsingular
/// `R` (m × m) with `Θᵀ M R = [0; I]`. Returns the numerical rank on failure.
fn column_compression(m: &DMatrix<f64>, scale: f64) -> Result<(DMatrix<f64>, DMatrix<f64>), usize> {
    let (p, k) = (m.nrows(), m.ncols());
    if k == 0 {
        return Ok((DMatrix::identity(p, p), DMatrix::zeros(0, 0)));
    }
    if p < k {
        return Err(p);
    }
    let mut sq = DMatrix::zeros(p, p);
    sq.columns_mut(0, k).copy_from(m);
    let svd = sq.svd(true, false);
    let u = svd.u.expect("SVD computed with U");
    let sv = &svd.singular_values;
    let mut idx: Vec<usize> = (0..p).collect();
    idx.sort_by(|&i, &j| sv[j].total_cmp(&sv[i]));
    let smax = sv[idx[0]];
    let tol = RANK_TOL * smax.max(scale).max(1.0);
    let rank = idx.iter().take(k).filter(|&&i| sv[i] > tol).count();
    if rank < k {
        return Err(rank);
    }
    // Θ = [U⊥, U1]: range columns last.
    let mut theta = DMatrix::zeros(p, p);
    for (c, &i) in idx[k..].iter().enumerate() {
        theta.column_mut(c).copy_from(&u.column(i));
    }
    for (c, &i) in idx[..k].iter().enumerate() {
        theta.column_mut(p - k + c).copy_from(&u.column(i));
    }
    let core = theta.columns(p - k, k).transpose() * m;
    let r = core.try_inverse().ok_or(rank - 1)?;
    Ok((theta, r))
}

/// Splits the plant and checks every assumption except the jω-axis zeros.
pub(crate) fn normalize(
    plant: &StateSpace,
    n_meas: usize,
    n_ctrl: usize,
) -> Result<NormalizedPlant, HinfError> {
    let (m, p) = (plant.ninputs(), plant.noutputs());
    if n_ctrl > m || n_meas > p {
        return Err(HinfError::Dimension(format!(
            "n_ctrl = {n_ctrl}, n_meas = {n_meas} but the plant has {m} inputs and {p} outputs"
        )));
    }
    if n_ctrl == 0 || n_meas == 0 {
        return Err(HinfError::Dimension(
            "n_ctrl and n_meas must both be at least 1".into(),
        ));
    }
    if ![&plant.a, &plant.b, &plant.c, &plant.d]
        .iter()
        .all(|x| x.iter().all(|v| v.is_finite()))
    {
        return Err(HinfError::NonFinite);
    }
    let (m1, m2, p1, p2) = (m - n_ctrl, n_ctrl, p - n_meas, n_meas);
    let b1 = plant.b.columns(0, m1).into_owned();
    let b2 = plant.b.columns(m1, m2).into_owned();
    let c1 = plant.c.rows(0, p1).into_owned();
    let c2 = plant.c.rows(p1, p2).into_owned();
    let d11 = plant.d.view((0, 0), (p1, m1)).into_owned();
    let d12 = plant.d.view((0, m1), (p1, m2)).into_owned();
    let d21 = plant.d.view((p1, 0), (p2, m1)).into_owned();
    let d22 = plant.d.view((p1, m1), (p2, m2)).into_owned();
    let scale = plant.d.norm();
    let (theta12, r12) = column_compression(&d12, scale)
        .map_err(|rank| HinfError::D12RankDeficient { rank, n_ctrl })?;
    let (theta21, r21t) = column_compression(&d21.transpose(), scale)
        .map_err(|rank| HinfError::D21RankDeficient { rank, n_meas })?;
    let r21 = r21t.transpose();
    let poles = if plant.nstates() == 0 {
        Vec::new()
    } else {
        crate::linalg::eigenvalues(&plant.a)?
    };
    check_stabilizable(&plant.a, &b2, false, &poles)?;
    check_stabilizable(&plant.a.transpose(), &c2.transpose(), true, &poles)?;
    let b1n = &b1 * &theta21;
    let b2n = &b2 * &r12;
    let c1n = theta12.transpose() * &c1;
    let c2n = &r21 * &c2;
    let d11n = theta12.transpose() * &d11 * &theta21;
    let mut d12n = DMatrix::zeros(p1, m2);
    d12n.view_mut((p1 - m2, 0), (m2, m2))
        .copy_from(&DMatrix::identity(m2, m2));
    let mut d21n = DMatrix::zeros(p2, m1);
    d21n.view_mut((0, m1 - p2), (p2, p2))
        .copy_from(&DMatrix::identity(p2, p2));
    let d1111 = d11n.view((0, 0), (p1 - m2, m1 - p2)).into_owned();
    let d1112 = d11n.view((0, m1 - p2), (p1 - m2, p2)).into_owned();
    let d1121 = d11n.view((p1 - m2, 0), (m2, m1 - p2)).into_owned();
    let parrott =
        sigma_max_real(&hstack(&d1111, &d1112)).max(sigma_max_real(&vstack(&d1111, &d1121)));
    Ok(NormalizedPlant {
        a: plant.a.clone(),
        b1: b1n,
        b2: b2n,
        c1: c1n,
        c2: c2n,
        d11: d11n,
        d12: d12n,
        d21: d21n,
        r12,
        r21,
        d22,
        m1,
        m2,
        p1,
        p2,
        parrott,
        poles,
    })
}

/// PBH test: every eigenvalue `λ` of `A` with `Re λ ≥ −tol` must have
/// `[A − λI, B]` of full row rank. With `dual` the error names detectability.
fn check_stabilizable(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dual: bool,
    eigs: &[Complex64],
) -> Result<(), HinfError> {
    let n = a.nrows();
    if n == 0 {
        return Ok(());
    }
    let an = a.norm().max(1.0);
    let scale = (a.norm_squared() + b.norm_squared()).sqrt().max(1.0);
    for &l in eigs {
        if l.re < -UNSTABLE_TOL * an || l.im < 0.0 {
            continue;
        }
        let mut m = DMatrix::<Complex64>::zeros(n, n + b.ncols());
        for i in 0..n {
            for j in 0..n {
                m[(i, j)] = Complex64::new(a[(i, j)], 0.0);
            }
            m[(i, i)] -= l;
            for j in 0..b.ncols() {
                m[(i, n + j)] = Complex64::new(b[(i, j)], 0.0);
            }
        }
        let smin = m.singular_values().min();
        if smin <= RANK_TOL * scale * 10.0 {
            return Err(if dual {
                HinfError::NotDetectable { eigenvalue: l }
            } else {
                HinfError::NotStabilizable { eigenvalue: l }
            });
        }
    }
    Ok(())
}

fn fast_care() -> CareOptions {
    CareOptions {
        refine: false,
        check_stability: false,
        ..CareOptions::default()
    }
}

/// The H2 Riccati solutions `(X2, Y2)` of the normalized plant; their failure identifies
/// jω-axis zeros of `P12` / `P21`.
pub(crate) fn h2_riccatis(
    np: &NormalizedPlant,
    opts: &CareOptions,
) -> Result<(CareSolution, CareSolution), HinfError> {
    let map = |e: LinalgError, which12: bool| match e {
        LinalgError::ImaginaryAxisEigenvalues { .. }
        | LinalgError::StableSubspaceDimension { .. } => {
            if which12 {
                HinfError::P12JwAxisZero
            } else {
                HinfError::P21JwAxisZero
            }
        }
        other => HinfError::Linalg(other),
    };
    let ax = &np.a - &np.b2 * np.d12.transpose() * &np.c1;
    let rx = &np.b2 * np.b2.transpose();
    let proj = DMatrix::identity(np.p1, np.p1) - &np.d12 * np.d12.transpose();
    let qx = np.c1.transpose() * proj * &np.c1;
    let x2 = care_with(&ax, &rx, &qx, opts).map_err(|e| map(e, true))?;
    let ay = np.a.transpose() - np.c2.transpose() * &np.d21 * np.b1.transpose();
    let ry = np.c2.transpose() * &np.c2;
    let projy = DMatrix::identity(np.m1, np.m1) - np.d21.transpose() * &np.d21;
    let qy = &np.b1 * projy * np.b1.transpose();
    let y2 = care_with(&ay, &ry, &qy, opts).map_err(|e| map(e, false))?;
    Ok((x2, y2))
}

/// Undoes the normalization: `K0 = R12 K̃ R21`, then `K = (I + K0 D22)⁻¹ K0`.
pub(crate) fn denormalize(
    np: &NormalizedPlant,
    ak: DMatrix<f64>,
    bk: DMatrix<f64>,
    ck: DMatrix<f64>,
    dk: DMatrix<f64>,
) -> Result<StateSpace, HinfError> {
    let bk = bk * &np.r21;
    let ck = &np.r12 * ck;
    let dk = &np.r12 * dk * &np.r21;
    let loop_m = DMatrix::identity(np.m2, np.m2) + &dk * &np.d22;
    let (minv, rcond) = crate::linalg::inverse_with_rcond(&loop_m)
        .ok_or(HinfError::Lti(LtiError::IllPosed { rcond: 0.0 }))?;
    if rcond < 1e3 * f64::EPSILON {
        return Err(HinfError::Lti(LtiError::IllPosed { rcond }));
    }
    let mc = &minv * &ck;
    let md = &minv * &dk;
    let a = &ak - &bk * &np.d22 * &mc;
    let b = &bk - &bk * &np.d22 * &md;
    Ok(StateSpace::new(a, b, mc, md)?)
}

/// A realization `(A, B, C, D)` as four matrices.
type Realization = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

struct Feasible {
    x: CareSolution,
    y: CareSolution,
    rho: f64,
}

/// Smallest eigenvalue of a symmetric matrix, and a square-root factor of its PSD part.
fn psd_factor(m: &DMatrix<f64>) -> (f64, DMatrix<f64>) {
    let n = m.nrows();
    if n == 0 {
        return (0.0, DMatrix::zeros(0, 0));
    }
    let eig = nalgebra::linalg::SymmetricEigen::new(m.clone());
    let lmin = eig.eigenvalues.min();
    let sq = DVector::from_iterator(n, eig.eigenvalues.iter().map(|&l| l.max(0.0).sqrt()));
    (lmin, &eig.eigenvectors * DMatrix::from_diagonal(&sq))
}

impl NormalizedPlant {
    fn bfull(&self) -> DMatrix<f64> {
        hstack(&self.b1, &self.b2)
    }

    fn cfull(&self) -> DMatrix<f64> {
        vstack(&self.c1, &self.c2)
    }

    fn r_matrices(&self, gamma: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        let d1r = hstack(&self.d11, &self.d12);
        let d1c = vstack(&self.d11, &self.d21);
        let mut r = d1r.transpose() * &d1r;
        for i in 0..self.m1 {
            r[(i, i)] -= gamma * gamma;
        }
        let mut rt = &d1c * d1c.transpose();
        for i in 0..self.p1 {
            rt[(i, i)] -= gamma * gamma;
        }
        (r, rt)
    }

    /// The Riccati test of γ (Zhou, Doyle & Glover, Thm. 17.1).
    fn test(&self, gamma: f64, opts: &CareOptions) -> Result<Feasible, GammaRejection> {
        if gamma <= self.parrott * (1.0 + 1e-12) {
            return Err(GammaRejection::BelowParrott);
        }
        let (r, rt) = self.r_matrices(gamma);
        let rinv = r.try_inverse().ok_or(GammaRejection::BelowParrott)?;
        let rtinv = rt.try_inverse().ok_or(GammaRejection::BelowParrott)?;
        let b = self.bfull();
        let c = self.cfull();
        let d1r = hstack(&self.d11, &self.d12);
        let d1c = vstack(&self.d11, &self.d21);
        let brd = &b * &rinv;
        let ax = &self.a - &brd * d1r.transpose() * &self.c1;
        let rx = &brd * b.transpose();
        let qx = self.c1.transpose()
            * (DMatrix::identity(self.p1, self.p1) - &d1r * &rinv * d1r.transpose())
            * &self.c1;
        let x = care_with(&ax, &rx, &qx, opts).map_err(GammaRejection::XRiccati)?;
        let crt = c.transpose() * &rtinv;
        let ay = self.a.transpose() - &crt * &d1c * self.b1.transpose();
        let ry = &crt * &c;
        let qy = &self.b1
            * (DMatrix::identity(self.m1, self.m1) - d1c.transpose() * &rtinv * &d1c)
            * self.b1.transpose();
        let y = care_with(&ay, &ry, &qy, opts).map_err(GammaRejection::YRiccati)?;
        let (xmin, _) = psd_factor(&x.x);
        if xmin < -PSD_TOL * x.x.norm().max(1.0) {
            return Err(GammaRejection::XIndefinite(xmin));
        }
        let (ymin, ly) = psd_factor(&y.x);
        if ymin < -PSD_TOL * y.x.norm().max(1.0) {
            return Err(GammaRejection::YIndefinite(ymin));
        }
        let core = ly.transpose() * &x.x * &ly;
        let rho = if core.nrows() == 0 {
            0.0
        } else {
            core.symmetric_eigenvalues().max().max(0.0)
        };
        if rho >= gamma * gamma * (1.0 - 1e-10) {
            return Err(GammaRejection::Coupling(rho));
        }
        Ok(Feasible { x, y, rho })
    }

    /// Central controller of the normalized plant from feasible Riccati solutions.
    fn central_controller(&self, gamma: f64, feas: &Feasible) -> Result<Realization, HinfError> {
        let (n, m1, m2, p1, p2) = (self.a.nrows(), self.m1, self.m2, self.p1, self.p2);
        let (r, rt) = self.r_matrices(gamma);
        let b = self.bfull();
        let c = self.cfull();
        let d1r = hstack(&self.d11, &self.d12);
        let d1c = vstack(&self.d11, &self.d21);
        let x = &feas.x.x;
        let y = &feas.y.x;
        let f = -r
            .lu()
            .solve(&(d1r.transpose() * &self.c1 + b.transpose() * x))
            .ok_or(HinfError::Linalg(LinalgError::SingularSylvester))?;
        let lt = rt
            .lu()
            .solve(&(&d1c * self.b1.transpose() + &c * y))
            .ok_or(HinfError::Linalg(LinalgError::SingularSylvester))?;
        let l = -lt.transpose();
        let f12 = f.rows(m1 - p2, p2).into_owned();
        let f2 = f.rows(m1, m2).into_owned();
        let l12 = l.columns(p1 - m2, m2).into_owned();
        let l2 = l.columns(p1, p2).into_owned();
        let d1111 = self.d11.view((0, 0), (p1 - m2, m1 - p2)).into_owned();
        let d1112 = self.d11.view((0, m1 - p2), (p1 - m2, p2)).into_owned();
        let d1121 = self.d11.view((p1 - m2, 0), (m2, m1 - p2)).into_owned();
        let d1122 = self.d11.view((p1 - m2, m1 - p2), (m2, p2)).into_owned();
        let dhat = if p1 - m2 == 0 {
            -d1122
        } else {
            let g =
                DMatrix::identity(p1 - m2, p1 - m2) * (gamma * gamma) - &d1111 * d1111.transpose();
            let sol = g
                .lu()
                .solve(&d1112)
                .ok_or(HinfError::Linalg(LinalgError::SingularSylvester))?;
            -(&d1121 * d1111.transpose() * sol) - d1122
        };
        let zinv = DMatrix::identity(n, n) - y * x / (gamma * gamma);
        let zl2 = zinv
            .lu()
            .solve(&l2)
            .ok_or(HinfError::Linalg(LinalgError::SingularX1 { rcond: 0.0 }))?;
        let bk = -zl2 + (&self.b2 + l12) * &dhat;
        let c2f = &self.c2 + f12;
        let ck = f2 - &dhat * &c2f;
        let ak = &self.a + &b * &f - &bk * &c2f;
        Ok((ak, bk, ck, dhat))
    }
}

/// Builds and verifies the controller at `gamma`; returns the controller and the closed-loop
/// diagnostics `(norm, peak, abscissa)`.
fn build_and_verify(
    plant: &StateSpace,
    np: &NormalizedPlant,
    gamma: f64,
    feas: &Feasible,
    slack: f64,
) -> Result<(StateSpace, f64, f64, f64), HinfError> {
    let (ak, bk, ck, dk) = np.central_controller(gamma, feas)?;
    let k = denormalize(np, ak, bk, ck, dk)?;
    let k = k.named(
        &plant.output_names[plant.noutputs() - np.p2..],
        &plant.input_names[plant.ninputs() - np.m2..],
    )?;
    let cl = plant.lft_lower(&k)?;
    let hn = match hinf_norm(&cl) {
        Ok(hn) => hn,
        Err(NormError::Unstable { abscissa }) => {
            return Err(HinfError::VerificationFailed {
                gamma,
                detail: format!("unstable (spectral abscissa {abscissa:.3e})"),
            })
        }
        Err(e) => return Err(e.into()),
    };
    let abscissa = hn.abscissa;
    let bound = if hn.certified { hn.upper } else { hn.value };
    if bound > gamma * (1.0 + slack) {
        return Err(HinfError::VerificationFailed {
            gamma,
            detail: format!("norm {:.6e} exceeds gamma", hn.value),
        });
    }
    Ok((k, hn.value, hn.peak_omega, abscissa))
}

fn rejection_text(r: &GammaRejection) -> String {
    match r {
        GammaRejection::BelowParrott => "gamma does not exceed the Parrott bound of D11".into(),
        GammaRejection::XRiccati(e) => format!("X Riccati: {e}"),
        GammaRejection::YRiccati(e) => format!("Y Riccati: {e}"),
        GammaRejection::XIndefinite(v) => format!("X not positive semidefinite (min eig {v:.3e})"),
        GammaRejection::YIndefinite(v) => format!("Y not positive semidefinite (min eig {v:.3e})"),
        GammaRejection::Coupling(rho) => format!("rho(XY) = {rho:.6e} >= gamma^2"),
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
    plant: &StateSpace,
    n_meas: usize,
    n_ctrl: usize,
    gamma: f64,
) -> Result<HinfSolution, HinfError> {
    if !(gamma.is_finite() && gamma > 0.0) {
        return Err(HinfError::InvalidOption(
            "gamma must be positive and finite".into(),
        ));
    }
    if plant.nstates() == 0 {
        return Err(HinfError::Dimension(
            "the plant has no states: the static problem is a Parrott matrix dilation, which hinfsyn does not solve".into(),
        ));
    }
    let np = normalize(plant, n_meas, n_ctrl)?;
    h2_riccatis(&np, &fast_care())?;
    let feas = np
        .test(gamma, &CareOptions::default())
        .map_err(|r| HinfError::GammaInfeasible {
            gamma,
            reason: rejection_text(&r),
        })?;
    let (controller, norm, peak, abscissa) =
        build_and_verify(plant, &np, gamma, &feas, HINF_VERIFY_SLACK)?;
    Ok(HinfSolution {
        controller,
        gamma,
        gamma_low: np.parrott,
        gamma_controller: gamma,
        closed_loop_norm: norm,
        closed_loop_peak_omega: peak,
        closed_loop_abscissa: abscissa,
        x_residual: feas.x.residual,
        y_residual: feas.y.residual,
        coupling: feas.rho / (gamma * gamma),
        iterations: 1,
        status: HinfStatus::FixedGamma,
        history: vec![GammaTest {
            gamma,
            rejection: None,
            rho_xy: Some(feas.rho),
        }],
    })
}

/// Estimate of `‖F_l(P, K2)‖∞` for the H2 controller by a coarse frequency sweep (a log
/// grid and the plant's resonances; a lower bound on that norm, used only as the first
/// trial γ).
fn h2_closed_loop_estimate(
    plant: &StateSpace,
    np: &NormalizedPlant,
    x2: &CareSolution,
    y2: &CareSolution,
) -> Option<f64> {
    let f2 = -(np.b2.transpose() * &x2.x + np.d12.transpose() * &np.c1);
    let l2 = -(&y2.x * np.c2.transpose() + &np.b1 * np.d21.transpose());
    let ak = &np.a + &np.b2 * &f2 + &l2 * &np.c2;
    let k = denormalize(np, ak, -l2, f2, DMatrix::zeros(np.m2, np.p2)).ok()?;
    let cl = plant.lft_lower(&k).ok()?;
    let ev = FrequencyEvaluator::new(&cl);
    let mut best = 0.0f64;
    let mut omegas = crate::lti::logspace(1e-3, 1e4, 30);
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
/// feasible γ also raises the certified lower bound to `sqrt(ρ(X Y))`.
struct GammaSearch {
    /// Largest known lower bound (rejected γ, certified bound or Parrott bound).
    lo: f64,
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
}

impl GammaSearch {
    fn new(lo: f64, tol: f64) -> Self {
        Self {
            lo,
            hi: f64::INFINITY,
            lo_pt: None,
            phi_hi: None,
            tol,
            last_moved_lo: false,
            pending_rf: false,
            rf_streak: 0,
            lo_untested: false,
            history: Vec::new(),
        }
    }

    fn converged(&self) -> bool {
        self.hi.is_finite() && self.hi / self.lo.max(f64::MIN_POSITIVE) - 1.0 <= self.tol
    }

    fn record(&mut self, gamma: f64, res: Result<Feasible, GammaRejection>) {
        let rho = match &res {
            Ok(f) => Some(f.rho),
            Err(GammaRejection::Coupling(r)) => Some(*r),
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
                }
                // X, Y decrease with γ, so no γ ≤ sqrt(ρ(X Y)) can be feasible.
                let bound = f.rho.sqrt();
                if bound > self.lo {
                    self.lo = bound;
                    self.lo_untested = self.lo_pt.is_none();
                }
            }
            Err(_) => {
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

/// γ-optimal H∞ synthesis: the smallest γ (to `opts.tol`) and a verified controller.
///
/// # Errors
/// [`HinfError::Dimension`], [`HinfError::NonFinite`], [`HinfError::InvalidOption`] for bad
/// input; [`HinfError::D12RankDeficient`], [`HinfError::D21RankDeficient`],
/// [`HinfError::NotStabilizable`], [`HinfError::NotDetectable`],
/// [`HinfError::P12JwAxisZero`], [`HinfError::P21JwAxisZero`] for violated assumptions;
/// [`HinfError::Infeasible`] if no γ up to `opts.gamma_max` passes;
/// [`HinfError::VerificationFailed`] if no controller passes the independent check.
pub fn hinfsyn(
    plant: &StateSpace,
    n_meas: usize,
    n_ctrl: usize,
    opts: &HinfOptions,
) -> Result<HinfSolution, HinfError> {
    opts.validate()?;
    if plant.nstates() == 0 {
        return Err(HinfError::Dimension(
            "the plant has no states: the static problem is a Parrott matrix dilation, which hinfsyn does not solve".into(),
        ));
    }
    let np = normalize(plant, n_meas, n_ctrl)?;
    let (x2, y2) = h2_riccatis(&np, &fast_care())?;
    let care_opts = fast_care();
    let mut it = GammaSearch::new(np.parrott, opts.tol);
    // First trial: the H2 closed-loop norm estimate; grow geometrically until feasible.
    let est = h2_closed_loop_estimate(plant, &np, &x2, &y2).unwrap_or(1.0);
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
    while !it.converged() && it.history.len() < opts.max_iter {
        let c = it.next_candidate();
        it.record(c, np.test(c, &care_opts));
    }
    let status = if it.converged() {
        HinfStatus::Converged
    } else {
        HinfStatus::MaxIterations
    };
    let (lo, hi, history) = (it.lo, it.hi, it.history);
    // Build at γ_high (1 + margin); enlarge the margin if verification fails.
    let mut margin = opts.controller_margin;
    let mut last_err = None;
    for _ in 0..VERIFY_ATTEMPTS {
        let gc = hi * (1.0 + margin);
        match np.test(gc, &CareOptions::default()) {
            Ok(feas) => match build_and_verify(plant, &np, gc, &feas, opts.verify_slack) {
                Ok((controller, norm, peak, abscissa)) => {
                    return Ok(HinfSolution {
                        controller,
                        gamma: hi,
                        gamma_low: lo,
                        gamma_controller: gc,
                        closed_loop_norm: norm,
                        closed_loop_peak_omega: peak,
                        closed_loop_abscissa: abscissa,
                        x_residual: feas.x.residual,
                        y_residual: feas.y.residual,
                        coupling: feas.rho / (gc * gc),
                        iterations: history.len(),
                        status,
                        history,
                    })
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
        margin = if margin == 0.0 { 1e-4 } else { margin * 10.0 };
    }
    Err(last_err.unwrap_or(HinfError::VerificationFailed {
        gamma: hi,
        detail: "no attempt made".into(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Seeded random plant with `n` states, `m1` disturbances, `m2` controls, `p1`
    /// performance outputs and `p2` measurements.
    fn random_plant(
        seed: u64,
        n: usize,
        (m1, m2, p1, p2): (usize, usize, usize, usize),
        d11: bool,
        d22: bool,
    ) -> StateSpace {
        let mut r = SplitMix64::new(seed);
        let mut g = |rows: usize, cols: usize| DMatrix::from_fn(rows, cols, |_, _| r.normal());
        let a = g(n, n);
        let b = g(n, m1 + m2);
        let c = g(p1 + p2, n);
        let mut d = DMatrix::zeros(p1 + p2, m1 + m2);
        d.view_mut((0, m1), (p1, m2)).copy_from(&g(p1, m2));
        d.view_mut((p1, 0), (p2, m1)).copy_from(&g(p2, m1));
        if d11 {
            d.view_mut((0, 0), (p1, m1)).copy_from(&(g(p1, m1) * 0.5));
        }
        if d22 {
            d.view_mut((p1, m1), (p2, m2)).copy_from(&g(p2, m2));
        }
        StateSpace::new(a, b, c, d).unwrap()
    }

    const DIMS: (usize, usize, usize, usize) = (3, 2, 3, 2);

    fn verify(plant: &StateSpace, sol: &HinfSolution) {
        let cl = plant.lft_lower(&sol.controller).unwrap();
        assert!(cl.spectral_abscissa() < 0.0);
        let norm = hinf_norm(&cl).unwrap().value;
        assert!(norm <= sol.gamma_controller * (1.0 + 1e-6));
        assert!(sol.gamma_low <= sol.gamma && sol.gamma <= sol.gamma_controller);
    }

    #[test]
    fn random_plants_are_solved_and_verified() {
        for seed in 0..6u64 {
            let plant = random_plant(seed, 5 + seed as usize, DIMS, seed % 2 == 0, seed % 3 == 0);
            let sol = hinfsyn(&plant, 2, 2, &HinfOptions::default()).unwrap();
            assert_eq!(sol.status, HinfStatus::Converged);
            assert!(sol.gamma / sol.gamma_low - 1.0 <= 1e-4);
            verify(&plant, &sol);
            // The optimum is attained from above: the closed loop cannot beat gamma_low.
            assert!(sol.closed_loop_norm >= sol.gamma_low * (1.0 - 1e-6));
        }
    }

    #[test]
    fn d22_and_input_scaling_do_not_change_gamma() {
        let p0 = random_plant(21, 7, DIMS, true, false);
        let g0 = hinfsyn(&p0, 2, 2, &HinfOptions::default()).unwrap().gamma;
        // Loop shifting: D22 leaves the achievable performance unchanged.
        let mut p1 = p0.clone();
        p1.d[(3, 3)] = 0.7;
        p1.d[(4, 4)] = -1.3;
        p1.d[(3, 4)] = 0.4;
        let s1 = hinfsyn(&p1, 2, 2, &HinfOptions::default()).unwrap();
        verify(&p1, &s1);
        // Rescaling a control and a measurement channel changes nothing either.
        let mut p2 = p0.clone();
        p2.b.column_mut(3).scale_mut(5.0);
        p2.d.column_mut(3).scale_mut(5.0);
        p2.c.row_mut(4).scale_mut(0.1);
        p2.d.row_mut(4).scale_mut(0.1);
        let s2 = hinfsyn(&p2, 2, 2, &HinfOptions::default()).unwrap();
        verify(&p2, &s2);
        for g in [s1.gamma, s2.gamma] {
            assert!((g - g0).abs() <= 2e-4 * g0, "{g} vs {g0}");
        }
    }

    #[test]
    fn static_plant_is_a_named_error_not_a_panic() {
        let p = StateSpace::gain(DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 0.0]));
        assert!(matches!(
            hinfsyn(&p, 1, 1, &HinfOptions::default()),
            Err(HinfError::Dimension(_))
        ));
    }

    #[test]
    fn fixed_gamma_controller() {
        let plant = random_plant(3, 6, DIMS, true, true);
        let opt = hinfsyn(&plant, 2, 2, &HinfOptions::default()).unwrap();
        let at = hinf_controller_at(&plant, 2, 2, 1.5 * opt.gamma).unwrap();
        assert_eq!(at.status, HinfStatus::FixedGamma);
        verify(&plant, &at);
        assert!(matches!(
            hinf_controller_at(&plant, 2, 2, 0.99 * opt.gamma_low),
            Err(HinfError::GammaInfeasible { .. })
        ));
    }

    /// Isolates the last state: row and column `n − 1` of `A` vanish except the diagonal.
    fn isolate_last(plant: &mut StateSpace, pole: f64) {
        let n = plant.nstates();
        for j in 0..n {
            plant.a[(n - 1, j)] = 0.0;
            plant.a[(j, n - 1)] = 0.0;
        }
        plant.a[(n - 1, n - 1)] = pole;
    }

    #[test]
    fn each_violated_assumption_has_its_error() {
        let opts = HinfOptions::default();
        for seed in 0..3u64 {
            let base = random_plant(100 + seed, 6, DIMS, seed == 1, seed == 2);
            let (m1, p1, n) = (3, 3, 6);
            // D12 = 0: the control is not penalized.
            let mut p = base.clone();
            p.d.view_mut((0, m1), (p1, 2)).fill(0.0);
            assert!(matches!(
                hinfsyn(&p, 2, 2, &opts),
                Err(HinfError::D12RankDeficient { rank: 0, .. })
            ));
            // D21 of rank 1.
            let mut p = base.clone();
            let row = p.d.view((p1, 0), (1, m1)).into_owned();
            p.d.view_mut((p1 + 1, 0), (1, m1)).copy_from(&(row * 2.0));
            assert!(matches!(
                hinfsyn(&p, 2, 2, &opts),
                Err(HinfError::D21RankDeficient { rank: 1, .. })
            ));
            // Unstable mode that the controls cannot reach.
            let mut p = base.clone();
            isolate_last(&mut p, 0.5);
            p.b.view_mut((n - 1, m1), (1, 2)).fill(0.0);
            assert!(matches!(
                hinfsyn(&p, 2, 2, &opts),
                Err(HinfError::NotStabilizable { .. })
            ));
            // Unstable mode that the measurements do not see.
            let mut p = base.clone();
            isolate_last(&mut p, 0.5);
            p.c.view_mut((p1, n - 1), (2, 1)).fill(0.0);
            assert!(matches!(
                hinfsyn(&p, 2, 2, &opts),
                Err(HinfError::NotDetectable { .. })
            ));
            // Integrator invisible in z (but controllable and measured): P12 zero at s = 0.
            let mut p = base.clone();
            isolate_last(&mut p, 0.0);
            p.c.view_mut((0, n - 1), (p1, 1)).fill(0.0);
            assert!(matches!(
                hinfsyn(&p, 2, 2, &opts),
                Err(HinfError::P12JwAxisZero)
            ));
            // Integrator not driven by w (but controllable and measured): P21 zero at s = 0.
            let mut p = base.clone();
            isolate_last(&mut p, 0.0);
            p.b.view_mut((n - 1, 0), (1, m1)).fill(0.0);
            assert!(matches!(
                hinfsyn(&p, 2, 2, &opts),
                Err(HinfError::P21JwAxisZero)
            ));
            // A γ ceiling below the optimum.
            let tiny = HinfOptions {
                gamma_max: 1e-3,
                ..HinfOptions::default()
            };
            assert!(matches!(
                hinfsyn(&base, 2, 2, &tiny),
                Err(HinfError::Infeasible { .. })
            ));
            // Bad partition and bad options.
            assert!(matches!(
                hinfsyn(&base, 9, 2, &opts),
                Err(HinfError::Dimension(_))
            ));
            let bad = HinfOptions {
                tol: 0.0,
                ..HinfOptions::default()
            };
            assert!(matches!(
                hinfsyn(&base, 2, 2, &bad),
                Err(HinfError::InvalidOption(_))
            ));
        }
    }
}
