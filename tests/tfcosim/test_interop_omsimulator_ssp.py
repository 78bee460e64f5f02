"""SSP features in OMSimulator's command line beside ``tfcosim simulate``:
what docs/ssp.md's feature table says of OMSimulator, run (optional:
``$OMSIMULATOR`` or ``OMSimulator`` on PATH; skipped with the reason
otherwise).

The small FMUs of sspkit.py, with the project's C launcher in front of
pythonfmu's library (OMSimulator runs no Python; without the launcher
they fail to load: ``undefined symbol: _Py_NoneStruct``). Closed forms
(OMSimulator's master and ``--coupling jacobi``): Lin's step from t_k sees
Ramp's output as of t_k, t_out(t_k) = t_k, so after it y = k u(t_k) + c.
Lin has k = 2, c = -1 from an inline parameter set."""
from __future__ import annotations

import zipfile

import numpy as np
import pytest

from tests.tfcosim.omsimkit import OMS_ANNOTATION, omsimulator_unavailable, read_omsimulator_csv, run_omsimulator
from tests.tfcosim.sspkit import component, connection, connector, ssd, write_ssp
from tfcosim.build import launcher
from tfcosim.cli import main
from tfcosim.cosim.simulate import read_results_csv

pytestmark = pytest.mark.skipif(omsimulator_unavailable() is not None, reason=str(omsimulator_unavailable()))

UNITS = ('<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
         '<ssc:Unit name="km"><ssc:BaseUnit m="1" factor="1000"/></ssc:Unit></ssd:Units>')
EXPERIMENT = '<ssd:DefaultExperiment startTime="0" stopTime="1"/>'
STEP = 0.1


@pytest.fixture(scope="module")
def fmus(small_fmus, tmp_path_factory):
    """The small FMUs with the launcher (binaries/linux64/<id>.so)."""
    if launcher.unavailable() is not None:
        pytest.skip(launcher.unavailable())
    out = tmp_path_factory.mktemp("launched")
    paths = {}
    for name in ("Lin", "Ramp", "Gain", "LinEnum"):
        with zipfile.ZipFile(small_fmus[name]) as z:
            files = {n: z.read(n) for n in z.namelist()}
        files, used = launcher.apply(small_fmus[name].stem, files)      # LinEnum is Lin's build
        assert used
        paths[name] = out / f"{name}.fmu"
        with zipfile.ZipFile(paths[name], "w", zipfile.ZIP_DEFLATED) as z:
            for n, data in files.items():
                z.writestr(n, data)
    return paths


def _inline(params: str, version: str = "1.0") -> str:
    return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            f'<ssv:ParameterSet version="{version}" name="p"><ssv:Parameters>{params}</ssv:Parameters>'
            '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')


def _real(name, value, type_="Real"):
    return f'<ssv:Parameter name="{name}"><ssv:{type_} value="{value}"/></ssv:Parameter>'


def _ramp_lin(tmp_path, fmus, t_unit="m", transformation="", version="1.0", real="Real"):
    """ramp.t_out -> lin.u, OMSimulator's master annotation on the system."""
    lin = component("lin", "Lin", connector("u", "input", real, 'unit="m"') + connector("y", "output", real),
                    _inline(_real("k", 2, real) + _real("c", -1, real), version))
    ramp = component("ramp", "Ramp", connector("t_out", "output", real, f'unit="{t_unit}"'))
    body = (f"<ssd:Elements>{ramp}{lin}</ssd:Elements><ssd:Connections>"
            + connection("ramp", "t_out", "lin", "u", transformation) + "</ssd:Connections>"
            + OMS_ANNOTATION.format(step=STEP))
    text = ssd(body, version=version, experiment=EXPERIMENT).replace("</ssd:System>", "</ssd:System>" + UNITS, 1)
    return write_ssp(tmp_path / "s.ssp", text, {f"resources/{n}.fmu": fmus[n] for n in ("Lin", "Ramp")})


