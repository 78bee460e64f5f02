"""The rise guidance (E8) of the seabed estimator (``method = 1`` with
``rise_guidance = 1``): where the seabed ahead rises as a wall (a step up, a
cliff) faster than the vehicle can climb, climb late and hard instead of
early and gently, so that the error is balanced between too high before the
edge and too close after it — the trade the battery's physical bound makes.

At a rise of height H the path that holds h_d up to the edge is H too close
just past it, whatever it does next; a path that is c above h_d at the edge
is c too high there and H - c too close after it. The two are balanced at
c = H / 2, and the path comes no closer than ``rise_allowance`` (the
too-close limit):

    c* = max(H / 2, H - rise_allowance)
    c(s_e) = r(S - s_e) for s_e < S, else 0,   r(S) = c*
    z_rise = B - h_d - fit_margin - c(s_e)                                (E8)

``r(x)`` the climb along an arc of radius ``R = 1 / (RISE_CURVATURE_GAIN u)``
from level up to the climb angle ``preview_climb_deg``, then the line at that
angle (the vehicle arrives at the edge climbing, as the bound's path does);
``s_e`` the distance to the wall, ``B`` the shallowest hit the path passes
over before it (from :data:`~components.extractor.steps.S_UNDER` behind),
``H = B - Z_top``, ``Z_top`` the face's highest hit or, beyond the face
within ``preview_horizon``, the second shallowest hit there if that is
higher (a higher rise beyond counts as well; one short spike above the top,
seen a second before the edge, would make the plan climb its height more
at once, and the vehicle overshoot the top). While a rise is
found the command is ``z_rise`` with the rate ``v dc/ds_e``: it replaces the
fit's command, which smears the wall over its window and climbs from where
the forward beam first hits the wall's foot, and the climb envelope E4,
whose noise allowance (1 m) lets the path meet the top too close unless it
climbed early; ``z_rise`` is itself an envelope over every hit ahead (the
shallowest counted at the wall). It replaces them only once the wall's top
is seen (a hit beyond the face as high as the face's highest, within the
noise) and when the wall was found before its climb began (``c = 0`` at
:data:`RISE_WIDTH` beyond where the first ping that found it placed it): while the face is still open the wall may be
higher than its highest hit, and a wall found late leaves a command that
already climbs, which a deeper one would pull back down; then the command
is only raised to ``z_rise`` where that is shallower. So also where, the
first time it would replace it, ``z_rise`` lies deeper than the command by
more than the noise of a difference of two hits: the envelope E4 already
climbs to the top, and pulling the command down reverses the loop just
before the edge.

Finding a wall (:func:`rise_ahead`): the forward beam's ray, sweeping up a
wall's face as the vehicle comes nearer, puts the hits of successive pings
at one along-track position at ever shallower depths — a vertical set of
hits: the wall's top is at least as high as the highest of them, and the
face is seen before the top. A wall is :data:`RISE_CONFIRM` or more hits
within :data:`RISE_WIDTH` along track, of as many pings at most
:data:`RISE_GAP` apart, each ping's hit shallower than the one before, spanning in depth more than the vehicle
climbs over that width at ``preview_climb_deg`` plus the noise of a
difference of two hits, ``2 sqrt(2) outlier_sigma``. A slope or a curve the
vehicle follows is no wall (its hits of successive pings lie a metre apart
along track at 2 m/s); a multipath spike is one hit, and two spikes at one
place do not climb with time. The face is swept in order
(:func:`swept_over`): each later ray, from nearer, meets it higher, and the
rays pass over it only after its highest hit — a hit more than the noise
beyond that hit from an earlier ping went over where the face would stand.
Spikes among the hits of a rising flank have no such order: a long return,
the flank's hit and a short return, pings 0.5 to 1 s apart, make three
ever shallower hits within a metre, while the rays between them end on the
flank beyond.

The hits are those of the drop guidance's ring
(:class:`components.extractor.steps.DropAhead`: the forward-pointing hits the
gate accepted and the rejected returns that confirmed them).
"""
from __future__ import annotations

import math

from .estimator import ENVELOPE_NOISE
from .hits import arc_profile
from .steps import S_UNDER

__all__ = ["RiseAhead", "RISE_CONFIRM", "RISE_WIDTH", "RISE_GAP", "RISE_CURVATURE_GAIN", "rise_ahead", "rise_offset",
           "swept_over"]

