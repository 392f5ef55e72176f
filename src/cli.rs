//! Command-line interface: raw clap arguments, resolved and dispatched into the commands
//! of [`crate::app`] (exit codes: [`crate::app::error`]).

use crate::app::{AppError, Console};
use crate::config::{self, DesignMethod};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Robust active-suspension controller design (complex and mixed μ synthesis).
#[derive(Debug, Parser)]
#[command(name = "suspmu", version, about, long_about = None)]
pub struct Cli {
    /// Output folder of design/simulate (default: out/<config stem>/); output file of the
    /// kernels hinfsyn, mu, reduce and c2d.
    #[arg(long, global = true, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override a config value: key.path=value (value in TOML syntax). Repeatable.
    #[arg(long = "set", global = true, value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print nothing but errors on stderr.
    #[arg(long, global = true)]
    pub quiet: bool,
    /// Hide progress bars (they are hidden anyway when stderr is not a terminal).
    #[arg(long, global = true)]
    pub no_progress: bool,
    /// design, simulate and sweep write no SVG plots and no report.html (sweep: also none
    /// in its points).
    #[arg(long, global = true)]
    pub no_plots: bool,
    /// design and simulate wait for another run writing the same output folder to end
    /// (default: stop with exit code 2 naming it).
    #[arg(long, global = true)]
    pub wait: bool,
    /// Wall-time budget of the command in seconds (sweep: of each point's design). design
    /// and musyn stop iterating in time for their final analyses and write the best result
    /// so far with status `time_limit`; mu sweeps and simulate stop at the limit with exit
    /// code 3, mu on one matrix prints the bounds found so far (still proven, with
    /// `"time_limit_reached": true`), hinfsyn ends its bisection (status `time_limit`);
    /// reduce and c2d always finish their one dense computation.
    #[arg(long, global = true, value_name = "SECONDS")]
    pub time_limit: Option<f64>,
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// Which designs `design` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Complex μ synthesis (D–K).
    Complex,
    /// Mixed μ synthesis (D,G–K).
    Mixed,
    /// Every design the config names.
    All,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Build the models and plants, run the designs and write all outputs.
    Design(DesignArgs),
    /// Simulate the flexible vehicle over a bump with the designed controllers.
    Simulate(SimulateArgs),
    /// Redraw the SVG plots and report.html of an output folder from its files.
    ///
    /// Reads summary.json, manifest.toml, the CSV tables, bump_summary.json and
    /// robustness.json that design and simulate wrote in DIR (default: --out, else
    /// out/gaspar2003/) and rewrites plot_*.svg and report.html there.
    Report {
        /// Output folder of a design or simulation.
        dir: Option<PathBuf>,
    },
    /// Validate a config and print it with every default filled.
    Check {
        /// Config file (default: the embedded paper example).
        config: Option<PathBuf>,
    },
    /// H-infinity synthesis on a plant (JSON system format): gamma and controller as JSON.
    ///
    /// The plant holds a, b, c, d, n_meas and n_ctrl (the last n_ctrl inputs are u, the
    /// last n_meas outputs are y; u = K y). Prints gamma, its bracket, the controller, the
    /// independently computed closed-loop H-infinity norm, the Riccati residuals and the
    /// status; --out FILE also writes the controller in the system format.
    Hinfsyn(HinfsynArgs),
    /// Structured singular value bounds of a matrix (JSON), or a frequency sweep (CSV).
    ///
    /// MATRIX.json holds re, im (row-major) and blocks; prints upper and lower bounds, the
    /// D,G certificate, the destabilising delta and the status. With --system SYS.json
    /// (and --controller K.json to close a plant's loop first) sweeps the stable system
    /// and prints the CSV omega_rad_s,mu_upper,mu_lower. --out FILE writes the result to
    /// FILE instead of stdout.
    Mu(MuArgs),
    /// Reduce a system's order: Hankel singular values, error bounds and model as JSON.
    ///
    /// Balanced truncation or optimal Hankel-norm approximation of the stable part (an
    /// antistable part is kept exactly); prints the Hankel singular values, the a-priori
    /// error bound, the actual H-infinity error and the reduced model; --out FILE also
    /// writes the reduced system in the system format.
    Reduce(ReduceArgs),
    /// Discrete-time equivalent of a system (JSON system format) by the Tustin transform.
    ///
    /// s = c (z - 1)/(z + 1) with c = 2/T, or c = W/tan(W T/2) with --prewarp W (the
    /// response is then exact at W rad/s; W = 0 means no prewarping, as in MATLAB's c2d).
    /// Prints the discrete system in the system format plus "ts" and "method": "tustin";
    /// --out FILE writes it to FILE instead of stdout.
    C2d(C2dArgs),
    /// Complex (D-K) or mixed (D,G-K) mu synthesis on any uncertain plant (JSON).
    ///
    /// PLANT.json holds a, b, c, d, n_meas, n_ctrl and blocks (uncertainty blocks first,
    /// the full performance block last). Streams the iteration table and writes into DIR
    /// (--out, default out/musyn-<plant stem>/) controller.json, controller_reduced.json
    /// (with --reduce), iterations.csv, mu.csv and summary.json.
    Musyn(MusynCliArgs),
    /// Run the design over a grid (or a zipped list) of config values.
    ///
    /// Each --vary key.path=start:stop:count (linear spacing) or key.path=v1,v2,... (TOML
    /// values) adds a dimension; every point runs `suspmu design` with those --set
    /// overrides (after the global --set ones) into OUT/point_0001/ ... (OUT: --out, default
    /// out/<config stem>-sweep/) and OUT/sweep.csv gets one row per point. A failed point is
    /// recorded and the sweep goes on (exit code 3 at the end); a malformed --vary is exit
    /// code 2 with nothing written. --emit-jobs FILE writes the command lines instead.
    Sweep(SweepArgs),
}

