"""Cost of the coupled anti-plane solve (`nlrheo solve` on split_bottom and channel scenes) against
the number of cells, both models, whole process from a cold start (what a user waits for).

The split-bottom cell is Henann & Kamrin's glass beads (NGF: A = 0.48, mu_s = 0.3819, b = 0.9377;
the gradient law beside it with mu_c = mu_s, nu = A^2/mu_s, R_i = 2 d) at R_s = 40, R = 60, H = 12;
the channel the shipped data/scenes/channel.toml (gradient law, friction walls). Prints, per grid,
cells, Newton steps, solver seconds (summary.json), process seconds and microseconds per unknown.
Results: benchmarks/RESULTS.md, "Coupled flows".

Usage: /usr/bin/python3 benchmarks/bench_flow2d_cost.py [--quick]   (NLRHEO_BINARY overrides the binary)
"""
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BINARY = os.environ.get("NLRHEO_BINARY", os.path.join(ROOT, "build/src/cli/nlrheo"))


def scene_file(folder, model):
    path = os.path.join(folder, f"split_bottom_{model}.toml")
    law = ('model = "ngf"\nA = 0.48\nmu_s = 0.3819\nb = 0.9377\n' if model == "ngf" else
           'law = "power"\nmu_c = 0.3819\nb = 0.9377\nalpha = 1.0\nnu = 0.60330\n')
    inner = "" if model == "ngf" else "R_i = 2.0\n"
    with open(path, "w") as f:
        f.write(f'[scene]\ngeometry = "split_bottom"\n[rheology]\n{law}[split_bottom]\nR_s = 40.0\nR = 60.0\n'
                f'H = 12.0\nOmega = 0.01\n{inner}[grid]\nn_r = 64\nn_z = 64\n')
    return path


def run(scene, sets, out):
    start = time.perf_counter()
    proc = subprocess.run([BINARY, "solve", scene, "-o", out, "--no-plot", "-q"] +
                          [a for k, v in sets.items() for a in ("--set", f"{k}={v}")],
                          capture_output=True, text=True)
    wall = time.perf_counter() - start
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    return proc.returncode, wall, summary


def main():
    quick = "--quick" in sys.argv
    grids = [(64, 32), (128, 64), (256, 128)] + ([] if quick else [(512, 256)])
    print(f"{'case':<26} {'cells':>8} {'unknowns':>9} {'newton':>7} {'solver s':>9} {'process s':>9} {'us/unknown':>10}  status")
    with tempfile.TemporaryDirectory() as tmp:
        cases = [("split_bottom ngf", scene_file(tmp, "ngf"), "n_r"),
                 ("split_bottom gradient", scene_file(tmp, "gradient"), "n_r"),
                 ("channel gradient", os.path.join(ROOT, "data/scenes/channel.toml"), "n_y")]
        for name, scene, across in cases:
            for nx, nz in grids:
                n_across = 2 * nx if across == "n_y" else nx  # the channel's n_y counts the whole width
                code, wall, s = run(scene, {f"grid.{across}": n_across, "grid.n_z": nz}, os.path.join(tmp, "out"))
                unknowns = s["grid"]["unknowns"]
                solver = s["solver"]
                print(f"{name:<26} {nx * nz:>8} {unknowns:>9} {solver['newton_iterations']:>7} "
                      f"{solver['seconds']:>9.3f} {wall:>9.3f} {1e6 * solver['seconds'] / unknowns:>10.2f}  "
                      f"{s['status']}{'' if code == 0 else f' (exit {code})'}")
                sys.stdout.flush()


if __name__ == "__main__":
    main()
