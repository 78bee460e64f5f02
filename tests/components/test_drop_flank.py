"""The drop guidance (E7) on noisy hits: a descending flank is no drop, a step down is one.

The hits are the forward beam's, placed as the sounder places them: a range error slides the hit
along its ray (depth error e sin(phi), along-track error e cos(phi)), with |e| <= 2 sigma,
sigma = outlier_sigma = 0.5 m (the largest noise the mission considers), and dropout gaps.
"""
import math
import random

import pytest

from components.extractor.steps import DROP_CURVATURE_GAIN, MIN_DIVE_LEFT, drop_ahead

SIGMA = 0.5
NOISE = 2.0 * math.sqrt(2.0) * SIGMA        # E7's allowance: the noise of a difference of two hits
U = 2.0                                     # m/s; one ping every metre at 2 Hz
R = 1.0 / (DROP_CURVATURE_GAIN * U)
CLIMB = math.radians(30.0)                  # preview_climb_deg of the mission
FLANK = math.tan(math.radians(20.0))        # a 20 deg descending flank


def _gamma(p):
    g = CLIMB - math.atan(p)
    return g if g > MIN_DIVE_LEFT else MIN_DIVE_LEFT


def _hit(s_true, z_true, phi, err):
    """A hit on the seabed at (s_true, z_true) of a ray at depression phi whose range is err (m) off."""
    return (s_true + err * math.cos(phi), z_true + err * math.sin(phi), math.tan(phi))


def _flank_hits(errs, keep, phi):
    """Forward-beam hits one metre apart on the 20 deg flank z = 100 + FLANK s from 1 m behind;
    ``keep[k]`` False drops ping k (a lost return)."""
    pts = [_hit(float(s), 100.0 + FLANK * s, phi, e) for s, e, k in zip(range(-1, len(errs) - 1), errs, keep) if k]
    return sorted(pts)


@pytest.mark.parametrize("phi_deg", [30.0, 50.0])    # level, and pitched down along the flank (30 + 20 deg)
def test_noisy_descending_flank_gives_no_drop(phi_deg):
    """A range error e moves a hit by e (sin phi - p cos phi) off the flank's line (p its slope):
    at most 2 sigma x 0.53 = 0.53 m at phi = 50 deg, so the residuals of two hits differ by at most
    1.06 m < 2 sqrt(2) sigma = 1.41 m (E7's allowance), however far apart the hits are. 300 seeded
    flanks, range errors uniform within +-2 sigma, each ping lost with probability 1/2: no drop."""
    phi = math.radians(phi_deg)
    rng = random.Random(22)
    for _ in range(300):
        errs = [rng.uniform(-2.0 * SIGMA, 2.0 * SIGMA) for _ in range(40)]
        keep = [rng.random() < 0.5 for _ in range(40)]
        pts = _flank_hits(errs, keep, phi)
        if len(pts) > 4:
            assert drop_ahead(pts, FLANK, NOISE, R, _gamma(FLANK)) is None


def test_flank_after_a_gap_is_deeper_than_the_first_hits_floor_yet_no_drop():
    """The worst case on the flank: a hit 2 sigma short, then five pings lost, then hits 2 sigma
    long. The first hit after the gap lies more than the allowance below the hit before it (the
    floor at the nearest edge, which is that hit here, so the flank's fall over the gap is not in
    the floor), yet every hit lies on the flank's line within the noise: no drop."""
    phi = math.radians(50.0)
    errs = [0.0] * 10 + [-2.0 * SIGMA] + [0.0] * 5 + [2.0 * SIGMA] * 10
    keep = [True] * 11 + [False] * 5 + [True] * 10
    pts = _flank_hits(errs, keep, phi)
    k = max(i for i, q in enumerate(pts) if q[0] < 9.5)            # the last hit before the gap
    assert pts[k + 1][1] > pts[k][1] + NOISE                          # deeper than the first hit's floor
    assert drop_ahead(pts, FLANK, NOISE, R, _gamma(FLANK)) is None


def _step_hits(errs, keep, edge=10.0, height=3.0):
    """A level seabed at 100 m up to ``edge`` and 100 + height beyond, seen by a level vehicle's
    forward beam (30 deg) one metre a ping: its hits on the upper level up to the edge, then on
    the lower level from edge + height / tan 30 on (the riser is in the ray's shadow)."""
    phi = math.radians(30.0)
    first = edge + height / math.tan(phi)
    s_true = [float(s) for s in range(-1, int(edge) + 1)] + [first + k for k in range(len(errs))]
    pts = []
    for s, e, k in zip(s_true, errs, keep):
        if k:
            pts.append(_hit(s, 100.0 if s <= edge else 100.0 + height, phi, e))
    return sorted(pts)


def test_noisy_three_metre_step_down_is_a_drop():
    """A 3 m step down 10 m ahead with the same noise (range errors within +-2 sigma, one ping in
    three lost): found every time, with H within 3 m +- 2 sigma (the lower hit's depth error
    and the upper level's, each at most 2 sigma sin 30 = 0.5 m) and the edge where the first
    deep hit's ray came down to the upper level: a range error slides a hit along its ray, which
    leaves s - Z / tan phi unchanged, so only the upper level's error moves it, by at most
    0.5 m / tan 30 = 0.87 m; the first deep hit's ray crossed the edge within the last metre."""
    rng = random.Random(3)
    found = 0
    for _ in range(300):
        errs = [rng.uniform(-2.0 * SIGMA, 2.0 * SIGMA) for _ in range(30)]
        keep = [True] * 12 + [rng.random() > 1.0 / 3.0 for _ in range(18)]
        keep[12] = True                                               # the first deep hit is seen
        pts = _step_hits(errs, keep)
        res = drop_ahead(pts, 0.0, NOISE, R, _gamma(0.0))
        assert res is not None
        b, height, edge = res
        assert 3.0 - 2.0 * SIGMA - 1e-9 <= height <= 3.0 + 2.0 * SIGMA + 1e-9
        assert 10.0 - 0.87 <= edge <= 11.0 + 0.87
        found += 1
    assert found == 300
