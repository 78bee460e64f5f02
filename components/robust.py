"""Robust-fit helpers shared by the extractor's two outlier gates (the
slope method's Theil-Sen line, ``components.extractor``, and the seabed
estimator's fit, ``components.seabed_estimator``).
"""
from __future__ import annotations

import functools

import numpy as np

__all__ = ["median", "theil_sen_line", "GRAZING", "CONFIRM_PINGS", "MIN_LINE_POINTS"]

#: Floor of the range sensitivity sin(phi) - b cos(phi) of an outlier gate: a
#: beam grazing the seabed is judged by at most 4x its depth residual.
GRAZING = 0.25
#: Rejected returns older than this many pings do not confirm a new one.
CONFIRM_PINGS = 4
#: Fewest points a Theil-Sen line is fitted to (with fewer there is no basis
#: for a judgement and the gate accepts).
MIN_LINE_POINTS = 5


def median(v):
    """Median of a sequence (the mean of the two middle values for an even count)."""
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def _sorted_median(v: np.ndarray) -> float:
    """:func:`median` of a 1-D array of at least one value (a stable sort, as
    ``sorted`` is); sorts ``v`` in place (callers pass a temporary)."""
    v.sort(kind="stable")
    n = v.size
    return float(v[n // 2]) if n % 2 else 0.5 * (float(v[n // 2 - 1]) + float(v[n // 2]))


@functools.lru_cache(maxsize=64)
def _pairs(n: int):
    """Index arrays ``(i, j)`` of the pairs ``i < j`` of ``n`` points."""
    return np.triu_indices(n, 1)


def theil_sen_line(x, z, slope_max):
    """Theil-Sen line ``z = z0 + b x`` through the points ``(x[k], z[k])``
    (sequences or float arrays):
    ``b`` the median of the pairwise slopes (pairs at least 0.2 m apart;
    clipped to ``+-slope_max``; 0 without such pairs), ``z0`` the median of
    ``z - b x``. About a quarter of the points can be outliers without
    tilting it. ``None`` with fewer than :data:`MIN_LINE_POINTS` points.
    The result does not depend on the order of the points."""
    n = len(x)
    if n < MIN_LINE_POINTS:
        return None
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    i, j = _pairs(n)
    dx = x[j] - x[i]
    far = np.abs(dx) > 0.2
    slopes = (z[j] - z[i])[far] / dx[far]
    b = _sorted_median(slopes) if slopes.size else 0.0
    b = slope_max if b > slope_max else (-slope_max if b < -slope_max else b)
    return _sorted_median(z - b * x), b
