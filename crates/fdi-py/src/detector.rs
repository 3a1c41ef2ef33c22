//! `fdi.synthesize`, `fdi.Detector`, `fdi.Monitored` and `fdi.Stream`: the interaction-matrix
//! detection equations (Eqs. 9-16), their calibration on healthy records and monitoring, in
//! batch and sample by sample.

use crate::arrays::{self, error, fail};
use crate::model::Model;
use monitoring::alarm::{AlarmChange, CalibrationParams};
use monitoring::drift::{DriftOptions, GridCache, ScaleFit};
use monitoring::isolation::SensorChange;
use monitoring::monitor::{Events, Monitor, Monitored as Run, Structure, Time};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;
use std::sync::Arc;
use usecases::detector::{DetectorOptions, Healthy, OperatingPointFrom};

/// The detection-equation variant from its name.
pub fn variant(name: &str) -> PyResult<Option<imatrix::Variant>> {
    match name {
        "auto" => Ok(None),
        "displacement" => Ok(Some(imatrix::Variant::Displacement)),
        "acceleration" => Ok(Some(imatrix::Variant::Acceleration)),
        other => Err(error(format!(
            "variant {other:?}: expected \"auto\", \"displacement\" or \"acceleration\""
        ))),
    }
}

/// Builds one detection equation per actuator from a model (method.md Eqs. 9-16).
///
/// Refuses (raises) a detector whose equations are not finite or would amplify sensor
/// noise beyond use, as `fdi synthesize` does.
///
/// Parameters
/// ----------
/// model : Model
///     Identified (`fdi.identify`), loaded or built from matrices.
/// horizon : int, optional
///     The horizon `p`, samples. Default: the smallest that satisfies the existence
///     condition (Eq. 12).
/// variant : {"auto", "displacement", "acceleration"}, default "auto"
///     The detection equations without (displacement) or with (acceleration) the direct
///     term `D`; "auto" goes by what the model's `D` says.
/// rel_tol : float, default 1e-10
///     Relative singular-value cut-off of the Eq. 9 solve.
/// taper : float, default 1
///     Width of that cut-off: singular values from `rel_tol / taper` to `rel_tol * taper`
///     (of the largest) are inverted with a weight rising smoothly from 0 to 1, kept in the
///     detector, whose drift tracking synthesizes with it (4 smooths that family on
///     band-limited records; see method.md); 1 is the paper's hard cut.
/// sensor_banks : bool, default True
///     With at least one more output than inputs, also the detectors of the model without
///     each sensor (method.md section 8), so that monitoring tells a failed sensor from a
///     failed actuator.
/// keep_offsets : bool, default False
///     Ignore the model's operating point (monitor about zero).
///
/// Returns
/// -------
/// Detector
///     Not calibrated yet: `Detector.calibrate` sets its alarm thresholds.
// One argument per Python keyword.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (model, *, horizon=None, variant="auto", rel_tol=1e-10, taper=1.0, sensor_banks=true, keep_offsets=false))]
pub fn synthesize(
    py: Python<'_>,
    model: &Model,
    horizon: Option<i64>,
    variant: &str,
    rel_tol: f64,
    taper: f64,
    sensor_banks: bool,
    keep_offsets: bool,
) -> PyResult<Detector> {
    let horizon = arrays::whole_opt("horizon", horizon, 1, "the horizon p (samples)")?;
    let opts = DetectorOptions {
        synthesis: imatrix::SynthesisParams {
            horizon,
            variant: self::variant(variant)?,
            rel_tol,
            taper,
            direct_term_se: model.file.direct_term_se(),
            ..Default::default()
        },
        sensor_banks,
        // The model's operating point, removed from every record monitored (and replaced by
        // the calibration records' means when calibrated).
        operating_point: match (keep_offsets, model.file.operating_point()) {
            (false, Some(op)) => OperatingPointFrom::Given(op),
            _ => OperatingPointFrom::Keep,
        },
        // A model identified with resample=: its detector decimates the records alike.
        resample: monitoring::Resample::of_model_file(&model.file),
        ..Default::default()
    };
    let m = &model.file.model;
    let built = py
        .detach(|| usecases::detector::synthesize(m, &opts))
        .map_err(crate::words::build_error)?;
    crate::words::warnings(py, &built.warnings)?;
    Ok(Detector::of(built.detector))
}

/// The detection equations of every actuator, with (once calibrated) their alarm
/// thresholds: the content of the CLI's detector file.
#[pyclass(module = "fdi")]
pub struct Detector {
    pub det: monitoring::Detector,
    /// The contrast measured by the last calibration.
    pub contrast: Option<Vec<f64>>,
    /// The drift tracking's syntheses, kept across the records this detector monitors (the
    /// numbers are each record's alone: `monitoring::drift::GridCache`).
    grids: Arc<GridCache>,
}

impl Detector {
    /// The detector `det`, not calibrated by this session.
    pub fn of(det: monitoring::Detector) -> Self {
        Self {
            det,
            contrast: None,
            grids: Arc::new(GridCache::new()),
        }
    }

    /// Reads records shaped for the detector, every value finite.
    fn records(
        &self,
        py: Python<'_>,
        inputs: &Bound<'_, PyAny>,
        outputs: &Bound<'_, PyAny>,
    ) -> PyResult<arrays::Records> {
        self.records_with(py, inputs, outputs, false)
    }

