//! From residuals to decisions: a test statistic, thresholds calibrated on healthy records,
//! alarm intervals with hysteresis, and their scoring against known faults.
//!
//! # Statistic
//! The **windowed RMS** of each residual over the last `W` samples, in the residual's own
//! units: `s(k) = sqrt(mean(e(k-W+1 .. k)^2))`. It is defined once the window is full: the
//! first `W - 1` residual samples of a record or stream raise no alarm. A failure
//! raises the mean square at once (the acceleration variant's `b_0 = -N' D_i` passes the
//! actuator's error straight through), so detection takes a few samples, while the window
//! averages the healthy residual's noise down.
//!
//! # Calibration ([`calibrate`])
//! On healthy records the windowed mean square `m(k) = s(k)^2` of each residual is fitted with
//! a scaled chi-square law, `m ~ mean(m) chi2(nu) / nu`, with the effective number of degrees
//! of freedom from its first two moments, `nu = 2 mean(m)^2 / var(m)` (the residual is
//! coloured, so `nu < W`). With a target false-alarm rate `R` per hour and about
//! `3600 / (W dt)` independent windows an hour, the per-window exceedance probability is
//! `P = R W dt / 3600`, and the threshold is `sqrt(mean(m) chi2_(1-P)(nu) / nu)`, raised to
//! at least [`CALIBRATION_MARGIN`] times the largest `s` seen on the calibration records (so
//! that heavier-than-Gaussian tails from model error cannot alarm on healthy data).
//! Quantiles come from statrs (the exact laws, not an approximation).
//!
//! # Alarms ([`AlarmMonitor`], [`alarms`])
//! An alarm starts at the first sample with `s >= threshold`, and ends once `s` has stayed
//! below `release * threshold` for `hold` samples; its end time is the first of those
//! samples (the moment the residual went quiet, known `hold` samples later). One failure
//! gives one alarm, not a flicker. An alarm still on at the end of a record has no end.

pub use crate::calibration::{
    ActuatorCalibration, Calibration, CalibrationError, CalibrationParams,
};
pub use crate::changes::{Alarm, AlarmChange};
pub use crate::stats::{chi2_quantile, normal_quantile, CALIBRATION_MARGIN, MAX_WINDOW};
use imatrix::Equations;
use serde::Serialize;

/// Sliding mean square over a window, O(1) per sample, exact re-summation every window.
#[derive(Debug, Clone)]
struct MeanSquare {
    buf: Vec<f64>,
    head: usize,
    filled: usize,
    sum: f64,
    since_resum: usize,
}

impl MeanSquare {
    fn new(window: usize) -> Self {
        Self {
            buf: vec![0.0; window.max(1)],
            head: 0,
            filled: 0,
            sum: 0.0,
            since_resum: 0,
        }
    }

    fn full(&self) -> bool {
        self.filled == self.buf.len()
    }

    fn push(&mut self, e: f64) -> f64 {
        let sq = e * e;
        let w = self.buf.len();
        self.sum += sq - self.buf[self.head];
        self.buf[self.head] = sq;
        self.head = (self.head + 1) % w;
        self.filled = (self.filled + 1).min(w);
        self.since_resum += 1;
        if self.since_resum >= w {
            // Rounding of the running sum cannot accumulate past one window.
            self.sum = self.buf.iter().sum();
            self.since_resum = 0;
        }
        (self.sum / self.filled as f64).max(0.0)
    }
}

