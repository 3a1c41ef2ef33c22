//! End-to-end tests: the real `fdi` binary on real files.

use crate::common::{assert_fails, fdi, fdi_ok};
use std::path::{Path, PathBuf};

fn setup() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().to_owned();
    fdi_ok(
        &[
            "simulate",
            "smd",
            "--faulty",
            "--out",
            "run.csv",
            "--model-out",
            "model.json",
        ],
        &p,
    );
    (dir, p)
}

#[test]
fn simulate_synthesize_monitor_pipeline() {
    let (_keep, dir) = setup();
    fdi_ok(&["synthesize", "model.json", "--out", "det.json"], &dir);
    fdi_ok(
        &["monitor", "det.json", "run.csv", "--out", "res.csv"],
        &dir,
    );
    let text = std::fs::read_to_string(dir.join("res.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,u1,u2,u3"));
    // 501 samples, p = 4: the first row is at t0 + p dt = 0.4 s.
    let first: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!((first[0] - 0.4).abs() < 1e-12, "{first:?}");
    assert!(
        first[1..].iter().all(|e| e.abs() < 1e-10),
        "healthy start: {first:?}"
    );
    assert_eq!(text.lines().count(), 1 + 501 - 4);
    // Rows during actuator 3's failure (15-35 s) light only its residual... and actuator 1's
    // in 30-35 s; at t = 20 s only u3 is failed.
    let row20: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap())
                .collect::<Vec<f64>>()
        })
        .find(|r| (r[0] - 20.0).abs() < 1e-9)
        .unwrap();
    assert!(
        row20[1].abs() < 1e-10 && row20[2].abs() < 1e-10 && row20[3].abs() > 1e-4,
        "{row20:?}"
    );
}

#[test]
fn monitor_with_dt_for_data_without_time() {
    let (_keep, dir) = setup();
    assert!(
        fdi(&["synthesize", "model.json", "--out", "det.json"], &dir)
            .status
            .success()
    );
    // Drop the time column and shuffle the channel order.
    let text = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split(',').collect();
        // An extra text column is ignored.
        out.push_str(&format!(
            "{},{},{},{},{},{},status\n",
            f[6], f[5], f[4], f[3], f[2], f[1]
        ));
    }
    std::fs::write(dir.join("nt.csv"), out).unwrap();
    // Without --dt: a clear error and no file.
    let o = fdi(&["monitor", "det.json", "nt.csv", "--out", "r.csv"], &dir);
    assert_fails(
        &o,
        &["nt.csv", "no time column", "--dt"],
        &dir.join("r.csv"),
    );
    fdi_ok(
        &[
            "monitor", "det.json", "nt.csv", "--out", "r.csv", "--dt", "0.1",
        ],
        &dir,
    );
    let o = fdi(
        &[
            "monitor", "det.json", "nt.csv", "--out", "r2.csv", "--dt", "0.01",
        ],
        &dir,
    );
    assert_fails(
        &o,
        &["0.01 s differs from the detector's 0.1 s"],
        &dir.join("r2.csv"),
    );
}

#[test]
fn infeasible_horizon_is_exit_2_and_no_file() {
    let (_keep, dir) = setup();
    let o = fdi(
        &[
            "synthesize",
            "model.json",
            "--horizon",
            "3",
            "--out",
            "det.json",
        ],
        &dir,
    );
    assert_fails(
        &o,
        &["horizon p = 3 is too short", "--horizon 4"],
        &dir.join("det.json"),
    );
}

const TWO_OUT_THREE_IN: &str = r#"{"dt": 0.1, "inputs": ["a", "b", "c"], "outputs": ["y1", "y2"],
  "a": [[0.5, 0], [0, 0.25]], "b": [[1, 0, 1], [0, 1, 1]], "c": [[1, 0], [0, 1]],
  "d": [[0, 0, 0], [0, 0, 0]]}"#;

#[test]
fn fewer_sensors_than_actuators() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.json"), TWO_OUT_THREE_IN).unwrap();
    let o = fdi(&["synthesize", "m.json", "--out", "d.json"], dir.path());
    assert_fails(
        &o,
        &["m.json", "q = 2 outputs and r = 3 actuators"],
        &dir.path().join("d.json"),
    );
}