    /// [`Detector::records`]; with `dropouts`, a non-finite output is let through (a sensor
    /// dropout, which the monitor pauses the detectors that use it for).
    fn records_with(
        &self,
        py: Python<'_>,
        inputs: &Bound<'_, PyAny>,
        outputs: &Bound<'_, PyAny>,
        dropouts: bool,
    ) -> PyResult<arrays::Records> {
        let det = &self.det;
        let recs = arrays::records(py, inputs, outputs, Some((&det.inputs, &det.outputs)))?;
        recs.check_finite_of(&det.inputs, &det.outputs, !dropouts)?;
        Ok(recs)
    }

    /// Monitors each record from `t0`, following the drift with `drift`.
    fn run(
        &self,
        py: Python<'_>,
        recs: &arrays::Records,
        t0: f64,
        drift: Option<DriftOptions>,
    ) -> PyResult<Vec<Run>> {
        let det = &self.det;
        let (u, y) = recs.io();
        py.detach(|| {
            u.iter()
                .zip(&y)
                .map(|(u, y)| {
                    monitoring::monitor::monitor_with_cached(
                        det,
                        Time::Uniform {
                            t0,
                            dt: det.record_dt(),
                        },
                        y,
                        u,
                        drift,
                        &self.grids,
                    )
                })
                .collect::<Result<Vec<_>, _>>()
        })
        .map_err(monitor_fail)
    }
}

/// A monitoring error, with what to do about a drift the tracking cannot follow.
fn monitor_fail(e: monitoring::monitor::MonitorError) -> PyErr {
    match e {
        monitoring::monitor::MonitorError::Drift(_) => error(format!(
            "{}; monitor with drift=False to use the detectors as identified, or a smaller drift_range",
            arrays::report(&e)
        )),
        other => fail(other),
    }
}

/// The tracking `drift=`, `drift_range=` and `drift_fit=` ask for.
fn drift_options(drift: bool, range: f64, fit: &str) -> PyResult<Option<DriftOptions>> {
    let fit = ScaleFit::from_name(fit).map_err(|e| error(format!("drift_fit: {e}")))?;
    if !drift {
        return Ok(None);
    }
    let opts = DriftOptions {
        range,
        fit,
        ..DriftOptions::default()
    };
    opts.validate()
        .map_err(|e| error(format!("drift_range: {e}")))?;
    Ok(Some(opts))
}

impl Detector {
    /// The detector monitoring decides with: with the drift tracked, its calibration learnt
    /// with it.
    fn view(&self, drift: Option<DriftOptions>) -> monitoring::Detector {
        if drift.is_some() {
            self.det.tracking()
        } else {
            self.det.clone()
        }
    }
}

