"""Echo-sounder array: closed-form ray geometry, validity, noise and faults."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from tfcosim_physics._params import ParameterError, fields_with_meta
from tfcosim_physics.seabed import (
    FlatSeabed, GaussianSeabed, GridSeabed, PlaneSeabed, SeabedOutOfBounds, load_seabed)
from tfcosim_physics.sounders import SounderArray, SounderParams, SounderReading, beam_direction


def _direction_by_rotation(alpha, theta, psi):
    """Independent beam direction: R_z(psi) R_y(theta) (cos a, 0, sin a) (SNAME)."""
    ry = np.array([[math.cos(theta), 0.0, math.sin(theta)],
                   [0.0, 1.0, 0.0],
                   [-math.sin(theta), 0.0, math.cos(theta)]])
    rz = np.array([[math.cos(psi), -math.sin(psi), 0.0],
                   [math.sin(psi), math.cos(psi), 0.0],
                   [0.0, 0.0, 1.0]])
    return rz @ ry @ np.array([math.cos(alpha), 0.0, math.sin(alpha)])


def _plane_range(plane, x, y, z, e):
    """Closed-form distance along unit ray e to the plane, or None."""
    den = e[2] - plane.slope_x * e[0] - plane.slope_y * e[1]
    if den <= 0:
        return None
    return (plane.depth(x, y) - z) / den


def _ranges(r: SounderReading):
    return (r.d1, r.d2, r.d3), (r.valid1, r.valid2, r.valid3)


# ---------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------
def test_beam_direction_matches_rotation_matrices():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a = math.radians(rng.uniform(1, 179))
        th, psi = rng.uniform(-1.2, 1.2), rng.uniform(-math.pi, math.pi)
        np.testing.assert_allclose(beam_direction(a, th, psi),
                                   _direction_by_rotation(a, th, psi), atol=1e-14)
    # nose up turns the forward beam towards the horizon: smaller down component
    assert beam_direction(math.radians(30), 0.2, 0.0)[2] < math.sin(math.radians(30))


def test_vertical_beam_over_flat_gives_exactly_the_altitude():
    sb = FlatSeabed(100.0)
    arr = SounderArray(SounderParams(), sb)
    for z, psi in [(90.0, 0.0), (87.3, 1.1), (42.125, -2.5)]:
        r = arr.measure(12.0, -7.0, z, 0.0, psi)
        assert r.valid2 and r.d2 == 100.0 - z
        assert r.h_true == 100.0 - z and r.seabed_depth == 100.0


@pytest.mark.parametrize("seed", range(6))
def test_flat_seabed_ranges_closed_form(seed):
    rng = np.random.default_rng(seed)
    sb = FlatSeabed(rng.uniform(30, 150))
    p = SounderParams(alpha1_deg=rng.uniform(10, 80), alpha3_deg=rng.uniform(100, 170),
                      range_min=0.0, range_max=1000.0)
    arr = SounderArray(p, sb)
    for _ in range(40):
        x, y = rng.uniform(-500, 500, 2)
        h = rng.uniform(1, 40)
        th, psi = rng.uniform(-0.4, 0.4), rng.uniform(-math.pi, math.pi)
        d, v = _ranges(arr.measure(x, y, sb.depth0 - h, th, psi))
        for alpha, di, vi in zip((p.alpha1_deg, p.alpha2_deg, p.alpha3_deg), d, v):
            s = math.sin(math.radians(alpha) - th)
            assert vi == (s > 0 and h / s <= p.range_max)
            if vi:
                assert di == pytest.approx(h / s, abs=1e-6)
                assert di * s == pytest.approx(h, abs=1e-6)      # h = d sin(alpha - theta)


@pytest.mark.parametrize("seed", range(8))
def test_inclined_plane_ranges_closed_form(seed):
    rng = np.random.default_rng(100 + seed)
    plane = PlaneSeabed(80.0, *rng.uniform(-0.45, 0.45, 2))
    assert plane.slope_x != 0 and plane.slope_y != 0
    p = SounderParams(range_min=0.0, range_max=300.0)
    arr = SounderArray(p, plane)
    n_checked = 0
    for _ in range(40):
        x, y = rng.uniform(-100, 100, 2)
        z = plane.depth(x, y) - rng.uniform(2, 30)
        th = rng.uniform(-0.5, 0.5)
        while abs(th) < 0.05:
            th = rng.uniform(-0.5, 0.5)
        psi = rng.uniform(-math.pi, math.pi)
        d, v = _ranges(arr.measure(x, y, z, th, psi))
        for alpha, di, vi in zip(p.alphas_rad, d, v):
            e = _direction_by_rotation(alpha, th, psi)
            ref = _plane_range(plane, x, y, z, e)
            if ref is not None and ref <= p.range_max:
                assert vi
                assert di == pytest.approx(ref, abs=1e-6)
                n_checked += 1
            else:
                assert not vi and di == 0.0
    assert n_checked > 60


def test_range_max_and_upward_beams_are_invalid():
    sb = FlatSeabed(100.0)
    arr = SounderArray(SounderParams(range_max=30.0), sb)
    # altitude 20: the 90 deg beam sees 20 m; the 30/150 deg beams need 40 m > 30
    d, v = _ranges(arr.measure(0.0, 0.0, 80.0, 0.0, 0.0))
    assert v == (False, True, False) and d == (0.0, 20.0, 0.0)
    # nose up 40 deg: the 30 deg beam points 10 deg above the horizon
    d, v = _ranges(arr.measure(0.0, 0.0, 95.0, math.radians(40.0), 0.0))
    assert not v[0] and d[0] == 0.0
    # exactly at range_max is still valid
    d, v = _ranges(arr.measure(0.0, 0.0, 70.0, 0.0, 0.0))
    assert v[1] and d[1] == 30.0


def test_range_min_blanks_short_returns():
    sb = FlatSeabed(100.0)
    arr = SounderArray(SounderParams(range_min=0.5), sb)
    d, v = _ranges(arr.measure(0.0, 0.0, 99.7, 0.0, 0.0))     # altitude 0.3
    assert not v[1] and d[1] == 0.0                           # 0.3 < 0.5
    assert v[0] and d[0] == pytest.approx(0.6, abs=1e-9)      # 0.3 / sin 30
    assert v[2] and d[2] == pytest.approx(0.6, abs=1e-9)
    # the geometric ranges, before the window, are still available
    t = arr.true_ranges(0.0, 0.0, 99.7, 0.0, 0.0)
    assert t[1] == pytest.approx(0.3, abs=1e-12) and t[0] == pytest.approx(0.6, abs=1e-9)


def test_vehicle_below_or_on_seabed_gives_no_returns():
    sb = PlaneSeabed(50.0, 0.1, 0.0)
    arr = SounderArray(SounderParams(), sb)
    for z in (sb.depth(3.0, 4.0) + 2.0, sb.depth(3.0, 4.0)):
        r = arr.measure(3.0, 4.0, z, 0.0, 0.3)
        assert (r.valid1, r.valid2, r.valid3) == (False, False, False)
        assert (r.d1, r.d2, r.d3) == (0.0, 0.0, 0.0)
    r = arr.measure(3.0, 4.0, sb.depth(3.0, 4.0) + 2.0, 0.0, 0.3)
    assert r.h_true == pytest.approx(-2.0, abs=1e-12)


# ---------------------------------------------------------------------------
# first intersection, not the seabed below a guessed point
# ---------------------------------------------------------------------------
def _first_root_reference(sb, x, y, z, e, s_max):
    """Dense sampling (1 cm) plus brentq, written independently."""
    s = np.linspace(0.0, s_max, int(s_max / 0.01) + 1)
    f = z + s * e[2] - sb.depth_array(x + s * e[0], y + s * e[1])
    k = int(np.argmax(f >= 0))
    assert f[k] >= 0 and k > 0
    g = lambda t: z + t * e[2] - sb.depth(x + t * e[0], y + t * e[1])
    return brentq(g, s[k - 1], s[k], xtol=1e-12)


def test_first_hit_on_the_near_flank_of_a_bump():
    # flat at 100 m; the 30 deg beam from 20 m altitude would meet the flat
    # floor at 40 m slant (x = 34.6 m), but a bump centred at x = 20 m
    # (top at 88 m, the ray passes there at 91.5 m) is in the way.
    sb = GaussianSeabed(100.0, [(20.0, 0.0, 12.0, 4.0)])
    arr = SounderArray(SounderParams(), sb)
    r = arr.measure(0.0, 0.0, 80.0, 0.0, 0.0)
    e = beam_direction(math.radians(30.0), 0.0, 0.0)
    ref = _first_root_reference(sb, 0.0, 0.0, 80.0, e, 100.0)
    assert r.valid1 and r.d1 == pytest.approx(ref, abs=1e-6)
    x_hit = r.d1 * e[0]
    assert x_hit < 20.0                              # near flank, before the crest
    assert r.d1 < 30.0                               # far shorter than the flat-floor 40 m
    # the naive estimate (altitude below the vehicle / sin alpha) is 40 m, and the
    # seabed below that point is the flat floor, not where the beam returns
    assert abs(r.d1 - 20.0 / math.sin(math.radians(30.0))) > 10.0
    # the beam really is above the seabed all the way to the hit
    s = np.linspace(0.0, r.d1, 2000)[:-1]
    assert np.all(80.0 + s * e[2] < sb.depth_array(s * e[0], s * e[1]))


@pytest.mark.parametrize("height, hits_bump", [(8.3629, False), (8.3740, True)])
def test_ray_grazing_a_narrow_bump(height, hits_bump):
    """A ray passing ~1 cm above a crest sees the floor behind it; one dipping
    ~1 mm into it returns from the bump (both closer than ray_spacing)."""
    sb = GaussianSeabed(100.0, [(20.0, 0.0, height, 2.0)])
    e = beam_direction(math.radians(30.0), 0.0, 0.0)
    s = np.linspace(0.0, 39.9, 400001)
    clearance = sb.depth_array(s * e[0], 0.0) - (80.0 + s * e[2])
    # the premise, checked independently: the closest approach
    if hits_bump:
        assert -2e-3 < clearance.min() < 0.0
    else:
        assert 0.0 < clearance.min() < 2e-2
    r = SounderArray(SounderParams(), sb).measure(0.0, 0.0, 80.0, 0.0, 0.0)
    assert r.valid1
    assert r.d1 == pytest.approx(_first_root_reference(sb, 0.0, 0.0, 80.0, e, 100.0),
                                 abs=1e-6)
    if hits_bump:
        assert abs(r.d1 * e[0] - 20.0) < 1.0       # at the crest, not the floor
    else:
        assert r.d1 == pytest.approx(40.0, abs=1e-6)   # flat floor: 20 m / sin 30


@pytest.mark.parametrize("name", ["table3", "profile2d"])
def test_builtin_terrains_first_hits_match_dense_reference(name):
    sb = load_seabed(name)
    arr = SounderArray(SounderParams(range_max=100.0), sb)
    rng = np.random.default_rng(21)
    n = 0
    for _ in range(40):
        if name == "table3":
            x, y = rng.uniform(-450, 450, 2)
            psi = rng.uniform(-math.pi, math.pi)
        else:
            x, y, psi = rng.uniform(480, 980), 0.0, rng.choice([0.0, math.pi])
        z = sb.depth(x, y) - rng.uniform(3, 20)
        th = rng.uniform(-0.35, 0.35)
        d, v = _ranges(arr.measure(x, y, z, th, psi))
        for alpha, di, vi in zip(arr.params.alphas_rad, d, v):
            if not vi:
                continue
            e = beam_direction(alpha, th, psi)
            assert di == pytest.approx(_first_root_reference(sb, x, y, z, e, di + 0.5),
                                       abs=1e-6)
            n += 1
    assert n > 80


# ---------------------------------------------------------------------------
# gridded seabed
# ---------------------------------------------------------------------------
def _plane_grid():
    x = np.linspace(0.0, 100.0, 51)
    y = np.linspace(0.0, 60.0, 31)
    X, Y = np.meshgrid(x, y, indexing="ij")
    plane = PlaneSeabed(70.0, 0.15, -0.1)
    return GridSeabed(x, y, plane.depth_array(X, Y)), plane


def test_grid_ranges_match_the_plane_it_samples():
    grid, plane = _plane_grid()
    arr = SounderArray(SounderParams(range_min=0.0), grid)
    rng = np.random.default_rng(3)
    n = 0
    for _ in range(60):
        x, y = rng.uniform(30, 70, 1)[0], rng.uniform(20, 40, 1)[0]
        z = plane.depth(x, y) - rng.uniform(2, 10)
        th, psi = rng.uniform(-0.3, 0.3), rng.uniform(-math.pi, math.pi)
        d, v = _ranges(arr.measure(x, y, z, th, psi))
        for alpha, di, vi in zip(arr.params.alphas_rad, d, v):
            e = _direction_by_rotation(alpha, th, psi)
            ref = _plane_range(plane, x, y, z, e)
            px, py = x + ref * e[0], y + ref * e[1]
            inside = 0 <= px <= 100 and 0 <= py <= 60
            if inside:
                assert vi and di == pytest.approx(ref, abs=1e-6)
                n += 1
            else:
                assert not vi
    assert n > 100


def test_grid_ray_leaving_the_grid_is_no_return_and_outside_raises():
    grid, plane = _plane_grid()
    arr = SounderArray(SounderParams(), grid)
    # near the north edge, heading north: the forward beam leaves the grid
    z = plane.depth(98.0, 30.0) - 10.0
    r = arr.measure(98.0, 30.0, z, 0.0, 0.0)
    assert not r.valid1 and r.d1 == 0.0
    assert r.valid2 and r.valid3
    with pytest.raises(SeabedOutOfBounds, match="outside the grid"):
        arr.measure(120.0, 30.0, 50.0, 0.0, 0.0)


# ---------------------------------------------------------------------------
# noise, dropout, faults, determinism
# ---------------------------------------------------------------------------
def _track(arr, n=300):
    out = []
    for k in range(n):
        out.append(arr.measure(1.0 * k, 0.5 * k, 88.0 - 0.01 * k, 0.05 * math.sin(k),
                               0.3))
    return out


def test_same_seed_same_sequence_different_seed_different():
    sb = load_seabed("table3")
    p = SounderParams(noise_std=0.3, dropout_prob=0.2, spike_prob=0.05, seed=7)
    a = _track(SounderArray(p, sb))
    b = _track(SounderArray(p, sb))
    c = _track(SounderArray(dataclasses.replace(p, seed=8), sb))
    assert a == b
    assert a != c
    arr = SounderArray(p, sb)
    first = _track(arr, 50)
    arr.reset()
    assert _track(arr, 50) == first


def test_random_draws_do_not_depend_on_which_beams_hit():
    sb = FlatSeabed(100.0)
    p = SounderParams(noise_std=0.5, seed=3, range_max=30.0)
    near = SounderArray(p, sb)       # altitude 10: all three beams hit
    far = SounderArray(p, sb)        # altitude 20: only the middle beam hits
    for _ in range(100):
        rn = near.measure(0.0, 0.0, 90.0, 0.0, 0.0)
        rf = far.measure(0.0, 0.0, 80.0, 0.0, 0.0)
        assert rn.valid1 and not rf.valid1
        assert rn.d2 - 10.0 == pytest.approx(rf.d2 - 20.0, abs=1e-12)


def test_noise_statistics():
    sb = FlatSeabed(100.0)
    arr = SounderArray(SounderParams(noise_std=0.25, seed=1), sb)
    err = np.array([[r.d1 - 20.0, r.d2 - 10.0, r.d3 - 20.0]
                    for r in (arr.measure(0.0, 0.0, 90.0, 0.0, 0.0) for _ in range(3000))])
    n = err.size
    assert abs(err.mean()) < 4 * 0.25 / math.sqrt(n)
    assert err.std() == pytest.approx(0.25, rel=4 / math.sqrt(2 * n))


def test_dropout_fraction_is_close_to_the_probability():
    sb = FlatSeabed(100.0)
    q = 0.3
    arr = SounderArray(SounderParams(dropout_prob=q, seed=5), sb)
    n = 4000
    valid = np.array([[r.valid1, r.valid2, r.valid3]
                      for r in (arr.measure(0.0, 0.0, 90.0, 0.0, 0.0) for _ in range(n))])
    frac = 1.0 - valid.mean(axis=0)
    tol = 4 * math.sqrt(q * (1 - q) / n)
    assert np.all(np.abs(frac - q) < tol)
    # beams drop out independently: both-out rate ~ q^2
    both = np.mean(~valid[:, 0] & ~valid[:, 1])
    assert both == pytest.approx(q * q, abs=4 * math.sqrt(q * q * (1 - q * q) / n))
    # dropped beams report 0.0
    arr2 = SounderArray(SounderParams(dropout_prob=1.0), sb)
    r = arr2.measure(0.0, 0.0, 90.0, 0.0, 0.0)
    assert (r.valid1, r.valid2, r.valid3, r.d1, r.d2, r.d3) == (False,) * 3 + (0.0,) * 3


def test_multipath_spikes_stay_within_spike_range_and_window():
    sb = FlatSeabed(100.0)
    arr = SounderArray(SounderParams(spike_prob=1.0, spike_range=4.0, seed=2), sb)
    dev = np.array([arr.measure(0.0, 0.0, 90.0, 0.0, 0.0).d2 - 10.0 for _ in range(2000)])
    assert np.all(np.abs(dev) <= 4.0)
    assert dev.min() < -3.5 and dev.max() > 3.5          # both shorter and longer
    assert abs(dev.mean()) < 0.2                          # uniform in +-4 m
    # clipped into [range_min, range_max]
    arr = SounderArray(SounderParams(spike_prob=1.0, spike_range=50.0, seed=2), sb)
    for _ in range(200):
        r = arr.measure(0.0, 0.0, 90.0, 0.0, 0.0)
        assert 0.5 <= r.d2 <= 100.0 and r.valid2


def test_stuck_beam_repeats_its_first_valid_reading():
    sb = FlatSeabed(100.0)
    arr = SounderArray(SounderParams(stuck_beam=2), sb)
    r0 = arr.measure(0.0, 0.0, 150.0, 0.0, 0.0)          # below seabed: nothing yet
    assert not r0.valid2
    r1 = arr.measure(0.0, 0.0, 90.0, 0.0, 0.0)
    assert r1.valid2 and r1.d2 == 10.0
    for z in (85.0, 70.0, 99.0, 150.0):
        r = arr.measure(0.0, 0.0, z, 0.0, 0.0)
        assert r.valid2 and r.d2 == 10.0
        if z < 100.0:
            assert r.valid1 == ((100.0 - z) / 0.5 <= 100.0)
    arr.reset()
    assert arr.measure(0.0, 0.0, 80.0, 0.0, 0.0).d2 == 20.0


# ---------------------------------------------------------------------------
# parameters
# ---------------------------------------------------------------------------
def test_defaults_and_metadata():
    p = SounderParams()
    assert (p.alpha1_deg, p.alpha2_deg, p.alpha3_deg) == (30.0, 90.0, 150.0)
    assert (p.range_min, p.range_max, p.noise_std, p.dropout_prob, p.seed) == (
        0.5, 100.0, 0.0, 0.0, 0)
    assert (p.spike_prob, p.stuck_beam) == (0.0, 0)
    names = [f.name for f in fields_with_meta(p)]
    assert names == [f.name for f in dataclasses.fields(p)]
    assert names[:8] == ["alpha1_deg", "alpha2_deg", "alpha3_deg", "range_min",
                         "range_max", "noise_std", "dropout_prob", "seed"]
    for f in fields_with_meta(p):
        assert f.metadata["description"]


@pytest.mark.parametrize("name, value", [
    ("alpha1_deg", 0.0), ("alpha1_deg", 180.0), ("alpha2_deg", -5.0),
    ("alpha3_deg", 181.0), ("alpha3_deg", float("nan")),
    ("range_min", -0.1), ("range_max", 0.5), ("range_max", float("inf")),
    ("noise_std", -1.0), ("dropout_prob", 1.5), ("dropout_prob", -0.1),
    ("seed", -1), ("seed", 1.5), ("seed", True), ("spike_prob", 2.0),
    ("spike_range", -3.0), ("stuck_beam", 4), ("stuck_beam", -1), ("stuck_beam", 1.0),
])
def test_parameter_validation_names_the_parameter(name, value):
    with pytest.raises(ParameterError) as exc:
        SounderParams(**{name: value})
    assert exc.value.name == name
    assert name in str(exc.value)


@pytest.mark.parametrize("name, boundary, beyond", [
    ("alpha1_deg", 0.001, 0.0), ("alpha3_deg", 179.999, 180.0), ("range_min", 0.0, -1e-12),
    ("dropout_prob", 1.0, 1.0 + 1e-12), ("dropout_prob", 0.0, -1e-12), ("spike_prob", 1.0, 1.0 + 1e-12),
    ("seed", 2 ** 31 - 1, 2 ** 31), ("seed", 0, -1), ("stuck_beam", 3, 4), ("stuck_beam", 0, -1),
])
def test_boundary_values_are_accepted(name, boundary, beyond):
    """The last value inside each range is accepted and kept as given; the
    next one outside is refused, naming the parameter (so the boundary is
    exactly where the table says, not one step inside or outside)."""
    p = SounderParams(**{name: boundary})
    assert getattr(p, name) == boundary
    assert type(getattr(p, name)) is type(boundary)
    with pytest.raises(ParameterError) as exc:
        SounderParams(**{name: beyond})
    assert exc.value.name == name


def test_all_boundary_values_together_are_accepted():
    p = SounderParams(alpha1_deg=0.001, alpha3_deg=179.999, range_min=0.0,
                      dropout_prob=1.0, spike_prob=1.0, seed=2 ** 31 - 1, stuck_beam=3)
    assert (p.alpha1_deg, p.alpha3_deg, p.range_min, p.dropout_prob, p.spike_prob, p.seed, p.stuck_beam) \
        == (0.001, 179.999, 0.0, 1.0, 1.0, 2 ** 31 - 1, 3)
    assert p.alphas_rad == pytest.approx((math.radians(0.001), math.radians(90.0), math.radians(179.999)))
