"""The multirate FMI 2.0 co-simulation master (SPEC §3).

Reads a system as plain data (:class:`tfcosim.ssp.SystemDescription`),
instantiates every FMU with fmpy, applies parameters, initialises in
data-flow order and steps on an integer tick grid:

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
Nothing is looked up by name and nothing is allocated per step.
"""
from __future__ import annotations

import ctypes
import math
import re
import signal
import threading
import time as _time
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

__all__ = ["MasterError", "FmuCallError", "RunOutcome", "Master", "COUPLINGS", "live_instances"]

COUPLINGS = ("gauss-seidel", "jacobi")
_OK_OR_WARNING = 1
#: ticks between checks for non-finite values, progress and monitors
CHUNK = 250

_live = set()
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


def _preimport_shared_modules() -> None:
    """Import the host's pythonfmu and components before any pythonfmu FMU
    runs: all FMUs share this interpreter, and a module first imported by an
    FMU is registered from that FMU's temporary resources folder, which is
    deleted when the FMU is freed (later imports or builds would then fail).
    FMUs of this project bundle the same code, so sharing it is exact."""
    for name in ("pythonfmu", "components.vehicle", "components.seabed", "components.sounders",
                 "components.extractor", "components.controller"):
        try:
            __import__(name)
        except Exception:  # noqa: BLE001 - a host without them uses each FMU's bundled copy
            pass


def _mark_loaded() -> None:
    global _loaded_fmus
    _loaded_fmus = True


def fmus_were_loaded() -> bool:
    """Whether this process has instantiated an FMU (its runtime may still be loaded)."""
    return _loaded_fmus


def live_instances() -> int:
    """Number of FMU instances created by any Master and not yet freed."""
    return len(_live)


class MasterError(ValueError):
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


@dataclass
class RunOutcome:
    time: np.ndarray                      #: (n_rows,) s
    data: Dict[str, np.ndarray]           #: "Component.variable" -> (n_rows,)
    status: str = "ok"                    #: ok | failed | interrupted | stopped
    reason: str = ""
    t_end: float = 0.0
    wall_time_s: float = 0.0
    columns: List[str] = field(default_factory=list)
    signum: Optional[int] = None          #: the signal that interrupted the run (status "interrupted")


_FMI_TYPES = ("Real", "Boolean", "Integer")


class _Comp:
    """Everything the hot loop needs about one component, resolved once."""

    def __init__(self, name: str):
        self.name = name


