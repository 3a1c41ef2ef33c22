//! One path to a detector: the detection equations of a model (Eq. 9-28), the
//! leave-one-sensor-out banks (method.md section 8), calibration on healthy records (the energy
//! and delivered-fraction tests, the sensor checks' limits) and the checks that decide whether
//! the result deserves trust ([`imatrix::check`]).
//!
//! [`synthesize`] and [`calibrate`] are the two halves, for a front end that lets its user
//! calibrate later (Python's `Detector.calibrate`); [`build`] is both, for one that takes the
//! healthy records at once (`fdi synthesize --calibrate`, `fdi design`, `fdi demo`).

use files::record::Record;
use imatrix::check::{Problem, Severity};
use imatrix::{SynthesisError, SynthesisParams};
use lti::drift::{ModalForm, NegativePoles, OutputKind};
use lti::offsets::OperatingPoint;
use lti::IoRecord;
use lti::StateSpace;
use monitoring::calibration::{CalibrationError, CalibrationParams};
use monitoring::drift::{
    DriftModel, DriftOptions, FitContrast, GridCache, HealthyScale, ScaleFit, TrackedCalibration,
    MIN_HEALTHY_HALF_WIDTH,
};
use monitoring::monitor::{MonitorError, Monitored, Time};
use monitoring::{Detector, Resample};
use thiserror::Error;

/// Settings of [`build`] (and of its halves).
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorOptions {
    /// The synthesis: horizon, variant, cut-offs, standard errors of `D`.
    pub synthesis: SynthesisParams,
    /// Build the sensor banks when the model has a sensor more than it has actuators.
    /// Default `true`.
    pub sensor_banks: bool,
    /// The alarm calibration (window, false-alarm rate).
    pub calibration: CalibrationParams,
    /// The smallest healthy contrast accepted (with healthy records). Default
    /// [`imatrix::check::MIN_CONTRAST`].
    pub min_contrast: f64,
    /// Whether an error-level problem refuses the detector. Default `true`; `false` returns
    /// every problem as a warning (the design search, which has already measured and ranked
    /// the contrast it would refuse on).
    pub strict: bool,
    /// Keep the model's modal form in the detector so that monitoring can follow the
    /// structure's drift, and learn the healthy range of the frequency scale on the
    /// calibration records with these settings; `None` for neither.
    pub drift: Option<DriftOptions>,
    /// What the outputs measure, for the drift; `None` takes accelerations for the
    /// acceleration variant and displacements for the displacement variant.
    pub measure: Option<OutputKind>,
    /// The operating point the detector removes from every record it monitors (and from the
    /// healthy records it is calibrated on).
    pub operating_point: OperatingPointFrom,
    /// The records' rate when the model is at a lower one (identified from them decimated):
    /// the detector then decimates every record it monitors, and the healthy records are at
    /// the records' rate. `None`: records at the model's rate.
    pub resample: Option<Resample>,
    /// Frequency scales, against the model, known healthy besides the calibration records'
    /// (design: its identification records' and the held-out records' estimated scale, when
    /// they differ): the healthy range of the scale covers them. Default empty.
    pub healthy_scales: Vec<f64>,
}

/// Where a detector's operating point ([`lti::offsets`]) comes from.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum OperatingPointFrom {
    /// Each channel's mean over the healthy records; none without them.
    #[default]
    Healthy,
    /// This one (the identification records' means, from the model file; every healthy
    /// record `fdi design` saw).
    Given(OperatingPoint),
    /// None: records are monitored as they are.
    Keep,
}

impl Default for DetectorOptions {
    fn default() -> Self {
        Self {
            synthesis: SynthesisParams::default(),
            sensor_banks: true,
            calibration: CalibrationParams::default(),
            min_contrast: imatrix::check::MIN_CONTRAST,
            strict: true,
            drift: Some(DriftOptions::default()),
            measure: None,
            operating_point: OperatingPointFrom::Healthy,
            resample: None,
            healthy_scales: Vec::new(),
        }
    }
}

