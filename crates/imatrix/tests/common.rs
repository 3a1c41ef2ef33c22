//! Helpers shared by the integration tests.
#![allow(dead_code)]

use imatrix::Equations;
use lti::StateSpace;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

pub fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// A random stable system: A with spectral radius `radius`, Gaussian B, C and (optionally) D.
pub fn random_system(
    rng: &mut ChaCha8Rng,
    n: usize,
    r: usize,
    q: usize,
    with_d: bool,
    radius: f64,
) -> StateSpace {
    testbeds::random::stable(rng, n, r, q, with_d, radius).unwrap()
}

/// Residuals of a record of `len` samples: random commanded inputs, actuator `faulty` (if
/// any) replaced by another random signal on `fault_range`.
pub fn run(
    sys: &StateSpace,
    det: &Equations,
    rng: &mut ChaCha8Rng,
    len: usize,
    faulty: Option<(usize, std::ops::Range<usize>)>,
) -> Vec<Vec<f64>> {
    let cmd: Vec<Vec<f64>> = (0..sys.r())
        .map(|_| (0..len).map(|_| normal(rng)).collect())
        .collect();
    let mut applied = cmd.clone();
    if let Some((j, range)) = faulty {
        for k in range {
            applied[j][k] = rng.random_range(-2.0..2.0);
        }
    }
    let refs: Vec<&[f64]> = applied.iter().map(Vec::as_slice).collect();
    let y = sys.simulate(&refs, None);
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let ur: Vec<&[f64]> = cmd.iter().map(Vec::as_slice).collect();
    imatrix::residuals(det, &yr, &ur).unwrap()
}

pub fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}
