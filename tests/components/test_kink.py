"""The slope-break test behind the vehicle (E1k, components/extractor/kink.py):
its coefficients are those of the least squares with the hinge column added
(solved here directly), it finds a break where there is one and not on
smooth or noisy seabeds, and in the extractor the seabed under the vehicle
past a ridge's foot is the flank's own line."""
import math
import random
from array import array

import numpy as np
import pytest

from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
from tfcosim_physics.extractor.estimator import CAPACITY, RIDGE_CROSS, RIDGE_CURVATURE, RIDGE_SLOPE
from tfcosim_physics.extractor.kink import F_BREAK, KINK_MIN_SPAN, SlopeBreak
from tfcosim_physics.extractor.normal_equations import solve_e1
from tfcosim_physics.seabed.grid import GridSeabed
from tfcosim_physics.sounders import SounderArray, SounderParams

S_SCALE = 10.0


def _tables(points):
    """The fit's tables for (s, c, w, z) points, the normal sums and (E1)'s coefficients."""
    A, P, M = array("d", bytes(8 * 14 * CAPACITY)), array("d", bytes(8 * 8 * CAPACITY)), array("d", bytes(160))
    B = np.array([[1.0, s / S_SCALE, (s / S_SCALE) ** 2, c] for s, c, _, _ in points])
    w = np.array([p[2] for p in points])
    z = np.array([p[3] for p in points])
    for i, (s, c, wi, zi) in enumerate(points):
        P[i], P[2 * CAPACITY + i], P[4 * CAPACITY + i], A[4 * CAPACITY + i] = s, c, wi, zi
    N = (B * w[:, None]).T @ B
    r = (B * w[:, None]).T @ z
    upper = [N[u, v] for u in range(4) for v in range(u, 4)]
    for k, val in enumerate(upper):
        M[10 + k] = val
    ok, *b = solve_e1(*upper, *r)
    assert ok
    return A, P, M, b, B, w, z, N, r


def _kinked(rng, sk, p0, p1, noise, n=40, z0=90.0):
    pts = []
    for _ in range(n):
        s = rng.uniform(-15.0, 20.0)
        z = z0 + (p1 * (s - sk) if s >= sk else p0 * (s - sk)) + rng.gauss(0.0, noise)
        pts.append((s, rng.uniform(-3.0, 3.0), rng.uniform(0.2, 1.5), z))
    return pts


def test_a_noiseless_break_is_found_and_the_seabed_after_it_is_exact():
    rng = random.Random(3)
    pts = _kinked(rng, -6.0, 0.0, 0.25, 0.0)
    A, P, M, b, *_ = _tables(pts)
    k = SlopeBreak()
    assert k.find(A, P, M, 0, len(pts), *b)
    assert k.s_break == -6.0 and k.f_statistic > F_BREAK
    # the flank's line: depth 90 + 0.25 * 6 under the vehicle, slope 0.25, no curvature
    assert k.a0 == pytest.approx(91.5, abs=1e-7)
    assert k.a1 == pytest.approx(0.25, abs=1e-7)
    assert abs(k.a2) < 1e-7
    # E1's quadratic over both segments is off there
    assert abs(b[0] - 91.5) > 0.05 and abs(b[1] / S_SCALE - 0.25) > 0.02


def test_the_coefficients_are_those_of_the_augmented_least_squares():
    """The Schur-complement update equals solving the normal equations with the
    hinge column max(0, s_k - s) added (with (E1)'s ridge terms), for a break far
    enough behind to count in full."""
    rng = random.Random(11)
    checked = 0
    for _ in range(40):
        pts = _kinked(rng, rng.uniform(-11.0, -4.0), rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 0.05)
        A, P, M, b, B, w, z, N, r = _tables(pts)
        k = SlopeBreak()
        if not k.find(A, P, M, 0, len(pts), *b) or k.s_break > -KINK_MIN_SPAN:
            continue
        s = np.array([p[0] for p in pts])
        h = np.maximum(0.0, k.s_break - s) / S_SCALE
        X = np.column_stack([B, h])
        N5 = (X * w[:, None]).T @ X
        ridge = w.sum()
        N5[1, 1] += RIDGE_SLOPE * ridge
        N5[2, 2] += RIDGE_CURVATURE * ridge
        N5[3, 3] += RIDGE_CROSS * ridge
        x = np.linalg.solve(N5, (X * w[:, None]).T @ z)
        assert k.a0 == pytest.approx(x[0], abs=1e-8)
        assert k.a1 == pytest.approx(x[1] / S_SCALE, abs=1e-9)
        assert k.a2 == pytest.approx(x[2] / S_SCALE ** 2, abs=1e-9)
        checked += 1
    assert checked >= 20


