//! The rigid 4-DOF half-car (paper §2, eqs. (1)–(3)), nominal and with the real
//! parametric uncertainty pulled out.

use super::mechanics::{suspension_assembly, OutputRow};
use super::{HalfCar, Uncertainty, VehicleError, DELTA_INPUTS, DELTA_OUTPUTS};
use crate::lti::StateSpace;
use nalgebra::{DMatrix, DVector};

/// Geometry matrix `G = [1, 1; l_f, −l_r]`: the body points above the axles move as
/// `[x1f, x1r] = Gᵀ [x1, θ]`, and forces `[F_f, F_r]` at those points give the heave force
/// and pitch moment `G [F_f, F_r]`.
fn geometry(car: &HalfCar) -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[1.0, 1.0, car.l_f, -car.l_r])
}

fn vec4(v: [f64; 4]) -> DVector<f64> {
    DVector::from_row_slice(&v)
}

/// The eight physical output rows for `q = [x1, θ, x2f, x2r]` and inputs whose road
/// columns are `off` and `off + 1` of `nv`.
fn physical_rows(car: &HalfCar, nv: usize, off: usize) -> Vec<OutputRow> {
    let row = |name: &str| OutputRow::zero(name, 4, nv);
    let mut heave = row("heave_acc");
    heave.ca = vec4([1.0, 0.0, 0.0, 0.0]);
    let mut pitch = row("pitch_acc");
    pitch.ca = vec4([0.0, 1.0, 0.0, 0.0]);
    let mut sd_f = row("sd_f");
    sd_f.cq = vec4([1.0, car.l_f, -1.0, 0.0]);
    let mut sd_r = row("sd_r");
    sd_r.cq = vec4([1.0, -car.l_r, 0.0, -1.0]);
    let mut td_f = row("td_f");
    td_f.cq = vec4([0.0, 0.0, 1.0, 0.0]);
    td_f.dv[off] = -1.0;
    let mut td_r = row("td_r");
    td_r.cq = vec4([0.0, 0.0, 0.0, 1.0]);
    td_r.dv[off + 1] = -1.0;
    let mut acc_f = row("acc_f");
    acc_f.ca = vec4([1.0, car.l_f, 0.0, 0.0]);
    let mut acc_r = row("acc_r");
    acc_r.ca = vec4([1.0, -car.l_r, 0.0, 0.0]);
    vec![heave, pitch, sd_f, sd_r, td_f, td_r, acc_f, acc_r]
}

fn body_parts(car: &HalfCar) -> (DVector<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    (
        DVector::from_row_slice(&[car.m_s, car.i_theta]),
        DMatrix::zeros(2, 2),
        DMatrix::zeros(2, 2),
        geometry(car),
    )
}

/// The nominal rigid half-car `M z̈ + B ż + K z = K_r w + G_a f` (paper eq. (1) without
/// the uncertainty term), `z = [x1, θ, x2f, x2r]`, state `[z; ż]` (8 states):
///
/// ```text
///   M = diag(m_s, I_θ, m_uf, m_ur),
///   K = [G K_s Gᵀ, −G K_s; −K_s Gᵀ, K_s + K_t],   B likewise with B_s (and 0 for K_t),
///   K_r = [0; K_t],   G_a = [−G; I].
/// ```
///
/// Inputs `[w_f, w_r, f_f, f_r]` (road displacement in m, actuator force in N; a positive
/// force pushes the axle up and the body down). Outputs `[heave_acc, pitch_acc, sd_f,
/// sd_r, td_f, td_r, acc_f, acc_r]` = `[ẍ1, θ̈, x1f − x2f, x1r − x2r, x2f − w_f,
/// x2r − w_r, ẍ1 + l_f θ̈, ẍ1 − l_r θ̈]` (see the module conventions).
///
/// # Errors
/// [`VehicleError`] for non-physical parameters (see [`HalfCar::check`]).
pub fn rigid(car: &HalfCar) -> Result<StateSpace, VehicleError> {
    car.check()?;
    let (m_b, k_b, b_b, g) = body_parts(car);
    let sys = suspension_assembly(car, &m_b, &k_b, &b_b, &g, None);
    Ok(sys.realize(&physical_rows(car, 4, 0), &super::PHYSICAL_INPUTS)?)
}

