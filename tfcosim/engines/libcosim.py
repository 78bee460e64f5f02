"""libcosim (libcosimpy) as an engine: our system run by libcosim's
fixed-step algorithm, multirate, with our recording.

What libcosim is given (``system``): ``"ssp"``, the SSP itself
(``CosimExecution.from_ssp_file``; libcosim applies only the
component-level parameter bindings and the ``osp:StepSizeHint``
annotations, so this expresses the run exactly only without alternative
parameter sets, overrides or rate overrides), or ``"osp"``, an
``OspSystemStructure.xml`` written from the same SSD with every parameter
value of the run as ``InitialValues`` and every component's effective step
(``out_dir/OspSystemStructure.xml``). ``"auto"`` takes the SSP when it
expresses the run exactly.

Transfer rule (libcosim 0.11 ``fixed_step_algorithm.cpp``, measured with
mock FMUs in tests/tfcosim/test_interop_rules.py): in tick n a component
with decimation r is stepped when ``n % r == 0`` as ``doStep(t_n, r*dt)``
on the inputs transferred so far; after the tick, a connection from a
component with decimation ra to one with rb is transferred when
``(n + 1) % lcm(ra, rb) == 0``. Our ``--coupling jacobi`` reproduces this
bit for bit.
"""
from __future__ import annotations

import ctypes
import signal
import time as _time
from pathlib import Path
from typing import Tuple

from ..master import RunOutcome

import numpy as np

from .base import LIBCOSIM_RULE, TYPES, Engine, EngineError, interrupt_reason, own_cdll
from .plan import make_plan, prepare_external, same_as_package
from .recorder import OUTPUT_OFFSET, RateCheck, Recorder, finish

__all__ = ["LibcosimEngine", "libcosim_system", "write_libcosim_config", "run_libcosim"]


def libcosim_system(desc, overrides=None, steps=None) -> Tuple[str, str]:
    """``("ssp" | "osp", reason)``: what ``system="auto"`` runs in libcosim."""
    plan = make_plan(desc, overrides, steps)
    if overrides:
        return "osp", "parameter overrides (--set/--speed/--alpha*) reach libcosim only as InitialValues"
    why = same_as_package(desc, plan, steps)
    if why:
        return "osp", why
    return "ssp", "the package's own component-level bindings and step hints describe the run"


def write_libcosim_config(desc, out_path, overrides=None, steps=None) -> Path:
    """Write the run as an ``OspSystemStructure.xml`` (parameters as
    InitialValues, effective step sizes) and check it against libcosim's XSD."""
    from .. import ssp as sspmod
    from .plan import effective_description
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
                 system: str = "auto", ssp_path=None, monitor=None, sink=None, preflight: bool = True,
                 log_level: str = "ERROR", **_ignored) -> RunOutcome:
    """Run the system in libcosim (fixed-step algorithm, multirate) from t = 0
    to ``stop`` (default: the SSD's stop time).

    ``system``: "auto", "ssp" or "osp" (module docstring). ``ssp_path``: the
    archive or folder given to libcosim in SSP mode (default
    ``desc.extract_dir``, the unpacked package). ``monitor`` as in
    :meth:`Master.run` (called every :data:`CHUNK` rows). ``preflight``:
    start the system in our master first (:func:`preflight`; a bad
    parameter then fails cleanly instead of aborting the process). ``log_level``:
    libcosim's console log level (TRACE ... FATAL; default ERROR silences
    its per-step debug output). The outcome carries ``engine_info`` (also
    written to ``out_dir/engine.json``).
    """
    start_time = 0.0
    plan, n_ticks, failed = prepare_external("libcosim", desc, overrides, steps, stop, sink, preflight, start_time)
    if failed is not None:
        return failed
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    if system not in ("auto", "ssp", "osp"):
        raise EngineError(f"libcosim: unknown system form {system!r} (auto, ssp, osp)")
    why = None
    if system in ("auto", "ssp"):
        why = ("parameter overrides reach libcosim only as InitialValues" if overrides
               else same_as_package(desc, plan, steps))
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
        for t in TYPES:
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
    rate = RateCheck(plan.columns, plan.ratios, OUTPUT_OFFSET["libcosim"])
    rec = Recorder(plan.columns, n_ticks, plan.base_step, start_time, monitor, sink, rate)
    status, why_stop, signum = "ok", "", None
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
            row = rec.row(n + 1)
            for fn, si, vr, k, ptr, vals, cols in reads:
                if fn(lptr, si, vr, k, ptr) != 0:
                    raise EngineError("libcosim: cannot read observed values")
                row[cols] = vals
            if n == 0:
                _libcosim_row0(rec, series, plan, index, col, lib)
                for si, r, vt in observed:
                    series.stop_time_series(si, r, vt)
            hit = rec.tick(n + 1)
            if hit is not None:
                status, why_stop = hit
                break
    except EngineError as e:
        status, why_stop = "failed", str(e)
    except KeyboardInterrupt as e:   # Ctrl-C, or SIGTERM/SIGHUP raised as one: keep the rows so far
        signum = getattr(e, "signum", None) or signal.SIGINT
        status, why_stop = "interrupted", interrupt_reason(signum, start_time + max(rec.last, 0) * plan.base_step)
    finally:
        wall = _time.perf_counter() - wall0
        del ex
    rec.flush()
    steps_done = max(rec.last, 0)
    info = {"engine": "libcosim", "version": _libcosim_version(), "system": system,
            "system_reason": why or "", "source": str(source), "multirate": True,
            "rule": LIBCOSIM_RULE, "base_step_s": plan.base_step,
            "steps_s": {n: plan.ratios[n] * plan.base_step for n in plan.order},
            "ticks": steps_done, "stepping_wall_s": t_step,
            "wall_per_step_us": (t_step / steps_done * 1e6) if steps_done else None,
            "recording_wall_s": wall - t_step}
    out = rec.outcome(status, why_stop, wall, signum)
    finish(out, info, rate.issues(), out_dir)
    return out


def _libcosim_row0(rec, series, plan, index, col, lib):
    """Row 0 (after initialisation). Real/Integer outputs: the time-series
    observer's step-0 sample (libcosimpy's own sample reader drops step 0,
    so the C function is called directly). Boolean outputs: libcosim offers
    no Boolean samples; a component with decimation > 1 has not finished a
    step after the first tick, so the last-value observer still holds its
    initial value (row 1 = row 0); a base-rate component's Boolean outputs
    at row 0 are taken from row 1 (none in this system)."""
    row0 = rec.row(0)
    row0[:] = rec.row(1)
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


def _libcosim_lib():
    from libcosimpy._internal import libcosimc
    lib = own_cdll(libcosimc()._name)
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




class LibcosimEngine(Engine):
    """``--engine libcosim``: libcosim's fixed-step algorithm (its own
    transfer rule whatever ``--coupling`` says; recorded in ``engine_info``)."""

    name = "libcosim"
    description = "libcosim 0.11 (libcosimpy), fixed-step multirate, libcosim's transfer rule"

    def run(self, desc, overrides=None, steps=None, stop=None, *, coupling="gauss-seidel", monitor=None,
            sink=None, progress=False, out_dir=None, **kw):
        return run_libcosim(desc, overrides, steps, stop, out_dir=out_dir, monitor=monitor, sink=sink, **kw)
