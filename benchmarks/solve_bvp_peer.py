#!/usr/bin/python3
"""The paper's shear cell solved with scipy.integrate.solve_bvp: the peer of bench_accuracy_cost.

Problem (docs/physics.md#non-local-law, #pressure-profile; d = rho = 1): nu I'' = I (1 - mu_a(z)/mu(I)) on z in [-L, L], L = H/2 + Delta,
mu_a = tau/P(z), tau = Y_b mu_c P_b, P(z) = P_w + (P_b - P_w) F(z)/F(0) with
F(z) = Phi(z+z_c) - Phi(z_c-L) - Phi(z-z_c) + Phi(-L-z_c), z_c = (H+Delta)/2, and
I = I_loc(Y(z)) at both walls. Power law mu(I) = mu_c + b I^alpha.

Formulation given to solve_bvp (the best we found for it, the same variable nlrheo uses):
s = ln I, first-order system y = (s, s', u)
    s'  = p
    p'  = (1 - mu_a(z)/mu(e^s))/nu - p^2
    u'  = sqrt(P(z)) e^s          (gamma_dot = I sqrt(P/rho)/d; u(-L) = 0, U_w = u(L)/2)
with the analytic Jacobian (fun_jac) and boundary Jacobian (bc_jac), vectorised, P(z) and
mu_a(z) memoised for the mesh solve_bvp evaluates (it calls fun repeatedly on the same x).
Carrying u in the system gives solve_bvp's own collocation accuracy for U_w and the profile.
Initial mesh: uniform, --initial-nodes points (default 101). Initial guess: the one nlrheo uses
(ln I_loc where Y > 1 and at the walls, continued into the creeping bulk with the local decay rate
sqrt((1 - Y)/nu), both walls combined as ln(e^fwd + e^bwd)), p from np.gradient, u by trapezoid.

Errors against the reference written by bench_accuracy_cost (compact4 on a much finer grid):
  err_I    max |I(z)/I_ref(z) - 1| at the reference profile's nodes (solve_bvp's C1 cubic
           interpolant sol.sol evaluated there: the continuous solution it returns)
  err_Uw   |U_w/U_w,ref - 1|
  err_ell  |ell/ell_ref - 1|, the paper's sinh fit of u (sol.sol) on the same nodes as the reference
           fit (all nodes of the reference grid), ell_ref = the reference's machine-precision fit. The fit here is an independent implementation of the
           same least-squares problem as calibration::fit_sinh_profile (u(+-H/2) at nodes, fixed;
           gamma_dot_inf eliminated in closed form; stationarity in c = H/(2 ell) solved by brentq
           to ~1e-15); it is checked against the C++ fit of the reference on identical data.
Time: median wall time of repeated solve_bvp calls (guess construction excluded); also the median
process CPU time (run with OPENBLAS_NUM_THREADS=1 etc., as run_accuracy_cost.sh does, so that it
counts one thread, like nlrheo's).

Usage: solve_bvp_peer.py [--results DIR] [--quick] [--tols 1e-4,...] [--initial-nodes N] [--budget S]
"""
import argparse
import csv
import json
import math
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import ndtr

HERE = os.path.dirname(os.path.abspath(__file__))


def read_scene(path):
    """The few keys of the shear-cell TOML this peer needs (power law only)."""
    try:
        import tomllib  # Python >= 3.11
        with open(path, "rb") as f:
            t = tomllib.load(f)
    except ImportError:
        t = {}
        sec = None
        with open(path) as f:
            for line in f:
                line = line.split("#", 1)[0].strip()
                if not line:
                    continue
                if line.startswith("["):
                    sec = line.strip("[]").strip()
                    t.setdefault(sec, {})
                    continue
                k, v = (x.strip() for x in line.split("=", 1))
                t[sec][k] = v.strip('"') if v.startswith('"') else float(v)
    rh, cell = t["rheology"], t["cell"]
    if rh["law"] != "power":
        sys.exit("solve_bvp_peer.py: only the power law is implemented")
    for side in ("bottom", "top"):
        b = t.get("boundary", {}).get(side) if "boundary" in t else t.get("boundary." + side)
        if b is None or b.get("type") != "local":
            sys.exit("solve_bvp_peer.py: only 'local' walls are implemented")
    return dict(mu_c=float(rh["mu_c"]), b=float(rh["b"]), alpha=float(rh["alpha"]), nu=float(rh["nu"]),
                H=float(cell["H"]), Delta=float(cell["Delta"]), Y_b=float(cell["Y_b"]),
                P_b=float(cell["P_b"]), P_w=float(cell["P_w"]))


