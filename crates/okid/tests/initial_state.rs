//! `InitialState::Rest`: the least squares over every sample with zero history, checked
//! against the explicit zero-padded data matrix solved by QR, and shown to be the wrong
//! assumption for a record that does not start from rest.

use faer::prelude::SolveLstsq;
use faer::Mat;
use lti::StateSpace;
use okid::{identify, InitialState, IoRecord, OkidParams, Solver};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// A stable 6-state system with D, 2 inputs, 2 outputs.
fn system(rng: &mut ChaCha8Rng) -> StateSpace {
    let n = 6;
    let mut a = Mat::<f64>::zeros(n, n);
    for (k, (radius, angle)) in [(0.95f64, 0.3f64), (0.9, 1.1), (0.8, 2.0)]
        .into_iter()
        .enumerate()
    {
        let (c, s) = (angle.cos() * radius, angle.sin() * radius);
        a[(2 * k, 2 * k)] = c;
        a[(2 * k, 2 * k + 1)] = -s;
        a[(2 * k + 1, 2 * k)] = s;
        a[(2 * k + 1, 2 * k + 1)] = c;
    }
    let b = Mat::from_fn(n, 2, |_, _| normal(rng));
    let c = Mat::from_fn(2, n, |_, _| normal(rng));
    let d = Mat::from_fn(2, 2, |_, _| normal(rng));
    StateSpace::with_default_names(a, b, c, d, 0.01).unwrap()
}

fn record(
    sys: &StateSpace,
    rng: &mut ChaCha8Rng,
    len: usize,
    x0: Option<&[f64]>,
    noise: f64,
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let u: Vec<Vec<f64>> = (0..2)
        .map(|_| (0..len).map(|_| normal(rng)).collect())
        .collect();
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let mut y = sys.simulate(&ur, x0);
    for ch in &mut y {
        for v in ch.iter_mut() {
            *v += noise * normal(rng);
        }
    }
    (u, y)
}

fn slices(channels: &[Vec<f64>]) -> Vec<&[f64]> {
    channels.iter().map(Vec::as_slice).collect()
}

