//! Records with offsets (a sensor's zero, a load cell's preload), end to end: identification
//! and detection work about the channels' healthy means, so that the truss's records with
//! offsets larger than their RMS give the model, the residuals and the alarms of the records
//! without; `--keep-offsets` works on them as they are; a record monitored with other offsets
//! than the detector's is flagged, by channel and by how far it moves each residual.

use crate::common::{event_alarms, fdi, fdi_ok, rewrite_rows, stderr};
use std::path::Path;

/// Offsets added per column (`t,u1,u2,a1,a2,a3,a4`): several times each channel's RMS
/// (about 0.86 for the shakers, 0.5-0.7 for the accelerations).
const OFFSETS: [f64; 7] = [0.0, 5.0, -3.0, 2.0, -1.0, 0.7, 4.0];

fn with_offsets(d: &Path, src: &str, dst: &str) {
    rewrite_rows(d, src, dst, |_, f| {
        for (v, o) in f.iter_mut().zip(OFFSETS) {
            if o != 0.0 {
                let x: f64 = v.parse().unwrap();
                *v = format!("{}", x + o);
            }
        }
    });
}

fn json(d: &Path, name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(d.join(name)).unwrap()).unwrap()
}

fn column(d: &Path, name: &str, c: usize) -> Vec<f64> {
    std::fs::read_to_string(d.join(name))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(c).unwrap().parse().unwrap())
        .collect()
}

/// The model and detector from `h1` and `h2` (with `suffix`), and the monitored `test`.
fn chain(d: &Path, suffix: &str, extra: &[&str]) {
    let h1 = format!("h1{suffix}.csv");
    let h2 = format!("h2{suffix}.csv");
    let model = format!("m{suffix}.json");
    let det = format!("det{suffix}.json");
    let mut args = vec![
        "identify",
        h1.as_str(),
        "--inputs",
        "u1,u2",
        "--outputs",
        "a1,a4",
        "--order",
        "120",
        "--observer-order",
        "200",
        "--out",
        model.as_str(),
    ];
    args.extend_from_slice(extra);
    fdi_ok(&args, d);
    let mut args = vec![
        "synthesize",
        model.as_str(),
        "--calibrate",
        h2.as_str(),
        "--min-contrast",
        "1",
        "--out",
        det.as_str(),
    ];
    args.extend_from_slice(extra);
    fdi_ok(&args, d);
    let test = format!("test{suffix}.csv");
    let res = format!("res{suffix}.csv");
    let ev = format!("ev{suffix}.json");
    fdi_ok(
        &[
            "monitor",
            det.as_str(),
            test.as_str(),
            "--out",
            res.as_str(),
            "--events",
            ev.as_str(),
        ],
        d,
    );
}

