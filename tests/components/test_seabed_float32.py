"""Large grids held once and as float32: the same numbers as float64 grids, to the last bit.

A float32 NetCDF (or BAG) grid keeps its float32 cells; every float32 is a
double exactly, and every computation reads the cells as doubles, so depths,
gradients, ray casts, the maximum slope and the sign check equal those of
the same values held in float64 (the earlier representation, built here
independently of the readers). A grid file is read once per process and
shared (:mod:`components.seabed.shared`).
"""
from __future__ import annotations

import gc
import math
import os
import pickle
import re

import h5netcdf
import numpy as np
import pytest

from tfcosim_physics.seabed import GridSeabed, SeabedError, load_seabed
from tfcosim_physics.seabed.readers import _median
from tfcosim_physics.seabed.shared import REGISTRY_MODULE


def _write(path, north, east, depth, dtype, attrs=None):
    with h5netcdf.File(path, "w") as f:
        f.dimensions = {"north": len(north), "east": len(east)}
        f.create_variable("north", ("north",), float)[:] = north
        f.create_variable("east", ("east",), float)[:] = east
        v = f.create_variable("depth", ("north", "east"), dtype)
        v[...] = depth
        for k, val in (attrs or {}).items():
            v.attrs[k] = val
    return path


def _rough(n=120, m=90, seed=3):
    rng = np.random.default_rng(seed)
    north = np.linspace(-300.0, 300.0, n)
    east = np.linspace(-200.0, 250.0, m)
    N, E = np.meshgrid(north, east, indexing="ij")
    d = 80.0 + 10.0 * np.sin(N / 60.0) * np.cos(E / 45.0) + rng.normal(0.0, 0.7, N.shape)
    return north, east, d.astype(np.float32)


def _old_max_slope(d64, dx, dy):
    """The maximum slope as the whole-grid float64 scan computed it."""
    gx = np.diff(d64, axis=0) / dx
    gy = np.diff(d64, axis=1) / dy
    corner = np.maximum.reduce([
        np.hypot(gx[:, :-1], gy[:-1, :]), np.hypot(gx[:, 1:], gy[:-1, :]),
        np.hypot(gx[:, :-1], gy[1:, :]), np.hypot(gx[:, 1:], gy[1:, :])])
    return float(corner.max()) * (1.0 + 1e-12)


def test_a_float32_grid_stays_float32_and_equals_its_float64_twin(tmp_path, monkeypatch):
    north, east, d32 = _rough()
    g = GridSeabed.from_netcdf(_write(tmp_path / "g.nc", north, east, d32, np.float32))
    assert g.depth_grid.dtype == np.float32
    np.testing.assert_array_equal(g.depth_grid, d32)
    d64 = d32.astype(float)
    twin = GridSeabed(north, east, d64)            # the float64 grid of the same values
    assert twin.depth_grid.dtype == np.float64
    assert g.max_slope == _old_max_slope(d64, twin.dx, twin.dy) == twin.max_slope
    # the block scan of the slope equals the whole-grid scan whatever the block size
    import tfcosim_physics.seabed.slope as gridmod
    monkeypatch.setattr(gridmod, "_SLOPE_BLOCK_ROWS", 7)
    assert gridmod.grid_max_slope(d32, twin.dx, twin.dy) == g.max_slope
    rng = np.random.default_rng(11)
    x = rng.uniform(north[0], north[-1], 4000)
    y = rng.uniform(east[0], east[-1], 4000)
    a, b = g.depth_array(x, y), twin.depth_array(x, y)
    assert a.dtype == np.float64
    np.testing.assert_array_equal(a, b)
    hits = 0
    for k in range(1500):
        assert g.depth_and_gradient(x[k], y[k]) == twin.depth_and_gradient(x[k], y[k])
        z = twin.depth(x[k], y[k]) - rng.uniform(3.0, 60.0)
        th, ps = rng.uniform(0.15, math.pi / 2), rng.uniform(0.0, 2 * math.pi)
        e = (math.cos(ps) * math.cos(th), math.sin(ps) * math.cos(th), math.sin(th))
        s32, s64 = g.ray_intersect(x[k], y[k], z, *e, 250.0), twin.ray_intersect(x[k], y[k], z, *e, 250.0)
        assert s32 == s64
        hits += s32 is not None
    assert hits > 1000          # most rays reach the seabed: the comparison is not of Nones


@pytest.mark.parametrize("surface", ["plane", "flat", "tiny", "steps", "rough64"])
def test_the_screened_slope_scan_equals_the_whole_grid_scan(surface):
    """Grids where many cells tie (a plane), none slopes (flat), the screen's
    squares would be subnormal (tiny), a few cliffs dominate, and doubles."""
    rng = np.random.default_rng(5)
    X, Y = np.meshgrid(np.arange(300.0), np.arange(70.0), indexing="ij")
    d = {"plane": 100.0 + 0.1 * X + 0.05 * Y, "flat": np.full(X.shape, 50.0),
         "tiny": 50.0 + 1e-17 * X * Y, "steps": 60.0 + 5.0 * (X > 150) - 3.0 * (Y > 30) * (X > 20),
         "rough64": 80.0 + rng.normal(0.0, 1.0, X.shape)}[surface]
    from tfcosim_physics.seabed.grid import grid_max_slope
    for arr in ((d.astype(np.float32), d) if surface != "rough64" else (d,)):
        assert grid_max_slope(arr, 0.5, 2.0) == _old_max_slope(arr.astype(float), 0.5, 2.0)


