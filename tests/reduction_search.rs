//! Controller order search on the paper's plants with synthetic controllers whose Hankel
//! singular values have a known small tail.

use nalgebra::DMatrix;
use suspmu::analysis::mu::{mu_sweep, SweepOptions};
use suspmu::app::design::Models;
use suspmu::config::{load, ReductionSpec, Spec};
use suspmu::lti::StateSpace;
use suspmu::plant::GeneralizedPlant;
use suspmu::reduce::order_search::{
    order_search, order_search_admissible, Criterion, OrderSearchSettings, ReductionError,
    ReductionOutcome, ReductionStatus, Verdict,
};
use suspmu::reduce::Method;
use suspmu::rng::SplitMix64;
use suspmu::synth::hinf::{hinfsyn, HinfOptions};

/// Size of the padding added to the H∞ controller, and its coupling.
const PAD_STATES: usize = 4;
const PAD_GAIN: f64 = 1e-4;

fn setup() -> (Spec, Models) {
    let (_, spec) = load(None, &[]).unwrap();
    let models = suspmu::app::design::build_models(&spec).unwrap();
    (spec, models)
}

/// The central H∞ controller of `p` plus a stable 4-state system coupled by 1e-4 at
/// input and output: its Hankel singular values are below 1e-8, a tail that any
/// reduction must remove without changing the closed loop.
fn padded_controller(p: &GeneralizedPlant) -> (StateSpace, StateSpace) {
    let k0 = hinfsyn(p.plant.plant(), &HinfOptions::default())
        .unwrap()
        .controller;
    let mut r = SplitMix64::new(11);
    let pad = StateSpace::new(
        DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[
            -3.0, -5.0, -7.0, -11.0,
        ])),
        DMatrix::from_fn(PAD_STATES, 2, |_, _| PAD_GAIN * r.normal()),
        DMatrix::from_fn(2, PAD_STATES, |_, _| PAD_GAIN * r.normal()),
        DMatrix::zeros(2, 2),
    )
    .unwrap();
    let k = k0.parallel(&pad).unwrap();
    (k0, k)
}

fn full_mu(p: &GeneralizedPlant, k: &StateSpace, omegas: &[f64]) -> f64 {
    let cl = p.plant.sys().lft_lower(k).unwrap();
    let opts = SweepOptions {
        lower: false,
        ..SweepOptions::default()
    };
    mu_sweep(&cl, p.plant.blocks(), omegas, &opts)
        .unwrap()
        .peak_upper()
        .1
}

/// Identities every outcome must satisfy, whatever the plant.
fn check_rows(out: &ReductionOutcome, k: &StateSpace) {
    assert_eq!(out.full_order, k.nstates());
    let mut last = 0;
    for row in &out.rows {
        assert!(row.order >= last, "orders go up");
        last = row.order;
        assert!(row.reduced_order <= row.order.max(out.n_unstable));
        if let Some(e) = row.hinf_error {
            // ‖K − K_r‖∞ ≤ a-priori bound (2 Σ tail for BT, Σ tail for Hankel-norm).
            assert!(
                e <= row.error_bound * (1.0 + 1e-6) + 1e-12 * out.hsv[0],
                "order {} {:?}: error {e} above bound {}",
                row.order,
                row.method,
                row.error_bound
            );
        }
        if !row.stable {
            assert!(row.mu_rp.is_none() && row.mu_np.is_none());
        }
        if let (Some(rp), Some(np), true) = (row.mu_rp, row.mu_np, row.mu_rp_complete) {
            // μ_RP ≥ μ_NP at every frequency of the search grid (sub-structure bound).
            assert!(rp >= np * (1.0 - 1e-6), "rp {rp} < np {np}");
        }
    }
    let accepted = out
        .rows
        .iter()
        .filter(|r| r.verdict == Verdict::Accepted)
        .count();
    assert_eq!(accepted, usize::from(out.chosen.is_some()));
}

