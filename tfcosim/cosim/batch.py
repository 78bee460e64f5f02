"""Many runs of one system in one process, the FMU instances kept alive.

What a Monte Carlo worker uses (:mod:`tfcosim.studies.montecarlo`): a
:class:`Session` holds one system read from an SSP archive and one
:class:`~tfcosim.cosim.master.Master`. Its first run extracts and instantiates the
FMUs; every run ends with ``keep_instances=True`` (fmi2Terminate and
fmi2Reset, docs/architecture.md), so the next run only sets its parameters
(:meth:`~tfcosim.cosim.master.Master.set_parameters`), initialises and steps. A
run that fails frees the instances (the master does); the next one
instantiates afresh.

:func:`session` caches one session per process and thread, keyed by the
archive's hash and the parameter sets applied: a dask worker keeps its FMU
instances across all the tasks it runs. The archive comes as bytes (shipped
to a remote worker, no shared file system) or as a path.

A run records only the columns it asks for, into buffers reused across runs
(:class:`Recorder`, the master's results sink): no ``results.csv``, no
per-run allocation of full-length columns.
"""
from __future__ import annotations

import atexit
import hashlib
import shutil
import tempfile
import threading
from pathlib import Path
from typing import Callable, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..util.files import atomic_write

__all__ = ["Session", "Recorder", "session", "close_sessions", "archive_sha", "archive_path", "decimate"]


def archive_sha(blob: bytes) -> str:
    """The key of an SSP archive (first 20 hex digits of its SHA-256)."""
    return hashlib.sha256(blob).hexdigest()[:20]


class Recorder:
    """Results sink keeping ``columns`` (and the time) of one run.

    The buffers grow to the longest run seen and are reused; after a run,
    :meth:`arrays` returns views of the rows recorded (valid until the next
    run of the same recorder).
    """

    def __init__(self, columns: Sequence[str]):
        self.columns = list(columns)
        self._cap = 0
        self._time = np.zeros(0)
        self._buf = np.zeros((0, len(self.columns)))
        self._n = 0
        self._src_cols = None
        self._idx = None

    def start(self, rows: int) -> None:
        """Prepare for a run of at most ``rows`` rows (more are accepted)."""
        if rows > self._cap:
            self._grow(rows)
        self._n = 0

    def _grow(self, rows: int) -> None:
        cap = max(rows, 2 * self._cap)
        t, b = np.empty(cap), np.empty((cap, len(self.columns)))
        t[:self._n], b[:self._n] = self._time[:self._n], self._buf[:self._n]
        self._time, self._buf, self._cap = t, b, cap

    def __call__(self, time: np.ndarray, block: np.ndarray, columns: Sequence[str]) -> None:
        if columns is not self._src_cols:          # the master hands the same list every time
            pos = {c: i for i, c in enumerate(columns)}
            missing = [c for c in self.columns if c not in pos]
            if missing:
                raise KeyError(f"the system has no output {missing[0]!r}")
            self._src_cols, self._idx = columns, np.array([pos[c] for c in self.columns], np.intp)
        n, k = self._n, len(time)
        if n + k > self._cap:
            self._grow(n + k)
        self._time[n:n + k] = time
        np.take(block, self._idx, axis=1, out=self._buf[n:n + k])
        self._n = n + k

    def arrays(self) -> Tuple[np.ndarray, Dict[str, np.ndarray]]:
        """``(time, {column: values})`` of the rows recorded (views)."""
        n = self._n
        return self._time[:n], {c: self._buf[:n, j] for j, c in enumerate(self.columns)}


def decimate(n: int, every: int) -> np.ndarray:
    """Row indices ``0, every, 2*every, ...`` and always the last of ``n`` rows."""
    if n <= 0:
        return np.zeros(0, np.intp)
    idx = np.arange(0, n, max(1, int(every)), dtype=np.intp)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


class Session:
    """One system and its master, FMU instances kept between runs."""

    def __init__(self, ssp_path: Path, parameter_sets: Sequence[str] = ()):
        from .. import ssp as sspmod
        from .master import Master
        self._dir = Path(tempfile.mkdtemp(prefix="tfcosim-batch-"))
        try:
            self.desc = sspmod.read_ssp(Path(ssp_path), list(parameter_sets) or None, extract_dir=self._dir / "ssp")
            self.master = Master(self.desc)
        except BaseException:
            shutil.rmtree(self._dir, ignore_errors=True)
            raise
        self.base_step = self.master.base_step
        #: the description's parameter values (component, variable) -> value
        self.parameters = dict(self.desc.parameters)
        #: runs done (the first one instantiated the FMUs)
        self.runs = 0
        self._recorders: Dict[Tuple[str, ...], Recorder] = {}

    def run(self, parameters: Mapping[Tuple[str, str], object], stop_time: float,
            columns: Sequence[str], monitor: Optional[Callable] = None):
        """One run from t = 0 with ``parameters`` over the description's.

        Returns ``(outcome, time, data)``: the master's
        :class:`~tfcosim.cosim.master.RunOutcome` and the recorded ``columns`` of
        every row (views into buffers reused by the next run).
        """
        key = tuple(columns)
        rec = self._recorders.get(key)
        if rec is None:
            rec = self._recorders[key] = Recorder(columns)
        rec.start(int(round(stop_time / self.base_step)) + 1)
        self.master.set_parameters(dict(parameters))
        outcome = self.master.run(stop_time, monitor=monitor, keep_instances=True, sink=rec)
        self.runs += 1
        time, data = rec.arrays()
        return outcome, time, data

    def close(self) -> None:
        """Free the FMU instances and remove the extracted files."""
        try:
            self.master.close()
        finally:
            shutil.rmtree(self._dir, ignore_errors=True)


_sessions: Dict[tuple, Session] = {}
_lock = threading.Lock()


def archive_path(sha: str, blob: Optional[bytes], path: Optional[str]) -> Path:
    """The SSP archive ``sha`` as a file: ``path``, or ``blob`` written once to
    the temporary folder."""
    if blob is None:
        if not path:
            raise ValueError("an SSP archive is needed: give its bytes or its path")
        return Path(path)
    p = Path(tempfile.gettempdir()) / "tfcosim-ssp-cache" / f"{sha}.ssp"
    if not p.exists():
        atomic_write(p, lambda f: f.write(blob), mode="wb")
    return p


def session(sha: str, blob: Optional[bytes] = None, path: Optional[str] = None,
            parameter_sets: Sequence[str] = (), factory: Callable = Session):
    """This process's (and thread's) session of the archive ``sha``: built at
    the first call, then reused. ``blob`` (the archive's bytes, written once
    to the temporary folder) or ``path`` locates the archive. ``factory``:
    the session class (``factory(ssp_path, parameter_sets)``; default
    :class:`Session`, the FMUs; :class:`tfcosim.studies.batch_reference.ReferenceSession`,
    the in-process loop)."""
    key = (sha, tuple(parameter_sets), threading.get_ident(), factory)
    s = _sessions.get(key)
    if s is None:
        with _lock:
            s = _sessions.get(key)
            if s is None:
                s = _sessions[key] = factory(archive_path(sha, blob, path), parameter_sets)
    return s


def close_sessions() -> None:
    """Close every cached session of this process (also run at exit)."""
    while _sessions:
        _, s = _sessions.popitem()
        try:
            s.close()
        except Exception:  # noqa: BLE001 - best effort at exit
            pass


atexit.register(close_sessions)
