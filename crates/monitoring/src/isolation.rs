//! Sensor or actuator: the decision over the full detectors and the leave-one-sensor-out
//! banks ([`imatrix::banks`], method.md section 8), sample by sample.
//!
//! - An actuator alarm of the full detectors stands (is *confirmed*) once the actuator's
//!   residual is lit in every bank that can see it too; one that ends unconfirmed is
//!   dropped. A bank can see an actuator when a total failure at the calibration's
//!   excitation lifts its residual to its threshold
//!   ([`crate::calibration::ActuatorCalibration::sees_total_failure`]): on a real bridge
//!   (Meloland, one embankment input, three deck sensors) the bank without the south-span
//!   sensor rose to 1.4 times its healthy RMS under a reversed input, against a threshold
//!   of 2.1 times, and held every alarm back for good.
//! - Sensor `s` is named when the bank without it is quiet while the full detectors and
//!   every other bank have a residual lit, for [`SENSOR_PERSISTENCE`] windows in a row (so
//!   that an actuator fault, which lights the banks one after the other, is confirmed
//!   before it could pass for a sensor fault), and that bank can see every actuator lit
//!   (else its quiet says nothing); its alarm ends when every detector that uses the sensor
//!   is quiet again. Its start is the earliest start of the lit alarms. No sensor is named
//!   while the model's output error says the structure changed
//!   ([`Isolation::set_structure_changed`]).
//! - While a sensor alarm is on, no actuator alarm is confirmed.
//!
//! What the evidence says of the sensor (`kind`) comes from its own reading over the alarm
//! against its level before it: `stuck` (a constant), `dead` (below 15% of its level,
//! relative to the other sensors'), `gain` (another level; `gain` the ratio), `other`.

use crate::alarm::AlarmMonitor;
use crate::calibration::Calibration;
pub use crate::changes::{AlarmChange, SensorAlarm, SensorChange};

/// Windows (of the energy test) the sensor pattern must hold before a sensor is named.
pub const SENSOR_PERSISTENCE: usize = 3;

/// Time constant of each sensor's reference level (mean square), in samples per window:
/// the level follows the excitation over about this many windows.
const LEVEL_WINDOWS: f64 = 30.0;

#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    n: f64,
    sum_sq: f64,
    min: f64,
    max: f64,
}

impl Moments {
    fn add(&mut self, v: f64) {
        if self.n == 0.0 {
            self.min = v;
            self.max = v;
        }
        self.n += 1.0;
        self.sum_sq += v * v;
        self.min = self.min.min(v);
        self.max = self.max.max(v);
    }
    fn merge(&mut self, o: &Moments) {
        if o.n == 0.0 {
            return;
        }
        if self.n == 0.0 {
            *self = *o;
            return;
        }
        self.n += o.n;
        self.sum_sq += o.sum_sq;
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
    }
    fn ms(&self) -> f64 {
        if self.n > 0.0 {
            self.sum_sq / self.n
        } else {
            0.0
        }
    }
}

#[derive(Debug, Clone)]
struct OpenSensor {
    start: f64,
    peak: f64,
    /// Every sensor's reading over the alarm, in blocks of one window.
    blocks: Vec<Vec<Moments>>,
    /// Every sensor's reference mean square when it came on.
    reference: Vec<f64>,
}

impl OpenSensor {
    /// The readings over the alarm without its last `drop` blocks (the alarm outlasts the
    /// fault by the residuals' history, window and hold), per sensor; and whether sensor
    /// `s` held one value in nine blocks of ten.
    fn moments(&self, s: usize, drop: usize) -> (Vec<Moments>, bool) {
        let keep = self.blocks.len().saturating_sub(drop).max(1);
        let q = self.reference.len();
        let mut total = vec![Moments::default(); q];
        let mut constant = 0;
        for block in self.blocks.iter().take(keep) {
            for (j, m) in block.iter().enumerate() {
                total[j].merge(m);
            }
            if block[s].n > 1.0 && block[s].max == block[s].min {
                constant += 1;
            }
        }
        (total, 10 * constant >= 9 * keep)
    }
}

