//! The structure verdict of kind `change` (method.md section 9): every actuator's residual lit
//! at the tracked scale while no signature explains it, a local change of the structure (such
//! as damage) that the one-parameter drift family cannot follow. Such alarms are never
//! actuator alarms: each actuator alarm is held for `hold` samples after it came on (the
//! longest delivered-fraction window), and then reported unless every actuator's decision
//! was on within the last `hold` samples (or a `change` is already open) and its own
//! delivered-fraction estimate over the alarm so far says the actuator delivers its command
//! ([`unexplained`]): then it is absorbed into the structure alarm. The structure alarm runs from the earliest start of the alarms it
//! absorbed and stays open `linger` samples past the end of the last (a local change does
//! not heal: the residuals it lights flicker), ending at that last end.
//!
//! An actuator that truly fails during a structure change is still reported: its estimate is
//! off 1 (a loss, a reversal, a replaced command: the signature explains the residual or the
//! command is not delivered). Absorbed alarms are judged again every `hold` samples: one whose
//! estimate over the alarm comes off 1 (a fault that began just after the stretch lit) or
//! whose longest window says the actuator lost part of its
//! command ([`window_loss`]: a fault inside a stretch the change keeps lit) is reported from
//! the loss's located onset, its decision started again there, and ended, once the window is
//! back at 1, where the stretch since that onset that one loss explains best ends
//! (`crate::segment`), after which it is absorbed again. An alarm that ends within its hold with no loss by its
//! estimate ([`is_loss`] false: within the tolerance of 1 or its interval covering 1) is not
//! reported: absorbed if a `change` is open, or if every actuator was lit and none by a loss
//! of its own under way (and it is unexplained), else dismissed. Without a delivered-fraction
//! calibration there is no estimate to judge by, and nothing is held or absorbed; nor with
//! one actuator, whose residual lit and unexplained is also a command replaced by something
//! unrelated (see `crate::pipeline::Pipeline::with_change_verdict`).
//!
//! A `change` the model's output error holds open (the drift tracking's, outside this
//! verdict: `Verdict::set_outside`) counts as one open here: its actuator alarms are judged
//! as inside it. Inside either, a loss its signature explains less than [`LOSS_EXPLAINED`]
//! of is the change's baseline (`Verdict::rebases`), at its hold or once an absorbed
//! alarm's estimate comes off 1, not an actuator's loss.

use crate::changes::{Alarm, AlarmChange, GAIN_EXPLAINED};
use crate::delivered::Estimate;
use crate::drift::StructureAlarm;

/// How long a structure alarm of kind `change` stays open past the last alarm it absorbed, s
/// (the drift tracker's window: a local change does not heal within it).
pub const LINGER_SECONDS: f64 = 10.0;

/// How far from 1 the delivered fraction of an unexplained residual may be: the actuator
/// delivers its command (about what the healthy spread of a 0.1 s window allows on the
/// truss), and the residual is something else.
pub const DELIVERED_TOL: f64 = 0.15;

/// The share of a window's residual the actuator's signature must explain for the window's
/// estimate off 1 to release an alarm absorbed into a `change` as the actuator's loss. Inside
/// a change the residual is mostly the change's, and its projection on the signature reads as
/// a delivered fraction off 1 without being one: on the truss (a1, a4, design's detector)
/// with a tip batten (member 44) at 70%, windows read 1.22-1.28 with 0.6-1.2% explained
/// (three false shaker-1 alarms, `other`), with member 20 at 70% 0.83-0.84 with 15.5-16.8%
/// (two false shaker-2 alarms); the real losses inside those changes explained 27.5-90%
/// (shaker 1 at 50%: 31.7%, where the change's residual is largest).
pub const LOSS_EXPLAINED: f64 = 0.2;

/// Whether an actuator alarm's estimate says the actuator delivers its command and its
/// signature does not explain the residual (`explained < GAIN_EXPLAINED`, the delivered
/// fraction within [`DELIVERED_TOL`] of 1 or its 95% interval covering 1).
pub fn unexplained(alarm: &Alarm) -> bool {
    match (alarm.delivered, alarm.explained) {
        (Some(g), Some(r2)) if g.is_finite() => {
            let covers = alarm.delivered_ci.is_some_and(covers_1);
            r2 < GAIN_EXPLAINED && ((g - 1.0).abs() <= DELIVERED_TOL || covers)
        }
        _ => false,
    }
}

/// Whether an alarm's estimate says a loss ([`is_loss_alarm`]) its signature explains less
/// than [`LOSS_EXPLAINED`] of: inside a `change`, the change's residual read on the signature.
fn faint(alarm: &Alarm) -> bool {
    is_loss_alarm(alarm) && alarm.explained.is_some_and(|r2| r2 < LOSS_EXPLAINED)
}

/// How near 1 the delivered fraction of an alarm lit on its own says the actuator delivers
/// its command whatever its interval ([`delivers`]): the resolution a loss is sized to. A
/// residual the model leaves over a long alarm pins the estimate: on the truss with member 56
/// at 70% (modes -0.01% .. -0.5%, design's a1, a4 detector, no `change` seen) shaker 2 had
/// three alarms of 0.2-1.2 s "delivered 1.005-1.012" with intervals 0.005 wide off 1 and 8-30%
/// explained.
pub const DELIVERS_TOL: f64 = 0.05;

/// Whether an alarm's estimate says the actuator delivers its command, within
/// [`DELIVERS_TOL`] of 1 or its 95% interval covering 1, and its signature does not explain
/// the residual (under [`GAIN_EXPLAINED`]).
fn delivers(alarm: &Alarm) -> bool {
    let near = alarm
        .delivered
        .is_some_and(|g| (g - 1.0).abs() <= DELIVERS_TOL);
    (near || alarm.delivered_ci.is_some_and(covers_1))
        && alarm.explained.is_some_and(|r2| r2 < GAIN_EXPLAINED)
}

/// The fewest readings of an absorbed alarm's longest window (one per hold) before the
/// window may release it ([`departs`]): the change's own spread is measured on them. A loss
/// that begins within them moves the estimate over the alarm, which releases it.
pub const SPREAD_READINGS: usize = 3;

/// How many of the change's own spreads a window must read away from it to release an
/// absorbed alarm ([`departs`]).
pub const SPREAD_Z: f64 = 3.0;

/// The readings of an absorbed alarm's longest window against the alarm's estimate so far
/// (`w - g`), one per hold: the change's own spread (Welford's running mean and variance).
#[derive(Debug, Clone, Copy, Default)]
struct Spread {
    n: usize,
    mean: f64,
    m2: f64,
}

