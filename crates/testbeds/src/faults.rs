//! Actuator failure intervals.
//!
//! A failed actuator applies **no force** (it is off, as in the paper's truss experiment
//! where shakers are switched off), while its commanded input goes on: the record holds the
//! commanded input `ubar_i`, the structure responds to `u_i = 0`, and the actuator error is
//! `z_i = u_i - ubar_i = -ubar_i` over the interval.

use serde::{Deserialize, Serialize};

/// Actuator `actuator` (0-based) is off for `start <= t < end` seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaultInterval {
    /// 0-based actuator (input) index.
    pub actuator: usize,
    /// Start time, seconds, inclusive.
    pub start: f64,
    /// End time, seconds, exclusive.
    pub end: f64,
}

impl FaultInterval {
    /// True when the interval covers time `t`.
    pub fn contains(&self, t: f64) -> bool {
        t >= self.start && t < self.end
    }
}

/// The inputs the structure really receives: the commanded ones, zeroed on each actuator
/// while one of its intervals covers the sample time `t0 + k dt`.
pub fn applied_inputs(
    commanded: &[Vec<f64>],
    faults: &[FaultInterval],
    t0: f64,
    dt: f64,
) -> Vec<Vec<f64>> {
    let mut applied = commanded.to_vec();
    for f in faults {
        if let Some(u) = applied.get_mut(f.actuator) {
            for (k, v) in u.iter_mut().enumerate() {
                if f.contains(t0 + k as f64 * dt) {
                    *v = 0.0;
                }
            }
        }
    }
    applied
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeroes_only_the_failed_actuator_inside_its_interval() {
        let cmd = vec![vec![1.0; 10], vec![2.0; 10]];
        let f = [FaultInterval {
            actuator: 1,
            start: 0.3,
            end: 0.6,
        }];
        let u = applied_inputs(&cmd, &f, 0.0, 0.1);
        assert_eq!(u[0], cmd[0]);
        assert_eq!(u[1], vec![2.0, 2.0, 2.0, 0.0, 0.0, 0.0, 2.0, 2.0, 2.0, 2.0]);
    }
}
