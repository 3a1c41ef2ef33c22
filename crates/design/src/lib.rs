//! From healthy records to a calibrated detector: the identification settings that matter
//! (observer order `l`, model order `n`, Hankel size, horizon `p`) searched, every candidate
//! scored on held-out healthy data by what detection needs, the best one calibrated.
//!
//! # The score
//! On a healthy record the residual `e_i` of actuator `i` is the healthy residual alone and
//! its signature `s_i` (the command through the detector's own input polynomial) is known,
//! so `RMS(s_i) / RMS(e_i)` is the contrast a total failure would show, measured without
//! faulty data ([`monitoring::healthy::contrast`], method.md section 8). A candidate's score is
//! its worst actuator's contrast on data the model was not identified from. Identification's
//! own measures (one-step prediction error, Hankel singular values) do not rank detectors:
//! a longer observer fits the identification record better and can give a detector that
//! passes more noise.
//!
//! # The search
//! 1. The data are split ([`Split`]): with two or more records, the last is held out; with
//!    one, its last [`DesignParams::holdout`] fraction.
//! 2. Observer orders: a ladder halving down from [`okid::default_observer_order`] of the
//!    identification data (at most [`DesignParams::observer_orders`] rungs, none below 8).
//!    One OKID fit per rung.
//! 3. For each, one SVD of an `l x l`-block Hankel matrix ([`era::Factored`]) and the
//!    realizations of a ladder of model orders (about 25% apart) from it, each synthesized at
//!    its smallest horizon and scored.
//! 4. Refinement around the best: the orders between its ladder neighbours, then longer
//!    horizons (1.5 and 2 times the smallest).
//! 5. The winner is the smallest model (order, then observer order, then horizon) whose
//!    score is within [`DesignParams::tolerance`] of the best: simpler, no worse. The scores
//!    compared are the contrasts over the detectors' drift gain ([`robust_score`]): each
//!    candidate the choice ranks is synthesized again on its model at the scales of
//!    [`DRIFT_CHECK`], and a contrast counts divided by how much more strongly those
//!    detectors reach sensor noise, beyond [`DRIFT_GAIN_OK`]. Where that winner misses the
//!    bound on the time to detect, the winner by contrast alone is tried next.
//!
//! Before the search, each output's coherence with the inputs is measured; when some carry
//! mostly excitation the inputs do not measure, the search also runs without them and the
//! set kept is said ([`outputs`]).
//!
//! Candidates are scored in parallel (rayon).
#![deny(missing_docs)]

pub mod outputs;

use imatrix::{Equations, SynthesisParams, Variant};
use lti::drift::{ModalForm, NegativePoles, OutputKind};
use lti::offsets::OperatingPoint;
use lti::IoRecord;
use lti::StateSpace;
use monitoring::alarm::CalibrationParams;
use monitoring::drift::GridCache;
use monitoring::{DesignSettings, Detector};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;
use thiserror::Error;
use usecases::detector::{Banks, DetectorOptions, Healthy, OperatingPointFrom};

/// Settings of [`design`].
#[derive(Debug, Clone, PartialEq)]
pub struct DesignParams {
    /// Rungs of the observer-order ladder. Default 5 (e.g. 62 .. 1000).
    pub observer_orders: usize,
    /// Observer orders to try instead of the ladder.
    pub observer_order_list: Option<Vec<usize>>,
    /// Model orders to try instead of the ladder (each also refined around).
    pub order_list: Option<Vec<usize>>,
    /// The largest model order tried. Default 400.
    pub max_order: usize,
    /// Horizons tried on the best candidate, as multiples of its smallest feasible horizon.
    /// Default `[1.5, 2.0]`.
    pub horizon_factors: Vec<f64>,
    /// Singular-value cut-offs of the Eq. 9 solve tried on the best candidate, besides the
    /// default `1e-10`. Default `[1e-8, 1e-6, 1e-4]`.
    pub rel_tols: Vec<f64>,
    /// Detection-equation variant; `None`: as [`imatrix::synthesize`] picks it.
    pub variant: Option<Variant>,
    /// The taper of every candidate's Eq. 9 cut-off ([`imatrix::SynthesisParams::taper`]),
    /// kept in the detector: its drift tracking synthesizes with it. Default 1, the hard cut.
    pub taper: f64,
    /// Fraction of a single record held out for scoring and calibration. Default 0.4.
    pub holdout: f64,
    /// The smallest model within this fraction of the best score wins. Default 0.05.
    pub tolerance: f64,
    /// Below this best score [`design`] refuses. Default 0: the refusal is on the time to
    /// detect a total failure ([`DesignParams::max_detection_time`]), which the contrast
    /// alone does not tell (long windows average a low contrast out).
    pub min_contrast: f64,
    /// Alarm calibration (window, false-alarm rate).
    pub calibration: CalibrationParams,
    /// What OKID assumes before each record.
    pub initial_state: okid::InitialState,
    /// Build the winner's sensor banks when there is a sensor more than there are actuators
    /// (a failed sensor then blames no actuator). Default `true`.
    pub sensor_banks: bool,
    /// Work on the records as they are; by default each record is identified and scored
    /// with its own channel means removed, and the detector removes the means of all of them
    /// ([`lti::offsets`]).
    pub keep_offsets: bool,
    /// Repair the spikes found before the search ([`lti::spikes`]); by default they are
    /// reported only (the model's [`sysid::Identified::spikes`]).
    pub repair_spikes: bool,
    /// The rate the detector works at. Default [`Band::Records`].
    pub band: Band,
    /// Refuse when a total failure of some actuator would take longer than this to detect
    /// (seconds, at the calibrated false-alarm rate; [`monitoring::sensitivity`]); `None`:
    /// 20 periods of the identified structure's first mode, at least 1 s
    /// ([`monitoring::sensitivity::default_max_detection_time`]).
    pub max_detection_time: Option<f64>,
    /// Whether to try the outputs without the weak ones ([`outputs`]). Default
    /// [`outputs::WeakOutputs::Try`].
    pub weak_outputs: outputs::WeakOutputs,
    /// Set by the caller to stop the search at its next candidate ([`DesignError::Cancelled`]);
    /// not a setting (Python sets it on Ctrl-C).
    pub cancel: lti::cancel::Cancel,
}

/// The rate [`design`] identifies and detects at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Band {
    /// The low band of identification ([`sysid::low_band_factor`]): the records decimated by
    /// the largest power of two that keeps 99.9% of every output's energy (none when even 2
    /// does not); at a rate far above the modes, models spend their states on the little
    /// energy high in the band and detectors on noise there. Not the default: identified
    /// from records low-passed, a displacement model's direct term stands out of its
    /// standard errors (the top fifth of the band is empty), so the variant changes.
    Auto,
    /// The records' rate.
    #[default]
    Records,
    /// The records decimated by this factor (`>= 2`).
    Factor(usize),
}

impl Default for DesignParams {
    fn default() -> Self {
        Self {
            observer_orders: 5,
            observer_order_list: None,
            order_list: None,
            max_order: 400,
            horizon_factors: vec![1.5, 2.0],
            rel_tols: vec![1e-8, 1e-6, 1e-4],
            variant: None,
            taper: 1.0,
            holdout: 0.4,
            tolerance: 0.05,
            min_contrast: 0.0,
            calibration: CalibrationParams::default(),
            initial_state: okid::InitialState::Unknown,
            sensor_banks: true,
            keep_offsets: false,
            repair_spikes: false,
            band: Band::Records,
            max_detection_time: None,
            weak_outputs: outputs::WeakOutputs::Try,
            cancel: lti::cancel::Cancel::new(),
        }
    }
}

/// One scored candidate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Observer order `l`.
    pub observer_order: usize,
    /// Model order `n`.
    pub order: usize,
    /// Hankel block rows.
    pub alpha: usize,
    /// Hankel block columns.
    pub beta: usize,
    /// Horizon `p`.
    pub horizon: usize,
    /// Relative singular-value cut-off of the Eq. 9 solve.
    pub rel_tol: f64,
    /// Per actuator, the held-out healthy contrast `RMS(s_i) / RMS(e_i)`.
    pub contrast: Vec<f64>,
    /// The worst actuator's contrast (0 when the candidate failed).
    pub score: f64,
    /// Modes (complex pairs and real poles) of the model with `|lambda| >= 1`.
    pub unstable: usize,
    /// Why the candidate could not be scored, if it could not.
    pub failed: Option<String>,
    /// Wall-clock seconds its scoring took (realization, synthesis, residuals on the
    /// held-out records): a measurement of this run, in no file.
    pub seconds: f64,
    /// How much more strongly its detectors reach sensor noise at the scales of
    /// [`DRIFT_CHECK`] around the scored one: the largest ratio, over those scales and the
    /// actuators, of the norm of a detector's output coefficients to the scored detector's
    /// (`monitoring::drift::output_norms`). Measured only for the candidates the choice
    /// ranks; `None` otherwise and where a synthesis failed.
    pub drift_gain: Option<f64>,
    /// The scored detectors' variant and output norms (`monitoring::drift::output_norms`):
    /// what the drift gain divides by, kept from the scoring rather than synthesized again
    /// (the same synthesis: one of the nine a drift gain took). In no file.
    #[serde(skip)]
    scored: Option<(Variant, Vec<f64>)>,
}

/// The frequency scales (relative to the one the candidates are scored at) at which the
/// ranked candidates' detectors are synthesized again for their sensor-noise reach: a
/// structure up to 2% softer or stiffer, as temperature and amplitude leave it, every 0.5%
/// (a square interaction system's noise gain rises steeply near the scale where it turns
/// singular: 3, 6, 22, 85 and 323 times at 0.991, 0.989, 0.987, 0.985 and 0.983 on one
/// two-sensor truss detector, 69 at 0.98).
pub const DRIFT_CHECK: [f64; 8] = [0.98, 0.985, 0.99, 0.995, 1.005, 1.01, 1.015, 1.02];

/// Candidates whose drift gain is measured at a time, in parallel: the order they are
/// measured in, and so the choice, does not depend on the number of threads.
const DRIFT_BATCH: usize = 2;

/// A candidate's drift gain up to this costs it nothing; beyond, its score is divided by the
/// gain over this ([`robust_score`]). The monitor raises each threshold by the gain
/// (`monitoring::drift::noise_factors`), so a fault must be that much larger to show:
/// well-posed detectors stay within it (the guide's two-sensor truss detector 1.8 over
/// 0.98-1.02, the same model's at 1.2 times its smallest horizon 1.2), while a two-sensor
/// detector at its smallest horizon, whose interaction system is square and solved
/// exactly, reached 18-94 times its noise gain 1.5-2% softer: with the truss 1.5% softer its
/// residuals were 85 times their healthy RMS at the true scale, the tracking took the scale
/// where they were least (0.991) and eleven false shaker alarms followed.
pub const DRIFT_GAIN_OK: f64 = 2.0;

/// `score` of a candidate whose detectors have drift gain `gain`: divided by `gain /`
/// [`DRIFT_GAIN_OK`] where that exceeds 1; the score itself without a gain.
pub fn robust_score(score: f64, gain: Option<f64>) -> f64 {
    match gain {
        Some(g) if g.is_finite() && g > DRIFT_GAIN_OK => score * DRIFT_GAIN_OK / g,
        Some(g) if !g.is_finite() => 0.0,
        _ => score,
    }
}

