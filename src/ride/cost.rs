//! The ride cost as an H2 problem: the generalized plant whose H2 norm is the quadratic
//! ride cost of a controller on the nominal vehicle and an ISO 8608 road.
//!
//! # The cost
//! For a stabilizing `u = K y` on the vehicle model `G` ([`RideModel`], SI units), driven
//! by the road of [`RoadSpec`] under both wheels and by the sensor noise `W_n n`,
//!
//! ```text
//!   J(K) = E[a_wk²]/a_wk,p² + ρ_θ E[θ̈²]/θ̈_p² + ρ_s Σ_i E[sd_i²]/sd_i,p²
//!        + ρ_t Σ_i E[F_t,i²]/F_t,i,p² + ρ_u Σ_i E[u_i²]/F_static,i²,        i ∈ {f, r},
//! ```
//!
//! with `a_wk` the W_k-weighted heave acceleration at the centre of gravity (ISO 2631-1,
//! [`super::wk`]), `θ̈` the pitch acceleration, `sd_i` the suspension travel, `F_t,i =
//! k_t,i td_i` the dynamic tyre load and `u_i` the force command. Each mean square is
//! divided by the passive car's (subscript `p`, the exact spectral metrics of
//! [`super::spectral_metrics`] on the same road), the force by the static wheel load: the
//! weights `ρ` are dimensionless and read "a unit of relative travel costs `ρ_s` units of
//! relative comfort". The passive car has `J ≈ 1 + ρ_θ + 2ρ_s + 2ρ_t`.
//!
//! # The shaping filters
//! - **Road.** With waviness `w = 2` the ISO 8608 spectrum `S(f) = G_d(n₀) n₀² v / f²`
//!   (one-sided, m²/Hz) is that of unit-intensity white noise `e` through
//!   `c/s`, `c = π n₀ √(2 G_d(n₀) v)` (`S(f) = 2|H(j2πf)|²` for a two-sided unit
//!   intensity). The integrator is moved to the lower edge of the ISO band,
//!   `H_w(s) = c/(s + ω_c)`, `ω_c = 2π · 0.011 v` rad/s, so that the road state is stable
//!   (an H2 problem needs stabilizable weights) and the spectrum is flat below the band,
//!   where the ISO spectrum is not defined. Other waviness values have no rational shaping
//!   filter of this form and are refused.
//! - **Wheelbase delay.** The rear input is the front one `τ = (l_f + l_r)/v` later,
//!   `w_r = e^{−sτ} w_f`, approximated by `N` cascaded second-order Padé sections of
//!   `τ/N` each,
//!
//!   ```text
//!     e^{−sτ} ≈ Π_{k=1}^{N} (1 − sτ/(2N) + (sτ/N)²/12) / (1 + sτ/(2N) + (sτ/N)²/12),
//!   ```
//!
//!   all-pass (exact magnitude at every frequency), with a phase error of `N ε(ωτ/N)`,
//!   `ε(x) ≈ x⁵/720` rad (the [2/2] approximant's error): below `0.08°·N` up to `ωτ = N`.
//!   `N = 6` keeps it below 1.5° up to 55 rad/s at 20 m/s (`ωτ = 7.6`), the top of the
//!   band where control acts, and at 4° at the tyre-hop frequency (69 rad/s), where the
//!   body acceleration is the same for every controller. A cascade of low-order sections
//!   stays well conditioned where one high-order Padé approximant's coefficients would
//!   span many decades.
//! - **Comfort.** `W_k` of ISO 2631-1 on the heave acceleration, the filter of the ride
//!   metrics.
//!
//! # The H2 problem
//! The plant [`RideH2Plant::sys`] has inputs `[e, n_f, n_r, u_f, u_r]` and outputs
//! `[z_a, z_θ, z_sd,f, z_sd,r, z_t,f, z_t,r, z_u,f, z_u,r, y_f, y_r]`, with
//! `y = [acc_f, acc_r] + W_n n` the measurements of the μ designs (body accelerations
//! above the axles, m/s²) and `z` the square roots of the terms of `J` above, so that for
//! every stabilizing `K`
//!
//! ```text
//!   ‖F_l(P, K)‖₂² = J(K)      (road part; plus the noise-driven part, ρ-weighted alike),
//! ```
//!
//! and the H2-optimal controller (Zhou, Doyle & Glover 1996, ch. 14; Doyle, Glover,
//! Khargonekar & Francis 1989) is the nominal ride-optimal one: no controller on the
//! nominal vehicle does better on `J` for this road. `D11 = 0` (the road filter is strictly
//! proper), `D12 = diag(√ρ_u/F_static)` on the commands (full column rank for `ρ_u > 0`),
//! `D21 = [0, W_n(∞)]` (full row rank when the sensor noise has a direct term).
//!
//! References: ISO 8608:2016; ISO 2631-1:1997; H. Padé (1892) and G. A. Baker & P.
//! Graves-Morris, *Padé Approximants*, 1996, for the delay; A. Hać, "Suspension
//! optimization of a 2-DOF vehicle model using a stochastic optimal control technique",
//! J. Sound Vib. 100(3), 1985, and D. Hrovat, "Survey of advanced suspension developments
//! and related optimal control applications", Automatica 33(10), 1997, for LQG ride
//! control with shaped road inputs.

