//! Real Schur form by the small-bulge Francis double-shift QR iteration with exceptional
//! shifts and the Ahues–Tisseur deflation test (the method of LAPACK `dlahqr`/`dlanv2`).
//!
//! [`real_schur`] reduces `M` to upper Hessenberg form `M = Q₀ H Q₀ᵀ` by Householder
//! reflections (nalgebra's [`Hessenberg`](nalgebra::linalg::Hessenberg)), then runs
//! [`hessenberg_qr`] on `H`, which drives `H` to quasi-triangular form `T = Zᵀ H Z` and
//! accumulates `Q = Q₀ Z`, so that `M = Q T Qᵀ` with `Q` orthogonal.
//!
//! # The iteration
//! The active window is `H[l..=i, l..=i]`: rows below `i` have converged, and `l` is the
//! last index at which a subdiagonal entry was found negligible. Each step
//!
//! 1. **deflates**: scanning `k = i, i−1, …, l+1`, `h(k,k−1)` is set to zero when it is
//!    below the underflow-safe floor `smlnum = safmin · n / ulp`, or when
//!    `|h(k,k−1)| ≤ ulp · (|h(k−1,k−1)| + |h(k,k)|)` *and* the sharper test of Ahues &
//!    Tisseur holds: with `ab = max(|h(k,k−1)|, |h(k−1,k)|)`, `ba = min(…)`,
//!    `aa = max(|h(k,k)|, |h(k−1,k−1) − h(k,k)|)`, `bb = min(…)`,
//!    `ba · (ab / (aa+ab)) ≤ max(smlnum, ulp · bb · (aa / (aa+ab)))`. The second test is
//!    the conservative one: it accepts the deflation only if the product
//!    `h(k,k−1) h(k−1,k)` is negligible against `|h(k,k)|` times the gap
//!    `|h(k−1,k−1) − h(k,k)|`, i.e. if zeroing `h(k,k−1)` moves the eigenvalues of the 2×2
//!    block `H[k−1..=k, k−1..=k]` by rounding relative to themselves, which keeps small
//!    eigenvalues of graded matrices accurate. When a 1×1 or 2×2 block splits off at the
//!    bottom, `i` moves up.
//! 2. **chooses shifts** `σ₁, σ₂`: the eigenvalues of the trailing 2×2 block (Wilkinson's
//!    double shift; of two real ones, the one closer to `h(i,i)` is used twice). After
//!    10, 30, 50, … steps without a deflation an **exceptional shift** replaces them: the
//!    eigenvalues of `[w + ¾s, −0.4375 s; s, w + ¾s]` with `s = |h(i,i−1)| + |h(i−1,i−2)|`
//!    and `w = h(i,i)`; after 20, 40, … steps the same with `s = |h(l+1,l)| + |h(l+2,l+1)|`
//!    and `w = h(l,l)` at the top of the window. These break the cycles that a pure
//!    Wilkinson strategy can fall into (e.g. on cyclic permutation matrices, whose
//!    eigenvalues all have modulus one).
//! 3. **chases a bulge**: the first column of `(H − σ₁I)(H − σ₂I)` (real even for a complex
//!    pair) has three nonzero entries; a 3×3 Householder reflector maps it onto `e₁`, and
//!    further reflectors return the matrix to Hessenberg form (implicit Q theorem). The
//!    sweep starts at the largest `m` in `l..=i−2` where `h(m,m−1)` times the entries the
//!    reflector would create in column `m−1` is negligible (two consecutive small
//!    subdiagonals), or at `l`; the window above `m` is left alone.
//! 4. on an active window of [`AED_MIN_WINDOW`] rows or more, **deflates early** first
//!    (Braman, Byers & Mathias 2002; LAPACK `dlaqr2`): the trailing rows of the window are
//!    brought to Schur form, their eigenvalues whose coupling to the rest (the "spike")
//!    is below rounding are deflated at once, and when none is, the undeflated ones serve
//!    as the shifts of the next up to [`MAX_AED_SWEEPS`] double-shift sweeps (the shifts of
//!    a multishift step, chased one pair at a time rather than as a chain of small bulges:
//!    no level-3 updates). With it the iteration is 1.15–1.35× faster than nalgebra's on
//!    matrices of order 192–320, where the double-shift iteration alone was no faster.
//!    Every tenth round takes the standard step, so the exceptional shifts stay in force.
//!
//! A converged 2×2 block is **standardized** by one rotation ([`standardize_2x2`], as
//! `dlanv2`): real eigenvalues give an upper triangular block (the subdiagonal set to an
//! exact zero), a complex pair `α ± iβ` gives `[α b; c α]` with `b c < 0`, `β = √|bc|`.
//! The rotation is applied to the rest of `T` and to `Q`.
//!
//! The iteration budget is `30 · max(10, n)` steps per deflation, as in `dlahqr`; when it
//! is exhausted [`hessenberg_qr`] reports failure rather than looping.
//!
//! References: J. G. F. Francis, "The QR transformation: a unitary analogue to the LR
//! transformation, parts I and II", Computer J. 4 (1961–62) 265–271, 332–345;
//! G. H. Golub & C. F. Van Loan, *Matrix Computations*, 4th ed., Johns Hopkins 2013,
//! §7.5 (Hessenberg reduction, implicit double-shift step, deflation, exceptional shifts);
//! M. Ahues & F. Tisseur, "A new deflation criterion for the QR algorithm", LAPACK
//! Working Note 122 (1997); K. Braman, R. Byers & R. Mathias, "The multishift QR
//! algorithm. Part II: Aggressive early deflation", SIAM J. Matrix Anal. Appl. 23(4),
//! 2002; E. Anderson et al., *LAPACK Users' Guide*, 3rd ed., SIAM 1999
//! (routines `dlahqr`, `dlanv2`, `dlarfg`).

use nalgebra::DMatrix;

/// Steps without a deflation after which an exceptional shift is used (every such period).
const EXCEPTIONAL_PERIOD: usize = 10;
/// Exceptional shift: diagonal of the 2×2 block, in units of `s`.
const EXCEPTIONAL_DIAG: f64 = 0.75;
/// Exceptional shift: the product of the off-diagonal entries, in units of `s²`.
const EXCEPTIONAL_OFFDIAG: f64 = -0.4375;
/// QR steps allowed per deflation, in units of `max(10, n)`.
const STEPS_PER_DIM: usize = 30;

/// `|a|` with the sign of `b` (`+` for `b = ±0`, as Fortran's `SIGN`).
fn sign(a: f64, b: f64) -> f64 {
    if b >= 0.0 || b.is_nan() {
        a.abs()
    } else {
        -a.abs()
    }
}

