//! The ride files of `simulate --road` and the vehicle models of `design` (DESIGN.md §5):
//! `ride_summary.json`, `ride.csv`, `vehicle_rigid.json`, `vehicle_flexible.json`.
//!
//! `ride_summary.json` holds `road` (the ISO 8608 road and the Welch self-check of its
//! realization), `time_run` (the time-run settings), and per design `designs.<name>`:
//! `status`, `idle`, `nominal_flexible`, `nominal_rigid`, `sampled` (`count`, `stable`,
//! `median`, `worst`), `time`, `ratio_to_passive` (`nominal_flexible`, `sampled_worst`).
//! With an `lqg` controller in the folder, `lqg_reference` ([`LqgReferenceJson`]) holds the
//! share of LQG's nominal comfort gain that each design keeps and LQG's fate on the
//! sampled flexible vehicles.
//! Every metric block has the keys [`RIDE_KEYS`]; ratios of the actuator forces are `null`
//! (the passive car has none). `ride.csv` has one row per design and case ([`RIDE_CASES`])
//! with the columns `design, case`, [`RIDE_KEYS`], then [`TIME_KEYS`] (empty except in the
//! `time` row).

use super::{atomic_write, format_number, OutputError, SystemJson};
use crate::ride::{RideMetrics, RideModel, TimeResult};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The metric keys of every metric block, in order ([`RideMetrics`]).
pub const RIDE_KEYS: [&str; 8] = [
    "heave_acc_wk_rms",
    "pitch_acc_rms",
    "sd_f_rms",
    "sd_r_rms",
    "dlc_f",
    "dlc_r",
    "force_f_rms",
    "force_r_rms",
];
/// The extra keys of the time run, in order ([`TimeResult`]).
pub const TIME_KEYS: [&str; 7] = [
    "heave_acc_wk_vdv",
    "sd_f_peak",
    "sd_r_peak",
    "liftoff_fraction_f",
    "liftoff_fraction_r",
    "saturated_fraction",
    "bump_stop_hits",
];
/// The `case` values of `ride.csv`, in row order per design.
pub const RIDE_CASES: [&str; 5] = [
    "nominal_flexible",
    "nominal_rigid",
    "sampled_median",
    "sampled_worst",
    "time",
];
/// Files `simulate --road` writes (the plots drawn from the first two); `design` removes
/// them with the other simulation outputs.
pub const RIDE_FILES: [&str; 4] = [
    "ride_summary.json",
    "ride.csv",
    "plot_ride.svg",
    "plot_road.svg",
];
/// The vehicle model files `design` writes.
pub const VEHICLE_FILES: [&str; 2] = ["vehicle_rigid.json", "vehicle_flexible.json"];

/// A vehicle model file: the JSON system with `n_meas`, `n_ctrl` and the static loads.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VehicleJson {
    /// The system (inputs `w_f, w_r, u_f, u_r`; outputs the ride signals, then `y`).
    #[serde(flatten)]
    pub system: SystemJson,
    /// Static front wheel load, N.
    pub static_load_f: f64,
    /// Static rear wheel load, N.
    pub static_load_r: f64,
}

/// The file of a ride model ([`crate::ride::ride_model`]).
pub fn vehicle_json(model: &RideModel) -> VehicleJson {
    let mut system = SystemJson::from_system(&model.sys);
    system.n_meas = Some(model.n_meas);
    system.n_ctrl = Some(model.n_ctrl);
    VehicleJson {
        system,
        static_load_f: model.static_load[0],
        static_load_r: model.static_load[1],
    }
}

/// One band of the road self-check: target and estimated mean PSD over it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PsdBandJson {
    /// Lowest bin frequency, Hz.
    pub f_lo: f64,
    /// Highest bin frequency, Hz.
    pub f_hi: f64,
    /// Target power over the band, m².
    pub target: f64,
    /// Estimated power over the band, m².
    pub estimate: f64,
}

