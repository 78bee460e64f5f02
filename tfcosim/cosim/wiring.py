"""Checking a system against its FMUs before anything runs: connections
(causality, type, unit, enumeration items), parameter values, input tables,
co-simulation capability flags, the FMUs' default step, and the data-flow
execution order from the declared dependencies."""
from __future__ import annotations

from typing import Dict, List, Mapping, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from .errors import MasterError
from .fmuload import Component, fmu_default_step
from .values import EXCHANGED_TYPES, STORE, InputTable, as_type, enum_items, family

__all__ = ["Link", "default_step", "check_capabilities", "find_var", "unit_of", "resolve_connections",
           "resolve_parameters", "resolve_inputs", "dataflow_order"]


class Link(NamedTuple):
    """A connection: source component and output variable, destination
    component and input variable (fmpy ScalarVariables)."""

    src: str
    src_var: object
    dst: str
    dst_var: object


def default_step(comps: Mapping[str, Component]) -> float:
    """The FMUs' common DefaultExperiment step size, or MasterError."""
    defaults = {name: fmu_default_step(c) for name, c in comps.items()}
    missing = [n for n, h in defaults.items() if h is None]
    given = {n: h for n, h in defaults.items() if h is not None}
    if not missing and given:
        first = next(iter(given.values()))
        if all(abs(h - first) <= 1e-12 * first for h in given.values()):
            return first
        listed = ", ".join(f"{n} {h:g} s" for n, h in given.items())
        raise MasterError(f"no base step: the system gives none and the FMUs' default step sizes "
                          f"differ ({listed}); give one (tfcosim simulate --step H)")
    raise MasterError("no base step: the system gives none (osp:FixedStepAlgorithm baseStepSize) and "
                      f"{'the FMUs state' if not given else ', '.join(missing) + ' state'} no default "
                      "step size; give one (tfcosim simulate --step H)")


def check_capabilities(comps: Mapping[str, Component]) -> Dict[str, Dict[str, bool]]:
    """Refuse a schedule an FMU's co-simulation capability flags exclude."""
    capabilities = {}
    by_guid: Dict[str, List[str]] = {}
    for name, c in comps.items():
        cs = c.md.coSimulation or c.md.modelExchange      # model exchange: the master picks the steps
        flags = {"canHandleVariableCommunicationStepSize": c.model_exchange
                 or bool(cs.canHandleVariableCommunicationStepSize),
                 "canBeInstantiatedOnlyOncePerProcess": bool(cs.canBeInstantiatedOnlyOncePerProcess),
                 "canGetAndSetFMUstate": bool(cs.canGetAndSetFMUstate)}
        capabilities[name] = flags
        default = fmu_default_step(c)
        if not flags["canHandleVariableCommunicationStepSize"] and default is not None \
                and abs(c.step - default) > 1e-9 * default:
            raise MasterError(f"{name}: {c.fmu_path.name} cannot handle a variable communication step "
                              f"size (canHandleVariableCommunicationStepSize=false) and runs at its "
                              f"default step {default:g} s only; this schedule steps it every {c.step:g} s")
        if flags["canBeInstantiatedOnlyOncePerProcess"]:
            by_guid.setdefault(c.md.guid, []).append(name)
    for guid, names in by_guid.items():
        if len(names) > 1:
            fmu = comps[names[0]].fmu_path.name
            raise MasterError(f"{', '.join(names)} are instances of {fmu}, which can be instantiated "
                              f"only once per process (canBeInstantiatedOnlyOncePerProcess=true)")
    return capabilities


def find_var(comps: Mapping[str, Component], comp: str, name: str, what: str):
    c = comps.get(comp)
    if c is None:
        raise MasterError(f"{what}: unknown component {comp!r}")
    v = c.vars.get(name)
    if v is None:
        raise MasterError(f"{what}: component {comp!r} has no variable {name!r}")
    return v


def unit_of(v):
    """A variable's unit, or its declared type's."""
    if v.unit:
        return v.unit
    if v.declaredType is not None and getattr(v.declaredType, "unit", None):
        return v.declaredType.unit
    return None


