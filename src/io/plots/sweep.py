"""sweep.png for `nlrheo sweep` (docs/outputs.md, docs/sweeps.md). Arguments: sweep.csv sweep.json out.png

Three kinds of figure, chosen by the scene's geometry:
  incline   what changes on an incline: the surface velocity and the flux against the swept key,
            static rows grey (off the line), the analytic threshold h_stop = (pi/2) sqrt(nu/(Y - 1))
            (or theta_stop, nu_stop) marked, the solver's threshold row too; velocities in sqrt(g d).
  2D        split_bottom, channel, field2d: the summary scalars of each row against the swept key
            (r_c, W, the torque; the flux, surface velocity, sidewall force; the range of I).
  otherwise the relaxation length against the swept key (fitted and analytic, the analytic curve
            drawn on each side of Y = 1 separately: it diverges there), and log-log ell against |Y - 1|
            with the -1/2 slope of linear response.
The functions are importable (tests/python/test_sweep_plot.py checks what they select and label)."""
import csv
import json
import math
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter


def read(csv_path, json_path):
    with open(csv_path) as f:
        rows = [r for r in csv.DictReader(line for line in f if not line.startswith("#"))]
    with open(json_path) as f:
        summary = json.load(f)
    return rows, summary


def num(text):
    return float(text) if text not in (None, "") else float("nan")


def series(rows, param, name, status):
    """(x, y) of the rows with `status` and a value in column `name`."""
    xs, ys = [], []
    for r in rows:
        if r["status"] == status and r.get(name) not in (None, "") and r[param] != "":
            xs.append(float(r[param]))
            ys.append(float(r[name]))
    return xs, ys


def critical_friction(rheology):
    return rheology.get("mu_c", rheology.get("mu_s"))


def incline_threshold(scene, param):
    """The analytic threshold of the swept key on an incline (I = 0 at the base, dI/dz = 0 at the
    surface: flow where h > h_stop = (pi/2) sqrt(nu/(Y - 1)), Y = tan(theta)/mu_c; docs/physics.md
    #incline-threshold), as (value, label), or None when the key has none (or the other keys allow
    no flow at any value of it). `scene` is the first value's resolved scene: the other keys'."""
    inc, rh = scene["incline"], scene["rheology"]
    mu_c, nu = critical_friction(rh), rh.get("nu")
    if mu_c is None or not nu:
        return None
    theta, h = inc["theta"], inc["h"]
    Y = math.tan(math.radians(theta)) / mu_c
    if param == "incline.h":
        return (math.pi / 2 * math.sqrt(nu / (Y - 1)), "h_stop") if Y > 1 else None
    if param == "incline.theta":
        return math.degrees(math.atan(mu_c * (1 + nu * (math.pi / (2 * h)) ** 2))), "theta_stop"
    if param == "rheology.nu":
        return ((Y - 1) * (2 * h / math.pi) ** 2, "nu_stop") if Y > 1 else None
    return None


def incline_title(scene, param, rows):
    """"incline: theta = 17.76 deg, h = 5 ... 30 d (swept), h_stop = 9.985 d" and the like."""
    inc, rh = scene["incline"], scene["rheology"]
    values = [float(r[param]) for r in rows if r["status"] != "transition"]
    span = f"{min(values):g} ... {max(values):g}" if values else "?"
    theta = f"{span}$\\degree$ (swept)" if param == "incline.theta" else f"{inc['theta']:.4g}$\\degree$"
    h = f"{span} d (swept)" if param == "incline.h" else f"{inc['h']:.4g} d"
    parts = [f"incline: $\\theta$ = {theta}", f"h = {h}"]
    mu_c, nu = critical_friction(rh), rh.get("nu")
    if param == "incline.h" or param == "incline.theta":
        t = incline_threshold(scene, param)
        if t and t[1] == "h_stop":
            parts.append(f"analytic $h_{{stop}}$ = {t[0]:.4g} d")
        elif t:
            parts.append(f"analytic $\\theta_{{stop}}$ = {t[0]:.4g}$\\degree$")
    elif mu_c and nu:
        Y = math.tan(math.radians(inc["theta"])) / mu_c
        if Y > 1:
            parts.append(f"$h_{{stop}}$ = {math.pi / 2 * math.sqrt(nu / (Y - 1)):.4g} d (first value)")
    if param not in ("incline.h", "incline.theta"):
        parts.append(f"{param} = {span} (swept)")
    return ", ".join(parts)


