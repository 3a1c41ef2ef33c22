"""The package against the command line on the same records: the same model, the same
residuals, the same alarms, the same messages."""

import json

import numpy as np
import pytest

import fdi
from conftest import columns, read_csv, run

INPUTS, OUTPUTS = ["u1", "u2"], ["a1", "a4"]


@pytest.fixture(scope="module")
def truss(tmp_path_factory, fdi_bin):
    """A healthy and a faulty truss record written by `fdi simulate` (50,001 samples each),
    and a second healthy one for calibration."""
    d = tmp_path_factory.mktemp("truss")
    files = {}
    for name, extra in [("h1", ["--seed", "31"]), ("h2", ["--seed", "41"]), ("f", ["--seed", "51", "--faulty"])]:
        files[name] = d / f"{name}.csv"
        run(fdi_bin, "simulate", "truss", "--out", files[name], *extra)
    return d, files


def sorted_poles(poles):
    return np.array(sorted(poles, key=lambda l: (round(np.angle(l), 9), abs(l))))


@pytest.mark.parametrize("flags,kwargs", [
    (["--observer-order", "60"], {"observer_order": 60}),
    (["--observer-order", "40", "--order", "30", "--era-dc", "3"], {"observer_order": 40, "order": 30, "era_dc": 3}),
    (["--observer-order", "60", "--solver", "spectral"], {"observer_order": 60, "solver": "spectral"}),
])
def test_identify_gives_the_cli_model(truss, fdi_bin, flags, kwargs):
    d, files = truss
    model_json = d / "cli-model.json"
    run(fdi_bin, "identify", files["h1"], "--inputs", ",".join(INPUTS), "--outputs", ",".join(OUTPUTS), "--out", model_json, *flags)
    cli = fdi.Model.load(model_json)
    _, rec = read_csv(files["h1"])
    py = fdi.identify(columns(rec, INPUTS), columns(rec, OUTPUTS), 0.001, input_names=INPUTS, output_names=OUTPUTS, **kwargs)
    assert py.order == cli.order
    assert py.inputs == cli.inputs and py.outputs == cli.outputs
    a, b = sorted_poles(py.poles), sorted_poles(cli.poles)
    assert np.max(np.abs(a - b) / np.abs(b)) < 1e-9
    assert np.allclose(py.hankel_singular_values, cli.hankel_singular_values, rtol=1e-9, atol=0)
    assert [round(m["frequency_hz"], 6) for m in py.modes] == [round(m["frequency_hz"], 6) for m in cli.modes]
    # The model file the package writes is the CLI's format: the CLI synthesizes from it.
    saved = d / "py-model.json"
    py.save(saved)
    run(fdi_bin, "synthesize", saved, "--out", d / "from-py.json")


def test_residuals_and_alarms_are_the_cli_ones(truss, fdi_bin):
    d, files = truss
    model_json, det_json = d / "m.json", d / "det.json"
    run(fdi_bin, "identify", files["h1"], "--inputs", "u1,u2", "--outputs", "a1,a4", "--observer-order", "100", "--out", model_json)
    run(fdi_bin, "synthesize", model_json, "--calibrate", files["h2"], "--out", det_json)
    res_csv, events_json = d / "res.csv", d / "events.json"
    off_csv, off_json = d / "off.csv", d / "off.json"
    run(fdi_bin, "monitor", det_json, files["f"], "--out", res_csv, "--events", events_json)
    run(fdi_bin, "monitor", det_json, files["f"], "--out", off_csv, "--events", off_json, "--drift", "off")
    _, cli_res = read_csv(res_csv)
    _, cli_off = read_csv(off_csv)
    _, rec = read_csv(files["f"])
    det = fdi.Detector.load(det_json)
    u, y = columns(rec, INPUTS), columns(rec, OUTPUTS)
    # The detection equations as identified: the CLI's residuals without the drift tracked.
    e = det.residuals(u, y)
    assert e.shape == (len(rec["t"]) - det.horizon, 2)
    for k, name in enumerate(INPUTS):
        rms = np.sqrt(np.mean(cli_off[name] ** 2))
        assert np.max(np.abs(e[:, k] - cli_off[name])) <= 1e-9 * rms
    off = det.monitor(u, y, t=rec["t"], drift=False)
    assert np.array_equal(off.residuals, e)
    assert off.structure is None
    with open(off_json) as f:
        assert off.alarms == json.load(f)
    # With the drift tracked (the default), the CLI's residuals, scale and events.
    out = det.monitor(u, y, t=rec["t"])
    for k, name in enumerate(INPUTS):
        rms = np.sqrt(np.mean(cli_res[name] ** 2))
        assert np.max(np.abs(out.residuals[:, k] - cli_res[name])) <= 1e-9 * rms
    assert not np.array_equal(out.residuals, e)
    assert np.array_equal(out.t, cli_res["t"])
    assert abs(out.structure["frequency_scale"] - 1.0) < 2e-3
    assert len(out.structure["t"]) == len(out.structure["scale"]) > 10
    # Without time stamps the times are t0 + k dt.
    assert np.allclose(det.monitor(u, y).t, cli_res["t"], rtol=0, atol=1e-9)
    with open(events_json) as f:
        cli_events = json.load(f)
    assert out.alarms == cli_events
    # Every failure alarmed, nothing else: shaker 1 off 20-40 s, shaker 2 10-15 s and 30-40 s.
    starts = {a["name"]: [round(x["start"]) for x in a["alarms"]] for a in out.alarms["actuators"]}
    assert starts == {"u1": [20], "u2": [10, 30]}
    # The same detector calibrated by the package: the same thresholds.
    fresh = fdi.synthesize(fdi.Model.load(model_json))
    _, h2 = read_csv(files["h2"])
    contrast = fresh.calibrate(columns(h2, INPUTS), columns(h2, OUTPUTS))
    assert np.all(contrast > 10)
    assert np.allclose(fresh.thresholds, det.thresholds, rtol=1e-12)