/// The rigid half-car with the five real parameter perturbations pulled out: an LFT
/// `M_δ` such that `F_u(M_δ, diag(δ))`, `δ ∈ [−1, 1]⁵`, is the model [`rigid`] of the
/// vehicle with `m_s (1 + d_ms δ_ms)`, `k_i (1 + d_ki δ_ki)` (see [`HalfCar::perturbed`]).
///
/// Inputs `[ud_ms, ud_ksf, ud_ksr, ud_ktf, ud_ktr, w_f, w_r, f_f, f_r]`, outputs
/// `[yd_ms, yd_ksf, yd_ksr, yd_ktf, yd_ktr, heave_acc, …, acc_r]` (physical outputs as in
/// [`rigid`]); the loop is closed by `ud_i = δ_i yd_i`. All δ-channels carry forces (N).
///
/// # Derivation
/// Stiffnesses (in the numerator): the front spring force on the body is
/// `k_sf (1 + d δ)(x2f − x1f) = k̄_sf (x2f − x1f) + ud_ksf` with
/// `yd_ksf = d_ksf k̄_sf (x2f − x1f)`; likewise `yd_ksr`, and for the tyres (force on the
/// wheel `−k_t (1 + d δ)(x2 − w)`) `yd_kti = d_kti k̄_ti (x2i − w_i)`, entering the wheel
/// equation as `−ud_kti`.
///
/// Mass (in the denominator), the paper's form
/// `1/m_s = F_l([1/m̄, −d/m̄; 1, −d], δ) = 1/(m̄ (1 + d δ))`: with `F_h` the vertical force on
/// the body, `ẍ1 = (F_h − d_ms ud_ms)/m̄` and `yd_ms = F_h − d_ms ud_ms = m̄ ẍ1`; closing
/// `ud_ms = δ yd_ms` gives `yd_ms = F_h/(1 + d δ)`, i.e. `m̄ (1 + d δ) ẍ1 = F_h`.
///
/// Hence eq. (1) with `u_δ = [ud_ms, ud_ksf, ud_ksr, ud_ktf, ud_ktr]` and
///
/// ```text
///   F = [−d_ms, 1,    1,    0,  0;
///         0,    l_f, −l_r,  0,  0;
///         0,   −1,    0,   −1,  0;
///         0,    0,   −1,    0, −1],
/// ```
///
/// (the paper's printed `F_1`, `F_2`, `u_δ` and `y_δ` lists contain typos; this is the
/// derivation above, verified by the tests against [`rigid`] of the perturbed vehicle).
///
/// `I_θ` is not perturbed with `m_s`: as in the paper, the mass uncertainty enters the
/// heave equation only.
///
/// # Errors
/// [`VehicleError`] for non-physical parameters or ranges outside `[0, 1)`.
pub fn rigid_lft(car: &HalfCar, unc: &Uncertainty) -> Result<StateSpace, VehicleError> {
    car.check()?;
    unc.check()?;
    let (m_b, k_b, b_b, g) = body_parts(car);
    #[rustfmt::skip]
    let f = DMatrix::from_row_slice(4, 5, &[
        -unc.d_ms, 1.0, 1.0, 0.0, 0.0,
        0.0, car.l_f, -car.l_r, 0.0, 0.0,
        0.0, -1.0, 0.0, -1.0, 0.0,
        0.0, 0.0, -1.0, 0.0, -1.0,
    ]);
    let sys = suspension_assembly(car, &m_b, &k_b, &b_b, &g, Some(&f));
    let nv = 9;
    let row = |i: usize| OutputRow::zero(DELTA_OUTPUTS[i], 4, nv);
    let mut y_ms = row(0);
    y_ms.ca = vec4([car.m_s, 0.0, 0.0, 0.0]);
    let mut y_ksf = row(1);
    let dk = unc.d_ksf * car.k_sf;
    y_ksf.cq = vec4([-dk, -dk * car.l_f, dk, 0.0]);
    let mut y_ksr = row(2);
    let dk = unc.d_ksr * car.k_sr;
    y_ksr.cq = vec4([-dk, dk * car.l_r, 0.0, dk]);
    let mut y_ktf = row(3);
    let dk = unc.d_ktf * car.k_tf;
    y_ktf.cq = vec4([0.0, 0.0, dk, 0.0]);
    y_ktf.dv[5] = -dk;
    let mut y_ktr = row(4);
    let dk = unc.d_ktr * car.k_tr;
    y_ktr.cq = vec4([0.0, 0.0, 0.0, dk]);
    y_ktr.dv[6] = -dk;
    let mut rows = vec![y_ms, y_ksf, y_ksr, y_ktf, y_ktr];
    rows.extend(physical_rows(car, nv, 5));
    let inputs: Vec<&str> = DELTA_INPUTS
        .iter()
        .chain(super::PHYSICAL_INPUTS.iter())
        .copied()
        .collect();
    Ok(sys.realize(&rows, &inputs)?)
}
