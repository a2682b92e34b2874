#!/usr/bin/env python3
"""A LAMMPS shear-cell run's profile as `nlrheo calibrate` reads it (run_profiles_vs_lammps.sh).

    lammps_profile_meta.py --chunk prof.chunk --walls walls.dat --lx L_x --y0 Y0 \
        --H 45 --Delta 5 --out profile.chunk [--note TEXT]...

Input: the `fix ave/chunk ... norm all ave one` file of the free grains in bins of 0.5 d
(columns Coord1 Ncount vx density/number density/mass v_mvx c_s[1] c_s[2] c_s[4], c_s the
per-atom stress from compute stress/atom, i.e. minus the per-atom pressure tensor times the
atom's share of the area), and the `fix ave/time ... ave one` file of the walls' total forces
(c_fbot[1] c_fbot[2] c_ftop[1] c_ftop[2] = F_x, F_y of the bottom and top wall grains, and
optionally the gap), both
with one output per averaging block.

Output: `profile.chunk` in the same fix ave/chunk format, the chunk rows with mean count 0 or
with a non-positive sigma_yy left out (the same rows in every block), and with five columns
added per block:
    u_x      = v_mvx * density/number / density/mass   (mass-weighted velocity, as our u_x)
    sigma_yy = -c_s[2] * density/number                (stresses compressive-positive, per bin
    sigma_xy = -c_s[4] * density/number                 area: the sum of the grains' stresses
    sigma_xx = -c_s[1] * density/number                 over the bin divided by L_x * 0.5)
    sigma_yy_cg = sigma_yy averaged over the bins within +-1 d (5 bins; fewer at the ends)
The per-atom stress sits at the grain's centre, so the bin sums follow the layering of the
grains (sigma_yy in the bulk varies by +-20 % from bin to bin where the true stress is flat);
sigma_yy_cg coarse-grains that over about two diameters (our DEM spreads each contact's virial
along its branch line instead). It is the pressure_column; P_b uses sigma_yy (a bulk mean).
and `profile.chunk.meta.toml` (keys of include/nlrheo/calibration/profile_inputs.hpp):
    tau   = mean over blocks of (|F_x bottom| + |F_x top|) / (2 L_x), tau_err its block error;
    P_b   = mean over blocks of the mean sigma_yy over the bins with |y - Y0| <= H/2, P_b_err;
    P_w   = (|F_y bottom| + |F_y top|) / (2 L_x) when it is <= P_b (the key requires it);
    H, Delta, z_center = Y0 (the walls' mid-plane), format "lammps", z_column "Coord1",
    velocity_column "u_x", pressure_column "sigma_yy_cg".
Numbers are written with 7 significant digits (LAMMPS writes 6).
Prints one line: blocks, tau, P_b, P_w, mu = tau/P_b.
"""
import argparse
import math
import sys


def read_chunk(path):
    comments, blocks, heads = [], [], []
    names = None
    with open(path) as f:
        lines = f.read().splitlines()
    i = 0
    while i < len(lines):
        w = lines[i].split()
        if not w:
            i += 1
            continue
        if w[0].startswith("#"):
            comments.append(lines[i])
            i += 1
            continue
        if names is None:
            names = comments[-1].lstrip("#").split()
        n = int(w[1])
        heads.append(w)
        rows = [[float(x) for x in lines[i + 1 + k].split()] for k in range(n)]
        if any(len(r) != len(names) for r in rows):
            sys.exit(f"{path}: a row of the block at line {i + 1} does not have {len(names)} fields")
        blocks.append(rows)
        i += 1 + n
    if not blocks or any(len(b) != len(blocks[0]) for b in blocks):
        sys.exit(f"{path}: no blocks, or blocks with different chunk counts")
    return comments, names, heads, blocks


def read_walls(path):
    rows = []
    with open(path) as f:
        for line in f:
            w = line.split()
            if w and not w[0].startswith("#"):
                rows.append([float(x) for x in w])
    return rows


