//! D–K iteration on a synthetic plant with a known answer, the order identity of the
//! iteration table and the stop statuses.
//!
//! The plant: inputs `[w1, w2, w3 | u]`, outputs `[z1, z2, z3 | y]` with
//! `z1 = α(s) w2`, `z2 = β(s) w1`, `z3 = ε u`, `y = ε w3`, `α = 10/(s+1)`,
//! `β = 0.1 (s+1)/(s+2)`, and the structure `diag(δ, Δ_p)` (`δ` a 1×1 complex block from
//! `z1` to `w1`, `Δ_p` the 2×2 performance block on `[z2, z3] → [w2, w3]`). Then
//! `M = F_l(P, K) = [[0, α, 0], [β, 0, 0], [0, 0, ε² K]]`: the only loop through both
//! blocks is `α β`, so for any controller `μ(M(jω)) ≥ √|α β|(jω)`, with equality for
//! `K = 0`, and the peak `μ* = √|αβ|(0) = 1/√2`, while the unscaled H∞ norm is
//! `|α(0)| = 10`. The D-scaled objective `max(|α| d, |β|/d)` reaches `μ*` only with a
//! frequency-dependent `d(ω) = √|β/α|`: the first K-step's γ is ≈ 10, the D-scaled
//! K-step's γ must come down to within a few % of `μ*`.

use nalgebra::DMatrix;
use std::time::{Duration, Instant};
use suspmu::lti::{logspace, Partitioned, StateSpace, StructuredPlant};
use suspmu::lti::{Block, BlockStructure};
use suspmu::synth::dk::{dk_iteration, DkObserver, DkSettings, DkStatus, Silent};

const EPS: f64 = 1e-2;

