"""The seabed estimator against range noise, dropouts and multipath spikes
(docs/conventions.md D23): a hit weighted by its range sensitivity (E2), the
gate widened by the fit's own uncertainty (E3), and the closer returns
confirmed by their geometry before they bind the climb envelope (E3b): a
return the gate accepts but that lies well above the fit waits like a
rejected one, and a later ray that went through a held return voids it.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim_physics.extractor import ExtractorParams
from tfcosim_physics.extractor.hits import geometry_weight
from tfcosim_physics.extractor.normal_equations import leverage
from tfcosim_physics.extractor.obstacle_check import ObstacleCheck
from tfcosim_physics.extractor.robust import FREE_RAY_RADIUS
from tfcosim_physics.seabed import PlaneSeabed

from test_obstacle_check import TOL, _fly_with
from test_seabed_estimator import straight

DEG = math.pi / 180.0


@pytest.mark.parametrize("phi_deg,a1,den", [
    (90.0, 0.0, 1.0),                                 # straight down on a level seabed
    (30.0, 0.0, 0.5),                                 # the forward beam in level flight
    (30.0, -0.3, 0.5 + 0.3 * math.cos(30 * DEG)),     # ... up a slope: the range moves the depth more
    (150.0, -0.6, 0.25),                              # the backward beam grazing an up-slope: the floor
])
def test_the_weight_is_the_inverse_square_of_the_range_sensitivity(phi_deg, a1, den):
    # a range error e moves the hit e (cos phi, sin phi) along its ray; its depth
    # residual against a seabed of depth slope a1 by e (sin phi - a1 cos phi)
    assert geometry_weight(phi_deg * DEG, a1) == pytest.approx(1.0 / den ** 2, rel=1e-12)


@pytest.mark.parametrize("on,expected", [(1, (100.0 + 4 * 100.5) / 5), (0, (100.0 + 100.5) / 2)])
def test_a_slanted_beam_counts_four_times_a_vertical_one(on, expected):
    # three vertical hits at 100 m and three forward-beam hits (30 deg below the
    # horizontal) at 100.5 m, all under the vehicle: the fit's depth there is the
    # weighted mean, 1 : 4 (no residual reaches the Huber threshold 0.75 m x weight)
    from tfcosim_physics.extractor.fit import SeabedEstimator
    est = SeabedEstimator(ExtractorParams(method=1, fit_geometry_weight=on))
    for k in range(3):
        est.gate([(1, 5.0, 7.0, 100.0, 90.0 * DEG), (0, 5.0, 7.0, 100.5, 30.0 * DEG)], 0.5 * k)
    fit = est.update_fit(5.0, 7.0, 0.3, 1.0)
    assert fit.a0 == pytest.approx(expected, abs=1e-7)


def test_leverage_is_the_fit_variance_factor():
    # q = B^T M^-1 B for the normal matrix M of weighted points plus the ridge terms
    from tfcosim_physics.extractor.estimator import RIDGE_CROSS, RIDGE_CURVATURE, RIDGE_SLOPE
    rng = np.random.default_rng(3)
    s = rng.uniform(-1.5, -0.2, 12)                    # every point behind (scaled units)
    B = np.column_stack([np.ones_like(s), s, s * s, rng.uniform(-0.5, 0.5, 12)])
    w = rng.uniform(0.2, 4.0, 12)
    M = (B * w[:, None]).T @ B
    upper = [M[i, j] for i, j in ((0, 0), (0, 1), (0, 2), (0, 3), (1, 1), (1, 2), (1, 3), (2, 2), (2, 3),
                                  (3, 3))]
    R = M + np.diag([0.0, RIDGE_SLOPE, RIDGE_CURVATURE, RIDGE_CROSS]) * w.sum()
    for b in ([1.0, 0.0, 0.0, 0.0], [1.0, 2.0, 4.0, 0.0], [1.0, -0.7, 0.49, 0.2]):
        assert leverage(*upper, *b) == pytest.approx(np.array(b) @ np.linalg.solve(R, b), rel=1e-9)
    # extrapolating 2 scaled units (20 m) ahead of points all behind: far less certain
    assert leverage(*upper, 1.0, 2.0, 4.0, 0.0) > 20 * leverage(*upper, 1.0, -0.8, 0.64, 0.0)


def test_the_gate_takes_a_real_return_ahead_of_a_fit_from_behind():
    # a fit from noisy hits 2-14 m behind only (the forward beam lost for a while);
    # a return 20 m ahead is judged with the fit's own variance there: one between
    # the fixed allowance (3 x 0.5 m + 1 m; the allowance per metre of extrapolation
    # set to 0 here) and the widened one is taken, one beyond the widened is not
    from tfcosim_physics.extractor.fit import SeabedEstimator
    p = ExtractorParams(method=1, outlier_gate=3.0, outlier_slope=0.0)
    est = SeabedEstimator(p)
    rng = np.random.default_rng(11)
    for k in range(12):
        X = -rng.uniform(2.0, 14.0, 3)
        est.gate([(1, x, 0.0, 100.0 + rng.normal(0.0, 0.3), 90.0 * DEG) for x in X], 0.5 * k)
    fit = est.update_fit(0.0, 0.0, 0.0, 6.0)
    assert fit.s_max < -1.0
    M = est._M
    phi = 30.0 * DEG
    den = math.sin(phi) - fit.a1 * math.cos(phi)
    q = leverage(*M[:10], 1.0, 2.0, 4.0, 0.0)          # 20 m ahead
    wide = p.outlier_gate * p.outlier_sigma * math.sqrt(1.0 + q / den ** 2) + p.outlier_margin
    fixed = p.outlier_gate * p.outlier_sigma + p.outlier_margin
    assert wide > fixed + 0.3
    zp = fit.depth(20.0, 0.0)
    inside = (fixed + wide) / 2                        # range residual between the two allowances
    assert est.gate([(0, 20.0, 0.0, zp + inside * den, phi)], 6.5) == [0]
    assert est.gate([(0, 20.0, 0.0, zp + (wide + 0.2) * den, phi)], 6.5) == []


def test_a_ray_through_a_held_return_voids_it():
    # a return held 20 m ahead; a later ray of the same beam passes 0.5 m from it
    # and ends 5 m beyond: nothing solid stood there, and it confirms nothing
    def held():
        oc = ObstacleCheck(2)
        oc.observe(10, 0, 20.0, 0.0, 95.0, 0.0, 0.0, TOL)
        return oc
    e = np.array([20.0, 0.0, 5.5]) / np.hypot(20.0, 5.5)    # ray from (0, 0, 90) 0.5 m below the point
    end = np.array([0.0, 0.0, 90.0]) + e * (np.hypot(20.0, 5.5) + 5.0)
    oc = held()
    oc.ray(0.0, 0.0, 90.0, *end, TOL)
    oc.observe(11, 1, 20.5, 0.0, 95.0, 1.0, 0.0, TOL)
    assert oc.observe(12, 2, 20.0, 0.5, 95.0, 2.0, 0.0, TOL) == []       # only one agrees
    # the same two returns without that ray: the held one agrees, all three pass
    oc = held()
    oc.observe(11, 1, 20.5, 0.0, 95.0, 1.0, 0.0, TOL)
    assert len(oc.observe(12, 2, 20.0, 0.5, 95.0, 2.0, 0.0, TOL)) == 3
    # a ray that ends before the held return, or passes farther than FREE_RAY_RADIUS
    # from it (1.9 m: the same ray 2 m shallower), does not void it
    for ray_end, off in ((np.array([0.0, 0.0, 90.0]) + e * 15.0, 0.0), (end, FREE_RAY_RADIUS + 1.0)):
        oc = held()
        oc.ray(0.0, 0.0, 90.0 - off, ray_end[0], ray_end[1], ray_end[2] - off, TOL)
        oc.observe(11, 1, 20.5, 0.0, 95.0, 1.0, 0.0, TOL)
        assert len(oc.observe(12, 2, 20.0, 0.5, 95.0, 2.0, 0.0, TOL)) == 3


def test_a_return_inside_the_gate_but_well_above_the_fit_waits_for_confirmation():
    # the forward beam returns 2.6 m short once (1.3 m above the level seabed): the
    # gate takes it into the fit (Huber-weighted), but alone it does not lift the
    # command through the climb envelope; with obstacle_confirm = 0 it does, at once
    sb = PlaneSeabed(100.0, 0.0, 0.0)
    poses = straight(40, z=90.0)
    clean = _fly_with(sb, poses)
    true = 10.0 / math.sin(30.0 * DEG)
    held = _fly_with(sb, poses, inject=(25, 0, true - 2.6))
    at_once = _fly_with(sb, poses, inject=(25, 0, true - 2.6), obstacle_confirm=0)
    lift = [a.z_d - b.z_d for a, b in zip(clean[25:], held[25:])]
    assert max(lift) < 0.05
    assert max(a.z_d - b.z_d for a, b in zip(clean[25:], at_once[25:])) > 0.1   # 1.3 m less the 1 m allowance and the climb


def test_a_spike_before_the_first_fit_does_not_bind_the_envelope():
    # the forward beam returns 8 m short on the second ping, when there is no fit yet
    # to judge it: it enters the first fits (1 m off at most, fading as the points
    # come in) but never the climb envelope, which with obstacle_confirm = 0 (every
    # closer return at once) lifts the command by almost 3 m
    sb = PlaneSeabed(100.0, 0.0, 0.0)
    poses = straight(30, z=90.0)
    clean = _fly_with(sb, poses)
    true = 10.0 / math.sin(30.0 * DEG)
    held = [a.z_d - b.z_d for a, b in zip(clean, _fly_with(sb, poses, inject=(1, 0, true - 8.0)))]
    at_once = [a.z_d - b.z_d for a, b in zip(clean, _fly_with(sb, poses, inject=(1, 0, true - 8.0),
                                                              obstacle_confirm=0))]
    assert max(held) < 1.1 and max(held[12:]) < 0.1
    assert max(at_once[8:]) > 2.5
    # one ping later the first fit judges it: neither the fit nor the envelope takes it
    later = _fly_with(sb, poses, inject=(2, 0, true - 8.0))
    assert max(a.z_d - b.z_d for a, b in zip(clean, later)) < 0.01
