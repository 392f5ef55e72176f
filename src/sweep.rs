//! Parameter sweeps: `suspmu sweep --vary key.path=start:stop:count …`.
//!
//! A sweep is a list of points `p_1 … p_N`, each a list of `key.path=value` overrides.
//! With `k` varied keys holding `n_1 … n_k` values, the grid is the Cartesian product
//! (`N = n_1 n_2 ⋯ n_k`, the first `--vary` varying slowest, like nested loops written in
//! the order given) and `--zip` takes the values in lockstep (`N = n_1 = ⋯ = n_k`). A range
//! `start:stop:count` stands for the linearly spaced values
//! `x_i = start + (stop − start) i / (count − 1)`, `i = 0 … count − 1` (the last one is
//! `stop` exactly; `count = 1` gives `start`); a list `v1,v2,v3` holds TOML values
//! (commas inside arrays, inline tables and strings do not split).
//!
//! Every point is an ordinary `suspmu design CONFIG --out OUT/point_0001 --set …` run in a
//! child process of the same executable (so a point that crashes or runs out of memory
//! cannot take the sweep down, and every point has its own `design.log`). Up to `-j N`
//! children run at once; each gets `RAYON_NUM_THREADS = max(1, cores / N)` (unless the
//! caller set it) so that the design's own rayon parallelism (floors, reduction search)
//! does not oversubscribe the machine. `sweep.csv` is rewritten after each finished point
//! (unfinished points have status `pending`), so a long sweep can be watched. Instead of
//! running, [`SweepPlan::job_lines`] gives one shell command line per point (for GNU
//! parallel or a Slurm array) and [`collect`] later builds `sweep.csv` from the point
//! folders those jobs wrote.
//!
//! Errors: a malformed `--vary` (syntax, a count of 0, a non-number in a range, a key that
//! the resolved configuration does not hold, zipped lists of unequal length) is a
//! [`SweepError`] raised before anything is written (exit code 2). A point whose overrides
//! make the configuration invalid, or whose design fails, is recorded in `sweep.csv` with
//! its error and the sweep goes on (exit code 3 at the end).

use crate::cli::{AppError, Console};
use crate::config::{self, ConfigError};
use crate::report::svg::{Dash, Figure, Panel, Scale, Series};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// A sweep specification that cannot be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// A `--vary` argument is malformed.
    #[error("--vary {arg}: {message}")]
    Vary {
        /// The argument as given.
        arg: String,
        /// What is wrong with it.
        message: String,
    },
    /// The combination of `--vary` arguments is impossible.
    #[error("{0}")]
    Combine(String),
    /// The base configuration (with the global `--set` overrides) is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A file or folder cannot be written.
    #[error("cannot write '{path}': {reason}")]
    Io {
        /// Path.
        path: PathBuf,
        /// OS reason.
        reason: String,
    },
}

impl From<SweepError> for AppError {
    fn from(e: SweepError) -> Self {
        Self::BadInput(e.to_string())
    }
}

/// One varied key and its values (TOML value texts, in order).
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// Dotted TOML path, e.g. `uncertainty.d_ms`.
    pub key: String,
    /// The values, each valid as the right-hand side of `--set key=value`.
    pub values: Vec<String>,
}

/// How several [`Vary`]s combine into points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Combine {
    /// Cartesian product; the first key varies slowest.
    Grid,
    /// Lockstep: the i-th point takes the i-th value of every key.
    Zip,
}

