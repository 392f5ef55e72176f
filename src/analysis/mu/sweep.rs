//! μ bounds of a stable system `M(jω) = C (jωI − A)⁻¹ B + D` on a frequency grid.
//!
//! # Method
//! * `A` is reduced to Hessenberg form once ([`FrequencyEvaluator`], Laub 1981), so each
//!   `M(jω)` costs `O(n²)`.
//! * The grid is cut into fixed chunks of [`SweepOptions::chunk`] consecutive frequencies;
//!   chunks run in parallel (rayon) and, within a chunk, each upper bound is warm-started
//!   from the previous frequency's scalings. The partition does not depend on the number
//!   of threads, so the results are identical for any thread count. A warm-started point
//!   whose upper bound does not meet its lower bound to [`WARM_ACCEPT_GAP`] is also solved
//!   from the cold start (the better bound is kept), so a poor warm start (e.g. a real
//!   channel switched off by a huge G at the previous frequency) is not propagated along
//!   the chunk; the bounds depend on the chunking only within that gap or the optimiser's
//!   tolerance.
//! * Peak refinement: golden-section search for the maximum of the upper bound in `log ω`
//!   over the two grid intervals around the grid maximum.
//! * Sharp features (real μ can be discontinuous): every interval whose end values of the
//!   upper bound differ by more than the factor [`SweepOptions::jump_ratio`] is bisected
//!   (geometric mean), up to [`SweepOptions::jump_points`] extra points.
//! * Lower-bound continuation: where the checked lower bound is missing or more than
//!   [`LOWER_RETRY_GAP`] below the upper bound, or its ratio `lower / upper` is more than
//!   [`LOWER_RETRY_MARGIN`] below its neighbour's (the power iteration and the polish on
//!   `Im λ = 0` can miss for mixed structures even where μ is continuous), the point is
//!   retried from the checked perturbation of its neighbour — the worst-case real
//!   parameters, the phases of the complex blocks and the worst-case direction carry over —
//!   in an ascending and then a descending pass over the sorted points, so a perturbation
//!   found at one end of a gap propagates through it. Only a retry that passes the check
//!   is kept, so every lower bound stays a proven bound.
//!
//! The returned points are sorted by frequency; every point carries its certified upper
//! bound with `block_d`, `block_g` (for the D–K fit) and its checked lower bound.

use super::upper::{mu_upper_warm, upper_from};
use super::{lower, MuBounds, MuError, MuOptions};
use crate::lti::BlockStructure;
use crate::lti::{FrequencyEvaluator, StateSpace};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Default number of consecutive frequencies per warm-started chunk.
pub const DEFAULT_CHUNK: usize = 8;
/// Default golden-section iterations of the peak refinement.
pub const DEFAULT_PEAK_ITERATIONS: usize = 12;
/// Default ratio of neighbouring upper bounds above which an interval is bisected.
pub const DEFAULT_JUMP_RATIO: f64 = 1.25;
/// Default maximum number of points added at sharp features.
pub const DEFAULT_JUMP_POINTS: usize = 16;
/// Relative gap between the warm-started upper bound and the checked lower bound below
/// which a sweep point skips the cold start (see `point`).
pub const WARM_ACCEPT_GAP: f64 = 1e-3;
/// Relative gap below the certified upper bound under which a point's lower bound is
/// retried by frequency continuation from its neighbours' perturbations (see
/// `continue_lower`).
pub const LOWER_RETRY_GAP: f64 = 0.02;
/// A point is also retried from a neighbour whose ratio `lower / upper` exceeds its own by
/// more than this (see `continue_lower`).
pub const LOWER_RETRY_MARGIN: f64 = 2e-3;
/// Default tolerance on the closed loop's spectral abscissa (stability check).
pub const DEFAULT_STABILITY_TOL: f64 = 1e-9;

