//! Residual filters: Eq. 20 (Eq. 28) evaluated on data.
//!
//! Both forms compute, for each actuator and each sample `k >= p`,
//!
//! $$e_i(k) = \sum_{c=1}^{q} \langle \alpha_c, y_c(k-p..k) \rangle
//!          + \langle \beta, \bar u_i(k-p..k) \rangle$$
//!
//! where `alpha_c[t] = a_(p-t)[c]` and `beta[t] = b_(p-t)` are the coefficients ordered oldest
//! sample first, so that each term is one inner product over a contiguous window. The
//! streaming form keeps each channel's last `p + 1` samples twice over in a buffer of
//! `2 (p + 1)`, so that the window is always contiguous: constant memory, constant work and
//! no allocation per sample. The batch form takes its windows straight from the record's
//! columns. Both call the same kernel on windows in the same order, so they agree bit for bit.

use crate::Detector;
use lti::kernel::dot;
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
    /// The detector's equations are inconsistent (see [`Detector::validate`]).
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
    fn new(det: &Detector) -> Self {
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

    /// Residual of actuator `i` from its windows (`y_window(c)` for output `c`), and its
    /// signature `s_i = sum_m b_m ubar_i(k - m)`, the input term (method.md section 8).
    #[inline]
    fn residual<'w>(
        &self,
        i: usize,
        y_window: impl Fn(usize) -> &'w [f64],
        u_window: &[f64],
    ) -> (f64, f64) {
        let mut e = 0.0;
        for c in 0..self.q {
            e += dot(self.alpha(i, c), y_window(c));
        }
        let s = dot(self.beta(i), u_window);
        (e + s, s)
    }
}

/// Streaming residual filter: push one sample of outputs and commanded inputs, get every
/// actuator's residual back once `p + 1` samples have been seen.
#[derive(Debug, Clone)]
pub struct ResidualFilter {
    layout: Layout,
    /// `q` output buffers then `r` input buffers, each `2 (p + 1)` long.
    history: Vec<f64>,
    /// Index (in `0..p+1`) of the next write.
    head: usize,
    /// Samples pushed, saturating at `p + 1`.
    seen: usize,
    out: Vec<f64>,
    sig: Vec<f64>,
}

impl ResidualFilter {
    /// A filter for the detector, with an empty history; an error if the detector's
    /// equations are inconsistent ([`Detector::validate`]).
    pub fn new(det: &Detector) -> Result<Self, FilterError> {
        det.validate().map_err(FilterError::InvalidDetector)?;
        let layout = Layout::new(det);
        let channels = layout.q + layout.r;
        Ok(Self {
            history: vec![0.0; channels * 2 * layout.len],
            head: 0,
            seen: 0,
            out: vec![0.0; layout.r],
            sig: vec![0.0; layout.r],
            layout,
        })
    }

    /// Forgets the history (the next `p` pushes return `None` again).
    pub fn reset(&mut self) {
        self.history.fill(0.0);
        self.head = 0;
        self.seen = 0;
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
        let l = &self.layout;
        assert_eq!(y.len(), l.q, "ResidualFilter::push: one value per output");
        assert_eq!(u.len(), l.r, "ResidualFilter::push: one value per input");
        let len = l.len;
        let h = self.head;
        for (ch, v) in y.iter().chain(u).enumerate() {
            let base = ch * 2 * len;
            self.history[base + h] = *v;
            self.history[base + h + len] = *v;
        }
        self.head = if h + 1 == len { 0 } else { h + 1 };
        if self.seen < len {
            self.seen += 1;
            if self.seen < len {
                return None;
            }
        }
        // The window of the last `len` samples, oldest first, is [h + 1, h + 1 + len).
        let start = h + 1;
        let hist = &self.history;
        let window = |ch: usize| {
            let base = ch * 2 * len + start;
            &hist[base..base + len]
        };
        for i in 0..l.r {
            (self.out[i], self.sig[i]) = l.residual(i, window, window(l.q + i));
        }
        Some((&self.out, &self.sig))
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
    det: &Detector,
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
    det: &Detector,
    outputs: &[&[f64]],
    inputs: &[&[f64]],
) -> Result<Vec<Vec<f64>>, FilterError> {
    let (layout, n) = checked(det, Some(outputs), inputs)?;
    let len = layout.len;
    let one = |i: usize| -> Vec<f64> {
        (0..=n - len)
            .map(|s| {
                layout
                    .residual(i, |c| &outputs[c][s..s + len], &inputs[i][s..s + len])
                    .0
            })
            .collect()
    };
    Ok((0..layout.r).into_par_iter().map(one).collect())
}

/// The signatures `s_i(k) = sum_m b_m ubar_i(k - m)` of a whole record (method.md section
/// 8), aligned with [`residuals`]: one vector of `N - p` values per actuator, bit-identical to
/// [`ResidualFilter::signatures`].
pub fn signatures(det: &Detector, inputs: &[&[f64]]) -> Result<Vec<Vec<f64>>, FilterError> {
    let (layout, n) = checked(det, None, inputs)?;
    let len = layout.len;
    Ok((0..layout.r)
        .into_par_iter()
        .map(|i| {
            (0..=n - len)
                .map(|s| dot(layout.beta(i), &inputs[i][s..s + len]))
                .collect()
        })
        .collect())
}
