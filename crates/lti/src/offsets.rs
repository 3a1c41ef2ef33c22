//! The operating point: each channel's mean over healthy records, which identification and
//! detection work about.
//!
//! Laboratory and monitoring records carry offsets (a sensor's zero, a load cell's preload,
//! a gravity component) that are no response of the structure to the inputs. A linear model
//! of the structure holds for the deviations from the operating point, so every record is
//! identified with its own means removed ([`centred`]), and a detector removes the healthy
//! means it was calibrated with ([`OperatingPoint::remove`]) from every record it monitors.

use crate::IoRecord;

/// Each channel's mean and its RMS about the mean, over healthy records (sample-weighted).
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingPoint {
    /// Per input, its mean.
    pub inputs: Vec<f64>,
    /// Per output, its mean.
    pub outputs: Vec<f64>,
    /// Per input, its RMS about its record's mean (the scale an offset is judged by).
    pub input_rms: Vec<f64>,
    /// Per output, the same.
    pub output_rms: Vec<f64>,
}

/// The mean of `x` (0 for an empty slice).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

impl OperatingPoint {
    /// The operating point of the records: each channel's mean over all their samples, and
    /// its RMS about each record's own mean (so that offsets that differ between records do
    /// not count as signal). `None` without records or samples.
    pub fn of(records: &[IoRecord<'_>]) -> Option<Self> {
        let first = records.first()?;
        let total: usize = records
            .iter()
            .map(|r| r.outputs.first().map_or(0, |c| c.len()))
            .sum();
        if total == 0 {
            return None;
        }
        // Per channel (an input when `input`), its mean and its RMS about each record's mean.
        let stats = |input: bool, c: usize| -> (f64, f64) {
            let (mut sum, mut sq) = (0.0, 0.0);
            for rec in records {
                let x = if input { rec.inputs[c] } else { rec.outputs[c] };
                let m = mean(x);
                sum += m * x.len() as f64;
                sq += x.iter().map(|v| (v - m) * (v - m)).sum::<f64>();
            }
            (sum / total as f64, (sq / total as f64).sqrt())
        };
        let (inputs, input_rms) = (0..first.inputs.len()).map(|j| stats(true, j)).unzip();
        let (outputs, output_rms) = (0..first.outputs.len()).map(|c| stats(false, c)).unzip();
        Some(Self {
            inputs,
            outputs,
            input_rms,
            output_rms,
        })
    }

    /// The record's channels with the operating point removed (outputs, then inputs).
    pub fn remove(&self, outputs: &[&[f64]], inputs: &[&[f64]]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let sub = |x: &[f64], m: f64| x.iter().map(|v| v - m).collect::<Vec<f64>>();
        (
            outputs
                .iter()
                .zip(&self.outputs)
                .map(|(x, &m)| sub(x, m))
                .collect(),
            inputs
                .iter()
                .zip(&self.inputs)
                .map(|(x, &m)| sub(x, m))
                .collect(),
        )
    }

    /// Whether every entry is finite and the lengths are `r` inputs and `q` outputs.
    pub fn fits(&self, r: usize, q: usize) -> bool {
        self.inputs.len() == r
            && self.input_rms.len() == r
            && self.outputs.len() == q
            && self.output_rms.len() == q
            && self
                .inputs
                .iter()
                .chain(&self.outputs)
                .chain(&self.input_rms)
                .chain(&self.output_rms)
                .all(|v| v.is_finite())
    }
}

/// Runs `f` on the records with each channel's own mean removed (per record): what
/// identification works on, so that offsets that differ between records do not enter the
/// model.
pub fn centred<T>(io: &[IoRecord<'_>], f: impl FnOnce(&[IoRecord<'_>]) -> T) -> T {
    crate::with_mapped(
        io,
        |_, _, c| {
            let m = mean(c);
            c.iter().map(|v| v - m).collect()
        },
        f,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_operating_point_is_the_sample_weighted_mean_and_the_spread_about_each_record() {
        let (u1, y1) = (vec![1.0, 3.0], vec![10.0, 12.0]);
        let (u2, y2) = (vec![5.0, 5.0, 5.0, 5.0], vec![0.0, 2.0, 0.0, 2.0]);
        let (i1, o1) = ([u1.as_slice()], [y1.as_slice()]);
        let (i2, o2) = ([u2.as_slice()], [y2.as_slice()]);
        let recs = [
            IoRecord {
                inputs: &i1,
                outputs: &o1,
            },
            IoRecord {
                inputs: &i2,
                outputs: &o2,
            },
        ];
        let op = OperatingPoint::of(&recs).unwrap();
        // Means: (2 * 2 + 4 * 5) / 6 = 4 and (2 * 11 + 4 * 1) / 6 = 26 / 6.
        assert!((op.inputs[0] - 4.0).abs() < 1e-15);
        assert!((op.outputs[0] - 26.0 / 6.0).abs() < 1e-15);
        // About each record's mean: input deviations (-1, 1, 0, 0, 0, 0), output all +-1.
        assert!((op.input_rms[0] - (2.0f64 / 6.0).sqrt()).abs() < 1e-15);
        assert!((op.output_rms[0] - 1.0).abs() < 1e-15);
        assert!(op.fits(1, 1) && !op.fits(2, 1));
        let (y, u) = op.remove(&[&[5.0]], &[&[4.0]]);
        assert!((y[0][0] - (5.0 - 26.0 / 6.0)).abs() < 1e-15 && u[0][0] == 0.0);
        centred(&recs, |c| {
            assert_eq!(c[0].inputs[0], &[-1.0, 1.0]);
            assert_eq!(c[1].outputs[0], &[-1.0, 1.0, -1.0, 1.0]);
        });
        assert!(OperatingPoint::of(&[]).is_none());
    }
}
