//! The monitoring engine: a detector's residual filters (Eq. 20 or Eq. 28) and, with a
//! calibrated detector, its alarms, driven one sample at a time ([`Monitor`]) or over whole
//! arrays ([`monitor`]). Both check the same things (channel counts, finite values, time
//! stamps at the detector's sample time by [`files::record::check_step`]) and give the same
//! numbers bit for bit: the filters of [`imatrix::filter`] are bit-identical, and the alarms are
//! the same state machine fed the same residuals.
//!
//! ```
//! use imatrix::{synthesize, SynthesisParams};
//! use monitoring::monitor::{monitor, Monitor, Time};
//! use monitoring::Detector;
//! use lti::StateSpace;
//! use faer::mat;
//!
//! // One mass, one actuator, one displacement sensor (dt = 0.1 s).
//! let model = StateSpace::new(
//!     mat![[1.0, 0.1], [-0.1, 0.98]],
//!     mat![[0.005], [0.1]],
//!     mat![[1.0, 0.0]],
//!     mat![[0.0]],
//!     0.1,
//!     vec!["u".into()],
//!     vec!["y".into()],
//! )?;
//! let det = Detector::from(synthesize(&model, &SynthesisParams::default())?);
//! let u: Vec<f64> = (0..200).map(|k| (0.3 * k as f64).sin()).collect();
//! let y = &model.simulate(&[&u], None)[0];
//! // Whole arrays ...
//! let batch = monitor(&det, Time::Uniform { t0: 0.0, dt: 0.1 }, &[y], &[&u])?;
//! // ... or sample by sample: the same residuals.
//! let mut mon = Monitor::new(&det)?;
//! for k in 0..u.len() {
//!     if let Some(step) = mon.push(k as f64 * 0.1, &[y[k]], &[u[k]])? {
//!         assert_eq!(step.residuals[0], batch.residuals[0][k - det.horizon]);
//!     }
//! }
//! // The actuator did what it was told: its residual is zero to rounding.
//! assert!(batch.summary.max_abs[0] < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::calibration::Calibration;
use crate::changes::{Alarm, AlarmChange, SensorAlarm, SensorChange};
use crate::delivered::Estimate;
use crate::drift::{
    self, DriftOptions, Grid, GridCache, GridError, ScaleFit, ScalePoint, StructureAlarm, Tracker,
};
use crate::offsets::{OffsetCheck, Offsets};
use crate::output_error::{self, HealthyMisfit, Misfit, OutputTrack};
use crate::pipeline::{bank_calibrations, Pipeline};
use crate::Detector;
use files::record::{check_step, Record, RecordError, TimeStepError, TIME_STEP_TOLERANCE};
use imatrix::ResidualFilter;
use serde::Serialize;
use std::sync::Arc;
use thiserror::Error;

/// Why monitoring cannot go on.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MonitorError {
    /// The detector's equations are inconsistent.
    #[error("the detector is invalid: {0}")]
    InvalidDetector(String),
    /// Wrong number of channels (or of values in one sample).
    #[error("{what}: {found} channels given, the detector has {expected}")]
    Channels {
        /// `outputs` or `inputs`.
        what: &'static str,
        /// Found.
        found: usize,
        /// Expected.
        expected: usize,
    },
    /// Channels (or the time stamps) of different lengths.
    #[error("{what} has {found} samples, the first output channel has {expected}")]
    Lengths {
        /// The channel (`output 2`, `input 1`, `time`).
        what: String,
        /// Its length.
        found: usize,
        /// The first output's length.
        expected: usize,
    },
    /// A value or time stamp is NaN or infinite.
    #[error("sample index {sample}: the value of {what} is {value}, not a finite number")]
    NonFinite {
        /// 0-based sample.
        sample: u64,
        /// The channel (`output 2`, `input 1`, `time`).
        what: String,
        /// The value.
        value: f64,
    },
    /// A time stamp does not follow the previous one at the detector's sample time.
    #[error("sample index {sample}: {source}; the detector's equations hold at the sample time they were built for")]
    Time {
        /// 0-based sample.
        sample: u64,
        /// What is wrong with the step.
        source: TimeStepError,
    },
    /// The sample time given differs from the detector's.
    #[error("sample time {given} s differs from the detector's {expected} s (tolerance {TIME_STEP_TOLERANCE} of it); the equations hold at the sample time they were built for")]
    SampleTime {
        /// Given.
        given: f64,
        /// The detector's.
        expected: f64,
    },
    /// [`Monitor::push`] got a row other than the next one [`Monitor::prefilter`] took.
    #[error("sample index {sample}: not the row that was prefiltered (push the rows given to prefilter, in order)")]
    NotPrefiltered {
        /// 0-based sample.
        sample: u64,
    },
    /// A residual overflowed (values too large for double precision through the equations).
    #[error("sample index {sample}: the residual of {actuator} overflowed (the record's values are too large for the detection equations in double precision; rescale the channels)")]
    Overflow {
        /// 0-based sample.
        sample: u64,
        /// The actuator's input name.
        actuator: String,
    },
    /// Fewer samples than one full history.
    #[error("{found} samples; horizon p = {p} needs at least p + 1 = {} for one residual", .p + 1)]
    TooShort {
        /// Samples seen.
        found: u64,
        /// Horizon.
        p: usize,
    },
    /// Fewer samples than one full history of a detector that decimates its records.
    #[error("{found} samples; decimated by {factor} to the detector's rate (its low-pass delays them by {delay}), horizon p = {p} needs at least {needed} for one residual")]
    TooShortDecimated {
        /// Samples seen.
        found: u64,
        /// Horizon.
        p: usize,
        /// Decimation factor.
        factor: usize,
        /// The filter's delay, samples.
        delay: usize,
        /// Samples needed.
        needed: u64,
    },
    /// The detectors at a tracked frequency scale could not be built, or the tracking
    /// settings are invalid.
    #[error("following the structure's drift: {0}")]
    Drift(String),
    /// A record could not be used (channel missing, time column, ...).
    #[error(transparent)]
    Record(#[from] RecordError),
    /// One of the errors above, in the record read from `path`.
    #[error("{}: {error}", path.display())]
    InRecord {
        /// The record's file.
        path: std::path::PathBuf,
        /// What is wrong.
        error: Box<MonitorError>,
    },
}

/// Residual statistics of a monitored record, per actuator.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Residual samples (one per sample from the `p + 1`-th on).
    pub rows: usize,
    /// RMS of each residual.
    pub rms: Vec<f64>,
    /// Largest `|e|` of each residual.
    pub max_abs: Vec<f64>,
}

/// Running sums behind [`Summary`], in sample order (so batch and stream agree exactly).
#[derive(Debug, Clone)]
struct Sums {
    rows: usize,
    sum_sq: Vec<f64>,
    max_abs: Vec<f64>,
}

impl Sums {
    fn new(r: usize) -> Self {
        Self {
            rows: 0,
            sum_sq: vec![0.0; r],
            max_abs: vec![0.0; r],
        }
    }

    fn add(&mut self, e: &[f64]) {
        self.rows += 1;
        for (i, v) in e.iter().enumerate() {
            self.sum_sq[i] += v * v;
            self.max_abs[i] = self.max_abs[i].max(v.abs());
        }
    }

    fn summary(&self) -> Summary {
        let n = self.rows.max(1) as f64;
        Summary {
            rows: self.rows,
            rms: self.sum_sq.iter().map(|s| (s / n).sqrt()).collect(),
            max_abs: self.max_abs.clone(),
        }
    }
}

/// What a monitored stream gave, at its end.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Residual statistics.
    pub summary: Summary,
    /// With a calibration: the alarms per actuator (those on at the end have no end).
    pub alarms: Option<Vec<Vec<Alarm>>>,
}

/// What one sample produced, once the history is full.
#[derive(Debug)]
pub struct Step<'a> {
    /// Its time, s.
    pub t: f64,
    /// One residual per actuator, in the detector's input order.
    pub residuals: &'a [f64],
    /// The alarm changes it caused (none without a calibration).
    pub changes: &'a [AlarmChange],
    /// With a calibration: the windowed RMS statistic of each residual after this sample.
    pub levels: Option<&'a [f64]>,
    /// With calibrated sensor banks: the sensor alarm changes it caused.
    pub sensor_changes: &'a [SensorChange],
    /// With drift tracking: the frequency scale the detectors ran at for this sample.
    pub scale: Option<f64>,
    /// With drift tracking: `Some(true)` if a structure alarm of kind `drift` came on at
    /// this sample, `Some(false)` if one ended.
    pub structure_change: Option<bool>,
    /// With drift tracking: the same for a structure alarm of kind `change`
    /// ([`crate::local_change`]).
    pub local_change: Option<bool>,
}

/// Blocks of the first search's rows whose residuals are taken off the signatures
/// ([`drift::estimate_scale`]), and the fewest samples in one for that (the Section III
/// system's 40-row search, in blocks of 20, landed at 1.0189 for a record at 1.02; it is
/// searched unprojected).
const FIRST_SEARCH_BLOCKS: usize = 16;
const MIN_BLOCK: usize = 100;

/// The fewest rows of residuals the first search takes, whatever its seconds
/// ([`DriftOptions::acquire`]). The Section III system's 4 s are 40 samples at 0.1 s, under
/// two periods of its 0.35 Hz first mode: records at 0.99 and 0.98 were searched to 0.973 and
/// an undrifted one to 0.990 (a false `drift` alarm); with 400 rows, 0.9896 and 0.9797. The
/// truss (1 kHz) and the real records at 100-200 Hz take their 4 s as before; the shake
/// table's detector, at 30 Hz, 13.3 s.
pub const FIRST_SEARCH_MIN_ROWS: usize = 400;

/// The drift tracking of a [`Monitor`] ([`crate::drift`]).
#[derive(Debug, Clone)]
struct Tracking {
    grid: Arc<Grid>,
    tracker: Tracker,
    jmax: i64,
    /// The slopes `de/ds` of the full detectors, on the same history; not run once the
    /// first search has taken the output error's scale (the tracker fits its own slopes).
    deriv: ResidualFilter,
    d: Vec<f64>,
    /// The slopes of the rows filtered ahead (`[i * n + k]`).
    ahead_d: Vec<f64>,
    /// The first search's rows, per channel (outputs, then inputs), their times, and how
    /// many it takes.
    buffer: Vec<Vec<f64>>,
    times: Vec<f64>,
    acquire_rows: usize,
    /// Whether the banks follow the scale too.
    banks: bool,
    /// The output-coefficient norms the tracked thresholds were learnt with (empty: none).
    norms: Vec<f64>,
    /// The same per sensor bank, in bank order (empty: none).
    bank_norms: Vec<Vec<f64>>,
    /// Samples per independent one of the residuals (the energy test's window over its
    /// degrees of freedom, averaged over the actuators): the first search's spread.
    correlation: f64,
    /// The scale whose detectors, synthesized at it, are loaded (`None`: interpolated).
    exact_at: Option<f64>,
    /// Whether the last update moved the scale.
    moved: bool,
    /// With the scale fitted to the model's output error ([`crate::drift::ScaleFit`]): its
    /// models, and whether the first search took it (else the residuals, as without).
    output: Option<OutputTrack>,
    output_on: bool,
    /// The fit the options asked for ([`DriftOptions::fit`]; `None`: the detector's).
    asked_fit: Option<ScaleFit>,
    /// The last row's output errors and their slopes.
    oe: Vec<f64>,
    od: Vec<f64>,
    /// With the output error fitted: its window levels, their healthy level (from the
    /// calibration), the structure alarm of kind `change` they raise and those ended.
    misfit: Option<Misfit>,
    healthy_misfit: Option<HealthyMisfit>,
    misfit_alarm: Option<StructureAlarm>,
    misfit_alarms: Vec<StructureAlarm>,
    /// The update's forgetting of the window ([`DriftOptions`]).
    forget: f64,
    /// Rows left, after an alarm that froze the tracker, before the output error is fitted
    /// again, and how many an alarm leaves ([`output_error::settle_rows`]).
    settle_left: usize,
    settle_rows: usize,
    /// Since when (the alarm's start, the first update) the misfit has been above
    /// [`output_error::MISFIT_CHANGE`], and how long it must stay so (the window's time).
    misfit_pending: Option<(f64, f64)>,
    sustain: f64,
}

