//! The output contract shared by the commands and the report: the signal lists of the
//! bump simulation and the files `simulate` owns.

/// Signals recorded per design, in column order of `bump.csv`.
pub const BUMP_SIGNALS: [&str; 8] = [
    "heave_acc",
    "pitch_acc",
    "sd_f",
    "sd_r",
    "td_f",
    "td_r",
    "force_f",
    "force_r",
];
/// Measurements fed to the controller, in its input order.
pub const MEASUREMENTS: [&str; 2] = ["acc_f", "acc_r"];
/// Files `simulate` writes into its output folder (with the plot drawn from them). They
/// belong to the controllers they were simulated with: `design` removes them from its
/// folder before it writes new controllers.
pub const OUTPUT_FILES: [&str; 4] = [
    "bump.csv",
    "bump_summary.json",
    "robustness.json",
    "plot_bump.svg",
];
/// Name of the uncontrolled vehicle in the outputs.
pub const PASSIVE: &str = "passive";
