//! How much of its command an actuator delivers (method.md section 8).
//!
//! With the signature `s_i(k) = sum_m b_m ubar_i(k-m)` (the commanded input through the
//! detector's own input polynomial), an actuator that delivers a fraction `g` of its command
//! leaves the residual `e_i = (1 - g) s_i + w_i`, `w_i` the healthy residual. Over a window of
//! `W` samples the least-squares (matched-filter) estimate is
//!
//! $$\hat g = \frac{1 - \sum e_i s_i / \sum s_i^2}{1 - \beta_i}$$
//!
//! where `beta_i`, measured on the healthy calibration records as `sum e s / sum s^2` over all
//! of them, is the part of the model error that follows the actuator's own force (zero for
//! an exact model): it scales with what is delivered, `sum e s / sum s^2 = (1 - g) + g beta`,
//! hence the division (a subtraction would be right only at `g = 1` and `g = -1`; on the truss
//! test bed the division took the estimate of a 90% delivery from 0.897 to 0.900 and of a
//! total failure from 0.010 to 0.000). Its explained energy is
//! `R^2 = (sum e s)^2 / (sum s^2 sum e^2)`.
//!
//! # Uncertainty
//! `w_i` is coloured, so the variance of `g_hat` is not `var(w) / sum s^2`. The calibration
//! measures it: per window length, `c_W = mean((sum e s / sum s^2 - beta)^2) mean(sum s^2)`
//! over the healthy windows, and a window with signature energy `S` gets the standard
//! deviation `sd = sqrt(c_W / S)` of `sum e s / sum s^2` (so a weaker excitation widens the
//! interval), the 95% interval `g_hat +- 1.96 sd / (1 - beta)`, and the test statistic
//! `z = (sum e s / sum s^2 - beta) / sd`. An alarm's estimate uses the samples of its
//! interval whose whole history (`p` samples) lies inside it, where `e = (1 - g) s` holds
//! exactly; its interval covers the noise, not a model error that differs from `beta`.
//!
//! # Test
//! Several windows at once ([`WINDOW_SECONDS`]: a short one catches a large loss within a
//! fraction of 0.1 s, a long one a small loss): the delivered-fraction alarm is on while some
//! window has `|z| >= h_W`, with `h_W` the two-sided normal quantile for the window's share
//! of the target false-alarm rate (`P = (R / windows) W dt / 3600`), at least
//! [`crate::stats::CALIBRATION_MARGIN`] times the largest healthy `|z|`. Since `c_W` is
//! measured on only `n = N / W` independent healthy windows, intervals and `z` use its upper
//! 95% confidence bound, `c_W n / chi2_0.05(n)`. The minimum loss
//! detectable 95% of the time within a window is `(h_W + 1.645) sigma_W` (`sigma_W` the
//! healthy spread at the calibration's excitation).
//!
//! # Alarm times
//! A window sees a change only once it holds enough of it, and keeps seeing it until it has
//! left: the times an alarm reports are located in the recent history instead, as the split
//! that the signature explains best (a change point of the regression `e = c s`): the start
//! maximises `(sum_(k >= k0) e s)^2 / sum_(k >= k0) s^2` over the last longest window, the end
//! maximises the same over `[start, k1)`.

use serde::{Deserialize, Serialize};

/// The window lengths of the estimate, seconds (at least [`MIN_WINDOWS`] samples each).
pub const WINDOW_SECONDS: [f64; 3] = [0.1, 0.5, 1.0];

/// The fewest samples in each window of [`WINDOW_SECONDS`], for slowly sampled systems.
pub const MIN_WINDOWS: [usize; 3] = [8, 40, 80];

/// The fewest independent windows of a length the calibration records must hold for that
/// window to be used.
pub const MIN_INDEPENDENT: usize = 5;

/// Two-sided 95% normal quantile.
const Z95: f64 = 1.959_963_984_540_054;

/// One-sided 95% normal quantile (the minimum detectable loss's power).
const Z95_ONE_SIDED: f64 = 1.644_853_626_951_472_2;

/// The longer windows a slow structure gets, seconds ([`windows_up_to`]): a structure whose
/// first period is a good part of a second averages its healthy residual out only over many
/// periods, and 1 s of a 3 Hz bridge is three of them.
pub const LONG_WINDOW_SECONDS: [f64; 8] = [2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0];

/// The windows, in samples, at sample time `dt`: [`default_windows`], then those of
/// [`LONG_WINDOW_SECONDS`] no longer than `longest` seconds (and longer than the last).
pub fn windows_up_to(dt: f64, longest: Option<f64>) -> Vec<usize> {
    let mut out = default_windows(dt);
    let Some(longest) = longest.filter(|t| !t.is_nan()) else {
        return out;
    };
    for &t in &LONG_WINDOW_SECONDS {
        let w = (t / dt).round();
        let last = out.last().copied().unwrap_or(0);
        if t > longest * (1.0 + 1e-9) || !w.is_finite() || w > crate::stats::MAX_WINDOW as f64 {
            break;
        }
        if w as usize > last {
            out.push(w as usize);
        }
    }
    out
}

/// The windows, in samples, at sample time `dt`.
pub fn default_windows(dt: f64) -> Vec<usize> {
    WINDOW_SECONDS
        .iter()
        .zip(MIN_WINDOWS)
        .map(|(&t, min)| {
            let w = (t / dt).round();
            if w.is_finite() && w >= min as f64 {
                (w as usize).min(crate::stats::MAX_WINDOW)
            } else {
                min
            }
        })
        .collect()
}

/// The delivered-fraction calibration of one window length of one actuator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowCalibration {
    /// Window, samples.
    pub window: usize,
    /// `c_W = mean((g_hat - 1)^2) mean(sum s^2)` on the healthy records, raised to the upper
    /// 95% confidence bound given the independent windows it was measured on.
    pub variance_scale: f64,
    /// Mean signature energy `sum s^2` of a healthy window.
    pub signature_energy: f64,
    /// Healthy spread of `g_hat` (one standard deviation) at that energy.
    pub healthy_sd: f64,
    /// Alarm threshold on `|z|`.
    pub threshold: f64,
    /// Largest healthy `|z|` seen.
    pub calibration_max: f64,
    /// Smallest loss `1 - g` caught 95% of the time within one window, `(h + 1.645) sd`.
    pub min_detectable_loss: f64,
    /// The largest signature energy of one healthy window: how hard the healthy records
    /// drove the structure at most ([`Estimate::excitation`]). `None` in files written
    /// before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signature_max: Option<f64>,
}

