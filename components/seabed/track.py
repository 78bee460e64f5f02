"""The seabed along a planned straight track: its elevation slope and the
stretches where it climbs more steeply than a limit (the vehicle's climb
limit, :mod:`components.vehicle.limits`).

The slope is taken over :data:`SLOPE_BASELINE_M` (about the hull's length:
a rise shorter than the vehicle is a step, whose height not slope matters).
"""
from __future__ import annotations

import math
from typing import List, NamedTuple, Tuple

import numpy as np

__all__ = ["SLOPE_BASELINE_M", "TRACK_SAMPLE_M", "Climb", "track_slopes", "steep_climbs"]

#: Baseline (m) of the along-track seabed slope: 5 m, about the hull length
#: L = 4.8 m that Table 2 implies (I_y = m L^2 / 12).
SLOPE_BASELINE_M = 5.0
#: Spacing (m) of the seabed samples along the planned track.
TRACK_SAMPLE_M = 1.0


class Climb(NamedTuple):
    """A stretch of the track where the seabed climbs faster than the limit."""
    s_start_m: float     #: distance along the track where it begins (m)
    s_end_m: float       #: ... and ends (m)
    x_m: float           #: position (m, north) of its steepest point
    y_m: float           #: position (m, east) of its steepest point
    s_steepest_m: float  #: distance along the track of its steepest point (m)
    slope_rad: float     #: its steepest slope (rad, uphill positive)


def track_slopes(seabed, start: Tuple[float, float], goal: Tuple[float, float],
                 baseline: float = SLOPE_BASELINE_M, spacing: float = TRACK_SAMPLE_M):
    """The seabed's elevation slope along the straight track from ``start`` to
    ``goal``: ``(s, x, y, slope)`` arrays, ``slope[i]`` (rad, uphill positive)
    over ``[s_i, s_i + baseline]``. Samples off a gridded terrain are NaN."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    length = math.hypot(dx, dy)
    n = max(int(math.ceil(length / spacing)), 1) + 1
    s = np.linspace(0.0, length, n)
    c, sn = (dx / length, dy / length) if length > 0 else (1.0, 0.0)
    x, y = start[0] + s * c, start[1] + s * sn
    depth = _depths(seabed, x, y)
    xb, yb = x + baseline * c, y + baseline * sn
    ahead = _depths(seabed, xb, yb)
    slope = np.arctan((depth - ahead) / baseline)   # depth falls ahead = the seabed rises
    return s, x, y, slope


def _depths(seabed, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Seabed depths (m) at the points, NaN off a gridded terrain."""
    try:
        return np.asarray(seabed.depth_array(x, y), float)
    except Exception:  # noqa: BLE001 - a grid refuses points off its extent: take them one by one
        out = np.full(len(x), np.nan)
        for i, (a, b) in enumerate(zip(x, y)):
            try:
                out[i] = float(seabed.depth(float(a), float(b)))
            except Exception:  # noqa: BLE001
                pass
        return out


def steep_climbs(seabed, start, goal, limit: float, baseline: float = SLOPE_BASELINE_M,
                 spacing: float = TRACK_SAMPLE_M) -> List[Climb]:
    """The stretches of the straight track where the seabed climbs more
    steeply than ``limit`` (rad) over ``baseline`` metres, in track order."""
    s, x, y, slope = track_slopes(seabed, start, goal, baseline, spacing)
    steep = np.nan_to_num(slope, nan=-np.inf) > limit
    out: List[Climb] = []
    i, n = 0, len(s)
    while i < n:
        if not steep[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and steep[j + 1]:
            j += 1
        k = i + int(np.argmax(slope[i:j + 1]))
        out.append(Climb(float(s[i]), float(s[j] + baseline), float(x[k]), float(y[k]), float(s[k]),
                         float(slope[k])))
        i = j + 1
    return out
