//! numpy arrays in and out: records read as channels (each array copied once, checked
//! before any work), matrices, and results handed back as arrays.

use crate::FdiError;
use faer::Mat;
use numpy::ndarray::{Array2, Axis};
use numpy::{IntoPyArray, PyArray2, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

/// The channels of one record: one vector per column.
pub type Columns = Vec<Vec<f64>>;

/// An [`FdiError`] with `message`.
pub fn error(message: impl Into<String>) -> PyErr {
    FdiError::new_err(message.into())
}

/// The message of a library error with its causes, as the CLI prints it (`error: ...`).
pub fn report(e: &(dyn std::error::Error + 'static)) -> String {
    usecases::report::report(e)
}

/// [`report`] as an [`FdiError`].
pub fn fail(e: impl std::error::Error + 'static) -> PyErr {
    error(report(&e))
}

/// `obj` as a float64 numpy array (no copy when it is one already).
fn float_array<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let arr = py
        .import("numpy")?
        .call_method("asarray", (obj,), Some(&kwargs))
        .map_err(|e| error(format!("{what}: not an array of numbers ({e})")))?;
    arr.cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| error(format!("{what}: not an array of numbers")))
}

/// Reads a 1-D array (one channel) or an `N x channels` array as channels.
pub fn columns(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Columns> {
    let arr = float_array(py, obj, what)?;
    let ro = arr.readonly();
    let v = ro.as_array();
    match v.ndim() {
        1 => Ok(vec![v.iter().copied().collect()]),
        2 => Ok((0..v.shape()[1])
            .map(|j| v.index_axis(Axis(1), j).iter().copied().collect())
            .collect()),
        d => Err(error(format!(
            "{what}: a {d}-dimensional array of shape {:?}; give one row per sample and one column per channel (N x channels), or a 1-D array for one channel",
            v.shape()
        ))),
    }
}

/// Reads time stamps: seconds (numbers), or a pandas `DatetimeIndex` / numpy `datetime64`
/// array (seconds from its first stamp) or timedeltas (seconds).
pub fn times(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let np = py.import("numpy")?;
    let arr = np.call_method1("asarray", (obj,))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    // Nanoseconds as integers, from `origin` (the first stamp for dates: seconds since 1970
    // in nanoseconds are beyond a float's exact integers).
    let as_ns = |unit: &str, from_first: bool| -> PyResult<Vec<f64>> {
        let ns = arr
            .call_method1("astype", (unit,))?
            .call_method1("astype", ("int64",))?;
        let ns: Vec<i64> = ns.call_method0("tolist")?.extract()?;
        let origin = if from_first {
            ns.first().copied().unwrap_or(0)
        } else {
            0
        };
        Ok(ns.iter().map(|&v| (v - origin) as f64 * 1e-9).collect())
    };
    let t = match kind.as_str() {
        "M" => as_ns("datetime64[ns]", true)?,
        "m" => as_ns("timedelta64[ns]", false)?,
        _ => {
            let mut cols = columns(py, obj, "t")?;
            if cols.len() != 1 {
                return Err(error("t: one time stamp per row (a 1-D array)"));
            }
            cols.remove(0)
        }
    };
    Ok(t)
}

/// Reads a 2-D array as a matrix.
pub fn matrix(py: Python<'_>, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Mat<f64>> {
    let arr = float_array(py, obj, what)?;
    let ro = arr.readonly();
    let v = ro.as_array();
    if v.ndim() != 2 {
        return Err(error(format!(
            "{what}: a {}-dimensional array of shape {:?}; a matrix is 2-D",
            v.ndim(),
            v.shape()
        )));
    }
    let (rows, cols) = (v.shape()[0], v.shape()[1]);
    Ok(Mat::from_fn(rows, cols, |i, j| v[[i, j]]))
}

/// A matrix as a numpy array.
pub fn to_numpy<'py>(py: Python<'py>, m: &Mat<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// Channels (`columns[c][k]`) as an `N x channels` numpy array.
pub fn columns_to_numpy<'py>(py: Python<'py>, cols: &[Vec<f64>]) -> Bound<'py, PyArray2<f64>> {
    let n = cols.first().map_or(0, Vec::len);
    Array2::from_shape_fn((n, cols.len()), |(k, c)| cols[c][k]).into_pyarray(py)
}

/// Per record, its channels as slices.
pub type Slices<'a> = Vec<Vec<&'a [f64]>>;