#: Hits of as many pings that make a wall: a face spanning more than 2 m in depth is swept by the
#: forward beam at most v T tan(30 deg) = 0.58 m per ping at 2 m/s, in at least four pings; a run of
#: three is made by two spikes and a hit of a flank between them (Table 3 with spikes, two seeds in 150).
RISE_CONFIRM = 4
#: Longest time (s) between two successive hits of a wall's face: three pings at 2 Hz (two may be lost:
#: spikes the gate rejects; a 3 m step among spikes lost two and was found only at its edge).
RISE_GAP = 1.5
#: Along-track width (m) within which a wall's hits lie: the grid cell of a vertical step plus the
#: placement noise of a hit (a 0.5 m range error along a 30 deg ray moves it 0.43 m along track).
RISE_WIDTH = 1.0
#: Path curvature per m/s of speed (s/m^2) of the climb's arc: the mission's arc gains (E4, E5), half of
#: what the vehicle reaches with the stern plane at its limit (docs/conventions.md D19).
RISE_CURVATURE_GAIN = 0.015


def rise_ahead(points, noise: float, tan_climb: float, width: float = RISE_WIDTH, confirm: int = RISE_CONFIRM,
               gap: float = RISE_GAP):
    """``(B, Z_top, s_w, seen)`` of (E8) over ``points`` ``[(s, Z, T), ...]``
    sorted by ``s`` (along track, ahead positive, from S_UNDER behind; ``T``
    the ping time), or ``None``. A wall is found in the nearest window ``s_i
    <= s <= s_i + width`` (``s_i > 0``) that holds ``confirm`` or more hits
    of pings at most ``gap`` (s) apart, each later ping's hit shallower than
    the earlier one's, spanning more than ``noise + width tan_climb`` in
    depth, whose first lies within ``noise`` of the hit before the window (the
    face's foot is the seabed before it) and that was swept in order (no hit
    more than ``noise`` beyond its highest from an earlier ping,
    :func:`swept_over`); ``s_w`` the nearest of them above the first. ``B``
    the shallowest hit before ``s_w`` (more than ``noise`` deeper than
    ``Z_top``), ``Z_top`` the shallowest hit within ``width`` from ``s_w``
    (the face's highest) or, if higher, the second shallowest beyond that;
    ``seen`` whether a hit beyond the window lies within ``noise`` of the
    face's highest or above it (the top)."""
    n = len(points)
    for i in range(n):
        s0 = points[i][0]
        if s0 <= 0.0:
            continue
        win = []
        j = i
        while j < n and points[j][0] <= s0 + width:
            win.append((points[j][2], points[j][1], points[j][0]))
            j += 1
        if len(win) < confirm:
            continue
        win.sort()
        chain, last_t, last_z, zmax, found, run, s1, s_last = 0, -math.inf, math.inf, -math.inf, None, 0, 0.0, 0.0
        for t, z, s in win:                  # a run of ever shallower hits, ping after ping
            if t > last_t and z < last_z and t - last_t <= gap:
                chain, last_t, last_z, s1 = chain + 1, t, z, (math.inf if chain == 0 else min(s1, s))
                zmax = z if chain == 1 else zmax
            elif t > last_t:                 # not shallower: start again from this hit
                chain, last_t, last_z, zmax, s1, run = 1, t, z, z, math.inf, run + 1
            else:
                continue
            if found is None and chain >= confirm and zmax - last_z > noise + width * tan_climb:
                found = (zmax, s1, run)
            if found is not None and found[2] == run:
                t_top, s_last = t, s          # the face's highest hit so far
        if found is None or (i > 0 and abs(found[0] - points[i - 1][1]) > noise):
            continue                         # the face's foot is not the seabed before it
        if swept_over(points, t_top, s_last + noise):
            continue                         # a ray went over the face before its top was hit
        s_w = found[1]                       # the nearest hit of the face
        before = min((q[1] for q in points if q[0] < s_w), default=math.inf)
        face = min(q[1] for q in points if s_w <= q[0] <= s_w + width)
        far = [q[1] for q in points if q[0] > s_w + width]
        beyond = min(face, second_shallowest(far))
        if before < math.inf and not before - beyond > noise:
            continue                         # no higher than the seabed the path passes over
        top = any(z <= face + noise for z in far)
        return (before if before < math.inf else found[0]), beyond, s_w, top
    return None


def second_shallowest(depths) -> float:
    """The second smallest of ``depths`` (the only one if one, ``inf`` if none):
    a multipath spike is one hit, a seabed is hit by several pings."""
    b1 = b2 = math.inf
    for z in depths:
        if z < b1:
            b1, b2 = z, b1
        elif z < b2:
            b2 = z
    return b2 if b2 < math.inf else b1


