"""Where the first echo of a conical beam came from, for placing its hit
(``docs/seabed_and_sounders.md`` §4a).

A cone's first return is the seabed point nearest the transducer inside the
cone; over a locally plane seabed that is along the cone direction closest
to the seabed's normal. In the track plane, with the beam at depression
``α − θ`` and the seabed's along-track depth slope ``a1`` (the estimator's
fit, E1), the normal is at depression ``90° + atan(a1)``, so the return came
from ``α' = α + clip(90° + atan(a1) − (α − θ), −β/2, β/2)``. Cross-track
slope is not used.
"""
from __future__ import annotations

import math

__all__ = ["return_angles"]


def return_angles(alphas, theta: float, half_width: float, a1: float):
    """The angles (as installation angles, rad) the returns of cones of half
    angle ``half_width`` (rad) came from, for pitch ``theta`` and slope ``a1``."""
    phi_n = 0.5 * math.pi + math.atan(a1)
    return tuple(a + min(max(phi_n - (a - theta), -half_width), half_width) for a in alphas)
