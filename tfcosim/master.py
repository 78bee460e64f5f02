"""The multirate FMI 2.0 co-simulation master.

A general host for FMI 2.0 co-simulation FMUs (``tfcosim simulate`` runs any
SSP 1.0 system with it; ``tfcosim run`` the mission). Reads a system as
plain data (:class:`tfcosim.ssp.SystemDescription`), checks it against the
FMUs (types, units, capability flags, steps), instantiates every FMU with
fmpy, applies parameters, initialises in data-flow order and steps on an
integer tick grid:

* every component has a step ``r * base_step`` with integer ``r``;
* ``gauss-seidel`` (default): in tick ``n`` (covering ``[t_n, t_{n+1}]``) a
  component is due when ``(n + 1) % r == 0`` and calls
  ``doStep(t_{n+1} - r*dt, r*dt)``; due components step in data-flow order,
  each reading what its predecessors produced in this tick;
* ``jacobi`` (libcosim's fixed-step rule, bit for bit): a component is due
  when ``n % r == 0`` and calls ``doStep(t_n, r*dt)``; all due components
  step on the inputs transferred so far; after tick ``n`` a connection is
  transferred when ``(n + 1) % lcm(r_src, r_dst) == 0``; times are integer
  nanoseconds as in libcosim (docs/interoperability.md).

The hot loop makes raw ctypes calls with value-reference arrays and buffers
resolved once; values travel through three flat numpy arrays (Real, Boolean,
Integer outputs of all components) that the FMUs write into directly, and
inputs are gathered from them with ``numpy.take`` into preallocated buffers.
Nothing is looked up by name and nothing is allocated per step. Real,
Integer (with Enumeration), Boolean and String values are exchanged and
recorded; Strings go through small closures around ``fmi2Get/SetString``,
input tables (:class:`InputTable`) through value slots written once per
tick. A discarded step whose FMU reports ``fmi2Terminated`` (and no error
message) ends the run with status ``terminated`` (docs/architecture.md).
"""
from __future__ import annotations

import ctypes
import math
import re
import signal
import threading
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from .errors import FmuCallError, MasterError, RunOutcome, TerminateRequest
from .schedule import Schedule

__all__ = ["MasterError", "FmuCallError", "TerminateRequest", "RunOutcome", "InputTable", "Master",
           "COUPLINGS", "live_instances"]

COUPLINGS = ("gauss-seidel", "jacobi")
_OK_OR_WARNING = 1
#: ticks between checks for non-finite values, progress and monitors
CHUNK = 250

_live = set()
_live_guids: Dict[int, str] = {}
#: True once any pythonfmu-style FMU was instantiated in this process (see cli.entry)
_loaded_fmus = False
#: pythonfmu's own log line after a Python exception (the FMU's message precedes it)
_RUNTIME_FATAL = "Fatal py exception encountered"
_INSTANCE_PREFIX = re.compile(r"^\w+ instance '[^']*': ")


class _SigintGuard:
    """SIGINT, SIGTERM and SIGHUP handler for the duration of a run (main
    thread only).

    The FMUs run Python code in this interpreter; a KeyboardInterrupt raised
    inside an FMU callback becomes fmi2Fatal and the pythonfmu runtime drops
    the instance's objects (docs/fmus.md). So the first signal only sets
    :attr:`hit` (and :attr:`signum`); the run stops at the next check (every
    :data:`CHUNK` ticks) with status "interrupted" and every instance is
    freed normally. A second signal raises KeyboardInterrupt as usual.
    """

    SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))

    def __init__(self):
        self.hit = False
        self.signum = None
        self._previous = {}
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                try:
                    if signal.getsignal(sig) is not signal.SIG_IGN:   # respect an ignored signal
                        self._previous[sig] = signal.signal(sig, self._handle)
                except (ValueError, OSError, TypeError):  # pragma: no cover - embedded interpreters
                    pass

    def _handle(self, signum, frame):
        if self.hit:
            raise KeyboardInterrupt
        self.hit, self.signum = True, signum

    def reason(self, t: float) -> str:
        """``interrupted by the user at t=... s`` (SIGINT) or ``interrupted by SIGTERM at ...``."""
        if self.signum in (None, getattr(signal, "SIGINT", 2)):
            return f"interrupted by the user at t={t:g} s"
        return f"interrupted by {signal.Signals(self.signum).name} at t={t:g} s"

    def restore(self):
        for sig, prev in self._previous.items():
            try:
                signal.signal(sig, prev)
            except (ValueError, OSError, TypeError):  # pragma: no cover
                pass
        self._previous = {}


def _check_pythonfmu(comp: str, path: Path, md) -> None:
    """Refuse a pythonfmu FMU whose wrapper module is missing: the pythonfmu
    0.7 runtime crashes the host process (SIGSEGV in fmi2Instantiate) when
    ``resources/slavemodule.txt`` is missing or empty or names a module that
    is not in ``resources/`` (an import error *inside* the module is reported
    properly, as a failed fmi2Instantiate)."""
    import zipfile
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            marker = "resources/slavemodule.txt"
            if marker not in names and "pythonfmu" not in (md.generationTool or "").lower():
                return
            lines = z.read(marker).decode("utf-8", "replace").split() if marker in names else []
    except (OSError, zipfile.BadZipFile) as e:
        raise MasterError(f"{comp}: cannot read FMU {path.name}: {e}") from None
    if not lines:
        raise MasterError(f"{comp}: {path.name} is a pythonfmu FMU without a module name in {marker}")
    module = lines[0]
    if f"resources/{module}.py" not in names and f"resources/{module}/__init__.py" not in names:
        raise MasterError(f"{comp}: {path.name}: {marker} names module {module!r}, "
                          f"but resources/{module}.py is missing")


def _forget_modules_from(dirs) -> None:
    """Unregister Python modules imported from FMU extraction folders that were
    just deleted. Python FMUs (pythonfmu) import their bundled packages into
    this process's interpreter; once the folder is gone, a later ``import``
    of the same name (by the host, e.g. ``pythonfmu``'s builder, or by the
    next FMU, e.g. another FMU's own ``components``) would otherwise get the
    stale module. Objects still referring to those modules keep them alive.

    Our own FMUs' modules (``tfcosim_*``: wrappers, ``tfcosim_fmu_base``,
    ``tfcosim_components``) stay registered: they are meant to be shared by
    every instance of the same build, keep working from memory (the wrappers
    re-point the package path at each new FMU's folder), and importing them
    afresh for every run would cost a recompilation each time."""
    import os
    import sys
    roots = set()
    for d in dirs:
        d = str(d).rstrip("/\\")
        roots.add(d + os.sep)
        roots.add(os.path.realpath(d) + os.sep)
    roots = tuple(roots)
    if not roots:
        return
    for name, mod in list(sys.modules.items()):
        if name.startswith("tfcosim_"):
            continue
        f = getattr(mod, "__file__", None)
        if f and f.startswith(roots):
            sys.modules.pop(name, None)