def _both(tmp_path, path, coupling="jacobi", errors_expected=(), row="first"):
    """(OMSimulator's columns, ours with ``coupling``), names without the top system."""
    result, errors, log = run_omsimulator(path, tmp_path / "oms", stop=1.0)
    assert errors == list(errors_expected) and result is not None, log
    oms = read_omsimulator_csv(result, "sys.sys.", row=row)
    out = tmp_path / "ours"
    assert main(["simulate", str(path), "--coupling", coupling, "--out", str(out), "--quiet", "--no-report"]) == 0
    ours = {k: np.array([float(v) for v in col]) for k, col in read_results_csv(out / "results.csv").items()}
    assert len(oms["time"]) == len(ours["time"]) == 11
    np.testing.assert_allclose(oms["time"], ours["time"], rtol=0, atol=1e-12)
    return oms, ours


def _after_steps(t, u_of_t):
    """Lin's y at t_1 .. t_n: 2 u(t_(k)) - 1."""
    return 2.0 * u_of_t(t[:-1]) - 1.0


def test_a_plain_connection_and_inline_parameters_as_in_our_jacobi_master(tmp_path, fmus):
    oms, ours = _both(tmp_path, _ramp_lin(tmp_path, fmus))
    want = _after_steps(oms["time"], lambda t: t)
    np.testing.assert_allclose(oms["lin.y"][1:], want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours["lin.y"][1:], want, rtol=0, atol=1e-12)


def test_omsimulator_ignores_a_linear_transformation_without_a_word(tmp_path, fmus):
    """factor 3, offset 0.5 on the connection: ours applies it; OMSimulator
    passes t_out unchanged and logs neither an error nor a warning on it."""
    path = _ramp_lin(tmp_path, fmus, transformation='<ssc:LinearTransformation factor="3" offset="0.5"/>')
    oms, ours = _both(tmp_path, path)
    t = oms["time"]
    np.testing.assert_allclose(ours["lin.y"][1:], _after_steps(t, lambda s: 3 * s + 0.5), rtol=0, atol=1e-12)
    np.testing.assert_allclose(oms["lin.y"][1:], _after_steps(t, lambda s: s), rtol=0, atol=1e-12)


def test_omsimulator_does_not_convert_units(tmp_path, fmus):
    """t_out in km drives u in m (the SSD's units): ours converts (x 1000);
    OMSimulator passes the number unchanged, without a word."""
    oms, ours = _both(tmp_path, _ramp_lin(tmp_path, fmus, t_unit="km"))
    t = oms["time"]
    np.testing.assert_allclose(ours["lin.y"][1:], _after_steps(t, lambda s: 1000 * s), rtol=0, atol=1e-9)
    np.testing.assert_allclose(oms["lin.y"][1:], _after_steps(t, lambda s: s), rtol=0, atol=1e-12)


def test_omsimulator_ignores_boolean_and_integer_mappings(tmp_path, fmus):
    """ramp.odd -> lin.bu through a BooleanMapping that inverts, ramp.n ->
    lin.iu through an IntegerMapping 1 -> 10, 2 -> 20 (other values pass):
    ours maps (iy = 2 map(n), by = not not odd); OMSimulator copies the
    values (iy = 2 n, by = not odd), without a word."""
    lin = component("lin", "Lin", connector("iu", "input", "Integer") + connector("bu", "input", "Boolean")
                    + connector("iy", "output", "Integer") + connector("by", "output", "Boolean"))
    ramp = component("ramp", "Ramp", connector("n", "output", "Integer") + connector("odd", "output", "Boolean"))
    bmap = ('<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
            '<ssc:MapEntry source="false" target="true"/></ssc:BooleanMappingTransformation>')
    imap = ('<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="10"/>'
            '<ssc:MapEntry source="2" target="20"/></ssc:IntegerMappingTransformation>')
    body = (f"<ssd:Elements>{ramp}{lin}</ssd:Elements><ssd:Connections>"
            + connection("ramp", "odd", "lin", "bu", bmap) + connection("ramp", "n", "lin", "iu", imap)
            + "</ssd:Connections>" + OMS_ANNOTATION.format(step=STEP))
    path = write_ssp(tmp_path / "maps.ssp", ssd(body, experiment=EXPERIMENT),
                     {f"resources/{n}.fmu": fmus[n] for n in ("Lin", "Ramp")})
    oms, ours = _both(tmp_path, path)
    n = np.arange(10)                               # ramp's n (and odd) as of t_k, k = 0 .. 9
    mapped = np.where(n == 1, 10, np.where(n == 2, 20, n))
    np.testing.assert_array_equal(ours["lin.iy"][1:], 2 * mapped)
    np.testing.assert_array_equal(ours["lin.by"][1:], n % 2 == 1)
    np.testing.assert_array_equal(oms["lin.iy"][1:], 2 * n)
    np.testing.assert_array_equal(oms["lin.by"][1:], n % 2 == 0)


