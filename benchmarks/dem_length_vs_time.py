#!/usr/bin/env python3
"""What accuracy costs in time for the DEM's calibration numbers (issue 3): the relaxation
length l and the asymptotic shear rate gamma_dot_inf of the paper's sinh fit, measured over
averaging windows of T time units cut out of long runs.

    benchmarks/dem_length_vs_time.py RUN [RUN ...] --anchor RUN [...] [--nlrheo BIN] [--out DIR] [--sequence K]

Each RUN is an `nlrheo dem` run folder with profiles_blocks.csv (u_x of every averaging block).
For every window length T = k blocks (k = 1, 2, 4, ... up to all blocks) the run is cut into
disjoint windows of k consecutive blocks; each window becomes a run folder of its own
(profiles.csv with u_x and u_x_err from those blocks only, profiles_blocks.csv with those
blocks, run.json unchanged: tau and P_b stay the whole run's). `nlrheo calibrate` then fits all
windows at once (the --anchor runs, whole flowing runs, only give it the mu(I) points it needs to
run; their numbers are not reported; alpha is fixed at 1 there). Reported per run and T: the mean of the windows' l and
its spread (s.d. over windows, which needs >= 2 windows), the mean fit error the product
reports for one window, and the CPU cost of one window from the run's measured throughput.
No DEM is run: this reads committed data in seconds.
"""
import argparse
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile


def read_csv_with_comments(path):
    with open(path) as f:
        lines = f.readlines()
    comments = [l for l in lines if l.startswith("#")]
    rows = list(csv.reader(l for l in lines if not l.startswith("#")))
    return comments, rows[0], rows[1:]


def write_csv(path, comments, header, rows):
    with open(path, "w") as f:
        f.writelines(comments)
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(r) + "\n")


