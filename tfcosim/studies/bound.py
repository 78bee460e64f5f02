"""The physical bound of a terrain-following case: the smallest max |altitude
error| any path within the vehicle's limits could reach over a known seabed.

Along the planned track (horizontal distance ``s``, samples every ``ds``) the
seabed depth ``b(s)`` is known; the ideal path is ``z_t = b − h_d`` (depth,
positive down) and the altitude error of a path ``z`` is ``err = z_t − z``
(positive = too high, the summary's sign). :func:`error_bound` solves the
linear programme

    minimise e  over z_0 … z_N, e
    −e ≤ z_t,i − z_i ≤ e              (the error band)
    z_i − z_t,i ≤ L                   (never more than L too close)
    |z_{i+1} − z_i| ≤ tan(γ_max) ds   (flight-path limit)
    |z_{i+1} − 2 z_i + z_{i−1}| ≤ κ_i ds²   (curvature limit)
    z_0 = z_t,0, z_1 = z_0            (the start: at h_d, level)

with HiGHS (scipy). The curvature of a graph is ``z'' / (1 + z'²)^{3/2}``, so
``κ_i = κ_max (1 + z'_i²)^{3/2}`` with the slope ``z'_i`` of the previous
solution (two passes; the first with the seabed's slope clipped to the limit).
The too-close limit makes the band asymmetric: ``[−min(e, L), e]``. The
limits come from :func:`components.vehicle.limits.vertical_limits` (the
vehicle's equations at the case's speed and the controller's pitch-command
limit).

Closed forms this reproduces (tests/tfcosim/test_bound.py): a flat seabed
gives 0; a sharp ridge of flank angle φ ≤ γ_max gives ``R (1/cos φ − 1) / 2``
(a circle of radius R = 1/κ over the crest, centred in the band); a vertical
step of height H gives ``H/2`` or, when ``H/2 > L``, ``H − L``; a ramp of
angle β > γ_max and length ℓ (no curvature limit) gives the geometric deficit
``D = (tan β − tan γ_max) ℓ`` split the same way (``D/2`` or ``D − L``).

A case is **followable** when ``e ≤ h_d / 2``: some path within the limits
stays within half the desired altitude of it on both sides (never closer
than ``h_d − L``). ``exceeds_slope`` says the seabed along the track is
steeper than ``γ_max`` somewhere.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional

import numpy as np

__all__ = ["Bound", "error_bound", "track_profile", "BOUND_DS_M"]

#: sample spacing of the track profile the bound is computed on (m)
BOUND_DS_M = 0.5
#: passes of the curvature linearisation (κ_i from the previous slope)
_PASSES = 2


class Bound(NamedTuple):
    """The bound of one case."""

    error_m: float          #: smallest achievable max |err| (m)
    below_m: float          #: how far below h_d that optimal path comes (m, ≤ too_close_m)
    followable: bool        #: ``error_m ≤ h_d / 2``
    exceeds_slope: bool     #: the seabed is steeper than gamma_max somewhere
    max_slope_deg: float    #: steepest seabed slope along the track (°)
    gamma_max_deg: float    #: the flight-path limit used (°)
    turn_radius_m: float    #: 1 / kappa_max (m)
    too_close_m: float      #: L (m)


def track_profile(seabed, xy: np.ndarray, ds: float = BOUND_DS_M):
    """Along-track distance ``s`` and seabed depth along the polyline ``xy``
    ((n, 2), m), resampled every ``ds`` metres."""
    xy = np.asarray(xy, float)
    seg = np.hypot(*np.diff(xy, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.arange(0.0, cum[-1] + 1e-9, ds)
    x, y = np.interp(s, cum, xy[:, 0]), np.interp(s, cum, xy[:, 1])
    return s, np.asarray(seabed.depth_array(x, y), float)


def _solve(zt: np.ndarray, ds: float, tan_g: float, kap: np.ndarray, too_close: float, start: bool):
    """One LP: (e, z) or raises RuntimeError."""
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix, vstack
    n = zt.size
    nv = n + 1                                   # z_0..z_{n-1}, e
    eye = np.arange(n)

    def rows(cols, vals, nrows):
        r = np.repeat(np.arange(nrows), len(cols))
        c = np.stack(cols, axis=1).ravel()
        v = np.tile(vals, nrows)
        return coo_matrix((v, (r, c)), shape=(nrows, nv))

    ecol = np.full(n, n)
    band_lo = rows([eye, ecol], [-1.0, -1.0], n)          # −z − e ≤ −zt
    band_hi = rows([eye, ecol], [1.0, -1.0], n)           # z − e ≤ zt
    i1 = np.arange(n - 1)
    slope_p = rows([i1 + 1, i1], [1.0, -1.0], n - 1)
    i2 = np.arange(1, n - 1)
    curv = rows([i2 + 1, i2, i2 - 1], [1.0, -2.0, 1.0], n - 2)
    a_ub = vstack([band_lo, band_hi, slope_p, -slope_p, curv, -curv]).tocsr()
    lim_s = np.full(n - 1, tan_g * ds)
    lim_c = kap[1:-1] * ds * ds
    b_ub = np.concatenate([-zt, zt, lim_s, lim_s, lim_c, lim_c])
    bounds = [(None, float(zt[i] + too_close)) for i in range(n)] + [(0.0, None)]
    if start:
        bounds[0] = bounds[1] = (float(zt[0]), float(zt[0]))
    c = np.zeros(nv)
    c[-1] = 1.0
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0:
        raise RuntimeError(f"bound: the linear programme failed ({res.message})")
    return float(res.x[-1]), res.x[:-1]


def error_bound(depth: np.ndarray, ds: float, h_d: float, gamma_max: float, kappa_max: float,
                too_close: float, start_level: bool = True, return_path: bool = False):
    """The :class:`Bound` of the seabed ``depth`` (m, positive down) sampled
    every ``ds`` metres along the track; with ``return_path`` also the optimal
    path's depth (m). ``gamma_max`` (rad) and ``kappa_max`` (1/m) as in
    :class:`components.vehicle.limits.VerticalLimits`; ``too_close`` = L (m)."""
    depth = np.asarray(depth, float)
    if depth.ndim != 1 or depth.size < 3 or not np.all(np.isfinite(depth)):
        raise ValueError("bound: the profile needs at least three finite samples")
    if not (ds > 0 and h_d > 0 and 0 < gamma_max < 0.5 * math.pi and kappa_max > 0 and too_close >= 0):
        raise ValueError("bound: ds, h_d, kappa_max must be positive, 0 < gamma_max < 90°, too_close ≥ 0")
    zt = depth - h_d
    tan_g = math.tan(gamma_max)
    slope = np.gradient(depth, ds)
    z: Optional[np.ndarray] = None
    e = math.inf
    for _ in range(_PASSES):
        zp = np.clip(slope if z is None else np.gradient(z, ds), -tan_g, tan_g)
        e, z = _solve(zt, ds, tan_g, kappa_max * (1.0 + zp * zp) ** 1.5, too_close, start_level)
    err = zt - z
    steep = float(np.degrees(np.arctan(np.max(np.abs(np.diff(depth))) / ds)))
    b = Bound(error_m=e, below_m=float(max(0.0, -err.min())), followable=e <= 0.5 * h_d,
              exceeds_slope=steep > math.degrees(gamma_max) + 1e-9, max_slope_deg=steep,
              gamma_max_deg=math.degrees(gamma_max), turn_radius_m=1.0 / kappa_max, too_close_m=too_close)
    return (b, z) if return_path else b
