"""Many runs of the in-process reference loop in one process: the
``--engine reference`` of a Monte Carlo study (:mod:`tfcosim.studies.montecarlo`).

The same interface as :class:`tfcosim.cosim.batch.Session` (``run``,
``base_step``, ``parameters``), so a worker runs a plan entry the same way
with either engine: the SSP is read once per process, a run builds the four
components from its bindings and the run's parameters
(:func:`tfcosim.engines.reference_loop.prepare_reference`, the FMU master's schedule and
validation) and streams the loop's rows into a reused
:class:`~tfcosim.cosim.batch.Recorder`. The numbers are the FMU master's to 1e-9
(tests/tfcosim/test_master_equivalence.py); what is saved is the FMI layer:
no FMU is loaded, no value crosses a C boundary.
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Callable, Dict, Mapping, Optional, Sequence, Tuple

from ..cosim.batch import Recorder, session

__all__ = ["ReferenceSession", "reference_session"]


class ReferenceSession:
    """One system description; each run builds its components afresh."""

    def __init__(self, ssp_path: Path, parameter_sets: Sequence[str] = ()):
        from .. import ssp as sspmod
        from ..engines import get_engine
        from ..cosim.schedule import BASE_STEP
        self._dir = Path(tempfile.mkdtemp(prefix="tfcosim-batch-ref-"))   # terrain files the SSP carries
        try:
            self.desc = sspmod.read_ssp(Path(ssp_path), list(parameter_sets) or None, extract_dir=self._dir / "ssp")
        except BaseException:
            shutil.rmtree(self._dir, ignore_errors=True)
            raise
        self.engine = get_engine("reference")
        self.base_step = getattr(self.desc, "base_step", None) or BASE_STEP
        #: the description's parameter values (component, variable) -> value
        self.parameters = dict(self.desc.parameters)
        self.runs = 0
        self._recorders: Dict[Tuple[str, ...], Recorder] = {}

    def run(self, parameters: Mapping[Tuple[str, str], object], stop_time: float,
            columns: Sequence[str], monitor: Optional[Callable] = None):
        """One run from t = 0 with ``parameters`` over the description's:
        ``(outcome, time, data)`` as :meth:`tfcosim.cosim.batch.Session.run`."""
        key = tuple(columns)
        rec = self._recorders.get(key)
        if rec is None:
            rec = self._recorders[key] = Recorder(columns)
        rec.start(int(round(stop_time / self.base_step)) + 1)
        outcome = self.engine.run(self.desc, dict(parameters), None, stop_time, monitor=monitor, sink=rec)
        self.runs += 1
        time, data = rec.arrays()
        return outcome, time, data

    def close(self) -> None:
        """Remove the extracted files."""
        shutil.rmtree(self._dir, ignore_errors=True)


def reference_session(sha: str, blob: Optional[bytes] = None, path: Optional[str] = None,
                      parameter_sets: Sequence[str] = ()) -> ReferenceSession:
    """This process's :class:`ReferenceSession` of the archive ``sha``
    (:func:`tfcosim.cosim.batch.session`, which also closes it)."""
    return session(sha, blob, path, parameter_sets, factory=ReferenceSession)
