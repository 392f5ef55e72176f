//! Reduction kernels against SLICOT reference data (tests/data/reduce, provenance in
//! tests/data/REFERENCE_PROVENANCE.md: AB09AD balanced truncation and optimal
//! Hankel-norm approximation through slycot) and against the theory's identities:
//! ‖G − G_r‖∞ ≤ 2 Σ_{i>r} σ_i (balanced), ‖G − G_r‖_H = σ_{r+1} and
//! σ_{r+1} ≤ ‖G − G_r‖∞ ≤ Σ_{i>r} σ_i (Hankel), stability of G_r, and the unstable part
//! kept exactly.

use nalgebra::DMatrix;
use serde_json::Value;
use suspmu::lti::{StateSpace, DEFAULT_STABILITY_MARGIN};
use suspmu::reduce::{
    balanced_truncation, difference, hankel_norm_approx, hankel_singular_values, hinf_error,
    stable_antistable_split, sweep_hinf_norm, ErrorSweep, ReduceError, Reduced, Reducer,
    SweepSettings,
};
use suspmu::rng::SplitMix64;
use suspmu::testkit;

struct Case {
    sys: StateSpace,
    reference: Value,
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows = v.as_array().expect("matrix rows");
    let nr = rows.len();
    let nc = rows.first().map_or(0, |r| r.as_array().expect("row").len());
    DMatrix::from_fn(nr, nc, |i, j| rows[i][j].as_f64().expect("number"))
}

