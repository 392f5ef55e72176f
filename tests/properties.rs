//! Property tests on the LTI core.
//!
//! Every interconnection is checked against its frequency-domain formula evaluated
//! independently from the blocks' own responses `G(jω) = C (jωI − A)⁻¹ B + D` (dense
//! complex LU in this file):
//!
//! * series `G2 G1`, parallel `G1 + G2`, append `diag(G1, G2)`;
//! * feedback `G (I + K G)⁻¹`, also built by signal names with [`connect`];
//! * `F_l(P, K) = P11 + P12 K (I − P22 K)⁻¹ P21`, `F_u(M, Δ) = M22 + M21 Δ (I − M11 Δ)⁻¹ M12`;
//! * [`FrequencyEvaluator`] (Hessenberg) against the dense [`StateSpace::freq_response`] and
//!   at complex `s`;
//! * [`StateSpace::balance_states`] keeps the transfer function of badly scaled realizations;
//! * [`care`], [`lyapunov`], [`sylvester`]: relative residuals ≤ 1e-9 on random well-posed
//!   data, symmetry, and stability of `A − R X`.
//!
//! Cases are drawn from a fixed proptest seed (`RngSeed::Fixed`, ChaCha), the matrix entries
//! from [`SplitMix64`] seeded by the drawn `seed`; 64 cases per property.

use nalgebra::DMatrix;
use num_complex::Complex64;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed};
use suspmu::linalg::{care, lyapunov, sylvester};

use suspmu::lti::{connect, CMatrix, FrequencyEvaluator, StateSpace};
use suspmu::rng::SplitMix64;

/// Relative tolerance of the frequency-domain identities (each side is a few complex LU
/// solves of size ≤ 10 on matrices with condition numbers ≲ 1e3).
const FREQ_TOL: f64 = 1e-9;
/// Relative residual bound of the matrix-equation solvers.
const RES_TOL: f64 = 1e-9;
/// Test frequencies (rad/s).
const OMEGAS: [f64; 4] = [0.0, 0.13, 1.0, 17.0];

fn config() -> Config {
    let mut c = Config::with_cases(64);
    c.failure_persistence = None;
    c.rng_algorithm = RngAlgorithm::ChaCha;
    c.rng_seed = RngSeed::Fixed(0x5eed_0008);
    c
}

use suspmu::testkit::normal_matrix as randn;

/// A random stable `A`: Gaussian entries shifted left by their Frobenius norm plus
/// `margin` (every eigenvalue then has real part ≤ −margin).
fn stable_a(rng: &mut SplitMix64, n: usize, margin: f64) -> DMatrix<f64> {
    let g = randn(rng, n, n) * 0.7;
    let shift = g.norm() * 0.5 + margin;
    g - DMatrix::identity(n, n) * shift
}

fn random_system(seed: u64, n: usize, m: usize, p: usize) -> StateSpace {
    let mut rng = SplitMix64::new(seed);
    let a = if n > 0 && rng.uniform() < 0.3 {
        // a general (possibly unstable) A, kept off the imaginary axis by construction of
        // the test frequencies: real shift so that no eigenvalue is within 0.2 of it
        let g = randn(&mut rng, n, n);
        let s = g.norm() + 0.2;
        if rng.uniform() < 0.5 {
            g + DMatrix::identity(n, n) * s
        } else {
            g - DMatrix::identity(n, n) * s
        }
    } else {
        stable_a(&mut rng, n, 0.2)
    };
    let b = randn(&mut rng, n, m);
    let c = randn(&mut rng, p, n);
    let d = randn(&mut rng, p, m) * 0.5;
    StateSpace::new(a, b, c, d).expect("finite random data")
}

fn to_c(m: &DMatrix<f64>) -> CMatrix {
    m.map(|x| Complex64::new(x, 0.0))
}

