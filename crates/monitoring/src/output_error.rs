//! The frequency scale from the model's output error (method.md section 9): the drift model
//! at scale `s`, simulated from rest on the recorded inputs, against the recorded outputs.
//!
//! The residuals of the detection equations are an equation error: each is a combination
//! of past outputs and inputs that vanishes for the model, so sensor noise enters it through
//! the output coefficients, whose size turns with the scale (the minimum-norm solution of
//! Eq. 9 follows the model). The residual energy's least is then where the detectors hear
//! the least noise as much as where the model fits, and sat 0.2-1.2% from the truth on the
//! truss at 150 and 100 Hz with 1.5% noise. The output error `y - y_s` of the model
//! simulated from rest holds the noise once, whatever the scale: its least is where the
//! model's response matches, to the 1e-4 scan on those records (an output-error fit is
//! consistent under output noise where an equation-error fit is not).
//!
//! [`search`] finds the scale over the first search's rows; [`OutputTrack`] runs the model
//! at the two grid scales around the tracked one, sample by sample, and gives the tracker
//! ([`crate::drift::Tracker`]) each output's error and its slope in the scale. Both fall
//! back to the residuals where the model does not reproduce the outputs from rest
//! ([`OUTPUT_FIT_MAX`]): an earthquake record whose outputs the inputs recorded explain
//! only in part.
use lti::drift::{DriftError, ModalForm, ModalSim};
use std::collections::VecDeque;

/// The largest output error, as a share of the outputs' energy (the mean over outputs), at
/// which the first search's scale and the tracking come from the output error; above it the
/// residuals' ([`crate::drift::estimate_scale`]). See [`OutputSearch::misfit`].
pub const OUTPUT_FIT_MAX: f64 = 0.25;

/// The first search's coarse scan, in grid steps, and its fine one around the coarse least.
pub const COARSE_STEPS: i64 = 2;
/// See [`COARSE_STEPS`]: the fine scan's spacing, as a fraction of the grid step.
pub const FINE_STEP: f64 = 0.5;

/// Blocks of the first search's rows whose own estimates give its standard error.
pub const BLOCKS: usize = 16;

/// The share of the slowest mode's response left when a new grid scale's model, replayed
/// from rest over the inputs kept, joins the tracking ([`OutputTrack`]).
pub const REPLAY_LEFT: f64 = 1e-4;

/// The most rows of inputs kept for that replay.
pub const REPLAY_MAX_ROWS: usize = 20_000;

/// What the first search found from the output error.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSearch {
    /// The scale of least output error.
    pub scale: f64,
    /// Its standard error: the spread of the blocks' own estimates over the square root of
    /// their count (infinite with fewer than three).
    pub se: f64,
    /// The output error at `scale` as a share of the outputs' energy, the mean over the
    /// outputs that carry any.
    pub misfit: f64,
    /// Per output, the output error's power per row at `scale` (the tracker's weights are
    /// its inverse).
    pub power: Vec<f64>,
    /// Per output, the output error's share of the output's energy at `scale`.
    pub share: Vec<f64>,
    /// The rows searched.
    pub rows: usize,
    /// Per block of [`BLOCKS`] of the rows, each output's least error over the scales
    /// scanned, as a power and a share (as `power` and `share`, over the block): a local
    /// change raises it in every block, an actuator fault over part of the rows in those only
    /// (at the scale the fault pulls the search to, the others' error rises too).
    pub blocks: Vec<(Vec<f64>, Vec<f64>)>,
}

impl OutputSearch {
    /// Whether the error is above `ratio` times the healthy level `healthy` in every block,
    /// on more than half of the outputs with a healthy level (each output's ratio the smaller
    /// of its power's and its share's, as in [`misfit_ratio`]). A local change of the
    /// structure reaches most sensors; a faulty sensor (dead, stuck, at the wrong gain from
    /// the first row) raises its own output's error alone, and the sensor checks are its
    /// verdict.
    pub fn above_in_every_block(&self, healthy: &HealthyMisfit, ratio: f64) -> bool {
        !self.blocks.is_empty()
            && self
                .blocks
                .iter()
                .all(|(power, share)| most_outputs_above(power, share, healthy, ratio))
    }
}

/// The model `form` at scale `s` simulated from rest on `ins`, and each output's error
/// energy against `outs` (non-finite rows skipped; infinite where the simulation diverges,
/// an unstable pole, never NaN).
fn errors(
    form: &ModalForm,
    s: f64,
    outs: &[&[f64]],
    ins: &[&[f64]],
) -> Result<Vec<f64>, DriftError> {
    let sim = form.scaled_form(s)?.simulate(ins);
    Ok(sim
        .iter()
        .zip(outs)
        .map(|(m, y)| {
            m.iter()
                .zip(*y)
                .filter(|(_, y)| y.is_finite())
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
        })
        .map(|e| if e.is_nan() { f64::INFINITY } else { e })
        .collect())
}

