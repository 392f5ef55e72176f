//! A validated sweep: the points, their output folders and their command lines.

use super::*;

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