/// The delivered-fraction calibration of one actuator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActuatorDelivered {
    /// Input name.
    pub name: String,
    /// `beta_i`: `sum e s / sum s^2` over all the healthy samples (model error correlated
    /// with the command), subtracted from every estimate.
    pub bias: f64,
    /// One entry per window, shortest first.
    pub windows: Vec<WindowCalibration>,
    /// Mean square of the healthy residual less its bias part, `mean((e - beta s)^2)`: what
    /// an alarm's misfit is measured against ([`widened`]). `None` in files written before
    /// it (intervals as calibrated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_mean_square: Option<f64>,
}

/// The delivered-fraction part of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeliveredCalibration {
    /// Window lengths, samples, shortest first.
    pub windows: Vec<usize>,
    /// Samples the quiet spell that ends an alarm lasts (the shortest window).
    pub hold: usize,
    /// One entry per actuator, in the detector's order.
    pub actuators: Vec<ActuatorDelivered>,
}

impl ActuatorDelivered {
    /// Half-width of the band of delivered fractions around 1 that raises no alarm on the
    /// longest window, at the calibration's signature energy.
    pub fn no_alarm_band(&self) -> f64 {
        self.windows.last().map_or(0.0, |w| {
            w.threshold * (w.variance_scale / w.signature_energy).sqrt() / (1.0 - self.bias).abs()
        })
    }
}

impl DeliveredCalibration {
    /// The longest window, samples.
    pub fn longest(&self) -> usize {
        self.windows.iter().copied().max().unwrap_or(1)
    }

    /// Checks the sizes; a message for the first problem.
    pub fn validate(&self, names: &[String]) -> Result<(), String> {
        if self.windows.is_empty()
            || self
                .windows
                .iter()
                .chain([&self.hold])
                .any(|&w| !(1..=crate::stats::MAX_WINDOW).contains(&w))
        {
            return Err(format!(
                "calibration.delivered: windows and hold must be 1..={} samples",
                crate::stats::MAX_WINDOW
            ));
        }
        if self.actuators.len() != names.len()
            || self.actuators.iter().zip(names).any(|(a, n)| &a.name != n)
        {
            return Err(
                "calibration.delivered: one entry per input, in the order of inputs, is expected"
                    .into(),
            );
        }
        for a in &self.actuators {
            let ok = a.bias.is_finite()
                && a.windows.len() == self.windows.len()
                && a.windows.iter().zip(&self.windows).all(|(c, &w)| {
                    c.window == w
                        && c.variance_scale.is_finite()
                        && c.variance_scale > 0.0
                        && c.threshold.is_finite()
                        && c.threshold > 0.0
                });
            if !ok {
                return Err(format!(
                    "calibration.delivered: actuator {:?} needs a finite bias and, per window, positive finite variance_scale and threshold",
                    a.name
                ));
            }
        }
        Ok(())
    }
}

/// Sliding sums of `e s`, `s^2`, `e^2` over one window, exactly re-summed once a window.
#[derive(Debug, Clone)]
struct Sums {
    w: usize,
    es: f64,
    ss: f64,
    ee: f64,
    since: usize,
}

/// The recent history of one actuator's products `e s`, `s^2`, `e^2`, and its window sums.
#[derive(Debug, Clone)]
struct History {
    /// `[e s, s^2, e^2]` per sample, a ring.
    p: Vec<[f64; 3]>,
    /// Index of the next write.
    head: usize,
    /// Samples pushed (saturating at the capacity).
    filled: usize,
    sums: Vec<Sums>,
}

impl History {
    fn new(windows: &[usize], cap: usize) -> Self {
        Self {
            p: vec![[0.0; 3]; cap.max(1)],
            head: 0,
            filled: 0,
            sums: windows
                .iter()
                .map(|&w| Sums {
                    w,
                    es: 0.0,
                    ss: 0.0,
                    ee: 0.0,
                    since: 0,
                })
                .collect(),
        }
    }

    fn cap(&self) -> usize {
        self.p.len()
    }

    /// Ring index of the sample `back` steps ago (0: the last pushed; `back < cap`).
    #[inline]
    fn index(&self, back: usize) -> usize {
        if back < self.head {
            self.head - 1 - back
        } else {
            self.head + self.cap() - 1 - back
        }
    }

    /// The products of the sample `back` steps ago.
    #[inline]
    fn at(&self, back: usize) -> [f64; 3] {
        self.p[self.index(back)]
    }

    fn push(&mut self, e: f64, s: f64) {
        let new = [e * s, s * s, e * e];
        let cap = self.cap();
        self.p[self.head] = new;
        self.head = if self.head + 1 == cap {
            0
        } else {
            self.head + 1
        };
        self.filled = (self.filled + 1).min(cap);
        for j in 0..self.sums.len() {
            let w = self.sums[j].w;
            let old = (self.filled > w).then(|| self.at(w));
            let resum = self.sums[j].since + 1 >= w;
            // Rounding of the running sums cannot accumulate past one window.
            let exact = resum.then(|| self.newest(w));
            let sums = &mut self.sums[j];
            if let Some((es, ss, ee)) = exact {
                (sums.es, sums.ss, sums.ee, sums.since) = (es, ss, ee, 0);
                continue;
            }
            sums.es += new[0];
            sums.ss += new[1];
            sums.ee += new[2];
            if let Some(old) = old {
                sums.es -= old[0];
                sums.ss -= old[1];
                sums.ee -= old[2];
            }
            sums.since += 1;
        }
    }

    /// `(sum e s, sum s^2, sum e^2)` of window `j`, once full.
    fn window(&self, j: usize) -> Option<(f64, f64, f64)> {
        let s = &self.sums[j];
        (self.filled >= s.w).then(|| (s.es, s.ss.max(0.0), s.ee.max(0.0)))
    }

