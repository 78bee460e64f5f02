"""A current field from a NetCDF file (CF conventions, NetCDF-4 / HDF5) to a
:class:`components.vehicle.current_grid.GridCurrent`.

The velocities: the variables with CF ``standard_name``
``eastward_sea_water_velocity`` and ``northward_sea_water_velocity``, else
the ones named ``u`` and ``v`` (or ``uo``/``vo``, as Copernicus Marine
writes them), u eastward and v northward; units m/s (``cm/s`` converted).
The horizontal coordinates are found as for a seabed grid
(:mod:`components.seabed.netcdf`: north/east, CF projection coordinates,
x/y in this project's NED sense, or latitude/longitude projected by
:func:`components.seabed.geo.local_metric_axes`, about the seabed's
origin when one is given, so both grids share the mission's frame). An
optional depth axis: the one other dimension whose 1-D coordinate is named
``depth``/``z``/``lev``/``level`` or has ``standard_name`` depth or
``axis = "Z"`` (positive down unless ``positive = "up"``). Other
dimensions (a time axis) must have length 1.
"""
from __future__ import annotations

import numpy as np

from ..seabed.geo import local_metric_axes
from ..seabed.netcdf import _coordinates, _text_attr, _values   # shared with the seabed reader
from ..seabed.readers import open_hdf5
from .current_grid import CurrentGridError, GridCurrent

__all__ = ["read_current_netcdf", "load_current", "parse_origin", "EAST_NAMES", "NORTH_NAMES"]

#: CF standard names and variable names (case-insensitive, in this order) of the velocities
EAST_NAMES = ("eastward_sea_water_velocity", ("u", "uo", "water_u"))
NORTH_NAMES = ("northward_sea_water_velocity", ("v", "vo", "water_v"))
_DEPTH_NAMES = ("depth", "z", "lev", "level", "deptht", "depthu", "depthv")
#: units -> factor to m/s
_UNITS = {"": 1.0, "m/s": 1.0, "m s-1": 1.0, "m.s-1": 1.0, "m s**-1": 1.0, "meter second-1": 1.0,
          "meters/second": 1.0, "metre/second": 1.0, "meters per second": 1.0, "m/sec": 1.0,
          "cm/s": 0.01, "cm s-1": 0.01, "cm.s-1": 0.01, "centimeter/second": 0.01}


def read_current_netcdf(path, origin=None) -> GridCurrent:
    """Read the current field of a NetCDF file; ``origin`` ``(lat0, lon0)``:
    project a latitude/longitude grid about that point (the seabed grid's
    origin) instead of its own centre. Errors are one line
    (:class:`CurrentGridError`, or the seabed reader's ``SeabedError``; both
    ``ValueError``)."""
    with open_hdf5(path, "NetCDF", "h5netcdf") as f:
        xkey, ykey, geographic = _coordinates(f, path)
        ukey = _velocity(f, EAST_NAMES, "eastward", path)
        vkey = _velocity(f, NORTH_NAMES, "northward", path)
        xdim = f.variables[xkey].dimensions[0]
        ydim = f.variables[ykey].dimensions[0]
        dims = tuple(f.variables[ukey].dimensions)
        if tuple(f.variables[vkey].dimensions) != dims:
            raise CurrentGridError(f"{path}: {ukey!r} has dimensions {dims}, {vkey!r} "
                                   f"{tuple(f.variables[vkey].dimensions)}: they must be the same")
        if xdim not in dims or ydim not in dims:
            raise CurrentGridError(f"{path}: {ukey!r} has dimensions {dims}, expected {xdim!r} and {ydim!r} "
                                   "among them")
        zdim, zkey = _depth_dimension(f, dims, (xdim, ydim), path)
        order = ([dims.index(zdim)] if zdim else []) + [dims.index(xdim), dims.index(ydim)]
        fields = []
        for key in (vkey, ukey):
            var = f.variables[key]
            data = _values(var) * _unit_factor(var, key, path)
            keep = [slice(None) if d in (xdim, ydim, zdim) else 0 for d in dims]
            data = np.asarray(data)[tuple(keep)] if data.ndim else data
            kept = [d for d in dims if d in (xdim, ydim, zdim)]
            data = np.transpose(data, [kept.index(dims[o]) for o in order])
            fields.append(data)
        xs = np.array(f.variables[xkey][...], dtype=float)
        ys = np.array(f.variables[ykey][...], dtype=float)
        zs = None
        if zkey is not None:
            zvar = f.variables[zkey]
            zs = np.array(zvar[...], dtype=float)
            if _text_attr(zvar, "positive") == "up":
                zs = -zs
    if geographic:
        xs, ys, _ = local_metric_axes(xs, ys, str(path), origin=origin)
    return GridCurrent(xs, ys, fields[0], fields[1], depth=zs, source=str(path))


