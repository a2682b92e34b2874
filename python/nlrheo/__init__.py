"""nlrheo from Python: the non-local rheology solver, sweeps, the DEM and the calibration.

The same scenes as the command line (TOML files, or their tables as dicts), the same validation
and messages, the same output files. Errors: ``nlrheo.InputError`` where the command line exits 2
(the message names the key, the value and the rule), ``nlrheo.NumericalError`` where it exits 3,
both subclasses of ``nlrheo.Error``. Solves, sweeps, DEM steps and fits release the GIL.

    import nlrheo
    base = nlrheo.Scene.from_file("data/scenes/shear_cell_frictional.toml")
    scene = base.set("cell.Y_b", 0.8)  # a new scene; base is unchanged (a scene is a value)
    r = nlrheo.solve(scene)            # r.z, r.I, r.u ... as numpy arrays; r.summary a dict
    s = nlrheo.sweep(scene, "cell.Y_b", numpy.linspace(0.5, 2, 31))   # s["ell_fit"] ...
    r.write("out/")                    # profile.csv and summary.json as `nlrheo solve` writes them
    f = nlrheo.solve(nlrheo.Scene.example("split_bottom"))  # 2D: f.fields["I"], f.x (= f.r), f.z

Installed by `pip install .` (docs/python.md), or found after the README's build with
``PYTHONPATH=build/python``. The example scenes (data/scenes/*.toml) ship inside the package:
``nlrheo.example_scenes()`` lists them, ``Scene.example(name)`` reads one.
"""
import json
import math
import pathlib

from . import _core
from ._core import Error, InputError, NumericalError
from .fields import FieldResult

__all__ = ["Scene", "solve", "sweep", "dem", "calibrate", "example_scenes", "Error", "InputError",
           "NumericalError", "SolveResult", "FieldResult", "SweepResult", "__version__"]

#: The program's version, as `nlrheo --version` prints it (project() in CMakeLists.txt).
__version__ = _core.__version__
#: The git revision the module was built from (summary.json's "git_revision").
git_revision = _core.git_revision

_SCENES = pathlib.Path(__file__).resolve().parent / "scenes"


def example_scenes():
    """The names of the example scenes shipped with the package (data/scenes/*.toml)."""
    return sorted(p.stem for p in _SCENES.glob("*.toml"))


def _plain(value):
    """numpy scalars (np.int64(501), np.float64, np.bool_) and 0-d arrays as the Python values they
    hold, recursively through lists, tuples and dicts: they are numbers to a user, whatever their type."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    # np.float64 is a float, but its repr is "np.float64(0.1)" under numpy 2: converted too.
    if type(value).__module__ == "numpy" and getattr(value, "ndim", None) == 0:
        return value.item()
    return value


def _toml_literal(value):
    """A Python value as the right-hand side of a --set override."""
    value = _plain(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)  # the shortest string that reads back as the same double
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_literal(v) for v in value) + "]"
    raise InputError(f"{value!r}: a scene value must be a number, a bool, a string or a list")


class Scene:
    """A scene: a TOML file or its tables as a dict, with ``set`` overrides applied in order.

    A scene is a value: ``set`` returns a new scene and never changes the one it is called on, so
    ``a = base.set("rheology.nu", 0); b = base.set("rheology.nu", 8.08)`` are two scenes."""

    def __init__(self, source):
        self._source = source

    @classmethod
    def from_file(cls, path):
        return cls(_core.SceneSource.from_file(str(path)))

    @classmethod
    def example(cls, name):
        """An example scene shipped with the package: ``Scene.example("shear_cell_frictional")``
        is data/scenes/shear_cell_frictional.toml (the names: ``nlrheo.example_scenes()``)."""
        path = _SCENES / f"{name}.toml"
        if not path.is_file():
            raise InputError(f"example scene {name!r}: not one of the package's scenes "
                             f"({', '.join(example_scenes())})")
        return cls.from_file(path)

    @classmethod
    def from_dict(cls, tables):
        """``{"scene": {"geometry": "shear_cell"}, "cell": {"Y_b": 0.8}, ...}``."""
        return cls(_core.SceneSource.from_dict(_plain(tables)))

    def set(self, key, value):
        """A new scene with ``section.key`` overridden (as ``--set section.key=value``).

        Checked here: InputError, with the command line's message, for a key the scene does not
        read (naming the nearest one that it does) or a value that breaks the key's rule; this
        scene is unchanged either way. (A scene that cannot be read yet, e.g. a dict still missing
        a required key, is checked when it can, at the latest by ``solve``.)"""
        return Scene(self._source.with_override(f"{key}={_toml_literal(value)}"))

    @property
    def overrides(self):
        return list(self._source.overrides)

    def resolved(self):
        """Every key the solver reads, with the value it would use (defaults included)."""
        return json.loads(self._source.resolved())


class SolveResult:
    """One steady profile: arrays ``z`` (or ``r``), ``P``, ``Y``, ``I``, ``gamma_dot``, ``u`` (or
    ``omega``, ``u_theta``), ``status``, ``message``, the ``summary`` dict (summary.json) and its
    ``fit``."""

    def __init__(self, core):
        self._core = core
        self.status = core.status
        self.message = core.message
        self._columns = self._summary = None

    @property
    def columns(self):
        """The columns of profile.csv as numpy arrays, by name (made on first use)."""
        if self._columns is None:
            self._columns = dict(self._core.columns())
        return self._columns

    @property
    def summary(self):
        """summary.json as a dict (made on first use)."""
        if self._summary is None:
            self._summary = json.loads(self._core.summary_json())
        return self._summary

    @property
    def fit(self):
        """The paper's sinh fit of the bulk (summary.json "fit"), None where there is none."""
        return self.summary.get("fit")

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        columns = self.columns
        if name in columns:
            return columns[name]
        raise AttributeError(name)

    def write(self, out, plot=False):
        """profile.csv and summary.json (profile.png with ``plot``), byte for byte as `nlrheo solve`."""
        return self._core.write(str(out), plot)


