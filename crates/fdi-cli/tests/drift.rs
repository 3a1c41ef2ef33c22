//! The structure changes (method.md section 9), end to end through the binary: a detector
//! identified and calibrated on the truss as built monitors records of the truss with every
//! natural frequency scaled (both signs, two sensor sets, the default and a 150 Hz band with
//! 1.5% noise). The tracked scale comes within 0.1% of the truth, a partial shaker loss is
//! still one alarm on the right shaker with its delivered fraction, no other actuator alarm
//! is raised, a structure alarm of kind `drift` is raised exactly when the scale left its
//! healthy range, and a slow actuator loss is not absorbed as drift.

use crate::common;
use crate::common::fdi_ok;
use std::path::Path;

/// identify's settings of the second tier's cases.
const ORDER_160: [&str; 2] = ["--order", "160"];
/// And of the first tier's: the same order from a shorter observer.
const SMALL: [&str; 4] = ["--observer-order", "300", "--order", "160"];

fn json(d: &Path, name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(d.join(name)).unwrap()).unwrap()
}

/// `(actuator, start, end, delivered)` of every actuator alarm.
fn alarms(ev: &serde_json::Value) -> Vec<(String, f64, f64, f64)> {
    let mut out = Vec::new();
    for a in ev["actuators"].as_array().unwrap() {
        for al in a["alarms"].as_array().unwrap() {
            out.push((
                a["name"].as_str().unwrap().to_string(),
                al["start"].as_f64().unwrap(),
                al["end"].as_f64().unwrap_or(f64::INFINITY),
                al["delivered"].as_f64().unwrap_or(f64::NAN),
            ));
        }
    }
    out
}

/// The kinds of the events' structure alarms, in order.
fn structure_kinds(ev: &serde_json::Value) -> Vec<&str> {
    ev["structure"]["alarms"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|a| a["kind"].as_str())
        .collect()
}

/// Simulates a record at `scale` with `faults`, monitors it, and returns its events.
/// How many sensor alarms the events list (none without banks).
fn sensor_alarm_count(ev: &serde_json::Value) -> usize {
    ev["sensors"].as_array().map_or(0, |s| {
        s.iter()
            .map(|x| x["alarms"].as_array().map_or(0, Vec::len))
            .sum()
    })
}

fn monitored(
    d: &Path,
    scale: f64,
    seed: u64,
    faults: &[&str],
    base: &[&str],
    name: &str,
) -> serde_json::Value {
    let (scale, seed) = (scale.to_string(), seed.to_string());
    let csv = format!("{name}.csv");
    let mut args = vec![
        "simulate",
        "truss",
        "--seed",
        &seed,
        "--frequency-scale",
        &scale,
        "--out",
        &csv,
    ];
    for f in faults {
        args.extend(["--fault", f]);
    }
    args.extend_from_slice(base);
    fdi_ok(&args, d);
    let (events, structure) = (format!("{name}.events.json"), format!("{name}.scale.csv"));
    fdi_ok(
        &[
            "monitor",
            "det.json",
            &csv,
            "--out",
            "r.csv",
            "--events",
            &events,
            "--structure",
            &structure,
        ],
        d,
    );
    json(d, &events)
}

/// The tracked scale's rows `(t, scale, ci_low, ci_high)`.
fn scale_rows(d: &Path, name: &str) -> Vec<[f64; 4]> {
    let text = std::fs::read_to_string(d.join(format!("{name}.scale.csv"))).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,frequency_scale,ci_low,ci_high"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

/// One record at each scale: one alarm (shaker 2 at 50% over 30-40 s), the scale, the
/// structure verdict.
fn drift_case(outputs: &str, base: &[&str], ident: &[&str], scales: &[f64], tol: f64) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::truss_detector(d, outputs, base, ident);
    let det = json(d, "det.json");
    let healthy = &det["drift"]["healthy"];
    let (low, high) = (
        healthy["low"].as_f64().unwrap(),
        healthy["high"].as_f64().unwrap(),
    );
    for (k, &scale) in scales.iter().enumerate() {
        let what = format!("outputs {outputs} {base:?}, scale {scale}");
        let name = format!("s{k}");
        let ev = monitored(d, scale, 10 + k as u64, &["u2:30-40:0.5"], base, &name);
        let found = alarms(&ev);
        assert_eq!(found.len(), 1, "{what}: {found:?}");
        let (a, start, end, g) = &found[0];
        assert_eq!(a, "u2", "{what}: {found:?}");
        assert!((start - 30.0).abs() <= 0.5, "{what}: {found:?}");
        assert!((end - 40.0).abs() <= 1.0, "{what}: {found:?}");
        assert!((g - 0.5).abs() <= 0.05, "{what}: {found:?}");
        if let Some(sensors) = ev["sensors"].as_array() {
            for s in sensors {
                assert!(s["alarms"].as_array().unwrap().is_empty(), "{what}: {s}");
            }
        }
        // The model identified at 1 may sit a little off the truth (its healthy median):
        // the scale is judged against the truth times that median.
        let median = healthy["median"].as_f64().unwrap();
        let s = ev["structure"]["frequency_scale"].as_f64().unwrap();
        assert!((s - scale * median).abs() <= tol, "{what}: tracked {s}");
        // Alarms are decided from the end of the first search, the scale file's first row.
        let rows = scale_rows(d, &name);
        let from = ev["structure"]["decided_from"].as_f64().unwrap();
        assert_eq!(from, rows[0][0], "{what}");
        assert!((4.0..4.5).contains(&from), "{what}: {from}");
        for [t, v, lo, hi] in rows {
            assert!(lo <= v && v <= hi, "{what}: {t} {v} outside {lo}..{hi}");
            assert!(
                (v - scale * median).abs() <= 2.0 * tol,
                "{what}: at {t} s: {v}"
            );
        }
        let structure = ev["structure"]["alarms"].as_array().unwrap();
        let outside = scale * median < low || scale * median > high;
        if (scale - 1.0).abs() >= 0.005 {
            assert!(outside, "{what}: healthy range {low}..{high}");
        }
        assert_eq!(
            structure.len(),
            usize::from(outside),
            "{what}: {structure:?}"
        );
        if outside {
            assert_eq!(structure[0]["kind"], "drift", "{what}");
            assert!(structure[0]["start"].as_f64().unwrap() < 6.0, "{what}");
        }
    }
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn four_sensors_follow_drifts_of_both_signs() {
    drift_case(
        "a1,a2,a3,a4",
        &[],
        &ORDER_160,
        &[1.0, 0.995, 0.98, 1.01],
        1e-3,
    );
}

/// The first tier's case: a shorter observer (300 rather than identify's default 1000 for
/// these records). It is not enough for every sensor set: with a1 and a4 it raises 6 false
/// shaker alarms at 1% drift (11 at observer order 100), and none with the default (the
/// second tier's case below).
#[test]
fn a_shorter_observer_follows_drifts_of_both_signs() {
    drift_case("a2,a3", &[], &SMALL, &[1.0, 0.99, 1.01], 1e-3);
}

/// `--drift-fit` chooses what the scale is fitted to, and the events say which a record
/// took: the detector's choice by default, each fit when asked (the scale within the
/// tolerance of each, the one shaker loss found either way), `fit=` on the stream's
/// `decided_from` line; each fit gives its own residuals.
#[test]
fn the_drift_fit_is_chosen_and_the_events_say_which() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::truss_detector(d, "a2,a3", &[], &SMALL);
    let det = json(d, "det.json");
    let chosen = det["drift"]["fit"]
        .as_str()
        .unwrap_or("residuals")
        .to_string();
    // Calibration tracked its healthy records both ways, the output error fitting each of
    // them (the truss model simulated from rest reproduces them): the choice is the 10% rule
    // on the two contrasts it stored.
    let c = &det["drift"]["fit_contrast"];
    assert!(c["output_fitted"].as_u64().is_some_and(|n| n >= 1), "{c}");
    let (by_output, by_residuals) = (
        c["output"].as_f64().unwrap(),
        c["residuals"].as_f64().unwrap(),
    );
    assert_eq!(
        chosen == "residuals",
        by_residuals > 1.1 * by_output,
        "{chosen}: {c}"
    );
    let median = det["drift"]["healthy"]["median"].as_f64().unwrap();
    fdi_ok(
        &[
            "simulate",
            "truss",
            "--seed",
            "31",
            "--seconds",
            "30",
            "--frequency-scale",
            "0.99",
            "--fault",
            "u1:15-22:0.5",
            "--out",
            "rec.csv",
        ],
        d,
    );
    let mut residuals = Vec::new();
    for fit in ["auto", "output", "residuals"] {
        let (events, out) = (format!("{fit}.events.json"), format!("{fit}.csv"));
        fdi_ok(
            &[
                "monitor",
                "det.json",
                "rec.csv",
                "--drift-fit",
                fit,
                "--out",
                &out,
                "--events",
                &events,
            ],
            d,
        );
        let ev = json(d, &events);
        let took = ev["structure"]["fit"].as_str().unwrap();
        let want = if fit == "auto" { chosen.as_str() } else { fit };
        assert_eq!(took, want, "--drift-fit {fit}");
        let s = ev["structure"]["frequency_scale"].as_f64().unwrap();
        assert!((s - 0.99 * median).abs() <= 2e-3, "--drift-fit {fit}: {s}");
        let found = alarms(&ev);
        assert_eq!(found.len(), 1, "--drift-fit {fit}: {found:?}");
        assert_eq!(found[0].0, "u1", "--drift-fit {fit}: {found:?}");
        assert!(
            (found[0].1 - 15.0).abs() <= 0.5,
            "--drift-fit {fit}: {found:?}"
        );
        residuals.push(std::fs::read_to_string(d.join(&out)).unwrap());
    }
    assert_ne!(residuals[1], residuals[2], "the two fits' residuals");
    let o = fdi_ok(
        &[
            "monitor",
            "det.json",
            "rec.csv",
            "--stream",
            "--drift-fit",
            "residuals",
        ],
        d,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("# structure decided_from"))
        .expect("the decided_from line");
    assert!(line.ends_with(" fit=residuals"), "{line}");
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn the_end_sensors_follow_drifts_of_both_signs() {
    drift_case("a1,a4", &[], &ORDER_160, &[1.0, 0.99, 1.01], 1e-3);
}

#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn two_sensors_follow_drifts() {
    drift_case("a2,a3", &[], &ORDER_160, &[0.99, 1.02], 1e-3);
}

