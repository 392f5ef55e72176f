//! Certified D,G-scaling upper bound of mixed μ.
//!
//! # The bound
//! For `M ∈ C^{p×q}` and the structure of a [`BlockStructure`], `μ_Δ(M) ≤ β` if there are
//! scalings `D_r = D_r* > 0` (`p×p`), `D_c = D_c* > 0` (`q×q`) and `G` (`q×p`) such that
//!
//! ```text
//!   M* D_r M + j (G M − M* G*) − β² D_c ≤ 0                                   (LMI)
//! ```
//!
//! where, block by block, a full block `i` has `D_r,i = d_i I_{outputs_i}`,
//! `D_c,i = d_i I_{inputs_i}` (`d_i > 0`, distinct row and column sizes for non-square
//! blocks), a repeated scalar block `δ I_k` has `D_r,i = D_c,i = D_i` (a full Hermitian
//! positive definite `k×k` matrix), and `G` is zero except on the real blocks, where
//! `G_i = G_i*` is `k×k` (Fan, Tits & Doyle 1991, Thm. 4.1, written with distinct row and
//! column scalings for non-square full blocks). With `D = D̂* D̂` (`D̂_r`, `D̂_c` the
//! factors), `N = D̂_r M D̂_c⁻¹` and `H = D̂_r⁻* G* D̂_c⁻¹` (Hermitian on the real blocks),
//! the LMI is congruent to
//!
//! ```text
//!   N* N + j (H* N − N* H) ≤ β² I   ⇔   σ̄( (N/β − j H/β) (I + H*H/β²)^(−1/2) ) ≤ 1,
//! ```
//!
//! the Γ form of Young, Newlin & Doyle (1995) and of the paper's §3. So the smallest `β`
//! for given scalings is `β² = λ_max(N*N + j(H*N − N*H))`, a quasi-convex function of the
//! LMI variables (a generalised eigenvalue).
//!
//! # Method
//! 1. Start: Osborne balancing of the block Frobenius norms of `M` (minimises
//!    `Σ_{i≠j} (d_i/d_j)² ‖M_ij‖²_F`), `H = 0`; and, with a warm start
//!    ([`mu_upper_warm`]), also the warm scalings with each real-block `H_i` clipped to
//!    `4 σ̄(N₀)` (`N₀` the balanced start). Step 2 runs from every start and the smallest
//!    `β` is kept. The clipping matters: a neighbouring frequency's optimum may switch a
//!    real channel off by a huge `H_i`, and where that channel matters again the objective
//!    is flat in `H_i` over many decades (a quasi-convex function's plateau at infinity),
//!    so a local method started there stalls far above the optimum (seen as 1.149 against
//!    the optimum 1.002 on the paper's mixed structure near 84 rad/s).
//! 2. Minimise `λ_max(N*N + j(H*N − N*H))` over `log d_i` (full and `1×1` blocks), the
//!    entries of a general invertible factor `L_i` with `D_i = L_i* L_i` (repeated scalars
//!    of size `k > 1`) and the Hermitian `H_i` of the real blocks (for `1×1` real blocks
//!    through `H_i = s sinh(x_i)`, `s = σ̄` of the balanced start, because the optimal
//!    `H_i` of a real channel that does not matter tends to infinity), by BFGS with a
//!    weak Wolfe line search on the log-sum-exp smoothing `t log Σ exp(λ_k/t)` of the eigenvalues, for
//!    a decreasing sequence of `t` (Lewis & Overton 2013 show BFGS copes with the remaining
//!    non-smoothness). Gradients are exact: with `W = Σ_k w_k v_k v_k*` (softmax weights),
//!    `K = N − jH` and `Z = W K*`, a multiplicative change `D̂ ← (I + E) D̂` gives
//!    `dβ² = 2 Re tr(N Z E_r − Z N E_c)` and a change `dH` gives `dβ² = 2 Im tr(W N* dH)`.
//! 3. Certify: assemble the LMI in the original coordinates with the returned
//!    `D_r, D_c, G, β`, equilibrate it by the inertia-preserving congruence with
//!    `diag(D_c)^(−1/2)` and require its largest eigenvalue (Hermitian eigen-decomposition)
//!    to be at most a rounding-error tolerance (see [`MuCertificate::check`]), and that
//!    tolerance to be small against `β²` ([`MAX_RELATIVE_SLACK`]): huge real-block `G`
//!    make `GM − M*G*` lose the digits of the LMI, and such a certificate proves nothing
//!    (the bounded-G run then wins). If the check fails, the D-only bound `σ̄(D̂_r M D̂_c⁻¹)` with `G = 0` is certified instead, and
//!    failing that `σ̄(M)` with `D = I`, `G = 0`.
//!
//! # Scalings for D–K fitting
//! [`MuUpper::block_d`] and [`MuUpper::block_g`] are such that, with
//! `D_ω = diag(block_d[i] · I)` applied as `d_i` on the **rows** (the block's outputs) and
//! `d_i⁻¹` on the **columns** (the block's inputs), and `G_ω` the `p×q` matrix with
//! `block_g[i] · I` on the real blocks,
//!
//! ```text
//!   σ̄( (D_ω,rows M D_ω,cols⁻¹ / β − j G_ω) (I_q + G_ω* G_ω)^(−1/2) ) ≤ 1     (Γ form)
//! ```
//!
//! holds at `β = value` (exactly for full blocks and `1×1` scalars; see the field docs for
//! repeated scalars). [`gamma_condition`] evaluates the left side.