impl Spread {
    fn add(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// The readings' mean and standard deviation, with [`SPREAD_READINGS`] of them.
    fn stats(&self) -> Option<(f64, f64)> {
        (self.n >= SPREAD_READINGS).then(|| (self.mean, (self.m2 / (self.n - 1) as f64).sqrt()))
    }
}

/// Whether the longest window's estimate `w` reads otherwise than the absorbed alarm's
/// estimate over its interval so far (`g`), against the change's own readings `spread`:
/// `w - g` off their mean by more than [`DELIVERED_TOL`] and [`SPREAD_Z`] of their standard
/// deviation, after [`SPREAD_READINGS`] of them. What releases the alarm as a loss by its
/// window. The alarm's estimate is the change's reading of the residual on the signature,
/// and a window of the change alone reads about the same, or about as far as the change's
/// windows scatter. On the truss (design's detectors) with member 20 at 70%, a2, a3, the
/// change read 0.80 over its alarms and their windows 0.745, explained 24-25% (two false
/// shaker-2 alarms, 1.3-13.6 s); with member 70 at 70%, a1, a4 and four sensors, 1.11-1.13
/// and 1.15-1.17 (one each); with the tip batten, member 44, at 70%, a2, a3, about 1.0 and
/// 0.70-1.28, 0.11 apart (sd), 47-63% explained (five false shaker-1 alarms). The real 50%
/// losses inside those changes read 0.42-0.58 against 0.78-1.08. An alarm without an
/// estimate departs.
fn departs(w: &Estimate, alarm: &Alarm, spread: &Spread) -> bool {
    match alarm.delivered {
        Some(g) if g.is_finite() => spread.stats().is_some_and(|(mean, sd)| {
            (w.delivered - g - mean).abs() > DELIVERED_TOL.max(SPREAD_Z * sd)
        }),
        _ => true,
    }
}

/// Whether a 95% interval `[lo, hi]` of the delivered fraction covers 1.
fn covers_1([lo, hi]: [f64; 2]) -> bool {
    lo <= 1.0 && 1.0 <= hi
}

/// Whether the delivered-fraction estimate of the longest window says the actuator lost (or
/// reversed) part of its command: off 1 by more than [`DELIVERED_TOL`], its 95% interval
/// excluding 1. What releases an absorbed alarm inside a long lit stretch, whose estimate
/// over the whole stretch a late loss hardly moves.
pub fn window_loss(est: &Estimate) -> bool {
    is_loss(est.delivered, est.ci)
}

/// Whether a delivered fraction `g` with 95% interval `[lo, hi]` says the actuator lost (or
/// reversed) part of its command: off 1 by more than [`DELIVERED_TOL`], the interval
/// excluding 1.
pub fn is_loss(g: f64, ci: [f64; 2]) -> bool {
    (g - 1.0).abs() > DELIVERED_TOL && !covers_1(ci)
}

/// Whether an alarm's estimate over its interval says the actuator lost (or reversed) part of
/// its command ([`is_loss`]); `None` without an estimate.
pub(crate) fn alarm_is_loss(alarm: &Alarm) -> Option<bool> {
    match (alarm.delivered, alarm.delivered_ci) {
        (Some(g), Some(ci)) if g.is_finite() => Some(is_loss(g, ci)),
        _ => None,
    }
}

/// [`alarm_is_loss`], an alarm without an estimate counted as a loss (nothing says the
/// actuator delivered its command).
fn is_loss_alarm(alarm: &Alarm) -> bool {
    alarm_is_loss(alarm).unwrap_or(true)
}

/// An absorbed alarm released as a loss inside the stretch a change lit: the sample it was
/// released, and whether its longest window has said a loss since.
#[derive(Debug, Clone, Copy)]
struct Released {
    at: u64,
    lost: bool,
}

/// An actuator alarm held before it is reported or absorbed.
#[derive(Debug, Clone, Copy)]
struct Held {
    since: u64,
    start: f64,
    level: f64,
}

impl Held {
    fn on(self, actuator: usize) -> AlarmChange {
        AlarmChange::On {
            actuator,
            t: self.start,
            level: self.level,
        }
    }
}

/// The `change` verdict, sample by sample, and the actuator alarm changes it lets through.
#[derive(Debug, Clone)]
pub(crate) struct Verdict {
    hold: u64,
    /// The shortest delivered-fraction window, samples: an alarm that ends within its hold
    /// shorter than it is never a loss (see [`Verdict::with_shortest`]).
    shortest: u64,
    dt: f64,
    linger: u64,
    sample: u64,
    /// The sample the last absorbed alarm ended (or the last absorbed one was on).
    last_absorbed: u64,
    /// Per actuator, the last sample its decision was on.
    last_on: Vec<Option<u64>>,
    /// The latest end of the alarms the open structure alarm absorbed.
    open_end: Option<f64>,
    /// Absorbed alarms released at the last row as a loss: to start again at its onset (see
    /// [`Verdict::restarts`]).
    restarts: Vec<usize>,
    /// Alarms absorbed at the last row as the change's baseline: the decisions measure the
    /// actuator against what its alarm holds from now on (see [`Verdict::rebases`]).
    rebases: Vec<usize>,
    /// Released alarms whose window is back at 1 at the last row: to end where the loss
    /// did and be absorbed again from there (see [`Verdict::splits`]).
    splits: Vec<usize>,
    /// Per actuator, whether its reported alarm was released from absorbed (see
    /// [`Released`]).
    released: Vec<Option<Released>>,
    /// Per actuator, its absorbed alarm's window readings ([`departs`]).
    spread: Vec<Spread>,
    /// Per actuator: an alarm held since that sample, with its start and level.
    pending: Vec<Option<Held>>,
    reported: Vec<bool>,
    absorbed: Vec<bool>,
    alarm: Option<StructureAlarm>,
    /// The sample the last `change` was closed.
    closed_at: Option<u64>,
    alarms: Vec<StructureAlarm>,
    kept: Vec<AlarmChange>,
    changed: Option<bool>,
    /// Whether the model's output error holds a `change` open (see [`Verdict::set_outside`]).
    outside: bool,
}

impl Verdict {
    /// The verdict for `r` actuators, holding each alarm `hold` samples (0: none is held or
    /// absorbed; "every actuator lit" means each was on within the last `hold`) at sample
    /// time `dt` and keeping a structure alarm open `linger` samples past its last alarm.
    pub(crate) fn new(r: usize, hold: usize, linger: usize, dt: f64) -> Self {
        Self {
            hold: hold as u64,
            shortest: 0,
            dt,
            linger: linger as u64,
            sample: 0,
            last_absorbed: 0,
            last_on: vec![None; r],
            open_end: None,
            restarts: Vec::new(),
            rebases: Vec::new(),
            splits: Vec::new(),
            released: vec![None; r],
            spread: vec![Spread::default(); r],
            pending: vec![None; r],
            reported: vec![false; r],
            absorbed: vec![false; r],
            alarm: None,
            closed_at: None,
            alarms: Vec::new(),
            kept: Vec::with_capacity(2 * r),
            changed: None,
            outside: false,
        }
    }

    /// Whether a `change` is open by the model's output error (method.md section 9: the
    /// outputs far from the model's at the tracked scale, a local change). Its actuator
    /// alarms are judged as inside a `change` of the residuals' own: one the actuator
    /// delivers its command through is absorbed, and so is a loss its signature explains
    /// less than [`LOSS_EXPLAINED`] of (its baseline, [`Verdict::rebases`]), which the
    /// change's residual reads as (the truss with member 20 at 70%, a2, a3: shaker 2
    /// "delivered 0.82-0.83", 13-14% explained, five alarms for its one loss).
    pub(crate) fn set_outside(&mut self, on: bool) {
        self.outside = on;
    }

