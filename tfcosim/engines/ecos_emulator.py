"""A reference implementation of Ecos's transfer rule in a plain fmpy loop,
for verification: it shows that the difference between Ecos and our master
is the transfer rule and nothing else (it reproduces Ecos to rounding,
tests/tfcosim/test_interop_engines.py). Slow and plain Python; not a
production master.
"""
from __future__ import annotations

import signal
import time as _time
from typing import Dict, Tuple

from .base import TYPES, Engine, interrupt_reason, open_sink
from .plan import make_plan, validate_stop
from .recorder import Recorder

__all__ = ["EcosEmulatorEngine", "emulate_ecos"]


def emulate_ecos(desc, overrides=None, steps=None, stop=None, *, monitor=None, sink=None):
    """Our own fmpy loop implementing :data:`~tfcosim.engines.base.ECOS_RULE` as measured on Ecos
    0.7.2 (``simulation.cpp``: the algorithm steps the due instances, then
    every connection is transferred and every instance's inputs are set and
    outputs read). It exists to show that the difference between Ecos and
    our master is the transfer rule and nothing else: it reproduces
    :func:`run_ecos` to rounding (tests/tfcosim/test_interop_engines.py).
    Slow and plain Python; not a production master."""
    import shutil
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    plan = make_plan(desc, overrides, steps)
    m = plan.master
    dt = plan.base_step
    n_ticks = validate_stop(stop if stop is not None else desc.stop_time, dt)
    get = {"Real": "getReal", "Integer": "getInteger", "Boolean": "getBoolean"}
    put = {"Real": "setReal", "Integer": "setInteger", "Boolean": "setBoolean"}
    inst, dirs = {}, []
    outputs = {}          # (comp, var) -> value
    inputs = {}           # comp -> {var: (type, vr, value)}
    if sink is not None:
        open_sink(sink, plan.columns)
    rec = Recorder(plan.columns, n_ticks, dt, 0.0, monitor, sink)
    col = {c: i for i, c in enumerate(plan.columns)}
    wall0 = _time.perf_counter()
    signum = None

    def gets(name):
        f = inst[name]
        for t in TYPES:
            outs = plan.outputs[name][t]
            if outs:
                for (o, _), v in zip(outs, getattr(f, get[t])([r for _, r in outs])):
                    outputs[(name, o)] = v

    def sets(name):
        by_type: Dict[str, Tuple[list, list]] = {}
        for var, (t, vr, value) in inputs.get(name, {}).items():
            vrs, vals = by_type.setdefault(t, ([], []))
            vrs.append(vr)
            vals.append(value)
        for t, (vrs, vals) in by_type.items():
            getattr(inst[name], put[t])(vrs, vals)

    def transfer():
        for s, sv, d, dv in m.links:
            if (s, sv.name) in outputs:
                inputs.setdefault(d, {})[dv.name] = (dv.type, dv.valueReference, outputs[(s, sv.name)])

    def record(k):
        row = rec.row(k)
        for (name, o), v in outputs.items():
            row[col[f"{name}.{o}"]] = v
        return rec.tick(k)

    try:
        for c in desc.components:
            unzip = extract(str(desc.component_path(c.name)))
            dirs.append(unzip)
            md = m.comps[c.name].md
            f = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=c.name)
            f.instantiate()
            inst[c.name] = f
        for (comp, name), (v, value) in m.param_values.items():
            typ = v.type if v.type in put else "String"
            getattr(inst[comp], put.get(typ, "setString"))([v.valueReference], [value])
        names = [c.name for c in desc.components]
        for name in names:
            inst[name].setupExperiment(startTime=0.0)
            inst[name].enterInitializationMode()
        for _ in names:                  # Ecos: one propagation pass per instance
            for name in names:
                sets(name)
                gets(name)
            transfer()
        for name in names:
            inst[name].exitInitializationMode()
            gets(name)
        transfer()
        for name in names:
            sets(name)
            gets(name)
        record(0)
        t = 0.0
        status, why, signum = "ok", "", None
        for n in range(n_ticks):
            for name in names:
                r = plan.ratios[name]
                if n % r == 0:
                    sets(name)
                    inst[name].doStep(currentCommunicationPoint=t, communicationStepSize=r * dt)
                    gets(name)
            transfer()
            for name in names:
                sets(name)
                gets(name)
            t = t + dt
            hit = record(n + 1)
            if hit is not None:
                status, why = hit
                break
    except KeyboardInterrupt as e:
        signum = getattr(e, "signum", None) or signal.SIGINT
        status, why = "interrupted", interrupt_reason(signum, max(rec.last, 0) * dt)
    except Exception as e:  # noqa: BLE001 - an FMU call failed: report like the engines
        status, why = "failed", f"emulation: {e}"
    finally:
        for f in inst.values():
            try:
                f.terminate()
                f.freeInstance()
            except Exception:  # noqa: BLE001
                pass
        for d in dirs:
            shutil.rmtree(d, ignore_errors=True)
    rec.flush()
    return rec.outcome(status, why, _time.perf_counter() - wall0, signum)




class EcosEmulatorEngine(Engine):
    """Ecos's transfer rule in our own fmpy loop (verification only)."""

    name = "ecos-emulator"
    description = "Ecos's transfer rule emulated in a plain fmpy loop (verification)"
    couplings = ()

    def run(self, desc, overrides=None, steps=None, stop=None, *, coupling="gauss-seidel", monitor=None,
            sink=None, progress=False, out_dir=None):
        return emulate_ecos(desc, overrides, steps, stop, monitor=monitor, sink=sink)
