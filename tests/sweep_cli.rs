//! `suspmu sweep` and `design --json` end to end on cheap settings (one complex D–K
//! iteration on a coarse grid): the points of a grid and of a zip carry the right values
//! (read back from `sweep.csv` and, independently, from each point's `manifest.toml`),
//! a failing point does not stop the sweep, `--emit-jobs` lines run as written, malformed
//! `--vary` specs write nothing, and a shell loop over `design --json` prints parseable JSON
//! equal to each run's summary.json, logs on stderr only.
use assert_cmd::Command;
use std::path::Path;

/// Cheap design settings shared by every test.
const CHEAP: [&str; 5] = [
    "synthesis.designs=[\"complex\"]",
    "synthesis.max_iterations=1",
    "synthesis.omega_points=20",
    "output.omega_points=10",
    "reduction.max_order=2",
];

fn suspmu(out: &Path) -> Command {
    let mut c = Command::cargo_bin("suspmu").unwrap();
    c.args(["--no-progress", "--out", out.to_str().unwrap()]);
    for s in CHEAP {
        c.args(["--set", s]);
    }
    c
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// The value of `section.key` in a point's manifest (the resolved config it ran).
fn manifest_value(dir: &Path, section: &str, key: &str) -> toml::Value {
    let t: toml::Table =
        toml::from_str(&std::fs::read_to_string(dir.join("manifest.toml")).unwrap()).unwrap();
    t[section][key].clone()
}

fn as_f64(v: &toml::Value) -> f64 {
    v.as_float()
        .or(v.as_integer().map(|i| i as f64))
        .unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn grid_of_two_keys_gives_four_points_with_a_failing_one_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sw");
    // vehicle.m_s = -580 is invalid: that point is recorded and the sweep goes on.
    let a = suspmu(&out)
        .args([
            "sweep",
            "--vary",
            "uncertainty.d_ms=0.1:0.3:2",
            "--vary",
            "vehicle.m_s=580.0,-580.0",
            "-j",
            "2",
        ])
        .assert()
        .code(3);
    let stderr = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(stderr.contains("2 of 4 sweep points failed"), "{stderr}");
    let (h, rows) = read_csv(&out.join("sweep.csv"));
    assert_eq!(h[0], "point");
    assert_eq!(&h[1..3], ["uncertainty.d_ms", "vehicle.m_s"]);
    assert_eq!(rows.len(), 4);
    let want = [
        ("0.1", "580.0", "ok"),
        ("0.1", "-580.0", "invalid"),
        ("0.3", "580.0", "ok"),
        ("0.3", "-580.0", "invalid"),
    ];
    let (st, err, mu, order) = (
        col(&h, "status"),
        col(&h, "error"),
        col(&h, "complex_mu_peak"),
        col(&h, "complex_controller_order"),
    );
    for (i, (row, (d_ms, m_s, status))) in rows.iter().zip(want).enumerate() {
        assert_eq!(row[0], format!("point_{:04}", i + 1));
        assert_eq!((row[1].as_str(), row[2].as_str()), (d_ms, m_s));
        assert_eq!(row[st], status, "{row:?}");
        let dir = out.join(&row[0]);
        if status == "ok" {
            assert!(row[err].is_empty());
            // The values reached the design: its manifest holds them.
            assert_eq!(
                as_f64(&manifest_value(&dir, "uncertainty", "d_ms")),
                d_ms.parse::<f64>().unwrap()
            );
            assert_eq!(
                as_f64(&manifest_value(&dir, "vehicle", "m_s")),
                m_s.parse::<f64>().unwrap()
            );
            // The figures are those of the point's own summary.json.
            let s: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                    .unwrap();
            let c = &s["designs"]["complex"];
            assert_eq!(
                row[mu].parse::<f64>().unwrap(),
                c["mu_peak"].as_f64().unwrap()
            );
            assert_eq!(
                row[order].parse::<u64>().unwrap(),
                c["controller_order"].as_u64().unwrap()
            );
            assert!(row[col(&h, "wall_time_s")].parse::<f64>().unwrap() > 0.0);
        } else {
            assert!(row[err].contains("vehicle.m_s"), "{}", row[err]);
            assert!(row[mu].is_empty());
        }
    }
    // plot_sweep.svg: peak μ against the first key, one line per value of the second;
    // the failed points are gaps.
    let svg = std::fs::read_to_string(out.join("plot_sweep.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let panel = doc
        .descendants()
        .find(|n| n.attribute("data-panel") == Some("complex: peak μ"))
        .expect("complex panel");
    let drawn = |name: &str| -> usize {
        panel
            .descendants()
            .filter(|n| n.attribute("data-series") == Some(name))
            .flat_map(|g| g.descendants().filter(|c| c.has_tag_name("circle")))
            .count()
    };
    assert_eq!(drawn("vehicle.m_s=580.0"), 2);
    assert_eq!(drawn("vehicle.m_s=-580.0"), 0);
}

#[test]
fn zip_runs_the_values_in_lockstep() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("z");
    suspmu(&out)
        .args([
            "sweep",
            "--zip",
            "--vary",
            "vehicle.m_s=560:600:2",
            "--vary",
            "vehicle.i_theta=1000.0,1200.0",
            "-j",
            "2",
        ])
        .assert()
        .success();
    let (h, rows) = read_csv(&out.join("sweep.csv"));
    assert_eq!(rows.len(), 2);
    let st = col(&h, "status");
    for (row, (m_s, i_theta)) in rows.iter().zip([(560.0, 1000.0), (600.0, 1200.0)]) {
        assert_eq!(row[st], "ok");
        let dir = out.join(&row[0]);
        assert_eq!(row[1].parse::<f64>().unwrap(), m_s);
        assert_eq!(row[2].parse::<f64>().unwrap(), i_theta);
        assert_eq!(as_f64(&manifest_value(&dir, "vehicle", "m_s")), m_s);
        assert_eq!(as_f64(&manifest_value(&dir, "vehicle", "i_theta")), i_theta);
    }
}

#[test]
fn emitted_job_lines_run_as_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("jobs_out");
    let jobs = tmp.path().join("jobs.txt");
    suspmu(&out)
        .args([
            "sweep",
            "--vary",
            "uncertainty.d_ktf=0.2,0.3",
            "--vary",
            "weights.accel_unit=g,si",
            "--emit-jobs",
            jobs.to_str().unwrap(),
        ])
        .assert()
        .success();
    assert!(!out.exists(), "--emit-jobs must not run the points");
    let text = std::fs::read_to_string(&jobs).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4);
    for l in &lines {
        assert!(l.contains(" design "), "{l}");
        assert!(l.contains("'synthesis.designs=[\"complex\"]'"), "{l}");
    }
    // Line 4 is d_ktf = 0.3, accel_unit = "si"; run it through sh exactly as written.
    let status = std::process::Command::new("sh")
        .arg("-c")
        .arg(lines[3])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let dir = out.join("point_0004");
    assert!(dir.join("summary.json").is_file());
    assert_eq!(as_f64(&manifest_value(&dir, "uncertainty", "d_ktf")), 0.3);
    assert_eq!(
        manifest_value(&dir, "weights", "accel_unit").as_str(),
        Some("si")
    );
    // --collect builds sweep.csv from the point folders: one run, three missing.
    suspmu(&out)
        .args([
            "sweep",
            "--vary",
            "uncertainty.d_ktf=0.2,0.3",
            "--vary",
            "weights.accel_unit=g,si",
            "--collect",
        ])
        .assert()
        .code(3);
    let (h, rows) = read_csv(&out.join("sweep.csv"));
    let st = col(&h, "status");
    let got: Vec<&str> = rows.iter().map(|r| r[st].as_str()).collect();
    assert_eq!(got, ["missing", "missing", "missing", "ok"]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        rows[3][col(&h, "complex_mu_peak")].parse::<f64>().unwrap(),
        s["designs"]["complex"]["mu_peak"].as_f64().unwrap()
    );
    assert_eq!(rows[3][1..3], ["0.3", "si"]);
}

