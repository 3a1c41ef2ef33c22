//! Stabilization diagram: the poles of the realizations of a sweep of orders.
//!
//! All orders come from one SVD of `H(0)`: the realization of order `n` uses the leading `n`
//! singular triplets, so `A_n` is the leading `n x n` block of `S^-1/2 U' H(1) V S^-1/2`.
//! A pole of order `n` is compared with the nearest pole (in frequency) of the previous order
//! of the sweep and classed as
//! - **stable**: frequency within [`FREQ_TOL`], damping within [`DAMP_TOL`] and mode-shape
//!   MAC at least [`MAC_TOL`];
//! - **frequency**: frequency within tolerance only (damping or shape not yet settled);
//! - **new**: no pole of the previous order near it.
//!
//! Physical modes line up as columns of stable poles as the order grows; noise modes wander.

use crate::{EraError, Factored};
use faer::{c64, Mat};
use rayon::prelude::*;
use serde::Serialize;

/// Relative frequency tolerance of a stable pole.
pub const FREQ_TOL: f64 = 0.01;
/// Relative damping tolerance of a stable pole.
pub const DAMP_TOL: f64 = 0.05;
/// Smallest modal assurance criterion of a stable pole's shape.
pub const MAC_TOL: f64 = 0.98;

/// Even model orders up to `max`: every one to 16, then each the last times `ratio`,
/// rounded up to even (a sweep dense where the physical modes appear, sparse beyond).
pub fn even_orders(max: usize, ratio: f64) -> Vec<usize> {
    let mut v = Vec::new();
    let mut n = 2usize;
    while n <= max {
        v.push(n);
        n = if n < 16 {
            n + 2
        } else {
            let next = (n as f64 * ratio).round() as usize;
            next + next % 2
        };
    }
    v
}

/// The orders the default order search sweeps up to `max`: every even order to 16, then
/// even orders about 12% apart ([`even_orders`]).
pub fn order_sweep(max: usize) -> Vec<usize> {
    even_orders(max, 1.12)
}

/// How a pole compares with the previous order's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PoleClass {
    /// No pole of the previous order near it.
    New,
    /// Frequency consistent only.
    Frequency,
    /// Frequency, damping and shape consistent.
    Stable,
}

/// One pole of one order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pole {
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Damping ratio.
    pub damping_ratio: f64,
    /// Class against the previous order.
    pub class: PoleClass,
    /// Modal phase collinearity of its shape (`crate::modes::mpc`).
    pub mpc: f64,
    /// Whether the eigenvalue is real (no oscillation: never a mode).
    pub real: bool,
}

/// The poles of each order of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stabilization {
    /// Orders, ascending.
    pub orders: Vec<usize>,
    /// Poles of each order (one per complex pair).
    pub poles: Vec<Vec<Pole>>,
}

fn mac(a: &[c64], b: &[c64]) -> f64 {
    let ab: c64 = a.iter().zip(b).map(|(x, y)| x.conj() * y).sum();
    let aa: f64 = a.iter().map(|x| x.norm_sqr()).sum();
    let bb: f64 = b.iter().map(|x| x.norm_sqr()).sum();
    if aa > 0.0 && bb > 0.0 {
        ab.norm_sqr() / (aa * bb)
    } else {
        0.0
    }
}

/// The stabilization diagram for `orders` (ascending, each at most `min(alpha q, beta r)`).
pub fn stabilization(
    markov: &[Mat<f64>],
    alpha: usize,
    beta: usize,
    orders: &[usize],
    dt: f64,
) -> Result<Stabilization, EraError> {
    let nmax = orders.iter().copied().max().unwrap_or(0);
    let f = Factored::new(markov, alpha, beta, Some(nmax))?;
    stabilization_of(&f, orders, dt)
}

