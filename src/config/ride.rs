//! `[ride]`: the ISO 8608 road and the time-run settings of `suspmu simulate --road`.
//!
//! The road is requested by `class` (`"A"` … `"H"`, ISO 8608 geometric means
//! `G_d(n₀) = 16·4^k ×10⁻⁶ m³`) or by `gd_n0` [m³] directly (not both); without either,
//! `simulate` runs no ride evaluation unless `--road` asks for one. The other keys have
//! defaults and are always validated:
//!
//! | key | default | meaning |
//! |---|---|---|
//! | `waviness` | 2 | exponent `w` of `G_d(n) = G_d(n₀)(n/n₀)^(−w)` |
//! | `speed` | 20 m/s | vehicle speed `v` (`f = v n`) |
//! | `duration` | 120 s | evaluated length of the time run |
//! | `settle` | 5 s | start-up transient discarded before it |
//! | `dt` | 1 ms | time step of the time run |
//! | `seed` | 2003 | seed of the road realization |
//! | `f_max` | 3000 N | actuator command limit of the time run |
//! | `travel_limit` | 0.1 m | suspension travel at which the bump stops engage |
//! | `bump_stop_stiffness` | 2.5·10⁵ N/m | linear bump-stop spring |
//!
//! Two optional keys make the ride a design constraint (`simulate` reports each design's
//! verdict at its road and speed):
//! `budget` (a ratio, e.g. 1.10) and `budget_speeds` (m/s, default `[speed]`). With them
//! every controller the μ design accepts (an iterate that reaches the target, an α trial,
//! a reduced controller) must keep each comfort and road-holding RMS metric within
//! `budget` × the passive car's, on the nominal flexible vehicle and on the worst of the
//! 32 vertices of the uncertainty box, at each budget speed on this road
//! (`crate::app::budget`). They need `class` or `gd_n0`.
//!
//! `f_max = 3000 N` is of the order of the front static wheel load of the paper's car
//! (3.6 kN), a typical hydraulic actuator's capacity; `travel_limit = 0.1 m` a typical
//! passenger-car rebound/jounce travel. Both only matter for the time run (the spectral
//! metrics are linear).

use super::{invalid, positive, ConfigError};
use crate::ride::time::{
    DEFAULT_BUMP_STOP_STIFFNESS, DEFAULT_DT, DEFAULT_DURATION, DEFAULT_SEED, DEFAULT_SETTLE,
};
use crate::ride::{RoadClass, RoadSpec, TimeSettings};
use serde::{Deserialize, Serialize};

/// Default vehicle speed of the ride evaluation, m/s.
pub const DEFAULT_RIDE_SPEED: f64 = 20.0;
/// Default actuator command limit of the time run, N.
pub const DEFAULT_F_MAX: f64 = 3000.0;
/// Default suspension travel limit (bump stops) of the time run, m.
pub const DEFAULT_TRAVEL_LIMIT: f64 = 0.1;

/// `[ride]` as written in the file (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(missing_docs)]
pub struct RawRide {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub class: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gd_n0: Option<f64>,
    pub waviness: f64,
    pub speed: f64,
    pub duration: f64,
    pub settle: f64,
    pub dt: f64,
    pub seed: u64,
    pub f_max: f64,
    pub travel_limit: f64,
    pub bump_stop_stiffness: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget_speeds: Option<Vec<f64>>,
}

impl Default for RawRide {
    fn default() -> Self {
        Self {
            class: None,
            gd_n0: None,
            waviness: crate::ride::road::DEFAULT_WAVINESS,
            speed: DEFAULT_RIDE_SPEED,
            duration: DEFAULT_DURATION,
            settle: DEFAULT_SETTLE,
            dt: DEFAULT_DT,
            seed: DEFAULT_SEED,
            f_max: DEFAULT_F_MAX,
            travel_limit: DEFAULT_TRAVEL_LIMIT,
            bump_stop_stiffness: DEFAULT_BUMP_STOP_STIFFNESS,
            budget: None,
            budget_speeds: None,
        }
    }
}

/// The road level: an ISO 8608 class or a `G_d(n₀)` [m³].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RoadLevel {
    /// A class `A` … `H`.
    Class(RoadClass),
    /// `G_d(n₀)`, m³ (finite, `> 0`).
    GdN0(f64),
}

impl RoadLevel {
    /// A `--road` value: a class letter, or a number read as `G_d(n₀)` [m³].
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming `key` for an unknown class or a non-positive number.
    pub fn parse(text: &str, key: &str) -> Result<Self, ConfigError> {
        match text.trim().parse::<f64>() {
            Ok(v) => Ok(Self::GdN0(positive(key, v)?)),
            Err(_) => RoadClass::parse(text.trim())
                .map(Self::Class)
                .map_err(|e| invalid(key, e.to_string())),
        }
    }
}

/// The validated `[ride]` section.
#[derive(Debug, Clone, PartialEq)]
pub struct RideSpec {
    /// The road requested by the config (`None`: no ride evaluation unless `--road`).
    pub level: Option<RoadLevel>,
    /// Waviness `w`.
    pub waviness: f64,
    /// Vehicle speed, m/s.
    pub speed: f64,
    /// Settings of the time run (saturation and bump stops always on).
    pub time: TimeSettings,
    /// The ride budget of the μ designs (`budget`, `budget_speeds`), if any.
    pub budget: Option<RideBudgetSpec>,
}

