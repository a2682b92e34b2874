#!/usr/bin/python3
"""The issue-19 sweep with scipy.integrate.solve_bvp: the peer of `nlrheo sweep` (bench_sweep).

The paper's frictional cell with local walls (solve_bvp_peer.py's formulation, Jacobians and
initial guess), P_w set by --P_w (0.25: P_b/P_w = 4), Y_b over --steps values from 0.5 to 2, each
solve started from the previous solution (natural continuation, as nlrheo's sweep), tolerance
--tol. Printed: the loop's wall time (solves only, and with the sinh fit of each profile) and,
at the check values, I(z) at --check-nodes uniform nodes of [-L, L] and ell (solve_bvp_peer's
sinh fit of u sampled every d/4 on |z| <= H/2, as nlrheo's analysis samples it) in a CSV that
run_sweep_side_by_side.sh compares with nlrheo's own profiles against a fine reference.

Usage: sweep_bvp_peer.py [--tol 1e-5] [--P_w 0.25] [--steps 301] [--check 0.5,0.9,...] [--out FILE]
"""
import argparse
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_bvp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from solve_bvp_peer import Cell, read_scene, sinh_fit_ell  # noqa: E402


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=os.path.join(here, "..", "data", "scenes", "shear_cell_frictional.toml"))
    ap.add_argument("--tol", type=float, default=1e-5)
    ap.add_argument("--P_w", type=float, default=0.25)
    ap.add_argument("--steps", type=int, default=301)
    ap.add_argument("--initial-nodes", type=int, default=101)
    ap.add_argument("--check", default="0.5,0.8,0.95,1.05,1.4,2")
    ap.add_argument("--check-nodes", type=int, default=2201)
    ap.add_argument("--out", default="")
    a = ap.parse_args()
    p = read_scene(a.scene)
    p["P_w"] = a.P_w
    values = [0.5 + (2.0 - 0.5) * (k / (a.steps - 1)) for k in range(a.steps)]
    checks = [float(c) for c in a.check.split(",")]
    x = y = None
    t_solve = t_fit = 0.0
    failed, nodes = 0, []
    rows = []
    for v in values:
        cell = Cell(dict(p, Y_b=v))
        if x is None:
            x = np.linspace(-cell.L, cell.L, a.initial_nodes)
            y = cell.initial_guess(x)
        t0 = time.perf_counter()
        sol = solve_bvp(cell.fun, cell.bc, x, y, fun_jac=cell.fun_jac, bc_jac=cell.bc_jac, tol=a.tol,
                        max_nodes=1_000_000)
        t1 = time.perf_counter()
        if sol.status != 0:
            failed += 1
        x, y = sol.x, sol.y
        nodes.append(x.size)
        h = cell.H / 2
        zs = -h + 0.25 * np.arange(int(round(cell.H / 0.25)) + 1)
        ell = sinh_fit_ell(zs, sol.sol(zs)[2], cell.H)
        t_fit += time.perf_counter() - t1
        t_solve += t1 - t0
        if any(abs(v - c) < 1e-12 for c in checks):
            zc = np.linspace(-cell.L, cell.L, a.check_nodes)
            rows.append((v, ell, np.exp(sol.sol(zc)[0])))
    print(f"solve_bvp sweep: {a.steps} values of Y_b in [0.5, 2], P_w = {a.P_w}, tol {a.tol:g}: "
          f"{t_solve:.3f} s of solves, {t_fit:.3f} s of sinh fits, {failed} failed, "
          f"nodes {min(nodes)}..{max(nodes)}")
    if a.out:
        with open(a.out, "w") as f:
            f.write("Y_b,ell," + ",".join(f"I{k}" for k in range(a.check_nodes)) + "\n")
            for v, ell, I in rows:
                f.write(f"{v:.17g},{ell:.17g}," + ",".join(f"{i:.17g}" for i in I) + "\n")


if __name__ == "__main__":
    main()
