//! ISO 8608 random road profiles: the displacement PSD, seeded realizations and the Welch
//! self-check of a realization against its target.
//!
//! # The spectrum
//! ISO 8608:2016 describes a road by its one-sided displacement PSD in spatial frequency
//! `n` (cycles/m),
//!
//! ```text
//!   G_d(n) = G_d(n₀) (n/n₀)^(−w),   n₀ = 0.1 cycles/m,
//! ```
//!
//! with the waviness `w` (2 for the classes; measured roads 1.8–2.2) and the class
//! geometric means `G_d(n₀)` = 16, 64, 256, 1024, 4096, 16384, 65536, 262144 ×10⁻⁶ m³ for
//! classes A–H, each class spanning a factor 2 either side. Met at speed `v`, `f = v n` and
//! the time-frequency PSD is `S(f) = G_d(f/v)/v` [m²/Hz]. The band used throughout is
//! `n ∈ [0.011, 2.83]` cycles/m. The rear wheel follows the front one on the same track,
//! `w_r(t) = w_f(t − τ)`, `τ = (l_f + l_r)/v`.
//!
//! # Realizations
//! Harmonic superposition with random phases (Shinozuka & Jan 1972):
//!
//! ```text
//!   w_f(t) = Σ_k A_k cos(2π f_k t + φ_k),   A_k = √(2 S(f_k) Δf),   f_k = k Δf,
//!   w_r(t) = w_f(t − τ) = Σ_k A_k cos(2π f_k (t − τ) + φ_k),
//! ```
//!
//! over the harmonics `f_k` inside the band, `Δf = 1/T_p` where `T_p = N dt ≥` the record
//! length (`N` a power of two), `φ_k` independent and uniform on `[0, 2π)` from
//! [`SplitMix64`]. The sum is evaluated exactly at every sample by one inverse FFT of
//! length `N` (the harmonics are the DFT bins of the period `T_p`), and the rear profile
//! is the same sum at `t − τ` — phase factors `e^{−2πj f_k τ}`, no interpolation, any `τ`.
//!
//! Why this rather than filtered white noise: the amplitudes are deterministic, so the
//! realization's power in every frequency interval wider than `Δf` equals the target's by
//! construction (its periodogram over `T_p` *is* `S(f_k)` on the band and zero outside),
//! no shaping filter approximates `f^(−w)` for a non-integer `w`, the band edges are
//! sharp, and the exact rear delay costs nothing. The process is Gaussian only in the limit
//! of many harmonics (tens of thousands here) and periodic with period `T_p`, longer than
//! the record.
//!
//! # Self-check
//! [`psd_check`] estimates the PSD of a record by Welch's method (Welch 1967: Hann window,
//! 50 % overlap, segments of the largest power of two not above an eighth of the record)
//! and compares the estimated power with the target's in fractional-octave bands over the
//! part of the ISO band at least two Welch bins (the Hann main-lobe half width) inside its
//! edges: each band's power must agree within [`PSD_CHECK_TOLERANCE`] (tested on classes
//! A–H at 10–40 m/s with 400 s records, front and rear). The largest deviations sit in the
//! lowest band, where the Hann window's smoothing of the convex `f^(−w)` spectrum over ±2
//! bins biases the estimate upwards (≈ +10 % six bins from zero frequency); as the power is
//! concentrated there, the checked range's total power is held to 10 % in the test.

use super::fft::fft_in_place;
use super::{positive, RideError};
use crate::rng::SplitMix64;
use crate::sim::RoadProfile;
use num_complex::Complex64;
use std::f64::consts::PI;

