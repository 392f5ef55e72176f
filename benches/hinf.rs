//! γ-optimal H∞ synthesis on the reference plants (tests/data/hinf), timed against SLICOT
//! SB10AD's own γ iteration (`seconds_sb10ad_job1` in each file). Run with
//! `cargo bench --bench hinf`; prints one line per plant.

use nalgebra::DMatrix;
use std::time::Instant;
use suspmu::lti::{Partitioned, StateSpace};
use suspmu::rng::SplitMix64;
use suspmu::synth::hinf::{hinfsyn, HinfOptions};

fn matrix(v: &serde_json::Value, rows_hint: usize) -> DMatrix<f64> {
    let rows = v.as_array().expect("matrix rows");
    if rows.is_empty() {
        return DMatrix::zeros(rows_hint, 0);
    }
    let c = rows[0].as_array().expect("row").len();
    DMatrix::from_fn(rows.len(), c, |i, j| rows[i][j].as_f64().expect("number"))
}

/// Seeded random plant: stable `A` (Gershgorin-like spread of time scales), 3 disturbances, 2 controls,
/// 3 performance outputs, 2 measurements, full-rank `D12`/`D21`, nonzero `D11`.
fn synthetic(seed: u64, n: usize) -> StateSpace {
    let mut r = SplitMix64::new(seed);
    let (m1, m2, p1, p2) = (3, 2, 3, 2);
    let mut a = DMatrix::from_fn(n, n, |_, _| 0.5 * r.normal() / (n as f64).sqrt());
    for i in 0..n {
        a[(i, i)] -= 0.6 + 2.0 * r.uniform();
    }
    let b = DMatrix::from_fn(n, m1 + m2, |_, _| r.normal());
    let c = DMatrix::from_fn(p1 + p2, n, |_, _| r.normal());
    let mut d = DMatrix::zeros(p1 + p2, m1 + m2);
    for i in 0..p1 {
        for j in 0..m1 {
            d[(i, j)] = 0.2 * r.normal();
        }
    }
    for i in 0..m2 {
        d[(p1 - m2 + i, m1 + i)] = 0.5 + r.uniform();
    }
    for i in 0..p2 {
        d[(p1 + i, m1 - p2 + i)] = 0.1 + r.uniform();
    }
    StateSpace::new(a, b, c, d).expect("synthetic plant")
}

fn time_synthesis(
    plant: &StateSpace,
    n_meas: usize,
    n_ctrl: usize,
    reps: usize,
) -> (f64, f64, usize) {
    let opts = HinfOptions::default();
    let plant = Partitioned::new(plant.clone(), n_meas, n_ctrl).expect("partition");
    let mut times = Vec::with_capacity(reps);
    let mut out = (0.0, 0);
    for _ in 0..reps {
        let t0 = Instant::now();
        let sol = hinfsyn(&plant, &opts).expect("synthesis");
        times.push(t0.elapsed().as_secs_f64());
        out = (sol.gamma, sol.iterations);
    }
    times.sort_by(f64::total_cmp);
    (times[reps / 2], out.0, out.1)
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
        let reps = if n <= 16 { 20 } else { 5 };
        let (med, gamma, iterations) = time_synthesis(&plant, n_meas, n_ctrl, reps);
        println!(
            "{:<12} {:>3} {:>12.6} {:>12.6} {:>9.1e} {:>5} {:>11.5} {:>11.5} {:>8.1}",
            name,
            n,
            gamma,
            gref,
            (gamma - gref).abs() / gref,
            iterations,
            med,
            tref,
            tref / med
        );
    }
    println!();
    println!("growth with the state count (seeded synthetic plants, 3/2 inputs, 3/2 outputs):");
    println!("{:>4} {:>12} {:>5} {:>11}", "n", "gamma", "iters", "ours_s");
    for n in [16usize, 32, 64, 128] {
        let plant = synthetic(7 + n as u64, n);
        let (med, gamma, iterations) = time_synthesis(&plant, 2, 2, if n <= 32 { 5 } else { 3 });
        println!("{n:>4} {gamma:>12.6} {iterations:>5} {med:>11.5}");
    }
}
