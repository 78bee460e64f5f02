"""Evaluation helpers shared by the run summary and the studies."""
import math

import numpy as np

from tfcosim.evaluate import onsets, saturation_fraction, summarize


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