impl Tracking {
    /// The output error's structure verdict after an update at `t`: a `change` on (from
    /// `start`, or the first update above) once the window's misfit has stayed above
    /// [`output_error::MISFIT_CHANGE`] times its healthy level for the window's time (at
    /// once when `immediate`; never while `actuator`: a shaker's signature explains it), off
    /// once the last update's own misfit is under [`output_error::MISFIT_CLEAR`] times, the
    /// detectors at `scale`.
    /// `Some(true)` when one came on, `Some(false)` when it ended.
    fn misfit_verdict(
        &mut self,
        t: f64,
        start: f64,
        actuator: bool,
        scale: f64,
        immediate: bool,
    ) -> Option<bool> {
        let m = self.misfit.as_ref()?;
        let healthy = self.healthy_misfit.as_ref()?;
        let (power, share) = m.levels();
        let ratio = output_error::misfit_ratio(&power, &share, healthy)?;
        // Off on the last update's own level: the window forgets a large misfit slowly (a
        // sensor at 30% gain without banks left it above for 40 s after it ended).
        let (lp, ls) = m.last_levels();
        let last = output_error::misfit_ratio(lp, ls, healthy).unwrap_or(ratio);
        // On once above MISFIT_CHANGE at every update for a window's time, the window's level
        // and the update's own (at once for the first search's rows, `immediate`: a fault
        // among them retracts it): what a fault's ringing leaves in the model's error falls
        // off, a local change stays.
        if ratio.min(last) <= output_error::MISFIT_CHANGE || actuator {
            self.misfit_pending = None;
        } else if self.misfit_pending.is_none() {
            self.misfit_pending = Some((start, t));
        }
        let sustained = self
            .misfit_pending
            .is_some_and(|(_, since)| immediate || t - since >= self.sustain);
        match self.misfit_alarm.take() {
            None if sustained => {
                let (from, _) = self.misfit_pending.take()?;
                self.misfit_alarm = Some(StructureAlarm {
                    start: from,
                    end: None,
                    kind: "change".into(),
                    frequency_scale: scale,
                });
                Some(true)
            }
            Some(mut a) if last < output_error::MISFIT_CLEAR => {
                a.end = Some(t);
                self.misfit_alarms.push(a);
                Some(false)
            }
            kept => {
                self.misfit_alarm = kept;
                None
            }
        }
    }

    /// What the model's output error says of the outputs: whether it is far above its healthy
    /// level ([`output_error::MISFIT_CHANGE`]) on more than half of them, the structure's doing
    /// ([`crate::isolation::Isolation::set_structure_changed`]); and per output whether it
    /// singles that output out ([`output_error::lone_outputs_above`]), the sensor's doing
    /// ([`crate::isolation::Isolation::set_singled`]). Nothing without it fitted.
    fn output_error_verdict(&self) -> (bool, Vec<bool>) {
        let (Some(m), Some(healthy)) = (self.misfit.as_ref(), self.healthy_misfit.as_ref()) else {
            return (false, Vec::new());
        };
        let (power, share) = m.levels();
        let ratio = output_error::MISFIT_CHANGE;
        (
            output_error::most_outputs_above(&power, &share, healthy, ratio),
            output_error::lone_outputs_above(&power, &share, healthy, ratio),
        )
    }

    /// The largest window levels of the model's output error so far (with it fitted).
    fn misfit_peak(&self) -> Option<&HealthyMisfit> {
        self.misfit.as_ref().and_then(Misfit::peak)
    }
}

/// The first search over the residuals ([`drift::estimate_scale`]): the scale of least pooled
/// residual energy of the full detectors over the buffered rows.
fn residual_search(
    tr: &Tracking,
    outs: &[&[f64]],
    ins: &[&[f64]],
    horizon: usize,
) -> Result<drift::ScaleEstimate, MonitorError> {
    let weight = tr.tracker.weights();
    // Healthy residuals at the right scale give each weighted residual's sum of squares
    // about its sample count: far above that, the walk stopped at a local minimum.
    let rows = outs.first().map_or(0, |y| y.len().saturating_sub(horizon));
    let scan_above = drift::SCAN_ABOVE_HEALTHY * (weight.len() * rows) as f64;
    // Each actuator's residual off its signature in 16 blocks, so that a gain fault
    // within these rows does not pull the search; only where each block holds enough
    // samples for the signature to take little of the scale's evidence with it.
    let block = rows / FIRST_SEARCH_BLOCKS;
    let block = (block >= MIN_BLOCK).then_some(block);
    drift::estimate_scale(
        &tr.grid,
        tr.jmax,
        weight,
        &[(outs, ins)],
        Some(scan_above),
        block,
    )
    .map_err(|e| MonitorError::Drift(e.to_string()))
}

/// One sensor bank's filter in a [`Monitor`].
#[derive(Debug, Clone)]
struct BankFilter {
    filter: ResidualFilter,
    /// The outputs it uses (all but its sensor).
    keep: Vec<usize>,
    y: Vec<f64>,
}

/// The sensor banks' filters of a [`Monitor`] and their last residuals, for the isolation
/// of its [`Pipeline`].
#[derive(Debug, Clone)]
struct BankFilters {
    banks: Vec<BankFilter>,
    /// Per bank, its last residuals and whether it has them.
    e: Vec<Vec<f64>>,
    ready: Vec<bool>,
}

impl BankFilters {
    /// The banks' filters, when the pipeline isolates over them (every bank calibrated) or,
    /// with `always`, whenever the detector has banks (for their residuals alone).
    fn new(det: &Detector, always: bool) -> Result<Option<Self>, MonitorError> {
        let isolating = det.calibration.is_some() && bank_calibrations(det).is_some();
        if det.sensor_banks.is_empty() || !(isolating || always) {
            return Ok(None);
        }
        let q = det.outputs.len();
        let r = det.inputs.len();
        let banks = det
            .sensor_banks
            .iter()
            .enumerate()
            .map(|(s, b)| {
                Ok(BankFilter {
                    filter: ResidualFilter::new(&b.detector).map_err(|e| {
                        MonitorError::InvalidDetector(format!("sensor bank {:?}: {e}", b.sensor))
                    })?,
                    keep: (0..q).filter(|&j| j != s).collect(),
                    y: vec![0.0; q - 1],
                })
            })
            .collect::<Result<Vec<_>, MonitorError>>()?;
        Ok(Some(Self {
            e: vec![vec![0.0; r]; banks.len()],
            ready: vec![false; banks.len()],
            banks,
        }))
    }

    /// The banks' residuals of row `k` of the rows filtered ahead.
    fn take(&mut self, ahead: &Ahead, k: usize) {
        let n = ahead.n;
        for ((e, ready), res) in self.e.iter_mut().zip(&mut self.ready).zip(&ahead.banks) {
            for (i, v) in e.iter_mut().enumerate() {
                *v = res[i * n + k];
            }
            *ready = true;
        }
    }

    /// Pushes one sample through the banks' filters (every sample, from the first).
    fn filter(&mut self, y: &[f64], u: &[f64]) {
        for ((b, e), ready) in self.banks.iter_mut().zip(&mut self.e).zip(&mut self.ready) {
            for (v, &j) in b.y.iter_mut().zip(&b.keep) {
                *v = y[j];
            }
            if b.y.iter().any(|v| !v.is_finite()) {
                // A sensor it uses dropped out: it pauses and refills its history.
                b.filter.reset();
                *ready = false;
                continue;
            }
            match b.filter.push(&b.y, u) {
                Some(res) => {
                    e.copy_from_slice(res);
                    *ready = true;
                }
                None => *ready = false,
            }
        }
    }
}

/// Sample-by-sample monitoring: constant memory, constant work and no allocation per sample.
#[derive(Debug, Clone)]
pub struct Monitor {
    names: Vec<String>,
    dt: f64,
    horizon: usize,
    q: usize,
    r: usize,
    filter: ResidualFilter,
    /// The decisions, with a calibration.
    pipeline: Option<Pipeline>,
    last_t: Option<f64>,
    samples: u64,
    sums: Sums,
    banks: Option<BankFilters>,
    dropouts: Option<Dropouts>,
    /// The sensor changes of the last push (dropouts, then the banks').
    sensor_changes: Vec<SensorChange>,
    /// Whether a first full history has been seen (rows are due from then on).
    started: bool,
    nan_row: Vec<f64>,
    ahead: Ahead,
    tracking: Option<Box<Tracking>>,
    /// The alarm changes of the first search's rows, decided when it ends
    /// ([`Monitor::replay`]).
    replayed: Vec<AlarmChange>,
    /// Those rows' residuals at the scale found, until taken ([`Monitor::take_replayed`]),
    /// when kept ([`Monitor::with_first_search`]).
    replayed_rows: Option<FirstSearch>,
    keep_first_search: bool,
    /// The last row's residuals and signatures.
    row_e: Vec<f64>,
    row_s: Vec<f64>,
    /// The detector's operating point, removed from every row, and the check of the
    /// record's offsets ([`crate::offsets`]).
    operating_point: Option<lti::offsets::OperatingPoint>,
    offset_check: Option<OffsetCheck>,
    /// The last row with the operating point removed (and decimated).
    yc: Vec<f64>,
    uc: Vec<f64>,
    /// With a detector at a lower rate than its records ([`Detector::resample`]): their
    /// low-pass and decimation, outputs then inputs.
    decimator: Option<lti::resample::Decimator>,
    /// Scratch: a row before decimation.
    row: Vec<f64>,
    /// Whether the residuals' `change` verdict has one on, and whether any `change` is on
    /// (that or the output error's).
    residual_change_on: bool,
    change_on: bool,
}

/// The first search's rows filtered again by the detectors at the scale it found, as its
/// decisions saw them ([`Monitor::take_replayed`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FirstSearch {
    /// Each row's time.
    pub time: Vec<f64>,
    /// Row by row, each actuator's residual (`[k * r + i]`).
    pub residuals: Vec<f64>,
    /// The same for the signatures.
    pub signatures: Vec<f64>,
}

impl FirstSearch {
    /// The rows of `time` (ascending) that are these rows, as `(row of time, row of these)`
    /// pairs, matched by the time's bits from the end (these are the last rows of the search;
    /// a dropout before them leaves earlier rows of `time` unmatched).
    pub fn matched(&self, time: &[f64]) -> Vec<(usize, usize)> {
        let mut out = Vec::with_capacity(self.time.len());
        let mut k = time.len();
        for (j, t) in self.time.iter().enumerate().rev() {
            while k > 0 && time[k - 1].to_bits() != t.to_bits() {
                k -= 1;
            }
            let Some(row) = k.checked_sub(1) else {
                break;
            };
            out.push((row, j));
            k = row;
        }
        out
    }
}

/// Rows filtered ahead by [`Monitor::prefilter`], consumed by [`Monitor::push`].
#[derive(Debug, Clone, Default)]
struct Ahead {
    /// The rows (`t`, outputs, inputs), to check that they are the ones pushed.
    rows: Vec<f64>,
    /// Rows held and the next to push.
    n: usize,
    next: usize,
    /// The full detectors' residuals and signatures, actuator by actuator (`[i * n + k]`),
    /// and each bank's residuals.
    e: Vec<f64>,
    s: Vec<f64>,
    banks: Vec<Vec<f64>>,
    /// Row `next`'s, per actuator.
    row_e: Vec<f64>,
    row_s: Vec<f64>,
    /// Scratch: the outputs and inputs row by row.
    y: Vec<f64>,
    u: Vec<f64>,
    bank_y: Vec<f64>,
}

/// Sensor dropouts ([`Monitor::with_dropouts`]).
#[derive(Debug, Clone)]
struct Dropouts {
    /// Per output, the start of its dropout under way.
    open: Vec<Option<f64>>,
    finished: Vec<Vec<SensorAlarm>>,
    /// Whether any output dropped out at the last push.
    any: bool,
}

/// A dropout as a sensor alarm.
fn dropout_alarm(start: f64, end: Option<f64>) -> SensorAlarm {
    SensorAlarm {
        start,
        end,
        peak: 0.0,
        kind: "dropout".into(),
        gain: None,
    }
}

/// Names a channel in messages.
fn channel_name(q: usize, c: usize) -> String {
    if c < q {
        format!("output {}", c + 1)
    } else {
        format!("input {}", c - q + 1)
    }
}

