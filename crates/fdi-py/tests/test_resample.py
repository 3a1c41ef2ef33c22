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
    # The command line on the same record: the same physical modes.
    out = tmp_path / "m.json"
    run(fdi_bin, "identify", RECORD, "--inputs", "g3,g17,g20", "--outputs", "d7,d9,d4",
        "--resample", "50", "--out", out)
    cli = fdi.Model.load(str(out))
    got = [m["frequency_hz"] for m in modes]
    want = [m["frequency_hz"] for m in cli.identification_info["physical_modes"]]
    assert np.allclose(got, want, rtol=1e-9)
    with pytest.raises(fdi.FdiError, match="100 Hz, 50 Hz"):
        fdi.identify(u, y, 0.005, resample=60)
