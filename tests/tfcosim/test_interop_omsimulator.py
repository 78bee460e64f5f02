"""Our FMUs and our SSP in OMSimulator's command line (optional: ``$OMSIMULATOR``
or ``OMSimulator`` on PATH; skipped with the reason otherwise).

OMSimulator writes its CSV with 12 significant digits, and its whole-system
numbers differ from ours by rounding (up to 1.2e-10 in the extractor's rate
estimate ``z_d_rate``, a difference quotient): numbers are compared to 1e-9
of the column's magnitude (at least 1)."""
from __future__ import annotations

import numpy as np
import pytest

from tests.tfcosim.omsimkit import (omsimulator_unavailable, read_omsimulator_csv, run_omsimulator,
                                    ssp_for_omsimulator)
from tests.tfcosim.sspkit import component, ssd, write_ssp
from tfcosim.build import fmi3
from tfcosim.build.builder import FMU_MODULES
from tfcosim.cli import main
from tfcosim.cosim.simulate import read_results_csv

pytestmark = pytest.mark.skipif(omsimulator_unavailable() is not None, reason=str(omsimulator_unavailable()))

PREFIX = "terrain_following.terrain_following."
#: what OMSimulator logs for our SSP: it has no String connectors or String
#: parameter values (the sounders' ``terrain``, whose SSV value is its default)
STRING_ERRORS = ['error:   [NewConnector] Failed to import connector "terrain" with type "String"',
                 "error:   [importStartValuesHelper] Failed to import ssv:Parameter:Unknown ParameterBinding-type"]


@pytest.fixture(scope="module")
def fmus3(tmp_path_factory):
    if fmi3.available() is not None:
        pytest.skip(fmi3.available())
    return fmi3.build_fmus3(tmp_path_factory.mktemp("fmus3"))


def _assert_close(got, want, label):
    scale = max(1.0, float(np.max(np.abs(want))))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * scale, err_msg=label)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", list(FMU_MODULES))
def test_each_fmu_runs_alone_in_omsimulator_like_in_fmpy(request, tmp_path, model, version):
    """``OMSimulator X.fmu`` (the FMI 2 and the FMI 3 build, start values as
    built, 0.02 s steps for 5 s): every output at every communication point
    equals fmpy's."""
    from fmpy import read_model_description, simulate_fmu
    fmu = (request.getfixturevalue("built") / "fmus" / f"{model}.fmu" if version == 2
           else request.getfixturevalue("fmus3")[model])
    result, errors, log = run_omsimulator(fmu, tmp_path, stop=5.0, step=0.02)
    assert errors == [] and result is not None, log
    oms = read_omsimulator_csv(result)
    outputs = [v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "output"]
    ref = simulate_fmu(str(fmu), stop_time=5.0, step_size=0.02, output_interval=0.02, output=outputs)
    assert len(oms["time"]) == len(ref) == 251
    _assert_close(oms["time"], ref["time"], "time")
    for name in outputs:
        _assert_close(oms[name], ref[name].astype(float), name)


def _ours(tmp_path, ssp, coupling, stop):
    out = tmp_path / f"ours_{coupling}"
    assert main(["simulate", str(ssp), "--stop-time", str(stop), "--coupling", coupling,
                 "--out", str(out), "--quiet", "--no-report"]) == 0
    res = read_results_csv(out / "results.csv")
    return {k: np.array([float(v) for v in col]) for k, col in res.items()}


