//! Speed of the reduction order search and the bump simulation (target: both
//! designs' order searches plus a 3 s bump at 1 ms within 2 s):
//! `cargo run --release --example reduce_simulate_bench`.
//!
//! The controllers come from D–K / D,G–K runs on the default config (not timed); the
//! full-order μ peaks from a design-grid sweep (not timed). Then, twice: both order
//! searches and one bump run with the reduced controllers (timed, wall and process CPU),
//! and finally the sampled-vehicle check with the full-order controllers.
use std::time::Instant;
use suspmu::analysis::mu::{mu_sweep, SweepOptions};
use suspmu::synth::dk::{dk_iteration, DkSettings, Silent};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (_, spec) = suspmu::config::load(None, &[])?;
    let m = suspmu::app::design::build_models(&spec).map_err(|e| e.to_string())?;
    let omegas = spec.synthesis.grid.omegas();
    let mut inputs = Vec::new();
    for (name, p) in [("complex", &m.plant_complex), ("mixed", &m.plant_mixed)] {
        let dk = DkSettings::new(omegas.clone());
        let k = dk_iteration(&p.plant, &dk, &mut Silent)?.controller;
        let cl = p.plant.sys().lft_lower(&k)?;
        let s = mu_sweep(
            &cl,
            p.plant.blocks(),
            &omegas,
            &SweepOptions {
                lower: false,
                ..SweepOptions::default()
            },
        )?;
        inputs.push((name, p, k, s.peak_upper().1));
    }
    for _rep in 0..2 {
        let t0 = Instant::now();
        let c0 = cpu();
        let mut reduced = Vec::new();
        for (name, p, k, full) in &inputs {
            let t = Instant::now();
            let out = suspmu::reduce::order_search::order_search(
                p,
                k,
                *full,
                &spec.reduction,
                &omegas,
                spec.synthesis.mu_target,
            )?;
            let c = out.chosen.as_ref().unwrap();
            println!("{name}: full order {} mu {full:.4}; {} rows; chosen {:?} order {} mu {:.4} np_all {:.3} in {:.2?}", k.nstates(), out.rows.len(), c.method, c.order, c.verification.mu_rp, c.verification.np_all_frequencies, t.elapsed());
            reduced.push((name.to_string(), c.controller.clone()));
        }
        let t = Instant::now();
        let b = suspmu::app::simulate::bump_run(&spec, &reduced)?;
        println!("bump {} designs {:.2?}", b.designs.len(), t.elapsed());
        println!(
            "TOTAL wall {:.2?}, process cpu {:.2}s",
            t0.elapsed(),
            cpu() - c0
        );
    }
    let t = Instant::now();
    let ctrls: Vec<(String, suspmu::lti::StateSpace)> = inputs
        .iter()
        .map(|(n, _, k, _)| (n.to_string(), k.clone()))
        .collect();
    let r = suspmu::app::simulate::sampled_vehicles(&spec, &ctrls, None, &|| {})?;
    println!(
        "sampled vehicles: {} checked, {} model failures, {:.2?}",
        r.samples,
        r.model_failures.len(),
        t.elapsed()
    );
    for (name, d) in &r.designs {
        println!(
            "  {name}: fraction stable {}, worst {:?}",
            d.fraction_stable, d.worst
        );
    }
    Ok(())
}
/// User + system CPU seconds of this process (Linux `/proc/self/stat`, 100 ticks/s).
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap();
    let f: Vec<&str> = s.rsplit(')').next().unwrap().split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}
