//! Workloads shared by the scaling and large-problem benchmarks (`cargo bench -p fdi-perf`)
//! and the flop and byte counts the report (`perf-report`) divides by their times.
//!
//! Nothing here is used by the product; it exists so that `docs/performance.md` is made by
//! commands anyone can rerun (`scripts/scaling.sh`).
#![deny(missing_docs)]

use lti::StateSpace;
use testbeds::signals;

/// The parameter values of each scaling curve, shared by the benchmarks and the report.
pub mod sweep {
    /// OKID record lengths (observer order [`OKID_LAGS`], `r = q = 2`).
    pub const OKID_LENGTH: [usize; 7] = [
        10_000, 30_000, 100_000, 300_000, 1_000_000, 3_000_000, 10_000_000,
    ];
    /// Observer order of the record-length curve.
    pub const OKID_LAGS: usize = 100;
    /// OKID observer orders (on [`OKID_ORDER_SAMPLES`] samples).
    pub const OKID_ORDER: [usize; 6] = [25, 50, 100, 200, 400, 800];
    /// Record length of the observer-order curve.
    pub const OKID_ORDER_SAMPLES: usize = 200_000;
    /// ERA orders (Hankel `n x n` blocks, `r = q = 2`).
    pub const ERA_ORDER: [usize; 6] = [20, 40, 80, 160, 320, 640];
    /// Synthesis states (`r = q = 2`).
    pub const SYNTHESIS_N: [usize; 5] = [40, 80, 160, 320, 640];
    /// Synthesis actuators (`n = 64`, `q = r + 1`).
    pub const SYNTHESIS_R: [usize; 5] = [1, 2, 4, 8, 16];
    /// Synthesis outputs (`n = 160`, `r = 2`).
    pub const SYNTHESIS_Q: [usize; 6] = [2, 3, 5, 9, 17, 33];
    /// Filter horizons (`q = r = 2`).
    pub const MONITOR_P: [usize; 6] = [20, 40, 80, 160, 320, 640];
    /// Filter outputs (`p = 40`, `r = 2`).
    pub const MONITOR_Q: [usize; 5] = [2, 4, 8, 16, 32];
    /// Samples per filter run.
    pub const MONITOR_SAMPLES: usize = 200_000;
}

/// `channels` channels of `len` seeded standard normal samples.
pub fn white(channels: usize, len: usize, seed: u64) -> Vec<Vec<f64>> {
    signals::white_noise(&mut signals::rng(seed), channels, len, 1.0)
}

/// A record of `len` samples of a 20-state lightly damped structure with `r` white inputs and
/// `q` acceleration outputs plus 1% output noise: `(inputs, outputs)`. Enough dynamics for the
/// OKID Gram matrix to be well conditioned (its Cholesky path, the one that matters for long
/// records), cheap to simulate at ten million samples.
pub fn okid_record(len: usize, r: usize, q: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let sys = testbeds::random::structure(20, r, q, true, seed);
    let u = white(r, len, seed + 1);
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let mut y = sys.simulate(&ur, None);
    signals::add_relative_noise(&mut signals::rng(seed + 2), &mut y, 0.01);
    (u, y)
}

/// The model of the synthesis and monitoring benchmarks: [`testbeds::random::structure`] with
/// acceleration output (so `D != 0` and the acceleration variant, as for the truss).
pub fn structure(n: usize, r: usize, q: usize, seed: u64) -> StateSpace {
    testbeds::random::structure(n, r, q, true, seed)
}

/// Flops of one OKID fit with `N` samples, observer order `l`, `r` inputs and `q` outputs:
/// the first block row of the Gram matrix by FFT (`2 w + w^2` transforms of `P` points, the
/// power of two at least `N`, `5 P log2 P` each; `w = r + q`), the one-step prediction error
/// (`2 N q m`, `m = r + l w` unknowns per output) and the Cholesky factor (`m^3 / 3`). The
/// diagonal recursion and the condition estimate are lower order.
pub fn okid_flops(n: usize, l: usize, r: usize, q: usize) -> f64 {
    let (p, n, l, r, q) = (
        n.next_power_of_two() as f64,
        n as f64,
        l as f64,
        r as f64,
        q as f64,
    );
    let w = r + q;
    let m = r + l * w;
    (2.0 * w + w * w) * 5.0 * p * p.log2() + 2.0 * n * q * m + m * m * m / 3.0
}

