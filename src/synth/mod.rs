//! Controller synthesis: H∞ γ-iteration, H2/LQG, D–K and D,G–K iteration, scaling fits.
pub mod hinf;
