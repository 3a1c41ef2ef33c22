//! Real records (fixtures/painter-street: strong-motion records of a highway overpass,
//! base-excited, three ground inputs, three deck outputs): `fdi identify` at its defaults
//! reports, among its physical modes, the first transverse mode near the peak of the g3 -> d7
//! transfer function (Welch, 8 s segments: 4.0 Hz for Rio Dell 2012, 3.6 Hz for Ferndale
//! 2015, from the fixtures' README; 4.125 Hz for Rio Dell 2014, computed the same way) with a
//! damping of 0.5-10%, and no physical mode that grows; `--resample` keeps it and its sample
//! time follows.

use crate::common;
use crate::common::fdi_ok;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/painter-street")
        .join(name)
}

fn physical_modes(d: &Path, record: &str, extra: &[&str]) -> (Vec<(f64, f64)>, Value) {
    let data = fixture(record);
    let mut args = vec![
        "identify",
        data.to_str().unwrap(),
        "--inputs",
        "g3,g17,g20",
        "--outputs",
        "d7,d9,d4",
        "--out",
        "m.json",
    ];
    args.extend_from_slice(extra);
    let o = fdi_ok(&args, d);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.starts_with("model of order"), "{text}");
    assert!(
        text.contains("physical modes (stable over a sweep"),
        "{text}"
    );
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("m.json")).unwrap()).unwrap();
    consistency_is_reported(&text, &m);
    (mode_field(&m, "damping_ratio"), m)
}

/// Every physical mode of the file is rated in 0..1 (with its persistence) and the printout
/// names exactly those rated 0.5 or more, most consistent first; its table (without `-v`)
/// lists those alone (with none, the five most consistent) and says how many more `-v`
/// lists.
fn consistency_is_reported(text: &str, m: &Value) {
    let all = m["identification"]["physical_modes"]
        .as_array()
        .unwrap()
        .len();
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            f.len() > 3 && f[0].parse::<usize>().is_ok() && f[2] == "+-"
        })
        .collect();
    let marked = rows.iter().filter(|r| r.ends_with('*')).count();
    let more = text
        .lines()
        .find(|l| l.contains("more stable column(s) of the sweep"));
    if marked > 0 {
        assert_eq!(marked, rows.len(), "{text}");
    } else {
        assert_eq!(rows.len(), all.min(5), "{text}");
    }
    match more {
        Some(line) => assert!(
            line.trim_start()
                .starts_with(&format!("{} more", all - rows.len())),
            "{line}"
        ),
        None => assert_eq!(rows.len(), all, "{text}"),
    }
    let mut rated: Vec<(f64, f64)> = Vec::new();
    for p in m["identification"]["physical_modes"].as_array().unwrap() {
        let c = p["consistency"].as_f64().unwrap();
        let share = p["persistence"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&c) && c <= share + 1e-12, "{p}");
        assert!(share > 0.0 && share <= 1.0, "{p}");
        if c >= 0.5 {
            rated.push((c, p["frequency_hz"].as_f64().unwrap()));
        }
    }
    rated.sort_by(|a, b| b.0.total_cmp(&a.0));
    let line = text
        .lines()
        .find(|l| l.contains("in consistency"))
        .unwrap_or_else(|| panic!("{text}"));
    if rated.is_empty() {
        assert!(line.contains("none of the"), "{line}");
    } else {
        let names: Vec<String> = rated.iter().map(|r| format!("{:.2} Hz", r.1)).collect();
        assert!(line.ends_with(&names.join(", ")), "{line} vs {names:?}");
    }
}

/// Each physical mode of the model file `m` as (frequency, its field `key`).
fn mode_field(m: &Value, key: &str) -> Vec<(f64, f64)> {
    m["identification"]["physical_modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["frequency_hz"].as_f64().unwrap(),
                p[key].as_f64().unwrap(),
            )
        })
        .collect()
}

fn first_transverse_mode_is_reported(record: &str, peak_hz: f64) {
    let dir = tempfile::tempdir().unwrap();
    let (modes, _) = physical_modes(dir.path(), record, &[]);
    assert!(modes.iter().all(|&(_, z)| z > 0.0), "{modes:?}");
    assert!(
        modes
            .iter()
            .any(|&(f, z)| (f / peak_hz - 1.0).abs() <= 0.10 && (0.005..=0.10).contains(&z)),
        "no physical mode within 10% of {peak_hz} Hz with 0.5-10% damping: {modes:?}"
    );
}

#[test]
fn rio_dell_2012_at_the_defaults() {
    first_transverse_mode_is_reported("RioDell_14Sep2012_71842255.csv", 4.0);
}

#[test]
fn ferndale_2015_at_the_defaults() {
    first_transverse_mode_is_reported("ferndale_28jan2015_72387946.csv", 3.6);
}

