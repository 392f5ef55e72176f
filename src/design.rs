//! Orchestration of `suspmu design`: the only module that chains the stages
//! (DESIGN.md §1). Numerics never print; this module reports through the [`Console`].

use crate::cli::{AppError, Console};
use crate::config::{RawConfig, Spec};
use crate::report::{self, atomic_write};
use std::path::PathBuf;

/// Options of a design run resolved from the command line.
#[derive(Debug, Clone)]
pub struct DesignOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Missing the μ target is an error (exit code 3).
    pub strict: bool,
    /// Show progress bars on a terminal.
    pub progress: bool,
}

/// Runs the whole design and writes the outputs.
///
/// # Errors
/// [`AppError::BadInput`] if the output folder cannot be written, [`AppError::Failed`] for
/// a failed design.
pub fn run_design(
    raw: &RawConfig,
    _spec: &Spec,
    opts: &DesignOptions,
    console: &Console,
) -> Result<(), AppError> {
    report::ensure_dir(&opts.out_dir)?;
    let manifest = raw
        .to_toml()
        .map_err(|e| AppError::Internal(e.to_string()))?;
    atomic_write(&opts.out_dir.join("manifest.toml"), manifest.as_bytes())?;
    console.line(&format!("wrote {}", opts.out_dir.display()));
    Ok(())
}
