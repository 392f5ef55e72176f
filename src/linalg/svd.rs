//! The largest singular value `σ̄(M) = max_i σ_i(M) = ‖M‖₂` of a dense real or complex
//! matrix, with a guard against non-finite entries.
//!
//! Method: the singular values of the Golub–Kahan bidiagonalization, by implicitly shifted
//! QR sweeps on the bidiagonal (nalgebra's `SVD`, no singular vectors), stopped when the
//! off-diagonal entries are below `eps` relative to their neighbours ([`SVD_DEFAULT_EPS`],
//! or a tighter `eps` through [`sigma_max_to`]); `σ̄` is their maximum. The SVD is backward stable, so the computed `σ̄`
//! is within `O(eps)·‖M‖₂` of the exact one (Golub & Van Loan 2013, §8.6). A NaN or
//! infinite entry is refused before the iteration, which would otherwise not converge.
//! An empty matrix has `σ̄ = 0`.
//!
//! Reference: G. H. Golub & C. F. Van Loan, *Matrix Computations*, 4th ed., 2013, §8.6.

use super::LinalgError;
use nalgebra::{ComplexField, DMatrix};
use num_complex::Complex64;

/// Bidiagonal QR sweeps allowed per row or column before the SVD is declared not converged
/// (a safety bound: the iteration converges in a few sweeps per singular value).
pub const SVD_SWEEPS_PER_DIMENSION: usize = 1000;

/// Default convergence threshold of the bidiagonal QR iteration, `5 eps` (nalgebra's
/// default: deflation at a few ulps of the neighbouring diagonal entries).
pub const SVD_DEFAULT_EPS: f64 = 5.0 * f64::EPSILON;

/// `σ̄(m)` of a complex matrix (`0` if `m` is empty), at [`SVD_DEFAULT_EPS`].
///
/// # Errors
/// [`LinalgError::NonFinite`] for a NaN or infinite entry, [`LinalgError::SvdNoConvergence`]
/// if the SVD iteration does not converge within its bound.
pub fn sigma_max(m: &DMatrix<Complex64>) -> Result<f64, LinalgError> {
    sigma_max_of(m, SVD_DEFAULT_EPS)
}

/// `σ̄(m)` of a complex matrix with the iteration's convergence threshold `eps` (e.g.
/// `f64::EPSILON`, for values that certify bounds to rounding level).
///
/// # Errors
/// As [`sigma_max`].
pub fn sigma_max_to(m: &DMatrix<Complex64>, eps: f64) -> Result<f64, LinalgError> {
    sigma_max_of(m, eps)
}

/// `σ̄(m)` of a real matrix (`0` if `m` is empty), at [`SVD_DEFAULT_EPS`].
///
/// # Errors
/// As [`sigma_max`].
pub fn sigma_max_real(m: &DMatrix<f64>) -> Result<f64, LinalgError> {
    sigma_max_of(m, SVD_DEFAULT_EPS)
}

fn sigma_max_of<T: ComplexField<RealField = f64>>(
    m: &DMatrix<T>,
    eps: f64,
) -> Result<f64, LinalgError> {
    let (rows, cols) = m.shape();
    if rows == 0 || cols == 0 {
        return Ok(0.0);
    }
    if !m.iter().all(|x| x.clone().is_finite()) {
        return Err(LinalgError::NonFinite);
    }
    let sweeps = SVD_SWEEPS_PER_DIMENSION * rows.max(cols);
    let svd = nalgebra::linalg::SVD::try_new_unordered(m.clone(), false, false, eps, sweeps)
        .ok_or(LinalgError::SvdNoConvergence { rows, cols })?;
    Ok(svd.singular_values.iter().copied().fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectral_norm_of_known_matrices_and_guards() {
        let d = DMatrix::from_row_slice(2, 3, &[3.0, 0.0, 0.0, 0.0, -4.0, 0.0]);
        assert!((sigma_max_real(&d).unwrap() - 4.0).abs() <= 4.0 * f64::EPSILON * 4.0);
        let z = d.map(|x| Complex64::new(0.0, x));
        assert!((sigma_max(&z).unwrap() - 4.0).abs() <= 4.0 * f64::EPSILON * 4.0);
        assert_eq!(sigma_max(&DMatrix::zeros(0, 3)).unwrap(), 0.0);
        let mut bad = z.clone();
        bad[(1, 2)] = Complex64::new(f64::NAN, 0.0);
        assert_eq!(sigma_max(&bad), Err(LinalgError::NonFinite));
        let mut inf = d.clone();
        inf[(0, 0)] = f64::INFINITY;
        assert_eq!(sigma_max_real(&inf), Err(LinalgError::NonFinite));
    }
}
