"""What the vehicle can do in the vertical plane at a given speed: its
steepest flight path and its tightest pitch-up/-down turn.

Both follow from the equations of motion (paper eq 2, :mod:`components.vehicle.eom`)
with the stern plane at its limit ``delta_s_max``; they are what the offline
bound of the scenario battery (:mod:`tfcosim.studies.bound`) allows a path to do.

* **Flight-path limit** ``gamma_max(u) = min(theta_max, theta_hold(u))``. In a
  steady straight climb (neutral buoyancy, ``w = q = 0``) eq 2's pitch moment
  balance is ``(z_g W − z_b B) sin θ = u² |M_ds| δ_s``: the stern plane holds
  at most ``theta_hold = asin(u² |M_ds| δ_max / (z_g W − z_b B))`` (about 11°
  at 0.5 m/s, 51° at 1 m/s, any pitch above 1.13 m/s with Table 2's coefficients); the
  controller never asks for more than its pitch-command limit ``theta_max``.
  With ``w = 0`` the flight-path angle equals the pitch.
* **Curvature limit** ``kappa_max(u) = q_ss(u) / u``: ``q_ss`` is the steady
  pitch rate with the stern plane at its limit, from eq 2's heave and pitch
  rows at θ = 0: ``w = m1 u q / d3(w)`` (heave) and
  ``u² |M_ds| δ_max + (m3 − m1) u w = d4(q) q`` (pitch, the Munk moment
  helping the turn), with ``d3 = −(Z_w + Z_ww |w|)``, ``d4 = −(M_q + M_qq |q|)``.
  Starting from rest the pitch rate rises towards ``q_ss``; in a steady turn
  the flight-path rate equals ``q``. (Table 2: radius ``1/kappa_max`` ≈ 53 m at
  0.5 m/s, 27 m at 1 m/s, 14 m at 2 m/s, 9.9 m at 3 m/s, 7.7 m at 4 m/s.)

These are steady-state limits of the rigid-body model, not of a controller:
no trajectory of the modelled vehicle turns tighter for long or climbs
steeper, which is what makes the battery's bound a lower bound.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from .model import VehicleParams

__all__ = ["VerticalLimits", "pitch_hold_limit", "steady_pitch_rate", "vertical_limits"]


class VerticalLimits(NamedTuple):
    """The vehicle's vertical-plane limits at one speed."""

    speed: float          #: surge speed u (m/s)
    gamma_max: float      #: steepest flight-path angle (rad)
    kappa_max: float      #: largest flight-path curvature (1/m)
    theta_hold: float     #: largest pitch the stern plane holds in a steady climb (rad)
    q_max: float          #: steady pitch rate with the stern plane at its limit (rad/s)

    @property
    def turn_radius(self) -> float:
        """Tightest vertical turn radius ``1 / kappa_max`` (m)."""
        return 1.0 / self.kappa_max if self.kappa_max > 0 else math.inf


def pitch_hold_limit(p: VehicleParams, u: float) -> float:
    """Largest pitch (rad) the stern plane holds against the restoring moment
    in a steady climb at speed ``u`` (eq 2, pitch row, ``q = w = 0``)."""
    bgw = p.z_g * p.W - p.z_b * p.B
    fin = u * u * abs(p.M_ds) * p.delta_s_max
    if bgw <= 0.0 or fin >= bgw:
        return 0.5 * math.pi
    return math.asin(fin / bgw)


def _heave_w(p: VehicleParams, u: float, q: float) -> float:
    """Steady heave velocity of eq 2's heave row, ``m1 u q = d3(w) w`` (w ≥ 0 for q ≥ 0)."""
    m1 = p.m - p.X_udot
    a, b, c = abs(p.Z_ww), abs(p.Z_w), m1 * u * q      # a w² + b w − c = 0
    return c / b if a == 0.0 else (-b + math.sqrt(b * b + 4.0 * a * c)) / (2.0 * a)


def steady_pitch_rate(p: VehicleParams, u: float) -> float:
    """Steady pitch rate (rad/s) at speed ``u`` with the stern plane at its
    limit, θ = 0 (eq 2, heave and pitch rows), by bisection: the net pitch
    moment falls monotonically in q for Table 2-like coefficients."""
    m1, m3 = p.m - p.X_udot, p.m - p.Z_wdot
    fin = u * u * abs(p.M_ds) * p.delta_s_max

    def moment(q: float) -> float:
        return fin + (m3 - m1) * u * _heave_w(p, u, q) - (abs(p.M_q) + abs(p.M_qq) * q) * q

    lo, hi = 0.0, 1.0
    while moment(hi) > 0.0 and hi < 1e3:
        hi *= 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if moment(mid) > 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


def vertical_limits(p: VehicleParams, u: float, theta_max: float) -> VerticalLimits:
    """:class:`VerticalLimits` at speed ``u`` (m/s) for the vehicle ``p`` and
    the controller's pitch-command limit ``theta_max`` (rad)."""
    if not (math.isfinite(u) and u > 0.0):
        raise ValueError(f"speed {u!r}: must be a positive number (m/s)")
    hold = pitch_hold_limit(p, u)
    q = steady_pitch_rate(p, u)
    return VerticalLimits(u, min(theta_max, hold), q / u, hold, q)
