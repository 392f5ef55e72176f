//! Simulation kernels against closed-form truths: ZOH exactness for first- and
//! second-order systems, a double integrator and a diagonalizable system with a stiff
//! mode; the bump profile and its rear delay; a passive quarter-car against its modal
//! (analytic) response to a curb and to the 1 − cos bump; steady state after the bump;
//! divergence detection.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use suspmu::lti::StateSpace;
use suspmu::rng::SplitMix64;
use suspmu::sim::{bump, simulate, zoh, Metrics, SimError};

fn ss(a: &[f64], b: &[f64], c: &[f64], d: &[f64], n: usize, m: usize, p: usize) -> StateSpace {
    StateSpace::new(
        DMatrix::from_row_slice(n, n, a),
        DMatrix::from_row_slice(n, m, b),
        DMatrix::from_row_slice(p, n, c),
        DMatrix::from_row_slice(p, m, d),
    )
    .unwrap()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

#[test]
fn first_order_step_impulse_and_staircase_are_exact() {
    // G(s) = c b / (s + a): step y = c b (1 − e^{−a t})/a, free response from x0 = b is
    // c b e^{−a t} (the impulse response).
    let (a, b, c) = (3.0, 2.0, 1.5);
    let sys = ss(&[-a], &[b], &[c], &[0.0], 1, 1, 1);
    let dt = 0.01;
    let steps = 500;
    let ones = DMatrix::from_element(steps, 1, 1.0);
    let r = simulate(&sys, dt, &ones, None).unwrap();
    let expect: Vec<f64> = r
        .time
        .iter()
        .map(|t| c * b * (1.0 - (-a * t).exp()) / a)
        .collect();
    let y: Vec<f64> = r.outputs.column(0).iter().copied().collect();
    assert!(
        max_abs_diff(&y, &expect) < 1e-14,
        "{}",
        max_abs_diff(&y, &expect)
    );

    let zeros = DMatrix::zeros(steps, 1);
    let r = simulate(&sys, dt, &zeros, Some(&DVector::from_element(1, b))).unwrap();
    let expect: Vec<f64> = r.time.iter().map(|t| c * b * (-a * t).exp()).collect();
    let y: Vec<f64> = r.outputs.column(0).iter().copied().collect();
    assert!(max_abs_diff(&y, &expect) < 1e-14);

    // A staircase input: exact piecewise solution x(t_k + dt) = e^{−a dt} x + b u (1 − e^{−a dt})/a.
    let mut rng = SplitMix64::new(7);
    let u = DMatrix::from_fn(steps, 1, |_, _| rng.uniform_in(-1.0, 1.0));
    let r = simulate(&sys, dt, &u, None).unwrap();
    let mut x = 0.0;
    let mut expect = Vec::with_capacity(steps);
    let (e, g) = ((-a * dt).exp(), b * (-(-a * dt).exp_m1()) / a);
    for k in 0..steps {
        expect.push(c * x);
        x = e * x + g * u[(k, 0)];
    }
    let y: Vec<f64> = r.outputs.column(0).iter().copied().collect();
    assert!(max_abs_diff(&y, &expect) < 1e-14);
}

#[test]
fn second_order_step_and_impulse_are_exact() {
    // q̈ + 2ζω q̇ + ω² q = ω² u, y = q.
    let (w, z): (f64, f64) = (2.0 * std::f64::consts::PI * 1.3, 0.2);
    let wd = w * (1.0 - z * z).sqrt();
    let sys = ss(
        &[0.0, 1.0, -w * w, -2.0 * z * w],
        &[0.0, w * w],
        &[1.0, 0.0],
        &[0.0],
        2,
        1,
        1,
    );
    let dt = 2e-3;
    let steps = 2000;
    let r = simulate(&sys, dt, &DMatrix::from_element(steps, 1, 1.0), None).unwrap();
    let step: Vec<f64> = r
        .time
        .iter()
        .map(|t| {
            1.0 - (-z * w * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin())
        })
        .collect();
    let y: Vec<f64> = r.outputs.column(0).iter().copied().collect();
    let err = max_abs_diff(&y, &step);
    assert!(err < 1e-12, "step error {err:e}");

    let x0 = DVector::from_column_slice(&[0.0, w * w]);
    let r = simulate(&sys, dt, &DMatrix::zeros(steps, 1), Some(&x0)).unwrap();
    let imp: Vec<f64> = r
        .time
        .iter()
        .map(|t| w * w / wd * (-z * w * t).exp() * (wd * t).sin())
        .collect();
    let y: Vec<f64> = r.outputs.column(0).iter().copied().collect();
    let err = max_abs_diff(&y, &imp) / w;
    assert!(err < 1e-12, "impulse error {err:e}");
}

#[test]
fn double_integrator_has_exact_hold_matrices() {
    // A singular: Φ = [[1, dt], [0, 1]], Γ = [dt²/2, dt]; step response t²/2.
    let sys = ss(
        &[0.0, 1.0, 0.0, 0.0],
        &[0.0, 1.0],
        &[1.0, 0.0],
        &[0.0],
        2,
        1,
        1,
    );
    let dt = 0.05;
    let d = zoh(&sys, dt).unwrap();
    let phi = DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]);
    let gamma = DMatrix::from_row_slice(2, 1, &[dt * dt / 2.0, dt]);
    assert!((&d.a - phi).amax() < 1e-16);
    assert!((&d.b - gamma).amax() < 1e-17);
    let r = simulate(&sys, dt, &DMatrix::from_element(400, 1, 1.0), None).unwrap();
    let expect: Vec<f64> = r.time.iter().map(|t| t * t / 2.0).collect();
    let y: Vec<f64> = r.outputs.column(0).iter().copied().collect();
    assert!(max_abs_diff(&y, &expect) < 1e-12 * 200.0);
}