/// Splits `text` at the commas that are outside brackets, braces and quotes.
fn split_top_level(text: &str) -> Result<Vec<&str>, String> {
    let mut parts = Vec::new();
    let mut depth = 0i64;
    let mut quote: Option<char> = None;
    let mut escaped = false;
    let mut start = 0;
    for (i, ch) in text.char_indices() {
        if let Some(q) = quote {
            if escaped {
                escaped = false;
            } else if ch == '\\' && q == '"' {
                escaped = true;
            } else if ch == q {
                quote = None;
            }
            continue;
        }
        match ch {
            '"' | '\'' => quote = Some(ch),
            '[' | '{' => depth += 1,
            ']' | '}' => {
                depth -= 1;
                if depth < 0 {
                    return Err(format!("unbalanced '{ch}'"));
                }
            }
            ',' if depth == 0 => {
                parts.push(&text[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    if quote.is_some() {
        return Err("unterminated string".into());
    }
    if depth != 0 {
        return Err("unbalanced brackets".into());
    }
    parts.push(&text[start..]);
    Ok(parts)
}

/// `true` if `v` is a TOML value, or a bare word that `--set` takes as a string.
fn is_value(v: &str) -> bool {
    let bare_word = !v.is_empty()
        && v.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    bare_word || toml::from_str::<toml::Table>(&format!("v = {v}")).is_ok()
}

/// The shortest text that reads back as `x` (a TOML float: `0.2`, `580.0`, `1e-5`), after
/// rounding to 15 significant digits so that `0.1 + 0.1·k` prints as written.
fn float_text(x: f64) -> String {
    let rounded: f64 = format!("{x:.14e}").parse().unwrap_or(x);
    format!("{rounded:?}")
}

/// Values of a range `start:stop:count`.
fn range_values(start: &str, stop: &str, count: &str) -> Result<Vec<String>, String> {
    let count: usize = count.trim().parse().map_err(|_| {
        format!(
            "count must be a whole number >= 1, found '{}'",
            count.trim()
        )
    })?;
    if count == 0 {
        return Err("count must be >= 1, found 0".into());
    }
    let (start, stop) = (start.trim(), stop.trim());
    if let (Ok(a), Ok(b)) = (start.parse::<i64>(), stop.parse::<i64>()) {
        let span = b as i128 - a as i128;
        if count == 1 {
            return Ok(vec![a.to_string()]);
        }
        if span % (count as i128 - 1) == 0 {
            let step = span / (count as i128 - 1);
            return Ok((0..count)
                .map(|i| (a as i128 + step * i as i128).to_string())
                .collect());
        }
    }
    let num = |s: &str, what: &str| -> Result<f64, String> {
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(format!("{what} must be a finite number, found '{s}'")),
        }
    };
    let a = num(start, "start")?;
    let b = num(stop, "stop")?;
    if count == 1 {
        return Ok(vec![float_text(a)]);
    }
    Ok((0..count)
        .map(|i| {
            if i + 1 == count {
                float_text(b)
            } else {
                float_text(a + (b - a) * i as f64 / (count - 1) as f64)
            }
        })
        .collect())
}

impl Vary {
    /// Parses `key.path=start:stop:count` or `key.path=v1,v2,…`.
    ///
    /// A right-hand side with exactly two colons outside quotes and brackets is a range
    /// (start and stop numbers, count a whole number ≥ 1; integer start and stop whose span
    /// the steps divide give integer values, otherwise TOML floats); anything else is a
    /// comma-separated list of TOML values (a bare word is a string, as with `--set`).
    ///
    /// # Errors
    /// [`SweepError::Vary`] naming the argument and the problem.
    pub fn parse(arg: &str) -> Result<Self, SweepError> {
        let err = |message: String| SweepError::Vary {
            arg: arg.to_string(),
            message,
        };
        let (key, rhs) = arg.split_once('=').ok_or_else(|| {
            err("expected key.path=start:stop:count or key.path=v1,v2,...".into())
        })?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
            return Err(err("empty key".into()));
        }
        if key.chars().any(char::is_whitespace) {
            return Err(err(format!("the key '{key}' contains whitespace")));
        }
        let rhs = rhs.trim();
        if rhs.is_empty() {
            return Err(err("no values".into()));
        }
        let structured = rhs.contains(['"', '\'', '[', '{']);
        let colons: Vec<&str> = rhs.split(':').collect();
        let values = if !structured && colons.len() == 3 {
            range_values(colons[0], colons[1], colons[2]).map_err(err)?
        } else if !structured && colons.len() > 1 {
            return Err(err(
                "a range is start:stop:count (three fields separated by ':')".into(),
            ));
        } else {
            let parts = split_top_level(rhs).map_err(err)?;
            let mut values = Vec::with_capacity(parts.len());
            for (i, p) in parts.iter().enumerate() {
                let p = p.trim();
                if p.is_empty() {
                    return Err(err(format!("value {} is empty", i + 1)));
                }
                if !is_value(p) {
                    return Err(err(format!("value {} ('{p}') is not a TOML value", i + 1)));
                }
                values.push(p.to_string());
            }
            values
        };
        Ok(Self {
            key: key.to_string(),
            values,
        })
    }
}

/// The value at the dotted `key` of a TOML table, if any.
pub fn lookup<'a>(table: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.').peekable();
    let mut cur = table;
    while let Some(p) = parts.next() {
        match cur.get(p) {
            None => return None,
            Some(v) if parts.peek().is_none() => return Some(v),
            Some(toml::Value::Table(t)) => cur = t,
            Some(_) => return None,
        }
    }
    None
}

/// `true` if the dotted `key` names a value of the TOML table.
pub fn key_exists(table: &toml::Table, key: &str) -> bool {
    lookup(table, key).is_some()
}

/// The points of a sweep: per point, the `key=value` overrides in `--vary` order.
///
/// # Errors
/// [`SweepError::Combine`] for no keys, a key varied twice, or (with [`Combine::Zip`])
/// value lists of unequal length.
pub fn points(varies: &[Vary], combine: Combine) -> Result<Vec<Vec<String>>, SweepError> {
    if varies.is_empty() {
        return Err(SweepError::Combine(
            "sweep: give at least one --vary key.path=...".into(),
        ));
    }
    for (i, v) in varies.iter().enumerate() {
        if varies[..i].iter().any(|u| u.key == v.key) {
            return Err(SweepError::Combine(format!(
                "--vary: the key '{}' is varied twice",
                v.key
            )));
        }
    }
    match combine {
        Combine::Zip => {
            let n = varies[0].values.len();
            if let Some(v) = varies.iter().find(|v| v.values.len() != n) {
                return Err(SweepError::Combine(format!(
                    "--zip: every --vary needs the same number of values; '{}' has {n}, '{}' has {}",
                    varies[0].key,
                    v.key,
                    v.values.len()
                )));
            }
            Ok((0..n)
                .map(|i| {
                    varies
                        .iter()
                        .map(|v| format!("{}={}", v.key, v.values[i]))
                        .collect()
                })
                .collect())
        }
        Combine::Grid => {
            let mut pts: Vec<Vec<String>> = vec![Vec::new()];
            for v in varies {
                pts = pts
                    .iter()
                    .flat_map(|p| {
                        v.values.iter().map(move |x| {
                            let mut q = p.clone();
                            q.push(format!("{}={x}", v.key));
                            q
                        })
                    })
                    .collect();
            }
            Ok(pts)
        }
    }
}

/// Quotes `s` for a POSIX shell: unchanged if it holds only `[A-Za-z0-9_./=:,+@%-]`,
/// otherwise in single quotes with each `'` written as `'\''`.
pub fn shell_quote(s: &str) -> String {
    let safe = !s.is_empty()
        && s.chars().all(|c| {
            c.is_ascii_alphanumeric()
                || matches!(c, '_' | '.' | '/' | '=' | ':' | ',' | '+' | '@' | '%' | '-')
        });
    if safe {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// A validated sweep, ready to run or to emit as job lines.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// Config file (`None`: the embedded example), absolute.
    pub config: Option<PathBuf>,
    /// Global `--set` overrides, applied before each point's.
    pub global_sets: Vec<String>,
    /// The varied keys, in `--vary` order (the CSV columns after `point`).
    pub keys: Vec<String>,
    /// The points.
    pub points: Vec<Point>,
    /// Output folder of the sweep (holds `sweep.csv` and the point folders), absolute.
    pub out_dir: PathBuf,
    /// `--time-limit` passed to every design.
    pub time_limit: Option<f64>,
    /// Plots and reports per point and `plot_sweep.svg` (off: `--no-plots`, passed on to
    /// every point).
    pub plots: bool,
}

/// One point of a sweep.
#[derive(Debug, Clone)]
pub struct Point {
    /// `point_0001`, ….
    pub name: String,
    /// Its `key=value` overrides, in `--vary` order.
    pub sets: Vec<String>,
    /// Its values (the right-hand sides of `sets`).
    pub values: Vec<String>,
    /// Its output folder.
    pub dir: PathBuf,
    /// Designs its configuration runs (`None` if the configuration is invalid).
    pub designs: Option<Vec<String>>,
    /// The configuration error of its overrides, if any.
    pub config_error: Option<String>,
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Validates the sweep and lists its points; writes nothing.
///
/// Checks that the base configuration with the global overrides is valid, that every
/// `--vary` parses and names a key of the resolved configuration (every default filled),
/// and that the values combine. Each point's configuration is then validated; an invalid
/// one is kept with its error (it becomes a failed row, not a refused sweep).
///
/// # Errors
/// [`SweepError`] (exit code 2).
pub fn plan(
    config: Option<&Path>,
    global_sets: &[String],
    vary_args: &[String],
    combine: Combine,
    out_dir: &Path,
    time_limit: Option<f64>,
) -> Result<SweepPlan, SweepError> {
    let (raw, _) = config::load(config, global_sets)?;
    let text = raw.to_toml().map_err(|e| SweepError::Io {
        path: out_dir.to_path_buf(),
        reason: format!("internal: cannot serialise the configuration: {e}"),
    })?;
    let resolved: toml::Table = toml::from_str(&text).map_err(|e| SweepError::Io {
        path: out_dir.to_path_buf(),
        reason: format!("internal: cannot re-read the configuration: {e}"),
    })?;
    let mut varies = vary_args
        .iter()
        .map(|a| Vary::parse(a))
        .collect::<Result<Vec<_>, _>>()?;
    for (v, a) in varies.iter_mut().zip(vary_args) {
        if lookup(&resolved, &v.key).is_some_and(toml::Value::is_integer) {
            for x in v.values.iter_mut() {
                if x.parse::<i64>().is_ok() {
                    continue;
                }
                match x.parse::<f64>() {
                    Ok(y) if y.is_finite() && y.fract() == 0.0 && y.abs() < 9.0e15 => {
                        *x = format!("{}", y as i64);
                    }
                    _ => {
                        return Err(SweepError::Vary {
                            arg: a.clone(),
                            message: format!(
                                "'{}' is a whole number, found the value {x} (choose start, stop and count so that the steps are whole)",
                                v.key
                            ),
                        })
                    }
                }
            }
        }
        if !key_exists(&resolved, &v.key) {
            return Err(SweepError::Vary {
                arg: a.clone(),
                message: format!(
                    "the configuration has no key '{}' (see `suspmu check` for every key)",
                    v.key
                ),
            });
        }
    }
    if let Some(t) = time_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(SweepError::Combine(format!(
                "--time-limit: expected a positive number of seconds, found {t}"
            )));
        }
    }
    let sets = points(&varies, combine)?;
    let width = sets.len().to_string().len().max(4);
    let out_dir = absolute(out_dir);
    let pts = sets
        .into_iter()
        .enumerate()
        .map(|(i, s)| {
            let name = format!("point_{:0width$}", i + 1);
            let mut all = global_sets.to_vec();
            all.extend(s.iter().cloned());
            let (designs, config_error) = match config::load(config, &all) {
                Ok((_, spec)) => (
                    Some(
                        spec.synthesis
                            .designs
                            .iter()
                            .map(|d| d.name().to_string())
                            .collect(),
                    ),
                    None,
                ),
                Err(e) => (None, Some(e.to_string())),
            };
            let values = s
                .iter()
                .map(|kv| kv.split_once('=').map_or("", |(_, v)| v).to_string())
                .collect();
            Point {
                dir: out_dir.join(&name),
                name,
                sets: s,
                values,
                designs,
                config_error,
            }
        })
        .collect();
    Ok(SweepPlan {
        config: config.map(absolute),
        global_sets: global_sets.to_vec(),
        keys: varies.into_iter().map(|v| v.key).collect(),
        points: pts,
        out_dir,
        time_limit,
        plots: true,
    })
}

impl SweepPlan {
    /// The arguments of `suspmu` that run one point:
    /// `design [CONFIG] --out DIR [--time-limit T] --set … --set …`.
    pub fn design_args(&self, p: &Point) -> Vec<String> {
        let mut a = vec!["design".to_string()];
        if let Some(c) = &self.config {
            a.push(c.display().to_string());
        }
        a.push("--out".into());
        a.push(p.dir.display().to_string());
        if let Some(t) = self.time_limit {
            a.push("--time-limit".into());
            a.push(t.to_string());
        }
        if !self.plots {
            a.push("--no-plots".into());
        }
        for s in self.global_sets.iter().chain(&p.sets) {
            a.push("--set".into());
            a.push(s.clone());
        }
        a
    }

    /// One shell command line per point (`program design CONFIG --out DIR --set …`,
    /// every word quoted with [`shell_quote`]), each ending in a newline.
    pub fn job_lines(&self, program: &str) -> String {
        let mut out = String::new();
        for p in &self.points {
            let mut words = vec![shell_quote(program)];
            words.extend(self.design_args(p).iter().map(|w| shell_quote(w)));
            out.push_str(&words.join(" "));
            out.push('\n');
        }
        out
    }

    /// Names of the designs any point runs, in the order complex, mixed, lqg.
    pub fn design_names(&self) -> Vec<String> {
        ["complex", "mixed", "lqg"]
            .into_iter()
            .filter(|d| {
                *d == "lqg"
                    || self
                        .points
                        .iter()
                        .any(|p| p.designs.as_ref().is_some_and(|v| v.iter().any(|x| x == d)))
            })
            .map(str::to_string)
            .collect()
    }
}

/// Outcome of one point.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PointStatus {
    /// Not run yet.
    Pending,
    /// The design ran (exit code 0).
    Ok,
    /// The design failed numerically (exit code 3; outputs are still written).
    Failed,
    /// The point's configuration is invalid (its overrides), exit code 2.
    Invalid,
    /// The child process could not run, crashed or wrote no readable summary.
    Error,
    /// `--collect`: the point's folder holds no `summary.json` (not run yet, or failed
    /// before writing it).
    Missing,
}