/// The Welch self-check of the road realization against its ISO 8608 target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SelfCheckJson {
    /// Every band within the tolerance.
    pub passed: bool,
    /// Largest `|estimate/target − 1|` over the bands.
    pub max_rel_error: f64,
    /// The tolerance applied.
    pub tolerance: f64,
    /// Estimated over target power on the checked range.
    pub total_ratio: f64,
    /// Welch frequency resolution, Hz.
    pub resolution_hz: f64,
    /// Welch segments averaged.
    pub segments: usize,
    /// The comparison bands.
    pub bands: Vec<PsdBandJson>,
    /// Welch estimate inside the road band, thinned to log-spaced bins: frequencies, Hz.
    pub welch_hz: Vec<f64>,
    /// The estimated front-road PSD at [`Self::welch_hz`], m²/Hz.
    pub welch_psd: Vec<f64>,
}

/// `road` of `ride_summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoadJson {
    /// ISO 8608 class letter, or `null` for a road given by `gd_n0`.
    pub class: Option<String>,
    /// `G_d(n₀)`, m³.
    pub gd_n0: f64,
    /// `n₀`, cycles/m.
    pub n0: f64,
    /// Waviness `w`.
    pub waviness: f64,
    /// Speed, m/s.
    pub speed: f64,
    /// Rear-wheel delay `(l_f + l_r)/v`, s.
    pub wheelbase_delay: f64,
    /// `[0.011, 2.83]` cycles/m.
    pub band_cycles_per_m: [f64; 2],
    /// The band in Hz, `v ·` the above.
    pub band_hz: [f64; 2],
    /// Welch self-check of the time run's road.
    pub self_check: SelfCheckJson,
}

/// `time_run` of `ride_summary.json`: the settings of the time runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeRunJson {
    /// Evaluated duration, s.
    pub duration: f64,
    /// Discarded start-up, s.
    pub settle: f64,
    /// Time step, s.
    pub dt: f64,
    /// Road seed.
    pub seed: u64,
    /// Actuator command limit, N.
    pub f_max: Option<f64>,
    /// Bump stops at `±travel_limit`, m.
    pub travel_limit: Option<f64>,
    /// Bump-stop stiffness, N/m.
    pub bump_stop_stiffness: f64,
}

/// Ratios to the passive car (the keys of [`RideMetrics`]; `None` where passive is 0).
pub type RideRatios = RideMetrics<Option<f64>>;

/// `design / passive` per metric; `None` where the passive value is not positive.
pub fn ride_ratios(design: &RideMetrics, passive: &RideMetrics) -> RideRatios {
    let (d, p) = (design.as_array(), passive.as_array());
    RideMetrics::from_array(std::array::from_fn(|i| (p[i] > 0.0).then(|| d[i] / p[i])))
}

/// `ratio_to_passive` of a design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatiosJson {
    /// Nominal flexible car.
    pub nominal_flexible: RideRatios,
    /// Worst sampled vehicle (the design's worst over the passive car's worst, per metric).
    pub sampled_worst: RideRatios,
}

/// `sampled` of a design: spectral metrics over the sampled flexible vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampledJson {
    /// Vehicles evaluated (random samples and vertices whose model could be built).
    pub count: usize,
    /// Of those, vehicles with a stable closed loop (the statistics are over these).
    pub stable: usize,
    /// Median per metric.
    pub median: RideMetrics,
    /// Largest per metric.
    pub worst: RideMetrics,
}

/// One design of `ride_summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignRideJson {
    /// `evaluated`.
    pub status: String,
    /// Every ride metric but the forces within [`IDLE_TOLERANCE`] of passive on the
    /// nominal flexible car (`false` for passive itself).
    pub idle: bool,
    /// Spectral metrics, nominal flexible car.
    pub nominal_flexible: RideMetrics,
    /// Spectral metrics, nominal rigid car.
    pub nominal_rigid: RideMetrics,
    /// Sampled flexible vehicles.
    pub sampled: SampledJson,
    /// Seeded time run on the flexible car with saturation and bump stops.
    pub time: TimeResult,
    /// Ratios to passive.
    pub ratio_to_passive: RatiosJson,
    /// The config's ride budget (`[ride] budget`) judged at this road and speed, if set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget: Option<BudgetJson>,
}

