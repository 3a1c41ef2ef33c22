//! The statistics the calibrations share: quantiles of the normal and chi-square laws
//! (statrs: the exact laws, not an approximation) and the limits both tests observe.

/// The calibration threshold is at least this many times the largest windowed RMS seen on
/// the calibration records.
pub const CALIBRATION_MARGIN: f64 = 1.25;

/// The longest window (and hold) of the alarm statistic, samples: `2^22`, 70 minutes at
/// 1 kHz. The statistic keeps its window in memory (8 bytes a sample per actuator), so a
/// longer one is refused rather than allocated.
pub const MAX_WINDOW: usize = 1 << 22;

/// Standard normal quantile `Phi^-1(p)`, `p` in `(0, 1)` (statrs: the inverse error
/// function, accurate to rounding).
pub fn normal_quantile(p: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    // The standard normal's parameters are valid: construction cannot fail.
    Normal::new(0.0, 1.0).map_or(f64::NAN, |n| n.inverse_cdf(p.clamp(1e-300, 1.0 - 1e-16)))
}

/// Chi-square quantile with `nu > 0` (possibly fractional) degrees of freedom (statrs:
/// bisection and Newton steps on the regularized incomplete gamma function).
pub fn chi2_quantile(p: f64, nu: f64) -> f64 {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    match ChiSquared::new(nu) {
        Ok(chi2) => chi2.inverse_cdf(p.clamp(0.0, 1.0 - 1e-16)),
        Err(_) => f64::NAN,
    }
}
