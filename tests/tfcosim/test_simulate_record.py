"""``tfcosim simulate --record all`` and the capabilities in ``summary.json``.

The FMU ``Acc`` is written here (pythonfmu): parameters ``k`` (Real),
``n0`` (Integer) and ``label`` (String); inputs ``u`` (Real) and ``bu``
(Boolean); locals ``acc`` (after n steps of h with u held: k u h n),
``count`` (n0 + n), ``odd`` (count is odd) and ``probe``, whose getter
counts its own reads; outputs ``y`` = acc and ``reads`` (those reads). So
the expected rows are closed forms, and ``reads`` shows how often the
master called the FMU's get function for a local: never by default, once
per communication point with ``--record all``.
"""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from tests.tfcosim.sspkit import component, connection, connector, ssd, write_ssp
from tfcosim.cli import main
from tfcosim.cosim.simulate import read_results_csv

ACC = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment

C, V = Fmi2Causality, Fmi2Variability


class Acc(Fmi2Slave):
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.1)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.n0, self.label, self.u, self.bu = 3.0, 0, "acc", 0.0, False
        self.acc, self.steps, self.reads = 0.0, 0, 0
        self.register_variable(Real("k", causality=C.parameter, variability=V.fixed))
        self.register_variable(Integer("n0", causality=C.parameter, variability=V.fixed))
        self.register_variable(String("label", causality=C.parameter, variability=V.fixed))
        self.register_variable(Real("u", causality=C.input))
        self.register_variable(Boolean("bu", causality=C.input))
        self.register_variable(Real("acc", causality=C.local))
        self.register_variable(Integer("count", causality=C.local, getter=lambda: self.n0 + self.steps))
        self.register_variable(Boolean("odd", causality=C.local, getter=lambda: (self.n0 + self.steps) % 2 == 1))
        self.register_variable(Real("probe", causality=C.local, getter=self._probe))
        self.register_variable(Real("y", causality=C.output, getter=lambda: self.acc))
        self.register_variable(Integer("reads", causality=C.output, getter=lambda: self.reads))

    def _probe(self):
        self.reads += 1
        return self.acc

    def do_step(self, t, h):
        self.acc += self.k * self.u * h
        self.steps += 1
        return True
