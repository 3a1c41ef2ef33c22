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

/// How far from a whole number `rate / target` may be: the rate of time stamps rounded to a
/// few decimals (120.0048 Hz for steps written as 0.008333 s) still divides by its factors.
pub const FACTOR_TOLERANCE: f64 = 1e-3;

fn divisors(rate: f64) -> String {
    let r = rate.round() as usize;
    let list: Vec<String> = (2..=r.min(1000))
        .filter(|k| r % k == 0)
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
    if k < 1.0 || ((rate / target) - k).abs() > FACTOR_TOLERANCE * k {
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

/// Decimation by `k` sample by sample, at constant memory: the same taps as [`decimate`],
/// applied as each sample arrives, so the value for sample `c` comes out when sample
/// `c + M` is in (`M = 20 k`, [`Decimator::delay`]). Every `k`-th sample (`c = 0, k, 2k,
/// ...`, once its whole window is in: `c >= M`) is given with the time stamp of sample `c`
/// and, for each channel, exactly [`decimate`]'s value there (the same products summed in
/// the same order); the first `M` samples, which [`decimate`] reflects about the record's
/// start, are not given. Filtering the inputs and the outputs alike keeps a linear
/// system's input-output relation, delayed by `M` samples and low-passed.
#[derive(Debug, Clone)]
pub struct Decimator {
    k: usize,
    h: Vec<f64>,
    channels: usize,
    /// Per channel, its last `2 M + 1` samples stored twice (at `i` and `i + len`), so that
    /// the window ending at the newest sample is one contiguous slice.
    ring: Vec<f64>,
    times: Vec<f64>,
    /// Where the next sample goes (`0..len`).
    pos: usize,
    seen: u64,
    out: Vec<f64>,
}

impl Decimator {
    /// A decimator by `k >= 2` of `channels` channels.
    pub fn new(k: usize, channels: usize) -> Self {
        let h = taps(k.max(1));
        let len = h.len();
        Self {
            k: k.max(1),
            h,
            channels,
            ring: vec![0.0; 2 * len * channels],
            times: vec![0.0; 2 * len],
            pos: 0,
            seen: 0,
            out: vec![0.0; channels],
        }
    }

    /// The factor.
    pub fn factor(&self) -> usize {
        self.k
    }

    /// Samples between a sample and the time its decimated value comes out (`M = 20 k`).
    pub fn delay(&self) -> usize {
        self.h.len() / 2
    }

    /// Takes the sample at time `t` (`x`: one value per channel); returns, when due, the
    /// decimated sample `M` samples back: its time stamp and one value per channel.
    pub fn push(&mut self, t: f64, x: &[f64]) -> Option<(f64, &[f64])> {
        let len = self.h.len();
        let (pos, n) = (self.pos, 2 * len);
        for (c, v) in x.iter().take(self.channels).enumerate() {
            self.ring[c * n + pos] = *v;
            self.ring[c * n + pos + len] = *v;
        }
        self.times[pos] = t;
        self.times[pos + len] = t;
        self.pos = (pos + 1) % len;
        self.seen += 1;
        let m = (len / 2) as u64;
        if self.seen < len as u64 {
            return None;
        }
        let centre = self.seen - 1 - m;
        if centre % self.k as u64 != 0 {
            return None;
        }
        // The window, oldest first: from the slot after the newest.
        let start = pos + 1;
        for c in 0..self.channels {
            let w = &self.ring[c * n + start..c * n + start + len];
            self.out[c] = self.h.iter().zip(w).map(|(a, b)| a * b).sum();
        }
        Some((self.times[start + len / 2], &self.out))
    }
}

/// The share of `x`'s energy (its mean removed) that the anti-alias filter of decimation by
/// `k` keeps: `k` times the energy of the decimated record over the record's. The filtered
/// record holds nothing above the new Nyquist frequency, so its every `k`-th sample carries
/// `1 / k` of its energy. `1` for `k = 1` or a constant record.
pub fn kept_energy(x: &[f64], k: usize) -> f64 {
    if k <= 1 || x.is_empty() {
        return 1.0;
    }
    let mean = crate::offsets::mean(x);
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
    fn the_decimator_gives_decimates_values_sample_by_sample() {
        let n = 3001;
        let x: Vec<f64> = (0..n)
            .map(|i| (0.013 * i as f64).sin() + 0.1 * (i % 7) as f64)
            .collect();
        let y: Vec<f64> = x.iter().map(|v| 2.0 - v).collect();
        for k in [2, 3, 4] {
            let (dx, dy) = (decimate(&x, k), decimate(&y, k));
            let mut dec = Decimator::new(k, 2);
            let m = dec.delay();
            assert_eq!(m, 20 * k);
            let mut got = Vec::new();
            for i in 0..n {
                if let Some((t, v)) = dec.push(i as f64 * 0.5, &[x[i], y[i]]) {
                    got.push((t, v[0], v[1]));
                }
            }
            // Every k-th sample from M on, up to the last whose window is whole.
            let first = m.div_ceil(k) * k;
            let expect: Vec<usize> = (first..n - m).step_by(k).collect();
            assert_eq!(got.len(), expect.len(), "k {k}");
            for ((t, a, b), c) in got.iter().zip(&expect) {
                assert_eq!(*t, *c as f64 * 0.5);
                assert_eq!(a.to_bits(), dx[c / k].to_bits(), "k {k} sample {c}");
                assert_eq!(b.to_bits(), dy[c / k].to_bits(), "k {k} sample {c}");
            }
        }
    }

    #[test]
    fn factors_and_their_errors() {
        assert_eq!(factor(0.005, 50.0), Ok(4));
        assert_eq!(factor(0.01, 50.0), Ok(2));
        let e = factor(0.005, 60.0).unwrap_err();
        assert!(e.to_string().contains("100 Hz, 50 Hz, 40 Hz"), "{e}");
        // Time stamps rounded to microseconds (steps of 0.008333 s: 120.0048 Hz) divide by 4;
        // a rate 0.2% off a whole factor does not, and lists the whole rate's divisors.
        assert_eq!(factor(0.008333, 30.0), Ok(4));
        let e = factor(1.0 / 120.0, 30.0 * 1.002).unwrap_err();
        assert!(e.to_string().contains("60 Hz, 40 Hz, 30 Hz"), "{e}");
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
