"""Closed loop with the mission parameter sets (reference loop, default
50 Hz / 2 Hz schedule).

Reads the committed SSP sources (``ssp/``, packed with dummy FMU files, which
the reader only checks for presence) and runs the in-process reference loop.
Asserts, for each run:

* safety: no seabed contact (true altitude above the hull radius);
* accuracy after settling against the paper's claims: the largest altitude
  error on the Table 3 terrain below the paper's 1.11 m (its Figure 12),
  on the 2-D profile below its "maximum error of less than 2.5 m" at 1-3 m/s;
* settling in a window: not faster than the pitch limit allows (the vehicle
  starts ``e0`` above the band and sinks at most ``u sin(theta_max)``), and
  within twice that time (the descent is pitch-limited, the approach quick);
* the goal: reached on the profile, approached to within 5 % of the start
  distance on Table 3 (whose fixed 566 s ends just before it).

The numbers are printed (``-s``) and reported in docs/results.md.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tfcosim import ssp
from tfcosim_physics.vehicle import VehicleParams
from tfcosim.mission.evaluate import (
    GOAL_TOLERANCE_M, HULL_RADIUS_M, SETTLE_BAND_M, saturation_fraction, summarize)
from tfcosim.engines.reference_loop import params_from_description, run_reference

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
    return s, data, params


def _settling_window(data, params):
    """(earliest, latest) settling time (s): the start error above the band
    over the fastest sink rate the pitch limit allows, and twice that."""
    e0 = abs(float(data["altitude_true"][0]) - params["extractor"]["h_d"]) - SETTLE_BAND_M
    fastest = params["controller"]["u_ref"] * math.sin(params["controller"]["theta_max"])
    return e0 / fastest, 2.0 * e0 / fastest


def _goal_distance(data, params, i):
    return math.hypot(float(data["vehicle.x"][i]) - params["controller"]["x_goal"],
                      float(data["vehicle.y"][i]) - params["controller"]["y_goal"])


def test_table3_mission_2ms(archive):
    s, data, params = _run(archive, None, 566.0)
    assert s["min_clearance_m"] > HULL_RADIUS_M and not s["collided"]
    assert s["max_abs_altitude_error_m"] < 1.11                 # the paper's largest error on this terrain
    lo, hi = _settling_window(data, params)
    assert lo <= s["settle_time_s"] <= hi
    assert s["final_goal_distance_m"] < 0.05 * _goal_distance(data, params, 0)


@pytest.mark.parametrize("speed", [1, 2, 3])
def test_profile2d(archive, speed):
    stop = math.ceil(1.02 * 1200 / speed / 0.02) * 0.02
    s, data, params = _run(archive, ["profile2d", f"speed{speed}"], stop)
    assert params["controller"]["u_ref"] == speed
    assert s["min_clearance_m"] > HULL_RADIUS_M and not s["collided"]
    assert s["max_abs_altitude_error_m"] < 2.5                  # the paper: "less than 2.5 m" at 1-3 m/s
    lo, hi = _settling_window(data, params)
    assert lo <= s["settle_time_s"] <= hi
    assert float(np.max(data["vehicle.x"])) > 1100.0          # crossed every feature
    assert s["reached_goal"] and s["final_goal_distance_m"] < GOAL_TOLERANCE_M
