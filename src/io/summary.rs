//! The `summary.json` schema written by `design` and read back by `sweep --collect` and
//! the report.

use crate::reduce::order_search::ReducedSummary;
use crate::synth::alpha::{AlphaSearch, AlphaStatus, AlphaTrial};
use crate::synth::dk::DkRow;
use serde::Serialize;
use std::collections::BTreeMap;

/// The ride budget of a design (`[ride] budget`; `crate::app::budget`) in `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RideBudgetRecord {
    /// Largest ratio to the passive car.
    pub budget: f64,
    /// Speeds [m/s].
    pub speeds_m_s: Vec<f64>,
    /// Road roughness `G_d(n₀)` [m³].
    pub gd_n0_m3: f64,
    /// The vehicles: the nominal flexible one and the vertices of the uncertainty box.
    pub vehicles: String,
    /// Their number.
    pub count: usize,
    /// The budgeted metrics.
    pub metrics: Vec<String>,
}

/// One design's entry of `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct DesignSummary {
    /// `target_reached`, `stalled`, `iteration_limit`, `time_limit`, `failed`,
    /// `rejected_iterate` (D–K), or
    /// `ok` (LQG).
    pub status: String,
    /// Why it ended, in words.
    pub reason: String,
    /// Peak μ on the design's own structure ≤ the μ target.
    pub robust_performance: bool,
    /// The μ target.
    pub mu_target: f64,
    /// Controller-independent lower bound of peak μ on the design's structure.
    pub mu_floor: Option<f64>,
    /// Frequency of the floor [rad/s].
    pub mu_floor_omega: Option<f64>,
    /// The iteration table.
    pub iterations: Vec<DkRow>,
    /// States of the final controller.
    pub controller_order: usize,
    /// Peak μ (certified upper bound) on the design's own structure.
    pub mu_peak: f64,
    /// Frequency of that peak [rad/s].
    pub mu_peak_omega: f64,
    /// Peak of the μ lower bound on the design's own structure.
    pub mu_lower_peak: f64,
    /// Peak μ on the mixed structure (the true uncertainty), for every design.
    pub mu_peak_mixed: f64,
    /// Peak μ lower bound on the mixed structure.
    pub mu_lower_peak_mixed: f64,
    /// Peak σ̄ of the performance channels (nominal performance), own structure.
    pub nominal_performance_peak: f64,
    /// Peak μ of the uncertainty channels (robust stability), own structure.
    pub robust_stability_peak: f64,
    /// Peak robust stability on the mixed structure.
    pub robust_stability_peak_mixed: f64,
    /// All bounds of the final sweeps certified.
    pub certified: bool,
    /// The reduced controller (μ designs only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reduced: Option<ReducedSummary>,
    /// The performance-level bisection (`objective = "max_performance"` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha: Option<AlphaSummary>,
    /// Bounds on the worst-case gain over the uncertainty (`musyn` only,
    /// [`crate::analysis::wcgain`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_case_gain: Option<WorstCaseGainRecord>,
    /// The ride budget every accepted controller kept (`[ride] budget`), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ride_budget: Option<RideBudgetRecord>,
}

/// The `worst_case_gain` entry: the bounds, or why there are none (e.g. robust stability
/// not certified, where the gain may be unbounded).
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum WorstCaseGainRecord {
    /// Lower and upper bounds with their frequencies.
    Bounds(crate::analysis::wcgain::WorstCaseGain),
    /// No bounds.
    NotAvailable {
        /// Why.
        reason: String,
    },
}

/// The `alpha` entry of a max-performance design: the level of the exported design
/// (`alpha`), the bracket `[alpha_low, alpha_high]` (certified peak μ ≤ target at
/// `alpha_low`; above the target or failed at `alpha_high`) and every trial.
#[derive(Debug, Clone, Serialize)]
pub struct AlphaSummary {
    /// Level of the exported design (`alpha_low`, or the lower end when nothing passed).
    pub alpha: Option<f64>,
    /// Largest level certified.
    pub alpha_low: Option<f64>,
    /// Smallest level that failed (`None`: the upper end of the bracket passed).
    pub alpha_high: Option<f64>,
    /// `bracketed`, `step_limit`, `upper_end_passed` or `lower_end_failed`.
    pub status: AlphaStatus,
    /// The level of the synthesis that designed the exported controller (`alpha` itself
    /// unless an analysis trial certified that controller higher).
    pub designed_at: Option<f64>,
    /// The trials in order.
    pub trials: Vec<AlphaTrial>,
}

