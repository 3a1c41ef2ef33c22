//! Following the structure's drift (method.md section 9): the frequency scale `s(t)` estimated
//! from the data, the detectors synthesized at it, and the structure verdict.
//!
//! The detector file keeps the model in real modal form ([`DriftModel`], the identified model
//! up to a change of coordinates), so that the detectors of the structure at scale `s`
//! (`G_s(p) = G(p / s)`, [`lti::drift`]) can be synthesized on demand: on a grid of scales
//! `1 + j h` ([`DriftOptions::step`]), each synthesized once and kept, with the coefficients
//! interpolated linearly in between (the residual is linear in them, so it interpolates too).
//!
//! The estimate is a Gauss-Newton fit of the pooled residual energy: with `e_i(s)` the
//! residuals at the current scale and `d_i = de_i / ds` (the difference of the two grid
//! points' residuals over `h`), each normalised by the actuator's healthy RMS,
//!
//! $$\hat s = s - \frac{\sum_i \sum_k e_i d_i}{\sum_i \sum_k d_i^2}$$
//!
//! over an exponentially weighted window ([`DriftOptions::window`] seconds), updated every
//! [`DriftOptions::update`] seconds. The scale moves toward `s_hat` only when it lies more
//! than [`DriftOptions::hysteresis`] standard errors away (the spread of the updates' own
//! estimates, batch means), by at most [`DriftOptions::rate`] per second, and never while an
//! actuator or sensor alarm is on: a fault's residual follows its signature, and a slowly
//! failing actuator must be explained by it, not absorbed as drift. While the only alarms on
//! are absorbed into a `change` the first search's rows opened, it moves only where the
//! scale explains the residual ([`Gate::Change`]). The first [`DriftOptions::acquire`] seconds find the scale by a search
//! over the grid (the structure may differ by several percent from the identified one on the
//! day), at least [`crate::monitor::FIRST_SEARCH_MIN_ROWS`] rows; their alarms are decided
//! once it ends, at the scale it found.
use crate::calibration::Calibration;
use imatrix::{Equations, SynthesisParams};
use lti::drift::{DriftError, ModalForm, OutputKind};
use lti::{Mat, StateSpace};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// The share of the window's residual energy a scale step must explain for the tracker to
/// move while only a `change` is on ([`Gate::Change`]). On the truss (a1, a4, design's
/// detector) with a tip batten (member 44) at 70% the step explained 0.25-0.29 (let move,
/// the tracker left the first search's 1.00425 for 1.00325, and shaker 1's alarm, its real
/// loss, ran 1.5 s longer); a scale 7e-4 off after a sensor fault inside the first search
/// (four sensors, a2 at 30% over 1-3 s, the truss at 0.99) 0.63-0.75.
pub const CHANGE_EXPLAINED: f64 = 0.5;

/// How much energy a scale step may leave, in healthy energies per row and residual, for the
/// tracker to move while only a `change` is on ([`Gate::Change`]): what is left must be
/// about healthy (twice the healthy RMS at most). On the truss (a1, a4, design's detector)
/// with a diagonal (member 20) at 70% the step explained 0.61 of the energy but left 187;
/// after a sensor fault inside the first search (a2 at 30% over 1-3 s, the truss at 0.99)
/// it left 2.1-2.5 (a1, a4) and 0.24-0.52 (four sensors). Damage that leaves less (member 45
/// at 70%: 2.4-3.3) is barred by [`CHANGE_EXPLAINED`] (the step explained 0.004-0.03 there).
pub const CHANGE_LEFT: f64 = 4.0;

/// What the alarms under way allow the drift tracker ([`Tracker::push`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gate {
    /// No alarm on: the scale follows its estimate.
    Open,
    /// Only actuator alarms absorbed into a structure alarm of kind `change` that the first
    /// search's rows opened (see `Pipeline::gate`): the scale
    /// moves only where the step explains [`CHANGE_EXPLAINED`] of the residual energy and
    /// leaves at most [`CHANGE_LEFT`] times the healthy energy.
    Change,
    /// An actuator alarm held or reported, or a sensor alarm: frozen, so that a failing
    /// actuator or sensor is never absorbed as drift.
    Frozen,
}

/// The model in real modal form, as the detector file keeps it (`"drift"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriftModel {
    /// What the outputs measure: `acceleration`, `velocity` or `displacement`.
    pub measure: String,
    /// One pole `[re, im]` per modal block (see [`lti::drift::ModalForm`]).
    pub poles: Vec<[f64; 2]>,
    /// `B` in modal coordinates, row by row.
    pub b: Vec<Vec<f64>>,
    /// `C` in modal coordinates, row by row.
    pub c: Vec<Vec<f64>>,
    /// `D`, row by row.
    pub d: Vec<Vec<f64>>,
    /// The frequency scales of the healthy calibration records, if calibrated with tracking.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub healthy: Option<HealthyScale>,
    /// What the scale is fitted to, as the calibration chose it (the output error unless the
    /// residuals' tracked healthy records gave a worst-actuator contrast more than
    /// [`FIT_CONTRAST_MARGIN`] times higher); absent in files written before the choice,
    /// which track with the residuals as they did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<ScaleFit>,
    /// The worst actuator's contrast on the healthy records tracked with each fit the
    /// calibration tried (both unless one was asked for): what [`DriftModel::fit`] was
    /// chosen by. Absent in files written before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_contrast: Option<FitContrast>,
    /// With the output error fitted: its healthy level, from the healthy records tracked;
    /// a window's error far above it is a structure alarm of kind `change`
    /// ([`crate::output_error::misfit_ratio`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub misfit: Option<crate::output_error::HealthyMisfit>,
    /// The calibration learnt on the residuals the tracking monitor sees (the detectors at
    /// each healthy record's tracked scale): what monitoring with tracking decides with. The
    /// detector's own `calibration` stays the one of the detectors as identified.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<TrackedCalibration>,
}

/// The worst actuator's contrast on the healthy records tracked with each fit
/// ([`DriftModel::fit_contrast`]); `None` for a fit not tried.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitContrast {
    /// With the scale fitted to the model's output error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output: Option<f64>,
    /// With the scale fitted to the residuals.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residuals: Option<f64>,
    /// Of the healthy records tracked with the output error asked for, how many it fitted
    /// (the others fell back to the residuals: the model simulated from rest does not
    /// reproduce their outputs). Tried beside the residuals and fitting none, the output
    /// error has no contrast of its own (`output` absent) and the residuals are the choice.
    /// Absent where the output error was not tried, and in files written before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output_fitted: Option<usize>,
}

/// The calibration of the tracking monitor: the full detectors' and each bank's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackedCalibration {
    /// The full detectors'.
    pub calibration: Calibration,
    /// Per actuator, the norm of the output coefficients of its detector at the healthy
    /// records' median scale: how strongly sensor noise reaches the residual the thresholds
    /// were learnt on ([`noise_factors`]). Written whenever calibration tracks the drift;
    /// empty in files written before (no factors).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub output_norms: Vec<f64>,
    /// Each sensor bank's, in bank order (empty without banks).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensor_banks: Vec<Calibration>,
    /// Per sensor bank (in bank order) and actuator, what `output_norms` is for the full
    /// detectors: the banks' thresholds are raised where their detectors at the tracked scale
    /// amplify sensor noise more. Empty in files written before it (no factors).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bank_output_norms: Vec<Vec<f64>>,
}

/// How many times higher the worst-actuator contrast of the healthy records tracked with
/// the residuals must be than with the output error for the calibration to choose the
/// residuals ([`DriftModel::fit`]). The output error locates a uniform drift where the
/// residuals' least is biased by the detectors' noise gain (the truss at 150 Hz with 1.5%
/// noise, design's a1, a4 detector: worst contrast 23.4 tracked by output error, 22.6 by the
/// residuals); where the modes drift unequally the family fits the outputs' dominant mode and
/// the detectors hear the rest (the flexible shake table, Sine_1p0 identifying, Northridge
/// held out: 7.5 by output error, 14.2 by the residuals).
pub const FIT_CONTRAST_MARGIN: f64 = 1.1;

/// The healthy range of the frequency scale that calibration learnt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HealthyScale {
    /// The median scale over the healthy records.
    pub median: f64,
    /// The healthy range: a structure alarm of kind `drift` outside it.
    pub low: f64,
    /// See `low`.
    pub high: f64,
}

/// The smallest half-width of the healthy range: a tenth of a percent.
pub const MIN_HEALTHY_HALF_WIDTH: f64 = 1e-3;

fn measure_name(m: OutputKind) -> &'static str {
    match m {
        OutputKind::Acceleration => "acceleration",
        OutputKind::Velocity => "velocity",
        OutputKind::Displacement => "displacement",
    }
}

fn rows(m: &Mat<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

fn matrix(rows: &[Vec<f64>], nrows: usize, ncols: usize, what: &str) -> Result<Mat<f64>, String> {
    if rows.len() != nrows || rows.iter().any(|r| r.len() != ncols) {
        return Err(format!("drift: {what} must be {nrows} x {ncols}"));
    }
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return Err(format!(
            "drift: {what} has a value that is not a finite number"
        ));
    }
    Ok(Mat::from_fn(nrows, ncols, |i, j| rows[i][j]))
}

impl DriftModel {
    /// The stored form of a modal form.
    pub fn new(form: &ModalForm) -> Self {
        Self {
            measure: measure_name(form.measure).into(),
            poles: form.poles.clone(),
            b: rows(&form.b),
            c: rows(&form.c),
            d: rows(&form.d),
            healthy: None,
            fit: None,
            fit_contrast: None,
            misfit: None,
            calibration: None,
        }
    }

    /// The modal form back, for a detector's channels; an error names the field.
    pub fn form(&self, eq: &Equations) -> Result<ModalForm, String> {
        let measure = match self.measure.as_str() {
            "acceleration" => OutputKind::Acceleration,
            "velocity" => OutputKind::Velocity,
            "displacement" => OutputKind::Displacement,
            other => {
                return Err(format!(
                    "drift: measure {other:?} is not acceleration, velocity or displacement"
                ))
            }
        };
        let n: usize = self
            .poles
            .iter()
            .map(|p| if p[1] == 0.0 { 1 } else { 2 })
            .sum();
        for p in &self.poles {
            if !(p[0].is_finite() && p[1].is_finite() && p[1] >= 0.0) {
                return Err(format!("drift: pole {p:?} is not [re, im] with im >= 0"));
            }
        }
        let (q, r) = (eq.outputs.len(), eq.inputs.len());
        Ok(ModalForm {
            dt: eq.dt,
            inputs: eq.inputs.clone(),
            outputs: eq.outputs.clone(),
            poles: self.poles.clone(),
            b: matrix(&self.b, n, r, "b")?,
            c: matrix(&self.c, q, n, "c")?,
            d: matrix(&self.d, q, r, "d")?,
            measure,
        })
    }