/// Per block of `block` rows, each output's error energy at `sim` against `outs` (non-finite
/// rows skipped, NaN as infinite).
fn block_errors(sim: &[Vec<f64>], outs: &[&[f64]], block: usize) -> Vec<Vec<f64>> {
    let rows = outs.first().map_or(0, |y| y.len());
    (0..rows.div_ceil(block))
        .map(|b| {
            let range = b * block..((b + 1) * block).min(rows);
            sim.iter()
                .zip(outs)
                .map(|(m, y)| {
                    let e: f64 = range
                        .clone()
                        .filter(|&k| y[k].is_finite())
                        .map(|k| (m[k] - y[k]) * (m[k] - y[k]))
                        .sum();
                    if e.is_nan() {
                        f64::INFINITY
                    } else {
                        e
                    }
                })
                .collect()
        })
        .collect()
}

/// The mean over the outputs with energy of their error energy over it.
fn share(err: &[f64], energy: &[f64]) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (e, y) in err.iter().zip(energy) {
        if *y > 0.0 {
            sum += e / y;
            n += 1;
        }
    }
    if n == 0 {
        f64::INFINITY
    } else {
        sum / n as f64
    }
}

/// The scale of least output error over `outs`, `ins` (the first search's rows, one slice
/// per output and per input), within `1 +- jmax step`: a scan every [`COARSE_STEPS`] grid
/// steps, a finer one ([`FINE_STEP`]) either side of its least, the parabola through the
/// least and its neighbours, and two Gauss-Newton steps from there with the slopes of the
/// models a grid step either side. Every scale is simulated on its own (in parallel, the
/// same bits with any number of threads).
pub fn search(
    form: &ModalForm,
    outs: &[&[f64]],
    ins: &[&[f64]],
    jmax: i64,
    step: f64,
) -> Result<OutputSearch, DriftError> {
    use rayon::prelude::*;
    let energy: Vec<f64> = outs
        .iter()
        .map(|y| y.iter().filter(|v| v.is_finite()).map(|v| v * v).sum())
        .collect();
    let lim = jmax as f64 * step;
    let (lo, hi) = (1.0 - lim, 1.0 + lim);
    let rows = ins.first().map_or(0, |u| u.len());
    let block = rows.div_ceil(BLOCKS).max(1);
    // Each scale's share and its error energy per block and output.
    type Scanned = (f64, f64, Vec<Vec<f64>>);
    let scan = |scales: Vec<f64>| -> Result<Vec<Scanned>, DriftError> {
        scales
            .into_par_iter()
            .map(|s| {
                let sim = form.scaled_form(s)?.simulate(ins);
                let blocks = block_errors(&sim, outs, block);
                let total: Vec<f64> = (0..outs.len())
                    .map(|o| blocks.iter().map(|b| b[o]).sum())
                    .collect();
                Ok((s, share(&total, &energy), blocks))
            })
            .collect()
    };
    let least = |v: &[Scanned]| -> usize {
        (0..v.len())
            .min_by(|&a, &b| v[a].1.total_cmp(&v[b].1))
            .unwrap_or(0)
    };
    let coarse_n = (jmax / COARSE_STEPS).max(1);
    let coarse = scan(
        (-coarse_n..=coarse_n)
            .map(|k| (1.0 + (k * COARSE_STEPS) as f64 * step).clamp(lo, hi))
            .collect(),
    )?;
    let best = coarse[least(&coarse)].0;
    let fine_h = FINE_STEP * step;
    let reach = (COARSE_STEPS as f64 * step / fine_h).round() as i64;
    let fine = scan(
        (-reach..=reach)
            .map(|k| best + k as f64 * fine_h)
            .filter(|s| *s >= lo - 1e-12 && *s <= hi + 1e-12)
            .collect(),
    )?;
    let i = least(&fine);
    let mut scale = fine[i].0;
    if i > 0 && i + 1 < fine.len() {
        let (a, b, c) = (fine[i - 1].1, fine[i].1, fine[i + 1].1);
        let curv = a - 2.0 * b + c;
        if curv > 0.0 && a.is_finite() && c.is_finite() {
            scale += (0.5 * (a - c) / curv).clamp(-1.0, 1.0) * fine_h;
        }
    }
    // Gauss-Newton with the slopes of the models a grid step either side, each output
    // weighted by its energy (the share above).
    let weight: Vec<f64> = energy
        .iter()
        .map(|y| if *y > 0.0 { 1.0 / y } else { 0.0 })
        .collect();
    let mut se = f64::INFINITY;
    for _ in 0..2 {
        let sims: Vec<Vec<Vec<f64>>> = [scale, scale - step, scale + step]
            .into_par_iter()
            .map(|s| Ok(form.scaled_form(s)?.simulate(ins)))
            .collect::<Result<_, DriftError>>()?;
        let (at, below, above) = (&sims[0], &sims[1], &sims[2]);
        let nb = rows.div_ceil(block);
        let mut sums = vec![(0.0, 0.0); nb];
        for (o, y) in outs.iter().enumerate() {
            for (k, v) in y.iter().enumerate() {
                if !v.is_finite() {
                    continue;
                }
                let e = v - at[o][k];
                let d = -(above[o][k] - below[o][k]) / (2.0 * step);
                let s = &mut sums[k / block];
                s.0 += weight[o] * e * d;
                s.1 += weight[o] * d * d;
            }
        }
        let (ed, dd) = sums
            .iter()
            .fold((0.0, 0.0), |(a, b), (c, d)| (a + c, b + d));
        // A model whose simulation from rest diverges (an unstable pole: the error is not
        // finite at any scale) has no step; its misfit below is infinite.
        if !(ed.is_finite() && dd.is_finite() && dd > 0.0) {
            break;
        }
        let own: Vec<f64> = sums
            .iter()
            .filter(|s| s.1 > 0.0)
            .map(|s| scale - s.0 / s.1)
            .collect();
        let gn = (scale - ed / dd)
            .clamp(scale - step, scale + step)
            .clamp(lo, hi);
        se = if own.len() >= 3 {
            let n = own.len() as f64;
            let mean = own.iter().sum::<f64>() / n;
            let var = own.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
            (var / n).sqrt()
        } else {
            f64::INFINITY
        };
        scale = gn;
    }
    let err = errors(form, scale, outs, ins)?;
    // Per block and output the least error over the scales scanned, as a power and a share.
    let nb = rows.div_ceil(block);
    let blocks = (0..nb)
        .map(|b| {
            let range = b * block..((b + 1) * block).min(rows);
            let (mut power, mut share) = (Vec::new(), Vec::new());
            for (o, y) in outs.iter().enumerate() {
                let least = coarse
                    .iter()
                    .chain(&fine)
                    .map(|(_, _, e)| e[b][o])
                    .fold(f64::INFINITY, f64::min);
                let finite = range.clone().filter(|&k| y[k].is_finite());
                let n = finite.clone().count();
                let en: f64 = finite.map(|k| y[k] * y[k]).sum();
                power.push(least / n.max(1) as f64);
                share.push(if en > 0.0 { least / en } else { 0.0 });
            }
            (power, share)
        })
        .collect();
    let power = err
        .iter()
        .zip(outs)
        .map(|(e, y)| e / y.iter().filter(|v| v.is_finite()).count().max(1) as f64)
        .collect();
    Ok(OutputSearch {
        scale,
        se,
        misfit: share(&err, &energy),
        share: err
            .iter()
            .zip(&energy)
            .map(|(e, y)| if *y > 0.0 { e / y } else { 0.0 })
            .collect(),
        power,
        rows,
        blocks,
    })
}

