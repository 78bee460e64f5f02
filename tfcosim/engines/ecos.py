"""Ecos (ecospy) as an engine: our system run by Ecos's fixed-step
algorithm, multirate (Ecos 0.7.2 honours the step-size hints), with our
recording.

What Ecos is given (``system``): ``"ssp"``, the SSP
(``EcosSimulation(ssp_path=...)``), initialised with the parameter set
named in the component-level SSVs (``"default"``; without that name Ecos
applies no parameter at all), or ``"structure"``, an
``EcosSimulationStructure`` built from the description (models with
step-size hints, typed connections, one parameter set holding every value
of the run). ``"auto"`` takes the SSP when it expresses the run exactly.

Transfer rule (Ecos 0.7.2, measured in tests/tfcosim/test_interop_rules.py):
libcosim's step times and sizes, but every connection is transferred after
every tick, so a slow component's end-of-step outputs are visible one base
step after its step *began*. No coupling of our master reproduces that;
:mod:`tfcosim.engines.ecos_emulator` implements it in a plain fmpy loop.
"""
from __future__ import annotations

import ctypes
import signal
import time as _time
from pathlib import Path
from typing import List, Tuple

from ..master import RunOutcome

from .base import ECOS_RULE, TYPES, Engine, EngineError, interrupt_reason, own_cdll
from .plan import make_plan, prepare_external, same_as_package
from .recorder import OUTPUT_OFFSET, RateCheck, Recorder, finish

__all__ = ["EcosEngine", "ecos_system", "run_ecos", "ssv_set_names"]


def ssv_set_names(desc) -> List[str]:
    """ParameterSet names of the component-level bindings in the SSD."""
    from lxml import etree
    from .. import ssp as sspmod
    ssd = getattr(desc, "ssd_path", None) or Path(desc.extract_dir) / sspmod.SSD_NAME
    root = etree.parse(str(ssd)).getroot()
    names = []
    q = lambda ns, t: f"{{{ns}}}{t}"  # noqa: E731
    for comp in root.iter(q(sspmod.SSD_NS, "Component")):
        for b in comp.iter(q(sspmod.SSD_NS, "ParameterBinding")):
            src = b.get("source")
            if src:
                ssv = etree.parse(str(Path(ssd).parent / src)).getroot()
                names.append(ssv.get("name"))
            else:
                for ps in b.iter(q(sspmod.SSV_NS, "ParameterSet")):
                    names.append(ps.get("name"))
    return names


def ecos_system(desc, overrides=None, steps=None) -> Tuple[str, str]:
    """``("ssp" | "structure", reason)``: what ``system="auto"`` runs in Ecos."""
    plan = make_plan(desc, overrides, steps)
    return _ecos_choice(desc, plan, overrides, steps)


def _ecos_choice(desc, plan, overrides, steps):
    if overrides:
        return "structure", "parameter overrides go into a generated parameter set"
    why = same_as_package(desc, plan, steps)
    if why:
        return "structure", why
    names = set(ssv_set_names(desc))
    if len(names) > 1:
        return "structure", f"component-level SSVs use several ParameterSet names {sorted(names)}"
    return "ssp", "the package's own bindings (one ParameterSet name) and step hints describe the run"


