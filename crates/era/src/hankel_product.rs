//! Products of the block Hankel matrix `H(0)` with a few hundred columns, by FFT.
//!
//! The Gram path ([`crate::leading::gram_svd_by`]) takes the other side's singular vectors
//! from the kept ones, `U = H V S^-1` (or `V = H' U S^-1`): a dense product of
//! `2 alpha q beta r k` flops (4.8 GFLOP for the 400 vectors of a three-output record at the
//! defaults, 0.07-0.15 s on two cores). Block `(a, b)` of `H(0)` is `Y_(a+b+1)`, so
//! each output channel of `H x` is a sum of correlations of the Markov parameters' sequences
//! with the input channels of `x`:
//!
//! $$(H x)_{a q + c} = \sum_{d < r} \sum_{b < \beta} h_{cd}(a + b)\, x_{b r + d},
//!   \quad h_{cd}(t) = Y_{t+1}(c, d),$$
//!
//! which is entry `a + beta - 1` of the circular convolution of `h_cd` with `x_d` reversed,
//! taken by FFT over `P >= alpha + beta - 1` points (no wrap-around reaches those entries),
//! and likewise `H' u` with the roles of the two sides swapped. Two real columns go through
//! one complex transform (the first as the real part, the second as the imaginary: `h` is
//! real, so the two convolutions do not mix), so a pair of columns costs `r + q` transforms
//! of `P` points and `q r P` complex products, `O((q + r) P log P)` where the dense
//! product takes `2 alpha q beta r` per pair. The rounding is that of the transforms, about
//! `eps log2(P)` of the operator's largest gain `max |sum_t h(t) e^(-i w t)|` times `|x|`,
//! the scale of the dense product's own rounding (`tests::the_products_are_the_dense_ones`).
//! The columns go in fixed blocks on rayon's threads, each pair's arithmetic the same on any
//! number of threads.

use faer::{Mat, MatRef};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Columns per block on rayon's threads: fixed, and even (a pair never straddles blocks).
const BLOCK_COLUMNS: usize = 32;

/// `H(0)` of `alpha x beta` blocks of the Markov parameters as an operator, its products with
/// columns by FFT.
pub struct HankelProduct {
    q: usize,
    r: usize,
    alpha: usize,
    beta: usize,
    /// The transforms' length `P`.
    points: usize,
    /// The transform of `h_cd` over `P` points, at `c r + d`, scaled by `1 / P` (the inverse
    /// transform's normalization).
    spectra: Vec<Vec<Complex<f64>>>,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
}

/// The smallest `2^i 3^j` at or above `n` (transforms of such lengths take rustfft's fastest
/// butterflies): the transforms' length for `alpha x beta` blocks is
/// `smooth_length(alpha + beta - 1)`.
pub fn smooth_length(n: usize) -> usize {
    let mut best = n.max(1).next_power_of_two();
    let mut three = 1;
    while three < best {
        let mut p = three;
        while p < n {
            p *= 2;
        }
        best = best.min(p);
        three *= 3;
    }
    best
}

impl HankelProduct {
    /// The operator of [`crate::hankel`]`(markov, alpha, beta, 0)`; `markov` holds
    /// `Y_0 ..= Y_(alpha + beta - 1)` at least.
    pub fn new(markov: &[Mat<f64>], alpha: usize, beta: usize) -> Self {
        let (q, r) = (markov[0].nrows(), markov[0].ncols());
        let lags = (alpha + beta).saturating_sub(1);
        debug_assert!(markov.len() > lags);
        let points = smooth_length(lags);
        debug_assert_eq!(points, Self::transform_length(alpha, beta));
        let mut planner = FftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(points);
        let inverse = planner.plan_fft_inverse(points);
        let scale = 1.0 / points as f64;
        let mut scratch = vec![Complex::default(); forward.get_inplace_scratch_len()];
        let spectra = (0..q * r)
            .map(|cd| {
                let (c, d) = (cd / r, cd % r);
                let mut h: Vec<Complex<f64>> = (0..points)
                    .map(|t| {
                        let v = if t < lags { markov[t + 1][(c, d)] } else { 0.0 };
                        Complex::new(v * scale, 0.0)
                    })
                    .collect();
                forward.process_with_scratch(&mut h, &mut scratch);
                h
            })
            .collect();
        Self {
            q,
            r,
            alpha,
            beta,
            points,
            spectra,
            forward,
            inverse,
        }
    }

