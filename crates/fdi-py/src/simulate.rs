//! `fdi.simulate`: the project's test beds (the paper's Section III system and the eight-bay
//! truss of Section IV), as `fdi simulate` writes them.

use crate::arrays::{self, error};
use crate::model::Model;
use files::model_file::ModelFile;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use testbeds::faults::FaultInterval;
use usecases::scenario::{Scenario, ScenarioError, Setting, Testbed};

/// A scenario's problem with the keyword to change.
fn words(e: ScenarioError) -> PyErr {
    match e {
        ScenarioError::Seconds(m) => error(format!("seconds: {m}")),
        ScenarioError::Noise { force, message } => error(format!(
            "{}: {message}",
            if force { "force_noise" } else { "noise" }
        )),
        ScenarioError::Band(m) => error(format!("band: {m}")),
        ScenarioError::Structure(m) => error(format!("frequency_scale / damage: {m}")),
        ScenarioError::NotForTestbed { setting, .. } => error(match setting {
            Setting::Measure => "measure applies to smd only: the truss has accelerometers",
            Setting::ForceNoise | Setting::Band | Setting::SensorFaults => {
                "force_noise, band and sensor_faults apply to the truss only"
            }
            Setting::Structure => "damage applies to the truss only (smd takes frequency_scale)",
        }),
        other => error(other.to_string()),
    }
}

/// A fault given as `"u1:10-20:0.5"` (the CLI's `--fault`) or `("u1", 10, 20[, 0.5])`.
fn fault(item: &Bound<'_, PyAny>, inputs: &[String]) -> PyResult<FaultInterval> {
    if let Ok(text) = item.cast::<PyString>() {
        let text: String = text.extract()?;
        return testbeds::faults::parse(&text, inputs).map_err(|e| error(format!("faults: {e}")));
    }
    let Ok(tuple) = item.cast::<PyTuple>() else {
        return Err(error(format!(
            "faults: {item}: expected \"INPUT:START-END[:FRACTION]\" or (INPUT, START, END[, FRACTION])"
        )));
    };
    let name: String = tuple.get_item(0)?.extract()?;
    let Some(actuator) = inputs.iter().position(|n| *n == name) else {
        return Err(error(format!(
            "faults: {name:?} is not an input of this test bed ({})",
            inputs.join(", ")
        )));
    };
    let number = |k: usize| -> PyResult<f64> { tuple.get_item(k)?.extract() };
    let (start, end) = (number(1)?, number(2)?);
    let delivered = if tuple.len() > 3 { number(3)? } else { 0.0 };
    FaultInterval {
        actuator,
        start,
        end,
        delivered,
    }
    .checked()
    .map_err(|why| error(format!("faults: {item}: {why}")))
}

