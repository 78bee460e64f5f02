"""``modelDescription.xml`` (FMI 2.0) from a wrapper's variable table.

The writer reads the same ``VARIABLES`` table that registers the pythonfmu
variables at run time (``fmus/_base.py``), so value references, types,
start values, units and dependencies cannot drift from the running FMU.

FMI 2.0 choices (FMI 2.0.4 §2.2.7-2.2.8):

* inputs: no ``initial`` attribute (not allowed for inputs), a start value;
  Real inputs ``continuous``, Boolean/Integer inputs ``discrete``;
* parameters: ``variability="fixed" initial="exact"`` with the dataclass
  default as start (``repr`` of the float, so it round-trips exactly);
* outputs: ``initial="calculated"`` and no start; Boolean/Integer outputs
  ``discrete``;
* ``ModelStructure/Outputs``: every output with its ``dependencies`` (indices
  of the inputs it depends on directly; ``""`` = none, as for the vehicle);
* ``ModelStructure/InitialUnknowns``: exactly the outputs (they are the
  ``initial="calculated"`` outputs; no calculated parameters, no states).
  Their ``dependencies`` list the knowns of Initialization Mode they depend
  on: inputs and ``initial="exact"`` variables (parameters). Unless a table
  entry narrows it (``Var.init_depends_on``), that is the output's direct
  inputs plus every parameter.

GUID policy: ``guid = uuid5(NAMESPACE, "<ModelIdentifier>:<sha256>")``, where
the SHA-256 covers the variable table, the model attributes and every other
file of the archive (wrapper, base module, ``components`` package, bundled
pythonfmu sources, binaries, shipped terrain files). Same sources and
runtime give the same GUID and byte-identical files; any change of a
bundled byte gives a new GUID. No generation date is written.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
import uuid
import zipfile
from typing import Dict, Iterable, List, Mapping, Optional, Tuple
from xml.etree import ElementTree as ET

__all__ = ["GUID_NAMESPACE", "BASE_UNITS", "unit_definition", "add_unit_definitions", "table_fingerprint",
           "content_uuid", "fmu_guid", "start_literal", "initial_dependencies", "model_description_xml",
           "check_model_description", "read_model_description_bytes"]

#: Namespace of the name-based (version 5) GUIDs of tfcosim FMUs.
GUID_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "urn:tfcosim:fmu-guid:v1")

#: the SI base units of a ``BaseUnit`` element, in the order FMI lists them
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
#: symbol -> (base-unit exponents, factor to SI)
_SYMBOLS: Dict[str, Tuple[Dict[str, int], float]] = {
    "kg": ({"kg": 1}, 1.0), "m": ({"m": 1}, 1.0), "s": ({"s": 1}, 1.0), "A": ({"A": 1}, 1.0),
    "K": ({"K": 1}, 1.0), "mol": ({"mol": 1}, 1.0), "cd": ({"cd": 1}, 1.0),
    "rad": ({"rad": 1}, 1.0), "deg": ({"rad": 1}, math.pi / 180.0),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0), "J": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "W": ({"kg": 1, "m": 2, "s": -3}, 1.0), "Hz": ({"s": -1}, 1.0),
}
_FACTOR = re.compile(r"^([A-Za-z]+)(-?\d+)?$")


def unit_definition(unit: str) -> Tuple[Dict[str, int], float]:
    """Base-unit exponents and factor of a unit symbol such as ``"kg.m2/s"``.

    Grammar: ``numerator["/"denominator]``, each a ``.``-separated product of
    known symbols with optional integer exponents; ``"1"`` is dimensionless
    (also as numerator, ``"1/s"``).

    Raises
    ------
    ValueError
        For an unknown symbol, so every unit in a table is defined.
    """
    parts = unit.split("/")
    if not unit or len(parts) > 2:
        raise ValueError(f"cannot parse unit {unit!r}")
    exps: Dict[str, int] = {}
    factor = 1.0
    for sign, part in zip((1, -1), parts):
        if part == "1":
            continue
        for token in part.split("."):
            m = _FACTOR.match(token)
            if not m or m.group(1) not in _SYMBOLS:
                raise ValueError(f"unknown unit symbol {token!r} in {unit!r}")
            base, f = _SYMBOLS[m.group(1)]
            power = int(m.group(2) or 1) * sign
            for k, e in base.items():
                exps[k] = exps.get(k, 0) + e * power
            factor *= f ** power
    return {k: e for k, e in exps.items() if e}, factor


def add_unit_definitions(root, units: Iterable[str]) -> None:
    """Append ``UnitDefinitions`` (one ``Unit`` with its ``BaseUnit`` per symbol,
    in the order given) to a ``fmiModelDescription`` element; FMI 2 and 3 alike."""
    unit_defs = ET.SubElement(root, "UnitDefinitions")
    for u in units:
        exps, factor = unit_definition(u)
        attrs = {k: str(exps[k]) for k in BASE_UNITS if k in exps}
        if factor != 1.0:
            attrs["factor"] = _fmt_float(factor)
        ET.SubElement(ET.SubElement(unit_defs, "Unit", {"name": u}), "BaseUnit", attrs)


def table_fingerprint(cls) -> bytes:
    """The variable table and the model attributes of wrapper class ``cls``, as bytes."""
    table = [list(v) for v in cls.VARIABLES]
    attrs = [cls.MODEL_IDENTIFIER, cls.DESCRIPTION, repr(cls.DEFAULT_STEP),
             bool(cls.CAN_GET_AND_SET_FMU_STATE), bool(cls.CAN_SERIALIZE_FMU_STATE),
             sorted(cls.log_categories.items())]
    return json.dumps([attrs, table], sort_keys=True, default=repr).encode()


def content_uuid(cls, files: Mapping[str, bytes], salt: bytes, namespace: uuid.UUID) -> str:
    """``uuid5(namespace, "<ModelIdentifier>:<sha256>")``, the SHA-256 over
    ``salt``, :func:`table_fingerprint` and every archive member (names and
    contents, sorted): the FMI 2 GUID and the FMI 3 instantiation token."""
    h = hashlib.sha256(salt)
    h.update(table_fingerprint(cls))
    for name in sorted(files):
        h.update(b"\0" + name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return str(uuid.uuid5(namespace, f"{cls.MODEL_IDENTIFIER}:{h.hexdigest()}"))


def fmu_guid(cls, files: Mapping[str, bytes]) -> str:
    """GUID of the FMU of wrapper class ``cls`` with archive ``files``
    (arcname -> bytes, without ``modelDescription.xml``); see the module
    docstring."""
    return content_uuid(cls, files, b"tfcosim-fmu-guid-v1\0", GUID_NAMESPACE)


def start_literal(type_: str, value) -> str:
    """A start value as FMI writes it (``repr`` of a Real, so it round-trips;
    ``true``/``false``); ValueError for a non-finite Real."""
    if type_ == "Real":
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"start value {value!r} is not finite")
        return repr(v)
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Integer":
        return str(int(value))
    return str(value)


def _fmt_float(x: float) -> str:
    return repr(float(x))


def initial_dependencies(var, parameters: Iterable[str]) -> Tuple[str, ...]:
    """The knowns of Initialization Mode an output depends on: its
    ``init_depends_on`` if the table narrows it, else its direct inputs and
    every parameter."""
    if var.init_depends_on is not None:
        return tuple(var.init_depends_on)
    return tuple(var.depends_on) + tuple(parameters)


def model_description_xml(cls, guid: str, generation_tool: Optional[str] = None) -> bytes:
    """The complete ``modelDescription.xml`` of wrapper class ``cls``."""
    import pythonfmu

    table = cls.VARIABLES
    index = {v.name: i + 1 for i, v in enumerate(table)}
    parameters = [v.name for v in table if v.causality == "parameter"]
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": cls.MODEL_IDENTIFIER,
        "guid": guid,
        "description": cls.DESCRIPTION,
        "generationTool": generation_tool or f"tfcosim.build (pythonfmu {pythonfmu.__version__} runtime)",
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })
    state = "true" if cls.CAN_GET_AND_SET_FMU_STATE else "false"
    serialize = "true" if cls.CAN_SERIALIZE_FMU_STATE else "false"
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": cls.MODEL_IDENTIFIER,
        "needsExecutionTool": "true",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": state,
        "canSerializeFMUstate": serialize,
        "providesDirectionalDerivative": "false",
    })
    add_unit_definitions(root, sorted({v.unit for v in table if v.type == "Real"}))
    cats = ET.SubElement(root, "LogCategories")
    for name, desc in cls.log_categories.items():
        ET.SubElement(cats, "Category", {"name": name, "description": desc})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stepSize": _fmt_float(cls.DEFAULT_STEP)})

    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(table):
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.initial is not None:
            attrs["initial"] = v.initial
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        tattrs = {}
        if v.start is not None:
            tattrs["start"] = start_literal(v.type, v.start)
        if v.type == "Real":
            tattrs["unit"] = v.unit
        ET.SubElement(sv, v.type, tattrs)

    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in table if v.causality == "output"]
    if outputs:
        out_el = ET.SubElement(ms, "Outputs")
        for v in outputs:
            deps = sorted(index[n] for n in v.depends_on)
            ET.SubElement(out_el, "Unknown", {"index": str(index[v.name]),
                                              "dependencies": " ".join(map(str, deps))})
        init_el = ET.SubElement(ms, "InitialUnknowns")
        for v in outputs:
            deps = sorted({index[n] for n in initial_dependencies(v, parameters)})
            ET.SubElement(init_el, "Unknown", {"index": str(index[v.name]),
                                               "dependencies": " ".join(map(str, deps))})
    ET.indent(root, "  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode").encode() + b"\n"


def read_model_description_bytes(fmu_path) -> bytes:
    """The ``modelDescription.xml`` of an FMU archive."""
    with zipfile.ZipFile(fmu_path) as zf:
        return zf.read("modelDescription.xml")


def check_model_description(xml: bytes) -> List[str]:
    """Checks beyond ``fmpy validate`` that strict importers (libcosim, Ecos) rely on:
    every variable has a description, every Real a unit, every output a
    ``dependencies`` attribute in Outputs and InitialUnknowns, outputs are
    ``initial="calculated"``, non-Real outputs are ``discrete``."""
    problems = []
    root = ET.fromstring(xml)
    svs = root.findall("./ModelVariables/ScalarVariable")
    for sv in svs:
        name = sv.get("name")
        if not sv.get("description"):
            problems.append(f'variable "{name}" has no description')
        typ = sv[0]
        if typ.tag == "Real" and not typ.get("unit"):
            problems.append(f'Real variable "{name}" has no unit')
        if sv.get("causality") == "output":
            if sv.get("initial") != "calculated":
                problems.append(f'output "{name}" is not initial="calculated"')
            if typ.tag != "Real" and sv.get("variability") != "discrete":
                problems.append(f'{typ.tag} output "{name}" must be variability="discrete"')
    for section in ("Outputs", "InitialUnknowns"):
        for u in root.findall(f"./ModelStructure/{section}/Unknown"):
            if u.get("dependencies") is None:
                name = svs[int(u.get("index")) - 1].get("name")
                problems.append(f'ModelStructure/{section}: output "{name}" has no dependencies '
                                "attribute (importers then assume it depends on every input)")
    return problems


if __name__ == "__main__":
    # the tables of docs/fmus.md moved to tfcosim.build.fmudoc (which builds the FMUs; importing
    # it here would make build <-> modeldesc a cycle again)
    raise SystemExit("python -m tfcosim.build.modeldesc: docs/fmus.md is regenerated by "
                     "`python -m tfcosim.build.fmudoc`")
