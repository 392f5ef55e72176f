//! Structured singular value (μ) analysis: block structures, bounds, frequency sweeps.
pub mod blocks;
pub mod mu;

pub use blocks::{Block, BlockError, BlockKind, BlockStructure};
pub use mu::{
    gamma_condition, mu_bounds, mu_lower, mu_sweep, mu_upper, mu_upper_warm, CertificateCheck,
    MuBounds, MuCertificate, MuError, MuLower, MuOptions, MuScaling, MuSweep, MuUpper,
    SweepOptions, UpperStatus,
};