/// `C (sI − A)⁻¹ B + D` by dense complex LU (independent of the crate's evaluators).
fn tf_at(sys: &StateSpace, s: Complex64) -> CMatrix {
    let n = sys.nstates();
    if n == 0 {
        return to_c(&sys.d);
    }
    let lhs = CMatrix::identity(n, n) * s - to_c(&sys.a);
    let x = lhs
        .lu()
        .solve(&to_c(&sys.b))
        .expect("sI − A nonsingular off the spectrum");
    to_c(&sys.c) * x + to_c(&sys.d)
}

fn inv(m: &CMatrix) -> CMatrix {
    m.clone().try_inverse().expect("well-posed interconnection")
}

fn block_diag_c(x: &CMatrix, y: &CMatrix) -> CMatrix {
    let mut out = CMatrix::zeros(x.nrows() + y.nrows(), x.ncols() + y.ncols());
    out.view_mut((0, 0), x.shape()).copy_from(x);
    out.view_mut(x.shape(), y.shape()).copy_from(y);
    out
}

fn close(got: &CMatrix, want: &CMatrix, what: &str) -> Result<(), TestCaseError> {
    prop_assert_eq!(got.shape(), want.shape(), "{}: shape", what);
    let err = (got - want).norm();
    let scale = 1.0 + want.norm();
    prop_assert!(
        err <= FREQ_TOL * scale,
        "{}: |got − want| = {:e}, scale {:e}",
        what,
        err,
        scale
    );
    Ok(())
}

fn dims() -> impl Strategy<Value = (u64, usize, usize, usize)> {
    (any::<u64>(), 0usize..6, 1usize..4, 1usize..4)
}

