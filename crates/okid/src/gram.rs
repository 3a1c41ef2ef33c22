//! The Gram matrix of the lagged signals, accumulated by correlations.
//!
//! With `z = [u; y]` (`w = r + q` channels) and lags `0..=l`, entry `((i, a), (j, b))` of the
//! full Gram matrix over one record of `N` samples is
//!
//! $$S_{ab}(i, j) = \sum_{k=l}^{N-1} z_a(k-i)\, z_b(k-j).$$
//!
//! The first block row (`i = 0`) is a set of cross-correlations, taken by FFT; every other
//! block follows from its diagonal neighbour:
//!
//! $$S(i+1, j+1) = S(i, j) + z_a(l-1-i)\, z_b(l-1-j) - z_a(N-1-i)\, z_b(N-1-j),$$
//!
//! the sample entering the summation window at its start and the one leaving at its end.
//! Over several records the blocks and the corrections add. Blocks below the diagonal are
//! transposes.

use crate::IoRecord;
use faer::Mat;
use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// Channel `c` of `z = [u; y]`.
pub(crate) fn channel<'a>(rec: &IoRecord<'a>, r: usize, c: usize) -> &'a [f64] {
    if c < r {
        rec.inputs[c]
    } else {
        rec.outputs[c - r]
    }
}

/// The first block row of the Gram matrix over one record, index `j w^2 + a w + b`:
/// `S_ab(0, j) = sum_{k=l}^{N-1} z_a(k) z_b(k-j) = c_ab(l - j)`, the cross-correlation
/// `c_ab(s) = sum_t x_a(t) z_b(t + s)` of `x_a(t) = z_a(l + t)` with `z_b`, at shifts
/// `0..=l`: `conj(X_a) Z_b` transformed back, both padded to a power of two `P >= N` (a
/// shift `s <= l` then reaches no further than sample `N - 1`: no wrap-around); a record
/// longer than [`FIRST_ROW_SEGMENT`] in blocks, the blocks' rows added. `2 w + w^2`
/// transforms of `P` points, `O(w^2 P log P)` whatever `l` (summed directly the row cost
/// `2 N (l + 1) w^2` flops: 0.15 s for 833 lags of six channels over 50,000 samples, this
/// 0.02 s). The pairs are independent and each is summed in one order: the same bits with
/// any number of threads. Each entry is within about `1e-15 log2(P)` of
/// `sqrt(S_aa(0, 0) S_bb(0, 0))` of the direct sum (the rounding of the transforms, of the
/// scale the Cauchy-Schwarz bound sets).
fn first_row(rec: &IoRecord<'_>, r: usize, w: usize, l: usize) -> Vec<f64> {
    first_row_in_blocks(rec, r, w, l, segment_block(l))
}

/// The samples per block whose segments (the block and the `l` samples before it) fill
/// transforms of [`FIRST_ROW_SEGMENT`] points.
pub(crate) fn segment_block(l: usize) -> usize {
    if 2 * l < FIRST_ROW_SEGMENT {
        FIRST_ROW_SEGMENT - l
    } else {
        l.max(1)
    }
}

/// The transforms of one segment's length `p` (the power of two at or above it).
pub(crate) struct Transforms {
    /// Points.
    pub(crate) p: usize,
    forward: std::sync::Arc<dyn rustfft::Fft<f64>>,
    inverse: std::sync::Arc<dyn rustfft::Fft<f64>>,
}

impl Transforms {
    /// The spectrum of `x` padded with zeros to `p` points.
    pub(crate) fn spectrum(&self, x: &[f64]) -> Vec<Complex<f64>> {
        let mut buf = vec![Complex::new(0.0, 0.0); self.p];
        for (b, &v) in buf.iter_mut().zip(x) {
            b.re = v;
        }
        self.forward.process(&mut buf);
        buf
    }