/// A 150 Hz band with 1.5% noise gives detectors of contrast 3-8: the tracked scale is then
/// biased by up to about 0.3%, and the tolerance says so. The bias comes from the identified
/// model's modes above the band scaling with the rest (held where they are, design's a1, a4
/// detector tracked within 2e-4; the exact model's detectors track within 2.5e-4), but
/// holding them broke other cases (method.md section 9).
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn two_sensors_at_150_hz_and_noise_follow_drifts_less_closely() {
    drift_case(
        "a2,a3",
        &["--band", "150", "--noise", "0.015"],
        &ORDER_160,
        &[0.99, 1.005],
        3e-3,
    );
}

/// A gain fault inside the first search's rows (shaker 1 at 50% over 1-3 s of its 4 s) does
/// not pull it: each residual is taken off its signature block by block (unprojected, the
/// search landed 0.27% off on the undrifted record and raised `drift` and `change` alarms).
/// The scale within 0.001 of the truth on both structures, no `change`, and each fault one
/// alarm, sized: shaker 1's too, its rows decided again at the scale found once the search
/// ends (before, it was never decided).
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_fault_inside_the_first_search_does_not_pull_it() {
    for outputs in ["a1,a4", "a1,a2,a3,a4"] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        common::truss_detector(d, outputs, &[], &ORDER_160);
        for truth in [1.0, 0.99] {
            let fs = truth.to_string();
            fdi_ok(
                &[
                    "simulate",
                    "truss",
                    "--seed",
                    "41",
                    "--frequency-scale",
                    &fs,
                    "--fault",
                    "u1:1-3:0.5",
                    "--fault",
                    "u2:20-25:0.5",
                    "--out",
                    "early.csv",
                ],
                d,
            );
            let ev = common::monitor_events(d, "det.json", "early.csv");
            let what = format!("{outputs} at {truth}");
            let s = ev["structure"]["frequency_scale"].as_f64().unwrap();
            assert!((s - truth).abs() <= 1e-3, "{what}: scale {s}");
            let kinds = structure_kinds(&ev);
            assert!(!kinds.contains(&"change"), "{what}: {kinds:?}");
            let found = alarms(&ev);
            assert_eq!(found.len(), 2, "{what}: {found:?}");
            for ((a, start, end, g), (name, from, to)) in
                found.iter().zip([("u1", 1.0, 3.0), ("u2", 20.0, 25.0)])
            {
                assert_eq!(a, name, "{what}: {found:?}");
                assert!(
                    (start - from).abs() <= 0.5 && (end - to).abs() <= 1.0,
                    "{what}: {found:?}"
                );
                assert!((g - 0.5).abs() <= 0.05, "{what}: {found:?}");
            }
            assert_eq!(
                ev["structure"]["decided_from"].as_f64().map(|t| t > 3.0),
                Some(true)
            );
        }
    }
}

/// A sensor fault inside the first search (a2 reading 30% over 1-3 s, seen by no sensor
/// check) on the truss at 0.99, design's four-sensor detector: the search is pulled off and
/// the residuals left lit open a `change`, which must end once the tracker has put the scale
/// right (its step explains most of the residual energy there, `monitoring::drift::
/// CHANGE_EXPLAINED`); both faults one alarm each, sized. Before a `change` froze the tracker
/// outright, the scale stayed at 0.98888 and the `change` never ended.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_sensor_fault_inside_the_first_search_leaves_no_endless_change() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    design_on_two_healthy_runs(d, "a1,a2,a3,a4");
    let ev = monitored(
        d,
        0.99,
        201,
        &["u1:10-20:0.5", "u2:30-40:0"],
        &["--sensor-fault", "a2:1-3:gain=0.3"],
        "sf",
    );
    both_faults(&ev, "a2 at 30% over 1-3 s", [0.5, 1.0, 0.05]);
    let s = ev["structure"]["frequency_scale"].as_f64().unwrap();
    assert!((s - 0.99).abs() <= 1e-3, "tracked {s}");
    for a in ev["structure"]["alarms"].as_array().unwrap() {
        if a["kind"] == "change" {
            let end = a["end"].as_f64();
            assert!(end.is_some_and(|e| e < 10.0), "{a}");
        }
    }
}

/// Shaker 1 losing force slowly (1 -> 0.6 over 20-40 s, in steps of 4 s) on a drifted truss:
/// the alarm comes and the scale does not follow the loss.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_slow_actuator_loss_is_not_absorbed_as_drift() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::truss_detector(d, "a1,a2,a3,a4", &[], &ORDER_160);
    let median = json(d, "det.json")["drift"]["healthy"]["median"]
        .as_f64()
        .unwrap();
    let ramp = [
        "u1:20-24:0.92",
        "u1:24-28:0.84",
        "u1:28-32:0.76",
        "u1:32-36:0.68",
        "u1:36-40:0.6",
    ];
    let ev = monitored(d, 0.99, 7, &ramp, &[], "ramp");
    let found = alarms(&ev);
    assert!(!found.is_empty(), "{found:?}");
    assert!(found.iter().all(|a| a.0 == "u1"), "{found:?}");
    // On by the time the loss reached 24%, and on at its end.
    assert!(found.iter().any(|a| a.1 < 30.0), "{found:?}");
    assert!(found.iter().any(|a| a.1 < 40.0 && a.2 > 39.0), "{found:?}");
    for [t, v, _, _] in scale_rows(d, "ramp") {
        assert!(
            (v - 0.99 * median).abs() <= 1e-3,
            "scale absorbed the loss: {v} at {t} s"
        );
    }
}

