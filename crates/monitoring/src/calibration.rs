//! What calibration on healthy records stores in the detector file: the energy test's
//! thresholds ([`crate::alarm::calibrate`]), the delivered-fraction test's
//! ([`crate::delivered::calibrate`]) and the sensor checks' limits ([`crate::health`]).

use crate::delivered::DeliveredCalibration;
use crate::health::HealthLimits;
use crate::stats::MAX_WINDOW;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Settings of [`crate::alarm::calibrate`] and [`crate::healthy::calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationParams {
    /// Window `W` of the RMS statistic, samples. Default 32.
    pub window: usize,
    /// Target false alarms per hour of monitoring. Default 0.1.
    pub false_alarm_rate: f64,
    /// Samples the statistic must stay below the release level to end an alarm; `None`:
    /// the window.
    pub hold: Option<usize>,
    /// Release level as a fraction of the threshold. Default 0.7.
    pub release: f64,
    /// The delivered-fraction test's longest window, seconds: past its 0.1, 0.5 and 1 s,
    /// those of 2, 5, 10, 20, 50 s ... up to this, while the shorter cannot see a 50% loss
    /// and where the healthy records hold five ([`crate::delivered::calibrate`]). `None`:
    /// 1 s. Design sets it to its bound on the time to detect a total failure, and the
    /// detector builder (`synthesize --calibrate`) to 20 periods of the model's first mode.
    pub longest_window: Option<f64>,
}

impl Default for CalibrationParams {
    fn default() -> Self {
        Self {
            window: 32,
            false_alarm_rate: 0.1,
            hold: None,
            release: 0.7,
            longest_window: None,
        }
    }
}

/// Thresholds and healthy levels, stored in the detector file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The statistic: `windowed_rms`.
    pub statistic: String,
    /// Window, samples.
    pub window: usize,
    /// Hold, samples.
    pub hold: usize,
    /// Release level, fraction of the threshold.
    pub release: f64,
    /// Target false alarms per hour.
    pub false_alarm_rate_per_hour: f64,
    /// Healthy samples the calibration saw (per actuator).
    pub samples: usize,
    /// One entry per actuator, in the detector's order.
    pub actuators: Vec<ActuatorCalibration>,
    /// The delivered-fraction test ([`crate::delivered`]), if calibrated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delivered: Option<DeliveredCalibration>,
    /// The model-free sensor checks' limits ([`crate::health`]), from the healthy records.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub health: Option<HealthLimits>,
}

/// The calibration of one actuator's residual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActuatorCalibration {
    /// Input name.
    pub name: String,
    /// RMS of the residual on the healthy records (residual units).
    pub healthy_rms: f64,
    /// Alarm threshold on the windowed RMS (residual units).
    pub threshold: f64,
    /// Effective degrees of freedom of the windowed mean square.
    pub dof: f64,
    /// Largest windowed RMS on the healthy records.
    pub calibration_max: f64,
    /// The contrast on the healthy records, `RMS(s_i) / RMS(e_i)` ([`crate::healthy::contrast`]):
    /// a total failure raises the residual's RMS to `sqrt(1 + contrast^2)` times the healthy
    /// one. On a sensor bank it says whether the bank can see the actuator at all
    /// ([`ActuatorCalibration::sees_total_failure`]). `None` in files written before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contrast: Option<f64>,
}

impl ActuatorCalibration {
    /// Whether a total failure, at the calibration's excitation, lifts the residual's RMS
    /// to the threshold (`healthy_rms^2 (1 + contrast^2) >= threshold^2`); `true` without a
    /// contrast (older files).
    pub fn sees_total_failure(&self) -> bool {
        self.sees_total_failure_at(1.0)
    }

    /// The same for detectors that amplify sensor noise `factor` times more, their threshold
    /// raised by it (`crate::drift::noise_factors`): the healthy residual `factor` times the
    /// calibrated one and the signature as calibrated, so that a total failure reaches the
    /// raised threshold when `healthy_rms^2 (1 + (contrast / factor)^2) >= threshold^2`.
    pub fn sees_total_failure_at(&self, factor: f64) -> bool {
        let f = if factor.is_finite() && factor > 0.0 {
            factor
        } else {
            1.0
        };
        self.contrast.is_none_or(|c| {
            let c = c / f;
            self.healthy_rms * self.healthy_rms * (1.0 + c * c) >= self.threshold * self.threshold
        })
    }
}

impl CalibrationParams {
    /// Checks the settings (window and hold within `1..=crate::stats::MAX_WINDOW`, a positive false-alarm
    /// rate, a release in `(0, 1]`) before any work.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        let w = self.window;
        if !(1..=MAX_WINDOW).contains(&w) {
            return Err(CalibrationError::BadParameter(format!(
                "window = {w} samples is outside 1..={MAX_WINDOW}"
            )));
        }
        if let Some(hold) = self.hold {
            if !(1..=MAX_WINDOW).contains(&hold) {
                return Err(CalibrationError::BadParameter(format!(
                    "hold = {hold} samples is outside 1..={MAX_WINDOW}"
                )));
            }
        }
        if !(self.false_alarm_rate.is_finite() && self.false_alarm_rate > 0.0) {
            return Err(CalibrationError::BadParameter(format!(
                "false-alarm rate {} must be a positive number per hour",
                self.false_alarm_rate
            )));
        }
        if let Some(t) = self.longest_window {
            if !(t.is_finite() && t > 0.0) {
                return Err(CalibrationError::BadParameter(format!(
                    "longest window {t} s must be a positive number of seconds"
                )));
            }
        }
        if !(self.release > 0.0 && self.release <= 1.0) {
            return Err(CalibrationError::BadParameter(format!(
                "release {} must be in (0, 1]",
                self.release
            )));
        }
        Ok(())
    }
}

/// Why a calibration cannot be made.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum CalibrationError {
    /// Not enough healthy samples.
    #[error("the healthy records give {found} residual samples per actuator; calibration needs at least {needed} (ten windows)")]
    TooShort {
        /// Samples found.
        found: usize,
        /// Samples needed.
        needed: usize,
    },
    /// A parameter is out of range.
    #[error("invalid calibration parameter: {0}")]
    BadParameter(String),
    /// The residual of an actuator is identically zero on the healthy records.
    #[error("the residual of {0:?} is exactly zero on the healthy records (noise-free data): no threshold can be set from it; calibrate on measured records")]
    ZeroResidual(String),
}

#[cfg(test)]
impl Calibration {
    /// For unit tests: the windowed RMS over 4 samples (hold 4, release 0.7) of actuators
    /// `u1..` (`actuators` of them), each with healthy RMS `healthy_rms`, threshold
    /// `threshold` and calibration maximum `max`; no delivered-fraction test or sensor checks.
    pub(crate) fn for_tests(actuators: usize, healthy_rms: f64, threshold: f64, max: f64) -> Self {
        Self {
            statistic: "windowed_rms".into(),
            window: 4,
            hold: 4,
            release: 0.7,
            false_alarm_rate_per_hour: 0.1,
            samples: 0,
            delivered: None,
            health: None,
            actuators: (0..actuators)
                .map(|i| ActuatorCalibration {
                    name: format!("u{}", i + 1),
                    healthy_rms,
                    threshold,
                    dof: 4.0,
                    calibration_max: max,
                    contrast: None,
                })
                .collect(),
        }
    }
}