/// The records of `inputs` and `outputs`: one array each, or lists (tuples) of arrays with
/// one array per record.
pub struct Records {
    /// Per record, the input channels.
    pub inputs: Vec<Columns>,
    /// Per record, the output channels.
    pub outputs: Vec<Columns>,
    /// The inputs' column labels, when given as pandas objects (the same for every record).
    pub input_labels: Option<Vec<String>>,
    /// The outputs' column labels, likewise.
    pub output_labels: Option<Vec<String>>,
}

impl Records {
    /// Inputs.
    pub fn r(&self) -> usize {
        self.inputs[0].len()
    }

    /// Outputs.
    pub fn q(&self) -> usize {
        self.outputs[0].len()
    }

    /// The records as the library takes them.
    pub fn io(&self) -> (Slices<'_>, Slices<'_>) {
        fn slices(recs: &[Columns]) -> Slices<'_> {
            recs.iter()
                .map(|rec| rec.iter().map(Vec::as_slice).collect())
                .collect()
        }
        (slices(&self.inputs), slices(&self.outputs))
    }

    /// The channels' names for identification: the keywords `input_names` and
    /// `output_names`, else the columns' labels, else `u1 ..` and `y1 ..` ([`names_for`]).
    pub fn names(
        &self,
        input_names: Option<Vec<String>>,
        output_names: Option<Vec<String>>,
    ) -> PyResult<(Vec<String>, Vec<String>)> {
        Ok((
            names_for(
                input_names,
                self.input_labels.as_ref(),
                self.r(),
                "u",
                "input_names",
            )?,
            names_for(
                output_names,
                self.output_labels.as_ref(),
                self.q(),
                "y",
                "output_names",
            )?,
        ))
    }

    /// Checks that every value is finite, naming the record, row and channel of the first
    /// that is not.
    pub fn check_finite(&self, input_names: &[String], output_names: &[String]) -> PyResult<()> {
        self.check_finite_of(input_names, output_names, true)
    }

    /// [`Records::check_finite`] of the inputs, and of the outputs with `outputs` (false
    /// where a non-finite output is a sensor dropout: `Detector.monitor`).
    pub fn check_finite_of(
        &self,
        input_names: &[String],
        output_names: &[String],
        outputs: bool,
    ) -> PyResult<()> {
        let several = self.inputs.len() > 1;
        for (k, (u, y)) in self.inputs.iter().zip(&self.outputs).enumerate() {
            let checked = [("inputs", u, input_names), ("outputs", y, output_names)];
            for (what, cols, names) in checked.into_iter().take(1 + usize::from(outputs)) {
                let first = cols
                    .iter()
                    .enumerate()
                    .filter_map(|(c, col)| col.iter().position(|v| !v.is_finite()).map(|i| (i, c)))
                    .min();
                if let Some((row, c)) = first {
                    let at = if several {
                        format!("{what}[{k}]")
                    } else {
                        what.to_string()
                    };
                    return Err(error(format!(
                        "{at}: row {row}, column {c} ({:?}): the value is {}, not a finite number; fill or cut out the gap (a record must be uniformly sampled and complete)",
                        names.get(c).map_or("?", String::as_str),
                        cols[c][row]
                    )));
                }
            }
        }
        Ok(())
    }
}

/// Names as Python writes a list of them: `['a1', 'a4']`.
fn py_list(names: &[String]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("'{n}'")).collect();
    format!("[{}]", quoted.join(", "))
}

/// Whether `obj` is a pandas DataFrame or Series (anything with `to_numpy` and an `index`).
fn is_frame(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    Ok(obj.hasattr("to_numpy")? && obj.hasattr("index")?)
}

/// The column labels of a pandas DataFrame (`.columns`) or a named Series (`.name`); `None`
/// for anything else (a numpy array: channels by position).
fn labels(obj: &Bound<'_, PyAny>) -> PyResult<Option<Vec<String>>> {
    if !is_frame(obj)? {
        return Ok(None);
    }
    if obj.hasattr("columns")? {
        let mut names = Vec::new();
        for c in obj.getattr("columns")?.try_iter()? {
            names.push(c?.str()?.to_string());
        }
        return Ok(Some(names));
    }
    let name = obj.getattr("name")?;
    if name.is_none() {
        return Ok(None);
    }
    Ok(Some(vec![name.str()?.to_string()]))
}

