//! The JSON system format (DESIGN.md §5), shared by exported plants and controllers and by
//! the standalone kernels (`suspmu hinfsyn`, `suspmu reduce`).
//!
//! ```json
//! {"a": [[..]], "b": [[..]], "c": [[..]], "d": [[..]],
//!  "order": n, "input_names": [..], "output_names": [..],
//!  "n_meas": 2, "n_ctrl": 2, "blocks": [{"kind": "full", "inputs": 4, "outputs": 8}]}
//! ```
//!
//! Matrices are row-major nested arrays. `n_meas`, `n_ctrl` and `blocks` are present for
//! plants (the last `n_ctrl` inputs are u, the last `n_meas` outputs are y); controllers
//! follow the convention `u = K y`.

//!
//! **Reading.** [`parse_system`] parses a file into a JSON tree first, then extracts every
//! field with its own message naming the file, the field and, for matrices, the row and
//! column (`plant.json: field 'b': row 1: expected 3 columns, found 2`). Unknown top-level
//! fields are ignored. Sizes are capped before anything is allocated: [`MAX_FILE_BYTES`],
//! [`MAX_STATES`] states, [`MAX_SIGNALS`] inputs or outputs, [`MAX_MU_DIM`] rows or columns
//! of a μ matrix. These caps guard against mistaken or hostile input; they are not a
//! promise of speed (the dense kernels are cubic in the state count).
use crate::lti::{Block, BlockError, BlockStructure};
use crate::lti::{DiscreteStateSpace, StateSpace};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// A state-space system as stored in JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SystemJson {
    /// State matrix rows.
    pub a: Vec<Vec<f64>>,
    /// Input matrix rows.
    pub b: Vec<Vec<f64>>,
    /// Output matrix rows.
    pub c: Vec<Vec<f64>>,
    /// Feedthrough rows.
    pub d: Vec<Vec<f64>>,
    /// Number of states.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub order: Option<usize>,
    /// Input names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_names: Option<Vec<String>>,
    /// Output names.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output_names: Option<Vec<String>>,
    /// Number of measurements (plants).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_meas: Option<usize>,
    /// Number of controls (plants).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_ctrl: Option<usize>,
    /// Uncertainty block structure (plants).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blocks: Option<BlockStructure>,
}

/// A malformed JSON system.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SystemJsonError {
    /// Inconsistent dimensions or values.
    #[error("{source_name}: field '{field}': {message}")]
    Invalid {
        /// File name.
        source_name: String,
        /// Offending field.
        field: String,
        /// What was expected and what was found.
        message: String,
    },
}

/// What is wrong with the shape of row-major `rows` expected to be `r × c` (`None`: it
/// fits), e.g. `row 1: expected 3 columns, found 2`.
pub(crate) fn shape_mismatch(rows: &[Vec<f64>], r: usize, c: usize) -> Option<String> {
    if rows.len() != r {
        return Some(format!("expected {r} rows, found {}", rows.len()));
    }
    rows.iter()
        .enumerate()
        .find(|(_, row)| row.len() != c)
        .map(|(i, row)| format!("row {i}: expected {c} columns, found {}", row.len()))
}

fn matrix(rows: &[Vec<f64>], r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |i, j| rows[i][j])
}

fn to_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

impl SystemJson {
    /// From a system (names and order filled).
    pub fn from_system(sys: &StateSpace) -> Self {
        Self {
            a: to_rows(&sys.a),
            b: to_rows(&sys.b),
            c: to_rows(&sys.c),
            d: to_rows(&sys.d),
            order: Some(sys.nstates()),
            input_names: Some(sys.input_names.clone()),
            output_names: Some(sys.output_names.clone()),
            n_meas: None,
            n_ctrl: None,
            blocks: None,
        }
    }

