//! Actuator failure intervals.
//!
//! A failed actuator applies a fraction `g` of its command while its commanded input goes on:
//! the record holds the commanded input `ubar_i`, the structure responds to `u_i = g ubar_i`,
//! and the actuator error is `z_i = (g - 1) ubar_i` over the interval. `g = 0` (no force, as
//! in the paper's truss experiment where shakers are switched off) is the paper's failure.

use serde::{Deserialize, Serialize};

/// Actuator `actuator` (0-based) delivers the fraction `delivered` of its command for
/// `start <= t < end` seconds: 0 is off (the paper's failure), 0.5 half the force, -1 wired
/// backwards.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaultInterval {
    /// 0-based actuator (input) index.
    pub actuator: usize,
    /// Start time, seconds, inclusive.
    pub start: f64,
    /// End time, seconds, exclusive.
    pub end: f64,
    /// Fraction of the command applied over the interval (0: off).
    #[serde(default)]
    pub delivered: f64,
}

impl FaultInterval {
    /// Actuator `actuator` off over `[start, end)`.
    pub fn off(actuator: usize, start: f64, end: f64) -> Self {
        Self {
            actuator,
            start,
            end,
            delivered: 0.0,
        }
    }

    /// True when the interval covers time `t`.
    pub fn contains(&self, t: f64) -> bool {
        t >= self.start && t < self.end
    }
}

/// Parses a fault written `INPUT:START-END[:FRACTION]` (`u1:10-20:0.5`; no fraction: off)
/// against the test bed's input names; the error says what is wrong with `text`.
pub fn parse(text: &str, inputs: &[String]) -> Result<FaultInterval, String> {
    let form = "expected INPUT:START-END[:FRACTION], e.g. u1:10-20:0.5";
    let spec = Spec::parse(text, form, inputs, "input")?;
    let delivered = match spec.rest {
        Some(f) => spec.number(f, "fraction")?,
        None => 0.0,
    };
    FaultInterval {
        actuator: spec.channel,
        start: spec.start,
        end: spec.end,
        delivered,
    }
    .checked()
    .map_err(|why| format!("{text:?}: {why}"))
}

/// The common part of a fault written `NAME:START-END[:REST]`.
pub(crate) struct Spec<'a> {
    text: &'a str,
    form: &'a str,
    /// Index of `NAME` among the channel names.
    pub channel: usize,
    /// Start, s.
    pub start: f64,
    /// End, s.
    pub end: f64,
    /// What follows the interval.
    pub rest: Option<&'a str>,
}

impl<'a> Spec<'a> {
    /// Parses `text` against `names` (channels of kind `what`); `form` says the syntax.
    pub(crate) fn parse(
        text: &'a str,
        form: &'a str,
        names: &[String],
        what: &str,
    ) -> Result<Self, String> {
        let mut parts = text.splitn(3, ':');
        let (Some(name), Some(span)) = (parts.next(), parts.next()) else {
            return Err(format!("{text:?}: {form}"));
        };
        let Some(channel) = names.iter().position(|n| n == name.trim()) else {
            return Err(format!(
                "{text:?}: {name:?} is not an {what} of this test bed ({})",
                names.join(", ")
            ));
        };
        let Some((a, b)) = span.split_once('-') else {
            return Err(format!("{text:?}: {form}"));
        };
        let mut spec = Spec {
            text,
            form,
            channel,
            start: 0.0,
            end: 0.0,
            rest: parts.next(),
        };
        spec.start = spec.number(a, "start")?;
        spec.end = spec.number(b, "end")?;
        Ok(spec)
    }

    /// A finite number from `v`, or an error naming it `what`.
    pub(crate) fn number(&self, v: &str, what: &str) -> Result<f64, String> {
        match v.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(format!(
                "{:?}: {what} {v:?} is not a finite number ({})",
                self.text, self.form
            )),
        }
    }
}

impl FaultInterval {
    /// The interval itself if it is one a simulation can apply: finite, `0 <= start < end`.
    pub fn checked(self) -> Result<Self, String> {
        if !(self.start.is_finite() && self.end.is_finite() && self.delivered.is_finite()) {
            return Err("the start, end and fraction must be finite numbers".into());
        }
        if !(self.start >= 0.0 && self.end > self.start) {
            return Err("the interval must have 0 <= START < END seconds".into());
        }
        Ok(self)
    }
}

/// The inputs the structure really receives: the commanded ones, scaled by `delivered` on
/// each actuator while one of its intervals covers the sample time `t0 + k dt`.
pub fn applied_inputs(
    commanded: &[Vec<f64>],
    faults: &[FaultInterval],
    t0: f64,
    dt: f64,
) -> Vec<Vec<f64>> {
    let mut applied = commanded.to_vec();
    for f in faults {
        if let Some(u) = applied.get_mut(f.actuator) {
            for (k, v) in u.iter_mut().enumerate() {
                if f.contains(t0 + k as f64 * dt) {
                    *v *= f.delivered;
                }
            }
        }
    }
    applied
}