/// Householder reflector `P = I − τ v vᵀ` with `v = (1, x')` such that
/// `P (α, x)ᵀ = (β, 0, …)ᵀ`, `|β| = ‖(α, x)‖`, `β` of the sign opposite to `α` (no
/// cancellation in `α − β`). Overwrites `x` with `x'` and returns `(β, τ)`; `τ = 0`
/// (`P = I`) when `x = 0`. (Golub & Van Loan §5.1.2; LAPACK `dlarfg`.)
fn reflector(alpha: f64, x: &mut [f64]) -> (f64, f64) {
    let xnorm = x.iter().fold(0.0f64, |acc, v| acc.hypot(*v));
    if xnorm == 0.0 {
        return (alpha, 0.0);
    }
    let beta = -sign(alpha.hypot(xnorm), alpha);
    let tau = (beta - alpha) / beta;
    let scale = 1.0 / (alpha - beta);
    for v in x.iter_mut() {
        *v *= scale;
    }
    (beta, tau)
}

/// A 2×2 block in standard form with the rotation that produces it (see
/// [`standardize_2x2`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Standard2x2 {
    /// The block `[a b; c d]`: `c = 0` (real eigenvalues `a`, `d`) or `a = d`, `b c < 0`.
    pub abcd: [f64; 4],
    /// Rotation cosine.
    pub cs: f64,
    /// Rotation sine.
    pub sn: f64,
}

/// Schur factorization of a real 2×2 block in standard form:
/// `[a b; c d] = G [a' b'; c' d'] Gᵀ`, `G = [cs −sn; sn cs]`, with either `c' = 0`
/// (real eigenvalues on the diagonal) or `a' = d'` and `b' c' < 0` (eigenvalues
/// `a' ± i √|b' c'|`).
///
/// Method (as LAPACK `dlanv2`): with `p = (a − d)/2` and `z = p² + b c` evaluated without
/// overflow, `z` clearly positive means real eigenvalues, and the rotation onto the
/// eigenvector of `a + z'`, `z' = p + sign(p)√z`, triangularizes the block; otherwise the
/// rotation by the angle `θ` with `tan 2θ = (a − d)/(b + c)` makes both diagonal entries
/// equal to `(a + d)/2`, after which `b' c' ≥ 0` (real, nearly equal eigenvalues the sign
/// test could not decide) is triangularized by one more rotation.
pub(crate) fn standardize_2x2(a: f64, b: f64, c: f64, d: f64) -> Standard2x2 {
    // Above this, z is taken as positive (real eigenvalues); LAPACK's MULTPL · eps.
    let real_threshold = 4.0 * f64::EPSILON;
    // Powers of two bracketing the safe range of the angle computation (LAPACK SAFMN2,
    // SAFMX2: 2^((log₂(safmin/eps))/2) and its inverse).
    let safmn2 = 2f64.powi(((f64::MIN_POSITIVE / f64::EPSILON).log2() / 2.0) as i32);
    let safmx2 = 1.0 / safmn2;
    let (mut a, mut b, mut c, mut d) = (a, b, c, d);
    let (mut cs, mut sn) = (1.0, 0.0);
    if c == 0.0 {
        // Already upper triangular.
    } else if b == 0.0 {
        // Lower triangular: swap the two coordinates.
        cs = 0.0;
        sn = 1.0;
        std::mem::swap(&mut a, &mut d);
        b = -c;
        c = 0.0;
    } else if a - d == 0.0 && sign(1.0, b) != sign(1.0, c) {
        // Already standard.
    } else {
        let diff = a - d;
        let p = 0.5 * diff;
        let bcmax = b.abs().max(c.abs());
        let bcmin = b.abs().min(c.abs()) * sign(1.0, b) * sign(1.0, c);
        let scale = p.abs().max(bcmax);
        let z = (p / scale) * p + (bcmax / scale) * bcmin;
        if z >= real_threshold {
            // Real eigenvalues, well separated: a' = d + z', d' = d − bc/z'.
            let zz = p + sign(scale.sqrt() * z.sqrt(), p);
            a = d + zz;
            d -= (bcmax / zz) * bcmin;
            let tau = c.hypot(zz);
            cs = zz / tau;
            sn = c / tau;
            b -= c;
            c = 0.0;
        } else {
            // Complex (or nearly equal real) eigenvalues: equalize the diagonal.
            let mut sigma = b + c;
            let mut delta = diff;
            for _ in 0..=20 {
                let s = delta.abs().max(sigma.abs());
                if s >= safmx2 {
                    sigma *= safmn2;
                    delta *= safmn2;
                } else if s <= safmn2 && s > 0.0 {
                    sigma *= safmx2;
                    delta *= safmx2;
                } else {
                    break;
                }
            }
            let p = 0.5 * delta;
            let tau = sigma.hypot(delta);
            cs = (0.5 * (1.0 + sigma.abs() / tau)).sqrt();
            sn = -(p / (tau * cs)) * sign(1.0, sigma);
            // [aa bb; cc dd] = [a b; c d] G, then Gᵀ [aa bb; cc dd].
            let (aa, bb) = (a * cs + b * sn, -a * sn + b * cs);
            let (cc, dd) = (c * cs + d * sn, -c * sn + d * cs);
            b = bb * cs + dd * sn;
            c = -aa * sn + cc * cs;
            let mid = 0.5 * ((aa * cs + cc * sn) + (-bb * sn + dd * cs));
            a = mid;
            d = mid;
            if c != 0.0 {
                if b == 0.0 {
                    // Lower triangular after all: swap coordinates.
                    b = -c;
                    c = 0.0;
                    let t = cs;
                    cs = -sn;
                    sn = t;
                } else if sign(1.0, b) == sign(1.0, c) {
                    // Real eigenvalues mid ± √(bc): triangularize.
                    let (sab, sac) = (b.abs().sqrt(), c.abs().sqrt());
                    let p = sign(sab * sac, c);
                    let tau = 1.0 / (b + c).abs().sqrt();
                    a = mid + p;
                    d = mid - p;
                    b -= c;
                    c = 0.0;
                    let (cs1, sn1) = (sab * tau, sac * tau);
                    let t = cs * cs1 - sn * sn1;
                    sn = cs * sn1 + sn * cs1;
                    cs = t;
                }
            }
        }
    }
    Standard2x2 {
        abcd: [a, b, c, d],
        cs,
        sn,
    }
}

/// Real Schur decomposition `M = Q T Qᵀ` of a square `m`: Hessenberg reduction, then
/// [`hessenberg_qr`]. `T` is upper quasi-triangular with exact zeros below its first
/// subdiagonal, every 2×2 diagonal block in the standard form of [`standardize_2x2`]
/// with complex eigenvalues (`T[k][k] = T[k+1][k+1]`, `T[k][k+1] T[k+1][k] < 0`), and a
/// zero subdiagonal entry between any two blocks. `None` if the iteration exceeds its
/// budget (or `m` is not square).
pub(crate) fn real_schur(m: &DMatrix<f64>) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let n = m.nrows();
    if m.ncols() != n {
        return None;
    }
    let (mut q, mut h) = if n > 2 {
        nalgebra::linalg::Hessenberg::new(m.clone()).unpack()
    } else {
        (DMatrix::identity(n, n), m.clone())
    };
    for j in 0..n {
        for i in (j + 2)..n {
            h[(i, j)] = 0.0;
        }
    }
    hessenberg_qr(&mut h, &mut q).then_some((q, h))
}

