//! The decision pipeline of a calibrated detector, one row at a time, for every path of the
//! monitor ([`crate::monitor::Monitor`] and [`crate::monitor::monitor`]): the energy and
//! delivered-fraction tests ([`crate::decision`]), the isolation over the sensor banks
//! ([`crate::isolation`]) and the model-free sensor checks ([`crate::health`]), in that order,
//! and the alarms they let through.

use crate::calibration::Calibration;
use crate::changes::{Alarm, AlarmChange, SensorAlarm, SensorChange};
use crate::decision::Decisions;
use crate::delivered::Estimate;
use crate::drift::Gate;
use crate::health::Health;
use crate::isolation::Isolation;
use crate::local_change::Verdict;
use crate::Detector;

/// The isolation over the banks and the full detectors' alarm states it reads.
#[derive(Debug, Clone)]
struct Banks {
    isolation: Isolation,
    full_on: Vec<bool>,
}

/// Decisions, isolation and sensor checks of one calibrated detector. No allocation per row.
#[derive(Debug, Clone)]
pub(crate) struct Pipeline {
    decisions: Decisions,
    banks: Option<Banks>,
    health: Option<Health>,
    /// The alarms that ended and were kept, per actuator.
    finished: Vec<Vec<Alarm>>,
    /// The alarm changes kept at the last row.
    kept: Vec<AlarmChange>,
    /// The structure verdict of kind `change` (none held or absorbed unless switched on).
    verdict: Verdict,
    /// Per actuator, whether a sensor bank has its residual lit (after the last push).
    bank_lit: Vec<bool>,
    /// The frequency scale the detectors run at (1 without tracking).
    scale: f64,
    /// How many rows before the last one the sensor checks saw the next push's row is
    /// ([`Pipeline::set_behind`]).
    behind: u64,
}

impl Pipeline {
    /// The pipeline of `det` with calibration `cal`; isolation when every bank is calibrated.
    pub fn new(det: &Detector, cal: &Calibration) -> Self {
        let r = det.inputs.len();
        let banks = bank_calibrations(det).map(|cals| {
            let horizon = det
                .sensor_banks
                .iter()
                .map(|b| b.detector.horizon)
                .max()
                .unwrap_or(det.horizon);
            Banks {
                isolation: Isolation::new(&cals, cal.window, horizon),
                full_on: vec![false; r],
            }
        });
        Self {
            decisions: Decisions::new(cal, det.dt, det.horizon),
            banks,
            health: cal
                .health
                .as_ref()
                .map(|l| Health::new(l, r, health_linger(det, cal))),
            finished: vec![Vec::new(); r],
            kept: Vec::with_capacity(2 * r),
            verdict: Verdict::new(r, 0, 0, det.dt),
            bank_lit: vec![false; r],
            scale: 1.0,
            behind: 0,
        }
    }

    /// With the structure verdict of kind `change` ([`crate::local_change`]) at sample time
    /// `dt`: each actuator alarm held for the longest delivered-fraction window before it is
    /// reported or absorbed. Without a delivered-fraction calibration (no estimate to judge
    /// by), or with one actuator, the pipeline is returned as it was: with one actuator,
    /// "every residual lit and no signature explains it" is also what a command that no
    /// longer resembles what the structure got looks like (on the shake table's records, a
    /// replaced command was absorbed as a `change` for its first 1.8 s and the rest split in
    /// two), so its alarms are the actuator's, of kind `other`.
    pub fn with_change_verdict(mut self, cal: &Calibration, dt: f64) -> Self {
        if self.finished.len() < 2 {
            return self;
        }
        if let Some(d) = cal.delivered.as_ref() {
            let (Some(&shortest), Some(&hold)) = (d.windows.iter().min(), d.windows.iter().max())
            else {
                return self;
            };
            let linger = (crate::local_change::LINGER_SECONDS / dt).round().max(1.0) as usize;
            self.verdict =
                Verdict::new(self.finished.len(), hold.max(1), linger, dt).with_shortest(shortest);
        }
        self
    }

    /// The rows between the next push's row and the last row the sensor checks saw
    /// ([`Pipeline::check_sensors`]): nonzero while rows are decided after they were checked
    /// (the first search's, [`crate::monitor::Monitor`]), so that an alarm's delay before it
    /// is reported counts rows of its own time.
    pub fn set_behind(&mut self, behind: u64) {
        self.behind = behind;
    }

    /// The frequency scale the detectors run at, for the structure alarms it raises.
    pub fn set_scale(&mut self, scale: f64) {
        self.scale = scale;
    }

    /// Per actuator, a factor on the energy test's threshold ([`crate::drift::noise_factors`]).
    pub fn set_threshold_factors(&mut self, factors: &[f64]) {
        self.decisions.set_threshold_factors(factors);
    }

