"""Nested systems and system connectors, flattened by the reader and run by
``tfcosim simulate``: results named by path, values through system
connectors, parameters bound at every level (the outer binding wins, as the
SSP schemas' documentation of ParameterBindings says), system inputs from
an input table or a parameter value. Numbers against closed forms of the
small FMUs (sspkit.py): Ramp's t_out is its step's end time; Lin's y after
a step is k u + c with u as set before it."""
from __future__ import annotations

import json

import numpy as np
import pytest

from tests.tfcosim.sspkit import component, connection, connector, ssd, write_ssp
from tfcosim import ssp
from tfcosim.cli import main
from tfcosim.cosim.simulate import read_results_csv

EXPERIMENT = '<ssd:DefaultExperiment startTime="0" stopTime="1"/>'


def _set(params: str, version: str = "1.0") -> str:
    return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            f'<ssv:ParameterSet version="{version}" name="p"><ssv:Parameters>{params}</ssv:Parameters>'
            '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')


def _real(name: str, value) -> str:
    return f'<ssv:Parameter name="{name}"><ssv:Real value="{value}"/></ssv:Parameter>'


def _nested(start_attr: str = "omit") -> str:
    """ramp -> outer(u_in) -> inner(u) -> lin.u; lin.y -> inner.y -> outer.y_out -> result;
    outer.gain (parameter) -> inner.g -> lin.c; lin.k bound at three levels."""
    def conn(a, x, b, y):
        if start_attr == "empty":
            return connection(a or "", x, b or "", y)
        return connection(a, x, b, y)
    lin = component("lin", "Lin", connector("u", "input") + connector("y", "output")
                    + connector("k", "parameter") + connector("c", "parameter"), _set(_real("k", 7)))
    inner = ('<ssd:System name="inner"><ssd:Connectors>' + connector("u", "input") + connector("g", "parameter")
             + connector("y", "output") + '</ssd:Connectors>' + _set(_real("lin.k", 5))
             + f'<ssd:Elements>{lin}</ssd:Elements><ssd:Connections>'
             + conn(None, "u", "lin", "u") + conn(None, "g", "lin", "c") + conn("lin", "y", None, "y")
             + '</ssd:Connections></ssd:System>')
    outer = ('<ssd:System name="outer"><ssd:Connectors>' + connector("u_in", "input")
             + connector("gain", "parameter") + connector("y_out", "output") + '</ssd:Connectors>'
             + _set(_real("gain", 0.5)) + f'<ssd:Elements>{inner}</ssd:Elements><ssd:Connections>'
             + conn(None, "u_in", "inner", "u") + conn(None, "gain", "inner", "g")
             + conn("inner", "y", None, "y_out") + '</ssd:Connections></ssd:System>')
    body = ('<ssd:Connectors>' + connector("result", "output") + '</ssd:Connectors>'
            + _set(_real("outer.inner.lin.k", 3))
            + f'<ssd:Elements>{component("ramp", "Ramp", connector("t_out", "output"))}{outer}</ssd:Elements>'
            + '<ssd:Connections>' + conn("ramp", "t_out", "outer", "u_in")
            + conn("outer", "y_out", None, "result") + '</ssd:Connections>')
    return ssd(body, experiment=EXPERIMENT)


def _files(fmus, names=("Lin", "Ramp")):
    return {f"resources/{n}.fmu": fmus[n] for n in names}


def _run(tmp_path, path, *args):
    out = tmp_path / "run"
    code = main(["simulate", str(path), "--step", "0.1", "--out", str(out), "--quiet", *map(str, args)])
    return code, out


@pytest.mark.parametrize("start_attr", ["omit", "empty"])
def test_three_levels_flattened_with_dotted_names(tmp_path, small_fmus, start_attr):
    """Closed form: lin's step from t_k sees the ramp's t_(k+1) through two
    system inputs; k = 3 from the top system (it wins over 5 in inner and 7
    on the component), c = 0.5 from outer's parameter connector."""
    text = _nested(start_attr)
    assert ssp.validate_ssd(text.encode()) == []
    path = write_ssp(tmp_path / "nested.ssp", text, _files(small_fmus))
    desc = ssp.read_ssp(path, extract_dir=tmp_path / "x")
    assert [c.name for c in desc.components] == ["ramp", "outer.inner.lin"]
    assert [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in desc.connections] \
        == [("ramp", "t_out", "outer.inner.lin", "u")]
    assert desc.parameters[("outer.inner.lin", "k")] == 3.0
    assert desc.parameters[("outer.inner.lin", "c")] == 0.5
    code, out = _run(tmp_path, path)
    assert code == 0
    res = read_results_csv(out / "results.csv")
    t = np.array([float(v) for v in res["time"]])
    y = np.array([float(v) for v in res["outer.inner.lin.y"]])
    np.testing.assert_allclose(y[1:], 3.0 * t[1:] + 0.5, rtol=0, atol=1e-12)
    for port in ("outer.inner.y", "outer.y_out", "result"):      # system outputs are recorded
        np.testing.assert_array_equal([float(v) for v in res[port]], y)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["system_ports"]["result"] == {"kind": "output", "shows": "outer.inner.lin.y"}
    assert summary["warnings"] == []


