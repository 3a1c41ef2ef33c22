//! The Cholesky factor of the regressors' Gram matrix from its displacement structure (the
//! generalized Schur algorithm), in `O(alpha m^2)` flops for `m` unknowns instead of
//! Cholesky's `m^3 / 3`, and without the Gram matrix itself.
//!
//! The regressors are `u(k)` and `z(k-j) = [u(k-j); y(k-j)]` for `j = 1..l`. Let `F` map
//! each regressor to the same channel one lag later (`u(k) -> u(k-1)`, `z(k-j) -> z(k-j-1)`):
//! a strictly lower triangular 0/1 matrix in the regressors' order. The *chain starts* `P`,
//! the regressors no other maps to, are `u(k)` and `y(k-1)` (`w = r + q` of them). By the
//! Gram matrix's recursion along its diagonals ([`crate::gram`]), entry `(s, t)` of
//! `R - F R F'` is `R_st` where `s` or `t` is in `P`, and `sum over records of e_s e_t -
//! f_s f_t` elsewhere (`e`, `f`: the samples entering and leaving the window). With
//! `R_PP = C C'`, `x_1 = R_(:,P) C^-T` and `x_2` the same with its `P` rows zero,
//!
//! $$R - F R F' = X J X', \quad X = [x_1, \hat e; x_2, \hat f], \quad
//!   J = \mathrm{diag}(I_{w + \rho}, -I_{w + \rho})$$
//!
//! (`e`, `f` with their `P` entries zero, one pair per record: `alpha = 2 (w + rho)`
//! columns). Step `k` turns the generator's row `k` into `[delta, 0, ..., 0]` by a
//! `J`-unitary transformation (a Householder reflection on each signature's columns, then a
//! hyperbolic rotation between the two leading ones); the leading column is then the factor's
//! column `k`, and the next Schur complement's generator is the same with that column
//! replaced by `F` times it (Kailath & Sayed 1995, section 3). A row whose `J`-norm is not
//! positive means the Gram matrix is not (numerically) positive definite: `None`, as
//! Cholesky's refusal. The rotation is applied in the mixed form, which keeps the algorithm
//! as stable as Cholesky for a positive definite matrix and a contractive `F` (Chandrasekaran
//! & Sayed 1996; Bojanczyk, Brent, de Hoog & Sweet 1995).
//!
//! Each step's transformation is computed from one row and applied to every other row on its
//! own: the same bits on any number of threads.
//!
//! # References
//! - T. Kailath, A. H. Sayed, "Displacement structure: theory and applications", SIAM
//!   Review 37(3), 1995, doi:10.1137/1037082.
//! - S. Chandrasekaran, A. H. Sayed, "Stabilizing the generalized Schur algorithm", SIAM J.
//!   Matrix Anal. Appl. 17(4), 1996, doi:10.1137/S0895479895284014.
//! - A. W. Bojanczyk, R. P. Brent, F. R. de Hoog, D. R. Sweet, "On the stability of the
//!   Bareiss and related Toeplitz factorization algorithms", SIAM J. Matrix Anal. Appl.
//!   16(1), 1995, doi:10.1137/S0895479891221563.

use crate::gram::Correlations;

/// Each regressor's predecessor: `pred[s]` is the regressor `F` maps to `s` (the same
/// channel one lag earlier; `None` for the chain starts `u(k)` and `y(k-1)`), for `m = r + l
/// w` regressors in the order of [`crate::solve`] (`u(k)`, then `u(k-j), y(k-j)` for `j =
/// 1..l`).
fn predecessors(r: usize, w: usize, m: usize) -> Vec<Option<usize>> {
    (0..m)
        .map(|s| {
            if s < r || (s >= 2 * r && s < r + w) {
                None
            } else if s < 2 * r {
                Some(s - r)
            } else {
                Some(s - w)
            }
        })
        .collect()
}