def cut_window(run, blocks, dest):
    """Run folder `dest` holding only the averaging blocks `blocks` of `run`."""
    os.makedirs(dest)
    shutil.copy(os.path.join(run, "run.json"), dest)
    bc, bh, brows = read_csv_with_comments(os.path.join(run, "profiles_blocks.csv"))
    cols = [0] + [1 + b for b in blocks]
    write_csv(os.path.join(dest, "profiles_blocks.csv"), bc, [bh[c] for c in cols],
              [[r[c] for c in cols] for r in brows])
    pc, ph, prows = read_csv_with_comments(os.path.join(run, "profiles.csv"))
    iu, ie = ph.index("u_x"), ph.index("u_x_err")
    by_z = {r[0]: r for r in brows}
    out = []
    for r in prows:
        b = by_z.get(r[0])
        vals = [float(b[1 + k]) for k in blocks] if b else []
        vals = [v for v in vals if math.isfinite(v)]
        r = list(r)
        if len(vals) >= 2:
            m = sum(vals) / len(vals)
            sd = math.sqrt(sum((v - m) ** 2 for v in vals) / (len(vals) - 1))
            r[iu], r[ie] = repr(m), repr(sd / math.sqrt(len(vals)))
        elif len(vals) == 1:
            r[iu] = repr(vals[0])  # one block: no spread of its own; the fit uses block errors
        out.append(r)
    write_csv(os.path.join(dest, "profiles.csv"), pc, ph, out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--anchor", nargs="+", default=[], help="whole flowing runs for the mu(I) fit")
    ap.add_argument("--nlrheo", default="build/src/cli/nlrheo")
    ap.add_argument("--out", default=None, help="keep the window folders and calibration here")
    ap.add_argument("--min-blocks", type=int, default=2, help="shortest window, in blocks")
    ap.add_argument("--sequence", type=int, default=0, metavar="K",
                    help="also list every window of K blocks in time order (does l drift as the run goes on?)")
    a = ap.parse_args()

    work = a.out or tempfile.mkdtemp(prefix="nlrheo_lvt_")
    os.makedirs(work, exist_ok=True)
    windows = {}  # folder -> (run, k)
    meta = {}
    for run in a.runs:
        j = json.load(open(os.path.join(run, "run.json")))
        nb = j["averaging"]["blocks"]
        t_block = j["averaging"]["time"] / nb
        perf = j["performance"]
        particles = sum(j["grains"].values())
        steps_per_time = j["averaging"]["steps"] / j["averaging"]["time"]
        name = os.path.basename(os.path.normpath(run))
        meta[name] = dict(nb=nb, t_block=t_block, rate=perf["particle_steps_per_second"],
                          particles=particles, steps_per_time=steps_per_time)
        ks = set()
        k = a.min_blocks
        while k <= nb:
            ks.add(k)
            k *= 2
        if 0 < a.sequence <= nb:
            ks.add(a.sequence)
        for k in sorted(ks):
            for w in range(nb // k):
                dest = os.path.join(work, f"{name}__k{k}_w{w}")
                if os.path.exists(dest):
                    shutil.rmtree(dest)
                cut_window(run, list(range(w * k, (w + 1) * k)), dest)
                windows[os.path.basename(dest)] = (name, k)
    # One calibration per run: its windows and the anchors. alpha is fixed at 1 so that the
    # mu(I) fit, which these numbers do not use, cannot fail on clustered windows.
    res = {}
    for name in meta:
        mine = [w for w, (r, _) in windows.items() if r == name]
        cal = os.path.join(work, "calibration_" + name)
        cmd = [a.nlrheo, "calibrate", "--no-nonlinear", "--no-plot", "-q", "--alpha", "1", "--include-degenerate",
               "-o", cal] + [os.path.join(work, w) for w in mine] + a.anchor
        subprocess.run(cmd, check=True)
        for p in json.load(open(os.path.join(cal, "calibration.json")))["profiles"]:
            w = os.path.basename(os.path.normpath(p["source"]))
            if w in windows:
                res.setdefault(windows[w], []).append(p)

    print("| run | T (time units) | windows | resolved (l < H/2, finite error) | l mean [d] | "
          "l spread (s.d.) | l error per window (product) | gamma_dot_inf spread / mean (resolved) | "
          "CPU s per window (1 thread) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    sd = lambda v, mu: math.sqrt(sum((x - mu) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else float("nan")
    for (name, k), ps in sorted(res.items()):
        m = meta[name]
        T = k * m["t_block"]
        ok = [p for p in ps if not p["degenerate"] and p.get("ell_err") is not None
              and math.isfinite(p["ell_err"]) and p["ell"] < 0.5 * p["H"]]
        cpu = T * m["steps_per_time"] * m["particles"] / m["rate"]
        if ok:
            ls = [p["ell"] for p in ok]
            lm = sum(ls) / len(ls)
            le = sum(p["ell_err"] for p in ok) / len(ok)
            gs = [abs(p["gamma_dot_inf"]) for p in ok]
            gm = sum(gs) / len(gs)
            lcol = f"{lm:.2f} | {sd(ls, lm):.2f} | {le:.2f} | {sd(gs, gm) / gm:.2f}"
        else:
            lcol = "– | – | – | –"
        print(f"| {name} | {T:.0f} | {len(ps)} | {len(ok)} | {lcol} | {cpu:.0f} |")
    if a.sequence:
        print()
        print(f"Windows of {a.sequence} blocks in time order (t from the end of the transient):")
        print()
        print("| run | window t [time units] | l [d] | l error | gamma_dot_inf | flags |")
        print("| --- | --- | --- | --- | --- | --- |")
        for (name, k), ps in sorted(res.items()):
            if k != a.sequence:
                continue
            m = meta[name]
            order = lambda p: int(os.path.basename(os.path.normpath(p["source"])).rsplit("_w", 1)[1])
            for p in sorted(ps, key=order):
                w = order(p)
                t0, t1 = w * k * m["t_block"], (w + 1) * k * m["t_block"]
                err = p.get("ell_err")
                err = f"{err:.2f}" if err is not None and math.isfinite(err) else "inf"
                print(f"| {name} | {t0:.0f}-{t1:.0f} | {p['ell']:.2f} | {err} | {p['gamma_dot_inf']:.2e} | "
                      f"{' '.join(p['flags']) or '-'} |")
    if not a.out:
        shutil.rmtree(work)


if __name__ == "__main__":
    sys.exit(main())
