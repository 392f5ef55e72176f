//! `suspmu design` then `suspmu simulate --road C --speed 20` on the paper's example with
//! light overrides: the ride files follow the output contract (DESIGN.md §5), the spectral
//! metrics recomputed from `vehicle_flexible.json` and the controller files by independent
//! NumPy code (`tests/ride_check.py`) agree within 1 %, the time run's RMS within 5 % of
//! the spectral ones, and bad ride values are exit-2 errors naming the key.
//!
//! Without python3 or NumPy the recomputation prints `skipped: ...`, unless
//! `SUSPMU_REQUIRE_PYTHON=1` (set by `.ci/run`), where it fails.

use assert_cmd::Command;
use serde_json::Value;
use std::path::Path;

mod oracle;

/// Overrides that make the design light (as `tests/interrupt.rs`), one μ design.
const LIGHT: [&str; 5] = [
    "synthesis.max_iterations=2",
    "synthesis.omega_points=40",
    "output.omega_points=50",
    "reduction.methods=[\"balanced\"]",
    "synthesis.designs=[\"complex\"]",
];
/// Overrides that make the ride evaluation light: few sampled vehicles, a 60 s run.
const RIDE_LIGHT: [&str; 2] = ["simulation.samples=4", "ride.duration=60"];

const KEYS: [&str; 8] = [
    "heave_acc_wk_rms",
    "pitch_acc_rms",
    "sd_f_rms",
    "sd_r_rms",
    "dlc_f",
    "dlc_r",
    "force_f_rms",
    "force_r_rms",
];

