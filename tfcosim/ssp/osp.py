"""libcosim's own configuration format: an ``OspSystemStructure.xml`` equal to an SSP.

:func:`write_osp_system_structure` writes the OSP-IS system structure of a
:class:`~tfcosim.ssp.model.SystemDescription` (FMUs, step sizes, parameter
values as initial values, connections, linear transformations as OSP
functions); :func:`validate_osp_system_structure` checks one against the
XSD that libcosim embeds (read out of libcosimpy's shared library by
:func:`osp_system_structure_xsd`).
"""
from __future__ import annotations

import functools
import importlib.util
import os
import posixpath
from pathlib import Path
from typing import Any, List, Optional
from urllib.parse import quote

from lxml import etree

from tfcosim.util.files import atomic_write

from .model import OSP_SYSTEM_STRUCTURE_NS, ComponentDesc, PathLike, Source, SspError, SystemDescription
from .xmltools import parse_xml, qname, read_source

__all__ = ["write_osp_system_structure", "osp_system_structure_xsd", "validate_osp_system_structure"]


def _fmt_real(value: float) -> str:
    return repr(float(value))


def _value_kind(comp: ComponentDesc, var: str, value: Any) -> str:
    try:
        t = comp.connector(var).type
    except KeyError:
        t = None
    if t in ("Real", "Integer", "Boolean", "String"):
        return t
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    if isinstance(value, float):
        return "Real"
    if isinstance(value, str):
        return "String"
    raise SspError(f"parameter {comp.name}.{var}: value {value!r} has no OSP type")


def _uri_from(base_dir: Path, target: Path) -> str:
    try:
        rel = os.path.relpath(target.resolve(), base_dir.resolve())
    except ValueError:              # other drive (Windows)
        return target.resolve().as_uri()
    return quote(Path(rel).as_posix(), safe="/._-~")


def write_osp_system_structure(desc: SystemDescription, out_path: PathLike,
                               fmu_dir: Optional[PathLike] = None, *,
                               check_exists: bool = True) -> Path:
    """Write the libcosim ``OspSystemStructure.xml`` equivalent of ``desc``.

    FMUs are referenced as ``fmu_dir/<source file name>`` (default: the files
    in ``desc.extract_dir``), relative to the output file's folder. Parameter
    values become ``InitialValues``; step-size hints become ``stepSize``.
    Connection linear transformations become OSP ``LinearTransformation``
    functions.
    """
    out = Path(out_path)
    _check_expressible(desc)
    root = etree.Element(qname(OSP_SYSTEM_STRUCTURE_NS, "OspSystemStructure"),
                         nsmap={None: OSP_SYSTEM_STRUCTURE_NS})
    root.set("version", "0.1")
    _sub(root, "StartTime").text = _fmt_real(desc.start_time)
    if desc.stop_time is not None:
        _sub(root, "EndTime").text = _fmt_real(desc.stop_time)
    _sub(root, "BaseStepSize").text = _fmt_real(desc.base_step)
    _sub(root, "Algorithm").text = "fixedStep"
    _simulators(root, desc, out, fmu_dir, check_exists)
    _connections(root, desc)
    data = b'<?xml version="1.0" encoding="UTF-8"?>\n' + etree.tostring(
        root, encoding="UTF-8", pretty_print=True)
    atomic_write(out, lambda fh: fh.write(data), mode="wb")
    return out


def _sub(parent, tag, **attrib):
    return etree.SubElement(parent, qname(OSP_SYSTEM_STRUCTURE_NS, tag), **attrib)


def _check_expressible(desc: SystemDescription) -> None:
    """What OspSystemStructure cannot say is an error, never dropped."""
    mapped = [c for c in desc.connections if getattr(c, "mapping", None)]
    if mapped:
        c = mapped[0]
        raise SspError(f"connection {c.start_element}.{c.start_connector} -> {c.end_element}.{c.end_connector}: "
                       f"a {c.mapping[0]} mapping has no OspSystemStructure form")
    if getattr(desc, "ports", None):
        raise SspError(f"system connector {next(iter(desc.ports))!r}: system connectors have no "
                       "OspSystemStructure form")
    if desc.base_step is None:
        raise SspError(f"system {desc.name!r}: no base step size (osp:FixedStepAlgorithm) "
                       "to write as BaseStepSize")


