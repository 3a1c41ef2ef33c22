//! How much force: the delivered fraction of each actuator, end to end through the binary.
//!
//! On the truss (sensor sets A, B, C; the default 400 Hz band with 1% noise and a 150 Hz band
//! with 1.5% noise): identify on one healthy record, calibrate on a second, then a record with
//! shaker 1 at 50% for 10 s, shaker 2 at 75%, shaker 1 at 90% and shaker 1 reversed for 2 s
//! gives one alarm per fault on the right shaker, with its start, end and delivered fraction;
//! total failures give a delivered fraction near 0; two other healthy records give no alarm.
//! The Section III system gets the same with its own windows, and the 95% interval of the
//! windowed estimate covers 1 on healthy data about 95% of the time.

use crate::common;
use crate::common::fdi_ok;
use std::path::Path;

/// `(actuator, start, end, delivered)` of a fault.
type Fault = (&'static str, f64, f64, f64);

const PARTIAL: [Fault; 4] = [
    ("u1", 5.0, 15.0, 0.5),
    ("u2", 20.0, 30.0, 0.75),
    ("u1", 35.0, 45.0, 0.9),
    ("u1", 50.0, 52.0, -1.0),
];

/// The paper's truss profile (`--faulty`): shakers off.
const TOTAL: [Fault; 3] = [
    ("u1", 20.0, 40.0, 0.0),
    ("u2", 10.0, 15.0, 0.0),
    ("u2", 30.0, 40.0, 0.0),
];

fn simulate(d: &Path, testbed: &str, base: &[&str], seed: u64, extra: &[String], out: &str) {
    let seed = seed.to_string();
    let mut args: Vec<&str> = vec!["simulate", testbed, "--seed", &seed, "--out", out];
    args.extend_from_slice(base);
    args.extend(extra.iter().map(String::as_str));
    fdi_ok(&args, d);
}

fn fault_flags(faults: &[Fault]) -> Vec<String> {
    faults
        .iter()
        .flat_map(|(a, s, e, g)| ["--fault".to_string(), format!("{a}:{s}-{e}:{g}")])
        .collect()
}

/// The alarms of an events file: `(actuator, start, end, delivered)`.
fn alarms(d: &Path, events: &str) -> Vec<(String, f64, f64, f64)> {
    let text = std::fs::read_to_string(d.join(events)).unwrap();
    let ev: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut out = Vec::new();
    for a in ev["actuators"].as_array().unwrap() {
        for al in a["alarms"].as_array().unwrap() {
            let ci = al["delivered_ci"].as_array().expect("delivered_ci");
            assert!(ci[0].as_f64().unwrap() <= ci[1].as_f64().unwrap(), "{al}");
            let r2 = al["explained"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&r2), "{al}");
            out.push((
                a["name"].as_str().unwrap().to_string(),
                al["start"].as_f64().unwrap(),
                al["end"].as_f64().unwrap_or(f64::INFINITY),
                al["delivered"].as_f64().unwrap(),
            ));
        }
    }
    out
}

/// One alarm per fault, on the right actuator, at the right times, with the right fraction.
fn check(found: &[(String, f64, f64, f64)], faults: &[Fault], tol: f64, what: &str) {
    assert_eq!(found.len(), faults.len(), "{what}: {found:?}");
    for &(name, start, end, g) in faults {
        let a = found
            .iter()
            .find(|a| a.0 == name && a.1 < end && a.2 > start)
            .unwrap_or_else(|| panic!("{what}: no alarm of {name} for {start}-{end}: {found:?}"));
        let onset = if (1.0 - g).abs() < 0.15 { 1.0 } else { 0.5 };
        assert!(
            (a.1 - start).abs() <= onset,
            "{what}: start {a:?} for {start}"
        );
        assert!((a.2 - end).abs() <= 1.0, "{what}: end {a:?} for {end}");
        assert!((a.3 - g).abs() <= tol, "{what}: delivered {a:?} for {g}");
    }
}

/// `base`: `simulate truss` flags (none: its 400 Hz band and 1% noise).
fn truss_case(outputs: &str, base: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let partial = fault_flags(&PARTIAL);
    let mut long = vec!["--seconds".to_string(), "60".to_string()];
    long.extend(partial);
    simulate(d, "truss", base, 3, &long, "partial.csv");
    simulate(d, "truss", base, 4, &["--faulty".to_string()], "total.csv");
    simulate(d, "truss", base, 5, &[], "h5.csv");
    simulate(d, "truss", base, 6, &[], "h6.csv");
    // identify h1.csv (seed 1) at order 160, synthesize --calibrate h2.csv (seed 2).
    let printed = common::truss_detector(d, outputs, base, &["--order", "160"]);
    assert!(printed.contains("min. detectable loss"), "{printed}");
    let what = format!("outputs {outputs}, simulate {base:?}");
    for (rec, faults, tol) in [
        ("partial.csv", &PARTIAL[..], 0.03),
        ("total.csv", &TOTAL[..], 0.05),
        ("h5.csv", &[][..], 0.0),
        ("h6.csv", &[][..], 0.0),
    ] {
        fdi_ok(
            &[
                "monitor", "det.json", rec, "--out", "r.csv", "--events", "e.json",
            ],
            d,
        );
        check(&alarms(d, "e.json"), faults, tol, &format!("{what}, {rec}"));
    }
}