/// `budget` of a design in `ride_summary.json`: the comfort and road-holding ratios to
/// passive ([`RIDE_KEYS`] but the forces) of the nominal flexible car and of the worst
/// sampled vehicle against `[ride] budget` (the design checked it on the nominal car and
/// the 32 vertices at its budget speeds; here on every sampled vehicle at this speed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BudgetJson {
    /// The budget (ratio to passive).
    pub budget: f64,
    /// Every ratio within it.
    pub within: bool,
    /// The largest ratio.
    pub largest: f64,
    /// Its key ([`RIDE_KEYS`]).
    pub metric: String,
    /// Where: `nominal_flexible` or `sampled_worst`.
    pub case: BudgetCase,
}

/// Where a budget verdict's largest ratio lies (the `ratio_to_passive` key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BudgetCase {
    /// The nominal flexible car.
    NominalFlexible,
    /// The worst sampled vehicle.
    SampledWorst,
}

impl BudgetCase {
    /// In words, for the console.
    pub fn words(self) -> &'static str {
        match self {
            Self::NominalFlexible => "nominal flexible car",
            Self::SampledWorst => "worst sampled vehicle",
        }
    }
}

impl BudgetJson {
    /// The verdict of `ratios` against `budget`.
    pub fn of(budget: f64, ratios: &RatiosJson) -> Self {
        let mut largest = (f64::NEG_INFINITY, 0, BudgetCase::NominalFlexible);
        for (case, r) in [
            (BudgetCase::NominalFlexible, &ratios.nominal_flexible),
            (BudgetCase::SampledWorst, &ratios.sampled_worst),
        ] {
            for (i, v) in r.as_array()[..6].iter().enumerate() {
                if let Some(v) = *v {
                    if v > largest.0 || v.is_nan() {
                        largest = (v, i, case);
                    }
                }
            }
        }
        Self {
            budget,
            within: largest.0 <= budget,
            largest: largest.0,
            metric: RIDE_KEYS[largest.1].to_string(),
            case: largest.2,
        }
    }
}

/// A design is idle when every comfort, travel and tyre-load ratio lies within this of 1.
pub const IDLE_TOLERANCE: f64 = 0.01;

/// `ride_summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RideSummary {
    /// The road.
    pub road: RoadJson,
    /// The time-run settings.
    pub time_run: TimeRunJson,
    /// Sampled-vehicle seed and number of random draws (plus 32 vertices).
    pub samples: SamplesJson,
    /// Per design name (the designs stable on the nominal cars).
    pub designs: BTreeMap<String, DesignRideJson>,
    /// Designs whose nominal rigid or flexible closed loop is unstable: not evaluated.
    pub unstable: Vec<String>,
    /// The LQG design as the nominal reference (only with an `lqg` controller).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lqg_reference: Option<LqgReferenceJson>,
}

/// `lqg_reference` of `ride_summary.json`: how much of the LQG design's nominal comfort
/// gain each design keeps, and how LQG fares on the sampled flexible vehicles. With
/// `[lqg] cost = "ride"` LQG is the H2-optimal controller of the ride cost on the nominal
/// rigid car, so the shares are taken there: for design `d`,
///
/// ```text
///   share_d = (a_p − a_d)/(a_p − a_lqg),   a = W_k-weighted RMS heave acceleration,
/// ```
///
/// on the nominal rigid car (1: all of LQG's gain, 0: none, < 0: worse than passive).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LqgReferenceJson {
    /// `a_p`, passive, nominal rigid car, m/s².
    pub passive_heave_acc_wk_rms: f64,
    /// `a_lqg`, nominal rigid car, m/s² (`null` if LQG is unstable there).
    pub lqg_heave_acc_wk_rms: Option<f64>,
    /// `share_d` per design evaluated (`null` where `a_lqg` is missing or `a_lqg ≥ a_p`).
    pub share_of_lqg_gain: BTreeMap<String, Option<f64>>,
    /// LQG's closed loop with the nominal flexible car is stable.
    pub nominal_flexible_stable: bool,
    /// LQG on the sampled flexible vehicles.
    pub sampled: LqgSampledJson,
}

