"""The mission's geometry from the terrain and the options: the start, the
goal and the heading (``--start``, ``--goal``, ``--terrain``, the longest
line inside a survey's data), and the start depth (``--start-altitude``)."""
from __future__ import annotations

import math

from . import holes, scenarios
from .runconfig import RunConfig, RunError

__all__ = ["terrain_geometry", "start_depth_above"]


def terrain_geometry(cfg: RunConfig, seabed, params, from_file: bool, start=None, goal=None):
    """Start, goal and the parameters they set (``--start``/``--goal``, parsed,
    or None; ``--terrain``)."""
    bounds = getattr(seabed, "bounds", None)
    given = (start is not None, goal is not None)
    if from_file and bounds is not None:
        x0, x1, y0, y1 = bounds
        if holes.has_holes(seabed) and not all(given):     # where there is data
            track = holes.default_track(seabed)
            start, goal = start or track[0], goal or track[1]
        if start is None:
            start = (x0 + 0.1 * (x1 - x0), y0 + 0.1 * (y1 - y0))
        if goal is None:
            goal = (x0 + 0.9 * (x1 - x0), y0 + 0.9 * (y1 - y0))
    if start is None and goal is None and cfg.terrain is None:
        return {}
    if start is None:
        start = (float(params[("vehicle", "x0")]), float(params[("vehicle", "y0")]))
    if goal is None:
        goal = (float(params[("controller", "x_goal")]), float(params[("controller", "y_goal")]))
    if bounds is not None and all(math.isfinite(b) for b in bounds):
        x0, x1, y0, y1 = bounds
        for opt, (px, py) in (("--start", start), ("--goal", goal)):
            if not (x0 <= px <= x1 and y0 <= py <= y1):
                raise RunError(f"{opt} {px:g},{py:g}: outside the terrain grid (x north {x0:g} .. {x1:g} m, "
                               f"y east {y0:g} .. {y1:g} m)")
        if holes.has_holes(seabed):
            holes.check_track(seabed, start, goal, given)
    if math.hypot(goal[0] - start[0], goal[1] - start[1]) < 2 * _goal_tolerance():
        raise RunError(f"--goal {goal[0]:g},{goal[1]:g}: less than {2 * _goal_tolerance():g} m from the start "
                       f"{start[0]:g},{start[1]:g}; nothing to fly")
    depth = float(seabed.depth(*start))
    if not depth > 0:
        raise RunError(f"--start {start[0]:g},{start[1]:g}: the seabed there is {-depth:g} m above the sea surface")
    z0 = scenarios.start_depth(depth)
    return {("vehicle", "x0"): start[0], ("vehicle", "y0"): start[1], ("vehicle", "z0"): z0,
            ("vehicle", "psi0"): math.atan2(goal[1] - start[1], goal[0] - start[0]),
            ("controller", "x_goal"): goal[0], ("controller", "y_goal"): goal[1]}


def _goal_tolerance() -> float:
    from .evaluate import GOAL_TOLERANCE_M
    return GOAL_TOLERANCE_M


def start_depth_above(cfg: RunConfig, params, seabed) -> float:
    """``--start-altitude M``: the start depth that many metres above the
    seabed at the start (an explicit ``--set vehicle.z0`` is refused beside it)."""
    a = cfg.start_altitude
    if not (isinstance(a, (int, float)) and math.isfinite(a) and a > 0):
        raise RunError(f"--start-altitude {a!r}: must be a positive number of metres")
    if ("vehicle", "z0") in cfg.sets:
        raise RunError("--start-altitude and --set vehicle.z0: give one")
    x0, y0 = float(params[("vehicle", "x0")]), float(params[("vehicle", "y0")])
    depth = float(seabed.depth(x0, y0))
    if a > depth:
        raise RunError(f"--start-altitude {a:g}: the seabed is {depth:.2f} m deep at the start "
                       f"(x={x0:g}, y={y0:g}): the start would be above the sea surface")
    return depth - a
