"""Third-party co-simulation engines: libcosim (libcosimpy) and Ecos (ecospy).

``tfcosim run --engine libcosim|ecos`` ends up here (``tfcosim.run._run_engine``).
Both functions take the same inputs as our master and return a
:class:`tfcosim.master.RunOutcome` in our result format: ``time`` on the
base grid (one row per base step, row 0 = the values after initialisation),
``data`` keyed ``"component.variable"`` for every Real/Integer/Boolean output
of every component, ``columns`` in the order of :class:`~tfcosim.master.Master`
(components in data-flow order, outputs in modelDescription order).

What each engine is given (``system``):

* libcosim, ``"ssp"``: the SSP itself (``CosimExecution.from_ssp_file``).
  libcosim applies only the component-level parameter bindings
  (``default_<component>.ssv``) and the ``osp:StepSizeHint`` annotations.
  It therefore can run a system exactly as described only when no
  alternative parameter set, no ``--set`` override and no rate override is
  involved.
* libcosim, ``"osp"``: an ``OspSystemStructure.xml`` written from the same
  SSD by :func:`tfcosim.ssp.write_osp_system_structure`, with every
  parameter value of the run (bindings, parameter sets, overrides) as
  ``InitialValues`` and the effective step size of every component as
  ``stepSize``. It is written to ``out_dir/OspSystemStructure.xml``.
* Ecos, ``"ssp"``: the SSP (``EcosSimulation(ssp_path=...)``), initialised
  with the parameter set named in the component-level SSVs (``"default"``).
  Without that name Ecos applies no parameter at all.
* Ecos, ``"structure"``: an ``EcosSimulationStructure`` built from the
  description (models with step-size hints, typed connections, one
  parameter set holding every value of the run).

``system="auto"`` (the default) takes the SSP when it expresses the run
exactly and the generated form otherwise. ``system="ssp"`` runs the SSP as
it is even when it does not (the reason is recorded as ``system_reason``),
which is what an outside user of the package would get. The choice, the
engine version, the measured stepping time and a check of the rates the
engine actually ran (:func:`observed_rate_issues`: a component whose
outputs change off its step grid was not run at its step size, e.g.
because of a step-size annotation the engine cannot read) are returned in
``outcome.engine_info`` and written to ``out_dir/engine.json``; rate
problems are also appended to ``outcome.reason``.

Transfer rules (measured with mock FMUs, tests/tfcosim/test_interop_rules.py;
see docs/interoperability.md):

* libcosim 0.11 (``fixed_step_algorithm.cpp``): in tick n a component with
  decimation r is stepped when ``n % r == 0`` as ``doStep(t_n, r*dt)`` on the
  inputs transferred so far; after the tick, a connection from a component
  with decimation ra to one with rb is transferred when
  ``(n + 1) % lcm(ra, rb) == 0``. Our ``--coupling jacobi`` reproduces this.
* Ecos 0.7.2: the same step times and sizes, but every connection is
  transferred after every tick, so a slow component's end-of-step outputs
  are visible one base step after its step *began*. No coupling of our
  master reproduces that; the difference is documented, not hidden.
"""
from __future__ import annotations

import ctypes
import dataclasses
import math
import time as _time
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from .master import Master, MasterError, RunOutcome

__all__ = ["EngineError", "engine_available", "effective_description", "libcosim_system",
           "observed_rate_issues", "OUTPUT_OFFSET",
           "write_libcosim_config", "run_libcosim", "ecos_system", "run_ecos",
           "LIBCOSIM_RULE", "ECOS_RULE"]

LIBCOSIM_RULE = ("jacobi: due components step from t_n on values transferred earlier; a "
                 "connection is transferred after tick n when (n+1) % lcm(r_src, r_dst) == 0")
ECOS_RULE = ("jacobi with immediate transfer: due components step from t_n; every connection "
             "is transferred after every tick (a slow component's end-of-step outputs are "
             "visible one base step after its step began)")

#: ticks between monitor calls and non-finite checks (as in the master)
CHUNK = 250
_TYPES = ("Real", "Integer", "Boolean")


class EngineError(RuntimeError):
    """The engine is not installed or refused the system (one line)."""


def engine_available(engine: str) -> Optional[str]:
    """None if ``engine`` ("libcosim" or "ecos") can be imported, else the reason."""
    mod = {"libcosim": "libcosimpy.CosimExecution", "ecos": "ecospy"}[engine]
    try:
        __import__(mod)
    except Exception as e:  # noqa: BLE001 - ImportError, OSError (missing libtbb12), ...
        return f"{mod.split('.')[0]} cannot be loaded: {e}"
    return None


