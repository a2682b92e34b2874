"""The Python module against the command line: the same scene gives the same files to the last
byte, the same errors, the same sweep, the same DEM run and calibration; the GIL is released.

Run by ctest (label `python`) with PYTHONPATH=build/python, NLRHEO_BINARY and NLRHEO_SOURCE_DIR.
"""
import json
import os
import pathlib
import subprocess
import threading
import tomllib

import numpy
import pytest

import nlrheo

SOURCE = pathlib.Path(os.environ["NLRHEO_SOURCE_DIR"])
BINARY = os.environ["NLRHEO_BINARY"]
CELL = str(SOURCE / "data/scenes/shear_cell_frictional.toml")
TINY_DEM = str(SOURCE / "data/scenes/dem_tiny.toml")


def cli(*args, expect=0):
    p = subprocess.run([BINARY, *args], capture_output=True, text=True)
    assert p.returncode == expect, p.stderr
    return p


def same_files(a, b, names):
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n


def without(d, *keys):
    return {k: v for k, v in d.items() if k not in keys}


def test_solve_writes_the_files_the_command_line_writes(tmp_path):
    cli("solve", CELL, "--set", "cell.P_w=0.4", "--set", "cell.Y_b=0.8", "--no-plot", "-q", "-o", str(tmp_path / "cli"))
    r = nlrheo.solve(nlrheo.Scene.from_file(CELL).set("cell.P_w", 0.4).set("cell.Y_b", 0.8))
    assert r.status == "flowing"
    r.write(tmp_path / "py")
    same_files(tmp_path / "cli", tmp_path / "py", ["profile.csv", "summary.json"])
    # The arrays are the columns of profile.csv, printed to round trip.
    lines = [l for l in (tmp_path / "cli/profile.csv").read_text().splitlines() if not l.startswith("#")]
    names = lines[0].split(",")
    table = numpy.array([[float(x) for x in l.split(",")] for l in lines[1:]])
    for k, name in enumerate(names):
        assert numpy.array_equal(getattr(r, name), table[:, k]), name
    assert r.summary["status"] == "flowing" and r.fit["ell"] > 0


def test_a_dict_scene_is_the_same_scene_as_its_file():
    with open(CELL, "rb") as f:
        tables = tomllib.load(f)
    a = nlrheo.solve(nlrheo.Scene.from_file(CELL))
    b = nlrheo.solve(nlrheo.Scene.from_dict(tables))
    for name in a.columns:
        assert numpy.array_equal(a.columns[name], b.columns[name]), name


def test_bad_input_raises_input_error_with_the_command_lines_message(tmp_path):
    p = cli("solve", CELL, "--set", "rheology.alpha=-1", "--no-plot", "-o", str(tmp_path / "x"), expect=2)
    with pytest.raises(nlrheo.InputError) as e:
        nlrheo.solve(nlrheo.Scene.from_file(CELL).set("rheology.alpha", -1))
    assert p.stderr.strip() == f"nlrheo: error: {e.value}"
    assert "rheology.alpha" in str(e.value)
    with pytest.raises(nlrheo.InputError):
        nlrheo.Scene.from_file(SOURCE / "no/such/scene.toml")
    with pytest.raises(nlrheo.InputError):
        nlrheo.solve(nlrheo.Scene.from_file(CELL).set("cell.Y_bb", 0.8))  # misspelt: never a silent default
    assert issubclass(nlrheo.InputError, nlrheo.Error) and issubclass(nlrheo.NumericalError, nlrheo.Error)
    assert not (tmp_path / "x" / "summary.json").exists()