/// Rio Dell 2014 (100 Hz; its g3 -> d7 peak, Welch with 8 s segments as for the others, at
/// 4.125 Hz): its outputs hold 99.9% of their energy below the anti-alias cut-off of 50 Hz,
/// so the modes below 15 Hz come from the records decimated to 50 Hz and those above from
/// the records' rate. Neither sweep holds a decaying column near the peak: the one the low
/// band's sweep to 164 held (4.47 Hz, 0.8% damping, 7 of its orders from 34 to 146, rated
/// 0.03) went with the orders past half its Hankel matrix (`sysid::sweep_max`).
#[test]
fn rio_dell_2014_at_the_defaults_takes_its_low_modes_from_the_low_band() {
    let record = "riodell_19oct2014_72330211.csv";
    let dir = tempfile::tempdir().unwrap();
    let (_, m) = physical_modes(dir.path(), record, &[]);
    let id = &m["identification"];
    let band = &id["settings"]["low_band"];
    assert_eq!(band["factor"], 2, "{band}");
    assert!((band["sample_rate_hz"].as_f64().unwrap() - 50.0).abs() < 1e-6);
    assert!((band["below_hz"].as_f64().unwrap() - 15.0).abs() < 1e-6);
    // The model itself is the records' rate's.
    assert!((m["dt"].as_f64().unwrap() - 0.01).abs() < 1e-9);
    let rates = mode_field(&m, "sample_rate_hz");
    assert!(rates.iter().any(|&(f, _)| f >= 15.0), "{rates:?}");
    for &(f, rate) in &rates {
        let want = if f < 15.0 { 50.0 } else { 100.0 };
        assert!((rate - want).abs() < 1e-6, "{f} Hz from {rate} Hz");
    }
    // --single-band: one sweep, at the records' rate.
    let (_, single) = physical_modes(dir.path(), record, &["--single-band"]);
    let id = &single["identification"];
    assert!(id["settings"]["low_band"].is_null());
    assert!(mode_field(&single, "sample_rate_hz")
        .iter()
        .all(|&(_, rate)| (rate - 100.0).abs() < 1e-6));
}

#[test]
fn resampled_to_50_hz() {
    let dir = tempfile::tempdir().unwrap();
    let (modes, m) = physical_modes(
        dir.path(),
        "RioDell_14Sep2012_71842255.csv",
        &["--resample", "50"],
    );
    assert!(
        (m["dt"].as_f64().unwrap() - 0.02).abs() < 1e-12,
        "{}",
        m["dt"]
    );
    assert!(
        modes
            .iter()
            .any(|&(f, z)| (f / 4.0 - 1.0).abs() <= 0.10 && (0.005..=0.10).contains(&z)),
        "{modes:?}"
    );
    // A rate that does not divide 200 Hz is refused, with the ones that do.
    let data = fixture("RioDell_14Sep2012_71842255.csv");
    let o = common::fdi(
        &[
            "identify",
            data.to_str().unwrap(),
            "--inputs",
            "g3,g17,g20",
            "--outputs",
            "d7,d9,d4",
            "--out",
            "x.json",
            "--resample",
            "60",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    let err = common::stderr(&o);
    assert!(
        err.contains("--resample") && err.contains("100 Hz, 50 Hz"),
        "{err}"
    );
    assert!(!dir.path().join("x.json").exists());
}

/// An alarm's start and end (it has ended).
fn span(alarm: &Value) -> (f64, f64) {
    (
        alarm["start"].as_f64().unwrap(),
        alarm["end"].as_f64().unwrap(),
    )
}

/// The one alarm of `a`: over `from..to` within `tol` (start, end) seconds, of `kind`.
fn one_alarm<'a>(a: &'a [Value], (from, to): (f64, f64), tol: (f64, f64), kind: &str) -> &'a Value {
    assert_eq!(a.len(), 1, "{a:?}");
    let (start, end) = span(&a[0]);
    assert!(
        (start - from).abs() <= tol.0 && (end - to).abs() <= tol.1,
        "{a:?}"
    );
    assert_eq!(a[0]["kind"], kind, "{a:?}");
    &a[0]
}

/// An alarm's `delivered_ci`.
fn delivered_ci(alarm: &Value) -> [f64; 2] {
    let ci = &alarm["delivered_ci"];
    [ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap()]
}

/// A shake-table record of `fixtures/shake-table-3story`.
fn table(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/shake-table-3story")
        .join(name)
}

/// `test.csv` in `d` with its input (column 2) changed over 20-30 s, the outputs as
/// measured: doubled (`doubled.csv`: the table delivered half of what the input says) and
/// replaced by `other`'s input from its row 2001 on (`replaced.csv`: another motion).
fn changed_inputs(d: &Path, other: &Path) {
    let other: Vec<String> = std::fs::read_to_string(other)
        .unwrap()
        .lines()
        .skip(2001)
        .map(|l| l.split(',').nth(1).unwrap().to_owned())
        .collect();
    let window = |f: &Vec<String>| (20.0..30.0).contains(&f[0].parse::<f64>().unwrap());
    common::rewrite_rows(d, "test.csv", "doubled.csv", |_, f| {
        if window(f) {
            f[1] = format!("{}", 2.0 * f[1].parse::<f64>().unwrap());
        }
    });
    common::rewrite_rows(d, "test.csv", "replaced.csv", |k, f| {
        if window(f) {
            f[1] = other[k].clone();
        }
    });
}

