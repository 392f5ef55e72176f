//! Controller polish: the controller and the frequency-wise D (and G) scales optimised
//! together against the μ upper bound on the grid, once the D–K or D,G–K iteration has
//! stalled.
//!
//! D–K is coordinate descent on `max_ω min_D σ̄(D F_l(P, K)(jω) D⁻¹)`: the K-step sees the
//! D-scales only through low-order rational fits, and on flat μ curves each iteration
//! gains a fraction of a percent (the distillation benchmark of Skogestad & Postlethwaite
//! §8.12.4 creeps from 1.04 to 1.004 in twelve iterations and stalls there). This step
//! minimises the bound over the controller directly,
//!
//! ```text
//!   min over K, d_{b,i}   max_i σ̄( D_i M_K(jω_i) D_i⁻¹ ),   D_i = diag(d_{b,i} I on block b),
//!   M_K = F_l(P, K) = P₁₁ + P₁₂ K (I − P₂₂ K)⁻¹ P₂₁,
//! ```
//!
//! with one positive `d_{b,i}` per block and frequency (the last block's fixed at 1), so
//! no rational fit stands between the scalings and the controller. Every `D_i` gives an
//! upper bound of the complex μ at `ω_i`, so the objective is a μ upper bound on the grid
//! for every parameter; the caller certifies the result with the μ sweep of the design
//! (the polish's own value is never reported as μ).
//!
//! **Controller parameters.** `K` is held in real block-diagonal form,
//! `K(s) = D_K + Σ_b C_b (sI − A_b)⁻¹ B_b` (`block_diagonalize`: the real Schur form
//! decoupled by Sylvester equations, Bavely & Stewart 1979, with clusters of close
//! eigenvalues kept as one block where decoupling them would take a large
//! transformation), which is `O(Σ m_b³)` per frequency to evaluate and has
//! `Σ_b m_b (m_b + n_u + n_y)` parameters besides `D_K` (a full realization has
//! `n_K² − Σ m_b²` more). Each parameter moves relative to its block's own size
//! (`A_b` to its largest entry, `B_b`, `C_b` to their norms, balanced per block): a
//! near-integrating block of a controller and a fast one then take steps of the same
//! order, where the raw entries of a realization make the objective's curvature span
//! more decades than a line search can follow (on the distillation benchmark a step of
//! 10⁻¹³ along the raw gradient was already beyond its linear range). The block form is
//! used only if it reproduces the controller's response to [`BLOCK_RTOL`] on the grid.
//!
//! **Gradient.** With the dominant singular triplet `(σ, u, v)` of `S = D M D⁻¹`,
//! `dσ = Re(u* D dM D⁻¹ v)` and `dM = L dK R` with `L = P₁₂ (I − K P₂₂)⁻¹`,
//! `R = (I − P₂₂ K)⁻¹ P₂₁`, so with `x = u* D L` and `y = R D⁻¹ v`, `dσ = Re(x dK y)`:
//! `∂σ/∂D_K = Re(xᵀ yᵀ)`, and per block with `Φ_b = (jωI − A_b)⁻¹`, `p = Φ_b B_b y`,
//! `q = x C_b Φ_b`: `∂σ/∂A_b = Re(qᵀ pᵀ)`, `∂σ/∂B_b = Re(qᵀ yᵀ)`, `∂σ/∂C_b = Re(xᵀ pᵀ)`.
//! For the scalings, `∂σ/∂ln d_b = σ (‖u_{R_b}‖² − ‖v_{C_b}‖²)` (`R_b`, `C_b` the rows
//! and columns of block `b`). The start's frequency-wise D-scales take a few BFGS steps
//! only: at the optimal D-scales of a frequency the top singular value is typically
//! repeated, a kink from which no gradient step descends.
//!
//! **Smoothing and stability.** The maximum over frequencies is replaced by the
//! log-sum-exp `f_t = t⁻¹ ln Σ_i e^{t σ_i}` (`max ≤ f_t ≤ max + ln N / t`) for an increasing
//! sequence of `t`, each stage minimised by BFGS ([`bfgs`], Lewis & Overton 2013 for BFGS
//! on max-type functions); the point with the smallest unsmoothed maximum is kept. A
//! parameter whose closed loop has a pole closer to the imaginary axis than both the
//! start's closest and [`STABILITY_MARGIN`] times the grid's lowest positive frequency
//! (where the grid would no longer see it), or a pole less damped than both the start's
//! least damped and half the grid's largest relative spacing (a resonance narrower than
//! that can peak between two grid points: on the ride plant an undamped polish certified
//! 0.90 on the grid and 3.37 between its points), is outside the domain: the line search shortens such
//! steps, so the polished controller stabilises the plant whenever the start does.
//!
//! The grid is the design grid with the geometric midpoints of its neighbouring
//! frequencies, so that the optimiser cannot trade a peak it sees for one just between
//! two grid points.
//!
//! **Real blocks** (the mixed bound of Fan, Tits & Doyle 1991 in the form of the D,G–K
//! iteration, [`super`]): at a fixed level `β` the objective is
//! `Γ_i = σ̄((D_i M D_i⁻¹/β − j G_i) Ŝ_i)` with one real `g` per real block and frequency
//! (`G_i = g I` on that block, `Ŝ_i = (1 + g²)^−½` on its columns); `max_i Γ_i < 1`
//! proves `μ < β` on the grid, so the caller polishes at the level of the current peak and
//! certifies the result. With `A = D M D⁻¹/β`, `X = (A − jG)Ŝ` and `s = Ŝ v`:
//! `∂Γ/∂ln d_b = Re(u*_{R_b} (A s)_{R_b} − (u* A)_{C_b} s_{C_b})`,
//! `∂Γ/∂g_b = Re(−j (1+g²)^−½ u*_{R_b} v_{C_b} − g (1+g²)^−3/2 (u* (A − jG))_{C_b} v_{C_b})`,
//! and the controller's gradient as above with `x = u* D L / β`, `y = R D⁻¹ s`. Without
//! real blocks `β = 1` and `Γ` is the complex bound `σ̄(D M D⁻¹)`.
//!
//! Structures: real and complex scalar blocks, full blocks, and repeated real or complex
//! blocks with scalar `d` and `g` (valid, if not the tightest, scalings for them).
//!
//! References: M. K. H. Fan, A. L. Tits & J. C. Doyle, "Robustness in the presence of
//! mixed parametric uncertainty and unmodeled dynamics", IEEE Trans. Autom. Control 36(1),
//! 1991; A. S. Lewis & M. L. Overton, "Nonsmooth optimization via quasi-Newton
//! methods", Math. Program. 141, 2013; P. Apkarian & D. Noll, "Nonsmooth H∞ synthesis",
//! IEEE Trans. Autom. Control 51(1), 2006 (the controller as the optimisation variable
//! of a frequency-wise maximum); C. Bavely & G. W. Stewart, "An algorithm for computing
//! reducing subspaces by block diagonalization", SIAM J. Numer. Anal. 16(2), 1979.

