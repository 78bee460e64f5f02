"""Closed loop with the mission parameter sets (reference loop, SPEC §3 schedule).

Reads the committed SSP sources (``ssp/``, packed with dummy FMU files, which
the reader only checks for presence) and runs the in-process reference loop.
Asserts physical safety only: no seabed contact (true altitude above the hull
radius) and the goal is approached. The accuracy numbers are printed (``-s``)
and reported in docs/results.md, "Closed loop (reference loop)"; the issue's
targets are not asserted.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tfcosim import ssp
from components.vehicle import VehicleParams
from tfcosim.evaluate import HULL_RADIUS_M, saturation_fraction, summarize
from tfcosim.reference import params_from_description, run_reference

REPO = Path(__file__).resolve().parents[2]
SSP_DIR = REPO / "ssp"
MODELS = ("AuvDynamics", "SounderArray", "TerrainExtractor", "BacksteppingController")
COMP = {"vehicle": "AuvDynamics", "sounders": "SounderArray",
        "extractor": "TerrainExtractor", "controller": "BacksteppingController"}


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    d = tmp_path_factory.mktemp("closed_loop")
    fmus = {}
    for comp, model in COMP.items():
        p = d / f"{model}.fmu"
        p.write_bytes(b"dummy FMU " + model.encode())
        fmus[comp] = p
    ssv = sorted((SSP_DIR / "parameters").glob("*.ssv"))
    return ssp.pack_ssp(SSP_DIR / "terrain_following.ssd", fmus, ssv, d / "tf.ssp"), d


def _run(archive, sets, stop_time):
    path, d = archive
    desc = ssp.read_ssp(path, parameter_set=sets, extract_dir=d / ("x_" + "_".join(sets or ["default"])))
    params = params_from_description(desc)
    assert params["extractor"]["preview"] == 1 and params["controller"]["zd_extrapolate"] == 1
    t, data, _ = run_reference(params, stop_time)
    goal = (params["controller"]["x_goal"], params["controller"]["y_goal"])
    s = summarize(t, data["altitude_true"], params["extractor"]["h_d"], data["vehicle.x"],
                  data["vehicle.y"], goal)
    sat = saturation_fraction(data["controller.delta_s"], VehicleParams.delta_s_max)
    print(f"\n{sets}: max {s['max_abs_altitude_error_m']:.2f} m (above {s['max_error_above_m']:.2f}, "
          f"below {s['max_error_below_m']:.2f}), rms {s['rms_altitude_error_m']:.2f} m, "
          f"min clearance {s['min_clearance_m']:.2f} m, delta_s saturated {sat:.1%}")
    return s, data


def test_table3_mission_2ms_no_contact(archive):
    s, _ = _run(archive, None, 566.0)
    assert s["min_clearance_m"] > HULL_RADIUS_M
    assert not s["collided"]
    assert s["settle_time_s"] is not None
    assert s["final_goal_distance_m"] < 30.0


@pytest.mark.parametrize("speed", [1, 2, 3])
def test_profile2d_no_contact(archive, speed):
    stop = math.ceil(1.02 * 1200 / speed / 0.02) * 0.02
    s, data = _run(archive, ["profile2d", f"speed{speed}"], stop)
    assert s["min_clearance_m"] > HULL_RADIUS_M
    assert not s["collided"]
    assert s["settle_time_s"] is not None
    assert float(np.max(data["vehicle.x"])) > 1100.0          # crossed every feature
