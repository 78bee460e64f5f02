"""The seabed estimator's geometry outside its per-point loops
(:mod:`components.extractor.fit`, equations in
:mod:`components.extractor.estimator`): where the beams hit (eq 7 in 3-D),
a hit's weight by its range sensitivity (E2) and the climb profile of the
envelope (E4). Plain Python, called once per
ping; the same IEEE double operations wherever the fit itself runs."""
from math import atan, cos, sin, tan

from .estimator import MIN_CLIMB_LEFT
from .robust import GRAZING

__all__ = ["hit_points", "geometry_weight", "climb_geometry", "arc_profile"]


def hit_points(d, valid, alpha, x: float, y: float, z: float, theta: float, psi: float) -> list:
    """World-frame hit points (eq 7 in 3-D) of the valid beams:
    ``[(i, X, Y, Z, phi), ...]`` with ``phi = alpha_i - theta``."""
    cp = cos(psi)
    sp = sin(psi)
    out = []
    for i in range(3):
        if valid[i]:
            phi = alpha[i] - theta
            di = d[i]
            horiz = di * cos(phi)
            out.append((i, x + horiz * cp, y + horiz * sp, z + di * sin(phi), phi))   # eq (7)
    return out


def geometry_weight(phi: float, a1: float) -> float:
    """(E2) ``g = 1 / max(sin phi - a1 cos phi, GRAZING)^2`` of a hit of
    depression ``phi`` on a seabed of depth slope ``a1``: a range error moves
    the hit along its ray and its depth residual by that factor, so a slanted
    beam's depth is known better than the vertical one's (4x the weight at
    30 deg on a level seabed); a grazing one counts at most 16x."""
    den = sin(phi) - a1 * cos(phi)
    den = den if den > GRAZING else GRAZING
    return 1.0 / (den * den)


def climb_geometry(u: float, a1: float, curvature_gain: float, climb: float):
    """Climb profile f(s) of (E4) relative to the path of depth slope ``a1``:
    a circular arc of radius ``R = 1 / (curvature_gain u)`` (u at least
    0.1 m/s) up to the climb that is left before the path slope reaches
    ``climb`` (rad, at least MIN_CLIMB_LEFT), then a straight line. Returns
    ``(R, s_arc, f(s_arc), f' beyond)``."""
    us = u if u > 0.1 else 0.1
    radius = 1.0 / (curvature_gain * us)
    g = climb - atan(-a1)
    g = g if g > MIN_CLIMB_LEFT else MIN_CLIMB_LEFT
    return (radius,) + arc_profile(radius, g)


def arc_profile(radius: float, gamma: float):
    """``(s_arc, f(s_arc), tan gamma)`` of an arc of ``radius`` (m) turning through
    ``gamma`` (rad) from the tangent, then a line: where the arc ends along
    track, how far it has left the tangent there, and the line's slope (the
    climb of E4 and the descent of E5 alike)."""
    return radius * sin(gamma), radius * (1.0 - cos(gamma)), tan(gamma)
