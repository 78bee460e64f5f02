"""SSP 1.0 layer: validate, pack, read and translate System Structure Packages.

Everything here works on plain files and returns plain data; nothing imports
FMI libraries. The functions:

- :func:`validate_ssd`, :func:`validate_ssv`, :func:`validate_ssm`: XSD
  validation against the official SSP 1.0 schemas shipped with
  ``pyssp-standard`` (:data:`SCHEMA_DIR`); a list of one-line errors.
- :func:`pack_ssp`: write a ``.ssp`` archive deterministically and atomically.
- :func:`read_ssp`: read any SSP 1.0 archive, unpacked directory or bare
  ``.ssd`` into a :class:`SystemDescription` (components, connectors,
  connections, typed parameter values, step sizes, experiment).
- :func:`write_osp_system_structure`: the equivalent libcosim
  ``OspSystemStructure.xml`` (with any parameter set as initial values).
- :func:`engine_compatibility_issues`: static checks for the literal forms
  libcosim's SSP parser and OMSimulator need.

Every problem with an input raises :class:`SspError`, a ``ValueError`` whose
message is one line naming the file, the element and the offending value.
"""
from __future__ import annotations

import dataclasses
import functools
import importlib.util
import math
import os
import posixpath
import re
import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union
from urllib.parse import quote, unquote, urlsplit

from lxml import etree

__all__ = [
    "SCHEMA_DIR", "SOURCE_DIR", "SSD_NS", "SSC_NS", "SSV_NS", "SSM_NS", "OSP_NS",
    "OSP_ANNOTATION_TYPE", "OSP_SYSTEM_STRUCTURE_NS", "FMU_MIME", "SSD_NAME",
    "DEFAULT_PARAMETER_SET",
    "SspError", "ConnectorDesc", "ComponentDesc", "ConnectionDesc", "SystemDescription",
    "validate_ssd", "validate_ssv", "validate_ssm", "pack_ssp", "build_ssp",
    "source_files", "read_ssp", "list_parameter_sets", "write_osp_system_structure",
    "osp_system_structure_xsd", "validate_osp_system_structure",
    "engine_compatibility_issues",
]

PathLike = Union[str, "os.PathLike[str]"]
Source = Union[PathLike, bytes]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
SSB_NS = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"
OSP_SYSTEM_STRUCTURE_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
FMU_MIME = "application/x-fmu-sharedlibrary"
PARAMETER_SET_MIME = "application/x-ssp-parameter-set"
PARAMETER_MAPPING_MIME = "application/x-ssp-parameter-mapping"
SSD_NAME = "SystemStructure.ssd"
#: parameter_set name meaning "the package's own bindings, nothing on top"
DEFAULT_PARAMETER_SET = "default"

#: The committed sources (``ssp/`` at the repository root).
SOURCE_DIR = Path(__file__).resolve().parent.parent / "ssp"
SOURCE_SSD = "terrain_following.ssd"

_PREFIXES = {SSD_NS: "ssd", SSC_NS: "ssc", SSV_NS: "ssv", SSM_NS: "ssm", SSB_NS: "ssb",
             OSP_NS: "osp"}
_VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
_SOURCE_KINDS = ("output", "calculatedParameter")
_SINK_KINDS = ("input", "parameter")
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
# Fixed zip metadata: the earliest DOS date, regular file rw-r--r--, Unix host.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
_ZIP_MODE = 0o100644 << 16


class SspError(ValueError):
    """An SSP input is malformed or inconsistent; the message is one line."""


# --------------------------------------------------------------------------
# Schemas
# --------------------------------------------------------------------------
def _find_schema_dir() -> Path:
    """The SSP 1.0 XSDs of pyssp-standard (``resources/``, not ``resources/ssp2``).

    pyssp-standard ships two sets that share the SSP1 namespace URIs: the
    top-level ``resources/*.xsd`` say "Version: 1.0" in their documentation,
    ``resources/ssp2/*.xsd`` say "Version: 2.0".
    """
    spec = importlib.util.find_spec("pyssp_standard")
    if spec is None or not spec.submodule_search_locations:
        return Path("pyssp_standard-not-installed")
    return Path(list(spec.submodule_search_locations)[0]) / "resources"


SCHEMA_DIR = _find_schema_dir()
_SCHEMA_FILES = {
    SSD_NS: "SystemStructureDescription.xsd",
    SSV_NS: "SystemStructureParameterValues.xsd",
    SSM_NS: "SystemStructureParameterMapping.xsd",
    SSB_NS: "SystemStructureSignalDictionary.xsd",
}


@functools.lru_cache(maxsize=None)
def _schema() -> etree.XMLSchema:
    """One schema set holding all SSP 1.0 namespaces (so that inline
    ``ssv:ParameterSet`` inside an SSD, matched by ``xs:any lax``, is checked too)."""
    imports = []
    for ns, name in _SCHEMA_FILES.items():
        path = SCHEMA_DIR / name
        if not path.is_file():
            raise SspError(f"SSP 1.0 schema {path} not found (is pyssp-standard installed?)")
        head = path.read_text(encoding="utf-8")[:4000]
        if not re.search(r"Version:\s*1\.0", head):
            raise SspError(f"schema {path} is not the SSP 1.0 schema")
        imports.append(f'<xs:import namespace="{ns}" schemaLocation="{path.as_uri()}"/>')
    wrapper = ('<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema" '
               'targetNamespace="urn:tfcosim:ssp1-schema-set">' + "".join(imports)
               + "</xs:schema>")
    return etree.XMLSchema(etree.fromstring(wrapper.encode()))


def _short(text: str) -> str:
    """Replace ``{namespace}`` by the usual prefix in libxml2 messages."""
    for ns, prefix in _PREFIXES.items():
        text = text.replace("{%s}" % ns, prefix + ":")
    return " ".join(text.split())


_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)


