//! The times `fdi design` and the default identification promise (issue #14): a design from
//! two 50,000-sample truss records with two shakers (150 Hz band, 1.5% noise, sensor set B)
//! under 60 s, and the 80-mode broadband identification (`--order 160 --observer-order
//! 1000`, default Hankel size) under 15 s, both on 2 cores. Their accuracy is asserted by
//! `crates/design/tests/truss.rs` and `crates/sysid/tests/broadband.rs`.
//!
//! `cargo bench -p fdi-perf --bench design`

use criterion::{criterion_group, criterion_main, Criterion};
use lti::IoRecord;
use std::hint::black_box;
use std::time::Duration;
use testbeds::truss;

/// The input and output channels of one record.
type Channels<'a> = (Vec<&'a [f64]>, Vec<&'a [f64]>);

fn design(c: &mut Criterion) {
    let mut g = c.benchmark_group("design");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(60));

    let sensors = truss::sensor_set('B').expect("set B");
    let recs: Vec<truss::SimRecord> = [1, 2]
        .iter()
        .map(|&seed| {
            truss::simulate(&truss::SimOptions {
                seed,
                band_hz: 150.0,
                sensor_noise: 0.015,
                force_noise: 0.015,
                ..Default::default()
            })
        })
        .collect();
    let chans: Vec<Channels> = recs.iter().map(|r| r.channels(&sensors)).collect();
    let io: Vec<IoRecord<'_>> = chans
        .iter()
        .map(|(u, y)| IoRecord {
            inputs: u,
            outputs: y,
        })
        .collect();
    let names = |p: &str| vec![format!("{p}1"), format!("{p}2")];
    g.bench_function("design-truss-2x50k", |b| {
        b.iter(|| {
            design::design(
                black_box(&io),
                truss::DT,
                names("u"),
                names("a"),
                &Default::default(),
            )
            .expect("design")
        })
    });

    let sys = testbeds::random::structure(160, 2, 2, true, 5);
    let mut rng = testbeds::signals::rng(6);
    let u = testbeds::signals::white_noise(&mut rng, 2, 50_000, 1.0);
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let mut y = sys.simulate(&ur, None);
    testbeds::signals::add_relative_noise(&mut rng, &mut y, 0.01);
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let rec = [IoRecord {
        inputs: &ur,
        outputs: &yr,
    }];
    g.bench_function("identify-80-modes-l1000-n160", |b| {
        b.iter(|| {
            sysid::identify(
                black_box(&rec),
                sys.dt(),
                names("u"),
                names("y"),
                &sysid::IdentifyParams {
                    order: Some(160),
                    observer_order: Some(1000),
                    ..Default::default()
                },
            )
            .expect("identify")
        })
    });
    g.finish();
}

criterion_group!(benches, design);
criterion_main!(benches);
