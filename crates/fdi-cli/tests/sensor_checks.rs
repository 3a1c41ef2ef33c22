//! Sensor checks that need no model (monitoring::health): with as many accelerometers as
//! shakers (no sensor banks can exist), a stuck sensor and a clipped one are named, no
//! shaker alarm is raised for them, a shaker that is off is still named, and healthy
//! records raise nothing; the batch, in-memory and real-time paths agree.

use crate::common;
use crate::common::{event_alarms as alarms, fdi_ok};
use serde_json::Value;
use std::path::Path;

fn read(d: &Path, name: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(d.join(name)).unwrap()).unwrap()
}

/// Two sensors (`a1,a2` of the truss) for two shakers; `stuck` and `clipped` name the
/// sensors failed, `clip` the rail.
/// `ident`: identify's settings beyond the channels (none: its defaults).
fn checks(extra: &[&str], ident: &[&str], stuck: &str, clipped: &str, clip: &str) {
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
    let stuck_fault = format!("{stuck}:10-14:stuck");
    let clip_fault = format!("{clipped}:20-24:clip={clip}");
    sim(
        "51",
        "f.csv",
        &[
            "--sensor-fault",
            &stuck_fault,
            "--sensor-fault",
            &clip_fault,
            "--fault",
            "u1:30-34",
        ],
    );
    common::identify_truss(d, "a1,a2", ident);
    let o = fdi_ok(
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
    assert!(common::stderr(&o).contains("cannot be told apart"));
    let det = read(d, "det.json");
    assert!(det["sensor_banks"].as_array().is_none_or(Vec::is_empty));
    let health = &det["calibration"]["health"];
    assert_eq!(health["stuck"].as_array().unwrap().len(), 2, "{health}");

    let monitor = |record: &str, events: &str, more: &[&str]| {
        let mut args = vec![
            "monitor", "det.json", record, "--out", "r.csv", "--events", events,
        ];
        args.extend_from_slice(more);
        fdi_ok(&args, d);
        read(d, events)
    };
    let ev = monitor("f.csv", "e.json", &[]);
    let s = alarms(&ev, "sensors", stuck);
    let c = alarms(&ev, "sensors", clipped);
    assert_eq!((s.len(), c.len()), (1, 1), "{ev}");
    for (alarm, at, kind) in [(&s[0], 10.0, "stuck"), (&c[0], 20.0, "clipped")] {
        let start = alarm["start"].as_f64().unwrap();
        let end = alarm["end"].as_f64().unwrap();
        assert!((at..at + 0.5).contains(&start), "{alarm}");
        assert!((at + 3.5..=at + 4.0).contains(&end), "{alarm}");
        assert_eq!(alarm["kind"], kind, "{alarm}");
    }
    // The shaker, within 0.1 s, and nothing else.
    let u1 = alarms(&ev, "actuators", "u1");
    assert_eq!(u1.len(), 1, "{ev}");
    assert!(
        (30.0..30.1).contains(&u1[0]["start"].as_f64().unwrap()),
        "{ev}"
    );
    assert!(alarms(&ev, "actuators", "u2").is_empty(), "{ev}");
    // The in-memory path (a plot) decides the same.
    assert_eq!(monitor("f.csv", "e2.json", &["--plot", "p.svg"]), ev);
    // The real-time mode: the sensor alarms as they come, one shaker alarm.
    let text = common::fdi_stdin_ok(&["monitor", "det.json", "-", "--stream"], d, "f.csv");
    let notes: Vec<&str> = text.lines().filter(|l| l.starts_with("# ")).collect();
    let on = common::sensor_alarms_on(&text);
    assert_eq!(on, [stuck, clipped], "{notes:?}");
    let shaker: Vec<&&str> = notes
        .iter()
        .filter(|l| l.starts_with("# alarm on"))
        .collect();
    assert_eq!(shaker.len(), 1, "{notes:?}");
    assert!(shaker[0].contains(" u1 "), "{notes:?}");
    // Healthy records of other seeds: nothing.
    for rec in ["h1.csv", "h3.csv"] {
        let ev = monitor(rec, "h.json", &[]);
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
fn stuck_and_clipped_sensors_are_named_at_the_defaults() {
    checks(&[], &[], "a2", "a1", "0.5");
}

#[test]
fn stuck_and_clipped_sensors_are_named_by_a_small_model() {
    // The first tier's case: a model of 80 states from an observer of order 60.
    checks(
        &[],
        &["--observer-order", "60", "--order", "80"],
        "a2",
        "a1",
        "0.5",
    );
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn stuck_and_clipped_sensors_are_named_with_more_noise() {
    checks(&["--noise", "0.015"], &[], "a1", "a2", "0.8");
}
