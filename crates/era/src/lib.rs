//! Eigensystem realization algorithm (ERA) and modal parameters.
//!
//! From the Markov parameters `Y_0 = D`, `Y_k = C A^(k-1) B`, the block Hankel matrices
//! `H(s)` of `alpha x beta` blocks, block `(a, b) = Y_(a+b+1+s)`, give with the thin SVD
//! `H(0) = U S V'`, truncated to `n` states,
//!
//! $$A = S_n^{-1/2} U_n' H(1) V_n S_n^{-1/2},\quad B = (S_n^{1/2} V_n')_{[:, :r]},\quad
//!   C = (U_n S_n^{1/2})_{[:q, :]},\quad D = Y_0.$$
//!
//! [`realize`] returns the model with all Hankel singular values; [`modes`] the modal
//! parameters with their confidence indicators (MPC, EMAC).
//!
//! ```
//! use era::{realize, EraParams};
//! use faer::Mat;
//!
//! // Markov parameters of a damped oscillator, lambda = 0.9 exp(+-0.3 i): Y_k = Re(c lambda^(k-1)).
//! let lambda = faer::c64::new(0.9 * 0.3f64.cos(), 0.9 * 0.3f64.sin());
//! let markov: Vec<Mat<f64>> = (0..41)
//!     .map(|k| {
//!         let v = if k == 0 { 0.0 } else { lambda.powi(k - 1).re };
//!         Mat::from_fn(1, 1, |_, _| v)
//!     })
//!     .collect();
//! let real = realize(&markov, &EraParams { order: Some(2), ..Default::default() })?;
//! let poles = real.a.eigenvalues().unwrap();
//! assert!(poles.iter().all(|p| (p.norm() - 0.9).abs() < 1e-9));
//! # Ok::<(), era::EraError>(())
//! ```
//!
//! # References
//! - J.-N. Juang, R. S. Pappa, "An eigensystem realization algorithm for modal parameter
//!   identification and model reduction", J. Guidance, Control, and Dynamics 8(5), 1985,
//!   doi:10.2514/3.20031.
//! - R. S. Pappa, K. B. Elliott, A. Schenk, "Consistent-mode indicator for the eigensystem
//!   realization algorithm", J. Guidance, Control, and Dynamics 16(5), 1993,
//!   doi:10.2514/3.21092.
#![deny(missing_docs)]

pub mod hankel_product;
mod inverse_iteration;
pub mod leading;
mod modes;
mod order;
pub mod physical;
pub mod stabilization;
pub mod tridiagonal_eigenvalues;

use leading::LeadingOptions;
pub use modes::{modes, modes_with, pole_frequency_damping, Mode};
pub use order::{choose_order, choose_order_stable, numerical_rank, rounding_cliff, CLIFF_RATIO};
pub use stabilization::stabilization_of;

use faer::{Mat, MatRef};
use thiserror::Error;

/// Settings of [`realize`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EraParams {
    /// Model order `n`; `None` applies [`choose_order`] to the Hankel singular values.
    pub order: Option<usize>,
    /// Block rows `alpha`; `None`: half the Markov parameters after `Y_0`, rounded up.
    pub alpha: Option<usize>,
    /// Block columns `beta`; `None`: the Markov parameters after `Y_0` not used by `alpha`.
    pub beta: Option<usize>,
    /// ERA with data correlations (ERA/DC, Juang, Cooper & Wright 1988) with `xi` block
    /// lags: `None` for plain ERA. See [`realize`].
    pub data_correlation: Option<usize>,
}

/// A realization and what ERA saw on the way.
#[derive(Debug, Clone)]
pub struct Realization {
    /// State matrix (`n x n`).
    pub a: Mat<f64>,
    /// Input matrix (`n x r`).
    pub b: Mat<f64>,
    /// Output matrix (`q x n`).
    pub c: Mat<f64>,
    /// Direct term `Y_0` (`q x r`).
    pub d: Mat<f64>,
    /// All singular values of `H(0)`, largest first.
    pub hankel_singular_values: Vec<f64>,
    /// Block rows used.
    pub alpha: usize,
    /// Block columns used.
    pub beta: usize,
    /// `U_n S_n^{1/2}` (`alpha q x n`): the identified observability matrix.
    pub observability: Mat<f64>,
    /// `S_n^{1/2} V_n'` (`n x beta r`): the identified controllability matrix.
    pub controllability: Mat<f64>,
}

