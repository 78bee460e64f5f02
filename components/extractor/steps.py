"""The drop guidance (E7) of the seabed estimator (``method = 1`` with
``drop_guidance = 1``): where the seabed ahead drops away faster than the
vehicle can dive (a cliff, a step down), start the descent before the edge
so that the error is balanced between too close before the edge and too
high after it — the trade the battery's physical bound makes.

At a drop of height H the path that holds h_d up to the edge is H too high
just past it, whatever it does next; a path that comes down delta before
the edge is delta too close there and H - delta too high after it. The two
are balanced at delta = H / 2, and the path comes no closer than
``drop_allowance`` (the too-close limit the battery sets off steps: ahead
of it a cliff and a canyon's rim look alike):

    d* = min(drop_allowance, H / 2)
    delta(s_e) = d* (1 + cos(pi s_e / S)) / 2   for s_e < S = pi sqrt(d* R / 2), else 0
    z_drop = B - h_d + delta(s_e)                                         (E7)

``s_e`` the distance to the edge, ``B`` the shallowest hit the path passes
over (from :data:`S_UNDER` behind to ``preview_horizon`` ahead: a rise
beyond the drop counts as well), ``R = 1 / (pitchover_curvature_gain u)``
the arc the closed loop follows (E5's): the descent is level at both ends
and nowhere curved more than 1 / R. The command is deepened to ``z_drop``
where that is deeper, with the rate ``v d(delta)/d(travel)``; while the
fitted slope says the path climbs nothing is done (nose-up, the forward
beam looks over every crest at a grazing angle, so a crest and a cliff look
alike: the pitch-over envelope E5 bends the path over it).

Finding a drop (:func:`drop_ahead`): an edge lies between two successive
hits along track, the seabed seen up to the first; the second's ray came
down to the seabed before it no earlier than ``(Z - b) / tan phi`` short of
the hit, which bounds how near the edge can be. It is a drop when the
second hit, placed at that nearest edge, is deeper than the vehicle can
reach diving from the seabed at the first hit on the arc of its own
measured curvature :data:`DROP_CURVATURE_GAIN` ``u`` (twice E5's: what the
vehicle could follow at its limit is left to the fit and E5) by more than
the noise of a difference of two hits, ``2 sqrt(2) outlier_sigma``; and
when the :data:`DROP_CONFIRM` ``- 1`` hits after it lie at the same level
(one level beyond one edge; a multipath spike is one hit, a shallow spike
at the edge is not taken for the seabed there). Each of these hits must
also lie below the seabed before the edge continued along its fitted slope
to the hit's own place, by more than that noise (no arc here): on a
descending flank the first hit's floor is the flank's depth at the nearest
edge, and hits farther down the flank (metres on where returns were lost)
lie below it by the flank's fall alone, although on the flank's line; a
lower level lies below that line everywhere.

Which hits count: those whose ray points ahead (:data:`AHEAD`) that the
gate accepted, with the same beam's rejected returns of the last few pings
that confirmed them (a deeper seabed is accepted only once its returns
repeat; they came from it), younger than ``fit_memory``, within
``fit_cross`` of the track; kept in a ring of :data:`DROP_CAPACITY` in the
world frame, allocated once.
"""
from __future__ import annotations

import math
from array import array

from .estimator import ENVELOPE_NOISE
from .hits import arc_profile
from .robust import CONFIRM_PINGS

__all__ = ["DropAhead", "DROP_CAPACITY", "AHEAD", "DROP_CONFIRM", "DROP_CURVATURE_GAIN", "S_UNDER", "MIN_DIVE_LEFT",
           "drop_ahead", "drop_offset"]

#: Hits kept: those whose ray points ahead (the forward beam's, the middle beam's nose-up), 48 s
#: of one beam at 2 Hz; fit_memory (30 s) selects fewer. The seabed under the vehicle is where the
#: forward beam hit it before; a hit behind the vehicle from the start cannot show a drop ahead.
DROP_CAPACITY = 96
#: Depression (rad) below which a hit's ray points ahead.
AHEAD = 1.5
#: Hits at the level beyond an edge that make a drop: three pings of the forward beam.
DROP_CONFIRM = 3
#: Hits up to this far (m) behind the vehicle count for the seabed B the path passes over (under the hull).
S_UNDER = 1.0
#: Path curvature per m/s of speed (s/m^2) the vehicle reaches with the stern plane at its limit,
#: measured (docs/conventions.md D19; the mission's arc gains are half of it; the battery's bound:
#: 1/14.1 m at 2 m/s): a drop is what a dive on this arc cannot follow.
DROP_CURVATURE_GAIN = 0.031
#: Smallest dive angle (rad) the arc allows beyond the current path slope (as E5).
MIN_DIVE_LEFT = math.radians(5.0)