/// Arguments of `sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Config file (default: the embedded paper example).
    pub config: Option<PathBuf>,
    /// A varied key: key.path=start:stop:count or key.path=v1,v2,... Repeatable.
    #[arg(long = "vary", value_name = "KEY=VALUES", required = true)]
    pub vary: Vec<String>,
    /// Take the --vary values in lockstep (equal counts) instead of the Cartesian product.
    #[arg(long)]
    pub zip: bool,
    /// Points run at once, each a child `suspmu design` process (default: number of cores).
    #[arg(short = 'j', long = "jobs", value_name = "N")]
    pub jobs: Option<usize>,
    /// Write one shell command line per point to FILE instead of running them (for GNU
    /// parallel or a Slurm job array).
    #[arg(long, value_name = "FILE")]
    pub emit_jobs: Option<PathBuf>,
    /// Program named in the --emit-jobs lines and run per point (default: this executable).
    #[arg(long, value_name = "PROGRAM")]
    pub exe: Option<PathBuf>,
    /// Run nothing: write OUT/sweep.csv from the summary.json files of points run
    /// elsewhere (the --emit-jobs lines), given the same CONFIG, --set and --vary.
    #[arg(long, conflicts_with = "emit_jobs")]
    pub collect: bool,
}

/// Structure treatment of `musyn`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MusynMethodArg {
    /// Real blocks treated as complex (D-K).
    Complex,
    /// Real blocks kept real (D,G-K).
    Mixed,
}