impl Realization {
    /// Model order `n`.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }
}

/// Why a realization cannot be computed.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum EraError {
    /// Not enough Markov parameters for the Hankel matrices asked for.
    #[error("{available} Markov parameters after Y_0, but alpha = {alpha} and beta = {beta} need {needed}")]
    TooFewMarkov {
        /// `Y_1 ..` available.
        available: usize,
        /// Block rows.
        alpha: usize,
        /// Block columns.
        beta: usize,
        /// `alpha + beta` needed.
        needed: usize,
    },
    /// The order asked for exceeds what the Hankel matrix can hold.
    #[error("order {order} is larger than the Hankel matrix allows ({max}: its numerical rank, the singular values above 1e-12 of the largest, at most alpha q = {rows} and beta r = {cols}); lower the order or raise the observer order / Hankel size")]
    OrderTooLarge {
        /// Order asked for.
        order: usize,
        /// Largest order possible.
        max: usize,
        /// `alpha q`.
        rows: usize,
        /// `beta r`.
        cols: usize,
    },
    /// The Hankel size asked for makes a matrix above [`MAX_HANKEL_ENTRIES`].
    #[error("alpha = {alpha} and beta = {beta} block rows and columns make a {what} of {} x {} entries, above the limit of {MAX_HANKEL_ENTRIES} entries", rows.map_or("more than 2^64".to_string(), |v| v.to_string()), cols.map_or("more than 2^64".to_string(), |v| v.to_string()))]
    TooLarge {
        /// `Hankel matrix` or `data-correlation matrix (ERA/DC)`.
        what: &'static str,
        /// Its rows (`None`: more than `usize` holds).
        rows: Option<usize>,
        /// Its columns.
        cols: Option<usize>,
        /// Block rows asked for.
        alpha: usize,
        /// Block columns asked for.
        beta: usize,
    },
    /// The Markov parameters are inconsistent in shape or not finite.
    #[error("invalid Markov parameters: {0}")]
    BadMarkov(String),
    /// The Hankel matrix is zero: nothing to realize.
    #[error("the Hankel matrix is zero (the outputs do not respond to the inputs)")]
    ZeroHankel,
    /// An SVD or eigendecomposition did not converge.
    #[error("the {0} did not converge")]
    NoConvergence(&'static str),
}

/// The largest Hankel (or ERA/DC correlation) matrix [`realize`] builds: `2^25` entries
/// (256 MiB of `f64`; its SVD takes minutes). Larger ones are refused before allocation.
pub const MAX_HANKEL_ENTRIES: usize = 1 << 25;

/// Checks that `alpha x beta` blocks of `q x r` Markov parameters (with `xi` block lags of
/// ERA/DC) make matrices within [`MAX_HANKEL_ENTRIES`], and returns the Markov parameters
/// after `Y_0` they need (`alpha + beta`, plus `2 xi + 1` for ERA/DC).
pub fn check_size(
    q: usize,
    r: usize,
    alpha: usize,
    beta: usize,
    xi: Option<usize>,
) -> Result<usize, EraError> {
    let too_large =
        |what: &'static str, rows: Option<usize>, cols: Option<usize>| EraError::TooLarge {
            what,
            rows,
            cols,
            alpha,
            beta,
        };
    let fits = |rows: Option<usize>, cols: Option<usize>| {
        rows.zip(cols)
            .and_then(|(a, b)| a.checked_mul(b))
            .is_some_and(|e| e <= MAX_HANKEL_ENTRIES)
    };
    let (rows, cols) = (alpha.checked_mul(q), beta.checked_mul(r));
    if !fits(rows, cols) {
        return Err(too_large("Hankel matrix", rows, cols));
    }
    let extra = match xi {
        None => Some(0),
        Some(xi) => xi.checked_mul(2).and_then(|x| x.checked_add(1)),
    };
    if let Some(xi) = xi {
        // 2 xi + 2 Hankel matrices, and the (xi + 1) alpha q square correlation matrix.
        let side = xi.checked_add(1).and_then(|x| x.checked_mul(alpha * q));
        let stack = extra
            .and_then(|x| x.checked_add(1))
            .and_then(|x| x.checked_mul(alpha * q));
        if !fits(side, side) || !fits(stack, cols) {
            return Err(too_large("data-correlation matrix (ERA/DC)", side, side));
        }
    }
    alpha
        .checked_add(beta)
        .zip(extra)
        .and_then(|(a, x)| a.checked_add(x))
        .ok_or_else(|| too_large("Hankel matrix", rows, cols))
}