impl PointStatus {
    /// The word in `sweep.csv`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Pending => "pending",
            Self::Ok => "ok",
            Self::Failed => "failed",
            Self::Invalid => "invalid",
            Self::Error => "error",
            Self::Missing => "missing",
        }
    }
}

/// One design's figures read back from a point's `summary.json`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct DesignFigures {
    /// Design status (`target_reached`, `stalled`, …, `ok` for LQG).
    pub status: String,
    /// Peak μ on the design's own structure.
    pub mu_peak: f64,
    /// Peak μ ≤ target.
    pub robust_performance: bool,
    /// Controller order.
    pub controller_order: usize,
    /// The reduced controller, if any.
    #[serde(default)]
    pub reduced: Option<ReducedFigures>,
}

/// The `reduced` entry of a design in `summary.json`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ReducedFigures {
    /// Order of the chosen reduced controller (`None`: none kept robust performance).
    pub order: Option<usize>,
}

#[derive(Deserialize)]
struct SummaryFile {
    designs: BTreeMap<String, DesignFigures>,
    #[serde(default)]
    timings_s: BTreeMap<String, f64>,
}

/// The result of one point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    /// Outcome.
    pub status: PointStatus,
    /// The error, if any (the design's last `error:` line, or the configuration error).
    pub error: String,
    /// Figures per design name.
    pub designs: BTreeMap<String, DesignFigures>,
    /// Wall time of the point [s].
    pub wall_time_s: f64,
}

