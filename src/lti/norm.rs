//! H∞ and H2 norms of stable systems.
//!
//! For a stable `G(s) = C (sI − A)⁻¹ B + D`:
//!
//! ```text
//!   ‖G‖∞ = sup_ω σ̄(G(jω)),        ‖G‖₂² = (1/2π) ∫ trace G(jω)* G(jω) dω = trace(C Wc Cᵀ),
//! ```
//!
//! with `A Wc + Wc Aᵀ + B Bᵀ = 0` (the H2 norm is finite only when `D = 0`).
//!
//! **H∞ norm** (Bruinsma & Steinbuch 1990, after Boyd, Balakrishnan & Kabamba 1989): for
//! `γ > σ̄(D)`, `γ` is a singular value of `G(jω)` iff `jω` is an eigenvalue of
//!
//! ```text
//!   H(γ) = [ A + B R⁻¹ Dᵀ C          B R⁻¹ Bᵀ            ]     R = γ² I − Dᵀ D.
//!          [ −Cᵀ (I + D R⁻¹ Dᵀ) C    −(A + B R⁻¹ Dᵀ C)ᵀ  ],
//! ```
//!
//! Starting from a lower bound `γ_lb` (the largest `σ̄` at `ω = 0`, `ω = ∞` and at the
//! natural and damped frequencies of the most lightly damped poles), each step takes `γ = (1 + 2 tol) γ_lb`, finds the
//! imaginary-axis eigenvalues `jω_i` of `H(γ)` and evaluates `σ̄(G(jω))` at the midpoints of
//! consecutive `ω_i` (and at the `ω_i` themselves); the largest becomes the new `γ_lb`.
//! When `H(γ)` has no imaginary eigenvalue, `‖G‖∞ < γ`, so the returned value (attained at
//! `peak_omega`) is within a relative `2·tol` of the norm. Convergence is quadratic.
//!
//! **Certificate.** The candidates are the eigenvalues within `AXIS_TOL (‖H‖_F + |λ|)` of
//! the axis, a generous band. When their frequencies no longer raise the lower bound, `H(γ)`
//! is certified axis-free (`certified`, `upper = γ`) if no eigenvalue lies within
//! `AXIS_TOL (‖D⁻¹ H D‖_F + |λ|)` of the axis, with `D` the power-of-2 balancing the
//! eigenvalues were computed under: a backward-stable QR iteration on the balanced matrix
//! errs by about `ε ‖D⁻¹ H D‖ κ(λ)`, so the test holds for eigenvalue condition numbers up
//! to `AXIS_TOL / ε ≈ 4·10⁸`. `‖H‖_F` itself is no measure of that error: the closed
//! loops of near-optimal H∞ controllers have input and output matrices orders of magnitude
//! apart, and their Hamiltonians balance to norms 10²–10⁴ times smaller.
//!
//! Frequency responses use the Hessenberg evaluator (`O(n²)` per frequency); eigenvalues
//! come from [`crate::linalg::eigenvalues`] (no Schur vectors; the real Schur form only if
//! that iteration does not converge).
//!
//! References: N. A. Bruinsma & M. Steinbuch, "A fast algorithm to compute the H∞-norm of
//! a transfer function matrix", Systems & Control Letters 14, 1990; S. Boyd,
//! V. Balakrishnan & P. Kabamba, "A bisection method for computing the H∞ norm of a
//! transfer matrix and related problems", Math. Control Signals Systems 2, 1989; Zhou,
//! Doyle & Glover, *Robust and Optimal Control*, 1996, §4.7.

use super::{CMatrix, FrequencyEvaluator, LtiError, StateSpace};
use crate::linalg::{controllability_gramian, eigenvalues_or_schur, LinalgError};
use nalgebra::DMatrix;

