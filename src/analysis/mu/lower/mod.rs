//! Lower bound of mixed μ from an explicit destabilising perturbation.
//!
//! # The bound
//! Any `Δ` in the structure with `det(I − M Δ) = 0` gives `μ_Δ(M) ≥ 1/σ̄(Δ)`. So a lower
//! bound is certified by exhibiting such a `Δ` (`q×p`, block diagonal, real `δ I` on the
//! real blocks — for the real blocks these are worst-case parameter values) and checking
//! `σ̄(Δ) = 1/value` and `σ_min(I − N Δ) ≈ 0` for the balanced `N` below.
//!
//! # Method
//! 1. Power iteration (Packard & Doyle 1993, §7; the real blocks as in Young & Doyle 1990
//!    with the sign choice of their vertex case): with unit vectors `a ∈ C^p`, `w ∈ C^q`,
//!    ```text
//!      β a = M b,   z_i = (‖w_i‖/‖a_i‖) a_i (full),  z_i = δ̄_i w_i (scalars),
//!      ν w = M* z,  b_i = (‖a_i‖/‖w_i‖) w_i (full),  b_i = δ_i a_i  (scalars),
//!    ```
//!    with `δ_i = (a_i* w_i)/|a_i* w_i|` for complex and `sign Re(a_i* w_i)` for real
//!    scalars. At a fixed point `Δ a = b`, `Δ* w = z` for the unit-norm `Δ` built from the
//!    vectors, so `M Δ a = β a`. Runs start from the upper bound's worst-case direction
//!    (when given) and from [`MuOptions::lower_restarts`] SplitMix64-seeded random vectors.
//!    With a certified upper-bound hint, the first run is evaluated and checked alone
//!    first: if it meets the upper bound to a relative `1e-4` it is returned at once (no
//!    other run can gain more than that), which is the common case in sweeps.
//! 2. From each run build the unit-norm structured `Δ` aligning `a_i` with `b_i` and take
//!    an eigenvalue `λ` of `Δ M`: for purely complex structures the largest `|λ|`, and
//!    `Δ/λ` is destabilising; with real blocks `λ` must be real, so the largest
//!    nearly-real eigenvalues are polished by a minimum-norm Newton iteration on
//!    `Im λ = 0` over the common phase of the complex blocks and the real `δ_i` (kept in
//!    `[−1, 1]`), with the analytic sensitivities `dλ = y* dΔ M x / (y* x)` (`x`, `y` right
//!    and left eigenvectors by inverse iteration); real parameters at a bound whose step
//!    points outwards are held (active set), steps are halved until `|Im λ|/|λ|`
//!    decreases, and the iteration stops at the eigenvalue's rounding level.
//!    `value = |Re λ| / σ̄(Δ)`. Only the three runs (`POLISHED_RUNS`) with the largest
//!    power-iteration gain are polished.
//! 3. Optionally ([`MuOptions::lower_local_search`]) a projected-gradient ascent of
//!    `|λ|/σ̄(Δ)` along `Im λ = 0` over the free real parameters from the best candidate,
//!    each step polished again; for purely real structures (where the sign rule of the
//!    power iteration is often poor) also seeded random parameter vectors in the box.
//! 4. For structures with a repeated real block `δ I_k` (k ≥ 2) or only real blocks, with
//!    the local search on and no candidate within `1e-4` of a certified upper bound: the
//!    real-crossing search of [`real`] (coordinate scans of the real parameters and the
//!    complex blocks' phase for sign changes of `Im λ`, each crossing polished, then a
//!    longer ascent) from the best candidates and from seeded random points of the box.
//!    The sign rule of the power iteration only visits the vertices `δ_i = ±1`, while the
//!    worst `δ_i` of a repeated block usually lies inside. The candidates of steps 1–3
//!    are all kept, so this step can only raise the bound.
//! 5. Check the best: `σ̄(Δ_final) = 1/value` to `1e-10`, `value > 10⁻⁶ σ̄(N)` and
//!    `σ_min(I − N Δ_final) ≤ tol (1 + σ̄(N Δ_final))`.
//!
//! All of this runs on balanced forms `N = D̂_r M D̂_c⁻¹`: a structured `Δ` commutes with
//! `D̂`, so `det(I − NΔ) = det(I − MΔ)` and the perturbation found for `N` is the one for
//! `M`. The power iteration runs on the upper bound's scalings when available (its
//! worst-case direction), else Osborne's; the eigenvalues, their polish and the check run
//! on whichever of the two has the smaller Frobenius norm, because with real blocks the
//! upper bound's D can leave `‖N‖` at `10⁶` and the eigenvalues of `Δ N` then carry
//! rounding errors far above `ε |λ|`.
//!
//! In sweeps, [`mu_lower_from`] continues a perturbation found at a neighbouring
//! frequency (see [`super::sweep`]).

