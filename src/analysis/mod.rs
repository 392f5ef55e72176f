//! Structured singular value (μ) analysis: block structures, bounds, frequency sweeps.
pub mod blocks;

pub use blocks::{Block, BlockError, BlockKind, BlockStructure};