impl Monitor {
    /// A monitor for the detector, with empty histories and no alarm on.
    pub fn new(det: &Detector) -> Result<Self, MonitorError> {
        // The whole detector (calibration and banks too) before anything is allocated.
        det.validate().map_err(MonitorError::InvalidDetector)?;
        let filter = ResidualFilter::new(det).map_err(|e| match e {
            imatrix::FilterError::InvalidDetector(m) => MonitorError::InvalidDetector(m),
            other => MonitorError::InvalidDetector(other.to_string()),
        })?;
        let r = det.inputs.len();
        Ok(Self {
            names: det.inputs.clone(),
            dt: det.record_dt(),
            horizon: det.horizon,
            q: det.outputs.len(),
            r,
            filter,
            pipeline: det.calibration.as_ref().map(|cal| Pipeline::new(det, cal)),
            last_t: None,
            samples: 0,
            sums: Sums::new(r),
            banks: BankFilters::new(det, false)?,
            dropouts: None,
            sensor_changes: Vec::new(),
            started: false,
            nan_row: vec![f64::NAN; r],
            ahead: Ahead {
                row_e: vec![0.0; r],
                row_s: vec![0.0; r],
                ..Ahead::default()
            },
            tracking: None,
            replayed: Vec::new(),
            replayed_rows: None,
            keep_first_search: false,
            row_e: vec![0.0; r],
            row_s: vec![0.0; r],
            operating_point: det.operating_point.clone(),
            offset_check: OffsetCheck::new(det),
            yc: Vec::with_capacity(det.outputs.len()),
            uc: Vec::with_capacity(r),
            decimator: det
                .resample
                .map(|rs| lti::resample::Decimator::new(rs.factor, det.outputs.len() + r)),
            row: Vec::with_capacity(det.outputs.len() + r),
            residual_change_on: false,
            change_on: false,
        })
    }

    /// Follows the structure's drift ([`crate::drift`]): needs a detector with a drift model
    /// and a calibration; without them the monitor is returned as it was (see
    /// [`Monitor::is_tracking`]). Call before the first push.
    pub fn with_drift(self, det: &Detector, opts: DriftOptions) -> Result<Self, MonitorError> {
        self.with_drift_cached(det, opts, &GridCache::new())
    }

    /// [`Monitor::with_drift`] on the grid `grids` keeps for `det` (made and kept there if it
    /// holds none, or another detector's): the syntheses of earlier records monitored with
    /// it serve this one. The numbers are those of [`Monitor::with_drift`].
    pub fn with_drift_cached(
        mut self,
        det: &Detector,
        opts: DriftOptions,
        grids: &GridCache,
    ) -> Result<Self, MonitorError> {
        opts.validate().map_err(MonitorError::Drift)?;
        if det.drift.is_none() || det.calibration.is_none() {
            return Ok(self);
        }
        // Decisions with the calibration learnt with the drift tracked, when there is one.
        let det = &det.tracking();
        let (Some(model), Some(cal)) = (&det.drift, &det.calibration) else {
            return Ok(self);
        };
        self.pipeline = Some(Pipeline::new(det, cal).with_change_verdict(cal, det.dt));
        // The offsets are judged against the residuals' healthy level that decides.
        if self.samples == 0 {
            self.offset_check = OffsetCheck::new(det);
        }
        let banks = det.bank_equations().map_err(MonitorError::Drift)?;
        let grid = grids
            .grid(det, model, &banks, opts.step)
            .map_err(MonitorError::Drift)?;
        let deriv =
            ResidualFilter::new(det).map_err(|e| MonitorError::InvalidDetector(e.to_string()))?;
        let q_r = self.q + self.r;
        let fit = opts.fit.or(model.fit).unwrap_or(ScaleFit::Residuals);
        let settle_rows = output_error::settle_rows(grid.form());
        // The output error simulates the model's stable part: an identified model's
        // spurious unstable poles would make it diverge (`ModalForm::stable`).
        let output = (fit == ScaleFit::Output)
            .then(|| OutputTrack::new(grid.form().stable(), opts.step, opts.reach()));
        self.tracking = Some(Box::new(Tracking {
            grid,
            tracker: Tracker::new(opts, cal, det.dt, model.healthy),
            jmax: opts.reach(),
            deriv,
            d: vec![0.0; self.r],
            ahead_d: Vec::new(),
            buffer: vec![Vec::new(); q_r],
            times: Vec::new(),
            exact_at: None,
            moved: false,
            output,
            output_on: false,
            asked_fit: opts.fit,
            oe: vec![0.0; self.q],
            od: vec![0.0; self.q],
            misfit: None,
            healthy_misfit: model.misfit.clone(),
            misfit_alarm: None,
            misfit_alarms: Vec::new(),
            forget: (-opts.update / opts.window).exp(),
            settle_left: 0,
            settle_rows,
            misfit_pending: None,
            sustain: opts.window,
            acquire_rows: ((opts.acquire / det.dt).round() as usize).max(FIRST_SEARCH_MIN_ROWS)
                + det.horizon,
            banks: self.banks.is_some(),
            norms: model
                .calibration
                .as_ref()
                .map(|c| c.output_norms.clone())
                .unwrap_or_default(),
            bank_norms: model
                .calibration
                .as_ref()
                .map(|c| c.bank_output_norms.clone())
                .unwrap_or_default(),
            correlation: cal
                .actuators
                .iter()
                .map(|a| cal.window as f64 / a.dof.max(1.0))
                .sum::<f64>()
                / cal.actuators.len().max(1) as f64,
        }));
        Ok(self)
    }

    /// Whether the monitor follows the drift.
    pub fn is_tracking(&self) -> bool {
        self.tracking.is_some()
    }

    /// With drift tracking: the scale the detectors run at.
    pub fn scale(&self) -> Option<f64> {
        self.tracking.as_ref().map(|t| t.tracker.scale())
    }

    /// With drift tracking: the scale at each update so far (the first at the end of the
    /// first search).
    pub fn scale_series(&self) -> Option<&[ScalePoint]> {
        self.tracking.as_ref().map(|t| t.tracker.series())
    }

    /// With drift tracking: the latest estimate's 95% interval, as the series shows it.
    pub fn scale_ci(&self) -> Option<[f64; 2]> {
        self.tracking.as_ref().map(|t| t.tracker.shown_ci())
    }

    /// With drift tracking: the scales it may follow, `(low, high)` (`1 -+ range`, on the
    /// grid).
    pub fn scale_range(&self) -> Option<(f64, f64)> {
        self.tracking.as_ref().map(|t| {
            let lim = t.jmax as f64 * t.grid.step();
            (1.0 - lim, 1.0 + lim)
        })
    }

    /// With the scale fitted to the model's output error: each output's largest window
    /// power and share of its error so far (what calibration learns as healthy).
    pub fn misfit_peak(&self) -> Option<&HealthyMisfit> {
        self.tracking.as_ref().and_then(|t| t.misfit_peak())
    }

    /// With drift tracking, once the first search has ended: what the scale is fitted to
    /// (the model's output error where the detector asks for it and the model reproduces
    /// the record's outputs, else the residuals).
    pub fn scale_fit(&self) -> Option<ScaleFit> {
        self.tracking
            .as_ref()
            .filter(|t| t.tracker.acquired())
            .map(|t| {
                if t.output_on {
                    ScaleFit::Output
                } else {
                    ScaleFit::Residuals
                }
            })
    }

    /// Where the scale was asked to be fitted to the model's output error
    /// ([`DriftOptions::fit`]) and the first search took the residuals: why, for a front end
    /// to add its own words to.
    pub fn fit_warning(&self) -> Option<String> {
        let asked = self.tracking.as_ref()?.asked_fit;
        (asked == Some(ScaleFit::Output) && self.scale_fit() == Some(ScaleFit::Residuals)).then(|| {
            format!(
                "the frequency scale was fitted to the residuals, not to the model's output error: on this record's first search either the model simulated from rest leaves more than {:.0}% of the outputs' energy (it does not reproduce them: inputs that explain the outputs in part, or a model identified from other records), or the detectors at the output error's scale have a contrast more than {:.0}% below that at the residuals' least (a local change such as damage)",
                100.0 * output_error::OUTPUT_FIT_MAX,
                100.0 * (drift::FIT_CONTRAST_MARGIN - 1.0)
            )
        })
    }

    /// Whether the model's output error holds a `change` open.
    fn misfit_change_open(&self) -> bool {
        self.tracking
            .as_ref()
            .is_some_and(|tr| tr.misfit_alarm.is_some())
    }

    /// With drift tracking (and a healthy range): the structure alarms so far.
    pub fn structure_alarms(&self) -> Option<Vec<StructureAlarm>> {
        self.tracking.as_ref().map(|t| {
            let mut all = t.tracker.alarms();
            if let Some(p) = &self.pipeline {
                all.extend(p.structure_alarms());
            }
            all.extend(t.misfit_alarms.iter().cloned());
            all.extend(t.misfit_alarm.clone());
            all.sort_by(|a, b| a.start.total_cmp(&b.start));
            drift::merged_changes(all)
        })
    }

    /// The signatures of the last row that had residuals.
    pub fn signatures(&self) -> &[f64] {
        &self.row_s
    }

    /// With calibrated sensor banks (or [`Monitor::with_bank_residuals`]): each bank's
    /// residuals after the last row, if it has them.
    pub fn bank_residuals(&self) -> Option<(&[Vec<f64>], &[bool])> {
        self.banks.as_ref().map(|b| (&b.e[..], &b.ready[..]))
    }

    /// Loads the detectors at scale `s` into the filters: with `exact`, those synthesized at
    /// `s` itself, else interpolated between the grid points around it; the slopes always
    /// from those two. [`Monitor::push`] loads the exact ones at a move that follows a rest
    /// and at the first rest after moves, the interpolated ones at moves in a row: two
    /// syntheses per stretch of moves, not one per move, for a stream that drifts on.
    /// Interpolation at the grid's 0.001 left records halfway between grid points with a
    /// false shaker alarm (design's a1, a2 and a2, a4 detectors on the truss at 0.98775;
    /// method.md section 9).
    ///
    /// With the scale fitted to the model's output error nothing is fitted to the residuals'
    /// slopes, and at a rest the full detectors are those of the banks' finer grid
    /// ([`Grid::full_near`]): the grid points around `s` are synthesized only for moves.
    fn set_scale(&mut self, s: f64, exact: bool) -> Result<(), MonitorError> {
        let Some(tr) = self.tracking.as_mut() else {
            return Ok(());
        };
        let grid = tr.grid.clone();
        let h = grid.step();
        let j = (((s - 1.0) / h).floor() as i64).clamp(-tr.jmax, tr.jmax - 1);
        let w = ((s - grid.scale(j)) / h).clamp(0.0, 1.0);
        let err = |e: GridError| MonitorError::Drift(e.to_string());
        if let Some(o) = tr.output.as_mut() {
            o.follow(s).map_err(|e| err(e.into()))?;
        }
        let by_output = tr.output_on;
        // Exactly: the full detectors at `s` itself (by the output error, at the nearest
        // point of the finer grid), the banks at the nearest point of their finer grid
        // ([`drift::BANKS_STEP`]); else interpolated between the grid points around `s`,
        // with their banks. The residuals' slopes from those two points.
        let points = |banks: bool| -> Result<_, MonitorError> {
            Ok((
                grid.point(j, banks).map_err(err)?,
                grid.point(j + 1, banks).map_err(err)?,
            ))
        };
        let (full, around) = match (exact, by_output) {
            (true, true) => (grid.full_near(s).map_err(err)?.1.full.clone(), None),
            (true, false) => (
                grid.exact(s, false).map_err(err)?.full.clone(),
                Some(points(false)?),
            ),
            (false, _) => {
                let (lo, hi) = points(tr.banks)?;
                (drift::blend(&lo.full, &hi.full, w), Some((lo, hi)))
            }
        };
        let own_banks = if exact && tr.banks {
            Some(grid.banks_near(s).map_err(err)?.1)
        } else {
            None
        };
        tr.exact_at = exact.then_some(s);
        if !tr.norms.is_empty() {
            if let Some(p) = self.pipeline.as_mut() {
                p.set_threshold_factors(&drift::noise_factors(
                    &drift::output_norms(&full),
                    &tr.norms,
                ));
            }
        }
        let filter_err = |e: imatrix::FilterError| MonitorError::Drift(e.to_string());
        self.filter.set_equations(&full).map_err(filter_err)?;
        if let (false, Some((lo, hi))) = (by_output, &around) {
            tr.deriv
                .set_equations(&drift::slope(&lo.full, &hi.full, h))
                .map_err(filter_err)?;
        }
        if let Some(banks) = self.banks.as_mut() {
            for (b, f) in banks.banks.iter_mut().enumerate() {
                let eq = match (&own_banks, &around) {
                    (Some(own), _) => own.get(b).cloned(),
                    (None, Some((lo, hi))) => match (lo.banks.get(b), hi.banks.get(b)) {
                        (Some(l), Some(u)) => Some(drift::blend(l, u, w)),
                        _ => None,
                    },
                    (None, None) => None,
                };
                if let Some(eq) = eq {
                    f.filter.set_equations(&eq).map_err(filter_err)?;
                    if let (Some(norms), Some(p)) = (tr.bank_norms.get(b), self.pipeline.as_mut()) {
                        p.set_bank_threshold_factors(
                            b,
                            &drift::noise_factors(&drift::output_norms(&eq), norms),
                        );
                    }
                }
            }
        }
        Ok(())
    }

