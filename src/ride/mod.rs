//! Ride evaluation in physical units: ISO 8608 random roads, the ISO 2631-1 comfort
//! weighting, and the exact (spectral) and simulated (time-domain) ride metrics of a
//! vehicle with or without a controller.
//!
//! The road is one track met by the front wheel and, `τ = (l_f + l_r)/v` later, by the
//! rear wheel, so the two road inputs have the spectral density matrix
//!
//! ```text
//!   Φ(ω) = S(f) [[1, e^{jωτ}], [e^{−jωτ}, 1]],   f = ω/2π,   S(f) = G_d(f/v)/v,
//! ```
//!
//! and the mean square of an output with transfer functions `h_f, h_r` from the two road
//! inputs is
//!
//! ```text
//!   RMS² = ∫_band |h_f(jω) + h_r(jω) e^{−jωτ}|² S(f) df,
//! ```
//!
//! over the ISO 8608 band `n ∈ [0.011, 2.83]` cycles/m (`f = v n`), with the W_k weighting
//! applied to the heave acceleration only.
//!
//! - [`road`]: [`RoadSpec`] (class or `G_d(n₀)`, waviness, speed), seeded realizations by
//!   harmonic superposition, and the Welch self-check of a realization against its PSD;
//! - [`weighting`]: the ISO 2631-1 / ISO 8041 W_k filter as a state-space system;
//! - [`cost`]: the quadratic ride cost (shaped road, W_k, travel, tyre-load and force
//!   penalties) as the generalized plant of an H2 (LQG) design ([`ride_h2_plant`]);
//! - [`model`]: the open-loop ride model of a vehicle with actuators ([`RideModel`]) and its
//!   closed loops;
//! - [`spectral`]: every RMS metric by adaptive Gauss–Kronrod quadrature of the integral
//!   above ([`spectral_metrics`]);
//! - [`time`]: the same metrics, the vibration dose value, peak travel and lift-off from a
//!   simulation on a seeded realization, with actuator saturation and bump stops
//!   ([`time_metrics`]).
//!
//! References: ISO 8608:2016 *Mechanical vibration — Road surface profiles — Reporting of
//! measured data*; ISO 2631-1:1997 *Mechanical vibration and shock — Evaluation of human
//! exposure to whole-body vibration — Part 1: General requirements*; ISO 8041:2005 *Human
//! response to vibration — Measuring instrumentation*; M. Shinozuka & C.-M. Jan, "Digital
//! simulation of random processes and its applications", J. Sound Vib. 25(1), 1972;
//! P. D. Welch, "The use of fast Fourier transform for the estimation of power spectra",
//! IEEE Trans. Audio Electroacoust. 15(2), 1967.

pub mod cost;
mod fft;
pub mod model;
pub mod road;
pub mod spectral;
pub mod time;
pub mod weighting;

pub use cost::{ride_h2_plant, RideCost, RideH2Plant};
pub use model::{closed_loop, ride_model, RideModel, RIDE_INPUTS, RIDE_OUTPUTS};
pub use road::{psd_check, realize, welch, PsdCheck, RoadClass, RoadSpec, Welch};
pub use spectral::{spectral_metrics, SpectralResult, SpectralSettings};
pub use time::{time_metrics, TimeResult, TimeSettings};
pub use weighting::wk;

use crate::lti::LtiError;
use crate::sim::SimError;
use crate::vehicle::VehicleError;

/// The acceleration of gravity of the static wheel loads, m/s²: the vehicle models' one
/// ([`vehicle::GRAVITY`](crate::vehicle::GRAVITY)).
pub use crate::vehicle::GRAVITY;

/// The RMS ride metrics of one vehicle and controller on one road (the keys of
/// `ride_summary.json`, DESIGN.md §5). `T = f64` holds the metrics; other `T` hold one
/// figure per metric under the same keys (e.g. ratios to the passive car).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RideMetrics<T = f64> {
    /// RMS of the W_k-weighted vertical acceleration at the centre of gravity, m/s².
    pub heave_acc_wk_rms: T,
    /// RMS of the unweighted pitch acceleration, rad/s² (no ISO 2631-1 rotational
    /// weighting is applied).
    pub pitch_acc_rms: T,
    /// RMS front suspension deflection, m.
    pub sd_f_rms: T,
    /// RMS rear suspension deflection, m.
    pub sd_r_rms: T,
    /// Front dynamic load coefficient: RMS dynamic tyre force `k_tf td_f` over the static
    /// front wheel load (dimensionless).
    pub dlc_f: T,
    /// Rear dynamic load coefficient (dimensionless).
    pub dlc_r: T,
    /// RMS front actuator force, N.
    pub force_f_rms: T,
    /// RMS rear actuator force, N.
    pub force_r_rms: T,
}