    /// Checks the stored form against the detector's channels.
    pub fn validate(&self, eq: &Equations) -> Result<(), String> {
        self.form(eq)?;
        if let Some(h) = &self.healthy {
            if !(h.low.is_finite() && h.high.is_finite() && h.low <= h.median && h.median <= h.high)
            {
                return Err(format!(
                    "drift: healthy range {}..{} around {} is not ordered",
                    h.low, h.high, h.median
                ));
            }
        }
        Ok(())
    }
}

/// Settings of the tracking.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriftOptions {
    /// Largest drift followed: scales within `1 +- range`. Default 0.05.
    pub range: f64,
    /// Grid step of the synthesized detectors, between which they are interpolated.
    /// Default 0.001 (the first search walks a coarser grid, [`SEARCH_STEP`]).
    pub step: f64,
    /// Time constant of the estimate, s. Default 10.
    pub window: f64,
    /// Time between updates of the scale, s. Default 0.5.
    pub update: f64,
    /// Fastest change of the scale, per second. Default 0.002 (0.2% per second).
    pub rate: f64,
    /// Standard errors the estimate must lie away before the scale moves. Default 2.
    pub hysteresis: f64,
    /// Seconds of data for the first search. Default 4.
    pub acquire: f64,
    /// What the scale is fitted to; `None` (the default): what the detector's calibration
    /// chose ([`DriftModel::fit`]), the residuals for a detector without a choice.
    pub fit: Option<ScaleFit>,
}

/// What the tracked scale is fitted to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScaleFit {
    /// The model's output error ([`crate::output_error`]) where the model, simulated from
    /// rest over the first search's rows, reproduces the outputs (its error at most
    /// [`crate::output_error::OUTPUT_FIT_MAX`] of their energy); else the residuals.
    Output,
    /// The full detectors' pooled residual energy, weighted by their healthy RMS.
    Residuals,
}

impl ScaleFit {
    /// Both fits.
    pub const ALL: [Self; 2] = [Self::Output, Self::Residuals];

    /// The fit's word in every file and front end: `"output"` or `"residuals"` (its serde
    /// name).
    pub fn name(self) -> &'static str {
        match self {
            Self::Output => "output",
            Self::Residuals => "residuals",
        }
    }

    /// The fit a front end's word names: `"output"`, `"residuals"`, or `"auto"` (`None`:
    /// what the detector's calibration chose). The error lists the words.
    pub fn from_name(name: &str) -> Result<Option<Self>, String> {
        if name == "auto" {
            return Ok(None);
        }
        Self::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .map(Some)
            .ok_or_else(|| {
                format!(
                    "{name:?} is not a fit: auto (the detector's choice), output (the model's output error) or residuals"
                )
            })
    }
}

impl Default for DriftOptions {
    fn default() -> Self {
        Self {
            range: 0.05,
            step: 0.001,
            window: 10.0,
            update: 0.5,
            rate: 0.002,
            hysteresis: 2.0,
            acquire: 4.0,
            fit: None,
        }
    }
}

impl DriftOptions {
    /// The grid indices the range reaches: scales `1 + j step` for `|j| <=` this (at least 1).
    pub fn reach(&self) -> i64 {
        ((self.range / self.step) + 1e-9).floor().max(1.0) as i64
    }

    /// Checks the values; the message names the setting.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("range", self.range),
            ("step", self.step),
            ("window", self.window),
            ("update", self.update),
            ("rate", self.rate),
            ("acquire", self.acquire),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("drift {name} {v} must be a positive number"));
            }
        }
        if self.range >= 0.5 {
            return Err(format!(
                "drift range {} must be below 0.5 (a scale of 0.5..1.5 at most)",
                self.range
            ));
        }
        if !(self.hysteresis.is_finite() && self.hysteresis >= 0.0) {
            return Err(format!(
                "drift hysteresis {} must be zero or positive",
                self.hysteresis
            ));
        }
        Ok(())
    }
}

/// Why the detectors at a scale cannot be built.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum GridError {
    /// The model has no frequency-scaled counterpart.
    #[error(transparent)]
    Drift(#[from] DriftError),
    /// The synthesis at the scale failed.
    #[error("the detectors at frequency scale {scale:.4}: {message}")]
    Synthesis {
        /// The scale.
        scale: f64,
        /// What went wrong.
        message: String,
    },
}

/// How many scales off the grid [`Grid::exact`] keeps the detectors of.
pub const EXACT_KEPT: usize = 8;

/// The sensor banks at a scale the monitor loads exactly (a rest, the first search's end) are
/// those of the nearest point of a grid this fraction of [`DriftOptions::step`] apart
/// ([`Grid::banks_near`]), the full detectors synthesized at the scale itself. A tracked
/// record rests at scales a few `1e-5` apart (design's four-sensor truss detector, 1%
/// softer: the first search's 0.990008, then rests at 0.989980 and 0.989992), and the banks
/// (one system per bank and actuator, `q - 1` sensors: the largest of a synthesis) were
/// most of a tracked run's cost: three bank syntheses of 180 ms each on a 60 s record of an
/// identified 292-state model. On the finer grid they are synthesized once there, and a
/// record near another's scale finds them kept ([`GridCache`]); what a scale's banks are
/// depends on the scale alone. Half of a tenth of the 0.001 step is a fortieth of the 0.2%
/// drift that raised false alarms before tracking.
pub const BANKS_STEP: f64 = 0.1;

/// How many points of the banks' finer grid [`Grid::banks_near`] keeps.
pub const BANKS_KEPT: usize = 8;

/// The detectors at one grid scale: the full ones and each bank's.
#[derive(Debug, Clone)]
pub struct GridPoint {
    /// The full detectors.
    pub full: Equations,
    /// One per sensor bank, in bank order.
    pub banks: Vec<Equations>,
}

/// The detectors on the grid of scales, synthesized on demand and kept.
#[derive(Debug)]
pub struct Grid {
    form: ModalForm,
    /// The full detectors' horizon, variant, cut-off and its taper, which every point keeps.
    full: (usize, imatrix::Variant, f64, f64),
    step: f64,
    /// Per bank, its horizon and the output it leaves out.
    banks: Vec<(usize, usize)>,
    cache: Mutex<BTreeMap<i64, Arc<GridPoint>>>,
    /// The detectors synthesized at scales off the grid ([`Grid::exact`]), by the scale's
    /// bits, the latest [`EXACT_KEPT`].
    exact: Mutex<VecDeque<(u64, Arc<GridPoint>)>>,
    /// The banks on their finer grid ([`Grid::banks_near`]), by index, the latest
    /// [`BANKS_KEPT`].
    fine_banks: Mutex<VecDeque<(i64, Arc<Vec<Equations>>)>>,
    /// How many sets of equations it synthesized (the full detectors, each bank).
    syntheses: AtomicUsize,
}

impl Clone for Grid {
    fn clone(&self) -> Self {
        Self {
            form: self.form.clone(),
            full: self.full,
            step: self.step,
            banks: self.banks.clone(),
            cache: Mutex::new(self.cache.lock().map(|c| c.clone()).unwrap_or_default()),
            exact: Mutex::new(self.exact.lock().map(|c| c.clone()).unwrap_or_default()),
            fine_banks: Mutex::new(
                self.fine_banks
                    .lock()
                    .map(|c| c.clone())
                    .unwrap_or_default(),
            ),
            syntheses: AtomicUsize::new(self.syntheses()),
        }
    }
}

impl Grid {
    /// The grid of the full detectors `full` with the drift model `model` and the sensor
    /// banks `banks` (each: the output it leaves out and its equations). Every point is
    /// synthesized from the drift model with the equations' horizon, variant and cut-off (and
    /// its taper, [`imatrix::SynthesisParams::taper`]),
    /// index 0 too: the equations given were synthesized from the identified model in its
    /// own coordinates, and the two differ where the interaction system is solved only in
    /// the least-squares sense (a rank cut-off depends on the coordinates). On the truss at
    /// 150 Hz with 1.5% noise (four sensors, design's model) the detectors at 1 and at the
    /// first grid point 0.1% away then differed by more than 0.1% of drift does, the slope
    /// between them was wrong, healthy records tracked 0.2% low and a sensor bank lit.
    pub fn new(
        full: &Equations,
        model: &DriftModel,
        banks: &[(usize, &Equations)],
        step: f64,
    ) -> Result<Self, String> {
        let form = model.form(full)?;
        Ok(Self {
            form,
            full: (full.horizon, full.variant, full.rel_tol, full.taper),
            step,
            banks: banks.iter().map(|(s, eq)| (eq.horizon, *s)).collect(),
            cache: Mutex::new(BTreeMap::new()),
            exact: Mutex::new(VecDeque::new()),
            fine_banks: Mutex::new(VecDeque::new()),
            syntheses: AtomicUsize::new(0),
        })
    }

    /// Grid step.
    pub fn step(&self) -> f64 {
        self.step
    }

    /// The drift model's modal form.
    pub fn form(&self) -> &ModalForm {
        &self.form
    }

    /// How many sets of equations it has synthesized: the full detectors and each bank count
    /// one each.
    pub fn syntheses(&self) -> usize {
        self.syntheses.load(Ordering::Relaxed)
    }

    /// The scale of grid index `j`.
    pub fn scale(&self, j: i64) -> f64 {
        1.0 + j as f64 * self.step
    }

    /// The detectors at grid index `j` (with the banks' when `banks`), synthesized the
    /// first time.
    pub fn point(&self, j: i64, banks: bool) -> Result<Arc<GridPoint>, GridError> {
        // A point synthesized without its banks is kept, and its full detectors reused.
        let cached = self.cache.lock().ok().and_then(|c| c.get(&j).cloned());
        if let Some(p) = &cached {
            if !banks || p.banks.len() == self.banks.len() {
                return Ok(p.clone());
            }
        }
        let point = Arc::new(self.synthesize(self.scale(j), cached.as_deref(), banks)?);
        if let Ok(mut c) = self.cache.lock() {
            c.insert(j, point.clone());
        }
        Ok(point)
    }

