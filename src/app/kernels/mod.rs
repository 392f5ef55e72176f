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
//! **Input.** Files are read by [`crate::io::system_json`] and [`crate::io::mu_matrix`]
//! (field-named messages and size caps); a sweep has at most [`MAX_SWEEP_POINTS`] grid
//! points.
//!
//! **Output.** Every printed number is finite: reports are built through checks that
//! refuse NaN and ±∞ with [`KernelError::NonFinite`] naming the field, and the serialized
//! tree is scanned once more for `null`s outside the few fields documented as optional.
//! A kernel returns a [`KernelOutput`] (stdout text and at most one file); the CLI writes
//! the file atomically ([`crate::io::atomic_write`]) before printing anything.
//!
//! **Errors.** [`KernelError::is_bad_input`] separates bad input (exit code 2: unreadable
//! or malformed files, inconsistent dimensions, out-of-range options) from kernels that
//! fail on valid input (exit code 3: violated H∞ assumptions, infeasibility, an unstable
//! closed loop in a sweep, an uncertifiable bound).

use crate::analysis::mu::{
    mu_bounds, mu_sweep_observed, MuError, MuOptions, SweepOptions, UpperStatus,
};
use crate::io::mu_matrix::{
    parse_blocks_arg, parse_mu_matrix, ComplexJson, DScalingsJson, MuReport,
};
use crate::io::system_json::{
    blocks_err, field_err, read_system, read_text, InputError, SystemFile,
};
use crate::io::{discrete_system_json, OutputError, SystemJson, SystemJsonError, Table};
use crate::lti::norm::{hinf_norm, NormError};
use crate::lti::BlockStructure;
use crate::lti::{CMatrix, DiscreteError, LtiError, StateSpace};
use crate::reduce::{self, Method, ReduceError};
use crate::synth::hinf::{hinfsyn, HinfError, HinfOptions, HinfStatus};
use serde::Serialize;
use serde_json::Value;
use std::path::{Path, PathBuf};

mod c2d;
mod hinfsyn;
mod mu;
mod reduce_cmd;

pub use c2d::*;
pub use hinfsyn::*;
pub use mu::*;
pub use reduce_cmd::*;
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
const NULLABLE: [&str; 4] = [
    "closed_loop_hinf_norm_upper",
    "closed_loop_peak_omega_rad_s",
    "hinf_error_peak_omega_rad_s",
    "rho_xy",
];

/// Failure of a standalone kernel.
#[derive(Debug, thiserror::Error)]
pub enum KernelError {
    /// Out-of-range argument (exit code 2).
    #[error("{0}")]
    Input(String),
    /// Unreadable or malformed input file (exit code 2).
    #[error(transparent)]
    Read(#[from] InputError),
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
            Self::Input(_) | Self::Read(_) | Self::System(_) => true,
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

/// How a command runs: its time limit and whether it shows progress on a terminal (the
/// kernels, `simulate`).
#[derive(Debug, Clone, Copy, Default)]
pub struct KernelRun {
    /// Wall-clock limit (`--time-limit`); `None`: none.
    pub deadline: Option<std::time::Instant>,
    /// Show a progress bar or spinner (hidden anyway when stderr is not a terminal).
    pub progress: bool,
}

impl KernelRun {
    /// A spinner with the elapsed time for a kernel without countable steps.
    pub fn spinner(&self, what: &str) -> indicatif::ProgressBar {
        let bar = crate::app::console::progress_bar(self.progress, 0);
        if self.progress {
            if let Ok(style) =
                indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {msg}")
            {
                bar.set_style(style);
            }
            bar.set_message(what.to_string());
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
        }
        bar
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

impl KernelOutput {
    /// `text` as the file `out`, or on stdout when no file is given.
    pub fn to(out: Option<&Path>, text: String, summary: String) -> Self {
        match out {
            Some(p) => Self {
                stdout: String::new(),
                file: Some((p.to_path_buf(), text)),
                summary,
            },
            None => Self {
                stdout: text,
                file: None,
                summary,
            },
        }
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

fn complex_json(field: &str, m: &CMatrix) -> Result<ComplexJson, KernelError> {
    ComplexJson::of(m).ok_or_else(|| KernelError::NonFinite {
        field: field.to_string(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::system_json::parse_system;
    use crate::lti::{Block, BlockKind};
    use crate::rng::SplitMix64;
    use nalgebra::DMatrix;
    use num_complex::Complex64;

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
        assert!(KernelError::from(e).is_bad_input());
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
        assert_eq!(r.status, UpperStatus::Certified);
        assert_eq!((r.delta.re.len(), r.delta.re[0].len()), (3, 2));
    }

    #[test]
    fn report_of_a_mixed_matrix_names_its_status_and_fields() {
        // diag(0.5, −2) on a real and a complex 1×1 block: μ = max(0.5, 2) = 2.
        let mm = parse_mu_matrix(
            r#"{"re": [[0.5, 0.0], [0.0, -2.0]], "im": [[0.0, 0.0], [0.0, 0.0]],
            "blocks": [{"kind": "real", "inputs": 1, "outputs": 1},
                       {"kind": "complex", "inputs": 1, "outputs": 1}],
            "reference": {"note": "ignored"}}"#,
            "m.json",
        )
        .unwrap();
        let r = mu_report(&mm.m, mm.blocks.as_ref().unwrap()).unwrap();
        assert_eq!(r.status, UpperStatus::Certified);
        assert!((r.upper - 2.0).abs() <= 1e-9 && (r.lower - 2.0).abs() <= 1e-12);
        assert!(r.lower_checked);
        let text = to_json(&r, "stdout").unwrap();
        assert!(text.contains("\"status\": \"certified\""), "{text}");
        let v: Value = serde_json::from_str(&text).unwrap();
        for k in [
            "upper", "lower", "d", "g", "block_d", "block_g", "delta", "status",
        ] {
            assert!(v.get(k).is_some(), "{k}");
        }
    }

    #[test]
    fn sweep_table_of_a_first_order_lag() {
        // G(s) = 1/(s + 1) on one full 1×1 block: μ = |G(jω)| = 1/√(1 + ω²).
        let sys = StateSpace::new(
            DMatrix::from_element(1, 1, -1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        let s = BlockStructure::new(vec![Block::full(1, 1)]).unwrap();
        let grid = SweepGrid {
            omega_min: 0.5,
            omega_max: 2.0,
            points: 3,
        };
        let (table, _, peak) = mu_sweep_table(&sys, &s, &grid).unwrap();
        let text = table.to_csv("t").unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "omega_rad_s,mu_upper,mu_lower");
        assert_eq!(lines.len(), table.rows.len() + 1);
        for row in &table.rows {
            let exact = 1.0 / (1.0 + row[0] * row[0]).sqrt();
            assert!((row[1] - exact).abs() <= 1e-14 && (row[2] - exact).abs() <= 1e-14);
        }
        assert!(peak >= 1.0 / (1.0 + 0.25f64).sqrt() - 1e-14);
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
                if let Ok(rep) = hinfsyn_report(&sys, 1, 1, &HinfOptions::default()) {
                    hinf_ok += 1;
                    to_json(&rep, "hinfsyn").unwrap();
                    assert!(
                        rep.closed_loop_hinf_norm
                            <= rep.gamma_controller * (1.0 + 1e-6) + rep.hidden_response_error
                    );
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
