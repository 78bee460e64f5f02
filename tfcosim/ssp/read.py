"""Reading an SSP 1.0 or 2.0 package (archive, folder or bare ``.ssd``) into a SystemDescription.

:func:`read_ssp` validates the SSD against the schema of its version, then reads,
each in a function of its own: the units, the components (FMU sources,
connectors, ``osp:StepSizeHint``), the experiment (start and stop time,
``osp:FixedStepAlgorithm`` base step), the connections (direction, types,
units, linear transformations, one driver per input) and the parameter
values (component bindings, system bindings, then the chosen parameter
sets). Every problem raises :class:`~tfcosim.ssp.model.SspError` with one
line naming the file, the element and the value.
"""
from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

from lxml import etree

from .model import (FMU_MIME, OSP_ANNOTATION_TYPE, SINK_KINDS, SOURCE_KINDS, SSC_NS, SSD_NAME, SSD_NS,
                    SSV_NS, VALUE_TYPES, BASE_UNITS, ComponentDesc, type_family, ConnectionDesc, ConnectorDesc, PathLike,
                    SspError, SystemDescription)
from .package import Package, open_package
from .params import Binder, read_parameter_set, resolve_parameter_set, same_unit
from .schema import load_checked
from .xmltools import annotation_children, local_name, located, qname, resource_path, to_float, to_positive

__all__ = ["read_ssp", "list_parameter_sets", "read_units", "read_connectors"]

#: unit name -> (exponents of the base units, factor, offset)
Units = Dict[str, Tuple[Tuple[int, ...], float, float]]


def read_units(root, label: str) -> Units:
    """``ssd:Units``: unit name -> (base-unit exponents, factor, offset)."""
    units = {}
    for ue in root.findall(f"{qname(SSD_NS, 'Units')}/{qname(SSC_NS, 'Unit')}"):
        name = ue.get("name")
        if name in units:
            raise SspError(f"{located(label, ue)}: unit {name!r} defined twice")
        be = ue.find(qname(SSC_NS, "BaseUnit"))
        exps = tuple(int(be.get(k, "0")) for k in BASE_UNITS)
        units[name] = (exps, float(be.get("factor", "1")), float(be.get("offset", "0")))
    return units


def read_connectors(comp_el, comp_name: str, units: Units, label: str) -> List[ConnectorDesc]:
    """The ``ssd:Connector`` elements of a component (unique names, known units)."""
    out: List[ConnectorDesc] = []
    names = set()
    for ce in comp_el.findall(f"{qname(SSD_NS, 'Connectors')}/{qname(SSD_NS, 'Connector')}"):
        name = ce.get("name")
        where = f"{located(label, ce)}: component {comp_name!r} connector {name!r}"
        if name in names:
            raise SspError(f"{where}: duplicate connector name")
        names.add(name)
        te = next((ch for ch in ce if isinstance(ch.tag, str)
                   and etree.QName(ch).namespace == SSC_NS and local_name(ch) in VALUE_TYPES), None)
        type_ = local_name(te) if te is not None else None
        unit = te.get("unit") if (te is not None and type_family(type_) == "Real") else None
        if unit is not None and unit not in units:
            raise SspError(f"{where}: unit {unit!r} is not defined in ssd:Units")
        out.append(ConnectorDesc(name, ce.get("kind"), type_, unit))
    return out


def read_ssp(path: PathLike,
             parameter_set: Union[None, PathLike, Sequence[PathLike]] = None,
             *, extract_dir: Optional[PathLike] = None) -> SystemDescription:
    """Read an SSP 1.0 or 2.0 package into a :class:`SystemDescription`.

    ``path`` is a ``.ssp`` archive (unpacked into ``extract_dir``, or a new
    temporary directory the caller owns), an unpacked directory holding
    ``SystemStructure.ssd``, or a bare ``.ssd`` file beside its
    ``resources/``.

    Parameter values are collected in this order, later ones overriding:
    component-level ``ssd:ParameterBindings`` (bare names), system-level
    bindings (``component.variable`` names, or a ``prefix``), then each
    ``parameter_set``: the name of an ``.ssv`` in the package (with or
    without ``resources/`` and ``.ssv``, or its ``ParameterSet`` name) or a
    filesystem path, holding system-level names. A sequence applies several
    sets in order; ``"default"`` adds nothing (unless the package holds a
    file of that name).

    Raises :class:`SspError` (one line) for every malformed or inconsistent
    input.
    """
    package = open_package(path, extract_dir)
    label = package.label_for(SSD_NAME) if package.kind == "archive" else str(package.ssd_file)
    warnings: List[str] = []
    root = load_checked(package.ssd_file.read_bytes(), label, SSD_NS,
                        "SystemStructureDescription", lenient=True, warnings=warnings).getroot()
    units = read_units(root, label)
    system = root.find(qname(SSD_NS, "System"))
    components, comp_elements = _components(system, package, units, label)
    start_time, stop_time, base_step = _experiment(root, label)
    _check_step_ratios(components.values(), base_step, label)
    connections, conn_warnings = _connections(system, components, units, label)
    warnings += conn_warnings
    binder = _bind_parameters(system, comp_elements, components, package, units, label, parameter_set)
    warnings += binder.warnings
    return SystemDescription(
        name=root.get("name"), components=list(components.values()), connections=connections,
        parameters=binder.values, base_step=base_step, start_time=start_time,
        stop_time=stop_time, extract_dir=package.root_dir, ssd_path=package.ssd_file,
        units=units, parameter_sources=binder.sources, warnings=warnings,
        description=root.get("description"))


