//! The ride LQG (`[lqg] cost = "ride"`) on the ride config's road (ISO 8608 class C at
//! 20 m/s) and the paper's rigid car: its Riccati and H2 certificates, its nominal ride
//! gain against the passive car, and an independent check in Python
//! (`tests/oracles/lqg_ride_check.py`: SciPy CARE solutions of the un-normalized H2
//! problem, Gramians of the exported closed loop, SLICOT SB10HD when installed) that the
//! controller is the H2-optimal one for the exported plant.
//!
//! Without python3 and SciPy the oracle part prints `skipped: ...` and returns, unless
//! `SUSPMU_REQUIRE_PYTHON=1` (set by `.ci/run`), where it fails.

use std::path::Path;
use suspmu::app::design::build_models;
use suspmu::app::plants::ride_cost_plant;
use suspmu::config::{self, LqgCost, Spec};
use suspmu::io::SystemJson;
use suspmu::lti::StateSpace;
use suspmu::ride::{ride_model, spectral_metrics, RideH2Plant, SpectralSettings};
use suspmu::synth::lqg::{lqg_for_cost, LqgDesign};

mod oracle;

/// Largest relative residual accepted for the two Riccati equations: the solver's own
/// residual check (relative to the equation's scale) on a 31-state problem.
const RICCATI_RESIDUAL_TOL: f64 = 1e-10;
/// Agreement of the Gramian and Riccati values of the optimal cost (the tool's own
/// verification tolerance).
const H2_AGREEMENT: f64 = 1e-9;
/// Agreement with the independent Python computations (the brief's 1e-6 relative).
const ORACLE_TOL: f64 = 1e-6;
/// Bound on the ride LQG's W_k heave RMS over the passive car's (nominal rigid car, class
/// C, 20 m/s). Reasoning: on the passive car 30–47 % of the W_k-weighted mean square
/// lies around the tyre hop (55–100 rad/s), where no controller moves the body
/// acceleration much; a controller that halved the RMS elsewhere (a quarter of the mean
/// square) and left the hop band alone would reach √(0.47 + 0.53/4) ≈ 0.78. An optimal
/// controller on the nominal car must do at least that well.
const COMFORT_BOUND: f64 = 0.8;
/// The default weights' documented promise: travel and tyre load within 1.10 × passive.
const TRAVEL_TYRE_BOUND: f64 = 1.10;

fn ride_spec() -> Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/gaspar2003-ride.toml");
    config::load(Some(&path), &["lqg.cost=\"ride\"".to_string()])
        .unwrap()
        .1
}

fn design(spec: &Spec) -> (StateSpace, RideH2Plant, LqgDesign) {
    let LqgCost::Ride(cost) = spec.lqg.cost else {
        panic!("cost = \"ride\" expected")
    };
    let models = build_models(spec).unwrap();
    let plant = ride_cost_plant(spec, &models.rigid, &cost).unwrap();
    let d = lqg_for_cost(&plant.sys, plant.n_meas, plant.n_ctrl).unwrap();
    (models.rigid, plant, d)
}

#[test]
fn ride_lqg_certificates_and_nominal_gain() {
    let spec = ride_spec();
    let (rigid, plant, d) = design(&spec);
    let s = &d.solution;
    assert!(s.x_residual <= RICCATI_RESIDUAL_TOL, "X: {}", s.x_residual);
    assert!(s.y_residual <= RICCATI_RESIDUAL_TOL, "Y: {}", s.y_residual);
    assert!(s.closed_loop_abscissa < 0.0);
    assert!(
        (s.h2_norm - s.h2_norm_formula).abs() <= H2_AGREEMENT * s.h2_norm_formula,
        "{} vs {}",
        s.h2_norm,
        s.h2_norm_formula
    );
    // The optimum beats the passive car's cost (the open loop of the same plant).
    let nz = plant.sys.noutputs() - plant.n_meas;
    let nw = plant.sys.ninputs() - plant.n_ctrl;
    let open = plant
        .sys
        .select(&(0..nw).collect::<Vec<_>>(), &(0..nz).collect::<Vec<_>>())
        .unwrap();
    let j_passive = suspmu::lti::norm::h2_norm(&open).unwrap();
    assert!(
        s.h2_norm < j_passive,
        "{} vs passive {j_passive}",
        s.h2_norm
    );

    // The exact ride metrics on the nominal rigid car (exact delay, ISO band).
    let level = spec.ride.level.unwrap();
    let road = spec.ride.road(level).unwrap();
    let model = ride_model(&spec.vehicle, &rigid, &spec.actuator).unwrap();
    let st = SpectralSettings::default();
    let p = spectral_metrics(&model, None, &road, &st).unwrap().metrics;
    let l = spectral_metrics(&model, Some(&d.controller), &road, &st)
        .unwrap()
        .metrics;
    let comfort = l.heave_acc_wk_rms / p.heave_acc_wk_rms;
    assert!(comfort <= COMFORT_BOUND, "comfort ratio {comfort}");
    for (name, a, b) in [
        ("sd_f", l.sd_f_rms, p.sd_f_rms),
        ("sd_r", l.sd_r_rms, p.sd_r_rms),
        ("dlc_f", l.dlc_f, p.dlc_f),
        ("dlc_r", l.dlc_r, p.dlc_r),
    ] {
        assert!(a / b <= TRAVEL_TYRE_BOUND, "{name}: {}", a / b);
    }
    println!(
        "ride LQG at {} m/s: comfort {comfort:.3} x passive, travel {:.3}/{:.3}, DLC {:.3}/{:.3}",
        road.speed,
        l.sd_f_rms / p.sd_f_rms,
        l.sd_r_rms / p.sd_r_rms,
        l.dlc_f / p.dlc_f,
        l.dlc_r / p.dlc_r
    );
}

