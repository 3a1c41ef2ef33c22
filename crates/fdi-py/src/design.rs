//! `fdi.design`: identification settings searched and scored on held-out healthy data, the
//! best detector calibrated (method.md section 8), as `fdi design` does.

use crate::arrays::{self, error};
use crate::detector::Detector;
use crate::model::{self, Model};
use ::design::{DesignError, DesignParams};
use monitoring::alarm::CalibrationParams;
use pyo3::prelude::*;

/// The fields a [`Design`] pickles and compares by.
const DESIGN_FIELDS: &[&str] = &[
    "detector",
    "model",
    "candidates",
    "chosen",
    "best",
    "identified_on",
    "scored_on",
    "sensitivity",
    "max_detection_time",
    "coherence",
    "outputs_tried",
    "dropped_outputs",
    "outputs_reason",
    "held_out_scale",
    "timings",
];

/// What `fdi.design` found.
#[pyclass(module = "fdi", frozen, get_all)]
pub struct Design {
    /// The calibrated detector of the winning settings.
    pub detector: Py<Detector>,
    /// Its identified model.
    pub model: Py<Model>,
    /// Every candidate scored: dicts with `observer_order`, `order`, `alpha`, `beta`,
    /// `horizon`, `rel_tol`, `contrast` (per actuator), `score` (the worst actuator's),
    /// `unstable`, `failed`, `seconds` (the wall-clock time its scoring took) and
    /// `drift_gain` (how much more strongly its detectors reach sensor noise with the
    /// structure up to 2% softer or stiffer; `None` where the choice did not rank it).
    pub candidates: Py<PyAny>,
    /// Index of the winner in `candidates`.
    pub chosen: usize,
    /// Index of the best score in `candidates`.
    pub best: usize,
    /// The data identified on, in words.
    pub identified_on: String,
    /// The held-out data scored and calibrated on, in words.
    pub scored_on: String,
    /// What the detector can see, per actuator: dicts with `name`, `total_failure_s` and
    /// `half_loss_s` (seconds to detect a total failure and a 50% loss, 95% of the time at
    /// the calibrated false-alarm rate; `None`: never), `smallest_loss` (pairs `[seconds,
    /// loss]`: the smallest loss `1 - delivered` detected within 1, 10 and 60 s) and
    /// `longest_window_s`; `None` without the calibration's numbers.
    pub sensitivity: Option<Py<PyAny>>,
    /// The bound on the time to detect a total failure the design was held to, s.
    pub max_detection_time: f64,
    /// Each output's coherence with the inputs (the share of its energy they explain, 0..1),
    /// by name, in the order given.
    pub coherence: Py<PyAny>,
    /// The output sets searched (the first: every output given; then without the weak ones):
    /// dicts with `outputs`, `score` (the best worst-actuator contrast, `None`: no detector)
    /// and `failed` (why not).
    pub outputs_tried: Py<PyAny>,
    /// The outputs given that the detector does not use.
    pub dropped_outputs: Vec<String>,
    /// Why these outputs, in words.
    pub outputs_reason: String,
    /// The held-out records' frequency scale against the identification records' (every
    /// natural frequency times it), estimated before scoring; beyond 0.001 from 1 the
    /// candidates were scored at it (the detector stays the identified structure's, its
    /// thresholds learnt with the drift tracked). `None` if it could not
    /// be estimated.
    pub held_out_scale: Option<f64>,
    /// Where the search's time went: a dict from stage (``"okid gram"``, ``"era factor"``,
    /// ``"score"``, ``"winner: era sweep"``, ``"detector"``, ...) to wall-clock seconds, in
    /// the order the stages ran; each candidate's own time is its ``"seconds"``. A measurement
    /// of this run, not part of the detector.
    pub timings: Py<PyAny>,
}