fn load(name: &str) -> Case {
    let path = format!(
        "{}/tests/data/reduce/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).expect("reference file");
    let v: Value = serde_json::from_str(&text).expect("json");
    let sys = StateSpace::new(
        matrix(&v["a"]),
        matrix(&v["b"]),
        matrix(&v["c"]),
        matrix(&v["d"]),
    )
    .expect("realization");
    Case {
        sys,
        reference: v["reference"].clone(),
    }
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn hinf(sys: &StateSpace) -> f64 {
    sweep_hinf_norm(sys, &SweepSettings::default())
        .unwrap()
        .norm
}

/// Hankel norm `σ_1` of the stable error system `G − G_r`.
fn hankel_norm(sys: &StateSpace) -> f64 {
    hankel_singular_values(sys).unwrap()[0]
}

fn check_case(name: &str) {
    let case = load(name);
    let refs = &case.reference;
    let hsv_ref = floats(&refs["hankel_singular_values"]);
    let hsv = hankel_singular_values(&case.sys).unwrap();
    assert_eq!(hsv.len(), hsv_ref.len());
    let s1 = hsv_ref[0];
    for (i, (a, b)) in hsv.iter().zip(&hsv_ref).enumerate() {
        // 1e-8 relative for every value above 1e-4·σ_1, and 1e-8·σ_1 absolute for all:
        // the Gramian eigen-factors of `linalg` resolve small σ_i only to about
        // eps·‖Wc‖‖Wo‖/σ_i (Hammarling's Cholesky factors would do better).
        let tol = if *b >= 1e-4 * s1 { 1e-8 * b } else { 1e-8 * s1 };
        assert!(
            (a - b).abs() <= tol,
            "{name}: σ_{} = {a:e} vs SLICOT {b:e}",
            i + 1
        );
    }
    let norm_ref = refs["hinf_norm"].as_f64().unwrap();
    let norm = hinf(&case.sys);
    assert!(
        (norm - norm_ref).abs() <= 1e-10 * norm_ref,
        "{name}: ‖G‖∞ {norm} vs {norm_ref}"
    );

    for order in refs["orders"].as_array().unwrap() {
        let r = order["r"].as_u64().unwrap() as usize;
        let bt = balanced_truncation(&case.sys, r).unwrap();
        check_reduced(&bt, r);
        let bounds = floats(&order["balanced_error_bounds"]);
        assert!((bt.lower_bound - bounds[0]).abs() <= 1e-8 * bounds[0]);
        assert!((bt.error_bound - bounds[1]).abs() <= 1e-8 * bounds[1]);
        let err = hinf(&difference(&case.sys, &bt.sys).unwrap());
        let err_ref = order["balanced_hinf_error"].as_f64().unwrap();
        assert!(
            (err - err_ref).abs() <= 1e-10 * err_ref,
            "{name} r={r}: balanced error {err} vs SLICOT {err_ref}"
        );
        assert!(err <= bt.error_bound && err >= bt.lower_bound - 1e-10 * norm);
        // The certified norm (Bruinsma–Steinbuch) and the cached error sweep (one G, many
        // G_r) agree with the direct sweep.
        let certified = hinf_error(&case.sys, &bt).unwrap();
        assert!(
            (certified - err).abs() <= 2e-9 * err,
            "{certified} vs {err}"
        );
        let cached = ErrorSweep::new(&case.sys, &SweepSettings::default())
            .unwrap()
            .error(&bt.sys)
            .unwrap()
            .norm;
        assert!((cached - err).abs() <= 1e-10 * norm, "{cached} vs {err}");

        let hk = hankel_norm_approx(&case.sys, r).unwrap();
        check_reduced(&hk, r);
        let bounds = floats(&order["hankel_error_bounds"]);
        assert!((hk.lower_bound - bounds[0]).abs() <= 1e-8 * bounds[0]);
        // Σ_{i>r} σ_i, plus twice the values below the 1e-8·σ_1 resolution that the
        // construction truncates (each below 1e-8·σ_1, at most n of them).
        let slack = 2.0 * hsv.len() as f64 * 1e-8 * s1;
        assert!(
            hk.error_bound >= bounds[1] * (1.0 - 1e-8)
                && hk.error_bound <= bounds[1] * (1.0 + 1e-8) + slack,
            "{} vs {}",
            hk.error_bound,
            bounds[1]
        );
        let e = difference(&case.sys, &hk.sys).unwrap();
        let hn = hankel_norm(&e);
        let hn_ref = order["hankel_norm_error"].as_f64().unwrap();
        assert!(
            (hn - hn_ref).abs() <= 1e-9 * hn_ref,
            "{name} r={r}: Hankel-norm error {hn} vs SLICOT {hn_ref}"
        );
        let err = hinf(&e);
        assert!(
            err >= hk.lower_bound - 1e-10 * norm && err <= hk.error_bound + 1e-10 * norm,
            "{name} r={r}: Hankel H∞ error {err} outside [{}, {}]",
            hk.lower_bound,
            hk.error_bound
        );
    }
}

fn check_reduced(red: &Reduced, r: usize) {
    assert_eq!(red.order, r);
    assert_eq!(red.sys.nstates(), r);
    assert!(red.sys.is_stable(0.0), "reduced model unstable");
}

#[test]
fn slicot_n20_siso() {
    check_case("n20_siso");
}

#[test]
fn slicot_n50_3x2() {
    check_case("n50_3x2");
}

/// A random stable system with spectral abscissa `−0.3` and a Gaussian `D`.
fn random_stable(seed: u64, n: usize, m: usize, p: usize) -> StateSpace {
    testkit::stable_system(&mut SplitMix64::new(seed), n, m, p, 0.3, 1.0)
}

#[test]
fn error_identities_on_random_systems_for_every_order() {
    for (seed, n, m, p) in [(1u64, 8usize, 1usize, 1usize), (2, 10, 2, 3), (3, 9, 3, 2)] {
        let sys = random_stable(seed, n, m, p);
        let hsv = hankel_singular_values(&sys).unwrap();
        // Error systems are differences of O(‖G‖∞) responses: rounding is absolute.
        let tol = 1e-10 * hinf(&sys);
        for r in 0..n {
            let tail: f64 = hsv[r..].iter().sum();
            let bt = balanced_truncation(&sys, r).unwrap();
            check_reduced(&bt, r);
            let err = hinf(&difference(&sys, &bt.sys).unwrap());
            assert!(
                err <= 2.0 * tail + tol,
                "seed {seed} r {r}: BT {err} > 2Σ {tail}"
            );
            assert!(err >= hsv[r] - tol);

            let hk = hankel_norm_approx(&sys, r).unwrap();
            check_reduced(&hk, r);
            let e = difference(&sys, &hk.sys).unwrap();
            let err = hinf(&e);
            assert!(
                err >= hsv[r] - tol && err <= tail + tol,
                "seed {seed} r {r}: Hankel H∞ error {err} outside [{}, {tail}]",
                hsv[r]
            );
            // ‖E‖_H = σ_{r+1}, measured by the Hankel singular values of the (n + r)-state
            // error system, which the Gramian eigen-factors resolve to about 1e-8·σ_1.
            let hn = hankel_norm(&e);
            assert!(
                (hn - hsv[r]).abs() <= 5e-8 * hsv[0],
                "seed {seed} r {r}: ‖E‖_H {hn} vs σ_(r+1) {}",
                hsv[r]
            );
        }
    }
}

#[test]
fn unstable_part_is_kept_and_only_the_stable_part_reduced() {
    // G = G_s (stable, 10 states) + G_u (2 antistable states).
    let gs = random_stable(11, 10, 2, 2);
    let gu = StateSpace::new(
        DMatrix::from_row_slice(2, 2, &[0.5, 2.0, -2.0, 0.5]),
        DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.3, 1.0]),
        DMatrix::from_row_slice(2, 2, &[1.0, -0.4, 0.0, 0.7]),
        DMatrix::zeros(2, 2),
    )
    .unwrap();
    let g = gs.parallel(&gu).unwrap();
    let split = stable_antistable_split(&g, DEFAULT_STABILITY_MARGIN).unwrap();
    assert_eq!(split.unstable.nstates(), 2);
    let hsv_s = hankel_singular_values(&gs).unwrap();
    let r = 6;
    for red in [
        balanced_truncation(&g, r).unwrap(),
        hankel_norm_approx(&g, r).unwrap(),
    ] {
        assert_eq!(red.order, r);
        assert_eq!(red.n_unstable, 2);
        let unstable = red.sys.poles().iter().filter(|l| l.re > 0.0).count();
        assert_eq!(unstable, 2);
        for (a, b) in red.hsv.iter().zip(&hsv_s) {
            assert!((a - b).abs() <= 1e-9 * hsv_s[0]);
        }
        // The error G − G_r is stable: the antistable parts cancel exactly.
        let e = difference(&g, &red.sys).unwrap();
        let es = stable_antistable_split(&e, 1e-7).unwrap();
        let residual = hinf(&es.unstable);
        assert!(
            residual <= 1e-9 * hinf(&es.stable),
            "antistable residue {residual:e}"
        );
        let err = hinf(&es.stable);
        assert!(err <= red.error_bound * (1.0 + 1e-9) && err >= red.lower_bound * (1.0 - 1e-9));
    }
    assert!(matches!(
        balanced_truncation(&g, 1),
        Err(ReduceError::OrderBelowUnstable {
            order: 1,
            unstable: 2
        })
    ));
}

