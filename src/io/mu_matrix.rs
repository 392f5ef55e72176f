//! The μ-matrix format (DESIGN.md §5), for `suspmu mu`.
//!
//! Input (`MATRIX.json`): `{"re": [[…]], "im": [[…]], "blocks": [{"kind", "inputs",
//! "outputs"}, …]}` with row-major `re`, `im` of `M` (`Σ outputs × Σ inputs`), read by
//! [`parse_mu_matrix`]; extra keys (e.g. a `reference` object) are ignored. Output:
//! [`MuReport`]. Sweeps are [`super::Table`]s with the header
//! `omega_rad_s,mu_upper,mu_lower`.

use super::system_json::{
    blocks_of, field_err, parse_json, parse_object, read_text, required, required_rows, rows_of,
    shape_mismatch, InputError, MAX_MU_DIM,
};
use crate::analysis::mu::UpperStatus;
use crate::lti::BlockStructure;
use crate::lti::CMatrix;
use num_complex::Complex64;
use serde::Serialize;
use serde_json::Value;
use std::path::Path;

/// A complex matrix as row-major `re` and `im` arrays.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComplexJson {
    /// Real parts, row-major.
    pub re: Vec<Vec<f64>>,
    /// Imaginary parts, row-major.
    pub im: Vec<Vec<f64>>,
}

impl ComplexJson {
    /// The arrays of `m`; `None` if an entry is not finite (nothing non-finite is written).
    pub fn of(m: &CMatrix) -> Option<Self> {
        if m.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
            return None;
        }
        let rows = |f: fn(&Complex64) -> f64| {
            (0..m.nrows())
                .map(|i| (0..m.ncols()).map(|j| f(&m[(i, j)])).collect())
                .collect()
        };
        Some(Self {
            re: rows(|z| z.re),
            im: rows(|z| z.im),
        })
    }
}

/// The D-scalings of the certificate: `D_r` on the rows and `D_c` on the columns of `M`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DScalingsJson {
    /// `D_r` (`p×p`).
    pub d_rows: ComplexJson,
    /// `D_c` (`q×q`).
    pub d_cols: ComplexJson,
}

/// Result of `suspmu mu MATRIX.json` (fields in the order they are printed).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MuReport {
    /// Certified upper bound `β`.
    pub upper: f64,
    /// Checked lower bound (`0` if no destabilising perturbation passed the check).
    pub lower: f64,
    /// Which bound passed the certificate check (`certified`, `certified_gamma_form`,
    /// `d_only_fallback` or `sigma_max_fallback`; every reported `upper` is certified).
    pub status: UpperStatus,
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
    /// `true` if the time limit passed during the computation: both bounds are still
    /// proven (certificate and check as usual) but may be looser than without the limit.
    pub time_limit_reached: bool,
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
/// [`InputError`] naming the field for empty, ragged, oversized or non-numeric
/// matrices, a shape mismatch between `re` and `im`, or an invalid structure.
pub fn parse_mu_matrix(text: &str, src: &str) -> Result<MuMatrix, InputError> {
    let map = parse_object(text, src)?;
    let re = required_rows(&map, src, "re", MAX_MU_DIM, MAX_MU_DIM)?;
    let p = re.len();
    let q = re.first().map_or(0, Vec::len);
    if p == 0 || q == 0 {
        return Err(field_err(src, "re", "empty matrix"));
    }
    let check_shape = |field: &str, rows: &[Vec<f64>]| match shape_mismatch(rows, p, q) {
        Some(message) => Err(field_err(src, field, message)),
        None => Ok(()),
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
/// [`InputError`] for unreadable files, malformed JSON or an invalid structure.
pub fn parse_blocks_arg(arg: &str) -> Result<BlockStructure, InputError> {
    let trimmed = arg.trim_start();
    let (text, src) = if trimmed.starts_with('[') || trimmed.starts_with('{') {
        (arg.to_string(), "--blocks".to_string())
    } else {
        let path = Path::new(arg);
        (read_text(path)?, path.display().to_string())
    };
    let v = parse_json(&text, &src)?;
    match &v {
        Value::Object(map) => blocks_of(required(map, &src, "blocks")?, &src, "blocks"),
        other => blocks_of(other, &src, "blocks"),
    }
}
