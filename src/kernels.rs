//! Standalone kernels: `suspmu hinfsyn`, `suspmu mu` and `suspmu reduce` on the user's own
//! problems, in the JSON formats of DESIGN.md §5.
//!
//! * **hinfsyn** — for a plant `P` (`a, b, c, d, n_meas, n_ctrl`; the last `n_ctrl` inputs
//!   are `u`, the last `n_meas` outputs are `y`) the smallest `γ` with a stabilizing
//!   `K` (`u = K y`) such that `‖F_l(P, K)‖∞ < γ`, by [`crate::synth::hinf::hinfsyn`], with
//!   the controller and its certificates (bracket, Riccati residuals, independently
//!   computed closed-loop norm).
//! * **mu** — for `M ∈ C^{p×q}` (`re`, `im` row-major, `blocks`) the bounds
//!   `lower ≤ μ_Δ(M) ≤ upper` by [`crate::analysis::mu::mu_bounds`], with the D,G
//!   certificate `M* D_r M + j(G M − M* G*) − β² D_c ≤ 0` and the destabilising `Δ`;
//!   or, for a stable system (optionally a plant closed by a controller, `F_l(P, K)`),
//!   the bounds on a log-spaced frequency grid by [`crate::analysis::mu::mu_sweep`].
//! * **reduce** — a reduced model `G_r` of order `r` by balanced truncation or optimal
//!   Hankel-norm approximation ([`crate::reduce`]) with the Hankel singular values, the
//!   a-priori bound and the actual `‖G − G_r‖∞`, computed by the Bruinsma–Steinbuch
//!   method ([`crate::lti::norm::hinf_norm`]) on the error system.
//! * **c2d** — the discrete-time equivalent for a sample time `T` by the bilinear (Tustin)
//!   transform `s = c (z − 1)/(z + 1)`, `c = 2/T` or prewarped ([`crate::lti::tustin`]),
//!   printed in the system format plus `ts` and `method` ([`DiscreteSystemJson`]).
//!
//! Every kernel takes continuous-time systems: a file with a `ts` field (a discrete-time
//! system written by `c2d` or `design --sample-time`) is refused.
//!
//! **Input.** Files are parsed into a JSON tree first, then every field is extracted with
//! its own message naming the file, the field and, for matrices, the row and column
//! (`plant.json: field 'b': row 1: expected 3 columns, found 2`). Unknown top-level fields
//! are ignored (the reference files carry `name` and `reference`). Sizes are capped before
//! anything is allocated: [`MAX_FILE_BYTES`], [`MAX_STATES`] states, [`MAX_SIGNALS`] inputs
//! or outputs, [`MAX_MU_DIM`] rows or columns of a μ matrix, [`MAX_SWEEP_POINTS`] grid
//! points. These caps guard against mistaken or hostile input; they are not a promise of
//! speed (the dense kernels are cubic in the state count).
//!
//! **Output.** Every printed number is finite: reports are built through checks that
//! refuse NaN and ±∞ with [`KernelError::NonFinite`] naming the field, and the serialized
//! tree is scanned once more for `null`s outside the few fields documented as optional.
//! A kernel returns a [`KernelOutput`] (stdout text and at most one file); the CLI writes
//! the file atomically ([`crate::report::atomic_write`]) before printing anything.
//!
//! **Errors.** [`KernelError::is_bad_input`] separates bad input (exit code 2: unreadable
//! or malformed files, inconsistent dimensions, out-of-range options) from kernels that
//! fail on valid input (exit code 3: violated H∞ assumptions, infeasibility, an unstable
//! closed loop in a sweep, an uncertifiable bound).

use crate::analysis::blocks::{Block, BlockStructure};
use crate::analysis::mu::{mu_bounds, mu_sweep, MuError, MuOptions, SweepOptions, UpperStatus};
use crate::lti::norm::{hinf_norm, NormError};
use crate::lti::{CMatrix, DiscreteError, DiscreteStateSpace, LtiError, StateSpace};
use crate::reduce::{self, Method, ReduceError};
use crate::report::{OutputError, SystemJson, SystemJsonError, Table};
use crate::synth::hinf::{hinfsyn, HinfError, HinfOptions, HinfStatus};
use num_complex::Complex64;
use serde::Serialize;
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// Largest input file read, in bytes (256 MiB: a 2000-state plant in JSON is ~100 MB).
pub const MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;
/// Largest number of states of a system.
pub const MAX_STATES: usize = 2000;
/// Largest number of inputs or outputs of a system.
pub const MAX_SIGNALS: usize = 2000;
/// Largest number of rows or columns of a μ matrix.
pub const MAX_MU_DIM: usize = 1000;
/// Largest number of grid points of a μ sweep.
pub const MAX_SWEEP_POINTS: usize = 100_000;
/// Default lowest frequency of a μ sweep (rad/s).
pub const DEFAULT_OMEGA_MIN: f64 = 1e-2;
/// Default highest frequency of a μ sweep (rad/s).
pub const DEFAULT_OMEGA_MAX: f64 = 1e3;
/// Default number of log-spaced points of a μ sweep.
pub const DEFAULT_SWEEP_POINTS: usize = 200;
/// Relative slack of the a-priori reduction bound check `‖G − G_r‖∞ ≤ bound (1 + slack)`.
const BOUND_SLACK: f64 = 1e-6;

/// Fields whose value may legitimately be `null` in a report.
const NULLABLE: [&str; 3] = [
    "closed_loop_peak_omega_rad_s",
    "hinf_error_peak_omega_rad_s",
    "rho_xy",
];

