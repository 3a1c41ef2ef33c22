//! Observer/Kalman filter identification (OKID).
//!
//! With `v(k) = [u(k); y(k)]` and observer order `l`, the observer model
//!
//! $$y(k) = D u(k) + \sum_{j=1}^{l} \left(\bar Y^{(1)}_j u(k-j) + \bar Y^{(2)}_j y(k-j)\right)$$
//!
//! (`Ybar1_j = C Abar^(j-1) (B + G D)`, `Ybar2_j = -C Abar^(j-1) G`, `Abar = A + G C`) is fitted by
//! least squares over `k = l .. N-1` of every record (no lag runs across two records). The
//! system Markov parameters follow by the recursion
//!
//! $$Y_0 = D, \qquad Y_k = \bar Y^{(1)}_k + \sum_{i=1}^{k} \bar Y^{(2)}_i Y_{k-i}
//!   \quad (\bar Y^{(1)}_k = 0,\ \bar Y^{(2)}_k = 0 \text{ for } k > l),$$
//!
//! whose last term `Ybar2_k Y_0 = Ybar2_k D` is the one that is easy to drop; and the
//! observer-gain Markov parameters `Yo_k = C A^(k-1) G` by
//! `Yo_1 = -Ybar2_1`, `Yo_k = -Ybar2_k + sum_{i=1..k-1} Ybar2_i Yo_(k-i)`.
//!
//! ```
//! use okid::{identify, IoRecord, OkidParams};
//!
//! // y(k) = 0.5 y(k-1) + u(k-1): Markov parameters Y_k = 0.5^(k-1), exact from noise-free data.
//! let mut state = 0x2545f4914f6cdd1du64;
//! let u: Vec<f64> = (0..400)
//!     .map(|_| {
//!         state ^= state << 13;
//!         state ^= state >> 7;
//!         state ^= state << 17;
//!         (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
//!     })
//!     .collect();
//! let mut y = vec![0.0; u.len()];
//! for k in 1..u.len() {
//!     y[k] = 0.5 * y[k - 1] + u[k - 1];
//! }
//! let markov = identify(
//!     &[IoRecord { inputs: &[&u], outputs: &[&y] }],
//!     &OkidParams { observer_order: Some(4), ..Default::default() },
//! )?;
//! let ys = markov.system(6);
//! for k in 1..6 {
//!     assert!((ys[k][(0, 0)] - 0.5f64.powi(k as i32 - 1)).abs() < 1e-9);
//! }
//! # Ok::<(), okid::OkidError>(())
//! ```
//!
//! # How the least squares is solved
//! The regressor's Gram matrix is a block matrix of lagged correlations of `v`. It is
//! accumulated without forming the data matrix: the first block row by cross-correlations
//! over each record, taken by FFT (`O((r+q)^2 N log N)` whatever `l`), every other block from
//! its diagonal neighbour by adding
//! the sample that enters the window and removing the one that leaves (`O(l^2 (r+q)^2)`).
//! The Cholesky factor of the Gram matrix scaled to unit diagonal comes from its displacement
//! structure, without forming the matrix: the generalized Schur algorithm (module `schur`)
//! takes `O((r+q) m^2)` flops for `m` unknowns from the first block row and the entering and
//! leaving samples, where Cholesky takes `m^3 / 3` of the whole matrix (5000 unknowns: 0.1 s
//! against 0.45 s on 2 cores, and one 200 MB matrix instead of two). When it is
//! near-singular (the factorisation fails, or the condition estimate exceeds
//! [`OkidParams::cond_limit`]), its eigendecomposition gives the minimum-norm solution over
//! the directions above its rounding level (`m eps lambda_max`): the *spectral* solve,
//! `O(m^3)` whatever the record's length. It is kept when every output's prediction residual
//! is at least [`SPECTRAL_MIN_RESIDUAL`] of the output (noisy records: what it drops, the
//! directions whose singular value is below about `sqrt(m eps)` of the largest, lies far below
//! the noise). Otherwise, or on request, an orthogonal solve is used: Householder QR of the
//! data matrix, built and reduced block by block so that memory stays at a few times the
//! Gram matrix, then a rank-revealing SVD of the triangular factor with a relative cut-off
//! ([`OkidParams::rel_tol`]), giving the minimum-norm solution, `O(N m^2)`. Noise-free data
//! with `l q > n` take this path: their regression is rank-deficient by construction, and
//! their Markov parameters are exact to the last digits only through it.
//!
//! # References
//! - J.-N. Juang, M. Phan, L. G. Horta, R. W. Longman, "Identification of observer/Kalman
//!   filter Markov parameters: theory and experiments", J. Guidance, Control, and Dynamics
//!   16(2), 1993, doi:10.2514/3.21006.
//! - J.-N. Juang, *Applied System Identification*, Prentice Hall, 1994, ch. 6.
#![deny(missing_docs)]

