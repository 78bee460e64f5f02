"""Survey grids: geographic CF NetCDF (lat/lon degrees, projected to the
local metric frame), BAG (HDF5) and the refusal of values with the wrong
sign. Reference lengths of a degree are the WGS 84 values of standard
tables, independent of the projection code."""
from __future__ import annotations

import h5netcdf
import h5py
import numpy as np
import pytest

from tfcosim_physics.seabed import GridSeabed, SeabedError, load_seabed, local_metric_axes, save_esri_ascii

#: WGS 84: length of one degree of latitude / longitude at 60 deg N (m)
DEG_LAT_60 = 111_412.24
DEG_LON_60 = 55_800.97
#: ... at the equator
DEG_LAT_0 = 110_574.27
DEG_LON_0 = 111_319.49


def write_geo_nc(path, lat, lon, values, name="elevation", positive=None, order=("lat", "lon"),
                 std_names=True):
    """A GEBCO-like CF grid: 1-D lat/lon in degrees, one data variable."""
    with h5netcdf.File(path, "w") as f:
        f.dimensions = {"lat": len(lat), "lon": len(lon)}
        v = f.create_variable("lat", ("lat",), float)
        v[:] = lat
        v.attrs["units"] = "degrees_north"
        if std_names:
            v.attrs["standard_name"] = "latitude"
        v = f.create_variable("lon", ("lon",), float)
        v[:] = lon
        v.attrs["units"] = "degrees_east"
        if std_names:
            v.attrs["standard_name"] = "longitude"
        v = f.create_variable(name, order, float)
        v[...] = values if order == ("lat", "lon") else np.asarray(values).T
        v.attrs["units"] = "m"
        if positive:
            v.attrs["positive"] = positive


def test_local_projection_matches_the_length_of_a_degree():
    lat = np.array([59.5, 60.0, 60.5])
    lon = np.array([10.0, 10.5, 11.0])
    x, y, (lat0, lon0) = local_metric_axes(lat, lon)
    assert (lat0, lon0) == (60.0, 10.5)
    assert x[1] == 0.0 and y[1] == 0.0                        # origin at the grid centre
    # along the central meridian / parallel the lengths are those of the ellipsoid
    assert (x[2] - x[0]) / 1.0 == pytest.approx(DEG_LAT_60, rel=2e-4)
    assert (y[2] - y[0]) / 1.0 == pytest.approx(DEG_LON_60, rel=2e-5)
    x, y, _ = local_metric_axes(np.array([-0.5, 0.5]), np.array([-0.5, 0.5]))
    assert x[1] - x[0] == pytest.approx(DEG_LAT_0, rel=2e-4)
    assert y[1] - y[0] == pytest.approx(DEG_LON_0, rel=2e-5)


@pytest.mark.parametrize("lat, lon, needle", [
    ([89.0, 91.0], [0.0, 1.0], "latitude values 89 .. 91 lie outside [-90, 90]"),
    ([10.0, 11.0], [-200.0, -199.0], "longitude values -200 .. -199 lie outside"),
    ([86.0, 87.0], [0.0, 1.0], "within 5 deg of a pole"),
])
def test_local_projection_refuses_bad_degrees(lat, lon, needle):
    with pytest.raises(SeabedError, match=None) as e:
        local_metric_axes(np.array(lat), np.array(lon), "grid.nc")
    assert needle in str(e.value)


def test_geographic_netcdf_elevation_and_depth_conventions(tmp_path):
    lat = np.linspace(59.99, 60.01, 5)
    lon = np.linspace(10.0, 10.04, 9)
    LA, LO = np.meshgrid(lat, lon, indexing="ij")
    depth = 300.0 + 1000.0 * (LA - 60.0) - 500.0 * (LO - 10.02)        # deeper to the north, shallower east
    up = tmp_path / "gebco_like.nc"
    write_geo_nc(up, lat, lon, -depth)                                  # elevation, positive up (by name)
    down = tmp_path / "depth_down.nc"
    write_geo_nc(down, lat, lon, depth, name="height", positive="down", order=("lon", "lat"))
    g1, g2 = GridSeabed.from_netcdf(up), GridSeabed.from_netcdf(down)
    for g in (g1, g2):
        assert g.geographic_origin == pytest.approx((60.0, 10.02))
        np.testing.assert_allclose(g.depth_grid, depth, rtol=0, atol=1e-9)
        # the north-east corner is 0.01 deg of latitude north and 0.02 deg of longitude east of the centre
        x0, x1, y0, y1 = g.bounds
        assert x1 == pytest.approx(0.01 * DEG_LAT_60, rel=5e-4)
        assert y1 == pytest.approx(0.02 * DEG_LON_60, rel=5e-4)
        assert x0 == pytest.approx(-x1) and y0 == pytest.approx(-y1)
        assert g.depth(0.0, 0.0) == pytest.approx(300.0)
    # load_seabed picks the reader by suffix
    assert load_seabed(str(up)).depth(0.0, 0.0) == pytest.approx(300.0)


def test_geographic_netcdf_without_standard_names_and_missing_elevation(tmp_path):
    lat, lon = np.array([0.0, 0.01]), np.array([0.0, 0.01])
    p = tmp_path / "plain.nc"
    write_geo_nc(p, lat, lon, np.full((2, 2), -50.0), std_names=False)
    assert GridSeabed.from_netcdf(p).depth(0.0, 0.0) == pytest.approx(50.0)
    q = tmp_path / "novar.nc"
    write_geo_nc(q, lat, lon, np.full((2, 2), -50.0), name="sst")
    with pytest.raises(SeabedError, match=r"novar\.nc: no elevation variable.*sst"):
        GridSeabed.from_netcdf(q)


