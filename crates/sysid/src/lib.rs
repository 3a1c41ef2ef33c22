//! Identification of a discrete state-space model from input/output records, with no
//! physical model: OKID (observer Markov parameters, then system Markov parameters), ERA
//! (realization of order `n`), the modes of the result and its fit on the data.
//!
//! [`identify`] is the whole chain with documented defaults; its parts are the `okid` and
//! `era` crates.
//!
//! ```
//! use okid::IoRecord;
//! use sysid::{identify, IdentifyParams};
//!
//! // The paper's Section III system (6 states), simulated without noise, identified back.
//! let model = testbeds::smd::model(testbeds::smd::Output::Displacement);
//! let rec = testbeds::smd::simulate(&model, &Default::default());
//! let u: Vec<&[f64]> = rec.commanded.iter().map(Vec::as_slice).collect();
//! let y: Vec<&[f64]> = rec.outputs.iter().map(Vec::as_slice).collect();
//! let id = identify(
//!     &[IoRecord { inputs: &u, outputs: &y }],
//!     model.dt(),
//!     model.inputs().to_vec(),
//!     model.outputs().to_vec(),
//!     &IdentifyParams { order: Some(6), observer_order: Some(10), ..Default::default() },
//! )?;
//! // Three modes, the same natural frequencies as the true model's.
//! assert_eq!(id.modes.len(), 3);
//! let mut truth: Vec<f64> = model
//!     .poles()
//!     .into_iter()
//!     .filter(|l| l.im > 0.0)
//!     .map(|l| era::pole_frequency_damping(l, model.dt()).0)
//!     .collect();
//! truth.sort_by(f64::total_cmp);
//! for (m, f) in id.modes.iter().zip(&truth) {
//!     assert!((m.frequency_hz - f).abs() < 1e-6 * f);
//! }
//! # Ok::<(), sysid::SysidError>(())
//! ```
#![deny(missing_docs)]

use era::{EraParams, Mode};
use lti::StateSpace;
use okid::{IoRecord, OkidParams};
use serde::Serialize;
use thiserror::Error;

/// Settings of [`identify`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IdentifyParams {
    /// Model order `n`; `None`: [`era::choose_order`] on the Hankel singular values.
    pub order: Option<usize>,
    /// Observer order `l`; `None`: [`okid::default_observer_order`].
    pub observer_order: Option<usize>,
    /// Hankel block rows; `None`: see [`hankel_size`].
    pub alpha: Option<usize>,
    /// Hankel block columns; `None`: see [`hankel_size`].
    pub beta: Option<usize>,
    /// ERA/DC with this many block lags of data correlation (`None`: plain ERA).
    pub data_correlation: Option<usize>,
    /// The rest of the OKID settings (the observer order above takes precedence).
    pub okid: OkidParams,
}

/// The default Hankel size for observer order `l`: `alpha = beta = l`, raised so that
/// `alpha q > n` and `beta r > n` when the order `n` is known. The Hankel matrix then uses
/// the Markov parameters `Y_1 .. Y_2l` (those past `l` from the OKID recursion), so it grows
/// with the observer order, which grows with the data. Half as many blocks (`ceil(l/2)`,
/// about as many Markov parameters as the observer has coefficients) loses modes on
/// broadband data: 80 modes from 10 to 400 Hz keep all but a few at `l` blocks and lose
/// several at `l/2` (`tests/broadband.rs`).
pub fn hankel_size(l: usize, r: usize, q: usize, order: Option<usize>) -> (usize, usize) {
    let base = l.max(1);
    match order {
        Some(n) => (base.max(n / q + 1), base.max(n / r + 1)),
        None => (base, base),
    }
}

/// Fit of the identified model on one output channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelFit {
    /// Output channel name.
    pub output: String,
    /// RMS of (model simulated from rest on the records' inputs - measured) over RMS of the
    /// measured output; `None` when the model is unstable.
    pub simulation_nrmse: Option<f64>,
    /// RMS of the OKID observer's one-step prediction error over RMS of the output.
    pub observer_nrmse: f64,
}