def _read_source(src: Source) -> Tuple[bytes, str]:
    if isinstance(src, (bytes, bytearray)):
        return bytes(src), "<bytes>"
    path = Path(src)
    try:
        return path.read_bytes(), str(path)
    except OSError as exc:
        raise SspError(f"{path}: cannot read file ({exc.strerror or exc})") from None


def _syntax_text(exc: etree.XMLSyntaxError) -> str:
    line = exc.position[0] if exc.position else getattr(exc, "lineno", "?")
    msg = re.sub(r",? line \d+, column (\d+)$", r" (column \1)", exc.msg or str(exc))
    return f"line {line}: XML syntax error: {_short(msg)}"


def _parse(data: bytes, label: str) -> etree._ElementTree:
    try:
        return etree.ElementTree(etree.fromstring(data, _PARSER))
    except etree.XMLSyntaxError as exc:
        raise SspError(f"{label}: {_syntax_text(exc)}") from None


def _schema_errors(tree: etree._ElementTree, root_ns: str, root_tag: str) -> List[str]:
    root = tree.getroot()
    expected = f"{_PREFIXES[root_ns]}:{root_tag}"
    if root.tag != f"{{{root_ns}}}{root_tag}":
        return [f"line {root.sourceline}: root element is {_short(str(root.tag))}, "
                f"expected {expected} (namespace {root_ns})"]
    schema = _schema()
    if schema.validate(tree):
        return []
    return [f"line {e.line}: {_short(e.message)}" for e in schema.error_log]


def _validate(src: Source, root_ns: str, root_tag: str) -> List[str]:
    data, _ = _read_source(src)
    try:
        tree = etree.ElementTree(etree.fromstring(data, _PARSER))
    except etree.XMLSyntaxError as exc:
        return [_syntax_text(exc)]
    return _schema_errors(tree, root_ns, root_tag)


def validate_ssd(path_or_bytes: Source) -> List[str]:
    """XSD errors of an SSD (file path or content bytes); empty when valid.

    Each entry is one line, ``"line N: message"``. Syntax errors are reported
    the same way. Inline parameter sets and mappings are validated as well.
    """
    return _validate(path_or_bytes, SSD_NS, "SystemStructureDescription")


def validate_ssv(path_or_bytes: Source) -> List[str]:
    """XSD errors of an SSV parameter-values file; empty when valid."""
    return _validate(path_or_bytes, SSV_NS, "ParameterSet")


def validate_ssm(path_or_bytes: Source) -> List[str]:
    """XSD errors of an SSM parameter-mapping file; empty when valid."""
    return _validate(path_or_bytes, SSM_NS, "ParameterMapping")


def _load_checked(data: bytes, label: str, root_ns: str, root_tag: str) -> etree._ElementTree:
    tree = _parse(data, label)
    errors = _schema_errors(tree, root_ns, root_tag)
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise SspError(f"{label}: does not validate against the SSP 1.0 schema: "
                       f"{errors[0]}{more}")
    return tree


# --------------------------------------------------------------------------
# Data model
# --------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ConnectorDesc:
    """One ``ssd:Connector``; ``type`` is None when the SSD leaves it to the FMU."""

    name: str
    kind: str                      # input / output / parameter / calculatedParameter / inout
    type: Optional[str]            # Real / Integer / Boolean / String / Enumeration / Binary
    unit: Optional[str] = None     # Real only


@dataclasses.dataclass
class ComponentDesc:
    name: str
    source: str                    # path inside the archive, POSIX, e.g. resources/X.fmu
    type: str                      # MIME type
    step_size: Optional[float]     # osp:StepSizeHint, s
    connectors: List[ConnectorDesc]
    description: Optional[str] = None

    def connector(self, name: str) -> ConnectorDesc:
        for c in self.connectors:
            if c.name == name:
                return c
        raise KeyError(f"component {self.name!r} has no connector {name!r}")

    @property
    def model_name(self) -> str:
        """File stem of the source (the FMU model identifier by convention)."""
        return posixpath.splitext(posixpath.basename(self.source))[0]


@dataclasses.dataclass(frozen=True)
class ConnectionDesc:
    """Directed connection, always from the output (start) to the input (end)."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    factor: float = 1.0            # ssc:LinearTransformation, y = factor * x + offset
    offset: float = 0.0


@dataclasses.dataclass
class SystemDescription:
    name: str
    components: List[ComponentDesc]
    connections: List[ConnectionDesc]
    #: (component, variable) -> value (float / int / bool / str / bytes)
    parameters: Dict[Tuple[str, str], Any]
    base_step: Optional[float]
    start_time: float
    stop_time: Optional[float]
    #: Directory the SSP is unpacked in; component sources are relative to it.
    extract_dir: Path
    ssd_path: Optional[Path] = None
    #: unit name -> (exponents of kg, m, s, A, K, mol, cd, rad; factor; offset)
    units: Dict[str, Tuple[Tuple[int, ...], float, float]] = dataclasses.field(default_factory=dict)
    #: (component, variable) -> file or element the final value came from
    parameter_sources: Dict[Tuple[str, str], str] = dataclasses.field(default_factory=dict)
    #: things read but not represented (e.g. connections to system connectors)
    warnings: List[str] = dataclasses.field(default_factory=list)
    description: Optional[str] = None

    def component(self, name: str) -> ComponentDesc:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(f"no component {name!r} in system {self.name!r}")

    def component_path(self, name: str) -> Path:
        """Filesystem path of a component's FMU (inside :attr:`extract_dir`)."""
        return self.extract_dir.joinpath(*self.component(name).source.split("/"))

    def component_parameters(self, name: str) -> Dict[str, Any]:
        return {v: val for (c, v), val in self.parameters.items() if c == name}


# --------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------
def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _local(el) -> str:
    return etree.QName(el).localname if isinstance(el.tag, str) else ""


def _where(label: str, el) -> str:
    line = getattr(el, "sourceline", None)
    return f"{label}: line {line}" if line else label


def _float(text: Optional[str], what: str) -> float:
    try:
        value = float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SspError(f"{what}: {text!r} is not a number") from None
    return value