/// `lqg_reference.sampled`: LQG on the sampled flexible vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LqgSampledJson {
    /// Vehicles evaluated.
    pub count: usize,
    /// Vehicles whose closed loop with LQG is stable.
    pub stable: usize,
    /// `stable / count`.
    pub stable_share: f64,
    /// Median over the stable vehicles of LQG's W_k heave RMS over the passive car's on the
    /// same vehicle (`null` if none is stable).
    pub median_comfort_ratio: Option<f64>,
    /// Largest such ratio (`null` if none is stable).
    pub worst_comfort_ratio: Option<f64>,
}

/// `samples` of `ride_summary.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SamplesJson {
    /// Random draws.
    pub random: usize,
    /// Vertices of the uncertainty box.
    pub vertices: usize,
    /// Seed.
    pub seed: u64,
}

/// Design names in report order: `passive`, `lqg`, then the others sorted.
pub fn display_order(summary: &RideSummary) -> Vec<&str> {
    let mut names: Vec<&str> = summary.designs.keys().map(String::as_str).collect();
    let rank = |n: &str| match n {
        super::contract::PASSIVE => 0,
        "lqg" => 1,
        _ => 2,
    };
    names.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.cmp(b)));
    names
}

fn push_numbers(
    out: &mut String,
    values: &[f64],
    file: &str,
    design: &str,
) -> Result<(), OutputError> {
    for v in values {
        if !v.is_finite() {
            return Err(OutputError::NonFinite {
                file: file.to_string(),
                column: design.to_string(),
            });
        }
        out.push(',');
        out.push_str(&format_number(*v));
    }
    Ok(())
}

/// `ride.csv` text (module docs).
///
/// # Errors
/// [`OutputError::NonFinite`] for a NaN or infinite metric.
pub fn ride_csv(summary: &RideSummary) -> Result<String, OutputError> {
    const FILE: &str = "ride.csv";
    let mut out = String::from("design,case");
    for k in RIDE_KEYS.iter().chain(&TIME_KEYS) {
        out.push(',');
        out.push_str(k);
    }
    out.push('\n');
    let empty = ",".repeat(TIME_KEYS.len());
    for name in display_order(summary) {
        let d = &summary.designs[name];
        let t = &d.time;
        let blocks = [
            &d.nominal_flexible,
            &d.nominal_rigid,
            &d.sampled.median,
            &d.sampled.worst,
            &t.metrics,
        ];
        for (case, m) in RIDE_CASES.iter().zip(blocks) {
            out.push_str(name);
            out.push(',');
            out.push_str(case);
            push_numbers(&mut out, &m.as_array(), FILE, name)?;
            if *case == "time" {
                push_numbers(
                    &mut out,
                    &[
                        t.heave_acc_wk_vdv,
                        t.sd_f_peak,
                        t.sd_r_peak,
                        t.liftoff_fraction_f,
                        t.liftoff_fraction_r,
                        t.saturated_fraction,
                        t.bump_stop_hits as f64,
                    ],
                    FILE,
                    name,
                )?;
            } else {
                out.push_str(&empty);
            }
            out.push('\n');
        }
    }
    Ok(out)
}

/// Writes `ride_summary.json` and `ride.csv` into `dir`, atomically.
///
/// # Errors
/// As [`super::write_json`] and [`atomic_write`].
pub fn write_ride(dir: &Path, summary: &RideSummary) -> Result<(), OutputError> {
    let csv = ride_csv(summary)?;
    super::write_json(dir, "ride_summary.json", summary)?;
    atomic_write(&dir.join("ride.csv"), csv.as_bytes())
}