/// The decision state.
#[derive(Debug, Clone)]
pub struct Isolation {
    /// Per bank (one per sensor, in output order), its energy test.
    banks: Vec<AlarmMonitor>,
    persistence: usize,
    /// Per sensor, samples the pattern has held.
    pending: Vec<usize>,
    open: Vec<Option<OpenSensor>>,
    /// Per actuator, whether its current full-detector alarm is confirmed.
    confirmed: Vec<bool>,
    /// Per sensor, the reference mean square (exponential average while no sensor alarm).
    level: Vec<f64>,
    level_alpha: f64,
    warm: usize,
    changes: Vec<SensorChange>,
    /// Per sensor, its finished alarms.
    finished: Vec<Vec<SensorAlarm>>,
    /// Per actuator, whether its current alarm has been reported (confirmed).
    reported: Vec<bool>,
    /// The actuator changes that stand, of the last [`Isolation::filter`].
    kept: Vec<AlarmChange>,
    any_full: bool,
    bank_any: Vec<bool>,
    window: usize,
    /// Blocks of the readings left out of the evidence at an alarm's end.
    drop: usize,
    /// Per sensor, whether another check has it failed ([`Isolation::set_known`]).
    known: Vec<bool>,
    /// Whether the structure changed by the model's output error ([`Isolation::set_structure_changed`]).
    structure_changed: bool,
    /// Per bank and actuator, the healthy mean square of its residual.
    healthy_ms: Vec<Vec<f64>>,
    /// Per bank, the degrees of freedom of one window's mean square, summed over the
    /// actuators, and that window, samples.
    dof: Vec<(f64, usize)>,
    /// Per bank, the exponential average (over [`LEVEL_WINDOWS`] windows, as the sensors'
    /// reference levels) of its squared residuals, each over its healthy mean square and
    /// averaged over the actuators; and the samples it has seen.
    quiet: Vec<(f64, usize)>,
    /// Per bank, the same summed (not averaged) since a residual was last lit anywhere
    /// after all were quiet (the episode), and the samples summed.
    episode: Vec<(f64, usize)>,
    /// Per bank, `quiet` and `episode` with each healthy mean square raised by the square of
    /// the bank's factor ([`Isolation::set_bank_factors`]): its healthy level at the scale
    /// the detectors run at, taken where the model's output error singles the sensor out
    /// ([`Isolation::set_singled`]).
    quiet_raised: Vec<(f64, usize)>,
    episode_raised: Vec<(f64, usize)>,
    /// Per sensor, whether the model's output error singles it out ([`Isolation::set_singled`]).
    singled: Vec<bool>,
    /// Per bank and actuator, whether the bank can see a total failure of the actuator.
    sees: Vec<Vec<bool>>,
    /// Per bank and actuator, the factor on its threshold where its detectors amplify sensor
    /// noise more than those it was calibrated with ([`Isolation::set_bank_factors`]); 1
    /// otherwise.
    factors: Vec<Vec<f64>>,
    /// Per bank, its actuators' calibrations (their thresholds, and what `sees` is computed
    /// from).
    cals: Vec<Vec<crate::calibration::ActuatorCalibration>>,
}

/// The one-sided level at which a bank whose residuals are quiet must also be at its
/// healthy level for its sensor to be named (`Isolation::at_healthy_level`).
pub const HEALTHY_LEVEL_P: f64 = 0.999;

impl Isolation {
    /// The decisions over banks with these calibrations (one per sensor, in output order),
    /// the full detectors' window `window` and the banks' longest horizon `horizon`.
    pub fn new(banks: &[&Calibration], window: usize, horizon: usize) -> Self {
        let hold = banks.iter().map(|c| c.hold).max().unwrap_or(0);
        let w = banks
            .iter()
            .map(|c| c.window)
            .max()
            .unwrap_or(window)
            .max(1);
        let q = banks.len();
        let r = banks.first().map_or(0, |c| c.actuators.len());
        Self {
            banks: banks.iter().map(|c| AlarmMonitor::new(c)).collect(),
            persistence: SENSOR_PERSISTENCE * window.max(1),
            pending: vec![0; q],
            open: vec![None; q],
            confirmed: vec![false; r],
            level: vec![0.0; q],
            level_alpha: 1.0 / (LEVEL_WINDOWS * window.max(1) as f64),
            warm: 0,
            changes: Vec::with_capacity(2 * q),
            finished: vec![Vec::new(); q],
            reported: vec![false; r],
            kept: Vec::with_capacity(2 * r),
            any_full: false,
            bank_any: vec![false; q],
            window: w,
            drop: (horizon + 2 * w + hold).div_ceil(w),
            known: vec![false; q],
            structure_changed: false,
            healthy_ms: banks
                .iter()
                .map(|c| c.actuators.iter().map(|a| a.healthy_rms.powi(2)).collect())
                .collect(),
            dof: banks
                .iter()
                .map(|c| (c.actuators.iter().map(|a| a.dof).sum(), c.window.max(1)))
                .collect(),
            quiet: vec![(0.0, 0); q],
            episode: vec![(0.0, 0); q],
            quiet_raised: vec![(0.0, 0); q],
            episode_raised: vec![(0.0, 0); q],
            singled: vec![false; q],
            factors: banks.iter().map(|c| vec![1.0; c.actuators.len()]).collect(),
            cals: banks.iter().map(|c| c.actuators.clone()).collect(),
            sees: banks
                .iter()
                .map(|c| c.actuators.iter().map(|a| a.sees_total_failure()).collect())
                .collect(),
        }
    }

