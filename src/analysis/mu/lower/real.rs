//! Real-crossing search for structures with repeated real blocks (and purely real ones).
//!
//! # The bound
//! For a structured `Δ(θ, δ)` — the real blocks `δ_i I` with `δ ∈ [−1, 1]^k`, the complex
//! blocks of a fixed `Δ₀` rotated by the common phase `e^{jθ}` — every real eigenvalue `λ`
//! of `Δ N` gives `det(I − N Δ/λ) = 0`, so `μ ≥ |λ| / σ̄(Δ)` (Young & Doyle 1990: μ is the
//! maximum over such `Δ` of the largest real eigenvalue). With complex `N` real
//! eigenvalues occur only on a hypersurface of the parameters, and for a repeated block
//! `δ_i I_k` the worst `δ_i` usually lies inside `[−1, 1]`, where the sign rule of the
//! power iteration never looks.
//!
//! # Method
//! * Coordinate scans: along one coordinate — a `δ_j` over `[−1, 1]`, or `θ` over
//!   `[−π, π]` — with the others fixed, the eigenvalues of `Δ N` are computed at
//!   [`SCAN_POINTS`] points and tracked from point to point by nearest matching. A sign
//!   change of `Im λ` on a tracked branch is a real crossing: the point interpolated
//!   linearly in `Im λ` is handed to the Newton polish onto `Im λ = 0` (over all
//!   parameters, [`Ctx::polish`]), and the [`CROSSINGS_POLISHED`] crossings with the
//!   largest interpolated `|λ|/σ̄(Δ)` become candidates.
//! * Sweeps: the scans cycle over the coordinates and [`DIRECTION_SCANS`] seeded random
//!   directions `p + t d` (`t ∈ [−1, 1]`), each moving to the best candidate so far,
//!   until a sweep gains less than [`SWEEP_GAIN`] (at most [`SWEEPS`]).
//! * Alternation (structures with complex blocks, which the scans only turn by a common
//!   phase): the power iteration re-aligns the complex blocks with the real parameters
//!   held at the best values found ([`Ctx::power_with_reals`]), and the sweeps run again,
//!   up to [`ALTERNATIONS`] times while this gains; then the projected ascent runs from
//!   the result for [`CROSSING_ASCENT_STEPS`].
//! * Starts: the best [`CROSSING_STARTS`] candidates of the power iteration, and
//!   [`MuOptions::lower_restarts`] seeded random points of the box (with the complex
//!   blocks of the best candidate, or of the first power-iteration run;
//!   [`PURE_REAL_START_FACTOR`] times as many for purely real structures).
//!
//! Every candidate is checked afterwards like the others (`σ̄(Δ) = 1/value`,
//! `σ_min(I − N Δ) ≈ 0`), so the search can only add proven bounds.

use super::*;

/// Points of a coordinate scan (a grid over `[−1, 1]` or `[−π, π)`).
const SCAN_POINTS: usize = 32;
/// Scans along seeded random directions per sweep (besides the coordinates): the worst
/// case of a purely real structure has several parameters at `±‖δ‖∞`, which coordinate
/// moves alone reach slowly.
const DIRECTION_SCANS: usize = 4;
/// Real crossings polished per scan (those with the largest interpolated value).
const CROSSINGS_POLISHED: usize = 3;
/// A sweep over the coordinates must raise the bound by more than this relative amount to
/// be followed by another one.
const SWEEP_GAIN: f64 = 1e-6;
/// Maximum number of sweeps over the coordinates per start.
const SWEEPS: usize = 4;
/// Random starts of purely real structures, in units of [`MuOptions::lower_restarts`].
const PURE_REAL_START_FACTOR: usize = 4;
/// Power-iteration candidates used as starts.
const CROSSING_STARTS: usize = 3;
/// Re-alignments of the complex blocks by the power iteration at the real parameters
/// found (each followed by the scans), while they gain.
const ALTERNATIONS: usize = 3;
/// Projected ascent steps after the sweeps.
const CROSSING_ASCENT_STEPS: usize = 20;
/// Most scans of one crossing search (all starts and sweeps together) on matrices of up
/// to [`SCAN_BUDGET_DIM`] rows. Each scan solves [`SCAN_POINTS`] eigenvalue problems; the
/// structures of the campaigns need at most about a thousand, while a purely real
/// structure of 50 scalars would ask for ~10⁴ (tens of minutes).
const MAX_CROSSING_SCANS: usize = 2000;
/// Above this size the scan budget shrinks as `(SCAN_BUDGET_DIM / n)³`, the cost of one
/// eigenvalue problem, so that the search's work stays that of [`MAX_CROSSING_SCANS`]
/// scans at this size (about a minute; 50 real scalars: 128 scans).
const SCAN_BUDGET_DIM: f64 = 20.0;

/// The scan budget of a crossing search on a `p×q` matrix (at least one scan).
fn scan_budget(p: usize, q: usize) -> usize {
    let n = p.max(q) as f64;
    let shrink = (SCAN_BUDGET_DIM / n).min(1.0).powi(3);
    ((MAX_CROSSING_SCANS as f64 * shrink).floor() as usize).max(1)
}
/// Eigenvalues smaller than this times the largest on the scan are not tracked for
/// crossings (the zero eigenvalues of a rank-deficient `Δ N` cross `Im λ = 0` by rounding).
const NEGLIGIBLE_EIGENVALUE: f64 = 1e-8;