#[test]
fn offsets_larger_than_the_signals_change_neither_model_nor_alarms() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (seed, name, fault) in [
        ("1", "h1", None),
        ("2", "h2", None),
        ("3", "test", Some("u2:20-28:0.5")),
    ] {
        let out = format!("{name}.csv");
        let mut args = vec!["simulate", "truss", "--seed", seed, "--seconds", "36"];
        args.extend(["--out", out.as_str()]);
        if let Some(f) = fault {
            args.extend(["--fault", f]);
        }
        fdi_ok(&args, d);
        with_offsets(d, &out, &format!("{name}-off.csv"));
    }
    chain(d, "", &[]);
    chain(d, "-off", &[]);

    // The model's operating point: each channel's mean, the offset within 2% of its RMS.
    let m = json(d, "m-off.json");
    let op = &m["operating_point"];
    for (j, o) in [(0, 5.0), (1, -3.0)] {
        let v = op["inputs"][j].as_f64().unwrap();
        assert!(
            (v - o).abs() < 0.02 * op["input_rms"][j].as_f64().unwrap(),
            "{op}"
        );
    }
    for (c, o) in [(0, 2.0), (1, 4.0)] {
        let v = op["outputs"][c].as_f64().unwrap();
        assert!(
            (v - o).abs() < 0.02 * op["output_rms"][c].as_f64().unwrap(),
            "{op}"
        );
    }
    // The same model: the realized A's largest entry, and every Hankel singular value.
    let sv = |m: &serde_json::Value| -> Vec<f64> {
        m["identification"]["hankel_singular_values"]
            .as_array()
            .unwrap()
            .iter()
            .take(120)
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let (a, b) = (sv(&json(d, "m.json")), sv(&m));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-6 * a[0], "{x} vs {y}");
    }
    // The detector carries it; the residuals are those of the records without offsets, to
    // what the records' rounding allows: adding an offset of 5 to a value of about 1 and
    // removing the mean again changes its last digits, and identification amplifies that to
    // 1e-4-1e-3 of the residual's RMS (the detectors the tracking monitor synthesizes from
    // the model's modal form: 1.2e-3, 6e-4 for those synthesized from the model as
    // identified; monitored with the offsets left in, below, a residual moves by more than
    // half its healthy RMS).
    assert!(json(d, "det-off.json")["operating_point"].is_object());
    for c in 1..=2 {
        let (r0, r1) = (column(d, "res.csv", c), column(d, "res-off.csv", c));
        let rms = (r0.iter().map(|v| v * v).sum::<f64>() / r0.len() as f64).sqrt();
        let worst = r0
            .iter()
            .zip(&r1)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 2e-3 * rms,
            "residual {c}: {worst} against RMS {rms}"
        );
    }
    // One alarm, on u2, with its delivered fraction; none on u1; the offsets plausible.
    let ev = json(d, "ev-off.json");
    assert!(event_alarms(&ev, "actuators", "u1").is_empty(), "{ev}");
    let u2 = event_alarms(&ev, "actuators", "u2");
    assert_eq!(u2.len(), 1, "{ev}");
    let g = u2[0]["delivered"].as_f64().unwrap();
    assert!((g - 0.5).abs() < 0.1, "delivered {g}");
    assert_eq!(ev["offsets"]["plausible"], true, "{ev}");
    // As without offsets: the same times, the same delivered fraction to 1e-6.
    let ref_u2 = json(d, "ev.json");
    let r = &event_alarms(&ref_u2, "actuators", "u2")[0];
    assert_eq!(
        (r["start"].clone(), r["end"].clone()),
        (u2[0]["start"].clone(), u2[0]["end"].clone())
    );
    assert!((r["delivered"].as_f64().unwrap() - g).abs() < 1e-4);

    // Monitored without its offsets, the record is flagged, naming the residual's shift.
    let o = fdi(
        &[
            "monitor",
            "det-off.json",
            "test.csv",
            "--out",
            "r.csv",
            "--events",
            "e.json",
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stderr(&o);
    assert!(
        text.contains("offsets differ from the detector's operating point")
            && text.contains("times its healthy RMS"),
        "{text}"
    );
    let e = json(d, "e.json");
    assert_eq!(e["offsets"]["plausible"], false, "{e}");
    let shift = e["offsets"]["residual_shift"][0]["value"].as_f64().unwrap();
    assert!(shift.abs() > 0.5, "{e}");
    // The stream says so once its first 10 s are in.
    let o = fdi(&["monitor", "det-off.json", "test.csv", "--stream"], d);
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().filter(|l| l.starts_with("# offsets")).collect();
    assert_eq!(lines.len(), 1, "{lines:?}");
    let t: f64 = lines[0]
        .strip_prefix("# offsets implausible t=")
        .and_then(|r| r.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{lines:?}"));
    assert!((t - 10.0).abs() < 0.01, "{lines:?}");

    // --keep-offsets: the records as they are (no operating point in model or detector),
    // and a model that spends itself on the offsets: a higher alarm threshold for u1.
    let thresholds = |ev: &serde_json::Value| -> Vec<f64> {
        ev["actuators"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a["threshold"].as_f64().unwrap())
            .collect()
    };
    let removed = thresholds(&ev);
    chain(d, "-off", &["--keep-offsets"]);
    assert!(json(d, "m-off.json").get("operating_point").is_none());
    assert!(json(d, "det-off.json").get("operating_point").is_none());
    let kept = thresholds(&json(d, "ev-off.json"));
    assert!(kept[0] > 1.5 * removed[0], "{kept:?} against {removed:?}");
}
