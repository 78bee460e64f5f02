"""The rise guidance (E8, components/extractor/rises.py) against closed forms."""
import math
import random

import pytest

from components.extractor import ExtractorParams
from components.extractor.rises import RISE_CONFIRM, RISE_CURVATURE_GAIN, rise_ahead, rise_offset
from test_extractor_steps import fly_ranges

R = 1.0 / (RISE_CURVATURE_GAIN * 2.0)      # the climb arc at 2 m/s
GAM = math.radians(30.0)
T30 = math.tan(GAM)
NOISE = 2.0 * math.sqrt(2.0) * 0.5         # a difference of two hits at outlier_sigma 0.5 m


def _wall_points(wall, height, n_face=5, upper=100.0, n_top=4):
    """Hits ``(s, Z, T)`` of a level seabed at ``upper`` 1 m apart up to ``wall``, then of the
    forward beam sweeping up its vertical face (one ping each, 0.577 m shallower each ping, as
    at 2 m/s and 30 deg), then of the top ``height`` higher beyond."""
    pts = [(float(s), upper, -30.0 + s) for s in range(-1, int(wall))]
    pts += [(wall, upper - k * 0.577, 0.5 * k) for k in range(n_face)]
    pts += [(wall + 1.0 + k, upper - height, 10.0 + 0.5 * k) for k in range(n_top)]
    return sorted(pts)


def test_offset_closed_form():
    """c* = max(H / 2, H - allowance) at the wall; an arc of R from level, then the 30 deg line."""
    c, slope = rise_offset(3.0, 0.0, 0.75, R, GAM)             # c* = 2.25 m < R (1 - cos 30): on the arc
    x = math.sqrt(2.25 * (2.0 * R - 2.25))
    assert c == pytest.approx(2.25) and slope == pytest.approx(-x / math.sqrt(R * R - x * x))
    assert rise_offset(3.0, x, 0.75, R, GAM) == (0.0, 0.0)
    c, slope = rise_offset(3.0, x / 2, 0.75, R, GAM)           # halfway along
    assert c == pytest.approx(R - math.sqrt(R * R - x * x / 4))
    r = 5.0                                                    # a tight arc: then the line at 30 deg
    s_arc, g_arc = r * math.sin(GAM), r * (1.0 - math.cos(GAM))
    span = s_arc + (2.25 - g_arc) / T30
    c, slope = rise_offset(3.0, 0.0, 0.75, r, GAM)
    assert c == pytest.approx(2.25) and slope == pytest.approx(-T30)
    c, slope = rise_offset(3.0, span - s_arc, 0.75, r, GAM)    # where the arc meets the line
    assert c == pytest.approx(g_arc) and slope == pytest.approx(-T30)
    assert rise_offset(3.0, span, 0.75, r, GAM) == (0.0, 0.0)
    c, _ = rise_offset(1.0, 0.0, 0.75, R, GAM)                 # balanced: half the rise
    assert c == pytest.approx(0.5)


def test_wall_found_with_its_base_top_and_position():
    b, top, s_w, seen = rise_ahead(_wall_points(12.0, 3.0), NOISE, T30)
    assert (b, top, s_w, seen) == (100.0, 97.0, 12.0, True)
    # the face alone, its top not yet seen: the wall is at least as high as the highest face hit
    b, top, s_w, seen = rise_ahead(_wall_points(12.0, 3.0, n_top=0), NOISE, T30)
    assert (b, s_w, seen) == (100.0, 12.0, False) and top == pytest.approx(100.0 - 4 * 0.577)


