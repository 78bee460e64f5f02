"""The Monte Carlo plan on dask.distributed: one task per run, longest
expected missions first, on a scheduler's cluster or a LocalCluster of
single-threaded worker processes.

The SSP archive is shipped to the workers as bytes (``client.scatter``), so a
remote cluster needs the ``tfcosim`` package but no shared file system
(docs/montecarlo.md). A task lost by dask (a killed worker, ...) becomes a
failed row on the client, like a run that failed in the worker. Apart from
the runner (:mod:`tfcosim.studies.mc_run`) so that dask is imported only when
a plan runs on it.
"""
from __future__ import annotations

import time as _time
from typing import Callable, Dict, Mapping, Optional, Sequence, Tuple

from .mc_plan import expected_length
from .tables import StudyError

__all__ = ["require_distributed", "run_on_dask"]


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
    on dask, handing each row to ``finished.record(spec, row)`` as it
    arrives; ``finished.close()`` at the end. On any exception (a signal
    included) the tasks not yet done are cancelled."""
    client, cluster = _connect(scheduler, workers)
    futures: Dict[str, Tuple[object, Mapping[str, object]]] = {}
    try:
        _submit(client, futures, run, todo, sha, blob, trace_dt)
        _collect(futures, finished)
    except BaseException:
        for f, _ in futures.values():
            f.cancel()
        raise
    finally:
        finished.close()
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


def _submit(client, futures: Dict, run: Callable, todo, sha: str, blob: bytes, trace_dt) -> None:
    """Scatter the archive to every worker and submit one task per spec,
    longest expected first, into ``futures`` (key -> (future, spec))."""
    blob_f = client.scatter(blob, broadcast=True)
    token = f"{sha[:8]}-{int(_time.time() * 1e3) % 10 ** 9}"
    for s in sorted(todo, key=expected_length, reverse=True):
        f = client.submit(run, dict(s), sha, blob_f, None, trace_dt,
                          key=f"tfcosim-mc-{s['run_id']}-{token}", pure=False, retries=0,
                          priority=round(expected_length(s)))
        futures[f.key] = (f, s)


def _collect(futures: Dict, finished) -> None:
    """Each task's row as it completes (a lost task: a failed row)."""
    from dask.distributed import as_completed
    for f in as_completed([f for f, _ in futures.values()]):
        _, s = futures[f.key]
        try:
            row = f.result()
        except Exception as e:  # noqa: BLE001 - lost task (killed worker, ...)
            row = dict(s)
            row.update({"status": "failed", "reason": f"dask: {type(e).__name__}: {e}"[:500]})
        finished.record(s, row)
        f.release()
