"""Records as labs write them, from Python: offsets removed and kept as the operating point
(the same residuals and alarms as without them), a record with other offsets flagged, and a
detector designed at a band below the records' rate that takes them at their own rate."""
import warnings
from pathlib import Path

import numpy as np
import pytest

import fdi

SENSORS = [0, 3]  # a1, a4
OFF_U = np.array([5.0, -3.0])
OFF_Y = np.array([2.0, 4.0])


def chain(offsets):
    h = fdi.simulate("truss", seconds=24, seed=11)
    h2 = fdi.simulate("truss", seconds=24, seed=12)
    rec = fdi.simulate("truss", seconds=24, seed=13, faults=["u2:12-18:0.5"])
    du, dy = (OFF_U, OFF_Y) if offsets else (0.0, 0.0)
    model = fdi.identify(h["inputs"] + du, h["outputs"][:, SENSORS] + dy, h["dt"], observer_order=120, order=100)
    det = fdi.synthesize(model)
    det.calibrate(h2["inputs"] + du, h2["outputs"][:, SENSORS] + dy, min_contrast=1.0)
    out = det.monitor(rec["inputs"] + du, rec["outputs"][:, SENSORS] + dy)
    return model, det, out, rec


def test_offsets_change_neither_residuals_nor_alarms():
    m0, d0, out0, rec = chain(False)
    m1, d1, out1, _ = chain(True)
    op = m1.operating_point
    assert np.allclose(op["inputs"], OFF_U, atol=0.05) and np.allclose(op["outputs"], OFF_Y, atol=0.05)
    # The calibration records' means, in the detector.
    assert np.allclose(d1.operating_point["outputs"], OFF_Y, atol=0.05)
    scale = np.sqrt(np.mean(out0.residuals**2))
    assert np.max(np.abs(out1.residuals - out0.residuals)) < 1e-5 * scale
    times = lambda out: [[(a["start"], a["end"]) for a in x["alarms"]] for x in out.alarms["actuators"]]
    assert times(out1) == times(out0)
    assert times(out1)[0] == [] and len(times(out1)[1]) == 1
    assert out1.offsets["plausible"] is True
    assert out1.alarms["offsets"] == out1.offsets
    # Without its offsets: each channel's difference from the operating point, and how far
    # that moves each residual (this acceleration detector hardly passes a constant), with
    # the warning exactly when a residual moves by more than half its healthy RMS.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        flagged = d1.monitor(rec["inputs"], rec["outputs"][:, SENSORS])
    diff = [c["value"] for c in flagged.offsets["channels"]]
    assert np.allclose(diff, [-2.0, -4.0, -5.0, 3.0], atol=0.05), diff
    shifts = [s["value"] for s in flagged.offsets["residual_shift"]]
    assert flagged.offsets["plausible"] == (max(abs(s) for s in shifts) <= 0.5)
    warned = any("operating point" in str(w.message) for w in caught)
    assert warned == (not flagged.offsets["plausible"])
    # The shift is the residuals' own: their mean over the first 10 s over their healthy RMS.
    plain = d1.monitor(rec["inputs"], rec["outputs"][:, SENSORS], drift=False)
    rms = [a["healthy_rms"] for a in d1.to_dict()["calibration"]["actuators"]]
    rows = int(round(10.0 / d1.dt)) - d1.horizon
    mean = np.mean(plain.residuals[:rows], axis=0)
    got = [s["value"] for s in plain.offsets["residual_shift"]]
    assert np.allclose(got, mean / np.array(rms), rtol=1e-9, atol=0)
    # The stream checks alike once its first 10 s are in.
    stream = d1.stream()
    for k in range(12000):
        stream.push(rec["inputs"][k], rec["outputs"][k, SENSORS])
    assert stream.offsets == flagged.offsets
    # keep_offsets=True: no operating point anywhere.
    h = fdi.simulate("truss", seconds=8, seed=11)
    m = fdi.identify(h["inputs"] + OFF_U, h["outputs"][:, SENSORS], h["dt"], observer_order=60, order=40, keep_offsets=True)
    assert m.operating_point is None
    assert fdi.synthesize(m, keep_offsets=True).operating_point is None


TABLE = Path(__file__).resolve().parents[3] / "fixtures" / "shake-table-3story"


def read(name):
    data = np.loadtxt(TABLE / name, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1:2], data[:, 2:5]


