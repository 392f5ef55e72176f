//! Stabilizing solution of the continuous algebraic Riccati equation.
//!
//! Solves
//!
//! ```text
//!   Aᵀ X + X A − X R X + Q = 0,     R = Rᵀ, Q = Qᵀ (either may be indefinite),
//! ```
//!
//! for the unique symmetric `X` with `A − R X` stable, when it exists. With the
//! Hamiltonian `H = [A −R; −Q −Aᵀ]`, `H [I; X] = [I; X] (A − R X)`, so `X = X2 X1⁻¹` where
//! the columns of `[X1; X2]` span the stable invariant subspace of `H`. A stabilizing
//! solution exists iff `H` has no eigenvalue on the imaginary axis and `X1` is
//! nonsingular (Zhou, Doyle & Glover 1996, §13.2, "X ∈ dom(Ric)").
//!
//! Method (Laub 1979): symplectic diagonal scaling `D` (powers of 2, so exact) of the
//! Hamiltonian and a scalar scaling balancing `‖Q‖` against `‖R‖`; real Schur form of `H`,
//! reordered by block swaps so the stable eigenvalues come first ([`super::schur`]);
//! `X = X2 X1⁻¹` from the orthonormal basis — no Hamiltonian eigenvectors are used; then
//! Newton (Kleinman) steps `(A − R X)ᵀ Δ + Δ (A − R X) = −Res(X)` (one by default), each
//! kept only if it lowers the residual; the norm of the last correction estimates the
//! forward error of `X` ([`CareSolution::forward_error`]). The result is checked for
//! residual, symmetry and stability.
//!
//! Errors: eigenvalues within `axis_tol·‖H‖` of the imaginary axis, a stable subspace of
//! the wrong dimension (with no eigenvalue within that tolerance of the axis this is a
//! numerical failure: the exact spectrum of a real Hamiltonian matrix has exactly `n`
//! stable eigenvalues unless one is on the axis), a singular `X1` (rcond below `x1_rcond_min`), a solution that does
//! not stabilize `A − R X`, or a residual above `residual_tol` — each its own
//! [`LinalgError`] variant.
//!
//! References: A. J. Laub, "A Schur method for solving algebraic Riccati equations",
//! IEEE Trans. Automat. Control 24(6), 1979; D. L. Kleinman, "On an iterative technique
//! for Riccati equation computations", IEEE TAC 13(1), 1968; C. Kenney, A. J. Laub &
//! M. Wette, "Error bounds for Newton refinement of solutions to algebraic Riccati
//! equations", Math. Control Signals Systems 3, 1990; P. Benner, "Symplectic
//! balancing of Hamiltonian matrices", SIAM J. Sci. Comput. 22(5), 2001.

use super::lyap::lyapunov;
use super::schur::ordered_schur_stable;
use super::{inverse_with_rcond, symmetrize, LinalgError};
use nalgebra::{DMatrix, DVector};

/// Default relative distance of a Hamiltonian eigenvalue to the imaginary axis below which
/// it counts as on the axis (relative to `‖H‖_F`).
pub const CARE_AXIS_TOL: f64 = 1e-10;
/// Default smallest accepted reciprocal condition number of `X1`.
pub const CARE_X1_RCOND_MIN: f64 = 1e3 * f64::EPSILON;
/// Default largest accepted relative residual.
pub const CARE_RESIDUAL_TOL: f64 = 1e-8;
/// Sweeps of the symplectic balancing.
const BALANCE_SWEEPS: usize = 6;

/// Settings of [`care_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CareOptions {
    /// Relative distance to the imaginary axis treated as "on the axis".
    pub axis_tol: f64,
    /// Smallest accepted reciprocal condition number of `X1`.
    pub x1_rcond_min: f64,
    /// Largest accepted relative residual (see [`CareSolution::residual`]).
    pub residual_tol: f64,
    /// Apply symplectic diagonal balancing and scalar scaling before the Schur step.
    pub balance: bool,
    /// Apply Newton (Kleinman) refinement steps.
    pub refine: bool,
    /// Most Newton steps when `refine` is set; each is kept only if it lowers the residual,
    /// and the refinement stops at the first that does not.
    pub newton_steps: usize,
    /// The refinement also stops after a kept step whose correction is at most
    /// `newton_tol·‖X‖_F` (0: only `newton_steps` and the residual stop it).
    pub newton_tol: f64,
    /// Verify stability of `A − R X` by an explicit eigenvalue computation (of the balanced
    /// matrix, [`super::eigenvalues`]). When false,
    /// [`CareSolution::closed_loop_abscissa`] is the largest real part of the stable
    /// Hamiltonian eigenvalues (equal in exact arithmetic).
    pub check_stability: bool,
}

impl Default for CareOptions {
    fn default() -> Self {
        Self {
            axis_tol: CARE_AXIS_TOL,
            x1_rcond_min: CARE_X1_RCOND_MIN,
            residual_tol: CARE_RESIDUAL_TOL,
            balance: true,
            refine: true,
            newton_steps: 1,
            newton_tol: 0.0,
            check_stability: true,
        }
    }
}

/// Stabilizing Riccati solution with its diagnostics.
#[derive(Debug, Clone)]
pub struct CareSolution {
    /// The symmetric stabilizing solution `X`.
    pub x: DMatrix<f64>,
    /// Relative residual `‖Aᵀ X + X A − X R X + Q‖_F / (‖Q‖_F + 2‖A‖_F‖X‖_F + ‖R‖_F‖X‖_F²)`.
    pub residual: f64,
    /// Relative asymmetry `‖X2 X1⁻¹ − (X2 X1⁻¹)ᵀ‖_F / ‖X‖_F` before symmetrization.
    pub asymmetry: f64,
    /// Reciprocal condition number of `X1` (of the scaled problem).
    pub rcond_x1: f64,
    /// Spectral abscissa of `A − R X` (negative).
    pub closed_loop_abscissa: f64,
    /// Smallest `|Re λ(H)| / ‖H‖_F` (distance of the spectrum to the imaginary axis).
    pub axis_distance: f64,
    /// Whether a Newton refinement step was accepted.
    pub refined: bool,
    /// Estimate of the forward error `‖X − X_true‖_F`: the norm of the last Newton
    /// correction computed, `Δ` with `(A − R X)ᵀ Δ + Δ (A − R X) = −Res(X)` — the first-order
    /// error of the `X` it was computed from (Kenney, Laub & Wette 1990), hence an
    /// overestimate when that step was kept. A small relative [`Self::residual`] does not
    /// bound it: measured on an H∞ test with `‖R‖_F = 5·10⁶`, a residual of 6·10⁻¹⁰ with
    /// `X` off by 2.5 %. `∞` when no correction was computed (no refinement, or its
    /// Lyapunov solve failed).
    pub forward_error: f64,
}

fn residual_of(
    a: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
    x: &DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let xa = x * a;
    let res = xa.transpose() + &xa - x * r * x + q;
    let xn = x.norm();
    let den = q.norm() + 2.0 * a.norm() * xn + r.norm() * xn * xn;
    let rel = if den == 0.0 { 0.0 } else { res.norm() / den };
    (res, rel)
}