    /// Whether the bank without sensor `s` is at its healthy level, both since the episode
    /// began (a change that came with it) and recently (about the last [`LEVEL_WINDOWS`]
    /// windows: a change from before it, whose lit stretches dip): each mean square over the
    /// healthy one within the [`HEALTHY_LEVEL_P`] quantile of `chi2(nu) / nu`, `nu` the
    /// calibrated degrees of freedom of the samples it holds (the recent average's about
    /// twice its time constant). A faulty sensor leaves the bank without it as healthy as
    /// it was; a change of the structure (damage) lights that bank too, if less than the
    /// threshold (on the damaged truss, 1.3-1.9 times its healthy RMS, against 0.9-1.1 for
    /// the bank without a sensor at 70% gain), and names no sensor.
    fn at_healthy_level(&self, s: usize) -> bool {
        let (dof, window) = self.dof[s];
        if dof <= 0.0 {
            return true;
        }
        let healthy = |ms: f64, samples: f64| {
            let nu = dof * samples / window as f64;
            samples <= 0.0 || ms <= crate::stats::chi2_quantile(HEALTHY_LEVEL_P, nu) / nu
        };
        let (quiet, episode) = if self.singled[s] {
            (&self.quiet_raised, &self.episode_raised)
        } else {
            (&self.quiet, &self.episode)
        };
        let (recent, n) = quiet[s];
        let (sum, m) = episode[s];
        let held = (n as f64).min(2.0 * LEVEL_WINDOWS * window as f64);
        healthy(recent, held) && healthy(sum / m.max(1) as f64, m as f64)
    }

    /// The sensor alarm changes of the last push.
    pub fn changes(&self) -> &[SensorChange] {
        &self.changes
    }

    /// Whether actuator `i`'s current alarm has been reported (confirmed by every bank).
    pub fn reported(&self, i: usize) -> bool {
        self.reported[i]
    }

    /// The sensors that another check (the model-free ones of [`crate::health`]) has
    /// failed, before the next push: no actuator alarm is confirmed while one is, and the
    /// banks name no sensor for it.
    pub fn set_known(&mut self, known: &[bool]) {
        self.known.copy_from_slice(known);
    }

    /// Whether the model's output error says the structure changed (far above its healthy
    /// level on more than half of the outputs, [`crate::output_error::most_outputs_above`]),
    /// before the next push: the banks name no sensor then. A changed structure lights every
    /// detector with what the model misses, and a bank's quiet is then chance: with member 53
    /// at 70% on a three-sensor truss detector (a1, a2, a3; two-sensor banks) the bank without
    /// a1 fell quiet for three windows at 3.58 s and a1 was named failed (gain 0.75) for
    /// 0.24 s, while every output's error was 8-490 times its healthy level. A failed sensor
    /// raises its own output's error alone, and is still named.
    pub fn set_structure_changed(&mut self, changed: bool) {
        self.structure_changed = changed;
    }

    /// Per sensor, whether the model's output error singles it out (its own output's error
    /// far above its healthy level while most outputs' are not,
    /// [`crate::output_error::lone_outputs_above`]), before the next push: the bank without
    /// it is then judged at its healthy level at the scale the detectors run at, the
    /// calibrated one raised by the bank's factors ([`Isolation::set_bank_factors`]), not at
    /// the calibrated one. A faulty sensor is what the model's error then says, and the bank
    /// without it hears the sensor noise its detectors at that scale hear: on the truss 0.7%
    /// softer (a1, a2, a4, 1% noise, 100 Hz) the bank without a2, whose `u2` factor was 2.29,
    /// sat above the calibrated level all through a 30% gain fault of a2, and a2 was never
    /// named. An actuator loss raises every output's error (the model is driven by the
    /// command), so it singles out no sensor. Missing entries are `false`.
    pub fn set_singled(&mut self, singled: &[bool]) {
        for (s, own) in self.singled.iter_mut().enumerate() {
            *own = singled.get(s).copied().unwrap_or(false);
        }
    }

