//! Sensor faults: what a failed accelerometer (cable, mount, saturation, amplifier) does to
//! its reading over an interval, applied to a simulated record after the structure has
//! responded (the structure does not know; only the measurement is wrong).

use crate::signals;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// What the sensor reads over the interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "value")]
pub enum SensorFaultKind {
    /// This fraction of the true reading (0.3: a loose mount or a wrong amplifier range).
    Gain(f64),
    /// Only noise at the sensor's noise level (a broken cable, a dead amplifier).
    Dead,
    /// The value it read at the start, held (a frozen acquisition channel).
    Stuck,
    /// The true reading plus this constant, in the channel's units.
    Offset(f64),
    /// No value (written as an empty field; NaN in memory).
    Dropout,
    /// The true reading clipped to `[-V, V]` (a sensor or converter out of range).
    Clip(f64),
}

impl SensorFaultKind {
    /// The kind's name: `gain`, `dead`, `stuck`, `offset`, `dropout`.
    pub fn name(&self) -> &'static str {
        match self {
            SensorFaultKind::Gain(_) => "gain",
            SensorFaultKind::Dead => "dead",
            SensorFaultKind::Stuck => "stuck",
            SensorFaultKind::Offset(_) => "offset",
            SensorFaultKind::Dropout => "dropout",
            SensorFaultKind::Clip(_) => "clipped",
        }
    }
}

/// Sensor `sensor` (0-based output) is faulty for `start <= t < end` seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorFault {
    /// 0-based output index.
    pub sensor: usize,
    /// Start time, s, inclusive.
    pub start: f64,
    /// End time, s, exclusive.
    pub end: f64,
    /// What it reads meanwhile.
    pub fault: SensorFaultKind,
}

impl SensorFault {
    /// True when the interval covers time `t`.
    pub fn contains(&self, t: f64) -> bool {
        t >= self.start && t < self.end
    }
}

/// Parses `SENSOR:START-END:KIND[=VALUE]` (`a2:10-20:gain=0.3`, `a2:25-29:dead`,
/// `a3:30-35:stuck`, `a1:5-6:offset=0.2`, `a4:40-41:dropout`) against the output names.
pub fn parse(text: &str, outputs: &[String]) -> Result<SensorFault, String> {
    let form = "expected SENSOR:START-END:KIND with KIND gain=G, dead, stuck, offset=V, clip=V or dropout, e.g. a2:10-20:gain=0.3";
    let spec = crate::faults::Spec::parse(text, form, outputs, "output")?;
    let (sensor, start, end) = (spec.channel, spec.start, spec.end);
    if !(start >= 0.0 && end > start) {
        return Err(format!(
            "{text:?}: the interval must have 0 <= START < END seconds"
        ));
    }
    let Some(kind) = spec.rest else {
        return Err(format!("{text:?}: {form}"));
    };
    let (kind, value) = match kind.split_once('=') {
        Some((k, v)) => (k.trim(), Some(v)),
        None => (kind.trim(), None),
    };
    let fault = match (kind, value) {
        ("gain", Some(v)) => SensorFaultKind::Gain(spec.number(v, "gain")?),
        ("offset", Some(v)) => SensorFaultKind::Offset(spec.number(v, "offset")?),
        ("clip", Some(v)) => {
            let c = spec.number(v, "clip")?;
            if c <= 0.0 {
                return Err(format!("{text:?}: the clip level must be above 0"));
            }
            SensorFaultKind::Clip(c)
        }
        ("dead", None) => SensorFaultKind::Dead,
        ("stuck", None) => SensorFaultKind::Stuck,
        ("dropout", None) => SensorFaultKind::Dropout,
        _ => return Err(format!("{text:?}: {form}")),
    };
    Ok(SensorFault {
        sensor,
        start,
        end,
        fault,
    })
}

