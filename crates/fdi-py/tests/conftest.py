"""Shared helpers: the `fdi` binary (to compare against) and CSV records."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def fdi_bin():
    """The command line built from the same workspace (`cargo build --release`)."""
    path = pathlib.Path(os.environ.get("FDI_BIN", ROOT / "target" / "release" / "fdi"))
    assert path.exists(), f"{path}: build the command line first (cargo build --release) or set FDI_BIN"
    return path


def run(fdi_bin, *args, check=True):
    """Runs the command line; returns the completed process (stderr as text)."""
    proc = subprocess.run([str(fdi_bin), "-q", *map(str, args)], capture_output=True, text=True)
    if check and proc.returncode != 0:
        raise AssertionError(f"fdi {' '.join(map(str, args))} failed:\n{proc.stderr}")
    return proc


def read_csv(path):
    """A CSV record as (header, columns dict); the values parse back to the same doubles."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, {name: data[:, k] for k, name in enumerate(header)}


def columns(record, names):
    """The named columns of a record as an N x len(names) array."""
    return np.column_stack([record[n] for n in names])
