"""The shared robust-fit helpers (components/robust.py)."""
import pytest

from components.robust import MIN_LINE_POINTS, median, theil_sen_line


def test_median_odd_and_even():
    assert median([3.0, 1.0, 2.0]) == 2.0 and median([4.0, 1.0, 3.0, 2.0]) == 2.5


def test_theil_sen_line_ignores_a_quarter_of_outliers():
    pts = [(float(x), 100.0 + 0.1 * x) for x in range(-6, 6)]
    pts[2] = (pts[2][0], pts[2][1] + 8.0)          # three gross outliers of 12
    pts[7] = (pts[7][0], pts[7][1] - 9.0)
    pts[10] = (pts[10][0], pts[10][1] + 5.0)
    z0, b = theil_sen_line([x for x, _ in pts], [z for _, z in pts], slope_max=1.0)
    assert b == pytest.approx(0.1, abs=1e-12) and z0 == pytest.approx(100.0, abs=1e-12)


def test_theil_sen_line_clips_the_slope_and_needs_enough_points():
    x = [float(k) for k in range(8)]
    z = [3.0 * k for k in x]
    assert theil_sen_line(x, z, slope_max=1.0)[1] == 1.0
    assert theil_sen_line(x[:MIN_LINE_POINTS - 1], z[:MIN_LINE_POINTS - 1], slope_max=1.0) is None