    /// Of the last `len` samples, how many (counted back from the newest) the change point
    /// puts after the onset: the `n` maximising `(sum (e s - bias s^2))^2 / sum s^2` over
    /// the newest `n`.
    fn onset(&self, len: usize, bias: f64) -> usize {
        let len = len.min(self.filled);
        let (mut es, mut ss, mut best, mut at) = (0.0, 0.0, -1.0, len);
        for back in 0..len {
            let v = self.at(back);
            es += v[0] - bias * v[1];
            ss += v[1];
            if ss > 0.0 && es * es / ss > best {
                best = es * es / ss;
                at = back + 1;
            }
        }
        at
    }

    /// Of the last `len` samples, how many (counted back from the newest) a change of the
    /// residual's regression on the signature puts after the onset, with neither side's
    /// coefficient known: the `n` maximising the likelihood ratio of two coefficients against
    /// one, `(b_new - b_old)^2 ss_new ss_old / (ss_new + ss_old)` (`b = sum e s / sum s^2`
    /// and `ss = sum s^2` of the newest `n` and of the `len - n` before them). Where a local
    /// change sets the residual's part that follows the force, a baseline learnt earlier may
    /// no longer be the one just before the loss ([`History::onset`] with it then runs back
    /// to the history's oldest sample); `len` where no split has signature on both sides.
    fn onset_split(&self, len: usize) -> usize {
        let len = len.min(self.filled);
        let (mut all_es, mut all_ss) = (0.0, 0.0);
        for back in 0..len {
            let v = self.at(back);
            all_es += v[0];
            all_ss += v[1];
        }
        let (mut es, mut ss, mut best, mut at) = (0.0, 0.0, -1.0, len);
        // The older side at least 15% of the stretch: the ratio's maximum under no change
        // sits at the ends (a few samples' coefficient is anything).
        let newest = len - (len as f64 * 0.15).ceil() as usize;
        for back in 0..newest.min(len.saturating_sub(1)) {
            let v = self.at(back);
            es += v[0];
            ss += v[1];
            let (old_es, old_ss) = (all_es - es, all_ss - ss);
            if ss > 0.0 && old_ss > 0.0 {
                let gap = es / ss - old_es / old_ss;
                let lr = gap * gap * ss * old_ss / (ss + old_ss);
                if lr > best {
                    best = lr;
                    at = back + 1;
                }
            }
        }
        at
    }

    /// Of the last `len` samples (oldest at the change's start), how many the change covers,
    /// counted from the oldest: the `n` maximising `(sum (e s - bias s^2))^2 / sum s^2` over
    /// the oldest `n`.
    fn extent(&self, len: usize, bias: f64) -> usize {
        let len = len.min(self.filled);
        let (mut es, mut ss, mut best, mut at) = (0.0, 0.0, -1.0, len);
        for n in 0..len {
            let v = self.at(len - 1 - n);
            es += v[0] - bias * v[1];
            ss += v[1];
            if ss > 0.0 && es * es / ss > best {
                best = es * es / ss;
                at = n + 1;
            }
        }
        at
    }

    /// Sums over the newest `n` samples.
    fn newest(&self, n: usize) -> (f64, f64, f64) {
        let mut acc = [0.0; 3];
        for back in 0..n.min(self.filled) {
            let v = self.at(back);
            acc[0] += v[0];
            acc[1] += v[1];
            acc[2] += v[2];
        }
        (acc[0], acc[1], acc[2])
    }
}

/// An estimate of the delivered fraction over some samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// `g_hat`.
    pub delivered: f64,
    /// 95% interval.
    pub ci: [f64; 2],
    /// `R^2`, the fraction of the residual's energy the signature explains.
    pub explained: f64,
    /// `(1 - g_hat) / sd`.
    pub z: f64,
    /// The RMS of what the signature leaves of the residual over the interval, over the
    /// healthy records' ([`widened`]; 1: at the healthy level); `None` where not measured.
    pub misfit: Option<f64>,
    /// The RMS of the signature over the interval over its largest in one window of the
    /// calibration records (the longest window's; the mean level in older files): above 1,
    /// the command is stronger than anything the healthy records had. `None` where not
    /// measured. A structure driven much harder than its healthy records (an earthquake
    /// stronger than those a bridge's detector learnt from) may respond otherwise than the
    /// model says.
    pub excitation: Option<f64>,
}

/// The estimate from sums `(sum e s, sum s^2, sum e^2)` with bias `bias` and variance scale
/// `c`; `None` without signature energy.
pub fn estimate(sums: (f64, f64, f64), bias: f64, c: f64) -> Option<Estimate> {
    let (es, ss, ee) = sums;
    if ss.is_nan() || ss <= 0.0 {
        return None;
    }
    // es / ss = (1 - g) + g beta: the model error that follows the applied force scales
    // with what is delivered.
    let ratio = es / ss;
    let scale = 1.0 - bias;
    let sd = (c / ss).sqrt();
    let g = (1.0 - ratio) / scale;
    let sd_g = sd / scale.abs();
    let loss = ratio - bias;
    Some(Estimate {
        delivered: g,
        ci: [g - Z95 * sd_g, g + Z95 * sd_g],
        explained: if ee > 0.0 {
            (es * es / (ss * ee)).min(1.0)
        } else {
            0.0
        },
        z: if sd > 0.0 { loss / sd } else { 0.0 },
        misfit: None,
        excitation: None,
    })
}

