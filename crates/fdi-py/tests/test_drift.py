"""The structure changes (method.md section 9) from Python: the drifted test bed, the scale
tracked by Detector.monitor and Stream (the same numbers), a structure alarm, drift=False."""
import numpy as np
import pytest

import fdi

SENSORS = [0, 3]  # a1, a4


@pytest.fixture(scope="module")
def detector():
    h = fdi.simulate("truss", seconds=30, seed=7)
    det = fdi.synthesize(fdi.identify(h["inputs"], h["outputs"][:, SENSORS], h["dt"], observer_order=60, order=80))
    h2 = fdi.simulate("truss", seconds=30, seed=8)
    det.calibrate(h2["inputs"], h2["outputs"][:, SENSORS], min_contrast=1.0)
    return det


def test_the_scale_is_tracked_and_a_drift_is_a_structure_alarm(detector):
    rec = fdi.simulate("truss", seconds=20, seed=9, frequency_scale=0.99, faults=["u2:12-16:0.5"])
    assert rec["structure"]["frequency_scale"] == 0.99
    assert all(m["change"] == pytest.approx(-0.01, abs=1e-9) for m in rec["structure"]["bending_modes"])
    u, y = rec["inputs"], rec["outputs"][:, SENSORS]
    out = detector.monitor(u, y)
    s = out.structure
    assert s is not None
    assert abs(s["frequency_scale"] - 0.99) < 2e-3, s["frequency_scale"]
    assert np.all(s["ci_low"] <= s["scale"]) and np.all(s["scale"] <= s["ci_high"])
    assert [a["kind"] for a in s["alarms"]] == ["drift"]
    assert out.alarms["structure"]["alarms"] == s["alarms"]
    # The first search ends at the first scale update (its rows decided then).
    assert out.alarms["structure"]["decided_from"] == s["t"][0]
    found = {a["name"]: [(x["start"], x["end"]) for x in a["alarms"]] for a in out.alarms["actuators"]}
    assert found["u1"] == []
    assert len(found["u2"]) == 1 and abs(found["u2"][0][0] - 12.0) < 0.5
    # Without tracking: the detectors as identified, no structure, and false alarms of a
    # structure 1% softer than the one identified.
    off = detector.monitor(u, y, drift=False)
    assert off.structure is None and "structure" not in off.alarms
    assert sum(len(a["alarms"]) for a in off.alarms["actuators"]) > 1
    # The stream gives the batch's numbers and says when the structure alarm came on.
    stream = detector.stream()
    rows, scales, ons = [], [], []
    for k in range(len(u)):
        step = stream.push(u[k], y[k])
        if step is not None:
            rows.append(step["residuals"])
            scales.append(step["frequency_scale"])
            if step["structure_change"] == "on":
                ons.append(step["t"])
    assert np.array_equal(np.array(rows), out.residuals)
    assert stream.alarms == out.alarms
    assert len(ons) == 1 and ons[0] == s["alarms"][0]["start"]
    assert stream.structure["frequency_scale"] == s["frequency_scale"]


def test_a_detector_keeps_its_syntheses_and_each_record_its_numbers(detector):
    """A Detector keeps the drift tracking's syntheses across the records it monitors (an
    archive pays those of the scales its records share once); each record's numbers are
    still those of monitoring it alone, with a detector fresh from the same file, in
    either order."""
    recs = [
        fdi.simulate("truss", seconds=12, seed=seed, frequency_scale=f, faults=["u1:6-9:0.5"])
        for seed, f in [(31, 0.99), (32, 0.9901)]
    ]
    io = [(r["inputs"], r["outputs"][:, SENSORS]) for r in recs]
    text = detector.to_json()
    alone = [fdi.Detector.from_json(text).monitor(u, y) for u, y in io]
    for order in ([0, 1], [1, 0]):
        shared = fdi.Detector.from_json(text)
        for k in order:
            out = shared.monitor(*io[k])
            assert np.array_equal(out.residuals, alone[k].residuals), (order, k)
            assert out.alarms == alone[k].alarms, (order, k)
            assert out.structure["frequency_scale"] == alone[k].structure["frequency_scale"]
    # The stream shares them too, with the batch's numbers.
    stream = shared.stream()
    u, y = io[0]
    rows = [step["residuals"] for k in range(len(u)) if (step := stream.push(u[k], y[k])) is not None]
    assert np.array_equal(np.array(rows), alone[0].residuals)


