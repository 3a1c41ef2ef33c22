//! Sensor checks that need no model: a channel stuck at one value, or clipped at a rail.
//!
//! A healthy accelerometer's reading, noise included, almost never repeats one value for long;
//! a stuck channel (a frozen converter, a broken cable held at its last value) repeats it
//! exactly, and a clipped one repeats its rail at each peak that goes beyond the range. Both
//! are seen in the reading alone, whatever the excitation and with any number of sensors
//! (also with as many sensors as actuators, where the banks of [`crate::isolation`] cannot
//! exist). The limits come from the healthy records ([`limits`]): a quantized channel that
//! repeats values at rest has longer runs, and gets longer limits.
//!
//! - **stuck**: one value (bit for bit) for [`HealthLimits::stuck`] samples or more; the
//!   alarm starts with the run's first sample and ends at the first different value.
//! - **clipped**: a rail, hit again and again: within the last [`CLIP_WINDOW`] samples, at
//!   least [`HealthLimits::clipped`] samples equal (bit for bit) to the newest one, with
//!   nothing beyond it (above, or below) from the first of them on. A healthy reading
//!   does not come back to one value; a clipped one sits on the rail at every peak beyond
//!   the range, in runs (a smooth reading) or sample by sample (a broadband one). The alarm starts at the first of those
//!   samples and lasts while rail hits recur within the detectors' memory (history, window
//!   and hold) of each other; its end is the last hit.
//!
//! While either alarm is on, and for the detectors' memory after it, the residuals of the
//! detectors that use the sensor say nothing about the actuators: an actuator alarm that
//! comes on then is never reported ([`Health::filter`]), and the sensor banks name no
//! sensor for it. So that a fault of this kind, which lights the residuals at once, is
//! seen before an actuator alarm is reported, every actuator alarm is reported the
//! longest stuck limit after it came on (10 samples at least; its start is unchanged).

use crate::changes::{AlarmChange, SensorAlarm, SensorChange};
use serde::{Deserialize, Serialize};

/// The shortest stuck run, whatever the healthy records (0.01 s at 1 kHz: short, so that
/// the veto on actuator alarms comes before the residuals' windowed energy decides).
pub const MIN_STUCK: usize = 10;

/// The fewest rail hits in [`CLIP_WINDOW`] samples that make a clipped sensor, whatever the
/// healthy records.
pub const MIN_CLIPPED: usize = 3;

/// Samples over which the rail hits of a clipped sensor are counted.
pub const CLIP_WINDOW: usize = 64;

/// Per output, the counts that make an alarm; stored in the detector file's calibration
/// (`health`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HealthLimits {
    /// Longest run of one value in the healthy records, per output ([`longest_run`]).
    pub healthy_run: Vec<usize>,
    /// Samples of one value that make a stuck sensor, per output: four times the healthy
    /// run, at least [`MIN_STUCK`].
    pub stuck: Vec<usize>,
    /// Most hits of the reading's extreme in one window of the healthy records, per output
    /// ([`rail_hits`]).
    pub healthy_hits: Vec<usize>,
    /// Hits of the extreme in one window that make a clipped sensor, per output: twice the
    /// healthy hits and one, at least [`MIN_CLIPPED`].
    pub clipped: Vec<usize>,
}

impl HealthLimits {
    /// The limits from the healthy records' statistics, per output.
    pub fn from_healthy(healthy_run: Vec<usize>, healthy_hits: Vec<usize>) -> Self {
        Self {
            stuck: healthy_run
                .iter()
                .map(|&l| (4 * l).max(MIN_STUCK))
                .collect(),
            clipped: healthy_hits
                .iter()
                .map(|&h| (2 * h + 1).max(MIN_CLIPPED))
                .collect(),
            healthy_run,
            healthy_hits,
        }
    }

    /// Checks the limits against `q` outputs: a message on what is wrong.
    pub fn validate(&self, q: usize) -> Result<(), String> {
        let lens = [
            self.healthy_run.len(),
            self.stuck.len(),
            self.healthy_hits.len(),
            self.clipped.len(),
        ];
        if lens.iter().any(|&l| l != q) {
            return Err(format!(
                "calibration.health has {} stuck and {} clipped limits for {q} outputs",
                self.stuck.len(),
                self.clipped.len()
            ));
        }
        if let Some(s) = (0..q).find(|&s| self.stuck[s] < 2 || self.clipped[s] < 2) {
            return Err(format!(
                "calibration.health: the limits of output {} ({} stuck, {} clipped) must be at least 2",
                s + 1,
                self.stuck[s],
                self.clipped[s]
            ));
        }
        Ok(())
    }
}