impl PointResult {
    fn pending() -> Self {
        Self {
            status: PointStatus::Pending,
            error: String::new(),
            designs: BTreeMap::new(),
            wall_time_s: 0.0,
        }
    }
}

/// Reads the `designs` of a `summary.json`.
///
/// # Errors
/// A message if the file is missing or malformed.
pub fn read_summary(path: &Path) -> Result<BTreeMap<String, DesignFigures>, String> {
    read_summary_file(path).map(|s| s.designs)
}

fn read_summary_file(path: &Path) -> Result<SummaryFile, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read '{}': {e}", path.display()))?;
    serde_json::from_str::<SummaryFile>(&text)
        .map_err(|e| format!("malformed '{}': {e}", path.display()))
}

/// `--collect`: builds the results of a sweep whose points were run elsewhere (the
/// `--emit-jobs` lines) from the `summary.json` in each point folder, and writes
/// `sweep.csv`. A point is `ok` when its summary is readable and no design in it has
/// status `failed`, `failed` when one has, `invalid` when its overrides are invalid, and
/// `missing` without a summary; the wall time is the design's own `timings_s.total`.
///
/// # Errors
/// [`SweepError::Io`] if `sweep.csv` cannot be written.
pub fn collect(plan: &SweepPlan) -> Result<Vec<PointResult>, SweepError> {
    let results: Vec<PointResult> = plan
        .points
        .iter()
        .map(|p| {
            let mut r = PointResult::pending();
            if let Some(e) = &p.config_error {
                r.status = PointStatus::Invalid;
                r.error = e.clone();
                return r;
            }
            let path = p.dir.join("summary.json");
            if !path.is_file() {
                r.status = PointStatus::Missing;
                r.error = format!("no {}", path.display());
                return r;
            }
            match read_summary_file(&path) {
                Ok(s) => {
                    let failed: Vec<&str> = s
                        .designs
                        .iter()
                        .filter(|(_, f)| f.status == "failed")
                        .map(|(n, _)| n.as_str())
                        .collect();
                    r.status = if failed.is_empty() {
                        PointStatus::Ok
                    } else {
                        r.error = format!("failed designs: {}", failed.join(", "));
                        PointStatus::Failed
                    };
                    r.wall_time_s = s.timings_s.get("total").copied().unwrap_or(0.0);
                    r.designs = s.designs;
                }
                Err(e) => {
                    r.status = PointStatus::Error;
                    r.error = e;
                }
            }
            r
        })
        .collect();
    std::fs::create_dir_all(&plan.out_dir).map_err(|e| io_error(&plan.out_dir, e))?;
    save_csv(plan, &results)?;
    Ok(results)
}

