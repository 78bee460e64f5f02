"""The gauss-seidel tick loop of the FMU master in C.

:class:`~tfcosim.cosim.algorithms.GaussSeidel` prepares every call of a tick as a
zero-argument ctypes call over prebuilt arguments (``tfcosim/cosim/exchange.py``);
its Python ``step(n)`` then costs one ctypes call per FMI call plus the
loop's own bytecode, ~13 us per tick with trivial FMUs. :class:`CompiledTicks`
hands the same calls -- the FMUs' own function pointers, the same value
references and value buffers, the same order -- to a small C loop
(``tfcosim/cosim/data/tick_kernel.c``) that runs a whole chunk of ticks and stages
the recorded rows, and returns to Python once per chunk (every
:data:`~tfcosim.cosim.observers.CHUNK` ticks, where the master checks signals,
monitors and progress anyway). The numbers are those of the Python loop, bit
for bit: same calls, same arguments, the step times computed with the same
double operations (compiled without fused multiply-add).

A call that fails stops the C loop at that tick; :meth:`CompiledTicks.run`
then raises what the Python loop raises (``FmuCallError`` with the FMU's
message, or ``TerminateRequest``), the rows of the ticks before it staged.

The library is compiled with the system C compiler (``$CC``, else ``cc``) on
first use into the build cache (``<cache>/tickloop/<digest>/``, per content
of the source and flags; written atomically, so parallel processes share
it). Without a compiler, with String values exchanged, or with
``TFCOSIM_PYTHON_TICKS=1`` the master runs its Python loop (same results).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
import tempfile
from pathlib import Path
from typing import List, Optional, Sequence

import numpy as np

from ..util.ccompiler import compiler, compiler_name

__all__ = ["ENV_PYTHON_TICKS", "SOURCE", "unavailable", "library", "CompiledTicks", "NotCompilable"]

#: set to 1 to run the Python tick loop (comparisons, tests)
ENV_PYTHON_TICKS = "TFCOSIM_PYTHON_TICKS"
SOURCE = Path(__file__).resolve().parent / "data" / "tick_kernel.c"
#: no contraction: t0 + (n1 - r) * dt as two roundings, as in Python
_CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-ffp-contract=off", "-g0", "-s")
_VERSION = 1


class NotCompilable(Exception):
    """This run's calls cannot go through the C loop (e.g. String values)."""


class _Call(ctypes.Structure):
    _fields_ = [("fn", ctypes.c_void_p), ("vr", ctypes.c_void_p), ("n", ctypes.c_size_t),
                ("values", ctypes.c_void_p)]


class _Gather(ctypes.Structure):
    _fields_ = [("src", ctypes.c_void_p), ("idx", ctypes.c_void_p), ("n", ctypes.c_size_t),
                ("dst", ctypes.c_void_p), ("size", ctypes.c_size_t)]


class _Plan(ctypes.Structure):
    _fields_ = [("component", ctypes.c_void_p), ("do_step", ctypes.c_void_p), ("ratio", ctypes.c_int32),
                ("n_gathers", ctypes.c_int32), ("n_sets", ctypes.c_int32), ("n_gets", ctypes.c_int32),
                ("h", ctypes.c_double), ("gathers", ctypes.POINTER(_Gather)), ("sets", ctypes.POINTER(_Call)),
                ("gets", ctypes.POINTER(_Call))]


class _Stage(ctypes.Structure):
    _fields_ = [("src", ctypes.c_void_p), ("rows", ctypes.c_void_p), ("row_bytes", ctypes.c_size_t)]


class _Feed(ctypes.Structure):
    _fields_ = [("dst", ctypes.c_void_p), ("table", ctypes.c_void_p), ("row_bytes", ctypes.c_size_t)]


class _Loop(ctypes.Structure):
    _fields_ = [("version", ctypes.c_int32), ("period", ctypes.c_int32), ("t0", ctypes.c_double),
                ("dt", ctypes.c_double), ("cycle_start", ctypes.POINTER(ctypes.c_int32)),
                ("cycle_plan", ctypes.POINTER(ctypes.c_int32)), ("plans", ctypes.POINTER(_Plan)),
                ("n_stages", ctypes.c_int32), ("n_feeds", ctypes.c_int32),
                ("stages", ctypes.POINTER(_Stage)), ("feeds", ctypes.POINTER(_Feed)),
                ("fail_tick", ctypes.c_int64), ("fail_plan", ctypes.c_int32), ("fail_what", ctypes.c_int32),
                ("fail_status", ctypes.c_int32), ("fail_index", ctypes.c_int32), ("fail_t", ctypes.c_double)]