#[test]
fn zoh_matches_eigen_decomposition_with_a_stiff_mode() {
    // A = T Λ T⁻¹ with known real Λ (one mode at −1e4, so λ dt = −100 exercises the
    // scaling and squaring): Φ = T e^{Λ dt} T⁻¹, Γ = T Λ⁻¹ (e^{Λ dt} − I) T⁻¹ B.
    let n = 6;
    let mut rng = SplitMix64::new(42);
    let lambda = [-1e4, -50.0, -3.0, -0.5, 0.2, -1e-3];
    let t = DMatrix::from_fn(n, n, |i, j| {
        (if i == j { 1.0 } else { 0.0 }) + 0.3 * rng.uniform_in(-1.0, 1.0)
    });
    let ti = t.clone().try_inverse().unwrap();
    let a = &t * DMatrix::from_diagonal(&DVector::from_column_slice(&lambda)) * &ti;
    let b = DMatrix::from_fn(n, 2, |_, _| rng.uniform_in(-1.0, 1.0));
    let sys = StateSpace::new(a, b.clone(), DMatrix::identity(n, n), DMatrix::zeros(n, 2)).unwrap();
    let dt = 0.01;
    let d = zoh(&sys, dt).unwrap();
    let e = DVector::from_iterator(n, lambda.iter().map(|l| (l * dt).exp()));
    let g = DVector::from_iterator(n, lambda.iter().map(|l| (l * dt).exp_m1() / l));
    let phi = &t * DMatrix::from_diagonal(&e) * &ti;
    let gamma = &t * DMatrix::from_diagonal(&g) * &ti * &b;
    let cond = t.norm() * ti.norm();
    let tol = 1e-15 * cond * n as f64;
    assert!(
        (&d.a - &phi).amax() < tol * phi.amax().max(1.0),
        "{:e}",
        (&d.a - &phi).amax()
    );
    assert!((&d.b - &gamma).amax() < tol * gamma.amax().max(1.0));
}

