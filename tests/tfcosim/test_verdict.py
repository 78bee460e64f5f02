"""The verdict on a flown mission (tfcosim/mission/verdict.py) on synthetic result
columns whose answers are known by construction."""
import numpy as np
import pytest

from tfcosim.mission.evaluate import summarize
from tfcosim.mission.verdict import (LOCK_LOSS_WARN_S, SATURATION_WARN_FRACTION, floor_breach, flown_warnings, judge,
                             longest_stretch)

DT = 0.02


def _run(alt, lock=None, delta_s=None, h_d=10.0):
    t = np.arange(len(alt)) * DT
    x, y = t * 2.0, -t
    data = {"altitude_true": np.asarray(alt, float), "vehicle.x": x, "vehicle.y": y}
    if lock is not None:
        data["extractor.bottom_lock"] = np.asarray(lock, float)
    if delta_s is not None:
        data["controller.delta_s"] = np.asarray(delta_s, float)
    summ = summarize(t, data["altitude_true"], h_d, x, y, (1e6, 0.0), bottom_lock=data.get("extractor.bottom_lock"),
                     delta_s=data.get("controller.delta_s"), delta_s_max=0.4)
    return t, data, summ


def test_floor_breach_names_the_first_and_the_lowest_sample():
    alt = np.full(1000, 10.0)
    alt[300:400] = 4.5
    alt[350] = 4.0
    alt[700] = np.nan                              # outside a grid: ignored
    t, d, _ = _run(alt)
    b = floor_breach(t, d["altitude_true"], d["vehicle.x"], d["vehicle.y"], 5.0)
    assert b["t_first"] == pytest.approx(300 * DT) and b["x_first"] == pytest.approx(300 * DT * 2.0)
    assert b["t_min"] == pytest.approx(350 * DT) and b["y_min"] == pytest.approx(-350 * DT)
    assert b["clearance_min"] == 4.0
    assert floor_breach(t, d["altitude_true"], d["vehicle.x"], d["vehicle.y"], 4.0) is None   # not below


def test_longest_stretch():
    f = np.zeros(100, bool)
    f[10:20] = True
    f[50:80] = True
    t = np.arange(100) * 0.5
    assert longest_stretch(t, f) == (15.0, 25.0)
    f[90:] = True                                  # a run to the end lasts to the last sample
    assert longest_stretch(t, f) == (15.0, 25.0)
    assert longest_stretch(t, np.zeros(100, bool))[0] == 0.0


def test_ok_run_has_no_warnings_and_stays_ok():
    alt = 10.0 + 0.1 * np.sin(np.arange(2000) * 0.01)
    t, d, s = _run(alt, lock=np.ones(2000), delta_s=np.zeros(2000))
    assert flown_warnings(t, d, s, 10.0, 5.0) == []
    assert judge("ok", "goal reached at t=40 s", t, d, s, 10.0, 5.0) == ("ok", "goal reached at t=40 s")


def test_clearance_below_the_floor_is_unsafe_with_time_and_place():
    alt = np.full(2000, 10.0)
    alt[1000:1100] = 4.14
    t, d, s = _run(alt)
    status, reason = judge("ok", "goal reached at t=40 s", t, d, s, 10.0, 5.0)
    assert status == "unsafe"
    assert "below the 5.00 m floor" in reason and "from t=20.0 s (x=40.0 m, y=-20.0 m)" in reason
    assert "lowest 4.14 m" in reason and reason.endswith("goal reached at t=40 s")
    w = flown_warnings(t, d, s, 10.0, 5.0)
    assert len(w) == 1 and "true clearance 4.14 m" in w[0] and "41% of h_d" in w[0]
    # a lower floor holds
    assert judge("ok", "", t, d, s, 10.0, 4.0)[0] == "ok"
    # other statuses are not judged
    assert judge("collided", "seabed contact", t, d, s, 10.0, 5.0) == ("collided", "seabed contact")
    assert judge("interrupted", "x", t, d, s, 10.0, 5.0) == ("interrupted", "x")


def test_never_settled_fails_a_complete_mission_and_warns_a_short_one():
    alt = np.full(3000, 40.0)                      # held its start depth: never in the band
    lock = np.zeros(3000)
    t, d, s = _run(alt, lock=lock)
    status, reason = judge("ok", "goal reached", t, d, s, 10.0, 5.0)
    assert status == "failed" and "never settled" in reason and "no bottom lock for 100% of the mission" in reason
    assert judge("ok", "", t, d, s, 10.0, 5.0, complete=False) == ("ok", "")
    w = flown_warnings(t, d, s, 10.0, 5.0)
    assert any(x.startswith(f"bottom lock lost for {t[-1]:.1f} s from t=0.0 s") for x in w)
    assert any(x.startswith("never settled") for x in w)
    assert any("asked for (--stop-time)" in x for x in flown_warnings(t, d, s, 10.0, 5.0, complete=False))


def test_lock_loss_and_saturation_warnings_have_thresholds():
    n = 5000
    lock = np.ones(n)
    k = int(round(LOCK_LOSS_WARN_S / DT))
    lock[1000:1000 + k - 1] = 0.0                  # just shorter than the threshold: no warning
    ds = np.zeros(n)
    ds[:int(SATURATION_WARN_FRACTION * n) - 10] = 0.4   # just below 5 % at the limit
    t, d, s = _run(np.full(n, 10.0), lock=lock, delta_s=ds)
    assert flown_warnings(t, d, s, 10.0, 5.0) == []
    lock[3000:3000 + k + 50] = 0.0
    ds[:int(0.2 * n)] = -0.4
    t, d, s = _run(np.full(n, 10.0), lock=lock, delta_s=ds)
    w = flown_warnings(t, d, s, 10.0, 5.0)
    assert any(x.startswith(f"bottom lock lost for {(k + 50) * DT:.1f} s from t=60.0 s") for x in w)
    assert any(x.startswith("stern plane at its limit 20% of the time after settling") for x in w)
