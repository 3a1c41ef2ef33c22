//! End-to-end tests of `fdi identify`.

use crate::common;
use crate::common::{assert_fails, fdi, fdi_ok, stderr};
use std::path::Path;
use std::process::Command;

const IO: [&str; 4] = ["--inputs", "u1,u2,u3", "--outputs", "y1,y2,y3"];

fn with_io<'a>(head: &[&'a str], tail: &[&'a str]) -> Vec<&'a str> {
    head.iter().chain(IO.iter()).chain(tail).copied().collect()
}

#[test]
fn identify_synthesize_monitor_from_records_alone() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fdi_ok(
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
            "healthy.csv",
        ],
        d,
    );
    fdi_ok(
        &[
            "simulate", "smd", "--faulty", "--noise", "0.001", "--seed", "3", "--out", "run.csv",
        ],
        d,
    );
    let o = fdi_ok(
        &with_io(
            &["identify", "healthy.csv"],
            &["--order", "6", "--out", "model.json"],
        ),
        d,
    );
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
    fdi_ok(&["synthesize", "model.json", "--out", "det.json"], d);
    fdi_ok(&["monitor", "det.json", "run.csv", "--out", "res.csv"], d);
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
    fdi_ok(
        &["simulate", "smd", "--seconds", "20", "--out", "short.csv"],
        d,
    );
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
    // An input that never moves, and a sensor that never moves (stuck at a level: its offset
    // removed, all zero): column `col` of the record held at `value`.
    let text = std::fs::read_to_string(d.join("short.csv")).unwrap();
    let held = |name: &str, col: usize, value: &str| {
        std::fs::write(d.join(name), common::hold_column(&text, col, value)).unwrap();
        fdi(&with_io(&["identify", name], &["--out", "m.json"]), d)
    };
    let o = held("dead.csv", 2, "0");
    assert_fails(&o, &["input channel \"u2\" is all zero"], &out);
    let o = held("stuck.csv", 5, "0.125");
    assert_fails(
        &o,
        &["output channel \"y2\" is", "dead, disconnected or stuck"],
        &out,
    );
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
    fdi_ok(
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
    );
    fdi_ok(&["synthesize", "m.json", "--out", "det.json"], d);
    let o = fdi_ok(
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
    fdi_ok(
        &[
            "monitor", "det.json", "run.csv", "--out", "r2.csv", "--plot", "r2.svg",
        ],
        d,
    );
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

/// Healthy identification and calibration records and a faulty run of the Section III system.
fn calibrated(d: &Path) {
    fdi_ok(
        &[
            "simulate",
            "smd",
            "--seconds",
            "499.9",
            "--noise",
            "0.001",
            "--seed",
            "5",
            "--out",
            "h1.csv",
        ],
        d,
    );
    fdi_ok(
        &[
            "simulate",
            "smd",
            "--seconds",
            "499.9",
            "--noise",
            "0.001",
            "--seed",
            "6",
            "--out",
            "h2.csv",
        ],
        d,
    );
    fdi_ok(
        &[
            "simulate", "smd", "--faulty", "--noise", "0.001", "--seed", "7", "--out", "run.csv",
        ],
        d,
    );
    fdi_ok(
        &with_io(
            &["identify", "h1.csv"],
            &["--order", "6", "--out", "m.json"],
        ),
        d,
    );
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
}

#[test]
fn events_file_has_one_alarm_per_fault() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    calibrated(d);
    fdi_ok(
        &[
            "monitor", "det.json", "run.csv", "--out", "r.csv", "--events", "e.json",
        ],
        d,
    );
    let text = std::fs::read_to_string(d.join("e.json")).unwrap();
    let ev: serde_json::Value = serde_json::from_str(&text).unwrap();
    let acts = ev["actuators"].as_array().unwrap();
    assert_eq!(acts.len(), 3);
    let counts: Vec<usize> = acts
        .iter()
        .map(|a| a["alarms"].as_array().unwrap().len())
        .collect();
    assert_eq!(counts, vec![2, 1, 1], "{text}");
    // The contract's keys, in order.
    assert!(text.find("\"name\"").unwrap() < text.find("\"threshold\"").unwrap());
    assert!(text.find("\"start\"").unwrap() < text.find("\"end\"").unwrap());
    for (a, starts) in acts.iter().zip([vec![10.0, 30.0], vec![10.0], vec![15.0]]) {
        assert!(a["threshold"].as_f64().unwrap() > 0.0);
        for (al, s) in a["alarms"].as_array().unwrap().iter().zip(starts) {
            let start = al["start"].as_f64().unwrap();
            assert!(start >= s && start <= s + 1.0, "{al}");
            assert!(
                al["end"].as_f64().unwrap() > start
                    && al["peak"].as_f64().unwrap() > a["threshold"].as_f64().unwrap()
            );
        }
    }
    // Without thresholds there is nothing to decide with.
    fdi_ok(&["synthesize", "m.json", "--out", "plain.json"], d);
    let o = fdi(
        &[
            "monitor",
            "plain.json",
            "run.csv",
            "--out",
            "r2.csv",
            "--events",
            "e2.json",
        ],
        d,
    );
    assert_fails(
        &o,
        &["no alarm thresholds", "--calibrate"],
        &d.join("r2.csv"),
    );
}

