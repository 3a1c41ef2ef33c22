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
    (mode_field(&m, "damping_ratio"), m)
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
/// so the modes below 15 Hz come from the records decimated to 50 Hz (at 100 Hz alone the
/// sweep realizes no decaying column near the peak) and those above from the records' rate.
#[test]
fn rio_dell_2014_at_the_defaults_takes_its_low_modes_from_the_low_band() {
    let record = "riodell_19oct2014_72330211.csv";
    first_transverse_mode_is_reported(record, 4.125);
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
