//! The standalone kernels through the command line: every SLICOT reference case
//! (tests/data/{hinf,mu,reduce}, provenance in tests/data/REFERENCE_PROVENANCE.md) run by
//! `suspmu hinfsyn`, `suspmu mu` and `suspmu reduce`, with the printed results re-checked
//! independently (closed-loop norms recomputed from the written controller, μ
//! certificates and destabilising Δ re-verified from the printed matrices, reduction
//! errors recomputed from the written model); the malformed-input corpus in
//! tests/data/kernels (exit code 2 and the message in NAME.expect); kernel failures
//! (exit code 3) and wild inputs that must never print a non-finite number or panic.

use assert_cmd::Command;
use num_complex::Complex64;
use serde_json::Value;
use std::path::{Path, PathBuf};
use suspmu::analysis::mu::{MuCertificate, DEFAULT_CERTIFICATE_FACTOR};
use suspmu::io::system_json::read_system;
use suspmu::io::SystemJson;
use suspmu::lti::norm::hinf_norm;
use suspmu::lti::{CMatrix, StateSpace};

fn data(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    v.sort();
    v
}

fn json_file(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Runs `suspmu ARGS` and returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::cargo_bin("suspmu")
        .unwrap()
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr,
    )
}

fn ok_json(args: &[&str]) -> Value {
    let (code, stdout, stderr) = run(args);
    assert_eq!(code, 0, "{args:?}: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{args:?}: {e}\n{stdout}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn complex(v: &Value) -> CMatrix {
    let rows = |k: &str| -> Vec<Vec<f64>> { serde_json::from_value(v[k].clone()).unwrap() };
    let (re, im) = (rows("re"), rows("im"));
    let (p, q) = (re.len(), re.first().map_or(0, Vec::len));
    CMatrix::from_fn(p, q, |i, j| Complex64::new(re[i][j], im[i][j]))
}

fn system(v: &Value) -> StateSpace {
    let j: SystemJson = serde_json::from_value(v.clone()).unwrap();
    j.to_system("printed").unwrap()
}

#[test]
fn hinfsyn_reference_plants() {
    let dir = tempfile::tempdir().unwrap();
    let plants = data("tests/data/hinf");
    assert!(plants.len() >= 5);
    for path in plants {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let reference = &json_file(&path)["reference"];
        // A file holding only SLICOT's certified upper bound (SB10AD fails below it) is
        // checked against that bound, the others against the certified optimum.
        let (gamma_opt, upper_only) = match reference["gamma_opt"].as_f64() {
            Some(g) => (g, false),
            None => (f(&reference["gamma_certified_upper"]), true),
        };
        let k_path = dir.path().join(format!("{name}_k.json"));
        let r = ok_json(&[
            "hinfsyn",
            path.to_str().unwrap(),
            "--out",
            k_path.to_str().unwrap(),
            "--quiet",
        ]);
        if upper_only {
            assert!(
                r["status"] == "converged" || r["status"] == "inconclusive",
                "{name}: {}",
                r["status"]
            );
        } else {
            assert_eq!(r["status"], "converged", "{name}");
        }
        let (gamma, gamma_low, gamma_k) = (
            f(&r["gamma"]),
            f(&r["gamma_low"]),
            f(&r["gamma_controller"]),
        );
        let rel = (gamma - gamma_opt).abs() / gamma_opt;
        assert!(
            upper_only || rel <= 1e-4,
            "{name}: gamma {gamma} vs SB10AD {gamma_opt}"
        );
        assert!(
            gamma_low <= gamma_opt * (1.0 + 1e-6) && gamma_low <= gamma,
            "{name}"
        );
        assert!(gamma_k >= gamma, "{name}");
        // The default back-off contract: built at (1 + F) gamma, so the closed-loop norm is
        // at most (1 + F)(1 + tol) times SLICOT's certified optimum. A conditioning trap
        // (only an upper bound known) may need a larger F: its controller at the default
        // fails the closed-loop check, and the enlarged F is reported.
        let backoff = f(&r["backoff"]);
        if upper_only {
            assert!(backoff >= suspmu::synth::hinf::HINF_BACKOFF, "{name}");
        } else {
            assert_eq!(backoff, suspmu::synth::hinf::HINF_BACKOFF, "{name}");
        }
        assert_eq!(gamma_k, gamma * (1.0 + backoff), "{name}");
        let norm = f(&r["closed_loop_hinf_norm"]);
        // With hidden modes removed, their residual gain is allowed on top.
        let allowance = f(&r["hidden_response_error"]);
        assert!(
            norm <= gamma_k * (1.0 + 1e-6) + allowance,
            "{name}: {norm} > {gamma_k} + {allowance}"
        );
        // A proven upper bound on the closed-loop norm: above the value and SLICOT's
        // optimum, within the verification level.
        if let Some(upper) = r["closed_loop_hinf_norm_upper"].as_f64() {
            assert!(norm <= upper, "{name}: {norm} > proven {upper}");
            assert!(
                upper_only || upper >= gamma_opt * (1.0 - 1e-6),
                "{name}: proven {upper} < optimum"
            );
            assert!(
                upper <= gamma_k * (1.0 + 1e-6) + allowance,
                "{name}: {upper}"
            );
        } else {
            assert!(r["closed_loop_hinf_norm_upper"].is_null(), "{name}");
        }
        let above = (1.0 + backoff) * (1.0 + suspmu::synth::hinf::HINF_GAMMA_TOL);
        assert!(
            norm <= above * gamma_opt * (1.0 + 1e-6),
            "{name}: {norm} above {above} x {gamma_opt}"
        );
        assert!(f(&r["x_riccati_residual"]) <= 1e-9, "{name}");
        assert!(f(&r["y_riccati_residual"]) <= 1e-9, "{name}");
        assert!(f(&r["coupling"]) < 1.0, "{name}");
        assert_eq!(
            r["iterations"].as_u64().unwrap() as usize,
            r["gamma_tests"].as_array().unwrap().len()
        );
        // The written controller is the printed one, and re-verifies independently.
        let k = read_system(&k_path).unwrap().sys;
        assert_eq!(k, system(&r["controller"]), "{name}");
        let plant = read_system(&path).unwrap().sys;
        let cl = plant.lft_lower(&k).unwrap();
        assert!(cl.spectral_abscissa() < 0.0, "{name}: closed loop unstable");
        let again = hinf_norm(&cl).unwrap().value;
        assert!(
            (again - norm).abs() <= 1e-6 * norm,
            "{name}: {again} vs {norm}"
        );
        assert!(
            upper_only || again >= gamma_opt * (1.0 - 1e-6),
            "{name}: below the optimum"
        );
    }
}

#[test]
fn mu_reference_matrices() {
    let cases = data("tests/data/mu");
    assert!(cases.len() >= 5);
    for path in cases {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let file = json_file(&path);
        let reference = &file["reference"];
        let best_upper = ["upper_ab13md", "upper_lmi"]
            .iter()
            .filter_map(|k| reference[*k].as_f64())
            .fold(f64::INFINITY, f64::min);
        let ref_lower = f(&reference["lower"]);
        let r = ok_json(&["mu", path.to_str().unwrap(), "--quiet"]);
        let (upper, lower) = (f(&r["upper"]), f(&r["lower"]));
        assert!(
            upper <= best_upper * (1.0 + 1e-3),
            "{name}: {upper} vs {best_upper}"
        );
        assert!(upper >= ref_lower * (1.0 - 1e-12), "{name}");
        assert!(
            lower <= best_upper * (1.0 + 1e-9) && lower <= upper * (1.0 + 1e-9),
            "{name}"
        );
        assert!(
            r["certified"].as_bool().unwrap() && r["lower_checked"].as_bool().unwrap(),
            "{name}"
        );
        assert!((f(&r["sigma_max"]) - f(&reference["sigma_max"])).abs() <= 1e-12 * upper);
        // Re-check the printed certificate on the matrix of the file.
        let m = complex(&file);
        let cert = MuCertificate {
            beta: upper,
            d_rows: complex(&r["d"]["d_rows"]),
            d_cols: complex(&r["d"]["d_cols"]),
            g: complex(&r["g"]),
        };
        let check = cert.check(&m, DEFAULT_CERTIFICATE_FACTOR).unwrap();
        assert!(check.ok, "{name}: printed certificate fails ({check:?})");
        // The printed Δ: σ̄(Δ) = 1/lower and I − MΔ singular.
        let delta = complex(&r["delta"]);
        assert_eq!(delta.shape(), (m.ncols(), m.nrows()));
        let sd = delta.clone().singular_values().max();
        assert!(
            (sd * lower - 1.0).abs() <= 1e-9,
            "{name}: sigma(delta) {sd}, lower {lower}"
        );
        let i_md = CMatrix::identity(m.nrows(), m.nrows()) - &m * &delta;
        let smin = i_md.singular_values().min();
        assert!(
            smin <= 1e-8 * (1.0 + upper * sd),
            "{name}: sigma_min(I - M delta) = {smin}"
        );
    }
}

#[test]
fn reduce_reference_systems() {
    let dir = tempfile::tempdir().unwrap();
    let cases = data("tests/data/reduce");
    assert!(cases.len() >= 2);
    for path in cases {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let reference = json_file(&path)["reference"].clone();
        let hsv_ref: Vec<f64> =
            serde_json::from_value(reference["hankel_singular_values"].clone()).unwrap();
        let n = hsv_ref.len();
        let g = read_system(&path).unwrap().sys;
        let tol = 1e-9 * hsv_ref[0] * n as f64;
        for order in reference["orders"].as_array().unwrap() {
            let r_ord = order["r"].as_u64().unwrap() as usize;
            for method in ["balanced", "hankel"] {
                let out = dir.path().join(format!("{name}_{method}_{r_ord}.json"));
                let r = ok_json(&[
                    "reduce",
                    path.to_str().unwrap(),
                    "--order",
                    &r_ord.to_string(),
                    "--method",
                    method,
                    "--out",
                    out.to_str().unwrap(),
                    "--quiet",
                ]);
                let ctx = format!("{name} {method} r={r_ord}");
                assert_eq!(r["method"], method);
                assert_eq!(r["order"].as_u64().unwrap() as usize, r_ord, "{ctx}");
                let hsv: Vec<f64> =
                    serde_json::from_value(r["hankel_singular_values"].clone()).unwrap();
                assert_eq!(hsv.len(), n, "{ctx}");
                for (a, b) in hsv.iter().zip(&hsv_ref) {
                    assert!((a - b).abs() <= tol, "{ctx}: hsv {a} vs {b}");
                }
                let (bound, lower, err) = (
                    f(&r["error_bound"]),
                    f(&r["error_lower_bound"]),
                    f(&r["hinf_error"]),
                );
                let key = if method == "balanced" {
                    "balanced_error_bounds"
                } else {
                    "hankel_error_bounds"
                };
                let bounds: Vec<f64> = serde_json::from_value(order[key].clone()).unwrap();
                assert!(
                    (lower - bounds[0]).abs() <= tol,
                    "{ctx}: lower bound {lower} vs {}",
                    bounds[0]
                );
                assert!(
                    (bound - bounds[1]).abs() <= tol,
                    "{ctx}: bound {bound} vs {}",
                    bounds[1]
                );
                assert!(
                    err >= lower * (1.0 - 1e-9) && err <= bound * (1.0 + 1e-9),
                    "{ctx}: {err}"
                );
                assert!(r["bound_holds"].as_bool().unwrap(), "{ctx}");
                assert!(f(&r["hinf_error_upper"]) >= err, "{ctx}");
                if method == "balanced" {
                    let e_ref = f(&order["balanced_hinf_error"]);
                    assert!(
                        (err - e_ref).abs() <= 1e-6 * e_ref,
                        "{ctx}: {err} vs AB09AD {e_ref}"
                    );
                }
                // The written model is the printed one; recompute ‖G − G_r‖∞ from it.
                let gr = read_system(&out).unwrap().sys;
                assert_eq!(gr, system(&r["reduced"]), "{ctx}");
                assert_eq!(gr.nstates(), r_ord);
                let neg = StateSpace {
                    c: -&gr.c,
                    d: -&gr.d,
                    ..gr.clone()
                };
                let e = hinf_norm(&g.parallel(&neg).unwrap()).unwrap().value;
                assert!(
                    (e - err).abs() <= 1e-6 * err,
                    "{ctx}: recomputed {e} vs {err}"
                );
            }
        }
    }
}

#[test]
fn mu_sweep_of_a_closed_loop_matches_its_hinf_norm() {
    // With one full block over all channels μ = σ̄, so the sweep's peak is ‖F_l(P, K)‖∞.
    let dir = tempfile::tempdir().unwrap();
    let plant_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hinf/n4_a.json");
    let k_path = dir.path().join("k.json");
    let r = ok_json(&[
        "hinfsyn",
        plant_path.to_str().unwrap(),
        "--out",
        k_path.to_str().unwrap(),
        "--quiet",
    ]);
    let norm = f(&r["closed_loop_hinf_norm"]);
    // The plant with its block structure, as exported plants carry it.
    let mut plant = json_file(&plant_path);
    plant["blocks"] = serde_json::json!([{"kind": "full", "inputs": 2, "outputs": 2}]);
    let with_blocks = dir.path().join("plant.json");
    std::fs::write(&with_blocks, plant.to_string()).unwrap();
    let csv_path = dir.path().join("mu.csv");
    let (code, stdout, stderr) = run(&[
        "mu",
        "--system",
        with_blocks.to_str().unwrap(),
        "--controller",
        k_path.to_str().unwrap(),
        "--points",
        "60",
        "--out",
        csv_path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.is_empty());
    assert!(stderr.contains("mu sweep:"), "{stderr}");
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("omega_rad_s,mu_upper,mu_lower"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() >= 60);
    assert!(
        rows.windows(2).all(|w| w[0][0] < w[1][0]),
        "frequencies ascending"
    );
    let mut peak = 0.0f64;
    for row in &rows {
        assert!((row[1] - row[2]).abs() <= 1e-9 * row[1], "{row:?}");
        peak = peak.max(row[1]);
    }
    assert!(
        peak <= norm * (1.0 + 1e-8) && peak >= norm * (1.0 - 1e-6),
        "{peak} vs {norm}"
    );
    // Same sweep with --blocks as a file and to stdout.
    let blocks_path = dir.path().join("blocks.json");
    std::fs::write(
        &blocks_path,
        r#"{"blocks": [{"kind": "full", "inputs": 2, "outputs": 2}]}"#,
    )
    .unwrap();
    let (code, stdout, _) = run(&[
        "mu",
        "--system",
        plant_path.to_str().unwrap(),
        "--controller",
        k_path.to_str().unwrap(),
        "--blocks",
        blocks_path.to_str().unwrap(),
        "--points",
        "60",
        "--quiet",
    ]);
    assert_eq!(code, 0);
    assert_eq!(stdout, csv);
}

#[test]
fn malformed_inputs_fail_with_their_message() {
    let cases: Vec<PathBuf> = data("tests/data/kernels");
    assert!(cases.len() >= 10, "corpus has {} files", cases.len());
    let dir = tempfile::tempdir().unwrap();
    for path in cases {
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let expect = std::fs::read_to_string(path.with_extension("expect"))
            .unwrap_or_else(|_| panic!("{} has no .expect file", path.display()));
        let expect = expect.trim();
        let p = path.to_str().unwrap();
        let out = dir.path().join(format!("{stem}.out"));
        let o = out.to_str().unwrap();
        let args: Vec<&str> = match stem.split('_').next().unwrap() {
            "hinfsyn" => vec!["hinfsyn", p, "--out", o],
            "c2d" => vec!["c2d", p, "--ts", "0.01", "--out", o],
            "mu" => vec!["mu", p, "--out", o],
            "reduce" => vec!["reduce", p, "--order", "1", "--out", o],
            other => panic!("{stem}: unknown command prefix '{other}'"),
        };
        let (code, stdout, stderr) = run(&args);
        assert_eq!(code, 2, "{stem}: {stderr}");
        assert!(
            stderr.contains(expect),
            "{stem}: expected '{expect}' in stderr, got:\n{stderr}"
        );
        assert!(stdout.is_empty(), "{stem}");
        assert!(!out.exists(), "{stem}: wrote output");
    }
}

#[test]
fn kernel_failures_and_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    // D12 = 0: a named assumption failure, exit code 3.
    let p = write(
        "d12.json",
        r#"{"a": [[-1]], "b": [[1, 1]], "c": [[1], [1]], "d": [[0, 0], [1, 0]], "n_meas": 1, "n_ctrl": 1}"#,
    );
    let (code, stdout, stderr) = run(&["hinfsyn", &p]);
    assert_eq!(code, 3);
    assert!(stdout.is_empty());
    assert!(
        stderr.contains("D12 is not of full column rank"),
        "{stderr}"
    );
    // Unstable and not stabilizable.
    let p = write(
        "unstab.json",
        r#"{"a": [[1]], "b": [[1, 0]], "c": [[1], [1]], "d": [[0, 1], [1, 0]], "n_meas": 1, "n_ctrl": 1}"#,
    );
    let (code, _, stderr) = run(&["hinfsyn", &p]);
    assert_eq!(code, 3);
    assert!(stderr.contains("(A, B2) is not stabilizable"), "{stderr}");
    // A tolerance out of range is bad input.
    let (code, _, stderr) = run(&["hinfsyn", &p, "--tol", "2"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--tol 2: invalid option: tol must lie in (0, 1)"),
        "{stderr}"
    );
    // So is a back-off out of range; a settable back-off moves the controller's γ.
    let (code, _, stderr) = run(&["hinfsyn", &p, "--backoff", "1.5"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--backoff 1.5: invalid option: backoff must lie in [0, 1)"),
        "{stderr}"
    );
    let plant = format!(
        "{}/tests/data/hinf/n8_d11_d22.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let gamma_opt = f(&json_file(Path::new(&plant))["reference"]["gamma_opt"]);
    let r = ok_json(&["hinfsyn", &plant, "--backoff", "0.05", "--quiet"]);
    assert_eq!(f(&r["backoff"]), 0.05);
    assert_eq!(f(&r["gamma_controller"]), f(&r["gamma"]) * 1.05);
    let norm = f(&r["closed_loop_hinf_norm"]);
    let above = 1.05 * (1.0 + suspmu::synth::hinf::HINF_GAMMA_TOL);
    assert!(norm <= above * gamma_opt * (1.0 + 1e-6) && norm >= gamma_opt * (1.0 - 1e-6));
    // Sweeping an unstable system fails (3); a plant without controller is bad input (2).
    let u = write(
        "u.json",
        r#"{"a": [[1]], "b": [[1]], "c": [[1]], "d": [[0]]}"#,
    );
    let (code, _, stderr) = run(&[
        "mu",
        "--system",
        &u,
        "--blocks",
        r#"[{"kind": "complex", "inputs": 1, "outputs": 1}]"#,
    ]);
    assert_eq!(code, 3);
    assert!(stderr.contains("system is not stable"), "{stderr}");
    let plant = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hinf/n4_a.json");
    let (code, _, stderr) = run(&[
        "mu",
        "--system",
        plant.to_str().unwrap(),
        "--blocks",
        r#"[{"kind": "full", "inputs": 2, "outputs": 2}]"#,
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("is a plant (it has n_meas/n_ctrl): give --controller"),
        "{stderr}"
    );
    // A controller of the wrong size.
    let (code, _, stderr) = run(&[
        "mu",
        "--system",
        plant.to_str().unwrap(),
        "--controller",
        &u,
        "--blocks",
        r#"[{"kind": "full", "inputs": 2, "outputs": 2}]"#,
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("the controller has 1 inputs and 1 outputs"),
        "{stderr}"
    );
    // Grid options.
    let s = write(
        "s.json",
        r#"{"a": [[-1]], "b": [[1]], "c": [[1]], "d": [[0]]}"#,
    );
    let blocks = r#"[{"kind": "real", "inputs": 1, "outputs": 1}]"#;
    let (code, _, stderr) = run(&["mu", "--system", &s, "--blocks", blocks, "--points", "1"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--points must lie in 2..=100000, found 1"),
        "{stderr}"
    );
    let (code, _, stderr) = run(&[
        "mu",
        "--system",
        &s,
        "--blocks",
        blocks,
        "--omega-min",
        "5",
        "--omega-max",
        "1",
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--omega-max must be finite and above --omega-min = 5, found 1"),
        "{stderr}"
    );
    let (code, _, stderr) = run(&["mu", "--system", &s, "--blocks", "[{\"kind\": \"real\"}]"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("--blocks: field 'blocks': block 0: missing field `inputs`"),
        "{stderr}"
    );
    let m = write(
        "m.json",
        r#"{"re": [[1]], "blocks": [{"kind": "real", "inputs": 1, "outputs": 1}]}"#,
    );
    let (code, _, stderr) = run(&["mu", &m, "--points", "10"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("apply to a sweep"), "{stderr}");
    // Config overrides do not apply to the kernels.
    let (code, _, stderr) = run(&["reduce", &s, "--order", "1", "--set", "a.b=1"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("--set overrides config values"), "{stderr}");
    // The unstable part cannot be reduced below its order.
    let (code, _, stderr) = run(&["reduce", &u, "--order", "0"]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("order 0 is below the number of unstable poles 1"),
        "{stderr}"
    );
    // Output paths are checked before any work; missing files and folders are bad input.
    let (code, _, stderr) = run(&[
        "reduce",
        &s,
        "--order",
        "1",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("is a directory; give a file name"),
        "{stderr}"
    );
    let missing = dir.path().join("no/such/dir/k.json");
    let (code, _, stderr) = run(&[
        "reduce",
        &s,
        "--order",
        "1",
        "--out",
        missing.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(stderr.contains("does not exist"), "{stderr}");
    let (code, _, stderr) = run(&[
        "reduce",
        dir.path().join("nope.json").to_str().unwrap(),
        "--order",
        "1",
    ]);
    assert_eq!(code, 2);
    assert!(stderr.contains("cannot read"), "{stderr}");
}

#[test]
fn wild_inputs_never_print_non_finite_numbers() {
    // Extreme inputs: each run either succeeds with finite output or fails with a message
    // (exit code 3), never a panic, NaN or null; an entry beyond the documented magnitude
    // (1e150) is bad input, refused up front naming the field (exit code 2).
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, &[&str]); 8] = [
        (
            "hinfsyn",
            r#"{"a": [[-1]], "b": [[1e300, 1]], "c": [[1], [1e300]], "d": [[0, 1], [1, 0]], "n_meas": 1, "n_ctrl": 1}"#,
            &[],
        ),
        (
            "hinfsyn",
            r#"{"a": [[0]], "b": [[1, 1]], "c": [[1], [1]], "d": [[0, 1], [1, 0]], "n_meas": 1, "n_ctrl": 1}"#,
            &[],
        ),
        (
            "hinfsyn",
            r#"{"a": [[-1e-300]], "b": [[1, 1]], "c": [[1], [1]], "d": [[0, 1], [1, 0]], "n_meas": 1, "n_ctrl": 1}"#,
            &[],
        ),
        (
            "mu",
            r#"{"re": [[1e300, 1e300], [0, 0]], "blocks": [{"kind": "complex", "inputs": 2, "outputs": 2}]}"#,
            &[],
        ),
        (
            "mu",
            r#"{"re": [[1e-300, 0], [0, 1e-300]], "blocks": [{"kind": "real", "inputs": 1, "outputs": 1}, {"kind": "real", "inputs": 1, "outputs": 1}]}"#,
            &[],
        ),
        (
            "mu",
            r#"{"re": [[0, 0], [0, 0]], "blocks": [{"kind": "full", "inputs": 2, "outputs": 2}]}"#,
            &[],
        ),
        (
            "reduce",
            r#"{"a": [[-1, 0], [0, -2]], "b": [[1e300], [1]], "c": [[1e300, 1]], "d": [[0]]}"#,
            &["--order", "1"],
        ),
        (
            "reduce",
            r#"{"a": [[0, 1], [-1, 0]], "b": [[1], [1]], "c": [[1, 1]], "d": [[0]]}"#,
            &["--order", "2"],
        ),
    ];
    for (i, (cmd, text, extra)) in cases.iter().enumerate() {
        let p = dir.path().join(format!("w{i}.json"));
        std::fs::write(&p, text).unwrap();
        let mut args = vec![*cmd, p.to_str().unwrap(), "--quiet"];
        args.extend_from_slice(extra);
        let (code, stdout, stderr) = run(&args);
        if text.contains("e300") && !text.contains("e-300") {
            assert_eq!(code, 2, "case {i}: {stderr}");
            assert!(
                stderr.contains("1e300 is beyond the largest magnitude 1e150 accepted")
                    && stderr.contains("field '")
                    && stdout.is_empty(),
                "case {i}: {stderr}"
            );
            continue;
        }
        assert!(code == 0 || code == 3, "case {i}: code {code}: {stderr}");
        if code == 0 {
            let v: Value = serde_json::from_str(&stdout).unwrap();
            assert!(!has_null(&v), "case {i}: {stdout}");
        } else {
            assert!(
                stdout.is_empty() && stderr.starts_with("error: "),
                "case {i}: {stderr}"
            );
        }
    }
}

/// `true` if `v` holds a `null` (serde_json's rendering of NaN and ±∞) outside the fields
/// documented as optional.
fn has_null(v: &Value) -> bool {
    const OPTIONAL: [&str; 4] = [
        "closed_loop_hinf_norm_upper",
        "closed_loop_peak_omega_rad_s",
        "hinf_error_peak_omega_rad_s",
        "rho_xy",
    ];
    match v {
        Value::Null => true,
        Value::Array(items) => items.iter().any(has_null),
        Value::Object(map) => map
            .iter()
            .any(|(k, x)| !(x.is_null() && OPTIONAL.contains(&k.as_str())) && has_null(x)),
        _ => false,
    }
}

#[test]
fn paper_plant_workflow_hinfsyn_then_mu_sweep_of_the_closed_loop() {
    // The check users run on exported files: plant_<design>.json (with its blocks) and a
    // controller, here the H∞ controller of the complex-design plant of the default config.
    let (_raw, spec) = suspmu::config::load(None, &[]).unwrap();
    let models = suspmu::app::design::build_models(&spec).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let plant_path = dir.path().join("plant_complex.json");
    let text =
        serde_json::to_string(&suspmu::app::design::plant_json(&models.plant_complex)).unwrap();
    std::fs::write(&plant_path, text).unwrap();
    let k_path = dir.path().join("controller.json");
    let r = ok_json(&[
        "hinfsyn",
        plant_path.to_str().unwrap(),
        "--out",
        k_path.to_str().unwrap(),
        "--quiet",
    ]);
    let norm = f(&r["closed_loop_hinf_norm"]);
    let (code, stdout, stderr) = run(&[
        "mu",
        "--system",
        plant_path.to_str().unwrap(),
        "--controller",
        k_path.to_str().unwrap(),
        "--points",
        "80",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let mut peak = 0.0f64;
    for line in stdout.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        // Full blocks only: lower ≤ μ ≤ upper ≤ σ̄ ≤ ‖F_l(P, K)‖∞.
        assert!(
            v[2] <= v[1] * (1.0 + 1e-9) && v[1] <= norm * (1.0 + 1e-6),
            "{line}"
        );
        peak = peak.max(v[1]);
    }
    // DESIGN.md §3: no controller gets robust performance below the floor ≈ 0.711.
    assert!(peak >= 0.70, "peak {peak}");
}
