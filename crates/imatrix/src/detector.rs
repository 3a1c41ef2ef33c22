//! The detector: one detection equation per actuator, and its file (JSON).
//!
//! The file format is documented in `docs/file-formats.md`.

use crate::Variant;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The shortest sample time a detector may have, s.
pub const MIN_DT: f64 = 1e-12;
/// The longest sample time a detector may have, s.
pub const MAX_DT: f64 = 1e9;

/// The most memory a detector's monitor state may take (1 GiB).
pub const MAX_MONITOR_BYTES: u64 = 1 << 30;

/// The detector-file format version this crate reads and writes.
pub const DETECTOR_FILE_VERSION: u64 = 1;

/// Detection equations for every actuator of a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detector {
    /// Sample time the equations were built for, seconds.
    pub dt: f64,
    /// Which equations (Eq. 20 or Eq. 28).
    pub variant: Variant,
    /// Horizon `p`.
    pub horizon: usize,
    /// Number of states of the model they were built from.
    pub states: usize,
    /// Input channel names (the commanded inputs), in model order.
    pub inputs: Vec<String>,
    /// Output channel names, in model order: `a_m` has one entry per output.
    pub outputs: Vec<String>,
    /// The singular-value cut-off used.
    pub rel_tol: f64,
    /// One equation per input, in the order of `inputs`.
    pub actuators: Vec<ActuatorEquation>,
    /// Thresholds calibrated on healthy records, if any (see [`crate::alarm`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<crate::alarm::Calibration>,
    /// How `fdi design` chose the settings, if it made the detector.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<DesignSettings>,
    /// The leave-one-sensor-out banks ([`crate::banks`]): one per sensor, in output order,
    /// or none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensor_banks: Vec<crate::banks::SensorBank>,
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
    /// Horizon `p` (also in [`Detector::horizon`]).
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
}

/// The detection equation of one actuator (Eq. 20, with `b_0` of Eq. 28):
/// `e(k) = sum_m a[m] . y(k - m) + sum_m b[m] ubar(k - m)`, `m = 0..p`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActuatorEquation {
    /// The actuator's input channel name.
    pub name: String,
    /// `N_i` (unit length, one entry per output), Eq. 14.
    pub n: Vec<f64>,
    /// `a_0 .. a_p`, each one entry per output.
    pub a: Vec<Vec<f64>>,
    /// `b_0 .. b_p` (`b_0 = 0` for displacement output).
    pub b: Vec<f64>,
    /// How the equation came out.
    pub diagnostics: Diagnostics,
}

/// What the synthesis of one equation reports beside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diagnostics {
    /// `||CM_i G - R||_F / ||R||_F`: how well Eq. 9 holds (about `1e-14` for an exact model
    /// with a well-posed system).
    pub eq9_residual: f64,
    /// Singular values kept in the minimum-norm solve.
    pub rank: usize,
    /// Unknowns per row of `CM_i` (`p q`).
    pub unknowns: usize,
    /// Equations per row (`n + (r-1) m_u`).
    pub equations: usize,
    /// Absolute singular-value cut-off used.
    pub cutoff: f64,
    /// All singular values of the interaction system, largest first.
    pub singular_values: Vec<f64>,
    /// `|N_i' C B_i|` (displacement) or `|N_i' D_i|` (acceleration): the gain from the
    /// actuator's own error to its residual, one step (or no step) later.
    pub gain: f64,
    /// `||D||_F` of a model synthesized with the displacement variant (its `D` is ignored).
    #[serde(default)]
    pub ignored_direct_term: f64,
    /// Sensor-noise amplification `||a||_2 ||Y_s^i|| / gain` (`Y_s^i` = `C B_i` or `D_i`):
    /// white noise of one size on every sensor reaches the residual this many times more
    /// strongly than through a sensor aligned with the actuator's own influence. 1 at best
    /// (`a = [N_i', 0, ...]`, `N_i` along it); in the thousands the detector mostly passes
    /// noise (see [`crate::check`]).
    #[serde(default)]
    pub noise_gain: f64,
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
    /// Checks the shapes and values of the equations; returns a message for the first problem.
    pub fn validate(&self) -> Result<(), String> {
        let (p, q) = (self.horizon, self.outputs.len());
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(format!(
                "dt = {} is not a positive number of seconds",
                self.dt
            ));
        }
        if !(MIN_DT..=MAX_DT).contains(&self.dt) {
            return Err(format!(
                "dt = {} s is outside {MIN_DT:e}..={MAX_DT:e} s (time stamps k dt must stay exact to a part in 10^12)",
                self.dt
            ));
        }
        if p == 0 {
            return Err("horizon 0: a detection equation needs p >= 1".into());
        }
        // p + 1 coefficients per equation: the file must hold them, so a horizon that the
        // coefficients do not match is refused below; this only guards the arithmetic.
        let Some(len) = p.checked_add(1) else {
            return Err(format!("horizon {p} is larger than any record could hold"));
        };
        if q == 0 || self.inputs.is_empty() {
            return Err("a detector needs at least one input and one output channel".into());
        }
        if self.actuators.len() != self.inputs.len() {
            return Err(format!(
                "{} actuator equations for {} inputs",
                self.actuators.len(),
                self.inputs.len()
            ));
        }
        for (names, kind) in [(&self.inputs, "input"), (&self.outputs, "output")] {
            for (k, nm) in names.iter().enumerate() {
                if nm.is_empty() || names[..k].contains(nm) {
                    return Err(format!("{kind} name {nm:?} is empty or duplicated"));
                }
            }
        }
        if let Some(cal) = &self.calibration {
            let names: Vec<&String> = cal.actuators.iter().map(|a| &a.name).collect();
            if names != self.inputs.iter().collect::<Vec<_>>() {
                return Err(
                    "calibration: one entry per input, in the order of inputs, is expected".into(),
                );
            }
            for (field, v) in [("window", cal.window), ("hold", cal.hold)] {
                if !(1..=crate::alarm::MAX_WINDOW).contains(&v) {
                    return Err(format!(
                        "calibration: {field} = {v} samples is outside 1..={} (the limit of the alarm statistic's memory)",
                        crate::alarm::MAX_WINDOW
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
        for (eq, input) in self.actuators.iter().zip(&self.inputs) {
            if &eq.name != input {
                return Err(format!(
                    "actuator equation {:?} is listed where input {input:?} is expected",
                    eq.name
                ));
            }
            if eq.a.len() != len || eq.b.len() != len {
                return Err(format!(
                    "actuator {:?}: expected {len} coefficients a_0..a_p and b_0..b_p (horizon p = {p}), found {} and {}",
                    eq.name,
                    eq.a.len(),
                    eq.b.len()
                ));
            }
            if eq.n.len() != q {
                return Err(format!(
                    "actuator {:?}: n has {} entries, expected {q}",
                    eq.name,
                    eq.n.len()
                ));
            }
            for (m, am) in eq.a.iter().enumerate() {
                if am.len() != q {
                    return Err(format!(
                        "actuator {:?}: a_{m} has {} entries, expected one per output ({q})",
                        eq.name,
                        am.len()
                    ));
                }
            }
            let finite =
                eq.a.iter()
                    .flatten()
                    .chain(&eq.b)
                    .chain(&eq.n)
                    .all(|v| v.is_finite());
            if !finite {
                return Err(format!(
                    "actuator {:?}: a coefficient is not finite",
                    eq.name
                ));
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
        lti::atomic::write_string(path, &self.to_json()).map_err(|source| DetectorFileError::Io {
            path: path.to_owned(),
            source,
        })
    }
}