/// The longest run of one value (bit for bit) in a channel; non-finite values break runs.
pub fn longest_run(x: &[f64]) -> usize {
    let (mut best, mut run) = (0, 0);
    let mut prev: Option<u64> = None;
    for v in x {
        if !v.is_finite() {
            run = 0;
            prev = None;
            continue;
        }
        let bits = v.to_bits();
        run = if prev == Some(bits) { run + 1 } else { 1 };
        prev = Some(bits);
        best = best.max(run);
    }
    best
}

/// The most hits of the reading's extreme in one window of [`CLIP_WINDOW`] samples
/// (`Rail`) in a channel.
pub fn rail_hits(x: &[f64]) -> usize {
    let mut rail = Rail::new();
    x.iter().map(|&v| rail.push(v, 0.0).0).max().unwrap_or(0)
}

/// The limits from healthy records: `records[k][s]` is output `s` of record `k`.
pub fn limits(records: &[Vec<&[f64]>]) -> HealthLimits {
    let q = records.first().map_or(0, Vec::len);
    let over = |f: fn(&[f64]) -> usize| -> Vec<usize> {
        (0..q)
            .map(|s| {
                records
                    .iter()
                    .filter_map(|r| r.get(s))
                    .map(|x| f(x))
                    .max()
                    .unwrap_or(0)
            })
            .collect()
    };
    HealthLimits::from_healthy(over(longest_run), over(rail_hits))
}

/// The last [`CLIP_WINDOW`] samples of a reading and their times.
#[derive(Debug, Clone)]
struct Rail {
    bits: Vec<u64>,
    times: Vec<f64>,
    next: usize,
}

impl Rail {
    fn new() -> Self {
        Self {
            bits: vec![f64::NAN.to_bits(); CLIP_WINDOW],
            times: vec![0.0; CLIP_WINDOW],
            next: 0,
        }
    }