class Cell:
    def __init__(self, p):
        self.__dict__.update(p)
        self.L = self.H / 2 + self.Delta
        self.zc = (self.H + self.Delta) / 2
        self.tau = self.Y_b * self.mu_c * self.P_b
        self.F0 = self._F(0.0)
        self._memo_x = None

    def _F(self, z):
        zc, L = self.zc, self.L
        return ndtr(z + zc) - ndtr(zc - L) - ndtr(z - zc) + ndtr(-L - zc)

    def pressure(self, z):
        return self.P_w + (self.P_b - self.P_w) * self._F(z) / self.F0

    def fields(self, x):
        """(mu_a, sqrt P) at x, memoised on the last x (solve_bvp re-evaluates the same mesh)."""
        if self._memo_x is not None and x.shape == self._memo_x.shape and np.array_equal(x, self._memo_x):
            return self._memo
        P = self.pressure(x)
        self._memo_x = x.copy()
        self._memo = (self.tau / P, np.sqrt(P))
        return self._memo

    def I_loc(self, mu):
        return ((mu - self.mu_c) / self.b) ** (1 / self.alpha)

    def s_wall(self):
        return math.log(self.I_loc(self.tau / self.P_w))

    # ---- the first-order system and its Jacobians -----------------------------------------
    def fun(self, x, y):
        mu_a, sqP = self.fields(x)
        s, p = y[0], y[1]
        Ia = np.exp(self.alpha * s)
        mu = self.mu_c + self.b * Ia
        es = Ia if self.alpha == 1 else np.exp(s)
        return np.vstack((p, (1 - mu_a / mu) / self.nu - p * p, sqP * es))

    def fun_jac(self, x, y):
        mu_a, sqP = self.fields(x)
        s, p = y[0], y[1]
        Ia = np.exp(self.alpha * s)
        mu = self.mu_c + self.b * Ia
        es = Ia if self.alpha == 1 else np.exp(s)
        m = x.size
        J = np.zeros((3, 3, m))
        J[0, 1] = 1.0
        J[1, 0] = mu_a * self.alpha * self.b * Ia / (mu * mu) / self.nu  # bounded: I dmu/dI = alpha b I^alpha
        J[1, 1] = -2 * p
        J[2, 0] = sqP * es
        return J

    def bc(self, ya, yb):
        sw = self.s_wall()
        return np.array([ya[0] - sw, yb[0] - sw, ya[2]])

    @staticmethod
    def bc_jac(ya, yb):
        A = np.zeros((3, 3))
        B = np.zeros((3, 3))
        A[0, 0] = 1
        A[2, 2] = 1
        B[1, 0] = 1
        return A, B

    def initial_guess(self, x):
        Y = self.tau / self.pressure(x) / self.mu_c
        seed = np.full(x.size, -np.inf)
        flow = Y > 1
        seed[flow] = np.log(self.I_loc(Y[flow] * self.mu_c))
        seed[0] = seed[-1] = self.s_wall()
        dec = np.sqrt(np.maximum(1 - Y, 0) / self.nu)
        fwd = seed.copy()
        bwd = seed.copy()
        for i in range(1, x.size):
            fwd[i] = max(seed[i], fwd[i - 1] - (x[i] - x[i - 1]) * dec[i])
        for i in range(x.size - 2, -1, -1):
            bwd[i] = max(seed[i], bwd[i + 1] - (x[i + 1] - x[i]) * dec[i])
        s = np.logaddexp(fwd, bwd)
        p = np.gradient(s, x)
        g = np.sqrt(self.pressure(x)) * np.exp(s)
        u = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(x))))
        return np.vstack((s, p, u))


