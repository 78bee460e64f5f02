"""The Monte Carlo plan on dask.distributed: one task per run, longest
expected missions first, on a scheduler's cluster or a LocalCluster of
single-threaded worker processes.

The SSP archive is shipped to the workers as bytes (``client.scatter``), so a
remote cluster needs the ``tfcosim`` package but no shared file system
(docs/montecarlo.md). Before the first mission every worker present is
warmed (:func:`warm_worker`: the imports, the system read, the FMUs
instantiated, by a one-second mission whose row is dropped), and the
worker's periodic work for its dashboard is paused for the study and
resumed at the end (:data:`QUIET_CALLBACKS`: the statistical profiler, which
samples every thread's stack every 10 ms, the event loop's health ticks and
the system monitor; their cost grows with the wall time, so with the load of
the machine). Each mission task returns its row and a stamp of the
worker's clocks (:func:`tfcosim.studies.mc_timing.stamped`), so the study
reports the worker time per mission. A task lost by dask (a killed worker,
...) becomes a failed row on the client, like a run that failed in the
worker. Apart from the runner (:mod:`tfcosim.studies.mc_run`) so that dask
is imported only when a plan runs on it.
"""
from __future__ import annotations

import time as _time
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from .mc_plan import expected_length
from .mc_timing import stamped
from .tables import StudyError

__all__ = ["require_distributed", "run_on_dask", "warm_worker", "WARM_STOP_S", "QUIET_CALLBACKS"]

#: simulated seconds of the warm-up mission (enough to instantiate, initialise and step every FMU)
WARM_STOP_S = 1.0
#: the dask worker's periodic callbacks paused during a study: its statistical profiler,
#: the event loop's health ticks and the system monitor (dashboard figures; the memory
#: limits are checked by the worker's memory monitor, which keeps running, and the heartbeats)
QUIET_CALLBACKS = ("profile", "profile-cycle", "tick", "ticks", "monitor")


def require_distributed() -> None:
    """:class:`StudyError` (install hint) unless dask.distributed can be imported."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed  # noqa: F401
    except ImportError as e:  # pragma: no cover - optional dependency
        raise StudyError(f"the montecarlo study needs dask.distributed ({e}); "
                         "pip install 'tfcosim[studies]'") from None


def run_on_dask(run: Callable, todo: Sequence[Mapping[str, object]], sha: str, blob: bytes,
                trace_dt: Optional[float], scheduler: Optional[str], workers: int, finished) -> None:
    """Run ``run(spec, sha, blob, None, trace_dt)`` for every spec of ``todo``
    on dask, handing each row to ``finished.record(spec, row, stamp)`` as it
    arrives (``finished.warmups``: the warm-ups' stamps); ``finished.close()``
    at the end. On any exception (a signal included) the tasks not yet done
    are cancelled."""
    client, cluster = _connect(scheduler, workers)
    futures: Dict[str, Tuple[object, Mapping[str, object]]] = {}
    paused: List[str] = []
    try:
        paused = _set_quiet(client, False)
        blob_f = client.scatter(blob, broadcast=True)
        finished.warmups.extend(_warm(client, run, todo[0], sha, blob_f))
        _submit(client, futures, run, todo, sha, blob_f, trace_dt)
        _collect(futures, finished)
    except BaseException:
        for f, _ in futures.values():
            f.cancel()
        raise
    finally:
        finished.close()
        try:
            if paused and cluster is None:
                _set_quiet(client, True, paused)     # a cluster of the user's: as it was
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def _connect(scheduler: Optional[str], workers: int):
    """``(client, cluster)``: a client of the scheduler (cluster None), or of
    a new LocalCluster of ``workers`` single-threaded processes."""
    from dask.distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster


def _callbacks_switch(on: bool, dask_worker=None) -> bool:
    """On a worker: stop (``on`` False) or start its :data:`QUIET_CALLBACKS`;
    True if it had any."""
    pcs = [dask_worker.periodic_callbacks.get(k) for k in QUIET_CALLBACKS]
    pcs = [pc for pc in pcs if pc is not None]
    for pc in pcs:
        if on and not pc.is_running():
            pc.start()
        elif not on:
            pc.stop()
    return bool(pcs)


def _set_quiet(client, on: bool, workers: Optional[Sequence[str]] = None) -> List[str]:
    """Pause (``on`` False) or resume the :data:`QUIET_CALLBACKS` of
    ``workers`` (default: every worker present); the workers that have any."""
    try:
        res = client.run(_callbacks_switch, on, workers=list(workers) if workers else None, on_error="return")
    except Exception:  # noqa: BLE001 - a worker that cannot be reached keeps its callbacks
        return []
    return [w for w, had in res.items() if had is True]


def warm_worker(run: Callable, spec: Mapping[str, object], sha: str, blob) -> Dict[str, object]:
    """In a worker, before its first mission: ``spec`` flown for
    :data:`WARM_STOP_S` simulated seconds (its row dropped) so that the
    imports, the system and the FMU instances of this process are ready;
    the stamp of the warm-up (:func:`tfcosim.studies.mc_timing.stamped`)."""
    warm = dict(spec, stop_time_s=WARM_STOP_S)
    return stamped(run, warm, sha, blob, None, None)[1]


def _warm(client, run: Callable, spec: Mapping[str, object], sha: str, blob_f) -> List[Dict[str, object]]:
    """Warm every worker present (one task pinned to each) and wait; their stamps."""
    addrs = list(client.ncores())                  # every worker (scheduler_info may list only a few)
    token = f"{sha[:8]}-{int(_time.time() * 1e3) % 10 ** 9}"
    futs = [client.submit(warm_worker, run, dict(spec), sha, blob_f, key=f"tfcosim-mc-warm-{i}-{token}",
                          workers=[a], allow_other_workers=False, pure=False) for i, a in enumerate(addrs)]
    stamps = []
    for f in futs:
        try:
            stamps.append(f.result())
        except Exception:  # noqa: BLE001 - a worker lost while warming: its missions warm it
            pass
        f.release()
    return stamps


def _submit(client, futures: Dict, run: Callable, todo, sha: str, blob_f, trace_dt) -> None:
    """Submit one task per spec, longest expected first, into ``futures``
    (key -> (future, spec)); each returns ``(row, stamp)``."""
    token = f"{sha[:8]}-{int(_time.time() * 1e3) % 10 ** 9}"
    for s in sorted(todo, key=expected_length, reverse=True):
        f = client.submit(stamped, run, dict(s), sha, blob_f, None, trace_dt,
                          key=f"tfcosim-mc-{s['run_id']}-{token}", pure=False, retries=0,
                          priority=round(expected_length(s)))
        futures[f.key] = (f, s)


def _collect(futures: Dict, finished) -> None:
    """Each task's row as it completes (a lost task: a failed row)."""
    from dask.distributed import as_completed
    for f in as_completed([f for f, _ in futures.values()]):
        _, s = futures[f.key]
        stamp = None
        try:
            row, stamp = f.result()
        except Exception as e:  # noqa: BLE001 - lost task (killed worker, ...)
            row = dict(s)
            row.update({"status": "failed", "reason": f"dask: {type(e).__name__}: {e}"[:500]})
        finished.record(s, row, stamp)
        f.release()
