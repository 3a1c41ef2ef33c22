"""fdi.identify from numpy against `fdi identify` on the same record written as CSV.

Run by hand on an idle machine (not in CI: a timing is not a test):
    python crates/fdi-py/bench/identify_speed.py [--observer-order 1000] [--repeat 3]
Prints the best of `--repeat` wall-clock times of each and their ratio, and checks that
both give the same eigenvalues."""

import argparse
import os
import pathlib
import subprocess
import tempfile
import time

import numpy as np

import fdi

ROOT = pathlib.Path(__file__).resolve().parents[3]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--observer-order", type=int, default=1000)
    p.add_argument("--seconds", type=float, default=50.0)  # 50,001 samples at 1 kHz
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--fdi", default=os.environ.get("FDI_BIN", ROOT / "target" / "release" / "fdi"))
    args = p.parse_args()
    d = pathlib.Path(tempfile.mkdtemp())
    csv, model = d / "h.csv", d / "m.json"
    subprocess.run([str(args.fdi), "-q", "simulate", "truss", "--seconds", str(args.seconds), "--out", csv], check=True)
    cmd = [str(args.fdi), "-q", "identify", csv, "--inputs", "u1,u2", "--outputs", "a1,a4",
           "--observer-order", str(args.observer_order), "--out", model]
    cli = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        cli.append(time.perf_counter() - t)
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    u, y = data[:, 1:3], data[:, [3, 6]]
    py = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        m = fdi.identify(u, y, 0.001, observer_order=args.observer_order)
        py.append(time.perf_counter() - t)
    ref = fdi.Model.load(model)
    a = np.sort_complex(m.poles)
    b = np.sort_complex(ref.poles)
    same = len(a) == len(b) and np.max(np.abs(a - b) / np.abs(b)) < 1e-9
    print(f"{len(u)} samples, observer order {args.observer_order}, order {m.order}")
    print(f"fdi identify (CSV): best {min(cli):.2f} s of {args.repeat}")
    print(f"fdi.identify (numpy): best {min(py):.2f} s of {args.repeat}")
    print(f"ratio python / cli: {min(py) / min(cli):.2f}; same eigenvalues (1e-9): {same}")


if __name__ == "__main__":
    main()