def test_stream_gives_the_batch_numbers(truss):
    d, files = truss
    _, rec = read_csv(files["f"])
    h = fdi.simulate("truss", seconds=20, seed=7)
    det = fdi.synthesize(fdi.identify(h["inputs"], h["outputs"][:, [0, 3]], h["dt"], observer_order=40, order=40))
    h2 = fdi.simulate("truss", seconds=20, seed=8)
    det.calibrate(h2["inputs"], h2["outputs"][:, [0, 3]])
    u, y = columns(rec, INPUTS)[:25000], columns(rec, OUTPUTS)[:25000]
    batch = det.monitor(u, y)
    stream = det.stream()
    rows, changes = [], []
    for k in range(len(u)):
        step = stream.push(u[k], y[k])
        if step is not None:
            rows.append(step["residuals"])
            changes.extend(step["changes"])
    assert np.array_equal(np.array(rows), batch.residuals)
    assert stream.alarms == batch.alarms
    assert stream.samples == len(u)
    ons = [c for c in changes if c["alarm"] == "on"]
    assert {c["actuator"] for c in ons} == {"u1", "u2"}


def test_errors_carry_the_cli_message(truss, fdi_bin):
    d, files = truss
    _, rec = read_csv(files["h1"])
    u, y = columns(rec, INPUTS), columns(rec, OUTPUTS)
    for flags, kwargs in [(["--observer-order", "100000"], {"observer_order": 100000}),
                          (["--order", "100000"], {"order": 100000})]:
        cli = run(fdi_bin, "identify", files["h1"], "--inputs", "u1,u2", "--outputs", "a1,a4", "--out", d / "x.json", *flags, check=False)
        assert cli.returncode == 2
        with pytest.raises(fdi.FdiError) as err:
            fdi.identify(u, y, 0.001, **kwargs)
        # The CLI's line is "error: identifying a model from FILE: <the library's message>".
        library_message = cli.stderr.splitlines()[0].split(": ", 2)[2]
        assert library_message in str(err.value), (library_message, str(err.value))
    # A detector file that is not one: the CLI's message, naming the file.
    cli = run(fdi_bin, "monitor", files["f"], files["h1"], "--out", d / "r.csv", check=False)
    with pytest.raises(fdi.FdiError) as err:
        fdi.Detector.load(files["f"])
    assert str(err.value) in cli.stderr
    assert issubclass(fdi.FdiError, ValueError)


def assert_same_json(a, b, path="$"):
    """Every string, length and key equal; every number equal to 1e-12 (relative)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and sorted(a) == sorted(b), (path, sorted(a), sorted(b) if isinstance(b, dict) else b)
        for k in a:
            assert_same_json(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), (path, len(a), b if not isinstance(b, list) else len(b))
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same_json(x, y, f"{path}[{k}]")
    elif isinstance(a, (int, float)) and not isinstance(a, bool):
        assert isinstance(b, (int, float)) and abs(a - b) <= 1e-12 * max(abs(a), abs(b)), (path, a, b)
    else:
        assert a == b, (path, a, b)


def test_design_writes_the_cli_detector_file(truss, fdi_bin):
    """Four sensors for two shakers: both front ends design the same detector, sensor banks
    included, number for number."""
    d, files = truss
    outputs = ["a1", "a2", "a3", "a4"]
    cli_json = d / "designed-cli.json"
    search = ["--observer-orders", "100", "--orders", "40,60"]
    run(fdi_bin, "design", files["h1"], files["h2"], "--inputs", "u1,u2", "--outputs", ",".join(outputs), "--out", cli_json, *search)
    recs = [read_csv(files[name])[1] for name in ("h1", "h2")]
    out = fdi.design(
        [columns(r, INPUTS) for r in recs],
        [columns(r, outputs) for r in recs],
        0.001,
        input_names=INPUTS,
        output_names=outputs,
        observer_orders=[100],
        orders=[40, 60],
    )
    py_json = d / "designed-py.json"
    out.detector.save(py_json)
    cli, py = (json.loads(p.read_text()) for p in (cli_json, py_json))
    assert len(cli["sensor_banks"]) == 4
    assert_same_json(cli, py)


def test_simulate_gives_the_cli_records(truss, fdi_bin):
    """fdi.simulate and `fdi simulate` write the same records (seed, faults, sensor faults)."""
    d, _ = truss
    path = d / "sim.csv"
    run(fdi_bin, "simulate", "truss", "--seconds", "5", "--seed", "7", "--fault", "u1:1-2", "--sensor-fault", "a2:3-4:gain=0.5", "--out", path)
    _, rec = read_csv(path)
    py = fdi.simulate("truss", seconds=5, seed=7, faults=["u1:1-2"], sensor_faults=["a2:3-4:gain=0.5"])
    assert np.array_equal(py["inputs"], columns(rec, INPUTS))
    assert np.array_equal(py["outputs"], columns(rec, ["a1", "a2", "a3", "a4"]))
