//! The shipped ride configuration (`configs/gaspar2003-ride.toml`) delivers the ride that
//! README's "Ride-shaped designs" table documents at 15, 20 and 25 m/s: `design`, then
//! `simulate --road C --speed V` at each speed with 100 sampled flexible vehicles (and the
//! 32 vertices of the parameter box), and the claims checked from the written files:
//!
//! - both designs certified at their performance level α (peak μ ≤ 1 on their own
//!   structure), the reduced controllers of at most 20 states, and no D,G–K run of the α
//!   search going on after an iteration more than 5 % above its best (the controller
//!   polish that follows a stopped run is not an iteration of it);
//! - both designs held to the config's ride budget (`[ride] budget = 1.1` at 15, 20 and
//!   25 m/s on 33 vehicles), as `summary.json` records, and `ride_summary.json`'s budget
//!   verdict (every sampled vehicle) consistent with its ratios;
//! - at every speed the mixed design improves the nominal flexible car's W_k-weighted heave
//!   RMS to at most [`MIXED_COMFORT`] × passive (README: 0.841 / 0.773 / 0.824; the
//!   ride-designs issue asks for 0.85) and the worst sampled vehicle's to at most
//!   [`MIXED_WORST_COMFORT`] × the passive car's worst, the complex design to at most
//!   [`COMPLEX_COMFORT`] × (0.915 / 0.901 / 0.938), and the mixed design beats the complex
//!   one by at least 3 points (the value of treating the parameters as real);
//! - each reduced controller keeps its full controller's nominal ride at 20 m/s (the
//!   `[ride] speed` of the config) within the order search's ride-keeping budget
//!   (`[reduction] ride_keep`, by default one point of passive) on every comfort and road-holding metric;
//! - pitch, travel and dynamic tyre load of every design within 1.10 × the passive car's,
//!   on the nominal car and on the worst sampled vehicle; every sampled vehicle stable with
//!   every controller; no bump-stop contact and no saturated actuator command in the time
//!   run;
//! - the nominal ratios recomputed from `vehicle_flexible.json` and the controller files by
//!   independent NumPy code (`tests/ride_improvement.py`), and the levels the α search
//!   declared infeasible by the controller-independent floor re-proven from the exported
//!   plant (`tests/floor_check.py`).
//!
//! About a minute and a half on two cores (the α search of two designs).

use assert_cmd::Command;
use serde_json::Value;
use std::path::Path;

mod oracle;

/// Bounds on the mixed design's W_k heave ratio at 15, 20 and 25 m/s.
const MIXED_COMFORT: [f64; 3] = [0.85, 0.80, 0.85];
/// Bound on the mixed designs' (full and reduced) worst-sampled W_k heave ratio.
const MIXED_WORST_COMFORT: f64 = 0.90;
/// Bounds on the complex design's W_k heave ratio at 15, 20 and 25 m/s.
const COMPLEX_COMFORT: [f64; 3] = [0.925, 0.91, 0.945];
/// The speeds of the ride evaluation [m/s].
const SPEEDS: [&str; 3] = ["15", "20", "25"];
/// Smallest lead of the mixed design over the complex one in W_k heave ratio.
const MIXED_LEAD: f64 = 0.03;
/// Bound on every other ride metric's ratio to passive (the ride specification's budget).
const OTHER: f64 = 1.10;
/// The order search's ride-keeping budget, with 10⁻⁶ for the quadrature tolerance of two
/// independent evaluations.
const RIDE_KEEP: f64 = suspmu::config::DEFAULT_RIDE_KEEP + 1e-6;

