"""Gridded bathymetry: a regular grid, bilinear between the nodes, and its exact ray cast.

:class:`GridSeabed` holds depth (m, positive down) on a regular north/east
grid, interpolates bilinearly and intersects rays exactly with the bilinear
surface (a walk through the cells, solving in each the quadratic the patch
gives along the ray). Files are read by :mod:`components.seabed.readers`
(ESRI ASCII, BAG) and :mod:`components.seabed.netcdf` (NetCDF);
:func:`check_axis` is the axis check the grid and the ESRI writer share.
"""
from __future__ import annotations

import math

import numpy as np

from .base import Seabed, SeabedError, SeabedNoData, SeabedOutOfBounds
from .netcdf import read_netcdf
from .nodata import fill_holes, valid_cells
from .readers import GridData, read_bag, read_esri_ascii
from .slope import grid_max_slope

__all__ = ["GridSeabed", "check_axis", "regular_grid", "grid_max_slope", "count_finite"]

_AXIS_RTOL = 1e-6


def check_axis(values, label: str, source: str) -> tuple[np.ndarray, bool]:
    """Validate a grid axis; returns (increasing axis, flipped?)."""
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SeabedError(f"{source}: {label} axis is not numeric ({exc})") from None
    if a.ndim != 1:
        raise SeabedError(f"{source}: {label} axis must be 1-D, has shape {a.shape}")
    if a.size < 2:
        raise SeabedError(f"{source}: {label} axis needs at least 2 points, has {a.size}")
    if not np.all(np.isfinite(a)):
        raise SeabedError(f"{source}: {label} axis contains NaN or infinite values")
    diff = np.diff(a)
    flipped = False
    if np.all(diff < 0):
        a = a[::-1].copy()
        diff = -diff[::-1]
        flipped = True
    elif not np.all(diff > 0):
        k = int(np.argmax(diff <= 0)) if np.any(diff > 0) else 0
        raise SeabedError(f"{source}: {label} axis is not strictly monotonic "
                          f"(at index {k}: {a[k]!r} -> {a[k + 1]!r})")
    h = (a[-1] - a[0]) / (a.size - 1)
    dev = float(np.max(np.abs(diff - h)))
    if dev > _AXIS_RTOL * h:
        raise SeabedError(f"{source}: {label} axis is not regularly spaced "
                          f"(spacing {h:g} m, deviation up to {dev:g} m)")
    return a, flipped


