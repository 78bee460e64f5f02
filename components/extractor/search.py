"""Bottom search: the depth command while the sounders have not yet seen the
seabed (a start beyond their range), as survey AUVs descend to acquire the
bottom before terrain following.

The vehicle descends at a bounded vertical rate ``w`` until the extractor
has bottom lock; then the normal command takes over. No return on any beam
means no seabed within the sounders' range (their blanking distance is
shorter than the hull radius), so the descent is safe as long as the
vehicle can still stop it after the bottom comes into view.

Safe rate (flat seabed, vertical plane). Descending on a path angle
``gamma = asin(w / u)`` with the nose down by about ``gamma``, the middle
beam first returns at an altitude ``R cos(gamma)`` (``R``: the sounders'
range_max). In the worst case that altitude is crossed just after a ping and
the descent command ends :data:`LOCK_PINGS` pings later, each ``T`` seconds
apart (the estimator holds level from the first return, D10, so this is on
the safe side): at ``R cos(gamma) - w T (1 + LOCK_PINGS)``. From there the vehicle levels out
on its pull-out curvature ``kappa = k u`` (``k``: the curvature gain of the
climb envelope and the controller's pull-out limit, D18/D19), losing
``(1 - cos(gamma)) / kappa`` of altitude. The search rate is the largest
``w`` with

    R cos(gamma) - w T (1 + LOCK_PINGS) - (1 - cos(gamma)) / (k u) >= h_d / 2      (S1)

(found by bisection; the left side falls with ``w``), and never above the
nominal ``search_descent_rate`` nor ``u sin(SEARCH_PATH_MAX)``. With the
mission's values (h_d = 10 m, u = 2 m/s, T = 0.5 s, k = 0.015 s/m^2) S1 allows
1.44 m/s with R = 25 m and 0.96 m/s with R = 12 m, so the nominal 0.5 m/s
binds; S1 binds where the range barely covers h_d / 2 and the pull-out (at
0.5 m/s with R = 9 m: 0.115 m/s, below the 15 deg path's 0.129 m/s); with R <= h_d / 2 it allows nothing
and the vehicle does not search (``tfcosim run`` refuses a range_max not
above h_d anyway).

Nominal rate 0.5 m/s (the mission's ``search_descent_rate``): the order of
the dive rates of survey AUVs, a 14.5 deg path at the mission's 2 m/s.
"""
from __future__ import annotations

import math

__all__ = ["LOCK_PINGS", "SEARCH_PATH_MAX", "SEARCH_CONFIRM_PINGS", "ACQUIRE_POINTS", "safe_search_rate",
           "search_rate", "BottomSearch"]

#: Pings after the first return that S1 allows for the descent to stop (lock came at the third
#: ping with returns; since D10 the estimator holds level from the first return until its
#: lock on ACQUIRE_POINTS points, so S1 is on the safe side).
LOCK_PINGS = 2
#: Steepest search path (rad): 15 deg, half the mission's 30 deg pitch limit,
#: so the descent leaves the controller pitch authority to spare.
SEARCH_PATH_MAX = math.radians(15.0)
#: Consecutive pings without any return (before the first lock) that start
#: the search: one lost ping at the start is a dropout, not a missing bottom.
SEARCH_CONFIRM_PINGS = 2
#: The estimator's first bottom lock waits for a fit of this many points (D10): with range
#: noise outlier_sigma = 0.5 m the depth under the vehicle of a line through 8 points
#: scatters about 0.2 m, inside the +-0.25 m settling band; from 3 points (MIN_POINTS) 0.4 m.
ACQUIRE_POINTS = 8


def _margin(w: float, u: float, range_max: float, h_d: float, ping_period: float, curvature_gain: float) -> float:
    """Left side minus right side of (S1) (m) for the rate ``w``."""
    cg = math.sqrt(max(1.0 - (w / u) ** 2, 0.0))
    return (range_max * cg - w * ping_period * (1 + LOCK_PINGS) - (1.0 - cg) / (curvature_gain * u)
            - 0.5 * h_d)


def safe_search_rate(u: float, range_max: float, h_d: float, ping_period: float, curvature_gain: float) -> float:
    """The largest descent rate (m/s) that satisfies (S1), at most ``u``; 0
    when not even a standstill does (range too short for the altitude)."""
    if u <= 0.0 or curvature_gain <= 0.0 or _margin(0.0, u, range_max, h_d, ping_period, curvature_gain) < 0.0:
        return 0.0
    if _margin(u, u, range_max, h_d, ping_period, curvature_gain) >= 0.0:
        return u
    lo, hi = 0.0, u
    for _ in range(50):           # to 1e-15 of u
        mid = 0.5 * (lo + hi)
        if _margin(mid, u, range_max, h_d, ping_period, curvature_gain) >= 0.0:
            lo = mid
        else:
            hi = mid
    return lo


def search_rate(nominal: float, u: float, range_max: float, h_d: float, ping_period: float,
                curvature_gain: float) -> float:
    """The search's descent rate (m/s): the nominal rate, bounded by the
    15 deg path and by (S1)."""
    if nominal <= 0.0 or u <= 0.0:
        return 0.0
    return min(nominal, u * math.sin(SEARCH_PATH_MAX),
               safe_search_rate(u, range_max, h_d, ping_period, curvature_gain))


class BottomSearch:
    """The search's state and depth command. Before the first bottom lock
    (:meth:`lock`), after :data:`SEARCH_CONFIRM_PINGS` pings in a row without
    any return (:meth:`observe`), the command is a ramp descending at the
    search rate ``w`` from the depth where the search began:
    ``z_d = min(z_prev, z) + w dt`` (m) with ``z_d_rate = w`` (the
    controller's feed-forward). The ``min`` keeps the command at most one
    ping's descent below the vehicle, so it never runs away from a vehicle
    that lags."""

    def __init__(self, nominal: float, range_max: float, h_d: float, curvature_gain: float):
        self.nominal, self.range_max, self.h_d, self.k = nominal, range_max, h_d, curvature_gain
        self.reset()

    def reset(self) -> None:
        self._z_d = None
        self._locked = False      # bottom lock at least once since the start
        self._blind = 0           # pings in a row without any return
        self.near = False         # before the first lock: a return showed the seabed nearer than h_d / 2

    def observe(self, returns: bool, d=(), idx=(), alpha=(), theta: float = 0.0) -> None:
        """One ping: did any beam return? Before the first lock, the ranges
        ``d`` of the beams ``idx`` (installed at ``alpha``, pitch ``theta``)
        tell whether the seabed is nearer than h_d / 2 (:attr:`near`)."""
        self._blind = 0 if returns else self._blind + 1
        if not self._locked:
            self.near = any(d[i] * math.sin(alpha[i] - theta) < 0.5 * self.h_d for i in idx)

    @property
    def locked(self) -> bool:
        """Bottom lock at least once since the start."""
        return self._locked

    def lock(self) -> None:
        """The extractor has bottom lock: no search from now on."""
        self._locked = True

    def command(self, z: float, u: float, dt: float):
        """``(z_d, z_d_rate)`` for this ping (m, m/s), or None when there is
        no search now (locked, returns seen, off, or S1 allows no rate)."""
        if self._locked or self._blind < SEARCH_CONFIRM_PINGS or dt <= 0.0:
            return None
        w = search_rate(self.nominal, u, self.range_max, self.h_d, dt, self.k)
        if w <= 0.0:
            return None
        prev = z if self._z_d is None else self._z_d
        self._z_d = min(prev, z) + w * dt
        return self._z_d, w