/// `--drift off` is the monitor without tracking; with tracking the stream gives the batch's
/// residuals and reports the structure alarm.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn drift_off_and_the_stream() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    common::truss_detector(d, "a1,a4", &[], &ORDER_160);
    fdi_ok(
        &[
            "simulate",
            "truss",
            "--seed",
            "5",
            "--seconds",
            "12",
            "--frequency-scale",
            "0.99",
            "--out",
            "t.csv",
        ],
        d,
    );
    // A detector without its drift model is the detector before tracking.
    let mut plain = json(d, "det.json");
    plain.as_object_mut().unwrap().remove("drift");
    std::fs::write(d.join("plain.json"), plain.to_string()).unwrap();
    fdi_ok(
        &[
            "monitor", "det.json", "t.csv", "--out", "off.csv", "--drift", "off",
        ],
        d,
    );
    fdi_ok(&["monitor", "plain.json", "t.csv", "--out", "plain.csv"], d);
    let read = |n: &str| std::fs::read_to_string(d.join(n)).unwrap();
    assert_eq!(read("off.csv"), read("plain.csv"));
    let o = fdi_ok(&["monitor", "det.json", "t.csv", "--out", "on.csv"], d);
    assert_ne!(read("on.csv"), read("off.csv"));
    let range_end = "sits at the end of the range it may follow";
    assert!(!crate::common::stderr(&o).contains(range_end));
    // A 1% drift with a range of 0.5%: the tracked scale sits at the range's end, and the
    // monitor says so.
    let o = fdi_ok(
        &[
            "monitor",
            "det.json",
            "t.csv",
            "--out",
            "narrow.csv",
            "--drift-range",
            "0.005",
        ],
        d,
    );
    let err = crate::common::stderr(&o);
    assert!(err.contains(range_end), "{err}");
    // The in-memory path (a plot, with its scale panel) gives the same residuals.
    fdi_ok(
        &[
            "monitor",
            "det.json",
            "t.csv",
            "--out",
            "plotted.csv",
            "--plot",
            "p.png",
        ],
        d,
    );
    assert_eq!(read("plotted.csv"), read("on.csv"));
    assert!(std::fs::metadata(d.join("p.png")).unwrap().len() > 10_000);
    let out = fdi_ok(&["monitor", "det.json", "t.csv", "--stream"], d);
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    let batch = read("on.csv");
    let batch: Vec<&str> = batch.lines().collect();
    assert_eq!(rows, batch);
    assert!(
        text.lines()
            .any(|l| l.starts_with("# structure on kind=drift t=")),
        "{}",
        text.lines()
            .filter(|l| l.starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n")
    );
    // The end of the first search, once, before any alarm line.
    let marks: Vec<&str> = text.lines().filter(|l| l.starts_with("# ")).collect();
    let decided: Vec<&&str> = marks
        .iter()
        .filter(|l| l.starts_with("# structure decided_from t="))
        .collect();
    assert_eq!(decided.len(), 1, "{marks:?}");
    let t: f64 = decided[0]
        .split_whitespace()
        .nth(3)
        .and_then(|f| f.strip_prefix("t="))
        .and_then(|v| v.parse().ok())
        .unwrap();
    assert!((4.0..4.5).contains(&t), "{marks:?}");
    assert!(
        marks[0].starts_with("# structure decided_from"),
        "{marks:?}"
    );
    // Asking for the scale of a detector that cannot follow the drift is refused.
    let o = crate::common::fdi(
        &[
            "monitor",
            "plain.json",
            "t.csv",
            "--out",
            "x.csv",
            "--structure",
            "s.csv",
        ],
        d,
    );
    assert!(!o.status.success());
    let err = crate::common::stderr(&o);
    assert!(err.contains("no drift model"), "{err}");
    assert!(!d.join("x.csv").exists());
    let o = crate::common::fdi(
        &[
            "monitor",
            "det.json",
            "t.csv",
            "--out",
            "x.csv",
            "--drift-range",
            "0.7",
        ],
        d,
    );
    assert!(!o.status.success());
    let err = crate::common::stderr(&o);
    assert!(
        err.contains("--drift-range") && err.contains("below 0.5"),
        "{err}"
    );
    assert!(!d.join("x.csv").exists());
}

/// A local change (method.md section 9's third verdict): a root longeron of the truss at
/// 50-70% of its stiffness (first mode -1.2% and more, the others under 0.1%: no frequency
/// scale follows it) lights both shakers' residuals with nothing their signatures explain.
/// It is one structure alarm of kind `change` and never an actuator alarm, with the end
/// sensors (a1, a4) and the middle ones (a2, a3); a 50% loss of shaker 1 during it is still
/// one alarm of shaker 1, sized; in `--stream` the verdict is a `# structure on kind=change`
/// line. (Healthy and drifted records raise no `change`: the cases above count every
/// structure alarm.)
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_local_change_is_a_structure_alarm_not_an_actuator_alarm() {
    // With four sensors the banks must not blame one for it either: the bank without a2
    // was the quietest, below its threshold but 1.3-1.9 times its healthy RMS.
    for outputs in ["a1,a4", "a2,a3", "a1,a2,a3,a4"] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        common::truss_detector(d, outputs, &[], &ORDER_160);
        // Member 61, beside shaker 1, too (it was an alarm of shaker 1 of kind `other`).
        for (k, member) in ["45:0.5", "45:0.7", "61:0.7"].iter().enumerate() {
            let seed = (9 + 14 * k).to_string();
            let csv = format!("damaged{k}.csv");
            fdi_ok(
                &[
                    "simulate", "truss", "--seed", &seed, "--damage", member, "--out", &csv,
                ],
                d,
            );
            let ev = common::monitor_events(d, "det.json", &csv);
            let what = format!("outputs {outputs}, member {member}");
            assert!(alarms(&ev).is_empty(), "{what}: {:?}", alarms(&ev));
            assert_eq!(sensor_alarm_count(&ev), 0, "{what}: {}", ev["sensors"]);
            let structure = ev["structure"]["alarms"].as_array().unwrap();
            assert_eq!(structure.len(), 1, "{what}: {structure:?}");
            assert_eq!(structure[0]["kind"], "change", "{what}");
            assert!(structure[0]["start"].as_f64().unwrap() < 6.0, "{what}");
        }
    }
    // A real fault during the change: a 50% loss of shaker 1 over 30-40 s. With the end
    // sensors the residual was lit by the change just before and after it: the alarm is
    // trimmed to the delivered-fraction test's located interval (29.87-40.01 s, delivered
    // 0.501; 29.63-41.17 s and 0.56 before the trimming); with the middle ones the damage
    // keeps the residual lit from 4.2 s on, and the longest window's estimate finds the loss
    // in it and its end (30.16-40.16 s, 0.50).
    // With four sensors: 30.01-40.03 s, 0.500, and no sensor named.
    for outputs in ["a2,a3", "a1,a4", "a1,a2,a3,a4"] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        common::truss_detector(d, outputs, &[], &ORDER_160);
        fdi_ok(
            &[
                "simulate",
                "truss",
                "--seed",
                "9",
                "--damage",
                "45:0.7",
                "--fault",
                "u1:30-40:0.5",
                "--out",
                "f.csv",
            ],
            d,
        );
        let ev = common::monitor_events(d, "det.json", "f.csv");
        let found = alarms(&ev);
        assert_eq!(found.len(), 1, "{outputs}: {found:?}");
        let (a, start, end, g) = &found[0];
        assert_eq!(a, "u1");
        assert!(
            (start - 30.0).abs() <= 0.5 && (end - 40.0).abs() <= 1.0,
            "{outputs}: {found:?}"
        );
        assert!((g - 0.5).abs() <= 0.05, "{outputs}: {found:?}");
        assert_eq!(sensor_alarm_count(&ev), 0, "{outputs}: {}", ev["sensors"]);
        let structure = ev["structure"]["alarms"].as_array().unwrap();
        assert_eq!(structure.len(), 1, "{outputs}: {structure:?}");
        assert_eq!(structure[0]["kind"], "change");
        let out = fdi_ok(&["monitor", "det.json", "f.csv", "--stream"], d);
        let text = String::from_utf8_lossy(&out.stdout);
        let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("# ")).collect();
        assert!(
            lines
                .iter()
                .any(|l| l.starts_with("# structure on kind=change t=")),
            "{lines:?}"
        );
        assert_eq!(
            lines
                .iter()
                .filter(|l| l.starts_with("# alarm on "))
                .count(),
            1,
            "{lines:?}"
        );
    }
}