/// Reference spatial frequency `n₀` of ISO 8608, cycles/m.
pub const N0: f64 = 0.1;
/// Default waviness `w` (the exponent of the ISO 8608 classes).
pub const DEFAULT_WAVINESS: f64 = 2.0;
/// Lower end of the ISO 8608 spatial band, cycles/m.
pub const BAND_N_MIN: f64 = 0.011;
/// Upper end of the ISO 8608 spatial band, cycles/m.
pub const BAND_N_MAX: f64 = 2.83;
/// Geometric mean `G_d(n₀)` of class A, m³; each further class is 4 times the previous.
pub const CLASS_A_GD_N0: f64 = 16e-6;
/// Largest FFT length of a realization (2²⁷ samples, 2 GiB of complex workspace would be
/// exceeded beyond it).
pub const MAX_REALIZATION_LEN: usize = 1 << 27;
/// Relative tolerance of [`psd_check`] on the power in each comparison band. The Welch
/// estimate of a record of 8 segments (15 with the overlap) has a relative standard error
/// of roughly `1/√(bins·segments)` per band; with at least [`PSD_CHECK_MIN_BINS`] bins per
/// band that is below 10 %, so 25 % is a ≥ 2.5σ bound.
pub const PSD_CHECK_TOLERANCE: f64 = 0.25;
/// Fewest Welch bins in one comparison band of [`psd_check`].
pub const PSD_CHECK_MIN_BINS: usize = 16;
/// Width of the comparison bands of [`psd_check`] (third octaves) unless widened to
/// [`PSD_CHECK_MIN_BINS`] bins.
pub const PSD_CHECK_BAND_RATIO: f64 = 1.259_921_049_894_873_2;
/// Shortest Welch segment accepted by [`psd_check`], samples.
pub const MIN_WELCH_SEGMENT: usize = 256;

/// ISO 8608 road classes A (very good) to H (very poor).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum RoadClass {
    /// `G_d(n₀) = 16·10⁻⁶ m³`.
    A,
    /// `64·10⁻⁶ m³`.
    B,
    /// `256·10⁻⁶ m³`.
    C,
    /// `1024·10⁻⁶ m³`.
    D,
    /// `4096·10⁻⁶ m³`.
    E,
    /// `16384·10⁻⁶ m³`.
    F,
    /// `65536·10⁻⁶ m³`.
    G,
    /// `262144·10⁻⁶ m³`.
    H,
}

impl RoadClass {
    /// Every class, A to H.
    pub const ALL: [RoadClass; 8] = [
        RoadClass::A,
        RoadClass::B,
        RoadClass::C,
        RoadClass::D,
        RoadClass::E,
        RoadClass::F,
        RoadClass::G,
        RoadClass::H,
    ];

    /// The class letter.
    pub fn name(self) -> &'static str {
        ["A", "B", "C", "D", "E", "F", "G", "H"][self as usize]
    }

    /// The class geometric mean `G_d(n₀) = 16·10⁻⁶ · 4^i` m³ (`i = 0` for A).
    pub fn gd_n0(self) -> f64 {
        CLASS_A_GD_N0 * 4f64.powi(self as i32)
    }

    /// The class named by one letter `A`–`H` (either case).
    ///
    /// # Errors
    /// [`RideError::UnknownClass`] for anything else.
    pub fn parse(name: &str) -> Result<Self, RideError> {
        Self::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(name.trim()))
            .ok_or_else(|| RideError::UnknownClass(name.to_string()))
    }
}

impl std::str::FromStr for RoadClass {
    type Err = RideError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

/// A validated ISO 8608 road met at a constant speed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RoadSpec {
    /// The class, if the road was given by one.
    pub class: Option<RoadClass>,
    /// `G_d(n₀)`, m³.
    pub gd_n0: f64,
    /// Waviness `w`.
    pub waviness: f64,
    /// Vehicle speed `v`, m/s.
    pub speed: f64,
}

impl RoadSpec {
    /// The road of `class` with the default waviness, at `speed`.
    ///
    /// # Errors
    /// [`RideError::InvalidParameter`] unless `speed` is finite and positive.
    pub fn from_class(class: RoadClass, speed: f64) -> Result<Self, RideError> {
        Ok(Self {
            class: Some(class),
            ..Self::new(class.gd_n0(), DEFAULT_WAVINESS, speed)?
        })
    }

