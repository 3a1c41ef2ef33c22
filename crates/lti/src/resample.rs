//! Low-pass and decimate a record for identification: a zero-phase anti-alias filter, then
//! every `k`-th sample.
//!
//! The filter is a windowed sinc (Blackman window, `2 M + 1` taps with `M = 20 k`), cut off
//! at [`CUTOFF`] of the new Nyquist frequency and applied centred, so it shifts no phase
//! (the identified damping and mode shapes are not distorted by it) and attenuates what
//! would alias by about 70 dB. The record's ends are extended by odd reflection (`2 x_0 -
//! x_i`), which keeps the level and slope there instead of a step to zero.

use std::f64::consts::PI;

/// The filter's cut-off as a fraction of the new Nyquist frequency.
pub const CUTOFF: f64 = 0.8;

/// Why a record cannot be decimated.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ResampleError {
    /// The new rate does not divide the sample rate.
    #[error("{target} Hz does not divide the sample rate {rate} Hz into a whole factor (it can be {}); resample to one of those", divisors(*.rate))]
    NotAFactor {
        /// Asked for, Hz.
        target: f64,
        /// The record's, Hz.
        rate: f64,
    },
    /// The new rate is not below the sample rate, or not a positive number.
    #[error("{target} Hz is not a rate between 0 and the sample rate {rate} Hz")]
    OutOfRange {
        /// Asked for, Hz.
        target: f64,
        /// The record's, Hz.
        rate: f64,
    },
    /// Too few samples are left.
    #[error("decimating {samples} samples by {factor} leaves {} samples, too few to identify from", .samples / .factor)]
    TooShort {
        /// Samples.
        samples: usize,
        /// Factor.
        factor: usize,
    },
}

fn divisors(rate: f64) -> String {
    let r = rate.round() as usize;
    let list: Vec<String> = (2..=r.min(1000))
        .filter(|k| r % k == 0 && ((rate / *k as f64) - (r / k) as f64).abs() < 1e-9)
        .take(6)
        .map(|k| format!("{} Hz", r / k))
        .collect();
    if list.is_empty() {
        "none".into()
    } else {
        list.join(", ")
    }
}

/// The whole factor `k` that takes a record sampled every `dt` seconds to `target` Hz.
pub fn factor(dt: f64, target: f64) -> Result<usize, ResampleError> {
    let rate = 1.0 / dt;
    if !(target.is_finite() && target > 0.0 && target < rate) {
        return Err(ResampleError::OutOfRange { target, rate });
    }
    let k = (rate / target).round();
    if ((rate / target) - k).abs() > 1e-6 * k {
        return Err(ResampleError::NotAFactor { target, rate });
    }
    Ok(k as usize)
}

/// The filter's taps (`2 M + 1`, summing to 1) for decimation by `k`.
pub fn taps(k: usize) -> Vec<f64> {
    let m = 20 * k as i64;
    let wc = PI * CUTOFF / k as f64;
    let len = (2 * m + 1) as f64;
    let mut h: Vec<f64> = (-m..=m)
        .map(|i| {
            let x = i as f64;
            let sinc = if i == 0 {
                wc / PI
            } else {
                (wc * x).sin() / (PI * x)
            };
            let w = 2.0 * PI * (x + m as f64) / (len - 1.0);
            let blackman = 0.42 - 0.5 * w.cos() + 0.08 * (2.0 * w).cos();
            sinc * blackman
        })
        .collect();
    let sum: f64 = h.iter().sum();
    for v in &mut h {
        *v /= sum;
    }
    h
}

/// `x` low-passed (zero phase) and decimated by `k`: samples `0, k, 2k, ...` of the
/// filtered record (`ceil(N / k)` values). `k = 1` returns `x`.
pub fn decimate(x: &[f64], k: usize) -> Vec<f64> {
    if k <= 1 || x.is_empty() {
        return x.to_vec();
    }
    let h = taps(k);
    let m = (h.len() / 2) as i64;
    let n = x.len() as i64;
    // Odd reflection about the ends (repeated for records shorter than the filter).
    let at = |i: i64| -> f64 {
        let mut i = i;
        let mut sign_base = (0.0, 1.0);
        loop {
            if i < 0 {
                // 2 x_0 - x_(-i)
                sign_base = (sign_base.0 + sign_base.1 * 2.0 * x[0], -sign_base.1);
                i = -i;
            } else if i >= n {
                sign_base = (
                    sign_base.0 + sign_base.1 * 2.0 * x[(n - 1) as usize],
                    -sign_base.1,
                );
                i = 2 * (n - 1) - i;
            } else {
                return sign_base.0 + sign_base.1 * x[i as usize];
            }
        }
    };
    (0..n)
        .step_by(k)
        .map(|j| {
            if j - m >= 0 && j + m < n {
                let w = &x[(j - m) as usize..=(j + m) as usize];
                h.iter().zip(w).map(|(a, b)| a * b).sum()
            } else {
                h.iter()
                    .enumerate()
                    .map(|(t, a)| a * at(j - m + t as i64))
                    .sum()
            }
        })
        .collect()
}

