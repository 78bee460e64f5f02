"""The water current the vehicle moves in (``docs/navigation_and_currents.md``).

The current is a horizontal velocity field V_c(x, y, z) = (V_N, V_E) in the
earth frame (no vertical component). The vehicle's equations use it as in
Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control* (Wiley
2011), §10.3: the hydrodynamic forces act on the velocity relative to the
water ν_r = ν − ν_c, the kinematics on the velocity over the ground,

    η̇ = J(η)·ν_r + (V_N, V_E, 0),                                  (C1)

and for a current that is constant in the earth frame (irrotational) the
rigid-body and added-mass terms in ν_r are exactly eq (2) with ν_r in place
of ν (Fossen §10.3, with the rigid-body Coriolis matrix parametrised
independently of the linear velocity, as eq (2)'s m2·v·r, m3·w·q terms are). So the state's u, v, w
are the velocities through the water and eq (2) is unchanged; (C1) adds the
current to eq (1)'s x' and y'.

Uniform current with linear shear in depth (parameters of :class:`CurrentParams`):

    speed(z) = current_speed + current_shear·z,
    (V_N, V_E) = speed(z)·(cos χ_c, sin χ_c),  χ_c = current_dir_deg  (C2)

(towards which it flows, clockwise from north; z the depth, the reference at
the surface). The vehicle samples the current at the start of each integration
step and holds it over the step (0.02 s); with shear the current seen along
the path then changes by ``current_shear·ż·Δt`` within a step (below 1e-4 m/s
for 0.01 1/s and 0.5 m/s of climb). The inertia of a current that changes
along the path (shear, a gridded field: M_RB·ν̇_c) is neglected: it is of
order ``current_shear·ż`` ≈ 5e-3 m/s² against the vehicle's own
accelerations.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .._params import check_finite, param

__all__ = ["CurrentParams", "UniformCurrent"]


@dataclass(frozen=True)
class CurrentParams:
    """A uniform current with linear shear in depth (FMU ``AuvDynamics``)."""

    current_speed: float = param(0.0, "m/s", "current speed at the surface (eq C2)",
                                 "coastal and shelf currents 0.2-1 m/s; project default: still water (0)")
    current_dir_deg: float = param(0.0, "deg", "direction the current flows towards, clockwise "
                                   "from north", "oceanographic convention")
    current_shear: float = param(0.0, "1/s", "change of the current speed per metre of depth "
                                 "(positive: faster deeper)", "project default: no shear (0)")

    def __post_init__(self):
        for name in ("current_speed", "current_dir_deg", "current_shear"):
            check_finite(name, getattr(self, name))

    @property
    def active(self) -> bool:
        return self.current_speed != 0.0 or self.current_shear != 0.0


class UniformCurrent:
    """Eq (C2): ``velocity(x, y, z) -> (V_N, V_E)`` (m/s)."""

    def __init__(self, params: CurrentParams):
        chi = math.radians(params.current_dir_deg)
        self._c, self._s = math.cos(chi), math.sin(chi)
        self._speed, self._shear = params.current_speed, params.current_shear

    def velocity(self, x: float, y: float, z: float) -> tuple[float, float]:
        speed = self._speed + self._shear * z
        return speed * self._c, speed * self._s
