//! H2 synthesis of a badly scaled plant: the ride-cost plant of `[lqg] cost = "ride"`
//! (31 states: shaped ISO 8608 road, six Padé sections of the wheelbase delay, the rigid
//! car with actuators, W_k; outputs normalized by the passive ride metrics, force weight
//! ≈ 2.5·10⁻⁵ per newton). Its X2 Riccati equation has `‖A − R X‖_F ≈ 1.1·10¹¹` against a
//! spectrum of size 10³, and the road mode `−ω_c = −2π · 0.011 · v` is uncontrollable, so it
//! stays an eigenvalue of `A − R X` and is its abscissa. On these exact data an unbalanced
//! QR iteration put that abscissa at +16.4 1/s, which failed the Riccati solution as not
//! stabilizing, and the unbalanced retry then reported a jω-axis zero of `P12` that the
//! plant does not have. The references are independent: SciPy's CARE solutions of the
//! un-normalized problem and SLICOT SB10HD on the balanced plant
//! (tests/data/REFERENCE_PROVENANCE.md).

use nalgebra::DMatrix;
use serde::Deserialize;
use suspmu::io::SystemJson;
use suspmu::lti::StateSpace;

/// Agreement with the independent optimal cost (SciPy and SB10HD agree to 3.4·10⁻¹¹).
const H2_REFERENCE_TOL: f64 = 1e-9;
/// Agreement of a computed spectral abscissa with the reference (both ≈ 1 in size; the
/// eigenvalues of the balanced matrices are accurate to ≈ 10⁻¹²).
const ABSCISSA_TOL: f64 = 1e-8;

#[derive(Deserialize)]
struct Case {
    n_meas: usize,
    n_ctrl: usize,
    h2_scipy_care: f64,
    h2_sb10hd: f64,
    closed_loop_abscissa: f64,
    x_closed_loop_abscissa: f64,
    plant: SystemJson,
}

fn case() -> (Case, StateSpace) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/h2/ride_cost_plant.json"
    );
    let text = std::fs::read_to_string(path).expect("reading the case");
    let case: Case = serde_json::from_str(&text).expect("parsing the case");
    let sys = case.plant.to_system(path).expect("the plant");
    (case, sys)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn ride_cost_plant_has_its_h2_optimal_controller() {
    let (case, sys) = case();
    let s = suspmu::synth::h2::h2syn(&sys, case.n_meas, case.n_ctrl).expect("h2syn");
    for (name, reference) in [("SciPy", case.h2_scipy_care), ("SB10HD", case.h2_sb10hd)] {
        assert!(
            rel(s.h2_norm, reference) <= H2_REFERENCE_TOL,
            "{} vs {name} {reference}",
            s.h2_norm
        );
    }
    assert!(
        (s.closed_loop_abscissa - case.closed_loop_abscissa).abs() <= ABSCISSA_TOL,
        "{} vs {}",
        s.closed_loop_abscissa,
        case.closed_loop_abscissa
    );
}

/// The X2 Riccati equation of the un-normalized problem, `R = D12ᵀ D12`:
/// `(A − B2 R⁻¹ D12ᵀ C1)ᵀ X + X (·) − X B2 R⁻¹ B2ᵀ X + C1ᵀ (I − D12 R⁻¹ D12ᵀ) C1 = 0`;
/// its closed loop keeps the uncontrollable road mode as abscissa.
#[test]
fn x2_riccati_closed_loop_keeps_the_road_mode() {
    let (case, sys) = case();
    let (nw, nz) = (sys.ninputs() - case.n_ctrl, sys.noutputs() - case.n_meas);
    let b2 = sys.b.columns(nw, case.n_ctrl).into_owned();
    let c1 = sys.c.rows(0, nz).into_owned();
    let d12 = sys.d.view((0, nw), (nz, case.n_ctrl)).into_owned();
    let r_inv = (d12.transpose() * &d12)
        .try_inverse()
        .expect("D12 full rank");
    let a = &sys.a - &b2 * &r_inv * d12.transpose() * &c1;
    let r = &b2 * &r_inv * b2.transpose();
    let q = c1.transpose() * (DMatrix::identity(nz, nz) - &d12 * &r_inv * d12.transpose()) * &c1;
    let x = suspmu::linalg::care(&a, &r, &q).expect("care");
    assert!(
        (x.closed_loop_abscissa - case.x_closed_loop_abscissa).abs() <= ABSCISSA_TOL,
        "{} vs {}",
        x.closed_loop_abscissa,
        case.x_closed_loop_abscissa
    );
}
