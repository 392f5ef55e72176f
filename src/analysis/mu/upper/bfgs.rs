//! Quasi-Newton minimisation (BFGS) with a weak Wolfe line search, generic over the
//! objective.
//!
//! For a smooth `f` with gradient `g`, each step searches along `d = −H g` with the
//! inverse-Hessian estimate `H` (reset to `I` when `d` is not a descent direction) for a
//! step `α` satisfying the weak Wolfe conditions
//!
//! ```text
//!   f(x + α d) ≤ f(x) + c1 α gᵀd,      g(x + α d)ᵀ d ≥ c2 gᵀd,
//! ```
//!
//! by doubling until a bracket is found and bisecting it (Lewis & Overton 2013, §4.2).
//! With `s = α d`, `y = g⁺ − g` and `ρ = 1/(yᵀ s)`, the update is
//! `H⁺ = (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ`, applied only when the curvature `yᵀ s` is
//! positive beyond rounding; before the first update `H` is scaled to `(yᵀ s / yᵀ y) I`
//! (Nocedal & Wright 2006, eqs. 6.17 and 6.20). Besides the smooth `f`, each evaluation
//! carries a tracked value (for the μ bound the unsmoothed `λ_max` that `f` approximates
//! from above), and the point with the smallest tracked value is returned.
//!
//! References: J. Nocedal & S. J. Wright, *Numerical Optimization*, 2nd ed., Springer,
//! 2006, ch. 6; A. S. Lewis & M. L. Overton, "Nonsmooth optimization via quasi-Newton
//! methods", Math. Program. 141, 2013.

use nalgebra::DMatrix;

/// Maximum trial steps of one weak Wolfe line search.
const LINE_SEARCH_TRIES: usize = 24;
/// Sufficient-decrease constant `c1` of the Wolfe conditions (the customary small value:
/// almost any decrease is accepted).
const ARMIJO: f64 = 1e-4;
/// Curvature constant `c2` of the weak Wolfe conditions (the customary quasi-Newton value).
const CURVATURE: f64 = 0.9;
/// The line search stops when its bracket is narrower than this relative to the step (a few
/// hundred ulps: the objective cannot resolve smaller steps).
const BRACKET_RTOL: f64 = 1e-14;
/// Smallest curvature `yᵀ s / (‖s‖ ‖y‖)` for which the BFGS update is applied (below it the
/// pair is dominated by rounding and would spoil the positive definiteness of `H`).
const CURVATURE_RTOL: f64 = 1e-12;
/// Floor of `|f|` in the relative decrease test (keeps it defined at `f = 0`).
const F_SCALE_FLOOR: f64 = 1e-300;
/// Successive steps of relative decrease at most `rtol` after which the iteration stops.
const STALL_STEPS: usize = 3;