def _digest() -> str:
    h = hashlib.sha256(SOURCE.read_bytes())
    h.update(repr((_CFLAGS, compiler_name())).encode())
    return h.hexdigest()[:16]


def unavailable() -> Optional[str]:
    """None when the C loop can be used, else why not (one phrase)."""
    if os.environ.get(ENV_PYTHON_TICKS, "") == "1":
        return f"{ENV_PYTHON_TICKS}=1"
    if compiler() is None:
        return f"no C compiler ({compiler_name()} not found)"
    return None


def _compile(dest: Path) -> None:
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tick_kernel-", suffix=".so", dir=dest.parent)
    os.close(fd)
    try:
        cmd = [*compiler(), *_CFLAGS, "-o", tmp, str(SOURCE)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"compiling the C tick loop failed ({' '.join(cmd)}): "
                               f"{(r.stderr or r.stdout).strip().splitlines()[-1:]}")
        os.replace(tmp, dest)          # atomic: a parallel process sees the whole file or none
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _load(path: str) -> ctypes.CDLL:
    lib = ctypes.CDLL(path)
    lib.tk_version.restype = ctypes.c_int
    lib.tk_run.restype, lib.tk_run.argtypes = ctypes.c_int64, [ctypes.POINTER(_Loop), ctypes.c_int64,
                                                               ctypes.c_int64]
    if lib.tk_version() != _VERSION:
        raise RuntimeError(f"{path}: tick loop version {lib.tk_version()}, expected {_VERSION}")
    return lib


#: the loaded library; False once compiling or loading it failed in this process
_LIBRARY: "ctypes.CDLL | bool | None" = None


def library() -> Optional[ctypes.CDLL]:
    """The compiled loop (compiled on first use, then kept for the process), or
    None (see :func:`unavailable`; a failed compilation also gives None, and is
    not tried again in this process: the Python loop then runs)."""
    global _LIBRARY
    if os.environ.get(ENV_PYTHON_TICKS, "") == "1":
        return None
    if _LIBRARY is None:
        _LIBRARY = False
        if unavailable() is None:
            from ..util.cache import cache_dir
            path = cache_dir() / "tickloop" / _digest() / "tick_kernel.so"
            try:
                if not path.is_file():
                    _compile(path)
                else:
                    os.utime(path.parent)      # last use (the cache's prune keeps recent entries)
                _LIBRARY = _load(str(path))
            except (OSError, RuntimeError):
                pass
    return _LIBRARY or None


def _address(obj) -> int:
    return ctypes.cast(obj, ctypes.c_void_p).value or 0


def _array(struct, items: List) -> ctypes.Array:
    return (struct * max(1, len(items)))(*items)