#[pymethods]
impl Detector {
    /// Input (actuator) names, in the order of the residual columns.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.det.inputs.clone()
    }

    /// What monitoring with the drift tracked fits the frequency scale to, as calibration
    /// chose it: `{"fit": "output" | "residuals", "output", "residuals", "output_fitted"}`,
    /// `output` and `residuals` the worst actuator's contrast on the healthy records tracked
    /// with each fit (None for one not tried, and for the output error where it fitted none
    /// of them), `output_fitted` how many of them the output error fitted (None where it was
    /// not tried). None for a detector not calibrated with the drift tracked.
    #[getter]
    fn drift_fit<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some((fit, c)) = self
            .det
            .drift
            .as_ref()
            .and_then(|d| Some((d.fit?, d.fit_contrast?)))
        else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("fit", fit.name())?;
        d.set_item("output", c.output)?;
        d.set_item("residuals", c.residuals)?;
        d.set_item("output_fitted", c.output_fitted)?;
        Ok(Some(d))
    }

    /// Output (sensor) names.
    #[getter]
    fn outputs(&self) -> Vec<String> {
        self.det.outputs.clone()
    }

    /// Sample time, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.det.dt
    }

    /// The sample time of the records it monitors, s: `dt`, or `dt / factor` for a detector
    /// that decimates its records (designed at a band below their rate).
    #[getter]
    fn record_dt(&self) -> f64 {
        self.det.record_dt()
    }

    /// The channels' healthy means removed from every record monitored
    /// (`{"inputs", "outputs", "input_rms", "output_rms"}`); `None` for records monitored as
    /// they are.
    #[getter]
    fn operating_point<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.det
            .operating_point
            .as_ref()
            .map(|op| arrays::to_python(py, &files::operating_point::to_value(op)))
            .transpose()
    }

    /// Horizon `p`: each residual uses the last `p + 1` samples (Eq. 16).
    #[getter]
    fn horizon(&self) -> usize {
        self.det.horizon
    }

    /// `displacement` or `acceleration` (method.md section 3).
    #[getter]
    fn variant(&self) -> &'static str {
        self.det.variant.name()
    }

    /// Whether the detector has alarm thresholds.
    #[getter]
    fn calibrated(&self) -> bool {
        self.det.calibration.is_some()
    }

    /// The alarm threshold of each actuator's windowed RMS (residual units), once
    /// calibrated.
    #[getter]
    fn thresholds<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let cal = self.det.calibration.as_ref()?;
        Some(
            cal.actuators
                .iter()
                .map(|a| a.threshold)
                .collect::<Vec<_>>()
                .into_pyarray(py),
        )
    }

    /// Per actuator, what a total failure would show over the healthy residual
    /// (`RMS(signature) / RMS(residual)` on healthy data, method.md section 8): from the
    /// last `calibrate`, or from `fdi.design`'s held-out data; `None` when not measured.
    #[getter]
    fn contrast<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let c = self
            .contrast
            .clone()
            .or_else(|| self.det.design.as_ref().map(|d| d.contrast.clone()))?;
        Some(c.into_pyarray(py))
    }

    /// The detector file's content as dicts and lists.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arrays::from_json(py, &self.det.to_json())
    }

    /// The detector file's JSON text.
    fn to_json(&self) -> String {
        self.det.to_json()
    }

    /// A detector from the detector file's content as dicts and lists (what `to_dict`
    /// gives), checked as a file is.
    ///
    /// Parameters
    /// ----------
    /// d : dict
    ///     The detector file's content.
    ///
    /// Returns
    /// -------
    /// Detector
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Detector> {
        Self::from_json(&arrays::json_text(d)?)
    }

    /// A detector from the detector file's JSON text, checked as a file is.
    ///
    /// Parameters
    /// ----------
    /// text : str
    ///     What `to_json`, `fdi synthesize` and `fdi design` write.
    ///
    /// Returns
    /// -------
    /// Detector
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Detector> {
        Ok(Detector::of(
            monitoring::Detector::from_json(text, std::path::Path::new("<json text>"))
                .map_err(fail)?,
        ))
    }

    /// Pickling (multiprocessing, joblib, dask, `copy.deepcopy`) through the detector file's
    /// JSON text: every number round-trips exactly. The contrast of the last calibration in
    /// this process is not part of the file and is not carried.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = py.get_type::<Detector>().getattr("from_json")?;
        Ok((from_json, (slf.borrow().det.to_json(),)))
    }

    /// Equal when their detector files are.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Detector>()
            .is_ok_and(|o| o.borrow().det.to_json() == self.det.to_json())
    }

    /// Calibrates the alarm thresholds on healthy records, as `fdi synthesize --calibrate`.
    ///
    /// The energy test and, when the records are long enough, the delivered-fraction test
    /// (method.md section 8); the contrast is measured and checked.
    ///
    /// Parameters
    /// ----------
    /// inputs, outputs : array_like or DataFrame, or a list of them
    ///     Healthy records in the detector's channels (DataFrame columns by name).
    /// false_alarm_rate : float, default 0.1
    ///     Target false alarms per hour.
    /// window : int, optional
    ///     Samples in the windowed RMS the alarms test. Default 32.
    /// min_contrast : float, default 10.0
    ///     Raise when an actuator's contrast `RMS(signature) / RMS(residual)` on these
    ///     records is below this.
    /// keep_offsets : bool, default False
    ///     Keep the detector's operating point instead of these records' means.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     The contrast per actuator.
    #[pyo3(signature = (inputs, outputs, *, false_alarm_rate=0.1, window=None, min_contrast=10.0, keep_offsets=false))]
    #[allow(clippy::too_many_arguments)]
    fn calibrate<'py>(
        &mut self,
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
        outputs: &Bound<'py, PyAny>,
        false_alarm_rate: f64,
        window: Option<i64>,
        min_contrast: f64,
        keep_offsets: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let window = arrays::whole_opt("window", window, 1, "the alarm window (samples)")?;
        let recs = self.records(py, inputs, outputs)?;
        let opts = DetectorOptions {
            calibration: CalibrationParams {
                window: window.unwrap_or(CalibrationParams::default().window),
                false_alarm_rate,
                ..Default::default()
            },
            min_contrast,
            operating_point: if keep_offsets {
                OperatingPointFrom::Keep
            } else {
                OperatingPointFrom::Healthy
            },
            ..Default::default()
        };
        let (u, y) = recs.io();
        let healthy: Vec<Healthy<'_>> = u
            .iter()
            .zip(&y)
            .map(|(u, y)| Healthy::Arrays {
                outputs: y,
                inputs: u,
            })
            .collect();
        let det = self.det.clone();
        let built = py
            .detach(|| usecases::detector::calibrate(det, &healthy, &opts))
            .map_err(crate::words::build_error)?;
        if let Some(why) = &built.no_delivered {
            arrays::warn(py, &format!("no delivered-fraction test: {why}"))?;
        }
        crate::words::warnings(py, &built.warnings)?;
        let contrast = built.contrast.clone().unwrap_or_default();
        self.det = built.detector;
        self.contrast = Some(contrast.clone());
        Ok(contrast.into_pyarray(py))
    }

    /// The residual of each actuator's detection equation (Eq. 16).
    ///
    /// The detector's operating point is removed first, and a record at a higher rate than
    /// the detector's is decimated, as `monitor` does.
    ///
    /// Parameters
    /// ----------
    /// inputs, outputs : array_like or DataFrame
    ///     One record, every value finite: columns in the detector's order, or DataFrames
    ///     whose columns are taken by name.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     `(N - p) x r`: one row per sample from sample `p` on, one column per actuator.
    fn residuals<'py>(
        &self,
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
        outputs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let recs = self.records(py, inputs, outputs)?;
        if recs.inputs.len() != 1 {
            return Err(error(
                "residuals takes one record (arrays, not lists of arrays)",
            ));
        }
        let det = &self.det;
        let (u, y) = recs.io();
        let e = py
            .detach(|| monitoring::monitor::residuals(det, &y[0], &u[0]))
            .map_err(monitor_fail)?;
        Ok(arrays::columns_to_numpy(py, &e))
    }

    /// Monitors one record: residuals (Eq. 16) and, once calibrated, alarms.
    ///
    /// With a calibration: the windowed statistic, the alarms (the CLI's events file as
    /// dicts) and each actuator's delivered fraction. A NaN (or infinite) output is a
    /// dropout of that sensor, as in `Stream.push`: the detectors that use it pause (their
    /// residuals are NaN) until it is back and their history has refilled, and the dropout
    /// is a sensor alarm of kind "dropout"; a NaN input raises.
    ///
    /// Parameters
    /// ----------
    /// inputs, outputs : array_like or DataFrame
    ///     One record: columns in the detector's order, or DataFrames whose columns are
    ///     taken by name (in any order; others are left out).
    /// t : array_like, DatetimeIndex or timedeltas, optional
    ///     The time stamps, s (a DatetimeIndex counts from its first stamp), checked
    ///     against the detector's sample time. Default `t0 + k dt`.
    /// t0 : float, default 0.0
    ///     The first sample's time, s, without `t`.
    /// drift : bool, default True
    ///     Follow the structure's drift when the detector can (a drift model and a
    ///     calibration): the frequency scale is tracked and the result's `structure` holds
    ///     it. False: the detectors as identified.
    /// drift_range : float, default 0.05
    ///     The tracked scale stays within `1 +- drift_range`.
    /// drift_fit : {"auto", "output", "residuals"}, default "auto"
    ///     What the scale is fitted to: the detector's choice (its calibration tracked the
    ///     healthy records both ways), the model's output error where the model, simulated
    ///     from rest, reproduces the outputs (else the residuals, with a warning), or the
    ///     full detectors' residual energy. `structure["fit"]` says which a record took.
    ///
    /// Returns
    /// -------
    /// Monitored
    ///     Residuals, levels, alarms, delivered fractions, structure; `to_frame()` and
    ///     `alarms_frame()` as DataFrames.
    #[pyo3(signature = (inputs, outputs, *, t=None, t0=0.0, drift=true, drift_range=0.05, drift_fit="auto"))]
    #[allow(clippy::too_many_arguments)]
    fn monitor(
        &self,
        py: Python<'_>,
        inputs: &Bound<'_, PyAny>,
        outputs: &Bound<'_, PyAny>,
        t: Option<&Bound<'_, PyAny>>,
        t0: f64,
        drift: bool,
        drift_range: f64,
        drift_fit: &str,
    ) -> PyResult<Monitored> {
        if !t0.is_finite() {
            return Err(error(format!("t0 = {t0}: not a finite time")));
        }
        let drift = drift_options(drift, drift_range, drift_fit)?;
        let view = self.view(drift);
        // A NaN output is a sensor dropout, as in `Stream.push`.
        let recs = self.records_with(py, inputs, outputs, true)?;
        if recs.inputs.len() != 1 {
            return Err(error(
                "monitor takes one record (arrays, not lists of arrays)",
            ));
        }
        let Some(t) = t else {
            let out = self.run(py, &recs, t0, drift)?.remove(0);
            return Monitored::new(py, &view, out);
        };
        let stamps = arrays::times(py, t)?;
        let det = &self.det;
        let (u, y) = recs.io();
        let out = py
            .detach(|| {
                monitoring::monitor::monitor_with_cached(
                    det,
                    Time::Stamps(&stamps),
                    &y[0],
                    &u[0],
                    drift,
                    &self.grids,
                )
            })
            .map_err(monitor_fail)?;
        Monitored::new(py, &view, out)
    }

    /// A sample-by-sample monitor (constant memory and work per sample).
    ///
    /// Parameters
    /// ----------
    /// t0 : float, default 0.0
    ///     The first sample's time, s.
    /// drift : bool, default True
    ///     As for `monitor` (the first 4 s find the scale; their alarms are decided, and
    ///     the steps' changes report them, once that search ends).
    /// drift_range : float, default 0.05
    ///     As for `monitor`.
    /// drift_fit : {"auto", "output", "residuals"}, default "auto"
    ///     As for `monitor`.
    ///
    /// Returns
    /// -------
    /// Stream
    ///     `push(inputs, outputs)` one sample at a time; the same numbers as `monitor`.
    #[pyo3(signature = (*, t0=0.0, drift=true, drift_range=0.05, drift_fit="auto"))]
    fn stream(&self, t0: f64, drift: bool, drift_range: f64, drift_fit: &str) -> PyResult<Stream> {
        if !t0.is_finite() {
            return Err(error(format!("t0 = {t0}: not a finite time")));
        }
        let drift = drift_options(drift, drift_range, drift_fit)?;
        let view = self.view(drift);
        let mut monitor = Monitor::new(&view).map_err(fail)?.with_dropouts();
        if let Some(opts) = drift {
            monitor = monitor
                .with_drift_cached(&view, opts, &self.grids)
                .map_err(monitor_fail)?;
        }
        Ok(Stream {
            monitor,
            det: view,
            t0,
            fit_seen: false,
        })
    }

    /// Writes the detector file (the CLI's format), atomically.
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     Where; written to a temporary file beside it and renamed.
    ///
    /// Returns
    /// -------
    /// None
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.det.write(&path).map_err(fail)
    }

    /// Reads a detector file (written by `fdi synthesize`, `fdi design` or `save`).
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     The detector file (JSON), checked as `fdi monitor` checks it.
    ///
    /// Returns
    /// -------
    /// Detector
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Detector> {
        Ok(Detector::of(
            monitoring::Detector::read(&path).map_err(fail)?,
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "Detector(inputs={:?}, outputs={:?}, horizon={}, variant={:?}, calibrated={})",
            self.det.inputs,
            self.det.outputs,
            self.det.horizon,
            self.det.variant.name(),
            if self.det.calibration.is_some() {
                "True"
            } else {
                "False"
            }
        )
    }
}

