"""Currents in the vehicle dynamics and the navigation drift, against independent calculations."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim_physics._params import ParameterError
from tfcosim_physics.vehicle import (AuvDynamics, CurrentParams, NavigationParams, VehicleInitial,
                                     VehicleParams)
from tfcosim_physics.vehicle.navigation import RANDOM_WALK_LENGTH, Navigation


def _fly(current, initial, seconds, thrust=0.0, ds=0.0, dr=0.0):
    veh = AuvDynamics(VehicleParams(), initial, current)
    for _ in range(int(round(seconds / 0.02))):
        out = veh.step(0.02, ds, dr, thrust)
    return out


def test_still_vehicle_drifts_with_a_constant_current():
    """No thrust, at rest in the water: the ground track is V_c t exactly."""
    cur = CurrentParams(current_speed=0.5, current_dir_deg=30.0)
    out = _fly(cur, VehicleInitial(x0=10.0, y0=-5.0, z0=50.0, u0=0.0), 100.0)
    assert out.x == pytest.approx(10.0 + 0.5 * math.cos(math.radians(30.0)) * 100.0, abs=1e-9)
    assert out.y == pytest.approx(-5.0 + 0.5 * math.sin(math.radians(30.0)) * 100.0, abs=1e-9)
    assert out.u == 0.0 and out.v == 0.0 and out.z == 50.0


def test_an_uncontrolled_vehicle_moves_as_in_still_water_plus_the_current():
    """Coasting and turning (fins held) in a uniform current: the motion through the
    water is the still-water motion (eq 2 on the relative velocity), the track over
    the ground is the still-water track plus V_c t (superposition, eq C1)."""
    ini = VehicleInitial(z0=60.0, u0=2.0, psi0=0.3)
    still = _fly(None, ini, 60.0, thrust=300.0, ds=0.05, dr=0.1)
    cur = CurrentParams(current_speed=0.7, current_dir_deg=200.0)
    moved = _fly(cur, ini, 60.0, thrust=300.0, ds=0.05, dr=0.1)
    chi = math.radians(200.0)
    assert moved.x - still.x == pytest.approx(0.7 * math.cos(chi) * 60.0, abs=1e-8)
    assert moved.y - still.y == pytest.approx(0.7 * math.sin(chi) * 60.0, abs=1e-8)
    for name in ("z", "theta", "psi", "u", "v", "w", "q", "r"):
        assert getattr(moved, name) == getattr(still, name)


def test_sheared_current_at_the_vehicle_depth():
    cur = CurrentParams(current_speed=0.2, current_dir_deg=90.0, current_shear=0.004)
    out = _fly(cur, VehicleInitial(z0=75.0, u0=0.0), 50.0)
    assert out.y == pytest.approx((0.2 + 0.004 * 75.0) * 50.0, abs=1e-9)
    assert out.x == pytest.approx(0.0, abs=1e-9)


def test_course_over_ground_output_includes_the_crab_angle():
    cur = CurrentParams(current_speed=0.5, current_dir_deg=90.0)
    veh = AuvDynamics(VehicleParams(), VehicleInitial(z0=60.0, u0=2.0, psi0=0.0), cur)
    out = veh.step(0.02, 0.0, 0.0, 0.0)
    c, s = math.cos(out.psi), math.sin(out.psi)
    vn = out.u * c * math.cos(out.theta) - out.v * s + out.w * c * math.sin(out.theta)
    ve = out.u * s * math.cos(out.theta) + out.v * c + out.w * s * math.sin(out.theta) + 0.5
    want = math.atan2(ve, vn)
    assert out.chi_nav == pytest.approx(want, abs=1e-12)


def test_defaults_keep_the_navigation_equal_to_the_truth():
    veh = AuvDynamics(VehicleParams(), VehicleInitial(z0=60.0, u0=2.0, psi0=0.7))
    for _ in range(200):
        out = veh.step(0.02, 0.02, 0.05, 500.0)
    assert (out.x_nav, out.y_nav, out.psi_nav) == (out.x, out.y, out.psi)


def test_heading_bias_gives_the_rotated_dead_reckoning():
    nav = Navigation(NavigationParams(nav_heading_bias_deg=1.0), 0.0, 0.0)
    for k in range(1, 1001):
        x_nav, y_nav = nav.update(float(k), 0.0)        # 1 km north in 1 m steps
    b = math.radians(1.0)
    assert x_nav == pytest.approx(1000.0 * math.cos(b), abs=1e-9)
    assert y_nav == pytest.approx(1000.0 * math.sin(b), abs=1e-9)
    assert nav.heading(0.2) == 0.2 + b


def test_drift_statistics_over_many_seeds():
    """A 1 km straight leg, 400 seeds: the sample mean of |e|^2 matches the model's
    expectation l^2 (1 + sigma^2 + 1 - 2 exp(-sigma^2/2)) + 2 q l (scale and
    misalignment ~ N(0, sigma^2), sigma = f / sqrt 2; walk q = f^2 L per metre
    and axis) within 4 standard errors, the error has zero mean, and the RMS
    error is f l to within 10 % (the walk's share)."""
    f, leg, n = 0.005, 1000.0, 400
    errs = np.empty((n, 2))
    for seed in range(n):
        nav = Navigation(NavigationParams(nav_drift_fraction=f, nav_seed=seed), 0.0, 0.0)
        for k in range(1, 201):
            x_nav, y_nav = nav.update(5.0 * k * math.cos(0.4), 5.0 * k * math.sin(0.4))
        errs[seed] = (x_nav - leg * math.cos(0.4), y_nav - leg * math.sin(0.4))
    sq = np.sum(errs ** 2, axis=1)
    sig2 = f * f / 2.0
    want = leg ** 2 * (2.0 + sig2 - 2.0 * math.exp(-sig2 / 2.0)) + 2.0 * f * f * RANDOM_WALK_LENGTH * leg
    assert abs(sq.mean() - want) < 4.0 * sq.std() / math.sqrt(n)
    assert np.all(np.abs(errs.mean(axis=0)) < 4.0 * errs.std(axis=0) / math.sqrt(n))
    assert math.sqrt(sq.mean()) / (f * leg) == pytest.approx(1.0, rel=0.1)
    # seeded: the same seed gives the same drift
    a = Navigation(NavigationParams(nav_drift_fraction=f, nav_seed=3), 0.0, 0.0)
    b = Navigation(NavigationParams(nav_drift_fraction=f, nav_seed=3), 0.0, 0.0)
    assert [a.update(k, k) for k in range(50)] == [b.update(k, k) for k in range(50)]


def test_navigation_snapshot_restores_the_drift():
    veh = AuvDynamics(VehicleParams(), VehicleInitial(z0=60.0, u0=2.0),
                      navigation=NavigationParams(nav_drift_fraction=0.01, nav_seed=4))
    for _ in range(100):
        veh.step(0.02, 0.0, 0.01, 400.0)
    snap = veh.snapshot()
    first = [veh.step(0.02, 0.0, 0.01, 400.0) for _ in range(700)]
    veh.restore(snap)
    again = [veh.step(0.02, 0.0, 0.01, 400.0) for _ in range(700)]
    assert first == again


@pytest.mark.parametrize("cls, name, value", [(NavigationParams, "nav_drift_fraction", -0.01),
                                              (NavigationParams, "nav_seed", -1),
                                              (NavigationParams, "nav_heading_bias_deg", math.inf),
                                              (CurrentParams, "current_speed", math.nan),
                                              (CurrentParams, "current_shear", math.inf)])
def test_bad_parameters_are_refused(cls, name, value):
    with pytest.raises(ParameterError, match=name):
        cls(**{name: value})
