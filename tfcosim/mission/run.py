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
from pathlib import Path
from typing import Optional

import numpy as np

from . import scenarios
from ..build.cache import build_info, build_key, default_ssp_path, ensure_built
from ..util.cache import cache_dir
from ..engines.registry import RUN_ENGINES, get_engine
from ..cosim.errors import RunOutcome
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
STOP_TIME_MARGIN = scenarios.STOP_TIME_MARGIN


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


def _terrain_geometry(cfg: RunConfig, seabed, params, from_file: bool):
    """Start, goal and the parameters they set (``--start``/``--goal``/``--terrain``)."""
    start = parse_xy(cfg.start, "--start") if cfg.start is not None else None
    goal = parse_xy(cfg.goal, "--goal") if cfg.goal is not None else None
    bounds = getattr(seabed, "bounds", None)
    if from_file and bounds is not None:
        x0, x1, y0, y1 = bounds
        if start is None:
            start = (x0 + 0.1 * (x1 - x0), y0 + 0.1 * (y1 - y0))
        if goal is None:
            goal = (x0 + 0.9 * (x1 - x0), y0 + 0.9 * (y1 - y0))
    if start is None and goal is None and cfg.terrain is None:
        return {}
    if start is None:
        start = (float(params[("vehicle", "x0")]), float(params[("vehicle", "y0")]))
    if goal is None:
        goal = (float(params[("controller", "x_goal")]), float(params[("controller", "y_goal")]))
    if bounds is not None and all(math.isfinite(b) for b in bounds):
        x0, x1, y0, y1 = bounds
        for opt, (px, py) in (("--start", start), ("--goal", goal)):
            if not (x0 <= px <= x1 and y0 <= py <= y1):
                raise RunError(f"{opt} {px:g},{py:g}: outside the terrain grid (x north {x0:g} .. {x1:g} m, "
                               f"y east {y0:g} .. {y1:g} m)")
    if math.hypot(goal[0] - start[0], goal[1] - start[1]) < 2 * _goal_tolerance():
        raise RunError(f"--goal {goal[0]:g},{goal[1]:g}: less than {2 * _goal_tolerance():g} m from the start "
                       f"{start[0]:g},{start[1]:g}; nothing to fly")
    depth = float(seabed.depth(*start))
    if not depth > 0:
        raise RunError(f"--start {start[0]:g},{start[1]:g}: the seabed there is {-depth:g} m above the sea surface")
    z0 = scenarios.start_depth(depth)
    return {("vehicle", "x0"): start[0], ("vehicle", "y0"): start[1], ("vehicle", "z0"): z0,
            ("vehicle", "psi0"): math.atan2(goal[1] - start[1], goal[0] - start[0]),
            ("controller", "x_goal"): goal[0], ("controller", "y_goal"): goal[1]}


def _goal_tolerance() -> float:
    from .evaluate import GOAL_TOLERANCE_M
    return GOAL_TOLERANCE_M


