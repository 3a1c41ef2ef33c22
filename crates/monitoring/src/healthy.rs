//! What healthy records tell about a detector: its contrast (method.md section 8, "Scoring a
//! design without faulty data") and the calibration of both tests.
//!
//! On a healthy record the residual `e_i` is the healthy residual `w_i` alone, and the
//! signature `s_i` is computable from the command, so
//!
//! $$\text{contrast}_i = \frac{\mathrm{RMS}(s_i)}{\mathrm{RMS}(e_i)}$$
//!
//! is the residual RMS a total failure (`g = 0`, `e_i = s_i + w_i`, Eq. 17) would show over
//! the healthy residual RMS: measured without faulty data. On held-out data it ranks
//! identification settings honestly; a detector whose contrast is near 1 cannot tell a
//! failed actuator from a healthy one.

use crate::calibration::{Calibration, CalibrationError, CalibrationParams};
use crate::Detector;
use imatrix::Equations;

/// Per actuator, `RMS(s_i) / RMS(e_i)` pooled over records: `residuals[rec][actuator]` and
/// `signatures[rec][actuator]`, aligned. `0` for an actuator whose signature is zero,
/// infinite for one whose residual is zero (noise-free data) and whose signature is not.
pub fn contrast(residuals: &[Vec<Vec<f64>>], signatures: &[Vec<Vec<f64>>]) -> Vec<f64> {
    let r = residuals.first().map_or(0, Vec::len);
    (0..r)
        .map(|i| {
            let (mut ee, mut ss) = (0.0, 0.0);
            for (rec, sig) in residuals.iter().zip(signatures) {
                ee += rec[i].iter().map(|e| e * e).sum::<f64>();
                ss += sig[i].iter().map(|s| s * s).sum::<f64>();
            }
            if ss == 0.0 {
                0.0
            } else {
                (ss / ee).sqrt()
            }
        })
        .collect()
}

/// Calibrates both tests from healthy records: the energy test's thresholds
/// ([`crate::alarm::calibrate`]) and, when the records are long enough, the
/// delivered-fraction test ([`crate::delivered::calibrate`], with the same false-alarm
/// rate). Without the latter, the calibration holds the energy test alone, and the second
/// value says why.
pub fn calibrate(
    det: &Equations,
    residuals: &[Vec<Vec<f64>>],
    signatures: &[Vec<Vec<f64>>],
    params: &CalibrationParams,
) -> Result<(Calibration, Option<String>), CalibrationError> {
    let mut cal = crate::alarm::calibrate(det, residuals, params)?;
    let why = match crate::delivered::calibrate(
        &det.inputs,
        det.dt,
        residuals,
        signatures,
        params.false_alarm_rate,
        params.longest_window,
    ) {
        Ok(d) => {
            cal.delivered = Some(d);
            None
        }
        Err(why) => Some(why),
    };
    Ok((cal, why))
}

/// A calibration from healthy records and what they measured.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// Both tests' calibration (the energy test alone when `no_delivered` says why).
    pub calibration: Calibration,
    /// Per actuator, the contrast on the records ([`contrast`]).
    pub contrast: Vec<f64>,
    /// Why the delivered-fraction test is missing, if it is.
    pub no_delivered: Option<String>,
    /// The energy test of each sensor bank, calibrated on the same records.
    pub banks: Vec<Calibration>,
}

impl Calibrated {
    /// Puts the calibrations into the detector (and its banks).
    pub fn apply(self, det: &mut Detector) {
        det.calibration = Some(self.calibration);
        for (bank, cal) in det.sensor_banks.iter_mut().zip(self.banks) {
            bank.detector.calibration = Some(cal);
        }
    }
}

/// Calibrates the detector on healthy records it has monitored
/// ([`crate::monitor::monitor`]) and measures its contrast on them: what `fdi synthesize
/// --calibrate` and the Python package's `Detector.calibrate` do.
pub fn calibrate_monitored(
    det: &Detector,
    healthy: Vec<crate::monitor::Monitored>,
    params: &CalibrationParams,
) -> Result<Calibrated, CalibrationError> {
    let nb = det.sensor_banks.len();
    let mut per_bank: Vec<Vec<Vec<Vec<f64>>>> = vec![Vec::new(); nb];
    // Per bank and actuator, the signature energy summed over the records (`None` once a
    // record has none: one through the drift-tracking path).
    let mut bank_energy: Vec<Option<Vec<f64>>> = vec![Some(vec![0.0; det.inputs.len()]); nb];
    let mut residuals = Vec::with_capacity(healthy.len());
    let mut signatures = Vec::with_capacity(healthy.len());
    let mut runs = vec![0usize; det.outputs.len()];
    let mut hits = runs.clone();
    for m in healthy {
        for (l, &k) in runs.iter_mut().zip(&m.longest_runs) {
            *l = (*l).max(k);
        }
        for (l, &k) in hits.iter_mut().zip(&m.rail_hits) {
            *l = (*l).max(k);
        }
        for (b, slot) in bank_energy.iter_mut().enumerate() {
            match (slot.as_mut(), m.bank_signature_energy.get(b)) {
                (Some(sum), Some(e)) if e.len() == sum.len() => {
                    sum.iter_mut().zip(e).for_each(|(x, v)| *x += v);
                }
                _ => *slot = None,
            }
        }
        for (b, e) in m.bank_residuals.into_iter().enumerate() {
            if let Some(slot) = per_bank.get_mut(b) {
                slot.push(e);
            }
        }
        residuals.push(m.residuals);
        signatures.push(m.signatures);
    }
    let contrast = contrast(&residuals, &signatures);
    let (mut calibration, no_delivered) = calibrate(det, &residuals, &signatures, params)?;
    calibration.health = Some(crate::health::HealthLimits::from_healthy(runs, hits));
    for (a, &c) in calibration.actuators.iter_mut().zip(&contrast) {
        a.contrast = c.is_finite().then_some(c);
    }
    let banks = det
        .sensor_banks
        .iter()
        .zip(&per_bank)
        .zip(&bank_energy)
        .map(|((bank, res), energy)| {
            let mut cal = crate::alarm::calibrate(&bank.detector, res, params)?;
            if let Some(energy) = energy {
                for (i, a) in cal.actuators.iter_mut().enumerate() {
                    let ee: f64 = res
                        .iter()
                        .map(|rec| rec[i].iter().map(|e| e * e).sum::<f64>())
                        .sum();
                    let c = (energy[i] / ee).sqrt();
                    a.contrast = c.is_finite().then_some(c);
                }
            }
            Ok(cal)
        })
        .collect::<Result<Vec<_>, CalibrationError>>()?;
    Ok(Calibrated {
        calibration,
        contrast,
        no_delivered,
        banks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contrast_is_the_rms_ratio_pooled_over_records() {
        // Record 1: e = [1, 1], s = [3, 3]; record 2: e = [2], s = [0]. Pooled:
        // sum s^2 = 18, sum e^2 = 6, ratio sqrt(3).
        let res = vec![vec![vec![1.0, -1.0]], vec![vec![2.0]]];
        let sig = vec![vec![vec![3.0, 3.0]], vec![vec![0.0]]];
        let c = contrast(&res, &sig);
        assert!((c[0] - 3f64.sqrt()).abs() < 1e-15);
        assert_eq!(contrast(&[vec![vec![1.0]]], &[vec![vec![0.0]]]), vec![0.0]);
        assert_eq!(
            contrast(&[vec![vec![0.0]]], &[vec![vec![1.0]]]),
            vec![f64::INFINITY]
        );
    }
}