/// The last `error: …` line of a log (without the prefix).
fn last_error_line(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).ok()?;
    text.lines()
        .rev()
        .find_map(|l| l.strip_prefix("error: "))
        .map(str::to_string)
}

/// Writes `sweep.csv`: `point`, the varied keys, `status`, `error`, per design
/// `<d>_status,<d>_mu_peak,<d>_robust_performance,<d>_controller_order,<d>_reduced_order`,
/// `wall_time_s` and `dir`. Missing figures are empty fields.
///
/// # Errors
/// The writer's I/O error.
pub fn write_csv(
    w: impl std::io::Write,
    plan: &SweepPlan,
    results: &[PointResult],
) -> std::io::Result<()> {
    let designs = plan.design_names();
    let mut wr = csv::Writer::from_writer(w);
    let mut header = vec!["point".to_string()];
    header.extend(plan.keys.iter().cloned());
    header.push("status".into());
    header.push("error".into());
    for d in &designs {
        for f in [
            "status",
            "mu_peak",
            "robust_performance",
            "controller_order",
            "reduced_order",
        ] {
            header.push(format!("{d}_{f}"));
        }
    }
    header.push("wall_time_s".into());
    header.push("dir".into());
    wr.write_record(&header)?;
    for (p, r) in plan.points.iter().zip(results) {
        let mut row = vec![p.name.clone()];
        row.extend(p.values.iter().cloned());
        row.push(r.status.name().into());
        row.push(r.error.clone());
        for d in &designs {
            match r.designs.get(d) {
                Some(f) => {
                    row.push(f.status.clone());
                    row.push(crate::report::format_number(f.mu_peak));
                    row.push(f.robust_performance.to_string());
                    row.push(f.controller_order.to_string());
                    row.push(
                        f.reduced
                            .as_ref()
                            .and_then(|x| x.order)
                            .map_or(String::new(), |o| o.to_string()),
                    );
                }
                None => row.extend(std::iter::repeat_n(String::new(), 5)),
            }
        }
        row.push(if r.status == PointStatus::Pending {
            String::new()
        } else {
            format!("{:.3}", r.wall_time_s)
        });
        row.push(p.dir.display().to_string());
        wr.write_record(&row)?;
    }
    wr.flush()
}

/// The sweep's figure: peak μ of each design (one panel per design) against the first
/// varied key, one line per combination of the other keys' values (in `--vary` order;
/// with `--zip` all keys move together, so one line). Failed points are gaps. `None` when
/// the first key's values are not numbers (e.g. a list of design names).
pub fn sweep_figure(plan: &SweepPlan, results: &[PointResult]) -> Option<Figure> {
    let key = plan.keys.first()?;
    let x: Vec<f64> = plan
        .points
        .iter()
        .map(|p| p.values.first().and_then(|v| v.parse::<f64>().ok()))
        .collect::<Option<_>>()?;
    let others = |p: &Point| -> String {
        plan.keys
            .iter()
            .zip(&p.values)
            .skip(1)
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut lines: Vec<String> = Vec::new();
    for p in &plan.points {
        let l = others(p);
        if !lines.contains(&l) {
            lines.push(l);
        }
    }
    let mut panels = Vec::new();
    for d in plan.design_names() {
        let mut panel = Panel::new(
            &format!("{d}: peak μ"),
            key,
            "peak μ (certified upper bound)",
            Scale::Linear,
            Scale::Linear,
        );
        for (k, line) in lines.iter().enumerate() {
            let points = plan
                .points
                .iter()
                .zip(results)
                .zip(&x)
                .filter(|((p, _), _)| &others(p) == line)
                .map(|((_, r), &xv)| {
                    let mu = r
                        .designs
                        .get(&d)
                        .filter(|_| r.status == PointStatus::Ok)
                        .map_or(f64::NAN, |f| f.mu_peak);
                    (xv, mu)
                })
                .collect();
            panel.series.push(Series {
                name: if line.is_empty() {
                    d.clone()
                } else {
                    line.clone()
                },
                points,
                color: k,
                dash: Dash::Solid,
                markers: true,
            });
        }
        panel.reference.push((1.0, "μ = 1".into()));
        panels.push(panel);
    }
    Some(Figure {
        id: "plot-sweep".into(),
        title: format!("Sweep over {}", plan.keys.join(" × ")),
        columns: panels.len().clamp(1, 3),
        shared_legend: true,
        panels,
    })
}

/// How a sweep is run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The `suspmu` executable run per point.
    pub program: PathBuf,
    /// Points run at once (≥ 1).
    pub jobs: usize,
    /// Cores of the machine (sets each child's rayon threads to `max(1, cores / jobs)`).
    pub cores: usize,
    /// Show a progress bar on a terminal.
    pub progress: bool,
}

