//! One alarm per fault from two tests: the energy test ([`crate::alarm`], the windowed RMS:
//! any fault, including those that are not gains) and, when calibrated, the delivered-fraction
//! test ([`crate::delivered`], the matched filter: gain faults far below the energy test's
//! reach).
//!
//! An actuator's alarm is on from the first of the two tests to come on (its start the
//! earlier of their starts, the delivered-fraction start located by its change point) until
//! both are quiet (an alarm of the energy test alone waits a longest delivered-fraction window
//! more, so that a small loss that the energy test only flickers on is one alarm); its end is
//! the delivered-fraction test's located end, or the energy test's if that came clearly later. With the delivered-fraction test the alarm also carries the estimate over its
//! interval. Without it the alarms are the energy test's, unchanged.

use crate::alarm::AlarmMonitor;
use crate::calibration::Calibration;
use crate::changes::{Alarm, AlarmChange};
use crate::delivered::{Estimate, FractionChange, FractionTest};

#[derive(Debug, Clone, Copy)]
struct Open {
    start: f64,
    peak: f64,
    energy_on: bool,
    energy_end: f64,
    fraction_on: bool,
    fraction_end: f64,
    /// Samples since both tests went quiet.
    quiet: usize,
    /// `(sum e s, sum s^2, sum e^2)` from the start to the last sample, and their count.
    sums: (f64, f64, f64),
    samples: usize,
    /// The same from `p` samples after the start, where the residual's whole history lies
    /// inside the fault and `e = (1 - g) s` holds exactly; `skip` samples are still to pass.
    inner: (f64, f64, f64),
    inner_samples: usize,
    skip: usize,
}

fn add(a: (f64, f64, f64), b: (f64, f64, f64)) -> (f64, f64, f64) {
    (a.0 + b.0, a.1 + b.1, a.2 + b.2)
}

fn sub(a: (f64, f64, f64), b: (f64, f64, f64)) -> (f64, f64, f64) {
    (a.0 - b.0, a.1 - b.1, (a.2 - b.2).max(0.0))
}

/// The alarm with the delivered-fraction estimate over its interval, if there is one.
fn with_estimate(mut alarm: Alarm, est: Option<Estimate>) -> Alarm {
    if let Some(est) = est {
        alarm.delivered = Some(est.delivered);
        alarm.delivered_ci = Some(est.ci);
        alarm.explained = Some(est.explained);
        alarm.kind = Some(crate::changes::FaultKind::of(est.delivered, est.explained));
    }
    alarm
}

/// Actuator `i`'s alarm `open` ended at `end`, `after` samples before the last push, with the
/// estimate over its interval (horizon `p`).
fn ended(
    open: &Open,
    fraction: &FractionTest,
    i: usize,
    end: f64,
    after: usize,
    p: usize,
) -> Alarm {
    let after = after.min(open.samples);
    // The residual goes quiet `p` samples after the fault ends (its history still holds
    // faulty samples until then): drop those too.
    let inner_after = (after + p).min(open.inner_samples);
    let (sums, len) = if open.inner_samples > inner_after {
        // The samples whose whole history lies inside the fault.
        let tail = fraction.newest(i, inner_after);
        (sub(open.inner, tail), open.inner_samples - inner_after)
    } else {
        // An interval shorter than the horizon: all of it.
        let tail = fraction.newest(i, after);
        (sub(open.sums, tail), open.samples - after)
    };
    with_estimate(
        Alarm::new(open.start, Some(end), open.peak),
        fraction.interval(i, sums, len),
    )
}

/// The alarm decisions of every actuator, sample by sample.
#[derive(Debug, Clone)]
pub(crate) struct Decisions {
    dt: f64,
    horizon: usize,
    /// How late the energy test's end can be: its window and horizon, s.
    energy_lag: f64,
    energy: AlarmMonitor,
    fraction: Option<FractionTest>,
    fchanges: Vec<Option<FractionChange>>,
    echanges: Vec<AlarmChange>,
    open: Vec<Option<Open>>,
    changes: Vec<AlarmChange>,
}

