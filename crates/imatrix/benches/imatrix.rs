//! Synthesis at the paper's truss size and residual-filter throughput.
//!
//! `cargo bench -p imatrix`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use faer::Mat;
use imatrix::{synthesize, ResidualFilter, SynthesisParams, Variant};
use lti::StateSpace;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::hint::black_box;

/// A lightly damped modal system: `n / 2` modes from 10 to 400 Hz at 1 ms, like the truss.
fn structure(n: usize, r: usize, q: usize, seed: u64) -> StateSpace {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut normal = move || -> f64 { StandardNormal.sample(&mut rng) };
    let dt = 1e-3;
    let modes = n / 2;
    let mut a = Mat::<f64>::zeros(n, n);
    for k in 0..modes {
        let f = 10.0 * (40.0f64).powf(k as f64 / (modes.max(2) - 1) as f64);
        let (w, zeta) = (2.0 * std::f64::consts::PI * f, 0.01);
        let (re, im) = (-zeta * w * dt, w * dt * (1.0 - zeta * zeta).sqrt());
        let (mag, c, s) = (re.exp(), im.cos(), im.sin());
        a[(2 * k, 2 * k)] = mag * c;
        a[(2 * k, 2 * k + 1)] = -mag * s;
        a[(2 * k + 1, 2 * k)] = mag * s;
        a[(2 * k + 1, 2 * k + 1)] = mag * c;
    }
    let b = Mat::from_fn(n, r, |_, _| normal());
    let c = Mat::from_fn(q, n, |_, _| normal());
    let d = Mat::from_fn(q, r, |_, _| normal());
    StateSpace::with_default_names(a, b, c, d, dt).unwrap()
}

fn bench_synthesis(c: &mut Criterion) {
    let sys = structure(160, 2, 2, 1);
    let params = SynthesisParams {
        horizon: Some(160),
        variant: Some(Variant::Acceleration),
        ..Default::default()
    };
    c.bench_function("synthesize n=160 q=r=2 p=160", |b| {
        b.iter(|| synthesize(black_box(&sys), &params).unwrap())
    });
}

fn bench_filter(c: &mut Criterion) {
    let sys = structure(160, 2, 2, 2);
    let det = synthesize(
        &sys,
        &SynthesisParams {
            horizon: Some(160),
            ..Default::default()
        },
    )
    .unwrap();
    let len = 200_000;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut noise = |_| -> Vec<f64> { (0..len).map(|_| StandardNormal.sample(&mut rng)).collect() };
    let y: Vec<Vec<f64>> = (0..2).map(&mut noise).collect();
    let u: Vec<Vec<f64>> = (0..2).map(&mut noise).collect();
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();

    let mut g = c.benchmark_group("residual filter p=160 q=2 r=2");
    // Elements: samples per actuator (each sample produces one residual per actuator).
    g.throughput(Throughput::Elements((len * 2) as u64));
    g.bench_function(BenchmarkId::new("batch (rayon over actuators)", len), |b| {
        b.iter(|| imatrix::residuals(black_box(&det), &yr, &ur).unwrap())
    });
    g.bench_function(BenchmarkId::new("streaming (one thread)", len), |b| {
        let mut f = ResidualFilter::new(&det);
        let mut acc = 0.0;
        b.iter(|| {
            f.reset();
            for k in 0..len {
                if let Some(e) = f.push(&[y[0][k], y[1][k]], &[u[0][k], u[1][k]]) {
                    acc += e[0];
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, bench_synthesis, bench_filter);
criterion_main!(benches);
