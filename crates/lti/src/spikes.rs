//! Spikes in healthy records: found with robust statistics and reported, and on request
//! repaired before identification and calibration, so that a few wild samples (a loose
//! connector, a telemetry glitch) do not shape the model or the thresholds. Not repaired by
//! default: in impulsive records (earthquakes, a rattling table) a few genuine samples pass
//! for spikes, and repairing them moved the modes identified from the shared Painter Street
//! records.
//!
//! A spike is a sample that jumps away from its neighbours and back: its second difference
//! `x[k-1] - 2 x[k] + x[k+1]` is far outside that of the record around it, and its two
//! neighbours agree with each other much better than with it. The scale is robust and local:
//! `1.4826` times the median absolute second difference over [`SpikeParams::block`] samples
//! either side in blocks (the standard deviation for Gaussian data, whatever a few spikes
//! do; local, so that a strong-motion stretch is not judged by the quiet ones). A sample is
//! a spike when its second difference exceeds [`SpikeParams::threshold`] times that scale
//! and the gap between its neighbours is below [`SpikeParams::isolation`] times its jump
//! from their mean; it is replaced by their mean (the straight line between them).
//!
//! Spikes are rare. A channel with more than [`SpikeParams::max_fraction`] of its samples
//! flagged has sharp content of its own (an impulsive table motion, a rattle): they are
//! reported and left as they are.

/// Settings of [`find`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpikeParams {
    /// Samples per block of the local scale (the scale of a block is taken over it and two
    /// blocks either side). Default 200.
    pub block: usize,
    /// How many robust standard deviations of the second difference make a spike. Default 10.
    pub threshold: f64,
    /// The neighbours' gap over the sample's jump from their mean below which it is
    /// isolated. Default 0.25.
    pub isolation: f64,
    /// The largest share of a channel's samples repaired as spikes. Default 0.005.
    pub max_fraction: f64,
}

impl Default for SpikeParams {
    fn default() -> Self {
        Self {
            block: 200,
            threshold: 10.0,
            isolation: 0.25,
            max_fraction: 0.005,
        }
    }
}

/// What [`find`] found in one channel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Outliers {
    /// The spikes, by sample (repaired unless `impulsive`).
    pub spikes: Vec<usize>,
    /// Whether there are too many to be spikes ([`SpikeParams::max_fraction`]): the
    /// channel's own sharp content, left as it is.
    pub impulsive: bool,
}

impl Outliers {
    /// Whether nothing was found.
    pub fn is_empty(&self) -> bool {
        self.spikes.is_empty()
    }

