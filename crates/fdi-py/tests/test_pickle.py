"""Value semantics: Model and Detector pickle through their file formats (so that
multiprocessing, joblib and dask can carry them), compare by content, and come back from JSON."""
import copy
import multiprocessing
import pickle

import numpy as np
import pytest

import fdi


@pytest.fixture(scope="module")
def built():
    h = fdi.simulate("truss", seconds=20, seed=7)
    model = fdi.identify(h["inputs"], h["outputs"][:, [0, 3]], h["dt"], observer_order=40, order=40)
    det = fdi.synthesize(model)
    h2 = fdi.simulate("truss", seconds=20, seed=8)
    det.calibrate(h2["inputs"], h2["outputs"][:, [0, 3]], min_contrast=1.0)
    return model, det


def test_models_and_detectors_pickle_and_compare_by_content(built):
    model, det = built
    for obj, cls in [(model, fdi.Model), (det, fdi.Detector)]:
        back = pickle.loads(pickle.dumps(obj))
        assert isinstance(back, cls)
        assert back == obj and back.to_json() == obj.to_json()
        assert copy.deepcopy(obj) == obj
        assert cls.from_json(obj.to_json()) == obj
    assert np.array_equal(pickle.loads(pickle.dumps(model)).a, model.a)
    other = fdi.synthesize(model)
    assert other != det  # not calibrated
    assert det != model
    with pytest.raises(fdi.FdiError):
        fdi.Detector.from_json('{"dt": 0.001}')


def test_timings_are_a_measurement_not_part_of_the_model(built):
    model, _ = built
    t = model.timings
    assert list(t)[:2] == ["spikes", "offsets"], list(t)
    for stage in ["okid gram", "okid solve", "era factor", "era realize", "fit"]:
        assert stage in t and t[stage] >= 0, t
    back = pickle.loads(pickle.dumps(model))
    assert back.timings is None and back == model
    assert fdi.Model.from_json(model.to_json()).timings is None


def _alarms(args):
    det, seed = args
    rec = fdi.simulate("truss", seconds=12, seed=seed, faults=["u2:6-9:0.5"])
    out = det.monitor(rec["inputs"], rec["outputs"][:, [0, 3]], drift=False)
    return [[a["start"] for a in act["alarms"]] for act in out.alarms["actuators"]]


def test_an_archive_of_records_on_several_processes(built):
    _, det = built
    seeds = [21, 22, 23, 24]
    here = [_alarms((det, s)) for s in seeds]
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        there = pool.map(_alarms, [(det, s) for s in seeds])
    assert there == here
    assert all(len(a[1]) >= 1 for a in here)


def test_results_pickle_and_compare_by_value(built):
    model, det = built
    rec = fdi.simulate("truss", seconds=12, seed=25, faults=["u2:6-9:0.5"], sensor_faults=["a4:3-3.5:dropout"])
    run = det.monitor(rec["inputs"], rec["outputs"][:, [0, 3]])
    back = pickle.loads(pickle.dumps(run))
    assert isinstance(back, fdi.Monitored) and back == run  # NaN residuals of the dropout too
    assert np.isnan(run.residuals).any()
    assert back.alarms == run.alarms and np.array_equal(back.t, run.t)
    other = det.monitor(rec["inputs"], rec["outputs"][:, [0, 3]], drift=False)
    assert other != run
    h = fdi.simulate("truss", seconds=20, seed=26)
    design = fdi.design(h["inputs"], h["outputs"][:, [0, 3]], h["dt"], observer_orders=[40], orders=[20, 40])
    again = pickle.loads(pickle.dumps(design))
    assert again == design and again.detector == design.detector and again.timings == design.timings
    # The same search again: equal, though its timings differ.
    assert fdi.design(h["inputs"], h["outputs"][:, [0, 3]], h["dt"], observer_orders=[40], orders=[20, 40]) == design
    # The file formats as dicts, and back.
    assert fdi.Model.from_dict(model.to_dict()) == model
    assert fdi.Detector.from_dict(det.to_dict()) == det
    with pytest.raises(fdi.FdiError):
        fdi.Model.from_dict({"dt": 0.001})
