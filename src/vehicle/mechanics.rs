//! Second-order mechanical systems `M q̈ + B q̇ + K q = E v` and their first-order
//! realizations; the body–suspension–wheel assembly shared by the rigid and the flexible
//! half-car.

use super::HalfCar;
use crate::lti::{LtiError, StateSpace};
use nalgebra::{DMatrix, DVector};

/// `M q̈ + B q̇ + K q = E v` with a diagonal, positive mass matrix `M = diag(m)`.
#[derive(Debug, Clone)]
pub(crate) struct MechanicalSystem {
    /// Diagonal of the mass matrix.
    pub m: DVector<f64>,
    /// Damping matrix.
    pub b: DMatrix<f64>,
    /// Stiffness matrix.
    pub k: DMatrix<f64>,
    /// Input matrix (generalized forces per unit input).
    pub e: DMatrix<f64>,
}

/// One output row `y = c_q q + c_v q̇ + c_a q̈ + d_v v`, each part optional.
#[derive(Debug, Clone)]
pub(crate) struct OutputRow {
    pub name: String,
    pub cq: DVector<f64>,
    pub cv: DVector<f64>,
    pub ca: DVector<f64>,
    pub dv: DVector<f64>,
}

impl OutputRow {
    /// A zero row for a system with `nq` coordinates and `nv` inputs.
    pub fn zero(name: &str, nq: usize, nv: usize) -> Self {
        Self {
            name: name.to_string(),
            cq: DVector::zeros(nq),
            cv: DVector::zeros(nq),
            ca: DVector::zeros(nq),
            dv: DVector::zeros(nv),
        }
    }
}

impl MechanicalSystem {
    /// First-order realization with state `x = [q; q̇]`:
    ///
    /// ```text
    ///   A = [0, I; −M⁻¹K, −M⁻¹B],   B = [0; M⁻¹E],
    /// ```
    ///
    /// and, since `q̈ = M⁻¹(−K q − B q̇ + E v)`, each output row becomes
    /// `C = [c_q − c_a M⁻¹K, c_v − c_a M⁻¹B]`, `D = d_v + c_a M⁻¹E`.
    ///
    /// # Errors
    /// [`LtiError`] if a matrix is non-finite or the names do not fit.
    pub fn realize(
        &self,
        rows: &[OutputRow],
        input_names: &[&str],
    ) -> Result<StateSpace, LtiError> {
        let nq = self.m.len();
        let nv = self.e.ncols();
        let minv = DMatrix::from_diagonal(&self.m.map(|x| 1.0 / x));
        let mk = &minv * &self.k;
        let mb = &minv * &self.b;
        let me = &minv * &self.e;
        let mut a = DMatrix::zeros(2 * nq, 2 * nq);
        a.view_mut((0, nq), (nq, nq))
            .copy_from(&DMatrix::identity(nq, nq));
        a.view_mut((nq, 0), (nq, nq)).copy_from(&(-&mk));
        a.view_mut((nq, nq), (nq, nq)).copy_from(&(-&mb));
        let mut b = DMatrix::zeros(2 * nq, nv);
        b.view_mut((nq, 0), (nq, nv)).copy_from(&me);
        let p = rows.len();
        let mut c = DMatrix::zeros(p, 2 * nq);
        let mut d = DMatrix::zeros(p, nv);
        for (i, r) in rows.iter().enumerate() {
            let ca = r.ca.transpose();
            let cq = r.cq.transpose() - &ca * &mk;
            let cv = r.cv.transpose() - &ca * &mb;
            c.view_mut((i, 0), (1, nq)).copy_from(&cq);
            c.view_mut((i, nq), (1, nq)).copy_from(&cv);
            d.row_mut(i).copy_from(&(r.dv.transpose() + &ca * &me));
        }
        StateSpace::with_names(
            a,
            b,
            c,
            d,
            input_names.iter().map(|s| s.to_string()).collect(),
            rows.iter().map(|r| r.name.clone()).collect(),
        )
    }
}

/// The body–suspension–wheel assembly (paper eq. (1)) for a body with `nb` coordinates
/// `q_b`, mass diagonal `m_body`, stiffness `k_body` and damping `b_body`, whose points
/// above the front and rear axles move as `[x1f, x1r] = Tᵀ q_b` (`t` is `nb × 2`; for
/// the rigid body `T = G = [1, 1; l_f, −l_r]`). Coordinates `q = [q_b; x2f; x2r]`:
///
/// ```text
///   M = diag(M_b, m_uf, m_ur),
///   B = [B_b + T B_s Tᵀ, −T B_s; −B_s Tᵀ, B_s],
///   K = [K_b + T K_s Tᵀ, −T K_s; −K_s Tᵀ, K_s + K_t],
///   E = [K_r | G_a] = [0, −T; K_t, I]   for v = [w_f, w_r, f_f, f_r].
/// ```
///
/// Extra input columns (`extra_e`, `nb + 2` rows) are appended before `[w, f]`.
pub(crate) fn suspension_assembly(
    car: &HalfCar,
    m_body: &DVector<f64>,
    k_body: &DMatrix<f64>,
    b_body: &DMatrix<f64>,
    t: &DMatrix<f64>,
    extra_e: Option<&DMatrix<f64>>,
) -> MechanicalSystem {
    let nb = m_body.len();
    let nq = nb + 2;
    let ks = DMatrix::from_diagonal(&DVector::from_vec(vec![car.k_sf, car.k_sr]));
    let kt = DMatrix::from_diagonal(&DVector::from_vec(vec![car.k_tf, car.k_tr]));
    let bs = DMatrix::from_diagonal(&DVector::from_vec(vec![car.b_sf, car.b_sr]));
    let coupled = |body: &DMatrix<f64>, s: &DMatrix<f64>, wheel: &DMatrix<f64>| {
        let mut out = DMatrix::zeros(nq, nq);
        out.view_mut((0, 0), (nb, nb))
            .copy_from(&(body + t * s * t.transpose()));
        let ts = -(t * s);
        out.view_mut((0, nb), (nb, 2)).copy_from(&ts);
        out.view_mut((nb, 0), (2, nb)).copy_from(&ts.transpose());
        out.view_mut((nb, nb), (2, 2)).copy_from(wheel);
        out
    };
    let k = coupled(k_body, &ks, &(&ks + &kt));
    let b = coupled(b_body, &bs, &bs);
    let n_extra = extra_e.map_or(0, |e| e.ncols());
    let mut e = DMatrix::zeros(nq, n_extra + 4);
    if let Some(x) = extra_e {
        e.view_mut((0, 0), (nq, n_extra)).copy_from(x);
    }
    e.view_mut((nb, n_extra), (2, 2)).copy_from(&kt);
    e.view_mut((0, n_extra + 2), (nb, 2)).copy_from(&(-t));
    e.view_mut((nb, n_extra + 2), (2, 2))
        .copy_from(&DMatrix::identity(2, 2));
    let mut m = DVector::zeros(nq);
    m.rows_mut(0, nb).copy_from(m_body);
    m[nb] = car.m_uf;
    m[nb + 1] = car.m_ur;
    MechanicalSystem { m, b, k, e }
}