/// `est`, over `n` samples with sums `(sum e s, sum s^2, sum e^2)`, its interval widened by
/// the misfit: the residual the signature leaves, `(sum e^2 - (sum e s)^2 / sum s^2) / n`,
/// against the healthy one's mean square `healthy` (by its square root where larger). On a
/// gain fault the signature explains the residual and the interval is the calibrated one;
/// where it does not (a command replaced by an unrelated signal: on the shake table 0.03% of
/// the residual explained, the estimate 0.94 with a calibrated interval of 0.58-1.30) the
/// estimate is a chance correlation, and the interval says so.
pub fn widened(est: Estimate, sums: (f64, f64, f64), n: usize, healthy: Option<f64>) -> Estimate {
    let (es, ss, ee) = sums;
    let Some(h) = healthy.filter(|h| *h > 0.0 && h.is_finite()) else {
        return est;
    };
    if n == 0 || ss <= 0.0 {
        return est;
    }
    let left = ((ee - es * es / ss) / n as f64).max(0.0);
    let misfit = (left / h).sqrt();
    if !misfit.is_finite() {
        return est;
    }
    let factor = misfit.max(1.0);
    let [lo, hi] = est.ci;
    let g = est.delivered;
    Estimate {
        ci: [g - (g - lo) * factor, g + (hi - g) * factor],
        misfit: Some(misfit),
        ..est
    }
}

/// The loss a window must see (its minimum detectable loss, every actuator) for no longer
/// window to be added ([`calibrate`]).
pub const LONG_WINDOW_UNTIL: f64 = 0.5;

/// Calibrates the delivered-fraction test from healthy records: `residuals[rec][actuator]`
/// and `signatures[rec][actuator]` (aligned), target `false_alarm_rate` per hour shared
/// among the windows. The windows are [`default_windows`] and, while the longest so far
/// cannot see a [`LONG_WINDOW_UNTIL`] loss of every actuator, the next of
/// [`windows_up_to`] `longest` seconds; only those the records hold [`MIN_INDEPENDENT`]
/// times. A long window merges faults less than its length apart and keeps an alarm on for
/// its length after the fault (the end is located all the same), so it is there only where
/// the structure needs it: none on the truss and the Section III system, whose 1 s windows
/// see a 5% loss; 2 and 5 s on the Meloland overpass, whose 1 s window sees no total
/// failure. An error for an actuator whose signature is zero, or records too short for even
/// the shortest window.
pub fn calibrate(
    names: &[String],
    dt: f64,
    residuals: &[Vec<Vec<f64>>],
    signatures: &[Vec<Vec<f64>>],
    false_alarm_rate: f64,
    longest: Option<f64>,
) -> Result<DeliveredCalibration, String> {
    // Only windows the records hold at least `MIN_INDEPENDENT` times over: the spread of a
    // longer one could not be measured.
    let samples = residuals
        .iter()
        .map(|rec| rec.first().map_or(0, Vec::len))
        .sum::<usize>();
    let candidates: Vec<usize> = windows_up_to(dt, longest)
        .into_iter()
        .filter(|&w| samples >= MIN_INDEPENDENT * w)
        .collect();
    if candidates.is_empty() {
        return Err(format!(
            "the healthy records give {samples} residual samples, fewer than {MIN_INDEPENDENT} windows of {} samples (the shortest); the delivered-fraction test needs longer records",
            default_windows(dt)[0]
        ));
    }
    let base = default_windows(dt).len().min(candidates.len());
    let calibrated = |windows: &[usize]| {
        calibrate_windows(
            names,
            dt,
            residuals,
            signatures,
            false_alarm_rate,
            windows,
            samples,
        )
    };
    let all = calibrated(&candidates)?;
    // The windows up to the first that sees the loss (as calibrated with all of them: the
    // thresholds share the false-alarm rate, and fewer windows lower them a little).
    let sees = |j: usize| {
        all.actuators
            .iter()
            .all(|a| a.windows[j].min_detectable_loss <= LONG_WINDOW_UNTIL)
    };
    let keep = (base..candidates.len())
        .find(|&j| sees(j - 1))
        .unwrap_or(candidates.len());
    if keep == candidates.len() {
        return Ok(all);
    }
    calibrated(&candidates[..keep])
}

/// [`calibrate`] with the windows `windows` (ascending, each held by the records, which
/// hold `samples` residual samples per actuator).
fn calibrate_windows(
    names: &[String],
    dt: f64,
    residuals: &[Vec<Vec<f64>>],
    signatures: &[Vec<Vec<f64>>],
    false_alarm_rate: f64,
    windows: &[usize],
    samples: usize,
) -> Result<DeliveredCalibration, String> {
    let mut actuators = Vec::with_capacity(names.len());
    for (i, name) in names.iter().enumerate() {
        let (mut es, mut ss) = (0.0, 0.0);
        for (rec, sig) in residuals.iter().zip(signatures) {
            for (e, s) in rec[i].iter().zip(&sig[i]) {
                es += e * s;
                ss += s * s;
            }
        }
        if ss.is_nan() || ss <= 0.0 {
            return Err(format!(
                "the signature of {name:?} is zero on the healthy records: its command does not vary"
            ));
        }
        let bias = es / ss;
        let (mut misfit, mut count) = (0.0, 0usize);
        for (rec, sig) in residuals.iter().zip(signatures) {
            for (e, s) in rec[i].iter().zip(&sig[i]) {
                let d = e - bias * s;
                misfit += d * d;
                count += 1;
            }
        }
        let residual_mean_square = (count > 0 && misfit > 0.0).then(|| misfit / count as f64);
        // Per window: the healthy losses and signature energies of every full window.
        let mut cals = Vec::with_capacity(windows.len());
        for &w in windows {
            // `max_scaled` = max |loss| sqrt(sum s^2): the largest |z| is it over sqrt(c).
            let (mut sq, mut energy, mut count, mut max_scaled) = (0.0, 0.0, 0usize, 0.0f64);
            let mut strongest = 0.0f64;
            for (rec, sig) in residuals.iter().zip(signatures) {
                let mut h = History::new(&[w], w + 1);
                for (e, s) in rec[i].iter().zip(&sig[i]) {
                    h.push(*e, *s);
                    if let Some((es, ss, _)) = h.window(0) {
                        if ss > 0.0 {
                            let loss = es / ss - bias;
                            sq += loss * loss;
                            energy += ss;
                            strongest = strongest.max(ss);
                            count += 1;
                            max_scaled = max_scaled.max(loss.abs() * ss.sqrt());
                        }
                    }
                }
            }
            if count < 10 {
                return Err(format!(
                    "the healthy records give {count} full windows of {w} samples; the delivered-fraction calibration needs at least 10 (use longer records)"
                ));
            }
            let var = sq / count as f64;
            let mean_energy = energy / count as f64;
            let c = var * mean_energy;
            if c.is_nan() || c <= 0.0 {
                return Err(format!(
                    "the residual of {name:?} is exactly explained by its signature on the healthy records (noise-free data): no spread to calibrate from"
                ));
            }
            // The spread is measured on `n = N / W` independent windows only: intervals and
            // thresholds use the upper 95% confidence bound of the variance,
            // `var n / chi2_0.05(n)` (a factor 1.9 on the spread at n = 6, 1.2 at n = 50),
            // so that a short calibration does not under-state it.
            let n = (samples as f64 / w as f64).max(1.0);
            let c = c * n / crate::stats::chi2_quantile(0.05, n);
            let max_z = max_scaled / c.sqrt();
            let p = (false_alarm_rate / windows.len() as f64 * w as f64 * dt / 3600.0).min(0.5);
            let h = crate::stats::normal_quantile(1.0 - p / 2.0)
                .max(crate::stats::CALIBRATION_MARGIN * max_z);
            let sd = var.sqrt();
            let sd_bound = (c / mean_energy).sqrt();
            cals.push(WindowCalibration {
                window: w,
                variance_scale: c,
                signature_energy: mean_energy,
                healthy_sd: sd,
                threshold: h,
                calibration_max: max_z,
                min_detectable_loss: (h + Z95_ONE_SIDED) * sd_bound,
                signature_max: Some(strongest),
            });
        }
        actuators.push(ActuatorDelivered {
            name: name.clone(),
            bias,
            windows: cals,
            residual_mean_square,
        });
    }
    Ok(DeliveredCalibration {
        hold: windows[0],
        windows: windows.to_vec(),
        actuators,
    })
}