/// The settings actually used.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Settings {
    /// Model order.
    pub order: usize,
    /// Whether the order was chosen from the singular values.
    pub order_chosen: bool,
    /// Observer order.
    pub observer_order: usize,
    /// Hankel block rows.
    pub alpha: usize,
    /// Hankel block columns.
    pub beta: usize,
    /// Least-squares solve: `cholesky` or `orthogonal`.
    pub solver: String,
    /// Condition estimate of the unit-diagonal Gram matrix.
    pub gram_condition: f64,
    /// Rank kept by the least squares.
    pub rank: usize,
    /// Unknowns per output.
    pub unknowns: usize,
    /// Samples in the least squares.
    pub equations: usize,
    /// What the least squares assumed before each record: `unknown` or `rest`.
    pub initial_state: String,
    /// Whiteness of the observer's prediction error per output (largest |autocorrelation|
    /// over 20 lags).
    pub whiteness_max: Vec<f64>,
}

/// An identified model with what was learnt on the way.
#[derive(Debug, Clone)]
pub struct Identified {
    /// The model.
    pub model: StateSpace,
    /// All singular values of the Hankel matrix.
    pub hankel_singular_values: Vec<f64>,
    /// The modes of the model, by frequency.
    pub modes: Vec<Mode>,
    /// The physical modes of a stabilization sweep of orders ([`era::physical`]), by
    /// frequency, whatever the order realized (empty with ERA/DC or when no order sweeps).
    pub physical_modes: Vec<era::physical::PhysicalMode>,
    /// The stabilization diagram of that sweep (`None` with ERA/DC or when no order sweeps).
    pub stabilization: Option<era::stabilization::Stabilization>,
    /// Fit per output.
    pub fit: Vec<ChannelFit>,
    /// Settings used.
    pub settings: Settings,
    /// Spectral radius of `A` (`>= 1`: unstable).
    pub spectral_radius: f64,
    /// The system Markov parameters `Y_0 .. Y_(alpha+beta)` ERA was given.
    pub markov: Vec<faer::Mat<f64>>,
    /// Standard errors of `D`'s entries (`q` rows of `r`), from the OKID least squares.
    pub direct_term_se: Vec<Vec<f64>>,
}

impl Identified {
    /// With an unstable model (`|lambda| >= 1`), what to tell the user: how many modes, the
    /// largest, the likely cause and what to try.
    pub fn instability(&self) -> Option<String> {
        if self.spectral_radius < 1.0 {
            return None;
        }
        let mut bad: Vec<faer::c64> = self
            .model
            .poles()
            .into_iter()
            .filter(|l| l.norm() >= 1.0 && l.im >= 0.0)
            .collect();
        bad.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
        let dt = self.model.dt();
        // Each with the EMAC of its mode in the table (how well its amplitude carries through
        // the Markov parameters: low for noise modes).
        let emac = |l: &faer::c64| -> f64 {
            let (f, _) = era::pole_frequency_damping(*l, dt);
            self.modes
                .iter()
                .min_by(|a, b| {
                    (a.frequency_hz - f)
                        .abs()
                        .total_cmp(&(b.frequency_hz - f).abs())
                })
                .map_or(0.0, |m| m.emac)
        };
        let shown: Vec<String> = bad
            .iter()
            .take(4)
            .map(|l| {
                let (f, _) = era::pole_frequency_damping(*l, dt);
                format!(
                    "{f:.2} Hz (|lambda| = {:.6}, EMAC {:.2})",
                    l.norm(),
                    emac(l)
                )
            })
            .collect();
        let consistent: Vec<String> = bad
            .iter()
            .filter(|l| emac(l) >= 0.5)
            .map(|l| format!("{:.2} Hz", era::pole_frequency_damping(*l, dt).0))
            .collect();
        let advice = if consistent.is_empty() {
            "their EMAC is low, as for noise modes at frequencies the inputs do not excite: another order (--order) usually drops them".to_string()
        } else {
            format!(
                "{} identified consistently (EMAC 0.5 or more): not noise, the records do not fit a stable linear model there (base-excited records with noisy inputs, a nonlinearity, too short a record); the physical-mode table leaves them out; --resample to a rate nearer the modes, or other inputs",
                consistent.join(", ")
            )
        };
        Some(format!(
            "the identified model is unstable: {} mode(s) with |lambda| >= 1, the largest at {}{}; {advice}",
            bad.len(),
            shown.join(", "),
            if bad.len() > 4 { ", ..." } else { "" }
        ))
    }