    /// Whether actuator `i`'s residual is lit in any bank after the last push.
    pub fn lit_in_a_bank(&self, i: usize) -> bool {
        self.banks.iter().any(|m| m.on()[i])
    }

    /// Bank `b`'s detectors now reach sensor noise `factors[i]` times as strongly as those
    /// its thresholds were learnt with ([`crate::drift::noise_factors`], the drift tracking's
    /// detectors at another scale): its thresholds are raised by them, and whether it can see
    /// an actuator at all is judged at the raised threshold
    /// ([`crate::calibration::ActuatorCalibration::sees_total_failure_at`]). A bank that
    /// leaves one sensor out of `q = r + 1` has as many sensors as actuators and high-gain
    /// equations: on the truss with a1, a2, a4 (2% noise, 120 Hz) the banks without a2 and a4
    /// had 2.6 times the output coefficients' norm 0.3% softer and residuals 2.4-2.6 times
    /// their healthy RMS, lit all the time, and a1 was named failed for 21 s of a healthy
    /// stretch. The healthy level a quiet bank must be at before its sensor is named stays
    /// the calibrated one: raised with the factors it let a four-sensor bank whose raised
    /// threshold hid a 50% shaker loss (the truss 1.2% stiffer) pass for healthy, and its
    /// sensor was named for the loss. Only where the model's output error singles the sensor
    /// out ([`Isolation::set_singled`]: an actuator loss singles out none) is it the raised
    /// one. Missing or non-finite factors are 1.
    pub fn set_bank_factors(&mut self, b: usize, factors: &[f64]) {
        let Some(own) = self.factors.get_mut(b) else {
            return;
        };
        for (i, f) in own.iter_mut().enumerate() {
            *f = factors
                .get(i)
                .copied()
                .filter(|v| v.is_finite() && *v > 0.0)
                .unwrap_or(1.0);
        }
        for ((sees, cal), f) in self.sees[b].iter_mut().zip(&self.cals[b]).zip(own.iter()) {
            *sees = cal.sees_total_failure_at(*f);
        }
        self.banks[b].set_threshold_factors(own);
    }

    /// Whether any sensor alarm is on.
    pub fn sensor_alarm_on(&self) -> bool {
        self.open.iter().any(Option::is_some)
    }

