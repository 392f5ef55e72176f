//! Structured singular value (μ) analysis: block structures, bounds, frequency sweeps.
pub mod blocks;
pub mod mu;

pub use blocks::{Block, BlockError, BlockKind, BlockStructure};
pub use mu::{
    gamma_condition, mu_bounds, mu_lower, mu_report_from_json, mu_sweep, mu_upper, mu_upper_warm,
    write_sweep_csv, CertificateCheck, MuBounds, MuCertificate, MuError, MuIoError, MuLower,
    MuMatrixFile, MuOptions, MuReport, MuScaling, MuSweep, MuUpper, SweepOptions, UpperStatus,
};
