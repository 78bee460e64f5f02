"""The seabed estimator's accuracy targets, on the mission's parameter sets.

In-process reference loop (the FMU master gives the same numbers to 1e-9)
on the committed SSP sources; the numbers and the commands that reproduce
them are in docs/results.md ("Terrain following with the seabed
estimator"). Met targets are asserted as stated; the ones not met are
``xfail(strict=True)`` with the measured value, so a change that meets them
shows up (and docs/results.md has to be updated).

Settling: from the first base step with |error| < 0.25 m
(``tfcosim.mission.evaluate.summarize``).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim_physics.vehicle import VehicleParams
from tfcosim import ssp
from tfcosim.mission.evaluate import SETTLE_BAND_M, saturation_fraction, summarize
from tfcosim.engines.reference_loop import params_from_description, run_reference

CTL_2HZ = {"vehicle": 1, "sounders": 25, "extractor": 25, "controller": 25}


def mission(archive, tmp_path, sets, overrides=None, ratios=None):
    desc = ssp.read_ssp(archive, parameter_set=sets, extract_dir=tmp_path / ("x" + "_".join(sets)))
    params = params_from_description(desc)
    for key, value in (overrides or {}).items():
        comp, name = key.split(".")
        params[comp][name] = value
    v, c = params["vehicle"], params["controller"]
    goal = (c["x_goal"], c["y_goal"])
    stop = math.ceil(1.1 * math.hypot(goal[0] - v["x0"], goal[1] - v["y0"]) / c["u_ref"] / 0.02) * 0.02
    t, data, _ = run_reference(params, stop, ratios)
    near = np.flatnonzero(np.hypot(data["vehicle.x"] - goal[0], data["vehicle.y"] - goal[1]) < 10.0)
    n = int(near[0]) + 1 if near.size else len(t)          # the run ends at the goal
    s = summarize(t[:n], data["altitude_true"][:n], params["extractor"]["h_d"], data["vehicle.x"][:n],
                  data["vehicle.y"][:n], goal)
    err = data["altitude_true"][:n] - params["extractor"]["h_d"]
    k = int(np.flatnonzero(np.abs(err) < SETTLE_BAND_M)[0])
    s["sat"] = saturation_fraction(data["controller.delta_s"][k:n], VehicleParams.delta_s_max)
    assert params["extractor"]["method"] == (0 if "paper" in sets else 1)
    return s


@pytest.mark.parametrize("speed,limit", [(1, 0.5), (2, 0.5), (3, 0.75)])
@pytest.mark.parametrize("ratios", [None, CTL_2HZ], ids=["ctl50Hz", "ctl2Hz"])
def test_table3(sources_archive, tmp_path, speed, limit, ratios):
    s = mission(sources_archive, tmp_path, [f"speed{speed}"], ratios=ratios)
    grace = 1.0 if ratios is None else 1.25       # the 2 Hz controller: the same targets within +25 %
    assert s["reached_goal"] and not s["collided"]
    assert s["max_abs_altitude_error_m"] <= limit * grace       # 0.25 / 0.38 / 0.59 m (50 Hz)
    assert s["rms_altitude_error_m"] <= 0.25 * grace            # 0.15-0.19 m
    assert s["max_error_below_m"] <= 0.5 * grace                # at most 0.12 m below h_d
    assert s["sat"] <= 0.05


def test_table3_paper_set_is_the_paper_method(sources_archive, tmp_path):
    # the literal method and gains porpoise with the stern plane at its limit
    s = mission(sources_archive, tmp_path, ["paper", "speed2"])
    assert s["max_abs_altitude_error_m"] > 2.0 and s["sat"] > 0.5


@pytest.mark.parametrize("speed", [1, 2, 3])
def test_profile2d_max_error(sources_archive, tmp_path, speed):
    s = mission(sources_archive, tmp_path, ["profile2d", f"speed{speed}"])
    assert not s["collided"] and s["min_clearance_m"] > 7.0
    assert s["max_abs_altitude_error_m"] <= 3.0                 # 2.18 / 1.89 / 2.10 m


@pytest.mark.xfail(strict=True, reason="not met: 1.45-2.33 m below h_d at the 6 m step, which the forward "
                                       "beam sees only ~7 m ahead (docs/results.md)")
@pytest.mark.parametrize("speed", [2])
def test_profile2d_never_half_a_metre_too_close(sources_archive, tmp_path, speed):
    s = mission(sources_archive, tmp_path, ["profile2d", f"speed{speed}"])
    assert s["max_error_below_m"] <= 0.5


@pytest.mark.parametrize("speed", [2, 3])
def test_noise_and_dropout_ten_seeds(sources_archive, tmp_path, speed):
    rows = [mission(sources_archive, tmp_path, [f"speed{speed}"],
                    {"sounders.noise_std": 0.5, "sounders.dropout_prob": 0.5, "sounders.seed": seed})
            for seed in range(1, 11)]
    assert not any(r["collided"] for r in rows)
    assert min(r["min_clearance_m"] for r in rows) > 9.0
    assert max(r["max_abs_altitude_error_m"] for r in rows) <= 1.0     # 0.57 / 0.72 m at 2 / 3 m/s
    assert max(r["sat"] for r in rows) <= 0.05                          # 0.4 / 0.2 %
    assert max(r["max_error_below_m"] for r in rows) <= 0.5             # 0.27 / 0.36 m (3 m/s: 0.61 m before D23)
