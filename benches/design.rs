//! End-to-end timing of the paper's designs: complex D–K and mixed D,G–K (default
//! settings and config), printing each iteration table with elapsed times and the total.
//! Run with `cargo bench --bench design`.

use std::time::Instant;
use suspmu::synth::dk::{dk_iteration, DkObserver, DkRow, DkSettings};

struct Table(Instant);

impl DkObserver for Table {
    fn row(&mut self, r: &DkRow) {
        println!(
            "{:>4} {:>6} {:>6} {:>6} {:>12.5} {:>10.5} {:>10.3} [{:>6.2} s] {}",
            r.iteration,
            r.controller_order,
            r.d_scale_order,
            r.g_scale_order,
            r.gamma,
            r.mu_peak,
            r.mu_peak_omega,
            self.0.elapsed().as_secs_f64(),
            r.note
        );
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (_, spec) = suspmu::config::load(None, &[])?;
    let m = suspmu::app::design::build_models(&spec).map_err(|e| e.to_string())?;
    let total = Instant::now();
    for (name, p) in [("complex", &m.plant_complex), ("mixed", &m.plant_mixed)] {
        let s = DkSettings::new(spec.synthesis.grid.omegas());
        println!("{name}: iter  order  D-ord  G-ord        gamma    peak mu    omega");
        let t = Instant::now();
        let r = dk_iteration(&p.plant, &s, &mut Table(t))?;
        println!(
            "{name}: {:?}: {} (best iteration {}, mu {:.4}) in {:.2} s",
            r.status,
            r.reason,
            r.best + 1,
            r.mu_peak(),
            t.elapsed().as_secs_f64()
        );
    }
    println!("total {:.2} s", total.elapsed().as_secs_f64());
    Ok(())
}