    /// The first search over the buffered rows: the scale of least pooled residual energy.
    fn acquire(&mut self, t: f64) -> Result<(), MonitorError> {
        let Some(tr) = self.tracking.as_mut() else {
            return Ok(());
        };
        let q = self.q;
        let buffer = std::mem::take(&mut tr.buffer);
        let times = std::mem::take(&mut tr.times);
        let outs: Vec<&[f64]> = buffer[..q].iter().map(Vec::as_slice).collect();
        let ins: Vec<&[f64]> = buffer[q..].iter().map(Vec::as_slice).collect();
        // The model's output error where it reproduces the outputs, else the residuals. Where
        // it reproduced the healthy records (its healthy level calibrated) and no scale of the
        // family brings it near that level now, the structure changed beyond the family:
        // `beyond`, the output error's least then the first search's scale (below).
        let mut beyond = None;
        let by_output = match &tr.output {
            Some(track) => {
                let found =
                    crate::output_error::search(track.form(), &outs, &ins, tr.jmax, tr.grid.step())
                        .map_err(|e| MonitorError::Drift(e.to_string()))?;
                if found.misfit <= crate::output_error::OUTPUT_FIT_MAX {
                    Some(found)
                } else {
                    // In every block of the rows: actuator faults over part of them (the
                    // Section III system's first 40 s hold four) raise the error there only.
                    let far = tr.healthy_misfit.as_ref().is_some_and(|h| {
                        output_error::misfit_ratio(&found.power, &found.share, h)
                            .is_some_and(|r| r > output_error::MISFIT_CHANGE)
                            && found.above_in_every_block(h, output_error::MISFIT_CHANGE)
                    });
                    beyond = far.then_some(found);
                    None
                }
            }
            None => None,
        };
        // The output error's scale only where its detectors' contrast on these rows is at
        // least that at the residuals' least over [`drift::FIT_CONTRAST_MARGIN`]: where a
        // local change (damage) or unequal drifts leave the family short, the residuals'
        // scale nulls the residuals better. On the truss drifted 0-2% (150 Hz, 1.5% noise,
        // design's detectors) the output error's scale has the higher contrast (the inverse
        // squared contrasts' ratio 0.10-1.00); with a bay-1 longeron, member 53, at 70% (four
        // sensors) 1.42, and tracked there shaker 2's total loss over 30-40 s never ended.
        // The residuals' least is the whole walk's: tried and not kept, the least nearest
        // the output error's scale (Gauss-Newton from it) and the contrast at the first
        // search's points either side of it, both of which changed the verdict on healthy
        // records (this contrast moves by a factor of three within 3e-4 of the scale on a
        // four-sensor truss detector). Where the model reproduces the outputs its error is
        // followed either way, for the structure verdict ([`output_error::MISFIT_CHANGE`]).
        // Where the model at the output error's scale reproduces these rows as well as the
        // healthy records ([`output_error::MISFIT_HOLDS`]), that scale without the weighing.
        // The residuals' search (the walk's syntheses, most of a cold record's cost with a
        // large identified model) runs only where its scale is used.
        let reproduces = by_output.as_ref().is_some_and(|found| {
            tr.healthy_misfit.as_ref().is_some_and(|h| {
                output_error::misfit_ratio(&found.power, &found.share, h)
                    .is_some_and(|r| r <= output_error::MISFIT_HOLDS)
            })
        });
        let by_residuals = if reproduces {
            None
        } else {
            Some(residual_search(tr, &outs, &ins, self.horizon)?)
        };
        let fitted = match (&by_output, &by_residuals) {
            (Some(_), None) => true,
            (Some(found), Some(by_residuals)) => drift::output_scale_holds(
                &tr.grid,
                found.scale,
                by_residuals.scale,
                &[(&outs, &ins)],
            )
            .map_err(MonitorError::Drift)?,
            (None, _) => false,
        };
        let (estimate, se) = match (&by_output, &beyond) {
            (Some(found), _) if fitted => {
                tr.tracker.set_weights(
                    found
                        .power
                        .iter()
                        .map(|p| if *p > 0.0 { 1.0 / p } else { 0.0 })
                        .collect(),
                );
                tr.output_on = true;
                (found.scale, found.se)
            }
            // The structure changed beyond the family: the residuals' least is the change's
            // as much as the scale's, the output error's least the model's best match (the
            // tip batten, member 44, at 70% on the truss, design's a1, a4 detector: the
            // outputs' error over 25% of their energy at every scale, 0.02% on the healthy
            // records; the residuals' least 1.0101, the output error's 1.0000, the bending
            // modes unchanged). Tracked on by the residuals from there.
            (None, Some(found)) => (found.scale, found.se),
            _ => {
                let by_residuals = match by_residuals {
                    Some(r) => r,
                    None => residual_search(tr, &outs, &ins, self.horizon)?,
                };
                (by_residuals.scale, by_residuals.se(tr.correlation))
            }
        };
        match by_output.as_ref().or(beyond.as_ref()) {
            Some(found) => {
                tr.misfit = Some(Misfit::new(
                    tr.forget,
                    &found.power,
                    &found.share,
                    found.rows,
                ))
            }
            None => tr.output = None,
        }
        // The scale is a priori anywhere in the range, and the search's estimate is normal
        // about the truth with its standard error: the detectors start at the posterior
        // mean, the estimate's law truncated to the range. Rows that carry little of the
        // inputs (a bridge before the earthquake's strong motion) leave the minimum flat: on
        // the Meloland overpass the search went to the end of the range, 0.95 with a
        // standard error of 0.04 (a `drift` alarm for 15 s on a healthy record), and starts
        // at 0.98 instead; an estimate several standard errors inside the range (the truss's
        // 4 s searches, standard errors below 1e-4) is kept as it is.
        let range = tr.tracker.range();
        let scale = crate::stats::truncated_normal_mean(estimate, se, 1.0 - range, 1.0 + range);
        // A first search whose output error is far above its healthy level: a `change` from
        // its first row (no `drift` then), unless an actuator alarm among its rows explains
        // it (decided below).
        let start = times.first().copied().unwrap_or(t);
        tr.misfit_verdict(t, start, false, scale, true);
        tr.tracker
            .set_change(tr.misfit_alarm.is_some() || tr.misfit_pending.is_some());
        tr.tracker.set_acquired(t, scale, estimate, se);
        let (changed, singled) = tr.output_error_verdict();
        self.set_scale(scale, true)?;
        if let Some(p) = self.pipeline.as_mut() {
            p.set_output_error(changed, &singled);
        }
        self.replay(&buffer, &times);
        let faulted = self
            .pipeline
            .as_ref()
            .is_some_and(|p| p.alarms().iter().any(|a| !a.is_empty()));
        if let Some(tr) = self.tracking.as_mut() {
            if faulted {
                // What the fault left in the search's rows and in the model's state: neither
                // is the structure's.
                if tr.misfit_alarm.take().is_some() {
                    tr.tracker.set_change(false);
                }
                if let Some(m) = tr.misfit.as_mut() {
                    m.clear();
                }
                tr.misfit_pending = None;
                tr.settle_left = tr.settle_rows;
            }
        }
        Ok(())
    }

    /// The first search's rows decided again at the scale it found: the full detectors and
    /// the banks filter them from an empty history (their own, which hold the same rows, go
    /// on), and each row of residuals goes to the decisions at its own time; the alarm
    /// changes are the acquiring row's [`Step::changes`]. Before the search no alarm is
    /// decided (the residuals of the detectors as identified carry the drift's mismatch), so
    /// without this the search's rows would decide nothing: a fault in the Section III
    /// system's first 40 s, or in the truss's first 4 s.
    fn replay(&mut self, buffer: &[Vec<f64>], times: &[f64]) {
        self.replayed.clear();
        let scale = self.scale().unwrap_or(1.0);
        let (q, r) = (self.q, self.r);
        let outside = self.misfit_change_open();
        let Some(p) = self.pipeline.as_mut() else {
            return;
        };
        p.set_scale(scale);
        p.set_outside_change(outside);
        let mut filter = self.filter.clone();
        filter.reset();
        let mut banks = self.banks.clone();
        if let Some(b) = banks.as_mut() {
            b.banks.iter_mut().for_each(|f| f.filter.reset());
            b.ready.iter_mut().for_each(|v| *v = false);
        }
        let (mut y, mut u) = (vec![0.0; q], vec![0.0; r]);
        let mut rows = FirstSearch::default();
        let keep = self.keep_first_search;
        for (k, &t) in times.iter().enumerate() {
            for (v, ch) in y.iter_mut().chain(u.iter_mut()).zip(buffer) {
                *v = ch[k];
            }
            if let Some(b) = banks.as_mut() {
                b.filter(&y, &u);
            }
            let Some((e, s)) = filter.push_with_signatures(&y, &u) else {
                continue;
            };
            let (bank_e, ready) = match &banks {
                Some(b) if p.has_banks() => (&b.e[..], &b.ready[..]),
                _ => (&[][..], &[][..]),
            };
            p.set_behind((times.len() - 1 - k) as u64);
            p.push(t, &y, e, s, bank_e, ready);
            self.replayed.extend_from_slice(p.changes());
            if keep {
                rows.time.push(t);
                rows.residuals.extend_from_slice(e);
                rows.signatures.extend_from_slice(s);
            }
        }
        p.set_behind(0);
        self.replayed_rows = keep.then_some(rows);
    }

    /// With [`Monitor::with_first_search`]: the first search's rows as decided once it ended,
    /// once (`None` before, and after the first call). The residuals [`Step`] gave for them
    /// are those of the detectors as identified.
    pub fn take_replayed(&mut self) -> Option<FirstSearch> {
        self.replayed_rows.take()
    }

    /// Filters the leading rows of `rows` ahead, together (several times faster than one by
    /// one, with the same bits), for the [`Monitor::push`] calls that must follow, one per
    /// row and in order. `rows` holds rows of `1 + q + r` values: `t`, the outputs, the
    /// inputs. Returns how many rows were taken: up to [`imatrix::filter::BLOCK`], stopping
    /// before the first row that `push` would refuse or that has a dropout, and none while
    /// a filter is still filling its history or rows taken before are still to push (then
    /// push them one by one as usual).
    pub fn prefilter(&mut self, rows: &[f64]) -> usize {
        let (q, r) = (self.q, self.r);
        let width = 1 + q + r;
        if self.ahead.next < self.ahead.n
            || self.decimator.is_some()
            || rows.len() % width != 0
            || !self.filter.is_warm()
            || self
                .banks
                .as_ref()
                .is_some_and(|b| b.banks.iter().any(|f| !f.filter.is_warm()))
        {
            return 0;
        }
        // With drift tracking the coefficients change only after a block: a block ends at
        // the row that ends the first search or an update.
        let limit = match self.tracking.as_ref() {
            None => imatrix::filter::BLOCK,
            Some(tr) if !tr.output_on && !tr.deriv.is_warm() => return 0,
            Some(tr) if tr.tracker.acquired() => tr.tracker.left_in_update(),
            Some(tr) => tr.acquire_rows.saturating_sub(tr.buffer[0].len()),
        }
        .min(imatrix::filter::BLOCK);
        let mut last_t = self.last_t;
        let mut n = 0;
        for (k, row) in rows.chunks_exact(width).take(limit).enumerate() {
            let (t, y, u) = (row[0], &row[1..1 + q], &row[1 + q..]);
            let sample = self.samples + k as u64;
            if y.iter().any(|v| !v.is_finite()) || self.check_at(last_t, sample, t, y, u).is_err() {
                break;
            }
            last_t = Some(t);
            n += 1;
        }
        if n == 0 {
            return 0;
        }
        let a = &mut self.ahead;
        a.rows.clear();
        a.rows.extend_from_slice(&rows[..n * width]);
        a.y.clear();
        a.u.clear();
        for row in a.rows.chunks_exact(width) {
            match &self.operating_point {
                Some(op) => {
                    a.y.extend(row[1..1 + q].iter().zip(&op.outputs).map(|(v, m)| v - m));
                    a.u.extend(row[1 + q..].iter().zip(&op.inputs).map(|(v, m)| v - m));
                }
                None => {
                    a.y.extend_from_slice(&row[1..1 + q]);
                    a.u.extend_from_slice(&row[1 + q..]);
                }
            }
        }
        let Some((e, sig)) = self.filter.extend(&a.y, &a.u) else {
            return 0;
        };
        a.e.clear();
        a.e.extend_from_slice(e);
        a.s.clear();
        a.s.extend_from_slice(sig);
        // The residuals' slopes, where the tracker fits the residuals.
        if let Some(tr) = self.tracking.as_mut().filter(|tr| !tr.output_on) {
            let (d, _) = tr.deriv.extend(&a.y, &a.u).unwrap_or((&[], &[]));
            tr.ahead_d.clear();
            tr.ahead_d.extend_from_slice(d);
        }
        if let Some(banks) = self.banks.as_mut() {
            a.banks.resize(banks.banks.len(), Vec::new());
            for (b, res) in banks.banks.iter_mut().zip(&mut a.banks) {
                a.bank_y.clear();
                for row in a.y.chunks_exact(q) {
                    a.bank_y.extend(b.keep.iter().map(|&j| row[j]));
                }
                // Warm (checked above) and at most BLOCK rows: it takes them.
                let (e, _) = b.filter.extend(&a.bank_y, &a.u).unwrap_or((&[], &[]));
                res.clear();
                res.extend_from_slice(e);
            }
        }
        a.n = n;
        a.next = 0;
        n
    }

