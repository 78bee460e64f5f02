"""Terrain following in water and with sensors as they are: the Table 3 mission at
2 m/s with conical beams, 0.15 s latency, 0.5 % navigation drift and a 0.5 m/s
current at 45 deg to the track (parameter sets ``water10`` / ``water20``).

In-process reference loop on the committed SSP sources; the metrics use the
truth (``altitude_true``, the true track), the vehicle flies on its navigation.
The navigation seed is the validation axis: seed 0 was looked at while the
models were built, seeds 1-5 were not (nothing was tuned on any of them).
Targets: max |error| after settling <= 0.75 m (10 deg beams) / 1.0 m (20 deg),
never more than 0.5 m below h_d, the goal reached within 10 m, no contact.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim import ssp
from tfcosim.engines.reference_loop import params_from_description, run_reference
from tfcosim.mission.evaluate import summarize

SEEDS = (1, 2, 3, 4, 5)


def _mission(archive, tmp_path, name, seed):
    desc = ssp.read_ssp(archive, parameter_set=[name], extract_dir=tmp_path / f"x_{name}_{seed}")
    params = params_from_description(desc)
    params["vehicle"]["nav_seed"] = seed
    v, c = params["vehicle"], params["controller"]
    goal = (c["x_goal"], c["y_goal"])
    stop = math.ceil(1.1 * math.hypot(goal[0] - v["x0"], goal[1] - v["y0"]) / c["u_ref"] / 0.02) * 0.02
    t, data, _ = run_reference(params, stop)
    near = np.flatnonzero(np.hypot(data["vehicle.x"] - goal[0], data["vehicle.y"] - goal[1]) < 10.0)
    n = int(near[0]) + 1 if near.size else len(t)          # the run ends at the goal (truth)
    return summarize(t[:n], data["altitude_true"][:n], params["extractor"]["h_d"], data["vehicle.x"][:n],
                     data["vehicle.y"][:n], goal)


@pytest.mark.parametrize("name, limit", [("water10", 0.75), ("water20", 1.0)])
def test_terrain_following_holds_in_water(sources_archive, tmp_path, name, limit):
    rows = [_mission(sources_archive, tmp_path, name, seed) for seed in SEEDS]
    worst = max(r["max_abs_altitude_error_m"] for r in rows)
    below = max(r["max_error_below_m"] for r in rows)
    assert all(r["reached_goal"] and not r["collided"] for r in rows)
    assert worst <= limit, [r["max_abs_altitude_error_m"] for r in rows]
    assert below <= 0.5, [r["max_error_below_m"] for r in rows]
