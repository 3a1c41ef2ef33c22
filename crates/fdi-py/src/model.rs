//! `fdi.identify` and `fdi.Model`: OKID + ERA (method.md sections 5-6) on numpy records,
//! and the model file.

use crate::arrays::{self, error, fail};
use files::model_file::ModelFile;
use lti::StateSpace;
use numpy::{Complex64, IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

/// A discrete state-space model `x(k+1) = A x(k) + B u(k)`, `y(k) = C x(k) + D u(k)`
/// (Eq. 1), with its channel names, sample time and, when identified, what identification
/// learnt (modes, Hankel singular values, fit). The same content as the CLI's model file.
#[pyclass(module = "fdi", frozen)]
pub struct Model {
    pub file: ModelFile,
    /// Where identification's time went, when this object was identified here.
    pub timings: Option<lti::timing::Timings>,
}

impl Model {
    /// The model of `file`, with no timings.
    pub fn of(file: ModelFile) -> Self {
        Self {
            file,
            timings: None,
        }
    }

    /// The identification metadata, if the model was identified.
    fn identification(&self) -> Option<&serde_json::Value> {
        self.file.extra.get("identification")
    }
}

#[pymethods]
impl Model {
    /// Where `fdi.identify`'s time went: a dict from stage (``"okid gram"``,
    /// ``"okid solve"``, ``"era factor"``, ``"era sweep"``, ...) to wall-clock seconds, in
    /// the order the stages ran; ``None`` for a model loaded, built or unpickled. A
    /// measurement of that run: not part of the model, its file or ``==``.
    #[getter]
    fn timings<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.timings
            .as_ref()
            .map(|t| arrays::timings(py, t))
            .transpose()
    }

    /// The state matrix `A` (n x n).
    #[getter]
    fn a<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::to_numpy(py, self.file.model.a())
    }

    /// The input matrix `B` (n x r).
    #[getter]
    fn b<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::to_numpy(py, self.file.model.b())
    }

    /// The output matrix `C` (q x n).
    #[getter]
    fn c<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::to_numpy(py, self.file.model.c())
    }

    /// The direct term `D` (q x r).
    #[getter]
    fn d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arrays::to_numpy(py, self.file.model.d())
    }

    /// Sample time, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.file.model.dt()
    }

    /// Input (actuator) names.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.file.model.inputs().to_vec()
    }

    /// Output (sensor) names.
    #[getter]
    fn outputs(&self) -> Vec<String> {
        self.file.model.outputs().to_vec()
    }

    /// Model order `n`.
    #[getter]
    fn order(&self) -> usize {
        self.file.model.n()
    }

    /// The eigenvalues of `A`.
    #[getter]
    fn poles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        self.file
            .model
            .poles()
            .into_iter()
            .map(|l| Complex64::new(l.re, l.im))
            .collect::<Vec<_>>()
            .into_pyarray(py)
    }

    /// The largest `|lambda|` of `A` (at least 1: unstable).
    #[getter]
    fn spectral_radius(&self) -> f64 {
        self.file.model.spectral_radius()
    }

    /// The modes, by frequency: dicts with `frequency_hz`, `damping_ratio`, `eigenvalue`
    /// (a complex number, as in `poles`) and, for an identified model, `mpc` and `emac`
    /// (ERA's modal accuracy indicators, method.md section 6) and `shape` (a complex array,
    /// one entry per output, its largest entry 1); without identification `mpc` and `emac`
    /// are `None`.
    #[getter]
    fn modes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        if let Some(modes) = self.identification().and_then(|id| id.get("modes")) {
            // The model file's `[re, im]` pairs as complex numbers.
            let list = arrays::to_python(py, modes)?;
            for mode in list.try_iter()? {
                let mode = mode?;
                let pair = |v: &Bound<'py, PyAny>| -> PyResult<Complex64> {
                    let pair: [f64; 2] = v.extract()?;
                    Ok(Complex64::new(pair[0], pair[1]))
                };
                if let Ok(v) = mode.get_item("eigenvalue") {
                    let l = pair(&v)?;
                    mode.set_item(
                        "eigenvalue",
                        pyo3::types::PyComplex::from_doubles(py, l.re, l.im),
                    )?;
                }
                if let Ok(v) = mode.get_item("shape") {
                    let shape = v
                        .try_iter()?
                        .map(|e| pair(&e?))
                        .collect::<PyResult<Vec<_>>>()?;
                    mode.set_item("shape", shape.into_pyarray(py))?;
                }
            }
            return Ok(list);
        }
        let dt = self.file.model.dt();
        let mut poles: Vec<faer::c64> = self
            .file
            .model
            .poles()
            .into_iter()
            .filter(|l| l.im >= 0.0)
            .collect();
        poles.sort_by(|a, b| {
            let fa = era::pole_frequency_damping(*a, dt).0;
            fa.total_cmp(&era::pole_frequency_damping(*b, dt).0)
        });
        let list = PyList::empty(py);
        for l in poles {
            let (f, z) = era::pole_frequency_damping(l, dt);
            let mode = PyDict::new(py);
            mode.set_item("frequency_hz", f)?;
            mode.set_item("damping_ratio", z)?;
            mode.set_item(
                "eigenvalue",
                pyo3::types::PyComplex::from_doubles(py, l.re, l.im),
            )?;
            mode.set_item("mpc", py.None())?;
            mode.set_item("emac", py.None())?;
            list.append(mode)?;
        }
        Ok(list.into_any())
    }

    /// The Hankel matrix's singular values (ERA, Eq. 31 of method.md), or `None` for a
    /// model that was not identified.
    #[getter]
    fn hankel_singular_values<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let values: Vec<f64> = self
            .identification()?
            .get("hankel_singular_values")
            .and_then(|v| serde_json::from_value(v.clone()).ok())?;
        Some(values.into_pyarray(py))
    }

    /// Each output's coherence with the inputs over the records identified from: the share of
    /// its energy (about its mean) the inputs explain, 0..1, by name (Welch; a lower bound
    /// where the structure rings longer than the spectra's segments). Well below the others:
    /// the channel carries excitation nobody measured. `None` for a
    /// model not identified, or from records too short to tell.
    #[getter]
    fn coherence<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, pyo3::types::PyDict>>> {
        let Some(list) = self
            .identification()
            .and_then(|v| v.get("coherence"))
            .and_then(|v| {
                serde_json::from_value::<Vec<files::coherence::ChannelCoherence>>(v.clone()).ok()
            })
            .filter(|l| !l.is_empty())
        else {
            return Ok(None);
        };
        let d = pyo3::types::PyDict::new(py);
        for c in list {
            d.set_item(c.output, c.explained)?;
        }
        Ok(Some(d))
    }

    /// What identification recorded (settings, modes, fit, ...), as in the model file's
    /// `identification` field; `None` for a model that was not identified.
    #[getter]
    fn identification_info<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.identification()
            .map(|v| arrays::to_python(py, v))
            .transpose()
    }

    /// The channels' means the model was identified about, as in the model file's
    /// `operating_point` (`{"inputs", "outputs", "input_rms", "output_rms"}`, lists in
    /// channel order); `None` for a model identified with `keep_offsets=True` or not
    /// identified.
    #[getter]
    fn operating_point<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.file
            .operating_point()
            .map(|op| arrays::to_python(py, &files::operating_point::to_value(&op)))
            .transpose()
    }

    /// Writes the model file (the CLI's format), atomically.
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
        self.file.write(&path).map_err(fail)
    }

    /// Reads a model file (written by `fdi identify`, `fdi simulate --model-out` or `save`).
    ///
    /// Parameters
    /// ----------
    /// path : str or os.PathLike
    ///     The model file (JSON).
    ///
    /// Returns
    /// -------
    /// Model
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Model> {
        Ok(Model::of(ModelFile::read(&path).map_err(fail)?))
    }

    /// A model from its matrices: `x(k+1) = A x(k) + B u(k)`, `y(k) = C x(k) + D u(k)` (Eq. 1).
    ///
    /// Parameters
    /// ----------
    /// a, b, c : array_like
    ///     `A` (n x n), `B` (n x r), `C` (q x n).
    /// d : array_like or None
    ///     `D` (q x r); None is zero.
    /// dt : float
    ///     Sample time, s.
    /// inputs, outputs : list of str, optional
    ///     Channel names. Default `u1..ur`, `y1..yq`.
    ///
    /// Returns
    /// -------
    /// Model
    #[staticmethod]
    #[pyo3(signature = (a, b, c, d, dt, *, inputs=None, outputs=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_matrices(
        py: Python<'_>,
        a: &Bound<'_, PyAny>,
        b: &Bound<'_, PyAny>,
        c: &Bound<'_, PyAny>,
        d: Option<&Bound<'_, PyAny>>,
        dt: f64,
        inputs: Option<Vec<String>>,
        outputs: Option<Vec<String>>,
    ) -> PyResult<Model> {
        let (a, b, c) = (
            arrays::matrix(py, a, "a")?,
            arrays::matrix(py, b, "b")?,
            arrays::matrix(py, c, "c")?,
        );
        let d = match d {
            Some(d) => arrays::matrix(py, d, "d")?,
            None => faer::Mat::zeros(c.nrows(), b.ncols()),
        };
        let inputs = arrays::names(inputs, b.ncols(), "u", "inputs")?;
        let outputs = arrays::names(outputs, c.nrows(), "y", "outputs")?;
        let model = StateSpace::new(a, b, c, d, dt, inputs, outputs).map_err(fail)?;
        Ok(Model::of(ModelFile::new(model)))
    }

    /// Simulates the model.
    ///
    /// Parameters
    /// ----------
    /// inputs : array_like
    ///     N x r: one row per sample, one column per input, in the model's order.
    /// x0 : list of float, optional
    ///     The initial state (n values). Default: at rest.
    ///
    /// Returns
    /// -------
    /// numpy.ndarray
    ///     The outputs, N x q.
    #[pyo3(signature = (inputs, x0=None))]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
        x0: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = &self.file.model;
        let u = arrays::columns(py, inputs, "inputs")?;
        if u.len() != m.r() {
            return Err(error(format!(
                "inputs: {} columns, the model has {} inputs ({})",
                u.len(),
                m.r(),
                m.inputs().join(", ")
            )));
        }
        if let Some(x) = &x0 {
            if x.len() != m.n() {
                return Err(error(format!(
                    "x0: {} values, the model has {} states",
                    x.len(),
                    m.n()
                )));
            }
        }
        check_inputs(&u, m.inputs())?;
        let slices: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
        let y = py.detach(|| m.simulate(&slices, x0.as_deref()));
        Ok(arrays::columns_to_numpy(py, &y))
    }

    /// The model file's JSON text.
    fn to_json(&self) -> String {
        self.file.to_json()
    }

    /// The model file's content as dicts and lists.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arrays::from_json(py, &self.file.to_json())
    }

    /// A model from the model file's content as dicts and lists (what `to_dict` gives).
    ///
    /// Parameters
    /// ----------
    /// d : dict
    ///     The model file's content.
    ///
    /// Returns
    /// -------
    /// Model
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Model> {
        Self::from_json(&arrays::json_text(d)?)
    }

    /// A model from the model file's JSON text.
    ///
    /// Parameters
    /// ----------
    /// text : str
    ///     What `to_json` and `fdi identify` write.
    ///
    /// Returns
    /// -------
    /// Model
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Model> {
        Ok(Model::of(
            ModelFile::from_json(text, std::path::Path::new("<json text>")).map_err(fail)?,
        ))
    }

    /// Pickling (multiprocessing, joblib, dask, `copy.deepcopy`) through the model file's
    /// JSON text: every number round-trips exactly.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_json = py.get_type::<Model>().getattr("from_json")?;
        Ok((from_json, (slf.get().file.to_json(),)))
    }

    /// Equal when their model files are (matrices, names, sample time, metadata).
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Model>()
            .is_ok_and(|o| o.get().file.to_json() == self.file.to_json())
    }

    fn __repr__(&self) -> String {
        let m = &self.file.model;
        format!(
            "Model(order={}, inputs={:?}, outputs={:?}, dt={})",
            m.n(),
            m.inputs(),
            m.outputs(),
            m.dt()
        )
    }
}

