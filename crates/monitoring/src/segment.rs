//! The stretch of a lit alarm that one loss explains best (method.md section 9, "a change
//! open").
//!
//! While a structure change lights the residuals, an actuator's alarm opens on the first
//! stretch the change lights, and the delivered-fraction test's short windows fire on the
//! change too (the truss with a longeron at 70%: its 0.1 s window at 9.26 and 9.64 s, before
//! a 50% loss from 10 s). The loss itself is where the residual follows the signature over a
//! long stretch: of every stretch `[a, b)` of the alarm, the one that maximises the
//! likelihood-ratio statistic of a gain change in it,
//!
//! ```text
//! T(a, b) = (sum_{a <= k < b} (e_k s_k - beta s_k^2))^2 / sum_{a <= k < b} s_k^2,
//! ```
//!
//! the epidemic change point of the residual's regression on the signature (the onset and
//! extent searches of [`crate::delivered`] are its one-sided forms). It grows with the
//! stretch's signature energy at the loss's rate, so a short burst of the change's
//! correlation never outweighs a sustained loss, and a stretch extends only over samples whose
//! own loss is more than half the stretch's.
//!
//! The products are kept per block of samples, one sample per block until [`MAX_BLOCKS`],
//! then pairs merged (blocks twice as long): the search is `O(MAX_BLOCKS^2)` at most, once per
//! alarm, and an alarm of any length keeps [`MAX_BLOCKS`] blocks.

/// Most blocks a trail keeps (beyond, blocks of twice as many samples).
pub const MAX_BLOCKS: usize = 4096;

/// The products `e s`, `s^2`, `e^2` of an alarm's samples, per block, oldest first.
#[derive(Debug, Clone)]
pub(crate) struct Trail {
    /// Samples per block.
    block: usize,
    /// Samples held (the last block is full when a multiple of `block`).
    samples: usize,
    sums: Vec<[f64; 3]>,
}

impl Trail {
    /// An empty trail.
    pub(crate) fn new() -> Self {
        Self {
            block: 1,
            samples: 0,
            sums: Vec::new(),
        }
    }

    /// Samples held.
    pub(crate) fn samples(&self) -> usize {
        self.samples
    }

    /// Appends one sample's products.
    pub(crate) fn push(&mut self, p: [f64; 3]) {
        match self.sums.last_mut() {
            Some(s) if self.samples % self.block != 0 => {
                for (a, b) in s.iter_mut().zip(p) {
                    *a += b;
                }
            }
            _ => {
                if self.sums.len() == MAX_BLOCKS {
                    self.merge();
                }
                self.sums.push(p);
            }
        }
        self.samples += 1;
    }

    /// Blocks twice as long: pairs merged (only when all [`MAX_BLOCKS`], an even number, are
    /// full, so every merged block is full too).
    fn merge(&mut self) {
        self.sums = self
            .sums
            .chunks_exact(2)
            .map(|c| [c[0][0] + c[1][0], c[0][1] + c[1][1], c[0][2] + c[1][2]])
            .collect();
        self.block *= 2;
    }

    /// The stretch `[a, b)` (samples from the oldest) of the first `len` samples that
    /// maximises `T(a, b)` with bias `beta`, whole blocks; `None` without signature energy.
    pub(crate) fn best(&self, len: usize, beta: f64) -> Option<(usize, usize)> {
        let len = len.min(self.samples());
        let blocks = len.div_ceil(self.block).min(self.sums.len());
        // Prefix sums of `e s - beta s^2` and `s^2` over blocks.
        let mut d = Vec::with_capacity(blocks + 1);
        let mut q = Vec::with_capacity(blocks + 1);
        let (mut sd, mut sq) = (0.0, 0.0);
        d.push(0.0);
        q.push(0.0);
        for s in &self.sums[..blocks] {
            sd += s[0] - beta * s[1];
            sq += s[1];
            d.push(sd);
            q.push(sq);
        }
        let mut best: Option<(f64, usize, usize)> = None;
        for b in 1..=blocks {
            for a in 0..b {
                let ss = q[b] - q[a];
                if ss <= 0.0 {
                    continue;
                }
                let t = (d[b] - d[a]).powi(2) / ss;
                if best.is_none_or(|(v, _, _)| t > v) {
                    best = Some((t, a, b));
                }
            }
        }
        best.map(|(_, a, b)| (a * self.block, (b * self.block).min(len)))
    }

