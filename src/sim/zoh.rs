//! Exact zero-order-hold discretization and fixed-step simulation.

use super::SimError;
use crate::lti::{DiscreteStateSpace, StateSpace};
use nalgebra::{DMatrix, DVector};

/// Default bound on `‖x_k‖∞` beyond which a simulation is declared divergent.
///
/// Chosen far above any physical state of a vehicle model (metres, m/s, newtons of an
/// actuator state) yet far below overflow, so that an unstable loop is reported long
/// before its numbers stop meaning anything.
pub const DEFAULT_DIVERGENCE_LIMIT: f64 = 1e12;

/// Largest 1-norm of the augmented matrix handed to nalgebra's `exp`. Above it the
/// matrix is scaled by a power of two first and the result squared back (the identity
/// `e^M = (e^{M/2^k})^{2^k}`); this keeps nalgebra's own scaling estimate, which takes
/// the 27th power of `|M|`, far from overflow. The value lies below the Padé-13
/// threshold θ₁₃ ≈ 5.37 of Al-Mohy & Higham (2009), so no accuracy is given away.
const EXP_NORM_LIMIT: f64 = 4.0;

/// Settings of [`simulate_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimSettings {
    /// A step whose state has `‖x‖∞` above this value (or any non-finite entry) ends the
    /// simulation with [`SimError::Unstable`]. Default [`DEFAULT_DIVERGENCE_LIMIT`].
    pub divergence_limit: f64,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            divergence_limit: DEFAULT_DIVERGENCE_LIMIT,
        }
    }
}

impl SimSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] if the divergence limit is not positive.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.divergence_limit > 0.0 {
            Ok(())
        } else {
            Err(SimError::InvalidParameter(format!(
                "divergence_limit must be positive, got {}",
                self.divergence_limit
            )))
        }
    }
}

/// Result of a fixed-step simulation with `N` samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// Sample times `t_k = k·dt`, `k = 0..N`.
    pub time: Vec<f64>,
    /// Outputs `y_k`, one row per sample (`N × p`).
    pub outputs: DMatrix<f64>,
    /// States `x_k`, one row per sample (`N × n`).
    pub states: DMatrix<f64>,
    /// One name per output column.
    pub output_names: Vec<String>,
}

impl Response {
    /// The samples of output `name`, if present.
    pub fn output(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.output_names.iter().position(|s| s == name)?;
        Some(self.outputs.column(j).iter().copied().collect())
    }
}

/// Exact zero-order-hold discretization of `sys` with step `dt`.
///
/// With `M = [[A, B], [0, 0]]·dt` (size `n + m`),
///
/// ```text
///   e^M = [[Φ, Γ], [0, I]],   Φ = e^{A dt},   Γ = ∫_0^dt e^{A s} ds · B,
/// ```
///
/// which holds for any `A`, singular (integrators) or not. The result is the
/// [`DiscreteStateSpace`] `(Φ, Γ, C, D)` with sample time `dt` and the names of `sys`.
///
/// # Method
/// nalgebra's `exp` (Al-Mohy & Higham 2009 scaling and squaring with Padé approximants,
/// backward error near the unit roundoff) applied to `M / 2^k`, where `k` is the
/// smallest power that brings `‖M‖₁` below 4, followed by `k` squarings. The
/// pre-scaling only guards nalgebra's norm estimate against overflow for very large
/// `‖A‖·dt`; see the tests for accuracy against closed-form exponentials (≈ 1e-14
/// relative).
///
/// # Errors
/// [`SimError::InvalidStep`] if `dt` is not positive and finite;
/// [`SimError::Discretization`] if the exponential overflows (e.g. a strongly unstable
/// `A` with a long step).
pub fn zoh(sys: &StateSpace, dt: f64) -> Result<DiscreteStateSpace, SimError> {
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(SimError::InvalidStep(dt));
    }
    let (n, m) = (sys.nstates(), sys.ninputs());
    let size = n + m;
    let mut aug = DMatrix::zeros(size, size);
    aug.view_mut((0, 0), (n, n)).copy_from(&(&sys.a * dt));
    aug.view_mut((0, n), (n, m)).copy_from(&(&sys.b * dt));
    let norm = one_norm(&aug);
    let e = if n == 0 {
        DMatrix::identity(size, size)
    } else {
        expm_scaled(&aug, norm)
    };
    if !e.iter().all(|v| v.is_finite()) {
        return Err(SimError::Discretization { dt, norm });
    }
    Ok(DiscreteStateSpace {
        a: e.view((0, 0), (n, n)).into_owned(),
        b: e.view((0, n), (n, m)).into_owned(),
        c: sys.c.clone(),
        d: sys.d.clone(),
        ts: dt,
        input_names: sys.input_names.clone(),
        output_names: sys.output_names.clone(),
    })
}

