"""Every FMU passes fmpy's validation and our stricter modelDescription checks,
and the modelDescription states what the wrapper table and the components
define."""
import re
import subprocess
import sys
import zipfile
import xml.etree.ElementTree as ET

import pytest

from tfcosim_physics._params import fields_with_meta
from tfcosim_physics.controller import ControllerParams
from tfcosim_physics.extractor import ExtractorParams
from tfcosim_physics.sounders import SounderParams
from tfcosim_physics.vehicle import CurrentParams, NavigationParams, VehicleInitial, VehicleParams
from tfcosim.build.builder import FMU_MODULES, validate_fmus, wrapper_class
from tfcosim.build.modeldesc import check_model_description, unit_definition

NAMES = tuple(FMU_MODULES)

PARAMETER_CLASSES = {
    "AuvDynamics": (VehicleParams, VehicleInitial, CurrentParams, NavigationParams),
    "SounderArray": (SounderParams,),
    "TerrainExtractor": (ExtractorParams,),
    "BacksteppingController": (ControllerParams, VehicleParams),
}

SPEC_VARIABLES = {   # the interface of docs/fmus.md: names other tools rely on
    "AuvDynamics": ({"delta_s", "delta_r", "tau_u"},
                    {"x", "y", "z", "theta", "psi", "u", "v", "w", "q", "r"}),
    "SounderArray": ({"x", "y", "z", "theta", "psi"},
                     {"d1", "d2", "d3", "valid1", "valid2", "valid3", "h_true", "seabed_depth"}),
    "TerrainExtractor": ({"d1", "d2", "d3", "valid1", "valid2", "valid3", "z", "theta", "u"},
                         {"h", "k_ab", "k_bc", "k_ac", "delta_h", "feature_case", "h_e", "z_d",
                          "bottom_lock"}),
    "BacksteppingController": ({"z_d", "z", "theta", "q", "u", "w", "x", "y", "psi", "r"},
                               {"delta_s", "delta_r", "tau_u", "theta_d", "z_e"}),
}


def _md(path):
    with zipfile.ZipFile(path) as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


def test_validate_fmus_reports_no_problem(fmu_paths):
    assert validate_fmus(fmu_paths) == {name: [] for name in NAMES}


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_command_line(fmu_paths, name):
    """``fmpy validate X.fmu`` (the CLI, run as ``python -m fmpy``) finds no problem."""
    res = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu_paths[name])],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "No problems found" in res.stdout


def test_validation_detects_a_broken_model_description(fmu_paths, tmp_path):
    """The checks can fail: drop a unit, a dependencies attribute and a description."""
    src = fmu_paths["BacksteppingController"]
    xml = zipfile.ZipFile(src).read("modelDescription.xml").decode()
    broken = re.sub(r'(<Unknown index="\d+") dependencies="[^"]*"', r"\1", xml, count=1)
    broken = re.sub(r' description="[^"]*" causality="input"', ' causality="input"', broken, count=1)
    broken = broken.replace('unit="N" />', "/>", 1)
    assert broken.count("dependencies=") == xml.count("dependencies=") - 1
    problems = check_model_description(broken.encode())
    assert any("no unit" in p for p in problems)
    assert any("no dependencies" in p for p in problems)
    assert any("no description" in p for p in problems)
    bad = tmp_path / "BacksteppingController.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, broken.encode() if item.filename == "modelDescription.xml" else data)
    assert validate_fmus([bad])["BacksteppingController"]


