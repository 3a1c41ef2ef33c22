//! Coherence of each output with the inputs: the share of a channel's energy the measured
//! inputs explain.
//!
//! A channel that carries much response to excitation nobody measured (wind, traffic,
//! ground noise, a neighbouring machine, the structure's own motion through a stiff
//! support) is one a linear model of the inputs cannot predict, and a detection equation
//! built on it hears that excitation as a fault. Whether a channel is such a one does not
//! need a model: Welch's estimate of the multiple coherence of output `c` with the inputs
//! (Bendat and Piersol, *Random Data*, section 7.3),
//!
//! $$\gamma_c^2(f) = \frac{S_{uy_c}(f)^H\, S_{uu}(f)^{-1}\, S_{uy_c}(f)}{S_{y_c y_c}(f)},$$
//!
//! weighted by the channel's own spectrum, is the fraction of its energy (about its mean)
//! that is linearly explained by the inputs:
//!
//! $$\text{explained}_c = \frac{\sum_f S_{uy_c}^H S_{uu}^{-1} S_{uy_c}}{\sum_f S_{y_c y_c}}.$$
//!
//! Spectra are averaged over Hann-windowed segments overlapping by half, each with its own
//! mean removed, over every record. With `n` segments the estimate of a channel the inputs
//! do not explain at all is biased up by about `r / n_eff` (`r` inputs, `n_eff` the
//! segments' equivalent number of independent averages, `n / (1 + 2 * 0.167^2)` for this
//! window and overlap: Welch 1967); [`coherence`] removes that bias. It is biased down where
//! the structure's memory is not short against a segment (lightly damped modes: the part of
//! a segment's response due to input before the segment counts as unexplained): the default
//! segment is as long as keeping [`min_averages`] averages allows, and the shares are lower
//! bounds where the structure rings longer than a segment (the paper's Section III system
//! on its 50 s record: a few percent, noise-free). [`weak`] therefore compares channels with
//! the best one (they share the structure's memory) rather than with a fixed bar.

use crate::IoRecord;
use faer::prelude::Solve;
use faer::{c64, Mat};
use rustfft::FftPlanner;

/// What [`coherence`] takes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CoherenceParams {
    /// Samples per segment (a power of two is fastest); `None`: the longest power of two up
    /// to [`MAX_SEGMENT`] that leaves at least [`min_averages`] segments.
    pub segment: Option<usize>,
}

/// The fewest segments the default segment length leaves (where the records allow) with
/// `r` inputs: at least [`MIN_SEGMENTS`], and enough that the bias removed (`r / n_eff`)
/// stays below about a quarter.
pub fn min_averages(r: usize) -> usize {
    MIN_SEGMENTS.max(4 * r)
}

/// The longest default segment, samples.
pub const MAX_SEGMENT: usize = 8192;

/// The shortest segment.
pub const MIN_SEGMENT: usize = 16;

/// The fewest segments an estimate is given from (below: `None`, too short to tell).
pub const MIN_SEGMENTS: usize = 8;

/// A channel is weak when the inputs explain less than this fraction of the best channel's
/// share.
pub const RELATIVE: f64 = 0.8;

/// ... and at least this much below it (closer, the shares differ by less than their
/// estimates' spread: records short against the structure's memory give every channel a
/// few percent).
pub const MIN_GAP: f64 = 0.1;

/// The weak channels among the shares `explained`, weakest first: below [`RELATIVE`] times
/// the best share and [`MIN_GAP`] below it (a channel carrying excitation the others do
/// not).
pub fn weak(explained: &[f64]) -> Vec<usize> {
    let best = explained.iter().copied().fold(0.0, f64::max);
    let bar = (RELATIVE * best).min(best - MIN_GAP);
    let mut weak: Vec<usize> = (0..explained.len())
        .filter(|&c| explained[c] < bar)
        .collect();
    weak.sort_by(|&a, &b| explained[a].total_cmp(&explained[b]).then(a.cmp(&b)));
    weak
}

/// Each output's coherence with the inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Coherence {
    /// Per output, the fraction of its energy about its mean the inputs explain, 0..1,
    /// bias-corrected.
    pub explained: Vec<f64>,
    /// Samples per segment.
    pub segment: usize,
    /// Segments averaged.
    pub averages: usize,
}

/// Segments of length `l` with half overlap in `len` samples.
fn segments_in(len: usize, l: usize) -> usize {
    if len < l {
        0
    } else {
        (len - l) / (l / 2).max(1) + 1
    }
}

