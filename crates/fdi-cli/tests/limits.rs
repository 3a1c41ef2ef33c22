//! Numbers that parse but are absurd (from a flag or a file): exit 2 at once with one message
//! naming the field or flag, the value and the limit; no output file, no temporary file.
//! Each case here crashed, aborted or ran for minutes before the limits were checked.

use crate::common;
use crate::common::{assert_fails, fdi, fdi_ok};
use std::path::Path;
use std::time::{Duration, Instant};

/// Runs `fdi`, asserts the refusal (see [`assert_fails`]) and that it came at once rather
/// than after an attempt at the work (a hang guard, far above the milliseconds it takes).
fn refused(args: &[&str], dir: &Path, needles: &[&str], out: &str) {
    let start = Instant::now();
    let o = fdi(args, dir);
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "fdi {args:?} took {:?}",
        start.elapsed()
    );
    assert_fails(&o, needles, &dir.join(out));
    let err = common::stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        err.lines().filter(|l| l.starts_with("error:")).count(),
        1,
        "one message: {err}"
    );
}

fn smd_files(d: &Path) {
    common::simulate_smd(d, &["--noise", "0.01"]);
    std::fs::rename(d.join("run.csv"), d.join("h.csv")).unwrap();
}

#[test]
fn absurd_detector_files_are_refused_by_monitor() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    smd_files(d);
    fdi_ok(
        &[
            "synthesize",
            "m.json",
            "--out",
            "det.json",
            "--calibrate",
            "h.csv",
            // A detector to break, not to use: its contrast does not matter.
            "--min-contrast",
            "0",
        ],
        d,
    );
    let text = std::fs::read_to_string(d.join("det.json")).unwrap();
    let mut det: serde_json::Value = serde_json::from_str(&text).unwrap();
    // Horizon 2^64 - 1 with empty coefficient lists (p + 1 wrapped to 0 and passed).
    let mut huge = det.clone();
    huge["horizon"] = serde_json::json!(u64::MAX);
    for eq in huge["actuators"].as_array_mut().unwrap() {
        eq["a"] = serde_json::json!([]);
        eq["b"] = serde_json::json!([]);
    }
    // A calibration window of 1e14 samples (aborted allocating it).
    let mut window = det.clone();
    window["calibration"]["window"] = serde_json::json!(100_000_000_000_000u64);
    let mut hold = det.clone();
    hold["calibration"]["hold"] = serde_json::json!(u64::MAX);
    det["horizon"] = serde_json::json!(5);
    for (name, value, needles) in [
        (
            "huge.json",
            huge,
            vec!["huge.json", "horizon 18446744073709551615"],
        ),
        (
            "window.json",
            window,
            vec!["window.json", "window = 100000000000000", "1..=4194304"],
        ),
        ("hold.json", hold, vec!["hold.json", "hold", "1..=4194304"]),
        ("p5.json", det, vec!["p5.json", "expected 6 coefficients"]),
    ] {
        std::fs::write(d.join(name), value.to_string()).unwrap();
        refused(
            &["monitor", name, "h.csv", "--out", "r.csv"],
            d,
            &needles,
            "r.csv",
        );
        refused(
            &[
                "monitor", name, "h.csv", "--out", "r.csv", "--plot", "r.png",
            ],
            d,
            &needles,
            "r.png",
        );
        assert!(!d.join("r.csv").exists());
    }
}

#[test]
fn absurd_synthesis_settings_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    smd_files(d);
    for (horizon, needle) in [
        ("18446744073709551615", "more than 2^64"),
        ("2000000", "above the limit of 33554432"),
    ] {
        refused(
            &[
                "synthesize",
                "m.json",
                "--horizon",
                horizon,
                "--out",
                "det.json",
            ],
            d,
            &[
                &format!("horizon p = {horizon}"),
                needle,
                "--horizon 2363 or less",
            ],
            "det.json",
        );
    }
    refused(
        &[
            "synthesize",
            "m.json",
            "--out",
            "det.json",
            "--calibrate",
            "h.csv",
            "--window",
            "100000000000000",
        ],
        d,
        &["window = 100000000000000", "1..=4194304", "--window"],
        "det.json",
    );
}