def resolve_connections(comps: Mapping[str, Component], desc) -> Tuple[List[Link], Dict]:
    """The connections checked against the FMUs, and the transformations on
    them: ``{(destination, input name): (factor, offset, {source value:
    target value} or None)}`` for every connection that is not the identity
    (enumeration mappings turned from item names to values)."""
    links, transforms = [], {}
    seen_dst = {}
    for cn in desc.connections:
        where = f"connection {cn.start_element}.{cn.start_connector} -> {cn.end_element}.{cn.end_connector}"
        sv = find_var(comps, cn.start_element, cn.start_connector, where)
        dv = find_var(comps, cn.end_element, cn.end_connector, where)
        if sv.causality != "output":
            raise MasterError(f"{where}: {cn.start_element}.{sv.name} is not an output ({sv.causality})")
        if dv.causality != "input":
            raise MasterError(f"{where}: {cn.end_element}.{dv.name} is not an input ({dv.causality})")
        if sv.type not in EXCHANGED_TYPES or dv.type not in EXCHANGED_TYPES:
            raise MasterError(f"{where}: {sv.type if sv.type not in EXCHANGED_TYPES else dv.type} "
                              "connections are not supported")
        fs, fd = family(sv.type), family(dv.type)
        if fs != fd and {fs, fd} != {"Integer", "Enumeration"}:
            raise MasterError(f"{where}: type mismatch {sv.type} -> {dv.type}")
        if STORE[sv.type] != STORE[dv.type]:
            raise MasterError(f"{where}: {sv.type} -> {dv.type} connections are not supported "
                              "(64-bit and UInt32 integers connect only to each other)")
        if sv.type == "Enumeration" and dv.type == "Enumeration":
            si, di = enum_items(sv), enum_items(dv)
            if si and di and si != di and not getattr(cn, "mapping", None):
                raise MasterError(f"{where}: enumeration {sv.declaredType.name} does not match "
                                  f"{dv.declaredType.name} (different items)")
        tr = _transform(cn, sv, dv, where)
        su, du = unit_of(sv), unit_of(dv)
        if su and du and su != du and tr is None:
            raise MasterError(f"{where}: unit mismatch {su!r} -> {du!r}")
        key = (cn.end_element, dv.name)
        if key in seen_dst:
            raise MasterError(f"{where}: input already connected from {seen_dst[key]}")
        seen_dst[key] = f"{cn.start_element}.{sv.name}"
        links.append(Link(cn.start_element, sv, cn.end_element, dv))
        if tr is not None:
            transforms[key] = tr
    return links, transforms


def _transform(cn, sv, dv, where: str):
    """``(factor, offset, table)`` of a connection, or None for the identity.
    A Real connection takes factor and offset (unit conversion and
    LinearTransformation, composed by the reader); a Boolean, Integer or
    Enumeration one a value table."""
    factor, offset = float(getattr(cn, "factor", 1.0)), float(getattr(cn, "offset", 0.0))
    mapping = getattr(cn, "mapping", None)
    if (factor, offset) != (1.0, 0.0):
        if family(sv.type) != "Real":
            raise MasterError(f"{where}: a linear transformation on a {sv.type} connection")
        return factor, offset, None
    if mapping is None:
        return None
    kind, pairs = mapping
    want = {"Boolean": ("Boolean",), "Integer": ("Integer", "Enumeration"), "Enumeration": ("Enumeration",)}[kind]
    if family(sv.type) not in want or family(dv.type) not in want:
        raise MasterError(f"{where}: a {kind} mapping on a {sv.type} -> {dv.type} connection")
    if kind == "Enumeration":
        si, di = enum_items(sv), enum_items(dv)
        table = {}
        for a, b in pairs:
            if a not in si or b not in di:
                bad, items, tname = (a, si, sv) if a not in si else (b, di, dv)
                raise MasterError(f"{where}: EnumerationMapping item {bad!r} is not an item of "
                                  f"{tname.declaredType.name} ({', '.join(items)})")
            table[si[a]] = di[b]
        return 1.0, 0.0, table
    return 1.0, 0.0, {int(a): int(b) for a, b in pairs}


