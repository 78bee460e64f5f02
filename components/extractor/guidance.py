"""The pitch-over envelope over the free water the beams prove (the seabed
estimator's guidance, ``method = 1`` with ``pitchover = 1``).

A return at range ``d`` along a ray proves that the seabed lies below the
ray over its whole length: nothing stopped the sound before ``d``. Of the
seabed beyond the last hit point this is all that is known, and the
*shallowest* seabed consistent with it is the ray itself. A crest seen by
the forward beam is the typical case: nose-up on the near flank at the flank
angle φ, the beam (installed ``α1`` below the body axis) passes over the
crest descending at ``α1 − φ`` and returns from far beyond; the far flank
has no hit point, but it lies below that ray.

The climb envelope (E4) keeps the command shallow enough to clear every
hit point ahead on a pull-up arc. This is its mirror for the pitch-over:
the command must be deep enough that a path bending *down* from it on an
arc of radius ``R = 1 / (pitchover_curvature_gain u)`` comes within
``pitchover_allowance`` of h_d over every point that is certainly seabed
or deeper:

    z_dive = max_r max_{s in ray r} (z_r(s) − p s − g(s)) − h_d − e        (E5)

``z_r(s)`` the depth of ray r at ``s`` metres ahead along the current track,
``p`` the depth slope of the command's path (the previous command's),
``e = pitchover_allowance``, and ``g(s)`` the descent below the path's
tangent of an arc of radius R that turns down until the path dives at
``preview_climb_deg``, then a straight line:

    g(s) = R − sqrt(R² − s²)                              for s < R sin(γ)
    g(s) = R (1 − cos γ) + (s − R sin γ) tan γ            beyond

(γ the dive angle left, ``preview_climb_deg − atan(p)``, at least 5°).
Since every constraint is a *lower* bound of the seabed depth (the seabed is
below the ray), the envelope asks for the least descent that is certainly
needed: where the seabed beyond the crest is deeper than the ray (a cliff),
the vehicle is higher than it could be, never lower. ``z_r(s) − p s −
g(s)`` is concave along a ray (linear minus convex), so its maximum over the
ray is at ``g'(s) = k − p`` (``k`` the ray's depth slope) or at an end:
closed form, one evaluation per stored ray.

The arc's tangent is the previous command's slope, and while the envelope
binds the next tangent is the arc's own slope one ping on: the commands of
successive pings trace the arc (with the fitted slope as the tangent they
would slide parallel to the ray instead of bending). The rate given with
the command is the arc's slope half a ping plus ``curvature_lead`` seconds
ahead (as E6 for the fitted seabed), never past the slope where it binds.

Which rays count (:meth:`FreeWater.store`): a ray is kept once the same
beam's next :data:`CONFIRM_RAYS` returns each end near the one before, cut
at them along track and shortened by the gate's threshold ``outlier_gate
outlier_sigma + outlier_margin``; a return the gate rejected counts only
when it ends more than :data:`SPAN_MARGIN` beyond the fit's points. So a
multipath spike, or a long return the gate let through, claims no rock.

The curvature lead (E6, in the extractor's command): the command rate is the
fitted seabed's slope ``curvature_lead`` seconds ahead along the path,
``v (a1 + 2 a2 v curvature_lead)``. The controller's command prefilter
(time constant ``tau_zd``) lags a command of constant curvature c by
``c tau_zd²``; with the slope fed ``tau_zd / 2`` ahead it does not lag. Rays are kept in a ring of :data:`RAY_CAPACITY` in the world frame,
allocated once; a ray is used while it is younger than ``fit_memory`` and
within :data:`RAY_CROSS` of the current track (the part of it that is).
Only rays that point ahead (the forward beam, the middle beam when
pitched) and are longer than :data:`RAY_MIN_LENGTH` horizontally are kept.
"""
from __future__ import annotations

import math
from array import array

from .hits import arc_profile
from .robust import CONFIRM_PINGS

__all__ = ["FreeWater", "RAY_CAPACITY", "RAY_CROSS", "RAY_MIN_LENGTH", "MIN_DIVE_LEFT", "CONFIRM_NOISE", "CONFIRM_RAYS",
           "SPAN_MARGIN", "dive_profile"]