def test_depths_stored_as_elevations_are_refused_with_a_hint(tmp_path):
    lat, lon = np.array([0.0, 0.01]), np.array([0.0, 0.01])
    p = tmp_path / "depths.nc"
    write_geo_nc(p, lat, lon, np.full((2, 2), 120.0))      # 'elevation' holding depths
    with pytest.raises(SeabedError) as e:
        GridSeabed.from_netcdf(p)
    msg = str(e.value)
    assert "4 of 4 cells put the seabed above the sea surface" in msg
    assert "look like depths" in msg and 'positive="down"' in msg and "\n" not in msg
    a = tmp_path / "depths.asc"
    save_esri_ascii(a, np.arange(3.0) * 10, np.arange(3.0) * 10, np.full((3, 3), -80.0))   # writes +80
    with pytest.raises(SeabedError, match=r"look like depths.*depths\.asc#depth"):
        load_seabed(str(a))
    assert load_seabed(f"{a}#depth").depth(5.0, 5.0) == pytest.approx(80.0)


BAG_META = """<?xml version="1.0" encoding="UTF-8"?>
<gmi:MI_Metadata xmlns:gmi="http://www.isotc211.org/2005/gmi" xmlns:gmd="http://www.isotc211.org/2005/gmd"
  xmlns:gml="http://www.opengis.net/gml/3.2" xmlns:gco="http://www.isotc211.org/2005/gco">
 <gmd:spatialRepresentationInfo><gmd:MD_Georectified>
  <gmd:cornerPoints><gml:Point gml:id="id1">
   <gml:coordinates decimal="." cs="," ts=" ">{e0},{n0} {e1},{n1}</gml:coordinates>
  </gml:Point></gmd:cornerPoints>
 </gmd:MD_Georectified></gmd:spatialRepresentationInfo>
</gmi:MI_Metadata>
"""


def write_bag(path, elevation, e0, n0, e1, n1, meta=True):
    """A minimal BAG: BAG_root/elevation (row 0 south), uncertainty, ISO metadata."""
    with h5py.File(path, "w") as f:
        root = f.create_group("BAG_root")
        root.attrs["Bag Version"] = np.bytes_("1.6.2")
        root.create_dataset("elevation", data=np.asarray(elevation, np.float32))
        root.create_dataset("uncertainty", data=np.full(np.shape(elevation), 0.5, np.float32))
        if meta:
            text = BAG_META.format(e0=e0, n0=n0, e1=e1, n1=n1).encode()
            root.create_dataset("metadata", data=np.frombuffer(text, dtype="S1"))


def test_bag_grid_geometry_sign_and_no_data(tmp_path):
    rows, cols = 4, 6                      # 4 rows south -> north, 6 columns west -> east
    elev = -(100.0 + 2.0 * np.arange(rows)[:, None] + 0.5 * np.arange(cols)[None, :])
    p = tmp_path / "survey.bag"
    write_bag(p, elev, e0=500000.0, n0=6650000.0, e1=500010.0, n1=6650006.0)   # 2 m cells
    g = load_seabed(str(p))
    assert g.bounds == (6650000.0, 6650006.0, 500000.0, 500010.0)
    assert g.depth(6650000.0, 500000.0) == pytest.approx(100.0)       # south-west node
    assert g.depth(6650006.0, 500000.0) == pytest.approx(106.0)       # north-west: row 3
    assert g.depth(6650000.0, 500010.0) == pytest.approx(102.5)       # south-east: column 5
    assert g.depth(6650001.0, 500001.0) == pytest.approx(100.0 + 1.0 + 0.25)   # bilinear, mid cell
    elev2 = elev.copy()
    elev2[1, 2] = 1.0e6                    # BAG no-data
    q = tmp_path / "holes.bag"
    write_bag(q, elev2, 0.0, 0.0, 1000.0, 600.0)
    h = load_seabed(str(q))                    # BAG no-data: a hole, not a depth of -1e6 m
    assert h.nodata_nodes == 1 and np.isnan(h.depth_grid[1, 2]) and h.valid_cells.sum() == 15 - 4


@pytest.mark.parametrize("kind, needle", [
    ("junk", "cannot read BAG file"), ("nometa", "without BAG_root/metadata"),
    ("noelev", "not a BAG file"), ("degrees", "look like degrees"), ("depths", "look like depths"),
])
def test_bag_errors(tmp_path, kind, needle):
    p = tmp_path / f"{kind}.bag"
    elev = np.full((3, 3), -40.0)
    if kind == "junk":
        p.write_bytes(b"not hdf5 at all")
    elif kind == "nometa":
        write_bag(p, elev, 0, 0, 10, 10, meta=False)
    elif kind == "noelev":
        with h5py.File(p, "w") as f:
            f.create_group("BAG_root")
    elif kind == "degrees":
        write_bag(p, elev, 10.0, 60.0, 10.01, 60.01)
    else:
        write_bag(p, -elev, 0, 0, 10, 10)
    with pytest.raises(SeabedError) as e:
        load_seabed(str(p))
    assert needle in str(e.value) and f"{kind}.bag" in str(e.value)
