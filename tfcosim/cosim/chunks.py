"""The master's tick loop: the ticks of one run a chunk of :data:`CHUNK` at a
time (in C or in Python), each chunk recorded, checked (signals, monitors)
and handed to the sink; and the state the steps of :meth:`Master.run
<tfcosim.cosim.master.Master.run>` hand on to each other."""
from __future__ import annotations

import dataclasses
from typing import Optional

from .observers import CHUNK, Progress, Recorder, SigintGuard, check_chunk

__all__ = ["Run", "run_chunks", "flush_partial"]

@dataclasses.dataclass
class Run:
    """What the steps of :meth:`Master.run` hand on to each other."""

    start_time: float
    stop_time: float
    n_ticks: int
    dt: float
    monitors: tuple
    sink: object
    guard: SigintGuard
    bar: Progress
    rec: Optional[Recorder] = None
    algorithm: object = None
    plans: Optional[dict] = None
    ticks: object = None
    k0: int = 0             #: first tick of the current chunk
    n: int = 0              #: the tick being stepped (the failing one after an exception)
    last_row: int = 0
    status: str = "ok"
    reason: str = ""


def run_chunks(r: Run) -> None:
    """The ticks, a chunk of :data:`CHUNK` at a time (in C or in Python),
    each chunk recorded, checked (signals, monitors) and handed to the
    sink. The loop's counters are locals, written back to ``r`` at the
    end or when a tick raises (the exception's handlers read them)."""
    rec, ticks, sink, n_ticks = r.rec, r.ticks, r.sink, r.n_ticks
    step, stage = r.algorithm.step, rec.stage
    k0, n, last_row = r.k0, r.n, r.last_row
    try:
        while k0 < n_ticks:
            k1 = min(k0 + CHUNK, n_ticks)
            if ticks is not None:
                try:
                    ticks.run(k0, k1)          # the same ticks in C, rows staged
                finally:
                    n = ticks.at               # a failed call's tick, as in the loop below
            else:
                for n in range(k0, k1):
                    step(n)
                    for rows, Y in stage:      # the recorder's row (Recorder.row, inlined)
                        rows[n - k0] = Y
            n = k1
            rec.flush(k1 - k0)
            last_row = k1
            stop = check_chunk(rec, k0, k1, r.guard, r.monitors)
            r.bar.advance(k1 - k0)
            k0 = k1
            if stop is not None:
                last_row, r.status, r.reason = stop
            if sink is not None:
                rec.deliver(sink, last_row)
                if stop is None:
                    rec.move_on(last_row)
            if stop is not None:
                r.bar.end_early()
                break
    finally:
        r.k0, r.n, r.last_row = k0, n, last_row


def flush_partial(rec: Optional[Recorder], k0: int, n: int) -> int:
    """After an exception in tick ``n`` of the chunk from ``k0``: record
    the rows of the ticks that completed; returns the last row."""
    if rec is None:
        return 0
    if n > k0 and rec.staged_from == k0 + 1:
        rec.flush(n - k0)
    return rec.staged_from - 1