/// Settings of a μ frequency sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOptions {
    /// Settings of the bounds at each frequency.
    pub mu: MuOptions,
    /// Frequencies per warm-started chunk ([`DEFAULT_CHUNK`]).
    pub chunk: usize,
    /// Compute lower bounds (default `true`).
    pub lower: bool,
    /// Golden-section iterations around the peak, `0` to disable
    /// ([`DEFAULT_PEAK_ITERATIONS`]).
    pub peak_iterations: usize,
    /// Bisect intervals whose upper bounds differ by more than this factor
    /// ([`DEFAULT_JUMP_RATIO`]).
    pub jump_ratio: f64,
    /// Maximum number of points added at sharp features, `0` to disable
    /// ([`DEFAULT_JUMP_POINTS`]).
    pub jump_points: usize,
    /// The system must have spectral abscissa `< tol` ([`DEFAULT_STABILITY_TOL`]).
    pub stability_tol: f64,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            mu: MuOptions::default(),
            chunk: DEFAULT_CHUNK,
            lower: true,
            peak_iterations: DEFAULT_PEAK_ITERATIONS,
            jump_ratio: DEFAULT_JUMP_RATIO,
            jump_points: DEFAULT_JUMP_POINTS,
            stability_tol: DEFAULT_STABILITY_TOL,
        }
    }
}

/// Bounds at each frequency of a sweep, sorted by frequency.
#[derive(Debug, Clone)]
pub struct MuSweep {
    /// Frequencies (rad/s), ascending; grid and refinement points.
    pub omega: Vec<f64>,
    /// Certified upper bound at each frequency.
    pub upper: Vec<f64>,
    /// Checked lower bound at each frequency (`0` when lower bounds are disabled).
    pub lower: Vec<f64>,
    /// `true` where the upper bound's certificate passed.
    pub certified: Vec<bool>,
    /// `block_d` of the upper bound at each frequency (see [`super::MuUpper::block_d`]).
    pub block_d: Vec<Vec<f64>>,
    /// `block_g` of the upper bound at each frequency (see [`super::MuUpper::block_g`]).
    pub block_g: Vec<Vec<f64>>,
    /// `true` for points added by refinement (not on the input grid).
    pub refined: Vec<bool>,
    /// Full results per frequency.
    pub points: Vec<MuBounds>,
    /// Index of the largest upper bound.
    pub peak_index: usize,
}

impl MuSweep {
    /// Largest upper bound and its frequency.
    pub fn peak_upper(&self) -> (f64, f64) {
        (self.omega[self.peak_index], self.upper[self.peak_index])
    }

    /// Largest lower bound and its frequency.
    pub fn peak_lower(&self) -> (f64, f64) {
        let k = (0..self.lower.len())
            .max_by(|&a, &b| self.lower[a].total_cmp(&self.lower[b]))
            .unwrap_or(0);
        (self.omega[k], self.lower[k])
    }
}

/// Bounds at one frequency, warm-started from `warm`.
///
/// With a warm start and lower bounds, the upper bound is first optimised from the warm
/// start alone; if its certified value is within the factor `1 +` [`WARM_ACCEPT_GAP`] of
/// the checked lower bound it is (nearly) optimal and is kept. Otherwise the cold
/// (Osborne) start is optimised too and the smaller certified bound is kept, with the
/// larger checked lower bound of the two hints. So no point depends on its warm start by
/// more than that gap (or the cold result), whichever chunk it falls in.
fn point(
    ev: &FrequencyEvaluator,
    s: &BlockStructure,
    omega: f64,
    opts: &SweepOptions,
    warm: Option<&super::MuScaling>,
) -> Result<MuBounds, MuError> {
    if super::expired(opts.mu.deadline) {
        return Err(MuError::TimeLimit { done: 0, total: 0 });
    }
    let m = ev.eval(omega)?;
    if !opts.lower {
        let upper = mu_upper_warm(&m, s, &opts.mu, warm)?;
        let lower = super::MuLower {
            value: 0.0,
            delta: crate::lti::CMatrix::zeros(m.ncols(), m.nrows()),
            checked: false,
            residual: 1.0,
            residual_unbalanced: 1.0,
            real_params: Vec::new(),
        };
        return Ok(MuBounds { upper, lower });
    }
    let upper = upper_from(&m, s, &opts.mu, warm, false)?;
    let lower = lower::mu_lower_with_hint(&m, s, &opts.mu, Some(&upper))?;
    let met = |u: &super::MuUpper, l: &super::MuLower| {
        u.certified && l.checked && u.value <= l.value * (1.0 + WARM_ACCEPT_GAP)
    };
    if warm.is_none() || met(&upper, &lower) {
        return Ok(MuBounds { upper, lower });
    }
    let cold = upper_from(&m, s, &opts.mu, None, true)?;
    let better = cold.certified && (!upper.certified || cold.value < upper.value);
    if !better {
        return Ok(MuBounds { upper, lower });
    }
    let lower2 = lower::mu_lower_with_hint(&m, s, &opts.mu, Some(&cold))?;
    let lower = if lower2.checked && (!lower.checked || lower2.value > lower.value) {
        lower2
    } else {
        lower
    };
    Ok(MuBounds { upper: cold, lower })
}

