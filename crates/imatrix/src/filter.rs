//! Residual filters: Eq. 20 (Eq. 28) evaluated on data.
//!
//! Both forms compute, for each actuator and each sample `k >= p`,
//!
//! $$e_i(k) = \sum_{c=1}^{q} \langle \alpha_c, y_c(k-p..k) \rangle
//!          + \langle \beta, \bar u_i(k-p..k) \rangle$$
//!
//! where `alpha_c[t] = a_(p-t)[c]` and `beta[t] = b_(p-t)` are the coefficients ordered oldest
//! sample first, so that each term is one inner product over a contiguous window. Each term
//! is summed left to right and the terms are added in channel order, the input term last:
//! the streaming form computes one sample's terms four at a time ([`dot_seq4`]), the block
//! and batch forms one term of many samples at a time ([`fir`], vectorized along the
//! samples, several times faster); the order of every addition is the same, so all forms
//! agree bit for bit. The streaming form keeps each channel's recent samples in a buffer of
//! `p + BLOCK` (the last `p` moved to its front when it is full): constant memory, constant
//! work and no allocation per sample. The batch form takes its windows straight from the
//! record's columns.

use crate::Equations;
use lti::kernel::{dot_seq, dot_seq4, fir};
use rayon::prelude::*;
use thiserror::Error;

/// Why a filter cannot run on the data given.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum FilterError {
    /// Wrong number of channels.
    #[error("{what}: {found} channels given, the detector has {expected}")]
    Channels {
        /// `outputs` or `inputs`.
        what: &'static str,
        /// Found.
        found: usize,
        /// Expected.
        expected: usize,
    },
    /// Channels of different lengths.
    #[error("channels have different lengths ({0} and {1} samples)")]
    Lengths(usize, usize),
    /// The detector's equations are inconsistent (see [`Equations::validate`]).
    #[error("the detector is invalid: {0}")]
    InvalidDetector(String),
    /// The record is shorter than one full history.
    #[error("the record has {found} samples; horizon p = {p} needs at least {} for one residual", .p + 1)]
    TooShort {
        /// Samples.
        found: usize,
        /// Horizon.
        p: usize,
    },
}

/// Coefficients laid out for the inner products, oldest sample first.
#[derive(Debug, Clone)]
struct Layout {
    /// Window length `p + 1`.
    len: usize,
    q: usize,
    r: usize,
    /// `alpha[(i * q + c) * len + t] = a_(p - t)[c]` of actuator `i`.
    alpha: Vec<f64>,
    /// `beta[i * len + t] = b_(p - t)` of actuator `i`.
    beta: Vec<f64>,
}

impl Layout {
    fn new(det: &Equations) -> Self {
        let (p, q, r) = (det.horizon, det.outputs.len(), det.actuators.len());
        let len = p + 1;
        let mut alpha = vec![0.0; r * q * len];
        let mut beta = vec![0.0; r * len];
        for (i, eq) in det.actuators.iter().enumerate() {
            for t in 0..len {
                for c in 0..q {
                    alpha[(i * q + c) * len + t] = eq.a[p - t][c];
                }
                beta[i * len + t] = eq.b[p - t];
            }
        }
        Self {
            len,
            q,
            r,
            alpha,
            beta,
        }
    }

    fn alpha(&self, i: usize, c: usize) -> &[f64] {
        let s = (i * self.q + c) * self.len;
        &self.alpha[s..s + self.len]
    }

    fn beta(&self, i: usize) -> &[f64] {
        &self.beta[i * self.len..(i + 1) * self.len]
    }

