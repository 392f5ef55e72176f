//! Scalar transfer functions `N(s)/D(s)` and their state-space realizations.

use super::poly::{poly_eval, poly_mul};
use super::{LtiError, StateSpace};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// A proper SISO transfer function `num(s)/den(s)`, coefficients in descending powers
/// of `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    /// Numerator coefficients, highest power first.
    pub num: Vec<f64>,
    /// Denominator coefficients, highest power first.
    pub den: Vec<f64>,
}

fn trim(p: &[f64]) -> Vec<f64> {
    let first = p.iter().position(|&x| x != 0.0).unwrap_or(p.len());
    if first == p.len() {
        vec![0.0]
    } else {
        p[first..].to_vec()
    }
}

impl TransferFunction {
    /// Builds `num/den` after stripping leading zeros.
    ///
    /// # Errors
    /// [`LtiError::ZeroDenominator`] for a zero denominator, [`LtiError::Improper`] if
    /// `deg num > deg den`, [`LtiError::NonFinite`] for NaN or infinite coefficients, or
    /// finite ones whose realization ([`TransferFunction::to_state_space`]: coefficients
    /// divided by the leading denominator coefficient, `bᵢ − b₀ aᵢ`) overflows.
    pub fn new(num: &[f64], den: &[f64]) -> Result<Self, LtiError> {
        if num.iter().chain(den).any(|x| !x.is_finite()) {
            return Err(LtiError::NonFinite("transfer function"));
        }
        let num = trim(num);
        let den = trim(den);
        if den == [0.0] {
            return Err(LtiError::ZeroDenominator);
        }
        if num.len() > den.len() {
            return Err(LtiError::Improper {
                num: num.len() - 1,
                den: den.len() - 1,
            });
        }
        let tf = Self { num, den };
        if !tf.realization_is_finite() {
            return Err(LtiError::NonFinite("transfer function realization"));
        }
        Ok(tf)
    }

    /// `k · Π(s − zᵢ) / Π(s − pᵢ)` for real zeros and poles.
    ///
    /// # Errors
    /// As [`TransferFunction::new`].
    pub fn from_zpk(zeros: &[f64], poles: &[f64], k: f64) -> Result<Self, LtiError> {
        let num = zeros
            .iter()
            .fold(vec![k], |acc, &z| poly_mul(&acc, &[1.0, -z]));
        let den = poles
            .iter()
            .fold(vec![1.0], |acc, &p| poly_mul(&acc, &[1.0, -p]));
        Self::new(&num, &den)
    }

    /// `true` if every entry of [`TransferFunction::to_state_space`] is finite.
    fn realization_is_finite(&self) -> bool {
        let lead = self.den[0];
        let n = self.den.len() - 1;
        let pad = n + 1 - self.num.len();
        let b0 = if pad == 0 { self.num[0] / lead } else { 0.0 };
        b0.is_finite()
            && (1..=n).all(|i| {
                let ai = self.den[i] / lead;
                let bi = if i >= pad {
                    self.num[i - pad] / lead
                } else {
                    0.0
                };
                ai.is_finite() && (bi - b0 * ai).is_finite()
            })
    }

    /// A constant gain.
    pub fn constant(k: f64) -> Self {
        Self {
            num: vec![k],
            den: vec![1.0],
        }
    }

    /// Degree of the denominator (the McMillan degree if coprime).
    pub fn order(&self) -> usize {
        self.den.len() - 1
    }

    /// Value at a complex point.
    pub fn eval(&self, s: Complex64) -> Complex64 {
        poly_eval(&self.num, s) / poly_eval(&self.den, s)
    }

    /// Roots of the denominator (poles), by the eigenvalues of the companion matrix.
    pub fn poles(&self) -> Vec<Complex64> {
        self.to_state_space().poles()
    }

