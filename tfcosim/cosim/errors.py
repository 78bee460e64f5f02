"""What a co-simulation run can raise or return: set-up errors, failed FMI
calls, an FMU's request to terminate, and the run's outcome."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from ..util.errors import BadInput

__all__ = ["MasterError", "FmuCallError", "TerminateRequest", "RunOutcome"]


class MasterError(BadInput):
    """Bad system, schedule or parameter: raised before anything runs."""


class FmuCallError(RuntimeError):
    """An FMI call returned error, discard or fatal."""

    def __init__(self, component: str, function: str, status: int, t: float, log: str = ""):
        label = {2: "discard", 3: "error", 4: "fatal"}.get(status, str(status))
        msg = f"{component}: {function} returned {label} at t={t:g} s"
        if log:
            msg += f": {log}"
        super().__init__(msg)
        self.component, self.function, self.status, self.t = component, function, status, t


class TerminateRequest(Exception):
    """An FMU asked to end the simulation: ``fmi2DoStep`` returned discard and
    ``fmi2GetBooleanStatus(fmi2Terminated)`` is true, with no error message."""

    def __init__(self, component: str, t: float, last_successful: Optional[float]):
        at = f"t={t:g} s"
        if last_successful is not None and math.isfinite(last_successful) and last_successful != t:
            at += f" (its last successful time {last_successful:g} s)"
        super().__init__(f"{component} requested termination at {at}")
        self.component, self.t, self.last_successful = component, t, last_successful


@dataclass
class RunOutcome:
    time: np.ndarray                      #: (n_rows,) s
    data: Dict[str, np.ndarray]           #: "Component.variable" -> (n_rows,)
    status: str = "ok"                    #: ok | terminated | failed | interrupted | stopped
    reason: str = ""
    t_end: float = 0.0
    wall_time_s: float = 0.0
    columns: List[str] = field(default_factory=list)
    signum: Optional[int] = None          #: the signal that interrupted the run (status "interrupted")
