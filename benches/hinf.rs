//! γ-optimal H∞ synthesis on the reference plants (tests/data/hinf), timed against SLICOT
//! SB10AD's own γ iteration (`seconds_sb10ad_job1` in each file). Run with
//! `cargo bench --bench hinf`; prints one line per plant.

use nalgebra::DMatrix;
use std::time::Instant;
use suspmu::lti::StateSpace;
use suspmu::synth::hinf::{hinfsyn, HinfOptions};

fn matrix(v: &serde_json::Value, rows_hint: usize) -> DMatrix<f64> {
    let rows = v.as_array().expect("matrix rows");
    if rows.is_empty() {
        return DMatrix::zeros(rows_hint, 0);
    }
    let c = rows[0].as_array().expect("row").len();
    DMatrix::from_fn(rows.len(), c, |i, j| rows[i][j].as_f64().expect("number"))
}

fn main() {
    let names = ["n4_a", "n8_d11_d22", "n16_a", "n32_d11_d22", "n64_a"];
    println!(
        "{:<12} {:>3} {:>12} {:>12} {:>9} {:>5} {:>11} {:>11} {:>8}",
        "plant", "n", "gamma", "gamma_ref", "rel_err", "iters", "ours_s", "sb10ad_s", "speedup"
    );
    for name in names {
        let path = format!("{}/tests/data/hinf/{name}.json", env!("CARGO_MANIFEST_DIR"));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("file")).expect("json");
        let a = matrix(&v["a"], 0);
        let n = a.nrows();
        let c = matrix(&v["c"], 0);
        let p = c.nrows();
        let plant = StateSpace::new(a, matrix(&v["b"], n), c, matrix(&v["d"], p)).expect("plant");
        let n_meas = v["n_meas"].as_u64().expect("n_meas") as usize;
        let n_ctrl = v["n_ctrl"].as_u64().expect("n_ctrl") as usize;
        let gref = v["reference"]["gamma_opt"].as_f64().expect("gamma_opt");
        let tref = v["reference"]["seconds_sb10ad_job1"]
            .as_f64()
            .expect("seconds");
        let opts = HinfOptions::default();
        let reps = if n <= 16 { 20 } else { 5 };
        let mut times = Vec::with_capacity(reps);
        let mut last = None;
        for _ in 0..reps {
            let t0 = Instant::now();
            let sol = hinfsyn(&plant, n_meas, n_ctrl, &opts).expect("synthesis");
            times.push(t0.elapsed().as_secs_f64());
            last = Some(sol);
        }
        times.sort_by(f64::total_cmp);
        let med = times[reps / 2];
        let sol = last.expect("at least one run");
        println!(
            "{:<12} {:>3} {:>12.6} {:>12.6} {:>9.1e} {:>5} {:>11.5} {:>11.5} {:>8.1}",
            name,
            n,
            sol.gamma,
            gref,
            (sol.gamma - gref).abs() / gref,
            sol.iterations,
            med,
            tref,
            tref / med
        );
    }
}