def _shadowed_packages(comp: str, path: Path) -> List[str]:
    """Warnings for Python packages an FMU bundles in ``resources/`` under a
    name this process has already imported from elsewhere (the host's own
    packages, not another FMU's): the FMU would get the host's module. The
    pythonfmu runtime package itself is the same API everywhere and is
    skipped."""
    import sys
    import zipfile
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
    except (OSError, zipfile.BadZipFile):
        return []
    tops = set()
    for n in names:
        parts = n.split("/")
        if len(parts) >= 3 and parts[0] == "resources" and parts[2] == "__init__.py":
            tops.add(parts[1])
    out = []
    for top in sorted(tops - {"pythonfmu"}):
        mod = sys.modules.get(top)
        where = getattr(mod, "__file__", None) if mod is not None else None
        if where and "/resources/" not in where.replace("\\", "/"):
            out.append(f"{comp}: {path.name} bundles a Python package {top!r}, but this process has already "
                       f"imported a package of that name from {Path(where).parent}; the FMU will use that one "
                       "(run it in a process that does not import it, e.g. tfcosim simulate)")
    return out


def _mark_loaded() -> None:
    global _loaded_fmus
    _loaded_fmus = True


def fmus_were_loaded() -> bool:
    """Whether this process has instantiated an FMU (its runtime may still be loaded)."""
    return _loaded_fmus


def live_instances() -> int:
    """Number of FMU instances created by any Master and not yet freed."""
    return len(_live)


@dataclass
class InputTable:
    """Time-varying inputs: ``time`` (non-decreasing; a repeated time is a
    step, the later row holding the value after it) and ``columns``
    ``(component, variable) -> values`` (numbers, or text for Strings and
    Enumeration item names). Continuous Real inputs are interpolated linearly,
    every other input is piecewise constant, both as ``fmpy.simulate_fmu``
    applies its input table: the value at a step's start time is held over
    the step, before the first row the first value, after the last row the
    last value."""

    time: np.ndarray
    columns: Dict[Tuple[str, str], Sequence]
    source: str = "input table"


#: numeric value arrays of the hot loop (Enumeration values travel as Integer)
_FMI_TYPES = ("Real", "Boolean", "Integer")
#: the FMI 2.0 scalar types the master exchanges and records
EXCHANGED_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
_STORE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
          "String": "String"}
#: fmi2StatusKind values
_FMI2_LAST_SUCCESSFUL_TIME, _FMI2_TERMINATED = 2, 3
_FMI2_DISCARD, _FMI2_ERROR = 2, 3


class _Comp:
    """Everything the hot loop needs about one component, resolved once."""

    def __init__(self, name: str):
        self.name = name


def _enum_items(var) -> Dict[str, int]:
    dt = getattr(var, "declaredType", None)
    out = {}
    for it in getattr(dt, "items", None) or []:
        try:
            out[it.name] = int(it.value)
        except (TypeError, ValueError):
            pass
    return out


def _as_type(value, type_: str, where: str, var=None):
    """``value`` (a number, bool or text) as a value of FMI type ``type_``;
    MasterError naming ``where`` and the value otherwise. An Enumeration takes
    its integer value or an item name of ``var``'s declared type."""
    try:
        if type_ == "Real":
            if isinstance(value, bool) or (isinstance(value, str) and not value.strip()):
                raise ValueError
            v = float(value)
        elif type_ in ("Integer", "Enumeration"):
            if type_ == "Enumeration" and isinstance(value, str) and value.strip() in _enum_items(var):
                return _enum_items(var)[value.strip()]
            if isinstance(value, bool):
                raise ValueError
            f = float(value)
            if not f.is_integer() or abs(f) > 2**31 - 1:
                raise ValueError
            v = int(f)
            items = _enum_items(var) if type_ == "Enumeration" else {}
            if items and v not in items.values():
                raise MasterError(f"{where}={value!r} is not an item of enumeration "
                                  f"{var.declaredType.name} ({', '.join(items)})")
        elif type_ == "Boolean":
            if isinstance(value, str):
                low = value.strip().lower()
                if low not in ("true", "false", "1", "0"):
                    raise ValueError
                v = low in ("true", "1")
            elif isinstance(value, (bool, int, np.bool_, np.integer)) and value in (0, 1):
                v = bool(value)
            elif isinstance(value, float) and value in (0.0, 1.0):
                v = bool(value)
            else:
                raise ValueError
        elif type_ == "String":
            if not isinstance(value, str):
                raise ValueError
            v = value
        else:
            raise MasterError(f"{where}: unsupported type {type_}")
    except (TypeError, ValueError):
        raise MasterError(f"{where}={value!r} is not a valid {type_}") from None
    return v


class _Slot:
    """Source of an input-table column (stands in for an output variable)."""

    def __init__(self, name: str):
        self.name = name


def _string_getter(raw, Ys, off: int, n: int):
    """fmi2GetString into ``Ys[off:off+n]`` (bytes copied out of the FMU's memory)."""
    arr = (ctypes.c_char_p * n)()

    def get(handle, vr, m, _ptr):
        st = raw(handle, vr, m, arr)
        if st <= _OK_OR_WARNING:
            Ys[off:off + n] = [b if b is not None else b"" for b in arr]
        return st
    return get


def _string_setter(raw, buf):
    """fmi2SetString from the gathered bytes in ``buf``."""
    arr = (ctypes.c_char_p * len(buf))()

    def put(handle, vr, m, _ptr):
        arr[:] = list(buf)
        return raw(handle, vr, m, arr)
    return put


def _interpolate(t: np.ndarray, values: np.ndarray, times: np.ndarray, continuous: bool,
                 after_event: bool) -> np.ndarray:
    """Input-table values at ``times`` with fmpy's rules (fmpy.simulation.Input):
    continuous Reals linear between rows, at a repeated time (a step) the
    value after it when ``after_event``, before it otherwise; other inputs
    piecewise constant (the last row at or before the time when
    ``after_event``, the last one before it otherwise); the first value
    before the table, the last after it."""
    out = np.empty(len(times), dtype=values.dtype)
    n = len(t)
    for k, time in enumerate(times):
        time = float(time)
        if n < 2:
            out[k] = values[0]
            continue
        i0 = int(np.searchsorted(t, time))
        if i0 == 0:
            out[k] = values[0]
            continue
        if i0 == n:
            out[k] = values[-1]
            continue
        if not continuous:
            i = i0 - 1
            if after_event:
                while i + 1 < n and (t[i + 1] < time or math.isclose(time, t[i + 1])):
                    i += 1
            out[k] = values[i]
            continue
        if math.isclose(time, t[i0]) and i0 < n - 1 and math.isclose(t[i0], t[i0 + 1]):
            if after_event:
                while i0 < n - 1 and math.isclose(t[i0], t[i0 + 1]):
                    i0 += 1
            out[k] = values[i0]
            continue
        i0 -= 1
        t0, t1 = t[i0], t[i0 + 1]
        w0 = (t1 - time) / (t1 - t0)
        w1 = 1 - w0
        out[k] = w0 * values[i0] + w1 * values[i0 + 1]
    return out


