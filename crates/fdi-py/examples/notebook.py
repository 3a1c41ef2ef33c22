# %% [markdown]
# # From healthy records to actuator alarms, in a notebook
#
# The guide's truss case (docs/guide.md) as notebook cells (`# %%`: Jupyter, VS Code and
# Spyder run them one by one; `python notebook.py [OUT_DIR]` runs them all and saves the
# figure). Two healthy runs design a detector; a test run with shaker 2 at half force over
# 30-40 s is monitored; matplotlib shows the residuals against their thresholds, the alarms
# and the delivered fraction. With your own data, replace the simulated records by your
# arrays or DataFrames (one row per sample; forces in, accelerations out).

# %%
import pathlib
import sys
import tempfile

import matplotlib

if __name__ == "__main__":
    matplotlib.use("Agg")  # a script writes files; a notebook keeps its own backend
import matplotlib.pyplot as plt
import numpy as np

import fdi

out_dir = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 and __name__ == "__main__" else tempfile.mkdtemp())
out_dir.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Records
# Healthy: 30 s each. The test run: 40 s, shaker 2 delivering half its command over 20-30 s.

# %%
sensors = [0, 3]  # a1, a4
names = dict(input_names=["u1", "u2"], output_names=["a1", "a4"])
healthy = [fdi.simulate("truss", seconds=30, seed=s) for s in (1, 3)]
test = fdi.simulate("truss", seconds=40, seed=2, faults=["u2:20-30:0.5"])

# %% [markdown]
# ## The short path: `fdi.design`
# It searches observer and model orders on the first record, scores every candidate on the
# second, and calibrates the winner there.

# %%
design = fdi.design(
    [h["inputs"] for h in healthy],
    [h["outputs"][:, sensors] for h in healthy],
    healthy[0]["dt"],
    **names,
)
print(design)
print({stage: round(s, 2) for stage, s in design.timings.items()})

# %% [markdown]
# ## Monitoring the test run

# %%
run = design.detector.monitor(test["inputs"], test["outputs"][:, sensors])
frame = run.to_frame()
alarms = run.alarms_frame()
print(alarms[["source", "name", "start", "end", "kind", "delivered"]])

# %% [markdown]
# ## The figure: per shaker, the windowed residual level against its threshold, the alarm
# intervals shaded, and the delivered fraction with its 95% interval.

# %%
fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
t = frame.index.to_numpy()
for k, name in enumerate(run.actuators):
    level, threshold = frame[(name, "level")], frame[(name, "threshold")]
    ax = axes[0, k]
    ax.semilogy(t, level, lw=0.8, label="windowed RMS")
    ax.semilogy(t, threshold, "k--", lw=0.8, label="threshold")
    for _, a in alarms[(alarms["source"] == "actuator") & (alarms["name"] == name)].iterrows():
        end = a["end"] if np.isfinite(a["end"]) else t[-1]
        for row in axes[:, k]:
            row.axvspan(a["start"], end, color="tab:red", alpha=0.15)
    ax.set_title(f"shaker {name}")
    ax.legend(loc="lower left", fontsize=8)
    ax = axes[1, k]
    ax.plot(t, frame[(name, "delivered")], lw=0.8)
    ax.fill_between(t, frame[(name, "delivered_lo")], frame[(name, "delivered_hi")], alpha=0.3)
    ax.set_ylim(-0.2, 1.4)
    ax.set_ylabel("delivered fraction")
    ax.set_xlabel("t (s)")
fig.tight_layout()
figure = out_dir / "notebook.png"
fig.savefig(figure, dpi=110)
print(f"wrote {figure}")