#[pymethods]
impl Design {
    /// Pickling (multiprocessing, joblib, dask) by its fields (the detector and model
    /// through their file formats).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, pyo3::types::PyDict>,))> {
        let restore = slf.py().get_type::<Design>().getattr("_restore")?;
        Ok((restore, (arrays::state_of(slf.as_any(), DESIGN_FIELDS)?,)))
    }

    /// A result from its pickled fields.
    #[staticmethod]
    fn _restore(state: &Bound<'_, pyo3::types::PyDict>) -> PyResult<Design> {
        let f = |name: &str| arrays::field(state, name);
        Ok(Design {
            detector: f("detector")?.extract()?,
            model: f("model")?.extract()?,
            candidates: f("candidates")?.extract()?,
            chosen: f("chosen")?.extract()?,
            best: f("best")?.extract()?,
            identified_on: f("identified_on")?.extract()?,
            scored_on: f("scored_on")?.extract()?,
            sensitivity: f("sensitivity")?.extract()?,
            max_detection_time: f("max_detection_time")?.extract()?,
            coherence: f("coherence")?.extract()?,
            outputs_tried: f("outputs_tried")?.extract()?,
            dropped_outputs: f("dropped_outputs")?.extract()?,
            outputs_reason: f("outputs_reason")?.extract()?,
            held_out_scale: f("held_out_scale")?.extract()?,
            timings: f("timings")?.extract()?,
        })
    }

    /// Equal when the search found the same: every field but the measurements (`timings`,
    /// each candidate's `seconds`).
    fn __eq__(slf: &Bound<'_, Self>, other: &Bound<'_, PyAny>) -> PyResult<bool> {
        if other.cast::<Design>().is_err() {
            return Ok(false);
        }
        for name in DESIGN_FIELDS.iter().filter(|n| **n != "timings") {
            if !arrays::values_equal(&slf.getattr(*name)?, &other.getattr(*name)?, &["seconds"])? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// A summary: the chosen settings, their score, the search's size.
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let c = self.candidates.bind(py).get_item(self.chosen)?;
        let get = |k: &str| -> PyResult<String> { Ok(c.get_item(k)?.str()?.to_string()) };
        let score: f64 = c.get_item("score")?.extract()?;
        Ok(format!(
            "Design(observer order {}, order {}, horizon {}, score {score:.2} of {} candidates; identified on {}, scored on {}{})",
            get("observer_order")?,
            get("order")?,
            get("horizon")?,
            self.candidates.bind(py).len()?,
            self.identified_on,
            self.scored_on,
            if self.dropped_outputs.is_empty() {
                String::new()
            } else {
                format!("; without {}", self.dropped_outputs.join(", "))
            }
        ))
    }
}

