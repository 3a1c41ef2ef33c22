#!/usr/bin/env python3
"""Writes the MAT fixtures from fixtures/smd-record.csv with scipy.io.savemat (another tool
than fdi), so that tests check fdi's MAT reader against files it did not write.

    pip install scipy && python3 scripts/make-mat-fixtures.py

- fixtures/smd-record-vars.mat: one variable per channel (t, u1..u3, y1..y3), compressed.
- fixtures/smd-record-matrix.mat: one N x 7 matrix `data` (columns t,u1,u2,u3,y1,y2,y3),
  uncompressed, single-precision-free (float64).
"""
import csv
import os
import numpy as np
from scipy.io import savemat

here = os.path.join(os.path.dirname(__file__), "..", "fixtures")
with open(os.path.join(here, "smd-record.csv")) as f:
    rows = list(csv.reader(f))
header, data = rows[0], np.array([[float(v) for v in r] for r in rows[1:]])
savemat(os.path.join(here, "smd-record-vars.mat"), {h: data[:, i].reshape(-1, 1) for i, h in enumerate(header)}, do_compression=True)
savemat(os.path.join(here, "smd-record-matrix.mat"), {"data": data}, do_compression=False)
print("wrote", header, data.shape)
