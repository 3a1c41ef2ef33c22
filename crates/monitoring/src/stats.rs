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

/// The mean of a normal law `N(mu, sigma^2)` truncated to `[lo, hi]`:
/// `mu + sigma (phi(a) - phi(b)) / (Phi(b) - Phi(a))`, `a = (lo - mu) / sigma`,
/// `b = (hi - mu) / sigma`. `mu` clamped to the interval where the law puts next to nothing
/// in it (or `sigma` is not positive and finite), the interval's middle for an infinite
/// `sigma`.
pub fn truncated_normal_mean(mu: f64, sigma: f64, lo: f64, hi: f64) -> f64 {
    use statrs::distribution::{Continuous, ContinuousCDF, Normal};
    if sigma == f64::INFINITY {
        return 0.5 * (lo + hi);
    }
    let clamped = mu.clamp(lo, hi);
    if !(sigma.is_finite() && sigma > 0.0 && mu.is_finite()) {
        return clamped;
    }
    let Ok(n) = Normal::new(0.0, 1.0) else {
        return clamped;
    };
    let (a, b) = ((lo - mu) / sigma, (hi - mu) / sigma);
    // The upper tail's mass where both bounds lie above the mean, for precision.
    let mass = if a > 0.0 {
        n.cdf(-a) - n.cdf(-b)
    } else {
        n.cdf(b) - n.cdf(a)
    };
    if mass.is_nan() || mass < 1e-12 {
        return clamped;
    }
    (mu + sigma * (n.pdf(a) - n.pdf(b)) / mass).clamp(lo, hi)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_truncated_normal_mean_matches_its_closed_forms() {
        // Symmetric about the mean: the mean itself.
        assert!((truncated_normal_mean(1.0, 0.04, 0.95, 1.05) - 1.0).abs() < 1e-15);
        // Far inside: untouched.
        assert!((truncated_normal_mean(1.0115, 0.0087, 0.95, 1.05) - 1.0115).abs() < 1e-6);
        // Half a normal: the mean plus sigma sqrt(2 / pi).
        let half = truncated_normal_mean(0.0, 1.0, 0.0, 40.0);
        assert!(
            (half - (2.0 / std::f64::consts::PI).sqrt()).abs() < 1e-12,
            "{half}"
        );
        // Both bounds in the upper tail: phi(3) / Phi(-3).
        let tail = truncated_normal_mean(0.0, 1.0, 3.0, 50.0);
        assert!((tail - 3.283_10).abs() < 1e-5, "{tail}");
        // The search at the range's end with a standard error near the range.
        let m = truncated_normal_mean(0.95, 0.04, 0.95, 1.05);
        assert!((0.975..0.985).contains(&m), "{m}");
        // No information: the middle; no spread: the clamped estimate.
        assert_eq!(truncated_normal_mean(0.9, f64::INFINITY, 0.95, 1.05), 1.0);
        assert_eq!(truncated_normal_mean(0.9, 0.0, 0.95, 1.05), 0.95);
    }
}
