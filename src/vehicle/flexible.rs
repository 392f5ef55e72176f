//! The flexible 10-DOF half-car (paper §2, Fig. 2): an Euler–Bernoulli beam body with
//! lumped nodal masses, rotations condensed by the Schur complement, wheels attached at
//! the axle nodes.

use super::mechanics::{suspension_assembly, OutputRow};
use super::{check_non_negative, check_positive, HalfCar, VehicleError};
use crate::lti::StateSpace;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Default bending stiffness EI of the body beam, N m². With the paper's vehicle, the
/// default overhangs and 8 nodes it puts the first free–free bending mode of the body at
/// ≈ 11.9 Hz, inside the 8–25 Hz band of passenger-car bodies (the paper gives no value).
pub const DEFAULT_EI: f64 = 7.5e5;
/// Largest relative residual of the nodal-mass moment equations accepted. Newton's method
/// reaches ≈ 1e-14 once its full steps are taken in the quadratic-convergence region (where
/// the decrease of the dual objective is below its rounding); the margin covers bodies
/// with very uneven masses.
pub const MASS_SOLVE_TOL: f64 = 1e-9;
/// Default number of beam nodes (the paper's 8, giving the 10-DOF model).
pub const DEFAULT_NODES: usize = 8;
/// Default body length ahead of the front axle, m.
pub const DEFAULT_FRONT_OVERHANG: f64 = 0.8;
/// Default body length behind the rear axle, m.
pub const DEFAULT_REAR_OVERHANG: f64 = 0.9;

/// The beam body of the flexible half-car.
///
/// Node layout, front to rear (positions from the centre of gravity, positive forwards):
/// the front end `l_f + front_overhang` (only if the overhang is positive), the front axle
/// `l_f`, `n_between` nodes evenly spaced between the axles, the rear axle `−l_r`, and the
/// rear end `−l_r − rear_overhang` (only if positive), `n_nodes` in all.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlexibleBody {
    /// Bending stiffness EI of the body beam, N m² (uniform along the body).
    pub ei: f64,
    /// Number of beam nodes (lumped masses), at least 2 plus one per positive overhang.
    pub n_nodes: usize,
    /// Body length ahead of the front axle, m (`≥ 0`).
    pub front_overhang: f64,
    /// Body length behind the rear axle, m (`≥ 0`).
    pub rear_overhang: f64,
    /// Modal damping ratio ζ applied to every elastic mode of the free–free body
    /// (dimensionless, `≥ 0`; the paper's body is undamped, ζ = 0).
    pub modal_damping: f64,
}

impl Default for FlexibleBody {
    fn default() -> Self {
        Self {
            ei: DEFAULT_EI,
            n_nodes: DEFAULT_NODES,
            front_overhang: DEFAULT_FRONT_OVERHANG,
            rear_overhang: DEFAULT_REAR_OVERHANG,
            modal_damping: 0.0,
        }
    }
}

impl FlexibleBody {
    /// Checks EI > 0, overhangs and damping ≥ 0 (finite).
    ///
    /// # Errors
    /// [`VehicleError::NonPositive`] / [`VehicleError::Negative`].
    pub fn check(&self) -> Result<(), VehicleError> {
        check_positive("ei", self.ei)?;
        check_non_negative("front_overhang", self.front_overhang)?;
        check_non_negative("rear_overhang", self.rear_overhang)?;
        check_non_negative("modal_damping", self.modal_damping)?;
        Ok(())
    }

