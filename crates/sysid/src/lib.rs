//! Identification of a discrete state-space model from input/output records, with no
//! physical model: OKID (observer Markov parameters, then system Markov parameters), ERA
//! (realization of order `n`), the modes of the result and its fit on the data.
//!
//! [`identify`] is the whole chain with documented defaults; its parts are the `okid` and
//! `era` crates.
//!
//! ```
//! use lti::IoRecord;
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
use lti::IoRecord;
use lti::StateSpace;
use okid::OkidParams;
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
    /// Where the physical modes are looked for.
    pub mode_band: ModeBand,
    /// Repair the spikes found ([`lti::spikes`]) before identifying; by default they are
    /// found and reported in [`Identified::spikes`] only.
    pub repair_spikes: bool,
    /// Do not even look for spikes (records already looked at).
    pub skip_spikes: bool,
    /// Identify from the records as they are; by default each record's channel means are
    /// removed first ([`lti::offsets::centred`]) and their sample-weighted means kept as
    /// [`Identified::operating_point`].
    pub keep_offsets: bool,
}

/// Where [`identify`] looks for the physical modes (the model realized is the records' own
/// rate's whatever this says).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModeBand {
    /// A sweep of orders at the records' rate and, when their outputs hold next to no energy
    /// in the upper part of the band, a second sweep on the records low-passed and decimated
    /// ([`low_band_factor`]): the modes below [`LOW_BAND_USE`] of its Nyquist frequency are
    /// the second sweep's, those above it the first's. At a rate far above the modes, small
    /// models spend their states on the little energy high in the band and miss the low modes,
    /// or realize them unstable.
    #[default]
    Auto,
    /// One sweep at the records' rate.
    Records,
}

/// The share of the outputs' energy (each output's, mean removed) the low band must keep:
/// what the decimation filters out is at most a thousandth of it.
pub const LOW_BAND_ENERGY: f64 = 0.999;

/// The part of the low band's Nyquist frequency its modes are taken from (the anti-alias
/// filter is flat there to 0.2%, [`lti::resample`]).
pub const LOW_BAND_USE: f64 = 0.6;

/// Fewest samples (over all records) the low band keeps.
pub const LOW_BAND_MIN_SAMPLES: usize = 2000;

/// The decimation factor of the low band for these records: the largest power of two
/// `k >= 2` (octave bands: the records' rate halved, quartered, ...) whose anti-alias filter
/// keeps [`LOW_BAND_ENERGY`] of every output's energy in every record
/// ([`lti::resample::kept_energy`]) and leaves [`LOW_BAND_MIN_SAMPLES`]; `None` when even
/// `k = 2` does not (broadband outputs, or short records).
pub fn low_band_factor(records: &[IoRecord<'_>]) -> Option<usize> {
    let total: usize = records
        .iter()
        .map(|rec| rec.outputs.first().map_or(0, |c| c.len()))
        .sum();
    let mut best = None;
    for k in (1..usize::BITS).map(|b| 1usize << b) {
        if total / k < LOW_BAND_MIN_SAMPLES {
            break;
        }
        let keeps = records.iter().all(|rec| {
            rec.outputs
                .iter()
                .all(|y| lti::resample::kept_energy(y, k) >= LOW_BAND_ENERGY)
        });
        if !keeps {
            break;
        }
        best = Some(k);
    }
    best
}

/// The low band a physical-mode search used ([`ModeBand::Auto`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LowBand {
    /// Decimation factor.
    pub factor: usize,
    /// Its sample rate, Hz.
    pub sample_rate_hz: f64,
    /// The physical modes below this frequency are its own, Hz.
    pub below_hz: f64,
    /// Its default model order ([`era::choose_order_stable`]), whose realization gives its
    /// modes' EMAC.
    pub order: usize,
    /// Its observer order.
    pub observer_order: usize,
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
    /// Least-squares solve: `cholesky`, `spectral` or `orthogonal`.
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
    /// The low band of the physical-mode search, when it used one.
    pub low_band: Option<LowBand>,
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
    /// The channels' means the model works about ([`lti::offsets`]); `None` with
    /// [`IdentifyParams::keep_offsets`].
    pub operating_point: Option<lti::offsets::OperatingPoint>,
    /// When the records were decimated before identification (by the caller: `identify
    /// --resample`, `fdi design`'s band): the factor and the records' own sample time, which
    /// the model file keeps (`"resample"`) so that a detector of the model decimates the
    /// records it monitors alike.
    pub resampled_from: Option<(usize, f64)>,
    /// The spikes found in the records (and repaired, but in impulsive channels), per channel
    /// ([`lti::spikes`]); empty when none (or with [`IdentifyParams::skip_spikes`]).
    pub spikes: Vec<SpikeReport>,
    /// Each output's coherence with the inputs over the records identified from
    /// ([`lti::coherence`]): the share of its energy the inputs explain; empty when the
    /// records are too short to tell.
    pub coherence: Vec<ChannelCoherence>,
    /// Where the time went, stage by stage ([`lti::timing`]): `spikes`, `offsets`, OKID's
    /// `okid gram`, `okid solve` and `okid markov`, the Hankel matrix's `era factor`, the
    /// stabilization `era sweep`, the `era realize` of the order chosen, `modes`, the
    /// `low band: ...` identification, the simulation `fit` and the `coherence`. A
    /// measurement of this run, in no file.
    pub timings: lti::timing::Timings,
}

