"""Checks of a mission before it flies: the desired altitude, the clearance
floor and the start (bad input, one line each), and the warnings that follow
from the vehicle's limits and the known seabed along the planned track.

The physical limits are computed in :mod:`components.vehicle.limits` and :mod:`components.seabed.track`
from the vehicle's own coefficients; this module reads them off the run's effective
parameters and words them.
"""
from __future__ import annotations

import math
from dataclasses import fields
from typing import Dict, List, Mapping, Optional, Tuple

from .runconfig import RunError

__all__ = ["number", "label", "desired_altitude", "clearance_floor", "check_start", "check_sounder_range",
           "check_current", "vehicle_params", "planned_warnings"]

Params = Mapping[Tuple[str, str], object]


def number(value, label: str) -> float:
    """``value`` as a finite float; :class:`RunError` ``"<label>: ..."`` otherwise."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise RunError(f"{label}: not a number") from None
    if not math.isfinite(v):
        raise RunError(f"{label}: must be a finite number")
    return v


def label(sets: Mapping, comp: str, var: str, value, option: Optional[str] = None) -> str:
    """How the user gave ``comp.var``: ``--altitude 5``, ``--set extractor.h_d=5``
    or ``extractor.h_d = 5 (parameter set)``."""
    if option is not None:
        return f"{option} {value}"
    if (comp, var) in sets:
        return f"--set {comp}.{var}={value}"
    return f"{comp}.{var} = {value} (parameter set)"


def desired_altitude(params: Params, sets: Mapping, altitude=None) -> float:
    """The run's h_d (m), checked: a number, at least the hull radius (a
    desired altitude inside the hull flies into the seabed). ``altitude``:
    the ``--altitude`` text, if given."""
    from .evaluate import HULL_RADIUS_M
    raw = params.get(("extractor", "h_d"), 10.0)
    lab = (f"--altitude {altitude}" if altitude is not None else label(sets, "extractor", "h_d", raw))
    h_d = number(raw, lab)
    if h_d < HULL_RADIUS_M:
        raise RunError(f"{lab}: the desired altitude must be at least the hull radius "
                       f"{HULL_RADIUS_M:g} m (below it the hull is in the seabed)")
    return h_d


def clearance_floor(value, h_d: float) -> float:
    """``--min-clearance`` (m), default h_d / 2: a number in [0, h_d]."""
    if value is None:
        return 0.5 * h_d
    lab = f"--min-clearance {value}"
    v = number(value, lab)
    if v < 0:
        raise RunError(f"{lab}: must be >= 0 m")
    if v > h_d:
        raise RunError(f"{lab}: above the desired altitude h_d = {h_d:g} m (no run could be ok)")
    return v


def check_start(params: Params, sets: Mapping, seabed) -> None:
    """The start depth ``vehicle.z0``: not above the sea surface, not inside
    the seabed (true altitude below the hull radius)."""
    from .evaluate import HULL_RADIUS_M
    raw = params.get(("vehicle", "z0"), 0.0)
    lab = label(sets, "vehicle", "z0", raw)
    z0 = number(raw, lab)
    if z0 < 0:
        raise RunError(f"{lab}: the start is {-z0:g} m above the sea surface (z is depth, positive down)")
    x0 = number(params.get(("vehicle", "x0"), 0.0), label(sets, "vehicle", "x0", params.get(("vehicle", "x0"))))
    y0 = number(params.get(("vehicle", "y0"), 0.0), label(sets, "vehicle", "y0", params.get(("vehicle", "y0"))))
    try:
        depth = float(seabed.depth(x0, y0))
    except Exception:  # noqa: BLE001 - off a grid: the terrain checks say so
        return
    if depth - z0 < HULL_RADIUS_M:
        raise RunError(f"{lab}: the start is inside the seabed (the seabed is {depth:.2f} m deep at "
                       f"x={x0:g}, y={y0:g}: altitude {depth - z0:.2f} m, below the hull radius {HULL_RADIUS_M:g} m)")


def check_sounder_range(params: Params, h_d: float) -> None:
    """The sounders must be able to measure the desired altitude: range_max
    above h_d, range_min below it (an inverted window is the FMU's to refuse)."""
    from tfcosim_physics.sounders import SounderParams
    lo = params.get(("sounders", "range_min"), SounderParams.range_min)
    hi = params.get(("sounders", "range_max"), SounderParams.range_max)
    lo, hi = number(lo, f"sounders.range_min={lo}"), number(hi, f"sounders.range_max={hi}")
    if lo >= hi:
        return
    if hi <= h_d:
        raise RunError(f"sounders.range_max={hi:g}: not above the desired altitude h_d = {h_d:g} m "
                       "(the sounders could not see the seabed there)")
    if lo >= h_d:
        raise RunError(f"sounders.range_min={lo:g}: not below the desired altitude h_d = {h_d:g} m "
                       "(the sounders could not see the seabed there)")


def check_current(params: Params, sets: Mapping, seabed, ov: dict):
    """A gridded current (``vehicle.current_file``): readable, not combined
    with the uniform current, projected in the seabed's frame (its
    ``current_origin`` set to the seabed grid's origin, for a lat/lon seabed),
    and covering the planned track. The grid is a rectangle, so the straight
    track is inside when its start and goal are. Returns the field or None."""
    spec = str(params.get(("vehicle", "current_file"), "") or "").strip()
    if not spec:
        return None
    from tfcosim_physics.vehicle.current_netcdf import load_current
    for var in ("current_speed", "current_shear"):
        v = params.get(("vehicle", var), 0.0)
        if number(v, label(sets, "vehicle", var, v)) != 0.0:
            raise RunError(f"--current {spec} and {label(sets, 'vehicle', var, v)}: give one current")
    key = ("vehicle", "current_origin")
    origin = getattr(seabed, "geographic_origin", None)
    if origin is not None and key not in sets:
        ov[key] = params[key] = f"{float(origin[0])!r},{float(origin[1])!r}"
    try:
        field = load_current(spec, str(params.get(key, "") or ""))
    except (ValueError, OSError) as e:
        raise RunError(f"--current {e}") from None
    start = (number(params.get(("vehicle", "x0"), 0.0), "vehicle.x0"),
             number(params.get(("vehicle", "y0"), 0.0), "vehicle.y0"))
    from tfcosim_physics.controller import ControllerParams
    goal = (number(params.get(("controller", "x_goal"), ControllerParams.x_goal), "controller.x_goal"),
            number(params.get(("controller", "y_goal"), ControllerParams.y_goal), "controller.y_goal"))
    for what, (x, y) in (("start", start), ("goal", goal)):
        if not field.contains(x, y):
            raise RunError(f"--current {spec}: the planned track leaves the current grid: the {what} "
                           f"x={x:g}, y={y:g} m is outside it ({field.describe()})")
    return field


def vehicle_params(params: Params):
    """The run's :class:`components.vehicle.VehicleParams` (defaults where the
    parameters do not set a field)."""
    from tfcosim_physics.vehicle import VehicleParams
    names = {f.name for f in fields(VehicleParams)}
    kw = {var: float(v) for (comp, var), v in params.items() if comp == "vehicle" and var in names}
    return VehicleParams(**kw)


def planned_warnings(params: Params, seabed, h_d: float) -> List[str]:
    """Warnings before the flight (:func:`_planned_warnings`); none when a
    parameter they need is not a valid number (the FMU refuses it with its
    own message when the run starts)."""
    try:
        return _planned_warnings(params, seabed, h_d)
    except (ValueError, TypeError):
        return []


def _planned_warnings(params: Params, seabed, h_d: float) -> List[str]:
    """Warnings before the flight: the stern plane cannot hold the controller's
    pitch limit at this speed; the seabed along the planned (straight) track
    climbs faster than the vehicle can climb."""
    from tfcosim_physics.controller import ControllerParams
    from tfcosim_physics.seabed.track import SLOPE_BASELINE_M, steep_climbs
    from tfcosim_physics.vehicle.limits import pitch_hold_limit
    out: List[str] = []
    vp = vehicle_params(params)
    u = number(params.get(("controller", "u_ref"), ControllerParams.u_ref), "controller.u_ref")
    theta_max = number(params.get(("controller", "theta_max"), ControllerParams.theta_max), "controller.theta_max")
    if u <= 0:
        return out
    hold = pitch_hold_limit(vp, u)
    if hold < theta_max:
        out.append(f"at {u:g} m/s the stern plane holds at most {math.degrees(hold):.1f}° of pitch "
                   f"(full deflection {math.degrees(vp.delta_s_max):g}° against the restoring moment), "
                   f"less than the {math.degrees(theta_max):.0f}° pitch limit")
    limit = min(hold, theta_max)
    start = (number(params.get(("vehicle", "x0"), 0.0), "vehicle.x0"),
             number(params.get(("vehicle", "y0"), 0.0), "vehicle.y0"))
    goal = (number(params.get(("controller", "x_goal"), ControllerParams.x_goal), "controller.x_goal"),
            number(params.get(("controller", "y_goal"), ControllerParams.y_goal), "controller.y_goal"))
    climbs = steep_climbs(seabed, start, goal, limit)
    if climbs:
        c = max(climbs, key=lambda c: c.slope_rad)
        first = climbs[0]
        fx = start[0] + (goal[0] - start[0]) * _frac(first.s_start_m, start, goal)
        fy = start[1] + (goal[1] - start[1]) * _frac(first.s_start_m, start, goal)
        length = sum(k.s_end_m - k.s_start_m for k in climbs)
        out.append(f"the seabed along the planned track climbs at up to {math.degrees(c.slope_rad):.1f}° "
                   f"(over {SLOPE_BASELINE_M:g} m; at t≈{c.s_steepest_m / u:.0f} s, x={c.x_m:.1f} m, "
                   f"y={c.y_m:.1f} m) where the vehicle can climb {math.degrees(limit):.1f}°: "
                   f"{len(climbs)} stretch(es), {length:.0f} m in all, the first at t≈{first.s_start_m / u:.0f} s "
                   f"(x={fx:.1f} m, y={fy:.1f} m)")
    return out


def _frac(s: float, start, goal) -> float:
    d = math.hypot(goal[0] - start[0], goal[1] - start[1])
    return s / d if d > 0 else 0.0
