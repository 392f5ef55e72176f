//! H∞ norm of a stable system by a frequency sweep with local refinement.

use super::ReduceError;
use crate::lti::{FrequencyEvaluator, StateSpace};

/// Default number of log-spaced grid frequencies.
pub const DEFAULT_SWEEP_POINTS: usize = 400;
/// Default number of local maxima refined by golden-section search.
pub const DEFAULT_SWEEP_REFINE: usize = 8;
/// Default relative width of the final golden-section bracket in `log ω`.
pub const DEFAULT_SWEEP_TOL: f64 = 1e-9;

/// Settings of [`sweep_hinf_norm`].
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSettings {
    /// Log-spaced grid points between `min|λ|/100` and `max|λ|·100` (`λ` the poles);
    /// the pole magnitudes and imaginary parts, `ω = 0` and `ω = ∞` are added.
    pub points: usize,
    /// How many of the largest local maxima of the grid are refined.
    pub refine: usize,
    /// Golden-section stopping width in `ln ω`.
    pub tol: f64,
}

impl Default for SweepSettings {
    fn default() -> Self {
        Self {
            points: DEFAULT_SWEEP_POINTS,
            refine: DEFAULT_SWEEP_REFINE,
            tol: DEFAULT_SWEEP_TOL,
        }
    }
}

/// Peak of `σ̄(G(jω))` found by [`sweep_hinf_norm`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepResult {
    /// The largest `σ̄(G(jω))` found, a lower bound on `‖G‖∞`.
    pub norm: f64,
    /// Frequency of the peak in rad/s (`f64::INFINITY` if attained by `D`).
    pub omega: f64,
}

/// `max_ω σ̄(G(jω))` by a dense frequency sweep: a log grid spanning the poles, plus the
/// poles' magnitudes and imaginary parts, `ω = 0` and `ω = ∞`, then golden-section
/// refinement in `ln ω` around the largest local maxima.
///
/// This is a *sweep*: the result is a lower bound on `‖G‖∞`, equal to it to the
/// refinement tolerance whenever the grid brackets the global peak (always the case for
/// peaks wider than the grid spacing, and for resonances, whose frequencies are on the
/// grid). It is meant for verifying reduction errors; a bisection method (Bruinsma &
/// Steinbuch 1990) gives a certified value.
///
/// # Errors
/// [`ReduceError::Lti`] (`SingularFrequency`) if a grid frequency hits a pole on the
/// imaginary axis.
pub fn sweep_hinf_norm(
    sys: &StateSpace,
    settings: &SweepSettings,
) -> Result<SweepResult, ReduceError> {
    let sigma_at_inf = sigma_max_real(&sys.d);
    if sys.nstates() == 0 {
        return Ok(SweepResult {
            norm: sigma_at_inf,
            omega: f64::INFINITY,
        });
    }
    let ev = FrequencyEvaluator::new(sys);
    let eval = |w: f64| -> Result<f64, ReduceError> {
        let g = ev.eval(w)?;
        Ok(g.singular_values().iter().copied().fold(0.0, f64::max))
    };
    let poles = sys.poles();
    let mags: Vec<f64> = poles
        .iter()
        .map(|p| p.norm())
        .filter(|m| *m > 0.0)
        .collect();
    let lo = mags.iter().copied().fold(f64::INFINITY, f64::min).min(1.0) / 100.0;
    let hi = mags.iter().copied().fold(0.0, f64::max).max(1.0) * 100.0;
    let mut grid: Vec<f64> = crate::lti::logspace(lo, hi, settings.points.max(2));
    grid.extend(mags.iter().copied());
    grid.extend(poles.iter().map(|p| p.im.abs()).filter(|w| *w > 0.0));
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let values: Vec<f64> = grid.iter().map(|&w| eval(w)).collect::<Result<_, _>>()?;
    let mut best = SweepResult {
        norm: sigma_at_inf,
        omega: f64::INFINITY,
    };
    let at_zero = eval(0.0)?;
    if at_zero > best.norm {
        best = SweepResult {
            norm: at_zero,
            omega: 0.0,
        };
    }
    let mut peaks: Vec<usize> = (0..grid.len())
        .filter(|&i| {
            let left = if i == 0 {
                f64::NEG_INFINITY
            } else {
                values[i - 1]
            };
            let right = values.get(i + 1).copied().unwrap_or(f64::NEG_INFINITY);
            values[i] >= left && values[i] >= right
        })
        .collect();
    peaks.sort_by(|&i, &j| values[j].total_cmp(&values[i]));
    for &i in peaks.iter().take(settings.refine.max(1)) {
        if values[i] > best.norm {
            best = SweepResult {
                norm: values[i],
                omega: grid[i],
            };
        }
        let a = grid[i.saturating_sub(1)].ln();
        let b = grid[(i + 1).min(grid.len() - 1)].ln();
        let (w, v) = golden_max(&eval, a, b, settings.tol)?;
        if v > best.norm {
            best = SweepResult { norm: v, omega: w };
        }
    }
    Ok(best)
}

/// Golden-section search for a maximum of `f(e^x)` on `[a, b]`.
fn golden_max<F>(f: &F, mut a: f64, mut b: f64, tol: f64) -> Result<(f64, f64), ReduceError>
where
    F: Fn(f64) -> Result<f64, ReduceError>,
{
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut x1 = b - g * (b - a);
    let mut x2 = a + g * (b - a);
    let mut f1 = f(x1.exp())?;
    let mut f2 = f(x2.exp())?;
    while b - a > tol {
        if f1 >= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = f(x1.exp())?;
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = f(x2.exp())?;
        }
    }
    Ok(if f1 >= f2 {
        (x1.exp(), f1)
    } else {
        (x2.exp(), f2)
    })
}

fn sigma_max_real(d: &nalgebra::DMatrix<f64>) -> f64 {
    if d.is_empty() {
        0.0
    } else {
        d.singular_values().iter().copied().fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn resonance_peak_of_a_second_order_system() {
        // |G(jω)| for ω_n²/(s² + 2ζω_n s + ω_n²) peaks at 1/(2ζ sqrt(1 − ζ²)).
        let (wn, z) = (3.0, 0.05);
        let sys = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * z * wn]),
            DMatrix::from_row_slice(2, 1, &[0.0, wn * wn]),
            DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        let r = sweep_hinf_norm(&sys, &SweepSettings::default()).unwrap();
        let expect = 1.0 / (2.0 * z * (1.0 - z * z).sqrt());
        assert!(
            (r.norm - expect).abs() < 1e-10 * expect,
            "{} vs {expect}",
            r.norm
        );
        let w_peak = wn * (1.0 - 2.0 * z * z).sqrt();
        assert!((r.omega - w_peak).abs() < 1e-4 * w_peak);
    }
}
