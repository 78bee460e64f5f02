"""The values that travel between the FMUs, and the FMI calls that move them.

:class:`Exchange` lays out every output of the system in three flat value
arrays -- ``Real`` (float64), ``Int`` (int32: all Boolean outputs, then all
Integer and Enumeration outputs) and ``String`` (bytes) -- in data-flow
order of the components and modelDescription order of the outputs, then
one slot per input-table column. The FMUs' ``fmi2Get*`` calls write into
these arrays directly; a component's inputs are gathered from them with
``numpy.take`` into preallocated buffers (or, when the sources are one
contiguous run, read in place) for its ``fmi2Set*`` calls.

:meth:`Exchange.bind` resolves, once per instance, every get and set of a
component as a zero-argument call (``functools.partial`` of a ctypes
function prototype over its prebuilt ctypes arguments): in the tick loop a
call is ``call()``, with no argument conversion, lookup or allocation.
"""
from __future__ import annotations

import ctypes
import functools
from typing import Dict, List, Sequence, Tuple

import numpy as np

from .record import recorded_variables
from .values import (NUMERIC_TYPES, OK_OR_WARNING, STORE, family, interpolate, string_getter,
                     string_setter)

__all__ = ["Exchange", "Ports", "raw_call", "TYPES", "ARRAY"]

#: storage of each FMI value array: numpy dtype and ctypes element type
_CTYPE = {"Real": ctypes.c_double, "Boolean": ctypes.c_int, "Integer": ctypes.c_int}
#: per-type value arrays, in the order of the get calls and of the record columns
TYPES = NUMERIC_TYPES + ("String",)
#: FMI storage type -> the value array it travels in
ARRAY = {"Real": "Real", "Boolean": "Int", "Integer": "Int", "String": "String"}
_PROTO = ctypes.CFUNCTYPE(ctypes.c_int)      # int f(...); arguments passed as ctypes objects


def raw_call(fn, *args):
    """``fn(*args)`` as a zero-argument call: ``fn`` (a ctypes function of an
    FMU's binary) called through a prototype without argument types, over
    ``args`` that are already ctypes objects of the right C types."""
    address = ctypes.cast(fn, ctypes.c_void_p).value
    call = functools.partial(_PROTO(address), *args)
    call.c_function = address           # for the C tick loop (tfcosim/cosim/tickloop.py)
    return call


def _gather(Y: np.ndarray, idx: np.ndarray, buf: np.ndarray):
    """``buf[:] = Y[idx]`` as a zero-argument call (``numpy.take`` into ``buf``)."""
    take = functools.partial(Y.take, idx, None, buf)
    take.c_gather = (Y, idx, buf)       # for the C tick loop (tfcosim/cosim/tickloop.py)
    return take


def _then(first, second):
    """``first()`` then ``second()`` as one zero-argument call."""
    def both():
        first()
        second()
    return both


class _Source:
    """Stands in for an output variable: an input-table column's value slot."""

    __slots__ = ("name",)

    def __init__(self, name: str):
        self.name = name


class Ports:
    """A component's bound get and set calls (see :meth:`Exchange.bind`)."""

    __slots__ = ("gathers", "sets", "set_labels", "gets", "get_labels")

    def __init__(self):
        self.gathers: Tuple = ()       #: zero-argument numpy.take calls filling the set buffers
        self.sets: Tuple = ()          #: zero-argument fmi2Set* calls -> status
        self.set_labels: Tuple = ()
        self.gets: Tuple = ()          #: zero-argument fmi2Get* calls -> status
        self.get_labels: Tuple = ()

    def push(self, fail, t: float) -> None:
        """Gather and set every connected input; ``fail(label, status, t)`` on an error status."""
        for take in self.gathers:
            take()
        for call, label in zip(self.sets, self.set_labels):
            st = call()
            if st > OK_OR_WARNING:
                fail(label, st, t)

    def pull(self, fail, t: float) -> None:
        """Get every output into the value arrays."""
        for call, label in zip(self.gets, self.get_labels):
            st = call()
            if st > OK_OR_WARNING:
                fail(label, st, t)


