#!/usr/bin/python3
"""The split-bottom cell's local, rate-independent limit (Unger, Torok, Kertesz & Wolf, PRL 92,
214301, 2004) computed independently of nlrheo, and nlrheo's NGF split-bottom solves approaching it.

Minimal dissipation. In a rate-independent, local material the shear zone of the split-bottom
cell is a thin surface of revolution r(z) from the split point (R_s, 0) to the free surface z = H,
across which the material inside turns rigidly with the disc. Its dissipation rate is
Omega * int mu P r dA with P ~ (H - z) and dA = 2 pi r ds, so the band minimises

    F[r] = int (H - z) r^2 ds,     ds = sqrt(1 + r'(z)^2) dz,     r(0) = R_s, r(H) free.

With r' = tan(theta) the Euler-Lagrange equation is theta' = 2/r + tan(theta)/(H - z). It is
singular at the surface: the only regular solutions meet it vertically, theta(H) = 0 (the natural
boundary condition), with theta ~ -(H - z)/r(H) below it. We shoot from the surface: given
r_band = r(H), integrate downward in arc length (r, depth s = H - z, angle phi = -theta) to
s = H and solve r(s = H) = R_s for r_band with brentq. The problem is scale free: r/R_s depends
only on H/R_s.

Validation (printed): (i) a brute-force minimisation of F discretised on n uniform z intervals
(exact integral of (H - z) r^2 along each straight segment, r_n free, 0 <= r <= 2 R_s so that
a dome on the axis would be found too; L-BFGS-B with the analytic gradient, itself checked
against finite differences) at several n: the difference to the shooting curve must fall as
n^-2; (ii) H -> 0: r_band -> R_s, with the small-H asymptote 1 - r_band/R_s = (H/R_s)^2 / 2
(the EL equation linearised about r = R_s gives theta = -(H - z)/R_s).

nlrheo. NGF split-bottom solves (`nlrheo solve data/scenes/split_bottom.toml --set ...`) at
H/R_s = 0.4 (--h-over-rs), R = 1.5 R_s, Omega = 0.01, cells of d/2 (one check at d/4), moving
towards the local, rate-independent limit: b = 0.9377 -> 0.09 -> 0.009, A = 0.48 -> 0.24 ->
0.12, R_s = 40 -> 80 d. For each converged solve: the band's centre line (for each row of cells
of field.csv, the r where omega/Omega = 1/2, linear interpolation), the surface r_c and W of
summary.json's erf fit, and max over the rows of |r(z) - r_min(z)|/R_s. A solve that does not
converge (exit code 3) is listed as failed with its final residual; one that stalls just above the
tolerance (max |R| < 1e-8 against 1e-10) is rerun once with solver.tolerance = 1e-8 and flagged.

Writes benchmarks/results/split_bottom_minimal_dissipation.png (centre lines against the
minimal-dissipation curve; surface profiles) and split_bottom_minimal_dissipation.csv (the
minimal-dissipation curves r(z)/R_s for several H/R_s). Scratch solves go to a temporary
directory.

Usage: NLRHEO_BINARY=... benchmarks/minimal_dissipation.py [--quick] [--h-over-rs 0.4] [--results DIR]
(--quick: three solves, brute force at n = 25, 50, outputs to a temporary directory.)
"""
import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np

from binary_runs import binary_id, run_binary
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
SCENE = os.path.join(HERE, "..", "data", "scenes", "split_bottom.toml")
RESULTS = os.path.join(HERE, "results")
BINARY = os.environ.get("NLRHEO_BINARY", "/work/main/build/src/cli/nlrheo")

# ---------------------------------------------------------------------------------------------
# Minimal dissipation, units R_s = 1.


def _rhs(_, y):
    """(r, s, phi) along arc length; s = H - z the depth, phi the angle from the vertical."""
    r, s, phi = y
    return [np.sin(phi), np.cos(phi), 2 * np.cos(phi) / r - np.sin(phi) / s]


