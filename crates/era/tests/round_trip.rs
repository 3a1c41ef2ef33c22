//! ERA on exact and OKID-recovered Markov parameters gives back the system.

use faer::{c64, Mat};
use lti::StateSpace;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// A random lightly damped system, as structures are: `A = Q M Q'` with `M` block diagonal
/// (2x2 rotations scaled by radii in 0.85..0.99, one real pole for odd `n`) and `Q` a random
/// orthogonal matrix. Its eigenvalues are well conditioned and its Hankel singular values
/// decay slowly, so that every mode is numerically present and a comparison of eigenvalues
/// at 1e-8 is meaningful. (A Gaussian random `A` with 40 states and one input and output has
/// Hankel singular values down to 1e-16 of the largest: numerically it is not of order 40,
/// and no realization can give back all its eigenvalues.)
fn random_system(rng: &mut ChaCha8Rng, n: usize, r: usize, q: usize, with_d: bool) -> StateSpace {
    let mut m = Mat::<f64>::zeros(n, n);
    let mut k = 0;
    while k + 1 < n {
        let rad = rng.random_range(0.85..0.99);
        let th = rng.random_range(0.05..3.0);
        m[(k, k)] = rad * f64::cos(th);
        m[(k, k + 1)] = -rad * f64::sin(th);
        m[(k + 1, k)] = rad * f64::sin(th);
        m[(k + 1, k + 1)] = rad * f64::cos(th);
        k += 2;
    }
    if k < n {
        m[(k, k)] = rng.random_range(0.85..0.99);
    }
    let g = Mat::from_fn(n, n, |_, _| normal(rng));
    let qm = g.qr().compute_thin_Q();
    let a = &qm * &m * qm.transpose();
    let b = Mat::from_fn(n, r, |_, _| normal(rng));
    let c = Mat::from_fn(q, n, |_, _| normal(rng));
    let d = Mat::from_fn(q, r, |_, _| if with_d { normal(rng) } else { 0.0 });
    StateSpace::with_default_names(a, b, c, d, 0.01).unwrap()
}

/// Largest distance from an eigenvalue of one set to its match in the other (greedy).
pub fn eig_distance(a: &[c64], b: &[c64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut used = vec![false; b.len()];
    let mut worst: f64 = 0.0;
    for x in a {
        let (k, d) = b
            .iter()
            .enumerate()
            .filter(|(k, _)| !used[*k])
            .map(|(k, y)| (k, (x - y).norm()))
            .min_by(|p, q| p.1.total_cmp(&q.1))
            .unwrap();
        used[k] = true;
        worst = worst.max(d);
    }
    worst
}

#[test]
fn exact_markov_parameters_of_random_systems() {
    for seed in 0..60u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let n = rng.random_range(1..=40);
        let r = rng.random_range(1..=4);
        let q = rng.random_range(1..=6);
        let sys = random_system(&mut rng, n, r, q, seed % 2 == 0);
        let alpha = n.div_ceil(q) + 10;
        let beta = n.div_ceil(r) + 10;
        let markov = sys.markov(alpha + beta + 1);
        let real = era::realize(
            &markov,
            &era::EraParams {
                alpha: Some(alpha),
                beta: Some(beta),
                ..Default::default()
            },
        )
        .unwrap();
        // Exact Markov parameters: the singular values drop to rounding after n.
        assert_eq!(
            real.order(),
            n,
            "seed {seed}: order chosen from {:?}",
            real.hankel_singular_values
        );
        let id = StateSpace::with_default_names(
            real.a.clone(),
            real.b.clone(),
            real.c.clone(),
            real.d.clone(),
            0.01,
        )
        .unwrap();
        let dist = eig_distance(&id.poles(), &sys.poles());
        assert!(
            dist < 1e-8,
            "seed {seed} n {n}: eigenvalues off by {dist:e}"
        );
        let count = 3 * n + 1;
        let (got, exact) = (id.markov(count), sys.markov(count));
        let scale = exact.iter().map(|m| m.norm_l2()).fold(0.0, f64::max);
        for k in 0..count {
            let err = (&got[k] - &exact[k]).norm_l2() / scale;
            assert!(err < 1e-8, "seed {seed}: Y_{k} off by {err:e}");
        }
    }
}