# --------------------------------------------------------------------------
# Resolving the run: the master's own checks, effective parameters and steps
# --------------------------------------------------------------------------
@dataclasses.dataclass
class _Plan:
    master: Master                          #: validated, never run
    order: List[str]                        #: data-flow order (the master's)
    columns: List[str]
    outputs: Dict[str, Dict[str, List[Tuple[str, int]]]]   #: comp -> type -> [(name, vr)]
    ratios: Dict[str, int]
    base_step: float
    params: Dict[Tuple[str, str], Any]      #: typed effective values (desc + overrides)


def _plan(desc, overrides, steps) -> _Plan:
    m = Master(desc, coupling="jacobi", step_sizes=dict(steps or {}),
               parameters=dict(overrides or {}))
    order = m.order
    outputs, columns = {}, []
    for name in order:
        md = m.comps[name].md
        outputs[name] = {t: [] for t in _TYPES}
        for v in md.modelVariables:
            if v.causality == "output" and v.type in _TYPES:
                outputs[name][v.type].append((v.name, v.valueReference))
                columns.append(f"{name}.{v.name}")
    params = {key: value for key, (v, value) in m.param_values.items()}
    return _Plan(m, order, columns, outputs, {n: c.ratio for n, c in m.comps.items()},
                 m.base_step, params)


def effective_description(desc, overrides=None, steps=None):
    """A copy of ``desc`` with the run's parameter values (typed by the FMUs'
    variable types, overrides applied) and effective step sizes."""
    plan = _plan(desc, overrides, steps)
    comps = [dataclasses.replace(c, step_size=plan.ratios[c.name] * plan.base_step)
             for c in desc.components]
    return dataclasses.replace(desc, components=comps, parameters=dict(plan.params),
                               base_step=plan.base_step)


def _same_as_package(desc, plan: _Plan, steps) -> Optional[str]:
    """None if the package's own bindings and step hints give exactly this
    run, else the reason why not."""
    from . import ssp as sspmod
    if steps:
        return "rate override (" + ", ".join(f"{k}={v:g} s" for k, v in sorted(steps.items())) + ")"
    ssd = getattr(desc, "ssd_path", None) or Path(desc.extract_dir) / sspmod.SSD_NAME
    if not Path(ssd).is_file():
        return f"no SSD at {ssd}"
    problems = [p for p in sspmod.engine_compatibility_issues(ssd)
                if "ParameterBindings" in p or "prefix" in p or "StepSizeHint" in p]
    if problems:
        return problems[0]
    base = sspmod.read_ssp(Path(ssd).parent)
    own = {k: v for k, v in base.parameters.items()}
    typed_own = {}
    for key, value in own.items():
        try:
            v = plan.master.comps[key[0]].vars[key[1]]
        except KeyError:
            continue
        from .master import _as_type
        typed_own[key] = _as_type(value, v.type, f"{key[0]}.{key[1]}")
    if typed_own != plan.params:
        diff = sorted(set(typed_own.items()) ^ set(plan.params.items()), key=str)
        (c, n), _ = diff[0]
        return f"parameter {c}.{n} differs from the package's component-level bindings"
    for c in desc.components:
        if c.step_size is None and plan.ratios[c.name] != 1:
            return f"{c.name} has no step-size hint"
    return None


def _preflight(plan: _Plan, engine: str) -> Optional[RunOutcome]:
    """Instantiate, parameterise, initialise and take one base step in our
    master first. libcosim 0.11 aborts the whole process (std::terminate
    from its thread pool) when an FMU fails during initialisation, and Ecos
    0.7.2 ignores the failure and runs on with a dead instance; both would
    turn a bad parameter into a crash or into wrong numbers. Returns a
    failed outcome without rows (as our master gives for a rejected setup),
    or None when the system starts."""
    pre = plan.master.run(plan.base_step)
    if pre.status == "ok":
        return None
    out = RunOutcome(time=np.zeros(0), data={}, status="failed",
                     reason=f"{engine} not started: {pre.reason}", columns=list(plan.columns))
    out.engine_info = {"engine": engine, "preflight": pre.reason}
    return out


def _validate_stop(stop, base_step, start=0.0) -> int:
    if not (isinstance(stop, (int, float)) and math.isfinite(stop) and stop > start):
        raise MasterError(f"stop time {stop!r} must be a finite number greater than {start!r}")
    n = int(round((stop - start) / base_step))
    if abs(n * base_step - (stop - start)) > 1e-9 * max(1.0, stop):
        raise MasterError(f"stop time {stop:g} s is not a whole number of base steps ({base_step:g} s)")
    return n


