//! SVG plots and report.html: written by `design` and `simulate` unless `--no-plots`,
//! well-formed XML, holding the series and tables of the run's own files, the same bytes
//! for the same files, redrawn by `suspmu report`.

use assert_cmd::Command;
use std::path::Path;

/// A quick complex-only design (one D–K iteration on a coarse grid).
const CHEAP: [&str; 6] = [
    "synthesis.designs=[\"complex\"]",
    "synthesis.max_iterations=1",
    "synthesis.omega_points=20",
    "output.omega_points=30",
    "reduction.max_order=2",
    "simulation.samples=4",
];

fn suspmu(out: &Path) -> Command {
    let mut c = Command::cargo_bin("suspmu").unwrap();
    c.args(["--no-progress", "--out", out.to_str().unwrap()]);
    for s in CHEAP {
        c.args(["--set", s]);
    }
    c
}

fn parse(text: &str) -> roxmltree::Document<'_> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    roxmltree::Document::parse_with_options(text, opts)
        .unwrap_or_else(|e| panic!("not well-formed: {e}"))
}

/// `(series name, number of points)` of every polyline group of one panel.
fn panel_series(doc: &roxmltree::Document, panel: &str) -> Vec<(String, usize)> {
    let p = doc
        .descendants()
        .find(|n| n.attribute("data-panel") == Some(panel))
        .unwrap_or_else(|| panic!("no panel '{panel}'"));
    p.descendants()
        .filter_map(|n| n.attribute("data-series").map(|s| (s, n)))
        .map(|(s, n)| {
            let points: usize = n
                .descendants()
                .filter(|c| c.has_tag_name("polyline"))
                .map(|c| c.attribute("points").unwrap().split(' ').count())
                .sum();
            (s.to_string(), points)
        })
        .collect()
}

fn csv_rows(path: &Path) -> usize {
    std::fs::read_to_string(path).unwrap().lines().count() - 1
}

fn svg_files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".svg"))
        .collect();
    v.sort();
    v
}

#[test]
fn design_and_simulate_write_plots_and_a_self_contained_report() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    suspmu(&dir).arg("design").assert().success();
    assert_eq!(
        svg_files(&dir),
        [
            "plot_closedloop.svg",
            "plot_iterations.svg",
            "plot_mu.svg",
            "plot_openloop.svg",
            "plot_reduction.svg",
            "plot_weights.svg"
        ]
    );
    let rows = csv_rows(&dir.join("closedloop.csv"));
    let text = std::fs::read_to_string(dir.join("plot_closedloop.svg")).unwrap();
    let doc = parse(&text);
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    // Every design over the whole grid (30 points: no thinning, no gaps).
    assert_eq!(
        panel_series(&doc, "w_f → heave_acc"),
        ["passive", "lqg", "complex"].map(|d| (d.to_string(), rows))
    );
    let text = std::fs::read_to_string(dir.join("plot_mu.svg")).unwrap();
    let doc = parse(&text);
    let mu_rows = csv_rows(&dir.join("mu_complex.csv"));
    let series = panel_series(&doc, "complex: robust performance, complex structure");
    // ω = 0 cannot be drawn on a log axis: one point fewer than the table.
    assert_eq!(
        series,
        [
            ("complex upper bound".to_string(), mu_rows - 1),
            ("complex lower bound".to_string(), mu_rows - 1)
        ]
    );
    assert!(doc
        .descendants()
        .any(|n| n.attribute("data-reference") == Some("target 1")));
    let text = std::fs::read_to_string(dir.join("plot_iterations.svg")).unwrap();
    let doc = parse(&text);
    assert_eq!(
        panel_series(&doc, "peak μ per iteration"),
        [("complex".to_string(), 1)]
    );

    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    let doc = parse(&html);
    assert_eq!(doc.root_element().tag_name().name(), "html");
    assert_eq!(
        doc.descendants().filter(|n| n.has_tag_name("svg")).count(),
        6
    );
    assert!(!doc.descendants().any(|n| n.has_tag_name("script")
        || n.has_tag_name("img")
        || n.has_tag_name("link")
        || n.attribute("src").is_some()));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let iterations = summary["designs"]["complex"]["iterations"]
        .as_array()
        .unwrap()
        .len();
    let tables: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("table"))
        .collect();
    let iteration_table = tables
        .iter()
        .find(|t| {
            t.descendants()
                .any(|c| c.has_tag_name("th") && c.text() == Some("D-scale order"))
        })
        .expect("iteration table");
    let body_rows = iteration_table
        .descendants()
        .filter(|n| n.has_tag_name("tr"))
        .count()
        - 1;
    assert_eq!(body_rows, iterations);
    let peak = summary["designs"]["complex"]["mu_peak"].as_f64().unwrap();
    assert!(
        html.contains(&format!("{peak:.4}")),
        "peak {peak} not in the report"
    );
    assert!(html.contains("[synthesis]") && html.contains("max_iterations = 1"));

    // `report` redraws the same bytes; simulate adds the bump figure and its tables.
    let before: Vec<Vec<u8>> = ["report.html", "plot_mu.svg"]
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect();
    Command::cargo_bin("suspmu")
        .unwrap()
        .args(["--quiet", "report", dir.to_str().unwrap()])
        .assert()
        .success();
    for (f, b) in ["report.html", "plot_mu.svg"].iter().zip(&before) {
        assert!(&std::fs::read(dir.join(f)).unwrap() == b, "{f} changed");
    }
    suspmu(&dir)
        .args(["simulate", "--bump", "0.03"])
        .assert()
        .success();
    let text = std::fs::read_to_string(dir.join("plot_bump.svg")).unwrap();
    let doc = parse(&text);
    let names: Vec<String> = panel_series(&doc, "heave_acc")
        .into_iter()
        .map(|(n, k)| {
            assert!(k > 0);
            n
        })
        .collect();
    assert_eq!(names, ["passive", "lqg", "complex"]);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let doc = parse(&html);
    assert_eq!(
        doc.descendants().filter(|n| n.has_tag_name("svg")).count(),
        7
    );
    assert!(html.contains("Sampled vehicles"));

    // A new design replaces the controllers: the old simulation goes with them.
    suspmu(&dir)
        .args(["--set", "vehicle.m_s=600", "design"])
        .assert()
        .success();
    for f in suspmu::io::contract::OUTPUT_FILES {
        assert!(!dir.join(f).exists(), "stale {f} kept");
    }
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(!html.contains("Sampled vehicles"));
    assert!(html.contains("m_s = 600.0"));
}

#[test]
fn no_plots_writes_no_svg_and_no_report() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    suspmu(&dir)
        .args(["--no-plots", "design"])
        .assert()
        .success();
    assert!(dir.join("summary.json").is_file());
    assert!(svg_files(&dir).is_empty());
    assert!(!dir.join("report.html").exists());
}

#[test]
fn report_of_a_folder_without_outputs_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let a = Command::cargo_bin("suspmu")
        .unwrap()
        .args(["report", tmp.path().to_str().unwrap()])
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(
        stderr.contains("no design or simulation outputs"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
    std::fs::write(tmp.path().join("summary.json"), "{\"designs\": 3").unwrap();
    let a = Command::cargo_bin("suspmu")
        .unwrap()
        .args(["report", tmp.path().to_str().unwrap()])
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&a.get_output().stderr).into_owned();
    assert!(stderr.contains("summary.json"), "{stderr}");
    Command::cargo_bin("suspmu")
        .unwrap()
        .args([
            "--set",
            "vehicle.m_s=600",
            "report",
            tmp.path().to_str().unwrap(),
        ])
        .assert()
        .code(2);
}