#[test]
fn okid_then_era_on_noise_free_records() {
    for seed in 0..40u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(500 + seed);
        let n = rng.random_range(2..=40);
        let r = rng.random_range(1..=4);
        let q = rng.random_range(1..=6);
        let sys = random_system(&mut rng, n, r, q, seed % 2 == 1);
        let l = n.div_ceil(q) + 2;
        let len = 3 * (r + l * (r + q)) + 100;
        let u: Vec<Vec<f64>> = (0..r)
            .map(|_| (0..len).map(|_| normal(&mut rng)).collect())
            .collect();
        let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        let y = sys.simulate(&ur, None);
        let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
        let rec = lti::IoRecord {
            inputs: &ur,
            outputs: &yr,
        };
        let markov = okid::identify(
            &[rec],
            &okid::OkidParams {
                observer_order: Some(l),
                ..Default::default()
            },
        )
        .unwrap();
        let alpha = n.div_ceil(q) + 10;
        let beta = n.div_ceil(r) + 10;
        let ys = markov.system(alpha + beta + 1);
        let real = era::realize(
            &ys,
            &era::EraParams {
                order: Some(n),
                alpha: Some(alpha),
                beta: Some(beta),
                data_correlation: None,
            },
        )
        .unwrap();
        let id = StateSpace::with_default_names(real.a, real.b, real.c, real.d, 0.01).unwrap();
        let dist = eig_distance(&id.poles(), &sys.poles());
        let okid_err = {
            let (got, exact) = (markov.system(3 * n + 1), sys.markov(3 * n + 1));
            let scale = exact.iter().map(|m| m.norm_l2()).fold(0.0, f64::max);
            (0..=3 * n)
                .map(|k| (&got[k] - &exact[k]).norm_l2() / scale)
                .fold(0.0, f64::max)
        };
        // Noise-free data with l q > n are rank-deficient, so OKID takes its orthogonal
        // solve, whose Markov parameters are good to about 1e-9 here (relative cut-off 1e-10
        // times the spread of the singular values); eigenvalues of these lightly damped
        // random systems amplify that about tenfold. A wrong formula is off by 1e-2 or more.
        assert!(
            dist < 5e-8,
            "seed {seed} n {n} r {r} q {q}: eigenvalues off by {dist:e} (OKID Markov error {okid_err:e}, {:?} solve, condition {:e})",
            markov.diagnostics.solver, markov.diagnostics.gram_condition
        );
        let (got, exact) = (id.markov(3 * n + 1), sys.markov(3 * n + 1));
        let scale = exact.iter().map(|m| m.norm_l2()).fold(0.0, f64::max);
        for k in 0..=3 * n {
            let err = (&got[k] - &exact[k]).norm_l2() / scale;
            assert!(err < 1e-8, "seed {seed}: Y_{k} off by {err:e}");
        }
    }
}

#[test]
fn order_beyond_the_hankel_is_an_error() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let sys = random_system(&mut rng, 6, 1, 1, false);
    let markov = sys.markov(9);
    let err = era::realize(
        &markov,
        &era::EraParams {
            order: Some(6),
            alpha: Some(4),
            beta: Some(4),
            data_correlation: None,
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            era::EraError::OrderTooLarge {
                order: 6,
                max: 4,
                ..
            }
        ),
        "{err}"
    );
    let err = era::realize(
        &markov,
        &era::EraParams {
            alpha: Some(5),
            beta: Some(5),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(err, era::EraError::TooFewMarkov { .. }), "{err}");
}

#[test]
fn modes_of_a_known_oscillator() {
    // One mode at 5 Hz, 2% damping, sampled at 100 Hz, two outputs in phase.
    let (f, zeta, dt) = (5.0, 0.02, 0.01);
    let w = 2.0 * std::f64::consts::PI * f;
    let ac = Mat::from_fn(2, 2, |i, j| match (i, j) {
        (0, 1) => 1.0,
        (1, 0) => -w * w,
        (1, 1) => -2.0 * zeta * w,
        _ => 0.0,
    });
    let bc = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
    let c = Mat::from_fn(2, 2, |i, j| if j == 0 { [1.0, -0.5][i] } else { 0.0 });
    let sys = lti::zoh::discretize(
        &ac,
        &bc,
        &c,
        &Mat::zeros(2, 1),
        dt,
        vec!["u".into()],
        vec!["a".into(), "b".into()],
    )
    .unwrap();
    let markov = sys.markov(41);
    let real = era::realize(&markov, &Default::default()).unwrap();
    assert_eq!(real.order(), 2);
    let modes = era::modes(&real, dt).unwrap();
    assert_eq!(modes.len(), 1);
    let m = &modes[0];
    let fd_exact = f; // |s| is the undamped natural frequency
    assert!(
        (m.frequency_hz - fd_exact).abs() < 1e-9,
        "{}",
        m.frequency_hz
    );
    assert!((m.damping_ratio - zeta).abs() < 1e-9, "{}", m.damping_ratio);
    assert!(
        (m.shape[1][0] + 0.5).abs() < 1e-9 && m.shape[1][1].abs() < 1e-9,
        "{:?}",
        m.shape
    );
    assert!(
        m.mpc > 1.0 - 1e-9 && m.emac > 1.0 - 1e-6,
        "{} {}",
        m.mpc,
        m.emac
    );
}

#[test]
fn era_dc_on_noise_free_okid_markov_parameters() {
    for seed in 0..20u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(900 + seed);
        let n = rng.random_range(2..=30);
        let r = rng.random_range(1..=3);
        let q = rng.random_range(1..=4);
        let sys = random_system(&mut rng, n, r, q, seed % 2 == 0);
        let alpha = n.div_ceil(q) + 10;
        let beta = n.div_ceil(r) + 10;
        let xi = 1 + (seed as usize % 3);
        let markov = sys.markov(alpha + beta + 2 * xi + 2);
        let real = era::realize(
            &markov,
            &era::EraParams {
                order: Some(n),
                alpha: Some(alpha),
                beta: Some(beta),
                data_correlation: Some(xi),
            },
        )
        .unwrap();
        let id = StateSpace::with_default_names(real.a, real.b, real.c, real.d, 0.01).unwrap();
        let dist = eig_distance(&id.poles(), &sys.poles());
        assert!(
            dist < 1e-8,
            "seed {seed} n {n}: ERA/DC eigenvalues off by {dist:e}"
        );
        let (got, exact) = (id.markov(3 * n + 1), sys.markov(3 * n + 1));
        let scale = exact.iter().map(|m| m.norm_l2()).fold(0.0, f64::max);
        for k in 0..=3 * n {
            let err = (&got[k] - &exact[k]).norm_l2() / scale;
            assert!(err < 1e-8, "seed {seed}: ERA/DC Y_{k} off by {err:e}");
        }
    }
}
