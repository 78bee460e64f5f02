"""The adaptive window (E1w) keeps the fit's order rule (D24) and is exact
where (E1) models the seabed exactly: in every one of its nested windows a
noiseless quadratic seabed gives the quadratic, and a window with fewer than
MIN_POINTS_CURVED points that cannot tell the curvature from the slope fits
the least-squares line through them (numpy, independently)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim_physics.extractor import ExtractorParams
from tfcosim_physics.extractor import window as W
from tfcosim_physics.extractor.estimator import MIN_POINTS_CURVED
from tfcosim_physics.extractor.fit import SeabedEstimator

from test_window import P_, by_numpy, choose, grid

DEG = math.pi / 180.0


def test_a_noiseless_quadratic_seabed_is_fitted_exactly_in_every_window():
    s = grid(np.random.default_rng(5), 90)
    z = 80.0 - 0.2 * s + 0.003 * s ** 2
    win, (ok, *_), _ = choose(s, z)
    assert ok
    for k, h in enumerate(W.SCALES):
        ok_k, a0, a1, a2, line, n = win.window_fit(k)
        inside = (s >= -P_.fit_behind * h) & (s <= P_.fit_ahead * h)
        assert ok_k and not line and n == inside.sum()
        # the window's own weighted least squares with the ridge terms (numpy) ...
        assert (a0, a1, a2) == pytest.approx(by_numpy(s, z, np.ones_like(s), 0 * s, h), rel=1e-9, abs=1e-12)
        # ... which is the seabed, up to what the curvature's ridge term (1e-2 of the
        # weights per (h 10 m)^2) holds back of it: under 1 % of the curvature
        assert a2 == pytest.approx(0.003, rel=0.01)
        assert a0 == pytest.approx(80.0, abs=5e-3) and a1 == pytest.approx(-0.2, abs=5e-4)


@pytest.mark.parametrize("s", [
    np.array([0.0, 1.5, 16.5]),                  # the first ping's hits: two under the vehicle, one ahead
    np.array([-1.5, 0.0, 1.5, 15.0]),            # four, three of them close together
])
def test_few_clustered_points_give_the_line_in_every_window_that_holds_them(s):
    # a flat seabed with the first range 1.4 m (2.8 sigma) long: a curved fit would bend
    # through it; each window holding these points fits the least-squares line
    z = np.full(len(s), 100.0)
    z[0] += 1.4
    win, (ok, b0, b1, b2, b3), M = choose(s, z)
    assert ok
    assert len(s) < MIN_POINTS_CURVED
    slope, depth = np.polyfit(s, z, 1)
    for k, h in enumerate(W.SCALES):
        inside = (s >= -P_.fit_behind * h) & (s <= P_.fit_ahead * h)
        ok_k, a0, a1, a2, line, n = win.window_fit(k)
        if inside.all():
            assert ok_k and line and n == len(s)
            assert (a0, a1) == pytest.approx((depth, slope), abs=1e-4)
            assert abs(a2) < 1e-7
    # the full window's coefficients (the fit's record, the gate's prediction) are the line
    assert (b0, b1 / 10.0) == pytest.approx((depth, slope), abs=1e-4) and abs(b2) < 1e-6
    # and so is what the command takes
    assert (win.a0, win.a1) == pytest.approx((depth, slope), abs=1e-4) and abs(win.a2) < 1e-7


def test_spread_points_keep_the_curvature_even_when_few():
    # four points spread around the vehicle tell the curvature from the slope (D24): curved
    s = np.linspace(-12.0, 12.0, 4)
    z = 100.0 + 0.01 * s * s
    win, (ok, *_), _ = choose(s, z)
    ok_k, a0, a1, a2, line, n = win.window_fit(len(W.SCALES) - 1)
    assert ok and ok_k and not line and n == 4
    assert a2 == pytest.approx(0.01, rel=0.2)


def test_the_estimator_with_the_window_keeps_the_line_rule_of_the_fixed_one():
    # the first ping's three hits of test_fit_order: with and without E1w the same line
    fits = []
    for window in (None, W.AdaptiveWindow(P_)):
        est = SeabedEstimator(ExtractorParams(method=1, fit_geometry_weight=0), window)
        est.gate([(1, X, 0.0, Z, 90.0 * DEG) for X, Z in [(0.0, 101.4), (1.5, 100.0), (16.5, 100.0)]], 1.0)
        fits.append(est.update_fit(1.5, 0.0, 0.0, 1.0))
    a, b = fits
    assert abs(a.a2) < 1e-6 and abs(b.a2) < 1e-6
    assert (b.a0, b.a1) == pytest.approx((a.a0, a.a1), abs=1e-9)