/// Symplectic diagonal scaling `d` (powers of 2) equalizing, per index `i`, the norms of
/// what `d_i` multiplies (column `i` of `A`, row `i` of `Q`) and divides (row `i` of `A`,
/// row `i` of `R`).
fn balance_vector(a: &DMatrix<f64>, r: &DMatrix<f64>, q: &DMatrix<f64>) -> DVector<f64> {
    let n = a.nrows();
    let mut d = DVector::from_element(n, 1.0);
    let mut a = a.clone();
    let mut r = r.clone();
    let mut q = q.clone();
    for _ in 0..BALANCE_SWEEPS {
        let mut changed = false;
        for i in 0..n {
            let aii = a[(i, i)];
            let c = a.column(i).norm_squared() - aii * aii + q.row(i).norm_squared();
            let w = a.row(i).norm_squared() - aii * aii + r.row(i).norm_squared();
            if c == 0.0 || w == 0.0 {
                continue;
            }
            let e = ((w / c).log2() / 4.0).round();
            if e == 0.0 || !e.is_finite() {
                continue;
            }
            let f = 2f64.powi(e as i32);
            changed = true;
            d[i] *= f;
            a.column_mut(i).scale_mut(f);
            a.row_mut(i).scale_mut(1.0 / f);
            r.column_mut(i).scale_mut(1.0 / f);
            r.row_mut(i).scale_mut(1.0 / f);
            q.column_mut(i).scale_mut(f);
            q.row_mut(i).scale_mut(f);
        }
        if !changed {
            break;
        }
    }
    d
}

