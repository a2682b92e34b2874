"""Scene.set (issue 28): a scene is a value, an override is checked when it is made, a failed one
leaves no trace, and numpy scalars are numbers; a sweep refused at one value says which.

Run by ctest (label `python`) with PYTHONPATH=build/python and NLRHEO_SOURCE_DIR.
"""
import os
import pathlib

import numpy
import pytest

import nlrheo

SOURCE = pathlib.Path(os.environ["NLRHEO_SOURCE_DIR"])
CELL = str(SOURCE / "data/scenes/shear_cell_frictional.toml")
TINY_DEM = str(SOURCE / "data/scenes/dem_tiny.toml")


def test_set_returns_a_new_scene_and_leaves_the_original_unchanged():
    base = nlrheo.Scene.from_file(CELL).set("grid.n", 201)
    a = base.set("rheology.nu", 0)
    b = base.set("rheology.nu", 8.08)
    assert a is not b and a is not base
    assert base.overrides == ["grid.n=201"]
    assert a.resolved()["rheology"]["nu"] == 0
    assert b.resolved()["rheology"]["nu"] == 8.08
    assert "nu" not in base.overrides[0]
    # a is solved with nu = 0 (the local law), b with 8.08: different profiles.
    ua, ub = nlrheo.solve(a).u, nlrheo.solve(b).u
    assert not numpy.array_equal(ua, ub)


def test_an_unknown_key_raises_at_set_naming_it_and_the_nearest_key():
    base = nlrheo.Scene.from_file(CELL)
    with pytest.raises(nlrheo.InputError) as e:
        base.set("cell.Yb", 0.8)
    message = str(e.value)
    assert not message.startswith("--set:"), message
    assert "unknown key 'cell.Yb'" in message and "did you mean 'cell.Y_b'" in message, message
    # The same check for a DEM scene, by the DEM's own keys.
    with pytest.raises(nlrheo.InputError, match="did you mean 'run.t_average'"):
        nlrheo.Scene.from_file(TINY_DEM).set("run.t_averag", 3)


def test_a_bad_value_raises_at_set_with_the_command_lines_rule():
    with pytest.raises(nlrheo.InputError, match=r"rheology.alpha = -1: must be > 0"):
        nlrheo.Scene.from_file(CELL).set("rheology.alpha", -1)


def test_a_failed_set_leaves_no_trace():
    base = nlrheo.Scene.from_file(CELL).set("grid.n", 201)
    with pytest.raises(nlrheo.InputError):
        base.set("cell.Yb", 0.8)
    assert base.overrides == ["grid.n=201"]
    assert nlrheo.solve(base.set("cell.Y_b", 0.8)).status == "flowing"
    assert nlrheo.solve(base).status in ("flowing", "static")


def test_numpy_scalars_are_numbers():
    base = nlrheo.Scene.from_file(CELL)
    s = base.set("grid.n", numpy.int64(501)).set("cell.Y_b", numpy.float64(0.8)).set("cell.P_w", numpy.float32(0.5))
    resolved = s.resolved()
    assert resolved["grid"]["n"] == 501
    assert resolved["cell"]["Y_b"] == 0.8
    assert resolved["cell"]["P_w"] == 0.5
    assert nlrheo.solve(s).u.size == 501
    # The same inside a dict scene.
    tables = {"rheology": {"law": "power", "mu_c": 0.267, "b": 1.148, "alpha": numpy.float64(1.0), "nu": 8.08},
              "cell": {"Y_b": 0.8, "P_w": 0.6}, "grid": {"n": numpy.int32(301)}}
    assert nlrheo.Scene.from_dict(tables).resolved()["grid"]["n"] == 301


def test_a_dict_scene_can_be_completed_key_by_key():
    # Not readable until its last required key is set: each set before it is deferred, not refused.
    partial = nlrheo.Scene.from_dict({"rheology": {"law": "power", "mu_c": 0.267, "b": 1.148, "alpha": 1.0}})
    s = partial.set("rheology.nu", 8.08).set("cell.P_w", 0.6).set("cell.Y_b", 0.8).set("grid.n", 201)
    assert nlrheo.solve(s).status == "flowing"


def test_a_sweep_that_fails_at_one_value_says_which():
    # P_w = 0.9 puts Y = 1 at the local walls (Y_b = 0.9): that value is refused, by its place.
    with pytest.raises(nlrheo.InputError, match=r"^at cell.P_w = 0.9 \(value 3 of 3\): boundary.bottom.type"):
        nlrheo.sweep(nlrheo.Scene.from_file(CELL), "cell.P_w", [0.3, 0.6, 0.9])
