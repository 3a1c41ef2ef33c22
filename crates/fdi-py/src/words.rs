//! The use cases' typed results and problems in Python's words: keywords and functions, never
//! a command-line flag.

use crate::arrays::{self, error};
use imatrix::check::{Kind, Problem, Severity};
use pyo3::prelude::*;
use usecases::detector::{Banks, BuildError};

/// The advice for a problem of the detector checks, with the keywords to change.
pub fn advice(kind: &Kind) -> &'static str {
    match *kind {
        Kind::NonFinite => {
            "identify the model with a smaller order= or a larger observer_order= (fdi.identify)"
        }
        Kind::Eq9 {
            contrast_measured: true,
            ..
        } => "a likely cause of its low contrast (a longer horizon=, or a model of lower order)",
        Kind::Eq9 { .. } => {
            "calibrate on healthy records (Detector.calibrate) to measure whether it matters, or use fdi.design"
        }
        Kind::NoiseGain { limit, .. } if limit >= imatrix::check::NOISE_GAIN_ERROR => {
            "the model's order is too high for its data (a smaller order= or a larger observer_order= in fdi.identify), or use fdi.design"
        }
        Kind::NoiseGain {
            contrast_measured: true,
            ..
        } => "a likely cause of its low contrast",
        Kind::NoiseGain { .. } => {
            "calibrate on healthy records (Detector.calibrate) to see whether a failure still stands out, or use fdi.design"
        }
        Kind::LowContrast { .. } => {
            "use fdi.design to search the identification settings, or lower the bar with min_contrast="
        }
    }
}

/// A problem with its advice.
pub fn problem(p: &Problem) -> String {
    format!("{}; {}", p.message, advice(&p.kind))
}

/// Warns (`FdiWarning`) of every problem that did not refuse the detector.
pub fn warnings(py: Python<'_>, problems: &[Problem]) -> PyResult<()> {
    for p in problems.iter().filter(|p| p.severity == Severity::Warning) {
        arrays::warn(py, &problem(p))?;
    }
    Ok(())
}

/// Warns when sensor banks were asked for and the sensors do not allow them.
pub fn banks(py: Python<'_>, banks: &Banks) -> PyResult<()> {
    if let Banks::TooFewSensors { outputs, inputs } = *banks {
        arrays::warn(
            py,
            &format!("{outputs} outputs for {inputs} inputs: no sensor banks, so sensor faults cannot be told apart from actuator faults (that needs at least one more sensor than actuators)"),
        )?;
    }
    Ok(())
}

/// A build error as an `FdiError`: for a refusal, every error-level problem with its advice.
pub fn build_error(err: BuildError) -> PyErr {
    match err {
        BuildError::Refused { problems, .. } => {
            error(imatrix::check::refusal_text(&problems, advice))
        }
        BuildError::Synthesis(e) => {
            error(format!("synthesizing detectors: {}", arrays::report(&e)))
        }
        other => error(arrays::report(&other)),
    }
}

/// An unstable identified model, with the keyword that usually helps.
pub fn instability(unstable: &sysid::Instability) -> String {
    let remedy = match unstable.remedy {
        sysid::Remedy::OtherOrder => "another order= usually drops them",
        sysid::Remedy::ResampleOrOtherInputs => {
            "resample= to a rate nearer the modes, or other inputs"
        }
    };
    let sep = match unstable.remedy {
        sysid::Remedy::OtherOrder => ": ",
        sysid::Remedy::ResampleOrOtherInputs => "; ",
    };
    format!("{}{sep}{remedy}", unstable.message)
}