    /// Bank `b`'s factors on its thresholds ([`Isolation::set_bank_factors`]); nothing
    /// without banks.
    pub fn set_bank_threshold_factors(&mut self, b: usize, factors: &[f64]) {
        if let Some(banks) = self.banks.as_mut() {
            banks.isolation.set_bank_factors(b, factors);
        }
    }

    /// What the model's output error says: whether the structure changed
    /// ([`crate::isolation::Isolation::set_structure_changed`]: no sensor is named then), and
    /// per sensor whether it singles the sensor out
    /// ([`crate::isolation::Isolation::set_singled`]).
    pub fn set_output_error(&mut self, changed: bool, singled: &[bool]) {
        if let Some(banks) = self.banks.as_mut() {
            banks.isolation.set_structure_changed(changed);
            banks.isolation.set_singled(singled);
        }
    }

    /// The structure alarms of kind `change` so far (one still on has no end).
    pub fn structure_alarms(&self) -> Vec<crate::drift::StructureAlarm> {
        self.verdict.alarms()
    }

    /// `Some(true)` if a `change` came on at the last row, `Some(false)` if one ended.
    pub fn structure_changed(&self) -> Option<bool> {
        self.verdict.changed()
    }

    /// Whether it isolates over sensor banks (and so takes their residuals).
    pub fn has_banks(&self) -> bool {
        self.banks.is_some()
    }

    /// The model-free checks of one due row of outputs; returns the sensor changes it caused.
    pub fn check_sensors(&mut self, t: f64, y: &[f64]) -> &[SensorChange] {
        match self.health.as_mut() {
            Some(h) => {
                h.push(t, y);
                h.changes()
            }
            None => &[],
        }
    }

    /// One row of residuals `e` and signatures `s` at `t`, with the outputs `y` and (with
    /// banks) each bank's residuals and whether it has them; [`Pipeline::changes`] are then the
    /// alarm changes kept.
    pub fn push(
        &mut self,
        t: f64,
        y: &[f64],
        e: &[f64],
        s: &[f64],
        bank_e: &[Vec<f64>],
        ready: &[bool],
    ) {
        let dec = &mut self.decisions;
        dec.set_structural(self.verdict.change_recent());
        dec.push(t, e, s);
        let kept = match self.banks.as_mut() {
            None => dec.changes(),
            Some(Banks { isolation, full_on }) => {
                for (i, on) in full_on.iter_mut().enumerate() {
                    *on = dec.on(i);
                }
                if let Some(h) = self.health.as_ref() {
                    isolation.set_known(h.on());
                }
                isolation.push(t, y, full_on, ready, bank_e);
                for (i, lit) in self.bank_lit.iter_mut().enumerate() {
                    *lit = isolation.lit_in_a_bank(i);
                }
                isolation.filter(dec.changes(), t, dec.levels())
            }
        };
        let kept = match self.health.as_mut() {
            Some(h) => h.filter_behind(kept, self.behind),
            None => kept,
        };
        let dec = &*dec;
        // With sensor banks an actuator counts as lit where any bank has its residual lit:
        // a change of the structure lights each actuator in some bank (on the damaged truss
        // with four sensors, shaker 1 only in the bank without a4), a fault of one actuator
        // lights no other actuator's residual in any of them.
        let bank_lit = &self.bank_lit;
        let kept = self.verdict.filter(
            t,
            self.scale,
            kept,
            |i| {
                (
                    dec.on(i) || bank_lit.get(i).copied().unwrap_or(false),
                    dec.lit(i),
                )
            },
            || dec.open_alarms(),
            |i| dec.current(i),
        );
        for change in kept {
            if let AlarmChange::Off { actuator, alarm } = *change {
                self.finished[actuator].push(alarm);
            }
        }
        self.kept.clear();
        self.kept.extend_from_slice(kept);
        // Alarms that came on with a change as its part of the residual: the actuator
        // measured against them while it lasts (the baselines so far take this row's sample
        // first; a new one holds it already); the calibrated baselines again after.
        if self.verdict.changed() == Some(false) {
            self.decisions.clear_baselines();
        } else {
            let verdict = &self.verdict;
            self.decisions.update_baselines(|i| verdict.absorbed(i));
        }
        for &i in self.verdict.rebases() {
            self.decisions.rebase(i);
        }
        // Alarms the verdict released inside a lit stretch start again at the loss's located
        // onset; those it found over end where the stretch one loss explains best ends, and
        // what follows is the structure's again (a hold back where nothing is located).
        let hold = self.verdict.hold();
        let back = hold.saturating_sub(1);
        for &i in self.verdict.restarts() {
            // The onset within two windows and the hold (the verdict's hold is the longest
            // window): the `On` the verdict reported carries it.
            if let Some(start) = self.decisions.restart_at_onset(i, t, 3 * hold, back) {
                for c in self.kept.iter_mut() {
                    if let AlarmChange::On { actuator, t, .. } = c {
                        if *actuator == i {
                            *t = start;
                        }
                    }
                }
            }
        }
        for &i in self.verdict.splits() {
            if let Some(alarm) = self.decisions.split_at_end(i, t, back) {
                let off = AlarmChange::Off { actuator: i, alarm };
                self.finished[i].push(alarm);
                self.kept.push(off);
            }
        }
    }