/// The lower-triangular factor `L` (`m x m`, column-major, its strict upper triangle zero) of the
/// unit-diagonal Gram matrix `D^-1 R D^-1` of the regressors at full-Gram positions `at`
/// (`D = diag(scale)`): `D^-1` times the factor of `R`. `None` where `R` is not numerically
/// positive definite.
pub(crate) fn factor(
    corr: &Correlations,
    at: &[usize],
    scale: &[f64],
    r: usize,
) -> Option<Vec<f64>> {
    let w = corr.channels();
    let m = at.len();
    let pred = predecessors(r, w, m);
    let starts: Vec<usize> = (0..m).filter(|&s| pred[s].is_none()).collect();
    debug_assert_eq!(starts.len(), w.min(m));
    let ws = starts.len();
    // R_PP = C C' (w x w) and x_1 = R_(:,P) C^-T, row by row.
    let cols: Vec<Vec<f64>> = starts
        .iter()
        .map(|&t| at.iter().map(|&p| corr.entry(p, at[t])).collect())
        .collect();
    let mut c = vec![0.0; ws * ws];
    for j in 0..ws {
        for i in j..ws {
            let mut x = cols[j][starts[i]];
            for k in 0..j {
                x -= c[i * ws + k] * c[j * ws + k];
            }
            if i == j {
                if x.is_nan() || x <= 0.0 {
                    return None;
                }
                c[i * ws + j] = x.sqrt();
            } else {
                c[i * ws + j] = x / c[j * ws + j];
            }
        }
    }
    let moves = corr.moves();
    let (np, nn) = (ws + moves.len(), ws + moves.len());
    // Column-major generator: positive columns, then negative ones.
    let mut pos = vec![vec![0.0; m]; np];
    let mut neg = vec![vec![0.0; m]; nn];
    let is_start = |s: usize| pred[s].is_none();
    let mut x = vec![0.0; ws];
    for s in 0..m {
        // Forward substitution: x C' = R_(s,P).
        for j in 0..ws {
            let mut v = cols[j][s];
            for k in 0..j {
                v -= x[k] * c[j * ws + k];
            }
            x[j] = v / c[j * ws + j];
        }
        for j in 0..ws {
            pos[j][s] = x[j];
            if !is_start(s) {
                neg[j][s] = x[j];
            }
        }
        if !is_start(s) {
            for (k, (enter, leave)) in moves.iter().enumerate() {
                pos[ws + k][s] = enter[at[s]];
                neg[ws + k][s] = leave[at[s]];
            }
        }
    }
    let runs = shift_runs(&pred);
    // Zero-initialized by the allocator: pages of the upper triangle are never touched.
    let mut l = vec![0.0; m * m];
    // The steps on one of rayon's threads, so that each step's split of its rows into two
    // halves is a join between the pool's threads (from any other thread, each would be
    // handed to the pool and waited for: some 20 microseconds a step).
    let done = rayon::scope(|_| {
        for k in 0..m {
            // J-unitary: a reflection of each signature's columns puts row k's part of it in
            // the leading column, then a hyperbolic rotation of the two leading columns
            // zeroes the negative one.
            let (Some((hp, a)), Some((hn, b))) = (reflector(&pos, k), reflector(&neg, k)) else {
                return false;
            };
            // (Not positive definite, or a non-finite step.)
            if a.is_nan() || b.is_nan() || a.abs() <= b.abs() {
                return false;
            }
            let rho = b / a;
            let step = Step {
                hp: hp.as_ref(),
                hn: hn.as_ref(),
                rotation: Rotation {
                    rho,
                    cosh: ((1.0 - rho) * (1.0 + rho)).sqrt(),
                    sign: if a < 0.0 { -1.0 } else { 1.0 },
                },
            };
            let mut ps: Vec<&mut [f64]> = pos.iter_mut().map(|c| &mut c[k..]).collect();
            let mut ns: Vec<&mut [f64]> = neg.iter_mut().map(|c| &mut c[k..]).collect();
            step.rows(
                &mut ps,
                &mut ns,
                &mut l[k * m + k..(k + 1) * m],
                &scale[k..],
            );
            // The leading column becomes F times it (rows <= k of the complement are zero).
            shift(&mut pos[0], &runs, k);
        }
        true
    });
    done.then_some(l)
}