    /// Checks dimensions and finiteness and builds the system.
    ///
    /// # Errors
    /// [`SystemJsonError::Invalid`] naming the field.
    pub fn to_system(&self, source_name: &str) -> Result<StateSpace, SystemJsonError> {
        let bad = |field: &str, message: String| SystemJsonError::Invalid {
            source_name: source_name.to_string(),
            field: field.to_string(),
            message,
        };
        let n = self.a.len();
        let p = self.d.len();
        let m = self.d.first().map_or(0, Vec::len);
        let check = |field: &str, rows: &[Vec<f64>], r: usize, c: usize| {
            if let Some(message) = shape_mismatch(rows, r, c) {
                return Err(bad(field, message));
            }
            for (i, row) in rows.iter().enumerate() {
                if let Some(j) = row.iter().position(|x| !x.is_finite()) {
                    return Err(bad(
                        field,
                        format!("row {i}, column {j}: not a finite number"),
                    ));
                }
            }
            Ok(())
        };
        check("a", &self.a, n, n)?;
        check("d", &self.d, p, m)?;
        if n > 0 {
            check("b", &self.b, n, m)?;
            check("c", &self.c, p, n)?;
        } else {
            if !(self.b.is_empty() || self.b.iter().all(Vec::is_empty)) {
                return Err(bad(
                    "b",
                    "expected no rows for a system without states".into(),
                ));
            }
            if !self.c.iter().all(Vec::is_empty) {
                return Err(bad(
                    "c",
                    "expected empty rows for a system without states".into(),
                ));
            }
        }
        if let Some(o) = self.order {
            if o != n {
                return Err(bad("order", format!("says {o}, but a is {n}x{n}")));
            }
        }
        let inputs = match &self.input_names {
            Some(v) if v.len() != m => {
                return Err(bad(
                    "input_names",
                    format!("expected {m} names, found {}", v.len()),
                ))
            }
            Some(v) => v.clone(),
            None => (1..=m).map(|i| format!("u{i}")).collect(),
        };
        let outputs = match &self.output_names {
            Some(v) if v.len() != p => {
                return Err(bad(
                    "output_names",
                    format!("expected {p} names, found {}", v.len()),
                ))
            }
            Some(v) => v.clone(),
            None => (1..=p).map(|i| format!("y{i}")).collect(),
        };
        let b = if n > 0 {
            matrix(&self.b, n, m)
        } else {
            DMatrix::zeros(0, m)
        };
        let c = if n > 0 {
            matrix(&self.c, p, n)
        } else {
            DMatrix::zeros(p, 0)
        };
        StateSpace::with_names(
            matrix(&self.a, n, n),
            b,
            c,
            matrix(&self.d, p, m),
            inputs,
            outputs,
        )
        .map_err(|e| bad("a", e.to_string()))
    }

    /// For a plant: checks `n_meas`, `n_ctrl` (required) and `blocks` (optional) against the
    /// system's size and returns them.
    ///
    /// # Errors
    /// [`SystemJsonError::Invalid`] naming the field.
    pub fn plant_partition(
        &self,
        sys: &StateSpace,
        source_name: &str,
    ) -> Result<(usize, usize), SystemJsonError> {
        let bad = |field: &str, message: String| SystemJsonError::Invalid {
            source_name: source_name.to_string(),
            field: field.to_string(),
            message,
        };
        let n_meas = self
            .n_meas
            .ok_or_else(|| bad("n_meas", "missing: a plant needs n_meas and n_ctrl".into()))?;
        let n_ctrl = self
            .n_ctrl
            .ok_or_else(|| bad("n_ctrl", "missing: a plant needs n_meas and n_ctrl".into()))?;
        if n_meas == 0 || n_meas >= sys.noutputs() {
            return Err(bad(
                "n_meas",
                format!(
                    "must be from 1 to {} (the plant has {} outputs and the last n_meas are \
                     the measurements y: at least one output must remain for z), found {n_meas}",
                    sys.noutputs().saturating_sub(1),
                    sys.noutputs()
                ),
            ));
        }
        if n_ctrl == 0 || n_ctrl >= sys.ninputs() {
            return Err(bad(
                "n_ctrl",
                format!(
                    "must be from 1 to {} (the plant has {} inputs and the last n_ctrl are \
                     the controls u: at least one input must remain for w), found {n_ctrl}",
                    sys.ninputs().saturating_sub(1),
                    sys.ninputs()
                ),
            ));
        }
        if let Some(blocks) = &self.blocks {
            let rows = sys.noutputs() - n_meas;
            let cols = sys.ninputs() - n_ctrl;
            blocks
                .check_matrix(rows, cols)
                .map_err(|e| bad("blocks", e.to_string()))?;
        }
        Ok((n_meas, n_ctrl))
    }
}

