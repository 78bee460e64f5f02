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
from .hierarchy import flatten, pass_port_values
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
             *, extract_dir: Optional[PathLike] = None, strict: bool = True) -> SystemDescription:
    """Read an SSP 1.0 or 2.0 package into a :class:`SystemDescription`.

    ``path`` is a ``.ssp`` archive (unpacked into ``extract_dir``, or a new
    temporary directory the caller owns), an unpacked directory holding
    ``SystemStructure.ssd``, or a bare ``.ssd`` file beside its
    ``resources/``. Nested systems are flattened (:mod:`~tfcosim.ssp.hierarchy`):
    components are named by their path (``inner.gain``).

    Parameter values are collected in this order, later ones overriding
    (outer bindings win, as the standard says): component-level
    ``ssd:ParameterBindings`` (bare names), then each system's bindings,
    inner systems first (names relative to that system:
    ``component.variable``, a prefix, or a system connector), then each
    ``parameter_set``: the name of an ``.ssv`` in the package (with or
    without ``resources/`` and ``.ssv``, or its ``ParameterSet`` name) or a
    filesystem path, holding names relative to the top system. A sequence
    applies several sets in order; ``"default"`` adds nothing (unless the
    package holds a file of that name). A value bound to a system connector
    is passed on to the component variables it is connected to.

    ``strict=False``: a parameter name that matches no component or system
    connector, or that a set names twice, is a warning
    (:attr:`SystemDescription.warnings`) instead of an error.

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
    flat = flatten(system, package, units, label, read_connectors)
    components = flat.components
    warnings += flat.warnings
    start_time, stop_time, base_step, step_source = _experiment(root, system, label)
    _check_step_ratios(components.values(), base_step, label)
    binder = _bind_parameters(flat, package, units, label, parameter_set, strict)
    warnings += binder.warnings
    values = dict(binder.values)
    pass_port_values(flat.ports, binder.port_values, values, binder.sources)
    return SystemDescription(
        name=root.get("name"), components=list(components.values()), connections=flat.connections,
        parameters=values, base_step=base_step, start_time=start_time,
        stop_time=stop_time, extract_dir=package.root_dir, ssd_path=package.ssd_file,
        units=units, parameter_sources=binder.sources, warnings=warnings,
        description=root.get("description"), ports=flat.ports, port_values=dict(binder.port_values),
        base_step_source=step_source,
        system_connectors=[f"{p}.{n}" if p else n for p, n in flat.sys_connectors])


#: the annotation type OMSimulator writes its master algorithm under
OMS_ANNOTATION_TYPE = "org.openmodelica"


def _experiment(root, system, label: str):
    """``(start time, stop time, base step, where the step came from)`` of
    ``ssd:DefaultExperiment`` (s) and the step annotations of the tools that
    write one: OSP's ``osp:FixedStepAlgorithm baseStepSize`` in the
    experiment, else OMSimulator's ``oms:FixedStepMaster stepSize`` in the top
    system's (or the experiment's) ``org.openmodelica`` annotation. SSP 2.0
    itself defines no step (its DefaultExperiment has start and stop time only)."""
    start_time, stop_time, base_step, source = 0.0, None, None, None
    exp = root.find(qname(SSD_NS, "DefaultExperiment"))
    if exp is not None:
        where = located(label, exp) + ": DefaultExperiment"
        if exp.get("startTime") is not None:
            start_time = to_float(exp.get("startTime"), f"{where} startTime")
        if exp.get("stopTime") is not None:
            stop_time = to_float(exp.get("stopTime"), f"{where} stopTime")
        bad_stop = stop_time is not None and not (math.isfinite(stop_time) and stop_time > start_time)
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
                source = "osp:FixedStepAlgorithm"
    if base_step is None:
        holders = [system] + ([exp] if exp is not None else [])
        for holder in holders:
            for ann in annotation_children(holder.find(qname(SSD_NS, "Annotations")), OMS_ANNOTATION_TYPE):
                for el in ann.iter():
                    if isinstance(el.tag, str) and local_name(el) == "FixedStepMaster" and base_step is None:
                        base_step = to_positive(el.get("stepSize"),
                                                f"{located(label, el)}: oms:FixedStepMaster stepSize")
                        source = "oms:FixedStepMaster"
    return start_time, stop_time, base_step, source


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


def _bind_parameters(flat, package: Package, units: Units, label: str, parameter_set, strict: bool) -> Binder:
    """Parameter values in order, later ones overriding: in each system,
    inner systems first, the bindings of its components, then its own; then
    each chosen parameter set (names relative to the top system)."""
    binder = Binder(flat.components, package, units, flat.sys_connectors, strict)
    bindings = f"{qname(SSD_NS, 'ParameterBindings')}/{qname(SSD_NS, 'ParameterBinding')}"
    for path, system in flat.systems:                     # inner systems before outer ones
        for name, el, owner in flat.comp_elements:
            if owner == path:
                for be in el.findall(bindings):
                    binder.binding(be, label, name)
        for be in system.findall(bindings):
            binder.binding(be, label, None, path)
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
        binder.apply(read_parameter_set(set_root, set_label, None if strict else binder.warnings),
                     set_label, None)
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

