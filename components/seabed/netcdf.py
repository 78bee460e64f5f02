"""NetCDF grids (COARDS / CF conventions, NetCDF-4 / HDF5 files) read with h5netcdf.

:func:`read_netcdf` finds the coordinate variables (north/east, x/y or CF
projection coordinates; latitude/longitude, projected to a local metric
frame by :func:`components.seabed.geo.local_metric_axes`), the data
variable (by name, else by its CF attributes) and the sign convention
(``positive`` attribute, else the name), and returns plain arrays
(:class:`components.seabed.readers.GridData`) for
:class:`components.seabed.grid.GridSeabed`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .base import SeabedError
from .geo import local_metric_axes
from .readers import GridData, check_sign, open_hdf5

__all__ = ["read_netcdf"]

#: names of a data variable, in the order they are looked for (case-insensitive)
DATA_NAMES = ("depth", "elevation", "z", "height", "band1")
_GEOGRAPHIC_NAMES = ("lon", "lat", "longitude", "latitude")


def _text_attr(var, name: str) -> str:
    """A string attribute of a variable, decoded and lower-cased ("" if absent)."""
    value = var.attrs.get(name, "")
    return (value.decode() if isinstance(value, bytes) else str(value)).lower()


def _number_attr(var, name: str) -> float:
    """The first element of a numeric attribute."""
    return float(np.asarray(var.attrs[name]).ravel()[0])


def read_netcdf(path, variable: str | None = None) -> GridData:
    """Read a NetCDF-4 / HDF5 grid (``.nc``) with h5netcdf.

    Parameters
    ----------
    path : str or path-like
        File name.
    variable : str, optional
        Data variable; default the first of ``depth``, ``elevation``,
        ``z``, ``height``, ``band1`` (case-insensitive), else the one 2-D
        variable with a CF ``positive`` attribute or a
        depth/height/elevation/altitude ``standard_name``.

    Notes
    -----
    Coordinates: 1-D variables named ``north``/``northing`` and
    ``east``/``easting``; or ``x`` and ``y``, which follow this
    project's NED convention (x north, y east) unless their CF
    ``standard_name`` says otherwise (``projection_x_coordinate`` is
    easting, ``projection_y_coordinate`` northing, as GDAL writes).
    Geographic grids (1-D ``lat``/``lon`` or ``latitude``/``longitude``
    in degrees, or CF ``standard_name`` latitude/longitude, used when
    no metric coordinates are present) are projected to a local metric
    frame about the grid centre (:func:`local_metric_axes`); the origin
    ``(lat0, lon0)`` is returned as ``geographic_origin``. Sign: ``depth``
    is positive down, ``elevation`` and ``z`` positive up; a CF
    ``positive`` attribute ("up"/"down") overrides the name.
    ``_FillValue``/``missing_value`` cells become NaN (an error);
    ``scale_factor``/``add_offset`` are applied. The data variable's two
    dimensions may be in either order.
    """
    with open_hdf5(path, "NetCDF", "h5netcdf") as f:
        xkey, ykey, geographic = _coordinates(f, path)
        variable = _data_variable(f, variable, path)
        var = f.variables[variable]
        xdim = f.variables[xkey].dimensions[0]
        ydim = f.variables[ykey].dimensions[0]
        dims = tuple(var.dimensions)
        if sorted(dims) != sorted((xdim, ydim)) or len(dims) != 2:
            raise SeabedError(f"{path}: variable {variable!r} has dimensions {dims}, "
                              f"expected ({xdim!r}, {ydim!r})")
        data = _values(var)
        if dims[0] != xdim:
            data = data.T
        positive = _positive(var, variable, path)
        if positive == "up":
            np.negative(data, out=data)      # the reader's own array: negated in place
        check_sign(data, str(path), "elevation" if positive == "up" else "depth",
                   f"give {variable!r} the attribute positive=\"down\" or name it 'depth'",
                   f"give {variable!r} the attribute positive=\"up\" or name it 'elevation'")
        xs = np.array(f.variables[xkey][...], dtype=float)
        ys = np.array(f.variables[ykey][...], dtype=float)
    origin = None
    if geographic:                       # degrees -> the local metric frame
        xs, ys, origin = local_metric_axes(xs, ys, str(path))
    return GridData(xs, ys, data, Path(path).stem, str(path), origin)


def _coordinates(f, path):
    """``(north variable, east variable, geographic?)`` of the file.

    Metric coordinates first: a CF ``standard_name`` (``projection_y_coordinate``
    is northing, ``projection_x_coordinate`` easting) beats the names
    ``north``/``northing``/``east``/``easting``, which beat bare ``x``/``y``
    (this project's NED convention, x north). Latitude/longitude only when
    no metric pair is present.
    """
    roles: dict[str, tuple[str, int]] = {}
    geographic = []
    for low, key in {k.lower(): k for k in f.variables}.items():
        var = f.variables[key]
        std = _text_attr(var, "standard_name")
        if low in _GEOGRAPHIC_NAMES or std in ("longitude", "latitude"):
            geographic.append(key)
            continue
        role = None
        if std == "projection_y_coordinate":
            role = "north"
        elif std == "projection_x_coordinate":
            role = "east"
        elif low in ("north", "northing", "x"):
            role = "north"
        elif low in ("east", "easting", "y"):
            role = "east"
        if role and len(var.dimensions) == 1:
            prio = 2 if std.startswith("projection_") else (
                1 if low in ("north", "northing", "east", "easting") else 0)
            if role not in roles or prio > roles[role][1]:
                roles[role] = (key, prio)
    if ("north" not in roles or "east" not in roles) and geographic:
        lat, lon = _geographic_roles(f, geographic, path)
        return lat, lon, True
    for role in ("north", "east"):
        if role not in roles:
            raise SeabedError(f"{path}: no {role} coordinate variable "
                              f"(expected 'north'/'east' or 'x'/'y')")
    return roles["north"][0], roles["east"][0], False


def _geographic_roles(f, geographic, path):
    """(lat variable, lon variable) of a CF geographic grid."""
    lat = lon = None
    for key in geographic:
        var = f.variables[key]
        std = _text_attr(var, "standard_name")
        low = key.lower()
        if len(var.dimensions) != 1:
            raise SeabedError(f"{path}: geographic coordinate {key!r} is not 1-D (curvilinear grids "
                              "are not supported)")
        if std == "latitude" or (not std and low in ("lat", "latitude")):
            lat = lat or key
        elif std == "longitude" or (not std and low in ("lon", "longitude")):
            lon = lon or key
    if lat is None or lon is None:
        raise SeabedError(f"{path}: geographic grid needs both a latitude and a longitude "
                          f"coordinate variable (found {geographic})")
    return lat, lon


def _data_variable(f, variable, path) -> str:
    """The data variable: the one asked for, else the first of :data:`DATA_NAMES`,
    else the one 2-D variable with a CF ``positive`` attribute or a depth /
    height / elevation / altitude ``standard_name``."""
    if variable is not None:
        if variable not in f.variables:
            raise SeabedError(f"{path}: no variable {variable!r}")
        return variable
    names = {k.lower(): k for k in f.variables}
    for cand in DATA_NAMES:
        if cand in names:
            return names[cand]
    found = [key for key, var in f.variables.items() if len(var.dimensions) == 2
             and ("positive" in var.attrs
                  or any(w in _text_attr(var, "standard_name")
                         for w in ("depth", "height", "elevation", "altitude")))]
    if len(found) == 1:
        return found[0]
    raise SeabedError(f"{path}: no elevation variable: none named 'depth', 'elevation' "
                      "or 'z' (variables: " + ", ".join(sorted(f.variables)) + ")")


def _values(var) -> np.ndarray:
    """The variable's values: ``_FillValue``/``missing_value`` cells NaN,
    ``scale_factor`` and ``add_offset`` applied.

    A float32 variable without scale or offset stays float32 (half the
    memory of doubles; every float32 is a double exactly, so no depth
    changes); anything else is read as float64."""
    raw = var[...]
    scaled = "scale_factor" in var.attrs or "add_offset" in var.attrs
    keep32 = isinstance(raw, np.ndarray) and raw.dtype == np.float32 and not scaled
    data = raw if keep32 else np.array(raw, dtype=float)
    for attr in ("_FillValue", "missing_value"):
        if attr in var.attrs:
            fill = _number_attr(var, attr)
            if keep32:     # as in double: only a fill value that is a float32 can match a cell
                if float(np.float32(fill)) == fill:
                    data[data == np.float32(fill)] = np.nan
                continue
            data[data == fill] = np.nan
    if "scale_factor" in var.attrs:
        data = data * _number_attr(var, "scale_factor")
    if "add_offset" in var.attrs:
        data = data + _number_attr(var, "add_offset")
    return data


def _positive(var, variable: str, path) -> str:
    """``"up"`` or ``"down"``: the CF ``positive`` attribute, else ``"down"`` for a
    variable named ``depth`` or with a depth ``standard_name``, else ``"up"``."""
    positive = var.attrs.get("positive")
    if positive is None:
        std = _text_attr(var, "standard_name")
        return "down" if variable.lower() == "depth" or "depth" in std else "up"
    positive = _text_attr(var, "positive")
    if positive not in ("up", "down"):
        raise SeabedError(f"{path}: {variable!r} has positive={positive!r}, "
                          "expected 'up' or 'down'")
    return positive
