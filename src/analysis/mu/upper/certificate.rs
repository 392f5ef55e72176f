//! The D,G certificate of an upper bound and its rounding-aware check; the Γ-form test.

use super::*;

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
            return Err(MuError::Block(crate::lti::BlockError::Size {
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