use super::model::{RideModel, MEASURED_OUTPUTS, RIDE_INPUTS, RIDE_OUTPUTS};
use super::road::{RoadSpec, BAND_N_MIN, N0};
use super::spectral::{spectral_metrics, SpectralSettings};
use super::{positive, RideError, RideMetrics};
use crate::lti::{connect, diag_tf, StateSpace, TransferFunction};
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Default `ρ_θ`, the weight of the relative pitch acceleration: half the comfort term's
/// (pitch is secondary to heave in ISO 2631-1's comfort and is reported unweighted).
pub const DEFAULT_PITCH_WEIGHT: f64 = 0.5;
/// Default `ρ_s`, the weight of each relative suspension travel. With [`DEFAULT_TYRE_WEIGHT`]
/// chosen so that the ride LQG keeps travel and tyre load within 1.10 × passive on the
/// paper's rigid car (class C, measured at 15, 20 and 25 m/s: travel ≤ 0.75 ×, tyre load
/// ≤ 1.07 ×, comfort 0.82 ×, 0.41 ×, 0.74 ×); weights of 1 keep the tyre load at 0.88 × and
/// the comfort at 0.70–0.94 ×, weights of 0.1 let the tyre load reach 1.40 ×.
pub const DEFAULT_TRAVEL_WEIGHT: f64 = 0.3;
/// Default `ρ_t`, the weight of each relative dynamic tyre load (see
/// [`DEFAULT_TRAVEL_WEIGHT`]).
pub const DEFAULT_TYRE_WEIGHT: f64 = 0.3;
/// Default `ρ_u`, the weight of each force command relative to its static wheel load: a
/// command of the static load costs 1 % of the passive comfort term (the ride LQG's RMS
/// forces, 150–450 N, are an eighth of the static loads or less).
pub const DEFAULT_FORCE_WEIGHT: f64 = 1e-2;
/// Default number `N` of second-order Padé sections of the wheelbase delay.
pub const DEFAULT_DELAY_SECTIONS: usize = 6;
/// The waviness whose ISO 8608 spectrum has the first-order shaping filter of the module
/// docs.
pub const SHAPED_WAVINESS: f64 = 2.0;
/// Largest number of Padé sections accepted.
pub const MAX_DELAY_SECTIONS: usize = 16;

/// Names of the plant's inputs, in order (the last two are the commands).
pub const COST_INPUTS: [&str; 5] = ["e_road", "n_f", "n_r", "u_f", "u_r"];
/// Names of the plant's performance outputs, in order (the measurements `y_f, y_r`
/// follow).
pub const COST_OUTPUTS: [&str; 8] = [
    "z_heave_wk",
    "z_pitch",
    "z_sd_f",
    "z_sd_r",
    "z_tyre_f",
    "z_tyre_r",
    "z_u_f",
    "z_u_r",
];

