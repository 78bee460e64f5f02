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
from pathlib import Path
from typing import List, Optional, Tuple

from ..cosim.master import RunOutcome
from .base import ECOS_RULE, TYPES, Engine, EngineError, own_cdll
from .external import ExternalSimulation, drive
from .plan import make_plan, prepare_external, same_as_package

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
    (structure mode), e.g. the FMI 3.0 builds of :mod:`tfcosim.build.fmi3`, which
    Ecos loads (libcosim 0.11 does not); they must have the same variable
    names."""
    start_time = 0.0
    plan, n_ticks, failed = prepare_external("ecos", desc, overrides, steps, stop, sink, preflight, start_time)
    if failed is not None:
        return failed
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
    sim = _EcosSimulation(desc, plan, system, why, ssp_path, fmus, log_level, start_time)
    return drive(sim, plan, n_ticks, start_time, monitor, sink, out_dir)


class _EcosSimulation(ExternalSimulation):
    """An Ecos simulation of the SSP itself or of a structure built here."""

    name, rule = "ecos", ECOS_RULE

    def __init__(self, desc, plan, system: str, why, ssp_path, fmus, log_level: str, start_time: float):
        from ecospy import EcosLib, EcosSimulation
        self.plan, self.system, self.system_reason, self.fmus = plan, system, why, fmus
        self.start_time, self._lib = start_time, EcosLib
        EcosLib.set_log_level(log_level)
        self.structure = None
        if system == "ssp":
            self.source = str(Path(ssp_path) if ssp_path is not None else Path(desc.extract_dir))
            self.set_name = sorted(set(ssv_set_names(desc)) or {None}, key=str)[0]
            self.sim = EcosSimulation(ssp_path=self.source, step_size=plan.base_step)
        else:
            self.source, self.set_name = "EcosSimulationStructure", "tfcosim"
            self.structure = self._structure(desc)
            self.sim = EcosSimulation(structure=self.structure, step_size=plan.base_step)
        self._prepare_calls()

    def _structure(self, desc):
        """The system as an ``EcosSimulationStructure``: models with their step
        sizes, connections, the run's parameter values as one set."""
        from ecospy import EcosSimulationStructure
        plan = self.plan
        structure = EcosSimulationStructure()
        for c in desc.components:
            path = Path((self.fmus or {}).get(c.name) or desc.component_path(c.name))
            if not path.is_file():
                raise EngineError(f"ecos: FMU {path} for {c.name} not found")
            structure.add_model(c.name, str(path), plan.ratios[c.name] * plan.base_step)
        for s, sv, d, dv in plan.master.links:
            make = {"Real": structure.make_real_connection, "Integer": structure.make_int_connection,
                    "Boolean": structure.make_bool_connection}[sv.type]
            make(f"{s}::{sv.name}", f"{d}::{dv.name}")
        values = {f"{c}::{n}": value for (c, n), value in plan.params.items()}
        if values:
            structure.add_parameter_set(self.set_name, values)
        return structure

    def _prepare_calls(self) -> None:
        """Ecos's C getters and step with our own argtypes, one read per output."""
        from ecospy.lib import dll
        plan = self.plan
        col = {c: i for i, c in enumerate(plan.columns)}
        lib = own_cdll(dll._name)
        fns = {}
        for t, suffix, ct in (("Real", "real", ctypes.c_double), ("Integer", "integer", ctypes.c_int),
                              ("Boolean", "bool", ctypes.c_bool)):
            f = getattr(lib, f"ecos_simulation_get_{suffix}")
            f.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.POINTER(ct)]
            f.restype = ctypes.c_bool
            fns[t] = (f, ct)
        self.stepf = lib.ecos_simulation_step
        self.stepf.argtypes = [ctypes.c_void_p, ctypes.c_size_t]
        self.stepf.restype = ctypes.c_double
        self.reads = []
        for name in plan.order:
            for t in TYPES:
                fn, ct = fns[t]
                for o, _ in plan.outputs[name][t]:
                    buf = ct()
                    self.reads.append((fn, f"{name}::{o}".encode(), buf, ctypes.byref(buf), col[f"{name}.{o}"]))
        self.handle = self.sim.sim

    def start(self, rec) -> None:
        if self.system == "structure" and not self.plan.params:
            self.set_name = None
        if not self.sim.init(self.start_time, self.set_name):
            raise EngineError(f"ecos: init failed: {self._lib.get_last_error()}")
        self.read(rec.row(0))
        rec.tick(0)

    def step(self, n: int) -> Optional[str]:
        self.stepf(self.handle, 1)
        return None

    def read(self, row) -> None:
        for fn, ident, buf, ref, i in self.reads:
            if not fn(self.handle, ident, ref):
                raise EngineError(f"ecos: cannot read {ident.decode()}: {self._lib.get_last_error()}")
            row[i] = buf.value

    def stop(self) -> None:
        self.sim.terminate()

    def close(self) -> None:
        self.sim.free()
        if self.structure is not None:
            self.structure.free()

    def version(self) -> str:
        return str(self._lib.version())

    def extra_info(self):
        return {"parameter_set": self.set_name, "fmus": {k: str(v) for k, v in (self.fmus or {}).items()}}


class EcosEngine(Engine):
    """``--engine ecos``: Ecos's fixed-step algorithm (its own transfer rule
    whatever ``--coupling`` says; recorded in ``engine_info``)."""

    name = "ecos"
    description = "Ecos 0.7 (ecospy), fixed-step multirate, Ecos's transfer rule"

    def run(self, desc, overrides=None, steps=None, stop=None, *, coupling="gauss-seidel", monitor=None,
            sink=None, progress=False, out_dir=None, **kw):
        return run_ecos(desc, overrides, steps, stop, out_dir=out_dir, monitor=monitor, sink=sink, **kw)