class SweepResult:
    """The rows of a sweep: ``result[column]`` is a numpy array for every column of sweep.csv
    (``status`` a list of str); ``summary`` is sweep.json's dict."""

    def __init__(self, core):
        import csv
        import io

        import numpy

        self._core = core
        self.summary = json.loads(core.summary_json())
        rows = list(csv.reader(io.StringIO(core.csv())))
        self.names = rows[0]
        self._columns = {}
        for k, name in enumerate(self.names):
            cells = [row[k] for row in rows[1:]]
            if name == "status":
                self._columns[name] = cells
            else:
                self._columns[name] = numpy.array([float(c) if c else math.nan for c in cells])

    def __getitem__(self, name):
        return self._columns[name]

    def __len__(self):
        return len(self._columns["status"])

    def write(self, out, plot=False):
        """sweep.csv and sweep.json (sweep.png with ``plot``), as `nlrheo sweep` writes them."""
        return self._core.write(str(out), plot)


def solve(scene):
    """Solves the scene as `nlrheo solve` does. A 1D geometry gives a SolveResult (profiles as 1D
    arrays); ``field2d``, ``split_bottom`` and ``channel`` give a FieldResult (fields as 2D arrays,
    nlrheo/fields.py). InputError for a bad scene, NumericalError if the solver fails."""
    core = _core.solve(scene._source)
    if isinstance(core, _core.SolveResult):
        return SolveResult(core)
    return FieldResult(core)


def sweep(scene, param, values, progress=None):
    """`nlrheo sweep`: one solve per value of ``param`` with continuation (every value validated
    first); ``progress(done, total)`` is called after each row."""
    return SweepResult(_core.sweep(scene._source, param, [float(v) for v in values], progress))


def calibrate(inputs, out=None, *, alpha=None, mu_only=False, all_flowing=False, include_degenerate=False,
              rheology=None, wall_exclusion=1.0, nonlinear_fit=None, nu_estimator="auto", plot=False):
    """`nlrheo calibrate`: mu(I) and nu from DEM run folders or profile files; the calibration.json
    dict. With ``out`` the calibration folder is written as the command line writes it.
    ``nonlinear_fit``: "all" (the default; "nu" with ``rheology``) or "nu", as --nonlinear-fit.
    calibration.json's warnings are issued as UserWarning, as the command line prints them."""
    return json.loads(_core.calibrate([str(p) for p in inputs], None if out is None else str(out), alpha, mu_only,
                                      all_flowing, include_degenerate, None if rheology is None else str(rheology),
                                      wall_exclusion, nonlinear_fit, nu_estimator, plot))


from . import dem  # noqa: E402  (needs Scene above)