/// Passive quarter-car: x = [z_s, z_u, v_s, v_u], input road w, outputs body
/// acceleration, suspension deflection z_s − z_u, tyre deflection z_u − w.
fn quarter_car() -> StateSpace {
    let (ms, mu, ks, cs, kt) = (290.0, 59.0, 16_812.0, 1_000.0, 280_000.0);
    let a = [
        0.0,
        0.0,
        1.0,
        0.0, //
        0.0,
        0.0,
        0.0,
        1.0, //
        -ks / ms,
        ks / ms,
        -cs / ms,
        cs / ms, //
        ks / mu,
        -(ks + kt) / mu,
        cs / mu,
        -cs / mu,
    ];
    let b = [0.0, 0.0, 0.0, kt / mu];
    let c = [
        -ks / ms,
        ks / ms,
        -cs / ms,
        cs / ms, //
        1.0,
        -1.0,
        0.0,
        0.0, //
        0.0,
        1.0,
        0.0,
        0.0,
    ];
    let d = [0.0, 0.0, -1.0];
    ss(&a, &b, &c, &d, 4, 1, 3)
}

/// Modal form of a diagonalizable `A`: eigenvalues from the Schur form, eigenvectors as
/// null vectors of `A − λI` from a complex SVD.
struct Modal {
    lambda: Vec<Complex64>,
    v: DMatrix<Complex64>,
    vi: DMatrix<Complex64>,
}

fn modal(a: &DMatrix<f64>) -> Modal {
    let n = a.nrows();
    let lambda: Vec<Complex64> = nalgebra::linalg::Schur::new(a.clone())
        .complex_eigenvalues()
        .iter()
        .copied()
        .collect();
    let ac = a.map(|x| Complex64::new(x, 0.0));
    let mut v = DMatrix::zeros(n, n);
    for (j, l) in lambda.iter().enumerate() {
        let m = &ac - DMatrix::<Complex64>::identity(n, n) * *l;
        let svd = m.svd(false, true);
        let vt = svd.v_t.unwrap();
        let (kmin, _) =
            svd.singular_values
                .iter()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |b, (i, s)| if *s < b.1 { (i, *s) } else { b },
                );
        for i in 0..n {
            v[(i, j)] = vt[(kmin, i)].conj();
        }
    }
    let vi = v.clone().try_inverse().unwrap();
    Modal { lambda, v, vi }
}

/// Analytic response `y(t) = C x(t) + D u(t)` of a single-input system from rest to
/// `u(s)`, where for each mode `∫_0^t e^{λ(t−s)} u(s) ds` is given by `kernel(λ, t)`.
fn modal_response(
    sys: &StateSpace,
    md: &Modal,
    t: f64,
    u: f64,
    kernel: impl Fn(Complex64, f64) -> Complex64,
) -> Vec<f64> {
    let n = sys.nstates();
    let bc = sys.b.map(|x| Complex64::new(x, 0.0));
    let beta = &md.vi * bc;
    let q = DMatrix::from_fn(n, 1, |i, _| beta[(i, 0)] * kernel(md.lambda[i], t));
    let x = &md.v * q;
    (0..sys.noutputs())
        .map(|r| {
            let mut y = sys.d[(r, 0)] * u;
            for i in 0..n {
                y += sys.c[(r, i)] * x[(i, 0)].re;
            }
            y
        })
        .collect()
}

#[test]
fn quarter_car_curb_response_matches_modal_solution() {
    // A road step of 1 cm: ∫_0^t e^{λ(t−s)} ds = (e^{λt} − 1)/λ. ZOH is exact for a step.
    let sys = quarter_car();
    let md = modal(&sys.a);
    let h = 0.01;
    let dt = 1e-3;
    let steps = 2000;
    let r = simulate(&sys, dt, &DMatrix::from_element(steps, 1, h), None).unwrap();
    let mut worst: f64 = 0.0;
    let scale: Vec<f64> = (0..3).map(|j| r.outputs.column(j).amax()).collect();
    for (k, &t) in r.time.iter().enumerate() {
        let y = modal_response(&sys, &md, t, h, |l, t| h * ((l * t).exp() - 1.0) / l);
        for j in 0..3 {
            worst = worst.max((r.outputs[(k, j)] - y[j]).abs() / scale[j]);
        }
    }
    assert!(worst < 1e-11, "relative error {worst:e}");
}

