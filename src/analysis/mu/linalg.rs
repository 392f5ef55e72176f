//! Small dense helpers shared by the μ bounds: Hermitian eigen, extreme singular values.

use super::MuError;
use crate::linalg::LinalgError;
use crate::lti::CMatrix;
use nalgebra::DVector;
use num_complex::Complex64;

/// Eigen-decomposition `A = V Λ V*` of the Hermitian part of `a`.
///
/// # Errors
/// [`MuError::NoConvergence`] if the symmetric QR iteration does not converge.
pub(crate) fn herm_eig(a: &CMatrix) -> Result<(DVector<f64>, CMatrix), MuError> {
    let n = a.nrows();
    let h = CMatrix::from_fn(n, n, |i, j| (a[(i, j)] + a[(j, i)].conj()) * 0.5);
    let e = nalgebra::linalg::SymmetricEigen::try_new(h, f64::EPSILON, 1000 * n.max(1))
        .ok_or(MuError::NoConvergence("Hermitian eigenvalue iteration"))?;
    Ok((e.eigenvalues, e.eigenvectors))
}

/// The Gram matrix `N* N` (exactly Hermitian: each entry below the diagonal is the
/// conjugate of the one above, the diagonal real), from the column inner products.
pub(crate) fn gram(n: &CMatrix) -> CMatrix {
    let (p, q) = n.shape();
    let cols = n.as_slice();
    let mut a = CMatrix::zeros(q, q);
    for j in 0..q {
        let cj = &cols[j * p..(j + 1) * p];
        for i in 0..j {
            let ci = &cols[i * p..(i + 1) * p];
            let s: Complex64 = ci.iter().zip(cj).map(|(x, y)| x.conj() * y).sum();
            a[(i, j)] = s;
            a[(j, i)] = s.conj();
        }
        a[(j, j)] = Complex64::new(cj.iter().map(|z| z.norm_sqr()).sum(), 0.0);
    }
    a
}

/// Largest eigenvalue of the Hermitian part of `a`.
///
/// # Errors
/// As [`herm_eig`].
pub(crate) fn herm_max_eig(a: &CMatrix) -> Result<f64, MuError> {
    let n = a.nrows();
    if n == 0 {
        return Ok(f64::NEG_INFINITY);
    }
    let h = CMatrix::from_fn(n, n, |i, j| (a[(i, j)] + a[(j, i)].conj()) * 0.5);
    let e = nalgebra::linalg::SymmetricEigen::try_new(h, f64::EPSILON, 1000 * n.max(1))
        .ok_or(MuError::NoConvergence("Hermitian eigenvalue iteration"))?;
    Ok(e.eigenvalues
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max))
}

/// Singular values of `a` (unsorted).
///
/// # Errors
/// [`MuError::NoConvergence`] if the SVD iteration does not converge.
pub(crate) fn singular_values(a: &CMatrix) -> Result<DVector<f64>, MuError> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return Ok(DVector::zeros(0));
    }
    let svd = nalgebra::linalg::SVD::try_new(a.clone(), false, false, f64::EPSILON, 0)
        .ok_or(MuError::NoConvergence("singular value iteration"))?;
    Ok(svd.singular_values)
}

/// `σ̄(a)` by [`crate::linalg::sigma_max_to`], converged to `eps` (the certificates are
/// checked at rounding level).
///
/// # Errors
/// [`MuError::NonFinite`] for a NaN or infinite entry, [`MuError::NoConvergence`] if the
/// SVD iteration does not converge.
pub(crate) fn sigma_max(a: &CMatrix) -> Result<f64, MuError> {
    crate::linalg::sigma_max_to(a, f64::EPSILON).map_err(|e| match e {
        LinalgError::NonFinite => MuError::NonFinite,
        _ => MuError::NoConvergence("singular value iteration"),
    })
}

/// The complex unit `j`.
pub(crate) const J: Complex64 = Complex64::new(0.0, 1.0);

/// A real number as a complex one.
pub(crate) fn c(x: f64) -> Complex64 {
    Complex64::new(x, 0.0)
}
