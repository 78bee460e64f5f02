"""fmpy's own tools on our FMUs and SSP (docs/interoperability.md)."""
import csv
import subprocess
import sys

import numpy as np
import pytest

from tfcosim import engines, ssp
from tfcosim.build.builder import FMU_MODULES
from tfcosim.cosim.master import Master


@pytest.mark.parametrize("model", list(FMU_MODULES))
def test_fmpy_simulate_command_line(built, model, tmp_path):
    """``fmpy simulate <fmu>``, all parameters and inputs at their defaults."""
    out = tmp_path / f"{model}.csv"
    proc = subprocess.run([sys.executable, "-m", "fmpy", "simulate",
                           str(built / "fmus" / f"{model}.fmu"), "--stop-time", "2",
                           "--output-file", str(out)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    with open(out) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], rows[1:]
    assert header[0] == "time" and len(header) > 1
    assert len(data) >= 5
    # fmpy writes Booleans as 0/1 or False/True depending on its version
    as_num = {"False": 0.0, "True": 1.0}
    assert all(np.isfinite([as_num.get(v, None) if v in as_num else float(v) for v in row]).all()
               for row in data)


@pytest.mark.parametrize("model, start, outputs", [
    ("AuvDynamics", {"z0": 30.0, "delta_s": -0.1, "tau_u": 600.0}, ["x", "z", "theta"]),
    ("SounderArray", {"x": -400.0, "y": -400.0, "z": 60.0}, ["d2", "valid2", "h_true"]),
    ("TerrainExtractor", {"d2": 10.0, "valid2": True, "z": 40.0, "u": 2.0}, ["h", "z_d", "bottom_lock"]),
    ("BacksteppingController", {"z_d": 41.0, "z": 40.0, "u": 2.0}, ["delta_s", "tau_u"]),
])
def test_fmpy_simulate_fmu(built, model, start, outputs):
    from fmpy import simulate_fmu
    res = simulate_fmu(str(built / "fmus" / f"{model}.fmu"), stop_time=5.0,
                       start_values=start, output=outputs)
    assert len(res) >= 11
    for o in outputs:
        assert np.isfinite(res[o].astype(float)).all()
    if model == "SounderArray":
        assert res["valid2"][-1] and res["h_true"][-1] == pytest.approx(39.902427, abs=1e-6)


def test_fmpy_simulate_ssp_runs_single_rate_without_our_bindings(ssp_path):
    """fmpy.ssp.simulate_ssp loads and runs the SSP at one step size for all
    components. It parses the component-level ParameterBindings but never
    applies them (the vehicle starts at the FMU default x0 = 0, not -400),
    and it starts from all-zero connector values (no exchange after
    initialisation)."""
    from fmpy.ssp.simulation import simulate_ssp
    res = simulate_ssp(str(ssp_path), stop_time=2.0, step_size=0.02)
    assert len(res) == 100
    assert res["vehicle.x"][0] == pytest.approx(2.0 * 0.02, abs=1e-3)          # from x0 = 0
    # the extractor's first ping saw zero inputs (no return, depth 0): it holds the
    # depth and climbs lost_climb_rate over the step
    from tfcosim_physics.extractor import ExtractorParams
    assert res["controller.z_d"][0] == pytest.approx(-ExtractorParams().lost_climb_rate * 0.02)
    assert res["extractor.valid2"].dtype == np.bool_ and res["extractor.valid2"][-1]   # Boolean connections work


def test_fmpy_simulate_ssp_with_our_values_matches_single_rate_jacobi(ssp_path, tmp_path):
    """Given the run's values as a parameter set, fmpy's runner is our
    jacobi rule at a single rate except for its first step, whose inputs are
    zeros instead of the initial outputs: the controller's first command
    comes from zero inputs and its second from the extractor's ping at the
    origin, the stern plane swings to the other limit for two steps and the
    vehicle ends up a few centimetres off (measured 0.077 m, acquired in the
    first seconds; docs/interoperability.md). The controller's depth-command
    prefilter is switched off here: with ``tau_zd > 0`` the zero inputs of
    that first step also seed the prefilter at 0 m depth, and the two runs
    differ by metres until its transient decays (measured 5.4 m over 20 s)."""
    desc = ssp.read_ssp(ssp_path, None, extract_dir=tmp_path / "x")
    desc.parameters[("controller", "tau_zd")] = 0.0
    out = engines.run_fmpy_ssp(ssp_path, desc, 20.0)
    single = {c.name: 0.02 for c in desc.components}
    ja = Master(desc, coupling="jacobi", step_sizes=single).run(20.0)
    assert np.isnan(out.data["vehicle.z"][0])                # fmpy records no initial row
    d = np.abs(out.data["vehicle.z"][1:] - ja.data["vehicle.z"][1:])
    assert 1e-6 < d.max() < 0.2
    # the first two stern-plane commands come from zero inputs (the kick)
    kick = np.abs(out.data["controller.delta_s"][1:3] - ja.data["controller.delta_s"][1:3]).max()
    assert kick > 0.1
    assert np.abs(out.data["controller.delta_s"][-100:] - ja.data["controller.delta_s"][-100:]).max() < 0.1


def test_fmpy_simulate_ssp_cannot_set_string_parameters(ssp_path, tmp_path):
    desc = ssp.read_ssp(ssp_path, ["profile2d"], extract_dir=tmp_path / "x")
    with pytest.raises(engines.EngineError, match="cannot set String parameter sounders.terrain"):
        engines.run_fmpy_ssp(ssp_path, desc, 1.0)