/// Checks that input channels are finite.
fn check_inputs(cols: &[Vec<f64>], names: &[String]) -> PyResult<()> {
    for (c, col) in cols.iter().enumerate() {
        if let Some(k) = col.iter().position(|v| !v.is_finite()) {
            return Err(error(format!(
                "inputs: row {k}, column {c} ({:?}): the value is {}, not a finite number",
                names[c], col[k]
            )));
        }
    }
    Ok(())
}

/// Identifies a state-space model from healthy records: OKID, then ERA.
///
/// OKID fits observer Markov parameters by least squares (method.md Eqs. 22-26); ERA
/// realizes them (Eqs. 27-31). The defaults are the command line's (`fdi identify`).
///
/// Parameters
/// ----------
/// inputs, outputs : array_like or DataFrame, or a list of them
///     One row per sample, one column per channel: the measured inputs (forces) and the
///     sensors (accelerations, velocities or displacements). A list holds several records
///     of the same channels. DataFrame columns name the channels.
/// dt : float
///     Sample time, s.
/// order : int, optional
///     Model order (states). Default: chosen by a stabilization sweep of orders up to half the
///     Hankel matrix's smaller side, at most 400.
/// observer_order : int, optional
///     OKID's observer order `l` (past samples in each regression). Default
///     `N / (10 (r + q))` for `N` samples, at most 1000.
/// alpha, beta : int, optional
///     Block rows and columns of ERA's Hankel matrix. Default `l` each.
/// era_dc : int, optional
///     ERA/DC: realize from this many correlation lags of the Hankel matrix instead of
///     plain ERA. Default: plain ERA.
/// from_rest : bool, default False
///     Assume the structure at rest before each record (every sample fits; otherwise the
///     first `l` samples are history only).
/// resample : float, optional
///     Low-pass (zero phase) and decimate to about this rate, Hz, before identifying; the
///     model's `dt` follows.
/// single_band : bool, default False
///     Search the physical modes at the records' rate only (no low band).
/// solver : {"auto", "cholesky", "spectral", "orthogonal"}, default "auto"
///     OKID's least-squares solve; "auto" picks by the Gram matrix's condition.
/// input_names, output_names : list of str, optional
///     Channel names. Default: a DataFrame's columns, else `u1..`, `y1..`.
/// keep_offsets : bool, default False
///     Identify about zero instead of each channel's mean (kept otherwise as the model's
///     `operating_point`).
/// repair_spikes : bool, default False
///     Repair the spikes found (a sample that jumps away from its neighbours and back,
///     beyond 10 robust standard deviations of the second difference); they are listed in
///     `identification_info["spikes"]` either way.
///
/// Returns
/// -------
/// Model
///     With its modes, Hankel singular values, physical modes, fit, coherence and
///     `timings` (seconds per stage).
///
/// Raises
/// ------
/// FdiError
///     Bad arrays or settings, or records that cannot give a model. Ctrl-C interrupts at once.
#[pyfunction]
#[pyo3(signature = (inputs, outputs, dt, *, order=None, observer_order=None, alpha=None, beta=None, era_dc=None, from_rest=false, resample=None, single_band=false, solver="auto", input_names=None, output_names=None, keep_offsets=false, repair_spikes=false))]
#[allow(clippy::too_many_arguments)]
pub fn identify(
    py: Python<'_>,
    inputs: &Bound<'_, PyAny>,
    outputs: &Bound<'_, PyAny>,
    dt: f64,
    order: Option<i64>,
    observer_order: Option<i64>,
    alpha: Option<i64>,
    beta: Option<i64>,
    era_dc: Option<i64>,
    from_rest: bool,
    resample: Option<f64>,
    single_band: bool,
    solver: &str,
    input_names: Option<Vec<String>>,
    output_names: Option<Vec<String>>,
    keep_offsets: bool,
    repair_spikes: bool,
) -> PyResult<Model> {
    let dt = arrays::check_dt(dt)?;
    let order = arrays::whole_opt("order", order, 1, "the model order (states)")?;
    let observer_order = arrays::whole_opt(
        "observer_order",
        observer_order,
        1,
        "the observer order (past samples in OKID's fit)",
    )?;
    let alpha = arrays::whole_opt("alpha", alpha, 1, "the Hankel matrix's block rows")?;
    let beta = arrays::whole_opt("beta", beta, 1, "the Hankel matrix's block columns")?;
    let era_dc = arrays::whole_opt("era_dc", era_dc, 1, "ERA/DC's correlation lags")?;
    let recs = arrays::records(py, inputs, outputs, None)?;
    let (input_names, output_names) = recs.names(input_names, output_names)?;
    recs.check_finite(&input_names, &output_names)?;
    let params = sysid::IdentifyParams {
        order,
        observer_order,
        alpha,
        beta,
        data_correlation: era_dc,
        okid: okid::OkidParams {
            initial_state: initial_state(from_rest),
            solver: match solver {
                "auto" => okid::Solver::Auto,
                "cholesky" => okid::Solver::Cholesky,
                "spectral" => okid::Solver::Spectral,
                "orthogonal" => okid::Solver::Orthogonal,
                other => {
                    return Err(error(format!(
                        "solver: {other:?} is not one of \"auto\", \"cholesky\", \"spectral\", \"orthogonal\""
                    )))
                }
            },
            ..Default::default()
        },
        mode_band: if single_band {
            sysid::ModeBand::Records
        } else {
            sysid::ModeBand::Auto
        },
        keep_offsets,
        repair_spikes,
        skip_spikes: false,
    };
    let k = match resample {
        Some(hz) => lti::resample::factor(dt, hz)
            .map_err(|e| error(format!("resample: {}", arrays::report(&e))))?,
        None => 1,
    };
    // On its own thread: Ctrl-C returns at once (the identification under way finishes on
    // its own, its result dropped).
    let id = crate::interrupt::run(py, &lti::cancel::Cancel::new(), move || {
        with_records(&recs, |io| {
            sysid::with_decimated(io, k, |down| {
                sysid::identify(down, dt * k as f64, input_names, output_names, &params)
            })
        })
    })?
    .map_err(|e| error(format!("identifying a model: {}", arrays::report(&e))))?;
    let mut id = id;
    id.resampled_from = (k > 1).then_some((k, dt));
    if let Some(unstable) = id.instability() {
        arrays::warn(py, &crate::words::instability(&unstable))?;
    }
    Ok(Model {
        file: id.model_file(),
        timings: Some(id.timings),
    })
}

/// What OKID assumes before each record.
pub fn initial_state(from_rest: bool) -> okid::InitialState {
    if from_rest {
        okid::InitialState::Rest
    } else {
        okid::InitialState::Unknown
    }
}

/// Runs `job` on the records as OKID takes them.
pub fn with_records<T>(recs: &arrays::Records, job: impl FnOnce(&[lti::IoRecord<'_>]) -> T) -> T {
    let (u, y) = recs.io();
    let io: Vec<lti::IoRecord<'_>> = u
        .iter()
        .zip(&y)
        .map(|(u, y)| lti::IoRecord {
            inputs: u,
            outputs: y,
        })
        .collect();
    job(&io)
}
