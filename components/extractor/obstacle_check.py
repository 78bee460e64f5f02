"""Confirmation of a possible obstacle by its geometry across pings and beams
(the seabed estimator's gate, :mod:`components.extractor.fit`; equation E3b
in :mod:`components.extractor.estimator`).

A return the gate (E3) rejects as *closer* than the fit, or accepts but
finds more than ``ENVELOPE_NOISE`` sigma above it (so that it would bind the
envelope), is either a real obstacle (a step, a pinnacle, a flank the fit
lags behind, the floor beyond a crest the fit extrapolates) or a multipath
spike. A real obstacle is solid: the next pings of the same beam hit it
again (the ray sweeps over its surface as the vehicle moves and pitches, so
the hits need not be near each other), and the other beams see it where it
is when they pass over it. A spike is one range drawn at random along one
ray: the next ray of that beam passes it and returns from the seabed behind
it, which the gate accepts. So a closer return is held back from the climb
envelope (E4) until ``need`` earlier held-back returns of the last
:data:`components.robust.CONFIRM_PINGS` returns of their beams agree with it (a
ping without a return of a beam does not count: a dropout is no evidence), where a held
return h agrees when

* it is of the same beam and no return of that beam was accepted since
  (the beam has kept seeing something closer than the fitted seabed), or
* it is of another beam and lies within ``tol + travel_h`` of the new
  return (3-D distance; ``tol`` the gate's threshold in metres of range,
  ``travel_h`` how far the vehicle moved since h was taken).        (E3b)

A return of the same beam accepted after h is the beam's own evidence
against h: its next ray, which passes a few decimetres above h and beyond it
(the vehicle moved on), found the fitted seabed, so nothing solid stands
there; such an h confirms nothing, however near it lies. The same beam's
unbroken chain needs no nearness: a ray sweeping over a surface while the
vehicle pitches moves its hit by metres a ping (over a crest, 15 m). Nor
does an h confirm a return its own ray went by (within FREE_RAY_RADIUS,
ending more than ``tol`` beyond it): that ray saw through where the return
stands. A multipath spike short of the seabed lies in the free water of its
beam's previous rays (the vehicle moves ``u T`` a ping, the rays stay within
a metre of each other for two pings); a wall's face swept upwards by them
lies at their ends, less than ``tol`` beyond (a chain of returns slightly
above a fit that lags, as after a drop, would otherwise confirm the next
short spike of its beam for the climb envelope).

Then the new return and the agreeing ones not yet passed on go to the
envelope. With ``need = 2`` a real obstacle binds the envelope one second
(two pings at 2 Hz) after it is first seen. A spike passes only when the
same beam gives two more closer spikes before its next accepted return, or
two spikes of the other beams land within ``tol + travel`` of it: at 5 %
spikes per ping and beam (half of them closer) about (0.025)^2 per spike.
``need = 0`` passes every closer return on at once.
"""
from __future__ import annotations

import math

from .robust import CONFIRM_PINGS, FREE_RAY_RADIUS

__all__ = ["ObstacleCheck"]


