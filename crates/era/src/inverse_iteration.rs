//! The leading eigenvectors of a symmetric tridiagonal matrix by inverse iteration.
//!
//! [`crate::leading::gram_svd`] keeps a few hundred eigenvectors of a tridiagonal matrix
//! thousands square. Divide and conquer makes all of them, its merges' products `O(n^3)`
//! flops (0.23-0.26 s of the 2000-square Gram matrix of a two-output record at the defaults).
//! Inverse iteration (Wilkinson; LAPACK's `dstein`) makes only those asked for: the
//! eigenvalues first, all of them, by the root-free QL/QR iteration
//! ([`crate::tridiagonal_eigenvalues`], `O(n^2)`), then for each one kept, `lambda`, a few
//! solves
//!
//! $$(T - \lambda I)\, x_{i+1} = x_i / \|x_i\|$$
//!
//! from a seeded random start, `T - lambda I` factored once by Gaussian elimination with
//! partial pivoting (`O(n)` each), and the `k` vectors orthonormalized together in the
//! order of their eigenvalues, largest first (Cholesky QR twice): in a cluster of close
//! eigenvalues that takes out of each vector its components along the larger ones, as
//! `dstein`'s Gram-Schmidt does.
//!
//! A computed eigenvalue is within a few `eps ||T||` of one of `T`'s, so each solve
//! multiplies the start's component along its eigenvector by about `1 / (eps ||T||)` and the
//! others by `1 / gap` at most: the vector is accurate to `eps ||T|| / gap`, the bound of
//! divide and conquer too. Every vector's residual `||T x - rho x||` (`rho` its Rayleigh
//! quotient) is checked against [`residual_bound`] after the orthonormalization; where one
//! is not met (or a solve overflows, or the Cholesky factor fails), [`leading_eigenvectors`]
//! returns `None` and the caller takes divide and conquer.
//!
//! # References
//! - J. H. Wilkinson, *The Algebraic Eigenvalue Problem*, Oxford, 1965, ch. 9.
//! - E. Anderson et al., *LAPACK Users' Guide*, 3rd ed., SIAM, 1999 (`dstein`, `dgttrf`).
//! - Y. Yamamoto, Y. Nakatsukasa, Y. Yanagisawa, T. Fukaya, "Roundoff error analysis of the
//!   CholeskyQR2 algorithm", ETNA 44, 2015.

use faer::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Solves per vector at most; two are enough for an eigenvalue from the QL iteration.
const MAX_SOLVES: usize = 5;

/// A symmetric tridiagonal matrix: its diagonal (`n`) and subdiagonal (`n - 1`).
#[derive(Debug, Clone, Copy)]
pub struct Tridiagonal<'a> {
    /// The diagonal.
    pub diag: &'a [f64],
    /// The subdiagonal (and superdiagonal), one shorter.
    pub sub: &'a [f64],
}

impl Tridiagonal<'_> {
    fn dim(&self) -> usize {
        self.diag.len()
    }

    /// The 1-norm (the infinity norm: symmetric).
    pub fn norm(&self) -> f64 {
        let n = self.dim();
        (0..n)
            .map(|i| {
                let below = if i + 1 < n { self.sub[i].abs() } else { 0.0 };
                let above = if i > 0 { self.sub[i - 1].abs() } else { 0.0 };
                self.diag[i].abs() + below + above
            })
            .fold(0.0, f64::max)
    }

    /// `(T x)_i`.
    #[inline(always)]
    fn row(&self, x: &[f64], i: usize) -> f64 {
        let mut tx = self.diag[i] * x[i];
        if i > 0 {
            tx += self.sub[i - 1] * x[i - 1];
        }
        if i + 1 < self.dim() {
            tx += self.sub[i] * x[i + 1];
        }
        tx
    }

    /// The Rayleigh quotient `x' T x` of a unit `x`.
    fn rayleigh(&self, x: &[f64]) -> f64 {
        (0..self.dim()).map(|i| x[i] * self.row(x, i)).sum()
    }

    /// `||T x - lambda x||_2`.
    fn residual(&self, lambda: f64, x: &[f64]) -> f64 {
        (0..self.dim())
            .map(|i| {
                let r = self.row(x, i) - lambda * x[i];
                r * r
            })
            .sum::<f64>()
            .sqrt()
    }
}

