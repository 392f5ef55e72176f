//! The smoothed objective `t log Σ exp(λ_k(N* N + j(H N − N* H) ...)/t)` over the scaling
//! parameters, its gradient, and the staged minimisation.

use super::bfgs::{bfgs, Eval};
use super::*;

/// Eigenvectors whose softmax weight `w_j / Σ w` is below this (under one ulp of the sum)
/// do not contribute to the gradient and are skipped.
const NEGLIGIBLE_WEIGHT: f64 = 1e-16;
/// The Osborne balancing stops when no log-scaling changes by more than this (a relative
/// change of the scalings of `10⁻⁶`: the start needs no more).
const OSBORNE_LOG_CHANGE: f64 = 1e-6;
/// Floor of `λ_max` in the smoothing parameter `t = t_rel · max(λ_max, this·|λ_max|)`.
const SMOOTHING_FLOOR: f64 = 1e-12;

/// How the scaling of block `i` enters the variable vector.
#[derive(Debug, Clone, Copy)]
pub(super) enum DVar {
    /// `d = 1` (the normalised last block).
    Fixed,
    /// `d = exp(x[idx])`.
    Log(usize),
    /// `D̂_i` is the complex `k×k` matrix stored column-major as `(re, im)` pairs from `idx`.
    Mat(usize, usize),
}

/// How the `H_i` of block `i` enters the variable vector.
#[derive(Debug, Clone, Copy)]
pub(super) enum HVar {
    /// No `H` (complex or full block).
    Zero,
    /// `H_i = x[idx]` (`1×1` real block).
    Scalar(usize),
    /// Hermitian `k×k`: diagonal at `idx..idx+k`, then `(re, im)` of each `a < b`.
    Herm(usize, usize),
    /// `1×1` real block held at the given `H_i` (its variable slot is kept, with zero
    /// gradient), used by the limit [`MuOptions::g_max`].
    Fixed(f64),
}

/// Variable layout and data of one upper-bound problem.
#[derive(Clone)]
pub(super) struct Problem<'a> {
    pub(super) m: &'a CMatrix,
    pub(super) s: &'a BlockStructure,
    pub(super) row_off: Vec<usize>,
    pub(super) col_off: Vec<usize>,
    pub(super) dvar: Vec<DVar>,
    pub(super) hvar: Vec<HVar>,
    pub(super) nvar: usize,
    /// Scale `s` of the `1×1` real-block variables: `H_i = s sinh(x)`. The optimal `H_i`
    /// can be very large (a real channel that does not matter is switched off as
    /// `H_i → ∞`); the `sinh` map turns that slow asymptote into steady progress in `x`.
    pub(super) hscale: f64,
}

impl<'a> Problem<'a> {
    pub(super) fn new(m: &'a CMatrix, s: &'a BlockStructure) -> Self {
        let nb = s.blocks.len();
        let mut nvar = 0;
        let mut dvar = Vec::with_capacity(nb);
        for (i, b) in s.blocks.iter().enumerate() {
            let k = b.inputs;
            if b.kind != BlockKind::Full && k > 1 {
                dvar.push(DVar::Mat(nvar, k));
                nvar += 2 * k * k;
            } else if i + 1 == nb {
                dvar.push(DVar::Fixed);
            } else {
                dvar.push(DVar::Log(nvar));
                nvar += 1;
            }
        }
        let mut hvar = Vec::with_capacity(nb);
        for b in &s.blocks {
            if b.kind != BlockKind::Real {
                hvar.push(HVar::Zero);
            } else if b.inputs == 1 {
                hvar.push(HVar::Scalar(nvar));
                nvar += 1;
            } else {
                hvar.push(HVar::Herm(nvar, b.inputs));
                nvar += b.inputs * b.inputs;
            }
        }
        Self {
            m,
            s,
            row_off: s.row_offsets(),
            col_off: s.col_offsets(),
            dvar,
            hvar,
            nvar,
            hscale: 1.0,
        }
    }