def test_a_design_at_a_lower_rate_monitors_records_at_their_own():
    _, u1, y1 = read("flexible_3story__Sine_1p0.csv")
    _, u2, y2 = read("flexible_3story__Northridge.csv")
    t, u, y = read("flexible_3story__Sine_1p5.csv")
    dt = float(np.median(np.diff(t)))
    d = fdi.design([u1, u2], [y1, y2], dt, resample=30.0)
    det = d.detector
    sens = d.sensitivity[0]
    assert sens["name"] == det.inputs[0] and 0 < sens["total_failure_s"] <= d.max_detection_time
    with pytest.raises(fdi.FdiError, match="max_detection_time") as refused:
        fdi.design([u1, u2], [y1, y2], dt, resample=30.0, max_detection_time=0.2)
    # What the refusal rests on, as the command line prints it: every candidate scored, those
    # calibrated (the chosen one first, each missing the bound), what the chosen one sees.
    err = refused.value
    assert len(err.candidates) == len(d.candidates) and err.calibrated
    chosen = err.candidates[err.calibrated[0]]
    assert chosen["failed"] is None and chosen["score"] > 0
    assert err.sensitivity[0]["name"] == det.inputs[0]
    assert err.sensitivity[0]["total_failure_s"] > 0.2
    assert "score" in err.timings
    assert det.dt == pytest.approx(4 * det.record_dt) and det.record_dt == pytest.approx(dt)
    doubled = u.copy()
    window = (t >= 20.0) & (t < 30.0)
    doubled[window] *= 2.0
    out = det.monitor(doubled, y, t=t)
    alarms = out.alarms["actuators"][0]["alarms"]
    assert len(alarms) == 1 and abs(alarms[0]["start"] - 20.0) < 0.5
    assert abs(alarms[0]["delivered"] - 0.5) < 0.1
    assert repr(out) == f"Monitored({len(out.t)} rows; alarms: {det.inputs[0]} 1; frequency scale {out.structure['frequency_scale']:.5f})"
    assert repr(d).startswith("Design(observer order ") and "score" in repr(d) and d.scored_on in repr(d)
    # Rows at the detector's rate, stamped with the record's times.
    assert np.allclose(np.diff(out.t), det.dt, rtol=1e-3)
    assert det.monitor(u, y, t=t).alarms["actuators"][0]["alarms"] == []
    with pytest.raises(fdi.FdiError):
        fdi.design([u1, u2], [y1, y2], dt, resample="sometimes")


def test_spikes_are_repaired_and_listed():
    _, u, y = read("flexible_3story__Northridge.csv")
    dt = 1.0 / 120.0
    spiky = y.copy()
    at = [1000, 3000, 5000]
    spiky[at, 2] += 40.0
    m = fdi.identify(u, spiky, dt, order=40, observer_order=120, repair_spikes=True)
    found = [r for r in m.identification_info["spikes"] if r["channel"] == "y3"]
    assert set(at) <= set(found[0]["spikes"]) and found[0]["repaired"] is True
    seen = fdi.identify(u, spiky, dt, order=40, observer_order=120)
    found = [r for r in seen.identification_info["spikes"] if r["channel"] == "y3"]
    assert set(at) <= set(found[0]["spikes"]) and found[0]["repaired"] is False


def test_an_output_the_inputs_do_not_drive_is_dropped_and_said():
    # A fourth output: a floor of another run (real response to excitation this run's input
    # does not measure), cycled to the record's length.
    runs = [read(f"flexible_3story__{n}.csv") for n in ("Sine_1p0", "Northridge", "Sine_2p0")]
    us, ys = [], []
    for k, (_, u, y) in enumerate(runs):
        other = runs[(k + 1) % 3][2][:, 1]
        extra = np.resize(other, len(y))[:, None]
        us.append(u)
        ys.append(np.hstack([y, extra]))
    names = ["y_f1_ax", "y_f2_ax", "y_f3_ax", "y_other"]
    dt = 1.0 / 120.0
    # The keyword is checked before any search.
    with pytest.raises(fdi.FdiError, match='weak_outputs="sometimes": expected "try".*or "keep"'):
        fdi.design(us[:2], ys[:2], dt, output_names=names, weak_outputs="sometimes")
    d = fdi.design(us[:2], ys[:2], dt, output_names=names, resample=30.0)
    assert list(d.coherence) == names
    assert min(d.coherence[n] for n in names[:3]) > 0.6 and d.coherence["y_other"] < 0.1
    assert d.dropped_outputs == ["y_other"] and d.detector.outputs == names[:3]
    assert [s["outputs"] for s in d.outputs_tried] == [names, names[:3]]
    kept, every = d.outputs_tried[1]["score"], d.outputs_tried[0]["score"]
    assert kept > 1.2 * every and d.outputs_reason.startswith("y_other (")
    assert repr(d).endswith("; without y_other)")
    m = d.model
    assert list(m.coherence) == names[:3]
    # The detector picks its outputs from a record that has more (by position here: the
    # three floors).
    _, u3, y3 = runs[2]
    assert d.detector.monitor(u3, y3).alarms["actuators"][0]["alarms"] == []
    every_output = fdi.design(us[:2], ys[:2], dt, output_names=names, resample=30.0, weak_outputs="keep")
    assert every_output.detector.outputs == names and every_output.dropped_outputs == []