def resolve_parameters(comps: Mapping[str, Component], desc, overrides,
                       warnings: Optional[List[str]] = None) -> Dict:
    """The description's parameter bindings, then ``overrides``, as
    ``(component, variable) -> (ScalarVariable, typed value)``. With
    ``warnings``, a binding of the description that names no variable of
    its FMU is left out with a warning there (the standard ignores such
    names); an override always has to name one."""
    values = {}
    bound = list(getattr(desc, "parameters", {}).items())
    for i, ((comp, name), value) in enumerate(bound + list(overrides.items())):
        if warnings is not None and i < len(bound) and comp in comps and name not in comps[comp].vars:
            warnings.append(f"parameter {comp}.{name}: component {comp!r} has no variable {name!r} (ignored)")
            continue
        v = find_var(comps, comp, name, f"parameter {comp}.{name}")
        if v.causality not in ("parameter", "input") or v.variability == "constant":
            raise MasterError(f"parameter {comp}.{name}: variable has causality {v.causality!r} "
                              f"and cannot be set")
        values[(comp, name)] = (v, as_type(value, v.type, f"{comp}.{name}", v))
    return values


def resolve_inputs(comps: Mapping[str, Component], links: Sequence[Link], table: Optional[InputTable]):
    """Check an input table against the FMUs: known, unconnected inputs,
    values of the input's type. Returns ``(time, {(comp, var): (variable,
    typed values, continuous)})`` or None without a table."""
    if table is None or not table.columns:
        return None
    t = np.asarray(table.time, float)
    if t.ndim != 1 or not len(t) or not np.isfinite(t).all():
        raise MasterError(f"{table.source}: time must be a non-empty column of finite numbers")
    bad = np.flatnonzero(np.diff(t) < 0)
    if len(bad):
        raise MasterError(f"{table.source}: time decreases from {t[bad[0]]:g} to {t[bad[0] + 1]:g} s "
                          f"(row {bad[0] + 2})")
    driven = {(d, dv.name): f"{s}.{sv.name}" for s, sv, d, dv in links}
    cols = {}
    for (comp, name), values in table.columns.items():
        where = f"{table.source}: column {comp}.{name}"
        v = find_var(comps, comp, name, where)
        if v.causality != "input":
            raise MasterError(f"{where}: variable has causality {v.causality!r}, not input")
        if (comp, name) in driven:
            raise MasterError(f"{where}: input is already connected from {driven[(comp, name)]}")
        if len(values) != len(t):
            raise MasterError(f"{where}: {len(values)} values for {len(t)} times")
        typed = []
        for k, x in enumerate(values):
            try:
                typed.append(as_type(x, v.type, f"{where} row {k + 2}: value", v))
            except MasterError as e:
                raise MasterError(str(e)) from None
        if STORE[v.type] == "Real":
            arr = np.asarray(typed, float)
            if not np.isfinite(arr).all():
                raise MasterError(f"{where}: non-finite value in row {int(np.flatnonzero(~np.isfinite(arr))[0]) + 2}")
        elif v.type == "String":
            arr = np.array([x.encode("utf-8") for x in typed], dtype=object)
        else:
            arr = np.asarray(typed, np.int32)
        cols[(comp, name)] = (v, arr, family(v.type) == "Real" and v.variability not in ("discrete", "tunable"))
    return t, cols


