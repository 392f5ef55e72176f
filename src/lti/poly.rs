//! Real polynomials, all in **descending** coefficients: `p = [p0, p1, …, pn]` is
//! `p(s) = p0 sⁿ + p1 sⁿ⁻¹ + … + pn`.
//!
//! - [`poly_mul`]: the product (the coefficient convolution `(a b)_k = Σ_{i+j=k} a_i b_j`);
//! - [`poly_add`], [`poly_reflect`] (`p(−s)`), [`poly_eval`] (Horner's rule);
//! - [`poly_roots`]: roots as the eigenvalues of the balanced companion matrix with a
//!   Newton polish, [`poly_from_roots`], [`is_hurwitz`];
//! - [`reversed`]: the coefficient list of a polynomial built by increasing powers (least
//!   squares unknowns are ordered that way) in the order used here.
//!
//! References: B. N. Parlett & C. Reinsch, "Balancing a matrix for calculation of
//! eigenvalues and eigenvectors", Numer. Math. 13, 1969; A. Edelman & H. Murakami,
//! "Polynomial roots from companion matrix eigenvalues", Math. Comp. 64(210), 1995.

use nalgebra::DMatrix;
use num_complex::Complex64;

/// Newton steps tried per root after the companion-matrix eigenvalues: the eigenvalues
/// are already backward stable, so a few steps reach the attainable accuracy.
const NEWTON_POLISH_STEPS: usize = 4;

/// A polynomial that cannot be handled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolyError {
    /// A polynomial is identically zero.
    #[error("polynomial is identically zero")]
    ZeroPolynomial,
    /// A coefficient is not finite.
    #[error("polynomial[{index}] = {value} is not finite")]
    NonFinite {
        /// Index of the coefficient.
        index: usize,
        /// Value found.
        value: f64,
    },
    /// The eigenvalue iteration for polynomial roots did not converge.
    #[error("polynomial root finding did not converge (degree {degree})")]
    RootsNotConverged {
        /// Degree of the polynomial.
        degree: usize,
    },
}

/// Multiplies two polynomials.
pub fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// Evaluates a polynomial at a complex point by Horner's rule.
pub fn poly_eval(p: &[f64], s: Complex64) -> Complex64 {
    p.iter()
        .fold(Complex64::new(0.0, 0.0), |acc, &c| acc * s + c)
}

/// The coefficients in the opposite order: `[c0, c1, …, cn]` of `c0 + c1 s + … + cn sⁿ`
/// becomes the descending `[cn, …, c1, c0]` (and back).
pub fn reversed(p: &[f64]) -> Vec<f64> {
    p.iter().rev().copied().collect()
}

/// Sum of two polynomials of possibly different degrees (aligned at the constant term).
pub fn poly_add(a: &[f64], b: &[f64]) -> Vec<f64> {
    let n = a.len().max(b.len());
    let mut out = vec![0.0; n];
    for (i, &c) in a.iter().enumerate() {
        out[n - a.len() + i] += c;
    }
    for (i, &c) in b.iter().enumerate() {
        out[n - b.len() + i] += c;
    }
    out
}

/// Coefficients of `p(−s)`: the signs of the odd powers reversed.
pub fn poly_reflect(p: &[f64]) -> Vec<f64> {
    let n = p.len();
    p.iter()
        .enumerate()
        .map(|(i, &c)| if (n - 1 - i) % 2 == 1 { -c } else { c })
        .collect()
}