def shoot(r_band, h, dense=False):
    """Integrates the regular solution from (r_band, z = h) down to the bottom z = 0."""
    s0 = 1e-6 * h  # start just below the surface on the series r = r_b + s^2/(2 r_b), phi = s/r_b
    y0 = [r_band + s0 ** 2 / (2 * r_band), s0, s0 / r_band]

    def bottom(_, y):
        return y[1] - h

    bottom.terminal, bottom.direction = True, 1
    return solve_ivp(_rhs, [0, 10 * h + 10], y0, method="DOP853", events=bottom,
                     rtol=1e-12, atol=1e-14, dense_output=dense)


def _miss(r_band, h):
    sol = shoot(r_band, h)
    return sol.y_events[0][0][0] - 1 if sol.status == 1 else np.nan


def band(h):
    """r_band/R_s at H/R_s = h: the largest root of r(0; r_band) = R_s (scanning down from R_s)."""
    grid = np.linspace(1, 0.01, 100)
    prev = _miss(grid[0], h)
    for a, b in zip(grid[:-1], grid[1:]):
        m = _miss(b, h)
        if np.isfinite(m) and np.isfinite(prev) and np.sign(m) != np.sign(prev):
            return brentq(_miss, b, a, args=(h,), xtol=1e-14, rtol=1e-14)
        prev = m
    raise RuntimeError(f"no band reaching the surface found at H/R_s = {h}")


def curve(h, n=400):
    """The minimal-dissipation curve at H/R_s = h: (z, r) from the bottom up, and r_band."""
    rb = band(h)
    sol = shoot(rb, h, dense=True)
    t = np.linspace(0, sol.t_events[0][0], n)
    r, s, _ = sol.sol(t)
    t[0] = 0
    r[0], s[0] = rb, 0.0
    return (h - s)[::-1], r[::-1], rb


def r_of_z(zc, rc, z):
    """The curve at heights z (it is a graph r(z) for the H/R_s used here)."""
    return np.interp(z, zc, rc)


def functional(r, h):
    """Discretised F on uniform z nodes (r[0] at z = 0) and its gradient: each straight segment's
    integral of (H - z) r^2 ds by Simpson's rule, exact for the cubic integrand."""
    n = len(r) - 1
    z = np.linspace(0, h, n + 1)
    dz = h / n
    r0, r1 = r[:-1], r[1:]
    w0, w1 = h - z[:-1], h - z[1:]
    wm, rm = 0.5 * (w0 + w1), 0.5 * (r0 + r1)
    L = np.sqrt(dz ** 2 + (r1 - r0) ** 2)
    S = (w0 * r0 ** 2 + 4 * wm * rm ** 2 + w1 * r1 ** 2) / 6
    g = np.zeros(n + 1)
    g[:-1] += L * (2 * w0 * r0 + 4 * wm * rm) / 6 - S * (r1 - r0) / L
    g[1:] += L * (2 * w1 * r1 + 4 * wm * rm) / 6 + S * (r1 - r0) / L
    return np.sum(L * S), g


def brute_force(h, n):
    def f(x):
        F, g = functional(np.concatenate([[1.0], x]), h)
        return F, g[1:]

    res = minimize(f, np.ones(n), jac=True, method="L-BFGS-B", bounds=[(0, 2)] * n,
                   options=dict(maxiter=200000, maxfun=400000, ftol=1e-16, gtol=1e-13, maxcor=50))
    return np.concatenate([[1.0], res.x]), res


