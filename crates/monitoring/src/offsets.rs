//! Whether a monitored record's offsets are those the detector was calibrated about.
//!
//! A detector with an operating point ([`lti::offsets::OperatingPoint`], stored in the
//! detector file) removes the healthy means from every sample it monitors. A record whose
//! channels sit elsewhere (a sensor zeroed again, another preload, a different gravity
//! component) shifts each residual by a constant: for actuator `i`, Eq. 20's residual moves
//! by `sum_j (sum_m a_m[j]) dy_j + (sum_m b_m) du_i`. The check measures that shift where it
//! matters, on the residuals: each one's mean over the record's first [`CHECK_SECONDS`] (a
//! healthy residual's mean over so many samples is a small fraction of its RMS), as a
//! fraction of its healthy RMS; above [`MAX_RESIDUAL_SHIFT`] the offsets are implausible
//! (alarms may be the offsets'). Beside it, each channel's mean over the same stretch
//! minus the operating point's says which channel moved.

use crate::Detector;
use serde::Serialize;

/// The stretch at the start of a record whose means the check compares, s.
pub const CHECK_SECONDS: f64 = 10.0;

/// The largest shift of a residual, as a fraction of its healthy RMS, that offsets may
/// cause and still be plausible (the windowed mean square rises by a quarter).
pub const MAX_RESIDUAL_SHIFT: f64 = 0.5;

/// What the offset check found (the events file's `offsets`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Offsets {
    /// The stretch the means were taken over, s.
    pub over_s: f64,
    /// Per output (detector order), its mean there minus the operating point's.
    pub outputs: Vec<f64>,
    /// Per input, the same.
    pub inputs: Vec<f64>,
    /// Per actuator, the constant shift of its residual those differences cause, over its
    /// healthy RMS (empty without a calibration).
    pub residual_shift: Vec<f64>,
    /// Whether every shift is at most [`MAX_RESIDUAL_SHIFT`].
    pub plausible: bool,
}

impl Offsets {
    /// The largest residual shift, with the actuator's index.
    pub fn worst(&self) -> Option<(usize, f64)> {
        self.residual_shift
            .iter()
            .copied()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    }

    /// What to tell the user when the offsets are implausible; `None` when they are not.
    pub fn warning(&self, det: &Detector) -> Option<String> {
        if self.plausible {
            return None;
        }
        let (i, shift) = self.worst()?;
        let channel = self
            .largest_channel(det)
            .map(|(name, ratio)| format!("{name}'s mean is {ratio:.2} of its healthy RMS away"))
            .unwrap_or_default();
        Some(format!(
            "over the record's first {:.1} s its offsets differ from the detector's operating point ({channel}): {}'s residual sits {:.2} times its healthy RMS off zero, so its alarms may be the offsets': check the sensors' zero, or design the detector on records with these offsets",
            self.over_s,
            det.inputs.get(i).map_or("an actuator", String::as_str),
            shift.abs()
        ))
    }