@pytest.mark.parametrize("name", NAMES)
def test_spec_interface_and_fmi_attributes(fmu_paths, name):
    root = _md(fmu_paths[name])
    assert root.get("fmiVersion") == "2.0"
    assert "generationDateAndTime" not in root.attrib
    cs = root.find("CoSimulation")
    assert cs.get("modelIdentifier") == name
    assert cs.get("needsExecutionTool") == "true"
    assert cs.get("canHandleVariableCommunicationStepSize") == "true"
    assert cs.get("canBeInstantiatedOnlyOncePerProcess") == "false"
    assert cs.get("canNotUseMemoryManagementFunctions") == "true"
    assert cs.get("canGetAndSetFMUstate") == "true"
    assert cs.get("canSerializeFMUstate") == ("true" if name == "AuvDynamics" else "false")
    step = float(root.find("DefaultExperiment").get("stepSize"))
    assert step == (0.02 if name in ("AuvDynamics", "BacksteppingController") else 0.5)
    svs = root.findall("./ModelVariables/ScalarVariable")
    ins = {sv.get("name") for sv in svs if sv.get("causality") == "input"}
    outs = {sv.get("name") for sv in svs if sv.get("causality") == "output"}
    spec_in, spec_out = SPEC_VARIABLES[name]
    assert spec_in <= ins and spec_out <= outs
    # value references are the table order
    assert [int(sv.get("valueReference")) for sv in svs] == list(range(len(svs)))
    assert [sv.get("name") for sv in svs] == [v.name for v in wrapper_class(name).VARIABLES]
    for sv in svs:
        typ = sv[0]
        if sv.get("causality") == "output":
            assert sv.get("initial") == "calculated" and typ.get("start") is None
            if typ.tag in ("Boolean", "Integer"):
                assert sv.get("variability") == "discrete"
        if sv.get("causality") == "parameter":
            assert (sv.get("variability"), sv.get("initial")) == ("fixed", "exact")
    # every unit used is defined with its base-unit exponents
    defined = {}
    for u in root.findall("./UnitDefinitions/Unit"):
        bu = u.find("BaseUnit")
        defined[u.get("name")] = ({k: int(v) for k, v in bu.attrib.items() if k != "factor"},
                                  float(bu.get("factor", "1")))
    used = {sv[0].get("unit") for sv in svs if sv[0].tag == "Real"}
    assert used == set(defined)
    for u, (exps, factor) in defined.items():
        assert (exps, factor) == unit_definition(u)


def test_unit_definitions_are_physical():
    assert unit_definition("N") == ({"kg": 1, "m": 1, "s": -2}, 1.0)
    assert unit_definition("kg.m2/s") == ({"kg": 1, "m": 2, "s": -1}, 1.0)
    assert unit_definition("1/m") == ({"m": -1}, 1.0)
    assert unit_definition("1") == ({}, 1.0)
    exps, factor = unit_definition("deg")
    assert exps == {"rad": 1} and factor == pytest.approx(0.017453292519943295, rel=1e-15)
    with pytest.raises(ValueError):
        unit_definition("furlong")


@pytest.mark.parametrize("name", NAMES)
def test_parameters_are_the_dataclass_fields(fmu_paths, name):
    """One fixed parameter per dataclass field, in field order, with the field's
    default (exactly), unit and description."""
    root = _md(fmu_paths[name])
    params = [sv for sv in root.findall("./ModelVariables/ScalarVariable")
              if sv.get("causality") == "parameter"]
    fields = [f for cls in PARAMETER_CLASSES[name] for f in fields_with_meta(cls)]
    strings = {"SounderArray": {"terrain": "table3"}, "AuvDynamics": {"current_file": "", "current_origin": ""}}
    extra = list(strings.get(name, {}))     # String parameters after the fields, with their defaults
    assert [sv.get("name") for sv in params] == [f.name for f in fields] + extra
    for sv, f in zip(params, fields):
        typ = sv[0]
        assert sv.get("description") == f.metadata["description"]
        if isinstance(f.default, bool):
            assert typ.tag == "Boolean"
        elif isinstance(f.default, int):
            assert typ.tag == "Integer" and int(typ.get("start")) == f.default
        elif isinstance(f.default, float):
            assert typ.tag == "Real" and float(typ.get("start")) == f.default
            assert typ.get("unit") == f.metadata["unit"]
    for sv in params[len(fields):]:
        assert sv[0].tag == "String" and sv[0].get("start") == strings[name][sv.get("name")]