def _top_input(value_binding: str = "") -> str:
    lin = component("lin", "Lin", connector("u", "input") + connector("y", "output"))
    body = ('<ssd:Connectors>' + connector("drive", "input") + '</ssd:Connectors>' + value_binding
            + f'<ssd:Elements><ssd:System name="sub"><ssd:Connectors>{connector("u", "input")}</ssd:Connectors>'
            + f'<ssd:Elements>{lin}</ssd:Elements><ssd:Connections>{connection(None, "u", "lin", "u")}'
            + '</ssd:Connections></ssd:System></ssd:Elements><ssd:Connections>'
            + connection(None, "drive", "sub", "u",
                         '<ssc:LinearTransformation factor="10" offset="1"/>') + '</ssd:Connections>')
    return ssd(body, experiment=EXPERIMENT)


def test_a_system_input_is_fed_from_the_input_table(tmp_path, small_fmus):
    """drive = 2 t (linear in the table); lin's step from t_k sees
    10 drive(t_k) + 1 (the connection's LinearTransformation)."""
    path = write_ssp(tmp_path / "in.ssp", _top_input(), _files(small_fmus, ("Lin",)))
    table = tmp_path / "u.csv"
    table.write_text("time,drive\n0,0\n1,2\n")
    code, out = _run(tmp_path, path, "--input", table)
    assert code == 0
    res = read_results_csv(out / "results.csv")
    t = np.array([float(v) for v in res["time"]])
    np.testing.assert_allclose([float(v) for v in res["sub.lin.y"][1:]], 10 * 2 * t[:-1] + 1, rtol=0, atol=1e-12)
    assert json.loads((out / "summary.json").read_text())["warnings"] == []


def test_a_system_input_takes_its_parameter_value(tmp_path, small_fmus):
    path = write_ssp(tmp_path / "p.ssp", _top_input(_set(_real("drive", 4))), _files(small_fmus, ("Lin",)))
    code, out = _run(tmp_path, path)
    assert code == 0
    y = [float(v) for v in read_results_csv(out / "results.csv")["sub.lin.y"][1:]]
    np.testing.assert_array_equal(y, [41.0] * 10)


def test_a_system_input_without_a_value_is_warned(tmp_path, small_fmus):
    path = write_ssp(tmp_path / "w.ssp", _top_input(), _files(small_fmus, ("Lin",)))
    code, out = _run(tmp_path, path)
    assert code == 0
    assert json.loads((out / "summary.json").read_text())["warnings"] == [
        "system input 'drive' has no value (no --input column, --set or parameter value): "
        "sub.lin.u keep their start values"]


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('endElement="sub" endConnector="u"', 'endElement="sub" endConnector="v"'),
     "system 'sub' has no connector 'v'"),
    (lambda t: t.replace('startConnector="u" endElement="lin"', 'startConnector="w" endElement="lin"'),
     "system 'sub' has no connector 'w'"),
    (lambda t: t.replace('endElement="sub"', 'endElement="nosuch"'), "unknown component 'nosuch'"),
])
def test_bad_connections_through_systems_are_one_line_errors(tmp_path, small_fmus, capsys, edit, message):
    path = write_ssp(tmp_path / "bad.ssp", edit(_top_input()), _files(small_fmus, ("Lin",)))
    out = tmp_path / "run"
    capsys.readouterr()
    assert main(["simulate", str(path), "--step", "0.1", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not out.exists()


def test_an_input_driven_twice_through_a_system_is_an_error(tmp_path, small_fmus):
    head, tail = _top_input().rsplit('</ssd:Elements><ssd:Connections>', 1)
    text = head + '</ssd:Elements><ssd:Connections>' + connection(None, "drive", "sub", "u") + tail
    path = write_ssp(tmp_path / "twice.ssp", text, _files(small_fmus, ("Lin",)))
    with pytest.raises(ssp.SspError, match="input sub.u is already driven by drive"):
        ssp.read_ssp(path, extract_dir=tmp_path / "x")


def test_set_names_a_nested_systems_input_connector(tmp_path, small_fmus, capsys):
    """With the top connection removed, sub.u is an input nothing drives:
    --set sub.u=3 feeds lin.u (y = 3). Driven, it cannot be set."""
    head, tail = _top_input().rsplit("<ssd:Connections>", 1)
    undriven = head + tail.split("</ssd:Connections>", 1)[1]
    path = write_ssp(tmp_path / "s.ssp", undriven, _files(small_fmus, ("Lin",)))
    code, out = _run(tmp_path, path, "--set", "sub.u=3")
    assert code == 0
    y = [float(v) for v in read_results_csv(out / "results.csv")["sub.lin.y"][1:]]
    np.testing.assert_array_equal(y, [3.0] * 10)
    path = write_ssp(tmp_path / "d.ssp", _top_input(), _files(small_fmus, ("Lin",)))
    capsys.readouterr()
    assert main(["simulate", str(path), "--step", "0.1", "--set", "sub.u=3", "--out", str(tmp_path / "r"),
                 "--quiet"]) == 2
    assert "system connector 'sub.u' is driven by a connection in the SSP" in capsys.readouterr().err