    /// Every actuator's residual and signature `s_i = sum_m b_m ubar_i(k - m)` (method.md
    /// section 8) of one sample from its windows (`window(ch)`: output `ch < q`, input
    /// `ch - q`): each term [`dot_seq`], four at a time, then `e_i = ((v_i1 + v_i2) + ...
    /// + v_iq) + s_i`, the order [`Layout::block`] keeps.
    fn sample<'w>(
        &self,
        window: impl Fn(usize) -> &'w [f64],
        terms: &mut [f64],
        out: &mut [f64],
        sig: &mut [f64],
    ) {
        let (q, r) = (self.q, self.r);
        // Term `i * (q + 1) + c`: output `c` (the input term at `c = q`) of actuator `i`.
        let coef = |k: usize| {
            let (i, c) = (k / (q + 1), k % (q + 1));
            if c < q {
                self.alpha(i, c)
            } else {
                self.beta(i)
            }
        };
        let data = |k: usize| {
            let (i, c) = (k / (q + 1), k % (q + 1));
            window(if c < q { c } else { q + i })
        };
        let n = r * (q + 1);
        let mut k = 0;
        while k + 4 <= n {
            let v = dot_seq4(
                [coef(k), coef(k + 1), coef(k + 2), coef(k + 3)],
                [data(k), data(k + 1), data(k + 2), data(k + 3)],
            );
            terms[k..k + 4].copy_from_slice(&v);
            k += 4;
        }
        for (k, v) in terms.iter_mut().enumerate().take(n).skip(k) {
            *v = dot_seq(coef(k), data(k));
        }
        for i in 0..r {
            let t = &terms[i * (q + 1)..(i + 1) * (q + 1)];
            let mut e = t[0];
            for v in &t[1..q] {
                e += v;
            }
            out[i] = e + t[q];
            sig[i] = t[q];
        }
    }

    /// The residuals and signatures of `e.len()` consecutive samples of actuator `i`, bit for
    /// bit those of [`Layout::sample`]: `x(ch)` holds `p` samples of history then the
    /// samples' own, `tmp` is scratch of the same length as `e` and `s`.
    fn block<'x>(
        &self,
        i: usize,
        x: impl Fn(usize) -> &'x [f64],
        e: &mut [f64],
        s: &mut [f64],
        tmp: &mut [f64],
    ) {
        fir(self.alpha(i, 0), x(0), e);
        for c in 1..self.q {
            fir(self.alpha(i, c), x(c), tmp);
            for (a, b) in e.iter_mut().zip(tmp.iter()) {
                *a += b;
            }
        }
        fir(self.beta(i), x(self.q + i), s);
        for (a, b) in e.iter_mut().zip(s.iter()) {
            *a += b;
        }
    }
}

/// The most samples [`ResidualFilter::extend`] takes at once.
pub const BLOCK: usize = 1024;

/// Streaming residual filter: push one sample of outputs and commanded inputs, get every
/// actuator's residual back once `p + 1` samples have been seen; or a block of samples at
/// once ([`ResidualFilter::extend`]), with the same bits.
#[derive(Debug, Clone)]
pub struct ResidualFilter {
    layout: Layout,
    /// `q` output histories then `r` input histories, each `cap` long, the newest sample of
    /// each at `end - 1`.
    history: Vec<f64>,
    cap: usize,
    end: usize,
    /// Samples pushed since the last reset, saturating at `p + 1`.
    seen: usize,
    out: Vec<f64>,
    sig: Vec<f64>,
    terms: Vec<f64>,
    /// [`ResidualFilter::extend`]'s results, actuator by actuator, and scratch.
    block_e: Vec<f64>,
    block_s: Vec<f64>,
    tmp: Vec<f64>,
}

impl ResidualFilter {
    /// A filter for the detector, with an empty history; an error if the detector's
    /// equations are inconsistent ([`Equations::validate`]).
    pub fn new(det: &Equations) -> Result<Self, FilterError> {
        det.validate().map_err(FilterError::InvalidDetector)?;
        let layout = Layout::new(det);
        let channels = layout.q + layout.r;
        let cap = layout.len - 1 + BLOCK;
        Ok(Self {
            history: vec![0.0; channels * cap],
            cap,
            end: 0,
            seen: 0,
            out: vec![0.0; layout.r],
            sig: vec![0.0; layout.r],
            terms: vec![0.0; layout.r * (layout.q + 1)],
            block_e: Vec::new(),
            block_s: Vec::new(),
            tmp: Vec::new(),
            layout,
        })
    }

    /// Filters on with other equations of the same shape (horizon, outputs, inputs): the
    /// history is kept, so the next sample's residual is the new equations' on the same
    /// data (how a monitor follows the structure's drift).
    pub fn set_equations(&mut self, det: &Equations) -> Result<(), FilterError> {
        det.validate().map_err(FilterError::InvalidDetector)?;
        let layout = Layout::new(det);
        if (layout.len, layout.q, layout.r) != (self.layout.len, self.layout.q, self.layout.r) {
            return Err(FilterError::InvalidDetector(format!(
                "equations of horizon {}, {} outputs and {} inputs for a filter of horizon {}, {} and {}",
                layout.len - 1,
                layout.q,
                layout.r,
                self.layout.len - 1,
                self.layout.q,
                self.layout.r
            )));
        }
        self.layout = layout;
        Ok(())
    }