def test_fmi2_system_in_omsimulator_equals_our_master_with_jacobi_coupling(ssp_path, tmp_path):
    """The whole system (FMI 2 builds, 20 s, one 0.02 s step for all, as
    OMSimulator steps): OMSimulator's master equals ``tfcosim simulate
    --coupling jacobi`` at every communication point in every column we
    record, and differs from our default Gauss-Seidel coupling."""
    oms_ssp = ssp_for_omsimulator(ssp_path, tmp_path / "oms.ssp", step=0.02)
    result, errors, log = run_omsimulator(oms_ssp, tmp_path / "oms", stop=20.0)
    assert errors == STRING_ERRORS and result is not None, log
    oms = read_omsimulator_csv(result, PREFIX)
    ours = _ours(tmp_path, oms_ssp, "jacobi", 20.0)
    assert len(oms["time"]) == len(ours["time"]) == 1001
    columns = [k for k in ours if k != "time"]
    assert len(columns) == 41 and all(k in oms for k in columns)
    for k in ["time"] + columns:
        _assert_close(oms[k], ours[k], k)
    gs = _ours(tmp_path, oms_ssp, "gauss-seidel", 20.0)
    assert max(float(np.max(np.abs(gs[k] - oms[k]))) for k in columns) > 1e-3


@pytest.mark.xfail(strict=True, reason=(
    "OMSimulator (source 2940ef11) reads no FMI 3 InitialUnknown element (it looks for "
    "'InitialUnknowns'), so every output depends on every input at initialisation: a loop "
    "through the four FMUs (33 of 169 signals) with Boolean signals its loop solver cannot "
    "get ('[getReal] Unknown signal ...sounders.valid3', 'Initialization ... failed')"))
def test_fmi3_system_in_omsimulator_equals_the_fmi2_one(fmus3, ssp_path, tmp_path):
    """The whole system from the FMI 3 builds in OMSimulator: the FMI 2
    builds' numbers (our master and Ecos give them bit for bit)."""
    fmus = {f"resources/{mi}.fmu": path for mi, path in fmus3.items()}
    oms2 = ssp_for_omsimulator(ssp_path, tmp_path / "oms2.ssp", step=0.02)
    oms3 = ssp_for_omsimulator(ssp_path, tmp_path / "oms3.ssp", step=0.02, fmus=fmus)
    ours = _ours(tmp_path, oms2, "jacobi", 5.0)
    result, errors, log = run_omsimulator(oms3, tmp_path / "oms", stop=5.0)
    assert errors == STRING_ERRORS and result is not None, log
    oms = read_omsimulator_csv(result, PREFIX)
    for k in ours:
        _assert_close(oms[k], ours[k], k)


@pytest.mark.parametrize("version", [2, pytest.param(3, marks=pytest.mark.xfail(strict=True, reason=(
    "OMSimulator ignores fmi3DoStep's terminateSimulation: it steps on, the next step fails "
    "('counter cannot be incremented for values >= 10') and its CSV goes on to t = 10 s")))])
def test_stair_terminate_request_records_t9_in_omsimulator_and_ours(request, tmp_path, version):
    """The Reference-FMU Stair (co-simulation, 0.2 s steps) asks to stop when
    its counter reaches 10 at t = 9 s: OMSimulator's rows end there, as ours
    do (``tfcosim simulate``), the same counter at every point."""
    fmu = request.getfixturevalue(f"reference_fmus{version}")["Stair"]
    result, errors, log = run_omsimulator(fmu, tmp_path / "oms", stop=10.0, step=0.2, extra=("--mode=cs",))
    assert result is not None, log
    oms = read_omsimulator_csv(result)
    path = write_ssp(tmp_path / "stair.ssp", ssd(f"<ssd:Elements>{component('m', 'Stair')}</ssd:Elements>",
                                                 experiment='<ssd:DefaultExperiment stopTime="10"/>'),
                     {"resources/Stair.fmu": fmu})
    out = tmp_path / "ours"
    assert main(["simulate", str(path), "--step", "0.2", "--out", str(out), "--quiet", "--no-report"]) == 0
    ours = read_results_csv(out / "results.csv")
    assert oms["time"][-1] == pytest.approx(9.0) and oms["counter"][-1] == 10, log
    np.testing.assert_allclose(oms["time"], [float(t) for t in ours["time"]], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(oms["counter"], [int(v) for v in ours["m.counter"]])
