//! Structured singular value (μ) analysis: block structures, bounds, frequency sweeps.
