"""The Monte Carlo study in water (``tfcosim study montecarlo --water``): each
run draws the beams' cone, the latency, the navigation drift and a current,
and both systems fly the same draws. On a CI-sized plan (3 + 3 missions,
seed 1, the in-process reference loop; nothing was tuned on it) the targets:
no contact, and the three sounders' median max |error| at most half the
single altimeter's (not met: measured, a strict xfail)."""
from __future__ import annotations

import math

import pytest

from tfcosim.studies.mc_plan import WATER_RANGES, WATER_SPEED_MPS, expected_length
from tfcosim.studies.mc_run import mission_parameters, stop_time
from tfcosim.studies.montecarlo import GOAL, START, aggregate, plan, run_plan


def test_water_plan_draws_in_range_and_keeps_the_dry_draws():
    wet, dry = plan(6, seed=1, water=True), plan(6, seed=1)
    for w, d in zip(wet, dry):
        for k in ("terrain", "noise_std_m", "dropout_prob", "sounder_seed", "run_id", "mode"):
            assert w[k] == d[k]                        # the water draws come after the dry ones
        assert w["speed_mps"] == WATER_SPEED_MPS
        for k, (lo, hi) in WATER_RANGES.items():
            assert lo <= w[k] <= hi
    ts = [s for s in wet if s["system"] == "three-sounder"]
    alt = [s for s in wet if s["system"] == "altimeter"]
    assert [{k: v for k, v in s.items() if k not in ("run_id", "system", "mode")} for s in ts] == \
           [{k: v for k, v in s.items() if k not in ("run_id", "system", "mode")} for s in alt]
    assert plan(3, seed=1, water=True) == [s for s in wet if s["index"] < 3]      # prefix-stable
    assert len({round(s["current_dir_deg"]) for s in ts}) == 6


def test_water_draws_reach_the_parameters_and_the_stop_time_allows_a_headwind():
    spec = plan(1, seed=1, water=True)[0]

    class Flat:
        def depth(self, x, y):
            return 100.0

    p = mission_parameters(spec, Flat())
    assert p[("sounders", "beam_width_deg")] == p[("extractor", "beam_width_deg")] == spec["beam_width_deg"]
    assert p[("vehicle", "current_speed")] == spec["current_speed"]
    assert p[("vehicle", "nav_seed")] == spec["nav_seed"] and p[("controller", "course_hold")] == 1
    dist = math.hypot(GOAL[0] - START[0], GOAL[1] - START[1])
    assert stop_time(spec, 0.02) >= 1.1 * dist / (WATER_SPEED_MPS - spec["current_speed"])
    assert expected_length(spec) == pytest.approx(dist / (WATER_SPEED_MPS - spec["current_speed"]))
    assert ("sounders", "beam_width_deg") not in mission_parameters(plan(1, seed=1)[0], Flat())


@pytest.fixture(scope="module")
def ci_plan(ssp_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("mc_water")
    specs = plan(3, seed=1, water=True, engine="reference")
    res = run_plan(out, specs, ssp_path, workers=0, quiet=True)
    return aggregate(out, specs, res["rows"], quiet=True, command="test")


def test_water_montecarlo_no_contact(ci_plan):
    ts = ci_plan["systems"]["three-sounder"]
    assert ts["ok"] == 3 and ci_plan["failed_runs"] == 0
    assert ts["contact_events"] == 0 and ts["reached_goal"] == 3


@pytest.mark.xfail(strict=True, reason="not met: on this plan the three sounders' median max |error| is "
                                       "0.72x the altimeter's (0.579 m against 0.805 m; paired median 0.62)")
def test_water_montecarlo_halves_the_altimeters_median_max_error(ci_plan):
    assert ci_plan["max_err_median_ratio"] <= 0.5