    /// The spectra of two real signals (each padded with zeros to `p` points) from one
    /// transform: with `S = F(x + i y)`, `X_k = (S_k + conj(S_(p-k))) / 2` and `Y_k = (S_k -
    /// conj(S_(p-k))) / (2 i)`.
    pub(crate) fn spectra(&self, x: &[f64], y: &[f64]) -> (Vec<Complex<f64>>, Vec<Complex<f64>>) {
        let p = self.p;
        let mut buf = vec![Complex::new(0.0, 0.0); p];
        for (b, &v) in buf.iter_mut().zip(x) {
            b.re = v;
        }
        for (b, &v) in buf.iter_mut().zip(y) {
            b.im = v;
        }
        self.forward.process(&mut buf);
        let (mut xs, mut ys) = (Vec::with_capacity(p), Vec::with_capacity(p));
        for k in 0..p {
            let (s, t) = (buf[k], buf[(p - k) % p].conj());
            xs.push((s + t) * 0.5);
            let d = (s - t) * 0.5;
            ys.push(Complex::new(d.im, -d.re));
        }
        (xs, ys)
    }

    /// Two real signals back (unscaled) from their spectra (conjugate-symmetric) in one
    /// transform: `F^-1(A + i B) = a + i b` (`b` zero where `B` is not given).
    pub(crate) fn back_pair(
        &self,
        a: &[Complex<f64>],
        b: Option<&[Complex<f64>]>,
    ) -> Vec<Complex<f64>> {
        let mut buf: Vec<Complex<f64>> = match b {
            Some(b) => a
                .iter()
                .zip(b)
                .map(|(x, y)| Complex::new(x.re - y.im, x.im + y.re))
                .collect(),
            None => a.to_vec(),
        };
        self.inverse.process(&mut buf);
        buf
    }
}

/// Calls `each(k0, k1, transforms)` for the blocks `[k0, k1)` of `block` samples that cover
/// samples `l..n` in order, with the transforms of the segment `[k0 - l, k1)`.
pub(crate) fn for_each_segment(
    n: usize,
    l: usize,
    block: usize,
    mut each: impl FnMut(usize, usize, &Transforms),
) {
    let mut planner = FftPlanner::<f64>::new();
    let mut k0 = l;
    while k0 < n {
        let k1 = (k0 + block.max(1)).min(n);
        let p = (k1 - (k0 - l)).next_power_of_two();
        let transforms = Transforms {
            p,
            forward: planner.plan_fft_forward(p),
            inverse: planner.plan_fft_inverse(p),
        };
        each(k0, k1, &transforms);
        k0 = k1;
    }
}

/// The transform length of one block of [`first_row`]'s sum: a record of at most this many
/// samples is one block (transforms of the power of two at or above its length, as without
/// blocks); a longer one is summed block by block in order, each block's `x_a` its samples
/// and `z_b` those and the `l` before them (the segment, this long), so that the spectra held
/// at once are `2 w` of this many points (`w = 4`: 34 MB) whatever the record's length (for
/// 10 million samples, `2 w` spectra of the whole record were 2.1 GB).
pub(crate) const FIRST_ROW_SEGMENT: usize = 1 << 18;