/// Arguments of `musyn`.
#[derive(Debug, Args)]
pub struct MusynCliArgs {
    /// Plant file (JSON system format with n_meas, n_ctrl and blocks).
    pub plant: PathBuf,
    /// Structure treatment (default: mixed, which is D-K when no block is real).
    #[arg(long, value_enum, default_value = "mixed")]
    pub method: MusynMethodArg,
    /// Block structure: JSON text or a file (default: the 'blocks' field of the plant).
    #[arg(long, value_name = "BLOCKS")]
    pub blocks: Option<String>,
    /// Iteration limit (default 8).
    #[arg(long, value_name = "N")]
    pub max_iterations: Option<usize>,
    /// Highest order of a fitted D or G scaling (default 4).
    #[arg(long, value_name = "K")]
    pub fit_order: Option<usize>,
    /// Target of the peak mu (default 1).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub mu_target: Option<f64>,
    /// Reduce the controller: to order R, or `auto` for the smallest order that keeps
    /// robust performance.
    #[arg(long, value_name = "R|auto")]
    pub reduce: Option<String>,
    /// Relative improvement of peak mu counted as a stall (default 0.005).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub stall_tolerance: Option<f64>,
    /// Relative tolerance of the fitted scalings' bound (default 0.02).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub fit_tolerance: Option<f64>,
    /// Fit level relative to the data, in [0, 1] (default 1: the fits keep the scaled loop
    /// at the peak level; 0: at the data's own level at every frequency, which helps D-K
    /// on flat mu curves).
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub fit_level: Option<f64>,
    /// Fit rounds per iteration (default 2).
    #[arg(long, value_name = "N")]
    pub refit_rounds: Option<usize>,
    /// Lowest grid frequency [rad/s] (default: a decade below the slowest plant pole).
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub omega_min: Option<f64>,
    /// Highest grid frequency [rad/s] (default: a decade above the fastest plant pole).
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub omega_max: Option<f64>,
    /// Number of log-spaced grid frequencies (default 20 per decade, at most 200).
    #[arg(long, value_name = "N")]
    pub points: Option<usize>,
    /// Start the iteration from this controller (JSON system format) instead of the H∞
    /// controller of the unscaled plant: iteration 1 analyses it.
    #[arg(long, value_name = "K.json")]
    pub initial_controller: Option<PathBuf>,
    /// Mixed: do not restart a D,G-K run that ends above the target from the complex D-K's
    /// best controller (README, "musyn").
    #[arg(long)]
    pub no_restart: bool,
    /// Do not polish the best controller of a run on complex blocks that ends above the
    /// target (controller and frequency-wise D-scales optimised together; README, "musyn").
    #[arg(long)]
    pub no_polish: bool,
    /// Print summary.json on stdout after the run.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `hinfsyn`.
#[derive(Debug, Args)]
pub struct HinfsynArgs {
    /// Plant file (JSON system format with n_meas and n_ctrl).
    pub plant: PathBuf,
    /// Relative tolerance of the gamma bracket (default 1e-4).
    #[arg(long, value_name = "T")]
    pub tol: Option<f64>,
    /// Back-off F: build the controller at (1 + F) gamma, so that its closed-loop norm is
    /// at most (1 + F) gamma, within (1 + F)(1 + T) of the optimum (default 1e-3).
    #[arg(long, value_name = "F")]
    pub backoff: Option<f64>,
}

/// Arguments of `mu`.
#[derive(Debug, Args)]
pub struct MuArgs {
    /// Matrix file: {"re": [[..]], "im": [[..]], "blocks": [..]}.
    #[arg(required_unless_present = "system", conflicts_with = "system")]
    pub matrix: Option<PathBuf>,
    /// Sweep a stable system (JSON system format) instead of one matrix.
    #[arg(long, value_name = "SYS.json")]
    pub system: Option<PathBuf>,
    /// Close the plant given by --system with this controller first (F_l(P, K), u = K y).
    #[arg(long, value_name = "K.json")]
    pub controller: Option<PathBuf>,
    /// Block structure: JSON text or a file (default: the 'blocks' field of the input).
    #[arg(long, value_name = "BLOCKS")]
    pub blocks: Option<String>,
    /// Lowest sweep frequency [rad/s] (default 0.01).
    #[arg(long)]
    pub omega_min: Option<f64>,
    /// Highest sweep frequency [rad/s] (default 1000).
    #[arg(long)]
    pub omega_max: Option<f64>,
    /// Number of log-spaced sweep frequencies (default 200; refinement points are added).
    #[arg(long)]
    pub points: Option<usize>,
}

/// `reduce --method`: the words of [`crate::reduce::Method`] (its serde names, as in the
/// config's `[reduction] methods`).
impl ValueEnum for crate::reduce::Method {
    fn value_variants<'a>() -> &'a [Self] {
        &[Self::Balanced, Self::Hankel]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        let help = match self {
            Self::Balanced => {
                "Square-root balanced truncation (bound 2 * sum of the discarded HSVs)"
            }
            Self::Hankel => "Optimal Hankel-norm approximation (bound: sum of the discarded HSVs)",
        };
        Some(clap::builder::PossibleValue::new(crate::names::serde_name(self)).help(help))
    }
}

/// Arguments of `reduce`.
#[derive(Debug, Args)]
pub struct ReduceArgs {
    /// System file (JSON system format).
    pub system: PathBuf,
    /// Order of the reduced model.
    #[arg(long, value_name = "R")]
    pub order: usize,
    /// Reduction method.
    #[arg(long, value_enum, default_value = "balanced")]
    pub method: crate::reduce::Method,
}

/// Arguments of `c2d`.
#[derive(Debug, Args)]
pub struct C2dArgs {
    /// System file (JSON system format, continuous time).
    pub system: PathBuf,
    /// Sample time T [s].
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub ts: f64,
    /// Prewarp frequency [rad/s], in [0, pi/T).
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub prewarp: Option<f64>,
}

/// Arguments of `design`.
#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Config file (default: the embedded paper example, configs/gaspar2003.toml).
    pub config: Option<PathBuf>,
    /// Designs to run (default: those named in the config's synthesis.designs).
    #[arg(long, value_enum, default_value = "all")]
    pub method: MethodArg,
    /// Exit with code 3 when a design misses its μ target.
    #[arg(long)]
    pub strict: bool,
    /// Print summary.json on stdout after the run (logs stay on stderr).
    #[arg(long)]
    pub json: bool,
    /// Also write every controller in discrete time (Tustin) for this sample time [s]:
    /// controller_<design>_discrete.json. Overrides output.sample_time.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub sample_time: Option<f64>,
}

