"""Grids with holes: where the data is, the first hole on a track, the longest
straight line inside the data, and filling small holes.

A survey grid has NODATA nodes outside its swath and under gaps in the
coverage. A bilinear cell of :class:`components.seabed.grid.GridSeabed` has
data when its four nodes have; everything here works on that cell mask
(``valid[i, j]`` for the cell between nodes ``i, i+1`` north and ``j, j+1``
east). scipy's ``ndimage`` (connected regions, distance transform) is
imported only for a grid that has holes.
"""
from __future__ import annotations

import math
from typing import List, NamedTuple, Optional, Tuple

import numpy as np

from .base import SeabedError

__all__ = ["valid_cells", "first_nodata_on_segment", "longest_valid_line", "fill_holes", "FillReport",
           "FilledHole", "NodataHit", "LONGEST_LINE_CANDIDATES"]

#: boundary cells of the largest region tried as line ends (spread along its outline)
LONGEST_LINE_CANDIDATES = 400
#: candidate lines checked exactly at most (longest first) before giving up
_MAX_EXACT_CHECKS = 2000


class NodataHit(NamedTuple):
    """Where a segment first enters a cell without data."""

    x: float            #: entry point, north (m)
    y: float            #: entry point, east (m)
    distance_m: float   #: from the segment's start (m)
    cell_x: float       #: centre of that cell, north (m)
    cell_y: float       #: centre of that cell, east (m)


class FilledHole(NamedTuple):
    """One hole interpolated by :func:`fill_holes`."""

    nodes: int          #: grid nodes filled
    across_m: float     #: its width: twice the largest distance of one of its nodes to data (m)
    x: float            #: centre of the hole, north (m)
    y: float            #: centre of the hole, east (m)


class FillReport(NamedTuple):
    """What :func:`fill_holes` did."""

    max_across_m: float            #: the ``--fill-nodata`` bound (m)
    holes: List[FilledHole]        #: the holes filled, largest first
    filled_nodes: int              #: nodes filled in all
    remaining_nodes: int           #: NODATA nodes left (wider holes, the grid's edges)
    remaining_holes: int           #: regions of NODATA left


def valid_cells(depth: np.ndarray) -> np.ndarray:
    """``(nx-1, ny-1)`` mask of the cells whose four nodes are finite."""
    ok = np.isfinite(depth)
    return ok[:-1, :-1] & ok[1:, :-1] & ok[:-1, 1:] & ok[1:, 1:]


def first_nodata_on_segment(grid, p, q) -> Optional[NodataHit]:
    """The first cell without data that the segment ``p → q`` (m, inside the
    grid's bounds) enters, or None. An exact walk through the cells
    (Amanatides–Woo); a segment through a node also counts the two cells
    beside it (conservative)."""
    valid = grid.valid_cells
    if valid is None:
        return None
    nc_x, nc_y = valid.shape
    fx0, fy0 = (p[0] - grid.x[0]) / grid.dx, (p[1] - grid.y[0]) / grid.dy
    ddx, ddy = (q[0] - p[0]) / grid.dx, (q[1] - p[1]) / grid.dy
    length = math.hypot(q[0] - p[0], q[1] - p[1])
    i = math.ceil(fx0) - 1 if ddx < 0 else math.floor(fx0)
    j = math.ceil(fy0) - 1 if ddy < 0 else math.floor(fy0)
    i, j = min(max(i, 0), nc_x - 1), min(max(j, 0), nc_y - 1)
    di, dj = (1 if ddx > 0 else -1), (1 if ddy > 0 else -1)

    def hit(t, ci, cj):
        return NodataHit(p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), t * length,
                         float(grid.x[0] + (ci + 0.5) * grid.dx), float(grid.y[0] + (cj + 0.5) * grid.dy))

    t = 0.0
    while True:
        if not valid[i, j]:
            return hit(t, i, j)
        tx = ((i + (di > 0)) - fx0) / ddx if ddx != 0 else math.inf
        ty = ((j + (dj > 0)) - fy0) / ddy if ddy != 0 else math.inf
        tn = min(tx, ty)
        if tn >= 1.0:
            return None
        if abs(tx - ty) <= 1e-12 * max(1.0, abs(tn)):     # through a node: the cells beside it too
            for ci, cj in ((i + di, j), (i, j + dj)):
                if 0 <= ci < nc_x and 0 <= cj < nc_y and not valid[ci, cj]:
                    return hit(tn, ci, cj)
        if tx <= ty:
            i += di
        if ty <= tx:
            j += dj
        if not (0 <= i < nc_x and 0 <= j < nc_y):
            return None
        t = tn