/// The 150 Hz band with 1.5% noise.
const NARROW: [&str; 4] = ["--band", "150", "--noise", "0.015"];

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn truss_set_a_partial_faults_at_the_defaults_and_with_150_hz_and_noise() {
    truss_case("a1,a4", &[]);
    truss_case("a1,a4", &NARROW);
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn truss_set_b_partial_faults_at_the_defaults_and_with_150_hz_and_noise() {
    truss_case("a2,a3", &[]);
    truss_case("a2,a3", &NARROW);
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn truss_set_c_partial_faults_at_the_defaults_and_with_150_hz_and_noise() {
    truss_case("a2,a4", &[]);
    truss_case("a2,a4", &NARROW);
}

/// The Section III system (dt = 0.1 s, displacement sensors, 1% noise, an identified model):
/// windows of 0.8, 4 and 8 s; losses larger than its minimum detectable loss are found and
/// sized, and the windowed 95% interval covers 1 on a healthy record about 95% of the time.
#[test]
fn section3_system_with_its_own_windows_and_honest_intervals() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["--noise", "0.01", "--seconds", "600"];
    simulate(d, "smd", &base, 1, &[], "h1.csv");
    simulate(d, "smd", &base, 2, &[], "h2.csv");
    simulate(d, "smd", &base, 3, &[], "h3.csv");
    let faults: [Fault; 3] = [
        ("u1", 20.0, 70.0, 0.5),
        ("u3", 180.0, 230.0, 0.0),
        ("u1", 250.0, 270.0, -1.0),
    ];
    let mut flags = vec!["--seconds".to_string(), "300".to_string()];
    flags.extend(fault_flags(&faults));
    simulate(d, "smd", &["--noise", "0.01"], 4, &flags, "f.csv");
    let printed = common::identify_and_calibrate(d, "u1,u2,u3", "y1,y2,y3", "6");
    assert!(printed.contains("0.800 s, 4.000 s, 8.000 s"), "{printed}");
    fdi_ok(
        &[
            "monitor", "det.json", "f.csv", "--out", "r.csv", "--events", "e.json",
        ],
        d,
    );
    let found = alarms(d, "e.json");
    assert_eq!(found.len(), 3, "{found:?}");
    for &(name, start, end, g) in &faults {
        let a = found
            .iter()
            .find(|a| a.0 == name && a.1 < end && a.2 > start)
            .unwrap_or_else(|| panic!("no alarm of {name}: {found:?}"));
        assert!(
            (a.1 - start).abs() <= 1.0 && (a.2 - end).abs() <= 1.0,
            "{a:?}"
        );
        assert!((a.3 - g).abs() <= 0.06, "{a:?} for {g}");
    }
    // Coverage on a healthy record the calibration did not see.
    fdi_ok(
        &[
            "monitor",
            "det.json",
            "h3.csv",
            "--out",
            "r3.csv",
            "--events",
            "e3.json",
            "--delivered",
            "dl.csv",
        ],
        d,
    );
    // The delivered-fraction test adds no false alarm: every alarm on the healthy record is
    // one the energy test alone raises too. (The energy test itself does raise a few here:
    // the residual of this lightly damped, identified model is coloured over tens of
    // seconds, longer than its 3.2 s window.)
    let text = std::fs::read_to_string(d.join("det.json")).unwrap();
    let mut energy_only: serde_json::Value = serde_json::from_str(&text).unwrap();
    energy_only["calibration"]
        .as_object_mut()
        .unwrap()
        .remove("delivered");
    std::fs::write(d.join("energy.json"), energy_only.to_string()).unwrap();
    fdi_ok(
        &[
            "monitor",
            "energy.json",
            "h3.csv",
            "--out",
            "r4.csv",
            "--events",
            "e4.json",
        ],
        d,
    );
    let ev: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("e4.json")).unwrap()).unwrap();
    let energy: Vec<(String, f64, f64)> = ev["actuators"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|a| {
            a["alarms"].as_array().unwrap().iter().map(|al| {
                (
                    a["name"].as_str().unwrap().to_string(),
                    al["start"].as_f64().unwrap(),
                    al["end"].as_f64().unwrap_or(f64::INFINITY),
                )
            })
        })
        .collect();
    for a in alarms(d, "e3.json") {
        assert!(
            energy
                .iter()
                .any(|e| e.0 == a.0 && e.1 <= a.2 && e.2 >= a.1),
            "{a:?} is the delivered-fraction test's alone (energy: {energy:?})"
        );
    }
    let text = std::fs::read_to_string(d.join("dl.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,u1,u1_lo,u1_hi,u2,u2_lo,u2_hi,u3,u3_lo,u3_hi"
    );
    let (mut covered, mut total, mut empty) = ([0usize; 3], 0usize, 0usize);
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 10, "{line}");
        if f[1].is_empty() {
            // Until the longest window is full: empty fields, never NaN.
            assert!(f[2..].iter().all(|v| v.is_empty()), "{line}");
            empty += 1;
            continue;
        }
        total += 1;
        for a in 0..3 {
            let lo: f64 = f[2 + 3 * a].parse().unwrap();
            let hi: f64 = f[3 + 3 * a].parse().unwrap();
            if lo <= 1.0 && 1.0 <= hi {
                covered[a] += 1;
            }
        }
    }
    assert!(
        empty > 0 && empty < 100,
        "{empty} rows before the window is full"
    );
    for (a, c) in covered.iter().enumerate() {
        let rate = *c as f64 / total as f64;
        assert!(
            (0.88..=0.995).contains(&rate),
            "u{}: the 95% interval covers 1 in {:.1}% of healthy windows",
            a + 1,
            100.0 * rate
        );
    }
}

