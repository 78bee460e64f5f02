"""The along-track profile seabed of the speed and installation-angle studies.

``Profile2D``: depth depends on x (north) only. It is built from smoothed
slope corners (softplus) and tanh steps, so depth, slope and curvature are
analytic and continuous; the designed profile (:data:`PROFILE2D_SEGMENTS`:
flat start, gentle rise and fall, a 22° ridge, a 20° V-canyon, a 6 m step)
is 1200 m long. The curvature bound the ray cast steps with is binned along
x (:meth:`Profile2D.curvature_bound`), so rays far from the ridge, canyon
and step take long safe steps.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from .base import Seabed, SeabedError, finite_number

__all__ = ["ProfileSegment", "ProfileCorner", "ProfileStep", "Profile2D", "PROFILE2D_LENGTH",
           "PROFILE2D_BASE_DEPTH", "PROFILE2D_SEGMENTS", "PROFILE2D_CORNERS", "PROFILE2D_STEPS"]


# ---------------------------------------------------------------------------
# 2-D along-track profile
# ---------------------------------------------------------------------------
class ProfileSegment(NamedTuple):
    """One documented stretch of the along-track profile (x north, m)."""

    x_start: float
    x_end: float
    kind: str
    description: str


class ProfileCorner(NamedTuple):
    """A smoothed change of the along-track slope.

    At ``x`` (m) the slope ``∂depth/∂x`` changes by ``slope_change``
    (positive = the seabed starts falling away more steeply), spread over
    a softplus of half-width ``width`` (m).
    """

    x: float
    slope_change: float
    width: float


class ProfileStep(NamedTuple):
    """A tanh-smoothed rise of the seabed by ``rise`` (m) centred at ``x``.

    ``depth −= rise/2 · (1 + tanh((x − x_s)/width))``: 76 % of the rise
    lies within ``|x − x_s| < width``, 10–90 % over ``2.197·width``.
    """

    x: float
    rise: float
    width: float


#: Depth of the flat parts of the profile before the final step (m).
PROFILE2D_BASE_DEPTH = 100.0
#: Length of the designed profile (m); the vehicle runs north from x = 0.
PROFILE2D_LENGTH = 1200.0

_GENTLE_SLOPE = math.tan(math.radians(3.0))
_RIDGE_SLOPE = math.tan(math.radians(22.0))
_RIDGE_HEIGHT = 20.0
_RIDGE_FLANK = _RIDGE_HEIGHT / _RIDGE_SLOPE          # 49.50 m
_RIDGE_TOP = 20.0
_CANYON_SLOPE = math.tan(math.radians(20.0))
_CANYON_DEPTH = 15.0
_CANYON_FLANK = _CANYON_DEPTH / _CANYON_SLOPE        # 41.21 m
_STEP_RISE = 6.0
_STEP_WIDTH = 1.5

_X_GENTLE = 150.0
_X_RIDGE = 520.0
_X_RIDGE_END = _X_RIDGE + 2 * _RIDGE_FLANK + _RIDGE_TOP
_X_CANYON = 720.0
_X_CANYON_END = _X_CANYON + 2 * _CANYON_FLANK
_X_STEP = 950.0

#: Slope corners of the design (x, slope change, smoothing half-width).
PROFILE2D_CORNERS: tuple[ProfileCorner, ...] = (
    ProfileCorner(_X_GENTLE, -_GENTLE_SLOPE, 10.0),
    ProfileCorner(_X_GENTLE + 150.0, 2 * _GENTLE_SLOPE, 10.0),
    ProfileCorner(_X_GENTLE + 300.0, -_GENTLE_SLOPE, 10.0),
    ProfileCorner(_X_RIDGE, -_RIDGE_SLOPE, 4.0),
    ProfileCorner(_X_RIDGE + _RIDGE_FLANK, _RIDGE_SLOPE, 4.0),
    ProfileCorner(_X_RIDGE + _RIDGE_FLANK + _RIDGE_TOP, _RIDGE_SLOPE, 4.0),
    ProfileCorner(_X_RIDGE_END, -_RIDGE_SLOPE, 4.0),
    ProfileCorner(_X_CANYON, _CANYON_SLOPE, 3.0),
    ProfileCorner(_X_CANYON + _CANYON_FLANK, -2 * _CANYON_SLOPE, 3.0),
    ProfileCorner(_X_CANYON_END, _CANYON_SLOPE, 3.0),
)

#: Steps of the design (centre, rise, tanh half-width).
PROFILE2D_STEPS: tuple[ProfileStep, ...] = (
    ProfileStep(_X_STEP, _STEP_RISE, _STEP_WIDTH),
)

#: The documented segments (nominal, before smoothing of the corners).
PROFILE2D_SEGMENTS: tuple[ProfileSegment, ...] = (
    ProfileSegment(0.0, _X_GENTLE, "flat",
                   "flat start at 100 m so the vehicle settles"),
    ProfileSegment(_X_GENTLE, _X_GENTLE + 150.0, "gentle_up",
                   "3° rise over 150 m (to 92.5 m after smoothing)"),
    ProfileSegment(_X_GENTLE + 150.0, _X_GENTLE + 300.0, "gentle_down",
                   "3° fall over 150 m back to 100 m"),
    ProfileSegment(_X_GENTLE + 300.0, _X_RIDGE, "flat", "flat at 100 m"),
    ProfileSegment(_X_RIDGE, _X_RIDGE_END, "ridge",
                   "20 m ridge, 22° flanks of 49.5 m, 20 m flat top"),
    ProfileSegment(_X_RIDGE_END, _X_CANYON, "flat", "flat at 100 m"),
    ProfileSegment(_X_CANYON, _X_CANYON_END, "canyon",
                   "V-canyon 15 m deep (14.2 m after smoothing), 20° flanks"),
    ProfileSegment(_X_CANYON_END, _X_STEP - 4 * _STEP_WIDTH, "flat",
                   "flat at 100 m"),
    ProfileSegment(_X_STEP - 4 * _STEP_WIDTH, _X_STEP + 4 * _STEP_WIDTH, "step",
                   "6 m rise, tanh half-width 1.5 m (63° at its steepest)"),
    ProfileSegment(_X_STEP + 4 * _STEP_WIDTH, PROFILE2D_LENGTH, "flat",
                   "flat end at 94 m"),
)


def _softplus(t: float) -> float:
    """``log(1 + e^t)`` without overflow."""
    if t > 36.0:
        return t
    if t < -36.0:
        return math.exp(t)
    if t > 0.0:
        return t + math.log1p(math.exp(-t))
    return math.log1p(math.exp(t))


class Profile2D(Seabed):
    """Along-track profile: depth depends on x (north) only, y is ignored.

    ``depth(x) = base_depth + Σ_j (Δk_j w_j / 2) softplus(2(x − x_j)/w_j)
    − Σ_s (r_s / 2)(1 + tanh((x − x_s)/w_s))``

    Each corner term is a slope change ``Δk_j`` smoothed over ``w_j`` (its
    derivative is ``Δk_j · logistic(2(x − x_j)/w_j)``), so the depth is
    piecewise linear between corners up to smoothing, and depth, slope and
    curvature are analytic and continuous everywhere. Before the first
    corner the depth is exactly ``base_depth``; beyond the designed length
    it stays at its final value.

    Parameters
    ----------
    base_depth : float
        Depth of the flat start (m, positive down).
    corners : sequence of ProfileCorner
        Slope changes; default :data:`PROFILE2D_CORNERS`.
    steps : sequence of ProfileStep
        tanh steps; default :data:`PROFILE2D_STEPS`.
    segments : sequence of ProfileSegment
        Documentation table for plots; default :data:`PROFILE2D_SEGMENTS`.
    name : str
        Identifier.
    """

    _local_curvature = True
    _BIN = 1.0           # width (m) of the curvature-bound bins

    def __init__(self, base_depth: float = PROFILE2D_BASE_DEPTH,
                 corners: Sequence[ProfileCorner] = PROFILE2D_CORNERS,
                 steps: Sequence[ProfileStep] = PROFILE2D_STEPS,
                 segments: Sequence[ProfileSegment] = PROFILE2D_SEGMENTS,
                 name: str = "profile2d"):
        self.name = name
        self.base_depth = finite_number(name, "base_depth", base_depth)
        self.corners = tuple(ProfileCorner(*map(float, c)) for c in corners)
        self.steps = tuple(ProfileStep(*map(float, s)) for s in steps)
        self.segments = tuple(segments)
        for c in self.corners:
            if not c.width > 0.0:
                raise SeabedError(f"{name}: corner at x={c.x} needs width > 0")
        for st in self.steps:
            if not st.width > 0.0:
                raise SeabedError(f"{name}: step at x={st.x} needs width > 0")
        # scalar-loop tuples: (x_j, 2/w_j, Δk_j w_j/2, Δk_j)
        self._c = tuple((c.x, 2.0 / c.width, 0.5 * c.slope_change * c.width,
                         c.slope_change) for c in self.corners)
        # (x_s, 1/w_s, r_s/2, r_s/(2 w_s))
        self._s = tuple((s.x, 1.0 / s.width, 0.5 * s.rise, 0.5 * s.rise / s.width)
                        for s in self.steps)
        self._build_bounds()

    # -- evaluation ---------------------------------------------------------
    def depth(self, x: float, y: float = 0.0) -> float:
        d = self.base_depth
        for xj, inv, amp, _ in self._c:
            d += amp * _softplus((x - xj) * inv)
        for xs, inv, half, _ in self._s:
            d -= half * (1.0 + math.tanh((x - xs) * inv))
        return d

    def depth_and_gradient(self, x: float, y: float = 0.0):
        d = self.base_depth
        g = 0.0
        exp = math.exp
        for xj, inv, amp, dk in self._c:
            t = (x - xj) * inv
            if t > 36.0:
                d += amp * t
                g += dk
            elif t < -36.0:
                d += amp * exp(t)
            else:
                e = exp(-abs(t))
                if t > 0.0:
                    d += amp * (t + math.log1p(e))
                    g += dk / (1.0 + e)
                else:
                    d += amp * math.log1p(e)
                    g += dk * e / (1.0 + e)
        for xs, inv, half, slope in self._s:
            th = math.tanh((x - xs) * inv)
            d -= half * (1.0 + th)
            g -= slope * (1.0 - th * th)
        return d, g, 0.0

    def depth_array(self, x, y=0.0) -> np.ndarray:
        x = np.asarray(x, float)
        shape = np.broadcast_shapes(x.shape, np.shape(y))
        out = np.full(x.shape, self.base_depth)
        for xj, inv, amp, _ in self._c:
            out += amp * np.logaddexp(0.0, (x - xj) * inv)
        for xs, inv, half, _ in self._s:
            out -= half * (1.0 + np.tanh((x - xs) * inv))
        return np.broadcast_to(out, shape).copy()

    def curvature(self, x) -> np.ndarray:
        """``∂²depth/∂x²`` (1/m) at the points ``x`` (m)."""
        x = np.asarray(x, float)
        out = np.zeros(x.shape)
        for xj, inv, _, dk in self._c:
            sg = 0.5 * (1.0 + np.tanh(0.5 * (x - xj) * inv))   # logistic(t)
            out += dk * inv * sg * (1.0 - sg)
        for xs, inv, half, _ in self._s:
            th = np.tanh((x - xs) * inv)
            out += 2.0 * half * inv * inv * th * (1.0 - th * th)
        return out

    # -- bounds for the ray cast -------------------------------------------
    def _build_bounds(self) -> None:
        """Rigorous slope and curvature bounds, the latter binned along x.

        For every bin the bound is the sum over terms of each term's
        maximum |second derivative| over the bin, evaluated in closed form
        (each term's |f''| is unimodal in the distance from its centre, the
        tanh term's peaks at |u| = atanh(1/√3)).
        """
        xs_all = [c.x for c in self.corners] + [s.x for s in self.steps]
        wmax = max([c.width for c in self.corners] + [s.width for s in self.steps]
                   + [1.0])
        if xs_all:
            lo = math.floor(min(xs_all) - 40.0 * wmax)
            hi = math.ceil(max(xs_all) + 40.0 * wmax)
        else:
            lo, hi = -1.0, 1.0
        nb = int(math.ceil((hi - lo) / self._BIN))
        a = lo + self._BIN * np.arange(nb)
        b = a + self._BIN
        bound = np.zeros(nb)
        for xj, inv, _, dk in self._c:
            xc = np.clip(xj, a, b)                      # closest point to centre
            t = (xc - xj) * inv
            sg = 0.5 * (1.0 + np.tanh(0.5 * t))
            bound += abs(dk) * inv * sg * (1.0 - sg)
        u_pk = math.atanh(1.0 / math.sqrt(3.0))
        for xs, inv, half, _ in self._s:
            cand = [a, b]
            for pk in (xs - u_pk / inv, xs + u_pk / inv):
                cand.append(np.clip(pk, a, b))
            best = np.zeros(nb)
            for xc in cand:
                th = np.tanh((xc - xs) * inv)
                best = np.maximum(best, np.abs(2.0 * half * inv * inv * th * (1.0 - th * th)))
            bound += best
        # 1e-12 relative pad for the rounding of the bound itself
        self._bins = (bound * (1.0 + 1e-12) + 1e-15).tolist()
        self._bin_lo = lo
        self._nbins = nb
        self.max_curvature = float(max(self._bins))
        # slope bound: |depth'| on a fine grid plus curvature · half-spacing
        h = 0.05
        xg = np.arange(lo, hi + h, h)
        slope = np.zeros_like(xg)
        for xj, inv, _, dk in self._c:
            slope += dk * 0.5 * (1.0 + np.tanh(0.5 * (xg - xj) * inv))
        for xs, inv, half, _ in self._s:
            th = np.tanh((xg - xs) * inv)
            slope -= half * inv * (1.0 - th * th)
        self.max_slope = float(np.max(np.abs(slope)) + self.max_curvature * h / 2)

    def curvature_bound(self, xa, xb, ya=0.0, yb=0.0) -> float:
        if xa > xb:
            xa, xb = xb, xa
        i0 = int(math.floor((xa - self._bin_lo) / self._BIN))
        i1 = int(math.floor((xb - self._bin_lo) / self._BIN))
        n = self._nbins
        i0 = 0 if i0 < 0 else (n - 1 if i0 >= n else i0)
        i1 = 0 if i1 < 0 else (n - 1 if i1 >= n else i1)
        if i0 == i1:
            return self._bins[i0]
        return max(self._bins[i0:i1 + 1])

    def segment_at(self, x: float) -> ProfileSegment | None:
        """The documented segment containing ``x`` (m), or ``None``."""
        for seg in self.segments:
            if seg.x_start <= x < seg.x_end:
                return seg
        if self.segments and x == self.segments[-1].x_end:
            return self.segments[-1]
        return None
