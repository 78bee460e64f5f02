"""The one step loop of the external engines (libcosim, Ecos).

An adapter (:class:`ExternalSimulation`) wraps the engine's own objects and
knows how to start, advance one base step, read the outputs into a row and
free them; :func:`drive` does the rest the same way for every engine: the
streaming recorder and its rate check, the monitor, timing of the stepping
alone, Ctrl-C / SIGTERM with the rows so far kept, and ``engine_info``
(also written to ``out_dir/engine.json``).
"""
from __future__ import annotations

import abc
import signal
import time as _time
from typing import Any, Dict, Optional

from ..cosim.master import RunOutcome
from .base import EngineError, interrupt_reason
from .recorder import OUTPUT_OFFSET, RateCheck, Recorder, finish

__all__ = ["ExternalSimulation", "drive"]


class ExternalSimulation(abc.ABC):
    """One loaded system in an external engine (the adapter's side of
    :func:`drive`)."""

    #: engine name (``engine_info["engine"]``, the key of :data:`OUTPUT_OFFSET`)
    name: str = ""
    #: the engine's transfer rule, in words
    rule: str = ""
    #: the form the system was given in ("ssp", "osp", "structure"), why, and from where
    system: str = ""
    system_reason: Optional[str] = ""
    source: str = ""

    def start(self, rec: Recorder) -> None:
        """Initialise; an engine that reports the initial values fills row 0 here."""

    @abc.abstractmethod
    def step(self, n: int) -> Optional[str]:
        """Advance from tick ``n`` to ``n + 1``; a one-line reason when the engine refused."""

    @abc.abstractmethod
    def read(self, row) -> None:
        """The outputs after the last step into ``row`` (a recorder row)."""

    def after_first_step(self, rec: Recorder) -> None:
        """Called once after the first step (an engine that gives row 0 only then fills it)."""

    def stop(self) -> None:
        """The end of the stepping, unless an error or a signal cut it short
        (e.g. terminate the FMUs)."""

    @abc.abstractmethod
    def close(self) -> None:
        """Free the engine's objects (always called)."""

    @abc.abstractmethod
    def version(self) -> str:
        """The engine's version."""

    def extra_info(self) -> Dict[str, Any]:
        """Engine-specific keys of ``engine_info``."""
        return {}


def drive(sim: ExternalSimulation, plan, n_ticks: int, start_time: float, monitor, sink, out_dir) -> RunOutcome:
    """Run ``sim`` for ``n_ticks`` base steps from ``start_time``, recording
    every row (``plan``: the run resolved by :func:`tfcosim.engines.plan.make_plan`)."""
    rate = RateCheck(plan.columns, plan.ratios, OUTPUT_OFFSET[sim.name])
    rec = Recorder(plan.columns, n_ticks, plan.base_step, start_time, monitor, sink, rate)
    status, why_stop, signum = "ok", "", None
    wall0 = _time.perf_counter()
    t_step = 0.0
    try:
        sim.start(rec)
        for n in range(n_ticks):
            s0 = _time.perf_counter()
            refused = sim.step(n)
            t_step += _time.perf_counter() - s0
            if refused:
                status, why_stop = "failed", refused
                break
            sim.read(rec.row(n + 1))
            if n == 0:
                sim.after_first_step(rec)
            hit = rec.tick(n + 1)
            if hit is not None:
                status, why_stop = hit
                break
        sim.stop()
    except EngineError as e:
        status, why_stop = "failed", str(e)
    except KeyboardInterrupt as e:   # Ctrl-C, or SIGTERM/SIGHUP raised as one: keep the rows so far
        signum = getattr(e, "signum", None) or signal.SIGINT
        status, why_stop = "interrupted", interrupt_reason(signum, start_time + max(rec.last, 0) * plan.base_step)
    finally:
        wall = _time.perf_counter() - wall0
        sim.close()
    rec.flush()
    steps_done = max(rec.last, 0)
    info = {"engine": sim.name, "version": sim.version(), "system": sim.system,
            "system_reason": sim.system_reason, "source": str(sim.source), **sim.extra_info(),
            "multirate": True, "rule": sim.rule, "base_step_s": plan.base_step,
            "steps_s": {n: plan.ratios[n] * plan.base_step for n in plan.order},
            "ticks": steps_done, "stepping_wall_s": t_step,
            "wall_per_step_us": (t_step / steps_done * 1e6) if steps_done else None,
            "recording_wall_s": wall - t_step}
    out = rec.outcome(status, why_stop, wall, signum)
    finish(out, info, rate.issues(), out_dir)
    return out
