"""scaling_2d.png: cost per unknown and Krylov iterations of the 2D solver against unknowns,
per preconditioner, 1 and 2 ranks. Argument: scaling_2d.csv out.png"""
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

csv, out = sys.argv[1:3]
d = np.genfromtxt(csv, delimiter=",", names=True, dtype=None, encoding="utf-8")
fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
for k, pc in enumerate(["gamg", "mg", "hypre"]):
    for ranks, style in [(1, "-o"), (2, "--s")]:
        m = (d["preconditioner"] == pc) & (d["ranks"] == ranks)
        if not m.any():
            continue
        lab = f"{pc}, {ranks} rank{'s' if ranks > 1 else ''}"
        a1.loglog(d["unknowns"][m], d["us_per_unknown"][m], style, color=f"C{k}", label=lab)
        a2.semilogx(d["unknowns"][m], d["krylov"][m] / d["newton"][m], style, color=f"C{k}", label=lab)
        a3.loglog(d["unknowns"][m], d["peak_rss_mib"][m], style, color=f"C{k}", label=lab)
a1.set_ylabel(r"wall time per unknown ($\mu$s)")
a2.set_ylabel("Krylov iterations per Newton step")
a3.set_ylabel("peak RSS per rank (MiB)")
for a in (a1, a2, a3):
    a.set_xlabel("unknowns")
    a.grid(True, which="both", alpha=0.3)
a1.legend(fontsize=8)
a1.set_title("modulated shear cell, cold solve")
fig.savefig(out, dpi=120)
