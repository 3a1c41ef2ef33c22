"""The user guide's truss case (docs/guide.md), from Python: records, the short path
(`fdi.design`), the long path (identify, synthesize, calibrate), monitoring in batch and
sample by sample. Run: python crates/fdi-py/examples/truss.py [OUT_DIR]"""

import pathlib
import sys
import tempfile

import numpy as np

import fdi

out_dir = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp())
out_dir.mkdir(parents=True, exist_ok=True)

# 1. Records: two healthy 50 s runs and a test run where shaker 1 is off for 20-40 s and
# shaker 2 for 10-15 s and 30-40 s. With your own data, pass your arrays instead: one row
# per sample, forces as inputs (N x r), accelerations as outputs (N x q).
healthy = fdi.simulate("truss", seed=1)
healthy2 = fdi.simulate("truss", seed=3)
test = fdi.simulate("truss", seed=2, faulty=True)
sensors = [healthy["output_names"].index(n) for n in ("a1", "a4")]  # sensor set A


def io(rec):
    return rec["inputs"], rec["outputs"][:, sensors]


names = dict(input_names=["u1", "u2"], output_names=["a1", "a4"])

# 2. The short path: identification settings searched and scored on held-out healthy
# data (the second record), the best detector calibrated on it.
u, y = zip(io(healthy), io(healthy2))
designed = fdi.design(list(u), list(y), healthy["dt"], **names)
best = designed.candidates[designed.chosen]
print(f"design: observer order {best['observer_order']}, order {best['order']}, "
      f"horizon {best['horizon']}, contrast {np.round(designed.detector.contrast, 1)} "
      f"({len(designed.candidates)} candidates scored on {designed.scored_on})")
designed.detector.save(out_dir / "detector.json")
designed.model.save(out_dir / "model.json")

# 3. The long path: identify at the defaults, look at the modes, synthesize, calibrate.
model = fdi.identify(*io(healthy), healthy["dt"], **names)
print(f"identified: order {model.order}, spectral radius {model.spectral_radius:.5f}")
fe = [m["frequency_hz"] for m in healthy["fe_modes"][:4]]
# The structure's modes are those the data support (EMAC, MPC near 1) in the band the
# shakers excite; the rest of a high-order model fits noise.
for m in [m for m in model.modes if m["emac"] > 0.9 and m["frequency_hz"] < 150][:4]:
    print(f"  mode {m['frequency_hz']:7.2f} Hz  damping {100 * m['damping_ratio']:.2f}%  "
          f"EMAC {m['emac']:.3f}  MPC {m['mpc']:.3f}")
print(f"  FE model's first modes: {np.round(fe, 2)} Hz")
detector = fdi.synthesize(model)
contrast = detector.calibrate(*io(healthy2))
print(f"long path: horizon {detector.horizon}, {detector.variant} variant, contrast {np.round(contrast, 1)}")

# 4. Monitoring the test run: alarms against the truth, both detectors.
for label, det in [("design", designed.detector), ("long path", detector)]:
    run = det.monitor(*io(test))
    for a in run.alarms["actuators"]:
        spans = ", ".join(f"{x['start']:.3f}-{x['end']:.3f} s (delivered {x['delivered']:.2f})" for x in a["alarms"])
        print(f"{label}: {a['name']} alarms {spans}")
        truth = [f for f in test["faults"] if f["actuator"] == a["name"]]
        assert len(a["alarms"]) == len(truth), (a, truth)
        for alarm, fault in zip(a["alarms"], truth):
            assert abs(alarm["start"] - fault["start"]) < 0.1 and abs(alarm["end"] - fault["end"]) < 0.2

# 5. Sample by sample, as an acquisition loop would: the same alarms.
stream = designed.detector.stream()
u, y = io(test)
for k in range(len(u)):
    step = stream.push(u[k], y[k])
    for change in step["changes"] if step else []:
        print(f"stream: {change['actuator']} alarm {change['alarm']} at {change['t']:.3f} s")
assert stream.alarms == designed.detector.monitor(u, y).alarms
print(f"wrote {out_dir / 'detector.json'} and {out_dir / 'model.json'}")
