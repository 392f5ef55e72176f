//! Controller-independent lower bounds ("floors") on robust performance.
//!
//! Partition the plant as `[z; y] = [P11 P12; P21 P22] [w; u]` on the performance
//! channels of the last block `Δ_p` (its rows `z`, its columns `w`). For every controller
//! the closed loop at one frequency is `M_pp = P11 + P12 Q P21` for some matrix `Q`. With
//! `Π₁₂` the orthogonal projector onto the range of `P12(jω)` and `Π₂₁` the one onto the
//! row space of `P21(jω)`,
//!
//! ```text
//!   σ̄(M_pp) ≥ f(ω) = max( σ̄((I − Π₁₂) P11), σ̄(P11 (I − Π₂₁)) ),
//! ```
//!
//! because `(I − Π₁₂) P12 = 0` and `P21 (I − Π₂₁) = 0` (Parrott's theorem says this is the
//! exact pointwise optimum over unconstrained `Q`). Where `P12` or `P21` lose rank — at the
//! tyre-hop invariant point `ω₀ = √(k_t/m_u)`, where the actuator force cannot move the body
//! acceleration — `f` does not vanish, and since μ with `Δ_p` alone is `σ̄(M_pp)`,
//! `μ_Δ(M(jω)) ≥ f(ω)` for every controller (DESIGN.md §3).
//!
//! With real parameter blocks the invariant point moves with the parameters. For a real
//! perturbation `δ` (first real channels closed by `δ`, the other uncertainty blocks zero)
//! `det(I − MΔ) = 0` is reached with `σ̄(Δ) = max(‖δ‖∞, 1/σ̄(M_pp(δ)))`, so
//!
//! ```text
//!   μ_Δ(M(jω)) ≥ min( 1/‖δ‖∞, f_δ(ω) )
//! ```
//!
//! with `f_δ` the floor of the perturbed plant `F_u(P, δ)`. [`mixed_floor`] maximises this
//! over rays `δ = t v` through the vertices `v` of the unit box: a valid lower bound for
//! any `δ` tried, not a claim that the vertices are the worst case.

use crate::linalg::sigma_max;
use crate::lti::{BlockError, BlockKind, BlockStructure};
use crate::lti::{CMatrix, FrequencyEvaluator, LtiError, Partitioned, StateSpace, StructuredPlant};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Relative length of the bracket at which the bisection along a ray stops.
const RAY_TOLERANCE: f64 = 1e-3;

/// A controller-independent bound and where it is attained.
#[derive(Debug, Clone, PartialEq)]
pub struct Floor {
    /// The bound on peak μ (and on peak σ̄ of the performance channels).
    pub value: f64,
    /// Frequency where it is attained [rad/s].
    pub omega: f64,
    /// Real perturbation attaining it (empty for the nominal floor).
    pub delta: Vec<f64>,
}

/// Errors of the floor computation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FloorError {
    /// The last block of the structure is not the full performance block `Δ_p`.
    #[error("the last block must be the full performance block")]
    NoPerformanceBlock,
    /// The structure without its real blocks is not a valid structure.
    #[error(transparent)]
    Blocks(#[from] BlockError),
    /// A system operation failed.
    #[error(transparent)]
    Lti(#[from] LtiError),
}

/// Orthonormal basis of the range of `a` (columns with singular value above
/// `max(rows, cols)·eps·σ̄`).
fn range_basis(a: &CMatrix) -> CMatrix {
    if a.ncols() == 0 || a.nrows() == 0 {
        return CMatrix::zeros(a.nrows(), 0);
    }
    let svd = a.clone().svd(true, false);
    let u = svd.u.expect("SVD computed with U");
    let smax = svd.singular_values.iter().cloned().fold(0.0, f64::max);
    let tol = smax * f64::EPSILON * a.nrows().max(a.ncols()) as f64;
    let keep: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| svd.singular_values[i] > tol)
        .collect();
    CMatrix::from_fn(a.nrows(), keep.len(), |i, j| u[(i, keep[j])])
}

/// Where the performance channels sit in a plant.
#[derive(Debug, Clone, Copy)]
struct PerfPartition {
    z0: usize,
    nz: usize,
    w0: usize,
    nw: usize,
    y0: usize,
    u0: usize,
}