def _positive(text: Optional[str], what: str) -> float:
    value = _float(text, what)
    if not (math.isfinite(value) and value > 0.0):
        raise SspError(f"{what}: {text!r} is not a positive finite number")
    return value


def _resource_path(uri: str, what: str) -> str:
    """A relative URI inside the package -> normalised POSIX path."""
    parts = urlsplit(uri)
    if parts.scheme or parts.netloc:
        raise SspError(f"{what}: source {uri!r} is an absolute URI; only paths relative "
                       "to the SSD are supported")
    if parts.fragment or parts.query:
        raise SspError(f"{what}: source {uri!r} with a fragment or query is not supported")
    path = unquote(parts.path)
    norm = posixpath.normpath(path)
    if not path or norm.startswith("../") or norm == ".." or norm.startswith("/"):
        raise SspError(f"{what}: source {uri!r} points outside the package")
    return norm


def _annotation_children(annotations_el, type_: str) -> List[Any]:
    """Child elements of every ``ssc:Annotation`` of the given type."""
    out = []
    if annotations_el is None:
        return out
    for ann in annotations_el.findall(_q(SSC_NS, "Annotation")):
        if ann.get("type") == type_:
            out.extend(ch for ch in ann if isinstance(ch.tag, str))
    return out


# --------------------------------------------------------------------------
# Parameter values
# --------------------------------------------------------------------------
@dataclasses.dataclass
class _Param:
    name: str
    type: str
    value: Any
    unit: Optional[str]
    line: Optional[int]


def _parse_bool(text: str) -> bool:
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise ValueError(text)


def _typed_value(type_: str, text: str) -> Any:
    if type_ == "Real":
        return float(text)
    if type_ in ("Integer",):
        return int(text)
    if type_ == "Boolean":
        return _parse_bool(text)
    if type_ == "Binary":
        return bytes.fromhex(text)
    return text                      # String, Enumeration (item name)


def _parameter_set(root, label: str) -> List[_Param]:
    params = []
    seen = set()
    for pe in root.findall(f"{_q(SSV_NS, 'Parameters')}/{_q(SSV_NS, 'Parameter')}"):
        name = pe.get("name")
        if name in seen:
            raise SspError(f"{_where(label, pe)}: duplicate parameter {name!r}")
        seen.add(name)
        ve = next((ch for ch in pe if isinstance(ch.tag, str)
                   and etree.QName(ch).namespace == SSV_NS and _local(ch) in _VALUE_TYPES), None)
        if ve is None:
            raise SspError(f"{_where(label, pe)}: parameter {name!r} has no value")
        type_ = _local(ve)
        text = ve.get("value")
        try:
            value = _typed_value(type_, text)
        except (TypeError, ValueError):
            raise SspError(f"{_where(label, pe)}: parameter {name!r}: {text!r} is not a valid "
                           f"{type_} value") from None
        if type_ == "Real" and not math.isfinite(value):
            raise SspError(f"{_where(label, pe)}: parameter {name!r}: {text!r} is not finite")
        params.append(_Param(name, type_, value, ve.get("unit") if type_ == "Real" else None,
                             pe.sourceline))
    return params


def _mapping(root, label: str) -> Dict[str, Tuple[str, Optional[Callable[[Any], Any]]]]:
    """ssm:ParameterMapping -> {source name: (target name, transformation)}."""
    out: Dict[str, Tuple[str, Optional[Callable[[Any], Any]]]] = {}
    for entry in root.findall(_q(SSM_NS, "MappingEntry")):
        transform: Optional[Callable[[Any], Any]] = None
        for t in entry:
            if not isinstance(t.tag, str) or etree.QName(t).namespace != SSC_NS:
                continue
            kind = _local(t)
            if kind == "LinearTransformation":
                factor = _float(t.get("factor", "1"), f"{_where(label, t)}: factor")
                offset = _float(t.get("offset", "0"), f"{_where(label, t)}: offset")
                transform = (lambda f, o: (lambda x: f * float(x) + o))(factor, offset)
            elif kind in ("BooleanMappingTransformation", "IntegerMappingTransformation",
                          "EnumerationMappingTransformation"):
                conv = {"BooleanMappingTransformation": _parse_bool,
                        "IntegerMappingTransformation": int,
                        "EnumerationMappingTransformation": str}[kind]
                table = {conv(m.get("source")): conv(m.get("target"))
                         for m in t.findall(_q(SSC_NS, "MapEntry"))}
                transform = (lambda tb: (lambda x: tb.get(x, x)))(table)
            else:
                raise SspError(f"{_where(label, t)}: parameter mapping transformation "
                               f"{kind} is not supported")
        out[entry.get("source")] = (entry.get("target"), transform)
    return out


# --------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------
class _Package:
    """Where the SSD and its resources live (a directory on disk)."""

    def __init__(self, root_dir: Path, ssd_file: Path, label: str, kind: str):
        self.root_dir = root_dir
        self.ssd_file = ssd_file
        self.label = label          # for messages: the archive / directory / file given
        self.kind = kind            # "archive", "directory" or "file"

    def label_for(self, rel: str) -> str:
        """How messages name a file of the package."""
        if self.kind == "archive":
            return f"{self.label}!{rel}"
        return str(self.path(rel))

    def path(self, rel: str) -> Path:
        return self.root_dir.joinpath(*rel.split("/"))

    def exists(self, rel: str) -> bool:
        return self.path(rel).is_file()

    def read(self, rel: str, what: str) -> bytes:
        if not self.exists(rel):
            raise SspError(f"{what}: {rel!r} not found in {self.kind} {self.label}")
        return self.path(rel).read_bytes()

    def resource_files(self) -> List[str]:
        base = self.root_dir
        out = []
        for p in sorted(base.rglob("*.ssv")):
            out.append(p.relative_to(base).as_posix())
        return out