class _Recorder:
    """Rows on the base grid, chunked monitor and non-finite checks as in the master."""

    def __init__(self, columns: Sequence[str], n_ticks: int, base_step: float, start: float, monitor):
        self.columns = list(columns)
        self.rec = np.empty((n_ticks + 1, len(self.columns)))
        self.dt, self.start, self.monitor = base_step, start, monitor
        self.last, self.k0 = -1, 0

    def scan(self, k1: int):
        """Check rows k0..k1; returns (row, status, reason) to stop, else None."""
        block = self.rec[self.k0:k1 + 1]
        if not np.isfinite(block).all():
            r, c = np.argwhere(~np.isfinite(block))[0]
            row = self.k0 + int(r)
            return (max(row - 1, 0), "failed",
                    f"non-finite value in {self.columns[int(c)]} at t={self.start + row * self.dt:g} s")
        if self.monitor is not None:
            time = self.start + np.arange(k1 + 1) * self.dt
            data = {col: self.rec[:k1 + 1, i] for i, col in enumerate(self.columns)}
            hit = self.monitor(time, data, self.k0, k1)
            if hit is not None:
                row, why, *st = hit
                return (row, st[0] if st else "stopped", why)
        self.k0 = k1
        return None

    def outcome(self, status, reason, wall) -> RunOutcome:
        n = self.last + 1
        time = self.start + np.arange(n) * self.dt
        data = {col: self.rec[:n, i].copy() for i, col in enumerate(self.columns)} if n else {}
        return RunOutcome(time=time if n else np.zeros(0), data=data, status=status, reason=reason,
                          t_end=float(time[-1]) if n else self.start, wall_time_s=wall,
                          columns=list(self.columns))


#: row (mod r) at which a component with decimation r > 1 changes its
#: outputs: libcosim at the end of its step, Ecos one base step after its
#: step began (measured, tests/tfcosim/test_interop_rules.py)
OUTPUT_OFFSET = {"libcosim": 0, "ecos": 1}


def observed_rate_issues(outcome: RunOutcome, ratios: Mapping[str, int], offset: int = 0) -> List[str]:
    """Components whose recorded outputs changed at rows other than
    ``offset`` modulo their decimation ``r``: the engine did not run them at
    their step size (e.g. a step-size annotation it could not read)."""
    issues = []
    for comp, r in ratios.items():
        if r <= 1 or len(outcome.time) < 2:
            continue
        cols = [c for c in outcome.columns if c.split(".", 1)[0] == comp]
        if not cols:
            continue
        mat = np.column_stack([outcome.data[c] for c in cols])
        changed = np.flatnonzero(np.any(mat[1:] != mat[:-1], axis=1)) + 1
        bad = changed[(changed % r) != (offset % r)]
        if bad.size:
            dt = float(outcome.time[1] - outcome.time[0])
            issues.append(f"{comp}: outputs changed at {bad.size} of {changed.size} change points off its "
                          f"{r * dt:g} s grid (first at t={outcome.time[bad[0]]:g} s): the engine did not "
                          f"run it at its step size")
    return issues


def _finish(out: RunOutcome, info: Dict[str, Any], plan: "_Plan", out_dir, offset: int) -> None:
    issues = observed_rate_issues(out, plan.ratios, offset)
    info["rate_issues"] = issues
    if issues:
        out.reason = "; ".join(([out.reason] if out.reason else []) + issues)
    out.engine_info = info
    _write_info(out_dir, info)


def _write_info(out_dir, info: Dict[str, Any]) -> None:
    if out_dir is None:
        return
    from .results import write_json
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "engine.json", info)


# --------------------------------------------------------------------------
# libcosim
# --------------------------------------------------------------------------
def libcosim_system(desc, overrides=None, steps=None) -> Tuple[str, str]:
    """``("ssp" | "osp", reason)``: what ``system="auto"`` runs in libcosim."""
    plan = _plan(desc, overrides, steps)
    if overrides:
        return "osp", "parameter overrides (--set/--speed/--alpha*) reach libcosim only as InitialValues"
    why = _same_as_package(desc, plan, steps)
    if why:
        return "osp", why
    return "ssp", "the package's own component-level bindings and step hints describe the run"


def write_libcosim_config(desc, out_path, overrides=None, steps=None) -> Path:
    """Write the run as an ``OspSystemStructure.xml`` (parameters as
    InitialValues, effective step sizes) and check it against libcosim's XSD."""
    from . import ssp as sspmod
    eff = effective_description(desc, overrides, steps)
    path = sspmod.write_osp_system_structure(eff, out_path)
    try:
        errors = sspmod.validate_osp_system_structure(path)
    except sspmod.SspError:
        errors = []
    if errors:
        raise EngineError(f"{path}: generated OspSystemStructure does not validate: {errors[0]}")
    return path


def _libcosim_version() -> str:
    from libcosimpy._internal import libcosimc

    class _V(ctypes.Structure):
        _fields_ = [("major", ctypes.c_int), ("minor", ctypes.c_int), ("patch", ctypes.c_int)]
    f = libcosimc().cosim_libcosim_version
    f.restype = _V
    v = f()
    return f"{v.major}.{v.minor}.{v.patch}"