    /// The verdict with the shortest delivered-fraction window, `shortest` samples: an alarm
    /// that ends within its hold shorter than that is never a loss, whatever its estimate,
    /// for no estimate the calibration sizes is that short. While a change is open it is the
    /// change's (the truss with a bay-1 longeron at 60%, four sensors: a 3 ms alarm
    /// "delivered 0.72, 0.56-0.87", the damage's residual following shaker 1's signature for
    /// a few samples); else it is dismissed (the truss at 0.99 with a 150 Hz band, design's
    /// a1, a4 detector: a 1 ms alarm of shaker 2, "delivered 1.217, 1.06-1.37", its peak half
    /// the energy test's threshold).
    pub(crate) fn with_shortest(mut self, shortest: usize) -> Self {
        self.shortest = shortest as u64;
        self
    }

    /// The actuators whose absorbed alarm the last row released as a loss (by its estimate
    /// over the alarm or its longest window's): their alarm is to start again at the loss's
    /// located onset (the decisions' `restart_at_onset`; a hold back where none is located),
    /// and the `On` reported for it carries that start.
    pub(crate) fn restarts(&self) -> &[usize] {
        &self.restarts
    }

    /// The actuators whose alarm the last row absorbed as a change's baseline: an alarm
    /// that came on with the change, a loss by the estimate over it but one its signature
    /// explains little of (under [`GAIN_EXPLAINED`]). A local change alters the path from
    /// an actuator to the sensors, and that part of its residual follows the actuator's
    /// force as a loss would (the truss with member 44 at 70%: shaker 1 "delivered 0.56",
    /// the signature explaining 7% of its residual, from the record's first decided sample
    /// to its end). The decisions then measure the actuator against it
    /// ([`crate::decision::Decisions::rebase`]): a loss during the change is the fraction
    /// of what the changed structure gives with the command delivered.
    pub(crate) fn rebases(&self) -> &[usize] {
        &self.rebases
    }

    /// The actuators whose alarm, released as a loss inside a lit stretch, the window now
    /// says is over: the alarm is to end where the stretch since its restart that one loss
    /// explains best ends (the decisions' `split_at_end`, its `Off` reported) and go on
    /// absorbed.
    pub(crate) fn splits(&self) -> &[usize] {
        &self.splits
    }

    /// The hold, samples.
    pub(crate) fn hold(&self) -> usize {
        self.hold as usize
    }

    /// Actuator `i`'s reported alarm `alarm` ended: where it was a loss, what kept its
    /// decision on is the actuator's own fault, not a residual lit by the structure, and does
    /// not count toward "every actuator lit" (on the truss 2% softer, a2, a3, shaker 2 off over
    /// 30-40 s: its decision, on until 41.1 s while both tests went quiet, and a 0.1 s flicker
    /// of shaker 1 at 41.04 s made a `change`).
    fn fault_ended(&mut self, i: usize, alarm: &Alarm) {
        if is_loss_alarm(alarm) {
            self.last_on[i] = None;
        }
    }

    /// The start of the `change` under way.
    pub(crate) fn open_start(&self) -> Option<f64> {
        self.alarm.as_ref().map(|a| a.start)
    }

    /// Whether actuator `i`'s alarm under way was absorbed into the structure alarm.
    pub(crate) fn absorbed(&self, i: usize) -> bool {
        self.absorbed[i]
    }

    /// Whether actuator `i`'s alarm under way has been reported.
    pub(crate) fn reported(&self, i: usize) -> bool {
        self.hold == 0 || self.reported[i]
    }

    /// Whether a `change` is open or closed within the last `linger` samples (a local
    /// change does not heal: the residuals it lit may light again).
    pub(crate) fn change_recent(&self) -> bool {
        self.outside
            || self.alarm.is_some()
            || self
                .closed_at
                .is_some_and(|c| self.sample.saturating_sub(c) <= self.linger)
    }

    /// `Some(true)` if a `change` came on at the last row, `Some(false)` if one ended.
    pub(crate) fn changed(&self) -> Option<bool> {
        self.changed
    }

    /// The `change` alarms so far (one still on has no end).
    pub(crate) fn alarms(&self) -> Vec<StructureAlarm> {
        let mut all = self.alarms.clone();
        all.extend(self.alarm.clone());
        all
    }

    fn absorb(&mut self, i: usize, start: f64, scale: f64) {
        self.absorbed[i] = true;
        self.spread[i] = Spread::default();
        // Within the linger of the last one, the same change goes on (it does not heal).
        if self.alarm.is_none() && self.change_recent() {
            if let Some(mut last) = self.alarms.pop() {
                last.end = None;
                self.alarm = Some(last);
                self.changed = Some(true);
            }
        }
        match self.alarm.as_mut() {
            Some(a) => a.start = a.start.min(start),
            None => {
                self.alarm = Some(StructureAlarm {
                    start,
                    end: None,
                    kind: "change".into(),
                    frequency_scale: scale,
                });
                self.changed = Some(true);
            }
        }
    }

