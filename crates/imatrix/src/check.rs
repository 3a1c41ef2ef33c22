//! What makes a synthesized detector untrustworthy, found before it is written: the
//! interaction system (Eq. 9) not holding, coefficients that are not finite, sensor noise
//! amplified far beyond the actuator's own signal, and (with healthy data) a contrast too
//! low for a total failure to show.
//!
//! The synthesis itself succeeds whenever the equations can be solved; [`check`] says
//! whether the result deserves trust: non-finite coefficients and a noise gain above
//! [`NOISE_GAIN_ERROR`] are errors, an Eq. 9 residual above [`EQ9_TOLERANCE`] a warning,
//! and with healthy records a contrast below the bar an error. A front end refuses a detector
//! with an [`Severity::Error`] and shows the warnings; the design search never picks such a
//! candidate because its score (the held-out contrast) already shows the damage. Each
//! [`Problem`] carries its [`Kind`] with the numbers, so that a front end can add advice in
//! its own vocabulary.

use crate::Equations;

/// Above this relative residual Eq. 9 does not hold exactly, a warning: the residual may
/// then respond to the other actuators' inputs and to the state. An exact model gives about
/// `1e-14`; identified models of 160 states give `1e-2` to `0.2` and can still separate
/// failures well, which only healthy data can tell (the contrast).
pub const EQ9_TOLERANCE: f64 = 1e-3;

/// Above this sensor-noise amplification ([`crate::Diagnostics::noise_gain`]) the detector
/// is a warning: its residual is mostly sensor noise unless the sensors are very clean.
pub const NOISE_GAIN_WARNING: f64 = 1e4;

/// Above this amplification the detector is refused: with a 0.01% sensor noise its healthy
/// residual would already exceed the signal of a total failure.
pub const NOISE_GAIN_ERROR: f64 = 1e7;

/// The smallest healthy contrast (signature RMS over residual RMS, method.md section 8)
/// accepted by default: below it a total failure would not stand out.
pub const MIN_CONTRAST: f64 = 10.0;

/// How serious a [`Problem`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// Written, with the message shown.
    Warning,
    /// Not written.
    Error,
}

/// What is wrong, with its numbers: the front ends word the advice (which setting to change)
/// in their own vocabulary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A coefficient (or the noise gain) is not finite.
    NonFinite,
    /// Eq. 9 holds only to this relative residual (above [`EQ9_TOLERANCE`]).
    Eq9 {
        /// `||CM_i G - R||_F / ||R||_F`.
        residual: f64,
        /// Whether a contrast was measured (then this is a likely cause of its being low).
        contrast_measured: bool,
    },
    /// Sensor noise is amplified this many times (above [`NOISE_GAIN_WARNING`], or
    /// [`NOISE_GAIN_ERROR`] when `limit` says so).
    NoiseGain {
        /// The amplification ([`crate::Diagnostics::noise_gain`]).
        gain: f64,
        /// The limit exceeded.
        limit: f64,
        /// The largest coefficient.
        max_coefficient: f64,
        /// Whether a contrast was measured.
        contrast_measured: bool,
    },
    /// The healthy contrast is below the bar.
    LowContrast {
        /// The contrast measured.
        contrast: f64,
        /// The smallest accepted.
        min: f64,
    },
}

/// One thing wrong with one actuator's equation.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The actuator.
    pub actuator: String,
    /// How serious.
    pub severity: Severity,
    /// What is wrong, with its numbers.
    pub kind: Kind,
    /// What is wrong, in words, with the figure and the limit (no advice: that depends on
    /// the front end, see [`Problem::kind`]).
    pub message: String,
}

