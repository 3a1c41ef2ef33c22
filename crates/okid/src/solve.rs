//! The least-squares fit of the observer model: the Cholesky factor of the Gram matrix (from
//! its displacement structure, [`crate::schur`]), or a spectral or orthogonal solve when that
//! is near-singular.

use crate::gram::{channel, full_gram_of, Correlations};
use crate::{Fit, IoRecord, OkidError, OkidParams, Solver};
use faer::{Mat, Par};
use rayon::prelude::*;

/// The Cholesky factor `L` of the unit-diagonal Gram matrix (`A = L L'`), from
/// [`crate::schur::factor`], and its solves. They run on one thread: faer's parallel
/// triangular solve with one right-hand side splits the transposed factor's dot products (the
/// condition estimate's last digits moved with the number of threads).
struct Cholesky {
    /// The factor, column-major `n x n`: its lower triangle (the strict upper one is not
    /// read).
    l: Vec<f64>,
    n: usize,
}

impl Cholesky {
    /// faer's factor of `a` (its lower triangle read) on `par`, `None` where a pivot is not
    /// positive: the reference the tests hold the Schur factor and the condition estimate to.
    #[cfg(test)]
    fn with(a: &Mat<f64>, par: Par) -> Option<Self> {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::linalg::cholesky::llt::factor;
        let n = a.nrows();
        let mut buf = a.clone();
        let mut mem = MemBuffer::new(factor::cholesky_in_place_scratch::<f64>(
            n,
            par,
            Default::default(),
        ));
        factor::cholesky_in_place(
            buf.as_mut(),
            Default::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .ok()?;
        let l = (0..n)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .map(|(i, j)| if i >= j { buf[(i, j)] } else { 0.0 })
            .collect();
        Some(Self { l, n })
    }

    /// The factor `L`.
    fn factor(&self) -> faer::MatRef<'_, f64> {
        faer::MatRef::from_column_major_slice(&self.l, self.n, self.n)
    }

    /// `A^-1 rhs` (on one thread).
    fn solve(&self, rhs: &Mat<f64>) -> Mat<f64> {
        use faer::linalg::triangular_solve as tri;
        let mut x = rhs.clone();
        tri::solve_lower_triangular_in_place(self.factor(), x.as_mut(), Par::Seq);
        tri::solve_upper_triangular_in_place(self.factor().transpose(), x.as_mut(), Par::Seq);
        x
    }

    /// [`Cholesky::solve`] of `rhs`'s columns in fixed pairs (the last three where their
    /// number is odd: faer solves a lone column by another path, a column's rounding the
    /// same in a block of two or more), the blocks on rayon's threads: each column's
    /// arithmetic that of its block whatever the number of threads (the defaults' two
    /// outputs and two inputs: four columns over a 64 MB factor, 0.04 s on one core).
    fn solve_columns(&self, rhs: &Mat<f64>) -> Mat<f64> {
        use rayon::prelude::*;
        const PAIR: usize = 2;
        let k = rhs.ncols();
        let blocks = (k / PAIR).max(1);
        let solved: Vec<Mat<f64>> = (0..blocks)
            .into_par_iter()
            .map(|b| {
                let j0 = b * PAIR;
                let width = if b + 1 == blocks { k - j0 } else { PAIR };
                self.solve(&rhs.subcols(j0, width).to_owned())
            })
            .collect();
        let mut x = Mat::<f64>::zeros(rhs.nrows(), k);
        for (b, block) in solved.iter().enumerate() {
            x.as_mut()
                .subcols_mut(b * PAIR, block.ncols())
                .copy_from(block);
        }
        x
    }

    /// `L^-1 rhs` (on one thread).
    fn solve_l(&self, rhs: &Mat<f64>) -> Mat<f64> {
        use faer::linalg::triangular_solve as tri;
        let mut x = rhs.clone();
        tri::solve_lower_triangular_in_place(self.factor(), x.as_mut(), Par::Seq);
        x
    }

