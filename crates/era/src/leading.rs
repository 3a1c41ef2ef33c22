//! The leading singular triplets of a large matrix by randomized subspace iteration.
//!
//! ERA keeps at most a few hundred states of a Hankel matrix thousands of rows square (the
//! default `l x l` blocks of a 1000-lag observer: 2000 x 2000 for two outputs). A full SVD
//! of it bidiagonalizes the whole matrix, half of it in matrix-vector products that run at
//! memory speed; the leading `k` triplets need only products of the matrix with `2k`
//! columns at a time (Halko, Martinsson & Tropp 2011, Algorithms 4.4 and 5.1):
//!
//! $$Y = (A A')^{p} A \Omega,\quad Q = \mathrm{orth}(Y),\quad Q' A = \tilde U S V',\quad
//!   U = Q \tilde U,$$
//!
//! with `Omega` a Gaussian `n x 2k` matrix from a fixed seed (the same answer on every run
//! and machine) and `Q` orthonormalized after every product. The `j`-th triplet is accurate
//! to about `(s_(2k+1) / s_j)^(2p+1)`; the leading ones, which carry the model, to rounding.
//!
//! # References
//! - N. Halko, P. G. Martinsson, J. A. Tropp, "Finding structure with randomness:
//!   probabilistic algorithms for constructing approximate matrix decompositions", SIAM
//!   Review 53(2), 2011, doi:10.1137/090771806.

use crate::inverse_iteration::{self, Tridiagonal};
use faer::{Mat, MatRef};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Settings of [`leading_svd`].
#[derive(Debug, Clone, PartialEq)]
pub struct LeadingOptions {
    /// Columns of the sketch per triplet kept. Default 2.
    pub oversampling: f64,
    /// Power iterations `p` (products with `A A'`). Default 3.
    pub power_iterations: usize,
    /// Seed of the Gaussian test matrix. Default 1.
    pub seed: u64,
}

impl Default for LeadingOptions {
    fn default() -> Self {
        Self {
            oversampling: 2.0,
            power_iterations: 3,
            seed: 1,
        }
    }
}

/// The leading singular triplets of a matrix: `U` and `V` with [`LeadingSvd::s`]'s columns.
#[derive(Debug, Clone)]
pub struct LeadingSvd {
    /// Left singular vectors (`m x l`).
    pub u: Mat<f64>,
    /// Singular values, largest first (`l` of them: the sketch's, `l >= k`).
    pub s: Vec<f64>,
    /// Right singular vectors (`n x l`).
    pub v: Mat<f64>,
}

/// Whether [`leading_svd`] of `k` triplets pays against a full SVD of an `m x n` matrix:
/// when its sketch is at most 40% of the smaller side, and the matrix is large enough for the
/// full SVD to matter (at least [`GRAM_MIN_SIDE`] on the smaller side).
pub fn pays(m: usize, n: usize, k: usize, opts: &LeadingOptions) -> bool {
    let small = m.min(n);
    let sketch = sketch_columns(k, small, opts);
    small >= GRAM_MIN_SIDE && (sketch as f64) <= 0.4 * small as f64
}

/// How [`crate::Factored`] takes the leading `k` triplets of an `m x n` Hankel matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The eigendecomposition of its Gram matrix ([`gram_svd`]): from [`GRAM_MIN_SIDE`] to
    /// [`GRAM_MAX_SIDE`] on the smaller side, where the sketch of `k` triplets is smaller
    /// than that side. A full SVD of the `3332 x 1666` Hankel matrix of a four-output
    /// record at the defaults took 1.46 s, this 0.6 s on one thread; exact to the rounding of
    /// the squares, and where that shows (a singular value it returns below
    /// [`GRAM_RESOLVED`] of the largest) the full SVD is taken after all.
    Gram,
    /// The randomized sketch ([`leading_svd`]): beyond [`GRAM_MAX_SIDE`], where it
    /// [`pays`]; the Hankel matrix's products by FFT ([`crate::hankel_product`]).
    Sketch,
    /// The full thin SVD.
    Full,
}

/// The [`Method`] for the leading `k` triplets of an `m x n` matrix.
pub fn method(m: usize, n: usize, k: usize, opts: &LeadingOptions) -> Method {
    let small = m.min(n);
    if (GRAM_MIN_SIDE..=GRAM_MAX_SIDE).contains(&small) && sketch_columns(k, small, opts) < small {
        Method::Gram
    } else if pays(m, n, k, opts) {
        Method::Sketch
    } else {
        Method::Full
    }
}

/// The smallest side for which [`Method::Gram`] or [`Method::Sketch`] is taken over the full
/// SVD (below it the full SVD takes a few tens of milliseconds).
pub const GRAM_MIN_SIDE: usize = 600;