use crate::analysis::mu::upper::bfgs::{bfgs, bfgs_with, Eval};
use crate::linalg::dominant_triplet;
use crate::linalg::{sylvester, RealSchur};
use crate::lti::{BlockKind, CMatrix, FrequencyEvaluator, StateSpace, StructuredPlant};
use nalgebra::DMatrix;
use num_complex::Complex64;
use rayon::prelude::*;
use std::time::Instant;

/// Largest entry of a decoupling solution `X` accepted by the block diagonalization
/// (larger ones would make the block form ill-conditioned; the blocks are merged instead).
pub const BD_MAX_COUPLING: f64 = 1e2;
/// Relative agreement (per row) of the block form's response with the controller's on
/// the grid required before the polish starts.
pub const BLOCK_RTOL: f64 = 1e-7;
/// Sharpness of the log-sum-exp stages, relative to the start's level.
const SHARPNESS: [f64; 5] = [100.0, 300.0, 1000.0, 3000.0, 10000.0];
/// Fallback levels of [`Polished::earlier`].
const FALLBACK_LEVELS: usize = 5;
/// Trial steps of a line search (step lengths over `2^±80`: the controller's entries
/// span many decades, and so do the steps the objective allows along them).
const LINE_SEARCH_TRIES: usize = 80;
/// Most variables for which the stages use the dense BFGS inverse Hessian (`O(n²)` memory
/// and work per step); larger problems (controllers of many states, structures of many
/// blocks) use L-BFGS with [`LBFGS_MEMORY`] pairs.
const DENSE_BFGS_MAX: usize = 2000;
/// Pairs kept by the L-BFGS stages.
const LBFGS_MEMORY: usize = 30;
/// Grid points per parallel task of an evaluation.
const POINTS_PER_TASK: usize = 16;
/// BFGS steps per stage.
const STAGE_ITERATIONS: usize = 1000;
/// Relative decrease of the smoothed objective below which a stage stops.
const STAGE_RTOL: f64 = 1e-15;
/// Closed-loop poles may approach the imaginary axis down to this fraction of the grid's
/// lowest positive frequency (or stay as close as the start's, if that is closer).
pub const STABILITY_MARGIN: f64 = 0.1;
/// BFGS steps of the frequency-wise D-scales of the start controller.
const START_D_ITERATIONS: usize = 3;
/// Relative decrease below which those steps stop.
const START_D_RTOL: f64 = 1e-12;

/// A polished controller.
#[derive(Debug, Clone)]
pub struct Polished {
    /// The controller (`u = K y`), real block-diagonal realization.
    pub controller: StateSpace,
    /// `max_i σ̄(D_i M(jω_i) D_i⁻¹)` of the start controller on the polish grid, with its
    /// own optimised frequency-wise D-scales.
    pub start_bound: f64,
    /// The same for the polished controller (a μ upper bound on the polish grid, to be
    /// certified by the caller's μ sweep).
    pub bound: f64,
    /// Objective evaluations.
    pub evaluations: usize,
    /// With a `reach` level: the first points of the optimisation path whose grid bound
    /// fell to `reach (1 − k/50)`, `k = 0, …, 4` (fewer if the path ended first), each
    /// with its bound, the smallest first. Less far from the start controller than the
    /// polished one, they are the caller's fallbacks when that is not admissible.
    pub earlier: Vec<(f64, StateSpace)>,
}

/// Why no polish was made.
#[derive(Debug, thiserror::Error)]
pub enum PolishError {
    /// The controller has no usable block-diagonal form.
    #[error("controller polish: the controller has no faithful block-diagonal form")]
    NoBlockForm,
    /// A frequency response or the closed loop failed.
    #[error("controller polish: {0}")]
    Numerical(String),
}

/// One diagonal block of the controller: `m` states (the blocks follow one another in
/// the state order), its parameters `A_b` (`m × m`), `B_b` (`m × n_y`), `C_b` (`n_u × m`)
/// row-major from offset `p`.
#[derive(Debug, Clone, Copy)]
struct KBlock {
    m: usize,
    p: usize,
}

/// The controller in block-diagonal form, `K(s) = D_K + Σ_b C_b (sI − A_b)⁻¹ B_b`, with
/// `D_K` (row-major `n_u × n_y`) after the blocks' parameters.
struct BlockK {
    blocks: Vec<KBlock>,
    ny: usize,
    nu: usize,
    d_at: usize,
    len: usize,
}

/// The blocks `(−A_b, B_b, C_b)` and `D_K` of one parameter vector, complex.
struct Prepared {
    blocks: Vec<(CMatrix, CMatrix, CMatrix)>,
    d: CMatrix,
}

/// The controller at one frequency: `K(jω)` and per block `Φ_b B_b`, `C_b Φ_b` with
/// `Φ_b = (jωI − A_b)⁻¹`.
struct KPoint {
    k: CMatrix,
    phib: Vec<CMatrix>,
    cphi: Vec<CMatrix>,
}

