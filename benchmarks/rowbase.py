"""What every benchmark row is built on: the mission context it is given,
the trial it returns (final state, simulated time, phases), the row
interface, and the two ways a row can fail (unavailable here, run failed)."""
from __future__ import annotations

import contextlib
import os

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional

__all__ = ["FINAL_VARIABLES", "Unavailable", "RunFailed", "Context", "Trial", "Engine", "err", "python_physics", "environment"]

#: the final-state variables every row reports and is checked on
FINAL_VARIABLES = ("vehicle.x", "vehicle.y", "vehicle.z")


class Unavailable(Exception):
    """The engine cannot run here; the message says why (one line)."""


class RunFailed(RuntimeError):
    """The engine started but its run failed (the message says how)."""


@dataclass
class Context:
    ssp_path: Path                 #: absolute path of the packed SSP
    desc: object                   #: tfcosim.ssp.SystemDescription (FMUs extracted)
    params: Mapping                #: per-component parameters for the reference loop
    stop: float                    #: s, fixed stop time
    work: Path                     #: scratch folder for configs
    base: float = 0.02             #: s, base step

    @property
    def n_ticks(self) -> int:
        return int(round(self.stop / self.base))


@dataclass
class Trial:
    final: Dict[str, float]                 #: FINAL_VARIABLES -> value at the end
    t_end: float                            #: s, simulated time reached
    n_steps: Optional[int] = None           #: base steps actually taken
    phases: Dict[str, float] = field(default_factory=dict)   #: s, optional split of the wall time
    cleanup: Optional[Callable[[], None]] = None             #: run after the clock stops


class Engine:
    key = ""
    label = ""
    schedule = ""

    def __init__(self):
        self.notes: List[str] = []
        self.info: Dict = {}

    def prepare(self, ctx: Context) -> None:
        """Import and probe; raise :class:`Unavailable` with the reason."""

    def run(self, ctx: Context) -> Trial:  # pragma: no cover - abstract
        raise NotImplementedError

    def close(self) -> None:
        """Release anything :meth:`prepare` kept."""


def err(e: BaseException) -> str:
    """``Type: first line of the message`` of an exception (one line for a row)."""
    text = str(e).strip().splitlines()[0] if str(e).strip() else ""
    return f"{type(e).__name__}: {text}" if text else type(e).__name__


@contextlib.contextmanager
def environment(name: str, value: Optional[str]):
    """The environment variable ``name`` set to ``value`` (None: unset) while
    the block runs, then as it was."""
    old = os.environ.get(name)
    if value is None:
        os.environ.pop(name, None)
    else:
        os.environ[name] = value
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = old


def python_physics(pure_python: bool = True):
    """Context: the physics as Python source (``TFCOSIM_PURE_PYTHON=1``) while
    the block runs, if asked; components pick their implementation when they
    are built."""
    from tfcosim_physics._compiled import ENV_PURE
    return environment(ENV_PURE, "1") if pure_python else contextlib.nullcontext()
