//! Regression of the mixed-μ upper bound on the paper's mixed structure (five real `1×1`
//! blocks, a full `2×2` and a full `4×8` block), closed with the D,G–K controller of
//! `tests/data/regress/mixed_controller_gap.json`.
//!
//! Between 76 and 84 rad/s the D,G optimum of a neighbouring frequency switches the
//! tyre-stiffness channels off by `|G| ≈ 10⁷`; warm-started there, the upper bound used to
//! stall at ≈ 1.149 while μ ≈ 1.002 (the lower bound met the cold upper bound). The truths
//! used here are independent of the warm-started sweep: checked lower bounds (a proof that
//! `μ ≥ lower`) and long multi-stage cold solves with many lower-bound restarts.

use suspmu::analysis::mu::{gamma_condition, UpperStatus};
use suspmu::analysis::{
    mu_bounds, mu_sweep, mu_upper, mu_upper_warm, MuBounds, MuOptions, SweepOptions,
};
use suspmu::lti::FrequencyEvaluator;

mod common;
use common::closed_loop;

/// A long cold solve: finer smoothing stages, many iterations, many lower-bound restarts.
fn long_options() -> MuOptions {
    MuOptions {
        upper_iterations: 3000,
        upper_rtol: 1e-13,
        smoothing: vec![1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 1e-5, 1e-6, 1e-7],
        lower_restarts: 40,
        ..MuOptions::default()
    }
}

/// A second long solve with a different stage sequence (a different path of the optimiser).
fn long_options_2() -> MuOptions {
    MuOptions {
        upper_iterations: 5000,
        smoothing: vec![
            1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 1e-6, 1e-7,
        ],
        seed: 17,
        ..long_options()
    }
}

/// Best known value of μ from two long solves: the best checked lower bound where it meets
/// the best certified upper bound to `1e-3`, else that upper bound (which μ cannot exceed).
/// Returns `(best known, best checked lower bound)`.
fn best_known(a: &MuBounds, b: &MuBounds) -> (f64, f64) {
    assert!(a.upper.certified && b.upper.certified);
    let up = a.upper.value.min(b.upper.value);
    let lo = [&a.lower, &b.lower]
        .iter()
        .filter(|l| l.checked)
        .map(|l| l.value)
        .fold(0.0, f64::max);
    assert!(lo <= up * (1.0 + 1e-9));
    if lo >= up / (1.0 + 1e-3) {
        (lo, lo)
    } else {
        (up, lo)
    }
}

#[test]
fn warm_start_with_switched_off_real_channels_reaches_the_optimum() {
    let (cl, s, _) = closed_loop();
    let ev = FrequencyEvaluator::new(&cl);
    // The optimum at 65.3 rad/s switches the tyre channels off (|G| ≈ 10⁷).
    let m65 = ev.eval(65.332).unwrap();
    let warm = mu_upper(&m65, &s, &MuOptions::default()).unwrap();
    assert!(warm.block_g[3].abs() > 1e5 && warm.block_g[4].abs() > 1e5);
    // There the LMI check is too inaccurate to decide (its tolerance grows with |G||M|);
    // the bound is certified by the well-conditioned Γ form instead, which the test
    // re-evaluates, and a checked destabilising Δ stays below it.
    eprintln!("65.332: {:?} {:.7}", warm.status, warm.value);
    assert!(warm.certified, "{:?}", warm.status);
    if warm.status == UpperStatus::CertifiedGammaForm {
        assert!(!warm.check.ok);
        let g = gamma_condition(&m65, &s, warm.value, &warm.block_d, &warm.block_g).unwrap();
        assert!(g <= 1.0, "{g}");
    }
    let b65 = mu_bounds(&m65, &s, &long_options()).unwrap();
    assert!(b65.lower.checked && b65.lower.value <= warm.value * (1.0 + 1e-12));
    for w in [79.2793, 83.77] {
        let m = ev.eval(w).unwrap();
        let truth = mu_bounds(&m, &s, &long_options()).unwrap();
        assert!(truth.lower.checked && truth.lower.value >= truth.upper.value / (1.0 + 1e-3));
        let u = mu_upper_warm(&m, &s, &MuOptions::default(), Some(&warm.scaling)).unwrap();
        let cold = mu_upper(&m, &s, &MuOptions::default()).unwrap();
        eprintln!(
            "{w}: warm {:.7} cold {:.7} lower {:.7} long {:.7}",
            u.value, cold.value, truth.lower.value, truth.upper.value
        );
        assert!(u.certified && cold.certified);
        assert!(u.value >= truth.lower.value * (1.0 - 1e-12));
        assert!(
            u.value <= truth.lower.value * (1.0 + 1e-3),
            "{w}: {}",
            u.value
        );
        assert!(u.value <= cold.value * (1.0 + 1e-12));
    }
}

#[test]
fn sweep_60_to_100_rad_s_is_near_the_best_known_values_for_any_chunking() {
    let (cl, s, grid) = closed_loop();
    let ev = FrequencyEvaluator::new(&cl);
    let omegas: Vec<f64> = grid
        .into_iter()
        .filter(|w| (60.0..=100.0).contains(w))
        .collect();
    let sweeps: Vec<_> = [1, 3, 8]
        .iter()
        .map(|&chunk| {
            let opts = SweepOptions {
                chunk,
                peak_iterations: 0,
                jump_points: 0,
                ..SweepOptions::default()
            };
            mu_sweep(&cl, &s, &omegas, &opts).unwrap()
        })
        .collect();
    let (mut worst, mut worst_at) = (0.0f64, 0.0);
    for (k, &w) in omegas.iter().enumerate() {
        let m = ev.eval(w).unwrap();
        let (best, lower) = best_known(
            &mu_bounds(&m, &s, &long_options()).unwrap(),
            &mu_bounds(&m, &s, &long_options_2()).unwrap(),
        );
        for sw in &sweeps {
            assert_eq!(sw.omega[k], w);
            assert!(sw.certified[k]);
            assert!(sw.upper[k] >= lower * (1.0 - 1e-12), "{w}");
            if sw.upper[k] / best - 1.0 > worst {
                worst = sw.upper[k] / best - 1.0;
                worst_at = w;
            }
            assert!(sw.upper[k] <= best * 1.01, "{w}: {} vs {best}", sw.upper[k]);
            let r = sw.upper[k] / sweeps[0].upper[k] - 1.0;
            assert!(
                r.abs() <= 1e-2,
                "{w}: chunking changes the bound by {r:.2e}"
            );
        }
    }
    eprintln!("largest excess over the best known value: {worst:.2e} at {worst_at:.4} rad/s");
    // With the default refinement the peak of the upper bound meets the peak lower bound.
    let sw = mu_sweep(&cl, &s, &omegas, &SweepOptions::default()).unwrap();
    let (wu, pu) = sw.peak_upper();
    let (wl, pl) = sw.peak_lower();
    eprintln!("peak upper {pu:.6} at {wu:.3}, peak lower {pl:.6} at {wl:.3}");
    assert!(sw.certified.iter().all(|&c| c));
    assert!(pu <= pl * 1.01 && pl <= pu * (1.0 + 1e-9));
}
