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
use crate::segment::Trail;
use std::collections::VecDeque;

/// The interval sums of an alarm from its start.
#[derive(Debug, Clone, Copy)]
struct Acc {
    start: f64,
    /// `(sum e s, sum s^2, sum e^2)` from the start to the last sample, and their count.
    sums: (f64, f64, f64),
    samples: usize,
    /// The same from `p` samples after the start, where the residual's whole history lies
    /// inside the fault and `e = (1 - g) s` holds exactly; `skip` samples are still to pass.
    inner: (f64, f64, f64),
    inner_samples: usize,
    skip: usize,
}

impl Acc {
    /// From `start`, the newest `n` samples of actuator `i`'s history (horizon `p`).
    fn from_history(fraction: &FractionTest, i: usize, start: f64, n: usize, p: usize) -> Self {
        let inner_samples = n.saturating_sub(p);
        Self {
            start,
            sums: fraction.newest(i, n),
            samples: n,
            inner: fraction.newest(i, inner_samples),
            inner_samples,
            skip: p.saturating_sub(n),
        }
    }

    fn push(&mut self, products: (f64, f64, f64)) {
        self.sums = add(self.sums, products);
        self.samples += 1;
        if self.skip > 0 {
            self.skip -= 1;
        } else {
            self.inner = add(self.inner, products);
            self.inner_samples += 1;
        }
    }