fn suspmu(dir: &Path, sets: &[&str], args: &[&str]) -> assert_cmd::assert::Assert {
    let mut c = Command::cargo_bin("suspmu").unwrap();
    c.arg("--out").arg(dir).arg("--no-progress");
    for s in sets {
        c.args(["--set", s]);
    }
    c.args(args).assert()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn design_then_simulate_road_writes_the_ride_contract_and_agrees_with_numpy() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    suspmu(&dir, &LIGHT, &["design"]).success();
    // design exports the vehicle models in the system format.
    for file in ["vehicle_rigid.json", "vehicle_flexible.json"] {
        let v = read_json(&dir.join(file));
        assert_eq!(
            v["input_names"],
            serde_json::json!(["w_f", "w_r", "u_f", "u_r"])
        );
        let outs: Vec<&str> = v["output_names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap())
            .collect();
        assert_eq!(
            outs,
            [
                "heave_acc",
                "pitch_acc",
                "sd_f",
                "sd_r",
                "tyre_load_f",
                "tyre_load_r",
                "force_f",
                "force_r",
                "y_f",
                "y_r"
            ]
        );
        assert_eq!(v["n_meas"], 2);
        assert_eq!(v["n_ctrl"], 2);
        assert!(v["static_load_f"].as_f64().unwrap() > 0.0);
        assert!(v["static_load_r"].as_f64().unwrap() > 0.0);
    }
    let k = read_json(&dir.join("controller_complex.json"));
    assert_eq!(k["input_names"], serde_json::json!(["y_f", "y_r"]));

    let mut sets: Vec<&str> = LIGHT.to_vec();
    sets.extend(RIDE_LIGHT);
    let out = suspmu(&dir, &sets, &["simulate", "--road", "C", "--speed", "20"]).success();
    let stdout = String::from_utf8_lossy(&out.get_output().stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.get_output().stderr).into_owned();
    let console = format!("{stdout}{stderr}");
    assert!(console.contains("complex: comfort"), "{console}");
    assert!(console.contains("passes its PSD self-check"), "{console}");
    for f in [
        "ride_summary.json",
        "ride.csv",
        "plot_ride.svg",
        "plot_road.svg",
        "bump.csv",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let s = read_json(&dir.join("ride_summary.json"));
    let road = &s["road"];
    assert_eq!(road["class"], "C");
    assert_eq!(road["gd_n0"].as_f64().unwrap(), 256e-6);
    assert_eq!(road["n0"].as_f64().unwrap(), 0.1);
    assert_eq!(road["speed"].as_f64().unwrap(), 20.0);
    assert_eq!(road["band_cycles_per_m"], serde_json::json!([0.011, 2.83]));
    assert!((road["wheelbase_delay"].as_f64().unwrap() - 2.78 / 20.0).abs() < 1e-12);
    assert_eq!(road["self_check"]["passed"], true);
    let names = ["passive", "lqg", "complex", "complex_reduced"];
    for name in names {
        let d = &s["designs"][name];
        for case in ["nominal_flexible", "nominal_rigid"] {
            for k in KEYS {
                let v = d[case][k].as_f64().unwrap_or(-1.0);
                assert!(v.is_finite() && v >= 0.0, "{name}.{case}.{k}");
            }
        }
        assert_eq!(d["sampled"]["count"], 4 + 32);
        for case in ["median", "worst"] {
            for k in KEYS {
                assert!(
                    d["sampled"][case][k].is_number(),
                    "{name}.sampled.{case}.{k}"
                );
            }
        }
        for k in KEYS {
            assert!(d["ratio_to_passive"]["nominal_flexible"].get(k).is_some());
            assert!(d["ratio_to_passive"]["sampled_worst"].get(k).is_some());
        }
        assert!(d["idle"].is_boolean());
        // Time-domain RMS within 5 % of the exact spectral value.
        for k in KEYS {
            let (t, x) = (
                d["time"][k].as_f64().unwrap(),
                d["nominal_flexible"][k].as_f64().unwrap(),
            );
            if x > 0.0 {
                assert!(
                    (t / x - 1.0).abs() < 0.05,
                    "{name}.{k}: time {t} spectral {x}"
                );
            }
        }
        for k in [
            "heave_acc_wk_vdv",
            "sd_f_peak",
            "saturated_fraction",
            "bump_stop_hits",
        ] {
            assert!(d["time"][k].is_number(), "{name}.time.{k}");
        }
    }
    // ride.csv: the contract's columns, one row per design and case.
    let csv = std::fs::read_to_string(dir.join("ride.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..2], ["design", "case"]);
    assert_eq!(header[2..10], KEYS);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 5 * names.len());
    assert_eq!(rows[0][..2], ["passive", "nominal_flexible"]);
    assert_eq!(rows[4][..2], ["passive", "time"]);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    // The report has the ride section.
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("id=\"ride\""));
    assert!(html.contains("plot-ride"));

    if oracle::python_ready(&["numpy"]) {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ride_check.py");
        let out = std::process::Command::new("python3")
            .arg(&script)
            .arg(&dir)
            .arg("0.01")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "independent recomputation disagrees:\n{text}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(text.contains("0 mismatch(es)"), "{text}");
    }

    // The same files again, byte for byte.
    let first = std::fs::read(dir.join("ride_summary.json")).unwrap();
    suspmu(&dir, &sets, &["--quiet", "simulate", "--road", "C"]).success();
    assert_eq!(first, std::fs::read(dir.join("ride_summary.json")).unwrap());

    // Bad ride values are exit-2 errors naming the key or flag.
    for (extra, args, expect) in [
        (
            Some("ride.f_max=0"),
            vec!["simulate", "--road", "C"],
            "ride.f_max",
        ),
        (Some("ride.speed=-1"), vec!["simulate"], "ride.speed"),
        (None, vec!["simulate", "--road", "Q"], "--road"),
        (None, vec!["simulate", "--road=-1e-4"], "--road"),
        (
            None,
            vec!["simulate", "--road", "C", "--speed", "0"],
            "--speed",
        ),
    ] {
        let mut s2 = sets.clone();
        s2.extend(extra);
        let a = suspmu(&dir, &s2, &args).code(2);
        let err = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
        assert!(err.contains(expect), "{args:?}: {err}");
    }

    // design removes the stale ride outputs.
    suspmu(&dir, &LIGHT, &["--quiet", "design"]).success();
    assert!(!dir.join("ride_summary.json").exists());
    assert!(!dir.join("plot_ride.svg").exists());
}