/// Applies the rotation `[cs sn; −sn cs]` to rows `r`, `r+1` of `h` over the columns
/// `cols` (`x ← cs x + sn y`, `y ← cs y − sn x`).
fn rotate_rows(h: &mut DMatrix<f64>, r: usize, cols: std::ops::Range<usize>, cs: f64, sn: f64) {
    for j in cols {
        let (x, y) = (h[(r, j)], h[(r + 1, j)]);
        h[(r, j)] = cs * x + sn * y;
        h[(r + 1, j)] = cs * y - sn * x;
    }
}

/// Applies the same rotation to columns `c`, `c+1` over the rows `rows`.
fn rotate_cols(h: &mut DMatrix<f64>, c: usize, rows: std::ops::Range<usize>, cs: f64, sn: f64) {
    for i in rows {
        let (x, y) = (h[(i, c)], h[(i, c + 1)]);
        h[(i, c)] = cs * x + sn * y;
        h[(i, c + 1)] = cs * y - sn * x;
    }
}

/// Applies `P = I − τ v vᵀ`, `v = (1, v₂, v₃)` (or `(1, v₂)` when `v3` is `None`), to
/// rows `k..` of `h` from the left over columns `cols`.
fn reflect_rows(
    h: &mut DMatrix<f64>,
    k: usize,
    cols: std::ops::Range<usize>,
    tau: f64,
    v2: f64,
    v3: Option<f64>,
) {
    let (t2, t3) = (tau * v2, tau * v3.unwrap_or(0.0));
    for j in cols {
        match v3 {
            Some(v3) => {
                let s = h[(k, j)] + v2 * h[(k + 1, j)] + v3 * h[(k + 2, j)];
                h[(k, j)] -= s * tau;
                h[(k + 1, j)] -= s * t2;
                h[(k + 2, j)] -= s * t3;
            }
            None => {
                let s = h[(k, j)] + v2 * h[(k + 1, j)];
                h[(k, j)] -= s * tau;
                h[(k + 1, j)] -= s * t2;
            }
        }
    }
}

/// Applies the reflector of [`reflect_rows`] to columns `k..` of `h` from the right over
/// the rows `rows`.
fn reflect_cols(
    h: &mut DMatrix<f64>,
    k: usize,
    rows: std::ops::Range<usize>,
    tau: f64,
    v2: f64,
    v3: Option<f64>,
) {
    let (t2, t3) = (tau * v2, tau * v3.unwrap_or(0.0));
    for i in rows {
        match v3 {
            Some(v3) => {
                let s = h[(i, k)] + v2 * h[(i, k + 1)] + v3 * h[(i, k + 2)];
                h[(i, k)] -= s * tau;
                h[(i, k + 1)] -= s * t2;
                h[(i, k + 2)] -= s * t3;
            }
            None => {
                let s = h[(i, k)] + v2 * h[(i, k + 1)];
                h[(i, k)] -= s * tau;
                h[(i, k + 1)] -= s * t2;
            }
        }
    }
}

/// Index `l` of the top of the active window ending at `i` (searched down to `lo`): the
/// largest `k` in `lo+1..=i` whose subdiagonal entry `h(k,k−1)` is negligible by the
/// Ahues–Tisseur test (module documentation), or `lo` if there is none.
fn find_deflation(h: &DMatrix<f64>, lo: usize, i: usize, smlnum: f64) -> usize {
    let ulp = f64::EPSILON;
    let n = h.ncols();
    let mut k = i;
    while k > lo {
        let sub = h[(k, k - 1)].abs();
        if sub <= smlnum {
            return k;
        }
        let mut tst = h[(k - 1, k - 1)].abs() + h[(k, k)].abs();
        if tst == 0.0 {
            if k >= 2 {
                tst += h[(k - 1, k - 2)].abs();
            }
            if k + 1 < n {
                tst += h[(k + 1, k)].abs();
            }
        }
        if sub <= ulp * tst {
            let sup = h[(k - 1, k)].abs();
            let (ab, ba) = (sub.max(sup), sub.min(sup));
            let gap = (h[(k - 1, k - 1)] - h[(k, k)]).abs();
            let hkk = h[(k, k)].abs();
            let (aa, bb) = (hkk.max(gap), hkk.min(gap));
            let s = aa + ab;
            if ba * (ab / s) <= smlnum.max(ulp * (bb * (aa / s))) {
                return k;
            }
        }
        k -= 1;
    }
    lo
}

/// The two shifts `(σ₁, σ₂)` as `(re₁, im₁, re₂, im₂)`: eigenvalues of the 2×2 matrix
/// `[h11 h12; h21 h22]`, computed after scaling by its 1-norm; a complex pair is returned
/// as such, of two real eigenvalues the one closer to `h22` twice.
fn shifts(h11: f64, h12: f64, h21: f64, h22: f64) -> Shifts {
    let s = h11.abs() + h12.abs() + h21.abs() + h22.abs();
    if s == 0.0 {
        return (0.0, 0.0, 0.0, 0.0);
    }
    let (h11, h12, h21, h22) = (h11 / s, h12 / s, h21 / s, h22 / s);
    let tr = 0.5 * (h11 + h22);
    let det = (h11 - tr) * (h22 - tr) - h12 * h21;
    let rtdisc = det.abs().sqrt();
    if det >= 0.0 {
        (tr * s, rtdisc * s, tr * s, -rtdisc * s)
    } else {
        let (r1, r2) = (tr + rtdisc, tr - rtdisc);
        let r = if (r1 - h22).abs() <= (r2 - h22).abs() {
            r1
        } else {
            r2
        };
        (r * s, 0.0, r * s, 0.0)
    }
}

/// Two shifts `(re₁, im₁, re₂, im₂)` of a double-shift sweep (a complex pair, or two reals).
type Shifts = (f64, f64, f64, f64);

/// Smallest active window (rows `l..=i`) on which [`hessenberg_qr`] tries aggressive early
/// deflation before each double-shift sweep; smaller windows are cheap enough as they are.
const AED_MIN_WINDOW: usize = 60;
/// Most double-shift sweeps with the shifts of one early deflation.
const MAX_AED_SWEEPS: usize = 16;
/// Deflation window of an active window of `m` rows: a sixth of it, between 16 and 48 rows
/// (window and sweep counts chosen by timing random and Hamiltonian matrices of order
/// 96–320; LAPACK's `iparmq` recommends windows of this order for matrices of a few
/// hundred).
fn aed_window(m: usize) -> usize {
    (m / 6).clamp(16, 48)
}

