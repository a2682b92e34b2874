"""field.png for `nlrheo solve` on a coupled flow (split_bottom, channel): the velocity over the
cross-section with the shear zone's contours, log10 I, and the surface profile (with the
error-function fit of the split bottom's shear zone).
Arguments: field.csv surface.csv summary.json out.png"""
import json
import math
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

field_csv, surface_csv, summary_path, out = sys.argv[1:5]
with open(summary_path) as f:
    summary = json.load(f)
data = np.genfromtxt(field_csv, delimiter=",", names=True)
surface = np.genfromtxt(surface_csv, delimiter=",", names=True)
nx, nz = summary["grid"]["cells_x"], summary["grid"]["cells_z"]
polar = summary["geometry"] == "split_bottom"
xname, vname = ("r", "omega") if polar else ("y", "u")
grid = lambda name: data[name].reshape(nz, nx)
x, z = grid(xname)[0, :], grid("z")[:, 0]
v = grid(vname)
scene = summary["scene"]
if polar:
    v = v / scene["split_bottom"]["Omega"]
    vlabel = r"$\omega / \Omega$"
else:
    vlabel = r"$u / \sqrt{g d}$"

fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), constrained_layout=True)
ax = axes[0]
m = ax.pcolormesh(x, z, v, shading="auto", cmap="viridis")
fig.colorbar(m, ax=ax, label=vlabel)
levels = [0.16, 0.5, 0.84] if polar else np.linspace(0.1, 0.9, 5) * np.nanmax(v)
ax.contour(x, z, v, levels=levels, colors="w", linewidths=0.9)
ax.set_xlabel(f"{xname} / d")
ax.set_ylabel("z / d")
ax.set_title(("shear zone: " if polar else "") + f"{vlabel} (contours " +
             ("0.16, 0.5, 0.84)" if polar else "10 ... 90 % of max)"))

ax = axes[1]
logI = np.log10(np.maximum(grid("I"), 1e-300))
m = ax.pcolormesh(x, z, logI, shading="auto", cmap="magma", vmin=max(np.nanmin(logI), np.nanmax(logI) - 12))
fig.colorbar(m, ax=ax, label=r"$\log_{10} I$")
ax.set_xlabel(f"{xname} / d")
ax.set_ylabel("z / d")
ax.set_title(f"{summary['model']} law: inertial number")

ax = axes[2]
sv = surface["omega_over_Omega" if polar else "u"]
ax.plot(surface[xname], sv, "k.", ms=3, label="surface (solver)")
if polar:
    zone = summary.get("shear_zone", {})
    if zone.get("r_c") is not None:
        r = surface[xname]
        fit = [0.5 * (1 - math.erf((ri - zone["r_c"]) / zone["W"])) for ri in r]
        ax.plot(r, fit, "r-", lw=1, label=f"erf fit: r_c = {zone['r_c']:.3g}, W = {zone['W']:.3g}")
    ax.axvline(summary.get("split_radius_on_grid", float("nan")), color="grey", ls=":", label="split radius")
    ax.set_ylabel(r"$\omega / \Omega$ at z = H")
else:
    ax.set_ylabel(r"$u / \sqrt{g d}$ at z = h")
ax.set_xlabel(f"{xname} / d")
ax.legend(fontsize=8)
geom = scene["split_bottom"] if polar else scene["channel"]
keys = ("R_s", "R", "H") if polar else ("theta", "W", "h")
ax.set_title("surface: " + ", ".join(f"{k} = {geom[k]:g}" for k in keys))
fig.savefig(out, dpi=120)