/// The block Hankel matrix `H(s)`, `alpha q x beta r`, block `(a, b) = Y_(a+b+1+s)`.
pub fn hankel(markov: &[Mat<f64>], alpha: usize, beta: usize, shift: usize) -> Mat<f64> {
    let (q, r) = (markov[0].nrows(), markov[0].ncols());
    Mat::from_fn(alpha * q, beta * r, |i, j| {
        markov[i / q + j / r + 1 + shift][(i % q, j % r)]
    })
}

/// ERA/DC: with `R(k) = H(k) H(0)'` and the block correlation matrices
/// `C(s)`, block `(i, j) = R(i + j + s)`, `i, j = 0..=xi`, the SVD `C(0) = U S V'` gives
/// `A = S_n^-1/2 U_n' C(1) V_n S_n^-1/2`, `C = (U_n S_n^1/2)[:q, :]` and
/// `B = (S_n^-1/2 U_n' [H(0); ...; H(xi)])[:, :r]` (all in one state basis: if `H(0) = P Q`,
/// then `C(0) = P_xi W` and the realization is similar to `(A, B, C)`). Correlating with
/// `H(0)'` averages uncorrelated noise out of the Hankel matrix; the reported singular values
/// are those of `C(0)`.
fn realize_dc(
    markov: &[Mat<f64>],
    order: Option<usize>,
    alpha: usize,
    beta: usize,
    xi: usize,
) -> Result<Realization, EraError> {
    let (q, r) = (markov[0].nrows(), markov[0].ncols());
    let h: Vec<Mat<f64>> = (0..=2 * xi + 1)
        .map(|k| hankel(markov, alpha, beta, k))
        .collect();
    let r_k: Vec<Mat<f64>> = h.iter().map(|hk| hk * h[0].transpose()).collect();
    let rows = alpha * q;
    let block = |shift: usize| {
        Mat::from_fn((xi + 1) * rows, (xi + 1) * rows, |i, j| {
            r_k[i / rows + j / rows + shift][(i % rows, j % rows)]
        })
    };
    let c0 = block(0);
    let svd = c0
        .thin_svd()
        .map_err(|_| EraError::NoConvergence("SVD of the data-correlation matrix"))?;
    let s: Vec<f64> = (0..svd.S().dim()).map(|k| svd.S()[k]).collect();
    if s.first().is_none_or(|&v| v == 0.0) {
        return Err(EraError::ZeroHankel);
    }
    let max = s.iter().take_while(|&&v| v > 0.0).count().min(beta * r);
    let n = order.unwrap_or_else(|| choose_order(&s));
    if n > max || n == 0 {
        return Err(EraError::OrderTooLarge {
            order: n,
            max,
            rows,
            cols: beta * r,
        });
    }
    let (u, v) = (svd.U().subcols(0, n), svd.V().subcols(0, n));
    let sq: Vec<f64> = s[..n].iter().map(|x| x.sqrt()).collect();
    let core = u.transpose() * &block(1) * v;
    let a = Mat::from_fn(n, n, |i, j| core[(i, j)] / (sq[i] * sq[j]));
    let stacked = Mat::from_fn((xi + 1) * rows, beta * r, |i, j| h[i / rows][(i % rows, j)]);
    let ut_h = u.transpose() * &stacked;
    let ctrb = Mat::from_fn(n, beta * r, |k, j| ut_h[(k, j)] / sq[k]);
    let obs = Mat::from_fn(rows, n, |i, k| u[(i, k)] * sq[k]);
    Ok(Realization {
        a,
        b: ctrb.submatrix(0, 0, n, r).to_owned(),
        c: obs.submatrix(0, 0, q, n).to_owned(),
        d: markov[0].clone(),
        hankel_singular_values: s,
        alpha,
        beta,
        observability: obs,
        controllability: ctrb,
    })
}

