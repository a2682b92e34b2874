"""The cost of nlrheo.solve called in a loop from Python, next to the same loop in C++
(benchmarks/bench_solve_loop.cpp) in the same run:

    PYTHONPATH=build/python python3 benchmarks/bench_python_solve.py build/benchmarks/bench_solve_loop 200

Per call, both re-read the scene file with one override (cell.Y_b), validate, solve cold, analyse
the bulk and build the summary; Python also converts the columns to numpy arrays.
"""
import subprocess
import sys
import time

import nlrheo

SCENE = "data/scenes/shear_cell_frictional.toml"


def main():
    cpp, calls = sys.argv[1], int(sys.argv[2])
    print(subprocess.run([cpp, SCENE, str(calls)], capture_output=True, text=True, check=True).stdout.strip())

    def one(k):
        return nlrheo.solve(nlrheo.Scene.from_file(SCENE).set("cell.Y_b", 0.8 + 1e-4 * k))

    one(0)  # PETSc initialisation, as in the C++ loop
    t0 = time.perf_counter()
    for k in range(1, calls + 1):
        one(k)
    s = time.perf_counter() - t0
    print(f"Python:  {calls} calls in {s:.3f} s, {1e3 * s / calls:.3f} ms per call")


if __name__ == "__main__":
    main()