/// How the healthy data were split.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Split {
    /// Records `identify` (0-based) identify the model; `held_out` score and calibrate.
    Records {
        /// Records for identification.
        identify: Vec<usize>,
        /// Records held out.
        held_out: Vec<usize>,
    },
    /// The one record's samples `0..at` identify, `at..` are held out.
    Segment {
        /// First held-out sample.
        at: usize,
        /// Samples in the record.
        len: usize,
    },
}

impl Split {
    /// The identification data, in words (1-based records).
    pub fn identified_on(&self) -> String {
        match self {
            Split::Records { identify, .. } => records_text(identify),
            Split::Segment { at, .. } => format!("record 1, samples 0..{at}"),
        }
    }

    /// The held-out data, in words.
    pub fn scored_on(&self) -> String {
        match self {
            Split::Records { held_out, .. } => records_text(held_out),
            Split::Segment { at, len } => format!("record 1, samples {at}..{len}"),
        }
    }
}

fn records_text(idx: &[usize]) -> String {
    let list: Vec<String> = idx.iter().map(|i| (i + 1).to_string()).collect();
    format!(
        "record{} {}",
        if idx.len() > 1 { "s" } else { "" },
        list.join(", ")
    )
}

/// The result of [`design`].
#[derive(Debug, Clone)]
pub struct Design {
    /// The model of the winning settings, with its modes and fit.
    pub identified: sysid::Identified,
    /// Its detector, calibrated on the held-out data, with [`Detector::design`] set.
    pub detector: Detector,
    /// Every candidate scored, in the order scored.
    pub candidates: Vec<Candidate>,
    /// Index of the winner in `candidates`.
    pub chosen: usize,
    /// Index of the best score in `candidates`.
    pub best: usize,
    /// How the data were split.
    pub split: Split,
    /// Why the delivered-fraction test is missing from the calibration, if it is.
    pub no_delivered: Option<String>,
    /// Whether the detector has sensor banks, and why not.
    pub banks: Banks,
    /// What the detector checks found, with the held-out contrast measured (never a refusal:
    /// the search ranked that contrast).
    pub warnings: Vec<imatrix::check::Problem>,
    /// What the detector can see, per actuator (`None` without the calibration's numbers).
    pub sensitivity: Option<Vec<monitoring::sensitivity::ActuatorSensitivity>>,
    /// The bound on the time to detect a total failure it was held to, s.
    pub max_detection_time: f64,
    /// The outputs the detector uses, and why ([`outputs`]).
    pub outputs: outputs::OutputChoice,
    /// Where the time went ([`lti::timing`]): `spikes`, `coherence`, `decimate`, OKID's
    /// `okid gram`, `okid solve` and `okid markov` and the `era factor` of every observer
    /// order, `score` (the candidates, counted; on several threads, so less than the sum of
    /// their [`Candidate::seconds`]), the `winner: ...` identification and the `detector`
    /// (equations, banks, calibration, sensitivity); summed over the output sets tried. A
    /// measurement of this run, in no file.
    pub timings: lti::timing::Timings,
}

/// The words of [`DesignError::Undetectable`].
fn undetectable(
    actuator: &str,
    total: Option<f64>,
    bound: f64,
    sens: &[monitoring::sensitivity::ActuatorSensitivity],
) -> String {
    let seen = sens.iter().find(|s| s.name == actuator).and_then(|s| {
        s.smallest_loss
            .iter()
            .rev()
            .find_map(|(_, l)| *l)
            .map(|l| (l, s.longest_window_s))
    });
    let what = match (total, seen) {
        (Some(t), _) => format!("would take {t:.2} s to detect"),
        (None, Some((l, w))) => format!(
            "would not be detected at all: within its longest window ({w:.2} s) it catches only losses of {:.0}% or more",
            100.0 * l
        ),
        (None, None) => "would not be detected at all".into(),
    };
    format!(
        "a total failure of {actuator} {what}, at the calibrated false-alarm rate; the bound is {bound:.2} s"
    )
}

/// What to do about [`DesignError::Undetectable`], for messages.
pub const UNDETECTABLE_ADVICE: &str = "more healthy data, inputs that excite the structure over the band it responds in, or sensors nearer the actuators let the detector see sooner; a longer bound accepts a slower detector";

/// What to do about [`DesignError::LowContrast`], for messages.
pub const LOW_CONTRAST_ADVICE: &str = "more healthy data, inputs that excite the structure over the band it responds in, or sensors nearer the actuators raise the contrast; a lower minimum contrast lowers the bar (the detector will miss what it cannot see)";

/// Why no detector could be designed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DesignError {
    /// Records of inconsistent shape, or too short to split.
    #[error("{0}")]
    Data(String),
    /// A parameter is out of range.
    #[error("invalid design parameter: {0}")]
    BadParameter(String),
    /// No candidate could be scored.
    #[error("no candidate setting gave a detector: {0}")]
    NoCandidate(String),
    /// The best candidate's contrast is too low for detection.
    #[error("the best setting found (observer order {observer_order}, order {order}, horizon {horizon}) gives a worst-actuator contrast of {score:.3} on the held-out healthy data, below {min}: a total failure of that actuator would barely show above its healthy residual")]
    LowContrast {
        /// Best score.
        score: f64,
        /// Required.
        min: f64,
        /// Its observer order.
        observer_order: usize,
        /// Its order.
        order: usize,
        /// Its horizon.
        horizon: usize,
    },
    /// The calibrated winner would not detect a total failure of some actuator in time.
    #[error("{}", undetectable(actuator, *total_failure_s, *max_detection_time, sensitivity))]
    Undetectable {
        /// The actuator.
        actuator: String,
        /// Seconds it would take (`None`: no test window catches it).
        total_failure_s: Option<f64>,
        /// The bound, s.
        max_detection_time: f64,
        /// Its worst-actuator contrast.
        score: f64,
        /// What the detector can see, per actuator.
        sensitivity: Vec<monitoring::sensitivity::ActuatorSensitivity>,
        /// What the search tried before it refused.
        tried: Box<Tried>,
    },
    /// Identification failed for the winning setting.
    #[error(transparent)]
    Identify(#[from] sysid::SysidError),
    /// The winning setting's detector cannot be built (synthesis, banks, calibration on the
    /// held-out data).
    #[error("the detector of the winning setting, calibrated on the held-out data: {0}")]
    Build(#[from] usecases::detector::BuildError),
    /// The caller asked the search to stop ([`DesignParams::cancel`]).
    #[error("the design search was cancelled")]
    Cancelled,
}

/// What a refused design search tried ([`DesignError::Undetectable`]): for the front ends to
/// show what the refusal rests on, and how long it took.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tried {
    /// Every candidate scored, as [`Design::candidates`].
    pub candidates: Vec<Candidate>,
    /// The candidates calibrated, in the order tried (the chosen one first): each would miss
    /// the bound on the time to detect.
    pub calibrated: Vec<usize>,
    /// Wall-clock time by stage, as [`Design::timings`].
    pub timings: lti::timing::Timings,
}

/// Channels of one record, borrowed.
struct Slices<'a> {
    inputs: Vec<&'a [f64]>,
    outputs: Vec<&'a [f64]>,
}

impl<'a> Slices<'a> {
    fn range(rec: &IoRecord<'a>, from: usize, to: usize) -> Self {
        Slices {
            inputs: rec.inputs.iter().map(|c| &c[from..to]).collect(),
            outputs: rec.outputs.iter().map(|c| &c[from..to]).collect(),
        }
    }

    fn io(&self) -> IoRecord<'_> {
        IoRecord {
            inputs: &self.inputs,
            outputs: &self.outputs,
        }
    }
}

/// The Eq. 9 cut-off of the search's first passes: [`imatrix::SynthesisParams`]'s default.
const DEFAULT_REL_TOL: f64 = 1e-10;

/// The fewest samples each side of a single-record split may have.
const MIN_SPLIT_SAMPLES: usize = 200;

fn split<'a>(
    records: &[IoRecord<'a>],
    holdout: f64,
) -> Result<(Vec<Slices<'a>>, Vec<Slices<'a>>, Split), DesignError> {
    if records.is_empty() {
        return Err(DesignError::Data("no records".into()));
    }
    for (k, rec) in records.iter().enumerate() {
        let len = rec.outputs.first().map_or(0, |c| c.len());
        if rec.inputs.is_empty() || rec.outputs.is_empty() {
            return Err(DesignError::Data(format!(
                "record {}: no inputs or no outputs",
                k + 1
            )));
        }
        if rec.inputs.iter().chain(rec.outputs).any(|c| c.len() != len) {
            return Err(DesignError::Data(format!(
                "record {}: channels of different lengths",
                k + 1
            )));
        }
    }
    let whole = |rec: &IoRecord<'a>| Slices::range(rec, 0, rec.outputs[0].len());
    if records.len() >= 2 {
        let last = records.len() - 1;
        let ident = records[..last].iter().map(whole).collect();
        let held = vec![whole(&records[last])];
        return Ok((
            ident,
            held,
            Split::Records {
                identify: (0..last).collect(),
                held_out: vec![last],
            },
        ));
    }
    let rec = &records[0];
    let len = rec.outputs[0].len();
    let at = ((1.0 - holdout) * len as f64).round() as usize;
    if at < MIN_SPLIT_SAMPLES || len - at < MIN_SPLIT_SAMPLES {
        return Err(DesignError::Data(format!(
            "one record of {len} samples is too short to split into identification and held-out parts of at least {MIN_SPLIT_SAMPLES} samples each; give a longer record or a second one"
        )));
    }
    Ok((
        vec![Slices::range(rec, 0, at)],
        vec![Slices::range(rec, at, len)],
        Split::Segment { at, len },
    ))
}

/// The observer orders tried: halving down from `l_max`, at most `rungs`, none below 8
/// (nor below `l_max` itself when that is smaller).
pub fn observer_ladder(l_max: usize, rungs: usize) -> Vec<usize> {
    let floor = 8.min(l_max).max(1);
    let mut v = Vec::new();
    let mut l = l_max.max(1);
    while l >= floor && v.len() < rungs.max(1) {
        v.push(l);
        if l == floor {
            break;
        }
        l = (l / 2).max(floor);
    }
    v.reverse();
    v
}

/// The model orders tried up to `max`: 2, 4, ..., 16, then even orders about 25% apart.
pub fn order_ladder(max: usize) -> Vec<usize> {
    era::stabilization::even_orders(max, 1.25)
}

/// Per record, per actuator, one series (residuals or signatures).
type PerRecord = Vec<Vec<Vec<f64>>>;

/// A small matrix as rows (the standard errors of `D`).
type Rows = Vec<Vec<f64>>;

/// Held-out data and what every candidate is scored with.
struct Scorer<'a> {
    cancel: &'a lti::cancel::Cancel,
    held: &'a [Slices<'a>],
    dt: f64,
    inputs: &'a [String],
    outputs: &'a [String],
    variant: Option<Variant>,
    taper: f64,
    /// The frequency scale the candidates are scored at (the held-out records', against
    /// the identification records') and what the outputs measure; `None`: as identified.
    scaled: Option<(f64, OutputKind)>,
}

