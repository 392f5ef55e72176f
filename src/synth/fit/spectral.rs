//! Spectral factors of the G-scale pair and of even polynomials.
//!
//! References: P. M. Young, Int. J. Control 65(3), 1996; G. T. Wilson, SIAM J. Numer.
//! Anal. 6(1), 1969 (full citations in [`super`]).

use super::g_scale::is_para_skew;
use super::*;
use crate::lti::poly::{is_hurwitz, poly_add, poly_from_roots, poly_mul, poly_reflect, poly_roots};
use num_complex::Complex64;

/// The Hurwitz factor `d` (descending) of an even polynomial `p(s) = d(s) d(−s)` that is
/// positive on the imaginary axis.
///
/// # Errors
/// [`FitError::InvalidTransferFunction`] if `p` has odd powers, is not positive on the
/// axis or has a root on it; root-finding errors.
pub fn even_spectral_factor(p: &[f64]) -> Result<Vec<f64>, FitError> {
    let first = p
        .iter()
        .position(|&x| x != 0.0)
        .ok_or(FitError::ZeroPolynomial)?;
    let p = &p[first..];
    let deg = p.len() - 1;
    if deg % 2 == 1 || p.iter().skip(1).step_by(2).any(|&c| c != 0.0) {
        return Err(FitError::InvalidTransferFunction(
            "polynomial is not even".into(),
        ));
    }
    let k = deg / 2;
    let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
    if p[0] * sign <= 0.0 || p[deg] <= 0.0 {
        return Err(FitError::InvalidTransferFunction(
            "even polynomial is not positive on the imaginary axis".into(),
        ));
    }
    let py: Vec<f64> = p.iter().step_by(2).copied().collect();
    let yroots = poly_roots(&py)?;
    let sroots: Vec<Complex64> = yroots.iter().map(|&y| -y.sqrt()).collect();
    if sroots.len() != k || sroots.iter().any(|z| z.re >= 0.0) {
        return Err(FitError::InvalidTransferFunction(
            "even polynomial has a root on the imaginary axis".into(),
        ));
    }
    let c = (p[0] * sign).sqrt();
    Ok(poly_from_roots(&sroots).iter().map(|x| x * c).collect())
}

