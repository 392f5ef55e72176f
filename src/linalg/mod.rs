//! Dense linear-algebra kernels: ordered Schur forms, Riccati, Lyapunov and Sylvester equations.
//!
//! - [`eig`]: eigenvalues only (Hessenberg + Francis double-shift QR, no Schur vectors);
//! - [`schur`]: real Schur form with block bookkeeping and reordering by block swaps;
//! - `hqr`: the Francis double-shift QR with exceptional shifts behind [`schur`]'s
//!   fallback (LAPACK `dlahqr`'s method);
//! - [`lyap`]: Sylvester `A X + X B = C` and Lyapunov `A X + X Aᵀ + Q = 0` by
//!   Bartels–Stewart, the Gramians of `(A, B, C)`;
//! - [`hammarling`]: Cholesky factors of stable Lyapunov solutions by Hammarling's method,
//!   Gramian square-root factors, Hankel singular values of `(A, B, C)`;
//! - [`care`]: the stabilizing solution of the continuous algebraic Riccati equation;
//! - [`svd`]: the largest singular value `σ̄` with a non-finite guard.

pub mod care;
pub mod ceig;
pub mod eig;
pub mod hammarling;
pub(crate) mod hqr;
pub mod lyap;
pub mod schur;
pub mod svd;

pub use care::{care, care_kleinman, care_newton, care_sign, care_with, CareOptions, CareSolution};
pub use eig::{eigenvalues, eigenvalues_or_schur};
pub use hammarling::{gramian_factor, hankel_singular_values, lyapunov_cholesky, GramianFactor};
pub use lyap::{controllability_gramian, lyapunov, observability_gramian, sylvester};
pub use schur::{ordered_schur_stable, RealSchur};
pub use svd::{dominant_triplet, sigma_max, sigma_max_real, sigma_max_to, SingularTriplet};

/// Errors of the dense kernels.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinalgError {
    /// A matrix that must be square is not.
    #[error("matrix is {rows}x{cols}, must be square")]
    NotSquare {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// Operand dimensions do not agree.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A matrix entry is NaN or infinite.
    #[error("non-finite entry in input matrix")]
    NonFinite,
    /// The singular value iteration did not converge.
    #[error("singular value iteration of a {rows}x{cols} matrix did not converge")]
    SvdNoConvergence {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// The Francis QR iteration of the Schur form did not converge.
    #[error("real Schur form of a {n}x{n} matrix did not converge")]
    SchurNoConvergence {
        /// Dimension.
        n: usize,
    },
    /// Two adjacent Schur blocks could not be swapped stably (nearly equal eigenvalues).
    #[error("Schur reordering failed at block {index}: eigenvalues too close to separate")]
    SwapFailed {
        /// Row index of the block.
        index: usize,
    },
    /// `A X + X B = C` is singular: `A` and `−B` share (nearly) an eigenvalue.
    #[error("Sylvester/Lyapunov equation is singular: A and -B have a common eigenvalue")]
    SingularSylvester,
    /// The residual of a computed solution is far above rounding level.
    #[error("solution residual {residual:.3e} exceeds tolerance {tol:.3e} (ill-conditioned)")]
    Residual {
        /// Relative residual achieved.
        residual: f64,
        /// Tolerance.
        tol: f64,
    },
    /// A Gramian was requested for an unstable system.
    #[error("system is not stable (spectral abscissa {abscissa:.3e}); Gramians do not exist")]
    Unstable {
        /// Largest real part of the eigenvalues of A.
        abscissa: f64,
    },
    /// The Hamiltonian has eigenvalues on (or within tolerance of) the imaginary axis.
    #[error("Hamiltonian has {count} eigenvalue(s) on the imaginary axis (min |Re| {min_re:.3e}): no stabilizing Riccati solution")]
    ImaginaryAxisEigenvalues {
        /// Number of eigenvalues within tolerance of the axis.
        count: usize,
        /// Smallest `|Re λ|` found.
        min_re: f64,
        /// Whether an eigenvalue is on the axis beyond its perturbation bound (isolated,
        /// and its real part within its first-order error `κ(λ)·2n·ε·‖H‖`): only then does
        /// the verdict prove that no stabilizing solution exists (see
        /// [`care`](crate::linalg::care)); otherwise it is a tolerance decision.
        certified: bool,
    },
    /// The stable invariant subspace does not have the dimension `n`.
    #[error("Hamiltonian stable subspace has dimension {found}, expected {expected}")]
    StableSubspaceDimension {
        /// Found dimension.
        found: usize,
        /// Expected dimension.
        expected: usize,
    },
    /// `X1` of the stable subspace basis `[X1; X2]` is singular: no stabilizing solution.
    #[error(
        "stable subspace basis X1 is singular (rcond {rcond:.3e}): no stabilizing Riccati solution"
    )]
    SingularX1 {
        /// Reciprocal condition number estimate of `X1`.
        rcond: f64,
    },
    /// The Newton–Kleinman iteration of [`care_kleinman`] has no stable `A` to start from.
    #[error("Newton-Kleinman iteration needs a stable A (spectral abscissa {abscissa:.3e})")]
    KleinmanUnstableStart {
        /// Largest real part of the eigenvalues of `A`.
        abscissa: f64,
    },
    /// A stage of the Newton–Kleinman iteration of [`care_kleinman`] did not converge.
    #[error("Newton-Kleinman iteration did not converge at weight t = {t:.1e} (last correction {correction:.3e} of |X|)")]
    KleinmanNoConvergence {
        /// Continuation weight `t` of the stage (`Q_t = t Q`).
        t: f64,
        /// Last correction relative to `‖X‖_F`.
        correction: f64,
    },
    /// The Newton iteration for the matrix sign function of [`care_sign`] did not converge
    /// (or met a singular iterate: an eigenvalue at the imaginary axis, or rounding).
    #[error("matrix sign iteration did not converge (last relative change {change:.3e} after {iterations} steps)")]
    SignNoConvergence {
        /// Steps taken.
        iterations: usize,
        /// Last relative change `‖Z_{k+1} − Z_k‖₁ / ‖Z_{k+1}‖₁` (`∞` at a singular iterate).
        change: f64,
    },
    /// The computed Riccati solution does not stabilize `A − R X`.
    #[error("Riccati solution is not stabilizing (closed-loop spectral abscissa {abscissa:.3e})")]
    NotStabilizing {
        /// Largest real part of the eigenvalues of `A − R X`.
        abscissa: f64,
    },
}