/// Arguments of `simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Config file (default: the embedded paper example).
    pub config: Option<PathBuf>,
    /// Bump height [m] (default: simulation.bump_height of the config).
    #[arg(long, value_name = "H")]
    pub bump: Option<f64>,
    /// Folder holding the designed controllers (default: the output folder).
    #[arg(long, value_name = "DIR")]
    pub from: Option<PathBuf>,
    /// Use the full-order controllers instead of the reduced ones (bump and sampled
    /// vehicles; the ride evaluation always takes both).
    #[arg(long)]
    pub full: bool,
    /// Also evaluate the ride on an ISO 8608 road: class A-H or G_d(n0) in m^3 (default:
    /// ride.class / ride.gd_n0 of the config; none: no ride evaluation).
    #[arg(long, value_name = "CLASS|GD_N0")]
    pub road: Option<String>,
    /// Vehicle speed of the ride evaluation [m/s] (default: ride.speed of the config).
    #[arg(long, value_name = "V")]
    pub speed: Option<f64>,
    /// Run `design` first (into the same folder) when it holds no design.
    #[arg(long)]
    pub design: bool,
}

/// Largest `--time-limit` [s] (a year): beyond it the instant would overflow on some
/// platforms, and no run needs it.
pub const MAX_TIME_LIMIT: f64 = 3.2e7;

/// Writes a kernel's file atomically, then prints its stdout and summary.
fn emit(output: crate::app::kernels::KernelOutput, console: &Console) -> Result<(), AppError> {
    if let Some((path, text)) = &output.file {
        crate::io::atomic_write(path, text.as_bytes())?;
    }
    print!("{}", output.stdout);
    console.line(&output.summary);
    Ok(())
}