/// How well a residual separates an actuator's failure intervals from its healthy running.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Separation {
    /// RMS of the residual over the samples whose whole window lies inside a failure interval
    /// of the actuator.
    pub rms_failed: f64,
    /// Largest `|residual|` over the samples whose window touches none of its intervals.
    pub max_healthy: f64,
    /// RMS over those healthy samples.
    pub rms_healthy: f64,
    /// `rms_failed / max_healthy` (infinite when `max_healthy` is 0).
    pub ratio: f64,
    /// Samples in each class.
    pub failed_samples: usize,
    /// Samples in each class.
    pub healthy_samples: usize,
}

/// The separation of actuator `actuator`'s residual `e` (sample `k` at time `time[k]`): a
/// residual at `t` depends on the actuator's errors over `[t - window, t]`, so a sample
/// counts as failed when that window lies inside one of its intervals and as healthy when
/// the window touches none of them; samples in between (the edges) are in neither class.
pub fn separation(
    e: &[f64],
    time: &[f64],
    faults: &[FaultInterval],
    actuator: usize,
    window: f64,
) -> Separation {
    let mine: Vec<&FaultInterval> = faults.iter().filter(|f| f.actuator == actuator).collect();
    let (mut sf, mut nf, mut sh, mut nh, mut mh) = (0.0, 0usize, 0.0, 0usize, 0.0f64);
    for (&t, &v) in time.iter().zip(e) {
        let (lo, hi) = (t - window, t);
        if mine.iter().any(|f| lo >= f.start && hi < f.end) {
            sf += v * v;
            nf += 1;
        } else if !mine.iter().any(|f| hi >= f.start && lo < f.end) {
            sh += v * v;
            nh += 1;
            mh = mh.max(v.abs());
        }
    }
    let rms = |s: f64, n: usize| if n > 0 { (s / n as f64).sqrt() } else { 0.0 };
    let rms_failed = rms(sf, nf);
    Separation {
        rms_failed,
        max_healthy: mh,
        rms_healthy: rms(sh, nh),
        ratio: if mh > 0.0 {
            rms_failed / mh
        } else {
            f64::INFINITY
        },
        failed_samples: nf,
        healthy_samples: nh,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separation_classifies_by_window() {
        let time: Vec<f64> = (0..100).map(|k| k as f64 * 0.1).collect();
        let e: Vec<f64> = time
            .iter()
            .map(|&t| if (3.0..6.0).contains(&t) { 10.0 } else { 0.5 })
            .collect();
        let f = [FaultInterval::off(0, 3.0, 6.0)];
        let s = separation(&e, &time, &f, 0, 0.5);
        assert_eq!(s.rms_failed, 10.0);
        assert_eq!(s.max_healthy, 0.5);
        assert_eq!(s.ratio, 20.0);
        // Windows ending in [3.0, 3.5) start before the interval: neither class.
        assert_eq!(s.failed_samples, 25);
        assert!(s.healthy_samples < 100 - 25);
        // Another actuator's interval does not count.
        assert_eq!(separation(&e, &time, &f, 1, 0.5).failed_samples, 0);
    }

    #[test]
    fn zeroes_only_the_failed_actuator_inside_its_interval() {
        let cmd = vec![vec![1.0; 10], vec![2.0; 10]];
        let f = [FaultInterval::off(1, 0.3, 0.6)];
        let u = applied_inputs(&cmd, &f, 0.0, 0.1);
        assert_eq!(u[0], cmd[0]);
        assert_eq!(u[1], vec![2.0, 2.0, 2.0, 0.0, 0.0, 0.0, 2.0, 2.0, 2.0, 2.0]);
    }

    #[test]
    fn parses_the_cli_form_and_names_what_is_wrong() {
        let names = vec!["u1".to_string(), "u2".to_string()];
        let f = parse("u2:10-20:0.5", &names).unwrap();
        assert_eq!(
            (f.actuator, f.start, f.end, f.delivered),
            (1, 10.0, 20.0, 0.5)
        );
        assert_eq!(parse("u1:1.5-2", &names).unwrap().delivered, 0.0);
        assert!(parse("u3:1-2", &names)
            .unwrap_err()
            .contains("not an input"));
        assert!(parse("u1:2-1", &names).unwrap_err().contains("START < END"));
        assert!(parse("u1:1-x", &names)
            .unwrap_err()
            .contains("not a finite number"));
        assert!(parse("u1", &names).unwrap_err().contains("expected INPUT"));
    }
}