    /// Scalings at `x`.
    pub(super) fn scaling(&self, x: &[f64]) -> MuScaling {
        let mut dhat = Vec::new();
        let mut h = Vec::new();
        for i in 0..self.s.blocks.len() {
            dhat.push(match self.dvar[i] {
                DVar::Fixed => CMatrix::from_element(1, 1, c(1.0)),
                DVar::Log(idx) => CMatrix::from_element(1, 1, c(x[idx].exp())),
                DVar::Mat(idx, k) => CMatrix::from_fn(k, k, |a, b| {
                    let o = idx + 2 * (a + b * k);
                    Complex64::new(x[o], x[o + 1])
                }),
            });
            h.push(match self.hvar[i] {
                HVar::Zero => CMatrix::zeros(0, 0),
                HVar::Scalar(idx) => CMatrix::from_element(1, 1, c(self.hscale * x[idx].sinh())),
                HVar::Herm(idx, k) => herm_from_params(&x[idx..idx + k * k], k),
                HVar::Fixed(h) => CMatrix::from_element(1, 1, c(h)),
            });
        }
        MuScaling { dhat, h }
    }

    /// Variables of a scaling (normalised so a `Fixed` last block has `d = 1`).
    pub(super) fn vars(&self, sc: &MuScaling) -> Result<Vec<f64>, MuError> {
        let nb = self.s.blocks.len();
        if sc.dhat.len() != nb || sc.h.len() != nb {
            return Err(MuError::WarmStart(format!(
                "{} D and {} H blocks for {nb} blocks",
                sc.dhat.len(),
                sc.h.len()
            )));
        }
        let norm = match self.dvar[nb - 1] {
            DVar::Fixed => scalar_d(&sc.dhat[nb - 1])?,
            _ => 1.0,
        };
        let mut x = vec![0.0; self.nvar];
        for i in 0..nb {
            match self.dvar[i] {
                DVar::Fixed => {}
                DVar::Log(idx) => x[idx] = (scalar_d(&sc.dhat[i])? / norm).ln(),
                DVar::Mat(idx, k) => {
                    if sc.dhat[i].shape() != (k, k) {
                        return Err(MuError::WarmStart(format!("D of block {i} is not {k}x{k}")));
                    }
                    for b in 0..k {
                        for a in 0..k {
                            let z = sc.dhat[i][(a, b)] / norm;
                            x[idx + 2 * (a + b * k)] = z.re;
                            x[idx + 2 * (a + b * k) + 1] = z.im;
                        }
                    }
                }
            }
            match self.hvar[i] {
                HVar::Zero | HVar::Fixed(..) => {}
                HVar::Scalar(idx) => {
                    if sc.h[i].shape() != (1, 1) {
                        return Err(MuError::WarmStart(format!("H of block {i} is not 1x1")));
                    }
                    x[idx] = (sc.h[i][(0, 0)].re / self.hscale).asinh();
                }
                HVar::Herm(idx, k) => {
                    if sc.h[i].shape() != (k, k) {
                        return Err(MuError::WarmStart(format!("H of block {i} is not {k}x{k}")));
                    }
                    params_from_herm(&sc.h[i], &mut x[idx..idx + k * k]);
                }
            }
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(MuError::WarmStart("non-finite scaling".into()));
        }
        Ok(x)
    }