/// The rows of inputs a new grid scale's model is replayed over: until the slowest pole's
/// response has fallen to [`REPLAY_LEFT`], at most [`REPLAY_MAX_ROWS`].
pub fn replay_rows(form: &ModalForm) -> usize {
    decay_rows(form, REPLAY_LEFT)
}

/// The share of the slowest mode's response left when the fits take the model's output
/// error again after an alarm ([`settle_rows`]).
pub const SETTLE_LEFT: f64 = 1e-2;

/// The rows after an actuator or sensor alarm during which the output error is not fitted
/// (the tracker's sums and the misfit's window take none): the model, run from rest on the
/// commanded inputs, carries what the failed actuator did not deliver until the slowest mode
/// has rung down to [`SETTLE_LEFT`] (at most [`REPLAY_MAX_ROWS`]). On the Section III system
/// (0.35 Hz) a 50% loss over 100-140 s left a window error 10-250 times the healthy one over
/// 144-160 s, and a `change` with it.
pub fn settle_rows(form: &ModalForm) -> usize {
    decay_rows(form, SETTLE_LEFT)
}

/// The rows until the slowest stable pole's response has fallen to `left` (1 without one),
/// at most [`REPLAY_MAX_ROWS`].
fn decay_rows(form: &ModalForm, left: f64) -> usize {
    let slowest = form
        .poles
        .iter()
        .map(|p| p[0].hypot(p[1]))
        .filter(|m| *m < 1.0)
        .fold(0.0f64, f64::max);
    if slowest <= 0.0 {
        return 1;
    }
    let rows = left.ln() / slowest.ln();
    if rows.is_finite() {
        (rows.ceil() as usize).clamp(1, REPLAY_MAX_ROWS)
    } else {
        REPLAY_MAX_ROWS
    }
}

/// The model at the two grid scales around the tracked one, run sample by sample: each
/// output's error at the scale (interpolated between them) and its slope in the scale.
#[derive(Debug, Clone)]
pub struct OutputTrack {
    form: ModalForm,
    step: f64,
    jmax: i64,
    /// The lower grid index and the models at it and the next.
    at: Option<(i64, [ModalSim; 2])>,
    /// The latest inputs, row by row, for a new grid scale's replay.
    /// Row after row, `keep` rows of `r` values at most: the oldest dropped from the front.
    history: VecDeque<f64>,
    keep: usize,
    ylo: Vec<f64>,
    yhi: Vec<f64>,
    e: Vec<f64>,
    d: Vec<f64>,
}

impl OutputTrack {
    /// The form it simulates.
    pub fn form(&self) -> &ModalForm {
        &self.form
    }

    /// The tracking of `form` on the grid `1 + j step`, `|j| <= jmax`.
    pub fn new(form: ModalForm, step: f64, jmax: i64) -> Self {
        let (q, r) = (form.c.nrows(), form.b.ncols());
        let keep = replay_rows(&form);
        Self {
            form,
            step,
            jmax,
            at: None,
            history: VecDeque::with_capacity(keep * r),
            keep,
            ylo: vec![0.0; q],
            yhi: vec![0.0; q],
            e: vec![0.0; q],
            d: vec![0.0; q],
        }
    }

    /// Keeps the row's inputs for a replay (every row, from the first, before
    /// [`OutputTrack::push`] starts).
    pub fn keep(&mut self, u: &[f64]) {
        if self.history.len() >= self.keep * u.len() {
            self.history.drain(..u.len());
        }
        self.history.extend(u);
    }

