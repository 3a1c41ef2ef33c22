//! The detector: the detection equations with their calibration, sensor banks and design,
//! and its file (JSON): reading, writing and validation.
//!
//! The file format is documented in `docs/file-formats.md`.

use crate::calibration::Calibration;
use imatrix::Equations;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The most memory a detector's monitor state may take (1 GiB).
pub const MAX_MONITOR_BYTES: u64 = 1 << 30;

/// The detector-file format version this crate reads and writes.
pub const DETECTOR_FILE_VERSION: u64 = 1;

/// A detector: the detection equations of every actuator ([`imatrix::Equations`]) with their
/// calibration, their sensor banks and how they were designed; the content of the detector
/// file. It reads as its equations (`det.horizon`, `det.inputs`, and `&det` where a
/// `&Equations` is asked for).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detector {
    /// The detection equations.
    #[serde(flatten)]
    pub equations: Equations,
    /// Thresholds calibrated on healthy records, if any (see [`crate::alarm`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
    /// How `fdi design` chose the settings, if it made the detector.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<DesignSettings>,
    /// The leave-one-sensor-out banks ([`imatrix::banks`]): one per sensor, in output order,
    /// or none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensor_banks: Vec<SensorBank>,
    /// The model in modal form, for following the structure's drift ([`crate::drift`]);
    /// none in detector files written before it, or for a model without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drift: Option<crate::drift::DriftModel>,
    /// Each channel's healthy mean, removed from every record monitored
    /// ([`lti::offsets`], [`crate::offsets`]); none in detector files written before it, or
    /// for a detector about zero.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "files::operating_point::optional"
    )]
    pub operating_point: Option<lti::offsets::OperatingPoint>,
    /// The records' own rate, when the detector works at a lower one: monitoring low-passes
    /// and decimates them on the fly ([`lti::resample::Decimator`]); none for a detector at
    /// its records' rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resample: Option<Resample>,
}

/// How a detector's records are decimated to its rate: `factor` samples of the records (at
/// `record_dt`) per sample of the detector (at `dt = factor * record_dt`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Resample {
    /// Decimation factor `k >= 2`.
    pub factor: usize,
    /// The records' sample time, s.
    pub record_dt: f64,
}

/// The largest decimation factor a detector may ask for (its filter keeps `2 (40 k + 1)`
/// samples per channel).
pub const MAX_RESAMPLE_FACTOR: usize = 1000;

impl Resample {
    /// What a model file says about the rate it was identified at (`"resample"`, written by
    /// `fdi identify --resample` and `fdi design`), if it is of this shape.
    pub fn of_model_file(file: &files::model_file::ModelFile) -> Option<Self> {
        let r: Self = serde_json::from_value(file.extra.get("resample")?.clone()).ok()?;
        r.check(file.model.dt()).ok().map(|_| r)
    }

    fn check(&self, dt: f64) -> Result<(), String> {
        if !(2..=MAX_RESAMPLE_FACTOR).contains(&self.factor) {
            return Err(format!(
                "resample: factor {} is outside 2..={MAX_RESAMPLE_FACTOR}",
                self.factor
            ));
        }
        let k = self.factor as f64;
        if !(self.record_dt.is_finite()
            && self.record_dt > 0.0
            && (self.record_dt * k - dt).abs() <= 1e-9 * dt)
        {
            return Err(format!(
                "resample: record_dt {} s times factor {} is not the sample time {dt} s",
                self.record_dt, self.factor
            ));
        }
        Ok(())
    }
}

/// The detectors of the model without one sensor, as the detector file keeps them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorBank {
    /// The sensor (output name) left out.
    pub sensor: String,
    /// The detectors of the model without it (its own horizon and calibration).
    pub detector: Detector,
}

impl From<imatrix::banks::Bank> for SensorBank {
    fn from(bank: imatrix::banks::Bank) -> Self {
        Self {
            sensor: bank.sensor,
            detector: bank.equations.into(),
        }
    }
}

impl From<Equations> for Detector {
    /// The equations alone: no calibration, banks or design.
    fn from(equations: Equations) -> Self {
        Self {
            equations,
            calibration: None,
            design: None,
            sensor_banks: Vec::new(),
            drift: None,
            operating_point: None,
            resample: None,
        }
    }
}

impl Detector {
    /// The sample time of the records it monitors: its own, or its records' when it
    /// decimates them ([`Detector::resample`]).
    pub fn record_dt(&self) -> f64 {
        self.resample.map_or(self.dt, |r| r.record_dt)
    }

    /// The detector as the tracking monitor decides with: its calibration (and its banks')
    /// replaced by the one learnt with the drift tracked ([`crate::drift::TrackedCalibration`]),
    /// when it has one; otherwise a copy of itself.
    pub fn tracking(&self) -> Detector {
        let mut det = self.clone();
        if let Some(tc) = self.drift.as_ref().and_then(|d| d.calibration.as_ref()) {
            det.calibration = Some(tc.calibration.clone());
            for (b, c) in det.sensor_banks.iter_mut().zip(&tc.sensor_banks) {
                b.detector.calibration = Some(c.clone());
            }
        }
        det
    }

