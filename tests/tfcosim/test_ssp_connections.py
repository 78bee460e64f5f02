"""Connection transformations, unit conversion, Integer -> Enumeration,
parameter-set warnings and where the base step comes from, through
``tfcosim simulate`` on SSPs written here from the small FMUs of sspkit.py.

Expected numbers are closed forms: with gauss-seidel the ramp steps first,
so Lin's step from t_k sees the ramp's outputs after its step to t_(k+1)
(t_out = t_(k+1), n = k + 1, odd = n is odd); with jacobi it sees them as
of t_k. Transformations follow the SSP schemas' documentation
(LinearTransformation: target = factor * source + offset, unit conversion
first; MapEntry source -> target)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from tests.tfcosim.sspkit import component, connection, connector, ssd, write_ssp
from tfcosim.cli import main
from tfcosim.cosim.simulate import read_results_csv

UNITS = ('<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
         '<ssc:Unit name="km"><ssc:BaseUnit m="1" factor="1000"/></ssc:Unit>'
         '<ssc:Unit name="K"><ssc:BaseUnit K="1"/></ssc:Unit>'
         '<ssc:Unit name="degC"><ssc:BaseUnit K="1" offset="273.15"/></ssc:Unit>'
         '<ssc:Unit name="s"><ssc:BaseUnit s="1"/></ssc:Unit></ssd:Units>')


def _ssp(tmp_path, fmus, comps, conns, version="1.0", experiment='<ssd:DefaultExperiment stopTime="1"/>',
         units=UNITS, names=("Lin", "Ramp"), extra=""):
    body = extra + f"<ssd:Elements>{''.join(comps)}</ssd:Elements><ssd:Connections>{''.join(conns)}</ssd:Connections>"
    text = ssd(body, version=version, experiment=experiment)
    text = text.replace("</ssd:System>", "</ssd:System>" + units, 1) if units else text
    files = {f"resources/{n}.fmu": fmus[n] for n in names if n != "LinEnum"}
    if "LinEnum" in names:
        files["resources/LinEnum.fmu"] = fmus["LinEnum"]
    return write_ssp(tmp_path / "s.ssp", text, files)


def _run(tmp_path, path, *args, code=0):
    out = tmp_path / "run"
    assert main(["simulate", str(path), "--out", str(out), "--quiet", *map(str, args)]) == code
    return read_results_csv(out / "results.csv"), json.loads((out / "summary.json").read_text())


def _f(col):
    return np.array([float(v) for v in col])


RAMP = component("ramp", "Ramp", connector("t_out", "output", "Real", 'unit="km"') + connector("n", "output", "Integer")
                 + connector("odd", "output", "Boolean"))


def _lin(name="lin", unit="m", fmu="Lin", u_type="Real"):
    return component(name, fmu, connector("u", "input", u_type, f'unit="{unit}"' if unit else "")
                     + connector("y", "output") + connector("iu", "input", "Integer")
                     + connector("bu", "input", "Boolean"))


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_linear_transformation_after_unit_conversion(tmp_path, small_fmus, coupling):
    """km -> m (factor 1000 from the SSD's units), then factor 2 offset 1."""
    path = _ssp(tmp_path, small_fmus, [RAMP, _lin()], [connection(
        "ramp", "t_out", "lin", "u", '<ssc:LinearTransformation factor="2" offset="1"/>')])
    res, summary = _run(tmp_path, path, "--step", 0.1, "--coupling", coupling)
    t = _f(res["time"])
    seen = t[1:] if coupling == "gauss-seidel" else t[:-1]
    np.testing.assert_allclose(_f(res["lin.y"])[1:], 2 * 1000 * seen + 1, rtol=1e-15, atol=1e-12)
    assert summary["schedule"]["base_step_source"] == "--step"


def test_unit_conversion_with_an_offset_and_suppressed(tmp_path, small_fmus):
    """degC -> K adds 273.15; SSP 2.0's suppressUnitConversion passes the value as it is."""
    ramp = RAMP.replace('unit="km"', 'unit="degC"')
    path = _ssp(tmp_path, small_fmus, [ramp, _lin(unit="K")], [connection("ramp", "t_out", "lin", "u")])
    res, _ = _run(tmp_path, path, "--step", 0.1)
    np.testing.assert_allclose(_f(res["lin.y"])[1:], _f(res["time"])[1:] + 273.15, rtol=0, atol=1e-12)
    path = _ssp(tmp_path, small_fmus, [ramp, _lin(unit="K")], [
        connection("ramp", "t_out", "lin", "u").replace("<ssd:Connection ", '<ssd:Connection suppressUnitConversion="true" ')],
        version="2.0")
    res, _ = _run(tmp_path / "b", path, "--step", 0.1)
    np.testing.assert_allclose(_f(res["lin.y"])[1:], _f(res["time"])[1:], rtol=0, atol=1e-12)


def test_incompatible_units_are_refused(tmp_path, small_fmus, capsys):
    ramp = RAMP.replace('unit="km"', 'unit="s"')
    path = _ssp(tmp_path, small_fmus, [ramp, _lin()], [connection("ramp", "t_out", "lin", "u")])
    capsys.readouterr()
    assert main(["simulate", str(path), "--step", "0.1", "--out", str(tmp_path / "r"), "--quiet"]) == 2
    assert "unit 's' does not match 'm'" in capsys.readouterr().err


def test_boolean_and_integer_mappings(tmp_path, small_fmus):
    """odd -> bu mapped true->false, false->true: by = not bu = odd;
    n -> iu mapped 1->10, 2->20 (others unchanged): iy = 2 iu."""
    bmap = ('<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
            '<ssc:MapEntry source="false" target="true"/></ssc:BooleanMappingTransformation>')
    imap = ('<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="10"/>'
            '<ssc:MapEntry source="2" target="20"/></ssc:IntegerMappingTransformation>')
    path = _ssp(tmp_path, small_fmus, [RAMP, _lin(unit=None)],
                [connection("ramp", "odd", "lin", "bu", bmap), connection("ramp", "n", "lin", "iu", imap)])
    res, _ = _run(tmp_path, path, "--step", 0.1)
    n = np.arange(1, 11)
    np.testing.assert_array_equal([int(v) for v in res["lin.by"][1:]], n % 2)
    np.testing.assert_array_equal([int(v) for v in res["lin.iy"][1:]], 2 * np.where(n == 1, 10, np.where(n == 2, 20, n)))


def test_integer_to_enumeration_and_an_enumeration_mapping(tmp_path, small_fmus):
    """ramp.n (Integer) -> a.eu (Enumeration Mode): a.ey = n; a.ey -> b.eu
    mapped low->high, high->low (mid unmapped): b.ey = 4 - n, for n = 1..3."""
    emap = ('<ssc:EnumerationMappingTransformation><ssc:MapEntry source="low" target="high"/>'
            '<ssc:MapEntry source="high" target="low"/></ssc:EnumerationMappingTransformation>')

    def lin_enum(name):
        return component(name, "LinEnum", connector("eu", "input", "Enumeration", 'name="Mode"')
                         + connector("ey", "output", "Enumeration", 'name="Mode"'))
    enums = ('<ssd:Enumerations><ssc:Enumeration name="Mode"><ssc:Item name="low" value="1"/>'
             '<ssc:Item name="mid" value="2"/><ssc:Item name="high" value="3"/></ssc:Enumeration></ssd:Enumerations>')
    path = _ssp(tmp_path, small_fmus, [RAMP, lin_enum("a"), lin_enum("b")],
                [connection("ramp", "n", "a", "eu"), connection("a", "ey", "b", "eu", emap)],
                experiment='<ssd:DefaultExperiment stopTime="0.3"/>', names=("Ramp", "LinEnum"),
                units=enums + UNITS)
    res, _ = _run(tmp_path, path, "--step", 0.1)
    np.testing.assert_array_equal([int(v) for v in res["a.ey"][1:]], [1, 2, 3])
    np.testing.assert_array_equal([int(v) for v in res["b.ey"][1:]], [3, 2, 1])


def _with_set(tmp_path, small_fmus, params):
    ps = "".join(f'<ssv:Parameter name="{n}"><ssv:Real value="{v}"/></ssv:Parameter>' for n, v in params)
    binding = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
               f'<ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>{ps}</ssv:Parameters>'
               '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')
    return _ssp(tmp_path, small_fmus, [RAMP.replace('unit="km"', 'unit="m"'), _lin()],
                [connection("ramp", "t_out", "lin", "u")], extra=binding)


