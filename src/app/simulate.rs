//! `suspmu simulate`: the bump and the sampled vehicles on the flexible half-car.
//!
//! The flexible half-car `G` ([`vehicle::flexible`], the paper's Fig. 2) with the
//! actuators of the spec in front of its force inputs ([`plant::actuated_vehicle`]) is
//! closed by each design's controller (`u = K [acc_f, acc_r]`; the passive vehicle has
//! `u = 0`). The controller was designed on the rigid model: the flexible body is the
//! unmodelled dynamics it must tolerate (paper §5, Fig. 7).
//!
//! * [`bump_run`]: [`sim::bump::bump_run`] of the spec's bump on the nominal vehicle;
//! * [`sampled_vehicles`]: [`sim::sampled::sampled_vehicles`] over vehicles perturbed in
//!   the spec's uncertainty box;
//! * [`load_controllers`]: the controllers that `suspmu design` wrote.

pub use crate::app::plants::{actuated_flexible, sampled_vehicles};
use crate::config::Spec;
use crate::io::system_json::{parse_system, InputError};
use crate::io::Table;
use crate::lti::StateSpace;
use crate::sim;
use crate::sim::bump::{BumpRun, DesignRun, RunStatus, SimulateError, BUMP_SIGNALS};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Failures of reading the controllers of a design folder.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The folder holds no controller file.
    #[error(
        "no controller_<design>.json in '{}': run `suspmu design` first (or pass --design)",
        dir.display()
    )]
    NoDesign {
        /// The folder searched.
        dir: PathBuf,
    },
    /// A file cannot be read.
    #[error("cannot read '{}': {source}", path.display())]
    Read {
        /// The file or folder.
        path: PathBuf,
        /// OS error.
        #[source]
        source: std::io::Error,
    },
    /// A controller file is malformed.
    #[error(transparent)]
    Json(#[from] InputError),
}

/// Fewest time steps across the bump (`bump_length / speed / dt`) below which `simulate`
/// warns: a cosine bump sampled at fewer than 10 points misses its peak response by
/// several per cent.
pub const MIN_BUMP_STEPS: f64 = 10.0;

/// [`sim::bump::bump_run`] on the spec's nominal flexible vehicle with `spec.simulation`.
///
/// # Errors
/// As [`sim::bump::bump_run`], and [`SimulateError::Vehicle`] or [`SimulateError::Plant`]
/// if the vehicle cannot be built.
pub fn bump_run(
    spec: &Spec,
    controllers: &[(String, StateSpace)],
) -> Result<BumpRun, SimulateError> {
    let car = spec.vehicle;
    let g = actuated_flexible(spec, &car)?;
    let s = &spec.simulation;
    let bump = sim::bump::BumpSpec {
        bump_height: s.bump_height,
        bump_length: s.bump_length,
        speed: s.speed,
        dt: s.dt,
        duration: s.duration,
    };
    sim::bump::bump_run(&g, car.l_f + car.l_r, &bump, controllers)
}

/// `bump.csv`: `time_s, w_f, w_r`, then `<design>_<signal>` for every simulated design
/// and every one of [`BUMP_SIGNALS`].
pub fn bump_table(run: &BumpRun) -> Table {
    let mut header = vec!["time_s".to_string(), "w_f".into(), "w_r".into()];
    let simulated: Vec<&DesignRun> = run.designs.iter().filter(|d| d.outputs.is_some()).collect();
    for d in &simulated {
        header.extend(BUMP_SIGNALS.iter().map(|s| format!("{}_{s}", d.name)));
    }
    let rows = (0..run.time.len())
        .map(|k| {
            let mut row = vec![run.time[k], run.w_f[k], run.w_r[k]];
            for d in &simulated {
                if let Some(y) = &d.outputs {
                    row.extend(y.row(k).iter().copied());
                }
            }
            row
        })
        .collect();
    Table { header, rows }
}

/// Which controller files [`load_controllers`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerChoice {
    /// `controller_<design>_reduced.json`, or `controller_<design>.json` for a design
    /// without a reduced controller (e.g. one that is never reduced).
    Reduced,
    /// `controller_<design>.json` only.
    Full,
}

