//! Unit tests of the H∞ synthesis: assumptions, normalization and small plants.

use super::*;
use crate::testkit::random_plant;

/// `sys` with its last `n_meas` outputs measured and last `n_ctrl` inputs controlled.
fn part(sys: &StateSpace, n_meas: usize, n_ctrl: usize) -> Partitioned {
    Partitioned::new(sys.clone(), n_meas, n_ctrl).unwrap()
}

const DIMS: (usize, usize, usize, usize) = (3, 2, 3, 2);

fn verify(plant: &StateSpace, sol: &HinfSolution) {
    let cl = plant.lft_lower(&sol.controller).unwrap();
    assert!(cl.spectral_abscissa() < 0.0);
    let norm = hinf_norm(&cl).unwrap().value;
    assert!(norm <= sol.gamma_controller * (1.0 + 1e-6));
    assert!(sol.gamma_low <= sol.gamma && sol.gamma <= sol.gamma_controller);
}

#[test]
fn random_plants_are_solved_and_verified() {
    for seed in 0..6u64 {
        let plant = random_plant(seed, 5 + seed as usize, DIMS, seed % 2 == 0, seed % 3 == 0);
        let sol = hinfsyn(&part(&plant, 2, 2), &HinfOptions::default()).unwrap();
        assert_eq!(sol.status, HinfStatus::Converged);
        assert!(sol.gamma / sol.gamma_low - 1.0 <= 1e-4);
        verify(&plant, &sol);
        // The optimum is attained from above: the closed loop cannot beat gamma_low.
        assert!(sol.closed_loop_norm >= sol.gamma_low * (1.0 - 1e-6));
    }
}

#[test]
fn d22_and_input_scaling_do_not_change_gamma() {
    let p0 = random_plant(21, 7, DIMS, true, false);
    let g0 = hinfsyn(&part(&p0, 2, 2), &HinfOptions::default())
        .unwrap()
        .gamma;
    // Loop shifting: D22 leaves the achievable performance unchanged.
    let mut p1 = p0.clone();
    p1.d[(3, 3)] = 0.7;
    p1.d[(4, 4)] = -1.3;
    p1.d[(3, 4)] = 0.4;
    let s1 = hinfsyn(&part(&p1, 2, 2), &HinfOptions::default()).unwrap();
    verify(&p1, &s1);
    // Rescaling a control and a measurement channel changes nothing either.
    let mut p2 = p0.clone();
    p2.b.column_mut(3).scale_mut(5.0);
    p2.d.column_mut(3).scale_mut(5.0);
    p2.c.row_mut(4).scale_mut(0.1);
    p2.d.row_mut(4).scale_mut(0.1);
    let s2 = hinfsyn(&part(&p2, 2, 2), &HinfOptions::default()).unwrap();
    verify(&p2, &s2);
    for g in [s1.gamma, s2.gamma] {
        assert!((g - g0).abs() <= 2e-4 * g0, "{g} vs {g0}");
    }
}

#[test]
fn static_plant_is_a_named_error_not_a_panic() {
    let p = StateSpace::gain(DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 0.0]));
    assert!(matches!(
        hinfsyn(&part(&p, 1, 1), &HinfOptions::default()),
        Err(HinfError::Dimension(_))
    ));
}

#[test]
fn fixed_gamma_controller() {
    let plant = random_plant(3, 6, DIMS, true, true);
    let opt = hinfsyn(&part(&plant, 2, 2), &HinfOptions::default()).unwrap();
    let at = hinf_controller_at(&part(&plant, 2, 2), 1.5 * opt.gamma).unwrap();
    assert_eq!(at.status, HinfStatus::FixedGamma);
    verify(&plant, &at);
    assert!(matches!(
        hinf_controller_at(&part(&plant, 2, 2), 0.99 * opt.gamma_low),
        Err(HinfError::GammaInfeasible { .. })
    ));
}

/// Isolates the last state: row and column `n − 1` of `A` vanish except the diagonal.
fn isolate_last(plant: &mut StateSpace, pole: f64) {
    let n = plant.nstates();
    for j in 0..n {
        plant.a[(n - 1, j)] = 0.0;
        plant.a[(j, n - 1)] = 0.0;
    }
    plant.a[(n - 1, n - 1)] = pole;
}

