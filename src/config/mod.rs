//! TOML configuration: raw schema, `--set` overrides and validation into a typed [`Spec`].
//!
//! Two stages (STYLE.md habit 3): the file is parsed into the raw serde structs of
//! [`schema`] (`deny_unknown_fields`, every key optional with the paper's value as default),
//! then [`Spec::from_raw`] checks every value and turns weights into transfer functions.
//! Each error names the TOML path, what was expected and what was found; parse errors
//! carry line and column from the TOML parser.

pub mod lqg;
pub mod ride;
pub mod schema;

use crate::lti::{LtiError, TransferFunction};
use crate::vehicle::{FlexibleBody, HalfCar, Uncertainty, VehicleError};
pub use ride::{RideBudgetSpec, RideSpec, RoadLevel};
pub use schema::{RawConfig, WeightSpec};
use std::path::Path;

/// The paper's example, embedded in the binary (also shipped as `configs/gaspar2003.toml`).
pub const DEFAULT_CONFIG: &str = include_str!("../../configs/gaspar2003.toml");

/// Name of the embedded default configuration (used for the output folder).
pub const DEFAULT_CONFIG_NAME: &str = "gaspar2003";

/// Fewest points of the synthesis grid `[synthesis] omega_points`: every D–K step fits
/// its scalings to the μ sweep on this grid, and a coarser grid misses the peaks between
/// its points (the final analysis, on a denser grid, then contradicts the iteration).
pub const MIN_SYNTHESIS_OMEGA_POINTS: usize = 20;

/// Most points of the synthesis grid: each D–K iteration runs a μ sweep on every point,
/// and 1000 points already take minutes per iteration.
pub const MAX_SYNTHESIS_OMEGA_POINTS: usize = 1000;

/// Most points of the output grid `[output] omega_points` (frequency-response CSV rows).
pub const MAX_OUTPUT_OMEGA_POINTS: usize = 100_000;

/// Most sampled vehicles `[simulation] samples`: each one is a closed-loop eigenvalue
/// problem per design (and a ride evaluation with `--road`), so 10 000 take tens of minutes.
pub const MAX_SAMPLES: usize = 10_000;

/// Most time steps `duration / dt` of the bump simulation: every step is a row of
/// `bump.csv` with every signal of every design (10⁶ rows are ≈ 0.5 GB of text).
pub const MAX_SIMULATION_STEPS: f64 = 1e6;

/// Fewest nodes of the flexible body (one elastic mode), reached when an overhang is 0;
/// each positive overhang needs a node of its own besides the two axle nodes.
pub const MIN_FLEXIBLE_NODES: usize = 3;

/// Most nodes of the flexible body.
pub const MAX_FLEXIBLE_NODES: usize = 64;

/// Schema version this build reads.
pub const SCHEMA_VERSION: i64 = 1;

pub use crate::plant::STANDARD_GRAVITY;

/// A configuration error: the TOML path (or `<file>`), and the message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("cannot read config '{path}': {reason}")]
    Read {
        /// File path.
        path: String,
        /// OS reason.
        reason: String,
    },
    /// TOML syntax or schema error (unknown key, wrong type), with location.
    #[error("{source_name}: {message}")]
    Parse {
        /// File name or `<default>`.
        source_name: String,
        /// The parser's message, including line and column.
        message: String,
    },
    /// A value is out of range or inconsistent.
    #[error("{path}: {message}")]
    Invalid {
        /// TOML path of the offending value, e.g. `vehicle.m_s`.
        path: String,
        /// What was expected and what was found.
        message: String,
    },
    /// A `--set key=value` override is malformed.
    #[error("--set {arg}: {message}")]
    Override {
        /// The argument as given.
        arg: String,
        /// What is wrong with it.
        message: String,
    },
}

fn invalid(path: &str, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        path: path.to_string(),
        message: message.into(),
    }
}