    /// `L' x` (on one thread), reading the factor's lower triangle alone.
    fn apply_lt(&self, x: &Mat<f64>) -> Mat<f64> {
        use faer::linalg::matmul::triangular::{matmul, BlockStructure};
        use faer::Accum;
        let mut y = Mat::<f64>::zeros(self.n, x.ncols());
        matmul(
            y.as_mut(),
            BlockStructure::Rectangular,
            Accum::Replace,
            self.factor().transpose(),
            BlockStructure::TriangularUpper,
            x.as_ref(),
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
        y
    }

    /// `A x = L (L' x)` (on one thread), reading the factor's lower triangle alone.
    fn apply(&self, x: &Mat<f64>) -> Mat<f64> {
        use faer::linalg::matmul::triangular::{matmul, BlockStructure};
        use faer::Accum;
        let l = self.factor();
        let y = self.apply_lt(x);
        let mut z = Mat::<f64>::zeros(self.n, x.ncols());
        matmul(
            z.as_mut(),
            BlockStructure::Rectangular,
            Accum::Replace,
            l,
            BlockStructure::TriangularLower,
            y.as_ref(),
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
        z
    }
}

/// The unit-diagonal Gram matrix of the regressors (`m x m`: regressor `s` is row and
/// column `at[s]` of `g`, and each entry is over its two scales) in the leading block of
/// `g`'s own buffer, column by column. The regressors are `g`'s rows and columns in order
/// less some (`at[s] >= s`), so each entry comes from one at the same or a later position,
/// which no earlier step has overwritten. The same values, bit for bit, as built apart; no
/// second matrix of that size (200 MB at the defaults' 5000 unknowns).
fn unit_diagonal_in_place(mut g: Mat<f64>, at: &[usize], scale: &[f64]) -> Mat<f64> {
    debug_assert!(at.iter().enumerate().all(|(s, &a)| a >= s) && at.is_sorted());
    for (t, (&ct, &st)) in at.iter().zip(scale).enumerate() {
        for (s, (&cs, &ss)) in at.iter().zip(scale).enumerate() {
            g[(s, t)] = g[(cs, ct)] / (ss * st);
        }
    }
    g
}

/// Position of regressor `t` in the full Gram matrix: `u(k)` (lag 0, inputs) first, then
/// `u(k-j), y(k-j)` for `j = 1..l`.
pub(crate) fn regressors(r: usize, q: usize, l: usize) -> Vec<(usize, usize)> {
    let w = r + q;
    let mut idx: Vec<(usize, usize)> = (0..r).map(|a| (0, a)).collect();
    for i in 1..=l {
        for a in 0..w {
            idx.push((i, a));
        }
    }
    idx
}

pub(crate) fn fit(
    records: &[IoRecord<'_>],
    r: usize,
    q: usize,
    l: usize,
    params: &OkidParams,
) -> Result<Fit, OkidError> {
    let w = r + q;
    let idx = regressors(r, q, l);
    let m = idx.len();
    let mut timings = lti::timing::Timings::new();
    let corr = timings.time("okid gram", || Correlations::new(records, r, q, l));
    let solve_start = std::time::Instant::now();
    let pos = |(i, a): (usize, usize)| i * w + a;
    let at: Vec<usize> = idx.iter().map(|&t| pos(t)).collect();
    // Unit-diagonal scaling (a zero column, e.g. an output that is identically zero, is
    // left unscaled: the orthogonal solve then drops it).
    let diagonal = corr.diagonal();
    let scale: Vec<f64> = at
        .iter()
        .map(|&p| {
            let d = diagonal[p].sqrt();
            if d > 0.0 {
                d
            } else {
                1.0
            }
        })
        .collect();
    let equations: usize = records.iter().map(|rec| rec.outputs[0].len() - l).sum();

    let mut gram_condition = f64::INFINITY;
    let mut solution: Option<Mat<f64>> = None; // scaled X (m x q)
    let mut d_variance = vec![f64::NAN; r];
    let mut spectral_solution: Option<(Mat<f64>, usize)> = None;
    // The right-hand sides (the Gram matrix's `y(k)` columns, rows `r..r + q`) and the
    // outputs' energies.
    let bs = Mat::from_fn(m, q, |s, c| corr.entry(at[s], r + c) / scale[s]);
    let yy: Vec<f64> = (0..q).map(|c| corr.entry(r + c, r + c)).collect();
    if let Solver::Auto | Solver::Cholesky = params.solver {
        match crate::schur::factor(&corr, &at, &scale, r) {
            Some(factor) => {
                let llt = Cholesky { l: factor, n: m };
                gram_condition = condition_estimate(&llt);
                if params.solver == Solver::Cholesky || gram_condition <= params.cond_limit {
                    // The right-hand sides and the first `r` unit vectors (the direct term's
                    // variances) in one solve: two passes over the factor, not four.
                    let rhs = Mat::from_fn(m, q + r, |s, c| {
                        if c < q {
                            bs[(s, c)]
                        } else if s == c - q {
                            1.0
                        } else {
                            0.0
                        }
                    });
                    let x = llt.solve_columns(&rhs);
                    solution = Some(x.subcols(0, q).to_owned());
                    for (j, v) in d_variance.iter_mut().enumerate() {
                        *v = x[(j, q + j)] / (scale[j] * scale[j]);
                    }
                }
            }
            None => {
                if params.solver == Solver::Cholesky {
                    return Err(OkidError::NotPositiveDefinite { unknowns: m });
                }
            }
        }
    }
    if let (None, Solver::Auto | Solver::Spectral) = (&solution, params.solver) {
        // The Gram matrix itself, for an ill-conditioned or singular one.
        let g = full_gram_of(&corr);
        let gs = unit_diagonal_in_place(g, &at, &scale);
        let sp = spectral(gs.as_ref().submatrix(0, 0, m, m), &bs, &yy, r)?;
        let clean = sp
            .residual
            .iter()
            .any(|&e| e < crate::SPECTRAL_MIN_RESIDUAL);
        if params.solver == Solver::Spectral || !clean {
            if gram_condition.is_infinite() {
                gram_condition = sp.condition;
            }
            for (j, v) in d_variance.iter_mut().enumerate() {
                *v = sp.diag[j] / (scale[j] * scale[j]);
            }
            spectral_solution = Some((sp.x, sp.rank));
        }
    }
    let (xs, solver, rank) = match (solution, spectral_solution) {
        (Some(x), _) => (x, Solver::Cholesky, m),
        (None, Some((x, rank))) => (x, Solver::Spectral, rank),
        (None, None) => {
            let (x, rank, diag) = orthogonal(records, r, q, l, &idx, &scale, params.rel_tol)?;
            for (j, v) in d_variance.iter_mut().enumerate() {
                *v = diag[j] / (scale[j] * scale[j]);
            }
            (x, Solver::Orthogonal, rank)
        }
    };
    timings.add("okid solve", solve_start.elapsed().as_secs_f64(), 1);
    let theta = Mat::from_fn(q, m, |c, s| xs[(s, c)] / scale[s]);
    let d = Mat::from_fn(q, r, |c, j| theta[(c, j)]);
    let mut ybar1 = Vec::with_capacity(l);
    let mut ybar2 = Vec::with_capacity(l);
    for j in 1..=l {
        let off = r + (j - 1) * w;
        ybar1.push(Mat::from_fn(q, r, |c, a| theta[(c, off + a)]));
        ybar2.push(Mat::from_fn(q, q, |c, b| theta[(c, off + r + b)]));
    }
    Ok(Fit {
        d,
        ybar1,
        ybar2,
        solver,
        gram_condition,
        rank,
        equations,
        theta,
        d_variance,
        timings,
    })
}

/// Lanczos steps of [`condition_estimate`] on each side.
const CONDITION_STEPS: usize = 12;

/// Estimate of the 2-norm condition number of the symmetric positive definite `g = L L'`
/// from its Cholesky factor alone (`g` itself is never formed): `lambda_max` by
/// [`CONDITION_STEPS`] Lanczos steps on `L L'` (two triangular products, reading half the
/// matrix each, as one product with `g` read it whole), `1 / lambda_min` by as many on
/// `g^-1` (two triangular solves), each from a fixed start. Ritz values lie inside
/// the spectrum, so the result is a lower bound; Lanczos reaches an extreme eigenvalue far
/// sooner than the power iteration (the 30 steps this took before, on the same start), and
/// it is at least as tight (the 50,000-sample truss record at the defaults: 1.2e6 where 30
/// power steps gave 1.15e6; the Meloland overpass's observer orders 11-47 the same to four
/// digits). A rank-deficient `g` that Cholesky got through by rounding shows up as `1e14` or
/// more. Cost: `O(m^2)` per step, bound by memory: each step reads the factor twice.
///
/// So the steps read a single-precision copy of it ([`Packed`]: half the bytes; the
/// arithmetic in double), and the estimate is the Rayleigh quotient of the Ritz vector they
/// end at with the factor itself, `|L' v|^2` and `|L^-1 v|^2` over `|v|^2` (one pass over
/// it each): a lower bound on the exact operators' extreme eigenvalues again, and as tight as
/// the Ritz value (its error is second order in the vector's; the truss record at the
/// defaults: 852303.6 before, 852304.2 now, the Meloland overpass the same to 1e-10). OKID at
/// observer order 1000 with two inputs and two outputs (4002 unknowns, a 64 MB factor;
/// `cargo bench -p okid -- "Cholesky\)/1000"`): 154 -> 109 ms. Where the copy's steps give
/// no finite vector (a pivot below single precision's range) the factor takes them.
fn condition_estimate(llt: &Cholesky) -> f64 {
    let m = llt.n;
    if m == 0 {
        return 1.0;
    }
    let start = Mat::from_fn(m, 1, |i, _| 1.0 + 0.5 * ((i as f64) * 0.618_034).fract());
    let packed = Packed::of(llt);
    // The two runs are independent and each bound by memory: one per core.
    let (lmax, inv_lmin) = rayon::join(
        || {
            rayleigh_bound(
                &start,
                |x| packed.apply(x),
                |x| llt.apply(x),
                |v| llt.apply_lt(v).squared_norm_l2(),
            )
        },
        || {
            rayleigh_bound(
                &start,
                |x| packed.solve(x),
                |x| llt.solve(x),
                |v| llt.solve_l(v).squared_norm_l2(),
            )
        },
    );
    if !inv_lmin.is_finite() {
        return f64::INFINITY;
    }
    lmax * inv_lmin
}

/// A lower bound on the largest eigenvalue of a symmetric positive definite operator: the
/// Rayleigh quotient `quadratic(v)` (`v' A v` for unit `v`, from the factor) of the Ritz
/// vector of [`CONDITION_STEPS`] Lanczos steps on `copy` (the operator from [`Packed`]), or
/// on `exact` (from the factor) where those give no finite one.
fn rayleigh_bound(
    start: &Mat<f64>,
    copy: impl Fn(&Mat<f64>) -> Mat<f64>,
    exact: impl Fn(&Mat<f64>) -> Mat<f64>,
    quadratic: impl Fn(&Mat<f64>) -> f64,
) -> f64 {
    largest_ritz(start, CONDITION_STEPS, copy)
        .map(|v| quadratic(&v))
        .filter(|q| q.is_finite())
        .unwrap_or_else(|| {
            largest_ritz(start, CONDITION_STEPS, exact).map_or(f64::INFINITY, |v| quadratic(&v))
        })
}

/// The Ritz vector of the largest Ritz value of the symmetric positive (semi)definite
/// operator `apply` after `steps` Lanczos steps from `start` (full reorthogonalization: a
/// few vectors), unit length: its Rayleigh quotient is a lower bound on the largest
/// eigenvalue. `None` where the operator returns non-finite values.
fn largest_ritz(
    start: &Mat<f64>,
    steps: usize,
    apply: impl Fn(&Mat<f64>) -> Mat<f64>,
) -> Option<Mat<f64>> {
    let m = start.nrows();
    let norm = start.norm_l2();
    let mut basis: Vec<Mat<f64>> = vec![start * faer::Scale(1.0 / norm)];
    let (mut alpha, mut beta): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    for k in 0..steps.min(m) {
        let mut w = apply(&basis[k]);
        if !w.norm_l2().is_finite() {
            return None;
        }
        let a = (basis[k].transpose() * &w)[(0, 0)];
        alpha.push(a);
        // Full reorthogonalization against every basis vector (twice is enough).
        for _ in 0..2 {
            for v in &basis {
                let c = (v.transpose() * &w)[(0, 0)];
                w -= v * faer::Scale(c);
            }
        }
        let b = w.norm_l2();
        // Done, or an invariant subspace (or a non-finite step): no further direction.
        let exhausted = b.is_nan() || b <= 1e-14 * a.abs().max(f64::MIN_POSITIVE);
        if k + 1 == steps.min(m) || exhausted {
            break;
        }
        beta.push(b);
        basis.push(w * faer::Scale(1.0 / b));
    }
    let k = alpha.len();
    let t = Mat::from_fn(k, k, |i, j| {
        if i == j {
            alpha[i]
        } else if i == j + 1 {
            beta[j]
        } else if j == i + 1 {
            beta[i]
        } else {
            0.0
        }
    });
    // Ascending: the largest is the last.
    let evd = t.self_adjoint_eigen(faer::Side::Lower).ok()?;
    let y = evd.U().col(k - 1);
    let mut v = Mat::<f64>::zeros(m, 1);
    for (j, b) in basis.iter().take(k).enumerate() {
        v += b * faer::Scale(y[j]);
    }
    let norm = v.norm_l2();
    (norm.is_finite() && norm > 0.0).then(|| v * faer::Scale(1.0 / norm))
}

/// The factor's lower triangle in single precision, column by column (column `j`'s rows
/// `j..n` from `start[j]`): what the condition estimate's Lanczos steps read (half the bytes
/// of the factor; each product and solve accumulates in double precision).
struct Packed {
    data: Vec<f32>,
    start: Vec<usize>,
}

impl Packed {
    /// The copy, its columns in two pieces of about half the entries each on rayon's
    /// threads (each entry rounded alike wherever it is copied).
    fn of(llt: &Cholesky) -> Self {
        let n = llt.n;
        let mut start = Vec::with_capacity(n + 1);
        let mut at = 0;
        for j in 0..n {
            start.push(at);
            at += n - j;
        }
        start.push(at);
        let mut data = vec![0.0f32; start[n]];
        let half = start.partition_point(|&at| at < start[n] / 2).min(n);
        let copy = |cols: std::ops::Range<usize>, out: &mut [f32]| {
            let base = start[cols.start];
            for j in cols {
                let piece = &mut out[start[j] - base..start[j + 1] - base];
                for (o, &v) in piece.iter_mut().zip(&llt.l[j * n + j..(j + 1) * n]) {
                    *o = v as f32;
                }
            }
        };
        let (first, second) = data.split_at_mut(start[half]);
        rayon::join(|| copy(0..half, first), || copy(half..n, second));
        Self { data, start }
    }

    fn n(&self) -> usize {
        self.start.len() - 1
    }

    fn col(&self, j: usize) -> &[f32] {
        &self.data[self.start[j]..self.start[j + 1]]
    }

    /// `L L' x` (a column).
    fn apply(&self, x: &Mat<f64>) -> Mat<f64> {
        let mut v = x.col_as_slice(0).to_vec();
        self.dispatch(&mut v, false);
        Mat::from_fn(v.len(), 1, |i, _| v[i])
    }

    /// `(L L')^-1 x` (a column).
    fn solve(&self, x: &Mat<f64>) -> Mat<f64> {
        let mut v = x.col_as_slice(0).to_vec();
        self.dispatch(&mut v, true);
        Mat::from_fn(v.len(), 1, |i, _| v[i])
    }

    /// [`Packed::body`] in AVX registers where the processor has them: the same operations
    /// in the same order (no fused multiply-adds), so the same bits.
    fn dispatch(&self, x: &mut [f64], solve: bool) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the processor has AVX (checked just above).
                unsafe { self.body_avx(x, solve) };
                return;
            }
        }
        self.body(x, solve);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn body_avx(&self, x: &mut [f64], solve: bool) {
        self.body(x, solve);
    }

    /// `x <- L L' x`, or `x <- (L L')^-1 x` when `solve`: one pass down the columns and one
    /// back (axpys and dot products of contiguous column pieces).
    #[inline(always)]
    fn body(&self, x: &mut [f64], solve: bool) {
        let n = self.n();
        if solve {
            // L y = x, column by column.
            for j in 0..n {
                let col = self.col(j);
                let xj = x[j] / col[0] as f64;
                x[j] = xj;
                axpy(&col[1..], -xj, &mut x[j + 1..]);
            }
            // L' z = y, from the last row up.
            for j in (0..n).rev() {
                let col = self.col(j);
                let s = dot(&col[1..], &x[j + 1..]);
                x[j] = (x[j] - s) / col[0] as f64;
            }
        } else {
            // y = L' x (row j of L' is column j of L), in place from the top: y_j reads x_j..
            for j in 0..n {
                x[j] = dot(self.col(j), &x[j..]);
            }
            // z = L y, in place from the bottom: z_i reads y_..i.
            for j in (0..n).rev() {
                let col = self.col(j);
                let yj = x[j];
                x[j] = col[0] as f64 * yj;
                axpy(&col[1..], yj, &mut x[j + 1..]);
            }
        }
    }
}

/// `y += a l`.
#[inline(always)]
fn axpy(l: &[f32], a: f64, y: &mut [f64]) {
    for (yi, &li) in y.iter_mut().zip(l) {
        *yi += li as f64 * a;
    }
}

/// `l' x` over `l`'s length, in eight running sums added in a fixed order.
#[inline(always)]
fn dot(l: &[f32], x: &[f64]) -> f64 {
    const W: usize = 8;
    let x = &x[..l.len()];
    let mut acc = [0.0f64; W];
    let (lc, xc) = (l.chunks_exact(W), x.chunks_exact(W));
    let (lr, xr) = (lc.remainder(), xc.remainder());
    for (a, b) in lc.zip(xc) {
        for k in 0..W {
            acc[k] += a[k] as f64 * b[k];
        }
    }
    let mut tail = 0.0;
    for (a, b) in lr.iter().zip(xr) {
        tail += *a as f64 * b;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// What [`spectral`] gives.
struct Spectral {
    /// The scaled solution (`m x q`).
    x: Mat<f64>,
    /// Directions kept.
    rank: usize,
    /// The first `r` diagonal entries of the pseudo-inverse of the scaled Gram matrix.
    diag: Vec<f64>,
    /// Per output, the relative RMS of the prediction residual, from the Gram matrix:
    /// `sqrt(1 - b' G^+ b / y'y)`.
    residual: Vec<f64>,
    /// Largest over smallest eigenvalue (infinite when the smallest is not positive).
    condition: f64,
}

/// Minimum-norm least squares from the eigendecomposition `G = V diag(lambda) V'` of the
/// scaled Gram matrix `gs` (`m x m`) with right-hand sides `bs` (`m x q`): `x = sum_k v_k
/// (v_k' b) / lambda_k` over the eigenvalues above `m eps lambda_max`, the rounding level of a
/// Gram matrix (numpy's `matrix_rank` tolerance); `yy` holds each output's `y'y`. It squares
/// the condition of the data matrix, so a direction whose singular value is below about
/// `sqrt(m eps)` of the largest is dropped where the orthogonal solve keeps it down to
/// [`crate::OkidParams::rel_tol`]; on noisy records those directions are far below the
/// noise. Cost: one symmetric eigendecomposition, `O(m^3)`, against `O(N m^2)` for the QR.
fn spectral(
    gs: faer::MatRef<'_, f64>,
    bs: &Mat<f64>,
    yy: &[f64],
    r: usize,
) -> Result<Spectral, OkidError> {
    let m = gs.nrows();
    let q = bs.ncols();
    let evd = gs
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|_| OkidError::NoConvergence("eigendecomposition of the Gram matrix"))?;
    let (v, lam) = (evd.U(), evd.S());
    let lam: Vec<f64> = (0..m).map(|k| lam[k]).collect();
    let lmax = lam.iter().copied().fold(0.0, f64::max);
    let lmin = lam.iter().copied().fold(f64::INFINITY, f64::min);
    let cut = m as f64 * f64::EPSILON * lmax;
    let kept: Vec<usize> = (0..m).filter(|&k| lam[k] > cut).collect();
    let vk = Mat::from_fn(m, kept.len(), |i, t| v[(i, kept[t])]);
    // (V_k' b) / lambda_k
    let mut c = vk.transpose() * bs;
    let mut explained = vec![0.0; q];
    for (t, &k) in kept.iter().enumerate() {
        for (col, e) in explained.iter_mut().enumerate() {
            let z = c[(t, col)];
            *e += z * z / lam[k];
            c[(t, col)] = z / lam[k];
        }
    }
    let x = &vk * &c;
    let diag = (0..r.min(m))
        .map(|j| kept.iter().map(|&k| v[(j, k)] * v[(j, k)] / lam[k]).sum())
        .collect();
    let residual = explained
        .iter()
        .zip(yy)
        .map(|(e, y)| {
            if *y > 0.0 {
                (1.0 - e / y).max(0.0).sqrt()
            } else {
                0.0
            }
        })
        .collect();
    Ok(Spectral {
        x,
        rank: kept.len(),
        diag,
        residual,
        condition: if lmin > 0.0 {
            lmax / lmin
        } else {
            f64::INFINITY
        },
    })
}

/// Minimum-norm least squares by Householder QR of the (scaled) data matrix, reduced block
/// by block, then an SVD of the triangular factor with a relative cut-off.
fn orthogonal(
    records: &[IoRecord<'_>],
    r: usize,
    q: usize,
    l: usize,
    idx: &[(usize, usize)],
    scale: &[f64],
    rel_tol: f64,
) -> Result<(Mat<f64>, usize, Vec<f64>), OkidError> {
    let m = idx.len();
    let width = m + q;
    let chunk = (2 * width).max(256);
    let mut tri = Mat::<f64>::zeros(0, width);
    let reduce = |rows: &[(usize, usize)], tri: &mut Mat<f64>| {
        // rows: (record, k) of the samples in this block.
        let top = tri.nrows();
        let mut block = Mat::<f64>::zeros(top + rows.len(), width);
        block.submatrix_mut(0, 0, top, width).copy_from(&*tri);
        for (t, &(rec, k)) in rows.iter().enumerate() {
            let rec = &records[rec];
            for (s, &(i, a)) in idx.iter().enumerate() {
                block[(top + t, s)] = channel(rec, r, a)[k - i] / scale[s];
            }
            for c in 0..q {
                block[(top + t, m + c)] = rec.outputs[c][k];
            }
        }
        let qr = block.qr();
        let rr = qr.thin_R();
        *tri = rr.to_owned();
    };
    let mut pending = Vec::with_capacity(chunk);
    for (ri, rec) in records.iter().enumerate() {
        for k in l..rec.outputs[0].len() {
            pending.push((ri, k));
            if pending.len() == chunk {
                reduce(&pending, &mut tri);
                pending.clear();
            }
        }
    }
    if !pending.is_empty() {
        reduce(&pending, &mut tri);
    }
    // tri is (min(rows, width)) x width upper trapezoidal; rows >= m is guaranteed.
    let r11 = tri.submatrix(0, 0, m, m).to_owned();
    let r12 = tri.submatrix(0, m, m, q).to_owned();
    let svd = r11
        .thin_svd()
        .map_err(|_| OkidError::NoConvergence("SVD of the QR factor"))?;
    let s = svd.S();
    let smax = if m > 0 { s[0] } else { 0.0 };
    let rank = (0..m)
        .take_while(|&k| s[k] > rel_tol * smax && s[k] > 0.0)
        .count();
    let (u, v) = (svd.U(), svd.V());
    let mut ut_b = u.subcols(0, rank).transpose() * &r12;
    for k in 0..rank {
        let inv = 1.0 / s[k];
        for c in 0..q {
            ut_b[(k, c)] *= inv;
        }
    }
    // The first r diagonal entries of (R11' R11)^+ = V S^-2 V'.
    let diag = (0..r.min(m))
        .map(|j| (0..rank).map(|k| (v[(j, k)] / s[k]).powi(2)).sum())
        .collect();
    Ok((v.subcols(0, rank) * &ut_b, rank, diag))
}

/// The observer's one-step prediction errors `e_c(k) = y_c(k) - theta_c phi(k)`, `k = l..N-1`,
/// per record and output, by FFT: for each output the sum over channels of the convolution
/// of `z_a` with the filter `theta_c` gives it (`h_(c,a)(i)`, the coefficient of `z_a(k - i)`),
/// `sum_a H_(c,a) Z_a` transformed back. A record is taken in blocks whose segments
/// (the block and the `l` samples before it) fill transforms of at most
/// [`crate::gram::FIRST_ROW_SEGMENT`] points (no wrap-around reaches the block's samples).
/// Two real signals' spectra come from each transform and two outputs' errors back from each
/// inverse: `(w (1 + q) + q) / 2` transforms of each block's length where the direct sums
/// take `2 N m q` flops (the defaults' 5000 unknowns, four outputs: 17 transforms of 65,536
/// points against 2 GFLOP); each pair of outputs on its own thread, so the same bits with any
/// number of threads.
/// Within about `1e-15 log2(P)` of `sum_s |theta_s| |z_s|` of the direct sums (the tests).
pub(crate) fn prediction_errors(
    records: &[IoRecord<'_>],
    fit: &Fit,
    r: usize,
    q: usize,
    l: usize,
) -> Vec<Vec<Vec<f64>>> {
    use rustfft::num_complex::Complex;
    let w = r + q;
    let idx = regressors(r, q, l);
    // Filter taps per output and channel: h[c][a][i].
    let mut taps = vec![vec![vec![0.0; l + 1]; w]; q];
    for (c, tc) in taps.iter_mut().enumerate() {
        for (s, &(i, a)) in idx.iter().enumerate() {
            tc[a][i] = fit.theta[(c, s)];
        }
    }
    records
        .iter()
        .map(|rec| {
            let n = rec.outputs[0].len();
            let mut errors: Vec<Vec<f64>> = (0..q)
                .map(|_| Vec::with_capacity(n.saturating_sub(l)))
                .collect();
            crate::gram::for_each_segment(n, l, crate::gram::segment_block(l), |k0, k1, t| {
                // Two real signals' spectra from each transform, two outputs' errors back
                // from each inverse.
                let segment = |a: usize| &channel(rec, r, a)[k0 - l..k1];
                let zs: Vec<Vec<Complex<f64>>> = (0..w.div_ceil(2))
                    .into_par_iter()
                    .flat_map_iter(|h| {
                        let a = 2 * h;
                        if a + 1 < w {
                            let (x, y) = t.spectra(segment(a), segment(a + 1));
                            vec![x, y]
                        } else {
                            vec![t.spectrum(segment(a))]
                        }
                    })
                    .collect();
                let fitted = |c: usize| -> Vec<Complex<f64>> {
                    let mut acc = vec![Complex::new(0.0, 0.0); t.p];
                    let zero = |x: &[f64]| x.iter().all(|&v| v == 0.0);
                    for a in (0..w).step_by(2) {
                        let b = a + 1;
                        if b < w {
                            if zero(&taps[c][a]) && zero(&taps[c][b]) {
                                continue;
                            }
                            let (ha, hb) = t.spectra(&taps[c][a], &taps[c][b]);
                            for (k, x) in acc.iter_mut().enumerate() {
                                *x += ha[k] * zs[a][k];
                                *x += hb[k] * zs[b][k];
                            }
                        } else if !zero(&taps[c][a]) {
                            let ha = t.spectrum(&taps[c][a]);
                            for (x, (hk, zk)) in acc.iter_mut().zip(ha.iter().zip(&zs[a])) {
                                *x += hk * zk;
                            }
                        }
                    }
                    acc
                };
                let scale = 1.0 / t.p as f64;
                let pairs: Vec<(Vec<f64>, Vec<f64>)> = (0..q.div_ceil(2))
                    .into_par_iter()
                    .map(|h| {
                        let (c, d) = (2 * h, 2 * h + 1);
                        let second = (d < q).then(|| fitted(d));
                        let buf = t.back_pair(&fitted(c), second.as_deref());
                        let fit = &buf[l..l + (k1 - k0)];
                        let error = |c: usize, part: fn(&Complex<f64>) -> f64| -> Vec<f64> {
                            if c >= q {
                                return Vec::new();
                            }
                            rec.outputs[c][k0..k1]
                                .iter()
                                .zip(fit)
                                .map(|(yk, fk)| yk - part(fk) * scale)
                                .collect()
                        };
                        (error(c, |z| z.re), error(d, |z| z.im))
                    })
                    .collect();
                for (h, (e1, e2)) in pairs.into_iter().enumerate() {
                    errors[2 * h].extend(e1);
                    if 2 * h + 1 < q {
                        errors[2 * h + 1].extend(e2);
                    }
                }
            });
            errors
        })
        .collect()
}

/// The prediction errors by direct sums, the reference of the tests.
#[cfg(test)]
fn prediction_errors_direct(
    records: &[IoRecord<'_>],
    fit: &Fit,
    r: usize,
    q: usize,
    l: usize,
) -> Vec<Vec<Vec<f64>>> {
    let idx = regressors(r, q, l);
    records
        .iter()
        .map(|rec| {
            let n = rec.outputs[0].len();
            (0..q)
                .map(|c| {
                    (l..n)
                        .map(|k| {
                            let fitted: f64 = idx
                                .iter()
                                .enumerate()
                                .map(|(s, &(i, a))| fit.theta[(c, s)] * channel(rec, r, a)[k - i])
                                .sum();
                            rec.outputs[c][k] - fitted
                        })
                        .collect()
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Cholesky solve whatever the condition.
    fn cholesky() -> OkidParams {
        OkidParams {
            solver: Solver::Cholesky,
            ..Default::default()
        }
    }

    /// A lightly damped two-input, two-output response with a little output noise.
    fn response(n: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut state = seed;
        let mut noise = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut ch: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(n)).collect();
        let (mut s1, mut s2, mut v1, mut v2) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let (u1, u2) = (noise(), noise());
            let (a1, a2) = (-0.04 * s1 - 0.002 * v1 + u1, -0.3 * s2 - 0.01 * v2 + u2);
            v1 += a1;
            s1 += v1;
            v2 += a2;
            s2 += v2;
            ch[0].push(u1);
            ch[1].push(u2);
            ch[2].push(a1 + 0.2 * a2 + 1e-3 * noise());
            ch[3].push(a2 - 0.1 * a1 + 1e-3 * noise());
        }
        ch
    }

    /// The fit (the Schur factor with its rows split between threads, its solves, the
    /// condition estimate) on 1202 unknowns, beyond what one step takes in one piece, is the
    /// same bits in pools of 1, 2, 3 and 4 threads: the model files do not depend on the
    /// machine. And it solves the normal equations to rounding.
    #[test]
    fn the_fit_does_not_depend_on_the_threads() {
        let ch = response(4000, 0x9e37_79b9_7f4a_7c15);
        let (ins, outs) = ([&ch[0][..], &ch[1][..]], [&ch[2][..], &ch[3][..]]);
        let recs = [IoRecord {
            inputs: &ins,
            outputs: &outs,
        }];
        let (r, q, l) = (2, 2, 300);
        // Cholesky whatever the condition (about 1e9 here: a lightly damped response).
        let params = cholesky();
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| fit(&recs, r, q, l, &params).unwrap())
        };
        let one = run(1);
        assert_eq!(one.solver, Solver::Cholesky);
        assert!(r + l * (r + q) > super::super::schur::PARALLEL_ROWS);
        for threads in [2, 3, 4] {
            let f = run(threads);
            assert!(f.theta == one.theta, "{threads} threads: another solution");
            assert_eq!(f.gram_condition.to_bits(), one.gram_condition.to_bits());
            assert_eq!(f.d_variance, one.d_variance);
        }
        // The normal equations G theta' = b, with the Gram matrix summed in full.
        let g = crate::gram::full_gram(&recs, r, q, l);
        let w = r + q;
        let idx = regressors(r, q, l);
        let at: Vec<usize> = idx.iter().map(|&(i, a)| i * w + a).collect();
        for c in 0..q {
            let mut worst: f64 = 0.0;
            for &ps in &at {
                let gx: f64 = at
                    .iter()
                    .enumerate()
                    .map(|(t, &pt)| g[(ps, pt)] * one.theta[(c, t)])
                    .sum();
                let scale = (g[(ps, ps)] * g[(r + c, r + c)]).sqrt();
                worst = worst.max((gx - g[(ps, r + c)]).abs() / scale);
            }
            assert!(
                worst < 1e-9,
                "output {c}: normal equations off by {worst:e}"
            );
        }
    }

    /// The prediction errors by FFT against the direct sums, over a short record and one long
    /// enough for three blocks: within 1e-13 of the scale of the sums (an off-by-one lag, or a
    /// block that wrapped around, is off by the size of the outputs).
    #[test]
    fn the_prediction_errors_by_fft_are_the_direct_sums() {
        let short = response(3000, 0x51_7cc1_b727_220a);
        let long = response(
            2 * crate::gram::FIRST_ROW_SEGMENT + 7777,
            0x2545_f491_4f6c_dd1d,
        );
        // Two outputs (channels and outputs in pairs) and one (an odd one of each).
        for q in [2, 1] {
            let (ia, oa) = (
                [&short[0][..], &short[1][..]],
                [&short[2][..], &short[3][..]],
            );
            let (ib, ob) = ([&long[0][..], &long[1][..]], [&long[2][..], &long[3][..]]);
            let recs = [
                IoRecord {
                    inputs: &ia,
                    outputs: &oa[..q],
                },
                IoRecord {
                    inputs: &ib,
                    outputs: &ob[..q],
                },
            ];
            let (r, l) = (2, 12);
            let f = fit(&recs, r, q, l, &cholesky()).unwrap();
            let got = prediction_errors(&recs, &f, r, q, l);
            let want = prediction_errors_direct(&recs, &f, r, q, l);
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(g.len(), q);
                for c in 0..q {
                    assert_eq!(g[c].len(), w[c].len());
                    let z_max = recs[k]
                        .inputs
                        .iter()
                        .chain(recs[k].outputs)
                        .flat_map(|x| x.iter())
                        .fold(0.0f64, |m, v| m.max(v.abs()));
                    let theta: f64 = (0..f.theta.ncols()).map(|s| f.theta[(c, s)].abs()).sum();
                    let worst = g[c]
                        .iter()
                        .zip(&w[c])
                        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                    assert!(
                        worst < 1e-13 * theta * z_max,
                        "{q} outputs, record {k} output {c}: off by {worst:e} (scale {:e})",
                        theta * z_max
                    );
                }
            }
        }
    }

    /// Uniform numbers in `[-0.5, 0.5)` from a xorshift generator seeded with `state`.
    fn uniform(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// The condition estimate against the exact eigenvalues: a lower bound, and within 2% of
    /// the truth on a spectrum like a Gram matrix's (a spread of six decades, the extremes
    /// a few percent apart from their neighbours; 30 power steps, the estimate before, reach
    /// about 0.94 of it).
    #[test]
    fn the_condition_estimate_is_a_tight_lower_bound() {
        let n = 300;
        let mut rand = uniform(0x2545_f491_4f6c_dd1d);
        let z = Mat::from_fn(n, n, |_, _| rand());
        let q = z.qr().compute_thin_Q();
        let lambda: Vec<f64> = (0..n)
            .map(|k| 10f64.powf(-6.0 * k as f64 / (n - 1) as f64))
            .collect();
        let g = Mat::from_fn(n, n, |i, j| {
            (0..n)
                .map(|k| q[(i, k)] * lambda[k] * q[(j, k)])
                .sum::<f64>()
        });
        let exact = lambda[0] / lambda[n - 1];
        let llt = Cholesky::with(&g, Par::Seq).unwrap();
        let est = condition_estimate(&llt);
        assert!(est <= exact * (1.0 + 1e-8), "{est:e} above {exact:e}");
        assert!(est >= 0.98 * exact, "{est:e} for {exact:e}");
    }

    /// The single-precision copy's product and solve are the factor's to its rounding: a
    /// random 120-unknown positive definite matrix of condition about 1e3.
    #[test]
    fn the_single_precision_passes_are_the_factors_to_its_rounding() {
        let n = 120;
        let mut rand = uniform(0x9e37_79b9_7f4a_7c15);
        let z = Mat::from_fn(n, n, |_, _| rand());
        let g = Mat::from_fn(n, n, |i, j| {
            let zz: f64 = (0..n).map(|k| z[(i, k)] * z[(j, k)]).sum();
            zz / n as f64 + if i == j { 1e-3 } else { 0.0 }
        });
        let llt = Cholesky::with(&g, Par::Seq).unwrap();
        let packed = Packed::of(&llt);
        let x = Mat::from_fn(n, 1, |_, _| rand());
        let rel = |a: &Mat<f64>, b: &Mat<f64>| (a - b).norm_l2() / b.norm_l2();
        let (ap, a) = (packed.apply(&x), llt.apply(&x));
        assert!(rel(&ap, &a) < 1e-6, "{:e}", rel(&ap, &a));
        let (sp, s) = (packed.solve(&x), llt.solve(&x));
        assert!(rel(&sp, &s) < 1e-4, "{:e}", rel(&sp, &s));
        // And they are the operators: `g x` and `g^-1 x` themselves.
        assert!(rel(&a, &(&g * &x)) < 1e-12);
        assert!(rel(&(&g * &s), &x) < 1e-10);
    }

    /// A pivot below single precision's range (here `1e-50`: 0 in the copy) leaves the copy's
    /// solves no finite vector, and the factor takes the steps: `lambda_min = 1e-100`.
    #[test]
    fn a_pivot_below_single_precision_falls_back_to_the_factor() {
        let n = 40;
        let mut l = vec![0.0; n * n];
        for j in 0..n {
            l[j * n + j] = if j == n / 2 { 1e-50 } else { 1.0 };
            if j + 1 < n {
                l[j * n + j + 1] = 0.25;
            }
        }
        let llt = Cholesky { l, n };
        let est = condition_estimate(&llt);
        assert!(est.is_finite(), "{est:e}");
        assert!((1e99..=1e101).contains(&est), "{est:e}");
    }
}
