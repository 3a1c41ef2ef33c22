//! Monitoring with interaction-matrix detectors (Koh et al. 2005; method.md sections 4-9).
//!
//! The detection equations ([`imatrix::Equations`]) turn records into residuals; this crate
//! turns residuals into decisions and keeps what a detector knows besides its equations:
//!
//! - [`Detector`] is the detector file: equations, calibration, sensor banks and design
//!   settings, read, written and validated as one.
//! - [`calibration`] is what healthy records teach (thresholds, delivered-fraction windows,
//!   sensor-check limits); [`healthy`] computes it, with the contrast (method.md section 8).
//! - [`alarm`] is the energy test (windowed RMS, chi-square thresholds, hysteresis),
//!   [`delivered`] the delivered-fraction test, [`health`] the model-free sensor checks,
//!   [`isolation`] the decision over the sensor banks, [`drift`] the tracked frequency scale
//!   and [`local_change`] the structure verdict it cannot follow; [`changes`] is what they
//!   decide.
//! - [`monitor`] drives them, sample by sample ([`monitor::Monitor`]) or over whole arrays
//!   ([`monitor::monitor`]), with the same checks and results, and writes the events.
//!
//! Module imports run one way: `stats` and `changes` at the bottom; `delivered` and `health`
//! on them; `calibration` on those; `alarm`, `isolation` and the detector file on
//! `calibration`; the decisions and the monitor on top.
#![deny(missing_docs)]

pub mod alarm;
pub mod calibration;
pub mod changes;
mod decision;
pub mod delivered;
mod detector;
pub mod drift;
pub mod health;
pub mod healthy;
pub mod isolation;
pub mod local_change;
pub mod monitor;
pub mod offsets;
pub mod output_error;
mod pipeline;
mod segment;
pub mod sensitivity;
pub mod stats;

pub use detector::{
    DesignSettings, Detector, DetectorFileError, Resample, SensorBank, DETECTOR_FILE_VERSION,
    MAX_MONITOR_BYTES, MAX_RESAMPLE_FACTOR,
};