/// Failure of a standalone kernel.
#[derive(Debug, thiserror::Error)]
pub enum KernelError {
    /// Unreadable file, malformed JSON field or out-of-range argument (exit code 2).
    #[error("{0}")]
    Input(String),
    /// A JSON system with inconsistent dimensions (exit code 2).
    #[error(transparent)]
    System(#[from] SystemJsonError),
    /// H∞ synthesis failed (exit code 3, or 2 for malformed plants and options).
    #[error("H-infinity synthesis: {0}")]
    Hinf(#[from] HinfError),
    /// μ computation failed (exit code 3, or 2 for structures that do not fit).
    #[error("mu: {0}")]
    Mu(#[from] MuError),
    /// Model reduction failed (exit code 3, or 2 for an order below the unstable part).
    #[error("reduction: {0}")]
    Reduce(#[from] ReduceError),
    /// The H∞ norm of the reduction error could not be computed (exit code 3).
    #[error("H-infinity norm of the reduction error: {0}")]
    Norm(#[from] NormError),
    /// Closing the loop `F_l(P, K)` failed, e.g. `I − D_K D22` singular (exit code 3).
    #[error("closed loop F_l(P, K): {0}")]
    Lti(#[from] LtiError),
    /// The Tustin transform failed (exit code 2 for a bad sample time or prewarp frequency
    /// and for a pole at the transform constant `2/T`, 3 on overflow).
    #[error("c2d: {0}")]
    Discrete(#[from] DiscreteError),
    /// A result holds NaN or ±∞ and is not printed (exit code 3).
    #[error(
        "refusing to print a non-finite value in '{field}': the computation broke down numerically"
    )]
    NonFinite {
        /// The offending field.
        field: String,
    },
    /// A kernel ended without a trustworthy result (exit code 3).
    #[error("{0}")]
    Failed(String),
    /// Serializing a report failed (exit code 1: a bug).
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl KernelError {
    /// `true` for errors caused by the input (files, fields, arguments): exit code 2.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Input(_) | Self::System(_) => true,
            Self::Hinf(e) => matches!(
                e,
                HinfError::Dimension(_) | HinfError::InvalidOption(_) | HinfError::NonFinite
            ),
            Self::Mu(e) => matches!(
                e,
                MuError::Block(_)
                    | MuError::NonFinite
                    | MuError::InvalidFrequency(_)
                    | MuError::InvalidOptions(_)
            ),
            Self::Reduce(e) => matches!(e, ReduceError::OrderBelowUnstable { .. }),
            Self::Discrete(e) => matches!(
                e,
                DiscreteError::InvalidSampleTime(_)
                    | DiscreteError::InvalidPrewarp { .. }
                    | DiscreteError::Singular { .. }
            ),
            Self::Output(e) => matches!(e, OutputError::Io { .. }),
            _ => false,
        }
    }

    /// `true` for errors that reveal a bug (exit code 1).
    pub fn is_internal(&self) -> bool {
        matches!(self, Self::Output(e) if !matches!(e, OutputError::Io { .. }))
    }
}

/// What a kernel produced: text for stdout and at most one file to write.
#[derive(Debug, Clone, PartialEq)]
pub struct KernelOutput {
    /// Text for stdout (may be empty when the result goes to `file`).
    pub stdout: String,
    /// A file to write atomically: path and contents.
    pub file: Option<(PathBuf, String)>,
    /// One-line human summary for stderr.
    pub summary: String,
}

// ---------------------------------------------------------------------------------------
// Input
// ---------------------------------------------------------------------------------------

/// Reads a UTF-8 text file of at most [`MAX_FILE_BYTES`].
///
/// # Errors
/// [`KernelError::Input`] for a missing file, a directory, an oversized file or non-UTF-8
/// content.
pub fn read_text(path: &Path) -> Result<String, KernelError> {
    let name = path.display();
    let meta = std::fs::metadata(path)
        .map_err(|e| KernelError::Input(format!("cannot read '{name}': {e}")))?;
    if meta.is_dir() {
        return Err(KernelError::Input(format!(
            "cannot read '{name}': it is a directory"
        )));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(KernelError::Input(format!(
            "'{name}' is {} bytes, above the limit of {MAX_FILE_BYTES} bytes",
            meta.len()
        )));
    }
    let bytes = std::fs::read(path)
        .map_err(|e| KernelError::Input(format!("cannot read '{name}': {e}")))?;
    String::from_utf8(bytes)
        .map_err(|_| KernelError::Input(format!("{name}: not UTF-8 text (expected JSON)")))
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn field_err(src: &str, field: &str, msg: impl std::fmt::Display) -> KernelError {
    KernelError::Input(format!("{src}: field '{field}': {msg}"))
}

/// Parses `text` as a JSON object.
fn parse_object(text: &str, src: &str) -> Result<Map<String, Value>, KernelError> {
    let v: Value = serde_json::from_str(text)
        .map_err(|e| KernelError::Input(format!("{src}: invalid JSON: {e}")))?;
    match v {
        Value::Object(map) => Ok(map),
        other => Err(KernelError::Input(format!(
            "{src}: expected a JSON object at the top level, found {}",
            kind_of(&other)
        ))),
    }
}

/// A real matrix as row-major nested arrays, with at most `max_rows × max_cols` entries.
/// Rows may differ in length here; the system check reports that with the expected size.
fn rows_of(
    v: &Value,
    src: &str,
    field: &str,
    max_rows: usize,
    max_cols: usize,
) -> Result<Vec<Vec<f64>>, KernelError> {
    let rows = v.as_array().ok_or_else(|| {
        field_err(
            src,
            field,
            format!("expected an array of rows, found {}", kind_of(v)),
        )
    })?;
    if rows.len() > max_rows {
        return Err(field_err(
            src,
            field,
            format!("{} rows exceed the limit of {max_rows}", rows.len()),
        ));
    }
    let mut out = Vec::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        let items = row.as_array().ok_or_else(|| {
            field_err(
                src,
                field,
                format!(
                    "row {i}: expected an array of numbers, found {}",
                    kind_of(row)
                ),
            )
        })?;
        if items.len() > max_cols {
            return Err(field_err(
                src,
                field,
                format!(
                    "row {i}: {} columns exceed the limit of {max_cols}",
                    items.len()
                ),
            ));
        }
        let mut r = Vec::with_capacity(items.len());
        for (j, x) in items.iter().enumerate() {
            match x.as_f64() {
                Some(f) if f.is_finite() => r.push(f),
                _ => {
                    return Err(field_err(
                        src,
                        field,
                        format!(
                            "row {i}, column {j}: expected a number, found {}",
                            kind_of(x)
                        ),
                    ))
                }
            }
        }
        out.push(r);
    }
    Ok(out)
}

fn required<'a>(
    map: &'a Map<String, Value>,
    src: &str,
    field: &str,
) -> Result<&'a Value, KernelError> {
    map.get(field)
        .ok_or_else(|| field_err(src, field, "missing"))
}

fn typed<T: serde::de::DeserializeOwned>(
    map: &Map<String, Value>,
    src: &str,
    field: &str,
) -> Result<Option<T>, KernelError> {
    match map.get(field) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => serde_json::from_value(v.clone())
            .map(Some)
            .map_err(|e| field_err(src, field, e)),
    }
}

/// Parses a block structure (DESIGN.md §5) from a JSON array.
fn blocks_of(v: &Value, src: &str, field: &str) -> Result<BlockStructure, KernelError> {
    let items = v.as_array().ok_or_else(|| {
        field_err(
            src,
            field,
            format!("expected an array of blocks, found {}", kind_of(v)),
        )
    })?;
    if items.len() > MAX_MU_DIM {
        return Err(field_err(
            src,
            field,
            format!("{} blocks exceed the limit of {MAX_MU_DIM}", items.len()),
        ));
    }
    let mut blocks = Vec::with_capacity(items.len());
    for (i, b) in items.iter().enumerate() {
        let block: Block = serde_json::from_value(b.clone())
            .map_err(|e| field_err(src, field, format!("block {i}: {e}")))?;
        blocks.push(block);
    }
    BlockStructure::new(blocks).map_err(|e| field_err(src, field, e))
}

/// A system read from the JSON system format, with its raw fields.
#[derive(Debug, Clone)]
pub struct SystemFile {
    /// The raw fields (for `n_meas`, `n_ctrl`, `blocks`).
    pub json: SystemJson,
    /// The validated system.
    pub sys: StateSpace,
}

/// Parses the JSON system format (DESIGN.md §5) with field-named messages and the size
/// caps of the module documentation.
///
/// # Errors
/// [`KernelError::Input`] for malformed fields or sizes over the caps,
/// [`KernelError::System`] for inconsistent dimensions.
pub fn parse_system(text: &str, src: &str) -> Result<SystemFile, KernelError> {
    let map = parse_object(text, src)?;
    if let Some(ts) = map.get("ts") {
        return Err(field_err(
            src,
            "ts",
            format!("this is a discrete-time system (sample time {ts}); the kernels take continuous-time systems"),
        ));
    }
    let a = rows_of(required(&map, src, "a")?, src, "a", MAX_STATES, MAX_STATES)?;
    let b = rows_of(required(&map, src, "b")?, src, "b", MAX_STATES, MAX_SIGNALS)?;
    let c = rows_of(required(&map, src, "c")?, src, "c", MAX_SIGNALS, MAX_STATES)?;
    let d = rows_of(
        required(&map, src, "d")?,
        src,
        "d",
        MAX_SIGNALS,
        MAX_SIGNALS,
    )?;
    let blocks = match map.get("blocks") {
        None | Some(Value::Null) => None,
        Some(v) => Some(blocks_of(v, src, "blocks")?),
    };
    let json = SystemJson {
        a,
        b,
        c,
        d,
        order: typed(&map, src, "order")?,
        input_names: typed(&map, src, "input_names")?,
        output_names: typed(&map, src, "output_names")?,
        n_meas: typed(&map, src, "n_meas")?,
        n_ctrl: typed(&map, src, "n_ctrl")?,
        blocks,
    };
    let sys = json.to_system(src)?;
    Ok(SystemFile { json, sys })
}

/// Reads and parses a system file; see [`parse_system`].
///
/// # Errors
/// As [`read_text`] and [`parse_system`].
pub fn read_system(path: &Path) -> Result<SystemFile, KernelError> {
    parse_system(&read_text(path)?, &path.display().to_string())
}

/// A complex matrix with a block structure, as read by [`parse_mu_matrix`].
#[derive(Debug, Clone)]
pub struct MuMatrix {
    /// `M = re + j im`.
    pub m: CMatrix,
    /// The structure (`None` if the file has no `blocks`).
    pub blocks: Option<BlockStructure>,
}

/// Parses `{"re": [[..]], "im": [[..]], "blocks": [..]}`; `im` may be omitted for a real
/// matrix, `blocks` when given separately.
///
/// # Errors
/// [`KernelError::Input`] naming the field for empty, ragged, oversized or non-numeric
/// matrices, a shape mismatch between `re` and `im`, or an invalid structure.
pub fn parse_mu_matrix(text: &str, src: &str) -> Result<MuMatrix, KernelError> {
    let map = parse_object(text, src)?;
    let re = rows_of(
        required(&map, src, "re")?,
        src,
        "re",
        MAX_MU_DIM,
        MAX_MU_DIM,
    )?;
    let p = re.len();
    let q = re.first().map_or(0, Vec::len);
    if p == 0 || q == 0 {
        return Err(field_err(src, "re", "empty matrix"));
    }
    let check_shape = |field: &str, rows: &[Vec<f64>]| -> Result<(), KernelError> {
        if rows.len() != p {
            return Err(field_err(
                src,
                field,
                format!("expected {p} rows, found {}", rows.len()),
            ));
        }
        for (i, r) in rows.iter().enumerate() {
            if r.len() != q {
                return Err(field_err(
                    src,
                    field,
                    format!("row {i}: expected {q} columns, found {}", r.len()),
                ));
            }
        }
        Ok(())
    };
    check_shape("re", &re)?;
    let im = match map.get("im") {
        None | Some(Value::Null) => vec![vec![0.0; q]; p],
        Some(v) => rows_of(v, src, "im", MAX_MU_DIM, MAX_MU_DIM)?,
    };
    check_shape("im", &im)?;
    let blocks = match map.get("blocks") {
        None | Some(Value::Null) => None,
        Some(v) => Some(blocks_of(v, src, "blocks")?),
    };
    let m = CMatrix::from_fn(p, q, |i, j| Complex64::new(re[i][j], im[i][j]));
    Ok(MuMatrix { m, blocks })
}

/// A block structure given on the command line: JSON text (an array of blocks, or an
/// object with a `blocks` field) or the path of a file holding such JSON.
///
/// # Errors
/// [`KernelError::Input`] for unreadable files, malformed JSON or an invalid structure.
pub fn parse_blocks_arg(arg: &str) -> Result<BlockStructure, KernelError> {
    let trimmed = arg.trim_start();
    let (text, src) = if trimmed.starts_with('[') || trimmed.starts_with('{') {
        (arg.to_string(), "--blocks".to_string())
    } else {
        let path = Path::new(arg);
        (read_text(path)?, path.display().to_string())
    };
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| KernelError::Input(format!("{src}: invalid JSON: {e}")))?;
    match &v {
        Value::Object(map) => blocks_of(required(map, &src, "blocks")?, &src, "blocks"),
        other => blocks_of(other, &src, "blocks"),
    }
}

