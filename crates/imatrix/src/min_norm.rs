//! The weighted minimum-norm solution of `X G = R` for a few rows of `R` from the SVD of `G`
//! without forming its singular vectors (LAPACK's `dgelss`; Golub & Van Loan, *Matrix
//! Computations*, 4th ed., §5.4.8 and §8.6.3).
//!
//! `G` (`P x M`, `P >= M`) is reduced to upper bidiagonal form, `G = Q_L [B; 0] Q_R'`, by
//! faer's Householder bidiagonalization, and `B = U_B S V_B'` by the Golub-Kahan SVD steps
//! (implicit QR with a Wilkinson shift, zero diagonal entries chased out of their rows or
//! columns). With `U = Q_L [U_B; 0]` and `V = Q_R V_B`,
//!
//! $$X = \sum_k \frac{w_k}{s_k} (R v_k) u_k' = \Big(Q_L \begin{bmatrix} U_B \\ 0
//!   \end{bmatrix} \big(\mathrm{diag}(w / s)\, (R Q_R V_B)'\big)\Big)',$$
//!
//! so the right rotations of the QR steps are applied to the `q` rows of `R Q_R` as they are
//! made, the left ones kept and applied in reverse to the `q` columns at the end, and the
//! Householder sequences to `q` columns: `O((P + M) M q)` past the bidiagonalization, where
//! the SVD's two back-transformations take `4 P M^2`. It is the pseudo-inverse of the same
//! bidiagonal factorization, backward stable as the SVD is (the solution of a nearby `G`),
//! not the normal equations.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::householder;
use faer::{Conj, Mat, MatRef, Par};

/// The singular values of `G` (descending) and `X`.
pub(crate) struct Solution {
    pub singular_values: Vec<f64>,
    pub x: Mat<f64>,
}

/// Golub-Kahan steps per singular value at most, before the iteration is given up.
const MAX_STEPS_PER_VALUE: usize = 30;

/// `X` with `X G = R` in the minimum-norm sense, each singular value `s_k` of `g` inverted
/// with the weight `weight(s_k, s_max)` (0 drops it): the module's formula. `None` where `g`
/// is wider than tall or the iteration does not converge (the caller then takes the full
/// SVD).
pub(crate) fn solve(
    g: MatRef<'_, f64>,
    rhs: MatRef<'_, f64>,
    weight: impl Fn(f64, f64) -> f64,
) -> Option<Solution> {
    let (p, m) = (g.nrows(), g.ncols());
    let q = rhs.nrows();
    if p < m || m == 0 || rhs.ncols() != m {
        return None;
    }
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(p, m);
    let mut bid = g.to_owned();
    let mut hl = Mat::<f64>::zeros(bs, m);
    // (At least one column: faer's kernels are not asked for empty factors.)
    let mr = (m - 1).max(1);
    let mut hr = Mat::<f64>::zeros(bs, mr);
    let params: faer::Spec<faer::linalg::svd::bidiag::BidiagParams, f64> = Default::default();
    let scratch = faer::dyn_stack::StackReq::any_of(&[
        faer::linalg::svd::bidiag::bidiag_in_place_scratch::<f64>(p, m, Par::Seq, params),
        householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(p, bs, q),
        householder::apply_block_householder_sequence_transpose_on_the_left_in_place_scratch::<f64>(
            mr, bs, q,
        ),
    ]);
    let mut mem = MemBuffer::new(scratch);
    faer::linalg::svd::bidiag::bidiag_in_place(
        bid.as_mut(),
        hl.as_mut(),
        hr.as_mut().subcols_mut(0, m - 1),
        Par::Seq,
        MemStack::new(&mut mem),
        params,
    );
    let mut d: Vec<f64> = (0..m).map(|i| bid[(i, i)]).collect();
    let mut e: Vec<f64> = (0..m - 1).map(|i| bid[(i, i + 1)]).collect();
    // Y' = Q_R' R' (M x q): the right reflections' essentials below the diagonal of a square
    // matrix, as faer's own SVD lays them out for `V`.
    let mut yt = rhs.transpose().to_owned();
    if m > 1 {
        let right = Mat::<f64>::from_fn(
            m - 1,
            m - 1,
            |r, c| {
                if r >= c {
                    bid[(c, r + 1)]
                } else {
                    0.0
                }
            },
        );
        householder::apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj(
            right.as_ref(),
            hr.as_ref().subcols(0, m - 1),
            Conj::Yes,
            yt.as_mut().subrows_mut(1, m - 1),
            Par::Seq,
            MemStack::new(&mut mem),
        );
    }
    // B = U_B S V_B': the right rotations onto the rows of Y (columns of Y'), the left ones
    // kept.
    let mut left = Vec::new();
    bidiagonal_svd(&mut d, &mut e, &mut yt, &mut left)?;
    // Z' = diag(w / s) Y' with `s = |d|` (a negative `d_k` is `s_k` with `v_k` negated),
    // then U_B Z' (the left rotations' transposes, last first).
    let smax = d.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
    for (k, dk) in d.iter_mut().enumerate() {
        let s = dk.abs();
        let w = weight(s, smax);
        let f = if w > 0.0 && s > 0.0 { w / *dk } else { 0.0 };
        *dk = s;
        for c in 0..q {
            yt[(k, c)] *= f;
        }
    }
    for rot in left.iter().rev() {
        rot.apply_transpose(&mut yt);
    }
    // X' = Q_L [U_B Z'; 0].
    let mut xt = Mat::<f64>::zeros(p, q);
    xt.as_mut().subrows_mut(0, m).copy_from(&yt);
    householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(
        bid.as_ref(),
        hl.as_ref(),
        Conj::No,
        xt.as_mut(),
        Par::Seq,
        MemStack::new(&mut mem),
    );
    let mut singular_values = d;
    singular_values.sort_by(|a, b| b.total_cmp(a));
    Some(Solution {
        singular_values,
        x: xt.transpose().to_owned(),
    })
}