/// The stable, minimum-phase spectral factor of `1 + G_h~ G_h`, inverted:
///
/// ```text
///   G_h = n / m,    e(s) e(−s) = m(s) m(−s) + n(s) n(−s),
///   G_s = m / e          (G_h stable),
///   G_s = d² / e         (G_h para-skew, m = ± d d~ with d Hurwitz),
/// ```
///
/// so `G_s~ G_s = (1 + G_h~ G_h)⁻¹` and `|G_s(jω)|² (1 + |G_h(jω)|²) = 1`.
///
/// Assumptions: `G_h` proper, and stable or para-skew ([`is_para_skew`]); then `e` has
/// the degree of `m` and all its roots strictly in the left half-plane, since
/// `|m(jω)|² + |n(jω)|² > 0`.
///
/// Method: `q(s) = d d~ + n n~` is even; its roots in `y = s²` give `s = −√y` (the
/// left-half-plane root of each pair), `e = √(d₀² + n₀²) Π (s − sᵣ)` with `d₀, n₀` the
/// `s^k` coefficients; then Newton steps on the coefficient equations `e e~ = q`
/// (Wilson 1969), kept while they reduce the residual. Frequencies are normalised by
/// `|e(0)/e₀|^{1/k}` internally.
///
/// # Errors
/// [`FitError::InvalidTransferFunction`] for an improper `G_h`, or one that is neither
/// stable nor para-skew, [`FitError::RootsNotConverged`] if root finding fails.
pub fn g_spectral_factor(gh: &TransferFunction) -> Result<TransferFunction, FitError> {
    let k = gh.order();
    if gh.num.len() > gh.den.len() {
        return Err(FitError::InvalidTransferFunction("G_h is improper".into()));
    }
    if k == 0 {
        let c = gh.num[0] / gh.den[0];
        return TransferFunction::new(&[1.0 / (1.0 + c * c).sqrt()], &[1.0])
            .map_err(|e| FitError::Numerical(e.to_string()));
    }
    let skew = is_para_skew(gh);
    if !skew && !is_hurwitz(&gh.den)? {
        return Err(FitError::InvalidTransferFunction(
            "G_h is neither stable nor para-skew".into(),
        ));
    }
    // Normalise: den monic, frequency scale wc = |d(0)|^(1/k).
    let lead = gh.den[0];
    let den: Vec<f64> = gh.den.iter().map(|x| x / lead).collect();
    let mut num = vec![0.0; den.len() - gh.num.len()];
    num.extend(gh.num.iter().map(|x| x / lead));
    let wc = den[k].abs().powf(1.0 / k as f64).max(f64::MIN_POSITIVE);
    let scale = |p: &[f64]| -> Vec<f64> {
        // p(wc ŝ) / wc^k, descending.
        p.iter()
            .enumerate()
            .map(|(i, &c)| c * wc.powi(k as i32 - i as i32) / wc.powi(k as i32))
            .collect()
    };
    let dn = scale(&den);
    let nn = scale(&num);
    let q = poly_add(
        &poly_mul(&dn, &poly_reflect(&dn)),
        &poly_mul(&nn, &poly_reflect(&nn)),
    );
    // q has degree 2k and only even powers: coefficients in y = s².
    let qy: Vec<f64> = q.iter().step_by(2).copied().collect();
    let yroots = poly_roots(&qy)?;
    if yroots.len() != k {
        return Err(FitError::Numerical(format!(
            "spectral factor: {} roots for degree {k}",
            yroots.len()
        )));
    }
    let sroots: Vec<Complex64> = yroots.iter().map(|&y| -y.sqrt()).collect();
    if sroots.iter().any(|z| z.re >= 0.0) {
        return Err(FitError::Numerical(
            "spectral factor has a root on the imaginary axis".into(),
        ));
    }
    let c0 = (dn[0] * dn[0] + nn[0] * nn[0]).sqrt();
    let mut e: Vec<f64> = poly_from_roots(&sroots).iter().map(|x| x * c0).collect();
    wilson_refine(&mut e, &q);
    if !is_hurwitz(&e)? {
        return Err(FitError::Numerical("spectral factor is not stable".into()));
    }
    // Numerator: dn itself for a stable G_h; for a para-skew G_h = n/(d d~) the
    // minimum-phase d² (|d(jω)|⁴ = dn(jω)², dn = ± d d~ after normalisation).
    let gs_num = if skew {
        let sign = if dn[k] > 0.0 { 1.0 } else { -1.0 };
        let pos: Vec<f64> = dn.iter().map(|x| x * sign).collect();
        let d = even_spectral_factor(&pos)?;
        poly_mul(&d, &d)
    } else {
        dn
    };
    // Back to physical frequency: G_s = num(ŝ)/e(ŝ) with ŝ = s/wc; multiply by wc^k.
    let unscale = |p: &[f64]| -> Vec<f64> {
        p.iter()
            .enumerate()
            .map(|(i, &c)| c * wc.powi(i as i32))
            .collect()
    };
    TransferFunction::new(&unscale(&gs_num), &unscale(&e))
        .map_err(|err| FitError::Numerical(err.to_string()))
}

/// Residual of the even coefficients of `e e~ − q` (descending `e`, degree k).
pub(super) fn spectral_residual(e: &[f64], q: &[f64]) -> Vec<f64> {
    let p = poly_mul(e, &poly_reflect(e));
    p.iter().zip(q).step_by(2).map(|(a, b)| a - b).collect()
}

/// Newton (Wilson) refinement of `e e~ = q`, keeping a step only if it lowers the
/// residual norm.
pub(super) fn wilson_refine(e: &mut Vec<f64>, q: &[f64]) {
    let k = e.len() - 1;
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut r = spectral_residual(e, q);
    for _ in 0..3 {
        let rn = norm(&r);
        if rn == 0.0 {
            break;
        }
        // Jacobian of the even coefficients with respect to e: d(e e~) = de e~ + e de~.
        let mut jac = DMatrix::<f64>::zeros(k + 1, k + 1);
        for col in 0..=k {
            let mut unit = vec![0.0; k + 1];
            unit[col] = 1.0;
            let dp = poly_add(
                &poly_mul(&unit, &poly_reflect(e)),
                &poly_mul(e, &poly_reflect(&unit)),
            );
            for (row, v) in dp.iter().step_by(2).enumerate() {
                jac[(row, col)] = *v;
            }
        }
        let rhs = DVector::from_iterator(k + 1, r.iter().map(|x| -x));
        let Some(step) = jac.lu().solve(&rhs) else {
            break;
        };
        let cand: Vec<f64> = e.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
        let rc = spectral_residual(&cand, q);
        if norm(&rc) < rn {
            *e = cand;
            r = rc;
        } else {
            break;
        }
    }
}
