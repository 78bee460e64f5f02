"""FMI 3.0 builds of the four FMUs (tfcosim.build.fmi3, optional extra ``fmi3``)."""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from tfcosim import engines, ssp
from tfcosim.build import fmi3
from tfcosim.build.builder import FMU_MODULES

pytestmark = pytest.mark.skipif(fmi3.available() is not None, reason=str(fmi3.available()))


@pytest.fixture(scope="module")
def fmus3(tmp_path_factory):
    return fmi3.build_fmus3(tmp_path_factory.mktemp("fmus3"))


def _md(path):
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def test_fmi3_fmus_pass_fmpy_validation(fmus3):
    assert fmi3.validate_fmus3(fmus3) == {mi: [] for mi in FMU_MODULES}


@pytest.mark.parametrize("model", list(FMU_MODULES))
def test_fmpy_validate_command_line(fmus3, model):
    proc = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmus3[model])],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_same_table_two_emitters(fmus3, built):
    """Same names, causalities, units, start values and output dependencies
    as the FMI 2 modelDescription (one table); value references shifted by
    fmi3.VR_OFFSET behind ``time``."""
    t3 = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}
    for mi, path in fmus3.items():
        r2, r3 = _md(built / "fmus" / f"{mi}.fmu"), _md(path)
        assert r3.get("fmiVersion") == "3.0"
        v2 = [(sv.get("name"), sv.get("valueReference"), sv.get("causality"), sv[0].tag,
               sv[0].get("unit"), sv[0].get("start")) for sv in r2.find("ModelVariables")]
        v3 = []
        for el in r3.find("ModelVariables"):
            if el.get("causality") == "independent":
                assert el.get("name") == "time" and el.get("valueReference") == str(fmi3.TIME_VR)
                continue
            start = el.get("start")
            if el.tag == "String":
                start = el.find("Start").get("value")
            vr2 = str(int(el.get("valueReference")) - fmi3.VR_OFFSET)
            v3.append((el.get("name"), vr2, el.get("causality"), t3[el.tag], el.get("unit"), start))
        assert v3 == v2, mi
        names = {el.get("valueReference"): el.get("name") for el in r3.find("ModelVariables")}
        idx2 = {str(i + 1): sv.get("name") for i, sv in enumerate(r2.find("ModelVariables"))}
        deps2 = {idx2[u.get("index")]: sorted(idx2[i] for i in u.get("dependencies").split())
                 for u in r2.find("ModelStructure/Outputs")}
        deps3 = {names[o.get("valueReference")]: sorted(names[i] for i in o.get("dependencies").split())
                 for o in r3.find("ModelStructure").findall("Output")}
        assert deps3 == deps2, mi


def test_value_references_are_positions_so_both_dependency_readings_agree(fmus3):
    """FMI 3 dependencies are value references; OMSimulator reads them as
    1-based positions in ModelVariables (FMI 2's indices). Every variable's
    value reference is its position, ``time`` (the independent variable)
    first: both readings name the same variable, and it is an input or a
    parameter. (With ``time`` = 0 first, as the Reference-FMUs number it,
    each dependency would land on the variable before the one named.)"""
    for mi, path in fmus3.items():
        variables = list(_md(path).find("ModelVariables"))
        assert [el.get("valueReference") for el in variables] == [str(p) for p in range(1, len(variables) + 1)], mi
        assert variables[0].get("name") == "time" and variables[0].get("causality") == "independent", mi
        by_vr = {el.get("valueReference"): el for el in variables}
        structure = list(_md(path).find("ModelStructure"))
        assert structure, mi
        for o in structure:
            assert by_vr[o.get("valueReference")].get("causality") == "output", mi
            for d in o.get("dependencies").split():
                assert variables[int(d) - 1] is by_vr[d], (mi, d)
                assert by_vr[d].get("causality") in ("input", "parameter"), (mi, d)


def test_fmi3_build_is_reproducible(fmus3, tmp_path):
    """The second build runs in another interpreter that hashes strings
    differently: the same bytes."""
    seed = "2" if os.environ.get("PYTHONHASHSEED") == "1" else "1"
    code = "import sys; from tfcosim.build.fmi3 import build_fmus3; build_fmus3(sys.argv[1])"
    subprocess.run([sys.executable, "-c", code, str(tmp_path)], check=True, capture_output=True, timeout=300,
                   env=dict(os.environ, PYTHONHASHSEED=seed))
    again = {mi: tmp_path / f"{mi}.fmu" for mi in FMU_MODULES}
    for mi in FMU_MODULES:
        assert again[mi].read_bytes() == fmus3[mi].read_bytes(), mi


