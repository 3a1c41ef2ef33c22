"""The notebook-style example runs as a script: it designs, monitors and plots with
matplotlib, and finds the one fault it simulates."""

import pathlib
import subprocess
import sys

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def test_the_notebook_example_plots_the_one_fault(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / "notebook.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr
    rows = [line.split() for line in proc.stdout.splitlines() if line.split()[:2] in (["0", "actuator"], ["1", "actuator"])]
    # One alarm: shaker 2 over 20-30 s, delivering half its command.
    assert len(rows) == 1, proc.stdout
    _, source, name, start, end, kind, delivered = rows[0]
    assert name == "u2" and kind == "gain", rows
    assert abs(float(start) - 20.0) < 0.5 and abs(float(end) - 30.0) < 1.0, rows
    assert abs(float(delivered) - 0.5) < 0.05, rows
    png = tmp_path / "notebook.png"
    assert png.stat().st_size > 20_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
