"""Seabed models: closed forms, file round trips, error messages."""
from __future__ import annotations

import math
import pickle

import h5netcdf
import numpy as np
import pytest

from tfcosim_physics.seabed import (
    PROFILE2D_LENGTH, PROFILE2D_SEGMENTS, TABLE3, TABLE3_BASE_DEPTH, GaussianFeature,
    GaussianSeabed, GridSeabed, PlaneSeabed, SeabedError, SeabedOutOfBounds, load_seabed,
    save_esri_ascii)


# ---------------------------------------------------------------------------
# Gaussian / Table 3
# ---------------------------------------------------------------------------
def test_table3_matches_paper_columns():
    # Table 3 as printed: rows East, North, Height, Cov for GF1..GF7
    east = [-400, 0, 0, 0, 200, 200, 400]
    north = [0, -400, -300, 0, 0, 200, 200]
    height = [25, 18, 15, 26, 18, 23, 21]
    cov = [120, 90, 60, 60, 35, 40, 50]
    assert [f.name for f in TABLE3] == [f"GF{k}" for k in range(1, 8)]
    assert [f.x for f in TABLE3] == north      # x is north
    assert [f.y for f in TABLE3] == east       # y is east
    assert [f.height for f in TABLE3] == height
    assert [f.sigma for f in TABLE3] == cov
    assert TABLE3_BASE_DEPTH == 100.0


def _table3_depth_reference(x, y):
    """Eq 23 written out independently from the paper's columns."""
    east = np.array([-400, 0, 0, 0, 200, 200, 400.0])
    north = np.array([0, -400, -300, 0, 0, 200, 200.0])
    height = np.array([25, 18, 15, 26, 18, 23, 21.0])
    cov = np.array([120, 90, 60, 60, 35, 40, 50.0])
    r2 = (x - north) ** 2 + (y - east) ** 2
    return 100.0 - np.sum(height * np.exp(-r2 / (2 * cov ** 2)))


@pytest.mark.parametrize("k", range(7))
def test_gaussian_value_at_each_peak_centre(k):
    sb = load_seabed("table3")
    f = TABLE3[k]
    others = sum(g.height * math.exp(-((f.x - g.x) ** 2 + (f.y - g.y) ** 2)
                                     / (2 * g.sigma ** 2))
                 for j, g in enumerate(TABLE3) if j != k)
    expected = TABLE3_BASE_DEPTH - f.height - others
    assert sb.depth(f.x, f.y) == pytest.approx(expected, abs=1e-12)
    assert sb.depth(f.x, f.y) == pytest.approx(_table3_depth_reference(f.x, f.y), abs=1e-12)
    # elevation raises the seabed
    assert sb.depth(f.x, f.y) < TABLE3_BASE_DEPTH - f.height + 1e-12


def test_table3_start_is_submerged():
    sb = load_seabed("table3")
    d0 = sb.depth(-400.0, -400.0)
    assert d0 == pytest.approx(_table3_depth_reference(-400.0, -400.0), abs=1e-12)
    assert d0 - 40.0 > 50.0          # start 40 m above the seabed, > 50 m deep


def test_gaussian_sigma_is_cov():
    # one feature: at r = sigma the elevation is h * exp(-1/2)
    sb = GaussianSeabed(50.0, [(10.0, -5.0, 4.0, 7.0)])
    assert sb.depth(17.0, -5.0) == pytest.approx(50.0 - 4.0 * math.exp(-0.5), abs=1e-14)
    assert sb.depth(10.0, 2.0) == pytest.approx(50.0 - 4.0 * math.exp(-0.5), abs=1e-14)


def test_gaussian_rejects_bad_features():
    with pytest.raises(SeabedError, match="sigma"):
        GaussianSeabed(100.0, [(0.0, 0.0, 5.0, 0.0)])
    with pytest.raises(SeabedError, match="x, y, height, sigma"):
        GaussianSeabed(100.0, [(0.0, 0.0, 5.0)])
    with pytest.raises(SeabedError, match="base_depth"):
        GaussianSeabed(float("nan"), TABLE3)