    /// Variables of a warm start with every real-block `H_i` clipped to spectral norm
    /// `WARM_H_CLIP · s` (`s` the scale of [`Problem::hscale`], `σ̄` of the balanced start).
    ///
    /// A neighbouring frequency's optimum may have switched a real channel off by a huge
    /// `H_i`; where that channel matters again the objective is almost flat in `H_i` over
    /// many decades (the plateau of a quasi-convex function at infinity), and a local
    /// method started there stalls far above the optimum. Clipping keeps the warm `D` and
    /// the direction of `H` while putting `H` back where its effect is visible; a channel
    /// that should stay off is switched off again quickly through the `sinh` map.
    pub(super) fn warm_start(&self, sc: &MuScaling) -> Result<Vec<f64>, MuError> {
        let mut x = self.vars(sc)?;
        let lim = WARM_H_CLIP * self.hscale;
        for hv in &self.hvar {
            match *hv {
                HVar::Scalar(idx) => {
                    let h = (self.hscale * x[idx].sinh()).clamp(-lim, lim);
                    x[idx] = (h / self.hscale).asinh();
                }
                HVar::Herm(idx, k) => {
                    let h = herm_from_params(&x[idx..idx + k * k], k);
                    let (lam, _) = herm_eig(&h)?;
                    let nrm = lam.iter().fold(0.0f64, |a, l| a.max(l.abs()));
                    if nrm > lim {
                        let f = lim / nrm;
                        for v in &mut x[idx..idx + k * k] {
                            *v *= f;
                        }
                    }
                }
                HVar::Zero | HVar::Fixed(..) => {}
            }
        }
        Ok(x)
    }

    /// The scalar `v` when the scaling `D̂_i` of block `i` is `v·I` (a full block, or a
    /// repeated block of size 1): `Some(Some(v))`; `Some(None)` when `D̂_i` is a matrix;
    /// `None` when `v` is zero or not finite (the factor is singular).
    fn scalar_scale(&self, i: usize, sc: &MuScaling) -> Option<Option<Complex64>> {
        let (b, d) = (&self.s.blocks[i], &sc.dhat[i]);
        if d.shape() == (1, 1) && (b.kind == BlockKind::Full || b.inputs == 1) {
            let v = d[(0, 0)];
            if !(v.norm() > 0.0 && v.norm().is_finite()) {
                return None;
            }
            Some(Some(v))
        } else {
            Some(None)
        }
    }