/// The shake table's records (fixtures/shake-table-3story: a real actuator, real floors):
/// designed on two (the sweep at amplitude 1.0, Northridge), at 30 Hz (their modes below
/// 12 Hz) with the offsets removed; the sweep at amplitude 1.5 monitored as recorded gives no
/// alarm, and with its recorded input doubled over 20-30 s (the outputs as measured: half the
/// commanded motion reached the structure) one alarm from 20 s to the end of the window with
/// a delivered fraction of one half, of kind gain; with the input replaced by another
/// record's over the same window, one alarm from 20 s of kind other. The stream gives the
/// batch's residuals. The sweep at amplitude 2.0, beyond the healthy records' amplitudes
/// (this structure softens as it shakes harder), raises no alarm as recorded.
///
/// These hold with every rounding tried (faer's kernels on one thread and on two); with the
/// input of the amplitude-2.0 run doubled instead, the alarm's start and delivered fraction
/// depend on it (the residual there is already raised from 19 s), so that case is not
/// asserted.
#[test]
fn shake_table_design_then_a_changed_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (h1, h2, test, strong) = (
        table("flexible_3story__Sine_1p0.csv"),
        table("flexible_3story__Northridge.csv"),
        table("flexible_3story__Sine_1p5.csv"),
        table("flexible_3story__Sine_2p0.csv"),
    );
    let o = fdi_ok(
        &[
            "design",
            h1.to_str().unwrap(),
            h2.to_str().unwrap(),
            "--inputs",
            "u_g_ax",
            "--outputs",
            "y_f1_ax,y_f2_ax,y_f3_ax",
            "--resample",
            "30",
            "--out",
            "det.json",
        ],
        d,
    );
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.contains("rate: the records decimated by 4"), "{text}");
    // What it can see, in seconds; held to a bound it cannot meet, it is refused in those
    // terms, and no file is written.
    assert!(text.contains("what the detector can see"), "{text}");
    let o = common::fdi(
        &[
            "design",
            h1.to_str().unwrap(),
            h2.to_str().unwrap(),
            "--inputs",
            "u_g_ax",
            "--outputs",
            "y_f1_ax,y_f2_ax,y_f3_ax",
            "--resample",
            "30",
            "--max-detection-time",
            "0.2",
            "--out",
            "refused.json",
        ],
        d,
    );
    common::assert_fails(
        &o,
        &[
            "a total failure of u_g_ax would take",
            "the bound is 0.20 s",
            "--max-detection-time",
        ],
        &d.join("refused.json"),
    );
    // What the refusal rests on: the candidates scored, and those calibrated.
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("candidates scored on the held-out data")
            && said.contains("calibrated, and none sees a total failure of every actuator within 0.20 s: observer order"),
        "{said}"
    );
    let det: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    assert_eq!(det["resample"]["factor"], 4);
    assert!(det["operating_point"]["inputs"][0].as_f64().unwrap().abs() > 0.05);
    // The test record, as recorded and with its input changed over 20-30 s (rows by time).
    std::fs::copy(&test, d.join("test.csv")).unwrap();
    std::fs::copy(&strong, d.join("strong.csv")).unwrap();
    changed_inputs(d, &h2);
    let alarms = |record: &str| -> Vec<Value> {
        fdi_ok(
            &[
                "monitor", "det.json", record, "--out", "res.csv", "--events", "ev.json",
            ],
            d,
        );
        let ev: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("ev.json")).unwrap()).unwrap();
        assert_eq!(ev["offsets"]["plausible"], true, "{ev}");
        common::event_alarms(&ev, "actuators", "u_g_ax").clone()
    };
    assert!(alarms("test.csv").is_empty());
    assert!(alarms("strong.csv").is_empty());
    let a = alarms("doubled.csv");
    assert_eq!(a.len(), 1, "{a:?}");
    let (start, end) = span(&a[0]);
    let g = a[0]["delivered"].as_f64().unwrap();
    assert!(
        (start - 20.0).abs() < 0.5 && (30.0..32.0).contains(&end),
        "{a:?}"
    );
    assert!((g - 0.5).abs() < 0.1, "{a:?}");
    assert_eq!(a[0]["kind"], "gain", "{a:?}");
    let a = alarms("replaced.csv");
    assert_eq!(a.len(), 1, "{a:?}");
    assert!(
        (a[0]["start"].as_f64().unwrap() - 20.0).abs() < 0.5,
        "{a:?}"
    );
    assert_eq!(a[0]["kind"], "other", "{a:?}");
    // The stream decimates alike: the batch's rows.
    let batch = std::fs::read_to_string(d.join("res.csv")).unwrap();
    let o = fdi_ok(&["monitor", "det.json", "replaced.csv", "--stream"], d);
    let stream: Vec<String> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(str::to_owned)
        .collect();
    let batch: Vec<&str> = batch.lines().collect();
    assert_eq!(stream.len(), batch.len());
    assert!(stream.iter().zip(&batch).all(|(a, b)| a == b));
}