#[test]
fn malformed_vary_specs_exit_2_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("bad");
    let jobs = tmp.path().join("jobs.txt");
    let cases: [(&[&str], &str); 7] = [
        (
            &["--vary", "synthesis.max_iterations=1:4:3"],
            "is a whole number, found the value 2.5",
        ),
        (&["--vary", "vehicle.mass=1,2"], "no key 'vehicle.mass'"),
        (&["--vary", "vehicle.m_s=500:600:0"], "count must be >= 1"),
        (
            &["--vary", "vehicle.m_s=500:x:3"],
            "stop must be a finite number",
        ),
        (&["--vary", "vehicle.m_s=500:600"], "start:stop:count"),
        (
            &[
                "--zip",
                "--vary",
                "vehicle.m_s=1,2",
                "--vary",
                "vehicle.l_f=1,2,3",
            ],
            "same number of values",
        ),
        (
            &["--vary", "vehicle.m_s=1,2", "--vary", "vehicle.m_s=3"],
            "varied twice",
        ),
    ];
    for (args, msg) in cases {
        let a = suspmu(&out)
            .arg("sweep")
            .args(args)
            .args(["--emit-jobs", jobs.to_str().unwrap()])
            .assert()
            .code(2);
        let stderr = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
        assert!(stderr.contains(msg), "{args:?}: {stderr}");
        assert!(!out.exists() && !jobs.exists(), "{args:?} wrote output");
    }
}

/// The README's shell loop: `design --json` per value, stdout to a JSON file per run, logs
/// to stderr. Each printed JSON equals that run's summary.json and holds its value's
/// result; the logs never reach stdout.
#[test]
fn shell_loop_over_design_json() {
    let tmp = tempfile::tempdir().unwrap();
    let exe = assert_cmd::cargo::cargo_bin("suspmu");
    let sets: Vec<String> = CHEAP
        .iter()
        .map(|s| format!("--set {}", suspmu::app::sweep::shell_quote(s)))
        .collect();
    let script = format!(
        r#"for m in 560.0 600.0; do
  "$SUSPMU" --no-progress --out "$OUT/m_$m" {} --set vehicle.m_s=$m design --json > "$OUT/m_$m.json" 2> "$OUT/m_$m.log" || exit 1
done"#,
        sets.join(" ")
    );
    let status = std::process::Command::new("sh")
        .arg("-c")
        .arg(&script)
        .env("SUSPMU", &exe)
        .env("OUT", tmp.path())
        .status()
        .unwrap();
    assert!(status.success());
    let mut peaks = Vec::new();
    for m in ["560.0", "600.0"] {
        let stdout = std::fs::read_to_string(tmp.path().join(format!("m_{m}.json"))).unwrap();
        let printed: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        let dir = tmp.path().join(format!("m_{m}"));
        let file: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(printed, file);
        assert_eq!(
            as_f64(&manifest_value(&dir, "vehicle", "m_s")),
            m.parse::<f64>().unwrap()
        );
        let log = std::fs::read_to_string(tmp.path().join(format!("m_{m}.log"))).unwrap();
        assert!(log.contains("D-K iteration"), "{log}");
        assert!(!stdout.contains("D-K iteration"));
        peaks.push(printed["designs"]["complex"]["mu_peak"].as_f64().unwrap());
    }
    assert!(peaks.iter().all(|&p| p > 0.0 && p.is_finite()));
    assert_ne!(peaks[0], peaks[1], "the sprung mass must change the design");
}