/// [`first_row`] summed over blocks of `block` samples.
fn first_row_in_blocks(rec: &IoRecord<'_>, r: usize, w: usize, l: usize, block: usize) -> Vec<f64> {
    let n = rec.outputs[0].len();
    let mut row = vec![0.0; (l + 1) * w * w];
    // x_a(t) = z_a(k0 + t) and z_b from sample k0 - l: the shift l - j of the two is lag j,
    // and it reaches no further than the segment's end.
    for_each_segment(n, l, block, |k0, k1, t| {
        // Each channel's two spectra from one transform.
        let (xs, zs): (Vec<_>, Vec<_>) = (0..w)
            .into_par_iter()
            .map(|c| {
                let z = channel(rec, r, c);
                t.spectra(&z[k0..k1], &z[k0 - l..k1])
            })
            .unzip();
        let product = |ab: usize| -> Vec<Complex<f64>> {
            let (a, b) = (ab / w, ab % w);
            xs[a]
                .iter()
                .zip(&zs[b])
                .map(|(x, z)| x.conj() * z)
                .collect()
        };
        // Two pairs' correlations (real) back from one transform.
        let scale = 1.0 / t.p as f64;
        let pairs: Vec<(Vec<f64>, Vec<f64>)> = (0..(w * w).div_ceil(2))
            .into_par_iter()
            .map(|h| {
                let second = (2 * h + 1 < w * w).then(|| product(2 * h + 1));
                let buf = t.back_pair(&product(2 * h), second.as_deref());
                (
                    (0..=l).map(|j| buf[l - j].re * scale).collect(),
                    (0..=l).map(|j| buf[l - j].im * scale).collect(),
                )
            })
            .collect();
        for (h, (c1, c2)) in pairs.iter().enumerate() {
            for (ab, c) in [(2 * h, c1), (2 * h + 1, c2)] {
                if ab < w * w {
                    for (j, v) in c.iter().enumerate() {
                        row[j * w * w + ab] += *v;
                    }
                }
            }
        }
    });
    row
}

/// What every entry of the full Gram matrix follows from: its first block row summed over
/// the records, and each record's samples entering (`z_a(l - i)`) and leaving (`z_a(N - i)`)
/// the summation window at lag `i >= 1`, index `i w + a` (zero at lag 0).
pub(crate) struct Correlations {
    w: usize,
    size: usize,
    /// Entry `(a, c)` (`a < w`, `c < size`) at `a * size + c`.
    first: Vec<f64>,
    moves: Vec<(Vec<f64>, Vec<f64>)>,
}

