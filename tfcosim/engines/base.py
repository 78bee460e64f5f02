"""The one interface every co-simulation engine is run through.

An :class:`Engine` is given the system description (a
:class:`tfcosim.ssp.SystemDescription`), the parameter overrides
(``(component, variable) -> value``), the step overrides
(``component -> step in s``), the stop time, a monitor and a sink, and
returns a :class:`tfcosim.cosim.master.RunOutcome`. Every engine

* records one row per base step (row 0 = the values after initialisation),
  columns ``component.variable`` for every Real/Integer/Boolean output in
  the master's order (components in data-flow order, outputs in
  modelDescription order);
* calls ``monitor(time, data, k0, k1)`` every :data:`CHUNK` rows with the
  current window; a returned ``(row, reason[, status])`` ends the run there
  (status "stopped" unless given: the goal, a seabed contact);
* hands every row exactly once, in order, to ``sink(time, block, columns)``
  in blocks of up to :data:`CHUNK` rows, so a run of any length holds one
  chunk in memory (``sink.open(columns)``, when the sink has it, is called
  before the FMUs load, so an unwritable result file is found first);
  without a sink the outcome holds every row;
* on Ctrl-C (or SIGTERM/SIGHUP raised as ``KeyboardInterrupt``) stops,
  delivers the rows it has and returns status "interrupted" with the signal.

The adapters (:mod:`.fmpy`, :mod:`.reference`, :mod:`.libcosim`,
:mod:`.ecos`, :mod:`.ecos_emulator`, :mod:`.fmpy_ssp`) are registered in
:mod:`tfcosim.engines`; ``get_engine(name)`` returns one.
"""
from __future__ import annotations

import ctypes
import signal
from typing import Callable, Optional, Tuple

__all__ = ["Engine", "EngineError", "engine_available", "CHUNK", "TYPES", "LIBCOSIM_RULE", "ECOS_RULE",
           "own_cdll", "open_sink", "interrupt_reason"]

#: rows between monitor calls, non-finite checks and sink deliveries (as in the master)
CHUNK = 250
#: the output types every engine records
TYPES = ("Real", "Integer", "Boolean")

LIBCOSIM_RULE = ("jacobi: due components step from t_n on values transferred earlier; a "
                 "connection is transferred after tick n when (n+1) % lcm(r_src, r_dst) == 0")
ECOS_RULE = ("jacobi with immediate transfer: due components step from t_n; every connection "
             "is transferred after every tick (a slow component's end-of-step outputs are "
             "visible one base step after its step began)")

#: engine -> the module whose import says whether it is installed
_MODULES = {"libcosim": "libcosimpy.CosimExecution", "ecos": "ecospy", "fmpy-ssp": "fmpy.ssp.simulation"}


class EngineError(RuntimeError):
    """The engine is not installed or refused the system (one line)."""


def engine_available(engine: str) -> Optional[str]:
    """None if ``engine`` can run here, else the reason (one line). Engines
    of our own (fmpy, reference, the Ecos emulator) are always available."""
    mod = _MODULES.get(engine)
    if mod is None:
        return None
    try:
        __import__(mod)
    except Exception as e:  # noqa: BLE001 - ImportError, OSError (missing libtbb12), ...
        return f"{mod.split('.')[0]} cannot be loaded: {e}"
    return None


class Engine:
    """One co-simulation engine (module docstring). Subclasses set ``name``
    and ``couplings`` (the ``--coupling`` values they honour; an external
    engine runs its own transfer rule, recorded in ``engine_info``) and
    implement :meth:`run`."""

    name = ""
    description = ""
    couplings: Tuple[str, ...] = ("gauss-seidel", "jacobi")

    def unavailable(self) -> Optional[str]:
        """None when the engine can run here, else why not."""
        return engine_available(self.name)

    def run(self, desc, overrides=None, steps=None, stop=None, *, coupling: str = "gauss-seidel",
            monitor: Optional[Callable] = None, sink: Optional[Callable] = None, progress: bool = False,
            out_dir=None):  # pragma: no cover - abstract
        """Simulate ``[0, stop]`` (default: the description's stop time)."""
        raise NotImplementedError


def open_sink(sink, columns) -> None:
    """Open the sink's result file before anything is loaded (when it can)."""
    opener = getattr(sink, "open", None)
    if opener is not None and getattr(sink, "stream", None) is None:
        opener(list(columns))


def interrupt_reason(signum: Optional[int], t: float) -> str:
    """``interrupted by the user at t=... s`` (SIGINT) or ``interrupted by SIGTERM at t=... s``
    (the master's wording)."""
    if signum in (None, getattr(signal, "SIGINT", 2)):
        return f"interrupted by the user at t={t:g} s"
    return f"interrupted by {signal.Signals(signum).name} at t={t:g} s"


def own_cdll(path: str) -> ctypes.CDLL:
    """A second handle on an already loaded library, so that the argtypes set
    here do not clash with the ones libcosimpy/ecospy set on their own
    function objects (they re-set them per call, with fixed-size arrays)."""
    return ctypes.CDLL(path)
