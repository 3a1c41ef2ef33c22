"""Real records from Python: resampling before identification, and the physical modes."""

import numpy as np
import pytest

import fdi
from conftest import ROOT, read_csv, run

RECORD = ROOT / "fixtures" / "painter-street" / "RioDell_14Sep2012_71842255.csv"


def channels(cols, names):
    return np.column_stack([cols[n] for n in names])


def test_resampled_identification_equals_the_cli_and_reports_the_first_mode(fdi_bin, tmp_path):
    _, cols = read_csv(RECORD)
    u = channels(cols, ["g3", "g17", "g20"])
    y = channels(cols, ["d7", "d9", "d4"])
    model = fdi.identify(u, y, 0.005, resample=50, input_names=["g3", "g17", "g20"],
                         output_names=["d7", "d9", "d4"])
    assert model.dt == pytest.approx(0.02, rel=1e-12)
    modes = model.identification_info["physical_modes"]
    assert any(abs(m["frequency_hz"] / 4.0 - 1) <= 0.1 and 0.005 <= m["damping_ratio"] <= 0.1
               for m in modes), modes
    # Each rated by its consistency (persistence x MPC x frequency steadiness, 0..1).
    assert all(0.0 <= m["consistency"] <= m["persistence"] <= 1.0 for m in modes), modes
    # The command line on the same record: the same physical modes.
    out = tmp_path / "m.json"
    run(fdi_bin, "identify", RECORD, "--inputs", "g3,g17,g20", "--outputs", "d7,d9,d4",
        "--resample", "50", "--out", out)
    cli = fdi.Model.load(str(out))
    got = [m["frequency_hz"] for m in modes]
    want = [m["frequency_hz"] for m in cli.identification_info["physical_modes"]]
    rated = [m["consistency"] for m in cli.identification_info["physical_modes"]]
    assert np.allclose([m["consistency"] for m in modes], rated, rtol=1e-9, atol=1e-12)
    assert np.allclose(got, want, rtol=1e-9)
    with pytest.raises(fdi.FdiError, match="100 Hz, 50 Hz"):
        fdi.identify(u, y, 0.005, resample=60)


def test_low_band_as_on_the_command_line(fdi_bin, tmp_path):
    """Rio Dell 2014 (100 Hz): the modes below 15 Hz from the records decimated to 50 Hz,
    as `fdi identify` reports them; `single_band=True` as `--single-band`."""
    record = ROOT / "fixtures" / "painter-street" / "riodell_19oct2014_72330211.csv"
    _, cols = read_csv(record)
    u = channels(cols, ["g3", "g17", "g20"])
    y = channels(cols, ["d7", "d9", "d4"])
    for flag, single in (([], False), (["--single-band"], True)):
        model = fdi.identify(u, y, 0.01, single_band=single)
        info = model.identification_info
        out = tmp_path / "m.json"
        run(fdi_bin, "identify", record, "--inputs", "g3,g17,g20", "--outputs", "d7,d9,d4",
            "--out", out, *flag)
        cli = fdi.Model.load(str(out)).identification_info
        assert (info["settings"]["low_band"] is None) == single
        if not single:
            assert info["settings"]["low_band"]["sample_rate_hz"] == pytest.approx(50.0)
            assert cli["settings"]["low_band"]["below_hz"] == pytest.approx(15.0)
        got = [(m["frequency_hz"], m["sample_rate_hz"]) for m in info["physical_modes"]]
        want = [(m["frequency_hz"], m["sample_rate_hz"]) for m in cli["physical_modes"]]
        assert np.allclose(got, want, rtol=1e-9), (got, want)
