//! Where identification at its defaults spends its time, against this machine's dense rate
//! (issue #29): on a 50,000-sample truss record with two shakers and two accelerometers (a1,
//! a4; the defaults: observer order 1000, Hankel 1000 x 1000 blocks, the sweep), each stage's
//! floating-point operations by the textbook count of the algorithm it runs, beside the rate
//! faer's matrix product reaches here on one thread (fdi runs faer on one thread:
//! `lti::threads`). A stage far below that rate is bound by memory or by a one-vector
//! (BLAS-2) kernel, not by arithmetic; that is what to make cheaper first.
//!
//! `cargo bench -p fdi-perf --bench stages` (prints the table, then criterion's times of the
//! dense product and the whole identification).

use criterion::{criterion_group, criterion_main, Criterion};
use faer::Mat;
use lti::IoRecord;
use std::hint::black_box;
use std::time::{Duration, Instant};
use testbeds::truss;

/// `2 n^3`: one `n x n` matrix product.
fn gemm_flops(n: usize) -> f64 {
    2.0 * (n as f64).powi(3)
}

/// The dense rate of this machine on one thread, GFLOP/s: the best of three `n x n` products.
fn dense_rate(n: usize) -> f64 {
    let a = Mat::<f64>::from_fn(n, n, |i, j| ((i * 31 + j * 17) % 101) as f64 / 101.0 - 0.5);
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t = Instant::now();
        black_box(&a * &a);
        best = best.min(t.elapsed().as_secs_f64());
    }
    gemm_flops(n) / best / 1e9
}