    /// A road with a given `G_d(n₀)` [m³] and waviness at `speed` [m/s].
    ///
    /// # Errors
    /// [`RideError::InvalidParameter`] unless the three values are finite and positive.
    pub fn new(gd_n0: f64, waviness: f64, speed: f64) -> Result<Self, RideError> {
        Ok(Self {
            class: None,
            gd_n0: positive("gd_n0", gd_n0)?,
            waviness: positive("waviness", waviness)?,
            speed: positive("speed", speed)?,
        })
    }

    /// Spatial displacement PSD `G_d(n)`, m³ (m² per cycle/m).
    pub fn spatial_psd(&self, n: f64) -> f64 {
        self.gd_n0 * (n / N0).powf(-self.waviness)
    }

    /// Time-frequency PSD `S(f) = G_d(f/v)/v`, m²/Hz (one-sided, `f` in Hz).
    pub fn psd(&self, f: f64) -> f64 {
        self.spatial_psd(f / self.speed) / self.speed
    }

    /// The band `[0.011 v, 2.83 v]` in Hz.
    pub fn band_hz(&self) -> (f64, f64) {
        (BAND_N_MIN * self.speed, BAND_N_MAX * self.speed)
    }

    /// Rear-wheel delay `τ = wheelbase / v`, s.
    pub fn wheelbase_delay(&self, wheelbase: f64) -> f64 {
        wheelbase / self.speed
    }

    /// Mean square road displacement over the band, `∫ G_d(n) dn`, m² (in closed form).
    pub fn mean_square(&self) -> f64 {
        let (a, b) = (BAND_N_MIN, BAND_N_MAX);
        let w = self.waviness;
        let c = self.gd_n0 * N0.powf(w);
        if (w - 1.0).abs() < 1e-12 {
            c * (b / a).ln()
        } else {
            c * (b.powf(1.0 - w) - a.powf(1.0 - w)) / (1.0 - w)
        }
    }
}

/// A seeded realization of `road` under both wheels (`wheelbase = l_f + l_r` in m) at
/// `t_k = k dt`, `k = 0 … round(duration/dt)`, by harmonic superposition (module docs):
/// front and rear displacements and their exact time derivatives, rear delay
/// `wheelbase / v` applied exactly. The same seed gives the same record, bit for bit.
///
/// # Errors
/// [`RideError::InvalidParameter`] unless `dt`, `duration` are finite and positive,
/// `wheelbase` finite and `≥ 0`, and the record fits [`MAX_REALIZATION_LEN`];
/// [`RideError::Aliasing`] if `1/(2 dt)` does not lie above the top of the band.
pub fn realize(
    road: &RoadSpec,
    wheelbase: f64,
    dt: f64,
    duration: f64,
    seed: u64,
) -> Result<RoadProfile, RideError> {
    positive("dt", dt)?;
    positive("duration", duration)?;
    if !(wheelbase.is_finite() && wheelbase >= 0.0) {
        return Err(RideError::InvalidParameter {
            name: "wheelbase",
            expected: "finite and >= 0",
            value: wheelbase,
        });
    }
    let (f_lo, f_hi) = road.band_hz();
    let nyquist = 0.5 / dt;
    if f_hi >= nyquist {
        return Err(RideError::Aliasing {
            dt,
            f_max: f_hi,
            nyquist,
        });
    }
    let steps_f = (duration / dt).round() + 1.0;
    if steps_f > MAX_REALIZATION_LEN as f64 {
        return Err(RideError::InvalidParameter {
            name: "duration / dt",
            expected: "at most 2^27 samples",
            value: steps_f,
        });
    }
    let steps = steps_f as usize;
    let n = steps.next_power_of_two().max(2);
    let period = n as f64 * dt;
    let delay = road.wheelbase_delay(wheelbase);
    let k_lo = ((f_lo * period).ceil() as usize).max(1);
    let k_hi = ((f_hi * period).floor() as usize).min(n / 2 - 1);
    let zero = Complex64::new(0.0, 0.0);
    let mut spectra = vec![vec![zero; n]; 4];
    let mut rng = SplitMix64::new(seed);
    for k in k_lo..=k_hi {
        let f = k as f64 / period;
        let amplitude = (2.0 * road.psd(f) / period).sqrt();
        let phase = 2.0 * PI * rng.uniform();
        let front = Complex64::from_polar(amplitude, phase);
        let rear = front * Complex64::from_polar(1.0, -2.0 * PI * f * delay);
        let rate = Complex64::new(0.0, 2.0 * PI * f);
        for (s, v) in spectra
            .iter_mut()
            .zip([front, rear, front * rate, rear * rate])
        {
            s[k] = v;
        }
    }
    let mut signals = spectra.into_iter().map(|mut x| {
        fft_in_place(&mut x, 1.0);
        x.iter().take(steps).map(|v| v.re).collect::<Vec<f64>>()
    });
    let mut next = || signals.next().unwrap_or_default();
    let (front, rear, front_rate, rear_rate) = (next(), next(), next(), next());
    Ok(RoadProfile {
        time: (0..steps).map(|k| k as f64 * dt).collect(),
        front,
        rear,
        front_rate,
        rear_rate,
        rear_delay: delay,
    })
}