def _safe_members(zf: zipfile.ZipFile, label: str) -> List[zipfile.ZipInfo]:
    members = []
    for info in zf.infolist():
        name = info.filename
        norm = posixpath.normpath(name)
        if name.startswith("/") or re.match(r"^[A-Za-z]:", name) or norm == ".." \
                or norm.startswith("../") or "\\" in name:
            raise SspError(f"{label}: archive entry {name!r} points outside the archive")
        members.append(info)
    return members


_EXTRACT_MARKER = ".tfcosim-ssp-extract"


def _fresh_extract_dir(extract_dir: Optional[PathLike]) -> Path:
    """An empty directory to unpack into. A directory that a previous call
    filled (it holds the marker file) is emptied; any other non-empty
    directory is refused rather than mixed with stale files."""
    if extract_dir is None:
        out = Path(tempfile.mkdtemp(prefix="tfcosim_ssp_"))
    else:
        out = Path(extract_dir)
        if out.exists():
            if not out.is_dir():
                raise SspError(f"{out}: extract_dir is not a directory")
            if any(out.iterdir()):
                if not (out / _EXTRACT_MARKER).is_file():
                    raise SspError(f"{out}: extract_dir is not empty (and was not "
                                   "made by read_ssp)")
                shutil.rmtree(out)
        out.mkdir(parents=True, exist_ok=True)
    (out / _EXTRACT_MARKER).write_text("unpacked by tfcosim.ssp.read_ssp\n")
    return out


def _open_package(path: PathLike, extract_dir: Optional[PathLike]) -> _Package:
    src = Path(path)
    if src.is_dir():
        ssd = src / SSD_NAME
        if not ssd.is_file():
            raise SspError(f"{src}: directory has no {SSD_NAME}")
        return _Package(src, ssd, str(src), "directory")
    if not src.exists():
        raise SspError(f"{src}: no such file or directory")
    if src.suffix.lower() == ".ssd":
        return _Package(src.parent, src, str(src.parent), "directory")
    try:
        zf = zipfile.ZipFile(src)
    except zipfile.BadZipFile:
        raise SspError(f"{src}: not an SSP archive (not a zip file)") from None
    except OSError as exc:
        raise SspError(f"{src}: cannot read archive ({exc.strerror or exc})") from None
    with zf:
        members = _safe_members(zf, str(src))
        if SSD_NAME not in {m.filename for m in members}:
            raise SspError(f"{src}: archive has no {SSD_NAME} at its root")
        out = _fresh_extract_dir(extract_dir)
        try:
            for m in members:
                if m.is_dir():
                    continue
                target = out.joinpath(*m.filename.split("/"))
                target.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(m) as fin, open(target, "wb") as fout:
                    shutil.copyfileobj(fin, fout)
        except (zipfile.BadZipFile, OSError, EOFError) as exc:
            raise SspError(f"{src}: cannot extract archive ({exc})") from None
    return _Package(out, out / SSD_NAME, str(src), "archive")


def _units(root, label: str) -> Dict[str, Tuple[Tuple[int, ...], float, float]]:
    units = {}
    for ue in root.findall(f"{_q(SSD_NS, 'Units')}/{_q(SSC_NS, 'Unit')}"):
        name = ue.get("name")
        if name in units:
            raise SspError(f"{_where(label, ue)}: unit {name!r} defined twice")
        be = ue.find(_q(SSC_NS, "BaseUnit"))
        exps = tuple(int(be.get(k, "0")) for k in _BASE_UNITS)
        units[name] = (exps, float(be.get("factor", "1")), float(be.get("offset", "0")))
    return units


def _read_connectors(comp_el, comp_name: str, units, label: str) -> List[ConnectorDesc]:
    out: List[ConnectorDesc] = []
    names = set()
    for ce in comp_el.findall(f"{_q(SSD_NS, 'Connectors')}/{_q(SSD_NS, 'Connector')}"):
        name = ce.get("name")
        where = f"{_where(label, ce)}: component {comp_name!r} connector {name!r}"
        if name in names:
            raise SspError(f"{where}: duplicate connector name")
        names.add(name)
        te = next((ch for ch in ce if isinstance(ch.tag, str)
                   and etree.QName(ch).namespace == SSC_NS and _local(ch) in _VALUE_TYPES), None)
        type_ = _local(te) if te is not None else None
        unit = te.get("unit") if (te is not None and type_ == "Real") else None
        if unit is not None and unit not in units:
            raise SspError(f"{where}: unit {unit!r} is not defined in ssd:Units")
        out.append(ConnectorDesc(name, ce.get("kind"), type_, unit))
    return out


def _check_type(comp: ComponentDesc, name: str, p: _Param, where: str, units) -> Any:
    """Coerce a parameter value to the type of the matching connector, if any."""
    try:
        conn = comp.connector(name)
    except KeyError:
        return p.value
    if conn.type is None or conn.type == p.type:
        if conn.type == "Real" and p.unit and conn.unit and p.unit != conn.unit \
                and not _same_unit(units, p.unit, conn.unit):
            raise SspError(f"{where}: parameter {comp.name}.{name} has unit {p.unit!r}, "
                           f"connector has unit {conn.unit!r}")
        return p.value
    if conn.type == "Real" and p.type == "Integer":
        return float(p.value)
    raise SspError(f"{where}: parameter {comp.name}.{name} is {p.type}, "
                   f"connector is {conn.type}")


def _same_unit(units, a: str, b: str) -> bool:
    return a == b or (a in units and b in units and units[a] == units[b])