class Exchange:
    """The flat value arrays of a system (see the module docstring).

    ``order``: component names in execution order; ``comps``: name ->
    :class:`~tfcosim.cosim.fmuload.Component`; ``links``: the connections;
    ``input_table``: ``(time, columns)`` from :func:`tfcosim.cosim.wiring.resolve_inputs`.
    Sets each component's ``out`` (storage type -> (offset, outputs)) and ``sources``.
    """

    def __init__(self, order: Sequence[str], comps, links, input_table=None, transforms=None,
                 record: str = "outputs"):
        self.order, self.comps = list(order), comps
        #: (destination, input name) -> (factor, offset, value table or None), see wiring.resolve_connections
        self.transforms = dict(transforms or {})
        recorded = {name: recorded_variables(comps[name].md, record) for name in self.order}
        outs = {name: {t: [v for v in recorded[name] if STORE.get(v.type) == t] for t in TYPES}
                for name in self.order}
        pos = {"Real": 0, "Int": 0, "String": 0}
        #: (component, output) -> (value array, slot); ``record="all"``'s other variables are not sources
        self.out_index: Dict[Tuple[str, str], Tuple[str, int]] = {}
        guard = []                            # record columns the non-finite guard watches: the outputs
        for t in TYPES:                       # Booleans of all components, then Integers
            arr = ARRAY[t]
            for name in self.order:
                vs = outs[name][t]
                comps[name].out[t] = (pos[arr], vs)
                for i, v in enumerate(vs):
                    if v.causality == "output":
                        self.out_index[(name, v.name)] = (arr, pos[arr] + i)
                    if t != "String":
                        guard.append(v.causality == "output")
                pos[arr] += len(vs)
        #: None (every record column is an output), else the record columns that are outputs
        self.guard_columns = None if all(guard) else np.flatnonzero(guard)
        #: number of outputs per value array (the slots after them are input-table columns)
        self.n_out = dict(pos)
        self.n_real, self.n_int, self.n_str = pos["Real"], pos["Int"], pos["String"]
        self.table_slots: Dict[Tuple[str, str], Tuple[str, int]] = {}
        self.links = list(links)              # connections, then one per input-table column
        self.input_table = input_table
        if input_table is not None:
            for (comp, name), (v, arr, cont) in input_table[1].items():
                a = ARRAY[STORE[v.type]]
                self.out_index[("<input>", f"{comp}.{name}")] = (a, pos[a])
                self.table_slots[(comp, name)] = (a, pos[a])
                pos[a] += 1
                self.links.append(("<input>", _Source(f"{comp}.{name}"), comp, v))
        self.Y = {"Real": np.zeros(pos["Real"]), "Int": np.zeros(pos["Int"], np.int32),
                  "String": np.array([b""] * pos["String"], dtype=object)}
        for name in self.order:
            comps[name].sources = {s for s, sv, d, dv in links if d == name}
        #: recorded columns: Real outputs, then Boolean, then Integer (as in the value arrays), then String
        self.rec_columns = [f"{name}.{v.name}" for t in NUMERIC_TYPES for name in self.order
                            for v in outs[name][t]]
        self.str_columns = [f"{name}.{v.name}" for name in self.order for v in outs[name]["String"]]
        #: canonical column order: components in data-flow order, outputs in modelDescription order
        self.columns = [f"{name}.{v.name}" for name in self.order for v in recorded[name]]
        self.column_types = {f"{name}.{v.name}": family(v.type) for name in self.order for v in recorded[name]}
        #: column -> the variable's causality (output, or with record="all" input, parameter, ...)
        self.column_causality = {f"{name}.{v.name}": v.causality for name in self.order for v in recorded[name]}

    # ---------------------------------------------------------------- calls
    def _pointer(self, arr: str, t: str, offset: int):
        Y = self.Y[arr]
        return ctypes.cast(Y.ctypes.data + offset * Y.itemsize, ctypes.POINTER(_CTYPE[t]))

    def inputs_of(self, name: str, t: str):
        """``(links, source indices)`` of the connections into ``name`` of FMI storage type ``t``."""
        lk = [(s, sv, dv) for s, sv, d, dv in self.links if d == name and STORE[dv.type] == t]
        return lk, np.array([self.out_index[(s, sv.name)][1] for s, sv, dv in lk], np.intp)

    def set_call(self, name: str, t: str, lk, buf: np.ndarray):
        """A zero-argument ``fmi2Set<t>`` of component ``name`` for the inputs
        ``lk`` (from :meth:`inputs_of`) from the values in ``buf``."""
        c = self.comps[name]
        dll, handle = c.fmu.dll, ctypes.c_void_p(c.fmu.component)
        vr = ctypes.cast((ctypes.c_uint * len(lk))(*[dv.valueReference for s, sv, dv in lk]),
                         ctypes.POINTER(ctypes.c_uint))
        n = ctypes.c_size_t(len(lk))
        if t == "String":
            return functools.partial(string_setter(dll.fmi2SetString, buf), handle, vr, n, None)
        call = raw_call(getattr(dll, f"fmi2Set{t}"), handle, vr, n,
                        ctypes.cast(buf.ctypes.data, ctypes.POINTER(_CTYPE[t])))
        call.buf = buf                        # keep the buffer alive with its call
        return call

    def bind(self, c) -> Ports:
        """Every get and set of component ``c`` (instantiated) as zero-argument calls."""
        if c.fmi3:
            from .fmi3host import bind
            return bind(self, c)
        dll, handle = c.fmu.dll, ctypes.c_void_p(c.fmu.component)
        p = Ports()
        gets, get_labels = [], []
        for t in TYPES:
            off, vs = c.out[t]
            if not vs:
                continue
            vr = ctypes.cast((ctypes.c_uint * len(vs))(*[v.valueReference for v in vs]), ctypes.POINTER(ctypes.c_uint))
            n = ctypes.c_size_t(len(vs))
            if t == "String":
                get = string_getter(dll.fmi2GetString, self.Y["String"], off, len(vs))
                gets.append(functools.partial(get, handle, vr, n, None))
            else:
                gets.append(raw_call(getattr(dll, f"fmi2Get{t}"), handle, vr, n, self._pointer(ARRAY[t], t, off)))
            get_labels.append(f"fmi2Get{t}")
        gathers, sets, set_labels = [], [], []
        for t in TYPES:
            lk, idx = self.inputs_of(c.name, t)
            if not lk:
                continue
            Y = self.Y[ARRAY[t]]
            moved = self.transform_call(c.name, lk)
            if moved is not None:
                raw = np.zeros(len(lk), Y.dtype)
                buf = np.zeros(len(lk), Y.dtype)
                gathers.append(_then(_gather(Y, idx, raw), moved(raw, buf)))
                sets.append(self.set_call(c.name, t, lk, buf))
            elif t != "String" and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
                # the sources are one contiguous run of the value array: set straight from it
                vr = ctypes.cast((ctypes.c_uint * len(lk))(*[dv.valueReference for s, sv, dv in lk]),
                                 ctypes.POINTER(ctypes.c_uint))
                sets.append(raw_call(getattr(dll, f"fmi2Set{t}"), handle, vr, ctypes.c_size_t(len(lk)),
                                     self._pointer(ARRAY[t], t, int(idx[0]))))
            else:
                buf = np.array([b""] * len(lk), dtype=object) if t == "String" else np.zeros(len(lk), Y.dtype)
                gathers.append(_gather(Y, idx, buf))
                sets.append(self.set_call(c.name, t, lk, buf))
            set_labels.append(f"fmi2Set{t}")
        p.gathers, p.sets, p.set_labels = tuple(gathers), tuple(sets), tuple(set_labels)
        p.gets, p.get_labels = tuple(gets), tuple(get_labels)
        return p

    def transform_call(self, name: str, lk):
        """None when no connection of ``lk`` (into component ``name``) has a
        transformation, else ``make(raw, buf)``: a zero-argument call that
        writes ``buf`` = the inputs' values after their connections'
        transformations (``factor * raw + offset`` as arrays, in place; value
        tables slot by slot) from the gathered values ``raw``."""
        trs = [self.transforms.get((name, dv.name)) for s, sv, dv in lk]
        if not any(trs):
            return None
        factor = np.array([tr[0] if tr else 1.0 for tr in trs])
        offset = np.array([tr[1] if tr else 0.0 for tr in trs])
        tables = tuple((j, tr[2]) for j, tr in enumerate(trs) if tr and tr[2] is not None)
        linear = bool(np.any(factor != 1.0) or np.any(offset != 0.0))

        def make(raw: np.ndarray, buf: np.ndarray):
            def move():
                if linear:
                    np.multiply(raw, factor, out=buf)
                    np.add(buf, offset, out=buf)
                else:
                    buf[:] = raw
                for j, table in tables:
                    x = int(raw[j])
                    buf[j] = table.get(x, x)
            return move
        return make

    # --------------------------------------------------------- input tables
    def _by_array(self, items: List[Tuple[str, int, np.ndarray]], n_rows: int):
        """``[(value array, first slot, last slot + 1, (n_rows, k) values)]``, one per value array."""
        per: Dict[str, list] = {}
        for arr, slot, vals in items:
            per.setdefault(arr, []).append((slot, vals))
        out = []
        for arr, cols in per.items():
            cols.sort(key=lambda x: x[0])
            a = cols[0][0]
            mat = np.empty((n_rows, len(cols)), dtype=self.Y[arr].dtype)
            for j, (slot, vals) in enumerate(cols):
                mat[:, j] = vals
            out.append((self.Y[arr], a, a + len(cols), mat))
        return out

    def table_values(self, times: np.ndarray, after_event: bool):
        """The input table at ``times`` per value array: ``[(Y, a, b, values)]``
        with ``values[i]`` what ``Y[a:b]`` holds at ``times[i]``."""
        t_tab, cols = self.input_table
        items = []
        for key, (v, arr, cont) in cols.items():
            a, slot = self.table_slots[key]
            items.append((a, slot, interpolate(t_tab, arr, times, continuous=cont, after_event=after_event)))
        return self._by_array(items, len(times))

    def table_feed_gs(self, n_ticks: int, start_time: float, dt: float, ratios: Dict[str, int]):
        """Gauss-seidel: the table values written before tick ``n`` -- for a
        column feeding a component of ratio ``r``, the value at the start of
        the step that component takes in tick ``n`` (``t_(n+1-r)``; held
        between its steps)."""
        t_tab, cols = self.input_table
        n = np.arange(n_ticks)
        by_ratio: Dict[int, list] = {}
        for key in cols:
            by_ratio.setdefault(ratios[key[0]], []).append(key)
        items = []
        for r, keys in by_ratio.items():
            starts = np.maximum((n + 1) // r * r - r, 0)      # step start of the last due tick <= n
            uniq, inv = np.unique(starts, return_inverse=True)
            times = start_time + uniq * dt
            for key in keys:
                v, arr, cont = cols[key]
                a, slot = self.table_slots[key]
                items.append((a, slot, interpolate(t_tab, arr, times, cont, True)[inv]))
        return self._by_array(items, n_ticks)