/// A Welch PSD estimate (one-sided, units² per Hz).
#[derive(Debug, Clone, PartialEq)]
pub struct Welch {
    /// Bin frequencies `m/(L dt)`, `m = 0 … L/2`, Hz.
    pub freq: Vec<f64>,
    /// Estimated PSD at each bin.
    pub psd: Vec<f64>,
    /// Bin spacing `1/(L dt)`, Hz.
    pub resolution: f64,
    /// Number of segments averaged.
    pub segments: usize,
}

/// Welch's estimate of the one-sided PSD of `x` sampled every `dt`: Hann-windowed segments
/// of `segment` samples (a power of two) with 50 % overlap,
///
/// ```text
///   P(f_m) = c_m dt / (Σ_j h_j²) · mean over segments |Σ_j h_j x_j e^{−2πj jm/L}|²,
/// ```
///
/// `c_m = 2` except at `m = 0` and `m = L/2` (`c = 1`), so that `Σ_m P(f_m)/(L dt)` is the
/// mean square of the record.
///
/// # Errors
/// [`RideError::InvalidParameter`] unless `dt > 0` and `segment` is a power of two `≥ 2`;
/// [`RideError::ShortRecord`] if `x` is shorter than one segment.
pub fn welch(x: &[f64], dt: f64, segment: usize) -> Result<Welch, RideError> {
    positive("dt", dt)?;
    if segment < 2 || !segment.is_power_of_two() {
        return Err(RideError::InvalidParameter {
            name: "segment",
            expected: "a power of two >= 2",
            value: segment as f64,
        });
    }
    if x.len() < segment {
        return Err(RideError::ShortRecord {
            len: x.len(),
            needed: segment,
        });
    }
    let hann: Vec<f64> = (0..segment)
        .map(|j| 0.5 - 0.5 * (2.0 * PI * j as f64 / segment as f64).cos())
        .collect();
    let energy: f64 = hann.iter().map(|h| h * h).sum();
    let step = segment / 2;
    let count = (x.len() - segment) / step + 1;
    let half = segment / 2;
    let mut acc = vec![0.0; half + 1];
    let mut buf = vec![Complex64::new(0.0, 0.0); segment];
    for s in 0..count {
        let chunk = &x[s * step..s * step + segment];
        for ((b, v), h) in buf.iter_mut().zip(chunk).zip(&hann) {
            *b = Complex64::new(v * h, 0.0);
        }
        fft_in_place(&mut buf, -1.0);
        for (a, b) in acc.iter_mut().zip(&buf) {
            *a += b.norm_sqr();
        }
    }
    let resolution = 1.0 / (segment as f64 * dt);
    let psd = acc
        .iter()
        .enumerate()
        .map(|(m, a)| {
            let c = if m == 0 || m == half { 1.0 } else { 2.0 };
            c * dt * a / (energy * count as f64)
        })
        .collect();
    Ok(Welch {
        freq: (0..=half).map(|m| m as f64 * resolution).collect(),
        psd,
        resolution,
        segments: count,
    })
}

