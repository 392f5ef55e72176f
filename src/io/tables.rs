//! The CSV tables that `design` and `musyn` both write: the μ bounds of a final analysis
//! and the D–K iteration table.

use super::Table;
use crate::analysis::robust::RobustAnalysis;
use crate::synth::dk::DkRow;

/// The `omega_rad_s,mu_upper,mu_lower` table of a robust-performance sweep.
pub fn mu_table(a: &RobustAnalysis) -> Table {
    let mut t = Table::new(&["omega_rad_s", "mu_upper", "mu_lower"]);
    let s = &a.sweep;
    for k in 0..s.omega.len() {
        t.rows.push(vec![s.omega[k], s.upper[k], s.lower[k]]);
    }
    t
}

/// The iteration table as CSV columns.
pub fn iterations_table(rows: &[DkRow]) -> Table {
    let mut it = Table::new(&[
        "iteration",
        "controller_order",
        "d_scale_order",
        "g_scale_order",
        "gamma",
        "mu_peak",
        "mu_peak_omega_rad_s",
    ]);
    for r in rows {
        it.rows.push(vec![
            r.iteration as f64,
            r.controller_order as f64,
            r.d_scale_order as f64,
            r.g_scale_order as f64,
            r.gamma,
            r.mu_peak,
            r.mu_peak_omega,
        ]);
    }
    it
}
