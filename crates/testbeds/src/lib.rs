//! The paper's test beds, as models and simulated records.
//!
//! - [`smd`]: the three-mass spring-mass-damper system of Section III (method.md section 4)
//!   and the failure profile of Fig. 2.
//! - [`truss`]: the cantilevered eight-bay truss of Section IV (method.md section 7).
//! - [`faults`]: failure intervals and what a failed actuator does.
//! - [`signals`]: seeded random commanded inputs and measurement noise.
//! - [`random`]: seeded random systems for tests and benchmarks.
//!
//! ```
//! use testbeds::{record_length, smd};
//!
//! let model = smd::model(smd::Output::Displacement);
//! let rec = smd::simulate(&model, &smd::SimOptions { seconds: 20.0, seed: 3, ..Default::default() });
//! assert_eq!(rec.t.len(), record_length(20.0, smd::DT)?);
//! assert_eq!((rec.commanded.len(), rec.outputs.len()), (3, 3));
//! // A healthy record: what the structure received is what was commanded.
//! assert_eq!(rec.applied, rec.commanded);
//! # Ok::<(), testbeds::LengthError>(())
//! ```
#![deny(missing_docs)]

pub mod faults;
pub mod random;
pub mod sensors;
pub mod signals;
pub mod smd;
pub mod truss;

/// The longest record the test beds simulate, in samples: `2 x 10^7` (5.5 hours at 1 kHz;
/// about 1 GB for the truss's six channels and its time column).
pub const MAX_SAMPLES: usize = 20_000_000;

/// Why a record length cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LengthError {
    /// Not a positive finite number of seconds.
    #[error("record length {0} s is not a positive number of seconds")]
    NotPositive(f64),
    /// More samples than [`MAX_SAMPLES`].
    #[error("record length {seconds} s at dt = {dt} s is {samples:.3e} samples, above the limit of {MAX_SAMPLES} (at most {max_seconds} s)")]
    TooLong {
        /// Seconds asked for.
        seconds: f64,
        /// Sample time.
        dt: f64,
        /// Samples it would take.
        samples: f64,
        /// The longest length within the limit, s.
        max_seconds: f64,
    },
}

/// The largest noise fraction a simulation takes: noise 1000 times the signal.
pub const MAX_NOISE: f64 = 1e3;

/// A noise fraction (of a channel's RMS) checked: finite, from 0 to [`MAX_NOISE`]; the error
/// names the setting `name`.
pub fn noise_fraction(name: &str, v: f64) -> Result<f64, String> {
    if !(v.is_finite() && (0.0..=MAX_NOISE).contains(&v)) {
        let shown = if v.abs() < 1e6 {
            v.to_string()
        } else {
            format!("{v:e}")
        };
        return Err(format!(
            "{name} {shown} must be a fraction from 0 to {MAX_NOISE} of the channel's RMS (0.01 is 1%)"
        ));
    }
    Ok(v)
}

/// The number of samples, `round(seconds / dt) + 1` (`t = 0` to `seconds`), of a simulated
/// record, checked against [`MAX_SAMPLES`]. Every `simulate` of this crate takes its length
/// this way; call it first on lengths that come from users.
pub fn record_length(seconds: f64, dt: f64) -> Result<usize, LengthError> {
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(LengthError::NotPositive(seconds));
    }
    let samples = (seconds / dt).round() + 1.0;
    if samples.is_nan() || samples > MAX_SAMPLES as f64 {
        return Err(LengthError::TooLong {
            seconds,
            dt,
            samples,
            max_seconds: (MAX_SAMPLES - 1) as f64 * dt,
        });
    }
    Ok(samples as usize)
}