def _simulators(root, desc: SystemDescription, out: Path, fmu_dir, check_exists: bool) -> None:
    """One ``Simulator`` per component: its FMU, step size and initial values."""
    sims = _sub(root, "Simulators")
    for comp in desc.components:
        fmu = (Path(fmu_dir) / posixpath.basename(comp.source)) if fmu_dir is not None \
            else desc.component_path(comp.name)
        if check_exists and not fmu.is_file():
            raise SspError(f"component {comp.name!r}: FMU {fmu} not found")
        sim = _sub(sims, "Simulator", name=comp.name, source=_uri_from(out.parent, fmu))
        if comp.step_size is not None:
            sim.set("stepSize", _fmt_real(comp.step_size))
        params = desc.component_parameters(comp.name)
        if params:
            ivs = _sub(sim, "InitialValues")
            for var, value in params.items():
                kind = _value_kind(comp, var, value)
                iv = _sub(ivs, "InitialValue", variable=var)
                if kind == "Real":
                    text = _fmt_real(value)
                elif kind == "Boolean":
                    text = "true" if value else "false"
                elif kind == "Integer":
                    text = str(int(value))
                else:
                    text = str(value)
                _sub(iv, kind, value=text)


def _connections(root, desc: SystemDescription) -> None:
    """Plain connections, and those with a linear transformation through an
    OSP ``LinearTransformation`` function."""
    transformed = [c for c in desc.connections if (c.factor, c.offset) != (1.0, 0.0)]
    if transformed:
        funcs = _sub(root, "Functions")
        for i, c in enumerate(transformed):
            _sub(funcs, "LinearTransformation", name=f"linear_transformation_{i}",
                 factor=_fmt_real(c.factor), offset=_fmt_real(c.offset))
    if not desc.connections:
        return
    conns = _sub(root, "Connections")
    i = 0
    for c in desc.connections:
        if (c.factor, c.offset) == (1.0, 0.0):
            vc = _sub(conns, "VariableConnection")
            _sub(vc, "Variable", simulator=c.start_element, name=c.start_connector)
            _sub(vc, "Variable", simulator=c.end_element, name=c.end_connector)
            continue
        fname = f"linear_transformation_{i}"
        i += 1
        sc = _sub(conns, "SignalConnection")
        _sub(sc, "Variable", simulator=c.start_element, name=c.start_connector)
        _sub(sc, "Signal", function=fname, name="in")
        sc = _sub(conns, "SignalConnection")
        _sub(sc, "Variable", simulator=c.end_element, name=c.end_connector)
        _sub(sc, "Signal", function=fname, name="out")


@functools.lru_cache(maxsize=None)
def osp_system_structure_xsd() -> Optional[bytes]:
    """The OspSystemStructure XSD that libcosim embeds and validates against,
    read out of libcosimpy's ``libcosimc`` shared library; None if unavailable."""
    spec = importlib.util.find_spec("libcosimpy")
    if spec is None or not spec.submodule_search_locations:
        return None
    for lib in sorted(Path(list(spec.submodule_search_locations)[0]).glob("libcosimc/*cosimc*")):
        data = lib.read_bytes()
        i = data.find(f'targetNamespace="{OSP_SYSTEM_STRUCTURE_NS}"'.encode())
        if i < 0:
            continue
        start = data.rfind(b"<?xml", 0, i)
        end = data.find(b"</xs:schema>", i)
        if start >= 0 and end > 0:
            return data[start:end + len(b"</xs:schema>")]
    return None


def validate_osp_system_structure(path_or_bytes: Source) -> List[str]:
    """Errors of an OspSystemStructure.xml against libcosim's embedded XSD.

    Raises :class:`SspError` when the XSD cannot be found (libcosimpy missing).
    """
    xsd = osp_system_structure_xsd()
    if xsd is None:
        raise SspError("libcosim's OspSystemStructure XSD not found (is libcosimpy installed?)")
    schema = etree.XMLSchema(etree.fromstring(xsd))
    data, label = read_source(path_or_bytes)
    try:
        tree = parse_xml(data, label)
    except SspError as exc:
        return [str(exc)]
    if schema.validate(tree):
        return []
    return [f"line {e.line}: {' '.join(e.message.split())}" for e in schema.error_log]

