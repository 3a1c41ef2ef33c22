//! What a calibrated detector can see, in the user's terms: how soon it detects a total
//! failure and a 50% loss of each actuator at its calibrated false-alarm rate, and the
//! smallest loss it detects within a given time.
//!
//! An actuator that delivers `1 - f` of its command leaves the residual `w_i + f s_i`
//! (method.md section 8). Two tests watch it:
//!
//! - the energy test ([`crate::alarm`]): windowed RMS over `W` samples against the threshold
//!   `T`. Over a window the healthy part's mean square is `sigma^2 chi2_nu / nu` (`nu` the
//!   calibration's effective degrees of freedom), the loss adds `f^2 S` (`S` the signature's
//!   mean square at the calibration's excitation), so the loss is caught 95% of the time
//!   within one window when `sigma^2 q_0.05(nu) / nu + f^2 S >= T^2`: from
//!   `f_E = sqrt(T^2 - sigma^2 q_0.05(nu) / nu) / sqrt(S)` on, within `W dt`.
//! - the delivered-fraction test ([`crate::delivered`]): each window `w` catches a loss from
//!   its `min_detectable_loss` on (95% of the time), within `w dt`.
//!
//! The time to detect a loss `f` is the shortest window of either test that catches it; the
//! smallest loss caught within `t` seconds is the smallest of the windows no longer than `t`.
//! Neither test has windows longer than its longest, so a loss no window catches is not
//! detected at any time (`None`): more healthy data (longer delivered-fraction windows are
//! calibrated once the records hold five of them), a lower false-alarm rate's price, or a
//! better model changes that.

use crate::Detector;
use serde::Serialize;

/// What one actuator's calibrated detector can see.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActuatorSensitivity {
    /// Input name.
    pub name: String,
    /// Seconds to detect a total failure (95% of the time); `None` if no window does.
    pub total_failure_s: Option<f64>,
    /// Seconds to detect a 50% loss; `None` if no window does.
    pub half_loss_s: Option<f64>,
    /// Per time bound (seconds), the smallest loss `1 - delivered` detected within it (95%
    /// of the time); `None` when no window is that short.
    pub smallest_loss: Vec<(f64, Option<f64>)>,
    /// The longest window of any test, s: no loss is detected later than this.
    pub longest_window_s: f64,
}

/// The time bounds [`sensitivity`] reports the smallest loss for, seconds.
pub const BOUNDS_S: [f64; 3] = [1.0, 10.0, 60.0];

/// Per window (seconds), the smallest loss it catches: the energy test's and the delivered
/// fraction's.
fn windows(det: &Detector, i: usize, contrast: Option<&[f64]>) -> Option<Vec<(f64, f64)>> {
    let cal = det.calibration.as_ref()?;
    let a = cal.actuators.get(i)?;
    let dt = det.dt;
    let mut out = Vec::new();
    let delivered = cal.delivered.as_ref().and_then(|d| d.actuators.get(i));
    // The signature's mean square per sample, at the calibration's excitation: from the
    // delivered-fraction calibration, or from the contrast measured with it.
    let s_ms = delivered
        .and_then(|d| d.windows.first())
        .map(|w| w.signature_energy / w.window as f64)
        .or_else(|| {
            contrast
                .and_then(|c| c.get(i))
                .map(|c| (c * a.healthy_rms).powi(2))
        });
    if let Some(s) = s_ms.filter(|s| *s > 0.0) {
        let sigma2 = a.healthy_rms * a.healthy_rms;
        let low = sigma2 * crate::stats::chi2_quantile(0.05, a.dof) / a.dof;
        let need = (a.threshold * a.threshold - low).max(0.0);
        let f = (need / s).sqrt();
        if f.is_finite() {
            out.push((cal.window as f64 * dt, f));
        }
    }
    if let Some(d) = delivered {
        for w in &d.windows {
            out.push((w.window as f64 * dt, w.min_detectable_loss));
        }
    }
    Some(out)
}