pub use files::coherence::ChannelCoherence;

/// The spikes of one channel of one record, as reports and the model file give them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpikeReport {
    /// The record (1-based, as a user counts them).
    pub record: usize,
    /// The channel's name.
    pub channel: String,
    /// The spikes, by sample (0-based, from the record's start).
    pub spikes: Vec<usize>,
    /// Whether they were repaired (asked for, and not a channel with too many to be spikes:
    /// its own sharp content, left as it is).
    pub repaired: bool,
}

/// Runs `f` on the records with their spikes found ([`lti::spikes`], default settings) and,
/// with `repair`, repaired, and the reports of what was found under the channels' names.
pub fn with_spikes<T>(
    records: &[IoRecord<'_>],
    inputs: &[String],
    outputs: &[String],
    repair: bool,
    f: impl FnOnce(&[IoRecord<'_>], Vec<SpikeReport>) -> T,
) -> T {
    let params = lti::spikes::SpikeParams::default();
    lti::spikes::with_repaired(records, &params, repair, |fixed, found| {
        f(fixed, spike_reports(&found, inputs, outputs, repair))
    })
}

/// The reports of what [`lti::spikes::with_repaired`] found, with the channels' names
/// (inputs, then outputs).
fn spike_reports(
    found: &[lti::spikes::Found],
    inputs: &[String],
    outputs: &[String],
    repaired: bool,
) -> Vec<SpikeReport> {
    found
        .iter()
        .map(|f| SpikeReport {
            record: f.record + 1,
            channel: inputs
                .iter()
                .chain(outputs)
                .nth(f.channel)
                .cloned()
                .unwrap_or_default(),
            spikes: f.outliers.spikes.clone(),
            repaired: repaired && !f.outliers.impulsive,
        })
        .collect()
}

/// What [`Identified::instability`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Instability {
    /// The growing modes, the largest, the likely cause (no remedy: see `remedy`).
    pub message: String,
    /// Modes with `|lambda| >= 1`.
    pub growing: usize,
    /// What usually helps.
    pub remedy: Remedy,
}

/// What usually removes growing modes from an identified model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Remedy {
    /// Noise modes (low EMAC): another model order usually drops them.
    OtherOrder,
    /// Modes identified consistently: a rate nearer the modes (resampling), or other inputs.
    ResampleOrOtherInputs,
}

impl Identified {
    /// With an unstable model (`|lambda| >= 1`), what to tell the user: how many modes, the
    /// largest and the likely cause, and which remedy fits ([`Instability::remedy`], for the
    /// front end to word).
    pub fn instability(&self) -> Option<Instability> {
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
        let consistent: Vec<f64> = bad
            .iter()
            .filter(|l| emac(l) >= 0.5)
            .map(|l| era::pole_frequency_damping(*l, dt).0)
            .collect();
        let hz = |f: &f64| format!("{f:.2} Hz");
        // A growing pole the physical-mode table holds anyway: other orders of the sweep, or
        // the low band, realized it decaying.
        let held: Vec<String> = consistent
            .iter()
            .filter(|&&f| {
                self.physical_modes.iter().any(|m| {
                    (m.frequency_hz - f).abs() <= era::stabilization::FREQ_TOL * m.frequency_hz
                })
            })
            .map(hz)
            .collect();
        let table = if held.is_empty() {
            "the physical-mode table leaves them out".to_string()
        } else {
            format!(
                "the physical-mode table leaves them out but for {}, which other orders or the low band realize decaying",
                held.join(", ")
            )
        };
        let (cause, remedy) = if consistent.is_empty() {
            (
                "their EMAC is low, as for noise modes at frequencies the inputs do not excite"
                    .to_string(),
                Remedy::OtherOrder,
            )
        } else {
            (
                format!(
                    "{} identified consistently (EMAC 0.5 or more): not noise, the records do not fit a stable linear model there (base-excited records with noisy inputs, a nonlinearity, too short a record); {table}",
                    consistent.iter().map(hz).collect::<Vec<_>>().join(", ")
                ),
                Remedy::ResampleOrOtherInputs,
            )
        };
        Some(Instability {
            message: format!(
                "the identified model is unstable: {} mode(s) with |lambda| >= 1, the largest at {}{}; {cause}",
                bad.len(),
                shown.join(", "),
                if bad.len() > 4 { ", ..." } else { "" }
            ),
            growing: bad.len(),
            remedy,
        })
    }

    /// The model file of the model, with [`Identified::metadata`] as its `identification`
    /// field: what `fdi identify` writes (the CLI adds the records' paths).
    pub fn model_file(&self) -> files::model_file::ModelFile {
        let mut file = files::model_file::ModelFile::new(self.model.clone());
        if let Some(op) = &self.operating_point {
            file.extra.insert(
                "operating_point".into(),
                files::operating_point::to_value(op),
            );
        }
        if let Some((factor, record_dt)) = self.resampled_from {
            file.extra.insert(
                "resample".into(),
                serde_json::json!({"factor": factor, "record_dt": record_dt}),
            );
        }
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
            // The spikes found (and repaired) before identification.
            "spikes": self.spikes,
            // Each output's share of energy the inputs explain (coherence, lti::coherence).
            "coherence": self.coherence,
            // Standard errors of D's entries (q rows of r): synthesize's automatic variant
            // takes D as nonzero only when it stands out of them.
            "direct_term_se": self.direct_term_se,
            // The OKID stage's system Markov parameters Y_0 .. Y_(alpha+beta), each q x r,
            // row-major: what ERA realized from.
            "system_markov": self.markov.iter().map(files::model_file::to_rows).collect::<Vec<_>>(),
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
    /// An output channel that does not vary: a sensor that responds to nothing.
    #[error("output channel {name:?} is {what} in every record; a sensor that does not respond carries nothing to identify or detect with (drop it from the outputs, or check the sensor: dead, disconnected or stuck)")]
    DeadOutput {
        /// The channel's name.
        name: String,
        /// `all zero` or `constant`.
        what: &'static str,
    },
    /// The realized model is not a valid model (non-finite entries).
    #[error("the realized model is invalid: {0}")]
    Model(#[from] lti::ModelError),
    /// What [`identify_with`] was given does not belong to its settings.
    #[error("{0}")]
    Inconsistent(String),
    /// A setting out of range (a model order or Hankel size of 0).
    #[error("invalid identification setting: {0}")]
    BadParameter(String),
}

/// OKID's error with the channels it numbers named: a dead input or output by the name
/// given to it (`inputs`, `outputs` in the records' order); any other as it is.
pub fn named(e: okid::OkidError, inputs: &[String], outputs: &[String]) -> SysidError {
    match e {
        okid::OkidError::DeadInput { input, what } if input < inputs.len() => {
            SysidError::DeadInput {
                name: inputs[input].clone(),
                what,
            }
        }
        okid::OkidError::DeadOutput { output, what } if output < outputs.len() => {
            SysidError::DeadOutput {
                name: outputs[output].clone(),
                what,
            }
        }
        other => other.into(),
    }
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
    identify_with(records, dt, inputs, outputs, params, None)
}

/// What [`identify_with`] takes from a caller that has computed it already for the same
/// records and settings (`fdi design` has, for every candidate; the records as
/// identification works on them: with [`IdentifyParams::skip_spikes`] and
/// [`IdentifyParams::keep_offsets`] unless the caller repaired and centred them alike): the
/// OKID fit at the
/// observer order of [`IdentifyParams::observer_order`], and the factored Hankel matrix of
/// its system Markov parameters at `alpha x beta` blocks.
#[derive(Debug, Clone, Copy)]
pub struct Computed<'a> {
    /// The OKID fit.
    pub markov: &'a okid::Markov,
    /// The factored Hankel matrix; used for plain ERA with an order when its block sizes are
    /// the identification's and it keeps every order the realization and the sweep need.
    pub factored: Option<&'a era::Factored>,
}

/// [`identify`], reusing what `computed` holds instead of fitting and factoring again: the
/// result is the one [`identify`] gives (the same fit, the same factorization).
///
/// # Errors
/// As [`identify`]; [`SysidError::Inconsistent`] when the fit's observer order is not the
/// one the settings ask for.
pub fn identify_with(
    records: &[IoRecord<'_>],
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
    params: &IdentifyParams,
    computed: Option<Computed<'_>>,
) -> Result<Identified, SysidError> {
    for (name, value) in [
        ("order", params.order),
        ("alpha", params.alpha),
        ("beta", params.beta),
    ] {
        if value == Some(0) {
            return Err(SysidError::BadParameter(format!(
                "{name} = 0; it must be at least 1 (or left out for the default)"
            )));
        }
    }
    if params.skip_spikes {
        return identify_centred(records, dt, inputs, outputs, params, computed);
    }
    let (names_in, names_out) = (inputs.clone(), outputs.clone());
    let start = std::time::Instant::now();
    with_spikes(
        records,
        &names_in,
        &names_out,
        params.repair_spikes,
        |fixed, reports| {
            let found = start.elapsed().as_secs_f64();
            let mut id = identify_centred(fixed, dt, inputs, outputs, params, computed)?;
            id.spikes = reports;
            id.timings.prepend("spikes", found);
            Ok(id)
        },
    )
}

/// [`identify_with`] after the spikes: about the records' means, unless kept.
fn identify_centred(
    records: &[IoRecord<'_>],
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
    params: &IdentifyParams,
    computed: Option<Computed<'_>>,
) -> Result<Identified, SysidError> {
    if params.keep_offsets {
        return identify_about(records, dt, inputs, outputs, params, computed);
    }
    let start = std::time::Instant::now();
    let op = lti::offsets::OperatingPoint::of(records);
    let mut offsets = 0.0;
    let mut id = lti::offsets::centred(records, |centred| {
        offsets = start.elapsed().as_secs_f64();
        identify_about(centred, dt, inputs, outputs, params, computed)
    })?;
    id.operating_point = op;
    id.timings.prepend("offsets", offsets);
    Ok(id)
}

/// [`identify_with`] on the records as they are.
fn identify_about(
    records: &[IoRecord<'_>],
    dt: f64,
    inputs: Vec<String>,
    outputs: Vec<String>,
    params: &IdentifyParams,
    computed: Option<Computed<'_>>,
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
    let mut timings = lti::timing::Timings::new();
    let (da, db) = hankel_size(l, r.max(1), q.max(1), params.order);
    let alpha = params.alpha.unwrap_or(da);
    let beta = params.beta.unwrap_or(db);
    let needed = era::check_size(q.max(1), r.max(1), alpha, beta, params.data_correlation)?;
    let okid_params = OkidParams {
        observer_order: Some(l),
        expected_order: params.order,
        ..params.okid.clone()
    };
    let fitted;
    // The system Markov parameters ERA reads, from a fit given or beside the fit's
    // diagnostics.
    let (markov, ys) = match computed {
        Some(c) if c.markov.observer_order() == l => (c.markov, c.markov.system(needed + 1)),
        Some(c) => {
            return Err(SysidError::Inconsistent(format!(
                "the OKID fit given has observer order {}, the settings ask for {l}",
                c.markov.observer_order()
            )))
        }
        None => {
            let (fit, ys) = okid::identify_and_system(records, &okid_params, needed + 1)
                .map_err(|e| named(e, &inputs, &outputs))?;
            fitted = fit;
            timings.merge("", &fitted.timings);
            (&fitted, ys)
        }
    };
    let era_params = EraParams {
        order: params.order,
        alpha: Some(alpha),
        beta: Some(beta),
        data_correlation: params.data_correlation,
    };
    // The realization, its stabilization diagram, and the eigendecomposition of its `A` where
    // the sweep made one (the chosen order swept).
    let (real, stab, eigen) = match (params.order, params.data_correlation) {
        (None, None) => default_realization(&ys, &era_params, dt, &mut timings)?,
        // One factorisation of the Hankel matrix for the order asked for and for the sweep
        // of the physical modes, which is independent of it.
        (Some(n), None) => {
            let keep = n.max(sweep_max_of(&ys, alpha, beta));
            let given = computed
                .and_then(|c| c.factored)
                .filter(|f| f.blocks() == (alpha, beta) && f.max_order() >= keep.min(f.rank()));
            let factored;
            let f = match given {
                Some(f) => f,
                None => {
                    factored = timings.time("era factor", || {
                        era::Factored::new(&ys, alpha, beta, Some(keep))
                    })?;
                    &factored
                }
            };
            let real = timings.time("era realize", || f.realize(n))?;
            let (stab, eigen) = of_order(timings.time("era sweep", || sweep(f, dt))?, n);
            (real, stab, eigen)
        }
        (_, Some(_)) => (
            timings.time("era realize", || era::realize(&ys, &era_params))?,
            None,
            None,
        ),
    };
    let model = StateSpace::new(
        real.a.clone(),
        real.b.clone(),
        real.c.clone(),
        real.d.clone(),
        dt,
        inputs,
        outputs,
    )?;
    // The realized model's modes, and its spectral radius and simulation, side by side (each
    // an eigendecomposition of the same `A` on one thread; neither reads the other). The
    // spectral radius is the modal form's poles' where the simulation has one (one
    // eigendecomposition for both), else `A`'s eigenvalues'.
    let ((modes, coherence), (spectral_radius, sim)) = rayon::join(
        || {
            let start = std::time::Instant::now();
            let modes = match &eigen {
                Some(e) => era::modes_with(&real, dt, e),
                None => era::modes(&real, dt),
            }
            .map(|m| (m, start.elapsed().as_secs_f64()));
            // The records' coherence (the inputs' to each output) beside the simulation too.
            let start = std::time::Instant::now();
            let coherence = files::coherence::of(records, model.outputs());
            (modes, (coherence, start.elapsed().as_secs_f64()))
        },
        || {
            let start = std::time::Instant::now();
            let modal = modal_form(&model, eigen.as_ref());
            let spectral_radius = modal.as_ref().map_or_else(
                || model.spectral_radius(),
                |form| {
                    form.poles
                        .iter()
                        .map(|p| p[0].hypot(p[1]))
                        .fold(0.0, f64::max)
                },
            );
            let sim = (spectral_radius < 1.0).then(|| {
                (
                    simulation_nrmse(&model, modal.as_ref(), records),
                    start.elapsed().as_secs_f64(),
                )
            });
            (spectral_radius, sim)
        },
    );
    let (modes, modes_seconds) = modes?;
    let modes_start = std::time::Instant::now();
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
        pm.rate();
    }
    timings.add(
        "modes",
        modes_seconds + modes_start.elapsed().as_secs_f64(),
        1,
    );
    let low_band = match (params.mode_band, &stab) {
        (ModeBand::Auto, Some(_)) => merge_low_band(
            records,
            dt,
            model.inputs(),
            model.outputs(),
            params,
            &mut physical_modes,
            &mut timings,
        ),
        _ => None,
    };
    let n = real.order();
    let diag = &markov.diagnostics;
    let sim = sim.map(|(s, seconds)| {
        timings.add("fit", seconds, 1);
        s
    });
    let fit = (0..q)
        .map(|c| ChannelFit {
            output: model.outputs()[c].clone(),
            simulation_nrmse: sim.as_ref().map(|s| s[c]),
            observer_nrmse: diag.prediction_error[c],
        })
        .collect();
    let (coherence, coherence_seconds) = coherence;
    timings.add("coherence", coherence_seconds, 1);
    Ok(Identified {
        settings: Settings {
            order: n,
            order_chosen: params.order.is_none(),
            observer_order: l,
            alpha,
            beta,
            solver: match diag.solver {
                okid::Solver::Orthogonal => "orthogonal".into(),
                okid::Solver::Spectral => "spectral".into(),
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
            low_band,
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
        operating_point: None,
        resampled_from: None,
        spikes: Vec::new(),
        coherence,
        timings,
    })
}

/// The physical-mode search of [`ModeBand::Auto`]'s low band: with a [`low_band_factor`],
/// the records decimated are identified at their default settings (one sweep, their own
/// realization for the EMAC) and their physical modes below [`LOW_BAND_USE`] of their
/// Nyquist frequency replace those of `modes` there.
fn merge_low_band(
    records: &[IoRecord<'_>],
    dt: f64,
    inputs: &[String],
    outputs: &[String],
    params: &IdentifyParams,
    modes: &mut Vec<era::physical::PhysicalMode>,
    timings: &mut lti::timing::Timings,
) -> Option<LowBand> {
    let k = low_band_factor(records)?;
    let dt_low = dt * k as f64;
    let start = std::time::Instant::now();
    let mut decimated = 0.0;
    let low = with_decimated(records, k, |down| {
        decimated = start.elapsed().as_secs_f64();
        identify(
            down,
            dt_low,
            inputs.to_vec(),
            outputs.to_vec(),
            &IdentifyParams {
                okid: params.okid.clone(),
                mode_band: ModeBand::Records,
                // Repaired and centred already.
                skip_spikes: true,
                keep_offsets: true,
                ..Default::default()
            },
        )
    });
    timings.add("low band: decimate", decimated, 1);
    if let Ok(low) = &low {
        timings.merge("low band: ", &low.timings);
    }
    // The records' own rate is identified already; a low band that cannot be is left out.
    let low = low.ok()?;
    let below = LOW_BAND_USE * 0.5 / dt_low;
    let tol = era::physical::PhysicalParams::default().cluster_tol;
    let rate = 1.0 / dt / k as f64;
    let kept: Vec<era::physical::PhysicalMode> = low
        .physical_modes
        .into_iter()
        .filter(|m| m.frequency_hz < below)
        .map(|m| era::physical::PhysicalMode {
            sample_rate_hz: Some(rate),
            ..m
        })
        .collect();
    modes.retain(|m| {
        m.frequency_hz >= below
            && kept
                .iter()
                .all(|l| (l.frequency_hz - m.frequency_hz).abs() > tol * m.frequency_hz)
    });
    modes.extend(kept);
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    Some(LowBand {
        factor: k,
        sample_rate_hz: rate,
        below_hz: below,
        order: low.settings.order,
        observer_order: low.settings.observer_order,
    })
}

/// Runs `f` on the records low-passed (zero phase) and decimated by `k`
/// ([`lti::resample::decimate`]): what `identify --resample` identifies from.
pub fn with_decimated<T>(io: &[IoRecord<'_>], k: usize, f: impl FnOnce(&[IoRecord<'_>]) -> T) -> T {
    lti::with_mapped(io, |_, _, c| lti::resample::decimate(c, k), f)
}

/// The largest order the default order search sweeps.
pub const MAX_DEFAULT_ORDER: usize = 400;

/// The largest order of the default sweep on a Hankel matrix of `rows x cols`: half its
/// smaller side, at most [`MAX_DEFAULT_ORDER`]. Past half, a realization takes most of the
/// directions the Hankel matrix has, noise and all: the physical poles break up and the
/// noise lines up in columns of its own. On a 50,000-sample truss record at observer order
/// 200 (a `400 x 400` Hankel matrix, two outputs) the sweep to 368 rated five FE modes
/// consistent (13-252 Hz) and six columns that are none; to 200, twelve FE modes of 13-364
/// Hz and three others, in half the time of the whole identification
/// (`crates/sysid/tests/sweep.rs`, seed 31).
pub fn sweep_max(rows: usize, cols: usize) -> usize {
    (rows.min(cols) / 2).min(MAX_DEFAULT_ORDER)
}

/// [`sweep_max`] of the `alpha x beta`-block Hankel matrix of the Markov parameters `ys`.
fn sweep_max_of(ys: &[faer::Mat<f64>], alpha: usize, beta: usize) -> usize {
    let (q, r) = ys.first().map_or((0, 0), |y| (y.nrows(), y.ncols()));
    sweep_max(alpha * q, beta * r)
}

pub use era::stabilization::order_sweep;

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
    timings: &mut lti::timing::Timings,
) -> Result<Realized, SysidError> {
    let (alpha, beta) = (params.alpha.unwrap_or(1), params.beta.unwrap_or(1));
    // At least one state: the fallback order below takes one where the sweep has none (a
    // Hankel matrix of one row or column).
    let keep = sweep_max_of(ys, alpha, beta).max(1);
    let f = timings.time("era factor", || {
        era::Factored::new(ys, alpha, beta, Some(keep))
    })?;
    let s = &f.singular_values;
    let cliff = era::rounding_cliff(s);
    if let Some(n) = cliff.filter(|&n| n > f.max_order()) {
        // Noise-free data of more states than the sweep factors: realized on their own.
        let real = timings.time("era realize", || {
            era::realize(
                ys,
                &EraParams {
                    order: Some(n),
                    ..params.clone()
                },
            )
        })?;
        return Ok((real, None, None));
    }
    let swept = timings.time("era sweep", || sweep(&f, dt))?;
    let n = cliff.unwrap_or_else(|| {
        let fallback = era::choose_order(s).clamp(1, f.max_order().max(1));
        swept
            .as_ref()
            .and_then(|(st, _)| era::choose_order_stable(st, 0.9))
            .unwrap_or(fallback)
    });
    let real = timings.time("era realize", || f.realize(n))?;
    let (stab, eigen) = of_order(swept, n);
    Ok((real, stab, eigen))
}

/// A realization, its stabilization diagram where one was swept, and the eigendecomposition
/// of its `A` where the sweep made it.
type Realized = (
    era::Realization,
    Option<era::stabilization::Stabilization>,
    Option<lti::Eigen>,
);

/// The stabilization diagram of the default sweep ([`order_sweep`] to what `f` factors, at
/// most [`sweep_max`] of its Hankel matrix) with each order's eigendecomposition, or `None`
/// when no order sweeps.
fn sweep(f: &era::Factored, dt: f64) -> Result<Option<Swept>, SysidError> {
    let (rows, cols) = f.hankel_shape();
    let orders = order_sweep(f.max_order().min(sweep_max(rows, cols)));
    if orders.is_empty() {
        return Ok(None);
    }
    Ok(Some(era::stabilization::stabilization_keeping(
        f, &orders, dt,
    )?))
}

/// A stabilization diagram and the eigendecomposition of each of its orders' `A`.
type Swept = (era::stabilization::Stabilization, Vec<lti::Eigen>);

/// The real modal form [`simulation_nrmse`] simulates in, where the model's eigenvectors are
/// well conditioned (what the outputs measure does not matter at scale 1); from `eigen`, the
/// eigendecomposition of its `A`, where the sweep made it.
fn modal_form(model: &StateSpace, eigen: Option<&lti::Eigen>) -> Option<lti::drift::ModalForm> {
    let (measure, negative) = (
        lti::drift::OutputKind::Acceleration,
        lti::drift::NegativePoles::Keep,
    );
    match eigen {
        Some(e) => lti::drift::ModalForm::with_eigen(model, measure, negative, e),
        None => lti::drift::ModalForm::with_policy(model, measure, negative),
    }
    .ok()
}

/// The stabilization diagram of a sweep (where one was made) and the eigendecomposition it
/// made of order `n`'s `A`, if it swept `n`.
fn of_order(
    swept: Option<Swept>,
    n: usize,
) -> (
    Option<era::stabilization::Stabilization>,
    Option<lti::Eigen>,
) {
    match swept {
        Some((st, eigens)) => {
            let eigen = st
                .orders
                .iter()
                .position(|&o| o == n)
                .and_then(|at| eigens.into_iter().nth(at));
            (Some(st), eigen)
        }
        None => (None, None),
    }
}

/// Normalised RMS error of the model simulated from rest on each record's inputs: in real
/// modal coordinates ([`lti::drift::ModalForm::simulate`], `O(n)` per sample) when `modal`
/// is given ([`modal_form`]), else with the dense `A`.
fn simulation_nrmse(
    model: &StateSpace,
    modal: Option<&lti::drift::ModalForm>,
    records: &[IoRecord<'_>],
) -> Vec<f64> {
    let q = model.q();
    let (mut err, mut energy) = (vec![0.0; q], vec![0.0; q]);
    for rec in records {
        let y = match modal {
            Some(form) => form.simulate(rec.inputs),
            None => model.simulate(rec.inputs, None),
        };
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

#[cfg(test)]
mod tests {
    use super::*;

    fn low_band_of(outputs: &[Vec<f64>]) -> Option<usize> {
        let u = [vec![0.0; outputs[0].len()]];
        let u: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        let y: Vec<&[f64]> = outputs.iter().map(Vec::as_slice).collect();
        low_band_factor(&[IoRecord {
            inputs: &u,
            outputs: &y,
        }])
    }

    #[test]
    fn the_low_band_is_the_largest_octave_that_keeps_the_outputs_energy() {
        use std::f64::consts::PI;
        let n = 100_000;
        let sine = |f: f64| -> Vec<f64> {
            (0..n)
                .map(|i| 1.0 + (2.0 * PI * f * i as f64).sin())
                .collect()
        };
        // 0.02 cycles per sample: below the cut-off of k = 16 (0.025), above that of 32.
        assert_eq!(low_band_of(&[sine(0.02)]), Some(16));
        // Every output must keep its energy: one at 0.1 allows k = 2 (cut-off 0.2), not k = 4
        // (cut-off 0.1, the sine itself).
        assert_eq!(low_band_of(&[sine(0.02), sine(0.1)]), Some(2));
        // Broadband (a sine near the records' Nyquist frequency): none.
        assert_eq!(low_band_of(&[sine(0.02), sine(0.45)]), None);
        // Short records: 2000 samples left at least.
        let short: Vec<f64> = sine(0.02).into_iter().take(7000).collect();
        assert_eq!(low_band_of(&[short]), Some(2));
    }
}
