//! Seeded random signals: commanded inputs and measurement noise.
//!
//! The generator is ChaCha8 seeded from a `u64`, so a seed gives the same record on every
//! machine and every run.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A seeded generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// `channels` channels of `len` samples of Gaussian white noise with standard deviation `std`.
pub fn white_noise(rng: &mut ChaCha8Rng, channels: usize, len: usize, std: f64) -> Vec<Vec<f64>> {
    (0..channels)
        .map(|_| {
            (0..len)
                .map(|_| std * Distribution::<f64>::sample(&StandardNormal, &mut *rng))
                .collect::<Vec<f64>>()
        })
        .collect()
}

/// Sample times `k dt`, `k = 0..len`, computed as `k / rate` when the rate `1 / dt` is a
/// whole number, so that they print as the decimals they are (`40.172`, not
/// `40.172000000000004`).
pub fn sample_times(len: usize, dt: f64) -> Vec<f64> {
    let rate = 1.0 / dt;
    if (rate - rate.round()).abs() < 1e-9 * rate {
        (0..len).map(|k| k as f64 / rate.round()).collect()
    } else {
        (0..len).map(|k| k as f64 * dt).collect()
    }
}

/// Root mean square of a signal (0 for an empty one).
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Adds Gaussian noise of `fraction` times each channel's RMS to every channel.
pub fn add_relative_noise(rng: &mut ChaCha8Rng, channels: &mut [Vec<f64>], fraction: f64) {
    if fraction <= 0.0 {
        return;
    }
    for ch in channels {
        let std = fraction * rms(ch);
        for v in ch.iter_mut() {
            let e: f64 = StandardNormal.sample(&mut *rng);
            *v += std * e;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_the_asked_level_and_is_reproducible() {
        let a = white_noise(&mut rng(3), 2, 20_000, 2.0);
        let b = white_noise(&mut rng(3), 2, 20_000, 2.0);
        assert_eq!(a, b);
        assert!((rms(&a[0]) - 2.0).abs() < 0.05);
        let mut c = vec![vec![1.0; 20_000]];
        add_relative_noise(&mut rng(4), &mut c, 0.1);
        let dev: Vec<f64> = c[0].iter().map(|v| v - 1.0).collect();
        assert!((rms(&dev) - 0.1).abs() < 0.005);
    }
}
