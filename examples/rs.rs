//! Robust-stability sweep of the complex controller on the mixed structure (diagnostic).
use suspmu::analysis::mu::{mu_sweep, SweepOptions};
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (_, spec) = suspmu::config::load(None, &[])?;
    let m = suspmu::design::build_models(&spec).map_err(|e| e.to_string())?;
    let text = std::fs::read_to_string("out/gaspar2003/controller_complex.json")?;
    let k = suspmu::report::SystemJson::parse(&text, "k")?.to_system("k")?;
    let p = &m.plant_mixed;
    let cl = p.sys.lft_lower(&k)?;
    let nb = p.blocks.blocks.len();
    let rs_blocks = suspmu::analysis::BlockStructure::new(p.blocks.blocks[..nb - 1].to_vec())?;
    let rows: Vec<usize> = (0..rs_blocks.rows()).collect();
    let cols: Vec<usize> = (0..rs_blocks.cols()).collect();
    let rs = cl.select(&cols, &rows)?;
    let mut o = SweepOptions::default();
    if let Some(g) = std::env::args().nth(1) {
        o.mu.g_max = g.parse()?;
    }
    let s = mu_sweep(&rs, &rs_blocks, &spec.synthesis.grid.omegas(), &o)?;
    for k in 0..s.omega.len() {
        let u = &s.points[k].upper;
        if u.value > 2.0 || k % 10 == 0 {
            println!(
                "{:.3} up {:.4} low {:.4} {:?} sig {:.3}",
                s.omega[k], s.upper[k], s.lower[k], u.status, u.sigma_max
            );
        }
    }
    Ok(())
}