#[test]
fn actuator_that_cannot_be_isolated() {
    let dir = tempfile::tempdir().unwrap();
    // Input c pushes exactly like a + b.
    let text = TWO_OUT_THREE_IN
        .replace(
            r#""outputs": ["y1", "y2"]"#,
            r#""outputs": ["y1", "y2", "y3"]"#,
        )
        .replace(
            r#""c": [[1, 0], [0, 1]]"#,
            r#""c": [[1, 0], [0, 1], [1, 1]]"#,
        )
        .replace(
            r#""d": [[0, 0, 0], [0, 0, 0]]"#,
            r#""d": [[0, 0, 0], [0, 0, 0], [0, 0, 0]]"#,
        );
    std::fs::write(dir.path().join("m.json"), text).unwrap();
    let o = fdi(&["synthesize", "m.json", "--out", "d.json"], dir.path());
    assert_fails(&o, &["cannot be isolated"], &dir.path().join("d.json"));
}

#[test]
fn malformed_model_files() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            TWO_OUT_THREE_IN.replace("[[0.5, 0], [0, 0.25]]", "[[0.5, 0], [0]]"),
            "\"a\" row 1 has 1 entries, expected 2",
        ),
        (
            TWO_OUT_THREE_IN.replace("\"dt\": 0.1,", ""),
            "missing field `dt`",
        ),
        (
            TWO_OUT_THREE_IN.replace("0.25", "1e999"),
            "not a valid model file",
        ),
        (
            TWO_OUT_THREE_IN.replace("\"dt\": 0.1", "\"dt\": -1"),
            "sample time dt = -1",
        ),
        ("{".to_string(), "not a valid model file"),
    ];
    for (k, (text, needle)) in cases.iter().enumerate() {
        let m = format!("m{k}.json");
        std::fs::write(dir.path().join(&m), text).unwrap();
        let o = fdi(&["synthesize", &m, "--out", "d.json"], dir.path());
        assert_fails(&o, &[&m, needle], &dir.path().join("d.json"));
    }
}

#[test]
fn data_missing_a_channel() {
    let (_keep, dir) = setup();
    assert!(
        fdi(&["synthesize", "model.json", "--out", "det.json"], &dir)
            .status
            .success()
    );
    let text = std::fs::read_to_string(dir.join("run.csv"))
        .unwrap()
        .replacen("y2", "y9", 1);
    std::fs::write(dir.join("bad.csv"), text).unwrap();
    let o = fdi(&["monitor", "det.json", "bad.csv", "--out", "r.csv"], &dir);
    assert_fails(
        &o,
        &["bad.csv", "no column named \"y2\"", "y9"],
        &dir.join("r.csv"),
    );
}

#[test]
fn data_with_a_bad_value() {
    let (_keep, dir) = setup();
    assert!(
        fdi(&["synthesize", "model.json", "--out", "det.json"], &dir)
            .status
            .success()
    );
    let text = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut f: Vec<&str> = lines[10].split(',').collect();
    f[2] = "NaN";
    lines[10] = f.join(",");
    std::fs::write(dir.join("nan.csv"), lines.join("\n")).unwrap();
    let o = fdi(&["monitor", "det.json", "nan.csv", "--out", "r.csv"], &dir);
    assert_fails(
        &o,
        &["nan.csv", "line 11", "\"u2\"", "not finite"],
        &dir.join("r.csv"),
    );
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn demo_runs_the_truss_experiment() {
    let dir = tempfile::tempdir().unwrap();
    let o = fdi_ok(&["demo", "--out-dir", "out"], dir.path());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        stdout.matches("failures detected, isolated").count(),
        2,
        "{stdout}"
    );
    assert!(stdout.contains("160 states"), "{stdout}");
    let out = dir.path().join("out");
    for f in [
        "healthy.csv",
        "faulty.csv",
        "truth.json",
        "model.json",
        "detector.json",
        "residuals.csv",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    // The written files chain through the CLI as the demo did.
    fdi_ok(
        &[
            "monitor",
            "detector.json",
            "faulty.csv",
            "--out",
            "again.csv",
        ],
        &out,
    );
    assert_eq!(
        std::fs::read_to_string(out.join("again.csv")).unwrap(),
        std::fs::read_to_string(out.join("residuals.csv")).unwrap()
    );
}

#[test]
fn demo_of_the_section_3_system() {
    let dir = tempfile::tempdir().unwrap();
    let o = fdi_ok(
        &["demo", "--testbed", "smd", "--out-dir", "out"],
        dir.path(),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        stdout.matches("failures detected, isolated").count(),
        3,
        "{stdout}"
    );
    for f in ["record.csv", "model.json", "detector.json", "residuals.csv"] {
        assert!(dir.path().join("out").join(f).exists(), "{f}");
    }
}

#[test]
fn help_shows_examples() {
    for args in [
        vec!["--help"],
        vec!["simulate", "--help"],
        vec!["synthesize", "--help"],
        vec!["monitor", "--help"],
        vec!["demo", "--help"],
    ] {
        let o = fdi(&args, Path::new("."));
        assert!(o.status.success());
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("Example"), "{args:?}: {text}");
    }
}

