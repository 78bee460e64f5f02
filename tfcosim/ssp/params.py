"""Parameter values: SSV parameter sets, SSM mappings, and binding them to components.

:func:`read_parameter_set` reads an ``ssv:ParameterSet`` into typed
:class:`Param` values, :func:`read_mapping` an ``ssm:ParameterMapping``;
:class:`Binder` applies ``ssd:ParameterBinding`` elements and chosen
parameter sets, in order, into one ``{(component, variable): value}`` dict
(checking each value against its connector's type and unit);
:func:`resolve_parameter_set` finds a set named on the command line.
"""
from __future__ import annotations

import dataclasses
import math
import posixpath
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from lxml import etree

from .model import (DEFAULT_PARAMETER_SET, PARAMETER_MAPPING_MIME, PARAMETER_SET_MIME, SSC_NS,
                    SSD_NS, SSM_NS, SSV_NS, VALUE_TYPES, ComponentDesc, PathLike, SspError, type_family)
from .package import Package
from .schema import load_checked
from .xmltools import PARSER, local_name, located, qname, resource_path, to_float

__all__ = ["Param", "parse_bool", "typed_value", "read_parameter_set", "read_mapping", "check_type",
           "same_unit", "Binder", "resolve_parameter_set"]

# --------------------------------------------------------------------------
@dataclasses.dataclass
class Param:
    name: str
    type: str
    value: Any
    unit: Optional[str]
    line: Optional[int]


def parse_bool(text: str) -> bool:
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise ValueError(text)


def typed_value(type_: str, text: str) -> Any:
    family = type_family(type_)
    if family == "Real":
        return float(text)
    if family == "Integer":
        return int(text)
    if type_ == "Boolean":
        return parse_bool(text)
    if type_ == "Binary":
        return bytes.fromhex(text)
    return text                      # String, Enumeration (item name)


def read_parameter_set(root, label: str, warnings: Optional[List[str]] = None) -> List[Param]:
    """The parameters of an ``ssv:ParameterSet``. A name given twice is an
    error, or with ``warnings`` a warning there (the later value wins)."""
    params = []
    seen = set()
    for pe in root.findall(f"{qname(SSV_NS, 'Parameters')}/{qname(SSV_NS, 'Parameter')}"):
        name = pe.get("name")
        if name in seen:
            if warnings is None:
                raise SspError(f"{located(label, pe)}: duplicate parameter {name!r}")
            warnings.append(f"{located(label, pe)}: duplicate parameter {name!r} (the later value is used)")
        seen.add(name)
        ve = next((ch for ch in pe if isinstance(ch.tag, str)
                   and etree.QName(ch).namespace == SSV_NS and local_name(ch) in VALUE_TYPES), None)
        if ve is None:
            raise SspError(f"{located(label, pe)}: parameter {name!r} has no value")
        type_ = local_name(ve)
        text = ve.get("value")
        if text is None:
            raise SspError(f"{located(label, pe)}: parameter {name!r}: array values (ssv:Value) are not supported")
        try:
            value = typed_value(type_, text)
        except (TypeError, ValueError):
            raise SspError(f"{located(label, pe)}: parameter {name!r}: {text!r} is not a valid "
                           f"{type_} value") from None
        if type_family(type_) == "Real" and not math.isfinite(value):
            raise SspError(f"{located(label, pe)}: parameter {name!r}: {text!r} is not finite")
        params.append(Param(name, type_family(type_), value,
                            ve.get("unit") if type_family(type_) == "Real" else None, pe.sourceline))
    return params


def read_mapping(root, label: str) -> Dict[str, Tuple[str, Optional[Callable[[Any], Any]]]]:
    """ssm:ParameterMapping -> {source name: (target name, transformation)}."""
    out: Dict[str, Tuple[str, Optional[Callable[[Any], Any]]]] = {}
    for entry in root.findall(qname(SSM_NS, "MappingEntry")):
        transform: Optional[Callable[[Any], Any]] = None
        for t in entry:
            if not isinstance(t.tag, str) or etree.QName(t).namespace != SSC_NS:
                continue
            kind = local_name(t)
            if kind == "LinearTransformation":
                factor = to_float(t.get("factor", "1"), f"{located(label, t)}: factor")
                offset = to_float(t.get("offset", "0"), f"{located(label, t)}: offset")
                transform = (lambda f, o: (lambda x: f * float(x) + o))(factor, offset)
            elif kind in ("BooleanMappingTransformation", "IntegerMappingTransformation",
                          "EnumerationMappingTransformation"):
                conv = {"BooleanMappingTransformation": parse_bool,
                        "IntegerMappingTransformation": int,
                        "EnumerationMappingTransformation": str}[kind]
                table = {conv(m.get("source")): conv(m.get("target"))
                         for m in t.findall(qname(SSC_NS, "MapEntry"))}
                transform = (lambda tb: (lambda x: tb.get(x, x)))(table)
            else:
                raise SspError(f"{located(label, t)}: parameter mapping transformation "
                               f"{kind} is not supported")
        out[entry.get("source")] = (entry.get("target"), transform)
    return out