/// The shape `(q, r)` of consistent, finite Markov parameters.
fn check_markov(markov: &[Mat<f64>]) -> Result<(usize, usize), EraError> {
    let first = markov
        .first()
        .ok_or_else(|| EraError::BadMarkov("no Markov parameters".into()))?;
    let (q, r) = (first.nrows(), first.ncols());
    if q == 0 || r == 0 {
        return Err(EraError::BadMarkov(format!("Y_0 is {q}x{r}")));
    }
    for (k, y) in markov.iter().enumerate() {
        if y.nrows() != q || y.ncols() != r {
            return Err(EraError::BadMarkov(format!(
                "Y_{k} is {}x{}, Y_0 is {q}x{r}",
                y.nrows(),
                y.ncols()
            )));
        }
        for j in 0..r {
            for i in 0..q {
                if !y[(i, j)].is_finite() {
                    return Err(EraError::BadMarkov(format!("Y_{k} has a non-finite entry")));
                }
            }
        }
    }
    Ok((q, r))
}

/// Realizes a state-space model from the Markov parameters `Y_0, Y_1, ...` (Juang & Pappa 1985),
/// or with [`EraParams::data_correlation`] by ERA/DC.
pub fn realize(markov: &[Mat<f64>], params: &EraParams) -> Result<Realization, EraError> {
    let (q, r) = check_markov(markov)?;
    let available = markov.len() - 1;
    let alpha = params.alpha.unwrap_or(available.div_ceil(2)).max(1);
    let beta = params
        .beta
        .unwrap_or(available.saturating_sub(alpha))
        .max(1);
    let xi = params.data_correlation;
    let needed = check_size(q, r, alpha, beta, xi)?;
    if needed > available {
        return Err(EraError::TooFewMarkov {
            available,
            alpha,
            beta,
            needed,
        });
    }
    if let Some(xi) = xi {
        return realize_dc(markov, params.order, alpha, beta, xi);
    }
    let factored = Factored::new(markov, alpha, beta, params.order)?;
    let n = params
        .order
        .unwrap_or_else(|| choose_order(&factored.singular_values));
    factored.realize(n)
}

/// The SVD `H(0) = U S V'` and the projection `U' H(1) V` on its leading singular vectors:
/// what plain ERA needs, once, for realizations of every order up to [`Factored::max_order`],
/// each then a truncation (the order-`n` core is the leading `n x n` block of the largest).
/// A search over orders (`fdi design`) factors each Hankel matrix once.
#[derive(Debug, Clone)]
pub struct Factored {
    /// The singular values of `H(0)`, largest first: all of them, or the leading ones of a
    /// sketch (at least twice the largest order) when the Hankel matrix is large against
    /// that order ([`leading::pays`]).
    pub singular_values: Vec<f64>,
    u: Mat<f64>,
    v: Mat<f64>,
    core: Mat<f64>,
    d: Mat<f64>,
    alpha: usize,
    beta: usize,
}