// ---------------------------------------------------------------------------------------
// Finite output
// ---------------------------------------------------------------------------------------

fn fin(field: &str, x: f64) -> Result<f64, KernelError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(KernelError::NonFinite {
            field: field.to_string(),
        })
    }
}

fn fin_vec(field: &str, v: &[f64]) -> Result<Vec<f64>, KernelError> {
    v.iter().map(|&x| fin(field, x)).collect()
}

/// A finite [`SystemJson`] of `sys`.
fn system_json(field: &str, sys: &StateSpace) -> Result<SystemJson, KernelError> {
    for (name, m) in [("a", &sys.a), ("b", &sys.b), ("c", &sys.c), ("d", &sys.d)] {
        if m.iter().any(|x| !x.is_finite()) {
            return Err(KernelError::NonFinite {
                field: format!("{field}.{name}"),
            });
        }
    }
    Ok(SystemJson::from_system(sys))
}

/// A complex matrix as row-major `re` and `im` arrays.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComplexJson {
    /// Real parts, row-major.
    pub re: Vec<Vec<f64>>,
    /// Imaginary parts, row-major.
    pub im: Vec<Vec<f64>>,
}

fn complex_json(field: &str, m: &CMatrix) -> Result<ComplexJson, KernelError> {
    if m.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err(KernelError::NonFinite {
            field: field.to_string(),
        });
    }
    let rows = |f: fn(&Complex64) -> f64| {
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| f(&m[(i, j)])).collect())
            .collect()
    };
    Ok(ComplexJson {
        re: rows(|z| z.re),
        im: rows(|z| z.im),
    })
}

/// Finds a `null` outside the [`NULLABLE`] fields (serde_json writes NaN/±∞ as `null`).
fn find_null(v: &Value, path: &str) -> Option<String> {
    match v {
        Value::Null => Some(path.to_string()),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(i, x)| find_null(x, &format!("{path}[{i}]"))),
        Value::Object(map) => map.iter().find_map(|(k, x)| {
            if x.is_null() && NULLABLE.contains(&k.as_str()) {
                return None;
            }
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            find_null(x, &p)
        }),
        _ => None,
    }
}

/// Pretty JSON of a report, with a trailing newline, refusing non-finite numbers.
///
/// # Errors
/// [`KernelError::NonFinite`] naming the first offending field; [`KernelError::Output`] if
/// serialization fails.
pub fn to_json<T: Serialize>(value: &T, file: &str) -> Result<String, KernelError> {
    let ser = |e: serde_json::Error| OutputError::Serialize {
        file: file.to_string(),
        message: e.to_string(),
    };
    let v = serde_json::to_value(value).map_err(ser)?;
    if let Some(field) = find_null(&v, "") {
        return Err(KernelError::NonFinite { field });
    }
    // Printed from the struct itself, so fields keep their documented order.
    let mut text = serde_json::to_string_pretty(value).map_err(ser)?;
    text.push('\n');
    Ok(text)
}

// ---------------------------------------------------------------------------------------
// hinfsyn
// ---------------------------------------------------------------------------------------

/// One γ test of the iteration, as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GammaTestJson {
    /// The γ tested.
    pub gamma: f64,
    /// Whether the Riccati test accepted it.
    pub feasible: bool,
    /// `ρ(X Y)` when both Riccati solutions exist, else `null`.
    pub rho_xy: Option<f64>,
}

