//! Seeded random test data, one set for the unit tests (`crate::testkit`) and the
//! integration tests (`suspmu::testkit`). Not part of the tool's interface.
//!
//! Every generator draws from a [`SplitMix64`] stream, so a seed gives the same data on
//! every platform. Entries are standard normal unless said otherwise; matrices are filled
//! column by column (`nalgebra`'s `from_fn` order), which fixes the stream of each
//! generator:
//!
//! - [`normal_matrix`], [`complex_matrix`]: dense Gaussian matrices (`re` then `im` per
//!   entry for the complex one);
//! - [`shift_stable`]: `A − (α(A) + margin) I`, `α` the spectral abscissa, so that every
//!   eigenvalue has real part `≤ −margin`;
//! - [`stable_system`], [`random_stable`]: `(A, B, C, D)` with such an `A`;
//! - [`dissipative_system`]: `A = s (S − M Mᵀ / n − 0.1 I)` with `S` skew, stable with a
//!   negative definite symmetric part at every scale `s`;
//! - [`random_plant`]: a generalized plant with channel counts `(m1, m2, p1, p2)`.

use crate::lti::{CMatrix, StateSpace};
use crate::rng::SplitMix64;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// A `rows × cols` matrix of independent standard normal entries.
pub fn normal_matrix(r: &mut SplitMix64, rows: usize, cols: usize) -> DMatrix<f64> {
    DMatrix::from_fn(rows, cols, |_, _| r.normal())
}

/// The generalized plant's `A` of a notched-weight μ design on which the EISPACK-style
/// iteration of [`crate::linalg::eigenvalues`] stalls (`tests/data/linalg/README.md`).
pub fn notched_closed_loop_n34() -> DMatrix<f64> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/linalg/notched_closed_loop_n34.json"
    );
    let rows: Vec<Vec<f64>> =
        serde_json::from_str(&std::fs::read_to_string(path).expect("test data"))
            .expect("rows of numbers");
    DMatrix::from_fn(rows.len(), rows.len(), |i, j| rows[i][j])
}

/// A `rows × cols` complex matrix with independent standard normal real and imaginary
/// parts.
pub fn complex_matrix(r: &mut SplitMix64, rows: usize, cols: usize) -> CMatrix {
    CMatrix::from_fn(rows, cols, |_, _| Complex64::new(r.normal(), r.normal()))
}

/// `A − (α(A) + margin) I` with `α(A)` the largest real part of the eigenvalues of the
/// square `a`: its spectral abscissa is `−margin`.
pub fn shift_stable(mut a: DMatrix<f64>, margin: f64) -> DMatrix<f64> {
    let shift = a
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::MIN, f64::max);
    for i in 0..a.nrows() {
        a[(i, i)] -= shift + margin;
    }
    a
}

/// A stable system with `n` states, `m` inputs and `p` outputs drawn from `r`: `A` Gaussian
/// shifted to the spectral abscissa `−margin` ([`shift_stable`]), `B`, `C` Gaussian and
/// `D` Gaussian times `d_scale`.
pub fn stable_system(
    r: &mut SplitMix64,
    n: usize,
    m: usize,
    p: usize,
    margin: f64,
    d_scale: f64,
) -> StateSpace {
    let a = shift_stable(normal_matrix(r, n, n), margin);
    let b = normal_matrix(r, n, m);
    let c = normal_matrix(r, p, n);
    let d = DMatrix::from_fn(p, m, |_, _| d_scale * r.normal());
    StateSpace::new(a, b, c, d).expect("consistent dimensions")
}

/// The stable system of seed `seed` ([`stable_system`] with spectral abscissa `−0.5` and a
/// Gaussian `D`): the kit's "a random stable system".
pub fn random_stable(seed: u64, n: usize, m: usize, p: usize) -> StateSpace {
    stable_system(&mut SplitMix64::new(seed), n, m, p, 0.5, 1.0)
}

/// A system with `A = scale (S − M Mᵀ / n − 0.1 I)`, `S = G − Gᵀ` skew and `G`, `M`
/// Gaussian: the symmetric part of `A / scale` is at most `−0.1 I`, so every eigenvalue
/// has real part `≤ −0.1 scale`, while the skew part spreads the imaginary parts.
/// `B`, `C`, `D` Gaussian.
pub fn dissipative_system(seed: u64, n: usize, m: usize, p: usize, scale: f64) -> StateSpace {
    let mut r = SplitMix64::new(seed);
    let g = normal_matrix(&mut r, n, n);
    let mm = normal_matrix(&mut r, n, n);
    let skew = &g - g.transpose();
    let a = (skew - &mm * mm.transpose() / n as f64 - DMatrix::identity(n, n) * 0.1) * scale;
    let b = normal_matrix(&mut r, n, m);
    let c = normal_matrix(&mut r, p, n);
    let d = normal_matrix(&mut r, p, m);
    StateSpace::new(a, b, c, d).expect("consistent dimensions")
}

/// A generalized plant with `n` states, inputs `[w; u]` (`m1` disturbances, `m2` controls)
/// and outputs `[z; y]` (`p1` performance outputs, `p2` measurements), all Gaussian and in
/// general unstable: `D12` and `D21` Gaussian, `D11` half a Gaussian if `d11` (else 0),
/// `D22` Gaussian if `d22` (else 0).
pub fn random_plant(
    seed: u64,
    n: usize,
    (m1, m2, p1, p2): (usize, usize, usize, usize),
    d11: bool,
    d22: bool,
) -> StateSpace {
    let mut r = SplitMix64::new(seed);
    let a = normal_matrix(&mut r, n, n);
    let b = normal_matrix(&mut r, n, m1 + m2);
    let c = normal_matrix(&mut r, p1 + p2, n);
    let mut d = DMatrix::zeros(p1 + p2, m1 + m2);
    d.view_mut((0, m1), (p1, m2))
        .copy_from(&normal_matrix(&mut r, p1, m2));
    d.view_mut((p1, 0), (p2, m1))
        .copy_from(&normal_matrix(&mut r, p2, m1));
    if d11 {
        d.view_mut((0, 0), (p1, m1))
            .copy_from(&(normal_matrix(&mut r, p1, m1) * 0.5));
    }
    if d22 {
        d.view_mut((p1, m1), (p2, m2))
            .copy_from(&normal_matrix(&mut r, p2, m2));
    }
    StateSpace::new(a, b, c, d).expect("consistent dimensions")
}
