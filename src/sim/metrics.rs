//! Peak, RMS and settling time of a sampled signal.

use super::{Response, SimError};

/// Band of the settling time, as a fraction of the peak deviation from the final value.
pub const SETTLING_FRACTION: f64 = 0.02;

/// Summary of one sampled signal `y_k` at times `t_k`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// `max_k |y_k|`.
    pub peak: f64,
    /// `sqrt(mean_k y_k²)` over all samples.
    pub rms: f64,
    /// Time after which `|y − y_final|` stays within [`SETTLING_FRACTION`] of the peak
    /// deviation `max_k |y_k − y_final|`; 0 if the signal never leaves the band (in
    /// particular if it is constant).
    pub settling_time: f64,
}

impl Metrics {
    /// Metrics of the samples `y` at times `time`, settling towards `final_value` (the
    /// static value, e.g. 0 for a deviation after a bump) or, if `None`, towards the
    /// last sample.
    ///
    /// With `e_k = y_k − y_final`, `band = 0.02 · max_k |e_k|` and `j` the last sample
    /// with `|e_j| > band`, the settling time is the instant between `t_j` and `t_{j+1}`
    /// where the linear interpolant of `e` re-enters the band. If the last sample is
    /// itself outside the band (the signal has not settled within the record), the
    /// settling time is the last sample time.
    ///
    /// # Errors
    /// [`SimError::Dimension`] if the lengths differ or are zero;
    /// [`SimError::InvalidParameter`] for non-finite samples or final value.
    pub fn compute(time: &[f64], y: &[f64], final_value: Option<f64>) -> Result<Self, SimError> {
        if time.len() != y.len() || y.is_empty() {
            return Err(SimError::Dimension(format!(
                "metrics: {} times for {} samples (need equal, non-zero counts)",
                time.len(),
                y.len()
            )));
        }
        if !y.iter().chain(time).all(|v| v.is_finite()) {
            return Err(SimError::InvalidParameter(
                "metrics: non-finite sample or time".into(),
            ));
        }
        let y_final = final_value.unwrap_or(y[y.len() - 1]);
        if !y_final.is_finite() {
            return Err(SimError::InvalidParameter(format!(
                "metrics: final value {y_final} is not finite"
            )));
        }
        let peak = y.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
        let rms = (y.iter().map(|v| v * v).sum::<f64>() / y.len() as f64).sqrt();
        let deviation = y.iter().fold(0.0f64, |acc, v| acc.max((v - y_final).abs()));
        let band = SETTLING_FRACTION * deviation;
        let settling_time = match y.iter().rposition(|v| (v - y_final).abs() > band) {
            None => 0.0,
            Some(j) if j + 1 == y.len() => time[j],
            Some(j) => {
                let (e0, e1) = (y[j] - y_final, y[j + 1] - y_final);
                let edge = if e0 > 0.0 { band } else { -band };
                let frac = (e0 - edge) / (e0 - e1);
                time[j] + frac.clamp(0.0, 1.0) * (time[j + 1] - time[j])
            }
        };
        Ok(Self {
            peak,
            rms,
            settling_time,
        })
    }

    /// Metrics of every output of a simulation, in output order, each settling towards
    /// its last sample.
    ///
    /// # Errors
    /// As [`Metrics::compute`] (only for an empty response).
    pub fn of_response(response: &Response) -> Result<Vec<Self>, SimError> {
        (0..response.outputs.ncols())
            .map(|j| {
                let col: Vec<f64> = response.outputs.column(j).iter().copied().collect();
                Self::compute(&response.time, &col, None)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_a_decaying_exponential() {
        // y = e^{-t}: peak 1, settles to 0 at t = ln(50); RMS of samples vs integral.
        let dt = 1e-4;
        let time: Vec<f64> = (0..200_001).map(|k| k as f64 * dt).collect();
        let y: Vec<f64> = time.iter().map(|t| (-t).exp()).collect();
        let m = Metrics::compute(&time, &y, Some(0.0)).unwrap();
        assert_eq!(m.peak, 1.0);
        // Linear interpolation of e^{-t} over one step: error below dt²·max|y''|/8.
        assert!(
            (m.settling_time - 50f64.ln()).abs() < 1e-8,
            "{}",
            m.settling_time
        );
        // Sample mean of y² approximates (1 − e^{−40})/(2·20) with O(dt) error.
        let expect = ((1.0 - (-40f64).exp()) / 40.0).sqrt();
        assert!((m.rms - expect).abs() < 2.0 * dt, "{} vs {expect}", m.rms);
    }

    #[test]
    fn constant_signal_settles_at_once() {
        let m = Metrics::compute(&[0.0, 1.0], &[3.0, 3.0], None).unwrap();
        assert_eq!(m.settling_time, 0.0);
        assert_eq!(m.peak, 3.0);
        assert_eq!(m.rms, 3.0);
    }

    #[test]
    fn unsettled_signal_reports_the_record_end() {
        let m = Metrics::compute(&[0.0, 1.0, 2.0], &[0.0, 0.0, 1.0], Some(0.0)).unwrap();
        assert_eq!(m.settling_time, 2.0);
    }

    #[test]
    fn mismatched_lengths_are_rejected() {
        assert!(Metrics::compute(&[0.0], &[1.0, 2.0], None).is_err());
        assert!(Metrics::compute(&[], &[], None).is_err());
    }
}
