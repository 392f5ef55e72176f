//! Identities of μ, certificate checks, sweep determinism (seeded, fixed tolerances).

use super::linalg::{c, sigma_max};
use super::*;
use crate::lti::StateSpace;
use crate::lti::{Block, BlockKind};
use crate::rng::SplitMix64;
use crate::testkit::complex_matrix;
use nalgebra::DMatrix;
use num_complex::Complex64;

fn structure(v: Vec<Block>) -> BlockStructure {
    BlockStructure::new(v).unwrap()
}

fn paper_structure() -> BlockStructure {
    let mut v = vec![Block::real(1); 5];
    v.push(Block::full(2, 2));
    v.push(Block::full(4, 8));
    structure(v)
}

/// Relative accuracy the non-smooth upper-bound optimisation reaches on these sizes (the
/// bound is the infimum of a generalized eigenvalue; BFGS stops within this of it).
const OPT_RTOL: f64 = 1e-4;

#[test]
fn one_full_block_is_sigma_max() {
    let mut rng = SplitMix64::new(1);
    // A non-square 4×8 full block: M is 8×4.
    let s = structure(vec![Block::full(4, 8)]);
    let m = complex_matrix(&mut rng, 8, 4);
    let b = mu_bounds(&m, &s, &MuOptions::default()).unwrap();
    let smax = sigma_max(&m).unwrap();
    assert!(b.upper.certified);
    assert!((b.upper.value - smax).abs() <= 1e-12 * smax);
    assert!(b.lower.checked);
    assert!((b.lower.value - smax).abs() <= 1e-10 * smax);
    assert_eq!(b.upper.block_d, vec![1.0]);
}

#[test]
fn repeated_complex_scalar_is_spectral_radius() {
    let mut rng = SplitMix64::new(2);
    let s = structure(vec![Block::complex(5)]);
    let m = complex_matrix(&mut rng, 5, 5);
    let rho = m
        .clone()
        .schur()
        .eigenvalues()
        .unwrap()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    let b = mu_bounds(&m, &s, &MuOptions::default()).unwrap();
    assert!(b.upper.certified);
    assert!(b.upper.value >= rho * (1.0 - 1e-12));
    assert!(
        b.upper.value <= rho * (1.0 + OPT_RTOL),
        "{} vs {rho}",
        b.upper.value
    );
    assert!(b.lower.checked);
    assert!((b.lower.value - rho).abs() <= 1e-10 * rho);
}

/// `M = V diag(λ) V⁻¹` with a complex eigenvalue of larger modulus than the real ones.
fn with_eigenvalues(rng: &mut SplitMix64, lam: &[Complex64]) -> CMatrix {
    let n = lam.len();
    let v = complex_matrix(rng, n, n);
    let vi = v.clone().try_inverse().unwrap();
    &v * CMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(lam)) * vi
}

#[test]
fn repeated_real_scalar_is_real_spectral_radius() {
    let mut rng = SplitMix64::new(3);
    let lam = [
        Complex64::new(1.0, 3.0),
        c(2.0),
        c(-1.5),
        Complex64::new(0.5, 0.5),
    ];
    let m = with_eigenvalues(&mut rng, &lam);
    let s = structure(vec![Block::real(4)]);
    let b = mu_bounds(&m, &s, &MuOptions::default()).unwrap();
    assert!(b.upper.certified);
    assert!(b.upper.value >= 2.0 * (1.0 - 1e-10));
    assert!(b.upper.value <= 2.0 * (1.0 + OPT_RTOL), "{}", b.upper.value);
    assert!(b.lower.checked);
    assert!((b.lower.value - 2.0).abs() <= 1e-9, "{}", b.lower.value);
    // The worst-case parameter is real: Δ = δ I with δ = 1/2.
    assert!((b.lower.delta[(0, 0)] - c(0.5)).norm() <= 1e-9);
    assert!((b.lower.real_params[0].abs() - 1.0).abs() <= 1e-9);
}

