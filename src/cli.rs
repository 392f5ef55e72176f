//! Command-line interface: raw clap arguments, resolved into calls of the library.
//!
//! Exit codes (documented in README.md):
//! * 0 — success (a design that misses its μ target without `--strict` is a success whose
//!   `summary.json` says `robust_performance: false`);
//! * 1 — internal error (a bug: please report it);
//! * 2 — bad input (config, JSON file, arguments, unwritable output folder); nothing is
//!   written;
//! * 3 — a design or kernel that failed numerically, or with `--strict` missed its target;
//!   the best result so far is still written.

use crate::config::{self, ConfigError, DesignMethod};
use crate::report::OutputError;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Robust active-suspension controller design (complex and mixed μ synthesis).
#[derive(Debug, Parser)]
#[command(name = "suspmu", version, about, long_about = None)]
pub struct Cli {
    /// Output folder (default: out/<config stem>/).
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
    /// Validate a config and print it with every default filled.
    Check {
        /// Config file (default: the embedded paper example).
        config: Option<PathBuf>,
    },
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
    /// Use the full-order controllers instead of the reduced ones.
    #[arg(long)]
    pub full: bool,
    /// Run `design` first (into the same folder) when it holds no design.
    #[arg(long)]
    pub design: bool,
}

/// An error that ends the program, with its exit code.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// Bad input: exit code 2.
    #[error("{0}")]
    BadInput(String),
    /// A failed design or kernel: exit code 3.
    #[error("{0}")]
    Failed(String),
    /// A bug: exit code 1.
    #[error("internal error: {0}")]
    Internal(String),
}

impl AppError {
    /// The documented exit code.
    pub fn exit_code(&self) -> i32 {
        match self {
            Self::BadInput(_) => 2,
            Self::Failed(_) => 3,
            Self::Internal(_) => 1,
        }
    }
}

impl From<ConfigError> for AppError {
    fn from(e: ConfigError) -> Self {
        Self::BadInput(e.to_string())
    }
}

impl From<OutputError> for AppError {
    fn from(e: OutputError) -> Self {
        match e {
            OutputError::Io { .. } => Self::BadInput(e.to_string()),
            other => Self::Internal(other.to_string()),
        }
    }
}

/// Where console messages go (stderr unless quiet); tests can capture it.
pub struct Console {
    quiet: bool,
}

impl Console {
    /// A console that prints to stderr unless `quiet`.
    pub fn new(quiet: bool) -> Self {
        Self { quiet }
    }
    /// Prints one line on stderr.
    pub fn line(&self, text: &str) {
        if !self.quiet {
            eprintln!("{text}");
        }
    }
}

/// Default output folder: `out/<config stem>/`.
pub fn default_out_dir(config: Option<&std::path::Path>) -> PathBuf {
    let stem = config
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| config::DEFAULT_CONFIG_NAME.to_string());
    PathBuf::from("out").join(stem)
}

/// Runs the parsed command line.
///
/// # Errors
/// An [`AppError`] carrying the exit code.
pub fn run(cli: Cli) -> Result<(), AppError> {
    let console = Console::new(cli.quiet);
    match cli.command {
        Command::Check { config } => {
            let (raw, _spec) = config::load(config.as_deref(), &cli.set)?;
            let text = raw
                .to_toml()
                .map_err(|e| AppError::Internal(e.to_string()))?;
            print!("{text}");
            Ok(())
        }
        Command::Design(args) => {
            let (raw, mut spec) = config::load(args.config.as_deref(), &cli.set)?;
            match args.method {
                MethodArg::All => {}
                MethodArg::Complex => spec.synthesis.designs = vec![DesignMethod::Complex],
                MethodArg::Mixed => spec.synthesis.designs = vec![DesignMethod::Mixed],
            }
            let out = cli
                .out
                .clone()
                .unwrap_or_else(|| default_out_dir(args.config.as_deref()));
            let opts = crate::design::DesignOptions {
                out_dir: out,
                strict: args.strict,
                progress: !cli.no_progress && !cli.quiet,
            };
            crate::design::run_design(&raw, &spec, &opts, &console)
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
            let out = cli
                .out
                .clone()
                .unwrap_or_else(|| default_out_dir(args.config.as_deref()));
            let from = args.from.clone().unwrap_or_else(|| out.clone());
            let has_design = from.join("summary.json").is_file();
            if !has_design && args.design {
                let opts = crate::design::DesignOptions {
                    out_dir: from.clone(),
                    strict: false,
                    progress: !cli.no_progress && !cli.quiet,
                };
                crate::design::run_design(&raw, &spec, &opts, &console)?;
            } else if !has_design {
                return Err(AppError::BadInput(format!(
                    "'{}' holds no design (no summary.json): run `suspmu design` first, or pass --design",
                    from.display()
                )));
            }
            crate::simulate::run_simulation(&spec, &from, &out, args.full, &console)
        }
    }
}
