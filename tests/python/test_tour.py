"""examples/tour.ipynb: committed without outputs, and it runs top to bottom (with the kernel of
this interpreter, so against the nlrheo this pytest imports). Skipped where Debian's nbclient,
nbformat or ipykernel are missing (scripts/setup.sh installs them)."""
import json
import os
import pathlib
import sys

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

TOUR = pathlib.Path(os.environ["NLRHEO_SOURCE_DIR"]) / "examples" / "tour.ipynb"


def test_the_tour_is_committed_without_outputs():
    nb = nbformat.read(TOUR, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.outputs == [] and c.execution_count is None for c in code)


def test_the_tour_runs(tmp_path, monkeypatch):
    # The kernel is this interpreter (a kernel spec made here: Debian's "python3" spec runs
    # /usr/bin/python3, which does not see a venv's nlrheo); plots are the kernel's inline images.
    spec = tmp_path / "jupyter" / "kernels" / "nlrheo-tour"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "nlrheo tour", "language": "python"}))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    monkeypatch.delenv("MPLBACKEND", raising=False)
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # ipykernel's debugger notice on stderr
    nb = nbformat.read(TOUR, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=60, kernel_name="nlrheo-tour",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # CellExecutionError, with the cell and its traceback, if a cell fails
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert any("nlrheo " in "".join(o.get("text", "")) for o in outputs)  # the first cell's print ran
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 4  # one figure per step: profile, sweep, 2D field, split bottom