fn run(dir: &Path, args: &[&str]) {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/gaspar2003-ride.toml");
    Command::cargo_bin("suspmu")
        .unwrap()
        .arg("--out")
        .arg(dir)
        .args(["--quiet", "--no-plots", "--set", "simulation.samples=100"])
        .args(args)
        .arg(&config)
        .assert()
        .success();
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn ratio(d: &Value, case: &str, key: &str) -> f64 {
    d["ratio_to_passive"][case][key]
        .as_f64()
        .unwrap_or_else(|| panic!("ratio_to_passive.{case}.{key}"))
}

#[test]
fn ride_config_designs_improve_the_ride_with_certified_robust_performance() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("ride");
    run(&dir, &["design"]);
    let s = read_json(&dir.join("summary.json"));
    // The floor screen: a level above the mixed design's controller-independent floor
    // is proven infeasible without a synthesis (α = 1.50 and 1.17 at present).
    let proofs: Vec<&Value> = s["designs"]["mixed"]["alpha"]["trials"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| !t["floor"].is_null())
        .collect();
    assert!(
        !proofs.is_empty(),
        "no floor proof in the mixed alpha search"
    );
    for t in &proofs {
        assert!(t["floor"]["value"].as_f64().unwrap() > 1.0, "{t}");
        assert_eq!(t["passed"], false, "{t}");
        assert!(t["iterations"].is_null(), "{t}");
    }
    for name in ["complex", "mixed"] {
        let d = &s["designs"][name];
        assert_eq!(d["status"], "target_reached", "{name}");
        assert_eq!(d["certified"], true, "{name}");
        let mu = d["mu_peak"].as_f64().unwrap();
        assert!(mu <= 1.0, "{name}: peak mu {mu}");
        assert!(d["alpha"]["alpha"].as_f64().unwrap() > 0.0, "{name}: alpha");
        let order = d["reduced"]["order"].as_u64().unwrap();
        assert!(order <= 20, "{name}: reduced order {order}");
        let budget = &d["ride_budget"];
        assert_eq!(budget["budget"].as_f64(), Some(1.1), "{name}: {budget}");
        assert_eq!(
            budget["speeds_m_s"],
            serde_json::json!([15.0, 20.0, 25.0]),
            "{name}"
        );
        assert_eq!(budget["count"], 33, "{name}: {budget}");
        let ride_test = &d["reduced"]["admissibility"]["nominal_ride"];
        assert_eq!(ride_test["speed_m_s"], 20.0, "{name}: {ride_test}");
        assert_eq!(
            ride_test["budget"].as_f64(),
            Some(suspmu::config::DEFAULT_RIDE_KEEP),
            "{name}"
        );
        // D,G–K convergence (design speed issue): within every α trial, no iteration
        // before the last is more than 5 % above the best so far, and a last one that is
        // ended its run at the best.
        for trial in d["alpha"]["trials"].as_array().unwrap() {
            // A floor proof ran no synthesis and has no table.
            let rows = trial["iterations"]
                .as_array()
                .map(Vec::as_slice)
                .unwrap_or_default();
            let iterations: Vec<&Value> = rows
                .iter()
                .filter(|r| {
                    !r["note"]
                        .as_str()
                        .unwrap_or_default()
                        .starts_with("controller polish")
                })
                .collect();
            let mut best = f64::INFINITY;
            for (i, row) in iterations.iter().enumerate() {
                let mu = row["mu_peak"].as_f64().unwrap();
                if mu > 1.05 * best {
                    assert_eq!(i + 1, iterations.len(), "{name}: {trial}");
                    let note = trial["note"].as_str().unwrap();
                    assert!(note.contains("the iteration stops at the best"), "{note}");
                }
                best = best.min(mu);
            }
        }
    }

    // The report states the budget the designs were held to.
    Command::cargo_bin("suspmu")
        .unwrap()
        .args(["--quiet", "report"])
        .arg(&dir)
        .assert()
        .success();
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(
        html.contains("within 1.1 × the passive car's at 15, 20, 25 m/s"),
        "report.html does not state the ride budget"
    );
    for (v, speed) in SPEEDS.iter().enumerate() {
        // Each speed's evaluation replaces the previous one's `ride_summary.json`.
        run(&dir, &["simulate", "--road", "C", "--speed", speed]);
        check_ride(&dir, v, *speed == "20");
        if oracle::python_ready(&["numpy"]) {
            // The nominal ratios recomputed from the exported vehicle and controllers.
            let d = dir.to_str().unwrap();
            for (name, comfort) in [("mixed", MIXED_COMFORT[v]), ("complex", COMPLEX_COMFORT[v])] {
                let (comfort, other) = (comfort.to_string(), OTHER.to_string());
                python_check("tests/ride_improvement.py", &[d, name, &comfort, &other]);
            }
        }
    }
    if oracle::python_ready(&["numpy"]) {
        // The levels the α search declared infeasible by a floor, re-proven from the
        // exported plant.
        let dir = dir.to_str().unwrap();
        for name in ["complex", "mixed"] {
            python_check("tests/floor_check.py", &[dir, name]);
        }
    }
}