    /// Pushes `v` at `t`: how many samples of the window equal it from the first that
    /// does, when nothing from there on lies beyond it (above or below: `v` is a rail), and
    /// the time of that first; else 0.
    fn push(&mut self, v: f64, t: f64) -> (usize, f64) {
        let bits = v.to_bits();
        self.bits[self.next] = bits;
        self.times[self.next] = t;
        self.next = (self.next + 1) % CLIP_WINDOW;
        if !v.is_finite() {
            return (0, t);
        }
        // Almost always the value is new: one pass of integer compares says so.
        if self.bits.iter().filter(|&&b| b == bits).count() < 2 {
            return (1, t);
        }
        let (mut top, mut bottom, mut hits, mut first) = (true, true, 0, None);
        // Oldest first.
        let order = (self.next..CLIP_WINDOW).chain(0..self.next);
        for j in order {
            let (b, tx) = (self.bits[j], self.times[j]);
            if first.is_none() {
                if b != bits {
                    continue;
                }
                first = Some(tx);
            }
            let x = f64::from_bits(b);
            top &= x.is_nan() || x <= v;
            bottom &= x.is_nan() || x >= v;
            hits += usize::from(b == bits);
        }
        if top || bottom {
            (hits, first.unwrap_or(t))
        } else {
            (0, t)
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Stuck,
    Clipped,
}

#[derive(Debug, Clone)]
struct Open {
    start: f64,
    kind: Kind,
    /// The last sample (index, time) on a plateau at the rail.
    last: (u64, f64),
}

/// The checks, sample by sample, and the veto on actuator alarms.
#[derive(Debug, Clone)]
pub struct Health {
    limits: HealthLimits,
    /// Per output: the current run's value, length and start; its recent reading.
    value: Vec<u64>,
    run: Vec<usize>,
    run_start: Vec<f64>,
    rail: Vec<Rail>,
    open: Vec<Option<Open>>,
    finished: Vec<Vec<SensorAlarm>>,
    changes: Vec<SensorChange>,
    sample: u64,
    /// Per actuator: the sample its alarm came up (before the veto) and its change, and
    /// whether it has been reported.
    up: Vec<Option<(u64, AlarmChange)>>,
    delay: u64,
    /// Per actuator, whether its alarm came on with a sensor alarm on (never reported).
    tainted: Vec<bool>,
    reported: Vec<bool>,
    kept: Vec<AlarmChange>,
    on: Vec<bool>,
    /// Per output, the sample its last alarm ended; samples the residuals remember.
    ended: Vec<Option<u64>>,
    linger: u64,
    /// The intervals the residuals were affected, from an alarm's start until `on` went
    /// false (`None`: still on), of every output.
    spans: Vec<(f64, Option<f64>)>,
    open_span: Vec<Option<usize>>,
}

impl Health {
    /// The checks with these limits, for `r` actuators whose residuals remember `linger`
    /// samples (the longest horizon, the window and the hold).
    pub fn new(limits: &HealthLimits, r: usize, linger: usize) -> Self {
        let q = limits.stuck.len();
        Self {
            limits: limits.clone(),
            value: vec![0; q],
            run: vec![0; q],
            run_start: vec![0.0; q],
            rail: vec![Rail::new(); q],
            open: vec![None; q],
            finished: vec![Vec::new(); q],
            changes: Vec::with_capacity(2 * q),
            sample: 0,
            up: vec![None; r],
            delay: limits.stuck.iter().copied().max().unwrap_or(MIN_STUCK) as u64,
            tainted: vec![false; r],
            reported: vec![false; r],
            kept: Vec::with_capacity(2 * r),
            on: vec![false; q],
            ended: vec![None; q],
            linger: linger as u64,
            spans: Vec::new(),
            open_span: vec![None; q],
        }
    }

    /// Pushes the outputs of one sample at `t` (a non-finite value, a dropout, breaks the
    /// run: dropouts are told elsewhere).
    pub fn push(&mut self, t: f64, y: &[f64]) {
        self.changes.clear();
        let k = self.sample;
        self.sample += 1;
        for (s, &v) in y.iter().enumerate() {
            if !v.is_finite() {
                self.run[s] = 0;
                continue;
            }
            let bits = v.to_bits();
            if self.run[s] > 0 && self.value[s] == bits {
                self.run[s] += 1;
            } else {
                self.value[s] = bits;
                self.run[s] = 1;
                self.run_start[s] = t;
            }
            let (hits, first) = self.rail[s].push(v, t);
            let run = self.run[s];
            let (stuck, clipped) = (self.limits.stuck[s], self.limits.clipped[s]);
            let plateau = hits >= clipped;
            match self.open[s].as_mut() {
                None => {
                    let (kind, start) = if run >= stuck {
                        (Kind::Stuck, self.run_start[s])
                    } else if plateau {
                        (Kind::Clipped, first)
                    } else {
                        continue;
                    };
                    self.open[s] = Some(Open {
                        start,
                        kind,
                        last: (k, t),
                    });
                    self.changes.push(SensorChange::On {
                        sensor: s,
                        t,
                        start,
                        dropout: false,
                    });
                }
                Some(open) => {
                    if run >= stuck {
                        open.kind = Kind::Stuck;
                    }
                    if plateau || run >= stuck {
                        open.last = (k, t);
                    }
                    let over = match open.kind {
                        // The value moved.
                        Kind::Stuck => run == 1,
                        Kind::Clipped => k - open.last.0 >= self.linger,
                    };
                    if over {
                        let end = match open.kind {
                            Kind::Stuck => t,
                            Kind::Clipped => open.last.1,
                        };
                        let alarm = alarm(open, Some(end));
                        self.open[s] = None;
                        self.ended[s] = Some(k);
                        self.finished[s].push(alarm.clone());
                        self.changes.push(SensorChange::Off { sensor: s, alarm });
                    }
                }
            }
        }
        for s in 0..self.on.len() {
            let on = self.open[s].is_some() || self.ended[s].is_some_and(|e| k - e < self.linger);
            match (on, self.open_span[s]) {
                (true, None) => {
                    let start = self.open[s].as_ref().map_or(t, |o| o.start);
                    self.open_span[s] = Some(self.spans.len());
                    self.spans.push((start, None));
                }
                (false, Some(j)) => {
                    self.spans[j].1 = Some(t);
                    self.open_span[s] = None;
                }
                _ => {}
            }
            self.on[s] = on;
        }
    }

    /// The sensor alarm changes of the last push.
    pub fn changes(&self) -> &[SensorChange] {
        &self.changes
    }

    /// Per output, whether its alarm is on or the residuals still remember it.
    pub fn on(&self) -> &[bool] {
        &self.on
    }

    /// Whether actuator `i`'s current alarm has been reported (not vetoed).
    pub fn reported(&self, i: usize) -> bool {
        self.reported[i]
    }

    /// After [`Health::push`], the actuator alarm changes that stand: an `On` is reported
    /// once it has been up for the longest stuck limit with no alarm of these checks on (or
    /// remembered by the residuals) meanwhile; one that saw such an alarm, or whose start
    /// lies where one was, is never reported, and the `Off` of an alarm never reported is
    /// dropped.
    pub fn filter(&mut self, changes: &[AlarmChange]) -> &[AlarmChange] {
        self.filter_behind(changes, 0)
    }

    /// [`Health::filter`] of the changes of a row `behind` rows before the last one pushed
    /// (rows decided again after they were checked: [`crate::monitor::Monitor`]'s first
    /// search).
    pub fn filter_behind(&mut self, changes: &[AlarmChange], behind: u64) -> &[AlarmChange] {
        self.kept.clear();
        let now = self.sample.saturating_sub(1 + behind);
        let vetoed = self.on.iter().any(|&x| x);
        for c in changes {
            match *c {
                AlarmChange::On {
                    actuator, t: start, ..
                } => {
                    self.up[actuator] = Some((now, *c));
                    // Its start (located back in time) among the affected intervals.
                    self.tainted[actuator] = self
                        .spans
                        .iter()
                        .any(|&(a, b)| a <= start && b.is_none_or(|b| start < b));
                }
                AlarmChange::Off { actuator, .. } => {
                    if self.reported[actuator] {
                        self.kept.push(*c);
                    }
                    self.up[actuator] = None;
                    self.reported[actuator] = false;
                    self.tainted[actuator] = false;
                }
            }
        }
        for i in 0..self.up.len() {
            if let (Some((since, change)), false) = (self.up[i], self.reported[i]) {
                self.tainted[i] |= vetoed;
                if !self.tainted[i] && now - since >= self.delay {
                    self.reported[i] = true;
                    self.kept.push(change);
                }
            }
        }
        &self.kept
    }

    /// The alarms so far, per output: the finished ones, then the one still on (end `None`).
    pub fn sensor_alarms(&self) -> Vec<Vec<SensorAlarm>> {
        let mut all = self.finished.clone();
        for (s, o) in self.open.iter().enumerate() {
            all[s].extend(o.as_ref().map(|o| alarm(o, None)));
        }
        all
    }
}

fn alarm(open: &Open, end: Option<f64>) -> SensorAlarm {
    SensorAlarm {
        start: open.start,
        end,
        peak: 0.0,
        kind: match open.kind {
            Kind::Stuck => "stuck",
            Kind::Clipped => "clipped",
        }
        .into(),
        gain: None,
    }
}

/// Sensor alarms of two sources merged per output, in order of start.
pub fn merge(a: Vec<Vec<SensorAlarm>>, b: Vec<Vec<SensorAlarm>>) -> Vec<Vec<SensorAlarm>> {
    let q = a.len().max(b.len());
    let mut a = a;
    a.resize(q, Vec::new());
    for (list, more) in a.iter_mut().zip(b) {
        list.extend(more);
        list.sort_by(|x, y| x.start.total_cmp(&y.start));
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(n: usize, seed: u64) -> Vec<f64> {
        // A deterministic, never-repeating healthy reading.
        (0..n)
            .map(|k| {
                ((k as f64 + seed as f64) * 0.618_033_988_7).sin() * 0.7 + (k as f64 * 0.0173).cos()
            })
            .collect()
    }

    fn run(h: &mut Health, y: &[Vec<f64>], dt: f64) -> Vec<SensorChange> {
        let mut all = Vec::new();
        for k in 0..y[0].len() {
            let row: Vec<f64> = y.iter().map(|c| c[k]).collect();
            h.push(k as f64 * dt, &row);
            all.extend(h.changes().iter().cloned());
        }
        all
    }

    #[test]
    fn limits_follow_the_healthy_runs() {
        let x = [1.0, 1.0, 2.0, 2.0, 2.0, f64::NAN, 2.0, 3.0];
        assert_eq!(longest_run(&x), 3);
        // 3.0 tops the window three times; 2.0 (twice) is no rail when 3.0 lies between.
        let y = [1.0, 3.0, 0.5, 3.0, 2.0, 4.0, 2.0, 3.0, 0.7];
        assert_eq!(rail_hits(&y), 2);
        let y = [5.0, 3.0, 0.5, 3.0, 2.0, 3.0, 0.7, 2.0];
        assert_eq!(rail_hits(&y), 3);
        let quantized: Vec<f64> = noise(2000, 1).iter().map(|v| (v * 4.0).round()).collect();
        let l = limits(&[vec![&noise(2000, 0)[..], &quantized[..]]]);
        assert_eq!((l.healthy_run[0], l.healthy_hits[0]), (1, 1));
        assert_eq!(l.stuck[0], MIN_STUCK);
        assert_eq!(l.clipped[0], MIN_CLIPPED);
        let (lq, hq) = (longest_run(&quantized), rail_hits(&quantized));
        assert!(lq >= 3 && hq > 3, "{lq} {hq}");
        assert_eq!(l.stuck[1], (4 * lq).max(MIN_STUCK));
        assert_eq!(l.clipped[1], 2 * hq + 1);
    }

    #[test]
    fn stuck_and_clipped_are_named_and_healthy_readings_are_not() {
        let dt = 0.001;
        let healthy: Vec<Vec<f64>> = (0..3).map(|s| noise(6000, s)).collect();
        let lim = limits(&[healthy.iter().map(Vec::as_slice).collect()]);
        let mut h = Health::new(&lim, 2, 100);
        assert!(run(&mut h, &healthy, dt).is_empty());
        // Sensor 1 stuck at its value of sample 1000 until 1500; sensor 2 clipped at +-0.9
        // from 3000 to 4000.
        let mut y: Vec<Vec<f64>> = (0..3).map(|s| noise(6000, s + 10)).collect();
        let v = y[1][1000];
        y[1][1000..1500].fill(v);
        for x in &mut y[2][3000..4000] {
            *x = x.clamp(-0.9, 0.9);
        }
        let mut h = Health::new(&lim, 2, 100);
        run(&mut h, &y, dt);
        let alarms = h.sensor_alarms();
        assert!(alarms[0].is_empty(), "{alarms:?}");
        assert_eq!(alarms[1].len(), 1, "{alarms:?}");
        let a = &alarms[1][0];
        assert_eq!(a.kind, "stuck");
        assert!(
            (a.start - 1.0).abs() < 1e-12 && (a.end.unwrap() - 1.5).abs() < 1e-12,
            "{a:?}"
        );
        assert_eq!(alarms[2].len(), 1, "{alarms:?}");
        let c = &alarms[2][0];
        assert_eq!(c.kind, "clipped");
        assert!(
            c.start >= 3.0 && c.start < 3.1 && c.end.unwrap() > 3.9 && c.end.unwrap() <= 4.0,
            "{c:?}"
        );
    }

    #[test]
    fn actuator_alarms_wait_while_a_sensor_is_stuck() {
        let lim = HealthLimits::from_healthy(vec![1], vec![1]);
        let mut h = Health::new(&lim, 1, 5);
        let on = AlarmChange::On {
            actuator: 0,
            t: 0.0,
            level: 2.0,
        };
        // An actuator alarm at sample 0 is held back 10 samples; stuck from 0: on at 9.
        for k in 0..60 {
            h.push(k as f64, &[1.0]);
            let changes = if k == 0 { vec![on] } else { vec![] };
            assert!(h.filter(&changes).is_empty());
        }
        assert!(h.on()[0]);
        // The value moves at 60: the alarm ends, the veto lingers five samples.
        for k in 60..65 {
            h.push(k as f64, &[k as f64]);
            assert!(h.on()[0] && h.filter(&[]).is_empty(), "{k}");
        }
        // The alarm that came on while it was stuck is never reported; one that comes on
        // now is, ten samples later, as it came; one located back into the stuck interval
        // is not.
        let off = AlarmChange::Off {
            actuator: 0,
            alarm: crate::changes::Alarm {
                start: 0.0,
                end: Some(64.0),
                peak: 2.0,
                delivered: None,
                delivered_ci: None,
                explained: None,
                kind: None,
                excitation: None,
            },
        };
        let later = AlarmChange::On {
            actuator: 0,
            t: 66.0,
            level: 3.0,
        };
        for k in 65..80 {
            h.push(k as f64, &[-(k as f64)]);
            let changes = match k {
                65 => vec![off],
                66 => vec![later],
                _ => vec![],
            };
            let kept = h.filter(&changes).to_vec();
            assert_eq!(kept, if k == 76 { vec![later] } else { vec![] }, "{k}");
        }
        assert!(h.reported(0));
        assert_eq!(h.sensor_alarms()[0][0].end, Some(60.0));
        let mut off2 = off;
        if let AlarmChange::Off { alarm, .. } = &mut off2 {
            alarm.start = 66.0;
        }
        assert_eq!(h.filter(&[off2]).to_vec(), vec![off2]);
        let back = AlarmChange::On {
            actuator: 0,
            t: 30.0,
            level: 3.0,
        };
        for k in 80..100 {
            h.push(k as f64, &[-(k as f64)]);
            let changes = if k == 80 { vec![back] } else { vec![] };
            assert!(h.filter(&changes).is_empty(), "{k}");
        }
        assert!(!h.reported(0));
    }
}