impl Ctx<'_> {
    /// `true` if the structure has a repeated real block or only real blocks: the
    /// structures on which the sign rule of the power iteration is poor.
    pub(super) fn wants_crossing_search(&self) -> bool {
        self.nreal > 0
            && (!self.has_complex
                || self
                    .s
                    .blocks
                    .iter()
                    .any(|b| b.kind == BlockKind::Real && b.inputs > 1))
    }

    /// Candidates of the real-crossing search (module documentation) from the sorted
    /// candidates `cands` and the unit-norm perturbation `fallback` (the first
    /// power-iteration run), whose complex blocks serve when there is no candidate.
    pub(super) fn crossing_search(
        &self,
        cands: &[Candidate],
        fallback: &CMatrix,
        rng: &mut SplitMix64,
        restarts: usize,
        iters: usize,
        deadline: Option<std::time::Instant>,
    ) -> Result<Vec<Candidate>, MuError> {
        let mut bases: Vec<CMatrix> = cands
            .iter()
            .take(CROSSING_STARTS)
            .map(|c| c.delta.clone())
            .collect();
        let complex_part = cands.first().map_or(fallback, |c| &c.delta);
        // Purely real structures: no complex blocks to align, small eigenproblems, and a
        // crossing set with many branches; more starts.
        let starts = if self.has_complex {
            restarts
        } else {
            PURE_REAL_START_FACTOR * restarts
        };
        for _ in 0..starts {
            let reals: Vec<f64> = (0..self.nreal).map(|_| rng.uniform_in(-1.0, 1.0)).collect();
            bases.push(self.with_params(complex_part, 0.0, &reals));
        }
        let mut out = Vec::new();
        let mut budget = scan_budget(self.p, self.q);
        for base in bases {
            if budget == 0 || crate::analysis::mu::expired(deadline) {
                break;
            }
            let Some(mut best) = self.sweeps(base, rng, deadline, &mut budget)? else {
                continue;
            };
            // Alternate: the complex blocks re-aligned by the power iteration at the real
            // parameters found, then the scans again (the scans only turn the complex
            // blocks by a common phase).
            if self.has_complex {
                for _ in 0..ALTERNATIONS {
                    let Some(next) = self.realign(&best, iters, rng, deadline, &mut budget)? else {
                        break;
                    };
                    if !(next.value > best.value * (1.0 + SWEEP_GAIN)) {
                        break;
                    }
                    best = next;
                }
            }
            let refined =
                self.ascend_from(best.delta.clone(), best.lambda, 0.1, CROSSING_ASCENT_STEPS)?;
            out.extend(refined);
            out.push(best);
        }
        Ok(out)
    }

    /// The power iteration with the real parameters of `cand` held, from the right
    /// eigenvector of its eigenvalue, and the scans from the re-aligned perturbation.
    fn realign(
        &self,
        cand: &Candidate,
        iters: usize,
        rng: &mut SplitMix64,
        deadline: Option<std::time::Instant>,
        budget: &mut usize,
    ) -> Result<Option<Candidate>, MuError> {
        let Some((_, x, _)) = self.eigpair(&cand.delta, cand.lambda)? else {
            return Ok(None);
        };
        let reals = self.reals(&cand.delta);
        let (a, b) = self.power_with_reals(x, iters, Some(&reals));
        let delta = self.with_params(&self.aligned_delta(&a, &b), 0.0, &reals);
        self.sweeps(delta, rng, deadline, budget)
    }

    /// Cyclic coordinate scans from `base` (module documentation); the best candidate. No
    /// scan starts after `deadline` or once the `budget` of scans is spent.
    fn sweeps(
        &self,
        base: CMatrix,
        rng: &mut SplitMix64,
        deadline: Option<std::time::Instant>,
        budget: &mut usize,
    ) -> Result<Option<Candidate>, MuError> {
        let ncoord = self.nreal + usize::from(self.has_complex);
        let mut best: Option<Candidate> = None;
        let mut cur = base;
        for _ in 0..SWEEPS {
            let before = best.as_ref().map_or(0.0, |b| b.value);
            let mut lines: Vec<Line> = (0..ncoord).map(Line::Coordinate).collect();
            if ncoord > 1 {
                for _ in 0..DIRECTION_SCANS {
                    let d: Vec<f64> = (0..ncoord).map(|_| rng.normal()).collect();
                    let n = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if n > 0.0 {
                        lines.push(Line::Direction(d.iter().map(|v| v / n).collect()));
                    }
                }
            }
            for line in &lines {
                if *budget == 0 || crate::analysis::mu::expired(deadline) {
                    return Ok(best);
                }
                *budget -= 1;
                for cand in self.scan(&cur, line)? {
                    if best.as_ref().is_none_or(|b| cand.value > b.value) {
                        cur = cand.delta.clone();
                        best = Some(cand);
                    }
                }
            }
            let after = best.as_ref().map_or(0.0, |b| b.value);
            if !(after > before * (1.0 + SWEEP_GAIN)) {
                break;
            }
        }
        Ok(best)
    }

    /// The phase (relative to `base`) and the real parameters at `t` on `line` through
    /// the real parameters `base_reals` of `base`.
    fn at_coordinate(&self, base_reals: &[f64], line: &Line, t: f64) -> (f64, Vec<f64>) {
        let mut reals = base_reals.to_vec();
        match line {
            Line::Coordinate(coord) if *coord < self.nreal => {
                reals[*coord] = t;
                (0.0, reals)
            }
            Line::Coordinate(_) => (t, reals),
            Line::Direction(d) => {
                for (r, di) in reals.iter_mut().zip(d) {
                    *r = (*r + t * di).clamp(-1.0, 1.0);
                }
                (d.get(self.nreal).map_or(0.0, |dt| t * dt), reals)
            }
        }
    }

    /// One scan along `line` from `base`: the polished real crossings.
    fn scan(&self, base: &CMatrix, line: &Line) -> Result<Vec<Candidate>, MuError> {
        let base_reals = self.reals(base);
        let phase = matches!(line, Line::Coordinate(k) if *k >= self.nreal);
        let grid: Vec<f64> = if !phase {
            (0..SCAN_POINTS)
                .map(|k| -1.0 + 2.0 * k as f64 / (SCAN_POINTS - 1) as f64)
                .collect()
        } else {
            // θ over a full turn, closed (the last point is the first one again).
            (0..=SCAN_POINTS)
                .map(|k| std::f64::consts::PI * (2.0 * k as f64 / SCAN_POINTS as f64 - 1.0))
                .collect()
        };
        let mut tracks: Vec<Vec<Complex64>> = Vec::with_capacity(grid.len());
        for &t in &grid {
            let (th, rs) = self.at_coordinate(&base_reals, line, t);
            let ev = self.eigs(&self.with_params(base, th, &rs))?;
            let row = match tracks.last() {
                Some(prev) => track(prev, &ev),
                None => ev,
            };
            tracks.push(row);
        }
        let largest = tracks
            .iter()
            .flatten()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        let floor = NEGLIGIBLE_EIGENVALUE * largest;
        // (estimated value, t, λ) of every crossing.
        let mut crossings: Vec<(f64, f64, Complex64)> = Vec::new();
        for k in 1..grid.len() {
            for (l0, l1) in tracks[k - 1].iter().zip(&tracks[k]) {
                if !(l0.norm() > floor && l1.norm() > floor && l0.im * l1.im < 0.0) {
                    continue;
                }
                let w = l0.im / (l0.im - l1.im);
                let t = grid[k - 1] + w * (grid[k] - grid[k - 1]);
                let lam = l0 + (l1 - l0) * c(w);
                let (th, rs) = self.at_coordinate(&base_reals, line, t);
                let nd = self.delta_norm(&self.with_params(base, th, &rs))?;
                if nd > 0.0 {
                    crossings.push((lam.re.abs() / nd, t, lam));
                }
            }
        }
        crossings.sort_by(|x, y| y.0.total_cmp(&x.0));
        let mut out = Vec::new();
        for &(_, t, lam) in crossings.iter().take(CROSSINGS_POLISHED) {
            let (th, rs) = self.at_coordinate(&base_reals, line, t);
            let start = self.with_params(base, th, &rs);
            out.extend(self.polish(&start, c(lam.re))?);
        }
        Ok(out)
    }
}