mod gram;
mod markov;
mod schur;
mod solve;

pub use markov::Markov;

use faer::Mat;
use thiserror::Error;

/// The record view (in the core crate, [`lti::IoRecord`]), named here too for the callers of
/// OKID.
pub use lti::IoRecord;

/// Which least-squares solve to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solver {
    /// Cholesky of the Gram matrix; when it is near-singular, the spectral solve on noisy
    /// records and the orthogonal one on clean records.
    #[default]
    Auto,
    /// Cholesky of the Gram matrix (an error if it is not positive definite).
    Cholesky,
    /// Householder QR of the data matrix and a rank-revealing SVD of its triangular factor.
    Orthogonal,
    /// Eigendecomposition of the unit-diagonal Gram matrix, the directions below its
    /// rounding level dropped ([`SPECTRAL_MIN_RESIDUAL`] says when [`Solver::Auto`] takes
    /// it).
    Spectral,
}

/// [`Solver::Auto`] on a near-singular Gram matrix: the spectral solve is kept when every
/// output's relative prediction residual is at least this (noisy data: the dropped
/// directions, whose singular values are below `sqrt(m eps)` of the largest, lie far under
/// the noise), the orthogonal solve otherwise (data so clean that they may matter).
pub const SPECTRAL_MIN_RESIDUAL: f64 = 1e-5;

/// What the fit assumes about the samples before the start of each record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InitialState {
    /// Nothing: the first `l` samples of each record serve only as history, and the least
    /// squares runs over `k = l .. N-1`. Right for any record, whatever came before it.
    #[default]
    Unknown,
    /// The structure is at rest and unforced before the record starts (inputs and outputs
    /// are zero for `k < 0`), so every sample `k = 0 .. N-1` is an equation, its missing
    /// history zero. `l` more equations per record than [`InitialState::Unknown`], exact for a
    /// record that starts from rest (a simulation, a test that starts the shaker with the
    /// recording), biased for one that does not.
    Rest,
}

/// Settings of [`identify`].
#[derive(Debug, Clone, PartialEq)]
pub struct OkidParams {
    /// Observer order `l` (number of observer Markov parameters). `None` applies
    /// [`default_observer_order`].
    pub observer_order: Option<usize>,
    /// Model order the caller expects, if known; only used by the default observer order.
    pub expected_order: Option<usize>,
    /// The least-squares solve.
    pub solver: Solver,
    /// [`Solver::Auto`] leaves Cholesky for the spectral or orthogonal solve when the estimated condition
    /// number of the (unit-diagonal) Gram matrix exceeds this. Default `1e8`, so that the
    /// Cholesky path loses at most about eight digits of the sixteen.
    pub cond_limit: f64,
    /// Relative singular-value cut-off of the orthogonal solve. Default `1e-10`.
    pub rel_tol: f64,
    /// Lags of the whiteness measure of the prediction error. Default 20.
    pub whiteness_lags: usize,
    /// What is assumed before each record starts. Default [`InitialState::Unknown`].
    pub initial_state: InitialState,
}