/// One comparison band of [`psd_check`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PsdBand {
    /// Lowest bin frequency in the band, Hz.
    pub f_lo: f64,
    /// Highest bin frequency in the band, Hz.
    pub f_hi: f64,
    /// Target power `Σ S(f_m) Δf` over the band's bins, m².
    pub target: f64,
    /// Estimated power `Σ P(f_m) Δf`, m².
    pub estimate: f64,
}

/// Result of [`psd_check`]: the Welch estimate, the band-wise comparison and the verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct PsdCheck {
    /// The Welch estimate of the record.
    pub welch: Welch,
    /// The comparison bands, low to high.
    pub bands: Vec<PsdBand>,
    /// `max |estimate/target − 1|` over the bands.
    pub max_rel_error: f64,
    /// Estimated over target power on the whole checked range.
    pub total_ratio: f64,
    /// The tolerance applied, [`PSD_CHECK_TOLERANCE`].
    pub tolerance: f64,
    /// `max_rel_error ≤ tolerance`.
    pub passed: bool,
}

/// Welch estimate of the record `x` (sampled every `dt`) against the road's target PSD
/// (module docs, "Self-check"). A failed comparison is a verdict (`passed = false`), not an
/// error.
///
/// # Errors
/// [`RideError::ShortRecord`] if the record holds fewer than 8 segments of
/// [`MIN_WELCH_SEGMENT`] samples or the checked range holds no band;
/// [`RideError::InvalidParameter`] for a bad `dt`.
pub fn psd_check(x: &[f64], dt: f64, road: &RoadSpec) -> Result<PsdCheck, RideError> {
    let needed = 8 * MIN_WELCH_SEGMENT;
    if x.len() < needed {
        return Err(RideError::ShortRecord {
            len: x.len(),
            needed,
        });
    }
    let segment = 1usize << (x.len() / 8).ilog2();
    let est = welch(x, dt, segment)?;
    let (f_lo, f_hi) = road.band_hz();
    let margin = 2.0 * est.resolution;
    let bins: Vec<usize> = (0..est.freq.len())
        .filter(|&m| est.freq[m] - margin >= f_lo && est.freq[m] + margin <= f_hi)
        .collect();
    let mut bands = Vec::new();
    let mut i = 0;
    while i < bins.len() {
        let start = est.freq[bins[i]];
        let mut j = i;
        while j < bins.len()
            && (j - i < PSD_CHECK_MIN_BINS || est.freq[bins[j]] < start * PSD_CHECK_BAND_RATIO)
        {
            j += 1;
        }
        if j - i < PSD_CHECK_MIN_BINS {
            if let Some(last) = bands.last_mut() {
                extend_band(last, &est, road, &bins[i..j]);
            }
            break;
        }
        let mut band = PsdBand {
            f_lo: start,
            f_hi: start,
            target: 0.0,
            estimate: 0.0,
        };
        extend_band(&mut band, &est, road, &bins[i..j]);
        bands.push(band);
        i = j;
    }
    if bands.is_empty() {
        return Err(RideError::ShortRecord {
            len: x.len(),
            needed: 8 * needed,
        });
    }
    let max_rel_error = bands
        .iter()
        .map(|b| (b.estimate / b.target - 1.0).abs())
        .fold(0.0, f64::max);
    let total_ratio =
        bands.iter().map(|b| b.estimate).sum::<f64>() / bands.iter().map(|b| b.target).sum::<f64>();
    Ok(PsdCheck {
        welch: est,
        bands,
        max_rel_error,
        total_ratio,
        tolerance: PSD_CHECK_TOLERANCE,
        passed: max_rel_error <= PSD_CHECK_TOLERANCE,
    })
}