# ---------------------------------------------------------------------------
# gradients and vectorised depth for every analytic source
# ---------------------------------------------------------------------------
def _random_gaussian():
    rng = np.random.default_rng(11)
    feats = [GaussianFeature(f"g{k}", *rng.uniform(-50, 50, 2), rng.uniform(-8, 12),
                             rng.uniform(3, 20)) for k in range(5)]
    return GaussianSeabed(60.0, feats)


SOURCES = {
    "table3": lambda: load_seabed("table3"),
    "gaussian_random": _random_gaussian,
    "profile2d": lambda: load_seabed("profile2d"),
    "plane": lambda: PlaneSeabed(40.0, 0.12, -0.31),
    "flat": lambda: load_seabed("flat"),
}


def _sample_points(name, n, rng):
    if name == "profile2d":
        x = np.concatenate([rng.uniform(-50, PROFILE2D_LENGTH + 50, n - 20),
                            rng.uniform(940, 960, 20)])          # the step
        return x, rng.uniform(-100, 100, n)
    return rng.uniform(-600, 600, n), rng.uniform(-600, 600, n)


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_gradient_matches_central_differences(name):
    sb = SOURCES[name]()
    rng = np.random.default_rng(5)
    xs, ys = _sample_points(name, 200, rng)
    h = 1e-4
    for x, y in zip(xs, ys):
        gx, gy = sb.gradient(x, y)
        fx = (sb.depth(x + h, y) - sb.depth(x - h, y)) / (2 * h)
        fy = (sb.depth(x, y + h) - sb.depth(x, y - h)) / (2 * h)
        assert gx == pytest.approx(fx, abs=2e-7)
        assert gy == pytest.approx(fy, abs=2e-7)
        d, gx2, gy2 = sb.depth_and_gradient(x, y)
        assert (d, gx2, gy2) == (sb.depth(x, y), gx, gy) or (
            abs(d - sb.depth(x, y)) < 1e-12 and gx2 == gx and gy2 == gy)


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_depth_array_equals_scalar_depth(name):
    sb = SOURCES[name]()
    rng = np.random.default_rng(6)
    xs, ys = _sample_points(name, 300, rng)
    arr = sb.depth_array(xs.reshape(20, 15), ys.reshape(20, 15))
    assert arr.shape == (20, 15)
    ref = np.array([sb.depth(x, y) for x, y in zip(xs, ys)]).reshape(20, 15)
    np.testing.assert_allclose(arr, ref, rtol=0, atol=1e-11)


@pytest.mark.parametrize("name", ["table3", "gaussian_random", "profile2d"])
def test_slope_and_curvature_bounds_hold(name):
    """The ray cast relies on these being true upper bounds."""
    sb = SOURCES[name]()
    rng = np.random.default_rng(8)
    xs, ys = _sample_points(name, 4000, rng)
    h = 1e-3
    worst_slope = 0.0
    worst_curv = 0.0
    for x, y in zip(xs, ys):
        gx, gy = sb.gradient(x, y)
        worst_slope = max(worst_slope, math.hypot(gx, gy))
        # Hessian by differences of the analytic gradient
        gxp, gyp = sb.gradient(x + h, y)
        gxm, gym = sb.gradient(x - h, y)
        gxq, gyq = sb.gradient(x, y + h)
        gxn, gyn = sb.gradient(x, y - h)
        hxx = (gxp - gxm) / (2 * h)
        hyy = (gyq - gyn) / (2 * h)
        hxy = 0.5 * ((gyp - gym) + (gxq - gxn)) / (2 * h)
        norm = np.linalg.norm(np.array([[hxx, hxy], [hxy, hyy]]), 2)
        worst_curv = max(worst_curv, norm)
        local = sb.curvature_bound(x - 0.5, x + 0.5, y - 0.5, y + 0.5)
        assert norm <= local * (1 + 1e-5) + 1e-9
    assert worst_slope <= sb.max_slope
    assert worst_curv <= sb.max_curvature * (1 + 1e-5)