/// `cols` (labelled `have`) in the order of `want`: the columns of those names (others are
/// left out, as `fdi monitor` picks its columns from a CSV); an error naming what is missing.
fn pick(cols: Columns, have: &[String], want: &[String], what: &str) -> PyResult<Columns> {
    if have == want {
        return Ok(cols);
    }
    let missing: Vec<&String> = want.iter().filter(|w| !have.contains(w)).collect();
    if !missing.is_empty() {
        return Err(error(format!(
            "{what}: no column named {}; the columns are {} and the detector's {what} are {} (name the columns so, or pass a numpy array with them in the detector's order)",
            missing
                .iter()
                .map(|m| format!("'{m}'"))
                .collect::<Vec<_>>()
                .join(", "),
            py_list(have),
            py_list(want)
        )));
    }
    let mut cols: Vec<Option<Vec<f64>>> = cols.into_iter().map(Some).collect();
    Ok(want
        .iter()
        .map(|w| {
            let at = have.iter().position(|h| h == w).unwrap_or(0);
            cols[at].take().unwrap_or_default()
        })
        .collect())
}

/// Channel names for identification: `given` (keyword), else the columns' labels, else
/// `prefix1 .. prefixN`; given names and labels must agree.
fn names_for(
    given: Option<Vec<String>>,
    labels: Option<&Vec<String>>,
    count: usize,
    prefix: &str,
    what: &str,
) -> PyResult<Vec<String>> {
    match (given, labels) {
        (Some(g), Some(l)) if &g != l => Err(error(format!(
            "{what}={}, but the columns are named {}; give one or the other (or the same names in the same order)",
            py_list(&g),
            py_list(l)
        ))),
        (None, Some(l)) => Ok(l.clone()),
        (given, _) => names(given, count, prefix, what),
    }
}

/// The arrays of one argument: several records when it is a list or tuple of numpy arrays
/// or pandas objects.
fn record_list<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
) -> PyResult<Option<Vec<Bound<'py, PyAny>>>> {
    let ndarray = py.import("numpy")?.getattr("ndarray")?;
    let items: Vec<Bound<'py, PyAny>> = if let Ok(list) = obj.cast::<PyList>() {
        list.iter().collect()
    } else if let Ok(tuple) = obj.cast::<PyTuple>() {
        tuple.iter().collect()
    } else {
        return Ok(None);
    };
    if items.is_empty() {
        return Ok(Some(items));
    }
    for item in &items {
        if !item.is_instance(&ndarray)? && !is_frame(item)? {
            return Ok(None);
        }
    }
    Ok(Some(items))
}

