//! The Gram matrix of the lagged signals, accumulated by correlations.
//!
//! With `z = [u; y]` (`w = r + q` channels) and lags `0..=l`, entry `((i, a), (j, b))` of the
//! full Gram matrix over one record of `N` samples is
//!
//! $$S_{ab}(i, j) = \sum_{k=l}^{N-1} z_a(k-i)\, z_b(k-j).$$
//!
//! The first block row (`i = 0`) is a set of correlations; every other block follows from its
//! diagonal neighbour:
//!
//! $$S(i+1, j+1) = S(i, j) + z_a(l-1-i)\, z_b(l-1-j) - z_a(N-1-i)\, z_b(N-1-j),$$
//!
//! the sample entering the summation window at its start and the one leaving at its end.
//! Blocks below the diagonal are transposes.

use crate::IoRecord;
use faer::Mat;
use lti::kernel::dot;
use rayon::prelude::*;

/// Channel `c` of `z = [u; y]`.
pub(crate) fn channel<'a>(rec: &IoRecord<'a>, r: usize, c: usize) -> &'a [f64] {
    if c < r {
        rec.inputs[c]
    } else {
        rec.outputs[c - r]
    }
}

/// Samples per cache block of the correlations: the block and its `l` lags stay in L2.
const CHUNK: usize = 2048;
/// The record is cut into this many segments, summed in parallel and then in order, so that
/// the result does not depend on the number of threads.
const SEGMENTS: usize = 64;

/// The first block row of the Gram matrix over one record, index `j w^2 + a w + b`:
/// `S_ab(0, j) = sum_{k=l}^{N-1} z_a(k) z_b(k-j)`. Accumulated block by block over time
/// (`CHUNK` samples and their lags), so that the record is read from memory about once
/// whatever `l` is, rather than `(l + 1) w^2` times.
fn first_row(rec: &IoRecord<'_>, r: usize, w: usize, l: usize) -> Vec<f64> {
    let n = rec.outputs[0].len();
    let zs: Vec<&[f64]> = (0..w).map(|c| channel(rec, r, c)).collect();
    let len = n - l;
    let seg = len.div_ceil(SEGMENTS).max(1);
    let parts: Vec<Vec<f64>> = (0..len.div_ceil(seg))
        .into_par_iter()
        .map(|s| {
            let mut acc = vec![0.0; (l + 1) * w * w];
            let end = (l + (s + 1) * seg).min(n);
            let mut k0 = l + s * seg;
            while k0 < end {
                let k1 = (k0 + CHUNK).min(end);
                for j in 0..=l {
                    for a in 0..w {
                        let za = &zs[a][k0..k1];
                        for b in 0..w {
                            acc[j * w * w + a * w + b] += dot(za, &zs[b][k0 - j..k1 - j]);
                        }
                    }
                }
                k0 = k1;
            }
            acc
        })
        .collect();
    let mut row = vec![0.0; (l + 1) * w * w];
    for part in &parts {
        for (x, y) in row.iter_mut().zip(part) {
            *x += y;
        }
    }
    row
}

/// The full Gram matrix, `(l + 1) w` square, index `i * w + a` for lag `i`, channel `a`,
/// summed over records.
pub(crate) fn full_gram(records: &[IoRecord<'_>], r: usize, q: usize, l: usize) -> Mat<f64> {
    let w = r + q;
    let size = (l + 1) * w;
    let mut g = Mat::<f64>::zeros(size, size);
    for rec in records {
        let n = rec.outputs[0].len();
        let row = first_row(rec, r, w, l);
        let mut s = Mat::<f64>::zeros(size, size);
        for j in 0..=l {
            for a in 0..w {
                for b in 0..w {
                    s[(a, j * w + b)] = row[j * w * w + a * w + b];
                }
            }
        }
        // Down each diagonal: S(i+1, j+1) from S(i, j).
        let zs: Vec<&[f64]> = (0..w).map(|c| channel(rec, r, c)).collect();
        for i in 0..l {
            for j in i..l {
                let (enter_a, enter_b) = (l - 1 - i, l - 1 - j);
                let (leave_a, leave_b) = (n - 1 - i, n - 1 - j);
                for a in 0..w {
                    for b in 0..w {
                        let v = s[(i * w + a, j * w + b)] + zs[a][enter_a] * zs[b][enter_b]
                            - zs[a][leave_a] * zs[b][leave_b];
                        s[((i + 1) * w + a, (j + 1) * w + b)] = v;
                    }
                }
            }
        }
        // Mirror the upper block triangle and add this record's part.
        for i in 0..=l {
            for j in i..=l {
                for a in 0..w {
                    for b in 0..w {
                        let v = s[(i * w + a, j * w + b)];
                        g[(i * w + a, j * w + b)] += v;
                        if i != j {
                            g[(j * w + b, i * w + a)] += v;
                        }
                    }
                }
            }
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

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
        for i in 0..=l {
            for j in 0..=l {
                for a in 0..w {
                    for b in 0..w {
                        let mut exact = 0.0;
                        for rec in &recs {
                            let n = rec.outputs[0].len();
                            for k in l..n {
                                exact += channel(rec, r, a)[k - i] * channel(rec, r, b)[k - j];
                            }
                        }
                        let got = g[(i * w + a, j * w + b)];
                        assert!(
                            (got - exact).abs() < 1e-11 * (1.0 + exact.abs()),
                            "{i} {j} {a} {b}"
                        );
                    }
                }
            }
        }
    }
}