fn stages(c: &mut Criterion) {
    lti::threads::deterministic();
    let rec = truss::simulate(&truss::SimOptions {
        seed: 29,
        ..Default::default()
    });
    let sensors = [0usize, 3];
    let (u, y) = rec.channels(&sensors);
    let io = [IoRecord {
        inputs: &u,
        outputs: &y,
    }];
    let names = |p: &str| vec![format!("{p}1"), format!("{p}2")];
    let params = sysid::IdentifyParams::default();
    let id = sysid::identify(&io, truss::DT, names("u"), names("a"), &params).expect("identify");
    let rate = dense_rate(1000);

    let (n_samples, r, q) = (y[0].len() as f64, 2.0, 2.0);
    let s = &id.settings;
    let (l, w) = (s.observer_order as f64, r + q);
    let m = s.unknowns as f64;
    let (rows, cols) = ((s.alpha as f64) * q, (s.beta as f64) * r);
    let (big, small) = (rows.max(cols), rows.min(cols));
    let n = id.model.n() as f64;
    let sweep_orders = sysid::order_sweep(sysid::sweep_max(rows as usize, cols as usize));
    // The Hankel factorization keeps the sweep's orders (and the model's), from the leading
    // triplets of its Gram matrix or of a sketch when that pays (`era::leading`).
    let lead = era::leading::LeadingOptions::default();
    let keep = (sysid::sweep_max(rows as usize, cols as usize) as f64)
        .max(n)
        .min(small);
    let sk = era::leading::sketch_columns(keep as usize, small as usize, &lead) as f64;
    // Inverse iteration for the kept vectors where at most half are kept, as
    // `era::leading` takes it.
    let inverse = 2.0 * keep <= small;
    // The Hankel matrix's products with `k` columns by FFT (`era::hankel_product`).
    let fft = era::hankel_product::HankelProduct::transform_length(s.alpha, s.beta);
    let far = |k: usize| {
        era::hankel_product::HankelProduct::product_flops(
            q as usize, r as usize, s.alpha, s.beta, k,
        )
    };
    // Per stage: what it computes, its flop count.
    let counts: Vec<(&str, String, f64)> = vec![
        (
            "okid gram",
            format!("first block row by FFT: (2 w + w^2) transforms of P >= N points, 5 P log2 P each, and the generator's 2 w m entries (l {l}, w {w})"),
            {
                let p = n_samples.log2().ceil().exp2();
                (2.0 * w + w * w) * 5.0 * p * p.log2() + 2.0 * w * m
            },
        ),
        (
            "okid solve",
            format!("Cholesky factor by the generalized Schur algorithm (4 (w + 1) + 5) m^2, 24 Lanczos steps for the condition (2 m^2 each), one solve of q + r right-hand sides 2 (q + r) m^2, m {m}"),
            (4.0 * (w + 1.0) + 5.0) * m * m + 24.0 * 2.0 * m * m + 2.0 * (q + r) * m * m,
        ),
        (
            "okid markov",
            format!("prediction errors 2 N m q, beside them the {} system Markov parameters ERA reads: 2 q^2 r min(k, l) for the k-th", s.alpha + s.beta + 1),
            2.0 * n_samples * m * q
                + (0..=(s.alpha + s.beta))
                    .map(|k| 2.0 * q * q * r * (k as f64).min(l))
                    .sum::<f64>(),
        ),
        if era::leading::method(rows as usize, cols as usize, keep as usize, &lead)
            == era::leading::Method::Gram
        {
            (
                "era factor",
                format!(
                    "leading {sk} values, {keep} vectors, of {rows} x {cols} from its Gram matrix: its lower half by the block recursion about N^2 (q + r), 4 N^3 / 3 to tridiagonalize, {}, 2 N^2 k to transform k back, the other side's vectors by FFT (k / 2 pairs, each q + r transforms of {fft} points and q r P complex products), U' H(1) V from the shift 2 M k^2",
                    if inverse {
                        "the tridiagonal one's eigenvalues by the root-free QL iteration about 30 N^2 and k vectors by inverse iteration about 40 N k, Cholesky QR twice 4 N k^2"
                    } else {
                        "about 4 N^3 / 3 for the tridiagonal one's vectors (divide and conquer)"
                    }
                ),
                small * small * (q + r)
                    + 4.0 / 3.0 * small.powi(3)
                    + if inverse {
                        30.0 * small * small + 40.0 * small * keep + 4.0 * small * keep * keep
                    } else {
                        4.0 / 3.0 * small.powi(3)
                    }
                    + 2.0 * small * small * keep
                    + far(keep as usize)
                    + 2.0 * keep * keep * rows,
            )
        } else if era::leading::method(rows as usize, cols as usize, keep as usize, &lead)
            == era::leading::Method::Sketch
        {
            (
                "era factor",
                format!(
                    "leading {keep} triplets of {rows} x {cols}, sketch {sk}: {} products with it by FFT (k / 2 pairs, each q + r transforms of {fft} points and q r P complex products), {} thin QR 4 M k^2, thin SVD of N x k, U' H(1) V from the shift 2 M k^2",
                    2 * lead.power_iterations + 2,
                    2 * lead.power_iterations + 1
                ),
                (2 * lead.power_iterations + 2) as f64 * far(sk as usize)
                    + (2 * lead.power_iterations + 1) as f64 * 4.0 * big * sk * sk
                    + 8.0 * cols * sk * sk
                    + 8.0 * sk.powi(3)
                    + 2.0 * keep * keep * rows,
            )
        } else {
            (
                "era factor",
                format!("thin SVD of {rows} x {cols}: 4 M N^2 - 4 N^3 / 3 to bidiagonalize, + 4 M N^2 + 8 N^3 for the vectors"),
                8.0 * big * small * small + 8.0 * small.powi(3) - 4.0 * small.powi(3) / 3.0,
            )
        },
        (
            "era sweep",
            format!("{} orders, each an eigen-decomposition of order k: 10 k^3", sweep_orders.len()),
            sweep_orders.iter().map(|&k| 10.0 * (k as f64).powi(3)).sum(),
        ),
        (
            "fit",
            format!(
                "modal form from the sweep's eigen-decomposition (its real basis inverted 8 n^3 / 3, the basis's condition by two SVDs without vectors about 8 n^3) and simulation of the order-{n} model in it: 2 N n (q + r + 2)"
            ),
            (8.0 / 3.0 + 8.0) * n.powi(3) + 2.0 * n_samples * n * (q + r + 2.0),
        ),
    ];
    println!(
        "stages of `fdi identify` at its defaults, 50,000 samples, 2 inputs, 2 outputs; dense rate {rate:.1} GFLOP/s (1000 x 1000 product, one thread)"
    );
    println!(
        "{:<12} {:>9} {:>10} {:>9} {:>9}  count",
        "stage", "seconds", "GFLOP", "GFLOP/s", "of dense"
    );
    for (name, how, flops) in &counts {
        if let Some(secs) = id.timings.seconds(name) {
            let achieved = flops / secs / 1e9;
            println!(
                "{name:<12} {secs:>9.3} {:>10.2} {achieved:>9.2} {:>8.0}%  {how}",
                flops / 1e9,
                100.0 * achieved / rate
            );
        }
    }
    println!(
        "all stages {:.3} s (every stage: {:?})",
        id.timings.total(),
        id.timings
            .stages
            .iter()
            .map(|s| format!("{} {:.3}", s.name, s.seconds))
            .collect::<Vec<_>>()
    );

    let mut g = c.benchmark_group("stages");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(5));
    let a = Mat::<f64>::from_fn(1000, 1000, |i, j| ((i * 31 + j * 17) % 101) as f64 / 101.0);
    g.bench_function("dense-product-1000", |b| b.iter(|| black_box(&a * &a)));
    // The fit's simulation, in modal coordinates and with the dense `A`.
    let form = lti::drift::ModalForm::with_policy(
        &id.model,
        lti::drift::OutputKind::Acceleration,
        lti::drift::NegativePoles::Keep,
    )
    .expect("modal form");
    g.bench_function("simulate-modal-identified-50k", |b| {
        b.iter(|| black_box(form.simulate(black_box(&u))))
    });
    g.bench_function("simulate-dense-identified-50k", |b| {
        b.iter(|| black_box(id.model.simulate(black_box(&u), None)))
    });
    // The small case: order 160 at observer order 200 (a 400 x 400 Hankel matrix,
    // its sweep to half of it, `sysid::sweep_max`).
    let small = sysid::IdentifyParams {
        order: Some(160),
        observer_order: Some(200),
        ..Default::default()
    };
    g.bench_function("identify-order160-l200-truss-50k-2x2", |b| {
        b.iter(|| {
            sysid::identify(black_box(&io), truss::DT, names("u"), names("a"), &small)
                .expect("identify")
        })
    });
    g.measurement_time(Duration::from_secs(60));
    g.bench_function("identify-defaults-truss-50k-2x2", |b| {
        b.iter(|| {
            sysid::identify(black_box(&io), truss::DT, names("u"), names("a"), &params)
                .expect("identify")
        })
    });
    // Four accelerometers: observer order 833, 5000 unknowns per output, a 3332 x 1666 Hankel
    // matrix.
    let (u4, y4) = rec.channels(&[0, 1, 2, 3]);
    let io4 = [IoRecord {
        inputs: &u4,
        outputs: &y4,
    }];
    let outs4: Vec<String> = (1..=4).map(|k| format!("a{k}")).collect();
    g.bench_function("identify-defaults-truss-50k-2x4", |b| {
        b.iter(|| {
            sysid::identify(
                black_box(&io4),
                truss::DT,
                names("u"),
                outs4.clone(),
                &params,
            )
            .expect("identify")
        })
    });
    g.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
