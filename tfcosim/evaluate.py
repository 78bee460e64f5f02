"""Run evaluation: true altitude on the base grid and the summary metrics of
SPEC §4. Uses the same seabed model as the SounderArray (``components``)."""
from __future__ import annotations

import math
from typing import Dict, Mapping

import numpy as np

__all__ = ["HULL_RADIUS_M", "GOAL_TOLERANCE_M", "SETTLE_BAND_M", "altitude_true", "summarize",
           "onsets", "saturation_fraction"]

#: Half the hull diameter (m): with the body origin on the axis, the hull
#: touches a level seabed when the true altitude drops below this.
#: Table 2's 5 t / I_y = 9.5e3 kg m^2 imply L = 4.8 m; a neutrally buoyant
#: 5 t cylinder of that length has a diameter of about 1.1 m.
HULL_RADIUS_M = 0.55
#: Distance to the goal (m) at which the mission counts as completed.
GOAL_TOLERANCE_M = 10.0
#: Errors are evaluated after settling: from the first base step with
#: |altitude error| < 0.25 m (a wider band, 1 m in the first round, would make
#: a maximum error below about that band impossible to show).
SETTLE_BAND_M = 0.25


def altitude_true(seabed, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """True vertical altitude above the seabed (m) at every sample."""
    return seabed.depth_array(np.asarray(x, float), np.asarray(y, float)) - np.asarray(z, float)


def onsets(flag) -> int:
    """Number of times ``flag`` becomes true (a true first sample counts):
    contact events, lost-bottom-lock events."""
    f = np.asarray(flag, bool)
    if not f.size:
        return 0
    return int(np.count_nonzero(f[1:] & ~f[:-1]) + int(f[0]))


def saturation_fraction(delta, limit: float) -> float:
    """Fraction of samples with ``|delta|`` at its limit (rad, rad)."""
    d = np.asarray(delta, float)
    return float(np.mean(np.abs(d) >= limit * (1 - 1e-9))) if d.size else float("nan")


def summarize(time: np.ndarray, alt_true: np.ndarray, h_d: float, x: np.ndarray,
              y: np.ndarray, goal: tuple, extra: Mapping | None = None) -> Dict:
    """Summary metrics (SPEC §4) of one run.

    Parameters
    ----------
    time : (N,) s; alt_true : (N,) m; h_d : desired altitude (m);
    x, y : (N,) m, vehicle track; goal : (x_goal, y_goal) m.
    """
    err = alt_true - h_d
    inside = np.flatnonzero(np.abs(err) < SETTLE_BAND_M)
    if inside.size:
        k = int(inside[0])
        settle_time = float(time[k])
        e = err[k:]
        max_abs = float(np.max(np.abs(e)))
        rms = float(np.sqrt(np.mean(e * e)))
        max_above = float(np.max(e))
        max_below = float(-np.min(e))
    else:
        settle_time = max_abs = rms = max_above = max_below = float("nan")
    dist = np.hypot(np.asarray(x) - goal[0], np.asarray(y) - goal[1])
    out = {
        "max_abs_altitude_error_m": max_abs,
        "rms_altitude_error_m": rms,
        "max_error_above_m": max_above,
        "max_error_below_m": max_below,
        "settle_time_s": settle_time,
        "min_clearance_m": float(np.min(alt_true)),
        "collided": bool(np.min(alt_true) < HULL_RADIUS_M),
        "reached_goal": bool(dist.size and np.min(dist) < GOAL_TOLERANCE_M),
        "final_goal_distance_m": float(dist[-1]) if dist.size else float("nan"),
        "sim_time_s": float(time[-1] - time[0]) if len(time) else 0.0,
    }
    if extra:
        out.update(extra)
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in out.items()}
