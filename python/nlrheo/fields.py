"""The 2D results of ``nlrheo.solve``: field2d scenes and the coupled flows (split_bottom, channel).

The arrays are the columns of the command line's field.csv, made by the same C++ tables
(python/src/solve2d.cpp), shaped onto the grid: node or cell (i, j) is row ``j * n_x + i`` of
field.csv, so ``fields[name][j, i]`` sits at ``x[i]``, ``z[j]``.
"""
import json

import numpy

# summary.json keys that are also attributes (r.shear_zone, r.torque on a split bottom; r.flux,
# r.force, r.u_surface_centre on a channel), present where the summary has them.
_SUMMARY_ATTRIBUTES = ("shear_zone", "torque", "flux", "force", "u_surface_centre", "split_radius_on_grid")


class FieldResult:
    """One steady 2D solve.

    ``fields[name]``: a 2D numpy array of shape ``(n_z, n_x)`` for every column of field.csv
    (``I``, ``P``, ``mu`` or ``Y``, ``u`` or ``omega``..., the coordinates too).
    ``x``, ``z``: the grid's axes (1D, lengths n_x and n_z). ``x_name`` says what x is: ``"x"``
    for field2d, ``"r"`` (the radius) for split_bottom, ``"y"`` (across the channel) for channel;
    that name is an attribute too (``r.r`` on a split bottom is ``r.x``).
    ``summary``: summary.json's dict; its results are attributes too: ``shear_zone`` and
    ``torque`` (split_bottom), ``flux``, ``force`` and ``u_surface_centre`` (channel).
    ``surface``: the coupled flows' surface.csv columns as 1D arrays (None for field2d).
    """

    def __init__(self, core):
        self._core = core
        self.status = core.status
        self.message = core.message
        self.n_x, self.n_z = core.n_x, core.n_z
        columns = core.columns()
        names = list(columns)
        self.x_name, self.z_name = names[0], names[1]
        self.fields = {name: numpy.asarray(col).reshape(self.n_z, self.n_x) for name, col in columns.items()}
        self.x = self.fields[self.x_name][0, :].copy()
        self.z = self.fields[self.z_name][:, 0].copy()
        self.summary = json.loads(core.summary_json())
        self.surface = None
        if hasattr(core, "surface"):
            self.surface = {name: numpy.asarray(col) for name, col in core.surface().items()}

    def __getattr__(self, name):
        # Only for names that are not set in __init__ (x_name may not be set yet while unpickling).
        if name.startswith("_") or "x_name" not in self.__dict__:
            raise AttributeError(name)
        if name == self.x_name:
            return self.x
        if name in _SUMMARY_ATTRIBUTES and name in self.summary:
            return self.summary[name]
        raise AttributeError(name)

    def __repr__(self):
        return f"<nlrheo.FieldResult {self.status}: {self.n_x} x {self.n_z} ({self.x_name}, {self.z_name})>"

    def write(self, out, plot=False):
        """field.csv, field.vtr, summary.json (surface.csv for the coupled flows; field.png with
        ``plot``), byte for byte as `nlrheo solve` writes them."""
        return self._core.write(str(out), plot)