/// `--stream` alarm lines carry the estimate; the events of the stream equal the batch's.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn stream_alarm_lines_carry_the_delivered_fraction() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let flags = fault_flags(&[("u2", 10.0, 20.0, 0.6)]);
    simulate(d, "truss", &["--seconds", "30"], 3, &flags, "f.csv");
    common::truss_detector(d, "a1,a4", &[], &["--order", "160"]);
    fdi_ok(
        &[
            "monitor",
            "det.json",
            "f.csv",
            "--out",
            "r.csv",
            "--events",
            "batch.json",
        ],
        d,
    );
    let o = fdi_ok(
        &[
            "monitor",
            "det.json",
            "f.csv",
            "--stream",
            "--events",
            "stream.json",
        ],
        d,
    );
    let out = String::from_utf8(o.stdout).unwrap();
    let on: Vec<&str> = out
        .lines()
        .filter(|l| l.starts_with("# alarm on"))
        .collect();
    let off: Vec<&str> = out
        .lines()
        .filter(|l| l.starts_with("# alarm off"))
        .collect();
    assert_eq!((on.len(), off.len()), (1, 1), "{on:?} {off:?}");
    assert!(on[0].starts_with("# alarm on u2 t=") && on[0].contains(" delivered="));
    let g: f64 = off[0]
        .split(" delivered=")
        .nth(1)
        .and_then(|v| v.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!((g - 0.6).abs() < 0.03, "{}", off[0]);
    assert!(off[0].contains(" delivered_ci=") && off[0].contains(" explained="));
    assert_eq!(
        std::fs::read_to_string(d.join("batch.json")).unwrap(),
        std::fs::read_to_string(d.join("stream.json")).unwrap()
    );
}

/// Short calibration records: the delivered-fraction test keeps only the windows the records
/// hold five times over, and with none the detector gets the energy test alone (a warning,
/// not an error, as before the delivered fraction existed).
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn short_calibration_records_keep_the_windows_they_can_measure() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    simulate(d, "truss", &[], 1, &[], "h1.csv");
    simulate(d, "truss", &["--seconds", "2"], 2, &[], "two.csv");
    simulate(d, "truss", &["--seconds", "0.5"], 3, &[], "half.csv");
    fdi_ok(
        &[
            "identify",
            "h1.csv",
            "--inputs",
            "u1,u2",
            "--outputs",
            "a1,a4",
            "--order",
            "160",
            "--out",
            "m.json",
        ],
        d,
    );
    let windows = |file: &str| -> Option<Vec<u64>> {
        let text = std::fs::read_to_string(d.join(file)).unwrap();
        let det: serde_json::Value = serde_json::from_str(&text).unwrap();
        det["calibration"]["delivered"]["windows"]
            .as_array()
            .map(|w| w.iter().map(|v| v.as_u64().unwrap()).collect())
    };
    fdi_ok(
        &[
            "synthesize",
            "m.json",
            "--calibrate",
            "two.csv",
            "--min-contrast",
            "2",
            "--out",
            "d2.json",
        ],
        d,
    );
    assert_eq!(
        windows("d2.json"),
        Some(vec![100]),
        "1841 samples hold 0.1 s five times, not 0.5 s"
    );
    let o = fdi_ok(
        &[
            "synthesize",
            "m.json",
            "--calibrate",
            "half.csv",
            "--min-contrast",
            "2",
            "--out",
            "d1.json",
        ],
        d,
    );
    let err = common::stderr(&o);
    assert!(err.contains("warning: no delivered-fraction test"), "{err}");
    assert_eq!(windows("d1.json"), None);
}