    /// `(sum e s, sum s^2, sum e^2)` over the samples `[a, b)` (whole blocks).
    pub(crate) fn sums(&self, a: usize, b: usize) -> (f64, f64, f64) {
        let (a, b) = (a / self.block, b.div_ceil(self.block).min(self.sums.len()));
        let mut acc = (0.0, 0.0, 0.0);
        for s in self.sums.get(a..b).unwrap_or(&[]) {
            acc = (acc.0 + s[0], acc.1 + s[1], acc.2 + s[2]);
        }
        acc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(p: &[[f64; 3]], beta: f64) -> (usize, usize) {
        let mut best = (f64::NEG_INFINITY, 0, 0);
        for a in 0..p.len() {
            for b in a + 1..=p.len() {
                let d: f64 = p[a..b].iter().map(|v| v[0] - beta * v[1]).sum();
                let q: f64 = p[a..b].iter().map(|v| v[1]).sum();
                if q > 0.0 && d * d / q > best.0 {
                    best = (d * d / q, a, b);
                }
            }
        }
        (best.1, best.2)
    }

    fn products(n: usize, loss: std::ops::Range<usize>) -> Vec<[f64; 3]> {
        (0..n)
            .map(|k| {
                let s = (0.7 * k as f64).sin();
                let noise = 0.2 * (1.3 * k as f64 + 0.4).sin() * (0.11 * k as f64).cos();
                let e = noise + if loss.contains(&k) { 0.5 * s } else { 0.0 };
                [e * s, s * s, e * e]
            })
            .collect()
    }

    #[test]
    fn the_best_stretch_matches_brute_force_and_finds_the_loss() {
        let p = products(300, 100..200);
        let mut t = Trail::new();
        for v in &p {
            t.push(*v);
        }
        assert_eq!(t.samples(), 300);
        for beta in [0.0, 0.05] {
            let found = t.best(300, beta).unwrap();
            assert_eq!(found, brute(&p, beta));
            assert!(
                found.0.abs_diff(100) <= 3 && found.1.abs_diff(200) <= 3,
                "{found:?}"
            );
        }
        // Only the first 150 samples: the loss's first half.
        let (a, b) = t.best(150, 0.0).unwrap();
        assert!(a.abs_diff(100) <= 3 && b == 150, "{a} {b}");
        let s = t.sums(100, 200);
        let want: f64 = p[100..200].iter().map(|v| v[0]).sum();
        assert!((s.0 - want).abs() < 1e-12);
    }

    #[test]
    fn a_long_trail_merges_blocks_and_keeps_every_sample() {
        let n = 3 * MAX_BLOCKS + 5;
        let p = products(n, 2 * MAX_BLOCKS..3 * MAX_BLOCKS);
        let mut t = Trail::new();
        for v in &p {
            t.push(*v);
        }
        assert_eq!(t.samples(), n);
        assert_eq!(t.block, 4);
        assert!(t.sums.len() <= MAX_BLOCKS);
        let total = t.sums(0, n);
        let want: f64 = p.iter().map(|v| v[1]).sum();
        assert!((total.1 - want).abs() < 1e-9 * want);
        let (a, b) = t.best(n, 0.0).unwrap();
        assert!(a.abs_diff(2 * MAX_BLOCKS) <= 8, "{a}");
        assert!(b.abs_diff(3 * MAX_BLOCKS) <= 8, "{b}");
    }

    #[test]
    fn no_signature_no_stretch() {
        let mut t = Trail::new();
        for _ in 0..10 {
            t.push([0.0, 0.0, 1.0]);
        }
        assert_eq!(t.best(10, 0.0), None);
    }
}
