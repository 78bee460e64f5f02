"""The paper method's memory of hit points and the checks on new returns
(``components.extractor``, ``method = 0``): what the extractor adds to the
paper's eq 6-9 when its options are on.

* :class:`TrackMemory` -- a ring buffer of hit points ``(S_j, z_j)`` in
  along-track coordinates (``S`` dead-reckoned by the extractor): the
  seabed line near a position (the outlier gate's prediction) and the
  preview's safety envelope over the points ahead;
* :class:`OutlierGate` -- the range-residual gate against that line, with
  confirmation of a repeated change;
* :class:`StuckBeamCheck` -- rejects a beam whose range repeats bit for bit
  while the geometry changed.

The rules are stated in the extractor's module docstring and in
``docs/reliability.md``. The buffer is bounded (:data:`CAPACITY`) and kept in
preallocated numpy arrays; a query is a handful of vectorised operations
over it, not a Python loop, and its result is the same to the last bit as
the scalar rule it implements (same elementwise operations, ties broken by
buffer slot as a scalar scan would).
"""
from __future__ import annotations

import math
from typing import List, Optional, Tuple

import numpy as np

from .robust import CONFIRM_PINGS, GRAZING, theil_sen_line

__all__ = ["TrackMemory", "OutlierGate", "StuckBeamCheck", "CAPACITY", "FIT_POINTS"]

#: Hit points kept (3 per ping: 64 pings, 32 s at 2 Hz).
CAPACITY = 192
#: Points (nearest along track) the gate's line is fitted to.
FIT_POINTS = 15
#: Stuck check: a change of depth (m) or pitch (rad) between pings after which
#: a real range cannot repeat bit for bit.
STUCK_POSE_Z = 1e-4
STUCK_POSE_THETA = 1e-6


class TrackMemory:
    """Ring buffer of accepted hit points in along-track coordinates.

    Slot ``j < n`` holds along-track position ``S[j]`` (m; ``inf`` once
    forgotten: never selected again until the slot is reused) and seabed
    depth ``Z[j]`` (m)."""

    def __init__(self):
        self.S = np.zeros(CAPACITY)
        self.Z = np.zeros(CAPACITY)
        self.reset()

    def reset(self) -> None:
        self.n = 0
        self._i = 0

    def store(self, s_abs: float, z: float) -> None:
        i = self._i
        self.S[i] = s_abs
        self.Z[i] = z
        self._i = (i + 1) % CAPACITY
        if self.n < CAPACITY:
            self.n += 1

    def line(self, s_abs: float, window: float, slope_max: float) -> Optional[Tuple[float, float, float]]:
        """Seabed line near along-track position ``s_abs`` (m): a Theil-Sen
        line (median of pairwise slopes, clipped to ``slope_max``) through the
        (at most :data:`FIT_POINTS`) stored points nearest along track among
        those within ``window`` of the stored point nearest to ``s_abs``, so
        that a few bad points cannot tilt it and a point beyond the seabed
        seen so far is judged by extrapolating it.

        Returns ``(z0, b, extra)``: the fitted depth at ``s_abs`` (m), the
        depth slope ``dz/dS`` (positive = deeper ahead) and the distance (m)
        from ``s_abs`` to the span of the points used (0 inside it); ``None``
        when no stored point lies within ``window`` or with fewer than five
        points (no basis for a judgement)."""
        n = self.n
        if n == 0:
            return None
        S = self.S[:n]
        x = S - s_abs                       # along track from s_abs, of every stored point
        dist = np.abs(x)
        # window centre: the stored point nearest to s_abs (the first slot on a tie)
        centre = float(S[dist.argmin()])
        if abs(centre - s_abs) > window:
            return None
        sel = (np.abs(S - centre) <= window).nonzero()[0]
        if sel.size > FIT_POINTS:   # the points nearest along track (the first slots on a tie)
            sel = sel[dist[sel].argsort(kind="stable")[:FIT_POINTS]]
        x = x[sel]
        fit = theil_sen_line(x, self.Z[sel], slope_max)
        if fit is None:
            return None
        xs = x.tolist()
        lo, hi = min(xs), max(xs)
        extra = lo if lo > 0.0 else (-hi if hi < 0.0 else 0.0)
        return fit[0], fit[1], extra

    def forget_near(self, s_abs: float, z_new: float, b: float, den: float, tol: float, window: float) -> None:
        """Forget the stored points within ``window`` of ``s_abs`` whose
        range residual against the line through ``(s_abs, z_new)`` of depth
        slope ``b`` exceeds ``tol`` (the seabed changed there)."""
        n = self.n
        x = self.S[:n] - s_abs
        near = ((x >= -window) & (x <= window)).nonzero()[0]   # forgotten points (inf) are not near
        x = x[near]
        bad = near[np.abs(self.Z[near] - z_new - b * x) / den > tol]
        self.S[bad] = math.inf

    def envelope(self, s0: float, horizon: float, tan_climb: float) -> Optional[float]:
        """``min_j (z_j + tan_climb (S_j - s0))`` over the stored points with
        ``0 <= S_j - s0 <= horizon`` (m); ``None`` when there is none."""
        rel = self.S[:self.n] - s0
        m = rel >= 0.0
        m &= rel <= horizon
        rel *= tan_climb
        rel += self.Z[:self.n]
        best = float(np.minimum.reduce(rel, where=m, initial=math.inf))
        return None if best == math.inf else best


class OutlierGate:
    """Accepts or rejects each new hit point against the line through the
    accepted points stored near it (extractor module docstring).

    ``params``: the extractor's parameters (``outlier_*``, ``slope_max``)."""

    def __init__(self, params, memory: TrackMemory):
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


class StuckBeamCheck:
    """A range that repeats bit for bit for ``stuck_pings - 1`` pings while
    the vehicle's depth or pitch changed, or while another beam accepted on
    both pings changed its range, is stuck."""

    def __init__(self, stuck_pings: int):
        self.stuck_pings = stuck_pings
        self.reset()

    def reset(self) -> None:
        self._last_d = [None, None, None]     # per beam: previous valid range
        self._same = [0, 0, 0]                # per beam: pings with an exactly repeated range
        self._acc_prev = set()                # beams accepted on the previous ping
        self._pose_prev = (None, None)        # (z, theta) at the previous ping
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
        self._acc_prev, self._pose_prev = set(accepted), (z, theta)
        if self.stuck_pings >= 2:
            for i in [i for i in accepted if self._same[i] >= self.stuck_pings - 1]:
                accepted.remove(i)
                self.rejected += 1
        return accepted