/// A Householder reflection `I - tau v v'` (`v_0 = 1`).
struct Reflector {
    v: Vec<f64>,
    tau: f64,
}

/// The reflection of the columns `x` that leaves their row `k` with its norm in the first
/// column and zeros in the others (`None` for the reflection where those are zero already),
/// and that first entry; `None` where the norm is not finite.
fn reflector(x: &[Vec<f64>], k: usize) -> Option<(Option<Reflector>, f64)> {
    let norm = x.iter().map(|c| c[k] * c[k]).sum::<f64>().sqrt();
    if !norm.is_finite() {
        return None;
    }
    let a0 = x[0][k];
    if x[1..].iter().all(|c| c[k] == 0.0) {
        return Some((None, a0));
    }
    let sigma = if a0 >= 0.0 { -norm } else { norm };
    let v0 = a0 - sigma;
    let mut v: Vec<f64> = x.iter().map(|c| c[k] / v0).collect();
    v[0] = 1.0;
    let tau = (sigma - a0) / sigma;
    Some((Some(Reflector { v, tau }), sigma))
}

/// The hyperbolic rotation `[1, -rho; -rho, 1] / cosh` of the two leading columns, in the
/// mixed form (the second column from the first's new value), and the sign that makes the
/// factor's diagonal positive.
#[derive(Clone, Copy)]
struct Rotation {
    rho: f64,
    cosh: f64,
    sign: f64,
}

/// One step's transformation of the generator's rows, and the factor's column it gives.
struct Step<'a> {
    hp: Option<&'a Reflector>,
    hn: Option<&'a Reflector>,
    rotation: Rotation,
}

/// Rows of a step taken in one piece; above it, two pieces in parallel (split at the middle,
/// whatever the number of threads: each row is transformed on its own).
pub(crate) const PARALLEL_ROWS: usize = 1024;

/// Rows transformed at a time (their generator entries stay in the first-level cache).
const CHUNK: usize = 64;

impl Step<'_> {
    /// Transforms rows of the positive and negative columns `ps`, `ns` (each the same rows),
    /// and writes the factor's entries of those rows to `lc` (divided by `scale`).
    fn rows(&self, ps: &mut [&mut [f64]], ns: &mut [&mut [f64]], lc: &mut [f64], scale: &[f64]) {
        let n = lc.len();
        if n > PARALLEL_ROWS {
            let mid = n / 2;
            let (mut p1, mut p2) = split(ps, mid);
            let (mut n1, mut n2) = split(ns, mid);
            let (l1, l2) = lc.split_at_mut(mid);
            let (s1, s2) = scale.split_at(mid);
            rayon::join(
                || self.rows_seq(&mut p1, &mut n1, l1, s1),
                || self.rows_seq(&mut p2, &mut n2, l2, s2),
            );
        } else {
            self.rows_seq(ps, ns, lc, scale);
        }
    }

    fn rows_seq(
        &self,
        ps: &mut [&mut [f64]],
        ns: &mut [&mut [f64]],
        lc: &mut [f64],
        scale: &[f64],
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the processor has AVX (checked just above).
                unsafe { self.rows_avx(ps, ns, lc, scale) };
                return;
            }
        }
        self.rows_body(ps, ns, lc, scale);
    }

    /// [`Step::rows_body`] in AVX registers: the same operations in the same order (no
    /// fused multiply-adds), so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn rows_avx(
        &self,
        ps: &mut [&mut [f64]],
        ns: &mut [&mut [f64]],
        lc: &mut [f64],
        scale: &[f64],
    ) {
        self.rows_body(ps, ns, lc, scale);
    }

    #[inline(always)]
    fn rows_body(
        &self,
        ps: &mut [&mut [f64]],
        ns: &mut [&mut [f64]],
        lc: &mut [f64],
        scale: &[f64],
    ) {
        let n = lc.len();
        let mut t = [0.0f64; CHUNK];
        let mut i0 = 0;
        while i0 < n {
            let i1 = (i0 + CHUNK).min(n);
            let t = &mut t[..i1 - i0];
            if let Some(h) = self.hp {
                reflect_rows(ps, h, i0, i1, t);
            }
            if let Some(h) = self.hn {
                reflect_rows(ns, h, i0, i1, t);
            }
            let Rotation { rho, cosh, sign } = self.rotation;
            let (x, y) = (&mut ps[0][i0..i1], &mut ns[0][i0..i1]);
            for (((xi, yi), li), si) in x
                .iter_mut()
                .zip(y.iter_mut())
                .zip(&mut lc[i0..i1])
                .zip(&scale[i0..i1])
            {
                let xn = (*xi - rho * *yi) / cosh;
                *yi = cosh * *yi - rho * xn;
                *xi = xn;
                *li = sign * xn / si;
            }
            i0 = i1;
        }
    }
}

