//! Every file format read or written: atomic files, pretty JSON, CSV tables, the JSON
//! system format, the μ-matrix format, the summary schema and the output contract (file
//! names and signal lists).
//!
//! Every file is written atomically: the bytes go to a temporary file in the same folder,
//! which is flushed to disk and then renamed over the target, so a reader (or a run killed
//! at any moment) sees either the previous complete file or the new complete file.
//! Writers format to `String`/`impl Write` first; nothing non-finite is ever written.

pub mod contract;
pub mod mu_matrix;
pub mod ride;
pub mod run_id;
pub mod summary;
pub mod system_json;
pub mod tables;

pub use run_id::{manifest_run_id, run_id, run_id_line};
pub use system_json::{discrete_system_json, DiscreteSystemJson, SystemJson, SystemJsonError};

use std::io::Write;
use std::path::{Path, PathBuf};

/// An output error.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// File-system failure.
    #[error("cannot write '{path}': {source}")]
    Io {
        /// Target path.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// A value to be written is NaN or infinite.
    #[error("refusing to write a non-finite value to '{file}' (column '{column}')")]
    NonFinite {
        /// File name.
        file: String,
        /// Column or field.
        column: String,
    },
    /// Serialization failure.
    #[error("cannot serialize '{file}': {message}")]
    Serialize {
        /// File name.
        file: String,
        /// Serializer message.
        message: String,
    },
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, fsync, rename).
///
/// # Errors
/// [`OutputError::Io`] if the folder is not writable or the rename fails; the target is
/// then untouched and the temporary file removed.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let io = |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

/// Creates the output folder (and parents).
///
/// # Errors
/// [`OutputError::Io`].
pub fn ensure_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// A CSV table with a header and numeric rows.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Column names; the first is `omega_rad_s`, `time_s`, `iteration`, `order` or `point`.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// An empty table with the given columns.
    pub fn new<S: AsRef<str>>(header: &[S]) -> Self {
        Self {
            header: header.iter().map(|s| s.as_ref().to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Renders the table as CSV (shortest round-trip decimal formatting, deterministic).
    ///
    /// # Errors
    /// [`OutputError::NonFinite`] for NaN or infinite entries (naming the column).
    pub fn to_csv(&self, file: &str) -> Result<String, OutputError> {
        let mut out = String::new();
        out.push_str(&self.header.join(","));
        out.push('\n');
        for row in &self.rows {
            for (j, v) in row.iter().enumerate() {
                if !v.is_finite() {
                    return Err(OutputError::NonFinite {
                        file: file.to_string(),
                        column: self.header.get(j).cloned().unwrap_or_default(),
                    });
                }
                if j > 0 {
                    out.push(',');
                }
                out.push_str(&format_number(*v));
            }
            out.push('\n');
        }
        Ok(out)
    }

    /// Writes the table atomically to `dir/file`.
    ///
    /// # Errors
    /// As [`Table::to_csv`] and [`atomic_write`].
    pub fn write(&self, dir: &Path, file: &str) -> Result<(), OutputError> {
        let text = self.to_csv(file)?;
        atomic_write(&dir.join(file), text.as_bytes())
    }
}

/// Shortest decimal representation that round-trips (`-0` is written as `0`).
pub fn format_number(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v}")
    }
}

/// Serializes `value` as pretty JSON and writes it atomically, refusing NaN/inf.
///
/// # Errors
/// [`OutputError::NonFinite`], [`OutputError::Serialize`] or [`OutputError::Io`].
pub fn write_json<T: serde::Serialize>(
    dir: &Path,
    file: &str,
    value: &T,
) -> Result<(), OutputError> {
    let v = serde_json::to_value(value).map_err(|e| OutputError::Serialize {
        file: file.to_string(),
        message: e.to_string(),
    })?;
    if let Some(path) = find_null_number(&v, String::new()) {
        return Err(OutputError::NonFinite {
            file: file.to_string(),
            column: path,
        });
    }
    let mut text = serde_json::to_string_pretty(&v).map_err(|e| OutputError::Serialize {
        file: file.to_string(),
        message: e.to_string(),
    })?;
    text.push('\n');
    atomic_write(&dir.join(file), text.as_bytes())
}

