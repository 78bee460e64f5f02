"""The connectors of an SSP's systems in ``tfcosim simulate``: names on the
command line and in input tables, and the system outputs in the results.

The reader (:mod:`tfcosim.ssp.hierarchy`) resolves every system connector
to the component variables behind it (:class:`tfcosim.ssp.model.SystemPort`):

* an input or parameter connector that nothing in the SSD drives feeds its
  targets: from an ``--input`` column named by the connector
  (``u``, ``inner.u``), from a ``--set``, or from the value an SSV binds
  to it (already passed on by the reader), through each connection's
  transformation;
* an output connector shows one component output (through the
  transformations on the way): it becomes a results column of its own,
  computed from that output's column after the run.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

__all__ = ["split_name", "through", "expand_sets", "expand_columns", "unfed_inputs", "add_output_columns"]


def split_name(name: str, components: Sequence[str]) -> Optional[Tuple[str, str]]:
    """``Component.variable`` -> (component, variable); component names may
    contain dots (nested systems), so the longest known component prefix wins."""
    best = None
    for comp in components:
        if name.startswith(comp + ".") and len(name) > len(comp) + 1:
            if best is None or len(comp) > len(best):
                best = comp
    return (best, name[len(best) + 1:]) if best else None


def through(value, f: float, o: float, m, type_: Optional[str]):
    """``value`` (text or number) through a connection's transformation."""
    if m is not None:
        kind, pairs = m
        text = str(value).strip()
        key = {"Boolean": lambda x: x.lower() in ("true", "1"), "Integer": lambda x: int(float(x)),
               "Enumeration": str}[kind](text)
        return dict(pairs).get(key, key)
    if (f, o) != (1.0, 0.0):
        return f * float(value) + o
    return value


def expand_sets(sets: Dict[str, object], desc, components: Sequence[str], error) -> Dict[Tuple[str, str], object]:
    """``{"name": value}`` from ``--set`` -> ``{(component, variable): value}``;
    a system input or parameter connector's name sets every variable it feeds."""
    out = {}
    for name, value in sets.items():
        port = desc.ports.get(name)
        if port is not None and port.targets:
            for comp, var, f, o, m in port.targets:
                try:
                    out[(comp, var)] = through(value, f, o, m, port.type)
                except ValueError:
                    raise error(f"--set {name}={value!r}: not a valid {port.type or 'value'}") from None
            continue
        if name in getattr(desc, "system_connectors", ()):
            raise error(f"--set {name}: system connector {name!r} is driven by a connection in the SSP "
                        "(set what drives it)")
        key = split_name(name, components)
        if key is None:
            comp = name.split(".", 1)[0]
            raise error(f"--set {name}: unknown component {comp!r} (components: {', '.join(components)})")
        out[key] = value
    return out


def expand_columns(keys: List[str], columns: Dict[str, list], desc, components, label: str, error):
    """Input-table columns by name -> ``{(component, variable): values}``; a
    column named by a system input connector feeds every input behind it."""
    out = {}
    for h in keys:
        port = desc.ports.get(h)
        if port is not None and port.targets:
            for comp, var, f, o, m in port.targets:
                try:
                    vals = [through(v, f, o, m, port.type) for v in columns[h]]
                except ValueError:
                    raise error(f"{label}: column {h!r}: a value is not a valid {port.type or 'value'}") from None
                if (comp, var) in out:
                    raise error(f"{label}: column {h!r} feeds {comp}.{var}, which another column feeds too")
                out[(comp, var)] = vals
            continue
        key = split_name(h, components)
        if key is None:
            raise error(f"{label}: column {h!r} names no component or system input (expected "
                        f"Component.variable; components: {', '.join(components)})")
        if key in out:
            raise error(f"{label}: column {h!r} given twice")
        out[key] = columns[h]
    return out


def unfed_inputs(desc, input_names: Sequence[str], set_names: Sequence[str]) -> List[str]:
    """Warnings for the system inputs that neither ``--input``, ``--set`` nor
    a parameter value feeds: the component inputs behind them keep their
    start values."""
    out = []
    for name, port in desc.ports.items():
        if port.kind == "input" and port.targets and name not in desc.port_values \
                and name not in input_names and name not in set_names:
            feeds = ", ".join(f"{c}.{v}" for c, v, *_ in port.targets)
            out.append(f"system input {name!r} has no value (no --input column, --set or parameter value): "
                       f"{feeds} keep their start values")
    return out


def add_output_columns(outcome, column_types: Dict[str, str], desc) -> None:
    """Append a results column for every system output connector: the
    component output behind it, through the connections' transformations."""
    for name, port in desc.ports.items():
        if port.source is None or name in outcome.data:
            continue
        comp, var, f, o, m = port.source
        col = f"{comp}.{var}"
        if col not in outcome.data:
            continue
        x = outcome.data[col]
        if m is not None:
            table = {int(a) if not isinstance(a, str) else a: b for a, b in m[1]}
            y = np.array([table.get(int(v), v) for v in x], dtype=x.dtype)
        elif (f, o) != (1.0, 0.0):
            y = f * np.asarray(x, float) + o
        else:
            y = np.array(x, copy=True)
        outcome.data[name] = y
        outcome.columns.append(name)
        column_types[name] = column_types.get(col, "Real") if (f, o) == (1.0, 0.0) else "Real"