def test_no_wall_from_spikes_small_walls_or_a_followable_slope():
    assert rise_ahead(_wall_points(12.0, 3.0, n_face=RISE_CONFIRM - 1, n_top=0), NOISE, T30) is None
    assert rise_ahead(_wall_points(12.0, 1.0, n_face=3, n_top=0), NOISE, T30) is None   # within the noise
    # hits at one place that do not climb with time (later ones deeper): no face sweeping up
    pts = [(float(s), 100.0, -30.0 + s) for s in range(-1, 12)]
    pts += [(12.0, 100.0 - 3.0 + k * 0.8, 0.5 * k) for k in range(5)]
    assert rise_ahead(sorted(pts), NOISE, T30) is None
    # a climbing set of hits at one place, but of pings seconds apart: no ray sweeping up a face
    pts = [(float(s), 100.0, -30.0 + s) for s in range(-1, 12)]
    pts += [(12.0, 100.0 - k * 1.5, 3.0 * k) for k in range(4)]
    assert rise_ahead(sorted(pts), NOISE, T30) is None
    assert rise_ahead(sorted(pts), NOISE, T30, gap=3.0) is not None
    # a plane rising at 25 deg, one forward hit a metre ahead per ping: followable, no wall
    pts = [(float(s), 100.0 - math.tan(math.radians(25.0)) * s, 0.5 * s) for s in range(-1, 30)]
    assert rise_ahead(sorted(pts), NOISE, T30) is None


def test_off_by_default_and_bad_values():
    assert ExtractorParams().rise_guidance == 0
    for kw in ({"rise_guidance": 2}, {"rise_allowance": -0.1}, {"rise_allowance": 10.0},
               {"rise_allowance": float("nan")}):
        with pytest.raises(ValueError):
            ExtractorParams(**kw)


# --- the extractor before a rise: ranges ray-cast on a two-level seabed
UPPER, EDGE, ZV = 100.0, 60.0, 90.0
ALPHA = [math.radians(a) for a in (30.0, 90.0, 150.0)]
MISSION = dict(method=1, preview=1, preview_climb_deg=30.0, outlier_gate=3.0, pitchover=1, curvature_lead=0.5,
               drop_guidance=1)


def _range(x, alpha, rise):
    """Slant range of a beam at ``alpha`` (level vehicle at depth ZV at ``x``) to the seabed
    UPPER before EDGE and UPPER - rise from it (a vertical wall)."""
    dx, dz = math.cos(alpha), math.sin(alpha)
    t_top = (UPPER - rise - ZV) / dz
    if x + t_top * dx >= EDGE:
        return t_top
    t_u = (UPPER - ZV) / dz
    if dx > 0.0 and x + t_u * dx >= EDGE:             # the forward beam on the wall's face
        return (EDGE - x) / dx
    return t_u


def _fly(params, xs, rise, spikes=None):
    return fly_ranges(params, xs, lambda x, a: _range(x, a, rise), spikes)


def test_climb_before_a_wall_follows_the_closed_form():
    """Before a 3 m wall the command is UPPER - h_d - fit_margin - c(s_e) (E8), s_e the true
    distance to the face (its hits lie on it), wherever the guidance binds; it binds on more
    than a few pings before the wall and nowhere far off (the face is not yet seen)."""
    xs = [float(k) for k in range(0, int(EDGE))]
    p = ExtractorParams(rise_guidance=1, **MISSION)
    off = _fly(ExtractorParams(**MISSION), xs, 3.0)
    on = _fly(p, xs, 3.0)
    binds = 0
    for x, a, b in zip(xs, on, off):
        if EDGE - x > 20.0:
            assert a == b
        if a != b:
            binds += 1
            c_top = rise_offset(3.0, EDGE - x, p.rise_allowance, R, GAM)
            h_lo = min(3.0, UPPER - ZV - (EDGE - x + 1.0) * T30)      # the face seen up to the last ping
            c_min = rise_offset(h_lo, EDGE - x, p.rise_allowance, R, GAM)
            z = UPPER - p.h_d - p.fit_margin
            assert z - c_top[0] - 1e-9 <= a[0] <= z - c_min[0] + 1e-9
    assert binds >= 5


def test_flat_seabed_and_spikes_leave_the_command_unchanged():
    """Level seabed, with multipath spikes (5 % per ping and beam, +-10 m): no wall, the
    command is the estimator's, bit for bit."""
    xs = [float(k) for k in range(0, 60)]
    for seed in (7, 8, 9):
        off = _fly(ExtractorParams(**MISSION), xs, 0.0, spikes=random.Random(seed))
        on = _fly(ExtractorParams(rise_guidance=1, **MISSION), xs, 0.0, spikes=random.Random(seed))
        assert on == off
