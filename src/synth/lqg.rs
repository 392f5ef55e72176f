//! The LQG comparison design: H2-optimal output feedback on the nominal plant.
//!
//! From a generalized plant whose first inputs and outputs are the Δ channels, take the
//! nominal plant `P_0` (inputs `w, n, u`, outputs `z, y`), scale its performance outputs
//!
//! ```text
//!   z_i ← q · z_i   (state-like outputs),      z_i ← r · z_i   (control outputs `z_u…`),
//! ```
//!
//! and find the controller `K` minimising `‖F_l(P_0, K)‖₂` ([`h2syn`]). The road →
//! tyre-deflection feedthrough (the only `D11` term of the paper's plant) cannot be changed
//! by any controller and makes the H2 norm infinite, so `D11` is set to zero: it is left
//! out of the objective, not out of the closed loop that is later analysed.
//!
//! With `[lqg] cost = "ride"` the plant is instead the ride-cost plant of
//! [`crate::ride::cost`] (shaped ISO 8608 road with the wheelbase delay, W_k on the heave
//! acceleration, pitch, travel, tyre-load and force penalties, the μ designs' measurements
//! and sensor noise), whose H2 norm² is the ride cost `J(K)`; [`lqg_for_cost`] returns its
//! H2-optimal controller — the nominal ride-optimal reference against which the robust
//! designs are measured.
//!
//! Reference: K. Zhou, J. C. Doyle & K. Glover, *Robust and Optimal Control*, 1996, ch. 14.

use super::h2::{h2syn, H2Error};
use crate::config::LqgSpec;
use crate::lti::{LtiError, StateSpace};

/// Prefix of the names of the control-effort performance outputs.
pub const CONTROL_OUTPUT_PREFIX: &str = "z_u";

/// Failures of the LQG design.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LqgError {
    /// The Δ channels cannot be removed (the partition does not fit the plant).
    #[error("nominal plant: {0}")]
    Partition(#[source] LtiError),
    /// The H2 synthesis failed.
    #[error("LQG (H2) synthesis: {0}")]
    Synthesis(#[source] H2Error),
}

impl LqgError {
    /// True for a partition that does not fit the plant (a bug of the caller).
    pub fn is_internal(&self) -> bool {
        matches!(self, Self::Partition(_))
    }
}

/// An LQG controller and the closed-loop H2 norm of its weighted objective.
#[derive(Debug, Clone)]
pub struct LqgDesign {
    /// `K`, `u = K y`.
    pub controller: StateSpace,
    /// `‖F_l(P_0, K)‖₂` of the scaled nominal plant without `D11` (or of the cost plant
    /// of [`lqg_for_cost`]).
    pub h2_norm: f64,
    /// The synthesis with its certificates (Riccati residuals, the Riccati value of the
    /// optimal cost).
    pub solution: super::h2::H2Solution,
}

/// The LQG design of the plant `sys` whose first `n_delta_inputs` inputs and
/// `n_delta_outputs` outputs are the Δ channels and whose last `n_meas` outputs and
/// `n_ctrl` inputs are `y` and `u`; performance outputs named [`CONTROL_OUTPUT_PREFIX`]…
/// are scaled by `weights.control_weight`, the others by `weights.state_weight` (module
/// documentation).
///
/// # Errors
/// [`LqgError::Partition`] if the channel counts do not fit `sys`;
/// [`LqgError::Synthesis`] if the H2 synthesis fails.
pub fn lqg_design(
    sys: &StateSpace,
    n_delta_inputs: usize,
    n_delta_outputs: usize,
    n_meas: usize,
    n_ctrl: usize,
    weights: &LqgSpec,
) -> Result<LqgDesign, LqgError> {
    let ins: Vec<usize> = (n_delta_inputs..sys.ninputs()).collect();
    let outs: Vec<usize> = (n_delta_outputs..sys.noutputs()).collect();
    let mut nominal = sys.select(&ins, &outs).map_err(LqgError::Partition)?;
    let nz = nominal.noutputs() - n_meas;
    for i in 0..nz {
        let w = if nominal.output_names[i].starts_with(CONTROL_OUTPUT_PREFIX) {
            weights.control_weight
        } else {
            weights.state_weight
        };
        for j in 0..nominal.nstates() {
            nominal.c[(i, j)] *= w;
        }
        for j in 0..nominal.ninputs() {
            nominal.d[(i, j)] *= w;
        }
    }
    let nw = nominal.ninputs() - n_ctrl;
    for i in 0..nz {
        for j in 0..nw {
            nominal.d[(i, j)] = 0.0;
        }
    }
    lqg_for_cost(&nominal, n_meas, n_ctrl)
}

/// The H2-optimal controller of a generalized plant that already states its cost (inputs
/// `[w, u]`, outputs `[z, y]`, `D11 = 0`; e.g. [`crate::ride::cost::ride_h2_plant`]):
/// `K` minimising `‖F_l(P, K)‖₂`, `u = K y`.
///
/// # Errors
/// [`LqgError::Synthesis`] if the H2 synthesis fails.
pub fn lqg_for_cost(
    plant: &StateSpace,
    n_meas: usize,
    n_ctrl: usize,
) -> Result<LqgDesign, LqgError> {
    let sol = h2syn(plant, n_meas, n_ctrl).map_err(LqgError::Synthesis)?;
    Ok(LqgDesign {
        controller: sol.controller.clone(),
        h2_norm: sol.h2_norm,
        solution: sol,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::LqgCost;
    use crate::lti::TransferFunction;
    use crate::plant::{build, PlantSpec, Structure};

    /// Comfort weights notched at the tyre hop, `4000(s³ + 24s² + 5040s + 49000)` over a
    /// quartic with constant term 1.47·10⁷, with the ISO road weight `0.045/(s + 1.4)`:
    /// the companion-form weights make the optimal closed loop's state matrix span ten
    /// decades. The controller is the H2-optimal one: its Gramian norm, on the balanced
    /// closed loop, agrees with the Riccati value to 1e-9, and SLICOT SB10HD on the
    /// balanced plant gives the same optimum, 2.1428891.
    #[test]
    fn notched_comfort_weights_verify() {
        let tf = |n: &[f64], d: &[f64]| TransferFunction::new(n, d).unwrap();
        let mut spec = PlantSpec::paper(Structure::Complex);
        let wp = tf(
            &[4000.0, 96000.0, 20_160_000.0, 196_000_000.0],
            &[1.0, 242.0, 22460.0, 973_000.0, 14_700_000.0],
        );
        spec.w_p[0] = wp.clone();
        spec.w_p[1] = wp;
        let ww = tf(&[0.045], &[1.0, 1.4]);
        spec.w_w = [ww.clone(), ww];
        let p = build(&spec, Structure::Complex).unwrap();
        let weights = LqgSpec {
            state_weight: 1.0,
            control_weight: 1.0,
            cost: LqgCost::Paper,
        };
        let d = lqg_design(
            p.plant.sys(),
            p.plant.n_delta_inputs(),
            p.plant.n_delta_outputs(),
            p.plant.n_meas(),
            p.plant.n_ctrl(),
            &weights,
        )
        .unwrap();
        let s = &d.solution;
        assert!(
            (s.h2_norm - s.h2_norm_formula).abs() <= 1e-9 * s.h2_norm_formula,
            "{} vs {}",
            s.h2_norm,
            s.h2_norm_formula
        );
        assert!((s.h2_norm_formula - 2.142_889_13).abs() < 1e-7);
    }
}