    /// Observable canonical realization with one input and one output.
    ///
    /// With `den = s^n + a₁ s^{n−1} + … + aₙ` (normalized) and `num = b₀ s^n + … + bₙ`:
    /// `D = b₀`, and the strictly proper part `Σ (bᵢ − b₀ aᵢ) s^{n−i}` sits in `C`
    /// of the controllable companion form.
    pub fn to_state_space(&self) -> StateSpace {
        let lead = self.den[0];
        let den: Vec<f64> = self.den.iter().map(|x| x / lead).collect();
        let n = den.len() - 1;
        let mut num = vec![0.0; n + 1 - self.num.len()];
        num.extend(self.num.iter().map(|x| x / lead));
        let d0 = num[0];
        let mut a = DMatrix::zeros(n, n);
        for i in 0..n.saturating_sub(1) {
            a[(i, i + 1)] = 1.0;
        }
        for j in 0..n {
            // last row: −a_n … −a_1
            a[(n - 1, j)] = -den[n - j];
        }
        let mut b = DMatrix::zeros(n, 1);
        if n > 0 {
            b[(n - 1, 0)] = 1.0;
        }
        let c = DMatrix::from_fn(1, n, |_, j| num[n - j] - d0 * den[n - j]);
        let d = DMatrix::from_element(1, 1, d0);
        StateSpace::new(a, b, c, d).expect(
            "companion realization is consistent and finite (checked by TransferFunction::new)",
        )
    }

    /// `true` if every pole has negative real part.
    pub fn is_stable(&self) -> bool {
        self.order() == 0 || self.to_state_space().spectral_abscissa() < 0.0
    }
}

/// Diagonal system `diag(g₁, …, g_k)` of scalar transfer functions, one input and one
/// output each.
pub fn diag_tf(gs: &[TransferFunction]) -> StateSpace {
    gs.iter()
        .map(TransferFunction::to_state_space)
        .reduce(|acc, g| acc.append(&g))
        .unwrap_or_else(|| StateSpace::gain(DMatrix::zeros(0, 0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overflowing_realization_is_an_error() {
        // 1e308 s / (s + 10): b0 = 1e308, b1 − b0 a1 = −1e309 overflows (found by fuzzing
        // the config overrides, tests/data/fuzz/w_p3_gain_overflow.set)
        assert!(matches!(
            TransferFunction::from_zpk(&[0.0], &[-10.0], 1e308),
            Err(LtiError::NonFinite(_))
        ));
        assert!(matches!(
            TransferFunction::new(&[1.0], &[1e-310, 1.0]),
            Err(LtiError::NonFinite(_))
        ));
        let ok = TransferFunction::from_zpk(&[0.0], &[-10.0], 1e300).unwrap();
        assert!(ok.to_state_space().c.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn realization_matches_rational_function() {
        let tfs = [
            TransferFunction::new(&[1.875, 3.75], &[1.0, 25.0]).unwrap(),
            TransferFunction::new(&[2.0, 0.0, 1.0], &[3.0, 1.0, 4.0]).unwrap(),
            TransferFunction::new(&[1.0], &[1.0, 2.0, 3.0, 4.0]).unwrap(),
            TransferFunction::constant(0.004),
        ];
        for g in &tfs {
            let ss = g.to_state_space();
            assert_eq!(ss.nstates(), g.order());
            for &w in &[0.0, 0.5, 7.0, 300.0] {
                let s = Complex64::new(0.0, w);
                let a = ss.freq_response(w).unwrap()[(0, 0)];
                let b = g.eval(s);
                assert!((a - b).norm() < 1e-12 * (1.0 + b.norm()), "{g:?} at {w}");
            }
        }
    }

    #[test]
    fn improper_and_zero_denominators_are_rejected() {
        assert!(matches!(
            TransferFunction::new(&[1.0, 0.0], &[1.0]),
            Err(LtiError::Improper { num: 1, den: 0 })
        ));
        assert_eq!(
            TransferFunction::new(&[1.0], &[0.0, 0.0]),
            Err(LtiError::ZeroDenominator)
        );
    }

    #[test]
    fn zpk_and_stability() {
        let g = TransferFunction::from_zpk(&[-2.0], &[-25.0], 1.875).unwrap();
        assert_eq!(g.num, vec![1.875, 3.75]);
        assert_eq!(g.den, vec![1.0, 25.0]);
        assert!(g.is_stable());
        assert!(!TransferFunction::from_zpk(&[], &[1.0], 1.0)
            .unwrap()
            .is_stable());
    }
}