def validate(h, ns):
    print(f"## Minimal dissipation at H/R_s = {h}: validation\n")
    rng = np.random.default_rng(1)
    r = 1 - 0.1 * rng.random(21)
    F, g = functional(r, h)
    fd = np.array([(functional(r + 1e-7 * e, h)[0] - functional(r - 1e-7 * e, h)[0]) / 2e-7
                   for e in np.eye(len(r))])
    print(f"gradient of the discretised F against central differences: max rel. error "
          f"{np.max(np.abs(fd - g)) / np.max(np.abs(g)):.1e}\n")
    zc, rc, rb = curve(h, 4000)
    F_shoot = functional(r_of_z(zc, rc, np.linspace(0, h, 4001)), h)[0]
    print(f"shooting: r_band/R_s = {rb:.10f}; F of the shooting curve (sampled, n = 4000) = {F_shoot:.10f}\n")
    print("| n (z intervals) | r_band/R_s brute force | minus shooting | max_z abs(r_bf - r_shoot)/R_s | "
          "F brute force | L-BFGS-B iterations | min r/R_s |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    errs = []
    for n in ns:
        r, res = brute_force(h, n)
        z = np.linspace(0, h, n + 1)
        err = np.max(np.abs(r - r_of_z(zc, rc, z)))
        errs.append(err)
        print(f"| {n} | {r[-1]:.8f} | {r[-1] - rb:+.2e} | {err:.2e} | {res.fun:.10f} | {res.nit} | {r.min():.4f} |")
    orders = [np.log(errs[k] / errs[k + 1]) / np.log(ns[k + 1] / ns[k]) for k in range(len(ns) - 1)]
    print(f"\nobserved order of the brute-force difference: {', '.join(f'{o:.2f}' for o in orders)} "
          f"(2 expected); no node on the axis (min r > 0): no dome below the surface\n")
    print("H -> 0:\n")
    print("| H/R_s | 1 - r_band/R_s | (H/R_s)^2/2 | ratio |")
    print("| --- | --- | --- | --- |")
    for hh in [1e-3, 1e-2, 0.05]:
        rb0 = band(hh)
        print(f"| {hh:g} | {1 - rb0:.4e} | {hh ** 2 / 2:.4e} | {(1 - rb0) / (hh ** 2 / 2):.5f} |")
    return orders


def band_table(hs):
    print("\n## Minimal dissipation: surface position r_band(H)\n")
    print("| H/R_s | r_band/R_s | (R_s - r_band)/R_s | Fenistein & van Hecke (H/R_s)^2.5 |")
    print("| --- | --- | --- | --- |")
    rows = []
    for h in hs:
        zc, rc, rb = curve(h)
        rows.append((h, zc, rc))
        print(f"| {h:.2f} | {rb:.5f} | {1 - rb:.5f} | {h ** 2.5:.5f} |")
    return rows


# ---------------------------------------------------------------------------------------------
# nlrheo.


def solve(tmp, tag, R_s, b, A, cells_per_d, h_over_rs, tolerance=None):
    R, H = 1.5 * R_s, h_over_rs * R_s
    n_r, n_z = int(round(R * cells_per_d)), int(round(H * cells_per_d))
    out = os.path.join(tmp, tag)
    sets = {"split_bottom.R_s": R_s, "split_bottom.R": R, "split_bottom.H": H,
            "split_bottom.Omega": 0.01, "rheology.model": "ngf", "rheology.A": A,
            "rheology.mu_s": 0.3819, "rheology.b": b, "grid.n_r": n_r, "grid.n_z": n_z}
    if tolerance:
        sets["solver.tolerance"] = tolerance
    cmd = [BINARY, "solve", SCENE, "-o", out, "--no-plot"]
    for k, v in sets.items():
        cmd += ["--set", f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}"]
    t0 = time.perf_counter()
    p = run_binary(cmd)
    wall = time.perf_counter() - t0
    res = dict(tag=tag, R_s=R_s, b=b, A=A, H=H, n_r=n_r, n_z=n_z, h=1 / cells_per_d, rc=p.returncode,
               wall=wall, note="")
    summ = os.path.join(out, "summary.json")
    if os.path.exists(summ):
        with open(summ) as f:
            res["summary"] = json.load(f)
    if p.returncode != 0:
        res["error"] = (p.stderr.strip() or p.stdout.strip()).splitlines()[-1] if (p.stderr or p.stdout) else "?"
        return res
    d = np.genfromtxt(os.path.join(out, "field.csv"), delimiter=",", names=True)
    res["r"] = d["r"].reshape(n_z, n_r)[0]
    res["z"] = d["z"].reshape(n_z, n_r)[:, 0]
    res["f"] = (d["omega"] / 0.01).reshape(n_z, n_r)
    s = np.genfromtxt(os.path.join(out, "surface.csv"), delimiter=",", names=True)
    res["surface"] = (s["r"], s["omega_over_Omega"])
    return res


def centre_line(r, f):
    """For each row, the r where f = omega/Omega first falls below 1/2 (linear interpolation)."""
    out = np.full(f.shape[0], np.nan)
    for j, row in enumerate(f):
        below = np.nonzero(row < 0.5)[0]
        if len(below) == 0 or below[0] == 0:
            continue
        i = below[0]
        out[j] = r[i - 1] + (0.5 - row[i - 1]) * (r[i] - r[i - 1]) / (row[i] - row[i - 1])
    return out


def run_with_retry(tmp, tag, *args):
    res = solve(tmp, tag, *args)
    if res["rc"] == 3 and "summary" in res:
        norm = res["summary"]["solver"].get("residual_norm", np.inf)
        if norm < 1e-8:
            first = res
            res = solve(tmp, tag + "-tol", *args, tolerance=1e-8)
            res["wall"] += first["wall"]
            res["note"] = (f"stalled at max|R| = {norm:.1e} > 1e-10; rerun with tolerance 1e-8: "
                           + ("converged" if res["rc"] == 0 else "failed again"))
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer solves and brute-force resolutions")
    ap.add_argument("--h-over-rs", type=float, default=0.4)
    ap.add_argument("--results", help="where the PNG and CSV go (default benchmarks/results; "
                    "with --quick a new temporary directory, so that smoke tests leave the results alone)")
    a = ap.parse_args()
    results = a.results or (tempfile.mkdtemp(prefix="nlrheo-mindiss-quick-") if a.quick else RESULTS)
    t_start = time.perf_counter()
    bin_start = binary_id(BINARY)
    h = a.h_over_rs

    # Minimal dissipation.
    validate(h, [25, 50] if a.quick else [25, 50, 100, 200])
    hs = [0.1, 0.2, 0.4, 0.6] if a.quick else [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    if h not in hs:
        hs = sorted(hs + [h])
    rows = band_table(hs)
    os.makedirs(results, exist_ok=True)
    with open(os.path.join(results, "split_bottom_minimal_dissipation.csv"), "w") as f:
        f.write("# minimal-dissipation shear band of the split-bottom cell (Unger et al. 2004), "
                "benchmarks/minimal_dissipation.py\nH_over_Rs,z_over_Rs,r_over_Rs\n")
        for hh, zc, rc in rows:
            for zz, rr in zip(zc[::10], rc[::10]):
                f.write(f"{hh:.3f},{zz:.6f},{rr:.8f}\n")
            f.write(f"{hh:.3f},{zc[-1]:.6f},{rc[-1]:.8f}\n")
    zc, rc, rb = curve(h, 4000)

    # nlrheo, towards the local rate-independent limit.
    B0 = 0.9377
    if a.quick:
        plan = [(40, B0, 0.48, 2), (40, 0.009, 0.48, 2), (40, B0, 0.24, 2)]
    else:
        plan = [(40, B0, 0.48, 2), (40, 0.09, 0.48, 2), (40, 0.009, 0.48, 2),
                (40, B0, 0.24, 2), (40, 0.09, 0.24, 2), (40, 0.009, 0.24, 2),
                (40, B0, 0.12, 2), (40, 0.009, 0.12, 2),
                (40, 0.009, 0.48, 4),
                (80, B0, 0.48, 2), (80, 0.009, 0.48, 2), (80, 0.009, 0.24, 2), (80, 0.009, 0.12, 2)]
    runs = []
    with tempfile.TemporaryDirectory(prefix="nlrheo-mindiss-") as tmp:
        for k, (R_s, b, A, cpd) in enumerate(plan):
            res = run_with_retry(tmp, f"run{k}", R_s, b, A, cpd, h)
            if res["rc"] == 0:
                cl = centre_line(res["r"], res["f"])
                rmin = r_of_z(zc, rc, res["z"] / R_s) * R_s
                ok = np.isfinite(cl)
                res["cl"] = cl
                res["dev"] = np.max(np.abs(cl[ok] - rmin[ok])) / R_s
                res["dev_top"] = (cl[-1] - rmin[-1]) / R_s
                sz = res["summary"]["shear_zone"]
                res["r_c"], res["W"] = sz["r_c"], sz["W"]
            runs.append(res)
            print(f"# solve {k + 1}/{len(plan)}: R_s {R_s}, b {b}, A {A}, h d/{cpd}: exit {res['rc']} "
                  f"({res['wall']:.1f} s)", file=sys.stderr)

    print(f"\n## nlrheo NGF against minimal dissipation, H/R_s = {h}, R = 1.5 R_s, mu_s = 0.3819, "
          f"Omega = 0.01, split_width 1 d\n")
    print(f"minimal dissipation: r_band/R_s = {rb:.4f}\n")
    print("| R_s/d | b | A | cells (h) | status | Newton steps | solver s | r_c/R_s solver | "
          "r_band/R_s min. diss. | (r_c - r_band)/R_s | W/R_s | max_z abs(r(z) - r_min(z))/R_s | "
          "(r - r_min)/R_s top row | note |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for res in runs:
        s = res.get("summary", {}).get("solver", {})
        cells = f"{res['n_r']}x{res['n_z']} (d/{int(round(1 / res['h']))})"
        head = (f"| {res['R_s']} | {res['b']} | {res['A']} | {cells} | ")
        if res["rc"] == 0:
            print(head + f"converged | {s.get('newton_iterations')} | {s.get('seconds', np.nan):.2f} | "
                  f"{res['r_c'] / res['R_s']:.4f} | {rb:.4f} | {res['r_c'] / res['R_s'] - rb:+.4f} | "
                  f"{res['W'] / res['R_s']:.4f} | {res['dev']:.4f} | {res['dev_top']:+.4f} | {res['note']} |")
        else:
            msg = s.get("message", res.get("error", ""))
            print(head + f"FAILED (exit {res['rc']}) | {s.get('newton_iterations', '-')} | "
                  f"{s.get('seconds', np.nan):.2f} | - | {rb:.4f} | - | - | - | - | {msg} {res['note']} |")

    # Does the solver approach the curve? One parameter at a time, along the plan's sequences.
    def find(R_s, b, A, cpd=2):
        for res in runs:
            if (res["R_s"], res["b"], res["A"], int(round(1 / res["h"]))) == (R_s, b, A, cpd):
                return res
        return None

    def describe(label, seq):
        items = [i for i in (find(*p) for p in seq) if i is not None]
        if len(items) < 2:
            return
        parts, devs = [], []
        for i in items:
            if i["rc"] == 0:
                parts.append(f"{abs(i['r_c'] / i['R_s'] - rb):.4f}/{i['dev']:.4f}")
                devs.append((abs(i["r_c"] / i["R_s"] - rb), i["dev"]))
            else:
                parts.append("failed")
        verdict = ""
        if len(devs) >= 2:
            dec_rc = all(devs[k + 1][0] < devs[k][0] for k in range(len(devs) - 1))
            dec_dev = all(devs[k + 1][1] < devs[k][1] for k in range(len(devs) - 1))
            verdict = (f"surface distance {'decreases' if dec_rc else 'does NOT decrease monotonically'}, "
                       f"max depth deviation {'decreases' if dec_dev else 'does NOT decrease monotonically'}"
                       " over the converged solves")
        print(f"- {label}: |r_c - r_band|/R_s / max deviation = {' -> '.join(parts)}; {verdict}")

    print("\nTowards the limit, one parameter at a time (|r_c - r_band|/R_s / max_z abs(r - r_min)/R_s):\n")
    describe("b 0.9377 -> 0.09 -> 0.009 (R_s 40, A 0.48)", [(40, B0, 0.48), (40, 0.09, 0.48), (40, 0.009, 0.48)])
    describe("b 0.9377 -> 0.09 -> 0.009 (R_s 40, A 0.24)", [(40, B0, 0.24), (40, 0.09, 0.24), (40, 0.009, 0.24)])
    describe("A 0.48 -> 0.24 -> 0.12 (R_s 40, b 0.9377)", [(40, B0, 0.48), (40, B0, 0.24), (40, B0, 0.12)])
    describe("A 0.48 -> 0.24 -> 0.12 (R_s 40, b 0.009)", [(40, 0.009, 0.48), (40, 0.009, 0.24), (40, 0.009, 0.12)])
    describe("A 0.48 -> 0.24 -> 0.12 (R_s 80, b 0.009)", [(80, 0.009, 0.48), (80, 0.009, 0.24), (80, 0.009, 0.12)])
    describe("R_s 40 -> 80 (b 0.9377, A 0.48)", [(40, B0, 0.48), (80, B0, 0.48)])
    describe("R_s 40 -> 80 (b 0.009, A 0.48)", [(40, 0.009, 0.48), (80, 0.009, 0.48)])
    describe("R_s 40 -> 80 (b 0.009, A 0.24)", [(40, 0.009, 0.24), (80, 0.009, 0.24)])
    describe("all three together (40, 0.9377, 0.48) -> (80, 0.009, 0.24) -> (80, 0.009, 0.12)",
             [(40, B0, 0.48), (80, 0.009, 0.24), (80, 0.009, 0.12)])
    describe("grid d/2 -> d/4 (R_s 40, b 0.009, A 0.48)", [(40, 0.009, 0.48, 2), (40, 0.009, 0.48, 4)])
    failed = [r for r in runs if r["rc"] != 0]
    print(f"\n{len(runs) - len(failed)} of {len(runs)} solves converged; failed: "
          + (", ".join(f"(R_s {r['R_s']}, b {r['b']}, A {r['A']})" for r in failed) or "none"))

    # Figure.
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5))
    ax1.plot(rc, zc, "k-", lw=2.5, label=f"minimal dissipation (r_band/R_s = {rb:.3f})")
    cmap = plt.get_cmap("viridis")
    good = [r for r in runs if r["rc"] == 0]
    for k, res in enumerate(good):
        col = cmap(k / max(1, len(good) - 1))
        lab = f"R_s {res['R_s']}, b {res['b']}, A {res['A']}, d/{int(round(1 / res['h']))}"
        ax1.plot(res["cl"] / res["R_s"], res["z"] / res["R_s"], "-", color=col, lw=1.2, label=lab)
        ax2.plot(res["surface"][0] / res["R_s"], res["surface"][1], "-", color=col, lw=1.2, label=lab)
    ax1.set_xlabel("r / R_s (centre line: omega/Omega = 1/2)")
    ax1.set_ylabel("z / R_s")
    ax1.set_title(f"shear-band centre line, H/R_s = {h}")
    ax1.legend(fontsize=6.5, loc="upper left")
    ax2.axvline(rb, color="k", lw=2.5, label="minimal dissipation r_band")
    ax2.axvline(1, color="gray", ls=":", lw=1)
    ax2.set_xlim(0.6, 1.25)
    ax2.set_xlabel("r / R_s")
    ax2.set_ylabel("omega / Omega at the surface")
    ax2.set_title("surface profiles (NGF)")
    ax2.legend(fontsize=6.5, loc="lower left")
    fig.tight_layout()
    png = os.path.join(results, "split_bottom_minimal_dissipation.png")
    fig.savefig(png, dpi=130)
    print(f"\nwrote {png} and {os.path.join(results, 'split_bottom_minimal_dissipation.csv')}")
    bin_end = binary_id(BINARY)
    print(f"binary {BINARY} ({bin_start}" + ("" if bin_end == bin_start else
          f"; CHANGED during the run, now {bin_end}: solves may come from two builds") + ")")
    print(f"whole script {time.perf_counter() - t_start:.1f} s wall")


if __name__ == "__main__":
    main()
