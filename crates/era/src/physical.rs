//! Physical modes, selected automatically from a stabilization diagram
//! ([`crate::stabilization`]).
//!
//! A physical mode is realized at (nearly) the same frequency, damping and shape whatever the
//! model order once the order holds it; a noise mode moves from order to order. So the poles of
//! a sweep of orders that are *stable* against the previous order (frequency within 1%,
//! damping within 5%, MAC at least 0.98) are grouped by frequency (single linkage, neighbours
//! within [`PhysicalParams::cluster_tol`]); a group is a physical mode when it is present at
//! [`PhysicalParams::min_orders`] orders or more (or that share of the swept orders from its
//! first on), is decaying, oscillates (no real poles, below [`PhysicalParams::max_nyquist`]
//! of the Nyquist frequency) and has a consistent shape (median MPC at least
//! [`PhysicalParams::min_mpc`]). It is reported with the medians over its orders and their
//! spread (standard deviation) as its uncertainty.

use crate::stabilization::{PoleClass, Stabilization};
use serde::{Deserialize, Serialize};

/// How physical modes are selected.
#[derive(Debug, Clone, PartialEq)]
pub struct PhysicalParams {
    /// Relative frequency gap that separates two groups. Default 0.01 (the stable-pole
    /// tolerance: wider gaps chain neighbouring modes into one).
    pub cluster_tol: f64,
    /// Fewest orders a mode must be stable at. Default 4.
    pub min_orders: usize,
    /// Share of the swept orders (from the mode's first on) it must be stable at, whichever
    /// of the two is larger. Default 0.25.
    pub min_share: f64,
    /// Largest damping ratio of a mode. Default 0.2.
    pub max_damping: f64,
    /// Smallest median modal phase collinearity. Default 0.5.
    pub min_mpc: f64,
    /// Highest frequency as a fraction of the Nyquist frequency. Default 0.9.
    pub max_nyquist: f64,
}

impl Default for PhysicalParams {
    fn default() -> Self {
        Self {
            cluster_tol: 0.01,
            min_orders: 4,
            min_share: 0.25,
            max_damping: 0.2,
            min_mpc: 0.5,
            max_nyquist: 0.9,
        }
    }
}

/// One physical mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhysicalMode {
    /// Median natural frequency over its orders, Hz.
    pub frequency_hz: f64,
    /// Median damping ratio over its orders.
    pub damping_ratio: f64,
    /// Median modal phase collinearity over its orders.
    pub mpc: f64,
    /// Extended modal amplitude coherence of the nearest mode of the realized model (within
    /// the frequency tolerance), if it has one.
    pub emac: Option<f64>,
    /// The lowest and highest order it is stable at.
    pub orders: [usize; 2],
    /// How many swept orders it is stable at.
    pub count: usize,
    /// Standard deviation of its frequency over its orders, Hz.
    pub frequency_spread: f64,
    /// Standard deviation of its damping ratio over its orders.
    pub damping_spread: f64,
    /// The sample rate of the records the sweep was made from, Hz (the records' own, or a
    /// lower one they were decimated to for the modes in its band; absent in files written
    /// before it was recorded).
    #[serde(default)]
    pub sample_rate_hz: Option<f64>,
    /// The share of the swept orders from its first on at which it is stable (1: every one);
    /// absent in files written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub persistence: Option<f64>,
    /// How consistently the sweep realizes it, 0..1 ([`PhysicalMode::rate`]): what a table of
    /// the modes ranks by ([`REPORTED_CONSISTENCY`]). Absent in files written before it was
    /// recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub consistency: Option<f64>,
}

/// The consistency from which a table of the physical modes reports a mode as consistent,
/// with a mark: about a stable column at 80% of the orders from its first on, with a modal
/// phase collinearity of 0.8 and a frequency spread of 0.2%.
pub const REPORTED_CONSISTENCY: f64 = 0.5;