/// One evaluation of the objective.
pub(crate) struct Eval {
    /// The smooth objective `f`.
    pub(crate) f: f64,
    /// Its gradient.
    pub(crate) g: Vec<f64>,
    /// The tracked value (the best point is the one where it is smallest).
    pub(crate) value: f64,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimises the smooth `f` of `eval` from `x0` by at most `iters` BFGS steps (see the
/// module documentation); `eval(x)` returns `None` where `f` is undefined (such trial
/// steps are shortened). Stops after three successive steps that decrease `f` by at most
/// `rtol·|f|`, or once the tracked value is `≤ 0`. Returns the point with the smallest
/// tracked [`Eval::value`] met, that value (`∞` if `f` is undefined at `x0`) and the number
/// of evaluations.
///
/// No iteration starts after `deadline` (the best point so far is returned).
///
/// # Errors
/// Whatever `eval` returns.
pub(crate) fn bfgs<E>(
    eval: impl FnMut(&[f64]) -> Result<Option<Eval>, E>,
    x0: Vec<f64>,
    iters: usize,
    rtol: f64,
    deadline: Option<std::time::Instant>,
) -> Result<(Vec<f64>, f64, usize), E> {
    bfgs_with(eval, x0, iters, rtol, deadline, LINE_SEARCH_TRIES, None)
}

/// The inverse-Hessian estimate `H` of [`bfgs_with`]: dense, or the last pairs
/// `(s, y, 1/(yᵀs))` with the scale `γ` of `H₀ = γ I`.
enum InverseHessian {
    Dense(DMatrix<f64>),
    Limited {
        pairs: std::collections::VecDeque<(Vec<f64>, Vec<f64>, f64)>,
        gamma: f64,
        memory: usize,
    },
}

impl InverseHessian {
    fn new(n: usize, memory: Option<usize>) -> Self {
        match memory {
            None => Self::Dense(DMatrix::identity(n, n)),
            Some(memory) => Self::Limited {
                pairs: std::collections::VecDeque::with_capacity(memory),
                gamma: 1.0,
                memory,
            },
        }
    }

    fn reset(&mut self, n: usize) {
        match self {
            Self::Dense(h) => *h = DMatrix::identity(n, n),
            Self::Limited { pairs, gamma, .. } => {
                pairs.clear();
                *gamma = 1.0;
            }
        }
    }

    /// `−H g`.
    fn direction(&self, g: &[f64]) -> Vec<f64> {
        match self {
            Self::Dense(h) => {
                let g = nalgebra::DVector::from_column_slice(g);
                (-(h * &g)).iter().copied().collect()
            }
            Self::Limited { pairs, gamma, .. } => {
                let mut q = g.to_vec();
                let mut alphas = Vec::with_capacity(pairs.len());
                for (s, y, rho) in pairs.iter().rev() {
                    let a = rho * dot(s, &q);
                    q.iter_mut().zip(y).for_each(|(qi, yi)| *qi -= a * yi);
                    alphas.push(a);
                }
                q.iter_mut().for_each(|qi| *qi *= gamma);
                for ((s, y, rho), a) in pairs.iter().zip(alphas.iter().rev()) {
                    let b = rho * dot(y, &q);
                    q.iter_mut().zip(s).for_each(|(qi, si)| *qi += (a - b) * si);
                }
                q.iter().map(|v| -v).collect()
            }
        }
    }

    /// The update with the step `s`, the gradient change `y` and `sᵀy > 0`; `first`: the
    /// first update since a reset (the dense `H = I` is then scaled to `sᵀy/yᵀy`).
    fn update(&mut self, s: Vec<f64>, y: Vec<f64>, sy: f64, first: bool) {
        match self {
            Self::Dense(hinv) => {
                if first {
                    *hinv *= sy / dot(&y, &y);
                }
                let n = s.len();
                let yd = nalgebra::DVector::from_column_slice(&y);
                let rho = 1.0 / sy;
                let hy = &*hinv * &yd;
                let yhy = yd.dot(&hy);
                // The rank-two update in place (no n×n temporaries: at the thousand
                // variables of a controller polish they dominated the step's cost).
                let c1 = rho * rho * yhy + rho;
                for j in 0..n {
                    for i in 0..n {
                        let t = (s[i] * s[j]) * c1 - (hy[i] * s[j] + s[i] * hy[j]) * rho;
                        hinv[(i, j)] += t;
                    }
                }
            }
            Self::Limited {
                pairs,
                gamma,
                memory,
            } => {
                *gamma = sy / dot(&y, &y);
                if pairs.len() == *memory {
                    pairs.pop_front();
                }
                pairs.push_back((s, y, 1.0 / sy));
            }
        }
    }
}

/// [`bfgs`] with at most `tries` trial steps per line search (each halves or doubles the
/// step, so `tries` bounds the range of step lengths searched to `2^±tries`: badly scaled
/// objectives, whose steps span many decades, need more than [`LINE_SEARCH_TRIES`]), and
/// with `memory = Some(m)` the limited-memory inverse Hessian of the last `m` pairs
/// (L-BFGS, the two-loop recursion of Nocedal & Wright 2006, Algorithm 7.4, scaled by
/// `sᵀy/yᵀy` of the newest pair, eq. 7.20): `O(n·m)` per step instead of the dense
/// estimate's `O(n²)`, for objectives with thousands of variables.
///
/// # Errors
/// Whatever `eval` returns.
pub(crate) fn bfgs_with<E>(
    mut eval: impl FnMut(&[f64]) -> Result<Option<Eval>, E>,
    x0: Vec<f64>,
    iters: usize,
    rtol: f64,
    deadline: Option<std::time::Instant>,
    tries: usize,
    memory: Option<usize>,
) -> Result<(Vec<f64>, f64, usize), E> {
    let memory = memory.map(|m| m.max(1));
    let n = x0.len();
    let mut evals = 1;
    let Some(mut cur) = eval(&x0)? else {
        return Ok((x0, f64::INFINITY, evals));
    };
    let mut x = x0;
    let mut best = (x.clone(), cur.value);
    if n == 0 {
        return Ok((best.0, best.1, evals));
    }
    let mut hinv = InverseHessian::new(n, memory);
    let mut first = true;
    let mut stall = 0;
    for _ in 0..iters {
        if cur.value <= 0.0 || crate::analysis::mu::expired(deadline) {
            break;
        }
        let mut d = hinv.direction(&cur.g);
        let mut gd = dot(&cur.g, &d);
        if !(gd < 0.0) {
            hinv.reset(n);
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
        for _ in 0..tries {
            let xt: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + step * b).collect();
            evals += 1;
            match eval(&xt)? {
                Some(e) if e.f <= cur.f + ARMIJO * step * gd => {
                    if e.value < best.1 {
                        best = (xt.clone(), e.value);
                    }
                    if dot(&e.g, &d) >= CURVATURE * gd {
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
            if hi.is_finite() && (hi - lo) < BRACKET_RTOL * (1.0 + lo) {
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
        let fscale = cur.f.abs().max(F_SCALE_FLOOR);
        x = xt;
        cur = e;
        if sy > CURVATURE_RTOL * dot(&s, &s).sqrt() * dot(&yv, &yv).sqrt() {
            hinv.update(s, yv, sy, first);
            first = false;
        }
        if decrease <= rtol * fscale {
            stall += 1;
            if stall >= STALL_STEPS {
                break;
            }
        } else {
            stall = 0;
        }
    }
    Ok((best.0, best.1, evals))
}
