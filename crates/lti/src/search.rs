//! Bisection for the limits that error messages report ("the largest horizon within the
//! limit is ...").

/// The largest `k` in `lo..=hi` with `holds(k)`, for a test that holds up to some `k` and
/// fails after it; `None` if it fails at `lo`. `O(log(hi - lo))` evaluations.
pub fn largest_holding(lo: usize, hi: usize, holds: impl Fn(usize) -> bool) -> Option<usize> {
    if lo > hi || !holds(lo) {
        return None;
    }
    if holds(hi) {
        return Some(hi);
    }
    // holds(lo), !holds(hi)
    let (mut lo, mut hi) = (lo, hi);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if holds(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

#[cfg(test)]
mod tests {
    use super::largest_holding;

    #[test]
    fn finds_the_last_k_that_holds() {
        for limit in [0usize, 1, 2, 7, 100, 1000] {
            let got = largest_holding(1, 1000, |k| k * k <= limit);
            let brute = (1..=1000).rev().find(|k| k * k <= limit);
            assert_eq!(got, brute, "limit {limit}");
        }
        assert_eq!(largest_holding(0, usize::MAX, |k| k < 12345), Some(12344));
        assert_eq!(largest_holding(5, 4, |_| true), None);
    }
}
