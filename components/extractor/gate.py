"""The paper method's checks on new returns (``components.extractor``,
``method = 0``): what the extractor adds to the paper's eq 6-9 when its
options are on, besides the memory of hit points
(:class:`components.extractor.memory.TrackMemory`: the seabed line near a
position and the preview's envelope).

* :class:`OutlierGate` -- the range-residual gate against the memory's
  line, with confirmation of a repeated change, and the altitude from that
  line when only slanted beams are left;
* :class:`StuckBeamCheck` -- rejects a beam whose range repeats bit for bit
  while the geometry changed.

The rules are stated in the extractor's module docstring and in
``docs/reliability.md``.
"""
from __future__ import annotations

import math
from typing import List, Optional

from .robust import CONFIRM_PINGS, GRAZING

__all__ = ["OutlierGate", "StuckBeamCheck", "STUCK_POSE_Z", "STUCK_POSE_THETA", "SLANTED",
           "MEMORY_EXTRAPOLATION"]

#: Stuck check: a change of depth (m) or pitch (rad) between pings after which
#: a real range cannot repeat bit for bit.
STUCK_POSE_Z = 1e-4
STUCK_POSE_THETA = 1e-6
#: A beam further than this from vertical (rad) does not give the altitude
#: while the stored hit points cover the seabed under the vehicle ...
SLANTED = math.radians(30.0)
#: ... within this extrapolation distance (m).
MEMORY_EXTRAPOLATION = 2.0


class OutlierGate:
    """Accepts or rejects each new hit point against the line through the
    accepted points stored near it (extractor module docstring).

    ``params``: the extractor's parameters (``outlier_*``, ``slope_max``);
    ``memory``: the :class:`~components.extractor.memory.TrackMemory` of the
    accepted points."""

    def __init__(self, params, memory):
        self.p = params
        self.memory = memory
        self._base = params.outlier_gate * params.outlier_sigma + params.outlier_margin
        self.reset()

    def reset(self) -> None:
        self._rejected: List[Optional[list]] = [None, None, None]   # per beam: [(ping, S, z), ...]
        self._ping = 0
        self.rejected = 0

    def judge(self, valid, s_abs, z_hit, phi) -> List[int]:
        """Beam indices among ``valid`` whose hit point ``(s_abs[i],
        z_hit[i])`` passes the gate; ``phi[i] = alpha_i - theta``."""
        p, mem, base = self.p, self.memory, self._base
        window = p.outlier_window
        accepted = []
        self._ping += 1
        ping = self._ping
        for i in range(3):
            if not valid[i]:
                continue
            si, zi = s_abs[i], z_hit[i]
            pred = mem.line(si, window, p.slope_max)
            b = 0.0 if pred is None else pred[1]
            # range change per metre of depth residual along this beam (ray vs line);
            # floored so that a grazing beam is judged by at most 4x its depth residual
            den = math.sin(phi[i]) - b * math.cos(phi[i])
            den = den if den > GRAZING else GRAZING
            ok = pred is None or abs(zi - pred[0]) / den <= base + p.outlier_slope * pred[2]
            history = [h for h in (self._rejected[i] or ()) if ping - h[0] <= CONFIRM_PINGS]
            if not ok:
                # a real change of the seabed repeats, a multipath spike does not: count
                # the rejected returns of this beam in the last pings that agree with this one
                agree = sum(1 for _, sc, zc in history if abs(zi - zc - b * (si - sc)) / den <= base)
                ok = agree >= (p.outlier_confirm_closer if zi < pred[0] else p.outlier_confirm)
                if ok:   # confirmed: the stored points near here that contradict it are stale
                    mem.forget_near(si, zi, b, den, base, window)
            if ok:
                accepted.append(i)
                self._rejected[i] = None
            else:
                self.rejected += 1
                self._rejected[i] = history + [(ping, si, zi)]
        return accepted

    def altitude(self, s: float, phi: float, phi2: float, z: float, h: float) -> float:
        """The altitude at along-track position ``s`` and depth ``z`` when the
        beam that gave ``h`` (at ``phi = alpha - theta``) is slanted: what the
        middle beam (at ``phi2``) would have measured, from the memory's line
        through the accepted hit points around the vehicle (earlier
        forward-beam hits), if they cover it; else ``h``."""
        if abs(phi - 0.5 * math.pi) <= SLANTED:
            return h
        mem = self.memory.line(s, self.p.outlier_window, self.p.slope_max)
        if mem is not None and mem[2] <= MEMORY_EXTRAPOLATION:
            den = math.sin(phi2) - mem[1] * math.cos(phi2)
            if den > GRAZING and mem[0] > z:
                return (mem[0] - z) / den * math.sin(phi2)
        return h


class StuckBeamCheck:
    """A range that repeats bit for bit for ``stuck_pings - 1`` pings while
    the vehicle's depth or pitch changed, or while another beam accepted on
    both pings changed its range, is stuck.

    For the seabed estimator (:meth:`hold`) the hits of a repeated range are
    held back until the beam's range changes (then they are released, late)
    and dropped when the beam is found stuck: a frozen range placed with the
    poses of later pings puts its hits up to a metre off the seabed once the
    pitch changes, and the fit would keep them for ``fit_memory``."""

    def __init__(self, stuck_pings: int):
        self.stuck_pings = stuck_pings
        self.reset()

    def reset(self) -> None:
        self._last_d = [None, None, None]     # per beam: previous valid range
        self._same = [0, 0, 0]                # per beam: pings with an exactly repeated range
        self._acc_prev = set()                # beams accepted on the previous ping
        self._pose_prev = (None, None)        # (z, theta) at the previous ping
        self._held = [[], [], []]             # per beam: hits of its repeated range, held back
        self._moved = False                   # the vehicle's depth or pitch changed since the last ping
        self.rejected = 0

    def filter(self, d, valid, accepted: List[int], z: float, theta: float) -> List[int]:
        """``accepted`` (beam indices that passed so far) without the stuck
        beams; ``valid`` per beam, ``d`` the ranges of this ping."""
        prev_acc, (pz, pth) = self._acc_prev, self._pose_prev
        moved = pz is not None and (abs(z - pz) > STUCK_POSE_Z or abs(theta - pth) > STUCK_POSE_THETA)
        changed = [i in accepted and i in prev_acc and d[i] != self._last_d[i] for i in range(3)]
        for i in range(3):
            if not valid[i]:
                continue
            if self._last_d[i] is not None and d[i] == self._last_d[i] \
                    and (moved or any(changed[j] for j in range(3) if j != i)):
                self._same[i] += 1
            else:
                self._same[i] = 0
            self._last_d[i] = d[i]
        self._acc_prev, self._pose_prev, self._moved = set(accepted), (z, theta), moved
        if self.stuck_pings >= 2:
            for i in [i for i in accepted if self._same[i] >= self.stuck_pings - 1]:
                accepted.remove(i)
                self.rejected += 1
                self._held[i] = []
        return accepted

    def hold(self, hits: list):
        """``(now, late)``: of this ping's hits ``(i, X, Y, Z, phi)`` (after
        :meth:`filter`) those of beams whose range did not repeat while the
        vehicle moved, and the held-back hits of those beams from earlier
        pings; such a repeated range's hit is held back."""
        if self.stuck_pings < 2:
            return hits, []
        now, late = [], []
        for h in hits:
            i = h[0]
            if self._same[i] >= 1 and self._moved:
                self._held[i].append(h)
            else:
                now.append(h)
                if self._held[i]:
                    late.extend(self._held[i])
                    self._held[i] = []
        return now, late