/// Designs a calibrated detector from healthy records: the short path.
///
/// Observer and model orders (then horizons and Eq. 9 cut-offs) are searched; every
/// candidate is scored on held-out healthy data by its worst actuator's contrast
/// `RMS(signature) / RMS(residual)` (method.md section 8), and the smallest model within 5%
/// of the best wins (each contrast divided by its detectors' sensor-noise gain beyond 2 on
/// the structure up to 2% softer or stiffer), calibrated on the held-out data. Outputs the inputs explain poorly are
/// searched without too (`Design.outputs_reason` says which set was kept and why).
///
/// Parameters
/// ----------
/// inputs, outputs : array_like or DataFrame, or a list of them
///     Healthy records: one row per sample, one column per channel. With one record its
///     last `holdout` fraction is held out; with several, the last record.
/// dt : float
///     Sample time, s.
/// input_names, output_names : list of str, optional
///     Channel names. Default: a DataFrame's columns, else `u1..`, `y1..`.
/// false_alarm_rate : float, default 0.1
///     Target false alarms per hour of the calibrated thresholds.
/// window : int, optional
///     Samples in the windowed RMS the alarms test. Default: the calibration's (32).
/// observer_orders : list of int, optional
///     OKID observer orders to try. Default: a ladder of 5 up to identify's default.
/// orders : list of int, optional
///     Model orders to try. Default: a ladder up to `max_order`.
/// max_order : int, default 400
///     The largest model order of the ladder.
/// min_contrast : float, default 0.0
///     Refuse when the best contrast is below this (0: no bar on the contrast).
/// holdout : float, default 0.4
///     The fraction of a single record held out for scoring and calibration.
/// variant : {"auto", "displacement", "acceleration"}, default "auto"
///     The detection equations (method.md sections 2-3); "auto" takes the acceleration
///     variant where the direct term `D` is significant.
/// taper : float, default 1
///     Width of every candidate's Eq. 9 cut-off, as `synthesize`'s `taper` (4 smooths the
///     drift tracking's detectors on band-limited records); 1 is the hard cut.
/// from_rest : bool, default False
///     Assume the structure at rest before each record.
/// sensor_banks : bool, default True
///     With at least one more output than inputs, also build the sensor banks, so that
///     monitoring names a failed sensor instead of blaming the actuators.
/// keep_offsets : bool, default False
///     Work about zero instead of the channels' means.
/// resample : None, "off", "auto" or float, default None
///     The rate to identify and detect at: the records' ("off", None), identify's low band
///     ("auto") or about this many Hz. The detector decimates what it monitors alike.
/// max_detection_time : float, optional
///     Refuse when a total failure of some actuator would take longer than this, s, to
///     detect at the calibrated false-alarm rate. Default: 20 periods of the structure's
///     first mode, at least 1 s.
/// repair_spikes : bool, default False
///     Repair the spikes found in the records first.
/// weak_outputs : {"try", "keep"}, default "try"
///     "try" also searches without the outputs the inputs explain poorly (a coherence
///     below 0.8 times the best output's); "keep" uses every output given.
///
/// Returns
/// -------
/// Design
///     The detector, its model, every candidate, what the detector can see and `timings`.
///
/// Raises
/// ------
/// FdiError
///     Bad arrays or settings, or no detector good enough (the message says what it could
///     see). Refused for `max_detection_time`, the error also has `candidates` (every one
///     scored, as `Design.candidates`), `calibrated` (the indices of those calibrated, each
///     missing the bound, the chosen one first), `sensitivity` (what the chosen one can
///     see, as `Design.sensitivity`) and `timings`. Ctrl-C stops the search within a
///     second.
#[pyfunction]
#[pyo3(signature = (inputs, outputs, dt, *, input_names=None, output_names=None, false_alarm_rate=0.1, window=None, observer_orders=None, orders=None, max_order=400, min_contrast=0.0, holdout=0.4, variant="auto", taper=1.0, from_rest=false, sensor_banks=true, keep_offsets=false, resample=None, max_detection_time=None, repair_spikes=false, weak_outputs="try"))]
#[allow(clippy::too_many_arguments)]
pub fn design(
    py: Python<'_>,
    inputs: &Bound<'_, PyAny>,
    outputs: &Bound<'_, PyAny>,
    dt: f64,
    input_names: Option<Vec<String>>,
    output_names: Option<Vec<String>>,
    false_alarm_rate: f64,
    window: Option<i64>,
    observer_orders: Option<Vec<i64>>,
    orders: Option<Vec<i64>>,
    max_order: i64,
    min_contrast: f64,
    holdout: f64,
    variant: &str,
    taper: f64,
    from_rest: bool,
    sensor_banks: bool,
    keep_offsets: bool,
    resample: Option<&Bound<'_, PyAny>>,
    max_detection_time: Option<f64>,
    repair_spikes: bool,
    weak_outputs: &str,
) -> PyResult<Design> {
    let weak_outputs = match weak_outputs {
        "try" => ::design::outputs::WeakOutputs::Try,
        "keep" => ::design::outputs::WeakOutputs::Keep,
        other => {
            return Err(error(format!(
                "weak_outputs={other:?}: expected \"try\" (search without the outputs the inputs explain poorly too) or \"keep\" (every output given)"
            )))
        }
    };
    let dt = arrays::check_dt(dt)?;
    let window = arrays::whole_opt("window", window, 1, "the alarm window (samples)")?;
    let observer_orders = arrays::wholes(
        "observer_orders",
        observer_orders,
        1,
        "an observer order (past samples in OKID's fit)",
    )?;
    let orders = arrays::wholes("orders", orders, 1, "a model order (states)")?;
    let max_order = arrays::whole(
        "max_order",
        max_order,
        1,
        "the largest model order searched",
    )?;
    let recs = arrays::records(py, inputs, outputs, None)?;
    let (input_names, output_names) = recs.names(input_names, output_names)?;
    recs.check_finite(&input_names, &output_names)?;
    let params = DesignParams {
        observer_order_list: observer_orders,
        order_list: orders,
        max_order,
        variant: crate::detector::variant(variant)?,
        taper,
        holdout,
        min_contrast,
        calibration: CalibrationParams {
            window: window.unwrap_or(CalibrationParams::default().window),
            false_alarm_rate,
            ..Default::default()
        },
        initial_state: model::initial_state(from_rest),
        sensor_banks,
        keep_offsets,
        band: band(resample, dt)?,
        max_detection_time,
        repair_spikes,
        weak_outputs,
        ..Default::default()
    };
    // On its own thread: Ctrl-C returns at once and stops the search at its next candidate.
    let cancel = params.cancel.clone();
    let found = crate::interrupt::run(py, &cancel, move || {
        model::with_records(&recs, |io| {
            ::design::design(io, dt, input_names, output_names, &params)
        })
    })?;
    let d = match found {
        Ok(d) => d,
        Err(e @ DesignError::Undetectable { .. }) => {
            let err = error(format!(
                "designing a detector: {e}. {} (max_detection_time)",
                ::design::UNDETECTABLE_ADVICE
            ));
            // What the refusal rests on, as the command line prints it.
            if let DesignError::Undetectable {
                tried, sensitivity, ..
            } = &e
            {
                let value = err.value(py);
                value.setattr("candidates", arrays::to_python(py, &tried.candidates)?)?;
                value.setattr("calibrated", tried.calibrated.clone())?;
                value.setattr("sensitivity", arrays::to_python(py, sensitivity)?)?;
                value.setattr("timings", arrays::timings(py, &tried.timings)?)?;
            }
            return Err(err);
        }
        Err(e @ DesignError::LowContrast { .. }) => {
            return Err(error(format!(
                "designing a detector: {e}. {} (min_contrast)",
                ::design::LOW_CONTRAST_ADVICE
            )))
        }
        Err(e) => {
            return Err(error(format!(
                "designing a detector: {}",
                arrays::report(&e)
            )))
        }
    };
    crate::words::banks(py, &d.banks)?;
    crate::words::warnings(py, &d.warnings)?;
    if let Some(why) = &d.no_delivered {
        arrays::warn(py, &format!("no delivered-fraction test: {why}"))?;
    }
    let held_out = d.detector.design.as_ref().and_then(|s| s.held_out_scale);
    if let Some(text) = held_out.and_then(::design::held_out_scale_problem) {
        arrays::warn(py, &format!("{text}; monitor with drift=False"))?;
    }
    let coherence = pyo3::types::PyDict::new(py);
    for c in &d.outputs.coherence {
        coherence.set_item(&c.output, c.explained)?;
    }
    Ok(Design {
        timings: arrays::timings(py, &d.timings)?.unbind(),
        coherence: coherence.into_any().unbind(),
        outputs_tried: arrays::to_python(py, &d.outputs.tried)?.unbind(),
        dropped_outputs: d.outputs.dropped(),
        outputs_reason: d.outputs.reason.clone(),
        held_out_scale: d.detector.design.as_ref().and_then(|s| s.held_out_scale),
        sensitivity: match &d.sensitivity {
            Some(s) => Some(arrays::to_python(py, s)?.unbind()),
            None => None,
        },
        max_detection_time: d.max_detection_time,
        candidates: arrays::to_python(py, &d.candidates)?.unbind(),
        chosen: d.chosen,
        best: d.best,
        identified_on: d.split.identified_on(),
        scored_on: d.split.scored_on(),
        model: Py::new(py, Model::of(d.identified.model_file()))?,
        detector: Py::new(py, Detector::of(d.detector))?,
    })
}

/// `resample=`: `None` or `"off"` (the records' rate), `"auto"` (the low band) or a rate in Hz.
fn band(resample: Option<&Bound<'_, PyAny>>, dt: f64) -> PyResult<::design::Band> {
    let Some(v) = resample else {
        return Ok(::design::Band::Records);
    };
    if let Ok(text) = v.extract::<String>() {
        return match text.as_str() {
            "auto" => Ok(::design::Band::Auto),
            "off" => Ok(::design::Band::Records),
            other => Err(error(format!(
                "resample={other:?}: expected \"auto\", \"off\" or a rate in Hz"
            ))),
        };
    }
    let hz: f64 = v
        .extract()
        .map_err(|_| error("resample: expected \"auto\", \"off\" or a rate in Hz".to_string()))?;
    lti::resample::factor(dt, hz)
        .map(::design::Band::Factor)
        .map_err(|e| error(format!("resample={hz}: {e}")))
}