#[test]
fn stream_through_a_pipe_equals_batch() {
    use std::io::{BufRead, Write};
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    calibrated(d);
    assert!(
        fdi(&["monitor", "det.json", "run.csv", "--out", "batch.csv"], d)
            .status
            .success()
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_fdi"))
        .args([
            "monitor", "det.json", "-", "--stream", "--events", "se.json",
        ])
        .current_dir(d)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // A watchdog: a stream that stops answering fails the test instead of hanging it.
    let pid = child.id();
    std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_secs(60));
        let _ = Command::new("kill").arg(pid.to_string()).status();
    });
    let text = std::fs::read_to_string(d.join("run.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut stdin = child.stdin.take().unwrap();
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    // Row by row: after the header and p + 1 samples, a residual row is available at once,
    // while the writer keeps the pipe open.
    let det: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    let p = det["horizon"].as_u64().unwrap() as usize;
    for l in &lines[..p + 2] {
        writeln!(stdin, "{l}").unwrap();
    }
    stdin.flush().unwrap();
    let mut first = String::new();
    stdout.read_line(&mut first).unwrap();
    assert_eq!(first.trim(), "t,u1,u2,u3");
    let mut row = String::new();
    stdout.read_line(&mut row).unwrap();
    let t: f64 = row.split(',').next().unwrap().parse().unwrap();
    assert!(
        (t - p as f64 * 0.1).abs() < 1e-9,
        "first residual at t0 + p dt: {row}"
    );
    for l in &lines[p + 2..] {
        writeln!(stdin, "{l}").unwrap();
    }
    drop(stdin);
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut rest).unwrap();
    assert!(child.wait().unwrap().success());
    let streamed: String = std::iter::once(first)
        .chain(std::iter::once(row))
        .chain(rest.lines().map(|l| format!("{l}\n")))
        .filter(|l| !l.starts_with('#'))
        .collect();
    assert_eq!(
        streamed,
        std::fs::read_to_string(d.join("batch.csv")).unwrap(),
        "stream and batch residuals differ"
    );
    assert!(rest.contains("# alarm on u3"), "{rest}");
    let ev: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("se.json")).unwrap()).unwrap();
    assert_eq!(ev["actuators"][0]["alarms"].as_array().unwrap().len(), 2);
}

/// A record exported with a decimal-comma locale (semicolon-separated, `0,125`) or
/// tab-separated monitors as the comma-separated one: the same residuals, byte for byte, from
/// the row-by-row monitor, the whole-record one (`--plot`) and the stream.
#[test]
fn semicolon_and_tab_separated_records_monitor_as_the_comma_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    calibrated(d);
    let text = std::fs::read_to_string(d.join("run.csv")).unwrap();
    std::fs::write(
        d.join("run-eu.csv"),
        text.replace(',', ";").replace('.', ","),
    )
    .unwrap();
    std::fs::write(d.join("run-tab.csv"), text.replace(',', "\t")).unwrap();
    let residuals = |record: &str, extra: &[&str]| -> String {
        let mut args = vec!["monitor", "det.json", record, "--out", "r.csv"];
        args.extend_from_slice(extra);
        fdi_ok(&args, d);
        std::fs::read_to_string(d.join("r.csv")).unwrap()
    };
    let want = residuals("run.csv", &[]);
    for record in ["run-eu.csv", "run-tab.csv"] {
        assert_eq!(residuals(record, &[]), want, "{record}");
        assert_eq!(
            residuals(record, &["--plot", "p.png"]),
            want,
            "{record} --plot"
        );
        let o = fdi_ok(&["monitor", "det.json", record, "--stream"], d);
        let streamed: String = String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_eq!(streamed, want, "{record} --stream");
    }
}