def run_ecos(desc, overrides=None, steps=None, stop=None, out_dir=None, *,
             system: str = "auto", ssp_path=None, monitor=None, sink=None, fmus=None, preflight: bool = True,
             log_level: str = "warn", **_ignored) -> RunOutcome:
    """Run the system in Ecos (fixed-step algorithm; Ecos 0.7.2 honours the
    step-size hints, i.e. runs multirate, with the transfer rule
    :data:`ECOS_RULE`). Arguments as :func:`run_libcosim`; ``system`` is
    "auto", "ssp" or "structure"; ``log_level`` is Ecos's ("trace" ...
    "off"). ``fmus``: component -> FMU file to load instead of the package's
    (structure mode), e.g. the FMI 3.0 builds of :mod:`tfcosim.fmi3`, which
    Ecos loads (libcosim 0.11 does not); they must have the same variable
    names."""
    start_time = 0.0
    plan, n_ticks, failed = prepare_external("ecos", desc, overrides, steps, stop, sink, preflight, start_time)
    if failed is not None:
        return failed
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
    from ecospy.lib import dll
    if system not in ("auto", "ssp", "structure"):
        raise EngineError(f"ecos: unknown system form {system!r} (auto, ssp, structure)")
    kind, why = _ecos_choice(desc, plan, overrides, steps)
    if fmus:
        kind, why = "structure", "FMUs replaced (" + ", ".join(sorted(fmus)) + ")"
        if system == "ssp":
            raise EngineError("ecos: fmus= needs system='structure' (or 'auto')")
    if system == "ssp" and kind == "ssp":
        why = None
    system = kind if system == "auto" else system
    EcosLib.set_log_level(log_level)
    structure = None
    if system == "ssp":
        source = str(Path(ssp_path) if ssp_path is not None else Path(desc.extract_dir))
        set_name = sorted(set(ssv_set_names(desc)) or {None}, key=str)[0]
        sim = EcosSimulation(ssp_path=source, step_size=plan.base_step)
    else:
        source = "EcosSimulationStructure"
        set_name = "tfcosim"
        structure = EcosSimulationStructure()
        for c in desc.components:
            path = Path((fmus or {}).get(c.name) or desc.component_path(c.name))
            if not path.is_file():
                raise EngineError(f"ecos: FMU {path} for {c.name} not found")
            structure.add_model(c.name, str(path), plan.ratios[c.name] * plan.base_step)
        for s, sv, d, dv in plan.master.links:
            make = {"Real": structure.make_real_connection, "Integer": structure.make_int_connection,
                    "Boolean": structure.make_bool_connection}[sv.type]
            make(f"{s}::{sv.name}", f"{d}::{dv.name}")
        values = {}
        for (c, n), value in plan.params.items():
            values[f"{c}::{n}"] = value
        if values:
            structure.add_parameter_set(set_name, values)
        sim = EcosSimulation(structure=structure, step_size=plan.base_step)

    col = {c: i for i, c in enumerate(plan.columns)}
    lib = own_cdll(dll._name)
    fns = {}
    for t, suffix, ct in (("Real", "real", ctypes.c_double), ("Integer", "integer", ctypes.c_int),
                          ("Boolean", "bool", ctypes.c_bool)):
        f = getattr(lib, f"ecos_simulation_get_{suffix}")
        f.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.POINTER(ct)]
        f.restype = ctypes.c_bool
        fns[t] = (f, ct)
    stepf = lib.ecos_simulation_step
    stepf.argtypes = [ctypes.c_void_p, ctypes.c_size_t]
    stepf.restype = ctypes.c_double
    reads = []
    for name in plan.order:
        for t in TYPES:
            fn, ct = fns[t]
            for o, _ in plan.outputs[name][t]:
                buf = ct()
                reads.append((fn, f"{name}::{o}".encode(), buf, ctypes.byref(buf), col[f"{name}.{o}"]))
    handle = sim.sim
    rate = RateCheck(plan.columns, plan.ratios, OUTPUT_OFFSET["ecos"])
    rec = Recorder(plan.columns, n_ticks, plan.base_step, start_time, monitor, sink, rate)
    status, why_stop, signum = "ok", "", None
    wall0 = _time.perf_counter()
    t_step = 0.0

    def read(row):
        for fn, ident, buf, ref, i in reads:
            if not fn(handle, ident, ref):
                raise EngineError(f"ecos: cannot read {ident.decode()}: {EcosLib.get_last_error()}")
            row[i] = buf.value

    try:
        if system == "structure" and not plan.params:
            set_name = None
        if not sim.init(start_time, set_name):
            raise EngineError(f"ecos: init failed: {EcosLib.get_last_error()}")
        read(rec.row(0))
        rec.tick(0)
        for n in range(n_ticks):
            s0 = _time.perf_counter()
            stepf(handle, 1)
            t_step += _time.perf_counter() - s0
            read(rec.row(n + 1))
            hit = rec.tick(n + 1)
            if hit is not None:
                status, why_stop = hit
                break
        sim.terminate()
    except EngineError as e:
        status, why_stop = "failed", str(e)
    except KeyboardInterrupt as e:   # Ctrl-C, or SIGTERM/SIGHUP raised as one: keep the rows so far
        signum = getattr(e, "signum", None) or signal.SIGINT
        status, why_stop = "interrupted", interrupt_reason(signum, start_time + max(rec.last, 0) * plan.base_step)
    finally:
        wall = _time.perf_counter() - wall0
        sim.free()
        if structure is not None:
            structure.free()
    rec.flush()
    steps_done = max(rec.last, 0)
    info = {"engine": "ecos", "version": str(EcosLib.version()), "system": system,
            "system_reason": why, "source": source, "parameter_set": set_name,
            "fmus": {k: str(v) for k, v in (fmus or {}).items()},
            "multirate": True, "rule": ECOS_RULE, "base_step_s": plan.base_step,
            "steps_s": {n: plan.ratios[n] * plan.base_step for n in plan.order},
            "ticks": steps_done, "stepping_wall_s": t_step,
            "wall_per_step_us": (t_step / steps_done * 1e6) if steps_done else None,
            "recording_wall_s": wall - t_step}
    out = rec.outcome(status, why_stop, wall, signum)
    finish(out, info, rate.issues(), out_dir)
    return out




class EcosEngine(Engine):
    """``--engine ecos``: Ecos's fixed-step algorithm (its own transfer rule
    whatever ``--coupling`` says; recorded in ``engine_info``)."""

    name = "ecos"
    description = "Ecos 0.7 (ecospy), fixed-step multirate, Ecos's transfer rule"

    def run(self, desc, overrides=None, steps=None, stop=None, *, coupling="gauss-seidel", monitor=None,
            sink=None, progress=False, out_dir=None, **kw):
        return run_ecos(desc, overrides, steps, stop, out_dir=out_dir, monitor=monitor, sink=sink, **kw)