def run_libcosim(desc, overrides=None, steps=None, stop=None, out_dir=None, *,
                 system: str = "auto", ssp_path=None, monitor=None, preflight: bool = True,
                 log_level: str = "ERROR", **_ignored) -> RunOutcome:
    """Run the system in libcosim (fixed-step algorithm, multirate) from t = 0
    to ``stop`` (default: the SSD's stop time).

    ``system``: "auto", "ssp" or "osp" (module docstring). ``ssp_path``: the
    archive or folder given to libcosim in SSP mode (default
    ``desc.extract_dir``, the unpacked package). ``monitor`` as in
    :meth:`Master.run` (called every :data:`CHUNK` rows). ``preflight``:
    start the system in our master first (:func:`_preflight`; a bad
    parameter then fails cleanly instead of aborting the process). ``log_level``:
    libcosim's console log level (TRACE ... FATAL; default ERROR silences
    its per-step debug output). The outcome carries ``engine_info`` (also
    written to ``out_dir/engine.json``).
    """
    start_time = 0.0
    reason = engine_available("libcosim")
    if reason:
        raise EngineError(reason)
    from libcosimpy._internal import libcosimc
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    plan = _plan(desc, overrides, steps)
    n_ticks = _validate_stop(stop if stop is not None else desc.stop_time, plan.base_step, start_time)
    if preflight:
        failed = _preflight(plan, "libcosim")
        if failed is not None:
            return failed
    if system not in ("auto", "ssp", "osp"):
        raise EngineError(f"libcosim: unknown system form {system!r} (auto, ssp, osp)")
    why = None
    if system in ("auto", "ssp"):
        why = ("parameter overrides reach libcosim only as InitialValues" if overrides
               else _same_as_package(desc, plan, steps))
        if system == "auto":
            system = "osp" if why else "ssp"
    log_output_level(getattr(CosimLogLevel, log_level))
    from libcosimpy._internal import get_last_error_message
    if system == "ssp":
        source = Path(ssp_path) if ssp_path is not None else Path(desc.extract_dir)
        load = CosimExecution.from_ssp_file
    else:
        if out_dir is None:
            import tempfile
            out_dir = Path(tempfile.mkdtemp(prefix="tfcosim_libcosim_"))
        source = write_libcosim_config(desc, Path(out_dir) / "OspSystemStructure.xml", overrides, steps)
        load = CosimExecution.from_osp_config_file
    try:
        ex = load(str(source))
    except AssertionError:      # libcosimpy asserts on a NULL execution
        raise EngineError(f"libcosim cannot load {source}: {get_last_error_message()}") from None

    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    missing = [n for n in plan.order if n not in index]
    if missing:
        raise EngineError(f"libcosim: components {missing} not in the execution")
    last = CosimObserver.create_last_value()
    series = CosimObserver.create_time_series(4)    # row 0 (Real/Integer at step 0)
    ex.add_observer(last)
    ex.add_observer(series)
    lib = _libcosim_lib()
    getters = {"Real": (lib.cosim_observer_slave_get_real, ctypes.c_double, np.float64),
               "Integer": (lib.cosim_observer_slave_get_integer, ctypes.c_int, np.int32),
               "Boolean": (lib.cosim_observer_slave_get_boolean, ctypes.c_bool, np.bool_)}
    reads = []          # (fn, slave index, vr array, n, value pointer, values, columns)
    col = {c: i for i, c in enumerate(plan.columns)}
    from libcosimpy.CosimEnums import CosimVariableType
    vtype = {"Real": CosimVariableType.REAL, "Integer": CosimVariableType.INTEGER}
    observed = []
    for name in plan.order:
        for t in _TYPES:
            outs = plan.outputs[name][t]
            if not outs:
                continue
            fn, ct, dtype = getters[t]
            vr = (ctypes.c_uint32 * len(outs))(*[r for _, r in outs])
            vals = np.zeros(len(outs), dtype)
            cols = np.array([col[f"{name}.{o}"] for o, _ in outs], np.intp)
            reads.append((fn, index[name], vr, len(outs), vals.ctypes.data_as(ctypes.POINTER(ct)),
                          vals, cols))
            if t in vtype:
                for _, r in outs:
                    series.start_time_series(index[name], r, vtype[t])
                    observed.append((index[name], r, vtype[t]))
    lptr = ctypes.cast(last.ptr(), ctypes.c_void_p)
    rec = _Recorder(plan.columns, n_ticks, plan.base_step, start_time, monitor)
    status, why_stop = "ok", ""
    wall0 = _time.perf_counter()
    t_step = 0.0
    try:
        for n in range(n_ticks):
            s0 = _time.perf_counter()
            ok = ex.step(1)
            t_step += _time.perf_counter() - s0
            if not ok:
                status, why_stop = "failed", (f"libcosim: step to t={start_time + (n + 1) * plan.base_step:g} s "
                                              f"failed: {get_last_error_message()}")
                break
            row = rec.rec[n + 1]
            for fn, si, vr, k, ptr, vals, cols in reads:
                if fn(lptr, si, vr, k, ptr) != 0:
                    raise EngineError("libcosim: cannot read observed values")
                row[cols] = vals
            if n == 0:
                _libcosim_row0(rec, series, plan, index, col, lib)
                for si, r, vt in observed:
                    series.stop_time_series(si, r, vt)
            rec.last = n + 1
            if rec.last - rec.k0 >= CHUNK or rec.last == n_ticks:
                hit = rec.scan(rec.last)
                if hit is not None:
                    rec.last, status, why_stop = hit
                    break
    except EngineError as e:
        status, why_stop = "failed", str(e)
    finally:
        wall = _time.perf_counter() - wall0
        del ex
    steps_done = max(rec.last, 0)
    info = {"engine": "libcosim", "version": _libcosim_version(), "system": system,
            "system_reason": why or "", "source": str(source), "multirate": True,
            "rule": LIBCOSIM_RULE, "base_step_s": plan.base_step,
            "steps_s": {n: plan.ratios[n] * plan.base_step for n in plan.order},
            "ticks": steps_done, "stepping_wall_s": t_step,
            "wall_per_step_us": (t_step / steps_done * 1e6) if steps_done else None,
            "recording_wall_s": wall - t_step}
    out = rec.outcome(status, why_stop, wall)
    _finish(out, info, plan, out_dir, offset=OUTPUT_OFFSET[info["engine"]])
    return out


