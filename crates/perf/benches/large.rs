//! The large problems of docs/performance.md: synthesis for n = 1000, r = 8, q = 16 at the
//! minimal horizon (p = 112), and monitoring (residual filter and alarm statistic) of a
//! 10-channel, 8-actuator record of ten million samples. Their correctness is checked by
//! `perf-report` (and, at smaller sizes, by the imatrix tests).
//!
//! `cargo bench -p fdi-perf --bench large`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use fdi_perf::{structure, white};
use imatrix::{synthesize, SynthesisParams};
use monitoring::alarm::{alarms, calibrate, CalibrationParams};
use std::hint::black_box;
use std::time::Duration;

fn large(c: &mut Criterion) {
    let mut g = c.benchmark_group("large");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(20));

    let sys = structure(1000, 8, 16, 11);
    g.bench_function("synthesis-n1000-r8-q16", |b| {
        b.iter(|| synthesize(black_box(&sys), &SynthesisParams::default()).expect("synthesis"))
    });

    let len = 10_000_000;
    let sys = structure(64, 8, 10, 12);
    let det = synthesize(&sys, &SynthesisParams::default()).expect("synthesis");
    let y = white(10, len, 13);
    let u = white(8, len, 14);
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let head: (Vec<&[f64]>, Vec<&[f64]>) = (
        yr.iter().map(|ch| &ch[..200_000]).collect(),
        ur.iter().map(|ch| &ch[..200_000]).collect(),
    );
    let cal_res = imatrix::residuals(&det, &head.0, &head.1).expect("residuals");
    let cal = calibrate(&det, &[cal_res], &CalibrationParams::default()).expect("calibration");
    let time: Vec<f64> = (0..len).map(|k| k as f64 * det.dt).collect();
    g.throughput(Throughput::Elements(len as u64));
    g.bench_function("monitor-q10-r8-10M", |b| {
        b.iter(|| {
            let e = imatrix::residuals(black_box(&det), &yr, &ur).expect("residuals");
            let off = det.horizon;
            black_box(alarms(&cal, &time[off..off + e[0].len()], &e))
        })
    });
    g.finish();
}

criterion_group!(benches, large);
criterion_main!(benches);