/// Result of `suspmu hinfsyn`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HinfsynReport {
    /// Smallest γ found feasible (`γ_high`).
    pub gamma: f64,
    /// Largest γ known infeasible (`γ_low`).
    pub gamma_low: f64,
    /// γ at which the controller was built (slightly above `gamma`).
    pub gamma_controller: f64,
    /// `‖F_l(P, K)‖∞`, computed independently of the synthesis (≤ `gamma_controller`).
    pub closed_loop_hinf_norm: f64,
    /// Frequency of the closed-loop peak (rad/s); `null` when attained as `ω → ∞`.
    pub closed_loop_peak_omega_rad_s: Option<f64>,
    /// Largest real part of the closed-loop poles (negative).
    pub closed_loop_spectral_abscissa: f64,
    /// Relative residual of the X Riccati equation at `gamma_controller`.
    pub x_riccati_residual: f64,
    /// Relative residual of the Y Riccati equation at `gamma_controller`.
    pub y_riccati_residual: f64,
    /// `ρ(X Y) / γ²` at `gamma_controller` (below 1).
    pub coupling: f64,
    /// `converged` or `max_iterations`.
    pub status: &'static str,
    /// Number of γ tests.
    pub iterations: usize,
    /// The γ tests in order.
    pub gamma_tests: Vec<GammaTestJson>,
    /// The controller `K` (inputs `y`, outputs `u`, `u = K y`) in the system format.
    pub controller: SystemJson,
}

/// H∞ synthesis on a plant; see [`crate::synth::hinf::hinfsyn`].
///
/// # Errors
/// [`KernelError::Hinf`] (assumptions, infeasibility, verification; bad `tol`),
/// [`KernelError::NonFinite`].
pub fn hinfsyn_report(
    plant: &StateSpace,
    n_meas: usize,
    n_ctrl: usize,
    tol: Option<f64>,
) -> Result<HinfsynReport, KernelError> {
    let mut opts = HinfOptions::default();
    if let Some(t) = tol {
        opts.tol = t;
    }
    let sol = hinfsyn(plant, n_meas, n_ctrl, &opts)?;
    let gamma_tests = sol
        .history
        .iter()
        .map(|t| {
            Ok(GammaTestJson {
                gamma: fin("gamma_tests.gamma", t.gamma)?,
                feasible: t.rejection.is_none(),
                rho_xy: t.rho_xy.filter(|r| r.is_finite()),
            })
        })
        .collect::<Result<Vec<_>, KernelError>>()?;
    Ok(HinfsynReport {
        gamma: fin("gamma", sol.gamma)?,
        gamma_low: fin("gamma_low", sol.gamma_low)?,
        gamma_controller: fin("gamma_controller", sol.gamma_controller)?,
        closed_loop_hinf_norm: fin("closed_loop_hinf_norm", sol.closed_loop_norm)?,
        closed_loop_peak_omega_rad_s: Some(sol.closed_loop_peak_omega).filter(|w| w.is_finite()),
        closed_loop_spectral_abscissa: fin(
            "closed_loop_spectral_abscissa",
            sol.closed_loop_abscissa,
        )?,
        x_riccati_residual: fin("x_riccati_residual", sol.x_residual)?,
        y_riccati_residual: fin("y_riccati_residual", sol.y_residual)?,
        coupling: fin("coupling", sol.coupling)?,
        status: match sol.status {
            HinfStatus::Converged => "converged",
            HinfStatus::MaxIterations => "max_iterations",
            HinfStatus::FixedGamma => "fixed_gamma",
        },
        iterations: sol.iterations,
        gamma_tests,
        controller: system_json("controller", &sol.controller)?,
    })
}

/// `suspmu hinfsyn PLANT.json [--tol T] [--out FILE]`: the report on stdout, the
/// controller in the system format to `out`.
///
/// # Errors
/// As [`read_system`] (plus a missing or inconsistent `n_meas`/`n_ctrl`) and
/// [`hinfsyn_report`].
pub fn hinfsyn_command(
    plant_path: &Path,
    tol: Option<f64>,
    out: Option<&Path>,
) -> Result<KernelOutput, KernelError> {
    if let Some(t) = tol {
        HinfOptions {
            tol: t,
            ..HinfOptions::default()
        }
        .validate()
        .map_err(|e| KernelError::Input(format!("--tol {t}: {e}")))?;
    }
    check_out(out)?;
    let src = plant_path.display().to_string();
    let file = read_system(plant_path)?;
    let (n_meas, n_ctrl) = file.json.plant_partition(&file.sys, &src)?;
    if file.sys.nstates() == 0 {
        // `synth::hinf` assumes at least one state (its LU solves panic on 0×0 blocks).
        return Err(field_err(
            &src,
            "a",
            "the plant has no states; hinfsyn needs a dynamic plant (for a static plant the optimum is a Parrott matrix-dilation problem, which this command does not solve)",
        ));
    }
    let report = hinfsyn_report(&file.sys, n_meas, n_ctrl, tol)?;
    let summary = format!(
        "hinfsyn: gamma = {:.6e} (bracket [{:.6e}, {:.6e}], {} tests), controller order {}, closed-loop norm {:.6e}",
        report.gamma,
        report.gamma_low,
        report.gamma,
        report.iterations,
        report.controller.a.len(),
        report.closed_loop_hinf_norm
    );
    let file = match out {
        Some(p) => Some((
            p.to_path_buf(),
            to_json(&report.controller, &p.display().to_string())?,
        )),
        None => None,
    };
    Ok(KernelOutput {
        stdout: to_json(&report, "stdout")?,
        file,
        summary,
    })
}

/// Refuses an output path whose folder does not exist or that is a folder, before any
/// computation.
fn check_out(out: Option<&Path>) -> Result<(), KernelError> {
    let Some(p) = out else { return Ok(()) };
    if p.is_dir() {
        return Err(KernelError::Input(format!(
            "--out '{}' is a directory; give a file name",
            p.display()
        )));
    }
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(KernelError::Input(format!(
            "--out '{}': folder '{}' does not exist",
            p.display(),
            dir.display()
        )));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// mu
// ---------------------------------------------------------------------------------------

/// The D-scalings of the certificate: `D_r` on the rows and `D_c` on the columns of `M`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DScalingsJson {
    /// `D_r` (`p×p`).
    pub d_rows: ComplexJson,
    /// `D_c` (`q×q`).
    pub d_cols: ComplexJson,
}

/// Result of `suspmu mu MATRIX.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MuReport {
    /// Certified upper bound `β`.
    pub upper: f64,
    /// Checked lower bound (`0` if no destabilising perturbation passed the check).
    pub lower: f64,
    /// `certified`, `d_only_fallback` or `sigma_max_fallback` (which bound passed the
    /// certificate check; every reported `upper` is certified).
    pub status: &'static str,
    /// `true`: `upper` is proven by `d`, `g` (the LMI check passed).
    pub certified: bool,
    /// `σ̄(M)`, the trivial upper bound.
    pub sigma_max: f64,
    /// Largest eigenvalue of `M* D_r M + j(G M − M* G*) − β² D_c` (≤ `certificate_tol`).
    pub certificate_max_eig: f64,
    /// Tolerance of the certificate check.
    pub certificate_tol: f64,
    /// The D-scalings.
    pub d: DScalingsJson,
    /// `G` (`q×p`; Hermitian blocks on the real blocks, zero elsewhere).
    pub g: ComplexJson,
    /// One scalar D per block (normalised, last block 1).
    pub block_d: Vec<f64>,
    /// One scalar G per block.
    pub block_g: Vec<f64>,
    /// `Δ` in the structure (`q×p`) with `σ̄(Δ) = 1/lower` and `det(I − M Δ) ≈ 0`.
    pub delta: ComplexJson,
    /// `true` if `delta` passed the singularity check.
    pub lower_checked: bool,
    /// `σ_min(I − M Δ)`.
    pub lower_residual: f64,
    /// Real parameters of the real blocks scaled to `[−1, 1]` (worst-case values).
    pub real_params: Vec<f64>,
}