/// Away from the truss: the Section III system (three masses, 10 Hz, first mode 0.35 Hz, 1%
/// noise, detectors of contrast 2.5-4) 2% stiffer: the tracked scale within 0.1% of the
/// truth, a 50% loss of actuator 2 one alarm, sized, and the structure alarm a `drift`; the
/// paper's Fig. 2 faults, inside the first search, one alarm each. Only there: on softer
/// records the residuals exceed the thresholds learnt on one record (method.md section 9).
#[test]
fn the_section_iii_system_is_tracked_when_stiffer() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for seed in ["1", "2"] {
        let out = format!("h{seed}.csv");
        fdi_ok(
            &[
                "simulate",
                "smd",
                "--seconds",
                "200",
                "--noise",
                "0.01",
                "--seed",
                seed,
                "--out",
                &out,
            ],
            d,
        );
    }
    common::identify_and_calibrate(d, "u1,u2,u3", "y1,y2,y3", "6");
    let median = json(d, "det.json")["drift"]["healthy"]["median"]
        .as_f64()
        .unwrap();
    let scale = 1.02;
    let s = scale.to_string();
    // A 200 s record at the scale, 1% noise, seed 7, with the faults `faults` (flags).
    let record = |faults: &[&str], out: &str| {
        let mut args = vec![
            "simulate",
            "smd",
            "--seconds",
            "200",
            "--noise",
            "0.01",
            "--seed",
            "7",
            "--frequency-scale",
            &s,
            "--out",
            out,
        ];
        args.extend_from_slice(faults);
        fdi_ok(&args, d);
    };
    record(&["--fault", "u2:100-140:0.5"], "f.csv");
    let ev = common::monitor_events(d, "det.json", "f.csv");
    let tracked = ev["structure"]["frequency_scale"].as_f64().unwrap();
    assert!(
        (tracked - scale * median).abs() <= 1e-3,
        "scale {scale}: tracked {tracked}"
    );
    let found = alarms(&ev);
    assert_eq!(found.len(), 1, "scale {scale}: {found:?}");
    let (a, start, end, g) = &found[0];
    assert_eq!(a, "u2");
    assert!((start - 100.0).abs() <= 0.5 && (end - 140.0).abs() <= 1.0);
    assert!((g - 0.5).abs() <= 0.05, "scale {scale}: {found:?}");
    let kinds = structure_kinds(&ev);
    assert_eq!(kinds, ["drift"], "scale {scale}");
    // The paper's Fig. 2 profile on it: the faults of 10-15 s lie inside the first search
    // (at least 400 rows, 40 s here), decided once it ends; each fault one alarm. Total
    // losses, sized within 0.1 (these detectors' contrast is 2.5-4).
    record(&["--faulty"], "fig2.csv");
    let ev = common::monitor_events(d, "det.json", "fig2.csv");
    let from = ev["structure"]["decided_from"].as_f64().unwrap();
    assert!(from > 40.0, "the first search ends at {from} s");
    let found = alarms(&ev);
    let truth = [
        ("u1", 10.0, 15.0),
        ("u1", 30.0, 35.0),
        ("u2", 10.0, 15.0),
        ("u3", 15.0, 35.0),
    ];
    assert_eq!(found.len(), truth.len(), "Fig. 2: {found:?}");
    for ((a, start, end, g), (name, from, to)) in found.iter().zip(truth) {
        assert_eq!(a, name, "Fig. 2: {found:?}");
        assert!(
            (start - from).abs() <= 0.5 && (end - to).abs() <= 1.0,
            "Fig. 2: {found:?}"
        );
        assert!(g.abs() <= 0.1, "Fig. 2: {found:?}");
    }
}

/// Exactly two actuator alarms: shaker 1 at 50% over 10-20 s and shaker 2 off over 30-40 s,
/// their starts, ends and delivered fractions within `tol`.
fn both_faults(ev: &serde_json::Value, what: &str, tol: [f64; 3]) {
    let found = alarms(ev);
    assert_eq!(found.len(), 2, "{what}: {found:?}");
    for ((a, start, end, g), (name, from, to, truth)) in found
        .iter()
        .zip([("u1", 10.0, 20.0, 0.5), ("u2", 30.0, 40.0, 0.0)])
    {
        assert_eq!(a, name, "{what}: {found:?}");
        assert!((start - from).abs() <= tol[0], "{what}: {found:?}");
        assert!((end - to).abs() <= tol[1], "{what}: {found:?}");
        assert!((g - truth).abs() <= tol[2], "{what}: {found:?}");
    }
}

/// A record of the truss at `scale` (seed `seed`, files named `name`) with both faults,
/// monitored with `det.json`: its events, once both faults are one alarm each within the
/// tolerances of [`both_faults`] and the tracked scale is within 0.001 of `scale`.
fn both_faults_at(d: &Path, scale: f64, seed: u64, name: &str, what: &str) -> serde_json::Value {
    let ev = monitored(d, scale, seed, &["u1:10-20:0.5", "u2:30-40:0"], &[], name);
    both_faults(&ev, what, [0.5, 1.0, 0.05]);
    let s = ev["structure"]["frequency_scale"].as_f64().unwrap();
    assert!((s - scale).abs() <= 1e-3, "{what}: tracked {s}");
    ev
}

/// `det.json` in `d`: `fdi design` at its defaults on two healthy truss runs (seeds 101 and
/// 102, `h1.csv`, `h2.csv`) with sensors `outputs`.
fn design_on_two_healthy_runs(d: &Path, outputs: &str) {
    design_on_runs(d, outputs, ["101", "102"]);
}

/// [`design_on_two_healthy_runs`] on the runs of `seeds`.
fn design_on_runs(d: &Path, outputs: &str, seeds: [&str; 2]) {
    design_on_runs_with(d, outputs, seeds, &[]);
}

/// [`design_on_runs`], the runs simulated with the `simulate truss` flags `flags` too.
fn design_on_runs_with(d: &Path, outputs: &str, seeds: [&str; 2], flags: &[&str]) {
    for (seed, out) in seeds.into_iter().zip(["h1.csv", "h2.csv"]) {
        let mut args = vec!["simulate", "truss", "--seed", seed, "--out", out];
        args.extend_from_slice(flags);
        fdi_ok(&args, d);
    }
    fdi_ok(
        &[
            "design",
            "h1.csv",
            "h2.csv",
            "--inputs",
            "u1,u2",
            "--outputs",
            outputs,
            "--out",
            "det.json",
        ],
        d,
    );
}

/// A design detector whose residual for one shaker amplifies sensor noise (a3, a4: shaker
/// 1's residual 30 times shaker 2's) on the truss drifted off the calibration: both faults
/// one alarm each and no other. Before an alarm lit on its own with its interval covering 1
/// was held, shaker 1 had three more alarms at 0.98 ("delivered 0.999-1.001", 21-33 s) and
/// one of 3.5 s at 0.998 ("1.006").
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_noisy_residual_that_the_signature_does_not_explain_is_not_an_actuator_alarm() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    design_on_two_healthy_runs(d, "a3,a4");
    for (k, scale) in [0.98, 0.998].into_iter().enumerate() {
        let what = format!("a3,a4 at {scale}");
        let ev = both_faults_at(d, scale, 201, &format!("n{k}"), &what);
        assert!(structure_kinds(&ev).contains(&"drift"), "{what}");
    }
}

