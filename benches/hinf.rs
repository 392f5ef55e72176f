//! γ-optimal H∞ synthesis on the reference plants (tests/data/hinf), timed against SLICOT
//! SB10AD's own γ iteration (`seconds_sb10ad_job1` in each file), then the speed table:
//! per size 16/32/64/96/128, five seeded plants of the oracle campaign's family (A = Q T Qᵀ
//! with two unstable modes, random channel counts, D11 and D22 on or off), `hinfsyn`
//! against SB10AD JOB=1 timed *in the same run* through python3 + slycot with
//! OMP/OPENBLAS/MKL threads = 1 (`tests/oracles/sb10ad_time.py`; same relative tolerance
//! 10⁻⁴, started at 10 γ), with the median ratio per size and where hinfsyn's time goes
//! (the γ tests, and the final controller with its certifying closed-loop norm), and
//! whether that norm's upper bound is proven by an axis-free Hamiltonian.
//! Run with `cargo bench --bench hinf`; the speed table is skipped when slycot is missing.

use nalgebra::DMatrix;
use std::time::Instant;
use suspmu::lti::norm::hinf_norm;
use suspmu::lti::{Partitioned, StateSpace};
use suspmu::rng::SplitMix64;
use suspmu::synth::hinf::{hinf_controller_at, hinfsyn, HinfOptions, HINF_GAMMA_TOL};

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
    speed_table();
    println!();
    println!("growth with the state count (seeded synthetic plants, 3/2 inputs, 3/2 outputs):");
    println!("{:>4} {:>12} {:>5} {:>11}", "n", "gamma", "iters", "ours_s");
    for n in [16usize, 32, 64, 128] {
        let plant = synthetic(7 + n as u64, n);
        let (med, gamma, iterations) = time_synthesis(&plant, 2, 2, if n <= 32 { 5 } else { 3 });
        println!("{n:>4} {gamma:>12.6} {iterations:>5} {med:>11.5}");
    }
}

/// Sizes of the speed table and plants per size.
const SPEED_SIZES: [usize; 5] = [16, 32, 64, 96, 128];
const PLANTS_PER_SIZE: usize = 5;

