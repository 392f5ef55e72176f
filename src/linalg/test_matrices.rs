//! Seeded random test matrices shared by the kernel tests.

use super::schur::RealSchur;
use crate::rng::SplitMix64;
use nalgebra::DMatrix;

/// An `n × m` matrix of independent standard normal entries.
pub(super) fn random(r: &mut SplitMix64, n: usize, m: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n, m, |_, _| r.normal())
}

/// A random `n × n` matrix shifted so that its spectral abscissa is `−0.5`.
pub(super) fn stable(r: &mut SplitMix64, n: usize) -> DMatrix<f64> {
    let a = random(r, n, n);
    let shift = RealSchur::new(&a)
        .unwrap()
        .eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max);
    a - DMatrix::identity(n, n) * (shift + 0.5)
}
