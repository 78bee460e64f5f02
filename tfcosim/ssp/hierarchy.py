"""Nested systems and system connectors, flattened into one system of FMU components.

An SSD's top system may hold systems of its own, to any depth. Elements are
named by their path below the top system, with dots (``outer.inner.gain``;
a component of the top system keeps its bare name), as the standard forms
hierarchical names. Connections run between connectors of the elements of
one system or the system's own connectors (``startElement`` or
``endElement`` left out, or empty). :func:`flatten` follows every chain of
connections through system connectors to its ends and returns:

* component-to-component :class:`~tfcosim.ssp.model.ConnectionDesc` (with
  the transformations along the chain composed: unit conversion, then
  ``ssc:LinearTransformation``, or a Boolean / Integer / Enumeration
  mapping);
* the system ports (:class:`~tfcosim.ssp.model.SystemPort`): an input or
  parameter connector that nothing drives, with the component variables it
  feeds (from ``--input`` or a parameter value), and an output connector
  with the component output it shows.

Whatever cannot be honoured raises :class:`~tfcosim.ssp.model.SspError`
(an input driven twice, a chain that loops, a connector kind that cannot
drive the other end); nothing is left out silently.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

from lxml import etree

from .model import (FMU_MIME, OSP_ANNOTATION_TYPE, SSC_NS, SSD_NS, ComponentDesc, ConnectionDesc,
                    SspError, SystemPort, type_family)
from .params import parse_bool, same_unit
from .xmltools import annotation_children, local_name, located, qname, resource_path, to_float, to_positive

__all__ = ["Flat", "flatten", "join", "compose"]

#: (factor, offset, mapping): mapping is None or (kind, ((source, target), ...)),
#: kind "Boolean", "Integer" or "Enumeration" (item names)
Transform = Tuple[float, float, Optional[tuple]]
IDENTITY: Transform = (1.0, 0.0, None)
_MAPPINGS = {"BooleanMappingTransformation": "Boolean", "IntegerMappingTransformation": "Integer",
             "EnumerationMappingTransformation": "Enumeration"}
_SOURCE = {"output", "calculatedParameter"}
_SINK = {"input", "parameter"}


def join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def compose(first: Transform, then: Transform, where: str) -> Transform:
    """``then`` applied after ``first``."""
    f1, o1, m1 = first
    f2, o2, m2 = then
    if (m1 or m2) and ((f1, o1) != (1.0, 0.0) or (f2, o2) != (1.0, 0.0)):
        raise SspError(f"{where}: a linear transformation and a mapping on one chain of connections")
    if m1 and m2:
        if m1[0] != m2[0]:
            raise SspError(f"{where}: {m1[0]} and {m2[0]} mappings on one chain of connections")
        a, b = dict(m1[1]), dict(m2[1])
        keys = list(a) + [k for k in b if k not in a]
        return 1.0, 0.0, (m1[0], tuple((k, b.get(a.get(k, k), a.get(k, k))) for k in keys))
    return f1 * f2, f2 * o1 + o2, m1 or m2


class Flat:
    """What :func:`flatten` returns (see the module docstring)."""

    def __init__(self):
        self.components: Dict[str, ComponentDesc] = {}
        #: (component path, ssd:Component element, path of its system) in document order
        self.comp_elements: List[Tuple[str, object, str]] = []
        #: (system path, ssd:System element), inner systems before the systems holding them
        self.systems: List[Tuple[str, object]] = []
        #: (system path, connector name) -> ConnectorDesc
        self.sys_connectors: Dict[Tuple[str, str], object] = {}
        self.connections: List[ConnectionDesc] = []
        self.ports: Dict[str, SystemPort] = {}
        self.warnings: List[str] = []
        #: the driven ends (nodes) whose own connection converts units
        self.converted: set = set()


def _role(node, conn, inside: bool) -> set:
    """What a connector can be in a connection: {"src"}, {"dst"} or both."""
    kind = conn.kind
    if node[0] == "c":
        return {"src", "dst"} if kind == "inout" else ({"src"} if kind in _SOURCE else {"dst"})
    if kind == "inout":
        raise SspError(f"system connector {join(node[1], node[2])!r} of kind 'inout' is not supported")
    if inside:                         # the system's own connector, seen from within
        return {"src"} if kind in _SINK else {"dst"}
    return {"dst"} if kind in _SINK else {"src"}


def flatten(top, package, units, label: str, read_connectors) -> Flat:
    """The top ``ssd:System`` flattened (see the module docstring)."""
    flat = Flat()
    edges: Dict[tuple, Tuple[tuple, Transform, str]] = {}      # sink node -> (source node, transform, where)
    _system(flat, top, "", package, units, label, read_connectors, edges)
    _resolve(flat, edges)
    return flat


def _system(flat: Flat, el, path: str, package, units, label, read_connectors, edges) -> None:
    for c in read_connectors(el, path or el.get("name"), units, label):
        flat.sys_connectors[(path, c.name)] = c
    children: Dict[str, str] = {}                               # element name -> "c" or "s"
    elements = el.find(qname(SSD_NS, "Elements"))
    for ch in (elements if elements is not None else []):
        if not isinstance(ch.tag, str):
            continue
        kind, name = local_name(ch), ch.get("name")
        if name in children:
            raise SspError(f"{located(label, ch)}: {kind.lower()} {join(path, name)!r}: duplicate "
                           f"{'component' if kind == 'Component' else 'element'} name")
        if kind == "System":
            children[name] = "s"
            _system(flat, ch, join(path, name), package, units, label, read_connectors, edges)
        elif kind == "Component":
            children[name] = "c"
            flat.components[join(path, name)] = _component(ch, join(path, name), package, units, label,
                                                           read_connectors)
            flat.comp_elements.append((join(path, name), ch, path))
        else:
            raise SspError(f"{located(label, ch)}: {kind} {join(path, name)!r} is not supported "
                           "(only FMU components and systems)")
    conns = el.find(qname(SSD_NS, "Connections"))
    for ce in (conns.findall(qname(SSD_NS, "Connection")) if conns is not None else []):
        _edge(flat, ce, path, children, units, label, edges)
    flat.systems.append((path, el))


def _component(el, path: str, package, units, label: str, read_connectors) -> ComponentDesc:
    where = f"{located(label, el)}: component {path!r}"
    type_ = el.get("type", FMU_MIME)
    if type_ != FMU_MIME:
        raise SspError(f"{where}: type {type_!r} is not supported (only {FMU_MIME})")
    source = resource_path(el.get("source"), where)
    if not package.exists(source):
        raise SspError(f"{where}: source {el.get('source')!r} not found in {package.kind} {package.label}")
    step = None
    for ch in annotation_children(el.find(qname(SSD_NS, "Annotations")), OSP_ANNOTATION_TYPE):
        if local_name(ch) == "StepSizeHint":
            step = to_positive(ch.get("value"), f"{where}: osp:StepSizeHint value")
    return ComponentDesc(name=path, source=source, type=type_, step_size=step,
                         connectors=read_connectors(el, path, units, label), description=el.get("description"))


def _end(flat: Flat, path: str, children, elem: Optional[str], conn: str, where: str):
    """``(node, connector, inside)`` of one end of a connection in the system at ``path``."""
    if not elem:                                                 # left out or empty: the system itself
        c = flat.sys_connectors.get((path, conn))
        if c is None:
            raise SspError(f"{where}: system {path or '(top)'!r} has no connector {conn!r}")
        return ("s", path, conn), c, True
    kind = children.get(elem)
    if kind is None:
        raise SspError(f"{where}: unknown component {elem!r}")
    full = join(path, elem)
    if kind == "c":
        try:
            return ("c", full, conn), flat.components[full].connector(conn), False
        except KeyError:
            raise SspError(f"{where}: component {elem!r} has no connector {conn!r}") from None
    c = flat.sys_connectors.get((full, conn))
    if c is None:
        raise SspError(f"{where}: system {elem!r} has no connector {conn!r}")
    return ("s", full, conn), c, False


def _edge(flat: Flat, ce, path: str, children, units, label: str, edges) -> None:
    se, sc, ee, ec = (ce.get("startElement"), ce.get("startConnector"), ce.get("endElement"),
                      ce.get("endConnector"))
    def end(elem, conn):
        return join(join(path, elem), conn) if elem else join(path, conn)
    where = f"{located(label, ce)}: connection {end(se, sc)} -> {end(ee, ec)}"
    a, ca, ia = _end(flat, path, children, se, sc, where)
    b, cb, ib = _end(flat, path, children, ee, ec, where)
    ra, rb = _role(a, ca, ia), _role(b, cb, ib)
    if "src" in ra and "dst" in rb:
        src, dst, cs, cd = a, b, ca, cb
    elif "src" in rb and "dst" in ra:
        src, dst, cs, cd = b, a, cb, ca
    else:
        raise SspError(f"{where}: connects kind {ca.kind!r} to kind {cb.kind!r} "
                       "(one end must be an output, the other an input)")
    transform = _transform(ce, cs, cd, units, where)
    if _converts(ce, cs, cd):
        flat.converted.add(dst)
    if dst in edges:
        prev = edges[dst][0]
        raise SspError(f"{where}: input {join(dst[1], dst[2])} is already driven by {join(prev[1], prev[2])}")
    edges[dst] = (src, transform, where)


def _converts(ce, cs, cd) -> bool:
    """Whether a connection converts units (Real ends of different units, not suppressed)."""
    return (type_family(cs.type) == type_family(cd.type) == "Real" and bool(cs.unit and cd.unit)
            and cs.unit != cd.unit and ce.get("suppressUnitConversion", "false") not in ("true", "1"))


def _transform(ce, cs, cd, units, where: str) -> Transform:
    """Type check, unit conversion and the transformation element of one connection."""
    fs, fd = type_family(cs.type), type_family(cd.type)
    if fs and fd and fs != fd and {fs, fd} != {"Integer", "Enumeration"}:
        raise SspError(f"{where}: type {cs.type} does not match {cd.type}")
    factor, offset = 1.0, 0.0
    if fs == "Real" and fd == "Real" and cs.unit and cd.unit and cs.unit != cd.unit:
        if not same_unit(units, cs.unit, cd.unit, dimension_only=True):
            raise SspError(f"{where}: unit {cs.unit!r} does not match {cd.unit!r}")
        if ce.get("suppressUnitConversion", "false") not in ("true", "1"):
            (_, fa, oa), (_, fb, ob) = units[cs.unit], units[cd.unit]
            factor, offset = fa / fb, (oa - ob) / fb           # value in cs.unit -> SI -> cd.unit
    out: Transform = (factor, offset, None)
    for t in ce:
        if not isinstance(t.tag, str) or etree.QName(t).namespace != SSC_NS:
            continue
        kind = local_name(t)
        if kind == "LinearTransformation":
            if fs not in (None, "Real") or fd not in (None, "Real"):
                raise SspError(f"{where}: a LinearTransformation needs Real connectors ({cs.type} -> {cd.type})")
            lin = (to_float(t.get("factor", "1"), f"{where}: factor"),
                   to_float(t.get("offset", "0"), f"{where}: offset"), None)
            out = compose(out, lin, where)
        elif kind in _MAPPINGS:
            out = compose(out, (1.0, 0.0, (_MAPPINGS[kind], _map_entries(t, _MAPPINGS[kind], where))), where)
        else:
            raise SspError(f"{where}: {kind} is not supported")
    return out


def _map_entries(t, kind: str, where: str) -> tuple:
    conv = {"Boolean": parse_bool, "Integer": int, "Enumeration": str}[kind]
    pairs = []
    for m in t.findall(qname(SSC_NS, "MapEntry")):
        try:
            pairs.append((conv(m.get("source")), conv(m.get("target"))))
        except (TypeError, ValueError):
            raise SspError(f"{located(where, m)}: MapEntry {m.get('source')!r} -> {m.get('target')!r} "
                           f"is not a {kind} mapping") from None
    return tuple(pairs)


def _trace(edges, node, where: str):
    """Follow drivers from ``node`` back to a component output or an undriven
    system connector: ``(end node, transform from it to node, where)``."""
    transform, seen, last_where = IDENTITY, {node}, where
    while node in edges:
        src, tr, w = edges[node]
        transform, last_where = compose(tr, transform, w), w
        if src[0] == "c" or src not in edges:
            return src, transform, last_where
        if src in seen:
            raise SspError(f"{w}: the connections through system connectors form a loop")
        seen.add(src)
        node = src
    return node, transform, last_where


def _chain_converts(edges, node, converted: set) -> bool:
    """Whether a connection of the chain driving ``node`` converts units."""
    seen = set()
    while node in edges and node not in seen:
        if node in converted:
            return True
        seen.add(node)
        node = edges[node][0]
    return False


def _resolve(flat: Flat, edges) -> None:
    for dst in [d for d in edges if d[0] == "c"]:
        src, (f, o, m), where = _trace(edges, dst, "")
        if src[0] == "c":
            flat.connections.append(ConnectionDesc(src[1], src[2], dst[1], dst[2], f, o, m,
                                                   _chain_converts(edges, dst, flat.converted)))
            continue
        port = _port(flat, src)
        port.targets.append((dst[1], dst[2], f, o, m))
    for (path, name), c in flat.sys_connectors.items():
        node = ("s", path, name)
        hname = join(path, name)
        if c.kind in _SINK:
            port = _port(flat, node) if node not in edges else None
            if port is not None and not port.targets:
                flat.warnings.append(f"system {c.kind} {hname!r} is connected to no component")
        elif node in edges:                                      # an output of a system: shown in results
            src, (f, o, m), where = _trace(edges, node, "")
            if m is not None and m[0] == "Enumeration":
                raise SspError(f"{where}: system output {hname!r} through an EnumerationMapping "
                               "is not supported")
            if src[0] != "c":
                raise SspError(f"{where}: system output {hname!r} is fed straight from system "
                               f"connector {join(src[1], src[2])!r}, with no component between (not supported)")
            flat.ports[hname] = SystemPort(hname, c.kind, c.type, c.unit, source=(src[1], src[2], f, o, m))
        elif c.kind != "calculatedParameter":
            flat.warnings.append(f"system output {hname!r} is driven by no component (not recorded)")


def _port(flat: Flat, node) -> SystemPort:
    hname = join(node[1], node[2])
    if hname not in flat.ports:
        c = flat.sys_connectors[(node[1], node[2])]
        if c.kind not in _SINK:
            raise SspError(f"system connector {hname!r} of kind {c.kind!r} drives component inputs but is "
                           "fed by nothing")
        flat.ports[hname] = SystemPort(hname, c.kind, c.type, c.unit)
    return flat.ports[hname]


def port_value(value, f: float, o: float, m: Optional[tuple]):
    """A value through a connection's transformation (a mapping passes values it does not list)."""
    if m is not None:
        return dict(m[1]).get(value, value)
    if (f, o) != (1.0, 0.0):
        return f * float(value) + o
    return value


def pass_port_values(ports: Dict[str, SystemPort], port_values: Dict[str, object], values: Dict,
                     sources: Dict) -> None:
    """Give every component variable fed by a system input or parameter
    connector the value bound to that connector (through the connection's
    transformation); it overrides the variable's own bindings, which are at
    a lower level of the hierarchy."""
    for name, value in port_values.items():
        port = ports.get(name)
        for comp, var, f, o, m in (port.targets if port is not None else ()):
            values[(comp, var)] = port_value(value, f, o, m)
            sources[(comp, var)] = f"system connector {name}"