    /// Pushes one sample at `t`: the outputs `y`, the full detectors' alarm state per
    /// actuator `full_on`, and each bank's residuals `residuals[bank]` where `ready[bank]`
    /// (not while its history fills).
    pub fn push(
        &mut self,
        t: f64,
        y: &[f64],
        full_on: &[bool],
        ready: &[bool],
        residuals: &[Vec<f64>],
    ) {
        self.changes.clear();
        // An episode: from a residual lit anywhere (at the last push) until all are quiet.
        let episode = self.any_full || self.bank_any.iter().any(|&x| x);
        for (b, e) in residuals.iter().enumerate() {
            if ready[b] {
                self.banks[b].push(t, e);
                let window = self.dof[b].1;
                let ms = &self.healthy_ms[b];
                let (mut v, mut v_raised) = (0.0, 0.0);
                for ((e, ms), f) in e.iter().zip(ms).zip(&self.factors[b]) {
                    if *ms > 0.0 {
                        let x = e * e / ms;
                        v += x;
                        v_raised += x / (f * f);
                    }
                }
                let actuators = ms.len().max(1) as f64;
                let (v, v_raised) = (v / actuators, v_raised / actuators);
                for (v, quiet, sums) in [
                    (v, &mut self.quiet[b], &mut self.episode[b]),
                    (
                        v_raised,
                        &mut self.quiet_raised[b],
                        &mut self.episode_raised[b],
                    ),
                ] {
                    let (level, n) = quiet;
                    *n += 1;
                    let a = (1.0 / *n as f64).max(1.0 / (LEVEL_WINDOWS * window as f64));
                    *level += a * (v - *level);
                    let (sum, m) = sums;
                    if episode {
                        *sum += v;
                        *m += 1;
                    } else {
                        (*sum, *m) = (0.0, 0);
                    }
                }
            }
        }
        let q = self.banks.len();
        for (any, m) in self.bank_any.iter_mut().zip(&self.banks) {
            *any = m.on().iter().any(|&x| x);
        }
        // Taken for the loop below and put back (no allocation per sample).
        let bank_any = std::mem::take(&mut self.bank_any);
        self.any_full = full_on.iter().any(|&x| x);
        let sensor_on = self.sensor_alarm_on() || self.known.iter().any(|&k| k);
        // Actuator confirmation: lit in every bank that can see it, with no sensor named.
        for (i, &on) in full_on.iter().enumerate() {
            if on
                && !sensor_on
                && self
                    .banks
                    .iter()
                    .zip(&self.sees)
                    .all(|(m, sees)| m.on()[i] || !sees[i])
            {
                self.confirmed[i] = true;
            }
        }
        let confirming = full_on
            .iter()
            .enumerate()
            .any(|(i, &on)| on && self.confirmed[i]);
        for s in 0..q {
            let pattern = self.any_full
                && !self.known.iter().any(|&k| k)
                && !bank_any[s]
                && (0..q).filter(|&b| b != s).all(|b| bank_any[b])
                && full_on
                    .iter()
                    .zip(&self.sees[s])
                    .all(|(&on, &sees)| !on || sees);
            if self.open[s].is_none() {
                self.pending[s] = if pattern && !confirming {
                    self.pending[s] + 1
                } else {
                    0
                };
                // Checked once a window (a quantile each time), from the persistence on.
                let due = self.pending[s] >= self.persistence
                    && (self.pending[s] - self.persistence) % self.dof[s].1 == 0;
                if due && !self.structure_changed && self.at_healthy_level(s) {
                    let start = (0..q)
                        .filter(|&b| b != s)
                        .flat_map(|b| self.banks[b].open_alarms())
                        .flatten()
                        .map(|a| a.start)
                        .fold(t, f64::min);
                    self.open[s] = Some(OpenSensor {
                        start,
                        peak: 0.0,
                        blocks: vec![vec![Moments::default(); q]],
                        reference: self.level.clone(),
                    });
                    self.pending[s] = 0;
                    self.changes.push(SensorChange::On {
                        sensor: s,
                        t,
                        start,
                        dropout: false,
                    });
                }
            }
            if let Some(open) = self.open[s].as_mut() {
                for (b, m) in self.banks.iter().enumerate() {
                    if b == s {
                        continue;
                    }
                    for (i, level) in m.levels().iter().enumerate() {
                        let thr = self.cals[b][i].threshold * self.factors[b][i];
                        open.peak = open.peak.max(level / thr);
                    }
                }
                if open
                    .blocks
                    .last()
                    .is_some_and(|b| b[0].n as usize >= self.window)
                {
                    open.blocks.push(vec![Moments::default(); q]);
                }
                if let Some(block) = open.blocks.last_mut() {
                    for (m, &v) in block.iter_mut().zip(y) {
                        m.add(v);
                    }
                }
                // Over when every bank that uses the sensor is quiet (the full detectors'
                // alarms linger a delivered-fraction window more).
                let using = (0..q).filter(|&b| b != s).any(|b| bank_any[b]);
                if !using {
                    if let Some(open) = self.open[s].take() {
                        let alarm = finish(&open, s, Some(t), self.drop);
                        self.finished[s].push(alarm.clone());
                        self.changes.push(SensorChange::Off { sensor: s, alarm });
                    }
                }
            }
        }
        self.bank_any = bank_any;
        // Reference levels follow the readings while nothing is on.
        if !self.sensor_alarm_on() && !self.any_full {
            self.warm += 1;
            let a = if (self.warm as f64) < 1.0 / self.level_alpha {
                1.0 / self.warm as f64
            } else {
                self.level_alpha
            };
            for (l, &v) in self.level.iter_mut().zip(y) {
                *l += a * (v * v - *l);
            }
        }
    }

    /// The sensor alarms so far, per sensor: the finished ones, then the one still on (end
    /// `None`).
    pub fn sensor_alarms(&self) -> Vec<Vec<SensorAlarm>> {
        let mut all = self.finished.clone();
        for (s, o) in self.open.iter().enumerate() {
            all[s].extend(o.as_ref().map(|o| finish(o, s, None, self.drop)));
        }
        all
    }

    /// After [`Isolation::push`], the actuator alarm changes of the full detectors
    /// (`changes`, at time `t`, statistic `levels`) that stand: an `On` is held back until
    /// confirmed (then reported), an `Off` of an unconfirmed alarm is dropped.
    pub fn filter(&mut self, changes: &[AlarmChange], t: f64, levels: &[f64]) -> &[AlarmChange] {
        self.kept.clear();
        for (i, rep) in self.reported.iter_mut().enumerate() {
            if !*rep && self.confirmed[i] {
                *rep = true;
                self.kept.push(AlarmChange::On {
                    actuator: i,
                    t,
                    level: levels[i],
                });
            }
        }
        for c in changes {
            if let AlarmChange::Off { actuator, .. } = *c {
                if self.reported[actuator] {
                    self.kept.push(*c);
                }
                self.reported[actuator] = false;
                self.confirmed[actuator] = false;
            }
        }
        &self.kept
    }
}