def longest_valid_line(grid, candidates: int = LONGEST_LINE_CANDIDATES) -> Tuple[Tuple[float, float],
                                                                                  Tuple[float, float]]:
    """Ends ``(p, q)`` (m) of a longest straight line inside the data.

    The line runs between the centres of two boundary cells of the largest
    4-connected region of cells with data: up to ``candidates`` of them,
    spread evenly by angle around the region's centroid, give the candidate
    lines, tried longest first (a vectorised check at half-cell spacing,
    then the exact cell walk of :func:`first_nodata_on_segment`); the best
    one's ends are then moved to every boundary cell near them. Raises
    :class:`SeabedError` when no cell has data.
    """
    from scipy import ndimage
    valid = grid.valid_cells if grid.valid_cells is not None else np.ones((grid.nx - 1, grid.ny - 1), bool)
    lab, n = ndimage.label(valid)
    if n == 0:
        raise SeabedError(f"{grid.source}: no grid cell has data at all four of its nodes")
    region = lab == (int(np.argmax(np.bincount(lab.ravel())[1:])) + 1)
    edge = region & ~ndimage.binary_erosion(region, border_value=0)
    bi, bj = np.nonzero(edge)
    cx = grid.x[0] + (bi + 0.5) * grid.dx
    cy = grid.y[0] + (bj + 0.5) * grid.dy
    if bi.size == 1:
        return (float(cx[0]), float(cy[0])), (float(cx[0]), float(cy[0]))
    ang = np.arctan2(cy - cy.mean(), cx - cx.mean())
    order = np.argsort(ang, kind="stable")
    pick = order[np.unique(np.linspace(0, order.size - 1, min(candidates, order.size)).round().astype(int))]
    best = _best_pair(grid, valid, cx[pick], cy[pick], 0.0)
    if best is None:
        i = int(pick[0])
        return (float(cx[i]), float(cy[i])), (float(cx[i]), float(cy[i]))
    (p, q), length = best
    spacing = 2.0 * math.pi * math.hypot(np.ptp(cx), np.ptp(cy)) / max(pick.size, 1)
    near_p = _nearest(cx, cy, p, 2.0 * spacing + grid.dx + grid.dy)
    near_q = _nearest(cx, cy, q, 2.0 * spacing + grid.dx + grid.dy)
    better = _best_pair(grid, valid, np.concatenate([cx[near_p], cx[near_q]]),
                        np.concatenate([cy[near_p], cy[near_q]]), length, split=near_p.size)
    return better[0] if better is not None else (p, q)


def _nearest(cx, cy, pt, radius: float, limit: int = 60) -> np.ndarray:
    d = np.hypot(cx - pt[0], cy - pt[1])
    idx = np.flatnonzero(d <= radius)
    return idx[np.argsort(d[idx])[:limit]]


def _best_pair(grid, valid, px, py, longer_than: float, split: Optional[int] = None):
    """The longest pair of points (longer than ``longer_than``) whose segment
    lies in the data; with ``split`` only pairs across the two groups
    ``[:split]`` and ``[split:]``. Returns ``((p, q), length)`` or None."""
    if split is None:
        a, b = np.triu_indices(px.size, k=1)
    else:
        a, b = np.meshgrid(np.arange(split), np.arange(split, px.size), indexing="ij")
        a, b = a.ravel(), b.ravel()
    lengths = np.hypot(px[b] - px[a], py[b] - py[a])
    keep = lengths > longer_than
    a, b, lengths = a[keep], b[keep], lengths[keep]
    order = np.argsort(-lengths, kind="stable")
    step = 0.5 * min(grid.dx, grid.dy)
    checked = 0
    k0, size = 0, 64
    while k0 < order.size:          # batches growing to 1024 pairs: the first often succeeds
        batch = order[k0:k0 + size]
        k0, size = k0 + size, min(2 * size, 1024)
        ok = _coarse_inside(grid, valid, px[a[batch]], py[a[batch]], px[b[batch]], py[b[batch]], step)
        for k in batch[ok]:
            p, q = (float(px[a[k]]), float(py[a[k]])), (float(px[b[k]]), float(py[b[k]]))
            checked += 1
            if first_nodata_on_segment(grid, p, q) is None:
                return (p, q), float(lengths[k])
            if checked >= _MAX_EXACT_CHECKS:
                return None
    return None