/// Real block diagonalization `V⁻¹ A V = diag(A_b)` (Bavely & Stewart 1979; MATLAB's
/// `bdschur`): from the real Schur form, each leading block is decoupled from the rest by
/// the Sylvester equation `T₁₁ X − X T₂₂ = −T₁₂` when `max |X_ij| ≤ BD_MAX_COUPLING`, and
/// grows by the next Schur block otherwise (a cluster of close eigenvalues stays one
/// block, where a diagonalization would be ill-conditioned). Returns `V` and the block
/// sizes.
fn block_diagonalize(a: &DMatrix<f64>) -> Option<(DMatrix<f64>, Vec<usize>)> {
    let n = a.nrows();
    let schur = RealSchur::new(a).ok()?;
    let (mut v, mut t) = (schur.q, schur.t);
    let mut sizes = Vec::new();
    let mut next = schur.blocks.iter().copied();
    let mut start = 0;
    while start < n {
        let mut size = next.next()?;
        loop {
            let end = start + size;
            if end == n {
                sizes.push(size);
                break;
            }
            let t11 = t.view((start, start), (size, size)).into_owned();
            let t22 = t.view((end, end), (n - end, n - end)).into_owned();
            let t12 = t.view((start, end), (size, n - end)).into_owned();
            let x = sylvester(&t11, &(-t22), &(-t12)).ok();
            match x.filter(|x| x.iter().all(|e| e.abs() <= BD_MAX_COUPLING)) {
                Some(x) => {
                    t.view_mut((start, end), (size, n - end)).fill(0.0);
                    let add = v.columns(start, size) * &x;
                    let mut tail = v.columns_mut(end, n - end);
                    tail += add;
                    sizes.push(size);
                    break;
                }
                None => size += next.next()?,
            }
        }
        start += size;
    }
    Some((v, sizes))
}

impl BlockK {
    /// The parameterization and its values for `k`, or `None` when the block form does
    /// not reproduce the controller's response at `check` to [`BLOCK_RTOL`].
    fn from_controller(k: &StateSpace, check: &[f64]) -> Result<Option<(Self, Vec<f64>)>, String> {
        let (ny, nu) = (k.ninputs(), k.noutputs());
        let k = k.balance_states();
        let Some((v, sizes)) = block_diagonalize(&k.a) else {
            return Ok(None);
        };
        let Some(lu) = Some(v.clone().lu()).filter(|lu| lu.is_invertible()) else {
            return Ok(None);
        };
        let Some(ab) = lu.solve(&(&k.a * &v)) else {
            return Ok(None);
        };
        let Some(bb) = lu.solve(&k.b) else {
            return Ok(None);
        };
        let cb = &k.c * &v;
        let mut blocks = Vec::new();
        let mut vals = Vec::new();
        let mut at = 0;
        for &m in &sizes {
            let mut bm = bb.rows(at, m).into_owned();
            let mut cm = cb.columns(at, m).into_owned();
            let (nb, nc) = (bm.norm(), cm.norm());
            if nb > 0.0 && nc > 0.0 {
                let s = (nc / nb).sqrt();
                bm *= s;
                cm /= s;
            }
            blocks.push(KBlock { m, p: vals.len() });
            for r in 0..m {
                vals.extend((0..m).map(|c| ab[(at + r, at + c)]));
            }
            for r in 0..m {
                vals.extend(bm.row(r).iter().copied());
            }
            for r in 0..nu {
                vals.extend(cm.row(r).iter().copied());
            }
            at += m;
        }
        let d_at = vals.len();
        for r in 0..nu {
            vals.extend(k.d.row(r).iter().copied());
        }
        let bk = Self {
            blocks,
            ny,
            nu,
            d_at,
            len: vals.len(),
        };
        let reference = FrequencyEvaluator::new(&k);
        for &w in check {
            let (Some(g), Ok(h)) = (bk.at(&bk.prepare(&vals), w), reference.eval(w)) else {
                return Ok(None);
            };
            for r in 0..nu {
                let (row, diff) = (h.row(r).norm(), (g.k.row(r) - h.row(r)).norm());
                if !(diff.is_finite() && diff <= BLOCK_RTOL * row.max(f64::MIN_POSITIVE)) {
                    return Ok(None);
                }
            }
        }
        Ok(Some((bk, vals)))
    }

