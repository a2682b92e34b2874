"""The 2D DEM from Python: ``nlrheo.dem.run(scene, out)`` is `nlrheo dem SCENE -o OUT`."""
import json

from . import _core


def run(scene, out, progress=None, resume=False, threads=1, plot=False):
    """Runs the DEM job of ``scene`` into the run folder ``out`` and returns run.json's dict.

    ``progress(steps_done, steps_total)`` is called as the job advances. ``resume=True`` continues
    an interrupted run from ``out``'s checkpoint (``scene`` may then be None), bit for bit as an
    uninterrupted one. Results do not depend on ``threads``.
    """
    source = None if scene is None else scene._source
    return json.loads(_core.dem_run(source, str(out), resume, threads, plot, progress))
