#!/usr/bin/python3
"""Statistics of the wall-stress time series of an `nlrheo dem` run (walls.csv, written with
measure.wall_series = true): is the creep below yield driven by stress fluctuations that span
the cell? (issue 14, item 5.)

For each wall (top, bottom) it reports the mean, standard deviation and autocorrelation time of
the shear stress tau and of the stress ratio mu_w = tau / sigma_zz at the wall, and the fraction
of the samples in which the wall's Y_w = mu_w / mu_c exceeds 1 (the bulk's yield), for mu_c =
0.267 (the paper's) and 0.278 (our calibration, issue 14). The autocorrelation time is the
integral of the normalised autocorrelation function up to its first zero (tau_int = dt (1/2 +
sum_k C_k)), with the 1/e time and the first minimum after the zero (an oscillation of the
series shows there as a negative lobe) next to it. The zero-lag correlation coefficient between the two
walls' series says whether their fluctuations are common to the whole cell (a fluctuation of the
shear stress carried across the cell shows on both walls at once; momentum balance makes the mean
the same) or local to each wall. Block errors of the means use blocks of 20 autocorrelation times.

Usage:
  benchmarks/wall_stress_series.py RUN_DIR_OR_WALLS_CSV [--out PNG] [--json FILE] [--every N]
--every N plots every N-th sample only (the statistics use all). Needs numpy and matplotlib
(Debian python3-numpy, python3-matplotlib).
"""
import argparse
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MU_C = (0.267, 0.278)  # paper's, ours (issue 14)


def read_walls(path):
    if os.path.isdir(path):
        path = os.path.join(path, "walls.csv")
    with open(path) as f:
        lines = [l for l in f if not l.startswith("#")]
    names = lines[0].strip().split(",")
    data = np.array([[float(v) for v in l.strip().split(",")] for l in lines[1:] if l.strip()])
    return path, {n: data[:, k] for k, n in enumerate(names)}