/// The ride claims of `simulate`'s `ride_summary.json` in `dir` at the speed of index `v`
/// of [`SPEEDS`]; `keep`: also the reduced controllers' ride keeping (the order search
/// tests it at `[ride] speed`, 20 m/s).
fn check_ride(dir: &Path, v: usize, keep: bool) {
    let r = read_json(&dir.join("ride_summary.json"));
    let designs = &r["designs"];
    let heave = |name: &str| ratio(&designs[name], "nominal_flexible", "heave_acc_wk_rms");
    let speed = SPEEDS[v];
    assert!(
        heave("mixed") <= MIXED_COMFORT[v],
        "{speed} m/s: {}",
        heave("mixed")
    );
    assert!(
        heave("complex") <= COMPLEX_COMFORT[v],
        "{speed} m/s: {}",
        heave("complex")
    );
    assert!(
        heave("complex") - heave("mixed") >= MIXED_LEAD,
        "{speed} m/s: mixed {} against complex {}",
        heave("mixed"),
        heave("complex")
    );
    for name in ["mixed", "mixed_reduced"] {
        let w = ratio(&designs[name], "sampled_worst", "heave_acc_wk_rms");
        assert!(
            w <= MIXED_WORST_COMFORT,
            "{speed} m/s: {name} worst sampled {w}"
        );
    }
    if keep {
        for name in ["complex", "mixed"] {
            let (full, reduced) = (&designs[name], &designs[format!("{name}_reduced")]);
            // The comfort and road-holding keys (the actuator forces are not kept).
            for key in &suspmu::io::ride::RIDE_KEYS[..6] {
                let (f, r) = (
                    ratio(full, "nominal_flexible", key),
                    ratio(reduced, "nominal_flexible", key),
                );
                assert!(r - f <= RIDE_KEEP, "{name}_reduced.{key}: {r} against {f}");
            }
        }
    }
    for name in ["complex", "complex_reduced", "mixed", "mixed_reduced"] {
        let d = &designs[name];
        let mut largest = f64::NEG_INFINITY;
        for case in ["nominal_flexible", "sampled_worst"] {
            for key in ["pitch_acc_rms", "sd_f_rms", "sd_r_rms", "dlc_f", "dlc_r"] {
                let v = ratio(d, case, key);
                assert!(v <= OTHER, "{speed} m/s: {name}.{case}.{key}: {v}");
                largest = largest.max(v);
            }
            largest = largest.max(ratio(d, case, "heave_acc_wk_rms"));
        }
        // The budget verdict of ride_summary.json: its largest ratio is the largest of
        // the six comfort and road-holding ratios, within the config's budget.
        let b = &d["budget"];
        assert_eq!(b["budget"].as_f64(), Some(1.1), "{name}: {b}");
        assert_eq!(
            b["largest"].as_f64(),
            Some(largest),
            "{speed} m/s: {name}: {b}"
        );
        assert_eq!(b["within"], true, "{speed} m/s: {name}: {b}");
        assert_eq!(d["sampled"]["stable"], d["sampled"]["count"], "{name}");
        assert_eq!(d["time"]["bump_stop_hits"], 0, "{speed} m/s: {name}");
        assert_eq!(
            d["time"]["saturated_fraction"].as_f64(),
            Some(0.0),
            "{speed} m/s: {name}"
        );
        assert_eq!(d["idle"], false, "{name}");
    }
}

/// Runs an independent NumPy check of the repository with `args`; it must succeed.
fn python_check(script: &str, args: &[&str]) {
    let out = std::process::Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join(script))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{script} {args:?}:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
