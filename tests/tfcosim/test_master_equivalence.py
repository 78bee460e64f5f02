"""The FMU master reproduces the in-process reference loop:
same schedule, same numbers to 1e-9 over the whole mission."""
import math

import numpy as np
import pytest

from tfcosim import ssp
from tfcosim.cosim.master import Master, live_instances
from tfcosim.engines.reference_loop import BASE_STEP, params_from_description, run_reference


def _compare(ssp_path, tmp_path, sets, stop, steps=None):
    desc = ssp.read_ssp(ssp_path, sets, extract_dir=tmp_path / "x")
    before = live_instances()
    out = Master(desc, step_sizes=steps or {}).run(stop)
    assert out.status == "ok", out.reason
    assert live_instances() == before
    ratios = {c.name: int(round(((steps or {}).get(c.name) or c.step_size) / BASE_STEP))
              for c in desc.components}
    t, ref, sysm = run_reference(params_from_description(desc), stop, ratios)
    np.testing.assert_array_equal(out.time, t)
    alt_fmu = sysm.seabed.depth_array(out.data["vehicle.x"], out.data["vehicle.y"]) - out.data["vehicle.z"]
    worst = {}
    for col in out.columns:
        worst[col] = float(np.max(np.abs(out.data[col] - ref[col])))
    worst["altitude_true"] = float(np.max(np.abs(alt_fmu - ref["altitude_true"])))
    for col in ("vehicle.z", "vehicle.theta", "altitude_true"):
        assert worst[col] <= 1e-9, (col, worst[col])
    assert max(worst.values()) <= 1e-9, max(worst.items(), key=lambda kv: kv[1])
    # the run actually went somewhere interesting
    assert np.ptp(out.data["vehicle.z"]) > 10.0
    return worst


def test_table3_mission_matches_reference(ssp_path, tmp_path):
    _compare(ssp_path, tmp_path, None, 566.0)


def test_profile2d_matches_reference(ssp_path, tmp_path):
    _compare(ssp_path, tmp_path, ["profile2d"], 600.0)


def test_paper_2hz_controller_matches_reference(ssp_path, tmp_path):
    _compare(ssp_path, tmp_path, None, 100.0, steps={"controller": 0.5})


def test_batch_mode_reuses_instances_and_gives_the_same_numbers(ssp_path, tmp_path):
    """keep_instances=True resets (fmi2Reset) instead of freeing; the next run
    with other parameters equals a fresh master with those parameters."""
    desc = ssp.read_ssp(ssp_path, None, extract_dir=tmp_path / "x")
    before = live_instances()
    fast = {("vehicle", "u0"): 3.0, ("controller", "u_ref"): 3.0}
    with Master(desc) as m:
        a = m.run(40.0, keep_instances=True)
        assert live_instances() == before + 4          # kept alive, reset
        m.set_parameters(fast)
        b = m.run(40.0, keep_instances=True)
    assert live_instances() == before
    fresh_a = Master(desc).run(40.0)
    fresh_b = Master(desc, parameters=fast).run(40.0)
    for col in a.columns:
        np.testing.assert_array_equal(a.data[col], fresh_a.data[col])
        np.testing.assert_array_equal(b.data[col], fresh_b.data[col])
    assert not np.array_equal(a.data["vehicle.x"], b.data["vehicle.x"])


def test_shared_modules_stay_importable_after_a_run(ssp_path, tmp_path):
    """FMUs share the host interpreter; after their temporary folders are
    deleted, pythonfmu and components must still come from real files (the
    master pre-imports the host's copies), so builds keep working."""
    import sys
    from pathlib import Path
    from tfcosim.build.builder import build_fmu
    desc = ssp.read_ssp(ssp_path, None, extract_dir=tmp_path / "x")
    assert Master(desc).run(2.0).status == "ok"
    for name in ("pythonfmu", "tfcosim_physics.seabed", "tfcosim_physics.sounders", "tfcosim_physics.extractor",
                 "tfcosim_physics.controller"):
        assert Path(sys.modules[name].__file__).is_file(), name
    fmu = build_fmu("AuvDynamics", tmp_path / "fmus")
    import zipfile
    assert any(n.startswith("binaries/linux64/") for n in zipfile.ZipFile(fmu).namelist())
