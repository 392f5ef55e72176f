//! Runs D–K (complex) or D,G–K (mixed) on the paper's plants and prints the iteration
//! table with elapsed times: `cargo run --release --example dk -- [complex|mixed] [nog] [order=N] [rounds=N]
//! [margin=x]`
//! (`nog`: D-scalings only on the mixed structure; `order`, `rounds`, `margin`: the
//! fit order limit, refit rounds and β margin of [`DkSettings`]).
use suspmu::synth::dk::{dk_iteration, DkObserver, DkRow, DkSettings};

struct Print(std::time::Instant);

impl DkObserver for Print {
    fn row(&mut self, r: &DkRow) {
        println!("{r:?} [{:.2?}]", self.0.elapsed());
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let which = std::env::args().nth(1).unwrap_or_else(|| "complex".into());
    let (_, spec) = suspmu::config::load(None, &[])?;
    let m = suspmu::app::design::build_models(&spec).map_err(|e| e.to_string())?;
    let p = if which == "mixed" {
        &m.plant_mixed
    } else {
        &m.plant_complex
    };
    let mut s = DkSettings::new(spec.synthesis.grid.omegas());
    let rest: Vec<String> = std::env::args().skip(2).collect();
    s.use_g = !rest.iter().any(|a| a == "nog");
    for a in &rest {
        if let Some(v) = a.strip_prefix("order=") {
            s.max_fit_order = v.parse()?;
        }
        if let Some(v) = a.strip_prefix("rounds=") {
            s.refit_rounds = v.parse()?;
        }
        if let Some(v) = a.strip_prefix("margin=") {
            s.beta_margin = v.parse()?;
        }
    }
    let t = std::time::Instant::now();
    let r = dk_iteration(&p.plant, &s, &mut Print(t))?;
    println!(
        "{:?}: {} (best iteration {}, mu {:.4}) in {:.2?}",
        r.status,
        r.reason,
        r.best + 1,
        r.mu_peak(),
        t.elapsed()
    );
    Ok(())
}