def _as_type(value, type_: str, where: str):
    try:
        if type_ == "Real":
            v = float(value)
        elif type_ == "Integer":
            if isinstance(value, str):
                v = int(float(value)) if float(value).is_integer() else None
            else:
                v = int(value) if float(value).is_integer() else None
            if v is None:
                raise ValueError
        elif type_ == "Boolean":
            if isinstance(value, str):
                low = value.strip().lower()
                if low not in ("true", "false", "1", "0"):
                    raise ValueError
                v = low in ("true", "1")
            else:
                v = bool(value)
        elif type_ == "String":
            v = str(value)
        else:
            raise MasterError(f"{where}: unsupported type {type_}")
    except (TypeError, ValueError):
        raise MasterError(f"{where}={value!r} is not a valid {type_}") from None
    return v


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
    """

    def __init__(self, desc, coupling: str = "gauss-seidel", base_step: Optional[float] = None,
                 step_sizes: Optional[Mapping[str, float]] = None,
                 parameters: Optional[Mapping[Tuple[str, str], object]] = None):
        from fmpy import read_model_description

        if coupling not in COUPLINGS:
            raise MasterError(f"unknown coupling {coupling!r}; choose one of {', '.join(COUPLINGS)}")
        self.desc = desc
        self.coupling = coupling
        self.log: List[str] = []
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
            _check_pythonfmu(cd.name, c.fmu_path, c.md)
            c.vars = {v.name: v for v in c.md.modelVariables}
            c.step_decl = cd.step_size
            comps[cd.name] = c
        self.comps: Dict[str, _Comp] = comps
        self._resolve_steps(base_step, step_sizes or {})
        self._resolve_connections()
        self._resolve_parameters(parameters or {})
        self._order = self._dataflow_order()

    # ------------------------------------------------------------------ set-up
    def _resolve_steps(self, base_step, overrides):
        for name in overrides:
            if name not in self.comps:
                raise MasterError(f"step size given for unknown component {name!r}")
        steps = {}
        for name, c in self.comps.items():
            h = overrides.get(name, c.step_decl)
            if h is not None and not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
                raise MasterError(f"{name}: step size {h!r} must be a positive finite number")
            steps[name] = h
        base = base_step if base_step is not None else getattr(self.desc, "base_step", None)
        if base is None:
            known = [h for h in steps.values() if h is not None]
            base = min(known) if known else 0.02
        if not (isinstance(base, (int, float)) and math.isfinite(base) and base > 0):
            raise MasterError(f"base step {base!r} must be a positive finite number")
        self.base_step = float(base)
        for name, c in self.comps.items():
            h = steps[name] if steps[name] is not None else self.base_step
            ratio = Fraction(h / self.base_step).limit_denominator(1000)
            if ratio.denominator != 1 or abs(float(ratio) * self.base_step - h) > 1e-9 * h or ratio < 1:
                raise MasterError(f"{name}: step size {h:g} s is not an integer multiple of the base step "
                                  f"{self.base_step:g} s (ratio {h / self.base_step:.6g})")
            c.ratio = int(ratio)
            c.step = c.ratio * self.base_step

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
            if sv.type not in _FMI_TYPES:
                raise MasterError(f"{where}: {sv.type} connections are not supported")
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
            values[(comp, name)] = (v, _as_type(value, v.type, f"{comp}.{name}"))
        self.param_values = values

    def _dataflow_order(self) -> List[str]:
        """Topological order over connections into inputs with direct feedthrough.

        An input that no output of its component depends on (ModelStructure
        dependencies) does not constrain the order: this breaks the loop at the
        vehicle, whose outputs are states.
        """
        names = list(self.comps)
        feeds = {}
        for name, c in self.comps.items():
            idx_to_var = {i + 1: v for i, v in enumerate(c.md.modelVariables)}
            direct = set()
            for out in c.md.outputs:
                deps = out.dependencies
                if deps is None:  # unknown: depends on everything
                    direct |= {v.name for v in c.md.modelVariables if v.causality == "input"}
                else:
                    direct |= {d.name for d in deps if d.causality == "input"}
            feeds[name] = direct
            del idx_to_var
        edges = {n: set() for n in names}
        indeg = {n: 0 for n in names}
        for s, sv, d, dv in self.links:
            if s != d and dv.name in feeds[d] and d not in edges[s]:
                edges[s].add(d)
                indeg[d] += 1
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
            raise MasterError(f"algebraic loop through direct feedthrough between {', '.join(loop)}")
        return order

    @property
    def order(self) -> List[str]:
        return list(self._order)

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
        _preimport_shared_modules()
        self._callbacks = cb
        self._unzipped = []
        for name in self._order:
            c = self.comps[name]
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
        import shutil
        for d in getattr(self, "_unzipped", []):
            shutil.rmtree(d, ignore_errors=True)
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
            raise FmuCallError(c.name, fn, status, t, self._last_log(c.name))

    # ----------------------------------------------------------- data layout
    def _layout(self):
        """Flat output arrays, per-component vr arrays and input gathers."""
        pos = {t: 0 for t in _FMI_TYPES}
        out_index = {}
        for name in self._order:
            c = self.comps[name]
            c.out = {}
            for t in _FMI_TYPES:
                vs = [v for v in c.md.modelVariables if v.causality == "output" and v.type == t]
                c.out[t] = (pos[t], vs)
                for i, v in enumerate(vs):
                    out_index[(name, v.name)] = (t, pos[t] + i)
                pos[t] += len(vs)
        self.Y = {"Real": np.zeros(pos["Real"]), "Boolean": np.zeros(pos["Boolean"], np.int32),
                  "Integer": np.zeros(pos["Integer"], np.int32)}
        ctype = {"Real": ctypes.c_double, "Boolean": ctypes.c_int, "Integer": ctypes.c_int}
        for name in self._order:
            c = self.comps[name]
            raw = c.fmu._functions if hasattr(c.fmu, "_functions") else None
            get = {"Real": c.fmu.dll.fmi2GetReal, "Boolean": c.fmu.dll.fmi2GetBoolean,
                   "Integer": c.fmu.dll.fmi2GetInteger}
            put = {"Real": c.fmu.dll.fmi2SetReal, "Boolean": c.fmu.dll.fmi2SetBoolean,
                   "Integer": c.fmu.dll.fmi2SetInteger}
            del raw
            c.getters = []
            for t in _FMI_TYPES:
                off, vs = c.out[t]
                if vs:
                    vr = (ctypes.c_uint * len(vs))(*[v.valueReference for v in vs])
                    ptr = ctypes.cast(self.Y[t].ctypes.data + off * self.Y[t].itemsize,
                                      ctypes.POINTER(ctype[t]))
                    c.getters.append((get[t], f"fmi2Get{t}", vr, len(vs), ptr))
            c.setters = []
            for t in _FMI_TYPES:
                links = [(s, sv, dv) for s, sv, d, dv in self.links if d == name and dv.type == t]
                if links:
                    idx = np.array([out_index[(s, sv.name)][1] for s, sv, dv in links], np.intp)
                    buf = np.zeros(len(links), self.Y[t].dtype)
                    vr = (ctypes.c_uint * len(links))(*[dv.valueReference for s, sv, dv in links])
                    ptr = ctypes.cast(buf.ctypes.data, ctypes.POINTER(ctype[t]))
                    c.setters.append((put[t], f"fmi2Set{t}", vr, len(links), ptr, self.Y[t], idx, buf))
            c.sources = {s for s, sv, d, dv in self.links if d == name}
            c.doStep = c.fmu.dll.fmi2DoStep
            c.handle = c.fmu.component
        self._rec_columns = []
        for t in _FMI_TYPES:
            for name in self._order:
                self._rec_columns += [f"{name}.{v.name}" for v in self.comps[name].out[t][1]]
        # canonical column order: components in data-flow order, outputs in modelDescription order
        self.columns = [f"{name}.{v.name}" for name in self._order
                        for v in self.comps[name].md.modelVariables
                        if v.causality == "output" and v.type in _FMI_TYPES]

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
                elif v.type == "Integer":
                    fmu.setInteger([v.valueReference], [value])
                elif v.type == "Boolean":
                    fmu.setBoolean([v.valueReference], [value])
                else:
                    fmu.setString([v.valueReference], [value])
            except Exception as e:  # noqa: BLE001 - fmpy raises FMICallException
                raise FmuCallError(comp, f"fmi2Set{v.type}({name}={value!r})", getattr(e, "status", 3), 0.0,
                                   self._last_log(comp)) from None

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
        rec = None
        off = 0            # absolute row of rec[0] (moves on with a sink)
        delivered = -1     # last row handed to the sink
        guard = self._sigint = _SigintGuard()   # Ctrl-C -> stop at the next chunk (see _SigintGuard)
        try:
            self._instantiate()
            self._initialize(start_time, stop_time)
            nr, nb = len(self.Y["Real"]), len(self.Y["Boolean"])
            rec = np.empty(((n_ticks if sink is None else min(n_ticks, CHUNK)) + 1, len(self._rec_columns)))
            Yr, Yb, Yi = self.Y["Real"], self.Y["Boolean"], self.Y["Integer"]
            rec[0, :nr], rec[0, nr:nr + nb], rec[0, nr + nb:] = Yr, Yb, Yi
            comps = [self.comps[n] for n in self._order]
            plan = [(c, c.ratio, c.step, c.doStep, c.handle) for c in comps]
            bar = None
            if progress:
                try:
                    from tqdm import tqdm
                    bar = tqdm(total=n_ticks, unit="step", delay=2.0, leave=False,
                               desc="co-simulation", mininterval=0.5)
                except ImportError:  # pragma: no cover
                    bar = None
            gs = self.coupling == "gauss-seidel"
            cycle, period = self._gs_cycle(comps)
            if not gs:
                jac_ns0, jac_dns, jac_sets, jac_moves = self._jacobi_plan(comps, start_time, dt)
            k0 = 0
            pull, push = self._pull, self._push
            try:
                for n in range(n_ticks):
                    if gs:
                        n1 = n + 1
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
                        for L, buf, sel, Yt, src in jac_moves:
                            if n1 % L == 0:
                                buf[sel] = Yt[src]
                    row = rec[n + 1 - off]
                    row[:nr] = Yr
                    row[nr:nr + nb] = Yb
                    row[nr + nb:] = Yi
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
        except KeyboardInterrupt:
            status, reason = "interrupted", guard.reason(start_time + last_row * dt)
        except FmuCallError as e:
            status, reason = "failed", str(e)
            if guard.hit or "KeyboardInterrupt" in reason:   # a Ctrl-C that landed inside an FMU
                status, reason = "interrupted", guard.reason(start_time + last_row * dt)
        finally:
            guard.restore()
            if keep_instances and status in ("ok", "stopped") and rec is not None:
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
            data = {col: rec[:last_row + 1 - off, pos[col]] for col in self.columns}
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
        for c in comps:
            jac_sets[c.name] = []
            for ty in _FMI_TYPES:
                lk = [(s, sv, dv) for s, sv, d, dv in self.links
                      if d == c.name and dv.type == ty]
                if not lk:
                    continue
                Yt = self.Y[ty]
                src = np.array([self.comps[s].out[ty][0]
                                + [v.name for v in self.comps[s].out[ty][1]].index(sv.name)
                                for s, sv, dv in lk], np.intp)
                buf = Yt[src].copy()
                vr = (ctypes.c_uint * len(lk))(*[dv.valueReference for s, sv, dv in lk])
                ptr = ctypes.cast(buf.ctypes.data, ctypes.POINTER(ct_of[ty]))
                fn = getattr(c.fmu.dll, f"fmi2Set{ty}")
                jac_sets[c.name].append((fn, f"fmi2Set{ty}", vr, len(lk), ptr, buf))
                lcms = np.array([math.lcm(self.comps[s].ratio, c.ratio) for s, sv, dv in lk])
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
