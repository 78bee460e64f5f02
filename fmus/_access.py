"""Value access of the tfcosim FMU slaves: ``get_<type>`` / ``set_<type>`` made per
slave class from its variable table (:func:`install_accessors`), the phases of an
instance and :class:`FmuError`.

A call of the pythonfmu runtime hands over all the value references of one
``fmi2Get*``/``fmi2Set*`` call at once; the accessors answer it through a
table prepared the first time that list of references is seen (a slice for
consecutive ones). They use these attributes of the slave (``fmus/_base.py``,
``TableSlave``): ``_v`` (the values by value reference), ``_phase``,
``_init_dirty`` / ``_refresh_initial_outputs`` (outputs before
``exitInitializationMode``), ``_fail`` (log and raise into the runtime), and
``_active`` / ``_sh`` (the values shared with the C launcher, ``fmus/_share.py``).

Bundled in each FMU as ``resources/tfcosim_fmu_access.py`` (``tfcosim.build``
``ACCESS_MODULE``).
"""
from __future__ import annotations

import operator
from typing import Any, Callable, Dict

if __package__:   # source tree: fmus._access
    from ._share import runs
    from ._vars import BOOLEAN, INPUT, INTEGER, OUTPUT, REAL, STRING, _TYPES
else:             # inside the FMU as tfcosim_fmu_access
    from tfcosim_fmu_share import runs
    from tfcosim_fmu_vars import BOOLEAN, INPUT, INTEGER, OUTPUT, REAL, STRING, _TYPES

__all__ = ["FmuError", "INSTANTIATED", "INITIALIZATION", "STEPPING", "TERMINATED", "install_accessors"]

#: phases of an instance
INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED = range(4)
_METHOD = {REAL: "real", INTEGER: "integer", BOOLEAN: "boolean", STRING: "string"}
#: bound on the prepared value-reference lists per FMU class and type (a host asking
#: for ever new lists gets them checked again, never an unbounded table)
_CACHE_SIZE = 256


class FmuError(Exception):
    """A failed FMI call; the message is what the host's logger receives."""


def install_accessors(cls: type) -> None:
    """Set ``get_real``/``set_real``/... (every type) on the slave class ``cls``."""
    for type_ in _TYPES:
        setattr(cls, f"get_{_METHOD[type_]}", _make_getter(cls, type_))
        setattr(cls, f"set_{_METHOD[type_]}", _make_setter(cls, type_))


def _slots(key: tuple):
    """``slice`` for ascending consecutive value references (the common case: all
    outputs or all inputs of one type), else the tuple itself."""
    if key and key == tuple(range(key[0], key[0] + len(key))):
        return slice(key[0], key[0] + len(key))
    return key


def _make_getter(cls: type, type_: str):
    """``get_<type>(vrs)`` for ``cls``: the runtime (``PySlaveInstance::GetReal`` and
    siblings) passes a new list of value references per call and reads the returned
    list item by item. A tuple of value references seen before maps to a prepared
    ``operator.itemgetter`` over the value slots (a slice for consecutive ones: a
    master asks for the same list every tick); a new one is checked once against
    the table of this type."""
    valid = frozenset(vr for vr, v in enumerate(cls.VARIABLES) if v.type == type_)
    cache: Dict[tuple, Callable] = {}

    def resolve(self, key: tuple):
        bad = [vr for vr in key if vr not in valid]
        if bad:
            self._fail(FmuError(f"value reference(s) {bad} are not {type_} variables"))
        if len(cache) >= _CACHE_SIZE:
            cache.clear()
        slots = _slots(key)
        if isinstance(slots, slice):
            fetch = operator.itemgetter(slots)               # v[a:b]: a new list
        elif not slots:
            fetch = operator.itemgetter(slice(0, 0))
        else:
            pick = operator.itemgetter(*slots)               # two or more: a tuple

            def fetch(v, pick=pick):
                return list(pick(v))
        cache[key] = fetch
        return fetch

    def get(self, vrs):
        if self._init_dirty:          # only before exitInitializationMode
            self._refresh_initial_outputs()
        elif self._active:            # the launcher answers these itself; inputs it set
            self._sh.pull(self._v)
        key = tuple(vrs)
        try:
            fetch = cache[key]
        except KeyError:
            fetch = resolve(self, key)
        return fetch(self._v)

    get.__name__ = get.__qualname__ = f"get_{_METHOD[type_]}"
    get.__doc__ = f"fmi2Get{type_}: the values of ``vrs`` (a list)."
    return get


def _make_setter(cls: type, type_: str):
    """``set_<type>(vrs, values)`` for ``cls``: as :func:`_make_getter`, with one table
    for Initialization Mode (inputs and parameters) and one after it (inputs only:
    parameters are fixed). The runtime hands over values of the declared type
    (``PyFloat``, ``PyLong``, ``PyBool``, ``str``), stored as they come; on a bad
    value reference nothing is set."""
    settable = {vr: v for vr, v in enumerate(cls.VARIABLES) if v.type == type_ and v.causality != OUTPUT}
    init_ok = frozenset(settable)
    step_ok = frozenset(vr for vr, v in settable.items() if v.causality == INPUT)
    init_cache: Dict[tuple, Any] = {}
    step_cache: Dict[tuple, Any] = {}
    shared = type_ == REAL                 # Real slots are shared with the launcher

    def resolve(self, key: tuple, ok: frozenset, cache: Dict[tuple, Any]):
        for vr in key:
            if vr not in ok:
                if vr in settable:
                    self._fail(FmuError(f"parameter {settable[vr].name} has variability fixed and cannot "
                                        "be set after fmi2ExitInitializationMode"))
                self._fail(FmuError(f"value reference {vr} is not a settable {type_} (input or parameter)"))
        if len(cache) >= _CACHE_SIZE:
            cache.clear()
        out = cache[key] = _slots(key)
        return out

    def set_(self, vrs, values) -> None:
        key = tuple(vrs)
        if self._phase < STEPPING:
            try:
                slots = init_cache[key]
            except KeyError:
                slots = resolve(self, key, init_ok, init_cache)
            self._init_dirty = True
        else:
            try:
                slots = step_cache[key]
            except KeyError:
                slots = resolve(self, key, step_ok, step_cache)
        if len(values) != len(key):
            self._fail(FmuError(f"{len(key)} value references but {len(values)} values"))
        v = self._v
        if slots.__class__ is slice:
            v[slots] = values                      # one C-level copy, same length
        else:
            for vr, value in zip(slots, values):
                v[vr] = value
        if shared and self._active:                # the launcher reads these slots too
            self._sh.push(v, runs(range(slots.start, slots.stop)) if slots.__class__ is slice
                          else runs(slots))

    set_.__name__ = set_.__qualname__ = f"set_{_METHOD[type_]}"
    set_.__doc__ = f"fmi2Set{type_}: store ``values`` under ``vrs``."
    return set_