/// Reads a configuration file (or the embedded default when `path` is `None`) into a TOML
/// table, so that overrides can be applied before the schema is checked.
///
/// # Errors
/// [`ConfigError::Read`] or [`ConfigError::Parse`].
pub fn load_table(path: Option<&Path>) -> Result<(String, String, toml::Table), ConfigError> {
    let (name, text) = match path {
        None => (
            format!("<default {DEFAULT_CONFIG_NAME}>"),
            DEFAULT_CONFIG.to_string(),
        ),
        Some(p) => {
            if p.is_dir() {
                return Err(ConfigError::Read {
                    path: p.display().to_string(),
                    reason: "is a directory, expected a TOML file".into(),
                });
            }
            let bytes = std::fs::read(p).map_err(|e| ConfigError::Read {
                path: p.display().to_string(),
                reason: e.to_string(),
            })?;
            let text = String::from_utf8(bytes).map_err(|e| ConfigError::Parse {
                source_name: p.display().to_string(),
                message: format!(
                    "not UTF-8 text (invalid byte at offset {}); expected a TOML file",
                    e.utf8_error().valid_up_to()
                ),
            })?;
            (p.display().to_string(), text)
        }
    };
    if text.trim().is_empty() {
        return Err(ConfigError::Parse {
            source_name: name,
            message: "the file is empty; expected at least `version = 1`".into(),
        });
    }
    let table: toml::Table = toml::from_str(&text).map_err(|e| ConfigError::Parse {
        source_name: name.clone(),
        message: e.to_string().trim_end().to_string(),
    })?;
    Ok((name, text, table))
}

/// Applies one `key.path=value` override (value in TOML syntax; a bare word that is not
/// valid TOML is taken as a string).
///
/// # Errors
/// [`ConfigError::Override`] if the argument has no `=`, an empty key, or the path runs
/// through a non-table value.
pub fn apply_override(table: &mut toml::Table, arg: &str) -> Result<(), ConfigError> {
    let err = |message: &str| ConfigError::Override {
        arg: arg.to_string(),
        message: message.to_string(),
    };
    let (key, value) = arg
        .split_once('=')
        .ok_or_else(|| err("expected key.path=value"))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(err("empty key"));
    }
    let value_text = value.trim();
    let parsed: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value_text}")) {
        Ok(mut t) => t.remove("v").ok_or_else(|| err("no value"))?,
        Err(_) => toml::Value::String(value_text.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for part in &parts[..parts.len() - 1] {
        let entry = cur
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry
            .as_table_mut()
            .ok_or_else(|| err(&format!("'{part}' is not a table")))?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), parsed);
    Ok(())
}

/// Loads, overrides and validates a configuration.
///
/// # Errors
/// Any [`ConfigError`].
pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<(RawConfig, Spec), ConfigError> {
    let (name, text, mut table) = load_table(path)?;
    let raw = if overrides.is_empty() {
        // Parse the text itself so that schema errors carry the user's line and column.
        RawConfig::from_text(&text, &name)?
    } else {
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        RawConfig::from_table(table, &name)?
    };
    let spec = Spec::from_raw(&raw)?;
    Ok((raw, spec))
}

/// Which design methods to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DesignMethod {
    /// Complex μ synthesis by D–K iteration (Δ = diag(Δ_m, Δ_p), weight W_R¹).
    Complex,
    /// Mixed μ synthesis by D,G–K iteration (five real δ's, Δ_m, Δ_p, weight W_R²).
    Mixed,
}

impl DesignMethod {
    /// Name used in file names and `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Complex => "complex",
            Self::Mixed => "mixed",
        }
    }
}

/// A frequency grid `count` log-spaced points in `[lo, hi]` rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Lowest frequency [rad/s].
    pub lo: f64,
    /// Highest frequency [rad/s].
    pub hi: f64,
    /// Number of points.
    pub count: usize,
}

impl Grid {
    /// The grid's frequencies.
    pub fn omegas(&self) -> Vec<f64> {
        crate::lti::logspace(self.lo, self.hi, self.count)
    }
}

/// Weighting functions of Fig. 3 (paper §4) as transfer functions, per channel.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightsSpec {
    /// Factor applied to the performance heave and pitch accelerations (1/g or 1).
    pub accel_scale: f64,
    /// W_R¹, unmodelled-dynamics weight of the complex design.
    pub w_r_complex: TransferFunction,
    /// W_R², unmodelled-dynamics weight of the mixed design.
    pub w_r_mixed: TransferFunction,
    /// Performance weights in output order: z_a, z_θ, z_sd f, z_sd r, z_td f, z_td r,
    /// z_u f, z_u r.
    pub w_p: [TransferFunction; 8],
    /// Road input weights, front and rear.
    pub w_w: [TransferFunction; 2],
    /// Sensor noise weights, front and rear.
    pub w_n: [TransferFunction; 2],
}