use super::linalg::{c, herm_eig, herm_max_eig, sigma_max, J};
use super::{check_input, MuError, MuOptions};
use crate::analysis::blocks::{BlockKind, BlockStructure};
use crate::lti::CMatrix;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Which bound was certified.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpperStatus {
    /// The optimised D,G (or D for complex structures) bound passed the check.
    Certified,
    /// The optimised bound failed the check; the D-only bound with the same `D` passed.
    DOnlyFallback,
    /// The optimised D,G bound (possibly raised slightly) passed the Γ-form test
    /// ([`gamma_condition`] ≤ 1 with a rounding guard) where the LMI check was too
    /// inaccurate to decide (huge real-block `G`, see [`MAX_RELATIVE_SLACK`]).
    CertifiedGammaForm,
    /// Both failed; the trivial bound `σ̄(M)` (`D = I`, `G = 0`) passed.
    SigmaMaxFallback,
    /// No bound passed the check (only with pathological, e.g. huge, entries).
    NotCertified,
}

/// `N = D̂_r M D̂_c⁻¹` for the scalings `sc`, or for Osborne balancing when `None`;
/// `None` if a factor is singular or `sc` does not match the structure.
pub(crate) fn balanced(m: &CMatrix, s: &BlockStructure, sc: Option<&MuScaling>) -> Option<CMatrix> {
    let pb = Problem::new(m, s);
    match sc {
        Some(sc) if sc.dhat.len() == s.blocks.len() => pb.scaled(sc),
        Some(_) => None,
        None => pb.scaled(&pb.osborne()),
    }
}

/// Scalings in factored form, one entry per block (warm starts, exact Γ form).
///
/// `dhat[i]` is `D̂_i`: `1×1` holding the positive scalar `d_i` for full blocks and `1×1`
/// scalars, or a general invertible `k×k` factor for repeated scalars (`D_i = D̂_i* D̂_i`).
/// `h[i]` is the Hermitian `k×k` matrix `H_i` (scaled coordinates, not divided by `β`) of a
/// real block, `0×0` for complex and full blocks.
#[derive(Debug, Clone, PartialEq)]
pub struct MuScaling {
    /// Factors `D̂_i`.
    pub dhat: Vec<CMatrix>,
    /// Scaled `H_i` of the real blocks.
    pub h: Vec<CMatrix>,
}

/// The D,G certificate of `μ ≤ beta`: `M* d_rows M + j(g M − M* g*) − beta² d_cols ≤ 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct MuCertificate {
    /// The certified bound `β`.
    pub beta: f64,
    /// `D_r` (`p×p`, Hermitian positive definite, block diagonal, on the rows of `M`).
    pub d_rows: CMatrix,
    /// `D_c` (`q×q`, Hermitian positive definite, block diagonal, on the columns of `M`).
    pub d_cols: CMatrix,
    /// `G` (`q×p`, Hermitian blocks on the real blocks, zero elsewhere).
    pub g: CMatrix,
}

/// Outcome of checking a certificate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CertificateCheck {
    /// Largest eigenvalue of the assembled LMI matrix.
    pub max_eig: f64,
    /// Tolerance it was compared with.
    pub tol: f64,
    /// `max_eig ≤ tol`, all entries finite and `d_rows`, `d_cols` positive definite.
    pub ok: bool,
    /// What the check proves despite rounding: the exact `λ_max(S L S)` is at most
    /// `max_eig + tol`, so the exact LMI is guaranteed at `β² + slack`, `slack =
    /// max(0, max_eig + tol) / λ_min(S D_c S)` (`∞` when the check fails). The check
    /// fails when `slack > MAX_RELATIVE_SLACK · β²`, so a certified `β` is proven up to a
    /// relative `MAX_RELATIVE_SLACK / 2` — unless the strict test in the
    /// rounding-equilibrated congruence passed, which proves the LMI at `β` (`slack = 0`).
    pub slack: f64,
}

