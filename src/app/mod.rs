//! The application layer: one module per command and the only place that chains the
//! stages (DESIGN.md §1). Numerics never print; the commands report through [`Console`]
//! and end with an [`AppError`] carrying the exit code.

pub mod alpha;
pub mod budget;
pub mod console;
pub mod design;
pub mod error;
pub mod floors;
pub mod kernels;
pub mod lock;
pub mod musyn;
pub mod plants;
pub mod reduction;
pub mod ride;
pub mod simulate;
pub mod sweep;
pub mod verdict;

pub use console::Console;
pub use error::AppError;
