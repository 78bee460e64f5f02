"""Constants shared by the extractor's two outlier gates (the slope
method's gate against a Theil-Sen line, ``components.extractor.gate`` and
``components.extractor.memory``, and the seabed estimator's gate against its
fit, ``components.extractor.fit``), and the median they are defined with.
"""
from __future__ import annotations

__all__ = ["median", "GRAZING", "CONFIRM_PINGS", "MIN_LINE_POINTS", "FREE_RAY_RADIUS"]

#: Floor of the range sensitivity sin(phi) - b cos(phi) of an outlier gate: a
#: beam grazing the seabed is judged by at most 4x its depth residual.
GRAZING = 0.25
#: Rejected returns older than this many returns of their beam do not confirm a new one (a ping
#: without a return of that beam, a dropout, is no evidence either way and does not count).
CONFIRM_PINGS = 4
#: A held closer return (the seabed estimator's E3b) that a later ray passed
#: within this distance (m), ending more than the gate's threshold beyond it,
#: was not solid: the vehicle climbs seabed features, not objects under a
#: metre across (the next ray of the same beam passes u T tan(alpha - theta),
#: 0.6-0.9 m at 2-3 m/s, from the previous one's hits).
FREE_RAY_RADIUS = 1.0
#: Fewest points a Theil-Sen line is fitted to (with fewer there is no basis
#: for a judgement and the gate accepts).
MIN_LINE_POINTS = 5


def median(v):
    """Median of a sequence (the mean of the two middle values for an even count)."""
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])