/// A delivered-fraction alarm as the test sees it: its located start and end, in samples
/// counted back from the sample at which it was decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum FractionChange {
    /// The test came on; the change started `back` samples before this one.
    On { back: usize },
    /// The test went quiet; the change ended `back` samples before this one.
    Off { back: usize },
}

/// Per actuator and window, `(h^2 c, (release h)^2 c)`.
fn limits(cal: &DeliveredCalibration, release: f64) -> Vec<Vec<(f64, f64)>> {
    cal.actuators
        .iter()
        .map(|a| {
            a.windows
                .iter()
                .map(|w| {
                    let c = w.variance_scale;
                    (w.threshold.powi(2) * c, (release * w.threshold).powi(2) * c)
                })
                .collect()
        })
        .collect()
}

#[derive(Debug, Clone, Copy)]
enum FState {
    Quiet,
    /// On, since `age` samples (from the located start).
    On {
        age: usize,
    },
    Releasing {
        age: usize,
        quiet: usize,
    },
}

/// The delivered-fraction test of every actuator, sample by sample.
#[derive(Debug, Clone)]
pub(crate) struct FractionTest {
    /// The calibration, its variances scaled by the factors ([`FractionTest::set_factors`]).
    cal: DeliveredCalibration,
    /// As calibrated.
    calibrated: DeliveredCalibration,
    release: f64,
    /// Per actuator and window, `(h^2 c, (release h)^2 c)`.
    limits: Vec<Vec<(f64, f64)>>,
    hist: Vec<History>,
    states: Vec<FState>,
    /// Per actuator, a structure change's baseline `(sum e s, sum s^2)` over the samples it
    /// is measured on ([`FractionTest::rebase`]): its ratio is the bias in place of the
    /// calibrated one.
    baselines: Vec<Option<(f64, f64)>>,
}

/// The ratio `sum e s / sum s^2` of a baseline's sums, where a bias can be it (finite, under
/// 1).
fn bias_of((es, ss): (f64, f64)) -> Option<f64> {
    Some(es / ss).filter(|b| ss > 0.0 && b.is_finite() && *b < 1.0)
}

impl FractionTest {
    /// The test, with a history of `extra` samples beyond what it needs itself (for the
    /// caller's interval sums).
    pub(crate) fn new(cal: &DeliveredCalibration, release: f64, extra: usize) -> Self {
        let cap = 2 * cal.longest() + cal.hold + 1 + extra;
        Self {
            hist: cal
                .actuators
                .iter()
                .map(|_| History::new(&cal.windows, cap))
                .collect(),
            states: vec![FState::Quiet; cal.actuators.len()],
            baselines: vec![None; cal.actuators.len()],
            limits: limits(cal, release),
            cal: cal.clone(),
            calibrated: cal.clone(),
            release,
        }
    }

    /// Per actuator, a factor on the residual's healthy RMS from the next push on (the
    /// detectors changed and carry more sensor noise than those calibrated,
    /// [`crate::drift::noise_factors`]): the estimate's variance, and with it the thresholds'
    /// reach and the intervals, scale by its square, as the residual's mean square does.
    /// Missing or non-finite factors are 1.
    pub(crate) fn set_factors(&mut self, factors: &[f64]) {
        let mut cal = self.calibrated.clone();
        for (i, a) in cal.actuators.iter_mut().enumerate() {
            let f = factors
                .get(i)
                .copied()
                .filter(|v| v.is_finite() && *v > 0.0)
                .unwrap_or(1.0);
            let f2 = f * f;
            for w in &mut a.windows {
                w.variance_scale *= f2;
            }
            if let Some(ms) = a.residual_mean_square.as_mut() {
                *ms *= f2;
            }
        }
        self.limits = limits(&cal, self.release);
        self.cal = cal;
    }

    /// The longest window's current estimate of actuator `i` (the shorter ones while it
    /// fills).
    pub(crate) fn current(&self, i: usize) -> Option<Estimate> {
        let a = &self.cal.actuators[i];
        let (j, sums, est) = (0..self.cal.windows.len()).rev().find_map(|j| {
            let sums = self.hist[i].window(j)?;
            estimate(sums, self.bias(i), a.windows[j].variance_scale).map(|e| (j, sums, e))
        })?;
        // No command over the window: no fraction of it (`EXCITATION_FLOOR`).
        let silent = self
            .excitation(i, sums.1, self.cal.windows[j])
            .is_some_and(crate::changes::no_command);
        (!silent).then_some(est)
    }

