//! H∞ synthesis against SLICOT SB10AD reference optima (tests/data/hinf, provenance in
//! tests/data/REFERENCE_PROVENANCE.md): γ must agree with `gamma_opt` to a relative 1e-4,
//! and the returned controller must pass the independent closed-loop check and keep the
//! back-off contract `γ_opt ≤ ‖F_l(P, K)‖∞ ≤ (1 + backoff) γ ≤ (1 + backoff)(1 + tol) γ_opt`
//! for several back-offs.

use nalgebra::DMatrix;
use suspmu::lti::norm::hinf_norm;
use suspmu::lti::{Partitioned, StateSpace};
use suspmu::synth::hinf::{hinfsyn, HinfOptions, HinfStatus, HINF_BACKOFF, HINF_VERIFY_SLACK};

fn matrix(v: &serde_json::Value, rows_hint: usize) -> DMatrix<f64> {
    let rows = v.as_array().expect("matrix rows");
    if rows.is_empty() {
        return DMatrix::zeros(rows_hint, 0);
    }
    let r = rows.len();
    let c = rows[0].as_array().expect("row").len();
    DMatrix::from_fn(r, c, |i, j| rows[i][j].as_f64().expect("number"))
}

pub fn load(name: &str) -> (StateSpace, usize, usize, serde_json::Value) {
    load_from("hinf", name)
}

/// The system of the `a`, `b`, `c`, `d` fields of `v`.
fn system(v: &serde_json::Value) -> StateSpace {
    let a = matrix(&v["a"], 0);
    let n = a.nrows();
    let b = matrix(&v["b"], n);
    let c = matrix(&v["c"], 0);
    let d = matrix(&v["d"], c.nrows());
    StateSpace::new(a, b, c, d).expect("system")
}