    /// The detectors at scale `s` exactly (with the banks' when `banks`): what the monitor
    /// runs once the scale rests and the first search's last steps fit, and the sensor-noise
    /// reach at the healthy records' median scale ([`output_norms`]); a grid point's own at a
    /// grid point's scale. The latest [`EXACT_KEPT`] scales off the grid are kept (a stream
    /// that drifts for days visits a new scale at every rest). What it returns depends on the
    /// scale alone, never on what was synthesized before: a grid can serve many records.
    pub fn exact(&self, s: f64, banks: bool) -> Result<Arc<GridPoint>, GridError> {
        // On a grid point: that point's.
        let j = ((s - 1.0) / self.step).round() as i64;
        if self.scale(j) == s {
            return self.point(j, banks);
        }
        let key = s.to_bits();
        let cached = self
            .exact
            .lock()
            .ok()
            .and_then(|c| c.iter().find(|(k, _)| *k == key).map(|(_, p)| p.clone()));
        if let Some(p) = &cached {
            if !banks || p.banks.len() == self.banks.len() {
                return Ok(p.clone());
            }
        }
        let point = Arc::new(self.synthesize(s, cached.as_deref(), banks)?);
        if let Ok(mut c) = self.exact.lock() {
            c.retain(|(k, _)| *k != key);
            if c.len() >= EXACT_KEPT {
                c.pop_front();
            }
            c.push_back((key, point.clone()));
        }
        Ok(point)
    }

    /// The full detectors at scale `s` as the scale fitted to the model's output error runs
    /// them at a rest: those of the nearest point of the banks' finer grid ([`BANKS_STEP`]),
    /// with that point's scale (a grid point's own where it is one). The output error's
    /// scale does not depend on the detectors, so nothing is fitted to them there; a record
    /// resting at scales a few `1e-5` apart loads one set. Kept as [`Grid::exact`] keeps.
    pub fn full_near(&self, s: f64) -> Result<(f64, Arc<GridPoint>), GridError> {
        let per = (1.0 / BANKS_STEP).round() as i64;
        let k = ((s - 1.0) / (BANKS_STEP * self.step)).round() as i64;
        if k % per == 0 {
            let j = k / per;
            return Ok((self.scale(j), self.point(j, false)?));
        }
        let at = 1.0 + k as f64 * (BANKS_STEP * self.step);
        Ok((at, self.exact(at, false)?))
    }

    /// The sensor banks at scale `s`: those of the nearest point of their finer grid, a
    /// [`BANKS_STEP`] of the grid step apart, with that point's scale; synthesized the first
    /// time (the latest [`BANKS_KEPT`] kept). Empty without banks.
    pub fn banks_near(&self, s: f64) -> Result<(f64, Arc<Vec<Equations>>), GridError> {
        let h = BANKS_STEP * self.step;
        let k = ((s - 1.0) / h).round() as i64;
        let at = 1.0 + k as f64 * h;
        if self.banks.is_empty() {
            return Ok((at, Arc::new(Vec::new())));
        }
        let kept = self
            .fine_banks
            .lock()
            .ok()
            .and_then(|c| c.iter().find(|(j, _)| *j == k).map(|(_, b)| b.clone()));
        if let Some(b) = kept {
            return Ok((at, b));
        }
        let banks = Arc::new(self.banks_of(&self.form.scaled(at)?, at)?);
        if let Ok(mut c) = self.fine_banks.lock() {
            if c.len() >= BANKS_KEPT {
                c.pop_front();
            }
            c.push_back((k, banks.clone()));
        }
        Ok((at, banks))
    }

    /// The scales off the grid whose detectors [`Grid::exact`] keeps, oldest first.
    pub fn exact_scales(&self) -> Vec<f64> {
        self.exact
            .lock()
            .map(|c| c.iter().map(|(k, _)| f64::from_bits(*k)).collect())
            .unwrap_or_default()
    }

    /// The detectors at `scale`, the full ones from `cached` when given.
    fn synthesize(
        &self,
        scale: f64,
        cached: Option<&GridPoint>,
        banks: bool,
    ) -> Result<GridPoint, GridError> {
        let model = self.form.scaled(scale)?;
        let full = match cached {
            Some(p) => p.full.clone(),
            None => {
                self.syntheses.fetch_add(1, Ordering::Relaxed);
                imatrix::synthesize(&model, &self.params(self.full.0))
                    .map_err(|e| synthesis_error(scale, &e))?
            }
        };
        let bank_eqs = if banks {
            self.banks_of(&model, scale)?
        } else {
            Vec::new()
        };
        Ok(GridPoint {
            full,
            banks: bank_eqs,
        })
    }

    /// The banks of `model`, the drift model at `scale`.
    fn banks_of(&self, model: &StateSpace, scale: f64) -> Result<Vec<Equations>, GridError> {
        use rayon::prelude::*;
        self.syntheses
            .fetch_add(self.banks.len(), Ordering::Relaxed);
        self.banks
            .par_iter()
            .map(|&(horizon, s)| {
                let reduced = imatrix::banks::without_sensor(model, s)
                    .map_err(|e| synthesis_error(scale, &e))?;
                imatrix::synthesize(&reduced, &self.params(horizon))
                    .map_err(|e| synthesis_error(scale, &e))
            })
            .collect()
    }

    /// The synthesis settings of every point at `horizon`: the full detectors' variant and
    /// cut-off with its taper.
    fn params(&self, horizon: usize) -> SynthesisParams {
        let (_, variant, rel_tol, taper) = self.full;
        SynthesisParams {
            horizon: Some(horizon),
            variant: Some(variant),
            rel_tol,
            taper,
            ..SynthesisParams::default()
        }
    }

    /// Whether this grid's full detectors are those of the grid [`Grid::new`] makes of these
    /// arguments, whatever the banks: the same modal form, full detectors' horizon, variant,
    /// cut-off and taper, and step.
    fn same_full(&self, full: &Equations, model: &DriftModel, step: f64) -> bool {
        self.step == step
            && self.full == (full.horizon, full.variant, full.rel_tol, full.taper)
            && model.form(full).is_ok_and(|f| f == self.form)
    }

    /// Keeps `other`'s full detectors at the grid points this grid has not synthesized, where
    /// the two grids' full detectors are the same ([`Grid::same_full`]: what a grid point's
    /// full detectors are depends on its scale, the modal form and the full detectors'
    /// settings alone); the banks are synthesized here when asked for. How many points were
    /// taken.
    pub fn adopt_full(&self, other: &Grid) -> usize {
        if std::ptr::eq(self, other)
            || self.step != other.step
            || self.full != other.full
            || self.form != other.form
        {
            return 0;
        }
        let theirs: Vec<(i64, Equations)> = match other.cache.lock() {
            Ok(c) => c.iter().map(|(j, p)| (*j, p.full.clone())).collect(),
            Err(_) => return 0,
        };
        let Ok(mut mine) = self.cache.lock() else {
            return 0;
        };
        let mut taken = 0;
        for (j, full) in theirs {
            mine.entry(j).or_insert_with(|| {
                taken += 1;
                Arc::new(GridPoint {
                    full,
                    banks: Vec::new(),
                })
            });
        }
        taken
    }

    /// Whether this is the grid [`Grid::new`] makes of these arguments: the same modal form,
    /// full detectors' horizon, variant, cut-off and taper, banks and step (the coefficients of the
    /// equations given are not used: every point is synthesized from the modal form).
    pub fn matches(
        &self,
        full: &Equations,
        model: &DriftModel,
        banks: &[(usize, &Equations)],
        step: f64,
    ) -> bool {
        self.banks.len() == banks.len()
            && self
                .banks
                .iter()
                .zip(banks)
                .all(|(&(h, s), (bs, eq))| h == eq.horizon && s == *bs)
            && self.same_full(full, model, step)
    }
}

/// The synthesis at `scale` failed with `e`.
fn synthesis_error(scale: f64, e: &dyn std::fmt::Display) -> GridError {
    GridError::Synthesis {
        scale,
        message: e.to_string(),
    }
}

/// One detector's drift grid, kept across the records it monitors
/// ([`crate::monitor::Monitor::with_drift_cached`]): the grid points and exact scales one
/// record synthesized serve the next, so that an archive of records monitored with one
/// detector pays the syntheses of the scales they share once (an identified 292-state
/// model's detectors cost 35 ms each, its four banks 180 ms). A record's results never
/// depend on what the cache holds: [`Grid::point`], [`Grid::exact`] and [`Grid::banks_near`]
/// depend on the scale alone. A detector other than the one the grid was made for gets a new
/// grid ([`Grid::matches`]).
#[derive(Debug, Default)]
pub struct GridCache {
    grid: Mutex<Option<Arc<Grid>>>,
}

impl Clone for GridCache {
    /// A copy of the grid kept and everything it holds, apart from this one from then on.
    fn clone(&self) -> Self {
        Self {
            grid: Mutex::new(self.kept().map(|g| Arc::new((*g).clone()))),
        }
    }
}