/// The weights of the ride cost `J` (module docs), each `≥ 0` except `force_weight > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RideCost {
    /// `ρ_θ`.
    pub pitch_weight: f64,
    /// `ρ_s`.
    pub travel_weight: f64,
    /// `ρ_t`.
    pub tyre_weight: f64,
    /// `ρ_u`.
    pub force_weight: f64,
    /// `N`, Padé sections of the wheelbase delay.
    pub delay_sections: usize,
}

impl Default for RideCost {
    fn default() -> Self {
        Self {
            pitch_weight: DEFAULT_PITCH_WEIGHT,
            travel_weight: DEFAULT_TRAVEL_WEIGHT,
            tyre_weight: DEFAULT_TYRE_WEIGHT,
            force_weight: DEFAULT_FORCE_WEIGHT,
            delay_sections: DEFAULT_DELAY_SECTIONS,
        }
    }
}

/// The generalized plant of the ride cost and the passive figures it is normalized by.
#[derive(Debug, Clone)]
pub struct RideH2Plant {
    /// Inputs [`COST_INPUTS`], outputs [`COST_OUTPUTS`] then `y_f, y_r`.
    pub sys: StateSpace,
    /// Number of measurements (2, the last outputs).
    pub n_meas: usize,
    /// Number of commands (2, the last inputs).
    pub n_ctrl: usize,
    /// The passive car's exact metrics on the road (the normalizers of `J`).
    pub passive: RideMetrics,
}

/// The road shaping filter `H_w(s) = c/(s + ω_c)` from unit white noise `e_road` to the
/// front road displacement `w_f` (module docs).
///
/// # Errors
/// [`RideError::InvalidParameter`] unless the waviness is [`SHAPED_WAVINESS`].
pub fn road_filter(road: &RoadSpec) -> Result<StateSpace, RideError> {
    if road.waviness != SHAPED_WAVINESS {
        return Err(RideError::InvalidParameter {
            name: "waviness",
            expected: "2 for the road shaping filter of the LQG ride cost",
            value: road.waviness,
        });
    }
    let c = PI * N0 * (2.0 * road.gd_n0 * road.speed).sqrt();
    let omega_c = 2.0 * PI * BAND_N_MIN * road.speed;
    Ok(TransferFunction::new(&[c], &[1.0, omega_c])?
        .to_state_space()
        .named(&["e_road"], &["w_f"])?)
}

/// `N` cascaded [2/2] Padé sections of `e^{−sτ/N}` from `w_f` to `w_r` (module docs).
///
/// # Errors
/// [`RideError::InvalidParameter`] unless `tau > 0` is finite and
/// `1 ≤ sections ≤ MAX_DELAY_SECTIONS`.
pub fn delay_filter(tau: f64, sections: usize) -> Result<StateSpace, RideError> {
    positive("wheelbase delay", tau)?;
    if !(1..=MAX_DELAY_SECTIONS).contains(&sections) {
        return Err(RideError::InvalidParameter {
            name: "delay_sections",
            expected: "in 1..=16",
            value: sections as f64,
        });
    }
    let h = tau / sections as f64;
    // (1 − sh/2 + (sh)²/12)/(1 + sh/2 + (sh)²/12) = (s² − 6s/h + 12/h²)/(s² + 6s/h + 12/h²).
    let (b, c) = (6.0 / h, 12.0 / (h * h));
    let section = TransferFunction::new(&[1.0, -b, c], &[1.0, b, c])?.to_state_space();
    let mut sys = section.clone();
    for _ in 1..sections {
        sys = sys.series(&section)?;
    }
    Ok(sys.named(&["w_f"], &["w_r"])?)
}