/// μ bounds of one matrix; see [`crate::analysis::mu::mu_bounds`].
///
/// # Errors
/// [`KernelError::Mu`] (structure mismatch, eigenvalue failures),
/// [`KernelError::Failed`] if no upper bound could be certified,
/// [`KernelError::NonFinite`].
pub fn mu_report(m: &CMatrix, blocks: &BlockStructure) -> Result<MuReport, KernelError> {
    let b = mu_bounds(m, blocks, &MuOptions::default())?;
    let status = match b.upper.status {
        UpperStatus::Certified => "certified",
            UpperStatus::CertifiedGammaForm => "certified_gamma_form",
        UpperStatus::DOnlyFallback => "d_only_fallback",
        UpperStatus::SigmaMaxFallback => "sigma_max_fallback",
        UpperStatus::NotCertified => {
            return Err(KernelError::Failed(format!(
                "mu: no upper bound passed its certificate check (sigma_max(M) = {:.6e}); the matrix entries may be too badly scaled",
                b.upper.sigma_max
            )))
        }
    };
    let cert = &b.upper.certificate;
    Ok(MuReport {
        upper: fin("upper", b.upper.value)?,
        lower: fin("lower", b.lower.value)?,
        status,
        certified: b.upper.certified,
        sigma_max: fin("sigma_max", b.upper.sigma_max)?,
        certificate_max_eig: fin("certificate_max_eig", b.upper.check.max_eig)?,
        certificate_tol: fin("certificate_tol", b.upper.check.tol)?,
        d: DScalingsJson {
            d_rows: complex_json("d.d_rows", &cert.d_rows)?,
            d_cols: complex_json("d.d_cols", &cert.d_cols)?,
        },
        g: complex_json("g", &cert.g)?,
        block_d: fin_vec("block_d", &b.upper.block_d)?,
        block_g: fin_vec("block_g", &b.upper.block_g)?,
        delta: complex_json("delta", &b.lower.delta)?,
        lower_checked: b.lower.checked,
        lower_residual: fin("lower_residual", b.lower.residual)?,
        real_params: fin_vec("real_params", &b.lower.real_params)?,
    })
}

/// `suspmu mu MATRIX.json [--blocks B] [--out FILE]`: the report on stdout, or in `out`.
///
/// # Errors
/// As [`parse_mu_matrix`], [`parse_blocks_arg`] and [`mu_report`]; [`KernelError::Input`]
/// if no structure is given or it does not fit the matrix.
pub fn mu_matrix_command(
    matrix_path: &Path,
    blocks_arg: Option<&str>,
    out: Option<&Path>,
) -> Result<KernelOutput, KernelError> {
    check_out(out)?;
    let src = matrix_path.display().to_string();
    let mm = parse_mu_matrix(&read_text(matrix_path)?, &src)?;
    let blocks = match blocks_arg {
        Some(a) => parse_blocks_arg(a)?,
        None => mm
            .blocks
            .ok_or_else(|| field_err(&src, "blocks", "missing (or give --blocks)"))?,
    };
    blocks
        .check_matrix(mm.m.nrows(), mm.m.ncols())
        .map_err(|e| field_err(&src, "blocks", e))?;
    let report = mu_report(&mm.m, &blocks)?;
    let summary = format!(
        "mu: {:.9} <= mu <= {:.9} ({}), sigma_max {:.6}",
        report.lower, report.upper, report.status, report.sigma_max
    );
    let text = to_json(&report, "stdout")?;
    Ok(match out {
        Some(p) => KernelOutput {
            stdout: String::new(),
            file: Some((p.to_path_buf(), text)),
            summary,
        },
        None => KernelOutput {
            stdout: text,
            file: None,
            summary,
        },
    })
}

/// A log-spaced frequency grid for a μ sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepGrid {
    /// Lowest frequency (rad/s), positive.
    pub omega_min: f64,
    /// Highest frequency (rad/s), above `omega_min`.
    pub omega_max: f64,
    /// Number of points, `2..=MAX_SWEEP_POINTS`.
    pub points: usize,
}

impl Default for SweepGrid {
    fn default() -> Self {
        Self {
            omega_min: DEFAULT_OMEGA_MIN,
            omega_max: DEFAULT_OMEGA_MAX,
            points: DEFAULT_SWEEP_POINTS,
        }
    }
}

impl SweepGrid {
    /// The grid frequencies.
    ///
    /// # Errors
    /// [`KernelError::Input`] naming the offending option.
    pub fn omegas(&self) -> Result<Vec<f64>, KernelError> {
        if !(self.omega_min.is_finite() && self.omega_min > 0.0) {
            return Err(KernelError::Input(format!(
                "--omega-min must be positive and finite, found {}",
                self.omega_min
            )));
        }
        if !(self.omega_max.is_finite() && self.omega_max > self.omega_min) {
            return Err(KernelError::Input(format!(
                "--omega-max must be finite and above --omega-min = {}, found {}",
                self.omega_min, self.omega_max
            )));
        }
        if !(2..=MAX_SWEEP_POINTS).contains(&self.points) {
            return Err(KernelError::Input(format!(
                "--points must lie in 2..={MAX_SWEEP_POINTS}, found {}",
                self.points
            )));
        }
        Ok(crate::lti::logspace(
            self.omega_min,
            self.omega_max,
            self.points,
        ))
    }
}

/// The system to sweep: `sys` itself, or `F_l(P, K)` when a controller is given (then
/// `sys` must be a plant with `n_meas`, `n_ctrl` matching the controller's size).
///
/// # Errors
/// [`KernelError::Input`] for a plant without controller, a controller of the wrong
/// size or a system without `n_meas`/`n_ctrl`; [`KernelError::Lti`] if the loop is
/// ill-posed.
pub fn sweep_system(
    sys: &SystemFile,
    sys_src: &str,
    controller: Option<(&StateSpace, &str)>,
) -> Result<StateSpace, KernelError> {
    let is_plant = sys.json.n_meas.is_some() || sys.json.n_ctrl.is_some();
    match controller {
        None if is_plant => Err(KernelError::Input(format!(
            "{sys_src} is a plant (it has n_meas/n_ctrl): give --controller K.json to sweep the closed loop F_l(P, K)"
        ))),
        None => Ok(sys.sys.clone()),
        Some((k, k_src)) => {
            let (n_meas, n_ctrl) = sys.json.plant_partition(&sys.sys, sys_src)?;
            if k.ninputs() != n_meas || k.noutputs() != n_ctrl {
                return Err(KernelError::Input(format!(
                    "{k_src}: the controller has {} inputs and {} outputs, but the plant {sys_src} needs {n_meas} inputs (n_meas) and {n_ctrl} outputs (n_ctrl), u = K y",
                    k.ninputs(),
                    k.noutputs()
                )));
            }
            Ok(sys.sys.lft_lower(k)?)
        }
    }
}