    /// The model at grid index `j`, replayed from rest over the inputs kept.
    fn replayed(&self, j: i64) -> Result<ModalSim, DriftError> {
        let s = 1.0 + j as f64 * self.step;
        let mut sim = self.form.scaled_form(s)?.simulator();
        let mut y = vec![0.0; self.form.c.nrows()];
        let r = self.form.b.ncols();
        if r > 0 {
            let rows: Vec<f64> = self.history.iter().copied().collect();
            for u in rows.chunks_exact(r) {
                sim.step(u, &mut y);
            }
        }
        Ok(sim)
    }

    /// Makes the models those around `scale`, replaying a new one's (the inputs of every
    /// row so far must have been kept).
    pub fn follow(&mut self, scale: f64) -> Result<(), DriftError> {
        let j = (((scale - 1.0) / self.step).floor() as i64).clamp(-self.jmax, self.jmax - 1);
        if self.at.as_ref().is_some_and(|(l, _)| *l == j) {
            return Ok(());
        }
        let mut old: Vec<(i64, ModalSim)> = match self.at.take() {
            Some((l, [a, b])) => vec![(l, a), (l + 1, b)],
            None => Vec::new(),
        };
        let mut take = |k: i64| match old.iter().position(|(i, _)| *i == k) {
            Some(p) => Ok(old.swap_remove(p).1),
            None => self.replayed(k),
        };
        let pair = [take(j)?, take(j + 1)?];
        self.at = Some((j, pair));
        Ok(())
    }

    /// One row after [`OutputTrack::follow`]: keeps its inputs, advances the models and
    /// returns each output's error at `scale` and its slope `de/ds` (both 0 for an output
    /// that is not finite).
    pub fn push(&mut self, scale: f64, y: &[f64], u: &[f64]) -> (&[f64], &[f64]) {
        self.keep(u);
        let Some((j, [lo, hi])) = self.at.as_mut() else {
            self.e.fill(0.0);
            self.d.fill(0.0);
            return (&self.e, &self.d);
        };
        let j = *j;
        lo.step(u, &mut self.ylo);
        hi.step(u, &mut self.yhi);
        let w = ((scale - (1.0 + j as f64 * self.step)) / self.step).clamp(0.0, 1.0);
        let models = self.ylo.iter().zip(&self.yhi);
        for (((e, d), y), (a, b)) in self.e.iter_mut().zip(&mut self.d).zip(y).zip(models) {
            if y.is_finite() {
                *e = y - (a + w * (b - a));
                *d = -(b - a) / self.step;
            } else {
                *e = 0.0;
                *d = 0.0;
            }
        }
        (&self.e, &self.d)
    }
}

/// The misfit's ratio to its healthy level ([`misfit_ratio`]) up to which the first search
/// takes the output error's scale without weighing the detectors' contrast there against the
/// residuals' least: the model at that scale reproduces the rows as well as it did the healthy
/// records, so the structure is the family's, and where the residuals' least is elsewhere it
/// leans toward the scales whose detectors hear the least sensor noise. Over 210 truss records
/// (five noise levels and bands, seven sensor sets, design's detectors) the drifted and
/// healthy ones (0.985-1.012) read 0.56-1.01, those with member 53 at 70% 8.4-493; a
/// three-sensor detector (a1, a2, a3 at 1% noise and 100 Hz) on the truss 1.2% stiffer read
/// 0.76, and weighed by contrast it was tracked at the residuals' 1.0139 (the contrast at
/// the true 1.012 more than 10% lower), with a `change` beside the `drift`.
pub const MISFIT_HOLDS: f64 = 2.0;

/// The misfit's ratio to its healthy level above which a structure alarm of kind `change`
/// comes on ([`misfit_ratio`]), and below which it goes off again ([`MISFIT_CLEAR`]).
pub const MISFIT_CHANGE: f64 = 10.0;
/// See [`MISFIT_CHANGE`].
pub const MISFIT_CLEAR: f64 = 4.0;

/// The share of an actuator's residual energy its signature must explain (with its delivered
/// fraction's interval off 1) for a misfit to be that actuator's, not the structure's: no
/// `change` comes on then.
pub const ACTUATOR_EXPLAINS: f64 = 0.5;

/// The healthy level of the model's output error the calibration learnt, per output: the
/// largest window power (per row) and share of the output's power over the healthy records'
/// updates (from the first search's end).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HealthyMisfit {
    /// Per output, the error's power per row.
    pub power: Vec<f64>,
    /// Per output, the error's share of the output's power.
    pub share: Vec<f64>,
}

impl HealthyMisfit {
    /// The elementwise largest of the two (`None` where the outputs differ in number).
    pub fn max(&self, other: &Self) -> Option<Self> {
        let n = self.power.len();
        if other.power.len() != n || self.share.len() != n || other.share.len() != n {
            return None;
        }
        let m = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x.max(*y)).collect();
        Some(Self {
            power: m(&self.power, &other.power),
            share: m(&self.share, &other.share),
        })
    }
}