/// The problems of `det`, errors first, in actuator order. With `contrast` (per actuator,
/// measured on healthy records, and the smallest accepted) that measurement decides: a
/// contrast below the bar is an error, and an Eq. 9 residual or a noise amplification above
/// its limit is reported (as a warning) only for an actuator whose contrast fell short,
/// where it says why; where the contrast is good their effect on the healthy residual has
/// been measured and found harmless.
pub fn check(det: &Equations, contrast: Option<(&[f64], f64)>) -> Vec<Problem> {
    let mut out = Vec::new();
    let hard = if contrast.is_some() {
        Severity::Warning
    } else {
        Severity::Error
    };
    for (i, a) in det.actuators.iter().enumerate() {
        let d = &a.diagnostics;
        let measured_good = contrast
            .and_then(|(c, min)| c.get(i).map(|&v| v >= min))
            .unwrap_or(false);
        let mut push = |severity, kind, message: String| {
            out.push(Problem {
                actuator: a.name.clone(),
                severity,
                kind,
                message,
            })
        };
        if !a.a.iter().flatten().chain(&a.b).all(|v| v.is_finite()) || !d.noise_gain.is_finite() {
            push(
                Severity::Error,
                Kind::NonFinite,
                format!(
                    "the detection equation of {:?} has non-finite coefficients",
                    a.name
                ),
            );
            continue;
        }
        if measured_good {
            continue;
        }
        if d.eq9_residual > EQ9_TOLERANCE {
            // A warning, never a refusal: the relative residual weighs every direction of the
            // model alike, and an identified model's noise modes can leave it at 0.1 while the
            // detector separates a failure 50 times over (the guide's truss).
            push(
                Severity::Warning,
                Kind::Eq9 {
                    residual: d.eq9_residual,
                    contrast_measured: contrast.is_some(),
                },
                format!(
                    "the interaction system (Eq. 9) of {:?} holds only to a relative residual of {:.2e}, above {EQ9_TOLERANCE:e}: its residual may respond to the other actuators and to the state",
                    a.name, d.eq9_residual,
                ),
            );
        }
        if d.noise_gain > NOISE_GAIN_ERROR {
            push(
                hard,
                Kind::NoiseGain {
                    gain: d.noise_gain,
                    limit: NOISE_GAIN_ERROR,
                    max_coefficient: max_coefficient(a),
                    contrast_measured: contrast.is_some(),
                },
                format!(
                    "the detection equation of {:?} amplifies sensor noise {:.2e} times (coefficients up to {:.1e}), above {NOISE_GAIN_ERROR:e}: its residual would be sensor noise, healthy or failed",
                    a.name,
                    d.noise_gain,
                    max_coefficient(a)
                ),
            );
        } else if d.noise_gain > NOISE_GAIN_WARNING {
            push(
                Severity::Warning,
                Kind::NoiseGain {
                    gain: d.noise_gain,
                    limit: NOISE_GAIN_WARNING,
                    max_coefficient: max_coefficient(a),
                    contrast_measured: contrast.is_some(),
                },
                format!(
                    "the detection equation of {:?} amplifies sensor noise {:.2e} times (above {NOISE_GAIN_WARNING:e})",
                    a.name, d.noise_gain,
                ),
            );
        }
    }
    if let Some((c, min)) = contrast {
        out.extend(check_contrast(det, c, min));
    }
    out.sort_by_key(|p| p.severity != Severity::Error);
    out
}

/// The largest `|a|` or `|b|` of an equation.
pub fn max_coefficient(a: &crate::ActuatorEquation) -> f64 {
    a.a.iter()
        .flatten()
        .chain(&a.b)
        .fold(0.0f64, |m, v| m.max(v.abs()))
}

/// The error-level problems in words: their messages joined by "; and ", each distinct
/// advice (`advice` of the problem's kind, in a front end's vocabulary) said once, after the
/// last problem that takes it (two actuators of low contrast: both numbers, one advice).
pub fn refusal_text<'a>(problems: &[Problem], advice: impl Fn(&Kind) -> &'a str) -> String {
    let errors: Vec<&Problem> = problems
        .iter()
        .filter(|p| p.severity == Severity::Error)
        .collect();
    let parts: Vec<String> = errors
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let a = advice(&p.kind);
            if errors[k + 1..].iter().any(|q| advice(&q.kind) == a) {
                p.message.clone()
            } else {
                format!("{}; {a}", p.message)
            }
        })
        .collect();
    parts.join("; and ")
}

