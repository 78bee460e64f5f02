"""Algebraic loops between components, solved by fixed-point iteration at
each communication point (tfcosim/cosim/loops.py), against closed forms.

Two Gain FMUs (sspkit.py: y = k u + c at every get) feed each other:
a.u = b.y, b.u = a.y. The loop's solution: a.y = (k_a c_b + c_a) / (1 - k_a k_b),
b.y = k_b a.y + c_b; the sweeps converge when |k_a k_b| < 1, Newton's
method solves the others; with k_a k_b = 1 there is no solution (or no
unique one).
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from tests.tfcosim.sspkit import component, connection, connector, ssd, write_ssp
from tfcosim.cli import main
from tfcosim.cosim.simulate import read_results_csv


def _loop(tmp_path, fmus, ka, ca, kb, cb):
    def gain(name, k, c):
        params = (f'<ssv:Parameter name="k"><ssv:Real value="{k}"/></ssv:Parameter>'
                  f'<ssv:Parameter name="c"><ssv:Real value="{c}"/></ssv:Parameter>')
        binding = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
                   f'<ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>{params}</ssv:Parameters>'
                   '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')
        return component(name, "Gain", connector("u", "input") + connector("y", "output"), binding)
    conns = connection("a", "y", "b", "u") + connection("b", "y", "a", "u")
    comps = gain("a", ka, ca) + gain("b", kb, cb)
    text = ssd(f"<ssd:Elements>{comps}</ssd:Elements><ssd:Connections>{conns}</ssd:Connections>",
               experiment='<ssd:DefaultExperiment stopTime="1"/>')
    return write_ssp(tmp_path / "loop.ssp", text, {"resources/Gain.fmu": fmus["Gain"]})


@pytest.mark.parametrize("ka, ca, kb, cb", [(0.5, 1.0, 0.5, 0.0), (-0.8, 2.0, 0.9, -1.0), (0.1, 3.0, 2.0, 1.0),
                                           (2.0, 1.0, 1.0, 0.0), (-1.0, 2.0, 1.0, 1.0), (-3.0, 1.0, 2.0, 0.5)])
def test_a_loop_of_two_gains_converges_to_its_solution(tmp_path, small_fmus, ka, ca, kb, cb):
    out = tmp_path / "run"
    assert main(["simulate", str(_loop(tmp_path, small_fmus, ka, ca, kb, cb)), "--step", "0.1",
                 "--out", str(out), "--quiet"]) == 0
    res = read_results_csv(out / "results.csv")
    ya = (ka * cb + ca) / (1 - ka * kb)
    yb = kb * ya + cb
    # every row, the initial one included (iterated once after initialisation)
    np.testing.assert_allclose([float(v) for v in res["a.y"]], ya, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose([float(v) for v in res["b.y"]], yb, rtol=1e-9, atol=1e-11)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["schedule"]["loops"] == [["a", "b"]]
    assert summary["schedule"]["order_source"].endswith("algebraic loops iterated")


def test_a_loop_without_a_solution_is_a_clear_failure(tmp_path, small_fmus, capsys):
    """k_a k_b = 1 with a.y = b.y + 1, b.y = a.y: no solution; the sweeps do
    not converge and Newton's Jacobian is singular, at the start time, before
    any step: bad input (one line, exit 2, no folder), naming the loop."""
    out = tmp_path / "run"
    capsys.readouterr()
    code = main(["simulate", str(_loop(tmp_path, small_fmus, 1.0, 1.0, 1.0, 0.0)), "--step", "0.1",
                 "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and not out.exists()
    assert "algebraic loop between a, b did not converge at t=0 s" in err


def test_an_order_still_breaks_the_loop_by_hand(tmp_path, small_fmus, capsys):
    """--order: no iteration; b reads a's output of the previous sweep (a
    warning names the lag) and the values are not the loop's solution."""
    out = tmp_path / "run"
    assert main(["simulate", str(_loop(tmp_path, small_fmus, 0.5, 1.0, 0.5, 0.0)), "--step", "0.1",
                 "--order", "a,b", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["schedule"]["loops"] == []
    assert any("order: a runs before b" in w for w in summary["warnings"])
    ya = float(read_results_csv(out / "results.csv")["a.y"][1])
    assert abs(ya - 4.0 / 3.0) > 1e-3


def test_with_jacobi_the_loop_lags_a_step_and_the_summary_says_so(tmp_path, small_fmus):
    """jacobi: each reads the other's output of the previous step (no
    iteration): the values approach the loop's solution over the steps
    instead of holding it at each; a warning and the summary say so."""
    out = tmp_path / "run"
    assert main(["simulate", str(_loop(tmp_path, small_fmus, 0.5, 1.0, 0.5, 0.0)), "--step", "0.1",
                 "--coupling", "jacobi", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["schedule"]["order_source"].endswith("algebraic loops lag a step")
    assert any("with jacobi coupling its connections lag one step" in w for w in summary["warnings"])
    ya = [float(v) for v in read_results_csv(out / "results.csv")["a.y"]]
    assert abs(ya[-1] - 4.0 / 3.0) < 1e-3 and any(abs(v - 4.0 / 3.0) > 1e-3 for v in ya)