use super::linalg::{c, sigma_max, singular_values};
use super::upper::MuUpper;
use super::{check_input, MuError, MuOptions};
use crate::lti::CMatrix;
use crate::lti::{BlockKind, BlockStructure};
use crate::rng::SplitMix64;
use nalgebra::DVector;
use num_complex::Complex64;

mod polish;
mod power;
mod real;

/// Relative imaginary part below which an eigenvalue is polished as a real candidate.
const NEARLY_REAL: f64 = 1e-6;
/// Runs (by power-iteration gain) evaluated for structures with real blocks.
const POLISHED_RUNS: usize = 3;
/// Relative gap to a certified upper-bound hint below which the first run's checked
/// perturbation is returned without the restarts and the local search.
const MEETS_UPPER: f64 = 1e-4;
/// Largest relative imaginary part `|Im λ|/|λ|` at which a polished eigenvalue whose
/// Newton iteration has stalled (rounding; ill-conditioned eigenvalues stall well above
/// `ε`) is handed to the singularity check of [`Ctx::finish`], which decides.
const REAL_ACCEPT: f64 = 1e-9;
/// Maximum number of Newton steps of the polish on `Im λ = 0`.
const POLISH_STEPS: usize = 30;
/// Maximum number of step halvings per Newton step of the polish.
const POLISH_BACKTRACKS: usize = 5;
/// Maximum number of projected ascent steps of the local search.
const ASCENT_STEPS: usize = 6;
/// Power iteration converged: `β` changes by at most `POWER_RTOL` per sweep (rounding
/// level) and the gains `β = ‖M b‖`, `ν` agree to `POWER_AGREE` (equal at a fixed
/// point; the slack is the rounding of the alignment step for ill-conditioned `M`).
const POWER_RTOL: f64 = 1e-12;
const POWER_AGREE: f64 = 1e-9;
/// Inverse iteration factors `Δ M − σ I`, `σ = λ + (1 + j)·this·(|λ| + SHIFT_FLOOR)`: not
/// singular, yet two solves give the eigenvector to working accuracy (floor for `λ = 0`).
const INVERSE_SHIFT_OFFSET: f64 = 1e-10;
const SHIFT_FLOOR: f64 = 1e-300;
/// Smallest `|yᴴ x|` of unit eigenvectors in `dλ = yᴴ dA x / (yᴴ x)`: below, `λ` is
/// numerically defective (condition `1/|yᴴ x| > 1/(100 ε)`).
const MIN_EIGVEC_ALIGNMENT: f64 = 1e-14;
/// The Newton polish stops at `|Im λ|/|λ| ≤ this`: real to rounding (a few hundred `ε`).
const REAL_TO_ROUNDING: f64 = 1e-13;
/// A real `δ_i` within this of `±1` is at its bound (rounding of the clamp).
const AT_BOUND: f64 = 1e-12;
/// An ascent step must raise the bound by more than this (less is rounding of the polish).
const ASCENT_GAIN_RTOL: f64 = 1e-12;
/// The local search stops below this step length (the parameters lie in `[−1, 1]`).
const MIN_ASCENT_STEP: f64 = 1e-6;
/// `σ̄(Δ) = 1/value` must hold to this for the checked `Δ` (rounding of its scaling, SVD).
const NORM_CHECK_RTOL: f64 = 1e-10;
/// A checked lower bound must exceed this times `σ̄(N)`: a destabilising `Δ` of norm
/// above `10⁶/σ̄(N)` makes `σ̄(NΔ)` so large that `σ_min(I − NΔ) ≤ tol (1 + σ̄(NΔ))` says
/// little (values of `10⁻¹⁷ σ̄(N)` passed it by rounding on purely real structures with
/// a certified `μ = 0`).
const VALUE_FLOOR: f64 = 1e-6;

