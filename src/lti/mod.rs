//! Linear time-invariant systems in state-space form with named signals.
//!
//! A [`StateSpace`] is the realization
//!
//! ```text
//!   ẋ = A x + B u,    y = C x + D u,
//! ```
//!
//! with one name per input and per output. Interconnections ([`StateSpace::series`],
//! [`StateSpace::parallel`], [`StateSpace::append`], [`StateSpace::lft_lower`],
//! [`StateSpace::lft_upper`], [`connect`]) return new realizations whose state is the
//! concatenation of the parts' states; no minimal-realization step is ever applied
//! silently.
//!
//! Convention for the generalized plant (DESIGN.md §5), held by [`Partitioned`]: the last
//! `n_ctrl` inputs of `P` are the controls `u`, the last `n_meas` outputs are the
//! measurements `y`, and the controller acts as `u = K y`, so the closed loop is
//! `F_l(P, K)`; a [`StructuredPlant`] adds the [`BlockStructure`] of that closed loop.

pub mod blocks;
mod connect;
pub mod discrete;
mod freq;
pub mod minreal;
pub mod norm;
mod partitioned;
pub mod poly;
mod tf;

pub use blocks::{Block, BlockError, BlockKind, BlockStructure};
pub use connect::connect;
pub use discrete::{tustin, DiscreteError, DiscreteFrequencyEvaluator, DiscreteStateSpace};
pub use freq::{logspace, FrequencyEvaluator, ModalEvaluator};
pub use partitioned::{Partitioned, StructuredPlant};
pub use poly::{poly_eval, poly_mul};
pub use tf::{diag_tf, TransferFunction};

use nalgebra::DMatrix;
use num_complex::Complex64;

/// Default stability margin, rad/s: a system (an open or closed loop) counts as stable
/// when its spectral abscissa is below `−margin`, `max Re λ(A) < −DEFAULT_STABILITY_MARGIN`
/// ([`StateSpace::is_stable`]). Poles within this distance of the imaginary axis are not
/// proven stable in double precision. Scale-invariant tests (the stable/antistable split of
/// `reduce`) multiply it by `max(1, ‖A‖_F)`.
pub const DEFAULT_STABILITY_MARGIN: f64 = 1e-9;

/// Sweeps of the state balancing iteration at most.
const BALANCE_SWEEPS: usize = 100;

/// Dense complex matrix used for frequency responses.
pub type CMatrix = DMatrix<Complex64>;

/// Errors raised when building or interconnecting systems.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LtiError {
    /// Matrix dimensions of a realization do not agree.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A matrix entry is NaN or infinite.
    #[error("non-finite entry in matrix {0}")]
    NonFinite(&'static str),
    /// The algebraic loop of an interconnection, `I - D22 Dk`, is singular.
    #[error("interconnection is not well posed: I - D22*Dk is singular (rcond {rcond:.3e})")]
    IllPosed {
        /// Estimated reciprocal condition number of the loop matrix.
        rcond: f64,
    },
    /// A transfer function is improper (numerator degree above denominator degree).
    #[error("transfer function is improper: numerator degree {num} > denominator degree {den}")]
    Improper {
        /// Numerator degree.
        num: usize,
        /// Denominator degree.
        den: usize,
    },
    /// A transfer function has a zero (or vanishing) leading denominator coefficient.
    #[error("transfer function denominator is zero")]
    ZeroDenominator,
    /// A named signal cannot be resolved in an interconnection.
    #[error("signal '{0}' is not produced by any block or external input")]
    UnknownSignal(String),
    /// A named signal is produced twice in an interconnection.
    #[error("signal '{0}' is produced by more than one source")]
    DuplicateSignal(String),
    /// The eigenvalue iteration for the poles did not converge.
    #[error("poles could not be computed: {0}")]
    Eigenvalues(String),
    /// `jωI − A` is singular at a requested frequency (a pole on the imaginary axis).
    #[error("frequency response is singular at omega = {0} rad/s (pole on the imaginary axis)")]
    SingularFrequency(f64),
    /// A plant partition asks for more measurements or controls than the plant has.
    #[error("plant partition: n_meas = {n_meas}, n_ctrl = {n_ctrl} but the plant has {outputs} outputs and {inputs} inputs")]
    Partition {
        /// Measurements asked for.
        n_meas: usize,
        /// Controls asked for.
        n_ctrl: usize,
        /// Outputs of the plant.
        outputs: usize,
        /// Inputs of the plant.
        inputs: usize,
    },
}

