"""XSD validation against the official SSP 1.0 and 2.0 schemas (shipped with pyssp-standard).

Each document is validated against the schemas of the version its root
element declares (``version="1.0"`` or ``"2.0"``; SSP 2.0 keeps the SSP1
namespace URIs). :func:`validate_ssd`, :func:`validate_ssv`,
:func:`validate_ssm` return a list of one-line errors (empty when valid);
:func:`load_checked` parses and validates in one step and raises
:class:`~tfcosim.ssp.model.SspError` with the first error, naming the
version, which is how the reader and the packer take their input (bytes that
validated cleanly before are not checked again: :mod:`~tfcosim.ssp.memo`). With
``lenient=True`` (the reader) it accepts, with a warning saying what
deviates, the deviations of :data:`TOLERATED` that widely used exporters
write. Each schema set is compiled once per process, on first use.
"""
from __future__ import annotations

import functools
import importlib.util
import re
from pathlib import Path
from typing import List, Optional

from lxml import etree

from .model import PREFIXES, SSB_NS, SSD_NS, SSM_NS, SSV_NS, Source, SspError
from .xmltools import PARSER, parse_xml, read_source, short_names, syntax_text

__all__ = ["SCHEMA_DIR", "SCHEMA_DIRS", "SCHEMA_FILES", "VERSIONS", "schema_set", "schema_version",
           "schema_errors", "validate_ssd", "validate_ssv", "validate_ssm", "load_checked", "TOLERATED"]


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
#: SSP version -> the folder of its XSDs
SCHEMA_DIRS = {"1.0": SCHEMA_DIR, "2.0": SCHEMA_DIR / "ssp2"}
VERSIONS = tuple(SCHEMA_DIRS)
SCHEMA_FILES = {
    SSD_NS: "SystemStructureDescription.xsd",
    SSV_NS: "SystemStructureParameterValues.xsd",
    SSM_NS: "SystemStructureParameterMapping.xsd",
    SSB_NS: "SystemStructureSignalDictionary.xsd",
}


@functools.lru_cache(maxsize=None)
def schema_set(version: str = "1.0") -> etree.XMLSchema:
    """One schema set holding all namespaces of SSP ``version`` (so that inline
    ``ssv:ParameterSet`` inside an SSD, matched by ``xs:any lax``, is checked too)."""
    imports = []
    for ns, name in SCHEMA_FILES.items():
        path = SCHEMA_DIRS[version] / name
        if not path.is_file():
            raise SspError(f"SSP {version} schema {path} not found (is pyssp-standard installed?)")
        head = path.read_text(encoding="utf-8")[:4000]
        if not re.search(r"Version:\s*" + re.escape(version), head):
            raise SspError(f"schema {path} is not the SSP {version} schema")
        imports.append(f'<xs:import namespace="{ns}" schemaLocation="{path.as_uri()}"/>')
    wrapper = ('<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema" '
               f'targetNamespace="urn:tfcosim:ssp-{version}-schema-set">' + "".join(imports)
               + "</xs:schema>")
    return etree.XMLSchema(etree.fromstring(wrapper.encode()))


def schema_version(root) -> str:
    """The SSP version whose schemas a document is checked against: ``"2.0"``
    when its root says ``version="2.0"``, else ``"1.0"`` (whose schema then
    reports any other version as invalid)."""
    return "2.0" if (root.get("version") or "").strip() == "2.0" else "1.0"


def _errors(tree, version: str) -> List[str]:
    schema = schema_set(version)
    if schema.validate(tree):
        return []
    return [f"line {e.line}: {short_names(e.message)}" for e in schema.error_log]


def schema_errors(tree: etree._ElementTree, root_ns: str, root_tag: str) -> List[str]:
    """One-line schema errors of a parsed document whose root must be
    ``root_ns:root_tag``, against the schemas of its declared version."""
    root = tree.getroot()
    expected = f"{PREFIXES[root_ns]}:{root_tag}"
    if root.tag != f"{{{root_ns}}}{root_tag}":
        return [f"line {root.sourceline}: root element is {short_names(str(root.tag))}, "
                f"expected {expected} (namespace {root_ns})"]
    return _errors(tree, schema_version(root))


def _system_annotations_first(tree) -> List[str]:
    """OMSimulator before 2.1.1 (its pull request 885, 2020) wrote an
    ``ssd:System``'s ``ssd:Annotations`` as its first child; both schema
    versions put them last. Moves them there; returns what it moved."""
    moved = []
    for system in tree.getroot().iter(f"{{{SSD_NS}}}System"):
        ann = system.find(f"{{{SSD_NS}}}Annotations")
        if ann is not None and ann is not system[len(system) - 1] and \
                any(isinstance(ch.tag, str) for ch in ann.itersiblings()):
            system.remove(ann)
            system.append(ann)
            moved.append(f"line {ann.sourceline}: ssd:Annotations of system {system.get('name')!r} come "
                         "before its other content (as OMSimulator before 2.1.1 writes them; the schema "
                         "puts them last)")
    return moved


#: deviations the reader accepts with a warning: each repairs a parsed tree
#: in place and returns what it changed (one line each)
TOLERATED = (_system_annotations_first,)


def _validate(src: Source, root_ns: str, root_tag: str) -> List[str]:
    data, _ = read_source(src)
    try:
        tree = etree.ElementTree(etree.fromstring(data, PARSER))
    except etree.XMLSyntaxError as exc:
        return [syntax_text(exc)]
    return schema_errors(tree, root_ns, root_tag)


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


def load_checked(data: bytes, label: str, root_ns: str, root_tag: str, *, lenient: bool = False,
                 warnings: Optional[List[str]] = None) -> etree._ElementTree:
    """Parse and validate; :class:`SspError` with the first error (and how
    many more), naming the SSP version validated against. ``lenient``: a
    document that validates once the :data:`TOLERATED` deviations are
    repaired is accepted (repaired), each deviation appended to ``warnings``.
    Bytes that validated cleanly before against the same schemas are not
    checked again (:mod:`~tfcosim.ssp.memo`)."""
    from .memo import remember_valid, validated_before
    tree = parse_xml(data, label)
    if validated_before(data, root_ns, root_tag):     # these very bytes, these schemas: valid
        return tree
    errors = schema_errors(tree, root_ns, root_tag)
    if not errors:
        remember_valid(data, root_ns, root_tag)
    if errors and lenient and tree.getroot().tag == f"{{{root_ns}}}{root_tag}":
        fixed = etree.ElementTree(etree.fromstring(data, PARSER))
        notes = [n for repair in TOLERATED for n in repair(fixed)]
        if notes and not _errors(fixed, schema_version(fixed.getroot())):
            if warnings is not None:
                warnings.extend(f"{label}: {n}: accepted" for n in notes)
            return fixed
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise SspError(f"{label}: does not validate against the SSP {schema_version(tree.getroot())} "
                       f"schema: {errors[0]}{more}")
    return tree

