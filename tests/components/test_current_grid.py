"""The gridded current field (eq C3, ``components/vehicle/current_grid.py``) and
its NetCDF reader, against independent calculations: a uniform grid is the
constant current of eq (C2) to the last bit, a linear field is reproduced
exactly, a depth-sheared grid is eq (C2)'s shear, and an uncontrolled vehicle
drifts as the field's closed-form integral says."""
from __future__ import annotations

import math

import h5netcdf
import numpy as np
import pytest

from components.seabed.geo import local_metric_axes
from components.vehicle import AuvDynamics, CurrentParams, VehicleInitial, VehicleParams
from components.vehicle.current import UniformCurrent
from components.vehicle.current_grid import CurrentGridError, GridCurrent
from components.vehicle.current_netcdf import load_current, read_current_netcdf

XS = np.array([-500.0, -200.0, 0.0, 150.0, 600.0])          # uneven spacing on purpose
YS = np.array([-300.0, 0.0, 50.0, 400.0])
ZS = np.array([0.0, 20.0, 50.0, 120.0])


def _linear(a, x, y, z=0.0):
    return a[0] + a[1] * x + a[2] * y + a[3] * z


def test_uniform_grid_is_the_constant_current_bit_for_bit():
    p = CurrentParams(current_speed=0.7, current_dir_deg=35.0)
    vn, ve = UniformCurrent(p).velocity(0.0, 0.0, 0.0)
    grid = GridCurrent(XS, YS, np.full((5, 4), vn), np.full((5, 4), ve))
    a = AuvDynamics(VehicleParams(), VehicleInitial(x0=-100.0, y0=20.0, u0=1.5), p)
    b = AuvDynamics(VehicleParams(), VehicleInitial(x0=-100.0, y0=20.0, u0=1.5), grid)
    for k in range(500):                                   # 10 s, turning and pitching
        ds, dr = 0.1 * math.sin(0.01 * k), 0.2
        a.step(0.02, ds, dr, 400.0)
        b.step(0.02, ds, dr, 400.0)
    assert a.state == b.state
    assert a.outputs() == b.outputs()


def test_linear_field_is_interpolated_exactly():
    an, ae = (0.1, 2e-4, -3e-4, 1e-3), (-0.2, -1e-4, 5e-4, -2e-3)
    X, Y = np.meshgrid(XS, YS, indexing="ij")
    vn = np.stack([_linear(an, X, Y, z) for z in ZS])
    ve = np.stack([_linear(ae, X, Y, z) + 1e-6 * X * Y for z in ZS])   # a bilinear term is exact too
    grid = GridCurrent(XS, YS, vn, ve, depth=ZS)
    rng = np.random.default_rng(3)
    for x, y, z in zip(rng.uniform(-500, 600, 200), rng.uniform(-300, 400, 200), rng.uniform(0, 120, 200)):
        gn, ge = grid.velocity(x, y, z)
        assert gn == pytest.approx(_linear(an, x, y, z), abs=1e-12)
        assert ge == pytest.approx(_linear(ae, x, y, z) + 1e-6 * x * y, abs=1e-12)
    # at the nodes, the node values exactly
    assert grid.velocity(150.0, 50.0, 20.0) == (vn[1, 3, 2], ve[1, 3, 2])


def test_depth_levels_beyond_the_axis_hold_the_nearest_level():
    vn = np.stack([np.full((5, 4), 0.1 * (k + 1)) for k in range(4)])
    grid = GridCurrent(XS, YS, vn, np.zeros_like(vn), depth=ZS)
    assert grid.velocity(0.0, 0.0, -3.0)[0] == pytest.approx(0.1)      # above the first level
    assert grid.velocity(0.0, 0.0, 500.0)[0] == pytest.approx(0.4)     # below the deepest
    assert grid.velocity(0.0, 0.0, 35.0)[0] == pytest.approx(0.25)     # halfway 20 .. 50 m