/// A rotation of rows `i` and `j` of the bidiagonal matrix from the left: row `j` becomes
/// `c row_j + s row_i`, row `i` becomes `c row_i - s row_j`.
#[derive(Debug, Clone, Copy)]
struct LeftRotation {
    i: u32,
    j: u32,
    c: f64,
    s: f64,
}

impl LeftRotation {
    /// Its transpose on the rows of `a`: `a_j <- c a_j - s a_i`, `a_i <- c a_i + s a_j`.
    fn apply_transpose(&self, a: &mut Mat<f64>) {
        let (i, j) = (self.i as usize, self.j as usize);
        for col in 0..a.ncols() {
            let (ai, aj) = (a[(i, col)], a[(j, col)]);
            a[(j, col)] = self.c * aj - self.s * ai;
            a[(i, col)] = self.c * ai + self.s * aj;
        }
    }
}

/// Columns `i` and `j` of `B` rotated from the right (column `j` becomes `c col_j + s col_i`,
/// column `i` becomes `c col_i - s col_j`): the same on the rows `i`, `j` of `vt` (`V'`-side
/// data: `B`'s columns are `vt`'s rows).
fn rotate_right(vt: &mut Mat<f64>, i: usize, j: usize, c: f64, s: f64) {
    for col in 0..vt.ncols() {
        let (ai, aj) = (vt[(i, col)], vt[(j, col)]);
        vt[(j, col)] = c * aj + s * ai;
        vt[(i, col)] = c * ai - s * aj;
    }
}

/// The range in which `x^2 + y^2` neither overflows nor loses `x` or `y` to underflow
/// (LAPACK's `dlartg`: `sqrt(safmin)` and `sqrt(safmax / 2)`).
const ROOT_MIN: f64 = 1.4916681462400413e-154;
const ROOT_MAX: f64 = 9.480751908109176e153;

/// `(c, s, r)` with `c x + s y = r`, `-s x + c y = 0`, `r = hypot(x, y)`: `sqrt(x^2 + y^2)`
/// where both are inside [`ROOT_MIN`, `ROOT_MAX`] in magnitude (as LAPACK's `dlartg`; one
/// reciprocal for the two quotients), else `hypot`'s scaling. Two per Golub-Kahan step's
/// column: libm's `hypot` was a tenth of `fdi design`'s time on Painter Street's order-344
/// candidates.
fn givens(x: f64, y: f64) -> (f64, f64, f64) {
    if y == 0.0 {
        return (1.0, 0.0, x);
    }
    let (ax, ay) = (x.abs(), y.abs());
    if ax > ROOT_MIN && ax < ROOT_MAX && ay > ROOT_MIN && ay < ROOT_MAX {
        let r = (x * x + y * y).sqrt();
        let inv = 1.0 / r;
        (x * inv, y * inv, r)
    } else {
        // (The quotients themselves: `1 / r` of a subnormal `r` overflows.)
        let r = x.hypot(y);
        (x / r, y / r, r)
    }
}