def test_scaled_and_double_variables_are_read_as_float64_as_before(tmp_path):
    north, east, d32 = _rough(30, 20)
    raw = (d32 * 10).astype(np.int16)
    g = GridSeabed.from_netcdf(_write(tmp_path / "s.nc", north, east, raw, np.int16, {"scale_factor": 0.1}))
    assert g.depth_grid.dtype == np.float64
    np.testing.assert_array_equal(g.depth_grid, raw.astype(float) * 0.1)
    g64 = GridSeabed.from_netcdf(_write(tmp_path / "d.nc", north, east, d32.astype(float), float))
    assert g64.depth_grid.dtype == np.float64


def test_fill_values_match_the_same_cells_as_in_double(tmp_path):
    north, east, d32 = _rough(20, 16)
    d = d32.copy()
    d[3, 4] = np.float32(0.1)        # a float32 near 0.1, which is not the double 0.1
    _write(tmp_path / "near.nc", north, east, d, np.float32, {"_FillValue": 0.1})
    # the double fill value 0.1 is no float32: in double no cell equals it, so none is missing
    g = GridSeabed.from_netcdf(tmp_path / "near.nc")
    assert g.depth_grid[3, 4] == np.float32(0.1)
    d[5, 6] = -9999.0
    _write(tmp_path / "fill.nc", north, east, d, np.float32, {"_FillValue": np.float32(-9999.0)})
    g = GridSeabed.from_netcdf(tmp_path / "fill.nc")      # the float32 fill value marks exactly that cell a hole
    assert g.nodata_nodes == 1 and np.isnan(g.depth_grid[5, 6]) and g.depth_grid.dtype == np.float32


@pytest.mark.parametrize("n", [1, 2, 7, 1000, 1001])
def test_the_sign_checks_median_is_numpys_in_double(n):
    v = np.random.default_rng(n).normal(0.0, 30.0, n).astype(np.float32)
    assert _median(v.copy()) == float(np.median(v.astype(float)))


@pytest.mark.parametrize("negative", [0, 1, 4, 5, 6, 10])
def test_the_sign_check_refuses_exactly_the_grids_whose_median_is_below_zero(negative):
    """The count of negative cells decides only when the median cannot be below
    zero; at and around half the cells the median decides, as before."""
    from tfcosim_physics.seabed.readers import check_sign
    for n in (10, 11):
        d = np.full((1, n), 30.0, np.float32)
        d[0, :negative] = -20.0
        d[0, n - 1] = np.nan if negative < n - 1 else d[0, n - 1]    # a NaN is not counted
        fin = d[np.isfinite(d)].astype(float)
        old = float(np.median(fin)) < 0.0
        try:
            check_sign(d, "g", "depth", "", "")
            refused = False
        except SeabedError as exc:
            refused = True
            assert f"{np.count_nonzero(fin < 0)} of {fin.size} cells" in str(exc)
        assert refused == old, (n, negative)


def test_a_float32_elevation_grid_that_looks_like_depths_is_refused_as_before(tmp_path):
    north, east, d32 = _rough(20, 16)
    _write(tmp_path / "e.nc", north, east, d32, np.float32, {"positive": "up"})
    med = float(np.median(-d32.astype(float)))
    with pytest.raises(SeabedError, match=re.escape(f"median {-med:+g} m")):
        GridSeabed.from_netcdf(tmp_path / "e.nc")


def test_a_grid_file_is_read_once_per_process_and_anew_when_it_changes(tmp_path):
    north, east, d32 = _rough(40, 30)
    p = _write(tmp_path / "once.nc", north, east, d32, np.float32)
    a, b = load_seabed(str(p)), load_seabed(str(p))
    assert a is not b and np.shares_memory(a.depth_grid, b.depth_grid)
    assert b.max_slope == a.max_slope and b.name == a.name and b.bounds == a.bounds
    st = os.stat(p)
    _write(p, north, east, d32 + np.float32(1.0), np.float32)
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 10 ** 9))
    c = load_seabed(str(p))
    assert not np.shares_memory(c.depth_grid, a.depth_grid)
    np.testing.assert_array_equal(c.depth_grid, d32 + np.float32(1.0))
    import sys
    grids = sys.modules[REGISTRY_MODULE].grids
    mine = lambda: [k for k in grids if k[0] == os.path.realpath(p)]   # noqa: E731
    assert len(mine()) == 2         # the old content's entry lives while its grids do
    del a, b
    gc.collect()
    assert len(mine()) == 1         # held weakly: gone with its grids
    del c
    gc.collect()
    assert not mine()


def test_a_pickled_float32_grid_stays_float32():
    north, east, d32 = _rough(12, 9)
    from tfcosim_physics.seabed.readers import GridData
    g = GridSeabed.from_data(GridData(north, east, d32.copy(), "p", "<test>"))
    h = pickle.loads(pickle.dumps(g))
    assert h.depth_grid.dtype == np.float32 and h.max_slope == g.max_slope
    np.testing.assert_array_equal(h.depth_grid, d32)


def test_user_arrays_are_copied_and_left_writable():
    north, east, d32 = _rough(12, 9)
    g = GridSeabed(north, east, d32)
    assert g.depth_grid.dtype == np.float64 and d32.flags.writeable
