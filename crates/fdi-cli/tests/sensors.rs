//! Sensor or shaker (method.md section 8): with all four accelerometers, the sensor banks
//! name a failed sensor (30% gain, then dead; another stuck) and raise no shaker alarm
//! meanwhile, while a shaker that is off is still named; healthy records raise nothing. The
//! same holds for the detector `fdi design` writes (its banks built on the one path).

use crate::common;
use crate::common::{event_alarms as alarms, fdi_ok};
use serde_json::Value;
use std::path::Path;

/// Simulates with `extra` flags, identifies all four sensors (at identify's defaults, or
/// the model `fdi design` chooses), synthesizes with banks, calibrates, and checks the
/// faulty record and two healthy ones.
/// `ident`: identify's settings beyond the channels (none: its defaults).
fn sensor_faults_are_named(extra: &[&str], ident: &[&str], designed: bool) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sim = |seed: &str, out: &str, more: &[&str]| {
        let mut args = vec!["simulate", "truss", "--seed", seed, "--out", out];
        args.extend_from_slice(extra);
        args.extend_from_slice(more);
        fdi_ok(&args, d);
    };
    sim("31", "h1.csv", &[]);
    sim("41", "h2.csv", &[]);
    sim("61", "h3.csv", &[]);
    sim("62", "h4.csv", &[]);
    sim(
        "51",
        "f.csv",
        &[
            "--sensor-fault",
            "a2:5-15:gain=0.3",
            "--sensor-fault",
            "a2:20-24:dead",
            "--sensor-fault",
            "a3:28-32:stuck",
            "--fault",
            "u1:38-44",
        ],
    );
    if designed {
        fdi_ok(
            &[
                "design",
                "h1.csv",
                "h2.csv",
                "--inputs",
                "u1,u2",
                "--outputs",
                "a1,a2,a3,a4",
                "--out",
                "designed.json",
                "--model-out",
                "m.json",
            ],
            d,
        );
    } else {
        common::identify_truss(d, "a1,a2,a3,a4", ident);
    }
    fdi_ok(
        &[
            "synthesize",
            "m.json",
            "--calibrate",
            "h2.csv",
            "--out",
            "det.json",
        ],
        d,
    );
    sim(
        "53",
        "drop.csv",
        &[
            "--seconds",
            "30",
            "--sensor-fault",
            "a2:10-10.5:dropout",
            "--fault",
            "u1:20-25",
        ],
    );
    assert_names_the_faults(d, "det.json");
    if designed {
        // The detector `fdi design` wrote: the same banks and the same verdicts, with nothing
        // synthesized by hand.
        assert_names_the_faults(d, "designed.json");
    }
}

