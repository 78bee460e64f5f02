"""What a Monte Carlo study's missions cost the processes that run them:
the worker time per mission.

Each mission task is stamped in its worker (:func:`stamped`): the wall
clock (``time.time``) and the worker process's CPU time (``process_time``:
every thread of the process, so the dask worker's own event loop and
communication are counted) when the task starts and ends. A worker's span
runs from the start of its first mission to the end of its last one, so it
holds the missions, the work between them in the worker (deserialising the
next task, returning the row) and the wait for the next task (scheduling);
the warm-up before the first mission (imports, reading the system,
instantiating the FMUs: :func:`tfcosim.studies.mc_dask.warm_worker`) is
stamped apart and not in the span, but in the study's wall time.

    worker time per mission = sum over workers of (last end - first start) / missions

and the same with the CPU clocks. Against one in-process mission of the same
plan (the same missions run one after the other in one process, instances
kept, after one untimed mission: ``benchmarks/mc_workers.py``), the ratio is
what running on workers adds per mission. Pure arithmetic, no clock here
except in :func:`stamped`.
"""
from __future__ import annotations

import os
import socket
import time as _time
from typing import Callable, Dict, Iterable, Mapping, Optional, Tuple

__all__ = ["stamped", "worker_time", "overhead_ratio", "timing_line"]


def stamped(run: Callable, *args, **kwargs) -> Tuple[object, Dict[str, object]]:
    """``(run(*args, **kwargs), stamp)``: the stamp holds this process's id
    (``worker`` = host:pid), the wall clock ``t0``/``t1`` and the process's
    CPU time ``c0``/``c1`` (s) at the start and the end of the call, and the
    CPU time of the calling thread alone (``thread_cpu_s``: the mission
    without the rest of the process, e.g. a dask worker's event loop)."""
    t0, c0, h0 = _time.time(), _time.process_time(), _time.thread_time()
    out = run(*args, **kwargs)
    return out, {"worker": f"{socket.gethostname()}:{os.getpid()}", "t0": t0, "t1": _time.time(),
                 "c0": c0, "c1": _time.process_time(), "thread_cpu_s": _time.thread_time() - h0}


def worker_time(stamps: Iterable[Mapping[str, object]],
                warmups: Iterable[Mapping[str, object]] = ()) -> Optional[Dict[str, object]]:
    """The worker time per mission of the mission ``stamps`` (see the module's
    docstring); ``warmups``: the stamps of the workers' warm-ups (reported per
    worker, not in the spans). None without a stamp.

    Returns ``missions``, ``workers``, ``wall_per_mission_s`` and
    ``cpu_per_mission_s`` (the spans over the missions), ``in_missions_wall_s``
    and ``in_missions_cpu_s`` (the stamped calls themselves, per mission;
    ``in_missions_thread_cpu_s``: the calling thread's CPU alone, None if a
    stamp lacks it),
    ``between_missions_s`` (span minus the calls, summed over the workers:
    what the worker spent on other work or waiting between missions),
    ``warmup_wall_s`` / ``warmup_cpu_s`` (the largest warm-up of a worker, the
    sum over the workers) and ``per_worker`` (each worker's missions,
    ``span_s``, ``cpu_s``, ``warmup_s``).
    """
    by: Dict[str, list] = {}
    for s in stamps:
        by.setdefault(str(s["worker"]), []).append(s)
    if not by:
        return None
    warm: Dict[str, Mapping[str, object]] = {str(w["worker"]): w for w in warmups}
    per: Dict[str, Dict[str, object]] = {}
    for w, ss in sorted(by.items()):
        per[w] = {"missions": len(ss),
                  "span_s": max(float(s["t1"]) for s in ss) - min(float(s["t0"]) for s in ss),
                  "cpu_s": max(float(s["c1"]) for s in ss) - min(float(s["c0"]) for s in ss),
                  "calls_s": sum(float(s["t1"]) - float(s["t0"]) for s in ss),
                  "calls_cpu_s": sum(float(s["c1"]) - float(s["c0"]) for s in ss)}
        if w in warm:
            per[w]["warmup_s"] = float(warm[w]["t1"]) - float(warm[w]["t0"])
            per[w]["warmup_cpu_s"] = float(warm[w]["c1"]) - float(warm[w]["c0"])
    n = sum(p["missions"] for p in per.values())
    wu = [(float(w["t1"]) - float(w["t0"]), float(w["c1"]) - float(w["c0"])) for w in warm.values()]
    return {"missions": n, "workers": len(per),
            "wall_per_mission_s": sum(p["span_s"] for p in per.values()) / n,
            "cpu_per_mission_s": sum(p["cpu_s"] for p in per.values()) / n,
            "in_missions_wall_s": sum(p["calls_s"] for p in per.values()) / n,
            "in_missions_cpu_s": sum(p["calls_cpu_s"] for p in per.values()) / n,
            "in_missions_thread_cpu_s": (sum(float(s["thread_cpu_s"]) for ss in by.values() for s in ss) / n
                                         if all("thread_cpu_s" in s for ss in by.values() for s in ss) else None),
            "between_missions_s": sum(p["span_s"] - p["calls_s"] for p in per.values()),
            "warmup_wall_s": {"max": max((a for a, _ in wu), default=None), "sum": sum(a for a, _ in wu)},
            "warmup_cpu_s": {"max": max((b for _, b in wu), default=None), "sum": sum(b for _, b in wu)},
            "per_worker": per}


def overhead_ratio(report: Mapping[str, object], in_process_wall_s: float,
                   in_process_cpu_s: float) -> Dict[str, float]:
    """The worker time per mission over one in-process mission's (wall, CPU)."""
    if not (in_process_wall_s > 0 and in_process_cpu_s > 0):
        raise ValueError("the in-process mission's times must be positive")
    return {"wall": float(report["wall_per_mission_s"]) / in_process_wall_s,
            "cpu": float(report["cpu_per_mission_s"]) / in_process_cpu_s}


def timing_line(report: Optional[Mapping[str, object]]) -> str:
    """One sentence of montecarlo.md about the worker time per mission ('' without a report)."""
    if not report:
        return ""
    wu = report["warmup_wall_s"]
    warm = (f"; warm-up before the first mission {wu['max']:.2f} s wall at most per worker"
            if wu["max"] is not None else "")
    return (f"Worker time per mission: {report['wall_per_mission_s']:.3f} s wall, "
            f"{report['cpu_per_mission_s']:.3f} s CPU ({report['missions']} missions on "
            f"{report['workers']} worker(s); in the missions themselves {report['in_missions_wall_s']:.3f} s "
            f"wall, {report['in_missions_cpu_s']:.3f} s CPU{warm}).\n")