    /// The transforms' length `P` for `alpha x beta` blocks.
    pub fn transform_length(alpha: usize, beta: usize) -> usize {
        smooth_length((alpha + beta).saturating_sub(1))
    }

    /// The flops of a product with `k` columns: `ceil(k / 2)` pairs, each `q + r` transforms
    /// of `P` points (about `5 P log2 P` each) and `q r P` complex products (8 each).
    pub fn product_flops(q: usize, r: usize, alpha: usize, beta: usize, k: usize) -> f64 {
        let p = Self::transform_length(alpha, beta) as f64;
        k.div_ceil(2) as f64 * ((q + r) as f64 * 5.0 * p * p.log2() + 8.0 * (q * r) as f64 * p)
    }

    /// `H x` (`x`: `beta r` rows).
    pub fn times(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        debug_assert_eq!(x.nrows(), self.beta * self.r);
        self.apply(x, false)
    }

    /// `H' u` (`u`: `alpha q` rows).
    pub fn transpose_times(&self, u: MatRef<'_, f64>) -> Mat<f64> {
        debug_assert_eq!(u.nrows(), self.alpha * self.q);
        self.apply(u, true)
    }

    /// Rows of `H`: `alpha q`.
    pub fn nrows(&self) -> usize {
        self.alpha * self.q
    }

    /// Columns of `H`: `beta r`.
    pub fn ncols(&self) -> usize {
        self.beta * self.r
    }

    /// `H x`, or `H' x` where `transpose`: the columns in blocks of [`BLOCK_COLUMNS`] on
    /// rayon's threads, joined in order.
    fn apply(&self, x: MatRef<'_, f64>, transpose: bool) -> Mat<f64> {
        // The side summed over (`x`'s channels and blocks) and the side made.
        let (ins, count_in, outs, count_out) = if transpose {
            (self.q, self.alpha, self.r, self.beta)
        } else {
            (self.r, self.beta, self.q, self.alpha)
        };
        let k = x.ncols();
        if count_in == 0 || count_out == 0 {
            // An empty sum, or nothing to make.
            return Mat::zeros(count_out * outs, k);
        }
        crate::leading::joined_column_blocks(count_out * outs, k, BLOCK_COLUMNS, |j0, w| {
            let mut out = Mat::<f64>::zeros(count_out * outs, w);
            let p = self.points;
            let mut scratch = vec![
                Complex::default();
                self.forward
                    .get_inplace_scratch_len()
                    .max(self.inverse.get_inplace_scratch_len())
            ];
            let mut inputs = vec![vec![Complex::<f64>::default(); p]; ins];
            let mut sum = vec![Complex::<f64>::default(); p];
            for j in (0..w).step_by(2) {
                let second = j + 1 < w;
                // Channel `e` of the pair, reversed: entry `count_in - 1 - b` is block
                // `b`'s, the first column real, the second imaginary.
                for (e, input) in inputs.iter_mut().enumerate() {
                    input.fill(Complex::default());
                    for b in 0..count_in {
                        let i = b * ins + e;
                        let im = if second { x[(i, j0 + j + 1)] } else { 0.0 };
                        input[count_in - 1 - b] = Complex::new(x[(i, j0 + j)], im);
                    }
                    self.forward.process_with_scratch(input, &mut scratch);
                }
                for o in 0..outs {
                    sum.fill(Complex::default());
                    for (e, input) in inputs.iter().enumerate() {
                        let (c, d) = if transpose { (e, o) } else { (o, e) };
                        let h = &self.spectra[c * self.r + d];
                        for ((s, a), b) in sum.iter_mut().zip(h).zip(input) {
                            *s += a * b;
                        }
                    }
                    self.inverse.process_with_scratch(&mut sum, &mut scratch);
                    for a in 0..count_out {
                        let z = sum[a + count_in - 1];
                        out[(a * outs + o, j)] = z.re;
                        if second {
                            out[(a * outs + o, j + 1)] = z.im;
                        }
                    }
                }
            }
            out
        })
    }
}

