//! OKID on a 50,000-sample record, 2 inputs, 2 outputs, of a 160-state lightly damped
//! structure, against a dense least-squares baseline (the data matrix formed and solved by
//! Householder QR) in the same run.
//!
//! `cargo bench -p okid`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use faer::linalg::solvers::SolveLstsq;
use faer::Mat;
use okid::{identify, IoRecord, OkidParams, Solver};
use std::hint::black_box;

fn record() -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let sys = testbeds::random::structure(160, 2, 2, true, 7);
    let mut rng = testbeds::signals::rng(8);
    let u = testbeds::signals::white_noise(&mut rng, 2, 50_000, 1.0);
    let refs: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let mut y = sys.simulate(&refs, None);
    testbeds::signals::add_relative_noise(&mut rng, &mut y, 0.01);
    (u, y)
}

/// The dense baseline: form the `(N - l) x (r + l (r + q))` data matrix, solve by QR.
fn dense(u: &[&[f64]], y: &[&[f64]], l: usize) -> Mat<f64> {
    let (r, q, n) = (u.len(), y.len(), u[0].len());
    let m = r + l * (r + q);
    let phi = Mat::from_fn(n - l, m, |row, col| {
        let k = row + l;
        if col < r {
            return u[col][k];
        }
        let (lag, ch) = ((col - r) / (r + q) + 1, (col - r) % (r + q));
        if ch < r {
            u[ch][k - lag]
        } else {
            y[ch - r][k - lag]
        }
    });
    let rhs = Mat::from_fn(n - l, q, |row, c| y[c][row + l]);
    phi.qr().solve_lstsq(&rhs)
}

fn bench(c: &mut Criterion) {
    let (u, y) = record();
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let rec = [IoRecord {
        inputs: &ur,
        outputs: &yr,
    }];
    let mut g = c.benchmark_group("okid 50k samples r=q=2");
    g.sample_size(10);
    for l in [100usize, 200] {
        let params = OkidParams {
            observer_order: Some(l),
            solver: Solver::Cholesky,
            ..Default::default()
        };
        g.bench_with_input(
            BenchmarkId::new("fdi (Gram by correlations + Cholesky)", l),
            &l,
            |b, _| b.iter(|| identify(black_box(&rec), &params).unwrap()),
        );
        g.bench_with_input(
            BenchmarkId::new("dense baseline (data matrix + QR)", l),
            &l,
            |b, &l| b.iter(|| dense(black_box(&ur), &yr, l)),
        );
    }
    let params = OkidParams {
        observer_order: Some(1000),
        solver: Solver::Cholesky,
        ..Default::default()
    };
    g.bench_function(
        BenchmarkId::new("fdi (Gram by correlations + Cholesky)", 1000),
        |b| b.iter(|| identify(black_box(&rec), &params).unwrap()),
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