def swept_over(points, t_top: float, s_beyond: float) -> bool:
    """Whether a hit of ``points`` ``[(s, Z, T), ...]`` lies beyond ``s_beyond``
    from a ping before ``t_top``: the ray of that ping went over where the
    face stands before the face's highest hit (at ``t_top``) was taken. The
    forward beam sweeps up a face in time (each later ray, from nearer, meets
    the face higher) and passes over it only once above its top; a run of
    spikes among hits of the seabed beyond has no such order."""
    for q in points:
        if q[0] > s_beyond and q[2] < t_top:
            return True
    return False


def rise_offset(height: float, s_e: float, allowance: float, radius: float, climb: float):
    """(E8) How far above h_d over the seabed before a rise of ``height`` (m)
    the command lies with the wall ``s_e`` (m) ahead, and its change per metre
    of ``s_e``: ``c(s_e) = r(S - s_e)``, ``r`` the arc of ``radius`` from
    level to the ``climb`` angle (rad), then the line; ``S`` where ``r`` reaches
    ``c* = max(height / 2, height - allowance)``. ``(0, 0)`` from ``S`` on."""
    target = 0.5 * height if 0.5 * height >= height - allowance else height - allowance
    if target <= 0.0:
        return 0.0, 0.0
    s_arc, g_arc, tg = arc_profile(radius, climb)
    span = (math.sqrt(target * (2.0 * radius - target)) if target <= g_arc
            else s_arc + (target - g_arc) / tg)
    x = span - s_e
    if x <= 0.0:
        return 0.0, 0.0
    if x < s_arc:
        root = math.sqrt(radius * radius - x * x)
        return radius - root, -x / root
    return g_arc + (x - s_arc) * tg, -tg


class RiseAhead:
    """The rise guidance (E8) over the drop guidance's ring of hits; ``params``:
    the extractor's parameters (``rise_allowance``, ``preview_climb_deg``,
    ``preview_horizon``, ``fit_memory``, ``fit_cross``, ``fit_margin``,
    ``outlier_sigma``, ``h_d``)."""

    def __init__(self, params):
        p = self._p = params
        self._jump = ENVELOPE_NOISE * math.sqrt(2.0) * p.outlier_sigma   # of a difference of two hits
        self._climb = math.radians(p.preview_climb_deg)
        self._tan_climb = math.tan(self._climb)
        self.reset()

    def reset(self) -> None:
        self._early = None             # the wall ahead was found before its climb began (None: no wall)
        self._replaced = False         # (E8) has replaced a shallower command for this wall

    def command(self, z_d: float, z_d_rate: float, ring, x: float, y: float, psi: float, t: float,
                u: float, v: float):
        """The command ``(z_d, z_d_rate)``, or ``(z_rise, v dc/ds_e)`` (E8)
        while a wall lies ahead in ``ring`` (a
        :class:`~components.extractor.steps.DropAhead`), for the vehicle at
        ``(x, y)`` heading ``psi`` at time ``t``, speed ``u``, along-track
        speed ``v``."""
        p = self._p
        points = ring.ahead(x, y, psi, t, times=True)
        wall = rise_ahead(points, self._jump, self._tan_climb) if len(points) >= RISE_CONFIRM else None
        if wall is None:
            self._early, self._replaced = None, False
            return z_d, z_d_rate
        base, top, s_e, seen = wall
        us = u if u > 0.1 else 0.1
        radius = 1.0 / (RISE_CURVATURE_GAIN * us)
        c, per_m = rise_offset(base - top, s_e, p.rise_allowance, radius, self._climb)
        if self._early is None:                # found less than RISE_WIDTH into its climb?
            self._early = rise_offset(base - top, s_e + RISE_WIDTH, p.rise_allowance, radius, self._climb)[0] == 0.0
        z_rise = base - p.h_d - p.fit_margin - c
        if seen and self._early and not self._replaced and z_rise > z_d + self._jump:
            self._early = False                # the command already climbs: pulling it down reverses the loop
        if (seen and self._early) or z_rise < z_d:
            self._replaced = self._replaced or z_rise > z_d
            return z_rise, v * per_m
        return z_d, z_d_rate


def check_rise_params(p) -> None:
    """Reject a bad ``rise_allowance`` (``rise_guidance`` is checked with the other switches)."""
    from .._params import ParameterError, check_finite
    check_finite("rise_allowance", p.rise_allowance)
    if not 0.0 <= p.rise_allowance < p.h_d:
        raise ParameterError("rise_allowance", p.rise_allowance, "must lie in [0, h_d)")