/// The largest residual `||T x - rho x||` [`leading_eigenvectors`] accepts of a unit vector
/// and its Rayleigh quotient `rho`: `n eps ||T||` (LAPACK's test ratio of one), at least
/// `16 eps ||T||`. An eigenvector from inverse iteration has a residual of a few
/// `eps ||T||`.
pub fn residual_bound(t: Tridiagonal<'_>) -> f64 {
    t.dim().max(16) as f64 * f64::EPSILON * t.norm()
}

/// `T - lambda I` factored by Gaussian elimination with partial pivoting (`dgttrf`): `L`
/// unit lower bidiagonal (its multipliers `dl`), `U` upper with two superdiagonals (`d`,
/// `du`, `du2`), row `i` swapped with `i + 1` where `swapped[i]`.
struct Factor {
    dl: Vec<f64>,
    d: Vec<f64>,
    du: Vec<f64>,
    du2: Vec<f64>,
    swapped: Vec<bool>,
}

impl Factor {
    /// Factors `t - lambda I`, pivots smaller than `tiny` replaced by `tiny` (of their sign):
    /// the solves then grow the eigenvector by `1 / tiny` instead of dividing by zero.
    fn new(t: Tridiagonal<'_>, lambda: f64, tiny: f64) -> Self {
        let n = t.dim();
        let mut dl = t.sub.to_vec();
        let mut d: Vec<f64> = t.diag.iter().map(|x| x - lambda).collect();
        let mut du = t.sub.to_vec();
        let mut du2 = vec![0.0; n.saturating_sub(2)];
        let mut swapped = vec![false; n.saturating_sub(1)];
        for i in 0..n.saturating_sub(1) {
            if d[i].abs() >= dl[i].abs() {
                // No interchange: eliminate dl[i].
                if d[i] != 0.0 {
                    let fact = dl[i] / d[i];
                    dl[i] = fact;
                    d[i + 1] -= fact * du[i];
                }
            } else {
                // Rows i and i + 1 interchanged.
                let fact = d[i] / dl[i];
                d[i] = dl[i];
                dl[i] = fact;
                let temp = du[i];
                du[i] = d[i + 1];
                d[i + 1] = temp - fact * d[i + 1];
                if i + 2 < n {
                    du2[i] = du[i + 1];
                    du[i + 1] *= -fact;
                }
                swapped[i] = true;
            }
        }
        for p in &mut d {
            if p.abs() < tiny {
                *p = if p.is_sign_negative() { -tiny } else { tiny };
            }
        }
        Self {
            dl,
            d,
            du,
            du2,
            swapped,
        }
    }

    /// Solves `(T - lambda I) x = b` in place (`dgtts2`).
    fn solve(&self, b: &mut [f64]) {
        let n = self.d.len();
        for i in 0..n.saturating_sub(1) {
            if self.swapped[i] {
                let temp = b[i] - self.dl[i] * b[i + 1];
                b[i] = b[i + 1];
                b[i + 1] = temp;
            } else {
                b[i + 1] -= self.dl[i] * b[i];
            }
        }
        if n == 0 {
            return;
        }
        b[n - 1] /= self.d[n - 1];
        if n > 1 {
            b[n - 2] = (b[n - 2] - self.du[n - 2] * b[n - 1]) / self.d[n - 2];
        }
        for i in (0..n.saturating_sub(2)).rev() {
            b[i] = (b[i] - self.du[i] * b[i + 1] - self.du2[i] * b[i + 2]) / self.d[i];
        }
    }
}

/// Scales `x` to unit length; `false` where its length is zero or not finite.
fn normalize(x: &mut [f64]) -> bool {
    let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(norm.is_finite() && norm > 0.0) {
        return false;
    }
    x.iter_mut().for_each(|v| *v /= norm);
    true
}