fn io_error(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

fn save_csv(plan: &SweepPlan, results: &[PointResult]) -> Result<(), SweepError> {
    let path = plan.out_dir.join("sweep.csv");
    let mut bytes = Vec::new();
    write_csv(&mut bytes, plan, results).map_err(|e| io_error(&path, e))?;
    crate::report::atomic_write(&path, &bytes).map_err(|e| io_error(&path, e))
}

/// Runs one point in a child process, stderr to `DIR/design.log`.
fn run_point(plan: &SweepPlan, p: &Point, opts: &RunOptions) -> PointResult {
    let start = Instant::now();
    let done = |status, error: String, designs| PointResult {
        status,
        error,
        designs,
        wall_time_s: start.elapsed().as_secs_f64(),
    };
    if let Some(e) = &p.config_error {
        return done(PointStatus::Invalid, e.clone(), BTreeMap::new());
    }
    if let Err(e) = std::fs::create_dir_all(&p.dir) {
        return done(
            PointStatus::Error,
            format!("cannot create '{}': {e}", p.dir.display()),
            BTreeMap::new(),
        );
    }
    let log_path = p.dir.join("design.log");
    let log = match std::fs::File::create(&log_path) {
        Ok(f) => f,
        Err(e) => {
            return done(
                PointStatus::Error,
                format!("cannot create '{}': {e}", log_path.display()),
                BTreeMap::new(),
            )
        }
    };
    let mut cmd = Command::new(&opts.program);
    cmd.args(plan.design_args(p))
        .arg("--no-progress")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(log);
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        let threads = (opts.cores / opts.jobs.max(1)).max(1);
        cmd.env("RAYON_NUM_THREADS", threads.to_string());
    }
    let status = match cmd.status() {
        Ok(s) => s,
        Err(e) => {
            return done(
                PointStatus::Error,
                format!("cannot run '{}': {e}", opts.program.display()),
                BTreeMap::new(),
            )
        }
    };
    let summary = p.dir.join("summary.json");
    let logged = || last_error_line(&log_path);
    match status.code() {
        Some(0) => match read_summary(&summary) {
            Ok(d) => done(PointStatus::Ok, String::new(), d),
            Err(e) => done(PointStatus::Error, e, BTreeMap::new()),
        },
        Some(3) => done(
            PointStatus::Failed,
            logged().unwrap_or_else(|| "design failed (exit code 3)".into()),
            read_summary(&summary).unwrap_or_default(),
        ),
        Some(2) => done(
            PointStatus::Invalid,
            logged().unwrap_or_else(|| "bad input (exit code 2)".into()),
            BTreeMap::new(),
        ),
        Some(c) => done(
            PointStatus::Error,
            logged().unwrap_or_else(|| format!("exit code {c}")),
            BTreeMap::new(),
        ),
        None => done(
            PointStatus::Error,
            format!("killed by a signal (see {})", log_path.display()),
            BTreeMap::new(),
        ),
    }
}

fn point_line(plan: &SweepPlan, p: &Point, r: &PointResult) -> String {
    let mut s = format!("{} ({}): {}", p.name, p.sets.join(", "), r.status.name());
    for d in plan.design_names() {
        if let Some(f) = r.designs.get(&d) {
            s.push_str(&format!(", {d} mu {:.4}", f.mu_peak));
        }
    }
    if !r.error.is_empty() {
        s.push_str(&format!(" — {}", r.error));
    }
    s.push_str(&format!(" [{:.1} s]", r.wall_time_s));
    s
}

/// Runs every point (up to `opts.jobs` at once) and writes `OUT/sweep.csv`.
///
/// Returns the results in point order. A point that fails is recorded and the sweep goes
/// on.
///
/// # Errors
/// [`SweepError::Io`] if the output folder or `sweep.csv` cannot be written.
pub fn run(
    plan: &SweepPlan,
    opts: &RunOptions,
    console: &Console,
) -> Result<Vec<PointResult>, SweepError> {
    std::fs::create_dir_all(&plan.out_dir).map_err(|e| io_error(&plan.out_dir, e))?;
    let n = plan.points.len();
    let results = Mutex::new(vec![PointResult::pending(); n]);
    save_csv(plan, &results.lock().expect("sweep results lock poisoned"))?;
    let jobs = opts.jobs.clamp(1, n.max(1));
    console.line(&format!(
        "sweep: {n} points, {jobs} at a time ({} rayon threads each) into {}",
        (opts.cores / jobs).max(1),
        plan.out_dir.display()
    ));
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(n as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} points, eta {eta} {msg}",
        ) {
            b.set_style(style);
        }
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let next = AtomicUsize::new(0);
    let failures = AtomicUsize::new(0);
    let write_error: Mutex<Option<SweepError>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= n {
                    break;
                }
                let p = &plan.points[i];
                let r = run_point(plan, p, opts);
                if r.status != PointStatus::Ok {
                    failures.fetch_add(1, Ordering::SeqCst);
                }
                let line = point_line(plan, p, &r);
                let mut all = results.lock().expect("sweep results lock poisoned");
                all[i] = r;
                if let Err(e) = save_csv(plan, &all) {
                    *write_error.lock().expect("sweep error lock poisoned") = Some(e);
                }
                drop(all);
                bar.suspend(|| console.line(&line));
                bar.set_message(format!("{} failed", failures.load(Ordering::SeqCst)));
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = write_error.into_inner().expect("sweep error lock poisoned") {
        return Err(e);
    }
    let results = results.into_inner().expect("sweep results lock poisoned");
    save_csv(plan, &results)?;
    Ok(results)
}