/// A lower bound of `μ_Δ(M)` with the perturbation that proves it.
#[derive(Debug, Clone)]
pub struct MuLower {
    /// The lower bound (`0` if no destabilising perturbation was found or none passed the
    /// check; then `delta` is the best unchecked candidate or zero).
    pub value: f64,
    /// `Δ` (`Σ inputs × Σ outputs`, in the structure) with `σ̄(Δ) = 1/value` and
    /// `det(I − M Δ) ≈ 0`; zero when `value == 0`.
    pub delta: CMatrix,
    /// `true` if `delta` passed the checks of the module documentation.
    pub checked: bool,
    /// `σ_min(I − N Δ)` for the balanced `N = D̂_r M D̂_c⁻¹` on which the check is made
    /// (`det(I − NΔ) = det(I − MΔ)` because structured `Δ` commute with `D̂`).
    pub residual: f64,
    /// `σ_min(I − M Δ)` on the matrix as given (large for badly scaled `M` even when
    /// `I − MΔ` is exactly singular).
    pub residual_unbalanced: f64,
    /// Real parameters `δ_i · value` (in `[−1, 1]`) of the real blocks, in block order:
    /// the normalised worst-case parameter values.
    pub real_params: Vec<f64>,
}

/// Lower bound of `μ_Δ(M)` (see the module documentation).
///
/// # Errors
/// [`MuError::Block`], [`MuError::NonFinite`], [`MuError::InvalidOptions`] for bad input,
/// [`MuError::NoConvergence`] if an eigenvalue or singular value iteration fails.
pub fn mu_lower(m: &CMatrix, s: &BlockStructure, opts: &MuOptions) -> Result<MuLower, MuError> {
    mu_lower_with_hint(m, s, opts, None)
}

/// [`mu_lower`] whose first run starts from the worst-case direction of an upper bound.
pub(crate) fn mu_lower_with_hint(
    m: &CMatrix,
    s: &BlockStructure,
    opts: &MuOptions,
    hint: Option<&MuUpper>,
) -> Result<MuLower, MuError> {
    check_input(m, s)?;
    opts.validate()?;
    // Work on the balanced N = D̂_r M D̂_c⁻¹ (the upper bound's scalings, or Osborne's):
    // structured Δ commute with D̂, so det(I − NΔ) = det(I − MΔ) and the same Δ serves.
    // The power iteration runs on the upper bound's N (its worst-case direction), the
    // eigenvalues and the check on the better scaled one.
    let n = super::upper::balanced(m, s, hint.map(|u| &u.scaling)).unwrap_or_else(|| m.clone());
    let ne = better_scaled(m, s, hint);
    let ctx = Ctx::new(&n, &ne, s);
    let first = ctx.top_right_singular()?;
    // Early exit: when the run from the upper bound's worst-case direction already meets
    // the certified upper bound to `MEETS_UPPER`, no other run can do better than that gap.
    if let Some(u) = hint.filter(|u| u.certified && u.value > 0.0) {
        let (a, b) = ctx.power(first.clone(), opts.lower_iterations);
        if let Some(cand) = ctx.evaluate(ctx.aligned_delta(&a, &b))? {
            if cand.value >= u.value * (1.0 - MEETS_UPPER) {
                let res = ctx.finish(Some(cand), m, opts)?;
                if res.checked {
                    return Ok(res);
                }
            }
        }
    }
    let mut starts: Vec<DVector<Complex64>> = vec![first];
    let mut rng = SplitMix64::new(opts.seed);
    for _ in 0..opts.lower_restarts {
        starts.push(DVector::from_fn(ctx.q, |_, _| {
            Complex64::new(rng.normal(), rng.normal())
        }));
    }
    let mut cands: Vec<Candidate> = Vec::new();
    let mut runs: Vec<(f64, CMatrix)> = starts
        .into_iter()
        .map(|b0| {
            let (a, b) = ctx.power(b0, opts.lower_iterations);
            (
                (ctx.m * &b).norm() / b.norm().max(f64::MIN_POSITIVE),
                ctx.aligned_delta(&a, &b),
            )
        })
        .collect();
    // With real blocks each evaluation polishes eigenvalues (several eigen-decompositions):
    // only the runs with the largest power-iteration gain are evaluated.
    runs.sort_by(|x, y| y.0.total_cmp(&x.0));
    let fallback = runs.first().map(|r| r.1.clone());
    if ctx.nreal > 0 {
        runs.truncate(POLISHED_RUNS);
    }
    // Past the deadline only the first run is evaluated and the searches are skipped.
    let late = super::expired(opts.deadline);
    for (_, delta) in runs.into_iter().take(if late { 1 } else { usize::MAX }) {
        if let Some(cand) = ctx.evaluate(delta)? {
            cands.push(cand);
        }
    }
    let local_search = opts.lower_local_search && !super::expired(opts.deadline);
    if local_search && !ctx.has_complex {
        // Purely real structures: the sign choice of the power iteration is often poor, so
        // seeded random parameter vectors in the box are polished as well.
        for _ in 0..opts.lower_restarts {
            let reals: Vec<f64> = (0..ctx.nreal).map(|_| rng.uniform_in(-1.0, 1.0)).collect();
            let delta = ctx.with_params(&CMatrix::zeros(ctx.q, ctx.p), 0.0, &reals);
            if let Some(cand) = ctx.evaluate(delta)? {
                cands.push(cand);
            }
        }
    }
    if local_search && ctx.wants_crossing_search() {
        cands.sort_by(|x, y| y.value.total_cmp(&x.value));
        let meets = hint
            .filter(|u| u.certified)
            .zip(cands.first())
            .is_some_and(|(u, b)| b.value >= u.value * (1.0 - MEETS_UPPER));
        if let (false, Some(fb)) = (meets, fallback) {
            // The ascent that `best_checked` would run from the best candidate so far is
            // kept as a candidate: the search only adds to what the power iteration gives.
            if let Some(b) = cands.first().cloned() {
                cands.extend(ctx.ascend_from(b.delta, b.lambda, 0.2, ASCENT_STEPS)?);
            }
            let more = ctx.crossing_search(
                &cands,
                &fb,
                &mut rng,
                opts.lower_restarts,
                opts.lower_iterations,
                opts.deadline,
            )?;
            cands.extend(more);
        }
    }
    ctx.best_checked(cands, m, opts)
}