/// Reciprocal 1-norm condition estimate `1 / (‖M‖₁ ‖M⁻¹‖₁)` together with the inverse, or
/// `None` if `M` is singular to working precision.
pub(crate) fn inverse_with_rcond(
    m: &nalgebra::DMatrix<f64>,
) -> Option<(nalgebra::DMatrix<f64>, f64)> {
    let n = m.nrows();
    if n == 0 {
        return Some((nalgebra::DMatrix::zeros(0, 0), 1.0));
    }
    let inv = m.clone().lu().try_inverse()?;
    let norm1 = |x: &nalgebra::DMatrix<f64>| {
        x.column_iter()
            .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let rcond = 1.0 / (norm1(m) * norm1(&inv));
    if rcond.is_finite() {
        Some((inv, rcond))
    } else {
        None
    }
}

/// Checks that `m` is square with finite entries and returns its order `n`.
///
/// # Errors
/// [`LinalgError::NotSquare`], then [`LinalgError::NonFinite`].
pub(crate) fn square_finite(m: &nalgebra::DMatrix<f64>) -> Result<usize, LinalgError> {
    let n = m.nrows();
    if m.ncols() != n {
        return Err(LinalgError::NotSquare {
            rows: n,
            cols: m.ncols(),
        });
    }
    if !m.iter().all(|x| x.is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    Ok(n)
}

/// The `pq×pq` matrix `K = I_q ⊗ S + σ (Tᵀ ⊗ I_p)` of the map `X ↦ S X + σ X T` on `p×q`
/// matrices `X` stacked by columns (`K vec X = vec(S X + σ X T)`), for `S` `p×p` and `T`
/// `q×q`: the Kronecker form of a small Sylvester equation.
pub(crate) fn sylvester_kron(
    s: &nalgebra::DMatrix<f64>,
    t: &nalgebra::DMatrix<f64>,
    sigma: f64,
) -> nalgebra::DMatrix<f64> {
    let (p, q) = (s.nrows(), t.nrows());
    let mut k = nalgebra::DMatrix::<f64>::zeros(p * q, p * q);
    for j in 0..q {
        for i in 0..p {
            let row = i + j * p;
            for l in 0..p {
                k[(row, l + j * p)] += s[(i, l)];
            }
            for l in 0..q {
                k[(row, i + l * p)] += sigma * t[(l, j)];
            }
        }
    }
    k
}

/// `(M + Mᵀ) / 2`.
pub(crate) fn symmetrize(m: &nalgebra::DMatrix<f64>) -> nalgebra::DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

/// Sweeps of [`balance`] at most (each sweep is `O(n²)`).
const BALANCE_MAX_SWEEPS: usize = 64;

/// Diagonal similarity balancing `D⁻¹ M D` by powers of 2 (Parlett & Reinsch 1969, as in
/// LAPACK's `gebal` without permutations): row and column off-diagonal 1-norms of each
/// index are brought within a factor 2 of each other. The eigenvalues are unchanged and
/// computed more accurately. Unlike `nalgebra::linalg::balancing::balance_parlett_reinsch`
/// the iteration is bounded (that one can loop forever on matrices with entries near the
/// over- and underflow limits), and scaling factors are confined to `2^±512`.
pub fn balance(m: &mut nalgebra::DMatrix<f64>) {
    balance_scaling(m);
}

/// [`balance`], returning the diagonal `d` of `D` (powers of 2, so `D⁻¹ M D` is exact):
/// on return `m` holds `D⁻¹ M D` of the matrix given.
pub fn balance_scaling(m: &mut nalgebra::DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut total = vec![0i32; n];
    if n != m.ncols() || n < 2 || !m.iter().all(|x| x.is_finite()) {
        return vec![1.0; n];
    }
    for _ in 0..BALANCE_MAX_SWEEPS {
        let mut changed = false;
        for i in 0..n {
            // Off-diagonal 1-norms of column and row `i`, summed in index order.
            let data = m.as_slice();
            let (mut c, mut r) = (0.0, 0.0);
            for k in (0..n).filter(|&k| k != i) {
                c += data[i * n + k].abs();
                r += data[k * n + i].abs();
            }
            if c == 0.0 || r == 0.0 || !(c.is_finite() && r.is_finite()) {
                continue;
            }
            let mut e = 0i32;
            let (mut cc, mut rr) = (c, r);
            while cc < rr / 2.0 && total[i] + e < 512 {
                cc *= 2.0;
                rr /= 2.0;
                e += 1;
            }
            while cc >= rr * 2.0 && total[i] + e > -512 {
                cc /= 2.0;
                rr *= 2.0;
                e -= 1;
            }
            if e != 0 && cc + rr < 0.95 * (c + r) {
                changed = true;
                total[i] += e;
                let f = 2f64.powi(e);
                for k in 0..n {
                    m[(k, i)] *= f;
                }
                for k in 0..n {
                    m[(i, k)] /= f;
                }
            }
        }
        if !changed {
            break;
        }
    }
    total.iter().map(|&e| 2f64.powi(e)).collect()
}

#[cfg(test)]
mod balance_tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn balance_keeps_the_spectrum_and_terminates_on_extreme_entries() {
        let m = DMatrix::from_row_slice(3, 3, &[1.0, 1e6, 0.0, 1e-6, 2.0, 1e4, 0.0, 1e-4, 3.0]);
        let mut b = m.clone();
        balance(&mut b);
        assert!(b.norm() < 1e-2 * m.norm());
        // Diagonal entries (a similarity by a diagonal matrix keeps them) and the trace.
        for i in 0..3 {
            assert_eq!(b[(i, i)], m[(i, i)]);
        }
        let ev = |x: &DMatrix<f64>| {
            let mut v: Vec<f64> = eigenvalues(x).unwrap().iter().map(|z| z.re).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        for (a, c) in ev(&m).iter().zip(ev(&b)) {
            assert!((a - c).abs() <= 1e-9 * (1.0 + a.abs()));
        }
        let mut extreme =
            DMatrix::from_row_slice(2, 2, &[1e-300, 1e300, 1e-300, f64::MIN_POSITIVE]);
        balance(&mut extreme);
        assert!(extreme.iter().all(|x| x.is_finite()));
    }
}