/// Seeded plant of the oracle campaign's family: `A = Q T Qᵀ` (Q orthogonal, T upper
/// triangular with two unstable modes, strictly upper part scaled by `0.5 √(16/n)` beyond
/// 16 states), dense B and C, random channel counts (1–4
/// disturbances and controls, up to 3 more performance outputs than controls), full-rank
/// D12/D21, D11 and D22 each nonzero with probability ½. Returns the plant and
/// `(n_meas, n_ctrl)`.
fn campaign_family(seed: u64, n: usize) -> (StateSpace, usize, usize) {
    let mut r = SplitMix64::new(seed);
    let mut pick = |lo: usize, hi: usize| lo + (r.next_u64() % (hi - lo + 1) as u64) as usize;
    let (nw, nu) = (pick(1, 4), pick(1, 4));
    let (nz, ny) = (pick(nu, nu + 3), pick(1, nw));
    let mut r = SplitMix64::new(seed ^ 0x5eed);
    let (d11_on, d22_on) = (r.uniform() < 0.5, r.uniform() < 0.5);
    let q = DMatrix::from_fn(n, n, |_, _| r.normal()).qr().q();
    // The campaign's scaling of the triangular part beyond 16 states (see
    // tests/data/REFERENCE_PROVENANCE.md): with O(1) entries the resolvent grows
    // exponentially with n and the large plants become uncertifiable.
    let off = 0.5 * (16.0 / n.max(16) as f64).sqrt();
    let mut t = DMatrix::from_fn(n, n, |i, j| if j > i { off * r.normal() } else { 0.0 });
    for i in 0..n {
        let e = r.normal().abs();
        t[(i, i)] = if i < 2 { e } else { -e - 0.1 };
    }
    let a = &q * t * q.transpose();
    let b = DMatrix::from_fn(n, nw + nu, |_, _| r.normal());
    let c = DMatrix::from_fn(nz + ny, n, |_, _| r.normal());
    let d = DMatrix::from_fn(nz + ny, nw + nu, |i, j| {
        let d11 = i < nz && j < nw;
        let d22 = i >= nz && j >= nw;
        if (d11 && !d11_on) || (d22 && !d22_on) {
            0.0
        } else {
            r.normal()
        }
    });
    (StateSpace::new(a, b, c, d).expect("plant"), ny, nu)
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// Median wall time of `reps` runs of `f`.
fn median_time(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[reps / 2]
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k == 0 {
        f64::NAN
    } else if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

fn speed_table() {
    let have = std::process::Command::new("python3")
        .args(["-c", "import numpy, slycot"])
        .status()
        .is_ok_and(|s| s.success());
    println!();
    if !have {
        println!("speed table against SB10AD skipped: python3 with numpy and slycot not found");
        return;
    }
    println!(
        "speed against SB10AD JOB=1 (single-threaded BLAS, same run, gtol {HINF_GAMMA_TOL:.0e}); \
         hinfsyn on {} rayon thread(s) (its X and Y solves run side by side; \
         RAYON_NUM_THREADS=1 for one):",
        rayon::current_num_threads()
    );
    println!(
        "{:>4} {:>6} {:>9} {:>12} {:>12} {:>5} {:>10} {:>10} {:>8} {:>8} {:>7}",
        "n",
        "seed",
        "ours_s",
        "gamma",
        "gamma_sb10",
        "tests",
        "tests_s",
        "final_s",
        "norm_s",
        "ratio",
        "proven"
    );
    let dir = tempfile::tempdir().expect("temporary folder");
    let opts = HinfOptions::default();
    let script = format!(
        "{}/tests/oracles/sb10ad_time.py",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut summary = Vec::new();
    for n in SPEED_SIZES {
        let reps = if n <= 32 { 3 } else { 1 };
        let mut lines = Vec::new();
        let mut args = Vec::new();
        for k in 0..PLANTS_PER_SIZE {
            let seed = 1000 * n as u64 + k as u64;
            let (sys, n_meas, n_ctrl) = campaign_family(seed, n);
            let plant = Partitioned::new(sys.clone(), n_meas, n_ctrl).expect("partition");
            let mut solution = None;
            let ours = median_time(reps, || solution = hinfsyn(&plant, &opts).ok());
            let Some(sol) = solution else {
                println!("{n:>4} {seed:>6} hinfsyn failed");
                continue;
            };
            // Where the time goes: the final controller (one Riccati pair, the controller
            // and its certifying closed-loop norm) and the norm alone; the rest is the γ
            // tests (and the H2 start).
            let fin = median_time(reps, || {
                hinf_controller_at(&plant, sol.gamma_controller).expect("controller");
            });
            let cl = plant.lft_lower(&sol.controller).expect("closed loop");
            let norm = median_time(reps, || {
                hinf_norm(&cl).expect("norm");
            });
            let path = dir.path().join(format!("p{seed}.json"));
            let json = serde_json::json!({
                "a": rows(&sys.a), "b": rows(&sys.b), "c": rows(&sys.c), "d": rows(&sys.d),
                "n_meas": n_meas, "n_ctrl": n_ctrl,
            });
            std::fs::write(&path, json.to_string()).expect("plant file");
            args.push(format!("{}:{}", path.display(), 10.0 * sol.gamma));
            // Whether an axis-free Hamiltonian proves the closed-loop norm's upper bound,
            // as `suspmu hinfsyn` reports it (`closed_loop_hinf_norm_upper`).
            let proven = sol
                .proven_closed_loop_upper(&plant, opts.verify_slack)
                .is_ok_and(|u| u.is_some());
            lines.push((seed, ours, sol.gamma, sol.iterations, fin, norm, proven));
        }
        let out = std::process::Command::new("python3")
            .arg(&script)
            .arg(HINF_GAMMA_TOL.to_string())
            .arg(reps.to_string())
            .args(&args)
            .env("OMP_NUM_THREADS", "1")
            .env("OPENBLAS_NUM_THREADS", "1")
            .env("MKL_NUM_THREADS", "1")
            .output()
            .expect("python3");
        let text = String::from_utf8_lossy(&out.stdout);
        let mut ratios = Vec::new();
        for ((seed, ours, gamma, tests, fin, norm, proven), line) in lines.iter().zip(text.lines())
        {
            let mut f = line
                .split_whitespace()
                .map(|x| x.parse::<f64>().unwrap_or(f64::NAN));
            let (tref, gref) = (f.next().unwrap_or(f64::NAN), f.next().unwrap_or(f64::NAN));
            let ratio = tref / ours;
            if ratio.is_finite() {
                ratios.push(ratio);
            }
            println!(
                "{n:>4} {seed:>6} {ours:>9.4} {gamma:>12.6} {gref:>12.6} {tests:>5} {:>10.4} {fin:>10.4} {norm:>8.4} {ratio:>8.1} {:>7}",
                ours - fin,
                if *proven { "yes" } else { "no" }
            );
        }
        summary.push((n, ratios.len(), median(ratios)));
    }
    println!("median SB10AD JOB=1 time / hinfsyn time per size:");
    for (n, k, r) in summary {
        println!("{n:>4} states: {r:>6.1}x ({k} plants)");
    }
}