/// [`mu_lower_with_hint`] continued from a perturbation `start` found at a neighbouring
/// frequency (frequency continuation in a sweep).
///
/// # Method
/// `start` (in the structure, with `det(I − M' start) ≈ 0` for the neighbour's `M'`) is
/// normalised to `σ̄ = 1`, so `start · M'` had the real eigenvalue `1/σ̄(start)`. For `M`:
/// 1. the eigenvalue of `Δ₀ M` nearest that value is polished to `Im λ = 0` over the real
///    parameters and the phase of the complex blocks (the neighbour's worst-case
///    parameters and phases are the start), as are the eigenvalues [`mu_lower`] tries;
/// 2. one power-iteration run starts from the right eigenvector of that eigenvalue (the
///    neighbour's worst-case direction carried over);
/// 3. with [`MuOptions::lower_local_search`], the projected ascent runs from the best
///    candidate; the candidates are checked as in [`mu_lower`].
///
/// The result is a proven bound only if `checked` (the caller keeps the better checked
/// one). `start` must be zero outside the structure's blocks, as every `MuLower::delta`.
///
/// # Errors
/// As [`mu_lower`]; [`MuError::InvalidOptions`] if `start` does not have `Σ inputs ×
/// Σ outputs` entries or is zero or not finite.
pub(crate) fn mu_lower_from(
    m: &CMatrix,
    s: &BlockStructure,
    opts: &MuOptions,
    hint: Option<&MuUpper>,
    start: &CMatrix,
) -> Result<MuLower, MuError> {
    check_input(m, s)?;
    opts.validate()?;
    if start.shape() != (m.ncols(), m.nrows())
        || start
            .iter()
            .any(|z| !(z.re.is_finite() && z.im.is_finite()))
    {
        return Err(MuError::InvalidOptions(
            "continuation start must be a finite Σ inputs × Σ outputs perturbation".into(),
        ));
    }
    let n = better_scaled(m, s, hint);
    let ctx = Ctx::new(&n, &n, s);
    let nd = ctx.delta_norm(start)?;
    if !(nd > 0.0 && nd.is_finite()) {
        return Err(MuError::InvalidOptions(
            "continuation start must be a nonzero perturbation".into(),
        ));
    }
    let base = start / c(nd);
    let target = c(1.0 / nd);
    let mut cands: Vec<Candidate> = Vec::new();
    if ctx.nreal == 0 {
        cands.extend(ctx.evaluate(base.clone())?);
    } else {
        cands.extend(ctx.polish(&base, target)?);
        cands.extend(ctx.evaluate(base.clone())?);
    }
    if let Some((_, x, _)) = ctx.eigpair(&base, target)? {
        let (a, b) = ctx.power(x, opts.lower_iterations);
        cands.extend(ctx.evaluate(ctx.aligned_delta(&a, &b))?);
    }
    ctx.best_checked(cands, m, opts)
}

