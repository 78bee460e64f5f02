"""One mission of the terrain-following system: scenario -> engine -> result
files (``results.csv``, ``summary.json``, plots).

This layer knows our system (component names, the terrain parameter, the
mission geometry); :mod:`tfcosim.cosim.master` and :mod:`tfcosim.engines` do not.
``run_mission`` is what ``tfcosim run`` calls; the studies and the Monte
Carlo call it too. The pieces it puts together: :mod:`tfcosim.mission.runconfig`
(options -> overrides), :mod:`tfcosim.build.cache` (which SSP),
:mod:`tfcosim.mission.scenarios` (the mission table), :mod:`tfcosim.mission.outdir` (the
output folder, signals), :mod:`tfcosim.mission.sink` (recording, the goal
and contact monitor), :mod:`tfcosim.engines` (the engine).
"""
from __future__ import annotations

import math
import shutil
import tempfile
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from . import holes, scenarios
from ..build.cache import build_info, build_key, default_ssp_path, ensure_built
from ..util.cache import cache_dir
from ..engines.registry import RUN_ENGINES, get_engine
from ..cosim.errors import RunOutcome
from .geometry import start_depth_above, terrain_geometry
from .sink import EVAL_COLUMNS, ResultSink, fmu_resource_dirs, mission_monitor
from .outdir import (RUN_FILES, Interrupted, check_out, clear_old_results, interrupt_reason, remove_if_empty,
                     signal_exit_code, signals)
from ..util.files import make_out_dir, new_run_dir, write_json
from .runconfig import (BASE_STEP, RunConfig, RunError, RunResult, SetupError, is_file_spec, overrides,
                        parse_set, parse_xy, rate_to_step, stop_time)

__all__ = ["RunConfig", "RunResult", "run_mission", "parse_set", "parse_xy", "ENGINES", "SCENARIOS",
           "default_ssp_path", "ensure_built", "build_key", "cache_dir", "RunError", "SetupError",
           "Interrupted", "signal_exit_code", "RUN_FILES", "RunOutcome"]

ENGINES = RUN_ENGINES
#: scenario name -> parameter set(s) inside the SSP; None = the archive's own bindings
#: (the scenario table is :mod:`tfcosim.mission.scenarios`; this mapping is kept for callers)
SCENARIOS = {s.name: (None if not s.parameter_sets else
                      s.parameter_sets[0] if len(s.parameter_sets) == 1 else list(s.parameter_sets))
             for s in scenarios.SCENARIOS.values()}
START_ALTITUDE_M = scenarios.START_ALTITUDE_M
#: the components a mission SSP has (``tfcosim simulate`` runs any other)
MISSION_COMPONENTS = ("vehicle", "sounders", "extractor", "controller")
STOP_TIME_MARGIN = scenarios.STOP_TIME_MARGIN
#: the PNGs of a run with plots (:data:`tfcosim.plots.mission.FIGURES`), linked from report.html
_PNGS = ("track.png", "profile.png", "timeseries.png")


def run_mission(cfg: RunConfig, out_dir: Optional[Path] = None) -> RunResult:
    """Run one mission and write ``results.csv``, ``summary.json`` and plots.

    Raises :class:`RunError`, :class:`~tfcosim.cosim.master.MasterError` or
    :class:`~tfcosim.ssp.SspError` for bad input before anything runs; a
    failure during the run is reported in the result (status != "ok") with
    the partial results written. Status ``collided`` when the vehicle
    touched the seabed (clearance below the hull radius): by default the
    run ends there; ``cfg.stop_on_contact=False`` keeps flying, the status
    is ``collided`` all the same. SIGTERM and SIGHUP are handled as Ctrl-C:
    status ``interrupted``, partial results kept.
    """
    with signals():
        return _run_mission(cfg, out_dir)


@dataclass
class _Mission:
    """What the steps of :func:`_run_mission` hand on to each other."""

    cfg: RunConfig
    out_dir: Path
    tmp: Path
    engine: object = None
    scen: object = None
    ssp_path: Optional[Path] = None
    start_xy: Optional[tuple] = None
    goal_xy: Optional[tuple] = None
    psets: list = field(default_factory=list)
    desc: object = None
    ov: dict = field(default_factory=dict)
    steps: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    seabed: object = None
    terrain: str = ""
    stop: float = 0.0
    h_d: float = 0.0
    floor: float = 0.0
    warnings: list = field(default_factory=list)
    goal: tuple = ()
    sink: Optional[ResultSink] = None
    plotter: object = None