#: Rays kept (the forward beam's of the last 48 s at 2 Hz; ``fit_memory`` selects fewer).
RAY_CAPACITY = 96
#: A ray counts where it passes within this distance (m) of the current track.
RAY_CROSS = 1.0
#: Rays shorter than this horizontally (m) are not kept (the middle beam, level).
RAY_MIN_LENGTH = 1.0
#: A return the gate rejected counts for free water only when it ends this far (m) beyond the
#: fit's points: a multipath spike (the sounders' spike_range, 10 m) of the forward beam lands nearer.
SPAN_MARGIN = 10.0
#: A ray is kept once this many later returns of its beam agree with it, each with the one before.
CONFIRM_RAYS = 2
#: Depth allowance (in outlier_sigma) between two returns that confirm each other.
CONFIRM_NOISE = 2.0
#: Smallest dive angle (rad) the envelope allows beyond the current path slope.
MIN_DIVE_LEFT = math.radians(5.0)


#: ``(s_arc, g(s_arc), tan γ)`` of the arc-then-line descent g(s) of (E5): the
#: climb envelope's arc (E4) turned down
dive_profile = arc_profile


class FreeWater:
    """The rays of accepted returns and the pitch-over envelope (E5) over them.

    ``params``: the extractor's parameters (``pitchover_*``, ``preview_climb_deg``,
    ``fit_memory``, ``h_d`` and the gate's ``outlier_*`` for the shortening).
    """

    def __init__(self, params):
        p = self._p = params
        self._climb = math.radians(p.preview_climb_deg)
        self._shorten = p.outlier_gate * p.outlier_sigma + p.outlier_margin
        self._slope_max = p.slope_max
        self._noise = CONFIRM_NOISE * p.outlier_sigma
        # ray table: origin (x, y, z), end (x, y, z), ping time; flat, one row per field
        self._R = array("d", bytes(8 * 7 * RAY_CAPACITY))
        self.reset()

    def reset(self) -> None:
        self._n = 0          # rays stored so far (the ring's write position is n % capacity)
        self._pending = [[], [], []]   # per beam: the last pings' agreeing rays, awaiting confirmation
        self._silent = [0, 0, 0]       # per beam: pings since its last return
        self._slope = None   # depth slope of the last command along track (None: none yet)
        self._next = None    # the arc's slope at the next ping while the envelope binds
        self._z_dive = None  # the envelope's command of this ping when it binds

    def remember(self, z_d, slope) -> None:
        """The command just given: depth ``z_d`` (m) and depth slope along
        track ``slope`` (1; ``None`` after a ping without a command). The
        tangent of the next ping's arc is the arc's own slope there while
        this ping's command was the envelope's, else ``slope``."""
        self._slope = self._next if (self._next is not None and z_d == self._z_dive) else slope
        self._next = None

    def pitch_over(self, z_d: float, z_d_rate: float, x: float, y: float, psi: float, t: float,
                   u: float, v: float, a1: float, dt: float):
        """The command ``(z_d, z_d_rate)`` deepened to the pitch-over
        envelope (E5) where that is deeper. The arc's tangent is the slope of
        the last command (``a1`` when there is none), so that the commands of
        successive pings trace the arc; while it binds the rate is that of
        the arc half a ping plus ``curvature_lead`` ahead, never past the
        slope where it binds."""
        p = self._p
        tangent = a1 if self._slope is None else self._slope
        env = self.envelope(x, y, psi, t, u, tangent)
        if env is None:
            return z_d, z_d_rate
        z_dive = env[0] - p.h_d - p.pitchover_allowance
        if z_dive <= z_d:
            return z_d, z_d_rate
        us = u if u > 0.1 else 0.1
        radius = 1.0 / (p.pitchover_curvature_gain * us)
        step = v * dt if v * dt < 0.5 * radius else 0.5 * radius
        # the arc's slope (relative to the tangent) half a ping plus curvature_lead (E6)
        # ahead, and one ping ahead
        lead = 0.5 * step + v * p.curvature_lead
        lead = lead if lead < 0.5 * radius else 0.5 * radius
        mid = lead / math.sqrt(radius * radius - lead * lead)
        end = step / math.sqrt(radius * radius - step * step)
        self._next = tangent + (end if end < env[1] else env[1])
        self._z_dive = z_dive
        return z_dive, v * (tangent + (mid if mid < env[1] else env[1]))

    def store(self, x: float, y: float, z: float, hits, accepted, t: float, psi: float, fit=None) -> None:
        """Take the rays of this ping from the pose ``(x, y, z)`` (heading
        ``psi``) to its hits ``(i, X, Y, Z, phi)``; keep a ray once the same
        beam's next :data:`CONFIRM_RAYS` returns each end near
        the one before (:meth:`_near`): a real surface is seen again where it
        is, a multipath spike (one random range of one ray, independent from
        ping to ping) mostly is not. A kept ray counts no further along track
        than the later returns, which a long one would pass through, and is
        shortened by the gate threshold. A return the gate rejected
        (``accepted``: the beams it took) counts only when it ended more than
        :data:`SPAN_MARGIN` beyond the points of the fit it was judged
        against (``fit``, the gate's
        :class:`components.extractor.estimator.SeabedFit`): the crest's
        grazing ray, which returns from some 75 m; nearer, a return the fit
        contradicts is taken for a spike until the gate accepts the change
        (spikes that agree by chance, two or three in a row, do happen: one
        mission in eight at 5 % per ping and beam). A ping without a return
        of the beam (a dropout) is no evidence either way: the chain waits
        for the next return, up to :data:`CONFIRM_PINGS` silent pings."""
        cp, sp = math.cos(psi), math.sin(psi)
        seen = [False, False, False]
        for hit in hits:
            i, X, Y, Z, _ = hit
            seen[i] = True
            chain = self._pending[i]
            new = (x, y, z, X, Y, Z, t)
            if i not in accepted and fit is not None and \
                    (X - fit.x0) * fit.cpsi + (Y - fit.y0) * fit.spsi <= fit.s_max + SPAN_MARGIN:
                chain.clear()                     # contradicts the fit where it has points
                continue
            if chain and not self._near(chain[-1], new):
                chain.clear()                     # the chain of agreeing returns is broken
            if len(chain) == CONFIRM_RAYS:        # the oldest is confirmed by all the later ones
                self._keep_cut(chain[0], chain[1:] + [new])
                del chain[0]
            if (X - x) * cp + (Y - y) * sp >= RAY_MIN_LENGTH:
                chain.append(new)
            else:
                chain.clear()
        for i in range(3):                       # a missing return is no evidence: only a beam
            if seen[i]:                          # silent for longer than CONFIRM_PINGS breaks its chain
                self._silent[i] = 0
            else:
                self._silent[i] += 1
                if self._silent[i] > CONFIRM_PINGS:
                    self._pending[i].clear()

    def _near(self, old, new) -> bool:
        """Two successive returns of one beam agree: their ends lie within the
        gate threshold plus the distance travelled of each other
        horizontally, on a seabed no steeper than ``slope_max`` between them
        (within :data:`CONFIRM_NOISE` sigma of range noise)."""
        ox, oy, oz, oX, oY, oZ, _ = old
        x, y, z, X, Y, Z, _ = new
        moved = math.sqrt((x - ox) ** 2 + (y - oy) ** 2 + (z - oz) ** 2)
        apart = math.sqrt((X - oX) ** 2 + (Y - oY) ** 2)
        return apart <= self._shorten + moved and abs(Z - oZ) <= self._slope_max * apart + self._noise

    def _keep_cut(self, ray, later) -> None:
        """Keep ``ray`` up to the along-track position of the nearest of the
        ``later`` returns' ends (along its horizontal direction)."""
        ox, oy, oz, oX, oY, oZ, ot = ray
        hx, hy = oX - ox, oY - oy
        h2 = hx * hx + hy * hy
        f = 1.0
        for q in later:
            g = ((q[3] - ox) * hx + (q[4] - oy) * hy) / h2 if h2 > 0.0 else 1.0
            f = g if g < f else f
        if f > 0.0:
            self._keep(ox, oy, oz, ox + f * hx, oy + f * hy, oz + f * (oZ - oz), ot)

    def _keep(self, x, y, z, X, Y, Z, t) -> None:
        """Store one ray from (x, y, z) to (X, Y, Z), shortened by the gate threshold."""
        dx, dy, dz = X - x, Y - y, Z - z
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d <= self._shorten:
            return
        f = (d - self._shorten) / d
        R = self._R
        k = self._n % RAY_CAPACITY
        R[k], R[k + RAY_CAPACITY], R[k + 2 * RAY_CAPACITY] = x, y, z
        R[k + 3 * RAY_CAPACITY] = x + f * dx
        R[k + 4 * RAY_CAPACITY] = y + f * dy
        R[k + 5 * RAY_CAPACITY] = z + f * dz
        R[k + 6 * RAY_CAPACITY] = t
        self._n += 1

    def envelope(self, x: float, y: float, psi: float, t: float, u: float, a1: float):
        """Eq (E5) for the vehicle at ``(x, y)`` heading ``psi`` at time ``t``,
        speed ``u``, the path's depth slope ``a1`` (the arc's tangent, ``p``
        of E5): ``(z_dive + h_d + e, g'(s*))``,
        the envelope's seabed-equivalent depth and the arc's slope where it
        binds, or ``None`` when no stored ray lies ahead."""
        p = self._p
        n = self._n if self._n < RAY_CAPACITY else RAY_CAPACITY
        if n == 0:
            return None
        us = u if u > 0.1 else 0.1
        radius = 1.0 / (p.pitchover_curvature_gain * us)
        gam = self._climb - math.atan(a1)
        gam = gam if gam > MIN_DIVE_LEFT else MIN_DIVE_LEFT
        s_arc, g_arc, tg = dive_profile(radius, gam)
        r2 = radius * radius
        cp, sp = math.cos(psi), math.sin(psi)
        tmin = t - p.fit_memory
        R = self._R
        C = RAY_CAPACITY
        best = -math.inf
        gbest = 0.0
        for k in range(n):
            if R[k + 6 * C] < tmin:
                continue
            # the ray in the current frame: along s, across c, depth z; from a to b
            ax, ay = R[k] - x, R[k + C] - y
            bx, by = R[k + 3 * C] - x, R[k + 4 * C] - y
            sa, ca = cp * ax + sp * ay, -sp * ax + cp * ay
            sb, cb = cp * bx + sp * by, -sp * bx + cp * by
            if sb <= sa + 1e-9 or sb <= 0.0:
                continue
            za, zb = R[k + 2 * C], R[k + 5 * C]
            ks = (zb - za) / (sb - sa)            # depth slope of the ray along track
            kc = (cb - ca) / (sb - sa)            # its drift across the track per metre along
            lo, hi = (sa if sa > 0.0 else 0.0), sb
            # clip to |c| <= RAY_CROSS
            if kc != 0.0:
                s1 = sa + (-RAY_CROSS - ca) / kc
                s2 = sa + (RAY_CROSS - ca) / kc
                if s1 > s2:
                    s1, s2 = s2, s1
                lo = lo if lo > s1 else s1
                hi = hi if hi < s2 else s2
            elif abs(ca) > RAY_CROSS:
                continue
            if hi <= lo:
                continue
            # maximise F(s) = za + ks (s - sa) - a1 s - g(s) over [lo, hi] (concave)
            slope = ks - a1
            if slope <= 0.0:
                s = lo
            elif slope >= tg:
                s = hi
            else:
                s = radius * slope / math.sqrt(1.0 + slope * slope)   # g'(s) = slope on the arc
                s = lo if s < lo else (hi if s > hi else s)
            if s < s_arc:
                g = radius - math.sqrt(r2 - s * s)
                gp = s / math.sqrt(r2 - s * s)
            else:
                g = g_arc + (s - s_arc) * tg
                gp = tg
            v = za + ks * (s - sa) - a1 * s - g
            if v > best:
                best = v
                gbest = gp
        if best == -math.inf:
            return None
        return best, gbest