/// How far the output error of a window lies above its healthy level: the mean over the
/// outputs of the smaller of its power's and its share's ratios to theirs. Sensor noise is a
/// power (the share rises when the excitation is weaker), the model's error a share (its
/// power rises when it is stronger); a local change raises both. `None` without an output
/// whose healthy levels are positive.
pub fn misfit_ratio(power: &[f64], share: &[f64], healthy: &HealthyMisfit) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for r in output_ratios(power, share, healthy) {
        sum += r;
        n += 1;
    }
    (n > 0).then(|| sum / n as f64)
}

/// Whether more than half of the outputs (those [`output_ratios`] counts) have an error above
/// `ratio` times their healthy level: the structure's doing, where a sensor stuck, dead or at
/// the wrong gain raises its own output's error alone.
pub fn most_outputs_above(
    power: &[f64],
    share: &[f64],
    healthy: &HealthyMisfit,
    ratio: f64,
) -> bool {
    let (mut far, mut n) = (0usize, 0usize);
    for r in output_ratios(power, share, healthy) {
        n += 1;
        far += usize::from(r > ratio);
    }
    n > 0 && 2 * far > n
}

/// Per output, whether its error alone is far above its healthy level: above `ratio` times
/// it ([`output_ratios`]) while most outputs' are not ([`most_outputs_above`]), the mark of
/// a sensor stuck, dead or at the wrong gain. `false` for an output without positive healthy
/// levels.
pub fn lone_outputs_above(
    power: &[f64],
    share: &[f64],
    healthy: &HealthyMisfit,
    ratio: f64,
) -> Vec<bool> {
    let most = most_outputs_above(power, share, healthy, ratio);
    power
        .iter()
        .zip(share)
        .zip(&healthy.power)
        .zip(&healthy.share)
        .map(|(((p, s), hp), hs)| {
            !most && output_ratio(*p, *s, *hp, *hs).is_some_and(|r| r > ratio)
        })
        .collect()
}

/// Per output whose healthy levels are positive (and its own finite), the smaller of its
/// power's and its share's ratios to them.
fn output_ratios<'a>(
    power: &'a [f64],
    share: &'a [f64],
    healthy: &'a HealthyMisfit,
) -> impl Iterator<Item = f64> + 'a {
    power
        .iter()
        .zip(share)
        .zip(&healthy.power)
        .zip(&healthy.share)
        .filter_map(|(((p, s), hp), hs)| output_ratio(*p, *s, *hp, *hs))
}

/// The smaller of an output's error power's and share's ratios to their healthy levels, where
/// those are positive and its own finite.
fn output_ratio(power: f64, share: f64, healthy_power: f64, healthy_share: f64) -> Option<f64> {
    (healthy_power > 0.0 && healthy_share > 0.0 && power.is_finite() && share.is_finite())
        .then(|| (power / healthy_power).min(share / healthy_share))
}

/// Per output, the error power per row and share of the output's energy, from sums of
/// squares over `rows` rows.
fn levels(e: &[f64], y: &[f64], rows: f64) -> (Vec<f64>, Vec<f64>) {
    let rows = rows.max(f64::MIN_POSITIVE);
    let power = e.iter().map(|e| e / rows).collect();
    let share = e
        .iter()
        .zip(y)
        .map(|(e, y)| if *y > 0.0 { e / y } else { 0.0 })
        .collect();
    (power, share)
}

/// Each output's error energy and energy over an exponentially weighted window, as the
/// tracker's ([`crate::drift::DriftOptions::window`]), folded in at each update.
#[derive(Debug, Clone)]
pub struct Misfit {
    forget: f64,
    block: (Vec<f64>, Vec<f64>, f64),
    window: (Vec<f64>, Vec<f64>, f64),
    /// The last update's own power and share, per output.
    last: (Vec<f64>, Vec<f64>),
    /// The largest window power and share of each output so far.
    peak: Option<HealthyMisfit>,
}

impl Misfit {
    /// For `q` outputs, each update forgetting the window by `forget`; the window starts
    /// with the first search's rows: `rows` of them, each output's error `power` per row and
    /// its `share` of the output's.
    pub fn new(forget: f64, power: &[f64], share: &[f64], rows: usize) -> Self {
        let q = power.len();
        let rows_f = rows as f64;
        let e: Vec<f64> = power.iter().map(|p| p * rows_f).collect();
        let y = e
            .iter()
            .zip(share)
            .map(|(e, s)| if *s > 0.0 { e / s } else { 0.0 })
            .collect();
        let mut out = Self {
            forget,
            block: (vec![0.0; q], vec![0.0; q], 0.0),
            last: (power.to_vec(), share.to_vec()),
            window: (e, y, rows_f),
            peak: None,
        };
        out.note_peak();
        out
    }

    /// One row's output errors `e` and outputs `y` (an output that is not finite left out).
    pub fn add(&mut self, e: &[f64], y: &[f64]) {
        for ((be, by), (e, y)) in self
            .block
            .0
            .iter_mut()
            .zip(&mut self.block.1)
            .zip(e.iter().zip(y))
        {
            if y.is_finite() {
                *be += e * e;
                *by += y * y;
            }
        }
        self.block.2 += 1.0;
    }

    /// Folds the rows added since the last update into the window; `false` (and nothing
    /// changes) when there were none.
    pub fn update(&mut self) -> bool {
        if self.block.2 == 0.0 {
            return false;
        }
        let f = self.forget;
        let (be, by, br) = &mut self.block;
        self.last = levels(be, by, *br);
        for (w, b) in self.window.0.iter_mut().zip(be.iter_mut()) {
            *w = f * *w + std::mem::take(b);
        }
        for (w, b) in self.window.1.iter_mut().zip(by.iter_mut()) {
            *w = f * *w + std::mem::take(b);
        }
        self.window.2 = f * self.window.2 + std::mem::take(br);
        self.note_peak();
        true
    }