def check_type(comp: ComponentDesc, name: str, p: Param, where: str, units) -> Any:
    """Coerce a parameter value to the type of the matching connector, if any."""
    try:
        conn = comp.connector(name)
    except KeyError:
        return p.value
    ctype = type_family(conn.type)
    if ctype is None or ctype == p.type:
        if ctype == "Real" and p.unit and conn.unit and p.unit != conn.unit \
                and not same_unit(units, p.unit, conn.unit):
            raise SspError(f"{where}: parameter {comp.name}.{name} has unit {p.unit!r}, "
                           f"connector has unit {conn.unit!r}")
        return p.value
    if ctype == "Real" and p.type == "Integer":
        return float(p.value)
    raise SspError(f"{where}: parameter {comp.name}.{name} is {p.type}, "
                   f"connector is {conn.type}")


def same_unit(units, a: str, b: str, dimension_only: bool = False) -> bool:
    """Whether units ``a`` and ``b`` are the same (by name or definition), or
    with ``dimension_only`` of the same dimension (convertible by factor and offset)."""
    if a == b:
        return True
    if a not in units or b not in units:
        return False
    return units[a][0] == units[b][0] if dimension_only else units[a] == units[b]


class Binder:
    """Applies parameter bindings in order into one dict, later ones
    overriding: ``values`` for component variables, ``port_values`` for
    system connectors (hierarchical names). ``strict``: a name that matches
    no component or system connector, or a name given twice in one set, is
    an error; otherwise a warning in ``warnings`` (the standard ignores
    names that match nothing)."""

    def __init__(self, components: Dict[str, ComponentDesc], package: Package, units,
                 sys_connectors: Optional[Dict[Tuple[str, str], Any]] = None, strict: bool = True):
        self.components = components
        self.package = package
        self.units = units
        self.strict = strict
        #: hierarchical name -> ConnectorDesc of every system connector
        self.sys_connectors = {(f"{p}.{n}" if p else n): c for (p, n), c in (sys_connectors or {}).items()}
        self.values: Dict[Tuple[str, str], Any] = {}
        self.sources: Dict[Tuple[str, str], str] = {}
        self.port_values: Dict[str, Any] = {}
        #: schema deviations accepted and names ignored (one line each)
        self.warnings: List[str] = []

    def _resolve_system_name(self, name: str, where: str):
        """``(component, variable)``, ``(None, system connector)``, or None (ignored, warned)."""
        if name in self.sys_connectors:
            return None, name
        best = None
        for cname in self.components:
            if name.startswith(cname + ".") and (best is None or len(cname) > len(best)):
                best = cname
        if best is not None:
            return best, name[len(best) + 1:]
        head = name.split(".", 1)[0] if "." in name else name
        if "." not in name:
            msg = (f"{where}: parameter {name!r} names no component (a system-level "
                   "parameter set needs 'component.variable' names)")
        else:
            msg = (f"{where}: parameter {name!r} is for unknown component {head!r} "
                   f"(components: {', '.join(self.components)})")
        if self.strict:
            raise SspError(msg)
        self.warnings.append(msg + " (ignored)")
        return None

    def apply(self, params: Sequence[Param], label: str, component: Optional[str],
              prefix: str = "", mapping=None, scope: str = "") -> None:
        """Bind ``params``: to ``component`` (bare names), else relative to the
        system at path ``scope`` (``component.variable`` or connector names)."""
        for p in params:
            where = f"{label}: line {p.line}" if p.line else label
            name = prefix + p.name
            value_param = p
            if mapping and name in mapping:
                target, transform = mapping[name]
                name = target
                if transform is not None:
                    value_param = dataclasses.replace(p, value=transform(p.value))
            if component is None:
                found = self._resolve_system_name(f"{scope}.{name}" if scope else name, where)
                if found is None:
                    continue
                cname, var = found
            else:
                cname, var = component, name
            if cname is None:                                   # a system connector
                conn = self.sys_connectors[var]
                holder = ComponentDesc(var.rsplit(".", 1)[0] if "." in var else "(system)", "", "", None, [conn])
                self.port_values[var] = check_type(holder, conn.name, value_param, where, self.units)
                continue
            comp = self.components[cname]
            value = check_type(comp, var, value_param, where, self.units)
            self.values[(cname, var)] = value
            self.sources[(cname, var)] = label

    def binding(self, el, label: str, component: Optional[str], scope: str = "") -> None:
        """One ``ssd:ParameterBinding`` of ``component``, or of the system at path ``scope``."""
        what = f"component {component!r}" if component else (f"system {scope!r}" if scope else "system")
        where = f"{located(label, el)}: {what} ParameterBinding"
        type_ = el.get("type", PARAMETER_SET_MIME)
        if type_ != PARAMETER_SET_MIME:
            raise SspError(f"{where}: type {type_!r} is not supported "
                           f"(only {PARAMETER_SET_MIME})")
        if el.get("sourceBase", "SSD") != "SSD":
            raise SspError(f"{where}: sourceBase={el.get('sourceBase')!r} is not supported")
        prefix = el.get("prefix", "")
        mapping = None
        me = el.find(qname(SSD_NS, "ParameterMapping"))
        if me is not None:
            if me.get("type", PARAMETER_MAPPING_MIME) != PARAMETER_MAPPING_MIME:
                raise SspError(f"{where}: ParameterMapping type {me.get('type')!r} "
                               "is not supported")
            if me.get("source"):
                rel = resource_path(me.get("source"), where)
                data = self.package.read(rel, f"{where}: mapping source")
                rlabel = self.package.label_for(rel)
                mapping = read_mapping(load_checked(data, rlabel, SSM_NS, "ParameterMapping", lenient=True,
                                                    warnings=self.warnings).getroot(), rlabel)
            else:
                inline = me.find(qname(SSM_NS, "ParameterMapping"))
                mapping = read_mapping(inline, label) if inline is not None else {}
        if el.get("source"):
            rel = resource_path(el.get("source"), where)
            data = self.package.read(rel, f"{where}: source")
            rlabel = self.package.label_for(rel)
            root = load_checked(data, rlabel, SSV_NS, "ParameterSet", lenient=True,
                                warnings=self.warnings).getroot()
            self.apply(read_parameter_set(root, rlabel, None if self.strict else self.warnings), rlabel,
                       component, prefix, mapping, scope)
            return
        pv = el.find(qname(SSD_NS, "ParameterValues"))
        if pv is None:
            return
        inline = pv.find(qname(SSV_NS, "ParameterSet"))
        if inline is None:
            raise SspError(f"{where}: ParameterValues holds no ssv:ParameterSet")
        self.apply(read_parameter_set(inline, label, None if self.strict else self.warnings), label,
                   component, prefix, mapping, scope)


def resolve_parameter_set(spec: PathLike, package: Package) -> Optional[Tuple[bytes, str]]:
    """Content and label of a chosen parameter set; None for "default" (the
    package's own bindings) unless the package has a file of that name."""
    path = Path(spec)
    if path.is_file():
        return path.read_bytes(), str(path)
    text = str(spec)
    candidates = [text, f"resources/{text}", f"{text}.ssv", f"resources/{text}.ssv"]
    for rel in candidates:
        try:
            norm = resource_path(rel, "parameter set")
        except SspError:
            continue
        if package.exists(norm):
            return package.read(norm, "parameter set"), package.label_for(norm)
    if text == DEFAULT_PARAMETER_SET:
        return None
    available = []
    for rel in package.resource_files():
        stem = posixpath.splitext(posixpath.basename(rel))[0]
        try:
            root = etree.fromstring(package.path(rel).read_bytes(), PARSER)
        except etree.XMLSyntaxError:
            continue
        set_name = root.get("name")
        if text in (set_name, stem):
            return package.path(rel).read_bytes(), package.label_for(rel)
        available.append(stem)
    raise SspError(f"parameter set {text!r} not found as a file or in {package.kind} "
                   f"{package.label} (available: {', '.join(available) or 'none'})")