class CompiledTicks:
    """The C loop over one run's prepared plans (see the module docstring).

    ``cycle``: per phase, the plans due (:class:`~tfcosim.cosim.algorithms.Plan`);
    ``stage``: the recorder's ``(rows, value array)`` pairs; ``feed``: the
    input-table ``(Y, a, b, values)`` written before each tick. Raises
    :class:`NotCompilable` when a call is not a plain ctypes call of an FMU
    function (String values)."""

    def __init__(self, lib: ctypes.CDLL, cycle: Sequence[Sequence], t0: float, dt: float,
                 stage: Sequence, feed: Sequence):
        self._run = lib.tk_run
        #: what the prepared calls were made from (:meth:`reuse` compares it)
        self.cycle_key = tuple(tuple(id(p) for p in due) for due in cycle)
        plans: List = []
        for due in cycle:
            for p in due:
                if p not in plans:
                    plans.append(p)
        self.plans = plans
        keep: List = []                  # every buffer the C structs point into
        cplans = []
        for p in plans:
            gathers = []
            for g in p.gathers:
                Y, idx, buf = getattr(g, "c_gather", (None, None, None))
                if Y is None or Y.dtype == object or not (Y.flags.c_contiguous and buf.flags.c_contiguous):
                    raise NotCompilable(f"{p.name}: an input gather the C loop cannot make")
                idx = np.ascontiguousarray(idx, dtype=np.intp)
                keep += [Y, idx, buf]
                gathers.append(_Gather(Y.ctypes.data, idx.ctypes.data, len(idx), buf.ctypes.data, Y.itemsize))
            sets, gets = [self._call(p, c, keep) for c in p.sets], [self._call(p, c, keep) for c in p.gets]
            ga, sa, gea = _array(_Gather, gathers), _array(_Call, sets), _array(_Call, gets)
            keep += [ga, sa, gea]
            fn = getattr(p.do_step, "c_function", None)
            if not fn:
                raise NotCompilable(f"{p.name}: fmi2DoStep is not a plain C call")
            cplans.append(_Plan(p.do_step.args[0].value, fn, p.ratio, len(gathers), len(sets), len(gets),
                                p.h_arg.value, ga, sa, gea))
        index = {id(p): i for i, p in enumerate(plans)}
        starts, order = [0], []
        for due in cycle:
            order += [index[id(p)] for p in due]
            starts.append(len(order))
        self._plan_arrays = (_array(_Plan, cplans), (ctypes.c_int32 * len(starts))(*starts),
                             _array(ctypes.c_int32, order))
        self._keep = keep
        self._period = len(cycle)
        self._bind_run(t0, dt, stage, feed)

    def reuse(self, cycle: Sequence[Sequence], t0: float, dt: float, stage: Sequence,
              feed: Sequence) -> bool:
        """Run again over the same prepared calls (the same plans: instances kept
        between runs) with this run's staging rows, input table and times;
        False if ``cycle`` is not what these calls were made from."""
        if tuple(tuple(id(p) for p in due) for due in cycle) != self.cycle_key:
            return False
        self._bind_run(t0, dt, stage, feed)
        return True

    def _bind_run(self, t0: float, dt: float, stage: Sequence, feed: Sequence) -> None:
        keep: List = []
        stages = []
        for rows, Y in stage:
            if Y.dtype == object or not (Y.flags.c_contiguous and rows.flags.c_contiguous):
                raise NotCompilable("String outputs are recorded")
            keep += [rows, Y]
            stages.append(_Stage(Y.ctypes.data, rows.ctypes.data, Y.nbytes))
        feeds = []
        for Y, a, b, V in feed:
            if Y.dtype == object:
                raise NotCompilable("String input-table columns")
            V = np.ascontiguousarray(V, dtype=Y.dtype)
            keep += [Y, V]
            feeds.append(_Feed(Y.ctypes.data + a * Y.itemsize, V.ctypes.data, (b - a) * Y.itemsize))
        pa, sa, oa = self._plan_arrays
        sta, fa = _array(_Stage, stages), _array(_Feed, feeds)
        self._run_keep = (keep, sta, fa)
        self.loop = _Loop(_VERSION, self._period, t0, dt, sa, oa, pa, len(stages), len(feeds), sta, fa)
        self._loop_ref = ctypes.byref(self.loop)

    @staticmethod
    def _call(p, call, keep) -> _Call:
        fn = getattr(call, "c_function", None)
        if not fn:
            raise NotCompilable(f"{p.name}: a get or set that is not a plain C call (String values)")
        handle, vr, n, values = call.args
        keep.append(call)
        return _Call(fn, _address(vr), n.value, _address(values))

    def run(self, k0: int, k1: int) -> int:
        """Ticks ``k0 .. k1 - 1`` (staging row ``n - k0``); returns ``k1``, or
        raises the failed call's error (``self.at`` is then its tick)."""
        self.at = k0
        n = self._run(self._loop_ref, k0, k1)
        self.at = n
        if n < k1:
            self._raise(n)
        return n

    def _raise(self, n: int) -> None:
        L = self.loop
        p = self.plans[L.fail_plan]
        t, st = L.fail_t, L.fail_status
        if L.fail_what == 1:
            p.fail(p.ports.set_labels[L.fail_index], st, t)
        elif L.fail_what == 2:
            p.fail("fmi2DoStep", st, t)
        else:
            p.fail(p.ports.get_labels[L.fail_index], st, t + p.h)
        raise RuntimeError(f"tick {n}: {p.name} failed with status {st}")  # pragma: no cover - fail raises