/// Default relative accuracy of [`hinf_norm`].
pub const HINF_NORM_TOL: f64 = 1e-9;
/// Smallest accepted relative accuracy of [`hinf_norm_tol`] (about `45 eps`: the bisection
/// cannot resolve the Hamiltonian's imaginary-axis eigenvalues more finely).
pub const HINF_NORM_TOL_MIN: f64 = 1e-14;
/// Largest accepted relative accuracy of [`hinf_norm_tol`] (a 1 % estimate).
pub const HINF_NORM_TOL_MAX: f64 = 1e-2;
/// Number of most lightly damped poles whose frequencies seed the lower bound.
const MAX_POLE_CANDIDATES: usize = 40;
/// Maximum Bruinsma–Steinbuch iterations.
const HINF_NORM_MAX_ITER: usize = 50;
/// `|Re λ| ≤ AXIS_TOL · (‖H‖_F + |λ|)` counts as an imaginary-axis eigenvalue. Generous on
/// purpose: a false candidate only costs a frequency evaluation. The certificate that
/// `H(γ)` has none measures against the balanced `‖D⁻¹ H D‖_F` instead (module
/// documentation, "Certificate").
const AXIS_TOL: f64 = 1e-7;

/// Errors of the norm computations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NormError {
    /// The system has a pole in the closed right half plane: the norm is infinite.
    #[error("system is not stable (spectral abscissa {abscissa:.3e}): the norm is infinite")]
    Unstable {
        /// Largest real part of the poles.
        abscissa: f64,
    },
    /// H2 norm of a system with nonzero feedthrough (infinite).
    #[error("H2 norm is infinite: feedthrough D is nonzero (max |d| = {max_abs_d:.3e})")]
    NonzeroFeedthrough {
        /// Largest `|D_ij|`.
        max_abs_d: f64,
    },
    /// A matrix entry is NaN or infinite.
    #[error("non-finite entry in the system matrices")]
    NonFinite,
    /// A dense kernel failed.
    #[error("linear algebra failure: {0}")]
    Linalg(#[from] LinalgError),
    /// A frequency evaluation failed.
    #[error("frequency response failure: {0}")]
    Lti(#[from] LtiError),
    /// The eigenvalue problem of the Hamiltonian did not converge.
    #[error("Hamiltonian eigenvalue iteration did not converge (size {n})")]
    EigenNoConvergence {
        /// Hamiltonian size.
        n: usize,
    },
}

/// The H∞ norm with the frequency where it is attained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HinfNorm {
    /// `‖G‖∞` (a value attained by `σ̄(G(j·peak_omega))`, a lower bound within `2·tol`).
    pub value: f64,
    /// Frequency of the peak in rad/s (`f64::INFINITY` if the peak is at `ω → ∞`).
    pub peak_omega: f64,
    /// Upper bound: `H(upper)` has no imaginary-axis eigenvalue when `certified`.
    pub upper: f64,
    /// False if the iteration stopped without an axis-free Hamiltonian (near-axis
    /// eigenvalues whose frequencies gave no larger `σ̄`, or the iteration limit); then
    /// `upper` is only an estimate and `value` is accurate to the resolution reached.
    pub certified: bool,
    /// Bruinsma–Steinbuch iterations used.
    pub iterations: usize,
    /// Spectral abscissa of the system (negative; `−∞` without states).
    pub abscissa: f64,
}

/// Largest singular value of a frequency response: the Euclidean norm for a row or column,
/// otherwise [`crate::linalg::sigma_max`]; an error (not a stalled SVD) on non-finite
/// entries.
pub(crate) fn sigma_max(m: &CMatrix) -> Result<f64, NormError> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Ok(0.0);
    }
    if !m.iter().all(|x| x.is_finite()) {
        return Err(NormError::NonFinite);
    }
    if m.nrows() == 1 || m.ncols() == 1 {
        return Ok(m.norm());
    }
    Ok(crate::linalg::sigma_max(m)?)
}

/// Checks finiteness and stability; returns the poles.
fn check_stable(sys: &StateSpace) -> Result<Vec<num_complex::Complex64>, NormError> {
    if ![&sys.a, &sys.b, &sys.c, &sys.d]
        .iter()
        .all(|m| m.iter().all(|x| x.is_finite()))
    {
        return Err(NormError::NonFinite);
    }
    if sys.nstates() == 0 {
        return Ok(Vec::new());
    }
    let poles = eigenvalues_or_schur(&sys.a)?;
    let abscissa = poles.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
    if abscissa.is_nan() || abscissa >= 0.0 {
        return Err(NormError::Unstable { abscissa });
    }
    Ok(poles)
}