impl GridCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// A cache holding `grid`: a grid of the same full detectors and other banks made from
    /// it takes its full detectors ([`GridCache::grid`]). Design hands a detector's build the
    /// grid its held-out scale was estimated on, without banks.
    pub fn seeded(grid: Arc<Grid>) -> Self {
        Self {
            grid: Mutex::new(Some(grid)),
        }
    }

    /// The grid of these arguments ([`Grid::new`]): the one kept if it [`Grid::matches`]
    /// them, else a new one, kept in its place, with the full detectors of the one it
    /// replaces where they are the same ([`Grid::adopt_full`]: a grid of other banks).
    pub fn grid(
        &self,
        full: &Equations,
        model: &DriftModel,
        banks: &[(usize, &Equations)],
        step: f64,
    ) -> Result<Arc<Grid>, String> {
        let mut kept = self.grid.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(g) = kept.as_ref() {
            if g.matches(full, model, banks, step) {
                return Ok(g.clone());
            }
        }
        let g = Arc::new(Grid::new(full, model, banks, step)?);
        if let Some(old) = kept.as_ref() {
            g.adopt_full(old);
        }
        *kept = Some(g.clone());
        Ok(g)
    }

    /// The grid kept, if any.
    pub fn kept(&self) -> Option<Arc<Grid>> {
        self.grid.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

/// `lo + w (hi - lo)`, coefficient by coefficient (the shapes are the same: one synthesis
/// setting at every scale).
pub fn blend(lo: &Equations, hi: &Equations, w: f64) -> Equations {
    let mut out = lo.clone();
    if w == 0.0 {
        return out;
    }
    for (o, h) in out.actuators.iter_mut().zip(&hi.actuators) {
        for (a, ah) in o.a.iter_mut().zip(&h.a) {
            for (x, xh) in a.iter_mut().zip(ah) {
                *x += w * (xh - *x);
            }
        }
        for (b, bh) in o.b.iter_mut().zip(&h.b) {
            *b += w * (bh - *b);
        }
    }
    out
}

/// Per actuator, the norm of its detector's output coefficients `a`: white sensor noise of
/// one level on every output reaches the residual in proportion to it.
pub fn output_norms(eq: &Equations) -> Vec<f64> {
    eq.actuators
        .iter()
        .map(|a| a.a.iter().flatten().map(|v| v * v).sum::<f64>().sqrt())
        .collect()
}

/// Per actuator, the factor on its threshold for detectors whose output-coefficient norms
/// are `now`, against `calibrated` (those the thresholds were learnt with): their ratio
/// where it exceeds 1, else 1. The detectors of a softer structure amplify sensor noise more
/// (on the truss, 1.2-1.6 times between scales 1.015 and 1), and thresholds learnt at the
/// stiffer one then let the noise through as alarms; the thresholds are never lowered (the
/// residual is not sensor noise alone).
pub fn noise_factors(now: &[f64], calibrated: &[f64]) -> Vec<f64> {
    now.iter()
        .zip(calibrated)
        .map(|(n, c)| if *c > 0.0 { (n / c).max(1.0) } else { 1.0 })
        .collect()
}

/// `(hi - lo) / h`: the derivative of the coefficients with the scale.
pub fn slope(lo: &Equations, hi: &Equations, h: f64) -> Equations {
    let mut out = lo.clone();
    for (o, (l, u)) in out
        .actuators
        .iter_mut()
        .zip(lo.actuators.iter().zip(&hi.actuators))
    {
        for (a, (al, au)) in o.a.iter_mut().zip(l.a.iter().zip(&u.a)) {
            for (x, (xl, xu)) in a.iter_mut().zip(al.iter().zip(au)) {
                *x = (xu - xl) / h;
            }
        }
        for (b, (bl, bu)) in o.b.iter_mut().zip(l.b.iter().zip(&u.b)) {
            *b = (bu - bl) / h;
        }
    }
    out
}

/// The structure alarms: kind `drift` while the scale is outside its healthy range, kind
/// `change` for a local change it cannot follow ([`crate::local_change`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StructureAlarm {
    /// Start, s.
    pub start: f64,
    /// End, s (`None` while on).
    pub end: Option<f64>,
    /// `drift` (the scale left its healthy range) or `change` (every actuator lit, no
    /// signature explaining it: [`crate::local_change`]).
    pub kind: String,
    /// The scale furthest from the healthy range during the alarm.
    pub frequency_scale: f64,
}

/// `alarms` (by start) with the `change` alarms that overlap merged into one: the residuals'
/// verdict ([`crate::local_change`]) and the output error's
/// ([`crate::output_error::MISFIT_CHANGE`]) see the same change. The merged alarm keeps the
/// first one's scale.
pub fn merged_changes(alarms: Vec<StructureAlarm>) -> Vec<StructureAlarm> {
    let mut out: Vec<StructureAlarm> = Vec::with_capacity(alarms.len());
    for a in alarms {
        if a.kind == "change" {
            if let Some(last) = out.iter_mut().rev().find(|b| b.kind == "change") {
                if last.end.is_none_or(|e| a.start <= e) {
                    last.end = match (last.end, a.end) {
                        (Some(x), Some(y)) => Some(x.max(y)),
                        _ => None,
                    };
                    continue;
                }
            }
        }
        out.push(a);
    }
    out
}

/// One point of the tracked scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalePoint {
    /// Time, s.
    pub t: f64,
    /// The scale the detectors run at.
    pub scale: f64,
    /// The 95% interval of the estimate, widened to hold `scale`.
    pub ci: [f64; 2],
}

/// The tracker's state between samples: sums over the current update and the weighted
/// window, the scale and its history.
#[derive(Debug, Clone)]
pub struct Tracker {
    opts: DriftOptions,
    /// Per actuator, `1 / healthy_rms^2`.
    weight: Vec<f64>,
    update_samples: usize,
    forget: f64,
    /// Samples pushed into the current update.
    in_update: usize,
    /// Current update's `(sum e d, sum d^2, sum e^2)`, and the rows summed.
    block: (f64, f64, f64),
    block_rows: usize,
    /// The window's, and its weighted count of rows.
    acc: (f64, f64, f64),
    rows: f64,
    /// Batch means of the updates' own estimates (weighted mean and mean square, weight).
    means: (f64, f64, f64),
    /// The scale the detectors run at, and the latest estimate with its standard error.
    scale: f64,
    estimate: f64,
    se: f64,
    /// The first search's standard error: the verdict's until the updates give their own.
    first_se: f64,
    /// Whether the first search is done.
    acquired: bool,
    healthy: Option<HealthyScale>,
    alarm: Option<StructureAlarm>,
    alarms: Vec<StructureAlarm>,
    series: Vec<ScalePoint>,
    /// The structure alarm changes of the last push.
    changed: Option<bool>,
    /// Whether a structure alarm of kind `change` is on ([`Tracker::set_change`]).
    change_on: bool,
}

impl Tracker {
    /// A tracker for a detector's calibration (the healthy RMS of each residual) at sample
    /// time `dt`, with the healthy range if calibrated.
    pub fn new(
        opts: DriftOptions,
        cal: &Calibration,
        dt: f64,
        healthy: Option<HealthyScale>,
    ) -> Self {
        let update_samples = ((opts.update / dt).round() as usize).max(1);
        Self {
            opts,
            weight: cal
                .actuators
                .iter()
                .map(|a| 1.0 / (a.healthy_rms * a.healthy_rms).max(1e-300))
                .collect(),
            update_samples,
            forget: (-opts.update / opts.window).exp(),
            in_update: 0,
            block: (0.0, 0.0, 0.0),
            block_rows: 0,
            acc: (0.0, 0.0, 0.0),
            rows: 0.0,
            means: (0.0, 0.0, 0.0),
            scale: 1.0,
            estimate: 1.0,
            se: f64::INFINITY,
            first_se: f64::INFINITY,
            acquired: false,
            healthy,
            alarm: None,
            alarms: Vec::new(),
            series: Vec::new(),
            changed: None,
            change_on: false,
        }
    }

    /// Whether a structure alarm of kind `change` is on: no `drift` comes on then (the scale
    /// that best explains a local change is not a drift of the whole structure; one on
    /// stays on).
    pub fn set_change(&mut self, on: bool) {
        self.change_on = on;
    }

    /// Per actuator, the weight `1 / healthy_rms^2` of its residual in the fit (or what
    /// [`Tracker::set_weights`] set).
    pub fn weights(&self) -> &[f64] {
        &self.weight
    }

    /// Fits other errors than the residuals, one weight each (the model's output errors,
    /// [`crate::output_error`]): [`Tracker::push`] then takes them. Before any push.
    pub fn set_weights(&mut self, weight: Vec<f64>) {
        self.weight = weight;
    }

    /// Samples left in the current update (the filters' coefficients hold until then).
    pub fn left_in_update(&self) -> usize {
        self.update_samples - self.in_update
    }

    /// Rows per update of the scale.
    pub fn update_rows(&self) -> usize {
        self.update_samples
    }

    /// Whether the first search is done.
    pub fn acquired(&self) -> bool {
        self.acquired
    }

    /// The scale the detectors run at.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The interval the series shows ([`Tracker::series`], the `--structure` file, the plot,
    /// the stream): [`Tracker::ci`], but while the updates do not yet give their own standard
    /// error (the first three after the first search, however long frozen before), the
    /// first search's about the latest estimate, widened to hold the scale in use, rather
    /// than the whole range: every tracked record's series (the `--structure` file, Python's
    /// structure table) had an interval of +-5% there, three rows 0.5 s apart. The drift
    /// verdict keeps [`Tracker::ci`].
    pub fn shown_ci(&self) -> [f64; 2] {
        let h = 1.96 * self.first_se;
        if self.se.is_finite() || !h.is_finite() {
            return self.ci();
        }
        [
            (self.estimate - h).min(self.scale),
            (self.estimate + h).max(self.scale),
        ]
    }

    /// The latest estimate's 95% interval, widened to hold the scale in use (which moves
    /// toward the estimate only past the hysteresis, at the rate limit).
    pub fn ci(&self) -> [f64; 2] {
        let h = 1.96 * self.se;
        if h.is_finite() {
            [
                (self.estimate - h).min(self.scale),
                (self.estimate + h).max(self.scale),
            ]
        } else {
            [self.scale - self.opts.range, self.scale + self.opts.range]
        }
    }

    /// The scale at each update so far.
    pub fn series(&self) -> &[ScalePoint] {
        &self.series
    }

    /// The structure alarms so far (one still on has no end).
    pub fn alarms(&self) -> Vec<StructureAlarm> {
        let mut all = self.alarms.clone();
        all.extend(self.alarm.clone());
        all
    }

    /// The structure alarm under way.
    pub fn alarm_on(&self) -> bool {
        self.alarm.is_some()
    }

    /// `Some(true)` if a structure alarm came on at the last update, `Some(false)` if one
    /// ended.
    pub fn changed(&self) -> Option<bool> {
        self.changed
    }

    /// The range the scale may follow, about 1 (`DriftOptions::range`).
    pub fn range(&self) -> f64 {
        self.opts.range
    }

    /// The first search's result at `t`: the scale the detectors start at, the search's
    /// estimate and its standard error (infinite when unknown).
    pub fn set_acquired(&mut self, t: f64, scale: f64, estimate: f64, se: f64) {
        self.scale = scale;
        self.estimate = estimate;
        self.se = se;
        self.first_se = se;
        self.acquired = true;
        self.verdict(t);
        self.series.push(ScalePoint {
            t,
            scale,
            ci: self.ci(),
        });
    }

