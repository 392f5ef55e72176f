//! In-place radix-2 complex FFT (Cooley & Tukey 1965), for the road realizations and the
//! Welch estimate. Lengths are powers of two; twiddles are computed directly per stage
//! (`e^{±2πj k/len}` by `sin_cos`), not by recurrence, so the rounding error grows as
//! `O(ε log N)`.

use num_complex::Complex64;
use std::f64::consts::PI;

/// `X[k] = Σ_j x[j] e^{sign·2πj jk/N}` in place, `sign = −1` (forward) or `+1` (inverse,
/// unnormalized). `x.len()` must be a power of two (checked by the callers).
pub(crate) fn fft_in_place(x: &mut [Complex64], sign: f64) {
    let n = x.len();
    debug_assert!(n.is_power_of_two());
    if n < 2 {
        return;
    }
    let bits = n.trailing_zeros();
    for i in 0..n {
        let j = i.reverse_bits() >> (usize::BITS - bits);
        if j > i {
            x.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let half = len / 2;
        let twiddles: Vec<Complex64> = (0..half)
            .map(|k| {
                let (s, c) = (sign * 2.0 * PI * k as f64 / len as f64).sin_cos();
                Complex64::new(c, s)
            })
            .collect();
        for start in (0..n).step_by(len) {
            for (k, w) in twiddles.iter().enumerate() {
                let a = x[start + k];
                let b = x[start + k + half] * w;
                x[start + k] = a + b;
                x[start + k + half] = a - b;
            }
        }
        len *= 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_direct_dft() {
        let n = 64;
        let x: Vec<Complex64> = (0..n)
            .map(|j| Complex64::new((j as f64 * 0.37).sin(), (j as f64 * 1.3).cos()))
            .collect();
        let mut y = x.clone();
        fft_in_place(&mut y, -1.0);
        for (k, yk) in y.iter().enumerate() {
            let direct: Complex64 = x
                .iter()
                .enumerate()
                .map(|(j, v)| v * Complex64::from_polar(1.0, -2.0 * PI * (j * k) as f64 / n as f64))
                .sum();
            assert!((yk - direct).norm() < 1e-12, "k={k}");
        }
        fft_in_place(&mut y, 1.0);
        for (a, b) in y.iter().zip(&x) {
            assert!((a / n as f64 - b).norm() < 1e-14);
        }
    }
}