impl Default for OkidParams {
    fn default() -> Self {
        Self {
            observer_order: None,
            expected_order: None,
            solver: Solver::Auto,
            cond_limit: 1e8,
            rel_tol: 1e-10,
            whiteness_lags: 20,
            initial_state: InitialState::Unknown,
        }
    }
}

/// The largest number of unknowns per output (`r + l (r + q)`) OKID takes on: `2^14`. Its
/// Gram matrix then holds `2^28` entries (2 GiB), factored in tens of seconds; a larger
/// observer order is refused before anything is allocated.
pub const MAX_UNKNOWNS: usize = 1 << 14;

/// The largest observer order within [`MAX_UNKNOWNS`] for `r` inputs and `q` outputs.
pub fn max_observer_order(r: usize, q: usize) -> usize {
    MAX_UNKNOWNS.saturating_sub(r) / (r + q).max(1)
}

/// The unknowns per output, `r + l (r + q)`, of observer order `l`, or an error if they
/// exceed [`MAX_UNKNOWNS`] (checked before anything is allocated).
pub fn check_observer_order(l: usize, r: usize, q: usize) -> Result<usize, OkidError> {
    match l.checked_mul(r + q).and_then(|x| x.checked_add(r)) {
        Some(u) if u <= MAX_UNKNOWNS => Ok(u),
        unknowns => Err(OkidError::TooLarge {
            observer_order: l,
            unknowns,
            max_order: max_observer_order(r, q),
        }),
    }
}

/// The observer order used when none is given: as many lags as the data supports with at
/// least ten samples per unknown of each output's regression, `l = N_total / (10 (r + q))`,
/// at most 1000 and at least `ceil(n / q)` when the model order `n` is known (the
/// observer must be able to place all poles at the origin, `l q >= n`), and at least 1.
///
/// Long records of lightly damped structures get long observers (1000 for 50 s at 1 kHz with
/// two inputs and two outputs), which the Kalman-filter interpretation of OKID needs there;
/// short records get observers they can fit.
pub fn default_observer_order(
    total_samples: usize,
    r: usize,
    q: usize,
    order: Option<usize>,
) -> usize {
    let by_data = total_samples / (10 * (r + q)).max(1);
    let floor = order.map_or(1, |n| n.div_ceil(q.max(1)).max(1));
    by_data.min(1000).max(floor)
}

/// What the fit reports beside the Markov parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    /// Observer order used.
    pub observer_order: usize,
    /// Equations (samples) in the least squares.
    pub equations: usize,
    /// Unknowns per output (`r + l (r + q)`).
    pub unknowns: usize,
    /// The solve used: Cholesky or orthogonal.
    pub solver: Solver,
    /// Estimated 2-norm condition number of the unit-diagonal Gram matrix (30 power
    /// iterations on it and on its inverse: a lower bound); infinite when Cholesky fails.
    pub gram_condition: f64,
    /// Rank kept by the orthogonal solve (`unknowns` on the Cholesky path).
    pub rank: usize,
    /// One-step prediction error of the observer per output, RMS over RMS of the output.
    pub prediction_error: Vec<f64>,
    /// Whiteness of the prediction error per output: the largest `|rho(tau)|` of its
    /// normalised autocorrelation over `tau = 1 ..= whiteness_lags`.
    pub whiteness_max: Vec<f64>,
    /// Per output, the fraction of those lags with `|rho(tau)| > 1.96 / sqrt(N)` (about 0.05
    /// for a white error).
    pub whiteness_outside: Vec<f64>,
    /// Standard error of each entry of the identified `D` (`q x r`): the prediction error's
    /// standard deviation times `sqrt([G^-1]_jj)` for the `u_j(k)` regressor (white-error
    /// least-squares theory; a coloured error makes it optimistic). `D` of a displacement
    /// or velocity record is zero within a few of these.
    pub direct_term_se: Mat<f64>,
}