    /// One sample's residuals `e` at the current scale and their slopes `d`. Returns the
    /// new scale when an update moved it. `gate`: what the alarms under way allow.
    pub fn push(&mut self, t: f64, e: &[f64], d: &[f64], gate: Gate) -> Option<f64> {
        self.changed = None;
        let frozen = gate == Gate::Frozen;
        if !frozen {
            for ((e, d), w) in e.iter().zip(d).zip(&self.weight) {
                self.block.0 += w * e * d;
                self.block.1 += w * d * d;
                self.block.2 += w * e * e;
            }
            self.block_rows += 1;
        }
        self.in_update += 1;
        if self.in_update < self.update_samples {
            return None;
        }
        self.in_update = 0;
        let block = std::mem::take(&mut self.block);
        let block_rows = std::mem::take(&mut self.block_rows);
        let mut moved = None;
        if !frozen && block.1 > 0.0 {
            let f = self.forget;
            self.acc = (
                f * self.acc.0 + block.0,
                f * self.acc.1 + block.1,
                f * self.acc.2 + block.2,
            );
            self.rows = f * self.rows + block_rows as f64;
            // The update's own estimate, for the spread (batch means).
            let own = self.scale - block.0 / block.1;
            let m = &mut self.means;
            *m = (f * m.0 + own, f * m.1 + own * own, f * m.2 + 1.0);
            let target = self.scale - self.acc.0 / self.acc.1;
            let (mean, ms, n) = (m.0 / m.2, m.1 / m.2, m.2);
            let var = (ms - mean * mean).max(0.0);
            self.se = if n >= 3.0 {
                (var / n).sqrt()
            } else {
                f64::INFINITY
            };
            self.estimate = target;
            let gap = target - self.scale;
            // Under a change the residuals are mostly the change's, not the family's, and
            // the Gauss-Newton step points anywhere: the scale moves only where the step
            // explains at least `CHANGE_EXPLAINED` of the window's residual energy and leaves
            // at most `CHANGE_LEFT` times the healthy energy per row and residual (the
            // weights make that 1): a scale slightly off, as a sensor fault inside the first
            // search leaves it.
            let a = self.acc;
            let family = gate != Gate::Change || {
                let explained = a.0 * a.0 / a.1;
                let per_row = (self.rows * self.weight.len() as f64).max(1.0);
                explained >= CHANGE_EXPLAINED * a.2 && a.2 - explained <= CHANGE_LEFT * per_row
            };
            if self.se.is_finite() && gap.abs() > self.opts.hysteresis * self.se && family {
                let limit = self.opts.rate * self.opts.update;
                let step = gap.clamp(-limit, limit);
                let new = (self.scale + step).clamp(1.0 - self.opts.range, 1.0 + self.opts.range);
                if new != self.scale {
                    let delta = new - self.scale;
                    // The window's sums at the new scale (e -> e + delta d).
                    let a = self.acc;
                    self.acc = (
                        a.0 + delta * a.1,
                        a.1,
                        a.2 + 2.0 * delta * a.0 + delta * delta * a.1,
                    );
                    self.scale = new;
                    moved = Some(new);
                }
            }
        }
        self.verdict(t);
        self.series.push(ScalePoint {
            t,
            scale: self.scale,
            ci: self.shown_ci(),
        });
        moved
    }

    /// The drift verdict at `t`: on once the scale is outside the healthy range and so is
    /// its 95% interval (the estimate's, widened to hold the scale in use: the first
    /// search's, then the updates' once they give their own standard error), off once the
    /// scale is back inside. On the truss the interval is hundredths of a percent wide and
    /// changes nothing; the Section III system's first search (40 samples at 0.1 s) has a
    /// standard error of 0.0065, and undrifted records of it, starting 0.05-0.1% above a
    /// healthy range learnt on one record, raised `drift` over 4.3-15.8 and 4.3-32.3 s.
    fn verdict(&mut self, t: f64) {
        let Some(h) = self.healthy else {
            return;
        };
        let s = self.scale;
        let se = match (self.se.is_finite(), self.means.2 == 0.0) {
            (true, _) => self.se,
            (false, true) => self.first_se,
            (false, false) => f64::INFINITY,
        };
        let half = 1.96 * se;
        let beyond = half.is_finite()
            && ((self.estimate + half).max(s) < h.low || (self.estimate - half).min(s) > h.high);
        let outside = if self.alarm.is_some() {
            s < h.low || s > h.high
        } else {
            beyond && !self.change_on
        };
        match (&mut self.alarm, outside) {
            (None, true) => {
                self.alarm = Some(StructureAlarm {
                    start: t,
                    end: None,
                    kind: "drift".into(),
                    frequency_scale: s,
                });
                self.changed = Some(true);
            }
            (Some(a), true) => {
                if (s - h.median).abs() > (a.frequency_scale - h.median).abs() {
                    a.frequency_scale = s;
                }
            }
            (Some(_), false) => {
                if let Some(mut a) = self.alarm.take() {
                    a.end = Some(t);
                    self.alarms.push(a);
                }
                self.changed = Some(false);
            }
            (None, false) => {}
        }
    }
}

/// The first search: the grid index and scale that minimise the pooled, weighted residual
/// energy `J(s)` of the full detectors over the buffered rows. `energy(j)` computes `J` at
/// grid index `j`. From the lowest of the points up to two steps from 0, walks toward lower
/// energy with doubling steps until it rises (or the range ends), evaluates every point the
/// steps went over and goes on from the lowest point so far one step at a time while the
/// energy falls; then, when the lowest energy found is above `scan_above` (or always, without
/// it), evaluates every grid point and keeps the lowest if that is below `scan_above` (else
/// the walk's: see below); then fits a parabola through the best and its neighbours. The
/// walk alone is enough near the identified scale; farther away `J` is not unimodal on the
/// grid (lightly damped modes: on the truss 2% from the model it has local minima every 1%),
/// and the walk stops at the first.
pub fn search(
    jmax: i64,
    step: f64,
    scan_above: Option<f64>,
    energy: impl FnMut(i64) -> Result<f64, GridError>,
) -> Result<f64, GridError> {
    Ok(search_held(jmax, step, scan_above, energy)?.0)
}

/// [`search`], and, where no grid point is below `scan_above`, the energy at the model's
/// scale (index 0): then no scale of the family explains the residuals, and
/// [`estimate_scale`] keeps the scale it refines only where it explains enough of that
/// energy ([`holds_model`]).
pub fn search_held(
    jmax: i64,
    step: f64,
    scan_above: Option<f64>,
    mut energy: impl FnMut(i64) -> Result<f64, GridError>,
) -> Result<(f64, Option<f64>), GridError> {
    let mut seen: BTreeMap<i64, f64> = BTreeMap::new();
    let mut eval = |j: i64, seen: &mut BTreeMap<i64, f64>| -> Result<f64, GridError> {
        if let Some(v) = seen.get(&j) {
            return Ok(*v);
        }
        let v = energy(j)?;
        seen.insert(j, v);
        Ok(v)
    };
    let e0 = eval(0, &mut seen)?;
    let mut nowhere = None;
    // The points one and two steps either side, and the walk from the lowest: the energy
    // has local minima about 1% apart (lightly damped modes), one of them often next to the
    // model's (the truss 1% softer at a 150 Hz shaker band with 1.5% noise, design's a1, a4
    // detector: 2.8e4 at 0.99, the truth, 5.1e4 at 1.001, and 5.7e4 and 8.3e4 at 0.995 and
    // 1.005, where a walk from the nearest two stopped).
    let mut best = (0i64, e0);
    for j in [1i64, -1, 2, -2] {
        if j.abs() <= jmax.max(1) {
            let v = eval(j, &mut seen)?;
            if v < best.1 {
                best = (j, v);
            }
        }
    }
    let dir = match best.0 {
        0 if seen[&1] < seen[&-1] => 1,
        0 => -1,
        j => j.signum(),
    };
    if best.0 != 0 {
        let mut jump = 2;
        loop {
            let j = (best.0 + dir * jump).clamp(-jmax, jmax);
            if j == best.0 {
                break;
            }
            let v = eval(j, &mut seen)?;
            if v < best.1 {
                best = (j, v);
                jump *= 2;
            } else if jump > 1 {
                jump /= 2;
            } else {
                break;
            }
        }
        // The doubling steps can step over the minimum: on the truss 2% stiffer with a
        // 100 Hz shaker band (design's a1, a4 detector) they went from 1.015 to 1.035 and
        // ended at 1.045, two local minima 2e4 high, past the truth's 1.02 at 460. Every
        // point between the model's and the walk's end is evaluated, and the lowest of them
        // taken, then single steps downhill from it.
        for k in 1..best.0.abs() {
            eval(dir * k, &mut seen)?;
        }
        best = seen
            .iter()
            .filter(|(j, _)| **j * dir > 0 && j.abs() <= best.0.abs())
            .map(|(j, v)| (*j, *v))
            .fold(best, |b, p| if p.1 < b.1 { p } else { b });
        loop {
            let mut next = best;
            for j in [best.0 - 1, best.0 + 1] {
                if j.abs() <= jmax {
                    let v = eval(j, &mut seen)?;
                    if v < next.1 {
                        next = (j, v);
                    }
                }
            }
            if next.0 == best.0 {
                break;
            }
            best = next;
        }
    }
    if scan_above.is_none_or(|x| best.1 > x) {
        let walked = best;
        for j in -jmax..=jmax {
            let v = eval(j, &mut seen)?;
            if v < best.1 {
                best = (j, v);
            }
        }
        // Nowhere below the bar: no scale of the family explains the residuals (a local
        // change such as damage), and the lowest point is wherever the change's residual
        // happens to be least, often at the range's end (the truss with a tip batten,
        // member 44, at 70%: 1.045 of 0.95..1.05, its bending modes unchanged). The lowest
        // point nearest the model stands: the walk's, one grid point at a time (its doubling
        // steps ran to the range's end on the same truss with four sensors, the energy
        // falling all the way, 4.5e6 there against 1.9e7 at the first point and a bar of
        // 2e5).
        if scan_above.is_some_and(|x| best.1 > x) {
            best = walked;
            if walked.0 != 0 {
                let mut at = (dir, eval(dir, &mut seen)?);
                while at.0 != walked.0 {
                    let v = eval(at.0 + dir, &mut seen)?;
                    if v >= at.1 {
                        break;
                    }
                    at = (at.0 + dir, v);
                }
                best = at;
            }
            nowhere = Some(e0);
        }
    }
    let j = best.0;
    let (lo, hi) = ((j - 1).max(-jmax), (j + 1).min(jmax));
    let (el, ec, eh) = (
        eval(lo, &mut seen)?,
        eval(j, &mut seen)?,
        eval(hi, &mut seen)?,
    );
    // Parabola through the three (at -1, 0, +1 steps), its vertex kept within them.
    let mut offset = 0.0;
    let curvature = el - 2.0 * ec + eh;
    if lo < j && j < hi && curvature > 0.0 {
        offset = (0.5 * (el - eh) / curvature).clamp(-1.0, 1.0);
    }
    Ok((1.0 + (j as f64 + offset) * step, nowhere))
}