    /// Each sensor bank as the drift grid takes it ([`crate::drift::Grid::new`]): the output
    /// it leaves out and its equations, in bank order. The error names a bank whose sensor is
    /// not one of the outputs.
    pub fn bank_equations(&self) -> Result<Vec<(usize, &Equations)>, String> {
        self.sensor_banks
            .iter()
            .map(|b| {
                self.outputs
                    .iter()
                    .position(|o| *o == b.sensor)
                    .map(|s| (s, &b.detector.equations))
                    .ok_or_else(|| format!("sensor bank {:?} is not an output", b.sensor))
            })
            .collect()
    }
}

impl std::ops::Deref for Detector {
    type Target = Equations;
    fn deref(&self) -> &Equations {
        &self.equations
    }
}

impl std::ops::DerefMut for Detector {
    fn deref_mut(&mut self) -> &mut Equations {
        &mut self.equations
    }
}

/// The settings `fdi design` chose and what it measured, stored in the detector file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignSettings {
    /// OKID observer order `l`.
    pub observer_order: usize,
    /// Model order `n`.
    pub order: usize,
    /// Hankel block rows.
    pub alpha: usize,
    /// Hankel block columns.
    pub beta: usize,
    /// Horizon `p` (also in [`imatrix::Equations::horizon`]).
    pub horizon: usize,
    /// Per actuator, `RMS(s_i) / RMS(e_i)` on the held-out healthy data: the residual RMS a
    /// total failure would show over the healthy residual RMS (method.md section 8).
    pub contrast: Vec<f64>,
    /// The data the model was identified from, e.g. `record 1` or `record 1, samples 0..30000`.
    pub identified_on: String,
    /// The held-out healthy data the candidates were scored and the thresholds calibrated on.
    pub scored_on: String,
    /// Candidates scored.
    pub candidates: usize,
    /// Why this one won.
    pub reason: String,
    /// Each output of the records' coherence with the inputs (the share of its energy they
    /// explain), the detector's own outputs and those dropped; empty in files written before.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub coherence: Vec<files::coherence::ChannelCoherence>,
    /// The outputs given that the detector does not use (weak channels).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dropped_outputs: Vec<String>,
    /// Why these outputs: which sets were tried and what each scored.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outputs_reason: Option<String>,
    /// The held-out records' frequency scale against the identification records' (every
    /// natural frequency times it), estimated before the candidates were scored; beyond
    /// 0.1% from 1 the candidates were scored at it (the detector stays the identified
    /// structure's, calibrated with the drift tracked to the held-out records). `None`
    /// in files written before, and where it could not be estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_out_scale: Option<f64>,
}

/// Why a detector file cannot be read or written.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DetectorFileError {
    /// The file could not be opened, read or written.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a detector file.
    #[error("{path}: not a valid detector file: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The file is a detector file of an unknown version.
    #[error("{path}: detector-file version {found} is not supported (this fdi reads version {DETECTOR_FILE_VERSION}); synthesize it again")]
    Version {
        /// The file.
        path: PathBuf,
        /// The version found.
        found: serde_json::Value,
    },
    /// The equations are inconsistent (wrong lengths, non-finite numbers).
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

#[derive(Serialize, Deserialize)]
struct FileForm {
    format: String,
    version: serde_json::Value,
    #[serde(flatten)]
    detector: Detector,
}

const FORMAT: &str = "fdi-detector";