    /// Node positions, front to rear (m from the centre of gravity, positive forwards),
    /// and the indices of the front and rear axle nodes.
    ///
    /// # Errors
    /// [`VehicleError::NodeLayout`] if `n_nodes` is too small for the layout.
    pub fn node_positions(&self, car: &HalfCar) -> Result<(Vec<f64>, usize, usize), VehicleError> {
        let front_end = usize::from(self.front_overhang > 0.0);
        let rear_end = usize::from(self.rear_overhang > 0.0);
        let fixed = 2 + front_end + rear_end;
        if self.n_nodes < fixed {
            return Err(VehicleError::NodeLayout(format!(
                "n_nodes must be at least {fixed} (two axle nodes plus one per positive \
                 overhang), found {}",
                self.n_nodes
            )));
        }
        let between = self.n_nodes - fixed;
        let mut x = Vec::with_capacity(self.n_nodes);
        if front_end == 1 {
            x.push(car.l_f + self.front_overhang);
        }
        let front = x.len();
        let wheelbase = car.l_f + car.l_r;
        for k in 0..=between + 1 {
            x.push(car.l_f - wheelbase * k as f64 / (between + 1) as f64);
        }
        let rear = x.len() - 1;
        x[rear] = -car.l_r;
        if rear_end == 1 {
            x.push(-car.l_r - self.rear_overhang);
        }
        Ok((x, front, rear))
    }
}

/// The condensed beam body: node positions, nodal masses, stiffness and modes.
#[derive(Debug, Clone)]
pub struct BeamModel {
    /// Node positions from the centre of gravity, front to rear, m.
    pub x: Vec<f64>,
    /// Nodal masses, kg: `Σ mᵢ = m_s`, `Σ mᵢ xᵢ = 0`, `Σ mᵢ xᵢ² = I_θ`, all `> 0`.
    pub masses: Vec<f64>,
    /// Condensed stiffness `K_b = K11 − K12 K22⁻¹ K21` on the nodal displacements, N/m.
    pub k_b: DMatrix<f64>,
    /// Index of the front axle node.
    pub front: usize,
    /// Index of the rear axle node.
    pub rear: usize,
    /// Free–free natural frequencies of the body, rad/s, ascending (two rigid-body zeros
    /// first, set to exactly 0).
    pub omega: Vec<f64>,
    /// Mass-normalised mode shapes (columns, `Φᵀ M Φ = I`), same order as `omega`.
    pub modes: DMatrix<f64>,
}