/// Whether the first search holds the model's scale: no grid point was below its bar (`e0`,
/// the energy at the model's scale, given) and the scale it refined leaves `energy`, more
/// than [`CHANGE_EXPLAINED`] of `e0`: it explains too little for a drift (a local change,
/// not a drift: the truss with a tip batten, member 44, at 70%, its bending modes
/// unchanged, read 1.0043-1.0091 with design's detectors, a `drift` alarm beside the
/// `change`, the energy there 5% under the model's; on 36 damaged records the scale is now
/// within 0.001 of 1 on 31, before on 14). A record between the coarse walk's points (0.998,
/// 0.2% off, the 0.005 walk's 1 and 0.995 both above the bar) is refined to where its energy
/// is healthy, and kept: judged on the walk's point alone, it was held at 1.
pub fn holds_model(e0: Option<f64>, energy: f64) -> bool {
    e0.is_some_and(|e0| e0 - energy < CHANGE_EXPLAINED * e0)
}

/// How many times the healthy residual energy the first search's walk may end at before
/// the whole grid is searched ([`search`]): a residual RMS five times the healthy one, which
/// lights every residual (the truss's wrong local minima, 2% off, were 400 times it). Each
/// scan synthesizes every grid point, seconds for a large detector.
pub const SCAN_ABOVE_HEALTHY: f64 = 25.0;