fn perf_partition(p: &StructuredPlant) -> Result<PerfPartition, FloorError> {
    let (rows, cols) = (p.plant().n_z(), p.plant().n_w());
    let last = p
        .blocks()
        .blocks
        .last()
        .filter(|b| b.kind == BlockKind::Full)
        .ok_or(FloorError::NoPerformanceBlock)?;
    Ok(PerfPartition {
        z0: rows - last.outputs,
        nz: last.outputs,
        w0: cols - last.inputs,
        nw: last.inputs,
        y0: rows,
        u0: cols,
    })
}

/// `f(ω)` of the module doc for one frequency response of the plant.
fn pointwise(pf: &CMatrix, part: &PerfPartition, n_meas: usize, n_ctrl: usize) -> f64 {
    let p11 = pf.view((part.z0, part.w0), (part.nz, part.nw)).into_owned();
    let p12 = pf.view((part.z0, part.u0), (part.nz, n_ctrl)).into_owned();
    let p21 = pf.view((part.y0, part.w0), (n_meas, part.nw)).into_owned();
    let u = range_basis(&p12);
    let left = &p11 - &u * (u.adjoint() * &p11);
    let v = range_basis(&p21.adjoint());
    let right = &p11 - (&p11 * &v) * v.adjoint();
    // A non-finite response gives NaN, which the callers' maxima propagate.
    let sigma = |m: &CMatrix| sigma_max(m).unwrap_or(f64::NAN);
    sigma(&left).max(sigma(&right))
}

/// Golden-section steps of the peak refinement (interval shrinks by 0.618 each).
const GOLDEN_STEPS: usize = 28;

/// Refines a sampled maximum by golden-section search on `log ω` around the best sample.
fn refine_peak(f: &dyn Fn(f64) -> f64, omegas: &[f64], values: &[f64]) -> (f64, f64) {
    let (mut best_i, mut best) = (0, f64::NEG_INFINITY);
    for (i, &v) in values.iter().enumerate() {
        if v > best {
            best = v;
            best_i = i;
        }
    }
    let lo = omegas[best_i.saturating_sub(1)].ln();
    let hi = omegas[(best_i + 1).min(omegas.len() - 1)].ln();
    let (mut a, mut b) = (lo, hi);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c.exp()), f(d.exp()));
    for _ in 0..GOLDEN_STEPS {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c.exp());
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d.exp());
        }
    }
    let (w, v) = if fc > fd {
        (c.exp(), fc)
    } else {
        (d.exp(), fd)
    };
    if v > best {
        (w, v)
    } else {
        (omegas[best_i], best)
    }
}

/// Nominal floor: `max_ω f(ω)` over `omegas`, refined around the peak.
///
/// # Errors
/// [`FloorError::NoPerformanceBlock`] if the last block is not the full performance block;
/// [`FloorError::Lti`] for a pole on the imaginary axis.
pub fn nominal_floor(p: &StructuredPlant, omegas: &[f64]) -> Result<Floor, FloorError> {
    let part = perf_partition(p)?;
    let (n_meas, n_ctrl) = (p.n_meas(), p.n_ctrl());
    let ev = FrequencyEvaluator::new(p.sys());
    let mut values = Vec::with_capacity(omegas.len());
    for &w in omegas {
        values.push(pointwise(&ev.eval(w)?, &part, n_meas, n_ctrl));
    }
    let f = |w: f64| {
        ev.eval(w)
            .map(|pf| pointwise(&pf, &part, n_meas, n_ctrl))
            .unwrap_or(0.0)
    };
    let (omega, value) = refine_peak(&f, omegas, &values);
    Ok(Floor {
        value,
        omega,
        delta: Vec::new(),
    })
}

