//! The real-time path per sample at the truss size: the residual filters with the alarm
//! logic, and the monitoring engine with the energy test alone and with the delivered
//! fraction beside it.
//!
//! `cargo bench -p monitoring`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use imatrix::{synthesize, ResidualFilter, SynthesisParams};
use monitoring::Detector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::hint::black_box;

/// The real-time path per sample at the truss size: filter push plus alarm logic.
fn bench_stream(c: &mut Criterion) {
    use monitoring::alarm::{calibrate, AlarmMonitor, CalibrationParams};
    let sys = testbeds::random::structure(160, 2, 2, true, 4);
    let det = synthesize(
        &sys,
        &SynthesisParams {
            horizon: Some(160),
            ..Default::default()
        },
    )
    .unwrap();
    let len = 100_000;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut noise = |_| -> Vec<f64> { (0..len).map(|_| StandardNormal.sample(&mut rng)).collect() };
    let y: Vec<Vec<f64>> = (0..2).map(&mut noise).collect();
    let u: Vec<Vec<f64>> = (0..2).map(&mut noise).collect();
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let e = imatrix::residuals(&det, &yr, &ur).unwrap();
    let s = imatrix::signatures(&det, &ur).unwrap();
    let cal = calibrate(
        &det,
        std::slice::from_ref(&e),
        &CalibrationParams::default(),
    )
    .unwrap();
    let mut g = c.benchmark_group("stream p=160 q=2 r=2");
    g.throughput(Throughput::Elements(len as u64));
    g.bench_function("filter + alarms, per sample", |b| {
        let mut f = ResidualFilter::new(&det).unwrap();
        let mut mon = AlarmMonitor::new(&cal);
        b.iter(|| {
            f.reset();
            let mut n = 0usize;
            for k in 0..len {
                if let Some(e) = f.push(&[y[0][k], y[1][k]], &[u[0][k], u[1][k]]) {
                    n += mon.push(k as f64 * 1e-3, e).len();
                }
            }
            black_box(n)
        })
    });
    // The monitoring engine, with the energy test alone and with the delivered-fraction test
    // beside it (issue criterion: at least 80% of the energy test's throughput).
    let mut with_fraction = Detector::from(det.clone());
    let mut full = cal.clone();
    full.delivered =
        Some(monitoring::delivered::calibrate(&det.inputs, det.dt, &[e], &[s], 0.1, None).unwrap());
    with_fraction.calibration = Some(full);
    let mut energy_only = Detector::from(det.clone());
    energy_only.calibration = Some(cal);
    for (name, d) in [
        ("monitor, energy test", &energy_only),
        ("monitor, energy + delivered fraction", &with_fraction),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut mon = monitoring::monitor::Monitor::new(d).unwrap();
                let mut n = 0usize;
                for k in 0..len {
                    let t = k as f64 * 1e-3;
                    if let Some(step) = mon
                        .push(t, &[y[0][k], y[1][k]], &[u[0][k], u[1][k]])
                        .unwrap()
                    {
                        n += step.changes.len();
                    }
                }
                black_box(n)
            })
        });
    }
    g.finish();
}

criterion_group!(stream, bench_stream);
criterion_main!(stream);
