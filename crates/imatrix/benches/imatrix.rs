//! Synthesis at the paper's truss size and residual-filter throughput.
//!
//! `cargo bench -p imatrix`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use imatrix::{synthesize, ResidualFilter, SynthesisParams, Variant};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::hint::black_box;

fn structure(n: usize, r: usize, q: usize, seed: u64) -> lti::StateSpace {
    testbeds::random::structure(n, r, q, true, seed)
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

/// The size of a design search's largest candidates on Painter Street (order 344, horizon
/// 344, three inputs and three outputs: three 1032-square interaction systems), with faer's
/// own kernels on one thread as the front ends run them.
fn bench_synthesis_large(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let sys = structure(344, 3, 3, 4);
    let params = SynthesisParams {
        horizon: Some(344),
        variant: Some(Variant::Acceleration),
        ..Default::default()
    };
    let mut g = c.benchmark_group("synthesize n=344 q=r=3 p=344");
    g.sample_size(10);
    g.bench_function("three 1032-square systems", |b| {
        b.iter(|| synthesize(black_box(&sys), &params).unwrap())
    });
    g.finish();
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
        let mut f = ResidualFilter::new(&det).unwrap();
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

criterion_group!(
    benches,
    bench_synthesis,
    bench_synthesis_large,
    bench_filter
);

criterion_main!(benches);
