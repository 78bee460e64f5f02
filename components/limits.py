"""What the vehicle can physically follow: limits derived from its own
coefficients, and the seabed along a planned track checked against them.

* **Stern-plane pitch authority.** In steady flight at speed ``u`` the pitch
  moment balance of eq (2) (``q = q' = 0``) is ``u^2 M_ds delta_s +
  (z_g W - z_b B) sin(theta) = 0`` (the fin moment of ``docs/conventions.md``
  D2 against the restoring moment; the Munk and damping terms vanish with
  ``w = q = 0``). At full deflection the largest pitch the vehicle can hold is

      sin(theta_hold) = u^2 |M_ds| delta_s_max / (z_g W - z_b B)

  (``pi/2`` when the fin wins at any pitch, or when the vehicle has no
  restoring moment). Table 2 with BG = 2 cm: 11.2 deg at 0.5 m/s, 51 deg at
  1 m/s, unbounded from about 1.13 m/s.
* **Climb limit.** The steepest seabed the vehicle can follow at a constant
  altitude is the smaller of the controller's pitch limit and that authority.
* **Seabed climbs along the track.** The seabed elevation along the straight
  start-goal line, its slope taken over :data:`SLOPE_BASELINE_M` (about the
  hull's length: a rise shorter than the vehicle is a step, whose height not
  slope matters), and the stretches where it climbs faster than the limit.
"""
from __future__ import annotations

import math
from typing import List, NamedTuple, Tuple

import numpy as np

__all__ = ["stern_plane_pitch_limit", "climb_limit", "SLOPE_BASELINE_M", "TRACK_SAMPLE_M",
           "Climb", "track_slopes", "steep_climbs"]

#: Baseline (m) of the along-track seabed slope: 5 m, about the hull length
#: L = 4.8 m that Table 2 implies (I_y = m L^2 / 12).
SLOPE_BASELINE_M = 5.0
#: Spacing (m) of the seabed samples along the planned track.
TRACK_SAMPLE_M = 1.0


def stern_plane_pitch_limit(u: float, vehicle) -> float:
    """The largest pitch (rad) the stern plane at full deflection holds at
    speed ``u`` (m/s) against the restoring moment (module docstring);
    ``vehicle``: a :class:`components.vehicle.VehicleParams`."""
    restoring = vehicle.z_g * vehicle.W - vehicle.z_b * vehicle.B     # N m per unit sin(theta)
    fin = u * u * abs(vehicle.M_ds) * vehicle.delta_s_max              # N m at full deflection
    if restoring <= 0.0 or fin >= restoring:
        return 0.5 * math.pi
    return math.asin(fin / restoring)


def climb_limit(u: float, vehicle, theta_max: float) -> float:
    """The steepest seabed slope (rad) the vehicle can follow at speed ``u``:
    the controller's pitch limit ``theta_max`` or the stern plane's authority,
    whichever is smaller."""
    return min(float(theta_max), stern_plane_pitch_limit(u, vehicle))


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