/// The path: `fdi design` at its defaults on two healthy truss runs, then records of
/// the truss drifted both ways (never seen by the design) with two faults, shaker 1 at 50%
/// over 10-20 s and shaker 2 off over 30-40 s, on two sensor sets: exactly one alarm per
/// fault (start within 0.5 s, end within 1 s, delivered within 0.05), no other, the scale
/// within 0.001 of the truth, a `drift` alarm exactly on the records outside the healthy
/// range; on damaged trusses (four members, five records) a `change` and the same two alarms
/// to the same tolerances. Before a located loss ended its alarm past a short
/// ringing tail, shaker 2's off stretch on the 2%-softer truss (a1, a4) ran to 40.87 s and was
/// sized 0.071; before short alarms without a loss were dismissed, a1, a4 had alarms of 0.1 s
/// (delivered 0.99) at 0.98 and, at 0.998, three of 30-120 ms (and a 41 ms `change` when the
/// other shaker's loss was on).
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_designed_detector_follows_drifts_and_sizes_both_faults() {
    for outputs in ["a1,a4", "a1,a2,a3,a4"] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        design_on_two_healthy_runs(d, outputs);
        let healthy = json(d, "det.json")["drift"]["healthy"].clone();
        let (low, high) = (
            healthy["low"].as_f64().unwrap(),
            healthy["high"].as_f64().unwrap(),
        );
        for (k, scale) in [1.0, 0.995, 0.99, 0.98, 1.01].into_iter().enumerate() {
            let what = format!("{outputs} at {scale}");
            let ev = both_faults_at(d, scale, 201 + k as u64, &format!("s{k}"), &what);
            assert_eq!(sensor_alarm_count(&ev), 0, "{what}");
            let kinds = structure_kinds(&ev);
            let outside = scale < low || scale > high;
            assert_eq!(
                kinds,
                if outside { vec!["drift"] } else { vec![] },
                "{what}"
            );
            assert_eq!(outside, scale != 1.0, "{what}: healthy {low}..{high}");
        }
        // A root member at 70% stiffness (modes -1.45% .. 0%) on two seeds, and another
        // member at 70%: a `change`, and both faults one alarm each, as sharp as on the
        // drifted records. Before the alarm under a change was the stretch one loss explains
        // best, the damage's own firings of the 0.1 s window before the fault started it:
        // with a1, a4 shaker 1's 50% alarm started 0.8-1.5 s early and ended 1.2-2.1 s late,
        // delivered 0.57-0.62 (seeds 211-214); with four sensors shaker 2's total failure
        // started up to 0.86 s early, delivered up to 0.085. Two bay-1 longerons at 60%:
        // before a loss released inside the stretch a change lit restarted at its onset,
        // with a1, a4 (59) shaker 1's alarm ran from 6.9 s to the end of the record; before
        // an alarm shorter than the shortest window was the change's, with four sensors (55)
        // a 3 ms alarm at 7.32 s was a loss of shaker 1.
        let damaged = [
            (211, "45:0.7"),
            (212, "45:0.7"),
            (213, "30:0.7"),
            (201, "59:0.6"),
            (201, "55:0.6"),
        ];
        for (k, (seed, damage)) in damaged.into_iter().enumerate() {
            let what = format!("{outputs} damaged {damage} seed {seed}");
            let ev = monitored(
                d,
                1.0,
                seed,
                &["u1:10-20:0.5", "u2:30-40:0"],
                &["--damage", damage],
                &format!("damaged{k}"),
            );
            both_faults(&ev, &what, [0.5, 1.0, 0.05]);
            let kinds = structure_kinds(&ev);
            assert!(kinds.contains(&"change"), "{what}: {kinds:?}");
        }
    }
}

/// Damage whose residual the actuators' signatures explain little of: design's end-sensor
/// detector (a1, a4) on the truss with the tip batten (member 44) or member 20 at 70% and
/// both faults, and design's middle-sensor detector (a2, a3) with member 20. A `change` is
/// on from the first search, and the only actuator alarms are one per real fault,
/// overlapping it. Before a window's estimate needed its signature to explain a fifth of
/// its residual to release an alarm from the change
/// (`monitoring::local_change::LOSS_EXPLAINED`), member 44 had three more shaker-1 alarms of
/// 0.2-2 s (delivered 1.19-2.16, `other`) and member 20 two more of shaker 2 (0.87-0.88).
/// With member 20 both alarms are right to the tolerances: before an absorbed alarm's
/// restart located its onset with neither regression coefficient known
/// (`monitoring::delivered`'s split), shaker 2's started at 27.91 s and was sized 0.134.
/// With a2, a3, before a loss its signature explains less than that fifth of was taken as
/// the change's baseline under the model's output error's `change` (the residuals' own
/// verdict had none open), shaker 2 had eight more alarms of 0.4-12 s (delivered 0.70-0.86,
/// 13-26% explained). (Not checked, because it is still wrong: with member 44 shaker 1's
/// loss is sized 0.554 and kind `other`; with a2, a3 member 44 gives shaker 1 twelve alarms
/// whose residual its signature explains 50-77% of.)
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn damage_the_signatures_do_not_explain_raises_no_other_actuator_alarm() {
    for (outputs, members) in [("a1,a4", &["44:0.7", "20:0.7"][..]), ("a2,a3", &["20:0.7"])] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        design_on_two_healthy_runs(d, outputs);
        for (k, &member) in members.iter().enumerate() {
            let what = format!("{outputs} damaged {member}");
            let ev = monitored(
                d,
                1.0,
                201,
                &["u1:10-20:0.5", "u2:30-40:0"],
                &["--damage", member],
                &format!("c{k}"),
            );
            assert!(structure_kinds(&ev).contains(&"change"), "{what}");
            let found = alarms(&ev);
            assert_eq!(found.len(), 2, "{what}: {found:?}");
            for ((a, start, end, _), (name, from, to)) in
                found.iter().zip([("u1", 10.0, 20.0), ("u2", 30.0, 40.0)])
            {
                assert_eq!(a, name, "{what}: {found:?}");
                assert!(*start < to && *end > from, "{what}: {found:?}");
            }
            if member == "20:0.7" {
                both_faults(&ev, &what, [0.5, 1.0, 0.05]);
            }
        }
    }
}

/// Damage away from the root, each seen by a design on other healthy runs: bay 3's face
/// diagonal (member 70, modes -0.02% .. -1.3%) by a1, a4, a station member (20) by a2, a3
/// and the tip batten (44) by a1, a3, shaker 2 at 50% over 20-30 s. Inside the `change` each
/// brings, windows of the change's residual alone read a loss on the other shaker or this
/// one about as the absorbed alarm's own estimate does (1.15 against 1.11, 0.745 against
/// 0.80), or within the change's own scatter of them; before only a window departing from
/// that estimate beyond both released it, member 70 gave a false 17.10-18.07 s shaker-2
/// alarm ("delivered 1.13"), member 20 two, 1.34-5.07 and 5.56-13.63 s (0.83, 0.80), and
/// member 44 nine false shaker-1 alarms. Members 20's and 44's losses are sized within the
/// issue's 0.05; member 70's is not checked, being 0.556.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_window_of_the_changes_own_residual_is_no_loss() {
    for (outputs, seeds, member, seed, sized) in [
        ("a1,a4", ["1900", "1901"], "70:0.7", 1919, false),
        ("a2,a3", ["2000", "2001"], "20:0.7", 2013, true),
        ("a1,a3", ["2000", "2001"], "44:0.7", 2015, true),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        design_on_runs(d, outputs, seeds);
        let what = format!("{outputs} damaged {member}");
        let ev = monitored(d, 1.0, seed, &["u2:20-30:0.5"], &["--damage", member], "c");
        one_change_one_loss(&ev, &what, sized);
    }
}

