"""The shared robust-fit helpers (components/extractor/robust.py) and the Theil-Sen line (components/extractor/memory.py)."""
import pytest

from tfcosim_physics.extractor.robust import MIN_LINE_POINTS, median
from tfcosim_physics.extractor.memory import theil_sen_line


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


def _theil_sen_by_definition(pts, slope_max):
    """The rule written out on (x, z) pairs with Python lists."""
    n = len(pts)
    slopes = [(pts[j][1] - pts[i][1]) / (pts[j][0] - pts[i][0])
              for i in range(n) for j in range(i + 1, n) if abs(pts[j][0] - pts[i][0]) > 0.2]
    b = median(slopes) if slopes else 0.0
    b = max(-slope_max, min(slope_max, b))
    return median([z - b * x for x, z in pts]), b


def test_theil_sen_line_is_the_rule_exactly_and_ignores_the_order():
    import numpy as np
    rng = np.random.default_rng(3)
    for n in (5, 6, 11, 15):
        x = rng.uniform(-12.0, 12.0, n)
        x[1] = x[0] + 0.1                                     # a pair closer than 0.2 m
        z = 80.0 + 0.2 * x + rng.normal(0.0, 0.3, n)
        pts = list(zip(x.tolist(), z.tolist()))
        want = _theil_sen_by_definition(pts, 1.0)
        assert theil_sen_line(x.tolist(), z.tolist(), 1.0) == want          # to the last bit
        k = rng.permutation(n)
        assert theil_sen_line(x[k].tolist(), z[k].tolist(), 1.0) == want
    # no pair 0.2 m apart: slope 0, intercept the median depth
    assert theil_sen_line([0.0, 0.05, 0.1, 0.15, 0.19], [1.0, 5.0, 2.0, 4.0, 3.0], 1.0) == (3.0, 0.0)


def test_theil_sen_line_equals_the_rule_with_ties_and_every_size():
    """Many point sets of 5..15 points whose coordinates repeat (equal
    slopes and residuals: the medians' ties), both parities of the counts."""
    import random
    rng = random.Random(9)
    for _ in range(400):
        n = rng.randint(MIN_LINE_POINTS, 15)
        pts = [(rng.choice([-3.0, -1.0, 0.0, 0.5, 2.0, 4.0, rng.uniform(-9, 9)]),
                rng.choice([70.0, 70.5, 71.0, rng.uniform(68, 73)])) for _ in range(n)]
        want = _theil_sen_by_definition(pts, 0.8)
        assert theil_sen_line([x for x, _ in pts], [z for _, z in pts], 0.8) == want