    /// The model file of the model, with [`Identified::metadata`] as its `identification`
    /// field: what `fdi identify` writes (the CLI adds the records' paths).
    pub fn model_file(&self) -> lti::model_file::ModelFile {
        let mut file = lti::model_file::ModelFile::new(self.model.clone());
        file.extra.insert("identification".into(), self.metadata());
        file
    }

    /// The metadata written beside the model in the model file.
    pub fn metadata(&self) -> serde_json::Value {
        serde_json::json!({
            "settings": self.settings,
            "hankel_singular_values": self.hankel_singular_values,
            "physical_modes": self.physical_modes,
            "modes": self.modes,
            "fit": self.fit,
            "spectral_radius": self.spectral_radius,
            // Standard errors of D's entries (q rows of r): synthesize's automatic variant
            // takes D as nonzero only when it stands out of them.
            "direct_term_se": self.direct_term_se,
            // The OKID stage's system Markov parameters Y_0 .. Y_(alpha+beta), each q x r,
            // row-major: what ERA realized from.
            "system_markov": self.markov.iter().map(lti::model_file::to_rows).collect::<Vec<_>>(),
        })
    }
}

/// Why identification failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SysidError {
    /// OKID could not fit the records.
    #[error(transparent)]
    Okid(#[from] okid::OkidError),
    /// ERA could not realize a model.
    #[error(transparent)]
    Era(#[from] era::EraError),
    /// The order asked for needs a Hankel matrix above [`era::MAX_HANKEL_ENTRIES`].
    #[error("order n = {order} needs a Hankel matrix of at least (n + 1) x (n + 1) entries, above the limit of {} entries: the largest order within it is {max}", era::MAX_HANKEL_ENTRIES)]
    OrderTooLarge {
        /// Order asked for.
        order: usize,
        /// The largest order within the limit.
        max: usize,
    },
    /// An input channel that does not vary: its influence cannot be identified.
    #[error("input channel {name:?} is {what} in every record; OKID cannot identify the influence of an input that does not vary (drop it from the inputs or excite it)")]
    DeadInput {
        /// The channel's name.
        name: String,
        /// `all zero` or `constant`.
        what: &'static str,
    },
    /// The realized model is not a valid model (non-finite entries).
    #[error("the realized model is invalid: {0}")]
    Model(#[from] lti::ModelError),
}

/// Identifies a model of order `n` from the records (OKID, then ERA), sampled at `dt`, with
/// the given channel names.
pub fn identify(
    records: &[IoRecord<'_>],
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
    params: &IdentifyParams,
) -> Result<Identified, SysidError> {
    let (r, q) = (inputs.len(), outputs.len());
    // Sizes first, before the costly fit: the order, the observer order and the Hankel size
    // all decide how much is allocated.
    if let Some(n) = params.order {
        // alpha q > n and beta r > n: at least (n + 1)^2 Hankel entries.
        let side = n.saturating_add(1);
        if side
            .checked_mul(side)
            .is_none_or(|e| e > era::MAX_HANKEL_ENTRIES)
        {
            return Err(SysidError::OrderTooLarge {
                order: n,
                max: era::MAX_HANKEL_ENTRIES.isqrt() - 1,
            });
        }
    }
    let total: usize = records
        .iter()
        .map(|rec| rec.outputs.first().map_or(0, |c| c.len()))
        .sum();
    let l = params
        .observer_order
        .unwrap_or_else(|| okid::default_observer_order(total, r.max(1), q.max(1), params.order));
    okid::check_observer_order(l, r, q)?;
    let (da, db) = hankel_size(l, r.max(1), q.max(1), params.order);
    let alpha = params.alpha.unwrap_or(da);
    let beta = params.beta.unwrap_or(db);
    let needed = era::check_size(q.max(1), r.max(1), alpha, beta, params.data_correlation)?;
    let okid_params = OkidParams {
        observer_order: Some(l),
        expected_order: params.order,
        ..params.okid.clone()
    };
    let markov = okid::identify(records, &okid_params).map_err(|e| match e {
        okid::OkidError::DeadInput { input, what } if input < r => SysidError::DeadInput {
            name: inputs[input].clone(),
            what,
        },
        other => other.into(),
    })?;
    let ys = markov.system(needed + 1);
    let era_params = EraParams {
        order: params.order,
        alpha: Some(alpha),
        beta: Some(beta),
        data_correlation: params.data_correlation,
    };
    let (real, stab) = if params.order.is_none() && params.data_correlation.is_none() {
        default_realization(&ys, &era_params, dt)?
    } else {
        let real = era::realize(&ys, &era_params)?;
        // The sweep for the physical modes, independent of the order realized.
        let stab = match params.data_correlation {
            None => sweep(
                &era::Factored::new(&ys, alpha, beta, Some(MAX_DEFAULT_ORDER))?,
                dt,
            )?,
            Some(_) => None,
        };
        (real, stab)
    };
    let modes = era::modes(&real, dt)?;
    let mut physical_modes = stab.as_ref().map_or_else(Vec::new, |s| {
        era::physical::physical_modes(s, dt, &era::physical::PhysicalParams::default())
    });
    // Each with the EMAC of the realized model's nearest mode, when it has one.
    for pm in &mut physical_modes {
        pm.emac = modes
            .iter()
            .filter(|m| {
                (m.frequency_hz - pm.frequency_hz).abs()
                    <= era::stabilization::FREQ_TOL * pm.frequency_hz
            })
            .min_by(|a, b| {
                (a.frequency_hz - pm.frequency_hz)
                    .abs()
                    .total_cmp(&(b.frequency_hz - pm.frequency_hz).abs())
            })
            .map(|m| m.emac);
    }
    let n = real.order();
    let model = StateSpace::new(
        real.a.clone(),
        real.b.clone(),
        real.c.clone(),
        real.d.clone(),
        dt,
        inputs,
        outputs,
    )?;
    let spectral_radius = model.spectral_radius();
    let diag = &markov.diagnostics;
    let sim = if spectral_radius < 1.0 {
        Some(simulation_nrmse(&model, records))
    } else {
        None
    };
    let fit = (0..q)
        .map(|c| ChannelFit {
            output: model.outputs()[c].clone(),
            simulation_nrmse: sim.as_ref().map(|s| s[c]),
            observer_nrmse: diag.prediction_error[c],
        })
        .collect();
    Ok(Identified {
        settings: Settings {
            order: n,
            order_chosen: params.order.is_none(),
            observer_order: l,
            alpha,
            beta,
            solver: match diag.solver {
                okid::Solver::Orthogonal => "orthogonal".into(),
                _ => "cholesky".into(),
            },
            gram_condition: diag.gram_condition,
            rank: diag.rank,
            unknowns: diag.unknowns,
            equations: diag.equations,
            initial_state: match okid_params.initial_state {
                okid::InitialState::Rest => "rest".into(),
                _ => "unknown".into(),
            },
            whiteness_max: diag.whiteness_max.clone(),
        },
        model,
        hankel_singular_values: real.hankel_singular_values,
        modes,
        physical_modes,
        stabilization: stab,
        fit,
        spectral_radius,
        markov: ys,
        direct_term_se: (0..q)
            .map(|c| (0..r).map(|j| diag.direct_term_se[(c, j)]).collect())
            .collect(),
    })
}

/// Runs `f` on the records low-passed (zero phase) and decimated by `k`
/// ([`lti::resample::decimate`]): what `identify --resample` identifies from.
pub fn with_decimated<T>(io: &[IoRecord<'_>], k: usize, f: impl FnOnce(&[IoRecord<'_>]) -> T) -> T {
    let down = |c: &&[f64]| lti::resample::decimate(c, k);
    // Per record, its inputs and its outputs.
    type Channels<T> = (Vec<T>, Vec<T>);
    let owned: Vec<Channels<Vec<f64>>> = io
        .iter()
        .map(|r| {
            (
                r.inputs.iter().map(down).collect(),
                r.outputs.iter().map(down).collect(),
            )
        })
        .collect();
    let refs: Vec<Channels<&[f64]>> = owned
        .iter()
        .map(|(u, y)| {
            (
                u.iter().map(Vec::as_slice).collect(),
                y.iter().map(Vec::as_slice).collect(),
            )
        })
        .collect();
    let records: Vec<IoRecord<'_>> = refs
        .iter()
        .map(|(u, y)| IoRecord {
            inputs: u,
            outputs: y,
        })
        .collect();
    f(&records)
}

/// The largest order the default order search sweeps.
pub const MAX_DEFAULT_ORDER: usize = 400;

/// The orders the default order search sweeps up to `max`: every even order to 16, then
/// even orders about 12% apart.
pub fn order_sweep(max: usize) -> Vec<usize> {
    let mut v = Vec::new();
    let mut n = 2usize;
    while n <= max {
        v.push(n);
        n = if n < 16 {
            n + 2
        } else {
            let next = (n as f64 * 1.12).round() as usize;
            next + next % 2
        };
    }
    v
}

/// The realization at the default model order, from one factorisation of the Hankel matrix:
/// on noise-free data, the singular values above the rounding cliff
/// ([`era::rounding_cliff`]); otherwise the smallest order of a stabilization sweep
/// ([`order_sweep`] up to [`MAX_DEFAULT_ORDER`]) that holds 90% of the most consistent modes
/// any swept order holds ([`era::choose_order_stable`]). The largest gap of the singular
/// values is no guide on noisy data, whose singular values decay with no gap: there it lands
/// on the rounding of the tail (order 1999 of 2000 on a truss record), a model of hundreds of
/// spurious, often unstable, modes.
fn default_realization(
    ys: &[faer::Mat<f64>],
    params: &EraParams,
    dt: f64,
) -> Result<(era::Realization, Option<era::stabilization::Stabilization>), SysidError> {
    let (alpha, beta) = (params.alpha.unwrap_or(1), params.beta.unwrap_or(1));
    let f = era::Factored::new(ys, alpha, beta, Some(MAX_DEFAULT_ORDER))?;
    let s = &f.singular_values;
    let cliff = era::rounding_cliff(s);
    if let Some(n) = cliff.filter(|&n| n > f.max_order()) {
        // Noise-free data of more states than the sweep factors: realized on their own.
        let real = era::realize(
            ys,
            &EraParams {
                order: Some(n),
                ..params.clone()
            },
        )?;
        return Ok((real, None));
    }
    let stab = sweep(&f, dt)?;
    let n = cliff.unwrap_or_else(|| {
        let fallback = era::choose_order(s).clamp(1, f.max_order().max(1));
        stab.as_ref()
            .and_then(|st| era::choose_order_stable(st, 0.9))
            .unwrap_or(fallback)
    });
    Ok((f.realize(n)?, stab))
}

/// The stabilization diagram of the default sweep ([`order_sweep`] to what `f` factors), or
/// `None` when no order sweeps.
fn sweep(
    f: &era::Factored,
    dt: f64,
) -> Result<Option<era::stabilization::Stabilization>, SysidError> {
    let orders = order_sweep(f.max_order());
    if orders.is_empty() {
        return Ok(None);
    }
    Ok(Some(era::stabilization_of(f, &orders, dt)?))
}

/// Normalised RMS error of the model simulated from rest on each record's inputs.
fn simulation_nrmse(model: &StateSpace, records: &[IoRecord<'_>]) -> Vec<f64> {
    let q = model.q();
    let (mut err, mut energy) = (vec![0.0; q], vec![0.0; q]);
    for rec in records {
        let y = model.simulate(rec.inputs, None);
        for c in 0..q {
            for (a, b) in y[c].iter().zip(rec.outputs[c]) {
                err[c] += (a - b) * (a - b);
                energy[c] += b * b;
            }
        }
    }
    (0..q)
        .map(|c| {
            if energy[c] > 0.0 {
                (err[c] / energy[c]).sqrt()
            } else {
                0.0
            }
        })
        .collect()
}