def _run_mission(cfg: RunConfig, out_dir: Optional[Path]) -> RunResult:
    """The mission as a pipeline: resolve the options and the build, set up the
    system and its terrain, plan (geometry, stop time, pre-flight checks),
    fly the engine into the result sink, evaluate, write, plot."""
    m = _Mission(cfg, Path(out_dir) if out_dir else new_run_dir(), Path(tempfile.mkdtemp(prefix="tfcosim_ssp_")))
    try:
        _resolve(m)
        if cfg.plots:      # imports matplotlib while the mission runs; without plots nothing of it is loaded
            from ..plots.worker import start_worker
            m.plotter = start_worker()
        _set_up_system(m)
        _load_terrain(m)
        _plan(m)
        outcome, wall = _fly(m)
        summ = _evaluate(m, outcome, wall)
        if not _write_results(m, outcome, summ):
            return RunResult(m.out_dir, summ, outcome)
        if summ["plots"] == "pending":    # report.html is written while the worker draws the PNGs
            _draw(m, outcome, summ, (lambda: _write_report(m, outcome, summ, _PNGS))
                  if summ["report"] == "pending" else None)
            if summ["plots"] == "failed" and summ["report"] == "written":
                _write_report(m, outcome, summ)     # again, without the links to PNGs that are not there
        if summ["report"] == "pending":
            _write_report(m, outcome, summ)
        return RunResult(m.out_dir, summ, outcome)
    finally:
        if m.plotter is not None:
            m.plotter.close()
        if m.sink is not None and m.sink.stream is not None and not m.sink.stream.closed:
            m.sink.stream.discard()
        shutil.rmtree(m.tmp, ignore_errors=True)


def _resolve(m: _Mission) -> None:
    """Options that need no system (engine, coupling, scenario, output folder,
    start and goal syntax), then the build (the SSP, built if missing)."""
    cfg = m.cfg
    if cfg.engine not in ENGINES:
        raise RunError(f"--engine {cfg.engine!r}: choose one of {', '.join(ENGINES)}")
    m.engine = get_engine(cfg.engine)
    from ..cosim.algorithms import ALGORITHMS     # the master's couplings (here, not at import: tests/tfcosim/test_startup.py)
    if cfg.coupling not in ALGORITHMS:
        raise RunError(f"--coupling {cfg.coupling!r}: choose one of {', '.join(ALGORITHMS)}")
    try:
        m.scen = scenarios.get(cfg.scenario)
    except ValueError as e:
        raise RunError(str(e)) from None
    check_out(m.out_dir, cfg.overwrite)
    m.start_xy = parse_xy(cfg.start, "--start") if cfg.start is not None else None
    m.goal_xy = parse_xy(cfg.goal, "--goal") if cfg.goal is not None else None
    m.ssp_path = ensure_built(Path(cfg.ssp) if cfg.ssp else default_ssp_path(), quiet=not cfg.progress)
    m.psets = list(m.scen.parameter_sets) + list(cfg.parameter_sets)


def _set_up_system(m: _Mission) -> None:
    """The SSP read with the scenario's parameter sets, the overrides checked
    against its components, the rates as component steps."""
    from .. import ssp as sspmod
    m.desc = sspmod.read_ssp(m.ssp_path, m.psets or None, extract_dir=m.tmp)
    names = {c.name for c in m.desc.components}
    missing = [c for c in MISSION_COMPONENTS if c not in names]
    if missing:
        raise RunError(f"--ssp {m.ssp_path}: not a terrain-following mission (no component "
                       f"{', '.join(repr(c) for c in missing)}); any SSP runs with `tfcosim simulate "
                       f"{m.ssp_path} --stop-time S`")
    m.ov = overrides(m.cfg)
    for (comp, var) in m.ov:
        if comp not in names:
            raise RunError(f"--set {comp}.{var}: unknown component {comp!r} "
                           f"(components: {', '.join(sorted(names))})")
    cs = rate_to_step(m.cfg.control_rate, "--control-rate")
    ss = rate_to_step(m.cfg.sonar_rate, "--sonar-rate")
    if cs is not None:
        m.steps["controller"] = cs
    if ss is not None:
        m.steps["sounders"] = m.steps["extractor"] = ss
    m.params = dict(m.desc.parameters)
    m.params.update(m.ov)


