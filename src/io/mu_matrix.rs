//! The μ-matrix format and the CSV of μ sweeps (DESIGN.md §5), for `suspmu mu`.
//!
//! Input (`MATRIX.json`): `{"re": [[…]], "im": [[…]], "blocks": [{"kind", "inputs",
//! "outputs"}, …]}` with row-major `re`, `im` of `M` (`Σ outputs × Σ inputs`); extra keys
//! (e.g. a `reference` object) are ignored. Output: [`MuReport`]. Sweeps are written as
//! CSV with the header `omega_rad_s,mu_upper,mu_lower`.

use super::system_json::{
    blocks_of, field_err, parse_object, read_text, required, rows_of, InputError, MAX_MU_DIM,
};
use crate::analysis::mu::{mu_bounds, MuBounds, MuError, MuOptions, MuSweep, UpperStatus};
use crate::lti::BlockStructure;
use crate::lti::CMatrix;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::io::Write;
use std::path::Path;

/// A constant matrix with its block structure, as read from JSON.
#[derive(Debug, Clone, Deserialize)]
pub struct MuMatrixFile {
    /// Real parts, row-major (`re[i][j]` is row `i`, column `j`).
    pub re: Vec<Vec<f64>>,
    /// Imaginary parts, same shape as `re`.
    pub im: Vec<Vec<f64>>,
    /// Block structure in channel order.
    pub blocks: BlockStructure,
}

/// Errors of the JSON/CSV forms.
#[derive(Debug, thiserror::Error)]
pub enum MuIoError {
    /// The JSON text does not parse into [`MuMatrixFile`].
    #[error("invalid mu matrix JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// `re` and `im` are empty, ragged or of different shapes.
    #[error("'re' and 'im' must be non-empty rectangular arrays of the same shape: {0}")]
    Shape(String),
    /// The computation failed.
    #[error(transparent)]
    Mu(#[from] MuError),
    /// Writing the output failed.
    #[error("writing output: {0}")]
    Io(#[from] std::io::Error),
}

/// A complex matrix as row-major `re`, `im` arrays.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComplexArrays {
    /// Real parts, row-major.
    pub re: Vec<Vec<f64>>,
    /// Imaginary parts, row-major.
    pub im: Vec<Vec<f64>>,
}

impl ComplexArrays {
    /// The arrays of `m`.
    pub fn of(m: &CMatrix) -> Self {
        let rows = |f: fn(&Complex64) -> f64| {
            (0..m.nrows())
                .map(|i| (0..m.ncols()).map(|j| f(&m[(i, j)])).collect())
                .collect()
        };
        Self {
            re: rows(|z| z.re),
            im: rows(|z| z.im),
        }
    }
}

/// The printed result of `suspmu mu MATRIX.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MuReport {
    /// Certified upper bound.
    pub upper: f64,
    /// Checked lower bound.
    pub lower: f64,
    /// Per-block D scalars ([`crate::analysis::mu::MuUpper::block_d`]).
    pub d: Vec<f64>,
    /// Per-block G scalars ([`crate::analysis::mu::MuUpper::block_g`]).
    pub g: Vec<f64>,
    /// The destabilising perturbation of the lower bound (`Σ inputs × Σ outputs`).
    pub delta: ComplexArrays,
    /// `"certified"`, `"d_only_fallback"`, `"sigma_max_fallback"` or `"not_certified"`.
    pub status: String,
    /// Whether the lower bound's perturbation passed its check.
    pub lower_checked: bool,
    /// Largest eigenvalue of the equilibrated certificate LMI and its tolerance.
    pub certificate_max_eig: f64,
    /// Tolerance of the certificate check.
    pub certificate_tol: f64,
    /// `σ̄(M)`.
    pub sigma_max: f64,
    /// Worst-case real parameters (normalised to `[−1, 1]`), in block order.
    pub real_params: Vec<f64>,
}

impl MuReport {
    /// The report of computed bounds.
    pub fn of(b: &MuBounds) -> Self {
        let status = match b.upper.status {
            UpperStatus::Certified => "certified",
            UpperStatus::CertifiedGammaForm => "certified_gamma_form",
            UpperStatus::DOnlyFallback => "d_only_fallback",
            UpperStatus::SigmaMaxFallback => "sigma_max_fallback",
            UpperStatus::NotCertified => "not_certified",
        };
        Self {
            upper: b.upper.value,
            lower: b.lower.value,
            d: b.upper.block_d.clone(),
            g: b.upper.block_g.clone(),
            delta: ComplexArrays::of(&b.lower.delta),
            status: status.to_string(),
            lower_checked: b.lower.checked,
            certificate_max_eig: b.upper.check.max_eig,
            certificate_tol: b.upper.check.tol,
            sigma_max: b.upper.sigma_max,
            real_params: b.lower.real_params.clone(),
        }
    }
}

impl MuMatrixFile {
    /// Parses the JSON text.
    ///
    /// # Errors
    /// [`MuIoError::Json`] for malformed JSON or an invalid block structure.
    pub fn from_json(text: &str) -> Result<Self, MuIoError> {
        Ok(serde_json::from_str(text)?)
    }