/// `∫_0^t e^{λ(t−s)} w(s) ds` for the bump `w(s) = h/2 (1 − cos Ω s)` on `[0, T]`,
/// `Ω T = 2π`, zero afterwards.
fn bump_kernel(h: f64, big_t: f64) -> impl Fn(Complex64, f64) -> Complex64 {
    let om = 2.0 * std::f64::consts::PI / big_t;
    move |l: Complex64, t: f64| {
        let tau = t.min(big_t);
        let jw = Complex64::new(0.0, om);
        let el = (l * tau).exp();
        let one = (el - 1.0) / l;
        let cosine =
            0.5 * (((jw * tau).exp() - el) / (jw - l) + ((-jw * tau).exp() - el) / (-jw - l));
        let at_tau = 0.5 * h * (one - cosine);
        at_tau * (l * (t - tau)).exp()
    }
}

#[test]
fn quarter_car_bump_response_converges_to_analytic_at_second_order() {
    // The held input is sampled at mid-step, u_k = w(t_k + dt/2): the ZOH response then
    // approaches the exact continuous response at O(dt²).
    let sys = quarter_car();
    let md = modal(&sys.a);
    let (h, len, speed) = (0.03, 2.0, 10.0);
    let big_t = len / speed;
    let kernel = bump_kernel(h, big_t);
    let duration: f64 = 1.0;
    let errors: Vec<f64> = [1e-3f64, 5e-4]
        .iter()
        .map(|&dt| {
            let steps = (duration / dt).round() as usize + 1;
            let road = bump(h, len, speed, 0.0, dt, duration + dt).unwrap();
            // Mid-step samples w(t_k + dt/2): the odd samples of a half-step profile.
            let half = bump(h, len, speed, 0.0, dt / 2.0, duration + dt).unwrap();
            let u = DMatrix::from_fn(steps, 1, |k, _| half.front[2 * k + 1]);
            let r = simulate(&sys, dt, &u, None).unwrap();
            let mut worst: f64 = 0.0;
            let mut scale = [0.0f64; 3];
            let mut exact = Vec::with_capacity(steps);
            for (k, &t) in r.time.iter().enumerate() {
                let y = modal_response(&sys, &md, t, road.front[k], &kernel);
                for j in 0..3 {
                    scale[j] = scale[j].max(y[j].abs());
                }
                exact.push(y);
            }
            for (k, y) in exact.iter().enumerate() {
                // Tyre deflection has a direct term −w(t_k): compare the state part only.
                for j in 0..3 {
                    let direct = sys.d[(j, 0)] * (u[(k, 0)] - road.front[k]);
                    worst = worst.max((r.outputs[(k, j)] - direct - y[j]).abs() / scale[j]);
                }
            }
            worst
        })
        .collect();
    assert!(errors[0] < 5e-4, "error at dt = 1 ms: {:e}", errors[0]);
    let ratio = errors[0] / errors[1];
    assert!((3.6..4.4).contains(&ratio), "convergence ratio {ratio}");
}

