//! Monitoring the truss with four sensors, sensor banks and the drift tracked (issue "The
//! structure changes": at least 200 times faster than real time on 2 cores, with and without
//! tracking). The detector is built from the truss's exact model (order 2 x its modes below
//! 500 Hz) and calibrated on a healthy 30 s record; the monitored record is 60 s (60,000
//! samples) of the truss 1% softer, with shaker 2 at 50% over 30-40 s. The tracked runs
//! include the syntheses of the detectors at the scales the record visits (the first search
//! and the grid points around 0.99), as a user's run does.
//!
//! A second group does the same with the model `fdi identify` gives at its defaults from a
//! healthy 50 s record of the four sensors (hundreds of states, as users' detectors have):
//! there the syntheses the tracking needs (the first search's grid points, the detectors at
//! the scale) are most of a tracked run's fixed cost.
//!
//! `cargo bench -p fdi-perf --bench drift`; the real-time factor is 60 s over the time per
//! iteration.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use lti::{IoRecord, StateSpace};
use monitoring::drift::{DriftOptions, GridCache};
use monitoring::monitor::{monitor_with, monitor_with_cached, Monitor, Time};
use monitoring::Detector;
use std::hint::black_box;
use std::time::Duration;
use testbeds::faults::FaultInterval;
use testbeds::truss;
use usecases::detector::{build, DetectorOptions, Healthy};

fn drift(c: &mut Criterion) {
    lti::threads::deterministic();
    let healthy = truss::simulate(&truss::SimOptions {
        seconds: 30.0,
        seed: 2,
        ..Default::default()
    });
    let exact = detector(&truss::model(&truss::fe_model(), &[0, 1, 2, 3]), &healthy);
    group(c, "monitor truss q=4 r=2, banks, 60 s", &exact);
    // A model identified at identify's defaults from another healthy record.
    let record = truss::simulate(&truss::SimOptions {
        seed: 4,
        ..Default::default()
    });
    let (u, y) = record.channels(&[0, 1, 2, 3]);
    let names = |p: &str, k: usize| (1..=k).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
    let id = sysid::identify(
        &[IoRecord {
            inputs: &u,
            outputs: &y,
        }],
        truss::DT,
        names("u", 2),
        names("a", 4),
        &sysid::IdentifyParams::default(),
    )
    .expect("identify");
    let identified = detector(&id.model, &healthy);
    group(
        c,
        &format!(
            "monitor truss identified (n={}, p={}) q=4 r=2, banks, 60 s",
            id.model.n(),
            identified.horizon
        ),
        &identified,
    );
}

/// The detector of `model` with its banks and drift model, calibrated on `healthy`.
fn detector(model: &StateSpace, healthy: &truss::SimRecord) -> Detector {
    let (hy, hu): (Vec<&[f64]>, Vec<&[f64]>) = (
        healthy.accelerations.iter().map(Vec::as_slice).collect(),
        healthy.forces.iter().map(Vec::as_slice).collect(),
    );
    let built = build(
        model,
        &[Healthy::Arrays {
            outputs: &hy,
            inputs: &hu,
        }],
        &DetectorOptions {
            min_contrast: 1.0,
            ..DetectorOptions::default()
        },
    )
    .expect("the truss's detector");
    let det = built.detector;
    assert_eq!(det.sensor_banks.len(), 4);
    assert!(det.drift.is_some());
    det
}

/// 60 s of the truss 1% softer with shaker 2 at 50% over 30-40 s, simulated with `seed`.
fn record(seed: u64) -> truss::SimRecord {
    truss::simulate(&truss::SimOptions {
        seconds: 60.0,
        seed,
        faults: vec![FaultInterval {
            actuator: 1,
            start: 30.0,
            end: 40.0,
            delivered: 0.5,
        }],
        structure: truss::Structure {
            frequency_scale: 0.99,
            damage: Vec::new(),
        },
        ..Default::default()
    })
}

/// Batch and stream, with and without tracking, of `det` on 60 s of the truss 1% softer.
fn group(c: &mut Criterion, name: &str, det: &Detector) {
    let rec = record(3);
    let y: Vec<&[f64]> = rec.accelerations.iter().map(Vec::as_slice).collect();
    let u: Vec<&[f64]> = rec.forces.iter().map(Vec::as_slice).collect();
    let n = rec.t.len();
    let time = Time::Uniform {
        t0: 0.0,
        dt: truss::DT,
    };
    let tracked = det.tracking();
    let mut g = c.benchmark_group(name);
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(20))
        .throughput(Throughput::Elements(n as u64));
    g.bench_function("batch, drift off", |b| {
        b.iter(|| black_box(monitor_with(det, time, &y, &u, None).unwrap().time.len()))
    });
    g.bench_function("batch, drift tracked", |b| {
        b.iter(|| {
            let out = monitor_with(det, time, &y, &u, Some(DriftOptions::default())).unwrap();
            black_box(out.structure.map(|s| s.frequency_scale))
        })
    });
    // An archive's next record: the detector's grid kept from another record of the same
    // structure (another seed), each iteration on a copy of it as that record left it.
    let other = record(4);
    let warm = GridCache::new();
    {
        let y: Vec<&[f64]> = other.accelerations.iter().map(Vec::as_slice).collect();
        let u: Vec<&[f64]> = other.forces.iter().map(Vec::as_slice).collect();
        monitor_with_cached(det, time, &y, &u, Some(DriftOptions::default()), &warm).unwrap();
    }
    g.bench_function("batch, drift tracked, grid kept from another record", |b| {
        b.iter_batched(
            || warm.clone(),
            |grids| {
                let out =
                    monitor_with_cached(det, time, &y, &u, Some(DriftOptions::default()), &grids)
                        .unwrap();
                black_box(out.structure.map(|s| s.frequency_scale))
            },
            BatchSize::LargeInput,
        )
    });
    // The stream as `fdi monitor --stream` runs it: rows in blocks, prefiltered.
    let width = 1 + 4 + 2;
    let rows: Vec<f64> = (0..n)
        .flat_map(|k| {
            let mut row = vec![rec.t[k]];
            row.extend(y.iter().map(|c| c[k]));
            row.extend(u.iter().map(|c| c[k]));
            row
        })
        .collect();
    for (name, drift) in [
        ("stream, drift off", None),
        ("stream, drift tracked", Some(DriftOptions::default())),
    ] {
        let d = if drift.is_some() { &tracked } else { det };
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut mon = Monitor::new(d).unwrap().with_dropouts();
                if let Some(opts) = drift {
                    mon = mon.with_drift(d, opts).unwrap();
                }
                let mut k = 0;
                let mut changes = 0;
                while k < n {
                    let taken = mon.prefilter(&rows[k * width..]).max(1);
                    for j in k..k + taken {
                        let row = &rows[j * width..(j + 1) * width];
                        if let Some(step) = mon.push(row[0], &row[1..5], &row[5..]).unwrap() {
                            changes += step.changes.len();
                        }
                    }
                    k += taken;
                }
                black_box((changes, mon.scale()))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, drift);
criterion_main!(benches);