/// The order `n` of `AᵀX + XA − XRX + Q = 0` after checking that `A`, `R` and `Q` are
/// `n×n`, with the symmetric parts of `R` and `Q`.
fn riccati_data(
    a: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<(usize, DMatrix<f64>, DMatrix<f64>), LinalgError> {
    let n = a.nrows();
    check_square(a, n, "A")?;
    check_square(r, n, "R")?;
    check_square(q, n, "Q")?;
    Ok((n, symmetrize(r), symmetrize(q)))
}

fn check_square(m: &DMatrix<f64>, n: usize, name: &str) -> Result<(), LinalgError> {
    if m.nrows() != n || m.ncols() != n {
        return Err(LinalgError::Dimension(format!(
            "care: {name} is {}x{}, expected {n}x{n}",
            m.nrows(),
            m.ncols()
        )));
    }
    if !m.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    Ok(())
}

/// Rescales of the Hamiltonian tried by [`care_with`] after a singular `X1`.
const X_RESCALES: usize = 2;

/// The stable invariant subspace of a scaled Hamiltonian, from [`stable_subspace`].
struct Subspace {
    /// Eigenvalues of `Hs`.
    eigs: Vec<num_complex::Complex64>,
    /// Smallest `|Re λ|` over `‖Hs‖_F`.
    axis_distance: f64,
    /// `X1⁻¹` of the basis `[X1; X2]`.
    x1inv: DMatrix<f64>,
    /// Reciprocal condition number of `X1`.
    rcond_x1: f64,
    /// `X2` of the basis.
    x2: DMatrix<f64>,
}

/// Most eigenvalues near the axis whose conditioning [`axis_eigenvalue_certified`]
/// examines (those nearest the axis first; one certified suffices).
const AXIS_CERTIFY_MAX: usize = 4;

/// Whether a computed eigenvalue of the Hamiltonian `h = Q T Qᵀ` (`schur`) within
/// `axis_tol·‖h‖` of the imaginary axis lies on it beyond its perturbation bound. A
/// backward-stable eigensolver returns the eigenvalues of `h + E`, `‖E‖ ≲ 2n·ε·‖h‖`, so a
/// simple eigenvalue `λ` is computed within `r = κ(λ)·2n·ε·‖h‖` of the exact one,
/// `κ(λ) = ‖x‖‖y‖/|yᴴx|` with `x`, `y` its right and left eigenvectors (first order;
/// Golub & Van Loan §7.2.2; from the Schur form, [`super::RealSchur::eigenvectors`],
/// since an orthogonal similarity keeps `κ`). The eigenvalues of a real Hamiltonian
/// matrix are symmetric about the imaginary axis (`λ` and `−λ̄`), so when the disc of
/// radius `2r` about `λ̂` holds no other computed eigenvalue and `|Re λ̂| ≤ r`, the exact
/// eigenvalue in it is its own mirror image: it is on the axis. A near-axis pair that is
/// close together (nearly defective: measured on a plant whose hidden mode at
/// `s = −10⁻⁴` put a pair anywhere within `10⁻⁴` of the origin) is not certified, nor is a
/// multiple eigenvalue.
fn axis_eigenvalue_certified(
    schur: &super::RealSchur,
    hn: f64,
    eigs: &[num_complex::Complex64],
    axis_tol: f64,
) -> bool {
    let n2 = schur.t.nrows();
    // Block of each eigenvalue (in the order of `eigenvalues()`).
    let block_of: Vec<usize> = schur
        .blocks
        .iter()
        .enumerate()
        .flat_map(|(b, &s)| std::iter::repeat_n(b, s))
        .collect();
    let mut near: Vec<usize> = (0..eigs.len())
        .filter(|&i| eigs[i].re.abs() <= axis_tol * hn && eigs[i].im >= 0.0)
        .collect();
    near.sort_by(|&i, &j| eigs[i].re.abs().total_cmp(&eigs[j].re.abs()));
    near.into_iter().take(AXIS_CERTIFY_MAX).any(|i| {
        let l = eigs[i];
        let Some((_, z, w)) = block_of.get(i).and_then(|&b| schur.eigenvectors(b)) else {
            return false;
        };
        let s = (w.transpose() * &z)[(0, 0)].norm();
        if !(s.is_finite() && s > 0.0) {
            return false;
        }
        let kappa = z.norm() * w.norm() / s;
        let r = kappa * 2.0 * n2 as f64 * f64::EPSILON * hn;
        let isolated = eigs
            .iter()
            .enumerate()
            .all(|(j, mu)| j == i || (mu - l).norm() > 2.0 * r);
        isolated && l.re.abs() <= r
    })
}

/// The balanced and scaled Riccati data: `X = s D⁻¹ Xs D⁻¹` with `As = D⁻¹ A D`,
/// `Rs = s D⁻¹ R D⁻¹`, `Qs = D Q D / s` (the Hamiltonian's scaling `s Rs`, `Qs / s` is
/// applied by [`hamiltonian`]); `D = I`, `s = 1` without balancing.
struct Scaled {
    d: DVector<f64>,
    as_: DMatrix<f64>,
    rs: DMatrix<f64>,
    qs: DMatrix<f64>,
    s: f64,
}

/// [`Scaled`] data of `(A, R, Q)`: the symplectic diagonal balancing [`balance_vector`]
/// and `s = √(‖Qs‖/‖Rs‖)`.
fn scaled(a: &DMatrix<f64>, r: &DMatrix<f64>, q: &DMatrix<f64>, balance: bool) -> Scaled {
    let n = a.nrows();
    let d = if balance {
        balance_vector(a, r, q)
    } else {
        DVector::from_element(n, 1.0)
    };
    let as_ = DMatrix::from_fn(n, n, |i, j| a[(i, j)] * d[j] / d[i]);
    let rs = DMatrix::from_fn(n, n, |i, j| r[(i, j)] / (d[i] * d[j]));
    let qs = DMatrix::from_fn(n, n, |i, j| q[(i, j)] * d[i] * d[j]);
    let (rn, qn) = (rs.norm(), qs.norm());
    let s = if balance && rn > 0.0 && qn > 0.0 {
        (qn / rn).sqrt()
    } else {
        1.0
    };
    Scaled { d, as_, rs, qs, s }
}

/// The scaled Hamiltonian `Hs = [As, −s Rs; −Qs/s, −Asᵀ]`.
fn hamiltonian(as_: &DMatrix<f64>, rs: &DMatrix<f64>, qs: &DMatrix<f64>, s: f64) -> DMatrix<f64> {
    let n = as_.nrows();
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(as_);
    h.view_mut((0, n), (n, n)).copy_from(&(-s * rs));
    h.view_mut((n, 0), (n, n)).copy_from(&(-qs / s));
    h.view_mut((n, n), (n, n)).copy_from(&(-as_.transpose()));
    h
}

/// Stable eigenvalues and basis `[X1; X2]` of `Hs = [As, −s Rs; −Qs/s, −Asᵀ]`, or the
/// error with, for a singular `X1`, the norm of `X2 X1⁻¹` (a rough size of the scaled
/// solution) when it is computable. With `axis_test` false, eigenvalues within
/// `axis_tol·‖Hs‖` of the imaginary axis are not an error (the caller then certifies the
/// solution by the stability of `A − R X`).
fn stable_subspace(
    as_: &DMatrix<f64>,
    rs: &DMatrix<f64>,
    qs: &DMatrix<f64>,
    s: f64,
    opts: &CareOptions,
    axis_test: bool,
) -> Result<Subspace, (LinalgError, Option<f64>)> {
    let n = as_.nrows();
    let h = hamiltonian(as_, rs, qs, s);
    let hn = h.norm();
    let (schur, k) = ordered_schur_stable(&h, 0.0).map_err(|e| (e, None))?;
    let eigs = schur.eigenvalues();
    let min_re = eigs
        .iter()
        .map(|l| l.re.abs())
        .fold(f64::INFINITY, f64::min);
    let axis_distance = if hn > 0.0 { min_re / hn } else { 0.0 };
    let on_axis = eigs
        .iter()
        .filter(|l| l.re.abs() <= opts.axis_tol * hn)
        .count();
    if axis_test && on_axis > 0 {
        return Err((
            LinalgError::ImaginaryAxisEigenvalues {
                count: on_axis,
                min_re,
                certified: axis_eigenvalue_certified(&schur, hn, &eigs, opts.axis_tol),
            },
            None,
        ));
    }
    if k != n {
        return Err((
            LinalgError::StableSubspaceDimension {
                found: k,
                expected: n,
            },
            None,
        ));
    }
    let x1 = schur.q.view((0, 0), (n, n)).into_owned();
    let x2 = schur.q.view((n, 0), (n, n)).into_owned();
    let Some((x1inv, rcond_x1)) = inverse_with_rcond(&x1) else {
        return Err((LinalgError::SingularX1 { rcond: 0.0 }, None));
    };
    if rcond_x1 < opts.x1_rcond_min {
        let size = (&x2 * &x1inv).norm();
        return Err((LinalgError::SingularX1 { rcond: rcond_x1 }, Some(size)));
    }
    Ok(Subspace {
        eigs,
        axis_distance,
        x1inv,
        rcond_x1,
        x2,
    })
}

/// Stabilizing solution of `Aᵀ X + X A − X R X + Q = 0` with default [`CareOptions`].
///
/// # Errors
/// See [`care_with`].
pub fn care(
    a: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<CareSolution, LinalgError> {
    care_with(a, r, q, &CareOptions::default())
}

/// Stabilizing solution of `Aᵀ X + X A − X R X + Q = 0` (`R`, `Q` symmetric; only their
/// symmetric parts are used).
///
/// # Errors
/// [`LinalgError::Dimension`]/[`LinalgError::NonFinite`] on bad input;
/// [`LinalgError::ImaginaryAxisEigenvalues`], [`LinalgError::StableSubspaceDimension`],
/// [`LinalgError::SingularX1`], [`LinalgError::NotStabilizing`] when no stabilizing solution
/// exists (numerically); [`LinalgError::Residual`] when the residual check fails; Schur
/// failures from [`super::schur`].
pub fn care_with(
    a: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
    opts: &CareOptions,
) -> Result<CareSolution, LinalgError> {
    let (n, r, q) = riccati_data(a, r, q)?;
    if n == 0 {
        return Ok(CareSolution {
            x: DMatrix::zeros(0, 0),
            residual: 0.0,
            asymmetry: 0.0,
            rcond_x1: 1.0,
            closed_loop_abscissa: f64::NEG_INFINITY,
            axis_distance: f64::INFINITY,
            refined: false,
            forward_error: 0.0,
        });
    }
    let Scaled {
        d,
        as_,
        rs,
        qs,
        s: s0,
    } = scaled(a, &r, &q, opts.balance);
    let mut s = s0;
    let mut first_error = None;
    let mut attempt = 0;
    let Subspace {
        eigs,
        axis_distance,
        x1inv,
        rcond_x1,
        x2,
    } = loop {
        match stable_subspace(&as_, &rs, &qs, s, opts, attempt == 0) {
            Ok(found) => break found,
            // `‖Xs‖ ≈ 1/rcond(X1)` when the scaled solution is huge: `s = √(‖Q‖/‖R‖)`
            // misjudges the size of `X` when `Q` is negligible and the unstable modes of
            // `A` set it (measured: `‖Q‖ = 10⁻¹³`, `‖R‖ = 10¹¹`, `‖X‖ = 4·10³`, so
            // `‖Xs‖ ≈ 10¹⁶`). `Hs` is similar to `H` (by `diag(I, I/s)`), so multiplying `s`
            // by `√‖Xs‖` of the failed solve (halfway, in the exponent, between a
            // well-conditioned `X1` and an `‖Hs‖` that grows with `s`) changes no
            // eigenvalue; it can only rescue the solve, and any failure of a rescaled
            // attempt reports the first one.
            // `‖Hs‖` grows with `s`, so a rescaled attempt skips the axis test, whose bound
            // `axis_tol·‖Hs‖` no longer measures the eigenvalues' errors; its solution is
            // certified instead by the residual, the refinement and an explicit eigenvalue
            // check of `A − R X` (below).
            Err((e, xs_estimate)) => {
                let rescale = xs_estimate.filter(|&m| m.is_finite() && m > 1.0);
                let first = first_error.get_or_insert(e);
                match rescale {
                    Some(m) if opts.balance && attempt < X_RESCALES => {
                        s *= m.sqrt();
                        attempt += 1;
                    }
                    _ => return Err(first.clone()),
                }
            }
        }
    };
    // A rescaled attempt only rescues: when its solution fails a check, the first
    // attempt's error is reported.
    let finish = || -> Result<CareSolution, LinalgError> {
        let xs_raw = x2 * x1inv;
        let xs_norm = xs_raw.norm();
        let asymmetry = if xs_norm > 0.0 {
            (&xs_raw - xs_raw.transpose()).norm() / xs_norm
        } else {
            0.0
        };
        let xs = symmetrize(&xs_raw);
        let mut x = DMatrix::from_fn(n, n, |i, j| s * xs[(i, j)] / (d[i] * d[j]));
        let (res0, mut residual) = residual_of(a, &r, &q, &x);
        let mut refined = false;
        let mut res = res0;
        let steps = if opts.refine { opts.newton_steps } else { 0 };
        let mut forward_error = f64::INFINITY;
        for _ in 0..steps {
            if residual <= 0.0 {
                forward_error = 0.0;
                break;
            }
            let ac = a - &r * &x;
            // `Res(X)` of a symmetric `X` is symmetric but for rounding; at rounding level that
            // asymmetry is all of it, and the Lyapunov solution (symmetric, the solution for
            // the symmetric part) would fail its residual check against the asymmetric one.
            let Ok(delta) = lyapunov(&ac.transpose(), &symmetrize(&res)) else {
                break;
            };
            forward_error = delta.norm();
            let xn = symmetrize(&(&x + delta));
            let (rn_mat, rn) = residual_of(a, &r, &q, &xn);
            if rn >= residual {
                break;
            }
            x = xn;
            residual = rn;
            res = rn_mat;
            refined = true;
            if forward_error <= opts.newton_tol * x.norm() {
                break;
            }
        }
        if !residual.is_finite() || residual > opts.residual_tol {
            return Err(LinalgError::Residual {
                residual,
                tol: opts.residual_tol,
            });
        }
        // The closed loop `A − R X` of a plant whose states span many decades has a norm far
        // above its spectrum's (10¹¹ against 10³ for an H2 ride problem with a road filter,
        // a Padé delay and a force weight of 10⁻⁵ per newton), and an unbalanced QR puts its
        // eigenvalues off by `κ(λ)·ε·‖A − R X‖`: measured, +16.4 1/s for a closed loop whose
        // abscissa is −1.38 1/s (the uncontrollable road mode), decided by the last bits of the
        // data. [`super::eigenvalues`] balances first (a diagonal similarity, same spectrum).
        let closed_loop_abscissa = if opts.check_stability || attempt > 0 {
            let ac = a - &r * &x;
            super::eigenvalues_or_schur(&ac)?
                .iter()
                .map(|l| l.re)
                .fold(f64::NEG_INFINITY, f64::max)
        } else {
            eigs.iter()
                .map(|l| l.re)
                .filter(|&re| re < 0.0)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        if closed_loop_abscissa >= 0.0 {
            return Err(LinalgError::NotStabilizing {
                abscissa: closed_loop_abscissa,
            });
        }
        Ok(CareSolution {
            x,
            residual,
            asymmetry,
            rcond_x1,
            closed_loop_abscissa,
            axis_distance,
            refined,
            forward_error,
        })
    };
    finish().map_err(|e| match first_error.clone() {
        Some(first) if attempt > 0 => first,
        _ => e,
    })
}

/// Most Newton steps of [`care_newton`].
pub const NEWTON_WARM_MAX_STEPS: usize = 12;
/// [`care_newton`] has converged when a correction is at most this times `‖X‖_F`.
pub const NEWTON_WARM_TOL: f64 = 1e-12;

/// The stabilizing solution of `AᵀX + XA − XRX + Q = 0` (`R`, `Q` symmetric, either
/// indefinite) by Newton's method from a given `X₀` with `A − R X₀` stable, which needs no
/// Hamiltonian eigenvalues: each step solves
///
/// ```text
///   (A − R X_k)ᵀ Δ + Δ (A − R X_k) = −Res(X_k),   X_{k+1} = X_k + Δ,
/// ```
///
/// and converges quadratically near the stabilizing solution (Kleinman 1968; Lancaster &
/// Rodman, *Algebraic Riccati Equations*, 1995, ch. 9, for indefinite `R`). It serves the
/// γ tests of H∞ synthesis, warm-started from the solution of a nearby feasible γ, when
/// the Hamiltonian's eigenvalues are so ill-conditioned that its ordered Schur form puts
/// a mirrored pair on the wrong side (see `synth::hinf`). The result is certified by its
/// own checks only: convergence (a correction at most [`NEWTON_WARM_TOL`]`·‖X‖_F`, or
/// stalled at rounding level below it), the relative residual within `opts.residual_tol`,
/// and `A − R X` stable by an explicit eigenvalue computation, so it *is* the stabilizing
/// solution; a failure proves nothing about the equation.
///
/// # Errors
/// [`LinalgError::NotStabilizing`] if `A − R X₀` or the result is not stable;
/// [`LinalgError::Residual`] if the iteration does not converge to the residual
/// tolerance; Lyapunov and eigenvalue failures.
pub fn care_newton(
    a: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
    x0: &DMatrix<f64>,
    opts: &CareOptions,
) -> Result<CareSolution, LinalgError> {
    let (n, r, q) = riccati_data(a, r, q)?;
    if x0.nrows() != n || x0.ncols() != n {
        return Err(LinalgError::Dimension(
            "care_newton: X0 must be n x n".into(),
        ));
    }
    let abscissa = |x: &DMatrix<f64>| -> Result<f64, LinalgError> {
        Ok(super::eigenvalues_or_schur(&(a - &r * x))?
            .iter()
            .map(|l| l.re)
            .fold(f64::NEG_INFINITY, f64::max))
    };
    let start = abscissa(x0)?;
    if start >= 0.0 {
        return Err(LinalgError::NotStabilizing { abscissa: start });
    }
    let mut x = symmetrize(x0);
    let (mut res, mut residual) = residual_of(a, &r, &q, &x);
    let mut forward_error = f64::INFINITY;
    let mut last = f64::INFINITY;
    for _ in 0..NEWTON_WARM_MAX_STEPS {
        let ac = a - &r * &x;
        let delta = lyapunov(&ac.transpose(), &symmetrize(&res))?;
        let dn = delta.norm();
        forward_error = dn;
        x = symmetrize(&(&x + delta));
        (res, residual) = residual_of(a, &r, &q, &x);
        let xn = x.norm().max(f64::MIN_POSITIVE);
        if dn <= NEWTON_WARM_TOL * xn || (dn <= 1e3 * NEWTON_WARM_TOL * xn && dn > 0.5 * last) {
            break;
        }
        // Away from the solution's region of quadratic convergence the corrections stop
        // shrinking: give up (the caller keeps the Schur solve's verdict).
        if !dn.is_finite() || dn > 2.0 * last {
            break;
        }
        last = dn;
    }
    if !residual.is_finite() || residual > opts.residual_tol {
        return Err(LinalgError::Residual {
            residual,
            tol: opts.residual_tol,
        });
    }
    let closed_loop_abscissa = abscissa(&x)?;
    if closed_loop_abscissa >= 0.0 {
        return Err(LinalgError::NotStabilizing {
            abscissa: closed_loop_abscissa,
        });
    }
    Ok(CareSolution {
        x,
        residual,
        asymmetry: 0.0,
        rcond_x1: f64::NAN,
        closed_loop_abscissa,
        axis_distance: f64::NAN,
        refined: true,
        forward_error,
    })
}

/// Most steps of the matrix sign iteration of [`care_sign`]. A cost cap, not an accuracy
/// setting: on the paper's example the iterations whose Newton refinement then succeeded
/// converged within 24 steps (13 on `tests/data/hinf_open/dgk_scaled_n66.json`), while
/// the 54 that took 43–56 steps all failed it, at 50 inversions of order 132–144 each
/// (a seventh of the whole design's time).
pub const SIGN_MAX_STEPS: usize = 32;
/// The sign iteration of [`care_sign`] has converged when a step changes the iterate by
/// at most this (relative, in the 1-norm).
pub const SIGN_TOL: f64 = 1e-12;
/// The sign iteration has also converged when a change below this fails to halve: it
/// has reached the rounding level of its inversions (measured on a D,G–K Hamiltonian of
/// `‖H‖_F = 3.6·10⁵`: changes of 4·10⁻⁶, 5·10⁻⁸, then 2–8·10⁻⁸ for ever).
pub const SIGN_STALL: f64 = 1e-6;

/// `‖M‖₁`, the largest absolute column sum.
fn norm1(m: &DMatrix<f64>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The matrix sign function `sign(H) = H (H²)^{-1/2}` of a matrix with no eigenvalue on
/// the imaginary axis, by Newton's iteration with determinant scaling (Byers 1987):
///
/// ```text
///   Z₀ = H,   c_k = |det Z_k|^{−1/m},   Z_{k+1} = (c_k Z_k + (c_k Z_k)⁻¹) / 2,
/// ```
///
/// which converges globally and, near the limit, quadratically; the scaling (`|det c_k
/// Z_k| = 1`) shortens the first, linear phase. `(I − sign H)/2` is the spectral
/// projector onto the stable invariant subspace, obtained without computing a single
/// eigenvalue.
///
/// # Errors
/// [`LinalgError::SignNoConvergence`] at a singular iterate or without convergence
/// within [`SIGN_MAX_STEPS`] ([`SIGN_TOL`], or a stall below [`SIGN_STALL`]).
fn matrix_sign(h: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let m = h.nrows();
    let mut z = h.clone();
    let mut last = f64::INFINITY;
    for k in 1..=SIGN_MAX_STEPS {
        let singular = LinalgError::SignNoConvergence {
            iterations: k,
            change: f64::INFINITY,
        };
        let lu = z.clone().lu();
        let log_det: f64 = lu.u().diagonal().iter().map(|u| u.abs().ln()).sum();
        let c = (-log_det / m as f64).exp();
        if !(c.is_finite() && c > 0.0) {
            return Err(singular);
        }
        let inv = lu.try_inverse().ok_or(singular)?;
        let next = (&z * c + inv / c) * 0.5;
        let size = norm1(&next);
        let change = norm1(&(&next - &z)) / size.max(f64::MIN_POSITIVE);
        if !change.is_finite() {
            return Err(LinalgError::SignNoConvergence {
                iterations: k,
                change,
            });
        }
        z = next;
        if change <= SIGN_TOL || (change <= SIGN_STALL && change > 0.5 * last) {
            return Ok(z);
        }
        last = change;
    }
    Err(LinalgError::SignNoConvergence {
        iterations: SIGN_MAX_STEPS,
        change: last,
    })
}

/// The stabilizing solution of `AᵀX + XA − XRX + Q = 0` from the matrix sign function of
/// its Hamiltonian, refined and certified by Newton's method ([`care_newton`]).
///
/// With `W = sign(H)` of the (symplectically balanced and scaled, as in [`care_with`])
/// Hamiltonian `H = [A −R; −Q −Aᵀ]`, the stable invariant subspace is the null space of
/// `W + I`, so `[I; X]` spans it when
///
/// ```text
///   [W₁₂; W₂₂ + I] X = −[W₁₁ + I; W₂₁]
/// ```
///
/// (Roberts 1980), solved in the least-squares sense by a QR factorization. The sign
/// iteration ([`matrix_sign`]) separates the stable from the unstable half of the spectrum
/// without computing eigenvalues, so it does not share the Schur form's failure on
/// Hamiltonians whose eigenvalues are so ill-conditioned that rounding moves a mirrored
/// pair to one side of the axis (measured on the γ tests of a D,G–K K-step plant of 66
/// states: eigenvalues ±0.416 ± 8.43j computed with errors of 0.3, the ordered Schur form
/// finding 64–68 stable ones, LAPACK's and faer's QR algorithms 65–67; the sign iteration
/// gives trace 0 and, after Newton's refinement, a residual of 10⁻¹¹ with `A − R X`
/// stable at −0.416). The sign's own accuracy is limited (its inversions are as
/// ill-conditioned as those eigenvalues), so its `X` serves only as the start of
/// [`care_newton`], whose checks (convergence, residual within `opts.residual_tol`,
/// `A − R X` stable by an explicit eigenvalue computation) certify the result: it *is*
/// the stabilizing solution. A failure proves nothing about the equation.
///
/// References: J. D. Roberts, "Linear model reduction and solution of the algebraic
/// Riccati equation by use of the sign function", Int. J. Control 32(4), 1980; R. Byers,
/// "Solving the algebraic Riccati equation with the matrix sign function", Linear
/// Algebra Appl. 85, 1987; N. J. Higham, *Functions of Matrices*, SIAM 2008, ch. 5.
///
/// # Errors
/// [`LinalgError::SignNoConvergence`] from the sign iteration, [`LinalgError::SingularX1`]
/// if the least-squares system is singular, and the errors of [`care_newton`].
pub fn care_sign(
    a: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
    opts: &CareOptions,
) -> Result<CareSolution, LinalgError> {
    let (n, r, q) = riccati_data(a, r, q)?;
    if n == 0 {
        return care_with(a, &r, &q, opts);
    }
    let Scaled { d, as_, rs, qs, s } = scaled(a, &r, &q, opts.balance);
    let w = matrix_sign(&hamiltonian(&as_, &rs, &qs, s))?;
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));
    let qr = lhs.qr();
    let xs = qr
        .r()
        .solve_upper_triangular(&(qr.q().transpose() * rhs))
        .ok_or(LinalgError::SingularX1 { rcond: 0.0 })?;
    let xs = symmetrize(&xs);
    let x0 = DMatrix::from_fn(n, n, |i, j| s * xs[(i, j)] / (d[i] * d[j]));
    care_newton(a, &r, &q, &x0, opts)
}

/// Most Newton–Kleinman steps of [`care_kleinman`] per continuation stage.
pub const KLEINMAN_MAX_STEPS: usize = 60;
/// A stage of [`care_kleinman`] has converged when a correction is at most this times
/// `‖X‖_F`.
pub const KLEINMAN_TOL: f64 = 1e-12;
/// A stage of [`care_kleinman`] has also converged when a correction below this times
/// `‖X‖_F` is more than [`KLEINMAN_STALL_RATIO`] times the one before (the iteration has
/// reached the rounding level of its Lyapunov solves; the residual check then decides).
pub const KLEINMAN_STALL: f64 = 1e-4;
/// See [`KLEINMAN_STALL`]: below it, a correction that shrinks by less than this factor
/// is a stall (after an overshoot the corrections halve, which is progress).
pub const KLEINMAN_STALL_RATIO: f64 = 0.9;
/// First weight `t₀` of the continuation `Q_t = t Q` of [`care_kleinman`].
pub const KLEINMAN_T0: f64 = 1e-8;
/// Growth of `t` from stage to stage of [`care_kleinman`].
pub const KLEINMAN_T_STEP: f64 = 10.0;

/// The stabilizing solution of `AᵀX + XA − XRX + Q = 0` (`R, Q ⪰ 0`, `A` stable) by the
/// Newton–Kleinman iteration, which needs no Hamiltonian eigenvalues: from a stabilizing
/// `X_k` (`A − R X_k` stable) each step solves the Lyapunov equation
///
/// ```text
///   (A − R X_k)ᵀ X_{k+1} + X_{k+1} (A − R X_k) = −(Q + X_k R X_k),
/// ```
///
/// whose iterates stay stabilizing and, after the first, decrease monotonically to the
/// stabilizing solution when it exists, quadratically near it (Kleinman 1968). A first
/// step from far below the solution overshoots by the square of the distance (from
/// `X = 0` with a state weight of `10⁷`: `‖X₁‖ = 2·10¹⁵`, and the next Lyapunov equation
/// is too ill-conditioned to solve), so the weight is continued: `Q_t = t Q` for `t =
/// t₀, 10 t₀, …, 1` ([`KLEINMAN_T0`], [`KLEINMAN_T_STEP`]), each stage started from the
/// previous stage's solution (stabilizing for every `t`: `A − R X` does not depend on `Q`)
/// and the first from `X = 0`.
///
/// It is the fallback for a Schur solve whose axis test fails on a Hamiltonian of so
/// large a norm that the test proves nothing (an LQG state weight of 10⁷: balanced
/// `‖H‖ = 3.4·10¹¹`, and the bound `axis_tol·‖H‖` takes every eigenvalue with
/// `|Re λ| < 34` for one on the axis). The result is certified by its own checks: the last stage
/// converged (its correction fell to [`KLEINMAN_TOL`]`·‖X‖_F`, or stalled below
/// [`KLEINMAN_STALL`]`·‖X‖_F` at the Lyapunov solves' rounding level), the relative
/// residual is within `opts.residual_tol`, and `A − R X` is stable by an explicit
/// (balanced) eigenvalue computation. [`CareSolution::forward_error`] is the last
/// correction: it measures the iteration's progress, and at a stall it can underestimate
/// the rounding error (measured: 10 against an error of 60, `‖X‖ = 5·10⁸`).
/// [`CareSolution::rcond_x1`] is `σ_min` of the first block of the orthonormal basis of
/// `span [I; X]`, `1/√(1 + ‖X‖₂²)`; [`CareSolution::axis_distance`] the smallest
/// `|Re λ(A − R X)|` (the stable half of the Hamiltonian's spectrum) over `‖H‖_F`.
///
/// # Errors
/// [`LinalgError::KleinmanUnstableStart`] if `A` is not stable (no start; with `A` stable
/// the stabilizing solution always exists, so any other failure is numerical),
/// [`LinalgError::KleinmanNoConvergence`] if a stage does not converge within
/// [`KLEINMAN_MAX_STEPS`], [`LinalgError::Residual`] for a converged solution that fails
/// the residual check, [`LinalgError::NotStabilizing`] if `A − R X` is not stable; the
/// errors of the Lyapunov solves and eigenvalue computations.
///
/// Reference: D. L. Kleinman, "On an iterative technique for Riccati equation
/// computations", IEEE Trans. Automat. Control 13(1), 1968.
pub fn care_kleinman(
    a: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
    opts: &CareOptions,
) -> Result<CareSolution, LinalgError> {
    let (n, r, q) = riccati_data(a, r, q)?;
    if n == 0 {
        return care_with(a, &r, &q, opts);
    }
    let open = super::eigenvalues_or_schur(a)?
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max);
    if open.is_nan() || open >= 0.0 {
        return Err(LinalgError::KleinmanUnstableStart { abscissa: open });
    }
    let mut x = DMatrix::zeros(n, n);
    let mut forward_error = f64::INFINITY;
    let mut t = KLEINMAN_T0;
    loop {
        let qt = &q * t;
        let mut converged = false;
        let mut previous = f64::INFINITY;
        for _ in 0..KLEINMAN_MAX_STEPS {
            let ac = a - &r * &x;
            let rhs = symmetrize(&(&qt + &x * &r * &x));
            let next = symmetrize(&lyapunov(&ac.transpose(), &rhs)?);
            forward_error = (&next - &x).norm();
            x = next;
            if !forward_error.is_finite() {
                break;
            }
            // Converged, or stalled at the rounding level of the Lyapunov solves.
            let small = forward_error <= KLEINMAN_STALL * x.norm();
            if forward_error <= KLEINMAN_TOL * x.norm()
                || (small && forward_error > KLEINMAN_STALL_RATIO * previous)
            {
                converged = true;
                break;
            }
            previous = forward_error;
        }
        if !converged {
            return Err(LinalgError::KleinmanNoConvergence {
                t,
                correction: forward_error / x.norm(),
            });
        }
        if t >= 1.0 {
            break;
        }
        t = (t * KLEINMAN_T_STEP).min(1.0);
    }
    let (_, residual) = residual_of(a, &r, &q, &x);
    if !residual.is_finite() || residual > opts.residual_tol {
        return Err(LinalgError::Residual {
            residual,
            tol: opts.residual_tol,
        });
    }
    let eigs = super::eigenvalues_or_schur(&(a - &r * &x))?;
    let closed_loop_abscissa = eigs.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
    if closed_loop_abscissa.is_nan() || closed_loop_abscissa >= 0.0 {
        return Err(LinalgError::NotStabilizing {
            abscissa: closed_loop_abscissa,
        });
    }
    let h_norm = (2.0 * a.norm_squared() + r.norm_squared() + q.norm_squared()).sqrt();
    let axis_distance = eigs
        .iter()
        .map(|l| l.re.abs())
        .fold(f64::INFINITY, f64::min)
        / h_norm;
    let x_2 = x.clone().symmetric_eigen().eigenvalues.abs().max();
    Ok(CareSolution {
        x,
        residual,
        asymmetry: 0.0,
        rcond_x1: 1.0 / (1.0 + x_2 * x_2).sqrt(),
        closed_loop_abscissa,
        axis_distance,
        refined: true,
        forward_error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::testkit::normal_matrix;

    #[test]
    fn lqr_riccati_random() {
        let mut rng = SplitMix64::new(42);
        for &n in &[1usize, 3, 10, 30, 60] {
            let a = normal_matrix(&mut rng, n, n);
            let m = n / 2 + 1;
            let b = normal_matrix(&mut rng, n, m);
            let c = normal_matrix(&mut rng, m, n);
            let r = &b * b.transpose();
            let q = c.transpose() * &c;
            let sol = care(&a, &r, &q).unwrap();
            let (_, res) = residual_of(&a, &r, &q, &sol.x);
            assert!(res <= 1e-12, "n={n} residual {res:e}");
            assert!(sol.closed_loop_abscissa < 0.0);
            assert_eq!(sol.x, sol.x.transpose());
            // LQR solution is positive semidefinite.
            let emin = sol.x.clone().symmetric_eigenvalues().min();
            assert!(emin >= -1e-10 * sol.x.norm());
        }
    }

    #[test]
    fn scalar_case_closed_form() {
        // a x + x a − r x² + q = 0 → x = (a + sqrt(a² + r q)) / r.
        let (a, r, q) = (1.5, 2.0, 3.0);
        let m = |v: f64| DMatrix::from_element(1, 1, v);
        let sol = care(&m(a), &m(r), &m(q)).unwrap();
        let x = (a + (a * a + r * q).sqrt()) / r;
        assert!((sol.x[(0, 0)] - x).abs() <= 4.0 * f64::EPSILON * x);
    }

    #[test]
    fn indefinite_hinf_type_riccati() {
        // R = B2 B2ᵀ − γ⁻² B1 B1ᵀ for a large γ is indefinite but solvable.
        let mut rng = SplitMix64::new(7);
        let n = 12;
        let a = normal_matrix(&mut rng, n, n);
        let b1 = normal_matrix(&mut rng, n, 3);
        let b2 = normal_matrix(&mut rng, n, 2);
        let c = normal_matrix(&mut rng, 3, n);
        let r = &b2 * b2.transpose() - &b1 * b1.transpose() / 400.0;
        let q = c.transpose() * &c;
        let sol = care(&a, &r, &q).unwrap();
        let (_, res) = residual_of(&a, &r, &q, &sol.x);
        assert!(res <= 1e-12, "residual {res:e}");
        assert!(sol.closed_loop_abscissa < 0.0);
    }

    /// A cheap-control equation (`R = 10⁶ B Bᵀ`) with a known stabilizing solution `X0`:
    /// the first Newton correction estimates the Schur solution's error (to first order;
    /// within a factor of two here), and bounds the error of the refined solution.
    #[test]
    fn forward_error_estimates_the_true_error() {
        let mut rng = SplitMix64::new(11);
        let n = 8;
        let l = normal_matrix(&mut rng, n, n);
        let x0 = &l * l.transpose() + DMatrix::identity(n, n);
        let b = normal_matrix(&mut rng, n, 2);
        let r = &b * b.transpose() * 1e6;
        let a = normal_matrix(&mut rng, n, n) - DMatrix::identity(n, n) * 5.0;
        let q = symmetrize(&-(a.transpose() * &x0 + &x0 * &a - &x0 * &r * &x0));
        let abscissa = crate::linalg::eigenvalues(&(&a - &r * &x0))
            .unwrap()
            .iter()
            .map(|l| l.re)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(abscissa < 0.0, "X0 is the stabilizing solution");
        let plain = CareOptions {
            refine: false,
            ..CareOptions::default()
        };
        let coarse = care_with(&a, &r, &q, &plain).unwrap();
        assert!(coarse.forward_error.is_infinite());
        let e0 = (&coarse.x - &x0).norm();
        let one = care_with(&a, &r, &q, &CareOptions::default()).unwrap();
        assert!(one.refined);
        let e1 = (&one.x - &x0).norm();
        assert!(
            e0 > 1e-12 * x0.norm(),
            "the Schur solution is visibly off: {e0:e}"
        );
        assert!(
            0.5 * e0 <= one.forward_error && one.forward_error <= 2.0 * e0,
            "estimate {:e} of the error {e0:e}",
            one.forward_error
        );
        assert!(e1 <= one.forward_error, "{e1:e} > {:e}", one.forward_error);
    }

    /// A stable `A` whose slow mode (`−0.1`) `R` does not reach, under a state weight of
    /// `10⁸` (closed-loop modes `−0.1` and `−10⁴`, `X` spanning four decades). Commuting
    /// data (`A, R, Q = V diag(·) Vᵀ`) give the solution in closed form: per mode
    /// `2 a x − r x² + q = 0`, `x = (a + √(a² + r q))/r`, and `x = −q/(2a)` where `r = 0`;
    /// the Newton–Kleinman continuation reaches it to the Lyapunov solves' accuracy. (The
    /// LQG with a state weight of 10⁷ in `tests/statuses.rs` is the case the Schur
    /// method's axis test rejects.)
    #[test]
    fn kleinman_solves_an_ill_conditioned_hamiltonian() {
        let (c, s) = (0.6f64, 0.8f64);
        let v = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
        let (av, rv, qv) = ([-0.1, -1.0], [0.0, 1.0], [1e8, 1e8]);
        let diag = |d: [f64; 2]| {
            &v * DMatrix::from_diagonal(&DVector::from_column_slice(&d)) * v.transpose()
        };
        let (a, r, q) = (diag(av), diag(rv), diag(qv));
        let xd = [
            -qv[0] / (2.0 * av[0]),
            (av[1] + (av[1] * av[1] + rv[1] * qv[1]).sqrt()) / rv[1],
        ];
        let x0 = diag(xd);
        let sol = care_kleinman(&a, &r, &q, &CareOptions::default()).unwrap();
        // The closed loop's modes −0.1 and −10⁴ in rotated coordinates: the Lyapunov
        // solves reach ≈ 10⁻⁷ relative (measured 1.2·10⁻⁷), where the iteration stalls.
        let err = (&sol.x - &x0).norm();
        assert!(
            err <= 1e-6 * x0.norm(),
            "error {err:e}, |X| {:e}",
            x0.norm()
        );
        assert!(sol.residual <= CARE_RESIDUAL_TOL);
        assert!(
            (sol.closed_loop_abscissa + 0.1).abs() < 1e-6,
            "{}",
            sol.closed_loop_abscissa
        );
    }

    /// On a well-conditioned problem the Newton–Kleinman solution is the Schur solution;
    /// with `A` unstable it has no start and says so.
    #[test]
    fn kleinman_agrees_with_schur_and_needs_a_stable_a() {
        let mut rng = SplitMix64::new(23);
        let n = 6;
        let a = normal_matrix(&mut rng, n, n) - DMatrix::identity(n, n) * 6.0;
        let b = normal_matrix(&mut rng, n, 2);
        let c = normal_matrix(&mut rng, 3, n);
        let (r, q) = (&b * b.transpose(), c.transpose() * &c);
        let schur = care_with(&a, &r, &q, &CareOptions::default()).unwrap();
        let kl = care_kleinman(&a, &r, &q, &CareOptions::default()).unwrap();
        assert!((&kl.x - &schur.x).norm() <= 1e-10 * schur.x.norm());
        let unstable = -a;
        assert!(matches!(
            care_kleinman(&unstable, &r, &q, &CareOptions::default()),
            Err(LinalgError::KleinmanUnstableStart { .. })
        ));
        let empty = DMatrix::zeros(0, 0);
        let none = care_kleinman(&empty, &empty, &empty, &CareOptions::default()).unwrap();
        assert_eq!(none.x.nrows(), 0);
    }

    #[test]
    fn newton_from_a_nearby_solution_agrees_with_schur() {
        // H∞-type X equation, R = B2 B2ᵀ − B1 B1ᵀ/γ² indefinite: the solution at γ₁ starts
        // Newton's method at γ₂ = 0.9 γ₁, which must land on the Schur solution there.
        let mut rng = SplitMix64::new(31);
        let n = 8;
        let a = normal_matrix(&mut rng, n, n) - DMatrix::identity(n, n) * 4.0;
        let b1 = normal_matrix(&mut rng, n, 2);
        let b2 = normal_matrix(&mut rng, n, 2);
        let c = normal_matrix(&mut rng, 3, n);
        let q = c.transpose() * &c;
        let r_at = |g: f64| &b2 * b2.transpose() - &b1 * b1.transpose() / (g * g);
        let opts = CareOptions::default();
        let (g1, g2) = (4.0, 3.6);
        let x1 = care_with(&a, &r_at(g1), &q, &opts).unwrap().x;
        let schur = care_with(&a, &r_at(g2), &q, &opts).unwrap();
        let newton = care_newton(&a, &r_at(g2), &q, &x1, &opts).unwrap();
        assert!((&newton.x - &schur.x).norm() <= 1e-10 * schur.x.norm());
        assert!(newton.residual <= 1e-13, "{}", newton.residual);
        assert!(newton.closed_loop_abscissa < 0.0);
        assert!(newton.forward_error <= 1e-10 * newton.x.norm());
        // A start that does not stabilize A − R X₀ is refused, not iterated.
        let bad = -&schur.x * 50.0;
        assert!(matches!(
            care_newton(&a, &r_at(g2), &q, &bad, &opts),
            Err(LinalgError::NotStabilizing { .. })
        ));
    }

    #[test]
    fn sign_function_solution_agrees_with_schur_and_refuses_axis_eigenvalues() {
        // H∞-type X equation (R indefinite) with an unstable A: the sign-function start,
        // refined by Newton's method, lands on the Schur solution.
        let mut rng = SplitMix64::new(47);
        let n = 10;
        let a = normal_matrix(&mut rng, n, n) - DMatrix::identity(n, n);
        let b1 = normal_matrix(&mut rng, n, 2);
        let b2 = normal_matrix(&mut rng, n, 3);
        let c = normal_matrix(&mut rng, 3, n);
        let q = c.transpose() * &c;
        let r = &b2 * b2.transpose() - &b1 * b1.transpose() / 25.0;
        let opts = CareOptions::default();
        let schur = care_with(&a, &r, &q, &opts).unwrap();
        let sign = care_sign(&a, &r, &q, &opts).unwrap();
        assert!(
            (&sign.x - &schur.x).norm() <= 1e-10 * schur.x.norm(),
            "{:e}",
            (&sign.x - &schur.x).norm() / schur.x.norm()
        );
        assert!(sign.residual <= 1e-13 && sign.closed_loop_abscissa < 0.0);
        // ±j: no stabilizing solution, and the sign iteration does not pretend one.
        let rot = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        let zero = DMatrix::zeros(2, 2);
        assert!(care_sign(&rot, &zero, &zero, &opts).is_err());
    }

    #[test]
    fn negligible_q_with_unstable_modes_is_rescaled() {
        // Q ≈ 0, so √(‖Q‖/‖R‖) puts the scaled solution at ≈ 10¹³ and X1 is singular to
        // working precision (without the rescale this solve fails); the rescaled solve
        // must find the exact solution to its own error estimate, here
        // X = V diag(x_i) Vᵀ with x_i = (a_i + √(a_i² + r_i q)) / r_i.
        let (c, s) = (0.6f64, 0.8f64);
        let v = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
        let (av, rv, q0) = ([1.0, 2.0], [1e12, 0.1], 1e-16);
        let a = &v * DMatrix::from_diagonal(&DVector::from_column_slice(&av)) * v.transpose();
        let r = &v * DMatrix::from_diagonal(&DVector::from_column_slice(&rv)) * v.transpose();
        let q = DMatrix::from_diagonal_element(2, 2, q0);
        let xd: Vec<f64> = (0..2)
            .map(|i| (av[i] + (av[i] * av[i] + rv[i] * q0).sqrt()) / rv[i])
            .collect();
        let x0 = &v * DMatrix::from_diagonal(&DVector::from_column_slice(&xd)) * v.transpose();
        let opts = CareOptions {
            newton_steps: 6,
            check_stability: false,
            ..CareOptions::default()
        };
        let sol = care_with(&a, &r, &q, &opts).unwrap();
        // The residual is at rounding level relative to ‖R‖‖X‖², so Newton keeps no step;
        // the computed correction still measures the error.
        let err = (&sol.x - &x0).norm();
        assert!(
            err <= 2.0 * sol.forward_error && sol.forward_error <= 1e-2 * x0.norm(),
            "error {err:e}, estimate {:e}, |X| {:e}",
            sol.forward_error,
            x0.norm()
        );
        assert!(sol.closed_loop_abscissa < 0.0);
    }

    #[test]
    fn axis_verdicts_are_certified_only_beyond_their_perturbation_bound() {
        let verdict = |a: f64, r: f64, q: f64| match care(
            &DMatrix::from_element(1, 1, a),
            &DMatrix::from_element(1, 1, r),
            &DMatrix::from_element(1, 1, q),
        ) {
            Err(LinalgError::ImaginaryAxisEigenvalues { certified, .. }) => Some(certified),
            _ => None,
        };
        // H = [a −r; −q −a] has eigenvalues ±sqrt(a² + r q).
        // ±j, well conditioned: on the axis for any perturbation of rounding size.
        assert_eq!(verdict(-1.0, -2.0, 1.0), Some(true));
        // ±j·10⁻⁴ with ‖H‖ = 2·10⁴ unscaled: the scaling s = √(‖Q‖/‖R‖) makes the
        // Hamiltonian normal, and the pair is certified there (the uncertified case, a
        // nearly defective pair that scaling cannot mend, is the synthesis test
        // `hidden_mode_pair_is_not_a_proof`).
        assert_eq!(verdict(-1e-4, -2e4, 1e-12), Some(true));
    }

    #[test]
    fn no_stabilizing_solution_errors() {
        // Uncontrollable unstable mode: A = diag(1, -1), B = e2.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let r = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        assert!(matches!(
            care(&a, &r, &q),
            Err(LinalgError::ImaginaryAxisEigenvalues { .. })
                | Err(LinalgError::SingularX1 { .. })
                | Err(LinalgError::StableSubspaceDimension { .. })
        ));
        // Unobservable mode on the imaginary axis: A = [0 1; -1 0], Q = 0, R = I gives
        // Hamiltonian eigenvalues ±j.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        assert!(matches!(
            care(&a, &DMatrix::identity(2, 2), &DMatrix::zeros(2, 2)),
            Err(LinalgError::ImaginaryAxisEigenvalues { .. })
        ));
    }
}
