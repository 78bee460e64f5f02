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
    b, height, edge = drop_ahead(sorted(pts), 0.0, 1.0, R, GAM)
    assert (b, height) == (100.0, 3.0)
    assert edge == pytest.approx(6.0, abs=1e-9)


def test_far_drop_found_but_not_yet_flown():
    """A cliff is a cliff however far ahead: found 20 m ahead, it moves the command only
    within the span S = pi sqrt(d* R / 2) of its edge (11.1 m here)."""
    pts = _step_points(20.0, 3.0)
    b, height, edge = drop_ahead(sorted(pts), 0.0, 1.0, R, GAM)
    assert (b, height, edge) == (100.0, 3.0, pytest.approx(20.0))
    assert drop_offset(height, edge, 0.75, R) == (0.0, 0.0)


def test_no_drop_from_spikes_small_drops_or_a_followable_slope():
    pts = _step_points(6.0, 3.0, n_deep=DROP_CONFIRM - 1)   # fewer deep hits than DROP_CONFIRM
    assert drop_ahead(sorted(pts), 0.0, 1.0, R, GAM) is None
    pts = _step_points(6.0, 1.0)                            # within the noise allowance (1 m)
    assert drop_ahead(sorted(pts), 0.0, 1.0, R, GAM) is None
    slope = 0.2                                             # a plane sloping down, the fit along it,
    pts = [(float(s), 100.0 + slope * s, T30) for s in range(-1, 25)]
    assert drop_ahead(sorted(pts), slope, 1.0, R, GAM) is None
    pts[5] = (pts[5][0], pts[5][1] - 0.9, T30)              # with a shallow spike (the edge's seabed),
    pts[7] = (pts[7][0], pts[7][1] + 0.9, T30)              # and a deep one beyond it
    assert drop_ahead(sorted(pts), slope, 1.0, R, GAM) is None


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


def test_near_seabed_is_the_shallowest_ahead():
    """B is the shallowest hit from S_UNDER behind to the horizon: a rise beyond the drop keeps
    the command above it (the path must clear it too)."""
    pts = _step_points(6.0, 3.0) + [(30.0, 99.0, T30)]
    b, height, _ = drop_ahead(sorted(pts), 0.0, 1.0, R, GAM)
    assert (b, height) == (99.0, 3.0)


# --- the extractor over a drop: ranges ray-cast on a two-level seabed
UPPER, DROP, EDGE, ZV = 100.0, 3.0, 60.0, 90.0
ALPHA = [math.radians(a) for a in (30.0, 90.0, 150.0)]
MISSION = dict(method=1, preview=1, preview_climb_deg=30.0, outlier_gate=3.0, pitchover=1, curvature_lead=0.5)


def _range(x, alpha, drop=DROP):
    """Slant range of a beam at ``alpha`` (from the body x axis, level vehicle at depth ZV) to the
    seabed UPPER before EDGE and UPPER + drop beyond it."""
    dx, dz = math.cos(alpha), math.sin(alpha)
    t_u = (UPPER - ZV) / dz
    if x + t_u * dx < EDGE:
        return t_u
    t_l = (UPPER + drop - ZV) / dz
    if dx < 0.0 and x + t_l * dx < EDGE:            # the back beam on the riser
        return (EDGE - x) / dx
    return t_l


def _fly(params, xs, drop=DROP, spikes=None):
    return fly_ranges(params, xs, lambda x, a: _range(x, a, drop), spikes)


def fly_ranges(params, xs, range_of, spikes=None):
    """The extractor flown level at depth ZV along ``xs`` at 2 m/s, 2 Hz, with the ranges
    ``range_of(x, alpha)`` (plus the sounders' spikes, 5 % x +-10 m, drawn from ``spikes``):
    ``[(z_d, z_d_rate), ...]``."""
    ext = TerrainExtractor(params)
    out = []
    for k, x in enumerate(xs):
        d = [range_of(x, a) for a in ALPHA]
        if spikes is not None:
            d = [di + (spikes.uniform(-10, 10) if spikes.random() < 0.05 else 0.0) for di in d]
        o = ext.update(*d, True, True, True, ZV, 0.0, 2.0, dt=0.5 if k else 0.0, x=x)
        out.append((o.z_d, o.z_d_rate))
    return out