#[test]
fn one_real_scalar_with_complex_entry_has_mu_zero() {
    let m = CMatrix::from_element(1, 1, Complex64::new(0.3, 2.0));
    let s = structure(vec![Block::real(1)]);
    let b = mu_bounds(&m, &s, &MuOptions::default()).unwrap();
    assert!(b.upper.certified);
    assert_eq!(b.upper.value, 0.0);
    assert_eq!(b.lower.value, 0.0);
    let m = CMatrix::from_element(1, 1, c(-0.7));
    let b = mu_bounds(&m, &s, &MuOptions::default()).unwrap();
    assert!((b.upper.value - 0.7).abs() <= 1e-12);
    assert!((b.lower.value - 0.7).abs() <= 1e-12 && b.lower.checked);
}

/// A random structured similarity `D̂` (`d I` on full blocks, full on repeated scalars).
fn structured_similarity(
    rng: &mut SplitMix64,
    s: &BlockStructure,
) -> (CMatrix, CMatrix, CMatrix, CMatrix) {
    let (p, q) = (s.rows(), s.cols());
    let (ro, co) = (s.row_offsets(), s.col_offsets());
    let (mut dr, mut dri, mut dc, mut dci) = (
        CMatrix::zeros(p, p),
        CMatrix::zeros(p, p),
        CMatrix::zeros(q, q),
        CMatrix::zeros(q, q),
    );
    for (i, b) in s.blocks.iter().enumerate() {
        if b.kind == BlockKind::Full || b.inputs == 1 {
            let d = rng.uniform_in(-1.5, 1.5).exp();
            for a in 0..b.outputs {
                dr[(ro[i] + a, ro[i] + a)] = c(d);
                dri[(ro[i] + a, ro[i] + a)] = c(1.0 / d);
            }
            for a in 0..b.inputs {
                dc[(co[i] + a, co[i] + a)] = c(d);
                dci[(co[i] + a, co[i] + a)] = c(1.0 / d);
            }
        } else {
            let k = b.inputs;
            let l = CMatrix::identity(k, k) + complex_matrix(rng, k, k) * c(0.3);
            let li = l.clone().try_inverse().unwrap();
            dr.view_mut((ro[i], ro[i]), (k, k)).copy_from(&l);
            dri.view_mut((ro[i], ro[i]), (k, k)).copy_from(&li);
            dc.view_mut((co[i], co[i]), (k, k)).copy_from(&l);
            dci.view_mut((co[i], co[i]), (k, k)).copy_from(&li);
        }
    }
    (dr, dri, dc, dci)
}

fn random_structures() -> Vec<BlockStructure> {
    vec![
        paper_structure(),
        structure(vec![
            Block::real(1),
            Block::real(2),
            Block::complex(1),
            Block::full(3, 2),
        ]),
        structure(vec![
            Block::complex(2),
            Block::full(1, 3),
            Block::real(1),
            Block::full(2, 2),
        ]),
        structure(vec![Block::real(1), Block::real(1), Block::real(1)]),
    ]
}

#[test]
fn upper_bound_is_invariant_under_d_similarity() {
    let mut rng = SplitMix64::new(4);
    for s in random_structures() {
        let m = complex_matrix(&mut rng, s.rows(), s.cols());
        let (dr, dri, dc, dci) = structured_similarity(&mut rng, &s);
        let md = &dr * &m * &dci;
        let opts = MuOptions::default();
        let (u1, u2) = (
            mu_upper(&m, &s, &opts).unwrap(),
            mu_upper(&md, &s, &opts).unwrap(),
        );
        assert!(u1.certified && u2.certified);
        let rel = (u1.value - u2.value).abs() / u1.value;
        assert!(rel <= OPT_RTOL, "{s:?}: {} vs {}", u1.value, u2.value);
        // The lower bound's perturbation maps across exactly:
        // I − (D_r M D_c⁻¹)(D_c Δ D_r⁻¹) = D_r (I − M Δ) D_r⁻¹, and D_c Δ D_r⁻¹ = Δ.
        let l1 = mu_lower(&m, &s, &opts).unwrap();
        let delta_d = &dc * &l1.delta * &dri;
        assert!((&delta_d - &l1.delta).iter().all(|z| z.norm() <= 1e-12));
        let i_md = CMatrix::identity(s.rows(), s.rows()) - &md * &delta_d;
        let smin = super::linalg::singular_values(&i_md)
            .unwrap()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        assert!(l1.checked && smin <= 1e-8 * (1.0 + sigma_max(&(&md * &delta_d)).unwrap()));
    }
}