#[test]
fn rear_input_is_the_front_input_delayed() {
    // Delay an exact multiple of dt: w_r(t_k) = w_f(t_{k − 250}); otherwise check the
    // analytic shift directly.
    let p = bump(0.03, 3.0, 10.0, 2.5, 1e-3, 2.0).unwrap();
    assert!((p.rear_delay - 0.25).abs() < 1e-15);
    for k in 0..p.len() {
        let expect = if k >= 250 { p.front[k - 250] } else { 0.0 };
        assert!((p.rear[k] - expect).abs() < 1e-15, "k = {k}");
    }
    let q = bump(0.03, 3.0, 13.0, 2.78, 1e-3, 2.0).unwrap();
    let tau = 2.78 / 13.0;
    for (k, &t) in q.time.iter().enumerate() {
        let x = 13.0 * (t - tau);
        let expect = if (0.0..=3.0).contains(&x) {
            0.015 * (1.0 - (2.0 * std::f64::consts::PI * x / 3.0).cos())
        } else {
            0.0
        };
        assert!((q.rear[k] - expect).abs() < 1e-13, "k = {k}");
    }
    // Through identical front and rear quarter-cars the rear response is the front
    // response delayed by the same 250 samples.
    let qc = quarter_car();
    let pair = qc.append(&qc);
    let r = simulate(&pair, 1e-3, &p.displacements(), None).unwrap();
    for k in 250..p.len() {
        for j in 0..3 {
            let (f, rr) = (r.outputs[(k - 250, j)], r.outputs[(k, j + 3)]);
            assert!(
                (f - rr).abs() <= 1e-12 * (1.0 + f.abs()),
                "k = {k}, j = {j}"
            );
        }
    }
}

#[test]
fn outputs_return_to_static_value_after_the_bump() {
    let p = bump(0.03, 3.0, 10.0, 2.78, 1e-3, 12.0).unwrap();
    let qc = quarter_car();
    let pair = qc.append(&qc);
    let r = simulate(&pair, 1e-3, &p.displacements(), None).unwrap();
    let metrics = Metrics::of_response(&r).unwrap();
    for (j, m) in metrics.iter().enumerate() {
        let last = r.outputs[(p.len() - 1, j)];
        assert!(
            last.abs() < 1e-6 * m.peak,
            "output {j}: {last:e} vs peak {:e}",
            m.peak
        );
        let about_zero = Metrics::compute(
            &r.time,
            &r.outputs.column(j).iter().copied().collect::<Vec<_>>(),
            Some(0.0),
        )
        .unwrap();
        assert!(about_zero.settling_time > 0.3 && about_zero.settling_time < 5.0);
    }
    // The body and wheel displacements return to zero as well.
    let xf = r.states.row(p.len() - 1);
    assert!(xf.amax() < 1e-8, "{:e}", xf.amax());
}

#[test]
fn unstable_system_is_reported_with_its_time() {
    // ẋ = x from x0 = 1 exceeds 1e12 first at t = ceil(ln 1e12 / dt)·dt.
    let sys = ss(&[1.0], &[0.0], &[1.0], &[0.0], 1, 1, 1);
    let dt = 0.1;
    let err = simulate(
        &sys,
        dt,
        &DMatrix::zeros(1000, 1),
        Some(&DVector::from_element(1, 1.0)),
    )
    .unwrap_err();
    let k = (1e12f64.ln() / dt).ceil() as usize;
    match err {
        SimError::Unstable { time, step, .. } => {
            assert_eq!(step, k);
            assert!((time - k as f64 * dt).abs() < 1e-12);
        }
        other => panic!("expected Unstable, got {other:?}"),
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let sys = quarter_car();
    let mut u = DMatrix::zeros(10, 1);
    u[(4, 0)] = f64::NAN;
    assert_eq!(
        simulate(&sys, 1e-3, &u, None).unwrap_err(),
        SimError::NonFiniteInput { step: 4, input: 0 }
    );
    assert!(matches!(
        simulate(&sys, 1e-3, &DMatrix::zeros(10, 2), None),
        Err(SimError::Dimension(_))
    ));
    assert!(matches!(
        simulate(&sys, 1e-3, &DMatrix::zeros(10, 1), Some(&DVector::zeros(3))),
        Err(SimError::Dimension(_))
    ));
    // A strongly unstable mode with a long step overflows the exponential.
    let wild = ss(&[1e3], &[1.0], &[1.0], &[0.0], 1, 1, 1);
    assert!(matches!(
        zoh(&wild, 10.0),
        Err(SimError::Discretization { .. })
    ));
}
