//! Seeded random systems for tests and benchmarks.

use crate::signals;
use faer::Mat;
use lti::StateSpace;
use rand_distr::{Distribution, StandardNormal};

/// A lightly damped structure-like model at `dt = 1 ms`: `n / 2` modes with frequencies
/// spread log-uniformly from 10 to 400 Hz and 1% damping (one real pole at 0.9 for odd
/// `n`), in real modal coordinates, with Gaussian `B`, `C` and (when `with_d`) `D`: the shape
/// of the paper's truss with acceleration output.
pub fn structure(n: usize, r: usize, q: usize, with_d: bool, seed: u64) -> StateSpace {
    let mut rng = signals::rng(seed);
    let mut normal = move || -> f64 { StandardNormal.sample(&mut rng) };
    let dt = 1e-3;
    let modes = n / 2;
    let mut a = Mat::<f64>::zeros(n, n);
    for k in 0..modes {
        let f = 10.0 * 40.0f64.powf(k as f64 / (modes.max(2) - 1) as f64);
        let (w, zeta) = (2.0 * std::f64::consts::PI * f, 0.01);
        let (re, im) = (-zeta * w * dt, w * dt * (1.0 - zeta * zeta).sqrt());
        let (mag, c, s) = (re.exp(), im.cos(), im.sin());
        a[(2 * k, 2 * k)] = mag * c;
        a[(2 * k, 2 * k + 1)] = -mag * s;
        a[(2 * k + 1, 2 * k)] = mag * s;
        a[(2 * k + 1, 2 * k + 1)] = mag * c;
    }
    if n % 2 == 1 {
        a[(n - 1, n - 1)] = 0.9;
    }
    let b = Mat::from_fn(n, r, |_, _| normal());
    let c = Mat::from_fn(q, n, |_, _| normal());
    let d = Mat::from_fn(q, r, |_, _| if with_d { normal() } else { 0.0 });
    // Finite by construction.
    StateSpace::with_default_names(a, b, c, d, dt).expect("finite random model")
}

/// A random stable system drawn from `rng`: `A` Gaussian scaled to spectral radius `radius`,
/// Gaussian `B`, `C` and (when `with_d`) `D`, at `dt = 10 ms`; `None` when its eigenvalues
/// cannot be computed (never seen for Gaussian matrices).
pub fn stable(
    rng: &mut impl rand::Rng,
    n: usize,
    r: usize,
    q: usize,
    with_d: bool,
    radius: f64,
) -> Option<StateSpace> {
    let mut normal = || -> f64 { StandardNormal.sample(rng) };
    let g = Mat::from_fn(n, n, |_, _| normal());
    let rho = g
        .eigenvalues()
        .ok()?
        .iter()
        .map(|l| l.norm())
        .fold(0.0, f64::max);
    let a = Mat::from_fn(n, n, |i, j| g[(i, j)] * radius / rho);
    let b = Mat::from_fn(n, r, |_, _| normal());
    let c = Mat::from_fn(q, n, |_, _| normal());
    let d = Mat::from_fn(q, r, |_, _| if with_d { normal() } else { 0.0 });
    StateSpace::with_default_names(a, b, c, d, 0.01).ok()
}

#[cfg(test)]
mod tests {
    #[test]
    fn structure_is_stable_with_the_asked_shape() {
        let s = super::structure(11, 2, 3, true, 1);
        assert_eq!((s.n(), s.r(), s.q()), (11, 2, 3));
        assert!(s.spectral_radius() < 1.0);
    }
}
