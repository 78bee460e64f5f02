"""The in-process reference loop (:mod:`tfcosim.engines.reference_loop`: the four
components called directly, no FMI) as an engine.

The loop yields its rows in chunks (:func:`tfcosim.engines.reference_loop.reference_blocks`);
this adapter hands each chunk to the monitor and the sink exactly as the
other engines do, so the result files, the stop at the goal or a contact
and the rows kept on an interrupt are the same; memory is one chunk.
"""
from __future__ import annotations

import signal
import time as _time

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
        from .reference_loop import columns, prepare_reference, reference_blocks
        stop = stop if stop is not None else desc.stop_time
        cols = columns()
        if sink is not None:
            open_sink(sink, cols)
        wall0 = _time.perf_counter()
        sysm, schedule = prepare_reference(desc, dict(overrides or {}), dict(steps or {}), coupling)
        n = schedule.ticks(stop)
        dt = schedule.base_step
        rec = Recorder(cols, n, dt, float(schedule.time(0)), monitor, sink)
        signum, hit = None, None
        try:
            for block in reference_blocks(sysm, schedule, n):
                hit = rec.extend(block)
                if hit is not None:
                    break
            status, reason = hit if hit is not None else ("ok", "")
        except KeyboardInterrupt as e:   # Ctrl-C, SIGTERM: keep the rows delivered so far
            signum = getattr(e, "signum", None) or signal.SIGINT
            status, reason = "interrupted", interrupt_reason(signum, rec.start + max(rec.last, 0) * dt)
        except ValueError as e:          # a component refused its step (e.g. the vehicle left the current grid)
            status = "failed"            # as an FMU's refused fmi2DoStep: the rows so far are kept
            reason = f"step at t={rec.start + max(rec.last, 0) * dt:g} s failed: {e}"
        rec.flush()
        return rec.outcome(status, reason, _time.perf_counter() - wall0, signum)