/// `[ride] budget` and `budget_speeds`: every accepted controller keeps each comfort and
/// road-holding RMS metric within `ratio` × the passive car's at each of `speeds`.
#[derive(Debug, Clone, PartialEq)]
pub struct RideBudgetSpec {
    /// Largest ratio to the passive car's metric (finite, ≥ 1).
    pub ratio: f64,
    /// Speeds [m/s] (non-empty, each finite and > 0).
    pub speeds: Vec<f64>,
}

impl RideSpec {
    /// The road of `level` with this section's waviness and speed.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming `ride.speed` / `ride.waviness` (not expected for a
    /// validated section).
    pub fn road(&self, level: RoadLevel) -> Result<RoadSpec, ConfigError> {
        self.road_at(level, self.speed)
    }

    /// The road of `level` with this section's waviness, met at `speed` [m/s].
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] naming `ride` for a non-positive speed or waviness.
    pub fn road_at(&self, level: RoadLevel, speed: f64) -> Result<RoadSpec, ConfigError> {
        let (class, gd_n0) = match level {
            RoadLevel::Class(c) => (Some(c), c.gd_n0()),
            RoadLevel::GdN0(g) => (None, g),
        };
        let road = RoadSpec::new(gd_n0, self.waviness, speed)
            .map_err(|e| invalid("ride", e.to_string()))?;
        Ok(RoadSpec { class, ..road })
    }
}

/// Validates `[ride]`: each error names its key (`ride.class`, `ride.speed`, …).
pub(super) fn ride_spec(r: &RawRide) -> Result<RideSpec, ConfigError> {
    let level = match (&r.class, r.gd_n0) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                "ride.gd_n0",
                "give either ride.class or ride.gd_n0, not both",
            ))
        }
        (Some(c), None) => Some(RoadLevel::Class(
            RoadClass::parse(c).map_err(|e| invalid("ride.class", e.to_string()))?,
        )),
        (None, Some(g)) => Some(RoadLevel::GdN0(positive("ride.gd_n0", g)?)),
        (None, None) => None,
    };
    let settle = r.settle;
    if !(settle.is_finite() && settle >= 0.0) {
        return Err(invalid(
            "ride.settle",
            format!("must be a finite number >= 0, found {settle}"),
        ));
    }
    let budget = match (r.budget, &r.budget_speeds) {
        (None, None) => None,
        (None, Some(_)) => {
            return Err(invalid(
                "ride.budget_speeds",
                "needs ride.budget (the largest ratio to the passive car)",
            ))
        }
        (Some(ratio), speeds) => {
            if !(ratio.is_finite() && ratio >= 1.0) {
                return Err(invalid(
                    "ride.budget",
                    format!("must be a finite ratio >= 1 to the passive car, found {ratio}"),
                ));
            }
            if level.is_none() {
                return Err(invalid(
                    "ride.budget",
                    "needs a road: give ride.class or ride.gd_n0",
                ));
            }
            let speeds = speeds.clone().unwrap_or_else(|| vec![r.speed]);
            if speeds.is_empty() {
                return Err(invalid(
                    "ride.budget_speeds",
                    "must name at least one speed",
                ));
            }
            for &v in &speeds {
                positive("ride.budget_speeds", v)?;
            }
            Some(RideBudgetSpec { ratio, speeds })
        }
    };
    let spec = RideSpec {
        level,
        waviness: positive("ride.waviness", r.waviness)?,
        speed: positive("ride.speed", r.speed)?,
        time: TimeSettings {
            dt: positive("ride.dt", r.dt)?,
            duration: positive("ride.duration", r.duration)?,
            settle,
            seed: r.seed,
            f_max: Some(positive("ride.f_max", r.f_max)?),
            travel_limit: Some(positive("ride.travel_limit", r.travel_limit)?),
            bump_stop_stiffness: positive("ride.bump_stop_stiffness", r.bump_stop_stiffness)?,
        },
        budget,
    };
    let steps = (spec.time.settle + spec.time.duration) / spec.time.dt;
    if steps > crate::ride::road::MAX_REALIZATION_LEN as f64 {
        return Err(invalid(
            "ride.dt",
            format!(
                "(settle + duration)/dt = {steps:.3e} steps is more than 2^27; use a larger step"
            ),
        ));
    }
    check_nyquist(&spec, "ride.dt")?;
    Ok(spec)
}

/// The time step must resolve the top of the road band `2.83 v` Hz (Nyquist `1/(2 dt)`).
///
/// # Errors
/// [`ConfigError::Invalid`] naming `key`.
pub fn check_nyquist(spec: &RideSpec, key: &str) -> Result<(), ConfigError> {
    let f_hi = crate::ride::road::BAND_N_MAX * spec.speed;
    let nyquist = 0.5 / spec.time.dt;
    if f_hi >= nyquist {
        return Err(invalid(
            key,
            format!(
                "time step {} s cannot represent the road band up to {f_hi:.1} Hz at {} m/s \
                 (Nyquist frequency {nyquist:.1} Hz): use a smaller ride.dt",
                spec.time.dt, spec.speed
            ),
        ));
    }
    Ok(())
}