/// Roots of a real polynomial `p(x) = p[0] xⁿ + … + p[n]` (descending coefficients).
///
/// Method: eigenvalues of the companion matrix after Parlett–Reinsch balancing (real
/// Schur form), then up to a few Newton steps on `p` for each root, kept only when they
/// reduce `|p(x)|`. Complex roots are returned in exactly conjugate pairs.
///
/// # Errors
/// [`PolyError::ZeroPolynomial`] if every coefficient is zero,
/// [`PolyError::NonFinite`] for a NaN or infinite coefficient,
/// [`PolyError::RootsNotConverged`] if the Schur iteration fails.
pub fn poly_roots(p: &[f64]) -> Result<Vec<Complex64>, PolyError> {
    if let Some((index, &value)) = p.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(PolyError::NonFinite { index, value });
    }
    let first = p
        .iter()
        .position(|&x| x != 0.0)
        .ok_or(PolyError::ZeroPolynomial)?;
    let p = &p[first..];
    // Roots at zero: trailing zero coefficients.
    let last = p.iter().rposition(|&x| x != 0.0).unwrap_or(0);
    let zeros_at_origin = p.len() - 1 - last;
    let q = &p[..=last];
    let n = q.len() - 1;
    let mut roots = vec![Complex64::new(0.0, 0.0); zeros_at_origin];
    if n == 0 {
        return Ok(roots);
    }
    if n == 1 {
        roots.push(Complex64::new(-q[1] / q[0], 0.0));
        return Ok(roots);
    }
    let mut comp = DMatrix::zeros(n, n);
    for j in 0..n {
        comp[(0, j)] = -q[j + 1] / q[0];
    }
    for i in 1..n {
        comp[(i, i - 1)] = 1.0;
    }
    if !comp.iter().all(|v| v.is_finite()) {
        return Err(PolyError::RootsNotConverged { degree: n });
    }
    crate::linalg::balance(&mut comp);
    let schur = nalgebra::linalg::Schur::try_new(comp, f64::EPSILON, 1000 * n)
        .ok_or(PolyError::RootsNotConverged { degree: n })?;
    let eig = schur.complex_eigenvalues();
    let mut reals = Vec::new();
    let mut uppers = Vec::new();
    let mut lowers = 0usize;
    for z in eig.iter() {
        if !(z.re.is_finite() && z.im.is_finite()) {
            return Err(PolyError::RootsNotConverged { degree: n });
        }
        if z.im == 0.0 {
            reals.push(z.re);
        } else if z.im > 0.0 {
            uppers.push(*z);
        } else {
            lowers += 1;
        }
    }
    if lowers != uppers.len() {
        return Err(PolyError::RootsNotConverged { degree: n });
    }
    for r in reals {
        roots.push(newton_polish(q, Complex64::new(r, 0.0), true));
    }
    for z in uppers {
        let z = newton_polish(q, z, false);
        roots.push(z);
        roots.push(z.conj());
    }
    Ok(roots)
}

/// Up to [`NEWTON_POLISH_STEPS`] Newton steps on `p` from `z0` (real steps for a real
/// root), each kept only if it reduces `|p(z)|`.
fn newton_polish(p: &[f64], z0: Complex64, real: bool) -> Complex64 {
    let eval = |z: Complex64| -> (Complex64, Complex64) {
        let mut v = Complex64::new(0.0, 0.0);
        let mut dv = Complex64::new(0.0, 0.0);
        for &c in p {
            dv = dv * z + v;
            v = v * z + c;
        }
        (v, dv)
    };
    let mut z = z0;
    let (mut v, _) = eval(z);
    for _ in 0..NEWTON_POLISH_STEPS {
        let (vz, dz) = eval(z);
        if dz.norm() == 0.0 {
            break;
        }
        let mut step = vz / dz;
        if real {
            step.im = 0.0;
        }
        let cand = z - step;
        let (vc, _) = eval(cand);
        if vc.norm() < v.norm() {
            z = cand;
            v = vc;
        } else {
            break;
        }
    }
    z
}

/// Monic real polynomial with the given roots; complex roots must come in
/// conjugate pairs (the imaginary parts of the product are dropped).
pub fn poly_from_roots(roots: &[Complex64]) -> Vec<f64> {
    let mut acc = vec![Complex64::new(1.0, 0.0)];
    for &r in roots {
        let mut next = vec![Complex64::new(0.0, 0.0); acc.len() + 1];
        for (i, &a) in acc.iter().enumerate() {
            next[i] += a;
            next[i + 1] -= a * r;
        }
        acc = next;
    }
    acc.iter().map(|c| c.re).collect()
}

/// `true` if every root of `p` has a negative real part.
///
/// # Errors
/// As [`poly_roots`].
pub fn is_hurwitz(p: &[f64]) -> Result<bool, PolyError> {
    Ok(poly_roots(p)?.iter().all(|z| z.re < 0.0))
}