/// Aggressive early deflation (Braman, Byers & Mathias 2002, part II; LAPACK `dlaqr2`) on
/// the trailing `nw` rows of the active window `l..=i` of the Hessenberg `h`.
///
/// With `kw = i + 1 − nw` and the window `W = H[kw..=i, kw..=i]` in real Schur form
/// `W = V T Vᵀ` (by [`hessenberg_qr`] itself, without this step), the similarity
/// `diag(I, V, I)` turns the single entry `s = h(kw, kw−1)` into the spike `s Vᵀ e₁`
/// along column `kw − 1`. Blocks of `T` are taken from the bottom: one whose spike
/// entries are at most `ulp · |λ|` (`ulp · (|t_kk| + √|t_k,k−1| √|t_k−1,k|)` for a 2×2
/// block, LAPACK's test) has converged — setting them to zero is a perturbation of the
/// size of rounding, and its eigenvalues are those of `H` to that accuracy; one that has
/// not is moved to the top of `T` by block swaps ([`crate::linalg::RealSchur`]), and the
/// test goes on with the next block. The spike of the `ns` undeflated rows is reflected
/// onto `e₁` (a Householder reflector), `T[..ns, ..ns]` is returned to Hessenberg form (the
/// reflections fix `e₁`, so the spike stays `β e₁`), and the whole transformation is
/// applied to `H` — the window, the rows to its right, the columns above it — and
/// accumulated into `z`. The `nw − ns` deflated eigenvalues then sit at the bottom with
/// exact zeros on their subdiagonal, where the caller's deflation test finds them.
///
/// Returns the number of deflated rows with the undeflated eigenvalues as double shifts
/// (a complex pair as one, two consecutive real ones as another, from the bottom of the
/// undeflated group up), or `None` (and `h`, `z` unchanged) if the window's QR iteration
/// or a swap fails. With nothing deflated, `h` and `z` are left as they were.
fn aggressive_early_deflation(
    h: &mut DMatrix<f64>,
    z: &mut DMatrix<f64>,
    l: usize,
    i: usize,
    nw: usize,
    smlnum: f64,
) -> Option<(usize, Vec<Shifts>)> {
    let n = h.ncols();
    let ulp = f64::EPSILON;
    let kw = i + 1 - nw;
    debug_assert!(kw >= l);
    let s = if kw > l { h[(kw, kw - 1)] } else { 0.0 };
    let mut t = h.view((kw, kw), (nw, nw)).into_owned();
    for c in 0..nw {
        for r in (c + 2)..nw {
            t[(r, c)] = 0.0;
        }
    }
    let mut v = DMatrix::<f64>::identity(nw, nw);
    if !hessenberg_qr(&mut t, &mut v) {
        return None;
    }
    let mut blocks = Vec::with_capacity(nw);
    let mut k = 0;
    while k < nw {
        let size = if k + 1 < nw && t[(k + 1, k)] != 0.0 {
            2
        } else {
            1
        };
        blocks.push(size);
        k += size;
    }
    let mut w = crate::linalg::RealSchur { q: v, t, blocks };
    let tnorm = w.t.norm();
    let nb = w.blocks.len();
    let (mut top, mut bottom) = (0usize, 0usize);
    while top + bottom < nb {
        let idx = nb - 1 - bottom;
        let start: usize = w.blocks[..idx].iter().sum();
        let size = w.blocks[idx];
        let spike = (0..size)
            .map(|j| (s * w.q[(0, start + j)]).abs())
            .fold(0.0f64, f64::max);
        let mut size_of_lambda = w.t[(start + size - 1, start + size - 1)].abs();
        if size == 2 {
            size_of_lambda +=
                w.t[(start + 1, start)].abs().sqrt() * w.t[(start, start + 1)].abs().sqrt();
        }
        if size_of_lambda == 0.0 {
            size_of_lambda = s.abs();
        }
        if spike <= smlnum.max(ulp * size_of_lambda) {
            bottom += 1;
            continue;
        }
        let mut cur = idx;
        while cur > top {
            let pos: usize = w.blocks[..cur - 1].iter().sum();
            let (p, q) = (w.blocks[cur - 1], w.blocks[cur]);
            w.swap(pos, p, q, tnorm).ok()?;
            w.blocks.swap(cur - 1, cur);
            cur -= 1;
        }
        top += 1;
    }
    let ns: usize = w.blocks[..top].iter().sum();
    let deflated = nw - ns;
    let mut window_shifts = Vec::with_capacity(top);
    let mut pending: Option<f64> = None;
    let mut end = ns;
    for &size in w.blocks[..top].iter().rev() {
        let k = end - size;
        end = k;
        if size == 2 {
            let (a, b, c, d) = (
                w.t[(k, k)],
                w.t[(k, k + 1)],
                w.t[(k + 1, k)],
                w.t[(k + 1, k + 1)],
            );
            let pair = shifts(a, b, c, d);
            if pair.1 != 0.0 {
                window_shifts.push(pair);
                continue;
            }
        }
        let r = w.t[(k, k)];
        match pending.take() {
            Some(p) => window_shifts.push((p, 0.0, r, 0.0)),
            None => pending = Some(r),
        }
    }
    if let Some(p) = pending {
        window_shifts.push((p, 0.0, p, 0.0));
    }
    if deflated == 0 {
        return Some((0, window_shifts));
    }
    let crate::linalg::RealSchur {
        q: mut v, mut t, ..
    } = w;
    let mut sub = 0.0;
    if ns > 0 && s != 0.0 {
        let mut sp: Vec<f64> = (0..ns).map(|j| s * v[(0, j)]).collect();
        let (beta, tau) = reflector(sp[0], &mut sp[1..]);
        sub = beta;
        if ns > 1 && tau != 0.0 {
            // P = I − τ u uᵀ, u = (1, sp[1..]): T ← P T P on the leading ns rows/columns
            // (rows below ns vanish in those columns), V ← V P.
            let u: Vec<f64> = std::iter::once(1.0)
                .chain(sp[1..].iter().copied())
                .collect();
            for c in 0..nw {
                let d: f64 = (0..ns).map(|r| u[r] * t[(r, c)]).sum();
                for r in 0..ns {
                    t[(r, c)] -= tau * d * u[r];
                }
            }
            for r in 0..ns {
                let d: f64 = (0..ns).map(|c| t[(r, c)] * u[c]).sum();
                for c in 0..ns {
                    t[(r, c)] -= tau * d * u[c];
                }
            }
            for r in 0..nw {
                let d: f64 = (0..ns).map(|c| v[(r, c)] * u[c]).sum();
                for c in 0..ns {
                    v[(r, c)] -= tau * d * u[c];
                }
            }
            if ns > 2 {
                let (qh, hs) =
                    nalgebra::linalg::Hessenberg::new(t.view((0, 0), (ns, ns)).into_owned())
                        .unpack();
                t.view_mut((0, 0), (ns, ns)).copy_from(&hs);
                let right = qh.transpose() * t.view((0, ns), (ns, nw - ns));
                t.view_mut((0, ns), (ns, nw - ns)).copy_from(&right);
                let vl = v.columns(0, ns) * &qh;
                v.columns_mut(0, ns).copy_from(&vl);
            }
        }
    } else if ns > 0 {
        sub = s;
    }
    for c in 0..nw {
        for r in (c + 2)..nw {
            t[(r, c)] = 0.0;
        }
    }
    h.view_mut((kw, kw), (nw, nw)).copy_from(&t);
    if kw > l {
        h[(kw, kw - 1)] = sub;
    }
    if i + 1 < n {
        let right = v.transpose() * h.view((kw, i + 1), (nw, n - i - 1));
        h.view_mut((kw, i + 1), (nw, n - i - 1)).copy_from(&right);
    }
    if kw > 0 {
        let above = h.view((0, kw), (kw, nw)) * &v;
        h.view_mut((0, kw), (kw, nw)).copy_from(&above);
    }
    let zc = z.columns(kw, nw) * &v;
    z.columns_mut(kw, nw).copy_from(&zc);
    Some((deflated, window_shifts))
}

