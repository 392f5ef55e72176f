//! `suspmu musyn` end to end: bad input is exit 2 naming the field with nothing written;
//! the command reproduces `design`'s complex iteration on the plant `design` exports; the
//! published benchmarks (tests/data/musyn, built by tests/oracles/musyn_benchmarks.py)
//! reach their numbers, re-verified from the exported controller and plant by SLICOT
//! AB13MD on a grid denser than the tool's (tests/oracles/musyn_check.py).
//!
//! The AB13MD re-verification needs python3 with NumPy and slycot; without them it prints
//! `skipped: …`, and fails instead when `SUSPMU_REQUIRE_ORACLES=1` (as in CI).

mod oracle;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn suspmu() -> Command {
    Command::new(env!("CARGO_BIN_EXE_suspmu"))
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/musyn")
        .join(name)
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("file")).expect("JSON")
}

/// Runs `suspmu --no-progress --no-plots --out DIR musyn ARGS`; returns (exit code, stderr).
fn musyn(dir: &Path, args: &[&str]) -> (i32, String) {
    let out = suspmu()
        .args(["--no-progress", "--out"])
        .arg(dir)
        .arg("musyn")
        .args(args)
        .output()
        .expect("run suspmu");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Writes `text` as a plant file in `dir`.
fn plant_file(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("plant.json");
    std::fs::write(&p, text).expect("write plant");
    p
}

/// A 1-state plant with one uncertainty channel, one performance channel, y and u.
const SMALL: &str = r#""a": [[-1]], "b": [[1, 1, 1]], "c": [[1], [1], [1]],
    "d": [[0, 0, 1], [0, 0, 1], [0, 1, 0]]"#;

#[test]
fn bad_input_is_exit_2_naming_the_field_with_nothing_written() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let cases: [(&str, &str); 5] = [
        (
            r#"{"kind":"complex","inputs":1,"outputs":1},{"kind":"full","inputs":2,"outputs":1}"#,
            "blocks",
        ),
        (
            r#"{"kind":"real","inputs":1,"outputs":2},{"kind":"full","inputs":1,"outputs":1}"#,
            "blocks",
        ),
        ("", "blocks"),
        ("NO_CTRL", "n_ctrl"),
        ("NO_MEAS", "n_meas"),
    ];
    for (i, (blocks, field)) in cases.iter().enumerate() {
        let text = match *blocks {
            "" => format!(r#"{{{SMALL}, "n_meas": 1, "n_ctrl": 1}}"#),
            "NO_CTRL" => format!(
                r#"{{{SMALL}, "n_meas": 1, "blocks": [{{"kind":"complex","inputs":1,"outputs":1}},{{"kind":"full","inputs":1,"outputs":1}}]}}"#
            ),
            "NO_MEAS" => format!(
                r#"{{{SMALL}, "n_ctrl": 1, "blocks": [{{"kind":"complex","inputs":1,"outputs":1}},{{"kind":"full","inputs":1,"outputs":1}}]}}"#
            ),
            b => format!(r#"{{{SMALL}, "n_meas": 1, "n_ctrl": 1, "blocks": [{b}]}}"#),
        };
        let plant = plant_file(tmp.path(), &text);
        let out = tmp.path().join(format!("out{i}"));
        let (code, err) = musyn(&out, &[plant.to_str().expect("path")]);
        assert_eq!(code, 2, "case {i}: {err}");
        assert!(err.contains(field), "case {i} should name '{field}': {err}");
        assert!(!out.exists(), "case {i}: nothing may be written");
    }
    let plant = plant_file(
        tmp.path(),
        &format!(r#"{{{SMALL}, "n_meas": 1, "n_ctrl": 1}}"#),
    );
    for (args, what) in [
        (vec!["--points", "1"], "--points"),
        (vec!["--mu-target", "-1"], "--mu-target"),
        (vec!["--reduce", "two"], "--reduce"),
        (vec!["--fit-level", "2"], "--fit-level"),
        (vec!["--omega-min", "10", "--omega-max", "1"], "--omega-min"),
    ] {
        let out = tmp.path().join("opts");
        let mut a = vec![plant.to_str().expect("path")];
        a.extend(args.iter().copied());
        a.extend([
            "--blocks",
            r#"[{"kind":"complex","inputs":1,"outputs":1},{"kind":"full","inputs":1,"outputs":1}]"#,
        ]);
        let (code, err) = musyn(&out, &a);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(what), "{args:?} should name {what}: {err}");
        assert!(!out.exists(), "{args:?}: nothing may be written");
    }
}

/// `musyn` on the plant `design --method METHOD` exports, on the design's grid,
/// reproduces the design: the same iteration table (`iterations.csv`, byte for byte), peak
/// μ and status — one iteration, with the floor stop of both.
fn musyn_reproduces_design(method: &str) {
    let tmp = tempfile::tempdir().expect("tempdir");
    let design = tmp.path().join("design");
    let out = suspmu()
        .args(["--no-progress", "--no-plots", "--out"])
        .arg(&design)
        .args(["design", "--method", method])
        .output()
        .expect("run design");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = tmp.path().join("musyn");
    let plant = design.join(format!("plant_{method}.json"));
    let (code, err) = musyn(
        &m,
        &[
            plant.to_str().expect("path"),
            "--method",
            method,
            "--omega-min",
            "0.1",
            "--omega-max",
            "10000",
            "--points",
            "120",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let d = json(&design.join("summary.json"));
    let s = json(&m.join("summary.json"));
    let (dd, sd) = (&d["designs"][method], &s["designs"][method]);
    let peak = |v: &Value| v["mu_peak"].as_f64().expect("mu_peak");
    assert!(
        (peak(sd) - peak(dd)).abs() <= 0.005 * peak(dd),
        "musyn {} vs design {}",
        peak(sd),
        peak(dd)
    );
    assert_eq!(sd["status"], dd["status"]);
    let table = |p: PathBuf| std::fs::read(p).expect("iterations table");
    assert!(
        table(m.join("iterations.csv")) == table(design.join(format!("iterations_{method}.csv"))),
        "{method}: the iteration tables differ"
    );
    for f in ["controller.json", "iterations.csv", "mu.csv"] {
        assert!(m.join(f).is_file(), "{f} written");
    }
}

#[test]
fn musyn_reproduces_the_complex_design_on_its_exported_plant() {
    musyn_reproduces_design("complex");
}

#[test]
fn musyn_reproduces_the_mixed_design_on_its_exported_plant() {
    musyn_reproduces_design("mixed");
}

/// A `musyn --method complex` run on the stored plant `name`: its folder (kept alive by the
/// returned tempdir), the plant's path, the summary's complex design and its certified
/// peak μ with the checked lower bound (`certified` and lower ≤ upper asserted).
fn complex_design(name: &str) -> (tempfile::TempDir, PathBuf, PathBuf, Value, f64, f64) {
    let tmp = tempfile::tempdir().expect("tempdir");
    let m = tmp.path().join("c");
    let plant = data(name);
    let (code, err) = musyn(&m, &[plant.to_str().expect("path"), "--method", "complex"]);
    assert_eq!(code, 0, "{err}");
    let c = json(&m.join("summary.json"))["designs"]["complex"].clone();
    let mu = c["mu_peak"].as_f64().expect("mu_peak");
    let lower = c["mu_lower_peak"].as_f64().expect("lower");
    assert!(c["certified"].as_bool().expect("certified"));
    assert!(lower <= mu * (1.0 + 1e-9), "lower {lower} <= upper {mu}");
    (tmp, m, plant, c, mu, lower)
}

/// Spring-mass-damper (MathWorks' mixed-μ example): the complex design (k1 complex) does
/// not reach robust performance, and AB13MD confirms its μ from the exported files.
#[test]
fn spring_mass_damper_complex_design_fails_robust_performance() {
    let (_tmp, m, plant, _, mu, lower) = complex_design("spring_mass_damper.json");
    assert!(
        lower > 1.0,
        "complex design: checked lower bound {lower} > 1"
    );
    if oracle::ready() {
        let (stable, ab) = oracle::ab13md_peak(&plant, &m.join("controller.json"), true);
        assert!(stable, "closed loop stable");
        assert!(
            ab >= lower * (1.0 - 1e-6) && ab <= mu * 1.01,
            "AB13MD {ab} within [lower {lower}, 1.01 upper {mu}]"
        );
    }
}

/// Skogestad & Postlethwaite §8.12.4 (distillation column, input uncertainty): the first
/// D–K iteration (the H∞ controller on the unscaled plant) has peak μ 1.1818 in the
/// book's Table 8.2; ours is the same within 0.2 % (the grids differ).
#[test]
fn distillation_first_iteration_matches_the_book() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let m = tmp.path().join("d");
    let plant = data("distillation.json");
    let (code, err) = musyn(
        &m,
        &[
            plant.to_str().expect("path"),
            "--method",
            "complex",
            "--max-iterations",
            "1",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let s = json(&m.join("summary.json"));
    let rows = s["designs"]["complex"]["iterations"]
        .as_array()
        .expect("iterations");
    let mu1 = rows[0]["mu_peak"].as_f64().expect("mu");
    assert!((mu1 - 1.1818).abs() <= 0.002 * 1.1818, "iteration 1: {mu1}");
    assert_eq!(
        rows[0]["controller_order"], 6,
        "the plant's order, as the book"
    );
}

/// The distillation column with the default settings: the D–K stalls near 1.06 and the
/// controller polish (the controller and frequency-wise D-scales optimised together)
/// certifies peak μ ≤ 0.98, the issue's goal: below every published D–K run (book
/// 1.019, dkpy 1.0144, MATLAB 0.9975) and within 1 % of the μ-optimal 0.974. AB13MD
/// confirms it from the exported files on its own 2002-point grid.
#[test]
fn distillation_polished_design_beats_the_published_runs() {
    let (_tmp, m, plant, c, mu, _) = complex_design("distillation.json");
    assert!(mu <= 0.98, "certified peak mu {mu} <= 0.98");
    let rows = c["iterations"].as_array().expect("iterations");
    let last = rows.last().expect("rows");
    assert!(
        last["note"]
            .as_str()
            .expect("note")
            .starts_with("controller polish of iteration"),
        "the polish is the last row: {last}"
    );
    let before = rows[..rows.len() - 1]
        .iter()
        .map(|r| r["mu_peak"].as_f64().expect("mu"))
        .fold(f64::INFINITY, f64::min);
    assert!(before > 1.0, "the D-K alone stalls above 1 ({before})");
    if oracle::ready() {
        let (stable, ab) = oracle::ab13md_peak(&plant, &m.join("controller.json"), false);
        assert!(stable, "closed loop stable");
        assert!(ab <= 0.98 && ab <= mu * 1.001, "AB13MD peak {ab}");
    }
}

/// With the data-level fits the D–K stalls at 1.004 after 14 iterations and the polish
/// certifies 0.9671 (README's benchmark table); AB13MD confirms it. About 20 s on two
/// cores: run with `--ignored`.
#[test]
#[ignore]
fn distillation_design_beats_the_published_dk_runs() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let m = tmp.path().join("d");
    let plant = data("distillation.json");
    let (code, err) = musyn(
        &m,
        &[
            plant.to_str().expect("path"),
            "--method",
            "complex",
            "--fit-level",
            "0",
            "--fit-tolerance",
            "0.005",
            "--refit-rounds",
            "8",
            "--stall-tolerance",
            "0.0005",
            "--max-iterations",
            "40",
            "--mu-target",
            "0.975",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let s = json(&m.join("summary.json"));
    let c = &s["designs"]["complex"];
    let mu = c["mu_peak"].as_f64().expect("mu_peak");
    assert!(c["certified"].as_bool().expect("certified"));
    assert!(
        mu <= 0.975,
        "certified peak mu {mu} at most Lundström's 0.974 + 0.1 %"
    );
    if oracle::ready() {
        let (stable, ab) = oracle::ab13md_peak(&plant, &m.join("controller.json"), false);
        assert!(stable, "closed loop stable");
        assert!(ab <= 0.975, "AB13MD peak {ab}");
    }
}

/// MathWorks' active-suspension quarter car: `hinfsyn` γ for β = 0.01, 0.5, 0.99 rounds to
/// the published 0.94, 0.67, 0.89 (two digits is all the example prints).
#[test]
fn quarter_car_hinfsyn_gammas_match_the_published_values() {
    for (file, published) in [
        ("quarter_car_beta_001.json", 0.94),
        ("quarter_car_beta_050.json", 0.67),
        ("quarter_car_beta_099.json", 0.89),
    ] {
        let out = suspmu()
            .arg("hinfsyn")
            .arg(data(file))
            .output()
            .expect("run hinfsyn");
        assert!(out.status.success(), "{file}");
        let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
        let gamma = v["gamma"].as_f64().expect("gamma");
        let norm = v["closed_loop_hinf_norm"].as_f64().expect("norm");
        assert!(
            (gamma * 100.0).round() / 100.0 == published,
            "{file}: gamma {gamma} rounds to {published}"
        );
        assert!(norm >= v["gamma_low"].as_f64().expect("low"), "{file}");
    }
}

/// The quarter car with the uncertain actuator: the μ design beats the published tuned
/// 3-state controller (0.92), certified, its order-search controller keeps robust
/// performance within the search's tolerance, and AB13MD confirms both from the files.
#[test]
fn quarter_car_musyn_beats_the_published_robust_performance() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let m = tmp.path().join("q");
    let plant = data("quarter_car_uncertain.json");
    let (code, err) = musyn(
        &m,
        &[
            plant.to_str().expect("path"),
            "--fit-level",
            "0",
            "--mu-target",
            "0.85",
            "--max-iterations",
            "15",
            "--reduce",
            "auto",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let s = json(&m.join("summary.json"));
    let c = &s["designs"]["mixed"];
    let mu = c["mu_peak"].as_f64().expect("mu_peak");
    assert!(c["certified"].as_bool().expect("certified"));
    assert!(mu < 0.92, "certified mu {mu} below the published 0.92");
    let reduced = c["reduced"]["mu_peak"].as_f64().expect("reduced mu");
    assert!(reduced < 0.92, "reduced controller mu {reduced}");
    assert!(m.join("reduction.csv").is_file());
    if oracle::ready() {
        for (k, claimed) in [
            ("controller.json", mu),
            ("controller_reduced.json", reduced),
        ] {
            let (stable, ab) = oracle::ab13md_peak(&plant, &m.join(k), false);
            assert!(stable, "{k}: closed loop stable");
            assert!(
                ab <= claimed * (1.0 + 1e-3) && ab < 0.92,
                "{k}: AB13MD {ab} vs claimed {claimed}"
            );
        }
    }
}

/// `fit bound A for peak mu B` of an iteration row's note.
fn fit_bound(note: &str) -> Option<(f64, f64)> {
    let rest = &note[note.find("fit bound ")? + "fit bound ".len()..];
    let mut words = rest.split_whitespace();
    let a = words.next()?.parse().ok()?;
    let b = words.nth(3)?.parse().ok()?;
    Some((a, b))
}

/// Spring–mass–damper, both methods: every iteration's fitted scalings give the current
/// controller a bound between the peak μ they were fitted to (no rational scaling beats the
/// frequency-wise optimum) and twice it, no iteration is more than 5 % above the best
/// before it unless its note says the K-step was retried, the complex design, whose
/// fits are polished against their bound, ends below the 1.2049 it reached with the
/// separate fits alone, and the mixed design, restarted from the complex D–K when its
/// D,G–K stalls above the target, ends at or below the complex design's μ (it ended at
/// 1.2979 without the restart) and, after the controller polish, below one (published:
/// μ_m < 1).
#[test]
fn spring_mass_damper_fits_stay_within_twice_their_mu() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let plant = data("spring_mass_damper.json");
    let mut complex_mu = f64::INFINITY;
    for method in ["complex", "mixed"] {
        let m = tmp.path().join(method);
        let (code, err) = musyn(&m, &[plant.to_str().expect("path"), "--method", method]);
        assert_eq!(code, 0, "{err}");
        let s = json(&m.join("summary.json"));
        let d = &s["designs"][method];
        let rows = d["iterations"].as_array().expect("iterations");
        let mut best = f64::INFINITY;
        for r in rows {
            let mu = r["mu_peak"].as_f64().expect("mu");
            let note = r["note"].as_str().expect("note");
            if let Some((bound, fitted)) = fit_bound(note) {
                assert!(
                    bound >= fitted * (1.0 - 1e-3) && bound <= 2.0 * fitted,
                    "{method}: fit bound {bound} for peak mu {fitted}: {note}"
                );
            } else {
                assert!(
                    r["iteration"] == 1
                        || note.starts_with("restart from the complex D-K")
                        || note.starts_with("controller polish of iteration"),
                    "{method}: a later row states its fit, its restart or its polish: {r}"
                );
            }
            assert!(
                mu <= 1.05 * best || note.contains("retried"),
                "{method}: {mu} against the best {best}: {note}"
            );
            best = best.min(mu);
        }
        worst_case_gain_is_bracketed(&plant, &m, &d["worst_case_gain"]);
        let mu = d["mu_peak"].as_f64().expect("mu_peak");
        if method == "complex" {
            assert!(mu < 1.15, "polished complex design: {mu}");
            complex_mu = mu;
        } else {
            // The restart from the complex D-K: the mixed design is never worse than the
            // complex design of the same plant (its mixed mu is at most its complex mu).
            assert!(
                mu <= complex_mu * (1.0 + 1e-3),
                "mixed {mu} against complex {complex_mu}"
            );
            // The published verdict: the mixed design has robust performance (the
            // controller polish at the level of its peak brings it below one), certified,
            // and AB13MD's mixed bound from the exported files agrees.
            assert!(mu < 1.0, "mixed design {mu} < 1");
            assert!(d["certified"].as_bool().expect("certified"));
            assert_eq!(d["robust_performance"], true);
            if oracle::ready() {
                let (stable, ab) = oracle::ab13md_peak(&plant, &m.join("controller.json"), false);
                assert!(stable, "closed loop stable");
                assert!(ab < 1.0 && ab <= mu * 1.001, "AB13MD mixed peak {ab}");
            }
        }
    }
}

/// A design's `worst_case_gain` (over the plant's own structure, k₁ real): lower ≤ upper,
/// the nominal gain below both, and, from the exported files, no admissible uncertainty
/// on the oracle's denser grids (plus the reported frequencies) reaches above the upper
/// bound, and the lower bound is below AB13MD's skewed-μ upper bound at its frequency
/// and on the whole grid.
fn worst_case_gain_is_bracketed(plant: &Path, dir: &Path, w: &Value) {
    let num = |k: &str| {
        w[k].as_f64()
            .unwrap_or_else(|| panic!("worst_case_gain.{k}: {w}"))
    };
    let (lower, upper, nominal) = (num("lower"), num("upper"), num("nominal"));
    assert!(nominal <= lower && lower <= upper, "{w}");
    if !oracle::ready() {
        return;
    }
    let at = [num("upper_omega"), num("lower_omega")];
    let o = oracle::wcgain_check(plant, &dir.join("controller.json"), &at);
    let grid_lower = o["grid_lower"].as_f64().expect("grid_lower");
    assert!(
        grid_lower <= upper * (1.0 + 1e-6),
        "an admissible uncertainty reaches {grid_lower} above the upper bound {upper}: {o}"
    );
    let ab_at = o["at"][1]["ab13md"]
        .as_f64()
        .expect("ab13md at the lower bound");
    let ab = o["ab13md_upper"].as_f64().expect("ab13md_upper");
    assert!(
        lower <= ab_at * (1.0 + 1e-6) && lower <= ab * (1.0 + 1e-6),
        "lower bound {lower} above AB13MD's upper bounds {ab_at} (at its frequency), {ab}: {o}"
    );
}

/// `--initial-controller`: iteration 1 analyses the given controller, so a mixed run
/// started from the complex design's controller begins at that controller's mixed μ, at
/// most its complex μ; a controller of the wrong size is bad input (exit 2, nothing
/// written).
#[test]
fn initial_controller_starts_the_iteration() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let plant = data("spring_mass_damper.json");
    let c = tmp.path().join("c");
    let (code, err) = musyn(
        &c,
        &[
            plant.to_str().expect("path"),
            "--method",
            "complex",
            "--max-iterations",
            "3",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let complex = json(&c.join("summary.json"))["designs"]["complex"]["mu_peak"]
        .as_f64()
        .expect("mu");
    let k = c.join("controller.json");
    let m = tmp.path().join("m");
    let (code, err) = musyn(
        &m,
        &[
            plant.to_str().expect("path"),
            "--initial-controller",
            k.to_str().expect("path"),
            "--max-iterations",
            "1",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let rows = json(&m.join("summary.json"))["designs"]["mixed"]["iterations"].clone();
    let first = &rows[0];
    assert!(first["note"].as_str().expect("note").contains("warm start"));
    let mu = first["mu_peak"].as_f64().expect("mu");
    assert!(
        mu <= complex * (1.0 + 1e-6),
        "mixed {mu} vs complex {complex}"
    );
    let wrong = tmp.path().join("k2.json");
    std::fs::write(
        &wrong,
        r#"{"a": [[-1]], "b": [[1, 1]], "c": [[1]], "d": [[0, 0]]}"#,
    )
    .expect("write");
    let bad = tmp.path().join("bad");
    let (code, err) = musyn(
        &bad,
        &[
            plant.to_str().expect("path"),
            "--initial-controller",
            wrong.to_str().expect("path"),
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--initial-controller"), "{err}");
    assert!(!bad.exists(), "nothing written");
}
