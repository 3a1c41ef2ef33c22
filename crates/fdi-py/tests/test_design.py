"""fdi.design from numpy: a calibrated detector that separates failures."""

import json

import numpy as np
import pytest

import fdi


def test_design_from_one_record_finds_every_failure():
    h = fdi.simulate("truss", seconds=40, seed=21)
    sel = [0, 3]
    out = fdi.design(h["inputs"], h["outputs"][:, sel], h["dt"], input_names=["u1", "u2"], output_names=["a1", "a4"])
    det = out.detector
    assert det.calibrated and np.all(det.contrast > 20)
    assert out.model.order == out.candidates[out.chosen]["order"]
    assert out.scored_on.startswith("record 1, samples")
    # One record: the held-out part is the same structure, scored as identified.
    assert out.held_out_scale is not None and abs(out.held_out_scale - 1) < 1e-3
    assert json.loads(out.detector.to_json())["design"]["held_out_scale"] == out.held_out_scale
    # Where the search's time went: OKID, ERA, the candidates, the winner, the detector.
    stages = list(out.timings)
    for stage in ["okid gram", "era factor", "score", "held-out scale", "detector"]:
        assert stage in stages, stages
    assert stages.index("okid gram") < stages.index("score") < stages.index("detector")
    assert all(v >= 0 for v in out.timings.values())
    assert all(c["seconds"] >= 0 for c in out.candidates)
    assert sum(c["seconds"] for c in out.candidates) > 0
    # The choice ranks candidates by their contrast over the drift gain: the winner's gain
    # was measured, and the stage timed.
    assert "drift gain" in stages
    gain = out.candidates[out.chosen]["drift_gain"]
    assert gain is not None and 0 < gain < 1e6
    assert any(c["drift_gain"] is None for c in out.candidates)
    f = fdi.simulate("truss", seconds=50, seed=22, faulty=True)
    run = det.monitor(f["inputs"], f["outputs"][:, sel])
    starts = {a["name"]: [a2["start"] for a2 in a["alarms"]] for a in run.alarms["actuators"]}
    assert [round(s) for s in starts["u1"]] == [20]
    assert [round(s) for s in starts["u2"]] == [10, 30]
    assert run.delivered is not None and run.delivered.shape == run.residuals.shape
    inside = (run.t > 25) & (run.t < 38)
    assert np.nanmax(np.abs(run.delivered[inside, 0])) < 0.1


def test_design_refuses_a_record_with_no_information():
    rng = np.random.default_rng(1)
    u = rng.normal(size=(3000, 2))
    y = rng.normal(size=(3000, 2))  # outputs unrelated to the inputs
    # Refused in the user's terms: a total failure would never be seen.
    with pytest.raises(fdi.FdiError, match="would not be detected at all.*max_detection_time"):
        fdi.design(u, y, 0.001, observer_orders=[10], orders=[4, 6])
    # And on the contrast, when asked for a minimum.
    with pytest.raises(fdi.FdiError, match="contrast.*min_contrast"):
        fdi.design(u, y, 0.001, observer_orders=[10], orders=[4, 6], min_contrast=10.0)


def test_settings_are_checked_before_any_search():
    h = fdi.simulate("truss", seconds=10, seed=21)
    with pytest.raises(fdi.FdiError, match="false-alarm rate -1"):
        fdi.design(h["inputs"], h["outputs"], h["dt"], false_alarm_rate=-1)
    with pytest.raises(fdi.FdiError, match="an empty list of model orders"):
        fdi.design(h["inputs"], h["outputs"], h["dt"], orders=[])


def test_a_refused_calibration_speaks_python():
    h = fdi.simulate("truss", seconds=10, seed=7)
    u, y = h["inputs"], h["outputs"][:, [0, 3]]
    det = fdi.synthesize(fdi.identify(u, y, h["dt"], observer_order=40, order=40))
    with pytest.raises(fdi.FdiError) as refused:
        det.calibrate(u, y, min_contrast=1e6)
    message = str(refused.value)
    # Both actuators' contrasts, the advice once, in keywords and functions: no flag.
    assert message.count("the contrast of") == 2, message
    assert message.count("min_contrast=") == 1 and "fdi.design" in message, message
    assert "--" not in message, message


def test_a_held_out_scale_at_the_ranges_end_is_a_warning():
    # Two runs 6% apart, more than the +-5% the held-out scale is searched in: its estimate
    # sits at an end of the range (the CLI's tier-2 test measured 1.05 for a run 6% softer),
    # and design warns that it is not determined, in Python's words.
    sel = [0, 3]
    runs = [fdi.simulate("truss", seconds=30, seed=101), fdi.simulate("truss", seconds=30, seed=102, frequency_scale=0.94)]
    with pytest.warns(UserWarning, match="sits at the end of the range") as seen:
        out = fdi.design([r["inputs"] for r in runs], [r["outputs"][:, sel] for r in runs], runs[0]["dt"], input_names=["u1", "u2"], output_names=["a1", "a4"])
    assert abs(out.held_out_scale - 1) > 0.0499
    assert any("drift=False" in str(w.message) for w in seen)
