//! H∞ norm of a stable system by a frequency sweep with local refinement.

use super::ReduceError;
use crate::linalg::{sigma_max, sigma_max_real};
use crate::lti::{CMatrix, FrequencyEvaluator, LtiError, StateSpace};

/// Default number of log-spaced grid frequencies.
pub const DEFAULT_SWEEP_POINTS: usize = 400;
/// Default number of local maxima refined by golden-section search.
pub const DEFAULT_SWEEP_REFINE: usize = 8;
/// Default width of the final golden-section bracket in `ln ω`. At a smooth maximum the
/// value error is quadratic in the bracket, so `1e-6` leaves ~1e-12 relative error.
pub const DEFAULT_SWEEP_TOL: f64 = 1e-6;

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
    if sys.nstates() == 0 {
        return Ok(SweepResult {
            norm: sigma_max_real(&sys.d)?,
            omega: f64::INFINITY,
        });
    }
    let ev = FrequencyEvaluator::new(sys);
    let eval = |w: f64| -> Result<f64, ReduceError> { Ok(sigma_max(&ev.eval(w)?)?) };
    let grid = pole_grid(sys, settings.points);
    let values: Vec<f64> = grid.iter().map(|&w| eval(w)).collect::<Result<_, _>>()?;
    refine_peaks(&eval, &grid, &values, sigma_max_real(&sys.d)?, settings)
}

/// `‖G − G_r‖∞` for one `G` and many `G_r` (an order search): the grid of `G` and its
/// responses there are computed once by [`ErrorSweep::new`], so each
/// [`ErrorSweep::error`] costs only `G_r`'s responses on the grid plus the refinement.
/// Same method and caveats as [`sweep_hinf_norm`] (a sweep, not a certified bound).
#[derive(Debug, Clone)]
pub struct ErrorSweep {
    g: FrequencyEvaluator,
    d: nalgebra::DMatrix<f64>,
    grid: Vec<f64>,
    responses: Vec<CMatrix>,
    settings: SweepSettings,
}

impl ErrorSweep {
    /// Precomputes `G(jω)` on the pole grid of `g`.
    ///
    /// # Errors
    /// [`ReduceError::Lti`] (`SingularFrequency`) for a pole on the imaginary axis.
    pub fn new(g: &StateSpace, settings: &SweepSettings) -> Result<Self, ReduceError> {
        let ev = FrequencyEvaluator::new(g);
        let grid = if g.nstates() == 0 {
            Vec::new()
        } else {
            pole_grid(g, settings.points)
        };
        let responses = grid.iter().map(|&w| ev.eval(w)).collect::<Result<_, _>>()?;
        Ok(Self {
            g: ev,
            d: g.d.clone(),
            grid,
            responses,
            settings: settings.clone(),
        })
    }

    /// `max_ω σ̄(G(jω) − G_r(jω))` over the cached grid, the poles of `G_r`, `ω = 0` and
    /// `ω = ∞`, refined around the largest local maxima.
    ///
    /// # Errors
    /// [`ReduceError::Lti`] if the shapes differ (`Dimension`) or a pole of `G_r` lies on
    /// the imaginary axis.
    pub fn error(&self, gr: &StateSpace) -> Result<SweepResult, ReduceError> {
        if gr.d.shape() != self.d.shape() {
            return Err(ReduceError::Lti(LtiError::Dimension(format!(
                "error sweep: G is {}x{}, G_r is {}x{}",
                self.d.nrows(),
                self.d.ncols(),
                gr.noutputs(),
                gr.ninputs()
            ))));
        }
        let er = FrequencyEvaluator::new(gr);
        let eval = |w: f64| -> Result<f64, ReduceError> {
            Ok(sigma_max(&(self.g.eval(w)? - er.eval(w)?))?)
        };
        let mut points: Vec<(f64, f64)> = Vec::with_capacity(self.grid.len() + gr.nstates());
        for (w, g) in self.grid.iter().zip(&self.responses) {
            points.push((*w, sigma_max(&(g - er.eval(*w)?))?));
        }
        if gr.nstates() > 0 {
            for w in pole_points(gr) {
                points.push((w, eval(w)?));
            }
        }
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        points.dedup_by(|a, b| a.0 == b.0);
        let (grid, values): (Vec<f64>, Vec<f64>) = points.into_iter().unzip();
        refine_peaks(
            &eval,
            &grid,
            &values,
            sigma_max_real(&(&self.d - &gr.d))?,
            &self.settings,
        )
    }
}

/// Pole magnitudes and imaginary parts (the natural and damped frequencies).
fn pole_points(sys: &StateSpace) -> Vec<f64> {
    let poles = sys.poles();
    poles
        .iter()
        .map(|p| p.norm())
        .chain(poles.iter().map(|p| p.im.abs()))
        .filter(|w| *w > 0.0 && w.is_finite())
        .collect()
}

/// Log grid from `min|λ|/100` to `max|λ|·100` (at least 0.01 to 100 rad/s) with the pole
/// points added, sorted.
fn pole_grid(sys: &StateSpace, points: usize) -> Vec<f64> {
    let extra = pole_points(sys);
    let lo = extra.iter().copied().fold(1.0, f64::min) / 100.0;
    let hi = extra.iter().copied().fold(1.0, f64::max) * 100.0;
    let mut grid = crate::lti::logspace(lo, hi, points.max(2));
    grid.extend(extra);
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}

/// Best of `ω = ∞`, `ω = 0` and the grid, then golden-section refinement between the
/// neighbours of the largest local maxima of `values`.
fn refine_peaks<F>(
    eval: &F,
    grid: &[f64],
    values: &[f64],
    at_inf: f64,
    settings: &SweepSettings,
) -> Result<SweepResult, ReduceError>
where
    F: Fn(f64) -> Result<f64, ReduceError>,
{
    let mut best = SweepResult {
        norm: at_inf,
        omega: f64::INFINITY,
    };
    let at_zero = eval(0.0)?;
    if at_zero > best.norm {
        best = SweepResult {
            norm: at_zero,
            omega: 0.0,
        };
    }
    if grid.is_empty() {
        return Ok(best);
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
        let (w, v) = golden_max(eval, a, b, settings.tol)?;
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