def test_a_sweep_equals_nlrheo_sweep(tmp_path):
    values = [0.6, 0.8, 0.95, 1.2, 1.6]
    cli("sweep", CELL, "--set", "cell.P_w=0.4", "--param", "cell.Y_b", "--values", ",".join(map(str, values)),
        "--no-plot", "-q", "-o", str(tmp_path / "cli"))
    calls = []
    scene = nlrheo.Scene.from_file(CELL).set("cell.P_w", 0.4)
    s = nlrheo.sweep(scene, "cell.Y_b", values, progress=lambda d, t: calls.append((d, t)))
    s.write(tmp_path / "py")
    same_files(tmp_path / "cli", tmp_path / "py", ["sweep.csv"])
    a = json.loads((tmp_path / "cli/sweep.json").read_text())
    b = json.loads((tmp_path / "py/sweep.json").read_text())
    assert without(a, "seconds") == without(b, "seconds")  # seconds: wall time of each run
    assert len(s) >= len(values) and s["status"][0] == "flowing"
    assert numpy.isfinite(s["ell_fit"][0]) and calls[-1][0] == calls[-1][1]


def test_a_solve_in_a_thread_does_not_block_another_python_thread():
    # With the GIL held through the C++ call the main thread would not run at all while the
    # sweep is inside it; released, it counts millions. The margin is five orders of magnitude.
    scene = nlrheo.Scene.from_file(CELL).set("cell.P_w", 0.4)
    done = []
    worker = threading.Thread(target=lambda: done.append(nlrheo.sweep(scene, "cell.Y_b", numpy.linspace(0.5, 2, 201))))
    count = 0
    worker.start()
    while worker.is_alive():
        count += 1
    worker.join()
    assert len(done) == 1 and len(done[0]) >= 201
    assert count > 10000


def test_dem_run_equals_nlrheo_dem_and_reports_progress(tmp_path):
    sets = ["run.t_transient=2", "run.t_average=3", "run.sample_every=0.5", "measure.blocks=2"]
    args = [a for s in sets for a in ("--set", s)]
    cli("dem", TINY_DEM, *args, "--no-plot", "-o", str(tmp_path / "cli"))
    scene = nlrheo.Scene.from_file(TINY_DEM)
    for s in sets:
        key, value = s.split("=")
        scene = scene.set(key, float(value) if "." in value else int(value))  # run.json echoes them as written
    seen = []
    summary = nlrheo.dem.run(scene, tmp_path / "py", progress=lambda d, t: seen.append((d, t)))
    same_files(tmp_path / "cli", tmp_path / "py", ["profiles.csv"])
    a = json.loads((tmp_path / "cli/run.json").read_text())
    assert without(a, "performance", "written") == without(summary, "performance", "written")
    assert seen and seen[-1][0] == seen[-1][1]


def test_calibrate_equals_nlrheo_calibrate(tmp_path):
    inputs = sorted(str(p) for p in (SOURCE / "data/calibration/synthetic").iterdir() if p.suffix in (".csv", ".toml"))
    cli("calibrate", *inputs, "--no-plot", "-q", "-o", str(tmp_path / "cli"))
    cal = nlrheo.calibrate(inputs, tmp_path / "py")
    same_files(tmp_path / "cli", tmp_path / "py", ["calibration.json", "rheology.toml"])
    assert cal["nu"]["value"] > 0


def test_an_interrupted_dem_run_resumes_bit_for_bit(tmp_path):
    scene = nlrheo.Scene.from_file(TINY_DEM).set("run.t_transient", 2).set("run.t_average", 3)
    scene = scene.set("run.sample_every", 0.5).set("measure.blocks", 2).set("run.checkpoint_every", 1)
    whole = nlrheo.dem.run(scene, tmp_path / "whole")
    with pytest.raises(nlrheo.Error, match="interrupted"):
        nlrheo._core.dem_run(scene._source, str(tmp_path / "cut"), False, 1, False, None, 3000)
    resumed = nlrheo.dem.run(None, tmp_path / "cut", resume=True)
    same_files(tmp_path / "whole", tmp_path / "cut", ["profiles.csv"])
    assert resumed["steps"]["done"] == whole["steps"]["done"]