    /// Runs every sensor bank's filters, calibrated or not, so that [`Monitor::bank_residuals`]
    /// has their residuals (what calibrating the banks needs); they decide nothing until the
    /// banks are calibrated.
    pub fn with_bank_residuals(mut self, det: &Detector) -> Result<Self, MonitorError> {
        if self.banks.is_none() {
            self.banks = BankFilters::new(det, true)?;
        }
        Ok(self)
    }

    /// Keeps the first search's rows as they were decided, filtered again at the scale it
    /// found, for [`Monitor::take_replayed`] (a whole record's run; a stream has no use for
    /// them).
    pub fn with_first_search(mut self) -> Self {
        self.keep_first_search = true;
        self
    }

    /// Takes a non-finite output value as a dropout of that sensor instead of an error: the
    /// detectors that use the sensor pause (their residuals are NaN, their alarms hold) and
    /// refill their history once it is back; the sensor bank without it goes on; the
    /// dropout is a sensor alarm of kind `dropout`. Inputs and times must stay finite.
    pub fn with_dropouts(mut self) -> Self {
        self.dropouts = Some(Dropouts {
            open: vec![None; self.q],
            finished: vec![Vec::new(); self.q],
            any: false,
        });
        self
    }

    /// Pushes one sample at time `t`: `y` one value per detector output, `u` one commanded
    /// value per detector input, in the detector's order. Returns the residuals (and alarm
    /// changes) once `p + 1` samples have been seen. A refused sample changes nothing.
    pub fn push(&mut self, t: f64, y: &[f64], u: &[f64]) -> Result<Option<Step<'_>>, MonitorError> {
        self.check(t, y, u)?;
        let ahead = self.ahead.next < self.ahead.n;
        if ahead {
            let width = 1 + self.q + self.r;
            let a = &self.ahead;
            let row = &a.rows[a.next * width..(a.next + 1) * width];
            let same =
                |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
            if row[0].to_bits() != t.to_bits()
                || !same(&row[1..1 + self.q], y)
                || !same(&row[1 + self.q..], u)
            {
                return Err(MonitorError::NotPrefiltered {
                    sample: self.samples,
                });
            }
        }
        self.last_t = Some(t);
        self.samples += 1;
        self.sensor_changes.clear();
        if let Some(c) = self.offset_check.as_mut() {
            if y.iter().all(|v| v.is_finite()) {
                c.push(y, u);
            }
        }
        self.yc.clear();
        self.uc.clear();
        match &self.operating_point {
            Some(op) => {
                self.yc
                    .extend(y.iter().zip(&op.outputs).map(|(v, m)| v - m));
                self.uc.extend(u.iter().zip(&op.inputs).map(|(v, m)| v - m));
            }
            None => {
                self.yc.extend_from_slice(y);
                self.uc.extend_from_slice(u);
            }
        }
        // At a lower rate than the records: only every k-th sample, filtered, goes on (with
        // the time stamp of the sample it is centred on).
        let t = match self.decimator.as_mut() {
            None => t,
            Some(dec) => {
                self.row.clear();
                self.row.extend_from_slice(&self.yc);
                self.row.extend_from_slice(&self.uc);
                let Some((tc, v)) = dec.push(t, &self.row) else {
                    return Ok(None);
                };
                let q = self.yc.len();
                self.yc.copy_from_slice(&v[..q]);
                self.uc.copy_from_slice(&v[q..]);
                tc
            }
        };
        if let Some(d) = self.dropouts.as_mut() {
            d.any = false;
            for (s, v) in self.yc.iter().enumerate() {
                let dropped = !v.is_finite();
                d.any |= dropped;
                match (dropped, d.open[s]) {
                    (true, None) => {
                        d.open[s] = Some(t);
                        self.sensor_changes.push(SensorChange::On {
                            sensor: s,
                            t,
                            start: t,
                            dropout: true,
                        });
                    }
                    (false, Some(start)) => {
                        d.open[s] = None;
                        let alarm = dropout_alarm(start, Some(t));
                        d.finished[s].push(alarm.clone());
                        self.sensor_changes
                            .push(SensorChange::Off { sensor: s, alarm });
                    }
                    _ => {}
                }
            }
        }
        let dropped = self.dropouts.as_ref().is_some_and(|d| d.any);
        if ahead {
            let a = &mut self.ahead;
            let k = a.next;
            a.next += 1;
            for i in 0..self.r {
                a.row_e[i] = a.e[i * a.n + k];
                a.row_s[i] = a.s[i * a.n + k];
            }
            if let Some(banks) = self.banks.as_mut() {
                banks.take(a, k);
            }
        } else if let Some(banks) = self.banks.as_mut() {
            banks.filter(&self.yc, &self.uc);
        }
        if let Some(tr) = self.tracking.as_mut() {
            if !tr.tracker.acquired() {
                if dropped {
                    // The first search needs whole rows: it starts again after a dropout.
                    tr.buffer.iter_mut().for_each(Vec::clear);
                    tr.times.clear();
                } else {
                    for (b, v) in tr.buffer.iter_mut().zip(self.yc.iter().chain(&self.uc)) {
                        b.push(*v);
                    }
                    tr.times.push(t);
                }
                if let Some(o) = tr.output.as_mut() {
                    o.keep(&self.uc);
                }
            } else if let Some(o) = tr.output.as_mut() {
                let (e, d) = o.push(tr.tracker.scale(), &self.yc, &self.uc);
                tr.oe.copy_from_slice(e);
                tr.od.copy_from_slice(d);
            }
        }
        let filtered = if dropped {
            self.filter.reset();
            if let Some(tr) = self.tracking.as_mut() {
                tr.deriv.reset();
            }
            false
        } else if ahead {
            self.row_e.copy_from_slice(&self.ahead.row_e);
            self.row_s.copy_from_slice(&self.ahead.row_s);
            if let Some(tr) = self.tracking.as_mut().filter(|tr| !tr.output_on) {
                let (n, k) = (self.ahead.n, self.ahead.next - 1);
                for (i, d) in tr.d.iter_mut().enumerate() {
                    *d = tr.ahead_d[i * n + k];
                }
            }
            true
        } else {
            if let Some(tr) = self.tracking.as_mut().filter(|tr| !tr.output_on) {
                if let Some(d) = tr.deriv.push(&self.yc, &self.uc) {
                    tr.d.copy_from_slice(d);
                }
            }
            match self.filter.push_with_signatures(&self.yc, &self.uc) {
                Some((e, sig)) => {
                    self.row_e.copy_from_slice(e);
                    self.row_s.copy_from_slice(sig);
                    true
                }
                None => false,
            }
        };
        // The model-free checks see every row that is due (from the first full history on).
        if self.started || filtered {
            if let Some(p) = self.pipeline.as_mut() {
                let changes = p.check_sensors(t, &self.yc);
                self.sensor_changes.extend(changes.iter().cloned());
            }
        }
        let scale = self.scale();
        if !filtered {
            // A dropout, or refilling after one: the row is due, its residuals are not.
            return Ok(self.started.then_some(Step {
                t,
                residuals: &self.nan_row,
                changes: &[],
                levels: None,
                sensor_changes: &self.sensor_changes,
                scale,
                structure_change: None,
                local_change: None,
            }));
        }
        self.started = true;
        if let Some(i) = self.row_e.iter().position(|v| !v.is_finite()) {
            return Err(MonitorError::Overflow {
                sample: self.samples - 1,
                actuator: self.names[i].clone(),
            });
        }
        self.sums.add(&self.row_e);
        if let Some(c) = self.offset_check.as_mut() {
            c.push_residual(&self.row_e);
        }
        // Alarms wait for the first search of the scale (which then decides its rows').
        let deciding = self
            .tracking
            .as_ref()
            .is_none_or(|tr| tr.tracker.acquired());
        let mut pushed = false;
        if deciding {
            let outside = self.misfit_change_open();
            if let Some(p) = self.pipeline.as_mut() {
                p.set_scale(scale.unwrap_or(1.0));
                p.set_outside_change(outside);
                let (bank_e, ready) = match &self.banks {
                    Some(b) if p.has_banks() => (&b.e[..], &b.ready[..]),
                    _ => (&[][..], &[][..]),
                };
                p.push(t, &self.yc, &self.row_e, &self.row_s, bank_e, ready);
                self.sensor_changes
                    .extend(p.isolation_changes().iter().cloned());
                pushed = true;
            }
        }
        // The drift: tracked once acquired (as the alarms on allow, `Pipeline::gate`), else
        // the first search once its rows are in.
        let mut structure_change = None;
        let mut misfit_change = None;
        let mut acquire = false;
        // With a new scale, whether the detectors synthesized at it are loaded.
        let mut load = None;
        if let Some(tr) = self.tracking.as_mut() {
            if tr.tracker.acquired() {
                let searched_to = tr.tracker.series().first().map_or(t, |p| p.t);
                let gate = self
                    .pipeline
                    .as_ref()
                    .map_or(crate::drift::Gate::Open, |p| p.gate(searched_to));
                let updates = tr.tracker.series().len();
                // The output error fitted only once no alarm is reported and the model has
                // rung down what a fault left in it; a reported alarm empties the misfit's
                // window of what the fault put there before it was reported.
                let reporting = self.pipeline.as_ref().is_some_and(Pipeline::reporting);
                let settled = if reporting {
                    tr.settle_left = tr.settle_rows;
                    if let Some(m) = tr.misfit.as_mut() {
                        m.clear();
                    }
                    tr.misfit_pending = None;
                    false
                } else if tr.settle_left > 0 {
                    tr.settle_left -= 1;
                    false
                } else {
                    true
                };
                if settled {
                    if let Some(m) = tr.misfit.as_mut() {
                        m.add(&tr.oe, &self.yc);
                    }
                }
                let gate = if tr.output_on && (reporting || tr.settle_left > 0) {
                    crate::drift::Gate::Frozen
                } else {
                    gate
                };
                tr.tracker.set_change(
                    self.change_on || tr.misfit_alarm.is_some() || tr.misfit_pending.is_some(),
                );
                let new_scale = if tr.output_on {
                    tr.tracker.push(t, &tr.oe, &tr.od, gate)
                } else {
                    tr.tracker.push(t, &self.row_e, &tr.d, gate)
                };
                structure_change = tr.tracker.changed();
                if tr.tracker.series().len() != updates {
                    if tr.misfit.as_mut().is_some_and(Misfit::update) {
                        // A shaker's signature explaining its residual, its delivered
                        // fraction's interval off 1: the model's error is that shaker's
                        // (a loss too small or too slow for an alarm yet), not the
                        // structure's.
                        let actuator = self.pipeline.as_ref().is_some_and(|p| {
                            (0..self.r).any(|i| {
                                p.delivered(i).is_some_and(|e| {
                                    (e.ci[0] > 1.0 || e.ci[1] < 1.0)
                                        && e.explained >= output_error::ACTUATOR_EXPLAINS
                                })
                            })
                        });
                        let scale = tr.tracker.scale();
                        misfit_change = tr.misfit_verdict(t, t, actuator, scale, false);
                        if let Some(p) = self.pipeline.as_mut() {
                            let (changed, singled) = tr.output_error_verdict();
                            p.set_output_error(changed, &singled);
                        }
                    }
                    // A move after a rest, and the first rest after moves, load the exact
                    // detectors; moves in a row the interpolated ones.
                    let scale = tr.tracker.scale();
                    load = match new_scale {
                        Some(s) => Some((s, !tr.moved)),
                        None if tr.exact_at != Some(scale) => Some((scale, true)),
                        None => None,
                    };
                    tr.moved = new_scale.is_some();
                }
            } else if tr.buffer[0].len() >= tr.acquire_rows {
                acquire = true;
            }
        }
        if acquire {
            self.acquire(t)?;
            structure_change = self.tracking.as_ref().and_then(|tr| tr.tracker.changed());
            misfit_change = self
                .tracking
                .as_ref()
                .and_then(|tr| tr.misfit_alarm.is_some().then_some(true));
        } else if let Some((s, exact)) = load {
            self.set_scale(s, exact)?;
        }
        let (changes, levels): (&[AlarmChange], _) = match (self.pipeline.as_ref(), pushed) {
            (Some(p), true) => (p.changes(), Some(p.levels())),
            // The first search's rows, decided as it ends.
            (Some(p), false) if acquire => (&self.replayed[..], Some(p.levels())),
            _ => (&[], None),
        };
        let residual_change = match (self.pipeline.as_ref(), pushed) {
            (Some(p), true) => p.structure_changed(),
            // A `change` its rows left on.
            (Some(p), false) if acquire => p
                .structure_alarms()
                .iter()
                .any(|a| a.end.is_none())
                .then_some(true),
            _ => None,
        };
        // A `change` is on while the residuals' verdict or the output error's has one on.
        if let Some(on) = residual_change {
            self.residual_change_on = on;
        }
        let misfit_on = self.misfit_change_open();
        let local_change = match (residual_change, misfit_change) {
            (None, None) => None,
            _ => {
                let on = self.residual_change_on || misfit_on;
                (on != self.change_on).then_some(on)
            }
        };
        self.change_on = self.residual_change_on || misfit_on;
        Ok(Some(Step {
            t,
            residuals: &self.row_e,
            changes,
            levels,
            sensor_changes: &self.sensor_changes,
            scale,
            structure_change,
            local_change,
        }))
    }

    fn check(&self, t: f64, y: &[f64], u: &[f64]) -> Result<(), MonitorError> {
        self.check_at(self.last_t, self.samples, t, y, u)
    }

    /// [`Monitor::check`] of sample `sample` after a sample at `last_t`.
    fn check_at(
        &self,
        last_t: Option<f64>,
        sample: u64,
        t: f64,
        y: &[f64],
        u: &[f64],
    ) -> Result<(), MonitorError> {
        for (what, found, expected) in [("outputs", y.len(), self.q), ("inputs", u.len(), self.r)] {
            if found != expected {
                return Err(MonitorError::Channels {
                    what,
                    found,
                    expected,
                });
            }
        }
        let skip = if self.dropouts.is_some() { y.len() } else { 0 };
        if let Some(c) = y
            .iter()
            .chain(u)
            .enumerate()
            .skip(skip)
            .find(|(_, v)| !v.is_finite())
            .map(|(c, _)| c)
        {
            return Err(MonitorError::NonFinite {
                sample,
                what: channel_name(self.q, c),
                value: if c < self.q { y[c] } else { u[c - self.q] },
            });
        }
        if !t.is_finite() {
            return Err(MonitorError::NonFinite {
                sample,
                what: "time".into(),
                value: t,
            });
        }
        if let Some(prev) = last_t {
            check_step(prev, t, self.dt).map_err(|source| MonitorError::Time { sample, source })?;
        }
        Ok(())
    }

    /// With an operating point in the detector: the check of the record's offsets, final
    /// once [`Monitor::offsets_complete`], over the samples so far before.
    pub fn offsets(&self) -> Option<Offsets> {
        self.offset_check.as_ref().map(OffsetCheck::result)
    }

    /// Whether the offset check has seen its whole stretch ([`crate::offsets::CHECK_SECONDS`]).
    pub fn offsets_complete(&self) -> bool {
        self.offset_check
            .as_ref()
            .is_some_and(OffsetCheck::complete)
    }

    /// Samples accepted so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The windowed RMS of each actuator after the last sample (with a calibration).
    pub fn levels(&self) -> Option<&[f64]> {
        self.pipeline.as_ref().map(Pipeline::levels)
    }

    /// The delivered fraction of actuator `i` over the longest full window (with a
    /// delivered-fraction calibration, [`crate::delivered`]).
    pub fn delivered(&self, i: usize) -> Option<Estimate> {
        self.pipeline.as_ref().and_then(|p| p.delivered(i))
    }

    /// The residual statistics so far.
    pub fn summary(&self) -> Summary {
        self.sums.summary()
    }

    /// The alarms so far per actuator (with a calibration), those still on last with no end
    /// (with sensor banks: those the banks confirmed).
    pub fn alarms(&self) -> Option<Vec<Vec<Alarm>>> {
        self.pipeline.as_ref().map(Pipeline::alarms)
    }

    /// With calibrated sensor banks, the sensor alarms so far per sensor, those still on
    /// last with no end.
    pub fn sensor_alarms(&self) -> Option<Vec<Vec<SensorAlarm>>> {
        let mut all = self.pipeline.as_ref().and_then(Pipeline::sensor_alarms);
        if let Some(d) = &self.dropouts {
            let happened =
                d.open.iter().any(Option::is_some) || d.finished.iter().any(|f| !f.is_empty());
            if happened {
                let list = all.get_or_insert_with(|| vec![Vec::new(); self.q]);
                for ((alarms, done), open) in list.iter_mut().zip(&d.finished).zip(&d.open) {
                    alarms.extend(done.iter().cloned());
                    alarms.extend(open.map(|start| dropout_alarm(start, None)));
                    alarms.sort_by(|a, b| a.start.total_cmp(&b.start));
                }
            }
        }
        all
    }

    /// The end of the record: its summary and alarms, or an error if it was too short for
    /// one residual.
    pub fn finish(&self) -> Result<Outcome, MonitorError> {
        if self.sums.rows == 0 {
            return Err(match &self.decimator {
                Some(dec) => MonitorError::TooShortDecimated {
                    found: self.samples,
                    p: self.horizon,
                    factor: dec.factor(),
                    delay: dec.delay(),
                    needed: (2 * dec.delay() + self.horizon * dec.factor() + 1) as u64,
                },
                None => MonitorError::TooShort {
                    found: self.samples,
                    p: self.horizon,
                },
            });
        }
        Ok(Outcome {
            summary: self.summary(),
            alarms: self.alarms(),
        })
    }
}