#[test]
fn each_violated_assumption_has_its_error() {
    let opts = HinfOptions::default();
    for seed in 0..3u64 {
        let base = random_plant(100 + seed, 6, DIMS, seed == 1, seed == 2);
        let (m1, p1, n) = (3, 3, 6);
        // D12 = 0: the control is not penalized.
        let mut p = base.clone();
        p.d.view_mut((0, m1), (p1, 2)).fill(0.0);
        assert!(matches!(
            hinfsyn(&part(&p, 2, 2), &opts),
            Err(HinfError::D12RankDeficient { rank: 0, .. })
        ));
        // D21 of rank 1.
        let mut p = base.clone();
        let row = p.d.view((p1, 0), (1, m1)).into_owned();
        p.d.view_mut((p1 + 1, 0), (1, m1)).copy_from(&(row * 2.0));
        assert!(matches!(
            hinfsyn(&part(&p, 2, 2), &opts),
            Err(HinfError::D21RankDeficient { rank: 1, .. })
        ));
        // Unstable mode that the controls cannot reach.
        let mut p = base.clone();
        isolate_last(&mut p, 0.5);
        p.b.view_mut((n - 1, m1), (1, 2)).fill(0.0);
        assert!(matches!(
            hinfsyn(&part(&p, 2, 2), &opts),
            Err(HinfError::NotStabilizable { .. })
        ));
        // Unstable mode that the measurements do not see.
        let mut p = base.clone();
        isolate_last(&mut p, 0.5);
        p.c.view_mut((p1, n - 1), (2, 1)).fill(0.0);
        assert!(matches!(
            hinfsyn(&part(&p, 2, 2), &opts),
            Err(HinfError::NotDetectable { .. })
        ));
        // Integrator invisible in z (but controllable and measured): P12 zero at s = 0.
        let mut p = base.clone();
        isolate_last(&mut p, 0.0);
        p.c.view_mut((0, n - 1), (p1, 1)).fill(0.0);
        assert!(matches!(
            hinfsyn(&part(&p, 2, 2), &opts),
            Err(HinfError::P12JwAxisZero)
        ));
        // Integrator not driven by w (but controllable and measured): P21 zero at s = 0.
        let mut p = base.clone();
        isolate_last(&mut p, 0.0);
        p.b.view_mut((n - 1, 0), (1, m1)).fill(0.0);
        assert!(matches!(
            hinfsyn(&part(&p, 2, 2), &opts),
            Err(HinfError::P21JwAxisZero)
        ));
        // A γ ceiling below the optimum.
        let tiny = HinfOptions {
            gamma_max: 1e-3,
            ..HinfOptions::default()
        };
        assert!(matches!(
            hinfsyn(&part(&base, 2, 2), &tiny),
            Err(HinfError::Infeasible { .. })
        ));
        // Bad partition and bad options.
        assert!(matches!(
            Partitioned::new(base.clone(), 9, 2),
            Err(LtiError::Partition { n_meas: 9, .. })
        ));
        let bad = HinfOptions {
            tol: 0.0,
            ..HinfOptions::default()
        };
        assert!(matches!(
            hinfsyn(&part(&base, 2, 2), &bad),
            Err(HinfError::InvalidOption(_))
        ));
    }
}

/// [`gamma_feasible`] brackets the optimum as [`hinfsyn`] does: it never accepts a level
/// below the proven `γ_low`, it accepts one just above the measured closed-loop
/// norm, and on a plant scaled so that the test passes at `γ_t = 1/((1 + F)(1 +
/// tol))` the synthesis ends with `‖F_l(P, K)‖∞ ≤ 1` (the β search's contract).
#[test]
fn gamma_feasible_brackets_the_optimum() {
    let opts = HinfOptions::default();
    let gamma_t = 1.0 / ((1.0 + opts.backoff) * (1.0 + opts.tol));
    for seed in 0..6u64 {
        let plant = random_plant(
            seed + 40,
            5 + seed as usize,
            DIMS,
            seed % 2 == 0,
            seed % 3 == 1,
        );
        let p = part(&plant, 2, 2);
        let sol = hinfsyn(&p, &opts).unwrap();
        assert!(!gamma_feasible(&p, sol.gamma_low * (1.0 - 1e-3)).unwrap());
        assert!(gamma_feasible(&p, sol.closed_loop_norm * (1.0 + 1e-3)).unwrap());
        // Performance outputs scaled by c scale the optimum by c.
        let c = gamma_t / (sol.closed_loop_norm * (1.0 + 1e-3));
        let mut scaled = plant.clone();
        let p1 = DIMS.2;
        for i in 0..p1 {
            scaled.c.row_mut(i).scale_mut(c);
            scaled.d.row_mut(i).scale_mut(c);
        }
        let ps = part(&scaled, 2, 2);
        assert!(gamma_feasible(&ps, gamma_t).unwrap(), "seed {seed}");
        let s2 = hinfsyn(&ps, &opts).unwrap();
        assert!(
            s2.closed_loop_norm <= 1.0,
            "seed {seed}: {}",
            s2.closed_loop_norm
        );
    }
    assert!(gamma_feasible(
        &part(&random_plant(1, 4, DIMS, false, false), 2, 2),
        f64::NAN
    )
    .is_err());
}

/// The Y Hamiltonian of a plant with a hidden stable mode at `s = −10⁻⁴`
/// (`tests/data/hinf/hidden_mode_dgk_smd_n20`, with the mode kept) puts a nearly defective
/// pair within `axis_tol·‖H‖` of the axis at γ = 1.07 and 1.117, where SLICOT certifies
/// γ_opt ≤ 0.81: the Schur solve's verdict is not a proof of infeasibility, and the
/// sign-function retry (`linalg::care_sign`, certified by Newton's method) finds the
/// stabilizing solution, so each γ passes its test, as SLICOT's bound says it must.
#[test]
fn hidden_mode_pair_is_not_a_proof() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/hinf/hidden_mode_dgk_smd_n20.json"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let matrix = |key: &str| {
        let rows: Vec<Vec<f64>> = serde_json::from_value(v[key].clone()).unwrap();
        DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
    };
    let sys = StateSpace::new(matrix("a"), matrix("b"), matrix("c"), matrix("d")).unwrap();
    let count = |key: &str| v[key].as_u64().unwrap() as usize;
    let np = normalize(&sys, count("n_meas"), count("n_ctrl")).unwrap();
    for gamma in [1.0699, 1.1173, 1.1417] {
        if let Err(r) = np.test(gamma, &gamma_test_care()) {
            panic!("gamma {gamma} (above SLICOT's certified 0.81) rejected: {r:?}");
        }
    }
}