@pytest.mark.parametrize("shape", ["quadratic", "cubic", "sinusoid"])
def test_no_break_on_a_smooth_noiseless_seabed(shape):
    rng = random.Random(5)
    f = {"quadratic": lambda s: 0.01 * s * s - 0.2 * s,
         "cubic": lambda s: 0.0008 * s ** 3 + 0.01 * s * s,
         "sinusoid": lambda s: 0.5 * math.cos(2 * math.pi * s / 80.0)}[shape]
    pts = [(s, rng.uniform(-3.0, 3.0), rng.uniform(0.2, 1.5), 90.0 + f(s))
           for s in (rng.uniform(-15.0, 20.0) for _ in range(40))]
    A, P, M, b, *_ = _tables(pts)
    assert not SlopeBreak().find(A, P, M, 0, len(pts), *b)


def test_range_noise_on_a_smooth_seabed_rarely_makes_a_break():
    """Under 0.5 m noise the F test of one added coefficient, chosen among about
    ten candidates, at F > 20 (the 99.9 % point of F(1, 30) is 13.3): a break
    in at most 2 % of 300 smooth draws."""
    rng = random.Random(7)
    hits = 0
    for _ in range(300):
        a1, a2 = rng.uniform(-0.3, 0.3), rng.uniform(-0.01, 0.01)
        pts = [(s, rng.uniform(-3.0, 3.0), rng.uniform(0.2, 1.5), 90.0 + a1 * s + a2 * s * s + rng.gauss(0.0, 0.5))
               for s in (rng.uniform(-15.0, 20.0) for _ in range(35))]
        A, P, M, b, *_ = _tables(pts)
        hits += SlopeBreak().find(A, P, M, 0, len(pts), *b)
    assert hits <= 6


def test_the_break_is_phased_in_over_the_first_metres_behind():
    rng = random.Random(3)
    pts = _kinked(rng, -1.0, 0.0, 0.25, 0.0, n=60)
    A, P, M, b, *_ = _tables(pts)
    k = SlopeBreak()
    assert k.find(A, P, M, 0, len(pts), *b) and k.s_break == -1.0
    lam = 1.0 / KINK_MIN_SPAN
    full = 90.0 + 0.25 * 1.0
    assert k.a0 == pytest.approx(b[0] + lam * (full - b[0]), abs=1e-7)
    assert k.a1 == pytest.approx(b[1] / S_SCALE + lam * (0.25 - b[1] / S_SCALE), abs=1e-7)


def _ridge_foot(fit_break):
    """The seabed depth the extractor gives, against the truth, flown level at
    10 m over a flat seabed that meets a 15 degree flank at x = 60 m."""
    x = np.arange(-50.0, 200.0, 0.25)
    d = 100.0 - np.clip((x - 60.0) * math.tan(math.radians(15.0)), 0.0, None)
    sea = GridSeabed(x, np.array([-50.0, 0.0, 50.0]), np.repeat(d[:, None], 3, axis=1), name="foot")
    ext = TerrainExtractor(ExtractorParams(method=1, outlier_gate=3.0, fit_break=fit_break))
    snd = SounderArray(SounderParams(), sea)
    out = {}
    for k in range(70):
        xv = 20.0 + 1.0 * k
        z = sea.depth(xv, 0.0) - 10.0
        r = snd.measure(xv, 0.0, z, 0.0, 0.0)
        o = ext.update(r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, z, 0.0, 2.0, dt=0.5 if k else 0.0,
                       x=xv, y=0.0, psi=0.0)
        out[xv] = (o.z_seabed - sea.depth(xv, 0.0), -o.seabed_slope)
    return out


def test_past_a_ridge_foot_the_seabed_under_the_vehicle_is_the_flank():
    """From 4 m past the foot the break model gives the flank's depth and slope
    (within 2 cm and 0.01); the window's quadratic still has the slope 0.05 short."""
    flank = math.tan(math.radians(15.0))
    with_break, without = _ridge_foot(1), _ridge_foot(0)
    for xv in (64.0, 66.0, 70.0, 74.0):
        dz, slope = with_break[xv]
        assert abs(dz) < 0.02 and abs(slope + flank) < 0.01, (xv, dz, slope)
    assert all(abs(without[xv][1] + flank) > 0.04 for xv in (64.0, 66.0))
