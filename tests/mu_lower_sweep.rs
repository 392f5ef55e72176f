//! Lower bounds of the mixed-μ sweep on the paper's mixed structure (five real `1×1`
//! blocks, a full `2×2` and a full `4×8` block), closed with the D,G–K controller of
//! `tests/data/regress/mixed_controller_gap.json`, on the design's analysis grid.
//!
//! Before the frequency continuation and the polish fixes of `analysis::mu::lower`, the
//! checked lower bound fell to `0` at 14 of the 156 points (3–12 rad/s and 71–72 rad/s)
//! while neighbouring points had `lower ≈ upper`; only 139 of 156 points (89.1 %) had
//! `lower ≥ 0.5 · upper`, and the mean of `lower / upper` was 0.89. Now every point
//! reaches `lower ≥ 0.5 · upper` and the mean ratio is above 0.99.
//!
//! The truths are independent of the lower-bound code: each nonzero lower bound's
//! perturbation is re-checked here on `M(jω)` rebuilt from the closed loop by the crate's
//! frequency evaluator — block structure, `σ̄(Δ) = 1/lower` and `σ_min(I − M Δ) ≈ 0` by
//! SVDs — and every lower bound must stay below the certified upper bound.

use suspmu::analysis::{mu_sweep, MuSweep, SweepOptions};
use suspmu::lti::{BlockKind, BlockStructure};
use suspmu::lti::{CMatrix, FrequencyEvaluator};

mod common;
use common::closed_loop;

fn svd_values(a: &CMatrix) -> Vec<f64> {
    a.clone()
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .collect()
}

/// Checks that `delta` lies in the structure `s` (zero off the blocks, real scalar
/// blocks `δ I` with real `δ`); returns the largest violation.
fn structure_violation(delta: &CMatrix, s: &BlockStructure) -> f64 {
    let (ro, co) = (s.row_offsets(), s.col_offsets());
    let mut inside = vec![vec![false; delta.ncols()]; delta.nrows()];
    let mut worst = 0.0f64;
    for (i, b) in s.blocks.iter().enumerate() {
        for r in 0..b.inputs {
            for c in 0..b.outputs {
                inside[co[i] + r][ro[i] + c] = true;
            }
        }
        if b.kind == BlockKind::Real {
            let v = delta[(co[i], ro[i])];
            worst = worst.max(v.im.abs());
            for r in 0..b.inputs {
                for c in 0..b.outputs {
                    let want = if r == c { v } else { 0.0.into() };
                    worst = worst.max((delta[(co[i] + r, ro[i] + c)] - want).norm());
                }
            }
        }
    }
    for (r, row) in inside.iter().enumerate() {
        for (c, &inb) in row.iter().enumerate() {
            if !inb {
                worst = worst.max(delta[(r, c)].norm());
            }
        }
    }
    worst
}

/// Fraction of points with `lower ≥ 0.5 · upper`, number of zero lower bounds and the
/// mean of `lower / upper`.
fn quality(sw: &MuSweep) -> (f64, usize, f64) {
    let n = sw.omega.len();
    let good = (0..n).filter(|&k| sw.lower[k] >= 0.5 * sw.upper[k]).count();
    let zero = sw.lower.iter().filter(|&&l| l == 0.0).count();
    let mean = (0..n).map(|k| sw.lower[k] / sw.upper[k]).sum::<f64>() / n as f64;
    (good as f64 / n as f64, zero, mean)
}

#[test]
fn mixed_sweep_lower_bound_has_no_gaps_and_every_perturbation_is_destabilising() {
    let (cl, s, grid) = closed_loop();
    let sw = mu_sweep(&cl, &s, &grid, &SweepOptions::default()).unwrap();
    let (frac, zero, mean) = quality(&sw);
    eprintln!(
        "{} points: lower >= 0.5 upper at {:.1} %, {zero} zero lower bounds, mean lower/upper {mean:.4}",
        sw.omega.len(),
        100.0 * frac
    );
    // Before: 89.1 %, 14 zeros, mean 0.89 (module documentation).
    assert_eq!(zero, 0);
    assert!(frac >= 0.99, "fraction {frac}");
    assert!(mean >= 0.99, "mean ratio {mean}");
    let ev = FrequencyEvaluator::new(&cl);
    let (mut worst_res, mut worst_norm, mut worst_struct) = (0.0f64, 0.0f64, 0.0f64);
    for (k, &w) in sw.omega.iter().enumerate() {
        let (up, lo) = (sw.upper[k], sw.lower[k]);
        assert!(sw.certified[k], "{w}: upper bound not certified");
        assert!(lo <= up * (1.0 + 1e-9), "{w}: lower {lo} above upper {up}");
        if lo == 0.0 {
            continue;
        }
        let delta = &sw.points[k].lower.delta;
        let m = ev.eval(w).unwrap();
        let sd = svd_values(delta)[0];
        worst_norm = worst_norm.max((sd * lo - 1.0).abs());
        worst_struct = worst_struct.max(structure_violation(delta, &s) / sd);
        // det(I − MΔ) = 0 ⇔ σ_min(I − MΔ) = 0; relative to the size of the terms.
        let md = &m * delta;
        let i_md = CMatrix::identity(m.nrows(), m.nrows()) - &md;
        let sv = svd_values(&i_md);
        let smin = sv.iter().copied().fold(f64::INFINITY, f64::min);
        let rel = smin / (1.0 + svd_values(&md)[0]);
        if rel > worst_res {
            worst_res = rel;
        }
        assert!(
            rel <= 1e-11,
            "{w}: sigma_min(I - M Delta) = {smin:.3e} (relative {rel:.3e})"
        );
    }
    eprintln!(
        "independent check: |sigma_max(Delta) lower - 1| <= {worst_norm:.2e}, structure {worst_struct:.2e}, relative sigma_min(I - M Delta) <= {worst_res:.2e}"
    );
    assert!(worst_norm <= 1e-10);
    assert!(worst_struct <= 1e-12);
}

#[test]
fn continuation_is_independent_of_the_thread_count() {
    let (cl, s, grid) = closed_loop();
    // The two bands where the lower bound used to drop to zero.
    let omegas: Vec<f64> = grid
        .into_iter()
        .filter(|w| (2.5..=13.0).contains(w) || (68.0..=76.0).contains(w))
        .collect();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| mu_sweep(&cl, &s, &omegas, &SweepOptions::default()).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.omega.len(), b.omega.len());
    for k in 0..a.omega.len() {
        assert_eq!(a.omega[k].to_bits(), b.omega[k].to_bits());
        assert_eq!(a.upper[k].to_bits(), b.upper[k].to_bits());
        assert_eq!(a.lower[k].to_bits(), b.lower[k].to_bits(), "{}", a.omega[k]);
        assert_eq!(a.points[k].lower.delta, b.points[k].lower.delta);
    }
    let (frac, zero, _) = quality(&a);
    assert_eq!(zero, 0);
    assert!(frac >= 0.99, "fraction {frac}");
}
