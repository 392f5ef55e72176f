//! suspmu: robust active-suspension controller design (complex and mixed μ synthesis).
//!
//! Reproduces Gáspár, Szászi & Bokor, *Design of robust controllers for active vehicle
//! suspensions*: rigid half-car with pulled-out parametric uncertainty, flexible 10-DOF
//! half-car, the generalized plant of the paper's Fig. 3, D–K and D,G–K iteration,
//! controller reduction and bump simulation.
//!
//! Data flow (DESIGN.md §1): `config` → `vehicle` → `plant` → `synth` (using `analysis`
//! for μ) → `reduce` → `sim` → `report`; the orchestration lives in `design` only.
pub mod analysis;
pub mod cli;
pub mod config;
pub mod design;
pub mod kernels;
pub mod linalg;
pub mod lti;
pub mod plant;
pub mod reduce;
pub mod reduction;
pub mod report;
pub mod ride;
pub mod rng;
pub mod sim;
pub mod simulate;
pub mod sweep;
pub mod synth;
pub mod vehicle;