/// Reads `inputs` and `outputs` (one record, or lists of records: numpy arrays, or pandas
/// DataFrames and Series whose column labels are kept), checks their shapes against each
/// other and, when given the channels of a detector, takes labelled columns by name (in the
/// detector's order) and unlabelled ones by position (as many as it has).
pub fn records(
    py: Python<'_>,
    inputs: &Bound<'_, PyAny>,
    outputs: &Bound<'_, PyAny>,
    expected: Option<(&[String], &[String])>,
) -> PyResult<Records> {
    let (u_list, y_list) = (record_list(py, inputs)?, record_list(py, outputs)?);
    let (u_items, y_items, several) = match (u_list, y_list) {
        (Some(u), Some(y)) => {
            if u.len() != y.len() {
                return Err(error(format!(
                    "{} input records and {} output records; give one outputs array per inputs array",
                    u.len(),
                    y.len()
                )));
            }
            if u.is_empty() {
                return Err(error("no records given"));
            }
            (u, y, true)
        }
        (None, None) => (vec![inputs.clone()], vec![outputs.clone()], false),
        _ => {
            return Err(error(
                "inputs and outputs: one is a list of records and the other is not; give both as arrays (one record) or both as lists of arrays (several)",
            ))
        }
    };
    let mut recs = Records {
        inputs: Vec::with_capacity(u_items.len()),
        outputs: Vec::with_capacity(u_items.len()),
        input_labels: None,
        output_labels: None,
    };
    for (k, (u, y)) in u_items.iter().zip(&y_items).enumerate() {
        let name = |what: &str| {
            if several {
                format!("{what}[{k}]")
            } else {
                what.to_string()
            }
        };
        let (u_labels, y_labels) = (labels(u)?, labels(y)?);
        let mut u = columns(py, u, &name("inputs"))?;
        let mut y = columns(py, y, &name("outputs"))?;
        if k == 0 {
            recs.input_labels = u_labels.clone();
            recs.output_labels = y_labels.clone();
        } else {
            for (what, found, first) in [
                ("inputs", &u_labels, &recs.input_labels),
                ("outputs", &y_labels, &recs.output_labels),
            ] {
                if found != first {
                    return Err(error(format!(
                        "{}: columns {}, but {what}[0] has {}; every record needs the same channels",
                        name(what),
                        py_list(found.as_deref().unwrap_or_default()),
                        py_list(first.as_deref().unwrap_or_default())
                    )));
                }
            }
        }
        if let Some((want_u, want_y)) = expected {
            if let Some(have) = &u_labels {
                u = pick(u, have, want_u, "inputs")?;
            }
            if let Some(have) = &y_labels {
                y = pick(y, have, want_y, "outputs")?;
            }
        }
        let (nu, ny) = (u.first().map_or(0, Vec::len), y.first().map_or(0, Vec::len));
        if u.is_empty() || y.is_empty() {
            return Err(error(format!(
                "{}: no channels; give at least one input and one output column",
                if u.is_empty() {
                    name("inputs")
                } else {
                    name("outputs")
                }
            )));
        }
        if nu != ny {
            return Err(error(format!(
                "{} has {nu} rows and {} has {ny}; each row is one sample of every channel, so both need the same number of rows",
                name("inputs"),
                name("outputs")
            )));
        }
        if nu == 0 {
            return Err(error(format!("{}: no samples", name("inputs"))));
        }
        if let Some((want_u, want_y)) = expected {
            let (r, q) = (want_u.len(), want_y.len());
            for (what, found, want) in [("inputs", u.len(), r), ("outputs", y.len(), q)] {
                if found != want {
                    return Err(error(format!(
                        "{}: {found} columns, expected {want} (one per {})",
                        name(what),
                        if what == "inputs" {
                            "input of the detector, in its order"
                        } else {
                            "output of the detector, in its order"
                        }
                    )));
                }
            }
        } else if let (Some(first_u), Some(first_y)) = (recs.inputs.first(), recs.outputs.first()) {
            let (r, q): (usize, usize) = (first_u.len(), first_y.len());
            if u.len() != r || y.len() != q {
                return Err(error(format!(
                    "record {k}: {} inputs and {} outputs, record 0 has {r} and {q}; every record needs the same channels",
                    u.len(),
                    y.len()
                )));
            }
        }
        recs.inputs.push(u);
        recs.outputs.push(y);
    }
    Ok(recs)
}

/// Channel names: the given ones (checked against the count) or `prefix1 .. prefixN`.
pub fn names(
    given: Option<Vec<String>>,
    count: usize,
    prefix: &str,
    what: &str,
) -> PyResult<Vec<String>> {
    match given {
        Some(names) if names.len() != count => Err(error(format!(
            "{what}: {} names for {count} columns",
            names.len()
        ))),
        Some(names) => Ok(names),
        None => Ok((1..=count).map(|i| format!("{prefix}{i}")).collect()),
    }
}

/// Checks a sample time.
pub fn check_dt(dt: f64) -> PyResult<f64> {
    if !(dt.is_finite() && (imatrix::MIN_DT..=imatrix::MAX_DT).contains(&dt)) {
        return Err(error(format!(
            "dt = {dt} s: the sample time must be a finite number of seconds from {} to {}",
            imatrix::MIN_DT,
            imatrix::MAX_DT
        )));
    }
    Ok(dt)
}

/// A JSON text as Python objects (dicts, lists, floats).
pub fn from_json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A serializable value as Python objects.
pub fn to_python<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| error(e.to_string()))?;
    from_json(py, &text)
}

/// Issues a Python warning of category `fdi.FdiWarning`.
pub fn warn(py: Python<'_>, message: &str) -> PyResult<()> {
    let category = py.get_type::<crate::FdiWarning>();
    py.import("warnings")?
        .call_method1("warn", (message, category, 1))?;
    Ok(())
}

/// Stage timings ([`lti::timing`]) as a dict from stage to wall-clock seconds, in order.
pub fn timings<'py>(py: Python<'py>, t: &lti::timing::Timings) -> PyResult<Bound<'py, PyAny>> {
    let d = pyo3::types::PyDict::new(py);
    for s in &t.stages {
        d.set_item(&s.name, s.seconds)?;
    }
    Ok(d.into_any())
}

