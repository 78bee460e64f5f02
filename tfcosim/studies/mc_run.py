"""Running a Monte Carlo plan: one mission (:func:`run_one`, what a dask
task executes), the rows on disk (one JSON file per finished run, the
resume), and the runner (:func:`run_plan`: in this process, or on dask
through :mod:`tfcosim.studies.mc_dask`).

A worker keeps its FMU instances across its runs (:mod:`tfcosim.cosim.batch`:
one master per process, fmi2Reset between runs, about 10 ms of set-up per run
instead of about 0.2 s) and records only the columns the evaluation reads; a
run returns its row (the draws and the metrics of :func:`run_metrics`, the
names of a run's summary.json) and, with ``trace_dt``, a decimated trace,
never a results file. A run never raises: an exception becomes a row with
``status = "failed"`` and the reason. Each finished run is written at once to
``OUT/rows/<run_id>.json`` (its trace first, to ``OUT/traces/<run_id>.npz``),
so a second invocation with the same ``OUT`` skips every run that has a row
(``retry_failed`` reruns the failed ones) and refuses a folder whose rows
come from a different plan.
"""
from __future__ import annotations

import json
import math
import os
import socket
import time as _time
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..mission import scenarios
from ..util.files import atomic_write, write_json
from .mc_plan import GOAL, H_D_M, START, ground_speed_bound
from .tables import StudyError

__all__ = ["RUN_COLUMNS", "TRACE_COLUMNS", "STOP_TIME_MARGIN", "mission_parameters", "stop_time",
           "run_metrics", "run_one", "run_plan"]

#: result columns a run records (the evaluation's inputs)
RUN_COLUMNS = ("vehicle.x", "vehicle.y", "vehicle.z", "controller.delta_s", "extractor.bottom_lock")
#: the trace columns of ``trace_dt`` (plus ``time`` and ``altitude_true``)
TRACE_COLUMNS = ("vehicle.x", "vehicle.y", "vehicle.z", "controller.delta_s", "extractor.bottom_lock")
#: default stop time = margin x straight-line distance / speed (the run ends at the goal)
STOP_TIME_MARGIN = scenarios.STOP_TIME_MARGIN


# ---------------------------------------------------------------------------
# one run (executes in a dask worker)
# ---------------------------------------------------------------------------
def mission_parameters(spec: Mapping[str, object], seabed) -> Dict[Tuple[str, str], object]:
    """The parameter values of one run over the system's: the mission
    geometry (start at ``start_altitude_m`` above the seabed there, heading
    for the goal), the speed, the sensor draws and the extractor mode."""
    speed = float(spec["speed_mps"])
    z0 = float(seabed.depth(*START)) - float(spec["start_altitude_m"])
    return {("vehicle", "u0"): speed, ("controller", "u_ref"): speed,
            ("sounders", "terrain"): str(spec["terrain"]),
            ("sounders", "noise_std"): float(spec["noise_std_m"]),
            ("sounders", "dropout_prob"): float(spec["dropout_prob"]),
            ("sounders", "seed"): int(spec["sounder_seed"]),
            ("extractor", "mode"): int(spec["mode"]),
            ("vehicle", "x0"): START[0], ("vehicle", "y0"): START[1], ("vehicle", "z0"): z0,
            ("vehicle", "psi0"): math.atan2(GOAL[1] - START[1], GOAL[0] - START[0]),
            ("controller", "x_goal"): GOAL[0], ("controller", "y_goal"): GOAL[1],
            **_water_parameters(spec)}


def _water_parameters(spec: Mapping[str, object]) -> Dict[Tuple[str, str], object]:
    """The ``--water`` draws as parameters (none for a plan without them): the
    same beam cone for the sounders and the estimator, the course held over the ground."""
    if "beam_width_deg" not in spec:
        return {}
    width = float(spec["beam_width_deg"])
    return {("sounders", "beam_width_deg"): width, ("extractor", "beam_width_deg"): width,
            ("sounders", "latency_s"): float(spec["latency_s"]),
            ("vehicle", "nav_drift_fraction"): float(spec["nav_drift_fraction"]),
            ("vehicle", "nav_seed"): int(spec["nav_seed"]),
            ("vehicle", "current_speed"): float(spec["current_speed"]),
            ("vehicle", "current_dir_deg"): float(spec["current_dir_deg"]),
            ("controller", "course_hold"): 1}


