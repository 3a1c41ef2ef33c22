//! ERA at order 160 from Markov parameters of a 160-state structure, 2 inputs, 2 outputs.
//!
//! `cargo bench -p era`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use era::{realize, EraParams};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let sys = testbeds::random::structure(160, 2, 2, true, 7);
    let mut g = c.benchmark_group("era order 160 r=q=2");
    g.sample_size(10);
    for blocks in [300usize, 1000] {
        let markov = sys.markov(2 * blocks + 1);
        let params = EraParams {
            order: Some(160),
            alpha: Some(blocks),
            beta: Some(blocks),
            data_correlation: None,
        };
        g.bench_with_input(
            BenchmarkId::new("realize, Hankel blocks", blocks),
            &blocks,
            |b, _| b.iter(|| realize(black_box(&markov), &params).unwrap()),
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