    /// The RMS of actuator `i`'s signature over `len` samples of energy `ss`, over its
    /// largest in one (longest) window of the calibration records (the mean level in older
    /// files); `None` where the calibration has no such level.
    fn excitation(&self, i: usize, ss: f64, len: usize) -> Option<f64> {
        let healthy_ms = self.cal.actuators[i]
            .windows
            .last()
            .map(|w| w.signature_max.unwrap_or(w.signature_energy) / w.window.max(1) as f64)
            .filter(|ms| *ms > 0.0 && ms.is_finite());
        healthy_ms
            .filter(|_| len > 0)
            .map(|h| (ss / len as f64 / h).sqrt())
    }

    /// The longest window, samples.
    pub(crate) fn longest(&self) -> usize {
        self.cal.longest()
    }

    /// How many samples its history holds.
    pub(crate) fn capacity(&self) -> usize {
        self.hist.first().map_or(0, History::cap)
    }

    /// Sums over the newest `n` samples of actuator `i` (within the history).
    pub(crate) fn newest(&self, i: usize, n: usize) -> (f64, f64, f64) {
        self.hist[i].newest(n)
    }

    /// The products `[e s, s^2, e^2]` of actuator `i`'s sample `back` steps before the newest
    /// (zero beyond the history).
    pub(crate) fn products(&self, i: usize, back: usize) -> [f64; 3] {
        let h = &self.hist[i];
        if back < h.filled {
            h.at(back)
        } else {
            [0.0; 3]
        }
    }

    /// Of actuator `i`'s newest `len` samples (at most the history), how many the change
    /// point puts after a loss's onset (at least 1): the split of two regression
    /// coefficients, neither known ([`History::onset_split`]).
    pub(crate) fn onset(&self, i: usize, len: usize) -> usize {
        let h = &self.hist[i];
        h.onset_split(len.min(h.cap())).max(1)
    }

    /// Actuator `i`'s bias `beta` (the model error that follows the applied force): the
    /// calibrated one, or the one a structure change set.
    pub(crate) fn bias(&self, i: usize) -> f64 {
        self.baseline(i).unwrap_or(self.cal.actuators[i].bias)
    }

    /// Actuator `i`'s baseline ratio `sum e s / sum s^2`, where it has one that a bias can be
    /// (finite, under 1).
    fn baseline(&self, i: usize) -> Option<f64> {
        self.baselines[i].and_then(bias_of)
    }

    /// Sets actuator `i`'s baseline to the sums `(sum e s, sum s^2)` (`None`, or sums whose
    /// ratio no bias can be: the calibrated bias again), and returns its ratio. Under a local change of the structure the part of
    /// the residual that follows the applied force is no longer the model's (method.md
    /// section 9, "a change's baseline"): every estimate and test of the actuator is then
    /// relative to what the changed structure gives with the command delivered,
    /// `g = (1 - sum e s / sum s^2) / (1 - bias)`.
    pub(crate) fn rebase(&mut self, i: usize, sums: Option<(f64, f64)>) -> Option<f64> {
        self.baselines[i] = sums.filter(|&s| bias_of(s).is_some());
        self.baseline(i)
    }

    /// Whether actuator `i` is measured against a baseline.
    pub(crate) fn has_baseline(&self, i: usize) -> bool {
        self.baselines[i].is_some()
    }

    /// Adds actuator `i`'s newest sample to its baseline, if it has one.
    pub(crate) fn extend_baseline(&mut self, i: usize) {
        let p = self.products(i, 0);
        if let Some((es, ss)) = self.baselines[i].as_mut() {
            *es += p[0];
            *ss += p[1];
        }
    }

    /// The estimate of actuator `i` from sums, with the variance scale of the window nearest
    /// in length to `len` samples.
    pub(crate) fn interval(&self, i: usize, sums: (f64, f64, f64), len: usize) -> Option<Estimate> {
        let a = &self.cal.actuators[i];
        let j = (0..self.cal.windows.len())
            .rev()
            .find(|&j| self.cal.windows[j] <= len.max(1))
            .unwrap_or(0);
        estimate(sums, self.bias(i), a.windows[j].variance_scale).map(|est| Estimate {
            excitation: self.excitation(i, sums.1, len),
            ..widened(est, sums, len, a.residual_mean_square)
        })
    }

