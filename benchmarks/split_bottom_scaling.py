#!/usr/bin/python3
"""The split-bottom shear zone at the surface against Fenistein & van Hecke's laws (Nature 425,
256, 2003; PRL 92, 094301, 2004), for NGF and for the gradient law.

  position  (R_s - r_c)/R_s = (H/R_s)^(5/2)     (prefactor 1, no fit)
  width     W = c H^(2/3)                        (c fitted; also the free log-log exponent of W vs H)

nlrheo solves (`nlrheo solve`, --no-plot) of the split-bottom cell R_s = 40 d, R = 60 d,
Omega = 0.01 sqrt(g/d), phi = 0.6, split_width 1 d, H/R_s = 0.1, 0.2, ..., 0.6, cells of d/4
(the scene's grid: n_r = 240, n_z = 4 H; --cells-per-d to change):

  NGF       Henann & Kamrin's glass beads, A = 0.48, mu_s = 0.3819, b = 0.9377 (R_i = 0):
            data/scenes/split_bottom.toml with --set split_bottom.H and grid.n_z
  gradient  law = "power", mu_c = mu_s = 0.3819, b = 0.9377, alpha = 1, nu = A^2/mu_s = 0.6033,
            split_bottom.R_i = 2 (the gradient law has no regular solution on the axis)

No parameter is tuned to the laws. r_c and W are summary.json's shear_zone (the erf fit
omega/Omega = (1 - erf((r - r_c)/W))/2 of surface.csv); the cost is summary.json's
solver.seconds (and the process's wall time). A solve that fails (exit code 3) is listed with its
solver message and left out of the fits. The minimal-dissipation surface position of the local,
rate-independent limit (benchmarks/minimal_dissipation.py, Unger et al. 2004) is drawn for
reference.

Writes benchmarks/results/split_bottom_scaling.png (left: (R_s - r_c)/R_s against H/R_s, log-log,
with the 5/2 law; right: W against H with the fitted 2/3 laws) and split_bottom_scaling.csv.

Usage: NLRHEO_BINARY=... benchmarks/split_bottom_scaling.py [--quick] [--cells-per-d 4] [--results DIR]
(--quick: H/R_s = 0.2, 0.4 for NGF, 0.2 for the gradient law; outputs to a temporary directory unless --results is given.)
"""
import argparse
import csv
import json
import os
import sys
import tempfile
import time

import numpy as np

from binary_runs import binary_id, run_binary

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE = os.path.join(HERE, "..", "data", "scenes", "split_bottom.toml")
RESULTS = os.path.join(HERE, "results")
BINARY = os.environ.get("NLRHEO_BINARY", "/work/main/build/src/cli/nlrheo")
R_S, R, OMEGA = 40.0, 60.0, 0.01
A, MU_S, B = 0.48, 0.3819, 0.9377
NU = round(A ** 2 / MU_S, 4)  # 0.6033

GRADIENT_SCENE = f"""[scene]
geometry = "split_bottom"

[rheology]
law = "power"
mu_c = {MU_S}
b = {B}
alpha = 1.0
nu = {NU}

[split_bottom]
R_s = {R_S}
R = {R}
H = 12.0
Omega = {OMEGA}
phi = 0.6
R_i = 2.0

[grid]
n_r = 240
n_z = 48
"""


def solve(model, scene, H, cells_per_d, tmp):
    n_r, n_z = int(round(R * cells_per_d)), int(round(H * cells_per_d))
    out = os.path.join(tmp, f"{model}-H{H:g}")
    cmd = [BINARY, "solve", scene, "-o", out, "--no-plot", "--set", f"split_bottom.H={H!r}",
           "--set", f"grid.n_r={n_r}", "--set", f"grid.n_z={n_z}"]
    if model == "ngf":  # the scene file is NGF already; set the values anyway, so they are explicit
        cmd += ["--set", f"rheology.A={A!r}", "--set", f"rheology.mu_s={MU_S!r}", "--set", f"rheology.b={B!r}",
                "--set", f"split_bottom.R_s={R_S!r}", "--set", f"split_bottom.R={R!r}",
                "--set", f"split_bottom.Omega={OMEGA!r}"]
    t0 = time.perf_counter()
    p = run_binary(cmd)
    row = dict(model=model, H=H, H_over_Rs=H / R_S, n_r=n_r, n_z=n_z, cells=n_r * n_z, exit_code=p.returncode,
               wall_s=time.perf_counter() - t0, r_c=np.nan, r_c_error=np.nan, W=np.nan, W_error=np.nan,
               seconds=np.nan, newton_iterations="", message="")
    summ = os.path.join(out, "summary.json")
    if os.path.exists(summ):
        with open(summ) as f:
            s = json.load(f)
        sol = s.get("solver", {})
        row.update(seconds=sol.get("seconds", np.nan), newton_iterations=sol.get("newton_iterations", ""),
                   message=sol.get("message", ""))
        if p.returncode == 0:
            z = s["shear_zone"]
            row.update(r_c=z["r_c"], r_c_error=z["r_c_error"], W=z["W"], W_error=z["W_error"],
                       fit_note=z.get("note", ""))
    if p.returncode != 0 and not row["message"]:
        row["message"] = (p.stderr or p.stdout).strip().splitlines()[-1] if (p.stderr or p.stdout) else "?"
    row["status"] = "converged" if p.returncode == 0 else f"FAILED (exit {p.returncode})"
    return row