/// Positive nodal masses with prescribed zeroth, first and second moments.
///
/// Solves `Σ mᵢ = m_s`, `Σ mᵢ xᵢ = 0`, `Σ mᵢ xᵢ² = I_θ` with `mᵢ > 0`, choosing among the
/// solutions the one closest, in Kullback–Leibler divergence, to the length-proportional
/// distribution `rᵢ = m_s ℓᵢ / L` (`ℓᵢ` the tributary length of node i). Its form is
/// `mᵢ = rᵢ exp(λ₀ + λ₁ ξᵢ + λ₂ ξᵢ²)` (`ξ = x/L`), positive by construction; λ is found by
/// Newton's method on the convex dual `ψ(λ) = Σ mᵢ(λ) − λ·c` with a backtracking line
/// search.
///
/// A positive solution exists iff `(0, I_θ/m_s)` is interior to the convex hull of the
/// points `(xᵢ, xᵢ²)`: `min x < 0 < max x` and `x₊ |x₋| < I_θ/m_s < max x · |min x|`,
/// where `x₊`, `x₋` are the nodes nearest the centre of gravity on either side.
fn nodal_masses(x: &[f64], m_s: f64, i_theta: f64) -> Result<Vec<f64>, VehicleError> {
    let n = x.len();
    let x_max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let x_min = x.iter().copied().fold(f64::INFINITY, f64::min);
    let above = x
        .iter()
        .copied()
        .filter(|&v| v >= 0.0)
        .fold(f64::INFINITY, f64::min);
    let below = x
        .iter()
        .copied()
        .filter(|&v| v < 0.0)
        .fold(f64::NEG_INFINITY, f64::max);
    let j_min = if above.is_finite() && below.is_finite() {
        -above * below
    } else {
        f64::INFINITY
    };
    let j_max = -x_max * x_min;
    let j = i_theta / m_s;
    if !(x_min < 0.0 && x_max > 0.0 && j > j_min && j < j_max) {
        return Err(VehicleError::InertiaUnreachable {
            i_theta,
            min: m_s * j_min.min(j_max.max(0.0)),
            max: m_s * j_max.max(0.0),
        });
    }
    let length = x_max - x_min;
    let xi: Vec<f64> = x.iter().map(|v| v / length).collect();
    let r: Vec<f64> = (0..n)
        .map(|i| {
            let left = if i > 0 { (x[i - 1] - x[i]).abs() } else { 0.0 };
            let right = if i + 1 < n {
                (x[i] - x[i + 1]).abs()
            } else {
                0.0
            };
            0.5 * (left + right) / length
        })
        .collect();
    let c = Vector3::new(1.0, 0.0, j / (length * length));
    let phi = |i: usize| Vector3::new(1.0, xi[i], xi[i] * xi[i]);
    let masses_of = |lam: &Vector3<f64>| -> Vec<f64> {
        (0..n).map(|i| r[i] * lam.dot(&phi(i)).exp()).collect()
    };
    let dual = |lam: &Vector3<f64>| masses_of(lam).iter().sum::<f64>() - lam.dot(&c);
    let gradient_norm = |lam: &Vector3<f64>| {
        let m = masses_of(lam);
        let mut g = -c;
        for (i, mi) in m.iter().enumerate() {
            g += *mi * phi(i);
        }
        g.norm()
    };
    let mut lam = Vector3::zeros();
    let mut residual = f64::INFINITY;
    for _ in 0..200 {
        let m = masses_of(&lam);
        let mut g = -c;
        let mut h = Matrix3::zeros();
        for (i, mi) in m.iter().enumerate() {
            let p = phi(i);
            g += *mi * p;
            h += *mi * p * p.transpose();
        }
        residual = g.norm() / c.norm();
        if residual < 1e-14 {
            break;
        }
        let step = h
            .cholesky()
            .ok_or(VehicleError::Numerical(
                "nodal-mass Newton matrix is singular",
            ))?
            .solve(&(-g));
        // Near the optimum the decrease of ψ (≈ ½ gᵀH⁻¹g) falls below the rounding of ψ
        // itself and the Armijo test can no longer see it; the full Newton step is then
        // accepted when it reduces the residual ‖g‖ (the quadratic-convergence region).
        let full = lam + step;
        let psi0 = dual(&lam);
        let slope = g.dot(&step);
        if dual(&full) <= psi0 + 1e-4 * slope || gradient_norm(&full) < g.norm() {
            lam = full;
            continue;
        }
        let mut t = 0.5;
        while t > 1e-12 && dual(&(lam + t * step)) > psi0 + 1e-4 * t * slope {
            t *= 0.5;
        }
        lam += t * step;
    }
    if residual > MASS_SOLVE_TOL {
        return Err(VehicleError::MassSolve { residual });
    }
    Ok(masses_of(&lam).iter().map(|v| v * m_s).collect())
}

