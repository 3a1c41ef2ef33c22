//! Scaling curves of every step (docs/performance.md): OKID against record length and
//! observer order, ERA against order, synthesis against n, r and q, the residual filter
//! against p and q, and the machine's own limits (dense matrix product, memory read).
//!
//! `cargo bench -p fdi-perf --bench scaling`; `scripts/scaling.sh` runs it and plots.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use faer::{Accum, Mat, Par};
use fdi_perf::sweep::*;
use fdi_perf::{okid_record, structure, white};
use imatrix::{synthesize, SynthesisParams};
use lti::IoRecord;
use okid::{OkidParams, Solver};
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Duration;

fn slow<'a>(
    c: &'a mut Criterion,
    name: &str,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(4));
    g
}

fn okid_fit(u: &[&[f64]], y: &[&[f64]], l: usize) -> okid::Markov {
    let rec = [IoRecord {
        inputs: u,
        outputs: y,
    }];
    okid::identify(
        &rec,
        &OkidParams {
            observer_order: Some(l),
            solver: Solver::Cholesky,
            ..Default::default()
        },
    )
    .expect("OKID on a well-excited record")
}

/// OKID at `l = 100`, `r = q = 2`, against the record length.
fn okid_length(c: &mut Criterion) {
    let lengths = OKID_LENGTH;
    let (u, y) = okid_record(lengths[lengths.len() - 1], 2, 2, 1);
    let mut g = slow(c, "okid-length");
    for &n in &lengths {
        let ur: Vec<&[f64]> = u.iter().map(|ch| &ch[..n]).collect();
        let yr: Vec<&[f64]> = y.iter().map(|ch| &ch[..n]).collect();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| okid_fit(black_box(&ur), black_box(&yr), OKID_LAGS))
        });
    }
    g.finish();
}

/// OKID on 200,000 samples, `r = q = 2`, against the observer order.
fn okid_order(c: &mut Criterion) {
    let (u, y) = okid_record(OKID_ORDER_SAMPLES, 2, 2, 2);
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let mut g = slow(c, "okid-order");
    for l in OKID_ORDER {
        g.bench_with_input(BenchmarkId::from_parameter(l), &l, |b, &l| {
            b.iter(|| okid_fit(black_box(&ur), black_box(&yr), l))
        });
    }
    g.finish();
}

/// ERA of order `n` from exact Markov parameters, Hankel `n x n` blocks, `r = q = 2`.
fn era_order(c: &mut Criterion) {
    let mut g = slow(c, "era-order");
    for n in ERA_ORDER {
        let sys = structure(n, 2, 2, 3);
        let ys = sys.markov(2 * n + 2);
        let params = era::EraParams {
            order: Some(n),
            alpha: Some(n),
            beta: Some(n),
            data_correlation: None,
        };
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| era::realize(black_box(&ys), &params).expect("ERA"))
        });
    }
    g.finish();
}

fn synthesis_group(c: &mut Criterion, name: &str, cases: &[(usize, usize, usize, usize)]) {
    let mut g = slow(c, name);
    for &(param, n, r, q) in cases {
        let sys = structure(n, r, q, 4);
        g.bench_with_input(BenchmarkId::from_parameter(param), &param, |b, _| {
            b.iter(|| synthesize(black_box(&sys), &SynthesisParams::default()).expect("synthesis"))
        });
    }
    g.finish();
}

/// Synthesis at the minimal horizon: against `n` (`r = q = 2`, so `p = n`), against `r`
/// (`n = 64`, `q = r + 1`, so `p = 32`), against `q` (`n = 160`, `r = 2`, `p = 160 / (q - 1)`).
fn synthesis(c: &mut Criterion) {
    let by_n: Vec<_> = [40usize, 80, 160, 320, 640]
        .iter()
        .map(|&n| (n, n, 2, 2))
        .collect();
    synthesis_group(c, "synthesis-n", &by_n);
    let by_r: Vec<_> = [1usize, 2, 4, 8, 16]
        .iter()
        .map(|&r| (r, 64, r, r + 1))
        .collect();
    synthesis_group(c, "synthesis-r", &by_r);
    let by_q: Vec<_> = [2usize, 3, 5, 9, 17, 33]
        .iter()
        .map(|&q| (q, 160, 2, q))
        .collect();
    synthesis_group(c, "synthesis-q", &by_q);
}

/// Batch residual filter over 200,000 samples (rayon over actuators), `r = 2`: against the
/// horizon `p` (`q = 2`) and against `q` (`p = 40`).
fn monitor(c: &mut Criterion) {
    let len = MONITOR_SAMPLES;
    let run = |c: &mut Criterion, name: &str, cases: &[(usize, usize, usize)]| {
        let mut g = slow(c, name);
        g.throughput(Throughput::Elements(len as u64));
        for &(param, p, q) in cases {
            let sys = structure(20, 2, q, 5);
            let det = synthesize(
                &sys,
                &SynthesisParams {
                    horizon: Some(p),
                    ..Default::default()
                },
            )
            .expect("synthesis");
            let y = white(q, len, 6);
            let u = white(2, len, 7);
            let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
            let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
            g.bench_with_input(BenchmarkId::from_parameter(param), &param, |b, _| {
                b.iter(|| imatrix::residuals(black_box(&det), &yr, &ur).expect("residuals"))
            });
        }
        g.finish();
    };
    let by_p: Vec<_> = [20usize, 40, 80, 160, 320, 640]
        .iter()
        .map(|&p| (p, p, 2))
        .collect();
    run(c, "monitor-p", &by_p);
    let by_q: Vec<_> = MONITOR_Q.iter().map(|&q| (q, 40, q)).collect();
    run(c, "monitor-q", &by_q);
}

/// The machine: a 1024 x 1024 dense product (faer, all threads: the flop rate a dense
/// kernel can reach) and a parallel sum over 256 MiB (the memory read bandwidth).
fn machine(c: &mut Criterion) {
    let mut g = slow(c, "machine");
    let n = 1024;
    let a = Mat::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
    let b2 = Mat::from_fn(n, n, |i, j| ((i * 5 + j) % 13) as f64 - 6.0);
    let mut out = Mat::<f64>::zeros(n, n);
    g.throughput(Throughput::Elements((2 * n * n * n) as u64));
    g.bench_function("matmul-1024", |b| {
        b.iter(|| {
            faer::linalg::matmul::matmul(
                out.as_mut(),
                Accum::Replace,
                a.as_ref(),
                b2.as_ref(),
                1.0,
                Par::rayon(0),
            );
            black_box(out[(0, 0)])
        })
    });
    let big: Vec<f64> = (0..(32usize << 20)).map(|k| (k % 17) as f64).collect();
    g.throughput(Throughput::Bytes((big.len() * 8) as u64));
    g.bench_function("read-256MiB", |b| {
        b.iter(|| {
            black_box(
                big.par_chunks(1 << 16)
                    .map(|ch| ch.iter().sum::<f64>())
                    .sum::<f64>(),
            )
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    machine,
    okid_length,
    okid_order,
    era_order,
    synthesis,
    monitor
);
criterion_main!(benches);