/// One implicit double-shift QR sweep on the active window `l..=i` (`i ≥ l + 2`) with the
/// shifts `σ₁ = r₁ + i i₁`, `σ₂ = r₂ + i i₂` (a complex pair or two reals): the bulge of
/// the first column of `(H − σ₁I)(H − σ₂I)` is introduced and chased down to `i` by 3×3
/// reflectors, applied to all of `h` and accumulated into `z`.
fn double_shift_sweep(
    h: &mut DMatrix<f64>,
    z: &mut DMatrix<f64>,
    l: usize,
    i: usize,
    (r1, i1, r2, i2): Shifts,
) {
    let ulp = f64::EPSILON;
    let n = h.ncols();
    let nz = z.nrows();
    // First column of (H − σ₁I)(H − σ₂I) at m (scaled), for the largest m ≤ i − 2
    // whose h(m,m−1) the bulge would not disturb beyond rounding (else m = l).
    let mut m = i - 2;
    let mut v = [0.0f64; 3];
    loop {
        let hmm = h[(m, m)];
        let s = (hmm - r2).abs() + i2.abs() + h[(m + 1, m)].abs();
        let h21s = h[(m + 1, m)] / s;
        v[0] = h21s * h[(m, m + 1)] + (hmm - r1) * ((hmm - r2) / s) - i1 * (i2 / s);
        v[1] = h21s * (hmm + h[(m + 1, m + 1)] - r1 - r2);
        v[2] = h21s * h[(m + 2, m + 1)];
        let s = v[0].abs() + v[1].abs() + v[2].abs();
        for x in v.iter_mut() {
            *x /= s;
        }
        if m == l {
            break;
        }
        let h00 = h[(m, m - 1)].abs() * (v[1].abs() + v[2].abs());
        let h01 = v[0].abs() * (h[(m - 1, m - 1)].abs() + hmm.abs() + h[(m + 1, m + 1)].abs());
        if h00 <= ulp * h01 {
            break;
        }
        m -= 1;
    }
    // Chase the bulge from m down to i.
    for k in m..i {
        let nr = 3.min(i - k + 1);
        if k > m {
            for (r, x) in v.iter_mut().enumerate().take(nr) {
                *x = h[(k + r, k - 1)];
            }
        }
        let (beta, tau) = reflector(v[0], &mut v[1..nr]);
        if k > m {
            h[(k, k - 1)] = beta;
            h[(k + 1, k - 1)] = 0.0;
            if k + 2 <= i {
                h[(k + 2, k - 1)] = 0.0;
            }
        } else if m > l {
            // The reflector acting on column m−1 (where only h(m,m−1) is nonzero);
            // equal to −h(m,m−1) in exact arithmetic, but robust to v₂, v₃
            // underflowing.
            h[(k, k - 1)] *= 1.0 - tau;
        }
        let v3 = (nr == 3).then_some(v[2]);
        reflect_rows(h, k, k..n, tau, v[1], v3);
        reflect_cols(h, k, 0..(k + 3).min(i) + 1, tau, v[1], v3);
        reflect_cols(z, k, 0..nz, tau, v[1], v3);
    }
}

/// Francis double-shift QR on the upper Hessenberg `h` (entries below the subdiagonal
/// must be zero), in place: on success `h` holds the quasi-triangular `T = Zᵀ H Z` of
/// [`real_schur`] and `z` is overwritten by `z Z` (pass `Q₀` of `M = Q₀ H Q₀ᵀ` to get
/// `M = (Q₀ Z) T (Q₀ Z)ᵀ`). Returns `false` if some window needs more than
/// `30 · max(10, n)` steps without a deflation; `h` and `z` then hold an orthogonally
/// similar, partly reduced pair (still `M = z h zᵀ` up to rounding).
pub(crate) fn hessenberg_qr(h: &mut DMatrix<f64>, z: &mut DMatrix<f64>) -> bool {
    let n = h.ncols();
    if n < PAD_MIN_DIM || n % 2 == 1 {
        return hessenberg_qr_stored(h, z);
    }
    // Row sweeps step through the columns; with an even leading dimension of 2^k·8 bytes
    // every column maps to the same cache sets (as in `linalg::eig`): iterate on a copy
    // with one more (unused) row. The arithmetic is the same, so is the result.
    let mut padded = DMatrix::<f64>::zeros(n + 1, n);
    padded.view_mut((0, 0), (n, n)).copy_from(h);
    let ok = hessenberg_qr_stored(&mut padded, z);
    h.copy_from(&padded.view((0, 0), (n, n)));
    ok
}

/// From this order on, [`hessenberg_qr`] iterates on a copy with an odd leading dimension.
const PAD_MIN_DIM: usize = 32;

