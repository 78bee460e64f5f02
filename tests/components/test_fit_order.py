"""The seabed fit's order (E1): with fewer than ``MIN_POINTS_CURVED`` points
(too few residuals to check a curved fit) that cannot tell the curvature from
the slope (variance inflation of the slope above ``VIF_MAX``) the fit is a
line; otherwise the curvature is fitted.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim_physics.extractor import ExtractorParams
from tfcosim_physics.extractor.estimator import MIN_POINTS_CURVED, VIF_MAX
from tfcosim_physics.extractor.fit import SeabedEstimator

DEG = math.pi / 180.0


def _fit(points, x):
    """The estimator's fit at (x, 0) heading north over vertical hits ``(X, Z)``
    of one ping (equal weights: same age, no geometry weight, on the track)."""
    est = SeabedEstimator(ExtractorParams(method=1, fit_geometry_weight=0))
    est.gate([(1, X, 0.0, Z, 90.0 * DEG) for X, Z in points], 1.0)
    return est.update_fit(x, 0.0, 0.0, 1.0)


def test_three_first_hits_with_one_long_range_give_the_line_not_a_bent_fit():
    # flat seabed at 100 m; the middle beam's first range 1.4 m (2.8 sigma) long, its
    # next one and a forward hit right: the quadratic through the three points has a
    # slope of -0.9 at the vehicle (42 deg on a flat seabed); the fit is the line
    # through them (least squares, numpy)
    pts = [(0.0, 101.4), (1.5, 100.0), (16.5, 100.0)]
    fit = _fit(pts, 1.5)
    s = np.array([X - 1.5 for X, _ in pts])
    z = np.array([Z for _, Z in pts])
    slope, depth = np.polyfit(s, z, 1)
    assert abs(np.polyfit(s, z, 2)[1]) > 0.8                      # what a curved fit would feed forward
    assert fit.a1 == pytest.approx(slope, abs=1e-4)
    assert fit.a0 == pytest.approx(depth, abs=1e-3)
    assert abs(fit.a2) < 1e-6


def _vif(s):
    """Variance inflation of the slope at s = 0 by the curvature (equal weights, numpy)."""
    B = np.column_stack([np.ones_like(s), s, s * s])
    return np.linalg.inv(B.T @ B)[1, 1] / np.linalg.inv(B[:, :2].T @ B[:, :2])[1, 1]


@pytest.mark.parametrize("s,line", [
    (np.linspace(-12.0, 12.0, 4), False),        # few points, spread around the vehicle: curved
    (np.array([-1.5, 0.0, 1.5, 15.0]), True),    # few, three of them close together: a line
    (np.array([-1.5, 0.0, 1.5, 3.0, 15.0]), False),   # MIN_POINTS_CURVED of them: curved
])
def test_the_fit_is_a_line_only_with_few_points_that_cannot_tell_curvature_from_slope(s, line):
    # points of the parabola z = 100 + 0.01 s^2: the line is the least-squares line
    # through them (numpy), the curved fit the parabola (within the ridge term's hold
    # of a2, up to a fifth on the clustered design)
    z = 100.0 + 0.01 * s * s
    fit = _fit(list(zip(s, z)), 0.0)
    assert bool(len(s) < MIN_POINTS_CURVED and _vif(s) > VIF_MAX) is line
    if line:
        slope, depth = np.polyfit(s, z, 1)
        assert fit.a2 == pytest.approx(0.0, abs=1e-7)
        assert fit.a1 == pytest.approx(slope, abs=1e-6) and fit.a0 == pytest.approx(depth, abs=1e-4)
    else:
        assert fit.a2 == pytest.approx(0.01, rel=0.25)
        assert fit.a0 == pytest.approx(100.0, abs=0.05)