/// The SVD of the upper bidiagonal `B` (diagonal `d`, superdiagonal `e`): on return `d`
/// holds the singular values (of either sign, unsorted) and `e` zeros; `vt`'s rows are
/// rotated as `B`'s columns are (`vt <- V_B' vt`), and the left rotations are appended to
/// `left` in the order made (`U_B` is their transposes' product in that order). `None` where
/// it does not converge within [`MAX_STEPS_PER_VALUE`] steps per value.
fn bidiagonal_svd(
    d: &mut [f64],
    e: &mut [f64],
    vt: &mut Mat<f64>,
    left: &mut Vec<LeftRotation>,
) -> Option<()> {
    let n = d.len();
    if n <= 1 {
        return Some(());
    }
    let eps = f64::EPSILON;
    let norm = d
        .iter()
        .chain(e.iter())
        .fold(0.0f64, |a, &x| a.max(x.abs()));
    if !norm.is_finite() {
        return None;
    }
    let tiny = eps * norm;
    let mut steps = 0usize;
    loop {
        for i in 0..n - 1 {
            if e[i].abs() <= eps * (d[i].abs() + d[i + 1].abs()) || e[i].abs() <= f64::MIN_POSITIVE
            {
                e[i] = 0.0;
            }
        }
        // The last unreduced block [lo, hi].
        let mut hi = n - 1;
        while hi > 0 && e[hi - 1] == 0.0 {
            hi -= 1;
        }
        if hi == 0 {
            return Some(());
        }
        let mut lo = hi - 1;
        while lo > 0 && e[lo - 1] != 0.0 {
            lo -= 1;
        }
        // A negligible diagonal entry: chased out of its row (or, the last, its column).
        if let Some(k) = (lo..hi).find(|&k| d[k].abs() <= tiny) {
            d[k] = 0.0;
            let mut f = e[k];
            e[k] = 0.0;
            for j in k + 1..=hi {
                let (c, s, r) = givens(d[j], f);
                d[j] = r;
                left.push(LeftRotation {
                    i: k as u32,
                    j: j as u32,
                    c,
                    s,
                });
                if j < hi {
                    f = -s * e[j];
                    e[j] *= c;
                }
            }
            continue;
        }
        if d[hi].abs() <= tiny {
            d[hi] = 0.0;
            let mut f = e[hi - 1];
            e[hi - 1] = 0.0;
            for j in (lo..hi).rev() {
                let (c, s, r) = givens(d[j], f);
                d[j] = r;
                rotate_right(vt, hi, j, c, s);
                if j > lo {
                    f = -s * e[j - 1];
                    e[j - 1] *= c;
                }
            }
            continue;
        }
        steps += 1;
        if steps > MAX_STEPS_PER_VALUE * n {
            return None;
        }
        golub_kahan_step(d, e, lo, hi, vt, left);
    }
}

