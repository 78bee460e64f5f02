"""Evaluation helpers shared by the run summary and the studies."""
import math

import numpy as np

from tfcosim.mission.evaluate import onsets, saturation_fraction, summarize, summarize_columns


def test_onsets_counts_rising_edges_and_a_true_start():
    assert onsets([False, True, True, False, True]) == 2
    assert onsets([True, False, True]) == 2
    assert onsets([]) == 0 and onsets([False, False]) == 0


def test_saturation_fraction():
    lim = 0.4
    assert saturation_fraction([0.4, -0.4, 0.1, 0.39999999999], lim) == 0.75
    assert math.isnan(saturation_fraction([], lim))


def test_summary_errors_start_at_the_first_sample_within_a_quarter_metre():
    t = np.arange(7) * 1.0
    # |error| 30, 10, 0.5 (outside the 0.25 m band), 0.2 (settles at t = 3), 2, -1, 0
    alt = np.array([40.0, 20.0, 10.5, 10.2, 12.0, 9.0, 10.0])
    s = summarize(t, alt, 10.0, np.zeros(7), np.zeros(7), (100.0, 0.0))
    assert s["settle_time_s"] == 3.0
    assert s["max_abs_altitude_error_m"] == 2.0
    assert s["max_error_above_m"] == 2.0 and s["max_error_below_m"] == 1.0
    assert math.isclose(s["rms_altitude_error_m"], math.sqrt((0.04 + 4 + 1 + 0) / 4))
    assert s["min_clearance_m"] == 9.0 and not s["collided"] and not s["reached_goal"]


def _mission(n=400, dt=0.02):
    """A descent from 13 m onto h_d = 10 m, a dip to 0.3 m (a contact) and
    back, delta_s saturating twice, bottom lock lost twice."""
    t = np.arange(n) * dt
    alt = 10.0 + 3.0 * np.exp(-t / 0.5)
    alt[200:210] = 0.3
    ds = np.where(np.arange(n) % 50 < 25, 0.1, -0.1)
    ds[100:110] = 0.4363323129985824          # 25 deg, the limit
    lock = np.ones(n)
    lock[[0, 1, 300, 301, 302]] = 0.0
    theta = np.full(n, 0.05)
    return t, alt, ds, lock, theta


def test_one_function_gives_every_metric_from_its_definition():
    t, alt, ds, lock, theta = _mission()
    x = np.linspace(0.0, 399.0, len(t))
    s = summarize(t, alt, 10.0, x, np.zeros_like(x), (395.0, 0.0), delta_s=ds, delta_s_max=0.4363323129985824,
                  theta=theta, bottom_lock=lock, windows={"dip": (190.0, 215.0)})
    k = int(np.flatnonzero(np.abs(alt - 10.0) < 0.25)[0])
    assert s["settle_time_s"] == t[k]
    assert s["max_abs_altitude_error_m"] == s["max_error_below_m"] == 9.7
    assert s["collided"] and s["contact_events"] == 1 and s["first_contact_time_s"] == t[200]
    assert s["min_clearance_m"] == 0.3 and s["reached_goal"]
    assert s["lost_bottom_lock_events"] == 2 and s["lost_bottom_lock_fraction"] == 5 / len(t)
    assert s["stern_plane_saturation_fraction"] == 10 / len(t)                 # the whole run
    after = ds[k:]
    lim = 0.4363323129985824
    assert s["stern_plane_saturation_fraction_settled"] == np.mean(np.abs(after) >= lim * (1 - 1e-9))
    flips = np.count_nonzero(np.sign(after[1:]) != np.sign(after[:-1]))
    assert math.isclose(s["stern_plane_sign_flips_per_s"], flips / (t[-1] - t[k]))
    assert math.isclose(s["pitch_rms_deg"], math.degrees(0.05))
    assert math.isclose(s["pitch_max_abs_deg"], math.degrees(0.05))
    # the window: samples with 190 <= x <= 215 after settling hold the dip
    m = (x >= 190.0) & (x <= 215.0)
    assert s["dip_min_clearance_m"] == 0.3 and s["dip_max_abs_altitude_error_m"] == 9.7
    assert s["dip_stern_plane_saturation_fraction"] == 0.0 and m.sum() > 10
    # plain JSON values: no numpy scalars reach summary.json or a table
    assert all(v is None or type(v) in (bool, int, float) for v in s.values()), \
        {k: type(v) for k, v in s.items() if v is not None and type(v) not in (bool, int, float)}


def test_rows_outside_a_grid_are_left_out_and_counted():
    t, alt, ds, lock, theta = _mission()
    alt = alt.copy()
    alt[-20:] = np.nan                                  # left the grid at the end
    x = np.linspace(0.0, 399.0, len(t))
    s = summarize(t, alt, 10.0, x, np.zeros_like(x), (395.0, 0.0))
    assert s["rows_outside_terrain"] == 20
    assert s["sim_time_s"] == t[-21] - t[0] and s["final_goal_distance_m"] == 395.0 - x[-21]
    assert not s["reached_goal"] and s["max_abs_altitude_error_m"] == 9.7


def test_a_run_without_rows_has_no_numbers():
    s = summarize_columns(np.zeros(0), {}, 10.0, (1.0, 1.0))
    assert s["sim_time_s"] == 0.0 and s["settle_time_s"] is None and s["min_clearance_m"] is None
    assert not s["collided"] and s["contact_events"] == 0 and not s["reached_goal"]
