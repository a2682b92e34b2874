#!/usr/bin/python3
"""Relaxation lengths of DEM runs below yield against the distance to yield, next to the paper's law.

For each SET ("label=glob", the glob naming `nlrheo dem` run folders), runs
`nlrheo calibrate --alpha 1 --no-nonlinear --include-degenerate --no-plot` on the set's runs plus
four flowing runs of data/calibration/frictional/ (the calibration needs flowing runs for mu(I);
the lengths are per-profile sinh fits and do not depend on them), then plots each below-yield
run's length l against 1 - Y_b, Y_b = tau / (mu_c P_b) with the paper's mu_c = 0.267, on log
axes with error bars, together with the paper's l_< = sqrt(nu / (1 - Y_b)), nu = 8.08 (Bouzid et
al., PRL 111, 238301, 2013). Fits flagged degenerate (l > H/2) are left out.

Usage (globs relative to the repository root):
  benchmarks/plot_lengths.py [--out FILE.png] ["label=glob" ...]
Without sets it plots the issue-6 diagnosis (DIAGNOSIS below) into
data/calibration/lengths_vs_yield.png.
"""
import argparse
import glob
import json
import math
import os
import subprocess
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MU_C, NU = 0.267, 8.08
FLOWING = ["Yb1.2", "Yb1.4", "Yb1.6", "Yb1.6_s2"]
D = "data/calibration"
DIAGNOSIS = [
    f"no change, 3000 t.u.={D}/nu_diagnosis/velocity_controlled/runs/*_long",
    f"one change at Y_b~0.7-0.8 (k_n, e, L_x, buffers)={D}/nu_diagnosis/*/runs/Yb0.[78]_[!l]*",
    f"tangential dashpot={D}/tangential_damping/*/runs/*",
    f"sizes +-10 %={D}/grain_and_wall_shape/*/runs/w0.1*",
    f"sizes +-30 %={D}/grain_and_wall_shape/*/runs/w0.3*",
    f"seed 4, sizes +-20 %={D}/grain_and_wall_shape/seed4/runs/w0.2*",
    f"walls 1.5 d apart={D}/grain_and_wall_shape/wall_spacing/runs/*",
]


def lengths(nlrheo, runs, root):
    flowing = [os.path.join(root, "data/calibration/frictional/runs", r) for r in FLOWING]
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([nlrheo, "calibrate", *runs, *flowing, "--alpha", "1", "--no-nonlinear",
                        "--include-degenerate", "--no-plot", "-q", "-o", tmp], check=True)
        with open(os.path.join(tmp, "calibration.json")) as f:
            cal = json.load(f)
    out = []
    for p in cal["profiles"]:
        y = p["mu"] / MU_C
        l, e = p["ell"], p["ell_err"]
        if y < 1 and l < 0.5 * p["H"] and math.isfinite(e):
            out.append((1 - y, l, e))
    return out


def main():
    root = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sets", nargs="*", help='"label=glob" of run folders (default: DIAGNOSIS)')
    ap.add_argument("--nlrheo", default=os.path.join(root, "build/src/cli/nlrheo"))
    ap.add_argument("--out", default=os.path.join(root, D, "lengths_vs_yield.png"))
    a = ap.parse_args()
    fig, ax = plt.subplots(figsize=(9.0, 4.8))
    markers = "osD^vP*X"
    for k, spec in enumerate(a.sets or DIAGNOSIS):
        label, pattern = spec.split("=", 1)
        runs = sorted(glob.glob(pattern if os.path.isabs(pattern) else os.path.join(root, pattern)))
        if not runs:
            raise SystemExit(f"plot_lengths: no run folders match {pattern}")
        pts = lengths(a.nlrheo, runs, root)
        ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts],
                    fmt=markers[k % len(markers)], ms=5, capsize=2, label=f"{label} ({len(pts)})")
        print(f"{label}: " + ", ".join(f"1-Y_b {x:.3f}: l {l:.2f} +- {e:.2f}" for x, l, e in pts))
    x = [0.04 * (0.6 / 0.04) ** (i / 50) for i in range(51)]
    ax.plot(x, [math.sqrt(NU / v) for v in x], "k-", label=r"paper: $\ell_< = \sqrt{8.08/(1-Y_b)}$")
    ax.plot(x, [math.sqrt(3.0 / v) for v in x], "k:", label=r"$\sqrt{3/(1-Y_b)}$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$1 - Y_b$  ($Y_b = \tau/(0.267\,P_b)$)")
    ax.set_ylabel(r"relaxation length $\ell$ [d]")
    ax.set_title("Frictional DEM below yield: sinh-fit lengths")
    xt = [0.05, 0.1, 0.2, 0.3, 0.5]
    ax.set_xticks(xt)
    ax.set_xticklabels([f"{t:g}" for t in xt])
    ticks = [1.5, 2, 3, 4, 5, 7, 10, 15]
    ax.set_yticks(ticks)
    ax.set_yticklabels([f"{t:g}" for t in ticks])
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    fig.savefig(a.out, dpi=130)
    print(f"plot_lengths: wrote {a.out}")


if __name__ == "__main__":
    main()
