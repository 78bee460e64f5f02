"""Monte Carlo study on dask.distributed: ``tfcosim study montecarlo``.

Each run is the Table 3 mission geometry (start (−400, −400) at 40 m
altitude, goal (400, 400)) over a seeded random seabed of seven Gaussians
(terrain string ``random7:<seed>``, built by the SounderArray FMU itself:
:func:`components.seabed.random_gaussian_seabed`), at a random speed, with
random sensor noise and dropout. Every plan entry is run twice on the same
seeds: with the three sounders (extractor ``mode`` 0) and with the
single-altimeter baseline (``mode`` 1, the SSP parameter set
``baseline_altimeter``'s value), unless ``--no-baseline``.

Plan (:func:`plan`): run ``k`` of master seed ``S`` draws from
``numpy.random.Generator(PCG64([S, k]))``, in this order: the terrain seed
(integer in [0, 2³¹−1)), the speed U(:data:`MC_RANGES` ``speed_mps``), the
range-noise standard deviation U(``noise_std_m``), the per-beam per-ping
dropout probability U(``dropout_prob``) and the sounders' noise seed. So a
run's parameters depend only on (S, k): a larger ``--runs`` extends a plan
without changing its first runs.

Execution (:func:`run_plan`): one dask task per run (engine ``fmpy``: the
four FMUs under our master, in the worker process), longest expected
missions first; ``--workers 0`` runs the plan in this process instead. The
SSP archive is shipped to the workers as bytes (``client.scatter``), so a
remote cluster needs the ``tfcosim`` package but no shared file system
(docs/montecarlo.md). A worker keeps its FMU instances across its runs
(:mod:`tfcosim.cosim.batch`: one master per process, fmi2Reset between runs,
about 10 ms of set-up per run instead of about 0.2 s) and records only the
columns the evaluation reads; a run returns its row (the draws and the
metrics of :func:`run_metrics`, the names of a run's summary.json) and,
with ``trace_dt``, a decimated trace, never a results file. A task never
raises: an exception becomes a row with ``status = "failed"`` and the
reason; a task lost by dask (a killed worker) is recorded the same way on
the client. Each finished run is written at once to
``OUT/rows/<run_id>.json`` (its trace first, to ``OUT/traces/<run_id>.npz``);
a second invocation with the same ``--out`` skips every run that has a row
(``--retry-failed`` reruns the failed ones) and refuses a folder whose rows
come from a different plan. At the end all rows are collected into
``OUT/montecarlo.csv`` (one row per run), ``OUT/summary.json``,
``OUT/montecarlo.md`` and the plots (:mod:`tfcosim.studies.mc_figures`).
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
from .tables import StudyError, command_line, markdown_table, write_table

__all__ = ["MC_RANGES", "START", "GOAL", "START_ALTITUDE_M", "plan", "run_one", "run_plan",
           "aggregate", "run_montecarlo_study", "SYSTEMS"]

#: Ranges of the per-run draws (uniform). Speeds: the paper's 1-3 m/s.
#: Noise: a single-beam echo sounder's range accuracy is of order 0.1 % of
#: the range to a few cm; 0-0.25 m at 10-20 m slant range is pessimistic.
#: Dropout: 0-10 % of pings per beam without a return (soft sediment,
#: aeration, steep incidence).
MC_RANGES = {"speed_mps": (1.0, 3.0), "noise_std_m": (0.0, 0.25), "dropout_prob": (0.0, 0.10)}
#: the Table 3 mission's geometry (:mod:`tfcosim.mission.scenarios`) over each random seabed
START = scenarios.SCENARIOS["table3"].start_xy_m
GOAL = scenarios.SCENARIOS["table3"].goal_xy_m
START_ALTITUDE_M = scenarios.START_ALTITUDE_M
#: --fast: start at h_d and simulate this long (s).
FAST_STOP_TIME = 60.0
FAST_START_ALTITUDE_M = 10.0
#: desired altitude of every run (m): the mission's h_d, not varied
H_D_M = scenarios.SCENARIOS["table3"].h_d_m
#: system name -> (run id prefix, extractor mode)
SYSTEMS = {"three-sounder": ("ts", 0), "altimeter": ("alt", 1)}
_INT31 = 2 ** 31 - 1


#: engines a Monte Carlo run can use: the FMUs under our master, or the in-process loop
MC_ENGINES = ("fmpy", "reference")


def plan(n_runs: int, seed: int = 0, fast: bool = False, baseline: bool = True,
         engine: str = "fmpy") -> List[Dict[str, object]]:
    """The run specifications (JSON-serialisable dicts) of a Monte Carlo plan;
    ``engine`` (:data:`MC_ENGINES`) is part of each, so a folder's rows never
    mix engines."""
    if engine not in MC_ENGINES:
        raise StudyError(f"--engine {engine!r}: montecarlo runs {' or '.join(MC_ENGINES)}")
    if not isinstance(n_runs, int) or n_runs < 1:
        raise StudyError(f"--runs {n_runs!r}: must be a positive integer")
    if not isinstance(seed, int) or seed < 0:
        raise StudyError(f"--seed {seed!r}: must be a non-negative integer")
    specs = []
    for k in range(n_runs):
        rng = np.random.Generator(np.random.PCG64([seed, k]))
        terrain_seed = int(rng.integers(0, _INT31))
        speed = float(rng.uniform(*MC_RANGES["speed_mps"]))
        noise = float(rng.uniform(*MC_RANGES["noise_std_m"]))
        dropout = float(rng.uniform(*MC_RANGES["dropout_prob"]))
        sounder_seed = int(rng.integers(0, _INT31))
        for system, (prefix, mode) in SYSTEMS.items():
            if mode == 1 and not baseline:
                continue
            specs.append({
                "run_id": f"{prefix}-{k:04d}", "index": k, "plan_seed": seed, "system": system, "mode": mode,
                "terrain": f"random7:{terrain_seed}", "speed_mps": speed, "noise_std_m": noise,
                "dropout_prob": dropout, "sounder_seed": sounder_seed,
                "start_altitude_m": FAST_START_ALTITUDE_M if fast else START_ALTITUDE_M,
                "stop_time_s": FAST_STOP_TIME if fast else None, "engine": engine,
            })
    return specs


# ---------------------------------------------------------------------------
# one run (executes in a dask worker)
# ---------------------------------------------------------------------------
#: result columns a run records (the evaluation's inputs)
RUN_COLUMNS = ("vehicle.x", "vehicle.y", "vehicle.z", "controller.delta_s", "extractor.bottom_lock")
#: the trace columns of ``trace_dt`` (plus ``time`` and ``altitude_true``)
TRACE_COLUMNS = ("vehicle.x", "vehicle.y", "vehicle.z", "controller.delta_s", "extractor.bottom_lock")
#: default stop time = margin x straight-line distance / speed (the run ends at the goal)
STOP_TIME_MARGIN = scenarios.STOP_TIME_MARGIN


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
            ("controller", "x_goal"): GOAL[0], ("controller", "y_goal"): GOAL[1]}


def stop_time(spec: Mapping[str, object], base_step: float) -> float:
    """``stop_time_s`` of the spec, else the margin over the straight line at its speed."""
    st = spec.get("stop_time_s")
    if st is not None:
        return round(float(st) / base_step) * base_step
    dist = math.hypot(GOAL[0] - START[0], GOAL[1] - START[1])
    return math.ceil(STOP_TIME_MARGIN * dist / float(spec["speed_mps"]) / base_step) * base_step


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
# the plan on a cluster
# ---------------------------------------------------------------------------
def _row_path(out: Path, run_id: str) -> Path:
    return out / "rows" / f"{run_id}.json"


def _spec_key(spec: Mapping[str, object]) -> str:
    return json.dumps(spec, sort_keys=True)


def _load_done(out: Path, specs: Sequence[Mapping[str, object]]) -> Dict[str, Dict[str, object]]:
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


def _expected_length(spec: Mapping[str, object]) -> float:
    """Simulated seconds a run is expected to take (longest first balances the workers)."""
    if spec.get("stop_time_s") is not None:
        return float(spec["stop_time_s"])
    return math.hypot(GOAL[0] - START[0], GOAL[1] - START[1]) / float(spec["speed_mps"])


def run_plan(out: Path, specs: Sequence[Mapping[str, object]], ssp: Path, scheduler: Optional[str] = None,
             workers: int = 2, retry_failed: bool = False, quiet: bool = False,
             trace_dt: Optional[float] = None) -> Dict[str, object]:
    """Run every spec that has no row yet in ``out/rows/``.

    ``workers`` 0 runs the plan in this process, one run after the other
    (no dask); otherwise on the dask scheduler ``scheduler`` or on a
    LocalCluster of ``workers`` single-threaded processes. With ``trace_dt``
    each run also writes ``out/traces/<run_id>.npz`` (see :func:`run_one`).

    Returns ``{"executed": [run ids], "skipped": [run ids], "rows": {id: row}}``.
    """
    out = Path(out)
    ids = [str(s["run_id"]) for s in specs]
    if len(set(ids)) != len(ids):
        raise StudyError("Monte Carlo plan: duplicate run ids")
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 0:
        raise StudyError(f"--workers {workers!r}: must be a non-negative integer (0: in this process)")
    if trace_dt is not None and not (isinstance(trace_dt, (int, float)) and math.isfinite(trace_dt)
                                     and trace_dt > 0):
        raise StudyError(f"trace interval {trace_dt!r}: must be a positive number of seconds")
    Client = None
    if workers or scheduler:
        try:
            from dask.distributed import Client, LocalCluster, as_completed
        except ImportError as e:  # pragma: no cover - optional dependency
            raise StudyError(f"the montecarlo study needs dask.distributed ({e}); "
                             "pip install 'tfcosim[studies]'") from None
    (out / "rows").mkdir(parents=True, exist_ok=True)
    done = _load_done(out, specs)
    todo = [s for s in specs if str(s["run_id"]) not in done
            or (retry_failed and done[str(s["run_id"])].get("status") != "ok")]
    skipped = [i for i in ids if i not in {str(s["run_id"]) for s in todo}]
    rows = dict(done)
    if not quiet and skipped:
        print(f"montecarlo: {len(skipped)} run(s) already in {out / 'rows'}, skipped", flush=True)
    if not todo:
        return {"executed": [], "skipped": skipped, "rows": rows}
    blob = Path(ssp).read_bytes()
    from ..cosim.batch import archive_sha
    sha = archive_sha(blob)
    executed: List[str] = []
    try:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), unit="run", desc="montecarlo", disable=quiet, smoothing=0.1)
    except ImportError:  # pragma: no cover
        bar = None
    n_failed = 0

    def record(s, row):
        nonlocal n_failed
        _write_trace(out, str(s["run_id"]), row)
        _write_row(out, s, row)            # the row last: a row on disk means the run is complete
        rows[str(s["run_id"])] = row
        executed.append(str(s["run_id"]))
        n_failed += row.get("status") != "ok"
        if bar is not None:
            bar.update(1)
            bar.set_postfix(failed=n_failed, refresh=False)

    if Client is None:                     # in this process
        from ..cosim.batch import close_sessions
        try:
            for s in todo:
                record(s, run_one(dict(s), sha, None, str(ssp), trace_dt=trace_dt))
        finally:
            close_sessions()               # the command line leaves with os._exit: no atexit
            if bar is not None:
                bar.close()
        return {"executed": executed, "skipped": skipped, "rows": rows}

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    futures = {}
    try:
        blob_f = client.scatter(blob, broadcast=True)
        token = f"{sha[:8]}-{int(_time.time() * 1e3) % 10 ** 9}"
        for s in sorted(todo, key=_expected_length, reverse=True):
            f = client.submit(run_one, dict(s), sha, blob_f, None, trace_dt,
                              key=f"tfcosim-mc-{s['run_id']}-{token}", pure=False, retries=0,
                              priority=round(_expected_length(s)))
            futures[f.key] = (f, s)
        for f in as_completed([f for f, _ in futures.values()]):
            _, s = futures[f.key]
            try:
                row = f.result()
            except Exception as e:  # noqa: BLE001 - lost task (killed worker, ...)
                row = dict(s)
                row.update({"status": "failed", "reason": f"dask: {type(e).__name__}: {e}"[:500]})
            record(s, row)
            f.release()
    except BaseException:
        for f, _ in futures.values():
            f.cancel()
        raise
    finally:
        if bar is not None:
            bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    return {"executed": executed, "skipped": skipped, "rows": rows}


# ---------------------------------------------------------------------------
# tables and plots
# ---------------------------------------------------------------------------
TABLE_COLUMNS = ["run_id", "index", "system", "mode", "terrain", "speed_mps", "noise_std_m", "dropout_prob",
                 "sounder_seed", "status", "reason", "success", "reached_goal", "collided", "contact_events",
                 "min_clearance_m", "max_abs_altitude_error_m", "max_error_above_m", "max_error_below_m",
                 "rms_altitude_error_m", "settle_time_s", "stern_plane_saturation_fraction",
                 "stern_plane_saturation_fraction_settled", "stern_plane_sign_flips_per_s",
                 "stern_plane_mean_rate_deg_s", "stern_plane_rms_deg", "lost_bottom_lock_events",
                 "lost_bottom_lock_fraction", "first_contact_time_s", "final_goal_distance_m", "sim_time_s",
                 "wall_time_s", "cpu_time_s", "z0_m", "start_altitude_m", "stop_time_s", "plan_seed", "engine",
                 "worker"]


def _success(r: Mapping[str, object]) -> bool:
    return r.get("status") == "ok" and bool(r.get("reached_goal")) and not r.get("collided")


def _pct(vals, q):
    v = [x for x in vals if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def system_summary(rows: Sequence[Mapping[str, object]]) -> Dict[str, object]:
    ok = [r for r in rows if r.get("status") == "ok"]
    err = [r.get("max_abs_altitude_error_m") for r in ok]
    return {
        "runs": len(rows), "ok": len(ok), "failed": len(rows) - len(ok),
        "success": sum(_success(r) for r in rows),
        "success_rate": (sum(_success(r) for r in rows) / len(rows)) if rows else None,
        "reached_goal": sum(bool(r.get("reached_goal")) for r in ok),
        "contact_runs": sum(bool(r.get("collided")) for r in ok),
        "contact_events": sum(int(r.get("contact_events") or 0) for r in ok),
        "lock_loss_runs": sum(int(r.get("lost_bottom_lock_events") or 0) > 0 for r in ok),
        "lock_loss_events": sum(int(r.get("lost_bottom_lock_events") or 0) for r in ok),
        "max_abs_err_median_m": _pct(err, 50), "max_abs_err_p95_m": _pct(err, 95),
        "max_abs_err_max_m": _pct(err, 100),
        "rms_err_median_m": _pct([r.get("rms_altitude_error_m") for r in ok], 50),
        "min_clearance_min_m": _pct([r.get("min_clearance_m") for r in ok], 0),
        "min_clearance_p5_m": _pct([r.get("min_clearance_m") for r in ok], 5),
        "runs_below_half_h_d": sum((r.get("min_clearance_m") or 0.0) < H_D_M / 2 for r in ok),
        "max_below_median_m": _pct([r.get("max_error_below_m") for r in ok], 50),
        "max_below_max_m": _pct([r.get("max_error_below_m") for r in ok], 100),
        "max_above_max_m": _pct([r.get("max_error_above_m") for r in ok], 100),
        "stern_plane_saturation_median": _pct([r.get("stern_plane_saturation_fraction") for r in ok], 50),
        "stern_plane_saturation_settled_median": _pct([r.get("stern_plane_saturation_fraction_settled") for r in ok], 50),
    }


def aggregate(out: Path, specs: Sequence[Mapping[str, object]], rows: Mapping[str, Mapping[str, object]],
              quiet: bool = True, command: str = "", extra: Optional[Mapping[str, object]] = None
              ) -> Dict[str, object]:
    """Write montecarlo.csv, summary.json, montecarlo.md and the plots."""
    out = Path(out)
    table = []
    for s in specs:
        r = rows.get(str(s["run_id"]))
        if r is None:
            continue
        r = dict(r)
        r["success"] = _success(r)
        table.append(r)
    table.sort(key=lambda r: (r["system"] != "three-sounder", r["index"]))
    more = [c for c in (table[0].keys() if table else []) if c not in TABLE_COLUMNS]
    write_table(out / "montecarlo.csv", table, TABLE_COLUMNS + more)
    by_sys = {name: [r for r in table if r["system"] == name] for name in SYSTEMS}
    summ: Dict[str, object] = {"command": command, "runs_planned": len(specs), "runs_recorded": len(table),
                               "failed_runs": sum(r.get("status") != "ok" for r in table),
                               "ranges": {k: list(v) for k, v in MC_RANGES.items()},
                               "systems": {k: system_summary(v) for k, v in by_sys.items() if v}}
    # paired comparison on the same seeds
    ts = {r["index"]: r for r in by_sys["three-sounder"] if r.get("status") == "ok"}
    alt = {r["index"]: r for r in by_sys["altimeter"] if r.get("status") == "ok"}
    both = sorted(set(ts) & set(alt))
    if both:
        summ["paired"] = {
            "pairs": len(both),
            "altimeter_contact_three_sounder_none": sum(bool(alt[i].get("collided")) and not ts[i].get("collided")
                                                         for i in both),
            "three_sounder_contact_altimeter_none": sum(bool(ts[i].get("collided")) and not alt[i].get("collided")
                                                         for i in both),
            "three_sounder_lower_max_error": sum((ts[i].get("max_abs_altitude_error_m") or math.inf)
                                                 < (alt[i].get("max_abs_altitude_error_m") or math.inf) for i in both),
            "three_sounder_higher_min_clearance": sum((ts[i].get("min_clearance_m") or -math.inf)
                                                      > (alt[i].get("min_clearance_m") or -math.inf) for i in both),
        }
    failed = [r for r in table if r.get("status") != "ok"]
    summ["failures"] = [{"run_id": r["run_id"], "reason": r.get("reason", "")} for r in failed]
    figs = []
    if any(r.get("status") == "ok" for r in table):
        from .mc_figures import plot_montecarlo
        figs = plot_montecarlo(out, by_sys, MC_RANGES["speed_mps"], H_D_M)
    summ["figures"] = [p.name for p in figs]
    summ.update(extra or {})
    write_json(out / "summary.json", summ)
    cols = [("runs", "runs"), ("ok", "ok"), ("failed", "failed"), ("success_rate", "success rate"),
            ("contact_runs", "runs with contact"), ("contact_events", "contacts"),
            ("lock_loss_runs", "runs with lock loss"), ("lock_loss_events", "lock losses"),
            ("max_abs_err_median_m", "max err median (m)"), ("max_abs_err_p95_m", "max err p95 (m)"),
            ("max_abs_err_max_m", "max err max (m)"), ("rms_err_median_m", "RMS median (m)"),
            ("max_below_max_m", "max below h_d (m)"), ("max_above_max_m", "max above h_d (m)"),
            ("min_clearance_min_m", "min clearance (m)"), ("runs_below_half_h_d", "runs < h_d/2"),
            ("stern_plane_saturation_median", "δs sat median")]
    srows = [{"system": k, **v} for k, v in summ["systems"].items()]
    md = (f"# Study `montecarlo`\n\nCommand: `{command}`\n\n"
          + markdown_table(srows, [("system", "system")] + cols))
    if "paired" in summ:
        p = summ["paired"]
        md += (f"\nSame seeds ({p['pairs']} pairs): altimeter contact where the three sounders had none: "
               f"{p['altimeter_contact_three_sounder_none']}; the reverse: "
               f"{p['three_sounder_contact_altimeter_none']}; three sounders with the smaller max error: "
               f"{p['three_sounder_lower_max_error']}.\n")
    if failed:
        md += "\nFailed runs:\n\n" + "".join(f"- `{r['run_id']}`: {r.get('reason', '')}\n" for r in failed)
    atomic_write(out / "montecarlo.md", lambda f: f.write(md))
    if not quiet:
        print(md)
    return summ




def run_montecarlo_study(ctx) -> Dict[str, object]:
    """The study of the command line; ``ctx``: the study's options (a
    ``StudyContext``: out, fast, engine, ssp, quiet, argv, runs, seed,
    scheduler, workers, retry_failed, baseline)."""
    from ..mission.run import default_ssp_path, ensure_built
    n = ctx.runs if ctx.runs is not None else (4 if ctx.fast else 200)
    specs = plan(n, ctx.seed, fast=ctx.fast, baseline=ctx.baseline, engine=ctx.engine)
    ssp = ensure_built(Path(ctx.ssp) if ctx.ssp else default_ssp_path())
    res = run_plan(ctx.out, specs, ssp, scheduler=ctx.scheduler, workers=ctx.workers,
                   retry_failed=ctx.retry_failed, quiet=ctx.quiet)
    return aggregate(ctx.out, specs, res["rows"], quiet=ctx.quiet, command=command_line(ctx),
                     extra={"executed": len(res["executed"]), "skipped": len(res["skipped"]),
                            "scheduler": ctx.scheduler or (f"LocalCluster({ctx.workers} processes)" if ctx.workers
                                                          else "in this process")})