impl RideMetrics {
    /// Metrics from the mean squares of [`RIDE_OUTPUTS`] (with the heave acceleration
    /// already W_k-weighted) and the static wheel loads.
    pub(crate) fn from_mean_squares(ms: &[f64; 8], static_load: [f64; 2]) -> Self {
        let mut rms = ms.map(|x| x.max(0.0).sqrt());
        rms[4] /= static_load[0];
        rms[5] /= static_load[1];
        Self::from_array(rms)
    }
}

impl<T: Copy> RideMetrics<T> {
    /// The figures from an array in [`RIDE_OUTPUTS`] order.
    pub fn from_array(a: [T; 8]) -> Self {
        let [heave_acc_wk_rms, pitch_acc_rms, sd_f_rms, sd_r_rms, dlc_f, dlc_r, force_f_rms, force_r_rms] =
            a;
        Self {
            heave_acc_wk_rms,
            pitch_acc_rms,
            sd_f_rms,
            sd_r_rms,
            dlc_f,
            dlc_r,
            force_f_rms,
            force_r_rms,
        }
    }

    /// The figures in [`RIDE_OUTPUTS`] order (heave weighted, tyre loads as DLC).
    pub fn as_array(&self) -> [T; 8] {
        [
            self.heave_acc_wk_rms,
            self.pitch_acc_rms,
            self.sd_f_rms,
            self.sd_r_rms,
            self.dlc_f,
            self.dlc_r,
            self.force_f_rms,
            self.force_r_rms,
        ]
    }
}

/// Bad input to a ride computation, or a failure of a model or simulation beneath it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RideError {
    /// A road class name other than `A` … `H`.
    #[error("unknown road class '{0}' (expected one of A, B, C, D, E, F, G, H)")]
    UnknownClass(String),
    /// A parameter outside its range.
    #[error("{name} must be {expected}, found {value}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The range required, in words.
        expected: &'static str,
        /// The value given.
        value: f64,
    },
    /// The sample time cannot represent the road band (Nyquist frequency below its top).
    #[error(
        "time step {dt} s is too coarse for the road band up to {f_max:.3} Hz (Nyquist \
         frequency {nyquist:.3} Hz)"
    )]
    Aliasing {
        /// Time step, s.
        dt: f64,
        /// Top of the road band, Hz.
        f_max: f64,
        /// `1/(2 dt)`, Hz.
        nyquist: f64,
    },
    /// A record too short for the requested estimate.
    #[error("record of {len} samples is too short: {needed} needed")]
    ShortRecord {
        /// Samples given.
        len: usize,
        /// Samples needed.
        needed: usize,
    },
    /// A model lacks a signal the ride evaluation needs.
    #[error("model has no {kind} named '{name}'")]
    MissingSignal {
        /// `input` or `output`.
        kind: &'static str,
        /// The signal name.
        name: String,
    },
    /// A controller of the wrong shape (it must map the two measurements to the two
    /// commands).
    #[error("controller must have {inputs} inputs and {outputs} outputs, found {found_inputs} and {found_outputs}")]
    ControllerShape {
        /// Inputs required.
        inputs: usize,
        /// Outputs required.
        outputs: usize,
        /// Inputs found.
        found_inputs: usize,
        /// Outputs found.
        found_outputs: usize,
    },
    /// The closed loop has a pole with non-negative real part: no stationary response.
    #[error("closed loop is not stable (spectral abscissa {abscissa:.3e})")]
    Unstable {
        /// Largest real part of the closed-loop poles.
        abscissa: f64,
    },
    /// A direct feedthrough that the one-step coupling of the time run cannot take.
    #[error("vehicle model has a direct feedthrough from {from} to {to}")]
    Feedthrough {
        /// Input group.
        from: &'static str,
        /// Output group.
        to: &'static str,
    },
    /// Building or evaluating a linear system failed.
    #[error(transparent)]
    Lti(#[from] LtiError),
    /// Discretization or simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The vehicle parameters are invalid.
    #[error(transparent)]
    Vehicle(#[from] VehicleError),
}

/// `Ok(value)` if `value` is finite and `> 0`.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, RideError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(RideError::InvalidParameter {
            name,
            expected: "finite and > 0",
            value,
        })
    }
}