def test_parameter_names_matching_nothing_are_warned_and_ignored(tmp_path, small_fmus, capsys):
    """The standard ignores names that match no variable; we say so in the
    summary. A name given twice: the later value counts (k = 3)."""
    path = _with_set(tmp_path, small_fmus, [("lin.k", 2), ("nosuch.k", 1), ("lin.nosuch", 1), ("lin.k", 3)])
    res, summary = _run(tmp_path, path, "--step", 0.1)
    np.testing.assert_allclose(_f(res["lin.y"])[1:], 3 * _f(res["time"])[1:], rtol=0, atol=1e-12)
    w = summary["warnings"]
    assert len(w) == 3, w
    assert "duplicate parameter 'lin.k' (the later value is used)" in w[0]
    assert "parameter 'nosuch.k' is for unknown component 'nosuch'" in w[1] and w[1].endswith("(ignored)")
    assert w[2] == "parameter lin.nosuch: component 'lin' has no variable 'nosuch' (ignored)"


@pytest.mark.parametrize("params, message", [
    ([("lin.k", 2), ("lin.k", 3)], "duplicate parameter 'lin.k'"),
    ([("nosuch.k", 1)], "parameter 'nosuch.k' is for unknown component 'nosuch'"),
    ([("lin.nosuch", 1)], "component 'lin' has no variable 'nosuch'"),
])
def test_strict_makes_them_errors(tmp_path, small_fmus, capsys, params, message):
    path = _with_set(tmp_path, small_fmus, params)
    out = tmp_path / "run"
    capsys.readouterr()
    assert main(["simulate", str(path), "--step", "0.1", "--strict", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not out.exists()


OMS = ('<ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations '
       'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd">'
       '<oms:SimulationInformation><oms:FixedStepMaster description="oms-ma" stepSize="0.250000"/>'
       '</oms:SimulationInformation></oms:Annotations></ssc:Annotation></ssd:Annotations>')


@pytest.mark.parametrize("where, args, step, source", [
    ("oms", (), 0.25, "system description (oms:FixedStepMaster)"),
    ("osp", (), 0.5, "system description (osp:FixedStepAlgorithm)"),
    ("oms", ("--step", 0.05), 0.05, "--step"),
    ("none", (), 0.1, "FMUs' DefaultExperiment stepSize"),
])
def test_the_base_step_and_where_it_came_from(tmp_path, small_fmus, where, args, step, source):
    experiment = '<ssd:DefaultExperiment stopTime="1"/>'
    if where == "osp":
        experiment = ('<ssd:DefaultExperiment stopTime="1"><ssd:Annotations><ssc:Annotation '
                      'type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.5"/>'
                      '</osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>')
    path = _ssp(tmp_path, small_fmus, [RAMP.replace('unit="km"', 'unit="m"'), _lin()],
                [connection("ramp", "t_out", "lin", "u")], experiment=experiment)
    if where == "oms":                    # the system's annotations come last in ssd:System
        import zipfile
        with zipfile.ZipFile(path) as z:
            files = {n: z.read(n) for n in z.namelist()}
        text = files.pop("SystemStructure.ssd").decode().replace("</ssd:System>", OMS + "</ssd:System>", 1)
        path = write_ssp(tmp_path / "oms.ssp", text, files)
    res, summary = _run(tmp_path, path, *args)
    assert summary["schedule"]["base_step_s"] == step
    assert summary["schedule"]["base_step_source"] == source
    np.testing.assert_allclose(np.diff(_f(res["time"])), step, rtol=1e-12)


def test_what_osp_cannot_express_is_refused_not_dropped(tmp_path, small_fmus):
    """libcosim's OspSystemStructure has linear transformations but no value
    mappings and no system connectors: writing one for such a system is an
    error, not a structure without them."""
    from tfcosim import ssp
    bmap = ('<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
            '</ssc:BooleanMappingTransformation>')
    osp_step = ('<ssd:DefaultExperiment stopTime="1"><ssd:Annotations><ssc:Annotation '
                'type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/>'
                '</osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>')
    path = _ssp(tmp_path, small_fmus, [RAMP, _lin(unit=None)], [connection("ramp", "odd", "lin", "bu", bmap)],
                experiment=osp_step)
    desc = ssp.read_ssp(path, extract_dir=tmp_path / "x")
    with pytest.raises(ssp.SspError, match="a Boolean mapping has no OspSystemStructure form"):
        ssp.write_osp_system_structure(desc, tmp_path / "osp" / "OspSystemStructure.xml", tmp_path)
    assert not (tmp_path / "osp" / "OspSystemStructure.xml").exists()