def _lin_with(params, connectors=""):
    return component("lin", "Lin", connector("u", "input") + connector("y", "output") + connectors,
                     _inline(params))


def test_omsimulator_drops_a_parameter_set_with_an_unknown_name(tmp_path, fmus):
    """k = 2, c = -1 and a name that matches no variable: ours warns and
    applies k and c (y = 2 t_k - 1); OMSimulator logs an error line, applies
    neither (y = t_k, the FMU's k = 1, c = 0) and goes on."""
    lin = _lin_with(_real("k", 2) + _real("c", -1) + _real("nosuch", 5))
    body = (f'<ssd:Elements>{component("ramp", "Ramp", connector("t_out", "output"))}{lin}</ssd:Elements>'
            "<ssd:Connections>" + connection("ramp", "t_out", "lin", "u") + "</ssd:Connections>"
            + OMS_ANNOTATION.format(step=STEP))
    path = write_ssp(tmp_path / "unknown.ssp", ssd(body, experiment=EXPERIMENT),
                     {f"resources/{n}.fmu": fmus[n] for n in ("Lin", "Ramp")})
    oms, ours = _both(tmp_path, path, errors_expected=[
        'error:   [setReal] Unknown signal "sys.sys.lin.nosuch"',
        "error:   [setResourcesHelper1] Failed to set start value for nosuch"])
    t = oms["time"]
    np.testing.assert_allclose(ours["lin.y"][1:], _after_steps(t, lambda s: s), rtol=0, atol=1e-12)
    np.testing.assert_allclose(oms["lin.y"][1:], t[:-1], rtol=0, atol=1e-12)


