"""nlrheo from Python in a dozen lines: the paper's cell, a sweep through Y = 1, l(Y_b) against
the analytic law. After `pip install .` (README, "From Python"), from any folder (it writes
quickstart.png there):  .venv/bin/python path/to/examples/quickstart.py
or after the README's build: PYTHONPATH=build/python python3 examples/quickstart.py
"""
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import nlrheo

scene = nlrheo.Scene.example("shear_cell_frictional").set("cell.P_w", 0.4)  # data/scenes/, shipped in the package
profile = nlrheo.solve(scene.set("cell.Y_b", 0.8))
print(f"Y_b = 0.8: {profile.status}, wall velocity {profile.summary['wall_velocity']:.4g}")

sweep = nlrheo.sweep(scene, "cell.Y_b", np.linspace(0.5, 2, 61))
Y, ell, analytic = sweep["Y"], sweep["ell_fit"], sweep["ell_analytic"]
plt.semilogy(Y, ell, "o", ms=3, label="sinh fit of the solved profile")
plt.semilogy(Y, analytic, "-", label="l_<, l_> (linear response)")
plt.xlabel("Y_b"), plt.ylabel("l / d"), plt.legend()
plt.title("strong buffers (P_w = 0.4 P_b): the fitted l saturates near Y = 1\n(docs/physics.md, linear response)", fontsize=9)
plt.savefig("quickstart.png", dpi=120)
print("wrote quickstart.png")