/// The fields a [`Monitored`] pickles and compares by.
const MONITORED_FIELDS: &[&str] = &[
    "actuators",
    "t",
    "residuals",
    "levels",
    "alarms",
    "delivered",
    "delivered_lo",
    "delivered_hi",
    "summary",
    "structure",
    "offsets",
];

/// What monitoring a record gave.
#[pyclass(module = "fdi", frozen, get_all)]
pub struct Monitored {
    /// The actuators' names, in the order of the residuals' columns.
    pub actuators: Vec<String>,
    /// Time of each residual row, s.
    pub t: Py<PyArray1<f64>>,
    /// `(N - p) x r` residuals.
    pub residuals: Py<PyArray2<f64>>,
    /// `(N - p) x r` windowed RMS of each residual (with a calibration), else `None`.
    pub levels: Option<Py<PyArray2<f64>>>,
    /// The events file as dicts (`{"actuators": [{"name", "threshold", "alarms": [...]}]}`),
    /// with a calibration; else `None`.
    pub alarms: Option<Py<PyAny>>,
    /// `(N - p) x r` delivered fraction over the longest full window (NaN until a window is
    /// full, and where the command over it is below 1% of the healthy records' strongest),
    /// with a delivered-fraction calibration; else `None`.
    pub delivered: Option<Py<PyArray2<f64>>>,
    /// Its 95% interval's lower bound, like `delivered`.
    pub delivered_lo: Option<Py<PyArray2<f64>>>,
    /// Its 95% interval's upper bound, like `delivered`.
    pub delivered_hi: Option<Py<PyArray2<f64>>>,
    /// `{"rows", "rms", "max_abs"}` of the residuals.
    pub summary: Py<PyAny>,
    /// With the drift tracked: `{"frequency_scale", "alarms", "t", "scale", "ci_low",
    /// "ci_high"}` (the record's median scale, the structure alarms of kinds `drift` and
    /// `change`, and the scale at each update with its 95% interval); else `None`.
    pub structure: Option<Py<PyAny>>,
    /// With an operating point in the detector: the check of the record's offsets over its
    /// first 10 s, `{"over_s", "plausible", "channels": [{"name", "value"}],
    /// "residual_shift": [{"name", "value"}]}` (each channel's mean minus the operating
    /// point's; each residual's constant shift over its healthy RMS); else `None`.
    pub offsets: Option<Py<PyAny>>,
}