def incline_figure(rows, summary):
    param = summary["param"]
    scene = summary["scene_first_value"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    threshold = incline_threshold(scene, param)
    columns = (("wall_velocity", r"surface velocity $u_s$ / $\sqrt{g d}$"),
               ("flux", r"flux $q = \int_0^h u\,dz$ / $(d \sqrt{g d})$"))
    for ax, (name, label) in zip(axes, columns):
        if not any(r.get(name) for r in rows):  # a sweep.csv of an older version has no flux
            fig.delaxes(ax)
            continue
        x, y = series(rows, param, name, "flowing")
        ax.plot(x, y, "o-", ms=3, color="C0", label="flowing")
        x, y = series(rows, param, name, "static")
        if x:
            ax.plot(x, y, "s", ms=4, color="0.6", linestyle="none", label="static")
        for k, r in enumerate(t for t in rows if t["status"] == "transition"):
            ax.axvline(float(r[param]), color="C3", ls=":", lw=1.2, label="threshold (solver)" if k == 0 else None)
        if threshold:
            sym = {"h_stop": "h_{stop}", "theta_stop": "\\theta_{stop}", "nu_stop": "\\nu_{stop}"}[threshold[1]]
            ax.axvline(threshold[0], color="k", ls="--", lw=0.8, label=f"analytic ${sym}$ = {threshold[0]:.4g}")
        ax.set_xlabel(param + (" / d" if param == "incline.h" else " (degrees)" if param == "incline.theta" else ""))
        ax.set_ylabel(label)
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(incline_title(scene, param, rows), fontsize=10)
    return fig


def tidy_log_axis(axis, lo, hi):
    """Log-axis ticks whose labels cannot overlap: decades only over two decades or more, else
    1-2-5 steps; minor ticks never labelled."""
    decades = math.log10(hi / lo) if lo > 0 and hi > lo else 0
    if decades >= 2:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0,), numticks=12))
    else:  # matplotlib's own formatter labels only decades here: plain numbers at 1, 2, 5
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0), numticks=12))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def analytic_segments(rows, param):
    """The analytic ell as runs of consecutive rows on one side of Y = 1: a line is drawn within a
    run, never across Y = 1 (where ell diverges) nor across a threshold or failed row."""
    runs, run, side = [], [], None
    for r in rows:
        ell, Y = num(r.get("ell_analytic")), num(r.get("Y"))
        s = (Y > 1) if math.isfinite(Y) and Y != 1 else None
        if not (ell > 0) or s is None or s != side:
            if len(run) > 0:
                runs.append(run)
            run = []
            side = s
        if ell > 0 and s is not None:
            run.append((float(r[param]), ell))
    if run:
        runs.append(run)
    return runs


