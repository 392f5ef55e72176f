//! `[lqg]`: the LQG (H2) comparison design and its cost.
//!
//! | key | default | meaning |
//! |---|---|---|
//! | `cost` | `"paper"` | `"paper"`: H2 norm of the paper's performance outputs on the nominal generalized plant; `"ride"`: the ride cost of [`crate::ride::cost`] |
//! | `state_weight` | 1 | `"paper"`: multiplies the non-control performance outputs |
//! | `control_weight` | 1 | `"paper"`: multiplies the control-force outputs |
//! | `pitch_weight` | 0.5 | `"ride"`: `ρ_θ`, weight of the pitch acceleration's mean square relative to the passive car's |
//! | `travel_weight` | 0.3 | `"ride"`: `ρ_s`, the same for each suspension travel |
//! | `tyre_weight` | 0.3 | `"ride"`: `ρ_t`, the same for each dynamic tyre load |
//! | `force_weight` | 0.01 | `"ride"`: `ρ_u`, weight of each force command's mean square relative to its static wheel load squared (> 0) |
//! | `delay_sections` | 6 | `"ride"`: second-order Padé sections of the wheelbase delay |
//!
//! `cost = "ride"` takes the road of `[ride]` (`class` or `gd_n0`, `speed`; `waviness`
//! must be 2, the spectrum with a first-order shaping filter); the ride keys are refused
//! with `cost = "paper"`.

use super::{invalid, nonnegative, positive, ConfigError, RideSpec};
use crate::ride::cost::{
    RideCost, DEFAULT_DELAY_SECTIONS, DEFAULT_FORCE_WEIGHT, DEFAULT_PITCH_WEIGHT,
    DEFAULT_TRAVEL_WEIGHT, DEFAULT_TYRE_WEIGHT, MAX_DELAY_SECTIONS, SHAPED_WAVINESS,
};
use serde::{Deserialize, Serialize};

/// `[lqg]` as written in the file (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(missing_docs)]
pub struct RawLqg {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<String>,
    pub state_weight: f64,
    pub control_weight: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_weight: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub travel_weight: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tyre_weight: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force_weight: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delay_sections: Option<usize>,
}

impl Default for RawLqg {
    fn default() -> Self {
        Self {
            cost: None,
            state_weight: 1.0,
            control_weight: 1.0,
            pitch_weight: None,
            travel_weight: None,
            tyre_weight: None,
            force_weight: None,
            delay_sections: None,
        }
    }
}

/// The cost of the LQG design (`[lqg] cost`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LqgCost {
    /// `"paper"` (default): the paper's performance outputs scaled by `state_weight` and
    /// `control_weight` ([`crate::synth::lqg`]).
    Paper,
    /// `"ride"`: the nominal ride cost on the `[ride]` road ([`crate::ride::cost`]).
    Ride(RideCost),
}

/// LQG (H2) comparison design settings.
#[derive(Debug, Clone, PartialEq)]
pub struct LqgSpec {
    /// Multiplies the non-control performance outputs (`cost = "paper"`).
    pub state_weight: f64,
    /// Multiplies the control-force outputs (`cost = "paper"`).
    pub control_weight: f64,
    /// The cost.
    pub cost: LqgCost,
}

/// Validates `[lqg]` against the validated `[ride]` section (module docs).
pub(super) fn lqg_spec(raw: &RawLqg, ride: &RideSpec) -> Result<LqgSpec, ConfigError> {
    let state_weight = positive("lqg.state_weight", raw.state_weight)?;
    let control_weight = positive("lqg.control_weight", raw.control_weight)?;
    let ride_keys = [
        ("lqg.pitch_weight", raw.pitch_weight.is_some()),
        ("lqg.travel_weight", raw.travel_weight.is_some()),
        ("lqg.tyre_weight", raw.tyre_weight.is_some()),
        ("lqg.force_weight", raw.force_weight.is_some()),
        ("lqg.delay_sections", raw.delay_sections.is_some()),
    ];
    let cost = match raw.cost.as_deref().unwrap_or("paper") {
        "paper" => {
            if let Some((key, _)) = ride_keys.iter().find(|k| k.1) {
                return Err(invalid(key, "applies to cost = \"ride\" only"));
            }
            LqgCost::Paper
        }
        "ride" => {
            if ride.level.is_none() {
                return Err(invalid(
                    "lqg.cost",
                    "\"ride\" needs the road of [ride]: set ride.class or ride.gd_n0",
                ));
            }
            if ride.waviness != SHAPED_WAVINESS {
                return Err(invalid(
                    "lqg.cost",
                    format!(
                        "\"ride\" needs ride.waviness = 2 (the road shaping filter), found {}",
                        ride.waviness
                    ),
                ));
            }
            let delay_sections = raw.delay_sections.unwrap_or(DEFAULT_DELAY_SECTIONS);
            if !(1..=MAX_DELAY_SECTIONS).contains(&delay_sections) {
                return Err(invalid(
                    "lqg.delay_sections",
                    format!("must be in 1..={MAX_DELAY_SECTIONS}, found {delay_sections}"),
                ));
            }
            LqgCost::Ride(RideCost {
                pitch_weight: nonnegative(
                    "lqg.pitch_weight",
                    raw.pitch_weight.unwrap_or(DEFAULT_PITCH_WEIGHT),
                )?,
                travel_weight: nonnegative(
                    "lqg.travel_weight",
                    raw.travel_weight.unwrap_or(DEFAULT_TRAVEL_WEIGHT),
                )?,
                tyre_weight: nonnegative(
                    "lqg.tyre_weight",
                    raw.tyre_weight.unwrap_or(DEFAULT_TYRE_WEIGHT),
                )?,
                force_weight: positive(
                    "lqg.force_weight",
                    raw.force_weight.unwrap_or(DEFAULT_FORCE_WEIGHT),
                )?,
                delay_sections,
            })
        }
        other => {
            return Err(invalid(
                "lqg.cost",
                format!("expected \"paper\" or \"ride\", found \"{other}\""),
            ))
        }
    };
    Ok(LqgSpec {
        state_weight,
        control_weight,
        cost,
    })
}