/// Rows `i0..i1` of the columns `cols` times the reflection `h` (`t`: scratch of that many
/// rows).
#[inline(always)]
fn reflect_rows(cols: &mut [&mut [f64]], h: &Reflector, i0: usize, i1: usize, t: &mut [f64]) {
    t.copy_from_slice(&cols[0][i0..i1]);
    for (c, &vj) in cols.iter().zip(&h.v).skip(1) {
        for (ti, ci) in t.iter_mut().zip(&c[i0..i1]) {
            *ti += ci * vj;
        }
    }
    for ti in t.iter_mut() {
        *ti *= h.tau;
    }
    for (c, &vj) in cols.iter_mut().zip(&h.v) {
        for (ci, ti) in c[i0..i1].iter_mut().zip(t.iter()) {
            *ci -= ti * vj;
        }
    }
}

/// The regressors in runs of one lag to their predecessors: `(start, end, d)` where
/// `pred[s] = Some(s - d)` for every `s` in `start..end`, `d = 0` where they have none (the
/// chain starts).
fn shift_runs(pred: &[Option<usize>]) -> Vec<(usize, usize, usize)> {
    let lag = |s: usize| pred[s].map_or(0, |p| s - p);
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    for s in 0..pred.len() {
        match runs.last_mut() {
            Some((_, end, d)) if *d == lag(s) => *end = s + 1,
            _ => runs.push((s, s + 1, lag(s))),
        }
    }
    runs
}

/// `g <- F g` below row `k` (the generator's leading column after step `k`): `g[s] =
/// g[pred[s]]` where the predecessor is at `k` or below it, else 0, for `s > k`, and `g[k] =
/// 0`. A run of one lag is one move of memory (`runs` from [`shift_runs`]), the runs from the
/// last: every source is read before it is overwritten, as in the loop over the rows from
/// the last (the same values; a tenth of the time: 4002 rows at the defaults' observer
/// order, a shift per row).
fn shift(g: &mut [f64], runs: &[(usize, usize, usize)], k: usize) {
    for &(start, end, d) in runs.iter().rev() {
        let lo = start.max(k + 1);
        if lo >= end {
            continue;
        }
        if d == 0 {
            g[lo..end].fill(0.0);
            continue;
        }
        // `s - d >= k` from `k + d` on.
        let from = lo.max(k + d).min(end);
        g.copy_within(from - d..end - d, from);
        g[lo..from].fill(0.0);
    }
    g[k] = 0.0;
}