/// A record's outputs and inputs, one slice per channel.
pub type Channels<'a> = (&'a [&'a [f64]], &'a [&'a [f64]]);

/// Whether the scale fitted to the model's output error, `by_output`, holds against the
/// residuals' least, `by_residuals`: the full detectors' pooled inverse squared contrast
/// over `records` at the former (synthesized at it) is at most [`FIT_CONTRAST_MARGIN`]
/// squared times that at the latter. The monitor's first search and design's held-out scale
/// take the output error's scale only then.
pub fn output_scale_holds(
    grid: &Grid,
    by_output: f64,
    by_residuals: f64,
    records: &[Channels<'_>],
) -> Result<bool, String> {
    let ratio = inverse_contrast(grid, by_output, records)?
        / inverse_contrast(grid, by_residuals, records)?.max(f64::MIN_POSITIVE);
    Ok(ratio <= FIT_CONTRAST_MARGIN * FIT_CONTRAST_MARGIN)
}

/// The full detectors' pooled inverse squared contrast at scale `s` (synthesized at it) over
/// `records`: the sum over records and actuators of each residual's energy over its
/// signature's.
fn inverse_contrast(grid: &Grid, s: f64, records: &[Channels<'_>]) -> Result<f64, String> {
    let point = grid.exact(s, false).map_err(|e| e.to_string())?;
    let energy = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
    let mut sum = 0.0;
    for (outs, ins) in records {
        let e = imatrix::residuals(&point.full, outs, ins).map_err(|e| e.to_string())?;
        let sig = imatrix::signatures(&point.full, ins).map_err(|e| e.to_string())?;
        sum += e
            .iter()
            .zip(&sig)
            .map(|(e, s)| energy(e) / energy(s).max(f64::MIN_POSITIVE))
            .sum::<f64>();
    }
    Ok(sum)
}

/// What [`estimate_scale`] found: the scale, and the sums of its last Gauss-Newton step for
/// the scale's spread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleEstimate {
    /// The frequency scale.
    pub scale: f64,
    /// `sum w d^2`: the weighted slopes' energy (the scale's information).
    pub information: f64,
    /// `sum w e^2`: the weighted residual energy there.
    pub energy: f64,
    /// The residual samples summed (over the actuators).
    pub samples: usize,
}

impl ScaleEstimate {
    /// The standard error of the scale, `sqrt(sigma^2 c / sum w d^2)` with `sigma^2` the
    /// weighted residual's mean square and `c` the samples per independent one of the
    /// residual (coloured: about the energy test's window over its degrees of freedom).
    /// Infinite without information.
    pub fn se(&self, correlation: f64) -> f64 {
        if self.information > 0.0 && self.samples > 0 {
            (self.energy / self.samples as f64 * correlation.max(1.0) / self.information).sqrt()
        } else {
            f64::INFINITY
        }
    }
}

/// Gauss-Newton steps of [`estimate_scale`] with the detectors synthesized at the scale
/// itself, after those on the interpolated family. On the truss (design's a1, a2 and a2, a4
/// detectors, grid 0.001) the interpolated fit ended 0.4-1e-4 off for records halfway
/// between grid points, and two steps more brought it within 2e-5.
pub const EXACT_STEPS: usize = 2;

/// Spacing of the first search's grid points: every detector grid point this far apart is
/// walked ([`search`]), the finer grid ([`DriftOptions::step`]) serving the Gauss-Newton
/// steps after it. On the truss the residual energy's minimum about the true scale is
/// 0.005-0.01 wide, so the walk does not step over it.
pub const SEARCH_STEP: f64 = 0.005;

/// Grid steps between the first search's points: [`SEARCH_STEP`] over the grid step, at
/// least 1.
pub fn search_stride(step: f64) -> i64 {
    ((SEARCH_STEP / step).round() as i64).max(1)
}

/// The frequency scale of least pooled, weighted residual energy of the full detectors of
/// `grid` over `records` (each its outputs and inputs), within `1 +- jmax step`: the
/// [`search`] over the grid, then Gauss-Newton steps from it (the residuals at the
/// interpolated scale and their slopes, as the tracker fits them) until the step is below
/// `1e-6` or after eight. `weight` is per actuator (the tracker's `1 / healthy_rms^2`);
/// `scan_above` as in [`search`]. What the monitor's first search runs on its buffered rows,
/// and design on its held-out records.
///
/// With `blocks`, each actuator's residual is taken in blocks of that many samples less its
/// projection on the actuator's signature there ([`projected`]): what a gain fault adds
/// (`(1 - g) s`, `g` constant over a block) is not counted, so that a fault within the
/// monitor's first rows does not pull the search (on the truss, a 50% loss over 1-3 s of a
/// 4 s search moved it by 0.27% unprojected).
pub fn estimate_scale(
    grid: &Grid,
    jmax: i64,
    weight: &[f64],
    records: &[Channels<'_>],
    scan_above: Option<f64>,
    blocks: Option<usize>,
) -> Result<ScaleEstimate, GridError> {
    let residuals = |j: i64, outs: &[&[f64]], ins: &[&[f64]]| {
        let point = grid.point(j, false)?;
        imatrix::residuals(&point.full, outs, ins).map_err(|e| GridError::Synthesis {
            scale: grid.scale(j),
            message: e.to_string(),
        })
    };
    let signatures = |j: i64, ins: &[&[f64]]| {
        let point = grid.point(j, false)?;
        imatrix::signatures(&point.full, ins).map_err(|e| GridError::Synthesis {
            scale: grid.scale(j),
            message: e.to_string(),
        })
    };
    let energy = |j: i64| -> Result<f64, GridError> {
        let mut total = 0.0;
        for (outs, ins) in records {
            let e = residuals(j, outs, ins)?;
            total += match blocks {
                None => e
                    .iter()
                    .zip(weight)
                    .map(|(e, w)| w * e.iter().map(|v| v * v).sum::<f64>())
                    .sum::<f64>(),
                Some(b) => {
                    let sig = signatures(j, ins)?;
                    e.iter()
                        .zip(&sig)
                        .zip(weight)
                        .map(|((e, s), w)| {
                            let mut sum = 0.0;
                            projected(e, s, b, |_, v| sum += v * v);
                            w * sum
                        })
                        .sum::<f64>()
                }
            };
        }
        Ok(total)
    };
    // The search walks every `stride`-th grid point (SEARCH_STEP apart): the energy's
    // minima are wider than that, and the finer grid is for the interpolation below.
    let stride = search_stride(grid.step());
    let coarse = (jmax / stride).max(1);
    // When every point is searched, their energies in parallel first (each summed on its
    // own, in sample order: the same bits with any number of threads).
    let scanned: BTreeMap<i64, f64> = if scan_above.is_none() {
        use rayon::prelude::*;
        (-coarse..=coarse)
            .into_par_iter()
            .map(|j| energy(j * stride).map(|v| (j, v)))
            .collect::<Result<Vec<_>, _>>()?
            .into_iter()
            .collect()
    } else {
        BTreeMap::new()
    };
    let step = grid.step() * stride as f64;
    let (scale, nowhere) = search_held(coarse, step, scan_above, |j| match scanned.get(&j) {
        Some(v) => Ok(*v),
        None => energy(j * stride),
    })?;
    let mut out = ScaleEstimate {
        scale,
        information: 0.0,
        energy: 0.0,
        samples: 0,
    };
    let mut scale = scale;
    let h = grid.step();
    // Gauss-Newton on the interpolated family until it settles, then EXACT_STEPS more with
    // the residuals of the detectors synthesized at the scale itself (the slopes still the
    // grid's): interpolation's error biases the minimum toward the grid points.
    let (mut exact, mut held) = (false, false);
    let mut left = 8;
    loop {
        let j = (((scale - 1.0) / h).floor() as i64).clamp(-jmax, jmax - 1);
        let w = ((scale - grid.scale(j)) / h).clamp(0.0, 1.0);
        let at_scale = if exact {
            Some(grid.exact(scale, false)?)
        } else {
            None
        };
        let (mut ed, mut dd, mut ee, mut samples) = (0.0, 0.0, 0.0, 0usize);
        for (outs, ins) in records {
            let lo = residuals(j, outs, ins)?;
            let hi = residuals(j + 1, outs, ins)?;
            let own = match &at_scale {
                Some(p) => Some(imatrix::residuals(&p.full, outs, ins).map_err(|e| {
                    GridError::Synthesis {
                        scale,
                        message: e.to_string(),
                    }
                })?),
                None => None,
            };
            let sig = match blocks {
                Some(_) => Some(signatures(j, ins)?),
                None => None,
            };
            for (i, ((l, u), wt)) in lo.iter().zip(&hi).zip(weight).enumerate() {
                let slope = |(a, b): (&f64, &f64)| (b - a) / h;
                let interpolated: Vec<f64>;
                let e: &[f64] = match &own {
                    Some(own) => &own[i],
                    None => {
                        interpolated = l.iter().zip(u).map(|(a, b)| a + w * (b - a)).collect();
                        &interpolated
                    }
                };
                let d: Vec<f64> = l.iter().zip(u).map(slope).collect();
                match (blocks, sig.as_ref()) {
                    (Some(b), Some(sig)) => {
                        // Both projected off the signature, block by block.
                        let mut pe = Vec::with_capacity(e.len());
                        projected(e, &sig[i], b, |_, v| pe.push(v));
                        projected(&d, &sig[i], b, |k, v| {
                            ed += wt * pe[k] * v;
                            dd += wt * v * v;
                        });
                        ee += wt * pe.iter().map(|v| v * v).sum::<f64>();
                        samples += pe.len();
                    }
                    _ => {
                        for (e, d) in e.iter().zip(&d) {
                            ed += wt * e * d;
                            dd += wt * d * d;
                            ee += wt * e * e;
                        }
                        samples += l.len();
                    }
                }
            }
        }
        if dd.is_nan() || dd <= 0.0 {
            break;
        }
        out.information = dd;
        out.energy = ee;
        out.samples = samples;
        // The model's scale held: its sums, no step.
        if held {
            break;
        }
        // One grid step at most per iteration, within the range.
        let step = (-ed / dd).clamp(-h, h);
        // Settled on the detectors synthesized at the scale: it stays there, so that the
        // monitor starting at it finds them synthesized ([`Grid::exact`] keeps them). Unless
        // it explains too little: then the model's scale, its sums once more.
        let settled = exact && step.abs() < 1e-6;
        let lim = jmax as f64 * h;
        if !settled {
            scale = (scale + step).clamp(1.0 - lim, 1.0 + lim);
            left -= 1;
        }
        if settled || ((step.abs() < 1e-6 || left == 0) && exact) {
            if holds_model(nowhere, ee) {
                (scale, exact, held) = (1.0, false, true);
                continue;
            }
            break;
        }
        if step.abs() < 1e-6 || left == 0 {
            exact = true;
            left = EXACT_STEPS;
        }
    }
    out.scale = scale;
    Ok(out)
}

/// `x` less its least-squares projection on `s` within each block of `block` samples (the
/// last block shorter), each value passed to `out` with its index.
pub fn projected(x: &[f64], s: &[f64], block: usize, mut out: impl FnMut(usize, f64)) {
    let block = block.max(1);
    for (b, (xb, sb)) in x.chunks(block).zip(s.chunks(block)).enumerate() {
        let (xs, ss) = xb
            .iter()
            .zip(sb)
            .fold((0.0, 0.0), |(xs, ss), (x, s)| (xs + x * s, ss + s * s));
        let c = if ss > 0.0 { xs / ss } else { 0.0 };
        for (k, (x, s)) in xb.iter().zip(sb).enumerate() {
            out(b * block + k, x - c * s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scale_estimates_spread_is_its_gauss_newton_variance() {
        // sigma^2 = 50 / 50 = 1, four samples per independent one, information 100.
        let est = ScaleEstimate {
            scale: 1.01,
            information: 100.0,
            energy: 50.0,
            samples: 50,
        };
        assert!((est.se(4.0) - 0.2).abs() < 1e-15);
        // A white residual (correlation 1, or less: taken as 1).
        assert!((est.se(0.5) - 0.1).abs() < 1e-15);
        let none = ScaleEstimate {
            information: 0.0,
            ..est
        };
        assert_eq!(none.se(4.0), f64::INFINITY);
    }

    #[test]
    fn a_blocks_signature_component_is_projected_off() {
        // x = 0.5 s + r on the first block, r alone on the second; r orthogonal to s there.
        let s = [1.0, -1.0, 2.0, 0.0, 1.0, 1.0];
        let r = [1.0, 1.0, 0.0, 3.0, 1.0, -1.0];
        let x: Vec<f64> = (0..6)
            .map(|k| if k < 3 { 0.5 * s[k] + r[k] } else { r[k] })
            .collect();
        let mut got = [0.0; 6];
        projected(&x, &s, 3, |k, v| got[k] = v);
        for k in 0..6 {
            assert!(
                (got[k] - r[k]).abs() < 1e-12,
                "{k}: {} for {}",
                got[k],
                r[k]
            );
        }
    }

    #[test]
    fn the_search_finds_a_parabolas_vertex_far_from_the_start() {
        for truth in [0.977, 0.9951, 1.0, 1.0123, 1.04] {
            let step = 0.005;
            let mut calls = 0;
            let got = search(10, step, Some(f64::INFINITY), |j| {
                calls += 1;
                let s = 1.0 + j as f64 * step;
                Ok(1.0 + ((s - truth) / 0.01).powi(2))
            })
            .unwrap();
            assert!((got - truth).abs() < 1e-9, "{truth}: {got}");
            assert!(calls <= 13, "{calls} evaluations");
        }
    }

    #[test]
    fn the_walk_does_not_step_over_a_narrow_minimum() {
        // The first search's energies on the truss 2% stiffer with a 100 Hz shaker band
        // (design's a1, a4 detector, 4 s), at 0.95, 0.955, .., 1.05: the doubling steps went
        // from 1.015 to 1.035 and on to 1.045, local minima 40 times the truth's at 1.02.
        let energies = [
            8.8811e5, 2.0605e6, 8.6589e5, 2.2993e6, 2.7192e6, 6.0111e5, 1.8562e6, 5.0999e6,
            4.0658e5, 9.6302e5, 1.6564e6, 8.2404e5, 2.9303e4, 2.6010e4, 4.6024e2, 3.4278e3,
            1.3287e4, 2.0272e4, 9.5550e4, 2.0240e4, 6.2053e4,
        ];
        let step = 0.005;
        let mut calls = 0;
        let got = search(10, step, Some(2e5), |j| {
            calls += 1;
            Ok(energies[(j + 10) as usize])
        })
        .unwrap();
        // The parabola through 1.015, 1.02 and 1.025.
        assert!((got - 1.02).abs() < 0.5 * step, "{got}");
        assert!(calls <= 12, "{calls} evaluations");
        // Near the model nothing is added: the walk's three points and one each side.
        for truth in [0.9995, 1.0, 1.0021] {
            let mut calls = 0;
            search(10, step, Some(f64::INFINITY), |j| {
                calls += 1;
                Ok(1.0 + ((1.0 + j as f64 * step - truth) / 0.01).powi(2))
            })
            .unwrap();
            assert!(calls <= 5, "{truth}: {calls} evaluations");
        }
    }

    #[test]
    fn the_search_stays_within_its_range() {
        // One step either side (a drift range of 0.005 at the 0.005 search step): the points
        // two steps out are not evaluated, whatever the energy there would be.
        for falling in [1.0, -1.0] {
            let mut asked = Vec::new();
            let got = search(1, 0.005, Some(f64::INFINITY), |j| {
                asked.push(j);
                Ok(10.0 - falling * j as f64)
            })
            .unwrap();
            assert!(asked.iter().all(|j| j.abs() <= 1), "{asked:?}");
            assert!((got - (1.0 + falling * 0.005)).abs() < 1e-12, "{got}");
        }
    }

    #[test]
    fn a_local_minimum_next_to_the_models_scale_is_not_taken_for_the_least() {
        // The first search's energies on the truss 1% softer at a 150 Hz shaker band with
        // 1.5% noise (design's a1, a4 detector), at 0.98, 0.985, .., 1.02, 1e6 beyond: a walk
        // from the two nearest points stayed at the model's scale (1.001 refined).
        let near = [
            3.7902e5, 1.3301e5, 2.7947e4, 5.7451e4, 5.3550e4, 8.3198e4, 2.1554e5, 3.6547e5,
            4.0145e5,
        ];
        let step = 0.005;
        let got = search(10, step, Some(2e5), |j| {
            Ok(if j.abs() <= 4 {
                near[(j + 4) as usize]
            } else {
                1e6
            })
        })
        .unwrap();
        assert!((got - 0.99).abs() < 0.5 * step, "{got}");
    }

    #[test]
    fn the_search_scans_the_grid_when_the_walk_ends_high() {
        // A local minimum at the start and the global one 2% away, as the truss gives; the
        // walk alone stops at the first.
        let step = 0.005;
        let j_of = |j: i64| {
            let s = 1.0 + j as f64 * step;
            let ripple = 1.0 - 0.5 * (2.0 * std::f64::consts::PI * (s - 1.0) / 0.01).cos();
            Ok(1.0 + 1e4 * ((s - 1.0204) / 0.01).powi(2).min(1.0) * ripple)
        };
        let walked = search(10, step, Some(f64::INFINITY), j_of).unwrap();
        assert!((walked - 1.0).abs() < 0.006, "{walked}");
        for scan_above in [None, Some(10.0)] {
            let got = search(10, step, scan_above, j_of).unwrap();
            assert!((got - 1.0204).abs() < 0.003, "{scan_above:?}: {got}");
        }
        // Below the bar the walk's answer stands.
        let kept = search(10, step, Some(1e9), j_of).unwrap();
        assert_eq!(kept, walked);
        // Every point above the bar (a change the family does not explain), the lowest at
        // the range's end, where the walk from two steps runs: the lowest point nearest the
        // model stands, two steps out (a local minimum), with the model's energy for
        // `holds_model`; without a bar, the lowest.
        let high = |j: i64| {
            let j = j as f64;
            Ok(1e5 - 30.0 * j + 100.0 * (1.0 - (std::f64::consts::PI * j).cos()))
        };
        assert!(search(10, step, Some(f64::INFINITY), high).unwrap() > 1.045);
        let (near, held) = search_held(10, step, Some(10.0), high).unwrap();
        assert!((near - (1.0 + 2.0 * step)).abs() < 0.5 * step, "{near}");
        assert_eq!(held, Some(1e5));
        assert!(search(10, step, None, high).unwrap() > 1.045);
        // Every point above the bar and the energy falling to the range's end but for a dip
        // at the first point (the truss with a tip batten at 70%, four sensors): the doubling
        // walk runs to the end; the lowest point nearest the model stands, its parabola's
        // vertex within a step of it.
        let falling = |j: i64| {
            let j = j as f64;
            Ok(1e5 - 2e3 * j + if j == 1.0 { -3e3 } else { 0.0 })
        };
        assert!(search(10, step, None, falling).unwrap() > 1.045);
        let near = search(10, step, Some(10.0), falling).unwrap();
        assert!((near - (1.0 + step)).abs() <= step, "{near}");
        // Below the bar somewhere, nothing to hold.
        assert_eq!(search_held(10, step, Some(1e9), falling).unwrap().1, None);
    }

    #[test]
    fn the_model_is_held_where_no_scale_explains_half_its_energy() {
        // Nowhere below the bar: 5% under the model's energy holds it (member 44), 60%
        // under keeps the scale found (a drift beside a local change).
        assert!(holds_model(Some(1e5), 0.95e5));
        assert!(!holds_model(Some(1e5), 0.4e5));
        // Somewhere below the bar: never.
        assert!(!holds_model(None, 1e9));
    }

    fn cal(rms: f64) -> Calibration {
        Calibration::for_tests(1, rms, 1.0, 0.5)
    }

    /// Residuals of a structure at `truth(t)`, linear in the scale: `e = (s - truth) d + w`.
    fn run(tracker: &mut Tracker, truth: impl Fn(f64) -> f64, frozen: impl Fn(f64) -> bool) {
        let gate = |t| if frozen(t) { Gate::Frozen } else { Gate::Open };
        run_gated(tracker, truth, gate, 0.1);
    }

    /// [`run`] with the gate at each time and the amplitude of `w` (a residual the scale does
    /// not explain, as a `change` leaves).
    fn run_gated(
        tracker: &mut Tracker,
        truth: impl Fn(f64) -> f64,
        gate: impl Fn(f64) -> Gate,
        w: f64,
    ) {
        let dt = 0.01;
        for k in 0..6000 {
            let t = k as f64 * dt;
            let d = (0.37 * k as f64).sin() * 50.0;
            let noise = w * (1.7 * k as f64).cos();
            let e = (tracker.scale() - truth(t)) * d + noise;
            tracker.push(t, &[e], &[d], gate(t));
        }
    }

    /// Under a `change` the scale moves only where its step explains half the residual
    /// energy and leaves about the healthy energy. 0.2% off, with a residual beside the
    /// scale's of 0.45 of the healthy energy (the step explains 0.92), it follows, as it does
    /// without the change; with one of 4.5 healthy energies it stays: 0.2% off the step
    /// explains 0.1, 2% off 0.92 but leaves 4.5. Without the change it follows both.
    #[test]
    fn under_a_change_the_tracker_moves_only_where_the_scale_explains_the_residual() {
        let follow = |gate: Gate, truth: f64, w: f64| {
            let mut tr = Tracker::new(DriftOptions::default(), &cal(0.1), 0.01, None);
            tr.set_acquired(0.0, 1.0, 1.0, f64::INFINITY);
            run_gated(&mut tr, |_| truth, |_| gate, w);
            tr.scale()
        };
        for gate in [Gate::Open, Gate::Change] {
            let s = follow(gate, 0.998, 0.03);
            assert!((s - 0.998).abs() < 2e-4, "{gate:?}: {s}");
        }
        for truth in [0.998, 0.98] {
            let s = follow(Gate::Open, truth, 0.3);
            assert!((s - truth).abs() < 5e-4, "open at {truth}: {s}");
            assert_eq!(follow(Gate::Change, truth, 0.3), 1.0, "change at {truth}");
        }
    }

    /// The first three updates after the first search have no standard error of their own
    /// (the forgetting-weighted count of updates reaches 3 at the fourth): the drift
    /// verdict's interval is the whole range there, the series shows the first search's
    /// about the latest estimate (holding the scale in use); from the fourth on both are the
    /// updates' own. With no first-search error either, the whole range.
    #[test]
    fn the_series_shows_the_first_searchs_interval_until_the_updates_have_their_own() {
        let opts = DriftOptions::default();
        let mut tr = Tracker::new(opts, &cal(0.1), 0.01, None);
        tr.set_acquired(0.0, 0.99, 0.99, 1e-4);
        let (dt, per) = (0.01, (opts.update / 0.01).round() as usize);
        let mut k = 0;
        let mut updates = |tr: &mut Tracker, n: usize| {
            for _ in 0..n * per {
                let d = (0.37 * k as f64).sin() * 50.0;
                let e = (tr.scale() - 0.99) * d + 0.1 * (1.7 * k as f64).cos();
                tr.push(k as f64 * dt, &[e], &[d], Gate::Open);
                k += 1;
            }
        };
        updates(&mut tr, 3);
        assert_eq!(tr.ci(), [0.99 - opts.range, 0.99 + opts.range]);
        updates(&mut tr, 1);
        let series = tr.series();
        assert_eq!(series.len(), 5, "{series:?}");
        for p in &series[1..] {
            let [lo, hi] = p.ci;
            assert!(hi - lo < 1e-3, "{p:?}");
            assert!(lo <= p.scale && p.scale <= hi, "{p:?}");
        }
        assert_eq!(tr.ci(), series[4].ci);
        let mut blind = Tracker::new(opts, &cal(0.1), 0.01, None);
        blind.set_acquired(0.0, 1.0, 1.0, f64::INFINITY);
        assert_eq!(blind.shown_ci(), [1.0 - opts.range, 1.0 + opts.range]);
    }

    #[test]
    fn the_tracker_follows_a_slow_drift_within_its_rate_and_flags_it() {
        let opts = DriftOptions::default();
        let healthy = HealthyScale {
            median: 1.0,
            low: 0.999,
            high: 1.001,
        };
        let mut tr = Tracker::new(opts, &cal(0.1), 0.01, Some(healthy));
        tr.set_acquired(0.0, 1.0, 1.0, f64::INFINITY);
        // 1% down over 60 s (0.017% per second, within the rate limit, and much faster than
        // a day's temperature): the estimate of a window of 10 s lags by about the window.
        let truth = |t: f64| 1.0 - 0.01 * t / 60.0;
        run(&mut tr, truth, |_| false);
        let lagged = truth(60.0 - opts.window);
        assert!(
            (tr.scale() - lagged).abs() < 5e-4,
            "{} vs {lagged}",
            tr.scale()
        );
        assert!(tr.scale() < 0.993, "{}", tr.scale());
        let alarms = tr.alarms();
        assert_eq!(alarms.len(), 1, "{alarms:?}");
        // The truth leaves the healthy range at 6 s; the estimate, a window later at most.
        assert!(
            alarms[0].start > 6.0 && alarms[0].start < 6.0 + opts.window,
            "{alarms:?}"
        );
        assert_eq!(alarms[0].kind, "drift");
        // No step is larger than the rate limit allows.
        for w in tr.series().windows(2) {
            assert!((w[1].scale - w[0].scale).abs() <= opts.rate * opts.update + 1e-15);
        }
    }

    /// A first search 0.15% above the healthy range raises `drift` when its standard error
    /// says so (1e-5), not when its interval covers the range (0.0065, the Section III
    /// system's 4 s).
    #[test]
    fn a_drift_alarm_needs_the_scales_interval_outside_the_healthy_range() {
        let healthy = HealthyScale {
            median: 1.0,
            low: 0.999,
            high: 1.001,
        };
        for (se, on) in [(1e-5, true), (0.0065, false), (f64::INFINITY, false)] {
            let mut tr = Tracker::new(DriftOptions::default(), &cal(0.1), 0.01, Some(healthy));
            tr.set_acquired(4.0, 1.0025, 1.0025, se);
            assert_eq!(tr.alarm_on(), on, "se {se}");
        }
    }

    #[test]
    fn a_frozen_tracker_does_not_move() {
        let mut tr = Tracker::new(DriftOptions::default(), &cal(0.1), 0.01, None);
        tr.set_acquired(0.0, 1.0, 1.0, f64::INFINITY);
        run(&mut tr, |_| 0.98, |t| t > 1.0);
        assert!((tr.scale() - 1.0).abs() < 0.002, "{}", tr.scale());
        let mut tr = Tracker::new(DriftOptions::default(), &cal(0.1), 0.01, None);
        tr.set_acquired(0.0, 1.0, 1.0, f64::INFINITY);
        run(&mut tr, |_| 0.98, |_| false);
        assert!((tr.scale() - 0.98).abs() < 5e-4, "{}", tr.scale());
    }

    #[test]
    fn a_fit_is_named_by_its_word_and_a_wrong_word_lists_them() {
        assert_eq!(ScaleFit::from_name("auto"), Ok(None));
        assert_eq!(ScaleFit::from_name("output"), Ok(Some(ScaleFit::Output)));
        assert_eq!(
            ScaleFit::from_name("residuals"),
            Ok(Some(ScaleFit::Residuals))
        );
        for fit in ScaleFit::ALL {
            let word = serde_json::to_string(&fit).unwrap();
            assert_eq!(word, format!("\"{}\"", fit.name()));
        }
        let e = ScaleFit::from_name("Output").unwrap_err();
        assert!(
            e.contains("auto") && e.contains("output") && e.contains("residuals"),
            "{e}"
        );
    }

    #[test]
    fn overlapping_changes_are_one_alarm() {
        let a = |start: f64, end: Option<f64>, kind: &str| StructureAlarm {
            start,
            end,
            kind: kind.into(),
            frequency_scale: start,
        };
        let merged = merged_changes(vec![
            a(0.1, Some(5.0), "change"),
            a(4.0, Some(9.0), "change"),
            a(4.1, None, "drift"),
            a(8.0, Some(8.5), "change"),
            a(12.0, None, "change"),
            a(13.0, Some(14.0), "change"),
        ]);
        assert_eq!(merged.len(), 3, "{merged:?}");
        assert_eq!((merged[0].start, merged[0].end), (0.1, Some(9.0)));
        assert_eq!(merged[0].frequency_scale, 0.1);
        assert_eq!(merged[1].kind, "drift");
        assert_eq!((merged[2].start, merged[2].end), (12.0, None));
    }
}
