//! ERA at order 160 from Markov parameters of a 160-state structure, 2 inputs, 2 outputs;
//! and the defaults' Hankel factorization: the leading 400 triplets (800 values) of a
//! 2000 x 2000 Hankel matrix (1000 x 1000 blocks) by its Gram matrix
//! (`era::leading::gram_svd`: what `fdi identify` runs at its defaults on two outputs, there
//! with the Gram matrix by `era::leading::hankel_gram_lower`'s recursion), with
//! faer's own kernels on one thread as the front ends run them (`lti::threads`); and the
//! stabilization sweep of `--order 160 --observer-order 200` ([`sweep`]); the whole
//! factorization at the defaults for two and three outputs (`era::Factored::new`); and the
//! eigenvalues of a tridiagonal matrix that size ([`tridiagonal`]).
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

fn gram(c: &mut Criterion) {
    // As the front ends run it: faer's own kernels on one thread, fdi's pieces in parallel.
    faer::set_global_parallelism(faer::Par::Seq);
    let noisy = noisy_markov(2, 7);
    sweep(c, &noisy);
    let h = era::hankel(&noisy, 1000, 1000, 0);
    let mut g = c.benchmark_group("era hankel 2000x2000");
    g.sample_size(10);
    g.bench_function("gram_svd 800 values, 400 vectors", |b| {
        b.iter(|| era::leading::gram_svd(black_box(h.as_ref()), 800, 400).unwrap())
    });
    g.finish();
    // The whole factorization `fdi identify` runs at its defaults (orders up to 400): the
    // Gram matrix by its recursion, its leading triplets, and the shifted core; on the
    // 2000 x 2000 Hankel matrix of two outputs and the 3000 x 2000 one of three.
    let mut g = c.benchmark_group("era factored 1000x1000 blocks");
    g.sample_size(10);
    for q in [2, 3] {
        let markov = if q == 2 {
            noisy.clone()
        } else {
            noisy_markov(q, 7)
        };
        g.bench_with_input(BenchmarkId::new("outputs", q), &markov, |b, markov| {
            b.iter(|| era::Factored::new(black_box(markov), 1000, 1000, Some(400)).unwrap())
        });
    }
    g.finish();
    // Beyond the Gram path (the smaller side over 3000): the randomized sketch of a
    // 4000 x 3200 Hankel matrix (four outputs, 1000 x 1600 blocks, orders up to 400), as
    // `fdi identify --alpha 1000 --beta 1600` runs it on four outputs.
    let markov = noisy_markov(4, 7);
    let mut g = c.benchmark_group("era factored 1000x1600 blocks, sketch");
    g.sample_size(10);
    g.bench_function("outputs/4", |b| {
        b.iter(|| era::Factored::new(black_box(&markov), 1000, 1600, Some(400)).unwrap())
    });
    g.finish();
    // The other side's 400 vectors from the kept ones (`U = H V`, before the scaling by
    // `S^-1`) on the three-output 3000 x 2000 Hankel matrix: the dense product with the
    // filled matrix, and by FFT from the Markov parameters (`era::hankel_product`).
    let markov = noisy_markov(3, 7);
    let h = era::hankel(&markov, 1000, 1000, 0);
    let v = faer::Mat::from_fn(2000, 400, |i, j| ((i * 7 + j * 13) % 17) as f64 - 8.0);
    let mut g = c.benchmark_group("era far side 3000x2000, 400 vectors");
    g.sample_size(10);
    g.bench_function("dense product", |b| {
        b.iter(|| era::leading::product(black_box(h.as_ref()), v.as_ref()))
    });
    g.bench_function("by FFT", |b| {
        b.iter(|| {
            era::hankel_product::HankelProduct::new(black_box(&markov), 1000, 1000)
                .times(v.as_ref())
        })
    });
    g.finish();
}

/// 2601 Markov parameters of a random 160-state structure with two inputs and `q` outputs,
/// with 1% noise, as identified ones: a slowly decaying tail of singular values, not a
/// rank-160 matrix.
fn noisy_markov(q: usize, seed: u64) -> Vec<faer::Mat<f64>> {
    let sys = testbeds::random::structure(160, 2, q, true, seed);
    let markov = sys.markov(2601);
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let scale = markov.iter().map(|y| y.norm_l2()).fold(0.0, f64::max) * 1e-2;
    markov
        .iter()
        .map(|y| {
            faer::Mat::from_fn(y.nrows(), y.ncols(), |i, j| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                y[(i, j)] + scale * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
            })
        })
        .collect()
}

/// The stabilization sweep `fdi identify --order 160 --observer-order 200` runs: the orders
/// of [`era::stabilization::order_sweep`] up to 400, each
/// order's eigendecomposition in parallel on rayon's threads, from one factorization of the
/// 200 x 200-block Hankel matrix of the noisy Markov parameters.
fn sweep(c: &mut Criterion, markov: &[faer::Mat<f64>]) {
    let f = era::Factored::new(markov, 200, 200, Some(400)).unwrap();
    let orders = era::stabilization::order_sweep(400);
    let mut g = c.benchmark_group("era sweep");
    g.sample_size(20);
    g.bench_function("orders to 400 from 200 x 200 blocks", |b| {
        b.iter(|| era::stabilization_of(black_box(&f), &orders, 0.001).unwrap())
    });
    g.finish();
}

/// The eigenvalues of a 2000-square symmetric tridiagonal matrix graded as a Gram matrix's
/// (six decades), by the root-free QL/QR iteration the Gram path runs
/// (`era::tridiagonal_eigenvalues`) and by faer's QR algorithm with rotations, without
/// vectors, for comparison.
fn tridiagonal(c: &mut Criterion) {
    let n = 2000;
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let diag: Vec<f64> = (0..n)
        .map(|i| 10f64.powf(-6.0 * i as f64 / n as f64) * (1.0 + 0.1 * uniform()))
        .collect();
    let sub: Vec<f64> = (0..n - 1)
        .map(|i| 0.3 * (diag[i] * diag[i + 1]).sqrt() * (uniform() - 0.5))
        .collect();
    let mut g = c.benchmark_group("tridiagonal eigenvalues 2000");
    g.sample_size(20);
    g.bench_function("root-free QL/QR", |b| {
        b.iter(|| era::tridiagonal_eigenvalues::eigenvalues(black_box(&diag), &sub).unwrap())
    });
    g.bench_function("faer QR, no vectors", |b| {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::linalg::evd::{self, ComputeEigenvectors, SelfAdjointEvdParams};
        let d = faer::Col::<f64>::from_fn(n, |i| diag[i]);
        let e = faer::Col::<f64>::from_fn(n, |i| if i + 1 < n { sub[i] } else { 0.0 });
        let params = faer::Spec::<SelfAdjointEvdParams, f64>::default();
        let mut mem = MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
            n,
            ComputeEigenvectors::No,
            faer::Par::Seq,
            params,
        ));
        b.iter(|| {
            let mut s = faer::diag::Diag::<f64>::zeros(n);
            evd::tridiagonal_self_adjoint_evd(
                black_box(d.as_diagonal()),
                e.as_diagonal(),
                s.as_mut(),
                None,
                faer::Par::Seq,
                MemStack::new(&mut mem),
                params,
            )
            .unwrap();
            s
        })
    });
    g.finish();
}

criterion_group!(benches, bench, gram, tridiagonal);
criterion_main!(benches);