/// serde_json turns NaN/inf into `null`; this finds such nulls inside numeric arrays, the
/// only place our outputs hold numbers that could be non-finite.
fn find_null_number(v: &serde_json::Value, path: String) -> Option<String> {
    match v {
        serde_json::Value::Array(items) => {
            let has_numbers = items.iter().any(|x| x.is_number());
            for (i, x) in items.iter().enumerate() {
                if has_numbers && x.is_null() {
                    return Some(format!("{path}[{i}]"));
                }
                if let Some(p) = find_null_number(x, format!("{path}[{i}]")) {
                    return Some(p);
                }
            }
            None
        }
        serde_json::Value::Object(map) => map.iter().find_map(|(k, x)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            find_null_number(x, p)
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_refuses_non_finite_and_formats_shortest() {
        let mut t = Table::new(&["omega_rad_s", "g_db"]);
        t.rows.push(vec![0.1, -3.5]);
        t.rows.push(vec![1.0, -0.0]);
        assert_eq!(
            t.to_csv("x.csv").unwrap(),
            "omega_rad_s,g_db\n0.1,-3.5\n1,0\n"
        );
        t.rows.push(vec![2.0, f64::NAN]);
        assert!(matches!(
            t.to_csv("x.csv"),
            Err(OutputError::NonFinite { column, .. }) if column == "g_db"
        ));
    }

    #[test]
    fn atomic_write_replaces_whole_file_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        atomic_write(&p, b"first").unwrap();
        atomic_write(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
        let bad = dir.path().join("missing").join("b.txt");
        assert!(atomic_write(&bad, b"x").is_err());
    }

    #[test]
    fn json_writer_refuses_nan() {
        let dir = tempfile::tempdir().unwrap();
        let v = serde_json::json!({"a": [1.0, 2.0]});
        write_json(dir.path(), "ok.json", &v).unwrap();
        let bad = vec![1.0, f64::NAN];
        assert!(matches!(
            write_json(dir.path(), "bad.json", &bad),
            Err(OutputError::NonFinite { .. })
        ));
        assert!(!dir.path().join("bad.json").exists());
    }
}

/// Magnitude in dB, `20 log10 |x|`, floored at −400 dB so that an exact zero stays finite.
pub fn db(mag: f64) -> f64 {
    20.0 * mag.max(1e-20).log10()
}

/// Frequency-response table: for each `(prefix, system)`, each named input and each named
/// output, a column `<prefix>_<input>_to_<output>_db`.
///
/// # Errors
/// [`ResponseError::UnknownSignal`] if a name is not a signal of a system;
/// [`ResponseError::Lti`] if a response is singular (a pole on the axis).
pub fn response_table(
    systems: &[(&str, &crate::lti::StateSpace)],
    inputs: &[&str],
    outputs: &[&str],
    omegas: &[f64],
) -> Result<Table, ResponseError> {
    let mut header = vec!["omega_rad_s".to_string()];
    let mut evaluators = Vec::new();
    for (prefix, sys) in systems {
        let find = |names: &[String], n: &str| {
            names
                .iter()
                .position(|x| x == n)
                .ok_or_else(|| ResponseError::UnknownSignal {
                    system: prefix.to_string(),
                    signal: n.to_string(),
                })
        };
        let ins: Vec<usize> = inputs
            .iter()
            .map(|n| find(&sys.input_names, n))
            .collect::<Result<_, _>>()?;
        let outs: Vec<usize> = outputs
            .iter()
            .map(|n| find(&sys.output_names, n))
            .collect::<Result<_, _>>()?;
        for i in inputs {
            for o in outputs {
                header.push(format!("{prefix}_{i}_to_{o}_db"));
            }
        }
        let sub = sys.select(&ins, &outs)?;
        evaluators.push(crate::lti::FrequencyEvaluator::new(&sub));
    }
    let mut table = Table {
        header,
        rows: Vec::with_capacity(omegas.len()),
    };
    for &w in omegas {
        let mut row = vec![w];
        for ev in &evaluators {
            let g = ev.eval(w)?;
            for j in 0..g.ncols() {
                for i in 0..g.nrows() {
                    row.push(db(g[(i, j)].norm()));
                }
            }
        }
        table.rows.push(row);
    }
    Ok(table)
}

/// Failure to tabulate a frequency response.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResponseError {
    /// A signal name is not an input or output of the system.
    #[error("system '{system}' has no signal '{signal}'")]
    UnknownSignal {
        /// Column prefix of the system.
        system: String,
        /// Missing name.
        signal: String,
    },
    /// Frequency response failure.
    #[error(transparent)]
    Lti(#[from] crate::lti::LtiError),
}