def _libcosim_row0(rec, series, plan, index, col, lib):
    """Row 0 (after initialisation). Real/Integer outputs: the time-series
    observer's step-0 sample (libcosimpy's own sample reader drops step 0,
    so the C function is called directly). Boolean outputs: libcosim offers
    no Boolean samples; a component with decimation > 1 has not finished a
    step after the first tick, so the last-value observer still holds its
    initial value (row 1 = row 0); a base-rate component's Boolean outputs
    at row 0 are taken from row 1 (none in this system)."""
    row0 = rec.rec[0]
    row0[:] = rec.rec[1]
    for name in plan.order:
        for t, fn, ct in (("Real", lib.cosim_observer_slave_get_real_samples, ctypes.c_double),
                          ("Integer", lib.cosim_observer_slave_get_integer_samples, ctypes.c_int)):
            for o, r in plan.outputs[name][t]:
                vals, steps, times = (ct * 2)(), (ctypes.c_int64 * 2)(), (ctypes.c_int64 * 2)()
                got = fn(ctypes.cast(series.ptr(), ctypes.c_void_p), index[name], r, 0, 2,
                         vals, steps, times)
                if got < 1 or steps[0] != 0:
                    raise EngineError(f"libcosim: no initial sample of {name}.{o}")
                row0[col[f"{name}.{o}"]] = vals[0]


def _own_cdll(path: str) -> ctypes.CDLL:
    """A second handle on an already loaded library, so that the argtypes set
    here do not clash with the ones libcosimpy/ecospy set on their own
    function objects (they re-set them per call, with fixed-size arrays)."""
    return ctypes.CDLL(path)


def _libcosim_lib():
    from libcosimpy._internal import libcosimc
    lib = _own_cdll(libcosimc()._name)
    P, u32, i64, sz = ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int64, ctypes.c_size_t
    for name, ct in (("real", ctypes.c_double), ("integer", ctypes.c_int), ("boolean", ctypes.c_bool)):
        f = getattr(lib, f"cosim_observer_slave_get_{name}")
        f.argtypes = [P, ctypes.c_int, ctypes.POINTER(u32), sz, ctypes.POINTER(ct)]
        f.restype = ctypes.c_int
    for name, ct in (("real", ctypes.c_double), ("integer", ctypes.c_int)):
        f = getattr(lib, f"cosim_observer_slave_get_{name}_samples")
        f.argtypes = [P, ctypes.c_int, u32, i64, sz, ctypes.POINTER(ct), ctypes.POINTER(i64),
                      ctypes.POINTER(i64)]
        f.restype = i64
    return lib


# --------------------------------------------------------------------------
# Ecos
# --------------------------------------------------------------------------
def _ssv_set_names(desc) -> List[str]:
    """ParameterSet names of the component-level bindings in the SSD."""
    from lxml import etree
    from . import ssp as sspmod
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
    plan = _plan(desc, overrides, steps)
    return _ecos_choice(desc, plan, overrides, steps)


def _ecos_choice(desc, plan, overrides, steps):
    if overrides:
        return "structure", "parameter overrides go into a generated parameter set"
    why = _same_as_package(desc, plan, steps)
    if why:
        return "structure", why
    names = set(_ssv_set_names(desc))
    if len(names) > 1:
        return "structure", f"component-level SSVs use several ParameterSet names {sorted(names)}"
    return "ssp", "the package's own bindings (one ParameterSet name) and step hints describe the run"


