"""The vehicle's pitch authority and climb limit, from its own coefficients.

**Stern-plane pitch authority.** In steady flight at speed ``u`` the pitch
moment balance of eq (2) (``q = q' = 0``) is ``u^2 M_ds delta_s +
(z_g W - z_b B) sin(theta) = 0`` (the fin moment of ``docs/conventions.md``
D2 against the restoring moment; the Munk and damping terms vanish with
``w = q = 0``). At full deflection the largest pitch the vehicle can hold is

    sin(theta_hold) = u^2 |M_ds| delta_s_max / (z_g W - z_b B)

(``pi/2`` when the fin wins at any pitch, or when the vehicle has no
restoring moment). Table 2 with BG = 2 cm: 11.2 deg at 0.5 m/s, 51 deg at
1 m/s, unbounded from about 1.13 m/s.

**Climb limit.** The steepest seabed the vehicle can follow at a constant
altitude is the smaller of the controller's pitch limit and that authority.
"""
from __future__ import annotations

import math

__all__ = ["stern_plane_pitch_limit", "climb_limit"]


def stern_plane_pitch_limit(u: float, vehicle) -> float:
    """The largest pitch (rad) the stern plane at full deflection holds at
    speed ``u`` (m/s) against the restoring moment (module docstring);
    ``vehicle``: a :class:`VehicleParams`."""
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
