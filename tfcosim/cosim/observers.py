"""What watches a run, chunk by chunk: the recorder (every output at every
base step, streamed to a sink in chunks when one is given, so memory stays
bounded), the non-finite guard, the signal guard, the monitors (seabed
contact, goal, test hooks) and the progress bar.

The master calls the algorithm for every tick and :meth:`Recorder.row`
after it; every :data:`CHUNK` ticks (and at the end) it flushes the chunk
into the record and asks :func:`check_chunk` whether to stop.
"""
from __future__ import annotations

import signal
import threading
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

__all__ = ["CHUNK", "SigintGuard", "Recorder", "Progress", "check_chunk", "Monitor", "Stop"]

#: ticks between checks for non-finite values, signals, monitors and progress
CHUNK = 250

#: ``monitor(time, data, k0, k1)``: the rows recorded so far (``data``:
#: column -> values, rows ``k0..k1`` new since the last call); returns None,
#: ``(row, reason)`` or ``(row, reason, status)`` to stop at ``row``
Monitor = Callable[[np.ndarray, Dict[str, np.ndarray], int, int], Optional[tuple]]
#: (absolute row to end at, status, reason)
Stop = Tuple[int, str, str]


class SigintGuard:
    """SIGINT, SIGTERM and SIGHUP handler for the duration of a run (main
    thread only).

    The FMUs run Python code in this interpreter; a KeyboardInterrupt raised
    inside an FMU callback becomes fmi2Fatal and the pythonfmu runtime drops
    the instance's objects (docs/fmus.md). So the first signal only sets
    :attr:`hit` (and :attr:`signum`); the run stops at the next check (every
    :data:`CHUNK` ticks) with status "interrupted" and every instance is
    freed normally. A second signal raises KeyboardInterrupt as usual.
    """

    SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))

    def __init__(self):
        self.hit = False
        self.signum = None
        self._previous = {}
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                try:
                    if signal.getsignal(sig) is not signal.SIG_IGN:   # respect an ignored signal
                        self._previous[sig] = signal.signal(sig, self._handle)
                except (ValueError, OSError, TypeError):  # pragma: no cover - embedded interpreters
                    pass

    def _handle(self, signum, frame):
        if self.hit:
            raise KeyboardInterrupt
        self.hit, self.signum = True, signum

    def reason(self, t: float) -> str:
        """``interrupted by the user at t=... s`` (SIGINT) or ``interrupted by SIGTERM at ...``."""
        if self.signum in (None, getattr(signal, "SIGINT", 2)):
            return f"interrupted by the user at t={t:g} s"
        return f"interrupted by {signal.Signals(self.signum).name} at t={t:g} s"

    def restore(self):
        for sig, prev in self._previous.items():
            try:
                signal.signal(sig, prev)
            except (ValueError, OSError, TypeError):  # pragma: no cover
                pass
        self._previous = {}


