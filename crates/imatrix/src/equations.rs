//! The detection equations: one per actuator (Eq. 20, Eq. 28), with what their synthesis
//! reports, and the checks of their shapes and values.

use crate::Variant;
use serde::{Deserialize, Serialize};

/// The shortest sample time a detector may have, s.
pub const MIN_DT: f64 = 1e-12;
/// The longest sample time a detector may have, s.
pub const MAX_DT: f64 = 1e9;

/// Detection equations for every actuator of a model: what [`crate::synthesize`] builds and
/// the residual filters run. The detector file (these with their calibration, sensor banks and
/// design settings) is the monitoring crate's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Equations {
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
    /// The cut-off's taper used ([`crate::SynthesisParams::taper`]); 1, the hard cut, in
    /// files written before it was kept (and by default).
    #[serde(default = "hard_cut")]
    pub taper: f64,
    /// One equation per input, in the order of `inputs`.
    pub actuators: Vec<ActuatorEquation>,
}

/// The taper of equations written before it was kept: the hard cut-off they were solved with.
fn hard_cut() -> f64 {
    1.0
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
    /// Singular values above the cut-off (weighted at least 1/2 in the minimum-norm solve).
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

impl Equations {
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
        if let Some(problem) = crate::synthesis::taper_problem(self.taper) {
            return Err(problem);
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
        Ok(())
    }
}
