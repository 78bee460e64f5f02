"""``tfcosim simulate`` on the Modelica Reference-FMUs (built from a source
checkout, see sspkit.py), each in an SSP written here, against
``fmpy.simulate_fmu`` on the same FMU.

No package on PyPI or Debian ships the Reference-FMUs, prebuilt or as
sources (checked: fmpy 0.3.32's wheel, whose only sdist is 0.0.9, has none
and downloads them from GitHub at run time; nor do ecospy 0.7.2, libcosimpy
0.0.6, fmu-manipulation-toolbox 2.0 or OMSimulator's PyPI sdist; ``apt-cache
search fmu`` finds no FMU package). These tests therefore need
``REFERENCE_FMUS_SRC`` set to a checkout of ``modelica/Reference-FMUs``
(CMake and a C compiler build them) and are skipped without it, in CI too."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.tfcosim.sspkit import component, ssd, write_ssp
from tfcosim.cli import main
from tfcosim.cosim.simulate import read_results_csv


def _run(capsys, tmp_path, fmus, name, *args, stop=10.0):
    ssp = write_ssp(tmp_path / f"{name}.ssp",
                    ssd(f"<ssd:Elements>{component('m', name)}</ssd:Elements>",
                        experiment=f'<ssd:DefaultExperiment stopTime="{stop!r}"/>'),
                    {f"resources/{name}.fmu": fmus[name]})
    out = tmp_path / "run"
    capsys.readouterr()
    code = main(["simulate", str(ssp), "--out", str(out), "--quiet", *map(str, args)])
    err = capsys.readouterr().err
    assert code == 0, err
    return json.loads((out / "summary.json").read_text()), read_results_csv(out / "results.csv")


def test_stair_terminate_request_records_t9_like_fmpy(reference_fmus2, tmp_path, capsys):
    """Stair counts the seconds and asks to stop when the counter reaches 10
    at t = 9 s, inside a step it completes: the rows end at 9 s with counter
    10, as fmpy records them (its last sample at the last successful time)."""
    from fmpy import simulate_fmu
    summary, res = _run(capsys, tmp_path, reference_fmus2, "Stair", "--step", 0.2)
    assert summary["status"] == "terminated" and summary["t_end"] == pytest.approx(9.0)
    ref = simulate_fmu(str(reference_fmus2["Stair"]), stop_time=10.0, output_interval=0.2)
    t_ref, keep = np.unique(np.round(ref["time"], 9), return_index=True)
    assert t_ref[-1] == pytest.approx(9.0) and ref["counter"][-1] == 10
    np.testing.assert_allclose([float(t) for t in res["time"]], t_ref, rtol=0, atol=1e-9)
    np.testing.assert_array_equal([int(v) for v in res["m.counter"]], ref["counter"][keep])


def _alone(capsys, tmp_path, fmu, *args):
    """One FMU in an SSP, its default experiment's stop time and step; with fmpy's run of it."""
    from fmpy import read_model_description, simulate_fmu
    md = read_model_description(str(fmu))
    stop, step = float(md.defaultExperiment.stopTime), md.defaultExperiment.stepSize
    if step is None:                      # Feedthrough states none
        step, args = 0.1, (*args, "--step", 0.1)
    step = float(step)
    stated = "--step" not in args
    summary, res = _run(capsys, tmp_path, {fmu.stem: fmu}, fmu.stem, *args, stop=stop)
    ref = simulate_fmu(str(fmu), stop_time=stop, output_interval=step)
    return summary, res, ref, step, stated


def _compare(res, ref):
    t_ref, keep = np.unique(np.round(ref["time"], 9), return_index=True)
    np.testing.assert_allclose([float(t) for t in res["time"]], t_ref, rtol=0, atol=1e-9)
    compared = 0
    for col in ref.dtype.names[1:]:
        if ref[col].dtype.kind in "fiub":
            np.testing.assert_array_equal([float(v) for v in res[f"m.{col}"]], ref[col][keep].astype(float),
                                          err_msg=col)
            compared += 1
    assert compared, "no numeric output compared"


@pytest.mark.parametrize("model", ["BouncingBall", "Dahlquist", "Feedthrough", "Stair", "VanDerPol", "Resource"])
def test_fmi3_reference_fmus_equal_fmpys_fmi3_runs(reference_fmus3, tmp_path, capsys, model):
    """Every numeric output bit for bit at every step of the FMU's default
    experiment (the base step from the FMU's default step size)."""
    summary, res, ref, step, stated = _alone(capsys, tmp_path, reference_fmus3[model])
    assert summary["schedule"]["base_step_s"] == step
    assert summary["schedule"]["base_step_source"] == ("FMUs' DefaultExperiment stepSize" if stated else "--step")
    _compare(res, ref)


@pytest.mark.parametrize("model", ["BouncingBall", "Dahlquist", "Feedthrough", "Stair", "VanDerPol", "Resource"])
def test_fmi2_reference_fmus_equal_fmpys_runs(reference_fmus2, tmp_path, capsys, model):
    _, res, ref, _, _ = _alone(capsys, tmp_path, reference_fmus2[model])
    _compare(res, ref)


def test_fmi3_feedthrough_inputs_of_every_scalar_type_like_fmpy(reference_fmus3, tmp_path, capsys):
    """An input table with Float64 (linear), Float32, Int8, UInt16, Int32, Int64,
    Boolean and Enumeration columns; the outputs equal fmpy's with the same table."""
    from fmpy import simulate_fmu
    fmu = reference_fmus3["Feedthrough"]
    names = ["Float64_continuous_input", "Float32_discrete_input", "Int8_input", "UInt16_input", "Int32_input",
             "Int64_input", "Boolean_input", "Enumeration_input"]
    rows = [(0.0, 1.0, 0.5, -3, 7, 100, -5, 0, 1), (0.5, 2.0, 0.5, -3, 7, 100, -5, 0, 1),
            (0.5, 2.0, -1.25, 4, 65000, -7, 123456789, 1, 2), (2.0, -1.0, -1.25, 4, 65000, -7, 123456789, 1, 2)]
    table = tmp_path / "in.csv"
    table.write_text("time," + ",".join(f"m.{n}" for n in names) + "\n"
                     + "".join(",".join(str(v) for v in r) + "\n" for r in rows))
    summary, res = _run(capsys, tmp_path, reference_fmus3, "Feedthrough", "--step", 0.1, "--input", table, stop=2.0)
    dtype = [("time", float)] + list(zip(names, [np.float64, np.float32, np.int8, np.uint16, np.int32, np.int64,
                                                 np.bool_, np.int64]))
    signals = np.array(rows, dtype=dtype)
    ref = simulate_fmu(str(fmu), stop_time=2.0, output_interval=0.1, input=signals)
    t_ref, keep = np.unique(np.round(ref["time"], 9), return_index=True)
    for n in names:
        out = n.replace("_input", "_output").replace("continuous_output", "continuous_output")
        np.testing.assert_array_equal([float(v) for v in res[f"m.{out}"]], ref[out][keep].astype(float), err_msg=out)


def test_fmi2_and_fmi3_fmus_in_one_system(reference_fmus3, small_fmus, tmp_path, capsys):
    """An FMI 2 pythonfmu ramp drives the FMI 3 Feedthrough (Float64, Int32 and
    Boolean): gauss-seidel, so the outputs after the step from t_k are the
    ramp's at t_(k+1): t_out, n = k + 1, odd."""
    from tests.tfcosim.sspkit import connection
    from tests.tfcosim.sspkit import connector
    ramp = component("ramp", "Ramp", connector("t_out", "output") + connector("n", "output", "Integer")
                     + connector("odd", "output", "Boolean"))
    ft = component("m", "Feedthrough", connector("Float64_continuous_input", "input", "Float64")
                   + connector("Int32_input", "input", "Int32") + connector("Boolean_input", "input", "Boolean"))
    body = ("<ssd:Elements>" + ramp + ft + "</ssd:Elements>"
            "<ssd:Connections>" + connection("ramp", "t_out", "m", "Float64_continuous_input")
            + connection("ramp", "n", "m", "Int32_input") + connection("ramp", "odd", "m", "Boolean_input")
            + "</ssd:Connections>")
    ssp = write_ssp(tmp_path / "mixed.ssp", ssd(body, version="2.0", experiment='<ssd:DefaultExperiment stopTime="1"/>'),
                    {"resources/Ramp.fmu": small_fmus["Ramp"], "resources/Feedthrough.fmu": reference_fmus3["Feedthrough"]})
    out = tmp_path / "run"
    assert main(["simulate", str(ssp), "--step", "0.1", "--out", str(out), "--quiet"]) == 0
    res = read_results_csv(out / "results.csv")
    t = np.array([float(v) for v in res["time"]])
    np.testing.assert_allclose([float(v) for v in res["m.Float64_continuous_output"][1:]], t[1:], rtol=0, atol=1e-12)
    np.testing.assert_array_equal([int(v) for v in res["m.Int32_output"][1:]], np.arange(1, 11))
    np.testing.assert_array_equal([int(v) for v in res["m.Boolean_output"][1:]], np.arange(1, 11) % 2)


def test_an_integer_to_int64_connection_is_refused(reference_fmus3, small_fmus, tmp_path, capsys):
    from tests.tfcosim.sspkit import connection
    from tests.tfcosim.sspkit import connector
    body = ("<ssd:Elements>" + component("ramp", "Ramp", connector("n", "output", "Integer"))
            + component("m", "Feedthrough", connector("Int64_input", "input", "Integer")) + "</ssd:Elements>"
            "<ssd:Connections>" + connection("ramp", "n", "m", "Int64_input") + "</ssd:Connections>")
    ssp = write_ssp(tmp_path / "bad.ssp", ssd(body, experiment='<ssd:DefaultExperiment stopTime="1"/>'),
                    {"resources/Ramp.fmu": small_fmus["Ramp"], "resources/Feedthrough.fmu": reference_fmus3["Feedthrough"]})
    capsys.readouterr()
    assert main(["simulate", str(ssp), "--step", "0.1", "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "Integer -> Int64 connections are not supported" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "r").exists()


# ---------------------------------------------------------------- model exchange
def _me(fmus, model, tmp_path):
    from tests.tfcosim.sspkit import model_exchange_only
    return model_exchange_only(fmus[model], tmp_path / f"{model}.fmu")


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", ["BouncingBall", "Dahlquist", "VanDerPol"])
def test_model_exchange_fmus_integrated_like_fmpy(reference_fmus2, reference_fmus3, tmp_path, capsys, version,
                                                  model):
    """An ME-only FMU as a component: integrated by CVode step by step
    (BouncingBall with its state events), bit-equal to fmpy's ME run sampled
    at the same points (record_events=False: the grid only)."""
    from fmpy import read_model_description, simulate_fmu
    fmu = _me(reference_fmus2 if version == 2 else reference_fmus3, model, tmp_path)
    md = read_model_description(str(fmu))
    stop, step = float(md.defaultExperiment.stopTime), float(md.defaultExperiment.stepSize)
    summary, res = _run(capsys, tmp_path, {model: fmu}, model, "--step", step, stop=stop)
    assert summary["status"] == "ok"
    ref = simulate_fmu(str(fmu), stop_time=stop, output_interval=step, record_events=False)
    _compare(res, ref)


def test_model_exchange_stair_ends_at_its_terminate_request(reference_fmus3, tmp_path, capsys):
    """fmpy's ME loop stops before sampling the event at t = 9 s (its rows
    end at 8.8 s, counter 9); the master records the state after the event,
    t = 9 s with counter 10, as for the co-simulation FMU (and as fmpy's
    co-simulation run records it)."""
    from fmpy import simulate_fmu
    fmu = _me(reference_fmus3, "Stair", tmp_path)
    summary, res = _run(capsys, tmp_path, {"Stair": fmu}, "Stair", "--step", 0.2)
    assert summary["status"] == "terminated" and summary["t_end"] == pytest.approx(9.0)
    ref = simulate_fmu(str(fmu), stop_time=10.0, output_interval=0.2, record_events=False)
    assert ref["time"][-1] == pytest.approx(8.8)
    np.testing.assert_array_equal([int(v) for v in res["m.counter"][:-1]], ref["counter"])
    assert res["m.counter"][-1] == "10"


def test_a_model_exchange_fmu_beside_a_co_simulation_one(reference_fmus3, small_fmus, tmp_path, capsys):
    """FMI 2 co-simulation ramp -> FMI 3 model-exchange Feedthrough (no
    states): its output after the step from t_k is the ramp's t_(k+1)."""
    from tests.tfcosim.sspkit import connection, connector
    fmu = _me(reference_fmus3, "Feedthrough", tmp_path)
    body = ("<ssd:Elements>" + component("ramp", "Ramp", connector("t_out", "output"))
            + component("m", "Feedthrough", connector("Float64_continuous_input", "input"))
            + "</ssd:Elements><ssd:Connections>" + connection("ramp", "t_out", "m", "Float64_continuous_input")
            + "</ssd:Connections>")
    ssp = write_ssp(tmp_path / "me.ssp", ssd(body, experiment='<ssd:DefaultExperiment stopTime="1"/>'),
                    {"resources/Ramp.fmu": small_fmus["Ramp"], "resources/Feedthrough.fmu": fmu})
    out = tmp_path / "run"
    assert main(["simulate", str(ssp), "--step", "0.1", "--out", str(out), "--quiet"]) == 0
    res = read_results_csv(out / "results.csv")
    t = np.array([float(v) for v in res["time"]])
    np.testing.assert_allclose([float(v) for v in res["m.Float64_continuous_output"][1:]], t[1:], rtol=0, atol=1e-12)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", ["BouncingBall", "Dahlquist", "Stair", "VanDerPol"])
def test_record_all_equals_fmpys_recording_of_every_variable(reference_fmus2, reference_fmus3, tmp_path, capsys,
                                                             version, model):
    """``--record all``: every parameter, local, input and output, bit for bit
    as fmpy records them when asked for every variable (it reads them with
    the same get functions after each step); the summary's flags are the
    modelDescription's."""
    from fmpy import read_model_description, simulate_fmu
    fmu = (reference_fmus2 if version == 2 else reference_fmus3)[model]
    md = read_model_description(str(fmu))
    stop, step = float(md.defaultExperiment.stopTime), float(md.defaultExperiment.stepSize)
    summary, res = _run(capsys, tmp_path, {model: fmu}, model, "--record", "all", stop=stop)
    names = [v.name for v in md.modelVariables if v.causality not in ("independent",) and not v.dimensions]
    assert list(res)[1:] == [f"m.{n}" for n in names]
    assert summary["column_causality"] == {f"m.{v.name}": v.causality for v in md.modelVariables if v.name in names}
    if model != "Stair":                  # Stair has one output only
        assert {"parameter", "output"} <= set(summary["column_causality"].values())
    ref = simulate_fmu(str(fmu), stop_time=stop, output_interval=step, output=names)
    _compare(res, ref)
    caps = summary["fmus"]["m"]
    assert caps["fmi_version"] == f"{version}.0" and caps["interface"] == "co-simulation"
    assert caps["canGetAndSetFMUstate"] == md.coSimulation.canGetAndSetFMUstate
    assert caps["canHandleVariableCommunicationStepSize"] == md.coSimulation.canHandleVariableCommunicationStepSize
    assert caps["needsExecutionTool"] == md.coSimulation.needsExecutionTool
    assert ("terminate request" in caps["features"]) == (model == "Stair")


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", ["BouncingBall", "VanDerPol"])
def test_record_all_of_a_model_exchange_fmu_equals_fmpys(reference_fmus2, reference_fmus3, tmp_path, capsys,
                                                         version, model):
    """The same for an ME-only FMU integrated by the master: parameters,
    states, derivatives and outputs bit for bit as fmpy's ME run records them."""
    from fmpy import read_model_description, simulate_fmu
    fmu = _me(reference_fmus2 if version == 2 else reference_fmus3, model, tmp_path)
    md = read_model_description(str(fmu))
    stop, step = float(md.defaultExperiment.stopTime), float(md.defaultExperiment.stepSize)
    summary, res = _run(capsys, tmp_path, {model: fmu}, model, "--record", "all", "--step", step, stop=stop)
    names = [v.name for v in md.modelVariables if v.causality != "independent" and not v.dimensions]
    assert list(res)[1:] == [f"m.{n}" for n in names]
    ref = simulate_fmu(str(fmu), stop_time=stop, output_interval=step, record_events=False, output=names)
    _compare(res, ref)
    caps = summary["fmus"]["m"]
    assert caps["interface"] == "model exchange" and caps["features"] == ["model-exchange integration (CVode)"]
    assert caps["needsCompletedIntegratorStep"] == md.modelExchange.needsCompletedIntegratorStep
