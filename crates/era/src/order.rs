//! Choosing the model order from the Hankel singular values.

/// Relative level below which a Hankel singular value counts as rounding.
pub const ROUNDING_FLOOR: f64 = 1e-12;

/// The model order chosen from the Hankel singular values `s_1 >= s_2 >= ...`:
///
/// 1. if some fall below `ROUNDING_FLOOR * s_1` (noise-free data of a finite-order system),
///    the number above it;
/// 2. otherwise the `n` at the largest gap, maximising `s_n / s_(n+1)` over
///    `n = 1 .. len-1`; the smallest such `n` wins a tie.
///
/// With noisy data whose singular values do have a gap, it separates the modes that stand
/// above the noise from the noise; those that decay without one put the largest ratio in the
/// rounding of the tail, so `sysid`'s default order uses [`choose_order_stable`] on noisy
/// data instead. Modal-test practice confirms the order with a stabilization diagram (consistent
/// frequencies, damping and shapes over a sweep of orders). Pass the order explicitly when
/// you know it.
pub fn choose_order(singular_values: &[f64]) -> usize {
    let s = singular_values;
    let Some(&s1) = s.first() else { return 0 };
    if s1 <= 0.0 {
        return 0;
    }
    let kept = numerical_rank(s);
    if kept < s.len() || kept <= 1 {
        return kept;
    }
    let mut best = (1, 0.0f64);
    for n in 1..kept {
        let ratio = s[n - 1] / s[n];
        if ratio > best.1 {
            best = (n, ratio);
        }
    }
    best.0
}

/// The order at a rounding cliff of the singular values (noise-free data of a finite-order
/// system): the count above `ROUNDING_FLOOR * s_1`, when the first value below it is at
/// least [`CLIFF_RATIO`] times smaller than the one before. Noisy data whose singular values
/// decay smoothly into rounding (a rank-deficient least squares, quantised records) have no
/// cliff: `None`.
pub fn rounding_cliff(singular_values: &[f64]) -> Option<usize> {
    let s = singular_values;
    let s1 = *s.first()?;
    if s1 <= 0.0 {
        return None;
    }
    let k = numerical_rank(s);
    (k > 0 && k < s.len() && s[k - 1] >= CLIFF_RATIO * s[k]).then_some(k)
}

/// The numerical rank of a matrix of singular values `s` (largest first): how many are
/// above the rounding of the largest (`ROUNDING_FLOOR s_1`), the orders a realization can
/// take; the rounding cliff's order where there is one.
pub fn numerical_rank(s: &[f64]) -> usize {
    let Some(&s1) = s.first() else { return 0 };
    s.iter().take_while(|&&v| v > ROUNDING_FLOOR * s1).count()
}

/// How sharp a rounding cliff is: the drop at it, at least `1e4` (a smooth decay drops by
/// a few times per singular value; noise-free data by ten orders of magnitude).
pub const CLIFF_RATIO: f64 = 1e4;

/// The smallest order of a stabilization sweep that holds at least `fraction` of the most
/// consistent modes any order of it holds: poles classed stable (frequency, damping and
/// shape as at the previous order) and decaying. Physical modes line up across orders and
/// noise modes wander, so the count grows while orders add physical modes and levels off
/// once they are all in; the first order near the plateau keeps them without the noise
/// modes (often unstable) that larger orders add. `None` when no order has a consistent mode.
pub fn choose_order_stable(
    stab: &crate::stabilization::Stabilization,
    fraction: f64,
) -> Option<usize> {
    use crate::stabilization::PoleClass;
    let counts: Vec<usize> = stab
        .poles
        .iter()
        .map(|p| {
            p.iter()
                .filter(|x| x.class == PoleClass::Stable && x.damping_ratio > 0.0)
                .count()
        })
        .collect();
    let best = counts.iter().copied().max().filter(|&m| m > 0)?;
    stab.orders
        .iter()
        .zip(&counts)
        .find(|(_, &c)| c as f64 >= fraction * best as f64)
        .map(|(&n, _)| n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_largest_gap() {
        assert_eq!(choose_order(&[10.0, 9.0, 5.0, 4.0, 0.1, 0.09, 0.08]), 4);
        assert_eq!(choose_order(&[1.0, 1e-15, 1e-16]), 1);
        assert_eq!(choose_order(&[3.0, 2.0, 1.0, 1e-20, 0.0]), 3);
        assert_eq!(choose_order(&[1.0, 1e-6, 1e-9, 1e-13]), 3);
        assert_eq!(choose_order(&[]), 0);
    }

    #[test]
    fn a_cliff_is_a_sharp_drop_into_rounding() {
        assert_eq!(rounding_cliff(&[3.0, 2.0, 1.0, 1e-14, 1e-15]), Some(3));
        // A smooth decay into rounding (ratios of a few) is no cliff.
        let smooth: Vec<f64> = (0..40).map(|k| 0.4f64.powi(k)).collect();
        assert_eq!(rounding_cliff(&smooth), None);
        assert_eq!(rounding_cliff(&[1.0, 0.5]), None);
        assert_eq!(rounding_cliff(&[]), None);
    }
}
