//! Helpers shared by the integration tests.
#![allow(dead_code)]

use faer::Mat;
use imatrix::Detector;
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
    let g = Mat::from_fn(n, n, |_, _| normal(rng));
    let rho = g
        .eigenvalues()
        .unwrap()
        .iter()
        .map(|l| l.norm())
        .fold(0.0, f64::max);
    let a = Mat::from_fn(n, n, |i, j| g[(i, j)] * radius / rho);
    let b = Mat::from_fn(n, r, |_, _| normal(rng));
    let c = Mat::from_fn(q, n, |_, _| normal(rng));
    let d = Mat::from_fn(q, r, |_, _| if with_d { normal(rng) } else { 0.0 });
    StateSpace::with_default_names(a, b, c, d, 0.01).unwrap()
}

/// Residuals of a record of `len` samples: random commanded inputs, actuator `faulty` (if
/// any) replaced by another random signal on `fault_range`.
pub fn run(
    sys: &StateSpace,
    det: &Detector,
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
