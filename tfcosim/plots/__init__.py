"""A run's PNG figures (matplotlib on the Agg canvas, never pyplot's GUI; never shown
interactively).

* :mod:`.mission` — the three figures of a run (``track.png``,
  ``profile.png``, ``timeseries.png``), each titled with what it shows
  (scenario, terrain, speed, engine, parameter sets, build):

  - ``track.png``: hill-shaded plan view of the seabed with the track
    (start, end, goal, the first seabed contact); for a long, thin track
    (its extent in one direction below a quarter of the other) an
    along-track elevation profile and the cross-track offset instead, since
    a plan view at true scale would be a thin strip;
  - ``profile.png``: vehicle, seabed and depth command along the track;
  - ``timeseries.png``: altitude and altitude error scaled to the settled
    phase (the initial descent is shaded and runs off the scale; the
    settle time is marked), pitch θ with its command θ_d and the stern
    plane δs, and the terrain feature case with its legend.
* :mod:`.worker` — a background process that imports matplotlib (and, with
  a processor to spare, lays the figures out) while the mission runs and
  draws the run's figures at its end.
* :mod:`.common` — figure, title, decimation, atomic PNG write (RGB when
  every pixel is opaque).

Line plots are decimated to about :data:`MAX_POINTS` points per series
(min/max of each bucket kept, so peaks survive); every file is written
atomically. Importing this package does not import matplotlib.
"""
from .common import DPI, MAX_POINTS, decimate, figure_title, new_figure, pyplot, save
from .mission import FEATURE_CASES, plot_run, prepare_run, render_run
from .worker import PlotWorker, start_worker

__all__ = ["plot_run", "prepare_run", "render_run", "start_worker", "PlotWorker", "FEATURE_CASES",
           "figure_title", "decimate", "new_figure", "save", "pyplot", "MAX_POINTS", "DPI"]
