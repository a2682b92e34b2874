"""sweep.png of a two-key `nlrheo sweep` (docs/sweeps.md#two-keys): the phase diagram over the two
keys, x the continued key, y the rows' key: the status of each point (flowing, static grey, failed
red) with the threshold located within each row (black), the relaxation length (fitted, else
analytic), and the flux (incline) or the wall velocity (elsewhere). Arguments: sweep.csv sweep.json out.png"""
import csv
import json
import math
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter


def read(csv_path, json_path):
    with open(csv_path) as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    with open(json_path) as f:
        return rows, json.load(f)


def num(text):
    return float(text) if text not in (None, "") else float("nan")


def edges(values):
    """Cell edges around sorted values (midpoints; the ends mirrored), for pcolormesh."""
    if len(values) == 1:
        return [values[0] - 0.5, values[0] + 0.5]
    mids = [(a + b) / 2 for a, b in zip(values, values[1:])]
    return [2 * values[0] - mids[0]] + mids + [2 * values[-1] - mids[-1]]


def grid(rows, A, B, value):
    """The rows' keys (sorted), the continued key's values and value(row) on that grid (NaN if none)."""
    points = [r for r in rows if r["status"] != "transition"]
    ya = sorted({float(r[A]) for r in points})
    xb = sorted({float(r[B]) for r in points})
    z = [[float("nan")] * len(xb) for _ in ya]
    ia, ib = {v: k for k, v in enumerate(ya)}, {v: k for k, v in enumerate(xb)}
    for r in points:
        z[ia[float(r[A])]][ib[float(r[B])]] = value(r)
    return ya, xb, z


def figure(rows, summary):
    A, B = summary["params"]
    geometry = summary.get("scene_first_value", {}).get("scene", {}).get("geometry")
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    status_code = {"static": 0, "flowing": 1, "failed": 2}
    ya, xb, z = grid(rows, A, B, lambda r: status_code.get(r["status"], float("nan")))
    ax = axes[0]
    ax.pcolormesh(edges(xb), edges(ya), z, cmap=ListedColormap(["0.75", "C0", "C3"]), vmin=-0.5, vmax=2.5)
    curve = sorted((float(r[A]), float(r[B])) for r in rows if r["status"] == "transition")
    if curve:
        ax.plot([c[1] for c in curve], [c[0] for c in curve], "k.-", lw=1, ms=4, label="threshold (per row)")
        ax.legend(loc="best", fontsize=8)
    ax.set_title("status: flowing (blue), static (grey), failed (red)", fontsize=10)

    def length(r):
        v = num(r.get("ell_fit"))
        return v if v > 0 else num(r.get("ell_analytic"))

    ya, xb, z = grid(rows, A, B, lambda r: length(r) if r["status"] == "flowing" else float("nan"))
    finite = [v for row in z for v in row if v > 0]
    if finite:
        m = axes[1].pcolormesh(edges(xb), edges(ya), z, norm=LogNorm(min(finite), max(finite)), cmap="viridis")
        bar = fig.colorbar(m, ax=axes[1], label=r"relaxation length $\ell$ / $d$")
        bar.ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))  # plain labels, never on minor ticks
        bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        bar.ax.yaxis.set_minor_formatter(NullFormatter())
        axes[1].set_title("relaxation length (sinh fit; analytic where no fit)", fontsize=10)
    else:
        fig.delaxes(axes[1])
    incline = geometry == "incline"
    name = "flux" if incline else "wall_velocity"
    ya, xb, z = grid(rows, A, B, lambda r: num(r.get(name)))
    if any(math.isfinite(v) for row in z for v in row):
        m = axes[2].pcolormesh(edges(xb), edges(ya), z, cmap="magma")
        fig.colorbar(m, ax=axes[2], label=r"flux $q$ / $(d \sqrt{g d})$" if incline else "wall velocity $U_w$")
        axes[2].set_title("flux" if incline else "wall velocity", fontsize=10)
    else:
        fig.delaxes(axes[2])
    for ax in fig.axes:
        if ax.get_label() != "<colorbar>":
            ax.set_xlabel(B)
            ax.set_ylabel(A)
    fig.suptitle(f"{summary['values'][A]} x {summary['values'][B]} values of {A} x {B} in {summary['seconds']:.2f} s",
                 fontsize=10)
    return fig


if __name__ == "__main__":
    csv_path, json_path, out = sys.argv[1:4]
    figure(*read(csv_path, json_path)).savefig(out, dpi=110)