/// [`load`] from `tests/data/DIR`.
fn load_from(dir: &str, name: &str) -> (StateSpace, usize, usize, serde_json::Value) {
    let path = format!(
        "{}/tests/data/{dir}/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).expect("reference file");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let sys = system(&v);
    let n_meas = v["n_meas"].as_u64().expect("n_meas") as usize;
    let n_ctrl = v["n_ctrl"].as_u64().expect("n_ctrl") as usize;
    (sys, n_meas, n_ctrl, v["reference"].clone())
}

/// Relative accuracy of the certified SLICOT optimum (its bisection tolerance).
const REFERENCE_RTOL: f64 = 1e-6;
/// Back-offs whose contract is checked on every reference plant (the default first).
const BACKOFFS: [f64; 4] = [HINF_BACKOFF, 0.0, 1e-2, 5e-2];

/// `hinfsyn` at `backoff` with the requested back-off honoured (no verification retry),
/// and the returned controller re-verified independently: stable closed loop with
/// ‖F_l(P, K)‖∞ ≤ `gamma_controller`; returns the solution and that norm.
fn synthesize_and_verify(
    name: &str,
    plant: &Partitioned,
    backoff: f64,
) -> (suspmu::synth::hinf::HinfSolution, f64) {
    let opts = HinfOptions {
        backoff,
        ..HinfOptions::default()
    };
    let sol = hinfsyn(plant, &opts).expect("synthesis");
    assert_eq!(sol.backoff, backoff, "{name}: back-off enlarged");
    let cl = plant.lft_lower(&sol.controller).expect("closed loop");
    assert!(cl.spectral_abscissa() < 0.0, "{name}: closed loop unstable");
    let norm = hinf_norm(&cl).expect("norm").value;
    assert!(
        norm <= sol.gamma_controller * (1.0 + 1e-6),
        "{name}: {norm} > {}",
        sol.gamma_controller
    );
    (sol, norm)
}

fn check(name: &str) {
    let (plant, n_meas, n_ctrl, reference) = load(name);
    let gamma_opt = reference["gamma_opt"].as_f64().expect("gamma_opt");
    let plant = Partitioned::new(plant, n_meas, n_ctrl).expect("partition");
    for backoff in BACKOFFS {
        let (sol, norm) = synthesize_and_verify(name, &plant, backoff);
        assert_eq!(sol.status, HinfStatus::Converged);
        let rel = (sol.gamma - gamma_opt).abs() / gamma_opt;
        assert!(
            rel <= 1e-4,
            "{name}: gamma {} vs SB10AD {gamma_opt} (rel {rel:.2e}), bracket [{}, {}]",
            sol.gamma,
            sol.gamma_low,
            sol.gamma
        );
        assert!(sol.gamma_low <= gamma_opt * (1.0 + REFERENCE_RTOL) && sol.gamma >= sol.gamma_low);
        assert_eq!(sol.gamma_controller, sol.gamma * (1.0 + backoff), "{name}");
        // The contract against SLICOT's certified optimum (an upper bound on γ_opt to
        // REFERENCE_RTOL): never below the optimum, at most (1 + backoff)(1 + tol) above it.
        let above = (1.0 + backoff) * (1.0 + HinfOptions::default().tol);
        assert!(
            norm <= above * gamma_opt * (1.0 + 1e-6),
            "{name} (backoff {backoff}): norm {norm} above {above} x {gamma_opt}"
        );
        assert!(
            norm >= gamma_opt * (1.0 - REFERENCE_RTOL),
            "{name}: norm {norm} below the optimum {gamma_opt}"
        );
        assert_eq!(sol.controller.nstates(), plant.sys().nstates());
        assert!(sol.x_residual <= 1e-9 && sol.y_residual <= 1e-9);
    }
}

#[test]
fn n4_a() {
    check("n4_a");
}

#[test]
fn n8_d11_d22() {
    check("n8_d11_d22");
}

#[test]
fn n16_a() {
    check("n16_a");
}

#[test]
fn n32_d11_d22() {
    check("n32_d11_d22");
}

#[test]
fn n64_a() {
    check("n64_a");
}

#[test]
fn campaign_case_with_a_failed_riccati_solve_is_not_infeasible() {
    check("campaign_d11_square_d21_n8");
}

#[test]
fn campaign_case_in_badly_scaled_coordinates_is_stabilizable() {
    check("campaign_scaled_d11_n16");
}

#[test]
fn campaign_case_with_a_nearly_singular_square_d12_keeps_its_lower_bound() {
    check("campaign_d11_square_d12_n8");
}

#[test]
fn campaign_case_with_a_square_d21_keeps_its_lower_bound() {
    check("campaign_d11_square_d21_n12");
}

/// A plant on which SLICOT certifies only an upper bound `gamma_certified_upper` on γ_opt
/// (SB10AD fails below it): `hinfsyn` must return a verified controller whose closed-loop
/// norm is at most that bound, with `gamma_low` below the norm.
fn check_against_upper_bound(name: &str) {
    let (plant, n_meas, n_ctrl, reference) = load(name);
    let upper = reference["gamma_certified_upper"]
        .as_f64()
        .expect("gamma_certified_upper");
    let plant = Partitioned::new(plant, n_meas, n_ctrl).expect("partition");
    for backoff in BACKOFFS {
        let (sol, norm) = synthesize_and_verify(name, &plant, backoff);
        assert!(
            matches!(sol.status, HinfStatus::Converged | HinfStatus::Inconclusive),
            "{name}: status {:?}",
            sol.status
        );
        assert!(
            norm <= upper * (1.0 + backoff) * (1.0 + REFERENCE_RTOL),
            "{name} (backoff {backoff}): norm {norm} above SLICOT's certified {upper}"
        );
        assert!(
            sol.gamma_low <= norm && sol.gamma_low <= sol.gamma,
            "{name}: {sol:?}"
        );
    }
}

#[test]
fn campaign_trap_with_a_negligible_riccati_q_is_solved_by_rescaling() {
    check_against_upper_bound("campaign_trap_near_singular_d12_n8");
}

/// A conditioning trap of the oracle campaign at 96 states (`D12` a single column with
/// σ = 7·10⁻⁵, D11 ≠ 0): the explicit stability check of `A − R X` found the Riccati
/// solutions non-stabilizing (abscissa +0.13, rounding of an ill-conditioned spectrum)
/// at every γ and every back-off, and `hinfsyn` returned no controller. Built without that
/// check, the controller must stabilise the plant, keep `‖F_l(P, K)‖∞ ≤ gamma_controller`
/// on its own re-measured closed loop, with γ at most SLICOT's certified level (the back-off
/// may be enlarged: the conditioning forbids a controller within 10⁻³ of γ).
#[test]
fn campaign_trap_rejected_by_a_rounding_stability_check_gets_a_controller() {
    let name = "campaign_trap_near_singular_d12_n96";
    let (plant, n_meas, n_ctrl, reference) = load(name);
    let upper = reference["gamma_certified_upper"]
        .as_f64()
        .expect("gamma_certified_upper");
    let rtol = reference["rtol"].as_f64().expect("rtol");
    let plant = Partitioned::new(plant, n_meas, n_ctrl).expect("partition");
    let sol = hinfsyn(&plant, &HinfOptions::default()).expect("synthesis");
    let cl = plant.lft_lower(&sol.controller).expect("closed loop");
    assert!(cl.spectral_abscissa() < 0.0, "{name}: closed loop unstable");
    let norm = hinf_norm(&cl).expect("norm").value;
    assert!(
        norm <= sol.gamma_controller * (1.0 + HINF_VERIFY_SLACK),
        "{name}: {norm} > {}",
        sol.gamma_controller
    );
    assert!(
        sol.gamma <= upper * (1.0 + rtol),
        "{name}: gamma {} above SLICOT's certified {upper}",
        sol.gamma
    );
    assert!(
        sol.gamma_low <= norm && sol.gamma_low <= sol.gamma,
        "{name}: {sol:?}"
    );
}

/// A D,G-scaled K-step plant of the spring–mass–damper benchmark with a stable mode at
/// `s = −10⁻⁴` unobservable to rounding: its Hamiltonian pair near the origin landed on
/// the imaginary axis at some γ and off it at others, and the γ iteration took those
/// verdicts as proofs and ended at 1.1536 (controller norm 1.0674, below its own
/// `gamma_low`). SLICOT certifies γ_opt ≤ 0.81. Without the hidden mode the search ends
/// at SLICOT's γ, and the controller is verified with the plant as given (its largest
/// open-loop response is 58.7, so the removal may move it by at most 5.9·10⁻³).
#[test]
fn hidden_stable_mode_near_the_origin_is_not_a_proof_of_infeasibility() {
    let name = "hidden_mode_dgk_smd_n20";
    let (plant, n_meas, n_ctrl, reference) = load(name);
    let upper = reference["gamma_certified_upper"].as_f64().expect("upper");
    let sb10ad = reference["sb10ad_job1_gamma"].as_f64().expect("sb10ad");
    let plant = Partitioned::new(plant, n_meas, n_ctrl).expect("partition");
    let sol = hinfsyn(&plant, &HinfOptions::default()).expect("synthesis");
    assert_eq!(sol.hidden_modes, 1, "{name}");
    assert!(
        (sol.gamma - sb10ad).abs() <= 1e-3 * sb10ad && sol.gamma <= upper,
        "{name}: gamma {} against SB10AD {sb10ad} (certified upper {upper})",
        sol.gamma
    );
    let cl = plant.lft_lower(&sol.controller).expect("closed loop");
    assert!(cl.spectral_abscissa() < 0.0, "{name}: closed loop unstable");
    let norm = hinf_norm(&cl).expect("norm").value;
    // The removed mode's residual gain is allowed on top of gamma_controller, and it is
    // small: the controller still beats SLICOT's certified level.
    assert!(sol.hidden_response_error <= 1e-4 * 58.7, "{name}");
    assert!(
        norm <= sol.gamma_controller * (1.0 + 1e-6) + sol.hidden_response_error
            && norm <= upper * (1.0 + sol.backoff),
        "{name}: norm {norm}, gamma_controller {}, backoff {}, allowance {}",
        sol.gamma_controller,
        sol.backoff,
        sol.hidden_response_error
    );
    assert!(
        sol.gamma_low <= norm && sol.gamma_low <= sol.gamma,
        "{name}"
    );
}

/// A D,G-scaled K-step plant of the ride config's mixed design (66 states) whose X
/// Hamiltonian has eigenvalue condition numbers up to 10¹⁴ after balancing: every γ test
/// below 5.1 computed 65 stable eigenvalues of 132, and that count was taken as proof
/// that no stabilizing solution exists, so `gamma_low` came out at 1.873 although the
/// previous iterate's controller (stored with the plant) reaches 1.383 on it. A count
/// other than `n` without a certified axis eigenvalue contradicts the Hamiltonian
/// symmetry of the exact spectrum, so it is a numerical failure: the lower bound must
/// stay below every norm a controller is known to reach. With the failed Schur solves
/// retried from the matrix sign function (`linalg::care_sign`) the search ends at
/// γ = 1.289, below SLICOT's certified 1.2997, with a controller of norm 1.308 (back-off
/// 0.1). Its bracket closes only through inconclusive tests, and SciPy's extended-pencil
/// Riccati solver puts the optimum below 1.25, which is why the plant is in
/// `tests/data/hinf_open/`, the open cases, and not among the reference plants that must
/// reach the optimum.
#[test]
fn wrong_stable_subspace_dimension_is_not_a_proof_of_infeasibility() {
    let name = "dgk_scaled_n66";
    let (plant, n_meas, n_ctrl, reference) = load_from("hinf_open", name);
    let k_prev = system(&reference["previous_controller"]);
    let plant = Partitioned::new(plant, n_meas, n_ctrl).expect("partition");
    let reached = hinf_norm(&plant.lft_lower(&k_prev).expect("closed loop"))
        .expect("norm")
        .value;
    let ab13dd = reference["previous_controller_ab13dd_norm"]
        .as_f64()
        .expect("ab13dd");
    assert!(
        (reached - ab13dd).abs() <= 2e-3 * ab13dd,
        "{name}: {reached} vs {ab13dd}"
    );
    let sol = hinfsyn(&plant, &HinfOptions::default()).expect("synthesis");
    assert!(
        sol.gamma_low <= reached,
        "{name}: gamma_low {} above the norm {reached} a known controller reaches",
        sol.gamma_low
    );
    let cl = plant.lft_lower(&sol.controller).expect("closed loop");
    let norm = hinf_norm(&cl).expect("norm").value;
    assert!(
        sol.gamma_low <= norm && sol.gamma_low <= sol.gamma,
        "{name}"
    );
    assert_ne!(
        sol.status,
        HinfStatus::Converged,
        "{name}: the bracket is not proven"
    );
    assert!(
        norm < reached && norm <= sol.gamma_controller * (1.0 + 1e-6),
        "{name}: controller norm {norm}, previous {reached}, gamma_controller {}",
        sol.gamma_controller
    );
    // The γ tests whose Schur forms miscount are solved by the sign-function retry
    // (`linalg::care_sign`, certified by Newton's method): the search gets to SLICOT's
    // certified value (SB10AD per γ with an AB13DD check of its controller), and the
    // controller within 1 % of it.
    let slicot = reference["gamma_certified_upper"]
        .as_f64()
        .expect("gamma_certified_upper");
    assert!(
        sol.gamma <= slicot * (1.0 + 1e-3) && norm <= slicot * 1.01,
        "{name}: gamma {}, controller norm {norm}, SLICOT certifies {slicot}",
        sol.gamma
    );
}