'''

H, N = 0.1, 10          # base step (s), steps to the stop time


@pytest.fixture(scope="module")
def acc_fmu(tmp_path_factory):
    from pythonfmu import FmuBuilder
    src = tmp_path_factory.mktemp("acc_src")
    (src / "acc.py").write_text(ACC)
    from pathlib import Path
    return Path(FmuBuilder.build_FMU(src / "acc.py", dest=tmp_path_factory.mktemp("acc_fmu")))


def _ssp(tmp_path, fmus, comps, conns=()):
    body = f"<ssd:Elements>{''.join(comps)}</ssd:Elements>"
    if conns:
        body += f"<ssd:Connections>{''.join(conns)}</ssd:Connections>"
    text = ssd(body, experiment=f'<ssd:DefaultExperiment stopTime="{N * H:g}"/>')
    return write_ssp(tmp_path / "s.ssp", text, {f"resources/{n}.fmu": p for n, p in fmus.items()})


def _run(tmp_path, path, *args, name="run"):
    out = tmp_path / name
    assert main(["simulate", str(path), "--out", str(out), "--quiet", "--no-report", *map(str, args)]) == 0
    return read_results_csv(out / "results.csv"), json.loads((out / "summary.json").read_text())


def _f(col):
    return np.array([float(v) for v in col])


@pytest.fixture
def acc_run(tmp_path, acc_fmu):
    path = _ssp(tmp_path, {"Acc": acc_fmu}, [component("acc", "Acc")])
    (tmp_path / "u.csv").write_text("time,acc.u\n0,2\n1,2\n")
    args = ("--step", H, "--input", tmp_path / "u.csv", "--set", "acc.k=2.5", "--set", "acc.n0=5",
            "--set", 'acc.label="two words"')
    return {rec: _run(tmp_path, path, *args, *(("--record", rec) if rec else ()), name=f"run_{rec}")
            for rec in (None, "all")}


def test_record_all_writes_inputs_parameters_and_locals_as_the_fmu_reports_them(acc_run):
    res, summary = acc_run["all"]
    n = np.arange(N + 1)                                   # row n: after initialisation and n steps
    np.testing.assert_array_equal(_f(res["time"]), n * H)
    np.testing.assert_array_equal(_f(res["acc.k"]), 2.5)
    assert res["acc.n0"] == ["5"] * (N + 1) and res["acc.label"] == ["two words"] * (N + 1)
    np.testing.assert_array_equal(_f(res["acc.u"]), 2.0)
    assert res["acc.bu"] == ["0"] * (N + 1)
    np.testing.assert_allclose(_f(res["acc.acc"]), 2.5 * 2.0 * H * n, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(_f(res["acc.count"]), 5 + n)
    np.testing.assert_array_equal(_f(res["acc.odd"]), (5 + n) % 2)
    np.testing.assert_array_equal(_f(res["acc.probe"]), _f(res["acc.acc"]))
    # one fmi2GetReal per communication point (the Reals come before the Integers)
    np.testing.assert_array_equal(_f(res["acc.reads"]), n + 1)
    md_order = ["k", "n0", "label", "u", "bu", "acc", "count", "odd", "probe", "y", "reads"]
    assert list(res)[1:] == [f"acc.{v}" for v in md_order] == summary["columns"]
    assert summary["record"] == "all"
    assert summary["column_types"]["acc.label"] == "String" and summary["column_types"]["acc.odd"] == "Boolean"
    assert summary["column_types"]["acc.count"] == "Integer" and summary["column_types"]["acc.k"] == "Real"
    assert {c: summary["column_causality"][f"acc.{c}"] for c in ("k", "u", "acc", "y")} == {
        "k": "parameter", "u": "input", "acc": "local", "y": "output"}


def test_by_default_only_outputs_and_no_get_of_anything_else(acc_run):
    default, summary = acc_run[None]
    full, _ = acc_run["all"]
    assert list(default) == ["time", "acc.y", "acc.reads"] and summary["record"] == "outputs"
    assert default["acc.reads"] == ["0"] * (N + 1)        # the local was never read
    assert default["acc.y"] == full["acc.y"] and default["time"] == full["time"]   # the same text, bit for bit


def _md_flags(fmu):
    with zipfile.ZipFile(fmu) as z:
        cs = ET.fromstring(z.read("modelDescription.xml")).find("CoSimulation")
    return {k: cs.get(k, "false") == "true" for k in ("canHandleVariableCommunicationStepSize",
                                                       "canGetAndSetFMUstate", "needsExecutionTool")}


def test_summary_lists_each_fmus_capabilities(acc_run, acc_fmu):
    fmus = acc_run["all"][1]["fmus"]
    assert list(fmus) == ["acc"]
    acc = fmus["acc"]
    assert (acc["fmu"], acc["fmi_version"], acc["interface"]) == ("Acc.fmu", "2.0", "co-simulation")
    assert {k: acc[k] for k in _md_flags(acc_fmu)} == _md_flags(acc_fmu)
    assert acc["needsCompletedIntegratorStep"] is None     # a model-exchange flag
    assert acc["features"] == ["input table"]


UNITS = ('<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
         '<ssc:Unit name="km"><ssc:BaseUnit m="1" factor="1000"/></ssc:Unit></ssd:Units>')


def test_features_used_per_fmu(tmp_path, small_fmus, acc_fmu):
    """ramp -(km -> m)-> a.u; ramp.n -(factor 2)-> ... ; a mapping into lin.bu; a multirate step."""
    ramp = component("ramp", "Ramp", connector("t_out", "output", "Real", 'unit="km"')
                     + connector("n", "output", "Integer") + connector("odd", "output", "Boolean"))
    acc = component("acc", "Acc", connector("u", "input", "Real", 'unit="m"') + connector("bu", "input", "Boolean"))
    lin = component("lin", "Lin", connector("u", "input") + connector("bu", "input", "Boolean")
                    + connector("iu", "input", "Integer"),
                    extra='<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">'
                          '<osp:StepSizeHint value="0.2"/></ssc:Annotation></ssd:Annotations>')
    conns = [connection("ramp", "t_out", "acc", "u"),
             connection("ramp", "odd", "acc", "bu"),
             connection("ramp", "t_out", "lin", "u", '<ssc:LinearTransformation factor="2"/>'),
             connection("ramp", "odd", "lin", "bu", '<ssc:BooleanMappingTransformation>'
                        '<ssc:MapEntry source="true" target="false"/><ssc:MapEntry source="false" target="true"/>'
                        '</ssc:BooleanMappingTransformation>')]
    path = _ssp(tmp_path, {"Acc": acc_fmu, "Ramp": small_fmus["Ramp"], "Lin": small_fmus["Lin"]},
                [ramp, acc, lin], conns)
    text = zipfile.ZipFile(path).read("SystemStructure.ssd").decode().replace("</ssd:System>", "</ssd:System>" + UNITS, 1)
    path = write_ssp(tmp_path / "u.ssp", text, {f"resources/{n}.fmu": p for n, p in
                                                 {"Acc": acc_fmu, "Ramp": small_fmus["Ramp"],
                                                  "Lin": small_fmus["Lin"]}.items()})
    res, summary = _run(tmp_path, path, "--step", H)
    feats = {name: f["features"] for name, f in summary["fmus"].items()}
    assert feats == {"ramp": [], "acc": ["unit conversion"],
                     "lin": ["multirate step", "mapping transformation", "linear transformation"]}
    # the conversion was applied: acc integrates k * 1000 * t_out (t_out = t_(k+1), gauss-seidel)
    t = _f(res["time"])
    np.testing.assert_allclose(_f(res["acc.y"])[-1], sum(3.0 * 1000 * t[1:] * H), rtol=1e-12)
    assert summary["tick_loop"] == "python"             # transformations step in Python


def test_the_non_finite_guard_watches_the_outputs_only(tmp_path, acc_fmu, capsys):
    """k = 1e308, u = 2: acc (a local) and y = acc overflow to infinity in
    the first step; the run fails at the row before, naming the output y."""
    path = _ssp(tmp_path, {"Acc": acc_fmu}, [component("acc", "Acc")])
    (tmp_path / "u.csv").write_text("time,acc.u\n0,2\n1,2\n")
    out = tmp_path / "run"
    code = main(["simulate", str(path), "--out", str(out), "--quiet", "--no-report", "--step", str(H),
                 "--input", str(tmp_path / "u.csv"), "--set", "acc.k=1e308", "--record", "all"])
    assert code == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["rows"] == 1
    assert summary["reason"] == "non-finite value in acc.y at t=0.1 s"


def test_an_unknown_record_choice_is_bad_input(tmp_path, acc_fmu, capsys):
    path = _ssp(tmp_path, {"Acc": acc_fmu}, [component("acc", "Acc")])
    capsys.readouterr()
    assert main(["simulate", str(path), "--out", str(tmp_path / "r"), "--step", str(H), "--record", "every"]) == 2
    assert capsys.readouterr().err.strip() == "tfcosim simulate: --record 'every': choose one of outputs, all"
    assert not (tmp_path / "r").exists()
