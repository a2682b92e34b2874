"""profile.png for `nlrheo solve`: I(z) on a log scale and u(z), bulk and buffers marked,
the paper's sinh fit of the bulk overlaid. Arguments: profile.csv summary.json out.png

Drawn on a bare Figure with the Agg canvas (no pyplot: nothing of the GUI machinery is set up)
and fixed margins (constrained layout measured every text twice; the figure's text is fixed, so
fixed margins fit it): `nlrheo solve` then costs well under a second with its PNG, most of it
the interpreter importing numpy and matplotlib (benchmarks/RESULTS.md, start-up)."""
import json
import sys

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

csv, summary_path, out = sys.argv[1:4]
with open(csv) as f:  # '#' lines are provenance comments, the first other line the header
    lines = [line for line in f if not line.startswith("#")]
data = np.genfromtxt(lines, delimiter=",", names=True)
with open(summary_path) as f:
    summary = json.load(f)
polar = "r" in data.dtype.names  # annulus: r, omega, u_theta
z = data["r"] if polar else data["z"]
I = data["I"]
u = data["u_theta"] if polar else data["u"]

fig = Figure(figsize=(10, 4.2))
FigureCanvasAgg(fig)
ax1, ax2 = fig.subplots(1, 2)
fig.subplots_adjust(left=0.065, right=0.99, bottom=0.11, top=0.93, wspace=0.2)
positive = I > 0
ax1.semilogy(z[positive], I[positive], color="C0", lw=1.5, label="non-local solution")
ax2.plot(z, u, color="C0", lw=1.5, label="non-local solution")

scene = summary.get("scene", {})
if summary.get("geometry") == "shear_cell":
    H = scene["cell"]["H"]
    for ax in (ax1, ax2):
        ax.axvspan(z[0], -H / 2, color="0.9", zorder=0)
        ax.axvspan(H / 2, z[-1], color="0.9", zorder=0, label="buffers")
    fit = summary.get("fit")
    if fit and fit.get("converged"):
        zb = np.linspace(-H / 2, H / 2, 400)
        gd, ell, ue, uc = fit["gamma_dot_inf"], fit["ell"], fit["u_edge"], fit["u_center"]
        x = H / (2 * ell)
        if x < 700:
            model = uc + gd * zb + (ue - gd * H / 2) * np.sinh(zb / ell) / np.sinh(x)
        else:  # sinh ratio without overflow
            model = uc + gd * zb + (ue - gd * H / 2) * np.sign(zb) * np.exp((np.abs(zb) - H / 2) / ell)
        ax2.plot(zb, model, "k--", lw=1, label=f"sinh fit: $\\ell$ = {ell:.3g}")
    ell_a = summary["analytic"]["ell"]
    title = f"$Y_b$ = {summary['analytic']['Y']:.4g}, analytic $\\ell$ = {ell_a:.4g}" if ell_a else ""
else:
    key = summary.get("Y_parameter", {}).get("key", "Y")
    title = f"{summary['geometry']}: {key} = {summary['Y_parameter']['value']:.4g}" if "Y_parameter" in summary else summary["geometry"]
    inc, rh = scene.get("incline"), scene.get("rheology", {})
    mu_c = rh.get("mu_c", rh.get("mu_s"))
    if summary.get("geometry") == "incline" and inc and mu_c and rh.get("nu"):
        # h_stop = (pi/2) sqrt(nu/(Y - 1)), Y = tan(theta)/mu_c (docs/physics.md#incline-threshold)
        Y = np.tan(np.radians(inc["theta"])) / mu_c
        stop = f"{np.pi / 2 * np.sqrt(rh['nu'] / (Y - 1)):.4g} d" if Y > 1 else "none (Y <= 1)"
        title = f"incline: $\\theta$ = {inc['theta']:.4g}$\\degree$, h = {inc['h']:.4g} d, $h_{{stop}}$ = {stop}"

ax1.set_xlabel("r / d" if polar else "z / d")
ax1.set_ylabel("inertial number I")
ax2.set_xlabel("r / d" if polar else "z / d")
incline = summary.get("geometry") == "incline"
# The incline's velocity unit is sqrt(g d) (P varies with depth) and its moving boundary is the free
# surface, not a wall: its speed is u_s there, U_w only where a wall moves.
if polar:
    ax2.set_ylabel(r"$u_\theta$")
elif incline:
    ax2.set_ylabel(r"velocity $u_x$ / $\sqrt{g d}$")
else:
    ax2.set_ylabel(r"velocity $u_x$ / $(d\,\sqrt{P/\rho})$")
ax1.set_title(title)
speed = "surface velocity $u_s$" if incline else "$U_w$"
ax2.set_title(f"status: {summary['status']}, {speed} = {summary.get('wall_velocity', float('nan')):.4g}")
ax1.legend(loc="best", fontsize=8)
ax2.legend(loc="best", fontsize=8)
fig.savefig(out, dpi=120)