/// The eigenvector of `lambda` by inverse iteration from the `j`-th seeded start: at least two
/// solves, at most [`MAX_SOLVES`], until its residual with its Rayleigh quotient is within
/// `bound`. `None` where a solve overflows or the residual is not met.
fn inverse_iteration(t: Tridiagonal<'_>, lambda: f64, j: usize, bound: f64) -> Option<Vec<f64>> {
    let n = t.dim();
    let tiny = f64::EPSILON * t.norm().max(f64::MIN_POSITIVE);
    let factor = Factor::new(t, lambda, tiny);
    let mut rng = ChaCha8Rng::seed_from_u64(0x1e5e_u64 ^ ((j as u64) << 20));
    let mut x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    normalize(&mut x).then_some(())?;
    for step in 0..MAX_SOLVES {
        factor.solve(&mut x);
        normalize(&mut x).then_some(())?;
        if step >= 1 && t.residual(t.rayleigh(&x), &x) <= bound {
            return Some(x);
        }
    }
    None
}

/// Rows per block of [`cholesky_qr`]'s triangular solve: fixed, so that the split does not
/// depend on the number of threads.
const SOLVE_ROWS: usize = 256;

/// `x` with orthonormal columns spanning, column by column, what `x`'s first columns span
/// (`x L'^-1`, `L` the Cholesky factor of `x' x`: `x' x`'s lower triangle alone, factored on
/// one thread, the solve by blocks of rows on rayon's threads, each block on one). `None`
/// where `x' x` is not numerically positive definite.
fn cholesky_qr(x: &Mat<f64>) -> Option<Mat<f64>> {
    use rayon::prelude::*;
    let (n, k) = (x.nrows(), x.ncols());
    // The factor on this thread whatever faer's global parallelism (the same bits).
    let mut l = crate::leading::gram_lower(x.as_ref());
    {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::linalg::cholesky::llt::factor;
        let params = Default::default();
        let mut mem = MemBuffer::new(factor::cholesky_in_place_scratch::<f64>(
            k,
            faer::Par::Seq,
            params,
        ));
        factor::cholesky_in_place(
            l.as_mut(),
            Default::default(),
            faer::Par::Seq,
            MemStack::new(&mut mem),
            params,
        )
        .ok()?;
    }
    let l = l.as_ref();
    // Each block of rows: q' = L^-1 x'.
    let blocks: Vec<Mat<f64>> = (0..n.div_ceil(SOLVE_ROWS))
        .into_par_iter()
        .map(|b| {
            let r0 = b * SOLVE_ROWS;
            let mut qt = x.subrows(r0, SOLVE_ROWS.min(n - r0)).transpose().to_owned();
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                l,
                qt.as_mut(),
                faer::Par::Seq,
            );
            qt
        })
        .collect();
    let mut q = Mat::<f64>::zeros(n, k);
    for (b, qt) in blocks.iter().enumerate() {
        q.as_mut()
            .subrows_mut(b * SOLVE_ROWS, qt.ncols())
            .copy_from(qt.transpose());
    }
    let finite = (0..k).all(|j| q.col(j).iter().all(|v| v.is_finite()));
    finite.then_some(q)
}