#[test]
fn bad_row_stops_the_stream_and_keeps_what_was_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    calibrated(d);
    let text = std::fs::read_to_string(d.join("run.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    lines[30] = lines[30]
        .replacen(',', ",oops,", 1)
        .split(',')
        .take(7)
        .collect::<Vec<_>>()
        .join(",");
    std::fs::write(d.join("bad.csv"), lines.join("\n") + "\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_fdi"))
        .args(["monitor", "det.json", "-", "--stream"])
        .current_dir(d)
        .stdin(std::fs::File::open(d.join("bad.csv")).unwrap())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("line 31") && err.contains("oops"), "{err}");
    let out = String::from_utf8_lossy(&o.stdout);
    // Header, then the residuals of samples p..=28 (lines p + 2 ..= 30).
    let det: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    let p = det["horizon"].as_u64().unwrap() as usize;
    assert_eq!(
        out.lines().filter(|l| !l.starts_with('#')).count(),
        1 + 29 - p,
        "{out}"
    );
    // A row with a missing field.
    lines[30] = text
        .lines()
        .nth(30)
        .unwrap()
        .rsplit_once(',')
        .unwrap()
        .0
        .to_owned();
    std::fs::write(d.join("short.csv"), lines.join("\n") + "\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_fdi"))
        .args(["monitor", "det.json", "-", "--stream"])
        .current_dir(d)
        .stdin(std::fs::File::open(d.join("short.csv")).unwrap())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("line 31 has 6 fields but the header has 7"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn identify_plots_singular_values_and_stabilization() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The committed fixture record, as the guide's figures come from committed commands.
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/smd-record.csv");
    let h = fixture.to_str().unwrap();
    fdi_ok(
        &with_io(
            &["identify", h],
            &["--order", "6", "--plot", "id.png", "--out", "m.json"],
        ),
        d,
    );
    let png = std::fs::read(d.join("id.png")).unwrap();
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 20_000,
        "{} bytes",
        png.len()
    );
    let o = fdi(
        &with_io(
            &["identify", h],
            &["--order", "6", "--plot", "id.gif", "--out", "m2.json"],
        ),
        d,
    );
    assert_fails(&o, &["id.gif", ".png or .svg"], &d.join("m2.json"));
}

#[test]
fn mat_files_written_by_scipy_give_the_same_model_and_residuals_as_the_csv() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let f = |name: &str| fixtures.join(name).to_str().unwrap().to_owned();
    let (csv, vars, matrix) = (
        f("smd-record.csv"),
        f("smd-record-vars.mat"),
        f("smd-record-matrix.mat"),
    );
    fdi_ok(
        &with_io(
            &["identify", &csv],
            &["--order", "6", "--out", "m-csv.json"],
        ),
        d,
    );
    fdi_ok(
        &with_io(
            &["identify", &vars],
            &["--order", "6", "--out", "m-vars.json"],
        ),
        d,
    );
    fdi_ok(
        &with_io(
            &["identify", &matrix],
            &[
                "--order",
                "6",
                "--columns",
                "t,u1,u2,u3,y1,y2,y3",
                "--out",
                "m-matrix.json",
            ],
        ),
        d,
    );
    let model = |n: &str| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(n)).unwrap()).unwrap();
        (
            v["a"].clone(),
            v["b"].clone(),
            v["c"].clone(),
            v["d"].clone(),
        )
    };
    assert_eq!(model("m-csv.json"), model("m-vars.json"));
    assert_eq!(model("m-csv.json"), model("m-matrix.json"));
    fdi_ok(&["synthesize", "m-csv.json", "--out", "det.json"], d);
    fdi_ok(&["monitor", "det.json", &csv, "--out", "r-csv.csv"], d);
    fdi_ok(&["monitor", "det.json", &vars, "--out", "r-vars.csv"], d);
    fdi_ok(
        &[
            "monitor",
            "det.json",
            &matrix,
            "--columns",
            "t,u1,u2,u3,y1,y2,y3",
            "--out",
            "r-matrix.csv",
        ],
        d,
    );
    let read = |n: &str| std::fs::read_to_string(d.join(n)).unwrap();
    assert_eq!(read("r-csv.csv"), read("r-vars.csv"));
    assert_eq!(read("r-csv.csv"), read("r-matrix.csv"));
    // A matrix without --columns, a wrong column count, a file that is not MAT v5.
    let o = fdi(&with_io(&["identify", &matrix], &["--out", "x.json"]), d);
    assert_fails(
        &o,
        &["smd-record-matrix.mat", "--columns"],
        &d.join("x.json"),
    );
    let o = fdi(
        &with_io(
            &["identify", &matrix],
            &["--columns", "t,u1", "--out", "x.json"],
        ),
        d,
    );
    assert_fails(&o, &["3001 x 7", "2 channels"], &d.join("x.json"));
    std::fs::write(
        d.join("fake.mat"),
        "MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5",
    )
    .unwrap();
    let o = fdi(&with_io(&["identify", "fake.mat"], &["--out", "x.json"]), d);
    assert_fails(
        &o,
        &["fake.mat", "v7.3 (HDF5) files are not supported"],
        &d.join("x.json"),
    );
}