/// Block structure of a sweep: `--blocks` if given, else the system file's `blocks`,
/// checked against the swept system's outputs × inputs.
fn sweep_blocks(
    blocks_arg: Option<&str>,
    file: &SystemFile,
    src: &str,
    sys: &StateSpace,
) -> Result<BlockStructure, KernelError> {
    let (blocks, from) = match blocks_arg {
        Some(a) => (parse_blocks_arg(a)?, "--blocks".to_string()),
        None => (
            file.json.blocks.clone().ok_or_else(|| {
                KernelError::Input(format!(
                    "no block structure: give --blocks or a 'blocks' field in {src}"
                ))
            })?,
            format!("{src}: field 'blocks'"),
        ),
    };
    blocks
        .check_matrix(sys.noutputs(), sys.ninputs())
        .map_err(|e| {
            KernelError::Input(format!(
                "{from}: {e} (the swept system has {} outputs and {} inputs)",
                sys.noutputs(),
                sys.ninputs()
            ))
        })?;
    Ok(blocks)
}

/// μ bounds of a stable system on a grid (refined at the peak and at sharp features), as
/// the CSV table `omega_rad_s,mu_upper,mu_lower`; see [`crate::analysis::mu::mu_sweep`].
///
/// # Errors
/// [`KernelError::Input`] for a bad grid, [`KernelError::Mu`] (e.g. an unstable system),
/// [`KernelError::Failed`] if an upper bound could not be certified.
pub fn mu_sweep_table(
    sys: &StateSpace,
    blocks: &BlockStructure,
    grid: &SweepGrid,
) -> Result<(Table, f64, f64), KernelError> {
    let omegas = grid.omegas()?;
    let sw = mu_sweep(sys, blocks, &omegas, &SweepOptions::default())?;
    if let Some(k) = sw.certified.iter().position(|c| !c) {
        return Err(KernelError::Failed(format!(
            "mu sweep: the upper bound at omega = {:.6e} rad/s could not be certified",
            sw.omega[k]
        )));
    }
    let mut table = Table::new(&["omega_rad_s", "mu_upper", "mu_lower"]);
    for k in 0..sw.omega.len() {
        table.rows.push(vec![sw.omega[k], sw.upper[k], sw.lower[k]]);
    }
    let (w, peak) = sw.peak_upper();
    Ok((table, w, peak))
}

/// `suspmu mu --system SYS.json [--controller K.json] [--blocks B] [grid] [--out FILE]`:
/// the CSV on stdout, or in `out`.
///
/// # Errors
/// As [`read_system`], [`sweep_system`], [`parse_blocks_arg`] and [`mu_sweep_table`].
pub fn mu_sweep_command(
    system_path: &Path,
    controller_path: Option<&Path>,
    blocks_arg: Option<&str>,
    grid: &SweepGrid,
    out: Option<&Path>,
) -> Result<KernelOutput, KernelError> {
    check_out(out)?;
    grid.omegas()?;
    let src = system_path.display().to_string();
    let file = read_system(system_path)?;
    let controller = match controller_path {
        Some(p) => Some((read_system(p)?.sys, p.display().to_string())),
        None => None,
    };
    let sys = sweep_system(
        &file,
        &src,
        controller.as_ref().map(|(k, s)| (k, s.as_str())),
    )?;
    let blocks = sweep_blocks(blocks_arg, &file, &src, &sys)?;
    let (table, w, peak) = mu_sweep_table(&sys, &blocks, grid)?;
    let text = table.to_csv("stdout").map_err(|e| match e {
        OutputError::NonFinite { column, .. } => KernelError::NonFinite { field: column },
        other => KernelError::Output(other),
    })?;
    let summary = format!(
        "mu sweep: {} points, peak upper bound {peak:.6} at {w:.6e} rad/s",
        table.rows.len()
    );
    Ok(match out {
        Some(p) => KernelOutput {
            stdout: String::new(),
            file: Some((p.to_path_buf(), text)),
            summary,
        },
        None => KernelOutput {
            stdout: text,
            file: None,
            summary,
        },
    })
}

// ---------------------------------------------------------------------------------------
// reduce
// ---------------------------------------------------------------------------------------

/// Result of `suspmu reduce`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReduceReport {
    /// `balanced` or `hankel`.
    pub method: Method,
    /// The order asked for.
    pub requested_order: usize,
    /// The actual order of `reduced` (lower when fewer Hankel singular values are
    /// numerically non-zero, or, Hankel-norm method, when `σ_r = σ_{r+1}`).
    pub order: usize,
    /// Antistable states kept exactly (not reduced).
    pub n_unstable: usize,
    /// Hankel singular values of the stable part, descending.
    pub hankel_singular_values: Vec<f64>,
    /// A-priori bound on `‖G − G_r‖∞`: `2 Σ_{i>r} σ_i` (balanced) or `Σ_{i>r} σ_i`
    /// (Hankel-norm).
    pub error_bound: f64,
    /// Lower bound `σ_{r+1} ≤ ‖G − G_r‖∞`.
    pub error_lower_bound: f64,
    /// `‖G − G_r‖∞`, attained at `hinf_error_peak_omega_rad_s` (within a relative 2e-9).
    pub hinf_error: f64,
    /// Certified upper bound on `‖G − G_r‖∞` (Bruinsma–Steinbuch).
    pub hinf_error_upper: f64,
    /// Frequency of the error peak (rad/s); `null` when attained as `ω → ∞`.
    pub hinf_error_peak_omega_rad_s: Option<f64>,
    /// `hinf_error ≤ error_bound` (to a relative 1e-6), the theory's guarantee.
    pub bound_holds: bool,
    /// The reduced system in the system format.
    pub reduced: SystemJson,
}

/// `‖G − G_r‖∞` where `G` and `G_r` share their antistable part exactly: the norm of the
/// difference of their stable parts.
fn reduction_error(
    g: &StateSpace,
    gr: &StateSpace,
    n_unstable: usize,
) -> Result<crate::lti::norm::HinfNorm, KernelError> {
    let e = if n_unstable == 0 {
        reduce::difference(g, gr)?
    } else {
        let margin = reduce::DEFAULT_STABILITY_MARGIN;
        let gs = reduce::stable_antistable_split(g, margin)?.stable;
        let grs = reduce::stable_antistable_split(gr, margin)?.stable;
        reduce::difference(&gs, &grs)?
    };
    Ok(hinf_norm(&e)?)
}

/// Reduces `sys` to order `order`; see [`crate::reduce::reduce`].
///
/// # Errors
/// [`KernelError::Reduce`] (an order below the antistable part, kernel failures),
/// [`KernelError::Norm`], [`KernelError::NonFinite`].
pub fn reduce_report(
    sys: &StateSpace,
    order: usize,
    method: Method,
) -> Result<ReduceReport, KernelError> {
    let red = reduce::reduce(sys, order, method)?;
    let (value, upper, peak) = if red.sys.nstates() == sys.nstates() {
        (0.0, 0.0, None)
    } else {
        let e = reduction_error(sys, &red.sys, red.n_unstable)?;
        (
            e.value,
            e.upper,
            Some(e.peak_omega).filter(|w| w.is_finite()),
        )
    };
    let error_bound = fin("error_bound", red.error_bound)?;
    let hinf_error = fin("hinf_error", value)?;
    Ok(ReduceReport {
        method,
        requested_order: order,
        order: red.order,
        n_unstable: red.n_unstable,
        hankel_singular_values: fin_vec("hankel_singular_values", &red.hsv)?,
        error_bound,
        error_lower_bound: fin("error_lower_bound", red.lower_bound)?,
        hinf_error,
        hinf_error_upper: fin("hinf_error_upper", upper)?,
        hinf_error_peak_omega_rad_s: peak,
        bound_holds: hinf_error <= error_bound * (1.0 + BOUND_SLACK) + f64::EPSILON,
        reduced: system_json("reduced", &red.sys)?,
    })
}