/// Condensed stiffness of a free–free Euler–Bernoulli beam with nodes at arc lengths `s`.
///
/// Each element of length `l` contributes (paper eq. (4)), on `[x_A, θ_A, x_B, θ_B]`,
///
/// ```text
///   EI/l³ [12, 6l, −12, 6l; 6l, 4l², −6l, 2l²; −12, −6l, 12, −6l; 6l, 2l², −6l, 4l²].
/// ```
///
/// With the assembled matrix partitioned into displacements and rotations and zero
/// rotary inertia (no moments applied), `θ = −K22⁻¹ K21 x` and
/// `K_b = K11 − K12 K22⁻¹ K21` (Schur complement). `K22` is symmetric positive definite
/// (rotations with all displacements held); it is factored by Cholesky and `K21` solved
/// for, without forming an inverse.
fn condensed_stiffness(s: &[f64], ei: f64) -> Result<DMatrix<f64>, VehicleError> {
    let n = s.len();
    let mut k11 = DMatrix::zeros(n, n);
    let mut k12 = DMatrix::zeros(n, n);
    let mut k22 = DMatrix::zeros(n, n);
    for e in 0..n - 1 {
        let l = s[e + 1] - s[e];
        let f = ei / (l * l * l);
        let (a, b) = (e, e + 1);
        k11[(a, a)] += 12.0 * f;
        k11[(b, b)] += 12.0 * f;
        k11[(a, b)] -= 12.0 * f;
        k11[(b, a)] -= 12.0 * f;
        k12[(a, a)] += 6.0 * l * f;
        k12[(a, b)] += 6.0 * l * f;
        k12[(b, a)] -= 6.0 * l * f;
        k12[(b, b)] -= 6.0 * l * f;
        k22[(a, a)] += 4.0 * l * l * f;
        k22[(b, b)] += 4.0 * l * l * f;
        k22[(a, b)] += 2.0 * l * l * f;
        k22[(b, a)] += 2.0 * l * l * f;
    }
    let chol = k22.cholesky().ok_or(VehicleError::Numerical(
        "beam rotation stiffness K22 is not positive definite",
    ))?;
    let x: DMatrix<f64> = chol.solve(&k12.transpose());
    let kb: DMatrix<f64> = &k11 - &k12 * x;
    Ok((&kb + kb.transpose()) * 0.5)
}

/// Builds the condensed beam body of `car` with layout `body`: node positions, nodal
/// masses (see the layout on [`FlexibleBody`]), condensed stiffness and free–free modes.
///
/// Modes: `K_b φ = ω² M φ` with `M = diag(mᵢ)`, solved as the symmetric problem
/// `M^{-1/2} K_b M^{-1/2} v = ω² v`, `φ = M^{-1/2} v`. The two smallest eigenvalues are the
/// rigid-body modes (heave, pitch) and are reported as 0.
///
/// # Errors
/// [`VehicleError`] for invalid parameters, an impossible layout, or an inertia that
/// positive nodal masses cannot reproduce.
pub fn beam(car: &HalfCar, body: &FlexibleBody) -> Result<BeamModel, VehicleError> {
    car.check()?;
    body.check()?;
    let (x, front, rear) = body.node_positions(car)?;
    let masses = nodal_masses(&x, car.m_s, car.i_theta)?;
    let s: Vec<f64> = x.iter().map(|v| x[0] - v).collect();
    let k_b = condensed_stiffness(&s, body.ei)?;
    let n = x.len();
    let isq = DVector::from_iterator(n, masses.iter().map(|m| 1.0 / m.sqrt()));
    let sym = DMatrix::from_fn(n, n, |i, j| isq[i] * k_b[(i, j)] * isq[j]);
    let eig = nalgebra::SymmetricEigen::new((&sym + sym.transpose()) * 0.5);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let omega: Vec<f64> = order
        .iter()
        .enumerate()
        .map(|(rank, &k)| {
            if rank < 2 {
                0.0
            } else {
                eig.eigenvalues[k].max(0.0).sqrt()
            }
        })
        .collect();
    let modes = DMatrix::from_fn(n, n, |i, j| isq[i] * eig.eigenvectors[(i, order[j])]);
    Ok(BeamModel {
        x,
        masses,
        k_b,
        front,
        rear,
        omega,
        modes,
    })
}

/// First elastic (bending) natural frequency of the free–free body, Hz.
///
/// # Errors
/// As [`beam`]; [`VehicleError::NodeLayout`] if the body has fewer than 3 nodes (no
/// elastic mode).
pub fn first_bending_frequency(car: &HalfCar, body: &FlexibleBody) -> Result<f64, VehicleError> {
    let b = beam(car, body)?;
    b.omega
        .get(2)
        .map(|w| w / (2.0 * std::f64::consts::PI))
        .ok_or_else(|| VehicleError::NodeLayout("a body with 2 nodes has no elastic mode".into()))
}

