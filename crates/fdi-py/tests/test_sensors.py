"""Sensor banks from Python: a failed accelerometer named, no shaker blamed for it."""

import numpy as np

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
    # Without banks: the full detectors blame the shakers for the sensor at 30% gain; the
    # stuck one is still named, from its reading alone (no shaker alarm for it).
    plain = fdi.synthesize(model, sensor_banks=False)
    plain.calibrate(h2["inputs"], h2["outputs"])
    blamed = plain.monitor(f["inputs"], f["outputs"]).alarms
    named = {s["name"]: [a["kind"] for a in s["alarms"]] for s in blamed["sensors"]}
    assert named == {"a1": [], "a2": [], "a3": ["stuck"], "a4": []}
    starts = [a["start"] for x in blamed["actuators"] for a in x["alarms"]]
    assert any(5.0 <= t < 15.0 for t in starts)
    assert not any(28.0 <= t < 32.5 for t in starts)