def dataflow_order(comps: Mapping[str, Component], links: Sequence[Link], warnings: List[str],
                   user_order: Optional[Sequence[str]] = None,
                   loops: Optional[List[List[str]]] = None) -> Tuple[List[str], str]:
    """Topological order over connections into inputs with direct feedthrough.

    An input that no output of its component depends on (ModelStructure
    dependencies) does not constrain the order: this breaks the loop at the
    vehicle, whose outputs are states. Declared dependencies that look
    inconsistent (an output depending on a parameter or another non-input,
    which FMI 2.0 co-simulation dependencies do not list) are appended to
    ``warnings``. ``user_order`` replaces the derived order (a warning names
    each connection it makes lag). Returns the order and where it came from.

    A loop through direct feedthrough (an algebraic loop) is an error, or,
    with ``loops`` given, each loop's components (in the order of
    ``comps``) are appended to it and ordered together, where the
    predecessors of any of them are done (:mod:`tfcosim.cosim.loops` then
    iterates them at each communication point).
    """
    names = list(comps)
    edges = _feedthrough_edges(comps, links, warnings)
    if user_order is not None:
        return _given_order(names, edges, user_order, warnings), "given"
    indeg = {n: 0 for n in names}
    for s in names:
        for d in edges[s]:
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
        if loops is None:
            loop = [n for n in names if n not in order]
            raise MasterError(f"algebraic loop through direct feedthrough between {', '.join(loop)} "
                              "(state an order to break it)")
        return _order_with_loops(names, edges, loops), "data flow (declared dependencies), algebraic loops iterated"
    return order, "data flow (declared dependencies)"


def _feedthrough_edges(comps: Mapping[str, Component], links: Sequence[Link],
                       warnings: List[str]) -> Dict[str, set]:
    """``source -> {destinations}`` for every connection into an input that
    an output of its component depends on (the declared dependencies; none
    declared: every input); odd declarations are appended to ``warnings``."""
    names = list(comps)
    feeds = {}
    connected_in = {d: set() for d in names}
    for s, sv, d, dv in links:
        connected_in[d].add(dv.name)
    for name, c in comps.items():
        direct = set()
        for out in c.md.outputs:
            deps = out.dependencies
            if deps is None:  # unknown: depends on everything
                direct |= {v.name for v in c.md.modelVariables if v.causality == "input"}
                continue
            direct |= {d.name for d in deps if d.causality == "input"}
            odd = [d.name for d in deps if d.causality not in ("input", "independent")
                   and d.variability != "continuous"]
            if odd and connected_in[name]:
                warnings.append(
                    f"{name}.{out.variable.name} declares dependencies on {', '.join(odd)} (not inputs; "
                    f"FMI 2.0 dependencies list inputs): the data-flow order may be wrong "
                    f"(state one with tfcosim simulate --order)")
        feeds[name] = direct
    edges = {n: set() for n in names}
    for s, sv, d, dv in links:
        if s != d and dv.name in feeds[d]:
            edges[s].add(d)
    return edges


def _given_order(names: List[str], edges: Dict[str, set], user_order: Sequence[str],
                 warnings: List[str]) -> List[str]:
    """The user's order, checked (every component once); a warning names each
    connection with direct feedthrough that it makes lag."""
    user_order = list(user_order)
    unknown = [n for n in user_order if n not in names]
    if unknown:
        raise MasterError(f"order: unknown component {unknown[0]!r} (components: {', '.join(names)})")
    if sorted(user_order) != sorted(names):
        missing = [n for n in names if n not in user_order]
        twice = sorted({n for n in user_order if user_order.count(n) > 1})
        raise MasterError("order: must name every component once ("
                          + (f"missing {', '.join(missing)}" if missing else f"repeated {', '.join(twice)}")
                          + ")")
    pos = {n: i for i, n in enumerate(user_order)}
    for s in names:
        for d in sorted(edges[s]):
            if pos[d] < pos[s]:
                warnings.append(f"order: {d} runs before {s} although it has a direct "
                                f"feedthrough from it (one step of delay in gauss-seidel)")
    return user_order


def _order_with_loops(names: List[str], edges: Dict[str, set], loops: List[List[str]]) -> List[str]:
    """Topological order of the strongly connected components (Tarjan's
    algorithm); each component of more than one name is a loop."""
    index: Dict[str, int] = {}
    low: Dict[str, int] = {}
    stack: List[str] = []
    on: set = set()
    sccs: List[List[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v], key=names.index):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            scc = []
            while True:
                w = stack.pop()
                on.discard(w)
                scc.append(w)
                if w == v:
                    break
            sccs.append(sorted(scc, key=names.index))

    for v in names:
        if v not in index:
            visit(v)
    order = []
    for scc in reversed(sccs):                 # Tarjan finds them in reverse topological order
        order += scc
        if len(scc) > 1:
            loops.append(scc)
    return order