impl crate::leading::Products for HankelProduct {
    fn nrows(&self) -> usize {
        HankelProduct::nrows(self)
    }
    fn ncols(&self) -> usize {
        HankelProduct::ncols(self)
    }
    fn times(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        HankelProduct::times(self, x)
    }
    fn transpose_times(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        HankelProduct::transpose_times(self, x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seeded values in `[-1, 1)`.
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        move || rng.random_range(-1.0..1.0)
    }

    #[test]
    fn the_lengths_are_the_smallest_smooth_ones() {
        let want = [
            (1, 1),
            (2, 2),
            (5, 6),
            (7, 8),
            (10, 12),
            (13, 16),
            (1999, 2048),
        ];
        for (n, p) in want {
            assert_eq!(smooth_length(n), p, "{n}");
        }
        assert_eq!(smooth_length(2304), 2304);
        assert_eq!(smooth_length(2305), 2592);
        assert_eq!(smooth_length(2999), 3072);
        // The defaults' 1000 x 1000 blocks: 2048 points; 400 columns are 200 pairs of
        // four transforms (11 levels) and four spectra's products.
        assert_eq!(HankelProduct::transform_length(1000, 1000), 2048);
        let want = 200.0 * (4.0 * 5.0 * 2048.0 * 11.0 + 8.0 * 4.0 * 2048.0);
        assert_eq!(HankelProduct::product_flops(2, 2, 1000, 1000, 400), want);
    }

    /// `H x` and `H' u` by FFT against the dense products with [`crate::hankel`]'s matrix:
    /// tall and wide, one and several channels, an odd number of columns (a last column
    /// without its pair) and more than a block of them, decaying and noisy Markov parameters.
    /// Within `1e-13` of the scale `sum |H_ij| |x_j|` of each row (a wrong lag or a
    /// reversal off by one is off by the entries' size).
    #[test]
    fn the_products_are_the_dense_ones() {
        let cases = [
            (1, 1, 7, 5, 3),
            (3, 2, 40, 30, 37),
            (2, 3, 25, 60, 70),
            (2, 2, 100, 100, 65),
        ];
        for (seed, &(q, r, alpha, beta, k)) in cases.iter().enumerate() {
            let markov = crate::decaying_markov(q, r, alpha + beta + 3, 0.97, 1e-2);
            let h = crate::hankel(&markov, alpha, beta, 0);
            let op = HankelProduct::new(&markov, alpha, beta);
            let mut next = uniform(seed as u64 + 11);
            for transpose in [false, true] {
                let (a, rows) = if transpose {
                    (h.transpose().to_owned(), alpha * q)
                } else {
                    (h.clone(), beta * r)
                };
                let x = Mat::from_fn(rows, k, |_, _| next());
                let want = &a * &x;
                let got = if transpose {
                    op.transpose_times(x.as_ref())
                } else {
                    op.times(x.as_ref())
                };
                assert_eq!((got.nrows(), got.ncols()), (want.nrows(), want.ncols()));
                for j in 0..k {
                    for i in 0..a.nrows() {
                        let scale: f64 = (0..rows).map(|t| (a[(i, t)] * x[(t, j)]).abs()).sum();
                        let d = (got[(i, j)] - want[(i, j)]).abs();
                        assert!(
                            d <= 1e-13 * scale,
                            "q={q} r={r} {alpha}x{beta} transpose={transpose} ({i}, {j}): \
                             off by {d:e} of {scale:e}"
                        );
                    }
                }
            }
        }
    }

    /// No blocks on the side summed over: an empty sum, not a panic.
    #[test]
    fn an_empty_side_gives_zeros() {
        let markov = crate::decaying_markov(2, 3, 10, 0.9, 0.0);
        let op = HankelProduct::new(&markov, 4, 0);
        assert_eq!(
            op.times(Mat::<f64>::zeros(0, 3).as_ref()),
            Mat::<f64>::zeros(8, 3)
        );
        assert_eq!(
            op.transpose_times(Mat::<f64>::zeros(8, 2).as_ref()).nrows(),
            0
        );
    }

    /// The blocks of columns on rayon's threads: the same bits on one thread and on three.
    #[test]
    fn the_products_do_not_depend_on_the_threads() {
        let markov = crate::decaying_markov(3, 2, 300, 0.99, 1e-2);
        let op = HankelProduct::new(&markov, 150, 140);
        let mut next = uniform(5);
        let x = Mat::from_fn(280, 101, |_, _| next());
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| op.times(x.as_ref()))
        };
        assert!(on(1) == on(3));
    }
}