/// `U' H(1) V` from the triplets of `H(0)` (`U`: `alpha q x n`, `V`: `beta r x n`), without
/// `H(1)`: its block row `a` is block row `a + 1` of `H(0)` (block `(a, b)` is `Y_(a+b+2)`)
/// and `H(0) v_j = s_j u_j` for each triplet, so `H(1) V` is `U S` one block row up with
/// the last block row `[Y_(alpha+1), ..., Y_(alpha+beta)] V` below it:
///
/// $$U' H(1) V = U_\uparrow' U_\downarrow S + U_\text{last}' Y_\text{last} V,$$
///
/// `U_up` and `U_down` the first and last `(alpha - 1) q` rows of `U`, `U_last` its last `q`.
/// `2 (alpha - 1) q n^2` flops where the product with `H(1)` took `2 alpha q beta r n`
/// more (four outputs at the defaults: 1.0 GFLOP instead of 5.1).
fn shifted_core(
    markov: &[Mat<f64>],
    u: MatRef<'_, f64>,
    s: &[f64],
    v: MatRef<'_, f64>,
    alpha: usize,
    beta: usize,
) -> Mat<f64> {
    let (q, r) = (markov[0].nrows(), markov[0].ncols());
    let n = u.ncols();
    let rows = (alpha - 1) * q;
    let mut core = leading::product(u.subrows(0, rows).transpose(), u.subrows(q, rows));
    for (j, &sj) in s.iter().enumerate().take(n) {
        for i in 0..n {
            core[(i, j)] *= sj;
        }
    }
    let y_last = Mat::from_fn(q, beta * r, |c, k| markov[alpha + k / r + 1][(c, k % r)]);
    let w = leading::product(y_last.as_ref(), v);
    let last = leading::product(u.subrows(rows, q).transpose(), w.as_ref());
    core += last;
    core
}

impl Factored {
    /// Factors the `alpha x beta`-block Hankel matrix of `markov` for orders up to
    /// `max_order` (`None`: every order up to the numerical rank).
    pub fn new(
        markov: &[Mat<f64>],
        alpha: usize,
        beta: usize,
        max_order: Option<usize>,
    ) -> Result<Self, EraError> {
        let (q, r) = check_markov(markov)?;
        let needed = check_size(q, r, alpha, beta, None)?;
        let available = markov.len() - 1;
        if needed > available || alpha == 0 || beta == 0 {
            return Err(EraError::TooFewMarkov {
                available,
                alpha,
                beta,
                needed,
            });
        }
        let (rows, cols) = (alpha * q, beta * r);
        let make = || hankel(markov, alpha, beta, 0);
        let no_svd = || EraError::NoConvergence("SVD of the Hankel matrix");
        let opts = LeadingOptions::default();
        let full = |h0: &Mat<f64>| -> Result<_, EraError> {
            let svd = h0.thin_svd().map_err(|_| no_svd())?;
            let s: Vec<f64> = (0..svd.S().dim()).map(|k| svd.S()[k]).collect();
            Ok((svd.U().to_owned(), s, svd.V().to_owned()))
        };
        let small = rows.min(cols);
        let method = max_order.map_or(leading::Method::Full, |k| {
            leading::method(rows, cols, k, &opts)
        });
        let (u, s, v) = match (method, max_order) {
            // A few hundred states of a Hankel matrix thousands of rows: its leading triplets
            // alone ([`leading`]), from its Gram matrix where they are resolved (exact to the
            // rounding of the squares), else from the full SVD. The other side's vectors are
            // the Hankel matrix's products with the kept ones, by FFT ([`hankel_product`]):
            // the matrix itself is filled only for the full SVD.
            (leading::Method::Gram, Some(k)) => {
                let sketch = leading::sketch_columns(k, small, &opts);
                let g = leading::hankel_gram_lower(markov, alpha, beta, rows <= cols);
                let op = hankel_product::HankelProduct::new(markov, alpha, beta);
                match leading::gram_svd_by(&op, g, sketch, k) {
                    Some(l) if leading::resolved(&l.s) => (l.u, l.s, l.v),
                    Some(_) => full(&make())?,
                    None => return Err(no_svd()),
                }
            }
            // Larger still: the randomized sketch, its products with the Hankel matrix by
            // FFT as well (the matrix is never filled).
            (leading::Method::Sketch, Some(k)) => {
                let op = hankel_product::HankelProduct::new(markov, alpha, beta);
                let l = leading::leading_svd(&op, k, &opts).ok_or_else(no_svd)?;
                (l.u, l.s, l.v)
            }
            _ => full(&make())?,
        };
        if s.first().is_none_or(|&v| v == 0.0) {
            return Err(EraError::ZeroHankel);
        }
        // The numerical rank: the singular values above the rounding of the largest. Past it
        // a direction is rounding (an observer of order `l` makes the Markov parameters of
        // an `l q`-state system: its Hankel matrix has rank `l q` and `s_(lq+1)` is `1e-15`
        // of `s_1`), and a realization that keeps it divides by it: its poles and its
        // detectors then change with the last bits of the data (design scored the Meloland
        // overpass's observer orders 11 and 23 at orders 34 and 70, one such direction each,
        // and their contrast moved by 1-12% between two roundings of the same sums).
        let rank = numerical_rank(&s);
        // (At most the vectors there are: the Gram path has none past its resolution.)
        let keep = max_order
            .map_or(rank, |n| n.min(rank))
            .min(u.ncols())
            .min(v.ncols());
        let (u, v) = (u.subcols(0, keep), v.subcols(0, keep));
        let core = shifted_core(markov, u, &s[..keep], v, alpha, beta);
        Ok(Self {
            singular_values: s,
            u: u.to_owned(),
            v: v.to_owned(),
            core,
            d: markov[0].clone(),
            alpha,
            beta,
        })
    }

