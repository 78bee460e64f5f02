"""The drop guidance (E7, components/extractor/steps.py) against closed forms."""
import math

import pytest

from components.extractor import ExtractorParams, TerrainExtractor
from components.extractor.steps import DROP_CONFIRM, drop_ahead, drop_offset

R = 1.0 / (0.015 * 2.0)          # the dive arc at 2 m/s (pitchover_curvature_gain 0.015)
GAM = math.radians(30.0)
T30 = math.tan(math.radians(30.0))


def _step_points(edge, height, upper=100.0, first_deep=None, n_deep=4):
    """Hits of a level seabed at ``upper`` up to ``edge`` (1 m apart from 1 m behind) and of
    the forward beam (30 deg) on the lower level beyond, 1 m apart from ``first_deep``."""
    pts = [(float(s), upper, 1e3 if s <= 0 else T30) for s in range(-1, int(edge) + 1)]
    first = edge + height / T30 if first_deep is None else first_deep
    pts += [(first + k, upper + height, T30) for k in range(n_deep)]
    return pts


def test_offset_closed_form():
    """delta = d* (1 + cos(pi s_e / S)) / 2 over S = pi sqrt(d* R / 2), d* = min(allowance, H / 2)."""
    d, rate = drop_offset(3.0, 0.0, 0.9, R)
    assert d == pytest.approx(0.9) and rate == pytest.approx(0.0, abs=1e-12)
    d, _ = drop_offset(1.2, 0.0, 0.9, R)                    # balanced: half the drop
    assert d == pytest.approx(0.6)
    span = math.pi * math.sqrt(0.45 * R)
    assert drop_offset(3.0, span, 0.9, R) == (0.0, 0.0)
    d, rate = drop_offset(3.0, span / 2, 0.9, R)
    assert d == pytest.approx(0.45) and rate == pytest.approx(0.45 * math.pi / span)
    # nowhere curved more than 1/R: second derivative of delta at the ends, d* pi^2 / (2 S^2)
    h = 1e-3
    curv = (drop_offset(3.0, 2 * h, 0.9, R)[0] - 2 * drop_offset(3.0, h, 0.9, R)[0] + 0.9) / h ** 2
    assert abs(curv) == pytest.approx(1.0 / R, rel=1e-3)


def test_step_found_with_its_height_and_edge():
    """A 3 m drop 6 m ahead seen by the 30 deg beam: H = 3 m, the nearest edge where the first
    deep hit's ray came down to the upper level, s_first - H / tan 30 = 6 m."""
    pts = _step_points(6.0, 3.0)
    b, height, edge = drop_ahead(pts, len(pts), 0.0, 1.0, R, GAM)
    assert (b, height) == (100.0, 3.0)
    assert edge == pytest.approx(6.0, abs=1e-9)


def test_no_drop_far_ahead_nor_from_one_spike_nor_on_a_followable_slope():
    pts = _step_points(20.0, 3.0)                           # the dive reaches 3 m in 20 m
    assert drop_ahead(pts, len(pts), 0.0, 1.0, R, GAM) is None
    pts = _step_points(6.0, 3.0, n_deep=DROP_CONFIRM - 1)   # fewer deep hits than DROP_CONFIRM
    assert drop_ahead(pts, len(pts), 0.0, 1.0, R, GAM) is None
    slope = 0.2                                             # a plane sloping down, the fit along it
    pts = [(float(s), 100.0 + slope * s, T30) for s in range(-1, 25)]
    assert drop_ahead(pts, len(pts), slope, 1.0, R, GAM) is None


def test_off_by_default_and_bad_values():
    assert ExtractorParams().drop_guidance == 0
    for kw in ({"drop_guidance": 2}, {"drop_allowance": -0.1}, {"drop_allowance": 10.0}):
        with pytest.raises(ValueError):
            ExtractorParams(**kw)


def test_flat_seabed_command_unchanged():
    """On a level seabed nothing is deep: the command is the estimator's, bit for bit."""
    base = dict(method=1, preview=1, outlier_gate=3.0, pitchover=1)
    off, on = TerrainExtractor(ExtractorParams(**base)), TerrainExtractor(ExtractorParams(drop_guidance=1, **base))
    h = 10.0
    d = (h / math.sin(math.radians(30.0)), h, h / math.sin(math.radians(30.0)))
    for k in range(40):
        a = off.update(*d, True, True, True, 90.0, 0.0, 2.0, dt=0.5, x=k * 1.0)
        b = on.update(*d, True, True, True, 90.0, 0.0, 2.0, dt=0.5, x=k * 1.0)
        assert (a.z_d, a.z_d_rate) == (b.z_d, b.z_d_rate)
