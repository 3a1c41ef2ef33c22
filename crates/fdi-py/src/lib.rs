//! `fdi` for Python: the interaction-matrix actuator-failure detector of Koh et al. (2005)
//! and its OKID/ERA identification, over numpy arrays. Every number comes from the same
//! library crates as the `fdi` command line (`sysid`, `imatrix`, `design`, `testbeds`);
//! this crate only converts arrays, raises errors and releases the GIL while they compute.

mod arrays;
mod design;
mod detector;
mod interrupt;
mod model;
mod simulate;
mod words;

use pyo3::prelude::*;

pyo3::create_exception!(
    fdi,
    FdiError,
    pyo3::exceptions::PyValueError,
    "What fdi refuses: bad arrays, settings out of range, data that cannot give a model or a detector. The message is the command line's."
);

pyo3::create_exception!(
    fdi,
    FdiWarning,
    pyo3::exceptions::PyUserWarning,
    "What the command line prints as `warning:` (an unstable model, a detector check, no delivered-fraction test)."
);

/// Actuator failure detection from input/output records: `identify` a model (OKID + ERA),
/// `synthesize` one detection equation per actuator (the interaction-matrix method) or
/// `design` a calibrated detector from healthy records, then `Detector.monitor` test runs.
#[pymodule]
fn fdi(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // The same models and detectors with any number of threads.
    lti::threads::deterministic();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("FdiError", py.get_type::<FdiError>())?;
    m.add("FdiWarning", py.get_type::<FdiWarning>())?;
    m.add_class::<model::Model>()?;
    m.add_class::<detector::Detector>()?;
    m.add_class::<detector::Monitored>()?;
    m.add_class::<detector::Stream>()?;
    m.add_class::<design::Design>()?;
    m.add_function(wrap_pyfunction!(model::identify, m)?)?;
    m.add_function(wrap_pyfunction!(detector::synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(design::design, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    Ok(())
}