/// `suspmu sweep`: plans the sweep, then writes the job lines (`emit_jobs`), collects the
/// results of points run elsewhere (`collect_only`, see [`collect`]) or runs it; then,
/// unless `plan.plots` is off, draws `plot_sweep.svg` ([`sweep_figure`]).
///
/// # Errors
/// [`AppError::BadInput`] for a bad specification or an unwritable output (nothing is
/// written); [`AppError::Failed`] (exit code 3) if any point failed.
pub fn sweep_command(
    plan: &SweepPlan,
    emit_jobs: Option<&Path>,
    program: &Path,
    jobs: Option<usize>,
    collect_only: bool,
    progress: bool,
    console: &Console,
) -> Result<(), AppError> {
    if let Some(file) = emit_jobs {
        let text = plan.job_lines(&program.display().to_string());
        crate::report::atomic_write(file, text.as_bytes())?;
        console.line(&format!(
            "wrote {} command lines to {} (run with `parallel < {}` or as a Slurm array)",
            plan.points.len(),
            file.display(),
            file.display()
        ));
        return Ok(());
    }
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    if jobs == Some(0) {
        return Err(AppError::BadInput("-j/--jobs must be >= 1".into()));
    }
    let results = if collect_only {
        collect(plan)?
    } else {
        let opts = RunOptions {
            program: program.to_path_buf(),
            jobs: jobs.unwrap_or(cores),
            cores,
            progress,
        };
        run(plan, &opts, console)?
    };
    if plan.plots {
        if let Some(fig) = sweep_figure(plan, &results) {
            crate::report::atomic_write(
                &plan.out_dir.join("plot_sweep.svg"),
                fig.to_svg().as_bytes(),
            )?;
        }
    }
    let failed = results
        .iter()
        .filter(|r| r.status != PointStatus::Ok)
        .count();
    let csv = plan.out_dir.join("sweep.csv");
    console.line(&format!(
        "wrote {} ({} points, {failed} failed)",
        csv.display(),
        results.len()
    ));
    if failed > 0 {
        return Err(AppError::Failed(format!(
            "{failed} of {} sweep points failed (see {})",
            results.len(),
            csv.display()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vary(a: &str) -> Vary {
        Vary::parse(a).unwrap()
    }

    #[test]
    fn no_plots_reaches_every_point() {
        let dir = tempfile::tempdir().unwrap();
        let mut plan = plan(
            None,
            &[],
            &["vehicle.m_s=500.0,600.0".to_string()],
            Combine::Grid,
            dir.path(),
            None,
        )
        .unwrap();
        assert!(!plan
            .design_args(&plan.points[0])
            .contains(&"--no-plots".to_string()));
        plan.plots = false;
        assert!(plan
            .design_args(&plan.points[1])
            .contains(&"--no-plots".to_string()));
    }

    #[test]
    fn linear_range_values() {
        let v = vary("uncertainty.d_ms=0.1:0.3:3");
        assert_eq!(v.key, "uncertainty.d_ms");
        assert_eq!(v.values, ["0.1", "0.2", "0.3"]);
        let v = vary("vehicle.m_s = 500:600.5:2");
        assert_eq!(v.values, ["500.0", "600.5"]);
        let v = vary("x=-1e-3:1e-3:5");
        let xs: Vec<f64> = v.values.iter().map(|s| s.parse().unwrap()).collect();
        for (i, x) in xs.iter().enumerate() {
            let want = -1e-3 + 2e-3 * i as f64 / 4.0;
            assert!(
                (x - want).abs() <= 4.0 * f64::EPSILON * 1e-3,
                "{x} vs {want}"
            );
        }
        assert_eq!(v.values[4], "0.001");
        assert_eq!(vary("x=2:2:1").values, ["2"]);
        assert_eq!(vary("x=0.5:9:1").values, ["0.5"]);
    }

    #[test]
    fn integer_ranges_stay_integers_when_the_steps_divide() {
        assert_eq!(vary("s.max_iterations=1:7:4").values, ["1", "3", "5", "7"]);
        assert_eq!(vary("a=10:0:3").values, ["10", "5", "0"]);
        assert_eq!(vary("a=0:1:3").values, ["0.0", "0.5", "1.0"]);
    }

    #[test]
    fn every_range_value_is_toml_and_reads_back() {
        for v in [vary("a=0.1:1e5:7"), vary("a=-3:4:5"), vary("a=1e-9:2e-9:4")] {
            for s in &v.values {
                let t: toml::Table = toml::from_str(&format!("v = {s}")).unwrap();
                let x = t["v"].as_float().or(t["v"].as_integer().map(|i| i as f64));
                assert!(x.is_some(), "{s}");
            }
        }
    }

    #[test]
    fn lists_split_at_top_level_commas_only() {
        let v = vary(r#"synthesis.designs=["complex"],["complex","mixed"]"#);
        assert_eq!(v.values, [r#"["complex"]"#, r#"["complex","mixed"]"#]);
        let v = vary(r#"k="a,b", 'c', { gain = 1.0, zeros = [-2.0, -3.0] }"#);
        assert_eq!(v.values.len(), 3);
        assert_eq!(v.values[0], r#""a,b""#);
        assert_eq!(vary("weights.accel_unit=g,si").values, ["g", "si"]);
        assert_eq!(vary("a=1, 2.5 ,3").values, ["1", "2.5", "3"]);
    }

    #[test]
    fn malformed_specs_are_refused() {
        for bad in [
            "novalue",
            "=1,2",
            "a..b=1",
            "a=",
            "a=1:2",
            "a=1:2:0",
            "a=1:2:x",
            "a=x:2:3",
            "a=1:inf:3",
            "a=1:2:3:4",
            "a=1,,2",
            "a=[1,2",
            "a=\"x",
            "a=1 2",
        ] {
            assert!(
                matches!(Vary::parse(bad), Err(SweepError::Vary { .. })),
                "{bad} accepted"
            );
        }
    }

    #[test]
    fn grid_is_the_cartesian_product_first_key_slowest() {
        let p = points(&[vary("a=1,2"), vary("b=x,y,z")], Combine::Grid).unwrap();
        assert_eq!(p.len(), 6);
        assert_eq!(p[0], ["a=1", "b=x"]);
        assert_eq!(p[2], ["a=1", "b=z"]);
        assert_eq!(p[3], ["a=2", "b=x"]);
        assert_eq!(p[5], ["a=2", "b=z"]);
    }

    #[test]
    fn zip_is_lockstep_and_needs_equal_lengths() {
        let p = points(&[vary("a=1,2,3"), vary("b=4:6:3")], Combine::Zip).unwrap();
        assert_eq!(p, [["a=1", "b=4"], ["a=2", "b=5"], ["a=3", "b=6"]]);
        assert!(matches!(
            points(&[vary("a=1,2"), vary("b=1,2,3")], Combine::Zip),
            Err(SweepError::Combine(_))
        ));
        assert!(matches!(
            points(&[vary("a=1,2"), vary("a=3")], Combine::Grid),
            Err(SweepError::Combine(_))
        ));
        assert!(matches!(
            points(&[], Combine::Grid),
            Err(SweepError::Combine(_))
        ));
    }

    #[test]
    fn keys_are_looked_up_in_the_resolved_config() {
        let t: toml::Table =
            toml::from_str("version = 1\n[vehicle]\nm_s = 1.0\n[weights]\nw_p1 = { gain = 1.0 }")
                .unwrap();
        assert!(key_exists(&t, "vehicle.m_s"));
        assert!(key_exists(&t, "weights.w_p1"));
        assert!(key_exists(&t, "weights.w_p1.gain"));
        assert!(!key_exists(&t, "vehicle.mass"));
        assert!(!key_exists(&t, "vehicle.m_s.x"));
        assert!(!key_exists(&t, "nosuch.m_s"));
    }

    #[test]
    fn plan_types_values_validates_points_and_writes_nothing() {
        let out = std::env::temp_dir().join(format!("suspmu_sweep_plan_{}", std::process::id()));
        let args = [
            "synthesis.max_iterations=2.0:6:3".to_string(),
            "vehicle.m_s=100,-1".to_string(),
        ];
        let sets = ["reduction.max_order=2".to_string()];
        let p = plan(None, &sets, &args, Combine::Grid, &out, Some(5.0)).unwrap();
        assert!(!out.exists());
        assert_eq!(p.keys, ["synthesis.max_iterations", "vehicle.m_s"]);
        assert_eq!(p.points.len(), 6);
        let got: Vec<(&str, &str, bool)> = p
            .points
            .iter()
            .map(|q| {
                (
                    q.values[0].as_str(),
                    q.values[1].as_str(),
                    q.config_error.is_none(),
                )
            })
            .collect();
        assert_eq!(
            got,
            [
                ("2", "100", true),
                ("2", "-1", false),
                ("4", "100", true),
                ("4", "-1", false),
                ("6", "100", true),
                ("6", "-1", false)
            ]
        );
        assert_eq!(p.points[5].name, "point_0006");
        assert_eq!(
            p.points[5].dir,
            std::path::absolute(&out).unwrap().join("point_0006")
        );
        let a = p.design_args(&p.points[2]);
        let tail: Vec<&str> = a[a.len() - 6..].iter().map(String::as_str).collect();
        assert_eq!(
            tail,
            [
                "--set",
                "reduction.max_order=2",
                "--set",
                "synthesis.max_iterations=4",
                "--set",
                "vehicle.m_s=100"
            ]
        );
        assert!(a.windows(2).any(|w| w == ["--time-limit", "5"]));
        assert_eq!(p.design_names(), ["complex", "mixed", "lqg"]);
        for bad in [
            "synthesis.max_iterations=1:4:3",
            "vehicle.nosuch=1",
            "version.x=1",
        ] {
            let r = plan(None, &[], &[bad.to_string()], Combine::Grid, &out, None);
            assert!(matches!(r, Err(SweepError::Vary { .. })), "{bad}: {r:?}");
        }
        let r = plan(
            None,
            &["vehicle.m_s=-1".to_string()],
            &args,
            Combine::Grid,
            &out,
            None,
        );
        assert!(matches!(r, Err(SweepError::Config(_))));
        assert!(!out.exists());
    }

    #[test]
    fn shell_quote_round_trips_through_sh() {
        let words = [
            "plain",
            "synthesis.designs=[\"complex\"]",
            "it's",
            "a b\tc",
            "$HOME `x` \\ ;|&",
            "",
            "/tmp/dir/point_0001",
        ];
        for w in words {
            let out = std::process::Command::new("sh")
                .arg("-c")
                .arg(format!("printf %s {}", shell_quote(w)))
                .output()
                .unwrap();
            assert_eq!(String::from_utf8(out.stdout).unwrap(), w);
        }
        assert_eq!(shell_quote("vehicle.m_s=580.0"), "vehicle.m_s=580.0");
    }
}