@pytest.mark.parametrize("model, start, outputs", [
    ("AuvDynamics", {"z0": 30.0, "delta_s": -0.1, "tau_u": 600.0}, ["x", "z", "theta"]),
    ("SounderArray", {"x": -400.0, "y": -400.0, "z": 60.0}, ["d2", "valid2", "h_true"]),
    ("TerrainExtractor", {"d2": 10.0, "valid2": True, "z": 40.0, "u": 2.0}, ["h", "z_d", "feature_case"]),
    ("BacksteppingController", {"z_d": 41.0, "z": 40.0, "u": 2.0}, ["delta_s", "tau_u"]),
])
def test_fmi3_simulates_like_fmi2(fmus3, built, model, start, outputs):
    from fmpy import simulate_fmu
    r2 = simulate_fmu(str(built / "fmus" / f"{model}.fmu"), stop_time=5.0, start_values=start, output=outputs)
    r3 = simulate_fmu(str(fmus3[model]), stop_time=5.0, start_values=start, output=outputs)
    assert len(r2) == len(r3)
    for o in outputs:
        # fmpy's FMI 3 loop derives step sizes from accumulated times: rounding only
        np.testing.assert_allclose(r3[o].astype(float), r2[o].astype(float), rtol=0, atol=1e-9, err_msg=o)


def test_fmi3_fmu_state(fmus3):
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave
    d = extract(str(fmus3["AuvDynamics"]))
    md = read_model_description(d)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU3Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="AuvDynamics", instanceName="v")
    f.instantiate()
    try:
        f.enterInitializationMode(startTime=0.0)
        f.setFloat64([vr["delta_s"], vr["tau_u"]], [-0.1, 900.0])
        f.exitInitializationMode()
        for i in range(10):
            f.doStep(i * 0.02, 0.02)
        s = f.getFMUState()
        for i in range(10, 20):
            f.doStep(i * 0.02, 0.02)
        a = f.getFloat64([vr["x"], vr["z"], vr["theta"], vr["time"]])
        f.setFMUState(s)
        for i in range(10, 20):
            f.doStep(i * 0.02, 0.02)
        assert f.getFloat64([vr["x"], vr["z"], vr["theta"], vr["time"]]) == a
        assert a[3] == pytest.approx(0.4)
        f.freeFMUState(s)
        f.terminate()
    finally:
        f.freeInstance()


def test_fmi3_system_runs_in_our_master_like_fmi2(fmus3, ssp_path, tmp_path):
    """The whole system with the FMI 3 builds in place of the FMI 2 ones, in
    our master (FMI 3 through tfcosim.cosim.fmi3host, the Python tick loop): the
    same numbers, bit for bit, as the FMI 2 builds (the C tick loop)."""
    import shutil
    from tfcosim.cosim.master import Master
    a = Master(ssp.read_ssp(ssp_path, extract_dir=tmp_path / "a")).run(2.0)
    desc = ssp.read_ssp(ssp_path, extract_dir=tmp_path / "b")
    for c in desc.components:
        shutil.copyfile(fmus3[c.model_name], desc.component_path(c.name))
    m = Master(desc)
    assert all(c.fmi3 for c in m.comps.values())
    b = m.run(2.0)
    assert b.status == "ok", b.reason
    assert m.tick_loop_used == "python"
    assert b.columns == a.columns
    for col in a.columns:
        np.testing.assert_array_equal(b.data[col], a.data[col], err_msg=col)


@pytest.mark.skipif(engines.engine_available("ecos") is not None,
                    reason=str(engines.engine_available("ecos")))
def test_fmi3_system_runs_in_ecos_like_fmi2(fmus3, ssp_path, tmp_path):
    """Our master is FMI 2 only and libcosim 0.11 refuses FMI 3 ("Unsupported
    FMI version"); Ecos 0.7.2 loads the FMI 3 builds and runs the whole
    system, multirate, with the same numbers as the FMI 2 builds."""
    desc = ssp.read_ssp(ssp_path, None, extract_dir=tmp_path / "x")
    fmus = {c.name: fmus3[c.model_name] for c in desc.components}
    a = engines.run_ecos(desc, {}, {}, 20.0, system="structure")
    b = engines.run_ecos(desc, {}, {}, 20.0, fmus=fmus)
    assert b.status == "ok", b.reason
    assert b.engine_info["rate_issues"] == []
    for col in a.columns:
        np.testing.assert_array_equal(b.data[col], a.data[col], err_msg=col)
