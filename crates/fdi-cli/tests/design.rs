//! `fdi design`: healthy records in, a calibrated detector (and model, and plot) out; the
//! detector monitors a faulty record of another seed; a bar it cannot reach is refused.

use crate::common;
use crate::common::{assert_fails, fdi, fdi_ok};

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn design_writes_a_calibrated_detector_that_finds_the_failures() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (seed, name) in [("5", "h1.csv"), ("6", "h2.csv")] {
        fdi_ok(
            &[
                "simulate",
                "truss",
                "--seed",
                seed,
                "--seconds",
                "25",
                "--out",
                name,
            ],
            d,
        );
    }
    fdi_ok(
        &[
            "simulate",
            "truss",
            "--seed",
            "7",
            "--faulty",
            "--out",
            "run.csv",
            "--truth-out",
            "truth.json",
        ],
        d,
    );
    let args = [
        "design",
        "h1.csv",
        "h2.csv",
        "--inputs",
        "u1,u2",
        "--outputs",
        "a1,a4",
        "--out",
        "det.json",
        "--model-out",
        "model.json",
        "--plot",
        "design.png",
    ];
    let o = fdi_ok(&args, d);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("chosen: observer order"), "{text}");
    assert!(text.contains("model identified on record 1"), "{text}");
    assert!(d.join("design.png").metadata().unwrap().len() > 10_000);
    let det: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    let design = &det["design"];
    assert_eq!(det["horizon"], design["horizon"]);
    assert_eq!(design["scored_on"], "record 2");
    assert!(det["calibration"]["actuators"].as_array().unwrap().len() == 2);
    for c in design["contrast"].as_array().unwrap() {
        assert!(c.as_f64().unwrap() > 15.0, "{design}");
    }
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("model.json")).unwrap()).unwrap();
    assert_eq!(
        model["identification"]["settings"]["order"],
        design["order"]
    );
    // The detector finds the paper's failures on a record of another seed, and nothing else.
    fdi_ok(
        &[
            "monitor",
            "det.json",
            "run.csv",
            "--out",
            "res.csv",
            "--events",
            "ev.json",
            "--truth",
            "truth.json",
        ],
        d,
    );
    let ev: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("ev.json")).unwrap()).unwrap();
    let starts: Vec<Vec<f64>> = ev["actuators"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| {
            a["alarms"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x["start"].as_f64().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(starts.len(), 2);
    assert!(
        starts[0].len() == 1 && (starts[0][0] - 20.0).abs() < 0.1,
        "{starts:?}"
    );
    assert!(
        starts[1].len() == 2
            && (starts[1][0] - 10.0).abs() < 0.1
            && (starts[1][1] - 30.0).abs() < 0.1,
        "{starts:?}"
    );

    // A bar no candidate reaches: refused, nothing written.
    let mut high = args.to_vec();
    high.extend(["--min-contrast", "1e6"]);
    high[8] = "det2.json";
    let o = fdi(&high, d);
    assert_fails(
        &o,
        &["below 1000000", "--min-contrast", "no file written"],
        &d.join("det2.json"),
    );
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn design_from_one_record_holds_out_its_end() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::simulate_smd(d, &["--noise", "0.001", "--seconds", "400"]);
    let o = fdi_ok(
        &[
            "design",
            "run.csv",
            "--inputs",
            "u1,u2,u3",
            "--outputs",
            "y1,y2,y3",
            "--out",
            "det.json",
        ],
        d,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("record 1, samples 0..2401"), "{text}");
    let det: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    // Displacement sensors: the identified D is noise (within its standard errors), so the
    // displacement variant; at least the system's 6 states; a contrast well above the bar.
    assert_eq!(det["variant"], "displacement");
    assert!(
        det["design"]["order"].as_u64().unwrap() >= 6,
        "{}",
        det["design"]
    );
    for c in det["design"]["contrast"].as_array().unwrap() {
        assert!(c.as_f64().unwrap() > 20.0, "{}", det["design"]);
    }
    // Too short to split: a clear error.
    common::simulate_smd(d, &["--seconds", "30"]);
    let o = fdi(
        &[
            "design",
            "run.csv",
            "--inputs",
            "u1,u2,u3",
            "--outputs",
            "y1,y2,y3",
            "--out",
            "det3.json",
        ],
        d,
    );
    assert_fails(
        &o,
        &["too short to split", "second one"],
        &d.join("det3.json"),
    );
}

/// The three-step path at its defaults, away from the project's defaults (150 Hz band,
/// 1.5% noise, set B): synthesize either measures a contrast of at least 10 on the
/// calibration record or refuses; a hand setting that amplifies sensor noise is flagged.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn default_identify_and_synthesize_never_write_a_blind_detector() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = [
        "--band",
        "150",
        "--noise",
        "0.015",
        "--force-noise",
        "0.015",
    ];
    for (seed, name) in [("1", "h1.csv"), ("2", "h2.csv")] {
        let mut args = vec!["simulate", "truss", "--seed", seed, "--out", name];
        args.extend(base);
        fdi_ok(&args, d);
    }
    let io = ["--inputs", "u1,u2", "--outputs", "a2,a3"];
    let mut args = vec!["identify", "h1.csv"];
    args.extend(io);
    args.extend(["--out", "m.json"]);
    let o = fdi_ok(&args, d);
    // The default order is not the largest gap (1999 of 2000 here), and the model has
    // no unstable mode.
    let text = String::from_utf8_lossy(&o.stdout);
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("m.json")).unwrap()).unwrap();
    let n = model["identification"]["settings"]["order"]
        .as_u64()
        .unwrap();
    assert!((20..=400).contains(&n), "order {n}: {text}");
    assert!(
        !common::stderr(&o).contains("unstable"),
        "{}",
        common::stderr(&o)
    );
    let o = fdi(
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
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    if o.status.success() {
        let line = out
            .lines()
            .find(|l| l.starts_with("contrast on the calibration records"))
            .unwrap();
        for part in line.rsplit(": ").next().unwrap().split(", ") {
            let c: f64 = part.split(' ').nth(1).unwrap().parse().unwrap();
            assert!(c >= 10.0, "{line}");
        }
    } else {
        assert_fails(&o, &["below 10", "fdi design"], &d.join("det.json"));
    }
    // The hand setting of the issue: a short observer, a large order.
    let mut args = vec!["identify", "h1.csv"];
    args.extend(io);
    args.extend([
        "--observer-order",
        "100",
        "--order",
        "160",
        "--out",
        "m2.json",
    ]);
    fdi_ok(&args, d);
    let o = fdi(&["synthesize", "m2.json", "--out", "det2.json"], d);
    let err = common::stderr(&o);
    assert!(
        err.contains("amplifies sensor noise") || err.contains("Eq. 9"),
        "{err}"
    );
}

