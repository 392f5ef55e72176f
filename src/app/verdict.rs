//! Statuses that agree with the final certified numbers.
//!
//! A D–K / D,G–K iteration judges its iterates by the μ sweep on the design grid
//! ([`crate::synth::dk`]): a grid of a few points per decade can pass a peak between its
//! points. What a run reports — the controller-independent floor, `mu_peak`,
//! `robust_performance`, a reduced controller's re-verified μ — comes from one analysis
//! grid instead, [`analysis_grid`]: the design grid when it has at least
//! [`MIN_POINTS_PER_DECADE`] points per decade, otherwise the design grid merged with a
//! log-spaced grid of that density over the same span. On it the final analysis adds
//! `ω = 0`, the closed-loop pole frequencies and golden-section refinement around the
//! peak ([`crate::analysis::robust::robust_analysis`]), and the floor refines its peak
//! ([`crate::synth::floor`]).
//!
//! [`reconcile`] then makes the iteration's status follow that analysis: an iteration
//! that stopped at `target_reached` while the final certified peak misses the target ends
//! `target_missed_on_final_grid`, with both numbers in its reason.

use crate::synth::dk::DkStatus;

/// Fewest points per decade of the analysis grid. A resonance of damping ratio ζ has a
/// half-power width of about `2ζ·ω`, i.e. `0.87·ζ` decades; 20 points per decade put a
/// point inside the peak of every mode damped more than ζ ≈ 0.06, and the golden-section
/// refinement then finds its top. The default design grid (120 points over 0.1–10⁴ rad/s,
/// 23.8 per decade) is itself dense enough.
pub const MIN_POINTS_PER_DECADE: f64 = 20.0;

/// Relative slack of the density test: a grid built at exactly [`MIN_POINTS_PER_DECADE`]
/// (e.g. `musyn`'s default grid) passes despite the rounding of `log10`.
const DENSITY_SLACK: f64 = 1e-9;

/// The analysis grid of a design grid and, when the design grid is coarser than
/// [`MIN_POINTS_PER_DECADE`], the warning that says so.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisGrid {
    /// Frequencies [rad/s], ascending.
    pub omegas: Vec<f64>,
    /// The warning to print (`None`: the design grid is the analysis grid).
    pub warning: Option<String>,
}

/// Points per decade of a log-spaced grid `grid` (ascending, at least two points).
fn points_per_decade(grid: &[f64]) -> f64 {
    match (grid.first(), grid.last()) {
        (Some(&lo), Some(&hi)) if grid.len() >= 2 && hi > lo && lo > 0.0 => {
            (grid.len() - 1) as f64 / (hi / lo).log10()
        }
        _ => f64::INFINITY,
    }
}

/// Cost of one structure's final analysis per frequency, in D–K μ sweeps per frequency:
/// the robust-performance sweep with lower bounds and refinement, and the robust-stability
/// sweep (measured on the paper's plants: 2.5–3.5).
const ANALYSIS_SWEEP_COST: f64 = 3.5;

/// The final analyses after a D–K iteration on `design_points` frequencies, in units of
/// one of its μ sweeps ([`crate::synth::dk::DkSettings::after_sweeps`]):
/// [`ANALYSIS_SWEEP_COST`] times the analysis grid's size over the design grid's, once per
/// structure analysed.
pub fn final_analysis_sweeps(
    design_points: usize,
    analysis_points: usize,
    structures: usize,
) -> f64 {
    ANALYSIS_SWEEP_COST * analysis_points as f64 / design_points.max(1) as f64 * structures as f64
}