def _run_mission(cfg: RunConfig, out_dir: Optional[Path]) -> RunResult:
    from .. import ssp as sspmod
    from tfcosim_physics.seabed import load_seabed
    from .evaluate import summarize_columns, HULL_RADIUS_M
    from .verdict import flown_warnings, judge

    if cfg.engine not in ENGINES:
        raise RunError(f"--engine {cfg.engine!r}: choose one of {', '.join(ENGINES)}")
    engine = get_engine(cfg.engine)
    from ..cosim.algorithms import ALGORITHMS     # the master's couplings (here, not at import: tests/tfcosim/test_startup.py)
    if cfg.coupling not in ALGORITHMS:
        raise RunError(f"--coupling {cfg.coupling!r}: choose one of {', '.join(ALGORITHMS)}")
    try:
        scen = scenarios.get(cfg.scenario)
    except ValueError as e:
        raise RunError(str(e)) from None
    out_dir = Path(out_dir) if out_dir else new_run_dir()
    check_out(out_dir, cfg.overwrite)
    if cfg.start is not None:
        parse_xy(cfg.start, "--start")
    if cfg.goal is not None:
        parse_xy(cfg.goal, "--goal")
    ssp_path = Path(cfg.ssp) if cfg.ssp else default_ssp_path()
    ssp_path = ensure_built(ssp_path, quiet=not cfg.progress)
    psets = list(scen.parameter_sets) + list(cfg.parameter_sets)
    tmp = Path(tempfile.mkdtemp(prefix="tfcosim_ssp_"))
    stream_sink = None
    plotter = None
    if cfg.plots:          # imports matplotlib while the mission runs; without plots nothing of it is loaded
        from ..plots.worker import start_worker
        plotter = start_worker()
    try:
        desc = sspmod.read_ssp(ssp_path, psets or None, extract_dir=tmp)
        ov = overrides(cfg)
        names = {c.name for c in desc.components}
        for (comp, var) in ov:
            if comp not in names:
                raise RunError(f"--set {comp}.{var}: unknown component {comp!r} "
                               f"(components: {', '.join(sorted(names))})")
        steps = {}
        cs = rate_to_step(cfg.control_rate, "--control-rate")
        ss = rate_to_step(cfg.sonar_rate, "--sonar-rate")
        if cs is not None:
            steps["controller"] = cs
        if ss is not None:
            steps["sounders"] = ss
            steps["extractor"] = ss
        params = dict(desc.parameters)
        params.update(ov)

        terrain = str(params.get(("sounders", "terrain"), "table3"))
        sounder_res = tmp / "_sounder_resources"
        try:
            # the FMU's shipped terrain files, unpacked only when the terrain names a file
            seabed = load_seabed(terrain, search_dirs=_Deferred(lambda: fmu_resource_dirs(desc, "sounders",
                                                                                        sounder_res)))
        except ValueError as e:   # SeabedError: name the FMU's resources, not our temporary copy
            msg = str(e).replace(str(sounder_res / "resources"), "<SounderArray.fmu>/resources")
            raise RunError(f"--terrain {msg}" if cfg.terrain is not None and not msg.startswith("terrain")
                           else msg) from None
        geometry = _terrain_geometry(cfg, seabed, params, from_file=cfg.terrain is not None and is_file_spec(terrain))
        for k, v in geometry.items():
            if k not in cfg.sets:          # an explicit --set wins
                ov[k] = v
                params[k] = v
        stop = stop_time(cfg, params, desc.stop_time)
        h_d, floor, warnings = _preflight(cfg, params, ov, seabed)
        goal = scenarios.goal_of(params, scen)

        bar = None
        if cfg.progress and cfg.engine in ("libcosim", "ecos"):   # the fmpy master shows its own
            try:
                from tqdm import tqdm
                bar = tqdm(total=round(stop / BASE_STEP), unit="step", delay=2.0, leave=False,
                           desc=f"co-simulation ({cfg.engine})", mininterval=0.5)
            except ImportError:  # pragma: no cover
                bar = None

        monitor = mission_monitor(seabed, goal, cfg.stop_on_contact, BASE_STEP, cfg.on_progress, bar)

        created = make_out_dir(out_dir, RunError)
        if cfg.overwrite:
            clear_old_results(out_dir)
        keep = None if cfg.keep_columns is None else list(cfg.keep_columns) + list(EVAL_COLUMNS)
        stream_sink = ResultSink(out_dir, seabed, keep)
        wall0 = _time.perf_counter()
        try:
            # every engine opens results.csv before it loads the FMUs and streams its rows into it
            outcome = engine.run(desc, ov, steps, stop, coupling=cfg.coupling, monitor=monitor,
                                 sink=stream_sink, progress=cfg.progress, out_dir=out_dir)
        except BaseException:
            if stream_sink.stream is not None:
                stream_sink.stream.discard()
            remove_if_empty(created)
            raise
        finally:
            if bar is not None:
                bar.total = bar.n        # ended early (goal, contact): the bar ends at 100 %
                bar.refresh()
                bar.close()
        wall = _time.perf_counter() - wall0
        if outcome.status == "failed" and (stream_sink.stream is None or not stream_sink.stream.rows):
            # rejected before the first step (an FMU refused a parameter or
            # its initial inputs): bad input, nothing to write
            if stream_sink.stream is not None:
                stream_sink.stream.discard()
            remove_if_empty(created)
            raise SetupError(outcome.reason)
        if stream_sink.stream is None:      # interrupted before the first row
            stream_sink.open(outcome.columns)
        time_, data = stream_sink.result()
        outcome.time, outcome.data = time_, data
        # the metrics (NaN altitude rows, outside a gridded terrain, are left out and counted)
        summ = summarize_columns(time_, data, h_d, goal, _delta_s_max(params))
        status, reason = outcome.status, outcome.reason
        if summ.get("collided") and status in ("ok", "stopped"):   # a contact is never a success
            k = int(np.argmax(data["altitude_true"] < HULL_RADIUS_M))
            reason = (f"seabed contact at t={time_[k]:g} s (altitude {data['altitude_true'][k]:.2f} m); "
                      f"kept flying: {summ['contact_events']} contact(s), min clearance "
                      f"{summ['min_clearance_m']:.2f} m")
            status = "collided"
        complete = bool(summ.get("reached_goal")) or cfg.stop_time is None   # the whole mission was flown
        status, reason = judge(status, reason, time_, data, summ, h_d, floor, complete)
        outcome.status, outcome.reason = status, reason
        summ["warnings"] = warnings + flown_warnings(time_, data, summ, h_d, floor, complete)
        summ["min_clearance_floor_m"] = floor
        summ["min_clearance_fraction"] = (summ["min_clearance_m"] / h_d
                                          if summ.get("min_clearance_m") is not None else None)
        summ.update({
            "status": status, "reason": reason, "t_end_s": outcome.t_end,
            "wall_time_s": wall, "engine": cfg.engine, "coupling": cfg.coupling,
            "scenario": cfg.scenario, "parameter_sets": psets, "terrain": terrain,
            "start_xy_m": [float(params.get(("vehicle", "x0"), math.nan)),
                           float(params.get(("vehicle", "y0"), math.nan))],
            "goal_xy_m": list(goal), "stop_on_contact": cfg.stop_on_contact,
            "h_d_m": h_d, "stop_time_s": stop,
            "real_time_factor": (outcome.t_end / wall) if wall > 0 else None,
            "steps_s": {c.name: (steps.get(c.name) or c.step_size or desc.base_step or BASE_STEP)
                        for c in desc.components},
            "overrides": {f"{c}.{v}": (val if isinstance(val, (int, float, bool)) else str(val))
                          for (c, v), val in ov.items()},
            "ssp": str(ssp_path),
            "signal": outcome.signum,
            "speed_mps": _float_or_none(params.get(("controller", "u_ref"))),
            "build": build_info(ssp_path),
        })
        origin = getattr(seabed, "geographic_origin", None)
        if origin is not None:
            summ["terrain_frame"] = {"origin_lat_lon_deg": list(origin),
                                     "projection": "local equirectangular on WGS 84 about the grid centre "
                                                   "(x north, y east, m)"}
        info = getattr(outcome, "engine_info", None)
        if info:   # external engines: their own transfer rule and rates, not our --coupling
            summ["engine_info"] = info
            summ["coupling"] = info.get("rule", info.get("coupling", f"{cfg.engine} fixed-step"))
        summ["plots"] = "pending" if (cfg.plots and len(time_) > 2) else "none"
        def interrupted(e, where):
            """A signal after the simulation: the results are complete; record it.
            The run's own status stays when it is not ok (collided, failed)."""
            signum = getattr(e, "signum", None) or 2
            summ["plots"] = "interrupted" if summ["plots"] == "pending" else summ["plots"]
            summ["signal"] = outcome.signum = signum
            note = interrupt_reason(signum, f"{where} (results complete)")
            if outcome.status == "ok":
                summ["status"] = outcome.status = "interrupted"
                outcome.reason = summ["reason"] = note
            else:
                outcome.reason = summ["reason"] = f"{outcome.reason}; {note}"
            summ["interrupted_after_run"] = True

        try:
            with signals(hold=True):   # a signal now waits until both files are complete
                stream_sink.stream.commit()
                stream_sink = None
                write_json(out_dir / "summary.json", summ)
        except KeyboardInterrupt as e:   # held during the writes, raised after them
            interrupted(e, "while the results were written")
            with signals(hold=True):
                write_json(out_dir / "summary.json", summ)
            return RunResult(out_dir, summ, outcome)
        if summ["plots"] == "pending":
            from ..plots import plot_run   # looked up here: tests wrap it
            try:
                with signals():
                    t0 = _time.perf_counter()
                    plot_run(out_dir, time_, data, seabed, h_d, summ, worker=plotter)
                    summ["plot_time_s"] = _time.perf_counter() - t0
                summ["plots"] = "written"
            except KeyboardInterrupt as e:   # Ctrl-C, SIGTERM, SIGHUP while plotting: results are complete
                interrupted(e, "while plotting")
            except Exception as e:  # noqa: BLE001 - a plot must never lose a result
                summ["plots"] = "failed"
                summ["plot_error"] = str(e)
            with signals(hold=True):
                write_json(out_dir / "summary.json", summ)
        return RunResult(out_dir, summ, outcome)
    finally:
        if plotter is not None:
            plotter.close()
        if stream_sink is not None and stream_sink.stream is not None and not stream_sink.stream.closed:
            stream_sink.stream.discard()
        shutil.rmtree(tmp, ignore_errors=True)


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
