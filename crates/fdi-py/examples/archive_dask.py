"""An archive of monitoring records processed on many cores or machines with dask.distributed.

Each record is a data CSV as `fdi simulate` and labs write them (a `t` column, then the
channels by name). The detector (a detector file of `fdi design` / `fdi synthesize`, or one
built in Python) goes to every worker once; each worker reads its records with pandas,
monitors them (`Detector.monitor`, columns taken by name) and sends back one row per alarm.
Models and detectors pickle through their file formats, so nothing else is needed: the same
code runs on a laptop's cores (a local cluster, the default) or on a cluster of machines
(`--scheduler tcp://HOST:8786`, with fdi installed on every worker).

Run: python crates/fdi-py/examples/archive_dask.py DETECTOR.json RECORD.csv [RECORD.csv ...]
     [--scheduler ADDRESS] [--workers N] [--out alarms.csv]
Without arguments it makes a small archive of simulated truss records first (in a temporary
folder) and a detector for it, and monitors that.
"""

import argparse
import pathlib
import tempfile

import pandas as pd
from dask.distributed import Client, LocalCluster

import fdi


def alarms_of(detector, path):
    """One record monitored: a DataFrame with one row per alarm, the record named."""
    frame = pd.read_csv(path)
    run = detector.monitor(frame[detector.inputs], frame[detector.outputs], t=frame["t"].to_numpy())
    rows = run.alarms_frame()
    rows.insert(0, "record", pathlib.Path(path).name)
    return rows


def example_archive(folder):
    """Simulated truss records (two sensors, a1 and a4): two healthy ones for the detector,
    six to monitor, two of them with shaker 2 at half force over 6-9 s."""
    folder.mkdir(parents=True, exist_ok=True)
    names = dict(input_names=["u1", "u2"], output_names=["a1", "a4"])
    sensors = [0, 3]
    h1, h2 = (fdi.simulate("truss", seconds=30, seed=s) for s in (1, 2))
    model = fdi.identify(h1["inputs"], h1["outputs"][:, sensors], h1["dt"], observer_order=60, order=80, **names)
    detector = fdi.synthesize(model)
    detector.calibrate(h2["inputs"], h2["outputs"][:, sensors], min_contrast=1.0)
    path = folder / "detector.json"
    detector.save(path)
    records = []
    for k in range(6):
        faults = ["u2:6-9:0.5"] if k % 3 == 2 else []
        rec = fdi.simulate("truss", seconds=12, seed=100 + k, faults=faults)
        frame = pd.DataFrame(rec["outputs"][:, sensors], columns=names["output_names"])
        for j, name in enumerate(names["input_names"]):
            frame[name] = rec["inputs"][:, j]
        frame.insert(0, "t", rec["t"])
        records.append(folder / f"run{k}.csv")
        frame.to_csv(records[-1], index=False)
    return path, records


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("detector", nargs="?", type=pathlib.Path)
    parser.add_argument("records", nargs="*", type=pathlib.Path)
    parser.add_argument("--scheduler", help="address of a running dask scheduler (default: a local cluster)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes of the local cluster")
    parser.add_argument("--out", type=pathlib.Path, help="write the alarms as CSV")
    args = parser.parse_args()
    if args.detector is None:
        args.detector, args.records = example_archive(pathlib.Path(tempfile.mkdtemp()))
    detector = fdi.Detector.load(args.detector)
    if args.scheduler:
        client = Client(args.scheduler)
    else:
        client = Client(LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None))
    with client:
        shipped = client.scatter(detector, broadcast=True)
        futures = client.map(alarms_of, [shipped] * len(args.records), [str(p) for p in args.records])
        alarms = pd.concat(client.gather(futures), ignore_index=True)
        workers = len(client.scheduler_info()["workers"])
    print(f"{len(args.records)} records monitored on {workers} workers")
    print(alarms.to_string(index=False) if len(alarms) else "no alarm")
    if args.out:
        alarms.to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
