"""sweep.png for `nlrheo sweep`: fitted and analytic relaxation length against the swept
parameter (left), and log-log ell against |Y - 1| with the -1/2 slope of linear response (right).
Arguments: sweep.csv sweep.json out.png"""
import csv
import json
import math
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

csv_path, json_path, out = sys.argv[1:4]
with open(csv_path) as f:
    rows = list(csv.DictReader(f))
with open(json_path) as f:
    summary = json.load(f)
param = summary["param"]


def col(name, status=None):
    xs, ys = [], []
    for r in rows:
        if status and r["status"] != status:
            continue
        if r[param] and r.get(name):
            xs.append(float(r[param]))
            ys.append(float(r[name]))
    return xs, ys


fig, (ax, ins) = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True, gridspec_kw={"width_ratios": [3, 2]})
x, y = col("ell_fit", "flowing")
ax.plot(x, y, "o", ms=3, color="C0", label="sinh fit of the bulk (solved profile)")
x, y = col("ell_analytic")
ax.plot(x, y, "-", color="k", lw=1, label=r"analytic $\ell_<$, $\ell_>$")
for r in rows:
    if r["status"] == "transition":
        ax.axvline(float(r[param]), color="C3", ls="--", lw=1)
    if r["status"] == "static":
        ax.plot(float(r[param]), 0, "s", color="0.5", ms=3)
ax.set_xlabel(param)
ax.set_ylabel(r"relaxation length $\ell$ / d")
ax.set_yscale("log")
ax.set_title(f"{summary['values']} values in {summary['seconds']:.2f} s (static: grey, thresholds: red)", fontsize=10)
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
    d0 = min(p[0] for p in allp)
    d1 = max(p[0] for p in allp)
    e0 = max(p[1] for p in allp)
    ins.loglog([d0, d1], [e0, e0 * math.sqrt(d0 / d1)], "k--", lw=0.8, label="slope -1/2")
    exp = summary["divergence_exponent"]
    ins.set_title(f"fitted exponent: {exp['below'] if exp['below'] is not None else float('nan'):.3f} below, "
                  f"{exp['above'] if exp['above'] is not None else float('nan'):.3f} above", fontsize=10)
    ins.set_xlabel("|Y - 1|")
    ins.set_ylabel(r"fitted $\ell$ / d")
    ins.legend(fontsize=8)
else:
    ins.set_axis_off()
fig.savefig(out, dpi=120)
