"""Echo-sounder beam width, latency and sound speed against independent calculations."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim_physics._params import ParameterError
from tfcosim_physics.seabed import FlatSeabed, PlaneSeabed, load_seabed
from tfcosim_physics.sounders import SounderArray, SounderParams, beam_direction


def _cone_over_plane(plane, x, y, z, axis, width):
    """Closed form: the shortest distance from (x, y, z) to the plane inside the
    cone of full angle ``width`` about ``axis``: D when the plane's normal
    (towards it) is inside the cone, else D / cos(gamma - width/2)."""
    n = np.array([-plane.slope_x, -plane.slope_y, 1.0])
    norm = np.linalg.norm(n)
    dist = (plane.depth(x, y) - z) / norm
    gamma = math.acos(float(np.clip(np.dot(n / norm, axis), -1.0, 1.0)))
    if gamma <= width / 2:
        return dist
    if gamma - width / 2 >= math.pi / 2:
        return math.inf       # every direction of the cone rises away from the plane
    return dist / math.cos(gamma - width / 2)


@pytest.mark.parametrize("width_deg", [5.0, 10.0, 20.0, 40.0])
def test_cone_over_a_tilted_plane_agrees_with_the_closed_form_to_1_mm(width_deg):
    rng = np.random.default_rng(int(width_deg))
    worst = 0.0
    cases = 0
    for _ in range(150):
        plane = PlaneSeabed(100.0, rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))
        x, y = rng.uniform(-50, 50, 2)
        z = plane.depth(x, y) - rng.uniform(3.0, 40.0)
        th, psi = rng.uniform(-0.4, 0.4), rng.uniform(-math.pi, math.pi)
        alphas = rng.uniform(25.0, 155.0, 3)
        p = SounderParams(alpha1_deg=alphas[0], alpha2_deg=alphas[1], alpha3_deg=alphas[2],
                          beam_width_deg=width_deg, range_max=1000.0, range_min=0.0)
        got = SounderArray(p, plane).true_ranges(x, y, z, th, psi)
        for a, r in zip(alphas, got):
            axis = np.array(beam_direction(math.radians(a), th, psi))
            want = _cone_over_plane(plane, x, y, z, axis, math.radians(width_deg))
            if want > 900.0:    # grazing or no hit: beyond the window
                assert r is None or r > 899.0
                continue
            assert r is not None
            worst = max(worst, abs(r - want))
            cases += 1
    assert cases > 300
    assert worst < 1e-3, worst


def test_cone_is_never_longer_than_the_ray_and_zero_width_is_the_ray():
    sb = load_seabed("table3")
    ray = SounderArray(SounderParams(), sb)
    zero = SounderArray(SounderParams(beam_width_deg=0.0, beam_width_deg_2=-1.0), sb)
    cone = SounderArray(SounderParams(beam_width_deg=10.0), sb)
    rng = np.random.default_rng(3)
    for _ in range(60):
        x, y = rng.uniform(-400, 400, 2)
        z = sb.depth(x, y) - rng.uniform(5.0, 30.0)
        th, psi = rng.uniform(-0.3, 0.3), rng.uniform(-3, 3)
        r0, rz, rc = (a.true_ranges(x, y, z, th, psi) for a in (ray, zero, cone))
        assert r0 == rz
        for a, b in zip(r0, rc):
            if a is not None:        # the ray's hit is inside the cone: never closer than the cone's
                assert b is not None and b <= a + 1e-9


def test_cone_reading_is_the_minimum_of_an_independent_search_on_table3():
    """Independent search: 1200 rays spread over the cone, then a Nelder-Mead
    minimisation over (angle from the axis, azimuth) from the shortest; the
    cone's reading agrees with it to 1 mm and is never longer than any ray."""
    from scipy.optimize import minimize

    sb = load_seabed("table3")
    width = math.radians(20.0)
    arr = SounderArray(SounderParams(beam_width_deg=20.0), sb)
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(3):
        x, y = rng.uniform(-300, 300, 2)
        z = sb.depth(x, y) - 12.0
        th, psi = rng.uniform(-0.2, 0.2), rng.uniform(-3, 3)
        got = arr.true_ranges(x, y, z, th, psi)
        for i, alpha in enumerate(arr._alphas):
            a = np.array(beam_direction(alpha, th, psi))
            b2 = np.array([-math.sin(psi), math.cos(psi), 0.0])
            b2 -= a * (b2 @ a)
            b2 /= np.linalg.norm(b2)
            b1 = np.cross(b2, a)

            def rng_at(v):
                rho = min(abs(v[0]), width / 2)
                e = math.cos(rho) * a + math.sin(rho) * (math.cos(v[1]) * b1 + math.sin(v[1]) * b2)
                s = sb.ray_intersect(x, y, z, *e, 100.0)
                return 1e3 if s is None else s

            grid = [(rho, phi) for rho in np.linspace(0.0, width / 2, 20)
                    for phi in np.linspace(0.0, 2 * math.pi, 60, endpoint=False)]
            values = [rng_at(v) for v in grid]
            k = int(np.argmin(values))
            assert got[i] <= values[k] + 1e-9
            ref = minimize(rng_at, grid[k], method="Nelder-Mead",
                           options={"xatol": 1e-7, "fatol": 1e-9}).fun
            worst = max(worst, abs(got[i] - min(ref, values[k])))
    assert worst < 1e-3, worst


