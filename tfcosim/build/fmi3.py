"""FMI 3.0 builds of the four FMUs (optional; ``pip install tfcosim[fmi3]``).

One description, two emitters: the variable table of each wrapper
(``fmus/*.py``, ``VARIABLES`` built with ``fmus/_vars.py``) is the only
description of an FMU's interface. :mod:`tfcosim.build.modeldesc` writes the FMI
2.0 ``modelDescription.xml`` from it; :func:`model_description_xml_fmi3`
writes the FMI 3.0 one from the same table (Real -> Float64, Integer ->
Int32, Boolean, String; same names, units, start values, descriptions and
output dependencies). Every variable's value reference is its 1-based
position in ``ModelVariables``: the independent variable ``time`` comes
first with value reference 1, each table variable has its FMI 2 value
reference + 2. FMI 3 dependencies are value references; OMSimulator reads
them as 1-based positions (the FMI 2 meaning of the indices), so with this
layout both readings name the same variable. (With ``time`` = 0 first, as
the Reference-FMUs number it, each dependency lands on the variable before
the one named; with FMI 2's value references kept, a dependency on value
reference 0 is rejected.)

The FMI 3 archive runs the *same* Python code as the FMI 2 one. Its
``resources/`` hold everything the FMI 2 FMU has (wrapper, base module,
``components``, pythonfmu's Python sources) plus pythonfmu3's Python
sources and a small adapter module: a ``pythonfmu3.Fmi3Slave`` subclass,
found by pythonfmu3's runtime, that creates the FMI 2 wrapper instance and
forwards every call to it (``get_float64`` -> ``get_real``, ``do_step``,
FMU state, log queue). The binary is pythonfmu3's runtime
(``binaries/x86_64-linux/<ModelIdentifier>.so``), behind the same C launcher
as the FMI 2 builds when a C compiler is found (:mod:`tfcosim.build.launcher`).

What pythonfmu3 (0.3.x) cannot do that we need, and what we do instead:

* ``Fmi3SlaveBase.to_xml`` writes ``ModelStructure/Output`` and
  ``InitialUnknown`` without ``dependencies``: every output would depend on
  every input, and the four FMUs would form an algebraic loop through the
  Boolean signals that no solver handles (seen in OMSimulator). It also lists every
  continuous *input* as an InitialUnknown. We write the XML ourselves.
* Its ``instantiationToken`` is ``uuid1()`` (new on every build, not
  reproducible); ours is derived from the archive content like the FMI 2
  GUID.
* Its builder imports and instantiates the script to produce the XML and
  writes zip entries with the current time; we write the archive
  deterministically (sorted entries, fixed timestamps).
* Our master runs them (:mod:`tfcosim.cosim.fmi3host`), bit-equal to the FMI 2
  builds; they are also checked with fmpy (validation,
  ``fmpy.simulate_fmu``, ``FMU3Slave``) and Ecos. See docs/interoperability.md.
"""
from __future__ import annotations

import os
import uuid
from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Optional, Union
from xml.etree import ElementTree as ET

from tfcosim.build import launcher
from tfcosim.build.builder import FMU_MODULES, fmu_files, guid_members, wrapper_class, write_fmu
from tfcosim.build.modeldesc import add_unit_definitions, content_uuid, initial_dependencies, start_literal

__all__ = ["available", "ADAPTER_PREFIX", "model_description_xml_fmi3", "fmu3_files",
           "build_fmu3", "build_fmus3", "validate_fmus3"]

PathLike = Union[str, os.PathLike]

#: adapter module name inside the FMU: ``tfcosim3_<wrapper module>``
ADAPTER_PREFIX = "tfcosim3_"
_TOKEN_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "urn:tfcosim:fmu-token:fmi3:v1")
#: value reference of the independent variable ``time``, the first variable
TIME_VR = 1
#: FMI 3 value reference = FMI 2 value reference (table position) + VR_OFFSET:
#: every variable's value reference is its 1-based position in ModelVariables
VR_OFFSET = 2
_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
_PLATFORMS = (("x86_64-linux", ".so"), ("x86_64-windows", ".dll"), ("x86_64-darwin", ".dylib"),
              ("aarch64-darwin", ".dylib"))


def available() -> Optional[str]:
    """None if pythonfmu3 can be imported, else the reason."""
    try:
        import pythonfmu3  # noqa: F401
    except Exception as e:  # noqa: BLE001
        return f"pythonfmu3 is not installed ({e}); pip install 'tfcosim[fmi3]'"
    return None


