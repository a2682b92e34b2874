"""Measured profiles against the continuum prediction of a law (`nlrheo pipeline`, `nlrheo predict`):
one panel per run, u_x(z) of the data (DEM, LAMMPS or a profile file: each run's data_label) with
its errors and the model velocity; the buffers are shaded. Arguments: predictions_data.json
predictions.png"""
import json
import math
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

data_path, out_path = sys.argv[1:3]
with open(data_path) as f:
    runs = json.load(f)
n = len(runs)
cols = min(n, 5)
rows = math.ceil(n / cols)
fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 4.2 * rows), sharey=True, squeeze=False)
for ax, r in zip(axes.flat, runs):
    z, u = r["z"], r["u"]
    err = r["u_err"] if r["u_err"] else None
    ax.errorbar(u, z, xerr=err, fmt=".", ms=2.5, color="0.35", elinewidth=0.5, label=r.get("data_label", "DEM"))
    ax.plot(r["u_model"], r["z_model"], "C3-", lw=1.2, label="continuum model", zorder=3)
    half = r["H"] / 2
    for s in (1, -1):
        ax.axhspan(s * half, s * (half + r["Delta"]), color="C1", alpha=0.12, lw=0)
    ax.set_title(f"{r['run']}  (Y_b = {r['Y_b']:.3f})", fontsize=9)
    ax.set_xlabel(r"$u_x$ [$\sqrt{P_w/\rho}$]")
    ax.grid(alpha=0.3)
for ax in axes.flat[n:]:
    ax.axis("off")
for ax in axes[:, 0]:
    ax.set_ylabel("z [d]")
axes.flat[0].legend(fontsize=7, loc="upper left")
labels = sorted({r.get("data_label", "DEM") for r in runs})
fig.suptitle(f"Velocity profiles ({', '.join(labels)}) and the continuum prediction (buffers shaded)", fontsize=10)
fig.tight_layout()
fig.savefig(out_path, dpi=110)