/// Why OKID cannot run on the records given.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum OkidError {
    /// No records, or records without inputs or outputs.
    #[error("no data: {0}")]
    NoData(String),
    /// A record's channels differ in length or count.
    #[error("record {record}: {message}")]
    Shape {
        /// 0-based record.
        record: usize,
        /// What is wrong.
        message: String,
    },
    /// A non-finite sample.
    #[error("record {record}, channel {channel}, sample {sample}: value is not finite")]
    NonFinite {
        /// 0-based record.
        record: usize,
        /// 0-based channel (inputs first, then outputs).
        channel: usize,
        /// 0-based sample.
        sample: usize,
    },
    /// An input channel that does not vary carries no information on its influence.
    #[error("input {input} is {what} in every record; OKID cannot identify the influence of an input that does not vary (drop the channel or excite it)")]
    DeadInput {
        /// 0-based input.
        input: usize,
        /// `all zero` or `constant`.
        what: &'static str,
    },
    /// An output channel that does not vary: a sensor that responds to nothing (dead,
    /// disconnected or stuck) gives the model a row of zeros and the detection equations
    /// nothing to see with.
    #[error("output {output} is {what} in every record; a sensor that does not respond carries nothing to identify or detect with (drop the channel, or check the sensor: dead, disconnected or stuck)")]
    DeadOutput {
        /// 0-based output.
        output: usize,
        /// `all zero` or `constant`.
        what: &'static str,
    },
    /// Too few samples for the observer order.
    #[error("{equations} usable samples for {unknowns} unknowns per output at observer order {observer_order}; use a smaller observer order (at most {max_order}) or more data")]
    TooLittleData {
        /// Samples in the regression.
        equations: usize,
        /// Unknowns per output.
        unknowns: usize,
        /// Observer order asked for.
        observer_order: usize,
        /// The largest observer order the data allows.
        max_order: usize,
    },
    /// Cholesky was asked for and the Gram matrix is not positive definite.
    #[error("the Gram matrix is not positive definite (the data do not excite all {unknowns} regressors); use the orthogonal solve")]
    NotPositiveDefinite {
        /// Unknowns.
        unknowns: usize,
    },
    /// A numerical routine failed to converge.
    #[error("the {0} did not converge")]
    NoConvergence(&'static str),
    /// The observer order gives more unknowns than [`MAX_UNKNOWNS`].
    #[error("observer order {observer_order} gives {} unknowns per output, above the limit of {MAX_UNKNOWNS} (a Gram matrix of their square); the largest observer order within it is {max_order}", unknowns.map_or("more than 2^64".to_string(), |u| u.to_string()))]
    TooLarge {
        /// Observer order asked for.
        observer_order: usize,
        /// Unknowns per output (`None`: more than `usize` holds).
        unknowns: Option<usize>,
        /// The largest observer order within the limit.
        max_order: usize,
    },
    /// A channel's values are so large that their sums of squares overflow.
    #[error("channel {channel} (inputs first, then outputs) has values up to {max:e}: the sums of their squares over the records overflow double precision; rescale it (e.g. to SI units)")]
    Scale {
        /// 0-based channel (inputs first, then outputs).
        channel: usize,
        /// Its largest absolute value.
        max: f64,
    },
    /// A parameter is out of range.
    #[error("invalid OKID parameter: {0}")]
    BadParameter(String),
}

