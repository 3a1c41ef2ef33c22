//! End-to-end tests of `fdi identify`.

use std::path::Path;
use std::process::{Command, Output};

fn fdi(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fdi"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run fdi")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_fails(o: &Output, needles: &[&str], out: &Path) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "expected {n:?} in: {err}");
    }
    assert!(!out.exists(), "{} was written", out.display());
}

const IO: [&str; 4] = ["--inputs", "u1,u2,u3", "--outputs", "y1,y2,y3"];

fn with_io<'a>(head: &[&'a str], tail: &[&'a str]) -> Vec<&'a str> {
    head.iter().chain(IO.iter()).chain(tail).copied().collect()
}

#[test]
fn identify_synthesize_monitor_from_records_alone() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(fdi(
        &[
            "simulate",
            "smd",
            "--seconds",
            "300",
            "--noise",
            "0.001",
            "--seed",
            "2",
            "--out",
            "healthy.csv"
        ],
        d
    )
    .status
    .success());
    assert!(fdi(
        &["simulate", "smd", "--faulty", "--noise", "0.001", "--seed", "3", "--out", "run.csv"],
        d
    )
    .status
    .success());
    let o = fdi(
        &with_io(
            &["identify", "healthy.csv"],
            &["--order", "6", "--out", "model.json"],
        ),
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("freq (Hz)") && stdout.contains("EMAC"),
        "{stdout}"
    );
    // The model file carries the metadata.
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("model.json")).unwrap()).unwrap();
    assert_eq!(model["identification"]["settings"]["order"], 6);
    assert_eq!(
        model["identification"]["modes"].as_array().unwrap().len(),
        3
    );
    assert!(
        model["identification"]["hankel_singular_values"]
            .as_array()
            .unwrap()
            .len()
            >= 6
    );
    let o = fdi(&["synthesize", "model.json", "--out", "det.json"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = fdi(&["monitor", "det.json", "run.csv", "--out", "res.csv"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    // At t = 20 s only actuator 3 is failed; at t = 45 s none is.
    let text = std::fs::read_to_string(d.join("res.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let level = |from: f64, to: f64, col: usize| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| r[0] >= from && r[0] < to)
            .map(|r| r[col] * r[col])
            .collect();
        (v.iter().sum::<f64>() / v.len() as f64).sqrt()
    };
    let (failed, healthy) = (level(16.0, 29.0, 3), level(40.0, 50.0, 3));
    assert!(failed > 10.0 * healthy, "u3: {failed:e} vs {healthy:e}");
    let (u1_quiet, u1_failed) = (level(16.0, 29.0, 1), level(31.0, 35.0, 1));
    assert!(
        u1_failed > 10.0 * u1_quiet,
        "u1: {u1_failed:e} vs {u1_quiet:e}"
    );
}

#[test]
fn bad_identification_requests() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(fdi(
        &["simulate", "smd", "--seconds", "20", "--out", "short.csv"],
        d
    )
    .status
    .success());
    let out = d.join("m.json");
    // 201 samples cannot carry an observer of order 50.
    let o = fdi(
        &with_io(
            &["identify", "short.csv"],
            &["--observer-order", "50", "--out", "m.json"],
        ),
        d,
    );
    assert_fails(&o, &["short.csv", "usable samples", "observer order"], &out);
    // Order 40 does not fit a 3 x 3-block Hankel of 3 outputs and 3 inputs.
    let o = fdi(
        &with_io(
            &["identify", "short.csv"],
            &[
                "--order",
                "40",
                "--observer-order",
                "5",
                "--alpha",
                "3",
                "--beta",
                "3",
                "--out",
                "m.json",
            ],
        ),
        d,
    );
    assert_fails(
        &o,
        &["order 40 is larger than the Hankel matrix allows"],
        &out,
    );
    // A channel that is not in the file.
    let o = fdi(
        &[
            "identify",
            "short.csv",
            "--inputs",
            "u1,u9",
            "--outputs",
            "y1",
            "--out",
            "m.json",
        ],
        d,
    );
    assert_fails(&o, &["short.csv", "no column named \"u9\""], &out);
    // An input that never moves.
    let text = std::fs::read_to_string(d.join("short.csv")).unwrap();
    let zeroed: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(k, l)| {
            let mut f: Vec<&str> = l.split(',').collect();
            if k > 0 {
                f[2] = "0";
            }
            f.join(",")
        })
        .collect();
    std::fs::write(d.join("dead.csv"), zeroed.join("\n")).unwrap();
    let o = fdi(&with_io(&["identify", "dead.csv"], &["--out", "m.json"]), d);
    assert_fails(&o, &["input channel \"u2\" is all zero"], &out);
    // A non-finite sample and a ragged row.
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines[7] = lines[7]
        .replacen(',', ",inf,", 1)
        .split(',')
        .take(7)
        .collect::<Vec<_>>()
        .join(",");
    std::fs::write(d.join("inf.csv"), lines.join("\n")).unwrap();
    let o = fdi(&with_io(&["identify", "inf.csv"], &["--out", "m.json"]), d);
    assert_fails(&o, &["inf.csv", "line 8", "not finite"], &out);
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines[9].push_str(",1");
    std::fs::write(d.join("ragged.csv"), lines.join("\n")).unwrap();
    let o = fdi(
        &with_io(&["identify", "ragged.csv"], &["--out", "m.json"]),
        d,
    );
    assert_fails(
        &o,
        &["ragged.csv", "line 10 has 8 fields but the header has 7"],
        &out,
    );
    // Two records of different sample times.
    let slow: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k == 0 {
                return l.to_owned();
            }
            let mut f: Vec<String> = l.split(',').map(str::to_owned).collect();
            f[0] = format!("{}", (k - 1) as f64 * 0.2);
            f.join(",")
        })
        .collect();
    std::fs::write(d.join("slow.csv"), slow.join("\n")).unwrap();
    let o = fdi(
        &with_io(&["identify", "short.csv", "slow.csv"], &["--out", "m.json"]),
        d,
    );
    assert_fails(&o, &["slow.csv", "sample time 0.2 s differs"], &out);
}

