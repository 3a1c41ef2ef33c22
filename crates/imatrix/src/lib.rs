//! Interaction-matrix actuator failure detection (Koh, Li, Dharap, Nagarajaiah, Phan 2005).
//!
//! From a discrete model `(A, B, C, D)` this crate builds, for each actuator `i`, one scalar
//! input/output equation (Eq. 20)
//!
//! $$e_i(k) = \sum_{m=0}^{p} a_m\, y(k-m) + \sum_{m=0}^{p} b_m\, \bar u_i(k-m)$$
//!
//! that involves the measured outputs and actuator `i`'s commanded input alone. While the
//! actuator does what it is told, `e_i` is zero whatever the other actuators do (Eq. 17);
//! when it does not, `e_i` lights up.
//!
//! - [`synthesize`] computes the equations (Eq. 9-22 for displacement output, `D = 0`;
//!   Eq. 25-28 for acceleration output, `D != 0`) with diagnostics, as [`Equations`].
//! - [`banks`] builds the leave-one-sensor-out equations that tell a failed sensor from a
//!   failed actuator (method.md section 8).
//! - [`check`] says whether synthesized equations deserve trust (Eq. 9, noise gain,
//!   contrast).
//! - [`ResidualFilter`] runs them on a stream, one sample at a time; [`residuals`] runs them
//!   on a whole record, actuators in parallel. Both give bit-identical numbers.
//!
//! Calibration, alarms, the detector file and the monitor are the `monitoring` crate's:
//! this one has no statistics and no file format.
//!
//! ```
//! use imatrix::{residuals, synthesize, SynthesisParams};
//! use testbeds::smd;
//!
//! // The Section III system and a record in which actuator 2 is off from 10 s to 15 s.
//! let model = smd::model(smd::Output::Displacement);
//! let faults = vec![testbeds::faults::FaultInterval::off(1, 10.0, 15.0)];
//! let rec = smd::simulate(&model, &smd::SimOptions { faults, ..Default::default() });
//! let det = synthesize(&model, &SynthesisParams::default())?;
//! let y: Vec<&[f64]> = rec.outputs.iter().map(Vec::as_slice).collect();
//! let u: Vec<&[f64]> = rec.commanded.iter().map(Vec::as_slice).collect();
//! let e = residuals(&det, &y, &u)?;
//! let peak = |i: usize| e[i].iter().fold(0.0f64, |m, v| m.max(v.abs()));
//! // Only actuator 2's residual lights up (Eq. 17): the others stay at rounding level.
//! assert!(peak(1) > 1e-3);
//! assert!(peak(0) < 1e-9 * peak(1) && peak(2) < 1e-9 * peak(1));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # References
//! - B. H. Koh, Z. Li, P. Dharap, S. Nagarajaiah, M. Q. Phan, "Actuator failure detection
//!   through interaction matrix formulation", J. Guidance, Control, and Dynamics 28(5),
//!   2005, doi:10.2514/1.12384.
#![deny(missing_docs)]

pub mod banks;
pub mod check;
mod equations;
mod error;
pub mod filter;
mod min_norm;
mod synthesis;

pub use equations::{ActuatorEquation, Diagnostics, Equations, MAX_DT, MIN_DT};
pub use error::SynthesisError;
pub use filter::{residuals, signatures, FilterError, ResidualFilter};
pub use synthesis::{
    cutoff_weight, direct_term_z, minimal_horizon, synthesize, taper_problem, SynthesisParams,
    Variant, DIRECT_TERM_Z, MAX_SYSTEM_ENTRIES,
};