/// Spikes in a real record (the shake table's floor 3, 40 single-sample spikes of 40 m/s^2
/// put in, about ten times its RMS): `fdi identify` finds every one and says where; with
/// `--repair-spikes` it repairs them, and the model's first physical mode is the clean
/// record's to 1%.
#[test]
fn spikes_in_a_real_record_are_found_and_repaired() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/shake-table-3story/flexible_3story__Northridge.csv");
    std::fs::copy(&src, d.join("clean.csv")).unwrap();
    let every = 250;
    common::rewrite_rows(d, "clean.csv", "spiky.csv", |k, f| {
        if k % every == 100 && k / every < 40 {
            let v: f64 = f[4].parse().unwrap();
            f[4] = format!("{}", v + if (k / every) % 2 == 0 { 40.0 } else { -40.0 });
        }
    });
    let identify = |data: &str, out: &str, extra: &[&str]| -> (String, Value) {
        let mut args = vec![
            "identify",
            data,
            "--inputs",
            "u_g_ax",
            "--outputs",
            "y_f1_ax,y_f2_ax,y_f3_ax",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        let o = fdi_ok(&args, d);
        let m: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(out)).unwrap()).unwrap();
        (String::from_utf8_lossy(&o.stdout).into_owned(), m)
    };
    let y3 = |m: &Value| -> (Vec<u64>, bool) {
        let r = m["identification"]["spikes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["channel"] == "y_f3_ax");
        r.map_or((Vec::new(), false), |r| {
            (
                r["spikes"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap())
                    .collect(),
                r["repaired"].as_bool().unwrap(),
            )
        })
    };
    let (_, clean) = identify("clean.csv", "clean.json", &[]);
    let (text, seen) = identify("spiky.csv", "seen.json", &[]);
    assert!(text.contains("spikes: record 1 y_f3_ax: "), "{text}");
    // Every spike put in, and besides at most what the record itself has there.
    let want: Vec<u64> = (0..40).map(|j| (j * every + 100) as u64).collect();
    let (own, _) = y3(&clean);
    assert!(own.len() <= 5, "{own:?}");
    let (found, repaired) = y3(&seen);
    assert!(!repaired);
    assert!(want.iter().all(|k| found.contains(k)), "{found:?}");
    assert!(
        found.iter().all(|k| want.contains(k) || own.contains(k)),
        "{found:?}"
    );
    let (text, fixed) = identify("spiky.csv", "fixed.json", &["--repair-spikes"]);
    assert!(text.contains("sample(s) repaired"), "{text}");
    assert!(y3(&fixed).1);
    let first = |m: &Value| {
        m["identification"]["physical_modes"][0]["frequency_hz"]
            .as_f64()
            .unwrap()
    };
    assert!(
        (first(&fixed) - first(&clean)).abs() < 0.01 * first(&clean),
        "{} vs {}",
        first(&fixed),
        first(&clean)
    );
}

/// Each output's coherence with the inputs, on a real bridge record (Meloland Road
/// Overpass, fixtures/meloland-overpass: the embankments' transverse motions in, the deck
/// out): the deck's transverse channels are mostly explained by them, its longitudinal
/// channel (ch08) is not, and `fdi identify` says so and writes the shares into the model
/// file.
#[test]
fn identify_reports_which_channels_the_inputs_explain() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let data = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/meloland-overpass/Calexico_20Nov2008.csv");
    let o = fdi_ok(
        &[
            "identify",
            data.to_str().unwrap(),
            "--inputs",
            "ch11,ch26",
            "--outputs",
            "ch05,ch07,ch09,ch13,ch08",
            "--out",
            "m.json",
        ],
        d,
    );
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.contains("segments): ch05 0."), "{text}");
    assert!(
        text.contains("ch08 carries much excitation the inputs do not measure"),
        "{text}"
    );
    let m: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("m.json")).unwrap()).unwrap();
    let shares: Vec<(String, f64)> = m["identification"]["coherence"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["output"].as_str().unwrap().to_owned(),
                c["explained"].as_f64().unwrap(),
            )
        })
        .collect();
    let names: Vec<&str> = shares.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["ch05", "ch07", "ch09", "ch13", "ch08"]);
    for (name, share) in &shares {
        if name == "ch08" {
            assert!(*share < 0.45, "{shares:?}");
        } else {
            assert!(*share > 0.8 && *share <= 1.0, "{shares:?}");
        }
    }
}

