//! Structured singular value (μ) analysis: bounds and frequency sweeps over a
//! [`BlockStructure`](crate::lti::BlockStructure).
pub mod mu;

pub use mu::{
    gamma_condition, mu_bounds, mu_lower, mu_sweep, mu_upper, mu_upper_warm, CertificateCheck,
    MuBounds, MuCertificate, MuError, MuLower, MuOptions, MuScaling, MuSweep, MuUpper,
    SweepOptions, UpperStatus,
};