/// The smallest singular value, relative to the largest, that [`gram_svd`] is trusted to
/// return: its square is then `1e-12` of the largest square, resolved to about `1e-4`
/// relative (the eigendecomposition's rounding is about `n eps` of the largest). Noisy
/// records stay far above it over the orders ERA keeps (the truss at 1% noise: `s_800 / s_1
/// = 1e-3`); noise-free ones fall to a rounding cliff at `1e-12` that only the full SVD
/// resolves.
pub const GRAM_RESOLVED: f64 = 1e-6;

/// Whether the values [`gram_svd`] returned are all resolved ([`GRAM_RESOLVED`]).
pub fn resolved(s: &[f64]) -> bool {
    match (s.first(), s.last()) {
        (Some(&first), Some(&last)) => first > 0.0 && last > GRAM_RESOLVED * first,
        _ => false,
    }
}

/// Columns per block of [`product`]: fixed, so that how a product is split does not depend
/// on the number of threads.
const PRODUCT_COLUMNS: usize = 128;

/// The blocks of `width` columns `[j0, j0 + w)` of an `n`-column result, each from
/// `block(j0, w)`, on rayon's threads; in order. The split depends on `n` and `width` alone,
/// so each block's bits do not depend on the number of threads.
fn column_blocks(
    n: usize,
    width: usize,
    block: impl Fn(usize, usize) -> Mat<f64> + Sync,
) -> Vec<Mat<f64>> {
    use rayon::prelude::*;
    (0..n.div_ceil(width))
        .into_par_iter()
        .map(|c| {
            let j0 = c * width;
            block(j0, width.min(n - j0))
        })
        .collect()
}

/// [`column_blocks`] joined: the `rows x n` matrix whose columns `[j0, j0 + w)` are
/// `block(j0, w)`.
pub(crate) fn joined_column_blocks(
    rows: usize,
    n: usize,
    width: usize,
    block: impl Fn(usize, usize) -> Mat<f64> + Sync,
) -> Mat<f64> {
    let blocks = column_blocks(n, width, block);
    let mut out = Mat::<f64>::zeros(rows, n);
    for (c, block) in blocks.iter().enumerate() {
        out.as_mut()
            .subcols_mut(c * width, block.ncols())
            .copy_from(block);
    }
    out
}

/// `lhs rhs` by faer's kernel on one thread.
fn product_seq(lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(lhs.nrows(), rhs.ncols());
    faer::linalg::matmul::matmul(
        out.as_mut(),
        faer::Accum::Replace,
        lhs,
        rhs,
        1.0,
        faer::Par::Seq,
    );
    out
}

/// `a b`, its columns in blocks of 128 (`PRODUCT_COLUMNS`), each by faer's kernel on one
/// thread, the blocks on rayon's threads: the same bits with any number of threads (faer's
/// own parallel product is not promised to split its sums alike on every thread count).
pub fn product(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    joined_column_blocks(a.nrows(), b.ncols(), PRODUCT_COLUMNS, |j0, w| {
        product_seq(a, b.subcols(j0, w))
    })
}

/// The lower triangle (and the diagonal blocks' upper part) of `x' x`, `x` being `m x n`:
/// block column `[j0, j1)` is `x[:, j0..]' x[:, j0..j1]`, in blocks of [`PRODUCT_COLUMNS`]
/// on rayon's threads as in [`product`] (half the flops of the whole product).
pub(crate) fn gram_lower(x: MatRef<'_, f64>) -> Mat<f64> {
    let n = x.ncols();
    let blocks = column_blocks(n, PRODUCT_COLUMNS, |j0, w| {
        product_seq(x.subcols(j0, n - j0).transpose(), x.subcols(j0, w))
    });
    let mut g = Mat::<f64>::zeros(n, n);
    for (c, block) in blocks.iter().enumerate() {
        let j0 = c * PRODUCT_COLUMNS;
        g.as_mut()
            .submatrix_mut(j0, j0, n - j0, block.ncols())
            .copy_from(block);
    }
    g
}