/// A keyword's whole number, taken as a Python `int` of any sign so that a negative one is
/// refused here, naming the keyword (`name=-3: ...`), rather than as an `OverflowError`;
/// `what` says what it counts, `min` is the least accepted.
pub fn whole(name: &str, v: i64, min: usize, what: &str) -> PyResult<usize> {
    match usize::try_from(v) {
        Ok(n) if n >= min => Ok(n),
        _ => Err(error(format!(
            "{name}={v}: {what} is a whole number of at least {min}"
        ))),
    }
}

/// [`whole`] of an optional keyword.
pub fn whole_opt(name: &str, v: Option<i64>, min: usize, what: &str) -> PyResult<Option<usize>> {
    v.map(|v| whole(name, v, min, what)).transpose()
}

/// [`whole`] of each entry of an optional list keyword (`name[k]=-3: ...`).
pub fn wholes(
    name: &str,
    v: Option<Vec<i64>>,
    min: usize,
    what: &str,
) -> PyResult<Option<Vec<usize>>> {
    v.map(|list| {
        list.iter()
            .enumerate()
            .map(|(k, &x)| whole(&format!("{name}[{k}]"), x, min, what))
            .collect()
    })
    .transpose()
}

/// Value equality of result fields: arrays equal element by element with NaN equal to NaN,
/// dicts and lists compared entry by entry (a float NaN equal to NaN too, so that a result
/// equals itself after a pickle round trip), entries keyed by one of `ignore` (measurements
/// such as a candidate's `seconds`) left out; anything else by `==`.
pub fn values_equal(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>, ignore: &[&str]) -> PyResult<bool> {
    let py = a.py();
    if let (Ok(x), Ok(y)) = (a.cast::<PyDict>(), b.cast::<PyDict>()) {
        let keys = |d: &Bound<'_, PyDict>| -> PyResult<Vec<String>> {
            let mut k: Vec<String> = d
                .keys()
                .iter()
                .map(|k| k.str().map(|s| s.to_string()))
                .collect::<PyResult<_>>()?;
            k.retain(|k| !ignore.contains(&k.as_str()));
            k.sort();
            Ok(k)
        };
        if keys(x)? != keys(y)? {
            return Ok(false);
        }
        for (k, v) in x.iter() {
            if ignore.contains(&k.str()?.to_string().as_str()) {
                continue;
            }
            match y.get_item(&k)? {
                Some(w) if values_equal(&v, &w, ignore)? => {}
                _ => return Ok(false),
            }
        }
        return Ok(true);
    }
    if let (Ok(x), Ok(y)) = (a.cast::<PyList>(), b.cast::<PyList>()) {
        if x.len() != y.len() {
            return Ok(false);
        }
        for (v, w) in x.iter().zip(y.iter()) {
            if !values_equal(&v, &w, ignore)? {
                return Ok(false);
            }
        }
        return Ok(true);
    }
    if let (Ok(x), Ok(y)) = (a.extract::<f64>(), b.extract::<f64>()) {
        if a.is_instance_of::<pyo3::types::PyFloat>() || b.is_instance_of::<pyo3::types::PyFloat>()
        {
            return Ok(x == y || (x.is_nan() && y.is_nan()));
        }
    }
    let np = py.import("numpy")?;
    let ndarray = np.getattr("ndarray")?;
    if a.is_instance(&ndarray)? && b.is_instance(&ndarray)? {
        let equal_nan = a.getattr("dtype")?.getattr("kind")?.extract::<String>()? != "O";
        let kwargs = PyDict::new(py);
        kwargs.set_item("equal_nan", equal_nan)?;
        return np
            .getattr("array_equal")?
            .call((a, b), Some(&kwargs))?
            .extract();
    }
    a.eq(b)
}

/// The named attributes of `obj` as a dict: the state a result pickles by.
pub fn state_of<'py>(obj: &Bound<'py, PyAny>, fields: &[&str]) -> PyResult<Bound<'py, PyDict>> {
    let state = PyDict::new(obj.py());
    for f in fields {
        state.set_item(f, obj.getattr(f)?)?;
    }
    Ok(state)
}

/// Field `name` of a pickled state.
pub fn field<'py>(state: &Bound<'py, PyDict>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    state
        .get_item(name)?
        .ok_or_else(|| error(format!("a pickled result without its {name:?}")))
}

/// A dict's JSON text (Python's `json.dumps`), for the file formats' readers.
pub fn json_text(d: &Bound<'_, PyAny>) -> PyResult<String> {
    d.py()
        .import("json")?
        .call_method1("dumps", (d,))
        .map_err(|e| error(format!("not a file's content as dicts and lists: {e}")))?
        .extract()
}