def parse_origin(text: str):
    """``"lat0,lon0"`` (degrees) -> ``(lat0, lon0)``; ``""`` -> None."""
    text = (text or "").strip()
    if not text:
        return None
    try:
        lat0, lon0 = (float(p) for p in text.split(","))
    except ValueError:
        raise CurrentGridError(f"current origin {text!r}: expected 'lat0,lon0' in degrees") from None
    if not (abs(lat0) <= 90.0 and -180.0 <= lon0 <= 360.0):
        raise CurrentGridError(f"current origin {text!r}: latitude in [-90, 90], longitude in [-180, 360]")
    return lat0, lon0


def load_current(spec: str, origin: str = "", search_dirs=()) -> GridCurrent:
    """The current field of the file ``spec`` (a relative name is looked up in
    the working directory, then in ``search_dirs``, e.g. an FMU's resources),
    projected about ``origin`` (``"lat0,lon0"`` or ``""``, :func:`parse_origin`)."""
    from pathlib import Path
    p = Path(spec).expanduser()
    if not p.is_absolute() and not p.is_file():
        for d in search_dirs:
            if (Path(d) / spec).is_file():
                p = Path(d) / spec
                break
    if not p.is_file():
        raise CurrentGridError(f"{spec}: current file not found")
    return read_current_netcdf(p, parse_origin(origin))


def _velocity(f, names, what: str, path) -> str:
    """The variable of one velocity component: by standard_name, else by name."""
    std, plain = names
    found = [k for k, var in f.variables.items() if _text_attr(var, "standard_name") == std]
    if len(found) == 1:
        return found[0]
    if len(found) > 1:
        raise CurrentGridError(f"{path}: several variables with standard_name {std} ({', '.join(found)})")
    low = {k.lower(): k for k in f.variables}
    for name in plain:
        if name in low:
            return low[name]
    raise CurrentGridError(f"{path}: no {what} velocity: expected a variable with standard_name {std} "
                           f"or named {plain[0]!r} (variables: {', '.join(sorted(f.variables))})")


def _unit_factor(var, key: str, path) -> float:
    units = _text_attr(var, "units").strip()
    if units not in _UNITS:
        raise CurrentGridError(f"{path}: {key!r} has units {units!r}, expected m/s (or cm/s)")
    return _UNITS[units]


def _depth_dimension(f, dims, horizontal, path):
    """``(dimension, coordinate variable)`` of the depth axis, or ``(None, None)``;
    every other dimension must have length 1."""
    zdim = zkey = None
    for d in dims:
        if d in horizontal:
            continue
        size = _dim_size(f, d)
        coord = _coordinate_of(f, d)
        if coord is not None and size > 1:
            var = f.variables[coord]
            is_depth = (coord.lower() in _DEPTH_NAMES or _text_attr(var, "standard_name") == "depth"
                        or _text_attr(var, "axis") == "z")
            if is_depth and zdim is None:
                zdim, zkey = d, coord
                continue
        if size != 1:
            raise CurrentGridError(f"{path}: the velocities have a dimension {d!r} of length {size} that is "
                                   "neither horizontal nor depth: give one time (e.g. ncks -d time,0)")
    return zdim, zkey


def _dim_size(f, d) -> int:
    dim = f.dimensions[d]
    return int(dim.size if hasattr(dim, "size") else len(dim))


def _coordinate_of(f, d):
    """The 1-D coordinate variable of dimension ``d`` (named like it, or the one 1-D variable on it)."""
    if d in f.variables and tuple(f.variables[d].dimensions) == (d,):
        return d
    on = [k for k, var in f.variables.items() if tuple(var.dimensions) == (d,)]
    return on[0] if len(on) == 1 else None
