"""The schedule (tfcosim/cosim/schedule.py): ratios, due patterns, time formula and
its refusals, independently of any FMU."""
from __future__ import annotations

import math

import pytest

from tfcosim.cosim.errors import MasterError
from tfcosim.cosim.schedule import BASE_STEP, Schedule, ScheduleError, step_for_rate

MISSION = {"vehicle": 0.02, "sounders": 0.5, "extractor": 0.5, "controller": 0.02}


def test_mission_ratios_and_period():
    s = Schedule.build(MISSION, system_base_step=0.02)
    assert s.ratios == {"vehicle": 1, "sounders": 25, "extractor": 25, "controller": 1}
    assert s.period == 25 and s.base_step == 0.02
    assert s.step("sounders") == 25 * 0.02
    assert s.base_step_source.startswith("system description")


def test_base_step_precedence():
    assert Schedule.build(MISSION, base_step=0.01).base_step == 0.01
    assert Schedule.build(MISSION).base_step_source == "smallest component step size"
    assert Schedule.build({"a": None}, default_step=lambda: 0.1).base_step == 0.1
    with pytest.raises(ScheduleError, match="no base step"):
        Schedule.build({"a": None})


@pytest.mark.parametrize("declared, overrides, message", [
    ({"a": 0.03}, {}, r"a: step size 0\.03 s is not an integer multiple of the base step 0\.02 s"),
    ({"a": 0.01}, {}, r"a: step size 0\.01 s is not an integer multiple"),          # ratio < 1
    ({"a": -1.0}, {}, r"a: step size -1\.0 must be a positive finite number"),
    ({"a": 0.02}, {"b": 0.02}, r"step size given for unknown component 'b'"),
    ({"a": 0.02}, {"a": float("nan")}, r"a: step size nan must be"),
])
def test_refusals_name_component_and_value(declared, overrides, message):
    with pytest.raises(ScheduleError, match=message) as e:
        Schedule.build(declared, base_step=0.02, overrides=overrides)
    assert isinstance(e.value, MasterError)            # the master's error type


def test_gs_cycle_matches_the_rule():
    s = Schedule.build({"v": 0.02, "s": 0.1, "c": 0.04}, base_step=0.02)
    cycle = s.gs_cycle()
    assert len(cycle) == s.period == math.lcm(1, 5, 2)
    for n in range(60):
        assert list(cycle[(n + 1) % s.period]) == s.gs_due(n) == [c for c, r in s.ratios.items()
                                                                   if (n + 1) % r == 0]
    assert s.gs_due(4) == ["v", "s"] and s.gs_due(1) == ["v", "c"] and s.jacobi_due(5) == ["v", "s"]


def test_time_formula_is_start_plus_n_steps():
    s = Schedule.build({"v": 0.02, "s": 0.5}, base_step=0.02)
    for n in (0, 1, 7, 28_299):
        assert s.time(n, 3.0) == 3.0 + n * 0.02        # bit for bit, not accumulated
        t, h = s.gs_window("s", n, 3.0)
        assert t == 3.0 + (n + 1 - 25) * 0.02 and h == 25 * 0.02
    ns0, dns = s.jacobi_clock(1.5)
    assert (ns0, dns) == (1_500_000_000, 20_000_000)
    assert s.transfer_period("v", "s") == 25


def test_ticks_refuses_what_the_master_refuses():
    s = Schedule.build({"v": 0.02})
    assert s.ticks(566.0) == 28_300 and s.ticks(1.0, start_time=0.5) == 25
    for bad, msg in ((float("inf"), "must be a finite number"), (0.0, "must be greater than the start time"),
                     (1.01, r"stop time 1\.01 s is not a whole number of base steps \(0\.02 s\)")):
        with pytest.raises(ScheduleError, match=msg):
            s.ticks(bad)


def test_step_for_rate():
    assert step_for_rate(None, "--control-rate") is None
    assert step_for_rate(2, "--sonar-rate") == 25 * BASE_STEP
    assert step_for_rate("50", "--control-rate") == BASE_STEP
    with pytest.raises(ScheduleError, match=r"--control-rate 3 Hz: its step 0\.333333 s is not an integer "
                                            r"multiple of the 0\.02 s base step"):
        step_for_rate(3, "--control-rate")
    with pytest.raises(ScheduleError, match=r"--sonar-rate 'x': not a number"):
        step_for_rate("x", "--sonar-rate")
    with pytest.raises(ScheduleError, match="must be a positive rate in Hz"):
        step_for_rate(-2, "--sonar-rate")
    with pytest.raises(ScheduleError, match="not an integer multiple"):
        step_for_rate(100, "--control-rate")        # faster than the base step
