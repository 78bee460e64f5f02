"""The battery's physical bound (tfcosim.studies.bound) against closed forms, and the
vehicle's vertical limits (components.vehicle.limits) against the equations
of motion integrated by the vehicle itself."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tfcosim_physics.vehicle import AuvDynamics, VehicleInitial, VehicleParams
from tfcosim_physics.vehicle.limits import pitch_hold_limit, steady_pitch_rate, vertical_limits
from tfcosim.studies.bound import error_bound, track_profile

DS = 0.5
S = np.arange(0.0, 400.0, DS)
G30 = math.radians(30.0)
R = 14.0                          # a turn radius (m) of the order of the vehicle's at 2 m/s
STIFF = 1e3                       # a curvature limit (1/m) that never binds


def ridge(flank_deg, height=20.0, x0=100.0):
    t = math.tan(math.radians(flank_deg))
    return 100.0 - np.clip(np.minimum(t * (S - x0), t * (x0 + 2 * height / t - S)), 0.0, None)


def test_flat_seabed_needs_no_error():
    b = error_bound(np.full(S.size, 80.0), DS, 10.0, G30, 1.0 / R, 0.75)
    assert b.error_m == pytest.approx(0.0, abs=1e-7) and b.followable and not b.exceeds_slope


@pytest.mark.parametrize("beta_deg,ell", [(40.0, 20.0), (60.0, 8.0), (35.0, 40.0)])
@pytest.mark.parametrize("too_close", [0.75, 10.0])
def test_ramp_steeper_than_the_vehicle_gives_the_geometric_deficit(beta_deg, ell, too_close):
    # a ramp of slope beta and length ell between two flats, no curvature limit:
    # the path climbs at gamma_max at most, so D = (tan beta - tan gamma) ell must
    # be spread over the band [-min(e, L), e]: e = D/2, or D - L when D/2 > L
    rise = math.tan(math.radians(beta_deg)) * ell
    depth = 100.0 - np.clip((S - 100.0) / ell, 0.0, 1.0) * rise
    d = (math.tan(math.radians(beta_deg)) - math.tan(G30)) * ell
    want = d / 2 if d / 2 <= too_close else d - too_close
    b = error_bound(depth, DS, 10.0, G30, STIFF, too_close)
    assert b.error_m == pytest.approx(want, rel=1e-6, abs=1e-6)
    assert b.exceeds_slope and b.max_slope_deg == pytest.approx(beta_deg, abs=1e-6)
    assert b.below_m <= too_close + 1e-9


def test_ramp_within_the_limit_is_followed_exactly():
    depth = 100.0 - np.clip((S - 100.0) / 50.0, 0.0, 1.0) * 50.0 * math.tan(math.radians(25.0))
    assert error_bound(depth, DS, 10.0, G30, STIFF, 0.75).error_m == pytest.approx(0.0, abs=1e-7)


@pytest.mark.parametrize("flank", [10.0, 15.0, 25.0])
def test_sharp_ridge_is_rounded_by_the_turn_radius(flank):
    # a circle of radius R tangent to both flanks passes R (1/cos phi - 1) below
    # the crest; centred in the band the error is half that. The sampled LP sits
    # a little below the continuous optimum (it checks the band at the samples
    # only), within 10 % at 0.5 m
    want = R * (1.0 / math.cos(math.radians(flank)) - 1.0) / 2.0
    b = error_bound(ridge(flank), DS, 10.0, G30, 1.0 / R, 10.0)
    assert 0.88 * want <= b.error_m <= want + 1e-6
    # and converges to it as the samples get denser
    s = np.arange(0.0, 300.0, 0.1)
    t = math.tan(math.radians(flank))
    fine = 100.0 - np.clip(np.minimum(t * (s - 100.0), t * (100.0 + 40.0 / t - s)), 0.0, None)
    assert error_bound(fine, 0.1, 10.0, G30, 1.0 / R, 10.0).error_m == pytest.approx(want, rel=0.04)


@pytest.mark.parametrize("rise", [1.0, 3.0, -3.0, 5.0])
@pytest.mark.parametrize("too_close", [1.0, 10.0])
def test_step_is_a_ramp_one_sample_wide(rise, too_close):
    # a step between two samples is a ramp of width ds: D = |H| - tan(gamma) ds
    depth = 100.0 - rise * (S >= 200.0)
    d = abs(rise) - math.tan(G30) * DS
    want = d / 2 if d / 2 <= too_close else d - too_close
    b = error_bound(depth, DS, 10.0, G30, STIFF, too_close)
    assert b.error_m == pytest.approx(want, rel=1e-6)


def test_too_close_limit_makes_the_band_asymmetric():
    depth = 100.0 - 4.0 * (S >= 200.0)
    sym = error_bound(depth, DS, 10.0, G30, 1.0 / R, 10.0)
    asym = error_bound(depth, DS, 10.0, G30, 1.0 / R, 0.75)
    assert asym.error_m > sym.error_m + 0.5 and asym.below_m <= 0.75 + 1e-9


def test_gentle_sinusoid_within_both_limits_needs_no_error():
    # A (1 - cos(2 pi x / lam)): slope 2 pi A / lam, curvature A (2 pi / lam)^2, both inside
    a, lam = 2.0, 100.0
    assert a * (2 * math.pi / lam) ** 2 < 1.0 / R and math.atan(2 * math.pi * a / lam) < G30
    depth = 100.0 - a * (1.0 - np.cos(2.0 * math.pi * np.maximum(S - 50.0, 0.0) / lam))   # level start
    assert error_bound(depth, DS, 10.0, G30, 1.0 / R, 0.75).error_m == pytest.approx(0.0, abs=1e-6)


def test_followable_is_half_the_altitude():
    depth = 100.0 - np.clip((S - 100.0) / 40.0, 0.0, 1.0) * 40.0       # 45°, 40 m: D = 16.9 m
    assert not error_bound(depth, DS, 10.0, G30, STIFF, 0.75).followable
    assert error_bound(depth, DS, 40.0, G30, STIFF, 0.75).followable


def test_track_profile_resamples_a_polyline():
    class Plane:
        def depth_array(self, x, y):
            return 50.0 + 0.1 * np.asarray(x) - 0.2 * np.asarray(y)
    s, d = track_profile(Plane(), np.array([[0.0, 0.0], [30.0, 40.0], [30.0, 100.0]]), ds=1.0)
    assert s[-1] == pytest.approx(110.0) and d[0] == pytest.approx(50.0)
    assert d[50] == pytest.approx(50.0 + 3.0 - 8.0) and d[-1] == pytest.approx(50.0 + 3.0 - 20.0)


def test_bad_profiles_are_refused():
    with pytest.raises(ValueError):
        error_bound(np.array([1.0, np.nan, 2.0]), DS, 10.0, G30, 0.1, 0.75)
    with pytest.raises(ValueError):
        error_bound(np.ones(10), DS, 10.0, math.radians(95.0), 0.1, 0.75)


# ---------------------------------------------------------------------------
# the vehicle's limits
# ---------------------------------------------------------------------------
def test_pitch_hold_limit_is_the_pitch_moment_balance():
    p = VehicleParams()
    u = 0.5
    th = pitch_hold_limit(p, u)
    # eq 2 pitch row in a steady climb: (z_g W - z_b B) sin th = u^2 |M_ds| delta_max
    assert (p.z_g * p.W - p.z_b * p.B) * math.sin(th) == pytest.approx(u * u * abs(p.M_ds) * p.delta_s_max)
    assert 10.5 < math.degrees(th) < 12.0                # "at 0.5 m/s the stern plane holds about 11°"
    assert pitch_hold_limit(p, 2.0) == pytest.approx(math.pi / 2)


def test_flight_path_limit_is_read_from_the_parameters():
    p = VehicleParams()
    assert vertical_limits(p, 2.0, math.radians(30.0)).gamma_max == pytest.approx(math.radians(30.0))
    assert vertical_limits(p, 2.0, math.radians(20.0)).gamma_max == pytest.approx(math.radians(20.0))
    assert vertical_limits(p, 0.5, math.radians(30.0)).gamma_max == pytest.approx(pitch_hold_limit(p, 0.5))
    weak = dataclasses.replace(p, delta_s_max=math.radians(10.0))
    assert steady_pitch_rate(weak, 2.0) < steady_pitch_rate(p, 2.0)


@pytest.mark.parametrize("u", [1.0, 2.0, 3.0])
def test_steady_pitch_rate_is_what_the_vehicle_reaches(u):
    # integrate the vehicle (eq 1-2) with the stern plane at its limit, no restoring
    # moment, the thrust holding the speed: the pitch rate settles at q_ss
    p = dataclasses.replace(VehicleParams(), z_g=0.0, z_b=0.0)
    q_ss = steady_pitch_rate(p, u)
    veh = AuvDynamics(p, VehicleInitial(z0=500.0, u0=u))
    m3 = p.m - p.Z_wdot
    for _ in range(1500):                                # 30 s
        s = veh.state
        uu, w, q = s[5], s[7], s[8]
        tau = -(p.X_u + p.X_uu * abs(uu)) * uu + m3 * w * q + 2e4 * (u - uu)
        veh.step(0.02, -p.delta_s_max, 0.0, tau)         # nose up: M_ds < 0
    q_end = abs(veh.state[8])
    assert q_end == pytest.approx(q_ss, rel=0.02)
    assert vertical_limits(p, u, G30).turn_radius == pytest.approx(u / q_ss)