/// Calibrates thresholds from the residuals of healthy records (`records[rec][actuator]`).
pub fn calibrate(
    det: &Equations,
    records: &[Vec<Vec<f64>>],
    params: &CalibrationParams,
) -> Result<Calibration, CalibrationError> {
    params.validate()?;
    let w = params.window;
    let r = det.actuators.len();
    let samples: usize = records
        .iter()
        .map(|rec| rec.first().map_or(0, Vec::len))
        .sum();
    if samples < 10 * w {
        return Err(CalibrationError::TooShort {
            found: samples,
            needed: 10 * w,
        });
    }
    let p_window = (params.false_alarm_rate * w as f64 * det.dt / 3600.0).min(0.5);
    let mut actuators = Vec::with_capacity(r);
    for i in 0..r {
        let (mut e2, mut n) = (0.0, 0usize);
        let mut ms = Vec::new();
        for rec in records {
            let mut m = MeanSquare::new(w);
            for (k, &e) in rec[i].iter().enumerate() {
                e2 += e * e;
                n += 1;
                let v = m.push(e);
                if k + 1 >= w {
                    ms.push(v);
                }
            }
        }
        let name = det.actuators[i].name.clone();
        if e2 == 0.0 {
            return Err(CalibrationError::ZeroResidual(name));
        }
        let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
        let var = ms.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / ms.len().max(1) as f64;
        let dof = if var > 0.0 {
            (2.0 * mean * mean / var).clamp(1.0, w as f64)
        } else {
            w as f64
        };
        let max = ms.iter().copied().fold(0.0f64, f64::max).sqrt();
        let model = (mean * chi2_quantile(1.0 - p_window, dof) / dof).sqrt();
        actuators.push(ActuatorCalibration {
            name,
            healthy_rms: (e2 / n as f64).sqrt(),
            threshold: model.max(CALIBRATION_MARGIN * max),
            dof,
            calibration_max: max,
            contrast: None,
        });
    }
    Ok(Calibration {
        statistic: "windowed_rms".into(),
        window: w,
        hold: params.hold.unwrap_or(w),
        release: params.release,
        false_alarm_rate_per_hour: params.false_alarm_rate,
        samples,
        actuators,
        delivered: None,
        health: None,
    })
}

#[derive(Debug, Clone, Copy)]
enum State {
    Quiet,
    On {
        start: f64,
        peak: f64,
    },
    Releasing {
        start: f64,
        peak: f64,
        since: f64,
        quiet: usize,
    },
}

/// Streaming alarm logic for every actuator: push one residual sample (all actuators), get
/// the alarm changes back. Constant memory, no allocation per sample.
#[derive(Debug, Clone)]
pub struct AlarmMonitor {
    cal: Calibration,
    stats: Vec<MeanSquare>,
    states: Vec<State>,
    changes: Vec<AlarmChange>,
    levels: Vec<f64>,
    on: Vec<bool>,
    /// Per actuator, the factor on its threshold (1 as calibrated).
    factors: Vec<f64>,
}

impl AlarmMonitor {
    /// A monitor with the calibration's thresholds.
    pub fn new(cal: &Calibration) -> Self {
        let r = cal.actuators.len();
        Self {
            stats: (0..r).map(|_| MeanSquare::new(cal.window)).collect(),
            states: vec![State::Quiet; r],
            changes: Vec::with_capacity(2 * r),
            levels: vec![0.0; r],
            on: vec![false; r],
            cal: cal.clone(),
            factors: vec![1.0; r],
        }
    }

    /// Multiplies each actuator's threshold (and its release level) by `factors[i]` from
    /// the next push on (the detectors changed and carry more sensor noise than those
    /// calibrated; [`crate::drift::noise_factors`]). Missing or non-finite factors are 1.
    pub fn set_threshold_factors(&mut self, factors: &[f64]) {
        for (i, f) in self.factors.iter_mut().enumerate() {
            *f = factors
                .get(i)
                .copied()
                .filter(|v| v.is_finite() && *v > 0.0)
                .unwrap_or(1.0);
        }
    }

    /// The windowed RMS of each actuator after the last push.
    pub fn levels(&self) -> &[f64] {
        &self.levels
    }

    /// The alarm changes of the last push.
    pub fn changes(&self) -> &[AlarmChange] {
        &self.changes
    }

    /// Per actuator, whether its alarm is on (or releasing) after the last push.
    pub fn on(&self) -> &[bool] {
        &self.on
    }

