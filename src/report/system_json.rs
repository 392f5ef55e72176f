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

use crate::analysis::BlockStructure;
use crate::lti::StateSpace;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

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
    /// Not valid JSON or wrong field types; message has line and column.
    #[error("{source_name}: {message}")]
    Parse {
        /// File name.
        source_name: String,
        /// serde_json's message.
        message: String,
    },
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

fn matrix(rows: &[Vec<f64>], r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |i, j| rows[i][j])
}

fn to_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

impl SystemJson {
    /// Parses JSON text.
    ///
    /// # Errors
    /// [`SystemJsonError::Parse`].
    pub fn parse(text: &str, source_name: &str) -> Result<Self, SystemJsonError> {
        serde_json::from_str(text).map_err(|e| SystemJsonError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })
    }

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
            if rows.len() != r {
                return Err(bad(
                    field,
                    format!("expected {r} rows, found {}", rows.len()),
                ));
            }
            for (i, row) in rows.iter().enumerate() {
                if row.len() != c {
                    return Err(bad(
                        field,
                        format!("row {i}: expected {c} columns, found {}", row.len()),
                    ));
                }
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
                    "must be in 1..{} (the plant has {} outputs), found {n_meas}",
                    sys.noutputs(),
                    sys.noutputs()
                ),
            ));
        }
        if n_ctrl == 0 || n_ctrl >= sys.ninputs() {
            return Err(bad(
                "n_ctrl",
                format!(
                    "must be in 1..{} (the plant has {} inputs), found {n_ctrl}",
                    sys.ninputs(),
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
        let back = SystemJson::parse(&text, "t.json")
            .unwrap()
            .to_system("t.json")
            .unwrap();
        assert_eq!(back, sys);
        let mut bad = j.clone();
        bad.b[1].push(3.0);
        let e = bad.to_system("t.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.json: field 'b': row 1: expected 1 columns, found 2"
        );
        let e = SystemJson::parse("{\"a\": 1}", "t.json").unwrap_err();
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