    /// Pushes one sample of residuals and signatures; the change of actuator `i`'s test, if
    /// any, goes to `out[i]`.
    pub(crate) fn push(&mut self, e: &[f64], s: &[f64], out: &mut [Option<FractionChange>]) {
        for i in 0..self.hist.len() {
            out[i] = None;
            let base = self.baseline(i);
            let h = &mut self.hist[i];
            h.push(e[i], s[i]);
            let bias = base.unwrap_or(self.cal.actuators[i].bias);
            // The change points of the loss's part `e s - beta s^2`: with a change's
            // baseline; the calibrated bias, a few percent, is left in (as it always was).
            let shift = base.unwrap_or(0.0);
            // The shortest window over its threshold, and whether any is above release:
            // |z| >= h  <=>  (sum e s - beta sum s^2)^2 >= h^2 c sum s^2 (no division).
            let (mut over, mut above_release) = (None, false);
            for (j, lim) in self.limits[i].iter().enumerate() {
                if let Some((es, ss, _)) = h.window(j) {
                    let d = es - bias * ss;
                    let d2 = d * d;
                    if over.is_none() && ss > 0.0 && d2 >= lim.0 * ss {
                        over = Some(self.cal.windows[j]);
                    }
                    above_release |= ss > 0.0 && d2 >= lim.1 * ss;
                }
            }
            self.states[i] = match self.states[i] {
                FState::Quiet => match over {
                    // The change lies within about the window that saw it: look for its
                    // start over twice that (a longer search only adds noise to the split).
                    Some(w) => {
                        let back = h.onset((2 * w).min(h.cap()), shift);
                        out[i] = Some(FractionChange::On { back: back - 1 });
                        FState::On { age: back }
                    }
                    None => FState::Quiet,
                },
                FState::On { age } if above_release => FState::On { age: age + 1 },
                FState::On { age } => FState::Releasing {
                    age: age + 1,
                    quiet: 1,
                },
                FState::Releasing { age, .. } if above_release => FState::On { age: age + 1 },
                FState::Releasing { age, quiet } if quiet + 1 >= self.cal.hold => {
                    // Locate the end within the change (at most the history).
                    let len = (age + 1).min(h.cap());
                    let covered = h.extent(len, shift);
                    out[i] = Some(FractionChange::Off {
                        back: len - covered,
                    });
                    FState::Quiet
                }
                FState::Releasing { age, quiet } => FState::Releasing {
                    age: age + 1,
                    quiet: quiet + 1,
                },
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sliding sums against sums recomputed from scratch, past several re-summations
    /// and ring wrap-arounds; the change points against a brute-force search.
    #[test]
    fn window_sums_and_change_points_match_brute_force() {
        let windows = [3, 7, 16];
        let mut h = History::new(&windows, 40);
        let mut x = 0.3f64;
        let mut all: Vec<(f64, f64)> = Vec::new();
        for k in 0..500 {
            x = (3.7 * x * (1.0 - x)).clamp(1e-6, 1.0 - 1e-6);
            let s = x - 0.5;
            let e = if (200..260).contains(&k) {
                0.6 * s
            } else {
                0.05 * (x * 7.0).sin()
            };
            h.push(e, s);
            all.push((e, s));
            for (j, &w) in windows.iter().enumerate() {
                let got = h.window(j);
                if all.len() < w {
                    assert!(got.is_none());
                    continue;
                }
                let tail = &all[all.len() - w..];
                let es: f64 = tail.iter().map(|(e, s)| e * s).sum();
                let ss: f64 = tail.iter().map(|(_, s)| s * s).sum();
                let ee: f64 = tail.iter().map(|(e, _)| e * e).sum();
                let (ge, gs, gee) = got.unwrap();
                assert!(
                    (ge - es).abs() < 1e-12 && (gs - ss).abs() < 1e-12 && (gee - ee).abs() < 1e-12
                );
            }
            if k == 230 {
                // 31 samples into the change: the onset search over the last 40 finds it,
                // and so does the split with neither coefficient known.
                assert_eq!(h.onset(40, 0.0), 31);
                assert_eq!(h.onset_split(40), 31);
            }
            if k == 275 {
                // The history's oldest 40 samples run from k = 236; the change covers 24.
                assert_eq!(h.extent(40, 0.0), 24);
            }
        }
    }

    /// A loss on top of a residual that already follows the force (a local change's part,
    /// 0.3 of the signature) where the baseline known is another (0): the search with that
    /// baseline runs back to the history's oldest sample, the split with neither coefficient
    /// known finds the onset.
    #[test]
    fn the_split_finds_an_onset_a_stale_baseline_misses() {
        let mut h = History::new(&[10], 120);
        let mut x = 0.3f64;
        for k in 0..231 {
            x = (3.7 * x * (1.0 - x)).clamp(1e-6, 1.0 - 1e-6);
            let s = x - 0.5;
            let g = if k >= 200 { 0.8 } else { 0.3 };
            h.push(g * s + 0.01 * (x * 7.0).sin(), s);
        }
        assert_eq!(h.onset(120, 0.0), 120);
        let at = h.onset_split(120);
        assert!((30..=32).contains(&at), "{at}");
    }

    #[test]
    fn long_windows_are_added_up_to_the_bound() {
        // 100 Hz: 0.1, 0.5, 1 s, then 2 and 5 s up to 6.35 s.
        assert_eq!(windows_up_to(0.01, None), vec![10, 50, 100]);
        assert_eq!(windows_up_to(0.01, Some(6.35)), vec![10, 50, 100, 200, 500]);
        // A bound below 2 s adds none; one on a rung takes it.
        assert_eq!(windows_up_to(0.001, Some(1.53)), vec![100, 500, 1000]);
        assert_eq!(
            windows_up_to(0.01, Some(10.0)),
            vec![10, 50, 100, 200, 500, 1000]
        );
        // 10 Hz (the shortest windows at their sample floors, 0.8, 4 and 8 s): the 10 s
        // rung next.
        assert_eq!(
            windows_up_to(0.1, Some(57.0)),
            vec![8, 40, 80, 100, 200, 500]
        );
        assert_eq!(
            windows_up_to(0.1, Some(f64::INFINITY)),
            vec![8, 40, 80, 100, 200, 500, 1000, 2000, 5000]
        );
    }

    /// Longer windows only while the shorter cannot see half the command lost: a residual
    /// noise of 0.1 of the signature's RMS is seen in 0.1 s, one of 12 times it needs the
    /// 2, 5 (and 10) s windows the 12 s bound allows.
    #[test]
    fn long_windows_only_where_the_short_cannot_see() {
        let n = 30_000;
        let mut x = 0.3f64;
        let mut noise = || {
            x = (3.9 * x * (1.0 - x)).clamp(1e-9, 1.0 - 1e-9);
            x - 0.5
        };
        let s: Vec<f64> = (0..n).map(|k| (0.37 * k as f64).sin()).collect();
        let names = vec!["u1".to_string()];
        for (level, expect) in [
            (0.1, vec![10, 50, 100]),
            (12.0, vec![10, 50, 100, 200, 500, 1000]),
        ] {
            let e: Vec<f64> = (0..n).map(|_| level * noise()).collect();
            let cal = calibrate(
                &names,
                0.01,
                &[vec![e]],
                &[vec![s.clone()]],
                0.1,
                Some(12.0),
            )
            .unwrap();
            assert_eq!(cal.windows, expect, "noise {level}");
            let loss: Vec<f64> = cal.actuators[0]
                .windows
                .iter()
                .map(|w| w.min_detectable_loss)
                .collect();
            if level < 1.0 {
                // Quiet: the 1 s window sees a 1% loss; no longer one.
                assert!(loss[2] <= 0.05, "{loss:?}");
            } else {
                // Noisy: not even the 5 s window sees a 50% loss, so the 10 s one came in
                // (the bound stops it there).
                assert!(loss[4] > LONG_WINDOW_UNTIL, "{loss:?}");
                assert!(loss.windows(2).all(|w| w[1] < w[0]), "{loss:?}");
            }
        }
    }

    /// An interval's excitation is its signature's RMS over the strongest healthy window's
    /// (the longest window), whatever the interval's length.
    #[test]
    fn an_intervals_excitation_is_against_the_strongest_healthy_window() {
        let n = 20_000;
        // The signature's amplitude ramps from 0.5 to 1.5 over the record.
        let s: Vec<f64> = (0..n)
            .map(|k| (0.5 + k as f64 / n as f64) * (0.37 * k as f64).sin())
            .collect();
        let e: Vec<f64> = (0..n).map(|k| 0.05 * (1.3 * k as f64).cos()).collect();
        let names = vec!["u1".to_string()];
        let cal = calibrate(&names, 0.01, &[vec![e]], &[vec![s]], 0.1, None).unwrap();
        let last = cal.actuators[0].windows.last().unwrap();
        let strongest = last.signature_max.unwrap() / last.window as f64;
        // The strongest 1 s window is at the end, amplitude about 1.5: mean square 1.125.
        assert!((strongest - 1.125).abs() < 0.03, "{strongest}");
        let test = FractionTest::new(&cal, 0.7, 0);
        // 300 samples of mean square 2.25 (amplitude about 2.1): sqrt(2.25 / 1.125).
        let est = test.interval(0, (0.0, 675.0, 1.0), 300).unwrap();
        let x = est.excitation.unwrap();
        assert!((x - (2.25 / strongest).sqrt()).abs() < 1e-12, "{x}");
        assert!((x - 2f64.sqrt()).abs() < 0.02, "{x}");
    }

    /// A residual twice as loud as calibrated (its detectors carry twice the sensor noise):
    /// without factors the test sees healthy spread as losses; with factor 2 it is back at
    /// its calibrated reach, and its intervals are twice as wide.
    #[test]
    fn factors_scale_the_estimates_spread() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state as f64 / u64::MAX as f64 - 0.5) * 12f64.sqrt()
        };
        let n = 40_000;
        let s: Vec<f64> = (0..n).map(|k| (0.37 * k as f64).sin()).collect();
        let healthy: Vec<f64> = (0..n).map(|_| 0.05 * noise()).collect();
        let names = vec!["u1".to_string()];
        let cal = calibrate(
            &names,
            0.01,
            &[vec![healthy]],
            &[vec![s.clone()]],
            0.1,
            None,
        )
        .unwrap();
        let louder: Vec<f64> = (0..4 * n).map(|_| 0.1 * noise()).collect();
        let alarms = |factor: Option<f64>| -> usize {
            let mut test = FractionTest::new(&cal, 0.7, 0);
            if let Some(f) = factor {
                test.set_factors(&[f]);
            }
            let mut out = [None];
            let mut count = 0;
            for (k, e) in louder.iter().enumerate() {
                test.push(&[*e], &[s[k % n]], &mut out);
                count += usize::from(matches!(out[0], Some(FractionChange::On { .. })));
            }
            count
        };
        assert!(alarms(None) >= 3, "{}", alarms(None));
        assert_eq!(alarms(Some(2.0)), 0);
        let sums = (0.0, 500.0, 1.0);
        let width = |t: &FractionTest| {
            let e = t.interval(0, sums, 1000).unwrap();
            e.ci[1] - e.ci[0]
        };
        let plain = FractionTest::new(&cal, 0.7, 0);
        let mut scaled = plain.clone();
        scaled.set_factors(&[2.0]);
        assert!((width(&scaled) / width(&plain) - 2.0).abs() < 1e-12);
        // Back to 1: as calibrated.
        scaled.set_factors(&[1.0]);
        assert_eq!(width(&scaled), width(&plain));
    }

