"""pandas as its users hold records: columns taken by name, lists of DataFrames, a
DatetimeIndex as time."""

import numpy as np
import pandas as pd
import pytest

import fdi


@pytest.fixture(scope="module")
def truss():
    h1 = fdi.simulate("truss", seconds=20, seed=31)
    h2 = fdi.simulate("truss", seconds=20, seed=32)
    frames = [
        (pd.DataFrame(h["inputs"], columns=["u1", "u2"]), pd.DataFrame(h["outputs"], columns=["a1", "a2", "a3", "a4"]))
        for h in (h1, h2)
    ]
    return h1, h2, frames


def test_names_come_from_the_columns_and_a_detector_takes_them_by_name(truss):
    h1, h2, frames = truss
    (u1, y1), (u2, y2) = frames
    m = fdi.identify(u1, y1[["a1", "a4"]], h1["dt"], order=40)
    assert m.inputs == ["u1", "u2"] and m.outputs == ["a1", "a4"]
    with pytest.raises(fdi.FdiError, match=r"output_names=\['y1', 'y2'\], but the columns are named \['a1', 'a4'\]"):
        fdi.identify(u1, y1[["a1", "a4"]], h1["dt"], order=40, output_names=["y1", "y2"])
    det = fdi.synthesize(m)
    by_position = det.residuals(h2["inputs"], h2["outputs"][:, [0, 3]])
    # Columns in another order, and columns the detector does not use: the same residuals.
    assert np.array_equal(det.residuals(u2, y2[["a4", "a1"]]), by_position)
    assert np.array_equal(det.residuals(u2, y2), by_position)
    with pytest.raises(fdi.FdiError, match=r"outputs: no column named 'a4'; the columns are \['a1', 'a2'\]"):
        det.residuals(u2, y2[["a1", "a2"]])
    # A plain array with the columns swapped cannot be told apart: it is taken by position.
    assert not np.array_equal(det.residuals(h2["inputs"], h2["outputs"][:, [3, 0]]), by_position)


def test_lists_of_dataframes_and_a_datetime_index(truss):
    h1, h2, frames = truss
    us = [u for u, _ in frames]
    ys = [y[["a1", "a4"]] for _, y in frames]
    d = fdi.design(us, ys, h1["dt"], observer_orders=[40], orders=[20, 40])
    assert d.detector.outputs == ["a1", "a4"] and d.scored_on == "record 2"
    u, y = frames[1]
    when = pd.date_range("2026-12-17 08:00", periods=len(u), freq=pd.Timedelta(seconds=h2["dt"]))
    stamped = d.detector.monitor(u, y, t=when)
    plain = d.detector.monitor(u, y, t=np.arange(len(u)) * h2["dt"])
    assert np.allclose(stamped.t, plain.t) and np.array_equal(stamped.residuals, plain.residuals)
    assert stamped.t[0] == pytest.approx(d.detector.horizon * h2["dt"])
    offsets = when - when[0]
    assert np.allclose(d.detector.monitor(u, y, t=offsets).t, plain.t)
    with pytest.raises(fdi.FdiError, match="every record needs the same channels"):
        fdi.design([us[0], us[1][["u2", "u1"]]], ys, h1["dt"], observer_orders=[40], orders=[20])


def test_results_as_frames():
    h = fdi.simulate("truss", seconds=20, seed=41)
    sel = [0, 3]
    m = fdi.identify(h["inputs"], h["outputs"][:, sel], h["dt"], order=40)
    det = fdi.synthesize(m)
    cal = fdi.simulate("truss", seconds=20, seed=42)
    det.calibrate(cal["inputs"], cal["outputs"][:, sel])
    f = fdi.simulate("truss", seconds=20, seed=43, faults=["u2:8-12:0.5"])
    run = det.monitor(f["inputs"], f["outputs"][:, sel])
    frame = run.to_frame()
    assert frame.index.name == "t" and np.array_equal(frame.index.to_numpy(), run.t)
    assert np.array_equal(frame[("u1", "residual")].to_numpy(), run.residuals[:, 0])
    assert np.array_equal(frame[("u2", "level")].to_numpy(), run.levels[:, 1])
    assert set(frame["u2"].columns) >= {"residual", "level", "threshold", "alarm", "delivered"}
    alarms = run.alarms_frame()
    mine = alarms[alarms["source"] == "actuator"]
    assert list(mine["name"]) == ["u2"], alarms
    a = run.alarms["actuators"][1]["alarms"][0]
    row = mine.iloc[0]
    assert row["start"] == a["start"] and row["delivered"] == a["delivered"] and row["kind"] == a["kind"]
    # The command's strength over the alarm against the healthy record's strongest window:
    # the same shaker noise, so about 1.
    assert row["excitation"] == a["excitation"] and 0.5 < a["excitation"] < 1.5, a
    # The alarm state is on exactly over the alarm.
    on = frame[("u2", "alarm")].to_numpy()
    assert np.array_equal(on, (run.t >= a["start"]) & (run.t <= a["end"]))
    assert not frame[("u1", "alarm")].any()
    assert frame[("u2", "threshold")].iloc[0] == run.alarms["actuators"][1]["threshold"]