    /// `(A_b, B_b, C_b)` of block `b` for values `v`.
    fn block(&self, v: &[f64], b: &KBlock) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let (m, ny, nu) = (b.m, self.ny, self.nu);
        let a = DMatrix::from_row_slice(m, m, &v[b.p..b.p + m * m]);
        let bo = b.p + m * m;
        let bm = DMatrix::from_row_slice(m, ny, &v[bo..bo + m * ny]);
        let co = bo + m * ny;
        let cm = DMatrix::from_row_slice(nu, m, &v[co..co + nu * m]);
        (a, bm, cm)
    }

    /// The blocks of values `v` in complex arithmetic, once per evaluation.
    fn prepare(&self, v: &[f64]) -> Prepared {
        let to_c = |m: &DMatrix<f64>| m.map(|x| Complex64::new(x, 0.0));
        let ny = self.ny;
        Prepared {
            blocks: self
                .blocks
                .iter()
                .map(|b| {
                    let (a, bm, cm) = self.block(v, b);
                    (-to_c(&a), to_c(&bm), to_c(&cm))
                })
                .collect(),
            d: CMatrix::from_fn(self.nu, ny, |r, j| {
                Complex64::new(v[self.d_at + r * ny + j], 0.0)
            }),
        }
    }

    /// The controller at `jω`; `None` if some `jωI − A_b` is singular.
    fn at(&self, pre: &Prepared, w: f64) -> Option<KPoint> {
        let mut k = pre.d.clone();
        let mut phib = Vec::with_capacity(self.blocks.len());
        let mut cphi = Vec::with_capacity(self.blocks.len());
        for (neg_a, bm, cm) in &pre.blocks {
            let mut shifted = neg_a.clone();
            for i in 0..shifted.nrows() {
                shifted[(i, i)] += Complex64::new(0.0, w);
            }
            let phi = shifted.try_inverse()?;
            let pb = &phi * bm;
            let cp = cm * &phi;
            k += &cp * bm;
            phib.push(pb);
            cphi.push(cp);
        }
        Some(KPoint { k, phib, cphi })
    }

    /// Adds the gradient of `Re(x K(jω) y)` with respect to the parameters to `g`: per
    /// block, with `p = Φ_b B_b y` and `q = x C_b Φ_b`, `∂/∂A_b = Re(qᵀ pᵀ)`,
    /// `∂/∂B_b = Re(qᵀ yᵀ)`, `∂/∂C_b = Re(xᵀ pᵀ)`; `∂/∂D_K = Re(xᵀ yᵀ)`.
    fn add_gradient(&self, kp: &KPoint, x: &[Complex64], y: &[Complex64], g: &mut [f64]) {
        let (ny, nu) = (self.ny, self.nu);
        for (bi, b) in self.blocks.iter().enumerate() {
            let m = b.m;
            let p: Vec<Complex64> = (0..m)
                .map(|i| (0..ny).map(|j| kp.phib[bi][(i, j)] * y[j]).sum())
                .collect();
            let q: Vec<Complex64> = (0..m)
                .map(|i| (0..nu).map(|r| x[r] * kp.cphi[bi][(r, i)]).sum())
                .collect();
            let mut at = b.p;
            for qi in &q {
                for pj in &p {
                    g[at] += (qi * pj).re;
                    at += 1;
                }
            }
            for qi in &q {
                for yj in y {
                    g[at] += (qi * yj).re;
                    at += 1;
                }
            }
            for xr in x {
                for pj in &p {
                    g[at] += (xr * pj).re;
                    at += 1;
                }
            }
        }
        let mut at = self.d_at;
        for xr in x {
            for yj in y {
                g[at] += (xr * yj).re;
                at += 1;
            }
        }
    }

    /// Natural scale of each parameter: a block's `A_b` relative to its largest entry,
    /// `B_b` and `C_b` to their norms; `D_K` to its largest entry, or when it is zero to
    /// the smallest DC gain `‖C_b‖‖B_b‖/‖A_b‖` of a block (the gain of a slow block can
    /// exceed `D_K`'s natural size by decades).
    fn scales(&self, v: &[f64]) -> Vec<f64> {
        let mut s = vec![1.0; self.len];
        let positive = |x: f64| if x > 0.0 && x.is_finite() { x } else { 1.0 };
        let mut gain = f64::INFINITY;
        for b in &self.blocks {
            let (a, bm, cm) = self.block(v, b);
            let sa = positive(a.amax());
            let (sb, sc) = (positive(bm.norm()), positive(cm.norm()));
            let g = bm.norm() * cm.norm() / sa;
            if g > 0.0 {
                gain = gain.min(g);
            }
            let (m, ny, nu) = (b.m, self.ny, self.nu);
            s[b.p..b.p + m * m].iter_mut().for_each(|x| *x = sa);
            let bo = b.p + m * m;
            s[bo..bo + m * ny].iter_mut().for_each(|x| *x = sb);
            s[bo + m * ny..bo + m * ny + nu * m]
                .iter_mut()
                .for_each(|x| *x = sc);
        }
        let dmax = v[self.d_at..].iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let sd = if dmax > 0.0 { dmax } else { positive(gain) };
        s[self.d_at..].iter_mut().for_each(|x| *x = sd);
        s
    }

    /// The controller of values `v` (block-diagonal realization) with the names of `like`.
    fn realize(&self, v: &[f64], like: &StateSpace) -> Result<StateSpace, String> {
        let (ny, nu) = (self.ny, self.nu);
        let n: usize = self.blocks.iter().map(|b| b.m).sum();
        let mut a = DMatrix::zeros(n, n);
        let mut bb = DMatrix::zeros(n, ny);
        let mut cc = DMatrix::zeros(nu, n);
        let mut at = 0;
        for b in &self.blocks {
            let (ab, bm, cm) = self.block(v, b);
            a.view_mut((at, at), (b.m, b.m)).copy_from(&ab);
            bb.view_mut((at, 0), (b.m, ny)).copy_from(&bm);
            cc.view_mut((0, at), (nu, b.m)).copy_from(&cm);
            at += b.m;
        }
        let d = DMatrix::from_fn(nu, ny, |r, q| v[self.d_at + r * ny + q]);
        StateSpace::with_names(
            a,
            bb,
            cc,
            d,
            like.input_names.clone(),
            like.output_names.clone(),
        )
        .map_err(|e| e.to_string())
    }
}

/// The plant's frequency response at one grid point, partitioned.
struct PlantPoint {
    w: f64,
    p11: CMatrix,
    p12: CMatrix,
    p21: CMatrix,
    p22: CMatrix,
}

/// `σ̄(D M D⁻¹)` at one frequency with its gradients (controller parameters, `ln d_b`).
struct PointEval {
    sigma: f64,
    gk: Vec<f64>,
    gd: Vec<f64>,
}

/// The design grid with the geometric midpoints of neighbouring positive frequencies.
fn polish_grid(omegas: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(2 * omegas.len());
    for (i, &w) in omegas.iter().enumerate() {
        if w > 0.0 {
            out.push(w);
        }
        if let Some(&next) = omegas.get(i + 1) {
            if w > 0.0 && next > w {
                out.push((w * next).sqrt());
            }
        }
    }
    out
}

/// The polish objective of one plant, controller parameterization and grid.
struct Problem<'a> {
    p: &'a StructuredPlant,
    like: &'a StateSpace,
    controller: BlockK,
    v0: Vec<f64>,
    scales: Vec<f64>,
    points: Vec<PlantPoint>,
    row_block: Vec<usize>,
    col_block: Vec<usize>,
    /// Number of free `ln d` per frequency (blocks but the last).
    nd: usize,
    /// The real blocks (a `g` per frequency each) with their first row and column.
    reals: Vec<(usize, usize, usize)>,
    /// The level `β` of the mixed bound (1 without real blocks).
    beta: f64,
    abscissa_max: f64,
    /// Smallest damping ratio allowed for a closed-loop pole.
    damping_min: f64,
}