impl Correlations {
    pub(crate) fn new(records: &[IoRecord<'_>], r: usize, q: usize, l: usize) -> Self {
        let w = r + q;
        let size = (l + 1) * w;
        let mut first = vec![0.0; w * size];
        let mut moves: Vec<(Vec<f64>, Vec<f64>)> = Vec::with_capacity(records.len());
        for rec in records {
            let n = rec.outputs[0].len();
            let row = first_row(rec, r, w, l);
            for j in 0..=l {
                for a in 0..w {
                    for b in 0..w {
                        first[a * size + j * w + b] += row[j * w * w + a * w + b];
                    }
                }
            }
            let mut enter = vec![0.0; size];
            let mut leave = vec![0.0; size];
            for i in 1..=l {
                for a in 0..w {
                    let z = channel(rec, r, a);
                    enter[i * w + a] = z[l - i];
                    leave[i * w + a] = z[n - i];
                }
            }
            moves.push((enter, leave));
        }
        Self {
            w,
            size,
            first,
            moves,
        }
    }

    /// Channels `w`.
    pub(crate) fn channels(&self) -> usize {
        self.w
    }

    /// Each record's entering and leaving samples (index `i w + a`).
    pub(crate) fn moves(&self) -> &[(Vec<f64>, Vec<f64>)] {
        &self.moves
    }

    /// Entry `(p, c)` of the full Gram matrix, the same bits as [`full_gram_of`]'s: that of the
    /// upper triangle (row `min(p, c)`), from the first block row down its diagonal.
    pub(crate) fn entry(&self, p: usize, c: usize) -> f64 {
        let (p, c) = (p.min(c), p.max(c));
        let (w, t) = (self.w, p / self.w);
        let (p0, c0) = (p - t * w, c - t * w);
        let mut x = self.first[p0 * self.size + c0];
        for k in 1..=t {
            let (i, j) = (p0 + k * w, c0 + k * w);
            for (enter, leave) in &self.moves {
                x += enter[i] * enter[j] - leave[i] * leave[j];
            }
        }
        x
    }

    /// The diagonal of the full Gram matrix, the same bits as [`full_gram`]'s, in `O(size)`.
    pub(crate) fn diagonal(&self) -> Vec<f64> {
        let w = self.w;
        let mut d = vec![0.0; self.size];
        for p in 0..self.size {
            d[p] = if p < w {
                self.first[p * self.size + p]
            } else {
                let mut x = d[p - w];
                for (enter, leave) in &self.moves {
                    x += enter[p] * enter[p] - leave[p] * leave[p];
                }
                x
            };
        }
        d
    }
}

/// The full Gram matrix, `(l + 1) w` square, index `i * w + a` for lag `i`, channel `a`,
/// summed over records.
#[cfg(test)]
pub(crate) fn full_gram(records: &[IoRecord<'_>], r: usize, q: usize, l: usize) -> Mat<f64> {
    full_gram_of(&Correlations::new(records, r, q, l))
}

/// [`full_gram`] from its [`Correlations`].
pub(crate) fn full_gram_of(corr: &Correlations) -> Mat<f64> {
    let (w, size) = (corr.w, corr.size);
    let mut g = Mat::<f64>::zeros(size, size);
    for a in 0..w {
        for c in 0..size {
            g[(a, c)] = corr.first[a * size + c];
        }
    }
    let moves = &corr.moves;
    // Down each diagonal, a column at a time: the upper block triangle of block column
    // `j >= 1` (rows `w..(j + 1) w`) is that of block column `j - 1` one block lower, plus
    // each record's entering and leaving products.
    let mut prev = vec![0.0; size];
    for c in w..size {
        let rows = (c / w + 1) * w;
        prev[..rows - w].copy_from_slice(&g.col_as_slice(c - w)[..rows - w]);
        let col = &mut g.col_as_slice_mut(c)[..rows];
        col[w..].copy_from_slice(&prev[..rows - w]);
        for (enter, leave) in moves {
            let (ec, lc) = (enter[c], leave[c]);
            for ((x, e), f) in col[w..]
                .iter_mut()
                .zip(&enter[w..rows])
                .zip(&leave[w..rows])
            {
                *x += e * ec - f * lc;
            }
        }
    }
    // The lower triangle, the transpose of the upper, in tiles that stay in cache.
    const TILE: usize = 64;
    for j0 in (0..size).step_by(TILE) {
        for i0 in (j0..size).step_by(TILE) {
            for j in j0..(j0 + TILE).min(size) {
                for i in i0.max(j + 1)..(i0 + TILE).min(size) {
                    let v = g[(j, i)];
                    g[(i, j)] = v;
                }
            }
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sum of `terms` by compensated (Neumaier) summation: the plain sum of 140,000
    /// products is itself off by 1e-8 in these tests.
    fn compensated_sum(terms: impl Iterator<Item = f64>) -> f64 {
        let (mut sum, mut comp) = (0.0f64, 0.0f64);
        for x in terms {
            let t = sum + x;
            comp += if sum.abs() >= x.abs() {
                (sum - t) + x
            } else {
                (x - t) + sum
            };
            sum = t;
        }
        sum + comp
    }

    /// In blocks (here of 1000 samples, 140 of them, the last shorter) the first row is the
    /// direct sum's to the same rounding as in one block, and the same bits as one block
    /// where the block holds the whole record.
    #[test]
    fn the_first_row_in_blocks_is_the_direct_sum() {
        let n = 140_000;
        let u: Vec<f64> = (0..n).map(|k| ((k * 13 % 17) as f64 - 8.0) * 0.1).collect();
        let y: Vec<f64> = (0..n)
            .map(|k| (k as f64 * 0.011).cos() + 0.3 * (k as f64 * 0.37).sin())
            .collect();
        let (ins, outs) = ([&u[..]], [&y[..]]);
        let rec = IoRecord {
            inputs: &ins,
            outputs: &outs,
        };
        let (r, w, l) = (1, 2, 37);
        let whole = first_row_in_blocks(&rec, r, w, l, n);
        assert_eq!(whole, first_row(&rec, r, w, l));
        let blocks = first_row_in_blocks(&rec, r, w, l, 1000);
        for j in 0..=l {
            for a in 0..w {
                for b in 0..w {
                    let (za, zb) = (channel(&rec, r, a), channel(&rec, r, b));
                    let exact = compensated_sum((l..n).map(|k| za[k] * zb[k - j]));
                    let energy = |z: &[f64]| z[l..].iter().map(|v| v * v).sum::<f64>();
                    let scale = (energy(za) * energy(zb)).sqrt();
                    let got = blocks[j * w * w + a * w + b];
                    assert!(
                        (got - exact).abs() < 1e-13 * scale,
                        "{j} {a} {b}: {got} for {exact}"
                    );
                }
            }
        }
    }

    #[test]
    fn matches_the_dense_product_of_the_data_matrix() {
        let u0: Vec<f64> = (0..40).map(|k| ((k * 7 % 11) as f64 - 5.0) * 0.3).collect();
        let u1: Vec<f64> = (0..40).map(|k| (k as f64 * 0.7).sin()).collect();
        let y0: Vec<f64> = (0..40)
            .map(|k| (k as f64 * 1.3).cos() + 0.1 * k as f64)
            .collect();
        let u2: Vec<f64> = (0..25).map(|k| (k as f64).sqrt()).collect();
        let u3: Vec<f64> = (0..25).map(|k| (k as f64 * 0.2).sin()).collect();
        let y1: Vec<f64> = (0..25).map(|k| 1.0 / (1.0 + k as f64)).collect();
        // A record long enough for several cache blocks in each of the segments.
        let u4: Vec<f64> = (0..140_000)
            .map(|k| ((k * 13 % 17) as f64 - 8.0) * 0.1)
            .collect();
        let u5: Vec<f64> = (0..140_000).map(|k| (k as f64 * 0.37).sin()).collect();
        let y2: Vec<f64> = (0..140_000).map(|k| (k as f64 * 0.011).cos()).collect();
        let (ia, oa) = ([&u0[..], &u1[..]], [&y0[..]]);
        let (ib, ob) = ([&u2[..], &u3[..]], [&y1[..]]);
        let (ic, oc) = ([&u4[..], &u5[..]], [&y2[..]]);
        let recs = [
            IoRecord {
                inputs: &ia,
                outputs: &oa,
            },
            IoRecord {
                inputs: &ib,
                outputs: &ob,
            },
            IoRecord {
                inputs: &ic,
                outputs: &oc,
            },
        ];
        let (r, q, l) = (2, 1, 4);
        let g = full_gram(&recs, r, q, l);
        let w = r + q;
        // Each entry and the diagonal from the correlations alone: the same bits.
        let corr = Correlations::new(&recs, r, q, l);
        let d = corr.diagonal();
        for p in 0..g.nrows() {
            assert_eq!(d[p].to_bits(), g[(p, p)].to_bits(), "{p}");
            for c in 0..g.ncols() {
                assert_eq!(corr.entry(p, c).to_bits(), g[(p, c)].to_bits(), "{p} {c}");
            }
        }
        for i in 0..=l {
            for j in 0..=l {
                for a in 0..w {
                    for b in 0..w {
                        let exact = compensated_sum(recs.iter().flat_map(|rec| {
                            let n = rec.outputs[0].len();
                            (l..n)
                                .map(move |k| channel(rec, r, a)[k - i] * channel(rec, r, b)[k - j])
                        }));
                        let got = g[(i * w + a, j * w + b)];
                        // Rounding of the scale of the Cauchy-Schwarz bound.
                        let scale = (g[(i * w + a, i * w + a)] * g[(j * w + b, j * w + b)]).sqrt();
                        assert!(
                            (got - exact).abs() < 1e-13 * scale,
                            "{i} {j} {a} {b}: {got} for {exact}"
                        );
                    }
                }
            }
        }
    }
}