#[test]
fn lower_never_exceeds_upper_on_random_cases() {
    let mut rng = SplitMix64::new(5);
    let opts = MuOptions::default();
    for s in random_structures() {
        for _ in 0..5 {
            let m = complex_matrix(&mut rng, s.rows(), s.cols());
            let b = mu_bounds(&m, &s, &opts).unwrap();
            assert!(b.upper.certified, "{s:?}");
            assert!(b.upper.value <= b.upper.sigma_max * (1.0 + 1e-12));
            assert!(
                b.lower.value <= b.upper.value * (1.0 + 1e-9),
                "{} > {}",
                b.lower.value,
                b.upper.value
            );
            if b.lower.value > 0.0 {
                assert!(b.lower.checked);
                let nd = sigma_max(&b.lower.delta).unwrap();
                assert!((nd * b.lower.value - 1.0).abs() <= 1e-9);
                for (i, blk) in s.blocks.iter().enumerate() {
                    if blk.kind == BlockKind::Real {
                        let (r0, c0) = (s.col_offsets()[i], s.row_offsets()[i]);
                        assert!(b.lower.delta[(r0, c0)].im.abs() <= 1e-15);
                    }
                }
            }
        }
    }
}

#[test]
fn gamma_condition_holds_with_block_scalars() {
    let mut rng = SplitMix64::new(6);
    let s = paper_structure();
    for _ in 0..4 {
        let m = complex_matrix(&mut rng, 15, 11);
        let u = mu_upper(&m, &s, &MuOptions::default()).unwrap();
        assert!(u.certified);
        assert_eq!(*u.block_d.last().unwrap(), 1.0);
        let g = gamma_condition(&m, &s, u.value, &u.block_d, &u.block_g).unwrap();
        assert!(g <= 1.0 + 1e-9, "{g}");
        // Slightly below the bound the same scalings no longer satisfy the Γ form.
        let g2 = gamma_condition(&m, &s, u.value * (1.0 - 1e-3), &u.block_d, &u.block_g).unwrap();
        assert!(g2 > 1.0);
    }
}

/// For a real scalar block and a real `m`, `G` cancels from the LMI exactly
/// (`j(gm − m̄g) = 0`), so `μ = |m|` and any `β < |m|` is false. With a huge `G` the
/// rounding tolerance of `GM − M*G*` dwarfs the LMI's true value `d(m² − β²) > 0`: such a
/// certificate proves nothing and must fail, not pass within its tolerance.
#[test]
fn huge_g_cannot_certify_a_bound_below_mu() {
    let m = CMatrix::from_element(1, 1, c(0.7));
    let f = MuOptions::default().certificate_factor;
    let honest = MuCertificate {
        beta: 0.7 * (1.0 + 1e-6),
        d_rows: CMatrix::identity(1, 1),
        d_cols: CMatrix::identity(1, 1),
        g: CMatrix::from_element(1, 1, c(1e12)),
    };
    let false_one = MuCertificate {
        beta: 0.7 * (1.0 - 1e-6),
        ..honest.clone()
    };
    let check = false_one.check(&m, f).unwrap();
    assert!(
        check.max_eig <= check.tol,
        "the plain tolerance test is fooled"
    );
    assert!(!check.ok);
    // The same huge G is just as uninformative for a true bound; with G = 0 both the
    // true bound passes and the false one fails.
    assert!(!honest.check(&m, f).unwrap().ok);
    let small = MuCertificate {
        g: CMatrix::zeros(1, 1),
        ..honest.clone()
    };
    let check = small.check(&m, f).unwrap();
    assert!(check.ok && check.slack <= 1e-12, "{check:?}");
    let small_false = MuCertificate {
        beta: 0.7 * (1.0 - 1e-6),
        ..small
    };
    assert!(!small_false.check(&m, f).unwrap().ok);
}