def stop_time(spec: Mapping[str, object], base_step: float) -> float:
    """``stop_time_s`` of the spec, else the margin over the straight line at its speed."""
    st = spec.get("stop_time_s")
    if st is not None:
        return round(float(st) / base_step) * base_step
    dist = math.hypot(GOAL[0] - START[0], GOAL[1] - START[1])
    return math.ceil(STOP_TIME_MARGIN * dist / ground_speed_bound(spec) / base_step) * base_step


def _goal_monitor(tolerance: float):
    """Stops a run at the first row within ``tolerance`` of the goal (status ok)."""
    def monitor(time, data, k0, k1):
        x, y = data["vehicle.x"][k0:k1 + 1], data["vehicle.y"][k0:k1 + 1]
        near = np.flatnonzero(np.hypot(x - GOAL[0], y - GOAL[1]) < tolerance)
        if near.size:
            row = k0 + int(near[0])
            return row, f"goal reached at t={time[row]:g} s", "ok"
        return None
    return monitor


def run_metrics(time: np.ndarray, data: Mapping[str, np.ndarray], seabed, h_d: float,
                delta_s_max: float) -> Tuple[Dict[str, object], np.ndarray]:
    """The run's metrics (:func:`tfcosim.mission.evaluate.summarize_columns`, the
    summary.json keys of a run) and its true altitude."""
    from ..mission.evaluate import altitude_true, summarize_columns
    alt = altitude_true(seabed, data["vehicle.x"], data["vehicle.y"], data["vehicle.z"])
    return summarize_columns(time, {**data, "altitude_true": alt}, h_d, GOAL, delta_s_max), alt


def run_one(spec: Mapping[str, object], ssp_sha: str = "", ssp_blob: Optional[bytes] = None,
            ssp_path: Optional[str] = None, trace_dt: Optional[float] = None) -> Dict[str, object]:
    """Run one Monte Carlo mission; never raises (a failure is a row).

    The FMU instances of this process are reused (:func:`tfcosim.cosim.batch.session`).
    With ``trace_dt`` (s) the row carries ``trace``: the :data:`TRACE_COLUMNS`,
    ``time`` and ``altitude_true`` every ``trace_dt`` seconds (lists).
    """
    t0, c0 = _time.perf_counter(), _time.process_time()
    row: Dict[str, object] = dict(spec)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    try:
        from tfcosim_physics.seabed import load_seabed
        from tfcosim_physics.vehicle import VehicleParams
        from ..cosim.batch import decimate, session
        from .batch_reference import reference_session
        from ..mission.evaluate import GOAL_TOLERANCE_M
        sess = (reference_session if spec.get("engine") == "reference" else session)(ssp_sha, ssp_blob, ssp_path)
        seabed = load_seabed(str(spec["terrain"]))
        params = mission_parameters(spec, seabed)
        stop = stop_time(spec, sess.base_step)
        outcome, time, data = sess.run(params, stop, RUN_COLUMNS, _goal_monitor(GOAL_TOLERANCE_M))
        merged = {**sess.parameters, **params}
        if outcome.status == "failed" and not len(time):
            raise RuntimeError(outcome.reason)     # refused at set-up (a parameter, the terrain)
        if len(time):
            lim = float(merged.get(("vehicle", "delta_s_max"), VehicleParams.delta_s_max))
            metrics, alt = run_metrics(time, data, seabed, float(merged.get(("extractor", "h_d"), H_D_M)), lim)
            row.update(metrics)
            if trace_dt:
                k = decimate(len(time), round(float(trace_dt) / sess.base_step))
                trace = {"time": time[k].tolist(), "altitude_true": alt[k].tolist()}
                trace.update({c: data[c][k].tolist() for c in TRACE_COLUMNS})
                row["trace"] = trace
        # a run that touched the seabed is a valid sample (kept flying), not a success
        ok = outcome.status == "ok"
        row.update({"status": "ok" if ok else "failed", "reason": outcome.reason or "",
                    "z0_m": params[("vehicle", "z0")]})
    except Exception as e:  # noqa: BLE001 - a failed run is a result, not a lost task
        msg = str(e).strip().splitlines()[0] if str(e).strip() else ""
        row.update({"status": "failed", "reason": f"{type(e).__name__}: {msg}"[:500]})
    row["wall_time_s"] = round(_time.perf_counter() - t0, 3)
    row["cpu_time_s"] = round(_time.process_time() - c0, 3)     # the worker's, all its threads
    return row