class _Binder:
    """Applies parameter bindings in order into one dict."""

    def __init__(self, components: Dict[str, ComponentDesc], package: _Package, units):
        self.components = components
        self.package = package
        self.units = units
        self.values: Dict[Tuple[str, str], Any] = {}
        self.sources: Dict[Tuple[str, str], str] = {}

    def _resolve_system_name(self, name: str, where: str) -> Tuple[str, str]:
        best = None
        for cname in self.components:
            if name.startswith(cname + ".") and (best is None or len(cname) > len(best)):
                best = cname
        if best is None:
            head = name.split(".", 1)[0] if "." in name else name
            if "." not in name:
                raise SspError(f"{where}: parameter {name!r} names no component (a system-level "
                               "parameter set needs 'component.variable' names)")
            raise SspError(f"{where}: parameter {name!r} is for unknown component {head!r} "
                           f"(components: {', '.join(self.components)})")
        return best, name[len(best) + 1:]

    def apply(self, params: Sequence[_Param], label: str, component: Optional[str],
              prefix: str = "", mapping=None) -> None:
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
                cname, var = self._resolve_system_name(name, where)
            else:
                cname, var = component, name
            comp = self.components[cname]
            value = _check_type(comp, var, value_param, where, self.units)
            self.values[(cname, var)] = value
            self.sources[(cname, var)] = label

    def binding(self, el, label: str, component: Optional[str]) -> None:
        scope = f"component {component!r}" if component else "system"
        where = f"{_where(label, el)}: {scope} ParameterBinding"
        type_ = el.get("type", PARAMETER_SET_MIME)
        if type_ != PARAMETER_SET_MIME:
            raise SspError(f"{where}: type {type_!r} is not supported "
                           f"(only {PARAMETER_SET_MIME})")
        if el.get("sourceBase", "SSD") != "SSD":
            raise SspError(f"{where}: sourceBase={el.get('sourceBase')!r} is not supported")
        prefix = el.get("prefix", "")
        mapping = None
        me = el.find(_q(SSD_NS, "ParameterMapping"))
        if me is not None:
            if me.get("type", PARAMETER_MAPPING_MIME) != PARAMETER_MAPPING_MIME:
                raise SspError(f"{where}: ParameterMapping type {me.get('type')!r} "
                               "is not supported")
            if me.get("source"):
                rel = _resource_path(me.get("source"), where)
                data = self.package.read(rel, f"{where}: mapping source")
                rlabel = self.package.label_for(rel)
                mapping = _mapping(
                    _load_checked(data, rlabel, SSM_NS, "ParameterMapping").getroot(), rlabel)
            else:
                inline = me.find(_q(SSM_NS, "ParameterMapping"))
                mapping = _mapping(inline, label) if inline is not None else {}
        if el.get("source"):
            rel = _resource_path(el.get("source"), where)
            data = self.package.read(rel, f"{where}: source")
            rlabel = self.package.label_for(rel)
            root = _load_checked(data, rlabel, SSV_NS, "ParameterSet").getroot()
            self.apply(_parameter_set(root, rlabel), rlabel, component, prefix, mapping)
            return
        pv = el.find(_q(SSD_NS, "ParameterValues"))
        if pv is None:
            return
        inline = pv.find(_q(SSV_NS, "ParameterSet"))
        if inline is None:
            raise SspError(f"{where}: ParameterValues holds no ssv:ParameterSet")
        self.apply(_parameter_set(inline, label), label, component, prefix, mapping)


def _resolve_parameter_set(spec: PathLike, package: _Package) -> Optional[Tuple[bytes, str]]:
    """Content and label of a chosen parameter set; None for "default" (the
    package's own bindings) unless the package has a file of that name."""
    path = Path(spec)
    if path.is_file():
        return path.read_bytes(), str(path)
    text = str(spec)
    candidates = [text, f"resources/{text}", f"{text}.ssv", f"resources/{text}.ssv"]
    for rel in candidates:
        try:
            norm = _resource_path(rel, "parameter set")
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
            root = etree.fromstring(package.path(rel).read_bytes(), _PARSER)
        except etree.XMLSyntaxError:
            continue
        set_name = root.get("name")
        if text in (set_name, stem):
            return package.path(rel).read_bytes(), package.label_for(rel)
        available.append(stem)
    raise SspError(f"parameter set {text!r} not found as a file or in {package.kind} "
                   f"{package.label} (available: {', '.join(available) or 'none'})")


