#![no_main]
//! The detector-file reader on arbitrary text: refuse or accept, never panic; an accepted
//! detector runs on a short record without panicking.
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(det) = imatrix::Detector::from_json(text, Path::new("fuzz.json")) {
        if det.horizon > 10_000 || det.outputs.len() > 64 {
            return;
        }
        let len = det.horizon + 3;
        let y = vec![vec![0.5; len]; det.outputs.len()];
        let u = vec![vec![-0.25; len]; det.inputs.len()];
        let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
        let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        let e = imatrix::residuals(&det, &yr, &ur).expect("a valid detector runs");
        if let Some(cal) = &det.calibration {
            let t: Vec<f64> = (0..e[0].len()).map(|k| k as f64).collect();
            let _ = imatrix::alarm::alarms(cal, &t, &e);
        }
    }
});