def drop_ahead(points, p: float, noise: float, radius: float, gamma: float, confirm: int = DROP_CONFIRM):
    """``(B, H, s_e)`` of (E7) over ``points`` ``[(s, Z, tan phi), ...]``
    sorted by ``s`` (along track in the frame of the vehicle, ahead positive,
    from :data:`S_UNDER` behind; ``phi`` the depression of the hit's ray).
    ``B`` is the shallowest of all (the seabed the path passes over).

    An edge lies between two successive hits ``k`` and ``k + 1`` (``s_k <
    s_{k+1}``, the latter ahead): the seabed is seen at ``z_k`` (the deeper of
    ``Z_k`` and ``Z_{k-1}``: one shallow spike is not the seabed) up to
    ``s_k``, and the ray of hit ``k + 1`` came down to ``b`` (the second
    shallowest before it) no earlier than ``s_{k+1} - (Z_{k+1} - b) / tan phi``,
    so the edge is ``e = max(s_k, s_{k+1} - (Z_{k+1} - b) / tan phi, 0)`` ahead
    at the nearest. It is a drop when hit ``k + 1``, placed there, lies more
    than ``noise`` below what the vehicle reaches diving from ``z_k`` along the
    fitted depth slope ``p``: ``Z_{k+1} > z_k + p d + g(d) + noise``, ``d = e -
    s_k``, ``g`` the arc of ``radius`` turning through ``gamma``, then the line
    (a slope or a curve the vehicle follows is no drop), and when the
    ``confirm - 1`` hits after it lie within ``noise`` of ``Z_{k+1}`` and
    deeper than that as well (one level of hits beyond one edge; a multipath
    spike is one hit); each of these ``confirm`` hits ``m`` must moreover lie
    below the flank's line, ``Z_m > z_k + p (s_m - s_k) + noise`` (a noisy
    hit far down a descending flank is below the floor at the nearest edge,
    not below the flank). The nearest such edge gives ``s_e = e`` and ``H =
    Z_{k+1} - b``; ``None`` without one."""
    s_arc, g_arc, tg = arc_profile(radius, gamma)
    n = len(points)
    b = b1 = math.inf                          # the second smallest depth so far, the smallest
    best = None
    for k in range(n - confirm):
        s0, z0, _ = points[k]
        b, b1 = (b1, z0) if z0 < b1 else ((z0, b1) if z0 < b else (b, b1))
        s, z, tphi = points[k + 1]
        if s <= 0.0 or s <= s0 or not z - b > noise:
            continue
        z0 = z0 if k == 0 or z0 > points[k - 1][1] else points[k - 1][1]
        e = s - (z - b) / tphi if tphi > 0.0 else s
        e = e if e > s0 else s0
        e = e if e > 0.0 else 0.0
        if best is not None and e >= best[1]:
            continue
        d = e - s0 if e > s0 else 0.0
        floor = z0 + p * d + noise + (radius - math.sqrt(radius * radius - d * d) if d < s_arc
                                      else g_arc + (d - s_arc) * tg)
        if z <= floor:
            continue
        ok = True
        for m in range(k + 1, k + 1 + confirm):  # the lower level, each hit below the flank's line
            sm, zm, _ = points[m]
            ok = ok and zm > floor and abs(zm - z) <= noise and zm > z0 + p * (sm - s0) + noise
        if ok:
            best = (z - b, e)
    if best is None:
        return None
    for q in points:                           # the shallowest of all
        b1 = q[1] if q[1] < b1 else b1
    return b1, best[0], best[1]


def drop_offset(height: float, s_e: float, allowance: float, radius: float):
    """(E7) How far below h_d over the near seabed the command lies with the
    edge of a drop of ``height`` (m) ``s_e`` (m) ahead, and its rate of
    change per metre travelled: ``delta = d* (1 + cos(pi s_e / S)) / 2`` over
    the last ``S = pi sqrt(d* radius / 2)`` metres, ``d* = min(allowance,
    height / 2)`` (the errors before and after the edge balanced); level at
    both ends and nowhere curved more than ``1 / radius``."""
    target = allowance if allowance < 0.5 * height else 0.5 * height
    span = math.pi * math.sqrt(0.5 * target * radius)
    if target <= 0.0 or s_e >= span:
        return 0.0, 0.0
    w = math.pi * s_e / span
    return 0.5 * target * (1.0 + math.cos(w)), 0.5 * target * math.pi / span * math.sin(w)