def test_descent_before_a_drop_follows_the_closed_form():
    """Before a 3 m drop the command lies d* (1 + cos(pi s_e / S)) / 2 below h_d over the upper
    level, d* = min(drop_allowance, H / 2) = 0.75 m, s_e the edge's distance as the forward
    beam's first deep hit bounds it (between the true edge and 1 m beyond, the hits 1 m apart);
    deeper only where the estimator's own command (the fit, E5) is deeper; unchanged far off."""
    xs = [float(k) for k in range(0, int(EDGE))]
    off = _fly(ExtractorParams(**MISSION), xs)
    on = _fly(ExtractorParams(drop_guidance=1, drop_allowance=0.75, **MISSION), xs)
    span = math.pi * math.sqrt(0.5 * 0.75 * R)
    h_d = ExtractorParams().h_d
    binds = []
    for x, (z_off, _), (z_on, _) in zip(xs, off, on):
        s_true = EDGE - x
        if s_true > span + 1.0:
            assert z_on == z_off
            continue
        lo = UPPER - h_d + drop_offset(DROP, s_true + 1.0, 0.75, R)[0]
        hi = UPPER - h_d + drop_offset(DROP, s_true, 0.75, R)[0]
        assert z_on >= min(lo, z_off) - 1e-9 and z_on <= max(hi, z_off) + 1e-9
        if z_on > z_off:
            binds.append(z_on - (UPPER - h_d))
    assert len(binds) >= 5


def test_two_metre_drop_bounded_and_spikes_do_not_trigger():
    """A 2 m drop: within the closed form of d* = min(0.75, H / 2) = 0.75 m where it binds; a drop
    the dive reaches within the noise allowance does not bind at all (1 m: H - g(e) <= 1 m).
    Multipath spikes (5 % per ping and beam, +-10 m) on the upper level alone: the command is
    the estimator's, bit for bit."""
    import random
    xs = [float(k) for k in range(0, int(EDGE))]
    off = _fly(ExtractorParams(**MISSION), xs, drop=2.0)
    on = _fly(ExtractorParams(drop_guidance=1, drop_allowance=0.75, **MISSION), xs, drop=2.0)
    h_d = ExtractorParams().h_d
    for x, a, b in zip(xs, on, off):                 # within the closed form of d* = 0.6 m
        hi = UPPER - h_d + drop_offset(2.0, EDGE - x, 0.75, R)[0]
        assert a[0] <= max(hi, b[0]) + 1e-9
    assert any(a[0] > b[0] for a, b in zip(on, off))
    assert _fly(ExtractorParams(drop_guidance=1, **MISSION), xs, drop=1.0) == _fly(ExtractorParams(**MISSION), xs, drop=1.0)
    xs = [float(k) for k in range(0, 40)]
    off = _fly(ExtractorParams(**MISSION), xs, drop=0.0, spikes=random.Random(7))
    on = _fly(ExtractorParams(drop_guidance=1, **MISSION), xs, drop=0.0, spikes=random.Random(7))
    assert on == off


def test_store_keeps_the_returns_that_confirmed_a_change():
    """A deeper seabed is accepted once its returns repeat: the rejected returns of the same beam
    that agree with the accepted one (within 2 sigma) are kept with it; a spike between is not."""
    from components.extractor.steps import DropAhead
    drop = DropAhead(ExtractorParams())
    hit = lambda x, z: (0, x, 0.0, z, math.radians(30.0))
    drop.store([hit(10.0, 103.0)], [], 0.0)           # rejected (the gate wants confirmation)
    drop.store([hit(11.0, 109.0)], [], 0.5)           # rejected: a spike
    drop.store([hit(12.0, 103.2)], [], 1.0)           # rejected
    drop.store([hit(13.0, 103.1)], [0], 1.5)          # accepted: the two that agree are kept too
    assert drop._n == 3
    assert sorted(drop._Z[:3]) == [103.0, 103.1, 103.2]
