"""Geographic grids: latitude/longitude axes to the project's local metric frame.

:func:`local_metric_axes` is the local equirectangular projection (WGS 84)
the NetCDF reader applies to grids given in degrees; the frame is x north,
y east (m) about the grid centre.
"""
from __future__ import annotations

import math

import numpy as np

from .base import SeabedError

__all__ = ["local_metric_axes"]

#: WGS 84 ellipsoid (semi-major axis m, first eccentricity squared)
_WGS84_A, _WGS84_E2 = 6378137.0, 6.69437999014e-3


def local_metric_axes(lat, lon, source: str = "<array>", origin=None):
    """Project geographic axes (degrees) to this project's local metric frame.

    Local equirectangular projection about the grid centre
    ``(lat0, lon0)`` on the WGS 84 ellipsoid: ``x = M(lat0) * (lat - lat0)``
    (north) and ``y = N(lat0) * cos(lat0) * (lon - lon0)`` (east), with
    ``M`` and ``N`` the meridional and prime-vertical radii of curvature
    (angles in radians). A regular lat/lon grid stays a regular metric grid.
    Distances are exact along the central meridian and parallel; east
    distances elsewhere are off by the factor ``cos(lat) / cos(lat0)``:
    about ``tan(lat0) * (lat - lat0)``, e.g. 0.15 % at the north and south
    edges of a 0.1 deg tall grid at 60 deg N, 0.03 % at 20 deg N.

    ``origin`` (``(lat0, lon0)``, degrees) projects about that point instead
    of the grid centre: a second grid (a current field) in the frame of the
    first (the seabed). Returns ``(x, y, (lat0, lon0))``.
    """
    la = np.asarray(lat, float)
    lo = np.asarray(lon, float)
    if la.size and not (np.all(np.isfinite(la)) and np.all(np.abs(la) <= 90.0)):
        raise SeabedError(f"{source}: latitude values {float(np.nanmin(la)):g} .. {float(np.nanmax(la)):g} "
                          "lie outside [-90, 90] degrees")
    if lo.size and not (np.all(np.isfinite(lo)) and np.all((lo >= -180.0) & (lo <= 360.0))):
        raise SeabedError(f"{source}: longitude values {float(np.nanmin(lo)):g} .. {float(np.nanmax(lo)):g} "
                          "lie outside [-180, 360] degrees")
    if origin is None:
        lat0 = 0.5 * (float(la.min()) + float(la.max()))
        lon0 = 0.5 * (float(lo.min()) + float(lo.max()))
    else:
        lat0, lon0 = float(origin[0]), float(origin[1])
    if abs(lat0) > 85.0:
        raise SeabedError(f"{source}: grid centre at latitude {lat0:g} deg: the local projection "
                          "is not usable within 5 deg of a pole")
    phi = math.radians(lat0)
    w = math.sqrt(1.0 - _WGS84_E2 * math.sin(phi) ** 2)
    m_rad = _WGS84_A * (1.0 - _WGS84_E2) / w ** 3
    n_rad = _WGS84_A / w
    x = m_rad * np.radians(la - lat0)
    y = n_rad * math.cos(phi) * np.radians(lo - lon0)
    return x, y, (lat0, lon0)