impl Scorer<'_> {
    /// Residuals and signatures of `det` on the held-out records.
    fn run(&self, det: &Equations) -> Result<(PerRecord, PerRecord), String> {
        let mut res = Vec::with_capacity(self.held.len());
        let mut sig = Vec::with_capacity(self.held.len());
        for h in self.held {
            res.push(imatrix::residuals(det, &h.outputs, &h.inputs).map_err(|e| e.to_string())?);
            sig.push(imatrix::signatures(det, &h.inputs).map_err(|e| e.to_string())?);
        }
        Ok((res, sig))
    }

    /// The candidate of order `n` from `h`, scored, with the seconds it took.
    // A failed candidate is the error, kept in the list beside the scored ones (why it
    // failed is in it), and is moved once per candidate: its size does not matter.
    #[allow(clippy::result_large_err)]
    fn score(
        &self,
        h: &Hankel,
        n: usize,
        l: usize,
        horizon: Option<usize>,
        rel_tol: f64,
    ) -> Result<Candidate, Candidate> {
        if self.cancel.is_cancelled() {
            return Err(failed(l, n, horizon.unwrap_or(0), "cancelled".into()));
        }
        let start = std::time::Instant::now();
        let timed = |mut c: Candidate| {
            c.seconds = start.elapsed().as_secs_f64();
            c
        };
        self.score_untimed(h, n, l, horizon, rel_tol)
            .map(timed)
            .map_err(timed)
    }

    #[allow(clippy::result_large_err)]
    fn score_untimed(
        &self,
        h: &Hankel,
        n: usize,
        l: usize,
        horizon: Option<usize>,
        rel_tol: f64,
    ) -> Result<Candidate, Candidate> {
        let real = match h.f.realize(n) {
            Ok(real) => real,
            Err(e) => return Err(failed(l, n, horizon.unwrap_or(0), e.to_string())),
        };
        let mut cand = Candidate {
            observer_order: l,
            order: n,
            alpha: real.alpha,
            beta: real.beta,
            horizon: horizon.unwrap_or(0),
            rel_tol,
            contrast: Vec::new(),
            score: 0.0,
            unstable: 0,
            failed: None,
            seconds: 0.0,
            drift_gain: None,
            scored: None,
        };
        let model = match self.state_space(&real) {
            Ok(m) => m,
            Err(e) => {
                cand.failed = Some(e.to_string());
                return Err(cand);
            }
        };
        let model = match at_scale(model, self.scaled) {
            Ok(m) => m,
            Err(e) => {
                cand.failed = Some(e);
                return Err(cand);
            }
        };
        cand.unstable = unstable_modes(&model);
        let det = match imatrix::synthesize(
            &model,
            &SynthesisParams {
                horizon,
                variant: self.variant,
                rel_tol,
                taper: self.taper,
                direct_term_se: Some(h.direct_term_se()),
                parallel: false,
                ..Default::default()
            },
        ) {
            Ok(d) => d,
            Err(e) => {
                cand.failed = Some(e.to_string());
                return Err(cand);
            }
        };
        cand.horizon = det.horizon;
        cand.scored = Some((det.variant, monitoring::drift::output_norms(&det)));
        match self.run(&det) {
            Ok((res, sig)) => {
                cand.contrast = monitoring::healthy::contrast(&res, &sig);
                let worst = cand.contrast.iter().copied().fold(f64::INFINITY, f64::min);
                cand.score = if worst.is_finite() { worst } else { 0.0 };
                if !worst.is_finite() {
                    cand.failed = Some("non-finite residuals".into());
                }
                Ok(cand)
            }
            Err(e) => {
                cand.failed = Some(e);
                Err(cand)
            }
        }
    }
}

impl Scorer<'_> {
    /// The model of realization `real`, with the records' sample time and channel names.
    fn state_space(&self, real: &era::Realization) -> Result<StateSpace, lti::ModelError> {
        StateSpace::new(
            real.a.clone(),
            real.b.clone(),
            real.c.clone(),
            real.d.clone(),
            self.dt,
            self.inputs.to_vec(),
            self.outputs.to_vec(),
        )
    }

    /// What [`Candidate::drift_gain`] of `c` (whose model is realized from `h`) is measured
    /// against and from; `None` where the realization or a synthesis fails.
    fn drift_check(&self, h: &Hankel, c: &Candidate) -> Option<DriftCheck> {
        let model = self.state_space(&h.f.realize(c.order).ok()?).ok()?;
        // The scored detectors', as the scoring synthesized them (at the scale the candidates
        // are scored at, which the drift gain's scales are relative to); none where the
        // scoring's synthesis failed, as it would again.
        let (variant, own) = c.scored.clone()?;
        let (s0, measure) = self.scaled.unwrap_or((1.0, measure_of(variant)));
        let form = ModalForm::with_policy(&model, measure, NegativePoles::Keep).ok()?;
        Some(DriftCheck {
            form,
            s0,
            params: SynthesisParams {
                horizon: Some(c.horizon),
                variant: Some(variant),
                rel_tol: c.rel_tol,
                taper: self.taper,
                direct_term_se: Some(h.direct_term_se()),
                parallel: false,
                ..Default::default()
            },
            own,
        })
    }

    /// [`Candidate::drift_gain`] of each candidate `checks` describes (`None` where its check
    /// is), its [`DRIFT_CHECK`] syntheses in parallel over the candidates and scales together
    /// (each synthesis on one thread: the same gains with any number of threads, and no
    /// thread waiting on a larger candidate's scales while a smaller one's are done).
    fn drift_gains(checks: &[Option<DriftCheck>]) -> Vec<Option<f64>> {
        let n = DRIFT_CHECK.len();
        let ratios: Vec<Option<f64>> = (0..checks.len() * n)
            .into_par_iter()
            .map(|i| checks[i / n].as_ref()?.ratio(DRIFT_CHECK[i % n]))
            .collect();
        ratios
            .chunks(n)
            .map(|r| r.iter().try_fold(0.0f64, |gain, x| x.map(|x| gain.max(x))))
            .collect()
    }
}

/// What a candidate's drift gain is measured against and from ([`Scorer::drift_check`]).
struct DriftCheck {
    /// The model's modal form, as identified.
    form: ModalForm,
    /// The scale the candidates are scored at.
    s0: f64,
    /// The scored detectors' synthesis settings, their variant given.
    params: SynthesisParams,
    /// The scored detectors' output norms.
    own: Vec<f64>,
}

impl DriftCheck {
    /// The largest ratio over the actuators of the detectors' output norms at `x` times the
    /// scored scale to the scored detectors'; `None` where the synthesis fails.
    fn ratio(&self, x: f64) -> Option<f64> {
        let det = imatrix::synthesize(&self.form.scaled(self.s0 * x).ok()?, &self.params).ok()?;
        let mut gain = 0.0f64;
        for (n, n0) in monitoring::drift::output_norms(&det).iter().zip(&self.own) {
            if *n0 > 0.0 {
                gain = gain.max(n / n0);
            }
        }
        Some(gain)
    }
}

/// Modes of `model` outside the unit circle (a complex pair counts once).
fn unstable_modes(model: &StateSpace) -> usize {
    model
        .poles()
        .iter()
        .filter(|p| p.norm() >= 1.0 && p.im >= 0.0)
        .count()
}

/// `model` at frequency scale `s` for outputs measuring `measure` (method.md section 9),
/// in modal coordinates; `model` itself without a scale.
fn at_scale(model: StateSpace, scaled: Option<(f64, OutputKind)>) -> Result<StateSpace, String> {
    match scaled {
        None => Ok(model),
        Some((s, measure)) => ModalForm::with_policy(&model, measure, NegativePoles::Keep)
            .and_then(|f| f.scaled(s))
            .map_err(|e| format!("no model at frequency scale {s:.4}: {e}")),
    }
}

/// What the outputs of detectors of `variant` measure, for the drift (as
/// [`usecases::detector::synthesize`] takes it).
fn measure_of(variant: Variant) -> OutputKind {
    match variant {
        Variant::Acceleration => OutputKind::Acceleration,
        Variant::Displacement => OutputKind::Displacement,
    }
}

/// The samples of each held-out record the scale is estimated on, at most.
pub const SCALE_SAMPLES: usize = 20_000;

/// Below this distance from 1 the held-out records' frequency scale changes nothing: the
/// tracker's smallest healthy half-width ([`monitoring::drift::MIN_HEALTHY_HALF_WIDTH`]).
pub const SCALE_TOL: f64 = monitoring::drift::MIN_HEALTHY_HALF_WIDTH;

/// What is wrong with a held-out frequency scale `s` that sits at an end of the range it was
/// searched in (within a tenth of the tracker's grid step): the residual energy fell toward
/// that end rather than having its least inside, so the scale is not determined. `None`
/// inside the range. The front ends add what to do in their own words (tracking off).
///
/// On the stiff shake-table model (`../shared/data/shake-table-3story`, the sweep at
/// amplitude 1.0 identifying, Northridge held out) the estimate was 0.9500, where the runs'
/// first modes (8.01 and 7.83 Hz) say 0.977: its detectors amplify sensor noise 1.5e4 times,
/// and their residual energy is least at the range's end on every run of it, the
/// identification run too.
pub fn held_out_scale_problem(s: f64) -> Option<String> {
    let opts = monitoring::drift::DriftOptions::default();
    let end = opts.range;
    ((s - 1.0).abs() >= end - 0.1 * opts.step).then(|| {
        format!(
            "the held-out records' frequency scale, {s:.4}, sits at the end of the range searched (1 +- {end}): the detectors' residual energy falls toward it rather than being least inside the range, so the scale is not determined. Either the runs differ by more than that (compare their modes: identify each), or the detectors hear sensor noise more than the model's error (see their noise gain) and the drift tracking cannot follow this structure"
        )
    })
}

