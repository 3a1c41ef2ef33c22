"""Sensor banks from Python: a failed accelerometer named, no shaker blamed for it."""

import numpy as np
import pytest

import fdi


def test_a_failed_sensor_is_named_and_a_failed_shaker_still_is():
    h1 = fdi.simulate("truss", seed=31)
    h2 = fdi.simulate("truss", seed=41)
    f = fdi.simulate("truss", seed=51, faults=["u1:38-44"],
                     sensor_faults=["a2:5-15:gain=0.3", "a3:28-32:stuck"])
    model = fdi.identify(h1["inputs"], h1["outputs"], h1["dt"], output_names=h1["output_names"], input_names=h1["input_names"])
    det = fdi.synthesize(model)
    assert len(det.to_dict()["sensor_banks"]) == 4
    det.calibrate(h2["inputs"], h2["outputs"])
    run = det.monitor(f["inputs"], f["outputs"])
    shakers = {a["name"]: a["alarms"] for a in run.alarms["actuators"]}
    sensors = {s["name"]: s["alarms"] for s in run.alarms["sensors"]}
    assert len(shakers["u1"]) == 1 and 38.0 <= shakers["u1"][0]["start"] < 38.1
    assert shakers["u2"] == []
    assert [(round(a["start"]), a["kind"]) for a in sensors["a2"]] == [(5, "gain")]
    assert abs(sensors["a2"][0]["gain"] - 0.3) < 0.05
    assert [(round(a["start"]), a["kind"]) for a in sensors["a3"]] == [(28, "stuck")]
    assert sensors["a1"] == [] and sensors["a4"] == []
    # Sample by sample: the same decisions.
    stream = det.stream()
    ons = []
    for k in range(len(f["t"])):
        step = stream.push(f["inputs"][k], f["outputs"][k])
        if step:
            ons += [c["sensor"] for c in step["sensor_changes"] if c["alarm"] == "on"]
    assert ons == ["a2", "a3"]
    assert stream.alarms == run.alarms
    # Without banks the sensor at 30% gain cannot be named: it lights both shakers' residuals
    # with nothing their signatures explain, which is what a local change of the structure
    # looks like, so it is a structure alarm of kind change over its interval (no shaker is
    # blamed; with the drift off, the shakers would be). The stuck one is still named, from
    # its reading alone, and shaker 1's failure is still found.
    plain = fdi.synthesize(model, sensor_banks=False)
    plain.calibrate(h2["inputs"], h2["outputs"])
    unbanked = plain.monitor(f["inputs"], f["outputs"])
    blamed = unbanked.alarms
    named = {s["name"]: [a["kind"] for a in s["alarms"]] for s in blamed["sensors"]}
    assert named == {"a1": [], "a2": [], "a3": ["stuck"], "a4": []}
    found = {x["name"]: [a["start"] for a in x["alarms"]] for x in blamed["actuators"]}
    assert found["u2"] == [] and len(found["u1"]) == 1 and 38.0 <= found["u1"][0] < 38.1
    change = [a for a in unbanked.structure["alarms"] if a["kind"] == "change"]
    assert len(change) == 1 and 5.0 <= change[0]["start"] < 5.5 and 15.0 <= change[0]["end"] < 16.0, change
    off = plain.monitor(f["inputs"], f["outputs"], drift=False).alarms
    starts = [a["start"] for x in off["actuators"] for a in x["alarms"]]
    assert any(5.0 <= t < 15.0 for t in starts)
    assert not any(28.0 <= t < 32.5 for t in starts)


def test_a_nan_output_is_a_dropout_in_monitor_as_in_the_stream():
    h1 = fdi.simulate("truss", seconds=20, seed=7)
    h2 = fdi.simulate("truss", seconds=20, seed=8)
    sel = [0, 3]
    model = fdi.identify(h1["inputs"], h1["outputs"][:, sel], h1["dt"], observer_order=40, order=40,
                         output_names=["a1", "a4"])
    det = fdi.synthesize(model)
    det.calibrate(h2["inputs"], h2["outputs"][:, sel], min_contrast=1.0)
    # What simulate's dropout gives (NaN over 2-3 s), which monitor took as an error before.
    f = fdi.simulate("truss", seconds=8, seed=9, sensor_faults=["a4:2-3:dropout"], faults=["u1:5-7"])
    u, y = f["inputs"], f["outputs"][:, sel]
    assert np.isnan(y[2500, 1])
    run = det.monitor(u, y, drift=False)
    sensors = {s["name"]: s["alarms"] for s in run.alarms["sensors"]}
    assert [(a["start"], a["kind"]) for a in sensors["a4"]] == [(2.0, "dropout")]
    assert sensors["a1"] == []
    # The detectors that use a4 paused (no residual), then went on and found the shaker.
    paused = np.isnan(run.residuals[:, 0])
    assert paused.sum() >= 1000 and not paused[-1]
    shakers = {a["name"]: a["alarms"] for a in run.alarms["actuators"]}
    assert [round(a["start"]) for a in shakers["u1"]] == [5] and shakers["u2"] == []
    # Sample by sample: the same residuals and decisions.
    stream = det.stream(drift=False)
    rows = [r["residuals"] for k in range(len(u)) if (r := stream.push(u[k], y[k])) is not None]
    assert np.array_equal(np.array(rows), run.residuals, equal_nan=True)
    assert stream.alarms == run.alarms
    # A NaN input is still refused, naming it.
    bad = u.copy()
    bad[10, 1] = np.nan
    with pytest.raises(fdi.FdiError, match=r"inputs: row 10, column 1"):
        det.monitor(bad, y)