    /// The spikes to repair: none for an impulsive channel.
    pub fn to_repair(&self) -> &[usize] {
        if self.impulsive {
            &[]
        } else {
            &self.spikes
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    let (_, m, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    *m
}

/// The spikes of `x`.
pub fn find(x: &[f64], params: &SpikeParams) -> Outliers {
    let n = x.len();
    let b = params.block.max(8);
    if n < 3 {
        return Outliers::default();
    }
    let d2 = |k: usize| x[k - 1] - 2.0 * x[k] + x[k + 1];
    let ad: Vec<f64> = (0..n)
        .map(|k| {
            if k == 0 || k + 1 == n {
                0.0
            } else {
                d2(k).abs()
            }
        })
        .collect();
    // Per block, the robust scale over it and two blocks either side (the mean absolute
    // value's, for data quantized so coarsely that most second differences are zero).
    let blocks = n.div_ceil(b);
    let mut scratch = Vec::with_capacity(5 * b);
    let scale: Vec<f64> = (0..blocks)
        .map(|i| {
            let lo = i.saturating_sub(2) * b;
            let hi = ((i + 3) * b).min(n);
            scratch.clear();
            scratch.extend_from_slice(&ad[lo..hi]);
            let s = 1.4826 * median(&mut scratch);
            if s > 0.0 {
                s
            } else {
                1.2533 * scratch.iter().sum::<f64>() / scratch.len().max(1) as f64
            }
        })
        .collect();
    let spikes: Vec<usize> = (1..n - 1)
        .filter(|&k| {
            let s = scale[k / b];
            let jump = (x[k] - 0.5 * (x[k - 1] + x[k + 1])).abs();
            let gap = (x[k + 1] - x[k - 1]).abs();
            s > 0.0 && ad[k] > params.threshold * s && gap < params.isolation * jump
        })
        .collect();
    let impulsive = spikes.len() as f64 > params.max_fraction * n as f64;
    Outliers { spikes, impulsive }
}

/// `x` with the spikes of `found` to repair replaced by the mean of their neighbours.
pub fn repaired(x: &[f64], found: &Outliers) -> Vec<f64> {
    let mut y = x.to_vec();
    for &k in found.to_repair() {
        if k >= 1 && k + 1 < x.len() {
            y[k] = 0.5 * (x[k - 1] + x[k + 1]);
        }
    }
    y
}

/// What [`with_repaired`] found in one channel of one record.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    /// The record (0-based).
    pub record: usize,
    /// The channel: inputs `0..r`, then outputs `r..r + q`.
    pub channel: usize,
    /// Its spikes.
    pub outliers: Outliers,
}

/// Runs `f` on the records with the spikes of every channel found ([`find`]) and, with
/// `repair`, repaired ([`repaired`]), and what was found (channels with nothing found left
/// out).
pub fn with_repaired<T>(
    io: &[crate::IoRecord<'_>],
    params: &SpikeParams,
    repair: bool,
    f: impl FnOnce(&[crate::IoRecord<'_>], Vec<Found>) -> T,
) -> T {
    use rayon::prelude::*;
    // Every channel of every record on its own (on rayon's threads), in order.
    let channels: Vec<(usize, usize, &[f64])> = io
        .iter()
        .enumerate()
        .flat_map(|(record, rec)| {
            rec.inputs
                .iter()
                .chain(rec.outputs)
                .enumerate()
                .map(move |(channel, x)| (record, channel, &x[..]))
        })
        .collect();
    let found: Vec<Found> = channels
        .par_iter()
        .filter_map(|&(record, channel, x)| {
            let outliers = find(x, params);
            (!outliers.is_empty()).then_some(Found {
                record,
                channel,
                outliers,
            })
        })
        .collect();
    if !repair || found.iter().all(|c| c.outliers.to_repair().is_empty()) {
        return f(io, found);
    }
    let lookup = |record: usize, channel: usize| {
        found
            .iter()
            .find(|c| c.record == record && c.channel == channel)
    };
    crate::with_mapped(
        io,
        |record, channel, x| match lookup(record, channel) {
            Some(c) => repaired(x, &c.outliers),
            None => x.to_vec(),
        },
        |fixed| f(fixed, found.clone()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clean(n: usize) -> Vec<f64> {
        // A smooth oscillation with a little deterministic noise.
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                (2.0 * t).sin()
                    + 0.3 * (7.0 * t).cos()
                    + 0.01 * ((k * 7919 % 101) as f64 / 50.0 - 1.0)
            })
            .collect()
    }

    #[test]
    fn finds_and_repairs_isolated_spikes_only() {
        let n = 4000;
        let c = clean(n);
        assert!(find(&c, &SpikeParams::default()).is_empty());
        let mut x = c.clone();
        x[500] += 5.0;
        x[1200] -= 0.5;
        // A step is no spike.
        for v in &mut x[3000..] {
            *v += 2.0;
        }
        let f = find(&x, &SpikeParams::default());
        assert_eq!(f.spikes, vec![500, 1200]);
        assert!(!f.impulsive);
        let y = repaired(&x, &f);
        assert_eq!(y[500], 0.5 * (x[499] + x[501]));
        for k in [500, 1200] {
            assert!((y[k] - c[k]).abs() < 0.02, "{k}: {} vs {}", y[k], c[k]);
        }
        assert_eq!(&y[..500], &x[..500]);
        assert_eq!(&y[501..1200], &x[501..1200]);
        // Many of them: the channel's own content, left as it is.
        let mut z = c.clone();
        for k in (10..n - 10).step_by(100) {
            z[k] += 3.0;
        }
        let f = find(&z, &SpikeParams::default());
        assert_eq!(f.spikes.len(), 40);
        assert!(f.impulsive);
        assert_eq!(repaired(&z, &f), z);
    }
}