/// Default output folder: `out/<config stem>/`.
pub fn default_out_dir(config: Option<&std::path::Path>) -> PathBuf {
    let stem = config
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| config::DEFAULT_CONFIG_NAME.to_string());
    PathBuf::from("out").join(stem)
}

/// Prints `summary.json` on stdout if this run wrote it (modified at or after `started`),
/// so that `--json` never prints a previous run's summary.
fn print_fresh_summary(
    path: &std::path::Path,
    started: std::time::SystemTime,
) -> Result<(), AppError> {
    let fresh = std::fs::metadata(path)
        .and_then(|m| m.modified())
        .is_ok_and(|t| t >= started);
    if !fresh {
        return Ok(());
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| AppError::Internal(format!("cannot read '{}': {e}", path.display())))?;
    println!("{}", text.trim_end());
    Ok(())
}

/// Runs the parsed command line.
///
/// # Errors
/// An [`AppError`] carrying the exit code.
pub fn run(cli: Cli) -> Result<(), AppError> {
    let console = Console::new(cli.quiet);
    if let Some(t) = cli.time_limit {
        if !(t.is_finite() && t > 0.0 && t <= MAX_TIME_LIMIT) {
            return Err(AppError::BadInput(format!(
                "--time-limit: expected a positive number of seconds up to {MAX_TIME_LIMIT:e}, found {t}"
            )));
        }
    }
    let deadline = cli
        .time_limit
        .map(|t| std::time::Instant::now() + std::time::Duration::from_secs_f64(t));
    let run = crate::app::kernels::KernelRun {
        deadline,
        progress: !cli.no_progress && !cli.quiet,
    };
    let kernel = matches!(
        cli.command,
        Command::Hinfsyn(_)
            | Command::Mu(_)
            | Command::Reduce(_)
            | Command::C2d(_)
            | Command::Musyn(_)
    );
    if kernel && !cli.set.is_empty() {
        return Err(AppError::BadInput(
            "--set overrides config values and applies to design, simulate and check, not to the kernels hinfsyn, mu, reduce and c2d".into(),
        ));
    }
    if matches!(cli.command, Command::Report { .. }) && !cli.set.is_empty() {
        return Err(AppError::BadInput(
            "--set overrides config values and applies to design, simulate and check; report only redraws the files of a folder".into(),
        ));
    }
    match cli.command {
        Command::Hinfsyn(args) => {
            let out = crate::app::kernels::hinfsyn_command(
                &args.plant,
                args.tol,
                args.backoff,
                cli.out.as_deref(),
                &run,
            )?;
            emit(out, &console)
        }
        Command::Mu(args) => {
            let out = match (&args.system, &args.matrix) {
                (Some(system), _) => {
                    let d = crate::app::kernels::SweepGrid::default();
                    let grid = crate::app::kernels::SweepGrid {
                        omega_min: args.omega_min.unwrap_or(d.omega_min),
                        omega_max: args.omega_max.unwrap_or(d.omega_max),
                        points: args.points.unwrap_or(d.points),
                    };
                    crate::app::kernels::mu_sweep_command(
                        system,
                        args.controller.as_deref(),
                        args.blocks.as_deref(),
                        &grid,
                        cli.out.as_deref(),
                        &run,
                    )?
                }
                (None, Some(_))
                    if args.controller.is_some()
                        || args.omega_min.is_some()
                        || args.omega_max.is_some()
                        || args.points.is_some() =>
                {
                    return Err(AppError::BadInput(
                        "mu: --controller, --omega-min, --omega-max and --points apply to a sweep (--system SYS.json), not to MATRIX.json".into(),
                    ))
                }
                (None, Some(matrix)) => crate::app::kernels::mu_matrix_command(
                    matrix,
                    args.blocks.as_deref(),
                    cli.out.as_deref(),
                    &run,
                )?,
                (None, None) => {
                    return Err(AppError::BadInput(
                        "mu: give MATRIX.json or --system SYS.json".into(),
                    ))
                }
            };
            emit(out, &console)
        }
        Command::Reduce(args) => {
            let method = args.method;
            let out = crate::app::kernels::reduce_command(
                &args.system,
                args.order,
                method,
                cli.out.as_deref(),
                &run,
            )?;
            emit(out, &console)
        }
        Command::Report { dir } => {
            let dir = dir
                .or_else(|| cli.out.clone())
                .unwrap_or_else(|| default_out_dir(None));
            let r = crate::report::render(&dir)?;
            console.line(&format!(
                "wrote {} in {}",
                r.files.join(", "),
                dir.display()
            ));
            Ok(())
        }
        Command::C2d(args) => {
            let out = crate::app::kernels::c2d_command(
                &args.system,
                args.ts,
                args.prewarp,
                cli.out.as_deref(),
            )?;
            emit(out, &console)
        }
        Command::Check { config } => {
            let (raw, spec) = config::load(config.as_deref(), &cli.set)?;
            crate::app::design::validate_models(&spec)?;
            let text = raw
                .to_toml()
                .map_err(|e| AppError::Internal(e.to_string()))?;
            print!("{}{text}", crate::io::run_id_line(&text));
            Ok(())
        }
        Command::Musyn(args) => {
            let reduce = match args.reduce.as_deref() {
                None => None,
                Some("auto") => Some(None),
                Some(r) => Some(Some(r.parse::<usize>().map_err(|_| {
                    AppError::BadInput(format!(
                        "--reduce: expected an order (a positive integer) or 'auto', found '{r}'"
                    ))
                })?)),
            };
            let out = cli.out.clone().unwrap_or_else(|| {
                let stem = args
                    .plant
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "plant".into());
                PathBuf::from("out").join(format!("musyn-{stem}"))
            });
            let a = crate::app::musyn::MusynArgs {
                plant: args.plant,
                method: match args.method {
                    MusynMethodArg::Complex => crate::app::musyn::MusynMethod::Complex,
                    MusynMethodArg::Mixed => crate::app::musyn::MusynMethod::Mixed,
                },
                blocks: args.blocks,
                max_iterations: args.max_iterations,
                fit_order: args.fit_order,
                mu_target: args.mu_target,
                reduce,
                omega_min: args.omega_min,
                omega_max: args.omega_max,
                stall_tolerance: args.stall_tolerance,
                fit_tolerance: args.fit_tolerance,
                fit_level: args.fit_level,
                refit_rounds: args.refit_rounds,
                points: args.points,
                initial_controller: args.initial_controller,
                restart: !args.no_restart,
                polish: !args.no_polish,
                out,
                json: args.json,
                plots: !cli.no_plots,
                progress: !cli.no_progress && !cli.quiet,
                deadline,
            };
            crate::app::musyn::musyn_command(&a, &console)
        }
        Command::Design(args) => {
            let (mut raw, mut spec) = config::load(args.config.as_deref(), &cli.set)?;
            if let Some(t) = args.sample_time {
                crate::lti::discrete::check_sample_time(t)
                    .map_err(|e| AppError::BadInput(format!("--sample-time: {e}")))?;
                // Recorded in manifest.toml, so that the manifest reproduces the run.
                raw.output.sample_time = t;
                spec.sample_time = Some(t);
            }
            match args.method {
                MethodArg::All => {}
                MethodArg::Complex => spec.synthesis.designs = vec![DesignMethod::Complex],
                MethodArg::Mixed => spec.synthesis.designs = vec![DesignMethod::Mixed],
            }
            let out = cli
                .out
                .clone()
                .unwrap_or_else(|| default_out_dir(args.config.as_deref()));
            let opts = crate::app::design::DesignOptions {
                out_dir: out,
                strict: args.strict,
                progress: !cli.no_progress && !cli.quiet,
                deadline,
                plots: !cli.no_plots,
                wait: cli.wait,
            };
            let started = std::time::SystemTime::now();
            let summary_path = opts.out_dir.join("summary.json");
            let result = crate::app::design::run_design(&raw, &spec, &opts, &console);
            if args.json && result.as_ref().err().is_none_or(AppError::is_failure) {
                print_fresh_summary(&summary_path, started)?;
            }
            result
        }
        Command::Sweep(args) => {
            let out = cli.out.clone().unwrap_or_else(|| {
                let mut d = default_out_dir(args.config.as_deref()).into_os_string();
                d.push("-sweep");
                PathBuf::from(d)
            });
            let combine = if args.zip {
                crate::app::sweep::Combine::Zip
            } else {
                crate::app::sweep::Combine::Grid
            };
            let mut plan = crate::app::sweep::plan(
                args.config.as_deref(),
                &cli.set,
                &args.vary,
                combine,
                &out,
                cli.time_limit,
            )?;
            plan.plots = !cli.no_plots;
            let program = match &args.exe {
                Some(p) => p.clone(),
                None => std::env::current_exe().map_err(|e| {
                    AppError::Internal(format!("cannot locate the suspmu executable: {e}"))
                })?,
            };
            crate::app::sweep::sweep_command(
                &plan,
                args.emit_jobs.as_deref(),
                &program,
                args.jobs,
                args.collect,
                !cli.no_progress && !cli.quiet,
                &console,
            )
        }
        Command::Simulate(args) => {
            let (raw, mut spec) = config::load(args.config.as_deref(), &cli.set)?;
            if let Some(h) = args.bump {
                if !(h.is_finite() && h > 0.0) {
                    return Err(AppError::BadInput(format!(
                        "--bump: the bump height must be a positive number of metres, found {h}"
                    )));
                }
                spec.simulation.bump_height = h;
            }
            let road = crate::app::ride::road_request(&mut spec, args.road.as_deref(), args.speed)?;
            let out = cli
                .out
                .clone()
                .unwrap_or_else(|| default_out_dir(args.config.as_deref()));
            let from = args.from.clone().unwrap_or_else(|| out.clone());
            let has_design = from.join("summary.json").is_file();
            if !has_design && args.design {
                let opts = crate::app::design::DesignOptions {
                    out_dir: from.clone(),
                    strict: false,
                    progress: !cli.no_progress && !cli.quiet,
                    deadline,
                    plots: !cli.no_plots,
                    wait: cli.wait,
                };
                crate::app::design::run_design(&raw, &spec, &opts, &console)?;
            } else if !has_design {
                return Err(AppError::BadInput(format!(
                    "'{}' holds no design (no summary.json): run `suspmu design` first, or pass --design",
                    from.display()
                )));
            }
            let created = !out.exists();
            io_ensure(&out)?;
            let lock = crate::app::lock::lock_output(&out, cli.wait)?;
            let mut result =
                crate::app::simulate::run_simulation(&spec, &from, &out, args.full, &console, &run);
            if let (Some(road), true) = (
                &road,
                result.as_ref().err().is_none_or(AppError::is_failure),
            ) {
                let ride = crate::app::ride::run_ride(&spec, road, &from, &out, &console, &run);
                if ride.is_err() || result.is_ok() {
                    result = ride.and(result);
                }
            }
            if !cli.no_plots && result.as_ref().err().is_none_or(AppError::is_failure) {
                crate::app::design::write_plots(&out, &console)?;
            }
            drop(lock);
            if created && result.as_ref().is_err_and(|e| e.exit_code() == 2) {
                // Bad input writes nothing: the folder made for the lock goes (if empty).
                let _ = std::fs::remove_dir(&out);
            }
            result
        }
    }
}

/// Creates the output folder of a command that writes one.
fn io_ensure(dir: &std::path::Path) -> Result<(), AppError> {
    crate::io::ensure_dir(dir).map_err(AppError::from)
}