class ObstacleCheck:
    """Held-back closer returns ``[ping, beam, X, Y, Z, x_vehicle, y_vehicle,
    passed, ref, void]`` of their beams' last :data:`CONFIRM_PINGS` returns (a few dozen at most)
    and, per beam, its clock (the count of its returns, :meth:`returned`) at its last accepted return."""

    def __init__(self, need: int):
        self.need = int(need)
        self.reset()

    def reset(self) -> None:
        self.refs: list = []
        self._held: list = []
        self._accepted = [-1, -1, -1]
        self._clock = [0, 0, 0]

    def returned(self, beam: int) -> int:
        """Beam ``beam`` gave a return this ping: its clock, the count of its
        returns so far (the ``ping`` of :meth:`accepted` and :meth:`observe`)."""
        self._clock[beam] += 1
        return self._clock[beam]

    def accepted(self, ping: int, beam: int) -> None:
        """Beam ``beam`` returned from the fitted seabed at its clock ``ping``."""
        self._accepted[beam] = ping
        self._clock[beam] = ping if ping > self._clock[beam] else self._clock[beam]

    def ray(self, ox: float, oy: float, oz: float, X: float, Y: float, Z: float, tol: float) -> None:
        """A return at ``(X, Y, Z)`` of a ray from ``(ox, oy, oz)``: held returns
        not yet passed on that the ray went by within FREE_RAY_RADIUS, ending
        more than ``tol`` beyond them, stood in free water: void (E3b)."""
        for h in self._held:
            if not (h[7] or h[9]) and _went_by(ox, oy, oz, X, Y, Z, h[2], h[3], h[4], tol):
                h[9] = True

    def observe(self, ping: int, beam: int, X: float, Y: float, Z: float, xv: float, yv: float,
                tol: float, ref: int = -1, zv: float = math.nan) -> list:
        """A closer return ``(X, Y, Z)`` of beam ``beam`` at its clock ``ping``,
        taken from the vehicle at ``(xv, yv, zv)`` (``zv`` NaN: its depth
        unknown, no ray of it kept); returns the points
        ``[(X, Y, Z), ...]`` that now count for the climb envelope (E3b).
        ``ref``: the caller's reference of a return it stored already
        (-1: none); :attr:`refs` then lists the returned points' references."""
        if self.need <= 0:
            self.refs = [ref]
            return [(X, Y, Z)]
        clock = self._clock
        clock[beam] = ping if ping > clock[beam] else clock[beam]
        held = [h for h in self._held if clock[h[1]] - h[0] <= CONFIRM_PINGS]
        since = self._accepted[beam]
        agree = []
        for h in held:
            if h[9] or _through(h, X, Y, Z, tol):
                continue                   # a later ray went through it, or its ray through this one
            if h[1] == beam:
                if h[0] > since:
                    agree.append(h)
            elif math.sqrt((X - h[2]) ** 2 + (Y - h[3]) ** 2 + (Z - h[4]) ** 2) \
                    <= tol + math.hypot(xv - h[5], yv - h[6]):
                agree.append(h)
        out = []
        refs = self.refs = []
        passed = len(agree) >= self.need
        if passed:
            out.append((X, Y, Z))
            refs.append(ref)
            for h in agree:
                if not h[7]:
                    h[7] = True
                    out.append((h[2], h[3], h[4]))
                    refs.append(h[8])
        held.append([ping, beam, X, Y, Z, xv, yv, passed, ref, False, zv])
        self._held = held
        return out


def _through(h, X: float, Y: float, Z: float, tol: float) -> bool:
    """The ray of the held return ``h`` (from the vehicle where it was taken to
    it) went by ``(X, Y, Z)`` and saw beyond it (:func:`_went_by`; no ray
    without the vehicle's depth)."""
    return h[10] == h[10] and _went_by(h[5], h[6], h[10], h[2], h[3], h[4], X, Y, Z, tol)


def _went_by(ox: float, oy: float, oz: float, X: float, Y: float, Z: float,
             px: float, py: float, pz: float, tol: float) -> bool:
    """The ray from ``(ox, oy, oz)`` to its return at ``(X, Y, Z)`` passed the
    point ``(px, py, pz)`` within FREE_RAY_RADIUS and ended more than ``tol``
    beyond it: free water where the point stands (E3b)."""
    ex, ey, ez = X - ox, Y - oy, Z - oz
    d = math.sqrt(ex * ex + ey * ey + ez * ez)
    if not d > 0.0:
        return False
    ex, ey, ez = ex / d, ey / d, ez / d
    px, py, pz = px - ox, py - oy, pz - oz
    tp = px * ex + py * ey + pz * ez
    return tp > 0.0 and d > tp + tol and px * px + py * py + pz * pz - tp * tp <= FREE_RAY_RADIUS ** 2