/// Largest input file read, in bytes (256 MiB: a 2000-state plant in JSON is ~100 MB).
pub const MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;
/// Largest number of states of a system.
pub const MAX_STATES: usize = 2000;
/// Largest number of inputs or outputs of a system.
pub const MAX_SIGNALS: usize = 2000;
/// Largest number of rows or columns of a μ matrix. The upper bound's cost grows with
/// the eigenvalue problems of that size (`O(n³)` each, hundreds per bound): at 500 rows a
/// bound takes minutes.
pub const MAX_MU_DIM: usize = 500;
/// Largest number of blocks of a structure: each scalar block adds a scaling variable to
/// the upper bound's optimisation and a coordinate to the lower bound's search (200 scalar
/// blocks take about a minute per bound).
pub const MAX_MU_BLOCKS: usize = 200;
/// Largest magnitude of a matrix entry. The kernels form products and squares of entries
/// (closed loops, Gramians, Riccati and LMI matrices, `M* D M`); with every entry at most
/// 10¹⁵⁰ a product of two stays below 10³⁰⁰, inside the `f64` range (≈ 1.8·10³⁰⁸), so an
/// input that cannot be handled in floating point is refused before any numerics.
pub const MAX_ENTRY_MAGNITUDE: f64 = 1e150;

/// A JSON input file that cannot be read: unreadable, oversized, malformed or with fields
/// of the wrong kind or size (the message names the file, the field and the row/column).
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file cannot be read.
    #[error("cannot read '{}': {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The path is a directory.
    #[error("cannot read '{}': it is a directory", path.display())]
    Directory {
        /// The path.
        path: PathBuf,
    },
    /// The file is larger than [`MAX_FILE_BYTES`].
    #[error("'{}' is {bytes} bytes, above the limit of {MAX_FILE_BYTES} bytes", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        bytes: u64,
    },
    /// The file is not UTF-8 text.
    #[error("{}: not UTF-8 text (expected JSON)", path.display())]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// Where the decoding failed.
        #[source]
        source: std::string::FromUtf8Error,
    },
    /// The text is not JSON.
    #[error("{src}: invalid JSON: {source}")]
    Json {
        /// The file (or argument) name.
        src: String,
        /// serde_json's message, with line and column.
        #[source]
        source: serde_json::Error,
    },
    /// The top level is not a JSON object.
    #[error("{src}: expected a JSON object at the top level, found {found}")]
    NotAnObject {
        /// The file name.
        src: String,
        /// What it is ([`kind_of`]).
        found: &'static str,
    },
    /// A field of the wrong kind, size or shape.
    #[error("{src}: field '{field}': {message}")]
    Field {
        /// The file name.
        src: String,
        /// The field.
        field: String,
        /// What was expected and what was found.
        message: String,
    },
    /// A field whose value does not deserialize (`context` locates it inside the field,
    /// e.g. `block 2: `).
    #[error("{src}: field '{field}': {context}{source}")]
    FieldValue {
        /// The file name.
        src: String,
        /// The field.
        field: String,
        /// Where inside the field (empty for the whole field).
        context: String,
        /// serde_json's message.
        #[source]
        source: serde_json::Error,
    },
    /// An invalid block structure, or one that does not fit its matrix.
    #[error("{src}: field '{field}': {source}")]
    Blocks {
        /// The file name.
        src: String,
        /// The field.
        field: String,
        /// What is wrong with the structure.
        #[source]
        source: BlockError,
    },
    /// A system with inconsistent dimensions.
    #[error(transparent)]
    System(#[from] SystemJsonError),
}