# ---------------------------------------------------------------------------
# Profile2D
# ---------------------------------------------------------------------------
def _profile_samples(step=0.01):
    sb = load_seabed("profile2d")
    x = np.arange(-20.0, PROFILE2D_LENGTH + 20.0, step)
    return sb, x, sb.depth_array(x, 0.0)


def test_profile2d_segment_table_is_contiguous():
    segs = PROFILE2D_SEGMENTS
    assert segs[0].x_start == 0.0
    assert segs[-1].x_end == PROFILE2D_LENGTH
    for a, b in zip(segs, segs[1:]):
        assert a.x_end == b.x_start
        assert a.x_end > a.x_start
    kinds = [s.kind for s in segs]
    for kind in ("flat", "gentle_up", "gentle_down", "ridge", "canyon", "step"):
        assert kind in kinds
    assert kinds[0] == "flat" and kinds[-1] == "flat"
    assert kinds.index("ridge") < kinds.index("canyon") < kinds.index("step")
    assert load_seabed("profile2d").segments == segs


def test_profile2d_is_continuous_with_continuous_slope():
    sb, x, d = _profile_samples(0.01)
    g = np.array([sb.gradient(v, 0.0)[0] for v in x[::10]])
    # Lipschitz continuity of depth and of slope at the sampling scale
    assert np.max(np.abs(np.diff(d))) <= sb.max_slope * 0.01 * (1 + 1e-9)
    assert np.max(np.abs(np.diff(g))) <= sb.max_curvature * 0.1 * (1 + 1e-9)
    # the profile ignores y
    for v in (10.0, 555.0, 950.3):
        assert sb.depth(v, -300.0) == sb.depth(v, 0.0) == sb.depth(v, 812.0)


def _max_slope_deg(sb, x0, x1, n=20001):
    xs = np.linspace(x0, x1, n)
    return max(abs(math.degrees(math.atan(sb.gradient(v, 0.0)[0]))) for v in xs)


def test_profile2d_slopes_and_heights_as_documented():
    sb, x, d = _profile_samples(0.01)
    seg = {s.kind: s for s in PROFILE2D_SEGMENTS if s.kind != "flat"}
    # flat start: the base depth in the first 100 m (corner smoothing < 0.1 mm)
    assert np.all(np.abs(d[(x >= 0) & (x <= 100)] - 100.0) < 1e-4)
    assert np.all(np.abs(d[x <= 50] - 100.0) < 1e-9)
    # gentle slopes: a few degrees
    for kind in ("gentle_up", "gentle_down"):
        s = seg[kind]
        assert 2.9 <= _max_slope_deg(sb, s.x_start, s.x_end, 3001) <= 3.01
    # ridge: flanks 20..25 deg, about 20 m high
    s = seg["ridge"]
    assert 20.0 <= _max_slope_deg(sb, s.x_start, s.x_end, 5001) <= 25.0
    top = d[(x >= s.x_start) & (x <= s.x_end)].min()
    assert 19.0 <= 100.0 - top <= 20.5
    # canyon: ~15 m deep, flanks ~20 deg
    s = seg["canyon"]
    assert 19.0 <= _max_slope_deg(sb, s.x_start, s.x_end, 5001) <= 20.01
    bottom = d[(x >= s.x_start) & (x <= s.x_end)].max()
    assert 13.5 <= bottom - 100.0 <= 15.0
    # step: 6 m rise, most of it within ~3 m
    s = seg["step"]
    before, after = sb.depth(s.x_start, 0.0), sb.depth(s.x_end, 0.0)
    assert before - after == pytest.approx(6.0, abs=0.01)
    xc = 0.5 * (s.x_start + s.x_end)
    assert sb.depth(xc - 1.5, 0.0) - sb.depth(xc + 1.5, 0.0) >= 0.75 * 6.0
    assert 55.0 <= _max_slope_deg(sb, s.x_start, s.x_end, 5001) <= 70.0
    # flat end
    assert np.all(np.abs(d[(x >= 1000) & (x <= PROFILE2D_LENGTH)] - 94.0) < 1e-6)
    # interiors of flat segments are flat (corners are smoothed over ~3 widths)
    for f in PROFILE2D_SEGMENTS:
        if f.kind == "flat" and f.x_end - f.x_start > 80:
            assert _max_slope_deg(sb, f.x_start + 30, f.x_end - 30, 2001) < 0.05