#[test]
fn from_rest_fits_every_sample() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fdi_ok(
        &[
            "simulate",
            "smd",
            "--seconds",
            "50",
            "--seed",
            "4",
            "--out",
            "h.csv",
        ],
        d,
    );
    let rows = std::fs::read_to_string(d.join("h.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    let settings = |extra: &[&str]| {
        let mut tail = vec!["--order", "6", "--observer-order", "20", "--out", "m.json"];
        tail.extend_from_slice(extra);
        fdi_ok(&with_io(&["identify", "h.csv"], &tail), d);
        let model: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("m.json")).unwrap()).unwrap();
        model["identification"]["settings"].clone()
    };
    let unknown = settings(&[]);
    assert_eq!(unknown["initial_state"], "unknown");
    assert_eq!(unknown["equations"], rows - 20);
    let rest = settings(&["--from-rest"]);
    assert_eq!(rest["initial_state"], "rest");
    assert_eq!(rest["equations"], rows);
}

#[test]
fn verbose_runs_say_where_the_time_went() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::healthy_smd_pair(d);
    let quiet = fdi_ok(&with_io(&["identify", "h1.csv"], &["--out", "m.json"]), d);
    assert!(
        !stderr(&quiet).contains("time by stage"),
        "{}",
        stderr(&quiet)
    );
    let plain = std::fs::read(d.join("m.json")).unwrap();
    let o = fdi_ok(
        &with_io(&["identify", "h1.csv"], &["--out", "m.json", "-v"]),
        d,
    );
    let err = stderr(&o);
    assert!(err.contains("identify: wall-clock time by stage"), "{err}");
    for stage in [
        "okid gram",
        "okid solve",
        "era factor",
        "era sweep",
        "era realize",
        "fit",
        "all stages",
    ] {
        assert!(
            err.lines()
                .any(|l| l.trim_start().starts_with(stage) && l.ends_with(" s")),
            "no {stage} line in {err}"
        );
    }
    // A measurement, in no file: the model is the same with and without -v.
    assert!(
        std::fs::read(d.join("m.json")).unwrap() == plain,
        "-v changed the model file"
    );
    let o = fdi_ok(
        &with_io(
            &["design", "h1.csv", "h2.csv"],
            &[
                "--observer-orders",
                "8,12",
                "--orders",
                "6,8",
                "--out",
                "d.json",
                "-v",
            ],
        ),
        d,
    );
    let err = stderr(&o);
    assert!(err.contains("design: wall-clock time by stage"), "{err}");
    let score = err
        .lines()
        .find(|l| l.trim_start().starts_with("score "))
        .unwrap_or_else(|| panic!("no score line in {err}"));
    // Two observer orders times two orders, then the refinement's horizons and cut-offs.
    let runs: usize = score
        .split('(')
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {score:?}"));
    assert!(runs >= 4, "{score}");
    assert!(err.contains("(2 runs)"), "two OKID fits: {err}");
    assert!(err.contains("winner: era sweep"), "{err}");
    // With -v every candidate's row ends with its own time.
    let out = String::from_utf8_lossy(&o.stdout);
    let timed = out.lines().filter(|l| l.ends_with(" s)")).count();
    assert!(timed >= 4, "{out}");
}
