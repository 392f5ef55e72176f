//! Oracle campaigns against SLICOT (through slycot from PyPI), run on demand:
//!
//! ```sh
//! python3 -m pip install numpy slycot
//! cargo test --release --test oracle_campaign -- --ignored --nocapture
//! ```
//!
//! * `tests/oracles/hinf_campaign.py`: 310 seeded random plants of the reference family
//!   (A = Q T Qᵀ with two unstable modes, dense B and C, random full-rank D12/D21, D11 and
//!   D22 on and off, non-square channels, badly scaled variants; 4–128 states; the last 10
//!   conditioning traps: nearly singular D12, a mode pair with damping 10⁻⁴, a P12 zero
//!   10⁻⁴ from the imaginary axis, a state at s = −10⁻⁴ hidden from every output),
//!   `suspmu hinfsyn` against a certified SLICOT bisection
//!   (SB10AD JOB=4 per γ, accepted only if AB13DD measures a stable closed loop with norm
//!   ≤ γ(1 + 10⁻⁵)); a γ more than 0.1 % above the certified optimum, a closed-loop norm
//!   or a certified SLICOT γ below the reported `gamma_low`, a closed-loop norm beyond
//!   the back-off contract, or one that AB13DD does not confirm on the exported controller
//!   (nor a proven `closed_loop_hinf_norm_upper` that AB13DD exceeds) is a failure. Its
//!   40-plant quick mode runs in every test run
//!   (`tests/hinf_oracle_ci.rs`).
//! * `tests/oracles/mu_campaign.py`: seeded random matrices and block structures (real,
//!   repeated real, complex, repeated complex, full, non-square, badly scaled),
//!   `suspmu mu` against AB13MD where the structure is expressible, with the soundness
//!   identities (lower ≤ upper, lower ≤ AB13MD, the returned perturbation re-checked).
//!
//! Both print the seed of every failing case so it can be replayed; found cases join
//! `tests/data/hinf/campaign_*.json` with their provenance. They are ignored in the default
//! suite because they need slycot and take minutes.

use std::process::Command;

fn campaign(script: &str, args: &[&str]) {
    let have = Command::new("python3")
        .args(["-c", "import numpy, slycot"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    assert!(have, "the campaigns need python3 with numpy and slycot");
    let path = format!("{}/tests/oracles/{script}", env!("CARGO_MANIFEST_DIR"));
    let status = Command::new("python3")
        .arg(path)
        .arg(env!("CARGO_BIN_EXE_suspmu"))
        .args(args)
        .env("OMP_NUM_THREADS", "1")
        .env("OPENBLAS_NUM_THREADS", "1")
        .env("MKL_NUM_THREADS", "1")
        .status()
        .expect("running python3");
    assert!(status.success(), "{script} reported failures (seeds above)");
}

#[test]
#[ignore = "oracle campaign: needs slycot; run on demand"]
fn hinf_against_certified_slicot_bisection() {
    campaign(
        "hinf_campaign.py",
        &[
            "--count",
            "310",
            "--traps",
            "10",
            "--sizes",
            "4,8,12,16,24,32,48,64,96,128",
        ],
    );
}

#[test]
#[ignore = "oracle campaign: needs slycot; run on demand"]
fn mu_against_ab13md() {
    campaign("mu_campaign.py", &["--count", "300"]);
}
