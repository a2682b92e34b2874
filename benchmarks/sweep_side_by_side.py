#!/usr/bin/python3
"""The issue-19 sweep side by side: `nlrheo sweep` (whole process, --no-plot) against the
solve_bvp continuation loop (sweep_bvp_peer.py, whole process), with the accuracy of each in I(z)
and in the fitted length ell at the check values of Y_b, against `nlrheo solve` on a fine grid
(compact6, n = --ref-n; its nodes include every node of the grids compared).

  err_I    max |I/I_ref - 1| over the nodes of [-L, L] (nlrheo: its grid nodes; solve_bvp: its
           interpolant sol.sol at --check-nodes uniform nodes), worst over the check values
  err_ell  |ell/ell_ref - 1|, worst over the check values (ell from u sampled every d/4 on
           |z| <= H/2: nlrheo's analysis; solve_bvp_peer's independent fit for solve_bvp)

Usage: sweep_side_by_side.py NLRHEO_BINARY [--ns 201,301,1001,2201] [--tol 1e-5] [--repeats 3]
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE = os.path.join(HERE, "..", "data", "scenes", "shear_cell_frictional.toml")
CHECKS = [0.5, 0.8, 0.95, 1.05, 1.4, 2.0]


def run(cmd):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def profile_I(path):
    with open(path) as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    return [float(r["I"]) for r in rows]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("nlrheo")
    ap.add_argument("--ns", default="201,301,1001,2201")
    ap.add_argument("--tol", type=float, default=1e-5)
    ap.add_argument("--ref-n", type=int, default=66001)  # 66000 = 330*200 = 220*300 = 66*1000 = 30*2200
    ap.add_argument("--check-nodes", type=int, default=2201)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    for m in [int(s) for s in a.ns.split(",")] + [a.check_nodes]:
        if (a.ref_n - 1) % (m - 1):
            sys.exit(f"--ref-n {a.ref_n}: its nodes must include those of n = {m} ((ref_n - 1) % (n - 1) == 0)")
    tmp = tempfile.mkdtemp(prefix="nlrheo-side-by-side-")
    common = ["--set", "cell.P_w=0.25"]
    # Reference profiles and lengths.
    ref = {}
    for v in CHECKS:
        out = os.path.join(tmp, f"ref-{v}")
        subprocess.run([a.nlrheo, "solve", SCENE, *common, "--set", f"cell.Y_b={v!r}", "--set",
                        f"grid.n={a.ref_n}", "--set", "solver.scheme=compact6", "--no-plot", "-o", out],
                       check=True, stdout=subprocess.DEVNULL)
        with open(os.path.join(out, "summary.json")) as f:
            ref[v] = (profile_I(os.path.join(out, "profile.csv")), json.load(f)["fit"]["ell"])
    sweep = ["--param", "cell.Y_b", "--from", "0.5", "--to", "2", "--steps", "301", "--no-plot", "-q"]
    print(f"| method | whole process, best of {a.repeats} (s) | err_I | err_ell |")
    print("| --- | --- | --- | --- |")
    for n in [int(s) for s in a.ns.split(",")]:
        out = os.path.join(tmp, f"sweep-{n}")
        t = min(run([a.nlrheo, "sweep", SCENE, *common, "--set", f"grid.n={n}", *sweep, "-o", out])
                for _ in range(a.repeats))
        with open(os.path.join(out, "sweep.csv")) as f:
            rows = {round(float(r["cell.Y_b"]), 12): r for r in csv.DictReader(f)}
        err_I = err_ell = 0.0
        for v in CHECKS:
            I_ref, ell_ref = ref[v]
            step = (len(I_ref) - 1) // (n - 1)
            # The sweep's own profile at v: one solve at n (the sweep's row is continuation's
            # solution of the same discrete problem; Newton converges it to 1e-10, far below err_I).
            pout = os.path.join(tmp, f"p-{n}-{v}")
            subprocess.run([a.nlrheo, "solve", SCENE, *common, "--set", f"cell.Y_b={v!r}", "--set",
                            f"grid.n={n}", "--no-plot", "-o", pout], check=True, stdout=subprocess.DEVNULL)
            I = profile_I(os.path.join(pout, "profile.csv"))
            err_I = max(err_I, max(abs(I[k] / I_ref[k * step] - 1) for k in range(n)))
            err_ell = max(err_ell, abs(float(rows[round(v, 12)]["ell_fit"]) / ell_ref - 1))
        print(f"| nlrheo sweep, compact4, n = {n} | {t:.3f} | {err_I:.1e} | {err_ell:.1e} |")
    out = os.path.join(tmp, "bvp.csv")
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    times = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, os.path.join(HERE, "sweep_bvp_peer.py"), "--tol", str(a.tol),
                            "--check", ",".join(map(str, CHECKS)), "--check-nodes", str(a.check_nodes),
                            "--out", out], check=True, env=env, capture_output=True, text=True)
        times.append(time.perf_counter() - t0)
    err_I = err_ell = 0.0
    with open(out) as f:
        for line in list(f)[1:]:
            parts = line.split(",")
            v, ell, I = float(parts[0]), float(parts[1]), [float(x) for x in parts[2:]]
            key = min(CHECKS, key=lambda c: abs(c - v))
            I_ref, ell_ref = ref[key]
            step = (len(I_ref) - 1) // (len(I) - 1)
            err_I = max(err_I, max(abs(I[k] / I_ref[k * step] - 1) for k in range(len(I))))
            err_ell = max(err_ell, abs(ell / ell_ref - 1))
    print(f"| solve_bvp loop, tol {a.tol:g} (its own print: {r.stdout.strip()}) | {min(times):.3f} | "
          f"{err_I:.1e} | {err_ell:.1e} |")


if __name__ == "__main__":
    main()
