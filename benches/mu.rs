//! Timing of the μ bounds on the paper-like structure (five real scalars, a 2×2 and a 4×8
//! full block; `M` is 15×11): upper + lower bound per frequency, and a 200-point sweep of a
//! random stable system; and the analysis sweep of the paper's mixed structure closed with the
//! regression controller of `tests/data/regress/mixed_controller_gap.json` (the default
//! 120-point grid plus the closed loop's pole frequencies). Run with `cargo bench --bench mu`.
//!
//! Figures (2 shared cores, CPU time), before → after the lower-bound continuation and
//! polish fixes: paper closed-loop sweep 1.34 s → 1.19 s CPU (0.72 s → 0.69 s wall), its
//! lower bounds ≥ 0.5 upper at 139 → 156 of 156 points (14 → 0 zero, mean lower/upper
//! 0.889 → 0.997); random paper-like lower bound 2.59 → 1.80 ms; cold upper + lower on
//! the closed loop's matrices 7.7 → 4.9 ms per frequency.

#[path = "../tests/common/mod.rs"]
mod common;

use num_complex::Complex64;
use std::time::Instant;
use suspmu::analysis::{mu_lower, mu_sweep, mu_upper, MuOptions, SweepOptions};
use suspmu::lti::{logspace, Block, BlockStructure, CMatrix, StateSpace};
use suspmu::rng::SplitMix64;

fn paper_structure() -> BlockStructure {
    let mut v = vec![Block::real(1); 5];
    v.push(Block::full(2, 2));
    v.push(Block::full(4, 8));
    BlockStructure::new(v).expect("valid structure")
}

fn random_matrix(rng: &mut SplitMix64, p: usize, q: usize) -> CMatrix {
    CMatrix::from_fn(p, q, |_, _| Complex64::new(rng.normal(), rng.normal()))
}

fn random_stable(rng: &mut SplitMix64, n: usize, m: usize, p: usize) -> StateSpace {
    let mut a = nalgebra::DMatrix::from_fn(n, n, |_, _| rng.normal());
    let shift = a
        .clone()
        .complex_eigenvalues()
        .iter()
        .map(|z| z.re)
        .fold(f64::MIN, f64::max);
    for i in 0..n {
        a[(i, i)] -= shift + 0.5;
    }
    let b = nalgebra::DMatrix::from_fn(n, m, |_, _| rng.normal());
    let c = nalgebra::DMatrix::from_fn(p, n, |_, _| rng.normal());
    let d = nalgebra::DMatrix::from_fn(p, m, |_, _| 0.3 * rng.normal());
    StateSpace::new(a, b, c, d).expect("consistent dimensions")
}