# ---------------------------------------------------------------------------
# the rows on disk
# ---------------------------------------------------------------------------
def _row_path(out: Path, run_id: str) -> Path:
    return out / "rows" / f"{run_id}.json"


def _spec_key(spec: Mapping[str, object]) -> str:
    return json.dumps(spec, sort_keys=True)


def _load_done(out: Path, specs: Sequence[Mapping[str, object]]) -> Dict[str, Dict[str, object]]:
    """The rows already in ``out/rows/`` of these specs (an unreadable one is
    redone); :class:`StudyError` for a row of another plan."""
    done = {}
    for s in specs:
        p = _row_path(out, str(s["run_id"]))
        if not p.exists():
            continue
        try:
            rec = json.loads(p.read_text())
        except (OSError, ValueError):
            continue                       # an unreadable row is redone
        if _spec_key(rec.get("spec", {})) != _spec_key(s):
            raise StudyError(f"{p}: holds run {s['run_id']} of a different plan (other --seed, "
                             "--fast or code); use another --out")
        done[str(s["run_id"])] = rec["row"]
    return done


def _write_row(out: Path, spec: Mapping[str, object], row: Mapping[str, object]) -> None:
    write_json(_row_path(out, str(spec["run_id"])), {"spec": dict(spec), "row": dict(row)})


def _write_trace(out: Path, run_id: str, row: Dict[str, object]) -> None:
    trace = row.pop("trace", None)
    if trace is not None:
        p = out / "traces" / f"{run_id}.npz"
        atomic_write(p, lambda f: np.savez_compressed(f, **{k: np.asarray(v) for k, v in trace.items()}),
                     mode="wb")


class _FinishedRuns:
    """The runs of one invocation as they finish: each written to disk at
    once (its trace, then its row: a row on disk means the run is complete),
    collected with the rows found on disk, counted on the progress bar."""

    def __init__(self, out: Path, rows: Dict[str, Dict[str, object]], total: int, quiet: bool):
        self.out, self.rows = out, rows
        self.executed: List[str] = []
        #: the stamps of the missions and of the workers' warm-ups (:mod:`tfcosim.studies.mc_timing`)
        self.stamps: List[Dict[str, object]] = []
        self.warmups: List[Dict[str, object]] = []
        self.n_failed = 0
        try:
            from tqdm import tqdm
            self.bar = tqdm(total=total, unit="run", desc="montecarlo", disable=quiet, smoothing=0.1)
        except ImportError:  # pragma: no cover
            self.bar = None

    def record(self, s: Mapping[str, object], row: Dict[str, object],
               stamp: Optional[Mapping[str, object]] = None) -> None:
        """Write a finished run's trace and row, and count it (``stamp``: its
        task's clocks, kept for the worker time per mission)."""
        if stamp is not None:
            self.stamps.append(dict(stamp))
        _write_trace(self.out, str(s["run_id"]), row)
        _write_row(self.out, s, row)       # the row last: a row on disk means the run is complete
        self.rows[str(s["run_id"])] = row
        self.executed.append(str(s["run_id"]))
        self.n_failed += row.get("status") != "ok"
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.n_failed, refresh=False)

    def close(self) -> None:
        """Close the progress bar."""
        if self.bar is not None:
            self.bar.close()