#[test]
fn absurd_identification_settings_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    smd_files(d);
    let base = ["identify", "h.csv", "--inputs", "u1", "--outputs", "y1"];
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--observer-order", "9223372036854775808", "--from-rest"],
            vec![
                "observer order 9223372036854775808",
                "more than 2^64",
                "--observer-order 8191 or less",
            ],
        ),
        (
            vec!["--observer-order", "100000000000"],
            vec!["observer order 100000000000", "above the limit of 16384"],
        ),
        (
            vec!["--order", "1000000000000"],
            vec!["order n = 1000000000000", "--order 5791 or less"],
        ),
        (
            vec!["--alpha", "1000000000000"],
            vec![
                "alpha = 1000000000000",
                "above the limit of 33554432",
                "--alpha",
            ],
        ),
        (
            vec!["--beta", "18446744073709551615"],
            vec![
                "beta = 18446744073709551615",
                "x 18446744073709551615 entries",
            ],
        ),
        (
            vec!["--era-dc", "18446744073709551615"],
            vec!["data-correlation matrix", "--era-dc"],
        ),
        (
            vec!["--era-dc", "5000"],
            vec!["data-correlation matrix", "above the limit"],
        ),
        (
            // Past the Hankel matrix's numerical rank: an observer of order 2 on one output
            // makes the Markov parameters of two states.
            vec!["--order", "12", "--observer-order", "2"],
            vec![
                "order 12 is larger than the Hankel matrix allows (2: its numerical rank",
                "lower --order to 2 or less",
            ],
        ),
        (
            // Within the memory limit but beyond what the 501 samples can fit.
            vec!["--observer-order", "5000"],
            vec!["0 usable samples", "--observer-order 166 or less"],
        ),
        // Zero: refused by name (order 0 was "larger than the Hankel matrix allows", alpha 0
        // "needs 1000" of the 1000 there are).
        (vec!["--order", "0"], vec!["order = 0", "at least 1"]),
        (vec!["--alpha", "0"], vec!["alpha = 0", "at least 1"]),
        (vec!["--beta", "0"], vec!["beta = 0", "at least 1"]),
    ];
    for (flags, needles) in cases {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(flags);
        args.extend(["--out", "model.json"]);
        refused(&args, d, &needles, "model.json");
    }
    // design alike, before any search (max_order 0 gave "no candidate setting gave a
    // detector: " with nothing after it).
    let base = ["design", "h.csv", "--inputs", "u1", "--outputs", "y1"];
    for (flags, needles) in [
        (
            vec!["--max-order", "0"],
            vec!["max_order = 0", "at least 1"],
        ),
        (
            vec!["--orders", "0,4"],
            vec!["model orders with 0", "at least 1"],
        ),
        (
            vec!["--observer-orders", "6,0"],
            vec!["observer orders with 0", "at least 1"],
        ),
    ] {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(flags);
        args.extend(["--out", "det.json"]);
        refused(&args, d, &needles, "det.json");
    }
}

#[test]
fn absurd_record_lengths_and_sample_times_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (testbed, seconds, needle) in [
        ("smd", "1e15", "above the limit of 20000000"),
        ("truss", "1e300", "above the limit of 20000000"),
        ("truss", "inf", "not a positive number"),
        ("smd", "-3", "not a positive number"),
    ] {
        refused(
            &[
                "simulate",
                testbed,
                &format!("--seconds={seconds}"),
                "--out",
                "x.csv",
            ],
            d,
            &["--seconds", needle],
            "x.csv",
        );
    }
    smd_files(d);
    fdi_ok(&["synthesize", "m.json", "--out", "det.json"], d);
    for dt in ["1e-300", "0.2", "1e300"] {
        refused(
            &["monitor", "det.json", "h.csv", "--out", "r.csv", "--dt", dt],
            d,
            &["differs from the detector's 0.1 s"],
            "r.csv",
        );
    }
}

/// Finite values so large that the sums of squares (identify) or the residual (monitor)
/// overflow: refused with the channel or sample named, never a NaN or an `inf` written.
#[test]
fn values_too_large_for_double_precision_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    smd_files(d);
    fdi_ok(&["synthesize", "m.json", "--out", "det.json"], d);
    // Column 5 is y1: scaled by 1e300 (the sums of squares overflow).
    common::rewrite_rows(d, "h.csv", "big.csv", |_, f| {
        let v: f64 = f[4].parse().unwrap();
        f[4] = format!("{:e}", v * 1e300);
    });
    // y1 at the edge of double precision: the residual's partial sums overflow (its first
    // two coefficients are 0.98 and 0.47, of one sign).
    common::rewrite_rows(d, "h.csv", "edge.csv", |_, f| {
        f[4] = "1.7e308".into();
    });
    refused(
        &[
            "identify",
            "big.csv",
            "--inputs",
            "u1",
            "--outputs",
            "y1",
            "--out",
            "model.json",
        ],
        d,
        &["channel 1", "overflow double precision", "rescale"],
        "model.json",
    );
    for extra in [&[][..], &["--plot", "r.png"][..]] {
        let mut args = vec!["monitor", "det.json", "edge.csv", "--out", "r.csv"];
        args.extend_from_slice(extra);
        refused(&args, d, &["edge.csv", "overflowed", "rescale"], "r.csv");
    }
    refused(
        &["simulate", "smd", "--noise", "1e300", "--out", "x.csv"],
        d,
        &["--noise", "from 0 to 1000"],
        "x.csv",
    );
}

/// An empty sensor field: the row-by-row batch path takes it as a dropout and writes the
/// paused detectors' fields empty; the whole-record path (a plot) refuses it with the row,
/// the column and which paths take dropouts.
#[test]
fn a_sensor_dropout_is_taken_row_by_row_and_explained_elsewhere() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    smd_files(d);
    fdi_ok(&["synthesize", "m.json", "--out", "det.json"], d);
    // Column 5 is y1: empty on data rows 200-209.
    common::rewrite_rows(d, "h.csv", "gap.csv", |k, f| {
        if (200..210).contains(&k) {
            f[4].clear();
        }
    });
    fdi_ok(&["monitor", "det.json", "gap.csv", "--out", "r.csv"], d);
    let text = std::fs::read_to_string(d.join("r.csv")).unwrap();
    assert!(!text.contains("NaN"));
    assert!(text.lines().any(|l| l.ends_with(",,")), "no paused row");
    refused(
        &[
            "monitor", "det.json", "gap.csv", "--out", "r2.csv", "--plot", "p.svg",
        ],
        d,
        &[
            "gap.csv",
            "column \"y1\"",
            "sensor dropout",
            "without --plot",
        ],
        "r2.csv",
    );
}