/// The balanced `N = D̂_r M D̂_c⁻¹` with the smaller Frobenius norm of the upper bound's
/// scalings (when given) and Osborne's.
///
/// With real blocks the upper bound's D can leave `N` badly scaled (its G absorbs part of
/// the gain; `‖N‖ ≈ 10⁶` was seen on the paper's mixed structure where Osborne's gives
/// `‖N‖ ≈ 1`), which makes the eigenvalues of `Δ N` ill-conditioned and the polish on
/// `Im λ = 0` stall far from real.
fn better_scaled(m: &CMatrix, s: &BlockStructure, hint: Option<&MuUpper>) -> CMatrix {
    let osborne = super::upper::balanced(m, s, None).unwrap_or_else(|| m.clone());
    match hint.and_then(|u| super::upper::balanced(m, s, Some(&u.scaling))) {
        Some(nu) if nu.norm() <= osborne.norm() => nu,
        _ => osborne,
    }
}

/// Outcome of one projected ascent step.
enum Step {
    /// No ascent direction is left (projected gradient negligible).
    Stationary,
    /// The step could not be polished back to a real eigenvalue.
    Failed,
    /// The polished candidate after the step.
    Moved(Candidate),
}

/// Projected gradient norm, relative to the full one, below which the ascent stops.
const STATIONARY: f64 = 1e-6;

/// An eigenvalue with right and left eigenvectors.
type EigPair = (Complex64, DVector<Complex64>, DVector<Complex64>);

/// A candidate: unit-scale `Δ` and the eigenvalue `λ` of `Δ M` it gives.
#[derive(Debug, Clone)]
struct Candidate {
    delta: CMatrix,
    lambda: Complex64,
    value: f64,
}

/// Working data of the lower bound: the power iteration runs on `m`, the eigenvalues of
/// `Δ e`, their polish and the check on `e` (both balanced forms of the same `M`, so a
/// structured `Δ` has the same meaning for both).
struct Ctx<'a> {
    m: &'a CMatrix,
    e: &'a CMatrix,
    s: &'a BlockStructure,
    p: usize,
    q: usize,
    row_off: Vec<usize>,
    col_off: Vec<usize>,
    nreal: usize,
    has_complex: bool,
}

impl<'a> Ctx<'a> {
    fn new(m: &'a CMatrix, e: &'a CMatrix, s: &'a BlockStructure) -> Self {
        Self {
            m,
            e,
            s,
            p: m.nrows(),
            q: m.ncols(),
            row_off: s.row_offsets(),
            col_off: s.col_offsets(),
            nreal: s
                .blocks
                .iter()
                .filter(|b| b.kind == BlockKind::Real)
                .count(),
            has_complex: s.blocks.iter().any(|b| b.kind != BlockKind::Real),
        }
    }

    /// Eigenvalues of `Δ M` (`q×q`).
    fn eigs(&self, delta: &CMatrix) -> Result<Vec<Complex64>, MuError> {
        let dm = delta * self.e;
        match crate::linalg::ceig::complex_eigenvalues(&dm) {
            Ok(ev) => Ok(ev),
            Err(crate::linalg::LinalgError::NonFinite) => Err(MuError::NonFinite),
            // The complex Schur form (another iteration, with its own shifts) when the
            // eigenvalue-only QR does not converge.
            Err(_) => {
                let n = dm.nrows();
                let schur = nalgebra::linalg::Schur::try_new(dm, f64::EPSILON, 1000 * n.max(1))
                    .ok_or(MuError::NoConvergence("complex Schur iteration"))?;
                let ev = schur
                    .eigenvalues()
                    .ok_or(MuError::NoConvergence("complex Schur iteration"))?;
                Ok(ev.iter().copied().collect())
            }
        }
    }

    /// Real parameters (in block order) of a structured `Δ`.
    fn reals(&self, delta: &CMatrix) -> Vec<f64> {
        self.s
            .blocks
            .iter()
            .enumerate()
            .filter(|(_, b)| b.kind == BlockKind::Real)
            .map(|(i, _)| delta[(self.col_off[i], self.row_off[i])].re)
            .collect()
    }