    /// `D̂_r` (`p×p`) and `D̂_c⁻¹` (`q×q`), or `None` if a factor is singular.
    pub(super) fn factors(&self, sc: &MuScaling) -> Option<(CMatrix, CMatrix, CMatrix)> {
        let (p, q) = (self.m.nrows(), self.m.ncols());
        let mut dr = CMatrix::zeros(p, p);
        let mut dc = CMatrix::zeros(q, q);
        let mut dci = CMatrix::zeros(q, q);
        for (i, b) in self.s.blocks.iter().enumerate() {
            let (r0, c0) = (self.row_off[i], self.col_off[i]);
            let d = &sc.dhat[i];
            if let Some(v) = self.scalar_scale(i, sc)? {
                for a in 0..b.outputs {
                    dr[(r0 + a, r0 + a)] = v;
                }
                for a in 0..b.inputs {
                    dc[(c0 + a, c0 + a)] = v;
                    dci[(c0 + a, c0 + a)] = c(1.0) / v;
                }
            } else {
                let k = b.inputs;
                let inv = d.clone().try_inverse()?;
                if inv.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
                    return None;
                }
                dr.view_mut((r0, r0), (k, k)).copy_from(d);
                dc.view_mut((c0, c0), (k, k)).copy_from(d);
                dci.view_mut((c0, c0), (k, k)).copy_from(&inv);
            }
        }
        Some((dr, dc, dci))
    }

    /// `N = D̂_r M D̂_c⁻¹` by row and column operations, or `None` if a factor is singular.
    pub(super) fn scaled(&self, sc: &MuScaling) -> Option<CMatrix> {
        let mut n = self.m.clone();
        for (i, b) in self.s.blocks.iter().enumerate() {
            let (r0, c0) = (self.row_off[i], self.col_off[i]);
            let d = &sc.dhat[i];
            if let Some(v) = self.scalar_scale(i, sc)? {
                let mut rows = n.rows_mut(r0, b.outputs);
                rows *= v;
                let mut cols = n.columns_mut(c0, b.inputs);
                cols *= c(1.0) / v;
            } else {
                let k = b.inputs;
                let inv = d.clone().try_inverse()?;
                let rows = d * n.rows(r0, k);
                n.rows_mut(r0, k).copy_from(&rows);
                let cols = n.columns(c0, k) * inv;
                n.columns_mut(c0, k).copy_from(&cols);
            }
        }
        if n.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
            return None;
        }
        Some(n)
    }

    /// The `p×q` matrix `H` (scaled coordinates).
    pub(super) fn hmat(&self, sc: &MuScaling) -> CMatrix {
        let (p, q) = (self.m.nrows(), self.m.ncols());
        let mut h = CMatrix::zeros(p, q);
        for (i, hi) in sc.h.iter().enumerate() {
            if hi.nrows() > 0 {
                h.view_mut((self.row_off[i], self.col_off[i]), hi.shape())
                    .copy_from(hi);
            }
        }
        h
    }

    /// Smoothed objective, its gradient and `λ_max` at `x`; `None` where undefined.
    pub(super) fn eval(&self, x: &[f64], t: f64) -> Result<Option<Eval>, MuError> {
        let sc = self.scaling(x);
        let Some(n) = self.scaled(&sc) else {
            return Ok(None);
        };
        // A = K* K − H* H with K = N − jH. H is zero outside the real blocks, so K differs
        // from N in those blocks only and H* H is block diagonal (H_i* H_i at the columns
        // of block i).
        let mut k = n.clone();
        for (i, hi) in sc.h.iter().enumerate() {
            if hi.nrows() > 0 {
                let mut v = k.view_mut((self.row_off[i], self.col_off[i]), hi.shape());
                v -= hi * J;
            }
        }
        let mut a = gram(&k);
        let q = a.nrows();
        for (i, hi) in sc.h.iter().enumerate() {
            if hi.nrows() > 0 {
                let c0 = self.col_off[i];
                let hh = hi.adjoint() * hi;
                let mut v = a.view_mut((c0, c0), hh.shape());
                v -= hh;
            }
        }
        if a.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
            return Ok(None);
        }
        let (lam, v) = herm_eig(&a)?;
        let lmax = lam.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut w = vec![0.0; q];
        let mut sum = 0.0;
        for (wi, &l) in w.iter_mut().zip(lam.iter()) {
            *wi = ((l - lmax) / t).exp();
            sum += *wi;
        }
        let f = lmax + t * sum.ln();
        // W = V_s diag(w_s) V_s* over the eigenvectors with non-negligible weight, so
        // Z = W K* = V_s diag(w_s) (K V_s)* and Y = W N* = V_s diag(w_s) (N V_s)*.
        let keep: Vec<usize> = (0..q)
            .filter(|&j| w[j] / sum >= NEGLIGIBLE_WEIGHT)
            .collect();
        let mut vs = CMatrix::zeros(q, keep.len());
        let mut vw = CMatrix::zeros(q, keep.len());
        for (col, &j) in keep.iter().enumerate() {
            vs.set_column(col, &v.column(j));
            vw.set_column(col, &(v.column(j) * c(w[j] / sum)));
        }
        let nv = &n * &vs;
        let kv = &k * &vs;
        let z = &vw * kv.adjoint();
        // An entry of Y = V_s diag(w_s) (N V_s)* (only the real blocks' entries are used).
        let y = |row: usize, col: usize| -> Complex64 {
            (0..keep.len())
                .map(|j| vw[(row, j)] * nv[(col, j)].conj())
                .sum()
        };
        // Diagonal blocks of N Z (rows of block i) and Z N (columns of block i).
        let nz_block = |r0: usize, o: usize| n.rows(r0, o) * z.columns(r0, o);
        let zn_block = |c0: usize, o: usize| z.rows(c0, o) * n.columns(c0, o);
        let nz_trace = |r0: usize, o: usize| -> Complex64 {
            (r0..r0 + o)
                .map(|r| (0..q).map(|kk| n[(r, kk)] * z[(kk, r)]).sum::<Complex64>())
                .sum()
        };
        let zn_trace = |c0: usize, o: usize| -> Complex64 {
            (c0..c0 + o)
                .map(|cc| {
                    (0..n.nrows())
                        .map(|r| z[(cc, r)] * n[(r, cc)])
                        .sum::<Complex64>()
                })
                .sum()
        };
        let mut g = vec![0.0; self.nvar];
        for (i, b) in self.s.blocks.iter().enumerate() {
            let (r0, c0) = (self.row_off[i], self.col_off[i]);
            match self.dvar[i] {
                DVar::Fixed => {}
                DVar::Log(idx) => {
                    g[idx] = 2.0 * (nz_trace(r0, b.outputs) - zn_trace(c0, b.inputs)).re;
                }
                DVar::Mat(idx, kk) => {
                    let xm = nz_block(r0, kk) - zn_block(c0, kk);
                    let linv = sc.dhat[i]
                        .clone()
                        .try_inverse()
                        .expect("factor invertibility was checked when forming N");
                    let yl = linv * xm;
                    for bb in 0..kk {
                        for aa in 0..kk {
                            let o = idx + 2 * (aa + bb * kk);
                            g[o] = 2.0 * yl[(bb, aa)].re;
                            g[o + 1] = -2.0 * yl[(bb, aa)].im;
                        }
                    }
                }
            }
            match self.hvar[i] {
                HVar::Zero | HVar::Fixed(..) => {}
                HVar::Scalar(idx) => {
                    g[idx] = 2.0 * y(c0, r0).im * self.hscale * x[idx].cosh();
                }
                HVar::Herm(idx, kk) => {
                    let yi = |u: usize, v: usize| y(c0 + u, r0 + v);
                    for aa in 0..kk {
                        g[idx + aa] = 2.0 * yi(aa, aa).im;
                    }
                    let mut o = idx + kk;
                    for aa in 0..kk {
                        for bb in aa + 1..kk {
                            g[o] = 2.0 * (yi(bb, aa) + yi(aa, bb)).im;
                            g[o + 1] = 2.0 * (yi(bb, aa) - yi(aa, bb)).re;
                            o += 2;
                        }
                    }
                }
            }
        }
        if !f.is_finite() || g.iter().any(|v| !v.is_finite()) {
            return Ok(None);
        }
        Ok(Some(Eval { f, g, value: lmax }))
    }

    /// Osborne balancing of the block Frobenius norms: `x_i = d_i²` minimising
    /// `Σ_{i≠j} b_ij x_i / x_j` with `b_ij = ‖M_ij‖²_F` by exact coordinate minimisation.
    pub(super) fn osborne(&self) -> MuScaling {
        let nb = self.s.blocks.len();
        let mut bm = DMatrix::<f64>::zeros(nb, nb);
        for (i, bi) in self.s.blocks.iter().enumerate() {
            for (j, bj) in self.s.blocks.iter().enumerate() {
                let v = self
                    .m
                    .view((self.row_off[i], self.col_off[j]), (bi.outputs, bj.inputs));
                bm[(i, j)] = v.iter().map(|z| z.norm_sqr()).sum();
            }
        }
        let mut lx = vec![0.0f64; nb];
        for _sweep in 0..OSBORNE_SWEEPS {
            let mut change = 0.0f64;
            for i in 0..nb {
                let (mut num, mut den) = (0.0, 0.0);
                for j in 0..nb {
                    if j != i {
                        num += bm[(j, i)] * lx[j].exp();
                        den += bm[(i, j)] * (-lx[j]).exp();
                    }
                }
                if num > 0.0 && den > 0.0 {
                    let new = (0.5 * (num.ln() - den.ln())).clamp(-60.0, 60.0);
                    change = change.max((new - lx[i]).abs());
                    lx[i] = new;
                }
            }
            if change < OSBORNE_LOG_CHANGE {
                break;
            }
        }
        let last = lx[nb - 1];
        let mut dhat = Vec::with_capacity(nb);
        let mut h = Vec::with_capacity(nb);
        for (i, b) in self.s.blocks.iter().enumerate() {
            let d = (0.5 * (lx[i] - last)).exp();
            let k = if b.kind == BlockKind::Full {
                1
            } else {
                b.inputs
            };
            dhat.push(CMatrix::identity(k, k) * c(d));
            h.push(if b.kind == BlockKind::Real {
                CMatrix::zeros(b.inputs, b.inputs)
            } else {
                CMatrix::zeros(0, 0)
            });
        }
        MuScaling { dhat, h }
    }
}