def _load_terrain(m: _Mission) -> None:
    """The seabed the sounders fly over (the evaluation uses the same model)."""
    from tfcosim_physics.seabed import load_seabed
    m.terrain = str(m.params.get(("sounders", "terrain"), "table3"))
    sounder_res = m.tmp / "_sounder_resources"
    try:
        # the FMU's shipped terrain files, unpacked only when the terrain names a file
        m.seabed = load_seabed(m.terrain, search_dirs=_Deferred(lambda: fmu_resource_dirs(m.desc, "sounders",
                                                                                           sounder_res)))
    except ValueError as e:   # SeabedError: name the FMU's resources, not our temporary copy
        msg = str(e).replace(str(sounder_res / "resources"), "<SounderArray.fmu>/resources")
        raise RunError(f"--terrain {msg}" if m.cfg.terrain is not None and not msg.startswith("terrain")
                       else msg) from None


def _plan(m: _Mission) -> None:
    """Start, goal and heading from the terrain and the options (an explicit
    ``--set`` wins), the stop time, the pre-flight checks and warnings."""
    cfg = m.cfg
    geometry = terrain_geometry(cfg, m.seabed, m.params,
                                 from_file=cfg.terrain is not None and is_file_spec(m.terrain),
                                 start=m.start_xy, goal=m.goal_xy)
    explicit = set(cfg.sets) | ({("vehicle", "psi0")} if cfg.heading is not None else set())
    for k, v in geometry.items():
        if k not in explicit:          # an explicit --set or --heading wins
            m.ov[k] = m.params[k] = v
    if cfg.start_altitude is not None:        # --start-altitude: the start depth above the seabed there
        m.ov[("vehicle", "z0")] = m.params[("vehicle", "z0")] = start_depth_above(cfg, m.params, m.seabed)
    m.stop = stop_time(cfg, m.params, m.desc.stop_time)
    filled = holes.fill_warning(m.seabed)          # made-up depths: said first
    if filled and cfg.on_warning is not None:
        cfg.on_warning(filled)
    m.h_d, m.floor, m.warnings = _preflight(cfg, m.params, m.ov, m.seabed)
    m.warnings[:0] = [filled] if filled else []
    m.goal = scenarios.goal_of(m.params, m.scen)


def _progress_bar(m: _Mission):
    """A progress bar for the external engines (the fmpy master shows its own)."""
    if not (m.cfg.progress and m.cfg.engine in ("libcosim", "ecos")):
        return None
    from ..util.progress import make_bar
    return make_bar(round(m.stop / BASE_STEP), f"co-simulation ({m.cfg.engine})")


def _fly(m: _Mission):
    """The engine run into the result sink, watched by the mission monitor
    (goal, contact). Returns (outcome, wall time of the simulation)."""
    cfg = m.cfg
    bar = _progress_bar(m)
    monitor = mission_monitor(m.seabed, m.goal, cfg.stop_on_contact, BASE_STEP, cfg.on_progress, bar)
    created = make_out_dir(m.out_dir, RunError)
    if cfg.overwrite:
        clear_old_results(m.out_dir)
    keep = None if cfg.keep_columns is None else list(cfg.keep_columns) + list(EVAL_COLUMNS)
    m.sink = ResultSink(m.out_dir, m.seabed, keep)
    wall0 = _time.perf_counter()
    try:
        # every engine opens results.csv before it loads the FMUs and streams its rows into it
        outcome = m.engine.run(m.desc, m.ov, m.steps, m.stop, coupling=cfg.coupling, monitor=monitor,
                               sink=m.sink, progress=cfg.progress, out_dir=m.out_dir)
    except BaseException:
        if m.sink.stream is not None:
            m.sink.stream.discard()
        remove_if_empty(created)
        raise
    finally:
        if bar is not None:
            if hasattr(bar, "end_early"):   # a log: the total stays, the last line says how it ended
                bar.end_early()
            else:
                bar.total = bar.n        # ended early (goal, contact): the bar ends at 100 %
                bar.refresh()
            bar.close()
    wall = _time.perf_counter() - wall0
    if outcome.status == "failed" and (m.sink.stream is None or not m.sink.stream.rows):
        # rejected before the first step (an FMU refused a parameter or
        # its initial inputs): bad input, nothing to write
        if m.sink.stream is not None:
            m.sink.stream.discard()
        remove_if_empty(created)
        raise SetupError(outcome.reason)
    if m.sink.stream is None:      # interrupted before the first row
        m.sink.open(outcome.columns)
    outcome.time, outcome.data = m.sink.result()
    return outcome, wall