/// Reads a UTF-8 text file of at most [`MAX_FILE_BYTES`].
///
/// # Errors
/// [`InputError::Read`], [`InputError::Directory`], [`InputError::TooLarge`] or
/// [`InputError::NotUtf8`].
pub fn read_text(path: &Path) -> Result<String, InputError> {
    let read_err = |source| InputError::Read {
        path: path.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(read_err)?;
    if meta.is_dir() {
        return Err(InputError::Directory {
            path: path.to_path_buf(),
        });
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(InputError::TooLarge {
            path: path.to_path_buf(),
            bytes: meta.len(),
        });
    }
    let bytes = std::fs::read(path).map_err(read_err)?;
    String::from_utf8(bytes).map_err(|source| InputError::NotUtf8 {
        path: path.to_path_buf(),
        source,
    })
}

/// What a JSON value is, for messages.
pub fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// The error for a malformed `field` of the file `src`.
pub fn field_err(src: &str, field: &str, msg: impl std::fmt::Display) -> InputError {
    InputError::Field {
        src: src.to_string(),
        field: field.to_string(),
        message: msg.to_string(),
    }
}

/// The error for a block structure in `field` of `src` that is invalid or does not fit.
pub fn blocks_err(src: &str, field: &str, source: BlockError) -> InputError {
    InputError::Blocks {
        src: src.to_string(),
        field: field.to_string(),
        source,
    }
}

/// Parses `text` as JSON.
pub(crate) fn parse_json(text: &str, src: &str) -> Result<Value, InputError> {
    serde_json::from_str(text).map_err(|source| InputError::Json {
        src: src.to_string(),
        source,
    })
}

/// Parses `text` as a JSON object.
pub(crate) fn parse_object(text: &str, src: &str) -> Result<Map<String, Value>, InputError> {
    match parse_json(text, src)? {
        Value::Object(map) => Ok(map),
        other => Err(InputError::NotAnObject {
            src: src.to_string(),
            found: kind_of(&other),
        }),
    }
}

/// A real matrix as row-major nested arrays, with at most `max_rows × max_cols` entries.
/// Rows may differ in length here; the system check reports that with the expected size.
pub(crate) fn rows_of(
    v: &Value,
    src: &str,
    field: &str,
    max_rows: usize,
    max_cols: usize,
) -> Result<Vec<Vec<f64>>, InputError> {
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
                Some(f) if f.abs() > MAX_ENTRY_MAGNITUDE => {
                    return Err(field_err(
                        src,
                        field,
                        format!(
                            "row {i}, column {j}: {f:e} is beyond the largest magnitude \
                             {MAX_ENTRY_MAGNITUDE:e} accepted (products of entries must stay \
                             finite in floating point); rescale the model's units"
                        ),
                    ))
                }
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

/// The required matrix `field` of `map` ([`rows_of`]).
pub(crate) fn required_rows(
    map: &Map<String, Value>,
    src: &str,
    field: &str,
    max_rows: usize,
    max_cols: usize,
) -> Result<Vec<Vec<f64>>, InputError> {
    rows_of(required(map, src, field)?, src, field, max_rows, max_cols)
}

pub(crate) fn required<'a>(
    map: &'a Map<String, Value>,
    src: &str,
    field: &str,
) -> Result<&'a Value, InputError> {
    map.get(field)
        .ok_or_else(|| field_err(src, field, "missing"))
}

fn typed<T: serde::de::DeserializeOwned>(
    map: &Map<String, Value>,
    src: &str,
    field: &str,
) -> Result<Option<T>, InputError> {
    match map.get(field) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => serde_json::from_value(v.clone())
            .map(Some)
            .map_err(|source| InputError::FieldValue {
                src: src.to_string(),
                field: field.to_string(),
                context: String::new(),
                source,
            }),
    }
}

/// The optional count `field` of `map`: a non-negative integer. A number that is not one
/// (negative, fractional, or too large for an integer, which JSON parsers read as floating
/// point) is refused with what it is.
fn count(map: &Map<String, Value>, src: &str, field: &str) -> Result<Option<usize>, InputError> {
    match map.get(field) {
        Some(Value::Number(n)) if !n.is_u64() => {
            let what = match n.as_f64() {
                Some(x) if x < 0.0 => "negative",
                Some(x) if x.fract() != 0.0 => "not an integer",
                _ => "too large for a count",
            };
            Err(field_err(
                src,
                field,
                format!("expected a non-negative integer, found {n} ({what})"),
            ))
        }
        _ => typed(map, src, field),
    }
}