/// The first tier's design: the paper's Section III system (three inputs, three outputs, a
/// sample time of 0.1 s), a short search, the detector it writes finding the paper's Fig. 2
/// failures (each actuator off) on a record of another seed, and nothing else.
#[test]
fn design_on_the_section3_system_finds_every_failure() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::healthy_smd_pair(d);
    fdi_ok(
        &[
            "simulate", "smd", "--faulty", "--noise", "0.01", "--seed", "3", "--out", "f.csv",
        ],
        d,
    );
    fdi_ok(
        &[
            "design",
            "h1.csv",
            "h2.csv",
            "--inputs",
            "u1,u2,u3",
            "--outputs",
            "y1,y2,y3",
            "--observer-orders",
            "8,16",
            "--orders",
            "6,8,10,14",
            "--out",
            "det.json",
        ],
        d,
    );
    fdi_ok(
        &[
            "monitor", "det.json", "f.csv", "--out", "r.csv", "--events", "ev.json",
        ],
        d,
    );
    let ev: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("ev.json")).unwrap()).unwrap();
    // Fig. 2: u1 off over 10-15 s and 30-35 s, u2 over 10-15 s, u3 over 15-35 s.
    let truth: [&[(f64, f64)]; 3] = [
        &[(10.0, 15.0), (30.0, 35.0)],
        &[(10.0, 15.0)],
        &[(15.0, 35.0)],
    ];
    for (a, want) in ev["actuators"].as_array().unwrap().iter().zip(truth) {
        let got: Vec<(f64, f64, f64)> = a["alarms"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| {
                (
                    x["start"].as_f64().unwrap(),
                    x["end"].as_f64().unwrap_or(f64::INFINITY),
                    x["delivered"].as_f64().unwrap_or(f64::NAN),
                )
            })
            .collect();
        assert_eq!(got.len(), want.len(), "{}: {got:?}", a["name"]);
        for ((start, end, g), (s0, e0)) in got.iter().zip(want) {
            // Within a second (ten samples) of each edge; off: delivered near 0.
            assert!(
                (start - s0).abs() <= 1.0 && (end - e0).abs() <= 1.0,
                "{got:?}"
            );
            assert!(g.abs() <= 0.1, "{}: delivered {g}", a["name"]);
        }
    }
}

/// A sensor that never moves (dead: all zero in every record) is named as one where the
/// coherence is reported and where the output set without it is chosen, and the detector is
/// designed on the others.
#[test]
fn design_names_a_dead_sensor_and_designs_without_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fdi_ok(
        &[
            "simulate",
            "truss",
            "--seconds",
            "20",
            "--seed",
            "4",
            "--out",
            "h.csv",
        ],
        d,
    );
    // Column 5 (from 0) of t,u1,u2,a1,a2,a3,a4 is a3.
    let text = std::fs::read_to_string(d.join("h.csv")).unwrap();
    assert!(text.starts_with("t,u1,u2,a1,a2,a3,a4"));
    std::fs::write(d.join("dead.csv"), common::hold_column(&text, 5, "0")).unwrap();
    let o = fdi_ok(
        &[
            "design",
            "dead.csv",
            "--inputs",
            "u1,u2",
            "--outputs",
            "a1,a3,a4",
            "--observer-orders",
            "20,40",
            "--out",
            "det.json",
        ],
        d,
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("a3 does not vary in any record (a dead, disconnected or stuck sensor)"),
        "{out}"
    );
    assert!(
        out.contains("a3 (does not vary) dropped: a sensor that does not vary"),
        "{out}"
    );
    assert!(out.contains("output channel \"a3\" is all zero"), "{out}");
    assert!(!out.contains("a3 carries much excitation"), "{out}");
    let det: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    assert_eq!(det["outputs"], serde_json::json!(["a1", "a4"]));
}