/// A real channel switched off by a huge `G` (its `m₁₁` is complex, so no real `δ₁` can
/// destabilise through it) next to a real channel with `μ = |m₂₂| = 0.5`. With `D = I`,
/// `G = diag(10⁹, 0)` the LMI holds exactly for β² ≥ 0.25 + gε²/4 (Schur complement on
/// channel 1, `ε = 10⁻⁹` the coupling). Its rounding tolerance in the `D_c` congruence is
/// far above `10⁻⁶ β²`, so only the strict test in the rounding-equilibrated congruence
/// can decide: it must prove the true bound `0.5 (1 + 10⁻⁶)` and refuse `0.5 (1 − 10⁻⁶)`,
/// which `δ₂ = 2` (δ₁ = 0) shows to be false.
#[test]
fn switched_off_channel_is_certified_soundly() {
    let eps = 1e-9;
    let m = CMatrix::from_row_slice(2, 2, &[Complex64::new(0.3, 2.0), c(eps), c(eps), c(0.5)]);
    let f = MuOptions::default().certificate_factor;
    let honest = MuCertificate {
        beta: 0.5 * (1.0 + 1e-6),
        d_rows: CMatrix::identity(2, 2),
        d_cols: CMatrix::identity(2, 2),
        g: CMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![c(1e9), c(0.0)])),
    };
    let check = honest.check(&m, f).unwrap();
    assert!(check.tol > 1e-6 * honest.beta * honest.beta, "{check:?}");
    assert!(check.ok && check.slack == 0.0, "{check:?}");
    let false_one = MuCertificate {
        beta: 0.5 * (1.0 - 1e-6),
        ..honest
    };
    assert!(!false_one.check(&m, f).unwrap().ok);
    // And the optimiser's own bound on this matrix is certified and not below 0.5.
    let s = structure(vec![Block::real(1), Block::real(1)]);
    let b = mu_bounds(&m, &s, &MuOptions::default()).unwrap();
    assert!(b.upper.certified && b.upper.value >= 0.5 * (1.0 - 1e-12));
    assert!(
        b.lower.checked && b.lower.value <= b.upper.value * (1.0 + 1e-12),
        "upper {} {:?}, lower {} checked {}",
        b.upper.value,
        b.upper.status,
        b.lower.value,
        b.lower.checked
    );
}

#[test]
fn tampered_certificates_are_rejected() {
    let mut rng = SplitMix64::new(7);
    let s = paper_structure();
    let m = complex_matrix(&mut rng, 15, 11);
    let opts = MuOptions::default();
    let u = mu_upper(&m, &s, &opts).unwrap();
    let f = opts.certificate_factor;
    assert!(u.certificate.check(&m, f).unwrap().ok);
    let mut t = u.certificate.clone();
    t.beta *= 1.0 - 1e-4;
    assert!(!t.check(&m, f).unwrap().ok);
    let mut t = u.certificate.clone();
    t.g *= c(1.05);
    assert!(!t.check(&m, f).unwrap().ok);
    let mut t = u.certificate.clone();
    t.d_rows[(0, 0)] = c(-1.0);
    assert!(!t.check(&m, f).unwrap().ok);
    let mut t = u.certificate.clone();
    t.d_cols[(3, 3)] *= c(0.9);
    assert!(!t.check(&m, f).unwrap().ok);
    let mut t = u.certificate.clone();
    t.beta = f64::NAN;
    assert!(!t.check(&m, f).unwrap().ok);
}