def _evaluate(m: _Mission, outcome, wall: float) -> dict:
    """The metrics on the true altitude, the verdict (a contact is never a
    success; the clearance floor; a mission that never settled) and the
    other summary.json keys."""
    from .evaluate import HULL_RADIUS_M, summarize_columns
    from .verdict import flown_warnings, judge
    cfg, params, time_, data = m.cfg, m.params, outcome.time, outcome.data
    # the metrics (NaN altitude rows, outside a gridded terrain, are left out and counted)
    summ = summarize_columns(time_, data, m.h_d, m.goal, _delta_s_max(params))
    status, reason = outcome.status, outcome.reason
    if summ.get("collided") and status in ("ok", "stopped"):   # a contact is never a success
        k = int(np.argmax(data["altitude_true"] < HULL_RADIUS_M))
        reason = (f"seabed contact at t={time_[k]:g} s (altitude {data['altitude_true'][k]:.2f} m); "
                  f"kept flying: {summ['contact_events']} contact(s), min clearance "
                  f"{summ['min_clearance_m']:.2f} m")
        status = "collided"
    complete = bool(summ.get("reached_goal")) or cfg.stop_time is None   # the whole mission was flown
    status, reason = judge(status, reason, time_, data, summ, m.h_d, m.floor, complete)
    outcome.status, outcome.reason = status, reason
    summ["warnings"] = m.warnings + flown_warnings(time_, data, summ, m.h_d, m.floor, complete)
    summ["min_clearance_floor_m"] = m.floor
    summ["min_clearance_fraction"] = (summ["min_clearance_m"] / m.h_d
                                      if summ.get("min_clearance_m") is not None else None)
    summ.update(_run_keys(m, outcome, wall, status, reason))
    if holes.nodata_summary(m.seabed) is not None:
        summ["nodata"] = holes.nodata_summary(m.seabed)
    origin = getattr(m.seabed, "geographic_origin", None)
    if origin is not None:
        summ["terrain_frame"] = {"origin_lat_lon_deg": list(origin),
                                 "projection": "local equirectangular on WGS 84 about the grid centre "
                                               "(x north, y east, m)"}
    info = getattr(outcome, "engine_info", None)
    if info:   # external engines: their own transfer rule and rates, not our --coupling
        summ["engine_info"] = info
        summ["coupling"] = info.get("rule", info.get("coupling", f"{cfg.engine} fixed-step"))
    summ["plots"] = "pending" if (cfg.plots and len(time_) > 2) else "none"
    summ["report"] = "pending" if (cfg.report and len(time_) > 2) else "none"
    return summ


def _run_keys(m: _Mission, outcome, wall: float, status: str, reason: str) -> dict:
    """The summary keys that describe the run rather than measure it."""
    cfg, params = m.cfg, m.params
    return {
        "status": status, "reason": reason, "t_end_s": outcome.t_end,
        "wall_time_s": wall, "engine": cfg.engine, "coupling": cfg.coupling,
        "scenario": cfg.scenario, "parameter_sets": m.psets, "terrain": m.terrain,
        "start_xy_m": [float(params.get(("vehicle", "x0"), math.nan)),
                       float(params.get(("vehicle", "y0"), math.nan))],
        "goal_xy_m": list(m.goal), "stop_on_contact": cfg.stop_on_contact,
        "h_d_m": m.h_d, "stop_time_s": m.stop,
        "real_time_factor": (outcome.t_end / wall) if wall > 0 else None,
        "steps_s": {c.name: (m.steps.get(c.name) or c.step_size or m.desc.base_step or BASE_STEP)
                    for c in m.desc.components},
        "overrides": {f"{c}.{v}": (val if isinstance(val, (int, float, bool)) else str(val))
                      for (c, v), val in m.ov.items()},
        "ssp": str(m.ssp_path),
        "signal": outcome.signum,
        "speed_mps": _float_or_none(params.get(("controller", "u_ref"))),
        "build": build_info(m.ssp_path),
    }


def _late_signal(summ: dict, outcome, e: BaseException, where: str) -> None:
    """A signal after the simulation: the results are complete; record it.
    The run's own status stays when it is not ok (collided, failed)."""
    signum = getattr(e, "signum", None) or 2
    summ["plots"] = "interrupted" if summ["plots"] == "pending" else summ["plots"]
    summ["report"] = "interrupted" if summ["report"] == "pending" else summ["report"]
    summ["signal"] = outcome.signum = signum
    note = interrupt_reason(signum, f"{where} (results complete)")
    if outcome.status == "ok":
        summ["status"] = outcome.status = "interrupted"
        outcome.reason = summ["reason"] = note
    else:
        outcome.reason = summ["reason"] = f"{outcome.reason}; {note}"
    summ["interrupted_after_run"] = True