#[test]
fn rest_is_the_zero_padded_least_squares() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let sys = system(&mut rng);
    let (u, y) = record(&sys, &mut rng, 300, None, 0.05);
    let (ur, yr) = (slices(&u), slices(&y));
    let rec = [IoRecord {
        inputs: &ur,
        outputs: &yr,
    }];
    let l = 5;
    let (r, q, n) = (2, 2, 300);
    // Zero-padded data matrix, regressor order [u(k); u(k-1); y(k-1); ...], solved by QR.
    let m = r + l * (r + q);
    let at = |ch: &[f64], k: isize| if k < 0 { 0.0 } else { ch[k as usize] };
    let v = Mat::from_fn(n, m, |k, s| {
        let k = k as isize;
        if s < r {
            return u[s][k as usize];
        }
        let (j, a) = ((s - r) / (r + q) + 1, (s - r) % (r + q));
        let ch = if a < r { &u[a] } else { &y[a - r] };
        at(ch, k - j as isize)
    });
    let rhs = Mat::from_fn(n, q, |k, c| y[c][k]);
    let theta = v.qr().solve_lstsq(&rhs); // m x q
    for solver in [Solver::Cholesky, Solver::Spectral, Solver::Orthogonal] {
        let markov = identify(
            &rec,
            &OkidParams {
                observer_order: Some(l),
                initial_state: InitialState::Rest,
                solver,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(markov.diagnostics.equations, n, "{solver:?}");
        let d = markov.d();
        for c in 0..q {
            for j in 0..r {
                let e = (d[(c, j)] - theta[(j, c)]).abs();
                assert!(e < 1e-10, "{solver:?}: D[{c},{j}] off by {e:e}");
            }
        }
        for jl in 1..=l {
            let off = r + (jl - 1) * (r + q);
            let (y1, y2) = (
                &markov.observer_input()[jl - 1],
                &markov.observer_output()[jl - 1],
            );
            for c in 0..q {
                for a in 0..r {
                    let e = (y1[(c, a)] - theta[(off + a, c)]).abs();
                    assert!(e < 1e-10, "{solver:?}: Ybar1_{jl} off by {e:e}");
                }
                for b in 0..q {
                    let e = (y2[(c, b)] - theta[(off + r + b, c)]).abs();
                    assert!(e < 1e-10, "{solver:?}: Ybar2_{jl} off by {e:e}");
                }
            }
        }
    }
    // The default (unknown history) uses l fewer equations and a different solution.
    let unknown = identify(
        &rec,
        &OkidParams {
            observer_order: Some(l),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(unknown.diagnostics.equations, n - l);
    assert!((unknown.d()[(0, 0)] - theta[(0, 0)]).abs() > 1e-8);
}

#[test]
fn rest_is_biased_for_a_record_that_does_not_start_from_rest() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let sys = system(&mut rng);
    let x0: Vec<f64> = (0..6).map(|_| 20.0 * normal(&mut rng)).collect();
    let (u, y) = record(&sys, &mut rng, 400, Some(&x0), 0.0);
    let (ur, yr) = (slices(&u), slices(&y));
    let rec = [IoRecord {
        inputs: &ur,
        outputs: &yr,
    }];
    let exact = sys.markov(10);
    let error = |state| {
        let got = identify(
            &rec,
            &OkidParams {
                observer_order: Some(6),
                initial_state: state,
                ..Default::default()
            },
        )
        .unwrap()
        .system(10);
        (0..10)
            .map(|k| (&got[k] - &exact[k]).norm_l2())
            .fold(0.0, f64::max)
    };
    let unknown = error(InitialState::Unknown);
    let rest = error(InitialState::Rest);
    assert!(unknown < 1e-9, "unknown history: {unknown:e}");
    assert!(rest > 1e-3, "rest assumed wrongly: {rest:e}");
}

#[test]
fn a_record_shorter_than_the_observer_contributes_nothing() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let sys = system(&mut rng);
    let (u, y) = record(&sys, &mut rng, 300, None, 0.05);
    let (u2, y2) = record(&sys, &mut rng, 4, None, 0.05);
    let (uar, yar) = (slices(&u), slices(&y));
    let (ubr, ybr) = (slices(&u2), slices(&y2));
    let recs = [
        IoRecord {
            inputs: &uar,
            outputs: &yar,
        },
        IoRecord {
            inputs: &ubr,
            outputs: &ybr,
        },
    ];
    for solver in [Solver::Cholesky, Solver::Orthogonal] {
        let params = OkidParams {
            observer_order: Some(6),
            solver,
            ..Default::default()
        };
        let both = identify(&recs, &params).unwrap();
        let one = identify(&recs[..1], &params).unwrap();
        assert_eq!(both.diagnostics.equations, 294, "{solver:?}");
        let (a, b) = (both.system(8), one.system(8));
        for k in 0..8 {
            assert!((&a[k] - &b[k]).norm_l2() < 1e-12, "{solver:?}: Y_{k}");
        }
    }
}

#[test]
fn too_little_data_names_the_largest_order_for_each_assumption() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let sys = system(&mut rng);
    let (u, y) = record(&sys, &mut rng, 30, None, 0.05);
    let (ur, yr) = (slices(&u), slices(&y));
    let rec = [IoRecord {
        inputs: &ur,
        outputs: &yr,
    }];
    // l = 10: 42 unknowns per output. Unknown history: 30 - k >= 2 + 4k up to k = 5;
    // from rest: 30 >= 2 + 4k up to k = 7.
    for (state, equations, max_order) in
        [(InitialState::Unknown, 20, 5), (InitialState::Rest, 30, 7)]
    {
        let err = identify(
            &rec,
            &OkidParams {
                observer_order: Some(10),
                initial_state: state,
                ..Default::default()
            },
        )
        .unwrap_err();
        assert_eq!(
            err,
            okid::OkidError::TooLittleData {
                equations,
                unknowns: 42,
                observer_order: 10,
                max_order
            },
            "{state:?}"
        );
    }
}