impl PhysicalMode {
    /// Its consistency: the product of three shares, each 1 for a mode the sweep realizes
    /// the same whatever the order and 0 for one it does not: its persistence (stable at that
    /// share of the swept orders from its first on), its median modal phase collinearity (one
    /// real shape) and `1 - sd(f) / (max(0.01, zeta) f)` floored at 0. A frequency spread
    /// across the orders of the stable-pole tolerance, 1%, is no consistency at all for a
    /// lightly damped mode (such a group chains neighbouring poles); a mode's frequency is
    /// only as sharp as its half-power bandwidth, `2 zeta f`, so a well-damped one is judged
    /// by its damping ratio instead (Painter Street's first transverse mode, 4.37 Hz at 6.1%,
    /// spread 0.9% across 19 orders, rated 0.08 by the 1% yardstick and 0.59 by its own).
    /// The realized model's EMAC is not in it: with a long Hankel matrix
    /// a well-damped higher mode has decayed by the last block rows and its EMAC falls to 0
    /// (the truss's FE modes from 132 Hz up at its defaults) although the mode is real.
    /// Sets [`PhysicalMode::consistency`].
    pub fn rate(&mut self) {
        let persistence = self.persistence.unwrap_or(0.0);
        let tol = crate::stabilization::FREQ_TOL.max(self.damping_ratio);
        let spread = if self.frequency_hz > 0.0 {
            self.frequency_spread / (tol * self.frequency_hz)
        } else {
            f64::INFINITY
        };
        let c = persistence * self.mpc * (1.0 - spread).max(0.0);
        self.consistency = Some(if c.is_finite() {
            c.clamp(0.0, 1.0)
        } else {
            0.0
        });
    }

