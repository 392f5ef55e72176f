//! The generalized plant with its partition, and with its uncertainty block structure.
//!
//! ```text
//!                ┌───────────────┐
//!   z  ◄─────────┤               │◄───────── w
//!                │   P11   P12   │
//!                │               │
//!   y  ◄────┬────┤   P21   P22   │◄────┬──── u
//!           │    └───────────────┘     │
//!           │        ┌───────┐         │
//!           └───────►│   K   ├─────────┘
//!                    └───────┘
//! ```
//!
//! `[z; y] = [P11 P12; P21 P22] [w; u]`: `P11` is `w → z`, `P12` is `u → z`, `P21` is
//! `w → y` and `P22` is `u → y`. The last `n_ctrl` inputs of `P` are the controls `u`,
//! the last `n_meas` outputs the measurements `y`; the controller acts as `u = K y` and
//! the closed loop is the lower LFT
//!
//! ```text
//!   F_l(P, K) = P11 + P12 K (I − P22 K)⁻¹ P21        (w → z).
//! ```
//!
//! A [`StructuredPlant`] adds the uncertainty structure `Δ = diag(Δ₁, …, Δ_N)` of the
//! closed loop: `M = F_l(P, K)` has the `Σ outputs` rows (`z`) and `Σ inputs` columns (`w`)
//! of the [`BlockStructure`], so `Δ` closes `w = Δ z`. In the paper's plant the
//! uncertainty channels come first and the full performance block `Δ_p` (exogenous inputs
//! × performance outputs) last. The same convention is RobustAndOptimalControl.jl's
//! `ExtendedStateSpace` and Zhou, Doyle & Glover, *Robust and Optimal Control*, 1996,
//! §10.1 and §11.1.

use super::{BlockError, BlockStructure, LtiError, StateSpace};

/// A plant `P` with `n_meas` measurements `y` (its last outputs) and `n_ctrl` controls
/// `u` (its last inputs); the other inputs are the exogenous `w`, the other outputs the
/// regulated `z` (module documentation).
///
/// The constructor checks `n_meas ≤ #outputs` and `n_ctrl ≤ #inputs`, so every accessor
/// and [`Partitioned::lft_lower`] may rely on the partition.
#[derive(Debug, Clone, PartialEq)]
pub struct Partitioned {
    sys: StateSpace,
    n_meas: usize,
    n_ctrl: usize,
}

impl Partitioned {
    /// Partitions `sys`: its last `n_meas` outputs are `y`, its last `n_ctrl` inputs `u`.
    ///
    /// # Errors
    /// [`LtiError::Partition`] if `n_meas` exceeds the outputs or `n_ctrl` the inputs.
    pub fn new(sys: StateSpace, n_meas: usize, n_ctrl: usize) -> Result<Self, LtiError> {
        if n_meas > sys.noutputs() || n_ctrl > sys.ninputs() {
            return Err(LtiError::Partition {
                n_meas,
                n_ctrl,
                outputs: sys.noutputs(),
                inputs: sys.ninputs(),
            });
        }
        Ok(Self {
            sys,
            n_meas,
            n_ctrl,
        })
    }

    /// The realization of `P` with its named signals.
    pub fn sys(&self) -> &StateSpace {
        &self.sys
    }

    /// The realization, giving up the partition.
    pub fn into_sys(self) -> StateSpace {
        self.sys
    }

    /// Number of measurements `y` (the last outputs).
    pub fn n_meas(&self) -> usize {
        self.n_meas
    }

    /// Number of controls `u` (the last inputs).
    pub fn n_ctrl(&self) -> usize {
        self.n_ctrl
    }

    /// Number of regulated outputs `z` (the first outputs).
    pub fn n_z(&self) -> usize {
        self.sys.noutputs() - self.n_meas
    }

    /// Number of exogenous inputs `w` (the first inputs).
    pub fn n_w(&self) -> usize {
        self.sys.ninputs() - self.n_ctrl
    }

    /// The closed loop `F_l(P, K)` (`w → z`) with `u = K y`
    /// ([`StateSpace::lft_lower`]).
    ///
    /// # Errors
    /// [`LtiError::Dimension`] unless `K` has `n_meas` inputs and `n_ctrl` outputs;
    /// [`LtiError::IllPosed`] if `I − Dk D22` is singular.
    pub fn lft_lower(&self, k: &StateSpace) -> Result<StateSpace, LtiError> {
        if k.ninputs() != self.n_meas || k.noutputs() != self.n_ctrl {
            return Err(LtiError::Dimension(format!(
                "controller is {}x{} (outputs x inputs), the plant partition needs {}x{}",
                k.noutputs(),
                k.ninputs(),
                self.n_ctrl,
                self.n_meas
            )));
        }
        self.sys.lft_lower(k)
    }
}