/// `src` with a column `name` appended, its values column `col` of `other` (cycled).
fn with_column(src: &Path, other: &Path, col: usize, name: &str, dst: &Path) {
    let theirs: Vec<String> = std::fs::read_to_string(other)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().to_owned())
        .collect();
    let mut out = String::new();
    for (i, line) in std::fs::read_to_string(src).unwrap().lines().enumerate() {
        out.push_str(line);
        out.push(',');
        if i == 0 {
            out.push_str(name);
        } else {
            out.push_str(&theirs[(i - 1) % theirs.len()]);
        }
        out.push('\n');
    }
    std::fs::write(dst, out).unwrap();
}

/// A channel the inputs do not drive: the shake-table records each with a fourth output,
/// a floor of another run (real response, to excitation this run's input does not
/// measure). `fdi design` finds it weak, searches without it too, keeps the three floors
/// (they score higher) and says why in its printout and the detector file; the detector
/// monitors a third run with the extra column present without a false alarm, and finds its
/// input doubled (delivered one half). `--weak-outputs keep` keeps all four, at a lower contrast.
#[test]
fn design_drops_an_output_the_inputs_do_not_drive() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let table = |name: &str| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/shake-table-3story")
            .join(format!("flexible_3story__{name}.csv"))
    };
    for (run, other) in [
        ("Sine_1p0", "Northridge"),
        ("Northridge", "Sine_2p0"),
        ("Sine_1p5", "Sine_1p0"),
    ] {
        with_column(
            &table(run),
            &table(other),
            3,
            "y_other",
            &d.join(format!("{run}.csv")),
        );
    }
    let design = |extra: &[&str], out: &str| -> String {
        let mut args = vec![
            "design",
            "Sine_1p0.csv",
            "Northridge.csv",
            "--inputs",
            "u_g_ax",
            "--outputs",
            "y_f1_ax,y_f2_ax,y_f3_ax,y_other",
            "--resample",
            "30",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        String::from_utf8_lossy(&fdi_ok(&args, d).stdout).into_owned()
    };
    let text = design(&[], "det.json");
    assert!(
        text.contains("y_other carries much excitation the inputs do not measure"),
        "{text}"
    );
    assert!(
        text.contains("outputs: y_other (0% explained) dropped: much excitation the inputs do not measure; without it the worst-actuator contrast is"),
        "{text}"
    );
    let det: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    assert_eq!(
        det["outputs"],
        serde_json::json!(["y_f1_ax", "y_f2_ax", "y_f3_ax"])
    );
    let s = &det["design"];
    assert_eq!(s["dropped_outputs"], serde_json::json!(["y_other"]));
    assert!(
        s["outputs_reason"]
            .as_str()
            .unwrap()
            .contains("every output: "),
        "{s}"
    );
    let shares: Vec<f64> = s["coherence"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["explained"].as_f64().unwrap())
        .collect();
    assert_eq!(shares.len(), 4);
    assert!(
        shares[..3].iter().all(|&x| x > 0.6) && shares[3] < 0.1,
        "{shares:?}"
    );
    let kept_contrast = s["contrast"][0].as_f64().unwrap();
    // A third run, its extra column present, healthy and with its input doubled over
    // 20-30 s.
    common::rewrite_rows(d, "Sine_1p5.csv", "doubled.csv", |_, f| {
        let t: f64 = f[0].parse().unwrap();
        if (20.0..30.0).contains(&t) {
            f[1] = format!("{}", 2.0 * f[1].parse::<f64>().unwrap());
        }
    });
    let alarms = |record: &str| -> Vec<Value> {
        fdi_ok(
            &[
                "monitor", "det.json", record, "--out", "res.csv", "--events", "ev.json",
            ],
            d,
        );
        let ev: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("ev.json")).unwrap()).unwrap();
        common::event_alarms(&ev, "actuators", "u_g_ax").clone()
    };
    assert!(alarms("Sine_1p5.csv").is_empty());
    let a = alarms("doubled.csv");
    assert_eq!(a.len(), 1, "{a:?}");
    assert!(
        (a[0]["start"].as_f64().unwrap() - 20.0).abs() < 0.5,
        "{a:?}"
    );
    assert!(
        (a[0]["delivered"].as_f64().unwrap() - 0.5).abs() < 0.1,
        "{a:?}"
    );
    // Every output kept: the contrast the search measured with the weak channel in.
    let text = design(&["--weak-outputs", "keep"], "all.json");
    assert!(!text.contains("outputs: "), "{text}");
    let all: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("all.json")).unwrap()).unwrap();
    assert_eq!(all["outputs"].as_array().unwrap().len(), 4);
    assert!(all["design"].get("dropped_outputs").is_none());
    // Measured: 11.9 against 14.2 with the held-out run's scale as the first search finds it
    // from two points either side of the model's (below 0.8 of it from one).
    let with_it = all["design"]["contrast"][0].as_f64().unwrap();
    assert!(
        with_it < 0.9 * kept_contrast,
        "{with_it} against {kept_contrast}"
    );
}