    /// The channel (detector output or input name) whose difference, over its healthy RMS,
    /// is largest, with that ratio.
    pub fn largest_channel<'a>(&self, det: &'a Detector) -> Option<(&'a str, f64)> {
        let op = det.operating_point.as_ref()?;
        let ratio = |d: f64, rms: f64| if rms > 0.0 { d.abs() / rms } else { 0.0 };
        det.outputs
            .iter()
            .zip(self.outputs.iter().zip(&op.output_rms))
            .chain(det.inputs.iter().zip(self.inputs.iter().zip(&op.input_rms)))
            .map(|(name, (&d, &rms))| (name.as_str(), ratio(d, rms)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// The running means of the record's first [`CHECK_SECONDS`] (raw samples, before the
/// operating point is removed) and of its residuals over the same stretch.
#[derive(Debug, Clone)]
pub struct OffsetCheck {
    /// Sums of the outputs, then the inputs.
    sums: Vec<f64>,
    /// The operating point's means, outputs then inputs.
    means: Vec<f64>,
    q: usize,
    dt: f64,
    n: usize,
    until: usize,
    /// Sums of each residual over the stretch, and the rows in them.
    res_sums: Vec<f64>,
    rows: usize,
    rows_until: usize,
    /// Per actuator, its healthy RMS (none without a calibration).
    healthy_rms: Vec<f64>,
    done: Option<Offsets>,
}

impl OffsetCheck {
    /// The check for a detector with an operating point; `None` without one.
    pub fn new(det: &Detector) -> Option<Self> {
        let op = det.operating_point.as_ref()?;
        let q = det.outputs.len();
        let healthy_rms = det
            .calibration
            .as_ref()
            .map(|cal| cal.actuators.iter().map(|a| a.healthy_rms).collect())
            .unwrap_or_default();
        let rows_until = ((CHECK_SECONDS / det.dt).round() as usize)
            .saturating_sub(det.horizon)
            .max(1);
        Some(Self {
            sums: vec![0.0; q + det.inputs.len()],
            means: op.outputs.iter().chain(&op.inputs).copied().collect(),
            q,
            dt: det.record_dt(),
            n: 0,
            until: ((CHECK_SECONDS / det.record_dt()).round() as usize).max(1),
            res_sums: vec![0.0; det.inputs.len()],
            rows: 0,
            rows_until,
            healthy_rms,
            done: None,
        })
    }

    fn finish_if_due(&mut self) {
        if self.done.is_none() && self.n >= self.until && self.rows >= self.rows_until {
            self.done = Some(self.result());
        }
    }

    /// Takes one raw sample (all channels finite).
    pub fn push(&mut self, y: &[f64], u: &[f64]) {
        if self.n >= self.until {
            return;
        }
        for (s, v) in self.sums.iter_mut().zip(y.iter().chain(u)) {
            *s += v;
        }
        self.n += 1;
        self.finish_if_due();
    }

    /// Takes one residual row.
    pub fn push_residual(&mut self, e: &[f64]) {
        if self.rows >= self.rows_until {
            return;
        }
        for (s, v) in self.res_sums.iter_mut().zip(e) {
            *s += v;
        }
        self.rows += 1;
        self.finish_if_due();
    }

    /// The check over whole channels and their residuals (the first [`CHECK_SECONDS`] of
    /// them): the same sums in the same order as pushing their samples one by one.
    pub fn over(
        det: &Detector,
        outputs: &[&[f64]],
        inputs: &[&[f64]],
        residuals: &[Vec<f64>],
    ) -> Option<Offsets> {
        let mut check = Self::new(det)?;
        let n = outputs.first().map_or(0, |c| c.len()).min(check.until);
        for (s, ch) in check.sums.iter_mut().zip(outputs.iter().chain(inputs)) {
            for v in &ch[..n] {
                *s += v;
            }
        }
        check.n = n;
        let rows = residuals.first().map_or(0, Vec::len).min(check.rows_until);
        for (s, e) in check.res_sums.iter_mut().zip(residuals) {
            for v in &e[..rows] {
                *s += v;
            }
        }
        check.rows = rows;
        Some(check.result())
    }

    /// Whether the stretch is complete.
    pub fn complete(&self) -> bool {
        self.done.is_some()
    }

    /// The result: at the end of the stretch, or over what a shorter record gave so far.
    pub fn result(&self) -> Offsets {
        if let Some(done) = &self.done {
            return done.clone();
        }
        let n = self.n.max(1) as f64;
        let diff: Vec<f64> = self
            .sums
            .iter()
            .zip(&self.means)
            .map(|(s, m)| s / n - m)
            .collect();
        let (dy, du) = diff.split_at(self.q);
        let rows = self.rows.max(1) as f64;
        let residual_shift: Vec<f64> = self
            .healthy_rms
            .iter()
            .zip(&self.res_sums)
            .map(|(rms, s)| if *rms > 0.0 { s / rows / rms } else { 0.0 })
            .collect();
        let plausible = residual_shift.iter().all(|s| s.abs() <= MAX_RESIDUAL_SHIFT);
        Offsets {
            over_s: self.n as f64 * self.dt,
            outputs: dy.to_vec(),
            inputs: du.to_vec(),
            residual_shift,
            plausible,
        }
    }
}