/// A [`Partitioned`] plant and the uncertainty structure of its closed loop: the blocks
/// cover the `z` rows and `w` columns of `M = F_l(P, K)` exactly (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct StructuredPlant {
    plant: Partitioned,
    blocks: BlockStructure,
}

impl StructuredPlant {
    /// Attaches `blocks` to `plant`.
    ///
    /// # Errors
    /// [`BlockError::Size`] unless the blocks cover `n_z` rows and `n_w` columns.
    pub fn new(plant: Partitioned, blocks: BlockStructure) -> Result<Self, BlockError> {
        blocks.check_matrix(plant.n_z(), plant.n_w())?;
        Ok(Self { plant, blocks })
    }

    /// The partitioned plant.
    pub fn plant(&self) -> &Partitioned {
        &self.plant
    }

    /// The uncertainty structure of `F_l(P, K)`.
    pub fn blocks(&self) -> &BlockStructure {
        &self.blocks
    }

    /// The realization of `P` ([`Partitioned::sys`]).
    pub fn sys(&self) -> &StateSpace {
        self.plant.sys()
    }

    /// Number of measurements `y` ([`Partitioned::n_meas`]).
    pub fn n_meas(&self) -> usize {
        self.plant.n_meas()
    }

    /// Number of controls `u` ([`Partitioned::n_ctrl`]).
    pub fn n_ctrl(&self) -> usize {
        self.plant.n_ctrl()
    }

    /// Number of inputs of the performance block `Δ_p` (the last block): the exogenous
    /// performance inputs, the last of `w`.
    pub fn n_perf_inputs(&self) -> usize {
        self.blocks.blocks.last().map_or(0, |b| b.inputs)
    }

    /// Number of outputs of the performance block: the performance outputs, the last of `z`.
    pub fn n_perf_outputs(&self) -> usize {
        self.blocks.blocks.last().map_or(0, |b| b.outputs)
    }

    /// Number of uncertainty-channel inputs (every block but the performance block).
    pub fn n_delta_inputs(&self) -> usize {
        self.blocks.cols() - self.n_perf_inputs()
    }

    /// Number of uncertainty-channel outputs.
    pub fn n_delta_outputs(&self) -> usize {
        self.blocks.rows() - self.n_perf_outputs()
    }

    /// The closed loop `F_l(P, K)` ([`Partitioned::lft_lower`]), whose rows and columns
    /// [`StructuredPlant::blocks`] partitions.
    ///
    /// # Errors
    /// As [`Partitioned::lft_lower`].
    pub fn lft_lower(&self, k: &StateSpace) -> Result<StateSpace, LtiError> {
        self.plant.lft_lower(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Block;
    use nalgebra::DMatrix;

    fn plant() -> StateSpace {
        // One state, inputs [w1, w2, u], outputs [z1, z2, y].
        StateSpace::new(
            DMatrix::from_element(1, 1, -1.0),
            DMatrix::from_row_slice(1, 3, &[1.0, 0.5, 1.0]),
            DMatrix::from_row_slice(3, 1, &[1.0, 0.0, 1.0]),
            DMatrix::from_row_slice(3, 3, &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0]),
        )
        .unwrap()
    }

    #[test]
    fn partition_sizes_and_closed_loop() {
        let p = Partitioned::new(plant(), 1, 1).unwrap();
        assert_eq!((p.n_z(), p.n_w(), p.n_meas(), p.n_ctrl()), (2, 2, 1, 1));
        let k = StateSpace::gain(DMatrix::from_element(1, 1, -2.0));
        let cl = p.lft_lower(&k).unwrap();
        assert_eq!(cl, p.sys().lft_lower(&k).unwrap());
        assert_eq!((cl.noutputs(), cl.ninputs()), (2, 2));
        let wrong = StateSpace::gain(DMatrix::zeros(1, 2));
        assert!(matches!(p.lft_lower(&wrong), Err(LtiError::Dimension(_))));
    }

    #[test]
    fn oversized_partitions_are_named() {
        assert_eq!(
            Partitioned::new(plant(), 4, 1),
            Err(LtiError::Partition {
                n_meas: 4,
                n_ctrl: 1,
                outputs: 3,
                inputs: 3
            })
        );
        assert!(Partitioned::new(plant(), 1, 4).is_err());
    }

    #[test]
    fn blocks_must_cover_the_closed_loop() {
        let p = Partitioned::new(plant(), 1, 1).unwrap();
        let fits = BlockStructure::new(vec![Block::complex(1), Block::full(1, 1)]).unwrap();
        let s = StructuredPlant::new(p.clone(), fits).unwrap();
        assert_eq!((s.n_delta_inputs(), s.n_delta_outputs()), (1, 1));
        assert_eq!((s.n_perf_inputs(), s.n_perf_outputs()), (1, 1));
        let short = BlockStructure::new(vec![Block::full(1, 1)]).unwrap();
        assert!(matches!(
            StructuredPlant::new(p, short),
            Err(BlockError::Size { .. })
        ));
    }
}
