//! Bad input, interruption: exit 2 (or 130), a message naming the problem, no output file.

use crate::common;
use crate::common::{assert_fails, fdi, fdi_ok};
use std::path::Path;
use std::process::{Command, Stdio};

fn detector(d: &Path) {
    common::simulate_smd(d, &["--faulty"]);
    fdi_ok(&["synthesize", "m.json", "--out", "det.json"], d);
}

#[test]
fn bad_data_files_for_monitor() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    detector(d);
    let run = std::fs::read_to_string(d.join("run.csv")).unwrap();
    let rows: Vec<&str> = run.lines().collect();
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "empty.csv",
            String::new(),
            vec!["empty.csv", "the file is empty"],
        ),
        (
            "header.csv",
            format!("{}\n", rows[0]),
            vec!["header.csv", "no data rows"],
        ),
        (
            "dup.csv",
            run.replacen("y3", "y2", 1),
            vec!["dup.csv", "duplicated", "\"y2\""],
        ),
        (
            "gap.csv",
            rows.iter()
                .enumerate()
                .filter(|(k, _)| *k != 100)
                .map(|(_, l)| format!("{l}\n"))
                .collect(),
            vec!["gap.csv", "line 101", "time step"],
        ),
        (
            "back.csv",
            {
                // Line 52 repeats line 51's time.
                let mut v: Vec<String> = rows.iter().map(|l| l.to_string()).collect();
                let t51 = rows[50].split(',').next().unwrap();
                let rest = rows[51].split_once(',').unwrap().1;
                v[51] = format!("{t51},{rest}");
                v.join("\n")
            },
            vec!["back.csv", "does not increase"],
        ),
        (
            "text.csv",
            run.replacen(
                &rows[5].to_string(),
                &rows[5]
                    .replacen(',', ",x,", 1)
                    .splitn(8, ',')
                    .take(7)
                    .collect::<Vec<_>>()
                    .join(","),
                1,
            ),
            vec!["text.csv", "line 6", "\"x\" is not a number"],
        ),
    ];
    for (name, text, needles) in cases {
        std::fs::write(d.join(name), text).unwrap();
        let o = fdi(&["monitor", "det.json", name, "--out", "r.csv"], d);
        assert_fails(&o, &needles, &d.join("r.csv"));
    }
    // --dt in conflict with the time column, and with the detector.
    let o = fdi(
        &[
            "monitor", "det.json", "run.csv", "--out", "r.csv", "--dt", "0.2",
        ],
        d,
    );
    assert_fails(
        &o,
        &["0.2 s differs from the detector's 0.1 s"],
        &d.join("r.csv"),
    );
    // Fewer samples than the horizon needs.
    std::fs::write(d.join("few.csv"), rows[..4].join("\n")).unwrap();
    let o = fdi(&["monitor", "det.json", "few.csv", "--out", "r.csv"], d);
    assert_fails(&o, &["few.csv", "3 samples", "p + 1"], &d.join("r.csv"));
}

#[test]
fn bad_model_and_detector_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    detector(d);
    let model = std::fs::read_to_string(d.join("m.json")).unwrap();
    std::fs::write(
        d.join("v9.json"),
        model.replacen("\"version\": 1", "\"version\": 9", 1),
    )
    .unwrap();
    let o = fdi(&["synthesize", "v9.json", "--out", "x.json"], d);
    assert_fails(
        &o,
        &["v9.json", "version 9 is not supported"],
        &d.join("x.json"),
    );
    let det = std::fs::read_to_string(d.join("det.json")).unwrap();
    std::fs::write(
        d.join("dv.json"),
        det.replacen("\"version\": 1", "\"version\": 2", 1),
    )
    .unwrap();
    let o = fdi(&["monitor", "dv.json", "run.csv", "--out", "r.csv"], d);
    assert_fails(
        &o,
        &["dv.json", "version 2 is not supported"],
        &d.join("r.csv"),
    );
    std::fs::write(d.join("notdet.json"), &model).unwrap();
    let o = fdi(&["monitor", "notdet.json", "run.csv", "--out", "r.csv"], d);
    assert_fails(
        &o,
        &["notdet.json", "not a valid detector file"],
        &d.join("r.csv"),
    );
    let o = fdi(&["monitor", "missing.json", "run.csv", "--out", "r.csv"], d);
    assert_fails(&o, &["missing.json"], &d.join("r.csv"));
}