def length_figure(rows, summary):
    param = summary["param"]
    fig, (ax, ins) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True,
                                  gridspec_kw={"width_ratios": [3, 2]})
    x, y = series(rows, param, "ell_fit", "flowing")
    ax.plot(x, y, "o", ms=3, color="C0", label="sinh fit of the bulk (solved profile)")
    ells = list(y)
    for k, run in enumerate(analytic_segments(rows, param)):
        ax.plot([p[0] for p in run], [p[1] for p in run], "-", color="k", lw=1,
                label=r"analytic $\ell_<$, $\ell_>$" if k == 0 else None)
        ells += [p[1] for p in run]
    for r in rows:
        if r["status"] == "transition":
            ax.axvline(float(r[param]), color="C3", ls="--", lw=1)
    x, _ = series(rows, param, "status", "static")
    ax.set_xlabel(param)
    ax.set_ylabel(r"relaxation length $\ell$ / $d$")
    if ells:
        ax.set_yscale("log")
        tidy_log_axis(ax.yaxis, min(ells), max(ells))
        if x:  # static rows have no length: marked along the bottom edge
            ax.plot(x, [min(ells)] * len(x), "s", color="0.5", ms=3, label="static (no length)")
    ax.set_title(f"{summary['values']} values in {summary['seconds']:.2f} s (thresholds: red)", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)

    # Right: ell against |Y - 1|, both sides, with the -1/2 slope.
    pts_b, pts_a = [], []
    for r in rows:
        if r["status"] == "flowing" and r["ell_fit"] and r["Y"]:
            Y = float(r["Y"])
            if Y != 1:
                (pts_a if Y > 1 else pts_b).append((abs(Y - 1), float(r["ell_fit"])))
    if pts_a or pts_b:
        for pts, c, lab in ((pts_b, "C0", "Y < 1"), (pts_a, "C1", "Y > 1")):
            if pts:
                ins.loglog([p[0] for p in pts], [p[1] for p in pts], ".", color=c, ms=3, label=lab)
        allp = pts_a + pts_b
        d0, d1 = min(p[0] for p in allp), max(p[0] for p in allp)
        e0 = max(p[1] for p in allp)
        ins.loglog([d0, d1], [e0, e0 * math.sqrt(d0 / d1)], "k--", lw=0.8, label="slope -1/2")
        tidy_log_axis(ins.xaxis, d0, d1)
        tidy_log_axis(ins.yaxis, min(p[1] for p in allp), e0)
        exp = summary["divergence_exponent"]
        below = exp["below"] if exp["below"] is not None else float("nan")
        above = exp["above"] if exp["above"] is not None else float("nan")
        ins.set_title(f"fitted exponent: {below:.3f} below, {above:.3f} above", fontsize=10)
        ins.set_xlabel("|Y - 1|")
        ins.set_ylabel(r"fitted $\ell$ / $d$")
        ins.legend(fontsize=8)
    else:
        fig.delaxes(ins)  # no fitted lengths: no empty panel
    return fig


def flow2d_figure(rows, summary):
    """The 2D scenes (split_bottom, channel, field2d): their summary scalars against the swept key."""
    param = summary["param"]
    if summary["geometry"] == "field2d":
        panels = (("I_max", None, "largest inertial number $I$"),
                  ("I_mean", None, "mean inertial number $I$"),
                  ("I_min", None, "smallest inertial number $I$"))
    elif summary["geometry"] == "split_bottom":
        panels = (("r_c", "r_c_error", "surface shear zone centre $r_c$ / $d$"),
                  ("W", "W_error", "surface shear zone width $W$ / $d$"),
                  ("torque_driven", None, "torque on the disc"))
    else:
        panels = (("flux", None, r"flux / $(d^2 \sqrt{g d})$"),
                  ("u_surface_centre", None, r"surface velocity at the centre / $\sqrt{g d}$"),
                  ("force_sidewalls", None, "force of the sidewalls (per unit length)"))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), constrained_layout=True)
    for ax, (name, err, label) in zip(axes, panels):
        ok = [r for r in rows if r["status"] == "flowing" and r.get(name)]
        x = [float(r[param]) for r in ok]
        y = [float(r[name]) for r in ok]
        e = [num(r[err]) for r in ok] if err else None
        ax.errorbar(x, y, yerr=e, fmt="o-", ms=3, color="C0", capsize=2)
        if name.startswith("I_") and y and min(y) > 0:
            ax.set_yscale("log")  # I spans decades between the band and the creep
        bad = [float(r[param]) for r in rows if r["status"] == "failed"]
        for k, b in enumerate(bad):
            ax.axvline(b, color="C3", ls=":", lw=1, label="failed" if k == 0 else None)
        ax.set_xlabel(param)
        ax.set_ylabel(label)
    fig.suptitle(f"{summary['geometry']}: {summary['values']} values of {param} in {summary['seconds']:.1f} s "
                 f"({'each from the last' if summary.get('continuation') else 'independent solves'})", fontsize=10)
    return fig


def figure(rows, summary):
    geometry = summary.get("scene_first_value", {}).get("scene", {}).get("geometry")
    if geometry in ("split_bottom", "channel", "field2d"):
        return flow2d_figure(rows, summary)
    return incline_figure(rows, summary) if geometry == "incline" else length_figure(rows, summary)


if __name__ == "__main__":
    csv_path, json_path, out = sys.argv[1:4]
    figure(*read(csv_path, json_path)).savefig(out, dpi=120)