/// The drift tracking's result as a dict.
fn structure_dict<'py>(py: Python<'py>, s: &Structure) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("frequency_scale", s.frequency_scale)?;
    d.set_item("at_range_end", s.at_range_end)?;
    d.set_item("fit", s.fit.map(ScaleFit::name))?;
    d.set_item("alarms", arrays::to_python(py, &s.alarms)?)?;
    let col = |f: fn(&monitoring::drift::ScalePoint) -> f64| {
        s.series
            .iter()
            .map(f)
            .collect::<Vec<f64>>()
            .into_pyarray(py)
    };
    d.set_item("t", col(|p| p.t))?;
    d.set_item("scale", col(|p| p.scale))?;
    d.set_item("ci_low", col(|p| p.ci[0]))?;
    d.set_item("ci_high", col(|p| p.ci[1]))?;
    Ok(d)
}

#[pymethods]
impl Monitored {
    /// Pickling (multiprocessing, joblib, dask) by its fields.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let restore = slf.py().get_type::<Monitored>().getattr("_restore")?;
        Ok((
            restore,
            (arrays::state_of(slf.as_any(), MONITORED_FIELDS)?,),
        ))
    }

    /// A result from its pickled fields.
    #[staticmethod]
    fn _restore(state: &Bound<'_, PyDict>) -> PyResult<Monitored> {
        let f = |name: &str| arrays::field(state, name);
        Ok(Monitored {
            actuators: f("actuators")?.extract()?,
            t: f("t")?.extract()?,
            residuals: f("residuals")?.extract()?,
            levels: f("levels")?.extract()?,
            alarms: f("alarms")?.extract()?,
            delivered: f("delivered")?.extract()?,
            delivered_lo: f("delivered_lo")?.extract()?,
            delivered_hi: f("delivered_hi")?.extract()?,
            summary: f("summary")?.extract()?,
            structure: f("structure")?.extract()?,
            offsets: f("offsets")?.extract()?,
        })
    }

    /// Equal when every field is (arrays element by element, NaN equal to NaN).
    fn __eq__(slf: &Bound<'_, Self>, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        if other.cast::<Monitored>().is_err() {
            return Ok(false);
        }
        for name in MONITORED_FIELDS {
            if !arrays::values_equal(&slf.getattr(name)?, &other.getattr(name)?, &[])? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// A summary: rows, each actuator's alarms, the frequency scale when tracked.
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let mut parts = vec![format!("{} rows", self.t.bind(py).len()?)];
        match &self.alarms {
            Some(a) => {
                let mut counts = Vec::new();
                for x in a.bind(py).get_item("actuators")?.try_iter()? {
                    let x = x?;
                    let name: String = x.get_item("name")?.extract()?;
                    counts.push(format!("{name} {}", x.get_item("alarms")?.len()?));
                }
                parts.push(format!("alarms: {}", counts.join(", ")));
            }
            None => parts.push("no calibration".into()),
        }
        if let Some(st) = &self.structure {
            let f: f64 = st.bind(py).get_item("frequency_scale")?.extract()?;
            parts.push(format!("frequency scale {f:.5}"));
        }
        Ok(format!("Monitored({})", parts.join("; ")))
    }

    /// A pandas DataFrame indexed by time (`t`, s), with columns `(actuator, quantity)`:
    /// `residual`, and with a calibration `level` (the windowed RMS), `threshold` and
    /// `alarm` (whether an alarm of that actuator is open at that row), and with a
    /// delivered-fraction calibration `delivered`, `delivered_lo` and `delivered_hi` (its 95%
    /// interval; NaN until a window is full). Needs pandas.
    fn to_frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = pandas(py, "to_frame")?;
        let t: Vec<f64> = self.t.bind(py).readonly().as_array().to_vec();
        let data = PyDict::new(py);
        let column = |m: &Py<PyArray2<f64>>, i: usize| -> Bound<'py, PyArray1<f64>> {
            m.bind(py)
                .readonly()
                .as_array()
                .column(i)
                .to_owned()
                .into_pyarray(py)
        };
        let per_actuator = match &self.alarms {
            Some(a) => Some(a.bind(py).get_item("actuators")?),
            None => None,
        };
        for (i, name) in self.actuators.iter().enumerate() {
            data.set_item((name, "residual"), column(&self.residuals, i))?;
            if let Some(levels) = &self.levels {
                data.set_item((name, "level"), column(levels, i))?;
            }
            if let Some(list) = &per_actuator {
                let entry = list.get_item(i)?;
                let threshold: f64 = entry.get_item("threshold")?.extract()?;
                data.set_item((name, "threshold"), vec![threshold; t.len()])?;
                let mut open = vec![false; t.len()];
                for alarm in entry.get_item("alarms")?.try_iter()? {
                    let alarm = alarm?;
                    let start: f64 = alarm.get_item("start")?.extract()?;
                    let end: Option<f64> = alarm.get_item("end")?.extract()?;
                    for (k, &tk) in t.iter().enumerate() {
                        open[k] |= tk >= start && end.is_none_or(|e| tk <= e);
                    }
                }
                data.set_item((name, "alarm"), open)?;
            }
            for (what, series) in [
                ("delivered", &self.delivered),
                ("delivered_lo", &self.delivered_lo),
                ("delivered_hi", &self.delivered_hi),
            ] {
                if let Some(m) = series {
                    data.set_item((name, what), column(m, i))?;
                }
            }
        }
        let kwargs = PyDict::new(py);
        kwargs.set_item("name", "t")?;
        let index = pd.getattr("Index")?.call((t,), Some(&kwargs))?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("index", index)?;
        pd.getattr("DataFrame")?.call((data,), Some(&kwargs))
    }

    /// A pandas DataFrame with one row per alarm, by start: `source` (`actuator`, `sensor`
    /// or `structure`), `name` (the actuator's or sensor's; `structure` for the structure),
    /// `start` and `end` (s; `end` NaN while open at the record's end), `kind`, and for
    /// actuator alarms `peak`, `delivered`, `delivered_lo`, `delivered_hi`, `explained` and
    /// `excitation` (the command's RMS over the alarm against the healthy records'; NaN
    /// where not estimated). Empty without a calibration. Needs pandas.
    fn alarms_frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = pandas(py, "alarms_frame")?;
        let columns = [
            "source",
            "name",
            "start",
            "end",
            "kind",
            "peak",
            "delivered",
            "delivered_lo",
            "delivered_hi",
            "explained",
            "excitation",
        ];
        let rows = PyList::empty(py);
        let num = |d: &Bound<'py, PyAny>, k: &str| -> PyResult<f64> {
            Ok(match d.get_item(k) {
                Ok(v) if !v.is_none() => v.extract()?,
                _ => f64::NAN,
            })
        };
        let add = |source: &str, name: String, a: &Bound<'py, PyAny>| -> PyResult<()> {
            let ci = a.get_item("delivered_ci").ok().filter(|v| !v.is_none());
            let (lo, hi) = match ci {
                Some(ci) => (ci.get_item(0)?.extract()?, ci.get_item(1)?.extract()?),
                None => (f64::NAN, f64::NAN),
            };
            let kind: Option<String> = match a.get_item("kind") {
                Ok(v) if !v.is_none() => Some(v.extract()?),
                _ => None,
            };
            let row = (
                source,
                name,
                num(a, "start")?,
                num(a, "end")?,
                kind,
                num(a, "peak")?,
                num(a, "delivered")?,
                lo,
                hi,
                num(a, "explained")?,
                num(a, "excitation")?,
            );
            rows.append(row)
        };
        if let Some(events) = &self.alarms {
            let events = events.bind(py);
            for (source, key) in [("actuator", "actuators"), ("sensor", "sensors")] {
                let Ok(list) = events.get_item(key) else {
                    continue;
                };
                for entry in list.try_iter()? {
                    let entry = entry?;
                    let name: String = entry.get_item("name")?.extract()?;
                    for a in entry.get_item("alarms")?.try_iter()? {
                        add(source, name.clone(), &a?)?;
                    }
                }
            }
            if let Ok(st) = events.get_item("structure") {
                if let Ok(list) = st.get_item("alarms") {
                    for a in list.try_iter()? {
                        add("structure", "structure".into(), &a?)?;
                    }
                }
            }
        }
        let kwargs = PyDict::new(py);
        kwargs.set_item("columns", columns.to_vec())?;
        let frame = pd
            .getattr("DataFrame")?
            .getattr("from_records")?
            .call((rows,), Some(&kwargs))?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("ignore_index", true)?;
        frame.call_method("sort_values", ("start",), Some(&kwargs))
    }
}