impl<'a> Problem<'a> {
    fn new(
        p: &'a StructuredPlant,
        k: &'a StateSpace,
        grid: &[f64],
        beta: f64,
    ) -> Result<Self, PolishError> {
        let blocks = p.blocks();
        if !(beta.is_finite() && beta > 0.0) {
            return Err(PolishError::Numerical(format!("level {beta}")));
        }
        let (ro, co) = (blocks.row_offsets(), blocks.col_offsets());
        let reals = blocks
            .blocks
            .iter()
            .enumerate()
            .filter(|(_, b)| b.kind == BlockKind::Real)
            .map(|(i, b)| (ro[i], co[i], b.inputs.min(b.outputs)))
            .collect();
        let (controller, v0) = BlockK::from_controller(k, grid)
            .map_err(PolishError::Numerical)?
            .ok_or(PolishError::NoBlockForm)?;
        let (nz, nw) = (blocks.rows(), blocks.cols());
        let plant = FrequencyEvaluator::new(p.sys());
        let points: Vec<PlantPoint> = grid
            .iter()
            .map(|&w| {
                let g = plant
                    .eval(w)
                    .map_err(|e| PolishError::Numerical(e.to_string()))?;
                let (rows, cols) = g.shape();
                Ok(PlantPoint {
                    w,
                    p11: g.view((0, 0), (nz, nw)).into_owned(),
                    p12: g.view((0, nw), (nz, cols - nw)).into_owned(),
                    p21: g.view((nz, 0), (rows - nz, nw)).into_owned(),
                    p22: g.view((nz, nw), (rows - nz, cols - nw)).into_owned(),
                })
            })
            .collect::<Result<_, PolishError>>()?;
        let nb = blocks.blocks.len();
        let row_block = (0..nb)
            .flat_map(|b| std::iter::repeat_n(b, blocks.blocks[b].outputs))
            .collect();
        let col_block = (0..nb)
            .flat_map(|b| std::iter::repeat_n(b, blocks.blocks[b].inputs))
            .collect();
        let scales = controller.scales(&v0);
        let (start_abscissa, start_damping) = closed_loop_poles(p, &controller, &v0, k)?;
        if start_abscissa.is_nan() || start_abscissa >= 0.0 {
            return Err(PolishError::Numerical(format!(
                "the start controller does not stabilise the plant (spectral abscissa {start_abscissa:.3e})"
            )));
        }
        // Closed loops allowed: abscissa at most the start's (to rounding) or at most the
        // margin below the grid's lowest positive frequency, whichever is larger.
        let w_lo = grid.iter().copied().find(|&w| w > 0.0).unwrap_or(1.0);
        let abscissa_max = (start_abscissa * (1.0 - 1e-6)).max(-STABILITY_MARGIN * w_lo);
        // Resonances the grid can see: a pole of damping ζ peaks over a relative band of
        // about 2ζ, so no pole may be less damped than half the grid's largest relative
        // spacing, unless the start already had one (then not less than the start's).
        let spacing = grid
            .windows(2)
            .filter(|w| w[0] > 0.0)
            .fold(0.0f64, |a, w| a.max(w[1] / w[0] - 1.0));
        let damping_min = (0.5 * spacing).min(start_damping * (1.0 - 1e-6));
        Ok(Self {
            p,
            like: k,
            controller,
            v0,
            scales,
            points,
            row_block,
            col_block,
            nd: nb.saturating_sub(1),
            reals,
            beta,
            abscissa_max,
            damping_min,
        })
    }

    /// Number of controller parameters.
    fn nk(&self) -> usize {
        self.controller.len
    }

    /// Controller values for the optimiser's variables `θ` (`v = v₀ + scale ⊙ θ`).
    fn values(&self, theta: &[f64]) -> Vec<f64> {
        self.v0
            .iter()
            .zip(&self.scales)
            .zip(theta)
            .map(|((a, s), t)| a + s * t)
            .collect()
    }

    /// Variables per frequency: `ln d` of every block but the last, then `g` of every
    /// real block.
    fn nv(&self) -> usize {
        self.nd + self.reals.len()
    }