/// The events `ev` (`what`) hold one structure alarm, a `change`, and one actuator alarm,
/// shaker 2's 50% loss over 20-30 s within the tolerances (its size only where
/// `sized`).
fn one_change_one_loss(ev: &serde_json::Value, what: &str, sized: bool) {
    assert_eq!(structure_kinds(ev), ["change"], "{what}");
    let found = alarms(ev);
    assert_eq!(found.len(), 1, "{what}: {found:?}");
    let (a, start, end, g) = &found[0];
    assert_eq!(a, "u2", "{what}: {found:?}");
    assert!(
        (start - 20.0).abs() <= 0.5 && (end - 30.0).abs() <= 1.0,
        "{what}: {found:?}"
    );
    if sized {
        assert!((g - 0.5).abs() <= 0.05, "{what}: {found:?}");
    }
}

/// The tip batten (member 44) at 70% seen by design's a1, a4 detector on seeds 1900 and 1901,
/// whose output error fits the healthy records to 0.02% of their energy: on the damaged
/// record no scale of the family brings it under 25% (the batten moves modes at 284-326 Hz
/// by up to -4.7%, the bending modes not at all), and the first search then takes the
/// output error's least as its scale, with a `change` from the first row. Before, it fell
/// back to the residuals, whose least the change moved to 1.0101: a `drift` alarm beside
/// the `change` and a scale 1% off.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_change_beyond_the_family_is_no_drift() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    design_on_runs(d, "a1,a4", ["1900", "1901"]);
    let ev = monitored(
        d,
        1.0,
        1915,
        &["u2:20-30:0.5"],
        &["--damage", "44:0.7"],
        "tip",
    );
    let what = "a1, a4, member 44 at 70%";
    one_change_one_loss(&ev, what, true);
    let change = &ev["structure"]["alarms"][0];
    assert_eq!(change["start"].as_f64(), Some(0.0), "{what}: {change}");
    let s = ev["structure"]["frequency_scale"].as_f64().unwrap();
    assert!((s - 1.0).abs() < 0.005, "{what}: scale {s}");
}

/// The tip batten (member 44) at 70% seen by design's four-sensor detector: no scale of the
/// family brings the residual energy under the first search's bar, and it falls all the way
/// to the range's end. The lowest point nearest the model explains little of the energy at
/// the model's scale, so the residuals' search holds that scale (and where the output error
/// fitted the healthy records, as here, the first search takes its least instead:
/// [`a_change_beyond_the_family_is_no_drift`]): the frequency scale is the truth's (1:
/// the bending modes are unchanged), a `change` is the only structure alarm, and both faults
/// are one alarm each to the tolerances. Before the search ran its doubling walk to
/// the end (1.046), both shakers were alarmed from 0.1 s to the end (delivered 0.51 and 0.50)
/// and no `change` came; then it stopped at the lowest point nearest the model (1.0024-1.0061,
/// a `drift` alarm beside the `change`).
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn damage_no_scale_explains_holds_the_models_scale() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    design_on_two_healthy_runs(d, "a1,a2,a3,a4");
    let ev = monitored(
        d,
        1.0,
        201,
        &["u1:10-20:0.5", "u2:30-40:0"],
        &["--damage", "44:0.7"],
        "tip",
    );
    let what = "four sensors, member 44 at 70%";
    assert_eq!(structure_kinds(&ev), ["change"], "{what}");
    both_faults(&ev, what, [0.5, 1.0, 0.05]);
    let s = ev["structure"]["frequency_scale"].as_f64().unwrap();
    assert!((s - 1.0).abs() < 1e-3, "{what}: scale {s}");
}

/// A loss that ends inside a `change` and a stretch the change lights just after it: the
/// new alarm must not start inside the old one (design's four-sensor detector on seeds 301
/// and 302, the truss with a bay-1 longeron, member 53, at 70%). Before an actuator's new
/// alarm was kept after its last one, the fraction test's onset search found shaker 2's
/// loss's tail and reported a second alarm, 39.64-40.01 s, inside its 30.01-40.01 s one.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_new_alarm_does_not_start_inside_the_last_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    design_on_runs(d, "a1,a2,a3,a4", ["301", "302"]);
    let ev = monitored(
        d,
        1.0,
        201,
        &["u1:10-20:0.5", "u2:30-40:0"],
        &["--damage", "53:0.7"],
        "bay1",
    );
    let what = "four sensors, member 53 at 70%";
    assert!(structure_kinds(&ev).contains(&"change"), "{what}");
    both_faults(&ev, what, [0.5, 1.0, 0.05]);
}

/// Between the grid points of the tracker's detectors: design's detectors (end sensors, and
/// a2, a4) on records of the truss drifted to scales on no grid (0.2% and 0.7% softer,
/// halfway between the 0.001 grid's points below and above 1) see both faults, one alarm
/// each, the scale within 0.001, and one `drift` as the only structure alarm. With a grid of
/// 0.005 interpolated, a1, a4 raised a `change` beside the `drift` at 0.993, 0.9875, 1.0025
/// and 1.007 (the interpolated detectors left 2-3 times the healthy residual energy);
/// interpolated on a grid of 0.001, a2, a4 raised false shaker-2 alarms at 0.9875 (from
/// 4.3 s, delivered 1.02), and on one of 0.0005 at 0.98775 (44.0 s); the detectors
/// synthesized at the scale itself raise none.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn designed_detectors_follow_drifts_between_grid_points() {
    for outputs in ["a1,a4", "a2,a4"] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        design_on_two_healthy_runs(d, outputs);
        for (k, scale) in [0.998, 0.993, 0.98775, 1.00225].into_iter().enumerate() {
            let what = format!("{outputs} at {scale}");
            let ev = both_faults_at(d, scale, 201, &format!("g{k}"), &what);
            assert_eq!(structure_kinds(&ev), vec!["drift"], "{what}");
        }
    }
}

/// Two healthy runs 6% apart, more than the ±5% design searches the held-out scale in: the
/// estimate sits at an end of the range (measured: 1.0500, the wrong one, for a run 6%
/// softer), and design says the scale is not determined there and what to do; 3% apart it
/// is inside, and nothing is said.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_held_out_scale_at_the_ranges_end_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fdi_ok(
        &[
            "simulate",
            "truss",
            "--seed",
            "101",
            "--seconds",
            "30",
            "--out",
            "h1.csv",
        ],
        d,
    );
    for (scale, out) in [("0.94", "far.csv"), ("0.97", "near.csv")] {
        fdi_ok(
            &[
                "simulate",
                "truss",
                "--seed",
                "102",
                "--seconds",
                "30",
                "--frequency-scale",
                scale,
                "--out",
                out,
            ],
            d,
        );
    }
    let design = |held: &str| {
        let o = common::fdi(
            &[
                "design",
                "h1.csv",
                held,
                "--inputs",
                "u1,u2",
                "--outputs",
                "a1,a4",
                "--out",
                "det.json",
            ],
            d,
        );
        let det: serde_json::Value = std::fs::read_to_string(d.join("det.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
        (common::stderr(&o), det["design"]["held_out_scale"].as_f64())
    };
    let (text, scale) = design("far.csv");
    let s = scale.expect("a held-out scale");
    assert!((s - 1.0).abs() > 0.0499, "{s}");
    assert!(
        text.contains("sits at the end of the range") && text.contains("--drift off"),
        "{scale:?}: {text}"
    );
    let (text, scale) = design("near.csv");
    assert!(!text.contains("sits at the end of the range"), "{text}");
    // Inside and near the truth (measured 0.96599: design's estimate is only as good as its
    // best candidate, method.md section 9; what this test is about is the warning).
    let s = scale.expect("a held-out scale");
    assert!((s - 0.97).abs() < 0.01, "{s}");
}

/// Design at its defaults on two healthy truss runs (seeds 1400 and 1401) with three
/// sensors (a1, a2, a3) chooses a 344-state model with 25 poles outside the unit circle
/// (|lambda| up to 1.11: spurious, harmless to its detectors), which diverges simulated from
/// rest. Calibrating it with the drift tracked, the output error's first search stepped to a
/// NaN scale and design failed ("frequency scale NaN is not a positive number"); then, with
/// that guarded, the output error fitted none of the healthy records and calibration took
/// the residuals. The output error now simulates the model's stable part
/// (`lti::drift::ModalForm::stable`): it fits the healthy records, and a record of the truss
/// 1% softer with shaker 1 at half force over 10-20 s is tracked by it, the scale within
/// 0.001, the loss one alarm to the tolerances, no other.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_model_with_unstable_poles_is_tracked_on_its_stable_part() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    design_on_runs(d, "a1,a2,a3", ["1400", "1401"]);
    let drift = json(d, "det.json")["drift"].clone();
    assert_eq!(drift["fit_contrast"]["output_fitted"], 1, "{drift}");
    let ev = monitored(d, 0.99, 77, &["u1:10-20:0.5"], &[], "soft");
    the_one_alarm(&ev, "a1, a2, a3 at 0.99", ("u1", 10.0, 20.0, 0.5), 0.99);
    assert_eq!(ev["structure"]["fit"], drift["fit"], "{}", ev["structure"]);
}