/// μ bounds of the stable system `sys` with structure `s` at `omegas` (rad/s), refined
/// around the peak and at sharp features (see the module documentation).
///
/// # Errors
/// [`MuError::InvalidFrequency`] for a negative or non-finite frequency or an empty grid,
/// [`MuError::InvalidOptions`], [`MuError::Unstable`] if `sys` is not stable,
/// [`MuError::Block`] if `s` does not fit `sys`'s outputs × inputs, and the errors of the
/// bounds and of the frequency response.
pub fn mu_sweep(
    sys: &StateSpace,
    s: &BlockStructure,
    omegas: &[f64],
    opts: &SweepOptions,
) -> Result<MuSweep, MuError> {
    mu_sweep_observed(sys, s, omegas, opts, &|| {})
}

/// [`mu_sweep`] calling `tick` after each grid frequency (from the worker threads, in no
/// particular order), e.g. to drive a progress bar.
///
/// With [`MuOptions::deadline`] set, no frequency (grid or refinement) starts after it:
/// the sweep then fails with [`MuError::TimeLimit`] (a sweep with missing frequencies
/// proves nothing about the peak).
///
/// # Errors
/// As [`mu_sweep`], and [`MuError::TimeLimit`].
pub fn mu_sweep_observed(
    sys: &StateSpace,
    s: &BlockStructure,
    omegas: &[f64],
    opts: &SweepOptions,
    tick: &(dyn Fn() + Sync),
) -> Result<MuSweep, MuError> {
    opts.mu.validate()?;
    if opts.chunk == 0 || !(opts.jump_ratio > 1.0) || !(opts.stability_tol.is_finite()) {
        return Err(MuError::InvalidOptions(
            "chunk must be positive, jump_ratio > 1 and stability_tol finite".into(),
        ));
    }
    if omegas.is_empty() {
        return Err(MuError::InvalidFrequency(f64::NAN));
    }
    if let Some(&w) = omegas.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
        return Err(MuError::InvalidFrequency(w));
    }
    s.check_matrix(sys.noutputs(), sys.ninputs())?;
    let abscissa = sys.spectral_abscissa();
    if !(abscissa < opts.stability_tol) && sys.nstates() > 0 {
        return Err(MuError::Unstable { abscissa });
    }
    let ev = FrequencyEvaluator::new(sys);
    let done = AtomicUsize::new(0);
    let total = omegas.len();
    let late = || MuError::TimeLimit {
        done: done.load(Ordering::Relaxed),
        total,
    };
    let chunks: Vec<Result<Vec<MuBounds>, MuError>> = omegas
        .par_chunks(opts.chunk)
        .map(|ws| {
            let mut out: Vec<MuBounds> = Vec::with_capacity(ws.len());
            for &w in ws {
                if super::expired(opts.mu.deadline) {
                    return Err(late());
                }
                let warm = out.last().map(|r| &r.upper.scaling);
                // `point` checks the deadline too; its error counts this grid's progress.
                let b = point(&ev, s, w, opts, warm).map_err(|e| match e {
                    MuError::TimeLimit { .. } => late(),
                    other => other,
                })?;
                out.push(b);
                done.fetch_add(1, Ordering::Relaxed);
                tick();
            }
            Ok(out)
        })
        .collect();
    let mut pts: Vec<(f64, bool, MuBounds)> = Vec::with_capacity(omegas.len());
    for (ch, ws) in chunks.into_iter().zip(omegas.chunks(opts.chunk)) {
        for (r, &w) in ch?.into_iter().zip(ws) {
            pts.push((w, false, r));
        }
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The refinements: each evaluation checks the deadline in `point`.
    refine_peak(&ev, s, opts, &mut pts).map_err(|e| at_total(e, total))?;
    refine_jumps(&ev, s, opts, &mut pts).map_err(|e| at_total(e, total))?;
    if super::expired(opts.mu.deadline) {
        return Err(late());
    }
    continue_lower(&ev, s, opts, &mut pts)?;
    Ok(assemble(pts))
}

