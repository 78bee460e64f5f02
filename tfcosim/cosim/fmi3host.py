"""FMI 3.0 co-simulation FMUs in the master, beside FMI 2.0 ones.

The master's value arrays stay as they are (:mod:`tfcosim.cosim.exchange`):
Float64 and Float32 values travel in the Real array; Int8 to Int32, UInt8,
UInt16 and Enumeration (FMI 3: ``fmi3GetInt64``) in the Int array (32-bit);
Int64, UInt32 and UInt64 in the Real array (exact up to 2^53); Booleans
(C ``bool``, one byte) in the Int array; Strings as bytes. Each FMI 3 get
and set goes through a small buffer of the variable type's own width
(prepared once, copied with :func:`numpy.copyto`, nothing allocated per
step). The calls are Python closures over ctypes functions, so a system
with an FMI 3 component steps in the Python tick loop, not the C one.

A step is ``fmi3DoStep`` without event mode and without early return; its
``terminateSimulation`` output is the FMU's terminate request (with
``lastSuccessfulTime``), which :meth:`tfcosim.cosim.master.Master._check` turns
into a :class:`~tfcosim.errors.TerminateRequest` as for FMI 2. Array
variables, Binary and Clock ports cannot be connected (a Binary output is
not recorded, with a warning).
"""
from __future__ import annotations

import ctypes
from typing import Dict, List, Tuple

import numpy as np

from .exchange import ARRAY, TYPES, Ports, _gather, _then
from .values import OK_OR_WARNING, STORE

__all__ = ["CTYPES", "is_fmi3", "instantiate", "enter_initialization", "exit_initialization", "set_value", "bind",
           "do_step_call", "StepFlags"]

#: FMI 3 type -> (ctypes element, fmi3Get/Set suffix)
CTYPES = {"Float64": (ctypes.c_double, "Float64"), "Float32": (ctypes.c_float, "Float32"),
          "Int8": (ctypes.c_int8, "Int8"), "UInt8": (ctypes.c_uint8, "UInt8"),
          "Int16": (ctypes.c_int16, "Int16"), "UInt16": (ctypes.c_uint16, "UInt16"),
          "Int32": (ctypes.c_int32, "Int32"), "UInt32": (ctypes.c_uint32, "UInt32"),
          "Int64": (ctypes.c_int64, "Int64"), "UInt64": (ctypes.c_uint64, "UInt64"),
          "Enumeration": (ctypes.c_int64, "Int64"), "Boolean": (ctypes.c_bool, "Boolean")}
_NP = {ctypes.c_double: np.float64, ctypes.c_float: np.float32, ctypes.c_int8: np.int8,
       ctypes.c_uint8: np.uint8, ctypes.c_int16: np.int16, ctypes.c_uint16: np.uint16,
       ctypes.c_int32: np.int32, ctypes.c_uint32: np.uint32, ctypes.c_int64: np.int64,
       ctypes.c_uint64: np.uint64, ctypes.c_bool: np.bool_}
_U32 = ctypes.POINTER(ctypes.c_uint32)


def is_fmi3(md) -> bool:
    return str(md.fmiVersion).startswith("3.")


def instantiate(c, unzip: str, name: str, log: List[str], records: List[Tuple[str, int, str]], callbacks):
    """The instance of component ``c``: fmpy's ``FMU2Slave`` (with the FMI 2
    ``callbacks``), ``FMU3Slave``, or a model-exchange instance
    (:mod:`tfcosim.cosim.mehost`). FMI 3's logger records the messages under
    the instance name (its callback has none)."""
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    def logger(env, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        log.append(f"[{name}] {text}")
        records.append((name, int(status), text))

    if c.model_exchange:
        from .mehost import instantiate as instantiate_me
        c.me = None
        return instantiate_me(c, unzip, name, callbacks, logger)
    cls = FMU3Slave if c.fmi3 else FMU2Slave
    fmu = cls(guid=c.md.guid, unzipDirectory=unzip, modelIdentifier=c.md.coSimulation.modelIdentifier,
              instanceName=name)
    if c.fmi3:
        fmu.instantiate(loggingOn=True, logMessage=logger)
    else:
        fmu.instantiate(callbacks=callbacks, loggingOn=True)
    return fmu


def enter_initialization(c, start_time: float, stop_time: float) -> None:
    """``enterInitializationMode`` (FMI 2, after ``setupExperiment``) or
    ``enterInitializationMode(startTime, stopTime)`` (FMI 3); remembers the
    experiment for a model-exchange component."""
    c.experiment = (start_time, stop_time)
    if c.fmi3:
        c.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)
    else:
        c.fmu.enterInitializationMode()


def exit_initialization(c) -> None:
    """``exitInitializationMode``; for a model-exchange component then its
    event iteration, continuous-time mode and solver."""
    c.fmu.exitInitializationMode()
    if c.model_exchange:
        from .mehost import after_initialization
        after_initialization(c, *c.experiment)


def set_value(c, v, value) -> None:
    """Set one variable of ``c`` before initialisation (parameters, start values)."""
    fmu, vr = c.fmu, [v.valueReference]
    if not c.fmi3:
        {"Real": fmu.setReal, "Integer": fmu.setInteger, "Enumeration": fmu.setInteger,
         "Boolean": fmu.setBoolean, "String": fmu.setString}[v.type](vr, [value])
        return
    if v.type == "String":
        fmu.setString(vr, [value])
    elif v.type == "Enumeration":
        fmu.setInt64(vr, [int(value)])
    else:
        getattr(fmu, f"set{CTYPES[v.type][1]}")(vr, [value])