    /// Forgets the history (the next `p` pushes return `None` again).
    pub fn reset(&mut self) {
        self.end = 0;
        self.seen = 0;
    }

    /// Whether every next sample has a full history (`p` samples seen since the last reset),
    /// so that [`ResidualFilter::extend`] can take a block.
    pub fn is_warm(&self) -> bool {
        self.seen + 1 >= self.layout.len
    }

    /// Makes room for `n` more samples, keeping the last `p`.
    fn room(&mut self, n: usize) {
        if self.end + n <= self.cap {
            return;
        }
        let keep = self.end.min(self.layout.len - 1);
        for ch in 0..self.layout.q + self.layout.r {
            let base = ch * self.cap;
            self.history
                .copy_within(base + self.end - keep..base + self.end, base);
        }
        self.end = keep;
    }

    /// Pushes one sample: `y` has one value per detector output, `u` one commanded value per
    /// detector input, both in the detector's channel order. Returns the residuals (one per
    /// actuator) of this sample once the history is full, `None` for the first `p` samples.
    ///
    /// # Panics
    /// If `y` or `u` has the wrong length (a programming error: check once, outside the loop).
    pub fn push(&mut self, y: &[f64], u: &[f64]) -> Option<&[f64]> {
        self.push_with_signatures(y, u).map(|(e, _)| e)
    }

    /// [`ResidualFilter::push`], returning the signatures `s_i(k)` (method.md section 8)
    /// beside the residuals.
    ///
    /// # Panics
    /// As [`ResidualFilter::push`].
    pub fn push_with_signatures(&mut self, y: &[f64], u: &[f64]) -> Option<(&[f64], &[f64])> {
        assert_eq!(
            y.len(),
            self.layout.q,
            "ResidualFilter::push: one value per output"
        );
        assert_eq!(
            u.len(),
            self.layout.r,
            "ResidualFilter::push: one value per input"
        );
        self.room(1);
        let (cap, end) = (self.cap, self.end);
        for (ch, v) in y.iter().chain(u).enumerate() {
            self.history[ch * cap + end] = *v;
        }
        self.end += 1;
        let len = self.layout.len;
        if self.seen < len {
            self.seen += 1;
            if self.seen < len {
                return None;
            }
        }
        let hist = &self.history;
        let end = self.end;
        let window = |ch: usize| &hist[ch * cap + end - len..ch * cap + end];
        self.layout
            .sample(window, &mut self.terms, &mut self.out, &mut self.sig);
        Some((&self.out, &self.sig))
    }

    /// Pushes `n` samples at once, bit for bit what `n` calls of
    /// [`ResidualFilter::push_with_signatures`] would give, several times faster (the
    /// samples are filtered together): `y` holds the `n` samples' outputs row by row (`n q`
    /// values), `u` their inputs (`n r`). Returns the residuals and the signatures, actuator
    /// by actuator (`[i * n + k]` for sample `k`). Only on a warm filter
    /// ([`ResidualFilter::is_warm`]) and for `1..=BLOCK` samples: otherwise `None`, and
    /// nothing is pushed.
    ///
    /// # Panics
    /// If `y` or `u` does not hold `n` rows.
    pub fn extend(&mut self, y: &[f64], u: &[f64]) -> Option<(&[f64], &[f64])> {
        let (q, r, len) = (self.layout.q, self.layout.r, self.layout.len);
        assert!(
            q > 0 && y.len() % q == 0 && u.len() * q == y.len() * r,
            "ResidualFilter::extend: whole rows of outputs and inputs"
        );
        let n = y.len() / q;
        if !self.is_warm() || n == 0 || n > BLOCK {
            return None;
        }
        self.room(n);
        let (cap, end) = (self.cap, self.end);
        for (k, (yr, ur)) in y.chunks_exact(q).zip(u.chunks_exact(r)).enumerate() {
            for (ch, v) in yr.iter().chain(ur).enumerate() {
                self.history[ch * cap + end + k] = *v;
            }
        }
        self.end += n;
        self.seen = len;
        self.block_e.resize(r * n, 0.0);
        self.block_s.resize(r * n, 0.0);
        self.tmp.resize(n, 0.0);
        let hist = &self.history;
        let from = end + 1 - len;
        let x = |ch: usize| &hist[ch * cap + from..ch * cap + end + n];
        for i in 0..r {
            self.layout.block(
                i,
                x,
                &mut self.block_e[i * n..(i + 1) * n],
                &mut self.block_s[i * n..(i + 1) * n],
                &mut self.tmp,
            );
            self.out[i] = self.block_e[i * n + n - 1];
            self.sig[i] = self.block_s[i * n + n - 1];
        }
        Some((&self.block_e, &self.block_s))
    }