# ---------------------------------------------------------------------------
# the runner
# ---------------------------------------------------------------------------
def run_plan(out: Path, specs: Sequence[Mapping[str, object]], ssp: Path, scheduler: Optional[str] = None,
             workers: int = 2, retry_failed: bool = False, quiet: bool = False,
             trace_dt: Optional[float] = None) -> Dict[str, object]:
    """Run every spec that has no row yet in ``out/rows/``.

    ``workers`` 0 runs the plan in this process, one run after the other
    (no dask); otherwise on the dask scheduler ``scheduler`` or on a
    LocalCluster of ``workers`` single-threaded processes. With ``trace_dt``
    each run also writes ``out/traces/<run_id>.npz`` (see :func:`run_one`).

    Returns ``{"executed": [run ids], "skipped": [run ids], "rows": {id: row},
    "timing": ...}``; ``timing``: the worker time per mission of the runs
    executed (:func:`tfcosim.studies.mc_timing.worker_time`, None if none ran)
    with ``plan_wall_s``, this call's wall time (the cluster's start, the
    warm-ups and the writing of the rows included).
    """
    t_start = _time.perf_counter()
    out = Path(out)
    ids = _check_run_options(specs, workers, trace_dt)
    on_dask = bool(workers or scheduler)
    if on_dask:
        from .mc_dask import require_distributed
        require_distributed()
    (out / "rows").mkdir(parents=True, exist_ok=True)
    done = _load_done(out, specs)
    todo = [s for s in specs if str(s["run_id"]) not in done
            or (retry_failed and done[str(s["run_id"])].get("status") != "ok")]
    skipped = [i for i in ids if i not in {str(s["run_id"]) for s in todo}]
    if not quiet and skipped:
        print(f"montecarlo: {len(skipped)} run(s) already in {out / 'rows'}, skipped", flush=True)
    if not todo:
        return {"executed": [], "skipped": skipped, "rows": dict(done), "timing": None}
    blob = Path(ssp).read_bytes()
    from ..cosim.batch import archive_sha
    sha = archive_sha(blob)
    finished = _FinishedRuns(out, dict(done), len(todo), quiet)
    if on_dask:
        from .mc_dask import run_on_dask
        run_on_dask(run_one, todo, sha, blob, trace_dt, scheduler, workers, finished)
    else:
        _run_in_this_process(todo, sha, ssp, trace_dt, finished)
    from .mc_timing import worker_time
    timing = worker_time(finished.stamps, finished.warmups)
    if timing is not None:
        timing["plan_wall_s"] = _time.perf_counter() - t_start
    return {"executed": finished.executed, "skipped": skipped, "rows": finished.rows, "timing": timing}


def _check_run_options(specs: Sequence[Mapping[str, object]], workers, trace_dt) -> List[str]:
    """The run ids of the plan; :class:`StudyError` for duplicate ids, a bad
    ``workers`` or ``trace_dt``."""
    ids = [str(s["run_id"]) for s in specs]
    if len(set(ids)) != len(ids):
        raise StudyError("Monte Carlo plan: duplicate run ids")
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 0:
        raise StudyError(f"--workers {workers!r}: must be a non-negative integer (0: in this process)")
    if trace_dt is not None and not (isinstance(trace_dt, (int, float)) and math.isfinite(trace_dt)
                                     and trace_dt > 0):
        raise StudyError(f"trace interval {trace_dt!r}: must be a positive number of seconds")
    return ids


def _run_in_this_process(todo, sha: str, ssp, trace_dt, finished: _FinishedRuns) -> None:
    """One run after the other in this process (``--workers 0``)."""
    from ..cosim.batch import close_sessions
    from .mc_timing import stamped
    try:
        for s in todo:
            finished.record(s, *stamped(run_one, dict(s), sha, None, str(ssp), trace_dt=trace_dt))
    finally:
        close_sessions()                   # the command line leaves with os._exit: no atexit
        finished.close()
