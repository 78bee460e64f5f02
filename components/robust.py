"""Robust-fit helpers shared by the extractor's two outlier gates (the
slope method's Theil-Sen line, ``components.extractor``, and the seabed
estimator's fit, ``components.seabed_estimator``).
"""
from __future__ import annotations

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
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def theil_sen_line(pts, slope_max):
    """Theil-Sen line ``z = z0 + b x`` through ``[(x, z), ...]``: ``b`` the
    median of the pairwise slopes (pairs at least 0.2 m apart; clipped to
    ``+-slope_max``; 0 without such pairs), ``z0`` the median of ``z - b x``.
    About a quarter of the points can be outliers without tilting it.
    ``None`` with fewer than :data:`MIN_LINE_POINTS` points."""
    n = len(pts)
    if n < MIN_LINE_POINTS:
        return None
    slopes = [(pts[j][1] - pts[i][1]) / (pts[j][0] - pts[i][0])
              for i in range(n) for j in range(i + 1, n) if abs(pts[j][0] - pts[i][0]) > 0.2]
    b = median(slopes) if slopes else 0.0
    b = slope_max if b > slope_max else (-slope_max if b < -slope_max else b)
    return median([zj - b * x for x, zj in pts]), b
