"""The worker time per mission of a Monte Carlo study
(:mod:`tfcosim.studies.mc_timing`): the arithmetic on hand-made stamps,
worked out by hand below; no clock of the machine is asserted."""
from __future__ import annotations

import os

import pytest

from tfcosim.studies.mc_timing import overhead_ratio, stamped, timing_line, worker_time


def _st(worker, t0, t1, c0, c1):
    return {"worker": worker, "t0": t0, "t1": t1, "c0": c0, "c1": c1}


#: worker A: three missions, 0.1 s between them; worker B: one mission
STAMPS = [_st("h:1", 10.0, 11.0, 5.0, 5.8), _st("h:1", 11.1, 12.1, 5.85, 6.6), _st("h:1", 12.2, 13.0, 6.7, 7.3),
          _st("h:2", 10.5, 12.5, 1.0, 2.5)]
WARMUPS = [_st("h:1", 8.0, 9.5, 3.0, 4.2), _st("h:2", 8.2, 10.4, 0.0, 1.0)]


def test_worker_time_per_mission_of_hand_made_stamps():
    r = worker_time(STAMPS, WARMUPS)
    assert r["missions"] == 4 and r["workers"] == 2
    # spans: A 13.0 - 10.0 = 3.0, B 2.0; CPU: A 7.3 - 5.0 = 2.3, B 1.5
    assert r["wall_per_mission_s"] == pytest.approx((3.0 + 2.0) / 4)
    assert r["cpu_per_mission_s"] == pytest.approx((2.3 + 1.5) / 4)
    # the calls: A 1.0 + 1.0 + 0.8, B 2.0; CPU A 0.8 + 0.75 + 0.6, B 1.5
    assert r["in_missions_wall_s"] == pytest.approx(4.8 / 4)
    assert r["in_missions_cpu_s"] == pytest.approx(3.65 / 4)
    assert r["between_missions_s"] == pytest.approx(0.2)          # A's two gaps of 0.1 s, B none
    assert r["in_missions_thread_cpu_s"] is None                  # the stamps have no thread CPU
    threaded = [dict(s, thread_cpu_s=0.5) for s in STAMPS]
    assert worker_time(threaded)["in_missions_thread_cpu_s"] == pytest.approx(0.5)
    assert r["warmup_wall_s"] == {"max": pytest.approx(2.2), "sum": pytest.approx(3.7)}
    assert r["warmup_cpu_s"] == {"max": pytest.approx(1.2), "sum": pytest.approx(2.2)}
    a = r["per_worker"]["h:1"]
    assert a["missions"] == 3 and a["span_s"] == pytest.approx(3.0) and a["warmup_s"] == pytest.approx(1.5)
    assert "warmup_s" not in worker_time(STAMPS)["per_worker"]["h:2"]
    # against one in-process mission of 1.0 s wall, 0.76 s CPU: 1.25 and 1.25
    ratio = overhead_ratio(r, 1.0, 0.76)
    assert ratio == {"wall": pytest.approx(1.25), "cpu": pytest.approx(1.25)}
    with pytest.raises(ValueError):
        overhead_ratio(r, 0.0, 1.0)


def test_worker_time_needs_a_stamp_and_the_line_states_the_figures():
    assert worker_time([]) is None and timing_line(None) == ""
    line = timing_line(worker_time(STAMPS, WARMUPS))
    assert "1.250 s wall, 0.950 s CPU (4 missions on 2 worker(s)" in line
    assert "1.200 s wall, 0.912 s CPU" in line and "2.20 s wall at most per worker" in line
    assert "warm-up" not in timing_line(worker_time(STAMPS))


def test_stamped_returns_the_result_and_this_process_s_clocks():
    out, st = stamped(lambda a, b=0: a + b, 2, b=3)
    assert out == 5
    assert st["worker"].rsplit(":", 1)[1] == str(os.getpid())
    assert st["t1"] >= st["t0"] and st["c1"] >= st["c0"] and st["thread_cpu_s"] >= 0