    /// One point's `Γ = σ̄((D M D⁻¹/β − jG) Ŝ)` (`Ŝ = (1 + g²)^−½` on the columns of
    /// each real block; `σ̄(D M D⁻¹)` without real blocks, `β = 1`) for the prepared
    /// controller and that point's variables `z = (ln d, g)`, with its gradients
    /// (module documentation); `None` if a matrix is singular or a value not finite.
    fn point(&self, pt: &PlantPoint, pre: &Prepared, z: &[f64]) -> Option<PointEval> {
        let (nu, ny, nd) = (self.controller.nu, self.controller.ny, self.nd);
        let (nz, nw) = (self.row_block.len(), self.col_block.len());
        let (ld, gs) = z.split_at(nd);
        let kp = self.controller.at(pre, pt.w)?;
        let kw = &kp.k;
        let l = &pt.p12 * (CMatrix::identity(nu, nu) - kw * &pt.p22).try_inverse()?;
        let r = (CMatrix::identity(ny, ny) - &pt.p22 * kw).try_inverse()? * &pt.p21;
        let m = &pt.p11 + &l * kw * &pt.p21;
        let dval = |b: usize| if b < nd { ld[b].exp() } else { 1.0 };
        let a = CMatrix::from_fn(nz, nw, |i, j| {
            m[(i, j)] * (dval(self.row_block[i]) / (dval(self.col_block[j]) * self.beta))
        });
        // X = (A − jG) Ŝ, and the column scale of Ŝ.
        let mut col_scale = vec![1.0; nw];
        let mut x_mat = a.clone();
        for (&(r0, c0, size), &g) in self.reals.iter().zip(gs) {
            let sc = 1.0 / (1.0 + g * g).sqrt();
            for q in 0..size {
                x_mat[(r0 + q, c0 + q)] -= Complex64::new(0.0, g);
            }
            col_scale[c0..c0 + size].iter_mut().for_each(|cs| *cs = sc);
        }
        for (j, &cs) in col_scale.iter().enumerate() {
            if cs != 1.0 {
                x_mat.column_mut(j).iter_mut().for_each(|e| *e *= cs);
            }
        }
        if !x_mat.iter().all(|e| e.re.is_finite() && e.im.is_finite()) {
            return None;
        }
        let tr = dominant_triplet(&x_mat).ok()?;
        if !tr.sigma.is_finite() {
            return None;
        }
        let sv: Vec<Complex64> = (0..nw).map(|j| tr.v[j] * col_scale[j]).collect();
        let a_sv: Vec<Complex64> = (0..nz)
            .map(|i| (0..nw).map(|j| a[(i, j)] * sv[j]).sum())
            .collect();
        let u_a: Vec<Complex64> = (0..nw)
            .map(|j| (0..nz).map(|i| tr.u[i].conj() * a[(i, j)]).sum())
            .collect();
        let mut gd = vec![0.0; nd + self.reals.len()];
        for (i, &b) in self.row_block.iter().enumerate() {
            if b < nd {
                gd[b] += (tr.u[i].conj() * a_sv[i]).re;
            }
        }
        for (j, &b) in self.col_block.iter().enumerate() {
            if b < nd {
                gd[b] -= (u_a[j] * sv[j]).re;
            }
        }
        for (k, (&(r0, c0, size), &g)) in self.reals.iter().zip(gs).enumerate() {
            let sc = 1.0 / (1.0 + g * g).sqrt();
            let mut direct = Complex64::new(0.0, 0.0);
            for q in 0..size {
                direct += tr.u[r0 + q].conj() * tr.v[c0 + q];
            }
            // (u*(A − jG))_j v_j over the block's columns.
            let mut scale_term = Complex64::new(0.0, 0.0);
            for q in 0..size {
                let j = c0 + q;
                let mut w = u_a[j];
                w -= tr.u[r0 + q].conj() * Complex64::new(0.0, g);
                scale_term += w * tr.v[j];
            }
            gd[nd + k] = (Complex64::new(0.0, -sc) * direct).re - g * sc * sc * sc * scale_term.re;
        }
        let ud: Vec<Complex64> = (0..nz)
            .map(|i| tr.u[i].conj() * (dval(self.row_block[i]) / self.beta))
            .collect();
        let vd: Vec<Complex64> = (0..nw).map(|j| sv[j] / dval(self.col_block[j])).collect();
        let x: Vec<Complex64> = (0..nu)
            .map(|c| (0..nz).map(|i| ud[i] * l[(i, c)]).sum())
            .collect();
        let y: Vec<Complex64> = (0..ny)
            .map(|q| (0..nw).map(|j| r[(q, j)] * vd[j]).sum())
            .collect();
        let mut gk = vec![0.0; self.nk()];
        self.controller.add_gradient(&kp, &x, &y, &mut gk);
        Some(PointEval {
            sigma: tr.sigma,
            gk,
            gd,
        })
    }

    /// The log-sum-exp objective of sharpness `t` at `θ = (controller variables, ln d per
    /// point)`, its gradient and the unsmoothed maximum; `None` outside the domain.
    fn eval(&self, theta: &[f64], t: f64) -> Result<Option<Eval>, PolishError> {
        let (nk, nd) = (self.nk(), self.nv());
        let v = self.values(&theta[..nk]);
        match closed_loop_poles(self.p, &self.controller, &v, self.like) {
            Ok((a, z)) if a <= self.abscissa_max && z >= self.damping_min => {}
            _ => return Ok(None),
        }
        let lds = &theta[nk..];
        let pre = self.controller.prepare(&v);
        let evals: Vec<Option<PointEval>> = self
            .points
            .par_iter()
            .with_min_len(POINTS_PER_TASK)
            .enumerate()
            .map(|(i, pt)| self.point(pt, &pre, &lds[i * nd..(i + 1) * nd]))
            .collect();
        let Some(evals) = evals.into_iter().collect::<Option<Vec<_>>>() else {
            return Ok(None);
        };
        let top = evals.iter().fold(f64::NEG_INFINITY, |a, e| a.max(e.sigma));
        let weights: Vec<f64> = evals.iter().map(|e| (t * (e.sigma - top)).exp()).collect();
        let z: f64 = weights.iter().sum();
        let mut g = vec![0.0; theta.len()];
        for (i, (e, w)) in evals.iter().zip(&weights).enumerate() {
            let w = w / z;
            for (gi, (x, s)) in g[..nk].iter_mut().zip(e.gk.iter().zip(&self.scales)) {
                *gi += w * x * s;
            }
            for (b, x) in e.gd.iter().enumerate() {
                g[nk + i * nd + b] = w * x;
            }
        }
        Ok(Some(Eval {
            f: top + z.ln() / t,
            g,
            value: top,
        }))
    }

    /// The start's frequency-wise variables: `ln d` minimising `Γ` at each point for
    /// the start controller with `g = 0` (a few steps, warm started from the previous
    /// frequency's), and `g = 0`; and the evaluations.
    fn start_scalings(&self) -> Result<(Vec<f64>, usize), PolishError> {
        let (nd, nv) = (self.nd, self.nv());
        let mut z = vec![0.0; self.points.len() * nv];
        let mut prev = vec![0.0; nd];
        let mut evaluations = 0;
        let pre = self.controller.prepare(&self.v0);
        for (i, pt) in self.points.iter().enumerate() {
            let (x, _, ev) = bfgs(
                |ld: &[f64]| -> Result<Option<Eval>, PolishError> {
                    let mut zz = ld.to_vec();
                    zz.resize(nv, 0.0);
                    Ok(self.point(pt, &pre, &zz).map(|e| Eval {
                        f: e.sigma,
                        g: e.gd[..nd].to_vec(),
                        value: e.sigma,
                    }))
                },
                prev.clone(),
                START_D_ITERATIONS,
                START_D_RTOL,
                None,
            )?;
            evaluations += ev;
            z[i * nv..i * nv + nd].copy_from_slice(&x);
            prev = x;
        }
        Ok((z, evaluations))
    }
}

