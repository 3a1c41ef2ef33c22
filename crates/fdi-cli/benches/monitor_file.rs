//! `fdi monitor` end to end on a data CSV: the path users with long records take (parse on
//! one thread, filter and write on another). 10 outputs, 8 actuators, 64-state model
//! (p = 22), 200,000 rows of 19 full-precision columns (76 MB).
//!
//! `cargo bench -p fdi-cli --bench monitor_file` (run by scripts/scaling.sh)

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use imatrix::{synthesize, SynthesisParams};
use std::process::Command;
use std::time::Duration;

const ROWS: usize = 200_000;

fn monitor_file(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temporary directory");
    let d = dir.path();
    let sys = testbeds::random::structure(64, 8, 10, true, 12);
    let det = synthesize(&sys, &SynthesisParams::default()).expect("synthesis");
    det.write(&d.join("det.json")).expect("detector file");
    let mut rng = testbeds::signals::rng(13);
    let columns = testbeds::signals::white_noise(&mut rng, 18, ROWS, 1.0);
    let t = testbeds::signals::sample_times(ROWS, det.dt);
    let mut header = vec!["t".to_string()];
    header.extend(det.outputs.iter().cloned());
    header.extend(det.inputs.iter().cloned());
    let mut cols: Vec<&[f64]> = vec![&t];
    cols.extend(columns.iter().map(Vec::as_slice));
    lti::record::write_csv(&d.join("run.csv"), &header, &cols).expect("data file");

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

criterion_group!(benches, monitor_file);
criterion_main!(benches);