def mean_err(v):
    n = len(v)
    m = sum(v) / n
    if n < 2:
        return m, 0.0
    return m, math.sqrt(sum((x - m) ** 2 for x in v) / (n - 1) / n)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--chunk", required=True)
    ap.add_argument("--walls", required=True)
    ap.add_argument("--lx", type=float, required=True)
    ap.add_argument("--y0", type=float, required=True)
    ap.add_argument("--H", type=float, required=True)
    ap.add_argument("--Delta", type=float, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--note", action="append", default=[])
    a = ap.parse_args()

    comments, names, heads, blocks = read_chunk(a.chunk)
    col = {n: k for k, n in enumerate(names)}
    for need in ("Coord1", "Ncount", "density/number", "density/mass", "v_mvx", "c_s[1]", "c_s[2]", "c_s[4]"):
        if need not in col:
            sys.exit(f"{a.chunk}: no column {need} (columns: {' '.join(names)})")
    nb, nch = len(blocks), len(blocks[0])

    def derived(r):
        dn, dm = r[col["density/number"]], r[col["density/mass"]]
        u = r[col["v_mvx"]] * dn / dm if dm > 0 else 0.0
        return [u, -r[col["c_s[2]"]] * dn, -r[col["c_s[4]"]] * dn, -r[col["c_s[1]"]] * dn]

    ext = [[derived(r) for r in b] for b in blocks]
    keep = []
    for c in range(nch):
        count = sum(b[c][col["Ncount"]] for b in blocks) / nb
        syy = sum(e[c][1] for e in ext) / nb
        if count > 0 and syy > 0:
            keep.append(c)
    z = [blocks[0][c][col["Coord1"]] for c in range(nch)]
    for e in ext:
        cg = {}
        for c in keep:
            near = [k for k in keep if abs(z[k] - z[c]) <= 1.0 + 1e-9]
            cg[c] = sum(e[k][1] for k in near) / len(near)
        for c in keep:
            e[c].append(cg[c])

    with open(a.out, "w") as f:
        for line in comments[:-1]:
            f.write(line + "\n")
        f.write("# derived by benchmarks/lammps_profile_meta.py: u_x = v_mvx density/number / density/mass; "
                "sigma_ab = -c_s[ab] density/number (compressive positive, per bin area); "
                "sigma_yy_cg = sigma_yy averaged over the bins within +-1 d; "
                f"{nch - len(keep)} of {nch} chunks without grains or with sigma_yy <= 0 left out\n")
        f.write(comments[-1] + " u_x sigma_yy sigma_xy sigma_xx sigma_yy_cg\n")
        for h, b, e in zip(heads, blocks, ext):
            tot = sum(b[c][col["Ncount"]] for c in keep)
            f.write(f"{h[0]} {len(keep)} {tot:.8g}\n")
            for c in keep:
                f.write(" ".join(f"{x:.7g}" for x in b[c] + e[c]) + "\n")

    walls = read_walls(a.walls)
    if len(walls) != nb:
        print(f"warning: {len(walls)} wall-force outputs, {nb} profile blocks", file=sys.stderr)
    tau_b = [0.5 * (abs(w[1]) + abs(w[3])) / a.lx for w in walls]
    pw_b = [0.5 * (abs(w[2]) + abs(w[4])) / a.lx for w in walls]
    bulk = [c for c in keep if abs(blocks[0][c][col["Coord1"]] - a.y0) <= 0.5 * a.H]
    pb_b = [sum(e[c][1] for c in bulk) / len(bulk) for e in ext]
    tau, tau_err = mean_err(tau_b)
    P_b, P_b_err = mean_err(pb_b)
    P_w, _ = mean_err(pw_b)
    gap = mean_err([w[5] for w in walls]) if walls and all(len(w) > 5 for w in walls) else None
    with open(a.out + ".meta.toml", "w") as f:
        f.write("# LAMMPS run of benchmarks/run_profiles_vs_lammps.sh (written by lammps_profile_meta.py)\n")
        for n in a.note:
            f.write(f"# {n}\n")
        f.write(f"# {nb} blocks; wall normal stress (|F_y| / L_x, mean of the two walls) {P_w:.6g}; "
                f"mu = tau / P_b = {tau / P_b:.6g}\n")
        f.write("# per block: wall normal stress " + " ".join(f"{x:.3f}" for x in pw_b) + "\n")
        if gap:
            f.write(f"# gap (wall-grain centres) {gap[0]:.5g} +- {gap[1]:.2g}\n")
        f.write('format = "lammps"\n')
        f.write(f"tau = {tau:.10g}\ntau_err = {tau_err:.10g}\n")
        f.write(f"P_b = {P_b:.10g}\nP_b_err = {P_b_err:.10g}\n")
        if 0 < P_w <= P_b:
            f.write(f"P_w = {P_w:.10g}\n")
        f.write(f"H = {a.H:g}\nDelta = {a.Delta:g}\nz_center = {a.y0:.10g}\n")
        f.write('z_column = "Coord1"\nvelocity_column = "u_x"\npressure_column = "sigma_yy_cg"\n')
    print(f"blocks {nb} tau {tau:.4g} +- {tau_err:.2g} P_b {P_b:.4g} +- {P_b_err:.2g} "
          f"P_w {P_w:.4g} mu {tau / P_b:.4g}" + (f" gap {gap[0]:.5g}" if gap else ""))


if __name__ == "__main__":
    main()