#[test]
fn complex_design_keeps_robust_performance_below_the_target() {
    let (spec, models) = setup();
    let p = &models.plant_complex;
    let omegas = spec.synthesis.grid.omegas();
    let (k0, k) = padded_controller(p);
    let full = full_mu(p, &k, &omegas);
    assert!(full < 1.0, "the H-infinity controller reaches RP: {full}");
    let out = order_search(p, &k, full, &spec.reduction, &omegas, 1.0).unwrap();
    check_rows(&out, &k);
    assert_eq!(out.status, ReductionStatus::Found);
    assert_eq!(out.criterion, Criterion::BelowTarget { target: 1.0 });
    // The padding's Hankel singular values are the tail.
    let tail: f64 = out.hsv[k0.nstates()..].iter().sum();
    assert!(tail < 1e-7 * out.hsv[0], "tail {tail}");
    let c = out.chosen.as_ref().unwrap();
    assert!(c.order <= k0.nstates());
    assert!(c.verification.mu_rp < 1.0);
    // Independent re-check of the exported controller: stable loop, μ below the target,
    // and the reported figure reproduced.
    let cl = p.plant.sys().lft_lower(&c.controller).unwrap();
    assert!(cl.spectral_abscissa() < 0.0);
    // The verification runs on the final analysis' frequencies: the grid, ω = 0 and the
    // closed loop's pole frequencies.
    let w = suspmu::analysis::robust::analysis_omegas(&omegas, &cl);
    assert!(w.len() > omegas.len() && w[0] == 0.0);
    let again = full_mu(p, &c.controller, &w);
    assert!(again < 1.0);
    assert!((again - c.verification.mu_rp).abs() <= 1e-9 * again);
    assert!(c.verification.mu_np <= c.verification.mu_rp * (1.0 + 1e-6));
    assert!(c.verification.mu_rs <= c.verification.mu_rp * (1.0 + 1e-6));
    let csv = suspmu::app::design::reduction_csv(&out);
    assert!(csv.starts_with("order,method,"));
    assert_eq!(csv.lines().count(), out.rows.len() + 1);
    for line in csv.lines().skip(1) {
        for field in line.split(',') {
            if let Ok(v) = field.parse::<f64>() {
                assert!(v.is_finite(), "{line}");
            }
        }
    }
    let summary = serde_json::to_value(out.summary()).unwrap();
    assert_eq!(summary["order"], c.order);
}

#[test]
fn mixed_design_stays_within_two_percent_of_the_full_order() {
    let (spec, models) = setup();
    let p = &models.plant_mixed;
    let omegas = spec.synthesis.grid.omegas();
    let (k0, k) = padded_controller(p);
    let full = full_mu(p, &k, &omegas);
    assert!(full > 1.0, "mixed RP is out of reach: {full}");
    let out = order_search(p, &k, full, &spec.reduction, &omegas, 1.0).unwrap();
    check_rows(&out, &k);
    match out.criterion {
        Criterion::WithinFullOrder {
            full_mu_peak,
            bound,
        } => {
            assert_eq!(full_mu_peak, full);
            assert!((bound - 1.02 * full).abs() <= 1e-12 * full);
        }
        other => panic!("expected the relative criterion, got {other:?}"),
    }
    assert_eq!(out.status, ReductionStatus::Found);
    let c = out.chosen.as_ref().unwrap();
    assert!(
        c.order <= k0.nstates(),
        "the padding is removed: {}",
        c.order
    );
    let again = full_mu(p, &c.controller, &omegas);
    assert!(again <= 1.02 * full, "{again} vs {full}");
    // Every order below the chosen one failed for every method.
    for row in out.rows.iter().filter(|r| r.order < c.order) {
        assert!(
            !matches!(row.verdict, Verdict::Accepted | Verdict::SearchPassed),
            "{row:?}"
        );
    }
}