def test_depth_sheared_grid_is_the_sheared_current():
    p = CurrentParams(current_speed=0.3, current_dir_deg=120.0, current_shear=0.004)
    uni = UniformCurrent(p)
    vel = [uni.velocity(0.0, 0.0, z) for z in ZS]
    vn = np.stack([np.full((5, 4), v[0]) for v in vel])
    ve = np.stack([np.full((5, 4), v[1]) for v in vel])
    grid = GridCurrent(XS, YS, vn, ve, depth=ZS)
    init = VehicleInitial(x0=0.0, y0=0.0, z0=75.0, u0=0.0)
    a, b = AuvDynamics(VehicleParams(), init, p), AuvDynamics(VehicleParams(), init, grid)
    for _ in range(1000):
        a.step(0.02, 0.0, 0.0, 0.0)
        b.step(0.02, 0.0, 0.0, 0.0)
    assert np.allclose(a.state, b.state, rtol=0, atol=1e-10)
    assert b.state[1] == pytest.approx(20.0 * uni.velocity(0, 0, 75.0)[1], abs=1e-9)


def test_uncontrolled_vehicle_drifts_with_a_field_that_varies_along_its_path():
    """At rest in the water, no thrust: x' = V_N = c, y' = V_E(x) = e0 + g x.
    Continuous solution: x = x0 + c t, y = y0 + (e0 + g x0) t + g c t²/2. The
    vehicle holds the sample of each 0.02 s step, so its y lags by the
    Riemann sum's g c h t / 2 (closed form, exact to rounding)."""
    c, e0, g, h, n = 0.4, 0.1, 1e-3, 0.02, 2500
    X, _ = np.meshgrid(XS, YS, indexing="ij")
    grid = GridCurrent(XS, YS, np.full(X.shape, c), e0 + g * X)
    veh = AuvDynamics(VehicleParams(), VehicleInitial(x0=-450.0, y0=0.0, z0=50.0, u0=0.0), grid)
    for _ in range(n):
        veh.step(h, 0.0, 0.0, 0.0)
    t = n * h
    x, y = veh.state[0], veh.state[1]
    assert x == pytest.approx(-450.0 + c * t, abs=1e-9)
    y_cont = (e0 + g * -450.0) * t + 0.5 * g * c * t * t
    assert y == pytest.approx(y_cont - 0.5 * g * c * h * t, abs=1e-8)
    assert abs(y - y_cont) == pytest.approx(0.5 * g * c * h * t, rel=1e-6)   # the step's hold, not more


def test_outside_the_grid_and_fill_cells_name_the_place():
    vn = np.zeros((5, 4))
    vn[4, 3] = np.nan                                      # a land cell at the corner
    grid = GridCurrent(XS, YS, vn, np.zeros((5, 4)), source="tide.nc")
    with pytest.raises(CurrentGridError, match=r"left the current grid tide.nc at x=700.0 m, y=0.0 m"):
        grid.velocity(700.0, 0.0, 10.0)
    with pytest.raises(CurrentGridError, match="no data at x=500.0 m, y=350.0 m"):
        grid.velocity(500.0, 350.0, 10.0)
    assert grid.velocity(100.0, -100.0, 10.0) == (0.0, 0.0)
    veh = AuvDynamics(VehicleParams(), VehicleInitial(x0=599.0, y0=0.0, u0=2.0), grid)
    with pytest.raises(CurrentGridError, match="left the current grid"):
        for _ in range(200):
            veh.step(0.02, 0.0, 0.0, 300.0)


def test_bad_grids_are_refused():
    with pytest.raises(CurrentGridError, match="not strictly monotone"):
        GridCurrent([0.0, 1.0, 1.0], YS, np.zeros((3, 4)), np.zeros((3, 4)))
    with pytest.raises(CurrentGridError, match="shape"):
        GridCurrent(XS, YS, np.zeros((4, 5)), np.zeros((4, 5)))
    with pytest.raises(CurrentGridError, match="no data"):
        GridCurrent(XS, YS, np.full((5, 4), np.nan), np.zeros((5, 4)))


# ---------------------------------------------------------------------------
# NetCDF
# ---------------------------------------------------------------------------
def _write(path, coords, fields, dims, coord_attrs=None, field_attrs=None):
    with h5netcdf.File(path, "w") as f:
        for name, values in coords.items():
            f.dimensions[name] = len(values)
            v = f.create_variable(name, (name,), float)
            v[:] = values
            for k, val in (coord_attrs or {}).get(name, {}).items():
                v.attrs[k] = val
        for name, values in fields.items():
            v = f.create_variable(name, dims, float)
            v[...] = values
            for k, val in (field_attrs or {}).get(name, {}).items():
                v.attrs[k] = val


