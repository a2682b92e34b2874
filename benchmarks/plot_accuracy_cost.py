#!/usr/bin/python3
"""Error versus time of the 1D solver (both schemes) and scipy's solve_bvp, and the speed-ups.

Reads benchmarks/results/accuracy_cost.csv (bench_accuracy_cost) and solve_bvp.csv
(solve_bvp_peer.py); writes accuracy_cost.png (three log-log panels: relative error of I, of the
wall velocity U_w and of the sinh-fit length ell, against the median wall time of one cold solve)
and speedup.csv, and prints the speed-up tables in Markdown.

Speed-up at an accuracy level: for each solve_bvp run (error e, time t_bvp) and each quantity,
nlrheo's time to reach the same error is read off its error-time curve by linear interpolation
of log t in log e between the two grids that bracket e (first crossing, coarse to fine). When
even the coarsest grid is more accurate, nlrheo's time is that grid's and the speed-up is a
lower bound (marked ">="). Speed-up = t_bvp / t_nlrheo.

For ell, nlrheo's errors are those of the machine-precision fit (err_ell_exact), the same fit
solve_bvp_peer.py applies; the product fit (calibration::fit_sinh_profile) stops about 1e-10
short of the least-squares minimum, which the plot shows as faint crosses.

Usage: plot_accuracy_cost.py [--results DIR]
"""
import argparse
import csv
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
QUANTITIES = [("err_I", "I (max relative error over nodes)", "err_I"),
              ("err_Uw", "wall velocity $U_w$ (relative error)", "err_Uw"),
              ("err_ell", r"sinh-fit length $\ell$ (relative error)", "err_ell_exact")]