    /// The window's error power per row and share, per output.
    pub fn levels(&self) -> (Vec<f64>, Vec<f64>) {
        levels(&self.window.0, &self.window.1, self.window.2)
    }

    /// The last update's own error power per row and share, per output (what the window
    /// forgets slowly: a `change` ends on it).
    pub fn last_levels(&self) -> (&[f64], &[f64]) {
        (&self.last.0, &self.last.1)
    }

    /// Empties the window and the rows since the last update (the peak stays).
    pub fn clear(&mut self) {
        for v in [
            &mut self.block.0,
            &mut self.block.1,
            &mut self.window.0,
            &mut self.window.1,
        ] {
            v.fill(0.0);
        }
        self.block.2 = 0.0;
        self.window.2 = 0.0;
    }

    /// The largest window levels so far (the first search's included).
    pub fn peak(&self) -> Option<&HealthyMisfit> {
        self.peak.as_ref()
    }

    fn note_peak(&mut self) {
        let (power, share) = self.levels();
        let now = HealthyMisfit { power, share };
        self.peak = Some(match &self.peak {
            Some(p) => p.max(&now).unwrap_or(now),
            None => now,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lti::drift::OutputKind;
    use lti::Mat;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Two modes (3 Hz and 11 Hz, 2% damping) at 100 Hz, two inputs, three acceleration
    /// outputs, in modal form.
    fn form() -> ModalForm {
        let dt = 0.01;
        let poles = [3.0f64, 11.0]
            .iter()
            .map(|f| {
                let (w, z) = (2.0 * std::f64::consts::PI * f, 0.02);
                let r = (-z * w * dt).exp();
                let th = w * (1.0 - z * z).sqrt() * dt;
                [r * th.cos(), r * th.sin()]
            })
            .collect();
        let b = Mat::from_fn(4, 2, |i, j| [0.3, -0.2, 0.5, 0.1][i] * (1.0 + j as f64));
        let c = Mat::from_fn(3, 4, |i, j| ((i * 4 + j) as f64 * 0.7).sin());
        let d = Mat::from_fn(3, 2, |i, j| 0.01 * (i + j) as f64);
        ModalForm {
            dt,
            inputs: vec!["u1".into(), "u2".into()],
            outputs: vec!["y1".into(), "y2".into(), "y3".into()],
            poles,
            b,
            c,
            d,
            measure: OutputKind::Acceleration,
        }
    }

    /// The structure at `truth` driven by white inputs, with white sensor noise of `noise`
    /// times each output's RMS: (outputs, inputs).
    fn record(truth: f64, rows: usize, noise: f64, seed: u64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = Normal::new(0.0, 1.0).unwrap();
        let u: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..rows).map(|_| n.sample(&mut rng)).collect())
            .collect();
        let us: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        let mut y = form().scaled_form(truth).unwrap().simulate(&us);
        for ch in &mut y {
            let rms = (ch.iter().map(|v| v * v).sum::<f64>() / rows as f64).sqrt();
            for v in ch.iter_mut() {
                *v += noise * rms * n.sample(&mut rng);
            }
        }
        (y, u)
    }

    fn slices(v: &[Vec<f64>]) -> Vec<&[f64]> {
        v.iter().map(Vec::as_slice).collect()
    }

    #[test]
    fn the_search_finds_the_scale_under_sensor_noise() {
        for (k, truth) in [0.962, 0.9987, 1.0, 1.0234, 1.049].into_iter().enumerate() {
            let (y, u) = record(truth, 3000, 0.05, 10 + k as u64);
            let got = search(&form(), &slices(&y), &slices(&u), 50, 0.001).unwrap();
            assert!((got.scale - truth).abs() < 2e-4, "{truth}: {got:?}");
            // The noise is all that is left: 0.05^2 of each output's energy, about.
            assert!(got.misfit > 1e-3 && got.misfit < 5e-3, "{truth}: {got:?}");
            assert!(got.se > 0.0 && got.se < 5e-4, "{truth}: {got:?}");
            assert!(
                (got.scale - truth).abs() < 5.0 * got.se + 2e-5,
                "{truth}: {got:?}"
            );
        }
    }

    /// A model with a pole outside the unit circle (an identified model's spurious mode:
    /// 25 of design's 344-state a1, a2, a3 truss model, |lambda| up to 1.11) diverges from
    /// rest: on 3000 rows its error overflows at every scale (|lambda| 1.3 here), and the
    /// search gives an infinite misfit, never a NaN scale (it stepped to NaN and failed the
    /// calibration: "frequency scale NaN is not a positive number"); short of overflowing
    /// (1.1), a misfit far above the bar. (The monitor searches the model's stable part,
    /// `ModalForm::stable`; this is the search's own guard.)
    #[test]
    fn a_model_that_diverges_from_rest_has_an_infinite_misfit() {
        let (y, u) = record(1.0, 3000, 0.01, 5);
        for (mag, overflows) in [(1.3, true), (1.1, false)] {
            let mut f = form();
            let [re, im] = f.poles[1];
            let grow = mag / re.hypot(im);
            f.poles[1] = [re * grow, im * grow];
            let got = search(&f, &slices(&y), &slices(&u), 50, 0.001).unwrap();
            assert!(
                got.scale.is_finite() && (got.scale - 1.0).abs() <= 0.05 + 1e-12,
                "{got:?}"
            );
            assert_eq!(got.misfit.is_infinite(), overflows, "{mag}: {got:?}");
            assert!(got.misfit > 1e100, "{mag}: {got:?}");
        }
    }

    #[test]
    fn outputs_the_model_cannot_reproduce_leave_a_large_misfit() {
        // Outputs of another structure's inputs: the misfit is the outputs' whole energy.
        let (y, _) = record(1.0, 2000, 0.0, 3);
        let (_, u) = record(1.0, 2000, 0.0, 4);
        let got = search(&form(), &slices(&y), &slices(&u), 50, 0.001).unwrap();
        assert!(got.misfit > OUTPUT_FIT_MAX, "{got:?}");
    }

    #[test]
    fn the_track_gives_the_error_and_its_slope_and_replays_a_new_scale() {
        let truth = 0.9934;
        let (y, u) = record(truth, 4000, 0.0, 5);
        let f = form();
        let mut track = OutputTrack::new(f.clone(), 0.001, 50);
        // Every row before the tracking starts is kept, as the monitor keeps them.
        for (a, b) in u[0].iter().zip(&u[1]).take(1000) {
            track.keep(&[*a, *b]);
        }
        // Start far off, move to the truth's interval after 1000 more rows: the models of the
        // new interval are replayed over the inputs kept.
        track.follow(1.02).unwrap();
        let (mut ed, mut dd) = (0.0, 0.0);
        for k in 1000..4000 {
            if k == 2000 {
                track.follow(0.9935).unwrap();
            }
            let s = if k < 2000 { 1.02 } else { 0.9935 };
            let yk = [y[0][k], y[1][k], y[2][k]];
            let (e, d) = track.push(s, &yk, &[u[0][k], u[1][k]]);
            if k >= 2000 {
                for (e, d) in e.iter().zip(d) {
                    ed += e * d;
                    dd += d * d;
                }
            }
        }
        // One Gauss-Newton step from 0.9935 lands on the truth (noise-free outputs).
        let gn = 0.9935 - ed / dd;
        assert!((gn - truth).abs() < 2e-5, "{gn}");
        // The replayed models are those run from rest: at a grid scale (w = 0), the error
        // is the record less the model simulated from the start at that scale.
        let mut again = OutputTrack::new(f.clone(), 0.001, 50);
        for (a, b) in u[0].iter().zip(&u[1]).take(3000) {
            again.keep(&[*a, *b]);
        }
        again.follow(0.995).unwrap();
        let us = slices(&u);
        let whole = f.scaled_form(0.995).unwrap().simulate(&us);
        let rms = (whole[0].iter().map(|v| v * v).sum::<f64>() / 4000.0).sqrt();
        for k in 3000..3100 {
            let yk = [y[0][k], y[1][k], y[2][k]];
            let (e, _) = again.push(0.995, &yk, &[u[0][k], u[1][k]]);
            let want = y[0][k] - whole[0][k];
            assert!((e[0] - want).abs() < 1e-3 * rms, "{k}: {} for {want}", e[0]);
        }
    }

    #[test]
    fn replay_covers_the_slowest_modes_decay() {
        let f = form();
        let rows = replay_rows(&f);
        let slowest = f.poles[0][0].hypot(f.poles[0][1]);
        assert!(slowest.powi(rows as i32) <= REPLAY_LEFT * 1.0001);
        assert!(slowest.powi(rows as i32 - 1) > REPLAY_LEFT);
    }

    /// A structure changed beyond the family (the 11 Hz mode 8% lower, the 3 Hz one not)
    /// raises the error in every block of the rows on every output; an actuator's total
    /// failure over the first half raises it there only, and a sensor at the wrong gain on
    /// its own output only, however far the whole rows' error lies above the healthy level.
    #[test]
    fn a_change_raises_the_error_in_every_block_a_fault_in_some() {
        let (y, u) = record(1.0, 3200, 0.02, 7);
        let healthy = search(&form(), &slices(&y), &slices(&u), 50, 0.001).unwrap();
        assert_eq!(healthy.blocks.len(), BLOCKS);
        let level = HealthyMisfit {
            power: healthy.power.clone(),
            share: healthy.share.clone(),
        };
        assert!(!healthy.above_in_every_block(&level, MISFIT_CHANGE));
        // The changed structure: the second mode's pole moved, the first kept.
        let mut changed = form();
        let (w, z, dt) = (2.0 * std::f64::consts::PI * 11.0 * 0.92, 0.02, 0.01);
        let (r, th) = ((-z * w * dt).exp(), w * (1.0f64 - z * z).sqrt() * dt);
        changed.poles[1] = [r * th.cos(), r * th.sin()];
        let us = slices(&u);
        let yc = changed.simulate(&us);
        let got = search(&form(), &slices(&yc), &us, 50, 0.001).unwrap();
        let whole = misfit_ratio(&got.power, &got.share, &level).unwrap();
        assert!(whole > MISFIT_CHANGE, "{whole}");
        assert!(got.above_in_every_block(&level, MISFIT_CHANGE), "{got:?}");
        // Input 1 not delivered over the first half: the outputs of what was delivered.
        let mut delivered = u.clone();
        delivered[0][..1600].iter_mut().for_each(|v| *v = 0.0);
        let yf = form().simulate(&slices(&delivered));
        let got = search(&form(), &slices(&yf), &us, 50, 0.001).unwrap();
        let whole = misfit_ratio(&got.power, &got.share, &level).unwrap();
        assert!(whole > MISFIT_CHANGE, "{whole}");
        assert!(!got.above_in_every_block(&level, MISFIT_CHANGE), "{got:?}");
        // A sensor at 30% of its gain from the first row: its own error alone.
        let mut weak = y.clone();
        weak[0].iter_mut().for_each(|v| *v *= 0.3);
        let got = search(&form(), &slices(&weak), &us, 50, 0.001).unwrap();
        let whole = misfit_ratio(&got.power, &got.share, &level).unwrap();
        assert!(whole > MISFIT_CHANGE, "{whole}");
        assert!(!got.above_in_every_block(&level, MISFIT_CHANGE), "{got:?}");
    }

    #[test]
    fn the_misfit_ratio_takes_the_smaller_of_power_and_share() {
        let healthy = HealthyMisfit {
            power: vec![1.0, 2.0],
            share: vec![1e-3, 1e-3],
        };
        // Weaker excitation: the noise's power as healthy, its share 4 times: 1.
        let r = misfit_ratio(&[1.0, 2.0], &[4e-3, 4e-3], &healthy).unwrap();
        assert!((r - 1.0).abs() < 1e-12, "{r}");
        // Stronger: the share as healthy, the power 9 times: 1.
        let r = misfit_ratio(&[9.0, 18.0], &[1e-3, 1e-3], &healthy).unwrap();
        assert!((r - 1.0).abs() < 1e-12, "{r}");
        // A local change raises both: 10 and 20 times on one output, 3 and 5 on the other.
        let r = misfit_ratio(&[20.0, 6.0], &[1e-2, 5e-3], &healthy).unwrap();
        assert!((r - 0.5 * (10.0 + 3.0)).abs() < 1e-12, "{r}");
        // No output with a healthy level: no ratio.
        let none = HealthyMisfit {
            power: vec![0.0],
            share: vec![0.0],
        };
        assert!(misfit_ratio(&[1.0], &[1.0], &none).is_none());
    }

    /// One output's error far above its healthy level (a sensor's doing) singles it out;
    /// two of three (the structure's) single out none; an output without a healthy level is
    /// never singled out.
    #[test]
    fn an_output_alone_far_off_is_singled_out() {
        let healthy = HealthyMisfit {
            power: vec![1.0, 1.0, 1.0],
            share: vec![1e-3, 1e-3, 1e-3],
        };
        let lone = |power: [f64; 3], share: [f64; 3]| {
            lone_outputs_above(&power, &share, &healthy, MISFIT_CHANGE)
        };
        assert_eq!(
            lone([500.0, 1.0, 1.2], [0.5, 1e-3, 1.2e-3]),
            vec![true, false, false]
        );
        assert_eq!(lone([500.0, 300.0, 1.0], [0.5, 0.3, 1e-3]), vec![false; 3]);
        // Far off in power but not in share (a stronger excitation): not singled out.
        assert_eq!(lone([500.0, 1.0, 1.0], [2e-3, 1e-3, 1e-3]), vec![false; 3]);
        let partial = HealthyMisfit {
            power: vec![0.0, 1.0, 1.0],
            share: vec![0.0, 1e-3, 1e-3],
        };
        let v = lone_outputs_above(
            &[500.0, 1.0, 1.0],
            &[0.5, 1e-3, 1e-3],
            &partial,
            MISFIT_CHANGE,
        );
        assert_eq!(v, vec![false; 3]);
    }

    #[test]
    fn the_misfit_window_forgets_and_keeps_its_peak() {
        // Seeded with 100 rows at power 1, share 0.01 (the output's power 100).
        let mut m = Misfit::new(0.5, &[1.0], &[0.01], 100);
        let (p, s) = m.levels();
        assert!((p[0] - 1.0).abs() < 1e-12 && (s[0] - 0.01).abs() < 1e-12);
        assert!(!m.update(), "no rows, no update");
        // 100 rows of error 3 (power 9) on outputs of power 100: the window half each.
        for _ in 0..100 {
            m.add(&[3.0], &[10.0]);
        }
        assert!(m.update());
        let (p, s) = m.levels();
        assert!((p[0] - (0.5 * 100.0 + 900.0) / 150.0).abs() < 1e-9, "{p:?}");
        assert!(
            (s[0] - (0.5 * 100.0 + 900.0) / (0.5 * 1e4 + 1e4)).abs() < 1e-9,
            "{s:?}"
        );
        // A non-finite output is left out of both sums.
        m.add(&[100.0], &[f64::NAN]);
        for _ in 0..1000 {
            m.add(&[0.0], &[10.0]);
        }
        m.update();
        let peak = m.peak().unwrap();
        assert!((peak.power[0] - (0.5 * 100.0 + 900.0) / 150.0).abs() < 1e-9);
        assert!(m.levels().0[0] < peak.power[0]);
    }
}