/// Problems from the held-out healthy contrast of each actuator (`contrast[i]`): an error
/// for one below `min`.
fn check_contrast(det: &Equations, contrast: &[f64], min: f64) -> Vec<Problem> {
    det.actuators
        .iter()
        .zip(contrast)
        .filter(|(_, &c)| c.is_nan() || c < min)
        .map(|(a, &c)| Problem {
            actuator: a.name.clone(),
            severity: Severity::Error,
            kind: Kind::LowContrast { contrast: c, min },
            message: format!(
                "on the healthy records the contrast of {:?} is {c:.2} (its signature's RMS over its residual's: what a total failure would show over the healthy residual), below {min}: a failure would barely show",
                a.name
            ),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_says_each_advice_once() {
        let low = |name: &str, c: f64| Problem {
            actuator: name.into(),
            severity: Severity::Error,
            kind: Kind::LowContrast {
                contrast: c,
                min: 10.0,
            },
            message: format!("{name} at {c}"),
        };
        let warning = Problem {
            severity: Severity::Warning,
            ..low("u3", 1.0)
        };
        let other = Problem {
            kind: Kind::NonFinite,
            ..low("u4", 0.0)
        };
        let advice = |k: &Kind| match k {
            Kind::LowContrast { .. } => "raise it",
            _ => "look again",
        };
        let text = refusal_text(&[low("u1", 2.0), warning, other, low("u2", 3.0)], advice);
        assert_eq!(
            text,
            "u1 at 2; and u4 at 0; look again; and u2 at 3; raise it"
        );
    }

    fn detector() -> Equations {
        let model = lti::StateSpace::with_default_names(
            faer::Mat::from_fn(2, 2, |i, j| [[0.9, 0.1], [-0.1, 0.9]][i][j]),
            faer::Mat::from_fn(2, 1, |i, _| [1.0, 0.5][i]),
            faer::Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 0.0 }),
            faer::Mat::zeros(2, 1),
            0.01,
        )
        .unwrap();
        crate::synthesize(&model, &Default::default()).unwrap()
    }

    #[test]
    fn a_sound_detector_passes_and_each_defect_is_named() {
        let det = detector();
        assert!(det.actuators[0].diagnostics.noise_gain >= 1.0);
        assert!(check(&det, None).is_empty(), "{:?}", check(&det, None));
        let mut bad = det.clone();
        bad.actuators[0].diagnostics.eq9_residual = 0.2;
        let p = check(&bad, None);
        assert_eq!(p.len(), 1);
        assert!(p[0].severity == Severity::Warning && p[0].message.contains("2.00e-1"));
        // Measured on healthy data, a good contrast clears it; a poor one is the error,
        // and the Eq. 9 residual a warning that says why.
        assert!(check(&bad, Some((&[12.0], 10.0))).is_empty());
        let p = check(&bad, Some((&[4.0], 10.0)));
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].severity, Severity::Error);
        assert!(p[1].severity == Severity::Warning && p[1].message.contains("Eq. 9"));
        assert!(
            matches!(p[0].kind, Kind::LowContrast { contrast, min } if contrast == 4.0 && min == 10.0)
        );
        assert!(
            matches!(p[1].kind, Kind::Eq9 { residual, contrast_measured: true } if residual == 0.2)
        );
        let mut bad = det.clone();
        bad.actuators[0].diagnostics.noise_gain = 2e4;
        assert_eq!(check(&bad, None)[0].severity, Severity::Warning);
        bad.actuators[0].diagnostics.noise_gain = 2e7;
        assert_eq!(check(&bad, None)[0].severity, Severity::Error);
        let mut bad = det.clone();
        bad.actuators[0].b[1] = f64::NAN;
        assert!(check(&bad, None)[0].message.contains("non-finite"));
        assert!(check(&det, Some((&[12.0], 10.0))).is_empty());
        assert_eq!(check(&det, Some((&[f64::NAN], 10.0))).len(), 1);
        let p = check(&det, Some((&[3.0], 10.0)));
        assert!(p[0].severity == Severity::Error && p[0].message.contains("3.00"));
    }
}