/// The positive scalar of a `1×1` factor.
pub(super) fn scalar_d(d: &CMatrix) -> Result<f64, MuError> {
    if d.shape() != (1, 1) || !(d[(0, 0)].norm() > 0.0) || !d[(0, 0)].norm().is_finite() {
        return Err(MuError::WarmStart(
            "scalar D must be 1x1, non-zero and finite".into(),
        ));
    }
    Ok(d[(0, 0)].norm())
}

/// Hermitian `k×k` matrix from `k²` parameters (diagonal, then `(re, im)` of `a < b`).
pub(super) fn herm_from_params(x: &[f64], k: usize) -> CMatrix {
    let mut h = CMatrix::zeros(k, k);
    for a in 0..k {
        h[(a, a)] = c(x[a]);
    }
    let mut o = k;
    for a in 0..k {
        for b in a + 1..k {
            h[(a, b)] = Complex64::new(x[o], x[o + 1]);
            h[(b, a)] = Complex64::new(x[o], -x[o + 1]);
            o += 2;
        }
    }
    h
}

/// Inverse of [`herm_from_params`] (of the Hermitian part).
pub(super) fn params_from_herm(h: &CMatrix, x: &mut [f64]) {
    let k = h.nrows();
    for a in 0..k {
        x[a] = h[(a, a)].re;
    }
    let mut o = k;
    for a in 0..k {
        for b in a + 1..k {
            let z = (h[(a, b)] + h[(b, a)].conj()) * 0.5;
            x[o] = z.re;
            x[o + 1] = z.im;
            o += 2;
        }
    }
}