#[test]
fn bad_input_is_an_error() {
    let s = paper_structure();
    let m = CMatrix::zeros(15, 12);
    assert!(matches!(
        mu_upper(&m, &s, &MuOptions::default()),
        Err(MuError::Block(_))
    ));
    let mut m = CMatrix::zeros(15, 11);
    m[(2, 3)] = Complex64::new(f64::NAN, 0.0);
    assert!(matches!(
        mu_lower(&m, &s, &MuOptions::default()),
        Err(MuError::NonFinite)
    ));
    let opts = MuOptions {
        smoothing: vec![-1.0],
        ..MuOptions::default()
    };
    assert!(matches!(
        mu_upper(&CMatrix::zeros(15, 11), &s, &opts),
        Err(MuError::InvalidOptions(_))
    ));
}

#[test]
fn zero_matrix_has_mu_zero() {
    let s = paper_structure();
    let b = mu_bounds(&CMatrix::zeros(15, 11), &s, &MuOptions::default()).unwrap();
    assert!(b.upper.certified);
    assert_eq!(b.upper.value, 0.0);
    assert_eq!(b.lower.value, 0.0);
}

/// A random stable system with `ny` outputs and `nu` inputs.
fn stable_system(rng: &mut SplitMix64, n: usize, nu: usize, ny: usize) -> StateSpace {
    crate::testkit::stable_system(rng, n, nu, ny, 0.3, 0.2)
}

#[test]
fn sweep_is_deterministic_certified_and_refined() {
    let mut rng = SplitMix64::new(8);
    let s = structure(vec![Block::real(1), Block::real(1), Block::full(2, 3)]);
    let sys = stable_system(&mut rng, 6, 4, 5);
    let omegas = crate::lti::logspace(1e-2, 1e2, 24);
    let opts = SweepOptions::default();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| mu_sweep(&sys, &s, &omegas, &opts).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.omega, b.omega);
    assert_eq!(a.upper, b.upper);
    assert_eq!(a.lower, b.lower);
    assert_eq!(a.block_d, b.block_d);
    assert!(a.omega.windows(2).all(|w| w[0] <= w[1]));
    assert!(a.omega.len() > omegas.len());
    assert!(a.certified.iter().all(|&x| x));
    for (u, l) in a.upper.iter().zip(&a.lower) {
        assert!(l <= &(u * (1.0 + 1e-9)));
    }
    let grid_max = a
        .upper
        .iter()
        .zip(&a.refined)
        .filter(|(_, r)| !**r)
        .map(|(u, _)| *u)
        .fold(0.0, f64::max);
    assert!(a.peak_upper().1 >= grid_max);
    // Each point agrees with a direct evaluation at its frequency.
    let ev = crate::lti::FrequencyEvaluator::new(&sys);
    let k = a.peak_index;
    let direct = mu_upper(&ev.eval(a.omega[k]).unwrap(), &s, &opts.mu).unwrap();
    assert!((direct.value - a.upper[k]).abs() <= OPT_RTOL * direct.value);
}

#[test]
fn sweep_rejects_unstable_systems_and_bad_frequencies() {
    let mut rng = SplitMix64::new(9);
    let s = structure(vec![Block::full(2, 3)]);
    let mut sys = stable_system(&mut rng, 4, 2, 3);
    let opts = SweepOptions::default();
    assert!(matches!(
        mu_sweep(&sys, &s, &[1.0, -2.0], &opts),
        Err(MuError::InvalidFrequency(_))
    ));
    sys.a[(0, 0)] += 100.0;
    assert!(matches!(
        mu_sweep(&sys, &s, &[1.0], &opts),
        Err(MuError::Unstable { .. })
    ));
}