class Master:
    """Runs a :class:`~tfcosim.ssp.SystemDescription` with fmpy.

    Parameters
    ----------
    desc : SystemDescription
        Components (with extracted FMU paths), connections, parameters, steps.
    coupling : {"gauss-seidel", "jacobi"}
    base_step : float, optional
        Base step (s); default the description's, else the smallest
        component step.
    step_sizes : mapping, optional
        Component name -> step (s), overriding the description.
    parameters : mapping, optional
        ``(component, variable) -> value`` applied after the description's.
    order : sequence of str, optional
        Execution order (every component once), replacing the data-flow
        order derived from the declared dependencies.
    inputs : InputTable, optional
        Time-varying values for unconnected inputs.

    The base step is, in this order: ``base_step``; the description's
    (``osp:FixedStepAlgorithm``); the smallest component step
    (``osp:StepSizeHint`` or ``step_sizes``); the FMUs' common
    ``DefaultExperiment`` step size. Without any, or when the FMUs' default
    steps differ, :class:`MasterError` asks for one.
    """

    def __init__(self, desc, coupling: str = "gauss-seidel", base_step: Optional[float] = None,
                 step_sizes: Optional[Mapping[str, float]] = None,
                 parameters: Optional[Mapping[Tuple[str, str], object]] = None,
                 order: Optional[Sequence[str]] = None, inputs: Optional[InputTable] = None):
        from fmpy import read_model_description

        if coupling not in COUPLINGS:
            raise MasterError(f"unknown coupling {coupling!r}; choose one of {', '.join(COUPLINGS)}")
        self.desc = desc
        self.coupling = coupling
        self.log: List[str] = []
        #: set-up findings that do not stop the run (e.g. suspicious declared dependencies)
        self.warnings: List[str] = []
        self._log_records: List[Tuple[str, int, str]] = []   # (instance, status, text)
        comps = {}
        for cd in desc.components:
            if cd.name in comps:
                raise MasterError(f"duplicate component name {cd.name!r}")
            c = _Comp(cd.name)
            c.fmu_path = Path(desc.component_path(cd.name))
            if not c.fmu_path.is_file():
                raise MasterError(f"{cd.name}: FMU {cd.source} is missing")
            try:
                c.md = read_model_description(str(c.fmu_path), validate=False)
            except Exception as e:  # noqa: BLE001 - report any unreadable FMU in one line
                raise MasterError(f"{cd.name}: cannot read FMU {c.fmu_path.name}: {e}") from None
            if c.md.coSimulation is None:
                raise MasterError(f"{cd.name}: {c.fmu_path.name} does not support co-simulation")
            if str(c.md.fmiVersion) != "2.0":
                raise MasterError(f"{cd.name}: {c.fmu_path.name} is an FMI {c.md.fmiVersion} FMU "
                                  "(only FMI 2.0 co-simulation FMUs are supported)")
            _check_pythonfmu(cd.name, c.fmu_path, c.md)
            self.warnings += _shadowed_packages(cd.name, c.fmu_path)
            c.vars = {v.name: v for v in c.md.modelVariables}
            for v in c.md.modelVariables:
                if v.causality in ("input", "output") and v.type not in EXCHANGED_TYPES:
                    raise MasterError(f"{cd.name}.{v.name}: {v.type} {v.causality}s are not supported "
                                      f"(only {', '.join(EXCHANGED_TYPES)})")
            c.step_decl = cd.step_size
            comps[cd.name] = c
        self.comps: Dict[str, _Comp] = comps
        self._resolve_steps(base_step, step_sizes or {})
        self._check_capabilities()
        self._resolve_connections()
        self._resolve_parameters(parameters or {})
        self._resolve_inputs(inputs)
        self._order = self._dataflow_order(order)

    # ------------------------------------------------------------------ set-up
    def _resolve_steps(self, base_step, overrides):
        sched = Schedule.build({name: c.step_decl for name, c in self.comps.items()}, base_step,
                               getattr(self.desc, "base_step", None), overrides, self._default_step)
        self.schedule_plan = sched
        self.base_step = sched.base_step
        self.base_step_source = sched.base_step_source
        for name, c in self.comps.items():
            c.ratio = sched.ratios[name]
            c.step = sched.step(name)

    @staticmethod
    def _fmu_default_step(c) -> Optional[float]:
        de = getattr(c.md, "defaultExperiment", None)
        h = getattr(de, "stepSize", None) if de is not None else None
        try:
            h = float(h) if h is not None else None
        except (TypeError, ValueError):
            return None
        return h if h is not None and math.isfinite(h) and h > 0 else None

    def _default_step(self) -> float:
        """The FMUs' common DefaultExperiment step size, or MasterError."""
        defaults = {name: self._fmu_default_step(c) for name, c in self.comps.items()}
        missing = [n for n, h in defaults.items() if h is None]
        given = {n: h for n, h in defaults.items() if h is not None}
        if not missing and given:
            first = next(iter(given.values()))
            if all(abs(h - first) <= 1e-12 * first for h in given.values()):
                return first
            listed = ", ".join(f"{n} {h:g} s" for n, h in given.items())
            raise MasterError(f"no base step: the system gives none and the FMUs' default step sizes "
                              f"differ ({listed}); give one (tfcosim simulate --step H)")
        raise MasterError("no base step: the system gives none (osp:FixedStepAlgorithm baseStepSize) and "
                          f"{'the FMUs state' if not given else ', '.join(missing) + ' state'} no default "
                          "step size; give one (tfcosim simulate --step H)")

    def _check_capabilities(self):
        """Refuse a schedule an FMU's co-simulation capability flags exclude."""
        self.capabilities = {}
        by_guid: Dict[str, List[str]] = {}
        for name, c in self.comps.items():
            cs = c.md.coSimulation
            flags = {"canHandleVariableCommunicationStepSize": bool(cs.canHandleVariableCommunicationStepSize),
                     "canBeInstantiatedOnlyOncePerProcess": bool(cs.canBeInstantiatedOnlyOncePerProcess),
                     "canGetAndSetFMUstate": bool(cs.canGetAndSetFMUstate)}
            self.capabilities[name] = flags
            default = self._fmu_default_step(c)
            if not flags["canHandleVariableCommunicationStepSize"] and default is not None \
                    and abs(c.step - default) > 1e-9 * default:
                raise MasterError(f"{name}: {c.fmu_path.name} cannot handle a variable communication step "
                                  f"size (canHandleVariableCommunicationStepSize=false) and runs at its "
                                  f"default step {default:g} s only; this schedule steps it every {c.step:g} s")
            if flags["canBeInstantiatedOnlyOncePerProcess"]:
                by_guid.setdefault(c.md.guid, []).append(name)
        for guid, names in by_guid.items():
            if len(names) > 1:
                fmu = self.comps[names[0]].fmu_path.name
                raise MasterError(f"{', '.join(names)} are instances of {fmu}, which can be instantiated "
                                  f"only once per process (canBeInstantiatedOnlyOncePerProcess=true)")

    def _var(self, comp: str, name: str, what: str):
        c = self.comps.get(comp)
        if c is None:
            raise MasterError(f"{what}: unknown component {comp!r}")
        v = c.vars.get(name)
        if v is None:
            raise MasterError(f"{what}: component {comp!r} has no variable {name!r}")
        return v

    @staticmethod
    def _unit(v):
        if v.unit:
            return v.unit
        if v.declaredType is not None and getattr(v.declaredType, "unit", None):
            return v.declaredType.unit
        return None

    def _resolve_connections(self):
        self.links = []  # (src comp, src var, dst comp, dst var)
        seen_dst = {}
        for cn in self.desc.connections:
            where = f"connection {cn.start_element}.{cn.start_connector} -> {cn.end_element}.{cn.end_connector}"
            if getattr(cn, "factor", 1.0) != 1.0 or getattr(cn, "offset", 0.0) != 0.0:
                raise MasterError(f"{where}: linear transformations are not supported")
            sv = self._var(cn.start_element, cn.start_connector, where)
            dv = self._var(cn.end_element, cn.end_connector, where)
            if sv.causality != "output":
                raise MasterError(f"{where}: {cn.start_element}.{sv.name} is not an output ({sv.causality})")
            if dv.causality != "input":
                raise MasterError(f"{where}: {cn.end_element}.{dv.name} is not an input ({dv.causality})")
            if sv.type != dv.type:
                raise MasterError(f"{where}: type mismatch {sv.type} -> {dv.type}")
            if sv.type not in EXCHANGED_TYPES:
                raise MasterError(f"{where}: {sv.type} connections are not supported")
            if sv.type == "Enumeration":
                si, di = _enum_items(sv), _enum_items(dv)
                if si and di and si != di:
                    raise MasterError(f"{where}: enumeration {sv.declaredType.name} does not match "
                                      f"{dv.declaredType.name} (different items)")
            su, du = self._unit(sv), self._unit(dv)
            if su and du and su != du:
                raise MasterError(f"{where}: unit mismatch {su!r} -> {du!r}")
            key = (cn.end_element, dv.name)
            if key in seen_dst:
                raise MasterError(f"{where}: input already connected from {seen_dst[key]}")
            seen_dst[key] = f"{cn.start_element}.{sv.name}"
            self.links.append((cn.start_element, sv, cn.end_element, dv))

    def _resolve_parameters(self, overrides):
        values = {}
        for (comp, name), value in list(getattr(self.desc, "parameters", {}).items()) + list(overrides.items()):
            v = self._var(comp, name, f"parameter {comp}.{name}")
            if v.causality not in ("parameter", "input") or v.variability == "constant":
                raise MasterError(f"parameter {comp}.{name}: variable has causality {v.causality!r} "
                                  f"and cannot be set")
            values[(comp, name)] = (v, _as_type(value, v.type, f"{comp}.{name}", v))
        self.param_values = values

    def _resolve_inputs(self, table: Optional[InputTable]):
        """Check an input table against the FMUs: known, unconnected inputs,
        values of the input's type; store it as typed columns."""
        self.input_table = None
        if table is None or not table.columns:
            return
        t = np.asarray(table.time, float)
        if t.ndim != 1 or not len(t) or not np.isfinite(t).all():
            raise MasterError(f"{table.source}: time must be a non-empty column of finite numbers")
        bad = np.flatnonzero(np.diff(t) < 0)
        if len(bad):
            raise MasterError(f"{table.source}: time decreases from {t[bad[0]]:g} to {t[bad[0] + 1]:g} s "
                              f"(row {bad[0] + 2})")
        driven = {(d, dv.name): f"{s}.{sv.name}" for s, sv, d, dv in self.links}
        cols = {}
        for (comp, name), values in table.columns.items():
            where = f"{table.source}: column {comp}.{name}"
            v = self._var(comp, name, where)
            if v.causality != "input":
                raise MasterError(f"{where}: variable has causality {v.causality!r}, not input")
            if (comp, name) in driven:
                raise MasterError(f"{where}: input is already connected from {driven[(comp, name)]}")
            if len(values) != len(t):
                raise MasterError(f"{where}: {len(values)} values for {len(t)} times")
            typed = []
            for k, x in enumerate(values):
                try:
                    typed.append(_as_type(x, v.type, f"{where} row {k + 2}: value", v))
                except MasterError as e:
                    raise MasterError(str(e)) from None
            if v.type == "Real":
                arr = np.asarray(typed, float)
                if not np.isfinite(arr).all():
                    raise MasterError(f"{where}: non-finite value in row {int(np.flatnonzero(~np.isfinite(arr))[0]) + 2}")
            elif v.type == "String":
                arr = np.array([x.encode("utf-8") for x in typed], dtype=object)
            else:
                arr = np.asarray(typed, np.int32)
            cols[(comp, name)] = (v, arr, v.type == "Real" and v.variability not in ("discrete", "tunable"))
        self.input_table = (t, cols)

    def _dataflow_order(self, user_order: Optional[Sequence[str]] = None) -> List[str]:
        """Topological order over connections into inputs with direct feedthrough.

        An input that no output of its component depends on (ModelStructure
        dependencies) does not constrain the order: this breaks the loop at the
        vehicle, whose outputs are states. Declared dependencies that look
        inconsistent (an output depending on a parameter or another
        parameter or another non-input, which FMI 2.0 co-simulation
        dependencies do not list) are reported in :attr:`warnings`. ``user_order`` replaces the derived order (a warning
        names each connection it makes lag).
        """
        names = list(self.comps)
        feeds = {}
        connected_in = {d: set() for d in names}
        connected_out = {s: set() for s in names}
        for s, sv, d, dv in self.links:
            connected_in[d].add(dv.name)
            connected_out[s].add(sv.name)
        for name, c in self.comps.items():
            direct = set()
            for out in c.md.outputs:
                deps = out.dependencies
                if deps is None:  # unknown: depends on everything
                    direct |= {v.name for v in c.md.modelVariables if v.causality == "input"}
                    continue
                direct |= {d.name for d in deps if d.causality == "input"}
                odd = [d.name for d in deps if d.causality not in ("input", "independent")
                       and d.variability != "continuous"]
                if odd and connected_in[name]:
                    self.warnings.append(
                        f"{name}.{out.variable.name} declares dependencies on {', '.join(odd)} (not inputs; "
                        f"FMI 2.0 dependencies list inputs): the data-flow order may be wrong "
                        f"(state one with tfcosim simulate --order)")
            feeds[name] = direct
        edges = {n: set() for n in names}
        indeg = {n: 0 for n in names}
        for s, sv, d, dv in self.links:
            if s != d and dv.name in feeds[d] and d not in edges[s]:
                edges[s].add(d)
                indeg[d] += 1
        if user_order is not None:
            user_order = list(user_order)
            unknown = [n for n in user_order if n not in self.comps]
            if unknown:
                raise MasterError(f"order: unknown component {unknown[0]!r} (components: {', '.join(names)})")
            if sorted(user_order) != sorted(names):
                missing = [n for n in names if n not in user_order]
                twice = sorted({n for n in user_order if user_order.count(n) > 1})
                raise MasterError(f"order: must name every component once ("
                                  + (f"missing {', '.join(missing)}" if missing else f"repeated {', '.join(twice)}")
                                  + ")")
            pos = {n: i for i, n in enumerate(user_order)}
            for s in names:
                for d in sorted(edges[s]):
                    if pos[d] < pos[s]:
                        self.warnings.append(f"order: {d} runs before {s} although it has a direct "
                                             f"feedthrough from it (one step of delay in gauss-seidel)")
            self.order_source = "given"
            return user_order
        order, ready = [], [n for n in names if indeg[n] == 0]
        while ready:
            n = ready.pop(0)
            order.append(n)
            for m in names:
                if m in edges[n]:
                    indeg[m] -= 1
                    if indeg[m] == 0:
                        ready.append(m)
        if len(order) != len(names):
            loop = [n for n in names if n not in order]
            raise MasterError(f"algebraic loop through direct feedthrough between {', '.join(loop)} "
                              "(state an order to break it)")
        self.order_source = "data flow (declared dependencies)"
        return order

    @property
    def order(self) -> List[str]:
        return list(self._order)

    def schedule(self) -> Dict[str, object]:
        """The plan as plain data (for summaries): base step and where it came
        from, coupling, execution order, each component's step, ratio, FMU and
        capability flags, and the set-up warnings."""
        return {
            "base_step_s": self.base_step, "base_step_source": self.base_step_source,
            "coupling": self.coupling, "order": list(self._order), "order_source": self.order_source,
            "components": {name: {"fmu": self.comps[name].fmu_path.name, "step_s": self.comps[name].step,
                                  "ratio": self.comps[name].ratio, **self.capabilities[name]}
                           for name in self._order},
            "warnings": list(self.warnings),
        }

    # -------------------------------------------------------------- FMU life
    def _instantiate(self):
        from fmpy import extract
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                               fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE)
        from fmpy import calloc, free

        log = self.log
        records = self._log_records

        def logger(env, instance, status, category, message):
            try:
                text = message.decode("utf-8", "replace") if message else ""
                inst = instance.decode("utf-8", "replace") if instance else "?"
            except Exception:  # noqa: BLE001
                text, inst = str(message), "?"
            log.append(f"[{inst}] {text}")
            records.append((inst, int(status), text))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(cb))
        except Exception:  # noqa: BLE001 - plain messages without printf formatting
            pass
        if getattr(self, "_reset_ready", False):
            self._reset_ready = False
            return                      # instances kept alive and reset by the previous run
        self._callbacks = cb
        self._unzipped = []
        for name in self._order:
            c = self.comps[name]
            if self.capabilities[name]["canBeInstantiatedOnlyOncePerProcess"] and c.md.guid in _live_guids.values():
                raise MasterError(f"{name}: {c.fmu_path.name} can be instantiated only once per process "
                                  "(canBeInstantiatedOnlyOncePerProcess=true) and another instance is alive")
            unzip = extract(str(c.fmu_path))
            self._unzipped.append(unzip)
            try:
                c.fmu = FMU2Slave(guid=c.md.guid, unzipDirectory=unzip,
                                  modelIdentifier=c.md.coSimulation.modelIdentifier, instanceName=name)
                c.fmu.instantiate(callbacks=cb, loggingOn=True)
            except Exception as e:  # noqa: BLE001 - fmpy raises plain Exception (no binary, bad binary, NULL)
                text = str(e).replace(str(unzip).rstrip("/\\") + "/", "").strip()
                log = self._last_log(name)
                raise MasterError(f"{name}: cannot instantiate {c.fmu_path.name}: {text}"
                                  + (f": {log}" if log else "")) from None
            c.alive = True
            _live.add(id(c))
            _live_guids[id(c)] = c.md.guid
            _mark_loaded()

    def _free(self):
        for c in self.comps.values():
            if getattr(c, "alive", False):
                try:
                    c.fmu.terminate()
                except Exception:  # noqa: BLE001 - an FMU in error state may refuse
                    pass
                try:
                    c.fmu.freeInstance()
                except Exception:  # noqa: BLE001
                    pass
                c.alive = False
                _live.discard(id(c))
                _live_guids.pop(id(c), None)
        import shutil
        for d in getattr(self, "_unzipped", []):
            shutil.rmtree(d, ignore_errors=True)
        _forget_modules_from(getattr(self, "_unzipped", []))
        self._unzipped = []

    def _reset_all(self) -> None:
        """fmi2Reset every instance (back to its instantiated state, default
        start values) so the next :meth:`run` skips extraction and
        instantiation; on any failure free everything instead."""
        try:
            for c in self.comps.values():
                c.fmu.reset()
            self._reset_ready = True
        except Exception:  # noqa: BLE001 - fall back to a clean free
            self._reset_ready = False
            self._free()

    def set_parameters(self, parameters: Optional[Mapping[Tuple[str, str], object]] = None) -> None:
        """Replace the overrides applied (after the description's values) at the next run."""
        self._resolve_parameters(parameters or {})

    def close(self) -> None:
        """Free instances kept alive by ``run(keep_instances=True)``."""
        self._reset_ready = False
        self._free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _last_log(self, comp: str) -> str:
        """The message that explains a failed call of ``comp``, on one line:
        its last error-status message of its own (not the runtime's generic
        "Fatal py exception" line that pythonfmu adds after it), else its last
        message of any kind; the redundant "<Model> instance '<comp>': "
        prefix is dropped."""
        mine = [(st, text) for inst, st, text in self._log_records if inst == comp]
        own = [text for st, text in mine if st >= 3 and not text.startswith(_RUNTIME_FATAL)]
        text = own[-1] if own else (mine[-1][1] if mine else "")
        text = _INSTANCE_PREFIX.sub("", text, count=1) if f"instance {comp!r}: " in text else text
        return "; ".join(part.strip() for part in text.splitlines() if part.strip())

    def _check(self, c, fn: str, status: int, t: float):
        if status > _OK_OR_WARNING:
            if fn == "fmi2DoStep" and status == _FMI2_DISCARD:
                self._raise_if_terminate_request(c, t)
            raise FmuCallError(c.name, fn, status, t, self._last_log(c.name))

    def _raise_if_terminate_request(self, c, t: float) -> None:
        """A discarded step is a terminate request when the FMU says so
        (fmi2GetBooleanStatus(fmi2Terminated) true) and its last message does
        not have error status: the pythonfmu 0.7 runtime reports
        fmi2Terminated after every discard, also after a failed step that it
        explains with an error message (our FMUs do)."""
        flag = ctypes.c_int(0)
        try:
            st = c.fmu.dll.fmi2GetBooleanStatus(c.handle, _FMI2_TERMINATED, ctypes.byref(flag))
        except Exception:  # noqa: BLE001 - a binary without the function
            return
        if st > _OK_OR_WARNING or not flag.value:
            return
        mine = [status for inst, status, _text in self._log_records if inst == c.name]
        if mine and mine[-1] >= _FMI2_ERROR:
            return
        last = ctypes.c_double(float("nan"))
        try:
            if c.fmu.dll.fmi2GetRealStatus(c.handle, _FMI2_LAST_SUCCESSFUL_TIME, ctypes.byref(last)) > _OK_OR_WARNING:
                last.value = float("nan")
        except Exception:  # noqa: BLE001
            pass
        raise TerminateRequest(c.name, t, last.value)

    # ----------------------------------------------------------- data layout
    def _layout(self):
        """Flat value arrays, per-component vr arrays and input gathers.

        ``Y[type]`` holds every output of that storage type (components in
        data-flow order, outputs in modelDescription order), then one slot per
        input-table column of that type. Real, Boolean and Integer (with
        Enumeration) are numpy arrays the FMUs write into directly; Strings
        are an object array of bytes, read and written through small
        closures (only systems with String ports pay for them)."""
        stores = _FMI_TYPES + ("String",)
        pos = {t: 0 for t in stores}
        out_index = {}
        for name in self._order:
            c = self.comps[name]
            c.out = {}
            for t in stores:
                vs = [v for v in c.md.modelVariables if v.causality == "output" and _STORE[v.type] == t]
                c.out[t] = (pos[t], vs)
                for i, v in enumerate(vs):
                    out_index[(name, v.name)] = (t, pos[t] + i)
                pos[t] += len(vs)
        self._n_out = dict(pos)
        self._out_index = out_index
        # input-table slots: one per column, after the outputs
        self._table_slots = {}
        links = list(self.links)
        if self.input_table is not None:
            for (comp, name), (v, arr, cont) in self.input_table[1].items():
                t = _STORE[v.type]
                out_index[("<input>", f"{comp}.{name}")] = (t, pos[t])
                self._table_slots[(comp, name)] = (t, pos[t])
                pos[t] += 1
                links.append(("<input>", _Slot(f"{comp}.{name}"), comp, v))
        self.Y = {"Real": np.zeros(pos["Real"]), "Boolean": np.zeros(pos["Boolean"], np.int32),
                  "Integer": np.zeros(pos["Integer"], np.int32),
                  "String": np.array([b""] * pos["String"], dtype=object)}
        ctype = {"Real": ctypes.c_double, "Boolean": ctypes.c_int, "Integer": ctypes.c_int}
        self._all_links = links
        for name in self._order:
            c = self.comps[name]
            dll = c.fmu.dll
            c.getters = []
            for t in stores:
                off, vs = c.out[t]
                if not vs:
                    continue
                vr = (ctypes.c_uint * len(vs))(*[v.valueReference for v in vs])
                if t == "String":
                    c.getters.append((_string_getter(dll.fmi2GetString, self.Y["String"], off, len(vs)),
                                      "fmi2GetString", vr, len(vs), None))
                    continue
                ptr = ctypes.cast(self.Y[t].ctypes.data + off * self.Y[t].itemsize, ctypes.POINTER(ctype[t]))
                c.getters.append((getattr(dll, f"fmi2Get{t}"), f"fmi2Get{t}", vr, len(vs), ptr))
            c.setters = []
            for t in stores:
                lk = [(s, sv, dv) for s, sv, d, dv in links if d == name and _STORE[dv.type] == t]
                if not lk:
                    continue
                idx = np.array([out_index[(s, sv.name)][1] for s, sv, dv in lk], np.intp)
                vr = (ctypes.c_uint * len(lk))(*[dv.valueReference for s, sv, dv in lk])
                if t == "String":
                    buf = np.array([b""] * len(lk), dtype=object)
                    c.setters.append((_string_setter(dll.fmi2SetString, buf), "fmi2SetString", vr, len(lk),
                                      None, self.Y[t], idx, buf))
                    continue
                buf = np.zeros(len(lk), self.Y[t].dtype)
                ptr = ctypes.cast(buf.ctypes.data, ctypes.POINTER(ctype[t]))
                c.setters.append((getattr(dll, f"fmi2Set{t}"), f"fmi2Set{t}", vr, len(lk), ptr,
                                  self.Y[t], idx, buf))
            c.sources = {s for s, sv, d, dv in self.links if d == name}
            c.doStep = dll.fmi2DoStep
            c.handle = c.fmu.component
        self._rec_columns = []
        for t in _FMI_TYPES:
            for name in self._order:
                self._rec_columns += [f"{name}.{v.name}" for v in self.comps[name].out[t][1]]
        self._str_columns = [f"{name}.{v.name}" for name in self._order
                             for v in self.comps[name].out["String"][1]]
        # canonical column order: components in data-flow order, outputs in modelDescription order
        self.columns = [f"{name}.{v.name}" for name in self._order
                        for v in self.comps[name].md.modelVariables
                        if v.causality == "output" and v.type in EXCHANGED_TYPES]
        self.column_types = {f"{name}.{v.name}": v.type for name in self._order
                             for v in self.comps[name].md.modelVariables
                             if v.causality == "output" and v.type in EXCHANGED_TYPES}

    def _pull(self, c, t):
        for fn, label, vr, n, ptr in c.getters:
            st = fn(c.handle, vr, n, ptr)
            if st > _OK_OR_WARNING:
                self._check(c, label, st, t)

    def _push(self, c, t):
        for fn, label, vr, n, ptr, Y, idx, buf in c.setters:
            np.take(Y, idx, out=buf)
            st = fn(c.handle, vr, n, ptr)
            if st > _OK_OR_WARNING:
                self._check(c, label, st, t)

    def _apply_parameters(self):
        for (comp, name), (v, value) in self.param_values.items():
            fmu = self.comps[comp].fmu
            try:
                if v.type == "Real":
                    fmu.setReal([v.valueReference], [value])
                elif v.type in ("Integer", "Enumeration"):
                    fmu.setInteger([v.valueReference], [value])
                elif v.type == "Boolean":
                    fmu.setBoolean([v.valueReference], [value])
                else:
                    fmu.setString([v.valueReference], [value])
            except Exception as e:  # noqa: BLE001 - fmpy raises FMICallException
                raise FmuCallError(comp, f"fmi2Set{_STORE[v.type]}({name}={value!r})", getattr(e, "status", 3),
                                   0.0, self._last_log(comp)) from None

    def _table_feed_gs(self, n_ticks: int, start_time: float, dt: float):
        """Gauss-seidel: the table values written before tick ``n`` -- for a
        column feeding a component of ratio ``r``, the value at the start of
        the step that component takes in tick ``n`` (``t_(n+1-r)``; held
        between its steps)."""
        t_tab, cols = self.input_table
        n = np.arange(n_ticks)
        by_ratio = {}
        for key in cols:
            by_ratio.setdefault(self.comps[key[0]].ratio, []).append(key)
        per = {}
        for r, keys in by_ratio.items():
            starts = np.maximum((n + 1) // r * r - r, 0)      # step start of the last due tick <= n
            uniq, inv = np.unique(starts, return_inverse=True)
            times = start_time + uniq * dt
            for key in keys:
                v, arr, cont = cols[key]
                st, slot = self._table_slots[key]
                per.setdefault(st, []).append((slot, _interpolate(t_tab, arr, times, cont, True)[inv]))
        out = []
        for st, items in per.items():
            items.sort(key=lambda x: x[0])
            a = items[0][0]
            mat = np.empty((n_ticks, len(items)), dtype=self.Y[st].dtype)
            for j, (slot, vals) in enumerate(items):
                mat[:, j] = vals
            out.append((self.Y[st], a, a + len(items), mat))
        return out

    def _table_values(self, times: np.ndarray, after_event: bool):
        """Per storage type: (first slot, (len(times), k) array) of the input
        table at ``times`` for each column (k columns of that type)."""
        t_tab, cols = self.input_table
        per = {}
        for key, (v, arr, cont) in cols.items():
            st, slot = self._table_slots[key]
            vals = _interpolate(t_tab, arr, times, continuous=cont, after_event=after_event)
            per.setdefault(st, []).append((slot, vals))
        out = []
        for st, items in per.items():
            items.sort(key=lambda x: x[0])
            a = items[0][0]
            mat = np.empty((len(times), len(items)), dtype=self.Y[st].dtype)
            for j, (slot, vals) in enumerate(items):
                mat[:, j] = vals
            out.append((self.Y[st], a, a + len(items), mat))
        return out

    def _initialize(self, start_time: float, stop_time: float):
        for name in self._order:
            c = self.comps[name]
            c.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        self._apply_parameters()
        for name in self._order:
            c = self.comps[name]
            try:
                c.fmu.enterInitializationMode()
            except Exception as e:  # noqa: BLE001
                raise FmuCallError(name, "fmi2EnterInitializationMode", getattr(e, "status", 3), start_time,
                                   self._last_log(name)) from None
        self._layout()
        if self.input_table is not None:     # inputs at the start time, as before an event
            for Yt, a, b, V in self._table_values(np.array([start_time]), after_event=False):
                Yt[a:b] = V[0]
        done = set()
        for name in self._order:
            c = self.comps[name]
            if c.sources <= done:
                self._push(c, start_time)
            try:
                c.fmu.exitInitializationMode()
            except Exception as e:  # noqa: BLE001
                raise FmuCallError(name, "fmi2ExitInitializationMode", getattr(e, "status", 3), start_time,
                                   self._last_log(name)) from None
            self._pull(c, start_time)
            done.add(name)
        for name in self._order:   # late inputs (e.g. controller -> vehicle)
            self._push(self.comps[name], start_time)

    # ------------------------------------------------------------------ run
    def run(self, stop_time: float, start_time: float = 0.0, progress: bool = False,
            monitor: Optional[Callable[[np.ndarray, Dict[str, np.ndarray], int, int], Optional[Tuple[int, str]]]] = None,
            keep_instances: bool = False,
            sink: Optional[Callable[[np.ndarray, np.ndarray, List[str]], None]] = None) -> RunOutcome:
        """Simulate ``[start_time, stop_time]``; always frees every instance.

        ``monitor(time, data, k0, k1)`` is called every :data:`CHUNK` ticks
        with the rows recorded so far; returning ``(row, reason)`` or
        ``(row, reason, status)`` stops the run at ``row`` (e.g. seabed
        contact, status "stopped"; goal reached, status "ok").

        Streaming: with ``sink(time, block, columns)`` every recorded row is
        handed over exactly once, in order, in blocks of up to :data:`CHUNK`
        rows (``block[i, j]`` is column ``columns[j]`` at ``time[i]``; the
        arrays are reused after the call). The master then holds only one
        chunk in memory, whatever the stop time: ``monitor`` sees that window
        (rows and indices relative to it), and the returned outcome holds
        only the rows of the last window.
        """
        if not (isinstance(stop_time, (int, float)) and math.isfinite(stop_time)):
            raise MasterError(f"stop time {stop_time!r} must be a finite number")
        if not stop_time > start_time:
            raise MasterError(f"stop time {stop_time!r} must be greater than the start time {start_time!r}")
        dt = self.base_step
        n_ticks = int(round((stop_time - start_time) / dt))
        if abs(n_ticks * dt - (stop_time - start_time)) > 1e-9 * max(1.0, stop_time):
            raise MasterError(f"stop time {stop_time:g} s is not a whole number of base steps ({dt:g} s)")
        wall0 = _time.perf_counter()
        status, reason, last_row = "ok", "", 0
        rec = rec_s = None
        k0 = 0
        off = 0            # absolute row of rec[0] (moves on with a sink)
        delivered = -1     # last row handed to the sink
        guard = self._sigint = _SigintGuard()   # Ctrl-C -> stop at the next chunk (see _SigintGuard)
        try:
            self._instantiate()
            self._initialize(start_time, stop_time)
            gs = self.coupling == "gauss-seidel"
            comps = [self.comps[n] for n in self._order]
            feed = ()
            if self.input_table is not None:
                k = np.arange(n_ticks)
                if gs:   # tick n: a due component reads the table at its step's start time
                    feed = self._table_feed_gs(n_ticks, start_time, dt)
                else:    # end of tick n: the values a transfer hands on for steps from t_(n+1)
                    feed = self._table_values(start_time + (k + 1) * dt, after_event=True)
                for Yt, a, b, V in self._table_values(np.array([start_time]), after_event=True):
                    Yt[a:b] = V[0]
            no = self._n_out
            nr, nb = no["Real"], no["Boolean"]
            ns = no["String"]
            if ns and sink is not None:
                raise MasterError("a results sink takes numeric outputs only; this system has String outputs")
            n_alloc = (n_ticks if sink is None else min(n_ticks, CHUNK)) + 1
            rec = np.empty((n_alloc, len(self._rec_columns)))
            Yr, Yb, Yi = self.Y["Real"][:nr], self.Y["Boolean"][:nb], self.Y["Integer"][:no["Integer"]]
            rec[0, :nr], rec[0, nr:nr + nb], rec[0, nr + nb:] = Yr, Yb, Yi
            Ys = self.Y["String"][:ns]
            rec_s = np.empty((n_alloc, ns), dtype=object) if ns else None
            if ns:
                rec_s[0] = Ys
            self._rec_s = rec_s
            plan = [(c, c.ratio, c.step, c.doStep, c.handle) for c in comps]
            bar = None
            if progress:
                try:
                    from tqdm import tqdm
                    bar = tqdm(total=n_ticks, unit="step", delay=2.0, leave=False,
                               desc="co-simulation", mininterval=0.5)
                except ImportError:  # pragma: no cover
                    bar = None
            cycle, period = self._gs_cycle(comps)
            if not gs:
                jac_ns0, jac_dns, jac_sets, jac_moves = self._jacobi_plan(comps, start_time, dt)
            k0 = 0
            pull, push = self._pull, self._push
            try:
                for n in range(n_ticks):
                    if gs:
                        n1 = n + 1
                        if feed:
                            for Yt, a, b, V in feed:
                                Yt[a:b] = V[n]
                        # components due in this tick, in data-flow order, with
                        # their set/step/get calls resolved once (see _gs_cycle)
                        for c, r, h, step, hnd, setters, getters in cycle[n1 % period]:
                            t = start_time + (n1 - r) * dt
                            for fn, vr, m, ptr, take, idx, buf in setters:
                                take(idx, out=buf)
                                if fn(hnd, vr, m, ptr) > _OK_OR_WARNING:
                                    self._push(c, t)   # repeats the call to raise with the FMU's message
                            st = step(hnd, t, h, 1)
                            if st > _OK_OR_WARNING:
                                self._check(c, "fmi2DoStep", st, t)
                            for fn, vr, m, ptr in getters:
                                if fn(hnd, vr, m, ptr) > _OK_OR_WARNING:
                                    self._pull(c, t + h)
                    else:
                        # libcosim 0.11 fixed_step_algorithm.cpp (verified with
                        # mock FMUs, tests/tfcosim/test_interop_rules.py): due
                        # components step from t_n on the values transferred so
                        # far; after tick n a connection is transferred when
                        # (n + 1) % lcm(r_src, r_dst) == 0 (at n = 0: all of
                        # them, from the initial values). Each destination keeps
                        # its last transferred inputs in its own buffers. Time
                        # as libcosim computes it: integer nanoseconds, t_n =
                        # ns / 1e9 and h = t_(n+r) - t_n (+-1 ulp on h; the
                        # closed loop amplifies such differences, so matching
                        # libcosim over a whole mission needs them bit-equal).
                        t = (jac_ns0 + n * jac_dns) / 1e9
                        for c, r, h, step, hnd in plan:
                            if n % r == 0:
                                for fn, label, vr, m, ptr, buf in jac_sets[c.name]:
                                    st = fn(hnd, vr, m, ptr)
                                    if st > _OK_OR_WARNING:
                                        self._check(c, label, st, t)
                                h = (jac_ns0 + (n + r) * jac_dns) / 1e9 - t
                                st = step(hnd, t, h, 1)
                                if st > _OK_OR_WARNING:
                                    self._check(c, "fmi2DoStep", st, t)
                        n1 = n + 1
                        for c, r, h, step, hnd in plan:
                            if n1 % r == 0:
                                pull(c, start_time + n1 * dt)
                        if feed:
                            for Yt, a, b, V in feed:
                                Yt[a:b] = V[n]
                        for L, buf, sel, Yt, src in jac_moves:
                            if n1 % L == 0:
                                buf[sel] = Yt[src]
                    row = rec[n + 1 - off]
                    row[:nr] = Yr
                    row[nr:nr + nb] = Yb
                    row[nr + nb:] = Yi
                    if ns:
                        rec_s[n + 1 - off] = Ys
                    last_row = n + 1
                    if last_row - k0 >= CHUNK or last_row == n_ticks:
                        stop = self._scan(rec, k0, last_row, start_time, monitor, off)
                        if bar is not None:
                            bar.update(last_row - k0)
                        k0 = last_row
                        if stop is not None:
                            last_row, status, reason = stop
                        if sink is not None:
                            delivered = self._deliver(sink, rec, off, delivered, last_row, start_time)
                            if stop is None:
                                rec[0] = rec[last_row - off]
                                off = last_row
                        if stop is not None:
                            if bar is not None:   # ended early (goal): the bar ends at 100 %
                                bar.total = bar.n
                                bar.refresh()
                            break
            finally:
                if bar is not None:
                    bar.close()
        except TerminateRequest as e:
            # rows up to the requesting component's step start are consistent
            last_row = min(last_row, max(0, int(round((e.t - start_time) / dt))))
            status, reason = "terminated", str(e)
            stop = self._scan(rec, min(k0, last_row), last_row, start_time, monitor, off) \
                if rec is not None else None
            if stop is not None:
                last_row, status, reason = stop
        except KeyboardInterrupt:
            status, reason = "interrupted", guard.reason(start_time + last_row * dt)
        except FmuCallError as e:
            status, reason = "failed", str(e)
            if guard.hit or "KeyboardInterrupt" in reason:   # a Ctrl-C that landed inside an FMU
                status, reason = "interrupted", guard.reason(start_time + last_row * dt)
        finally:
            guard.restore()
            if keep_instances and status in ("ok", "stopped", "terminated") and rec is not None:
                for c in self.comps.values():
                    try:
                        c.fmu.terminate()
                    except Exception:  # noqa: BLE001
                        pass
                self._reset_all()
            else:
                self._reset_ready = False
                self._free()
        if sink is not None and rec is not None and delivered < last_row:
            delivered = self._deliver(sink, rec, off, delivered, last_row, start_time)   # rows before a failure
        wall = _time.perf_counter() - wall0
        if rec is None:
            if status == "ok":
                raise RuntimeError("no result")  # pragma: no cover
            time = np.zeros(0)
            data = {}
        else:
            time = start_time + np.arange(off, last_row + 1) * dt
            pos = {col: i for i, col in enumerate(self._rec_columns)}
            spos = {col: i for i, col in enumerate(self._str_columns)}
            data = {}
            for col in self.columns:
                if col in spos:
                    data[col] = np.array([b.decode("utf-8", "replace") for b in rec_s[:last_row + 1 - off, spos[col]]],
                                         dtype=object)
                else:
                    data[col] = rec[:last_row + 1 - off, pos[col]]
        return RunOutcome(time=time, data=data, status=status, reason=reason,
                          t_end=start_time + last_row * dt if rec is not None else start_time,
                          wall_time_s=wall, columns=list(self.columns),
                          signum=guard.signum if status == "interrupted" else None)

    def _deliver(self, sink, rec, off, delivered, last_row, start_time) -> int:
        """Hand rows ``delivered+1 .. last_row`` (absolute) to the sink."""
        a, b = delivered + 1, last_row
        if b >= a:
            sink(start_time + np.arange(a, b + 1) * self.base_step, rec[a - off:b - off + 1],
                 self._rec_columns)
        return last_row

    def _jacobi_plan(self, comps, start_time: float, dt: float):
        """Per-destination input buffers and transfer rules of libcosim's
        fixed-step algorithm (see the jacobi branch of :meth:`run`)."""
        jac_ns0, jac_dns = int(round(start_time * 1e9)), int(round(dt * 1e9))
        jac_sets, jac_moves = {}, []
        ct_of = {"Real": ctypes.c_double, "Boolean": ctypes.c_int,
                 "Integer": ctypes.c_int}
        ratio = {name: cc.ratio for name, cc in self.comps.items()}
        ratio["<input>"] = 1          # an input table is sampled at every base step
        for c in comps:
            jac_sets[c.name] = []
            for ty in _FMI_TYPES + ("String",):
                lk = [(s, sv, dv) for s, sv, d, dv in self._all_links
                      if d == c.name and _STORE[dv.type] == ty]
                if not lk:
                    continue
                Yt = self.Y[ty]
                src = np.array([self._out_index[(s, sv.name)][1] for s, sv, dv in lk], np.intp)
                buf = Yt[src].copy()
                vr = (ctypes.c_uint * len(lk))(*[dv.valueReference for s, sv, dv in lk])
                if ty == "String":
                    fn, ptr = _string_setter(c.fmu.dll.fmi2SetString, buf), None
                else:
                    fn = getattr(c.fmu.dll, f"fmi2Set{ty}")
                    ptr = ctypes.cast(buf.ctypes.data, ctypes.POINTER(ct_of[ty]))
                jac_sets[c.name].append((fn, f"fmi2Set{ty}", vr, len(lk), ptr, buf))
                lcms = np.array([math.lcm(ratio[s], c.ratio) for s, sv, dv in lk])
                for L in sorted(set(lcms.tolist())):
                    sel = np.flatnonzero(lcms == L)
                    jac_moves.append((L, buf, sel, Yt, src[sel]))
        return jac_ns0, jac_dns, jac_sets, jac_moves

    @staticmethod
    def _gs_cycle(comps):
        """The gauss-seidel due pattern repeats with the least common multiple
        of the ratios: ``cycle[(n + 1) % period]`` lists the components due in
        tick ``n`` with everything their calls need, so the tick loop does no
        modulo tests, attribute lookups or name resolution."""
        period = 1
        for c in comps:
            period = period * c.ratio // math.gcd(period, c.ratio)
        cycle = []
        for phase in range(period):
            due = []
            for c in comps:
                if phase % c.ratio == 0:
                    setters = tuple((fn, vr, n, ptr, Y.take, idx, buf)
                                    for fn, _label, vr, n, ptr, Y, idx, buf in c.setters)
                    getters = tuple((fn, vr, n, ptr) for fn, _label, vr, n, ptr in c.getters)
                    due.append((c, c.ratio, c.step, c.doStep, c.handle, setters, getters))
            cycle.append(tuple(due))
        return cycle, period

    def _scan(self, rec, k0, k1, start_time, monitor, off=0):
        """Check rows k0..k1 (absolute; ``rec[0]`` is row ``off``)."""
        block = rec[k0 - off:k1 - off + 1]
        if not np.isfinite(block).all():
            bad_r, bad_c = np.argwhere(~np.isfinite(block))[0]
            row = k0 + int(bad_r)
            t = start_time + row * self.base_step
            return (max(row - 1, 0), "failed",
                    f"non-finite value in {self._rec_columns[int(bad_c)]} at t={t:g} s")
        if self._sigint.hit:
            return (k1, "interrupted", self._sigint.reason(start_time + k1 * self.base_step))
        if monitor is not None:
            time = start_time + np.arange(off, k1 + 1) * self.base_step
            data = {col: rec[:k1 - off + 1, i] for i, col in enumerate(self._rec_columns)}
            hit = monitor(time, data, k0 - off, k1 - off)
            if hit is not None:
                row, why, *st = hit
                return (row + off, st[0] if st else "stopped", why)
        return None