/// Parses a block structure (DESIGN.md §5) from a JSON array.
pub(crate) fn blocks_of(v: &Value, src: &str, field: &str) -> Result<BlockStructure, InputError> {
    let items = v.as_array().ok_or_else(|| {
        field_err(
            src,
            field,
            format!("expected an array of blocks, found {}", kind_of(v)),
        )
    })?;
    if items.len() > MAX_MU_BLOCKS {
        return Err(field_err(
            src,
            field,
            format!("{} blocks exceed the limit of {MAX_MU_BLOCKS}", items.len()),
        ));
    }
    let mut blocks = Vec::with_capacity(items.len());
    for (i, b) in items.iter().enumerate() {
        let block: Block =
            serde_json::from_value(b.clone()).map_err(|source| InputError::FieldValue {
                src: src.to_string(),
                field: field.to_string(),
                context: format!("block {i}: "),
                source,
            })?;
        blocks.push(block);
    }
    BlockStructure::new(blocks).map_err(|e| blocks_err(src, field, e))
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
/// [`InputError`] for malformed JSON, malformed fields or sizes over the caps,
/// [`InputError::System`] for inconsistent dimensions.
pub fn parse_system(text: &str, src: &str) -> Result<SystemFile, InputError> {
    let map = parse_object(text, src)?;
    if let Some(ts) = map.get("ts") {
        return Err(field_err(
            src,
            "ts",
            format!("this is a discrete-time system (sample time {ts}); the kernels take continuous-time systems"),
        ));
    }
    let a = required_rows(&map, src, "a", MAX_STATES, MAX_STATES)?;
    let b = required_rows(&map, src, "b", MAX_STATES, MAX_SIGNALS)?;
    let c = required_rows(&map, src, "c", MAX_SIGNALS, MAX_STATES)?;
    let d = required_rows(&map, src, "d", MAX_SIGNALS, MAX_SIGNALS)?;
    let blocks = match map.get("blocks") {
        None | Some(Value::Null) => None,
        Some(v) => Some(blocks_of(v, src, "blocks")?),
    };
    let json = SystemJson {
        a,
        b,
        c,
        d,
        order: count(&map, src, "order")?,
        input_names: typed(&map, src, "input_names")?,
        output_names: typed(&map, src, "output_names")?,
        n_meas: count(&map, src, "n_meas")?,
        n_ctrl: count(&map, src, "n_ctrl")?,
        blocks,
    };
    let sys = json.to_system(src)?;
    Ok(SystemFile { json, sys })
}

/// Reads and parses a system file; see [`parse_system`].
///
/// # Errors
/// As [`read_text`] and [`parse_system`].
pub fn read_system(path: &Path) -> Result<SystemFile, InputError> {
    parse_system(&read_text(path)?, &path.display().to_string())
}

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

fn matrix_rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// The JSON form of a Tustin-discretized system (`prewarp`: the frequency it was
/// prewarped at, `None` or `0` for none).
pub fn discrete_system_json(k: &DiscreteStateSpace, prewarp: Option<f64>) -> DiscreteSystemJson {
    DiscreteSystemJson {
        system: SystemJson {
            a: matrix_rows(&k.a),
            b: matrix_rows(&k.b),
            c: matrix_rows(&k.c),
            d: matrix_rows(&k.d),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_dimension_errors() {
        let sys = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, 0.0, -3.0]),
            DMatrix::from_row_slice(2, 1, &[1.0, 0.5]),
            DMatrix::from_row_slice(1, 2, &[0.25, 1.0]),
            DMatrix::from_row_slice(1, 1, &[0.0]),
        )
        .unwrap();
        let j = SystemJson::from_system(&sys);
        let text = serde_json::to_string(&j).unwrap();
        let back = parse_system(&text, "t.json").unwrap();
        assert_eq!(back.sys, sys);
        assert_eq!(back.json, j);
        let mut bad = j.clone();
        bad.b[1].push(3.0);
        let e = bad.to_system("t.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.json: field 'b': row 1: expected 1 columns, found 2"
        );
        let e = parse_system("{\"a\": 1}", "t.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.json: field 'a': expected an array of rows, found a number"
        );
        let e = parse_system("{\"a\": [[1]]", "t.json").unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
    }

    #[test]
    fn static_gain_round_trips() {
        let g = StateSpace::gain(DMatrix::from_row_slice(2, 1, &[1.0, 2.0]));
        let j = SystemJson::from_system(&g);
        let back = j.to_system("g").unwrap();
        assert_eq!(back.d, g.d);
        assert_eq!(back.nstates(), 0);
    }
}
