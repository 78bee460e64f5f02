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
* :mod:`.report`, :mod:`.report_figures` — ``report.html``, the run's
  interactive report (Plotly, self-contained: :mod:`.html`), also for several
  runs overlaid (``tfcosim report``); :mod:`.index` — a study's
  ``index.html``; :mod:`.simreport` — the report of ``tfcosim simulate``.

Line plots are decimated to about :data:`MAX_POINTS` points per series
(min/max of each bucket kept, so peaks survive); every file is written
atomically. Importing this package does not import matplotlib, and its
public names are imported on first use (``tfcosim simulate`` writes its
report without importing the mission's modules).
"""
from ..util.lazy import lazy_attributes

_LAZY = {**dict.fromkeys(("DPI", "MAX_POINTS", "decimate", "figure_title", "new_figure", "pyplot", "save"),
                         "common"),
         **dict.fromkeys(("FEATURE_CASES", "plot_run", "prepare_run", "render_run"), "mission"),
         **dict.fromkeys(("PlotWorker", "start_worker"), "worker")}

__all__ = ["plot_run", "prepare_run", "render_run", "start_worker", "PlotWorker", "FEATURE_CASES",
           "figure_title", "decimate", "new_figure", "save", "pyplot", "MAX_POINTS", "DPI"]

__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals(), __all__)