impl AlphaSummary {
    /// The summary of a bisection; `designed_at` gives the level of the synthesis behind a
    /// design.
    pub fn of<T>(s: &AlphaSearch<T>, designed_at: impl Fn(&T) -> f64) -> Self {
        Self {
            alpha: s.alpha(),
            alpha_low: s.alpha_low,
            alpha_high: s.alpha_high,
            status: s.status,
            designed_at: s.design.as_ref().map(|(_, d)| designed_at(d)),
            trials: s.trials.clone(),
        }
    }

    /// One sentence for the console and the report.
    pub fn sentence(&self) -> String {
        let f = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.4}"));
        match self.status {
            AlphaStatus::LowerEndFailed => format!(
                "no level certified: alpha {} already misses the mu target ({} trials)",
                f(self.alpha_high),
                self.trials.len()
            ),
            AlphaStatus::UpperEndPassed => format!(
                "alpha = {} certified (the upper end of the bracket; larger levels not tried)",
                f(self.alpha_low)
            ),
            AlphaStatus::Bracketed | AlphaStatus::StepLimit => format!(
                "alpha = {} certified, bracket [{}, {}] ({}{}){}",
                f(self.alpha_low),
                f(self.alpha_low),
                f(self.alpha_high),
                self.trial_counts(),
                if self.status == AlphaStatus::StepLimit {
                    ", trial budget spent"
                } else {
                    ""
                },
                self.provenance()
            ),
        }
    }

    /// `6 trials: 3 syntheses, 1 floor proof, 2 analyses`.
    fn trial_counts(&self) -> String {
        let analyses = self
            .trials
            .iter()
            .filter(|t| t.kind == crate::synth::alpha::TrialKind::Analysis)
            .count();
        let proofs = self.trials.iter().filter(|t| t.floor.is_some()).count();
        let syntheses = self.trials.len() - analyses - proofs;
        format!(
            "{} trial{}: {syntheses} synthes{}, {}{analyses} analys{}",
            self.trials.len(),
            if self.trials.len() == 1 { "" } else { "s" },
            if syntheses == 1 { "is" } else { "es" },
            match proofs {
                0 => String::new(),
                1 => "1 floor proof, ".into(),
                n => format!("{n} floor proofs, "),
            },
            if analyses == 1 { "is" } else { "es" }
        )
    }

    /// `; its controller was designed at alpha 4.0000` when an analysis certified it.
    fn provenance(&self) -> String {
        match (self.designed_at, self.alpha) {
            (Some(d), Some(a)) if d != a => {
                format!("; its controller was designed at alpha {d:.4}")
            }
            _ => String::new(),
        }
    }
}

/// A design that ended without a controller (`summary.json` `failed.<name>`).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct FailedDesign {
    /// Always `failed`.
    pub status: String,
    /// What failed, as printed.
    pub reason: String,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The program that wrote it.
    pub suspmu_version: String,
    /// The run identifier: a hash of the resolved config (the first line of
    /// `manifest.toml`), the same in every file of one run.
    #[serde(default)]
    pub run_id: String,
    /// Designs by name.
    pub designs: BTreeMap<String, DesignSummary>,
    /// Designs that failed before they had a controller to analyse, by name: `status`
    /// (`failed`) and the reason (absent when none failed).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub failed: BTreeMap<String, FailedDesign>,
    /// Wall time per stage [s] (the only field that changes between identical runs).
    pub timings_s: BTreeMap<String, f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::alpha::TrialKind;

    fn trial(alpha: f64, kind: TrialKind, passed: bool) -> AlphaTrial {
        AlphaTrial {
            alpha,
            kind,
            mu_peak: Some(if passed { 0.99 } else { 1.01 }),
            passed,
            note: String::new(),
            floor: None,
            iterations: Vec::new(),
        }
    }

    /// The console sentence counts syntheses and analyses and names the level of the
    /// synthesis behind a controller that an analysis certified higher.
    #[test]
    fn the_alpha_sentence_counts_trials_and_names_the_designing_level() {
        let mut s = AlphaSummary {
            alpha: Some(3.9759),
            alpha_low: Some(3.9759),
            alpha_high: Some(4.0),
            status: AlphaStatus::Bracketed,
            designed_at: Some(4.0),
            trials: vec![
                trial(1.0, TrialKind::Synthesis, true),
                trial(4.0, TrialKind::Synthesis, false),
                trial(3.9759, TrialKind::Analysis, true),
            ],
        };
        assert_eq!(
            s.sentence(),
            "alpha = 3.9759 certified, bracket [3.9759, 4.0000] (3 trials: 2 syntheses, 1 analysis); its controller was designed at alpha 4.0000"
        );
        s.designed_at = s.alpha;
        s.trials.truncate(1);
        s.status = AlphaStatus::StepLimit;
        assert_eq!(
            s.sentence(),
            "alpha = 3.9759 certified, bracket [3.9759, 4.0000] (1 trial: 1 synthesis, 0 analyses, trial budget spent)"
        );
    }
}