    /// Whether the model's output error holds a structure alarm of kind `change` open: the
    /// actuator alarms are then judged as inside one ([`Verdict::set_outside`]).
    pub fn set_outside_change(&mut self, on: bool) {
        self.verdict.set_outside(on);
    }

    /// What the alarms under way allow the drift tracking, the first search having ended at
    /// `searched_to`: frozen while an actuator decision that is not part of a `change` (held,
    /// reported) or a sensor alarm is on; while every decision on is absorbed into a `change`
    /// open since the first search, only moves its data pins down; frozen under a later
    /// `change` too; free otherwise. A `change` the first search's rows opened may be that
    /// search's slightly wrong scale (a sensor fault inside it), which frozen would never
    /// end; one that opens later came with a scale the tracker had followed, and is the
    /// structure's or a sensor's no bank names (a2 at 30% over 5-15 s without banks moved
    /// the scale 6e-4 at 16.6 s, and the residuals it left lit kept the `change` on).
    pub fn gate(&self, searched_to: f64) -> Gate {
        let sensors = self.sensor_alarm_on();
        let mut on = (0..self.finished.len()).filter(|&i| self.decisions.on(i));
        if sensors || on.clone().any(|i| !self.verdict.absorbed(i)) {
            Gate::Frozen
        } else if on.next().is_some() {
            match self.verdict.open_start() {
                Some(start) if start <= searched_to => Gate::Change,
                _ => Gate::Frozen,
            }
        } else {
            Gate::Open
        }
    }

    /// Whether a sensor alarm is on (the banks' or the sensor checks').
    fn sensor_alarm_on(&self) -> bool {
        self.banks
            .as_ref()
            .is_some_and(|b| b.isolation.sensor_alarm_on())
            || self
                .health
                .as_ref()
                .is_some_and(|h| h.on().iter().any(|&x| x))
    }

    /// Whether a sensor alarm is on or an actuator alarm is reported (on, and let through
    /// by the banks, the sensor checks and the structure verdict, as [`Pipeline::alarms`]
    /// reports it): what the model's output error must not be fitted through. A decision
    /// held back (lit by a local change, absorbed into a `change`) is not.
    pub fn reporting(&self) -> bool {
        self.sensor_alarm_on()
            || (0..self.finished.len()).any(|i| {
                self.decisions.on(i)
                    && self.banks.as_ref().is_none_or(|b| b.isolation.reported(i))
                    && self.health.as_ref().is_none_or(|h| h.reported(i))
                    && self.verdict.reported(i)
            })
    }

    /// The alarm changes kept at the last row.
    pub fn changes(&self) -> &[AlarmChange] {
        &self.kept
    }

    /// The sensor changes the isolation caused at the last row.
    pub fn isolation_changes(&self) -> &[SensorChange] {
        self.banks.as_ref().map_or(&[], |b| b.isolation.changes())
    }

    /// The windowed RMS of each actuator after the last row.
    pub fn levels(&self) -> &[f64] {
        self.decisions.levels()
    }

    /// The delivered fraction of actuator `i` over the longest full window.
    pub fn delivered(&self, i: usize) -> Option<Estimate> {
        self.decisions.current(i)
    }

    /// The alarms so far per actuator, those still on last with no end (those the banks and
    /// the sensor checks let through).
    pub fn alarms(&self) -> Vec<Vec<Alarm>> {
        let mut all = self.finished.clone();
        for (i, open) in self.decisions.open_alarms().into_iter().enumerate() {
            if self.banks.as_ref().is_none_or(|b| b.isolation.reported(i))
                && self.health.as_ref().is_none_or(|h| h.reported(i))
                && self.verdict.reported(i)
            {
                all[i].extend(open);
            }
        }
        all
    }

    /// The sensor alarms so far per sensor (isolation and sensor checks), those still on last
    /// with no end; `None` with neither.
    pub fn sensor_alarms(&self) -> Option<Vec<Vec<SensorAlarm>>> {
        let iso = self.banks.as_ref().map(|b| b.isolation.sensor_alarms());
        let health = self.health.as_ref().map(Health::sensor_alarms);
        match (iso, health) {
            (Some(a), Some(b)) => Some(crate::health::merge(a, b)),
            (a, b) => a.or(b),
        }
    }
}