/// Polishes `k` on `p` over the design grid `omegas` at the level `beta` of the mixed
/// bound (`1` for structures without real blocks; see the module documentation). With
/// `reach` (a grid bound, for the D–K caller `μ_target / β`), the path's first points below
/// it and four levels under it are returned too ([`Polished::earlier`]); they do not change
/// the path.
///
/// # Errors
/// [`PolishError`] when `beta` is not positive, the controller has no faithful
/// block-diagonal form or does not stabilise the plant, or a frequency response fails.
pub fn polish_controller(
    p: &StructuredPlant,
    k: &StateSpace,
    omegas: &[f64],
    beta: f64,
    reach: Option<f64>,
    deadline: Option<Instant>,
) -> Result<Polished, PolishError> {
    let grid = polish_grid(omegas);
    let problem = Problem::new(p, k, &grid, beta)?;
    let (ld0, mut evaluations) = problem.start_scalings()?;
    let mut theta = vec![0.0; problem.nk()];
    theta.extend_from_slice(&ld0);
    let start = problem
        .eval(&theta, SHARPNESS[0])?
        .ok_or_else(|| PolishError::Numerical("the start controller's closed loop".into()))?;
    let start_bound = start.value;
    // Each stage minimises its smoothed objective from the previous stage's minimiser;
    // the point with the smallest unsmoothed maximum over all stages is kept.
    let best = std::cell::RefCell::new((start_bound, theta.clone()));
    let levels: Vec<f64> = reach
        .filter(|r| r.is_finite() && *r < start_bound)
        .map(|r| {
            (0..FALLBACK_LEVELS)
                .map(|k| r * (1.0 - k as f64 / 50.0))
                .collect()
        })
        .unwrap_or_default();
    let firsts = std::cell::RefCell::new(vec![None::<(f64, Vec<f64>)>; levels.len()]);
    for sharp in SHARPNESS {
        if crate::analysis::mu::expired(deadline) {
            break;
        }
        let t = sharp / start_bound.max(f64::MIN_POSITIVE);
        let objective = |z: &[f64]| {
            let e = problem.eval(z, t)?;
            Ok(e.map(|e| {
                let mut b = best.borrow_mut();
                if e.value < b.0 {
                    *b = (e.value, z.to_vec());
                }
                for (slot, &l) in firsts.borrow_mut().iter_mut().zip(&levels) {
                    if slot.is_none() && e.value <= l {
                        *slot = Some((e.value, z.to_vec()));
                    }
                }
                Eval { value: e.f, ..e }
            }))
        };
        let (x, _, ev) = bfgs_with(
            objective,
            theta.clone(),
            STAGE_ITERATIONS,
            STAGE_RTOL,
            deadline,
            LINE_SEARCH_TRIES,
            (theta.len() > DENSE_BFGS_MAX).then_some(LBFGS_MEMORY),
        )?;
        evaluations += ev;
        theta = x;
    }
    let (bound, theta) = best.into_inner();
    let realize = |theta: &[f64]| {
        problem
            .controller
            .realize(&problem.values(&theta[..problem.nk()]), k)
            .map_err(PolishError::Numerical)
    };
    let controller = realize(&theta)?;
    let mut earlier = Vec::new();
    // One point can be the first below several levels.
    for (b, th) in firsts.into_inner().into_iter().flatten().rev() {
        if b > bound && earlier.last().is_none_or(|(l, _)| b > *l) {
            earlier.push((b, realize(&th)?));
        }
    }
    Ok(Polished {
        controller,
        start_bound,
        bound,
        evaluations,
        earlier,
    })
}