/// Each output's coherence with the inputs over `records` (see the module documentation);
/// `None` without inputs or outputs, or when the records hold fewer than [`MIN_SEGMENTS`]
/// segments of [`MIN_SEGMENT`] samples (or of the segment asked for).
pub fn coherence(records: &[IoRecord<'_>], params: &CoherenceParams) -> Option<Coherence> {
    let first = records.first()?;
    let (r, q) = (first.inputs.len(), first.outputs.len());
    if r == 0 || q == 0 {
        return None;
    }
    let lens: Vec<usize> = records
        .iter()
        .map(|rec| rec.outputs.first().map_or(0, |c| c.len()))
        .collect();
    let count = |l: usize| lens.iter().map(|&n| segments_in(n, l)).sum::<usize>();
    let l = match params.segment {
        Some(l) => l.max(MIN_SEGMENT),
        None => {
            let mut l = MIN_SEGMENT;
            while l * 2 <= MAX_SEGMENT && count(l * 2) >= min_averages(r) {
                l *= 2;
            }
            l
        }
    };
    let n = count(l);
    if n < MIN_SEGMENTS {
        return None;
    }
    let bins = l / 2; // 1 ..= l / 2: the mean (bin 0) is removed from every segment.
    let window: Vec<f64> = (0..l)
        .map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / l as f64).cos())
        .collect();
    let fft = FftPlanner::<f64>::new().plan_fft_forward(l);
    // Per bin: S_uu (r x r, row major), S_uy (r per output), S_yy (per output).
    let mut suu = vec![c64::new(0.0, 0.0); bins * r * r];
    let mut suy = vec![c64::new(0.0, 0.0); bins * r * q];
    let mut syy = vec![0.0; bins * q];
    let spectrum = |x: &[f64]| -> Vec<c64> {
        let m = crate::offsets::mean(x);
        let mut buf: Vec<c64> = x
            .iter()
            .zip(&window)
            .map(|(v, w)| c64::new((v - m) * w, 0.0))
            .collect();
        fft.process(&mut buf);
        buf.truncate(bins + 1);
        buf.remove(0);
        buf
    };
    for (rec, &len) in records.iter().zip(&lens) {
        for s in 0..segments_in(len, l) {
            let at = s * (l / 2);
            let u: Vec<Vec<c64>> = rec
                .inputs
                .iter()
                .map(|c| spectrum(&c[at..at + l]))
                .collect();
            for (c, ch) in rec.outputs.iter().enumerate() {
                let y = spectrum(&ch[at..at + l]);
                for (k, yk) in y.iter().enumerate() {
                    syy[k * q + c] += yk.norm_sqr();
                    for (j, uj) in u.iter().enumerate() {
                        suy[(k * q + c) * r + j] += uj[k].conj() * yk;
                    }
                }
            }
            for k in 0..bins {
                for a in 0..r {
                    for b in 0..r {
                        suu[(k * r + a) * r + b] += u[a][k].conj() * u[b][k];
                    }
                }
            }
        }
    }
    // Coherent power per output, summed over the bins.
    let mut coherent = vec![0.0; q];
    for k in 0..bins {
        let s = Mat::<c64>::from_fn(r, r, |a, b| suu[(k * r + a) * r + b]);
        let trace: f64 = (0..r).map(|a| s[(a, a)].re).sum();
        if !(trace > 0.0 && trace.is_finite()) {
            continue; // No input power in this bin: nothing explained there.
        }
        // Diagonal loading: inputs that are (nearly) collinear in a bin explain what either
        // explains, as a pseudo-inverse would.
        let loaded = Mat::<c64>::from_fn(r, r, |a, b| {
            s[(a, b)]
                + if a == b {
                    c64::new(1e-9 * trace / r as f64, 0.0)
                } else {
                    c64::new(0.0, 0.0)
                }
        });
        let Ok(llt) = loaded.llt(faer::Side::Lower) else {
            continue;
        };
        let rhs = Mat::<c64>::from_fn(r, q, |j, c| suy[(k * q + c) * r + j]);
        let x = llt.solve(&rhs);
        for (c, out) in coherent.iter_mut().enumerate() {
            let p: f64 = (0..r).map(|j| (rhs[(j, c)].conj() * x[(j, c)]).re).sum();
            *out += p.max(0.0).min(syy[k * q + c]);
        }
    }
    // Welch's equivalent number of averages for a Hann window at half overlap.
    let n_eff = n as f64 / (1.0 + 2.0 * 0.167f64.powi(2));
    let bias = (r as f64 / n_eff).min(0.999);
    let explained = (0..q)
        .map(|c| {
            let total: f64 = (0..bins).map(|k| syy[k * q + c]).sum();
            if !(total > 0.0 && total.is_finite()) {
                return 0.0;
            }
            let raw = coherent[c] / total;
            ((raw - bias) / (1.0 - bias)).clamp(0.0, 1.0)
        })
        .collect();
    Some(Coherence {
        explained,
        segment: l,
        averages: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let g = Normal::new(0.0, 1.0).unwrap();
        (0..n).map(|_| g.sample(&mut rng)).collect()
    }

    /// `h * u` (a short FIR filter).
    fn filtered(h: &[f64], u: &[f64]) -> Vec<f64> {
        (0..u.len())
            .map(|k| {
                h.iter()
                    .enumerate()
                    .filter(|(i, _)| *i <= k)
                    .map(|(i, hi)| hi * u[k - i])
                    .sum()
            })
            .collect()
    }

    fn energy(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }

    #[test]
    fn the_share_explained_is_the_share_of_energy_the_inputs_drive() {
        // y1 = h1 * u1 + h2 * u2 + e with known shares; y2 pure noise; y3 noise-free.
        let n = 40_000;
        let (u1, u2) = (noise(n, 1), noise(n, 2));
        let a = filtered(&[0.0, 1.0, 0.6, -0.3, 0.1], &u1);
        let b = filtered(&[0.5, -0.8, 0.2], &u2);
        let e: Vec<f64> = noise(n, 3).iter().map(|v| 1.3 * v).collect();
        let y1: Vec<f64> = (0..n).map(|k| a[k] + b[k] + e[k]).collect();
        let driven = energy(&a) + energy(&b);
        let truth = driven / (driven + energy(&e));
        let y2 = noise(n, 4);
        let y3: Vec<f64> = (0..n).map(|k| a[k] - 2.0 * b[k] + 7.0).collect();
        let inputs: Vec<&[f64]> = vec![&u1, &u2];
        let outputs: Vec<&[f64]> = vec![&y1, &y2, &y3];
        let rec = IoRecord {
            inputs: &inputs,
            outputs: &outputs,
        };
        let c = coherence(&[rec], &CoherenceParams::default()).unwrap();
        assert!(c.averages >= min_averages(2), "{c:?}");
        assert!((truth - 0.55).abs() < 0.1, "truth {truth}");
        assert!((c.explained[0] - truth).abs() < 0.03, "{c:?} truth {truth}");
        assert!(c.explained[1] < 0.03, "{c:?}");
        assert!(c.explained[2] > 0.98, "{c:?}");
        // One input only: u2's share is then unexplained.
        let one: Vec<&[f64]> = vec![&u1];
        let rec1 = IoRecord {
            inputs: &one,
            outputs: &outputs,
        };
        let c1 = coherence(&[rec1], &CoherenceParams::default()).unwrap();
        let share1 = energy(&a) / (driven + energy(&e));
        assert!((c1.explained[0] - share1).abs() < 0.03, "{c1:?} {share1}");
    }

    #[test]
    fn weak_channels_are_the_poorly_explained_ones_weakest_first() {
        assert_eq!(weak(&[0.8, 0.19, 0.67, 0.88]), vec![1, 2]);
        assert_eq!(weak(&[0.66, 0.62, 0.62]), Vec::<usize>::new());
        // All poorly explained alike (a structure ringing longer than a segment): none.
        assert_eq!(weak(&[0.03, 0.02, 0.025]), Vec::<usize>::new());
        assert_eq!(weak(&[0.9, 0.55, 0.2]), vec![2, 1]);
        assert_eq!(weak(&[0.3, 0.21, 0.15]), vec![2]);
        assert_eq!(weak(&[]), Vec::<usize>::new());
    }

    #[test]
    fn records_too_short_or_without_inputs_give_none() {
        let u = noise(60, 1);
        let inputs: Vec<&[f64]> = vec![&u];
        let outputs: Vec<&[f64]> = vec![&u];
        let rec = IoRecord {
            inputs: &inputs,
            outputs: &outputs,
        };
        assert!(coherence(&[rec], &CoherenceParams::default()).is_none());
        let long = noise(2000, 1);
        let none: Vec<&[f64]> = vec![];
        let out: Vec<&[f64]> = vec![&long];
        let rec = IoRecord {
            inputs: &none,
            outputs: &out,
        };
        assert!(coherence(&[rec], &CoherenceParams::default()).is_none());
    }

    #[test]
    fn collinear_inputs_explain_what_either_does() {
        let n = 8000;
        let u = noise(n, 5);
        let twice: Vec<f64> = u.iter().map(|v| 2.0 * v).collect();
        let y = filtered(&[0.0, 1.0, 0.5], &u);
        let inputs: Vec<&[f64]> = vec![&u, &twice];
        let outputs: Vec<&[f64]> = vec![&y];
        let rec = IoRecord {
            inputs: &inputs,
            outputs: &outputs,
        };
        let c = coherence(&[rec], &CoherenceParams::default()).unwrap();
        assert!(c.explained[0] > 0.97 && c.explained[0] <= 1.0, "{c:?}");
    }
}