/// How long the sensor checks hold an actuator alarm back: the longest history of a
/// residual (full detectors or banks) and the alarm's window and hold.
fn health_linger(det: &Detector, cal: &Calibration) -> usize {
    let horizon = det
        .sensor_banks
        .iter()
        .map(|b| b.detector.horizon)
        .fold(det.horizon, usize::max);
    horizon + cal.window + cal.hold
}

/// The calibrations of every bank, or `None` without banks or with one uncalibrated.
pub(crate) fn bank_calibrations(det: &Detector) -> Option<Vec<&Calibration>> {
    if det.sensor_banks.is_empty() {
        return None;
    }
    det.sensor_banks
        .iter()
        .map(|b| b.detector.calibration.as_ref())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-mass detector (one actuator, one displacement sensor, dt = 0.1 s) with a
    /// threshold of 0.5 on the windowed RMS over 4 samples, and the sensor checks' limits
    /// when `health` (a reading stuck for 10 samples is a stuck sensor).
    fn detector(health: bool) -> Detector {
        let model = lti::StateSpace::with_default_names(
            faer::Mat::from_fn(2, 2, |i, j| [[1.0, 0.1], [-0.1, 0.98]][i][j]),
            faer::Mat::from_fn(2, 1, |i, _| [0.005, 0.1][i]),
            faer::Mat::from_fn(1, 2, |_, j| [1.0, 0.0][j]),
            faer::Mat::zeros(1, 1),
            0.1,
        )
        .unwrap();
        let mut det = Detector::from(imatrix::synthesize(&model, &Default::default()).unwrap());
        assert_eq!(det.inputs[0], "u1");
        det.calibration = Some(Calibration {
            health: health.then(|| crate::health::HealthLimits::from_healthy(vec![1], vec![0])),
            ..Calibration::for_tests(1, 0.1, 0.5, 0.3)
        });
        det
    }

    /// Rows 0..400 at 0.1 s: residual 2 on rows 100..150, 0 elsewhere; the output varies
    /// except (when `stuck`) on rows 90..160. Returns the changes kept at each row.
    fn run(p: &mut Pipeline, stuck: bool) -> Vec<(usize, AlarmChange)> {
        let mut seen = Vec::new();
        for k in 0..400 {
            let t = k as f64 * 0.1;
            let y = if stuck && (90..160).contains(&k) {
                0.25
            } else {
                (0.7 * k as f64).sin()
            };
            let e = if (100..150).contains(&k) { 2.0 } else { 0.0 };
            p.check_sensors(t, &[y]);
            p.push(t, &[y], &[e], &[1.0], &[], &[]);
            seen.extend(p.changes().iter().map(|c| (k, *c)));
        }
        seen
    }

    #[test]
    fn an_alarm_comes_on_with_its_residual_and_ends_after_the_hold() {
        let det = detector(false);
        let mut p = Pipeline::new(&det, det.calibration.as_ref().unwrap());
        assert!(!p.has_banks());
        let seen = run(&mut p, false);
        assert_eq!(seen.len(), 2, "{seen:?}");
        // On at the first row whose window holds enough of the burst: RMS of [0, 0, 0, 2]
        // is 1 >= 0.5, so row 100 itself.
        assert!(matches!(
            seen[0],
            (100, AlarmChange::On { actuator: 0, .. })
        ));
        // Off once the statistic stayed below 0.35 for the hold: the window clears at row
        // 153, the hold of 4 rows ends at 156, and the alarm's end is the first quiet row.
        match seen[1] {
            (k, AlarmChange::Off { alarm, .. }) => {
                assert_eq!(k, 156);
                assert_eq!(alarm.start, 10.0);
                assert!((alarm.end.unwrap() - 15.3).abs() < 1e-9, "{alarm:?}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(
            p.alarms(),
            vec![vec![match seen[1].1 {
                AlarmChange::Off { alarm, .. } => alarm,
                _ => unreachable!(),
            }]]
        );
        assert_eq!(p.sensor_alarms(), None);
    }

    #[test]
    fn a_stuck_sensor_holds_the_actuator_alarm_back_and_is_named() {
        let det = detector(true);
        let mut p = Pipeline::new(&det, det.calibration.as_ref().unwrap());
        let seen = run(&mut p, true);
        assert!(seen.is_empty(), "{seen:?}");
        assert!(p.alarms()[0].is_empty());
        let sensors = p.sensor_alarms().unwrap();
        assert_eq!(sensors[0].len(), 1, "{sensors:?}");
        assert_eq!(sensors[0][0].kind, "stuck");
        // Named once the reading has stayed put for the stuck limit (10 samples) past row 90.
        assert!((9.0..=10.1).contains(&sensors[0][0].start), "{sensors:?}");
        // Without the stuck reading the same residual is an actuator alarm.
        let mut p = Pipeline::new(&det, det.calibration.as_ref().unwrap());
        assert_eq!(run(&mut p, false).len(), 2);
    }
}