/// Each slice split at `mid`.
fn split<'a>(cols: &'a mut [&mut [f64]], mid: usize) -> (Vec<&'a mut [f64]>, Vec<&'a mut [f64]>) {
    cols.iter_mut().map(|c| c.split_at_mut(mid)).unzip()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gram::full_gram;
    use crate::IoRecord;
    use faer::Mat;

    /// The shift by runs is the row-by-row loop, for every step, on the regressors of two
    /// inputs and three outputs and of one input and one output.
    #[test]
    fn the_shift_by_runs_is_the_loop() {
        for (r, q, l) in [(2, 3, 7), (1, 1, 5)] {
            let w = r + q;
            let m = r + l * w;
            let pred = predecessors(r, w, m);
            let runs = shift_runs(&pred);
            for k in 0..m {
                let g0: Vec<f64> = (0..m).map(|s| 1.0 + s as f64).collect();
                let mut want = g0.clone();
                for s in (k + 1..m).rev() {
                    want[s] = match pred[s] {
                        Some(p) if p >= k => want[p],
                        _ => 0.0,
                    };
                }
                want[k] = 0.0;
                let mut got = g0;
                shift(&mut got, &runs, k);
                assert_eq!(got, want, "step {k} of {m}");
            }
        }
    }

    /// The regressors' positions in the full Gram matrix.
    fn positions(r: usize, q: usize, l: usize) -> Vec<usize> {
        crate::solve::regressors(r, q, l)
            .into_iter()
            .map(|(i, a)| i * (r + q) + a)
            .collect()
    }

    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut state = seed;
        (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect()
    }

    /// Against faer's Cholesky of the Gram matrix summed in full, over two records of
    /// different lengths (a second pair of generator columns) and a lightly damped response:
    /// the same factor to rounding, for a Gram matrix of condition about 3e8 (the backward error 8e-15, the factors 1e-9
    /// apart).
    #[test]
    fn the_factor_is_the_cholesky_factor_of_the_gram_matrix() {
        let (r, q, l) = (2, 2, 23);
        let mut recs_data = Vec::new();
        for (n, seed) in [(3000usize, 7u64), (1700, 11)] {
            let u1 = noise(n, seed);
            let u2 = noise(n, seed + 100);
            let (e1, e2) = (noise(n, seed + 200), noise(n, seed + 300));
            let (mut y1, mut y2) = (vec![0.0; n], vec![0.0; n]);
            let (mut s1, mut s2, mut v1, mut v2) = (0.0, 0.0, 0.0, 0.0);
            for k in 0..n {
                // Two oscillators, coupled outputs, a little output noise (without it the
                // outputs follow from a few lags exactly: a singular Gram matrix).
                let (a1, a2) = (
                    -0.04 * s1 - 0.002 * v1 + u1[k],
                    -0.3 * s2 - 0.01 * v2 + u2[k],
                );
                v1 += a1;
                s1 += v1;
                v2 += a2;
                s2 += v2;
                y1[k] = a1 + 0.2 * a2 + 1e-3 * e1[k];
                y2[k] = a2 - 0.1 * a1 + 1e-3 * e2[k];
            }
            recs_data.push((u1, u2, y1, y2));
        }
        let ins: Vec<[&[f64]; 2]> = recs_data.iter().map(|d| [&d.0[..], &d.1[..]]).collect();
        let outs: Vec<[&[f64]; 2]> = recs_data.iter().map(|d| [&d.2[..], &d.3[..]]).collect();
        let recs: Vec<IoRecord<'_>> = (0..2)
            .map(|k| IoRecord {
                inputs: &ins[k],
                outputs: &outs[k],
            })
            .collect();
        let at = positions(r, q, l);
        let m = at.len();
        let g = full_gram(&recs, r, q, l);
        let scale: Vec<f64> = at.iter().map(|&p| g[(p, p)].sqrt()).collect();
        let gs = Mat::from_fn(m, m, |s, t| g[(at[s], at[t])] / (scale[s] * scale[t]));
        let corr = Correlations::new(&recs, r, q, l);
        let got = factor(&corr, &at, &scale, r).expect("positive definite");
        let got = faer::MatRef::from_column_major_slice(&got, m, m).to_owned();
        let want = gs
            .llt(faer::Side::Lower)
            .expect("positive definite")
            .L()
            .to_owned();
        let e = gs.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        let cond = e[m - 1] / e[0];
        assert!(
            cond > 1e3,
            "a test matrix this well conditioned proves little: {cond:e}"
        );
        // Backward error: L L' reproduces the Gram matrix to rounding.
        let back = (&got * got.transpose() - &gs).norm_max();
        assert!(back < 1e-13, "backward error {back:e}");
        // Forward: the factors agree as far as the condition lets them.
        let diff = (&got - &want).norm_max();
        assert!(
            diff < 1e-15 * cond,
            "factor off by {diff:e} (condition {cond:e})"
        );
        assert!((0..m).all(|j| (0..j).all(|i| got[(i, j)] == 0.0)));
    }

    /// A Gram matrix that is singular (an output that is a copy of an input) is refused or
    /// shows it, as with Cholesky.
    #[test]
    fn a_singular_gram_matrix_is_refused() {
        let n = 500;
        let u = noise(n, 5);
        let y: Vec<f64> = u.clone();
        let (ins, outs) = ([&u[..]], [&y[..]]);
        let recs = [IoRecord {
            inputs: &ins,
            outputs: &outs,
        }];
        let (r, q, l) = (1, 1, 6);
        let at = positions(r, q, l);
        let corr = Correlations::new(&recs, r, q, l);
        let d = corr.diagonal();
        let scale: Vec<f64> = at.iter().map(|&p| d[p].sqrt()).collect();
        // Refused, or let through by rounding with pivots at the square root of the rounding
        // level (1.3e-8 here), which the condition estimate then reports as 1e15.
        if let Some(l) = factor(&corr, &at, &scale, r) {
            let m = at.len();
            let smallest = (0..m).map(|j| l[j * m + j]).fold(f64::INFINITY, f64::min);
            assert!(smallest < 1e-7, "smallest pivot {smallest:e}");
        }
    }

    /// A step's rows in AVX registers are the portable body's, bit for bit (the factor does
    /// not depend on the machine's instruction set).
    #[test]
    fn the_wide_step_is_the_portable_one() {
        let n = 203;
        let cols = |seed: u64| -> Vec<Vec<f64>> { (0..5).map(|j| noise(n, seed + j)).collect() };
        let (p0, n0) = (cols(40), cols(50));
        let (hp, _) = reflector(&p0, 0).unwrap();
        let (hn, _) = reflector(&n0, 0).unwrap();
        let step = Step {
            hp: hp.as_ref(),
            hn: hn.as_ref(),
            rotation: Rotation {
                rho: 0.3,
                cosh: (0.91f64).sqrt(),
                sign: -1.0,
            },
        };
        let scale = noise(n, 60).iter().map(|v| 1.0 + v).collect::<Vec<f64>>();
        let run = |wide: bool| {
            let (mut p, mut q) = (p0.clone(), n0.clone());
            let mut lc = vec![0.0; n];
            let mut ps: Vec<&mut [f64]> = p.iter_mut().map(|c| &mut c[..]).collect();
            let mut ns: Vec<&mut [f64]> = q.iter_mut().map(|c| &mut c[..]).collect();
            if wide {
                step.rows_seq(&mut ps, &mut ns, &mut lc, &scale);
            } else {
                step.rows_body(&mut ps, &mut ns, &mut lc, &scale);
            }
            (p, q, lc)
        };
        let (a, b) = (run(true), run(false));
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
        assert_eq!(bits(&a.2), bits(&b.2));
        for j in 0..5 {
            assert_eq!(bits(&a.0[j]), bits(&b.0[j]));
            assert_eq!(bits(&a.1[j]), bits(&b.1[j]));
        }
        // The reflection put row 0's positive part in the first column.
        assert!(a.0[1..].iter().all(|c| c[0].abs() < 1e-15));
    }
}
