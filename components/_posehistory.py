"""A short history of sampled vehicle poses, interpolated at an earlier time.

The echo sounders ping a little before the reading is delivered (latency and
two-way travel time, ``docs/seabed_and_sounders.md`` section 4), and the
seabed estimator places a late reading with the pose of its ping time. Both
see the pose only at their own 2 Hz communication points; between two
samples the pose is interpolated linearly (heading along the shorter arc).
Over one 0.5 s ping period the error of that is of order a·T²/8: about
3 mm of depth for 0.1 m/s² of vertical acceleration and 3 mrad of pitch for
0.1 rad/s², small against a 0.15 s latency's 0.3 m of travel at 2 m/s.
Before the first sample the first pose is used (the vehicle is taken to have
been there).
"""
from __future__ import annotations

import math

__all__ = ["PoseHistory", "HISTORY_LENGTH"]

#: Samples kept: at 2 Hz, 8 s of poses (latencies are limited to less).
HISTORY_LENGTH = 16
_TWO_PI = 2.0 * math.pi


class PoseHistory:
    """Poses ``(x, y, z, theta, psi)`` at increasing times, newest last, in a
    fixed ring of :data:`HISTORY_LENGTH` slots (no allocation per sample)."""

    __slots__ = ("_t", "_p", "_n", "_k")

    def __init__(self):
        self._t = [0.0] * HISTORY_LENGTH
        self._p = [(0.0, 0.0, 0.0, 0.0, 0.0)] * HISTORY_LENGTH
        self._n = 0      # samples stored (at most HISTORY_LENGTH)
        self._k = -1     # slot of the newest

    def clear(self) -> None:
        self._n = 0
        self._k = -1

    def add(self, t: float, pose: tuple) -> None:
        """Store the pose at time ``t`` (s; not earlier than the last one)."""
        k = self._k = (self._k + 1) % HISTORY_LENGTH
        self._t[k] = t
        self._p[k] = pose
        if self._n < HISTORY_LENGTH:
            self._n += 1

    def at(self, t: float) -> tuple:
        """The pose at time ``t``: linear between the samples around it, the
        oldest before the first, the newest after the last."""
        n, k = self._n, self._k
        if n == 0:
            raise ValueError("no pose stored")
        ts, ps = self._t, self._p
        if t >= ts[k]:
            return ps[k]
        newer = k
        for i in range(1, n):
            older = (k - i) % HISTORY_LENGTH
            if ts[older] <= t:
                t0, t1 = ts[older], ts[newer]
                if t1 <= t0:
                    return ps[newer]
                return _lerp(ps[older], ps[newer], (t - t0) / (t1 - t0))
            newer = older
        if n == HISTORY_LENGTH:
            raise ValueError(f"pose at t={t!r} s is older than the {HISTORY_LENGTH} samples kept "
                             "(latency longer than the history at this rate)")
        return ps[newer]   # before the first sample


def _lerp(a: tuple, b: tuple, w: float) -> tuple:
    dpsi = (b[4] - a[4] + math.pi) % _TWO_PI - math.pi
    return (a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]),
            a[3] + w * (b[3] - a[3]), a[4] + w * dpsi)
