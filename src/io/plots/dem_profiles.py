"""Profiles of a DEM run: u_x, phi, sigma_zz and Y across the cell (with standard errors).

Usage: dem_profiles.py profiles.csv profiles.png
"""
import csv
import sys

import matplotlib.pyplot as plt


def read(path):
    rows = [r for r in open(path) if not r.startswith("#")]
    reader = csv.DictReader(rows)
    cols = {}
    for r in reader:
        for k, v in r.items():
            cols.setdefault(k, []).append(float(v))
    return cols


def main():
    c = read(sys.argv[1])
    z = c["z"]
    fig, axes = plt.subplots(1, 4, figsize=(13, 4.5), sharey=True)
    panels = [("u_x", r"$u_x$ [$\sqrt{P/\rho}$]"), ("phi", r"$\phi$"),
              ("sigma_zz", r"$\sigma_{zz}$ [P]"), ("Y", r"$Y = |\sigma_{xz}|/(\mu_c \sigma_{zz})$")]
    for ax, (name, label) in zip(axes, panels):
        ax.errorbar(c[name], z, xerr=c[name + "_err"], fmt=".-", ms=2, lw=0.7, elinewidth=0.5)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("z [d]")
    fig.suptitle("nlrheo dem: time-averaged profiles")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=120)


if __name__ == "__main__":
    main()