def _components(system, package: Package, units: Units, label: str):
    """``({name: ComponentDesc}, [(name, element)])`` of ``ssd:Elements`` (a flat
    system of FMU components whose sources are in the package)."""
    components: Dict[str, ComponentDesc] = {}
    comp_elements = []
    elements = system.find(qname(SSD_NS, "Elements"))
    for el in (elements if elements is not None else []):
        if not isinstance(el.tag, str):
            continue
        kind = local_name(el)
        name = el.get("name")
        if kind != "Component":
            raise SspError(f"{located(label, el)}: {kind} {name!r} is not supported "
                           "(only a flat system of FMU components)")
        where = f"{located(label, el)}: component {name!r}"
        if name in components:
            raise SspError(f"{where}: duplicate component name")
        type_ = el.get("type", FMU_MIME)
        if type_ != FMU_MIME:
            raise SspError(f"{where}: type {type_!r} is not supported (only {FMU_MIME})")
        source = resource_path(el.get("source"), where)
        if not package.exists(source):
            raise SspError(f"{where}: source {el.get('source')!r} not found in "
                           f"{package.kind} {package.label}")
        step = None
        for ch in annotation_children(el.find(qname(SSD_NS, "Annotations")), OSP_ANNOTATION_TYPE):
            if local_name(ch) == "StepSizeHint":
                step = to_positive(ch.get("value"), f"{where}: osp:StepSizeHint value")
        components[name] = ComponentDesc(
            name=name, source=source, type=type_, step_size=step,
            connectors=read_connectors(el, name, units, label),
            description=el.get("description"))
        comp_elements.append((name, el))
    return components, comp_elements


def _experiment(root, label: str) -> Tuple[float, Optional[float], Optional[float]]:
    """``(start time, stop time, base step)`` of ``ssd:DefaultExperiment`` (s);
    the base step is the ``osp:FixedStepAlgorithm`` ``baseStepSize``."""
    start_time, stop_time, base_step = 0.0, None, None
    exp = root.find(qname(SSD_NS, "DefaultExperiment"))
    if exp is None:
        return start_time, stop_time, base_step
    where = located(label, exp) + ": DefaultExperiment"
    if exp.get("startTime") is not None:
        start_time = to_float(exp.get("startTime"), f"{where} startTime")
    if exp.get("stopTime") is not None:
        stop_time = to_float(exp.get("stopTime"), f"{where} stopTime")
    bad_stop = stop_time is not None and not (math.isfinite(stop_time)
                                              and stop_time > start_time)
    if not math.isfinite(start_time) or bad_stop:
        raise SspError(f"{where}: startTime={exp.get('startTime')!r} "
                       f"stopTime={exp.get('stopTime')!r} is not a finite, increasing interval")
    for ch in annotation_children(exp.find(qname(SSD_NS, "Annotations")), OSP_ANNOTATION_TYPE):
        if local_name(ch) != "Algorithm":
            continue
        for alg in ch:
            if not isinstance(alg.tag, str):
                continue
            if local_name(alg) != "FixedStepAlgorithm":
                raise SspError(f"{located(label, alg)}: osp algorithm {local_name(alg)!r} "
                               "is not supported (only FixedStepAlgorithm)")
            base_step = to_positive(alg.get("baseStepSize"),
                                    f"{located(label, alg)}: osp:FixedStepAlgorithm baseStepSize")
    return start_time, stop_time, base_step


def _check_step_ratios(components, base_step: Optional[float], label: str) -> None:
    """Every step-size hint must be a whole multiple (>= 1) of the base step."""
    if base_step is None:
        return
    for comp in components:
        if comp.step_size is None:
            continue
        ratio = comp.step_size / base_step
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise SspError(f"{label}: component {comp.name!r}: step size {comp.step_size!r} "
                           f"is not a whole multiple of the base step {base_step!r}")


