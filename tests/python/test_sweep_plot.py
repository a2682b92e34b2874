"""sweep.png's content (src/io/plots/sweep.py), checked on the matplotlib objects: on an incline the
figure shows the surface velocity and the flux, static rows off the line, the analytic h_stop and a
title with theta, h and h_stop; on the shear cell the analytic l is never drawn across Y = 1.

Run by ctest (label `python`) with NLRHEO_BINARY and NLRHEO_SOURCE_DIR (tests/CMakeLists.txt).
"""
import importlib.util
import math
import os
import pathlib
import subprocess

import matplotlib

matplotlib.use("Agg")

SOURCE = pathlib.Path(os.environ["NLRHEO_SOURCE_DIR"])
BINARY = os.environ["NLRHEO_BINARY"]


def plot_module():
    spec = importlib.util.spec_from_file_location("sweep_plot", SOURCE / "src/io/plots/sweep.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # the script's own work is under __main__: nothing runs here
    return module


def sweep(tmp_path, *args):
    out = tmp_path / "sweep"
    p = subprocess.run([BINARY, "sweep", *args, "--no-plot", "--no-fit", "-q", "-o", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return out


def texts(fig):
    found = [fig._suptitle.get_text()] if fig._suptitle else []
    for ax in fig.axes:
        found += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
        legend = ax.get_legend()
        if legend:
            found += [t.get_text() for t in legend.get_texts()]
    return found


def test_incline_sweep_plots_surface_velocity_and_flux_with_h_stop(tmp_path):
    out = sweep(tmp_path, str(SOURCE / "data/scenes/incline.toml"), "--param", "incline.h", "--from", "5",
                "--to", "30", "--steps", "11", "--set", "grid.n=201")
    m = plot_module()
    rows, summary = m.read(out / "sweep.csv", out / "sweep.json")
    fig = m.figure(rows, summary)
    assert len(fig.axes) == 2
    velocity, flux = fig.axes
    assert "surface velocity" in velocity.get_ylabel() and r"\sqrt{g d}" in velocity.get_ylabel()
    assert "flux" in flux.get_ylabel()
    words = " ".join(texts(fig))
    assert "U_w" not in words
    theta = math.radians(17.7649)
    h_stop = math.pi / 2 * math.sqrt(8.08 / (math.tan(theta) / 0.267 - 1))
    title = fig._suptitle.get_text()
    assert r"\theta" in title and "h = 5 ... 30 d" in title and f"{h_stop:.4g} d" in title, title

    static = {float(r["incline.h"]) for r in rows if r["status"] == "static"}
    flowing = {float(r["incline.h"]) for r in rows if r["status"] == "flowing"}
    assert static and flowing  # the sweep crosses h_stop
    for ax in (velocity, flux):
        lines = {line.get_label(): line for line in ax.get_lines()}
        assert set(lines["flowing"].get_xdata()) == flowing  # static rows are not on the line
        assert set(lines["static"].get_xdata()) == static
        assert lines["static"].get_color() == "0.6"
        analytic = [line for label, line in lines.items() if label.startswith("analytic")]
        assert len(analytic) == 1 and analytic[0].get_xdata()[0] == h_stop
    # The flux of a flowing layer is positive and grows with h (Bagnold: ~ h^{5/2}).
    q = [float(r["flux"]) for r in rows if r["status"] == "flowing"]
    assert all(b > a > 0 for a, b in zip(q, q[1:]))


def test_incline_theta_sweep_marks_theta_stop(tmp_path):
    out = sweep(tmp_path, str(SOURCE / "data/scenes/incline.toml"), "--param", "incline.theta", "--from", "16",
                "--to", "20", "--steps", "5", "--set", "grid.n=201")
    m = plot_module()
    fig = m.figure(*m.read(out / "sweep.csv", out / "sweep.json"))
    theta_stop = math.degrees(math.atan(0.267 * (1 + 8.08 * (math.pi / 40) ** 2)))
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    assert lines[f"analytic $\\theta_{{stop}}$ = {theta_stop:.4g}"].get_xdata()[0] == theta_stop
    assert "h = 20 d" in fig._suptitle.get_text()


def test_cell_sweep_never_draws_the_analytic_length_across_yield(tmp_path):
    out = sweep(tmp_path, "--param", "cell.Y_b", "--from", "0.7", "--to", "1.4", "--steps", "15", "--set",
                "cell.P_w=0.4", "--set", "grid.n=201")
    m = plot_module()
    rows, summary = m.read(out / "sweep.csv", out / "sweep.json")
    fig = m.figure(rows, summary)
    Y_of = {float(r["cell.Y_b"]): float(r["Y"]) for r in rows if r["Y"]}
    analytic = [line for line in fig.axes[0].get_lines() if line.get_linestyle() == "-"]
    assert len(analytic) == 2  # one curve each side of Y = 1
    for line in analytic:
        sides = {Y_of[x] > 1 for x in line.get_xdata()}
        assert len(sides) == 1
    assert fig.axes[0].get_ylabel() == r"relaxation length $\ell$ / $d$"
    # Tick labels: one per major tick, none on minor ticks (no overlap on log axes).
    for ax in fig.axes:
        fig.canvas.draw()
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                assert all(t.get_text() == "" for t in axis.get_minorticklabels())


def test_profile_titles_have_words_for_every_calibration_flag():
    """profiles.png (calibration.py) titles show flags in words: every flag the calibration can set
    (src/calibration, src/estimators) must have its words, or a raw name would be printed."""
    import ast
    import re

    text = (SOURCE / "src/io/plots/calibration.py").read_text()
    tree = ast.parse(text)
    words = next(ast.literal_eval(node.value) for node in ast.walk(tree)
                 if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "FLAG_WORDS")
    flags = set()
    for folder in ("src", "include"):
        for path in (SOURCE / folder).rglob("*.[ch]pp"):
            flags |= set(re.findall(r'flags\.(?:push_back|emplace_back)\("([a-z_]+)"', path.read_text()))
    assert flags, "no flags found: has the calibration's flag code moved?"
    assert flags <= set(words), sorted(flags - set(words))
    assert all("_" not in w for w in words.values())


def test_two_key_map_draws_status_and_the_threshold_curve(tmp_path):
    out = sweep(tmp_path, str(SOURCE / "data/scenes/incline.toml"), "--param", "incline.theta", "--from", "17",
                "--to", "21", "--steps", "3", "--param", "incline.h", "--from", "4", "--to", "20", "--steps", "5",
                "--set", "grid.n=201")
    spec = importlib.util.spec_from_file_location("sweep2d_plot", SOURCE / "src/io/plots/sweep2d.py")
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    rows, summary = m.read(out / "sweep.csv", out / "sweep.json")
    ya, xb, status = m.grid(rows, "incline.theta", "incline.h", lambda r: r["status"])
    assert ya == [17, 19, 21] and xb == [4, 8, 12, 16, 20]  # the transition rows are not grid points
    for theta, line in zip(ya, status):  # static below h_stop(theta), flowing above
        stop = math.pi / 2 * math.sqrt(8.08 / (math.tan(math.radians(theta)) / 0.267 - 1))
        assert line == ["static" if h < stop else "flowing" for h in xb]
    fig = m.figure(rows, summary)
    status_ax = fig.axes[0]
    curve = [line for line in status_ax.get_lines() if line.get_label() == "threshold (per row)"]
    assert len(curve) == 1
    expected = sorted((float(r["incline.theta"]), float(r["incline.h"])) for r in rows if r["status"] == "transition")
    assert list(curve[0].get_xdata()) == [e[1] for e in expected]
    assert status_ax.get_xlabel() == "incline.h" and status_ax.get_ylabel() == "incline.theta"
