//! Modal parameters of a realization and their confidence indicators.
//!
//! For each eigenvalue `lambda` of `A` (one of each complex pair, the one with positive
//! imaginary part): `s = ln(lambda) / dt`, frequency `f = |s| / (2 pi)`, damping ratio
//! `zeta = -Re(s) / |s|`, and the mode shape at the outputs `C phi` (`phi` the eigenvector),
//! scaled so that its largest entry is `1`.
//!
//! - **MPC**, modal phase collinearity (Pappa, Elliott & Schenk 1993): with `x` and `y` the
//!   real and imaginary parts of the shape, `MPC = ((Sxx - Syy)^2 + 4 Sxy^2) / (Sxx + Syy)^2`
//!   (`Sxx = x'x`, `Syy = y'y`, `Sxy = x'y`): 1 for a real (monophase) mode, as a
//!   proportionally damped structure has, 0 for a shape whose parts are equal and
//!   orthogonal.
//! - **EMAC**, extended modal amplitude coherence (same reference): the identified
//!   observability matrix in modal coordinates has block rows `C phi lambda^a`; EMAC compares
//!   its last block row with the first propagated over `alpha - 1` steps (output EMAC), and
//!   likewise the last block column of the controllability matrix with the first (input
//!   EMAC). Per entry, the amplitude ratio (at most 1) times the phase weight
//!   `max(0, 1 - |dphi| / (pi/4))`, averaged with weights `|entry|^2`; EMAC is the product of
//!   output and input EMAC: near 1 for a mode that the data carry consistently through the
//!   whole Hankel matrix, near 0 for a noise mode.

use crate::{EraError, Realization};
use faer::{c64, Mat};
use serde::Serialize;
use std::f64::consts::PI;

pub use lti::pole_frequency_damping;

/// A mode shape scaled so that its largest entry is 1.
fn unit_shape(shape: &[c64]) -> Vec<c64> {
    let big =
        shape.iter().copied().fold(
            c64::new(0.0, 0.0),
            |m, v| if v.norm() > m.norm() { v } else { m },
        );
    if big.norm() > 0.0 {
        shape.iter().map(|v| v / big).collect()
    } else {
        shape.to_vec()
    }
}

/// Modal phase collinearity of a mode shape: 1 when its components are in phase or in
/// antiphase (a normal mode), near 0 when their phases scatter.
pub fn mpc(shape: &[c64]) -> f64 {
    let unit = unit_shape(shape);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for v in &unit {
        sxx += v.re * v.re;
        syy += v.im * v.im;
        sxy += v.re * v.im;
    }
    if sxx + syy > 0.0 {
        ((sxx - syy).powi(2) + 4.0 * sxy * sxy) / (sxx + syy).powi(2)
    } else {
        0.0
    }
}

/// One mode of a realization.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Damping ratio (fraction of critical).
    pub damping_ratio: f64,
    /// Discrete eigenvalue `[re, im]`.
    pub eigenvalue: [f64; 2],
    /// Mode shape at the outputs, `[re, im]` per output, largest entry `1`.
    pub shape: Vec<[f64; 2]>,
    /// Modal phase collinearity, 0..1.
    pub mpc: f64,
    /// Extended modal amplitude coherence, 0..1.
    pub emac: f64,
}