def model_description_xml_fmi3(cls, token: str, generation_tool: Optional[str] = None) -> bytes:
    """FMI 3.0 ``modelDescription.xml`` of wrapper class ``cls`` from its
    variable table: ``time`` is value reference :data:`TIME_VR` (1), each
    table variable its table position + :data:`VR_OFFSET` (its FMI 2 value
    reference + 2), so every value reference is the variable's 1-based
    position in ``ModelVariables``."""
    import pythonfmu3

    table = cls.VARIABLES
    vr_of = {v.name: i + VR_OFFSET for i, v in enumerate(table)}
    parameters = [v.name for v in table if v.causality == "parameter"]
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0",
        "modelName": cls.MODEL_IDENTIFIER,
        "instantiationToken": "{" + token + "}",
        "description": cls.DESCRIPTION,
        "generationTool": generation_tool or f"tfcosim.build.fmi3 (pythonfmu3 {pythonfmu3.__version__} runtime)",
        "variableNamingConvention": "flat",
    })
    state = "true" if cls.CAN_GET_AND_SET_FMU_STATE else "false"
    serialize = "true" if cls.CAN_SERIALIZE_FMU_STATE else "false"
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": cls.MODEL_IDENTIFIER,
        "needsExecutionTool": "true",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": state,
        "canSerializeFMUState": serialize,
        "canHandleVariableCommunicationStepSize": "true",
        "hasEventMode": "false",
        "providesIntermediateUpdate": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false",
    })
    add_unit_definitions(root, sorted({v.unit for v in table if v.type == "Real"} | {"s"}))
    cats = ET.SubElement(root, "LogCategories")
    for name, desc in cls.log_categories.items():
        ET.SubElement(cats, "Category", {"name": name, "description": desc.replace("fmi2", "fmi3")})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stepSize": repr(float(cls.DEFAULT_STEP))})

    mv = ET.SubElement(root, "ModelVariables")
    # FMI 3.0 (and fmpy's validation) wants exactly one independent variable;
    # first, so that value reference == 1-based position holds for every variable
    if "time" in vr_of:
        raise ValueError(f"{cls.MODEL_IDENTIFIER}: a table variable is named 'time'")
    ET.SubElement(mv, "Float64", {"name": "time", "valueReference": str(TIME_VR),
                                  "description": "simulation time (independent variable)",
                                  "causality": "independent", "variability": "continuous",
                                  "unit": "s"})
    for v in table:
        vr = vr_of[v.name]
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.causality == "output":
            attrs["initial"] = "calculated"
        elif v.causality == "parameter":
            attrs["initial"] = "exact"
        if v.type == "Real":
            attrs["unit"] = v.unit
        el = ET.SubElement(mv, _TYPE[v.type], attrs)
        if v.start is not None:
            if v.type == "String":
                ET.SubElement(el, "Start", {"value": str(v.start)})
            else:
                el.set("start", start_literal(v.type, v.start))
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in table if v.causality == "output"]
    for v in outputs:
        ET.SubElement(ms, "Output", {"valueReference": str(vr_of[v.name]),
                                     "dependencies": " ".join(str(vr_of[n]) for n in
                                                              sorted(v.depends_on, key=vr_of.get))})
    for v in outputs:
        deps = sorted({vr_of[n] for n in initial_dependencies(v, parameters)})
        ET.SubElement(ms, "InitialUnknown", {"valueReference": str(vr_of[v.name]),
                                             "dependencies": " ".join(map(str, deps))})
    ET.indent(root, "  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode").encode() + b"\n"


_ADAPTER = '''"""FMI 3.0 adapter (generated by tfcosim.build.fmi3): pythonfmu3's runtime finds
the class below; it forwards every call to the FMI 2 wrapper
{module}.{mi}, which holds the variable table and the component. FMI 3
value reference {time_vr} is the independent variable "time"; every other one is
the FMI 2 value reference + {offset}."""
from pythonfmu3 import Fmi3Slave

import {module} as _wrapper

_Inner = _wrapper.{mi}
#: references parked before an exception crosses into the runtime, which then
#: drops its own references to the instance, its class and its log queue
_KEEPALIVE = []


def _inner_vrs(vrs):
    return [vr - {offset} for vr in vrs]


def _forward(name):
    def call(self, *args):
        try:
            return getattr(self._inner, name)(*args)
        except BaseException:
            _KEEPALIVE.append((self, self.log_queue, type(self)))
            raise
    call.__name__ = name
    return call


def _forward_get(name):
    def get(self, vrs):
        try:
            return getattr(self._inner, name)(_inner_vrs(vrs))
        except BaseException:
            _KEEPALIVE.append((self, self.log_queue, type(self)))
            raise
    get.__name__ = name
    return get


def _forward_set(name):
    def put(self, vrs, values):
        try:
            return getattr(self._inner, name)(_inner_vrs(vrs), values)
        except BaseException:
            _KEEPALIVE.append((self, self.log_queue, type(self)))
            raise
    put.__name__ = name
    return put


class {mi}(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._inner = _Inner(instance_name=kwargs["instance_name"],
                             resources=kwargs.get("resources"), visible=kwargs.get("visible", False))
        self.modelName = _Inner.MODEL_IDENTIFIER
        self.description = _Inner.DESCRIPTION
        self.log_queue = self._inner.log_queue

    def do_step(self, current_time, step_size):
        try:
            ok = self._inner.do_step(current_time, step_size)
        except BaseException:
            _KEEPALIVE.append((self, self.log_queue, type(self)))
            raise
        return bool(ok)

    setup_experiment = _forward("setup_experiment")
    enter_initialization_mode = _forward("enter_initialization_mode")
    exit_initialization_mode = _forward("exit_initialization_mode")
    terminate = _forward("terminate")

    def get_float64(self, vrs):
        if {time_vr} not in vrs:
            return self._get_real(vrs)
        return [float(self._inner._time) if vr == {time_vr} else self._get_real([vr])[0] for vr in vrs]

    _get_real = _forward_get("get_real")
    set_float64 = _forward_set("set_real")
    get_int32 = _forward_get("get_integer")
    set_int32 = _forward_set("set_integer")
    get_boolean = _forward_get("get_boolean")
    set_boolean = _forward_set("set_boolean")
    get_string = _forward_get("get_string")
    set_string = _forward_set("set_string")
    _get_fmu_state = _forward("_get_fmu_state")
    _set_fmu_state = _forward("_set_fmu_state")

    @staticmethod
    def _fmu_state_to_bytes(state):
        return _Inner._fmu_state_to_bytes(state)

    @staticmethod
    def _fmu_state_from_bytes(data):
        return _Inner._fmu_state_from_bytes(data)
'''


