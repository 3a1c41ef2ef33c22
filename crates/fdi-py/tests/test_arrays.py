"""Bad arrays raise fdi.FdiError naming the argument, row and column; nothing panics."""

import numpy as np
import pytest

import fdi


@pytest.fixture(scope="module")
def record():
    return fdi.simulate("truss", seconds=5, seed=3)


@pytest.fixture(scope="module")
def detector(record):
    m = fdi.identify(record["inputs"], record["outputs"][:, [0, 3]], record["dt"], observer_order=20, order=20)
    return fdi.synthesize(m)


def raises(match, f, *args, **kwargs):
    with pytest.raises(fdi.FdiError, match=match):
        f(*args, **kwargs)


def test_identify_refuses_bad_arrays(record):
    u, y, dt = record["inputs"], record["outputs"], record["dt"]
    # Whole numbers of any sign are read, and a negative one named (not an OverflowError).
    raises(r"order=-3: the model order \(states\) is a whole number of at least 1", fdi.identify, u, y, dt, order=-3)
    raises(r"observer_order=0: the observer order", fdi.identify, u, y, dt, observer_order=0)
    raises(r"orders\[1\]=-1: a model order", fdi.design, u, y, dt, orders=[4, -1])
    raises(r"seed=-1: the random seed is a whole number of at least 0", fdi.simulate, "smd", seed=-1)
    raises(r"inputs has 100 rows and outputs has 5001", fdi.identify, u[:100], y, dt)
    bad = y.copy()
    bad[7, 2] = np.nan
    raises(r"outputs: row 7, column 2 \(\"y3\"\): the value is NaN", fdi.identify, u, bad, dt)
    bad = u.copy()
    bad[9, 1] = np.inf
    raises(r"inputs: row 9, column 1 \(\"u2\"\): the value is inf", fdi.identify, bad, y, dt, input_names=["f1", "u2"])
    raises(r"3-dimensional", fdi.identify, u[None], y, dt)
    raises(r"not an array of numbers", fdi.identify, [["a", "b"]], y, dt)
    raises(r"the sample time must be", fdi.identify, u, y, -1.0)
    raises(r"the sample time must be", fdi.identify, u, y, float("nan"))
    raises(r"input_names: 1 names for 2 columns", fdi.identify, u, y, dt, input_names=["u1"])
    raises(r"one is a list of records", fdi.identify, [u], y, dt)
    raises(r"2 input records and 1 output records", fdi.identify, [u, u], [y], dt)
    raises(r'solver: "qr" is not one of "auto", "cholesky", "spectral", "orthogonal"', fdi.identify, u, y, dt, solver="qr")
    raises(r"record 1: 1 inputs and 4 outputs, record 0 has 2 and 4", fdi.identify, [u, u[:, :1]], [y, y], dt)
    raises(r"no channels", fdi.identify, np.zeros((100, 0)), y[:100], dt)
    # A dead input is named.
    dead = u.copy()
    dead[:, 1] = 0.0
    raises(r'input channel "u2" is all zero', fdi.identify, dead, y, dt)
    # And a sensor that never moves.
    stuck = y.copy()
    stuck[:, 0] = 0.25
    raises(r'output channel "y1" is .* in every record', fdi.identify, u, stuck, dt)


def test_detector_refuses_bad_arrays(record, detector):
    u, y = record["inputs"], record["outputs"][:, [0, 3]]
    raises(r"outputs: 4 columns, expected 2", detector.residuals, u, record["outputs"])
    raises(r"inputs: 1 columns, expected 2", detector.monitor, u[:, :1], y)
    raises(r"inputs has 10 rows and outputs has 5001", detector.residuals, u[:10], y)
    bad = y.copy()
    bad[100, 0] = np.nan
    # A NaN output is a sensor dropout where monitoring goes sample by sample (monitor, the
    # stream); the whole-record residuals need every value.
    raises(r"outputs: row 100, column 0 \(\"y1\"\)", detector.residuals, u, bad)
    raises(r"needs at least", detector.residuals, u[:5], y[:5])
    raises(r"no alarm thresholds|calibrat", detector.calibrate, u[:50], y[:50])
    s = detector.stream()
    raises(r"outputs: 3 channels given, the detector has 2", s.push, u[0], record["outputs"][0, :3])
    raises(r"not a finite number", s.push, [np.nan, 0.0], y[0])
    assert s.samples == 0  # a refused sample changes nothing
    # A NaN output is a dropout of that sensor, not an error.
    s.push(u[0], [np.nan, 0.0])
    assert s.samples == 1
    raises(r"variant", fdi.synthesize, fdi.Model.from_matrices(np.eye(1) * 0.5, [[1.0]], [[1.0]], None, 0.1), variant="velocity")


def test_int_and_fortran_arrays_are_read_as_numbers(record, detector):
    u, y = record["inputs"], record["outputs"][:, [0, 3]]
    e = detector.residuals(u, y)
    assert np.array_equal(detector.residuals(np.asfortranarray(u), np.asfortranarray(y)), e)
    assert np.array_equal(detector.residuals(u.tolist(), y.tolist()), e)
    assert detector.residuals(np.round(u * 1000).astype(np.int64), y).shape == e.shape


def test_simulate_refuses_what_the_cli_refuses():
    raises(r"testbed \"bridge\"", fdi.simulate, "bridge")
    raises(r"seconds", fdi.simulate, "smd", seconds=-3)
    raises(r"seconds", fdi.simulate, "smd", seconds=1e15)
    raises(r"noise 1e300 must be a fraction", fdi.simulate, "truss", noise=1e300)
    raises(r"band 900 Hz must be between 0 and the Nyquist frequency", fdi.simulate, "truss", band=900.0)
    raises(r"not an input of this test bed", fdi.simulate, "truss", faults=["u3:1-2"])
    raises(r"START < END", fdi.simulate, "truss", faults=[("u1", 3.0, 2.0)])
    raises(r"force_noise, band and sensor_faults apply to the truss only", fdi.simulate, "smd", band=10.0)
    raises(r"damage applies to the truss only \(smd takes frequency_scale\)", fdi.simulate, "smd", damage=["45:0.5"])
    raises(r"not an output of this test bed", fdi.simulate, "truss", sensor_faults=["a5:1-2:dead"])