impl MuCertificate {
    /// Checks the LMI `L = M* D_r M + j(G M − M* G*) − β² D_c ≤ 0` after the congruence
    /// `S L S`, `S = diag(D_c)^(−1/2)` (inertia-preserving, so the sign test is unchanged,
    /// and independent of the scale of `D`): `λ_max(S L S) ≤ c ε (p+q) ‖S B S‖_F` with the
    /// rounding-error scale `B = |M|ᵀ|D_r||M| + 2|G||M| + β²|D_c|` (entrywise moduli) and
    /// `c = factor`; and that `D_r`, `D_c` are positive definite (smallest eigenvalue of the
    /// unit-diagonal `S D S` above `c ε n`).
    ///
    /// # Errors
    /// [`MuError::Block`] if the certificate's sizes do not fit `m`,
    /// [`MuError::NoConvergence`] if the eigenvalue iteration fails.
    pub fn check(&self, m: &CMatrix, factor: f64) -> Result<CertificateCheck, MuError> {
        let (p, q) = (m.nrows(), m.ncols());
        if self.d_rows.shape() != (p, p)
            || self.d_cols.shape() != (q, q)
            || self.g.shape() != (q, p)
        {
            return Err(MuError::Block(crate::analysis::blocks::BlockError::Size {
                rows: self.d_rows.nrows(),
                cols: self.d_cols.nrows(),
                m_rows: p,
                m_cols: q,
            }));
        }
        let finite = |a: &CMatrix| a.iter().all(|z| z.re.is_finite() && z.im.is_finite());
        if !(self.beta.is_finite()
            && self.beta >= 0.0
            && finite(&self.d_rows)
            && finite(&self.d_cols)
            && finite(&self.g)
            && finite(m))
        {
            return Ok(CertificateCheck {
                max_eig: f64::NAN,
                tol: 0.0,
                ok: false,
                slack: f64::INFINITY,
            });
        }
        // Equilibrate by the congruence S(·)S, S = diag(D_c)^(-1/2): it preserves the
        // inertia (so L ≤ 0 ⇔ S L S ≤ 0) and makes the check independent of the scale of D.
        let sdiag = |d: &CMatrix| -> Option<Vec<f64>> {
            (0..d.nrows())
                .map(|i| {
                    let v = d[(i, i)].re;
                    (v > 0.0).then(|| 1.0 / v.sqrt())
                })
                .collect()
        };
        let (Some(sc), Some(sr)) = (sdiag(&self.d_cols), sdiag(&self.d_rows)) else {
            return Ok(CertificateCheck {
                max_eig: f64::NAN,
                tol: 0.0,
                ok: false,
                slack: f64::INFINITY,
            });
        };
        let mh = m.adjoint();
        let gm = &self.g * m;
        let raw = &mh * &self.d_rows * m + (&gm - gm.adjoint()) * J
            - &self.d_cols * c(self.beta * self.beta);
        // Rounding-error scale of the assembled terms: |M|ᵀ|D_r||M| + 2|G||M| + β²|D_c|.
        let am = m.map(|z| z.norm());
        let bound = am.transpose() * self.d_rows.map(|z| z.norm()) * &am
            + self.g.map(|z| z.norm()) * &am * 2.0
            + self.d_cols.map(|z| z.norm()) * (self.beta * self.beta);
        // λ_max of S L S and its tolerance c ε (p+q) ‖S B S‖_F for a diagonal congruence S.
        let scaled = |s: &[f64]| -> Result<(f64, f64), MuError> {
            let mut lmi = raw.clone();
            let mut scale = 0.0;
            for i in 0..q {
                for j in 0..q {
                    lmi[(i, j)] *= s[i] * s[j];
                    scale += (bound[(i, j)] * s[i] * s[j]).powi(2);
                }
            }
            let tol = factor * f64::EPSILON * (p + q) as f64 * scale.sqrt();
            Ok((herm_max_eig(&lmi)?, tol))
        };
        let (max_eig, tol) = scaled(&sc)?;
        // Smallest eigenvalue of the unit-diagonal S D S.
        let min_eig = |d: &CMatrix, s: &[f64]| -> Result<f64, MuError> {
            let n = d.nrows();
            let e = CMatrix::from_fn(n, n, |i, j| d[(i, j)] * (s[i] * s[j]));
            Ok(-herm_max_eig(&(-e))?)
        };
        let pd_tol = |n: usize| factor * f64::EPSILON * n as f64;
        let dc_min = min_eig(&self.d_cols, &sc)?;
        let definite = min_eig(&self.d_rows, &sr)? > pd_tol(p) && dc_min > pd_tol(q);
        let mut ok = max_eig <= tol && definite;
        let mut slack = if ok {
            (max_eig + tol).max(0.0) / dc_min
        } else {
            f64::INFINITY
        };
        // A certificate whose rounding guard is not small against β² proves little (huge
        // real-block G make GM − M*G* lose the digits of the LMI).
        if slack > MAX_RELATIVE_SLACK * self.beta * self.beta {
            ok = false;
        }
        // Strict test in the congruence that equilibrates the rounding scale instead,
        // S = diag(B)^(−1/2): a channel switched off by a huge G has a huge negative
        // diagonal that this scaling brings to order one with the rest, so the errors of
        // its row stay small against the eigenvalues. λ_max(S L S) ≤ −tol proves L < 0
        // outright (no slack).
        if !ok && definite {
            let sb: Option<Vec<f64>> = (0..q)
                .map(|i| {
                    let v = bound[(i, i)];
                    (v > 0.0 && v.is_finite()).then(|| 1.0 / v.sqrt())
                })
                .collect();
            if let Some(sb) = sb {
                let (max_b, tol_b) = scaled(&sb)?;
                if max_b <= -tol_b {
                    ok = true;
                    slack = 0.0;
                }
            }
        }
        Ok(CertificateCheck {
            max_eig,
            tol,
            ok,
            slack,
        })
    }
}

/// A certified upper bound of `μ_Δ(M)` with its scalings.
#[derive(Debug, Clone)]
pub struct MuUpper {
    /// The upper bound `β` (the certified one when `certified`).
    pub value: f64,
    /// `true` if `certificate` passed [`MuCertificate::check`], or (status
    /// [`UpperStatus::CertifiedGammaForm`], `check.ok == false`) the Γ-form test of
    /// `value`, `block_d`, `block_g` where the LMI check was too inaccurate to decide.
    pub certified: bool,
    /// Which bound is reported.
    pub status: UpperStatus,
    /// The D,G certificate of `value`.
    pub certificate: MuCertificate,
    /// Result of checking the certificate.
    pub check: CertificateCheck,
    /// One positive scalar per block, normalised so that the last block has `d = 1`:
    /// `D̂_i = d_i I` on the block's rows (outputs) and columns (inputs) for full blocks and
    /// `1×1` scalars (exact). For a repeated scalar of size `k > 1` the optimal `D̂_i` is a
    /// full matrix and `d_i = |det D̂_i|^(1/k)` is only its geometric-mean magnitude (the
    /// exact factor is in `scaling`). Rows get `d_i`, columns `d_i⁻¹`: `D M D⁻¹`.
    pub block_d: Vec<f64>,
    /// One real scalar per block: `H_i / β` for `1×1` real blocks (exact), the mean of the
    /// diagonal of `H_i / β` for repeated real blocks (approximate; exact in `scaling`),
    /// `0` for complex and full blocks, and all `0` when `value == 0`. For `1×1` real
    /// blocks `|block_g| ≤ MuOptions::g_max`.
    pub block_g: Vec<f64>,
    /// The factored scalings (normalised as `block_d`), usable as a warm start.
    pub scaling: MuScaling,
    /// `σ̄(M)`, the trivial bound.
    pub sigma_max: f64,
    /// Objective evaluations (eigen-decompositions) spent by the optimisation (all starts,
    /// and the bounded-G run).
    pub evaluations: usize,
}

