//! The three-mass spring-mass-damper system of the paper's Section III (Eq. 23-24).
//!
//! Masses `m1 = m2 = m3 = 1 kg` in a chain, dampers `c = 0.05 N s/m`, springs
//! `k1 = 20, k2 = 30, k3 = 50 N/m`, an actuator on each mass, sampled at `dt = 0.1 s` with a
//! zero-order hold:
//!
//! $$A_c = \begin{bmatrix} 0 & I \\ -M^{-1}K & -M^{-1}C \end{bmatrix}, \quad
//!   B_c = \begin{bmatrix} 0 \\ M^{-1} \end{bmatrix}$$
//!
//! (the paper prints `-K^{-1}C` in the lower-right block, a typo for `-M^{-1}C`).
//! The outputs are the mass displacements (`C = [I 0]`, `D = 0`), or with
//! [`Output::Acceleration`] the mass accelerations (`C = [-M^{-1}K, -M^{-1}C]`, `D = M^{-1}`).

use crate::faults::{applied_inputs, FaultInterval};
use crate::signals;
use faer::Mat;
use lti::StateSpace;

/// Sample time of the paper's example, seconds.
pub const DT: f64 = 0.1;
/// Length of the paper's record (Fig. 2), seconds.
pub const DURATION: f64 = 50.0;

/// Which quantity the sensors measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Output {
    /// Mass displacements (the paper's choice): `D = 0`.
    #[default]
    Displacement,
    /// Mass accelerations: `D = M^{-1}`.
    Acceleration,
}

/// The physical matrices `(M, C_damp, K)` of Eq. 24.
pub fn physical() -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    physical_at(1.0)
}

/// The same with every natural frequency times `scale` and the damping ratios kept
/// (method.md section 9's family): springs times `scale^2`, dampers times `scale`.
pub fn physical_at(scale: f64) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    let (m, c, k) = (
        [1.0, 1.0, 1.0],
        [0.05 * scale, 0.05 * scale, 0.05 * scale],
        [
            20.0 * scale * scale,
            30.0 * scale * scale,
            50.0 * scale * scale,
        ],
    );
    let chain = |v: [f64; 3]| {
        Mat::from_fn(3, 3, |i, j| match (i, j) {
            (0, 0) => v[0] + v[1],
            (1, 1) => v[1] + v[2],
            (2, 2) => v[2],
            (0, 1) | (1, 0) => -v[1],
            (1, 2) | (2, 1) => -v[2],
            _ => 0.0,
        })
    };
    let mass = Mat::from_fn(3, 3, |i, j| if i == j { m[i] } else { 0.0 });
    (mass, chain(c), chain(k))
}

/// The continuous model `(A_c, B_c, C, D)` for the given output.
pub fn continuous(output: Output) -> (Mat<f64>, Mat<f64>, Mat<f64>, Mat<f64>) {
    continuous_at(output, 1.0)
}

/// The continuous model with every natural frequency times `scale` ([`physical_at`]).
pub fn continuous_at(output: Output, scale: f64) -> (Mat<f64>, Mat<f64>, Mat<f64>, Mat<f64>) {
    let (m, c, k) = physical_at(scale);
    // M is diagonal.
    let minv = |i: usize| 1.0 / m[(i, i)];
    let ac = Mat::from_fn(6, 6, |i, j| match (i < 3, j < 3) {
        (true, true) => 0.0,
        (true, false) => f64::from(u8::from(j - 3 == i)),
        (false, true) => -minv(i - 3) * k[(i - 3, j)],
        (false, false) => -minv(i - 3) * c[(i - 3, j - 3)],
    });
    let bc = Mat::from_fn(
        6,
        3,
        |i, j| if i >= 3 && i - 3 == j { minv(j) } else { 0.0 },
    );
    match output {
        Output::Displacement => (
            ac,
            bc,
            Mat::from_fn(3, 6, |i, j| f64::from(u8::from(i == j))),
            Mat::zeros(3, 3),
        ),
        Output::Acceleration => {
            let cc = ac.submatrix(3, 0, 3, 6).to_owned();
            let d = bc.submatrix(3, 0, 3, 3).to_owned();
            (ac, bc, cc, d)
        }
    }
}

/// The discrete model at `dt = 0.1 s`, inputs `u1..u3`, outputs `y1..y3`.
pub fn model(output: Output) -> StateSpace {
    model_at(output, 1.0)
}

/// The discrete model with every natural frequency times `scale` ([`physical_at`]).
pub fn model_at(output: Output, scale: f64) -> StateSpace {
    let (ac, bc, c, d) = continuous_at(output, scale);
    let names = |p: &str| (1..=3).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
    // The matrices above are finite and consistent, so the discretisation cannot fail.
    lti::zoh::discretize(&ac, &bc, &c, &d, DT, names("u"), names("y"))
        .expect("the Section III model is well formed")
}

/// The undamped natural frequencies at `scale`, Hz, ascending (`M = I`: the square roots of
/// the eigenvalues of `K`).
pub fn natural_frequencies(scale: f64) -> Vec<f64> {
    let (_, _, k) = physical_at(scale);
    let mut w: Vec<f64> = k
        .self_adjoint_eigenvalues(faer::Side::Lower)
        .map(|v| {
            v.iter()
                .map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
                .collect()
        })
        .unwrap_or_default();
    w.sort_by(f64::total_cmp);
    w
}