# ---- the sinh fit (same least-squares problem as calibration::fit_sinh_profile) --------------
def sinh_fit_ell(z, u, H):
    """ell of u(z) = u_c + gd z + (u_e - gd H/2) sinh(z/ell)/sinh(H/(2 ell)) on |z| <= H/2.

    u(+-H/2) must be nodes (they are, on every grid used here). Unweighted. gd is eliminated in
    closed form at fixed ell; the stationarity condition d chi2/dc = 0 in c = H/(2 ell) is
    solved with brentq after a log scan (the C++ fit scans ln ell on the same kind of range).
    """
    h = H / 2
    tol = 1e-9 * (z[1] - z[0])
    ip = np.flatnonzero(np.abs(z - h) < tol)
    im = np.flatnonzero(np.abs(z + h) < tol)
    if ip.size != 1 or im.size != 1:
        raise ValueError("+-H/2 must be nodes")
    u_plus, u_minus = u[ip[0]], u[im[0]]
    u_c, u_e = 0.5 * (u_plus + u_minus), 0.5 * (u_plus - u_minus)
    sel = np.abs(z) <= h + tol
    zeta = np.clip(z[sel] / h, -1, 1)
    U = max(abs(u_e), np.max(np.abs(u[sel] - u_c)))
    v = (u[sel] - u_c) / U
    ve = u_e / U

    def parts(c):
        S = np.sinh(zeta * c) / np.sinh(c)
        dS = zeta * np.cosh(zeta * c) / np.sinh(c) - S / np.tanh(c)
        x, y = zeta - S, v - ve * S
        xx, xy, yy = x @ x, x @ y, y @ y
        dx, dy = -dS, -ve * dS
        dxx, dxy, dyy = 2 * (x @ dx), x @ dy + dx @ y, 2 * (y @ dy)
        chi2 = yy - xy * xy / xx
        dchi2 = dyy - 2 * xy * dxy / xx + xy * xy * dxx / (xx * xx)
        return chi2, dchi2

    cs = np.exp(np.linspace(np.log(1e-2), np.log(5e2), 120))  # ell in [H/1000, 50 H] (sinh overflows past ~700)
    vals = [parts(c) for c in cs]
    k = int(np.argmin([a for a, _ in vals]))
    lo, hi = max(k - 1, 0), min(k + 1, len(cs) - 1)
    c = brentq(lambda c: parts(c)[1], cs[lo], cs[hi], xtol=1e-16, rtol=1e-15, maxiter=200)
    return h / c


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--results", default=os.path.join(HERE, "results"))
    ap.add_argument("--scene", default=os.path.join(HERE, "..", "data", "scenes", "shear_cell_frictional.toml"))
    ap.add_argument("--tols", default="1e-4,1e-5,1e-6,1e-7,1e-8,1e-9,1e-10")
    ap.add_argument("--initial-nodes", default="26,51,101,201",
                    help="comma-separated sizes of the uniform initial mesh; each is run at every tol")
    ap.add_argument("--max-nodes", type=int, default=1_000_000)
    ap.add_argument("--budget", type=float, default=2.0, help="seconds of repeats per tolerance")
    ap.add_argument("--quick", action="store_true", help="tol 1e-4..1e-8, smaller budget")
    a = ap.parse_args()
    if a.quick:
        a.tols = "1e-4,1e-6,1e-8"
        a.budget = min(a.budget, 0.5)
        a.initial_nodes = "51"
    tols = [float(t) for t in a.tols.split(",")]

    cell = Cell(read_scene(a.scene))
    with open(os.path.join(a.results, "accuracy_reference.json")) as f:
        ref = json.load(f)
    prof = np.loadtxt(os.path.join(a.results, "accuracy_reference_profile.csv"), delimiter=",", skiprows=1)
    z_ref, s_ref, u_ref = prof[:, 0], prof[:, 1], prof[:, 2]
    # ell_ref: the machine-precision fit of the reference on all its nodes (bench_accuracy_cost's
    # exact_sinh_ell: the same least squares as the product fit, which stops ~1e-10 short).
    U_ref, ell_ref = ref["wall_velocity"], ref["ell_exact"]
    if abs(ref["L"] - cell.L) > 1e-12 or abs(ref["H"] - cell.H) > 1e-12:
        sys.exit("solve_bvp_peer.py: reference was computed for another cell")

    # The fit here must reproduce the C++ machine-precision fit on the identical data.
    ell_check = sinh_fit_ell(z_ref, u_ref, cell.H)
    ell_cpp = ref["ell_exact_on_profile_nodes"]
    fit_agreement = abs(ell_check / ell_cpp - 1)
    print(f"sinh fit check: python {ell_check:.15g} vs C++ {ell_cpp:.15g} on the same {z_ref.size} nodes: "
          f"relative difference {fit_agreement:.2e} (product fit calibration::fit_sinh_profile: "
          f"{abs(ref['ell'] / ell_ref - 1):.2e})")

    # The reference grid (as build_stress_field makes it: z from both ends, z = 0 exact): the
    # reference ell is the fit on all of its nodes, so solve_bvp's u is fitted there too.
    n_full = int(ref["n"])
    i = np.arange(n_full)
    hf = 2 * cell.L / (n_full - 1)
    z_full = np.where(i <= (n_full - 1) // 2, -cell.L + i * hf, cell.L - (n_full - 1 - i) * hf)
    z_full[(n_full - 1) // 2] = 0.0

    counter = {"fun": 0, "jac": 0}

    def fun(x, y):
        counter["fun"] += 1
        return cell.fun(x, y)

    def fun_jac(x, y):
        counter["jac"] += 1
        return cell.fun_jac(x, y)

    def run(tol, x0, y0):
        return solve_bvp(fun, cell.bc, x0, y0, fun_jac=fun_jac, bc_jac=cell.bc_jac, tol=tol,
                         max_nodes=a.max_nodes)

    rows = []
    for m0 in [int(v) for v in a.initial_nodes.split(",")]:
        x0 = np.linspace(-cell.L, cell.L, m0)
        y0 = cell.initial_guess(x0)
        for tol in tols:
            cell._memo_x = None
            counter.update(fun=0, jac=0)
            t0 = time.perf_counter()
            sol = run(tol, x0, y0)  # also the warm-up
            first = time.perf_counter() - t0
            calls = dict(counter)
            times, cpu = [], []
            spent = 0.0
            while len(times) < 3 or (spent < a.budget and len(times) < 51):
                cell._memo_x = None
                c0 = time.process_time()
                t0 = time.perf_counter()
                run(tol, x0, y0)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
                spent += times[-1]
            row = dict(initial_nodes=m0, tol=tol, status=sol.status, nodes=sol.x.size, niter=sol.niter,
                       max_rms_residual=float(np.max(sol.rms_residuals)) if sol.rms_residuals.size else float("nan"),
                       fun_calls=calls["fun"], jac_calls=calls["jac"],
                       t_median_s=float(np.median(times)), t_min_s=float(np.min(times)), t_first_s=first,
                       t_cpu_median_s=float(np.median(cpu)),
                       repeats=len(times))
            if sol.status == 0:
                Y = sol.sol(z_ref)
                U_w = 0.5 * sol.y[2, -1]
                row.update(err_I=float(np.max(np.abs(np.expm1(Y[0] - s_ref)))),
                           err_Uw=abs(U_w / U_ref - 1), U_w=U_w)
                ell = sinh_fit_ell(z_full, sol.sol(z_full)[2] - U_w, cell.H)
                row.update(err_ell=abs(ell / ell_ref - 1), ell=ell)
            else:
                row.update(err_I=float("nan"), err_Uw=float("nan"), err_ell=float("nan"), U_w=float("nan"),
                           ell=float("nan"))
            print(f"m0 {m0:4d} tol {tol:7.0e}: status {sol.status} nodes {sol.x.size:6d} niter {sol.niter:2d} "
                  f"t {row['t_median_s']:.3e} s ({row['repeats']} reps)  err_I {row['err_I']:.3e} "
                  f"err_Uw {row['err_Uw']:.3e} err_ell {row['err_ell']:.3e}  fun {calls['fun']} jac {calls['jac']}",
                  flush=True)
            rows.append(row)

    keys = ["initial_nodes", "tol", "status", "nodes", "niter", "err_I", "err_Uw", "err_ell", "U_w", "ell",
            "t_median_s", "t_min_s", "t_cpu_median_s", "t_first_s", "repeats", "fun_calls", "jac_calls", "max_rms_residual"]
    out = os.path.join(a.results, "solve_bvp.csv")
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys + ["fit_check"])
        for r in rows:
            w.writerow([f"{r[k]:.6e}" if isinstance(r[k], float) else r[k] for k in keys]
                       + [f"{fit_agreement:.2e}"])
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
