//! Helpers of the identification tests on the Section III system.
#![allow(dead_code)]

use lti::IoRecord;
use sysid::{identify, Identified, IdentifyParams};
use testbeds::{smd, truss};

/// The commanded inputs and the outputs of a simulated record, as channel slices.
pub fn channels(rec: &smd::SimRecord) -> (Vec<&[f64]>, Vec<&[f64]>) {
    (
        rec.commanded.iter().map(Vec::as_slice).collect(),
        rec.outputs.iter().map(Vec::as_slice).collect(),
    )
}

/// Identifies the three-mass system from one simulated record (channels u1..u3, y1..y3).
pub fn identify_smd(rec: &smd::SimRecord, params: &IdentifyParams) -> Identified {
    let (u, y) = channels(rec);
    let names = |p: &str| (1..=3).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
    identify(
        &[IoRecord {
            inputs: &u,
            outputs: &y,
        }],
        smd::DT,
        names("u"),
        names("y"),
        params,
    )
    .unwrap()
}

/// Model order 6, everything else default.
pub fn order6() -> IdentifyParams {
    IdentifyParams {
        order: Some(6),
        ..Default::default()
    }
}

/// Identifies the truss from one simulated record: shakers u1, u2 in, the accelerometers
/// `sensors` (0-based: `a1` is 0) out.
pub fn identify_truss(
    rec: &truss::SimRecord,
    sensors: &[usize],
    params: &IdentifyParams,
) -> Identified {
    let (u, y) = rec.channels(sensors);
    identify(
        &[IoRecord {
            inputs: &u,
            outputs: &y,
        }],
        truss::DT,
        vec!["u1".into(), "u2".into()],
        sensors.iter().map(|k| format!("a{}", k + 1)).collect(),
        params,
    )
    .unwrap()
}