# ---------------------------------------------------------------------------
# grids
# ---------------------------------------------------------------------------
def _plane_grid(nx=21, ny=17, d0=50.0, sx=0.07, sy=-0.13):
    x = np.linspace(-100.0, 100.0, nx)
    y = np.linspace(300.0, 460.0, ny)
    X, Y = np.meshgrid(x, y, indexing="ij")
    return GridSeabed(x, y, d0 + sx * X + sy * Y), PlaneSeabed(d0, sx, sy)


def test_grid_bilinear_reproduces_plane_exactly():
    grid, plane = _plane_grid()
    rng = np.random.default_rng(2)
    xs = rng.uniform(-100, 100, 500)
    ys = rng.uniform(300, 460, 500)
    for x, y in zip(xs, ys):
        assert grid.depth(x, y) == pytest.approx(plane.depth(x, y), abs=1e-10)
        gx, gy = grid.gradient(x, y)
        assert gx == pytest.approx(0.07, abs=1e-10)
        assert gy == pytest.approx(-0.13, abs=1e-10)
    np.testing.assert_allclose(grid.depth_array(xs, ys), plane.depth_array(xs, ys),
                               rtol=0, atol=1e-10)
    # corners and edges are inside
    assert grid.depth(100.0, 460.0) == pytest.approx(plane.depth(100.0, 460.0), abs=1e-10)
    assert grid.bounds == (-100.0, 100.0, 300.0, 460.0)


def test_grid_bilinear_inside_a_cell_and_at_nodes():
    x = np.array([0.0, 2.0])
    y = np.array([0.0, 4.0])
    d = np.array([[10.0, 14.0], [12.0, 20.0]])       # d[i_north, j_east]
    g = GridSeabed(x, y, d)
    assert g.depth(0.0, 0.0) == 10.0
    assert g.depth(2.0, 0.0) == 12.0
    assert g.depth(0.0, 4.0) == 14.0
    assert g.depth(2.0, 4.0) == 20.0
    tx, ty = 0.25, 0.5
    expected = (10 * (1 - tx) * (1 - ty) + 12 * tx * (1 - ty) + 14 * (1 - tx) * ty
                + 20 * tx * ty)
    assert g.depth(0.5, 2.0) == pytest.approx(expected, abs=1e-14)


def test_grid_decreasing_axes_are_flipped():
    x = np.array([0.0, 2.0, 4.0])
    y = np.array([0.0, 1.0])
    d = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    g1 = GridSeabed(x, y, d)
    g2 = GridSeabed(x[::-1], y[::-1], d[::-1, ::-1])
    for px, py in [(0.3, 0.2), (3.9, 0.7), (2.0, 1.0)]:
        assert g2.depth(px, py) == pytest.approx(g1.depth(px, py), abs=1e-14)


def test_grid_out_of_bounds_names_point_and_extent():
    grid, _ = _plane_grid()
    with pytest.raises(SeabedOutOfBounds) as exc:
        grid.depth(100.5, 400.0)
    msg = str(exc.value)
    assert "100.5" in msg and "400.0" in msg and "-100..100" in msg and "300..460" in msg
    assert isinstance(exc.value, ValueError)
    with pytest.raises(SeabedOutOfBounds):
        grid.depth_array(np.array([0.0, 0.0]), np.array([350.0, 299.0]))
    with pytest.raises(SeabedOutOfBounds):
        grid.gradient(float("nan"), 350.0)


