"""A gridded current field: ``velocity(x, y, z) -> (V_N, V_E)`` interpolated
in a grid of the horizontal current (``docs/navigation_and_currents.md``).

The field is given at the nodes of a rectilinear grid, x north and y east
in the mission's frame (m), optionally at several depths z (m, positive
down): the northward and eastward velocities V_N, V_E (m/s) of an ocean
model or an ADCP survey. Between the nodes it is interpolated linearly in
each axis — bilinear in (x, y), trilinear with a depth axis:

    V(x, y, z) = lerp_z(lerp_y(lerp_x(V_ijk, V_i+1,jk), ...), ...),
    lerp(a, b, t) = a + t·(b − a),  t = (x − x_i)/(x_i+1 − x_i)          (C3)

so a field that is linear in x, y and z is reproduced exactly and a uniform
field gives the constant to the last bit. Above the shallowest and below the
deepest level the nearest level holds (an ocean model's levels are cell
centres; the water above the first is the surface layer). Horizontally the
grid is the field's domain: a point outside it, or a cell with no data (a
fill value, NaN: land, or below the model's seabed), raises
:class:`CurrentGridError` naming the place — the vehicle left the field.

The vehicle samples the field at the start of each integration step (eq C1
of :mod:`components.vehicle.current`); a sample is a bisection per axis and
a few multiplications on Python floats (no numpy per call).
"""
from __future__ import annotations

from bisect import bisect_right
from typing import Optional, Sequence

import numpy as np

__all__ = ["CurrentGridError", "GridCurrent"]


class CurrentGridError(ValueError):
    """The current field is not defined at a point (outside the grid, no data),
    or the grid itself is malformed."""


def _axis(values, name: str, source: str, min_len: int) -> tuple[np.ndarray, bool]:
    """A strictly monotone coordinate axis as increasing floats, and whether it was reversed."""
    a = np.asarray(values, dtype=float).ravel()
    if a.size < min_len:
        raise CurrentGridError(f"{source}: the {name} axis has {a.size} point(s), needs at least {min_len}")
    if not np.all(np.isfinite(a)):
        raise CurrentGridError(f"{source}: the {name} axis has non-finite values")
    if a.size == 1:
        return a, False
    d = np.diff(a)
    if np.all(d < 0):
        return a[::-1].copy(), True
    if not np.all(d > 0):
        raise CurrentGridError(f"{source}: the {name} axis is not strictly monotone")
    return a, False


