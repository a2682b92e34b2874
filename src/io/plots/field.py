"""field.png for `nlrheo solve` on a field2d scene: colour map of log10 I with the Y = 1 contour
(yield line), and the anti-plane velocity u_y when the scene has one.
Arguments: field.csv summary.json out.png"""
import json
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

csv, summary_path, out = sys.argv[1:4]
with open(summary_path) as f:
    summary = json.load(f)
with open(csv) as f:  # '#' lines are provenance comments, the first other line the header
    lines = [line for line in f if not line.startswith("#")]
data = np.genfromtxt(lines, delimiter=",", names=True)
nx, nz = summary["grid"]["n_x"], summary["grid"]["n_z"]
grid = lambda name: data[name].reshape(nz, nx)
x, z = grid("x")[0, :], grid("z")[:, 0]
I, Y = grid("I"), grid("Y")
has_u = "u" in data.dtype.names

fig, axes = plt.subplots(1, 2 if has_u else 1, figsize=(11 if has_u else 6.5, 4.8), constrained_layout=True,
                         squeeze=False)
ax = axes[0, 0]
with np.errstate(divide="ignore"):
    logI = np.where(I > 0, np.log10(np.where(I > 0, I, 1.0)), np.nan)
mesh = ax.pcolormesh(x, z, logI, shading="auto", cmap="viridis")
fig.colorbar(mesh, ax=ax, label=r"$\log_{10} I$")
if np.nanmin(Y) < 1 < np.nanmax(Y):
    ax.contour(x, z, Y, levels=[1.0], colors="w", linewidths=1.2, linestyles="--")
    ax.plot([], [], "w--", label="Y = 1")
    ax.legend(loc="upper right", framealpha=0.5)
ax.set_xlabel("x / d")
ax.set_ylabel("z / d")
ax.set_aspect("equal" if 0.2 < (z[-1] - z[0]) / max(x[-1] - x[0], 1e-300) < 5 else "auto")
ax.set_title(f"{summary.get('status', '?')}: {nx} x {nz} nodes")
if has_u:
    ax2 = axes[0, 1]
    u = grid("u")
    m2 = ax2.pcolormesh(x, z, u, shading="auto", cmap="coolwarm")
    ax2.contour(x, z, u, levels=15, colors="k", linewidths=0.5)
    fig.colorbar(m2, ax=ax2, label=r"$u_y$ (anti-plane)")
    ax2.set_xlabel("x / d")
    ax2.set_ylabel("z / d")
    ax2.set_aspect(ax.get_aspect())
    ax2.set_title("velocity u_y")
fig.savefig(out, dpi=130)