/// The lower triangle (and the diagonal blocks' upper part) of the Gram matrix of the block
/// Hankel matrix `H(0)` of `markov` ([`crate::hankel`], `alpha x beta` blocks) on its
/// smaller side: `H' H` (`beta r` square) when `wide` is false, else `H H'` (`alpha q`
/// square). With `Z_t = Y_t` (tall) or `Y_t'` (wide) and `c` the blocks summed over
/// (`alpha`, or `beta`), block `(j, j')` is `sum_(i<c) Z_(i+j+1)' Z_(i+j'+1)`, and each
/// block follows from its diagonal neighbour,
///
/// $$G_{j j'} = G_{j-1, j'-1} - Z_j' Z_{j'} + Z_{c+j}' Z_{c+j'},$$
///
/// so only the first block column is summed: `O(c s^2 p)` plus `O(s^2 p)` per block
/// (`p x s` blocks) where the product takes `O(c p)` per entry (four outputs at the
/// defaults: 0.1 s to 0.01 s). The recursion's rounding is about `sqrt(c) eps` of the
/// largest entry, below the eigendecomposition's own `n eps` of it.
pub fn hankel_gram_lower(markov: &[Mat<f64>], alpha: usize, beta: usize, wide: bool) -> Mat<f64> {
    let (q, r) = (markov[0].nrows(), markov[0].ncols());
    // Block t as Z_t (p x s): entry (c, b).
    let (p, s, count, size) = if wide {
        (r, q, beta, alpha)
    } else {
        (q, r, alpha, beta)
    };
    let z = |t: usize, c: usize, b: usize| {
        if wide {
            markov[t][(b, c)]
        } else {
            markov[t][(c, b)]
        }
    };
    // Each `Z_t`'s columns contiguous (`zt[(t s + b) p + c]`): the sums below stream them.
    let zt: Vec<f64> = (0..count + size)
        .flat_map(|t| (0..s).flat_map(move |b| (0..p).map(move |c| z(t, c, b))))
        .collect();
    let col = |t: usize, b: usize| &zt[(t * s + b) * p..][..p];
    let n = size * s;
    let mut g = Mat::<f64>::zeros(n, n);
    // Column `(j2, b2)` depends on column `(j2 - 1, b2)` alone: the `s` chains of columns
    // `b2, s + b2, 2 s + b2, ...` are independent, one per rayon task (each entry the same
    // operations in the same order on any number of threads).
    let mut chains: Vec<Vec<&mut [f64]>> = (0..s).map(|_| Vec::with_capacity(size)).collect();
    for (c, column) in g.as_mut().col_iter_mut().enumerate() {
        let column = column
            .try_as_col_major_mut()
            .expect("an owned matrix's columns are contiguous")
            .as_slice_mut();
        chains[c % s].push(column);
    }
    use rayon::prelude::*;
    chains
        .into_par_iter()
        .enumerate()
        .for_each(|(b2, mut columns)| {
            // The first block column, summed.
            if let Some(first) = columns.first_mut() {
                for j in 0..size {
                    for b in 0..s {
                        let mut x = 0.0;
                        for i in 0..count {
                            for (u, w) in col(i + j + 1, b).iter().zip(col(i + 1, b2)) {
                                x += u * w;
                            }
                        }
                        first[j * s + b] = x;
                    }
                }
            }
            // Down each block diagonal: column `(j2, b2)` from column `(j2 - 1, b2)`.
            for j2 in 1..size {
                let (before, after) = columns.split_at_mut(j2);
                let (previous, current) = (&*before[j2 - 1], &mut *after[0]);
                let (near, far) = (col(j2, b2), col(count + j2, b2));
                for j in j2..size {
                    for b in 0..s {
                        let mut x = previous[(j - 1) * s + b];
                        let (mut out, mut inn) = (0.0, 0.0);
                        for ((u, w), (uf, wf)) in col(j, b)
                            .iter()
                            .zip(near)
                            .zip(col(count + j, b).iter().zip(far))
                        {
                            out += u * w;
                            inn += uf * wf;
                        }
                        x += inn - out;
                        current[j * s + b] = x;
                    }
                }
            }
        });
    g
}

/// The sketch's columns for `k` triplets of a matrix whose smaller side is `small`.
pub fn sketch_columns(k: usize, small: usize, opts: &LeadingOptions) -> usize {
    ((k as f64 * opts.oversampling.max(1.0)).ceil() as usize)
        .max(k + 10)
        .min(small)
}

/// Orthonormal columns spanning `y`'s (the thin `Q` of its QR factorization): faer's
/// Householder QR, its products split in two whatever the pool (as the tridiagonalization's:
/// the same bits on any number of threads), and `Q` formed in fixed blocks of
/// [`PRODUCT_COLUMNS`] columns on rayon's threads (each column's arithmetic that of its
/// block). The 4000 x 800 sketches of a four-output Hankel matrix of 1000 x 1600 blocks:
/// 0.34 s each where faer's `qr().compute_thin_Q()` ran on one thread.
fn orth(y: &Mat<f64>) -> Mat<f64> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::qr::no_pivoting::factor;
    let (m, l) = (y.nrows(), y.ncols());
    let k = m.min(l);
    if k == 0 {
        return Mat::zeros(m, 0);
    }
    let par = faer::Par::rayon(2);
    let bs = factor::recommended_block_size::<f64>(m, l);
    let mut qr = y.clone();
    let mut coeff = Mat::<f64>::zeros(bs, k);
    let params = Default::default();
    let mut mem = MemBuffer::new(factor::qr_in_place_scratch::<f64>(m, l, bs, par, params));
    factor::qr_in_place(
        qr.as_mut(),
        coeff.as_mut(),
        par,
        MemStack::new(&mut mem),
        params,
    );
    reflected_in_blocks(
        qr.as_ref().subcols(0, k),
        coeff.as_ref(),
        0,
        m,
        k,
        |j0, w| Mat::from_fn(m, w, |i, j| if i == j0 + j { 1.0 } else { 0.0 }),
    )
}