class GridCurrent:
    """Eq (C3): the current interpolated in a grid.

    Parameters
    ----------
    north, east : 1-D arrays
        Node coordinates (m), x north and y east; at least two each, strictly
        monotone (either direction).
    v_north, v_east : arrays
        Northward and eastward velocity (m/s), shape ``(len(north), len(east))``
        or, with ``depth``, ``(len(depth), len(north), len(east))``; NaN where
        the field has no data.
    depth : 1-D array, optional
        Depths of the levels (m, positive down), strictly monotone.
    source : str
        For messages (the file name).
    """

    def __init__(self, north, east, v_north, v_east, depth: Optional[Sequence[float]] = None,
                 source: str = "<array>"):
        self.source = source
        xs, rx = _axis(north, "north (x)", source, 2)
        ys, ry = _axis(east, "east (y)", source, 2)
        zs, rz = _axis([0.0] if depth is None else depth, "depth", source, 1)
        shape = (zs.size, xs.size, ys.size)
        fields = []
        for name, v in (("v_north", v_north), ("v_east", v_east)):
            a = np.asarray(v, dtype=float)
            if a.ndim == 2 and depth is None:
                a = a[np.newaxis]
            if a.shape != shape:
                raise CurrentGridError(f"{source}: {name} has shape {np.shape(v)}, expected "
                                       f"{shape[1:] if depth is None else shape} (depth, north, east)")
            a = a[::-1 if rz else 1, ::-1 if rx else 1, ::-1 if ry else 1]
            if np.any(np.isinf(a)):
                raise CurrentGridError(f"{source}: {name} has infinite values")
            fields.append(a)
        if not np.any(np.isfinite(fields[0]) & np.isfinite(fields[1])):
            raise CurrentGridError(f"{source}: the current grid has no data (every cell is a fill value)")
        self.north, self.east, self.depth = xs, ys, (None if depth is None else zs)
        self.v_north, self.v_east = fields
        #: (x_min, x_max, y_min, y_max) of the domain (m)
        self.bounds = (float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1]))
        # the hot path works on Python floats
        self._xs, self._ys, self._zs = xs.tolist(), ys.tolist(), zs.tolist()
        self._nx, self._ny, self._nz = xs.size, ys.size, zs.size
        self._vn = fields[0].ravel().tolist()
        self._ve = fields[1].ravel().tolist()

    def contains(self, x: float, y: float) -> bool:
        """True when (x, y) lies in the grid's horizontal domain (edges included)."""
        x0, x1, y0, y1 = self.bounds
        return x0 <= x <= x1 and y0 <= y <= y1

    def describe(self) -> str:
        """The domain in words (for messages)."""
        x0, x1, y0, y1 = self.bounds
        text = f"x north {x0:g} .. {x1:g} m, y east {y0:g} .. {y1:g} m"
        if self.depth is not None:
            text += f", levels at depth {self._zs[0]:g} .. {self._zs[-1]:g} m"
        return text

    @staticmethod
    def _cell(axis: list, n: int, v: float) -> tuple[int, float]:
        """Index of the cell holding ``v`` (``axis[i] <= v <= axis[i+1]``) and the fraction in it."""
        i = bisect_right(axis, v) - 1
        if i < 0:
            i = 0
        elif i > n - 2:
            i = n - 2
        a = axis[i]
        return i, (v - a) / (axis[i + 1] - a)

    def velocity(self, x: float, y: float, z: float) -> tuple[float, float]:
        """Eq (C3): ``(V_N, V_E)`` (m/s) at north x, east y, depth z (m)."""
        x0, x1, y0, y1 = self.bounds
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise CurrentGridError(f"the vehicle left the current grid {self.source} at x={x:.1f} m, "
                                   f"y={y:.1f} m, depth {z:.1f} m (the grid: {self.describe()})")
        i, tx = self._cell(self._xs, self._nx, x)
        j, ty = self._cell(self._ys, self._ny, y)
        nz = self._nz
        if nz == 1:
            k, tz = 0, 0.0
        else:
            zs = self._zs
            zc = zs[0] if z < zs[0] else (zs[-1] if z > zs[-1] else z)   # the nearest level holds
            k, tz = self._cell(zs, nz, zc)
        vn = self._interp(self._vn, i, j, k, tx, ty, tz)
        ve = self._interp(self._ve, i, j, k, tx, ty, tz)
        if vn != vn or ve != ve:         # NaN: a fill value in the cell
            raise CurrentGridError(f"the current grid {self.source} has no data at x={x:.1f} m, y={y:.1f} m, "
                                   f"depth {z:.1f} m (a fill value in the cell: land or below the model's "
                                   "seabed)")
        return vn, ve

    def _interp(self, v: list, i: int, j: int, k: int, tx: float, ty: float, tz: float) -> float:
        """Eq (C3) in one field (flat, index ``(k·nx + i)·ny + j``)."""
        ny = self._ny
        b = (k * self._nx + i) * ny + j
        r = self._bilinear(v, b, ny, tx, ty)
        if tz != 0.0:
            r2 = self._bilinear(v, b + self._nx * ny, ny, tx, ty)
            r = r + tz * (r2 - r)
        return r

    @staticmethod
    def _bilinear(v: list, b: int, ny: int, tx: float, ty: float) -> float:
        v00, v01, v10, v11 = v[b], v[b + 1], v[b + ny], v[b + ny + 1]
        r0 = v00 + tx * (v10 - v00)          # along x at y_j
        r1 = v01 + tx * (v11 - v01)          # along x at y_j+1
        return r0 + ty * (r1 - r0)
