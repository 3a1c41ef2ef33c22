//! The use cases' typed results and problems in the command line's words: which flag or
//! command to reach for (the libraries say what is wrong, never which flag changes it).

use imatrix::check::{Kind, Problem};
use usecases::detector::{Banks, BuildError};

/// The advice for a problem of the detector checks, with the flags to change.
pub fn advice(kind: &Kind) -> &'static str {
    match *kind {
        Kind::NonFinite => "identify the model with a smaller order or a larger observer order",
        Kind::Eq9 {
            contrast_measured: true,
            ..
        } => "a likely cause of its low contrast (a longer --horizon, or a model of lower order)",
        Kind::Eq9 { .. } => {
            "calibrate on healthy records (--calibrate) to measure whether it matters, or use `fdi design`"
        }
        Kind::NoiseGain { limit, .. } if limit >= imatrix::check::NOISE_GAIN_ERROR => {
            "the model's order is too high for its data (fewer states, or a larger observer order), or use `fdi design`"
        }
        Kind::NoiseGain {
            contrast_measured: true,
            ..
        } => "a likely cause of its low contrast",
        Kind::NoiseGain { .. } => {
            "calibrate on healthy records (--calibrate) to see whether a failure still stands out, or use `fdi design`"
        }
        Kind::LowContrast { .. } => {
            "use `fdi design` to search the identification settings, or lower the bar with --min-contrast"
        }
    }
}

/// A problem with its advice.
pub fn problem(p: &Problem) -> String {
    format!("{}; {}", p.message, advice(&p.kind))
}

/// Prints the warnings of a built detector.
pub fn warnings(problems: &[Problem]) {
    for p in problems {
        eprintln!("warning: {}", problem(p));
    }
}

/// Says whether the detector has sensor banks, and why not.
pub fn banks(banks: &Banks, inputs: usize) {
    match *banks {
        Banks::Built { count, horizon } => eprintln!(
            "sensor banks: {count} banks of {inputs} detectors, each without one sensor (horizon {horizon}), to tell a failed sensor from a failed actuator"
        ),
        Banks::TooFewSensors { outputs, inputs } => eprintln!(
            "note: {outputs} outputs for {inputs} inputs: sensor faults cannot be told apart from actuator faults (that needs at least one more sensor than actuators)"
        ),
        Banks::Off => {}
    }
}

/// A build error as the command line reports it: what the model came from (a file, or what
/// made it), and for a refusal every error-level problem with its advice.
pub fn build_error(err: BuildError, model: &dyn std::fmt::Display) -> anyhow::Error {
    match err {
        BuildError::Refused { problems, .. } => anyhow::anyhow!(
            "{} (no detector written from {})",
            imatrix::check::refusal_text(&problems, advice),
            model
        ),
        BuildError::Banks(e) => anyhow::Error::new(e).context(format!(
            "synthesizing the sensor banks from {} (--sensor-banks off builds the full detectors only)",
            model
        )),
        BuildError::Synthesis(e) => anyhow::Error::new(e)
            .context(format!("synthesizing detectors from {}", model)),
        BuildError::Calibration(e) => {
            anyhow::Error::new(e).context("calibrating the alarm thresholds")
        }
        BuildError::Healthy { error, .. } => anyhow::Error::new(error),
        other => anyhow::Error::new(other),
    }
}

/// An unstable identified model, with the flag that usually helps.
pub fn instability(unstable: &sysid::Instability) -> String {
    let remedy = match unstable.remedy {
        sysid::Remedy::OtherOrder => "another order (--order) usually drops them",
        sysid::Remedy::ResampleOrOtherInputs => {
            "--resample to a rate nearer the modes, or other inputs"
        }
    };
    let sep = match unstable.remedy {
        sysid::Remedy::OtherOrder => ": ",
        sysid::Remedy::ResampleOrOtherInputs => "; ",
    };
    format!("{}{sep}{remedy}", unstable.message)
}
