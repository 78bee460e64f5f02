"""Which tick loop a run uses: the C one (tfcosim/cosim/tickloop.py) for
plain FMI 2.0 co-simulation systems -- the mission among them, and with
``--record all`` as long as nothing recorded is a String -- and the Python
one for a system with a transformation on a connection or an FMI 3.0
component. ``summary.json`` ``tick_loop`` and ``Master.tick_loop_used``
say which. The FMI 3 FMU is written here (pythonfmu3), with a parameter and
a local whose recorded values are closed forms."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.tfcosim.sspkit import component, connection, connector, ssd, write_ssp
from tfcosim import ssp
from tfcosim.cli import main
from tfcosim.cosim import tickloop
from tfcosim.cosim.master import Master
from tfcosim.cosim.simulate import read_results_csv

needs_c = pytest.mark.skipif(tickloop.unavailable() is not None,
                             reason=f"C tick loop unavailable: {tickloop.unavailable()}")

SUM3 = '''
from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32

C, V = Fmi3Causality, Fmi3Variability


class Sum3(Fmi3Slave):
    """After n steps of h: acc = k h n (a local), steps = n (an output)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.k, self.acc, self.steps = 0.0, 1.5, 0.0, 0
        self.register_variable(Float64("time", causality=C.independent, variability=V.continuous))
        self.register_variable(Float64("k", causality=C.parameter, variability=V.fixed))
        self.register_variable(Float64("acc", causality=C.local))
        self.register_variable(Int32("steps", causality=C.output))

    def do_step(self, current_time, step_size):
        self.acc += self.k * step_size
        self.steps += 1
        return True
'''


@pytest.fixture(scope="module")
def sum3_fmu(tmp_path_factory):
    from pythonfmu3.builder import FmuBuilder
    src = tmp_path_factory.mktemp("sum3_src")
    (src / "sum3.py").write_text(SUM3)
    return Path(FmuBuilder.build_FMU(src / "sum3.py", dest=tmp_path_factory.mktemp("sum3_fmu"),
                                     needsExecutionTool="false"))


def _ramp_lin(tmp_path, fmus, inner=""):
    ramp = component("ramp", "Ramp", connector("t_out", "output"))
    lin = component("lin", "Lin", connector("u", "input"))
    text = ssd(f"<ssd:Elements>{ramp}{lin}</ssd:Elements>"
               f"<ssd:Connections>{connection('ramp', 't_out', 'lin', 'u', inner)}</ssd:Connections>",
               experiment='<ssd:DefaultExperiment stopTime="1"/>')
    return write_ssp(tmp_path / "s.ssp", text, {"resources/Ramp.fmu": fmus["Ramp"], "resources/Lin.fmu": fmus["Lin"]})


def _simulate(tmp_path, path, *args):
    out = tmp_path / "run"
    assert main(["simulate", str(path), "--out", str(out), "--quiet", "--no-report", "--step", "0.1",
                 *map(str, args)]) == 0
    return read_results_csv(out / "results.csv"), json.loads((out / "summary.json").read_text())


@needs_c
def test_a_plain_fmi2_system_runs_in_c(tmp_path, small_fmus):
    res, summary = _simulate(tmp_path, _ramp_lin(tmp_path, small_fmus))
    assert summary["tick_loop"] == "c"
    t = np.array([float(x) for x in res["time"]])
    np.testing.assert_allclose([float(x) for x in res["lin.y"]][1:], t[1:], rtol=1e-15)   # y = 1 * t_out + 0


@needs_c
def test_record_all_of_numeric_variables_stays_in_c_with_the_python_loops_rows(tmp_path, small_fmus):
    desc = ssp.read_ssp(_ramp_lin(tmp_path, small_fmus), extract_dir=tmp_path / "x")
    out = {}
    for loop in ("c", "python"):
        m = Master(desc, base_step=0.1, record="all")
        m.tick_loop = loop
        out[loop] = m.run(1.0)
        assert m.tick_loop_used == loop
    c, py = out["c"], out["python"]
    assert "lin.k" in c.columns and "lin.u" in c.columns and c.columns == py.columns
    for col in c.columns:
        np.testing.assert_array_equal(c.data[col], py.data[col], err_msg=col)
    np.testing.assert_allclose(c.data["lin.u"][1:], c.time[1:], rtol=1e-15)   # the input as set: ramp's t_out


def test_a_transformation_runs_in_python(tmp_path, small_fmus):
    res, summary = _simulate(tmp_path, _ramp_lin(tmp_path, small_fmus, '<ssc:LinearTransformation factor="3"/>'))
    assert summary["tick_loop"] == "python"
    t = np.array([float(x) for x in res["time"]])
    np.testing.assert_allclose([float(x) for x in res["lin.y"]][1:], 3 * t[1:], rtol=1e-15)


def test_an_fmi3_system_runs_in_python_and_records_its_parameter_and_local(tmp_path, sum3_fmu):
    text = ssd(f"<ssd:Elements>{component('s', 'Sum3')}</ssd:Elements>",
               experiment='<ssd:DefaultExperiment stopTime="1"/>')
    path = write_ssp(tmp_path / "s.ssp", text, {"resources/Sum3.fmu": sum3_fmu})
    res, summary = _simulate(tmp_path, path, "--record", "all", "--set", "s.k=2")
    assert summary["tick_loop"] == "python"
    assert summary["fmus"]["s"]["fmi_version"] == "3.0"
    assert list(res) == ["time", "s.k", "s.acc", "s.steps"]        # time (independent) is the time column
    n = np.arange(11)
    np.testing.assert_array_equal([float(x) for x in res["s.k"]], 2.0)
    np.testing.assert_allclose([float(x) for x in res["s.acc"]], 2.0 * 0.1 * n, rtol=1e-14, atol=1e-15)
    assert res["s.steps"] == [str(k) for k in n]


@needs_c
def test_the_mission_runs_in_c(ssp_path, tmp_path):
    m = Master(ssp.read_ssp(ssp_path, extract_dir=tmp_path / "x"))
    assert m.run(1.0).status == "ok"
    assert m.tick_loop_used == "c"