/// D–K / D,G–K settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthesisSpec {
    /// Designs to run, in order.
    pub designs: Vec<DesignMethod>,
    /// Robust-performance target for peak μ.
    pub mu_target: f64,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Relative improvement of peak μ below which the iteration stops.
    pub stall_tolerance: f64,
    /// μ sweep grid.
    pub grid: Grid,
    /// Highest order of a fitted scaling.
    pub max_fit_order: usize,
    /// Relative tolerance of the γ bisection.
    pub gamma_tolerance: f64,
    /// What the design asks for: the weights as given, or the largest performance level.
    pub objective: Objective,
}

/// The objective of the μ designs (`[synthesis] objective`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective {
    /// `"fixed"` (default): robust performance with the weights as given (the paper).
    Fixed,
    /// `"max_performance"`: the largest `α` on the comfort weights `w_p1`, `w_p2` for
    /// which the design still reaches a certified peak μ ≤ `mu_target`
    /// ([`crate::synth::alpha`]).
    MaxPerformance(AlphaSpec),
}

/// The bisection over the performance level `α` (`[synthesis] alpha_*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlphaSpec {
    /// Lower end of the initial bracket (`alpha_min`, default [`DEFAULT_ALPHA_MIN`]).
    pub min: f64,
    /// Upper end of the initial bracket (`alpha_max`, default [`DEFAULT_ALPHA_MAX`]).
    pub max: f64,
    /// Stop when `alpha_high / alpha_low ≤ 1 + tolerance` (`alpha_tolerance`, default
    /// [`DEFAULT_ALPHA_TOLERANCE`]).
    pub tolerance: f64,
    /// Most D–K runs of the bisection (`alpha_steps`, default [`DEFAULT_ALPHA_STEPS`]).
    pub steps: usize,
}

/// Default lower end of the α bracket: the weights as given.
pub const DEFAULT_ALPHA_MIN: f64 = 1.0;
/// Default upper end of the α bracket.
pub const DEFAULT_ALPHA_MAX: f64 = 4.0;
/// Default relative width at which the α bisection stops.
pub const DEFAULT_ALPHA_TOLERANCE: f64 = 0.05;
/// Default number of D–K runs of the α bisection.
pub const DEFAULT_ALPHA_STEPS: usize = 7;
/// Default of `[reduction] ride_keep`: one percentage point of the passive car's value.
pub const DEFAULT_RIDE_KEEP: f64 = 0.01;

pub use lqg::{LqgCost, LqgSpec};

/// Reduction settings (the `[reduction]` section), defined with the order search that
/// takes them.
pub use crate::reduce::order_search::ReductionSpec;

/// Bump simulation and sampled-vehicle settings: the `[simulation]` section as read (it
/// needs no conversion), every value checked by [`Spec::from_raw`].
pub type SimulationSpec = schema::RawSimulation;

/// The validated specification of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// Vehicle data (SI).
    pub vehicle: HalfCar,
    /// Parameter ranges.
    pub uncertainty: Uncertainty,
    /// Actuator transfer function (per channel).
    pub actuator: TransferFunction,
    /// Weights.
    pub weights: WeightsSpec,
    /// Flexible body.
    pub flexible: FlexibleBody,
    /// Synthesis settings.
    pub synthesis: SynthesisSpec,
    /// LQG settings.
    pub lqg: LqgSpec,
    /// Reduction settings.
    pub reduction: ReductionSpec,
    /// `[reduction] ride_keep`: the largest loss of a nominal ride metric, in units of
    /// the passive car's value, that a reduced controller may add to the full controller's
    /// when the config names a road ([`crate::app::reduction`]; 0 keeps the full
    /// controller's ride exactly, `inf` turns the test off).
    pub ride_keep: f64,
    /// Simulation settings.
    pub simulation: SimulationSpec,
    /// Frequency grid of the CSV outputs.
    pub output_grid: Grid,
    /// Sample time [s] of the discrete-time (Tustin) controller files; `None`: not written.
    pub sample_time: Option<f64>,
    /// Road and time-run settings of the ride evaluation.
    pub ride: RideSpec,
}