/// The frequency scale of the held-out records against the model of candidate `c` (as
/// identified, whatever the scorer's scale), and what its outputs measure: the scale of
/// least residual energy of its detectors over them, each actuator's residual weighted by
/// its signature's energy, over the first [`SCALE_SAMPLES`] of each (the tracker's first
/// search over every grid point and its Gauss-Newton steps,
/// [`monitoring::drift::estimate_scale`], within the tracker's default range).
fn held_out_scale(
    scorer: &Scorer<'_>,
    h: &Hankel,
    c: &Candidate,
) -> Result<(f64, OutputKind, Arc<monitoring::drift::Grid>), String> {
    let real = h.f.realize(c.order).map_err(|e| e.to_string())?;
    let model = scorer.state_space(&real).map_err(|e| e.to_string())?;
    let det = imatrix::synthesize(
        &model,
        &SynthesisParams {
            horizon: Some(c.horizon),
            variant: scorer.variant,
            rel_tol: c.rel_tol,
            taper: scorer.taper,
            direct_term_se: Some(h.direct_term_se()),
            ..Default::default()
        },
    )
    .map_err(|e| e.to_string())?;
    let measure = measure_of(det.variant);
    let form =
        ModalForm::with_policy(&model, measure, NegativePoles::Keep).map_err(|e| e.to_string())?;
    let opts = monitoring::drift::DriftOptions::default();
    let grid = Arc::new(monitoring::drift::Grid::new(
        &det,
        &monitoring::drift::DriftModel::new(&form),
        &[],
        opts.step,
    )?);
    let (_, sig) = scorer.run(&det)?;
    let weight: Vec<f64> = (0..det.inputs.len())
        .map(|i| {
            let energy: f64 = sig
                .iter()
                .map(|rec| rec[i].iter().map(|v| v * v).sum::<f64>())
                .sum();
            1.0 / energy.max(1e-300)
        })
        .collect();
    // At most SCALE_SAMPLES of each record: the scale is one number, and every grid point's
    // residuals are computed over them.
    fn cut<'a>(c: &[&'a [f64]]) -> Vec<&'a [f64]> {
        c.iter().map(|x| &x[..x.len().min(SCALE_SAMPLES)]).collect()
    }
    let held: Vec<Slices<'_>> = scorer
        .held
        .iter()
        .map(|h| Slices {
            inputs: cut(&h.inputs),
            outputs: cut(&h.outputs),
        })
        .collect();
    let records: Vec<monitoring::drift::Channels<'_>> = held
        .iter()
        .map(|h| (h.outputs.as_slice(), h.inputs.as_slice()))
        .collect();
    // Every grid point: the energy is not unimodal in the scale away from the model's.
    let by_residuals =
        monitoring::drift::estimate_scale(&grid, opts.reach(), &weight, &records, None, None)
            .map_err(|e| e.to_string())?
            .scale;
    // The model's output error's least where the model reproduces every held-out record (its
    // stable part simulated from rest, as the monitor's first search fits it), taken as the
    // monitor takes it: where the detectors' pooled inverse squared contrast there is within
    // `FIT_CONTRAST_MARGIN` squared of that at the residuals' least. The residuals' least
    // leans toward the scales whose detectors hear the least sensor noise: two healthy truss
    // runs of one structure (a2, a4, 2% noise, 120 Hz) read 1.048 so, the healthy range then
    // reached 1.049 and a record 1.2% stiffer raised no `drift`; the output error reads
    // 1.0000. But the output error of a model identified from part of one record can lean
    // too: a random 8-state structure's held-out segment read 0.9977 so, 1.00004 by the
    // residuals, whose detectors' contrast is the higher there.
    let stable = form.stable();
    let by_output: Vec<f64> = held
        .iter()
        .filter_map(|h| {
            monitoring::output_error::search(
                &stable,
                &h.outputs,
                &h.inputs,
                opts.reach(),
                opts.step,
            )
            .ok()
            .filter(|f| f.misfit <= monitoring::output_error::OUTPUT_FIT_MAX)
            .map(|f| f.scale)
        })
        .collect();
    if by_output.is_empty() || by_output.len() < held.len() {
        return Ok((by_residuals, measure, grid));
    }
    let by_output = by_output.iter().sum::<f64>() / by_output.len() as f64;
    if (by_output - by_residuals).abs() <= SCALE_TOL {
        return Ok((by_output, measure, grid));
    }
    let holds = monitoring::drift::output_scale_holds(&grid, by_output, by_residuals, &records)?;
    let s = if holds { by_output } else { by_residuals };
    Ok((s, measure, grid))
}

/// The candidates whose held-out scale [`consensus_scale`] takes the median of.
pub const CONSENSUS_CANDIDATES: usize = 5;

/// The held-out scales of one design's candidates ([`held_out_scale`]), each estimated once:
/// an estimate depends on the candidate's observer order, order, horizon and cut-off alone
/// (its model as identified, whatever scale the candidates are scored at), and the second
/// [`consensus_scale`] of a design asks again for most of the first's. On Painter Street's
/// three inputs (g3, g17, g20 -> d7, d9, d4; nc73201181 and nc73351710 identifying, Ferndale
/// 2015 held out) the second asked for nine estimates, eight of them the first's (the two of
/// order 344 and horizon 344 took 27-31 s each).
///
/// The grid each estimate's residual search synthesized (the candidate's full detectors at
/// the drift grid's scales, as identified) is kept too: the detector of a candidate design
/// calibrates is that candidate's, and its drift-tracked calibration searches the same
/// held-out records over the same grid ([`ScaleEstimates::grid`]).
#[derive(Debug, Default)]
struct ScaleEstimates {
    /// Each candidate's estimate (`None` where none was possible) and its grid.
    kept: std::sync::Mutex<std::collections::BTreeMap<ScaleKey, Option<Estimate>>>,
}

/// A held-out scale, what the outputs measure, and the drift grid it was estimated on.
type Estimate = (f64, OutputKind, Option<Arc<monitoring::drift::Grid>>);

/// What a candidate's held-out scale depends on: observer order, order, horizon and the
/// cut-off's bits.
type ScaleKey = (usize, usize, usize, u64);

/// Candidate `c`'s [`ScaleKey`].
fn scale_key(c: &Candidate) -> ScaleKey {
    (c.observer_order, c.order, c.horizon, c.rel_tol.to_bits())
}

impl ScaleEstimates {
    /// The held-out scale of candidate `c`: `estimate()` the first time (`None` where it
    /// cannot be estimated), kept.
    fn of(
        &self,
        c: &Candidate,
        estimate: impl FnOnce() -> Option<Estimate>,
    ) -> Option<(f64, OutputKind)> {
        let key = scale_key(c);
        let scale = |e: &Option<Estimate>| e.as_ref().map(|(s, m, _)| (*s, *m));
        if let Some(e) = self.kept.lock().ok().and_then(|m| m.get(&key).map(scale)) {
            return e;
        }
        let e = estimate();
        let out = scale(&e);
        if let Ok(mut m) = self.kept.lock() {
            m.insert(key, e);
        }
        out
    }

    /// The drift grid candidate `c`'s held-out scale was estimated on, if it was.
    fn grid(&self, c: &Candidate) -> Option<Arc<monitoring::drift::Grid>> {
        self.kept
            .lock()
            .ok()?
            .get(&scale_key(c))?
            .as_ref()?
            .2
            .clone()
    }

    /// How many estimates were made (one kept per candidate asked for).
    fn estimated(&self) -> usize {
        self.kept.lock().map_or(0, |m| m.len())
    }
}

/// The held-out records' frequency scale: the best candidate's ([`held_out_scale`]) where it
/// is within [`SCALE_TOL`] of `current` (the scale the candidates were scored at: the runs
/// agree with it, the common case, at the cost of one estimate); otherwise the median of the
/// estimates of the [`CONSENSUS_CANDIDATES`] best candidates (by score) whose estimate is
/// determined ([`held_out_scale_problem`]: not at the range's end), at most twice as many
/// tried, in parallel. The scale is a property of the records, and one candidate's estimate
/// is not: on the flexible shake table (sine sweep at amplitude 1.0 identifying, Northridge
/// held out; the runs' best-determined mode 3.789 and 3.667 Hz, 0.968) the twelve best
/// candidates read 0.968-0.988 and three of them the range's end, 0.95; the best alone read
/// 0.983, and after scoring there the new best 0.95, the end (0.972 before the orders stopped
/// at the Hankel matrix's rank, from a candidate past it). `None` when no estimate is possible.
fn consensus_scale(
    scorer: &Scorer<'_>,
    factored: &[(usize, Hankel)],
    candidates: &[Candidate],
    best: usize,
    current: f64,
    estimates: &ScaleEstimates,
) -> Option<(f64, OutputKind)> {
    let estimate = |k: usize| -> Option<(f64, OutputKind)> {
        let c = &candidates[k];
        let (_, h) = factored.iter().find(|(l, _)| *l == c.observer_order)?;
        estimates.of(c, || {
            held_out_scale(scorer, h, c)
                .ok()
                .map(|(s, m, g)| (s, m, Some(g)))
        })
    };
    let first = estimate(best);
    if let Some((s, _)) = first {
        if (s - current).abs() <= SCALE_TOL && held_out_scale_problem(s).is_none() {
            return first;
        }
    }
    let mut ranked = by_score(candidates, Some(best));
    ranked.truncate(2 * CONSENSUS_CANDIDATES - 1);
    let is_determined =
        |e: &Option<(f64, OutputKind)>| e.is_some_and(|(s, _)| held_out_scale_problem(s).is_none());
    // The next four, then (where some were not determined) the rest.
    let mut others: Vec<Option<(f64, OutputKind)>> = Vec::new();
    for batch in [
        &ranked[..ranked.len().min(CONSENSUS_CANDIDATES - 1)],
        &ranked[ranked.len().min(CONSENSUS_CANDIDATES - 1)..],
    ] {
        let count = std::iter::once(&first)
            .chain(&others)
            .filter(|e| is_determined(e))
            .count();
        if count >= CONSENSUS_CANDIDATES {
            break;
        }
        others.extend(batch.par_iter().map(|&k| estimate(k)).collect::<Vec<_>>());
    }
    let estimates: Vec<f64> = std::iter::once(&first)
        .chain(&others)
        .filter_map(|e| e.map(|(s, _)| s))
        .collect();
    let measure = first.or_else(|| others.iter().find_map(|e| *e))?.1;
    match median_of_determined(&estimates) {
        Some(median) => Some((median, measure)),
        None => first,
    }
}

/// The median of the first [`CONSENSUS_CANDIDATES`] of `estimates` (in rank order) that are
/// determined ([`held_out_scale_problem`]: not at the range's end); `None` when none is.
fn median_of_determined(estimates: &[f64]) -> Option<f64> {
    let mut determined: Vec<f64> = estimates
        .iter()
        .copied()
        .filter(|&s| held_out_scale_problem(s).is_none())
        .take(CONSENSUS_CANDIDATES)
        .collect();
    determined.sort_by(f64::total_cmp);
    let n = determined.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(determined[n / 2]),
        _ => Some(0.5 * (determined[n / 2 - 1] + determined[n / 2])),
    }
}

