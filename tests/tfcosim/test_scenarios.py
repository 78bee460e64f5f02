"""The scenario table (tfcosim.mission.scenarios) against the SSP it describes: each
scenario's start, goal, h_d, seabed and speed are what its parameter sets
give the FMUs, and the stop-time rules follow from them."""
from __future__ import annotations

import math

import pytest

from helpers import pack_sources
from tfcosim.mission import scenarios
from tfcosim import ssp


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    return pack_sources(tmp_path_factory.mktemp("scen"))


@pytest.mark.parametrize("name", scenarios.NAMES)
def test_scenario_matches_its_parameter_sets(archive, tmp_path, name):
    s = scenarios.get(name)
    desc = ssp.read_ssp(archive, list(s.parameter_sets) or None, extract_dir=tmp_path / "x")
    p = desc.parameters
    assert (float(p[("vehicle", "x0")]), float(p[("vehicle", "y0")])) == s.start_xy_m
    assert (float(p[("controller", "x_goal")]), float(p[("controller", "y_goal")])) == s.goal_xy_m
    assert scenarios.goal_of(p) == s.goal_xy_m
    assert scenarios.h_d_of(p) == float(p[("extractor", "h_d")]) == s.h_d_m
    assert str(p[("sounders", "terrain")]) == s.seabed
    assert float(p[("controller", "u_ref")]) == s.speed_mps
    # the start altitude rule: the SSP's z0 is START_ALTITUDE_M above the seabed at the start
    from tfcosim_physics.seabed import load_seabed
    depth = float(load_seabed(s.seabed).depth(*s.start_xy_m))
    assert float(p[("vehicle", "z0")]) == pytest.approx(scenarios.start_depth(depth), abs=1e-6)
    # the fixed full-mission stop time covers at least the straight line at the mission speed
    assert s.full_stop_s >= s.distance_m / s.speed_mps


def test_default_stop_time_rule():
    p = {("vehicle", "x0"): -400.0, ("vehicle", "y0"): -400.0, ("controller", "x_goal"): 400.0,
         ("controller", "y_goal"): 400.0, ("controller", "u_ref"): 2.0}
    st = scenarios.default_stop_time(p, 0.02)
    # 1.1 x 1131.37 m / 2 m/s = 622.254 s, rounded up to a whole base step
    assert st == pytest.approx(622.26, abs=1e-9)
    assert abs(st / 0.02 - round(st / 0.02)) < 1e-9
    assert scenarios.default_stop_time({}, 0.02) is None
    p[("controller", "u_ref")] = 0.0
    assert scenarios.default_stop_time(p, 0.02) is None


def test_start_depth_in_shallow_water():
    assert scenarios.start_depth(100.0) == 60.0
    assert scenarios.start_depth(50.0) == 25.0     # half the depth, not 10 m


def test_unknown_scenario_names_the_choices():
    with pytest.raises(ValueError, match=r"--scenario 'nope': choose one of table3, profile2d, baseline"):
        scenarios.get("nope")
    assert math.isclose(scenarios.get("profile2d").distance_m, 1200.0)
