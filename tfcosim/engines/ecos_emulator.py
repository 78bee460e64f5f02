"""A reference implementation of Ecos's transfer rule in a plain fmpy loop,
for verification: it shows that the difference between Ecos and our master
is the transfer rule and nothing else (it reproduces Ecos to rounding,
tests/tfcosim/test_interop_engines.py). Slow and plain Python; not a
production master.
"""
from __future__ import annotations

import shutil
import signal
import time as _time
from typing import Dict, Tuple

from .base import TYPES, Engine, interrupt_reason, open_sink
from .plan import make_plan, validate_stop
from .recorder import Recorder

__all__ = ["EcosEmulatorEngine", "emulate_ecos"]

#: fmpy's FMU2Slave getter and setter of each exchanged type
_GET = {"Real": "getReal", "Integer": "getInteger", "Boolean": "getBoolean"}
_PUT = {"Real": "setReal", "Integer": "setInteger", "Boolean": "setBoolean"}


def emulate_ecos(desc, overrides=None, steps=None, stop=None, *, monitor=None, sink=None):
    """Our own fmpy loop implementing :data:`~tfcosim.engines.base.ECOS_RULE` as measured on Ecos
    0.7.2 (``simulation.cpp``: the algorithm steps the due instances, then
    every connection is transferred and every instance's inputs are set and
    outputs read). It exists to show that the difference between Ecos and
    our master is the transfer rule and nothing else: it reproduces
    :func:`run_ecos` to rounding (tests/tfcosim/test_interop_engines.py).
    Slow and plain Python; not a production master."""
    plan = make_plan(desc, overrides, steps)
    dt = plan.base_step
    n_ticks = validate_stop(stop if stop is not None else desc.stop_time, dt)
    if sink is not None:
        open_sink(sink, plan.columns)
    rec = Recorder(plan.columns, n_ticks, dt, 0.0, monitor, sink)
    run = _Emulation(plan, rec)
    wall0 = _time.perf_counter()
    signum = None
    try:
        run.instantiate(desc)
        names = [c.name for c in desc.components]
        run.initialise(names)
        status, why = run.fly(names, n_ticks, dt)
    except KeyboardInterrupt as e:
        signum = getattr(e, "signum", None) or signal.SIGINT
        status, why = "interrupted", interrupt_reason(signum, max(rec.last, 0) * dt)
    except Exception as e:  # noqa: BLE001 - an FMU call failed: report like the engines
        status, why = "failed", f"emulation: {e}"
    finally:
        run.free()
    rec.flush()
    return rec.outcome(status, why, _time.perf_counter() - wall0, signum)


class _Emulation:
    """One emulated run: the fmpy instances, every output's latest value,
    the input values the connections last transferred, and the steps of
    Ecos's rule over them."""

    def __init__(self, plan, rec: Recorder):
        self.plan = plan
        self.master = plan.master
        self.rec = rec
        self.col = {c: i for i, c in enumerate(plan.columns)}
        self.inst: Dict[str, object] = {}
        self.dirs = []
        self.outputs = {}          # (comp, var) -> value
        self.inputs = {}           # comp -> {var: (type, vr, value)}

    def instantiate(self, desc) -> None:
        """Extract and instantiate every component's FMU, then set the parameters."""
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave
        m = self.master
        for c in desc.components:
            unzip = extract(str(desc.component_path(c.name)))
            self.dirs.append(unzip)
            md = m.comps[c.name].md
            f = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=c.name)
            f.instantiate()
            self.inst[c.name] = f
        for (comp, name), (v, value) in m.param_values.items():
            typ = v.type if v.type in _PUT else "String"
            getattr(self.inst[comp], _PUT.get(typ, "setString"))([v.valueReference], [value])

    def gets(self, name: str) -> None:
        """Read every output of ``name``."""
        f = self.inst[name]
        outputs = self.outputs
        for t in TYPES:
            outs = self.plan.outputs[name][t]
            if outs:
                for (o, _), v in zip(outs, getattr(f, _GET[t])([r for _, r in outs])):
                    outputs[(name, o)] = v

    def sets(self, name: str) -> None:
        """Set every input of ``name`` a connection has transferred, one call per type."""
        by_type: Dict[str, Tuple[list, list]] = {}
        for var, (t, vr, value) in self.inputs.get(name, {}).items():
            vrs, vals = by_type.setdefault(t, ([], []))
            vrs.append(vr)
            vals.append(value)
        for t, (vrs, vals) in by_type.items():
            getattr(self.inst[name], _PUT[t])(vrs, vals)

    def transfer(self) -> None:
        """Every connection: the source's latest output becomes the destination's input."""
        outputs, inputs = self.outputs, self.inputs
        for s, sv, d, dv in self.master.links:
            if (s, sv.name) in outputs:
                inputs.setdefault(d, {})[dv.name] = (dv.type, dv.valueReference, outputs[(s, sv.name)])

    def record(self, k: int):
        """Row ``k`` from the latest outputs; the monitor's hit, if any."""
        row = self.rec.row(k)
        col = self.col
        for (name, o), v in self.outputs.items():
            row[col[f"{name}.{o}"]] = v
        return self.rec.tick(k)

    def initialise(self, names) -> None:
        """Initialisation mode with one propagation pass per instance (as
        Ecos does), then one more exchange after it, and row 0."""
        inst = self.inst
        for name in names:
            inst[name].setupExperiment(startTime=0.0)
            inst[name].enterInitializationMode()
        for _ in names:                  # Ecos: one propagation pass per instance
            for name in names:
                self.sets(name)
                self.gets(name)
            self.transfer()
        for name in names:
            inst[name].exitInitializationMode()
            self.gets(name)
        self.transfer()
        for name in names:
            self.sets(name)
            self.gets(name)
        self.record(0)

    def fly(self, names, n_ticks: int, dt: float) -> Tuple[str, str]:
        """The ticks: step the due instances, transfer every connection, set
        and read every instance, record; ``(status, reason)``."""
        inst, ratios = self.inst, self.plan.ratios
        t = 0.0
        for n in range(n_ticks):
            for name in names:
                r = ratios[name]
                if n % r == 0:
                    self.sets(name)
                    inst[name].doStep(currentCommunicationPoint=t, communicationStepSize=r * dt)
                    self.gets(name)
            self.transfer()
            for name in names:
                self.sets(name)
                self.gets(name)
            t = t + dt
            hit = self.record(n + 1)
            if hit is not None:
                return hit
        return "ok", ""

    def free(self) -> None:
        """Terminate and free every instance (errors ignored), remove the extractions."""
        for f in self.inst.values():
            try:
                f.terminate()
                f.freeInstance()
            except Exception:  # noqa: BLE001
                pass
        for d in self.dirs:
            shutil.rmtree(d, ignore_errors=True)


class EcosEmulatorEngine(Engine):
    """Ecos's transfer rule in our own fmpy loop (verification only)."""

    name = "ecos-emulator"
    description = "Ecos's transfer rule emulated in a plain fmpy loop (verification)"
    couplings = ()

    def run(self, desc, overrides=None, steps=None, stop=None, *, coupling="gauss-seidel", monitor=None,
            sink=None, progress=False, out_dir=None):
        return emulate_ecos(desc, overrides, steps, stop, monitor=monitor, sink=sink)
