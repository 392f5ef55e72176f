//! The normalized plant (`D22 = 0`, `D12 = [0; I]`, `D21 = [0, I]`), its assumption
//! checks, the Riccati pair at one γ, and the controller built and verified from it.

use super::*;

/// A γ within this relative distance of the Parrott lower bound `max(σ̄[D1111 D1112],
/// σ̄[D1111; D1121])` is rejected: there `γ² I − D11ᵀ D11` is singular to rounding.
const PARROTT_RTOL: f64 = 1e-12;
/// The coupling condition `ρ(X∞ Y∞) < γ²` is required with this relative margin (the
/// controller's `(I − γ⁻² Y∞ X∞)⁻¹` would otherwise be ill-conditioned).
const COUPLING_RTOL: f64 = 1e-10;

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

pub(super) fn hstack(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(a.nrows(), a.ncols() + b.ncols());
    out.columns_mut(0, a.ncols()).copy_from(a);
    out.columns_mut(a.ncols(), b.ncols()).copy_from(b);
    out
}

pub(super) fn vstack(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(a.nrows() + b.nrows(), a.ncols());
    out.rows_mut(0, a.nrows()).copy_from(a);
    out.rows_mut(a.nrows(), b.nrows()).copy_from(b);
    out
}

/// `σ̄(m)` of a real matrix ([`crate::linalg::sigma_max_real`]); `NaN` if `m` has a
/// non-finite entry (the plant's entries are checked finite before any use).
pub(super) fn sigma_max_real(m: &DMatrix<f64>) -> f64 {
    crate::linalg::sigma_max_real(m).unwrap_or(f64::NAN)
}