/// The `rows x cols` matrix whose columns `[j0, j0 + w)` are `start(j0, w)` with the block
/// Householder sequence (`basis`, `coeff`: faer's layout) applied from the left to their rows
/// from `offset` on, in fixed blocks of [`PRODUCT_COLUMNS`] columns on rayon's threads, each
/// on one (each column's arithmetic that of its block whatever the number of threads).
fn reflected_in_blocks(
    basis: MatRef<'_, f64>,
    coeff: MatRef<'_, f64>,
    offset: usize,
    rows: usize,
    cols: usize,
    start: impl Fn(usize, usize) -> Mat<f64> + Sync,
) -> Mat<f64> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::householder as hh;
    let (n, bs) = (basis.nrows(), coeff.nrows());
    joined_column_blocks(rows, cols, PRODUCT_COLUMNS, |j0, w| {
        let mut block = start(j0, w);
        let mut mem = MemBuffer::new(
            hh::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(n, bs, w),
        );
        hh::apply_block_householder_sequence_on_the_left_in_place_with_conj(
            basis,
            coeff,
            faer::Conj::No,
            block.as_mut().subrows_mut(offset, n),
            faer::Par::Seq,
            MemStack::new(&mut mem),
        );
        block
    })
}

/// A matrix by its products with columns, which is all [`leading_svd`] needs of it: a dense
/// one ([`MatRef`], by [`product`]) or the Hankel matrix by FFT
/// ([`crate::hankel_product::HankelProduct`], never filled).
pub trait Products {
    /// Rows.
    fn nrows(&self) -> usize;
    /// Columns.
    fn ncols(&self) -> usize;
    /// `A x`.
    fn times(&self, x: MatRef<'_, f64>) -> Mat<f64>;
    /// `A' x`.
    fn transpose_times(&self, x: MatRef<'_, f64>) -> Mat<f64>;
}

impl Products for MatRef<'_, f64> {
    fn nrows(&self) -> usize {
        MatRef::nrows(self)
    }
    fn ncols(&self) -> usize {
        MatRef::ncols(self)
    }
    fn times(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        product(*self, x)
    }
    fn transpose_times(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        product(self.transpose(), x)
    }
}

/// The leading `k` (or more: the sketch's) singular triplets of `a`. `None` when the SVD of
/// the sketch does not converge.
pub fn leading_svd(a: &impl Products, k: usize, opts: &LeadingOptions) -> Option<LeadingSvd> {
    let (m, n) = (a.nrows(), a.ncols());
    let l = sketch_columns(k, m.min(n), opts);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let omega = Mat::from_fn(n, l, |_, _| -> f64 { StandardNormal.sample(&mut rng) });
    let mut q = orth(&a.times(omega.as_ref()));
    for _ in 0..opts.power_iterations {
        let w = orth(&a.transpose_times(q.as_ref()));
        q = orth(&a.times(w.as_ref()));
    }
    // Q' A = (A' Q)': the SVD of the tall A' Q (n x l) gives V and U~ swapped.
    let bt = a.transpose_times(q.as_ref());
    let svd = bt.thin_svd().ok()?;
    let s: Vec<f64> = (0..svd.S().dim()).map(|j| svd.S()[j]).collect();
    let u = &q * svd.V();
    Some(LeadingSvd {
        u,
        s,
        v: svd.U().to_owned(),
    })
}

/// The largest smaller side for which [`gram_svd`] is taken over [`leading_svd`]: the Gram
/// matrix's eigendecomposition costs about `9 small^3` flops (0.8 s at 2000 on 2 cores,
/// where the randomized sketch of 800 columns took 3 s), the sketch's products grow with
/// `m n l` alone.
pub const GRAM_MAX_SIDE: usize = 3000;

/// The leading `l` singular values of `a` and the triplets of the first `k` of them (at most
/// `l`), from the eigendecomposition of its Gram matrix on the smaller side (`A A'` when
/// `m <= n`, else `A' A`), deterministic and exact to rounding of the squares: the singular
/// values are `sqrt(lambda)`, to about `1e-16 s_1^2 / s_j` (on a 2000 x 2000 matrix of
/// `s_600 / s_1 = 7e-3`, within `1e-13` of the full SVD's), and the other side's vectors
/// `A' u / s` (or `A v / s`). Those beyond where `lambda` is not above the rounding of
/// `s_1^2` (`1e-14 s_1^2`) carry no vector (their singular value is kept, 0 where
/// `lambda <= 0`): fewer than `k` columns then. Only the Gram matrix's lower triangle is
/// formed (half the product), and only the `k` eigenvectors kept are transformed back
/// (`leading_eigen`). `None` when the eigendecomposition does not converge.
pub fn gram_svd(a: MatRef<'_, f64>, l: usize, k: usize) -> Option<LeadingSvd> {
    // The Gram matrix on the smaller side: `A A' = (A')' A'` when wide, else `A' A`.
    let g = if a.nrows() <= a.ncols() {
        gram_lower(a.transpose())
    } else {
        gram_lower(a)
    };
    gram_svd_of(a, g, l, k)
}

/// [`gram_svd`] with the Gram matrix on `a`'s smaller side (`A A'` when `a` has at most as
/// many rows as columns, else `A' A`) given: its lower triangle read, and overwritten.
pub fn gram_svd_of(a: MatRef<'_, f64>, g: Mat<f64>, l: usize, k: usize) -> Option<LeadingSvd> {
    gram_svd_by(&a, g, l, k)
}

/// [`gram_svd_of`] with the matrix given by its products alone ([`Products`]: the Hankel
/// matrix's by FFT, [`crate::hankel_product`]): `g` is the Gram matrix of `a` on its
/// smaller side, and the other side's vectors are `a`'s products with the kept ones.
pub fn gram_svd_by(a: &impl Products, g: Mat<f64>, l: usize, k: usize) -> Option<LeadingSvd> {
    debug_assert_eq!(g.nrows(), a.nrows().min(a.ncols()));
    leading_eigen(g, l, k).map(|e| svd_of_gram_eigen(a, e))
}

/// Leading eigenvalues (descending) and the eigenvectors of the first of them.
type Eigenpairs = (Vec<f64>, Mat<f64>);

/// The triplets of `a` from the leading eigenvalues and eigenvectors of its Gram matrix on
/// the smaller side ([`leading_eigen`]), the other side's vectors by its products.
fn svd_of_gram_eigen(a: &impl Products, (lambda, vectors): Eigenpairs) -> LeadingSvd {
    let wide = a.nrows() <= a.ncols();
    let s: Vec<f64> = lambda.iter().map(|&x| x.max(0.0).sqrt()).collect();
    let floor = 1e-14 * lambda.first().copied().unwrap_or(0.0);
    let resolved = lambda
        .iter()
        .take(vectors.ncols())
        .take_while(|&&x| x > floor)
        .count();
    let near = vectors.subcols(0, resolved).to_owned();
    let mut far = if wide {
        a.transpose_times(near.as_ref())
    } else {
        a.times(near.as_ref())
    };
    for j in 0..resolved {
        let inv = 1.0 / s[j];
        for i in 0..far.nrows() {
            far[(i, j)] *= inv;
        }
    }
    let (u, v) = if wide { (near, far) } else { (far, near) };
    LeadingSvd { u, s, v }
}

/// The `l` largest eigenvalues (descending) of the symmetric `trid` (its lower triangle
/// read, tridiagonalized in place) and the eigenvectors of the first `k` (`n x k`), by faer's
/// own steps ([`faer::Mat::self_adjoint_eigen`]) less what a few hundred eigenvectors of a
/// matrix thousands square do not need: the tridiagonalization (`4/3 n^3` flops), the
/// tridiagonal matrix's eigenvalues by the root-free QL/QR iteration and its `k`
/// eigenvectors by inverse iteration ([`crate::inverse_iteration`], where `2 k <= n`; else,
/// or where inverse iteration is refused, all of them by divide and conquer), and the
/// back-transformation by the Householder reflections of only the `k` columns kept
/// (`2 n^2 k` flops instead of `2 n^3`: 16 GFLOP at `n = 2000` for all of them). `None` when
/// the eigendecomposition does not converge.
fn leading_eigen(mut trid: Mat<f64>, l: usize, k: usize) -> Option<Eigenpairs> {
    use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
    use faer::linalg::evd::{self, tridiag, ComputeEigenvectors, SelfAdjointEvdParams};
    let n = trid.nrows();
    let (l, k) = (l.min(n), k.min(l.min(n)));
    if n == 0 || l == 0 {
        return Some((Vec::new(), Mat::zeros(n, 0)));
    }
    // The tridiagonal matrix's divide and conquer on rayon's threads: its two halves are
    // independent and its merges' products split their outputs alone, so the same bits on
    // any number of threads (`tests::the_gram_triplets_do_not_depend_on_the_threads`); 0.19
    // to 0.14 s for the 1666 eigenvectors of a four-output truss record at the defaults.
    let dc_par = faer::Par::rayon(rayon::current_num_threads());
    // The tridiagonalization's products split into two column ranges whatever the pool (its
    // sums over them in that order: the same bits on one thread as on four), 1.5-1.8 times
    // faster on two cores (0.20 to 0.11-0.15 s at n = 1666, 0.37 to 0.21-0.25 s at 2000).
    let trid_par = faer::Par::rayon(2);
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n, n);
    let mut householder = Mat::<f64>::zeros(bs, n.saturating_sub(1));
    let params = faer::Spec::<SelfAdjointEvdParams, f64>::default();
    let req = StackReq::any_of(&[
        tridiag::tridiag_in_place_scratch::<f64>(n, trid_par, params.config.tridiag.into()),
        evd::self_adjoint_evd_scratch::<f64>(n, ComputeEigenvectors::Yes, dc_par, params),
    ]);
    let mut mem = MemBuffer::new(req);
    tridiag::tridiag_in_place(
        trid.as_mut(),
        householder.as_mut(),
        trid_par,
        MemStack::new(&mut mem),
        params.config.tridiag.into(),
    );
    let diag: Vec<f64> = (0..n).map(|i| trid[(i, i)]).collect();
    let sub: Vec<f64> = (0..n - 1).map(|i| trid[(i + 1, i)]).collect();
    let t = Tridiagonal {
        diag: &diag,
        sub: &sub,
    };
    // A few eigenvectors of many by inverse iteration; where it is refused, or many of the
    // vectors are kept, all of them by divide and conquer (on `cargo bench -p era --
    // gram_svd`, 400 vectors of 2000: 1.24-1.37 s -> 0.81-0.89 s for the whole Gram path).
    let ascending = (2 * k <= n)
        .then(|| crate::tridiagonal_eigenvalues::eigenvalues(&diag, &sub))
        .flatten();
    (|| {
        let inverse = ascending.and_then(|ascending| {
            let mut top: Vec<f64> = ascending.iter().rev().take(l).copied().collect();
            let (refined, vectors) = inverse_iteration::leading_eigenvectors(t, &top[..k])?;
            top[..k].copy_from_slice(&refined);
            // Descending still where a quotient and the next value cross in their rounding.
            for j in 1..top.len() {
                top[j] = top[j].min(top[j - 1]);
            }
            Some((top, vectors))
        });
        let (values, mut keep) = match inverse {
            Some(found) => found,
            None => {
                let diag = faer::Col::<f64>::from_fn(n, |i| diag[i]);
                let sub = faer::Col::<f64>::from_fn(n, |i| if i + 1 < n { sub[i] } else { 0.0 });
                let mut s = faer::diag::Diag::<f64>::zeros(n);
                let mut u = Mat::<f64>::zeros(n, n);
                evd::tridiagonal_self_adjoint_evd(
                    diag.as_diagonal(),
                    sub.as_diagonal(),
                    s.as_mut(),
                    Some(u.as_mut()),
                    dc_par,
                    MemStack::new(&mut mem),
                    params,
                )
                .ok()?;
                // Ascending: the largest are the last columns, taken largest first.
                let values = (0..l).map(|j| s[n - 1 - j]).collect();
                (values, Mat::from_fn(n, k, |i, j| u[(i, n - 1 - j)]))
            }
        };
        if n > 1 && k > 0 {
            // The reflections applied to the kept columns in fixed blocks (the same bits
            // whatever the number of threads): 3.2 GFLOP at the defaults' two outputs,
            // 0.04-0.05 s where it ran on one core.
            let reflectors = trid.as_ref().submatrix(1, 0, n - 1, n - 1);
            keep = reflected_in_blocks(reflectors, householder.as_ref(), 1, n, k, |j0, w| {
                keep.as_ref().subcols(j0, w).to_owned()
            });
        }
        Some((values, keep))
    })()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Gram path against the full SVD, on both shapes, with every triplet's vectors and
    /// with fewer vectors than values: values to rounding, and the triplets reproduce the
    /// matrix's action (`A v_j = s_j u_j`, orthonormal columns).
    #[test]
    fn the_gram_triplets_match_the_full_svd() {
        // Inverse iteration on both shapes (`2 k <= n`), divide and conquer on the last.
        for ((m, n), k) in [(700usize, 650usize), (640, 720), (250, 240)]
            .into_iter()
            .zip([200, 120, 150])
        {
            let s: Vec<f64> = (0..m.min(n).min(640))
                .map(|j| 0.98f64.powi(j as i32))
                .collect();
            let a = known(m, n, &s, 5);
            let got = gram_svd(a.as_ref(), 200, k).unwrap();
            assert_eq!(got.s.len(), 200);
            assert_eq!((got.u.ncols(), got.v.ncols()), (k, k));
            for (j, (g, w)) in got.s.iter().zip(&s).enumerate() {
                let rel = (g - w).abs() / w;
                assert!(rel < 1e-11, "{m}x{n} s_{j}: {g} for {w}");
            }
            let av = &a * &got.v;
            let mut worst: f64 = 0.0;
            for (j, sj) in got.s.iter().take(k).enumerate() {
                for i in 0..m {
                    worst = worst.max((av[(i, j)] - sj * got.u[(i, j)]).abs());
                }
            }
            assert!(worst < 1e-10, "{m}x{n}: A v - s u = {worst:e}");
            let utu = got.u.transpose() * &got.u;
            let vtv = got.v.transpose() * &got.v;
            for i in 0..k {
                for j in 0..k {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((utu[(i, j)] - want).abs() < 1e-9, "{m}x{n} U'U ({i}, {j})");
                    assert!((vtv[(i, j)] - want).abs() < 1e-9, "{m}x{n} V'V ({i}, {j})");
                }
            }
        }
    }