impl Detector {
    /// Checks the shapes and values of the equations, the calibration and the banks; returns a
    /// message for the first problem.
    pub fn validate(&self) -> Result<(), String> {
        self.equations.validate()?;
        if let Some(r) = &self.resample {
            r.check(self.dt)?;
        }
        if let Some(op) = &self.operating_point {
            if !op.fits(self.inputs.len(), self.outputs.len()) {
                return Err(format!(
                    "operating_point: one finite mean and RMS per input ({}) and per output ({}) is expected",
                    self.inputs.len(),
                    self.outputs.len()
                ));
            }
        }
        if let Some(d) = &self.drift {
            d.validate(&self.equations)?;
            if let Some(tc) = &d.calibration {
                if tc.sensor_banks.len() != self.sensor_banks.len() && !tc.sensor_banks.is_empty() {
                    return Err(format!(
                        "drift: {} bank calibrations for {} sensor banks",
                        tc.sensor_banks.len(),
                        self.sensor_banks.len()
                    ));
                }
                let mut view = self.tracking();
                view.drift = None;
                view.validate()
                    .map_err(|e| format!("drift: calibration: {e}"))?;
            }
        }
        let (p, q) = (self.horizon, self.outputs.len());
        if let Some(cal) = &self.calibration {
            let names: Vec<&String> = cal.actuators.iter().map(|a| &a.name).collect();
            if names != self.inputs.iter().collect::<Vec<_>>() {
                return Err(
                    "calibration: one entry per input, in the order of inputs, is expected".into(),
                );
            }
            for (field, v) in [("window", cal.window), ("hold", cal.hold)] {
                if !(1..=crate::stats::MAX_WINDOW).contains(&v) {
                    return Err(format!(
                        "calibration: {field} = {v} samples is outside 1..={} (the limit of the alarm statistic's memory)",
                        crate::stats::MAX_WINDOW
                    ));
                }
            }
            if let Some(d) = &cal.delivered {
                d.validate(&self.inputs)?;
            }
            if let Some(h) = &cal.health {
                h.validate(self.outputs.len())?;
            }
            // What the monitor keeps per actuator: the energy window (8 bytes a sample) and
            // the delivered-fraction history (24 bytes a sample).
            let wmax = cal.delivered.as_ref().map_or(0, |d| d.longest());
            let hold_df = cal.delivered.as_ref().map_or(0, |d| d.hold);
            let history = if cal.delivered.is_some() {
                2 * wmax as u128 + (hold_df + cal.hold + p) as u128 + 3
            } else {
                0
            };
            let bytes = self.inputs.len() as u128 * (8 * cal.window as u128 + 24 * history);
            if bytes > MAX_MONITOR_BYTES as u128 {
                return Err(format!(
                    "calibration: its windows need {bytes} bytes of monitor state, above the limit of {MAX_MONITOR_BYTES} (shorter windows or holds)"
                ));
            }
            if !(cal.release > 0.0 && cal.release <= 1.0) {
                return Err(format!(
                    "calibration: release = {} must be in (0, 1]",
                    cal.release
                ));
            }
            if cal
                .actuators
                .iter()
                .any(|a| !(a.threshold.is_finite() && a.threshold > 0.0))
            {
                return Err("calibration: every threshold must be a positive number".into());
            }
        }
        if !self.sensor_banks.is_empty() {
            if self.sensor_banks.len() != q {
                return Err(format!(
                    "{} sensor banks for {q} outputs (one per sensor, or none)",
                    self.sensor_banks.len()
                ));
            }
            for (s, bank) in self.sensor_banks.iter().enumerate() {
                let expected: Vec<&String> = self
                    .outputs
                    .iter()
                    .filter(|o| **o != self.outputs[s])
                    .collect();
                let ok = bank.sensor == self.outputs[s]
                    && bank.detector.inputs == self.inputs
                    && bank.detector.outputs.iter().collect::<Vec<_>>() == expected
                    && bank.detector.dt == self.dt
                    && bank.detector.sensor_banks.is_empty();
                if !ok {
                    return Err(format!(
                        "sensor bank {s} ({:?}) does not match the detector: it must leave out output {:?}, keep the other outputs and every input in order, and share dt",
                        bank.sensor, self.outputs[s]
                    ));
                }
                bank.detector
                    .validate()
                    .map_err(|e| format!("sensor bank {:?}: {e}", bank.sensor))?;
            }
        }
        Ok(())
    }

    /// Parses a detector file; `path` names it in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, DetectorFileError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| DetectorFileError::Json {
                path: path.to_owned(),
                message: match text.lines().next() {
                    // A data record given where the detector was expected.
                    Some(first) if first.contains(',') && !first.trim_start().starts_with('{') => {
                        format!("it is not JSON and its first line looks like the header of a CSV record ({e})")
                    }
                    _ => e.to_string(),
                },
            })?;
        if value.get("format").and_then(|f| f.as_str()) != Some(FORMAT) {
            return Err(DetectorFileError::Json {
                path: path.to_owned(),
                message: format!("no \"format\": \"{FORMAT}\" field"),
            });
        }
        let version = value
            .get("version")
            .cloned()
            .unwrap_or(serde_json::Value::Null);
        if version.as_u64() != Some(DETECTOR_FILE_VERSION) {
            return Err(DetectorFileError::Version {
                path: path.to_owned(),
                found: version,
            });
        }
        let form: FileForm =
            serde_json::from_value(value).map_err(|e| DetectorFileError::Json {
                path: path.to_owned(),
                message: e.to_string(),
            })?;
        form.detector
            .validate()
            .map_err(|message| DetectorFileError::Invalid {
                path: path.to_owned(),
                message,
            })?;
        Ok(form.detector)
    }

    /// Reads a detector file.
    pub fn read(path: &Path) -> Result<Self, DetectorFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| DetectorFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_json(&text, path)
    }

    /// The file's JSON text.
    pub fn to_json(&self) -> String {
        let form = FileForm {
            format: FORMAT.into(),
            version: DETECTOR_FILE_VERSION.into(),
            detector: self.clone(),
        };
        // Plain data with finite numbers: serialisation cannot fail.
        serde_json::to_string_pretty(&form).unwrap_or_default() + "\n"
    }

    /// Writes the file atomically.
    pub fn write(&self, path: &Path) -> Result<(), DetectorFileError> {
        files::atomic::write_string(path, &self.to_json()).map_err(|source| DetectorFileError::Io {
            path: path.to_owned(),
            source,
        })
    }
}