/// pandas, or an error saying that `what` needs it.
fn pandas<'py>(py: Python<'py>, what: &str) -> PyResult<Bound<'py, PyModule>> {
    py.import("pandas").map_err(|_| {
        error(format!(
            "Monitored.{what}() needs pandas: pip install pandas (the arrays are there as t, residuals, levels and delivered)"
        ))
    })
}

impl Monitored {
    fn new(py: Python<'_>, det: &monitoring::Detector, out: Run) -> PyResult<Self> {
        if let Some(text) = out.offsets.as_ref().and_then(|o| o.warning(det)) {
            arrays::warn(py, &text)?;
        }
        if let Some(text) = out.structure.as_ref().and_then(|s| s.fit_warning.as_deref()) {
            arrays::warn(py, text)?;
        }
        if let Some(end) = out.structure.as_ref().and_then(|s| s.at_range_end) {
            arrays::warn(
                py,
                &format!("the tracked frequency scale sits at the end of the range it may follow ({end:.5}) over most of the record: the structure may have moved further, or the record's excitation differs from the healthy records' so that no scale in range explains it; a wider drift_range, or drift=False"),
            )?;
        }
        let delivered = monitoring::monitor::delivered_series(det, &out);
        let series = |pick: fn(&monitoring::delivered::Estimate) -> f64| {
            delivered.as_ref().map(|d| {
                let n = out.time.len();
                Array2::from_shape_fn((n, d.len()), |(k, i)| {
                    d[i][k].as_ref().map_or(f64::NAN, pick)
                })
                .into_pyarray(py)
                .unbind()
            })
        };
        let alarms = match (&det.calibration, &out.alarms) {
            (Some(cal), Some(found)) => {
                let events = Events::new(cal, found)
                    .with_sensors(det, out.sensor_alarms.as_deref())
                    .with_structure(out.structure.as_ref())
                    .with_offsets(det, out.offsets.as_ref());
                Some(arrays::from_json(py, &events.to_json())?.unbind())
            }
            _ => None,
        };
        Ok(Monitored {
            actuators: det.inputs.clone(),
            delivered: series(|e| e.delivered),
            delivered_lo: series(|e| e.ci[0]),
            delivered_hi: series(|e| e.ci[1]),
            t: out.time.clone().into_pyarray(py).unbind(),
            residuals: arrays::columns_to_numpy(py, &out.residuals).unbind(),
            levels: out
                .levels
                .as_ref()
                .map(|l| arrays::columns_to_numpy(py, l).unbind()),
            alarms,
            summary: arrays::to_python(py, &out.summary)?.unbind(),
            offsets: match &out.offsets {
                Some(o) => Some(
                    arrays::to_python(py, &monitoring::monitor::OffsetEvents::new(det, o))?
                        .unbind(),
                ),
                None => None,
            },
            structure: match &out.structure {
                Some(s) => Some(structure_dict(py, s)?.into_any().unbind()),
                None => None,
            },
        })
    }
}

