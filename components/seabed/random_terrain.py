"""Seeded random Gaussian seabeds (terrain string ``random<n>:<seed>``), the Monte Carlo study's terrains.

:func:`random_gaussian_seabed` draws ``n`` Gaussian features (paper eq 23)
with heights, widths and positions from :data:`RANDOM_RANGES`, ranges around
the paper's Table 3, from numpy's PCG64 stream: the same seed gives the same
seabed on every platform.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .analytic import TABLE3_BASE_DEPTH, GaussianFeature, GaussianSeabed
from .base import SeabedError

__all__ = ["RandomRanges", "RANDOM_RANGES", "RANDOM_MAX_FEATURES", "random_gaussian_seabed"]

class RandomRanges(NamedTuple):
    """Ranges of the features of a random Gaussian seabed (all uniform).

    Positions are drawn relative to a reference line (the Table 3 mission's
    start-goal diagonal by default): an along-line fraction in [0, 1] and a
    signed perpendicular offset, so every seabed has its features where the
    vehicle goes, as Table 3 has.
    """

    height: tuple[float, float]      #: feature height h (m, raises the seabed)
    sigma: tuple[float, float]       #: width σ (m), the paper's Cov
    offset: tuple[float, float]      #: perpendicular distance from the line (m)
    line_start: tuple[float, float]  #: (x, y) of the line's start (m)
    line_end: tuple[float, float]    #: (x, y) of the line's end (m)
    base_depth: float                #: depth far from all features (m)


#: Ranges around Table 3's (components.seabed.TABLE3): heights 15-26 m and
#: widths 35-120 m are Table 3's own extremes; Table 3's centres lie 0-283 m
#: from the mission diagonal (-400, -400) -> (400, 400) (GF4, GF6 on it, GF1
#: and GF2 283 m off), so centres are drawn uniformly along that diagonal and
#: uniformly within ±283 m of it. Base depth as Table 3 (100 m).
RANDOM_RANGES = RandomRanges(height=(15.0, 26.0), sigma=(35.0, 120.0),
                             offset=(-400.0 * math.sqrt(0.5), 400.0 * math.sqrt(0.5)),
                             line_start=(-400.0, -400.0), line_end=(400.0, 400.0),
                             base_depth=TABLE3_BASE_DEPTH)
#: Largest number of features a ``random<n>:<seed>`` string may ask for.
RANDOM_MAX_FEATURES = 50
_RANDOM_SEED_MAX = 2 ** 63 - 1


def random_gaussian_seabed(seed: int, n: int = 7,
                           ranges: RandomRanges = RANDOM_RANGES) -> GaussianSeabed:
    """A seeded random sum of ``n`` Gaussian features (eq 23).

    The generator is ``numpy.random.Generator(PCG64(seed))``; it draws, in
    this order, ``n`` along-line fractions U(0, 1), ``n`` perpendicular
    offsets U(offset), ``n`` heights U(height) and ``n`` widths U(sigma).
    A feature at fraction f and offset o sits at
    ``start + f·(end − start) + o·n̂`` with n̂ the unit normal of the line
    rotated +90° (towards +y for a line along +x). Same seed, same seabed,
    on every platform (numpy's PCG64 stream and uniform transform are
    stable). Features are named ``R1`` … ``Rn``; the seabed is named
    ``random<n>:<seed>``.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) \
            or not 0 <= int(seed) <= _RANDOM_SEED_MAX:
        raise SeabedError(f"random seabed: seed={seed!r} must be an integer in [0, 2**63 - 1]")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) \
            or not 1 <= int(n) <= RANDOM_MAX_FEATURES:
        raise SeabedError(f"random seabed: n={n!r} features must be an integer in "
                          f"[1, {RANDOM_MAX_FEATURES}]")
    seed, n = int(seed), int(n)
    (xa, ya), (xb, yb) = ranges.line_start, ranges.line_end
    length = math.hypot(xb - xa, yb - ya)
    if not length > 0.0:
        raise SeabedError("random seabed: line_start and line_end must differ")
    tx, ty = (xb - xa) / length, (yb - ya) / length
    nx, ny = -ty, tx
    rng = np.random.Generator(np.random.PCG64(seed))
    frac = rng.uniform(0.0, 1.0, n)
    off = rng.uniform(*ranges.offset, n)
    height = rng.uniform(*ranges.height, n)
    sigma = rng.uniform(*ranges.sigma, n)
    feats = [GaussianFeature(f"R{k + 1}",
                             x=float(xa + frac[k] * (xb - xa) + off[k] * nx),
                             y=float(ya + frac[k] * (yb - ya) + off[k] * ny),
                             height=float(height[k]), sigma=float(sigma[k]))
             for k in range(n)]
    return GaussianSeabed(ranges.base_depth, feats, name=f"random{n}:{seed}")