def test_grid_nan_and_inf_cells_are_nodata_and_an_all_nodata_grid_is_refused():
    x = np.arange(4.0)
    y = np.arange(3.0)
    d = np.ones((4, 3))
    d[1, 1] = np.nan
    d[2, 0] = np.inf
    g = GridSeabed(x, y, d, source="bathy.asc")
    assert g.nodata_nodes == 2 and np.isnan(g.depth_grid[2, 0])
    assert g.valid_cells.tolist() == [[False, False], [False, False], [False, True]]   # cells touching (1,1) or (2,0)
    assert g.depth(3.0, 2.0) == 1.0
    with pytest.raises(SeabedOutOfBounds, match=r"\(x=1.50, y=0.50\) m is over NODATA"):
        g.depth(1.5, 0.5)
    with pytest.raises(SeabedOutOfBounds, match="over NODATA"):
        g.depth_array([2.5, 0.5], [1.5, 0.5])
    assert np.isnan(g.depth_or_nan([0.5, 9.0], [0.5, 0.5])).all()
    assert g.covers([2.5, 0.5, 9.0], [1.5, 0.5, 0.5]).tolist() == [True, False, False]
    d[:] = np.nan
    d[0, 0] = 1.0
    with pytest.raises(SeabedError, match=r"bathy\.asc: 11 of 12 depth cells.*no grid cell has data"):
        GridSeabed(x, y, d, source="bathy.asc")


@pytest.mark.parametrize("x, y, shape, pattern", [
    ([0.0, 1.0, 0.5, 2.0], [0.0, 1.0], (4, 2), "not strictly monotonic"),
    ([0.0, 1.0, 1.0, 2.0], [0.0, 1.0], (4, 2), "not strictly monotonic"),
    ([0.0, 1.0, 2.5, 3.0], [0.0, 1.0], (4, 2), "not regularly spaced"),
    ([0.0], [0.0, 1.0], (1, 2), "at least 2"),
    ([[0.0, 1.0]], [0.0, 1.0], (1, 2), "1-D"),
    ([0.0, 1.0, 2.0], [0.0, 1.0], (2, 3), r"shape \(2, 3\), expected \(3, 2\)"),
])
def test_grid_construction_errors(x, y, shape, pattern):
    with pytest.raises(SeabedError, match=pattern):
        GridSeabed(x, y, np.zeros(shape), source="test-grid")


def test_grid_pickles():
    grid, _ = _plane_grid()
    g2 = pickle.loads(pickle.dumps(grid))
    assert g2.depth(12.3, 345.6) == grid.depth(12.3, 345.6)


# ---------------------------------------------------------------------------
# ESRI ASCII
# ---------------------------------------------------------------------------
def test_esri_header_semantics(tmp_path):
    """Rows north to south, x = easting column, values elevation positive up."""
    p = tmp_path / "tiny.asc"
    p.write_text("ncols 3\nnrows 2\nxllcorner 100\nyllcorner 200\ncellsize 10\n"
                 "NODATA_value -9999\n"
                 "-50 -51 -52\n"
                 "-60 -61 -62\n")
    g = GridSeabed.from_esri_ascii(p)
    # cell centres: east 105, 115, 125; north 205 (south row), 215 (north row)
    assert g.bounds == (205.0, 215.0, 105.0, 125.0)
    assert g.depth(215.0, 105.0) == 50.0     # first row = north, first column = west
    assert g.depth(215.0, 125.0) == 52.0
    assert g.depth(205.0, 105.0) == 60.0
    assert g.depth(205.0, 115.0) == 61.0
    # the same values read as depths would put the seabed 50-61 m above the surface: refused
    with pytest.raises(SeabedError, match=r"read as depths .* 6 of 6 cells .* look like elevations"):
        GridSeabed.from_esri_ascii(p, values="depth")
    assert g.name == "tiny"