/// The generalized plant of the ride cost `J` of `cost` for `model` on `road`, with the
/// sensor-noise weights `w_n` (module docs).
///
/// # Errors
/// [`RideError::InvalidParameter`] for a waviness other than 2, a negative weight, a
/// force weight that is not positive, or a bad number of delay sections;
/// [`RideError::Unstable`] if the passive car is not stable; [`RideError::Lti`] if the
/// interconnection fails.
pub fn ride_h2_plant(
    model: &RideModel,
    road: &RoadSpec,
    w_n: &[TransferFunction; 2],
    cost: &RideCost,
) -> Result<RideH2Plant, RideError> {
    for (name, v) in [
        ("pitch_weight", cost.pitch_weight),
        ("travel_weight", cost.travel_weight),
        ("tyre_weight", cost.tyre_weight),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(RideError::InvalidParameter {
                name,
                expected: "finite and >= 0",
                value: v,
            });
        }
    }
    positive("force_weight", cost.force_weight)?;
    let passive = spectral_metrics(model, None, road, &SpectralSettings::default())?.metrics;
    let [f_f, f_r] = model.static_load;
    let tyre_p = [passive.dlc_f * f_f, passive.dlc_r * f_r];
    // z_i = √ρ_i · signal_i / normalizer_i, in COST_OUTPUTS order.
    let scale = [
        1.0 / passive.heave_acc_wk_rms,
        cost.pitch_weight.sqrt() / passive.pitch_acc_rms,
        cost.travel_weight.sqrt() / passive.sd_f_rms,
        cost.travel_weight.sqrt() / passive.sd_r_rms,
        cost.tyre_weight.sqrt() / tyre_p[0],
        cost.tyre_weight.sqrt() / tyre_p[1],
        cost.force_weight.sqrt() / f_f,
        cost.force_weight.sqrt() / f_r,
    ];
    if let Some(bad) = scale.iter().find(|s| !s.is_finite()) {
        return Err(RideError::InvalidParameter {
            name: "passive ride metric (normalizer of the ride cost)",
            expected: "nonzero",
            value: *bad,
        });
    }
    const ACC_MEAS: [&str; 2] = ["acc_meas_f", "acc_meas_r"];
    let vehicle_outputs: Vec<&str> = RIDE_OUTPUTS.iter().chain(&ACC_MEAS).copied().collect();
    let gain = |d: DMatrix<f64>, ins: &[&str], outs: &[&str]| StateSpace::gain(d).named(ins, outs);
    let weighted: [&str; 8] = [
        "heave_acc_wk",
        RIDE_OUTPUTS[1],
        RIDE_OUTPUTS[2],
        RIDE_OUTPUTS[3],
        RIDE_OUTPUTS[4],
        RIDE_OUTPUTS[5],
        RIDE_INPUTS[2],
        RIDE_INPUTS[3],
    ];
    let blocks = [
        road_filter(road)?,
        delay_filter(road.wheelbase_delay(model.wheelbase), cost.delay_sections)?,
        model.sys.clone().named(&RIDE_INPUTS, &vehicle_outputs)?,
        super::wk()?,
        diag_tf(w_n).named(&["n_f", "n_r"], &["noise_f", "noise_r"])?,
        gain(
            DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0]),
            &[ACC_MEAS[0], ACC_MEAS[1], "noise_f", "noise_r"],
            &MEASURED_OUTPUTS,
        )?,
        gain(
            DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&scale)),
            &weighted,
            &COST_OUTPUTS,
        )?,
    ];
    let outputs: Vec<&str> = COST_OUTPUTS
        .iter()
        .chain(&MEASURED_OUTPUTS)
        .copied()
        .collect();
    let sys = connect(&blocks, &COST_INPUTS, &outputs)?;
    Ok(RideH2Plant {
        sys,
        n_meas: MEASURED_OUTPUTS.len(),
        n_ctrl: 2,
        passive,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ride::{ride_model, RoadClass};
    use crate::vehicle::{self, HalfCar};
    use num_complex::Complex64;

    fn model() -> RideModel {
        let car = HalfCar::paper();
        let act = TransferFunction::new(&[75.0], &[1.0, 75.0]).unwrap();
        ride_model(&car, &vehicle::rigid(&car).unwrap(), &act).unwrap()
    }

    /// `2|H_w(j2πf)|²` equals the ISO 8608 spectrum well above the corner (to the
    /// corner's `1 + (ω_c/ω)²`, exactly).
    #[test]
    fn road_filter_reproduces_the_iso_spectrum() {
        let road = RoadSpec::from_class(RoadClass::C, 20.0).unwrap();
        let h = road_filter(&road).unwrap();
        let omega_c = 2.0 * PI * BAND_N_MIN * 20.0;
        for f in [0.5, 2.0, 10.0, 50.0] {
            let w = 2.0 * PI * f;
            let g = h.freq_response(w).unwrap()[(0, 0)].norm_sqr();
            let want = road.psd(f) / (1.0 + (omega_c / w).powi(2));
            assert!((2.0 * g / want - 1.0).abs() < 1e-12, "f = {f}");
        }
        let wavy = RoadSpec::new(road.gd_n0, 2.2, 20.0).unwrap();
        assert!(road_filter(&wavy).is_err());
    }

    /// The Padé cascade is all-pass, and its phase matches `−ωτ` within `0.08°·N` up to
    /// `ωτ = N` (module docs).
    #[test]
    fn delay_filter_is_allpass_and_accurate_in_its_band() {
        let tau = 2.78 / 20.0;
        for n in [1, 4, 6, 8] {
            let d = delay_filter(tau, n).unwrap();
            assert_eq!(d.nstates(), 2 * n);
            for x in [0.1, 0.5, 1.0] {
                let w = x * n as f64 / tau;
                let g = d.freq_response(w).unwrap()[(0, 0)];
                assert!((g.norm() - 1.0).abs() < 1e-12);
                let exact = Complex64::from_polar(1.0, -w * tau);
                let err = (g / exact).arg().abs().to_degrees();
                assert!(err < 0.08 * n as f64, "N = {n}, ωτ = {}: {err}°", w * tau);
            }
        }
        assert!(delay_filter(tau, 0).is_err());
        assert!(delay_filter(-1.0, 2).is_err());
    }

    /// The plant's outputs are the normalized ride signals: at a frequency, the road →
    /// heave channel equals `W_k · H_w · (h_f + h_r e^{−sτ}_Padé) / a_p`, and the passive
    /// (open-loop, `u = 0`) H2 norm² is close to `1 + ρ_θ + 2ρ_s + 2ρ_t` (the Padé and
    /// band approximations differ from the exact metrics by a few per cent only).
    #[test]
    fn passive_cost_is_the_sum_of_the_weights() {
        let m = model();
        let road = RoadSpec::from_class(RoadClass::C, 20.0).unwrap();
        let cost = RideCost::default();
        let noise = [
            TransferFunction::constant(1e-3),
            TransferFunction::constant(1e-3),
        ];
        let p = ride_h2_plant(&m, &road, &noise, &cost).unwrap();
        assert_eq!(p.sys.ninputs(), 5);
        assert_eq!(p.sys.noutputs(), 10);
        assert_eq!(p.sys.nstates(), 10 + 1 + 2 * cost.delay_sections + 8);
        let w = 9.0;
        let got = p.sys.freq_response(w).unwrap()[(0, 0)];
        let hv = m.sys.freq_response(w).unwrap();
        let hw = road_filter(&road).unwrap().freq_response(w).unwrap()[(0, 0)];
        let dl = delay_filter(road.wheelbase_delay(m.wheelbase), cost.delay_sections)
            .unwrap()
            .freq_response(w)
            .unwrap()[(0, 0)];
        let wk = crate::ride::weighting::wk_response(w / (2.0 * PI));
        let want = wk * hw * (hv[(0, 0)] + hv[(0, 1)] * dl) / p.passive.heave_acc_wk_rms;
        assert!((got - want).norm() <= 1e-9 * want.norm());
        let open = p.sys.select(&[0], &(0..8).collect::<Vec<_>>()).unwrap();
        let j = crate::lti::norm::h2_norm(&open).unwrap().powi(2);
        let nominal = 1.0 + cost.pitch_weight + 2.0 * cost.travel_weight + 2.0 * cost.tyre_weight;
        assert!(
            (j / nominal - 1.0).abs() < 0.05,
            "J_passive = {j}, {nominal}"
        );
    }
}
