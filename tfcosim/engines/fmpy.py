"""Our own master (:class:`tfcosim.cosim.master.Master`: fmpy's FMI 2.0 bindings,
raw ctypes calls, gauss-seidel or jacobi on the multirate schedule) as an
engine: the default of ``tfcosim run``."""
from __future__ import annotations

from ..cosim.master import COUPLINGS, Master
from .base import TYPES, Engine, open_sink

__all__ = ["FmpyEngine"]


class FmpyEngine(Engine):
    """``--engine fmpy``: the master streams its rows to the sink itself."""

    name = "fmpy"
    description = "tfcosim's multirate master on fmpy (gauss-seidel or jacobi)"
    couplings = tuple(COUPLINGS)

    def run(self, desc, overrides=None, steps=None, stop=None, *, coupling="gauss-seidel", monitor=None,
            sink=None, progress=False, out_dir=None, keep_instances=False):
        m = Master(desc, coupling=coupling, step_sizes=dict(steps or {}), parameters=dict(overrides or {}))
        if sink is not None:
            # the result file is opened (and the folder found writable) before the FMUs load
            open_sink(sink, [f"{name}.{v.name}" for name in m.order for v in m.comps[name].md.modelVariables
                             if v.causality == "output" and v.type in TYPES])
        return m.run(stop if stop is not None else desc.stop_time, progress=progress, monitor=monitor,
                     sink=sink, keep_instances=keep_instances)
