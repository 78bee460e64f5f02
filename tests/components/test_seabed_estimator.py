"""The extractor's seabed estimator (``method = 1``, components/extractor/estimator.py,
its code components/extractor/fit.py; here the Python source, the compiled copy
against it in test_compiled.py).

The pings come from the SounderArray's ray cast over seabeds whose depth
and slope are known in closed form, so the fit, the command and the climb
envelope are checked against analytic values, on straight and on turning
tracks.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
from tfcosim_physics.seabed import PlaneSeabed, Seabed
from tfcosim_physics.extractor.estimator import CAPACITY
from tfcosim_physics.sounders import SounderArray, SounderParams

H_D = 10.0
#: the mission's extractor values (ssp/generate.py)
EST = dict(method=1, outlier_gate=3.0, h_d=H_D, preview=1, preview_climb_deg=30.0, preview_horizon=40.0,
           preview_curvature_gain=0.015, fit_margin=0.15)
DT = 0.5


class ParabolicSeabed(Seabed):
    """``depth = d0 + a (x - x0)^2`` (north x): constant curvature along north."""

    def __init__(self, d0=100.0, a=0.004, x0=0.0):
        self.name = "parabola"
        self.d0, self.a, self.x0 = d0, a, x0
        self.max_slope = 1.0          # |x - x0| <= 125 m on the tracks here
        self.max_curvature = 2 * a

    def depth_and_gradient(self, x, y):
        return self.d0 + self.a * (x - self.x0) ** 2, 2 * self.a * (x - self.x0), 0.0


class StepSeabed(Seabed):
    """Flat at ``d0``, rising by ``rise`` over a tanh step (half-width ``w``) at north ``x_step``."""

    def __init__(self, d0=100.0, rise=6.0, x_step=0.0, w=1.0):
        self.name = "step"
        self.d0, self.rise, self.x_step, self.w = d0, rise, x_step, w
        self.max_slope = rise / (2 * w)
        self.max_curvature = rise / w ** 2

    def depth_and_gradient(self, x, y):
        t = math.tanh((x - self.x_step) / self.w)
        return self.d0 - 0.5 * self.rise * (1 + t), -0.5 * self.rise * (1 - t * t) / self.w, 0.0


def fly(seabed, poses, params=None, sounder=None, drop=(), drop_beams=()):
    """Ping at each pose ``(x, y, z, theta, psi)`` every DT; ``drop`` = ping
    indices without any return, ``drop_beams`` = beams (0, 1, 2) that never
    return. Returns the outputs and the extractor."""
    ext = TerrainExtractor(ExtractorParams(**(params or EST)))
    snd = SounderArray(sounder or SounderParams(), seabed)
    outs = []
    for k, (x, y, z, th, psi) in enumerate(poses):
        r = snd.measure(x, y, z, th, psi)
        v = (False, False, False) if k in drop else (r.valid1, r.valid2, r.valid3)
        v = tuple(ok and i not in drop_beams for i, ok in enumerate(v))
        outs.append(ext.update(r.d1, r.d2, r.d3, *v, z, th, 2.0, dt=DT if k else 0.0, x=x, y=y, psi=psi))
    return outs, ext


def straight(n, psi=0.0, z=90.0, u=2.0, x0=-100.0, y0=0.0, theta=0.0):
    return [(x0 + u * DT * k * math.cos(psi), y0 + u * DT * k * math.sin(psi), z, theta, psi) for k in range(n)]


def circle(n, radius=60.0, z=90.0, u=2.0):
    """Turning track: a circle around the origin, heading tangent (clockwise from north)."""
    out = []
    for k in range(n):
        a = u * DT * k / radius
        x, y = radius * math.cos(a), radius * math.sin(a)
        out.append((x, y, z, 0.0, a + math.pi / 2))
    return out


@pytest.mark.parametrize("psi", [0.0, 0.7, -2.0])
@pytest.mark.parametrize("theta", [0.0, 0.12])
def test_plane_depth_and_slope_under_the_vehicle(psi, theta):
    sb = PlaneSeabed(100.0, 0.08, -0.05)
    outs, _ = fly(sb, straight(40, psi=psi, theta=theta))
    for (x, y, z, th, ps), o in list(zip(straight(40, psi=psi, theta=theta), outs))[10:]:
        assert o.bottom_lock
        assert o.z_seabed == pytest.approx(sb.depth(x, y), abs=1e-6)
        assert o.h == pytest.approx(sb.depth(x, y) - z, abs=1e-6)
        # along-track elevation slope (uphill +) = -d(depth)/ds along the heading
        k = -(sb.slope_x * math.cos(ps) + sb.slope_y * math.sin(ps))
        assert o.seabed_slope == pytest.approx(k, abs=1e-6)
        assert o.z_d == pytest.approx(sb.depth(x, y) - H_D - EST.get("fit_margin", 0.15), abs=1e-6)
        assert o.z_d_rate == pytest.approx(-2.0 * math.cos(th) * k, abs=1e-6)


def test_curvature_along_track():
    sb = ParabolicSeabed(a=0.004)
    poses = straight(60, x0=-40.0)
    outs, _ = fly(sb, poses)
    for (x, y, z, _, _), o in list(zip(poses, outs))[15:]:
        # the ridge term holds a2 slightly: curvature within 5 %, depth within 1 cm
        assert o.seabed_curvature == pytest.approx(-2 * sb.a, rel=0.05)
        assert o.z_seabed == pytest.approx(sb.depth(x, y), abs=0.01)
        assert o.seabed_slope == pytest.approx(-2 * sb.a * (x - sb.x0), abs=2e-3)


def test_turning_track_on_a_plane():
    # a circle of 60 m radius: old hits lie off the current heading, the fit
    # uses the across-track term and the weights, not a 1-D along-track line
    sb = PlaneSeabed(100.0, 0.1, 0.06)
    poses = circle(150)
    outs, _ = fly(sb, poses)
    err = [abs(o.z_seabed - sb.depth(x, y)) for (x, y, *_), o in zip(poses[20:], outs[20:])]
    assert max(err) < 0.02
    slope = [abs(o.seabed_slope + sb.slope_x * math.cos(p) + sb.slope_y * math.sin(p))
             for (_, _, _, _, p), o in zip(poses[20:], outs[20:])]
    assert max(slope) < 0.01


def test_a_spike_is_rejected_and_does_not_move_the_fit():
    sb = PlaneSeabed(100.0, 0.05, 0.0)
    poses = straight(40)
    clean, _ = fly(sb, poses)
    spiky, ext = fly(sb, poses, sounder=SounderParams(spike_prob=0.15, spike_range=10.0, seed=4))
    assert ext._est.rejected_outliers > 0
    # spikes within the gate (2.5 m) enter the fit with a Huber weight of at most
    # 0.75 m / (residual x g), among ~30 points once the first pings are in:
    # each moves the fit by a few cm; among the first dozen points (a slanted
    # beam's point counts up to 4x, E2) by up to a third of a metre
    # (the first lock waits for ACQUIRE_POINTS points: three pings of three beams)
    assert [o.bottom_lock for o in spiky[:4]] == [False, False, False, True] and all(o.bottom_lock for o in spiky[3:])
    err = [abs(o.z_seabed - sb.depth(x, y)) if o.bottom_lock else 0.0 for (x, y, *_), o in zip(poses, spiky)]
    assert max(err[6:]) < 0.15 and max(err) < 0.35
    # a spike closer than the fit may lift the command through the climb envelope
    # (the safe side); none makes it deeper than the clean run's by more than that
    assert max(b.z_d - a.z_d for a, b in zip(clean, spiky) if a.bottom_lock and b.bottom_lock) < 0.25


def test_pings_without_returns_are_bridged_then_lost():
    sb = PlaneSeabed(100.0, 0.05, 0.0)
    p = dict(EST, fit_bridge=3.0)
    poses = straight(40)
    outs, _ = fly(sb, poses, params=p, drop=set(range(20, 40)))
    # bridged while the youngest stored point is at most fit_bridge (3 s = 6 pings) old
    for k in range(20, 26):
        x, y, z, *_ = poses[k]
        assert outs[k].bottom_lock and outs[k].z_seabed == pytest.approx(sb.depth(x, y), abs=1e-6)
    assert not any(o.bottom_lock for o in outs[27:])
    # then the lost-lock climb (D10) from the last bridged command
    assert outs[30].z_d == pytest.approx(outs[29].z_d - ExtractorParams().lost_climb_rate * DT, abs=1e-12)


def test_climb_envelope_starts_before_a_step():
    # level flight at 10 m towards a 6 m step at x = 0: the fit starts rising as the
    # forward beam's hits climb the face (the gate takes them in: the fit's own
    # uncertainty 20 m ahead widens it, E3, and a slanted beam's point counts
    # more, E2); from about 4 m before the step the climb envelope (E4) binds as well
    sb = StepSeabed(rise=6.0)
    poses = straight(60, x0=-40.0)
    outs, _ = fly(sb, poses)
    flat_cmd = sb.d0 - H_D - 0.15
    by_x = {round(x): o for (x, *_), o in zip(poses, outs)}
    assert all(by_x[x].delta_h == pytest.approx(0.15) for x in range(-20, -7))     # fit only
    assert all(by_x[x].delta_h > 0.165 for x in range(-4, 2))                        # envelope binds
    zd = [by_x[x].z_d for x in range(-13, 1)]
    assert all(b < a for a, b in zip(zd, zd[1:]))                                    # climbing
    assert by_x[0].z_d < flat_cmd - 3.0               # over the step half the rise is climbed
    # and over the top it settles at h_d; the quadratic overshoots a step on the
    # safe side (shallower) by less than half a metre (measured 0.23 m)
    top_cmd = sb.d0 - sb.rise - H_D - 0.15
    assert top_cmd - 0.5 < min(o.z_d for o in outs)
    assert outs[-1].z_d == pytest.approx(top_cmd, abs=0.02)


def test_memory_is_bounded():
    sb = PlaneSeabed(100.0, 0.02, 0.0)
    outs, ext = fly(sb, straight(2000))
    est = ext._est
    assert CAPACITY <= est.stored <= 2 * CAPACITY            # 6000 points were stored
    x, y, z, *_ = straight(2000)[-1]
    assert outs[-1].z_seabed == pytest.approx(sb.depth(x, y), abs=1e-6)


def _fit_by_definition(points, x, y, psi, t, p):
    """(E1)-(E2) with one Huber reweighting, written from the module docstring:
    weighted least squares by numpy's lstsq on the sqrt(w)-scaled rows plus the
    ridge rows, over the stored points (X, Y, Z, T, g) in the window (g the
    range-sensitivity weight; the Huber weight acts on the residual times g, so
    that no point moves the fit by more than a vertical beam's point could)."""
    from tfcosim_physics.extractor.estimator import (
        HUBER_K, RIDGE_CROSS, RIDGE_CURVATURE, RIDGE_SLOPE, S_SCALE)
    X, Y, Z, T, G = (np.array(v) for v in zip(*points))
    s = (X - x) * math.cos(psi) + (Y - y) * math.sin(psi)
    c = -(X - x) * math.sin(psi) + (Y - y) * math.cos(psi)
    keep = (s >= -p.fit_behind) & (s <= p.fit_ahead) & (T >= t - p.fit_memory)
    s, c, Z, T, G = s[keep], c[keep], Z[keep], T[keep], G[keep]
    B = np.column_stack([np.ones_like(s), s / S_SCALE, (s / S_SCALE) ** 2, c])
    w0 = np.exp(-(t - T) / p.fit_age_tau) * np.exp(-(c / p.fit_cross) ** 2) * G

    def wls(w):
        ridge = np.sqrt(np.array([RIDGE_SLOPE, RIDGE_CURVATURE, RIDGE_CROSS]) * w.sum())
        rows = np.vstack([B * np.sqrt(w)[:, None], np.diag(ridge, 1)[:3]])
        rhs = np.concatenate([Z * np.sqrt(w), np.zeros(3)])
        return np.linalg.lstsq(rows, rhs, rcond=None)[0]
    b = wls(w0)
    r = np.abs(Z - B @ b) * G
    b = wls(w0 * np.minimum(1.0, HUBER_K * p.outlier_sigma / np.maximum(r, 1e-12)))
    return b[0], b[1] / S_SCALE, b[2] / S_SCALE ** 2, b[3], keep.sum()


def test_the_fit_is_the_weighted_least_squares_of_its_definition():
    # many pings of scattered hits on a curved, tilted seabed with noise and spikes
    # (the Huber weight acts), a long fit_memory so that only the newest CAPACITY
    # points count, and points forgotten by a confirmed change
    from tfcosim_physics.extractor.fit import SeabedEstimator
    p = ExtractorParams(method=1, outlier_gate=0.0, fit_memory=1000.0)
    est = SeabedEstimator(p)
    rng = np.random.default_rng(5)
    x, y, psi = 30.0, -20.0, 0.7
    stored, phis = [], []
    for ping in range(200):                                   # 600 points > CAPACITY
        t = 0.5 * ping
        hits = []
        for i in range(3):
            X, Y = x + rng.uniform(-30.0, 35.0), y + rng.uniform(-25.0, 25.0)
            Z = 80.0 + 0.05 * X - 0.02 * Y + 0.001 * (X - x) ** 2 + rng.normal(0.0, 0.3)
            Z += 4.0 * (rng.random() < 0.05)                  # a spike now and then
            hits.append((i, X, Y, Z, rng.uniform(0.3, 2.8)))
        est.gate(hits, t)
        # no fit yet when they were stored: the weight 1 / max(sin phi, 0.25)^2
        stored += [(X, Y, Z, t, 1.0 / max(math.sin(phi), 0.25) ** 2) for _, X, Y, Z, phi in hits]
        phis += [h[4] for h in hits]
    assert est.rejected_outliers == 0                         # gate off: every hit stored
    fit = est.update_fit(x, y, psi, t)
    a0, a1, a2, a3, n = _fit_by_definition(stored[-CAPACITY:], x, y, psi, t, p)
    assert fit.n == n > 50
    assert (fit.a0, fit.a1, fit.a2, fit.a3) == pytest.approx((a0, a1, a2, a3), rel=1e-9, abs=1e-12)
    # with fit_memory short the older points drop out of the fit
    p2 = ExtractorParams(method=1, outlier_gate=0.0, fit_memory=20.0)
    est2 = SeabedEstimator(p2)
    for k in range(0, len(stored), 3):
        est2.gate([(i, *stored[k + i][:3], phis[k + i]) for i in range(3)], stored[k][3])
    fit2 = est2.update_fit(x, y, psi, t)
    b0, b1, b2, b3, n2 = _fit_by_definition(stored, x, y, psi, t, p2)
    assert fit2.n == n2 < n
    assert (fit2.a0, fit2.a1, fit2.a2, fit2.a3) == pytest.approx((b0, b1, b2, b3), rel=1e-9, abs=1e-12)


def test_the_envelope_is_its_definition():
    # (E4) over the points ahead, from the fit's frame, evaluated independently
    from tfcosim_physics.extractor.estimator import ENVELOPE_NOISE
    from tfcosim_physics.extractor.fit import SeabedEstimator
    p = ExtractorParams(method=1, outlier_gate=0.0)
    est = SeabedEstimator(p)
    rng = np.random.default_rng(8)
    x, y, psi, u = 5.0, 7.0, -0.4, 1.7
    pts = []
    for ping in range(40):
        t = 0.5 * ping
        hits = [(i, x + rng.uniform(-20.0, 50.0), y + rng.uniform(-15.0, 15.0), 0.0, 1.0) for i in range(3)]
        hits = [(i, X, Y, 90.0 + 0.1 * (X - x) - 3.0 * math.exp(-((X - x - 25.0) / 4.0) ** 2), phi)
                for i, X, Y, _, phi in hits]
        est.gate(hits, t)
        pts += [h[1:4] for h in hits]
    fit = est.update_fit(x, y, psi, t)
    env = est.envelope(t, u, fit.a1)
    radius = 1.0 / (p.preview_curvature_gain * u)
    g = math.radians(p.preview_climb_deg) - math.atan(-fit.a1)
    s_arc = radius * math.sin(g)

    def f(s):
        if s < s_arc:
            return radius - math.sqrt(radius ** 2 - s ** 2)
        return radius * (1 - math.cos(g)) + (s - s_arc) * math.tan(g)
    best = None
    for X, Y, Z in pts:
        s = (X - x) * math.cos(psi) + (Y - y) * math.sin(psi)
        c = -(X - x) * math.sin(psi) + (Y - y) * math.cos(psi)
        if 0.0 < s <= p.preview_horizon and abs(c) <= p.fit_cross:
            v = Z - fit.a1 * s + f(s) + ENVELOPE_NOISE * p.outlier_sigma
            if best is None or v < best[0]:
                best = (v, s)
    assert best is not None and 0.0 < best[1] < s_arc      # binds on the arc
    assert env[0] == pytest.approx(best[0], abs=1e-9)
    assert env[1] == pytest.approx(best[1] / math.sqrt(radius ** 2 - best[1] ** 2), rel=1e-9)


def test_contradicting_memory_is_cleared():
    # a host that fed zero depth before its first exchange: hits 90 m too shallow
    sb = PlaneSeabed(100.0, 0.0, 0.0)
    poses = straight(30)
    ext = TerrainExtractor(ExtractorParams(**EST))
    snd = SounderArray(SounderParams(), sb)
    for k, (x, y, z, th, psi) in enumerate(poses):
        r = snd.measure(x, y, z, th, psi)
        zin = 0.0 if k < 3 else z
        o = ext.update(r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, zin, th, 2.0,
                       dt=DT if k else 0.0, x=x, y=y, psi=psi)
        if k >= 10:   # the 90 m too shallow hits are gone from the fit within a few pings
            assert o.bottom_lock and o.z_seabed == pytest.approx(100.0, abs=1e-6)
    assert ext._est.rejected_outliers + ext._est.restarts > 0


def test_points_all_behind_on_a_consistent_slope_are_extrapolated_not_cleared():
    # h_d = 30 m nose-down over a 15 deg down slope: the slanted beams hit beyond the
    # fit window, the middle beam (tilted back by the pitch) 30 tan(15 deg) = 8 m and
    # more behind; their plane, carried over that gap, is the seabed under the vehicle
    slope = math.tan(math.radians(15.0))
    sb = PlaneSeabed(100.0, slope, 0.0)
    th = -math.radians(15.0)
    # the altitude varies a little, else the constant range would be taken for a stuck beam
    poses = [(x, 0.0, 100.0 + slope * x - 30.0 - 0.3 * math.sin(x / 7.0), th, 0.0)
             for x in np.arange(-100.0, -40.0, 1.0)]
    outs, ext = fly(sb, poses, params={**EST, "h_d": 30.0}, drop_beams=(0, 2))
    assert ext._est.restarts == 0
    for o, (x, _, z, _, _) in zip(outs[20:], poses[20:]):
        assert o.bottom_lock and o.z_seabed == pytest.approx(100.0 + slope * x, abs=1e-6)


def test_altimeter_mode_fits_the_one_beam_history():
    sb = PlaneSeabed(100.0, 0.05, 0.0)
    poses = straight(40)
    outs, _ = fly(sb, poses, params=dict(EST, mode=1))
    assert not outs[0].bottom_lock                       # one point: no fit yet
    for (x, y, *_), o in list(zip(poses, outs))[10:]:
        assert o.feature_case == 0
        assert o.z_seabed == pytest.approx(sb.depth(x, y), abs=1e-6)   # the plane extrapolates exactly


def test_paper_method_ignores_position_and_heading():
    p = ExtractorParams()
    a = TerrainExtractor(p).update(20.0, 10.0, 20.0, True, True, True, 90.0, 0.0, 2.0, x=5.0, y=-3.0, psi=1.0)
    b = TerrainExtractor(p).update(20.0, 10.0, 20.0, True, True, True, 90.0, 0.0, 2.0)
    assert a == b
    assert a.z_seabed == pytest.approx(100.0) and a.seabed_curvature == 0.0
    assert np.isclose(a.seabed_slope, a.delta_h / (2.0 * p.T))


def test_the_small_solver_equals_numpy_and_refuses_a_singular_system():
    from tfcosim_physics.extractor.estimator import RIDGE_CROSS, RIDGE_CURVATURE, RIDGE_SLOPE
    from tfcosim_physics.extractor.fit import solve_e1
    rng = np.random.default_rng(3)
    upper = [(0, 0), (0, 1), (0, 2), (0, 3), (1, 1), (1, 2), (1, 3), (2, 2), (2, 3), (3, 3)]
    for _ in range(50):
        a = rng.normal(size=(12, 4))
        m = a.T @ a + 1e-3 * np.eye(4)
        b = rng.normal(size=4)
        ok, *x = solve_e1(*(m[i, j] for i, j in upper), *b)
        ridged = m + np.diag([0.0, RIDGE_SLOPE, RIDGE_CURVATURE, RIDGE_CROSS]) * m[0, 0]
        assert ok and np.allclose(x, np.linalg.solve(ridged, b), rtol=1e-9, atol=1e-12)
    assert solve_e1(*[0.0] * 10, 1.0, 0.0, 0.0, 0.0) == (False, 0.0, 0.0, 0.0, 0.0)
    # the fit's normal equations of two points at the same place: a1 is held by its ridge only,
    # and a zero second pivot is refused
    assert solve_e1(2.0, 0.0, 0.0, 0.0, -2.0 * RIDGE_SLOPE, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0)[0] is False


def test_a_copied_extractor_continues_exactly_like_the_original():
    # FMU states are deep copies of the component: the copy must own its point table
    import copy
    sb = PlaneSeabed(100.0, 0.05, -0.02)
    poses = straight(60)
    snd = SounderArray(SounderParams(noise_std=0.2, seed=2), sb)
    ext = TerrainExtractor(ExtractorParams(**EST))
    readings = [snd.measure(*pose) for pose in poses]

    def ping(e, k):
        x, y, z, th, psi = poses[k]
        r = readings[k]
        return e.update(r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, z, th, 2.0,
                        dt=DT if k else 0.0, x=x, y=y, psi=psi)

    for k in range(30):
        ping(ext, k)
    twin = copy.deepcopy(ext)
    a = [ping(ext, k) for k in range(30, 60)]
    b = [ping(twin, k) for k in range(30, 60)]
    assert a == b
