//! The error that ends a command, with its documented exit code.
//!
//! Exit codes (documented in README.md):
//! * 0 — success (a design that misses its μ target without `--strict` is a success whose
//!   `summary.json` says `robust_performance: false`);
//! * 1 — internal error (a bug: please report it);
//! * 2 — bad input (config, JSON file, arguments, unwritable output folder); nothing is
//!   written;
//! * 3 — a design or kernel that failed numerically, or with `--strict` missed its target, or
//!   (sweep) at least one point failed;
//!   the best result so far is still written.

use crate::config::ConfigError;
use crate::io::OutputError;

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

impl From<crate::app::kernels::KernelError> for AppError {
    fn from(e: crate::app::kernels::KernelError) -> Self {
        if e.is_bad_input() {
            Self::BadInput(e.to_string())
        } else if e.is_internal() {
            Self::Internal(e.to_string())
        } else {
            Self::Failed(e.to_string())
        }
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

impl From<crate::analysis::robust::RobustError> for AppError {
    fn from(e: crate::analysis::robust::RobustError) -> Self {
        if e.is_internal() {
            Self::Internal(e.to_string())
        } else {
            Self::Failed(e.to_string())
        }
    }
}

impl From<crate::synth::lqg::LqgError> for AppError {
    fn from(e: crate::synth::lqg::LqgError) -> Self {
        if e.is_internal() {
            Self::Internal(e.to_string())
        } else {
            Self::Failed(e.to_string())
        }
    }
}