fn jw(w: f64) -> Complex64 {
    Complex64::new(0.0, w)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn series_parallel_append((seed, n, m, p) in dims(), n2 in 0usize..5, q in 1usize..4) {
        let g1 = random_system(seed, n, m, p);
        let g2 = random_system(seed ^ 0x9e37, n2, p, q);
        let g3 = random_system(seed ^ 0x51ed, n2, m, p);
        let s = g1.series(&g2).expect("compatible sizes");
        let par = g1.parallel(&g3).expect("same sizes");
        let app = g1.append(&g2);
        prop_assert_eq!(s.nstates(), n + n2);
        for w in OMEGAS {
            let (h1, h2, h3) = (tf_at(&g1, jw(w)), tf_at(&g2, jw(w)), tf_at(&g3, jw(w)));
            close(&tf_at(&s, jw(w)), &(&h2 * &h1), "series")?;
            close(&tf_at(&par, jw(w)), &(&h1 + &h3), "parallel")?;
            close(&tf_at(&app, jw(w)), &block_diag_c(&h1, &h2), "append")?;
        }
        prop_assert!(g1.series(&g3).is_err() || p == m, "series size check");
    }

    #[test]
    fn feedback_and_connect((seed, n, m, p) in dims(), nk in 0usize..4) {
        let g = random_system(seed, n, m, p);
        let k = random_system(seed ^ 0xabcd, nk, p, m);
        let fb = g.feedback(&k).expect("I + Dg Dk nonsingular for random data");
        // the same loop by names: u = r − v, y = G u, v = K y
        let r: Vec<String> = (0..m).map(|i| format!("r{i}")).collect();
        let u: Vec<String> = (0..m).map(|i| format!("u{i}")).collect();
        let v: Vec<String> = (0..m).map(|i| format!("v{i}")).collect();
        let y: Vec<String> = (0..p).map(|i| format!("y{i}")).collect();
        let gn = g.clone().named(&u, &y).expect("names fit");
        let kn = k.clone().named(&y, &v).expect("names fit");
        let mut sum_d = DMatrix::zeros(m, 2 * m);
        for i in 0..m {
            sum_d[(i, i)] = 1.0;
            sum_d[(i, m + i)] = -1.0;
        }
        let sum_in: Vec<String> = r.iter().chain(v.iter()).cloned().collect();
        let sum = StateSpace::gain(sum_d).named(&sum_in, &u).expect("names fit");
        let cn = connect(&[gn, kn, sum], &r, &y).expect("well-posed named loop");
        for w in OMEGAS {
            let (hg, hk) = (tf_at(&g, jw(w)), tf_at(&k, jw(w)));
            let want = &hg * inv(&(CMatrix::identity(m, m) + &hk * &hg));
            close(&tf_at(&fb, jw(w)), &want, "feedback")?;
            close(&tf_at(&cn, jw(w)), &want, "connect")?;
        }
    }

    #[test]
    fn lft_lower_and_upper(seed in any::<u64>(), n in 0usize..5, nk in 0usize..4,
                           (w1, z1, uu, yy) in (1usize..3, 1usize..3, 1usize..3, 1usize..3)) {
        // P: inputs [w; u], outputs [z; y]
        let pl = random_system(seed, n, w1 + uu, z1 + yy);
        let k = random_system(seed ^ 0x1234, nk, yy, uu);
        let cl = pl.lft_lower(&k).expect("I − Dk D22 nonsingular for random data");
        // M: inputs [q; w], outputs [p; z] with Δ: p -> q (Δ has z1.. sized as yy -> uu)
        let delta = random_system(seed ^ 0x4321, nk, yy, uu);
        let mu = random_system(seed ^ 0x7777, n, uu + w1, yy + z1);
        let fu = mu.lft_upper(&delta).expect("I − D11 Dd nonsingular for random data");
        for w in OMEGAS {
            let hp = tf_at(&pl, jw(w));
            let hk = tf_at(&k, jw(w));
            let p11 = hp.view((0, 0), (z1, w1)).clone_owned();
            let p12 = hp.view((0, w1), (z1, uu)).clone_owned();
            let p21 = hp.view((z1, 0), (yy, w1)).clone_owned();
            let p22 = hp.view((z1, w1), (yy, uu)).clone_owned();
            let want = &p11 + &p12 * &hk * inv(&(CMatrix::identity(yy, yy) - &p22 * &hk)) * &p21;
            close(&tf_at(&cl, jw(w)), &want, "lft_lower")?;

            let hm = tf_at(&mu, jw(w));
            let hd = tf_at(&delta, jw(w));
            let m11 = hm.view((0, 0), (yy, uu)).clone_owned();
            let m12 = hm.view((0, uu), (yy, w1)).clone_owned();
            let m21 = hm.view((yy, 0), (z1, uu)).clone_owned();
            let m22 = hm.view((yy, uu), (z1, w1)).clone_owned();
            let want_u = &m22 + &m21 * &hd * inv(&(CMatrix::identity(yy, yy) - &m11 * &hd)) * &m12;
            close(&tf_at(&fu, jw(w)), &want_u, "lft_upper")?;
        }
    }

    #[test]
    fn frequency_evaluator_matches_dense((seed, n, m, p) in dims(), sr in -0.1f64..3.0, si in -20.0f64..20.0) {
        let g = random_system(seed, n, m, p);
        let ev = FrequencyEvaluator::new(&g);
        for w in OMEGAS {
            let dense = g.freq_response(w).expect("no pole on the axis");
            close(&ev.eval(w).expect("no pole on the axis"), &dense, "eval vs freq_response")?;
            close(&dense, &tf_at(&g, jw(w)), "freq_response vs LU")?;
        }
        let grid: Vec<f64> = OMEGAS.to_vec();
        let all = ev.eval_grid(&grid).expect("no pole on the axis");
        for (h, w) in all.iter().zip(grid) {
            close(h, &tf_at(&g, jw(w)), "eval_grid")?;
        }
        // complex s to the right of every stable pole only when A is stable
        if g.is_stable(0.0) {
            let s = Complex64::new(sr, si);
            close(&ev.eval_at(s).expect("s off the spectrum"), &tf_at(&g, s), "eval_at")?;
        }
    }

    #[test]
    fn balance_states_keeps_transfer_function((seed, n, m, p) in dims(), spread in 0i32..8) {
        let g = random_system(seed, n, m, p);
        // badly scaled realization: x = T x̃ with T = diag(10^{k_i})
        let mut rng = SplitMix64::new(seed ^ 0xbeef);
        let t = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(n, |_, _| {
            10f64.powi((rng.uniform() * f64::from(spread)) as i32 - spread / 2)
        }));
        let bad = g.similarity(&t).expect("diagonal T is invertible");
        let bal = bad.balance_states();
        prop_assert_eq!(bal.nstates(), n);
        for w in OMEGAS {
            close(&tf_at(&bal, jw(w)), &tf_at(&g, jw(w)), "balance_states")?;
            close(&tf_at(&bad, jw(w)), &tf_at(&g, jw(w)), "similarity")?;
        }
    }

    #[test]
    fn care_residual(seed in any::<u64>(), n in 1usize..8, m in 1usize..4, q in 1usize..4) {
        let mut rng = SplitMix64::new(seed);
        // general A (random B, C make (A, B) stabilizable and (C, A) detectable generically)
        let a = randn(&mut rng, n, n);
        let b = randn(&mut rng, n, m);
        let c = randn(&mut rng, q, n);
        let r = &b * b.transpose();
        let qm = c.transpose() * &c + DMatrix::identity(n, n) * 1e-2;
        let sol = care(&a, &r, &qm).expect("well-posed CARE");
        let x = &sol.x;
        let res = a.transpose() * x + x * &a - x * &r * x + &qm;
        let scale = qm.norm() + 2.0 * a.norm() * x.norm() + r.norm() * x.norm() * x.norm();
        prop_assert!(res.norm() <= RES_TOL * scale, "CARE residual {:e}", res.norm() / scale);
        prop_assert!((x - x.transpose()).norm() <= 1e-12 * x.norm(), "X not symmetric");
        let acl = &a - &r * x;
        let eig = nalgebra::linalg::Schur::new(acl).complex_eigenvalues();
        prop_assert!(eig.iter().all(|l| l.re < 0.0), "A − R X not stable: {:?}", eig);
        // X ≥ 0 since Q > 0 (the stabilizing solution is the maximal one)
        let ev = nalgebra::linalg::SymmetricEigen::new(x.clone()).eigenvalues;
        prop_assert!(ev.iter().all(|&l| l >= -1e-10 * x.norm()), "X not PSD: {:?}", ev);
    }

    #[test]
    fn lyapunov_and_sylvester_residuals(seed in any::<u64>(), n in 1usize..9, k in 1usize..6) {
        let mut rng = SplitMix64::new(seed);
        let a = stable_a(&mut rng, n, 0.1);
        let g = randn(&mut rng, n, n);
        let qm = &g + g.transpose();
        let x = lyapunov(&a, &qm).expect("stable A: unique solution");
        let res = &a * &x + &x * a.transpose() + &qm;
        let scale = 2.0 * a.norm() * x.norm() + qm.norm();
        prop_assert!(res.norm() <= RES_TOL * scale, "Lyapunov residual {:e}", res.norm() / scale);
        prop_assert!((&x - x.transpose()).norm() <= 1e-12 * (1.0 + x.norm()), "X not symmetric");

        // A X + X B = C with A, B stable: spec(A) ∩ spec(−B) = ∅
        let bm = stable_a(&mut rng, k, 0.1);
        let cm = randn(&mut rng, n, k);
        let y = sylvester(&a, &bm, &cm).expect("disjoint spectra: unique solution");
        let res = &a * &y + &y * &bm - &cm;
        let scale = (a.norm() + bm.norm()) * y.norm() + cm.norm();
        prop_assert!(res.norm() <= RES_TOL * scale, "Sylvester residual {:e}", res.norm() / scale);
    }
}