    /// The sums the estimate so far is taken over, and their count.
    fn so_far(&self) -> ((f64, f64, f64), usize) {
        if self.inner_samples > 0 {
            (self.inner, self.inner_samples)
        } else {
            (self.sums, self.samples)
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Open {
    acc: Acc,
    /// While a structure change is open ([`Decisions::set_structural`]): the sums from the
    /// delivered-fraction test's located start, where the energy test opened the alarm
    /// earlier on a stretch the actuator's own estimate says it delivered its command.
    located: Option<Acc>,
    peak: f64,
    energy_on: bool,
    energy_end: f64,
    fraction_on: bool,
    fraction_end: f64,
    /// Samples since both tests went quiet.
    quiet: usize,
    /// While a structure change is open: the alarm as it would end at the delivered-fraction
    /// test's last located end, from the located start if any, with its estimate to there
    /// (what lies around it, lit by the energy test alone, is the structure's).
    at_fraction_end: Option<Alarm>,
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
        alarm.kind = Some(crate::changes::FaultKind::of_estimate(
            est.delivered,
            est.explained,
            est.misfit,
            est.excitation,
        ));
        alarm.excitation = est.excitation;
    }
    alarm
}

/// Actuator `i`'s alarm `open` ended at `end`, `after` samples before the last push, with the
/// estimate over its interval (horizon `p`).
fn ended(
    open: &Acc,
    peak: f64,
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
        Alarm::new(open.start, Some(end), peak),
        fraction.interval(i, sums, len),
    )
}

/// Whether an alarm's estimate says the actuator lost (or reversed) part of its command
/// ([`crate::local_change::is_loss`]). A stretch of a few samples the test located inside a
/// lit one (4% off 1 over 10 ms on the truss damaged beside shaker 1) is not trimmed to.
fn is_loss(alarm: &Alarm) -> bool {
    crate::local_change::alarm_is_loss(alarm).unwrap_or(false)
}

/// The sums from the delivered-fraction test's located start `start`, `back` samples before
/// the last push, if the stretch of `open` before it says the actuator delivered its command
/// there (the estimate within [`crate::local_change::DELIVERED_TOL`] of 1 or its interval
/// covering 1, the signature explaining under [`crate::changes::GAIN_EXPLAINED`]): that
/// stretch was lit by the structure change ([`Decisions::set_structural`]).
fn located(
    open: &Acc,
    fraction: &FractionTest,
    i: usize,
    start: f64,
    back: usize,
    p: usize,
) -> Option<Acc> {
    let n = back + 1;
    if n >= open.samples {
        return None;
    }
    let before = sub(open.sums, fraction.newest(i, n));
    let est = fraction.interval(i, before, open.samples - n);
    let probe = with_estimate(Alarm::new(open.start, None, 0.0), est);
    crate::local_change::unexplained(&probe).then(|| Acc::from_history(fraction, i, start, n, p))
}

/// Actuator `i`'s newest `back + 1` samples' products, oldest first.
fn trail_from(fraction: &FractionTest, i: usize, back: usize) -> Trail {
    let mut trail = Trail::new();
    for k in (0..=back).rev() {
        trail.push(fraction.products(i, k));
    }
    trail
}

/// The alarm over the stretch of its trail (sample `k` at `time(k)`) that one loss explains
/// best ([`crate::segment`]), sized on it (the samples whose whole history of horizon `p`
/// lies inside it), if that is a loss; with `edges`, only if what the alarm holds before and
/// after it is at most that many samples (before, after) and says the actuator delivered its
/// command there (no loss, or too short to say).
#[allow(clippy::too_many_arguments)]
fn best_stretch(
    trail: &Trail,
    time: impl Fn(usize) -> f64,
    fraction: &FractionTest,
    i: usize,
    peak: f64,
    p: usize,
    edges: Option<(usize, usize)>,
) -> Option<Alarm> {
    let t0 = time(0);
    let n = trail.samples();
    let (a, b) = trail.best(n, fraction.bias(i))?;
    let (lo, hi) = if b > a + 2 * p {
        (a + p, b - p)
    } else {
        (a, b)
    };
    let est = fraction.interval(i, trail.sums(lo, hi), hi - lo);
    let alarm = with_estimate(Alarm::new(time(a), Some(time(b)), peak), est);
    let delivered = |from: usize, to: usize, most: usize| {
        to <= from
            || to - from <= most
                && !is_loss(&with_estimate(
                    Alarm::new(t0, None, peak),
                    fraction.interval(i, trail.sums(from, to), to - from),
                ))
    };
    let edges_delivered =
        edges.is_none_or(|(before, after)| delivered(0, a, before) && delivered(b, n, after));
    (is_loss(&alarm) && edges_delivered).then_some(alarm)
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
    /// Per actuator, the products of its open alarm's samples and the first one's time.
    trails: Vec<(f64, Trail)>,
    /// Per actuator, the end of its last alarm, s: a new one starts after it.
    last_end: Vec<f64>,
    changes: Vec<AlarmChange>,
    /// Whether a structure alarm of kind `change` is open ([`Decisions::set_structural`]).
    structural: bool,
    /// The times of the last samples pushed, newest last (as many as the fraction test's
    /// history holds): an alarm's start or end found samples back is that sample's time,
    /// not the push's time less so many steps (which printed `end=20.019000000000002`).
    times: VecDeque<f64>,
}

/// The time of the sample `back` pushes before the last (at `t`): from `times` where it
/// reaches, else `t` less `back` steps of `dt`.
fn time_back(times: &VecDeque<f64>, t: f64, back: usize, dt: f64) -> f64 {
    match times.len().checked_sub(back + 1) {
        Some(k) => times[k],
        None => t - back as f64 * dt,
    }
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
            trails: vec![(0.0, Trail::new()); r],
            last_end: vec![f64::NEG_INFINITY; r],
            changes: Vec::with_capacity(2 * r),
            structural: false,
            times: VecDeque::new(),
        }
    }

    /// Whether a structure alarm of kind `change` is open, or closed within its linger
    /// (method.md section 9): the residuals are then lit by something no signature
    /// explains, and an alarm's stretches that the energy test alone holds, before the
    /// delivered-fraction test's located start (where the actuator's own estimate says it
    /// delivers its command) and after its located end, are the structure's, not the
    /// actuator's fault: the alarm is trimmed to the located interval, and its estimate
    /// taken over that.
    pub(crate) fn set_structural(&mut self, on: bool) {
        self.structural = on;
    }

    /// Starts actuator `i`'s delivered-fraction baseline from what its alarm under way
    /// holds, `sum e s / sum s^2` over it: a structure change's part of the residual that
    /// follows the applied force ([`crate::delivered::FractionTest::rebase`]), refined by
    /// [`Decisions::update_baselines`]. Returns it; `None` without a delivered-fraction test,
    /// an alarm on or signature energy.
    pub(crate) fn rebase(&mut self, i: usize) -> Option<f64> {
        let fraction = self.fraction.as_mut()?;
        let (es, ss, _) = self.open[i].as_ref()?.acc.sums;
        fraction.rebase(i, Some((es, ss)))
    }

    /// Adds the last sample to the baseline of each actuator that has one and whose residual
    /// is the change's there (no alarm of its own under way: its decision off, or
    /// `absorbed(i)`, its alarm taken into the change), and measures it against the baseline
    /// so far. One second's estimate of what a local change
    /// adds moves with the excitation's spectrum (the truss with member 12 at 60%, shaker 2:
    /// 0.83-0.95 by 1 s windows); the whole change's is steadier.
    pub(crate) fn update_baselines(&mut self, absorbed: impl Fn(usize) -> bool) {
        let Some(fraction) = self.fraction.as_mut() else {
            return;
        };
        for i in 0..self.open.len() {
            if fraction.has_baseline(i) && (self.open[i].is_none() || absorbed(i)) {
                fraction.extend_baseline(i);
            }
        }
    }

    /// Every actuator's delivered-fraction baseline the calibrated one again (the change
    /// that set them is over).
    pub(crate) fn clear_baselines(&mut self) {
        if let Some(fraction) = self.fraction.as_mut() {
            for i in 0..self.open.len() {
                fraction.rebase(i, None);
            }
        }
    }

    /// The windowed RMS of each actuator after the last push.
    pub(crate) fn levels(&self) -> &[f64] {
        self.energy.levels()
    }

    /// See [`AlarmMonitor::set_threshold_factors`].
    ///
    /// The delivered-fraction test's estimate takes the same factors on the residual's
    /// RMS: on the truss's identification structure, with thresholds learnt 1.5% stiffer
    /// (a2, a3, 2% noise), the energy test's alone left that test 1.2-1.6 times more
    /// sensitive than calibrated, and it raised an alarm of 0.1-0.5 s, delivered 0.98-0.99,
    /// on 3 healthy runs of 12 (none on 30 with them).
    pub(crate) fn set_threshold_factors(&mut self, factors: &[f64]) {
        self.energy.set_threshold_factors(factors);
        if let Some(f) = self.fraction.as_mut() {
            f.set_factors(factors);
        }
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

    /// Whether actuator `i`'s tests are lit after the last push (its alarm on and not only
    /// waiting for both to stay quiet).
    pub(crate) fn lit(&self, i: usize) -> bool {
        match &self.fraction {
            None => self.energy.on()[i],
            Some(_) => self.open[i].is_some_and(|o| o.energy_on || o.fraction_on),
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
        if self.times.len() > fraction.capacity() {
            self.times.pop_front();
        }
        self.times.push_back(t);
        let times = &self.times;
        self.echanges.clear();
        self.echanges.extend_from_slice(self.energy.push(t, e));
        let energy = &self.echanges;
        let levels = self.energy.levels();
        let linger = fraction.longest();
        let linger_s = linger as f64 * self.dt;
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
                Some(FractionChange::On { back }) => Some((time_back(times, t, back, dt), back)),
                _ => None,
            };
            let fraction_end = match frac {
                Some(FractionChange::Off { back }) => Some(time_back(times, t, back, dt)),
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
                    // Not back into the actuator's last alarm: the fraction test's onset
                    // search may find that loss's tail (the truss with a bay-1 longeron,
                    // member 53, at 70%, four sensors: shaker 2's alarm 30.01-40.01 s and a
                    // second from 39.64 s, lit again at 41.6 s inside a `change`).
                    let (start, back) = if start < self.last_end[i] {
                        let back =
                            (((t - self.last_end[i]) / dt).floor().max(0.0) as usize).min(back);
                        (time_back(times, t, back, dt), back)
                    } else {
                        (start, back)
                    };
                    self.open[i] = Some(Open {
                        acc: Acc::from_history(fraction, i, start, back + 1, self.horizon),
                        located: None,
                        peak: levels[i],
                        energy_on: energy_on.is_some(),
                        energy_end: f64::NEG_INFINITY,
                        fraction_on: fraction_start.is_some(),
                        fraction_end: f64::NEG_INFINITY,
                        quiet: 0,
                        at_fraction_end: None,
                    });
                    self.trails[i] = (time_back(times, t, back, dt), trail_from(fraction, i, back));
                    self.changes.push(AlarmChange::On {
                        actuator: i,
                        t: start,
                        level: levels[i],
                    });
                }
                Some(open) => {
                    let products = (e[i] * s[i], s[i] * s[i], e[i] * e[i]);
                    open.acc.push(products);
                    self.trails[i].1.push([products.0, products.1, products.2]);
                    if let Some(l) = open.located.as_mut() {
                        l.push(products);
                    }
                    open.peak = open.peak.max(levels[i]);
                    if energy_on.is_some() {
                        open.energy_on = true;
                    }
                    if let Some((tf, back)) = fraction_start {
                        let first = !open.fraction_on && open.fraction_end == f64::NEG_INFINITY;
                        if self.structural && first && tf > open.acc.start {
                            open.located = located(&open.acc, fraction, i, tf, back, self.horizon);
                        }
                        open.fraction_on = true;
                        open.acc.start = open.acc.start.min(tf.max(self.last_end[i]));
                        open.at_fraction_end = None;
                    }
                    if let Some(end) = energy_off {
                        open.energy_on = false;
                        open.energy_end = open.energy_end.max(end);
                    }
                    if let Some(end) = fraction_end {
                        open.fraction_on = false;
                        open.fraction_end = open.fraction_end.max(end);
                        // Only an end inside the interval the sums hold.
                        let back = ((t - end) / dt).round().max(0.0) as usize;
                        open.at_fraction_end = None;
                        let from = open.located.as_ref().unwrap_or(&open.acc);
                        if end > from.start && back < from.samples {
                            let at = ended(from, open.peak, fraction, i, end, back, self.horizon);
                            open.at_fraction_end = at.delivered.is_some().then_some(at);
                        }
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
                    .max(open.acc.start);
                    let after = ((t - end) / dt).round().max(0.0) as usize;
                    // A tail of the energy test at most a longest window past the lag, after
                    // a located loss: the structure ringing out of the fault through a model
                    // that decouples less than exactly (the truss 2% softer than identified,
                    // its shaker off over 30-40 s: lit to 40.87 s, and the estimate over the
                    // whole 0.071 for 0).
                    let ringing = open.energy_end <= open.fraction_end + self.energy_lag + linger_s;
                    let (t0, trail) = &self.trails[i];
                    // Without a change, only edges of the ringing's length (the same span in
                    // samples): a residual lit longer around a loss is the actuator's fault
                    // going on as something else.
                    let ring = (self.energy_lag / dt) as usize + linger;
                    let edges = (!self.structural).then_some((ring, after + ring));
                    // Trail sample `k`'s time: the pushes' own where they are kept (the
                    // newest is this one's).
                    let n = trail.samples();
                    let time = |k: usize| match (k, n.checked_sub(k + 1)) {
                        (0, _) => *t0,
                        (_, Some(back)) if back < times.len() => time_back(times, t, back, dt),
                        _ => *t0 + k as f64 * dt,
                    };
                    let stretch = fired
                        .then(|| {
                            best_stretch(trail, time, fraction, i, open.peak, self.horizon, edges)
                        })
                        .flatten();
                    let alarm = match (stretch, open.at_fraction_end) {
                        // The stretch one loss explains best. The residual follows the
                        // signature fully only a horizon into the fault: a start the tests
                        // located less than that before the stretch is the fault's.
                        (Some(st), _) => {
                            let lead = self.horizon as f64 * dt;
                            let start = if st.start - open.acc.start <= lead {
                                open.acc.start.min(st.start)
                            } else {
                                st.start
                            };
                            Alarm { start, ..st }
                        }
                        // A change open: the energy test's tail is the structure's, where
                        // the located stretch is a fault (else the lit whole is judged).
                        (None, Some(at))
                            if (self.structural || ringing) && fired && is_loss(&at) =>
                        {
                            Alarm {
                                peak: open.peak,
                                ..at
                            }
                        }
                        _ => ended(&open.acc, open.peak, fraction, i, end, after, self.horizon),
                    };
                    self.open[i] = None;
                    self.last_end[i] = self.last_end[i].max(alarm.end.unwrap_or(t));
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
        let at = time_back(&self.times, t, back, self.dt);
        let start = at.max(open.acc.start);
        open.acc = Acc::from_history(fraction, i, start, back + 1, self.horizon);
        open.located = None;
        self.trails[i] = (at, trail_from(fraction, i, back));
        Some(start)
    }

    /// Ends actuator `i`'s alarm under way `back` samples before the last push (`t`), with
    /// its estimate over its interval to there, and starts it again from there (see
    /// [`Decisions::restart`]): the end of a fault inside a stretch the residual stays lit.
    /// `None` without a delivered-fraction test or an alarm on.
    pub(crate) fn split(&mut self, i: usize, t: f64, back: usize) -> Option<Alarm> {
        let fraction = self.fraction.as_ref()?;
        let open = self.open[i]?;
        let end = time_back(&self.times, t, back, self.dt).max(open.acc.start);
        let alarm = ended(&open.acc, open.peak, fraction, i, end, back, self.horizon);
        self.restart(i, t, back);
        self.last_end[i] = self.last_end[i].max(end);
        Some(alarm)
    }

    /// [`Decisions::restart`] at the onset of the loss located in the newest `within`
    /// samples (at most the alarm's and the history's): where the longest window's estimate
    /// released an alarm that a change had absorbed, the loss began within about a window and
    /// a hold of the release, and a hold back (`fallback`, without a fraction test's history)
    /// is up to a hold off (the truss with a root longeron at 60%: shaker 2's total failure
    /// from 30 s restarted at 29.15 s).
    pub(crate) fn restart_at_onset(
        &mut self,
        i: usize,
        t: f64,
        within: usize,
        fallback: usize,
    ) -> Option<f64> {
        let fraction = self.fraction.as_ref()?;
        let held = self.trails[i].1.samples();
        let back = match within.min(held) {
            0 => fallback,
            len => fraction.onset(i, len).saturating_sub(1),
        };
        self.restart(i, t, back)
    }

    /// [`Decisions::split`] at the end of the loss that the alarm's stretch since its
    /// (re)start explains best ([`crate::segment`]), `fallback` samples back without one.
    pub(crate) fn split_at_end(&mut self, i: usize, t: f64, fallback: usize) -> Option<Alarm> {
        let fraction = self.fraction.as_ref()?;
        let trail = &self.trails[i].1;
        let n = trail.samples();
        let back = trail
            .best(n, fraction.bias(i))
            .map_or(fallback, |(_, b)| n - b)
            .min(n.saturating_sub(1));
        self.split(i, t, back)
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
                    let so_far = |acc: &Acc| {
                        let (sums, len) = acc.so_far();
                        with_estimate(
                            Alarm::new(acc.start, None, open.peak),
                            fraction.interval(i, sums, len),
                        )
                    };
                    // From the located start where what it holds is a loss.
                    open.located
                        .map(|l| so_far(&l))
                        .filter(is_loss)
                        .unwrap_or_else(|| so_far(&open.acc))
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::delivered::{ActuatorDelivered, DeliveredCalibration, WindowCalibration};

    /// One actuator at 0.01 s: energy threshold 0.1 on the RMS over 32 samples,
    /// delivered-fraction windows of 10 and 50 samples at `|z| >= 4` for a residual of
    /// variance 0.0234 per sample.
    fn decisions() -> Decisions {
        let mut cal = Calibration::for_tests(1, 0.03, 0.1, 0.08);
        (cal.window, cal.hold) = (32, 10);
        let window = |w: usize| WindowCalibration {
            window: w,
            variance_scale: 0.0234,
            signature_energy: 0.5 * w as f64,
            healthy_sd: 0.1,
            threshold: 4.0,
            calibration_max: 3.0,
            min_detectable_loss: 0.5,
            signature_max: None,
        };
        cal.delivered = Some(DeliveredCalibration {
            windows: vec![10, 50],
            hold: 10,
            actuators: vec![ActuatorDelivered {
                name: "u1".into(),
                bias: 0.0,
                windows: vec![window(10), window(50)],
                residual_mean_square: None,
            }],
        });
        Decisions::new(&cal, 0.01, 2)
    }

    /// Rows 0..700: signature `sin(0.9 k)`; residual noise of RMS 0.03, plus noise of RMS 0.15
    /// that the signature does not explain over rows 100..500 (a structure change lighting
    /// it) and a 50% loss, `0.5 s`, over rows 200..400. The alarms that ended.
    fn run(structural: bool, seed: u64) -> Vec<Alarm> {
        run_lit(structural, seed, 100..500)
    }

    /// [`run`] with the unexplained noise over rows `lit`.
    fn run_lit(structural: bool, seed: u64, lit: std::ops::Range<usize>) -> Vec<Alarm> {
        run_with(structural, seed, lit, &[])
    }

    /// [`run_lit`] with the residual following the signature, `e += 0.8 s`, over the rows
    /// of `bursts` too (what a local change makes the short window see).
    fn run_with(
        structural: bool,
        seed: u64,
        lit: std::ops::Range<usize>,
        bursts: &[std::ops::Range<usize>],
    ) -> Vec<Alarm> {
        let mut d = decisions();
        d.set_structural(structural);
        let mut state = 0x9e37_79b9_7f4a_7c15u64 ^ seed;
        let mut normal = || {
            // Sum of 12 uniforms (xorshift), less 6: near a standard normal.
            (0..12)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    (state >> 11) as f64 / (1u64 << 53) as f64
                })
                .sum::<f64>()
                - 6.0
        };
        let mut ended = Vec::new();
        for k in 0..700usize {
            let s = (0.9 * k as f64).sin();
            let mut e = 0.03 * normal();
            if lit.contains(&k) {
                e += 0.15 * normal();
            }
            if (200..400).contains(&k) {
                e += 0.5 * s;
            }
            if bursts.iter().any(|b| b.contains(&k)) {
                e += 0.8 * s;
            }
            d.push(k as f64 * 0.01, &[e], &[s]);
            for c in d.changes() {
                if let AlarmChange::Off { alarm, .. } = c {
                    ended.push(*alarm);
                }
            }
        }
        ended
    }

    /// The 50% loss over 2-4 s, to 0.1 s and 0.05.
    fn the_loss(a: &Alarm) {
        assert!((a.start - 2.0).abs() <= 0.1, "{a:?}");
        assert!((a.end.unwrap() - 4.0).abs() <= 0.1, "{a:?}");
        assert!((a.delivered.unwrap() - 0.5).abs() <= 0.05, "{a:?}");
    }

    /// While a change is open the alarm is trimmed to the located loss and sized on it;
    /// otherwise it runs over the whole lit stretch and its estimate is diluted.
    #[test]
    fn a_change_open_trims_an_alarm_to_its_located_loss() {
        for seed in 1..=4 {
            let whole = run(false, seed);
            assert_eq!(whole.len(), 1, "{whole:?}");
            let a = whole[0];
            assert!(a.start < 1.3 && a.end.unwrap() > 4.9, "{a:?}");
            assert!(a.delivered.unwrap() > 0.7, "{a:?}");
            let trimmed = run(true, seed);
            assert_eq!(trimmed.len(), 1, "{trimmed:?}");
            let a = trimmed[0];
            // Sampling spread of the estimate: 0.15 / sqrt(100) = 0.015.
            the_loss(&a);
        }
    }

    /// A residual lit past a located loss for less than a longest window beyond the energy
    /// test's lag (0.4 s against 0.34 + 0.5 s: the structure ringing out of the fault) ends
    /// the alarm where the loss did, sized on it, and so does one lit 0.5 s before it; lit
    /// for 2 s, the alarm runs over the whole.
    #[test]
    fn a_short_tail_after_a_located_loss_is_not_the_actuators() {
        for seed in 1..=4 {
            let short = run_lit(false, seed, 400..440);
            assert_eq!(short.len(), 1, "{short:?}");
            let a = short[0];
            the_loss(&a);
            let long = run_lit(false, seed, 400..600);
            assert_eq!(long.len(), 1, "{long:?}");
            assert!(long[0].end.unwrap() > 5.9, "{long:?}");
            // Lit 0.5 s before the loss: the alarm starts with the loss (it would start at
            // 1.5 s with the tests' first firing).
            let before = run_lit(false, seed, 150..200);
            assert_eq!(before.len(), 1, "{before:?}");
            let a = before[0];
            the_loss(&a);
        }
    }

    /// While a change is open, bursts of the residual following the signature before and
    /// after the loss (each 0.12 s, 0.6 s off it, lighting the short window) do not move the
    /// alarm off the loss: it is the stretch one loss explains best, not the first located
    /// firing (which would start it at 1.2 s). A burst stronger than the loss nearer to it
    /// than about its own length joins it (0.8 over 0.12 s, 0.3 s after a 50% loss of 2 s:
    /// the end at 4.42 s), as the statistic says it should.
    #[test]
    fn a_change_open_finds_the_loss_past_bursts_that_fire_the_short_window() {
        for seed in 1..=4 {
            let alarms = run_with(true, seed, 100..500, &[120..132, 460..472]);
            let loss: Vec<&Alarm> = alarms
                .iter()
                .filter(|a| a.delivered.is_some_and(|g| g < 0.8))
                .collect();
            assert_eq!(loss.len(), 1, "{alarms:?}");
            let a = loss[0];
            the_loss(a);
        }
    }

    /// Under a change whose part of the residual follows the applied force (`e = r s`, as
    /// a loss of `r` would), the actuator measured against its baseline: the estimate is
    /// relative to it, the baseline is refined over the samples it counts, and a loss during
    /// the change is sized as the fraction of what the changed structure gives.
    #[test]
    fn a_changes_baseline_makes_the_estimates_relative_to_it() {
        let mut d = decisions();
        d.set_structural(true);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            0.03 * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        };
        let mut rebased = None;
        for k in 0..400usize {
            let s = (0.9 * k as f64).sin();
            // The change's part: 0.3 of the signature over rows 0..100, then 0.5 (what one
            // second's estimate of it does with the excitation); a loss of half the command
            // over rows 300..400: `1 - 0.5 (1 - 0.5) = 0.75` of it.
            let r = match k {
                0..100 => 0.3,
                100..300 => 0.5,
                _ => 0.75,
            };
            d.push(k as f64 * 0.01, &[r * s + noise()], &[s]);
            if k == 99 {
                assert!(d.on(0), "the change's part lights the test");
                rebased = d.rebase(0);
            }
            d.update_baselines(|_| (100..300).contains(&k));
            if k == 299 {
                // Baseline (0.3 * 100 + 0.5 * 200) / 300 = 0.433 (0.3 unrefined: 0.71).
                let g = d.current(0).unwrap().delivered;
                assert!((g - 0.5 / 0.567).abs() < 0.03, "{g}");
            }
        }
        let b = rebased.unwrap();
        assert!((b - 0.3).abs() < 0.02, "{b}");
        let g = d.current(0).unwrap().delivered;
        assert!((g - 0.25 / 0.567).abs() < 0.03, "{g}");
        d.clear_baselines();
        let g = d.current(0).unwrap().delivered;
        assert!((g - 0.25).abs() < 0.03, "{g}");
    }
}