def test_one_detector_monitors_records_from_several_threads(detector):
    """Threads monitoring with one Detector (a dask worker's) share its syntheses; each
    record's numbers are still its own."""
    from concurrent.futures import ThreadPoolExecutor

    recs = [fdi.simulate("truss", seconds=8, seed=40 + k, frequency_scale=0.99 + 3e-4 * k) for k in range(4)]
    io = [(r["inputs"], r["outputs"][:, SENSORS]) for r in recs]
    text = detector.to_json()
    alone = [fdi.Detector.from_json(text).monitor(u, y) for u, y in io]
    shared = fdi.Detector.from_json(text)
    with ThreadPoolExecutor(4) as pool:
        outs = list(pool.map(lambda uy: shared.monitor(*uy), io))
    for k, (out, one) in enumerate(zip(outs, alone)):
        assert np.array_equal(out.residuals, one.residuals), k
        assert out.alarms == one.alarms, k


def test_a_fault_inside_the_first_search_is_decided_when_it_ends(detector):
    """Shaker 1 at half force over 1-3 s of the first search's 4 s: its rows are decided once
    the search ends, at the scale it found; the stream reports the alarm then, with the
    batch's events."""
    rec = fdi.simulate("truss", seconds=12, seed=10, frequency_scale=0.99, faults=["u1:1-3:0.5"])
    u, y = rec["inputs"], rec["outputs"][:, SENSORS]
    out = detector.monitor(u, y)
    decided = out.alarms["structure"]["decided_from"]
    assert decided > 3.0
    found = {a["name"]: a["alarms"] for a in out.alarms["actuators"]}
    assert found["u2"] == []
    assert len(found["u1"]) == 1, found
    alarm = found["u1"][0]
    assert abs(alarm["start"] - 1.0) < 0.5 and abs(alarm["end"] - 3.0) < 1.0, alarm
    assert abs(alarm["delivered"] - 0.5) < 0.1, alarm
    stream = detector.stream()
    reported = []
    for k in range(len(u)):
        step = stream.push(u[k], y[k])
        if step is not None and step["changes"]:
            reported.append(step["t"])
    assert reported and reported[0] == pytest.approx(decided), reported
    assert stream.alarms == out.alarms


def test_the_fit_is_chosen_and_the_result_says_which(detector):
    """drift_fit= chooses what the scale is fitted to (the detector's choice by default), in
    monitor and stream alike; structure["fit"] says which a record took, each fit gives its
    own residuals, and both find the one shaker loss and the scale."""
    rec = fdi.simulate("truss", seconds=20, seed=19, frequency_scale=1.01, faults=["u1:12-16:0.5"])
    u, y = rec["inputs"], rec["outputs"][:, SENSORS]
    choice = detector.drift_fit
    chosen = choice["fit"]
    # The truss model simulated from rest reproduces its healthy records: the output error
    # fitted each of them, and the choice is the 10% rule's.
    assert choice["output_fitted"] >= 1, choice
    assert (chosen == "residuals") == (choice["residuals"] > 1.1 * choice["output"]), choice
    assert detector.to_dict()["drift"]["fit"] == chosen
    runs = {fit: detector.monitor(u, y, drift_fit=fit) for fit in ["auto", "output", "residuals"]}
    for fit, out in runs.items():
        s = out.structure
        assert s["fit"] == (chosen if fit == "auto" else fit), (fit, s["fit"])
        assert out.alarms["structure"]["fit"] == s["fit"]
        assert abs(s["frequency_scale"] - 1.01) < 3e-3, (fit, s["frequency_scale"])
        found = {a["name"]: a["alarms"] for a in out.alarms["actuators"]}
        assert found["u2"] == [] and len(found["u1"]) == 1, (fit, found)
    assert not np.array_equal(runs["output"].residuals, runs["residuals"].residuals)
    stream = detector.stream(drift_fit="residuals")
    rows = [step["residuals"] for k in range(len(u)) if (step := stream.push(u[k], y[k])) is not None]
    assert np.array_equal(np.array(rows), runs["residuals"].residuals)
    assert stream.structure["fit"] == "residuals"
    with pytest.raises(fdi.FdiError, match="drift_fit"):
        detector.monitor(u, y, drift_fit="energy")