/// One implicit QR step with a Wilkinson shift on the block `[lo, hi]` of `B` (Golub & Van
/// Loan, Algorithm 8.6.1): the shift from the trailing 2 x 2 of the block's `B' B`, then the
/// bulge chased down by alternate right and left rotations.
fn golub_kahan_step(
    d: &mut [f64],
    e: &mut [f64],
    lo: usize,
    hi: usize,
    vt: &mut Mat<f64>,
    left: &mut Vec<LeftRotation>,
) {
    let t11 = d[hi - 1] * d[hi - 1]
        + if hi - 1 > lo {
            e[hi - 2] * e[hi - 2]
        } else {
            0.0
        };
    let t12 = d[hi - 1] * e[hi - 1];
    let t22 = d[hi] * d[hi] + e[hi - 1] * e[hi - 1];
    let delta = 0.5 * (t11 - t22);
    let mu = if t12 == 0.0 {
        t22
    } else {
        let root = delta.hypot(t12);
        t22 - t12 * t12 / (delta + if delta >= 0.0 { root } else { -root })
    };
    let mut y = d[lo] * d[lo] - mu;
    let mut z = d[lo] * e[lo];
    for k in lo..hi {
        // Right rotation of columns k, k+1 zeroing z against y (for k > lo: the bulge at
        // (k-1, k+1) against e[k-1]).
        let (c, s, r) = givens(y, z);
        if k > lo {
            e[k - 1] = r;
        }
        // Column k <- c col_k + s col_(k+1), column k+1 <- c col_(k+1) - s col_k.
        let (dk, ek) = (d[k], e[k]);
        d[k] = c * dk + s * ek;
        e[k] = c * ek - s * dk;
        let bulge = s * d[k + 1];
        d[k + 1] *= c;
        rotate_right(vt, k + 1, k, c, s);
        // Left rotation of rows k, k+1 zeroing the bulge at (k+1, k) against d[k].
        let (c, s, r) = givens(d[k], bulge);
        d[k] = r;
        let (ek, dk1) = (e[k], d[k + 1]);
        e[k] = c * ek + s * dk1;
        d[k + 1] = c * dk1 - s * ek;
        left.push(LeftRotation {
            i: (k + 1) as u32,
            j: k as u32,
            c,
            s,
        });
        if k + 1 < hi {
            // The bulge at (k, k+2).
            y = e[k];
            z = s * e[k + 1];
            e[k + 1] *= c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `U diag(s) V'` (`p x m`, orthonormal factors from fixed trigonometric seeds).
    fn known(p: usize, m: usize, s: &[f64], seed: f64) -> Mat<f64> {
        let u = Mat::from_fn(p, m, |i, j| ((i * 7 + j * 3 + 1) as f64 * seed).sin())
            .qr()
            .compute_thin_Q();
        let v = Mat::from_fn(m, m, |i, j| {
            ((i * 5 + j * 11 + 1) as f64 * (seed + 0.13)).cos()
        })
        .qr()
        .compute_thin_Q();
        Mat::from_fn(p, m, |i, j| {
            (0..m).map(|k| u[(i, k)] * s[k] * v[(j, k)]).sum()
        })
    }

    /// The reference: `(R V diag(w / s)) U'` from faer's thin SVD.
    fn reference(
        g: &Mat<f64>,
        rhs: &Mat<f64>,
        weight: impl Fn(f64, f64) -> f64,
    ) -> (Vec<f64>, Mat<f64>) {
        let svd = g.thin_svd().unwrap();
        let s: Vec<f64> = (0..svd.S().dim()).map(|k| svd.S()[k]).collect();
        let mut rv = rhs * svd.V();
        for k in 0..s.len() {
            let w = weight(s[k], s[0]);
            let f = if w > 0.0 && s[k] > 0.0 { w / s[k] } else { 0.0 };
            for row in 0..rv.nrows() {
                rv[(row, k)] *= f;
            }
        }
        (s, &rv * svd.U().transpose())
    }

    fn hard(rel: f64) -> impl Fn(f64, f64) -> f64 {
        move |s, smax| if s > rel * smax { 1.0 } else { 0.0 }
    }

    #[test]
    fn the_singular_values_and_the_solution_are_the_full_svds() {
        // Square and tall; spectra flat, graded over twelve decades, with exact zeros, and
        // with clusters.
        let spectra: Vec<(usize, usize, Vec<f64>)> = vec![
            (1, 1, vec![2.5]),
            (3, 2, vec![1.0, 0.5]),
            (7, 7, (0..7).map(|k| 1.0 + k as f64).collect()),
            (
                40,
                30,
                (0..30)
                    .map(|k| 10f64.powf(-12.0 * k as f64 / 29.0))
                    .collect(),
            ),
            (
                60,
                25,
                (0..25)
                    .map(|k| if k < 20 { 0.9f64.powi(k) } else { 0.0 })
                    .collect(),
            ),
            (
                90,
                90,
                (0..90)
                    .map(|k| {
                        if k % 3 == 0 {
                            1.0
                        } else {
                            1.0 + 1e-9 * k as f64
                        }
                    })
                    .collect(),
            ),
            (130, 120, (0..120).map(|k| 0.97f64.powi(k)).collect()),
        ];
        for (p, m, s) in spectra {
            let g = known(p, m, &s, 0.71);
            let rhs = Mat::from_fn(3, m, |i, j| ((i + 2 * j) as f64 * 0.7).sin() + 0.3);
            for rel in [1e-10, 1e-3] {
                let got = solve(g.as_ref(), rhs.as_ref(), hard(rel)).unwrap();
                let (sv, want) = reference(&g, &rhs, hard(rel));
                for (k, (a, b)) in got.singular_values.iter().zip(&sv).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-13 * sv[0],
                        "{p}x{m} s_{k}: {a:e} against {b:e}"
                    );
                }
                // What the solution leaves of R: the dropped directions' share, as the full
                // SVD's, to the rounding a solution of condition `cond` carries (the normal
                // equations' `eps cond^2` would not pass where cond is 1e10); and, where the
                // kept part is well conditioned, the solution itself.
                let eps = f64::EPSILON;
                let kept_min = sv
                    .iter()
                    .copied()
                    .filter(|&v| v > rel * sv[0])
                    .fold(sv[0], f64::min);
                let cond = sv[0] / kept_min;
                let res = |x: &Mat<f64>| (&(x * &g) - &rhs).norm_l2() / rhs.norm_l2();
                let (a, b) = (res(&got.x), res(&want));
                assert!(
                    a <= 1.01 * b + 1e3 * eps * cond,
                    "{p}x{m} at {rel:e}: residual {a:e} against {b:e} (cond {cond:e})"
                );
                if cond <= 1e6 {
                    let off = (&got.x - &want).norm_l2() / want.norm_l2();
                    assert!(
                        off <= 1e3 * eps * cond * cond,
                        "{p}x{m} at {rel:e}: off by {off:e}"
                    );
                }
            }
        }
    }

    /// Many seeded systems of random shape, spectrum and structure (Gaussian, with exact
    /// zero and repeated columns, rows of very different size, nearly rank-deficient), with
    /// hard and tapered weights: the singular values and the residual as faer's thin SVD's.
    #[test]
    fn random_systems_agree_with_the_full_svd() {
        use rand::{Rng, SeedableRng};
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let eps = f64::EPSILON;
        for case in 0..150 {
            let m = rng.random_range(1..40usize);
            let p = m + rng.random_range(0..30usize);
            let q = rng.random_range(1..5usize);
            let mut g = Mat::from_fn(p, m, |_, _| -> f64 { StandardNormal.sample(&mut rng) });
            match case % 5 {
                1 if m > 2 => {
                    for i in 0..p {
                        g[(i, 1)] = 0.0;
                        g[(i, m - 1)] = g[(i, 0)];
                    }
                }
                2 => {
                    for i in 0..p {
                        let f = 10f64.powi(-(i as i32 % 12));
                        for j in 0..m {
                            g[(i, j)] *= f;
                        }
                    }
                }
                3 if m > 1 => {
                    // A column within 1e-13 of another's direction.
                    for i in 0..p {
                        g[(i, m - 1)] = g[(i, 0)] * (1.0 + 1e-13 * (i as f64).sin());
                    }
                }
                _ => {}
            }
            let rhs = Mat::from_fn(q, m, |_, _| -> f64 { StandardNormal.sample(&mut rng) });
            let taper = if case % 2 == 0 { 1.0 } else { 4.0 };
            let weight = move |s: f64, smax: f64| {
                let c = 1e-10 * smax;
                if taper == 1.0 {
                    if s > c {
                        1.0
                    } else {
                        0.0
                    }
                } else if s <= c / taper {
                    0.0
                } else if s >= c * taper {
                    1.0
                } else {
                    let t = ((s / c).ln() / taper.ln() + 1.0) / 2.0;
                    t * t * (3.0 - 2.0 * t)
                }
            };
            let got = solve(g.as_ref(), rhs.as_ref(), weight).unwrap();
            let (sv, want) = reference(&g, &rhs, weight);
            for (a, b) in got.singular_values.iter().zip(&sv) {
                assert!(
                    (a - b).abs() <= 1e-13 * sv[0].max(1e-300),
                    "case {case} ({p}x{m}): {a:e} against {b:e}"
                );
            }
            let kept_min = sv
                .iter()
                .copied()
                .filter(|&v| weight(v, sv[0]) > 0.0)
                .fold(sv[0], f64::min);
            let cond = sv[0] / kept_min.max(1e-300);
            let res = |x: &Mat<f64>| (&(x * &g) - &rhs).norm_l2() / rhs.norm_l2();
            let (a, b) = (res(&got.x), res(&want));
            assert!(
                a <= 1.01 * b + 1e3 * eps * cond,
                "case {case} ({p}x{m}, q {q}, taper {taper}): residual {a:e} against {b:e} (cond {cond:e})"
            );
        }
    }

    #[test]
    fn a_rotation_zeroes_its_second_entry_at_every_scale() {
        // Inside the fast range, at its edges, beyond it (a square overflows or underflows),
        // a subnormal and a zero first entry: `c x + s y = r`, `-s x + c y = 0`, `c^2 + s^2 =
        // 1`, all to rounding of `r`.
        let cases = [
            (3.0, 4.0),
            (-3.0, 4.0),
            (1e-3, -2.5),
            (1e200, 3e199),
            (1e-200, -4e-201),
            (2e-154, 3e-154),
            (1e154, 1e154),
            (1e-310, 3e-310),
            (0.0, 5e-324),
            (0.0, -2.0),
            (7.0, 1e-170),
        ];
        for (x, y) in cases {
            let (c, s, r) = givens(x, y);
            assert!(
                c.is_finite() && s.is_finite() && r.is_finite(),
                "{x:e}, {y:e}"
            );
            // (Plus a few of the subnormals' spacing: their products round absolutely.)
            let tol = 4.0 * f64::EPSILON * x.abs().max(y.abs()) + 8.0 * f64::from_bits(1);
            assert!((r.abs() - x.hypot(y)).abs() <= tol, "{x:e}, {y:e}");
            assert!((c * x + s * y - r).abs() <= tol, "{x:e}, {y:e}");
            assert!((-s * x + c * y).abs() <= tol, "{x:e}, {y:e}");
            let rel = 4.0 * f64::EPSILON + 8.0 * f64::from_bits(1) / r.abs();
            assert!((c * c + s * s - 1.0).abs() <= rel, "{x:e}, {y:e}");
        }
        assert_eq!(givens(-2.0, 0.0), (1.0, 0.0, -2.0));
    }

    #[test]
    fn a_wide_system_is_left_to_the_full_svd() {
        let g = Mat::<f64>::zeros(3, 5);
        let rhs = Mat::<f64>::zeros(2, 5);
        assert!(solve(g.as_ref(), rhs.as_ref(), hard(1e-10)).is_none());
    }

    #[test]
    fn the_bidiagonal_iteration_zeroes_a_zero_diagonal_entry_and_keeps_the_values() {
        // A bidiagonal matrix with zeros on its diagonal, inside and at the end.
        for d0 in [
            vec![1.0, 0.0, 2.0, 0.5],
            vec![1.0, 2.0, 0.5, 0.0],
            vec![0.0, 0.0, 3.0],
        ] {
            let n = d0.len();
            let e0: Vec<f64> = (0..n - 1).map(|k| 0.3 + 0.1 * k as f64).collect();
            let b = Mat::from_fn(n, n, |i, j| {
                if i == j {
                    d0[i]
                } else if j == i + 1 {
                    e0[i]
                } else {
                    0.0
                }
            });
            let mut want: Vec<f64> = b.singular_values().unwrap();
            want.sort_by(|a, b| b.total_cmp(a));
            let (mut d, mut e) = (d0.clone(), e0.clone());
            let mut vt = Mat::<f64>::identity(n, n);
            let mut left = Vec::new();
            bidiagonal_svd(&mut d, &mut e, &mut vt, &mut left).unwrap();
            assert!(e.iter().all(|&x| x == 0.0));
            // U_B from the rotations: B V_B = U_B diag(d).
            let mut u = Mat::<f64>::identity(n, n);
            for rot in left.iter().rev() {
                rot.apply_transpose(&mut u);
            }
            let bv = &b * vt.transpose();
            for i in 0..n {
                for j in 0..n {
                    assert!(
                        (bv[(i, j)] - u[(i, j)] * d[j]).abs() < 1e-14,
                        "{d0:?} ({i}, {j})"
                    );
                }
            }
            let mut got: Vec<f64> = d.iter().map(|x| x.abs()).collect();
            got.sort_by(|a, b| b.total_cmp(a));
            for (a, w) in got.iter().zip(&want) {
                assert!((a - w).abs() < 1e-14, "{d0:?}: {got:?} against {want:?}");
            }
        }
    }
}