/// What the calibrated detector can see, per actuator; `None` without a calibration, or
/// without both a delivered-fraction test and `contrast` (the contrast per actuator on the
/// calibration records: the signature's level at their excitation).
pub fn sensitivity(det: &Detector, contrast: Option<&[f64]>) -> Option<Vec<ActuatorSensitivity>> {
    let cal = det.calibration.as_ref()?;
    if cal.delivered.is_none() && contrast.is_none_or(|c| c.len() != det.inputs.len()) {
        return None;
    }
    det.inputs
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let w = windows(det, i, contrast)?;
            let time_for = |f: f64| {
                w.iter()
                    .filter(|(_, loss)| *loss <= f)
                    .map(|(t, _)| *t)
                    .min_by(f64::total_cmp)
            };
            let smallest_loss = BOUNDS_S
                .iter()
                .map(|&b| {
                    let within = w
                        .iter()
                        .filter(|(t, _)| *t <= b * (1.0 + 1e-9))
                        .map(|(_, loss)| *loss)
                        .min_by(f64::total_cmp);
                    (b, within)
                })
                .collect();
            Some(ActuatorSensitivity {
                name: name.clone(),
                total_failure_s: time_for(1.0),
                half_loss_s: time_for(0.5),
                smallest_loss,
                longest_window_s: w.iter().map(|(t, _)| *t).fold(0.0, f64::max),
            })
        })
        .collect()
}

/// The default bound on the time to detect a total failure: 20 periods of the structure's
/// first mode (`first_hz`), at least 1 s.
pub fn default_max_detection_time(first_hz: Option<f64>) -> f64 {
    match first_hz {
        Some(f) if f.is_finite() && f > 0.0 => (20.0 / f).max(1.0),
        _ => 10.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::Calibration;
    use crate::delivered::{ActuatorDelivered, DeliveredCalibration, WindowCalibration};
    use rand::SeedableRng;

    fn detector() -> Detector {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let sys = testbeds::random::stable(&mut rng, 4, 1, 2, false, 0.9).unwrap();
        let mut det: Detector = imatrix::synthesize(&sys, &Default::default())
            .unwrap()
            .into();
        let mut cal = Calibration::for_tests(1, 1.0, 2.0, 1.8);
        cal.window = 32;
        cal.actuators[0].dof = 16.0;
        let window = |w: usize, loss: f64| WindowCalibration {
            window: w,
            variance_scale: 1.0,
            signature_energy: 9.0 * w as f64,
            healthy_sd: 0.1,
            threshold: 4.0,
            calibration_max: 3.0,
            min_detectable_loss: loss,
            signature_max: None,
        };
        cal.delivered = Some(DeliveredCalibration {
            windows: vec![10, 50, 100],
            hold: 10,
            actuators: vec![ActuatorDelivered {
                name: "u1".into(),
                bias: 0.0,
                windows: vec![window(10, 0.9), window(50, 0.4), window(100, 0.2)],
                residual_mean_square: None,
            }],
        });
        det.calibration = Some(cal);
        det
    }

    #[test]
    fn the_energy_test_and_the_windows_give_the_times_and_losses() {
        let mut det = detector();
        let dt = det.dt;
        let s = sensitivity(&det, None).unwrap();
        // The energy test by hand: sigma 1, T 2, nu 16, signature mean square 9.
        let low = crate::stats::chi2_quantile(0.05, 16.0) / 16.0;
        let f_e = ((4.0 - low) / 9.0).sqrt();
        assert!(f_e > 0.5 && f_e < 0.9, "{f_e}");
        // Total failure: the shortest delivered window (10 samples, loss 0.9) catches it
        // before the energy test's (32).
        assert_eq!(s[0].total_failure_s, Some(10.0 * dt));
        // A 50% loss: below f_e, so the first delivered window that catches it (50 samples).
        assert_eq!(s[0].half_loss_s, Some(50.0 * dt));
        assert_eq!(s[0].longest_window_s, 100.0 * dt);
        for (b, loss) in &s[0].smallest_loss {
            let want = [(32.0, f_e), (10.0, 0.9), (50.0, 0.4), (100.0, 0.2)]
                .iter()
                .filter(|(w, _)| w * dt <= *b)
                .map(|(_, l)| *l)
                .fold(f64::INFINITY, f64::min);
            assert_eq!(loss.unwrap_or(f64::INFINITY), want, "within {b} s");
        }
        // A threshold far above the signature and windows that catch nothing: undetected.
        det.calibration.as_mut().unwrap().actuators[0].threshold = 1e9;
        for w in &mut det
            .calibration
            .as_mut()
            .unwrap()
            .delivered
            .as_mut()
            .unwrap()
            .actuators[0]
            .windows
        {
            w.min_detectable_loss = 3.0;
        }
        let s = sensitivity(&det, None).unwrap();
        assert_eq!((s[0].total_failure_s, s[0].half_loss_s), (None, None));
        assert_eq!(default_max_detection_time(Some(0.5)), 40.0);
        assert_eq!(default_max_detection_time(Some(100.0)), 1.0);
    }
}