#[test]
fn accepts_a_hand_written_model_file() {
    let dir = tempfile::tempdir().unwrap();
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/hand-written-model.json");
    fdi_ok(
        &["synthesize", fixture.to_str().unwrap(), "--out", "d.json"],
        dir.path(),
    );
    let det: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("d.json")).unwrap()).unwrap();
    assert_eq!(det["inputs"], serde_json::json!(["f1", "f2"]));
    assert_eq!(det["variant"], "displacement");
    // n = 4, q = r = 2: p (q - r + 1) >= n - r + 1 gives p = 3.
    assert_eq!(det["horizon"], 3);
}

/// `fdi monitor DET DATA MORE... --out-dir DIR`: each record's residuals and events in DIR
/// under its stem, byte for byte those of monitoring it alone (the drift tracked, its grid
/// kept from one record to the next); several records without --out-dir, --out-dir with a
/// single-record flag, and two records of one name are refused before anything is written.
#[test]
fn several_records_to_a_directory_are_each_their_own_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    crate::common::healthy_smd_pair(d);
    crate::common::identify_and_calibrate(d, "u1,u2,u3", "y1,y2,y3", "6");
    for (seed, name, extra) in [
        (
            "7",
            "a.csv",
            &["--frequency-scale", "1.02", "--fault", "u2:60-80:0.5"][..],
        ),
        ("8", "b.csv", &[][..]),
    ] {
        let mut args = vec![
            "simulate",
            "smd",
            "--seconds",
            "100",
            "--seed",
            seed,
            "--out",
            name,
        ];
        args.extend_from_slice(extra);
        fdi_ok(&args, d);
    }
    fdi_ok(
        &["monitor", "det.json", "a.csv", "b.csv", "--out-dir", "out"],
        d,
    );
    for stem in ["a", "b"] {
        let (res, ev) = (format!("{stem}1.csv"), format!("{stem}1.json"));
        fdi_ok(
            &[
                "monitor",
                "det.json",
                &format!("{stem}.csv"),
                "--out",
                &res,
                "--events",
                &ev,
            ],
            d,
        );
        for (many, alone) in [
            (format!("{stem}.csv"), res),
            (format!("{stem}.events.json"), ev),
        ] {
            let many = std::fs::read(d.join("out").join(&many)).unwrap();
            assert!(
                many == std::fs::read(d.join(&alone)).unwrap(),
                "{stem}: {alone}"
            );
        }
    }
    // The drifted record's alarm is there (its first 40 s, 400 samples, find the scale).
    let ev: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("out/a.events.json")).unwrap()).unwrap();
    assert_eq!(
        ev["actuators"][1]["alarms"].as_array().map(Vec::len),
        Some(1)
    );
    std::fs::create_dir(d.join("x")).unwrap();
    std::fs::copy(d.join("b.csv"), d.join("x/b.csv")).unwrap();
    for (args, needle) in [
        (
            &["monitor", "det.json", "a.csv", "b.csv", "--out", "r.csv"][..],
            "--out-dir",
        ),
        (
            &[
                "monitor",
                "det.json",
                "a.csv",
                "--out-dir",
                "o2",
                "--events",
                "e.json",
            ][..],
            "--events",
        ),
        (
            &["monitor", "det.json", "b.csv", "x/b.csv", "--out-dir", "o3"][..],
            "different names",
        ),
    ] {
        assert_fails(&fdi(args, d), &[needle], &d.join("o3"));
    }
    assert!(!d.join("r.csv").exists() && !d.join("o2").exists());
}