def regular_grid(x, y, depth, source: str, owned: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(x, y, depth)`` with both axes checked (:func:`check_axis`) and
    increasing, and ``depth`` (shape ``(len(x), len(y))``) flipped with them.

    ``depth`` is copied to float64, except with ``owned`` (an array a reader
    made and hands over): then a float32 or float64 array is kept as it is (a
    view, flipped); a float32 survey grid so takes half the memory and no
    value changes (every float32 converts to double exactly)."""
    xa, fx = check_axis(x, "x (north)", source)
    ya, fy = check_axis(y, "y (east)", source)
    try:
        if owned and isinstance(depth, np.ndarray) and depth.dtype in (np.float32, np.float64):
            d = depth
        else:
            d = np.array(depth, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SeabedError(f"{source}: depth values are not numeric ({exc})") from None
    if d.shape != (xa.size, ya.size):
        raise SeabedError(f"{source}: depth has shape {d.shape}, expected "
                          f"{(xa.size, ya.size)} = (len(x), len(y))")
    if fx:
        d = d[::-1, :]
    if fy:
        d = d[:, ::-1]
    return xa, ya, d


class GridSeabed(Seabed):
    """Depth on a regular grid, bilinear between the nodes.

    Parameters
    ----------
    x : array_like, shape (nx,)
        North coordinates of the nodes (m), strictly monotonic and regular
        (a decreasing axis is flipped together with the data).
    y : array_like, shape (ny,)
        East coordinates of the nodes (m), likewise.
    depth : array_like, shape (nx, ny)
        ``depth[i, j]`` is the depth (m, positive down) at ``(x[i], y[j])``.
    name : str
        Identifier.
    source : str
        Where the data came from (file name), used in error messages.

    Raises
    ------
    SeabedError
        Axes not 1-D, not strictly monotonic, not regular, fewer than 2
        nodes, shape mismatch, or NaN / infinite depths.

    Notes
    -----
    The extent is node-to-node: ``bounds = (x[0], x[-1], y[0], y[-1])``.
    Queries outside raise :class:`SeabedOutOfBounds`. The gradient is that
    of the bilinear patch containing the point (on a cell edge, the cell
    with the larger index unless the point lies on the last node line);
    it is discontinuous across cell edges.
    """

    #: ``(lat0, lon0)`` (degrees) of the local projection of a grid read in
    #: latitude/longitude (:func:`components.seabed.geo.local_metric_axes`), else None
    geographic_origin = None

    def __init__(self, x, y, depth, name: str = "grid", source: str = "<array>", *, owned: bool = False):
        xa, ya, d = regular_grid(x, y, depth, source, owned)
        self.nodata_nodes = int(d.size - count_finite(d))      # no whole-grid mask unless there are holes
        self.valid_cells = None          # no NODATA: every cell has data
        if self.nodata_nodes:
            d[~np.isfinite(d)] = np.nan
            self.valid_cells = valid_cells(d)
            self.valid_cells.setflags(write=False)
            if not self.valid_cells.any():
                raise SeabedError(f"{source}: {self.nodata_nodes} of {d.size} depth cells are NaN, NODATA or "
                                  "infinite: no grid cell has data at all four of its nodes")
        self.name = name
        self.source = source
        self.x = xa
        self.y = ya
        self.depth_grid = np.ascontiguousarray(d)
        self.depth_grid.setflags(write=False)
        self._setup()

    @classmethod
    def from_checked(cls, x, y, depth, max_slope: float, name: str, source: str, valid=None,
                     nodata_nodes: int = 0) -> "GridSeabed":
        """A grid from the parts of one already built and checked (the shared
        grids of :mod:`components.seabed.shared`): no check, no copy, the
        maximum slope and the cells with data as computed then."""
        grid = cls.__new__(cls)
        grid.name, grid.source, grid.x, grid.y, grid.depth_grid = name, source, x, y, depth
        grid.valid_cells, grid.nodata_nodes = valid, nodata_nodes
        grid._setup(max_slope)
        return grid

    def _setup(self, max_slope: float | None = None) -> None:
        xa, ya, d = self.x, self.y, self.depth_grid
        self.nx, self.ny = d.shape
        self.dx = float((xa[-1] - xa[0]) / (self.nx - 1))
        self.dy = float((ya[-1] - ya[0]) / (self.ny - 1))
        self._x0 = float(xa[0])
        self._y0 = float(ya[0])
        self._fxmax = float(self.nx - 1)
        self._fymax = float(self.ny - 1)
        self.bounds = (float(xa[0]), float(xa[-1]), float(ya[0]), float(ya[-1]))
        # a float32 grid's cells are read as Python floats (doubles, exactly)
        self._mv = memoryview(np.ascontiguousarray(d).ravel())
        if max_slope is not None:
            self.max_slope = max_slope
        elif self.nodata_nodes:      # holes (NaN): the whole-grid scan, NaN cells left out
            gx = np.diff(np.asarray(d, dtype=float), axis=0) / self.dx        # (nx-1, ny)
            gy = np.diff(np.asarray(d, dtype=float), axis=1) / self.dy        # (nx, ny-1)
            corner = np.maximum.reduce([
                np.hypot(gx[:, :-1], gy[:-1, :]), np.hypot(gx[:, 1:], gy[:-1, :]),
                np.hypot(gx[:, :-1], gy[1:, :]), np.hypot(gx[:, 1:], gy[1:, :])])
            self.max_slope = float(np.nanmax(corner)) * (1.0 + 1e-12)
        else:
            self.max_slope = grid_max_slope(d, self.dx, self.dy)
        self.max_curvature = math.inf          # kinks across cell edges

    #: what ``--fill-nodata`` filled (:class:`components.seabed.nodata.FillReport`), else None
    nodata_fill = None

    def __reduce__(self):
        return (_rebuild, (type(self), self.x, self.y, self.depth_grid, self.name, self.source),
                {"geographic_origin": self.geographic_origin, "nodata_fill": self.nodata_fill})

    # -- evaluation ---------------------------------------------------------
    def _out_of_bounds(self, x, y) -> SeabedOutOfBounds:
        x0, x1, y0, y1 = self.bounds
        return SeabedOutOfBounds(
            f"point (x={x!r}, y={y!r}) m is outside the grid {self.name!r} "
            f"(x north {x0:g}..{x1:g} m, y east {y0:g}..{y1:g} m)")

    def _no_data(self, x, y, beam: bool = False) -> SeabedNoData:
        where = f"(x={x:.2f}, y={y:.2f}) m"
        return SeabedNoData((f"NODATA (no survey data) at {where}" if beam else
                             f"point {where} is over NODATA (no survey data)") + f" in the grid {self.name!r}")

    def _cell(self, x: float, y: float):
        fx = (x - self._x0) / self.dx
        fy = (y - self._y0) / self.dy
        if not (-1e-9 <= fx <= self._fxmax + 1e-9 and -1e-9 <= fy <= self._fymax + 1e-9):
            raise self._out_of_bounds(x, y)
        i = int(fx) if fx > 0.0 else 0
        j = int(fy) if fy > 0.0 else 0
        if i > self.nx - 2:
            i = self.nx - 2
        if j > self.ny - 2:
            j = self.ny - 2
        return i, j, fx - i, fy - j

    def depth(self, x: float, y: float) -> float:
        i, j, tx, ty = self._cell(x, y)
        mv = self._mv
        k = i * self.ny + j
        d00 = mv[k]
        d01 = mv[k + 1]
        d10 = mv[k + self.ny]
        d11 = mv[k + self.ny + 1]
        r = d00 + tx * (d10 - d00) + ty * (d01 - d00) + tx * ty * (d00 - d01 - d10 + d11)
        if r != r:
            raise self._no_data(x, y)
        return r

    def depth_and_gradient(self, x: float, y: float):
        i, j, tx, ty = self._cell(x, y)
        mv = self._mv
        k = i * self.ny + j
        d00 = mv[k]
        d01 = mv[k + 1]
        d10 = mv[k + self.ny]
        d11 = mv[k + self.ny + 1]
        c11 = d00 - d01 - d10 + d11
        c10 = d10 - d00
        c01 = d01 - d00
        if c11 != c11:
            raise self._no_data(x, y)
        return (d00 + tx * c10 + ty * c01 + tx * ty * c11,
                (c10 + ty * c11) / self.dx, (c01 + tx * c11) / self.dy)

    def depth_array(self, x, y) -> np.ndarray:
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        fx = (x - self._x0) / self.dx
        fy = (y - self._y0) / self.dy
        ok = ((fx >= -1e-9) & (fx <= self._fxmax + 1e-9)
              & (fy >= -1e-9) & (fy <= self._fymax + 1e-9))
        if not np.all(ok):
            k = np.argmin(ok.ravel())
            raise self._out_of_bounds(float(x.ravel()[k]), float(y.ravel()[k]))
        out = self._bilinear(fx, fy)
        if self.nodata_nodes:
            nan = np.isnan(out)
            if nan.any():
                k = int(np.argmax(nan.ravel()))
                raise self._no_data(float(x.ravel()[k]), float(y.ravel()[k]))
        return out

    def depth_or_nan(self, x, y) -> np.ndarray:
        """:meth:`depth_array`, NaN outside the grid and over NODATA instead of an error (maps)."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        fx = (x - self._x0) / self.dx
        fy = (y - self._y0) / self.dy
        ok = ((fx >= -1e-9) & (fx <= self._fxmax + 1e-9)
              & (fy >= -1e-9) & (fy <= self._fymax + 1e-9))
        return np.where(ok, self._bilinear(fx, fy), np.nan)

    def covers(self, x, y) -> np.ndarray:
        """True where :meth:`depth_array` has a value: inside the grid, not over NODATA."""
        return np.isfinite(self.depth_or_nan(x, y))

    def _bilinear(self, fx, fy) -> np.ndarray:
        i = np.clip(np.floor(fx).astype(np.intp), 0, self.nx - 2)
        j = np.clip(np.floor(fy).astype(np.intp), 0, self.ny - 2)
        tx = fx - i
        ty = fy - j
        d = self.depth_grid
        d00 = np.asarray(d[i, j], dtype=float)        # float32 cells in double, as the ray cast reads them
        d01 = np.asarray(d[i, j + 1], dtype=float)
        d10 = np.asarray(d[i + 1, j], dtype=float)
        d11 = np.asarray(d[i + 1, j + 1], dtype=float)
        return d00 + tx * (d10 - d00) + ty * (d01 - d00) + tx * ty * (d00 - d01 - d10 + d11)

    # -- ray cast: Lipschitz skip, then exact walk through the cells -------
    def ray_intersect(self, x, y, z, ex, ey, ez, s_max, origin=None):
        """First intersection, exact for the bilinear surface.

        Like :meth:`Seabed.ray_intersect`, but the search stops where the
        ray leaves the grid (``None``: no return). Far from the seabed the
        ray advances by Lipschitz-safe steps ``−f/(ez + L·c)``; within a
        cell of the surface it walks cell by cell, and in each cell solves
        the quadratic that the bilinear patch gives along the ray, so no
        intersection can be missed.
        """
        d = origin[0] if origin is not None else self.depth(x, y)
        f = z - d
        if f >= 0.0:
            return 0.0
        ch = math.hypot(ex, ey)
        if ch == 0.0:
            if ez <= 0.0:
                return None
            s = -f / ez
            return s if s <= s_max else None
        x0, x1, y0, y1 = self.bounds
        s_lim = s_max
        if ex > 0.0:
            s_lim = min(s_lim, (x1 - x) / ex)
        elif ex < 0.0:
            s_lim = min(s_lim, (x0 - x) / ex)
        if ey > 0.0:
            s_lim = min(s_lim, (y1 - y) / ey)
        elif ey < 0.0:
            s_lim = min(s_lim, (y0 - y) / ey)
        lam = ez + self.max_slope * ch
        if not lam > 0.0:
            return None
        cell = min(self.dx, self.dy)
        s = 0.0
        while self.valid_cells is None:    # with holes the skip could pass over one: walk every cell
            step = -f / lam
            if step < cell:
                break
            s_new = s + step
            if s_new >= s_lim:
                return None
            f_new = z + s_new * ez - self.depth(x + s_new * ex, y + s_new * ey)
            if f_new >= 0.0:         # only by rounding: walk from s
                break
            s, f = s_new, f_new
        return self._walk(x, y, z, ex, ey, ez, s, s_lim)

    def _walk(self, x, y, z, ex, ey, ez, s, s_lim):
        X0, Y0, hx, hy = self._x0, self._y0, self.dx, self.dy
        nx, ny, mv = self.nx, self.ny, self._mv
        fx = (x + s * ex - X0) / hx
        fy = (y + s * ey - Y0) / hy
        i = math.ceil(fx) - 1 if ex < 0.0 else math.floor(fx)
        j = math.ceil(fy) - 1 if ey < 0.0 else math.floor(fy)
        i = min(max(i, 0), nx - 2)
        j = min(max(j, 0), ny - 2)
        di = 1 if ex > 0.0 else -1
        dj = 1 if ey > 0.0 else -1
        ax = ex / hx
        ay = ey / hy
        inf = math.inf
        while True:
            if ex > 0.0:
                tx = (X0 + (i + 1) * hx - x) / ex
            elif ex < 0.0:
                tx = (X0 + i * hx - x) / ex
            else:
                tx = inf
            if ey > 0.0:
                ty = (Y0 + (j + 1) * hy - y) / ey
            elif ey < 0.0:
                ty = (Y0 + j * hy - y) / ey
            else:
                ty = inf
            s_out = min(tx, ty, s_lim)
            length = s_out - s if s_out > s else 0.0
            k = i * ny + j
            d00 = mv[k]
            d01 = mv[k + 1]
            d10 = mv[k + ny]
            d11 = mv[k + ny + 1]
            c10 = d10 - d00
            c01 = d01 - d00
            c11 = d00 - d01 - d10 + d11
            if c11 != c11:           # a cell without data before the first hit
                raise self._no_data(x + s * ex, y + s * ey, beam=True)
            X = (x + s * ex - X0) / hx - i
            Y = (y + s * ey - Y0) / hy - j
            C = z + s * ez - (d00 + c10 * X + c01 * Y + c11 * X * Y)
            B = ez - (c10 * ax + c01 * ay + c11 * (X * ay + Y * ax))
            A = -c11 * ax * ay
            r = _first_root(A, B, C, length)
            if r is not None:
                return s + r
            if s_out >= s_lim:
                return None
            if tx <= ty:
                i += di
            if ty <= tx:
                j += dj
            if not (0 <= i <= nx - 2 and 0 <= j <= ny - 2):
                return None
            s = s_out

    # -- file formats (the readers return arrays; the constructor checks them) ----
    @classmethod
    def from_data(cls, data: GridData, fill_nodata_m: float | None = None) -> "GridSeabed":
        """A grid from what a reader returned (:class:`components.seabed.readers.GridData`);
        with ``fill_nodata_m`` its holes up to that width (m) interpolated
        (:func:`components.seabed.nodata.fill_holes`, reported in :attr:`nodata_fill`)."""
        report = None
        depth = data.depth
        if fill_nodata_m is not None:
            xa, ya, depth = regular_grid(data.north, data.east, data.depth, data.source)
            depth, report = fill_holes(xa, ya, depth, fill_nodata_m)
            data = data._replace(north=xa, east=ya)
        grid = cls(data.north, data.east, depth, name=data.name, source=data.source, owned=True)
        grid.nodata_fill = report
        if data.geographic_origin is not None:
            grid.geographic_origin = data.geographic_origin
        return grid

    @classmethod
    def from_esri_ascii(cls, path, values: str = "elevation") -> "GridSeabed":
        """Load an ESRI ASCII grid (``.asc``); see
        :func:`components.seabed.readers.read_esri_ascii` (``values`` is
        ``"elevation"``, positive up, the default, or ``"depth"``)."""
        return cls.from_data(read_esri_ascii(path, values))

    @classmethod
    def from_netcdf(cls, path, variable: str | None = None) -> "GridSeabed":
        """Load a NetCDF-4 / HDF5 grid (``.nc``); see
        :func:`components.seabed.netcdf.read_netcdf`. A grid in degrees keeps
        its projection origin ``(lat0, lon0)`` in :attr:`geographic_origin`."""
        return cls.from_data(read_netcdf(path, variable))

    @classmethod
    def from_bag(cls, path) -> "GridSeabed":
        """Load a Bathymetric Attributed Grid (BAG, HDF5); see
        :func:`components.seabed.readers.read_bag`."""
        return cls.from_data(read_bag(path))


def count_finite(d: np.ndarray) -> int:
    """Number of finite cells, in blocks of rows (no whole-grid mask)."""
    step = max(1, (1 << 22) // max(1, d.shape[1]))
    return sum(int(np.count_nonzero(np.isfinite(d[i:i + step]))) for i in range(0, d.shape[0], step))


def _rebuild(cls, x, y, depth, name, source):
    """Unpickle a grid keeping its depths' type (float32 stays float32)."""
    return cls(x, y, depth, name=name, source=source, owned=True)


def _first_root(A: float, B: float, C: float, length: float) -> float | None:
    """Smallest σ in [0, length] with Aσ² + Bσ + C = 0, given C < 0.

    Returns 0.0 when ``C >= 0`` (already at or below the surface) and
    ``None`` when there is no root in the interval.
    """
    if C >= 0.0:
        return 0.0
    tol = 1e-12 * (1.0 + length)
    if A == 0.0:
        if B <= 0.0:
            return None
        r = -C / B
        return min(r, length) if r <= length + tol else None
    disc = B * B - 4.0 * A * C
    if disc < 0.0:
        return None
    q = -0.5 * (B + math.copysign(math.sqrt(disc), B))
    best = None
    for r in ((q / A, C / q) if q != 0.0 else (-B / (2.0 * A),)):
        if -tol <= r <= length + tol and (best is None or r < best):
            best = r
    if best is None:
        return None
    return min(max(best, 0.0), length)