#[test]
fn ride_lqg_is_h2_optimal_for_the_exported_plant() {
    if !oracle::python_ready(&["numpy", "scipy"]) {
        return;
    }
    let spec = ride_spec();
    let (_, plant, d) = design(&spec);
    let tmp = tempfile::tempdir().unwrap();
    let write = |name: &str, sys: &StateSpace| {
        let path = tmp.path().join(name);
        std::fs::write(
            &path,
            serde_json::to_string(&SystemJson::from_system(sys)).unwrap(),
        )
        .unwrap();
        path
    };
    let p = write("plant_lqg_ride.json", &plant.sys);
    let k = write("controller_lqg.json", &d.controller);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/oracles/lqg_ride_check.py");
    let out = std::process::Command::new("python3")
        .arg(&script)
        .arg(&p)
        .arg(&k)
        .arg(plant.n_meas.to_string())
        .arg(plant.n_ctrl.to_string())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    println!("ride LQG H2 norm {}; oracle {v}", d.h2_norm);
    let get = |key: &str| v[key].as_f64().unwrap_or_else(|| panic!("{key}: {v}"));
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert_eq!(v["stable"], serde_json::Value::Bool(true));
    let h2 = d.h2_norm;
    assert!(rel(h2, get("optimal")) <= ORACLE_TOL, "{h2} vs optimal {v}");
    assert!(rel(h2, get("closed_loop")) <= ORACLE_TOL, "{h2} vs {v}");
    assert!(rel(h2, get("closed_loop_obs")) <= ORACLE_TOL, "{h2} vs {v}");
    if let Some(sb) = v["sb10hd"].as_f64() {
        assert!(rel(h2, sb) <= ORACLE_TOL, "{h2} vs SB10HD {sb}");
    }
}

/// `design` then `simulate` of the paper's example with the ride LQG and light
/// overrides: `ride_summary.json` has `lqg_reference`, its shares are the formula applied to
/// the designs' nominal rigid metrics, and its sampled counts are those of the passive car.
/// LQG leaves the nominal flexible car unstable, so `simulate` exits with code 3 after
/// writing its files and says so.
#[test]
fn simulate_reports_the_lqg_reference() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let sets = [
        "synthesis.max_iterations=1",
        "synthesis.omega_points=40",
        "output.omega_points=50",
        "reduction.methods=[\"balanced\"]",
        "synthesis.designs=[\"complex\"]",
        "simulation.samples=4",
        "ride.duration=20",
        "ride.class=\"C\"",
        "lqg.cost=\"ride\"",
    ];
    let run = |cmd: &str| {
        let mut c = assert_cmd::Command::cargo_bin("suspmu").unwrap();
        c.arg("--out").arg(&dir).arg("--no-progress");
        for s in sets {
            c.args(["--set", s]);
        }
        c.arg(cmd).assert()
    };
    run("design").success();
    let out = run("simulate").code(3);
    let o = out.get_output();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("lqg reference: W_k heave"), "{text}");
    assert!(
        text.contains("lqg reference: UNSTABLE on the nominal flexible car"),
        "{text}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("ride_summary.json")).unwrap())
            .unwrap();
    let r = &v["lqg_reference"];
    let num = |x: &serde_json::Value| x.as_f64().unwrap_or_else(|| panic!("{x}"));
    let a_p = num(&v["designs"]["passive"]["nominal_rigid"]["heave_acc_wk_rms"]);
    assert_eq!(num(&r["passive_heave_acc_wk_rms"]), a_p);
    let a_l = num(&r["lqg_heave_acc_wk_rms"]);
    assert!(a_l < COMFORT_BOUND * a_p, "{a_l} vs passive {a_p}");
    for d in ["complex", "complex_reduced"] {
        let a_d = num(&v["designs"][d]["nominal_rigid"]["heave_acc_wk_rms"]);
        let share = num(&r["share_of_lqg_gain"][d]);
        assert!(
            (share - (a_p - a_d) / (a_p - a_l)).abs() <= 1e-12,
            "{d}: {share}"
        );
    }
    assert_eq!(r["nominal_flexible_stable"], serde_json::Value::Bool(false));
    assert!(v["unstable"].as_array().unwrap().iter().any(|n| n == "lqg"));
    let s = &r["sampled"];
    assert_eq!(s["count"], v["designs"]["passive"]["sampled"]["count"]);
    let (count, stable) = (num(&s["count"]), num(&s["stable"]));
    assert_eq!(num(&s["stable_share"]), stable / count);
}