/// A continuous-time state-space realization with named inputs and outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix, `n × n`.
    pub a: DMatrix<f64>,
    /// Input matrix, `n × m`.
    pub b: DMatrix<f64>,
    /// Output matrix, `p × n`.
    pub c: DMatrix<f64>,
    /// Feedthrough, `p × m`.
    pub d: DMatrix<f64>,
    /// One name per input (column of `b`, `d`).
    pub input_names: Vec<String>,
    /// One name per output (row of `c`, `d`).
    pub output_names: Vec<String>,
}

fn default_names(prefix: &str, k: usize) -> Vec<String> {
    (1..=k).map(|i| format!("{prefix}{i}")).collect()
}

fn check_finite(m: &DMatrix<f64>, name: &'static str) -> Result<(), LtiError> {
    if m.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(LtiError::NonFinite(name))
    }
}

/// Block-diagonal concatenation of real matrices.
pub fn block_diag(blocks: &[&DMatrix<f64>]) -> DMatrix<f64> {
    let r: usize = blocks.iter().map(|b| b.nrows()).sum();
    let c: usize = blocks.iter().map(|b| b.ncols()).sum();
    let mut out = DMatrix::zeros(r, c);
    let (mut i, mut j) = (0, 0);
    for b in blocks {
        out.view_mut((i, j), (b.nrows(), b.ncols())).copy_from(*b);
        i += b.nrows();
        j += b.ncols();
    }
    out
}

/// Stacks matrices with equal column counts vertically.
fn vstack(blocks: &[&DMatrix<f64>]) -> DMatrix<f64> {
    let r: usize = blocks.iter().map(|b| b.nrows()).sum();
    let c = blocks.first().map_or(0, |b| b.ncols());
    let mut out = DMatrix::zeros(r, c);
    let mut i = 0;
    for b in blocks {
        out.view_mut((i, 0), (b.nrows(), c)).copy_from(*b);
        i += b.nrows();
    }
    out
}

/// Stacks matrices with equal row counts horizontally.
fn hstack(blocks: &[&DMatrix<f64>]) -> DMatrix<f64> {
    let r = blocks.first().map_or(0, |b| b.nrows());
    let c: usize = blocks.iter().map(|b| b.ncols()).sum();
    let mut out = DMatrix::zeros(r, c);
    let mut j = 0;
    for b in blocks {
        out.view_mut((0, j), (r, b.ncols())).copy_from(*b);
        j += b.ncols();
    }
    out
}