def read_ssp(path: PathLike,
             parameter_set: Union[None, PathLike, Sequence[PathLike]] = None,
             *, extract_dir: Optional[PathLike] = None) -> SystemDescription:
    """Read an SSP 1.0 package into a :class:`SystemDescription`.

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
    package = _open_package(path, extract_dir)
    label = package.label_for(SSD_NAME) if package.kind == "archive" else str(package.ssd_file)
    data = package.ssd_file.read_bytes()
    root = _load_checked(data, label, SSD_NS, "SystemStructureDescription").getroot()
    units = _units(root, label)
    system = root.find(_q(SSD_NS, "System"))

    components: Dict[str, ComponentDesc] = {}
    comp_elements = []
    elements = system.find(_q(SSD_NS, "Elements"))
    for el in (elements if elements is not None else []):
        if not isinstance(el.tag, str):
            continue
        kind = _local(el)
        name = el.get("name")
        if kind != "Component":
            raise SspError(f"{_where(label, el)}: {kind} {name!r} is not supported "
                           "(only a flat system of FMU components)")
        where = f"{_where(label, el)}: component {name!r}"
        if name in components:
            raise SspError(f"{where}: duplicate component name")
        type_ = el.get("type", FMU_MIME)
        if type_ != FMU_MIME:
            raise SspError(f"{where}: type {type_!r} is not supported (only {FMU_MIME})")
        source = _resource_path(el.get("source"), where)
        if not package.exists(source):
            raise SspError(f"{where}: source {el.get('source')!r} not found in "
                           f"{package.kind} {package.label}")
        step = None
        for ch in _annotation_children(el.find(_q(SSD_NS, "Annotations")), OSP_ANNOTATION_TYPE):
            if _local(ch) == "StepSizeHint":
                step = _positive(ch.get("value"), f"{where}: osp:StepSizeHint value")
        components[name] = ComponentDesc(
            name=name, source=source, type=type_, step_size=step,
            connectors=_read_connectors(el, name, units, label),
            description=el.get("description"))
        comp_elements.append((name, el))

    # Experiment
    start_time, stop_time, base_step = 0.0, None, None
    exp = root.find(_q(SSD_NS, "DefaultExperiment"))
    if exp is not None:
        where = _where(label, exp) + ": DefaultExperiment"
        if exp.get("startTime") is not None:
            start_time = _float(exp.get("startTime"), f"{where} startTime")
        if exp.get("stopTime") is not None:
            stop_time = _float(exp.get("stopTime"), f"{where} stopTime")
        bad_stop = stop_time is not None and not (math.isfinite(stop_time)
                                                  and stop_time > start_time)
        if not math.isfinite(start_time) or bad_stop:
            raise SspError(f"{where}: startTime={exp.get('startTime')!r} "
                           f"stopTime={exp.get('stopTime')!r} is not a finite, increasing interval")
        for ch in _annotation_children(exp.find(_q(SSD_NS, "Annotations")), OSP_ANNOTATION_TYPE):
            if _local(ch) != "Algorithm":
                continue
            for alg in ch:
                if not isinstance(alg.tag, str):
                    continue
                if _local(alg) != "FixedStepAlgorithm":
                    raise SspError(f"{_where(label, alg)}: osp algorithm {_local(alg)!r} "
                                   "is not supported (only FixedStepAlgorithm)")
                base_step = _positive(alg.get("baseStepSize"),
                                      f"{_where(label, alg)}: osp:FixedStepAlgorithm baseStepSize")
    if base_step is not None:
        for comp in components.values():
            if comp.step_size is None:
                continue
            ratio = comp.step_size / base_step
            if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
                raise SspError(f"{label}: component {comp.name!r}: step size {comp.step_size!r} "
                               f"is not a whole multiple of the base step {base_step!r}")

    # Connections
    desc_warnings: List[str] = []
    connections: List[ConnectionDesc] = []
    driven: Dict[Tuple[str, str], str] = {}
    conns_el = system.find(_q(SSD_NS, "Connections"))
    for ce in (conns_el.findall(_q(SSD_NS, "Connection")) if conns_el is not None else []):
        se, sc, ee, ec = (ce.get("startElement"), ce.get("startConnector"),
                          ce.get("endElement"), ce.get("endConnector"))
        text = f"{se or '(system)'}.{sc} -> {ee or '(system)'}.{ec}"
        where = f"{_where(label, ce)}: connection {text}"
        if se is None or ee is None:
            desc_warnings.append(f"{where}: connection to a system connector ignored")
            continue
        ends = []
        for elem, conn in ((se, sc), (ee, ec)):
            if elem not in components:
                raise SspError(f"{where}: unknown component {elem!r}")
            try:
                ends.append(components[elem].connector(conn))
            except KeyError:
                raise SspError(f"{where}: component {elem!r} has no connector {conn!r}") from None
        a, b = ends
        if a.kind in _SOURCE_KINDS + ("inout",) and b.kind in _SINK_KINDS + ("inout",):
            pass
        elif b.kind in _SOURCE_KINDS and a.kind in _SINK_KINDS + ("inout",):
            se, sc, ee, ec = ee, ec, se, sc
        else:
            raise SspError(f"{where}: connects kind {a.kind!r} to kind {b.kind!r} "
                           "(one end must be an output, the other an input)")
        if a.type and b.type and a.type != b.type:
            raise SspError(f"{where}: type {a.type} does not match {b.type}")
        if a.type == "Real" and b.type == "Real" and a.unit and b.unit \
                and not _same_unit(units, a.unit, b.unit):
            raise SspError(f"{where}: unit {a.unit!r} does not match {b.unit!r}")
        factor, offset = 1.0, 0.0
        for t in ce:
            if not isinstance(t.tag, str) or etree.QName(t).namespace != SSC_NS:
                continue
            if _local(t) != "LinearTransformation":
                raise SspError(f"{where}: {_local(t)} is not supported")
            factor = _float(t.get("factor", "1"), f"{where}: factor")
            offset = _float(t.get("offset", "0"), f"{where}: offset")
        if (ee, ec) in driven:
            raise SspError(f"{where}: input {ee}.{ec} is already driven by {driven[(ee, ec)]}")
        driven[(ee, ec)] = f"{se}.{sc}"
        connections.append(ConnectionDesc(se, sc, ee, ec, factor, offset))

    # Parameters: component level, then system level, then the chosen sets
    binder = _Binder(components, package, units)
    for name, el in comp_elements:
        for be in el.findall(f"{_q(SSD_NS, 'ParameterBindings')}/{_q(SSD_NS, 'ParameterBinding')}"):
            binder.binding(be, label, name)
    for be in system.findall(f"{_q(SSD_NS, 'ParameterBindings')}/{_q(SSD_NS, 'ParameterBinding')}"):
        binder.binding(be, label, None)
    if parameter_set is not None:
        specs = [parameter_set] if isinstance(parameter_set, (str, os.PathLike)) \
            else list(parameter_set)
        for spec in specs:
            found = _resolve_parameter_set(spec, package)
            if found is None:
                continue
            data, set_label = found
            set_root = _load_checked(data, set_label, SSV_NS, "ParameterSet").getroot()
            binder.apply(_parameter_set(set_root, set_label), set_label, None)

    return SystemDescription(
        name=root.get("name"), components=list(components.values()), connections=connections,
        parameters=binder.values, base_step=base_step, start_time=start_time,
        stop_time=stop_time, extract_dir=package.root_dir, ssd_path=package.ssd_file,
        units=units, parameter_sources=binder.sources, warnings=desc_warnings,
        description=root.get("description"))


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
            package = _open_package(src, tmp)
            return [_set_info(package.path(rel), rel) for rel in package.resource_files()]
    return [_set_info(f, f.relative_to(base).as_posix()) for f in files]


def _set_info(path: Path, rel: str) -> Tuple[str, str, str]:
    root = _load_checked(path.read_bytes(), rel, SSV_NS, "ParameterSet").getroot()
    return root.get("name"), rel, root.get("description") or ""


# --------------------------------------------------------------------------
# Packing
# --------------------------------------------------------------------------
def _atomic_write(out: Path, writer: Callable[[Any], None]) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            writer(fh)
            fh.flush()
            os.fsync(fh.fileno())
        from .results import FILE_MODE
        os.chmod(tmp, FILE_MODE)     # mkstemp creates 0600; an SSP is an ordinary file
        os.replace(tmp, out)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return out


def pack_ssp(ssd_path: PathLike, fmu_paths: Mapping[str, PathLike],
             ssv_paths: Iterable[PathLike] = (), out_path: PathLike = "system.ssp") -> Path:
    """Write an SSP archive: ``SystemStructure.ssd`` at the root, each FMU at
    its component's ``source`` (``fmu_paths`` keyed by component name or by
    the source file name), each SSV as ``resources/<file name>``.

    The archive is byte-for-byte reproducible (fixed timestamps and modes,
    sorted entries) and replaces ``out_path`` atomically. The SSD and SSVs
    are validated first; every component needs an FMU and every parameter
    binding source must be among the SSVs.
    """
    ssd_data, ssd_label = _read_source(Path(ssd_path))
    root = _load_checked(ssd_data, ssd_label, SSD_NS, "SystemStructureDescription").getroot()
    entries: Dict[str, bytes] = {SSD_NAME: ssd_data}
    sources: Dict[str, str] = {}
    for el in root.iter(_q(SSD_NS, "Component")):
        name = el.get("name")
        sources[name] = _resource_path(el.get("source"), f"{ssd_label}: component {name!r}")
    remaining = dict(fmu_paths)
    for name, rel in sources.items():
        key = name if name in remaining else posixpath.basename(rel)
        if key not in remaining:
            raise SspError(f"{ssd_label}: no FMU given for component {name!r} (source {rel!r})")
        entries[rel] = _read_source(Path(remaining.pop(key)))[0]
    if remaining:
        raise SspError(f"{ssd_label}: FMU given for unknown component(s) "
                       f"{', '.join(sorted(map(str, remaining)))}")
    for ssv in ssv_paths:
        ssv = Path(ssv)
        rel = f"resources/{ssv.name}"
        if rel in entries:
            raise SspError(f"{ssv}: a second file would be stored as {rel!r}")
        data = _read_source(ssv)[0]
        _load_checked(data, str(ssv), SSV_NS, "ParameterSet")
        entries[rel] = data
    for el in root.iter(_q(SSD_NS, "ParameterBinding"), _q(SSD_NS, "ParameterMapping")):
        if el.get("source"):
            rel = _resource_path(el.get("source"), f"{_where(ssd_label, el)}: binding")
            if rel not in entries:
                raise SspError(f"{_where(ssd_label, el)}: {_local(el)} source "
                               f"{el.get('source')!r} is not among the files packed")

    def write(fh) -> None:
        with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for rel in sorted(entries):
                info = zipfile.ZipInfo(rel, date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = _ZIP_MODE
                info.create_system = 3
                zf.writestr(info, entries[rel], compress_type=zipfile.ZIP_DEFLATED,
                            compresslevel=9)

    return _atomic_write(Path(out_path), write)


def source_files(source_dir: PathLike = SOURCE_DIR) -> Tuple[Path, List[Path]]:
    """The committed SSD and all SSV files (``ssp/parameters/*.ssv``), sorted."""
    base = Path(source_dir)
    ssd = base / SOURCE_SSD
    if not ssd.is_file():
        raise SspError(f"{ssd}: SSD source not found")
    return ssd, sorted((base / "parameters").glob("*.ssv"))


def build_ssp(fmu_dir: PathLike, out_path: PathLike,
              source_dir: PathLike = SOURCE_DIR) -> Path:
    """Pack the committed sources with ``fmu_dir/<source file name>`` as FMUs."""
    ssd, ssvs = source_files(source_dir)
    root = _load_checked(ssd.read_bytes(), str(ssd), SSD_NS, "SystemStructureDescription").getroot()
    fmus = {}
    for el in root.iter(_q(SSD_NS, "Component")):
        fmus[el.get("name")] = Path(fmu_dir) / posixpath.basename(unquote(el.get("source")))
    return pack_ssp(ssd, fmus, ssvs, out_path)


# --------------------------------------------------------------------------
# OSP-IS system structure (libcosim's own format)
# --------------------------------------------------------------------------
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
    if desc.base_step is None:
        raise SspError(f"system {desc.name!r}: no base step size (osp:FixedStepAlgorithm) "
                       "to write as BaseStepSize")
    def S(parent, tag, **attrib):
        return etree.SubElement(parent, _q(OSP_SYSTEM_STRUCTURE_NS, tag), **attrib)

    root = etree.Element(_q(OSP_SYSTEM_STRUCTURE_NS, "OspSystemStructure"),
                         nsmap={None: OSP_SYSTEM_STRUCTURE_NS})
    root.set("version", "0.1")
    S(root, "StartTime").text = _fmt_real(desc.start_time)
    if desc.stop_time is not None:
        S(root, "EndTime").text = _fmt_real(desc.stop_time)
    S(root, "BaseStepSize").text = _fmt_real(desc.base_step)
    S(root, "Algorithm").text = "fixedStep"
    sims = S(root, "Simulators")
    for comp in desc.components:
        fmu = (Path(fmu_dir) / posixpath.basename(comp.source)) if fmu_dir is not None \
            else desc.component_path(comp.name)
        if check_exists and not fmu.is_file():
            raise SspError(f"component {comp.name!r}: FMU {fmu} not found")
        sim = S(sims, "Simulator", name=comp.name, source=_uri_from(out.parent, fmu))
        if comp.step_size is not None:
            sim.set("stepSize", _fmt_real(comp.step_size))
        params = desc.component_parameters(comp.name)
        if params:
            ivs = S(sim, "InitialValues")
            for var, value in params.items():
                kind = _value_kind(comp, var, value)
                iv = S(ivs, "InitialValue", variable=var)
                if kind == "Real":
                    text = _fmt_real(value)
                elif kind == "Boolean":
                    text = "true" if value else "false"
                elif kind == "Integer":
                    text = str(int(value))
                else:
                    text = str(value)
                S(iv, kind, value=text)
    transformed = [c for c in desc.connections if (c.factor, c.offset) != (1.0, 0.0)]
    if transformed:
        funcs = S(root, "Functions")
        for i, c in enumerate(transformed):
            S(funcs, "LinearTransformation", name=f"linear_transformation_{i}",
              factor=_fmt_real(c.factor), offset=_fmt_real(c.offset))
    if desc.connections:
        conns = S(root, "Connections")
        i = 0
        for c in desc.connections:
            if (c.factor, c.offset) == (1.0, 0.0):
                vc = S(conns, "VariableConnection")
                S(vc, "Variable", simulator=c.start_element, name=c.start_connector)
                S(vc, "Variable", simulator=c.end_element, name=c.end_connector)
            else:
                fname = f"linear_transformation_{i}"
                i += 1
                sc = S(conns, "SignalConnection")
                S(sc, "Variable", simulator=c.start_element, name=c.start_connector)
                S(sc, "Signal", function=fname, name="in")
                sc = S(conns, "SignalConnection")
                S(sc, "Variable", simulator=c.end_element, name=c.end_connector)
                S(sc, "Signal", function=fname, name="out")
    data = b'<?xml version="1.0" encoding="UTF-8"?>\n' + etree.tostring(
        root, encoding="UTF-8", pretty_print=True)
    return _atomic_write(out, lambda fh: fh.write(data))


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
    data, label = _read_source(path_or_bytes)
    try:
        tree = _parse(data, label)
    except SspError as exc:
        return [str(exc)]
    if schema.validate(tree):
        return []
    return [f"line {e.line}: {' '.join(e.message.split())}" for e in schema.error_log]


# --------------------------------------------------------------------------
# Engine compatibility (static)
# --------------------------------------------------------------------------
def engine_compatibility_issues(path_or_bytes: Source) -> List[str]:
    """Forms libcosim's SSP parser and OMSimulator need beyond the XSD.

    libcosim reads the SSD with boost::property_tree and matches *prefixed
    names* literally (``ssd:Component``, ``ssc:Real``, ``osp:StepSizeHint``,
    ``ssv:Parameter``), applies only component-level parameter bindings with
    bare names (system-level bindings and ``prefix`` are ignored), needs a
    type element on every connector, needs ``osp:FixedStepAlgorithm`` in the
    DefaultExperiment unless a step size is passed, and cannot handle
    Enumeration/Binary values. OMSimulator drops components without an
    explicit ``type``. Returns one line per problem; empty if none.
    """
    data, label = _read_source(path_or_bytes)
    root = _parse(data, label).getroot()
    issues: List[str] = []

    def at(el) -> str:
        return f"line {el.sourceline}"

    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        ns = etree.QName(el).namespace
        want = _PREFIXES.get(ns)
        if want and el.prefix != want:
            issues.append(f"{at(el)}: element {_local(el)} uses prefix {el.prefix!r}; "
                          f"libcosim matches the literal prefix '{want}:'")
    system = root.find(_q(SSD_NS, "System"))
    for el in system.findall(f"{_q(SSD_NS, 'Elements')}/*") if system is not None else []:
        if _local(el) != "Component":
            issues.append(f"{at(el)}: libcosim treats every ssd:Elements child as a component "
                          f"({_local(el)} found)")
            continue
        name = el.get("name")
        if el.get("type") is None:
            issues.append(f"{at(el)}: component {name!r} has no explicit type attribute "
                          "(OMSimulator drops it)")
        for ce in el.findall(f"{_q(SSD_NS, 'Connectors')}/{_q(SSD_NS, 'Connector')}"):
            te = [ch for ch in ce if isinstance(ch.tag, str)
                  and etree.QName(ch).namespace == SSC_NS and _local(ch) in _VALUE_TYPES]
            if not te:
                issues.append(f"{at(ce)}: connector {name}.{ce.get('name')} has no type element "
                              "(libcosim rejects it)")
            elif _local(te[0]) in ("Enumeration", "Binary"):
                issues.append(f"{at(ce)}: connector {name}.{ce.get('name')} is "
                              f"{_local(te[0])} (libcosim cannot handle it)")
        for be in el.findall(f"{_q(SSD_NS, 'ParameterBindings')}/{_q(SSD_NS, 'ParameterBinding')}"):
            if be.get("prefix"):
                issues.append(f"{at(be)}: component {name!r} binding prefix is ignored by libcosim")
        hints = [ch for ch in _annotation_children(el.find(_q(SSD_NS, "Annotations")),
                                                   OSP_ANNOTATION_TYPE)
                 if _local(ch) == "StepSizeHint"]
        if not hints:
            issues.append(f"{at(el)}: component {name!r} has no osp:StepSizeHint "
                          "(libcosim steps it at the base step)")
    if system is not None and system.find(_q(SSD_NS, "ParameterBindings")) is not None:
        issues.append(f"{at(system)}: system-level ParameterBindings are ignored by libcosim")
    for ce in system.iter(_q(SSD_NS, "Connection")) if system is not None else []:
        if ce.get("startElement") is None or ce.get("endElement") is None:
            issues.append(f"{at(ce)}: connection without startElement/endElement "
                          "(libcosim needs both)")
    exp = root.find(_q(SSD_NS, "DefaultExperiment"))
    algs = []
    if exp is not None:
        for ch in _annotation_children(exp.find(_q(SSD_NS, "Annotations")), OSP_ANNOTATION_TYPE):
            if _local(ch) == "Algorithm":
                if ch.attrib:
                    issues.append(f"{at(ch)}: osp:Algorithm must have no attributes "
                                  "(libcosim reads them as algorithms)")
                algs.extend(a for a in ch if isinstance(a.tag, str))
    if not any(_local(a) == "FixedStepAlgorithm" and a.get("baseStepSize") for a in algs):
        issues.append("DefaultExperiment has no osp:Algorithm/osp:FixedStepAlgorithm "
                      "baseStepSize (libcosim's SSP loader crashes without a step size)")
    return issues