class DropAhead:
    """The accepted hits and the drop guidance (E7) over them; ``params``:
    the extractor's parameters (``drop_allowance``, ``pitchover_curvature_gain``,
    ``preview_climb_deg``, ``preview_horizon``, ``fit_memory``, ``fit_cross``,
    ``outlier_sigma``, ``h_d``)."""

    def __init__(self, params):
        p = self._p = params
        self._noise = ENVELOPE_NOISE * p.outlier_sigma
        self._jump = ENVELOPE_NOISE * math.sqrt(2.0) * p.outlier_sigma   # of a difference of two hits
        self._climb = math.radians(p.preview_climb_deg)
        # the ring: north, east, depth (m), ping time (s), tan of the ray's depression
        self._X, self._Y, self._Z, self._T, self._P = (array("d", bytes(8 * DROP_CAPACITY)) for _ in range(5))
        self.reset()

    def reset(self) -> None:
        self._n = 0                    # hits stored so far (the write position is n % capacity)
        self._pending = [[], [], []]   # per beam: its rejected hits of its last CONFIRM_PINGS returns
        self._clock = [0, 0, 0]        # per beam: its returns so far (a missing return is no evidence)

    def store(self, hits, accepted, t: float) -> None:
        """Keep the hits ``(i, X, Y, Z, phi)`` whose ray points ahead (``phi <
        AHEAD``) of the beams the gate ``accepted`` at time ``t``, with the same beam's rejected hits of the
        last :data:`~components.extractor.robust.CONFIRM_PINGS` returns that lie
        within ``ENVELOPE_NOISE outlier_sigma`` of the accepted one's depth: the
        gate accepts a changed seabed once such returns confirm it, and they
        came from the same seabed (a multipath spike between them does not
        agree and is dropped). The pings are counted per beam, its returns:
        a ping without one is no evidence either way."""
        for hit in hits:
            i, X, Y, Z, phi = hit
            self._clock[i] += 1
            if not phi < AHEAD:
                continue
            tphi = math.tan(phi)
            pend = self._pending[i]
            if i in accepted:
                for q in pend:
                    if self._clock[i] - q[0] <= CONFIRM_PINGS and abs(q[3] - Z) <= self._noise:
                        self._keep(q[1], q[2], q[3], q[4], q[5])
                pend.clear()
                self._keep(X, Y, Z, t, tphi)
            else:
                pend.append((self._clock[i], X, Y, Z, t, tphi))
                if len(pend) > CONFIRM_PINGS:
                    del pend[0]

    def _keep(self, X: float, Y: float, Z: float, t: float, tphi: float) -> None:
        k = self._n % DROP_CAPACITY
        self._X[k], self._Y[k], self._Z[k], self._T[k], self._P[k] = X, Y, Z, t, tphi
        self._n += 1

    def ahead(self, x: float, y: float, psi: float, t: float, times: bool = False) -> list:
        """The kept hits from ``S_UNDER`` behind to ``preview_horizon`` ahead of the
        vehicle at ``(x, y)`` heading ``psi``, at most ``fit_memory`` old at time
        ``t`` and within ``fit_cross`` of the track, sorted along track:
        ``(s, Z, tan of the ray's depression)``, or with ``times`` ``(s, Z, ping time)``."""
        p = self._p
        n = self._n if self._n < DROP_CAPACITY else DROP_CAPACITY
        X, Y, Z, T = self._X, self._Y, self._Z, self._T
        third = T if times else self._P
        cp, sp = math.cos(psi), math.sin(psi)
        tmin, horizon, cross = t - p.fit_memory, p.preview_horizon, p.fit_cross
        points = []
        for k in range(n):
            dx, dy = X[k] - x, Y[k] - y
            s = cp * dx + sp * dy
            if -S_UNDER <= s <= horizon and T[k] >= tmin and -cross <= cp * dy - sp * dx <= cross:
                points.append((s, Z[k], third[k]))
        points.sort()
        return points

    def command(self, z_d: float, z_d_rate: float, x: float, y: float, psi: float, t: float,
                u: float, v: float, a1: float):
        """The command ``(z_d, z_d_rate)`` deepened to ``z_drop = B - h_d +
        delta`` (E7, :func:`drop_ahead`, :func:`drop_offset`) where that is
        deeper, for the vehicle at ``(x, y)`` heading ``psi`` at time ``t``,
        speed ``u`` (the arc's radius ``1 / (pitchover_curvature_gain u)``),
        along-track speed ``v`` (the rate ``v d(delta)/d(travel)``), fitted
        depth slope ``a1`` (:func:`drop_ahead`)."""
        p = self._p
        if a1 < 0.0:                           # climbing: a crest and a cliff look alike (E5's case)
            return z_d, z_d_rate
        points = self.ahead(x, y, psi, t)
        if len(points) <= DROP_CONFIRM:
            return z_d, z_d_rate
        us = u if u > 0.1 else 0.1
        gam = self._climb - math.atan(a1)
        terms = drop_ahead(points, a1, self._jump, 1.0 / (DROP_CURVATURE_GAIN * us),
                           gam if gam > MIN_DIVE_LEFT else MIN_DIVE_LEFT)
        if terms is None:
            return z_d, z_d_rate
        delta, per_m = drop_offset(terms[1], terms[2], p.drop_allowance, 1.0 / (p.pitchover_curvature_gain * us))
        z_drop = terms[0] - p.h_d + delta
        return (z_drop, v * per_m) if delta > 0.0 and z_drop > z_d else (z_d, z_d_rate)