#[test]
fn monitor_plots_and_scores_against_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ok = |o: Output| assert!(o.status.success(), "{}", stderr(&o));
    ok(fdi(
        &[
            "simulate",
            "smd",
            "--faulty",
            "--out",
            "run.csv",
            "--model-out",
            "m.json",
            "--truth-out",
            "truth.json",
        ],
        d,
    ));
    ok(fdi(&["synthesize", "m.json", "--out", "det.json"], d));
    let o = fdi(
        &[
            "monitor",
            "det.json",
            "run.csv",
            "--out",
            "r.csv",
            "--truth",
            "truth.json",
            "--plot",
            "r.png",
        ],
        d,
    );
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    ok(o);
    assert_eq!(
        stdout.matches("failures detected, isolated").count(),
        3,
        "{stdout}"
    );
    let png = std::fs::read(d.join("r.png")).unwrap();
    assert!(
        png.len() > 10_000 && png.starts_with(b"\x89PNG"),
        "a PNG of {} bytes",
        png.len()
    );
    let o = fdi(
        &[
            "monitor", "det.json", "run.csv", "--out", "r2.csv", "--plot", "r2.svg",
        ],
        d,
    );
    ok(o);
    assert!(std::fs::read_to_string(d.join("r2.svg"))
        .unwrap()
        .contains("<svg"));
    // A plot format fdi does not write: exit 2, nothing written.
    let o = fdi(
        &[
            "monitor", "det.json", "run.csv", "--out", "r3.csv", "--plot", "r3.jpg",
        ],
        d,
    );
    assert_fails(&o, &["r3.jpg", ".png or .svg"], &d.join("r3.csv"));
    // A truth file naming an actuator the detector does not have.
    std::fs::write(
        d.join("bad-truth.json"),
        r#"{"faults": [{"actuator": "u9", "start": 1, "end": 2}]}"#,
    )
    .unwrap();
    let o = fdi(
        &[
            "monitor",
            "det.json",
            "run.csv",
            "--out",
            "r4.csv",
            "--truth",
            "bad-truth.json",
        ],
        d,
    );
    assert_fails(&o, &["bad-truth.json", "\"u9\""], &d.join("r4.csv"));
}