fn extend_band(band: &mut PsdBand, est: &Welch, road: &RoadSpec, bins: &[usize]) {
    for &m in bins {
        band.f_hi = est.freq[m];
        band.target += road.psd(est.freq[m]) * est.resolution;
        band.estimate += est.psd[m] * est.resolution;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_and_parsing() {
        assert_eq!(RoadClass::C.gd_n0(), 256e-6);
        assert_eq!(RoadClass::H.gd_n0(), 262_144e-6);
        assert_eq!(RoadClass::parse("c").unwrap(), RoadClass::C);
        assert!(matches!(
            RoadClass::parse("Z"),
            Err(RideError::UnknownClass(_))
        ));
        assert!(RoadSpec::from_class(RoadClass::A, 0.0).is_err());
        assert!(RoadSpec::from_class(RoadClass::A, -3.0).is_err());
        assert!(RoadSpec::new(f64::NAN, 2.0, 20.0).is_err());
    }

    #[test]
    fn time_psd_integrates_to_the_spatial_mean_square() {
        let road = RoadSpec::from_class(RoadClass::C, 20.0).unwrap();
        let (a, b) = road.band_hz();
        // Trapezoid in log f against the closed form.
        let k = 200_000;
        let mut sum = 0.0;
        for i in 0..k {
            let (u0, u1) = (
                a.ln() + (b / a).ln() * i as f64 / k as f64,
                a.ln() + (b / a).ln() * (i + 1) as f64 / k as f64,
            );
            let g = |u: f64| road.psd(u.exp()) * u.exp();
            sum += 0.5 * (g(u0) + g(u1)) * (u1 - u0);
        }
        assert!((sum / road.mean_square() - 1.0).abs() < 1e-8);
    }

    #[test]
    fn realization_is_deterministic_and_rear_is_the_delayed_front() {
        let road = RoadSpec::from_class(RoadClass::C, 20.0).unwrap();
        let dt = 1e-3;
        let a = realize(&road, 2.78, dt, 10.0, 7).unwrap();
        let b = realize(&road, 2.78, dt, 10.0, 7).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.front, realize(&road, 2.78, dt, 10.0, 8).unwrap().front);
        // With a delay of a whole number of steps the rear record is the front one shifted.
        let shift = 139;
        let c = realize(&road, shift as f64 * dt * 20.0, dt, 10.0, 7).unwrap();
        let err = (shift..c.len())
            .map(|k| (c.rear[k] - c.front[k - shift]).abs())
            .fold(0.0, f64::max);
        let scale = c.front.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(err < 1e-12 * scale.max(1.0), "err = {err:e}");
    }

    #[test]
    fn aliasing_and_bad_inputs_are_errors() {
        let road = RoadSpec::from_class(RoadClass::C, 40.0).unwrap();
        assert!(matches!(
            realize(&road, 2.78, 0.01, 10.0, 1),
            Err(RideError::Aliasing { .. })
        ));
        assert!(realize(&road, -1.0, 1e-3, 10.0, 1).is_err());
        assert!(realize(&road, 2.78, 1e-3, 0.0, 1).is_err());
        assert!(psd_check(&[0.0; 100], 1e-3, &road).is_err());
    }

    /// ISO 8608 self-check: for every class A–H at 10, 20, 30 and 40 m/s a 400 s record
    /// (front and rear) matches its target PSD within the stated tolerance in every band.
    #[test]
    fn welch_estimate_matches_the_target_for_every_class_and_speed() {
        for (i, class) in RoadClass::ALL.into_iter().enumerate() {
            for speed in [10.0, 20.0, 30.0, 40.0] {
                let road = RoadSpec::from_class(class, speed).unwrap();
                let dt = 0.25 / road.band_hz().1;
                let p = realize(&road, 2.78, dt, 400.0, 100 + i as u64).unwrap();
                for x in [&p.front, &p.rear] {
                    let check = psd_check(x, dt, &road).unwrap();
                    assert!(
                        check.passed,
                        "class {} at {speed} m/s: max error {:.3}",
                        class.name(),
                        check.max_rel_error
                    );
                    assert!((check.total_ratio - 1.0).abs() < 0.10);
                }
            }
        }
    }
}