/// Healthy data to calibrate on, in one of the two forms the front ends hold.
#[derive(Debug, Clone, Copy)]
pub enum Healthy<'a> {
    /// A record with named channels (a file), and the sample time given beside it, if any:
    /// its time column, or that sample time, is checked against the detector's.
    Record(&'a Record, Option<f64>),
    /// Channels in the detector's order, sampled at its records' sample time
    /// ([`Detector::record_dt`]) from `t = 0`.
    Arrays {
        /// One slice per output.
        outputs: &'a [&'a [f64]],
        /// One slice per input (the commands).
        inputs: &'a [&'a [f64]],
    },
}

/// Whether the detector has sensor banks, and why not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Banks {
    /// One bank per sensor, the first at this horizon.
    Built {
        /// Banks built (one per output).
        count: usize,
        /// The first bank's horizon.
        horizon: usize,
    },
    /// The model has no more sensors than actuators: a sensor fault cannot be told apart from
    /// an actuator fault.
    TooFewSensors {
        /// Outputs.
        outputs: usize,
        /// Inputs.
        inputs: usize,
    },
    /// Not asked for.
    Off,
}

/// A detector and what building it found.
#[derive(Debug, Clone)]
pub struct Built {
    /// The detector (calibrated when healthy records were given).
    pub detector: Detector,
    /// Its sensor banks.
    pub banks: Banks,
    /// Per actuator, the contrast on the healthy records (`None` without them).
    pub contrast: Option<Vec<f64>>,
    /// Per actuator, the contrast on the healthy records monitored with the drift tracked
    /// (`None` without them or without tracking): what the tracking monitor sees.
    pub tracked_contrast: Option<Vec<f64>>,
    /// Why the calibration has no delivered-fraction test, if it has none.
    pub no_delivered: Option<String>,
    /// Why the detector cannot follow the drift, when asked to and it cannot.
    pub no_drift: Option<String>,
    /// What the checks found and did not refuse.
    pub warnings: Vec<Problem>,
}

