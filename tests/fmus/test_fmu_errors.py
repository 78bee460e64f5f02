"""Bad parameters, bad inputs and misuse give a failed FMI call with a log
message naming the variable, never a crash.

Status codes are those the pythonfmu 0.7 runtime can produce (fmus/_base.py,
docs/fmus.md): an error at fmi2ExitInitializationMode (or any other call
that must fail) is reported as fmi2Fatal, a refused step as fmi2Discard.
"""
import math
import subprocess
import sys
import textwrap

import pytest
from fmpy.fmi1 import FMICallException

from fmu_harness import FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL

BAD_PARAMETERS = [
    ("AuvDynamics", {"m": 0.0}, "m"),
    ("AuvDynamics", {"m": -5000.0}, "m"),
    ("AuvDynamics", {"dt_internal": math.nan}, "dt_internal"),
    ("AuvDynamics", {"theta0": 2.0}, "theta0"),
    ("SounderArray", {"alpha1_deg": 0.0}, "alpha1_deg"),
    ("SounderArray", {"alpha3_deg": 180.0}, "alpha3_deg"),
    ("SounderArray", {"range_min": 100.0, "range_max": 100.0}, "range_max"),
    ("SounderArray", {"range_min": 150.0}, "range_max"),
    ("SounderArray", {"terrain": "atlantis"}, "terrain"),
    ("SounderArray", {"terrain": "no/such/grid.asc"}, "terrain"),
    ("SounderArray", {"seed": -1}, "seed"),
    ("TerrainExtractor", {"alpha1_deg": 0.0}, "alpha1_deg"),
    ("TerrainExtractor", {"alpha3_deg": 180.0}, "alpha3_deg"),
    ("TerrainExtractor", {"h_d": -1.0}, "h_d"),
    ("BacksteppingController", {"c1": 0.0}, "c1"),
    ("BacksteppingController", {"m": 0.0}, "m"),
]


@pytest.mark.parametrize("name,params,variable", BAD_PARAMETERS,
                         ids=[f"{n}-{'-'.join(p)}" for n, p, _ in BAD_PARAMETERS])
def test_bad_parameter_fails_initialisation_and_names_it(open_fmu, name, params, variable):
    f = open_fmu(name)
    f.set(**params)
    with pytest.raises(FMICallException) as info:
        f.init()
    assert info.value.status == FMI2_FATAL
    errors = [m for s, _, m in f.messages if s == FMI2_ERROR]
    assert errors, f.messages
    assert f"parameter {variable}=" in errors[0]
    assert name in errors[0]
    # the instance is not used up: a step is refused cleanly, terminate/free work (close)
    with pytest.raises(FMICallException) as info:
        f.step(0.0, 0.5)
    assert info.value.status == FMI2_DISCARD


@pytest.mark.parametrize("name,variable", [("AuvDynamics", "tau_u"), ("SounderArray", "x"),
                                           ("TerrainExtractor", "d2"), ("BacksteppingController", "z")])
def test_non_finite_input_refuses_the_step(open_fmu, name, variable):
    f = open_fmu(name)
    f.init()
    f.step(0.0, 0.5)
    before = f.outputs()
    for bad in (math.nan, math.inf):
        f.set(**{variable: bad})
        with pytest.raises(FMICallException) as info:
            f.step(0.5, 0.5)
        assert info.value.status == FMI2_DISCARD
        assert f"input {variable}={bad!r} is not finite" in f.error_text()
        assert f.outputs() == before            # nothing happened
    f.set(**{variable: f.vars[variable].start})
    f.step(0.5, 0.5)                            # and the instance carries on


def test_non_finite_input_at_initialisation_is_an_error(open_fmu):
    f = open_fmu("BacksteppingController")
    f.set(z_d=math.nan)
    with pytest.raises(FMICallException):
        f.init()
    assert "input z_d=nan is not finite" in f.error_text()


@pytest.mark.parametrize("h", [0.0, -0.02, math.nan])
def test_bad_step_size_is_refused(open_fmu, h):
    f = open_fmu("AuvDynamics")
    f.init()
    with pytest.raises(FMICallException) as info:
        f.step(0.0, h)
    assert info.value.status == FMI2_DISCARD
    assert "communication step size" in f.error_text()


def test_sounder_out_of_grid_refuses_the_step(open_fmu, tmp_path):
    """A component error during a step (the vehicle leaves a gridded seabed)
    is a refused step naming the cause."""
    grid = tmp_path / "tiny.asc"
    grid.write_text("ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 10\n"
                    "-50 -50 -50\n-50 -50 -50\n-50 -50 -50\n")
    f = open_fmu("SounderArray")
    f.set(terrain=str(grid), x=5.0, y=5.0, z=40.0)
    f.init()
    assert f.get("valid2") and f.get("seabed_depth") == pytest.approx(50.0)
    f.set(x=500.0)
    with pytest.raises(FMICallException) as info:
        f.step(0.0, 0.5)
    assert info.value.status == FMI2_DISCARD
    assert "step at t=0.0 failed" in f.error_text()


def test_fixed_parameter_cannot_change_after_initialisation(open_fmu):
    f = open_fmu("AuvDynamics")
    f.init()
    with pytest.raises(FMICallException):
        f.set(m=6000.0)
    assert "parameter m has variability fixed" in f.error_text()


def test_wrong_value_reference_is_an_error_not_a_crash(open_fmu):
    f = open_fmu("TerrainExtractor")
    f.init()
    with pytest.raises(FMICallException):
        f.fmu.getReal([9999])
    assert "[9999]" in f.error_text()
    with pytest.raises(FMICallException):
        f.fmu.setReal([f.vars["h"].valueReference], [1.0])       # an output
    assert "not a settable Real" in f.error_text()


def test_errors_without_logging_still_fail_the_call(open_fmu):
    f = open_fmu("AuvDynamics", logging=False)
    f.set(m=0.0)
    with pytest.raises(FMICallException):
        f.init()
    assert f.messages == []       # the runtime forwards messages only with loggingOn


_CHURN = textwrap.dedent("""
    import gc, sys
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    unzipdir, name, vr, bad = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
    md = read_model_description(unzipdir)
    failures = 0
    for k in range(12):
        f = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=name,
                      instanceName=f"i{k}")
        f.instantiate(loggingOn=True)
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.setReal([vr], [bad if k < 10 else 5000.0])
        try:
            f.exitInitializationMode()
            f.doStep(0.0, 0.1)
        except FMICallException:
            failures += 1
            try:
                f.doStep(0.0, 0.1)
            except FMICallException:
                pass
        f.getReal([0, 1, 2])
        f.terminate()
        f.freeInstance()
        gc.collect()
    print("failures", failures)
""")


def test_repeated_failures_do_not_corrupt_the_process(unzipped, tmp_path):
    """Ten instances failing at initialisation, then good ones, each used and freed:
    the process must survive (pythonfmu 0.7 releases the Python objects of a
    failed call; fmus/_base.py compensates)."""
    d, md = unzipped["AuvDynamics"]
    vr = next(v.valueReference for v in md.modelVariables if v.name == "m")
    script = tmp_path / "churn.py"
    script.write_text(_CHURN)
    res = subprocess.run([sys.executable, str(script), str(d), "AuvDynamics", str(vr), "0.0"],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "failures 10" in res.stdout