/// CPU seconds (user + system) used by this process so far, from `/proc/self/stat`
/// (Linux; `None` elsewhere). On a loaded machine this is a steadier measure than wall time.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn main() {
    let s = paper_structure();
    let opts = MuOptions::default();
    let mut rng = SplitMix64::new(7);
    let cases: Vec<CMatrix> = (0..40).map(|_| random_matrix(&mut rng, 15, 11)).collect();
    let (mut tu, mut tl, mut gap) = (0.0, 0.0, 0.0f64);
    let mut evals = 0;
    let cpu0 = cpu_seconds();
    for m in &cases {
        let t = Instant::now();
        let u = mu_upper(m, &s, &opts).expect("upper bound");
        tu += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let l = mu_lower(m, &s, &opts).expect("lower bound");
        tl += t.elapsed().as_secs_f64();
        assert!(u.certified && l.value <= u.value * (1.0 + 1e-9));
        evals += u.evaluations;
        gap = gap.max(1.0 - l.value / u.value);
    }
    let n = cases.len() as f64;
    let cpu = cpu_seconds().zip(cpu0).map(|(a, b)| a - b);
    println!(
        "  mean upper-bound evaluations {:.1}; CPU time per frequency {}",
        evals as f64 / n,
        cpu.map_or("n/a".to_string(), |c| format!("{:.3} ms", 1e3 * c / n))
    );
    println!(
        "paper-like 15x11 random M: upper {:.3} ms, lower {:.3} ms, total {:.3} ms per frequency (mean of {}), worst relative gap {:.3}",
        1e3 * tu / n,
        1e3 * tl / n,
        1e3 * (tu + tl) / n,
        cases.len(),
        gap
    );
    let no_search = MuOptions {
        lower_local_search: false,
        ..MuOptions::default()
    };
    let (mut gain, mut tn) = (0.0f64, 0.0);
    for m in &cases {
        let a = mu_lower(m, &s, &opts).expect("lower bound").value;
        let t = Instant::now();
        let b = mu_lower(m, &s, &no_search).expect("lower bound").value;
        tn += t.elapsed().as_secs_f64();
        gain = gain.max(a / b - 1.0);
    }
    println!(
        "  lower bound without the real-parameter ascent: {:.3} ms; largest gain of the ascent {:.2e}",
        1e3 * tn / n,
        gain
    );
    let sys = random_stable(&mut rng, 24, 11, 15);
    let omegas = logspace(1e-1, 1e3, 200);
    let sopts = SweepOptions::default();
    let t = Instant::now();
    let cpu0 = cpu_seconds();
    let sw = mu_sweep(&sys, &s, &omegas, &sopts).expect("sweep");
    let el = t.elapsed().as_secs_f64();
    let cpu = cpu_seconds().zip(cpu0).map(|(a, b)| a - b);
    let (wp, up) = sw.peak_upper();
    let ev = suspmu::lti::FrequencyEvaluator::new(&sys);
    let (mut above, mut below) = (0.0f64, 0.0f64);
    for (k, &w) in sw.omega.iter().enumerate() {
        let cold = mu_upper(&ev.eval(w).expect("response"), &s, &opts).expect("upper bound");
        let rel = sw.upper[k] / cold.value - 1.0;
        above = above.max(rel);
        below = below.min(rel);
    }
    println!(
        "  sweep (warm-started) vs cold upper bounds: relative difference in [{below:.2e}, {above:.2e}]"
    );
    let sweep_evals: usize = sw.points.iter().map(|b| b.upper.evaluations).sum();
    println!(
        "  sweep: mean upper-bound evaluations per point {:.1}, all certified {}",
        sweep_evals as f64 / sw.points.len() as f64,
        sw.certified.iter().all(|&c| c)
    );
    println!(
        "200-point sweep (24 states, {} threads): {:.3} s wall, {} CPU, {} points after refinement, peak upper {:.4} at {:.3} rad/s",
        rayon::current_num_threads(),
        el,
        cpu.map_or("n/a".to_string(), |c| format!("{c:.3} s")),
        sw.omega.len(),
        up,
        wp
    );
    paper_closed_loop_sweep();
}

/// Sweep of the paper's mixed plant closed with the regression controller, on the design's
/// analysis grid, with the per-frequency cost of the bounds on its matrices.
fn paper_closed_loop_sweep() {
    let (cl, blocks, omegas) = common::closed_loop();
    let s = &blocks;
    let t = Instant::now();
    let cpu0 = cpu_seconds();
    let sw = mu_sweep(&cl, s, &omegas, &SweepOptions::default()).expect("sweep");
    let el = t.elapsed().as_secs_f64();
    let cpu = cpu_seconds().zip(cpu0).map(|(a, b)| a - b);
    let (wp, up) = sw.peak_upper();
    let (_, lp) = sw.peak_lower();
    println!(
        "paper mixed structure, regression controller: {}-point analysis grid (synthesis grid, ω = 0, pole frequencies; {} after refinement): {:.3} s wall, {} CPU; peak upper {:.5} at {:.3} rad/s, peak lower {:.5}",
        omegas.len(),
        sw.omega.len(),
        el,
        cpu.map_or("n/a".to_string(), |c| format!("{c:.3} s")),
        up,
        wp,
        lp
    );
    let n = sw.omega.len();
    let good = (0..n).filter(|&k| sw.lower[k] >= 0.5 * sw.upper[k]).count();
    let zero = sw.lower.iter().filter(|&&l| l == 0.0).count();
    let mean = (0..n).map(|k| sw.lower[k] / sw.upper[k]).sum::<f64>() / n as f64;
    println!(
        "  lower bounds: >= 0.5 upper at {good} of {n} points, {zero} zero, mean lower/upper {mean:.4}"
    );
    let ev = suspmu::lti::FrequencyEvaluator::new(&cl);
    let ms: Vec<CMatrix> = omegas
        .iter()
        .map(|&w| ev.eval(w).expect("response"))
        .collect();
    let opts = MuOptions::default();
    let t = Instant::now();
    for m in &ms {
        let u = mu_upper(m, s, &opts).expect("upper bound");
        let l = mu_lower(m, s, &opts).expect("lower bound");
        assert!(u.certified && l.value <= u.value * (1.0 + 1e-9));
    }
    println!(
        "  cold upper + lower on its matrices: {:.3} ms per frequency (mean of {})",
        1e3 * t.elapsed().as_secs_f64() / ms.len() as f64,
        ms.len()
    );
}