/// The alarm of sensor `s` with what its reading says.
fn finish(open: &OpenSensor, s: usize, end: Option<f64>, drop: usize) -> SensorAlarm {
    let (moments, stuck) = open.moments(s, drop);
    let ratio = |j: usize| {
        let r = open.reference[j];
        if r > 0.0 {
            (moments[j].ms() / r).sqrt()
        } else {
            f64::NAN
        }
    };
    let mut others: Vec<f64> = (0..moments.len())
        .filter(|&j| j != s)
        .map(ratio)
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    others.sort_by(f64::total_cmp);
    let excitation = others.get(others.len() / 2).copied().unwrap_or(1.0);
    let g = ratio(s) / excitation;
    let (kind, gain) = if stuck {
        ("stuck", None)
    } else if g.is_finite() && g < 0.15 {
        ("dead", None)
    } else if g.is_finite() && (g - 1.0).abs() > 0.1 {
        ("gain", Some(g))
    } else {
        ("other", None)
    };
    SensorAlarm {
        start: open.start,
        end,
        peak: open.peak,
        kind: kind.into(),
        gain,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bank's calibration: two actuators, threshold 0.5 on the RMS over 4 samples.
    fn bank() -> Calibration {
        Calibration::for_tests(2, 0.1, 0.5, 0.3)
    }

    /// Three sensors, three banks; 300 samples at 0.01 s with the full detectors' actuator
    /// `lit` on over rows 100..200 and each bank's residual of that actuator set by
    /// `bank_lit(bank)`; sensor 1 reads `y1(k)`. Returns the isolation after the run and the
    /// actuator changes kept, with their rows.
    fn run(
        lit: usize,
        bank_lit: impl Fn(usize) -> bool,
        y1: impl Fn(usize) -> f64,
    ) -> (Isolation, Vec<(usize, AlarmChange)>) {
        run_with(lit, bank_lit, y1, 0.0)
    }

    /// [`run`], the residual of the banks that are not lit `quiet` over rows 100..200.
    fn run_with(
        lit: usize,
        bank_lit: impl Fn(usize) -> bool,
        y1: impl Fn(usize) -> f64,
        quiet: f64,
    ) -> (Isolation, Vec<(usize, AlarmChange)>) {
        run_singled(
            [bank(), bank(), bank()],
            lit,
            bank_lit,
            y1,
            quiet,
            [1.0; 3],
            [false; 3],
        )
    }

    /// [`run_with`], the banks calibrated by `cals` and their thresholds raised by `factors`
    /// (per bank, on both actuators), the sensors the model's output error singles out
    /// `singled`.
    fn run_singled(
        cals: [Calibration; 3],
        lit: usize,
        bank_lit: impl Fn(usize) -> bool,
        y1: impl Fn(usize) -> f64,
        quiet: f64,
        factors: [f64; 3],
        singled: [bool; 3],
    ) -> (Isolation, Vec<(usize, AlarmChange)>) {
        let mut iso = Isolation::new(&[&cals[0], &cals[1], &cals[2]], 4, 10);
        for (b, f) in factors.into_iter().enumerate() {
            iso.set_bank_factors(b, &[f, f]);
        }
        iso.set_singled(&singled);
        let mut kept = Vec::new();
        let mut was_on = false;
        for k in 0..300 {
            let t = k as f64 * 0.01;
            let on = (100..200).contains(&k);
            let mut full_on = [false; 2];
            full_on[lit] = on;
            let residuals: Vec<Vec<f64>> = (0..3)
                .map(|b| {
                    let mut e = vec![0.0; 2];
                    e[lit] = match (on, bank_lit(b)) {
                        (true, true) => 2.0,
                        (true, false) => quiet,
                        _ => 0.0,
                    };
                    e
                })
                .collect();
            let y = [(0.3 * k as f64).sin(), y1(k), (0.5 * k as f64).cos()];
            iso.push(t, &y, &full_on, &[true; 3], &residuals);
            let changes: Vec<AlarmChange> = match (was_on, on) {
                (false, true) => vec![AlarmChange::On {
                    actuator: lit,
                    t,
                    level: 2.0,
                }],
                (true, false) => vec![AlarmChange::Off {
                    actuator: lit,
                    alarm: crate::changes::Alarm::new(1.0, Some(t), 4.0),
                }],
                _ => vec![],
            };
            was_on = on;
            let levels = [2.0, 2.0];
            kept.extend(iso.filter(&changes, t, &levels).iter().map(|c| (k, *c)));
        }
        (iso, kept)
    }

    #[test]
    fn an_actuator_lit_in_every_bank_is_confirmed_and_no_sensor_named() {
        let (iso, kept) = run(1, |_| true, |k| (0.4 * k as f64).sin());
        assert_eq!(kept.len(), 2, "{kept:?}");
        assert!(matches!(kept[0].1, AlarmChange::On { actuator: 1, .. }));
        assert!(matches!(
            kept[1],
            (200, AlarmChange::Off { actuator: 1, .. })
        ));
        assert!(iso.sensor_alarms().iter().all(Vec::is_empty));
    }

    #[test]
    fn the_quiet_bank_names_its_sensor_and_the_actuator_alarm_is_dropped() {
        // Bank 1 (without sensor 1) quiet, the others lit: sensor 1, stuck over the alarm.
        let (iso, kept) = run(
            0,
            |b| b != 1,
            |k| {
                if (95..205).contains(&k) {
                    0.25
                } else {
                    (0.4 * k as f64).sin()
                }
            },
        );
        assert!(kept.is_empty(), "{kept:?}");
        let alarms = iso.sensor_alarms();
        assert!(alarms[0].is_empty() && alarms[2].is_empty(), "{alarms:?}");
        assert_eq!(alarms[1].len(), 1, "{alarms:?}");
        assert_eq!(alarms[1][0].kind, "stuck");
        // Named after SENSOR_PERSISTENCE windows of the pattern; its start is the lit banks'.
        assert!((alarms[1][0].start - 1.0).abs() < 0.05, "{alarms:?}");
        assert!(alarms[1][0].end.is_some());
    }

    /// The bank without sensor 1 below its threshold (RMS 0.5) but 2.5 times its healthy RMS
    /// (0.1), as a change of the structure leaves it: no sensor named, and the unconfirmed
    /// actuator alarm dropped; at half its healthy RMS, sensor 1 named.
    #[test]
    fn a_quiet_bank_above_its_healthy_level_names_no_sensor() {
        for (quiet, named) in [(0.25, 0), (0.05, 1)] {
            let (iso, kept) = run_with(0, |b| b != 1, |k| (0.4 * k as f64).sin(), quiet);
            assert!(kept.is_empty(), "{kept:?}");
            let alarms = iso.sensor_alarms();
            assert_eq!(alarms[1].len(), named, "{quiet}: {alarms:?}");
            assert!(alarms[0].is_empty() && alarms[2].is_empty(), "{alarms:?}");
        }
    }

    /// Banks whose detectors at the tracked scale amplify sensor noise five times more than
    /// those they were calibrated with: the banks without sensors 0 and 2 at 2 (four times
    /// their threshold of 0.5) are not lit against thresholds raised to 2.5, and the bank
    /// without sensor 1, quiet, names nothing (with the factors at 1 it names sensor 1:
    /// [`the_quiet_bank_names_its_sensor_and_the_actuator_alarm_is_dropped`]). And a bank
    /// that sees a total failure as calibrated (contrast 6 on its healthy RMS of 0.1: 0.61
    /// against its threshold of 0.5) but not at five times the noise (contrast 1.2: 0.16
    /// against 2.5), quiet at its healthy level while the others are lit, neither holds the
    /// actuator alarm back nor names its sensor at factor 5; at factor 1 it does both.
    #[test]
    fn banks_that_amplify_sensor_noise_more_are_judged_against_raised_thresholds() {
        let y1 = |k: usize| (0.4 * k as f64).sin();
        let all = || [bank(), bank(), bank()];
        let (iso, kept) = run_singled(all(), 0, |b| b != 1, y1, 0.0, [5.0, 1.0, 5.0], [false; 3]);
        assert!(kept.is_empty(), "{kept:?}");
        assert!(
            iso.sensor_alarms().iter().all(Vec::is_empty),
            "{:?}",
            iso.sensor_alarms()
        );
        let seeing = {
            let mut c = bank();
            c.actuators[0].contrast = Some(6.0);
            c
        };
        assert!(seeing.actuators[0].sees_total_failure());
        assert!(!seeing.actuators[0].sees_total_failure_at(5.0));
        let cals = || [bank(), seeing.clone(), bank()];
        let (iso, kept) = run_singled(cals(), 0, |b| b != 1, y1, 0.05, [1.0, 5.0, 1.0], [false; 3]);
        assert_eq!(kept.len(), 2, "{kept:?}");
        assert!(
            iso.sensor_alarms().iter().all(Vec::is_empty),
            "{:?}",
            iso.sensor_alarms()
        );
        let (iso, kept) = run_singled(cals(), 0, |b| b != 1, y1, 0.05, [1.0; 3], [false; 3]);
        assert!(kept.is_empty(), "{kept:?}");
        assert_eq!(iso.sensor_alarms()[1].len(), 1, "{:?}", iso.sensor_alarms());
    }

    /// The bank without sensor 1 quiet at 0.25, below its threshold (0.5 x its factor 2.5) and
    /// 2.5 times its calibrated healthy RMS (0.1), as the detectors at a drifted scale leave
    /// it: no sensor named against the calibrated level, sensor 1 named where the model's
    /// output error singles it out (its level at the factor, 0.25, is its healthy one); and a
    /// sensor singled out whose bank is 2.5 times that raised level (0.625) is not named.
    #[test]
    fn a_sensor_the_output_error_singles_out_is_judged_at_the_raised_level() {
        let y1 = |k: usize| (0.4 * k as f64).sin();
        let all = || [bank(), bank(), bank()];
        let factors = [1.0, 2.5, 1.0];
        let named = |quiet: f64, singled: [bool; 3]| {
            let (iso, kept) = run_singled(all(), 0, |b| b != 1, y1, quiet, factors, singled);
            assert!(kept.is_empty(), "{kept:?}");
            let alarms = iso.sensor_alarms();
            assert!(alarms[0].is_empty() && alarms[2].is_empty(), "{alarms:?}");
            alarms[1].len()
        };
        assert_eq!(named(0.25, [false; 3]), 0);
        assert_eq!(named(0.25, [false, true, false]), 1);
        assert_eq!(named(0.625, [false, true, false]), 0);
        // Singling out another sensor changes nothing for sensor 1.
        assert_eq!(named(0.25, [true, false, false]), 0);
    }

    /// The bank without sensor 1 cannot see actuator 0 (a total failure, contrast 1 on its
    /// healthy RMS of 0.1, would lift it to 0.14 against a threshold of 0.5): quiet at its
    /// healthy level while the others are lit, it neither holds the actuator alarm back nor
    /// names its sensor; with no contrast (older files) it does both, as before.
    #[test]
    fn a_bank_that_cannot_see_the_actuator_holds_nothing_back() {
        let blind = {
            let mut c = bank();
            c.actuators[0].contrast = Some(1.0);
            c
        };
        assert!(!blind.actuators[0].sees_total_failure());
        let (iso, kept) = run_singled(
            [bank(), blind, bank()],
            0,
            |b| b != 1,
            |k| (0.4 * k as f64).sin(),
            0.05,
            [1.0; 3],
            [false; 3],
        );
        assert_eq!(kept.len(), 2, "{kept:?}");
        assert!(matches!(
            kept[0],
            (100, AlarmChange::On { actuator: 0, .. })
        ));
        assert!(iso.sensor_alarms().iter().all(Vec::is_empty));
        let (iso, kept) = run_with(0, |b| b != 1, |k| (0.4 * k as f64).sin(), 0.05);
        assert!(kept.is_empty(), "{kept:?}");
        assert_eq!(iso.sensor_alarms()[1].len(), 1);
        // A contrast that lifts a total failure to the threshold: seen.
        let mut seeing = bank();
        seeing.actuators[0].contrast = Some(((0.5f64 / 0.1).powi(2) - 1.0).sqrt() + 1e-9);
        assert!(seeing.actuators[0].sees_total_failure());
    }

    #[test]
    fn a_sensor_failed_by_another_check_blocks_confirmation() {
        let cal = bank();
        let mut iso = Isolation::new(&[&cal, &cal, &cal], 4, 10);
        iso.set_known(&[false, true, false]);
        for k in 0..50 {
            let r = vec![vec![2.0, 0.0]; 3];
            iso.push(
                k as f64 * 0.01,
                &[1.0, 0.0, 1.0],
                &[true, false],
                &[true; 3],
                &r,
            );
            assert!(iso.filter(&[], k as f64 * 0.01, &[2.0, 0.0]).is_empty());
        }
        assert!(!iso.sensor_alarm_on());
    }
}