/// The time stamps of a whole record.
#[derive(Debug, Clone, Copy)]
pub enum Time<'a> {
    /// One time stamp per sample (a record's time column).
    Stamps(&'a [f64]),
    /// Uniform sampling from `t0` at `dt` (checked against the detector's sample time).
    Uniform {
        /// Time of the first sample, s.
        t0: f64,
        /// Sample time, s.
        dt: f64,
    },
}

/// What monitoring a whole record gives.
#[derive(Debug, Clone, PartialEq)]
pub struct Monitored {
    /// Time of each residual sample (sample `p` first).
    pub time: Vec<f64>,
    /// One residual vector per actuator, `N - p` values each.
    pub residuals: Vec<Vec<f64>>,
    /// With a calibration: the windowed RMS statistic of each residual, sample by sample.
    pub levels: Option<Vec<Vec<f64>>>,
    /// With a calibration: the alarms per actuator (those on at the end have no end).
    pub alarms: Option<Vec<Vec<Alarm>>>,
    /// The signatures `s_i` ([`imatrix::signatures`]), aligned with the residuals.
    pub signatures: Vec<Vec<f64>>,
    /// Residual statistics.
    pub summary: Summary,
    /// Per sensor bank ([`imatrix::banks`]), its residuals per actuator (each from the bank's
    /// own horizon on); empty without banks.
    pub bank_residuals: Vec<Vec<Vec<f64>>>,
    /// With calibrated banks or model-free checks ([`crate::health`]): the sensor alarms per
    /// sensor (those on at the end have no end).
    pub sensor_alarms: Option<Vec<Vec<SensorAlarm>>>,
    /// Per output, its longest run of one value and its most hits of the extreme in one
    /// window ([`crate::health::longest_run`], [`crate::health::rail_hits`]): what the
    /// model-free checks are calibrated on.
    pub longest_runs: Vec<usize>,
    /// See `longest_runs`.
    pub rail_hits: Vec<usize>,
    /// With drift tracking: the frequency scale and the structure verdict.
    pub structure: Option<Structure>,
    /// With drift tracking: the first search's rows as its decisions saw them, filtered
    /// again at the scale found (`residuals` holds them as first filtered, with the detectors
    /// as identified, as a stream writes them).
    pub first_search: Option<FirstSearch>,
    /// With an operating point in the detector: whether the record's offsets are the
    /// healthy ones ([`crate::offsets`]).
    pub offsets: Option<Offsets>,
    /// Per sensor bank, per actuator, the sum of the squares of the bank's signature over
    /// its residual samples: with [`Monitored::bank_residuals`], each bank's contrast, which
    /// the calibration keeps ([`crate::calibration::ActuatorCalibration::contrast`]).
    /// Computed for a detector not calibrated yet (what a calibration monitors); empty
    /// otherwise, without banks, and where the record went through a [`Monitor`] (drift
    /// tracking).
    pub bank_signature_energy: Vec<Vec<f64>>,
}

/// What the drift tracking of a record gave (the events file's `structure`).
#[derive(Debug, Clone, PartialEq)]
pub struct Structure {
    /// The median of the scale over the record (after the first search).
    pub frequency_scale: f64,
    /// The scale at each update, with the estimate's 95% interval.
    pub series: Vec<ScalePoint>,
    /// The structure alarms (kinds `drift` and `change`), by start.
    pub alarms: Vec<StructureAlarm>,
    /// When the record's median scale sits at an end of the range tracking may follow
    /// (within a tenth of a grid step): that end. The structure may have moved further, or
    /// the record's excitation differs from the healthy records' so that no scale in range
    /// explains it; the detectors run at the end of the range.
    pub at_range_end: Option<f64>,
    /// With the scale fitted to the model's output error: each output's largest window
    /// power and share of its error over the record ([`Monitor::misfit_peak`]).
    pub misfit: Option<HealthyMisfit>,
    /// What the scale was fitted to ([`Monitor::scale_fit`]); `None` where the record ended
    /// before the first search did.
    pub fit: Option<ScaleFit>,
    /// Where the output error was asked for ([`DriftOptions::fit`]) and the record was
    /// tracked on the residuals: why ([`Monitor::fit_warning`]).
    pub fit_warning: Option<String>,
}

impl Structure {
    /// What a tracking monitor has given so far; `None` without tracking.
    pub fn of(mon: &Monitor) -> Option<Self> {
        let series = mon.scale_series()?.to_vec();
        let mut scales: Vec<f64> = series.iter().map(|p| p.scale).collect();
        scales.sort_by(f64::total_cmp);
        let frequency_scale = match scales.len() {
            0 => mon.scale()?,
            n if n % 2 == 1 => scales[n / 2],
            n => 0.5 * (scales[n / 2 - 1] + scales[n / 2]),
        };
        let at_range_end = mon.scale_range().and_then(|(lo, hi)| {
            let tol = 0.1 * mon.tracking.as_ref().map_or(0.0, |t| t.grid.step());
            [lo, hi]
                .into_iter()
                .find(|end| (frequency_scale - end).abs() <= tol)
        });
        Some(Self {
            frequency_scale,
            series,
            alarms: mon.structure_alarms().unwrap_or_default(),
            at_range_end,
            misfit: mon.misfit_peak().cloned(),
            fit: mon.scale_fit(),
            fit_warning: mon.fit_warning(),
        })
    }
}

/// Refuses a sample time other than the detector's.
pub fn check_sample_time(det: &Detector, dt: f64) -> Result<(), MonitorError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(MonitorError::Record(RecordError::BadDt(dt)));
    }
    let expected = det.record_dt();
    if (dt - expected).abs() > TIME_STEP_TOLERANCE * expected {
        return Err(MonitorError::SampleTime {
            given: dt,
            expected,
        });
    }
    Ok(())
}