#[test]
fn full_order_returns_the_system() {
    let sys = random_stable(5, 6, 1, 2);
    let red = balanced_truncation(&sys, 6).unwrap();
    assert_eq!(red.sys, sys);
    assert_eq!(red.error_bound, 0.0);
    let red = hankel_norm_approx(&sys, 9).unwrap();
    assert_eq!(red.sys, sys);
}

#[test]
fn order_search_on_a_68_state_system_with_one_reducer() {
    // The size of the paper's mixed-μ controller: every order 1..=20 by both methods from
    // one balancing, errors within the bounds, models stable.
    let sys = random_stable(68, 68, 2, 2);
    let reducer = Reducer::new(&sys).unwrap();
    let hsv = reducer.hsv().to_vec();
    let sweep = ErrorSweep::new(&sys, &SweepSettings::default()).unwrap();
    let tol = 1e-10 * hinf(&sys);
    #[allow(clippy::needless_range_loop)]
    for r in 1..=20 {
        for red in [
            reducer.balanced_truncation(r).unwrap(),
            reducer.hankel_norm_approx(r).unwrap(),
        ] {
            check_reduced(&red, r);
            let err = sweep.error(&red.sys).unwrap().norm;
            assert!(
                err >= hsv[r] - tol && err <= red.error_bound + tol,
                "{:?} r {r}: {err} outside [{}, {}]",
                red.method,
                hsv[r],
                red.error_bound
            );
        }
    }
}

#[test]
fn repeated_hankel_singular_values() {
    // diag(g, g): every Hankel singular value is double. Hankel-norm approximation of
    // order 3 (σ_3 = σ_4) falls back to order 2 with error σ_3, and order 2 removes the
    // pair σ_3 = σ_4 with the multiple-value formulas (U from a pseudo-inverse).
    let g = random_stable(21, 5, 1, 1);
    let gg = g.append(&g);
    let hsv = hankel_singular_values(&gg).unwrap();
    for i in 0..5 {
        assert!((hsv[2 * i] - hsv[2 * i + 1]).abs() <= 1e-12 * hsv[0]);
    }
    let tol = 1e-10 * hinf(&gg);
    let red3 = hankel_norm_approx(&gg, 3).unwrap();
    assert_eq!(red3.order, 2);
    for red in [red3, hankel_norm_approx(&gg, 2).unwrap()] {
        assert_eq!(red.sys.nstates(), 2);
        assert!(red.sys.is_stable(0.0));
        let e = difference(&gg, &red.sys).unwrap();
        let err = hinf(&e);
        assert!(err >= hsv[2] - tol && err <= red.error_bound + tol, "{err}");
        let hn = hankel_norm(&e);
        assert!((hn - hsv[2]).abs() <= 5e-8 * hsv[0], "{hn} vs {}", hsv[2]);
    }
    // Balanced truncation keeps the requested order; its bound holds.
    let bt = balanced_truncation(&gg, 4).unwrap();
    assert_eq!(bt.order, 4);
    assert!(hinf(&difference(&gg, &bt.sys).unwrap()) <= bt.error_bound + tol);
}

#[test]
fn integrator_is_kept_in_the_antistable_part() {
    // A pole at s = 0 (integral action in a controller) is not reduced: it lands in the
    // kept part, and the reduced model still has it.
    let gs = random_stable(31, 8, 1, 1);
    let integ = StateSpace::new(
        DMatrix::zeros(1, 1),
        DMatrix::from_element(1, 1, 1.0),
        DMatrix::from_element(1, 1, 2.0),
        DMatrix::zeros(1, 1),
    )
    .unwrap();
    let g = gs.parallel(&integ).unwrap();
    let hsv = hankel_singular_values(&gs).unwrap();
    for red in [
        balanced_truncation(&g, 4).unwrap(),
        hankel_norm_approx(&g, 4).unwrap(),
    ] {
        assert_eq!(red.n_unstable, 1);
        assert_eq!(red.order, 4);
        assert!(red.sys.poles().iter().any(|l| l.norm() <= 1e-12));
        assert!(red.stable.is_stable(0.0));
        let err = hinf_error(&g, &red).unwrap();
        let tol = 1e-10 * hinf(&gs);
        assert!(err >= hsv[3] - tol && err <= red.error_bound + tol, "{err}");
    }
}