def _connections(system, components: Dict[str, ComponentDesc], units: Units, label: str):
    """``([ConnectionDesc], warnings)`` of ``ssd:Connections``; connections to
    system connectors are left out with a warning."""
    warnings: List[str] = []
    connections: List[ConnectionDesc] = []
    driven: Dict[Tuple[str, str], str] = {}
    conns_el = system.find(qname(SSD_NS, "Connections"))
    for ce in (conns_el.findall(qname(SSD_NS, "Connection")) if conns_el is not None else []):
        se, sc, ee, ec = (ce.get("startElement"), ce.get("startConnector"),
                          ce.get("endElement"), ce.get("endConnector"))
        text = f"{se or '(system)'}.{sc} -> {ee or '(system)'}.{ec}"
        where = f"{located(label, ce)}: connection {text}"
        if se is None or ee is None:
            warnings.append(f"{where}: connection to a system connector ignored")
            continue
        conn = _connection(ce, where, components, units)
        if (conn.end_element, conn.end_connector) in driven:
            raise SspError(f"{where}: input {conn.end_element}.{conn.end_connector} is already "
                           f"driven by {driven[(conn.end_element, conn.end_connector)]}")
        driven[(conn.end_element, conn.end_connector)] = f"{conn.start_element}.{conn.start_connector}"
        connections.append(conn)
    return connections, warnings


def _connection(ce, where: str, components: Dict[str, ComponentDesc], units: Units) -> ConnectionDesc:
    """One connection between component connectors, turned to run from the
    output to the input, with its types and units checked."""
    se, sc, ee, ec = (ce.get("startElement"), ce.get("startConnector"),
                      ce.get("endElement"), ce.get("endConnector"))
    ends = []
    for elem, conn in ((se, sc), (ee, ec)):
        if elem not in components:
            raise SspError(f"{where}: unknown component {elem!r}")
        try:
            ends.append(components[elem].connector(conn))
        except KeyError:
            raise SspError(f"{where}: component {elem!r} has no connector {conn!r}") from None
    a, b = ends
    if a.kind in SOURCE_KINDS + ("inout",) and b.kind in SINK_KINDS + ("inout",):
        pass
    elif b.kind in SOURCE_KINDS and a.kind in SINK_KINDS + ("inout",):
        se, sc, ee, ec = ee, ec, se, sc
    else:
        raise SspError(f"{where}: connects kind {a.kind!r} to kind {b.kind!r} "
                       "(one end must be an output, the other an input)")
    if a.type and b.type and type_family(a.type) != type_family(b.type):
        raise SspError(f"{where}: type {a.type} does not match {b.type}")
    if type_family(a.type) == "Real" and type_family(b.type) == "Real" and a.unit and b.unit \
            and not same_unit(units, a.unit, b.unit):
        raise SspError(f"{where}: unit {a.unit!r} does not match {b.unit!r}")
    factor, offset = 1.0, 0.0
    for t in ce:
        if not isinstance(t.tag, str) or etree.QName(t).namespace != SSC_NS:
            continue
        if local_name(t) != "LinearTransformation":
            raise SspError(f"{where}: {local_name(t)} is not supported")
        factor = to_float(t.get("factor", "1"), f"{where}: factor")
        offset = to_float(t.get("offset", "0"), f"{where}: offset")
    return ConnectionDesc(se, sc, ee, ec, factor, offset)


def _bind_parameters(system, comp_elements, components, package: Package, units: Units, label: str,
                     parameter_set) -> Binder:
    """Parameter values in order, later ones overriding: component-level
    bindings, system-level bindings, then each chosen parameter set."""
    binder = Binder(components, package, units)
    bindings = f"{qname(SSD_NS, 'ParameterBindings')}/{qname(SSD_NS, 'ParameterBinding')}"
    for name, el in comp_elements:
        for be in el.findall(bindings):
            binder.binding(be, label, name)
    for be in system.findall(bindings):
        binder.binding(be, label, None)
    if parameter_set is None:
        return binder
    specs = [parameter_set] if isinstance(parameter_set, (str, os.PathLike)) else list(parameter_set)
    for spec in specs:
        found = resolve_parameter_set(spec, package)
        if found is None:
            continue
        data, set_label = found
        set_root = load_checked(data, set_label, SSV_NS, "ParameterSet", lenient=True,
                                warnings=binder.warnings).getroot()
        binder.apply(read_parameter_set(set_root, set_label), set_label, None)
    return binder


def list_parameter_sets(path: PathLike) -> List[Tuple[str, str, str]]:
    """``(name, file, description)`` of every ``.ssv`` file in a package or folder.

    ``path`` is an archive, an unpacked directory, a bare ``.ssd`` or any
    folder of ``.ssv`` files (e.g. ``ssp/parameters``).
    """
    src = Path(path)
    if src.is_dir():
        files = sorted(src.rglob("*.ssv"))
        base = src
    else:
        with tempfile.TemporaryDirectory(prefix="tfcosim_ssp_") as tmp:
            package = open_package(src, tmp)
            return [_set_info(package.path(rel), rel) for rel in package.resource_files()]
    return [_set_info(f, f.relative_to(base).as_posix()) for f in files]


def _set_info(path: Path, rel: str) -> Tuple[str, str, str]:
    root = load_checked(path.read_bytes(), rel, SSV_NS, "ParameterSet").getroot()
    return root.get("name"), rel, root.get("description") or ""

