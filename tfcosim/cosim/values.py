"""FMI 2.0 values as the master exchanges them: the scalar types, typed
parameter and table values, input tables and their interpolation, and the
String get/set adapters of the hot loop."""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from typing import Dict, Sequence, Tuple

import numpy as np

from .errors import MasterError

__all__ = ["EXCHANGED_TYPES", "NUMERIC_TYPES", "STORE", "FAMILY", "family", "OK_OR_WARNING", "InputTable", "enum_items",
           "as_type", "interpolate", "string_getter", "string_setter"]

#: fmi2OK and fmi2Warning; a status above this is a failed call
OK_OR_WARNING = 1
#: numeric value arrays of the hot loop (Enumeration values travel as Integer)
NUMERIC_TYPES = ("Real", "Boolean", "Integer")
#: the FMI 3.0 scalar types -> the FMI 2.0 type they are a kind of
FAMILY = {"Float64": "Real", "Float32": "Real", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer",
          "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer", "UInt64": "Integer"}
#: the scalar types the master exchanges and records (FMI 2.0, then FMI 3.0's own)
EXCHANGED_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration") + tuple(FAMILY)
#: FMI type -> the value array (storage type) it travels in; FMI 3's 64-bit and
#: UInt32 integers travel as doubles (exact up to 2^53), see tfcosim.cosim.fmi3host
STORE = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
         "String": "String", "Float64": "Real", "Float32": "Real", "Int8": "Integer", "UInt8": "Integer",
         "Int16": "Integer", "UInt16": "Integer", "Int32": "Integer", "UInt32": "Real", "Int64": "Real",
         "UInt64": "Real"}


def family(type_: str) -> str:
    """``Real`` for Real/Float64/Float32, ``Integer`` for Integer and FMI 3's
    sized integers, the type itself otherwise."""
    return FAMILY.get(type_, type_)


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


def enum_items(var) -> Dict[str, int]:
    dt = getattr(var, "declaredType", None)
    out = {}
    for it in getattr(dt, "items", None) or []:
        try:
            out[it.name] = int(it.value)
        except (TypeError, ValueError):
            pass
    return out


def as_type(value, type_: str, where: str, var=None):
    """``value`` (a number, bool or text) as a value of FMI type ``type_``;
    MasterError naming ``where`` and the value otherwise. An Enumeration takes
    its integer value or an item name of ``var``'s declared type; FMI 3's
    sized types as their FMI 2 kind (:func:`family`)."""
    type_ = family(type_)
    try:
        if type_ == "Real":
            if isinstance(value, bool) or (isinstance(value, str) and not value.strip()):
                raise ValueError
            v = float(value)
        elif type_ in ("Integer", "Enumeration"):
            if type_ == "Enumeration" and isinstance(value, str) and value.strip() in enum_items(var):
                return enum_items(var)[value.strip()]
            if isinstance(value, bool):
                raise ValueError
            f = float(value)
            if not f.is_integer() or abs(f) > 2**31 - 1:
                raise ValueError
            v = int(f)
            items = enum_items(var) if type_ == "Enumeration" else {}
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


def string_getter(raw, Ys, off: int, n: int):
    """fmi2GetString into ``Ys[off:off+n]`` (bytes copied out of the FMU's memory)."""
    arr = (ctypes.c_char_p * n)()

    def get(handle, vr, m, _ptr):
        st = raw(handle, vr, m, arr)
        if st <= OK_OR_WARNING:
            Ys[off:off + n] = [b if b is not None else b"" for b in arr]
        return st
    return get


def string_setter(raw, buf):
    """fmi2SetString from the gathered bytes in ``buf``."""
    arr = (ctypes.c_char_p * len(buf))()

    def put(handle, vr, m, _ptr):
        arr[:] = list(buf)
        return raw(handle, vr, m, arr)
    return put


def interpolate(t: np.ndarray, values: np.ndarray, times: np.ndarray, continuous: bool,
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