/// One OKID fit and its system Markov parameters for an `blocks x blocks` Hankel matrix
/// (a dead channel named by `inputs` and `outputs`).
fn markov_for(
    ident: &[Slices<'_>],
    (inputs, outputs): (&[String], &[String]),
    l: usize,
    blocks: usize,
    initial_state: okid::InitialState,
) -> Result<(okid::Markov, Vec<faer::Mat<f64>>), String> {
    let recs: Vec<IoRecord<'_>> = ident.iter().map(Slices::io).collect();
    let markov = okid::identify(
        &recs,
        &okid::OkidParams {
            observer_order: Some(l),
            initial_state,
            ..Default::default()
        },
    )
    .map_err(|e| sysid::named(e, inputs, outputs).to_string())?;
    let system = markov.system(2 * blocks + 1);
    Ok((markov, system))
}

/// Hankel blocks (rows and columns) for observer order `l`: at least `l` (the system Markov
/// parameters `Y_1 .. Y_2l`: broadband data keep their modes), and enough that every order up
/// to `max_order` is realizable with `min(q, r)` channels per block. The Markov parameters
/// past `l` come from the OKID recursion, so a short observer still gives a large Hankel
/// matrix.
fn hankel_blocks(l: usize, max_order: usize, q: usize, r: usize) -> usize {
    l.max(max_order / q.min(r).max(1) + 1).max(1)
}

/// Searches identification settings on healthy records and returns the best calibrated
/// detector with its model (see the crate documentation).
pub fn design(
    records: &[IoRecord<'_>],
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
    params: &DesignParams,
) -> Result<Design, DesignError> {
    if !(params.holdout > 0.0 && params.holdout < 1.0) {
        return Err(DesignError::BadParameter(format!(
            "holdout = {} must be between 0 and 1",
            params.holdout
        )));
    }
    if let Some(problem) = imatrix::taper_problem(params.taper) {
        return Err(DesignError::BadParameter(problem));
    }
    if !(params.tolerance >= 0.0 && params.tolerance < 1.0) {
        return Err(DesignError::BadParameter(format!(
            "tolerance = {} must be in [0, 1)",
            params.tolerance
        )));
    }
    if let Some(t) = params.max_detection_time {
        if !(t.is_finite() && t > 0.0) {
            return Err(DesignError::BadParameter(format!(
                "max_detection_time = {t} must be a positive number of seconds"
            )));
        }
    }
    if !(params.min_contrast.is_finite() && params.min_contrast >= 0.0) {
        return Err(DesignError::BadParameter(format!(
            "min_contrast = {} must be a finite number >= 0",
            params.min_contrast
        )));
    }
    params
        .calibration
        .validate()
        .map_err(|e| DesignError::BadParameter(e.to_string()))?;
    for (what, list) in [
        ("observer orders", &params.observer_order_list),
        ("model orders", &params.order_list),
    ] {
        if list.as_ref().is_some_and(Vec::is_empty) {
            return Err(DesignError::BadParameter(format!(
                "an empty list of {what}: give at least one, or none for the ladder"
            )));
        }
        if list.as_ref().is_some_and(|l| l.contains(&0)) {
            return Err(DesignError::BadParameter(format!(
                "a list of {what} with 0 in it: each must be at least 1"
            )));
        }
    }
    if params.max_order == 0 {
        return Err(DesignError::BadParameter(
            "max_order = 0; it must be at least 1".into(),
        ));
    }
    // Checked before any work: the records' shapes and the split.
    split(records, params.holdout)?;
    let (names_in, names_out) = (inputs.clone(), outputs.clone());
    let start = std::time::Instant::now();
    sysid::with_spikes(
        records,
        &names_in,
        &names_out,
        params.repair_spikes,
        |fixed, reports| {
            let found = start.elapsed().as_secs_f64();
            let mut d = design_sets(fixed, dt, inputs, outputs, params, reports)?;
            d.timings.prepend("spikes", found);
            Ok(d)
        },
    )
}

/// [`design`] on every output set tried ([`outputs::sets`]), the set kept chosen by its
/// search's best score.
fn design_sets(
    records: &[IoRecord<'_>],
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
    params: &DesignParams,
    spikes: Vec<sysid::SpikeReport>,
) -> Result<Design, DesignError> {
    let mut timings = lti::timing::Timings::new();
    let coherence = timings.time("coherence", || files::coherence::of(records, &outputs));
    let weak = match params.weak_outputs {
        outputs::WeakOutputs::Try => outputs::weak(&coherence),
        outputs::WeakOutputs::Keep => Vec::new(),
    };
    let sets = outputs::sets(outputs.len(), &weak);
    let mut results: Vec<Result<Design, DesignError>> = Vec::with_capacity(sets.len());
    for set in &sets {
        if params.cancel.is_cancelled() {
            return Err(DesignError::Cancelled);
        }
        let chans: Vec<Vec<&[f64]>> = records
            .iter()
            .map(|rec| set.iter().map(|&c| rec.outputs[c]).collect())
            .collect();
        let subset: Vec<IoRecord<'_>> = records
            .iter()
            .zip(&chans)
            .map(|(rec, outs)| IoRecord {
                inputs: rec.inputs,
                outputs: outs,
            })
            .collect();
        let names: Vec<String> = set.iter().map(|&c| outputs[c].clone()).collect();
        results.push(design_on(
            &subset,
            dt,
            inputs.clone(),
            names,
            params,
            spikes.clone(),
        ));
    }
    if params.cancel.is_cancelled() {
        return Err(DesignError::Cancelled);
    }
    for d in results.iter().flatten() {
        timings.merge("", &d.timings);
    }
    let tried: Vec<outputs::OutputSet> = sets
        .iter()
        .zip(&results)
        .map(|(set, r)| outputs::OutputSet {
            outputs: set.iter().map(|&c| outputs[c].clone()).collect(),
            score: r.as_ref().ok().map(|d| d.candidates[d.best].score),
            failed: r.as_ref().err().map(|e| e.to_string()),
        })
        .collect();
    let Some(kept) = outputs::choose(&tried, params.tolerance) else {
        // No set gave a detector: every output's search says why.
        return results.swap_remove(0);
    };
    let mut d = results.swap_remove(kept)?;
    let choice = outputs::OutputChoice {
        weak: weak.iter().map(|&c| outputs[c].clone()).collect(),
        reason: outputs::reason(&coherence, &tried, kept),
        coherence,
        tried,
        kept,
    };
    if let Some(s) = d.detector.design.as_mut() {
        s.coherence = choice.coherence.clone();
        s.dropped_outputs = choice.dropped();
        s.outputs_reason = (choice.tried.len() > 1).then(|| choice.reason.clone());
    }
    d.outputs = choice;
    d.timings = timings;
    Ok(d)
}

/// [`design`] on the records with their spikes repaired if asked (`spikes`: what was found).
fn design_on(
    records: &[IoRecord<'_>],
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
    params: &DesignParams,
    spikes: Vec<sysid::SpikeReport>,
) -> Result<Design, DesignError> {
    let (_, raw_held, raw_split) = split(records, params.holdout)?;
    let k = match params.band {
        Band::Records => 1,
        Band::Auto => sysid::low_band_factor(records).unwrap_or(1),
        Band::Factor(k) => {
            if !(2..=monitoring::MAX_RESAMPLE_FACTOR).contains(&k) {
                return Err(DesignError::BadParameter(format!(
                    "a decimation factor of {k} is outside 2..={}",
                    monitoring::MAX_RESAMPLE_FACTOR
                )));
            }
            k
        }
    };
    // Identified and scored about each record's own means (and at the band's rate);
    // calibrated, as monitored, on the held-out records as they are, about the means of
    // every record.
    let about = Calibrate {
        operating_point: (!params.keep_offsets)
            .then(|| OperatingPoint::of(records))
            .flatten(),
        held: &raw_held,
        split: raw_split,
        resample: (k > 1).then_some(monitoring::Resample {
            factor: k,
            record_dt: dt,
        }),
    };
    let centre =
        |io: &[IoRecord<'_>], f: &mut dyn FnMut(&[IoRecord<'_>]) -> Result<Design, DesignError>| {
            if params.keep_offsets {
                f(io)
            } else {
                lti::offsets::centred(io, |c| f(c))
            }
        };
    let start = std::time::Instant::now();
    let mut decimated = None;
    let mut d = if k == 1 {
        centre(records, &mut |c| {
            design_about(c, dt, inputs.clone(), outputs.clone(), params, &about)
        })
    } else {
        sysid::with_decimated(records, k, |down| {
            decimated = Some(start.elapsed().as_secs_f64());
            centre(down, &mut |c| {
                design_about(
                    c,
                    dt * k as f64,
                    inputs.clone(),
                    outputs.clone(),
                    params,
                    &about,
                )
            })
        })
    }?;
    d.identified.spikes = spikes;
    if let Some(secs) = decimated {
        d.timings.prepend("decimate", secs);
    }
    Ok(d)
}

/// What the winner is calibrated on, and how it treats the records it monitors.
struct Calibrate<'h, 'a> {
    operating_point: Option<OperatingPoint>,
    /// The held-out records as given (offsets and rate).
    held: &'h [Slices<'a>],
    /// How the records as given were split (a decimated record splits at the same place).
    split: Split,
    resample: Option<monitoring::Resample>,
}

/// [`design`] on the records prepared (offsets removed, decimated); `about`, what the
/// winner is calibrated on.
fn design_about(
    records: &[IoRecord<'_>],
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
    params: &DesignParams,
    about: &Calibrate<'_, '_>,
) -> Result<Design, DesignError> {
    let (r, q) = (inputs.len(), outputs.len());
    let (ident, held, _) = split(records, params.holdout)?;
    let split = about.split.clone();
    let total: usize = ident.iter().map(|s| s.outputs[0].len()).sum();
    let observer_orders = match &params.observer_order_list {
        Some(list) => list.clone(),
        None => observer_ladder(
            okid::default_observer_order(total, r, q, None),
            params.observer_orders,
        ),
    };
    for &l in &observer_orders {
        okid::check_observer_order(l, r, q)
            .map_err(|e| DesignError::BadParameter(e.to_string()))?;
    }
    let mut scorer = Scorer {
        cancel: &params.cancel,
        held: &held,
        dt,
        inputs: &inputs,
        outputs: &outputs,
        variant: params.variant,
        taper: params.taper,
        scaled: None,
    };
    let mut candidates: Vec<Candidate> = Vec::new();
    let mut failures: Vec<String> = Vec::new();
    let mut timings = lti::timing::Timings::new();
    // Per observer order: the factored Hankel matrix, kept for the refinement, and the
    // orders scored.
    let mut factored: Vec<(usize, Hankel)> = Vec::new();
    let mut ladders: Vec<Vec<usize>> = Vec::new();
    for &l in &observer_orders {
        if params.cancel.is_cancelled() {
            return Err(DesignError::Cancelled);
        }
        let blocks = hankel_blocks(l, params.max_order, q, r);
        let names = (inputs.as_slice(), outputs.as_slice());
        let (fit, markov) = match markov_for(&ident, names, l, blocks, params.initial_state) {
            Ok(m) => {
                timings.merge("", &m.0.timings);
                m
            }
            Err(e) => {
                failures.push(format!("observer order {l}: {e}"));
                continue;
            }
        };
        if let Err(e) = era::check_size(q, r, blocks, blocks, None) {
            failures.push(format!("observer order {l}: {e}"));
            continue;
        }
        let max_n = (blocks * q.min(r)).min(params.max_order);
        let factor = timings.time("era factor", || {
            era::Factored::new(&markov, blocks, blocks, Some(max_n))
        });
        let f = match factor {
            Ok(f) => f,
            Err(e) => {
                failures.push(format!("observer order {l}: {e}"));
                continue;
            }
        };
        let orders: Vec<usize> = match &params.order_list {
            Some(list) => list
                .iter()
                .copied()
                .filter(|&n| n >= 1 && n <= f.max_order())
                .collect(),
            None => order_ladder(f.max_order()),
        };
        let f = Hankel { f, fit };
        let start = std::time::Instant::now();
        candidates.extend(score_orders(&scorer, &f, l, &orders, None));
        timings.add("score", start.elapsed().as_secs_f64(), orders.len());
        factored.push((l, f));
        ladders.push(orders);
    }
    if params.cancel.is_cancelled() {
        return Err(DesignError::Cancelled);
    }
    let best_of = |c: &[Candidate]| -> Option<usize> {
        (0..c.len())
            .filter(|&k| c[k].failed.is_none())
            .max_by(|&a, &b| c[a].score.total_cmp(&c[b].score))
    };
    // The held-out records' frequency scale, from the best candidates as identified: two
    // healthy runs of one structure differ by a few percent (temperature, amplitude), and
    // scored as identified every candidate carries that mismatch, the best model too. Beyond
    // SCALE_TOL the candidates are scored again at the scale, then the scale is estimated
    // again from the new best (once more at most).
    let mut held_out = None;
    let estimates = ScaleEstimates::default();
    for _ in 0..2 {
        let Some(k) = best_of(&candidates) else { break };
        let current = scorer.scaled.map_or(1.0, |x| x.0);
        let start = std::time::Instant::now();
        let before = estimates.estimated();
        let estimate = consensus_scale(&scorer, &factored, &candidates, k, current, &estimates);
        timings.add(
            "held-out scale",
            start.elapsed().as_secs_f64(),
            estimates.estimated() - before,
        );
        let Some((s, measure)) = estimate else { break };
        held_out = Some(s);
        if (s - current).abs() <= SCALE_TOL {
            break;
        }
        scorer.scaled = ((s - 1.0).abs() > SCALE_TOL).then_some((s, measure));
        let start = std::time::Instant::now();
        candidates = factored
            .iter()
            .zip(&ladders)
            .flat_map(|((l, f), orders)| score_orders(&scorer, f, *l, orders, None))
            .collect();
        timings.add("score", start.elapsed().as_secs_f64(), candidates.len());
        if params.cancel.is_cancelled() {
            return Err(DesignError::Cancelled);
        }
    }
    let scorer = scorer;
    let Some(first_best) = best_of(&candidates) else {
        failures.extend(candidates.iter().filter_map(|c| {
            c.failed
                .as_ref()
                .map(|f| format!("l {} n {}: {f}", c.observer_order, c.order))
        }));
        return Err(DesignError::NoCandidate(
            failures.into_iter().take(3).collect::<Vec<_>>().join("; "),
        ));
    };
    // Refinement: the orders between the best's ladder neighbours, at its observer order.
    let (bl, bn) = (
        candidates[first_best].observer_order,
        candidates[first_best].order,
    );
    if let Some((_, f)) = factored.iter().find(|(l, _)| *l == bl) {
        let start = std::time::Instant::now();
        let before = candidates.len();
        let tried: Vec<usize> = candidates
            .iter()
            .filter(|c| c.observer_order == bl)
            .map(|c| c.order)
            .collect();
        let below = tried
            .iter()
            .copied()
            .filter(|&n| n < bn)
            .max()
            .unwrap_or(bn);
        let above = tried
            .iter()
            .copied()
            .filter(|&n| n > bn)
            .min()
            .unwrap_or(bn);
        let step = ((above - below) / 8).next_multiple_of(2).max(2);
        let fine: Vec<usize> = (below..=above)
            .step_by(step)
            .filter(|n| !tried.contains(n) && *n >= 1 && *n <= f.f.max_order())
            .collect();
        candidates.extend(score_orders(&scorer, f, bl, &fine, None));
        // Longer horizons on the best so far.
        let best = best_of(&candidates).unwrap_or(first_best);
        let (bn, bp) = (candidates[best].order, candidates[best].horizon);
        let horizons: Vec<usize> = params
            .horizon_factors
            .iter()
            .filter(|x| x.is_finite() && **x > 1.0)
            .map(|x| (bp as f64 * x).ceil() as usize)
            .filter(|&p| p > bp)
            .collect();
        let horizon_cands: Vec<Candidate> = horizons
            .par_iter()
            .map(
                |&p| match scorer.score(f, bn, bl, Some(p), DEFAULT_REL_TOL) {
                    Ok(c) | Err(c) => c,
                },
            )
            .collect();
        candidates.extend(horizon_cands);
        // Regularised solves of Eq. 9 on the best so far.
        let best = best_of(&candidates).unwrap_or(first_best);
        let (bn, bp) = (candidates[best].order, candidates[best].horizon);
        let tol_cands: Vec<Candidate> = params
            .rel_tols
            .par_iter()
            .map(|&tol| match scorer.score(f, bn, bl, Some(bp), tol) {
                Ok(c) | Err(c) => c,
            })
            .collect();
        candidates.extend(tol_cands);
        timings.add(
            "score",
            start.elapsed().as_secs_f64(),
            candidates.len() - before,
        );
    }
    if params.cancel.is_cancelled() {
        return Err(DesignError::Cancelled);
    }
    let best = best_of(&candidates).unwrap_or(first_best);
    let top = candidates[best].score;
    if top < params.min_contrast {
        let c = &candidates[best];
        return Err(DesignError::LowContrast {
            score: top,
            min: params.min_contrast,
            observer_order: c.observer_order,
            order: c.order,
            horizon: c.horizon,
        });
    }
    let floor = top * (1.0 - params.tolerance);
    let by_contrast = smallest(
        &candidates,
        (0..candidates.len())
            .filter(|&k| candidates[k].failed.is_none() && candidates[k].score >= floor),
    )
    .unwrap_or(best);
    // The same rule on the scores over the drift gain ([`robust_score`]), which never exceeds
    // the contrast: the gains measured a few at a time (in parallel, each independent of the
    // others), first from the highest contrast down until no contrast left exceeds the best
    // robust score so far (which is then the highest), then among the candidates whose
    // contrast is within the tolerance of it, smallest first, until one's robust score is.
    let ranked = by_score(&candidates, None);
    let start = std::time::Instant::now();
    let mut measured = vec![false; candidates.len()];
    let measure = |candidates: &mut [Candidate], measured: &mut [bool], batch: &[usize]| {
        let checks: Vec<Option<DriftCheck>> = batch
            .par_iter()
            .map(|&k| {
                let c = &candidates[k];
                factored
                    .iter()
                    .find(|(l, _)| *l == c.observer_order)
                    .and_then(|(_, h)| scorer.drift_check(h, c))
            })
            .collect();
        let gains = Scorer::drift_gains(&checks);
        for (&k, g) in batch.iter().zip(gains) {
            candidates[k].drift_gain = g;
            measured[k] = true;
        }
    };
    let robust = |c: &Candidate| robust_score(c.score, c.drift_gain);
    let (mut robust_top, mut robust_best, mut next) = (0.0f64, best, 0);
    while next < ranked.len() && candidates[ranked[next]].score > robust_top {
        let batch = &ranked[next..(next + DRIFT_BATCH).min(ranked.len())];
        measure(&mut candidates, &mut measured, batch);
        for &k in batch {
            if robust(&candidates[k]) > robust_top {
                (robust_top, robust_best) = (robust(&candidates[k]), k);
            }
        }
        next += batch.len();
    }
    let robust_floor = robust_top * (1.0 - params.tolerance);
    let mut by_size: Vec<usize> = ranked
        .iter()
        .copied()
        .filter(|&k| candidates[k].score >= robust_floor)
        .collect();
    by_size.sort_by_key(|&k| {
        let c = &candidates[k];
        (c.order, c.observer_order, c.horizon, k)
    });
    let mut chosen = None;
    for part in by_size.chunks(DRIFT_BATCH) {
        let todo: Vec<usize> = part.iter().copied().filter(|&k| !measured[k]).collect();
        measure(&mut candidates, &mut measured, &todo);
        if let Some(&k) = part
            .iter()
            .find(|&&k| robust(&candidates[k]) >= robust_floor)
        {
            chosen = Some(k);
            break;
        }
    }
    timings.add(
        "drift gain",
        start.elapsed().as_secs_f64(),
        measured.iter().filter(|&&m| m).count(),
    );
    let chosen = chosen.unwrap_or(by_contrast);
    if chosen != by_contrast && !measured[by_contrast] {
        // For the reason given.
        measure(&mut candidates, &mut measured, &[by_contrast]);
    }
    // The winner's detector, calibrated and judged against the bound on the time to detect;
    // where it misses the bound, the best candidates of other observer orders are tried
    // ([`calibration_order`]) before design refuses: the contrast ranks candidates, the
    // bound decides. On the Meloland overpass, scored at 1.0296 (a held-out scale estimated
    // from the model's response, which is not kept: method.md section 9), the best candidate
    // (observer order 188, order 274, contrast 2.44) caught a total failure of the
    // embankment's motion only in windows where losses of 142% would show, and design
    // refused a bridge for which observer order 23's best (contrast 1.5) sees one within 5 s.
    // What every candidate tried shares: the identification records, and the held-out ones
    // its detector is calibrated on.
    let recs: Vec<IoRecord<'_>> = ident.iter().map(Slices::io).collect();
    let healthy: Vec<Healthy<'_>> = about
        .held
        .iter()
        .map(|h| Healthy::Arrays {
            outputs: &h.outputs,
            inputs: &h.inputs,
        })
        .collect();
    let finish =
        |win: &Candidate, timings: &mut lti::timing::Timings| -> Result<Finished, DesignError> {
            // The candidate again, through the documented chain, for its modes and fit (its
            // OKID fit and Hankel factorization reused: the same as fitting and factoring
            // again).
            let computed = factored
                .iter()
                .find(|(l, _)| *l == win.observer_order)
                .map(|(_, h)| sysid::Computed {
                    markov: &h.fit,
                    factored: Some(&h.f),
                });
            let start = std::time::Instant::now();
            let identified = sysid::identify_with(
                &recs,
                dt,
                inputs.clone(),
                outputs.clone(),
                &sysid::IdentifyParams {
                    order: Some(win.order),
                    observer_order: Some(win.observer_order),
                    alpha: Some(win.alpha),
                    beta: Some(win.beta),
                    okid: okid::OkidParams {
                        initial_state: params.initial_state,
                        ..Default::default()
                    },
                    // Removed above, when asked to.
                    keep_offsets: true,
                    skip_spikes: true,
                    ..Default::default()
                },
                computed,
            )?;
            let winner = start.elapsed().as_secs_f64();
            let op = about.operating_point.clone();
            let mut identified = identified;
            timings.merge("winner: ", &identified.timings);
            // The stages above add up to less than the whole: what is left is the winner's own.
            let staged = identified.timings.total();
            if winner > staged {
                timings.add("winner: other", winner - staged, 1);
            }
            let start = std::time::Instant::now();
            identified.operating_point = op.clone();
            identified.resampled_from = about.resample.map(|r| (r.factor, r.record_dt));
            // Its detector by the one path every front end takes (equations, sensor banks,
            // calibration on the held-out records, checks), its problems kept as warnings:
            // the search has measured and ranked the contrast already.
            // The detector of the identified structure, calibrated on the held-out records with
            // the drift tracked to their scale (the tracked thresholds); the identification
            // records' scale, 1, is healthy too. Synthesized at the held-out scale instead, the
            // identification records' structure 2% stiffer than the detector's lit both
            // residuals at the tracked scale (the interpolation between grid points), a
            // `change` on a healthy run.
            let detector_model = identified.model.clone();
            // The bound on the time to detect a total failure, from the structure's first mode;
            // the delivered-fraction test gets windows up to it (a slow structure needs long
            // ones).
            let first_hz = identified
                .physical_modes
                .first()
                .map(|m| m.frequency_hz)
                .or_else(|| identified.modes.first().map(|m| m.frequency_hz));
            let max_detection_time = params
                .max_detection_time
                .unwrap_or_else(|| monitoring::sensitivity::default_max_detection_time(first_hz));
            let calibration = CalibrationParams {
                longest_window: params
                    .calibration
                    .longest_window
                    .or(Some(max_detection_time)),
                ..params.calibration.clone()
            };
            // Its drift-tracked calibration searches the held-out records over the grid its
            // held-out scale was estimated on, where it was: the same detectors, kept.
            let grids = estimates
                .grid(win)
                .map_or_else(GridCache::new, GridCache::seeded);
            let built = usecases::detector::build_with(
                &detector_model,
                &healthy,
                &DetectorOptions {
                    synthesis: SynthesisParams {
                        horizon: Some(win.horizon),
                        variant: params.variant,
                        rel_tol: win.rel_tol,
                        taper: params.taper,
                        direct_term_se: Some(identified.direct_term_se.clone()),
                        ..Default::default()
                    },
                    sensor_banks: params.sensor_banks,
                    calibration,
                    min_contrast: params.min_contrast,
                    strict: false,
                    operating_point: match op {
                        Some(op) => OperatingPointFrom::Given(op),
                        None => OperatingPointFrom::Keep,
                    },
                    resample: about.resample,
                    measure: scorer.scaled.map(|x| x.1),
                    // The identification records' scale and the held-out records' as estimated:
                    // where the modes do not move together (a real structure softening with
                    // amplitude), the tracker's scale on the held-out records need not be the
                    // estimate, and both are healthy.
                    healthy_scales: match scorer.scaled {
                        Some((s, _)) => vec![1.0, s],
                        None => Vec::new(),
                    },
                    ..DetectorOptions::default()
                },
                &grids,
            )?;
            let detector = &built.detector;
            // What the calibrated detector can see, and the refusal in those terms. A detector of
            // the identification records' structure, calibrated on held-out records of another
            // scale, is judged as the tracking monitor sees it (the detectors at their scale, its
            // thresholds): as identified its residuals there carry the mismatch.
            let tracked_view = match (scorer.scaled, &built.tracked_contrast) {
                (Some(_), Some(c)) => detector
                    .drift
                    .as_ref()
                    .and_then(|d| d.calibration.as_ref())
                    .map(|cal| {
                        let mut view = detector.clone();
                        view.calibration = Some(cal.calibration.clone());
                        (view, c.clone())
                    }),
                _ => None,
            };
            let (contrast, sensitivity) = match &tracked_view {
                Some((view, c)) => (
                    c.clone(),
                    monitoring::sensitivity::sensitivity(view, Some(c)),
                ),
                None => {
                    let c = built.contrast.clone().unwrap_or_default();
                    let sens = monitoring::sensitivity::sensitivity(detector, Some(&c));
                    (c, sens)
                }
            };
            if let Some(sens) = &sensitivity {
                if let Some(worst) = sens
                    .iter()
                    .find(|s| s.total_failure_s.is_none_or(|t| t > max_detection_time))
                {
                    timings.add("detector", start.elapsed().as_secs_f64(), 1);
                    return Err(DesignError::Undetectable {
                        actuator: worst.name.clone(),
                        total_failure_s: worst.total_failure_s,
                        max_detection_time,
                        score: top,
                        sensitivity: sens.clone(),
                        tried: Box::default(),
                    });
                }
            }
            timings.add("detector", start.elapsed().as_secs_f64(), 1);
            Ok(Finished {
                identified,
                built,
                contrast,
                sensitivity,
                max_detection_time,
            })
        };
    // The choice by contrast alone next where the choice over the drift gain misses the bound
    // (the flexible shake table, Sine_1p0 identifying, Northridge held out: the latter catches
    // only losses of 203% within the bound, the former is the detector design gave before).
    let mut order = calibration_order(&candidates, chosen);
    if by_contrast != chosen {
        order.retain(|&k| k != by_contrast);
        order.insert(1, by_contrast);
    }
    let found = first_within_bound(&order, |k| finish(&candidates[k], &mut timings));
    let (taken, finished, missed) = match found {
        // The refusal with the search it ends.
        Err(mut e @ DesignError::Undetectable { .. }) => {
            if let DesignError::Undetectable { tried, .. } = &mut e {
                **tried = Tried {
                    candidates: candidates.clone(),
                    calibrated: order,
                    timings,
                };
            }
            return Err(e);
        }
        other => other?,
    };
    let win = candidates[taken].clone();
    let max_detection_time = finished.max_detection_time;
    let built = finished.built;
    let mut detector = built.detector;
    let reason = if !missed.is_empty() {
        let above: Vec<String> = missed
            .iter()
            .map(|&k| {
                let c = &candidates[k];
                format!(
                    "observer order {}, order {}, horizon {} (contrast {:.1})",
                    c.observer_order, c.order, c.horizon, c.score
                )
            })
            .collect();
        format!(
            "the best by contrast ({:.1}) that sees a total failure within the bound ({:.2} s); {} scored higher but would not",
            win.score,
            max_detection_time,
            above.join(", ")
        )
    } else if chosen != by_contrast {
        let (r, c) = (&candidates[robust_best], &candidates[by_contrast]);
        let gain = match c.drift_gain {
            Some(g) => format!("reach sensor noise {g:.2} times more strongly"),
            None => "could not be synthesized".into(),
        };
        format!(
            "the smallest model within {:.0}% of the highest worst-actuator contrast over its detectors' drift gain beyond {DRIFT_GAIN_OK} ({:.1}, at observer order {}, order {}, horizon {}); by contrast alone, observer order {}, order {}, horizon {} (contrast {:.1}), whose detectors {gain} with the structure up to 2% softer or stiffer",
            100.0 * params.tolerance,
            robust_top,
            r.observer_order,
            r.order,
            r.horizon,
            c.observer_order,
            c.order,
            c.horizon,
            c.score,
        )
    } else if chosen == best {
        format!(
            "the highest worst-actuator contrast ({:.1}) of {} candidates",
            top,
            candidates.len()
        )
    } else {
        let b = &candidates[best];
        format!(
            "the smallest model within {:.0}% of the highest worst-actuator contrast ({:.1}, at observer order {}, order {}, horizon {})",
            100.0 * params.tolerance,
            top,
            b.observer_order,
            b.order,
            b.horizon
        )
    };
    detector.design = Some(DesignSettings {
        observer_order: win.observer_order,
        order: win.order,
        alpha: win.alpha,
        beta: win.beta,
        horizon: win.horizon,
        contrast: finished.contrast,
        identified_on: split.identified_on(),
        scored_on: split.scored_on(),
        candidates: candidates.len(),
        reason,
        coherence: Vec::new(),
        dropped_outputs: Vec::new(),
        outputs_reason: None,
        held_out_scale: held_out,
    });
    Ok(Design {
        identified: finished.identified,
        detector,
        banks: built.banks,
        warnings: built.warnings,
        candidates,
        chosen: taken,
        best,
        split,
        no_delivered: built.no_delivered,
        sensitivity: finished.sensitivity,
        max_detection_time,
        // Filled in by `design_sets`, which knows the sets tried.
        outputs: outputs::OutputChoice::default(),
        timings,
    })
}

/// How many candidates after the chosen one design calibrates, at most, when the chosen one
/// misses the bound on the time to detect a total failure.
pub const FALLBACKS: usize = 3;

/// The smallest model of `pool` (order, then observer order, then horizon).
fn smallest(candidates: &[Candidate], pool: impl Iterator<Item = usize>) -> Option<usize> {
    pool.min_by_key(|&k| {
        let c = &candidates[k];
        (c.order, c.observer_order, c.horizon)
    })
}

/// The candidates that did not fail (less `skip`), highest score first, the earlier of equal
/// scores first.
fn by_score(candidates: &[Candidate], skip: Option<usize>) -> Vec<usize> {
    let mut ranked: Vec<usize> = (0..candidates.len())
        .filter(|&k| Some(k) != skip && candidates[k].failed.is_none())
        .collect();
    ranked.sort_by(|&a, &b| {
        candidates[b]
            .score
            .total_cmp(&candidates[a].score)
            .then(a.cmp(&b))
    });
    ranked
}

/// The candidates design calibrates, in order: `chosen`, then the best-scoring candidate of
/// each other observer order (by score, the earlier of equal scores first), [`FALLBACKS`] of
/// them at most. Failed candidates are never tried.
fn calibration_order(candidates: &[Candidate], chosen: usize) -> Vec<usize> {
    let mut order = vec![chosen];
    for k in by_score(candidates, Some(chosen)) {
        if order.len() > FALLBACKS {
            break;
        }
        // Another observer order's best: the neighbours in one ladder miss alike.
        let l = candidates[k].observer_order;
        if !order.iter().any(|&j| candidates[j].observer_order == l) {
            order.push(k);
        }
    }
    order
}

/// The first of `order` whose `attempt` is not [`DesignError::Undetectable`], with what it
/// gave and the candidates before it that missed the bound; where every one misses, the
/// first one's error (the chosen candidate's: the refusal names it). Any other error ends
/// the search.
fn first_within_bound<T>(
    order: &[usize],
    mut attempt: impl FnMut(usize) -> Result<T, DesignError>,
) -> Result<(usize, T, Vec<usize>), DesignError> {
    let mut first_error = None;
    let mut missed = Vec::new();
    for &k in order {
        match attempt(k) {
            Ok(t) => return Ok((k, t, missed)),
            Err(e @ DesignError::Undetectable { .. }) => {
                missed.push(k);
                first_error.get_or_insert(e);
            }
            Err(e) => return Err(e),
        }
    }
    Err(first_error.unwrap_or(DesignError::NoCandidate("no candidate to calibrate".into())))
}

/// A candidate's detector, calibrated and within the bound on the time to detect.
struct Finished {
    identified: sysid::Identified,
    built: usecases::detector::Built,
    contrast: Vec<f64>,
    sensitivity: Option<Vec<monitoring::sensitivity::ActuatorSensitivity>>,
    max_detection_time: f64,
}

fn failed(l: usize, n: usize, p: usize, why: String) -> Candidate {
    Candidate {
        observer_order: l,
        order: n,
        alpha: 0,
        beta: 0,
        horizon: p,
        rel_tol: DEFAULT_REL_TOL,
        contrast: Vec::new(),
        score: 0.0,
        unstable: 0,
        failed: Some(why),
        seconds: 0.0,
        drift_gain: None,
        scored: None,
    }
}

/// Scores the realizations of `orders` from one factored Hankel matrix, in parallel.
fn score_orders(
    scorer: &Scorer<'_>,
    h: &Hankel,
    l: usize,
    orders: &[usize],
    horizon: Option<usize>,
) -> Vec<Candidate> {
    orders
        .par_iter()
        .map(|&n| match scorer.score(h, n, l, horizon, DEFAULT_REL_TOL) {
            Ok(c) | Err(c) => c,
        })
        .collect()
}

/// One observer order's OKID fit and its factored Hankel matrix.
struct Hankel {
    f: era::Factored,
    fit: okid::Markov,
}

impl Hankel {
    /// The standard errors of the fit's `D`, as rows.
    fn direct_term_se(&self) -> Rows {
        let se = &self.fit.diagnostics.direct_term_se;
        (0..se.nrows())
            .map(|c| (0..se.ncols()).map(|j| se[(c, j)]).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flexible shake table's twelve best candidates' held-out scales, in rank order:
    /// the first five not at the range's end (0.95) are taken, and their median.
    #[test]
    fn the_held_out_scale_is_the_median_of_the_determined_estimates() {
        let ranked = [
            0.9834, 0.95, 0.9681, 0.9880, 0.9784, 0.9765, 0.9695, 0.95, 0.9767,
        ];
        assert_eq!(median_of_determined(&ranked), Some(0.9784));
        assert_eq!(median_of_determined(&ranked[..4]), Some(0.9834));
        assert_eq!(median_of_determined(&[0.99, 0.98, 0.95]), Some(0.985));
        assert_eq!(median_of_determined(&[0.95, 1.05]), None);
        assert_eq!(median_of_determined(&[]), None);
    }

    /// The drift gains measured over the candidates and scales together are each candidate's
    /// largest ratio over its own scales, as measured one candidate at a time, to the bit and
    /// with any number of threads; a candidate without a check has none.
    #[test]
    fn the_drift_gains_are_each_candidates_largest_ratio_over_its_scales() {
        use testbeds::smd;
        let check = |scale: f64, s0: f64| {
            let model = smd::model_at(smd::Output::Displacement, scale);
            let params = SynthesisParams {
                variant: Some(Variant::Displacement),
                parallel: false,
                ..Default::default()
            };
            let base = imatrix::synthesize(&model, &params).expect("the scored detectors");
            let form =
                ModalForm::with_policy(&model, OutputKind::Displacement, NegativePoles::Keep)
                    .expect("a modal form");
            DriftCheck {
                form,
                s0,
                params,
                own: monitoring::drift::output_norms(&base),
            }
        };
        let checks = vec![Some(check(1.0, 1.0)), None, Some(check(1.04, 0.99))];
        // One candidate at a time, each scale in turn.
        let want: Vec<Option<f64>> = checks
            .iter()
            .map(|c| {
                let c = c.as_ref()?;
                let mut gain = 0.0f64;
                for x in DRIFT_CHECK {
                    let det =
                        imatrix::synthesize(&c.form.scaled(c.s0 * x).ok()?, &c.params).ok()?;
                    for (n, n0) in monitoring::drift::output_norms(&det).iter().zip(&c.own) {
                        if *n0 > 0.0 {
                            gain = gain.max(n / n0);
                        }
                    }
                }
                Some(gain)
            })
            .collect();
        assert!(want[0].is_some_and(|g| g > 1.0) && want[1].is_none() && want[2].is_some());
        assert_ne!(want[0], want[2]);
        for threads in [1, 2, 4] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            let got = pool.install(|| Scorer::drift_gains(&checks));
            assert_eq!(
                got.iter().map(|g| g.map(f64::to_bits)).collect::<Vec<_>>(),
                want.iter().map(|g| g.map(f64::to_bits)).collect::<Vec<_>>(),
                "{threads} threads"
            );
        }
    }

    /// A drift gain up to [`DRIFT_GAIN_OK`] costs nothing, beyond it the score is divided by
    /// the gain over it; a gain that is not finite scores 0, none the score itself.
    #[test]
    fn the_robust_score_divides_by_the_gain_beyond_its_allowance() {
        assert_eq!(robust_score(40.0, None), 40.0);
        assert_eq!(robust_score(40.0, Some(1.5)), 40.0);
        assert_eq!(robust_score(40.0, Some(DRIFT_GAIN_OK)), 40.0);
        assert!((robust_score(40.0, Some(8.0)) - 40.0 * DRIFT_GAIN_OK / 8.0).abs() < 1e-12);
        assert_eq!(robust_score(40.0, Some(f64::INFINITY)), 0.0);
        assert_eq!(robust_score(40.0, Some(f64::NAN)), 0.0);
    }

    /// A candidate's held-out scale is estimated once per observer order, order, horizon
    /// and cut-off, and kept: a second consensus of the same candidates estimates nothing
    /// again, and a candidate that differs in any of the four is estimated on its own.
    #[test]
    fn each_candidates_held_out_scale_is_estimated_once() {
        let estimates = ScaleEstimates::default();
        let calls = std::cell::Cell::new(0);
        let estimate = |s: f64| {
            calls.set(calls.get() + 1);
            Some((s, OutputKind::Acceleration, None))
        };
        let base = scored(40, 12, 3.0);
        let others = [
            Candidate {
                observer_order: 20,
                ..base.clone()
            },
            Candidate {
                order: 14,
                ..base.clone()
            },
            Candidate {
                horizon: 2,
                ..base.clone()
            },
            Candidate {
                rel_tol: 1e-6,
                ..base.clone()
            },
        ];
        assert_eq!(
            estimates.of(&base, || estimate(0.99)),
            Some((0.99, OutputKind::Acceleration))
        );
        for (k, c) in others.iter().enumerate() {
            let s = 1.0 + 0.01 * k as f64;
            assert_eq!(estimates.of(c, || estimate(s)).map(|e| e.0), Some(s));
        }
        assert_eq!((calls.get(), estimates.estimated()), (5, 5));
        // Asked again (with a different score: not part of what the estimate depends on),
        // each returns what it was estimated at, without estimating.
        let rescored = Candidate {
            score: 7.0,
            ..base.clone()
        };
        assert_eq!(
            estimates.of(&rescored, || estimate(0.5)).map(|e| e.0),
            Some(0.99)
        );
        for (k, c) in others.iter().enumerate() {
            assert_eq!(
                estimates.of(c, || estimate(0.5)).map(|e| e.0),
                Some(1.0 + 0.01 * k as f64)
            );
        }
        assert_eq!((calls.get(), estimates.estimated()), (5, 5));
        // A candidate whose estimate failed is not estimated again either.
        let failed = Candidate {
            order: 30,
            ..base.clone()
        };
        assert_eq!(estimates.of(&failed, || None), None);
        assert_eq!(estimates.of(&failed, || estimate(0.5)), None);
        assert_eq!((calls.get(), estimates.estimated()), (5, 6));
    }

    fn scored(l: usize, n: usize, score: f64) -> Candidate {
        Candidate {
            contrast: vec![score],
            score,
            failed: None,
            ..failed(l, n, 1, String::new())
        }
    }

    fn miss(score: f64) -> DesignError {
        DesignError::Undetectable {
            actuator: "u1".into(),
            total_failure_s: None,
            max_detection_time: 5.0,
            score,
            sensitivity: Vec::new(),
            tried: Box::default(),
        }
    }

    /// A held-out scale at the range's end (or within a tenth of a grid step of it) is a
    /// problem, one inside is not.
    #[test]
    fn a_held_out_scale_at_the_ranges_end_is_a_problem() {
        for s in [0.95, 1.05, 0.95004, 1.04996, 0.9] {
            let text = held_out_scale_problem(s).unwrap_or_default();
            assert!(text.contains("not determined"), "{s}: {text:?}");
        }
        for s in [1.0, 0.9502, 1.0498, 0.98] {
            assert_eq!(held_out_scale_problem(s), None, "{s}");
        }
    }

    /// After the chosen candidate, the best of each other observer order by score, at most
    /// FALLBACKS, never a failed one nor a second of one observer order.
    #[test]
    fn the_fallbacks_are_the_best_of_the_other_observer_orders() {
        let mut c = vec![
            scored(10, 4, 3.0),
            scored(10, 6, 5.0),
            scored(20, 4, 4.0),
            scored(20, 8, 4.5),
            scored(30, 4, 1.0),
            scored(40, 4, 2.0),
            scored(50, 4, 0.5),
            scored(60, 4, 9.0),
        ];
        c[7].failed = Some("unstable".into());
        // Chosen: the smallest model within tolerance, not the best of its order.
        assert_eq!(calibration_order(&c, 0), [0, 3, 5, 4]);
        assert_eq!(calibration_order(&c, 3), [3, 1, 5, 4]);
        assert_eq!(calibration_order(&c[..2], 1), [1]);
    }

    /// The first candidate within the bound is taken, with those before it that missed; where
    /// every one misses, the chosen one's error; any other error ends the search at once.
    #[test]
    fn the_first_candidate_within_the_bound_is_taken() {
        let mut tried = Vec::new();
        let (k, what, missed) = first_within_bound(&[4, 2, 7, 1], |k| {
            tried.push(k);
            if k == 7 || k == 1 {
                Ok(k * 10)
            } else {
                Err(miss(k as f64))
            }
        })
        .expect("one within the bound");
        assert_eq!((k, what, missed), (7, 70, vec![4, 2]));
        assert_eq!(tried, [4, 2, 7]);
        match first_within_bound(&[4, 2], |k| Err::<(), _>(miss(k as f64))) {
            Err(DesignError::Undetectable { score, .. }) => assert_eq!(score, 4.0),
            other => panic!("{other:?}"),
        }
        let mut tried = Vec::new();
        let other = first_within_bound(&[4, 2], |k| {
            tried.push(k);
            Err::<(), _>(DesignError::Cancelled)
        });
        assert!(matches!(other, Err(DesignError::Cancelled)), "{other:?}");
        assert_eq!(tried, [4]);
    }

    #[test]
    fn bad_settings_are_refused_before_any_work() {
        let (u, y) = (vec![0.0; 1000], vec![0.0; 1000]);
        let (ins, outs): (Vec<&[f64]>, Vec<&[f64]>) = (vec![&u], vec![&y]);
        let rec = IoRecord {
            inputs: &ins,
            outputs: &outs,
        };
        let run = |params: DesignParams| {
            design(&[rec], 0.01, vec!["u1".into()], vec!["y1".into()], &params)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default()
        };
        let e = run(DesignParams {
            calibration: CalibrationParams {
                false_alarm_rate: -1.0,
                ..Default::default()
            },
            ..Default::default()
        });
        assert!(e.contains("false-alarm rate -1 must be a positive"), "{e}");
        let e = run(DesignParams {
            order_list: Some(Vec::new()),
            ..Default::default()
        });
        assert!(e.contains("an empty list of model orders"), "{e}");
        let e = run(DesignParams {
            observer_order_list: Some(Vec::new()),
            ..Default::default()
        });
        assert!(e.contains("an empty list of observer orders"), "{e}");
    }

    #[test]
    fn a_cancelled_search_stops_before_its_next_candidate() {
        let mut rng = 1u64;
        let mut noise = || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let u: Vec<f64> = (0..4000).map(|_| noise()).collect();
        // A lightly damped mode driven by u.
        let mut y = vec![0.0; u.len()];
        for k in 2..u.len() {
            y[k] = 1.8 * y[k - 1] - 0.95 * y[k - 2] + u[k - 1];
        }
        let (ins, outs): (Vec<&[f64]>, Vec<&[f64]>) = (vec![&u], vec![&y]);
        let rec = IoRecord {
            inputs: &ins,
            outputs: &outs,
        };
        let params = DesignParams {
            observer_order_list: Some(vec![10]),
            order_list: Some(vec![2, 4]),
            ..Default::default()
        };
        let names = || (vec!["u1".to_string()], vec!["y1".to_string()]);
        let (i, o) = names();
        assert!(design(&[rec], 0.01, i, o, &params).is_ok());
        params.cancel.cancel();
        let (i, o) = names();
        let e = design(&[rec], 0.01, i, o, &params).err();
        assert!(matches!(e, Some(DesignError::Cancelled)), "{e:?}");
    }

    #[test]
    fn ladders() {
        assert_eq!(observer_ladder(1000, 5), vec![62, 125, 250, 500, 1000]);
        assert_eq!(observer_ladder(20, 5), vec![8, 10, 20]);
        assert_eq!(observer_ladder(5, 5), vec![5]);
        assert_eq!(observer_ladder(1000, 1), vec![1000]);
        let n = order_ladder(200);
        assert_eq!(&n[..10], &[2, 4, 6, 8, 10, 12, 14, 16, 20, 26]);
        assert!(n.windows(2).all(|w| w[1] > w[0] && w[1] % 2 == 0));
        assert!(*n.last().unwrap() <= 200);
        assert!(order_ladder(1).is_empty());
    }
}