/// Fits the observer model to the records and returns its Markov parameters.
pub fn identify(records: &[IoRecord<'_>], params: &OkidParams) -> Result<Markov, OkidError> {
    Ok(identify_and_system(records, params, 0)?.0)
}

/// [`identify`] and the first `count` system Markov parameters ([`Markov::system`]),
/// computed beside the fit's prediction errors and their whiteness (each on one thread:
/// the recursion is sequential, `O(count l)` small products). The same parameters as
/// [`Markov::system`] of the result.
pub fn identify_and_system(
    records: &[IoRecord<'_>],
    params: &OkidParams,
    count: usize,
) -> Result<(Markov, Vec<faer::Mat<f64>>), OkidError> {
    let (r, q) = check(records)?;
    let total: usize = records.iter().map(|rec| rec.outputs[0].len()).sum();
    let l = match params.observer_order {
        Some(0) => {
            return Err(OkidError::BadParameter(
                "observer order must be at least 1".into(),
            ))
        }
        Some(l) => l,
        None => default_observer_order(total, r, q, params.expected_order),
    };
    let unknowns = check_observer_order(l, r, q)?;
    // Equations at observer order k: the samples with k of history, or all of them from rest.
    let usable = |k: usize| -> usize {
        records
            .iter()
            .map(|rec| match params.initial_state {
                InitialState::Unknown => rec.outputs[0].len().saturating_sub(k),
                InitialState::Rest => rec.outputs[0].len(),
            })
            .sum()
    };
    let equations = usable(l);
    if equations < unknowns {
        // Largest k with usable(k) >= r + k (r + q): usable falls and the unknowns grow
        // with k, so the test holds up to some k and fails after it (bisection).
        let fits = |k: usize| usable(k) >= r + k * (r + q);
        let max_order = lti::search::largest_holding(1, l, fits).unwrap_or(0);
        return Err(OkidError::TooLittleData {
            equations,
            unknowns,
            observer_order: l,
            max_order,
        });
    }
    if params.initial_state == InitialState::Rest {
        // Zero history: each channel with l zeros in front, then the fit over k = l ..
        // N + l - 1 of the padded record is the fit over k = 0 .. N-1 of the record.
        let padded: Vec<Vec<Vec<f64>>> = records
            .iter()
            .map(|rec| {
                rec.inputs
                    .iter()
                    .chain(rec.outputs)
                    .map(|ch| {
                        let mut v = vec![0.0; l + ch.len()];
                        v[l..].copy_from_slice(ch);
                        v
                    })
                    .collect()
            })
            .collect();
        let slices: Vec<Vec<&[f64]>> = padded
            .iter()
            .map(|rec| rec.iter().map(Vec::as_slice).collect())
            .collect();
        let recs: Vec<IoRecord<'_>> = slices
            .iter()
            .map(|chs| IoRecord {
                inputs: &chs[..r],
                outputs: &chs[r..],
            })
            .collect();
        let unknown = OkidParams {
            observer_order: Some(l),
            initial_state: InitialState::Unknown,
            ..params.clone()
        };
        return identify_and_system(&recs, &unknown, count);
    }
    // A record no longer than the observer order holds no equation: leave it out here, so
    // that nothing below has to allow for it.
    let records: Vec<IoRecord<'_>> = records
        .iter()
        .filter(|rec| rec.outputs[0].len() > l)
        .copied()
        .collect();
    let fit = solve::fit(&records, r, q, l, params)?;
    Ok(Markov::from_fit(
        fit,
        r,
        q,
        l,
        params.whiteness_lags,
        &records,
        count,
    ))
}

fn check(records: &[IoRecord<'_>]) -> Result<(usize, usize), OkidError> {
    let first = records
        .first()
        .ok_or_else(|| OkidError::NoData("no records".into()))?;
    let (r, q) = (first.inputs.len(), first.outputs.len());
    if r == 0 || q == 0 {
        return Err(OkidError::NoData(format!(
            "{r} inputs and {q} outputs; OKID needs at least one of each"
        )));
    }
    for (k, rec) in records.iter().enumerate() {
        if rec.inputs.len() != r || rec.outputs.len() != q {
            return Err(OkidError::Shape {
                record: k,
                message: format!(
                    "{} inputs and {} outputs, the first record has {r} and {q}",
                    rec.inputs.len(),
                    rec.outputs.len()
                ),
            });
        }
        let len = rec.outputs[0].len();
        for (c, ch) in rec.inputs.iter().chain(rec.outputs).enumerate() {
            if ch.len() != len {
                return Err(OkidError::Shape {
                    record: k,
                    message: format!(
                        "channel {c} has {} samples, channel 0 of the outputs has {len}",
                        ch.len()
                    ),
                });
            }
            if let Some(s) = ch.iter().position(|v| !v.is_finite()) {
                return Err(OkidError::NonFinite {
                    record: k,
                    channel: c,
                    sample: s,
                });
            }
        }
    }
    // Sums of squares (the Gram matrix) must stay finite, with a margin of the unknowns.
    let total: usize = records.iter().map(|rec| rec.outputs[0].len()).sum();
    for c in 0..r + q {
        let max = records
            .iter()
            .flat_map(|rec| {
                let ch = if c < r {
                    rec.inputs[c]
                } else {
                    rec.outputs[c - r]
                };
                ch.iter()
            })
            .fold(0.0f64, |m, v| m.max(v.abs()));
        if !(max * max * (total as f64) * 1e6).is_finite() {
            return Err(OkidError::Scale { channel: c, max });
        }
    }
    let what = |v: f64| if v == 0.0 { "all zero" } else { "constant" };
    for j in 0..r {
        if let Some(v) = lti::constant_value(records.iter().map(|rec| rec.inputs[j])) {
            return Err(OkidError::DeadInput {
                input: j,
                what: what(v),
            });
        }
    }
    for j in 0..q {
        if let Some(v) = lti::constant_value(records.iter().map(|rec| rec.outputs[j])) {
            return Err(OkidError::DeadOutput {
                output: j,
                what: what(v),
            });
        }
    }
    Ok((r, q))
}

/// The fitted observer: `D` and `Ybar1_j`, `Ybar2_j` for `j = 1..l`.
#[derive(Debug, Clone)]
pub(crate) struct Fit {
    pub timings: lti::timing::Timings,
    pub d: Mat<f64>,
    pub ybar1: Vec<Mat<f64>>,
    pub ybar2: Vec<Mat<f64>>,
    pub solver: Solver,
    pub gram_condition: f64,
    pub rank: usize,
    pub equations: usize,
    /// `theta` (`q x m`), regressor order `[u(k); u(k-1); y(k-1); ...]`.
    pub theta: Mat<f64>,
    /// Per input `j`, `[G^-1]_jj` of the (unscaled) Gram matrix for the `u_j(k)` regressor
    /// (the pseudo-inverse's on the orthogonal path): `D`'s standard error is the
    /// prediction error's standard deviation times its square root.
    pub d_variance: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A channel of `n` samples that varies.
    fn moving(n: usize, phase: f64) -> Vec<f64> {
        (0..n).map(|k| (0.3 * k as f64 + phase).sin()).collect()
    }

    #[test]
    fn a_channel_that_never_varies_is_refused_and_numbered() {
        let n = 200;
        let (u0, u1, y0) = (moving(n, 0.0), moving(n, 1.0), moving(n, 2.0));
        let (zero, level) = (vec![0.0; n], vec![1.25; n]);
        let run = |inputs: &[&[f64]], outputs: &[&[f64]]| {
            check(&[IoRecord { inputs, outputs }]).map(|_| ())
        };
        assert!(run(&[&u0, &u1], &[&y0, &u1]).is_ok());
        assert!(matches!(
            run(&[&u0, &zero], &[&y0]),
            Err(OkidError::DeadInput {
                input: 1,
                what: "all zero"
            })
        ));
        assert!(matches!(
            run(&[&u0, &u1], &[&y0, &zero]),
            Err(OkidError::DeadOutput {
                output: 1,
                what: "all zero"
            })
        ));
        assert!(matches!(
            run(&[&u0], &[&level, &y0]),
            Err(OkidError::DeadOutput {
                output: 0,
                what: "constant"
            })
        ));
        // Constant in one record and moving in another is a channel that varies.
        let (a, b) = ([&u0[..]], [&y0[..]]);
        let (c, d) = ([&u1[..]], [&level[..]]);
        let both = [
            IoRecord {
                inputs: &a,
                outputs: &b,
            },
            IoRecord {
                inputs: &c,
                outputs: &d,
            },
        ];
        assert!(check(&both).is_ok());
    }
}