/// A [`MuError::TimeLimit`] of a refinement point, counted against the whole grid (every
/// grid frequency was done).
fn at_total(e: MuError, total: usize) -> MuError {
    match e {
        MuError::TimeLimit { .. } => MuError::TimeLimit { done: total, total },
        other => other,
    }
}

/// Golden-section search for the maximum of the upper bound around the grid maximum.
fn refine_peak(
    ev: &FrequencyEvaluator,
    s: &BlockStructure,
    opts: &SweepOptions,
    pts: &mut Vec<(f64, bool, MuBounds)>,
) -> Result<(), MuError> {
    if opts.peak_iterations == 0 || pts.len() < 2 {
        return Ok(());
    }
    let k = argmax(pts);
    let lo = pts[k.saturating_sub(1)].0;
    let hi = pts[(k + 1).min(pts.len() - 1)].0;
    if !(lo > 0.0 && hi > lo) {
        return Ok(());
    }
    let warm = pts[k].2.upper.scaling.clone();
    let mut added: Vec<(f64, MuBounds)> = Vec::new();
    let mut eval = |x: f64| -> Result<f64, MuError> {
        let r = point(ev, s, x.exp(), opts, Some(&warm))?;
        let u = r.upper.value;
        added.push((x.exp(), r));
        Ok(u)
    };
    let (mut a, mut b) = (lo.ln(), hi.ln());
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = b - r * (b - a);
    let mut x2 = a + r * (b - a);
    let mut u1 = eval(x1)?;
    let mut u2 = eval(x2)?;
    for _ in 0..opts.peak_iterations {
        if u1 >= u2 {
            b = x2;
            x2 = x1;
            u2 = u1;
            x1 = b - r * (b - a);
            u1 = eval(x1)?;
        } else {
            a = x1;
            x1 = x2;
            u1 = u2;
            x2 = a + r * (b - a);
            u2 = eval(x2)?;
        }
    }
    for (w, r) in added {
        if !pts.iter().any(|p| p.0 == w) {
            pts.push((w, true, r));
        }
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(())
}

/// Bisects intervals with a jump of the upper bound (in parallel, deterministic).
fn refine_jumps(
    ev: &FrequencyEvaluator,
    s: &BlockStructure,
    opts: &SweepOptions,
    pts: &mut Vec<(f64, bool, MuBounds)>,
) -> Result<(), MuError> {
    if opts.jump_points == 0 {
        return Ok(());
    }
    let mut jumps: Vec<(f64, usize, f64)> = Vec::new();
    for i in 0..pts.len().saturating_sub(1) {
        let (u0, u1) = (pts[i].2.upper.value, pts[i + 1].2.upper.value);
        let (w0, w1) = (pts[i].0, pts[i + 1].0);
        let ratio = u0.max(u1) / u0.min(u1).max(f64::MIN_POSITIVE);
        if ratio > opts.jump_ratio && w0 > 0.0 && w1 > w0 {
            jumps.push((ratio, i, (w0 * w1).sqrt()));
        }
    }
    jumps.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    jumps.truncate(opts.jump_points);
    let new: Vec<Result<(f64, MuBounds), MuError>> = jumps
        .par_iter()
        .map(|&(_, i, w)| {
            let warm = &pts[i].2.upper.scaling;
            Ok((w, point(ev, s, w, opts, Some(warm))?))
        })
        .collect();
    for r in new {
        let (w, b) = r?;
        pts.push((w, true, b));
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(())
}

/// Ratio `lower / upper` of a point (`0` without a checked lower bound or a certified,
/// positive upper bound).
fn lower_ratio(b: &MuBounds) -> f64 {
    if b.lower.checked && b.upper.certified && b.upper.value > 0.0 {
        b.lower.value / b.upper.value
    } else {
        0.0
    }
}

/// `true` if point `b` is retried from its neighbour `nb`: `b`'s upper bound is certified,
/// `nb` has a checked positive lower bound, and `b`'s lower bound is missing or more than
/// [`LOWER_RETRY_GAP`] below its upper bound, or its ratio `lower / upper` is more than
/// [`LOWER_RETRY_MARGIN`] below the neighbour's.
fn retry_from(b: &MuBounds, nb: &MuBounds) -> bool {
    let (r, rn) = (lower_ratio(b), lower_ratio(nb));
    b.upper.certified
        && nb.lower.checked
        && nb.lower.value > 0.0
        && (r < 1.0 - LOWER_RETRY_GAP || rn > r + LOWER_RETRY_MARGIN)
}

/// Frequency continuation of the lower bound: an ascending, then a descending pass over
/// the sorted points retries every point with a poor lower bound ([`retry_from`]) from the
/// checked perturbation of the neighbour just visited ([`lower::mu_lower_from`]), keeping
/// the retry only if it passes the check and is larger. A perturbation found at one end
/// of a gap so propagates through it within a pass. Sequential and independent of the
/// thread count.
fn continue_lower(
    ev: &FrequencyEvaluator,
    s: &BlockStructure,
    opts: &SweepOptions,
    pts: &mut [(f64, bool, MuBounds)],
) -> Result<(), MuError> {
    if !opts.lower || pts.len() < 2 {
        return Ok(());
    }
    let n = pts.len();
    let ascending = (1..n).map(|k| (k, k - 1));
    let descending = (0..n - 1).rev().map(|k| (k, k + 1));
    for (k, nb) in ascending.chain(descending) {
        if !retry_from(&pts[k].2, &pts[nb].2) {
            continue;
        }
        let m = ev.eval(pts[k].0)?;
        let cur = &pts[k].2;
        // A retry is optional: if its eigenvalue iteration fails, the point keeps the
        // bound it has (which was computed without error).
        let Ok(r) = lower::mu_lower_from(&m, s, &opts.mu, Some(&cur.upper), &pts[nb].2.lower.delta)
        else {
            continue;
        };
        if r.checked && (!cur.lower.checked || r.value > cur.lower.value) {
            pts[k].2.lower = r;
        }
    }
    Ok(())
}

fn argmax(pts: &[(f64, bool, MuBounds)]) -> usize {
    (0..pts.len())
        .max_by(|&a, &b| pts[a].2.upper.value.total_cmp(&pts[b].2.upper.value))
        .unwrap_or(0)
}

fn assemble(pts: Vec<(f64, bool, MuBounds)>) -> MuSweep {
    let peak_index = argmax(&pts);
    let mut out = MuSweep {
        omega: Vec::with_capacity(pts.len()),
        upper: Vec::with_capacity(pts.len()),
        lower: Vec::with_capacity(pts.len()),
        certified: Vec::with_capacity(pts.len()),
        block_d: Vec::with_capacity(pts.len()),
        block_g: Vec::with_capacity(pts.len()),
        refined: Vec::with_capacity(pts.len()),
        points: Vec::with_capacity(pts.len()),
        peak_index,
    };
    for (w, refined, b) in pts {
        out.omega.push(w);
        out.upper.push(b.upper.value);
        out.lower.push(b.lower.value);
        out.certified.push(b.upper.certified);
        out.block_d.push(b.upper.block_d.clone());
        out.block_g.push(b.upper.block_g.clone());
        out.refined.push(refined);
        out.points.push(b);
    }
    out
}
