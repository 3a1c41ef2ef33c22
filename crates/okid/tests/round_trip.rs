//! Round trip: noise-free records of known systems give back their Markov parameters.
//!
//! A recovery that drops the `Ybar2_k D` term (as mdof 0.0.23's does) fails here as soon as
//! `D != 0`: `C B` is then off by `Ybar2_1 D`.

use faer::Mat;
use lti::StateSpace;
use okid::{identify, IoRecord, OkidParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Inputs and outputs of one record.
type Channels = (Vec<Vec<f64>>, Vec<Vec<f64>>);
type ChannelRefs<'a> = (Vec<&'a [f64]>, Vec<&'a [f64]>);

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

fn random_system(rng: &mut ChaCha8Rng, n: usize, r: usize, q: usize, with_d: bool) -> StateSpace {
    let g = Mat::from_fn(n, n, |_, _| normal(rng));
    let rho = g
        .eigenvalues()
        .unwrap()
        .iter()
        .map(|l| l.norm())
        .fold(0.0, f64::max);
    let radius = rng.random_range(0.5..0.95);
    let a = Mat::from_fn(n, n, |i, j| g[(i, j)] * radius / rho);
    let b = Mat::from_fn(n, r, |_, _| normal(rng));
    let c = Mat::from_fn(q, n, |_, _| normal(rng));
    let d = Mat::from_fn(q, r, |_, _| if with_d { normal(rng) } else { 0.0 });
    StateSpace::with_default_names(a, b, c, d, 0.01).unwrap()
}

fn max_norm(m: &[Mat<f64>]) -> f64 {
    m.iter().map(|x| x.norm_l2()).fold(0.0, f64::max)
}

#[test]
fn markov_parameters_of_random_systems() {
    let mut worst: f64 = 0.0;
    for seed in 0..60u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = rng.random_range(1..=40);
        let r = rng.random_range(1..=4);
        let q = rng.random_range(1..=6);
        let with_d = seed % 2 == 0;
        let sys = random_system(&mut rng, n, r, q, with_d);
        let l = n.div_ceil(q) + rng.random_range(0..=3);
        let m = r + l * (r + q);
        // Two records, to check that no lag runs across them.
        let lens = [2 * m + 50, m + 80];
        let data: Vec<Channels> = lens
            .iter()
            .map(|&len| {
                let u: Vec<Vec<f64>> = (0..r)
                    .map(|_| (0..len).map(|_| normal(&mut rng)).collect())
                    .collect();
                let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
                let x0: Vec<f64> = (0..n).map(|_| normal(&mut rng)).collect();
                let y = sys.simulate(&ur, Some(&x0));
                (u, y)
            })
            .collect();
        let refs: Vec<ChannelRefs> = data
            .iter()
            .map(|(u, y)| {
                (
                    u.iter().map(Vec::as_slice).collect(),
                    y.iter().map(Vec::as_slice).collect(),
                )
            })
            .collect();
        let recs: Vec<IoRecord> = refs
            .iter()
            .map(|(u, y)| IoRecord {
                inputs: u,
                outputs: y,
            })
            .collect();
        let markov = identify(
            &recs,
            &OkidParams {
                observer_order: Some(l),
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let count = 3 * n + 1;
        let got = markov.system(count);
        let exact = sys.markov(count);
        let scale = max_norm(&exact);
        let mut seed_worst: f64 = 0.0;
        for k in 0..count {
            seed_worst = seed_worst.max((&got[k] - &exact[k]).norm_l2() / scale);
            let err = (&got[k] - &exact[k]).norm_l2() / scale;
            worst = worst.max(err);
            assert!(
                err < 1e-8,
                "seed {seed} n {n} r {r} q {q} l {l} D {with_d}: Y_{k} off by {err:e} ({:?})",
                markov.diagnostics.solver
            );
        }
        if seed_worst > 1e-10 {
            let d = &markov.diagnostics;
            eprintln!("seed {seed} n {n} r {r} q {q} l {l}: {seed_worst:e} ({:?}, condition {:e}, rank {} of {})", d.solver, d.gram_condition, d.rank, d.unknowns);
        }
    }
    eprintln!("worst relative Markov error: {worst:e}");
}