    /// `Δ` with the complex blocks rotated by `e^{jθ}` and the real parameters set.
    fn with_params(&self, base: &CMatrix, theta: f64, reals: &[f64]) -> CMatrix {
        let mut d = base.clone();
        let rot = Complex64::from_polar(1.0, theta);
        let mut r = reals.iter();
        for (i, blk) in self.s.blocks.iter().enumerate() {
            let (r0, c0) = (self.col_off[i], self.row_off[i]);
            if blk.kind == BlockKind::Real {
                let v = *r.next().expect("one parameter per real block");
                for k in 0..blk.inputs {
                    d[(r0 + k, c0 + k)] = c(v);
                }
            } else {
                let mut v = d.view_mut((r0, c0), (blk.inputs, blk.outputs));
                v *= rot;
            }
        }
        d
    }

    /// `σ̄(Δ)` of a structured `Δ` built by this module (block norms are known).
    fn delta_norm(&self, delta: &CMatrix) -> Result<f64, MuError> {
        let mut nmax = 0.0f64;
        for (i, blk) in self.s.blocks.iter().enumerate() {
            let v = delta
                .view(
                    (self.col_off[i], self.row_off[i]),
                    (blk.inputs, blk.outputs),
                )
                .clone_owned();
            nmax = nmax.max(match blk.kind {
                BlockKind::Full => sigma_max(&v)?,
                _ => v[(0, 0)].norm(),
            });
        }
        Ok(nmax)
    }

    /// Sorts the candidates by value, tries the optional local search
    /// ([`MuOptions::lower_local_search`]) from the best one and returns the best that
    /// passes the check ([`Ctx::first_checked`]).
    fn best_checked(
        &self,
        mut cands: Vec<Candidate>,
        m_orig: &CMatrix,
        opts: &MuOptions,
    ) -> Result<MuLower, MuError> {
        cands.sort_by(|x, y| y.value.total_cmp(&x.value));
        if opts.lower_local_search && self.nreal > 0 && !super::expired(opts.deadline) {
            if let Some(bst) = cands.first().cloned() {
                if let Some(better) = self.ascend_from(bst.delta, bst.lambda, 0.2, ASCENT_STEPS)? {
                    if better.value > cands[0].value {
                        cands.insert(0, better);
                    }
                }
            }
        }
        self.first_checked(cands, m_orig, opts)
    }

    /// The first candidate (in the given order) that passes the check of [`Ctx::finish`];
    /// if none does, the trivial bound `0` with the first unchecked perturbation kept for
    /// diagnosis.
    fn first_checked(
        &self,
        cands: Vec<Candidate>,
        m_orig: &CMatrix,
        opts: &MuOptions,
    ) -> Result<MuLower, MuError> {
        let mut first_failed = None;
        for cand in cands {
            let res = self.finish(Some(cand), m_orig, opts)?;
            if res.checked {
                return Ok(res);
            }
            first_failed.get_or_insert(res);
        }
        match first_failed {
            Some(mut r) => {
                r.value = 0.0;
                Ok(r)
            }
            None => self.finish(None, m_orig, opts),
        }
    }

