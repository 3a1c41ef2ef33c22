//! Leave-one-sensor-out banks: a failed sensor told apart from a failed actuator (method.md
//! section 8, "Sensor faults").
//!
//! A faulty sensor enters every residual that uses it through the output coefficients `a`,
//! so the published detectors blame the actuators for it. With `q >= r + 1` sensors, the bank
//! of sensor `s` is the set of detectors built from the model without sensor `s` (row `s` of
//! `C` and `D` dropped; the horizon from the existence condition with `q - 1` outputs). The
//! pattern of alarms isolates the fault:
//!
//! | fault | bank without sensor `s` | banks with sensor `s` | full detectors |
//! |---|---|---|---|
//! | sensor `s` | quiet | residuals lit | residuals lit |
//! | actuator `i` | residual `i` lit | residual `i` lit | residual `i` lit |
//!
//! so an actuator alarm stands only when its residual is lit in every bank, and sensor `s`
//! is named when the bank without it is quiet while every other bank (and the full
//! detectors) has a residual lit. One sensor fault at a time is isolable with `q >= r + 1`.

use crate::{Equations, SynthesisError, SynthesisParams};
use lti::{Mat, ModelError, StateSpace};

/// The detection equations of the model without one sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Bank {
    /// The sensor (output name) left out.
    pub sensor: String,
    /// The equations of the model without it (its own horizon).
    pub equations: Equations,
}

/// The model without output `s`: row `s` of `C` and `D` dropped.
pub fn without_sensor(model: &StateSpace, s: usize) -> Result<StateSpace, ModelError> {
    let q = model.q();
    let keep: Vec<usize> = (0..q).filter(|&j| j != s).collect();
    let rows = |m: &Mat<f64>| Mat::from_fn(keep.len(), m.ncols(), |i, j| m[(keep[i], j)]);
    StateSpace::new(
        model.a().clone(),
        model.b().clone(),
        rows(model.c()),
        rows(model.d()),
        model.dt(),
        model.inputs().to_vec(),
        keep.iter().map(|&j| model.outputs()[j].clone()).collect(),
    )
}

/// Whether the model has the sensors for banks: at least `r + 1` outputs.
pub fn possible(model: &StateSpace) -> bool {
    model.q() > model.r()
}

/// The bank of every sensor of `model`, with the variant of the full detectors `full` and
/// each bank's own smallest horizon (or the full detectors' horizon when that is larger).
pub fn synthesize_banks(
    model: &StateSpace,
    full: &Equations,
    params: &SynthesisParams,
) -> Result<Vec<Bank>, SynthesisError> {
    (0..model.q())
        .map(|s| {
            let reduced = without_sensor(model, s).map_err(|e| {
                SynthesisError::BadParameter(format!("the model without sensor {s}: {e}"))
            })?;
            let minimal =
                crate::minimal_horizon(model.n(), model.r(), model.q() - 1, full.variant)?;
            let bank_params = SynthesisParams {
                horizon: Some(minimal.max(full.horizon)),
                variant: Some(full.variant),
                direct_term_se: params.direct_term_se.as_ref().map(|se| {
                    se.iter()
                        .enumerate()
                        .filter(|&(j, _)| j != s)
                        .map(|(_, row)| row.clone())
                        .collect()
                }),
                ..params.clone()
            };
            Ok(Bank {
                sensor: model.outputs()[s].clone(),
                equations: crate::synthesize(&reduced, &bank_params)?,
            })
        })
        .collect()
}