    /// The signatures `s_i(k)` (method.md section 8) of the last sample that returned
    /// residuals: what a total failure of actuator `i` would add to its residual, the
    /// reference of the delivered-fraction estimate.
    pub fn signatures(&self) -> &[f64] {
        &self.sig
    }
}

/// The layout of a valid detector and the length of a record's channels (`outputs` may be
/// empty), checked: channel counts, equal lengths, one full history at least.
fn checked(
    det: &Equations,
    outputs: Option<&[&[f64]]>,
    inputs: &[&[f64]],
) -> Result<(Layout, usize), FilterError> {
    det.validate().map_err(FilterError::InvalidDetector)?;
    let layout = Layout::new(det);
    let outs = outputs.unwrap_or(&[]);
    if outputs.is_some() && outs.len() != layout.q {
        return Err(FilterError::Channels {
            what: "outputs",
            found: outs.len(),
            expected: layout.q,
        });
    }
    if inputs.len() != layout.r {
        return Err(FilterError::Channels {
            what: "inputs",
            found: inputs.len(),
            expected: layout.r,
        });
    }
    let n = outs.first().or(inputs.first()).map_or(0, |c| c.len());
    if let Some(bad) = outs.iter().chain(inputs).find(|c| c.len() != n) {
        return Err(FilterError::Lengths(n, bad.len()));
    }
    if n < layout.len {
        return Err(FilterError::TooShort {
            found: n,
            p: det.horizon,
        });
    }
    Ok((layout, n))
}

/// Residuals of a whole record: one vector per actuator, of `N - p` values, the first for
/// sample `p` (the first with a full history). `outputs` and `inputs` hold one slice per
/// detector channel, in the detector's order. Actuators run in parallel.
pub fn residuals(
    det: &Equations,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
) -> Result<Vec<Vec<f64>>, FilterError> {
    let (layout, n) = checked(det, Some(outputs), inputs)?;
    let len = layout.len;
    let q = layout.q;
    let one = |i: usize| -> Vec<f64> {
        let mut e = vec![0.0; n + 1 - len];
        let (mut s, mut tmp) = (vec![0.0; BLOCK], vec![0.0; BLOCK]);
        // In blocks, so that the partial sums stay in cache.
        for (b, chunk) in e.chunks_mut(BLOCK).enumerate() {
            let (from, m) = (b * BLOCK, chunk.len());
            let x = |ch: usize| {
                let col = if ch < q { outputs[ch] } else { inputs[ch - q] };
                &col[from..from + m + len - 1]
            };
            layout.block(i, x, chunk, &mut s[..m], &mut tmp[..m]);
        }
        e
    };
    Ok((0..layout.r).into_par_iter().map(one).collect())
}

/// The signatures `s_i(k) = sum_m b_m ubar_i(k - m)` of a whole record (method.md section
/// 8), aligned with [`residuals`]: one vector of `N - p` values per actuator, bit-identical to
/// [`ResidualFilter::signatures`].
pub fn signatures(det: &Equations, inputs: &[&[f64]]) -> Result<Vec<Vec<f64>>, FilterError> {
    let (layout, n) = checked(det, None, inputs)?;
    let len = layout.len;
    Ok((0..layout.r)
        .into_par_iter()
        .map(|i| {
            let mut s = vec![0.0; n + 1 - len];
            fir(layout.beta(i), inputs[i], &mut s);
            s
        })
        .collect())
}
