"""2D from Python: nlrheo.solve on field2d scenes and on the coupled flows (split_bottom, channel)
gives the fields as 2D arrays equal to the command line's field.csv, summary values as in
summary.json, and InputError with the command line's message for bad input.

Small grids (a fraction of a second each); the scenes are the package's own (Scene.example), the
same files as data/scenes/ (test_installed.py checks that).
"""
import json
import os
import pathlib
import subprocess

import numpy
import pytest

import nlrheo

BINARY = os.environ["NLRHEO_BINARY"]
# Coarse grids of the shipped scenes: every case below runs in well under a second.
CASES = {
    "field2d_shear_band": {"grid.n_x": 41, "grid.n_z": 20},
    "split_bottom": {"grid.n_r": 60, "grid.n_z": 12},
    "channel": {"grid.n_y": 20, "grid.n_z": 10},
}
X_NAME = {"field2d_shear_band": "x", "split_bottom": "r", "channel": "y"}


def scene_of(name):
    scene = nlrheo.Scene.example(name)
    for key, value in CASES[name].items():
        scene = scene.set(key, value)
    return scene


def cli_solve(name, out, expect=0, extra=()):
    sets = [a for k, v in CASES[name].items() for a in ("--set", f"{k}={v}")]
    path = str(nlrheo.Scene.example(name)._source.path)
    p = subprocess.run([BINARY, "solve", path, *sets, *extra, "--no-plot", "-q", "-o", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == expect, p.stderr
    return p


def read_csv(path):
    """A CSV as the command line writes it: '#' lines (if any) are comments, then the header."""
    lines = [l for l in pathlib.Path(path).read_text().splitlines() if l and not l.startswith("#")]
    names = lines[0].split(",")
    table = numpy.array([[float(x) for x in l.split(",")] for l in lines[1:]])
    return {name: table[:, k] for k, name in enumerate(names)}


def without_timings(summary):
    """The summary less its wall times, the process's malloc (the program restarts itself with
    huge pages, the Python module does not: docs/numerics.md#huge-pages) and what only the CLI's
    files carry: the input file's name ("source") and field.csv's row order ("field_csv")."""
    s = json.loads(json.dumps(summary))
    s["solver"].pop("seconds", None)
    s["solver"].pop("malloc_huge_pages", None)
    for level in s["solver"].get("levels", []):
        level.pop("seconds", None)
    s.pop("source", None)
    s.pop("field_csv", None)
    return s


@pytest.mark.parametrize("name", sorted(CASES))
def test_fields_are_2d_arrays_equal_to_the_command_lines_field_csv(name, tmp_path):
    r = nlrheo.solve(scene_of(name))
    assert isinstance(r, nlrheo.FieldResult) and r.status in ("flowing", "static")
    n_x, n_z = r.n_x, r.n_z
    assert n_x > 1 and n_z > 1
    assert r.fields["I"].shape == (n_z, n_x) == (len(r.z), len(r.x))
    assert numpy.all(numpy.diff(r.x) > 0) and numpy.all(numpy.diff(r.z) > 0)
    assert r.x_name == X_NAME[name] and getattr(r, r.x_name) is r.x
    # The coordinates of node (i, j) are x[i], z[j].
    assert numpy.array_equal(r.fields[r.x_name], numpy.broadcast_to(r.x, (n_z, n_x)))
    assert numpy.array_equal(r.fields["z"], numpy.broadcast_to(r.z[:, None], (n_z, n_x)))

    cli_solve(name, tmp_path / "cli")
    table = read_csv(tmp_path / "cli" / "field.csv")
    assert list(table) == list(r.fields)  # the same columns, in field.csv's order
    for column, values in table.items():
        assert numpy.array_equal(r.fields[column].ravel(), values), column  # row j * n_x + i
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert without_timings(r.summary) == without_timings(cli_summary)
    assert scene_of(name).resolved() == cli_summary["scene"]  # every key read, defaults included

    # write() is `nlrheo solve`'s folder: the same field.csv to the byte.
    r.write(tmp_path / "py")
    assert (tmp_path / "py" / "field.csv").read_bytes() == (tmp_path / "cli" / "field.csv").read_bytes()


def test_split_bottom_gives_the_radius_the_surface_the_shear_zone_and_the_torque(tmp_path):
    r = nlrheo.solve(scene_of("split_bottom"))
    assert r.r is r.x and r.x[0] > 0 and r.x[-1] < 60  # cell centres inside the cylinder, R = 60
    assert "omega" in r.fields and r.fields["omega"].shape == (r.n_z, r.n_x)
    assert r.shear_zone == r.summary["shear_zone"] and r.torque == r.summary["torque"]
    assert r.shear_zone["r_c"] is not None and 0 < r.shear_zone["r_c"] < 60
    assert abs(r.torque["balance_error"]) < 1e-6
    cli_solve("split_bottom", tmp_path / "cli")
    surface = read_csv(tmp_path / "cli" / "surface.csv")
    assert list(surface) == list(r.surface)
    for column, values in surface.items():
        assert numpy.array_equal(r.surface[column], values), column
    with pytest.raises(AttributeError):
        r.flux  # a channel's result, not a split bottom's


def test_channel_gives_the_flux():
    r = nlrheo.solve(scene_of("channel"))
    assert r.x_name == "y" and r.flux == r.summary["flux"] and r.flux > 0
    assert r.u_surface_centre == pytest.approx(r.fields["u"][-1, -1])


@pytest.mark.parametrize("name,key,value", [("split_bottom", "split_bottom.H", -1.0),
                                            ("channel", "channel.W", -1.0),
                                            ("field2d_shear_band", "grid.n_x", 1)])
def test_bad_2d_input_raises_input_error_with_the_command_lines_message(name, key, value, tmp_path):
    p = cli_solve(name, tmp_path / "x", expect=2, extra=("--set", f"{key}={value}"))
    with pytest.raises(nlrheo.InputError) as e:
        nlrheo.solve(scene_of(name).set(key, value))
    assert p.stderr.strip() == f"nlrheo: error: {e.value}"
    assert key in str(e.value)


def test_a_misspelt_2d_key_is_refused_at_set():
    with pytest.raises(nlrheo.InputError) as e:
        nlrheo.Scene.example("split_bottom").set("split_bottom.Rs", 30.0)
    assert "split_bottom.Rs" in str(e.value)


def test_a_failed_2d_solve_raises_numerical_error_with_the_command_lines_message(tmp_path):
    # One Newton step per level is not enough: the command line exits 3 with the same diagnosis.
    p = cli_solve("channel", tmp_path / "x", expect=3, extra=("--set", "solver.max_iterations=1"))
    with pytest.raises(nlrheo.NumericalError) as e:
        nlrheo.solve(scene_of("channel").set("solver.max_iterations", 1))
    assert p.stderr.startswith(f"nlrheo: failed: {e.value} (diagnostics in ")