/// [`hessenberg_qr`] on `h` as stored: the matrix is `h[..n, ..n]`, `n = h.ncols()`; rows
/// beyond `n` (padding) are never read or written.
fn hessenberg_qr_stored(h: &mut DMatrix<f64>, z: &mut DMatrix<f64>) -> bool {
    let n = h.ncols();
    if n == 0 {
        return true;
    }
    let ulp = f64::EPSILON;
    let smlnum = f64::MIN_POSITIVE * (n as f64 / ulp);
    let itmax = STEPS_PER_DIM * n.max(10);
    let nz = z.nrows();
    // Steps since a block last split off at the bottom (dlahqr's KDEFL: a split higher
    // up, which only moves l, does not reset it).
    let mut kdefl = 0usize;
    let mut i = n - 1;
    loop {
        let mut l = 0usize;
        let mut converged = false;
        for _ in 0..=itmax {
            l = find_deflation(h, l, i, smlnum);
            if l > 0 {
                h[(l, l - 1)] = 0.0;
            }
            if l + 1 >= i {
                converged = true;
                break;
            }
            // On a large window: aggressive early deflation, and when it deflates nothing,
            // double-shift sweeps with its undeflated eigenvalues as shifts (the shifts of
            // a multishift QR step, chased one pair at a time). Every
            // EXCEPTIONAL_PERIOD-th round takes the standard step below instead, so that
            // its exceptional shifts still break cycles.
            if i - l + 1 >= AED_MIN_WINDOW && (kdefl + 1) % EXCEPTIONAL_PERIOD != 0 {
                let nw = aed_window(i - l + 1);
                if let Some((deflated, shifts)) = aggressive_early_deflation(h, z, l, i, nw, smlnum)
                {
                    if deflated > 0 {
                        continue;
                    }
                    if !shifts.is_empty() {
                        for &pair in shifts.iter().take(MAX_AED_SWEEPS) {
                            double_shift_sweep(h, z, l, i, pair);
                        }
                        kdefl += 1;
                        continue;
                    }
                }
            }
            kdefl += 1;
            let (h11, h12, h21, h22) = if kdefl % (2 * EXCEPTIONAL_PERIOD) == 0 {
                let s = h[(l + 1, l)].abs() + h[(l + 2, l + 1)].abs();
                let w = EXCEPTIONAL_DIAG * s + h[(l, l)];
                (w, EXCEPTIONAL_OFFDIAG * s, s, w)
            } else if kdefl % EXCEPTIONAL_PERIOD == 0 {
                let s = h[(i, i - 1)].abs() + h[(i - 1, i - 2)].abs();
                let w = EXCEPTIONAL_DIAG * s + h[(i, i)];
                (w, EXCEPTIONAL_OFFDIAG * s, s, w)
            } else {
                (h[(i - 1, i - 1)], h[(i - 1, i)], h[(i, i - 1)], h[(i, i)])
            };
            double_shift_sweep(h, z, l, i, shifts(h11, h12, h21, h22));
        }
        if !converged {
            return false;
        }
        if l + 1 == i {
            // A 2×2 block at i−1, i: standardize it.
            let s = standardize_2x2(h[(i - 1, i - 1)], h[(i - 1, i)], h[(i, i - 1)], h[(i, i)]);
            let [a, b, c, d] = s.abcd;
            h[(i - 1, i - 1)] = a;
            h[(i - 1, i)] = b;
            h[(i, i - 1)] = c;
            h[(i, i)] = d;
            if i + 1 < n {
                rotate_rows(h, i - 1, (i + 1)..n, s.cs, s.sn);
            }
            rotate_cols(h, i - 1, 0..(i - 1), s.cs, s.sn);
            rotate_cols(z, i - 1, 0..nz, s.cs, s.sn);
        }
        kdefl = 0;
        if l == 0 {
            return true;
        }
        i = l - 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use num_complex::Complex64;

    /// A random orthogonal matrix (Q of the QR factorization of a Gaussian matrix).
    fn orthogonal(rng: &mut SplitMix64, n: usize) -> DMatrix<f64> {
        crate::testkit::normal_matrix(rng, n, n).qr().q()
    }

    /// Residual and orthogonality in units of `n ε`, after checking the structure of `t`:
    /// exact zeros below the subdiagonal, no two consecutive nonzero subdiagonal entries,
    /// every 2×2 block standardized with complex eigenvalues.
    fn check(m: &DMatrix<f64>, q: &DMatrix<f64>, t: &DMatrix<f64>) -> (f64, f64) {
        let n = m.nrows();
        for j in 0..n {
            for i in (j + 2)..n {
                assert_eq!(t[(i, j)], 0.0, "T[{i}][{j}] below the subdiagonal");
            }
        }
        for k in 0..n.saturating_sub(1) {
            if t[(k + 1, k)] != 0.0 {
                assert!(
                    k + 2 >= n || t[(k + 2, k + 1)] == 0.0,
                    "consecutive subdiagonals at {k}"
                );
                assert!(
                    k == 0 || t[(k, k - 1)] == 0.0,
                    "consecutive subdiagonals at {k}"
                );
                assert_eq!(
                    t[(k, k)],
                    t[(k + 1, k + 1)],
                    "2×2 block at {k} not standardized"
                );
                assert!(
                    t[(k, k + 1)] * t[(k + 1, k)] < 0.0,
                    "2×2 block at {k} has real eigenvalues"
                );
            }
        }
        let unit = n.max(1) as f64 * f64::EPSILON;
        let res = (q * t * q.transpose() - m).norm() / (m.norm().max(f64::MIN_POSITIVE) * unit);
        let orth = (q.transpose() * q - DMatrix::identity(n, n)).norm() / unit;
        (res, orth)
    }

    /// Eigenvalues of the quasi-triangular `t` (1×1 and standardized 2×2 blocks).
    fn eigs_of(t: &DMatrix<f64>) -> Vec<Complex64> {
        let n = t.nrows();
        let mut out = Vec::with_capacity(n);
        let mut k = 0;
        while k < n {
            if k + 1 < n && t[(k + 1, k)] != 0.0 {
                let im = t[(k, k + 1)].abs().sqrt() * t[(k + 1, k)].abs().sqrt();
                out.push(Complex64::new(t[(k, k)], im));
                out.push(Complex64::new(t[(k, k)], -im));
                k += 2;
            } else {
                out.push(Complex64::new(t[(k, k)], 0.0));
                k += 1;
            }
        }
        out
    }

    /// Largest distance from an eigenvalue in `want` to its partner in `got` (one-to-one,
    /// greedy nearest).
    /// Matrices large enough for the aggressive early deflation ([`AED_MIN_WINDOW`]):
    /// random ones and the Hamiltonians of random stable systems (eigenvalues in `±λ`
    /// pairs, as in the Riccati solves), checked for residual, orthogonality, structure
    /// and spectrum.
    #[test]
    fn large_matrices_with_early_deflation() {
        for (seed, &n) in [64usize, 150, 256].iter().enumerate() {
            let mut rng = SplitMix64::new(7000 + seed as u64);
            let random = crate::testkit::normal_matrix(&mut rng, n, n);
            let half = n / 2;
            let a = crate::testkit::normal_matrix(&mut rng, half, half) * 0.3
                - DMatrix::identity(half, half) * 2.0;
            let b = crate::testkit::normal_matrix(&mut rng, half, 3);
            let c = crate::testkit::normal_matrix(&mut rng, 2, half);
            let mut ham = DMatrix::<f64>::zeros(2 * half, 2 * half);
            ham.view_mut((0, 0), (half, half)).copy_from(&a);
            ham.view_mut((0, half), (half, half))
                .copy_from(&(&b * b.transpose()));
            ham.view_mut((half, 0), (half, half))
                .copy_from(&(-(c.transpose() * &c)));
            ham.view_mut((half, half), (half, half))
                .copy_from(&(-a.transpose()));
            for m in [random, ham] {
                let (q, t) = real_schur(&m).expect("converges");
                let (res, orth) = check(&m, &q, &t);
                assert!(
                    res <= 10.0 && orth <= 10.0,
                    "n={}: residual {res}, orthogonality {orth}",
                    m.nrows()
                );
                let reference: Vec<Complex64> = m.complex_eigenvalues().iter().copied().collect();
                let err = spectrum_error(&eigs_of(&t), &reference);
                assert!(
                    err <= 1e-10 * m.norm(),
                    "n={}: spectrum off by {err:e}",
                    m.nrows()
                );
            }
        }
    }

    fn spectrum_error(got: &[Complex64], want: &[Complex64]) -> f64 {
        assert_eq!(got.len(), want.len());
        let mut used = vec![false; got.len()];
        let mut worst = 0.0f64;
        for w in want {
            let (mut best, mut bi) = (f64::INFINITY, 0);
            for (i, g) in got.iter().enumerate() {
                if !used[i] && (g - w).norm() < best {
                    best = (g - w).norm();
                    bi = i;
                }
            }
            used[bi] = true;
            worst = worst.max(best);
        }
        worst
    }

    #[test]
    fn random_matrices_residual_orthogonality_structure() {
        for (seed, &n) in [1usize, 2, 3, 4, 5, 8, 17, 40, 90].iter().enumerate() {
            for rep in 0..3u64 {
                let mut rng = SplitMix64::new(1000 + 10 * seed as u64 + rep);
                let m = crate::testkit::normal_matrix(&mut rng, n, n);
                let (q, t) = real_schur(&m).expect("converges");
                let (res, orth) = check(&m, &q, &t);
                assert!(
                    res <= 10.0 && orth <= 10.0,
                    "n={n}: residual {res}, orthogonality {orth}"
                );
                // Σλ = trace M.
                let sum: Complex64 = eigs_of(&t).iter().sum();
                assert!((sum.re - m.trace()).abs() <= 1e-12 * n as f64 * m.norm());
                let reference: Vec<Complex64> = m.complex_eigenvalues().iter().copied().collect();
                let err = spectrum_error(&eigs_of(&t), &reference);
                assert!(err <= 1e-10 * m.norm(), "n={n}: spectrum off by {err:e}");
            }
        }
    }

    /// Block-diagonal rotations `[σ ω; −ω σ]` with eigenvalues `σ ± iω` behind a random
    /// orthogonal similarity, and their spectrum.
    fn clustered(seed: u64) -> (DMatrix<f64>, Vec<Complex64>) {
        // Two pairs 10⁻⁵ apart at 70 rad/s (a notch weight's pole pair next to a lightly
        // damped mode), a second close cluster, and a few well separated poles.
        let pairs = [
            (-0.1, 70.0),
            (-0.1, 70.0 + 1e-5),
            (-0.1, 70.0 + 2e-5),
            (-0.05, 9.0),
            (-0.05, 9.0 + 1e-6),
            (-3.0, 1.0),
        ];
        let reals = [-1.0, -250.0, -1e-3];
        let n = 2 * pairs.len() + reals.len();
        let mut b = DMatrix::zeros(n, n);
        let mut want = Vec::new();
        for (k, &(s, w)) in pairs.iter().enumerate() {
            let i = 2 * k;
            b[(i, i)] = s;
            b[(i + 1, i + 1)] = s;
            b[(i, i + 1)] = w;
            b[(i + 1, i)] = -w;
            want.push(Complex64::new(s, w));
            want.push(Complex64::new(s, -w));
        }
        for (k, &r) in reals.iter().enumerate() {
            b[(2 * pairs.len() + k, 2 * pairs.len() + k)] = r;
            want.push(Complex64::new(r, 0.0));
        }
        let u = orthogonal(&mut SplitMix64::new(seed), n);
        (&u * b * u.transpose(), want)
    }

    #[test]
    fn clusters_of_close_complex_pairs() {
        for seed in [3u64, 4, 5] {
            let (m, want) = clustered(seed);
            let n = m.nrows();
            let (q, t) = real_schur(&m).expect("converges");
            let (res, orth) = check(&m, &q, &t);
            assert!(res <= 10.0 && orth <= 10.0, "seed {seed}: {res} {orth}");
            // A normal matrix: every eigenvalue has condition number 1, so even the pairs
            // 10⁻⁶ apart are resolved to about ε‖M‖.
            let err = spectrum_error(&eigs_of(&t), &want);
            assert!(
                err <= 1e-11 * m.norm(),
                "seed {seed}: spectrum off by {err:e}"
            );
            // Badly scaled by D = diag(10^(−6 … 6)): D⁻¹ M D. Backward stability is
            // relative to ‖D⁻¹ M D‖ (≈ 10¹⁴); balancing first recovers the spectrum.
            let d = |i: usize| 10f64.powf(-6.0 + 12.0 * i as f64 / (n - 1) as f64);
            let ms = DMatrix::from_fn(n, n, |i, j| m[(i, j)] * d(j) / d(i));
            assert!(ms.norm() > 1e12);
            let (q, t) = real_schur(&ms).expect("converges");
            let (res, orth) = check(&ms, &q, &t);
            assert!(
                res <= 10.0 && orth <= 10.0,
                "seed {seed} scaled: {res} {orth}"
            );
            let mut b = ms.clone();
            crate::linalg::balance(&mut b);
            let (q, t) = real_schur(&b).expect("converges");
            let (res, orth) = check(&b, &q, &t);
            assert!(
                res <= 10.0 && orth <= 10.0,
                "seed {seed} balanced: {res} {orth}"
            );
            let err = spectrum_error(&eigs_of(&t), &want);
            assert!(err <= 1e-8, "seed {seed} balanced: spectrum off by {err:e}");
        }
    }

    #[test]
    fn companion_matrix_roots() {
        let roots = [
            Complex64::new(-1.0, 0.0),
            Complex64::new(-2.0, 0.0),
            Complex64::new(3.0, 0.0),
            Complex64::new(-0.5, 2.0),
            Complex64::new(-0.5, -2.0),
            Complex64::new(1.0, 0.5),
            Complex64::new(1.0, -0.5),
            Complex64::new(0.0, 1.5),
            Complex64::new(0.0, -1.5),
            Complex64::new(-4.0, 0.0),
        ];
        // p(s) = Π (s − r) = sⁿ + c₁ sⁿ⁻¹ + … + cₙ (real coefficients).
        let mut c = vec![Complex64::new(1.0, 0.0)];
        for r in &roots {
            let mut next = vec![Complex64::new(0.0, 0.0); c.len() + 1];
            for (k, ck) in c.iter().enumerate() {
                next[k] += ck;
                next[k + 1] -= ck * r;
            }
            c = next;
        }
        let n = roots.len();
        let m = DMatrix::from_fn(n, n, |i, j| {
            if i == 0 {
                -c[j + 1].re
            } else if i == j + 1 {
                1.0
            } else {
                0.0
            }
        });
        let (q, t) = real_schur(&m).expect("converges");
        let (res, orth) = check(&m, &q, &t);
        assert!(res <= 10.0 && orth <= 10.0, "{res} {orth}");
        let err = spectrum_error(&eigs_of(&t), &roots);
        assert!(err <= 1e-9, "roots off by {err:e}");
    }

    #[test]
    fn converges_where_nalgebra_cycles() {
        // Cyclic shifts: nalgebra's Francis iteration (no exceptional shifts) does not
        // converge within the budget francis_with_restarts gives it for n = 6 and 8.
        let mut nalgebra_failed = 0;
        for n in 3..=12usize {
            let m = DMatrix::from_fn(n, n, |i, j| if i == (j + 1) % n { 1.0 } else { 0.0 });
            let budget = 60 * n.max(10);
            if nalgebra::linalg::Schur::try_new(m.clone(), 4.0 * f64::EPSILON, budget).is_none() {
                nalgebra_failed += 1;
            }
            let (q, t) = real_schur(&m).expect("converges");
            let (res, orth) = check(&m, &q, &t);
            assert!(res <= 10.0 && orth <= 10.0, "n={n}: {res} {orth}");
            let roots: Vec<Complex64> = (0..n)
                .map(|k| Complex64::from_polar(1.0, std::f64::consts::TAU * k as f64 / n as f64))
                .collect();
            let err = spectrum_error(&eigs_of(&t), &roots);
            assert!(err <= 1e-12, "n={n}: roots of unity off by {err:e}");
        }
        assert!(
            nalgebra_failed >= 2,
            "nalgebra failed on {nalgebra_failed} cyclic shifts"
        );
        // Already triangular, zero, and 1×1 / 2×2 inputs.
        for m in [
            DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 3.0, 0.0, 4.0, 5.0, 0.0, 0.0, 6.0]),
            DMatrix::zeros(5, 5),
            DMatrix::from_element(1, 1, -2.5),
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -4.0, 0.0]),
            DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, -4.0]),
        ] {
            let (q, t) = real_schur(&m).expect("converges");
            let (res, orth) = check(&m, &q, &t);
            assert!(res <= 10.0 && orth <= 10.0, "{m}: {res} {orth}");
        }
        assert!(real_schur(&DMatrix::zeros(0, 0)).is_some());
    }

    #[test]
    fn notched_closed_loop_from_the_ride_design() {
        let m = crate::testkit::notched_closed_loop_n34();
        assert_eq!(m.nrows(), 34);
        let mut b = m.clone();
        crate::linalg::balance(&mut b);
        for x in [&m, &b] {
            let (q, t) = real_schur(x).expect("converges");
            let (res, orth) = check(x, &q, &t);
            assert!(res <= 10.0 && orth <= 10.0, "{res} {orth}");
        }
        // Same spectrum as nalgebra's Schur form of the balanced matrix (which converges
        // here), to the accuracy the eigenvalues have: four poles at −2000 of the weights
        // form two nearly defective pairs (split by ±3·10⁻⁵, condition numbers ≈ 10⁸, so
        // κ ε ‖M‖ ≈ 10⁻⁴); every other eigenvalue has κ ≤ 4·10⁶ (SciPy's `eig`).
        let (_, t) = real_schur(&b).unwrap();
        let ours = eigs_of(&t);
        let reference: Vec<Complex64> = b.complex_eigenvalues().iter().copied().collect();
        let scale = reference.iter().map(|l| l.norm()).fold(0.0, f64::max);
        for l in &reference {
            let tol = if (l + 2000.0).norm() < 1e-2 {
                1e-3
            } else {
                1e-9 * scale
            };
            let d = ours
                .iter()
                .map(|g| (g - l).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(d <= tol, "{l}: off by {d:e}");
        }
        let sum: Complex64 = ours.iter().sum();
        assert!((sum.re - m.trace()).abs() <= 1e-10 * m.norm() * 34.0);
        assert!(sum.im.abs() <= 1e-10 * m.norm());
    }

    #[test]
    fn standardized_2x2_blocks() {
        let cases = [
            [1.0, 2.0, 3.0, -4.0],           // real, distinct
            [0.0, 1.0, -1.0, 0.0],           // ±i, already standard
            [1.0, -5.0, 2.0, 3.0],           // complex, unequal diagonal
            [2.0, 0.0, 7.0, -1.0],           // lower triangular
            [2.0, 3.0, 0.0, 2.0],            // upper triangular, double eigenvalue
            [1.0, 1e-9, 1e-9, 1.0],          // nearly equal real eigenvalues
            [1.0, 1e-9, -1e-9, 1.0 + 1e-12], // nearly equal, complex
            [-0.1, 70.0, -70.0 - 1e-5, -0.1 + 1e-7],
            [1e300, 1e299, -1e301, 2e300], // large entries
        ];
        for [a, b, c, d] in cases {
            let s = standardize_2x2(a, b, c, d);
            let [a2, b2, c2, d2] = s.abcd;
            assert!((s.cs.hypot(s.sn) - 1.0).abs() <= 4.0 * f64::EPSILON);
            if c2 != 0.0 {
                assert_eq!(a2, d2, "{:?}", s);
                assert!(b2 * c2 < 0.0, "{:?}", s);
            }
            // G S Gᵀ = M with G = [cs −sn; sn cs].
            let g = nalgebra::Matrix2::new(s.cs, -s.sn, s.sn, s.cs);
            let back = g * nalgebra::Matrix2::new(a2, b2, c2, d2) * g.transpose();
            let m = nalgebra::Matrix2::new(a, b, c, d);
            assert!(
                (back - m).norm() <= 8.0 * f64::EPSILON * m.norm(),
                "{m}: {back}"
            );
            // Same eigenvalues (trace and determinant).
            assert!((a2 + d2 - (a + d)).abs() <= 8.0 * f64::EPSILON * m.norm());
        }
        // Real eigenvalues end up triangular, complex ones stay a block.
        assert_eq!(standardize_2x2(1.0, 2.0, 3.0, -4.0).abcd[2], 0.0);
        assert_ne!(standardize_2x2(1.0, -5.0, 2.0, 3.0).abcd[2], 0.0);
        assert_eq!(
            standardize_2x2(2.0, 0.0, 7.0, -1.0).abcd,
            [-1.0, -7.0, 0.0, 2.0]
        );
    }
}
