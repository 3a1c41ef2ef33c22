#![no_main]
//! The detector-file reader on arbitrary text: refuse or accept, never panic; an accepted
//! detector runs through the monitoring engine on a short record, on whole arrays and
//! sample by sample, with the same results and without panicking. No detector is skipped:
//! whatever the reader accepts must be safe to run.
use monitoring::monitor::{monitor, Monitor, Time};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(det) = monitoring::Detector::from_json(text, Path::new("fuzz.json")) {
        let len = det.horizon + 3;
        let y = vec![vec![0.5; len]; det.outputs.len()];
        let u = vec![vec![-0.25; len]; det.inputs.len()];
        let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
        let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        let batch = monitor(&det, Time::Uniform { t0: 0.0, dt: det.dt }, &yr, &ur)
            .expect("a valid detector runs");
        let mut mon = Monitor::new(&det).expect("a valid detector makes a monitor");
        let mut rows = 0;
        for k in 0..len {
            let ys: Vec<f64> = y.iter().map(|c| c[k]).collect();
            let us: Vec<f64> = u.iter().map(|c| c[k]).collect();
            if let Some(step) = mon.push(k as f64 * det.dt, &ys, &us).expect("a valid sample") {
                for (i, e) in step.residuals.iter().enumerate() {
                    assert_eq!(e.to_bits(), batch.residuals[i][rows].to_bits());
                }
                rows += 1;
            }
        }
        assert_eq!(rows, batch.time.len());
        assert_eq!(mon.finish().expect("long enough").alarms, batch.alarms);
    }
});
