"""XSD validation against the official SSP 1.0 schemas (shipped with pyssp-standard).

:func:`validate_ssd`, :func:`validate_ssv`, :func:`validate_ssm` return a list
of one-line errors (empty when valid); :func:`load_checked` parses and
validates in one step and raises :class:`~tfcosim.ssp.model.SspError` with
the first error, which is how the reader and the packer take their input.
The schema set is compiled once per process, on first use.
"""
from __future__ import annotations

import functools
import importlib.util
import re
from pathlib import Path
from typing import List

from lxml import etree

from .model import PREFIXES, SSB_NS, SSD_NS, SSM_NS, SSV_NS, Source, SspError
from .xmltools import PARSER, parse_xml, read_source, short_names, syntax_text

__all__ = ["SCHEMA_DIR", "SCHEMA_FILES", "schema_set", "schema_errors", "validate_ssd", "validate_ssv",
           "validate_ssm", "load_checked"]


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
SCHEMA_FILES = {
    SSD_NS: "SystemStructureDescription.xsd",
    SSV_NS: "SystemStructureParameterValues.xsd",
    SSM_NS: "SystemStructureParameterMapping.xsd",
    SSB_NS: "SystemStructureSignalDictionary.xsd",
}


@functools.lru_cache(maxsize=None)
def schema_set() -> etree.XMLSchema:
    """One schema set holding all SSP 1.0 namespaces (so that inline
    ``ssv:ParameterSet`` inside an SSD, matched by ``xs:any lax``, is checked too)."""
    imports = []
    for ns, name in SCHEMA_FILES.items():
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


def schema_errors(tree: etree._ElementTree, root_ns: str, root_tag: str) -> List[str]:
    """One-line schema errors of a parsed document whose root must be ``root_ns:root_tag``."""
    root = tree.getroot()
    expected = f"{PREFIXES[root_ns]}:{root_tag}"
    if root.tag != f"{{{root_ns}}}{root_tag}":
        return [f"line {root.sourceline}: root element is {short_names(str(root.tag))}, "
                f"expected {expected} (namespace {root_ns})"]
    schema = schema_set()
    if schema.validate(tree):
        return []
    return [f"line {e.line}: {short_names(e.message)}" for e in schema.error_log]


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


def load_checked(data: bytes, label: str, root_ns: str, root_tag: str) -> etree._ElementTree:
    """Parse and validate; :class:`SspError` with the first error (and how many more)."""
    tree = parse_xml(data, label)
    errors = schema_errors(tree, root_ns, root_tag)
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise SspError(f"{label}: does not validate against the SSP 1.0 schema: "
                       f"{errors[0]}{more}")
    return tree