@pytest.mark.parametrize("values", ["elevation", "depth"])
def test_esri_round_trip(tmp_path, values):
    rng = np.random.default_rng(4)
    x = 1000.0 + 2.5 * np.arange(7)          # north
    y = -300.0 + 2.5 * np.arange(5)          # east
    d = 80.0 + rng.normal(0, 3, (7, 5))
    p = tmp_path / "rt.asc"
    save_esri_ascii(p, x, y, d, values=values)
    g = GridSeabed.from_esri_ascii(p, values=values)
    np.testing.assert_array_equal(g.x, x)
    np.testing.assert_array_equal(g.y, y)
    np.testing.assert_array_equal(g.depth_grid, d)
    # via load_seabed, the sign convention through the '#' suffix
    g2 = load_seabed(f"{p}#{values}")
    np.testing.assert_array_equal(g2.depth_grid, d)


def test_esri_rectangular_cells_round_trip(tmp_path):
    x = np.array([0.0, 4.0, 8.0])
    y = np.array([0.0, 1.0, 2.0, 3.0])
    d = np.arange(12.0).reshape(3, 4) + 30.0
    p = tmp_path / "rect.asc"
    save_esri_ascii(p, x, y, d)
    g = GridSeabed.from_esri_ascii(p)
    np.testing.assert_array_equal(g.depth_grid, d)
    assert (g.dx, g.dy) == (4.0, 1.0)


def test_esri_nodata_value_becomes_nodata(tmp_path):
    p = tmp_path / "holes.asc"
    p.write_text("ncols 4\nnrows 2\nxllcenter 0\nyllcenter 0\ncellsize 1\n"
                 "NODATA_value -9999\n-1 -2 -3 -9999\n-4 -2 -6 -7\n")
    g = GridSeabed.from_esri_ascii(p)
    assert g.nodata_nodes == 1 and np.isnan(g.depth_grid[1, 3])      # north row, east column
    assert g.valid_cells.tolist() == [[True, True, False]]
    assert g.depth(0.5, 0.5) == pytest.approx(0.25 * (4 + 2 + 1 + 2))
    p.write_text("ncols 2\nnrows 2\nxllcenter 0\nyllcenter 0\ncellsize 1\n"
                 "NODATA_value -9999\n-1 -9999\n-9999 -2\n")
    with pytest.raises(SeabedError, match=r"holes\.asc: 2 of 4 depth cells.*no grid cell has data"):
        GridSeabed.from_esri_ascii(p)


def test_esri_bad_files(tmp_path):
    with pytest.raises(SeabedError, match=r"missing\.asc.*not found"):
        GridSeabed.from_esri_ascii(tmp_path / "missing.asc")
    p = tmp_path / "short.asc"
    p.write_text("ncols 3\nnrows 2\nxllcenter 0\nyllcenter 0\ncellsize 1\n1 2 3\n4 5\n")
    with pytest.raises(SeabedError, match=r"short\.asc.*6 values but holds 5"):
        GridSeabed.from_esri_ascii(p)
    p = tmp_path / "nohead.asc"
    p.write_text("nrows 2\nxllcenter 0\nyllcenter 0\ncellsize 1\n1 2\n3 4\n")
    with pytest.raises(SeabedError, match=r"nohead\.asc.*lacks 'ncols'"):
        GridSeabed.from_esri_ascii(p)
    p = tmp_path / "binary.asc"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SeabedError, match=r"binary\.asc: cannot read"):
        GridSeabed.from_esri_ascii(p)
    with pytest.raises(SeabedError, match="values"):
        GridSeabed.from_esri_ascii(p, values="height")


# ---------------------------------------------------------------------------
# NetCDF
# ---------------------------------------------------------------------------
def _write_nc(path, coords, data_name, data, dims, attrs=None, coord_attrs=None):
    with h5netcdf.File(path, "w") as f:
        for name, values in coords.items():
            f.dimensions[name] = len(values)
            v = f.create_variable(name, (name,), float)
            v[:] = values
            for k, val in (coord_attrs or {}).get(name, {}).items():
                v.attrs[k] = val
        v = f.create_variable(data_name, dims, float)
        v[...] = data
        for k, val in (attrs or {}).items():
            v.attrs[k] = val