/// For `M` (p × m, p ≥ m) of full column rank: an orthogonal `Θ` (p × p) and nonsingular
/// `R` (m × m) with `Θᵀ M R = [0; I]`. Returns the numerical rank on failure.
pub(super) fn column_compression(
    m: &DMatrix<f64>,
    scale: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), usize> {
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
        crate::linalg::eigenvalues_or_schur(&plant.a)?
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

/// [`normalize`], with a stabilizability or detectability verdict rechecked on the
/// balanced realization ([`StateSpace::balance_states`]: same transfer function, so the
/// same controllers) before it is reported: the verdict is a rank decision whose
/// tolerance scales with ‖A‖, and in badly scaled state coordinates (entries of A spanning
/// many decades, e.g. a companion-form weight with denominator constants of 10¹³) that
/// tolerance swamps the small entries and every stable mode. Returns the balanced plant
/// when the recheck was needed (the normalization is of its coordinates).
///
/// # Errors
/// Those of [`normalize`] on the balanced plant after a failed first verdict, otherwise
/// those of the first call.
pub(crate) fn normalize_rechecked(
    plant: &StateSpace,
    n_meas: usize,
    n_ctrl: usize,
) -> Result<(Option<StateSpace>, NormalizedPlant), HinfError> {
    match normalize(plant, n_meas, n_ctrl) {
        Err(HinfError::NotStabilizable { .. } | HinfError::NotDetectable { .. }) => {
            let balanced = plant.balance_states();
            let np = normalize(&balanced, n_meas, n_ctrl)?;
            Ok((Some(balanced), np))
        }
        other => Ok((None, other?)),
    }
}

/// PBH test: every eigenvalue `λ` of `A` with `Re λ ≥ −tol` must have
/// `[A − λI, B]` of full row rank. With `dual` the error names detectability.
pub(super) fn check_stabilizable(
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

/// Newton steps of the retry in [`care_conclusive`]: Kleinman's iteration converges
/// quadratically from the Schur solution, so a few steps bring a residual of 10⁻⁷ to
/// rounding level.
const RETRY_NEWTON_STEPS: usize = 8;

/// Whether a failed Riccati solve proves that no stabilizing solution exists: an
/// eigenvalue of the Hamiltonian on the imaginary axis beyond its perturbation bound
/// (`certified`, [`LinalgError::ImaginaryAxisEigenvalues`]). Nothing else is a proof.
/// An eigenvalue merely within `axis_tol·‖H‖` of the axis, a residual above tolerance, a
/// singular `X1` (rcond below its floor) or a solution that does not verify as
/// stabilizing are numerical failures of this solve, not facts about the equation; so is
/// a stable subspace of the wrong dimension ([`LinalgError::StableSubspaceDimension`]):
/// the spectrum of a real Hamiltonian matrix is symmetric about the imaginary axis
/// (`λ` and `−λ̄`, with multiplicities), so without an eigenvalue on the axis exactly `n`
/// of its `2n` eigenvalues are stable, and a computed count other than `n` means that a
/// mirrored pair came out on one side, i.e. errors larger than its distance from the axis.
/// (Measured on a D,G–K scaled plant of 66 states: eigenvalue condition numbers up to
/// 10¹⁴ after balancing, 65 stable eigenvalues computed at every γ below 5.1, while the
/// previous iterate's controller reaches 1.38 on that plant and SLICOT's SB10AD builds
/// one below 1.3; `tests/data/hinf_open/dgk_scaled_n66.json`.)
pub(super) fn proves_no_solution(e: &LinalgError) -> bool {
    matches!(
        e,
        LinalgError::ImaginaryAxisEigenvalues {
            certified: true,
            ..
        }
    )
}

/// Whether a failed Riccati solve is a spectral verdict (eigenvalues at the axis, certified
/// or not, or a stable subspace of the wrong dimension): the failures the H2 solves hand to
/// the Newton–Kleinman iteration ([`care_h2`]).
fn spectral_failure(e: &LinalgError) -> bool {
    matches!(
        e,
        LinalgError::ImaginaryAxisEigenvalues { .. } | LinalgError::StableSubspaceDimension { .. }
    )
}

/// [`care_with`], retried after an inconclusive failure ([`proves_no_solution`] false)
/// with Newton refinement and an explicit stability check (skipped after an uncertified
/// axis verdict, which the same Schur form would repeat), then once more with the
/// symplectic balancing switched, and last from the matrix sign function of the
/// Hamiltonian ([`care_sign`], certified by Newton's method; it needs no eigenvalue, so it
/// does not share the Schur form's miscounts on Hamiltonians with eigenvalue condition
/// numbers up to 10¹⁴). When every attempt fails, the error of the last Schur attempt
/// *with* balancing is returned: the balanced Hamiltonian's eigenvalues are the accurate
/// ones (errors `κ(λ)·ε·‖H‖` with the smaller `‖H‖`), so an unbalanced attempt's claim of
/// eigenvalues within `axis_tol·‖H‖` of the axis, which the balanced spectrum refutes, is
/// not reported as a proof. (Measured on an H2 ride problem: balanced `‖H‖ = 2.2·10⁴`, the
/// nearest eigenvalue at `|Re λ| = 1.38`, relative distance `6·10⁻⁵`; unbalanced
/// `‖H‖ = 2.6·10¹⁰`, the same eigenvalue "on the axis" at `5·10⁻¹¹ < 10⁻¹⁰`.)
fn care_conclusive(
    a: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
    opts: &CareOptions,
) -> Result<CareSolution, LinalgError> {
    let first = care_with(a, r, q, opts);
    let Err(e) = first else {
        return first;
    };
    if proves_no_solution(&e) {
        return Err(e);
    }
    let refined = CareOptions {
        refine: true,
        newton_steps: RETRY_NEWTON_STEPS,
        check_stability: true,
        ..*opts
    };
    // An uncertified axis verdict comes from the Schur form, which the refined options
    // do not change: only the other balancing can tell more.
    let e_second = if matches!(e, LinalgError::ImaginaryAxisEigenvalues { .. }) {
        e
    } else {
        match care_with(a, r, q, &refined) {
            Ok(sol) => return Ok(sol),
            Err(e_second) => e_second,
        }
    };
    let switched = CareOptions {
        balance: !opts.balance,
        ..refined
    };
    let e_third = match care_with(a, r, q, &switched) {
        Ok(sol) => return Ok(sol),
        Err(e) => e,
    };
    let e = if opts.balance { e_second } else { e_third };
    if proves_no_solution(&e) {
        return Err(e);
    }
    care_sign(a, r, q, &refined).map_err(|_| e)
}

/// Newton steps of a γ test's Riccati solves (each stops early at a correction below
/// [`TEST_NEWTON_TOL`]`·‖X‖_F`; usually one or two are taken).
const TEST_NEWTON_STEPS: usize = 6;
/// Relative Newton correction at which a γ test's Riccati refinement stops.
const TEST_NEWTON_TOL: f64 = 1e-10;

/// Riccati settings of the controller's own solves: those of the γ tests
/// ([`gamma_test_care`]) with the explicit stability check of `A − R X`.
pub(super) fn controller_care() -> CareOptions {
    CareOptions {
        check_stability: true,
        ..gamma_test_care()
    }
}

/// Riccati settings of the γ tests (and of the H2 pair): Newton-refined, so that every solution carries its
/// forward error estimate ([`CareSolution::forward_error`]), which decides whether a
/// rejection is a proof; stability is that of the Hamiltonian's stable subspace.
pub(super) fn gamma_test_care() -> CareOptions {
    CareOptions {
        refine: true,
        newton_steps: TEST_NEWTON_STEPS,
        newton_tol: TEST_NEWTON_TOL,
        check_stability: false,
        ..CareOptions::default()
    }
}

/// [`care_conclusive`] for the H2 pair (`R, Q ⪰ 0`), where Hamiltonian eigenvalues on the
/// axis are checked once more by the Newton–Kleinman iteration ([`care_kleinman`]),
/// which needs no eigenvalues of `H`: with weights spanning many decades the balanced
/// Hamiltonian's eigenvalues have errors far beyond the axis test's bound (measured: an
/// LQG state weight of 10⁷ gives `‖H‖ = 3.4·10¹¹`, and the test's bound `axis_tol·‖H‖`
/// then takes every eigenvalue with `|Re λ| < 34` for one on the axis), so its verdict is
/// a proof only if no certified stabilizing solution exists. When `A` is stable (the
/// iteration's start) a stabilizing solution always exists, and a certified Kleinman
/// solution replaces the verdict; otherwise the axis verdict stands.
fn care_h2(
    a: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
    opts: &CareOptions,
) -> Result<CareSolution, LinalgError> {
    match care_conclusive(a, r, q, opts) {
        Err(e) if spectral_failure(&e) => care_kleinman(a, r, q, opts).map_err(|_| e),
        other => other,
    }
}

/// The H2 Riccati solutions `(X2, Y2)` of the normalized plant; their failure by proof
/// ([`proves_no_solution`], confirmed by the Newton–Kleinman iteration, [`care_h2`])
/// identifies jω-axis zeros of `P12` / `P21`. A solve that fails numerically is retried as
/// in [`care_conclusive`] and otherwise returned as [`HinfError::Linalg`].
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
    let ay = np.a.transpose() - np.c2.transpose() * &np.d21 * np.b1.transpose();
    let ry = np.c2.transpose() * &np.c2;
    let projy = DMatrix::identity(np.m1, np.m1) - np.d21.transpose() * &np.d21;
    let qy = &np.b1 * projy * np.b1.transpose();
    // Independent solves, side by side (as in the γ test); X's failure is reported first.
    let (x2, y2) = rayon::join(
        || care_h2(&ax, &rx, &qx, opts),
        || care_h2(&ay, &ry, &qy, opts),
    );
    let x2 = x2.map_err(|e| map(e, true))?;
    let y2 = y2.map_err(|e| map(e, false))?;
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
pub(super) type Realization = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

#[derive(Debug, Clone)]
pub(super) struct Feasible {
    pub(super) x: CareSolution,
    pub(super) y: CareSolution,
    pub(super) rho: f64,
    /// Error bound of `rho` from the forward error estimates of `X` and `Y`
    /// ([`coupling_error`]).
    pub(super) rho_error: f64,
}

/// Error bound of `ρ(X Y)` from forward errors `e_X ≥ ‖δX‖₂`, `e_Y ≥ ‖δY‖₂` of PSD `X`, `Y`:
/// `ρ(X Y) = λ_max(Y^½ X Y^½)` moves by at most `‖Y‖₂ e_X` under `δX` (Weyl), and by
/// symmetry `λ_max(X^½ Y X^½)` by at most `‖X‖₂ e_Y` under `δY`, so
/// `|δρ| ≤ ‖Y‖ e_X + ‖X‖ e_Y + e_X e_Y` (Frobenius norms bound the spectral ones).
pub(super) fn coupling_error(x: &CareSolution, y: &CareSolution) -> f64 {
    let (ex, ey) = (x.forward_error, y.forward_error);
    if !(ex.is_finite() && ey.is_finite()) {
        // An unknown error (no Newton correction) bounds nothing; ∞ rather than the NaN
        // of `0 · ∞`.
        return f64::INFINITY;
    }
    y.x.norm() * ex + x.x.norm() * ey + ex * ey
}

/// Smallest eigenvalue of a symmetric matrix, and a square-root factor of its PSD part.
pub(super) fn psd_factor(m: &DMatrix<f64>) -> (f64, DMatrix<f64>) {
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
    pub(super) fn bfull(&self) -> DMatrix<f64> {
        hstack(&self.b1, &self.b2)
    }

    pub(super) fn cfull(&self) -> DMatrix<f64> {
        vstack(&self.c1, &self.c2)
    }

    pub(super) fn r_matrices(&self, gamma: f64) -> (DMatrix<f64>, DMatrix<f64>) {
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
    pub(super) fn test(&self, gamma: f64, opts: &CareOptions) -> Result<Feasible, GammaRejection> {
        self.test_warm(gamma, opts, None)
    }

    /// [`Self::test`], with the Riccati solutions of a feasible γ nearby (`warm`) as the
    /// start of Newton's method ([`care_newton`]) for an equation whose Schur solve failed
    /// without proof: a solution it certifies (converged, residual, `A − R X` stable) is
    /// the stabilizing one, so the test goes on with it.
    pub(super) fn test_warm(
        &self,
        gamma: f64,
        opts: &CareOptions,
        warm: Option<&Feasible>,
    ) -> Result<Feasible, GammaRejection> {
        if gamma <= self.parrott * (1.0 + PARROTT_RTOL) {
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
        let crt = c.transpose() * &rtinv;
        let ay = self.a.transpose() - &crt * &d1c * self.b1.transpose();
        let ry = &crt * &c;
        let qy = &self.b1
            * (DMatrix::identity(self.m1, self.m1) - d1c.transpose() * &rtinv * &d1c)
            * self.b1.transpose();
        // The two Riccati equations are independent: solved side by side (each solve is
        // deterministic, so the result does not depend on the number of threads); an X
        // failure is reported first, as if the solves ran in order.
        let (x, y) = rayon::join(
            || care_conclusive(&ax, &rx, &qx, opts),
            || care_conclusive(&ay, &ry, &qy, opts),
        );
        let newton = |sol: Result<CareSolution, LinalgError>,
                      (a, r, q): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
                      x0: Option<&DMatrix<f64>>| match (sol, x0) {
            (Err(e), Some(x0)) if !proves_no_solution(&e) => {
                care_newton(a, r, q, x0, opts).map_err(|_| e)
            }
            (sol, _) => sol,
        };
        let x = newton(x, (&ax, &rx, &qx), warm.map(|w| &w.x.x));
        let x = x.map_err(GammaRejection::XRiccati)?;
        let y = newton(y, (&ay, &ry, &qy), warm.map(|w| &w.y.x));
        let y = y.map_err(GammaRejection::YRiccati)?;
        // An eigenvalue moves by at most ‖δX‖₂ (Weyl), so only one below −(rounding +
        // forward error) proves that no PSD solution exists; one within it is a zero
        // eigenvalue to the accuracy of the solution.
        let psd_floor = |sol: &CareSolution| -(PSD_TOL * sol.x.norm().max(1.0) + sol.forward_error);
        let (xmin, _) = psd_factor(&x.x);
        if xmin < psd_floor(&x) {
            return Err(GammaRejection::XIndefinite(xmin));
        }
        let (ymin, ly) = psd_factor(&y.x);
        if ymin < psd_floor(&y) {
            return Err(GammaRejection::YIndefinite(ymin));
        }
        let core = ly.transpose() * &x.x * &ly;
        let rho = if core.nrows() == 0 {
            0.0
        } else {
            core.symmetric_eigenvalues().max().max(0.0)
        };
        let rho_error = coupling_error(&x, &y);
        if rho >= gamma * gamma * (1.0 - COUPLING_RTOL) {
            return Err(if rho - rho_error >= gamma * gamma {
                GammaRejection::Coupling(rho)
            } else {
                GammaRejection::CouplingWithinError {
                    rho,
                    error: rho_error,
                }
            });
        }
        Ok(Feasible {
            x,
            y,
            rho,
            rho_error,
        })
    }

    /// Central controller of the normalized plant from feasible Riccati solutions.
    pub(super) fn central_controller(
        &self,
        gamma: f64,
        feas: &Feasible,
    ) -> Result<Realization, HinfError> {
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
        // B̂1 = Z (−L2 + (B2 + L12) D̂11): both terms carry Z (Zhou, Doyle & Glover,
        // Thm. 17.1, with B̂2 D̂12⁻¹ = Z (B2 + L12)).
        let zinv = DMatrix::identity(n, n) - y * x / (gamma * gamma);
        let bk = zinv
            .lu()
            .solve(&((&self.b2 + l12) * &dhat - l2))
            .ok_or(HinfError::Linalg(LinalgError::SingularX1 { rcond: 0.0 }))?;
        let c2f = &self.c2 + f12;
        let ck = f2 - &dhat * &c2f;
        let ak = &self.a + &b * &f - &bk * &c2f;
        Ok((ak, bk, ck, dhat))
    }
}

/// A controller built by [`build_and_verify`] with its closed-loop diagnostics.
pub(super) struct Verified {
    /// The controller `K`.
    pub controller: StateSpace,
    /// `‖F_l(P, K)‖∞` (the Bruinsma–Steinbuch value, attained at `peak`).
    pub norm: f64,
    /// Frequency of the closed-loop peak (rad/s).
    pub peak: f64,
    /// Spectral abscissa of the closed loop.
    pub abscissa: f64,
    /// An upper bound on `‖F_l(P, K)‖∞` proven by an axis-free Hamiltonian
    /// ([`crate::lti::norm::HinfNorm::certified`]); `None` when near-axis eigenvalues
    /// that raise no singular value leave the iteration's level unproven.
    pub upper: Option<f64>,
}

/// Builds and verifies the controller at `gamma`: the closed loop with `plant` stable and
/// its norm at most `γ (1 + slack) + allowance` (`allowance`: the response change of a
/// removal of hidden modes, zero otherwise); returns the controller and the closed-loop
/// diagnostics.
pub(super) fn build_and_verify(
    plant: &StateSpace,
    np: &NormalizedPlant,
    gamma: f64,
    feas: &Feasible,
    slack: f64,
    allowance: f64,
) -> Result<Verified, HinfError> {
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
    if bound > gamma * (1.0 + slack) + allowance {
        return Err(HinfError::VerificationFailed {
            gamma,
            detail: format!("norm {:.6e} exceeds gamma", hn.value),
        });
    }
    Ok(Verified {
        controller: k,
        norm: hn.value,
        peak: hn.peak_omega,
        abscissa,
        upper: hn.certified.then_some(hn.upper),
    })
}

pub(super) fn rejection_text(r: &GammaRejection) -> String {
    match r {
        GammaRejection::BelowParrott => "gamma does not exceed the Parrott bound of D11".into(),
        GammaRejection::XRiccati(e) => format!("X Riccati: {e}"),
        GammaRejection::YRiccati(e) => format!("Y Riccati: {e}"),
        GammaRejection::XIndefinite(v) => format!("X not positive semidefinite (min eig {v:.3e})"),
        GammaRejection::YIndefinite(v) => format!("Y not positive semidefinite (min eig {v:.3e})"),
        GammaRejection::Coupling(rho) => format!("rho(XY) = {rho:.6e} >= gamma^2"),
        GammaRejection::CouplingWithinError { rho, error } => {
            format!("rho(XY) = {rho:.6e} >= gamma^2, but only within its error bound {error:.3e}")
        }
    }
}