    /// The largest order [`Factored::realize`] takes: the order asked for, at most the
    /// [`Factored::rank`].
    pub fn max_order(&self) -> usize {
        self.core.nrows()
    }

    /// The Hankel matrix's numerical rank ([`numerical_rank`] of its singular values).
    pub fn rank(&self) -> usize {
        numerical_rank(&self.singular_values)
    }

    /// The Hankel matrix's block rows and columns `(alpha, beta)`.
    pub fn blocks(&self) -> (usize, usize) {
        (self.alpha, self.beta)
    }

    /// The Hankel matrix's rows and columns, `(alpha q, beta r)`.
    pub fn hankel_shape(&self) -> (usize, usize) {
        (self.u.nrows(), self.v.nrows())
    }

    /// The kept left singular vectors `U` (`alpha q x max_order`).
    pub(crate) fn u(&self) -> &Mat<f64> {
        &self.u
    }

    /// `U' H(1) V` (`max_order x max_order`).
    pub(crate) fn core(&self) -> &Mat<f64> {
        &self.core
    }

    /// Outputs `q`.
    pub(crate) fn outputs(&self) -> usize {
        self.d.nrows()
    }

    /// Rows of `V` (`beta r`).
    pub(crate) fn v_rows(&self) -> usize {
        self.v.nrows()
    }

    /// The order-`n` realization (Juang & Pappa 1985).
    pub fn realize(&self, n: usize) -> Result<Realization, EraError> {
        let (q, r) = (self.d.nrows(), self.d.ncols());
        let (alpha, beta) = (self.alpha, self.beta);
        if n > self.max_order() || n == 0 {
            return Err(EraError::OrderTooLarge {
                order: n,
                max: self.max_order(),
                rows: alpha * q,
                cols: beta * r,
            });
        }
        let s = &self.singular_values;
        let (u, v) = (self.u.subcols(0, n), self.v.subcols(0, n));
        let sq: Vec<f64> = s[..n].iter().map(|x| x.sqrt()).collect();
        let obs = Mat::from_fn(alpha * q, n, |i, k| u[(i, k)] * sq[k]);
        let ctrb = Mat::from_fn(n, beta * r, |k, j| v[(j, k)] * sq[k]);
        let a = Mat::from_fn(n, n, |i, j| self.core[(i, j)] / (sq[i] * sq[j]));
        let b = ctrb.submatrix(0, 0, n, r).to_owned();
        let c = obs.submatrix(0, 0, q, n).to_owned();
        Ok(Realization {
            a,
            b,
            c,
            d: self.d.clone(),
            hankel_singular_values: s.clone(),
            alpha,
            beta,
            observability: obs,
            controllability: ctrb,
        })
    }
}