def test_netcdf_round_trip_north_east_depth(tmp_path):
    rng = np.random.default_rng(9)
    north = np.linspace(-50.0, 50.0, 11)
    east = np.linspace(0.0, 30.0, 7)
    d = 70.0 + rng.normal(0, 2, (11, 7))
    p = tmp_path / "bathy.nc"
    _write_nc(p, {"north": north, "east": east}, "depth", d, ("north", "east"))
    g = GridSeabed.from_netcdf(p)
    np.testing.assert_array_equal(g.x, north)
    np.testing.assert_array_equal(g.y, east)
    np.testing.assert_array_equal(g.depth_grid, d)
    g2 = load_seabed(str(p))
    np.testing.assert_array_equal(g2.depth_grid, d)


def test_netcdf_elevation_transposed_xy(tmp_path):
    x = np.array([0.0, 10.0, 20.0])      # north (project convention)
    y = np.array([5.0, 6.0])             # east
    depth = np.array([[40.0, 41.0], [42.0, 43.0], [44.0, 45.0]])
    p = tmp_path / "elev.nc"
    # stored (y, x) and as elevation positive up
    _write_nc(p, {"x": x, "y": y}, "elevation", -depth.T, ("y", "x"))
    g = GridSeabed.from_netcdf(p)
    np.testing.assert_array_equal(g.depth_grid, depth)
    assert g.depth(20.0, 6.0) == 45.0


def test_netcdf_cf_standard_names_and_positive(tmp_path):
    easting = np.array([0.0, 1.0, 2.0, 3.0])
    northing = np.array([0.0, 2.0])
    z = np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]])     # (y=north, x=east)
    p = tmp_path / "gdal.nc"
    _write_nc(p, {"x": easting, "y": northing}, "z", z, ("y", "x"),
              attrs={"positive": "down"},
              coord_attrs={"x": {"standard_name": "projection_x_coordinate"},
                           "y": {"standard_name": "projection_y_coordinate"}})
    g = GridSeabed.from_netcdf(p)
    np.testing.assert_array_equal(g.x, northing)
    np.testing.assert_array_equal(g.y, easting)
    assert g.depth(2.0, 3.0) == 8.0          # positive="down" overrides the name z


def test_netcdf_errors(tmp_path):
    with pytest.raises(SeabedError, match=r"nothere\.nc.*not found"):
        GridSeabed.from_netcdf(tmp_path / "nothere.nc")
    junk = tmp_path / "junk.nc"
    junk.write_text("this is not HDF5")
    with pytest.raises(SeabedError, match=r"junk\.nc: cannot read NetCDF"):
        GridSeabed.from_netcdf(junk)
    p = tmp_path / "novar.nc"
    _write_nc(p, {"north": np.arange(3.0), "east": np.arange(2.0)}, "temperature",
              np.zeros((3, 2)), ("north", "east"))
    with pytest.raises(SeabedError, match=r"novar\.nc: no elevation variable.*temperature"):
        GridSeabed.from_netcdf(p)
    p = tmp_path / "geo.nc"          # degrees out of range (projected otherwise: test_seabed_geo.py)
    _write_nc(p, {"lon": np.arange(3.0), "lat": np.array([89.0, 95.0])}, "depth",
              np.full((3, 2), 10.0), ("lon", "lat"))
    with pytest.raises(SeabedError, match=r"geo\.nc: latitude values 89 \.\. 95 lie outside"):
        GridSeabed.from_netcdf(p)
    p = tmp_path / "fill.nc"
    d = np.full((3, 2), 10.0)
    d[0, 0] = -32767.0
    _write_nc(p, {"north": np.arange(3.0), "east": np.arange(2.0)}, "depth", d,
              ("north", "east"), attrs={"missing_value": -32767.0})
    g = GridSeabed.from_netcdf(p)               # the missing value is NODATA, not a depth
    assert g.nodata_nodes == 1 and np.isnan(g.depth_grid[0, 0]) and g.depth(2.0, 1.0) == 10.0


