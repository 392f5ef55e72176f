//! The small H∞ oracle campaign of every test run: 40 seeded plants of
//! `tests/oracles/hinf_campaign.py` across 4–128 states (D11/D22 on and off, non-square
//! channels, badly scaled variants, the last four conditioning traps), `suspmu hinfsyn`
//! against SLICOT through slycot in its quick mode: a certified SB10AD controller (AB13DD
//! measures a stable closed loop with norm ≤ γ(1 + 10⁻⁵)) at `gamma / (1 + 10⁻³)` means
//! `gamma` is more than 0.1 % above the optimum, one at `gamma_low (1 − 10⁻⁴)` contradicts
//! the proven lower bound, and so does a closed-loop norm below `gamma_low`; the
//! closed-loop norm must keep the back-off contract and agree with AB13DD on the exported
//! controller, and a proven upper bound on it must not lie below AB13DD's. Any of these
//! fails the test with the
//! plant's seed printed for replay.
//!
//! Without python3, NumPy or slycot the test says `skipped` and passes, unless
//! `SUSPMU_REQUIRE_ORACLES=1` (set by `.ci/run`), which turns their absence into a failure.
//! The full 300-plant campaign with certified bisection is `tests/oracle_campaign.rs`.

use std::process::Command;

/// Plants per run, the campaign's seed stream and sizes (every size class of the full
/// campaign).
const COUNT: usize = 40;
const SEED: u64 = 2;
const SIZES: &str = "4,8,12,16,24,32,48,64,96,128";
const TRAPS: usize = 4;

fn oracles_available() -> bool {
    Command::new("python3")
        .args(["-c", "import numpy, slycot"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

#[test]
fn hinfsyn_against_certified_slicot_on_seeded_plants() {
    if !oracles_available() {
        let required = std::env::var("SUSPMU_REQUIRE_ORACLES").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "SUSPMU_REQUIRE_ORACLES=1 but python3 with numpy and slycot is not available \
             (python3 -m pip install numpy slycot)"
        );
        eprintln!(
            "hinfsyn_against_certified_slicot_on_seeded_plants: skipped (python3 with numpy \
             and slycot not found; python3 -m pip install numpy slycot)"
        );
        return;
    }
    let script = format!(
        "{}/tests/oracles/hinf_campaign.py",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = Command::new("python3")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_suspmu"))
        .args(["--mode", "quick"])
        .args(["--count", &COUNT.to_string()])
        .args(["--seed", &SEED.to_string()])
        .args(["--sizes", SIZES])
        .args(["--traps", &TRAPS.to_string()])
        // SLICOT's BLAS on one thread: the suite already runs test binaries in parallel.
        .env("OMP_NUM_THREADS", "1")
        .env("OPENBLAS_NUM_THREADS", "1")
        .env("MKL_NUM_THREADS", "1")
        .output()
        .expect("running python3");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let failures: Vec<&str> = stdout.lines().filter(|l| l.contains("FAIL")).collect();
    assert!(
        out.status.success(),
        "the H-infinity oracle campaign failed on {} plants (seeds first):\n{}\n{}\nstderr: {}",
        failures.len(),
        failures.join("\n"),
        stdout.lines().last().unwrap_or(""),
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = stdout.lines().last().unwrap_or("");
    assert!(
        summary.starts_with(&format!("{COUNT} passed, 0 failed")),
        "{summary}"
    );
}