def autocorrelation(x):
    """Normalised autocorrelation C_k, k = 0 .. n/2 (FFT, zero-padded: no wrap-around)."""
    y = x - x.mean()
    n = len(y)
    f = np.fft.rfft(y, 2 * n)
    c = np.fft.irfft(f * np.conj(f))[: n // 2]
    c /= np.arange(n, n - len(c), -1)  # unbiased: n - k terms in lag k
    return c / c[0]


def correlation_times(x, dt):
    """C_k, the integrated time to the first zero, the 1/e time, and the first minimum after the
    first zero (lag, value): an oscillation shows as a negative lobe."""
    c = autocorrelation(x)
    neg = np.nonzero(c <= 0)[0]
    k0 = neg[0] if len(neg) else len(c)
    t_int = dt * (0.5 + c[1:k0].sum())
    below = np.nonzero(c < np.exp(-1))[0]
    t_e = dt * below[0] if len(below) else float("nan")
    after = np.nonzero(c[k0:] > 0)[0] if k0 < len(c) else []
    k1 = k0 + (after[0] if len(after) else len(c) - k0)
    kmin = k0 + int(np.argmin(c[k0:k1])) if k1 > k0 else k0
    first_min = (float(dt * kmin), float(c[kmin]) if kmin < len(c) else float("nan"))
    return c, t_int, t_e, first_min


def block_error(x, block):
    nb = len(x) // block
    if nb < 2:
        return float("nan")
    m = x[: nb * block].reshape(nb, block).mean(axis=1)
    return float(m.std(ddof=1) / np.sqrt(nb))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run")
    ap.add_argument("--out", help="PNG (default: wall_stress_series.png next to walls.csv)")
    ap.add_argument("--json", help="statistics as JSON (default: wall_stress_series.json next to the PNG)")
    ap.add_argument("--every", type=int, default=1, help="plot every N-th sample")
    a = ap.parse_args()
    path, w = read_walls(a.run)
    t = w["t"]
    dt = float(np.median(np.diff(t)))
    out = a.out or os.path.join(os.path.dirname(path), "wall_stress_series.png")
    out_json = a.json or os.path.splitext(out)[0] + ".json"

    stats = {"source": path, "samples": int(len(t)), "sample_every": dt, "time": float(t[-1] - t[0] + dt),
             "mu_c": list(MU_C), "walls": {}}
    acfs = {}
    for wall in ("top", "bottom"):
        tau = w[f"shear_stress_{wall}"]
        P = w[f"normal_stress_{wall}"]
        # A sample where no grain touches the wall has no stress ratio: counted, then left out.
        mu = np.where(P > 0, tau / np.where(P > 0, P, 1.0), np.nan)
        s = {"samples_without_contact": int(np.sum(~(P > 0)))}
        mu = mu[np.isfinite(mu)] if s["samples_without_contact"] else mu
        for name, x in (("shear_stress", tau), ("normal_stress", P), ("stress_ratio", mu)):
            c, t_int, t_e, first_min = correlation_times(x, dt)
            acfs[(wall, name)] = c
            block = max(1, int(round(20 * max(t_int, dt) / dt)))
            s[name] = {"mean": float(x.mean()), "mean_err": block_error(x, block), "std": float(x.std(ddof=1)),
                       "autocorrelation_time": float(t_int), "e_folding_time": float(t_e),
                       "autocorrelation_first_minimum": {"lag": first_min[0], "value": first_min[1]}}
        s["fraction_above_yield"] = {f"{m}": float(np.mean(mu / m > 1)) for m in MU_C}
        s["Y_w_mean"] = {f"{m}": float(mu.mean() / m) for m in MU_C}
        stats["walls"][wall] = s
    ok = (w["normal_stress_top"] > 0) & (w["normal_stress_bottom"] > 0)
    t = t[ok]
    mut = w["shear_stress_top"][ok] / w["normal_stress_top"][ok]
    mub = w["shear_stress_bottom"][ok] / w["normal_stress_bottom"][ok]
    for name, x, y in (("shear_stress", w["shear_stress_top"][ok], w["shear_stress_bottom"][ok]),
                       ("normal_stress", w["normal_stress_top"][ok], w["normal_stress_bottom"][ok]),
                       ("stress_ratio", mut, mub)):
        stats[f"{name}_top_bottom_correlation"] = float(np.corrcoef(x, y)[0, 1])
    both = {f"{m}": float(np.mean((mut / m > 1) & (mub / m > 1))) for m in MU_C}
    stats["fraction_both_walls_above_yield"] = both
    gap = w["z_top"] - w["z_bottom"]
    stats["wall_centre_gap"] = {"mean": float(gap.mean()), "std": float(gap.std(ddof=1))}

    fig, ax = plt.subplots(3, 1, figsize=(10, 10))
    e = max(1, a.every)
    for wall, mu, col in (("top", mut, "tab:blue"), ("bottom", mub, "tab:red")):
        ax[0].plot(t[::e], mu[::e], lw=0.4, color=col, label=f"{wall} wall")
    for m, ls in zip(MU_C, ("--", ":")):
        ax[0].axhline(m, color="k", ls=ls, lw=1, label=f"mu_c = {m}")
    ax[0].set_xlabel("t [d sqrt(rho/P)]")
    ax[0].set_ylabel("tau / sigma_zz at the wall")
    ax[0].legend(loc="upper right", fontsize=8, ncol=2)
    ax[0].set_title(path)
    bins = np.linspace(min(mut.min(), mub.min()), max(mut.max(), mub.max()), 80)
    for wall, mu, col in (("top", mut, "tab:blue"), ("bottom", mub, "tab:red")):
        fr = stats["walls"][wall]["fraction_above_yield"]
        ax[1].hist(mu, bins=bins, histtype="step", color=col,
                   label=f"{wall}: above mu_c {fr[str(MU_C[0])]:.3f} / {fr[str(MU_C[1])]:.3f} of the time")
    for m, ls in zip(MU_C, ("--", ":")):
        ax[1].axvline(m, color="k", ls=ls, lw=1)
    ax[1].set_xlabel("tau / sigma_zz at the wall")
    ax[1].set_ylabel("samples")
    ax[1].legend(fontsize=8)
    kmax = 0
    for (wall, name), c in acfs.items():
        if name == "normal_stress":
            continue
        k = np.arange(len(c))
        n = min(len(c), int(3 * max(stats["walls"][wall][name]["autocorrelation_first_minimum"]["lag"], dt) / dt) + 5)
        kmax = max(kmax, n)
        ax[2].plot(k[:n] * dt, c[:n], color="tab:blue" if wall == "top" else "tab:red",
                   ls="-" if name == "shear_stress" else "--", label=f"{wall} {name}")
    ax[2].axhline(0, color="k", lw=0.5)
    ax[2].set_xlabel("lag [d sqrt(rho/P)]")
    ax[2].set_ylabel("autocorrelation")
    ax[2].set_title(f"top-bottom correlation at lag 0: shear stress "
                    f"{stats['shear_stress_top_bottom_correlation']:.3f}, ratio {stats['stress_ratio_top_bottom_correlation']:.3f}",
                    fontsize=9)
    ax[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    with open(out_json, "w") as f:
        json.dump(stats, f, indent=2)
    print(json.dumps(stats, indent=2))
    print(f"wrote {out} and {out_json}")


if __name__ == "__main__":
    main()