/// The stabilization diagram from a factored Hankel matrix (orders ascending, each at most
/// [`Factored::max_order`]): every order's `A_n` is a truncation of the one factorisation.
pub fn stabilization_of(
    f: &Factored,
    orders: &[usize],
    dt: f64,
) -> Result<Stabilization, EraError> {
    Ok(stabilization_keeping(f, orders, dt)?.0)
}

/// [`stabilization_of`] and the eigendecomposition of each swept order's `A_n` (one per
/// entry of [`Stabilization::orders`]), which is bitwise [`Factored::realize`]'s `A` of that
/// order: the chosen order's modes and modal form read it ([`crate::modes_with`],
/// `lti::drift::ModalForm::with_eigen`) instead of decomposing the same matrix again.
pub fn stabilization_keeping(
    f: &Factored,
    orders: &[usize],
    dt: f64,
) -> Result<(Stabilization, Vec<lti::Eigen>), EraError> {
    let nmax = orders.iter().copied().max().unwrap_or(0);
    let (u, core, q) = (f.u(), f.core(), f.outputs());
    if nmax > f.max_order() {
        return Err(EraError::OrderTooLarge {
            order: nmax,
            max: f.max_order(),
            rows: u.nrows(),
            cols: f.v_rows(),
        });
    }
    let sq: Vec<f64> = f.singular_values[..nmax].iter().map(|x| x.sqrt()).collect();
    let mut out = Stabilization {
        orders: Vec::new(),
        poles: Vec::new(),
    };
    // Each order's poles (frequency, damping, shape, real), the orders decomposed in
    // parallel; then classed in order against the previous one.
    type Decomposed = Vec<(f64, f64, Vec<c64>, bool)>;
    let decompose = |n: usize| -> Result<(usize, Decomposed, lti::Eigen), EraError> {
        // As `Factored::realize` forms it: the same bits.
        let a = Mat::from_fn(n, n, |i, j| core[(i, j)] / (sq[i] * sq[j]));
        let eigen =
            lti::Eigen::of(a.as_ref()).ok_or(EraError::NoConvergence("eigendecomposition of A"))?;
        let (phi, lam) = (&eigen.vectors, &eigen.values);
        let poles = (0..n)
            .filter(|&k| !(lam[k].im < 0.0 || lam[k].norm() == 0.0))
            .map(|k| {
                let l = lam[k];
                let (f, z) = crate::pole_frequency_damping(l, dt);
                let shape: Vec<c64> = (0..q)
                    .map(|i| {
                        (0..n)
                            .map(|j| c64::new(u[(i, j)] * sq[j], 0.0) * phi[(j, k)])
                            .sum()
                    })
                    .collect();
                (f, z, shape, l.im == 0.0)
            })
            .collect();
        Ok((n, poles, eigen))
    };
    // Largest first, so that the threads finish together (the largest order alone is a
    // quarter of the work: a truss sweep to 368); each order is decomposed on its own, so the
    // bits are the same in any order.
    let mut by_size: Vec<usize> = (0..orders.len()).filter(|&k| orders[k] > 0).collect();
    by_size.sort_by_key(|&k| std::cmp::Reverse(orders[k]));
    type Indexed = (usize, Result<(usize, Decomposed, lti::Eigen), EraError>);
    let mut decomposed: Vec<Indexed> = by_size
        .par_iter()
        .map(|&k| (k, decompose(orders[k])))
        .collect();
    decomposed.sort_by_key(|(k, _)| *k);
    let mut previous: Decomposed = Vec::new();
    let mut eigens = Vec::with_capacity(decomposed.len());
    for (_, order) in decomposed {
        let (n, current, eigen) = order?;
        eigens.push(eigen);
        let mut poles = Vec::new();
        for (f, z, shape, real) in &current {
            let (f, z) = (*f, *z);
            let near = previous
                .iter()
                .min_by(|x, y| (x.0 - f).abs().total_cmp(&(y.0 - f).abs()));
            let class = match near {
                Some((pf, pz, ps, _)) if (pf - f).abs() <= FREQ_TOL * f => {
                    if (pz - z).abs() <= DAMP_TOL * z.abs().max(1e-6) && mac(ps, shape) >= MAC_TOL {
                        PoleClass::Stable
                    } else {
                        PoleClass::Frequency
                    }
                }
                _ => PoleClass::New,
            };
            poles.push(Pole {
                frequency_hz: f,
                damping_ratio: z,
                class,
                mpc: crate::modes::mpc(shape),
                real: *real,
            });
        }
        previous = current;
        out.orders.push(n);
        out.poles.push(poles);
    }
    Ok((out, eigens))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_true_mode_is_stable_across_orders() {
        // Two modes at 5 and 12 Hz sampled at 100 Hz.
        let dt = 0.01;
        let mut a = Mat::<f64>::zeros(4, 4);
        for (k, (f, z)) in [(5.0, 0.02), (12.0, 0.01)].into_iter().enumerate() {
            let w = 2.0 * PI * f;
            let (re, im) = (-z * w * dt, w * dt * (1.0 - z * z).sqrt());
            let m = re.exp();
            a[(2 * k, 2 * k)] = m * im.cos();
            a[(2 * k, 2 * k + 1)] = -m * im.sin();
            a[(2 * k + 1, 2 * k)] = m * im.sin();
            a[(2 * k + 1, 2 * k + 1)] = m * im.cos();
        }
        let b = Mat::from_fn(4, 1, |i, _| [1.0, 0.3, -0.5, 0.8][i]);
        let c = Mat::from_fn(2, 4, |i, j| {
            [[1.0, 0.2, 0.7, -0.4], [0.1, 1.0, -0.3, 0.5]][i][j]
        });
        let mut markov = vec![Mat::<f64>::zeros(2, 1)];
        let mut akb = b.clone();
        for k in 0..60 {
            // A small deterministic "noise" so that orders past 4 have something to fit (a
            // chirp: a sinusoid of one frequency would add only two to the Hankel's rank, and
            // ERA realizes no order past the rank).
            let noise = Mat::from_fn(2, 1, |i, _| {
                1e-7 * ((k * k) as f64 * 0.37 + (i * 3) as f64).sin()
            });
            markov.push(&(&c * &akb) + &noise);
            akb = &a * &akb;
        }
        let st = stabilization(&markov, 20, 20, &[2, 4, 6, 8], dt).unwrap();
        // The decompositions kept are those of the realizations' `A`, bit for bit, and the
        // modes from them those from a fresh decomposition.
        let f = Factored::new(&markov, 20, 20, Some(8)).unwrap();
        let (kept, eigens) = stabilization_keeping(&f, &[2, 4, 6, 8], dt).unwrap();
        assert_eq!(kept, st);
        for (&n, eigen) in kept.orders.iter().zip(&eigens) {
            let real = f.realize(n).unwrap();
            let fresh = lti::Eigen::of(real.a.as_ref()).unwrap();
            assert!(fresh.values == eigen.values && fresh.vectors == eigen.vectors);
            let (with, without) = (
                crate::modes_with(&real, dt, eigen).unwrap(),
                crate::modes(&real, dt).unwrap(),
            );
            assert_eq!(with, without);
        }
        assert_eq!(st.orders, vec![2, 4, 6, 8]);
        // At orders 6 and 8 both true modes are present and stable.
        for poles in &st.poles[2..] {
            for f in [5.0, 12.0] {
                let p = poles
                    .iter()
                    .min_by(|x, y| {
                        (x.frequency_hz - f)
                            .abs()
                            .total_cmp(&(y.frequency_hz - f).abs())
                    })
                    .unwrap();
                assert!(
                    (p.frequency_hz - f).abs() < 1e-4 && p.class == PoleClass::Stable,
                    "{p:?}"
                );
            }
        }
    }
}
