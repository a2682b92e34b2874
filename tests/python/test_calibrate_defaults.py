"""nlrheo.calibrate with its defaults recovers the law of exact profiles (issue 28), as
`nlrheo calibrate` does (tests/cli/test_calibrate_defaults.cpp): the paper's cell with strong
buffers (P_w = 0.5), where holding mu(I) at the sinh-fit fit gave a wrong law."""
import os
import pathlib

import pytest

import nlrheo

SOURCE = pathlib.Path(os.environ["NLRHEO_SOURCE_DIR"])
CELL = str(SOURCE / "data/scenes/shear_cell_frictional.toml")
LAW = {"mu_c": 0.267, "b": 1.148, "alpha": 1.0, "nu": 8.08}


def test_default_calibration_of_buffered_cells_gives_back_the_law(tmp_path):
    base = nlrheo.Scene.from_file(CELL).set("cell.P_w", 0.5)
    inputs = []
    for Y_b in (0.7, 0.8, 0.9, 1.1, 1.2, 1.3):
        out = tmp_path / f"Y{Y_b}"
        nlrheo.solve(base.set("cell.Y_b", Y_b)).write(out)
        meta = f'tau = {Y_b * LAW["mu_c"]!r}\nP_b = 1\nP_w = 0.5\nH = 45\nDelta = 5\nvelocity_column = "u"\n'
        (out / "profile.csv.meta.toml").write_text(meta)
        inputs.append(out / "profile.csv")
    with pytest.warns(UserWarning, match=r"mu\(I\) fit from the sinh fits not determined"):
        cal = nlrheo.calibrate(inputs)
    assert cal["options"]["nonlinear"] == "all"
    for key, exact in LAW.items():
        assert cal[key]["value"] == pytest.approx(exact, rel=1e-6), key
    assert cal["mu_fit"]["determined"] is False