/// The test plant with one measurement, one control and the structure `diag(δ, Δ_p)`.
fn plant() -> StructuredPlant {
    let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -2.0]);
    // x1' = -x1 + w2 (α = 10 x1), x2' = -2 x2 + w1 (β = 0.1 w1 - 0.1 x2).
    let b = DMatrix::from_row_slice(2, 4, &[0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    let c = DMatrix::from_row_slice(4, 2, &[10.0, 0.0, 0.0, -0.1, 0.0, 0.0, 0.0, 0.0]);
    let d = DMatrix::from_row_slice(
        4,
        4,
        &[
            0.0, 0.0, 0.0, 0.0, //
            0.1, 0.0, 0.0, 0.0, //
            0.0, 0.0, 0.0, EPS, //
            0.0, 0.0, EPS, 0.0,
        ],
    );
    let p = StateSpace::new(a, b, c, d).unwrap();
    let blocks = BlockStructure::new(vec![Block::complex(1), Block::full(2, 2)]).unwrap();
    StructuredPlant::new(Partitioned::new(p, 1, 1).unwrap(), blocks).unwrap()
}

fn settings() -> DkSettings {
    let mut s = DkSettings::new(logspace(1e-3, 1e3, 61));
    s.mu_target = 0.0;
    s.max_iterations = 4;
    s
}

const MU_STAR: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// The returned iterate is the row with the smallest peak μ.
fn assert_best_is_smallest_peak(r: &suspmu::synth::dk::DkResult) {
    let min = r
        .rows
        .iter()
        .map(|x| x.mu_peak)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(r.mu_peak(), min);
}

#[test]
fn d_scaling_brings_the_k_step_down_to_mu() {
    let p = plant();
    let r = dk_iteration(&p, &settings(), &mut Silent).unwrap();
    let first = &r.rows[0];
    // Unscaled K-step: γ is the H∞ norm |α(0)| = 10, far above μ.
    assert!(first.gamma > 9.9, "first gamma {}", first.gamma);
    // μ is an upper bound of the true μ ≥ μ* at the grid's lowest frequency.
    let mu_grid = (10.0f64 * 0.1 * (1.0f64 + 1e-6).sqrt()
        / ((1.0 + 1e-6f64) * (4.0 + 1e-6f64).sqrt()))
    .sqrt();
    assert!(r.mu_peak() >= mu_grid * (1.0 - 1e-6), "mu {}", r.mu_peak());
    assert!(r.mu_peak() <= MU_STAR * 1.001, "mu {}", r.mu_peak());
    // A D-scaled K-step reaches γ within 3 % of μ*.
    let best_gamma = r.rows[1..]
        .iter()
        .map(|row| row.gamma)
        .fold(f64::INFINITY, f64::min);
    assert!(
        best_gamma <= 1.03 * MU_STAR,
        "scaled gamma {best_gamma} vs mu* {MU_STAR}: {:?}",
        r.rows
    );
    assert!(r.rows[1..].iter().any(|row| row.d_scale_order > 0));
}

#[test]
fn controller_order_is_plant_plus_scalings() {
    let p = plant();
    let r = dk_iteration(&p, &settings(), &mut Silent).unwrap();
    assert_eq!(r.rows[0].controller_order, p.sys().nstates());
    for row in &r.rows {
        assert_eq!(
            row.controller_order,
            p.sys().nstates() + row.d_scale_order + row.g_scale_order,
            "{row:?}"
        );
        assert_eq!(row.g_scale_order, 0, "no real blocks: {row:?}");
    }
    assert_eq!(r.controller.nstates(), r.rows[r.best].controller_order);
}

#[test]
fn statuses() {
    let p = plant();
    let mut s = settings();
    s.max_iterations = 2;
    s.controller_polish = false;
    let r = dk_iteration(&p, &s, &mut Silent).unwrap();
    assert_eq!(r.status, DkStatus::IterationLimit, "{}", r.reason);
    assert_eq!(r.rows.len(), 2);
    // With the polish, a run that ends above the target gets one more row, certified by
    // the run's own sweep, and keeps it only if it is better.
    s.controller_polish = true;
    let polished = dk_iteration(&p, &s, &mut Silent).unwrap();
    assert_eq!(polished.rows.len(), 3, "{}", polished.reason);
    assert!(
        polished.rows[2]
            .note
            .starts_with("controller polish of iteration"),
        "{}",
        polished.rows[2].note
    );
    assert!(polished.mu_peak() <= r.mu_peak(), "{}", polished.reason);
    // A run that ends more than `controller_polish_reach` above its target is not
    // polished; one within it is (the same two iterations, the target 20 % below their
    // best peak).
    s.mu_target = r.mu_peak() / 1.2;
    s.controller_polish_reach = Some(0.1);
    let beyond = dk_iteration(&p, &s, &mut Silent).unwrap();
    assert_eq!(beyond.rows.len(), 2, "{}", beyond.reason);
    s.controller_polish_reach = Some(0.3);
    let within = dk_iteration(&p, &s, &mut Silent).unwrap();
    assert_eq!(within.rows.len(), 3, "{}", within.reason);

    let mut s = settings();
    s.mu_target = 1.0;
    let r = dk_iteration(&p, &s, &mut Silent).unwrap();
    assert_eq!(r.status, DkStatus::TargetReached, "{}", r.reason);
    assert_eq!(r.rows.len(), 1);

    let mut s = settings();
    s.deadline = Some(Instant::now() - Duration::from_secs(1));
    let r = dk_iteration(&p, &s, &mut Silent).unwrap();
    assert_eq!(r.status, DkStatus::TimeLimit, "{}", r.reason);
    assert_eq!(r.rows.len(), 1);

    // Every gain counts as a stall: stops at the third row.
    let mut s = settings();
    s.max_iterations = 6;
    s.stall_tolerance = 10.0;
    s.controller_polish = false;
    let r = dk_iteration(&p, &s, &mut Silent).unwrap();
    assert_eq!(r.status, DkStatus::Stalled, "{}", r.reason);
    assert_eq!(r.rows.len(), 3);
    assert_best_is_smallest_peak(&r);
}

/// `μ* = 1/√2` bounds the peak of every controller from below (the loop `αβ` does not
/// depend on `K`): with it as the floor the run stops as soon as peak μ is within the
/// stall tolerance of it, and a floor far below changes nothing.
#[test]
fn stops_at_the_floor() {
    let p = plant();
    let free = dk_iteration(&p, &settings(), &mut Silent).unwrap();
    let mut s = settings();
    s.mu_floor = Some(MU_STAR);
    let r = dk_iteration(&p, &s, &mut Silent).unwrap();
    assert_eq!(r.status, DkStatus::Stalled, "{}", r.reason);
    assert!(r.reason.contains("floor"), "{}", r.reason);
    let last = r.rows.last().unwrap().mu_peak;
    assert!(last - MU_STAR < s.stall_tolerance * last, "{last}");
    // No earlier row was within the tolerance, or the run would have stopped there.
    for row in &r.rows[..r.rows.len() - 1] {
        assert!(row.mu_peak - MU_STAR >= s.stall_tolerance * row.mu_peak);
    }
    assert!(r.rows.len() <= free.rows.len());
    let mut s = settings();
    s.mu_floor = Some(0.0);
    let low = dk_iteration(&p, &s, &mut Silent).unwrap();
    assert_eq!(low.rows, free.rows);
    assert_eq!(low.status, free.status);
}

/// Rejects the first `reject` controllers it is asked about and counts the questions.
struct Rejecting {
    reject: usize,
    asked: usize,
}

impl DkObserver for Rejecting {
    fn admissible(&mut self, _controller: &StateSpace) -> Result<(), String> {
        self.asked += 1;
        if self.asked <= self.reject {
            Err(format!("rejected {}", self.asked))
        } else {
            Ok(())
        }
    }
}

/// An iterate that reaches the target but fails the observer's admissibility test does not
/// end the iteration and is not kept over a later admissible one, whatever their peak μ;
/// with every iterate rejected the run ends at its limit and says so.
#[test]
fn an_inadmissible_iterate_does_not_end_the_iteration() {
    let p = plant();
    let mut s = settings();
    s.mu_target = 1.0;
    s.max_iterations = 3;
    let mut obs = Rejecting {
        reject: 1,
        asked: 0,
    };
    let r = dk_iteration(&p, &s, &mut obs).unwrap();
    assert_eq!(r.status, DkStatus::TargetReached, "{}", r.reason);
    assert_eq!(r.rows.len(), 2, "{:?}", r.rows);
    assert_eq!(obs.asked, 2);
    assert_eq!(r.best, 1);
    assert!(r.rows[0]
        .note
        .contains("target reached but not admissible: rejected 1"));
    // The same run with everything rejected: the best peak μ is kept, the reason names
    // the rejection, and no stall test stops it early.
    let mut obs = Rejecting {
        reject: usize::MAX,
        asked: 0,
    };
    let r = dk_iteration(&p, &s, &mut obs).unwrap();
    assert_eq!(r.status, DkStatus::IterationLimit, "{}", r.reason);
    assert_eq!(r.rows.len(), 3);
    assert_eq!(obs.asked, 3);
    assert!(
        r.reason.contains(
            "no iterate that reached the target was admissible (last: iteration 3, rejected 3)"
        ),
        "{}",
        r.reason
    );
    assert_best_is_smallest_peak(&r);
}

#[test]
fn bad_settings_are_errors() {
    let p = plant();
    let mut s = settings();
    s.max_iterations = 0;
    assert!(dk_iteration(&p, &s, &mut Silent).is_err());
}