/// The analysis grid of the design grid `design` (ascending, positive); `key` names the
/// setting of the design grid's size in the warning (`synthesis.omega_points`,
/// `--points`).
pub fn analysis_grid(design: &[f64], key: &str) -> AnalysisGrid {
    let density = points_per_decade(design);
    if density >= MIN_POINTS_PER_DECADE * (1.0 - DENSITY_SLACK) {
        return AnalysisGrid {
            omegas: design.to_vec(),
            warning: None,
        };
    }
    let (lo, hi) = (design[0], design[design.len() - 1]);
    let decades = (hi / lo).log10();
    let needed = (decades * MIN_POINTS_PER_DECADE).ceil() as usize + 1;
    let mut omegas = crate::lti::logspace(lo, hi, needed);
    omegas.extend_from_slice(design);
    omegas.sort_by(f64::total_cmp);
    omegas.dedup_by(|a, b| {
        (*a - *b).abs() <= crate::analysis::robust::FREQUENCY_MERGE_TOLERANCE * b.abs()
    });
    let warning = format!(
        "warning: {key} = {} gives {density:.1} points per decade over [{lo}, {hi}] rad/s, \
         fewer than {MIN_POINTS_PER_DECADE}: the iteration judges its iterates on that grid and \
         can miss peaks between its points; the floor, the final analysis and the reduction use \
         {} points ({MIN_POINTS_PER_DECADE} per decade) and the status follows them \
         ({key} >= {needed} makes the design grid as dense)",
        design.len(),
        omegas.len()
    );
    AnalysisGrid {
        omegas,
        warning: Some(warning),
    }
}

/// The status and reason of a design after its final certified analysis: `status` and
/// `reason` as the iteration left them, `robust_performance` the final verdict (certified
/// peak μ at most the target), `peak` and `omega` the final peak and its frequency.
/// `target_reached` without robust performance becomes
/// [`DkStatus::TargetMissedOnFinalGrid`]; every other status is kept (it says why the
/// iteration stopped, which the final analysis does not change).
pub fn reconcile(
    status: DkStatus,
    reason: &str,
    robust_performance: bool,
    peak: f64,
    omega: f64,
    target: f64,
) -> (DkStatus, String) {
    if status == DkStatus::TargetReached && !robust_performance {
        let why = if peak > target {
            format!("peak mu {peak:.4} > target {target:.4} at {omega:.4} rad/s")
        } else {
            format!("peak mu {peak:.4} with bounds that are not all certified")
        };
        return (
            DkStatus::TargetMissedOnFinalGrid,
            format!(
                "{reason} on the design grid, but the final certified analysis gives {why}: \
                 the design grid misses that peak"
            ),
        );
    }
    (status, reason.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_design_grid_is_the_analysis_grid() {
        let design = crate::lti::logspace(0.1, 1e4, 120);
        let g = analysis_grid(&design, "synthesis.omega_points");
        assert_eq!(g.omegas, design);
        assert!(g.warning.is_none());
    }

    #[test]
    fn coarse_design_grid_is_densified_and_kept() {
        let design = crate::lti::logspace(0.1, 1e4, 20);
        let g = analysis_grid(&design, "synthesis.omega_points");
        // 5 decades at 20 points per decade: 101 points, and every design point kept.
        assert!(g.omegas.len() >= 101);
        for w in &design {
            assert!(g.omegas.iter().any(|x| (x - w).abs() <= 1e-12 * w));
        }
        assert!(g.omegas.windows(2).all(|p| p[0] < p[1]));
        assert!(points_per_decade(&g.omegas) >= MIN_POINTS_PER_DECADE);
        let w = g.warning.unwrap_or_default();
        assert!(w.contains("synthesis.omega_points = 20"), "{w}");
        assert!(w.contains(">= 101"), "{w}");
    }

    #[test]
    fn target_reached_on_the_grid_but_missed_finally_is_downgraded() {
        let (s, r) = reconcile(
            DkStatus::TargetReached,
            "peak mu 0.7410 <= target 1.0000 at iteration 3",
            false,
            1.3611,
            9.5,
            1.0,
        );
        assert_eq!(s, DkStatus::TargetMissedOnFinalGrid);
        assert_eq!(s.to_string(), "target_missed_on_final_grid");
        assert!(r.contains("1.3611 > target 1.0000"), "{r}");
    }

    #[test]
    fn consistent_statuses_are_kept() {
        for (s, rp) in [
            (DkStatus::TargetReached, true),
            (DkStatus::Stalled, false),
            (DkStatus::Stalled, true),
            (DkStatus::TimeLimit, false),
            (DkStatus::Failed, false),
        ] {
            let (out, reason) = reconcile(s, "why", rp, 1.2, 10.0, 1.0);
            assert_eq!(out, s);
            assert_eq!(reason, "why");
        }
    }
}
