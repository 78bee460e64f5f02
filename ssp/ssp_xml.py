"""The SSP 1.0 XML pieces ``generate.py`` writes with: the namespaces, the
unit table, number formatting and element helpers (beside it so that the
generator stays a script that runs before the package is installed)."""
from __future__ import annotations

import math
from typing import Dict, Optional, Tuple

from lxml import etree

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"
FMU_MIME = "application/x-fmu-sharedlibrary"

# --------------------------------------------------------------------------
# Units: name -> (BaseUnit exponents, factor)
# --------------------------------------------------------------------------
UNITS: Dict[str, Tuple[Dict[str, int], Optional[float]]] = {
    "1": ({}, None),
    "m": ({"m": 1}, None),
    "s": ({"s": 1}, None),
    "rad": ({"rad": 1}, None),
    "deg": ({"rad": 1}, math.pi / 180.0),
    "m/s": ({"m": 1, "s": -1}, None),
    "rad/s": ({"rad": 1, "s": -1}, None),
    "N": ({"kg": 1, "m": 1, "s": -2}, None),
    "1/m": ({"m": -1}, None),
    "1/s": ({"s": -1}, None),
    "s/m2": ({"m": -2, "s": 1}, None),
}
BASE_UNIT_ORDER = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def fmt_real(value: float) -> str:
    """Shortest round-trip text of a float; integral values without '.0'."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"non-finite value {value!r}")
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


def q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def unit_element(parent, name: str) -> None:
    exps, factor = UNITS[name]
    unit = etree.SubElement(parent, q(SSC_NS, "Unit"), name=name)
    base = etree.SubElement(unit, q(SSC_NS, "BaseUnit"))
    for key in BASE_UNIT_ORDER:
        if exps.get(key):
            base.set(key, str(exps[key]))
    if factor is not None:
        base.set("factor", repr(factor))


def serialize(root, header: str) -> bytes:
    """The XML file's bytes, with ``header`` as a comment before the root."""
    tree = etree.ElementTree(root)
    root.addprevious(etree.Comment(header))
    body = etree.tostring(tree, encoding="UTF-8", pretty_print=True)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + body


def value_type(value: object) -> str:
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    if isinstance(value, float):
        return "Real"
    if isinstance(value, str):
        return "String"
    raise TypeError(f"unsupported parameter value {value!r}")