    /// One row at `t` (tracked scale `scale`): the actuator changes that came through the
    /// earlier stages, whether each actuator's decision is on and whether its tests are lit
    /// now (not only lingering), and (asked only when a held alarm is due) the alarms under way
    /// with their estimates so far. Returns the changes that stand.
    pub(crate) fn filter(
        &mut self,
        t: f64,
        scale: f64,
        changes: &[AlarmChange],
        on: impl Fn(usize) -> (bool, bool),
        open: impl Fn() -> Vec<Option<Alarm>>,
        window: impl Fn(usize) -> Option<Estimate>,
    ) -> &[AlarmChange] {
        self.kept.clear();
        self.restarts.clear();
        self.rebases.clear();
        self.splits.clear();
        self.changed = None;
        let now = self.sample;
        self.sample += 1;
        if self.hold == 0 {
            self.kept.extend_from_slice(changes);
            return &self.kept;
        }
        let r = self.pending.len();
        // Every actuator lit within the last hold (the residuals of a local change flicker).
        for (i, last) in self.last_on.iter_mut().enumerate() {
            if on(i).0 {
                *last = Some(now);
            }
        }
        let hold = self.hold;
        let all_on = self
            .last_on
            .iter()
            .all(|l| l.is_some_and(|l| now - l <= hold));
        let mut estimates: Option<Vec<Option<Alarm>>> = None;
        for c in changes {
            match *c {
                AlarmChange::On { actuator, t, level } => {
                    self.pending[actuator] = Some(Held {
                        since: now,
                        start: t,
                        level,
                    });
                    self.reported[actuator] = false;
                    self.absorbed[actuator] = false;
                }
                AlarmChange::Off { actuator, alarm } => {
                    if let Some(held) = self.pending[actuator].take() {
                        // Ended before its decision: judged on its whole interval. Lit for
                        // less than the longest window while the actuator delivered its
                        // command (within the tolerance, or its interval covering 1), it is
                        // not the actuator's: part of a `change` open, else dismissed (on
                        // the truss with two sensors between grid points, 0.2% from the
                        // model: alarms of 30-120 ms, delivered 0.99-1.02; 2% from it, one
                        // of 41 ms while the other shaker's loss was on, which "every
                        // actuator lit" made a `change`). Shorter than the shortest window,
                        // whatever its estimate, it is not a loss either
                        // ([`Verdict::with_shortest`]). In samples, half of one spared for
                        // the times' rounding.
                        let brief = alarm.end.is_some_and(|end| {
                            (end - alarm.start) / self.dt + 0.5 < self.shortest as f64
                        });
                        let minor = !is_loss_alarm(&alarm) || brief;
                        // Every actuator lit, none by a loss of its own under way: the
                        // residuals of a local change flicker (the truss's root longeron at
                        // 50%: alarms of tens of ms on both shakers, unexplained). The
                        // estimates under way only where that is asked.
                        let by_change = |est: &mut Option<Vec<Option<Alarm>>>| {
                            let est = est.get_or_insert_with(&open);
                            all_on
                                && unexplained(&alarm)
                                && (0..r).all(|j| {
                                    j == actuator
                                        || !est
                                            .get(j)
                                            .copied()
                                            .flatten()
                                            .is_some_and(|a| is_loss_alarm(&a))
                                })
                        };
                        if alarm.end.is_some_and(|end| end <= alarm.start) {
                            // Nothing of its own: its start moved to the end of the
                            // actuator's last alarm, where all it held lay
                            // (`Decisions::push`), the same loss's tail seen again by a longer
                            // window (the truss at a 100 Hz shaker band, member 45 at 70%,
                            // a1, a4: shaker 1's 30.01-40.06 s loss, then 40.06-40.06 s,
                            // delivered 0.68). Dismissed.
                        } else if minor && (self.change_recent() || by_change(&mut estimates)) {
                            self.absorb(actuator, alarm.start, scale);
                        } else if faint(&alarm) && (self.alarm.is_some() || self.outside) {
                            // Inside a change, a loss its signature explains less than
                            // LOSS_EXPLAINED of over its interval: the change's, as at the
                            // hold.
                            self.absorb(actuator, alarm.start, scale);
                        } else if !minor {
                            self.kept.push(held.on(actuator));
                            self.kept.push(*c);
                            self.fault_ended(actuator, &alarm);
                        }
                    } else if self.reported[actuator] {
                        self.kept.push(*c);
                        self.fault_ended(actuator, &alarm);
                    }
                    if self.absorbed[actuator] {
                        if let Some(end) = alarm.end {
                            self.open_end = Some(self.open_end.map_or(end, |e| e.max(end)));
                        }
                    }
                    self.reported[actuator] = false;
                    self.absorbed[actuator] = false;
                    self.released[actuator] = None;
                }
            }
        }
        for i in 0..r {
            let Some(held) = self.pending[i] else {
                continue;
            };
            if now - held.since < self.hold {
                continue;
            }
            self.pending[i] = None;
            let est = estimates.get_or_insert_with(&open);
            let so_far = est.get(i).copied().flatten();
            let lumped = so_far.is_some_and(|a| unexplained(&a));
            let minor = so_far.is_some_and(|a| !is_loss_alarm(&a));
            // A loss the signature explains little of, lit with the change (within a hold
            // of its start, or every actuator lit and the others unexplained): the change's
            // part of the residual that follows this actuator's force, its baseline.
            let other = so_far.is_some_and(|a| {
                is_loss_alarm(&a) && a.explained.is_some_and(|r2| r2 < GAIN_EXPLAINED)
            });
            // Inside a change (open, the residuals' or the output error's), a loss its
            // signature explains less than LOSS_EXPLAINED of: the change's residual read on
            // the signature, its baseline too.
            let faint = so_far.is_some_and(|a| faint(&a));
            let inside = self.alarm.is_some() || self.outside;
            let with_change = match self.alarm.as_ref() {
                Some(c) => (held.start - c.start).abs() <= self.hold as f64 * self.dt,
                None => {
                    all_on
                        && (0..r).all(|j| {
                            j == i
                                || est
                                    .get(j)
                                    .copied()
                                    .flatten()
                                    .is_none_or(|a| unexplained(&a))
                        })
                }
            };
            if inside && lumped {
                self.absorb(i, held.start, scale);
            } else if other && (with_change || (inside && faint)) {
                self.rebases.push(i);
                self.absorb(i, held.start, scale);
            } else if minor && !on(i).1 {
                // Quiet already and no loss: held until it ends (judged on its whole
                // interval then) or judged again a hold later.
                self.pending[i] = Some(Held { since: now, ..held });
            } else if all_on && lumped {
                self.absorb(i, held.start, scale);
            } else if so_far.is_some_and(|a| delivers(&a)) {
                // Lit on its own, its estimate's interval covering 1 and its signature not
                // explaining the residual: not what a fault of the actuator looks like (the
                // model is off, not the actuator; a small loss, 10% over 10 s, has its
                // interval off 1). Held until it ends (then judged on its whole interval) or
                // its estimate says otherwise.
                self.pending[i] = Some(Held { since: now, ..held });
            } else {
                self.reported[i] = true;
                // From the alarm's start as it stands (a change may have trimmed it).
                let start = est
                    .get(i)
                    .copied()
                    .flatten()
                    .map_or(held.start, |a| a.start);
                self.kept.push(Held { start, ..held }.on(i));
            }
        }
        // Absorbed alarms judged again: one whose estimate came off 1 is an actuator's.
        if self.absorbed.iter().any(|&a| a) {
            self.last_absorbed = now;
            if now % self.hold == 0 {
                let est = estimates.get_or_insert_with(&open);
                for i in 0..r {
                    let Some(Some(a)) = est.get(i).copied() else {
                        continue;
                    };
                    // Not one whose baseline this row set: its estimates are from before.
                    if !self.absorbed[i] || self.rebases.contains(&i) {
                        continue;
                    }
                    // Off 1 over the alarm or over its window (the window's only where its
                    // signature explains enough of it, LOSS_EXPLAINED, and where it reads
                    // otherwise than the alarm so far, the change's reading: [`departs`]): a loss inside the
                    // stretch the change lit, started again at its located onset (the
                    // pipeline restarts the decision; a hold back here) and ended where its
                    // window is back at 1. Reported from the absorbed alarm's start, a loss
                    // from 10 s on the truss with a bay-1 longeron at 60% ran from 6.9 s to
                    // the end of the record, the change keeping the decision on.
                    let w = window(i);
                    let lost = w.as_ref().is_some_and(|w| {
                        window_loss(w)
                            && w.explained >= LOSS_EXPLAINED
                            && departs(w, &a, &self.spread[i])
                    });
                    // The window's reading, where the alarm stays absorbed: the change's.
                    let reading = match (&w, a.delivered) {
                        (Some(w), Some(g)) if (w.delivered - g).is_finite() => {
                            Some(w.delivered - g)
                        }
                        _ => None,
                    };
                    if !(lost || (!unexplained(&a) && !faint(&a))) {
                        // Absorbed still. Off 1 over the alarm while its signature explains
                        // less than LOSS_EXPLAINED of it: the change's residual read on the
                        // signature (as at the hold), the actuator measured against it from
                        // here.
                        if !unexplained(&a) {
                            self.rebases.push(i);
                        }
                        if let Some(x) = reading {
                            self.spread[i].add(x);
                        }
                        continue;
                    }
                    self.restarts.push(i);
                    self.released[i] = Some(Released { at: now, lost });
                    let start = (t - (self.hold - 1) as f64 * self.dt).max(a.start);
                    self.absorbed[i] = false;
                    self.reported[i] = true;
                    self.kept.push(AlarmChange::On {
                        actuator: i,
                        t: start,
                        level: a.peak,
                    });
                }
            }
        }
        // A fault found inside a lit stretch ends when its window is back at 1 there (after
        // the judging above, whose estimates are those before the split).
        if self.alarm.is_some() && now % self.hold == 0 {
            for i in 0..r {
                let Some(released) = self.released[i].as_mut() else {
                    continue;
                };
                let Some(w) = window(i) else {
                    continue;
                };
                if window_loss(&w) {
                    released.lost = true;
                    continue;
                }
                // Back at 1 once it said a loss, or a hold after the release: a loss
                // released by the estimate over the alarm may not fill its window yet (the
                // truss's root longeron at 70%, shaker 2 off from 30 s: released at 30.15 s,
                // its window at 0.91 there, it ended at once, 30.03-30.15 s, and went on
                // as a second alarm).
                let over = released.lost || now - released.at >= self.hold;
                if over && self.reported[i] && w.explained < GAIN_EXPLAINED {
                    self.splits.push(i);
                    self.released[i] = None;
                    self.reported[i] = false;
                    self.absorbed[i] = true;
                    self.spread[i] = Spread::default();
                }
            }
        }
        // The structure alarm ends `linger` samples after none of the alarms it absorbed is
        // on any more.
        let quiet = !self.absorbed.iter().any(|&a| a)
            && self.pending.iter().all(Option::is_none)
            && now - self.last_absorbed >= self.linger;
        if self.alarm.is_some() && quiet {
            if let Some(mut a) = self.alarm.take() {
                self.closed_at = Some(now);
                a.end = Some(self.open_end.take().unwrap_or(t));
                self.alarms.push(a);
                self.changed = Some(false);
            }
        }
        &self.kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn alarm(start: f64, end: Option<f64>, g: f64, r2: f64) -> Alarm {
        Alarm {
            delivered: Some(g),
            delivered_ci: Some([g - 0.02, g + 0.02]),
            explained: Some(r2),
            ..Alarm::new(start, end, 1.0)
        }
    }

    /// Actuator `i`'s alarm coming on at `t`, level 1.
    fn on_at(actuator: usize, t: f64) -> AlarmChange {
        AlarmChange::On {
            actuator,
            t,
            level: 1.0,
        }
    }

    #[test]
    fn what_the_signature_does_not_explain() {
        assert!(unexplained(&alarm(0.0, None, 1.0, 0.01)));
        assert!(unexplained(&alarm(0.0, None, 1.1, 0.5)));
        // A loss the signature explains, a command not delivered, a reversal.
        assert!(!unexplained(&alarm(0.0, None, 0.5, 0.9)));
        assert!(!unexplained(&alarm(0.0, None, 0.05, 0.3)));
        assert!(!unexplained(&alarm(0.0, None, -1.0, 0.95)));
        assert!(!unexplained(&Alarm::new(0.0, None, 1.0)));
        // A window's loss: off 1 by more than the tolerance, its interval excluding 1.
        let w = |g: f64, half: f64| Estimate {
            delivered: g,
            ci: [g - half, g + half],
            explained: 0.3,
            z: 0.0,
            misfit: None,
            excitation: None,
        };
        assert!(window_loss(&w(0.5, 0.1)) && window_loss(&w(-1.0, 0.2)));
        assert!(!window_loss(&w(0.9, 0.02)) && !window_loss(&w(0.7, 0.4)));
    }

    /// Rows at 0.01 s; `lit[i]` the rows actuator i's decision is on, its estimate `est[i]`.
    fn run(
        hold: usize,
        linger: usize,
        lit: &[std::ops::Range<usize>],
        est: &[(f64, f64)],
    ) -> (Vec<(usize, AlarmChange)>, Vec<StructureAlarm>) {
        let (seen, structure, _) = run_outside(false, hold, linger, lit, est);
        (seen, structure)
    }

    /// What [`run_outside`] saw: the changes kept (with their rows), the structure alarms,
    /// and the rows and actuators each rebase was asked for.
    type Seen = (
        Vec<(usize, AlarmChange)>,
        Vec<StructureAlarm>,
        Vec<(usize, usize)>,
    );

    /// [`run`] with a `change` the output error holds open (`outside`) or not.
    fn run_outside(
        outside: bool,
        hold: usize,
        linger: usize,
        lit: &[std::ops::Range<usize>],
        est: &[(f64, f64)],
    ) -> Seen {
        let r = lit.len();
        let mut v = Verdict::new(r, hold, linger, 0.01);
        v.set_outside(outside);
        let mut seen = Vec::new();
        let mut rebased = Vec::new();
        for k in 0..200 {
            let t = k as f64 * 0.01;
            let mut changes = Vec::new();
            for (i, span) in lit.iter().enumerate() {
                if k == span.start {
                    changes.push(AlarmChange::On {
                        actuator: i,
                        t,
                        level: 1.0,
                    });
                }
                if k == span.end {
                    changes.push(AlarmChange::Off {
                        actuator: i,
                        alarm: alarm(span.start as f64 * 0.01, Some(t), est[i].0, est[i].1),
                    });
                }
            }
            let on = |i: usize| lit[i].contains(&k);
            let open = || {
                (0..r)
                    .map(|i| {
                        lit[i]
                            .contains(&k)
                            .then(|| alarm(lit[i].start as f64 * 0.01, None, est[i].0, est[i].1))
                    })
                    .collect()
            };
            let kept = v
                .filter(t, 1.0, &changes, |i| (on(i), on(i)), open, |_| None)
                .to_vec();
            seen.extend(kept.into_iter().map(|c| (k, c)));
            rebased.extend(v.rebases().iter().map(|&i| (k, i)));
        }
        (seen, v.alarms(), rebased)
    }

    /// With the output error's `change` open, one actuator lit alone with a loss its
    /// signature explains less than LOSS_EXPLAINED of (the truss with member 20 at 70%, a2,
    /// a3: shaker 2 "delivered 0.83", 13% explained) is the change's baseline: absorbed and
    /// rebased at the hold, never reported; one it explains more of (30%) is reported, as is
    /// the faint one without that `change` (nothing then says the structure changed).
    #[test]
    fn inside_the_output_errors_change_a_faint_loss_is_the_changes() {
        let (seen, structure, rebased) = run_outside(
            true,
            10,
            5,
            &[20..120, 300..300],
            &[(0.83, 0.13), (1.0, 0.0)],
        );
        assert!(seen.is_empty(), "{seen:?}");
        // At the hold, then at each judging (these estimates stay where they were; the
        // decisions' are measured against the baseline from then on).
        assert_eq!(rebased.first(), Some(&(30, 0)), "{rebased:?}");
        assert!(
            rebased.iter().all(|&(k, i)| i == 0 && k % 10 == 0),
            "{rebased:?}"
        );
        assert_eq!(structure.len(), 1, "{structure:?}");
        assert!((structure[0].start - 0.2).abs() < 1e-12, "{structure:?}");
        let (seen, _, rebased) =
            run_outside(true, 10, 5, &[20..120, 300..300], &[(0.5, 0.3), (1.0, 0.0)]);
        assert!(rebased.is_empty(), "{rebased:?}");
        assert_eq!(seen.len(), 2, "{seen:?}");
        assert!(matches!(seen[0], (30, AlarmChange::On { actuator: 0, .. })));
        let (seen, structure, _) = run_outside(
            false,
            10,
            5,
            &[20..120, 300..300],
            &[(0.83, 0.13), (1.0, 0.0)],
        );
        assert!(structure.is_empty(), "{structure:?}");
        assert_eq!(seen.len(), 2, "{seen:?}");
        // Delivering its command, unexplained, ended within the hold: the change's too.
        let (seen, structure, _) = run_outside(
            true,
            10,
            5,
            &[20..25, 300..300],
            &[(0.97, 0.01), (1.0, 0.0)],
        );
        assert!(seen.is_empty(), "{seen:?}");
        assert_eq!(structure.len(), 1, "{structure:?}");
    }

    #[test]
    fn every_actuator_lit_and_unexplained_is_a_structure_change() {
        let (seen, structure) = run(10, 5, &[20..120, 25..90], &[(1.0, 0.02), (1.01, 0.1)]);
        assert!(seen.is_empty(), "{seen:?}");
        assert_eq!(structure.len(), 1, "{structure:?}");
        let s = &structure[0];
        assert_eq!(s.kind, "change");
        assert!(
            (s.start - 0.2).abs() < 1e-12 && (s.end.unwrap() - 1.2).abs() < 1e-12,
            "{s:?}"
        );
    }

    /// One actuator lit: a loss is reported after the hold with its own start; lit with
    /// the actuator delivering its command and the signature explaining nothing (the model
    /// off, not the actuator: the truss 0.7% stiffer between grid points, a2, a3, shaker 2
    /// lit 41-49 s "delivered 1.006") it is held, and dismissed when it ends.
    #[test]
    fn one_actuator_lit_is_reported_after_the_hold_with_its_own_start() {
        let (seen, structure) = run(10, 5, &[20..120, 300..300], &[(1.0, 0.02), (1.0, 0.0)]);
        assert!(structure.is_empty());
        assert!(seen.is_empty(), "{seen:?}");
        // Within DELIVERS_TOL of 1 with its interval off 1 (1.03, 1.01-1.05): the same.
        let (seen, _) = run(10, 5, &[20..120, 300..300], &[(1.03, 0.1), (1.0, 0.0)]);
        assert!(seen.is_empty(), "{seen:?}");
        // Further off 1 (1.08), or explained (1.03 with 90%): reported.
        for est in [(1.08, 0.1), (1.03, 0.9)] {
            let (seen, _) = run(10, 5, &[20..120, 300..300], &[est, (1.0, 0.0)]);
            assert_eq!(seen.len(), 2, "{est:?}: {seen:?}");
        }
        let (seen, structure) = run(10, 5, &[20..120, 300..300], &[(0.5, 0.9), (1.0, 0.0)]);
        assert!(structure.is_empty());
        assert_eq!(seen.len(), 2, "{seen:?}");
        assert!(
            matches!(seen[0], (30, AlarmChange::On { actuator: 0, t, .. }) if (t - 0.2).abs() < 1e-12)
        );
        assert!(matches!(
            seen[1],
            (120, AlarmChange::Off { actuator: 0, .. })
        ));
    }

    #[test]
    fn a_real_fault_during_a_change_is_still_an_actuator_alarm() {
        // Both lit, actuator 1's estimate a 50% loss the signature explains.
        let (seen, structure) = run(10, 5, &[20..120, 25..90], &[(1.0, 0.02), (0.5, 0.9)]);
        assert_eq!(structure.len(), 1, "{structure:?}");
        assert_eq!(seen.len(), 2, "{seen:?}");
        assert!(seen.iter().all(|(_, c)| matches!(
            c,
            AlarmChange::On { actuator: 1, .. } | AlarmChange::Off { actuator: 1, .. }
        )));
        // Total failures of both (the paper's profile overlaps them): explained, reported.
        let (seen, structure) = run(10, 5, &[20..120, 25..90], &[(0.0, 0.95), (0.02, 0.9)]);
        assert!(structure.is_empty());
        assert_eq!(seen.len(), 4, "{seen:?}");
    }

    /// An alarm that ends within its hold with no loss (delivered 0.99 alone; 1.03 while the
    /// other actuator's loss is on) is not reported, nor made a `change`; a short total loss
    /// is reported; short and unexplained on every actuator, a `change`.
    #[test]
    fn a_short_alarm_without_a_loss_is_dismissed() {
        let (seen, structure) = run(10, 5, &[20..25, 300..300], &[(0.99, 0.1), (1.0, 0.0)]);
        assert!(
            seen.is_empty() && structure.is_empty(),
            "{seen:?} {structure:?}"
        );
        // Actuator `i`'s alarm alone: its `on` and `off`.
        let only = |seen: &[(usize, AlarmChange)], i: usize| {
            assert_eq!(seen.len(), 2, "{seen:?}");
            assert!(seen.iter().all(|(_, c)| match c {
                AlarmChange::On { actuator, .. } | AlarmChange::Off { actuator, .. } =>
                    *actuator == i,
            }));
        };
        let (seen, structure) = run(10, 5, &[20..80, 40..44], &[(0.5, 0.99), (1.03, 0.85)]);
        assert!(structure.is_empty(), "{structure:?}");
        only(&seen, 0);
        let (seen, _) = run(10, 5, &[20..25, 300..300], &[(0.0, 0.95), (1.0, 0.0)]);
        assert_eq!(seen.len(), 2, "{seen:?}");
        // Short and unexplained on one, just after the other's reported loss ended (what kept
        // that one lit was its own fault): dismissed, no `change`.
        let (seen, structure) = run(10, 5, &[62..65, 20..60], &[(1.0, 0.02), (0.0, 0.95)]);
        assert!(structure.is_empty(), "{structure:?}");
        only(&seen, 1);
        // Short and unexplained on both (a local change's flicker): a `change`.
        let (seen, structure) = run(10, 5, &[20..25, 22..27], &[(1.0, 0.02), (1.01, 0.1)]);
        assert!(seen.is_empty(), "{seen:?}");
        assert_eq!(structure.len(), 1, "{structure:?}");
        assert_eq!(structure[0].kind, "change");
    }

    /// An alarm whose start was moved to the end of the actuator's last one and that ends
    /// there (all it held lay inside that alarm) is dismissed whatever its estimate says;
    /// one sample longer, its loss is reported.
    #[test]
    fn an_alarm_with_nothing_of_its_own_is_dismissed() {
        let kept = |end: f64| {
            let mut v = Verdict::new(2, 10, 5, 0.01);
            let mut seen = Vec::new();
            for k in 0..100usize {
                let t = k as f64 * 0.01;
                let mut changes = Vec::new();
                if k == 30 {
                    changes.push(on_at(0, 0.2));
                }
                if k == 35 {
                    changes.push(AlarmChange::Off {
                        actuator: 0,
                        alarm: alarm(0.2, Some(end), 0.68, 0.99),
                    });
                }
                let lit = (30..35).contains(&k);
                let open = || vec![lit.then(|| alarm(0.2, None, 0.68, 0.99)), None];
                seen.extend_from_slice(v.filter(
                    t,
                    1.0,
                    &changes,
                    |i| (lit && i == 0, lit && i == 0),
                    open,
                    |_| None,
                ));
            }
            (seen, v.alarms())
        };
        let (seen, structure) = kept(0.2);
        assert!(
            seen.is_empty() && structure.is_empty(),
            "{seen:?} {structure:?}"
        );
        let (seen, structure) = kept(0.21);
        assert_eq!(seen.len(), 2, "{seen:?}");
        assert!(structure.is_empty(), "{structure:?}");
    }

    /// While a change is open, an alarm shorter than the shortest window is the change's
    /// whatever its estimate (a 30 ms "loss" from 1.5 s, after both actuators' residuals were
    /// lit and unexplained over 0.2-1.2 s); with no shortest window, it is reported.
    #[test]
    fn a_brief_loss_while_a_change_is_open_is_the_changes() {
        let kept = |shortest: usize| {
            let mut v = Verdict::new(2, 10, 500, 0.01).with_shortest(shortest);
            let mut seen = Vec::new();
            for k in 0..200usize {
                let t = k as f64 * 0.01;
                let mut changes = Vec::new();
                for i in 0..2 {
                    if k == 20 {
                        changes.push(on_at(i, t));
                    }
                    if k == 120 {
                        changes.push(AlarmChange::Off {
                            actuator: i,
                            alarm: alarm(0.2, Some(t), 1.0, 0.02),
                        });
                    }
                }
                if k == 150 {
                    changes.push(on_at(0, t));
                }
                if k == 153 {
                    changes.push(AlarmChange::Off {
                        actuator: 0,
                        alarm: alarm(1.5, Some(t), 0.1, 0.95),
                    });
                }
                let lit = |i: usize| (20..120).contains(&k) || (i == 0 && (150..153).contains(&k));
                let open = || {
                    (0..2)
                        .map(|i| lit(i).then(|| alarm(0.2, None, 1.0, 0.02)))
                        .collect()
                };
                let kept = v
                    .filter(t, 1.0, &changes, |i| (lit(i), lit(i)), open, |_| None)
                    .to_vec();
                seen.extend(kept);
            }
            (seen, v.alarms())
        };
        let (seen, structure) = kept(5);
        assert!(seen.is_empty(), "{seen:?}");
        assert_eq!(structure.len(), 1, "{structure:?}");
        let (seen, _) = kept(0);
        assert_eq!(seen.len(), 2, "{seen:?}");
    }

    /// An alarm that ends within its hold, shorter than the shortest delivered-fraction window,
    /// is dismissed with no change open too, whatever its estimate says (the truss at 0.99, a
    /// 150 Hz band, design's a1, a4 detector: shaker 2 alarmed over 6.087-6.088 s, "delivered
    /// 1.217", its peak half the energy threshold); as long as that window, or with no such
    /// window, it is reported.
    #[test]
    fn a_loss_shorter_than_the_shortest_window_is_dismissed() {
        let kept = |shortest: usize, rows: usize| {
            let mut v = Verdict::new(2, 20, 500, 0.01).with_shortest(shortest);
            let mut seen = Vec::new();
            for k in 0..100usize {
                let t = k as f64 * 0.01;
                let mut changes = Vec::new();
                if k == 20 {
                    changes.push(on_at(1, t));
                }
                if k == 20 + rows {
                    changes.push(AlarmChange::Off {
                        actuator: 1,
                        alarm: alarm(0.2, Some(t), 1.22, 1.0),
                    });
                }
                let lit = (20..20 + rows).contains(&k);
                let open = || vec![None, lit.then(|| alarm(0.2, None, 1.22, 1.0))];
                let kept = v
                    .filter(
                        t,
                        1.0,
                        &changes,
                        |i| (lit && i == 1, lit && i == 1),
                        open,
                        |_| None,
                    )
                    .to_vec();
                seen.extend(kept);
            }
            (seen, v.alarms())
        };
        let (seen, structure) = kept(10, 1);
        assert!(
            seen.is_empty() && structure.is_empty(),
            "{seen:?} {structure:?}"
        );
        let (seen, _) = kept(10, 9);
        assert!(seen.is_empty(), "{seen:?}");
        for (shortest, rows) in [(10, 10), (0, 1)] {
            let (seen, structure) = kept(shortest, rows);
            assert_eq!(seen.len(), 2, "{shortest} {rows}: {seen:?}");
            assert!(structure.is_empty(), "{structure:?}");
        }
    }

    /// A loss its signature explains little of, lit with the change, is the change's part of
    /// that actuator's residual: absorbed, its baseline set (`rebases`); a loss the signature
    /// explains (a gain fault) lit with it is the actuator's.
    #[test]
    fn an_unexplained_loss_lit_with_a_change_is_its_baseline() {
        let run = |r2: f64| {
            let mut v = Verdict::new(2, 10, 500, 0.01);
            let (mut seen, mut rebased) = (Vec::new(), Vec::new());
            // Measured against its baseline once set (what the decisions do): at 1.
            let mut g1 = 0.6;
            for k in 0..100usize {
                let t = k as f64 * 0.01;
                let changes: Vec<AlarmChange> = if k == 20 {
                    (0..2).map(|i| on_at(i, t)).collect()
                } else {
                    Vec::new()
                };
                let lit = (20..100).contains(&k);
                let open = || {
                    vec![
                        lit.then(|| alarm(0.2, None, 1.0, 0.02)),
                        lit.then(|| alarm(0.2, None, g1, r2)),
                    ]
                };
                let kept = v.filter(t, 1.0, &changes, |_| (lit, lit), open, |_| None);
                seen.extend_from_slice(kept);
                rebased.extend(v.rebases().iter().map(|&i| (k, i)));
                if v.rebases().contains(&1) {
                    g1 = 1.0;
                }
            }
            (seen, rebased, v.alarms())
        };
        let (seen, rebased, structure) = run(0.1);
        assert!(seen.is_empty(), "{seen:?}");
        assert_eq!(rebased, [(30, 1)]);
        assert_eq!(structure.len(), 1);
        let (seen, rebased, _) = run(0.9);
        assert!(rebased.is_empty(), "{rebased:?}");
        assert!(
            matches!(seen[..], [AlarmChange::On { actuator: 1, .. }]),
            "{seen:?}"
        );
    }

    #[test]
    fn no_hold_passes_everything() {
        let (seen, structure) = run(0, 5, &[20..120, 25..90], &[(1.0, 0.0), (1.0, 0.0)]);
        assert!(structure.is_empty());
        assert_eq!(seen.len(), 4);
    }

    /// An absorbed alarm whose estimate comes off 1 later (a fault that began inside a lit
    /// stretch) is reported then, a hold back (the pipeline restarts its decision at the
    /// located onset); the structure alarm stays. The alarm's estimate is a loss over rows
    /// `60..split` (after a split, the decision restarted: at 1 again), `window(k)` the longest
    /// window's estimate at row `k`; returns the changes kept and the rows split at.
    fn released_later(
        split: usize,
        window: impl Fn(usize) -> (f64, f64),
    ) -> (Verdict, Vec<(usize, AlarmChange)>, Vec<usize>) {
        // A linger longer than the record: the change stays open.
        let mut v = Verdict::new(2, 10, 500, 0.01);
        let (mut seen, mut splits) = (Vec::new(), Vec::new());
        for k in 0..200usize {
            let t = k as f64 * 0.01;
            let mut changes = Vec::new();
            for i in 0..2 {
                if k == 20 {
                    changes.push(on_at(i, t));
                }
            }
            let lost = (60..split).contains(&k);
            let g = if lost { 0.5 } else { 1.0 };
            let open = || vec![Some(alarm(0.2, None, g, 0.9 * f64::from(u8::from(lost)))); 2];
            let (wg, r2) = window(k);
            let w = |_| {
                Some(Estimate {
                    delivered: wg,
                    ci: [wg - 0.02, wg + 0.02],
                    explained: r2,
                    z: 0.0,
                    misfit: None,
                    excitation: None,
                })
            };
            let lit = (20..150).contains(&k);
            let kept = v.filter(t, 1.0, &changes, |_| (lit, lit), open, w).to_vec();
            if k == 60 {
                assert_eq!(v.restarts(), &[0, 1]);
            }
            if !v.splits().is_empty() {
                splits.push(k);
            }
            seen.extend(kept.into_iter().map(|c| (k, c)));
        }
        (v, seen, splits)
    }

    /// The rows and actuators [`judged_again`] released, and rebased.
    type Judged = (Vec<(usize, Vec<usize>)>, Vec<(usize, usize)>);

    /// Both actuators lit from row 20 (rows at 0.01 s, a hold of 10) and absorbed at their
    /// hold, actuator 0's estimate so far `so_far(k)` at row `k` and its longest window's
    /// `window(k)` (each a fraction and the share explained), actuator 1 delivering its
    /// command: the rows and actuators released, and rebased. Nothing is reported before row
    /// `quiet_until`.
    fn judged_again(
        rows: usize,
        quiet_until: usize,
        so_far: impl Fn(usize) -> (f64, f64),
        window: impl Fn(usize) -> (f64, f64),
    ) -> Judged {
        let mut v = Verdict::new(2, 10, 500, 0.01);
        let (mut released, mut rebased) = (Vec::new(), Vec::new());
        for k in 0..rows {
            let t = k as f64 * 0.01;
            let changes: Vec<AlarmChange> = if k == 20 {
                (0..2).map(|i| on_at(i, t)).collect()
            } else {
                Vec::new()
            };
            let (g, r2) = so_far(k);
            let open = || {
                vec![
                    Some(alarm(0.2, None, g, r2)),
                    Some(alarm(0.2, None, 1.0, 0.05)),
                ]
            };
            let (wg, wr2) = window(k);
            let est = |i: usize| {
                (i == 0).then_some(Estimate {
                    delivered: wg,
                    ci: [wg - 0.004, wg + 0.004],
                    explained: wr2,
                    z: 0.0,
                    misfit: None,
                    excitation: None,
                })
            };
            let kept = v
                .filter(t, 1.0, &changes, |_| (true, true), open, est)
                .to_vec();
            if !v.restarts().is_empty() {
                released.push((k, v.restarts().to_vec()));
            }
            rebased.extend(v.rebases().iter().map(|&i| (k, i)));
            assert!(k >= quiet_until || kept.is_empty(), "row {k}: {kept:?}");
        }
        let structure = v.alarms();
        assert!(
            structure.len() == 1 && structure[0].end.is_none(),
            "{structure:?}"
        );
        (released, rebased)
    }

    /// Inside a change, an absorbed alarm whose longest window reads a loss the alarm's own
    /// estimate reads too (the truss with member 20 at 70%, a2, a3: the alarm 0.80 with 16%
    /// explained, its window 0.745 with 24%) is the change's baseline, not released; a
    /// window that departs from it (a real 50% loss there: 0.42, 69% explained) is.
    #[test]
    fn a_window_reading_what_the_change_reads_releases_nothing() {
        let (released, rebased) = judged_again(
            160,
            100,
            |k| if k < 40 { (1.0, 0.05) } else { (0.80, 0.16) },
            |k| match k {
                ..40 => (0.98, 0.05),
                40..100 => (0.745, 0.24),
                _ => (0.42, 0.69),
            },
        );
        // Rebased at the first judging after the estimate turned (row 40), released at row
        // 100 where the window departs from it.
        assert_eq!(rebased.first(), Some(&(40, 0)), "{rebased:?}");
        assert_eq!(released, [(100, vec![0])]);
    }

    /// Inside a change whose windows scatter about the alarm's own estimate (the tip batten
    /// at 70%, a2, a3: about 1.0, windows 0.70-1.28, half the residual explained), a window
    /// reading a loss within the change's spread releases nothing; one far outside it does.
    #[test]
    fn a_window_within_the_changes_spread_releases_nothing() {
        let (released, _) = judged_again(
            200,
            150,
            |_| (1.0, 0.55),
            |k| match k {
                ..150 if (k / 10) % 2 == 0 => (0.8, 0.55),
                ..150 => (1.2, 0.55),
                _ => (0.2, 0.9),
            },
        );
        assert_eq!(released, [(150, vec![0])]);
    }

    /// With the output error's `change` open, a loss that ends within its hold and that its
    /// signature explains less than LOSS_EXPLAINED of is the change's, as at the hold; without
    /// the change it is reported.
    #[test]
    fn a_faint_loss_ending_within_its_hold_inside_a_change_is_the_changes() {
        for outside in [true, false] {
            let (seen, structure, _) = run_outside(
                outside,
                10,
                500,
                &[50..55, 300..300],
                &[(0.7, 0.1), (1.0, 0.0)],
            );
            if outside {
                assert!(seen.is_empty(), "{seen:?}");
                assert_eq!(structure.len(), 1);
                assert!(structure[0].start == 0.5 && structure[0].end.is_none());
            } else {
                assert_eq!(seen.len(), 2, "{seen:?}");
                assert!(matches!(seen[0].1, AlarmChange::On { actuator: 0, .. }));
            }
        }
    }

    #[test]
    fn an_absorbed_alarm_whose_estimate_comes_off_1_is_reported() {
        // The window says the loss from row 65 to 95.
        let (v, seen, splits) = released_later(101, |k| match k {
            65..95 => (0.5, 0.9),
            _ => (1.0 - 0.09 * f64::from(u8::from(k < 65)), 0.1),
        });
        assert_eq!(v.alarms().len(), 1);
        // Both judged again at row 60 (every 10 rows), both now a gain loss: both reported
        // from a hold back.
        assert_eq!(seen.len(), 2, "{seen:?}");
        assert!(seen.iter().all(|(k, c)| *k == 60
            && matches!(c, AlarmChange::On { t, .. } if (*t - 0.51).abs() < 1e-12)));
        // Not split at row 60, where it is released with its window at 0.91 (no loss yet),
        // nor while the window says the loss: at row 100, where it is back at 1.
        assert_eq!(splits, [100]);
        // A window that never says a loss: split a hold after the release.
        let (_, _, splits) = released_later(71, |_| (0.95, 0.1));
        assert_eq!(splits, [70]);
    }
}