    /// Whether a table of the modes marks it consistent: rated at least
    /// [`REPORTED_CONSISTENCY`].
    pub fn reported(&self) -> bool {
        self.consistency.is_some_and(|c| c >= REPORTED_CONSISTENCY)
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn spread(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    if v.len() < 2 {
        return 0.0;
    }
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// The physical modes of a stabilization diagram of data sampled every `dt` seconds, by
/// frequency.
pub fn physical_modes(stab: &Stabilization, dt: f64, params: &PhysicalParams) -> Vec<PhysicalMode> {
    let nyquist = 0.5 / dt;
    // (frequency, damping, mpc, index of the order)
    let mut cands: Vec<(f64, f64, f64, usize)> = Vec::new();
    for (k, poles) in stab.poles.iter().enumerate() {
        for p in poles {
            if p.class != PoleClass::New
                && !p.real
                && p.damping_ratio > 0.0
                && p.damping_ratio < params.max_damping
                && p.frequency_hz > 0.0
                && p.frequency_hz < params.max_nyquist * nyquist
            {
                cands.push((p.frequency_hz, p.damping_ratio, p.mpc, k));
            }
        }
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut groups: Vec<Vec<(f64, f64, f64, usize)>> = Vec::new();
    for c in cands {
        match groups.last_mut() {
            Some(g)
                if g.last()
                    .is_some_and(|l| c.0 - l.0 <= params.cluster_tol * l.0) =>
            {
                g.push(c)
            }
            _ => groups.push(vec![c]),
        }
    }
    let swept = stab.orders.len();
    let mut out = Vec::new();
    for g in groups {
        // One pole per order: the one nearest the group's median frequency.
        let mut fs: Vec<f64> = g.iter().map(|c| c.0).collect();
        let fm = median(&mut fs);
        let mut per_order: Vec<Option<(f64, f64, f64)>> = vec![None; swept];
        for &(f, z, m, k) in &g {
            if per_order[k].is_none_or(|(pf, _, _)| (f - fm).abs() < (pf - fm).abs()) {
                per_order[k] = Some((f, z, m));
            }
        }
        let present: Vec<(usize, (f64, f64, f64))> = per_order
            .iter()
            .enumerate()
            .filter_map(|(k, p)| p.map(|p| (k, p)))
            .collect();
        let Some(&(first, _)) = present.first() else {
            continue;
        };
        let count = present.len();
        let needed = params
            .min_orders
            .max((params.min_share * (swept - first) as f64).ceil() as usize);
        if count < needed {
            continue;
        }
        let mut f: Vec<f64> = present.iter().map(|p| p.1 .0).collect();
        let mut z: Vec<f64> = present.iter().map(|p| p.1 .1).collect();
        let mut m: Vec<f64> = present.iter().map(|p| p.1 .2).collect();
        let (fsd, zsd) = (spread(&f), spread(&z));
        let mpc = median(&mut m);
        if mpc < params.min_mpc {
            continue;
        }
        out.push(PhysicalMode {
            frequency_hz: median(&mut f),
            damping_ratio: median(&mut z),
            mpc,
            emac: None,
            orders: [stab.orders[first], stab.orders[present[count - 1].0]],
            count,
            frequency_spread: fsd,
            damping_spread: zsd,
            sample_rate_hz: Some(1.0 / dt),
            persistence: Some(count as f64 / (swept - first) as f64),
            consistency: None,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stabilization::Pole;

    fn pole(f: f64, z: f64, class: PoleClass) -> Pole {
        Pole {
            frequency_hz: f,
            damping_ratio: z,
            class,
            mpc: 0.95,
            real: false,
        }
    }

    #[test]
    fn persistent_stable_columns_are_modes_and_wanderers_are_not() {
        // Ten orders: a mode at 4 Hz (2%) stable from the third order on, one at 12 Hz with
        // negative damping, noise poles at a new frequency each order, a real pole.
        let orders: Vec<usize> = (1..=10).map(|k| 2 * k).collect();
        let poles: Vec<Vec<Pole>> = (0..10)
            .map(|k| {
                let kf = k as f64;
                let mut v = vec![
                    pole(20.0 + 3.1 * kf, 0.03, PoleClass::Stable),
                    pole(12.0, -0.01, PoleClass::Stable),
                    Pole {
                        real: true,
                        ..pole(1.0, 0.1, PoleClass::Stable)
                    },
                ];
                if k >= 2 {
                    v.push(pole(
                        4.0 + 0.001 * kf,
                        0.02 + 0.0001 * kf,
                        PoleClass::Stable,
                    ));
                }
                v
            })
            .collect();
        let stab = Stabilization { orders, poles };
        let modes = physical_modes(&stab, 0.01, &PhysicalParams::default());
        assert_eq!(modes.len(), 1, "{modes:?}");
        let m = &modes[0];
        assert!((m.frequency_hz - 4.0055).abs() < 1e-3, "{m:?}");
        assert!((m.damping_ratio - 0.02055).abs() < 1e-4, "{m:?}");
        assert_eq!((m.orders, m.count), ([6, 20], 8));
        assert!(m.frequency_spread > 0.0 && m.frequency_spread < 0.01);
    }

    /// The consistency is the product of persistence, MPC and frequency steadiness.
    #[test]
    fn consistency_is_persistence_times_shape_times_steadiness() {
        let mut m = PhysicalMode {
            frequency_hz: 10.0,
            damping_ratio: 0.005,
            mpc: 0.9,
            emac: Some(0.0),
            orders: [4, 40],
            count: 9,
            frequency_spread: 0.02,
            damping_spread: 0.001,
            sample_rate_hz: Some(100.0),
            persistence: Some(0.9),
            consistency: None,
        };
        assert!(!m.reported());
        m.rate();
        // 0.9 x 0.9 x (1 - 0.02 / 0.1): the EMAC plays no part.
        assert!((m.consistency.unwrap() - 0.648).abs() < 1e-12, "{m:?}");
        assert!(m.reported());
        // A spread of 1% of the frequency or more rates 0, however persistent.
        m.frequency_spread = 0.1;
        m.rate();
        assert_eq!(m.consistency, Some(0.0));
        m.frequency_spread = 0.05;
        m.persistence = Some(0.5);
        m.rate();
        assert!((m.consistency.unwrap() - 0.225).abs() < 1e-12);
        assert!(!m.reported());
        // A well-damped mode is judged against its own bandwidth: at 5% damping the same
        // spread is a tenth of its yardstick, 0.5 x 0.9 x (1 - 0.05 / 0.5).
        m.damping_ratio = 0.05;
        m.rate();
        assert!((m.consistency.unwrap() - 0.405).abs() < 1e-12, "{m:?}");
        m.damping_ratio = 0.005;
        // A mode read from a file written before persistence was recorded rates 0.
        m.persistence = None;
        m.rate();
        assert_eq!(m.consistency, Some(0.0));
    }
}