def test_latency_delivers_the_reading_of_the_earlier_pose():
    """Straight level run at 2 m/s over a plane: the reading at t is the ping at
    t - latency - 2 d / c, from the pose interpolated at that time."""
    plane = PlaneSeabed(100.0, 0.1, 0.0)
    lat, c = 0.15, 1500.0
    arr = SounderArray(SounderParams(latency_s=lat, sound_speed=c, range_max=200.0), plane)
    ref = SounderArray(SounderParams(range_max=200.0), plane)
    arr.measure(0.0, 0.0, 70.0, 0.0, 0.0)
    r = arr.measure(1.0, 0.0, 70.0, 0.0, 0.0, dt=0.5)
    r = arr.measure(2.0, 0.0, 70.0, 0.0, 0.0, dt=0.5)
    # independent: solve t_p = 1 - lat - 2 max_i d_i(x(t_p)) / c with x(t) = 2 t
    tp = 1.0 - lat
    for _ in range(50):
        d = ref.true_ranges(2.0 * tp, 0.0, 70.0, 0.0, 0.0)
        tp = 1.0 - lat - 2.0 * max(d) / c
    d = ref.true_ranges(2.0 * tp, 0.0, 70.0, 0.0, 0.0)
    assert r.age == pytest.approx(1.0 - tp, abs=2e-4)
    for got, want in zip((r.d1, r.d2, r.d3), d):
        assert got == pytest.approx(want, abs=2e-4 * 2.0 * 0.1 + 1e-6)
    # the truth outputs stay at the current pose
    assert r.h_true == pytest.approx(plane.depth(2.0, 0.0) - 70.0)


def test_zero_latency_and_unit_scale_keep_the_instantaneous_reading():
    sb = load_seabed("table3")
    a = SounderArray(SounderParams(), sb)
    b = SounderArray(SounderParams(sound_speed=1480.0, sound_speed_scale=1.0, latency_s=0.0), sb)
    for k in range(20):
        pose = (-300.0 + 5 * k, -300.0 + 5 * k, 60.0, 0.01 * k, 0.78)
        ra, rb = a.measure(*pose), b.measure(*pose, dt=0.5)
        assert ra == rb and ra.age == 0.0


def test_sound_speed_scale_scales_the_ranges():
    sb = FlatSeabed(100.0)
    a = SounderArray(SounderParams(sound_speed_scale=1.02), sb).measure(0.0, 0.0, 90.0, 0.0, 0.0)
    assert a.d2 == pytest.approx(10.0 * 1.02, abs=1e-12)
    assert a.d1 == pytest.approx(1.02 * 10.0 / math.sin(math.radians(30.0)), rel=1e-12)
    # the window applies to the reported range
    b = SounderArray(SounderParams(sound_speed_scale=1.2, range_max=11.0), sb).measure(0.0, 0.0, 90.0, 0.0, 0.0)
    assert not b.valid2


@pytest.mark.parametrize("name, value", [("beam_width_deg", -1.0), ("beam_width_deg", 90.0),
                                         ("beam_width_deg_2", 95.0), ("latency_s", -0.1),
                                         ("latency_s", 5.0), ("sound_speed", 0.0),
                                         ("sound_speed_scale", 0.0), ("beam_width_deg_1", math.nan)])
def test_bad_parameters_are_refused_naming_the_parameter(name, value):
    with pytest.raises(ParameterError, match=name):
        SounderParams(**{name: value})


def test_per_beam_widths_override_the_common_one():
    p = SounderParams(beam_width_deg=10.0, beam_width_deg_2=0.0, beam_width_deg_3=20.0)
    assert p.beam_widths_rad == pytest.approx((math.radians(10.0), 0.0, math.radians(20.0)))
