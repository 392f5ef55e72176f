//! The output contract shared by the commands and the report: the signal lists of the
//! bump simulation (defined by [`crate::sim::bump`]) and the files `simulate` owns.

pub use crate::sim::bump::{BUMP_SIGNALS, MEASUREMENTS, PASSIVE};

/// Files `simulate` writes into its output folder (with the plot drawn from them). They
/// belong to the controllers they were simulated with: `design` removes them from its
/// folder before it writes new controllers.
pub const OUTPUT_FILES: [&str; 4] = [
    "bump.csv",
    "bump_summary.json",
    "robustness.json",
    "plot_bump.svg",
];
