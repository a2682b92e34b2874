"""threshold.png of `nlrheo threshold --param KEY --param2 K2` (docs/sweeps.md#threshold): the
threshold of KEY against K2, the flowing side shaded; on the incline with KEY incline.h and K2
incline.theta the analytic h_stop(theta) = (pi/2) sqrt(nu/(Y - 1)), Y = tan(theta)/mu_c, beside it.
Arguments: threshold.csv threshold.json out.png"""
import csv
import json
import math
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

csv_path, json_path, out = sys.argv[1:4]
with open(csv_path) as f:
    rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
with open(json_path) as f:
    summary = json.load(f)
key, key2 = summary["param"], summary["param2"]
x = [float(r[key2]) for r in rows]
y = [float(r[key]) for r in rows]
fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
ax.plot(x, y, "o-", ms=3, color="k", label="threshold (bisection)")
above = rows and rows[0]["flowing"] == "above"
lim = ax.get_ylim()
ax.fill_between(x, y, [lim[1] if above else lim[0]] * len(x), color="C0", alpha=0.2, label="flowing")
ax.set_ylim(lim)
scene = summary.get("scene") or {}
rh = scene.get("rheology", {})
mu_c, nu = rh.get("mu_c", rh.get("mu_s")), rh.get("nu")
if key == "incline.h" and key2 == "incline.theta" and mu_c and nu:
    th = [t for t in x if math.tan(math.radians(t)) / mu_c > 1]
    ax.plot(th, [math.pi / 2 * math.sqrt(nu / (math.tan(math.radians(t)) / mu_c - 1)) for t in th], "C3--",
            lw=1, label=r"analytic $h_{stop}(\theta)$")
ax.set_xlabel(key2)
ax.set_ylabel(key)
ax.legend(fontsize=8)
ax.set_title(f"static/flowing threshold of {key} (tolerance {summary['tolerance']:g})", fontsize=10)
fig.savefig(out, dpi=120)