/// Sample-by-sample monitoring: `push` one sample at a time (from an acquisition loop);
/// the same numbers as `Detector.monitor` on the whole record.
#[pyclass(module = "fdi")]
pub struct Stream {
    monitor: Monitor,
    det: monitoring::Detector,
    t0: f64,
    /// Whether the first search's fit has been looked at (for its warning, once).
    fit_seen: bool,
}

#[pymethods]
impl Stream {
    /// Pushes one sample.
    ///
    /// A NaN output is a dropout of that sensor: the detectors that use it pause (NaN
    /// residuals) and refill their history after it. A refused sample (a NaN input, a
    /// wrong count, a bad time step) raises and changes nothing.
    ///
    /// Parameters
    /// ----------
    /// inputs : list of float
    ///     One commanded value per actuator, in the detector's order.
    /// outputs : list of float
    ///     One value per sensor, in the detector's order.
    /// t : float, optional
    ///     The sample's time, s. Default `t0 + k dt`.
    ///
    /// Returns
    /// -------
    /// dict or None
    ///     None until `p + 1` samples have been seen; then `t`, `residuals`, `levels` (with
    ///     a calibration), `changes` (alarms that came on or went off), `sensor_changes`,
    ///     `frequency_scale` (None without drift tracking), `structure_change` ("on", "off"
    ///     or None: a structure alarm of kind drift) and `local_change` (the same for kind
    ///     change: every actuator lit with nothing its signature explains).
    #[pyo3(signature = (inputs, outputs, t=None))]
    fn push<'py>(
        &mut self,
        py: Python<'py>,
        inputs: Vec<f64>,
        outputs: Vec<f64>,
        t: Option<f64>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let t = t.unwrap_or(self.t0 + self.monitor.samples() as f64 * self.det.record_dt());
        let Some(step) = self
            .monitor
            .push(t, &outputs, &inputs)
            .map_err(monitor_fail)?
        else {
            return Ok(None);
        };
        let out = PyDict::new(py);
        out.set_item("t", step.t)?;
        out.set_item("residuals", step.residuals.to_vec())?;
        out.set_item("levels", step.levels.map(<[f64]>::to_vec))?;
        let changes = PyList::empty(py);
        for change in step.changes {
            let c = PyDict::new(py);
            match *change {
                AlarmChange::On { actuator, t, level } => {
                    c.set_item("actuator", &self.det.inputs[actuator])?;
                    c.set_item("alarm", "on")?;
                    c.set_item("t", t)?;
                    c.set_item("level", level)?;
                }
                AlarmChange::Off { actuator, alarm } => {
                    c.set_item("actuator", &self.det.inputs[actuator])?;
                    c.set_item("alarm", "off")?;
                    c.set_item("t", alarm.end)?;
                    c.set_item("interval", arrays::to_python(py, &alarm)?)?;
                }
            }
            changes.append(c)?;
        }
        out.set_item("changes", changes)?;
        let sensors = PyList::empty(py);
        for change in step.sensor_changes {
            let c = PyDict::new(py);
            match change {
                SensorChange::On {
                    sensor,
                    t,
                    start,
                    dropout,
                } => {
                    c.set_item("sensor", &self.det.outputs[*sensor])?;
                    c.set_item("alarm", "on")?;
                    c.set_item("t", t)?;
                    c.set_item("start", start)?;
                    c.set_item("dropout", dropout)?;
                }
                SensorChange::Off { sensor, alarm } => {
                    c.set_item("sensor", &self.det.outputs[*sensor])?;
                    c.set_item("alarm", "off")?;
                    c.set_item("t", alarm.end)?;
                    c.set_item("interval", arrays::to_python(py, alarm)?)?;
                }
            }
            sensors.append(c)?;
        }
        out.set_item("sensor_changes", sensors)?;
        out.set_item("frequency_scale", step.scale)?;
        let on_off = |c: Option<bool>| c.map(|on| if on { "on" } else { "off" });
        out.set_item("structure_change", on_off(step.structure_change))?;
        out.set_item("local_change", on_off(step.local_change))?;
        // As `monitor` warns: once, as the first search ends.
        if !self.fit_seen && self.monitor.scale_fit().is_some() {
            self.fit_seen = true;
            if let Some(text) = self.monitor.fit_warning() {
                arrays::warn(py, &text)?;
            }
        }
        Ok(Some(out))
    }

    /// Samples accepted so far.
    #[getter]
    fn samples(&self) -> u64 {
        self.monitor.samples()
    }

    /// The alarms so far as the events file lists them (those still on have `end: None`);
    /// `None` without a calibration.
    #[getter]
    fn alarms<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match (&self.det.calibration, self.monitor.alarms()) {
            (Some(cal), Some(found)) => {
                let events = Events::new(cal, &found)
                    .with_sensors(&self.det, self.monitor.sensor_alarms().as_deref())
                    .with_structure(Structure::of(&self.monitor).as_ref())
                    .with_offsets(&self.det, self.monitor.offsets().as_ref());
                Ok(Some(arrays::from_json(py, &events.to_json())?))
            }
            _ => Ok(None),
        }
    }

    /// With an operating point in the detector: the check of the stream's offsets, as
    /// `Monitored.offsets` (over the samples so far until its first 10 s are in); else `None`.
    #[getter]
    fn offsets<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.monitor
            .offsets()
            .map(|o| arrays::to_python(py, &monitoring::monitor::OffsetEvents::new(&self.det, &o)))
            .transpose()
    }

    /// With the drift tracked: the structure so far, as `Monitored.structure`; else `None`.
    #[getter]
    fn structure<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        Structure::of(&self.monitor)
            .map(|s| structure_dict(py, &s))
            .transpose()
    }

    /// `{"rows", "rms", "max_abs"}` of the residuals so far.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arrays::to_python(py, &self.monitor.summary())
    }

    /// The delivered fraction of each actuator over the longest full window (`None` per
    /// actuator until one is full, where the command over it is below 1% of the healthy
    /// records' strongest, or without a delivered-fraction calibration).
    #[getter]
    fn delivered(&self) -> Vec<Option<f64>> {
        (0..self.det.inputs.len())
            .map(|i| self.monitor.delivered(i).map(|e| e.delivered))
            .collect()
    }
}