/// Minimises `λ_max` from `x0` by BFGS on the smoothed objective for each smoothing stage
/// of `opts` in turn. A start where the objective is undefined (singular factor, overflow)
/// is replaced by the identity scalings. Returns the best point, its `λ_max` and the
/// number of evaluations.
pub(super) fn optimise(
    pb: &Problem<'_>,
    x0: Vec<f64>,
    opts: &MuOptions,
) -> Result<(Vec<f64>, f64, usize), MuError> {
    let lmax_of = |x: &[f64]| -> Result<f64, MuError> {
        Ok(pb.eval(x, 1.0)?.map_or(f64::INFINITY, |e| e.value))
    };
    let mut x = x0;
    let mut lmax = lmax_of(&x)?;
    let mut evals = 1;
    if !lmax.is_finite() {
        x = vec![0.0; pb.nvar];
        for dv in &pb.dvar {
            if let DVar::Mat(idx, k) = *dv {
                for a in 0..k {
                    x[idx + 2 * (a + a * k)] = 1.0;
                }
            }
        }
        lmax = lmax_of(&x)?;
        evals += 1;
    }
    let floor = SMOOTHING_FLOOR * lmax.abs();
    let (x, lmax, ne) = smoothing_stages(pb, x, lmax, &opts.smoothing, floor, opts)?;
    Ok((x, lmax, evals + ne))
}