impl Decisions {
    /// The decisions for a detector of horizon `horizon` sampled at `dt`.
    pub(crate) fn new(cal: &Calibration, dt: f64, horizon: usize) -> Self {
        let r = cal.actuators.len();
        // History for the interval sums: an alarm ends at most the energy hold plus the
        // linger after its end.
        let fraction = cal
            .delivered
            .as_ref()
            .map(|d| FractionTest::new(d, cal.release, cal.hold + horizon + 2));
        Self {
            dt,
            horizon,
            energy_lag: (cal.window + horizon) as f64 * dt,
            energy: AlarmMonitor::new(cal),
            fraction,
            fchanges: vec![None; r],
            echanges: Vec::with_capacity(2 * r),
            open: vec![None; r],
            changes: Vec::with_capacity(2 * r),
        }
    }

    /// The windowed RMS of each actuator after the last push.
    pub(crate) fn levels(&self) -> &[f64] {
        self.energy.levels()
    }

    /// See [`AlarmMonitor::set_threshold_factors`].
    pub(crate) fn set_threshold_factors(&mut self, factors: &[f64]) {
        self.energy.set_threshold_factors(factors);
    }

    /// The current delivered-fraction estimate of actuator `i` (longest full window).
    pub(crate) fn current(&self, i: usize) -> Option<Estimate> {
        self.fraction.as_ref().and_then(|f| f.current(i))
    }

    /// Whether actuator `i`'s alarm is on after the last push.
    pub(crate) fn on(&self, i: usize) -> bool {
        match &self.fraction {
            None => self.energy.on()[i],
            Some(_) => self.open[i].is_some(),
        }
    }

    /// The changes of the last push.
    pub(crate) fn changes(&self) -> &[AlarmChange] {
        &self.changes
    }

    /// Pushes one sample (time `t`, residuals `e`, signatures `s`).
    pub(crate) fn push(&mut self, t: f64, e: &[f64], s: &[f64]) {
        self.changes.clear();
        let Some(fraction) = self.fraction.as_mut() else {
            // The energy test alone: its alarms as they are.
            let changes = self.energy.push(t, e);
            self.changes.extend_from_slice(changes);
            return;
        };
        fraction.push(e, s, &mut self.fchanges);
        self.echanges.clear();
        self.echanges.extend_from_slice(self.energy.push(t, e));
        let energy = &self.echanges;
        let levels = self.energy.levels();
        let linger = fraction.longest();
        let dt = self.dt;
        for i in 0..self.open.len() {
            let mut energy_on = None;
            let mut energy_off = None;
            for c in energy {
                match *c {
                    AlarmChange::On { actuator, t, .. } if actuator == i => energy_on = Some(t),
                    AlarmChange::Off { actuator, alarm } if actuator == i => energy_off = alarm.end,
                    _ => {}
                }
            }
            let frac = self.fchanges[i];
            let fraction_start = match frac {
                Some(FractionChange::On { back }) => Some((t - back as f64 * dt, back)),
                _ => None,
            };
            let fraction_end = match frac {
                Some(FractionChange::Off { back }) => Some(t - back as f64 * dt),
                _ => None,
            };
            match self.open[i].as_mut() {
                None => {
                    if energy_on.is_none() && fraction_start.is_none() {
                        continue;
                    }
                    // The start, and the sums from it to this sample from the history.
                    let (start, back) = match (energy_on, fraction_start) {
                        (Some(te), Some((tf, back))) if tf < te => (tf, back),
                        (Some(te), _) => (te, 0),
                        (None, Some((tf, back))) => (tf, back),
                        (None, None) => unreachable!("one of them came on"),
                    };
                    let n = back + 1;
                    let sums = fraction.newest(i, n);
                    let p = self.horizon;
                    let inner_samples = n.saturating_sub(p);
                    self.open[i] = Some(Open {
                        inner: fraction.newest(i, inner_samples),
                        inner_samples,
                        skip: p.saturating_sub(n),
                        start,
                        peak: levels[i],
                        energy_on: energy_on.is_some(),
                        energy_end: f64::NEG_INFINITY,
                        fraction_on: fraction_start.is_some(),
                        fraction_end: f64::NEG_INFINITY,
                        quiet: 0,
                        sums,
                        samples: n,
                    });
                    self.changes.push(AlarmChange::On {
                        actuator: i,
                        t: start,
                        level: levels[i],
                    });
                }
                Some(open) => {
                    let products = (e[i] * s[i], s[i] * s[i], e[i] * e[i]);
                    open.sums = add(open.sums, products);
                    open.samples += 1;
                    if open.skip > 0 {
                        open.skip -= 1;
                    } else {
                        open.inner = add(open.inner, products);
                        open.inner_samples += 1;
                    }
                    open.peak = open.peak.max(levels[i]);
                    if energy_on.is_some() {
                        open.energy_on = true;
                    }
                    if let Some((tf, _)) = fraction_start {
                        open.fraction_on = true;
                        open.start = open.start.min(tf);
                    }
                    if let Some(end) = energy_off {
                        open.energy_on = false;
                        open.energy_end = open.energy_end.max(end);
                    }
                    if let Some(end) = fraction_end {
                        open.fraction_on = false;
                        open.fraction_end = open.fraction_end.max(end);
                    }
                    if open.energy_on || open.fraction_on {
                        open.quiet = 0;
                        continue;
                    }
                    // An alarm of the energy test alone may be a small gain fault that the
                    // fraction test has not confirmed yet: wait a longest window for it.
                    open.quiet += 1;
                    let fired = open.fraction_end > f64::NEG_INFINITY;
                    if !fired && open.quiet < linger {
                        continue;
                    }
                    // Both quiet for the longest window. The located end of the fraction
                    // test is the sharper one (the energy test's lags by up to its window):
                    // it is the end unless the energy test went on clearly longer, at
                    // something that was not a gain.
                    let end = if fired && open.energy_end <= open.fraction_end + self.energy_lag {
                        open.fraction_end
                    } else {
                        open.energy_end.max(open.fraction_end)
                    }
                    .max(open.start);
                    let after = ((t - end) / dt).round().max(0.0) as usize;
                    let alarm = ended(open, fraction, i, end, after, self.horizon);
                    self.open[i] = None;
                    self.changes.push(AlarmChange::Off { actuator: i, alarm });
                }
            }
        }
    }

