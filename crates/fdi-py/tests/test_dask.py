"""An archive outgrows one process: dask.distributed on a local cluster of two worker
processes maps fdi.identify over records (the same models as in this process) and monitors
records with a detector shipped to the workers (the same events); the archive example runs."""

import os
import pathlib
import subprocess
import sys

import numpy as np
from dask.distributed import Client, LocalCluster

import fdi

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "archive_dask.py"
SENSORS = [0, 3]


def test_a_cluster_of_two_processes_gives_this_processs_models_and_events():
    seeds = [31, 32, 33, 34]

    def record(seed):
        faults = ["u1:4-6:0.5"] if seed % 2 else []
        return fdi.simulate("truss", seconds=10, seed=seed, faults=faults)

    def model(seed):
        rec = record(seed)
        return fdi.identify(rec["inputs"], rec["outputs"][:, SENSORS], rec["dt"], observer_order=40, order=40)

    def events(det, seed):
        rec = record(seed)
        return det.monitor(rec["inputs"], rec["outputs"][:, SENSORS], drift=False).alarms

    here = [model(s) for s in seeds]
    det = fdi.synthesize(here[0])
    h = record(40)
    det.calibrate(h["inputs"], h["outputs"][:, SENSORS], min_contrast=1.0)
    here_events = [events(det, s) for s in seeds]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            pids = set(client.run(os.getpid).values())
            assert len(pids) == 2 and os.getpid() not in pids
            there = client.gather(client.map(model, seeds))
            shipped = client.scatter(det, broadcast=True)
            there_events = client.gather(client.map(events, [shipped] * len(seeds), seeds))
    assert there == here
    assert all(np.array_equal(a.a, b.a) for a, b in zip(there, here))
    assert there_events == here_events
    # The faulty records' alarms are there to compare.
    assert sum(len(a["alarms"]) for e in here_events for a in e["actuators"]) >= 2


def test_the_archive_example_runs_on_a_local_cluster(tmp_path):
    out = tmp_path / "alarms.csv"
    proc = subprocess.run(
        [sys.executable, str(EXAMPLE), "--out", str(out)], capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    assert "6 records monitored on 2 workers" in proc.stdout, proc.stdout
    import pandas as pd

    alarms = pd.read_csv(out)
    # Shaker 2 at half force over 6-9 s in runs 2 and 5, nothing else.
    assert sorted(alarms["record"]) == ["run2.csv", "run5.csv"], alarms
    assert (alarms["name"] == "u2").all()
    assert np.all(np.abs(alarms["start"] - 6.0) < 0.5)
    assert np.all(np.abs(alarms["delivered"] - 0.5) < 0.05)