/// `suspmu reduce SYS.json --order R [--method M] [--out FILE]`: the report on stdout, the
/// reduced system in the system format to `out`.
///
/// # Errors
/// As [`read_system`] and [`reduce_report`].
pub fn reduce_command(
    sys_path: &Path,
    order: usize,
    method: Method,
    out: Option<&Path>,
) -> Result<KernelOutput, KernelError> {
    check_out(out)?;
    let file = read_system(sys_path)?;
    let report = reduce_report(&file.sys, order, method)?;
    let summary = format!(
        "reduce ({}): order {} -> {}, hinf error {:.6e} (a-priori bound {:.6e})",
        match method {
            Method::Balanced => "balanced",
            Method::Hankel => "hankel",
        },
        file.sys.nstates(),
        report.order,
        report.hinf_error,
        report.error_bound
    );
    let file = match out {
        Some(p) => Some((
            p.to_path_buf(),
            to_json(&report.reduced, &p.display().to_string())?,
        )),
        None => None,
    };
    Ok(KernelOutput {
        stdout: to_json(&report, "stdout")?,
        file,
        summary,
    })
}

// ---------------------------------------------------------------------------------------
// c2d
// ---------------------------------------------------------------------------------------

/// A discrete-time system in the JSON system format: the fields of [`SystemJson`] (`a`,
/// `b`, `c`, `d`, `order`, `input_names`, `output_names`, and for plants `n_meas`, `n_ctrl`,
/// `blocks`) plus the sample time `ts` [s], the `method` (`tustin`) and, when prewarped,
/// `prewarp_rad_s`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiscreteSystemJson {
    /// The matrices, order, names (and plant fields) of the discrete realization.
    #[serde(flatten)]
    pub system: SystemJson,
    /// Sample time `T` [s].
    pub ts: f64,
    /// Discretization method: `tustin`.
    pub method: &'static str,
    /// Prewarp frequency [rad/s] (absent: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prewarp_rad_s: Option<f64>,
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// The JSON form of a Tustin-discretized system (`prewarp`: the frequency it was
/// prewarped at, `None` or `0` for none).
pub fn discrete_system_json(k: &DiscreteStateSpace, prewarp: Option<f64>) -> DiscreteSystemJson {
    DiscreteSystemJson {
        system: SystemJson {
            a: rows(&k.a),
            b: rows(&k.b),
            c: rows(&k.c),
            d: rows(&k.d),
            order: Some(k.nstates()),
            input_names: Some(k.input_names.clone()),
            output_names: Some(k.output_names.clone()),
            n_meas: None,
            n_ctrl: None,
            blocks: None,
        },
        ts: k.ts,
        method: "tustin",
        prewarp_rad_s: prewarp.filter(|&w| w > 0.0),
    }
}