/// Largest rounding guard `slack / β²` of a passing certificate (see
/// [`CertificateCheck::slack`]): a certified bound is proven up to a relative `5·10⁻⁷`
/// (in practice far less: the tolerance carries the factor
/// [`super::DEFAULT_CERTIFICATE_FACTOR`] over the rounding-error estimate).
pub const MAX_RELATIVE_SLACK: f64 = 1e-6;

/// Largest `|H_i|` of a warm start, relative to the scale `σ̄` of the balanced start (see
/// `Problem::warm_start`).
const WARM_H_CLIP: f64 = 4.0;

/// Rounds of holding real-block `H_i` at the limit [`MuOptions::g_max`].
const G_LIMIT_ROUNDS: usize = 4;

/// Maximum sweeps of the Osborne balancing (each costs `O(N²)` for `N` blocks).
const OSBORNE_SWEEPS: usize = 500;

/// Maximum trial steps of one weak Wolfe line search.
const LINE_SEARCH_TRIES: usize = 24;

/// How the scaling of block `i` enters the variable vector.
#[derive(Debug, Clone, Copy)]
enum DVar {
    /// `d = 1` (the normalised last block).
    Fixed,
    /// `d = exp(x[idx])`.
    Log(usize),
    /// `D̂_i` is the complex `k×k` matrix stored column-major as `(re, im)` pairs from `idx`.
    Mat(usize, usize),
}

/// How the `H_i` of block `i` enters the variable vector.
#[derive(Debug, Clone, Copy)]
enum HVar {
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
struct Problem<'a> {
    m: &'a CMatrix,
    s: &'a BlockStructure,
    row_off: Vec<usize>,
    col_off: Vec<usize>,
    dvar: Vec<DVar>,
    hvar: Vec<HVar>,
    nvar: usize,
    /// Scale `s` of the `1×1` real-block variables: `H_i = s sinh(x)`. The optimal `H_i`
    /// can be very large (a real channel that does not matter is switched off as
    /// `H_i → ∞`); the `sinh` map turns that slow asymptote into steady progress in `x`.
    hscale: f64,
}

/// One evaluation of the smoothed objective.
struct Eval {
    /// Smoothed value `t log Σ exp(λ_k / t)`.
    f: f64,
    /// Its gradient.
    g: Vec<f64>,
    /// `λ_max = β²` at this point.
    lmax: f64,
}