#[test]
fn strict_refuses_an_unstable_model() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A short noisy record, a short observer and a generous order give unstable noise
    // modes: a warning, and with --strict an error and no file.
    fdi_ok(
        &[
            "simulate",
            "smd",
            "--seconds",
            "100",
            "--noise",
            "0.05",
            "--out",
            "h.csv",
        ],
        d,
    );
    let io = ["--inputs", "u1,u2,u3", "--outputs", "y1,y2,y3"];
    let mut args = vec!["identify", "h.csv"];
    args.extend(io);
    // (ceil(l / 2) Hankel blocks, the default before it became l, which is steadier.)
    args.extend([
        "--order",
        "30",
        "--observer-order",
        "20",
        "--alpha",
        "10",
        "--beta",
        "10",
        "--out",
        "m.json",
    ]);
    let o = fdi(&args, d);
    assert!(o.status.success());
    let warned =
        String::from_utf8_lossy(&o.stderr).contains("warning: the identified model is unstable");
    let _ = std::fs::remove_file(d.join("m.json"));
    args.push("--strict");
    let o = fdi(&args, d);
    assert!(
        warned,
        "this record and order give an unstable model (seed 1)"
    );
    assert_fails(&o, &["unstable", "--strict"], &d.join("m.json"));
}

#[test]
fn an_interrupted_run_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    detector(d);
    let run = std::fs::read_to_string(d.join("run.csv")).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_fdi"))
        .args(["monitor", "det.json", "/dev/stdin", "--out", "r.csv"])
        .current_dir(d)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    use std::io::Write;
    // Half the record, then wait until the output's temporary file exists.
    let half: String = run.lines().take(250).map(|l| format!("{l}\n")).collect();
    stdin.write_all(half.as_bytes()).unwrap();
    stdin.flush().unwrap();
    let tmp_exists = || {
        std::fs::read_dir(d)
            .unwrap()
            .any(|e| e.unwrap().file_name().to_string_lossy().ends_with(".tmp"))
    };
    let start = std::time::Instant::now();
    while !tmp_exists() {
        assert!(start.elapsed().as_secs() < 30, "no temporary file appeared");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    drop(stdin);
    assert!(!d.join("r.csv").exists());
    assert!(!tmp_exists(), "the temporary file was removed");
}

/// Runs `fdi` with a watchdog: a run that has not ended after a minute is killed and fails
/// the test (a reader thread left blocked would hang here rather than in CI's timeout).
/// Its standard output and error go to files (a pipe nobody reads would block it).
fn fdi_within_a_minute(args: &[&str], d: &Path) -> std::process::Output {
    let (out_path, err_path) = (d.join(".stdout"), d.join(".stderr"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_fdi"))
        .args(args)
        .current_dir(d)
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > std::time::Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("fdi {args:?} did not finish within a minute");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    std::process::Output {
        status,
        stdout: std::fs::read(&out_path).unwrap(),
        stderr: std::fs::read(&err_path).unwrap(),
    }
}

#[test]
fn long_files_give_the_row_by_row_result_and_stop_at_a_bad_row() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 10,001 rows: the file path parses them in blocks on a second thread.
    let o = fdi(
        &[
            "simulate",
            "smd",
            "--faulty",
            "--seconds",
            "1000",
            "--out",
            "long.csv",
            "--model-out",
            "m.json",
        ],
        d,
    );
    assert!(o.status.success());
    fdi_ok(&["synthesize", "m.json", "--out", "det.json"], d);
    let o = fdi_within_a_minute(&["monitor", "det.json", "long.csv", "--out", "r.csv"], d);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let o = fdi_within_a_minute(&["monitor", "det.json", "long.csv", "--stream"], d);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let file = std::fs::read_to_string(d.join("r.csv")).unwrap();
    let det: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    let p = det["horizon"].as_u64().unwrap() as usize;
    // The header and one row per sample from the first with a full history.
    assert_eq!(file.lines().count(), 1 + 10_001 - p);
    assert_eq!(file, String::from_utf8(o.stdout).unwrap());

    let rows: Vec<String> = std::fs::read_to_string(d.join("long.csv"))
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect();
    // A field that is not a number in the fifth block (found by the parsing thread), and a
    // time step that is wrong in the seventh (found by the filter's): each is named, and
    // no output file is left.
    let mut text = rows.clone();
    text[4999] = text[4999].replacen(',', ",x", 1);
    std::fs::write(d.join("text.csv"), text.join("\n")).unwrap();
    let o = fdi_within_a_minute(&["monitor", "det.json", "text.csv", "--out", "r2.csv"], d);
    assert_fails(
        &o,
        &["text.csv", "line 5000", "is not a number"],
        &d.join("r2.csv"),
    );
    let mut gap = rows;
    gap.remove(6999);
    std::fs::write(d.join("gap.csv"), gap.join("\n")).unwrap();
    let o = fdi_within_a_minute(&["monitor", "det.json", "gap.csv", "--out", "r3.csv"], d);
    assert_fails(
        &o,
        &["gap.csv", "line 7000", "time step"],
        &d.join("r3.csv"),
    );
}
