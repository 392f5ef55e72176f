//! Road profiles seen by the front and rear wheels.

use super::SimError;
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Road displacement under the two wheels, sampled at `t_k = k·dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadProfile {
    /// Sample times in seconds.
    pub time: Vec<f64>,
    /// Road displacement under the front wheel `w_f(t_k)`, metres.
    pub front: Vec<f64>,
    /// Road displacement under the rear wheel `w_r(t_k) = w_f(t_k − wheelbase/V)`, metres.
    pub rear: Vec<f64>,
    /// Road velocity `dw_f/dt` under the front wheel, m/s (for tyre-damping models).
    pub front_rate: Vec<f64>,
    /// Road velocity `dw_r/dt` under the rear wheel, m/s.
    pub rear_rate: Vec<f64>,
    /// Delay of the rear input, `wheelbase / V`, seconds.
    pub rear_delay: f64,
}

impl RoadProfile {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// True if the profile has no samples.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// The displacements as an `N × 2` input matrix with columns `[w_f, w_r]`, ready for
    /// [`super::simulate`].
    pub fn displacements(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.len(), 2, |k, j| {
            if j == 0 {
                self.front[k]
            } else {
                self.rear[k]
            }
        })
    }
}

/// The 1 − cos bump at road position `x` (metres from its start) and its slope `dw/dx`.
fn bump_at(height: f64, length: f64, x: f64) -> (f64, f64) {
    if (0.0..=length).contains(&x) {
        let phase = 2.0 * PI * x / length;
        (
            0.5 * height * (1.0 - phase.cos()),
            0.5 * height * (2.0 * PI / length) * phase.sin(),
        )
    } else {
        (0.0, 0.0)
    }
}

/// A single 1 − cos bump met by the front wheel at `t = 0` and by the rear wheel
/// `wheelbase / speed` later:
///
/// ```text
///   w(x) = h/2 · (1 − cos(2π x / L))  for 0 ≤ x ≤ L, 0 elsewhere,
///   w_f(t) = w(V t),   w_r(t) = w(V t − wheelbase),
/// ```
///
/// sampled at `t_k = k·dt`, `k = 0 … round(duration/dt)` (both ends included). The
/// rear delay is applied analytically, not rounded to a whole number of steps. Road
/// velocities `dw/dt = V·dw/dx` come along.
///
/// # Errors
/// [`SimError::InvalidParameter`] unless `height` is finite, `length`, `speed`, `dt`
/// are positive and finite, `wheelbase ≥ 0` and `duration ≥ 0` are finite, and the
/// number of samples stays below 10⁹.
pub fn bump(
    height: f64,
    length: f64,
    speed: f64,
    wheelbase: f64,
    dt: f64,
    duration: f64,
) -> Result<RoadProfile, SimError> {
    let positive = |v: f64, name: &str| {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(SimError::InvalidParameter(format!(
                "bump {name} must be positive and finite, got {v}"
            )))
        }
    };
    let non_negative = |v: f64, name: &str| {
        if v >= 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(SimError::InvalidParameter(format!(
                "bump {name} must be non-negative and finite, got {v}"
            )))
        }
    };
    if !height.is_finite() {
        return Err(SimError::InvalidParameter(format!(
            "bump height must be finite, got {height}"
        )));
    }
    positive(length, "length")?;
    positive(speed, "speed")?;
    positive(dt, "time step")?;
    non_negative(wheelbase, "wheelbase")?;
    non_negative(duration, "duration")?;
    let last = (duration / dt).round();
    if last >= 1e9 {
        return Err(SimError::InvalidParameter(format!(
            "duration/dt = {last:.3e} samples is too many"
        )));
    }
    let count = last as usize + 1;
    let rear_delay = wheelbase / speed;
    let mut profile = RoadProfile {
        time: Vec::with_capacity(count),
        front: Vec::with_capacity(count),
        rear: Vec::with_capacity(count),
        front_rate: Vec::with_capacity(count),
        rear_rate: Vec::with_capacity(count),
        rear_delay,
    };
    for k in 0..count {
        let t = k as f64 * dt;
        let (wf, sf) = bump_at(height, length, speed * t);
        let (wr, sr) = bump_at(height, length, speed * t - wheelbase);
        profile.time.push(t);
        profile.front.push(wf);
        profile.rear.push(wr);
        profile.front_rate.push(speed * sf);
        profile.rear_rate.push(speed * sr);
    }
    Ok(profile)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bump_shape_and_extent() {
        let p = bump(0.03, 5.0, 10.0, 2.78, 1e-3, 1.0).unwrap();
        assert_eq!(p.len(), 1001);
        // Peak h at x = L/2, i.e. t = 0.25 s (k = 250).
        assert!((p.front[250] - 0.03).abs() < 1e-15);
        // Zero beyond x = L (t > 0.5 s) and before the rear reaches the bump.
        assert_eq!(p.front[501], 0.0);
        assert_eq!(p.rear[277], 0.0);
        assert!(p.rear[279] > 0.0);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert!(bump(0.03, 0.0, 10.0, 2.78, 1e-3, 1.0).is_err());
        assert!(bump(0.03, 5.0, -1.0, 2.78, 1e-3, 1.0).is_err());
        assert!(bump(f64::NAN, 5.0, 10.0, 2.78, 1e-3, 1.0).is_err());
        assert!(bump(0.03, 5.0, 10.0, -2.0, 1e-3, 1.0).is_err());
        assert!(bump(0.03, 5.0, 10.0, 2.0, 1e-12, 1e6).is_err());
    }
}