FLOOR = 1e-16  # errors below this are plotted at it (exact agreement)


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def time_to_accuracy(points, e):
    """points: [(t, err)] coarse to fine. Returns (t, lower_bound) or (nan, False) if never reached."""
    for j, (t, err) in enumerate(points):
        if err <= e:
            if j == 0:
                return t, True
            t0, e0 = points[j - 1]
            if err <= 0 or e0 <= err:
                return t, False
            w = (math.log(e) - math.log(e0)) / (math.log(err) - math.log(e0))
            return math.exp(math.log(t0) + w * (math.log(t) - math.log(t0))), False
    return float("nan"), False


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--results", default=os.path.join(HERE, "results"))
    a = ap.parse_args()
    nl = read_csv(os.path.join(a.results, "accuracy_cost.csv"))
    bvp = [r for r in read_csv(os.path.join(a.results, "solve_bvp.csv")) if r["status"] == "0"]

    schemes = {}
    for r in nl:
        schemes.setdefault(r["scheme"], []).append(r)
    for rows in schemes.values():
        rows.sort(key=lambda r: int(r["n"]))

    fig, axes = plt.subplots(1, 3, figsize=(16, 6.2), constrained_layout=True)
    style = {"second_order": ("tab:blue", "o", "nlrheo second_order"),
             "compact4": ("tab:red", "s", "nlrheo compact4 (Numerov)"),
             "compact6": ("tab:orange", "D", "nlrheo compact6 (Numerov + deferred correction)")}
    bvp_colors = ["tab:green", "tab:olive", "tab:purple", "tab:brown", "tab:cyan", "tab:gray"]
    meshes = sorted({int(r["initial_nodes"]) for r in bvp})
    for ax, (bkey, title, nkey) in zip(axes, QUANTITIES):
        for name, rows in schemes.items():
            c, m, label = style.get(name, ("k", "x", name))
            t = [float(r["t_cold_median_s"]) for r in rows]
            e = [max(float(r[nkey]), FLOOR) for r in rows]
            ax.loglog(t, e, "-" + m, color=c, ms=5, label=label)
            for r, ti, ei in zip(rows, t, e):
                if r is rows[0] or r is rows[-1] or int(r["n"]) in (353, 2817):
                    ax.annotate(f"n={r['n']}", (ti, ei), textcoords="offset points", xytext=(5, 3),
                                fontsize=7, color=c)
            if bkey == "err_ell":
                ax.loglog(t, [max(float(r["err_ell"]), FLOOR) for r in rows], "x", color=c, alpha=0.35, ms=5,
                          label=f"{label}, product fit" if name == "compact4" else None)
        for k, m0 in enumerate(meshes):
            rows = sorted((r for r in bvp if int(r["initial_nodes"]) == m0), key=lambda r: -float(r["tol"]))
            t = [float(r["t_median_s"]) for r in rows]
            e = [max(float(r[bkey]), FLOOR) for r in rows]
            col = bvp_colors[k % len(bvp_colors)]
            ax.loglog(t, e, "--^", color=col, ms=5, label=f"solve_bvp, initial mesh {m0}")
            if k == len(meshes) // 2:
                for r, ti, ei in zip(rows, t, e):
                    if float(r["tol"]) in (1e-4, 1e-6, 1e-8, 1e-10):
                        ax.annotate(f"tol {float(r['tol']):.0e}", (ti, ei), textcoords="offset points",
                                    xytext=(7, 2), fontsize=7, color=col,
                                    bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7))
        ax.set_title(title, fontsize=11)
        ax.set_xlabel("wall time of one cold solve [s] (median)")
        ax.set_ylabel("relative error vs reference")
        ax.grid(True, which="major", alpha=0.4)
        ax.grid(True, which="minor", alpha=0.1)
        ax.set_ylim(5e-17, 3e-2)
    axes[0].legend(fontsize=8, loc="lower left")
    axes[2].legend(handles=[h for h in axes[2].get_lines() if "product fit" in str(h.get_label())], fontsize=8,
                   loc="lower left")
    fig.suptitle("Shear cell (H = 45, Delta = 5, Y_b = 0.9, local walls): accuracy versus cost, "
                 "nlrheo Solver1D vs scipy solve_bvp (errors < 1e-16 drawn at 1e-16)", fontsize=11)
    png = os.path.join(a.results, "accuracy_cost.png")
    fig.savefig(png, dpi=110)

    # ---- tables --------------------------------------------------------------------------------
    print("| scheme | n | h | err I | err U_w | err ell (product fit) | err ell (exact fit) | Newton it "
          "| t cold median [ms] | t cold min [ms] | reps | t warm re-solve [ms] | sweep step [ms] (it) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, rows in schemes.items():
        for r in rows:
            print(f"| {name} | {r['n']} | {float(r['h']):.3g} | {float(r['err_I']):.2e} | {float(r['err_Uw']):.2e} "
                  f"| {float(r['err_ell']):.2e} | {float(r['err_ell_exact']):.2e} | {r['newton_iterations']} "
                  f"| {1e3 * float(r['t_cold_median_s']):.3f} | {1e3 * float(r['t_cold_min_s']):.3f} | {r['repeats']} "
                  f"| {1e3 * float(r['t_warm_median_s']):.3f} | {1e3 * float(r['t_sweep_step_median_s']):.3f} "
                  f"({r['sweep_iterations']}) |")
    print()
    print("| mesh0 | tol | nodes | niter | err I | err U_w | err ell | t median [ms] | t min [ms] | reps | fun/jac calls |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in sorted(bvp, key=lambda x: (int(x["initial_nodes"]), -float(x["tol"]))):
        print(f"| {r['initial_nodes']} | {float(r['tol']):.0e} | {r['nodes']} | {r['niter']} | {float(r['err_I']):.2e} "
              f"| {float(r['err_Uw']):.2e} | {float(r['err_ell']):.2e} | {1e3 * float(r['t_median_s']):.2f} "
              f"| {1e3 * float(r['t_min_s']):.2f} | {r['repeats']} | {r['fun_calls']}/{r['jac_calls']} |")
    print()

    # ---- speed-ups ---------------------------------------------------------------------------
    compact = [name for name in ("compact4", "compact6") if name in schemes]
    for name in compact:
        for stat, nl_col, bvp_col in (("median wall", "t_cold_median_s", "t_median_s"),
                                      ("min wall", "t_cold_min_s", "t_min_s"),
                                      ("median CPU", "t_cold_cpu_median_s", "t_cpu_median_s")):
            v = []
            for r in bvp:
                for bkey, _, nkey in QUANTITIES:
                    pts = [(float(x[nl_col]), float(x[nkey])) for x in schemes[name]]
                    t_n, _ = time_to_accuracy(pts, float(r[bkey]))
                    if t_n == t_n:
                        v.append(float(r[bvp_col]) / t_n)
            if v:
                print(f"{name} speed-up from {stat} times, all quantities and solve_bvp runs: min {min(v):.1f}, "
                      f"median {sorted(v)[len(v) // 2]:.1f}, max {max(v):.1f}")
    out_rows = []
    for r in bvp:
        t_b = float(r["t_median_s"])
        rec = {"initial_nodes": r["initial_nodes"], "tol": r["tol"], "t_bvp_s": t_b}
        for bkey, _, nkey in QUANTITIES:
            e = float(r[bkey])
            rec[bkey] = e
            for name, rows in schemes.items():
                pts = [(float(x["t_cold_median_s"]), float(x[nkey])) for x in rows]
                t_n, lb = time_to_accuracy(pts, e)
                rec[f"{bkey}_{name}_t_s"] = t_n
                rec[f"{bkey}_{name}_speedup"] = t_b / t_n if t_n == t_n else float("nan")
                rec[f"{bkey}_{name}_lower_bound"] = lb
        out_rows.append(rec)
    keys = list(out_rows[0].keys()) if out_rows else []
    with open(os.path.join(a.results, "speedup.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for rec in out_rows:
            w.writerow({k: (f"{v:.4e}" if isinstance(v, float) else v) for k, v in rec.items()})

    def fmt(rec, bkey, name):
        s = rec[f"{bkey}_{name}_speedup"]
        if s != s:
            return "not reached"
        return (">=" if rec[f"{bkey}_{name}_lower_bound"] else "") + f"{s:.1f}"

    order = [name for name in ("compact6", "compact4", "second_order") if name in schemes]
    tag = " / ".join({"compact6": "c6", "compact4": "c4", "second_order": "2nd"}[x] for x in order)
    print(f"| solve_bvp mesh0 | tol | t_bvp [ms] | err I | speed-up I ({tag}) | err U_w | speed-up U_w ({tag}) "
          f"| err ell | speed-up ell ({tag}) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for rec in sorted(out_rows, key=lambda x: (int(x["initial_nodes"]), -float(x["tol"]))):
        cells = [rec["initial_nodes"], f"{float(rec['tol']):.0e}", f"{1e3 * rec['t_bvp_s']:.2f}"]
        for bkey, _, _ in QUANTITIES:
            cells += [f"{rec[bkey]:.2e}", " / ".join(fmt(rec, bkey, x) for x in order)]
        print("| " + " | ".join(cells) + " |")
    for bkey, _, _ in QUANTITIES:
        for name in schemes:
            v = [rec[f"{bkey}_{name}_speedup"] for rec in out_rows if rec[f"{bkey}_{name}_speedup"] == rec[f"{bkey}_{name}_speedup"]]
            if v:
                print(f"{bkey:7s} {name:12s}: speed-up min {min(v):.1f}, median {sorted(v)[len(v) // 2]:.1f}, "
                      f"max {max(v):.1f} over {len(v)} solve_bvp runs")
    # solve_bvp's Pareto front per quantity (runs that no other run beats in both error and time):
    # the speed-up against solve_bvp at its best, at each accuracy level it reaches.
    print()
    print("Against solve_bvp's Pareto front (runs not beaten in both error and time by another run):")
    head = "".join(f" {name} time to that error [ms] | speed-up |" for name in compact)
    print(f"| quantity | solve_bvp run (mesh0, tol) | error | t_bvp [ms] |{head}")
    print("| --- | --- | --- | --- |" + " --- | --- |" * len(compact))
    summary = {}
    for bkey, _, nkey in QUANTITIES:
        pts = [(float(r[bkey]), float(r["t_median_s"]), r) for r in bvp]
        front = [p for p in pts if not any(q[0] <= p[0] and q[1] < p[1] or q[0] < p[0] and q[1] <= p[1] for q in pts)]
        curves = {name: [(float(x["t_cold_median_s"]), float(x[nkey])) for x in schemes[name]] for name in compact}
        for e, t_b, r in sorted(front, key=lambda p: -p[0]):
            cells = ""
            for name in compact:
                t_n, lb = time_to_accuracy(curves[name], e)
                cells += f" {1e3 * t_n:.3f} | {'>=' if lb else ''}{t_b / t_n:.1f} |"
                summary.setdefault((bkey, name), []).append((t_b / t_n, e, r))
            print(f"| {bkey} | {r['initial_nodes']}, {float(r['tol']):.0e} | {e:.2e} | {1e3 * t_b:.2f} |{cells}")
    print()
    print("Front summary (median wall times): speed-up range and the points below 20x")
    for (bkey, name), v in summary.items():
        lo = [(f"{x:.1f}x" if x == x else "not reached") + f" at {e:.1e} ({r['initial_nodes']}, {float(r['tol']):.0e})"
              for x, e, r in v if not x >= 20]
        ok = [x for x, _, _ in v if x == x]
        print(f"  {bkey:7s} {name:9s}: {min(ok):.1f}-{max(ok):.1f}x over {len(v)} "
              f"front points; below 20x: {len(lo)}" + (": " + ", ".join(lo) if lo else ""))
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