#[test]
fn badly_scaled_matrices_are_certified() {
    // M scaled by structured diagonal similarities spanning up to eight decades: μ is
    // unchanged, and the equilibrated certificate check and the balanced lower bound must
    // not be fooled by the entry range.
    let mut rng = SplitMix64::new(11);
    let s = paper_structure();
    let m = complex_matrix(&mut rng, 15, 11);
    let opts = MuOptions::default();
    let base = mu_upper(&m, &s, &opts).unwrap();
    let (ro, co) = (s.row_offsets(), s.col_offsets());
    for decades in [4.0, 8.0] {
        let mut md = m.clone();
        for (i, b) in s.blocks.iter().enumerate() {
            let d = 10f64.powf(decades * (i as f64 / 6.0 - 0.5));
            for a in 0..b.outputs {
                md.row_mut(ro[i] + a).scale_mut(d);
            }
            for a in 0..b.inputs {
                md.column_mut(co[i] + a).scale_mut(1.0 / d);
            }
        }
        let b = mu_bounds(&md, &s, &opts).unwrap();
        assert_eq!(b.upper.status, UpperStatus::Certified);
        assert!((b.upper.value - base.value).abs() <= OPT_RTOL * base.value);
        assert!(b.lower.checked && b.lower.value <= b.upper.value * (1.0 + 1e-9));
        assert!(b.lower.value >= 0.9 * b.upper.value);
    }
}

#[test]
fn sweep_of_a_diagonal_system_matches_the_closed_form() {
    // M(s) = diag(1/(s+1), 2/(s+3)) with a complex scalar and a 1×1 full block:
    // μ(ω) = max(1/√(1+ω²), 2/√(9+ω²)) and D does not matter.
    let sys = StateSpace::new(
        DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-1.0, -3.0])),
        DMatrix::identity(2, 2),
        DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 2.0])),
        DMatrix::zeros(2, 2),
    )
    .unwrap();
    let s = structure(vec![Block::complex(1), Block::full(1, 1)]);
    let sw = mu_sweep(
        &sys,
        &s,
        &crate::lti::logspace(1e-2, 1e2, 30),
        &Default::default(),
    )
    .unwrap();
    for (k, &w) in sw.omega.iter().enumerate() {
        let exact = (1.0 / (1.0 + w * w).sqrt()).max(2.0 / (9.0 + w * w).sqrt());
        assert!((sw.upper[k] - exact).abs() <= 1e-12 * exact, "{w}");
        assert!((sw.lower[k] - exact).abs() <= 1e-12 * exact, "{w}");
    }
    // The peak is at ω → 0 (μ = 1): refinement stays inside the grid.
    assert_eq!(sw.peak_index, 0);
}

#[test]
fn g_limit_bounds_the_real_scalings_and_keeps_the_certificate() {
    let mut rng = SplitMix64::new(12);
    let s = paper_structure();
    for _ in 0..3 {
        let m = complex_matrix(&mut rng, 15, 11);
        let free = mu_upper(&m, &s, &MuOptions::default()).unwrap();
        let gmax = 0.5 * free.block_g.iter().fold(0.0f64, |a, g| a.max(g.abs()));
        let opts = MuOptions {
            g_max: gmax,
            ..MuOptions::default()
        };
        let lim = mu_upper(&m, &s, &opts).unwrap();
        assert_eq!(lim.status, UpperStatus::Certified);
        assert!(lim.block_g.iter().all(|g| g.abs() <= gmax * (1.0 + 1e-12)));
        assert!(lim.value >= free.value * (1.0 - OPT_RTOL));
        let g = gamma_condition(&m, &s, lim.value, &lim.block_d, &lim.block_g).unwrap();
        assert!(g <= 1.0 + 1e-9, "{g}");
    }
}