# ---------------------------------------------------------------------------
# load_seabed
# ---------------------------------------------------------------------------
def test_load_seabed_builtins():
    """Each built-in name gives its seabed, judged by its depths: Table 3
    against eq 23 written out from the paper's columns, the profile by its
    documented flat start (100 m) and end (94 m) and its independence of y,
    the flat seabed at 100 m everywhere."""
    table3 = load_seabed("table3")
    for x, y in [(-400.0, -400.0), (0.0, 0.0), (200.0, 200.0), (-150.0, 320.0), (390.0, -10.0)]:
        assert table3.depth(x, y) == pytest.approx(_table3_depth_reference(x, y), abs=1e-12), (x, y)
    profile = load_seabed(" Profile2D ")            # case and spaces do not matter
    assert profile.depth(25.0, 0.0) == pytest.approx(100.0, abs=1e-9)
    assert profile.depth(1100.0, 0.0) == pytest.approx(94.0, abs=1e-6)
    for x in (310.0, 555.0, 787.5):
        assert profile.depth(x, -250.0) == profile.depth(x, 0.0) == profile.depth(x, 333.0)
        assert abs(profile.depth(x, 0.0) - table3.depth(x, 0.0)) > 0.1     # not Table 3 by another name
    flat = load_seabed("flat")
    assert [flat.depth(x, y) for x, y in [(123.0, -4.0), (-1e4, 2e4), (0.0, 0.0)]] == [100.0] * 3
    for name in ("table3", "profile2d", "flat"):
        sb = load_seabed(name)
        assert sb.name == name and sb.bounds is None


def test_load_seabed_unknown_name_lists_what_was_tried(tmp_path):
    with pytest.raises(SeabedError) as exc:
        load_seabed("table4", search_dirs=[tmp_path])
    msg = str(exc.value)
    assert "'table4'" in msg and "table3" in msg and str(tmp_path / "table4") in msg
    with pytest.raises(SeabedError, match=r"missing\.asc.*file not found"):
        load_seabed("missing.asc")
    with pytest.raises(SeabedError, match="empty"):
        load_seabed("  ")


def test_load_seabed_search_dirs_and_suffixes(tmp_path, monkeypatch):
    sub = tmp_path / "terrains"
    sub.mkdir()
    save_esri_ascii(sub / "t.asc", [0.0, 1.0], [0.0, 1.0], [[5.0, 6.0], [7.0, 8.0]])
    monkeypatch.chdir(tmp_path)
    g = load_seabed("t.asc", search_dirs=[tmp_path / "nowhere", sub])
    assert g.depth(1.0, 1.0) == 8.0
    assert load_seabed("terrains/t.asc").depth(0.0, 1.0) == 6.0     # relative to cwd
    (tmp_path / "t.xyz").write_text("1 2 3\n")
    with pytest.raises(SeabedError, match="unsupported file type '.xyz'"):
        load_seabed("t.xyz")
    with pytest.raises(SeabedError, match="#depth"):
        load_seabed(str(sub / "t.asc") + "#metres")


def test_package_exports_are_the_submodules_objects():
    """``components.seabed`` is a package of one module per concern; every
    public name it exports is importable from it and is the object its
    submodule defines (no stale copies)."""
    import importlib

    import tfcosim_physics.seabed as pkg
    owners = {"Seabed": "base", "SeabedError": "base", "GaussianSeabed": "analytic", "TABLE3": "analytic",
              "Profile2D": "profile", "GridSeabed": "grid", "save_esri_ascii": "writer",
              "random_gaussian_seabed": "random_terrain", "load_seabed": "registry",
              "local_metric_axes": "geo"}
    for name in pkg.__all__:
        assert hasattr(pkg, name), name
    for name, module in owners.items():
        assert getattr(pkg, name) is getattr(importlib.import_module(f"tfcosim_physics.seabed.{module}"), name)
