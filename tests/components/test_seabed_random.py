"""Seeded random Gaussian seabeds (terrain string ``random<n>:<seed>``)."""
from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from tfcosim_physics.seabed import (
    RANDOM_RANGES, TABLE3, GaussianSeabed, SeabedError, load_seabed, parse_random_spec,
    random_gaussian_seabed)
from tfcosim_physics.sounders import SounderArray, SounderParams


def _line_coords(f, ranges=RANDOM_RANGES):
    """(fraction along the reference line, signed offset) of a feature."""
    (xa, ya), (xb, yb) = ranges.line_start, ranges.line_end
    L = math.hypot(xb - xa, yb - ya)
    tx, ty = (xb - xa) / L, (yb - ya) / L
    dx, dy = f.x - xa, f.y - ya
    return (dx * tx + dy * ty) / L, -dx * ty + dy * tx


def test_ranges_are_around_table3():
    assert RANDOM_RANGES.height == (min(f.height for f in TABLE3), max(f.height for f in TABLE3))
    assert RANDOM_RANGES.sigma == (min(f.sigma for f in TABLE3), max(f.sigma for f in TABLE3))
    # Table 3's largest distance of a centre from the mission diagonal
    far = max(abs(_line_coords(f)[1]) for f in TABLE3)
    assert RANDOM_RANGES.offset[1] == pytest.approx(far)
    assert RANDOM_RANGES.offset[0] == pytest.approx(-far)
    assert RANDOM_RANGES.base_depth == 100.0


@pytest.mark.parametrize("seed", [0, 1, 7, 12345, 2 ** 40])
def test_features_inside_documented_ranges(seed):
    sb = random_gaussian_seabed(seed)
    assert isinstance(sb, GaussianSeabed)
    assert len(sb.features) == 7
    assert [f.name for f in sb.features] == [f"R{k}" for k in range(1, 8)]
    assert sb.name == f"random7:{seed}"
    assert sb.base_depth == RANDOM_RANGES.base_depth
    for f in sb.features:
        frac, off = _line_coords(f)
        assert -1e-9 <= frac <= 1 + 1e-9
        assert RANDOM_RANGES.offset[0] - 1e-9 <= off <= RANDOM_RANGES.offset[1] + 1e-9
        assert RANDOM_RANGES.height[0] <= f.height <= RANDOM_RANGES.height[1]
        assert RANDOM_RANGES.sigma[0] <= f.sigma <= RANDOM_RANGES.sigma[1]


def test_same_seed_same_seabed_other_seed_other_seabed():
    a, b, c = random_gaussian_seabed(42), random_gaussian_seabed(42), random_gaussian_seabed(43)
    assert a.features == b.features
    assert a.features != c.features
    x = np.linspace(-400, 400, 50)
    np.testing.assert_array_equal(a.depth_array(x, x), b.depth_array(x, x))
    assert np.max(np.abs(a.depth_array(x, x) - c.depth_array(x, x))) > 0.1


def test_stream_is_pinned():
    """The draw order is documented (fractions, offsets, heights, widths);
    a change of it would silently change every Monte Carlo seabed."""
    rng = np.random.Generator(np.random.PCG64(5))
    frac, off = rng.uniform(0, 1, 7), rng.uniform(*RANDOM_RANGES.offset, 7)
    h, s = rng.uniform(*RANDOM_RANGES.height, 7), rng.uniform(*RANDOM_RANGES.sigma, 7)
    sb = random_gaussian_seabed(5)
    for k, f in enumerate(sb.features):
        fr, o = _line_coords(f)
        assert fr == pytest.approx(frac[k], abs=1e-12)
        assert o == pytest.approx(off[k], abs=1e-9)
        assert f.height == h[k] and f.sigma == s[k]


def test_depth_is_eq23():
    sb = random_gaussian_seabed(3)
    x, y = 37.0, -12.5
    ref = 100.0 - sum(f.height * math.exp(-((x - f.x) ** 2 + (y - f.y) ** 2) / (2 * f.sigma ** 2))
                      for f in sb.features)
    assert sb.depth(x, y) == pytest.approx(ref, abs=1e-12)
    assert 100.0 - 7 * 26.0 <= sb.depth(0.0, 0.0) <= 100.0


@pytest.mark.parametrize("spec", ["random7:42", "RANDOM7:42", "  random7:42 ", "Random7: 42"])
def test_load_seabed_builds_it(spec):
    sb = load_seabed(spec)
    assert sb.features == random_gaussian_seabed(42).features
    assert sb.name == "random7:42"


def test_other_counts():
    sb = load_seabed("random3:9")
    assert len(sb.features) == 3
    assert sb.features == random_gaussian_seabed(9, n=3).features


@pytest.mark.parametrize("spec", ["random7:", "random7:abc", "random7:-1", "random0:1",
                                  "random51:1", "randomx:1", "random:1", "random7:1.5"])
def test_bad_specs_raise_one_line_error(spec):
    with pytest.raises(SeabedError) as e:
        load_seabed(spec)
    msg = str(e.value)
    assert "\n" not in msg
    assert "random" in msg


def test_bad_api_arguments():
    for seed in (-1, 1.5, True, 2 ** 63):
        with pytest.raises(SeabedError, match="seed"):
            random_gaussian_seabed(seed)
    for n in (0, 51, 2.0):
        with pytest.raises(SeabedError, match="n="):
            random_gaussian_seabed(1, n)


def test_parse_random_spec():
    assert parse_random_spec("random7:11") == (7, 11)
    assert parse_random_spec("table3") is None
    assert parse_random_spec("randomgrid.asc") is None        # a file name, not the random form
    assert parse_random_spec("/data/random7.asc") is None


def test_pickles():
    sb = random_gaussian_seabed(8)
    sb2 = pickle.loads(pickle.dumps(sb))
    assert sb2.features == sb.features and sb2.depth(1.0, 2.0) == sb.depth(1.0, 2.0)


def test_sounders_see_it():
    """The vertical beam returns the true altitude; slanted beams hit the
    surface (the hit point lies on the seabed)."""
    sb = load_seabed("random7:21")
    arr = SounderArray(SounderParams(), sb)
    for x in np.linspace(-350, 350, 15):
        z = sb.depth(x, x) - 10.0
        r = arr.measure(x, x, z, 0.0, math.pi / 4)
        assert r.valid2 and r.d2 == pytest.approx(r.h_true, abs=1e-6)
        assert r.h_true == pytest.approx(10.0, abs=1e-9)
        for d, alpha in ((r.d1, 30.0), (r.d3, 150.0)):
            a = math.radians(alpha)
            c, s = math.cos(a), math.sin(a)
            hx, hy, hz = x + d * c * math.cos(math.pi / 4), x + d * c * math.sin(math.pi / 4), z + d * s
            assert hz == pytest.approx(sb.depth(hx, hy), abs=1e-6)