/// Matrix 1-norm (largest absolute column sum).
fn one_norm(m: &DMatrix<f64>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `e^M` by `(e^{M/2^k})^{2^k}` with `‖M/2^k‖₁ ≤ EXP_NORM_LIMIT`.
fn expm_scaled(m: &DMatrix<f64>, norm: f64) -> DMatrix<f64> {
    if !norm.is_finite() {
        return DMatrix::from_element(m.nrows(), m.ncols(), f64::NAN);
    }
    let mut k = 0i32;
    while norm * 2f64.powi(-k) > EXP_NORM_LIMIT {
        k += 1;
    }
    let mut e = (m * 2f64.powi(-k)).exp();
    for _ in 0..k {
        if !e.iter().all(|v| v.is_finite()) {
            break;
        }
        e = &e * &e;
    }
    e
}

/// Runs the recursion `x_{k+1} = A x_k + B u_k`, `y_k = C x_k + D u_k` from `x0` (zero if `None`) over the rows of `inputs`
/// (`N × m`, row `k` is `u_k`, held over `[t_k, t_k + T)`), returning `N` samples
/// `y_0 … y_{N−1}` at `t_k = k·T` (`T` the sample time).
///
/// # Errors
/// [`SimError::Dimension`] if `inputs` has not `m` columns or `x0` not `n` entries;
/// [`SimError::NonFiniteInput`] for a NaN/infinite input sample;
/// [`SimError::Unstable`] as soon as `‖x_k‖∞` exceeds the divergence limit or is
/// non-finite (the time reported is `t_k`); [`SimError::InvalidParameter`] for bad
/// settings.
pub fn simulate_discrete(
    sys: &DiscreteStateSpace,
    inputs: &DMatrix<f64>,
    x0: Option<&DVector<f64>>,
    settings: &SimSettings,
) -> Result<Response, SimError> {
    settings.validate()?;
    let (n, m, p) = (sys.nstates(), sys.b.ncols(), sys.c.nrows());
    if inputs.ncols() != m {
        return Err(SimError::Dimension(format!(
            "inputs have {} columns, the system has {m} inputs",
            inputs.ncols()
        )));
    }
    let steps = inputs.nrows();
    if let Some((idx, _)) = inputs.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(SimError::NonFiniteInput {
            step: idx % steps,
            input: idx / steps,
        });
    }
    let mut x = match x0 {
        Some(v) if v.len() != n => {
            return Err(SimError::Dimension(format!(
                "x0 has {} entries, the system has {n} states",
                v.len()
            )))
        }
        Some(v) => v.clone(),
        None => DVector::zeros(n),
    };
    let time: Vec<f64> = (0..steps).map(|k| k as f64 * sys.ts).collect();
    // Inputs as columns (m × N) so that each u_k is contiguous.
    let u = inputs.transpose();
    let mut states = DMatrix::zeros(n, steps);
    let mut next = DVector::zeros(n);
    for (k, &t) in time.iter().enumerate() {
        let magnitude = x.iter().fold(0.0f64, |acc, v| {
            if v.is_finite() {
                acc.max(v.abs())
            } else {
                f64::INFINITY
            }
        });
        if magnitude > settings.divergence_limit {
            return Err(SimError::Unstable {
                time: t,
                step: k,
                magnitude,
            });
        }
        states.set_column(k, &x);
        if k + 1 < steps {
            next.gemv(1.0, &sys.a, &x, 0.0);
            next.gemv(1.0, &sys.b, &u.column(k), 1.0);
            std::mem::swap(&mut x, &mut next);
        }
    }
    let mut y = &sys.c * &states;
    y.gemm(1.0, &sys.d, &u, 1.0);
    if let Some((idx, _)) = y.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        let k = idx / p.max(1);
        return Err(SimError::Unstable {
            time: time[k],
            step: k,
            magnitude: f64::INFINITY,
        });
    }
    Ok(Response {
        time,
        outputs: y.transpose(),
        states: states.transpose(),
        output_names: sys.output_names.clone(),
    })
}

/// Fixed-step simulation of `sys` under a zero-order-held input, exact at the samples:
/// [`zoh`] followed by [`simulate_discrete`] with default [`SimSettings`].
///
/// `inputs` is `N × m` (row `k` = `u(t_k)`, held over one step); `x0` defaults to zero.
///
/// # Errors
/// As [`zoh`] and [`simulate_discrete`].
pub fn simulate(
    sys: &StateSpace,
    dt: f64,
    inputs: &DMatrix<f64>,
    x0: Option<&DVector<f64>>,
) -> Result<Response, SimError> {
    simulate_with(sys, dt, inputs, x0, &SimSettings::default())
}

/// [`simulate`] with explicit settings.
///
/// # Errors
/// As [`zoh`] and [`simulate_discrete`].
pub fn simulate_with(
    sys: &StateSpace,
    dt: f64,
    inputs: &DMatrix<f64>,
    x0: Option<&DVector<f64>>,
    settings: &SimSettings,
) -> Result<Response, SimError> {
    simulate_discrete(&zoh(sys, dt)?, inputs, x0, settings)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaled_exponential_matches_scalar_and_rotation() {
        // e^{[[0, w], [-w, 0]] t} is a rotation by w t: exercises the squaring path.
        let w = 37.0;
        let t = 1.3;
        let m = DMatrix::from_row_slice(2, 2, &[0.0, w * t, -w * t, 0.0]);
        let e = expm_scaled(&m, one_norm(&m));
        let (s, c) = (w * t).sin_cos();
        let expect = DMatrix::from_row_slice(2, 2, &[c, s, -s, c]);
        assert!((e - expect).amax() < 1e-12);
    }

    #[test]
    fn invalid_step_is_rejected() {
        let sys = StateSpace::gain(DMatrix::identity(1, 1));
        assert_eq!(zoh(&sys, 0.0), Err(SimError::InvalidStep(0.0)));
        assert!(matches!(
            zoh(&sys, f64::NAN),
            Err(SimError::InvalidStep(v)) if v.is_nan()
        ));
    }

    #[test]
    fn static_gain_passes_inputs_through() {
        let sys = StateSpace::gain(DMatrix::from_row_slice(1, 2, &[2.0, -1.0]));
        let u = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let r = simulate(&sys, 0.1, &u, None).unwrap();
        assert_eq!(r.outputs.as_slice(), &[2.0, -1.0, 1.0]);
    }
}