/// The admissibility check (in `design`: the sampled flexible vehicles) runs on every
/// stable candidate whose μ_NP passes and before its μ_RP bounds: a rejected candidate has
/// no μ_RP, is never chosen, and the search goes on to the next order.
#[test]
fn inadmissible_candidates_cost_no_mu_bounds_and_are_never_chosen() {
    let (spec, models) = setup();
    let p = &models.plant_complex;
    let omegas = spec.synthesis.grid.omegas();
    let (_, k) = padded_controller(p);
    let full = full_mu(p, &k, &omegas);
    let free = order_search(p, &k, full, &spec.reduction, &omegas, 1.0).unwrap();
    let r0 = free.chosen.as_ref().unwrap().order;
    let calls = std::cell::RefCell::new(Vec::new());
    let admissible = |kr: &StateSpace| {
        calls.borrow_mut().push(kr.nstates());
        if kr.nstates() <= r0 {
            Err(format!("order {} rejected", kr.nstates()))
        } else {
            Ok(())
        }
    };
    let out = order_search_admissible(
        p,
        &k,
        full,
        &spec.reduction,
        &omegas,
        1.0,
        &OrderSearchSettings::default(),
        &admissible,
    )
    .unwrap();
    check_rows(&out, &k);
    let rejected: Vec<_> = out
        .rows
        .iter()
        .filter(|r| matches!(r.verdict, Verdict::Inadmissible(_)))
        .collect();
    assert!(!rejected.is_empty(), "{:?}", out.rows);
    for row in &rejected {
        assert!(row.reduced_order <= r0, "{row:?}");
        assert!(row.stable && row.mu_np.is_some(), "{row:?}");
        assert!(row.mu_rp.is_none() && row.mu_rs.is_none(), "{row:?}");
    }
    // Called once per stable candidate whose μ_NP passed, and never on another one.
    let past_np = out
        .rows
        .iter()
        .filter(|r| r.stable && r.verdict != Verdict::NominalPerformance)
        .filter(|r| !matches!(r.verdict, Verdict::Failed(_)))
        .count();
    assert_eq!(calls.borrow().len(), past_np);
    if let Some(c) = &out.chosen {
        assert!(c.order > r0, "chose an inadmissible order {}", c.order);
    }
}

#[test]
fn a_fixed_order_tries_only_that_order() {
    let (spec, models) = setup();
    let p = &models.plant_complex;
    let omegas = spec.synthesis.grid.omegas();
    let (_, k) = padded_controller(p);
    let full = full_mu(p, &k, &omegas);
    let fixed = ReductionSpec {
        methods: vec![Method::Hankel],
        max_order: 20,
        order: Some(6),
    };
    let out = order_search(p, &k, full, &fixed, &omegas, 1.0).unwrap();
    check_rows(&out, &k);
    assert_eq!(out.rows.len(), 1);
    assert_eq!(out.rows[0].order, 6);
    match out.status {
        ReductionStatus::Found => {
            assert!(out.chosen.as_ref().unwrap().verification.mu_rp < 1.0)
        }
        ReductionStatus::FixedOrderMissesCriterion => {
            assert!(out.chosen.as_ref().unwrap().verification.mu_rp >= 1.0)
        }
        ReductionStatus::NoOrderFound | ReductionStatus::TimeLimit => {
            assert!(out.chosen.is_none())
        }
    }
}

#[test]
fn bad_input_is_an_error() {
    let (spec, models) = setup();
    let p = &models.plant_complex;
    let omegas = spec.synthesis.grid.omegas();
    let (_, k) = padded_controller(p);
    let wide = StateSpace::gain(DMatrix::zeros(2, 3));
    assert!(matches!(
        order_search(p, &wide, 0.7, &spec.reduction, &omegas, 1.0),
        Err(ReductionError::ControllerShape { .. })
    ));
    assert!(matches!(
        order_search(p, &k, f64::NAN, &spec.reduction, &omegas, 1.0),
        Err(ReductionError::InvalidBound { .. })
    ));
    assert!(matches!(
        order_search(p, &k, 0.7, &spec.reduction, &[1.0], 1.0),
        Err(ReductionError::InvalidGrid(_))
    ));
    // A controller with a pole at +1 barely coupled to the plant leaves it unstable.
    let bad = StateSpace::new(
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::from_row_slice(1, 2, &[1e-6, 0.0]),
        DMatrix::from_row_slice(2, 1, &[1e-6, 0.0]),
        DMatrix::zeros(2, 2),
    )
    .unwrap();
    assert!(matches!(
        order_search(p, &bad, 0.7, &spec.reduction, &omegas, 1.0),
        Err(ReductionError::FullOrderUnstable { .. })
    ));
}