/// The residuals of the detector's equations as identified (no drift tracking, no decisions)
/// on a record at its records' rate: one vector per actuator, from the first row with a full
/// history on, the operating point removed and the record decimated as [`monitor`] does.
pub fn residuals(
    det: &Detector,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
) -> Result<Vec<Vec<f64>>, MonitorError> {
    det.validate().map_err(MonitorError::InvalidDetector)?;
    if det.resample.is_some() {
        let mut plain = det.clone();
        plain.calibration = None;
        let time = Time::Uniform {
            t0: 0.0,
            dt: det.record_dt(),
        };
        return monitor_with(&plain, time, outputs, inputs, None).map(|m| m.residuals);
    }
    about_operating_point(det, outputs, inputs, |y, u| filtered(det, y, u))
}

/// Runs `f` on the channels with the detector's operating point removed (as they are
/// without one).
fn about_operating_point<T>(
    det: &Detector,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
    f: impl FnOnce(&[&[f64]], &[&[f64]]) -> T,
) -> T {
    match &det.operating_point {
        Some(op) => {
            let (y, u) = op.remove(outputs, inputs);
            f(&as_slices(&y), &as_slices(&u))
        }
        None => f(outputs, inputs),
    }
}

/// The equations' residuals of whole channels (at the detector's rate, about its operating
/// point), refused when one is not finite.
fn filtered(
    det: &Detector,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
) -> Result<Vec<Vec<f64>>, MonitorError> {
    let e = imatrix::residuals(det, outputs, inputs).map_err(|e| match e {
        imatrix::FilterError::TooShort { found, p } => MonitorError::TooShort {
            found: found as u64,
            p,
        },
        other => MonitorError::InvalidDetector(other.to_string()),
    })?;
    for (i, col) in e.iter().enumerate() {
        if let Some(k) = col.iter().position(|v| !v.is_finite()) {
            return Err(MonitorError::Overflow {
                sample: (k + det.horizon) as u64,
                actuator: det.inputs[i].clone(),
            });
        }
    }
    Ok(e)
}

/// Monitors a whole record: `outputs` and `inputs` one slice per detector channel, in the
/// detector's order. The same checks and numbers as pushing the samples one by one into a
/// [`Monitor`]; the actuators' filters run in parallel. A non-finite output is a dropout of
/// that sensor, as in [`Monitor::with_dropouts`] (the record then goes through one); a
/// non-finite input or time is refused.
pub fn monitor(
    det: &Detector,
    time: Time<'_>,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
) -> Result<Monitored, MonitorError> {
    monitor_with(det, time, outputs, inputs, None)
}

/// [`monitor`], following the structure's drift with `drift` when the detector has a drift
/// model and a calibration ([`crate::drift`]): the record goes through a [`Monitor`] (the
/// same numbers as pushing its samples one by one), since what the detectors are depends on
/// the alarms. `None`, or a detector without a drift model, is [`monitor`] exactly.
pub fn monitor_with(
    det: &Detector,
    time: Time<'_>,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
    drift: Option<DriftOptions>,
) -> Result<Monitored, MonitorError> {
    monitor_with_cached(det, time, outputs, inputs, drift, &GridCache::new())
}

/// [`monitor_with`] on the drift grid `grids` keeps for `det`
/// ([`Monitor::with_drift_cached`]): what monitoring many records with one detector uses,
/// the same numbers for each record as [`monitor_with`] alone.
pub fn monitor_with_cached(
    det: &Detector,
    time: Time<'_>,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
    drift: Option<DriftOptions>,
    grids: &GridCache,
) -> Result<Monitored, MonitorError> {
    det.validate().map_err(MonitorError::InvalidDetector)?;
    let (q, r) = (det.outputs.len(), det.inputs.len());
    for (what, found, expected) in [("outputs", outputs.len(), q), ("inputs", inputs.len(), r)] {
        if found != expected {
            return Err(MonitorError::Channels {
                what,
                found,
                expected,
            });
        }
    }
    let n = outputs[0].len();
    for (c, ch) in outputs.iter().chain(inputs).enumerate() {
        if ch.len() != n {
            return Err(MonitorError::Lengths {
                what: channel_name(q, c),
                found: ch.len(),
                expected: n,
            });
        }
    }
    // A non-finite output is a dropout of that sensor ([`Monitor::with_dropouts`]: the
    // detectors that use it pause), as in the sample-by-sample monitor of a stream; a
    // non-finite input is refused: the first in sample order, as that monitor finds it.
    let dropouts = outputs.iter().any(|ch| ch.iter().any(|v| !v.is_finite()));
    let mut first_bad: Option<(usize, usize)> = None;
    for (c, ch) in outputs.iter().chain(inputs).enumerate().skip(q) {
        if let Some(k) = ch.iter().position(|v| !v.is_finite()) {
            if first_bad.is_none_or(|(k0, _)| k < k0) {
                first_bad = Some((k, c));
            }
        }
    }
    let times: Vec<f64> = match time {
        Time::Stamps(t) => {
            if t.len() != n {
                return Err(MonitorError::Lengths {
                    what: "time".into(),
                    found: t.len(),
                    expected: n,
                });
            }
            for k in 0..n {
                if first_bad.is_some_and(|(k0, _)| k0 <= k) {
                    break;
                }
                if !t[k].is_finite() {
                    return Err(MonitorError::NonFinite {
                        sample: k as u64,
                        what: "time".into(),
                        value: t[k],
                    });
                }
                if k > 0 {
                    check_step(t[k - 1], t[k], det.record_dt()).map_err(|source| {
                        MonitorError::Time {
                            sample: k as u64,
                            source,
                        }
                    })?;
                }
            }
            t.get(det.horizon..).unwrap_or(&[]).to_vec()
        }
        Time::Uniform { t0, dt } => {
            check_sample_time(det, dt)?;
            if !t0.is_finite() {
                return Err(MonitorError::NonFinite {
                    sample: 0,
                    what: "time".into(),
                    value: t0,
                });
            }
            (det.horizon..n).map(|k| t0 + k as f64 * dt).collect()
        }
    };
    if let Some((k, c)) = first_bad {
        let v = if c < q {
            outputs[c][k]
        } else {
            inputs[c - q][k]
        };
        return Err(MonitorError::NonFinite {
            sample: k as u64,
            what: channel_name(q, c),
            value: v,
        });
    }
    let drift = drift.filter(|_| det.drift.is_some() && det.calibration.is_some());
    if drift.is_some() || det.resample.is_some() || dropouts {
        // The monitor removes the operating point (and decimates, and pauses detectors)
        // itself.
        return monitor_tracked(det, time, outputs, inputs, drift, dropouts, grids);
    }
    about_operating_point(det, outputs, inputs, |y, u| {
        monitor_arrays(det, times, (outputs, inputs), y, u)
    })
}

/// [`monitor_with`]'s record (checked) at the detector's rate, with its operating point
/// removed (`raw`: as given, for the offset check), the detectors as identified.
fn monitor_arrays(
    det: &Detector,
    times: Vec<f64>,
    (raw_outputs, raw_inputs): (&[&[f64]], &[&[f64]]),
    outputs: &[&[f64]],
    inputs: &[&[f64]],
) -> Result<Monitored, MonitorError> {
    let r = det.inputs.len();
    let residuals = filtered(det, outputs, inputs)?;
    // Per actuator the sums run over the samples in order, as the monitor's do.
    let mut sums = Sums::new(r);
    sums.rows = times.len();
    for (i, e) in residuals.iter().enumerate() {
        for v in e {
            sums.sum_sq[i] += v * v;
            sums.max_abs[i] = sums.max_abs[i].max(v.abs());
        }
    }
    let offsets = OffsetCheck::over(det, raw_outputs, raw_inputs, &residuals);
    let signatures = imatrix::signatures(det, inputs)
        .map_err(|e| MonitorError::InvalidDetector(e.to_string()))?;
    let (bank_residuals, bank_signature_energy) = bank_residuals(det, outputs, inputs)?;
    let (levels, alarms, sensor_alarms) = match &det.calibration {
        Some(cal) => {
            let (alarms, sensors) = decide(
                cal,
                det,
                &times,
                &residuals,
                &signatures,
                outputs,
                &bank_residuals,
            );
            (
                Some(crate::alarm::levels(cal, &residuals)),
                Some(alarms),
                sensors,
            )
        }
        None => (None, None, None),
    };
    Ok(Monitored {
        time: times,
        residuals,
        signatures,
        levels,
        alarms,
        summary: sums.summary(),
        bank_residuals,
        sensor_alarms,
        longest_runs: longest_runs(outputs),
        rail_hits: rail_hits(outputs),
        structure: None,
        first_search: None,
        offsets,
        bank_signature_energy,
    })
}

/// Borrowed slices of owned channels.
fn as_slices(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(Vec::as_slice).collect()
}

/// Per output, its longest run of one value ([`crate::health::longest_run`]).
fn longest_runs(outputs: &[&[f64]]) -> Vec<usize> {
    outputs
        .iter()
        .map(|y| crate::health::longest_run(y))
        .collect()
}

/// Per output, its most rail hits in one window ([`crate::health::rail_hits`]).
fn rail_hits(outputs: &[&[f64]]) -> Vec<usize> {
    outputs
        .iter()
        .map(|y| crate::health::rail_hits(y))
        .collect()
}

/// The record (checked by [`monitor_with`]) through a [`Monitor`], in blocks: what monitoring
/// that follows the drift, or decimates the record, needs.
fn monitor_tracked(
    det: &Detector,
    time: Time<'_>,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
    drift: Option<DriftOptions>,
    dropouts: bool,
    grids: &GridCache,
) -> Result<Monitored, MonitorError> {
    let (q, r) = (det.outputs.len(), det.inputs.len());
    let n = outputs[0].len();
    if n <= det.horizon && det.resample.is_none() {
        return Err(MonitorError::TooShort {
            found: n as u64,
            p: det.horizon,
        });
    }
    let stamp = |k: usize| match time {
        Time::Stamps(t) => t[k],
        Time::Uniform { t0, dt } => t0 + k as f64 * dt,
    };
    let mut mon = Monitor::new(det)?
        .with_bank_residuals(det)?
        .with_first_search();
    if dropouts {
        mon = mon.with_dropouts();
    }
    if let Some(opts) = drift {
        mon = mon.with_drift_cached(det, opts, grids)?;
    }
    let rows_due = n.saturating_sub(det.horizon) / det.resample.map_or(1, |rs| rs.factor);
    let nb = det.sensor_banks.len();
    let mut out = Monitored {
        time: Vec::with_capacity(rows_due),
        residuals: vec![Vec::with_capacity(rows_due); r],
        levels: None,
        alarms: None,
        signatures: vec![Vec::with_capacity(rows_due); r],
        summary: Summary::default(),
        bank_residuals: vec![vec![Vec::new(); r]; if mon.banks.is_some() { nb } else { 0 }],
        sensor_alarms: None,
        longest_runs: longest_runs(outputs),
        rail_hits: rail_hits(outputs),
        structure: None,
        first_search: None,
        offsets: None,
        bank_signature_energy: Vec::new(),
    };
    let width = 1 + q + r;
    let block = imatrix::filter::BLOCK;
    let mut rows = Vec::with_capacity(block * width);
    let mut y = vec![0.0; q];
    let mut u = vec![0.0; r];
    let mut k = 0;
    while k < n {
        let end = (k + block).min(n);
        rows.clear();
        for j in k..end {
            rows.push(stamp(j));
            rows.extend(outputs.iter().map(|c| c[j]));
            rows.extend(inputs.iter().map(|c| c[j]));
        }
        let taken = mon.prefilter(&rows).max(1);
        for j in k..k + taken {
            for (v, c) in y.iter_mut().zip(outputs) {
                *v = c[j];
            }
            for (v, c) in u.iter_mut().zip(inputs) {
                *v = c[j];
            }
            let t = stamp(j);
            if let Some(step) = mon.push(t, &y, &u)? {
                out.time.push(step.t);
                for (col, v) in out.residuals.iter_mut().zip(step.residuals) {
                    col.push(*v);
                }
                for (col, v) in out.signatures.iter_mut().zip(mon.signatures()) {
                    col.push(*v);
                }
                if let Some(rows) = mon.take_replayed() {
                    out.first_search = Some(rows);
                }
                if let Some((e, ready)) = mon.bank_residuals() {
                    for (b, bank) in out.bank_residuals.iter_mut().enumerate() {
                        if ready[b] {
                            for (col, v) in bank.iter_mut().zip(&e[b]) {
                                col.push(*v);
                            }
                        }
                    }
                }
            }
        }
        k += taken;
    }
    let outcome = mon.finish()?;
    out.summary = outcome.summary;
    out.alarms = outcome.alarms;
    out.sensor_alarms = mon.sensor_alarms();
    let deciding = if drift.is_some() {
        det.tracking().calibration
    } else {
        det.calibration.clone()
    };
    out.levels = deciding
        .as_ref()
        .map(|cal| crate::alarm::levels(cal, &out.residuals));
    out.structure = Structure::of(&mon);
    out.offsets = mon.offsets();
    Ok(out)
}