def fmu3_files(model_identifier: str, terrain_files: Iterable[PathLike] = ()) -> Dict[str, bytes]:
    """Every member of the FMI 3 archive except ``modelDescription.xml``."""
    import pythonfmu3

    files = {k: v for k, v in fmu_files(model_identifier, terrain_files).items()
             if not k.startswith("binaries/")}
    module = FMU_MODULES[model_identifier]
    adapter = ADAPTER_PREFIX + module
    files[f"resources/{adapter}.py"] = _ADAPTER.format(module=module, mi=model_identifier,
                                                       time_vr=TIME_VR, offset=VR_OFFSET).encode()
    files["resources/slavemodule.txt"] = adapter.encode()
    here = Path(pythonfmu3.__file__).resolve().parent
    for p in sorted(here.glob("*.py")):
        files[f"resources/pythonfmu3/{p.name}"] = p.read_bytes()
    for platform, suffix in _PLATFORMS:
        libs = sorted((here / "resources" / "binaries" / platform).glob(f"*{suffix}"))
        if libs:
            files[f"binaries/{platform}/{model_identifier}{suffix}"] = libs[0].read_bytes()
    if f"binaries/x86_64-linux/{model_identifier}.so" not in files:
        raise RuntimeError(f"pythonfmu3 ships no x86_64-linux runtime in {here / 'resources' / 'binaries'}")
    return files


def _token(cls, files: Mapping[str, bytes]) -> str:
    """The instantiation token: derived from the content like the FMI 2 GUID."""
    return content_uuid(cls, files, b"tfcosim-fmu-token-fmi3-v1\0", _TOKEN_NAMESPACE)


def build_fmu3(model_identifier: str, out_dir: PathLike = "build/fmus3",
               terrain_files: Iterable[PathLike] = ()) -> Path:
    """Build one FMI 3.0 FMU into ``out_dir/<model_identifier>.fmu``."""
    reason = available()
    if reason:
        raise RuntimeError(reason)
    cls = wrapper_class(model_identifier)
    files = launcher.apply(model_identifier, fmu3_files(model_identifier, terrain_files), 3)[0]
    files["modelDescription.xml"] = model_description_xml_fmi3(cls, _token(cls, guid_members(files)))
    return write_fmu(Path(out_dir) / f"{model_identifier}.fmu", files)


def build_fmus3(out_dir: PathLike = "build/fmus3") -> Dict[str, Path]:
    """The four FMI 3.0 FMUs; ``{model_identifier: path}``."""
    return {mi: build_fmu3(mi, out_dir) for mi in FMU_MODULES}


def validate_fmus3(paths: Mapping[str, PathLike]) -> Dict[str, List[str]]:
    """``fmpy.validation.validate_fmu`` problems per FMU (empty = valid)."""
    from fmpy.validation import validate_fmu
    return {name: list(validate_fmu(str(p))) for name, p in paths.items()}


def main(argv: Optional[Iterable[str]] = None) -> int:
    """``python -m tfcosim.build.fmi3 [OUT_DIR]``: build and validate the FMI 3 FMUs."""
    import sys
    args = list(sys.argv[1:] if argv is None else argv)
    out = Path(args[0]) if args else Path("build/fmus3")
    paths = build_fmus3(out)
    problems = validate_fmus3(paths)
    for name, path in paths.items():
        print(f"{path}: " + ("valid" if not problems[name] else "; ".join(problems[name])))
    return 1 if any(problems.values()) else 0


if __name__ == "__main__":
    raise SystemExit(main())
