//! Vehicle models and the generalized plant of Fig. 3: identities against independently
//! built models, physical invariants, and the plant's partition.

use nalgebra::DMatrix;
use suspmu::lti::{CMatrix, StateSpace};
use suspmu::plant::{self, PlantSpec, Structure};
use suspmu::rng::SplitMix64;
use suspmu::vehicle::{self, HalfCar, Uncertainty};

/// Frequencies spanning body modes, wheel hop and beyond, rad/s.
const OMEGAS: [f64; 9] = [0.0, 0.3, 2.0, 7.9, 9.4, 30.0, 68.9, 150.0, 600.0];

fn rel_err(a: &CMatrix, b: &CMatrix) -> f64 {
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}

/// Relative error per entry scaled by that entry's own size over the grid, so small
/// transfers are checked as tightly as large ones.
fn max_entry_rel_err(a: &StateSpace, b: &StateSpace, omegas: &[f64]) -> f64 {
    let fa: Vec<CMatrix> = omegas
        .iter()
        .map(|&w| a.freq_response(w).unwrap())
        .collect();
    let fb: Vec<CMatrix> = omegas
        .iter()
        .map(|&w| b.freq_response(w).unwrap())
        .collect();
    let (p, m) = (b.noutputs(), b.ninputs());
    let mut worst = 0.0f64;
    for i in 0..p {
        for j in 0..m {
            let scale = fb.iter().map(|f| f[(i, j)].norm()).fold(0.0, f64::max);
            if scale == 0.0 {
                let dev = fa.iter().map(|f| f[(i, j)].norm()).fold(0.0, f64::max);
                worst = worst.max(dev);
                continue;
            }
            for (x, y) in fa.iter().zip(&fb) {
                worst = worst.max((x[(i, j)] - y[(i, j)]).norm() / scale);
            }
        }
    }
    worst
}

#[test]
fn lft_closed_with_random_deltas_equals_perturbed_model() {
    let car = HalfCar::paper();
    let unc = Uncertainty::paper();
    let m = vehicle::rigid_lft(&car, &unc).unwrap();
    assert_eq!(m.ninputs(), 9);
    assert_eq!(m.noutputs(), 13);
    for seed in [1u64, 2, 3, 4, 5, 6] {
        let mut rng = SplitMix64::new(seed);
        let mut delta = [0.0; 5];
        for d in &mut delta {
            *d = rng.uniform_in(-1.0, 1.0);
        }
        if seed == 6 {
            delta = [1.0, -1.0, 1.0, -1.0, -1.0];
        }
        let closed = m
            .lft_upper(&StateSpace::gain(DMatrix::from_diagonal(
                &nalgebra::DVector::from_row_slice(&delta),
            )))
            .unwrap();
        assert_eq!(closed.input_names, vehicle::PHYSICAL_INPUTS);
        assert_eq!(closed.output_names, vehicle::PHYSICAL_OUTPUTS);
        let direct = vehicle::rigid(&car.perturbed(&unc, &delta)).unwrap();
        let err = max_entry_rel_err(&closed, &direct, &OMEGAS);
        assert!(
            err < 1e-9,
            "seed {seed}: δ = {delta:?}, relative error {err:e}"
        );
    }
}

#[test]
fn plant_has_sixteen_states_and_full_rank_feedthroughs() {
    for s in [Structure::Complex, Structure::Mixed] {
        let p = plant::build(&PlantSpec::paper(s), s).unwrap();
        assert_eq!(p.plant.sys().nstates(), 16, "{s:?}");
        let (nw, nz) = (
            p.plant.sys().ninputs() - p.plant.n_ctrl(),
            p.plant.sys().noutputs() - p.plant.n_meas(),
        );
        let d12 = p
            .plant
            .sys()
            .d
            .view((0, nw), (nz, p.plant.n_ctrl()))
            .into_owned();
        let d21 = p
            .plant
            .sys()
            .d
            .view((nz, 0), (p.plant.n_meas(), nw))
            .into_owned();
        assert_eq!(d12.rank(1e-12 * d12.norm()), 2, "{s:?}: D12 = {d12}");
        assert_eq!(d21.rank(1e-12 * d21.norm()), 2, "{s:?}: D21 = {d21}");
        let _ = rel_err;
    }
}

/// The flexible body builds for every sprung mass of the uncertainty range: the nodal-mass
/// solve (moments Σm = m_s, Σmx = 0, Σmx² = I_θ) converges on a fine grid of m_s, including
/// the sampled vehicles where Newton's line search once stalled at a 2e-9 residual.
#[test]
fn flexible_body_builds_over_the_whole_mass_range() {
    let car = HalfCar::paper();
    let unc = Uncertainty::paper();
    let body = vehicle::FlexibleBody::default();
    let mut failures = Vec::new();
    for k in 0..=2000 {
        let d = -1.0 + k as f64 / 1000.0;
        for delta in [[d, 0.0, 0.0, 0.0, 0.0], [d, 0.3, -0.6, 0.9, -0.2]] {
            if let Err(e) = vehicle::flexible(&car.perturbed(&unc, &delta), &body) {
                failures.push(format!("{delta:?}: {e}"));
            }
        }
    }
    for delta in [
        [
            -0.755819670019793,
            0.32136551206580144,
            0.9011693739876712,
            0.8684047013291014,
            0.9478908107179322,
        ],
        [
            -0.8055179300493585,
            -0.6315253961006528,
            0.03938787728890558,
            -0.17561525769079278,
            -0.5087699865431046,
        ],
        [
            -0.814545436723173,
            -0.7512905597478412,
            0.9816353063287633,
            -0.10604204118907101,
            0.6836977045466612,
        ],
    ] {
        if let Err(e) = vehicle::flexible(&car.perturbed(&unc, &delta), &body) {
            failures.push(format!("{delta:?}: {e}"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures, e.g. {:?}",
        failures.len(),
        &failures[..failures.len().min(3)]
    );
}
