//! The generalized plant of the paper's Fig. 3 and its block structure.