/// Simulates a test bed: the paper's truss or its Section III system.
///
/// Parameters
/// ----------
/// testbed : {"truss", "smd"}
///     "truss": the eight-bay truss, two shakers, four accelerometers, 1 kHz, band-limited
///     white-noise forces. "smd": the Section III three-mass system, `dt = 0.1 s`.
/// seconds : float, default 50.0
///     Record length, s.
/// noise : float, optional
///     Sensor noise as a fraction of each output's RMS. Default 0.01 (truss), 0 (smd).
/// force_noise : float, optional
///     Force-transducer noise, the same way (truss). Default 0.01.
/// band : float, optional
///     The forces' band, Hz (truss). Default 400.
/// faults : list of str or tuples, optional
///     Intervals where an actuator delivers a fraction of its command: `"u2:30-40:0.5"`
///     or `("u2", 30, 40, 0.5)` (fraction 0 or left out: off).
/// faulty : bool, default False
///     The paper's failure profile.
/// seed : int, default 1
///     The random seed.
/// measure : {"displacement", "acceleration"}, default "displacement"
///     What the smd system's sensors measure.
/// sensor_faults : list of str, optional
///     Sensors that fail (truss), the CLI's `--sensor-fault` form: `"a2:5-15:gain=0.3"`,
///     `dead`, `stuck`, `offset=V`, `clip=V`, `dropout` (NaN).
/// frequency_scale : float, optional
///     Every natural frequency times this (truss and smd; every stiffness by its square,
///     damping ratios kept).
/// damage : list of str or tuples, optional
///     Members at a fraction of their stiffness (truss): `"45:0.7"` (member 45 is the root
///     longeron) or `(45, 0.7)`.
///
/// Returns
/// -------
/// dict
///     `t`, `inputs` (N x r, the commanded forces), `outputs` (N x q), `input_names`,
///     `output_names`, `dt`, `model` (the exact model), `faults` (the fault intervals), the
///     truss's `fe_modes` and, for a changed structure, `structure` (`frequency_scale`,
///     `damage`, `bending_modes` as built and as simulated).
#[pyfunction]
#[pyo3(signature = (testbed, *, seconds=50.0, noise=None, force_noise=None, band=None, faults=None, faulty=false, seed=1, measure="displacement", sensor_faults=None, frequency_scale=None, damage=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    testbed: &str,
    seconds: f64,
    noise: Option<f64>,
    force_noise: Option<f64>,
    band: Option<f64>,
    faults: Option<Vec<Bound<'py, PyAny>>>,
    faulty: bool,
    seed: i64,
    measure: &str,
    sensor_faults: Option<Vec<String>>,
    frequency_scale: Option<f64>,
    damage: Option<Vec<Bound<'py, PyAny>>>,
) -> PyResult<Bound<'py, PyDict>> {
    let testbed = match testbed {
        "smd" => Testbed::Smd,
        "truss" => Testbed::Truss,
        other => {
            return Err(error(format!(
                "testbed {other:?}: expected \"truss\" or \"smd\""
            )))
        }
    };
    let acceleration = match measure {
        "displacement" => false,
        "acceleration" => true,
        other => {
            return Err(error(format!(
                "measure {other:?}: expected \"displacement\" or \"acceleration\""
            )))
        }
    };
    let seed = arrays::whole("seed", seed, 0, "the random seed")? as u64;
    let (input_names, output_names) = (testbed.inputs(), testbed.outputs());
    let fault_list = faults
        .iter()
        .flatten()
        .map(|f| fault(f, &input_names))
        .collect::<PyResult<Vec<_>>>()?;
    let sensor_list = sensor_faults
        .iter()
        .flatten()
        .map(|f| {
            testbeds::sensors::parse(f, &output_names)
                .map_err(|e| error(format!("sensor_faults: {e}")))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let damage = damage
        .iter()
        .flatten()
        .map(|d| {
            if let Ok(text) = d.extract::<String>() {
                testbeds::truss::Structure::parse_damage(&text)
                    .map_err(|e| error(format!("damage: {e}")))
            } else {
                d.extract::<(usize, f64)>().map_err(|_| {
                    error(format!(
                        "damage: {d}: expected \"MEMBER:FACTOR\" or (member, factor)"
                    ))
                })
            }
        })
        .collect::<PyResult<Vec<_>>>()?;
    let structure = testbeds::truss::Structure {
        frequency_scale: frequency_scale.unwrap_or(1.0),
        damage,
    };
    let scenario = Scenario {
        testbed,
        seconds,
        noise,
        force_noise,
        band_hz: band,
        paper_faults: faulty,
        faults: fault_list,
        sensor_faults: sensor_list,
        acceleration,
        structure,
        seed,
    };
    let sim = py
        .detach(|| usecases::scenario::simulate(&scenario))
        .map_err(words)?;
    let out = PyDict::new(py);
    out.set_item("t", sim.t.into_pyarray(py))?;
    if testbed == Testbed::Truss {
        out.set_item("fe_modes", arrays::to_python(py, &sim.fe_modes)?)?;
    }
    let (inputs, outputs, model, fault_list) = (
        sim.inputs.clone(),
        sim.outputs.clone(),
        sim.model.clone(),
        sim.faults.clone(),
    );
    let dt = model.dt();
    let truth = PyList::empty(py);
    for f in &fault_list {
        let d = PyDict::new(py);
        d.set_item("actuator", &model.inputs()[f.actuator])?;
        d.set_item("start", f.start)?;
        d.set_item("end", f.end)?;
        d.set_item("delivered", f.delivered)?;
        truth.append(d)?;
    }
    out.set_item("inputs", arrays::columns_to_numpy(py, &inputs))?;
    out.set_item("outputs", arrays::columns_to_numpy(py, &outputs))?;
    out.set_item("input_names", model.inputs().to_vec())?;
    out.set_item("output_names", model.outputs().to_vec())?;
    out.set_item("dt", dt)?;
    out.set_item("faults", truth)?;
    if let Some(structure) = &sim.structure {
        out.set_item("structure", arrays::to_python(py, structure)?)?;
    }
    out.set_item("model", Py::new(py, Model::of(ModelFile::new(model)))?)?;
    Ok(out)
}