/// The shake table with nothing but the channel flags (issue #27's real test: design on two
/// runs, monitor a third): `fdi design` at its defaults on the sweep at amplitude 1.0 and
/// Northridge (their first modes 3.79 and 3.67 Hz: the structure softens as it shakes harder,
/// the higher modes less, 1.2% and 0.7%) writes a detector whose healthy range of the
/// frequency scale covers both records'; the sweep at amplitude 1.5 as recorded gives no
/// alarm of any kind; with its input doubled over 20-30 s, one alarm (start within 2 s, end
/// within 4 s, delivered within 0.1 of 0.5, kind gain); with its input replaced by
/// Northridge's table motion there, one alarm over the window, of kind other, explaining
/// little of the residual, with an interval that says the fraction is unknown (it covers 0
/// and 1). The sweep at amplitude 2.0 as recorded: no alarm.
#[test]
#[ignore = "second tier (long): cargo test --workspace --release -- --ignored"]
fn shake_table_design_at_the_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (h1, h2) = (
        table("flexible_3story__Sine_1p0.csv"),
        table("flexible_3story__Northridge.csv"),
    );
    fdi_ok(
        &[
            "design",
            h1.to_str().unwrap(),
            h2.to_str().unwrap(),
            "--inputs",
            "u_g_ax",
            "--outputs",
            "y_f1_ax,y_f2_ax,y_f3_ax",
            "--out",
            "det.json",
        ],
        d,
    );
    let det: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    let held_out = det["design"]["held_out_scale"].as_f64().unwrap();
    let healthy = &det["drift"]["healthy"];
    for s in [1.0, held_out] {
        assert!(
            healthy["low"].as_f64().unwrap() <= s && s <= healthy["high"].as_f64().unwrap(),
            "scale {s} outside {healthy}"
        );
    }
    std::fs::copy(table("flexible_3story__Sine_1p5.csv"), d.join("test.csv")).unwrap();
    std::fs::copy(table("flexible_3story__Sine_2p0.csv"), d.join("strong.csv")).unwrap();
    changed_inputs(d, &h2);
    // The actuator's alarms; every other list (sensors, structure) empty.
    let alarms = |record: &str| -> Vec<Value> {
        let ev = common::monitor_events(d, "det.json", record);
        assert_eq!(
            ev["structure"]["alarms"].as_array().map(Vec::len),
            Some(0),
            "{record}: {}",
            ev["structure"]
        );
        for s in ev["sensors"].as_array().into_iter().flatten() {
            assert_eq!(
                s["alarms"].as_array().map(Vec::len),
                Some(0),
                "{record}: {s}"
            );
        }
        common::event_alarms(&ev, "actuators", "u_g_ax").clone()
    };
    assert!(alarms("test.csv").is_empty());
    assert!(alarms("strong.csv").is_empty());
    let a = alarms("doubled.csv");
    assert_eq!(a.len(), 1, "{a:?}");
    let (start, end) = span(&a[0]);
    assert!(
        (start - 20.0).abs() <= 2.0 && (end - 30.0).abs() <= 4.0,
        "{a:?}"
    );
    assert!(
        (a[0]["delivered"].as_f64().unwrap() - 0.5).abs() <= 0.1,
        "{a:?}"
    );
    assert_eq!(a[0]["kind"], "gain", "{a:?}");
    let a = alarms("replaced.csv");
    let alarm = one_alarm(&a, (20.0, 30.0), (2.0, 4.0), "other");
    assert!(alarm["explained"].as_f64().unwrap() < 0.5, "{a:?}");
    let ci = delivered_ci(alarm);
    assert!(ci[0] <= 0.0 && 1.0 <= ci[1], "{a:?}");
}

/// A record of `fixtures/meloland-overpass`.
fn meloland(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/meloland-overpass")
        .join(name)
}

