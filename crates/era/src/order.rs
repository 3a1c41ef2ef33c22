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
/// With noisy data the largest gap separates the modes that stand above the noise from the
/// noise; modal-test practice confirms the order with a stabilization diagram (consistent
/// frequencies, damping and shapes over a sweep of orders). Pass the order explicitly when
/// you know it.
pub fn choose_order(singular_values: &[f64]) -> usize {
    let s = singular_values;
    let Some(&s1) = s.first() else { return 0 };
    if s1 <= 0.0 {
        return 0;
    }
    let kept = s.iter().take_while(|&&v| v > ROUNDING_FLOOR * s1).count();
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
}