    /// Pushes the residuals of one sample at time `t`; returns the alarm changes it caused.
    pub fn push(&mut self, t: f64, residuals: &[f64]) -> &[AlarmChange] {
        self.changes.clear();
        for (i, &e) in residuals.iter().enumerate().take(self.states.len()) {
            let level = self.stats[i].push(e).sqrt();
            self.levels[i] = level;
            if !self.stats[i].full() {
                continue;
            }
            let thr = self.cal.actuators[i].threshold * self.factors[i];
            let release = self.cal.release * thr;
            self.states[i] = match self.states[i] {
                State::Quiet if level >= thr => {
                    self.changes.push(AlarmChange::On {
                        actuator: i,
                        t,
                        level,
                    });
                    State::On {
                        start: t,
                        peak: level,
                    }
                }
                State::Quiet => State::Quiet,
                State::On { start, peak } if level < release => {
                    self.release_or_hold(i, start, peak, t, 1)
                }
                State::On { start, peak } => State::On {
                    start,
                    peak: peak.max(level),
                },
                State::Releasing { start, peak, .. } if level >= release => State::On {
                    start,
                    peak: peak.max(level),
                },
                State::Releasing {
                    start,
                    peak,
                    since,
                    quiet,
                } => self.release_or_hold(i, start, peak, since, quiet + 1),
            };
            self.on[i] = !matches!(self.states[i], State::Quiet);
        }
        &self.changes
    }

    fn release_or_hold(
        &mut self,
        i: usize,
        start: f64,
        peak: f64,
        since: f64,
        quiet: usize,
    ) -> State {
        if quiet >= self.cal.hold {
            self.changes.push(AlarmChange::Off {
                actuator: i,
                alarm: Alarm::new(start, Some(since), peak),
            });
            State::Quiet
        } else {
            State::Releasing {
                start,
                peak,
                since,
                quiet,
            }
        }
    }

    /// The alarms still on (end `None`), per actuator.
    pub fn open_alarms(&self) -> Vec<Option<Alarm>> {
        self.states
            .iter()
            .map(|s| match *s {
                State::Quiet => None,
                State::On { start, peak } | State::Releasing { start, peak, .. } => {
                    Some(Alarm::new(start, None, peak))
                }
            })
            .collect()
    }
}

/// The windowed RMS statistic of each residual, sample by sample (what the thresholds
/// apply to).
pub fn levels(cal: &Calibration, residuals: &[Vec<f64>]) -> Vec<Vec<f64>> {
    residuals
        .iter()
        .map(|e| {
            let mut m = MeanSquare::new(cal.window);
            e.iter().map(|&v| m.push(v).sqrt()).collect()
        })
        .collect()
}

/// The alarms of a whole record (`time[k]`, `residuals[actuator][k]`), per actuator.
pub fn alarms(cal: &Calibration, time: &[f64], residuals: &[Vec<f64>]) -> Vec<Vec<Alarm>> {
    let r = cal.actuators.len();
    let mut mon = AlarmMonitor::new(cal);
    let mut out = vec![Vec::new(); r];
    let mut sample = vec![0.0; r];
    for (k, &t) in time.iter().enumerate() {
        for (i, s) in sample.iter_mut().enumerate() {
            *s = residuals[i][k];
        }
        for change in mon.push(t, &sample) {
            if let AlarmChange::Off { actuator, alarm } = *change {
                out[actuator].push(alarm);
            }
        }
    }
    for (i, open) in mon.open_alarms().into_iter().enumerate() {
        if let Some(a) = open {
            out[i].push(a);
        }
    }
    out
}