    /// Scales the best candidate into the destabilising `Δ` and checks it.
    fn finish(
        &self,
        best: Option<Candidate>,
        m_orig: &CMatrix,
        opts: &MuOptions,
    ) -> Result<MuLower, MuError> {
        let nreal = self.nreal;
        let Some(cand) = best else {
            return Ok(MuLower {
                value: 0.0,
                delta: CMatrix::zeros(self.q, self.p),
                checked: false,
                residual: 1.0,
                residual_unbalanced: 1.0,
                real_params: vec![0.0; nreal],
            });
        };
        // Δ M x = λ x ⇒ det(I − M Δ/λ) = 0. With real blocks λ is real (to rounding), and
        // the real scaling 1/Re λ keeps them real.
        let scale = if nreal == 0 {
            c(1.0) / cand.lambda
        } else {
            c(1.0 / cand.lambda.re)
        };
        let delta = &cand.delta * scale;
        // With real blocks, |λ| ≥ |Re λ|: the value is 1/σ̄ of the real-scaled Δ.
        let value = if nreal == 0 {
            cand.value
        } else {
            cand.value * cand.lambda.re.abs() / cand.lambda.norm()
        };
        let nd = self.delta_norm(&delta)?;
        let md = self.e * &delta;
        let i_md = CMatrix::identity(self.p, self.p) - &md;
        let residual = singular_values(&i_md)?
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let i_md0 = CMatrix::identity(self.p, self.p) - m_orig * &delta;
        let residual_unbalanced = singular_values(&i_md0)?
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let norm_ok = (nd * value - 1.0).abs() <= NORM_CHECK_RTOL;
        // A bound below rounding of σ̄(N) is no bound: with σ̄(NΔ) that large the relative
        // singularity test passes for any Δ.
        let above_rounding = value > VALUE_FLOOR * sigma_max(self.e)?;
        let checked =
            norm_ok && above_rounding && residual <= opts.lower_check_tol * (1.0 + sigma_max(&md)?);
        let real_params = self.reals(&delta).iter().map(|r| r * value).collect();
        Ok(MuLower {
            value,
            delta,
            checked,
            residual,
            residual_unbalanced,
            real_params,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Block;
    use crate::testkit::complex_matrix;

    fn paper_structure() -> BlockStructure {
        let mut v = vec![Block::real(1); 5];
        v.push(Block::full(2, 2));
        v.push(Block::full(4, 8));
        BlockStructure::new(v).expect("valid structure")
    }

    /// `σ_min(I − M Δ) / (1 + σ̄(M Δ))` and `σ̄(Δ)` by SVDs.
    fn independent(m: &CMatrix, delta: &CMatrix) -> (f64, f64) {
        let md = m * delta;
        let i_md = CMatrix::identity(m.nrows(), m.nrows()) - &md;
        let smin = i_md
            .svd(false, false)
            .singular_values
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let smd = md.svd(false, false).singular_values.max();
        (
            smin / (1.0 + smd),
            delta.clone().svd(false, false).singular_values.max(),
        )
    }

    #[test]
    fn continuation_from_a_nearby_matrix_is_checked_and_destabilising() {
        let s = paper_structure();
        let opts = MuOptions::default();
        let mut rng = SplitMix64::new(41);
        let mut found = 0;
        for _ in 0..6 {
            let m = complex_matrix(&mut rng, 15, 11);
            let m_near = &m + complex_matrix(&mut rng, 15, 11) * c(1e-3);
            let near = super::super::mu_bounds(&m_near, &s, &opts).unwrap();
            let up = super::super::mu_upper(&m, &s, &opts).unwrap();
            if !near.lower.checked {
                continue;
            }
            found += 1;
            let r = mu_lower_from(&m, &s, &opts, Some(&up), &near.lower.delta).unwrap();
            assert!(r.checked && r.value > 0.0);
            assert!(r.value <= up.value * (1.0 + 1e-9));
            let (res, sd) = independent(&m, &r.delta);
            assert!(res <= 1e-12, "relative sigma_min {res:.3e}");
            assert!((sd * r.value - 1.0).abs() <= 1e-12);
        }
        assert!(found >= 5);
    }

    #[test]
    fn continuation_from_its_own_perturbation_never_loses() {
        let s = paper_structure();
        let opts = MuOptions::default();
        let mut rng = SplitMix64::new(43);
        for _ in 0..6 {
            let m = complex_matrix(&mut rng, 15, 11);
            let b = super::super::mu_bounds(&m, &s, &opts).unwrap();
            if !b.lower.checked {
                continue;
            }
            let r = mu_lower_from(&m, &s, &opts, Some(&b.upper), &b.lower.delta).unwrap();
            assert!(r.checked);
            assert!(r.value >= b.lower.value * (1.0 - 1e-12));
            assert!(r.value <= b.upper.value * (1.0 + 1e-9));
        }
    }

    #[test]
    fn bad_continuation_starts_are_errors() {
        let s = paper_structure();
        let opts = MuOptions::default();
        let m = complex_matrix(&mut SplitMix64::new(3), 15, 11);
        let bad = [
            CMatrix::zeros(15, 11),
            CMatrix::zeros(11, 15),
            CMatrix::from_element(11, 15, Complex64::new(f64::NAN, 0.0)),
        ];
        for d in &bad {
            assert!(matches!(
                mu_lower_from(&m, &s, &opts, None, d),
                Err(MuError::InvalidOptions(_))
            ));
        }
    }
}
