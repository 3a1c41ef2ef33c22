//! `fdi monitor` end to end on a data CSV: the path users with long records take (parse on
//! one thread, filter and write on another). 10 outputs, 8 actuators, 64-state model
//! (p = 22), 200,000 rows of 19 full-precision columns (76 MB).
//!
//! `cargo bench -p fdi-cli --bench monitor_file` (run by scripts/scaling.sh); the sensor
//! banks' cost: `cargo bench -p fdi-cli --bench monitor_file -- monitor-sensor-banks`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use imatrix::{synthesize, SynthesisParams};
use std::process::Command;
use std::time::Duration;

const ROWS: usize = 200_000;

fn monitor_file(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary directory");
    let d = dir.path();
    let sys = testbeds::random::structure(64, 8, 10, true, 12);
    let det = monitoring::Detector::from(
        synthesize(&sys, &SynthesisParams::default()).expect("synthesis"),
    );
    det.write(&d.join("det.json")).expect("detector file");
    let mut rng = testbeds::signals::rng(13);
    let columns = testbeds::signals::white_noise(&mut rng, 18, ROWS, 1.0);
    let t = testbeds::signals::sample_times(ROWS, det.dt);
    let mut header = vec!["t".to_string()];
    header.extend(det.outputs.iter().cloned());
    header.extend(det.inputs.iter().cloned());
    let mut cols: Vec<&[f64]> = vec![&t];
    cols.extend(columns.iter().map(Vec::as_slice));
    files::record::write_csv(&d.join("run.csv"), &header, &cols).expect("data file");

    let mut g = c.benchmark_group("monitor-file");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(10));
    g.throughput(Throughput::Elements(ROWS as u64));
    g.bench_function("q10-r8-200k-rows", |b| {
        b.iter(|| {
            let o = Command::new(env!("CARGO_BIN_EXE_fdi"))
                .args(["-q", "monitor", "det.json", "run.csv", "--out", "res.csv"])
                .current_dir(d)
                .output()
                .expect("run fdi");
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        })
    });
    g.finish();
}

/// The truss with all four accelerometers and both shakers at 1 kHz, the model `fdi
/// identify` gives at its defaults (292 states; full detectors p = 98, sensor banks p =
/// 146), calibrated, with its four sensor banks against without them: 200 s of record
/// (200,001 rows). Real time is 1,000 rows per second.
fn monitor_sensor_banks(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary directory");
    let d = dir.path();
    let run = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_fdi"))
            .arg("-q")
            .args(args)
            .current_dir(d)
            .output()
            .expect("run fdi");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&["simulate", "truss", "--seed", "31", "--out", "h1.csv"]);
    run(&["simulate", "truss", "--seed", "41", "--out", "h2.csv"]);
    run(&[
        "simulate",
        "truss",
        "--seed",
        "51",
        "--seconds",
        "200",
        "--out",
        "run.csv",
    ]);
    run(&[
        "identify",
        "h1.csv",
        "--inputs",
        "u1,u2",
        "--outputs",
        "a1,a2,a3,a4",
        "--out",
        "m.json",
    ]);
    run(&[
        "synthesize",
        "m.json",
        "--calibrate",
        "h2.csv",
        "--out",
        "banks.json",
    ]);
    run(&[
        "synthesize",
        "m.json",
        "--calibrate",
        "h2.csv",
        "--sensor-banks",
        "off",
        "--out",
        "full.json",
    ]);
    let mut g = c.benchmark_group("monitor-sensor-banks");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(15));
    g.throughput(Throughput::Elements(200_001));
    for det in ["full.json", "banks.json"] {
        g.bench_function(det.trim_end_matches(".json"), |b| {
            b.iter(|| {
                run(&[
                    "monitor", det, "run.csv", "--out", "res.csv", "--events", "e.json",
                ])
            })
        });
    }
    g.finish();
}

criterion_group!(benches, monitor_file, monitor_sensor_banks);
criterion_main!(benches);