fn coherence(identified: &[c64], predicted: &[c64]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (a, b) in identified.iter().zip(predicted) {
        let (ma, mb) = (a.norm(), b.norm());
        let weight = mb * mb;
        den += weight;
        if ma == 0.0 || mb == 0.0 {
            continue;
        }
        let ratio = (ma / mb).min(mb / ma);
        let dphi = (a / b).arg();
        let w = (1.0 - dphi.abs() / (PI / 4.0)).max(0.0);
        num += weight * ratio * w;
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// The modes of a realization sampled at `dt` seconds, sorted by frequency.
pub fn modes(real: &Realization, dt: f64) -> Result<Vec<Mode>, EraError> {
    let eigen = lti::Eigen::of(real.a.as_ref())
        .ok_or(EraError::NoConvergence("eigendecomposition of A"))?;
    modes_with(real, dt, &eigen)
}

/// [`modes`] from the eigendecomposition of `real.a` already made (the stabilization sweep's
/// of the chosen order, [`crate::stabilization::stabilization_keeping`]): the same modes as
/// from a fresh one.
pub fn modes_with(real: &Realization, dt: f64, eigen: &lti::Eigen) -> Result<Vec<Mode>, EraError> {
    let n = real.order();
    if n == 0 {
        return Ok(Vec::new());
    }
    debug_assert_eq!(eigen.n(), n);
    let (q, r) = (real.c.nrows(), real.b.ncols());
    let (phi, lam) = (&eigen.vectors, &eigen.values);
    // Modal controllability needs phi^-1.
    let (alpha, beta) = (real.alpha, real.beta);
    // Only the first and last block rows of the modal observability matrix and the first and
    // last block columns of the modal controllability matrix enter (the shape and the EMAC):
    // `2 q` rows of `O phi` and `2 r` columns of `phi^-1 K`, not all `alpha q` and `beta r`
    // (at the defaults' 2000 x 370 matrices that was 4.4 GFLOP of complex products).
    let ends = |blocks: usize, size: usize| (0..size).chain((blocks - 1) * size..blocks * size);
    let obs_rows: Vec<usize> = ends(alpha, q).collect();
    let obs_ends = Mat::from_fn(2 * q, n, |i, j| {
        c64::new(real.observability[(obs_rows[i], j)], 0.0)
    });
    let ctrb_cols: Vec<usize> = ends(beta, r).collect();
    let ctrb_ends = Mat::from_fn(n, 2 * r, |i, j| {
        c64::new(real.controllability[(i, ctrb_cols[j])], 0.0)
    });
    // Block row 0 and block row `alpha - 1` (rows `q..2q` here) of `O phi`; block columns 0
    // and `beta - 1` (columns `r..2r`) of `phi^-1 K`.
    let obs = &obs_ends * phi;
    let ctrb = {
        use faer::linalg::solvers::Solve;
        phi.partial_piv_lu().solve(&ctrb_ends)
    };
    let mut out = Vec::new();
    for k in 0..n {
        let l = lam[k];
        if l.im < 0.0 {
            continue;
        }
        let (frequency_hz, damping_ratio) = pole_frequency_damping(l, dt);
        let shape: Vec<c64> = (0..q).map(|i| obs[(i, k)]).collect();
        let unit = unit_shape(&shape);
        let mpc = mpc(&unit);
        let la = l.powu((alpha - 1) as u32);
        let lb = l.powu((beta - 1) as u32);
        let out_pred: Vec<c64> = shape.iter().map(|v| v * la).collect();
        let out_id: Vec<c64> = (0..q).map(|i| obs[(q + i, k)]).collect();
        let in_first: Vec<c64> = (0..r).map(|j| ctrb[(k, j)] * lb).collect();
        let in_id: Vec<c64> = (0..r).map(|j| ctrb[(k, r + j)]).collect();
        let emac = coherence(&out_id, &out_pred) * coherence(&in_id, &in_first);
        out.push(Mode {
            frequency_hz,
            damping_ratio,
            eigenvalue: [l.re, l.im],
            shape: unit.iter().map(|v| [v.re, v.im]).collect(),
            mpc,
            emac,
        });
    }
    out.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    Ok(out)
}

#[cfg(test)]
mod pole_tests {
    use super::*;

    /// The shapes and EMACs from the end blocks alone are those of the whole modal
    /// observability and controllability matrices (`O phi` and `phi^-1 K`, the products this
    /// took before): on a noisy realization of three outputs and two inputs, where the EMACs
    /// lie well inside (0, 1) and a wrong block row or column moves them by far more.
    #[test]
    fn the_end_blocks_give_the_whole_matrices_shapes_and_emacs() {
        // Four lightly damped modes seen by three outputs from two inputs, with noise (the
        // Hankel matrix of full rank, the realization's extra poles noise modes).
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut a = Mat::<f64>::zeros(8, 8);
        for (k, (rho, theta)) in [(0.97, 0.3), (0.95, 0.7), (0.9, 1.3), (0.96, 2.1)]
            .into_iter()
            .enumerate()
        {
            let (c, s) = (rho * f64::cos(theta), rho * f64::sin(theta));
            a[(2 * k, 2 * k)] = c;
            a[(2 * k, 2 * k + 1)] = -s;
            a[(2 * k + 1, 2 * k)] = s;
            a[(2 * k + 1, 2 * k + 1)] = c;
        }
        let mut gauss = |rows, cols| {
            Mat::from_fn(rows, cols, |_, _| -> f64 {
                StandardNormal.sample(&mut rng)
            })
        };
        let (b, c) = (gauss(8, 2), gauss(3, 8));
        let mut ak_b = b.clone();
        let mut markov = vec![Mat::<f64>::zeros(3, 2)];
        for _ in 0..60 {
            markov.push(&(&c * &ak_b) + &(gauss(3, 2) * faer::Scale(0.02)));
            ak_b = &a * &ak_b;
        }
        let params = crate::EraParams {
            order: Some(12),
            ..Default::default()
        };
        let real = crate::realize(&markov, &params).unwrap();
        let (q, r, n) = (3, 2, real.order());
        let (alpha, beta) = (real.alpha, real.beta);
        assert!(alpha > 2 && beta > 2);
        let got = modes(&real, 0.01).unwrap();
        let complex =
            |m: &Mat<f64>| Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0));
        let evd = real.a.eigen().unwrap();
        let (phi, lam) = (evd.U().to_owned(), evd.S());
        let phi_inv = {
            use faer::linalg::solvers::Solve;
            phi.partial_piv_lu().solve(Mat::<c64>::identity(n, n))
        };
        let obs = &complex(&real.observability) * &phi;
        let ctrb = &phi_inv * &complex(&real.controllability);
        let mut want: Vec<(f64, f64, f64)> = (0..n)
            .filter(|&k| lam[k].im >= 0.0)
            .map(|k| {
                let l = lam[k];
                let shape: Vec<c64> = (0..q).map(|i| obs[(i, k)]).collect();
                let out_pred: Vec<c64> = shape
                    .iter()
                    .map(|v| v * l.powu((alpha - 1) as u32))
                    .collect();
                let out_id: Vec<c64> = (0..q).map(|i| obs[((alpha - 1) * q + i, k)]).collect();
                let lb = l.powu((beta - 1) as u32);
                let in_first: Vec<c64> = (0..r).map(|j| ctrb[(k, j)] * lb).collect();
                let in_id: Vec<c64> = (0..r).map(|j| ctrb[(k, (beta - 1) * r + j)]).collect();
                let emac = coherence(&out_id, &out_pred) * coherence(&in_id, &in_first);
                (
                    pole_frequency_damping(l, 0.01).0,
                    emac,
                    mpc(&unit_shape(&shape)),
                )
            })
            .collect();
        want.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(got.len(), want.len());
        assert!(
            got.iter().any(|m| m.emac > 0.05 && m.emac < 0.95),
            "{got:?}"
        );
        for (m, (f, emac, mpc)) in got.iter().zip(&want) {
            assert!((m.frequency_hz - f).abs() < 1e-9 * f.max(1.0));
            assert!((m.emac - emac).abs() < 1e-9, "{} against {emac}", m.emac);
            assert!((m.mpc - mpc).abs() < 1e-9, "{} against {mpc}", m.mpc);
        }
    }

    #[test]
    fn a_pole_gives_its_continuous_frequency_and_damping() {
        // lambda = exp(s dt) with s = -zeta w + i w sqrt(1 - zeta^2).
        let (f, zeta, dt) = (12.5, 0.03, 1e-3);
        let w = 2.0 * PI * f;
        let s = c64::new(-zeta * w, w * (1.0 - zeta * zeta).sqrt());
        let lambda = c64::new(
            (s.re * dt).exp() * (s.im * dt).cos(),
            (s.re * dt).exp() * (s.im * dt).sin(),
        );
        let (fg, zg) = pole_frequency_damping(lambda, dt);
        assert!(
            (fg - f).abs() < 1e-9 * f && (zg - zeta).abs() < 1e-9,
            "{fg} {zg}"
        );
        // A real pole in (0, 1) is an overdamped (first-order) one: damping 1.
        let (_, z) = pole_frequency_damping(c64::new(0.5, 0.0), dt);
        assert!((z - 1.0).abs() < 1e-12);
        assert_eq!(pole_frequency_damping(c64::new(0.0, 0.0), dt), (0.0, 1.0));
    }
}
