"""Models from matrices, files and identification, away from the project's test beds too."""

import json

import numpy as np
import pytest

import fdi


def random_structure(modes, r, q, seed, dt):
    """A random lightly damped structure (modal, ZOH-free discrete poles) with r inputs and
    q outputs: not one of the project's test beds."""
    rng = np.random.default_rng(seed)
    freqs = np.sort(rng.uniform(2.0, 0.35 / dt, modes))
    zetas = rng.uniform(0.005, 0.04, modes)
    a = np.zeros((2 * modes, 2 * modes))
    for k, (f, z) in enumerate(zip(freqs, zetas)):
        w = 2 * np.pi * f
        lam = np.exp((-z * w + 1j * w * np.sqrt(1 - z * z)) * dt)
        a[2 * k:2 * k + 2, 2 * k:2 * k + 2] = [[lam.real, lam.imag], [-lam.imag, lam.real]]
    b = rng.normal(size=(2 * modes, r))
    c = rng.normal(size=(q, 2 * modes))
    d = 0.1 * rng.normal(size=(q, r))
    return fdi.Model.from_matrices(a, b, c, d, dt), freqs, zetas


def test_from_matrices_save_load(tmp_path):
    m, _, _ = random_structure(3, 2, 3, seed=1, dt=0.01)
    assert m.order == 6 and m.inputs == ["u1", "u2"] and m.outputs == ["y1", "y2", "y3"]
    assert m.hankel_singular_values is None and m.identification_info is None
    assert all(mode["mpc"] is None for mode in m.modes)
    path = tmp_path / "m.json"
    m.save(path)
    back = fdi.Model.load(path)
    for name in "abcd":
        assert np.array_equal(getattr(back, name), getattr(m, name))
    with pytest.raises(fdi.FdiError, match="b"):
        fdi.Model.from_matrices(np.eye(3), np.ones((2, 1)), np.ones((1, 3)), None, 0.1)
    with pytest.raises(fdi.FdiError, match="model file|JSON|json"):
        (tmp_path / "bad.json").write_text("t,u1\n0,1\n")
        fdi.Model.load(tmp_path / "bad.json")
    assert not (tmp_path / "missing.json").exists()
    with pytest.raises(fdi.FdiError, match="missing.json"):
        fdi.Model.load(tmp_path / "missing.json")


@pytest.mark.parametrize("seed,modes,r,q,dt", [(11, 4, 2, 3, 0.01), (12, 6, 1, 2, 0.002), (13, 5, 3, 4, 0.05)])
def test_identify_recovers_a_random_structure(seed, modes, r, q, dt):
    true, freqs, zetas = random_structure(modes, r, q, seed, dt)
    rng = np.random.default_rng(seed + 100)
    u = rng.normal(size=(20000, r))
    y = true.simulate(u)
    y += 0.001 * y.std(axis=0) * rng.normal(size=y.shape)
    m = fdi.identify(u, y, dt, order=2 * modes, observer_order=50)
    found = sorted(mode["frequency_hz"] for mode in m.modes)
    assert len(found) == modes
    assert np.allclose(found, freqs, rtol=2e-3)
    damping = [mode["damping_ratio"] for mode in sorted(m.modes, key=lambda x: x["frequency_hz"])]
    assert np.allclose(damping, zetas, atol=2e-3)
    # Eigenvalues are complex numbers, as the poles are, and each mode's is one of them;
    # shapes are complex arrays, one entry per output, the largest 1.
    for mode in m.modes:
        lam = mode["eigenvalue"]
        assert isinstance(lam, complex) and lam.imag >= 0
        assert np.min(np.abs(m.poles - lam)) < 1e-12
        shape = mode["shape"]
        assert shape.dtype == np.complex128 and shape.shape == (q,)
        assert abs(np.max(np.abs(shape)) - 1.0) < 1e-12
    for mode in true.modes:
        assert isinstance(mode["eigenvalue"], complex)
    # Its detectors on a record where actuator 1 is off for the second half.
    det = fdi.synthesize(m)
    u2 = rng.normal(size=(20000, r))
    applied = u2.copy()
    applied[10000:, 0] = 0.0
    y2 = true.simulate(applied)
    e = det.residuals(u2, y2)
    first, second = e[: 10000 - det.horizon], e[10000:]
    assert np.sqrt(np.mean(second[:, 0] ** 2)) > 10 * np.sqrt(np.mean(first[:, 0] ** 2))
    for k in range(1, r):
        assert np.sqrt(np.mean(second[:, k] ** 2)) < 3 * np.sqrt(np.mean(first[:, k] ** 2)) + 1e-12


def test_exact_section3_model_gives_zero_residuals():
    h = fdi.simulate("smd", seconds=50, faulty=True)
    det = fdi.synthesize(h["model"])
    e = det.residuals(h["inputs"], h["outputs"])
    t = h["t"][det.horizon:]
    healthy = np.ones(len(t), bool)
    for f in h["faults"]:
        k = h["input_names"].index(f["actuator"])
        assert np.sqrt(np.mean(e[(t >= f["start"] + 1) & (t < f["end"]), k] ** 2)) > 1e-3
        healthy &= ~((t >= f["start"]) & (t < f["end"] + det.horizon * h["dt"]))
    assert np.max(np.abs(e[healthy])) < 1e-9


def test_model_simulate_checks_its_inputs():
    m, _, _ = random_structure(2, 2, 2, seed=5, dt=0.01)
    with pytest.raises(fdi.FdiError, match="inputs: 3 columns, the model has 2 inputs"):
        m.simulate(np.zeros((10, 3)))
    with pytest.raises(fdi.FdiError, match="x0: 2 values, the model has 4 states"):
        m.simulate(np.zeros((10, 2)), x0=[0.0, 0.0])
    assert m.simulate(np.zeros((10, 2))).shape == (10, 2)


def test_synthesize_takes_the_cutoffs_taper():
    # The hard cut by default; with the cut-off among the truss's exact model's singular
    # values (1e-4 of the largest), a taper weighs those near it and the equations differ;
    # the file keeps which; below 1 is refused.
    h = fdi.simulate("truss", seconds=1)
    m = h["model"]
    hard, tapered = fdi.synthesize(m, rel_tol=1e-4), fdi.synthesize(m, rel_tol=1e-4, taper=4.0)
    assert json.loads(hard.to_json())["taper"] == 1.0
    assert json.loads(tapered.to_json())["taper"] == 4.0
    a = np.array(json.loads(tapered.to_json())["actuators"][0]["a"])
    b = np.array(json.loads(hard.to_json())["actuators"][0]["a"])
    assert np.max(np.abs(a - b)) > 1e-6 * np.max(np.abs(b))
    with pytest.raises(fdi.FdiError, match="taper = 0.5"):
        fdi.synthesize(m, taper=0.5)