/// How alarms compare with known fault intervals.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Score {
    /// Fault intervals with at least one alarm of their actuator overlapping them.
    pub detected: usize,
    /// Fault intervals without.
    pub missed: usize,
    /// Per detected interval, the first overlapping alarm's start minus the interval's start, s.
    pub delays: Vec<f64>,
    /// Per detected interval, the end of the last overlapping alarm minus the interval's end,
    /// s (`None` when that alarm is still on at the end of the record).
    pub end_lags: Vec<Option<f64>>,
    /// Fault intervals with more than one alarm of their actuator.
    pub split: usize,
    /// Alarms that overlap none of their actuator's intervals.
    pub false_alarms: usize,
    /// Of those, alarms that overlap another actuator's interval (a failure blamed on the
    /// wrong actuator).
    pub isolation_errors: usize,
    /// Total alarm time outside the actuator's own intervals, s.
    pub false_alarm_time: f64,
}

/// Scores the alarms (`alarms[actuator]`) against the fault intervals
/// (`faults[actuator] = [(start, end), ...]`). An alarm counts as overlapping an interval
/// when it overlaps `[start, end + grace]`: a residual stays lit for the horizon after the
/// actuator recovers, so `grace` is usually a little more than `p dt` plus the window.
/// `record_end` closes alarms still on.
pub fn score(
    alarms: &[Vec<Alarm>],
    faults: &[Vec<(f64, f64)>],
    grace: f64,
    record_end: f64,
) -> Score {
    let mut s = Score::default();
    let overlaps = |a: &Alarm, (f0, f1): (f64, f64)| {
        a.start <= f1 + grace && a.end.unwrap_or(record_end) >= f0
    };
    for (i, own) in faults.iter().enumerate() {
        let mine = alarms.get(i).map_or(&[][..], Vec::as_slice);
        for &iv in own {
            let hits: Vec<&Alarm> = mine.iter().filter(|a| overlaps(a, iv)).collect();
            match (hits.first(), hits.last()) {
                (Some(first), Some(last)) => {
                    s.detected += 1;
                    s.delays.push(first.start - iv.0);
                    s.end_lags.push(last.end.map(|e| e - iv.1));
                    if hits.len() > 1 {
                        s.split += 1;
                    }
                }
                _ => s.missed += 1,
            }
        }
    }
    for (i, mine) in alarms.iter().enumerate() {
        let own = faults.get(i).map_or(&[][..], Vec::as_slice);
        for a in mine {
            if own.iter().any(|&iv| overlaps(a, iv)) {
                // Alarm time past the grace period still counts as false.
                continue;
            }
            s.false_alarms += 1;
            s.false_alarm_time += a.end.unwrap_or(record_end) - a.start;
            let elsewhere = faults
                .iter()
                .enumerate()
                .any(|(j, f)| j != i && f.iter().any(|&iv| overlaps(a, iv)));
            if elsewhere {
                s.isolation_errors += 1;
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_tables() {
        assert!((normal_quantile(0.975) - 1.959_963_985).abs() < 1e-8);
        assert!((normal_quantile(0.999) - 3.090_232_306).abs() < 1e-8);
        assert!((normal_quantile(1e-7) + 5.199_337_582).abs() < 1e-8);
        // chi2 tables: nu = 10, p = 0.999 -> 29.588; nu = 4, p = 0.99 -> 13.277.
        assert!((chi2_quantile(0.999, 10.0) / 29.588 - 1.0).abs() < 2e-5);
        assert!((chi2_quantile(0.99, 4.0) / 13.277 - 1.0).abs() < 5e-5);
    }

    /// For an even number of degrees of freedom `2k` the chi-square survival function has a
    /// closed form, `exp(-x/2) sum_(j<k) (x/2)^j / j!`: the quantiles the calibration uses
    /// (tail probabilities down to 1e-9) must invert it.
    #[test]
    fn chi2_quantile_inverts_the_closed_form_tail() {
        let survival = |x: f64, k: usize| {
            let (mut term, mut sum) = (1.0, 0.0);
            for j in 0..k {
                if j > 0 {
                    term *= x / 2.0 / j as f64;
                }
                sum += term;
            }
            (-x / 2.0).exp() * sum
        };
        for k in [1usize, 2, 5, 16] {
            for tail in [0.1, 1e-3, 1e-6, 1e-9] {
                let x = chi2_quantile(1.0 - tail, 2.0 * k as f64);
                let got = survival(x, k);
                assert!(
                    (got / tail - 1.0).abs() < 1e-4,
                    "nu = {}, tail {tail}: quantile {x} has tail {got}",
                    2 * k
                );
            }
        }
    }

    fn one_output_detector() -> Equations {
        Equations {
            dt: 0.001,
            variant: imatrix::Variant::Acceleration,
            horizon: 1,
            states: 1,
            inputs: vec!["u1".into()],
            outputs: vec!["y".into()],
            rel_tol: 1e-10,
            taper: 1.0,
            actuators: vec![imatrix::ActuatorEquation {
                name: "u1".into(),
                n: vec![1.0],
                a: vec![vec![1.0], vec![0.0]],
                b: vec![0.0, 0.0],
                diagnostics: imatrix::Diagnostics {
                    eq9_residual: 0.0,
                    rank: 1,
                    unknowns: 1,
                    equations: 1,
                    cutoff: 0.0,
                    singular_values: vec![1.0],
                    gain: 1.0,
                    ignored_direct_term: 0.0,
                    noise_gain: 1.0,
                },
            }],
        }
    }

    /// The threshold against a computation that shares nothing with the code: for white
    /// Gaussian residuals of standard deviation `sigma`, `W` times the windowed mean square
    /// over `sigma^2` is exactly chi-square with `W` degrees of freedom, so the threshold is
    /// `sigma sqrt(chi2_(1-P)(W) / W)` with `P = R W dt / 3600`, or the margin times the
    /// largest windowed RMS (summed here window by window) if that is higher. Each is checked
    /// at a setting where it is the one that decides; a tripled (or halved) threshold fails.
    #[test]
    fn calibration_threshold_matches_an_independent_computation() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let det = one_output_detector();
        let sigma = 0.37;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let e: Vec<f64> = (0..400_000)
            .map(|_| {
                let z: f64 = StandardNormal.sample(&mut rng);
                sigma * z
            })
            .collect();
        let brute_max = |w: usize| {
            e.windows(w)
                .map(|win| (win.iter().map(|v| v * v).sum::<f64>() / w as f64).sqrt())
                .fold(0.0, f64::max)
        };
        // Very rare false alarms on a short window: the chi-square quantile decides (upper
        // tail P = 1e-6 * 4 * 1e-3 / 3600 = 1.1e-12).
        let calibrated = |window: usize, false_alarm_rate: f64| {
            let params = CalibrationParams {
                window,
                false_alarm_rate,
                ..Default::default()
            };
            calibrate(&det, &[vec![e.clone()]], &params).unwrap()
        };
        let (w, rate) = (4, 1e-6);
        let c = calibrated(w, rate);
        let p = rate * w as f64 * det.dt / 3600.0;
        let expected = sigma * (chi2_quantile(1.0 - p, w as f64) / w as f64).sqrt();
        assert!(
            expected > CALIBRATION_MARGIN * brute_max(w),
            "the quantile decides here: {expected} vs {}",
            CALIBRATION_MARGIN * brute_max(w)
        );
        let got = c.actuators[0].threshold;
        assert!((got / expected - 1.0).abs() < 0.03, "{got} vs {expected}");
        assert!((c.actuators[0].dof / w as f64 - 1.0).abs() < 0.1);
        // Frequent false alarms allowed: the margin over the largest healthy level decides.
        let (w, rate) = (16, 3600.0 / (16.0 * 0.001) * 0.2);
        let c = calibrated(w, rate);
        let expected = CALIBRATION_MARGIN * brute_max(w);
        let got = c.actuators[0].threshold;
        assert!((got / expected - 1.0).abs() < 1e-9, "{got} vs {expected}");
        assert!((c.actuators[0].calibration_max / brute_max(w) - 1.0).abs() < 1e-9);
        assert!((c.actuators[0].healthy_rms / sigma - 1.0).abs() < 0.01);
    }

    fn cal(threshold: f64, window: usize, hold: usize) -> Calibration {
        Calibration {
            statistic: "windowed_rms".into(),
            window,
            hold,
            release: 0.7,
            false_alarm_rate_per_hour: 0.1,
            samples: 0,
            delivered: None,
            health: None,
            actuators: vec![ActuatorCalibration {
                name: "u1".into(),
                healthy_rms: 1.0,
                threshold,
                dof: 1.0,
                calibration_max: 1.0,
                contrast: None,
            }],
        }
    }

    #[test]
    fn one_failure_gives_one_alarm_with_its_times() {
        let time: Vec<f64> = (0..1000).map(|k| k as f64 * 0.01).collect();
        // Healthy level 1, a burst of level 20 from 3.0 to 5.0 s with a dip in the middle.
        let e: Vec<f64> = time
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
                if (3.0..5.0).contains(&t) && !(4.0..4.03).contains(&t) {
                    20.0 * sign
                } else {
                    sign
                }
            })
            .collect();
        let a = alarms(&cal(5.0, 4, 4), &time, &[e]);
        assert_eq!(a[0].len(), 1, "{a:?}");
        let al = a[0][0];
        assert!((al.start - 3.0).abs() < 0.005, "{al:?}");
        let end = al.end.unwrap();
        assert!(end > 5.0 && end < 5.05, "{al:?}");
        assert!((al.peak - 20.0).abs() < 1e-9);
    }

    #[test]
    fn an_alarm_on_at_the_end_has_no_end() {
        let time: Vec<f64> = (0..100).map(|k| k as f64).collect();
        let e: Vec<f64> = (0..100).map(|k| if k > 90 { 10.0 } else { 0.0 }).collect();
        let a = alarms(&cal(1.0, 2, 2), &time, &[e]);
        assert_eq!(a[0], vec![Alarm::new(91.0, None, 10.0)]);
    }

    #[test]
    fn scoring_counts_each_kind_of_outcome() {
        let al = |s: f64, e: f64| Alarm::new(s, Some(e), 1.0);
        let alarms = vec![
            vec![al(10.1, 15.2), al(30.0, 30.5), al(31.0, 35.1)],
            vec![al(12.0, 13.0), al(40.0, 41.0)],
        ];
        let faults = vec![vec![(10.0, 15.0), (30.0, 35.0), (45.0, 46.0)], vec![]];
        let s = score(&alarms, &faults, 0.5, 50.0);
        assert_eq!((s.detected, s.missed, s.split), (2, 1, 1));
        assert!((s.delays[0] - 0.1).abs() < 1e-12 && s.delays[1] == 0.0);
        assert_eq!(s.false_alarms, 2);
        assert_eq!(
            s.isolation_errors, 1,
            "u2's alarm at 12 s lies in u1's fault"
        );
        assert!((s.false_alarm_time - 2.0).abs() < 1e-12);
    }

    #[test]
    fn calibration_threshold_exceeds_healthy_levels() {
        let det = one_output_detector();
        // Deterministic pseudo-noise.
        let mut x = 0.5f64;
        let e: Vec<f64> = (0..200_000)
            .map(|_| {
                x = (x * 3.9 * (1.0 - x)).clamp(1e-9, 1.0 - 1e-9);
                x - 0.5
            })
            .collect();
        let c = calibrate(&det, &[vec![e.clone()]], &CalibrationParams::default()).unwrap();
        let a = &c.actuators[0];
        assert!(a.threshold >= CALIBRATION_MARGIN * a.calibration_max);
        let time: Vec<f64> = (0..e.len()).map(|k| k as f64 * 0.001).collect();
        assert!(alarms(&c, &time, &[e])[0].is_empty());
        let short = calibrate(&det, &[vec![vec![0.1; 100]]], &CalibrationParams::default());
        assert!(matches!(short, Err(CalibrationError::TooShort { .. })));
    }
}