class StepFlags:
    """The out-arguments of the last ``fmi3DoStep``."""

    def __init__(self):
        self.event, self.terminate_arg, self.early = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool()
        self.last_arg = ctypes.c_double(float("nan"))

    @property
    def terminate(self) -> bool:
        return bool(self.terminate_arg.value)

    @property
    def last(self) -> float:
        return self.last_arg.value


def do_step_call(c, t_arg: ctypes.c_double, h_arg: ctypes.c_double):
    """``fmi3DoStep`` from ``t_arg`` over ``h_arg`` as a zero-argument call
    returning the status; a terminate request (status OK or warning with
    ``terminateSimulation``) returns 2 (discard), with ``c.step_flags`` set."""
    flags = c.step_flags = StepFlags()
    fn = c.fmu.dll.fmi3DoStep
    args = (ctypes.c_void_p(c.fmu.component), t_arg, h_arg, ctypes.c_bool(True), ctypes.byref(flags.event),
            ctypes.byref(flags.terminate_arg), ctypes.byref(flags.early), ctypes.byref(flags.last_arg))
    term = flags.terminate_arg

    def step():
        st = fn(*args)
        if st <= OK_OR_WARNING and term.value:
            return 2
        return st
    return step


def _vrs(vs) -> Tuple[object, ctypes.c_size_t]:
    return ctypes.cast((ctypes.c_uint32 * len(vs))(*[v.valueReference for v in vs]), _U32), ctypes.c_size_t(len(vs))


def _getter(dll, handle, ty: str, vs, Y: np.ndarray, idx: np.ndarray):
    """fmi3Get<ty> of ``vs`` into ``Y[idx]``."""
    vr, n = _vrs(vs)
    if ty == "String":
        arr = (ctypes.c_char_p * len(vs))()
        raw = dll.fmi3GetString

        def get_s():
            st = raw(handle, vr, n, arr, n)
            if st <= OK_OR_WARNING:
                for j, i in enumerate(idx):
                    Y[i] = arr[j] if arr[j] is not None else b""
            return st
        return get_s
    ct, suffix = CTYPES[ty]
    buf = np.zeros(len(vs), _NP[ct])
    raw = getattr(dll, f"fmi3Get{suffix}")
    ptr = buf.ctypes.data_as(ctypes.POINTER(ct))
    a = int(idx[0])
    contiguous = np.array_equal(idx, np.arange(a, a + len(idx)))
    view = Y[a:a + len(idx)]

    def get():
        st = raw(handle, vr, n, ptr, n)
        if st <= OK_OR_WARNING:
            if contiguous:
                np.copyto(view, buf, casting="unsafe")
            else:
                Y.put(idx, buf)
        return st
    get.buf = buf
    return get


def _setter(dll, handle, ty: str, vs, src: np.ndarray):
    """fmi3Set<ty> of ``vs`` from the values in ``src`` (gathered before)."""
    vr, n = _vrs(vs)
    if ty == "String":
        arr = (ctypes.c_char_p * len(vs))()
        raw = dll.fmi3SetString

        def put_s():
            arr[:] = list(src)
            return raw(handle, vr, n, arr, n)
        return put_s
    ct, suffix = CTYPES[ty]
    buf = np.zeros(len(vs), _NP[ct])
    raw = getattr(dll, f"fmi3Set{suffix}")
    ptr = buf.ctypes.data_as(ctypes.POINTER(ct))

    def put():
        np.copyto(buf, src, casting="unsafe")
        return raw(handle, vr, n, ptr, n)
    put.buf = buf
    return put


def bind(ex, c) -> Ports:
    """Every get and set of the FMI 3 component ``c`` as zero-argument calls
    (the counterpart of :meth:`tfcosim.exchange.Exchange.bind`)."""
    dll, handle = c.fmu.dll, ctypes.c_void_p(c.fmu.component)
    p = Ports()
    gets, get_labels, gathers, sets, set_labels = [], [], [], [], []
    for t in TYPES:
        off, vs = c.out[t]
        Y = ex.Y[ARRAY[t]]
        for ty, group in _by_type(vs).items():
            idx = np.array([off + i for i, _v in group], np.intp)
            gets.append(_getter(dll, handle, ty, [v for _i, v in group], Y, idx))
            get_labels.append(f"fmi3Get{CTYPES[ty][1] if ty in CTYPES else ty}")
    for t in TYPES:
        lk, idx = ex.inputs_of(c.name, t)
        if not lk:
            continue
        Y = ex.Y[ARRAY[t]]
        for ty, group in _by_type([dv for _s, _sv, dv in lk]).items():
            sel = [i for i, _v in group]
            sub = [lk[i] for i in sel]
            raw = np.array([b""] * len(sel), dtype=object) if ty == "String" else np.zeros(len(sel), Y.dtype)
            moved = ex.transform_call(c.name, sub)
            if moved is None:
                gathers.append(_gather(Y, idx[sel], raw))
                src = raw
            else:
                src = np.zeros(len(sel), Y.dtype)
                gathers.append(_then(_gather(Y, idx[sel], raw), moved(raw, src)))
            sets.append(_setter(dll, handle, ty, [v for _i, v in group], src))
            set_labels.append(f"fmi3Set{CTYPES[ty][1] if ty in CTYPES else ty}")
    p.gathers, p.sets, p.set_labels = tuple(gathers), tuple(sets), tuple(set_labels)
    p.gets, p.get_labels = tuple(gets), tuple(get_labels)
    return p


def _by_type(vs) -> Dict[str, list]:
    """``{FMI 3 type: [(position, variable)]}`` in order of first appearance."""
    out: Dict[str, list] = {}
    for i, v in enumerate(vs):
        out.setdefault(v.type, []).append((i, v))
    return out


def storage_of(type_: str) -> str:
    """The value array an FMI 3 type travels in (see the module docstring)."""
    return STORE[type_]