    #[test]
    fn an_estimate_inverts_a_gain_fault() {
        // e = (1 - g) s exactly, with bias beta: es / ss = (1 - g) + g beta.
        let (g, beta, c) = (0.4, 0.02, 1e-4);
        let ss = 50.0;
        let es = ((1.0 - g) + g * beta) * ss;
        let ee = es * es / ss;
        let est = estimate((es, ss, ee), beta, c).unwrap();
        assert!((est.delivered - g).abs() < 1e-12, "{est:?}");
        assert!((est.explained - 1.0).abs() < 1e-12);
        let sd = (c / ss).sqrt() / (1.0 - beta);
        assert!((est.ci[1] - est.ci[0] - 2.0 * Z95 * sd).abs() < 1e-12);
        assert!(estimate((0.0, 0.0, 0.0), beta, c).is_none());
        // The signature explains it all: the interval is the calibrated one.
        let same = widened(est, (es, ss, ee), 100, Some(1e-6));
        assert_eq!(same.ci, est.ci);
    }

    #[test]
    fn an_unexplained_residual_widens_the_interval_by_its_misfit() {
        let (beta, c) = (0.0, 1e-4);
        // 200 samples; the residual leaves a mean square of 0.25 beside the signature's part,
        // 100 times the healthy 0.0025: the interval is 10 times as wide.
        let (ss, es, n) = (50.0, 5.0, 200usize);
        let ee = es * es / ss + 0.25 * n as f64;
        let est = estimate((es, ss, ee), beta, c).unwrap();
        let w = widened(est, (es, ss, ee), n, Some(0.0025));
        let width = |e: &Estimate| e.ci[1] - e.ci[0];
        assert!((width(&w) / width(&est) - 10.0).abs() < 1e-9, "{w:?}");
        assert_eq!(w.delivered, est.delivered);
        // A residual as small as healthy leaves it; no healthy level (old files) too.
        let quiet = widened(
            est,
            (es, ss, es * es / ss + 0.001 * n as f64),
            n,
            Some(0.0025),
        );
        assert_eq!(quiet.ci, est.ci);
        assert_eq!(widened(est, (es, ss, ee), n, None).ci, est.ci);
    }
}