    /// A matrix of known singular values: `U diag(s) V'` with random orthonormal factors.
    fn known(m: usize, n: usize, s: &[f64], seed: u64) -> Mat<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut g = |r, c| Mat::from_fn(r, c, |_, _| -> f64 { StandardNormal.sample(&mut rng) });
        let u = orth(&g(m, s.len()));
        let v = orth(&g(n, s.len()));
        let us = Mat::from_fn(m, s.len(), |i, j| u[(i, j)] * s[j]);
        us * v.transpose()
    }

    #[test]
    fn the_leading_triplets_match_the_full_svd() {
        // A slowly decaying spectrum like a noisy Hankel matrix's: s_j = 0.99^j.
        let (m, n, k) = (700, 650, 60);
        let s: Vec<f64> = (0..650).map(|j| 0.99f64.powi(j)).collect();
        let a = known(m, n, &s, 3);
        let got = leading_svd(&a.as_ref(), k, &LeadingOptions::default()).unwrap();
        assert!(got.s.len() >= k);
        for j in 0..k {
            let rel = (got.s[j] - s[j]).abs() / s[j];
            // The j-th value to about (s_(2k+1) / s_j)^7; the leading ones to rounding.
            let bound = (s[2 * k] / s[j]).powi(7) + 1e-12;
            assert!(
                rel <= bound,
                "s_{j}: {} for {}, {rel:e} > {bound:e}",
                got.s[j],
                s[j]
            );
        }
        // On a faster decay (s_j = 0.95^j, s_(2k+1) / s_20 = 6e-3) the leading triplets are
        // the matrix's to rounding: A v_j = s_j u_j.
        let s: Vec<f64> = (0..650).map(|j| 0.95f64.powi(j)).collect();
        let a = known(m, n, &s, 4);
        let got = leading_svd(&a.as_ref(), k, &LeadingOptions::default()).unwrap();
        let av = &a * got.v.as_ref().subcols(0, 20);
        for j in 0..20 {
            for i in 0..m {
                let want = got.u[(i, j)] * got.s[j];
                assert!((av[(i, j)] - want).abs() < 1e-12, "({i}, {j})");
            }
        }
        // Orthonormal factors.
        let utu = got.u.transpose() * &got.u;
        for i in 0..utu.nrows() {
            for j in 0..utu.ncols() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((utu[(i, j)] - want).abs() < 1e-10);
            }
        }
    }

    #[test]
    fn a_low_rank_matrix_has_its_rank_and_a_cliff_after_it() {
        let s: Vec<f64> = (0..30).map(|j| 10f64.powf(-(j as f64) / 10.0)).collect();
        let a = known(800, 900, &s, 5);
        let got = leading_svd(&a.as_ref(), 40, &LeadingOptions::default()).unwrap();
        for j in 0..30 {
            assert!((got.s[j] - s[j]).abs() < 1e-12 * s[0], "s_{j}");
        }
        assert!(got.s[30] < 1e-13 * s[0], "{}", got.s[30]);
    }

    #[test]
    fn the_same_matrix_gives_the_same_bits() {
        let s: Vec<f64> = (0..100).map(|j| 0.97f64.powi(j)).collect();
        let a = known(300, 300, &s, 7);
        let o = LeadingOptions::default();
        let x = leading_svd(&a.as_ref(), 20, &o).unwrap();
        let y = leading_svd(&a.as_ref(), 20, &o).unwrap();
        assert_eq!(x.s, y.s);
        assert!(pays(2000, 2000, 400, &o));
        assert!(!pays(2000, 2000, 900, &o));
        assert!(!pays(400, 400, 20, &o));
    }

    /// The Hankel matrix's Gram matrix by its recursion is the product's, on both sides, with
    /// decaying Markov parameters (the recursion subtracts the large early ones from sums
    /// of later ones): within 1e-14 of the largest entry (a wrong index in the recursion is
    /// off by the size of the entries).
    #[test]
    fn the_hankel_gram_matrix_by_its_recursion_is_the_product() {
        let markov = crate::decaying_markov(3, 2, 90, 0.97, 0.0);
        for (alpha, beta) in [(40, 30), (25, 60)] {
            let h = crate::hankel(&markov, alpha, beta, 0);
            let wide = h.nrows() <= h.ncols();
            let want = if wide {
                gram_lower(h.transpose())
            } else {
                gram_lower(h.as_ref())
            };
            let got = hankel_gram_lower(&markov, alpha, beta, wide);
            let n = want.nrows();
            assert_eq!(got.nrows(), n);
            let top = want.norm_max();
            for j in 0..n {
                for i in j..n {
                    let d = (got[(i, j)] - want[(i, j)]).abs();
                    assert!(d < 1e-14 * top, "{alpha}x{beta} ({i}, {j}): off by {d:e}");
                }
            }
        }
    }

    /// The Gram path's products split by columns in fixed blocks: the same bits on one
    /// thread and on four.
    #[test]
    fn the_gram_triplets_do_not_depend_on_the_threads() {
        // As every front end runs faer's own kernels (`lti::threads::deterministic`).
        faer::set_global_parallelism(faer::Par::Seq);
        let s: Vec<f64> = (0..300).map(|j| 0.98f64.powi(j)).collect();
        let a = known(900, 650, &s, 11);
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| gram_svd(a.as_ref(), 300, 150).unwrap())
        };
        let (one, four) = (on(1), on(4));
        assert_eq!(one.s, four.s);
        assert!(one.u == four.u && one.v == four.v);
        assert!(resolved(&one.s));
        assert!(!resolved(&[1.0, 1e-7]));
    }

    /// 700 Markov parameters `3 x 2` of seeded Gaussian noise decaying by `decay` per step:
    /// a Hankel matrix of full rank.
    fn noisy_markov(decay: f64, seed: u64) -> Vec<Mat<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..700)
            .map(|t| {
                let scale = decay.powi(t);
                Mat::from_fn(3, 2, |_, _| -> f64 {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    scale * z
                })
            })
            .collect()
    }

    /// The sketch of a Hankel matrix by its products by FFT ([`Products`] of
    /// [`crate::hankel_product::HankelProduct`]) is the dense matrix's sketch: the same
    /// values to `1e-12` relative and the leading triplets the matrix's (`H v_j = s_j u_j`
    /// with the filled matrix), tall and wide; and the same bits on one thread and on three.
    #[test]
    fn the_hankel_sketch_by_its_products_is_the_dense_ones() {
        faer::set_global_parallelism(faer::Par::Seq);
        // Fast-decaying noise: a Hankel matrix of full rank whose leading triplets the
        // sketch resolves to rounding.
        let markov = noisy_markov(0.9, 9);
        let opts = LeadingOptions::default();
        for (alpha, beta) in [(300, 200), (150, 340)] {
            let h = crate::hankel(&markov, alpha, beta, 0);
            let op = crate::hankel_product::HankelProduct::new(&markov, alpha, beta);
            let on = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| leading_svd(&op, 30, &opts).unwrap())
            };
            let (got, three) = (on(1), on(3));
            assert!(got.s == three.s && got.u == three.u && got.v == three.v);
            let want = leading_svd(&h.as_ref(), 30, &opts).unwrap();
            assert_eq!(got.s.len(), want.s.len());
            for (j, (x, y)) in got.s.iter().zip(&want.s).enumerate().take(30) {
                assert!(
                    (x - y).abs() <= 1e-12 * y,
                    "{alpha}x{beta} s_{j}: {x} for {y}"
                );
            }
            let hv = &h * got.v.as_ref().subcols(0, 10);
            for j in 0..10 {
                for i in 0..h.nrows() {
                    let d = (hv[(i, j)] - got.u[(i, j)] * got.s[j]).abs();
                    assert!(d < 1e-11 * got.s[0], "{alpha}x{beta} ({i}, {j}): {d:e}");
                }
            }
        }
    }

    /// The Hankel Gram matrix's chains of columns and the products by FFT on rayon's threads
    /// ([`gram_svd_by`] with [`crate::hankel_product`]): the same bits on one thread and on
    /// three, and the triplets of [`gram_svd_of`] with the matrix given and its products
    /// dense (the other side's vectors to `1e-12`, the same values and near side).
    #[test]
    fn the_hankel_gram_path_does_not_depend_on_the_threads() {
        faer::set_global_parallelism(faer::Par::Seq);
        // Decaying noise: a Hankel matrix of full rank, its triplets well resolved.
        let markov = noisy_markov(0.995, 7);
        for (alpha, beta) in [(210, 340), (300, 200)] {
            let wide = alpha * 3 <= beta * 2;
            let on = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| {
                        let g = hankel_gram_lower(&markov, alpha, beta, wide);
                        let op = crate::hankel_product::HankelProduct::new(&markov, alpha, beta);
                        let l = gram_svd_by(&op, g.clone(), 300, 150);
                        (g, l.unwrap())
                    })
            };
            let ((g1, l1), (g3, l3)) = (on(1), on(3));
            assert!(g1 == g3);
            assert!(l1.s == l3.s && l1.u == l3.u && l1.v == l3.v);
            let h = crate::hankel(&markov, alpha, beta, 0);
            let given = gram_svd_of(h.as_ref(), g1, 300, 150).unwrap();
            assert_eq!(given.s, l1.s);
            let (near, far, near_given, far_given) = if wide {
                (&l1.u, &l1.v, &given.u, &given.v)
            } else {
                (&l1.v, &l1.u, &given.v, &given.u)
            };
            assert!(near == near_given);
            assert_eq!(l1.u.ncols(), 150);
            let d = (far - far_given).norm_max();
            assert!(d < 1e-12, "{alpha}x{beta}: the far side off by {d:e}");
        }
    }
}