/// Inverse of a square matrix with a reciprocal-condition estimate; `None` if singular
/// to working precision (rcond below `1e3·eps`).
pub(crate) fn inverse_checked(m: &DMatrix<f64>) -> Result<DMatrix<f64>, f64> {
    let n = m.nrows();
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let inv = m.clone().try_inverse().ok_or(0.0)?;
    let norm1 = |x: &DMatrix<f64>| {
        x.column_iter()
            .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let rcond = 1.0 / (norm1(m) * norm1(&inv));
    if !rcond.is_finite() || rcond < 1e3 * f64::EPSILON {
        return Err(if rcond.is_finite() { rcond } else { 0.0 });
    }
    Ok(inv)
}

impl StateSpace {
    /// Builds a realization with default signal names `u1..`, `y1..`.
    ///
    /// # Errors
    /// [`LtiError::Dimension`] if the four matrices do not conform, [`LtiError::NonFinite`]
    /// if any entry is NaN or infinite.
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
    ) -> Result<Self, LtiError> {
        let (m, p) = (d.ncols(), d.nrows());
        Self::with_names(a, b, c, d, default_names("u", m), default_names("y", p))
    }

    /// Builds a realization with the given signal names.
    ///
    /// # Errors
    /// As [`StateSpace::new`], plus [`LtiError::Dimension`] if a name list has the wrong
    /// length.
    pub fn with_names(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
        input_names: Vec<String>,
        output_names: Vec<String>,
    ) -> Result<Self, LtiError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(LtiError::Dimension(format!(
                "A is {}x{}, must be square",
                a.nrows(),
                a.ncols()
            )));
        }
        let (p, m) = (d.nrows(), d.ncols());
        if b.nrows() != n || b.ncols() != m {
            return Err(LtiError::Dimension(format!(
                "B is {}x{}, expected {n}x{m}",
                b.nrows(),
                b.ncols()
            )));
        }
        if c.nrows() != p || c.ncols() != n {
            return Err(LtiError::Dimension(format!(
                "C is {}x{}, expected {p}x{n}",
                c.nrows(),
                c.ncols()
            )));
        }
        if input_names.len() != m || output_names.len() != p {
            return Err(LtiError::Dimension(format!(
                "{} input and {} output names for a {p}x{m} system",
                input_names.len(),
                output_names.len()
            )));
        }
        check_finite(&a, "A")?;
        check_finite(&b, "B")?;
        check_finite(&c, "C")?;
        check_finite(&d, "D")?;
        Ok(Self {
            a,
            b,
            c,
            d,
            input_names,
            output_names,
        })
    }

    /// A static gain `y = D u` (no states).
    pub fn gain(d: DMatrix<f64>) -> Self {
        let (p, m) = (d.nrows(), d.ncols());
        Self {
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, m),
            c: DMatrix::zeros(p, 0),
            d,
            input_names: default_names("u", m),
            output_names: default_names("y", p),
        }
    }

    /// Returns the system with new signal names.
    ///
    /// # Errors
    /// [`LtiError::Dimension`] if a list has the wrong length.
    pub fn named<S: AsRef<str>>(mut self, inputs: &[S], outputs: &[S]) -> Result<Self, LtiError> {
        if inputs.len() != self.ninputs() || outputs.len() != self.noutputs() {
            return Err(LtiError::Dimension(format!(
                "{} input and {} output names for a {}x{} system",
                inputs.len(),
                outputs.len(),
                self.noutputs(),
                self.ninputs()
            )));
        }
        self.input_names = inputs.iter().map(|s| s.as_ref().to_string()).collect();
        self.output_names = outputs.iter().map(|s| s.as_ref().to_string()).collect();
        Ok(self)
    }

    /// Number of states `n`.
    pub fn nstates(&self) -> usize {
        self.a.nrows()
    }
    /// Number of inputs `m`.
    pub fn ninputs(&self) -> usize {
        self.d.ncols()
    }
    /// Number of outputs `p`.
    pub fn noutputs(&self) -> usize {
        self.d.nrows()
    }

    /// Series connection `y = G2 (G1 u)` with `self = G1`, `other = G2`.
    ///
    /// State order: `[x1; x2]`. Keeps `self`'s input names and `other`'s output names.
    ///
    /// # Errors
    /// [`LtiError::Dimension`] if `other` does not have as many inputs as `self` outputs.
    pub fn series(&self, other: &StateSpace) -> Result<StateSpace, LtiError> {
        if other.ninputs() != self.noutputs() {
            return Err(LtiError::Dimension(format!(
                "series: {} outputs feed {} inputs",
                self.noutputs(),
                other.ninputs()
            )));
        }
        let (n1, n2) = (self.nstates(), other.nstates());
        let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, 0), (n2, n1))
            .copy_from(&(&other.b * &self.c));
        a.view_mut((n1, n1), (n2, n2)).copy_from(&other.a);
        let b = vstack(&[&self.b, &(&other.b * &self.d)]);
        let c = hstack(&[&(&other.d * &self.c), &other.c]);
        let d = &other.d * &self.d;
        Ok(StateSpace {
            a,
            b,
            c,
            d,
            input_names: self.input_names.clone(),
            output_names: other.output_names.clone(),
        })
    }

    /// Parallel connection `y = G1 u + G2 u` (same inputs, summed outputs).
    ///
    /// # Errors
    /// [`LtiError::Dimension`] if the input or output counts differ.
    pub fn parallel(&self, other: &StateSpace) -> Result<StateSpace, LtiError> {
        if other.ninputs() != self.ninputs() || other.noutputs() != self.noutputs() {
            return Err(LtiError::Dimension("parallel: sizes differ".into()));
        }
        Ok(StateSpace {
            a: block_diag(&[&self.a, &other.a]),
            b: vstack(&[&self.b, &other.b]),
            c: hstack(&[&self.c, &other.c]),
            d: &self.d + &other.d,
            input_names: self.input_names.clone(),
            output_names: self.output_names.clone(),
        })
    }

    /// Block-diagonal append `diag(G1, G2)`: inputs and outputs are concatenated.
    pub fn append(&self, other: &StateSpace) -> StateSpace {
        let mut input_names = self.input_names.clone();
        input_names.extend(other.input_names.iter().cloned());
        let mut output_names = self.output_names.clone();
        output_names.extend(other.output_names.iter().cloned());
        StateSpace {
            a: block_diag(&[&self.a, &other.a]),
            b: block_diag(&[&self.b, &other.b]),
            c: block_diag(&[&self.c, &other.c]),
            d: block_diag(&[&self.d, &other.d]),
            input_names,
            output_names,
        }
    }

    /// Keeps the inputs with indices `inputs` and outputs with indices `outputs`, in that
    /// order.
    ///
    /// # Errors
    /// [`LtiError::Dimension`] on an index out of range.
    pub fn select(&self, inputs: &[usize], outputs: &[usize]) -> Result<StateSpace, LtiError> {
        if inputs.iter().any(|&i| i >= self.ninputs())
            || outputs.iter().any(|&i| i >= self.noutputs())
        {
            return Err(LtiError::Dimension("select: index out of range".into()));
        }
        let n = self.nstates();
        let b = DMatrix::from_fn(n, inputs.len(), |r, j| self.b[(r, inputs[j])]);
        let c = DMatrix::from_fn(outputs.len(), n, |i, r| self.c[(outputs[i], r)]);
        let d = DMatrix::from_fn(outputs.len(), inputs.len(), |i, j| {
            self.d[(outputs[i], inputs[j])]
        });
        Ok(StateSpace {
            a: self.a.clone(),
            b,
            c,
            d,
            input_names: inputs
                .iter()
                .map(|&i| self.input_names[i].clone())
                .collect(),
            output_names: outputs
                .iter()
                .map(|&i| self.output_names[i].clone())
                .collect(),
        })
    }

    /// Negative feedback `y = G (r − K y)` with `G = self`: the closed loop from `r` to
    /// `y` is `G (I + K G)⁻¹`. With `E = (I + D_G D_K)⁻¹`,
    ///
    /// ```text
    ///   y = E (C_G x_G − D_G C_K x_K + D_G r),   u = r − C_K x_K − D_K y,
    ///   ẋ_G = A_G x_G + B_G u,                     ẋ_K = A_K x_K + B_K y.
    /// ```
    ///
    /// State order `[x_G; x_K]`; keeps `G`'s signal names.
    ///
    /// # Errors
    /// [`LtiError::Dimension`] if `K` is not `m × p` for a `p × m` `G`;
    /// [`LtiError::IllPosed`] if `I + D_G D_K` is singular.
    pub fn feedback(&self, k: &StateSpace) -> Result<StateSpace, LtiError> {
        let (p, m) = (self.noutputs(), self.ninputs());
        if k.ninputs() != p || k.noutputs() != m {
            return Err(LtiError::Dimension(format!(
                "feedback: K is {}x{}, expected {m}x{p}",
                k.noutputs(),
                k.ninputs()
            )));
        }
        let (n1, n2) = (self.nstates(), k.nstates());
        let e = inverse_checked(&(DMatrix::identity(p, p) + &self.d * &k.d))
            .map_err(|rcond| LtiError::IllPosed { rcond })?;
        // y = Cy [x1; x2] + Dy r,   u = Cu [x1; x2] + Du r.
        let cy = hstack(&[&(&e * &self.c), &(-(&e * &self.d * &k.c))]);
        let dy = &e * &self.d;
        let cu = -(&k.d * &cy) - hstack(&[&DMatrix::zeros(m, n1), &k.c]);
        let du = DMatrix::identity(m, m) - &k.d * &dy;
        let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&k.a);
        let top = &self.b * &cu;
        let bottom = &k.b * &cy;
        let mut a2 = a.clone();
        a2.view_mut((0, 0), (n1, n1 + n2))
            .copy_from(&(a.rows(0, n1) + &top));
        a2.view_mut((n1, 0), (n2, n1 + n2))
            .copy_from(&(a.rows(n1, n2) + &bottom));
        let b = vstack(&[&(&self.b * &du), &(&k.b * &dy)]);
        Ok(StateSpace {
            a: a2,
            b,
            c: cy,
            d: dy,
            input_names: self.input_names.clone(),
            output_names: self.output_names.clone(),
        })
    }

    /// Lower linear fractional transformation `F_l(P, K)` with `P = self`: the last
    /// `K.noutputs()` inputs of `P` are driven by `K`, whose inputs are the last
    /// `K.ninputs()` outputs of `P` (`u = K y`).
    ///
    /// With `S = (I − Dk D22)⁻¹` the closed loop is
    ///
    /// ```text
    /// A = [A + B2 S Dk C2,          B2 S Ck          ]
    ///     [Bk (C2 + D22 S Dk C2),   Ak + Bk D22 S Ck ]
    /// B = [B1 + B2 S Dk D21;  Bk (D21 + D22 S Dk D21)]
    /// C = [C1 + D12 S Dk C2,  D12 S Ck],   D = D11 + D12 S Dk D21.
    /// ```
    ///
    /// # Errors
    /// [`LtiError::Dimension`] if `K` is larger than `P`'s partition allows,
    /// [`LtiError::IllPosed`] if `I − Dk D22` is singular.
    pub fn lft_lower(&self, k: &StateSpace) -> Result<StateSpace, LtiError> {
        let (nu, ny) = (k.noutputs(), k.ninputs());
        if nu > self.ninputs() || ny > self.noutputs() {
            return Err(LtiError::Dimension(format!(
                "lft: controller {}x{} larger than plant {}x{}",
                nu,
                ny,
                self.noutputs(),
                self.ninputs()
            )));
        }
        let (n, nk) = (self.nstates(), k.nstates());
        let m1 = self.ninputs() - nu;
        let p1 = self.noutputs() - ny;
        let b1 = self.b.columns(0, m1).into_owned();
        let b2 = self.b.columns(m1, nu).into_owned();
        let c1 = self.c.rows(0, p1).into_owned();
        let c2 = self.c.rows(p1, ny).into_owned();
        let d11 = self.d.view((0, 0), (p1, m1)).into_owned();
        let d12 = self.d.view((0, m1), (p1, nu)).into_owned();
        let d21 = self.d.view((p1, 0), (ny, m1)).into_owned();
        let d22 = self.d.view((p1, m1), (ny, nu)).into_owned();
        let loop_m = DMatrix::identity(nu, nu) - &k.d * &d22;
        let s = inverse_checked(&loop_m).map_err(|rcond| LtiError::IllPosed { rcond })?;
        let sdk = &s * &k.d;
        let sck = &s * &k.c;
        let mut a = DMatrix::zeros(n + nk, n + nk);
        a.view_mut((0, 0), (n, n))
            .copy_from(&(&self.a + &b2 * &sdk * &c2));
        a.view_mut((0, n), (n, nk)).copy_from(&(&b2 * &sck));
        a.view_mut((n, 0), (nk, n))
            .copy_from(&(&k.b * (&c2 + &d22 * &sdk * &c2)));
        a.view_mut((n, n), (nk, nk))
            .copy_from(&(&k.a + &k.b * &d22 * &sck));
        let b = vstack(&[
            &(&b1 + &b2 * &sdk * &d21),
            &(&k.b * (&d21 + &d22 * &sdk * &d21)),
        ]);
        let c = hstack(&[&(&c1 + &d12 * &sdk * &c2), &(&d12 * &sck)]);
        let d = &d11 + &d12 * &sdk * &d21;
        Ok(StateSpace {
            a,
            b,
            c,
            d,
            input_names: self.input_names[..m1].to_vec(),
            output_names: self.output_names[..p1].to_vec(),
        })
    }

    /// Upper linear fractional transformation `F_u(M, Δ)` with `M = self`: the first
    /// `Δ.noutputs()` inputs of `M` are driven by `Δ`, whose inputs are the first
    /// `Δ.ninputs()` outputs of `M`.
    ///
    /// # Errors
    /// As [`StateSpace::lft_lower`].
    pub fn lft_upper(&self, delta: &StateSpace) -> Result<StateSpace, LtiError> {
        let (nu, ny) = (delta.noutputs(), delta.ninputs());
        if nu > self.ninputs() || ny > self.noutputs() {
            return Err(LtiError::Dimension("lft_upper: Δ larger than M".into()));
        }
        let rot = |k: usize, total: usize| -> Vec<usize> { (k..total).chain(0..k).collect() };
        let rotated = self.select(&rot(nu, self.ninputs()), &rot(ny, self.noutputs()))?;
        rotated.lft_lower(delta)
    }

    /// Similarity transform `x = T x̃`: returns `(T⁻¹ A T, T⁻¹ B, C T, D)`.
    ///
    /// # Errors
    /// [`LtiError::IllPosed`] if `T` is singular, [`LtiError::Dimension`] if not `n × n`.
    pub fn similarity(&self, t: &DMatrix<f64>) -> Result<StateSpace, LtiError> {
        if t.nrows() != self.nstates() || t.ncols() != self.nstates() {
            return Err(LtiError::Dimension("similarity: T must be n x n".into()));
        }
        let ti = inverse_checked(t).map_err(|rcond| LtiError::IllPosed { rcond })?;
        Ok(StateSpace {
            a: &ti * &self.a * t,
            b: &ti * &self.b,
            c: &self.c * t,
            d: self.d.clone(),
            input_names: self.input_names.clone(),
            output_names: self.output_names.clone(),
        })
    }

    /// Diagonal state scaling `x = T x̃` (powers of 2, so exact in floating point) that
    /// balances, for every state `i`, the off-diagonal norm of row `i` of `[A B]`
    /// against that of column `i` of `[A; C]` (Osborne's iteration as in LAPACK's
    /// `gebal` and SLICOT's `TB01ID`). The transfer function is unchanged; badly scaled
    /// realizations (scalings whose corners span decades) become well conditioned for
    /// Riccati and eigenvalue solvers.
    pub fn balance_states(&self) -> StateSpace {
        let n = self.nstates();
        let mut t = vec![1.0f64; n];
        let mut a = self.a.clone();
        let mut b = self.b.clone();
        let mut c = self.c.clone();
        for _sweep in 0..BALANCE_SWEEPS {
            let mut changed = false;
            for i in 0..n {
                let col: f64 = (0..n)
                    .filter(|&k| k != i)
                    .map(|k| a[(k, i)].abs())
                    .sum::<f64>()
                    + c.column(i).iter().map(|x| x.abs()).sum::<f64>();
                let row: f64 = (0..n)
                    .filter(|&k| k != i)
                    .map(|k| a[(i, k)].abs())
                    .sum::<f64>()
                    + b.row(i).iter().map(|x| x.abs()).sum::<f64>();
                if col == 0.0 || row == 0.0 {
                    continue;
                }
                let mut f = 1.0;
                let (mut cc, mut rr) = (col, row);
                while cc < rr / 2.0 {
                    cc *= 2.0;
                    rr /= 2.0;
                    f *= 2.0;
                }
                while cc >= rr * 2.0 {
                    cc /= 2.0;
                    rr *= 2.0;
                    f /= 2.0;
                }
                if (cc + rr) < 0.95 * (col + row) {
                    changed = true;
                    t[i] *= f;
                    // x_i = f x̃_i: column i of A and C times f, row i of A and B over f.
                    for k in 0..n {
                        a[(k, i)] *= f;
                    }
                    for k in 0..c.nrows() {
                        c[(k, i)] *= f;
                    }
                    for k in 0..n {
                        a[(i, k)] /= f;
                    }
                    for k in 0..b.ncols() {
                        b[(i, k)] /= f;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        StateSpace {
            a,
            b,
            c,
            d: self.d.clone(),
            input_names: self.input_names.clone(),
            output_names: self.output_names.clone(),
        }
    }

    /// Eigenvalues of `A` (the poles of the realization), by the bounded real Schur
    /// iteration with randomized restarts of [`crate::linalg::schur::eigenvalues`].
    ///
    /// # Errors
    /// [`LtiError::Eigenvalues`] if the QR iteration exceeds its sweep limit.
    pub fn try_poles(&self) -> Result<Vec<Complex64>, LtiError> {
        if self.nstates() == 0 {
            return Ok(Vec::new());
        }
        crate::linalg::schur::eigenvalues(&self.a).map_err(|e| LtiError::Eigenvalues(e.to_string()))
    }

    /// Eigenvalues of `A`; if the eigenvalue iteration fails (see [`StateSpace::try_poles`])
    /// every entry is NaN, which [`StateSpace::spectral_abscissa`] and
    /// [`StateSpace::is_stable`] treat as "not proven stable".
    pub fn poles(&self) -> Vec<Complex64> {
        self.try_poles()
            .unwrap_or_else(|_| vec![Complex64::new(f64::NAN, f64::NAN); self.nstates()])
    }

    /// Largest real part of the poles (−∞ for a static gain, +∞ if the poles cannot be
    /// computed).
    ///
    /// The spectrum comes from the eigenvalue-only QR iteration of
    /// [`crate::linalg::eigenvalues`] (balanced, no Schur vectors: about half the cost of
    /// the Schur form of [`StateSpace::try_poles`] at the orders of the sampled-vehicle
    /// checks); both are backward stable on the balanced matrix, so each real part is
    /// within `κ(λ) ε ‖D⁻¹ A D‖` of the exact one. If that iteration exceeds its sweep
    /// limit, the Schur form with its randomized restarts decides.
    pub fn spectral_abscissa(&self) -> f64 {
        if self.nstates() == 0 {
            return f64::NEG_INFINITY;
        }
        let poles = crate::linalg::eigenvalues(&self.a).unwrap_or_else(|_| self.poles());
        if poles.iter().any(|p| p.re.is_nan()) {
            return f64::INFINITY;
        }
        poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max)
    }

    /// True if every pole has a real part below `-tol`.
    pub fn is_stable(&self, tol: f64) -> bool {
        self.spectral_abscissa() < -tol
    }

    /// Frequency response `G(jω) = C (jωI − A)⁻¹ B + D` at one frequency, by a dense
    /// complex LU. For grids use [`FrequencyEvaluator`], which is `O(n²)` per frequency.
    ///
    /// # Errors
    /// [`LtiError::SingularFrequency`] if `jωI − A` is singular.
    pub fn freq_response(&self, omega: f64) -> Result<CMatrix, LtiError> {
        let n = self.nstates();
        let dc = self.d.map(|x| Complex64::new(x, 0.0));
        if n == 0 {
            return Ok(dc);
        }
        let jw = Complex64::new(0.0, omega);
        let m = CMatrix::from_fn(n, n, |i, j| {
            let v = Complex64::new(-self.a[(i, j)], 0.0);
            if i == j {
                v + jw
            } else {
                v
            }
        });
        let bc = self.b.map(|x| Complex64::new(x, 0.0));
        let x = m
            .lu()
            .solve(&bc)
            .ok_or(LtiError::SingularFrequency(omega))?;
        let cc = self.c.map(|x| Complex64::new(x, 0.0));
        Ok(cc * x + dc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::testkit::random_stable as random_system;

    fn close(a: &CMatrix, b: &CMatrix, tol: f64) -> bool {
        let scale = 1.0 + b.norm();
        (a - b).norm() <= tol * scale
    }

    #[test]
    fn series_parallel_match_products_and_sums() {
        let g1 = random_system(1, 4, 2, 3);
        let g2 = random_system(2, 3, 3, 2);
        let g3 = random_system(3, 2, 2, 3);
        let s = g1.series(&g2).unwrap();
        let p = g1.parallel(&g3).unwrap();
        for &w in &[0.0, 0.3, 2.0, 17.0] {
            let f1 = g1.freq_response(w).unwrap();
            let f2 = g2.freq_response(w).unwrap();
            let f3 = g3.freq_response(w).unwrap();
            assert!(close(&s.freq_response(w).unwrap(), &(&f2 * &f1), 1e-12));
            assert!(close(&p.freq_response(w).unwrap(), &(&f1 + &f3), 1e-12));
        }
    }

    #[test]
    fn lft_lower_matches_frequency_domain_formula() {
        // P is 5x4 with a 2x2 control partition; K is 2x2 (inputs y, outputs u).
        let p = random_system(11, 5, 4, 5);
        let k = random_system(12, 3, 2, 2);
        let cl = p.lft_lower(&k).unwrap();
        for &w in &[0.0, 0.7, 5.0] {
            let pf = p.freq_response(w).unwrap();
            let kf = k.freq_response(w).unwrap();
            let p11 = pf.view((0, 0), (3, 2)).into_owned();
            let p12 = pf.view((0, 2), (3, 2)).into_owned();
            let p21 = pf.view((3, 0), (2, 2)).into_owned();
            let p22 = pf.view((3, 2), (2, 2)).into_owned();
            let eye = CMatrix::identity(2, 2);
            let inv = (eye - &kf * &p22).try_inverse().unwrap();
            let expect = p11 + p12 * inv * kf * p21;
            assert!(close(&cl.freq_response(w).unwrap(), &expect, 1e-10));
        }
    }

    #[test]
    fn lft_upper_matches_frequency_domain_formula() {
        let m = random_system(21, 4, 3, 3);
        let delta = StateSpace::gain(DMatrix::from_row_slice(1, 1, &[0.4]));
        let cl = m.lft_upper(&delta).unwrap();
        for &w in &[0.0, 1.3] {
            let mf = m.freq_response(w).unwrap();
            let m11 = mf[(0, 0)];
            let m12 = mf.view((0, 1), (1, 2)).into_owned();
            let m21 = mf.view((1, 0), (2, 1)).into_owned();
            let m22 = mf.view((1, 1), (2, 2)).into_owned();
            let dl = Complex64::new(0.4, 0.0);
            let expect = m22 + m21 * (dl / (Complex64::new(1.0, 0.0) - m11 * dl)) * m12;
            assert!(close(&cl.freq_response(w).unwrap(), &expect, 1e-10));
        }
    }

    #[test]
    fn balancing_keeps_the_transfer_function_and_shrinks_the_norm() {
        let g = random_system(41, 6, 2, 3);
        let t = DMatrix::from_fn(6, 6, |i, j| {
            if i == j {
                10f64.powi(i as i32 - 3)
            } else {
                0.0
            }
        });
        let bad = g.similarity(&t).unwrap();
        let bal = bad.balance_states();
        let norm = |s: &StateSpace| s.a.norm() + s.b.norm() + s.c.norm();
        assert!(
            norm(&bal) < 0.1 * norm(&bad),
            "{} vs {}",
            norm(&bal),
            norm(&bad)
        );
        for &w in &[0.0, 0.5, 4.0] {
            assert!(close(
                &bal.freq_response(w).unwrap(),
                &g.freq_response(w).unwrap(),
                1e-10
            ));
        }
    }

    #[test]
    fn feedback_matches_frequency_domain_formula() {
        let g = random_system(51, 4, 2, 3);
        let k = random_system(52, 3, 3, 2);
        let cl = g.feedback(&k).unwrap();
        for &w in &[0.0, 0.6, 9.0] {
            let gf = g.freq_response(w).unwrap();
            let kf = k.freq_response(w).unwrap();
            let inv = (CMatrix::identity(2, 2) + &kf * &gf).try_inverse().unwrap();
            assert!(close(&cl.freq_response(w).unwrap(), &(&gf * inv), 1e-10));
        }
        assert!(matches!(g.feedback(&g), Err(LtiError::Dimension(_))));
    }

    #[test]
    fn ill_posed_loop_is_an_error() {
        let p = StateSpace::gain(DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 1.0]));
        let k = StateSpace::gain(DMatrix::from_row_slice(1, 1, &[1.0]));
        assert!(matches!(p.lft_lower(&k), Err(LtiError::IllPosed { .. })));
    }

    #[test]
    fn dimension_and_finiteness_are_checked() {
        let e = StateSpace::new(
            DMatrix::zeros(2, 2),
            DMatrix::zeros(3, 1),
            DMatrix::zeros(1, 2),
            DMatrix::zeros(1, 1),
        );
        assert!(matches!(e, Err(LtiError::Dimension(_))));
        let mut a = DMatrix::zeros(1, 1);
        a[(0, 0)] = f64::NAN;
        let e = StateSpace::new(
            a,
            DMatrix::zeros(1, 1),
            DMatrix::zeros(1, 1),
            DMatrix::zeros(1, 1),
        );
        assert_eq!(e, Err(LtiError::NonFinite("A")));
    }
}