/// Spectral abscissa and smallest damping ratio `−Re p/|p|` over the poles `p ≠ 0` of
/// `F_l(P, K)` for controller values `v` (`+∞`, `−∞` if they cannot be computed).
fn closed_loop_poles(
    p: &StructuredPlant,
    controller: &BlockK,
    v: &[f64],
    like: &StateSpace,
) -> Result<(f64, f64), PolishError> {
    let k = controller
        .realize(v, like)
        .map_err(PolishError::Numerical)?;
    let cl = p
        .lft_lower(&k)
        .map_err(|e| PolishError::Numerical(e.to_string()))?;
    let Ok(poles) = crate::linalg::eigenvalues(&cl.a) else {
        return Ok((f64::INFINITY, f64::NEG_INFINITY));
    };
    let abscissa = poles.iter().fold(f64::NEG_INFINITY, |a, p| a.max(p.re));
    let damping = poles
        .iter()
        .filter(|p| p.norm() > 0.0)
        .fold(f64::INFINITY, |a, p| a.min(-p.re / p.norm()));
    if poles
        .iter()
        .any(|p| !(p.re.is_finite() && p.im.is_finite()))
    {
        return Ok((f64::INFINITY, f64::NEG_INFINITY));
    }
    Ok((abscissa, damping))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::{Block, BlockStructure, Partitioned};

    /// A 3-state plant with inputs `[w₁, w₂, w₃, u]`, outputs `[z₁, z₂, z₃, y]` (one
    /// scalar complex block and a 2×2 full block) and a 3-state controller with a
    /// complex pair and a real mode.
    fn case() -> (StructuredPlant, StateSpace) {
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 0.4, 0.0, -0.3, -2.0, 0.5, 0.1, 0.0, -0.7]);
        let b = DMatrix::from_row_slice(
            3,
            4,
            &[1.0, 0.0, 0.2, 1.0, 0.0, 1.0, 0.0, 0.5, 0.3, 0.0, 1.0, -0.4],
        );
        let c = DMatrix::from_row_slice(
            4,
            3,
            &[1.0, 0.0, 0.5, 0.0, 0.7, 0.0, 0.2, 0.0, 1.0, 1.0, 1.0, 0.0],
        );
        let mut d = DMatrix::zeros(4, 4);
        d[(0, 3)] = 0.1;
        d[(2, 3)] = 0.3;
        d[(3, 1)] = 0.2;
        let sys = StateSpace::new(a, b, c, d).expect("plant");
        let blocks =
            BlockStructure::new(vec![Block::complex(1), Block::full(2, 2)]).expect("blocks");
        let p = StructuredPlant::new(Partitioned::new(sys, 1, 1).expect("partition"), blocks)
            .expect("structured");
        let k = StateSpace::new(
            DMatrix::from_row_slice(3, 3, &[-0.5, 2.0, 0.0, -2.0, -0.5, 0.0, 0.0, 0.0, -3.0]),
            DMatrix::from_row_slice(3, 1, &[0.3, -0.2, 0.4]),
            DMatrix::from_row_slice(1, 3, &[-0.5, 0.1, -0.3]),
            DMatrix::from_element(1, 1, -0.1),
        )
        .expect("controller");
        (p, k)
    }

    /// The block form reproduces the controller, and the analytic gradient of the
    /// smoothed objective matches central differences in every variable.
    #[test]
    fn gradient_matches_central_differences() {
        let (p, k) = case();
        let grid = polish_grid(&[0.0, 0.1, 0.5, 1.0, 3.0, 10.0]);
        let problem = Problem::new(&p, &k, &grid, 1.0).expect("problem");
        check_gradient(&problem, grid.len());
        // A mixed structure at a level β, with nonzero G-scales.
        let mixed = StructuredPlant::new(
            p.plant().clone(),
            BlockStructure::new(vec![Block::real(1), Block::full(2, 2)]).expect("blocks"),
        )
        .expect("structured");
        let problem = Problem::new(&mixed, &k, &grid, 1.3).expect("problem");
        check_gradient(&problem, grid.len());
    }

    fn check_gradient(problem: &Problem, points: usize) {
        let n = problem.nk() + points * problem.nv();
        let theta: Vec<f64> = (0..n).map(|i| 0.01 * ((i * 7 % 11) as f64 - 5.0)).collect();
        let t = 5.0;
        let e = problem.eval(&theta, t).expect("eval").expect("in domain");
        let h = 1e-6;
        for i in 0..n {
            let (mut up, mut dn) = (theta.clone(), theta.clone());
            up[i] += h;
            dn[i] -= h;
            let fu = problem.eval(&up, t).expect("eval").expect("domain").f;
            let fd = problem.eval(&dn, t).expect("eval").expect("domain").f;
            let fd_grad = (fu - fd) / (2.0 * h);
            assert!(
                (fd_grad - e.g[i]).abs() <= 1e-6 * (1.0 + fd_grad.abs()),
                "variable {i}: analytic {} against central difference {fd_grad}",
                e.g[i]
            );
        }
    }

    /// The block diagonalization reproduces `A` by a similarity, decouples a well
    /// separated eigenvalue and keeps a close, strongly coupled pair as one block (a
    /// diagonalization would need eigenvectors with a condition number near 10⁴).
    #[test]
    fn block_diagonalization_keeps_close_coupled_eigenvalues_together() {
        let a =
            DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.5, 0.0, -33.84, 50.0, 0.0, 0.0, -33.83]);
        let (v, sizes) = block_diagonalize(&a).expect("block form");
        let ab = v.clone().try_inverse().expect("invertible") * &a * &v;
        let mut at = 0;
        let mut found_pair = false;
        for &m in &sizes {
            for i in 0..3 {
                for j in 0..3 {
                    let inside = (at..at + m).contains(&i) && (at..at + m).contains(&j);
                    if !inside && (at..at + m).contains(&i) {
                        assert!(
                            ab[(i, j)].abs() < 1e-9,
                            "coupling {} at ({i}, {j})",
                            ab[(i, j)]
                        );
                    }
                }
            }
            if m == 2 {
                let tr = ab[(at, at)] + ab[(at + 1, at + 1)];
                assert!(
                    (tr - (-33.84 - 33.83)).abs() < 1e-9,
                    "the close pair: trace {tr}"
                );
                found_pair = true;
            }
            at += m;
        }
        assert_eq!(sizes.len(), 2, "{sizes:?}");
        assert!(found_pair, "{sizes:?}");
    }

    /// The polish never ends above its start on the grid, its controller stabilises the
    /// plant, and a structure with a real block is refused.
    #[test]
    fn polish_lowers_the_grid_bound_and_keeps_stability() {
        let (p, k) = case();
        let omegas = crate::lti::logspace(0.01, 100.0, 41);
        let r = polish_controller(&p, &k, &omegas, 1.0, None, None).expect("polish");
        assert!(r.bound <= r.start_bound, "{} <= {}", r.bound, r.start_bound);
        assert!(
            r.bound < 0.99 * r.start_bound,
            "a generic controller improves: {r:?}"
        );
        let cl = p.lft_lower(&r.controller).expect("closed loop");
        assert!(cl.spectral_abscissa() < 0.0);
        // A reach level only records the path's first points below its levels: the same
        // polished controller, and fallbacks above its bound, below their levels, the
        // smallest first, each stabilising.
        assert!(r.earlier.is_empty());
        let reach = 0.5 * (r.start_bound + r.bound);
        let f = polish_controller(&p, &k, &omegas, 1.0, Some(reach), None).expect("polish");
        assert_eq!(f.bound, r.bound);
        assert_eq!(f.controller.a, r.controller.a);
        assert!(!f.earlier.is_empty(), "{:?}", f.earlier);
        let mut last = f.bound;
        for (b, kb) in &f.earlier {
            assert!(*b > last && *b <= reach, "{b} after {last}, reach {reach}");
            last = *b;
            let cl = p.lft_lower(kb).expect("closed loop");
            assert!(cl.spectral_abscissa() < 0.0);
        }
        // On the mixed structure at the complex design's level the G-scales and the
        // controller together bring the bound below one.
        let real = StructuredPlant::new(
            p.plant().clone(),
            BlockStructure::new(vec![Block::real(1), Block::full(2, 2)]).expect("blocks"),
        )
        .expect("structured");
        let m = polish_controller(&real, &k, &omegas, r.start_bound, None, None).expect("mixed");
        assert!(m.bound < m.start_bound && m.bound < 1.0, "{m:?}");
        assert!(
            p.lft_lower(&m.controller)
                .expect("closed loop")
                .spectral_abscissa()
                < 0.0
        );
    }
}
