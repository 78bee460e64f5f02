"""The in-process reference loop (:mod:`tfcosim.reference`: the four
components called directly, no FMI) as an engine.

The loop itself keeps its rows in memory until it ends; this adapter then
hands them to the monitor and the sink chunk by chunk exactly as the other
engines do, so the result files and the stop at the goal or a contact are
the same. An interrupt during the loop therefore ends with status
"interrupted" and no rows (the loop's rows are lost with it); memory grows
with the stop time (about 0.3 kB per base step).
"""
from __future__ import annotations

import signal
import time as _time

import numpy as np

from ..master import RunOutcome
from ..schedule import BASE_STEP
from .base import Engine, interrupt_reason, open_sink
from .recorder import Recorder

__all__ = ["ReferenceEngine"]


class ReferenceEngine(Engine):
    """``--engine reference``: gauss-seidel only."""

    name = "reference"
    description = "in-process reference loop on components/ (no FMI), gauss-seidel"
    couplings = ("gauss-seidel",)

    def run(self, desc, overrides=None, steps=None, stop=None, *, coupling="gauss-seidel", monitor=None,
            sink=None, progress=False, out_dir=None):
        from ..reference import columns, run_reference_outcome
        stop = stop if stop is not None else desc.stop_time
        cols = columns()
        if sink is not None:
            open_sink(sink, cols)
        wall0 = _time.perf_counter()
        try:
            out = run_reference_outcome(desc, dict(overrides or {}), dict(steps or {}), stop, coupling=coupling)
        except KeyboardInterrupt as e:
            signum = getattr(e, "signum", None) or signal.SIGINT
            return RunOutcome(time=np.zeros(0), data={}, status="interrupted",
                              reason=interrupt_reason(signum, 0.0) + " (the reference loop keeps no partial rows)",
                              t_end=0.0, wall_time_s=_time.perf_counter() - wall0, columns=cols, signum=signum)
        n = len(out.time) - 1
        dt = float(out.time[1] - out.time[0]) if n > 0 else BASE_STEP
        rec = Recorder(out.columns, n, dt, float(out.time[0]), monitor, sink)
        signum = None
        try:
            hit = rec.extend(np.column_stack([out.data[c] for c in out.columns]))
            status, reason = hit if hit is not None else (out.status, out.reason)
        except KeyboardInterrupt as e:   # while the rows are handed on: keep those delivered
            signum = getattr(e, "signum", None) or signal.SIGINT
            status, reason = "interrupted", interrupt_reason(signum, rec.start + max(rec.last, 0) * dt)
        rec.flush()
        return rec.outcome(status, reason, out.wall_time_s, signum)