class Recorder:
    """Every numeric output (and String output) at every base step.

    ``rec[i]`` is absolute row ``off + i``; columns as ``exchange.rec_columns``
    (Reals, then Booleans and Integers as floats). Without a sink it holds
    the whole run; with one it holds one chunk (plus the row before it),
    hands every row to the sink exactly once, in order, and moves on.
    Per tick :meth:`row` copies the value arrays into a staging chunk (one
    copy per value array, nothing allocated); :meth:`flush` moves the
    staged rows into ``rec`` in one vectorised copy per array.
    """

    def __init__(self, exchange, n_ticks: int, start_time: float, base_step: float, streaming: bool):
        self.columns: List[str] = exchange.rec_columns
        #: None, or the columns the non-finite guard watches (the outputs; see Exchange.guard_columns)
        self.guard = getattr(exchange, "guard_columns", None)
        self.str_columns: List[str] = exchange.str_columns
        self.t0, self.dt = start_time, base_step
        nr, ni, ns = exchange.n_real, exchange.n_int, exchange.n_str
        self.nr = nr
        n_alloc = (n_ticks if not streaming else min(n_ticks, CHUNK)) + 1
        self.rec = np.empty((n_alloc, nr + ni))
        self.rec_s = np.empty((n_alloc, ns), dtype=object) if ns else None
        Yr, Yi = exchange.Y["Real"][:nr], exchange.Y["Int"][:ni]
        Ys = exchange.Y["String"][:ns]
        #: staging: (staged rows, the value array they copy) for each non-empty value array
        self.stage = tuple((np.empty((CHUNK, len(Y)), Y.dtype), Y) for Y in (Yr, Yi, Ys) if len(Y))
        self._dest = tuple(sl for sl, Y in zip((slice(0, nr), slice(nr, nr + ni), None), (Yr, Yi, Ys)) if len(Y))
        self.off = 0          #: absolute row of rec[0]
        self.staged_from = 1  #: absolute row of the first staged row
        self.delivered = -1   #: last row handed to the sink
        # row 0: the initial values
        self.rec[0, :nr], self.rec[0, nr:] = Yr, Yi
        if ns:
            self.rec_s[0] = Ys

    def row(self, j: int) -> None:
        """Stage the current values as row ``staged_from + j``."""
        for buf, Y in self.stage:
            buf[j] = Y

    def flush(self, n_rows: int) -> None:
        """Move ``n_rows`` staged rows into the record."""
        if n_rows <= 0:
            return
        a = self.staged_from - self.off
        for (buf, Y), dest in zip(self.stage, self._dest):
            if dest is None:
                self.rec_s[a:a + n_rows] = buf[:n_rows]
            else:
                self.rec[a:a + n_rows, dest] = buf[:n_rows]
        self.staged_from += n_rows

    def deliver(self, sink, last_row: int) -> None:
        """Hand rows ``delivered + 1 .. last_row`` (absolute) to ``sink(time, block, columns)``."""
        a, b = self.delivered + 1, last_row
        if b >= a:
            sink(self.t0 + np.arange(a, b + 1) * self.dt, self.rec[a - self.off:b - self.off + 1], self.columns)
        self.delivered = max(self.delivered, last_row)

    def move_on(self, last_row: int) -> None:
        """Streaming: keep only row ``last_row`` (as ``rec[0]``) for the next chunk."""
        self.rec[0] = self.rec[last_row - self.off]
        if self.rec_s is not None:
            self.rec_s[0] = self.rec_s[last_row - self.off]
        self.off = last_row

    def time(self, last_row: int) -> np.ndarray:
        """Times of the rows held, up to ``last_row``: ``t0 + k * base_step``."""
        return self.t0 + np.arange(self.off, last_row + 1) * self.dt

    def data(self, last_row: int, columns: Sequence[str]) -> Dict[str, np.ndarray]:
        """Column -> the values held up to ``last_row`` (Strings decoded)."""
        pos = {col: i for i, col in enumerate(self.columns)}
        spos = {col: i for i, col in enumerate(self.str_columns)}
        n = last_row + 1 - self.off
        out = {}
        for col in columns:
            if col in spos:
                out[col] = np.array([b.decode("utf-8", "replace") for b in self.rec_s[:n, spos[col]]], dtype=object)
            else:
                out[col] = self.rec[:n, pos[col]]
        return out


def _non_finite(rec: Recorder, k0: int, k1: int) -> Optional[Stop]:
    """The first non-finite output in rows ``k0..k1`` (other recorded
    variables, e.g. a parameter set to infinity, may be non-finite)."""
    block = rec.rec[k0 - rec.off:k1 - rec.off + 1]
    if rec.guard is not None:
        block = block[:, rec.guard]
    if np.isfinite(block).all():
        return None
    bad_r, bad_c = np.argwhere(~np.isfinite(block))[0]
    bad_c = rec.guard[bad_c] if rec.guard is not None else bad_c
    row = k0 + int(bad_r)
    t = rec.t0 + row * rec.dt
    return max(row - 1, 0), "failed", f"non-finite value in {rec.columns[int(bad_c)]} at t={t:g} s"


def check_chunk(rec: Recorder, k0: int, k1: int, guard: Optional[SigintGuard],
                monitors: Sequence[Monitor]) -> Optional[Stop]:
    """After rows ``k0..k1`` (absolute): the non-finite guard (fails at the
    row before the first non-finite value), a caught signal, then each
    monitor in turn (it sees the rows held, indices relative to ``rec[0]``)."""
    stop = _non_finite(rec, k0, k1)
    if stop is not None:
        return stop
    if guard is not None and guard.hit:
        return k1, "interrupted", guard.reason(rec.t0 + k1 * rec.dt)
    if monitors:
        time = rec.time(k1)
        data = {col: rec.rec[:k1 - rec.off + 1, i] for i, col in enumerate(rec.columns)}
        for monitor in monitors:
            hit = monitor(time, data, k0 - rec.off, k1 - rec.off)
            if hit is not None:
                row, why, *st = hit
                return row + rec.off, st[0] if st else "stopped", why
    return None


class Progress:
    """Progress over the ticks (shown after 2 s): a tqdm bar on a terminal,
    plain lines in a log file (:func:`tfcosim.util.progress.make_bar`)."""

    def __init__(self, n_ticks: int, enabled: bool):
        self.bar = None
        if enabled:
            from ..util.progress import make_bar
            self.bar = make_bar(n_ticks, "co-simulation")

    def advance(self, n: int) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def end_early(self) -> None:
        """Ended before the stop time (e.g. goal reached): a terminal's bar ends
        at 100 %; a log's last line says it ended early (its total stays)."""
        if self.bar is None:
            return
        if hasattr(self.bar, "end_early"):
            self.bar.end_early()
        else:
            self.bar.total = self.bar.n
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