/// Flops of a dense `m x k` by `k x k` product, `2 m k^2`: the unit in which the SVD-based
/// steps are measured against the machine (an SVD has no fixed flop count: its bidiagonal
/// stage iterates; its Householder reduction alone is `4 m k^2 - 4 k^3 / 3` flops, half of them
/// in matrix-vector products).
pub fn product_flops(m: usize, k: usize) -> f64 {
    2.0 * m as f64 * (k as f64) * (k as f64)
}

/// Flops of the residual filter per sample and actuator at horizon `p`: one inner product
/// over `(p + 1) q` outputs and `(p + 1) r` inputs, two flops per term.
pub fn filter_flops(p: usize, r: usize, q: usize) -> f64 {
    2.0 * ((p + 1) * (q + r)) as f64
}

/// Size `(rows, columns)` of one actuator's interaction system (Eq. 9-10; columns are the
/// equations) at horizon `p`, acceleration variant: `p q` unknowns, `n + (r - 1) p` equations.
pub fn interaction_size(n: usize, r: usize, q: usize, p: usize) -> (usize, usize) {
    (p * q, n + (r - 1) * p)
}

/// What [`isolation_check`] found.
#[derive(Debug, Clone, Copy)]
pub struct IsolationCheck {
    /// Horizon the synthesis chose.
    pub horizon: usize,
    /// Largest healthy residual over the largest faulty one.
    pub leak: f64,
    /// Largest faulty residual.
    pub faulty: f64,
}

/// Synthesizes the detection equations of the exact model `sys` (default settings, so the
/// minimal horizon) and runs them on a record of `len` white-input samples simulated with the
/// model, in which actuator 1 applies no force from sample `fault_from` on while its command
/// goes on. Healthy residuals (every other actuator throughout, actuator 1 before the fault)
/// vanish in exact arithmetic; the faulty one does not.
pub fn isolation_check(
    sys: &StateSpace,
    len: usize,
    fault_from: usize,
) -> anyhow::Result<IsolationCheck> {
    let det = imatrix::synthesize(sys, &imatrix::SynthesisParams::default())?;
    let p = det.horizon;
    anyhow::ensure!(
        p < fault_from && fault_from < len,
        "fault at sample {fault_from} must lie between the horizon {p} and the length {len}"
    );
    let u = white(sys.r(), len, 21);
    let mut applied = u.clone();
    for v in &mut applied[0][fault_from..] {
        *v = 0.0;
    }
    let ar: Vec<&[f64]> = applied.iter().map(Vec::as_slice).collect();
    let y = sys.simulate(&ar, None);
    let yr: Vec<&[f64]> = y.iter().map(Vec::as_slice).collect();
    let ur: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let e = imatrix::residuals(&det, &yr, &ur)?;
    // Residual k belongs to sample k + p, whose window is samples k .. k + p.
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let faulty = max(&e[0][fault_from - p..]);
    let mut healthy = max(&e[0][..fault_from - p]);
    for ch in &e[1..] {
        healthy = healthy.max(max(ch));
    }
    anyhow::ensure!(
        faulty > 0.0 && healthy.is_finite(),
        "faulty residual {faulty:e}, healthy {healthy:e}"
    );
    Ok(IsolationCheck {
        horizon: p,
        leak: healthy / faulty,
        faulty,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn okid_record_has_the_asked_shape_and_is_finite() {
        let (u, y) = okid_record(500, 2, 3, 1);
        assert_eq!((u.len(), y.len(), y[2].len()), (2, 3, 500));
        assert!(y.iter().flatten().all(|v| v.is_finite()));
    }

    #[test]
    fn eight_actuators_sixteen_outputs_isolate() {
        // The shape of the large problem at n = 200 (p = 23): each healthy residual vanishes
        // to rounding (measured 4e-8 of the faulty one: the 368 x 361 interaction systems are
        // nearly square; a wrong coefficient gives a leak of order one).
        let check = isolation_check(&structure(200, 8, 16, 3), 400, 200).unwrap();
        assert_eq!(check.horizon, 23);
        assert!(check.leak < 1e-6, "leak {:e}", check.leak);
        // A check that cannot tell a fault from health would fail here.
        assert!(check.faulty > 1e-3, "faulty {:e}", check.faulty);
    }

    #[test]
    fn counts() {
        // 2 N (l+1) w^2 + 2 N q m + m^3/3 with N = 10, l = 1, r = q = 1: m = 3.
        assert_eq!(okid_flops(10, 1, 1, 1), 8.0 * 5.0 * 16.0 * 4.0 + 60.0 + 9.0);
        assert_eq!(product_flops(3, 2), 24.0);
        assert_eq!(filter_flops(1, 1, 2), 12.0);
        assert_eq!(interaction_size(1000, 8, 16, 112), (1792, 1784));
    }
}