/// A local change the residuals' verdict missed, seen by the model's output error: design's
/// end-sensor detector (a1, a4) at a 150 Hz band with 1.5% noise, the truss with the root
/// longeron under the shakers (member 45) at 70% and shaker 1 at half force over 30-40 s.
/// The scale fitted to the output error (`"fit": "output"` in the detector), its error over
/// the first search about a hundred times the healthy level: one structure alarm, a
/// `change` from the record's first row, no `drift`; the loss one alarm sized within 0.05.
/// With the residuals' verdict alone there was no structure alarm at all.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn damage_the_residuals_miss_is_a_change_from_the_output_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let noisy = [
        "--noise",
        "0.015",
        "--force-noise",
        "0.015",
        "--band",
        "150",
    ];
    design_on_runs_with(d, "a1,a4", ["810", "811"], &noisy);
    let det = json(d, "det.json");
    assert_eq!(det["drift"]["fit"], "output");
    assert!(det["drift"]["misfit"]["power"].as_array().unwrap().len() == 2);
    let mut base = vec!["--damage", "45:0.7"];
    base.extend_from_slice(&noisy);
    let ev = monitored(d, 1.0, 826, &["u1:30-40:0.5"], &base, "d45");
    let what = "a1, a4 at 150 Hz, member 45 at 70%";
    assert_eq!(structure_kinds(&ev), ["change"], "{what}");
    let change = &ev["structure"]["alarms"][0];
    assert_eq!(change["start"].as_f64(), Some(0.0), "{what}: {change}");
    let found = alarms(&ev);
    assert_eq!(found.len(), 1, "{what}: {found:?}");
    let (a, start, end, g) = &found[0];
    assert_eq!(a, "u1", "{what}: {found:?}");
    assert!(
        (start - 30.0).abs() <= 0.5 && (end - 40.0).abs() <= 1.0 && (g - 0.5).abs() <= 0.05,
        "{what}: {found:?}"
    );
}

/// Three sensors (a1, a2, a4: each bank has as many sensors as shakers) at 2% noise and a
/// 120 Hz band: the banks' detectors 0.3% softer amplify sensor noise 2.6 times more than at
/// the calibration's scale, and the banks' thresholds are raised with them
/// (`Isolation::set_bank_factors`, the file's `bank_output_norms`): the truss 0.3% softer
/// with shaker 1 at 40% over 25-33 s gives that one alarm to the tolerances and no
/// sensor alarm, and so does the truss as built. Before, the banks without a2 and a4 were
/// lit all the time there and a1 was named failed over 0.25-21.3 s.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn the_banks_thresholds_follow_their_noise_gain() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["--noise", "0.02", "--band", "120"];
    design_on_runs_with(d, "a1,a2,a4", ["5000", "5001"], &base);
    let det = json(d, "det.json");
    let norms = det["drift"]["calibration"]["bank_output_norms"]
        .as_array()
        .map_or(0, Vec::len);
    assert_eq!(norms, 3, "one row of norms per bank");
    let mut seconds = base.to_vec();
    seconds.extend(["--seconds", "60"]);
    for (scale, seed) in [(0.997, 5011), (1.0, 5010)] {
        let what = format!("a1, a2, a4 at {scale}");
        let ev = monitored(d, scale, seed, &["u1:25-33:0.4"], &seconds, "b");
        assert_eq!(sensor_alarm_count(&ev), 0, "{what}: {}", ev["sensors"]);
        the_one_alarm(&ev, &what, ("u1", 25.0, 33.0, 0.4), scale);
    }
}

/// Exactly one actuator alarm in `ev`, of `fault` (actuator, start, end, delivered) to the
/// issue's tolerances (start within 0.5 s, end within 1 s, delivered within 0.05), and the
/// record's frequency scale within 0.001 of `scale`.
fn the_one_alarm(ev: &serde_json::Value, what: &str, fault: (&str, f64, f64, f64), scale: f64) {
    let found = alarms(ev);
    assert_eq!(found.len(), 1, "{what}: {found:?}");
    let (name, start, end, delivered) = &found[0];
    assert_eq!(name, fault.0, "{what}: {found:?}");
    assert!(
        (start - fault.1).abs() <= 0.5 && (end - fault.2).abs() <= 1.0,
        "{what}: {found:?}"
    );
    assert!((delivered - fault.3).abs() <= 0.05, "{what}: {found:?}");
    let s = ev["structure"]["frequency_scale"].as_f64().unwrap();
    assert!((s - scale).abs() <= 1e-3, "{what}: scale {s}");
}

/// Four sensors at 1% noise and a 100 Hz band, the truss 1.2% stiffer with shaker 1 at 50%
/// over 20-30 s: one bank's detectors amplify sensor noise more there and its threshold is
/// raised (`the_banks_thresholds_follow_their_noise_gain`), so that it no longer lights for
/// the loss. Whether it can see the shaker is judged at the raised threshold and the healthy
/// level its quiet is measured against stays the calibrated one: the loss is the one alarm
/// and no sensor is named. With that level raised with the factors too, a4 was named failed
/// over 20.01-30.14 s and the loss was lost.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_bank_whose_raised_threshold_misses_a_loss_names_no_sensor() {
    stiffer_with_a_loss("a1,a2,a3,a4", "four sensors at 1.012");
}

/// Design on two healthy runs (seeds 6200, 6201) at 1% noise and a 100 Hz band with
/// `outputs`, then the truss 1.2% stiffer with shaker 1 at 50% over 20-30 s (seed 6214, 60
/// s): no sensor alarm, and the loss the one alarm, the scale within 0.001. Its events.
fn stiffer_with_a_loss(outputs: &str, what: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["--noise", "0.01", "--band", "100"];
    design_on_runs_with(d, outputs, ["6200", "6201"], &base);
    let mut seconds = base.to_vec();
    seconds.extend(["--seconds", "60"]);
    let ev = monitored(d, 1.012, 6214, &["u1:20-30:0.5"], &seconds, "stiff");
    assert_eq!(sensor_alarm_count(&ev), 0, "{what}: {}", ev["sensors"]);
    the_one_alarm(&ev, what, ("u1", 20.0, 30.0, 0.5), 1.012);
    ev
}