/// The failure profile of Fig. 2: actuator 1 fails for 10-15 s and 30-35 s, actuator 2 for
/// 10-15 s, actuator 3 for 15-35 s.
pub fn fig2_faults() -> Vec<FaultInterval> {
    let f = FaultInterval::off;
    vec![
        f(0, 10.0, 15.0),
        f(0, 30.0, 35.0),
        f(1, 10.0, 15.0),
        f(2, 15.0, 35.0),
    ]
}

/// Settings of a simulated Section III record.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Which quantity the sensors measure.
    pub output: Output,
    /// Record length in seconds (the record has `round(seconds / dt) + 1` samples, `t = 0`
    /// to `seconds`).
    pub seconds: f64,
    /// Standard deviation of the commanded inputs, newtons.
    pub input_std: f64,
    /// Output noise, as a fraction of each output's RMS.
    pub noise: f64,
    /// Failure intervals (empty for a healthy record).
    pub faults: Vec<FaultInterval>,
    /// Random seed.
    pub seed: u64,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            output: Output::Displacement,
            seconds: DURATION,
            input_std: 1.0,
            noise: 0.0,
            faults: Vec::new(),
            seed: 1,
        }
    }
}

/// A simulated record: times, commanded inputs, (noisy) outputs.
#[derive(Debug, Clone)]
pub struct SimRecord {
    /// Sample times, seconds.
    pub t: Vec<f64>,
    /// Commanded inputs, one vector per actuator.
    pub commanded: Vec<Vec<f64>>,
    /// Inputs the structure received.
    pub applied: Vec<Vec<f64>>,
    /// Measured outputs, one vector per sensor.
    pub outputs: Vec<Vec<f64>>,
}

/// Simulates the Section III system from rest under white-noise commanded inputs.
pub fn simulate(model: &StateSpace, opts: &SimOptions) -> SimRecord {
    let dt = model.dt();
    // Lengths from users are checked by `crate::record_length` first; here a bad one is
    // a programming error.
    let len = crate::record_length(opts.seconds, dt)
        .unwrap_or_else(|e| panic!("SimOptions::seconds: {e}"));
    let mut rng = signals::rng(opts.seed);
    let commanded = signals::white_noise(&mut rng, model.r(), len, opts.input_std);
    let applied = applied_inputs(&commanded, &opts.faults, 0.0, dt);
    let refs: Vec<&[f64]> = applied.iter().map(Vec::as_slice).collect();
    let mut outputs = model.simulate(&refs, None);
    signals::add_relative_noise(&mut rng, &mut outputs, opts.noise);
    SimRecord {
        t: signals::sample_times(len, dt),
        commanded,
        applied,
        outputs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Natural frequencies of the undamped system, from the eigenvalues of M^-1 K.
    fn undamped_frequencies() -> Vec<f64> {
        let (_, _, k) = physical();
        let mut w: Vec<f64> = k
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .unwrap()
            .iter()
            .map(|l| l.sqrt() / (2.0 * std::f64::consts::PI))
            .collect();
        w.sort_by(f64::total_cmp);
        w
    }

    #[test]
    fn discrete_poles_carry_the_physical_modes() {
        let sys = model(Output::Displacement);
        let mut f: Vec<f64> = sys
            .poles()
            .iter()
            .filter(|l| l.im > 0.0)
            .map(|l| (l.ln() / DT).norm() / (2.0 * std::f64::consts::PI))
            .collect();
        f.sort_by(f64::total_cmp);
        let exact = undamped_frequencies();
        assert_eq!(f.len(), 3);
        for (a, b) in f.iter().zip(&exact) {
            // Light damping moves |s| by a relative O(zeta^2) only; here zeta < 1%.
            assert!((a - b).abs() < 1e-3 * b, "{a} vs {b}");
        }
        assert!(sys.spectral_radius() < 1.0);
    }

    #[test]
    fn acceleration_output_has_the_inverse_mass_as_direct_term() {
        let sys = model(Output::Acceleration);
        assert_eq!(sys.d()[(1, 1)], 1.0);
        assert_eq!(sys.d()[(0, 1)], 0.0);
    }

    /// The scaled system's poles: every frequency times the scale, damping ratios kept.
    #[test]
    fn the_scaled_system_moves_every_frequency_and_keeps_the_damping() {
        let polar = |sys: &StateSpace| {
            let mut v: Vec<(f64, f64)> = sys
                .poles()
                .iter()
                .filter(|l| l.im > 0.0)
                .map(|l| {
                    let s = l.ln() / DT;
                    (s.norm(), -s.re / s.norm())
                })
                .collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v
        };
        let (base, warm) = (
            polar(&model(Output::Displacement)),
            polar(&model_at(Output::Displacement, 0.97)),
        );
        for ((w0, z0), (w1, z1)) in base.iter().zip(&warm) {
            assert!((w1 / w0 - 0.97).abs() < 1e-9, "{w1} / {w0}");
            assert!((z1 - z0).abs() < 1e-9 * z0.max(1e-3), "{z1} vs {z0}");
        }
        let (f0, f1) = (natural_frequencies(1.0), natural_frequencies(0.97));
        assert!(f0
            .iter()
            .zip(&f1)
            .all(|(a, b)| (b / a - 0.97).abs() < 1e-12));
    }
}