    /// Starts actuator `i`'s alarm under way again `back` samples before the last push (its
    /// sums from the history, its end and quiet count reset), so that what came before is not
    /// in its estimate; returns the new start, `None` without a delivered-fraction test or an
    /// alarm on.
    pub(crate) fn restart(&mut self, i: usize, t: f64, back: usize) -> Option<f64> {
        let fraction = self.fraction.as_ref()?;
        let open = self.open[i].as_mut()?;
        let n = back + 1;
        let p = self.horizon;
        let inner_samples = n.saturating_sub(p);
        let start = (t - back as f64 * self.dt).max(open.start);
        open.start = start;
        open.sums = fraction.newest(i, n);
        open.samples = n;
        open.inner = fraction.newest(i, inner_samples);
        open.inner_samples = inner_samples;
        open.skip = p.saturating_sub(n);
        Some(start)
    }

    /// Ends actuator `i`'s alarm under way `back` samples before the last push (`t`), with
    /// its estimate over its interval to there, and starts it again from there (see
    /// [`Decisions::restart`]): the end of a fault inside a stretch the residual stays lit.
    /// `None` without a delivered-fraction test or an alarm on.
    pub(crate) fn split(&mut self, i: usize, t: f64, back: usize) -> Option<Alarm> {
        let fraction = self.fraction.as_ref()?;
        let open = self.open[i]?;
        let end = (t - back as f64 * self.dt).max(open.start);
        let alarm = ended(&open, fraction, i, end, back, self.horizon);
        self.restart(i, t, back);
        Some(alarm)
    }

    /// The alarms still on (end `None`), per actuator, with their estimate so far.
    pub(crate) fn open_alarms(&self) -> Vec<Option<Alarm>> {
        let Some(fraction) = &self.fraction else {
            return self.energy.open_alarms();
        };
        self.open
            .iter()
            .enumerate()
            .map(|(i, o)| {
                o.map(|open| {
                    let (sums, len) = if open.inner_samples > 0 {
                        (open.inner, open.inner_samples)
                    } else {
                        (open.sums, open.samples)
                    };
                    with_estimate(
                        Alarm::new(open.start, None, open.peak),
                        fraction.interval(i, sums, len),
                    )
                })
            })
            .collect()
    }
}