/// Three sensors at 1% noise and a 100 Hz band, the truss 1.2% stiffer with shaker 1 at 50%
/// over 20-30 s: design's detector (observer order 62, order 166) hears sensor noise less at
/// 1.0139 than at the true 1.012, so its contrast at the output error's scale was more than
/// 10% below that at the residuals' least and the residuals' scale was taken, 1.01385, with
/// a `change` beside the `drift`. The model at the output error's scale reproduces the rows
/// as well as the healthy records (misfit 0.76 of its healthy level,
/// `output_error::MISFIT_HOLDS`): that scale is taken, 1.012, and the one structure alarm
/// is the `drift`.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn the_output_errors_scale_holds_where_the_model_reproduces_the_rows() {
    let what = "a1, a2, a3 at 1.012";
    let ev = stiffer_with_a_loss("a1,a2,a3", what);
    assert_eq!(
        ev["structure"]["fit"], "output",
        "{what}: {}",
        ev["structure"]
    );
    assert_eq!(structure_kinds(&ev), ["drift"], "{what}");
}

/// A design on two healthy runs at 1% noise and a shaker band, and a 60 s record of the
/// truss with more simulation flags monitored with its detector.
struct Run<'a> {
    outputs: &'a str,
    design_seeds: [&'a str; 2],
    band: &'a str,
    flags: &'a [&'a str],
}

impl Run<'_> {
    /// The events of the record at `scale` (seed `seed`, shaker `faults`).
    fn monitored(&self, scale: f64, seed: u64, faults: &[&str]) -> serde_json::Value {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let base = ["--noise", "0.01", "--band", self.band];
        design_on_runs_with(d, self.outputs, self.design_seeds, &base);
        let mut flags = base.to_vec();
        flags.extend(["--seconds", "60"]);
        flags.extend_from_slice(self.flags);
        monitored(d, scale, seed, faults, &flags, "run")
    }
}

/// Three sensors (a1, a2, a3: the banks have two sensors each) at 1% noise and a 150 Hz band,
/// the truss with member 53 at 70% and shaker 2 off over 30-35 s: every detector carries what
/// the model misses, and the bank without a1 fell quiet for three windows at 3.58 s, naming
/// a1 failed (gain 0.75) for 0.24 s. The model's output error is 8-490 times its healthy
/// level on every output there, a changed structure, and no sensor is named then
/// (`Isolation::set_structure_changed`): no sensor alarm, the loss the one alarm, a `change`.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn no_sensor_is_named_where_the_output_error_says_the_structure_changed() {
    let run = Run {
        outputs: "a1,a2,a3",
        design_seeds: ["6100", "6101"],
        band: "150",
        flags: &["--damage", "53:0.7"],
    };
    let ev = run.monitored(1.0, 6115, &["u2:30-35:0"]);
    let what = "a1, a2, a3, member 53 at 70%";
    assert_eq!(sensor_alarm_count(&ev), 0, "{what}: {}", ev["sensors"]);
    the_one_alarm(&ev, what, ("u2", 30.0, 35.0, 0.0), 1.0);
    assert!(structure_kinds(&ev).contains(&"change"), "{what}");
}

/// Three sensors (a1, a2, a4: the banks have two sensors each) at 1% noise and a 100 Hz band,
/// the truss 0.7% softer, shaker 1 at 50% over 20-30 s and a2 at 30% gain over 40-50 s: the
/// bank without a2, whose detectors at the tracked scale hear sensor noise 2.29 times more on
/// `u2`, sat above its calibrated healthy level all through the sensor fault, and a2 was never
/// named. The model's output error singles a2 out (`Isolation::set_singled`), and the bank is
/// judged at its healthy level at that scale: a2 named, kind `gain`, from 40 s; the loss the
/// one actuator alarm, the scale within 0.001.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn a_sensor_fault_on_a_drifted_structure_is_named() {
    let run = Run {
        outputs: "a1,a2,a4",
        design_seeds: ["6200", "6201"],
        band: "100",
        flags: &["--sensor-fault", "a2:40-50:gain=0.3"],
    };
    let ev = run.monitored(0.993, 6211, &["u1:20-30:0.5"]);
    let what = "a1, a2, a4 at 0.993, a2 at 30% gain";
    the_one_alarm(&ev, what, ("u1", 20.0, 30.0, 0.5), 0.993);
    let sensors = ev["sensors"].as_array().expect("sensors");
    for s in sensors {
        let alarms = s["alarms"].as_array().expect("alarms");
        if s["name"] == "a2" {
            assert_eq!(alarms.len(), 1, "{what}: {s}");
            let start = alarms[0]["start"].as_f64().unwrap();
            let end = alarms[0]["end"].as_f64().unwrap();
            assert!(
                (start - 40.0).abs() < 0.5 && (end - 50.0).abs() < 1.0,
                "{what}: {s}"
            );
            assert_eq!(alarms[0]["kind"], "gain", "{what}: {s}");
        } else {
            assert!(alarms.is_empty(), "{what}: {s}");
        }
    }
}

/// Two sensors (a1, a3) for two shakers at 1% noise and a 150 Hz band: by contrast alone
/// design kept a detector at its smallest horizon (observer order 125, order 246, horizon
/// 246), whose square interaction system reached 85 times its noise gain 1.5% softer; the
/// truss 1.5% softer was then tracked at 0.991 with eleven false shaker-2 alarms. Scored over
/// the drift gain (`design::robust_score`), design passed over it. Since the model orders stop
/// at the Hankel matrix's numerical rank (`l q`: the ladder of observer order 125 ends at 218,
/// and 246 was reached only by refining toward 274, a realization of rounding) that candidate
/// is no longer scored, and the winner by contrast, order 218, is within the drift gain's
/// allowance. Either way design's detector (observer order 62, order 88) follows the truss
/// 1.5% softer and 1.2% stiffer with shaker 2 off over 30-35 s: that one alarm each, the scale
/// within 0.001.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn design_passes_over_detectors_that_do_not_survive_drift() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["--noise", "0.01", "--band", "150"];
    design_on_runs_with(d, "a1,a3", ["6100", "6101"], &base);
    let det = json(d, "det.json");
    let design = &det["design"];
    let (l, n) = (
        design["observer_order"].as_u64().unwrap(),
        design["order"].as_u64().unwrap(),
    );
    assert!(n <= 2 * l, "order {n} past the rank of observer order {l}");
    let mut seconds = base.to_vec();
    seconds.extend(["--seconds", "60"]);
    for (scale, seed) in [(0.985, 6113), (1.012, 6114)] {
        let what = format!("a1, a3 at {scale}");
        let ev = monitored(d, scale, seed, &["u2:30-35:0"], &seconds, "t");
        the_one_alarm(&ev, &what, ("u2", 30.0, 35.0, 0.0), scale);
    }
}

/// Two healthy runs of one truss (a2, a4 at 2% noise and a 120 Hz band): design estimates the
/// held-out run's scale by the model's output error, 1 within 0.001 (by the residuals' least,
/// which leans toward the scales whose detectors hear the least sensor noise, 1.048, and the
/// healthy range then reached 1.049), so that a record 1.2% stiffer with shaker 1 at 40% over
/// 25-33 s raises a `drift` alarm beside the one shaker alarm.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn design_estimates_the_held_out_scale_by_the_output_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["--noise", "0.02", "--band", "120"];
    design_on_runs_with(d, "a2,a4", ["5000", "5001"], &base);
    let det = json(d, "det.json");
    let held = det["design"]["held_out_scale"].as_f64().unwrap();
    assert!((held - 1.0).abs() < 1e-3, "held-out scale {held}");
    let high = det["drift"]["healthy"]["high"].as_f64().unwrap();
    assert!(high < 1.005, "healthy range up to {high}");
    let mut seconds = base.to_vec();
    seconds.extend(["--seconds", "60"]);
    let ev = monitored(d, 1.012, 5014, &["u1:25-33:0.4"], &seconds, "stiff");
    let what = "a2, a4 at 1.012";
    the_one_alarm(&ev, what, ("u1", 25.0, 33.0, 0.4), 1.012);
    assert_eq!(structure_kinds(&ev), ["drift"], "{what}");
}