/// A line of a scan in the parameters (the real parameters, then the phase).
enum Line {
    /// One coordinate over its whole range, the others fixed.
    Coordinate(usize),
    /// `p + t d` for `t ∈ [−1, 1]` (real parameters clamped to the box), `d` a unit vector.
    Direction(Vec<f64>),
}

/// The eigenvalues `ev` ordered to follow `prev` branch by branch: each branch of `prev`
/// (largest modulus first) takes the nearest eigenvalue not yet taken.
fn track(prev: &[Complex64], ev: &[Complex64]) -> Vec<Complex64> {
    let mut order: Vec<usize> = (0..prev.len()).collect();
    order.sort_by(|&a, &b| prev[b].norm().total_cmp(&prev[a].norm()));
    let mut taken = vec![false; ev.len()];
    let mut out = prev.to_vec();
    for k in order {
        let nearest = (0..ev.len()).filter(|&j| !taken[j]).min_by(|&a, &b| {
            (ev[a] - prev[k])
                .norm()
                .total_cmp(&(ev[b] - prev[k]).norm())
        });
        if let Some(j) = nearest {
            taken[j] = true;
            out[k] = ev[j];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracking_follows_nearest_branches() {
        let prev = [Complex64::new(2.0, 0.1), Complex64::new(-1.0, -0.1)];
        let ev = [Complex64::new(-1.1, 0.05), Complex64::new(2.05, -0.02)];
        let t = track(&prev, &ev);
        assert_eq!(t, vec![ev[1], ev[0]]);
    }
}
