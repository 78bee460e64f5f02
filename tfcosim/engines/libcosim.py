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
from pathlib import Path
from typing import Optional, Tuple

import numpy as np

from ..cosim.master import RunOutcome
from .base import LIBCOSIM_RULE, TYPES, Engine, EngineError, own_cdll
from .external import ExternalSimulation, drive
from .plan import make_plan, prepare_external, same_as_package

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
    if system not in ("auto", "ssp", "osp"):
        raise EngineError(f"libcosim: unknown system form {system!r} (auto, ssp, osp)")
    why = None
    if system in ("auto", "ssp"):
        why = ("parameter overrides reach libcosim only as InitialValues" if overrides
               else same_as_package(desc, plan, steps))
        if system == "auto":
            system = "osp" if why else "ssp"
    if system == "ssp":
        source = Path(ssp_path) if ssp_path is not None else Path(desc.extract_dir)
    else:
        if out_dir is None:
            import tempfile
            out_dir = Path(tempfile.mkdtemp(prefix="tfcosim_libcosim_"))
        source = write_libcosim_config(desc, Path(out_dir) / "OspSystemStructure.xml", overrides, steps)
    sim = _LibcosimSimulation(plan, system, why or "", source, log_level, start_time)
    return drive(sim, plan, n_ticks, start_time, monitor, sink, out_dir)


class _LibcosimSimulation(ExternalSimulation):
    """A loaded libcosim execution with a last-value observer (the rows) and
    a time-series observer of the first step (row 0)."""

    name, rule = "libcosim", LIBCOSIM_RULE

    def __init__(self, plan, system: str, why: str, source: Path, log_level: str, start_time: float):
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy._internal import get_last_error_message
        self.plan, self.system, self.system_reason, self.source = plan, system, why, str(source)
        self.start_time, self._error = start_time, get_last_error_message
        log_output_level(getattr(CosimLogLevel, log_level))
        load = CosimExecution.from_ssp_file if system == "ssp" else CosimExecution.from_osp_config_file
        try:
            self.ex = load(str(source))
        except AssertionError:      # libcosimpy asserts on a NULL execution
            raise EngineError(f"libcosim cannot load {source}: {get_last_error_message()}") from None
        self.index = {s.name.decode(): s.index for s in self.ex.slave_infos()}
        missing = [n for n in plan.order if n not in self.index]
        if missing:
            raise EngineError(f"libcosim: components {missing} not in the execution")
        self.last = CosimObserver.create_last_value()
        self.series = CosimObserver.create_time_series(4)    # row 0 (Real/Integer at step 0)
        self.ex.add_observer(self.last)
        self.ex.add_observer(self.series)
        self.lib = _libcosim_lib()
        self.col = {c: i for i, c in enumerate(plan.columns)}
        self._prepare_reads()
        self.lptr = ctypes.cast(self.last.ptr(), ctypes.c_void_p)

    def _prepare_reads(self) -> None:
        """One prepared call per component and type: (fn, slave, vrs, n, pointer, values, columns)."""
        from libcosimpy.CosimEnums import CosimVariableType
        lib, plan = self.lib, self.plan
        getters = {"Real": (lib.cosim_observer_slave_get_real, ctypes.c_double, np.float64),
                   "Integer": (lib.cosim_observer_slave_get_integer, ctypes.c_int, np.int32),
                   "Boolean": (lib.cosim_observer_slave_get_boolean, ctypes.c_bool, np.bool_)}
        vtype = {"Real": CosimVariableType.REAL, "Integer": CosimVariableType.INTEGER}
        self.reads, self.observed = [], []
        for name in plan.order:
            for t in TYPES:
                outs = plan.outputs[name][t]
                if not outs:
                    continue
                fn, ct, dtype = getters[t]
                vr = (ctypes.c_uint32 * len(outs))(*[r for _, r in outs])
                vals = np.zeros(len(outs), dtype)
                cols = np.array([self.col[f"{name}.{o}"] for o, _ in outs], np.intp)
                self.reads.append((fn, self.index[name], vr, len(outs),
                                   vals.ctypes.data_as(ctypes.POINTER(ct)), vals, cols))
                if t in vtype:
                    for _, r in outs:
                        self.series.start_time_series(self.index[name], r, vtype[t])
                        self.observed.append((self.index[name], r, vtype[t]))

    def step(self, n: int) -> Optional[str]:
        if self.ex.step(1):
            return None
        return (f"libcosim: step to t={self.start_time + (n + 1) * self.plan.base_step:g} s "
                f"failed: {self._error()}")

    def read(self, row) -> None:
        for fn, si, vr, k, ptr, vals, cols in self.reads:
            if fn(self.lptr, si, vr, k, ptr) != 0:
                raise EngineError("libcosim: cannot read observed values")
            row[cols] = vals

    def after_first_step(self, rec) -> None:
        _libcosim_row0(rec, self.series, self.plan, self.index, self.col, self.lib)
        for si, r, vt in self.observed:
            self.series.stop_time_series(si, r, vt)

    def close(self) -> None:
        del self.ex

    def version(self) -> str:
        return _libcosim_version()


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