/// Why no detector was built.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The detection equations cannot be built.
    #[error("synthesizing the detection equations: {0}")]
    Synthesis(#[source] SynthesisError),
    /// The equations of the model without one sensor cannot be built.
    #[error("synthesizing the sensor banks: {0}")]
    Banks(#[source] SynthesisError),
    /// A healthy record cannot be monitored (channels, time, length).
    #[error("monitoring healthy record {record}: {error}")]
    Healthy {
        /// Its index among the healthy records (1-based, as a user counts them).
        record: usize,
        /// What is wrong.
        #[source]
        error: MonitorError,
    },
    /// The healthy records cannot calibrate the thresholds.
    #[error("calibrating the alarm thresholds: {0}")]
    Calibration(#[source] CalibrationError),
    /// The checks found the detector untrustworthy: the problems (errors first) and what was
    /// built, for a front end to show before it refuses.
    #[error("{}", refusal(problems))]
    Refused {
        /// Every problem found, errors first.
        problems: Vec<Problem>,
        /// The detector refused, with its banks, contrast and calibration notes.
        built: Box<Built>,
    },
}

fn refusal(problems: &[Problem]) -> String {
    let errors: Vec<String> = problems
        .iter()
        .filter(|p| p.severity == Severity::Error)
        .map(|p| p.message.clone())
        .collect();
    errors.join("; and ")
}

/// The detection equations of `model` and, with [`DetectorOptions::sensor_banks`] and
/// `q >= r + 1`, its sensor banks, checked without healthy data (non-finite coefficients and
/// a sensor-noise amplification beyond use refuse it when strict).
pub fn synthesize(model: &StateSpace, opts: &DetectorOptions) -> Result<Built, BuildError> {
    let mut built = equations(model, opts)?;
    built.detector.operating_point = operating_point(&built.detector, &[], opts)?;
    finish(built, None, opts)
}

/// The equations and banks, unchecked.
fn equations(model: &StateSpace, opts: &DetectorOptions) -> Result<Built, BuildError> {
    let eqs = imatrix::synthesize(model, &opts.synthesis).map_err(BuildError::Synthesis)?;
    let mut banks = Banks::Off;
    let mut bank_list = Vec::new();
    if opts.sensor_banks {
        if imatrix::banks::possible(model) {
            bank_list = imatrix::banks::synthesize_banks(model, &eqs, &opts.synthesis)
                .map_err(BuildError::Banks)?;
            banks = Banks::Built {
                count: bank_list.len(),
                horizon: bank_list.first().map_or(0, |b| b.equations.horizon),
            };
        } else {
            banks = Banks::TooFewSensors {
                outputs: model.q(),
                inputs: model.r(),
            };
        }
    }
    let mut no_drift = None;
    let mut drift = None;
    if opts.drift.is_some() {
        let measure = opts.measure.unwrap_or(match eqs.variant {
            imatrix::Variant::Acceleration => OutputKind::Acceleration,
            imatrix::Variant::Displacement => OutputKind::Displacement,
        });
        match ModalForm::with_policy(model, measure, NegativePoles::Keep) {
            Ok(form) => drift = Some(DriftModel::new(&form)),
            Err(e) => no_drift = Some(e.to_string()),
        }
    }
    let mut detector = Detector::from(eqs);
    detector.resample = opts.resample;
    detector.sensor_banks = bank_list.into_iter().map(Into::into).collect();
    detector.drift = drift;
    Ok(Built {
        detector,
        banks,
        contrast: None,
        tracked_contrast: None,
        no_delivered: None,
        no_drift,
        warnings: Vec::new(),
    })
}

/// Calibrates a detector (its full detectors and its banks) on healthy records and checks it
/// with the contrast measured on them: a contrast below [`DetectorOptions::min_contrast`]
/// refuses it when strict. Its equations and banks are kept as they are.
pub fn calibrate(
    mut detector: Detector,
    healthy: &[Healthy<'_>],
    opts: &DetectorOptions,
) -> Result<Built, BuildError> {
    // A new calibration replaces the old, learnt as on a detector never calibrated (the
    // banks' contrasts come from monitoring one).
    detector.calibration = None;
    for bank in &mut detector.sensor_banks {
        bank.detector.calibration = None;
    }
    // The first mode from the modal form the file keeps, as `build` takes it from the model.
    let first_hz = detector.drift.as_ref().and_then(|d| {
        let poles: Vec<faer::c64> = d.poles.iter().map(|p| faer::c64::new(p[0], p[1])).collect();
        lti::lowest_mode_hz(&poles, detector.dt, MODE_DAMPING)
    });
    let opts = &with_longest_window(opts, first_hz);
    let banks = match detector.sensor_banks.first() {
        Some(b) => Banks::Built {
            count: detector.sensor_banks.len(),
            horizon: b.detector.horizon,
        },
        None => Banks::Off,
    };
    calibrate_built(
        Built {
            detector,
            banks,
            contrast: None,
            tracked_contrast: None,
            no_delivered: None,
            no_drift: None,
            warnings: Vec::new(),
        },
        &GridCache::new(),
        healthy,
        opts,
    )
}

/// The operating point `opts` asks for, over these healthy records.
fn operating_point(
    det: &Detector,
    healthy: &[Healthy<'_>],
    opts: &DetectorOptions,
) -> Result<Option<OperatingPoint>, BuildError> {
    match &opts.operating_point {
        OperatingPointFrom::Keep => Ok(None),
        OperatingPointFrom::Given(op) => Ok(Some(op.clone())),
        OperatingPointFrom::Healthy => {
            let mut channels = Vec::with_capacity(healthy.len());
            for (k, h) in healthy.iter().enumerate() {
                channels.push(match *h {
                    Healthy::Record(rec, _) => {
                        let named = |names: &[String]| {
                            rec.channels(names).map_err(|e| BuildError::Healthy {
                                record: k + 1,
                                error: e.into(),
                            })
                        };
                        (named(&det.outputs)?, named(&det.inputs)?)
                    }
                    Healthy::Arrays { outputs, inputs } => (outputs.to_vec(), inputs.to_vec()),
                });
            }
            let records: Vec<IoRecord<'_>> = channels
                .iter()
                .map(|(y, u)| IoRecord {
                    inputs: u,
                    outputs: y,
                })
                .collect();
            Ok(OperatingPoint::of(&records))
        }
    }
}

fn calibrate_built(
    mut built: Built,
    grids: &GridCache,
    healthy: &[Healthy<'_>],
    opts: &DetectorOptions,
) -> Result<Built, BuildError> {
    built.detector.operating_point = operating_point(&built.detector, healthy, opts)?;
    let det = &built.detector;
    let runs = healthy
        .iter()
        .enumerate()
        .map(|(k, h)| {
            monitored(det, h).map_err(|error| BuildError::Healthy {
                record: k + 1,
                error,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut done = monitoring::healthy::calibrate_monitored(det, runs, &opts.calibration)
        .map_err(BuildError::Calibration)?;
    built.no_delivered = done.no_delivered.take();
    let contrast = std::mem::take(&mut done.contrast);
    done.apply(&mut built.detector);
    if let (Some(drift), true) = (opts.drift, built.detector.drift.is_some()) {
        // Monitoring that follows the drift decides with thresholds learnt on the residuals
        // it sees (the detectors at each record's tracked scale), kept beside the detector's
        // own calibration; the healthy range of the scale comes from the same runs.
        // The scale fitted to the model's output error and to the residuals, unless the
        // options name one: the output error is kept unless the residuals' tracked runs give
        // a clearly higher worst-actuator contrast ([`monitoring::drift::FIT_CONTRAST_MARGIN`]:
        // where the modes drift unequally, as on the flexible shake table, whose first mode
        // falls 3.2% between its runs and the higher ones 0.7-1.2%).
        let det = &built.detector;
        let tracked_with = |fit: ScaleFit| -> Result<_, BuildError> {
            let drift = DriftOptions {
                fit: Some(fit),
                ..drift
            };
            let runs = healthy
                .iter()
                .enumerate()
                .map(|(k, h)| {
                    monitored_with(det, h, Some(drift), grids).map_err(|error| {
                        BuildError::Healthy {
                            record: k + 1,
                            error,
                        }
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            // How many of the records the output error fitted (the others fell back to the
            // residuals: the model simulated from rest does not reproduce their outputs).
            let output_fitted = runs
                .iter()
                .filter(|m| m.structure.as_ref().and_then(|s| s.fit) == Some(ScaleFit::Output))
                .count();
            let healthy_scale = healthy_scale(&runs, &opts.healthy_scales);
            // The output error's healthy level: its largest windows over the records.
            let misfit = runs
                .iter()
                .map(|m| m.structure.as_ref().and_then(|s| s.misfit.clone()))
                .collect::<Option<Vec<_>>>()
                .and_then(|all| {
                    let mut it = all.into_iter();
                    let first = it.next()?;
                    it.try_fold(first, |acc, m| acc.max(&m))
                });
            let runs: Vec<Monitored> = runs.into_iter().map(|m| from_acquisition(det, m)).collect();
            let tracked = monitoring::healthy::calibrate_monitored(det, runs, &opts.calibration)
                .map_err(BuildError::Calibration)?;
            Ok(TrackedWith {
                fit,
                healthy_scale,
                tracked,
                misfit,
                output_fitted,
            })
        };
        // Each fit's worst-actuator tracked contrast; the output error kept unless the
        // residuals' is more than the margin higher.
        let mut runs = match drift.fit {
            Some(fit) => vec![tracked_with(fit)?],
            None => vec![
                tracked_with(ScaleFit::Output)?,
                tracked_with(ScaleFit::Residuals)?,
            ],
        };
        // Where the output error, tried beside the residuals, fitted none of the healthy
        // records (each fell back: on the Meloland overpass the model simulated from rest
        // leaves more than a quarter of the deck's energy), its runs are the residuals' and
        // the residuals are the choice.
        let of = |fit: ScaleFit| runs.iter().find(|run| run.fit == fit);
        let output_fitted = of(ScaleFit::Output).map(|run| run.output_fitted);
        let never = runs.len() > 1 && output_fitted == Some(0);
        let worst = |fit: ScaleFit| {
            of(fit).map(|run| {
                run.tracked
                    .contrast
                    .iter()
                    .copied()
                    .fold(f64::INFINITY, f64::min)
            })
        };
        let fit_contrast = FitContrast {
            output: worst(ScaleFit::Output).filter(|c| c.is_finite() && !never),
            residuals: worst(ScaleFit::Residuals).filter(|c| c.is_finite()),
            output_fitted,
        };
        let margin = monitoring::drift::FIT_CONTRAST_MARGIN;
        let chosen = match (worst(ScaleFit::Output), worst(ScaleFit::Residuals)) {
            _ if never => ScaleFit::Residuals,
            (Some(by_output), Some(by_residuals)) if by_residuals > margin * by_output => {
                ScaleFit::Residuals
            }
            _ => runs[0].fit,
        };
        let at = runs.iter().position(|run| run.fit == chosen).unwrap_or(0);
        let TrackedWith {
            fit,
            healthy_scale,
            mut tracked,
            misfit,
            ..
        } = runs.swap_remove(at);
        // The tracked runs carry no bank signatures: each bank's contrast (whether it can
        // see an actuator at all) is the one measured on the same records as identified.
        for (cal, bank) in tracked.banks.iter_mut().zip(&det.sensor_banks) {
            if let Some(own) = bank.detector.calibration.as_ref() {
                for (a, b) in cal.actuators.iter_mut().zip(&own.actuators) {
                    a.contrast = a.contrast.or(b.contrast);
                }
            }
        }
        built.tracked_contrast = Some(std::mem::take(&mut tracked.contrast));
        // The sensor-noise reach of the detectors the thresholds were learnt with, those at
        // the healthy records' median scale, so that monitoring raises the thresholds where
        // the detectors amplify sensor noise more ([`monitoring::drift::noise_factors`]): a
        // 300-lag observer's detector on the truss (a2, a3) has twice the output
        // coefficients' norm 1% softer, and raised three false shaker-1 alarms there
        // (delivered 1.006-1.01) once its grid was fine enough that interpolation no longer
        // inflated the thresholds.
        // The banks' the same, at the point of their finer grid the monitor loads there
        // ([`monitoring::drift::Grid::banks_near`]).
        let (output_norms, bank_output_norms) = match (&healthy_scale, &built.detector.drift) {
            (Some(h), Some(model)) => {
                let banks = built.detector.bank_equations().unwrap_or_default();
                monitoring::drift::Grid::new(&built.detector.equations, model, &banks, drift.step)
                    .ok()
                    .map(|grid| {
                        let full = grid
                            .exact(h.median, false)
                            .map(|p| monitoring::drift::output_norms(&p.full))
                            .unwrap_or_default();
                        let banks = grid
                            .banks_near(h.median)
                            .map(|(_, b)| b.iter().map(monitoring::drift::output_norms).collect())
                            .unwrap_or_default();
                        (full, banks)
                    })
                    .unwrap_or_default()
            }
            _ => Default::default(),
        };
        let mut view = built.detector.clone();
        tracked.apply(&mut view);
        let tracked_calibration = view.calibration.map(|calibration| TrackedCalibration {
            calibration,
            output_norms,
            bank_output_norms,
            sensor_banks: view
                .sensor_banks
                .into_iter()
                .filter_map(|b| b.detector.calibration)
                .collect(),
        });
        if let Some(d) = built.detector.drift.as_mut() {
            d.healthy = healthy_scale;
            d.fit = Some(fit);
            d.fit_contrast = Some(fit_contrast);
            d.misfit = misfit.filter(|_| fit == ScaleFit::Output);
            d.calibration = tracked_calibration;
        }
    }
    finish(built, Some(contrast), opts)
}

/// The healthy records tracked with one fit of the scale, as calibration compares them.
struct TrackedWith {
    fit: ScaleFit,
    healthy_scale: Option<HealthyScale>,
    tracked: monitoring::healthy::Calibrated,
    misfit: Option<monitoring::output_error::HealthyMisfit>,
    /// How many of the records the output error fitted.
    output_fitted: usize,
}

/// [`synthesize`], then (with healthy records) [`calibrate`].
pub fn build(
    model: &StateSpace,
    healthy: &[Healthy<'_>],
    opts: &DetectorOptions,
) -> Result<Built, BuildError> {
    build_with(model, healthy, opts, &GridCache::new())
}

/// [`build`], the drift-tracked calibration's detectors taken from `grids` where it holds
/// them ([`GridCache::grid`]: a grid of the same full detectors, such as the one design
/// estimated the held-out scale on): the same detector, fewer syntheses.
pub fn build_with(
    model: &StateSpace,
    healthy: &[Healthy<'_>],
    opts: &DetectorOptions,
    grids: &GridCache,
) -> Result<Built, BuildError> {
    let mut built = equations(model, opts)?;
    if healthy.is_empty() {
        built.detector.operating_point = operating_point(&built.detector, healthy, opts)?;
        finish(built, None, opts)
    } else {
        let opts = with_longest_window(opts, model.lowest_mode_hz(MODE_DAMPING));
        calibrate_built(built, grids, healthy, &opts)
    }
}

/// The heaviest damping of a mode that sets the default longest delivered-fraction window.
const MODE_DAMPING: f64 = 0.2;

/// `opts`, its calibration's longest delivered-fraction window, where not given, the
/// default bound on the time to detect a total failure from the first mode at `first_hz`
/// ([`monitoring::sensitivity::default_max_detection_time`]: 20 periods; none without a
/// mode): what `fdi design` gives its detectors, for `synthesize --calibrate` and Python's
/// `synthesize` too.
fn with_longest_window(opts: &DetectorOptions, first_hz: Option<f64>) -> DetectorOptions {
    let mut opts = opts.clone();
    if opts.calibration.longest_window.is_none() {
        opts.calibration.longest_window =
            first_hz.map(|f| monitoring::sensitivity::default_max_detection_time(Some(f)));
    }
    opts
}

fn monitored(det: &Detector, healthy: &Healthy<'_>) -> Result<Monitored, MonitorError> {
    monitored_with(det, healthy, None, &GridCache::new())
}

/// `healthy` monitored with `det`, following the drift with `drift` on the grid `grids`
/// keeps (shared by the calibration's records: the same numbers, fewer syntheses).
fn monitored_with(
    det: &Detector,
    healthy: &Healthy<'_>,
    drift: Option<DriftOptions>,
    grids: &GridCache,
) -> Result<Monitored, MonitorError> {
    match *healthy {
        Healthy::Record(rec, dt) => {
            monitoring::monitor::monitor_record_with_cached(det, rec, dt, drift, grids)
        }
        Healthy::Arrays { outputs, inputs } => monitoring::monitor::monitor_with_cached(
            det,
            Time::Uniform {
                t0: 0.0,
                dt: det.record_dt(),
            },
            outputs,
            inputs,
            drift,
            grids,
        ),
    }
}

/// A tracked run from the end of its first search on: before it the residuals are those of
/// the detectors as identified, not of the scale found (on a calibration record of another
/// scale they are the mismatch, which would raise the thresholds for good). Where the search
/// took most of the run (the Section III system's 400 rows of a 50 s record), the search's
/// rows as its decisions saw them, filtered again at the scale found
/// ([`Monitored::first_search`]), take their place instead, when it holds every one of them;
/// the banks' residuals are taken from the search's end on (at least a tenth of the run).
/// The search's rows are not taken on longer runs: the Meloland overpass's first 4 s are the
/// quiet before the strong motion, searched loosely, and with them in its calibration
/// `fdi design` refused the site (a total loss of the embankment input unseen in 5 s).
fn from_acquisition(det: &Detector, mut m: Monitored) -> Monitored {
    let Some(t0) = m
        .structure
        .as_ref()
        .and_then(|s| s.series.first())
        .map(|p| p.t)
    else {
        return m;
    };
    let k = m.time.partition_point(|&t| t < t0);
    // A search over most of the run: its rows as decided rather than too few rows, where
    // they are every row up to its end (the row that ended it included; the search's rows
    // are no later than it, so as many matches are all of them). Else at least a tenth of
    // the run, some of the search's as first filtered.
    let upto = m.time.partition_point(|&t| t <= t0);
    let search = m
        .first_search
        .take()
        .filter(|_| 2 * k > m.time.len())
        .map(|f| (f.matched(&m.time), f))
        .filter(|(matched, _)| matched.len() == upto);
    let k = k.min(m.time.len() - m.time.len() / 10);
    let r = m.residuals.len();
    let drained = match search {
        Some((matched, f)) => {
            for (row, j) in matched {
                for i in 0..r {
                    m.residuals[i][row] = f.residuals[j * r + i];
                    m.signatures[i][row] = f.signatures[j * r + i];
                }
            }
            0
        }
        None => k,
    };
    m.time.drain(..drained);
    for series in m.residuals.iter_mut().chain(m.signatures.iter_mut()) {
        series.drain(..drained.min(series.len()));
    }
    // Each bank's residuals start at its own horizon: the same sample, their own index.
    let sample = det.horizon + k;
    for (bank, res) in det.sensor_banks.iter().zip(m.bank_residuals.iter_mut()) {
        let kb = sample.saturating_sub(bank.detector.horizon);
        for series in res.iter_mut() {
            series.drain(..kb.min(series.len()));
        }
    }
    m
}

/// The healthy range of the frequency scale: the scales tracked over the healthy records
/// (after each one's first search) and the scales `also` known healthy, widened by
/// [`MIN_HEALTHY_HALF_WIDTH`] on each side; the median is the records'.
fn healthy_scale(runs: &[Monitored], also: &[f64]) -> Option<HealthyScale> {
    let mut scales: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.structure.as_ref())
        .flat_map(|s| s.series.iter().map(|p| p.scale))
        .collect();
    if scales.is_empty() {
        return None;
    }
    scales.sort_by(f64::total_cmp);
    let median = scales[scales.len() / 2];
    let known = also.iter().copied().filter(|s| s.is_finite());
    let lo = known.clone().fold(scales[0], f64::min);
    let hi = known.fold(scales[scales.len() - 1], f64::max);
    Some(HealthyScale {
        median,
        low: lo - MIN_HEALTHY_HALF_WIDTH,
        high: hi + MIN_HEALTHY_HALF_WIDTH,
    })
}

/// The checks, with the contrast when measured; refuses on an error when strict.
fn finish(
    mut built: Built,
    contrast: Option<Vec<f64>>,
    opts: &DetectorOptions,
) -> Result<Built, BuildError> {
    let problems = imatrix::check::check(
        &built.detector,
        contrast.as_deref().map(|c| (c, opts.min_contrast)),
    );
    built.contrast = contrast;
    if opts.strict && problems.iter().any(|p| p.severity == Severity::Error) {
        return Err(BuildError::Refused {
            problems,
            built: Box::new(built),
        });
    }
    built.warnings = problems;
    Ok(built)
}