/// Smallest magnitude written in positional notation by [`short_number`].
const SHORT_NUMBER_MIN: f64 = 1e-4;
/// Magnitude from which [`short_number`] writes an exponent.
const SHORT_NUMBER_MAX: f64 = 1e7;

/// `x` for a message: the shortest text that reads back as `x`, positional for
/// `1e-4 <= |x| < 1e7` (and 0), otherwise with an exponent (`1e308`, not 309 digits).
pub fn short_number(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (SHORT_NUMBER_MIN..SHORT_NUMBER_MAX).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The validated `[synthesis] objective` and its α bracket.
fn objective(s: &schema::RawSynthesis) -> Result<Objective, ConfigError> {
    let alpha_keys = [
        ("synthesis.alpha_min", s.alpha_min.is_some()),
        ("synthesis.alpha_max", s.alpha_max.is_some()),
        ("synthesis.alpha_tolerance", s.alpha_tolerance.is_some()),
        ("synthesis.alpha_steps", s.alpha_steps.is_some()),
    ];
    match s.objective.as_deref().unwrap_or("fixed") {
        "fixed" => match alpha_keys.iter().find(|k| k.1) {
            Some((key, _)) => Err(invalid(
                key,
                "applies to objective = \"max_performance\" only",
            )),
            None => Ok(Objective::Fixed),
        },
        "max_performance" => {
            let min = positive(
                "synthesis.alpha_min",
                s.alpha_min.unwrap_or(DEFAULT_ALPHA_MIN),
            )?;
            let max = positive(
                "synthesis.alpha_max",
                s.alpha_max.unwrap_or(DEFAULT_ALPHA_MAX),
            )?;
            if max <= min {
                return Err(invalid(
                    "synthesis.alpha_max",
                    format!("must be > alpha_min = {min}, found {max}"),
                ));
            }
            let tolerance = positive(
                "synthesis.alpha_tolerance",
                s.alpha_tolerance.unwrap_or(DEFAULT_ALPHA_TOLERANCE),
            )?;
            let steps = s.alpha_steps.unwrap_or(DEFAULT_ALPHA_STEPS);
            if !(2..=30).contains(&steps) {
                return Err(invalid(
                    "synthesis.alpha_steps",
                    format!("must be in 2..=30, found {steps}"),
                ));
            }
            Ok(Objective::MaxPerformance(AlphaSpec {
                min,
                max,
                tolerance,
                steps,
            }))
        }
        other => Err(invalid(
            "synthesis.objective",
            format!("expected \"fixed\" or \"max_performance\", found \"{other}\""),
        )),
    }
}

fn positive(path: &str, x: f64) -> Result<f64, ConfigError> {
    if !x.is_finite() {
        return Err(invalid(path, format!("must be a finite number, found {x}")));
    }
    if x <= 0.0 {
        return Err(invalid(
            path,
            format!("must be > 0, found {}", short_number(x)),
        ));
    }
    Ok(x)
}

fn nonnegative(path: &str, x: f64) -> Result<f64, ConfigError> {
    if !x.is_finite() {
        return Err(invalid(path, format!("must be a finite number, found {x}")));
    }
    if x < 0.0 {
        return Err(invalid(
            path,
            format!("must be >= 0, found {}", short_number(x)),
        ));
    }
    Ok(x)
}

/// The error of a [`HalfCar::check`] failure at its TOML path `vehicle.<name>`, with the
/// messages of [`positive`] and [`nonnegative`].
fn vehicle_invalid(e: VehicleError) -> ConfigError {
    let (name, value, bound) = match e {
        VehicleError::NonPositive { name, value } => (name, value, "> 0"),
        VehicleError::Negative { name, value } => (name, value, ">= 0"),
        other => return invalid("vehicle", other.to_string()),
    };
    let path = format!("vehicle.{name}");
    if value.is_finite() {
        invalid(
            &path,
            format!("must be {bound}, found {}", short_number(value)),
        )
    } else {
        invalid(&path, format!("must be a finite number, found {value}"))
    }
}

/// A sample time in seconds: `0` turns the discrete export off (`None`), anything else must
/// be positive and finite.
fn sample_time(path: &str, x: f64) -> Result<Option<f64>, ConfigError> {
    if !x.is_finite() {
        return Err(invalid(
            path,
            format!("must be a finite number of seconds, found {x}"),
        ));
    }
    if x < 0.0 {
        return Err(invalid(
            path,
            format!("must be > 0 seconds (or 0: no discrete-time export), found {x}"),
        ));
    }
    Ok((x > 0.0).then_some(x))
}

fn range_fraction(path: &str, x: f64) -> Result<f64, ConfigError> {
    nonnegative(path, x)?;
    if x >= 1.0 {
        return Err(invalid(
            path,
            format!("a relative range must be < 1 (100 %: the parameter could vanish), found {x}"),
        ));
    }
    Ok(x)
}

fn grid(
    path: &str,
    lo: f64,
    hi: f64,
    count: usize,
    points: std::ops::RangeInclusive<usize>,
) -> Result<Grid, ConfigError> {
    positive(&format!("{path}.omega_min"), lo)?;
    positive(&format!("{path}.omega_max"), hi)?;
    if hi <= lo {
        return Err(invalid(
            &format!("{path}.omega_max"),
            format!("must be > omega_min ({lo}), found {hi}"),
        ));
    }
    if !points.contains(&count) {
        return Err(invalid(
            &format!("{path}.omega_points"),
            format!(
                "must be in {}..={}, found {count}",
                points.start(),
                points.end()
            ),
        ));
    }
    Ok(Grid { lo, hi, count })
}

/// Turns a weight into a stable, proper transfer function.
///
/// # Errors
/// [`ConfigError::Invalid`] naming `path` for an improper, unstable, zero or non-finite
/// weight.
pub fn weight_tf(path: &str, w: &WeightSpec) -> Result<TransferFunction, ConfigError> {
    let tf = match w {
        WeightSpec::Gain(k) => {
            if !k.is_finite() {
                return Err(invalid(path, format!("must be a finite number, found {k}")));
            }
            TransferFunction::constant(*k)
        }
        WeightSpec::NumDen { num, den } => TransferFunction::new(num, den)
            .map_err(|e| invalid(path, lti_message(&e, "num/den")))?,
        WeightSpec::Zpk { gain, zeros, poles } => {
            TransferFunction::from_zpk(zeros, poles, *gain)
                .map_err(|e| invalid(path, lti_message(&e, "gain/zeros/poles")))?
        }
    };
    if tf.num.iter().all(|&c| c == 0.0) {
        return Err(invalid(path, "a weight must not be identically zero"));
    }
    if !tf.is_stable() {
        let poles: Vec<String> = tf
            .poles()
            .iter()
            .filter(|p| p.re >= 0.0)
            .map(|p| format!("{:.4}{:+.4}i", p.re, p.im))
            .collect();
        return Err(invalid(
            path,
            format!(
                "a weight must be stable; found pole(s) {} in the closed right half-plane",
                poles.join(", ")
            ),
        ));
    }
    Ok(tf)
}

fn lti_message(e: &LtiError, form: &str) -> String {
    match e {
        LtiError::Improper { num, den } => format!(
            "a weight must be proper; found numerator degree {num} > denominator degree {den} ({form})"
        ),
        LtiError::ZeroDenominator => format!("denominator is zero ({form})"),
        LtiError::NonFinite(_) => format!("coefficients must be finite numbers ({form})"),
        other => other.to_string(),
    }
}

fn pair(path: &str, w: &schema::PairSpec) -> Result<[TransferFunction; 2], ConfigError> {
    match w {
        schema::PairSpec::One(w) => {
            let tf = weight_tf(path, w)?;
            Ok([tf.clone(), tf])
        }
        schema::PairSpec::Two(v) => {
            if v.len() != 2 {
                return Err(invalid(
                    path,
                    format!(
                        "expected one weight or a list of two (front, rear), found {} items",
                        v.len()
                    ),
                ));
            }
            Ok([
                weight_tf(&format!("{path}[0]"), &v[0])?,
                weight_tf(&format!("{path}[1]"), &v[1])?,
            ])
        }
    }
}

impl Spec {
    /// Validates a raw configuration.
    ///
    /// # Errors
    /// [`ConfigError::Invalid`] with the TOML path of the first offending value.
    pub fn from_raw(raw: &RawConfig) -> Result<Self, ConfigError> {
        if raw.version != SCHEMA_VERSION {
            return Err(invalid(
                "version",
                format!(
                    "this suspmu reads schema version {SCHEMA_VERSION}, found {}",
                    raw.version
                ),
            ));
        }
        let vehicle: HalfCar = raw.vehicle;
        vehicle.check().map_err(vehicle_invalid)?;
        let uncertainty: Uncertainty = raw.uncertainty;
        let names = ["d_ms", "d_ksf", "d_ksr", "d_ktf", "d_ktr"];
        for (name, x) in names.into_iter().zip(uncertainty.as_array()) {
            range_fraction(&format!("uncertainty.{name}"), x)?;
        }
        let actuator = weight_tf(
            "actuator",
            &WeightSpec::NumDen {
                num: raw.actuator.num.clone(),
                den: raw.actuator.den.clone(),
            },
        )?;
        if actuator.order() == 0 {
            return Err(invalid(
                "actuator",
                "the actuator must be dynamic (denominator degree >= 1)",
            ));
        }
        let w = &raw.weights;
        let accel_scale = match w.accel_unit.as_str() {
            "g" => 1.0 / STANDARD_GRAVITY,
            "si" => 1.0,
            other => {
                return Err(invalid(
                    "weights.accel_unit",
                    format!("expected \"g\" or \"si\", found \"{other}\""),
                ))
            }
        };
        let [p3f, p3r] = pair("weights.w_p3", &w.w_p3)?;
        let [p4f, p4r] = pair("weights.w_p4", &w.w_p4)?;
        let [p5f, p5r] = pair("weights.w_p5", &w.w_p5)?;
        let weights = WeightsSpec {
            accel_scale,
            w_r_complex: weight_tf("weights.w_r_complex", &w.w_r_complex)?,
            w_r_mixed: weight_tf("weights.w_r_mixed", &w.w_r_mixed)?,
            w_p: [
                weight_tf("weights.w_p1", &w.w_p1)?,
                weight_tf("weights.w_p2", &w.w_p2)?,
                p3f,
                p3r,
                p4f,
                p4r,
                p5f,
                p5r,
            ],
            w_w: pair("weights.w_w", &w.w_w)?,
            w_n: pair("weights.w_n", &w.w_n)?,
        };
        let f = &raw.flexible;
        // Two axle nodes, one more per positive overhang (vehicle::FlexibleBody), and at
        // least one elastic mode: 3 nodes.
        let fewest = (2 + usize::from(f.front_overhang > 0.0) + usize::from(f.rear_overhang > 0.0))
            .max(MIN_FLEXIBLE_NODES);
        if !(fewest..=MAX_FLEXIBLE_NODES).contains(&f.n_nodes) {
            return Err(invalid(
                "flexible.n_nodes",
                format!(
                    "must be in {fewest}..={MAX_FLEXIBLE_NODES} (two axle nodes plus one per positive overhang, at least {MIN_FLEXIBLE_NODES}), found {}",
                    f.n_nodes
                ),
            ));
        }
        let flexible = FlexibleBody {
            n_nodes: f.n_nodes,
            front_overhang: nonnegative("flexible.front_overhang", f.front_overhang)?,
            rear_overhang: nonnegative("flexible.rear_overhang", f.rear_overhang)?,
            ei: positive("flexible.ei", f.ei)?,
            modal_damping: nonnegative("flexible.modal_damping", f.modal_damping)?,
        };
        if flexible.modal_damping >= 1.0 {
            return Err(invalid(
                "flexible.modal_damping",
                format!(
                    "a damping ratio must be < 1, found {}",
                    flexible.modal_damping
                ),
            ));
        }
        let s = &raw.synthesis;
        if s.designs.is_empty() {
            return Err(invalid(
                "synthesis.designs",
                "name at least one of \"complex\", \"mixed\"",
            ));
        }
        let mut designs = Vec::new();
        for d in &s.designs {
            if designs.contains(d) {
                return Err(invalid(
                    "synthesis.designs",
                    format!("\"{}\" is listed twice", d.name()),
                ));
            }
            designs.push(*d);
        }
        if !(1..=50).contains(&s.max_iterations) {
            return Err(invalid(
                "synthesis.max_iterations",
                format!("must be in 1..=50, found {}", s.max_iterations),
            ));
        }
        if s.max_fit_order > 8 {
            return Err(invalid(
                "synthesis.max_fit_order",
                format!("must be in 0..=8, found {}", s.max_fit_order),
            ));
        }
        let gamma_tolerance = positive("synthesis.gamma_tolerance", s.gamma_tolerance)?;
        if gamma_tolerance >= 0.5 {
            return Err(invalid(
                "synthesis.gamma_tolerance",
                format!("must be < 0.5, found {gamma_tolerance}"),
            ));
        }
        let synthesis = SynthesisSpec {
            designs,
            mu_target: positive("synthesis.mu_target", s.mu_target)?,
            max_iterations: s.max_iterations,
            stall_tolerance: nonnegative("synthesis.stall_tolerance", s.stall_tolerance)?,
            grid: grid(
                "synthesis",
                s.omega_min,
                s.omega_max,
                s.omega_points,
                MIN_SYNTHESIS_OMEGA_POINTS..=MAX_SYNTHESIS_OMEGA_POINTS,
            )?,
            max_fit_order: s.max_fit_order,
            gamma_tolerance,
            objective: objective(s)?,
        };
        let r = &raw.reduction;
        if r.methods.is_empty() {
            return Err(invalid(
                "reduction.methods",
                "name at least one of \"balanced\", \"hankel\"",
            ));
        }
        if r.max_order == 0 {
            return Err(invalid("reduction.max_order", "must be >= 1, found 0"));
        }
        let reduction = ReductionSpec {
            methods: r.methods.clone(),
            max_order: r.max_order,
            order: (r.order > 0).then_some(r.order),
        };
        if r.ride_keep.is_nan() || r.ride_keep < 0.0 {
            return Err(invalid(
                "reduction.ride_keep",
                format!(
                    "must be >= 0 (a fraction of the passive car's value; inf turns the ride test off), found {}",
                    short_number(r.ride_keep)
                ),
            ));
        }
        let ride_keep = r.ride_keep;
        let simulation: SimulationSpec = raw.simulation.clone();
        for (path, x) in [
            ("simulation.bump_height", simulation.bump_height),
            ("simulation.bump_length", simulation.bump_length),
            ("simulation.speed", simulation.speed),
            ("simulation.dt", simulation.dt),
            ("simulation.duration", simulation.duration),
        ] {
            positive(path, x)?;
        }
        if simulation.duration / simulation.dt > MAX_SIMULATION_STEPS {
            return Err(invalid(
                "simulation.dt",
                format!(
                    "duration/dt = {:.3e} steps is more than {MAX_SIMULATION_STEPS:.0e}; use a larger step",
                    simulation.duration / simulation.dt
                ),
            ));
        }
        if simulation.samples > MAX_SAMPLES {
            return Err(invalid(
                "simulation.samples",
                format!("must be in 0..={MAX_SAMPLES}, found {}", simulation.samples),
            ));
        }
        let o = &raw.output;
        let output_grid = grid(
            "output",
            o.omega_min,
            o.omega_max,
            o.omega_points,
            2..=MAX_OUTPUT_OMEGA_POINTS,
        )?;
        let sample_time = sample_time("output.sample_time", o.sample_time)?;
        let ride = ride::ride_spec(&raw.ride)?;
        let lqg = lqg::lqg_spec(&raw.lqg, &ride)?;
        Ok(Spec {
            vehicle,
            uncertainty,
            actuator,
            weights,
            flexible,
            synthesis,
            lqg,
            reduction,
            ride_keep,
            simulation,
            output_grid,
            sample_time,
            ride,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_validates_with_paper_values() {
        let (raw, spec) = load(None, &[]).unwrap();
        assert_eq!(raw.version, 1);
        assert_eq!(spec.vehicle.m_s, 580.0);
        assert_eq!(spec.vehicle.k_tf, 190000.0);
        assert_eq!(spec.uncertainty.d_ktr, 0.25);
        assert_eq!(spec.weights.w_r_complex.num, vec![1.875, 3.75]);
        assert_eq!(spec.weights.w_r_complex.den, vec![1.0, 25.0]);
        assert_eq!(spec.weights.w_p[2].num, vec![0.029, 0.029 * 350.0]);
        assert_eq!(spec.weights.w_p[6].num, vec![4e-3]);
        assert_eq!(spec.weights.w_w[1].num, vec![0.03]);
        assert!((spec.weights.accel_scale - 1.0 / 9.81).abs() < 1e-15);
        assert_eq!(
            spec.synthesis.designs,
            vec![DesignMethod::Complex, DesignMethod::Mixed]
        );
    }

    #[test]
    fn raw_defaults_equal_shipped_file() {
        // An empty-but-versioned config resolves to the same values as the shipped file.
        let mut t = toml::Table::new();
        t.insert("version".into(), toml::Value::Integer(1));
        let from_defaults = Spec::from_raw(&RawConfig::from_table(t, "x").unwrap()).unwrap();
        let (_, shipped) = load(None, &[]).unwrap();
        assert_eq!(from_defaults, shipped);
    }

    #[test]
    fn overrides_set_nested_values_with_toml_syntax() {
        let (_, spec) = load(
            None,
            &[
                "vehicle.m_s=600".into(),
                "weights.w_w=0.02".into(),
                "synthesis.designs=[\"mixed\"]".into(),
                "weights.accel_unit=si".into(),
            ],
        )
        .unwrap();
        assert_eq!(spec.vehicle.m_s, 600.0);
        assert_eq!(spec.weights.w_w[0].num, vec![0.02]);
        assert_eq!(spec.synthesis.designs, vec![DesignMethod::Mixed]);
        assert_eq!(spec.weights.accel_scale, 1.0);
    }

    #[test]
    fn short_numbers_are_positional_in_range_and_exponential_outside() {
        for (x, text) in [
            (580.0, "580"),
            (-580.0, "-580"),
            (0.001, "0.001"),
            (0.0, "0"),
            (1e308, "1e308"),
            (-2.5e-9, "-2.5e-9"),
            (12345678.0, "1.2345678e7"),
        ] {
            assert_eq!(short_number(x), text);
        }
        assert_eq!(
            override_error("vehicle.m_s=-1e308"),
            "vehicle.m_s: must be > 0, found -1e308"
        );
    }

    #[test]
    fn sample_time_zero_is_off_and_positive_is_kept() {
        let (_, spec) = load(None, &[]).unwrap();
        assert_eq!(spec.sample_time, None);
        let (raw, spec) = load(None, &["output.sample_time=0.002".into()]).unwrap();
        assert_eq!(spec.sample_time, Some(0.002));
        assert_eq!(raw.output.sample_time, 0.002);
    }

    /// The message of the error [`load`] gives for the single override `o`.
    fn override_error(o: &str) -> String {
        load(None, &[o.into()]).unwrap_err().to_string()
    }

    #[test]
    fn bad_values_name_their_path() {
        for (o, message) in [
            ("vehicle.m_s=-580", "vehicle.m_s: must be > 0, found -580"),
            ("vehicle.b_sr=-1", "vehicle.b_sr: must be >= 0, found -1"),
            ("vehicle.l_f=nan", "vehicle.l_f: must be a finite number, found NaN"),
            (
                "output.sample_time=-0.001",
                "output.sample_time: must be > 0 seconds (or 0: no discrete-time export), found -0.001",
            ),
        ] {
            assert_eq!(override_error(o), message);
        }
        for (o, start) in [
            (
                "uncertainty.d_ms=1.0",
                "uncertainty.d_ms: a relative range must be < 1",
            ),
            (
                "output.sample_time=inf",
                "output.sample_time: must be a finite number of seconds",
            ),
        ] {
            let e = override_error(o);
            assert!(e.starts_with(start), "{e}");
        }
        for (o, part) in [
            (
                "weights.w_p1={num=[1,2],den=[1]}",
                "weights.w_p1: a weight must be proper",
            ),
            (
                "weights.w_p1={num=[1],den=[1,-2]}",
                "weights.w_p1: a weight must be stable",
            ),
            ("vehicle.mass=1", "unknown field `mass`"),
        ] {
            let e = override_error(o);
            assert!(e.contains(part), "{e}");
        }
        let e = load(None, &["nokey".into()]).unwrap_err();
        assert!(matches!(e, ConfigError::Override { .. }));
    }
}