def test_the_output_error_asked_for_falls_back_with_a_warning(detector):
    """Outputs of another run than the inputs': the model simulated from rest on these inputs
    does not reproduce them, so the output error asked for gives way to the residuals, and
    monitor and stream warn so (once)."""
    a = fdi.simulate("truss", seconds=8, seed=41)
    b = fdi.simulate("truss", seconds=8, seed=42)
    u, y = a["inputs"], b["outputs"][:, SENSORS]
    with pytest.warns(fdi.FdiWarning, match="fitted to the residuals, not to the model's output error"):
        out = detector.monitor(u, y, drift_fit="output")
    assert out.structure["fit"] == "residuals"
    stream = detector.stream(drift_fit="output")
    with pytest.warns(fdi.FdiWarning, match="fitted to the residuals") as said:
        for k in range(len(u)):
            stream.push(u[k], y[k])
    assert sum("fitted to the residuals" in str(w.message) for w in said) == 1
    assert stream.structure["fit"] == "residuals"


def test_bad_drift_settings_are_refused(detector):
    rec = fdi.simulate("truss", seconds=2, seed=3)
    with pytest.raises(fdi.FdiError, match="drift_range"):
        detector.monitor(rec["inputs"], rec["outputs"][:, SENSORS], drift_range=0.7)
    with pytest.raises(fdi.FdiError, match="damage"):
        fdi.simulate("truss", seconds=1, damage=["999:0.5"])


def test_a_local_change_is_a_structure_alarm_in_monitor_and_stream():
    """A root longeron at half its stiffness: no scale follows it, both shakers' residuals
    light with nothing their signatures explain. A structure alarm of kind change, never an
    actuator alarm; the stream says when it decided (after the hold of its longest
    delivered-fraction window, 1 s, or once the first search has decided its rows) and ends
    with the batch's events."""
    h = fdi.simulate("truss", seconds=40, seed=7)
    model = fdi.identify(h["inputs"], h["outputs"][:, SENSORS], h["dt"], observer_order=300, order=160)
    det = fdi.synthesize(model)
    h2 = fdi.simulate("truss", seconds=40, seed=8)
    det.calibrate(h2["inputs"], h2["outputs"][:, SENSORS], min_contrast=1.0)
    rec = fdi.simulate("truss", seconds=20, seed=9, damage=["45:0.5"])
    u, y = rec["inputs"], rec["outputs"][:, SENSORS]
    out = det.monitor(u, y)
    changes = [a for a in out.structure["alarms"] if a["kind"] == "change"]
    assert len(changes) == 1, out.structure["alarms"]
    assert all(a["alarms"] == [] for a in out.alarms["actuators"]), out.alarms["actuators"]
    stream = det.stream()
    ons = []
    for k in range(len(u)):
        step = stream.push(u[k], y[k])
        if step is not None:
            assert step["changes"] == []
            if step["local_change"] == "on":
                ons.append(step["t"])
    # Announced a hold after its start, or, for a change the first search's rows hold (the
    # damage is there from the first sample), when that search has decided them.
    said = max(changes[0]["start"] + 1.5, out.alarms["structure"]["decided_from"])
    assert len(ons) == 1 and changes[0]["start"] <= ons[0] <= said, (ons, changes)
    assert stream.alarms == out.alarms
    # Without tracking there is no verdict: the same record raises actuator alarms.
    off = det.monitor(u, y, drift=False)
    assert sum(len(a["alarms"]) for a in off.alarms["actuators"]) > 0