/// Continuation in the smoothing: for each relative smoothing `trel` of `stages`, BFGS on
/// the smoothed bound `λ_t` at `t = trel · max(λ_max, floor)` from the current point, the
/// result kept when it does not raise `λ_max` (the smoothed bound is above `λ_max`, so a
/// stage may end at a worse point). Stops early once `λ_max ≤ 0` or is not finite.
/// Returns the point, its `λ_max` and the number of evaluations.
pub(super) fn smoothing_stages(
    pb: &Problem<'_>,
    mut x: Vec<f64>,
    mut lmax: f64,
    stages: &[f64],
    floor: f64,
    opts: &MuOptions,
) -> Result<(Vec<f64>, f64, usize), MuError> {
    let mut evals = 0;
    for &trel in stages {
        if lmax <= 0.0 || !lmax.is_finite() || crate::analysis::mu::expired(opts.deadline) {
            break;
        }
        let t = trel * lmax.max(floor);
        let (xn, ln, ne) = bfgs(
            |x| pb.eval(x, t),
            x.clone(),
            opts.upper_iterations,
            opts.upper_rtol,
            opts.deadline,
        )?;
        evals += ne;
        if ln <= lmax {
            x = xn;
            lmax = ln;
        }
    }
    Ok((x, lmax, evals))
}

/// Certificate of the scalings `sc` at `beta`.
pub(super) fn certificate_of(
    pb: &Problem<'_>,
    sc: &MuScaling,
    beta: f64,
    with_g: bool,
) -> Option<MuCertificate> {
    let (dr, dc, _dci) = pb.factors(sc)?;
    let d_rows = dr.adjoint() * &dr;
    let d_cols = dc.adjoint() * &dc;
    let g = if with_g {
        dc.adjoint() * pb.hmat(sc).adjoint() * &dr
    } else {
        CMatrix::zeros(pb.m.ncols(), pb.m.nrows())
    };
    Some(MuCertificate {
        beta,
        d_rows,
        d_cols,
        g,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::Block;
    use crate::rng::SplitMix64;

    /// The analytic gradient of the smoothed objective agrees with central differences on
    /// a structure with every kind of scaling variable (scalar and matrix `D`, scalar and
    /// Hermitian `H`, a non-square last block).
    #[test]
    fn gradient_matches_central_differences() {
        let blk = |kind, inputs, outputs| Block {
            kind,
            inputs,
            outputs,
        };
        let s = BlockStructure::new(vec![
            blk(BlockKind::Real, 1, 1),
            blk(BlockKind::Real, 2, 2),
            blk(BlockKind::Complex, 2, 2),
            blk(BlockKind::Full, 2, 2),
            blk(BlockKind::Full, 2, 3),
        ])
        .expect("valid structure");
        let mut rng = SplitMix64::new(17);
        let (p, q) = (10, 9);
        let m = CMatrix::from_fn(p, q, |_, _| Complex64::new(rng.normal(), rng.normal()));
        let pb = Problem::new(&m, &s);
        let x: Vec<f64> = (0..pb.nvar).map(|_| 0.3 * rng.normal()).collect();
        for t in [1e-1, 1.0] {
            let e = pb.eval(&x, t).expect("eval").expect("defined");
            for i in 0..pb.nvar {
                let hstep = 1e-6;
                let mut xp = x.clone();
                let mut xm = x.clone();
                xp[i] += hstep;
                xm[i] -= hstep;
                let fp = pb.eval(&xp, t).expect("eval").expect("defined").f;
                let fm = pb.eval(&xm, t).expect("eval").expect("defined").f;
                let fd = (fp - fm) / (2.0 * hstep);
                assert!(
                    (fd - e.g[i]).abs() <= 1e-5 * (1.0 + fd.abs()),
                    "variable {i} at t = {t}: analytic {} against {fd}",
                    e.g[i]
                );
            }
        }
    }
}