/// The eigenvalues of `t` nearest `values` (eigenvalues of `t`, as
/// [`crate::tridiagonal_eigenvalues::eigenvalues`] gives them, in the order wanted, largest first for [`crate::leading`]) and their unit eigenvectors,
/// orthonormal, as columns: each vector from inverse iteration (in parallel, each on one
/// thread: the same bits with any number of threads), then all orthonormalized in that
/// order; each value the Rayleigh quotient of its vector (off by the square of its vector's
/// error, to its own rounding: closer to bisection's than the iteration's values). Each
/// column's sign makes its largest entry positive. `None` where a vector's residual exceeds
/// [`residual_bound`] (the caller takes divide and conquer).
pub fn leading_eigenvectors(t: Tridiagonal<'_>, values: &[f64]) -> Option<(Vec<f64>, Mat<f64>)> {
    use rayon::prelude::*;
    let n = t.dim();
    let k = values.len();
    if k == 0 || n == 0 {
        return Some((values.to_vec(), Mat::zeros(n, k)));
    }
    let bound = residual_bound(t);
    let vectors: Vec<Vec<f64>> = values
        .par_iter()
        .enumerate()
        .map(|(j, &lambda)| inverse_iteration(t, lambda, j, bound))
        .collect::<Option<_>>()?;
    let x = Mat::from_fn(n, k, |i, j| vectors[j][i]);
    let mut q = cholesky_qr(&cholesky_qr(&x)?)?;
    let mut refined = Vec::with_capacity(k);
    for j in 0..k {
        let column = q.col_as_slice_mut(j);
        let big = (1..n).fold(0, |b, i| {
            if column[i].abs() > column[b].abs() {
                i
            } else {
                b
            }
        });
        if column[big] < 0.0 {
            column.iter_mut().for_each(|v| *v = -*v);
        }
        let rho = t.rayleigh(column);
        let residual = t.residual(rho, column);
        if residual.is_nan() || residual > bound {
            return None;
        }
        refined.push(rho);
    }
    Some((refined, q))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tridiagonal matrix with clusters: a few separated eigenvalues above a dense floor
    /// (like the Gram matrix of a noisy Hankel matrix), from a seeded random one.
    fn clustered(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let diag: Vec<f64> = (0..n)
            .map(|i| {
                if i % 97 == 0 {
                    3.0 + rng.random_range(0.0..1.0)
                } else {
                    1e-6 * rng.random_range(0.5..1.5)
                }
            })
            .collect();
        let sub: Vec<f64> = (0..n - 1)
            .map(|_| 1e-5 * rng.random_range(-1.0..1.0))
            .collect();
        (diag, sub)
    }

    /// The `i`-th smallest eigenvalue by bisection.
    fn bisect(t: Tridiagonal<'_>, i: usize) -> f64 {
        crate::tridiagonal_eigenvalues::tests::bisect(t.diag, t.sub, i)
    }

    /// The full eigendecomposition by faer, for comparison: values ascending, vectors.
    fn full(t: Tridiagonal<'_>) -> (Vec<f64>, Mat<f64>) {
        let n = t.dim();
        let m = Mat::from_fn(n, n, |i, j| {
            if i == j {
                t.diag[i]
            } else if i == j + 1 {
                t.sub[j]
            } else if j == i + 1 {
                t.sub[i]
            } else {
                0.0
            }
        });
        let evd = m.self_adjoint_eigen(faer::Side::Lower).unwrap();
        let s = (0..n).map(|i| evd.S()[i]).collect();
        (s, evd.U().to_owned())
    }

    /// On separated, clustered and graded spectra: the QR algorithm's values are faer's full
    /// decomposition's to rounding, the refined ones bisection's to a few units of
    /// `eps ||T||`, every vector's residual is as small as the full decomposition's (far
    /// under what a wrong factor or solve gives), the columns are orthonormal to rounding,
    /// and where an eigenvalue is separated its vector is the full decomposition's (up to
    /// sign).
    #[test]
    fn the_leading_eigenvectors_are_the_full_decompositions() {
        use crate::tridiagonal_eigenvalues::tests::{graded, random};
        let random = random(300, &mut ChaCha8Rng::seed_from_u64(9));
        // The (1, -2, 1) second difference: eigenvalues 2 - 2 cos(j pi / (n + 1)), close at
        // both ends.
        let laplace = (vec![2.0; 400], vec![-1.0; 399]);
        let graded = graded(250, 1e-3);
        for (name, (diag, sub), k) in [
            ("random", random, 80),
            ("laplace", laplace, 150),
            ("graded", graded, 60),
            ("clustered", clustered(600, 3), 120),
        ] {
            let t = Tridiagonal {
                diag: &diag,
                sub: &sub,
            };
            let n = diag.len();
            let values = crate::tridiagonal_eigenvalues::eigenvalues(t.diag, t.sub).unwrap();
            let (want, u) = full(t);
            let norm = t.norm();
            for (g, w) in values.iter().zip(&want) {
                assert!((g - w).abs() < 1e-13 * norm, "{name}: {g} for {w}");
            }
            let top: Vec<f64> = values.iter().rev().take(k).copied().collect();
            let (refined, q) = leading_eigenvectors(t, &top).unwrap();
            assert_eq!((q.nrows(), q.ncols()), (n, k));
            let unit = f64::EPSILON * norm;
            let (mut worst, mut worst_full): (f64, f64) = (0.0, 0.0);
            for (j, &rho) in refined.iter().enumerate() {
                let w = want[n - 1 - j];
                // Bisection's value (to the last bit of its Sturm counts): the quotient within
                // its own rounding, `O(sqrt(n))` units.
                let b = bisect(t, n - 1 - j);
                let within = unit * (n as f64).sqrt();
                assert!((rho - b).abs() < within, "{name} {j}: {rho} for {b}");
                let col: Vec<f64> = q.col(j).iter().copied().collect();
                worst = worst.max(t.residual(rho, &col));
                let theirs: Vec<f64> = u.col(n - 1 - j).iter().copied().collect();
                worst_full = worst_full.max(t.residual(w, &theirs));
            }
            // As small as divide and conquer's own (within a factor of two), a few units.
            assert!(
                worst < (2.0 * worst_full).max(4.0 * unit),
                "{name}: residual {:.1} against {:.1} units",
                worst / unit,
                worst_full / unit
            );
            let qtq = q.transpose() * &q;
            for i in 0..k {
                for j in 0..k {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((qtq[(i, j)] - want).abs() < 1e-13, "{name} Q'Q ({i}, {j})");
                }
            }
            // Separated by a gap of 1e-6 ||T|| or more: the vector to about eps / 1e-6.
            for j in 0..k {
                let idx = n - 1 - j;
                let gap = [idx.checked_sub(1), (idx + 1 < n).then_some(idx + 1)]
                    .into_iter()
                    .flatten()
                    .map(|i| (want[i] - want[idx]).abs())
                    .fold(f64::INFINITY, f64::min);
                if gap < 1e-6 * norm {
                    continue;
                }
                let dot: f64 = (0..n).map(|i| q[(i, j)] * u[(i, idx)]).sum();
                assert!(
                    (dot.abs() - 1.0).abs() < 1e-9,
                    "{name} {j}: |<q, u>| = {}",
                    dot.abs()
                );
            }
        }
    }

    /// Repeated eigenvalues (a matrix that splits into equal blocks): the vectors still span
    /// the eigenspace, orthonormal.
    #[test]
    fn a_repeated_eigenvalue_gets_orthonormal_vectors() {
        let block = [2.0, 1.0, 3.0];
        let diag: Vec<f64> = block.iter().cycle().take(9).copied().collect();
        let sub = vec![0.5, 0.25, 0.0, 0.5, 0.25, 0.0, 0.5, 0.25];
        let t = Tridiagonal {
            diag: &diag,
            sub: &sub,
        };
        let values = crate::tridiagonal_eigenvalues::eigenvalues(t.diag, t.sub).unwrap();
        let top: Vec<f64> = values.iter().rev().take(3).copied().collect();
        assert!((top[0] - top[2]).abs() < 1e-14 * t.norm(), "{top:?}");
        let (refined, q) = leading_eigenvectors(t, &top).unwrap();
        let qtq = q.transpose() * &q;
        for i in 0..3 {
            for j in 0..3 {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((qtq[(i, j)] - want).abs() < 1e-13);
            }
            let col: Vec<f64> = q.col(i).iter().copied().collect();
            assert!(t.residual(refined[i], &col) < 4.0 * f64::EPSILON * t.norm());
        }
    }

    /// Inverse iteration from a value twice over finds one eigenvector twice, which no
    /// orthonormalization makes two: refused, and the caller takes divide and conquer.
    #[test]
    fn one_eigenvalue_asked_for_twice_is_refused() {
        let (diag, sub) = (vec![2.0; 50], vec![-1.0; 49]);
        let t = Tridiagonal {
            diag: &diag,
            sub: &sub,
        };
        let values = crate::tridiagonal_eigenvalues::eigenvalues(t.diag, t.sub).unwrap();
        assert!(leading_eigenvectors(t, &[values[49], values[49]]).is_none());
        assert!(leading_eigenvectors(t, &[values[49], values[48]]).is_some());
    }

    /// Each vector on one thread from its own seed: the same bits on one thread and on four.
    #[test]
    fn the_vectors_do_not_depend_on_the_threads() {
        faer::set_global_parallelism(faer::Par::Seq);
        let (diag, sub) = clustered(500, 5);
        let t = Tridiagonal {
            diag: &diag,
            sub: &sub,
        };
        let values = crate::tridiagonal_eigenvalues::eigenvalues(t.diag, t.sub).unwrap();
        let top: Vec<f64> = values.iter().rev().take(100).copied().collect();
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| leading_eigenvectors(t, &top).unwrap())
        };
        assert!(on(1) == on(4));
    }
}