    /// The complex matrix `re + j im`.
    ///
    /// # Errors
    /// [`MuIoError::Shape`] for empty, ragged or mismatched arrays.
    pub fn matrix(&self) -> Result<CMatrix, MuIoError> {
        let p = self.re.len();
        let q = self.re.first().map_or(0, Vec::len);
        if p == 0 || q == 0 {
            return Err(MuIoError::Shape("empty matrix".into()));
        }
        if self.im.len() != p {
            return Err(MuIoError::Shape(format!(
                "'re' has {p} rows, 'im' has {}",
                self.im.len()
            )));
        }
        for (i, (r, m)) in self.re.iter().zip(&self.im).enumerate() {
            if r.len() != q || m.len() != q {
                return Err(MuIoError::Shape(format!(
                    "row {i} has {} real and {} imaginary entries, expected {q}",
                    r.len(),
                    m.len()
                )));
            }
        }
        Ok(CMatrix::from_fn(p, q, |i, j| {
            Complex64::new(self.re[i][j], self.im[i][j])
        }))
    }
}

/// Bounds of the matrix in a `MATRIX.json` text, as a [`MuReport`].
///
/// # Errors
/// [`MuIoError`] for bad input or a failed computation.
pub fn mu_report_from_json(text: &str, opts: &MuOptions) -> Result<MuReport, MuIoError> {
    let f = MuMatrixFile::from_json(text)?;
    let m = f.matrix()?;
    Ok(MuReport::of(&mu_bounds(&m, &f.blocks, opts)?))
}

/// Writes a sweep as CSV: header `omega_rad_s,mu_upper,mu_lower`, one row per frequency.
///
/// # Errors
/// [`MuIoError::Io`] if writing fails.
pub fn write_sweep_csv<W: Write>(mut w: W, sweep: &MuSweep) -> Result<(), MuIoError> {
    writeln!(w, "omega_rad_s,mu_upper,mu_lower")?;
    for ((om, u), l) in sweep.omega.iter().zip(&sweep.upper).zip(&sweep.lower) {
        writeln!(w, "{om:e},{u:e},{l:e}")?;
    }
    Ok(())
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
/// [`InputError::Input`] naming the field for empty, ragged, oversized or non-numeric
/// matrices, a shape mismatch between `re` and `im`, or an invalid structure.
pub fn parse_mu_matrix(text: &str, src: &str) -> Result<MuMatrix, InputError> {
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
    let check_shape = |field: &str, rows: &[Vec<f64>]| -> Result<(), InputError> {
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
/// [`InputError::Input`] for unreadable files, malformed JSON or an invalid structure.
pub fn parse_blocks_arg(arg: &str) -> Result<BlockStructure, InputError> {
    let trimmed = arg.trim_start();
    let (text, src) = if trimmed.starts_with('[') || trimmed.starts_with('{') {
        (arg.to_string(), "--blocks".to_string())
    } else {
        let path = Path::new(arg);
        (read_text(path)?, path.display().to_string())
    };
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| InputError::Malformed(format!("{src}: invalid JSON: {e}")))?;
    match &v {
        Value::Object(map) => blocks_of(required(map, &src, "blocks")?, &src, "blocks"),
        other => blocks_of(other, &src, "blocks"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_round_trip_and_named_errors() {
        let text = r#"{"re": [[0.5, 0.0], [0.0, -2.0]], "im": [[0.0, 0.0], [0.0, 0.0]],
            "blocks": [{"kind": "real", "inputs": 1, "outputs": 1},
                       {"kind": "complex", "inputs": 1, "outputs": 1}],
            "reference": {"note": "ignored"}}"#;
        let r = mu_report_from_json(text, &MuOptions::default()).unwrap();
        assert_eq!(r.status, "certified");
        assert!((r.upper - 2.0).abs() <= 1e-9 && (r.lower - 2.0).abs() <= 1e-12);
        assert!(r.lower_checked);
        assert_eq!(r.delta.re.len(), 2);
        let v = serde_json::to_value(&r).unwrap();
        for k in ["upper", "lower", "d", "g", "delta", "status"] {
            assert!(v.get(k).is_some(), "{k}");
        }
        let ragged = r#"{"re": [[1.0], [1.0, 2.0]], "im": [[0.0], [0.0, 0.0]],
            "blocks": [{"kind": "full", "inputs": 2, "outputs": 2}]}"#;
        assert!(matches!(
            mu_report_from_json(ragged, &MuOptions::default()),
            Err(MuIoError::Shape(_))
        ));
        let wrong = r#"{"re": [[1.0]], "im": [[0.0]],
            "blocks": [{"kind": "full", "inputs": 2, "outputs": 2}]}"#;
        assert!(matches!(
            mu_report_from_json(wrong, &MuOptions::default()),
            Err(MuIoError::Mu(MuError::Block(_)))
        ));
    }

    #[test]
    fn sweep_csv_has_header_and_one_row_per_frequency() {
        use crate::lti::Block;
        use nalgebra::DMatrix;
        // G(s) = 1/(s + 1) on one full 1×1 block: μ = |G(jω)| = 1/√(1 + ω²).
        let sys = crate::lti::StateSpace::new(
            DMatrix::from_element(1, 1, -1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        let s = BlockStructure::new(vec![Block::full(1, 1)]).unwrap();
        let sw =
            crate::analysis::mu_sweep(&sys, &s, &[0.5, 1.0, 2.0], &Default::default()).unwrap();
        let mut out = Vec::new();
        write_sweep_csv(&mut out, &sw).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "omega_rad_s,mu_upper,mu_lower");
        assert_eq!(lines.len(), sw.omega.len() + 1);
        for line in &lines[1..] {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            let exact = 1.0 / (1.0 + v[0] * v[0]).sqrt();
            assert!((v[1] - exact).abs() <= 1e-14 && (v[2] - exact).abs() <= 1e-14);
        }
    }
}