def run_ecos(desc, overrides=None, steps=None, stop=None, out_dir=None, *,
             system: str = "auto", ssp_path=None, monitor=None, fmus=None, preflight: bool = True,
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
    reason = engine_available("ecos")
    if reason:
        raise EngineError(reason)
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
    from ecospy.lib import dll

    plan = _plan(desc, overrides, steps)
    n_ticks = _validate_stop(stop if stop is not None else desc.stop_time, plan.base_step, start_time)
    if preflight:
        failed = _preflight(plan, "ecos")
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
    EcosLib.set_log_level(log_level)
    structure = None
    if system == "ssp":
        source = str(Path(ssp_path) if ssp_path is not None else Path(desc.extract_dir))
        set_name = sorted(set(_ssv_set_names(desc)) or {None}, key=str)[0]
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
    lib = _own_cdll(dll._name)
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
        for t in _TYPES:
            fn, ct = fns[t]
            for o, _ in plan.outputs[name][t]:
                buf = ct()
                reads.append((fn, f"{name}::{o}".encode(), buf, ctypes.byref(buf), col[f"{name}.{o}"]))
    handle = sim.sim
    rec = _Recorder(plan.columns, n_ticks, plan.base_step, start_time, monitor)
    status, why_stop = "ok", ""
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
        read(rec.rec[0])
        rec.last = 0
        for n in range(n_ticks):
            s0 = _time.perf_counter()
            stepf(handle, 1)
            t_step += _time.perf_counter() - s0
            read(rec.rec[n + 1])
            rec.last = n + 1
            if rec.last - rec.k0 >= CHUNK or rec.last == n_ticks:
                hit = rec.scan(rec.last)
                if hit is not None:
                    rec.last, status, why_stop = hit
                    break
        sim.terminate()
    except EngineError as e:
        status, why_stop = "failed", str(e)
    finally:
        wall = _time.perf_counter() - wall0
        sim.free()
        if structure is not None:
            structure.free()
    steps_done = max(rec.last, 0)
    info = {"engine": "ecos", "version": str(EcosLib.version()), "system": system,
            "system_reason": why, "source": source, "parameter_set": set_name,
            "fmus": {k: str(v) for k, v in (fmus or {}).items()},
            "multirate": True, "rule": ECOS_RULE, "base_step_s": plan.base_step,
            "steps_s": {n: plan.ratios[n] * plan.base_step for n in plan.order},
            "ticks": steps_done, "stepping_wall_s": t_step,
            "wall_per_step_us": (t_step / steps_done * 1e6) if steps_done else None,
            "recording_wall_s": wall - t_step}
    out = rec.outcome(status, why_stop, wall)
    _finish(out, info, plan, out_dir, offset=OUTPUT_OFFSET[info["engine"]])
    return out


# --------------------------------------------------------------------------
# A reference implementation of Ecos's transfer rule (for verification)
# --------------------------------------------------------------------------
def emulate_ecos(desc, overrides=None, steps=None, stop=None) -> RunOutcome:
    """Our own fmpy loop implementing :data:`ECOS_RULE` as measured on Ecos
    0.7.2 (``simulation.cpp``: the algorithm steps the due instances, then
    every connection is transferred and every instance's inputs are set and
    outputs read). It exists to show that the difference between Ecos and
    our master is the transfer rule and nothing else: it reproduces
    :func:`run_ecos` to rounding (tests/tfcosim/test_interop_engines.py).
    Slow and plain Python; not a production master."""
    import shutil
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    plan = _plan(desc, overrides, steps)
    m = plan.master
    dt = plan.base_step
    n_ticks = _validate_stop(stop if stop is not None else desc.stop_time, dt)
    get = {"Real": "getReal", "Integer": "getInteger", "Boolean": "getBoolean"}
    put = {"Real": "setReal", "Integer": "setInteger", "Boolean": "setBoolean"}
    inst, dirs = {}, []
    outputs = {}          # (comp, var) -> value
    inputs = {}           # comp -> {var: (type, vr, value)}
    rec = _Recorder(plan.columns, n_ticks, dt, 0.0, None)
    col = {c: i for i, c in enumerate(plan.columns)}
    wall0 = _time.perf_counter()

    def gets(name):
        f = inst[name]
        for t in _TYPES:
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
        row = rec.rec[k]
        for (name, o), v in outputs.items():
            row[col[f"{name}.{o}"]] = v
        rec.last = k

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
            record(n + 1)
        status, why = "ok", ""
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
    return rec.outcome(status, why, _time.perf_counter() - wall0)


# --------------------------------------------------------------------------
# fmpy's own SSP runner (single rate), for the interoperability matrix
# --------------------------------------------------------------------------
def run_fmpy_ssp(ssp_path, desc, stop: float, step_size: Optional[float] = None) -> RunOutcome:
    """``fmpy.ssp.simulation.simulate_ssp`` on the package, single rate.

    fmpy's runner parses the component-level ParameterBindings but never
    applies them, so the run's parameter values are passed as its
    ``parameter_set`` (system-level names). It cannot set String parameters
    (``set_value`` raises "Unsupported type: String"): a run whose values
    include a String other than the FMU's default raises
    :class:`EngineError`. Its rows are labelled with the step's *start*
    time but hold the values after the step; they are shifted here onto
    our grid (row k = values at t_k), and row 0 (which fmpy does not record)
    is left NaN."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    plan = _plan(desc, None, None)
    h = step_size or plan.base_step
    n = _validate_stop(stop, h)
    strings = {k: v for k, v in plan.params.items() if isinstance(v, str)}
    for (c, name), value in strings.items():
        default = plan.master.comps[c].vars[name].start
        if value != default:
            raise EngineError(f"fmpy simulate_ssp cannot set String parameter {c}.{name}={value!r}")
    ps = ParameterSet(name="tfcosim", parameters=[
        Parameter(name=f"{c}.{name}", value=value) for (c, name), value in plan.params.items()
        if not isinstance(value, str)])
    wall0 = _time.perf_counter()
    res = simulate_ssp(str(ssp_path), stop_time=stop, step_size=h, parameter_set=ps)
    wall = _time.perf_counter() - wall0
    rows = min(len(res), n)
    data = {}
    for col in plan.columns:
        a = np.full(n + 1, np.nan)
        a[1:rows + 1] = np.asarray(res[col][:rows], float)
        data[col] = a
    out = RunOutcome(time=np.arange(n + 1) * h, data=data, status="ok", reason="", t_end=n * h,
                     wall_time_s=wall, columns=list(plan.columns))
    out.engine_info = {"engine": "fmpy.ssp", "multirate": False, "step_size_s": h,
                       "wall_per_step_us": wall / max(rows, 1) * 1e6}
    return out


# --------------------------------------------------------------------------
# Comparison of engines with our master (python -m tfcosim.engines compare)
# --------------------------------------------------------------------------
COMPARED = ("vehicle.z", "vehicle.theta", "altitude_true")


def _altitude(desc, params, out: RunOutcome) -> np.ndarray:
    from components.seabed import load_seabed
    from .evaluate import altitude_true
    terrain = str(params.get(("sounders", "terrain"), "table3"))
    seabed = load_seabed(terrain)
    return altitude_true(seabed, out.data["vehicle.x"], out.data["vehicle.y"], out.data["vehicle.z"])


def max_differences(a: RunOutcome, b: RunOutcome, alt_a=None, alt_b=None) -> Dict[str, float]:
    """Max |a - b| of vehicle.z, vehicle.theta and altitude_true over the
    common rows (NaN rows ignored)."""
    n = min(len(a.time), len(b.time))
    out = {}
    for col in COMPARED:
        if col == "altitude_true":
            if alt_a is None or alt_b is None:
                continue
            x, y = alt_a[:n], alt_b[:n]
        else:
            x, y = a.data[col][:n], b.data[col][:n]
        d = np.abs(np.asarray(x, float) - np.asarray(y, float))
        out[col] = float(np.nanmax(d)) if np.isfinite(d).any() else float("nan")
    return out


def compare_engines(ssp_path, scenario: str = "table3", stop: Optional[float] = None,
                    engines: Sequence[str] = ("libcosim", "libcosim-osp", "ecos", "ecos-emulation",
                                              "fmpy-ssp"),
                    fmi3_dir=None) -> Dict[str, Any]:
    """Run our master (both couplings) and each engine on one scenario and
    return the max differences and wall times (the numbers of
    docs/interoperability.md)."""
    import tempfile
    import shutil
    from . import ssp as sspmod
    from .run import SCENARIOS

    sets = SCENARIOS[scenario]
    sets = None if sets is None else ([sets] if isinstance(sets, str) else list(sets))
    tmp = Path(tempfile.mkdtemp(prefix="tfcosim_compare_"))
    try:
        desc = sspmod.read_ssp(ssp_path, sets, extract_dir=tmp / "ssp")
        if stop is None:
            stop = {"table3": 566.0, "profile2d": 600.0}.get(scenario, desc.stop_time)
        params = dict(desc.parameters)
        runs: Dict[str, RunOutcome] = {}
        alts: Dict[str, np.ndarray] = {}
        result: Dict[str, Any] = {"scenario": scenario, "stop_time_s": stop, "runs": {}, "differences": {}}
        for coupling in ("gauss-seidel", "jacobi"):
            o = Master(desc, coupling=coupling).run(stop)
            runs[f"master-{coupling}"] = o
        single = {c.name: desc.base_step for c in desc.components}
        runs["master-jacobi-single-rate"] = Master(desc, coupling="jacobi", step_sizes=single).run(stop)
        for e in engines:
            try:
                if e == "libcosim":
                    o = run_libcosim(desc, None, None, stop, out_dir=tmp / e)
                elif e == "libcosim-osp":
                    o = run_libcosim(desc, None, None, stop, out_dir=tmp / e, system="osp")
                elif e == "ecos":
                    o = run_ecos(desc, None, None, stop, out_dir=tmp / e)
                elif e == "ecos-structure":
                    o = run_ecos(desc, None, None, stop, out_dir=tmp / e, system="structure")
                elif e == "ecos-emulation":
                    o = emulate_ecos(desc, None, None, stop)
                elif e == "ecos-fmi3":
                    fmus = {c.name: Path(fmi3_dir) / f"{c.model_name}.fmu" for c in desc.components}
                    o = run_ecos(desc, None, None, stop, out_dir=tmp / e, fmus=fmus)
                elif e == "fmpy-ssp":
                    o = run_fmpy_ssp(ssp_path, desc, stop)
                else:
                    raise EngineError(f"unknown engine {e!r}")
            except EngineError as exc:
                result["runs"][e] = {"status": "cannot run", "reason": str(exc)}
                continue
            runs[e] = o
        for name, o in runs.items():
            alts[name] = _altitude(desc, params, o) if len(o.time) else np.zeros(0)
            info = getattr(o, "engine_info", {})
            result["runs"][name] = {
                "status": o.status, "reason": o.reason, "rows": int(len(o.time)),
                "wall_time_s": round(o.wall_time_s, 3),
                "wall_per_step_us": info.get("wall_per_step_us",
                                             o.wall_time_s / max(len(o.time) - 1, 1) * 1e6),
                "system": info.get("system"), "rate_issues": info.get("rate_issues", [])}
            ok = np.isfinite(alts[name])
            if ok.any():
                from .evaluate import summarize
                goal = (float(params.get(("controller", "x_goal"), 400.0)),
                        float(params.get(("controller", "y_goal"), 400.0)))
                summ = summarize(o.time[ok], alts[name][ok], float(params.get(("extractor", "h_d"), 10.0)),
                                 o.data["vehicle.x"][ok], o.data["vehicle.y"][ok], goal)
                result["runs"][name]["summary"] = {k: summ.get(k) for k in (
                    "max_abs_altitude_error_m", "rms_altitude_error_m", "min_clearance_m", "settle_time_s")}
        refs = {"libcosim": ["master-jacobi", "master-gauss-seidel"],
                "libcosim-osp": ["master-jacobi", "libcosim"],
                "ecos": ["ecos-emulation", "master-jacobi", "master-gauss-seidel"],
                "ecos-structure": ["ecos"], "ecos-fmi3": ["ecos", "ecos-structure"],
                "ecos-emulation": ["master-jacobi"],
                "fmpy-ssp": ["master-jacobi-single-rate", "master-gauss-seidel"],
                "master-jacobi": ["master-gauss-seidel"]}
        for name, against in refs.items():
            for ref in against:
                if name in runs and ref in runs:
                    result["differences"][f"{name} vs {ref}"] = max_differences(
                        runs[name], runs[ref], alts[name], alts[ref])
        return result
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m tfcosim.engines compare [--ssp P] [--scenario S] [--stop T]
    [--engines a,b] [--fmi3-dir D] [--json FILE]``"""
    import argparse
    ap = argparse.ArgumentParser(prog="python -m tfcosim.engines")
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("compare", help="run our master and third-party engines, print max differences")
    c.add_argument("--ssp", default="build/terrain_following.ssp")
    c.add_argument("--scenario", default="table3")
    c.add_argument("--stop", type=float, default=None)
    c.add_argument("--engines", default="libcosim,libcosim-osp,ecos,ecos-emulation,fmpy-ssp")
    c.add_argument("--fmi3-dir", default=None, help="folder of FMI 3 builds (python -m tfcosim.fmi3 DIR)")
    c.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    res = compare_engines(args.ssp, args.scenario, args.stop, args.engines.split(","), args.fmi3_dir)
    print(f"scenario {res['scenario']}, {res['stop_time_s']:g} s")
    for name, r in res["runs"].items():
        print(f"  {name:28s} {r.get('status'):10s} rows {r.get('rows', '-')!s:>6} "
              f"{(r.get('wall_per_step_us') or float('nan')):8.1f} us/step  {r.get('system') or ''} "
              f"{r.get('reason', '')}")
    for name, r in res["runs"].items():
        if r.get("summary"):
            print(f"  {name:28s} " + "  ".join(f"{k} {v:.3f}" for k, v in r["summary"].items()
                                               if isinstance(v, (int, float))))
    for pair, d in res["differences"].items():
        print(f"  {pair:50s} " + "  ".join(f"{k} {v:.3g}" for k, v in d.items()))
    if args.json:
        from .results import write_json
        write_json(Path(args.json), res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