/// The Meloland overpass (fixtures/meloland-overpass: a real bridge, the south embankment's
/// transverse motion `ch11` the input, three transverse deck sensors): `fdi design` at its
/// defaults on two earthquakes (2010-05-22, 2016-06-10) gives a detector, and a third
/// (2008-11-20), its outputs as recorded, is monitored:
/// - as recorded: no sensor alarm, and at most one actuator alarm of at most 0.5 s whose
///   delivered fraction's interval covers 1 (one of 0.23 s at 42 s, 1.02 times the
///   threshold);
/// - its input doubled over 20-40 s (half of what the record says reached the bridge): one
///   alarm for the window, delivered 0.5, kind gain (its signature explained 76% of the
///   residual there: the healthy residual of a real structure is a good part of a loss's);
/// - reversed: one alarm, delivered -1, kind reversed;
/// - replaced by the 2016 earthquake's motion: one alarm, little explained, its interval
///   over 0 (the two motions correlate by chance: -0.32, -0.79 to 0.15), kind other.
///
/// What made this work: the delivered-fraction test's windows up to design's bound on the
/// time to detect (2 and 5 s for this 3 Hz bridge: a total failure is seen within 5 s,
/// never within 1 s); the sensor banks that cannot see the input held no alarm back (the
/// bank without the south-span sensor rose to 1.4 times its healthy RMS, under a threshold
/// of 2.1 times); the kind by what the signature leaves; the first search of the scale, over
/// the quiet start of the record, weighed by its spread. The record's tracked scale comes out
/// 1-2% above the design records' (a smaller earthquake: a stiffer bridge), a structure
/// alarm of kind `drift` that this test does not assert either way.
#[test]
fn meloland_design_then_a_changed_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (h1, h2, test) = (
        meloland("Calexico_22May2010.csv"),
        meloland("borregosprings_10jun2016_37374687.csv"),
        meloland("Calexico_20Nov2008.csv"),
    );
    let o = fdi_ok(
        &[
            "design",
            h1.to_str().unwrap(),
            h2.to_str().unwrap(),
            "--inputs",
            "ch11",
            "--outputs",
            "ch05,ch07,ch09",
            "--out",
            "det.json",
        ],
        d,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("2.000 s, 5.000 s"), "{text}");
    // The model simulated from rest reproduces neither healthy record's deck: the output
    // error fitted none of them, and calibration chose the residuals and says why (it kept
    // "output", on a tie of two identical tracked runs, before it counted them).
    let det: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("det.json")).unwrap()).unwrap();
    let drift = &det["drift"];
    assert_eq!(drift["fit"], "residuals", "{drift}");
    assert_eq!(drift["fit_contrast"]["output_fitted"], 0, "{drift}");
    assert!(drift["fit_contrast"].get("output").is_none(), "{drift}");
    assert!(
        drift["fit_contrast"]["residuals"].as_f64().is_some(),
        "{drift}"
    );
    assert!(
        text.contains("fits the frequency scale to the residuals")
            && text.contains("the model's output error fitted none of them"),
        "{text}"
    );
    std::fs::copy(&test, d.join("test.csv")).unwrap();
    let other: Vec<String> = std::fs::read_to_string(&h2)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().to_owned())
        .collect();
    let window = |f: &Vec<String>| (20.0..40.0).contains(&f[0].parse::<f64>().unwrap());
    let input = 1; // ch11, the fixture's second column
    for (name, change) in [("doubled", 2.0), ("reversed", -1.0)] {
        common::rewrite_rows(d, "test.csv", &format!("{name}.csv"), |_, f| {
            if window(f) {
                f[input] = format!("{}", change * f[input].parse::<f64>().unwrap());
            }
        });
    }
    common::rewrite_rows(d, "test.csv", "replaced.csv", |k, f| {
        if window(f) {
            f[input] = other[k].clone();
        }
    });
    let alarms = |record: &str| -> Vec<Value> {
        let ev = common::monitor_events(d, "det.json", record);
        for s in ev["sensors"].as_array().into_iter().flatten() {
            assert_eq!(
                s["alarms"].as_array().map(Vec::len),
                Some(0),
                "{record}: {s}"
            );
        }
        common::event_alarms(&ev, "actuators", "ch11").clone()
    };
    // As recorded: at most one alarm, and a marginal one. The detector design chooses
    // (observer order 23, order 50, contrast 2.0) lights 0.23 s at 42 s, at 1.02 times its
    // threshold, its delivered fraction undetermined (its interval from below 0 to above 1).
    // The design before chose order 70 of observer order 23, one state past the Hankel
    // matrix's numerical rank of 69: a detector of rounding, which lit nothing here but
    // changed with the last bits of the sums (era::Factored now keeps the rank).
    let healthy = alarms("test.csv");
    assert!(healthy.len() <= 1, "{healthy:?}");
    for a in &healthy {
        let (start, end) = (a["start"].as_f64().unwrap(), a["end"].as_f64().unwrap());
        assert!(end - start <= 0.5, "{healthy:?}");
        let ci = delivered_ci(a);
        assert!(ci[0] < 1.0 && 1.0 < ci[1], "{healthy:?}");
    }
    // The first search's scale, over the record's quiet first 4 s: near 1, not at the end
    // of the range (0.95 before it was weighed by its spread).
    fdi_ok(
        &[
            "monitor",
            "det.json",
            "test.csv",
            "--out",
            "r.csv",
            "--structure",
            "scale.csv",
        ],
        d,
    );
    let scale = std::fs::read_to_string(d.join("scale.csv")).unwrap();
    let first: f64 = scale
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert!((0.97..=1.03).contains(&first), "{scale}");
    // The model simulated from rest does not reproduce this bridge's deck (its inputs
    // explain the outputs in part): the output error asked for, the residuals are fitted,
    // and monitor says so.
    let o = fdi_ok(
        &[
            "monitor",
            "det.json",
            "test.csv",
            "--out",
            "r.csv",
            "--drift-fit",
            "output",
            "--events",
            "asked.json",
        ],
        d,
    );
    let ev: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("asked.json")).unwrap()).unwrap();
    assert_eq!(ev["structure"]["fit"], "residuals", "{}", ev["structure"]);
    let said = common::stderr(&o);
    assert!(
        said.contains(
            "the frequency scale was fitted to the residuals, not to the model's output error"
        ),
        "{said}"
    );
    for (record, delivered, tol, kind) in [
        ("doubled.csv", 0.5, 0.1, "gain"),
        ("reversed.csv", -1.0, 0.15, "reversed"),
    ] {
        let a = alarms(record);
        let alarm = one_alarm(&a, (20.0, 40.0), (1.0, 1.0), kind);
        let g = alarm["delivered"].as_f64().unwrap();
        assert!((g - delivered).abs() <= tol, "{record}: {a:?}");
        // The command no stronger than twice the healthy records' strongest 5 s (a fault of
        // half the command doubles it against the structure's motion): not noted.
        let x = alarm["excitation"].as_f64().unwrap();
        assert!(x > 0.5 && x < 2.0, "{record}: {a:?}");
    }
    // Its input silenced over 20-40 s, the bridge still shaking: what the residual then
    // holds has no command behind it. An alarm there is of kind other, the report gives no
    // delivered fraction for it (the estimate divides by nearly nothing: 4e5 "delivered",
    // kind gain, before the floor), and the delivered-fraction series has none while the
    // longest window holds no command.
    common::rewrite_rows(d, "test.csv", "silenced.csv", |_, f| {
        if window(f) {
            f[input] = "0".into();
        }
    });
    let o = fdi_ok(
        &[
            "monitor",
            "det.json",
            "silenced.csv",
            "--out",
            "r.csv",
            "--events",
            "s.json",
            "--delivered",
            "g.csv",
        ],
        d,
    );
    let ev: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("s.json")).unwrap()).unwrap();
    let a = common::event_alarms(&ev, "actuators", "ch11");
    let silent: Vec<&Value> = a
        .iter()
        .filter(|al| {
            al["excitation"]
                .as_f64()
                .is_some_and(monitoring::changes::no_command)
        })
        .collect();
    assert!(!silent.is_empty(), "{a:?}");
    for al in &silent {
        assert_eq!(al["kind"], "other", "{a:?}");
    }
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("no command over it"), "{text}");
    let series = std::fs::read_to_string(d.join("g.csv")).unwrap();
    let quiet: Vec<&str> = series
        .lines()
        .skip(1)
        .filter(|l| {
            let t: f64 = l.split(',').next().unwrap().parse().unwrap();
            (30.0..40.0).contains(&t)
        })
        .collect();
    assert!(!quiet.is_empty());
    for l in &quiet {
        assert!(l.split(',').skip(1).all(str::is_empty), "{l}");
    }
    // Every channel four times as large: the model's error in the residual four times as
    // large too, alarms the actuator cannot be blamed for, each noted as driven beyond the
    // healthy records: over the strong motion (14.8-71 s) 2.7-3.3 times their strongest 5 s;
    // the last alarm, from 71.3 s to the record's end, takes in the weaker tail: 1.5.
    common::rewrite_rows(d, "test.csv", "strong.csv", |_, f| {
        for v in f.iter_mut().skip(1) {
            *v = format!("{}", 4.0 * v.parse::<f64>().unwrap());
        }
    });
    let o = fdi_ok(
        &[
            "monitor",
            "det.json",
            "strong.csv",
            "--out",
            "r.csv",
            "--events",
            "e.json",
        ],
        d,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("excitation: the command's RMS over the alarm"),
        "{text}"
    );
    let ev: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("e.json")).unwrap()).unwrap();
    let a = common::event_alarms(&ev, "actuators", "ch11");
    assert!(!a.is_empty(), "{ev}");
    for alarm in a {
        let x = alarm["excitation"].as_f64().unwrap();
        assert!(x > 1.2, "{a:?}");
    }
    assert!(
        a.iter()
            .filter(|alarm| alarm["excitation"].as_f64().unwrap() >= 2.0)
            .count()
            >= a.len().saturating_sub(1),
        "{a:?}"
    );
    // Replaced, the residual is the difference of two motions, and it ends a second early
    // (38.97 s, where both are weak): no signature to locate the end by.
    let a = alarms("replaced.csv");
    let alarm = one_alarm(&a, (20.0, 40.0), (1.0, 1.5), "other");
    assert!(alarm["explained"].as_f64().unwrap() < 0.6, "{a:?}");
    // Two earthquakes' motions correlate by chance: an estimate off 1, its interval over 0.
    let ci = delivered_ci(alarm);
    assert!(ci[0] <= 0.0 && 0.0 <= ci[1] && ci[1] < 0.5, "{a:?}");
}