/// The flexible half-car (paper §2, Fig. 2), `q = [x_1, …, x_n, x2f, x2r]` (nodal
/// displacements front to rear, then the axles), state `[q; q̇]` (`2(n + 2)` states, 20
/// for the paper's 8 nodes):
///
/// ```text
///   M = diag(m_1, …, m_n, m_uf, m_ur),
///   K = [K_b + P K_s Pᵀ, −P K_s; −K_s Pᵀ, K_s + K_t],
///   B = [C_b + P B_s Pᵀ, −P B_s; −B_s Pᵀ, B_s],
/// ```
///
/// where `P` (n × 2) selects the axle nodes and `C_b = M Φ_e diag(2 ζ ω_k) Φ_eᵀ M` is the
/// modal damping of the elastic free–free modes (zero by default, like the paper).
///
/// Inputs `[w_f, w_r, f_f, f_r]` and outputs `[heave_acc, pitch_acc, sd_f, sd_r, td_f,
/// td_r, acc_f, acc_r]` as for [`rigid`](super::rigid), with the body quantities defined
/// on the beam: `heave_acc = Σ mᵢ ẍᵢ / m_s`, `pitch_acc = Σ mᵢ xᵢ ẍᵢ / I_θ` (exact for a
/// rigid motion `ẍᵢ = ẍ1 + xᵢ θ̈`), `sd_i` and `acc_i` at the axle nodes.
///
/// # Errors
/// As [`beam`].
pub fn flexible(car: &HalfCar, body: &FlexibleBody) -> Result<StateSpace, VehicleError> {
    let bm = beam(car, body)?;
    let n = bm.x.len();
    let m_b = DVector::from_row_slice(&bm.masses);
    let mut t = DMatrix::zeros(n, 2);
    t[(bm.front, 0)] = 1.0;
    t[(bm.rear, 1)] = 1.0;
    let mut c_b = DMatrix::zeros(n, n);
    if body.modal_damping > 0.0 {
        let mphi = DMatrix::from_diagonal(&m_b) * &bm.modes;
        for k in 2..n {
            let col = mphi.column(k);
            c_b += (2.0 * body.modal_damping * bm.omega[k]) * col * col.transpose();
        }
    }
    let sys = suspension_assembly(car, &m_b, &bm.k_b, &c_b, &t, None);
    let nq = n + 2;
    let i_theta: f64 = bm.masses.iter().zip(&bm.x).map(|(m, x)| m * x * x).sum();
    let row = |name: &str| OutputRow::zero(name, nq, 4);
    let mut heave = row("heave_acc");
    let mut pitch = row("pitch_acc");
    for i in 0..n {
        heave.ca[i] = bm.masses[i] / car.m_s;
        pitch.ca[i] = bm.masses[i] * bm.x[i] / i_theta;
    }
    let mut sd_f = row("sd_f");
    sd_f.cq[bm.front] = 1.0;
    sd_f.cq[n] = -1.0;
    let mut sd_r = row("sd_r");
    sd_r.cq[bm.rear] = 1.0;
    sd_r.cq[n + 1] = -1.0;
    let mut td_f = row("td_f");
    td_f.cq[n] = 1.0;
    td_f.dv[0] = -1.0;
    let mut td_r = row("td_r");
    td_r.cq[n + 1] = 1.0;
    td_r.dv[1] = -1.0;
    let mut acc_f = row("acc_f");
    acc_f.ca[bm.front] = 1.0;
    let mut acc_r = row("acc_r");
    acc_r.ca[bm.rear] = 1.0;
    let rows = [heave, pitch, sd_f, sd_r, td_f, td_r, acc_f, acc_r];
    Ok(sys.realize(&rows, &super::PHYSICAL_INPUTS)?)
}