/// Applies the faults to measured outputs sampled at `t0 + k dt`: `noise_std[s]` is sensor
/// `s`'s noise level (what a dead sensor reads), `seed` that noise's seed.
pub fn apply(
    outputs: &mut [Vec<f64>],
    faults: &[SensorFault],
    t0: f64,
    dt: f64,
    noise_std: &[f64],
    seed: u64,
) {
    let mut rng = signals::rng(seed ^ 0x5e45_0f4a);
    for f in faults {
        let Some(y) = outputs.get_mut(f.sensor) else {
            continue;
        };
        let mut held: Option<f64> = None;
        let sd = noise_std.get(f.sensor).copied().unwrap_or(0.0).max(0.0);
        let normal = Normal::new(0.0, sd).ok();
        for (k, v) in y.iter_mut().enumerate() {
            if !f.contains(t0 + k as f64 * dt) {
                continue;
            }
            *v = match f.fault {
                SensorFaultKind::Gain(g) => g * *v,
                SensorFaultKind::Offset(c) => *v + c,
                SensorFaultKind::Dead => normal.map_or(0.0, |n| n.sample(&mut rng)),
                SensorFaultKind::Stuck => *held.get_or_insert(*v),
                SensorFaultKind::Dropout => f64::NAN,
                SensorFaultKind::Clip(c) => v.clamp(-c, c),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_each_kind_and_names_what_is_wrong() {
        let names: Vec<String> = ["a1", "a2"].iter().map(|s| s.to_string()).collect();
        let f = parse("a2:10-20:gain=0.3", &names).unwrap();
        assert_eq!(
            (f.sensor, f.start, f.end, f.fault),
            (1, 10.0, 20.0, SensorFaultKind::Gain(0.3))
        );
        assert_eq!(
            parse("a1:1-2:dead", &names).unwrap().fault,
            SensorFaultKind::Dead
        );
        assert_eq!(
            parse("a1:1-2:stuck", &names).unwrap().fault,
            SensorFaultKind::Stuck
        );
        assert_eq!(
            parse("a1:1-2:offset=-0.5", &names).unwrap().fault,
            SensorFaultKind::Offset(-0.5)
        );
        assert_eq!(
            parse("a1:1-2:dropout", &names).unwrap().fault,
            SensorFaultKind::Dropout
        );
        assert!(parse("a3:1-2:dead", &names)
            .unwrap_err()
            .contains("not an output"));
        assert!(parse("a1:2-1:dead", &names)
            .unwrap_err()
            .contains("START < END"));
        assert!(parse("a1:1-2:gain", &names)
            .unwrap_err()
            .contains("expected SENSOR"));
        assert!(parse("a1:1-2", &names)
            .unwrap_err()
            .contains("expected SENSOR"));
    }

    #[test]
    fn applies_each_kind_inside_its_interval_only() {
        let base: Vec<f64> = (0..10).map(|k| k as f64 + 1.0).collect();
        let run = |kind| {
            let mut y = vec![base.clone()];
            let f = SensorFault {
                sensor: 0,
                start: 0.3,
                end: 0.6,
                fault: kind,
            };
            apply(&mut y, &[f], 0.0, 0.1, &[0.0], 1);
            y.remove(0)
        };
        let g = run(SensorFaultKind::Gain(0.5));
        assert_eq!(&g[..3], &base[..3]);
        assert_eq!(&g[3..6], &[2.0, 2.5, 3.0]);
        assert_eq!(&g[6..], &base[6..]);
        assert_eq!(&run(SensorFaultKind::Stuck)[3..6], &[4.0, 4.0, 4.0]);
        assert_eq!(&run(SensorFaultKind::Offset(1.0))[3..6], &[5.0, 6.0, 7.0]);
        assert_eq!(&run(SensorFaultKind::Clip(4.5))[3..6], &[4.0, 4.5, 4.5]);
        assert_eq!(&run(SensorFaultKind::Dead)[3..6], &[0.0, 0.0, 0.0]);
        let d = run(SensorFaultKind::Dropout);
        assert!(d[3..6].iter().all(|v| v.is_nan()) && d[6] == 7.0);
    }
}