def test_netcdf_metric_grid_with_depth_and_time(tmp_path):
    """CF projection coordinates (x easting, y northing), a time axis of one,
    depth positive up, cm/s, the velocities as (time, depth, y, x)."""
    north, east, z_up = np.array([-100.0, 0.0, 250.0]), np.array([-50.0, 10.0, 60.0, 90.0]), np.array([-5.0, -40.0])
    rng = np.random.default_rng(1)
    u = rng.normal(0, 30, (1, 2, 3, 4))            # cm/s, eastward
    v = rng.normal(0, 30, (1, 2, 3, 4))
    coord_attrs = {"x": {"standard_name": "projection_x_coordinate"},
                   "y": {"standard_name": "projection_y_coordinate"}, "depth": {"positive": "up"}}
    attrs = {"eastward": {"standard_name": "eastward_sea_water_velocity", "units": "cm/s"},
             "northward": {"standard_name": "northward_sea_water_velocity", "units": "cm s-1"}}
    p = tmp_path / "cur.nc"
    _write(p, {"time": [0.0], "depth": z_up, "y": north, "x": east}, {"eastward": u, "northward": v},
           ("time", "depth", "y", "x"), coord_attrs, attrs)
    g = read_current_netcdf(p)
    assert g.bounds == (-100.0, 250.0, -50.0, 90.0)
    assert list(g.depth) == [5.0, 40.0]
    for k, z in enumerate((5.0, 40.0)):
        for i, x in enumerate(north):
            for j, y in enumerate(east):
                assert g.velocity(x, y, z) == pytest.approx((0.01 * v[0, k, i, j], 0.01 * u[0, k, i, j]), abs=1e-15)


def test_netcdf_lat_lon_grid_in_the_seabed_frame(tmp_path):
    lat, lon = np.linspace(59.99, 60.01, 5), np.linspace(10.0, 10.04, 6)[::-1]   # lon decreasing
    U, V = np.meshgrid(lat, lon, indexing="ij")
    u, v = 0.5 + 0 * U, 0.01 * (U - 60.0) / 0.01
    p = tmp_path / "geo.nc"
    _write(p, {"lat": lat, "lon": lon}, {"u": u, "v": v}, ("lat", "lon"),
           {"lat": {"standard_name": "latitude"}, "lon": {"standard_name": "longitude"}})
    origin = (60.0, 10.01)                                 # a seabed grid centred elsewhere
    g = read_current_netcdf(p, origin)
    xs, ys, _ = local_metric_axes(lat, lon, "x", origin=origin)
    assert g.bounds == pytest.approx((xs.min(), xs.max(), ys.min(), ys.max()), abs=1e-9)
    assert g.bounds[2] < 0 and abs(g.bounds[3]) > abs(g.bounds[2])   # the origin is off the grid centre
    assert g.velocity(0.0, 0.0, 10.0) == pytest.approx((0.0, 0.5), abs=1e-12)
    assert g.velocity(float(xs[-1]), 100.0, 0.0) == pytest.approx((0.01, 0.5), abs=1e-12)
    own = load_current(str(p), "")                         # no origin: about its own centre
    assert own.bounds[2] == pytest.approx(-own.bounds[3])


def test_netcdf_errors_are_one_line(tmp_path):
    p = tmp_path / "bad.nc"
    _write(p, {"time": [0.0, 1.0], "north": [0.0, 1.0], "east": [0.0, 1.0]},
           {"u": np.zeros((2, 2, 2)), "v": np.zeros((2, 2, 2))}, ("time", "north", "east"))
    with pytest.raises(ValueError, match="dimension 'time' of length 2"):
        read_current_netcdf(p)
    q = tmp_path / "nou.nc"
    _write(q, {"north": [0.0, 1.0], "east": [0.0, 1.0]}, {"speed": np.zeros((2, 2))}, ("north", "east"))
    with pytest.raises(ValueError, match="no eastward velocity"):
        read_current_netcdf(q)
    r = tmp_path / "knots.nc"
    _write(r, {"north": [0.0, 1.0], "east": [0.0, 1.0]}, {"u": np.zeros((2, 2)), "v": np.zeros((2, 2))},
           ("north", "east"), field_attrs={"u": {"units": "knots"}})
    with pytest.raises(ValueError, match="units 'knots'"):
        read_current_netcdf(r)
    with pytest.raises(ValueError, match="current file not found"):
        load_current(str(tmp_path / "missing.nc"))