def _write_results(m: _Mission, outcome, summ: dict) -> bool:
    """results.csv committed and summary.json written, both whole (a signal
    waits until they are); False when a signal came meanwhile (no plots then)."""
    try:
        with signals(hold=True):
            m.sink.stream.commit()
            m.sink = None
            write_json(m.out_dir / "summary.json", summ)
    except KeyboardInterrupt as e:   # held during the writes, raised after them
        _late_signal(summ, outcome, e, "while the results were written")
        with signals(hold=True):
            write_json(m.out_dir / "summary.json", summ)
        return False
    return True


def _draw(m: _Mission, outcome, summ: dict, meanwhile=None) -> None:
    """The run's figures (a plot never loses a result), then summary.json
    again; ``meanwhile()`` is run while the worker draws (``plot_run``)."""
    from ..plots import plot_run   # looked up here: tests wrap it
    try:
        with signals():
            t0 = _time.perf_counter()
            plot_run(m.out_dir, outcome.time, outcome.data, m.seabed, m.h_d, summ, worker=m.plotter,
                     meanwhile=meanwhile)
            summ["plot_time_s"] = _time.perf_counter() - t0
        summ["plots"] = "written"
    except KeyboardInterrupt as e:   # Ctrl-C, SIGTERM, SIGHUP while plotting: results are complete
        _late_signal(summ, outcome, e, "while plotting")
    except Exception as e:  # noqa: BLE001 - a plot must never lose a result
        summ["plots"] = "failed"
        summ["plot_error"] = str(e)
    with signals(hold=True):
        write_json(m.out_dir / "summary.json", summ)


def _write_report(m: _Mission, outcome, summ: dict, pngs=None) -> None:
    """``report.html`` (a report never loses a result), then summary.json
    again; ``pngs``: the figures it links to (default: those written)."""
    from ..plots.report import write_report
    try:
        with signals():
            t0 = _time.perf_counter()
            summ["report"] = "written"       # what the page shows; recorded after it
            write_report(m.out_dir, outcome.time, outcome.data, m.seabed, summ, pngs)
            summ["report_time_s"] = _time.perf_counter() - t0
    except KeyboardInterrupt as e:
        summ["report"] = "pending"         # the page is not there: _late_signal records it
        _late_signal(summ, outcome, e, "while writing the report")
    except Exception as e:  # noqa: BLE001 - a report must never lose a result
        summ["report"] = "failed"
        summ["report_error"] = f"{type(e).__name__}: {e}"
    with signals(hold=True):
        write_json(m.out_dir / "summary.json", summ)


def _preflight(cfg: RunConfig, params, ov, seabed):
    """The checks before the flight (:mod:`tfcosim.mission.preflight`): h_d, the
    clearance floor, the start, the sounders' range (bad input); the range
    handed to the extractor's bottom search; the warnings of the planned
    track, each passed to ``cfg.on_warning``. Returns (h_d, floor, warnings)."""
    from . import preflight
    h_d = preflight.desired_altitude(params, cfg.sets, cfg.altitude)
    floor = preflight.clearance_floor(cfg.min_clearance, h_d)
    preflight.check_start(params, cfg.sets, seabed)
    preflight.check_sounder_range(params, h_d)
    preflight.check_current(params, cfg.sets, seabed, ov)
    rng = params.get(("sounders", "range_max"))
    key = ("extractor", "search_range_max")
    if rng is not None and key not in cfg.sets and _float_or_none(params.get(key, 100.0)) != _float_or_none(rng):
        ov[key] = params[key] = float(rng)      # the bottom search bounds its rate by the sounders' range
    warnings = preflight.planned_warnings(params, seabed, h_d)
    for w in warnings:
        if cfg.on_warning is not None:
            cfg.on_warning(w)
    return h_d, floor, warnings


class _Deferred:
    """An iterable computed at its first iteration (``make()``), then kept."""

    def __init__(self, make):
        self._make, self._items = make, None

    def __iter__(self):
        if self._items is None:
            self._items = tuple(self._make())
        return iter(self._items)


def _delta_s_max(params) -> float:
    """The stern-plane limit of the run (the vehicle's default unless a parameter sets it)."""
    if ("vehicle", "delta_s_max") in params:
        return float(params[("vehicle", "delta_s_max")])
    from tfcosim_physics.vehicle import VehicleParams     # the physics module, only for its default
    return float(VehicleParams.delta_s_max)


def _float_or_none(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return None