/// `suspmu c2d SYS.json --ts T [--prewarp W] [--out FILE]`: the Tustin discretization of a
/// continuous system ([`crate::lti::tustin`]) as [`DiscreteSystemJson`] on stdout, or in
/// `out` (then stdout stays empty). A plant's `n_meas`, `n_ctrl` and `blocks` are kept.
///
/// # Errors
/// [`KernelError::Input`] for `T` not positive and finite or `W` outside `[0, π/T)`; as
/// [`read_system`]; [`KernelError::Discrete`] if `A` has an eigenvalue at the transform
/// constant (bad input) or the transform overflows (exit code 3).
pub fn c2d_command(
    sys_path: &Path,
    ts: f64,
    prewarp: Option<f64>,
    out: Option<&Path>,
) -> Result<KernelOutput, KernelError> {
    crate::lti::discrete::tustin_constant(ts, prewarp).map_err(|e| {
        let arg = match e {
            DiscreteError::InvalidPrewarp { omega, .. } => format!("--prewarp {omega}"),
            _ => format!("--ts {ts}"),
        };
        KernelError::Input(format!("{arg}: {e}"))
    })?;
    check_out(out)?;
    let file = read_system(sys_path)?;
    let kd = crate::lti::tustin(&file.sys, ts, prewarp)?;
    let mut json = discrete_system_json(&kd, prewarp);
    json.system.n_meas = file.json.n_meas;
    json.system.n_ctrl = file.json.n_ctrl;
    json.system.blocks = file.json.blocks.clone();
    let radius = kd
        .spectral_radius()
        .map_or_else(|_| "not computed".to_string(), |r| format!("{r:.6}"));
    let summary = format!(
        "c2d (tustin): order {}, ts {ts} s{}, spectral radius of A_d {radius}",
        kd.nstates(),
        json.prewarp_rad_s
            .map_or_else(String::new, |w| format!(", prewarped at {w} rad/s")),
    );
    let text = to_json(
        &json,
        &out.map_or_else(|| "stdout".to_string(), |p| p.display().to_string()),
    )?;
    Ok(match out {
        Some(p) => KernelOutput {
            stdout: String::new(),
            file: Some((p.to_path_buf(), text)),
            summary,
        },
        None => KernelOutput {
            stdout: text,
            file: None,
            summary,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::blocks::BlockKind;
    use crate::rng::SplitMix64;
    use nalgebra::DMatrix;

    #[test]
    fn messages_name_file_field_row_and_column() {
        let e = parse_system(
            r#"{"a": [[1, "x"]], "b": [[1]], "c": [[1]], "d": [[0]]}"#,
            "p.json",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "p.json: field 'a': row 0, column 1: expected a number, found a string"
        );
        assert!(e.is_bad_input());
        let e = parse_system(
            r#"{"a": [[1]], "b": [[1, 2]], "c": [[1]], "d": [[0]]}"#,
            "p.json",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "p.json: field 'b': row 0: expected 1 columns, found 2"
        );
        let e = parse_mu_matrix(r#"{"re": [[1, 2]], "im": [[1]]}"#, "m.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "m.json: field 'im': row 0: expected 2 columns, found 1"
        );
    }

    #[test]
    fn to_json_refuses_non_finite_but_keeps_optional_nulls() {
        #[derive(Serialize)]
        struct R {
            x: f64,
            rho_xy: Option<f64>,
        }
        let text = to_json(
            &R {
                x: 1.0,
                rho_xy: None,
            },
            "t",
        )
        .unwrap();
        assert!(text.contains("\"rho_xy\": null"));
        let e = to_json(
            &R {
                x: f64::NAN,
                rho_xy: None,
            },
            "t",
        )
        .unwrap_err();
        assert!(
            matches!(e, KernelError::NonFinite { ref field } if field == "x"),
            "{e}"
        );
        let e = to_json(&vec![1.0, f64::INFINITY], "t").unwrap_err();
        assert!(
            matches!(e, KernelError::NonFinite { ref field } if field == "[1]"),
            "{e}"
        );
        assert!(matches!(
            fin("g", f64::NEG_INFINITY),
            Err(KernelError::NonFinite { .. })
        ));
    }

    #[test]
    fn one_full_block_gives_sigma_max_of_a_real_matrix() {
        // `im` omitted: a real matrix; with one full block μ = σ̄(M) exactly.
        let mm = parse_mu_matrix(
            r#"{"re": [[1, 2, 0], [0.5, -1, 3]], "blocks": [{"kind": "full", "inputs": 3, "outputs": 2}]}"#,
            "m.json",
        )
        .unwrap();
        let blocks = mm.blocks.clone().unwrap();
        let r = mu_report(&mm.m, &blocks).unwrap();
        let sigma = DMatrix::<f64>::from_row_slice(2, 3, &[1.0, 2.0, 0.0, 0.5, -1.0, 3.0])
            .singular_values()
            .max();
        let tol = 8.0 * f64::EPSILON * sigma;
        assert!((r.upper - sigma).abs() <= tol, "{} vs {sigma}", r.upper);
        assert!((r.lower - sigma).abs() <= tol, "{} vs {sigma}", r.lower);
        assert_eq!(r.status, "certified");
        assert_eq!((r.delta.re.len(), r.delta.re[0].len()), (3, 2));
    }

    #[test]
    fn sweep_grid_is_validated() {
        let g = SweepGrid::default();
        let w = g.omegas().unwrap();
        assert_eq!(w.len(), DEFAULT_SWEEP_POINTS);
        assert!(
            (w[0] - DEFAULT_OMEGA_MIN).abs() <= 1e-15
                && (w[w.len() - 1] / DEFAULT_OMEGA_MAX - 1.0).abs() <= 1e-12
        );
        for bad in [
            SweepGrid {
                omega_min: 0.0,
                ..g
            },
            SweepGrid {
                omega_max: g.omega_min,
                ..g
            },
            SweepGrid {
                points: MAX_SWEEP_POINTS + 1,
                ..g
            },
            SweepGrid {
                omega_max: f64::INFINITY,
                ..g
            },
        ] {
            assert!(
                matches!(bad.omegas(), Err(KernelError::Input(_))),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn antistable_part_is_kept_and_does_not_change_the_error() {
        // G = G_s + G_u: reducing G to r keeps G_u, so ‖G − G_r‖∞ equals the error of
        // reducing G_s alone to r − 1, and the Hankel singular values are those of G_s.
        let mut r = SplitMix64::new(17);
        let n = 8;
        let mut a = DMatrix::from_fn(n, n, |_, _| r.normal());
        let shift = a
            .complex_eigenvalues()
            .iter()
            .map(|l| l.re)
            .fold(f64::MIN, f64::max);
        for i in 0..n {
            a[(i, i)] -= shift + 0.5;
        }
        let gs = StateSpace::new(
            a,
            DMatrix::from_fn(n, 2, |_, _| r.normal()),
            DMatrix::from_fn(2, n, |_, _| r.normal()),
            DMatrix::from_fn(2, 2, |_, _| r.normal()),
        )
        .unwrap();
        let gu = StateSpace::new(
            DMatrix::from_element(1, 1, 0.7),
            DMatrix::from_row_slice(1, 2, &[1.0, -0.5]),
            DMatrix::from_row_slice(2, 1, &[0.3, 2.0]),
            DMatrix::zeros(2, 2),
        )
        .unwrap();
        let g = gs.parallel(&gu).unwrap();
        for method in [Method::Balanced, Method::Hankel] {
            let whole = reduce_report(&g, 4, method).unwrap();
            let part = reduce_report(&gs, 3, method).unwrap();
            assert_eq!((whole.n_unstable, whole.order), (1, 4));
            for (x, y) in whole
                .hankel_singular_values
                .iter()
                .zip(&part.hankel_singular_values)
            {
                assert!((x - y).abs() <= 1e-10 * part.hankel_singular_values[0]);
            }
            let rel = (whole.hinf_error - part.hinf_error).abs() / part.hinf_error;
            assert!(
                rel <= 1e-6,
                "{method:?}: {} vs {}",
                whole.hinf_error,
                part.hinf_error
            );
            assert!(whole.bound_holds && part.bound_holds);
        }
    }

    /// A random entry: mostly normal, sometimes exactly zero or widely scaled.
    fn entry(r: &mut SplitMix64) -> f64 {
        let u = r.uniform();
        if u < 0.2 {
            0.0
        } else if u < 0.3 {
            r.normal() * 10f64.powi((r.uniform() * 16.0) as i32 - 8)
        } else {
            r.normal()
        }
    }

    fn random_matrix(r: &mut SplitMix64, p: usize, q: usize) -> DMatrix<f64> {
        DMatrix::from_fn(p, q, |_, _| entry(r))
    }

    fn random_blocks(r: &mut SplitMix64) -> BlockStructure {
        let count = 1 + (r.uniform() * 4.0) as usize;
        let blocks = (0..count)
            .map(|_| {
                let k = 1 + (r.uniform() * 2.0) as usize;
                match (r.uniform() * 3.0) as usize {
                    0 => Block::real(k),
                    1 => Block::complex(k),
                    _ => Block::full(k, 1 + (r.uniform() * 3.0) as usize),
                }
            })
            .collect();
        BlockStructure::new(blocks).unwrap()
    }

    /// Seeded random (often degenerate) problems: every kernel returns a result that
    /// serializes without non-finite numbers, or a typed error; none panics.
    #[test]
    fn random_degenerate_inputs_give_results_or_errors() {
        let mut r = SplitMix64::new(0x6B65_726E);
        let (mut reduce_ok, mut hinf_runs, mut hinf_ok, mut mu_ok) = (0, 0, 0, 0);
        for _ in 0..150 {
            let n = (r.uniform() * 6.0) as usize;
            let (m, p) = (
                1 + (r.uniform() * 3.0) as usize,
                1 + (r.uniform() * 3.0) as usize,
            );
            let sys = StateSpace::new(
                random_matrix(&mut r, n, n),
                random_matrix(&mut r, n, m),
                random_matrix(&mut r, p, n),
                random_matrix(&mut r, p, m),
            )
            .unwrap();
            for order in 0..=n {
                for method in [Method::Balanced, Method::Hankel] {
                    if let Ok(rep) = reduce_report(&sys, order, method) {
                        reduce_ok += 1;
                        to_json(&rep, "reduce").unwrap();
                        assert!(rep.order <= order.max(rep.n_unstable));
                    }
                }
            }
            if n > 0 && m > 1 && p > 1 {
                hinf_runs += 1;
                if let Ok(rep) = hinfsyn_report(&sys, 1, 1, None) {
                    hinf_ok += 1;
                    to_json(&rep, "hinfsyn").unwrap();
                    assert!(rep.closed_loop_hinf_norm <= rep.gamma_controller * (1.0 + 1e-6));
                }
            }
        }
        for _ in 0..150 {
            let s = random_blocks(&mut r);
            let (p, q) = (s.rows(), s.cols());
            let re = random_matrix(&mut r, p, q);
            let im = if r.uniform() < 0.3 {
                DMatrix::zeros(p, q)
            } else {
                random_matrix(&mut r, p, q)
            };
            let m = CMatrix::from_fn(p, q, |i, j| Complex64::new(re[(i, j)], im[(i, j)]));
            if let Ok(rep) = mu_report(&m, &s) {
                mu_ok += 1;
                to_json(&rep, "mu").unwrap();
                // Both bounds carry rounding errors of order ε·σ̄(M)·(p + q).
                let slack = 8.0 * f64::EPSILON * rep.sigma_max * (p + q) as f64;
                assert!(
                    rep.lower <= rep.upper * (1.0 + 1e-9) + slack,
                    "{} > {}",
                    rep.lower,
                    rep.upper
                );
                let full_only = s.blocks.iter().all(|b| b.kind == BlockKind::Full);
                if s.blocks.len() == 1 && full_only {
                    assert!((rep.upper - rep.sigma_max).abs() <= 1e-12 * rep.sigma_max.max(1e-300));
                }
            }
        }
        // The seeded sample must exercise every kernel, not only their error paths.
        assert!(
            reduce_ok >= 400 && hinf_runs >= 40 && hinf_ok >= 20 && mu_ok >= 120,
            "reduce ok {reduce_ok}, hinfsyn ok {hinf_ok} of {hinf_runs}, mu ok {mu_ok}"
        );
    }
}
