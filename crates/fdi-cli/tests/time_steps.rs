//! One time-step rule for every way `fdi monitor` reads a record: the bounded batch pass,
//! the in-memory pass behind `--plot` and `--truth`, and `--stream`. A record with 0.08%
//! jitter is accepted by all three with the same residuals; one step 0.15% off is refused by
//! all three at its line.

use crate::common;
use crate::common::{assert_fails, fdi, fdi_ok};
use std::path::Path;

/// `run.csv` with its time column replaced by `time(k)`.
fn retimed(d: &Path, name: &str, time: impl Fn(usize) -> f64) {
    common::rewrite_rows(d, "run.csv", name, |k, f| f[0] = format!("{:.9}", time(k)));
}

fn residual_rows(text: &str) -> Vec<String> {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .map(str::to_owned)
        .collect()
}

#[test]
fn batch_plot_and_stream_apply_the_same_time_step_rule() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::simulate_smd(d, &["--faulty"]);
    fdi_ok(&["synthesize", "m.json", "--out", "det.json"], d);
    // dt = 0.1 s: every other sample 0.08 ms late.
    retimed(d, "jitter.csv", |k| {
        k as f64 * 0.1 + if k % 2 == 1 { 0.00008 } else { 0.0 }
    });
    fdi_ok(&["monitor", "det.json", "jitter.csv", "--out", "a.csv"], d);
    fdi_ok(
        &[
            "monitor",
            "det.json",
            "jitter.csv",
            "--out",
            "b.csv",
            "--plot",
            "b.png",
        ],
        d,
    );
    let stream = fdi_ok(&["monitor", "det.json", "jitter.csv", "--stream"], d);
    let a = std::fs::read_to_string(d.join("a.csv")).unwrap();
    let b = std::fs::read_to_string(d.join("b.csv")).unwrap();
    let s = String::from_utf8(stream.stdout).unwrap();
    assert_eq!(residual_rows(&a), residual_rows(&b));
    assert_eq!(residual_rows(&a), residual_rows(&s));
    assert!(residual_rows(&a).len() > 400);

    // From sample 300 on, everything 0.15 ms late: one step of 0.10015 s (line 302).
    retimed(d, "step.csv", |k| {
        k as f64 * 0.1 + if k >= 300 { 0.00015 } else { 0.0 }
    });
    for extra in [&[][..], &["--plot", "p.png"][..]] {
        let mut args = vec!["monitor", "det.json", "step.csv", "--out", "r.csv"];
        args.extend_from_slice(extra);
        let o = fdi(&args, d);
        assert_fails(
            &o,
            &["step.csv", "line 302", "time step", "0.1 s"],
            &d.join("r.csv"),
        );
        assert!(!d.join("p.png").exists());
    }
    let o = fdi(&["monitor", "det.json", "step.csv", "--stream"], d);
    assert_eq!(o.status.code(), Some(2));
    let err = common::stderr(&o);
    assert!(
        err.contains("step.csv") && err.contains("line 302") && err.contains("time step"),
        "{err}"
    );
    // Everything up to the bad row was written.
    let written = residual_rows(&String::from_utf8(o.stdout).unwrap());
    assert_eq!(
        written.len(),
        1 + 300 - 4,
        "header and the residuals of samples 4..=299"
    );
}