/// The controllers written by `suspmu design` into `dir`, sorted by design name: every
/// `controller_<design>.json` / `controller_<design>_reduced.json` read through
/// [`SystemJson`], the reduced file preferred with [`ControllerChoice::Reduced`].
///
/// # Errors
/// [`LoadError::Read`] if the folder or a file cannot be read;
/// [`LoadError::NoDesign`] if it holds no controller file (the message says to run
/// `suspmu design` first); [`LoadError::Json`] for a malformed file.
pub fn load_controllers(
    dir: &Path,
    choice: ControllerChoice,
) -> Result<Vec<(String, StateSpace)>, LoadError> {
    let read_err = |path: &Path, e: std::io::Error| LoadError::Read {
        path: path.to_path_buf(),
        source: e,
    };
    let entries = std::fs::read_dir(dir).map_err(|e| read_err(dir, e))?;
    let mut full: BTreeMap<String, PathBuf> = BTreeMap::new();
    let mut reduced: BTreeMap<String, PathBuf> = BTreeMap::new();
    for entry in entries {
        let entry = entry.map_err(|e| read_err(dir, e))?;
        let file = entry.file_name().to_string_lossy().into_owned();
        // The discrete-time twins (`controller_<design>[_reduced]_discrete.json`) are for
        // ECUs, not for the continuous-time simulation.
        let Some(stem) = file
            .strip_prefix("controller_")
            .and_then(|s| s.strip_suffix(".json"))
            .filter(|s| !s.ends_with("_discrete"))
        else {
            continue;
        };
        match stem.strip_suffix("_reduced") {
            Some(design) if !design.is_empty() => {
                reduced.insert(design.to_string(), entry.path());
            }
            _ if !stem.is_empty() => {
                full.insert(stem.to_string(), entry.path());
            }
            _ => {}
        }
    }
    let mut chosen: BTreeMap<String, PathBuf> = full.clone();
    if choice == ControllerChoice::Reduced {
        chosen.extend(reduced);
    }
    if chosen.is_empty() {
        return Err(LoadError::NoDesign {
            dir: dir.to_path_buf(),
        });
    }
    chosen
        .into_iter()
        .map(|(name, path)| {
            let text = std::fs::read_to_string(&path).map_err(|e| read_err(&path, e))?;
            let source = path.display().to_string();
            let sys = parse_system(&text, &source)?.sys;
            Ok((name, sys))
        })
        .collect()
}

/// `suspmu simulate`: loads the controllers in `from` (reduced ones unless `full`), runs
/// the bump and the sampled vehicles, and writes `bump.csv`, `bump_summary.json` and
/// `robustness.json` into `out`.
///
/// # Errors
/// [`crate::app::AppError::BadInput`] for a folder without a design or unreadable files,
/// [`crate::app::AppError::Failed`] if the simulation fails.
pub fn run_simulation(
    spec: &Spec,
    from: &Path,
    out: &Path,
    full: bool,
    console: &crate::app::Console,
    control: &crate::app::kernels::KernelRun,
) -> Result<(), crate::app::AppError> {
    use crate::app::AppError;
    let choice = if full {
        ControllerChoice::Full
    } else {
        ControllerChoice::Reduced
    };
    let ctrls = load_controllers(from, choice)?;
    let sim = &spec.simulation;
    let bump_steps = sim.bump_length / sim.speed / sim.dt;
    if bump_steps < MIN_BUMP_STEPS {
        console.line(&format!(
            "warning: simulation.dt = {} s samples the {:.3} s bump (bump_length / speed) at {:.1} steps, fewer than {MIN_BUMP_STEPS}: peaks and settling times are off; use dt <= {:.2e} s",
            sim.dt,
            sim.bump_length / sim.speed,
            bump_steps,
            sim.bump_length / sim.speed / MIN_BUMP_STEPS
        ));
    }
    let run = bump_run(spec, &ctrls)?;
    let bar = crate::app::console::progress_bar(
        control.progress,
        (sim.samples + crate::sim::sampled::VERTICES) as u64,
    );
    bar.set_message("sampled flexible vehicles");
    let robustness = sampled_vehicles(spec, &ctrls, control.deadline, &|| bar.inc(1));
    bar.finish_and_clear();
    let robustness = robustness?;
    crate::io::ensure_dir(out)?;
    bump_table(&run).write(out, "bump.csv")?;
    crate::io::write_json(out, "bump_summary.json", &run.summary())?;
    crate::io::write_json(out, "robustness.json", &robustness)?;
    let mut unstable = Vec::new();
    for d in &run.designs {
        console.line(&format!("bump: {}: {:?}", d.name, d.status));
        if d.status != RunStatus::Simulated {
            unstable.push(format!(
                "{} ({:?}, largest closed-loop pole real part {:.3e})",
                d.name, d.status, d.max_real_part
            ));
            if d.name.starts_with("lqg") {
                console.line(&format!(
                    "{}: LQG is designed on the rigid model and has no robustness guarantee against the unmodelled bending modes of the flexible body, which it can destabilise; the mu designs cover them by W_R",
                    d.name
                ));
            }
        }
    }
    for (name, r) in &robustness.designs {
        console.line(&format!(
            "sampled vehicles: {name}: {:.1} % of {} stable",
            100.0 * r.fraction_stable,
            robustness.samples
        ));
    }
    console.line(&format!("wrote {}", out.display()));
    if !unstable.is_empty() {
        return Err(AppError::Failed(format!(
            "the flexible vehicle is not stable with: {}; the other designs were simulated",
            unstable.join(", ")
        )));
    }
    Ok(())
}