/// Every sensor bank's residuals and (for a detector not calibrated yet) signature energies
/// on the record (in parallel): for bank `s`, the detectors of the model without output `s`
/// on the other outputs.
#[allow(clippy::type_complexity)]
fn bank_residuals(
    det: &Detector,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
) -> Result<(Vec<Vec<Vec<f64>>>, Vec<Vec<f64>>), MonitorError> {
    use rayon::prelude::*;
    let r = det.inputs.len();
    // What calibration needs, and only it.
    let energies = det.calibration.is_none();
    let per_bank: Vec<(Vec<Vec<f64>>, Vec<f64>)> = det
        .sensor_banks
        .par_iter()
        .enumerate()
        .map(|(s, bank)| {
            let y: Vec<&[f64]> = outputs
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != s)
                .map(|(_, c)| *c)
                .collect();
            let failed = |e: imatrix::FilterError| {
                MonitorError::InvalidDetector(format!("sensor bank {:?}: {e}", bank.sensor))
            };
            match imatrix::residuals(&bank.detector, &y, inputs) {
                // A record shorter than a bank's history: that bank has no residual.
                Err(imatrix::FilterError::TooShort { .. }) => {
                    Ok((vec![Vec::new(); r], vec![0.0; r]))
                }
                Err(e) => Err(failed(e)),
                Ok(e) if !energies => Ok((e, Vec::new())),
                Ok(e) => {
                    let energy = imatrix::signatures(&bank.detector, inputs)
                        .map_err(failed)?
                        .iter()
                        .map(|s| s.iter().map(|v| v * v).sum())
                        .collect();
                    Ok((e, energy))
                }
            }
        })
        .collect::<Result<_, _>>()?;
    let (residuals, energy): (Vec<_>, Vec<Vec<f64>>) = per_bank.into_iter().unzip();
    Ok((residuals, if energies { energy } else { Vec::new() }))
}

fn decide(
    cal: &Calibration,
    det: &Detector,
    time: &[f64],
    residuals: &[Vec<f64>],
    signatures: &[Vec<f64>],
    outputs: &[&[f64]],
    banks: &[Vec<Vec<f64>>],
) -> (Vec<Vec<Alarm>>, Option<Vec<Vec<SensorAlarm>>>) {
    let r = residuals.len();
    let mut pipeline = Pipeline::new(det, cal);
    let (mut e, mut s) = (vec![0.0; r], vec![0.0; r]);
    let mut y = vec![0.0; outputs.len()];
    // The banks' residuals go to the isolation only when it runs (every bank calibrated).
    let nb = if pipeline.has_banks() { banks.len() } else { 0 };
    let mut bank_e: Vec<Vec<f64>> = vec![vec![0.0; r]; nb];
    let mut ready = vec![false; nb];
    for (k, &t) in time.iter().enumerate() {
        for i in 0..r {
            e[i] = residuals[i][k];
            s[i] = signatures[i][k];
        }
        // Absolute sample index.
        let sample = k + det.horizon;
        for (j, v) in y.iter_mut().enumerate() {
            *v = outputs[j][sample];
        }
        pipeline.check_sensors(t, &y);
        for (b, bank) in banks.iter().enumerate().take(nb) {
            let p = det.sensor_banks[b].detector.horizon;
            ready[b] = sample >= p && bank.first().is_some_and(|c| sample - p < c.len());
            if ready[b] {
                for i in 0..r {
                    bank_e[b][i] = bank[i][sample - p];
                }
            }
        }
        pipeline.push(t, &y, &e, &s, &bank_e, &ready);
    }
    (pipeline.alarms(), pipeline.sensor_alarms())
}

/// With a delivered-fraction calibration, the windowed estimate of each actuator at every
/// residual sample of `out` (per actuator; `None` until a window is full): what
/// [`Monitor::delivered`] gives sample by sample. Computed on request only (it holds five
/// numbers per sample and actuator).
pub fn delivered_series(det: &Detector, out: &Monitored) -> Option<Vec<Vec<Option<Estimate>>>> {
    let cal = det.calibration.as_ref()?;
    let d = cal.delivered.as_ref()?;
    let r = out.residuals.len();
    let mut test = crate::delivered::FractionTest::new(d, cal.release, 0);
    let mut changes = vec![None; r];
    let mut series = vec![Vec::with_capacity(out.time.len()); r];
    let (mut e, mut s) = (vec![0.0; r], vec![0.0; r]);
    for k in 0..out.time.len() {
        for i in 0..r {
            e[i] = out.residuals[i][k];
            s[i] = out.signatures[i][k];
        }
        test.push(&e, &s, &mut changes);
        for (i, col) in series.iter_mut().enumerate() {
            col.push(test.current(i));
        }
    }
    Some(series)
}

/// Monitors a record read from a file: its channels found by the detector's names, its time
/// column (checked against the detector's sample time) or, without one, uniform sampling at
/// `dt` from `t = 0`. `dt`, when given, must be the detector's sample time.
pub fn monitor_record(
    det: &Detector,
    rec: &Record,
    dt: Option<f64>,
) -> Result<Monitored, MonitorError> {
    monitor_record_with(det, rec, dt, None)
}

/// [`monitor_record`] with drift tracking ([`monitor_with`]).
pub fn monitor_record_with(
    det: &Detector,
    rec: &Record,
    dt: Option<f64>,
    drift: Option<DriftOptions>,
) -> Result<Monitored, MonitorError> {
    monitor_record_with_cached(det, rec, dt, drift, &GridCache::new())
}

/// [`monitor_record_with`] on the drift grid `grids` keeps for `det` ([`monitor_with_cached`]).
pub fn monitor_record_with_cached(
    det: &Detector,
    rec: &Record,
    dt: Option<f64>,
    drift: Option<DriftOptions>,
    grids: &GridCache,
) -> Result<Monitored, MonitorError> {
    let ctx = |e: MonitorError| match e {
        MonitorError::Record(_) => e,
        other => MonitorError::InRecord {
            path: rec.source.clone(),
            error: Box::new(other),
        },
    };
    if let Some(dt) = dt {
        check_sample_time(det, dt).map_err(ctx)?;
    }
    let y = rec.channels(&det.outputs)?;
    let u = rec.channels(&det.inputs)?;
    let time = match (&rec.time, dt) {
        (Some(t), given) => {
            // Line numbers in the record's own errors.
            rec.check_steps(det.record_dt())?;
            if let (Some(g), true) = (given, t.len() >= 2) {
                rec.timing(Some(g))?;
            }
            Time::Stamps(t)
        }
        (None, Some(dt)) => Time::Uniform { t0: 0.0, dt },
        (None, None) => {
            return Err(RecordError::NoTime {
                path: rec.source.clone(),
            }
            .into())
        }
    };
    monitor_with_cached(det, time, &y, &u, drift, grids).map_err(ctx)
}

/// The alarms of one actuator as the events file lists them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActuatorEvents {
    /// Input name.
    pub name: String,
    /// The threshold on the windowed RMS (residual units).
    pub threshold: f64,
    /// Its alarms, in time order (`end` null for one still on at the end).
    pub alarms: Vec<Alarm>,
}

/// The alarms of one sensor as the events file lists them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorEvents {
    /// Output name.
    pub name: String,
    /// Its alarms, in time order (`end` null for one still on at the end).
    pub alarms: Vec<SensorAlarm>,
}

/// The events file: `{"actuators": [{"name", "threshold", "alarms": [{"start", "end",
/// "peak"}]}]}`, keys in this order; with sensor banks also `"sensors": [{"name", "alarms":
/// [{"start", "end", "peak", "kind"}]}]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Events {
    /// One entry per actuator, in the detector's order.
    pub actuators: Vec<ActuatorEvents>,
    /// One entry per sensor when the detector has sensor banks.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sensors: Vec<SensorEvents>,
    /// With drift tracking: the record's frequency scale and the structure alarms.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub structure: Option<StructureEvents>,
    /// With an operating point in the detector: the check of the record's offsets.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offsets: Option<OffsetEvents>,
}

/// The offset check as the events file lists it ([`crate::offsets`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OffsetEvents {
    /// The stretch at the record's start the means were taken over, s.
    pub over_s: f64,
    /// Whether no residual moves by more than [`crate::offsets::MAX_RESIDUAL_SHIFT`] of its
    /// healthy RMS.
    pub plausible: bool,
    /// Per channel (outputs, then inputs), its mean there minus the operating point's.
    pub channels: Vec<NamedValue>,
    /// Per actuator, the residual's shift over its healthy RMS.
    pub residual_shift: Vec<NamedValue>,
}

impl OffsetEvents {
    /// The check's result with the detector's channel names.
    pub fn new(det: &Detector, o: &Offsets) -> Self {
        let named = |names: &[String], values: &[f64]| -> Vec<NamedValue> {
            names
                .iter()
                .zip(values)
                .map(|(name, &value)| NamedValue {
                    name: name.clone(),
                    value,
                })
                .collect()
        };
        Self {
            over_s: o.over_s,
            plausible: o.plausible,
            channels: named(&det.outputs, &o.outputs)
                .into_iter()
                .chain(named(&det.inputs, &o.inputs))
                .collect(),
            residual_shift: named(&det.inputs, &o.residual_shift),
        }
    }
}

/// A channel's or actuator's value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NamedValue {
    /// Channel or actuator name.
    pub name: String,
    /// Its value.
    pub value: f64,
}

/// The events file's `structure`: `{"frequency_scale", "alarms": [{"start", "end", "kind",
/// "frequency_scale"}], "decided_from"}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StructureEvents {
    /// The median of the tracked scale over the record.
    pub frequency_scale: f64,
    /// The structure alarms (kinds `drift` and `change`), by start: never actuator alarms.
    pub alarms: Vec<StructureAlarm>,
    /// The end of the first search of the scale, s: the alarms of the rows before it are
    /// decided then, at the scale it found (a stream reports them at that time; the
    /// residuals written for those rows are the detectors' as identified). Absent where the
    /// record ended before it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decided_from: Option<f64>,
    /// What the scale was fitted to: `"output"` (the model's output error) or
    /// `"residuals"`; absent where the record ended before the first search did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<ScaleFit>,
}

impl Events {
    /// The events of `alarms[actuator]` under the calibration's thresholds.
    pub fn new(cal: &Calibration, alarms: &[Vec<Alarm>]) -> Self {
        Self {
            actuators: cal
                .actuators
                .iter()
                .zip(alarms)
                .map(|(a, list)| ActuatorEvents {
                    name: a.name.clone(),
                    threshold: a.threshold,
                    alarms: list.clone(),
                })
                .collect(),
            sensors: Vec::new(),
            structure: None,
            offsets: None,
        }
    }

    /// With the offset check's result, if any.
    pub fn with_offsets(mut self, det: &Detector, offsets: Option<&Offsets>) -> Self {
        self.offsets = offsets.map(|o| OffsetEvents::new(det, o));
        self
    }

    /// With the drift tracking's result, if any.
    pub fn with_structure(mut self, structure: Option<&Structure>) -> Self {
        self.structure = structure.map(|s| StructureEvents {
            frequency_scale: s.frequency_scale,
            alarms: s.alarms.clone(),
            decided_from: s.series.first().map(|p| p.t),
            fit: s.fit,
        });
        self
    }

    /// With the sensor alarms of a detector with banks, per output.
    pub fn with_sensors(mut self, det: &Detector, sensors: Option<&[Vec<SensorAlarm>]>) -> Self {
        if let Some(sensors) = sensors {
            self.sensors = det
                .outputs
                .iter()
                .zip(sensors)
                .map(|(name, alarms)| SensorEvents {
                    name: name.clone(),
                    alarms: alarms.clone(),
                })
                .collect();
        }
        self
    }

    /// The JSON text of the events file.
    pub fn to_json(&self) -> String {
        // Plain data: serialisation cannot fail (a non-finite peak would be written as null).
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }
}