/// H∞ norm of a stable system to relative accuracy [`HINF_NORM_TOL`].
///
/// # Errors
/// [`NormError::Unstable`] if a pole has `Re ≥ 0`; [`NormError::NonFinite`]; numerical
/// failures of the eigenvalue solver as [`NormError::EigenNoConvergence`].
pub fn hinf_norm(sys: &StateSpace) -> Result<HinfNorm, NormError> {
    hinf_norm_tol(sys, HINF_NORM_TOL)
}

/// H∞ norm to a given relative accuracy `tol` (clamped to
/// `[HINF_NORM_TOL_MIN, HINF_NORM_TOL_MAX]`).
///
/// # Errors
/// As [`hinf_norm`].
pub fn hinf_norm_tol(sys: &StateSpace, tol: f64) -> Result<HinfNorm, NormError> {
    let mut poles = check_stable(sys)?;
    let abscissa = poles.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
    let tol = if tol.is_finite() {
        tol.clamp(HINF_NORM_TOL_MIN, HINF_NORM_TOL_MAX)
    } else {
        HINF_NORM_TOL
    };
    let n = sys.nstates();
    let (p, m) = (sys.noutputs(), sys.ninputs());
    let d_c = sys.d.map(|x| num_complex::Complex64::new(x, 0.0));
    let sd = sigma_max(&d_c)?;
    if n == 0 || p == 0 || m == 0 {
        return Ok(HinfNorm {
            value: sd,
            peak_omega: f64::INFINITY,
            upper: sd,
            certified: true,
            iterations: 0,
            abscissa,
        });
    }
    let ev = FrequencyEvaluator::new(sys);
    let (mut lb, mut peak) = (sd, f64::INFINITY);
    // ω = 0 and the resonances of the poles; for large systems only the most lightly
    // damped ones (Bruinsma & Steinbuch pick a single such pole).
    poles.sort_by(|x, y| {
        let dx = x.re.abs() / x.norm().max(f64::MIN_POSITIVE);
        let dy = y.re.abs() / y.norm().max(f64::MIN_POSITIVE);
        dx.total_cmp(&dy)
    });
    let mut candidates = vec![0.0];
    for pole in poles.iter().take(MAX_POLE_CANDIDATES) {
        if pole.im > 0.0 {
            candidates.push(pole.im);
            candidates.push(pole.norm());
        } else if pole.im == 0.0 {
            candidates.push(pole.re.abs());
        }
    }
    for &w in &candidates {
        let s = sigma_max(&ev.eval(w)?)?;
        if s > lb {
            lb = s;
            peak = w;
        }
    }
    if lb == 0.0 {
        // σ̄ vanishes at every candidate including ω = ∞; test the Hamiltonian at a tiny γ.
        lb = f64::MIN_POSITIVE.sqrt();
    }
    let mut iterations = 0;
    let mut upper;
    let mut certified = false;
    loop {
        iterations += 1;
        let gamma = (1.0 + 2.0 * tol) * lb;
        upper = gamma;
        let h = hamiltonian(sys, gamma)?;
        let hn = h.norm();
        let eigs = hamiltonian_eigenvalues(&h)?;
        let mut omegas: Vec<f64> = eigs
            .iter()
            .filter(|l| l.im >= 0.0 && l.re.abs() <= AXIS_TOL * (hn + l.norm()))
            .map(|l| l.im)
            .collect();
        if omegas.is_empty() {
            certified = true;
            break;
        }
        if iterations >= HINF_NORM_MAX_ITER {
            break;
        }
        omegas.sort_by(f64::total_cmp);
        omegas.dedup();
        let mut trial: Vec<f64> = omegas.clone();
        trial.extend(omegas.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        let before = lb;
        for &w in &trial {
            let s = sigma_max(&ev.eval(w)?)?;
            if s > lb {
                lb = s;
                peak = w;
            }
        }
        if lb <= before * (1.0 + tol) {
            // No progress: the candidates were spurious or the peak is already resolved.
            // `H(γ)` is still certified axis-free if none of them is near the axis on the
            // scale of the balanced Hamiltonian, the matrix whose eigenvalues were computed.
            certified = axis_free(h, &eigs);
            if !certified {
                upper = upper.max(lb);
            }
            break;
        }
    }
    Ok(HinfNorm {
        value: lb,
        peak_omega: peak,
        upper,
        certified,
        iterations,
        abscissa,
    })
}

/// The Hamiltonian `H(γ)` of the module documentation (`γ > σ̄(D)`).
fn hamiltonian(sys: &StateSpace, gamma: f64) -> Result<DMatrix<f64>, NormError> {
    let n = sys.nstates();
    let (p, m) = (sys.noutputs(), sys.ninputs());
    let eye_m = DMatrix::<f64>::identity(m, m);
    let eye_p = DMatrix::<f64>::identity(p, p);
    let dt = sys.d.transpose();
    let r = &eye_m * (gamma * gamma) - &dt * &sys.d;
    let rinv = match r.clone().cholesky() {
        Some(ch) => ch.inverse(),
        None => r.try_inverse().ok_or(NormError::EigenNoConvergence { n })?,
    };
    let a11 = &sys.a + &sys.b * &rinv * &dt * &sys.c;
    let h12 = &sys.b * &rinv * sys.b.transpose();
    let h21 = -(sys.c.transpose() * (&eye_p + &sys.d * &rinv * &dt) * &sys.c);
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(&a11);
    h.view_mut((0, n), (n, n)).copy_from(&h12);
    h.view_mut((n, 0), (n, n)).copy_from(&h21);
    h.view_mut((n, n), (n, n)).copy_from(&(-a11.transpose()));
    Ok(h)
}

/// Eigenvalues of a Hamiltonian (the Schur form's where the eigenvalue-only iteration
/// does not converge).
fn hamiltonian_eigenvalues(h: &DMatrix<f64>) -> Result<Vec<num_complex::Complex64>, NormError> {
    crate::linalg::eigenvalues(h)
        .or_else(|_| crate::linalg::schur::eigenvalues(h))
        .map_err(|_| NormError::EigenNoConvergence { n: h.nrows() })
}

/// Whether the eigenvalues `eigs` of `h` certify that it has none on the imaginary axis:
/// none within `AXIS_TOL (‖D⁻¹ h D‖_F + |λ|)` of it, `D` the balancing under which they
/// were computed (module documentation, "Certificate").
fn axis_free(mut h: DMatrix<f64>, eigs: &[num_complex::Complex64]) -> bool {
    crate::linalg::balance(&mut h);
    let scale = h.norm();
    !eigs
        .iter()
        .any(|l| l.re.abs() <= AXIS_TOL * (scale + l.norm()))
}

/// Whether `‖G‖∞ < level` is certified by one Hamiltonian test: `G` stable, `level > σ̄(D)`
/// and `H(level)` free of imaginary-axis eigenvalues in the sense of the module
/// documentation's certificate (Boyd, Balakrishnan & Kabamba 1989, Thm. 1). `false`
/// proves nothing: near-axis eigenvalues may be rounding.
///
/// # Errors
/// As [`hinf_norm`].
pub fn hinf_norm_certified_below(sys: &StateSpace, level: f64) -> Result<bool, NormError> {
    check_stable(sys)?;
    let d_c = sys.d.map(|x| num_complex::Complex64::new(x, 0.0));
    if !(level.is_finite() && level > sigma_max(&d_c)?) {
        return Ok(false);
    }
    if sys.nstates() == 0 || sys.noutputs() == 0 || sys.ninputs() == 0 {
        return Ok(true);
    }
    let h = hamiltonian(sys, level)?;
    let eigs = hamiltonian_eigenvalues(&h)?;
    Ok(axis_free(h, &eigs))
}

/// H2 norm `sqrt(trace(C Wc Cᵀ))` of a stable, strictly proper system.
///
/// # Errors
/// [`NormError::Unstable`], [`NormError::NonzeroFeedthrough`], or a Lyapunov failure.
pub fn h2_norm(sys: &StateSpace) -> Result<f64, NormError> {
    check_stable(sys)?;
    let max_abs_d = sys.d.iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    if max_abs_d > 0.0 {
        return Err(NormError::NonzeroFeedthrough { max_abs_d });
    }
    if sys.nstates() == 0 {
        return Ok(0.0);
    }
    let wc = controllability_gramian(&sys.a, &sys.b)?;
    let t = (&sys.c * wc * sys.c.transpose()).trace();
    Ok(t.max(0.0).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::logspace;
    use crate::rng::SplitMix64;
    use crate::testkit;

    /// A stable system ([`testkit::shift_stable`]) with a random stability margin in
    /// `[0.05, 0.35)`, and `D = 0.3·N(0, 1)` if `with_d` (else 0).
    fn random_stable(seed: u64, n: usize, m: usize, p: usize, with_d: bool) -> StateSpace {
        let mut r = SplitMix64::new(seed);
        let a = testkit::normal_matrix(&mut r, n, n);
        let a = testkit::shift_stable(a, 0.05 + 0.3 * r.uniform());
        let b = testkit::normal_matrix(&mut r, n, m);
        let c = testkit::normal_matrix(&mut r, p, n);
        let d = testkit::normal_matrix(&mut r, p, m) * if with_d { 0.3 } else { 0.0 };
        StateSpace::new(a, b, c, d).unwrap()
    }

    /// Dense sweep plus golden-section refinement around the best grid point.
    fn sweep_peak(sys: &StateSpace) -> f64 {
        let ev = FrequencyEvaluator::new(sys);
        let f = |w: f64| sigma_max(&ev.eval(w).unwrap()).unwrap();
        let grid = logspace(1e-3, 1e3, 3000);
        let (mut best_i, mut best) = (0, f(0.0));
        for (i, &w) in grid.iter().enumerate() {
            let s = f(w);
            if s > best {
                best = s;
                best_i = i;
            }
        }
        let (mut lo, mut hi) = (
            grid[best_i.saturating_sub(1)],
            grid[(best_i + 1).min(grid.len() - 1)],
        );
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..100 {
            let x1 = hi - g * (hi - lo);
            let x2 = lo + g * (hi - lo);
            if f(x1) > f(x2) {
                hi = x2;
            } else {
                lo = x1;
            }
        }
        best.max(f(0.5 * (lo + hi)))
            .max(sigma_max(&sys.d.map(|x| x.into())).unwrap())
    }

    #[test]
    fn hinf_norm_matches_dense_sweep() {
        for seed in 0..12u64 {
            let n = 2 + (seed as usize * 5) % 25;
            let sys = random_stable(
                seed,
                n,
                1 + (seed % 3) as usize,
                1 + (seed % 2) as usize,
                seed % 2 == 0,
            );
            let hn = hinf_norm(&sys).unwrap();
            let sw = sweep_peak(&sys);
            // The sweep is a lower bound; the BS value is attained, so it is one too, and it
            // must not lie below the sweep (beyond its accuracy) nor above its upper bound.
            assert!(
                hn.value >= sw * (1.0 - 1e-9),
                "seed {seed}: {} < sweep {sw}",
                hn.value
            );
            assert!(hn.certified);
            assert!(hn.value <= hn.upper && hn.upper <= hn.value * (1.0 + 3e-9));
            assert!(
                sw >= hn.value * (1.0 - 1e-6),
                "seed {seed}: sweep {sw} ≪ {}",
                hn.value
            );
            if hn.peak_omega.is_finite() {
                let at =
                    sigma_max(&FrequencyEvaluator::new(&sys).eval(hn.peak_omega).unwrap()).unwrap();
                assert_eq!(at, hn.value);
            }
        }
    }

    #[test]
    fn certified_below_brackets_the_norm() {
        for seed in 0..8u64 {
            let sys = random_stable(100 + seed, 3 + 4 * seed as usize, 2, 3, seed % 2 == 1);
            let v = hinf_norm(&sys).unwrap().value;
            assert!(
                hinf_norm_certified_below(&sys, v * (1.0 + 1e-6)).unwrap(),
                "seed {seed}"
            );
            // Below the norm H(level) has genuine axis eigenvalues: never certified.
            assert!(
                !hinf_norm_certified_below(&sys, v * (1.0 - 1e-6)).unwrap(),
                "seed {seed}"
            );
        }
        let sys = random_stable(7, 5, 1, 1, true);
        let sd = sys.d[(0, 0)].abs();
        assert!(!hinf_norm_certified_below(&sys, sd).unwrap());
        assert!(!hinf_norm_certified_below(&sys, f64::NAN).unwrap());
    }

    #[test]
    fn badly_scaled_states_keep_the_certificate() {
        // T⁻¹ A T, T⁻¹ B, C T with T = diag(10^k), k over −4…4: the same transfer
        // function, a Hamiltonian whose Frobenius norm is ~10⁸ times its balanced one.
        for seed in 0..6u64 {
            let n = 9;
            let sys = random_stable(200 + seed, n, 2, 2, seed % 2 == 0);
            let t: Vec<f64> = (0..n).map(|i| 10f64.powf(-4.0 + i as f64)).collect();
            let a = DMatrix::from_fn(n, n, |i, j| sys.a[(i, j)] * t[j] / t[i]);
            let b = DMatrix::from_fn(n, 2, |i, j| sys.b[(i, j)] / t[i]);
            let c = DMatrix::from_fn(2, n, |i, j| sys.c[(i, j)] * t[j]);
            let scaled = StateSpace::new(a, b, c, sys.d.clone()).unwrap();
            let (h0, h1) = (hinf_norm(&sys).unwrap(), hinf_norm(&scaled).unwrap());
            assert!(
                (h1.value - h0.value).abs() <= 1e-8 * h0.value,
                "seed {seed}"
            );
            assert!(h1.certified, "seed {seed}: {h1:?}");
            assert!(h1.value <= h1.upper && h1.upper <= h1.value * (1.0 + 3e-9));
        }
    }

    #[test]
    fn hinf_norm_lightly_damped_resonance() {
        // G(s) = ω0² / (s² + 2ζω0 s + ω0²) with ζ = 1e-3: peak 1/(2ζ sqrt(1−ζ²)).
        let (w0, z) = (7.0, 1e-3);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w0 * w0, -2.0 * z * w0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, w0 * w0]);
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let sys = StateSpace::new(a, b, c, DMatrix::zeros(1, 1)).unwrap();
        let hn = hinf_norm(&sys).unwrap();
        let exact = 1.0 / (2.0 * z * (1.0 - z * z).sqrt());
        assert!(
            (hn.value - exact).abs() <= 1e-8 * exact,
            "{} vs {exact}",
            hn.value
        );
        assert!((hn.peak_omega - w0 * (1.0 - 2.0 * z * z).sqrt()).abs() <= 1e-3);
    }

    #[test]
    fn unstable_and_static_cases() {
        let sys = StateSpace::new(
            DMatrix::from_element(1, 1, 0.5),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        assert!(matches!(hinf_norm(&sys), Err(NormError::Unstable { .. })));
        assert!(matches!(h2_norm(&sys), Err(NormError::Unstable { .. })));
        let g = StateSpace::gain(DMatrix::from_row_slice(2, 2, &[3.0, 0.0, 0.0, -4.0]));
        assert_eq!(hinf_norm(&g).unwrap().value, 4.0);
        assert!(matches!(
            h2_norm(&g),
            Err(NormError::NonzeroFeedthrough { .. })
        ));
    }

    #[test]
    fn h2_norm_matches_quadrature_and_closed_form() {
        // First order: G = b c / (s + a) has ‖G‖₂² = (b c)² / (2a).
        let m = |v: f64| DMatrix::from_element(1, 1, v);
        let g = StateSpace::new(m(-3.0), m(2.0), m(1.5), m(0.0)).unwrap();
        let exact = (9.0f64 / 6.0).sqrt();
        assert!((h2_norm(&g).unwrap() - exact).abs() <= 1e-14 * exact);
        // Random MIMO: trapezoidal quadrature of (1/π)∫₀^∞ ‖G(jω)‖_F² dω with ω = tan θ.
        let sys = random_stable(3, 8, 2, 3, false);
        let ev = FrequencyEvaluator::new(&sys);
        let k = 20000;
        // End points: ‖G(0)‖_F² and lim ω²‖G(jω)‖_F² = ‖C B‖_F² (half weights).
        let mut acc =
            0.5 * ev.eval(0.0).unwrap().norm_squared() + 0.5 * (&sys.c * &sys.b).norm_squared();
        for i in 1..k {
            let th = std::f64::consts::FRAC_PI_2 * i as f64 / k as f64;
            let w = th.tan();
            let g = ev.eval(w).unwrap();
            acc += g.norm_squared() * (1.0 + w * w);
        }
        let quad = (acc * std::f64::consts::FRAC_PI_2 / k as f64 / std::f64::consts::PI).sqrt();
        let h2 = h2_norm(&sys).unwrap();
        assert!(
            (quad - h2).abs() <= 1e-6 * h2,
            "quadrature {quad} vs gramian {h2}"
        );
    }
}