def _coarse_inside(grid, valid, x0, y0, x1, y1, step: float) -> np.ndarray:
    """Per segment: every sample (at most ``step`` apart) lies in a cell with data."""
    n = int(math.ceil(float(np.max(np.hypot(x1 - x0, y1 - y0))) / step)) + 1
    t = np.linspace(0.0, 1.0, max(n, 2))[None, :]
    fx = (x0[:, None] + t * (x1 - x0)[:, None] - grid.x[0]) / grid.dx
    fy = (y0[:, None] + t * (y1 - y0)[:, None] - grid.y[0]) / grid.dy
    i = np.clip(np.floor(fx).astype(np.intp), 0, valid.shape[0] - 1)
    j = np.clip(np.floor(fy).astype(np.intp), 0, valid.shape[1] - 1)
    return valid[i, j].all(axis=1)


def fill_holes(x, y, depth: np.ndarray, max_across_m: float) -> Tuple[np.ndarray, FillReport]:
    """Interpolate the holes of at most ``max_across_m`` (m) across.

    A hole is an 8-connected region of NODATA nodes that does not touch the
    grid's edge (NODATA reaching the edge is outside the survey, not a
    hole). Its width is twice the largest distance from one of its nodes to
    the nearest node with data (a single missing node: two cell sizes). A
    hole that narrow or narrower is filled with the discrete harmonic
    (Laplace) interpolant of the data around it — smooth, within the range
    of its border values, exact for a plane — solved by red-black
    successive over-relaxation. Returns the new depth array and a
    :class:`FillReport`.
    """
    from scipy import ndimage
    d = np.array(depth, dtype=float)
    bad = ~np.isfinite(d)
    d[bad] = np.nan
    dx, dy = float(x[1] - x[0]), float(y[1] - y[0])
    lab, n = ndimage.label(bad, structure=np.ones((3, 3), bool))
    if n == 0:
        return d, FillReport(max_across_m, [], 0, 0, 0)
    dist = ndimage.distance_transform_edt(bad, sampling=(dx, dy))
    across = 2.0 * ndimage.maximum(dist, lab, index=np.arange(1, n + 1))
    border = np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))
    fill = (across <= max_across_m)
    fill[border[border > 0] - 1] = False
    holes = []
    mask = np.zeros_like(bad)
    objects = ndimage.find_objects(lab)
    for k in np.flatnonzero(fill):
        sl = objects[k]
        ii, jj = np.nonzero(lab[sl] == k + 1)
        ii, jj = ii + sl[0].start, jj + sl[1].start
        mask[ii, jj] = True
        holes.append(FilledHole(int(ii.size), float(across[k]), float(x[0] + ii.mean() * dx),
                                float(y[0] + jj.mean() * dy)))
    if holes:
        _harmonic_fill(d, mask, dx, dy, max(h.across_m for h in holes) / min(dx, dy))
    holes.sort(key=lambda h: (-h.nodes, h.x, h.y))
    filled = int(mask.sum())
    return d, FillReport(max_across_m, holes, filled, int(bad.sum()) - filled, int(n - len(holes)))


def _harmonic_fill(d: np.ndarray, mask: np.ndarray, dx: float, dy: float, width_nodes: float) -> None:
    """Solve the 5-point Laplace equation on the ``mask`` nodes (their four
    neighbours exist: holes never touch the edge), the other nodes fixed."""
    from scipy import ndimage
    ii, jj = np.nonzero(mask)
    wx, wy = 1.0 / dx ** 2, 1.0 / dy ** 2
    rim = ndimage.binary_dilation(mask) & ~mask          # the data around the holes
    d[ii, jj] = float(np.mean(d[rim]))                      # a start; the iteration does the rest
    colours = [(ii + jj) % 2 == c for c in (0, 1)]
    omega = 2.0 / (1.0 + math.sin(math.pi / (width_nodes + 2.0)))
    scale = max(1.0, float(np.nanmax(np.abs(d))))
    for _ in range(int(50 * (width_nodes + 2.0) ** 2) + 200):
        change = 0.0
        for c in colours:
            a, b = ii[c], jj[c]
            new = (wx * (d[a + 1, b] + d[a - 1, b]) + wy * (d[a, b + 1] + d[a, b - 1])) / (2.0 * (wx + wy))
            delta = omega * (new - d[a, b])
            d[a, b] += delta
            change = max(change, float(np.max(np.abs(delta))) if delta.size else 0.0)
        if change <= 1e-12 * scale:
            break