/// Markov parameters `q x r` decaying by `decay` per step, with a deterministic ripple of
/// relative size `ripple`: test matrices for the Hankel matrix's structure.
#[cfg(test)]
pub(crate) fn decaying_markov(
    q: usize,
    r: usize,
    count: usize,
    decay: f64,
    ripple: f64,
) -> Vec<Mat<f64>> {
    (0..count)
        .map(|t| {
            let k = t as f64;
            Mat::from_fn(q, r, |i, j| {
                decay.powi(t as i32) * (0.4 * k + i as f64 * 1.3 + j as f64 * 0.5).cos()
                    + ripple * (k * 7.1 + i as f64 * 3.3 + j as f64).sin()
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Markov parameters of a noise-free system of `n` states (two outputs, one input): its
    /// Hankel matrix has rank `n`, the singular values past it rounding.
    fn markov_of(n: usize, count: usize) -> Vec<Mat<f64>> {
        let a = Mat::from_fn(n, n, |i, j| {
            if i == j {
                0.9 - 0.05 * i as f64
            } else if j == i + 1 {
                0.2
            } else {
                0.0
            }
        });
        let b = Mat::from_fn(n, 1, |i, _| 1.0 + 0.3 * i as f64);
        let c = Mat::from_fn(2, n, |i, j| if (i + j) % 2 == 0 { 1.0 } else { -0.4 });
        let mut markov = vec![Mat::<f64>::zeros(2, 1)];
        let mut akb = b;
        for _ in 1..count {
            markov.push(&c * &akb);
            akb = &a * &akb;
        }
        markov
    }

    /// `U' H(1) V` from the shift of `H(0)`'s triplets is the product with `H(1)` itself, on
    /// a tall and a wide Hankel matrix of decaying, noisy Markov parameters (a wrong block
    /// of the shift is off by the size of the entries).
    #[test]
    fn the_core_from_the_shift_is_the_product_with_the_shifted_hankel_matrix() {
        let markov = decaying_markov(3, 2, 80, 0.95, 1e-3);
        for (alpha, beta) in [(30, 20), (15, 40)] {
            let h0 = hankel(&markov, alpha, beta, 0);
            let h1 = hankel(&markov, alpha, beta, 1);
            let svd = h0.thin_svd().unwrap();
            let k = 25;
            let (u, v) = (svd.U().subcols(0, k), svd.V().subcols(0, k));
            let s: Vec<f64> = (0..k).map(|j| svd.S()[j]).collect();
            let want = u.transpose() * &h1 * v;
            let got = shifted_core(&markov, u, &s, v, alpha, beta);
            let d = (&got - &want).norm_max();
            assert!(d < 1e-12 * h0.norm_max(), "{alpha}x{beta}: off by {d:e}");
        }
    }

    #[test]
    fn the_orders_stop_at_the_numerical_rank() {
        let markov = markov_of(6, 61);
        let f = Factored::new(&markov, 30, 30, Some(20)).unwrap();
        assert!(f.singular_values[6] < 1e-12 * f.singular_values[0]);
        assert_eq!((f.max_order(), f.rank()), (6, 6));
        assert_eq!(numerical_rank(&f.singular_values), 6);
        assert!(f.realize(6).is_ok());
        match f.realize(7) {
            Err(EraError::OrderTooLarge {
                order: 7, max: 6, ..
            }) => {}
            other => panic!("{other:?}"),
        }
        // The same through the one-shot path.
        let too_many = realize(
            &markov,
            &EraParams {
                order: Some(8),
                alpha: Some(30),
                beta: Some(30),
                ..Default::default()
            },
        );
        assert!(
            matches!(too_many, Err(EraError::OrderTooLarge { max: 6, .. })),
            "{too_many:?}"
        );
    }

    /// A noise-free Hankel matrix large enough for the Gram path: its squares cannot resolve
    /// the rounding cliff, so the full SVD is taken after all and the cliff is where the
    /// states end.
    #[test]
    fn a_noise_free_hankel_matrix_keeps_its_rounding_cliff() {
        let markov = markov_of(6, 1402);
        let f = Factored::new(&markov, 650, 650, Some(200)).unwrap();
        assert_eq!(
            leading::method(1300, 650, 200, &LeadingOptions::default()),
            leading::Method::Gram
        );
        assert_eq!(rounding_cliff(&f.singular_values), Some(6));
        assert_eq!(f.max_order(), 6);
    }
}