impl<'a> Problem<'a> {
    fn new(m: &'a CMatrix, s: &'a BlockStructure) -> Self {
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
    fn scaling(&self, x: &[f64]) -> MuScaling {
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
    fn vars(&self, sc: &MuScaling) -> Result<Vec<f64>, MuError> {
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
    fn warm_start(&self, sc: &MuScaling) -> Result<Vec<f64>, MuError> {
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

    /// `D̂_r` (`p×p`) and `D̂_c⁻¹` (`q×q`), or `None` if a factor is singular.
    fn factors(&self, sc: &MuScaling) -> Option<(CMatrix, CMatrix, CMatrix)> {
        let (p, q) = (self.m.nrows(), self.m.ncols());
        let mut dr = CMatrix::zeros(p, p);
        let mut dc = CMatrix::zeros(q, q);
        let mut dci = CMatrix::zeros(q, q);
        for (i, b) in self.s.blocks.iter().enumerate() {
            let (r0, c0) = (self.row_off[i], self.col_off[i]);
            let d = &sc.dhat[i];
            if d.shape() == (1, 1) && (b.kind == BlockKind::Full || b.inputs == 1) {
                let v = d[(0, 0)];
                if !(v.norm() > 0.0 && v.norm().is_finite()) {
                    return None;
                }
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
    fn scaled(&self, sc: &MuScaling) -> Option<CMatrix> {
        let mut n = self.m.clone();
        for (i, b) in self.s.blocks.iter().enumerate() {
            let (r0, c0) = (self.row_off[i], self.col_off[i]);
            let d = &sc.dhat[i];
            if d.shape() == (1, 1) && (b.kind == BlockKind::Full || b.inputs == 1) {
                let v = d[(0, 0)];
                if !(v.norm() > 0.0 && v.norm().is_finite()) {
                    return None;
                }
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
    fn hmat(&self, sc: &MuScaling) -> CMatrix {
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
    fn eval(&self, x: &[f64], t: f64) -> Result<Option<Eval>, MuError> {
        let sc = self.scaling(x);
        let Some(n) = self.scaled(&sc) else {
            return Ok(None);
        };
        let h = self.hmat(&sc);
        let k = &n - &h * J;
        let a = k.adjoint() * &k - h.adjoint() * &h;
        if a.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
            return Ok(None);
        }
        let (lam, v) = herm_eig(&a)?;
        let lmax = lam.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let q = a.nrows();
        let mut w = vec![0.0; q];
        let mut sum = 0.0;
        for (wi, &l) in w.iter_mut().zip(lam.iter()) {
            *wi = ((l - lmax) / t).exp();
            sum += *wi;
        }
        let f = lmax + t * sum.ln();
        // W = V_s diag(w_s) V_s* over the eigenvectors with non-negligible weight, so
        // Z = W K* = V_s diag(w_s) (K V_s)* and Y = W N* = V_s diag(w_s) (N V_s)*.
        let keep: Vec<usize> = (0..q).filter(|&j| w[j] / sum >= 1e-16).collect();
        let mut vs = CMatrix::zeros(q, keep.len());
        let mut vw = CMatrix::zeros(q, keep.len());
        for (col, &j) in keep.iter().enumerate() {
            vs.set_column(col, &v.column(j));
            vw.set_column(col, &(v.column(j) * c(w[j] / sum)));
        }
        let z = &vw * (&k * &vs).adjoint();
        let y = &vw * (&n * &vs).adjoint();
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
                    g[idx] = 2.0 * y[(c0, r0)].im * self.hscale * x[idx].cosh();
                }
                HVar::Herm(idx, kk) => {
                    let yi = |u: usize, v: usize| y[(c0 + u, r0 + v)];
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
        Ok(Some(Eval { f, g, lmax }))
    }

    /// Osborne balancing of the block Frobenius norms: `x_i = d_i²` minimising
    /// `Σ_{i≠j} b_ij x_i / x_j` with `b_ij = ‖M_ij‖²_F` by exact coordinate minimisation.
    fn osborne(&self) -> MuScaling {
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
            if change < 1e-6 {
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
fn scalar_d(d: &CMatrix) -> Result<f64, MuError> {
    if d.shape() != (1, 1) || !(d[(0, 0)].norm() > 0.0) || !d[(0, 0)].norm().is_finite() {
        return Err(MuError::WarmStart(
            "scalar D must be 1x1, non-zero and finite".into(),
        ));
    }
    Ok(d[(0, 0)].norm())
}

/// Hermitian `k×k` matrix from `k²` parameters (diagonal, then `(re, im)` of `a < b`).
fn herm_from_params(x: &[f64], k: usize) -> CMatrix {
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
fn params_from_herm(h: &CMatrix, x: &mut [f64]) {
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

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// BFGS with a weak Wolfe line search on the smoothed objective at smoothing `t`.
/// Returns the point with the smallest `λ_max` met and the number of evaluations.
fn bfgs(
    pb: &Problem<'_>,
    x0: Vec<f64>,
    t: f64,
    iters: usize,
    rtol: f64,
) -> Result<(Vec<f64>, f64, usize), MuError> {
    let n = x0.len();
    let mut evals = 1;
    let Some(mut cur) = pb.eval(&x0, t)? else {
        return Ok((x0, f64::INFINITY, evals));
    };
    let mut x = x0;
    let mut best = (x.clone(), cur.lmax);
    if n == 0 {
        return Ok((best.0, best.1, evals));
    }
    let mut hinv = DMatrix::<f64>::identity(n, n);
    let mut first = true;
    let mut stall = 0;
    for _ in 0..iters {
        if cur.lmax <= 0.0 {
            break;
        }
        let g = nalgebra::DVector::from_column_slice(&cur.g);
        let mut d: Vec<f64> = (-(&hinv * &g)).iter().copied().collect();
        let mut gd = dot(&cur.g, &d);
        if !(gd < 0.0) {
            hinv = DMatrix::identity(n, n);
            d = cur.g.iter().map(|v| -v).collect();
            gd = dot(&cur.g, &d);
            first = true;
        }
        if !(gd < 0.0) {
            break;
        }
        let dn = dot(&d, &d).sqrt();
        let mut step = if first { (1.0 / dn).min(1.0) } else { 1.0 };
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        let mut accepted = None;
        for _ in 0..LINE_SEARCH_TRIES {
            let xt: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + step * b).collect();
            evals += 1;
            match pb.eval(&xt, t)? {
                Some(e) if e.f <= cur.f + 1e-4 * step * gd => {
                    if e.lmax < best.1 {
                        best = (xt.clone(), e.lmax);
                    }
                    if dot(&e.g, &d) >= 0.9 * gd {
                        accepted = Some((xt, e, step));
                        break;
                    }
                    lo = step;
                    if hi.is_finite() {
                        accepted = Some((xt, e, step));
                    }
                }
                _ => hi = step,
            }
            step = if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                2.0 * step
            };
            if hi.is_finite() && (hi - lo) < 1e-14 * (1.0 + lo) {
                break;
            }
        }
        let Some((xt, e, st)) = accepted else {
            break;
        };
        let s: Vec<f64> = d.iter().map(|v| st * v).collect();
        let yv: Vec<f64> = e.g.iter().zip(&cur.g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &yv);
        let decrease = cur.f - e.f;
        let fscale = cur.f.abs().max(1e-300);
        x = xt;
        cur = e;
        if sy > 1e-12 * dot(&s, &s).sqrt() * dot(&yv, &yv).sqrt() {
            if first {
                hinv *= sy / dot(&yv, &yv);
                first = false;
            }
            let sv = nalgebra::DVector::from_column_slice(&s);
            let yd = nalgebra::DVector::from_column_slice(&yv);
            let rho = 1.0 / sy;
            let hy = &hinv * &yd;
            let yhy = yd.dot(&hy);
            hinv += (&sv * sv.transpose()) * (rho * rho * yhy + rho)
                - (&hy * sv.transpose() + &sv * hy.transpose()) * rho;
        }
        if decrease <= rtol * fscale {
            stall += 1;
            if stall >= 3 {
                break;
            }
        } else {
            stall = 0;
        }
    }
    Ok((best.0, best.1, evals))
}

/// Minimises `λ_max` from `x0` by BFGS on the smoothed objective for each smoothing stage
/// of `opts` in turn. A start where the objective is undefined (singular factor, overflow)
/// is replaced by the identity scalings. Returns the best point, its `λ_max` and the
/// number of evaluations.
fn optimise(
    pb: &Problem<'_>,
    x0: Vec<f64>,
    opts: &MuOptions,
) -> Result<(Vec<f64>, f64, usize), MuError> {
    let lmax_of = |x: &[f64]| -> Result<f64, MuError> {
        Ok(pb.eval(x, 1.0)?.map_or(f64::INFINITY, |e| e.lmax))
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
    let floor = 1e-12 * lmax.abs();
    for &trel in &opts.smoothing {
        if lmax <= 0.0 || !lmax.is_finite() {
            break;
        }
        let t = trel * lmax.max(floor);
        let (xn, ln, ne) = bfgs(pb, x.clone(), t, opts.upper_iterations, opts.upper_rtol)?;
        evals += ne;
        if ln <= lmax {
            x = xn;
            lmax = ln;
        }
    }
    Ok((x, lmax, evals))
}

/// Certificate of the scalings `sc` at `beta`.
fn certificate_of(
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

/// Certified D,G upper bound of `μ_Δ(M)` (see the module documentation).
///
/// # Errors
/// [`MuError::Block`] if the structure does not fit `m`, [`MuError::NonFinite`] for a
/// NaN/∞ entry, [`MuError::InvalidOptions`], [`MuError::NoConvergence`] if an eigenvalue or
/// singular value iteration fails. A bound that cannot be certified is not an error: it is
/// reported through [`MuUpper::status`].
pub fn mu_upper(m: &CMatrix, s: &BlockStructure, opts: &MuOptions) -> Result<MuUpper, MuError> {
    mu_upper_warm(m, s, opts, None)
}

/// [`mu_upper`] with an optional warm start (e.g. the scalings of a neighbouring frequency).
///
/// The optimisation runs from the Osborne start and from the warm start (its real-block
/// `H_i` clipped, see the module documentation) and keeps the smaller bound, so the result
/// is never worse than the cold one; the warm start helps where the cold run stalls.
///
/// # Errors
/// As [`mu_upper`], and [`MuError::WarmStart`] if `warm` does not match the structure.
pub fn mu_upper_warm(
    m: &CMatrix,
    s: &BlockStructure,
    opts: &MuOptions,
    warm: Option<&MuScaling>,
) -> Result<MuUpper, MuError> {
    upper_from(m, s, opts, warm, true)
}

/// [`mu_upper_warm`] run from the warm start, and from the Osborne start when `cold` is
/// `true` or there is no warm start.
pub(crate) fn upper_from(
    m: &CMatrix,
    s: &BlockStructure,
    opts: &MuOptions,
    warm: Option<&MuScaling>,
    cold: bool,
) -> Result<MuUpper, MuError> {
    check_input(m, s)?;
    opts.validate()?;
    let mut pb = Problem::new(m, s);
    let sigma = sigma_max(m)?;
    let start = pb.osborne();
    if let Some(n) = pb.scaled(&start) {
        let sn = sigma_max(&n)?;
        if sn > 0.0 && sn.is_finite() {
            pb.hscale = sn;
        }
    }
    let pb = pb;
    let mut evals = 0;
    // Starts: Osborne balancing with H = 0, and the warm start with its H clipped (see
    // `warm_start`). Each is optimised in full and the smaller β² is kept, so a warm start
    // can only improve on the cold result.
    let mut starts = Vec::with_capacity(2);
    if cold || warm.is_none() {
        starts.push(pb.vars(&start)?);
    }
    if let Some(w) = warm {
        starts.push(pb.warm_start(w)?);
    }
    let mut best: Option<(Vec<f64>, f64)> = None;
    for x0 in starts {
        let (xs, ls, ne) = optimise(&pb, x0, opts)?;
        evals += ne;
        if best.as_ref().is_none_or(|b| ls < b.1) {
            best = Some((xs, ls));
        }
    }
    let (x, lmax) = best.expect("there is at least one start");
    let mut result = finish(&pb, x.clone(), lmax, opts.g_max, opts, sigma, evals)?;
    // With real blocks and unbounded G the optimum is also limited to bounded G (see
    // [`super::RETRY_G_MAX`]): where an unbounded G drifts off, the unbounded optimum can
    // fail its check or stall above the bounded one. The smaller certified bound of the
    // two is kept.
    if s.has_real() && opts.g_max > super::RETRY_G_MAX {
        let retry = finish(
            &pb,
            x,
            lmax,
            super::RETRY_G_MAX,
            opts,
            sigma,
            result.evaluations,
        )?;
        if retry.certified && (!result.certified || retry.value < result.value) {
            result = retry;
        } else {
            result.evaluations = retry.evaluations;
        }
    }
    Ok(result)
}

/// From the optimum `x` (`λ_max = lmax`): hold the `1×1` real-block `H_i` at `±g_max β`
/// where they exceed it (re-optimising the other variables), then check the D,G
/// certificate and its fallbacks and return the smallest certified bound (status
/// [`UpperStatus::NotCertified`] if none passes). `evals` counts earlier evaluations.
fn finish(
    pb: &Problem<'_>,
    x: Vec<f64>,
    lmax: f64,
    g_max: f64,
    opts: &MuOptions,
    sigma: f64,
    evals: usize,
) -> Result<MuUpper, MuError> {
    let (m, s) = (pb.m, pb.s);
    let mut pb = pb.clone();
    let (mut x, mut lmax, mut evals) = (x, lmax, evals);
    if g_max.is_finite() {
        // Hold every 1×1 real block with |H_i| > g_max β at ±g_max β and re-optimise the
        // other variables; repeat while new blocks exceed the limit.
        for _ in 0..G_LIMIT_ROUNDS {
            let beta = lmax.max(0.0).sqrt();
            let sc = pb.scaling(&x);
            let mut changed = false;
            for i in 0..pb.hvar.len() {
                if let HVar::Scalar(idx) = pb.hvar[i] {
                    let h = sc.h[i][(0, 0)].re;
                    if h.abs() > g_max * beta {
                        pb.hvar[i] = HVar::Fixed(h.signum() * g_max * beta);
                        x[idx] = 0.0;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
            lmax = pb.eval(&x, 1.0)?.map_or(f64::INFINITY, |e| e.lmax);
            evals += 1;
            let n = opts.smoothing.len();
            for &trel in &opts.smoothing[n.saturating_sub(2)..] {
                if lmax <= 0.0 || !lmax.is_finite() {
                    break;
                }
                let t = trel * lmax;
                let (xn, ln, ne) = bfgs(&pb, x.clone(), t, opts.upper_iterations, opts.upper_rtol)?;
                evals += ne;
                if ln <= lmax {
                    x = xn;
                    lmax = ln;
                }
            }
        }
    }
    let pb = pb;
    let sc = normalise(&pb, pb.scaling(&x));
    // With held H_i the bound may have dropped below |H_i|/g_max: report the larger β
    // (the LMI holds a fortiori), so that every |block_g| ≤ g_max.
    let h_floor = if g_max.is_finite() {
        sc.h.iter()
            .filter(|h| h.shape() == (1, 1))
            .map(|h| h[(0, 0)].re.abs() / g_max)
            .fold(0.0, f64::max)
    } else {
        0.0
    };
    let beta = lmax.max(0.0).sqrt().max(h_floor);
    let factor = opts.certificate_factor;
    let mut candidates: Vec<(UpperStatus, Option<MuCertificate>, bool)> = Vec::new();
    if lmax.is_finite() {
        candidates.push((
            UpperStatus::Certified,
            certificate_of(&pb, &sc, beta, true),
            true,
        ));
        if let Some((dr, _dc, dci)) = pb.factors(&sc) {
            let bd = sigma_max(&(&dr * m * &dci))?;
            candidates.push((
                UpperStatus::DOnlyFallback,
                certificate_of(&pb, &sc, bd, false),
                false,
            ));
        }
    }
    let (p, q) = (m.nrows(), m.ncols());
    candidates.push((
        UpperStatus::SigmaMaxFallback,
        Some(MuCertificate {
            beta: sigma,
            d_rows: CMatrix::identity(p, p),
            d_cols: CMatrix::identity(q, q),
            g: CMatrix::zeros(q, p),
        }),
        false,
    ));
    // Every candidate is checked; the smallest certified bound is reported (the D-only
    // bound of a D,G optimum can be far above σ̄(M) when G carried the bound).
    let mut best: Option<MuUpper> = None;
    let mut last = None;
    for (status, cert, with_g) in candidates {
        let Some(cert) = cert else { continue };
        let check = cert.check(m, factor)?;
        let ok = check.ok;
        let use_sc = match status {
            UpperStatus::SigmaMaxFallback => identity_scaling(s),
            _ if !with_g => MuScaling {
                dhat: sc.dhat.clone(),
                h: sc
                    .h
                    .iter()
                    .map(|h| CMatrix::zeros(h.nrows(), h.ncols()))
                    .collect(),
            },
            _ => sc.clone(),
        };
        let mut result = build_result(s, cert, check, status, use_sc, sigma, evals);
        let ok = ok || (with_g && raise_certify(m, s, &mut result, factor)?);
        if ok {
            // A later (fallback) candidate replaces an earlier one only if clearly smaller.
            if best
                .as_ref()
                .is_none_or(|b| result.value < b.value * (1.0 - 1e-9))
            {
                best = Some(result);
            }
        } else {
            last = Some(result);
        }
    }
    if let Some(b) = best {
        return Ok(b);
    }
    let mut r = last.expect("the sigma-max candidate is always present");
    r.status = UpperStatus::NotCertified;
    r.certified = false;
    Ok(r)
}

/// Relative raises of β tried by [`raise_certify`].
const RAISES: [f64; 9] = [1e-12, 1e-10, 1e-8, 1e-6, 1e-5, 1e-4, 1e-3, 3e-3, 1e-2];

/// Certifies a D,G optimum that failed its check at the optimised β by raising β.
///
/// At the optimum the LMI is tight (`λ_max ≈ 0`), and where a huge real-block `G`
/// switches a channel off its rounding tolerance can exceed any slack that β could absorb.
/// For each raise of [`RAISES`] (same `D`, same `H`) two tests are tried:
/// 1. the certificate check at the raised β ([`MuCertificate::check`], whose strict test in
///    the rounding-equilibrated congruence needs the margin that the raise creates);
/// 2. for structures whose scalings the per-block scalars represent exactly (`1×1`
///    scalars and full blocks), the Γ form `σ̄((DMD⁻¹/β − jG)(I + G*G)^(−1/2))` below
///    `1 − c ε (p+q)` (Fan, Tits & Doyle 1991; Young, Newlin & Doyle 1995). A channel
///    switched off by `|G| → ∞` pins one of its singular values at 1 whatever β, so such a
///    certificate passes only test 1.
///
/// Returns whether `u` was certified, then with the raised `value` (status
/// [`UpperStatus::Certified`] or [`UpperStatus::CertifiedGammaForm`]).
fn raise_certify(
    m: &CMatrix,
    s: &BlockStructure,
    u: &mut MuUpper,
    factor: f64,
) -> Result<bool, MuError> {
    if !(u.value > 0.0) || !u.value.is_finite() {
        return Ok(false);
    }
    let exact = s
        .blocks
        .iter()
        .all(|b| b.kind == BlockKind::Full || b.inputs == 1);
    let guard = factor * f64::EPSILON * (m.nrows() + m.ncols()) as f64;
    let beta0 = u.value;
    for raise in RAISES {
        let beta = beta0 * (1.0 + raise);
        let mut cert = u.certificate.clone();
        cert.beta = beta;
        let check = cert.check(m, factor)?;
        if check.ok {
            u.value = beta;
            u.certificate = cert;
            u.check = check;
            u.certified = true;
            u.status = UpperStatus::Certified;
            // The Γ-form scalars are H/β: keep H, divide by the new β.
            for g in &mut u.block_g {
                *g *= beta0 / beta;
            }
            return Ok(true);
        }
        if exact && gamma_condition(m, s, beta, &u.block_d, &u.block_g)? <= 1.0 - guard {
            u.value = beta;
            u.certificate.beta = beta;
            u.certified = true;
            u.status = UpperStatus::CertifiedGammaForm;
            return Ok(true);
        }
    }
    Ok(false)
}

/// Identity scalings (`D = I`, `H = 0`).
fn identity_scaling(s: &BlockStructure) -> MuScaling {
    MuScaling {
        dhat: s
            .blocks
            .iter()
            .map(|b| {
                let k = if b.kind == BlockKind::Full {
                    1
                } else {
                    b.inputs
                };
                CMatrix::identity(k, k)
            })
            .collect(),
        h: s.blocks
            .iter()
            .map(|b| {
                if b.kind == BlockKind::Real {
                    CMatrix::zeros(b.inputs, b.inputs)
                } else {
                    CMatrix::zeros(0, 0)
                }
            })
            .collect(),
    }
}

/// Divides all factors by the last block's scalar magnitude.
fn normalise(pb: &Problem<'_>, mut sc: MuScaling) -> MuScaling {
    let nb = sc.dhat.len();
    let k = sc.dhat[nb - 1].nrows();
    let det = sc.dhat[nb - 1].clone().determinant().norm();
    let scale = det.powf(1.0 / k as f64);
    if scale.is_finite() && scale > 0.0 && pb.nvar > 0 {
        for d in &mut sc.dhat {
            *d /= c(scale);
        }
    }
    sc
}

fn build_result(
    s: &BlockStructure,
    certificate: MuCertificate,
    check: CertificateCheck,
    status: UpperStatus,
    scaling: MuScaling,
    sigma: f64,
    evaluations: usize,
) -> MuUpper {
    let beta = certificate.beta;
    let mags: Vec<f64> = scaling
        .dhat
        .iter()
        .map(|d| d.clone().determinant().norm().powf(1.0 / d.nrows() as f64))
        .collect();
    let last = *mags
        .last()
        .expect("a block structure has at least one block");
    let block_d = mags.iter().map(|v| v / last).collect();
    let block_g = s
        .blocks
        .iter()
        .zip(&scaling.h)
        .map(|(b, h)| {
            if b.kind != BlockKind::Real || beta <= 0.0 {
                0.0
            } else {
                (0..b.inputs).map(|a| h[(a, a)].re).sum::<f64>() / (b.inputs as f64 * beta)
            }
        })
        .collect();
    MuUpper {
        value: beta,
        certified: check.ok,
        status,
        certificate,
        check,
        block_d,
        block_g,
        scaling,
        sigma_max: sigma,
        evaluations,
    }
}

/// The Γ-form quantity `σ̄((D M D⁻¹/β − jG)(I + G*G)^(−1/2))` for per-block scalars.
///
/// `D` puts `block_d[i]` on the rows (outputs) of block `i` and `1/block_d[i]` on its
/// columns (inputs); `G` (`p×q`) is `block_g[i] I` on real blocks and zero elsewhere. A
/// value `≤ 1` proves `μ_Δ(M) ≤ beta` (for repeated scalars only the scalar-times-identity
/// scalings are expressible here).
///
/// # Errors
/// [`MuError::Block`] if the structure does not fit, [`MuError::InvalidOptions`] if the
/// vectors have the wrong length, `beta ≤ 0` or a `d ≤ 0`, [`MuError::NoConvergence`] if
/// the SVD fails.
pub fn gamma_condition(
    m: &CMatrix,
    s: &BlockStructure,
    beta: f64,
    block_d: &[f64],
    block_g: &[f64],
) -> Result<f64, MuError> {
    check_input(m, s)?;
    let nb = s.blocks.len();
    if block_d.len() != nb || block_g.len() != nb {
        return Err(MuError::InvalidOptions(format!(
            "block_d and block_g need {nb} entries"
        )));
    }
    if !(beta > 0.0) || block_d.iter().any(|d| !(*d > 0.0 && d.is_finite())) {
        return Err(MuError::InvalidOptions(
            "beta and block_d must be positive".into(),
        ));
    }
    let (ro, co) = (s.row_offsets(), s.col_offsets());
    let mut k = m.clone();
    let mut colscale = vec![1.0; m.ncols()];
    for (i, b) in s.blocks.iter().enumerate() {
        for a in 0..b.outputs {
            k.row_mut(ro[i] + a).scale_mut(block_d[i] / beta);
        }
        for a in 0..b.inputs {
            k.column_mut(co[i] + a).scale_mut(1.0 / block_d[i]);
        }
    }
    for (i, b) in s.blocks.iter().enumerate() {
        if b.kind == BlockKind::Real {
            for a in 0..b.inputs {
                k[(ro[i] + a, co[i] + a)] -= J * block_g[i];
                colscale[co[i] + a] = 1.0 / (1.0 + block_g[i] * block_g[i]).sqrt();
            }
        }
    }
    for (j, f) in colscale.iter().enumerate() {
        k.column_mut(j).scale_mut(*f);
    }
    sigma_max(&k)
}