/// The share of `x`'s energy (its mean removed) that the anti-alias filter of decimation by
/// `k` keeps: `k` times the energy of the decimated record over the record's. The filtered
/// record holds nothing above the new Nyquist frequency, so its every `k`-th sample carries
/// `1 / k` of its energy. `1` for `k = 1` or a constant record.
pub fn kept_energy(x: &[f64], k: usize) -> f64 {
    if k <= 1 || x.is_empty() {
        return 1.0;
    }
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let centred: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let total: f64 = centred.iter().map(|v| v * v).sum();
    if total <= 0.0 || !total.is_finite() {
        return 1.0;
    }
    let kept: f64 = decimate(&centred, k).iter().map(|v| v * v).sum();
    k as f64 * kept / total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gain of the taps at `f` (cycles per sample).
    fn gain(h: &[f64], f: f64) -> f64 {
        let m = (h.len() / 2) as f64;
        let (mut re, mut im) = (0.0, 0.0);
        for (i, a) in h.iter().enumerate() {
            let p = 2.0 * PI * f * (i as f64 - m);
            re += a * p.cos();
            im += a * p.sin();
        }
        (re * re + im * im).sqrt()
    }

    #[test]
    fn passes_the_band_and_stops_what_would_alias() {
        for k in [2, 4, 5, 8] {
            let h = taps(k);
            let nyq = 0.5 / k as f64;
            assert!((gain(&h, 0.0) - 1.0).abs() < 1e-12);
            // Flat to 60% of the new Nyquist, 70 dB down from it on.
            for f in [0.1, 0.3, 0.6].map(|r| r * nyq) {
                assert!(
                    (gain(&h, f) - 1.0).abs() < 2e-3,
                    "k {k} f {f}: {}",
                    gain(&h, f)
                );
            }
            // Up to the original Nyquist frequency (0.5 cycles per sample).
            for f in [1.0, 1.3, 2.0, 3.5]
                .map(|r| r * nyq)
                .into_iter()
                .filter(|&f| f <= 0.5)
            {
                assert!(gain(&h, f) < 3e-4, "k {k} f {f}: {}", gain(&h, f));
            }
        }
    }

    #[test]
    fn a_sine_in_band_keeps_its_amplitude_and_phase_and_one_above_is_removed() {
        let (n, k) = (4000, 4);
        let f_in = 0.05; // cycles per sample: 40% of the new Nyquist (0.125)
        let f_out = 0.3; // beyond the new Nyquist
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64;
                (2.0 * PI * f_in * t + 0.4).sin() + 0.5 * (2.0 * PI * f_out * t).sin()
            })
            .collect();
        let d = decimate(&x, k);
        assert_eq!(d.len(), n / k);
        // Away from the ends: the in-band sine alone, in phase (zero-phase filter).
        for (j, v) in d.iter().enumerate().skip(50).take(d.len() - 100) {
            let t = (j * k) as f64;
            let want = (2.0 * PI * f_in * t + 0.4).sin();
            assert!((v - want).abs() < 2e-3, "sample {j}: {v} against {want}");
        }
        // At the ends the reflection keeps it close.
        assert!((d[0] - 0.4f64.sin()).abs() < 0.05, "{}", d[0]);
        assert_eq!(decimate(&x, 1), x);
    }

    #[test]
    fn kept_energy_is_the_share_below_the_cut_off() {
        // Two sines (cycles per sample): 0.03 of energy 1/2, 0.2 of energy 1/8 (amplitude
        // 0.5), plus an offset that does not count.
        let n = 20_000;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64;
                3.0 + (2.0 * PI * 0.03 * t).sin() + 0.5 * (2.0 * PI * 0.2 * t).sin()
            })
            .collect();
        // k = 2: the cut-off is at 0.2 (80% of 0.25): the boundary, not tested. k = 4 (cut-off
        // 0.1) keeps the slow sine only: 0.5 / 0.625 = 0.8; k = 20 (0.02) keeps neither.
        assert!(
            (kept_energy(&x, 4) - 0.8).abs() < 2e-3,
            "{}",
            kept_energy(&x, 4)
        );
        assert!(kept_energy(&x, 20) < 1e-3, "{}", kept_energy(&x, 20));
        assert_eq!(kept_energy(&x, 1), 1.0);
        let slow: Vec<f64> = (0..n).map(|i| (2.0 * PI * 0.01 * i as f64).cos()).collect();
        assert!((kept_energy(&slow, 8) - 1.0).abs() < 2e-3);
        assert_eq!(kept_energy(&[2.0; 50], 4), 1.0);
    }

    #[test]
    fn factors_and_their_errors() {
        assert_eq!(factor(0.005, 50.0), Ok(4));
        assert_eq!(factor(0.01, 50.0), Ok(2));
        let e = factor(0.005, 60.0).unwrap_err();
        assert!(e.to_string().contains("100 Hz, 50 Hz, 40 Hz"), "{e}");
        assert!(matches!(
            factor(0.005, 300.0),
            Err(ResampleError::OutOfRange { .. })
        ));
        assert!(matches!(
            factor(0.005, f64::NAN),
            Err(ResampleError::OutOfRange { .. })
        ));
    }
}