def test_system_connectors_in_both(tmp_path, fmus):
    """A top-system input connector ``drive`` bound to 0.25 feeds lin.u; an
    output connector ``result`` shows lin.y. Both tools: u = 0.25, y = 2 u -
    1 after the first step, ``result`` = y (OMSimulator: in the row after
    its input update)."""
    body = ('<ssd:Connectors>' + connector("drive", "input") + connector("result", "output") + '</ssd:Connectors>'
            + _inline(_real("drive", 0.25)) + f"<ssd:Elements>{_lin_with(_real('k', 2) + _real('c', -1))}"
            "</ssd:Elements><ssd:Connections>" + connection(None, "drive", "lin", "u")
            + connection("lin", "y", None, "result") + "</ssd:Connections>" + OMS_ANNOTATION.format(step=STEP))
    path = write_ssp(tmp_path / "ports.ssp", ssd(body, experiment=EXPERIMENT), {"resources/Lin.fmu": fmus["Lin"]})
    oms, ours = _both(tmp_path, path, row="last")
    for cols in (oms, ours):
        np.testing.assert_allclose(cols["lin.y"][1:], -0.5, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(cols["result"], cols["lin.y"])
    np.testing.assert_allclose(oms["drive"], 0.25, rtol=0, atol=1e-12)


def test_an_integer_output_drives_an_enumeration_input_in_both(tmp_path, fmus):
    """ramp.n (Integer) -> lin.eu (Enumeration Mode); lin's ey = eu after a
    step: ey = n(t_k) = k in both."""
    enum = '<ssc:Enumeration name="Mode"/>'
    lin = component("lin", "LinEnum", f'<ssd:Connector name="eu" kind="input">{enum}</ssd:Connector>'
                    f'<ssd:Connector name="ey" kind="output">{enum}</ssd:Connector>')
    modes = ('<ssd:Enumerations><ssc:Enumeration name="Mode"><ssc:Item name="low" value="1"/>'
             '<ssc:Item name="mid" value="2"/><ssc:Item name="high" value="3"/></ssc:Enumeration></ssd:Enumerations>')
    body = (f'<ssd:Elements>{component("ramp", "Ramp", connector("n", "output", "Integer"))}{lin}</ssd:Elements>'
            "<ssd:Connections>" + connection("ramp", "n", "lin", "eu") + "</ssd:Connections>"
            + OMS_ANNOTATION.format(step=STEP))
    text = ssd(body, experiment=EXPERIMENT).replace("</ssd:System>", "</ssd:System>" + modes, 1)
    path = write_ssp(tmp_path / "enum.ssp", text, {"resources/LinEnum.fmu": fmus["LinEnum"],
                                                   "resources/Ramp.fmu": fmus["Ramp"]})
    oms, ours = _both(tmp_path, path)
    for cols in (oms, ours):
        np.testing.assert_array_equal(cols["lin.ey"][1:], np.arange(10))


def test_an_algebraic_loop_is_solved_by_both(tmp_path, fmus):
    """Two Gains feeding each other (y = k u + c at every get; a: k 0.5,
    c 1; b: k 0.5, c 0): a.y = (k_a c_b + c_a) / (1 - k_a k_b) = 4/3,
    b.y = 2/3 at every point, initial one included. Ours iterates loops
    with gauss-seidel coupling (with jacobi every connection lags a step);
    OMSimulator's master solves them at each communication point."""
    def gain(name, k, c):
        return component(name, "Gain", connector("u", "input") + connector("y", "output"),
                         _inline(_real("k", k) + _real("c", c)))
    body = (f"<ssd:Elements>{gain('a', 0.5, 1.0)}{gain('b', 0.5, 0.0)}</ssd:Elements><ssd:Connections>"
            + connection("a", "y", "b", "u") + connection("b", "y", "a", "u") + "</ssd:Connections>"
            + OMS_ANNOTATION.format(step=STEP))
    path = write_ssp(tmp_path / "loop.ssp", ssd(body, experiment=EXPERIMENT), {"resources/Gain.fmu": fmus["Gain"]})
    oms, ours = _both(tmp_path, path, coupling="gauss-seidel")
    for cols in (oms, ours):
        np.testing.assert_allclose(cols["a.y"], 4.0 / 3.0, rtol=1e-9)
        np.testing.assert_allclose(cols["b.y"], 2.0 / 3.0, rtol=1e-9)


def _nested_cs(tmp_path, fmus, annotate_inner):
    """ramp -> sub (a system with lin inside) through a system input connector."""
    lin = component("lin", "Lin", connector("u", "input") + connector("y", "output"))
    inner = ('<ssd:System name="sub"><ssd:Connectors>' + connector("u", "input") + "</ssd:Connectors>"
             f"<ssd:Elements>{lin}</ssd:Elements><ssd:Connections>" + connection(None, "u", "lin", "u")
             + "</ssd:Connections>" + (OMS_ANNOTATION.format(step=STEP) if annotate_inner else "") + "</ssd:System>")
    body = (f'<ssd:Elements>{component("ramp", "Ramp", connector("t_out", "output"))}{inner}</ssd:Elements>'
            "<ssd:Connections>" + connection("ramp", "t_out", "sub", "u") + "</ssd:Connections>"
            + OMS_ANNOTATION.format(step=STEP))
    return write_ssp(tmp_path / "nested.ssp", ssd(body, experiment=EXPERIMENT),
                     {f"resources/{n}.fmu": fmus[n] for n in ("Lin", "Ramp")})


@pytest.mark.parametrize("case, message", [
    ("ssp2-sized", "[getTypeString] Failed to import ssd:Connector:type Version-1.0"),
    ("nested", "[NewSystem] internal error"),
    ("nested-annotated", "[NewSystem] A WC system must be the root system."),
])
def test_what_omsimulator_refuses_and_we_run(tmp_path, fmus, case, message):
    """SSP 2.0's sized types (Float64 connectors and values), a nested
    co-simulation system without OMSimulator's annotation, and one with it:
    OMSimulator fails the import (and still exits 0 or aborts); ours runs
    them (the closed form is checked in test_ssp_versions.py and
    test_ssp_hierarchy.py)."""
    if case == "ssp2-sized":
        path = _ramp_lin(tmp_path, fmus, version="2.0", real="Float64")
    else:
        path = _nested_cs(tmp_path, fmus, annotate_inner=case == "nested-annotated")
    result, errors, log = run_omsimulator(path, tmp_path / "oms", stop=1.0)
    assert result is None and any(message in e for e in errors), log
    out = tmp_path / "ours"
    assert main(["simulate", str(path), "--out", str(out), "--quiet", "--no-report"]) == 0