def fits(rows):
    ok = [r for r in rows if r["exit_code"] == 0 and np.isfinite(r["W"])]
    out = {"n": len(ok)}
    if not ok:
        return out
    H = np.array([r["H"] for r in ok])
    W = np.array([r["W"] for r in ok])
    x = 1 - np.array([r["r_c"] for r in ok]) / R_S
    out["c_W"] = float(np.exp(np.mean(np.log(W) - 2 / 3 * np.log(H))))  # W = c H^(2/3), log least squares
    out["W_dev"] = float(np.max(np.abs(W / (out["c_W"] * H ** (2 / 3)) - 1)))
    if len(ok) >= 2:
        beta, lc = np.polyfit(np.log(H), np.log(W), 1)
        out["beta_W"], out["cW_free"] = float(beta), float(np.exp(lc))
        pos = x > 0
        if pos.sum() >= 2:
            g, la = np.polyfit(np.log(H[pos] / R_S), np.log(x[pos]), 1)
            out["gamma_rc"], out["a_rc"] = float(g), float(np.exp(la))
    out["rc_ratio"] = [(r["H_over_Rs"], (1 - r["r_c"] / R_S) / r["H_over_Rs"] ** 2.5) for r in ok]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="H/R_s = 0.2, 0.4 (NGF), 0.2 (gradient)")
    ap.add_argument("--cells-per-d", type=int, default=4)
    ap.add_argument("--results", help="where the PNG and CSV go (default benchmarks/results; "
                    "with --quick a new temporary directory)")
    a = ap.parse_args()
    results = a.results or (tempfile.mkdtemp(prefix="nlrheo-sbscaling-quick-") if a.quick else RESULTS)
    os.makedirs(results, exist_ok=True)
    t_start = time.perf_counter()
    bin_start = binary_id(BINARY)
    ratios = [0.2, 0.4] if a.quick else [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    rows = []
    with tempfile.TemporaryDirectory(prefix="nlrheo-sbscaling-") as tmp:
        grad_scene = os.path.join(tmp, "split_bottom_gradient.toml")
        with open(grad_scene, "w") as f:
            f.write(GRADIENT_SCENE)
        for model, scene in [("ngf", SCENE), ("gradient", grad_scene)]:
            for q in (ratios[:1] if a.quick and model == "gradient" else ratios):
                row = solve(model, scene, round(q * R_S, 10), a.cells_per_d, tmp)
                rows.append(row)
                print(f"# {model} H = {row['H']:g}: {row['status']} ({row['wall_s']:.1f} s)", file=sys.stderr)

    print(f"## Split-bottom surface shear zone, R_s = {R_S:g} d, R = {R:g} d, Omega = {OMEGA}, "
          f"cells of d/{a.cells_per_d}\n")
    print(f"NGF: A = {A}, mu_s = {MU_S}, b = {B}, R_i = 0. Gradient: power law, mu_c = {MU_S}, b = {B}, "
          f"alpha = 1, nu = {NU}, R_i = 2.\n")
    print("| model | H/R_s | H | cells (n_r x n_z) | status | Newton steps | solver s | wall s | r_c | "
          "(R_s - r_c)/R_s | (H/R_s)^2.5 | ratio | W | W_err |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        law = r["H_over_Rs"] ** 2.5
        if r["exit_code"] == 0:
            x = 1 - r["r_c"] / R_S
            vals = f"{r['r_c']:.3f} | {x:.4f} | {law:.4f} | {x / law:.3f} | {r['W']:.3f} | {r['W_error']:.3f}"
        else:
            vals = f"- | - | {law:.4f} | - | - | - ({r['message']})"
        print(f"| {r['model']} | {r['H_over_Rs']:.1f} | {r['H']:g} | {r['cells']} ({r['n_r']} x {r['n_z']}) | "
              f"{r['status']} | {r['newton_iterations']} | {r['seconds']:.2f} | {r['wall_s']:.2f} | {vals} |")

    f_all = {}
    print()
    for model in ["ngf", "gradient"]:
        mr = [r for r in rows if r["model"] == model]
        f = fits(mr)
        f_all[model] = f
        failed = [f"{r['H']:g}" for r in mr if r["exit_code"] != 0]
        print(f"{model}: {f['n']} of {len(mr)} converged" + (f"; failed at H = {', '.join(failed)}" if failed else ""))
        if f["n"] == 0:
            continue
        line = f"  W = c H^(2/3): c = {f['c_W']:.3f} (max rel. deviation of W from it {f['W_dev']:.1%})"
        if "beta_W" in f:
            line += f"; free fit W = {f['cW_free']:.3f} H^{f['beta_W']:.3f}"
        print(line)
        if "gamma_rc" in f:
            print(f"  (R_s - r_c)/R_s = a (H/R_s)^gamma: gamma = {f['gamma_rc']:.3f}, a = {f['a_rc']:.3f} "
                  f"(Fenistein & van Hecke: 2.5, 1)")
        print("  (R_s - r_c)/R_s over (H/R_s)^2.5: "
              + ", ".join(f"{q:.1f}: {v:.3f}" for q, v in f["rc_ratio"]))
    print("\nsolver seconds: " + "; ".join(f"{r['model']} H {r['H']:g} ({r['cells']} cells) {r['seconds']:.2f}"
                                          for r in rows))

    with open(os.path.join(results, "split_bottom_scaling.csv"), "w", newline="") as fh:
        keys = ["model", "H_over_Rs", "H", "n_r", "n_z", "cells", "status", "exit_code", "newton_iterations",
                "seconds", "wall_s", "r_c", "r_c_error", "W", "W_error", "one_minus_rc_over_Rs",
                "law_5_2", "message"]
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(dict(r, one_minus_rc_over_Rs=1 - r["r_c"] / R_S, law_5_2=r["H_over_Rs"] ** 2.5))

    # Figure.
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11.5, 4.8))
    hq = np.linspace(0.08, 0.65, 100)
    ax1.loglog(hq, hq ** 2.5, "k-", lw=1.5, label="Fenistein & van Hecke (H/R_s)^(5/2)")
    try:
        sys.path.insert(0, HERE)
        import minimal_dissipation as md  # noqa: E402

        hm = np.array([0.08, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.65])
        ax1.loglog(hm, [1 - md.band(h) for h in hm], "k:", lw=1.2,
                   label="minimal dissipation (local, rate-independent)")
    except Exception as e:  # the reference curve is optional
        print(f"(minimal-dissipation curve left out: {e})", file=sys.stderr)
    Hq = hq * R_S
    styles = {"ngf": ("o", "C0", "NGF"), "gradient": ("s", "C3", "gradient law (R_i = 2)")}
    for model, (mk, col, lab) in styles.items():
        ok = [r for r in rows if r["model"] == model and r["exit_code"] == 0]
        bad = [r for r in rows if r["model"] == model and r["exit_code"] != 0]
        if ok:
            q = np.array([r["H_over_Rs"] for r in ok])
            x = np.array([1 - r["r_c"] / R_S for r in ok])
            m = x > 0
            ax1.loglog(q[m], x[m], mk, color=col, label=lab)
            ax2.errorbar([r["H"] for r in ok], [r["W"] for r in ok], yerr=[r["W_error"] for r in ok],
                         fmt=mk, color=col, label=lab)
            f = f_all[model]
            ax2.plot(Hq, f["c_W"] * Hq ** (2 / 3), "-", color=col, lw=1,
                     label=f"{lab}: {f['c_W']:.2f} H^(2/3)" + (f" (free exponent {f['beta_W']:.2f})"
                                                                if "beta_W" in f else ""))
        if bad:
            lbl = f"{lab}: failed at H = " + ", ".join(f"{r['H']:g}" for r in bad)
            ax2.plot([], [], mk, mfc="none", color=col, label=lbl)
    ax1.set_xlabel("H / R_s")
    ax1.set_ylabel("(R_s - r_c) / R_s")
    ax1.set_title(f"surface position of the shear zone, R_s = {R_S:g} d")
    ax1.legend(fontsize=7.5)
    ax2.set_xlabel("H / d")
    ax2.set_ylabel("W / d (erf width at the surface)")
    ax2.set_title("surface width")
    ax2.legend(fontsize=7.5, loc="upper left")
    fig.tight_layout()
    png = os.path.join(results, "split_bottom_scaling.png")
    fig.savefig(png, dpi=130)
    print(f"\nwrote {png} and {os.path.join(results, 'split_bottom_scaling.csv')}")
    bin_end = binary_id(BINARY)
    print(f"binary {BINARY} ({bin_start}" + ("" if bin_end == bin_start else
          f"; CHANGED during the run, now {bin_end}: solves may come from two builds") + ")")
    print(f"whole script {time.perf_counter() - t_start:.1f} s wall "
          f"(solves {sum(r['wall_s'] for r in rows):.1f} s)")


if __name__ == "__main__":
    main()
