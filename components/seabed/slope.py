"""The largest slope of a gridded seabed's bilinear patches, scanned in
blocks of rows in the grid's own type (a float32 survey grid is never
copied whole to double) with the same result to the last bit as the
whole-grid double scan. The ray cast's Lipschitz skip uses it
(:mod:`components.seabed.grid`)."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["grid_max_slope"]

#: rows of cells per block of the maximum-slope scan (bounds its temporaries)
_SLOPE_BLOCK_ROWS = 256
#: relative margin of the slope screen: far above its rounding (float32: ~1e-6, float64: ~1e-15)
_SCREEN_MARGIN = {np.dtype(np.float32): 1e-4, np.dtype(np.float64): 1e-9}
#: below this squared slope the screen's float32 squares may be subnormal (inexact): scanned exactly
_SCREEN_MIN = 1e-30


def grid_max_slope(d: np.ndarray, dx: float, dy: float) -> float:
    """The largest |∇depth| over the bilinear patches (times 1 + 1e-12).

    |∇| of a bilinear patch is the norm of an affine map: largest at a
    corner, ``hypot`` of a north and an east difference quotient in double.
    A cheap screen in the grid's own type (the larger squared quotient of
    each direction, summed) finds, block of rows by block, the cells within
    a relative margin of the largest; only those get the exact four corner
    ``hypot`` s. The margin is far wider than the screen's rounding, so the
    cell with the largest exact value is always among them and the result is
    the same to the last bit as the whole-grid float64 scan.
    """
    nx = d.shape[0]
    margin = _SCREEN_MARGIN.get(d.dtype, None)
    best, best_s2 = -math.inf, -math.inf
    for i0 in range(0, nx - 1, _SLOPE_BLOCK_ROWS):
        b = d[i0:min(i0 + _SLOPE_BLOCK_ROWS, nx - 1) + 1]
        if margin is None:
            best = max(best, _exact_corners(np.asarray(b, dtype=float), dx, dy, None))
            continue
        gx2 = np.square(np.diff(b, axis=0) * b.dtype.type(1.0 / dx))
        gy2 = np.square(np.diff(b, axis=1) * b.dtype.type(1.0 / dy))
        s2 = np.maximum(gx2[:, :-1], gx2[:, 1:])
        s2 += np.maximum(gy2[:-1, :], gy2[1:, :])
        top = float(s2.max())
        if not (math.isfinite(top) and top > _SCREEN_MIN):   # flat, subnormal or overflowing: exactly
            best = max(best, _exact_corners(np.asarray(b, dtype=float), dx, dy, None))
            continue
        if top < best_s2 * (1.0 - margin):             # no cell here can beat one already seen
            continue
        best_s2 = max(best_s2, top)
        cells = np.nonzero(s2 >= top * (1.0 - margin))
        best = max(best, _exact_corners(b, dx, dy, cells))
    return best * (1.0 + 1e-12)


def _exact_corners(b: np.ndarray, dx: float, dy: float, cells) -> float:
    """The largest of the four corner slopes ``hypot(gx, gy)`` (in double) of
    the cells ``cells`` (row, column index arrays; None: all) of block ``b``."""
    if cells is None:
        gx = np.diff(b, axis=0) / dx        # (rows, ny)
        gy = np.diff(b, axis=1) / dy        # (rows + 1, ny - 1)
        return float(np.maximum.reduce([
            np.hypot(gx[:, :-1], gy[:-1, :]), np.hypot(gx[:, 1:], gy[:-1, :]),
            np.hypot(gx[:, :-1], gy[1:, :]), np.hypot(gx[:, 1:], gy[1:, :])]).max())
    i, j = cells
    d00, d01 = b[i, j].astype(float), b[i, j + 1].astype(float)
    d10, d11 = b[i + 1, j].astype(float), b[i + 1, j + 1].astype(float)
    gx_l, gx_r = (d10 - d00) / dx, (d11 - d01) / dx
    gy_b, gy_t = (d01 - d00) / dy, (d11 - d10) / dy
    return float(np.maximum.reduce([np.hypot(gx_l, gy_b), np.hypot(gx_r, gy_b),
                                    np.hypot(gx_l, gy_t), np.hypot(gx_r, gy_t)]).max())