/// Floor over real parameter perturbations (module doc): the maximum over rays through the
/// vertices of the real-parameter box of `min(1/t, nominal floor of F_u(P, t v))`.
///
/// The real blocks must come first in the structure and be `1 × 1`; `max_t` caps the ray
/// length (so perturbed parameters stay physical).
///
/// # Errors
/// As [`nominal_floor`].
pub fn mixed_floor(p: &StructuredPlant, omegas: &[f64], max_t: f64) -> Result<Floor, FloorError> {
    let blocks = p.blocks();
    let n_real = blocks
        .blocks
        .iter()
        .take_while(|b| b.kind == BlockKind::Real && b.inputs == 1)
        .count();
    let rest = BlockStructure::new(blocks.blocks[n_real..].to_vec())?;
    // `F_u(P, δ)` with the real channels closed: the same `y`/`u`, the other blocks.
    let perturbed = |delta: &[f64]| -> Result<StructuredPlant, FloorError> {
        let closed = Partitioned::new(close_real(p.sys(), delta)?, p.n_meas(), p.n_ctrl())?;
        Ok(StructuredPlant::new(closed, rest.clone())?)
    };
    let nominal = nominal_floor(&perturbed(&vec![0.0; n_real])?, omegas)?;
    if n_real == 0 {
        return Ok(nominal);
    }
    let bound_at =
        |delta: &[f64]| -> Result<Floor, FloorError> { nominal_floor(&perturbed(delta)?, omegas) };
    // One ray per vertex, in parallel; min(1/t, h(t)) with h increasing along the ray is
    // maximal where 1/t = h(t): bisect on that crossing, keeping the best value seen.
    let rays: Vec<Result<Option<Floor>, FloorError>> = (0..(1u32 << n_real))
        .into_par_iter()
        .map(|mask| {
            let v: Vec<f64> = (0..n_real)
                .map(|i| if mask & (1 << i) != 0 { 1.0 } else { -1.0 })
                .collect();
            let (mut lo, mut hi) = (0.0f64, max_t);
            let mut ray_best: Option<Floor> = None;
            while hi - lo > RAY_TOLERANCE * max_t {
                let t = 0.5 * (lo + hi);
                let delta: Vec<f64> = v.iter().map(|x| x * t).collect();
                let f = bound_at(&delta)?;
                let value = f.value.min(1.0 / t);
                if ray_best.as_ref().is_none_or(|b| value > b.value) {
                    ray_best = Some(Floor {
                        value,
                        omega: f.omega,
                        delta,
                    });
                }
                if f.value < 1.0 / t {
                    lo = t;
                } else {
                    hi = t;
                }
            }
            Ok(ray_best)
        })
        .collect();
    let mut best = nominal;
    for r in rays {
        if let Some(r) = r? {
            if r.value > best.value {
                best = r;
            }
        }
    }
    Ok(best)
}

/// Closes the first `delta.len()` input/output channels with `diag(delta)`.
fn close_real(p: &StateSpace, delta: &[f64]) -> Result<StateSpace, LtiError> {
    let k = delta.len();
    if k == 0 {
        return Ok(p.clone());
    }
    let mut d = DMatrix::zeros(k, k);
    for (i, x) in delta.iter().enumerate() {
        d[(i, i)] = *x;
    }
    p.lft_upper(&StateSpace::gain(d))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Block;

    /// A plant whose control cannot reach one performance output: that output's transfer
    /// from w is the floor.
    #[test]
    fn uncontrollable_output_is_the_floor() {
        // z1 = g(s) w (u cannot reach it), z2 = w + u, y = w. g = 2/(s+1), peak 2 at ω=0.
        let a = DMatrix::from_row_slice(1, 1, &[-1.0]);
        let b = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let c = DMatrix::from_row_slice(3, 1, &[2.0, 0.0, 0.0]);
        let d = DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 1.0, 1.0, 1.0, 0.0]);
        let p = StateSpace::new(a, b, c, d).unwrap();
        let blocks = BlockStructure::new(vec![Block::full(1, 2)]).unwrap();
        let plant =
            StructuredPlant::new(Partitioned::new(p.clone(), 1, 1).unwrap(), blocks).unwrap();
        let w = crate::lti::logspace(1e-3, 1e3, 61);
        let f = nominal_floor(&plant, &w).unwrap();
        assert!((f.value - 2.0).abs() < 1e-5, "{f:?}");
        // And no controller does better: K = −1 cancels z2 and leaves z1.
        let k = StateSpace::gain(DMatrix::from_element(1, 1, -1.0));
        let cl = p.lft_lower(&k).unwrap();
        let g0 = cl.freq_response(0.0).unwrap();
        let s = g0.clone().singular_values()[0];
        assert!(s >= f.value - 1e-9);
    }
}