/// On the records simulated above: one alarm for the shaker's fault and none during the
/// sensor faults, each sensor fault named with its kind, in every path; nothing on healthy
/// records.
fn assert_names_the_faults(d: &Path, detector: &str) {
    let det: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join(detector)).unwrap()).unwrap();
    assert_eq!(
        det["sensor_banks"].as_array().unwrap().len(),
        4,
        "{detector}"
    );

    let ev = common::monitor_events(d, detector, "f.csv");
    // The shaker: one alarm, from within 0.1 s of 38 s; none during the sensor faults.
    let u1 = alarms(&ev, "actuators", "u1");
    assert_eq!(u1.len(), 1, "{ev}");
    let start = u1[0]["start"].as_f64().unwrap();
    assert!((38.0..38.1).contains(&start), "{ev}");
    assert!(alarms(&ev, "actuators", "u2").is_empty(), "{ev}");
    // The sensors: each fault named within 0.5 s, with what it was.
    let a2 = alarms(&ev, "sensors", "a2");
    let a3 = alarms(&ev, "sensors", "a3");
    assert_eq!(a2.len(), 2, "{ev}");
    assert_eq!(a3.len(), 1, "{ev}");
    for (alarm, at, kind) in [
        (&a2[0], 5.0, "gain"),
        (&a2[1], 20.0, "dead"),
        (&a3[0], 28.0, "stuck"),
    ] {
        let s = alarm["start"].as_f64().unwrap();
        assert!((at..at + 0.5).contains(&s), "{alarm}");
        assert_eq!(alarm["kind"], kind, "{alarm}");
    }
    let g = a2[0]["gain"].as_f64().unwrap();
    assert!((g - 0.3).abs() < 0.05, "{g}");
    // The in-memory path (with a plot) decides the same, sample for sample.
    fdi_ok(
        &[
            "monitor", detector, "f.csv", "--out", "r2.csv", "--events", "e2.json", "--plot",
            "p.svg",
        ],
        d,
    );
    let ev2: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("e2.json")).unwrap()).unwrap();
    assert_eq!(ev, ev2);
    // The real-time mode says each sensor alarm as it happens.
    let text = common::fdi_stdin_ok(&["monitor", detector, "-", "--stream"], d, "f.csv");
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("# ")).collect();
    let ons = common::sensor_alarms_on(&text);
    assert_eq!(ons, ["a2", "a2", "a3"], "{lines:?}");
    assert!(lines
        .iter()
        .any(|l| l.starts_with("# sensor alarm off a2") && l.contains("kind=dead")));
    let shaker: Vec<&&str> = lines
        .iter()
        .filter(|l| l.starts_with("# alarm on"))
        .collect();
    assert_eq!(shaker.len(), 1, "{lines:?}");
    assert!(shaker[0].contains(" u1 "));
    assert!(alarms(&ev, "sensors", "a1").is_empty() && alarms(&ev, "sensors", "a4").is_empty());
    // A dropout of a2 (empty fields) in the real-time mode: monitoring goes on, the paused
    // detectors' fields are empty until their history refills, the dropout is an event,
    // and a later shaker fault is still named.
    let text = common::fdi_stdin_ok(
        &[
            "monitor",
            detector,
            "-",
            "--stream",
            "--events",
            "drop.json",
        ],
        d,
        "drop.csv",
    );
    let rows: Vec<&str> = text
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with('#'))
        .collect();
    let p = det["horizon"].as_u64().unwrap() as usize;
    assert_eq!(rows.len(), 30_001 - p);
    let empty: Vec<&&str> = rows.iter().filter(|l| l.ends_with(",,")).collect();
    assert_eq!(
        empty.len(),
        500 + p,
        "the dropout's 500 samples and a refill of p"
    );
    assert!(
        empty[0].starts_with("10,") || empty[0].starts_with("10.0,"),
        "{}",
        empty[0]
    );
    assert!(!text.contains("NaN"));
    assert!(
        text.contains("# sensor alarm on a2 t=10 start=10 kind=dropout"),
        "{text}"
    );
    let ev: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("drop.json")).unwrap()).unwrap();
    let a2 = alarms(&ev, "sensors", "a2");
    assert_eq!(a2.len(), 1, "{ev}");
    assert_eq!(a2[0]["kind"], "dropout");
    assert_eq!(
        (a2[0]["start"].as_f64(), a2[0]["end"].as_f64()),
        (Some(10.0), Some(10.5))
    );
    let u1 = alarms(&ev, "actuators", "u1");
    assert_eq!(u1.len(), 1, "{ev}");
    assert!(
        (20.0..20.1).contains(&u1[0]["start"].as_f64().unwrap()),
        "{ev}"
    );
    assert!(alarms(&ev, "actuators", "u2").is_empty(), "{ev}");
    // Healthy records of other seeds: nothing at all.
    for rec in ["h3.csv", "h4.csv"] {
        let ev = common::monitor_events(d, detector, rec);
        for group in ["actuators", "sensors"] {
            for entry in ev[group].as_array().unwrap() {
                assert!(
                    entry["alarms"].as_array().unwrap().is_empty(),
                    "{rec}: {ev}"
                );
            }
        }
    }
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn sensor_faults_are_named_at_the_defaults() {
    sensor_faults_are_named(&[], &[], false);
}

#[test]
fn sensor_faults_are_named_by_a_small_model() {
    // The first tier's case: a model of 80 states from an observer of order 60.
    sensor_faults_are_named(&[], &SMALL, false);
}

/// identify's settings of the first tier's cases: a small model, fast to identify.
const SMALL: [&str; 4] = ["--observer-order", "60", "--order", "80"];

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn sensor_faults_are_named_with_a_narrow_band_and_more_noise() {
    // identify's default model has a contrast of 6.5 here (below synthesize's 10): the
    // model `fdi design` picks, as the guide says for narrow bands.
    sensor_faults_are_named(&["--band", "150", "--noise", "0.015"], &[], true);
}
