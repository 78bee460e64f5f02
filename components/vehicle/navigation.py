"""The vehicle's navigation solution: the true pose plus the drift of INS/DVL
dead reckoning (``docs/navigation_and_currents.md``).

A survey AUV without acoustic positioning knows its position by integrating
its velocity over the ground (DVL bottom track) along its heading (INS or
compass). The error grows with the distance travelled; datasheets state it
as a fraction of the distance, 0.1–1 % (1σ or CEP) for INS/DVL systems
(Paull et al., "AUV navigation and localization: a review", IEEE J. Oceanic
Eng. 39(1), 2014, §II). Its parts (Jalving et al., "A toolbox of aiding
techniques for the HUGIN AUV integrated inertial navigation system", Oceans
2003) are modelled here:

* a **heading bias** b (``nav_heading_bias_deg``): ψ_nav = ψ + b, and the
  dead reckoning rotates every displacement by b;
* a **scale error** s of the distance travelled (DVL scale factor) and a
  **misalignment** ε (DVL-to-INS), constant over a mission, drawn from
  N(0, (f/√2)²) each (f = ``nav_drift_fraction``);
* a **random walk** w of the position, per axis N(0, q·Δℓ) over a stretch Δℓ
  of track, q = f²·:data:`RANDOM_WALK_LENGTH` (velocity noise integrated).

Over a step in which the vehicle moves by Δ = (Δx, Δy) over the ground
(length Δℓ = |Δ|), the position error e = (x_nav − x, y_nav − y) grows by

    Δe = ((1 + s)·R(b + ε) − I)·Δ + w                               (N1)

with R the rotation by an angle (clockwise from north, as ψ). On a straight
leg of length ℓ with b = 0 this gives E|e|² = f²ℓ²(1 + O(f²)) + 2qℓ: the
1σ (RMS) horizontal error is f·ℓ once ℓ ≫ 2·RANDOM_WALK_LENGTH (the test
checks the statistics over many seeds). ``nav_seed`` seeds a PCG64
generator; s and ε are its first two normals, the walk's normals come in
blocks of :data:`BLOCK` (one draw per block, none per step). With f = 0 and
b = 0 the navigation is the truth exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._params import ParameterError, check_finite, check_range, param

__all__ = ["NavigationParams", "Navigation", "RANDOM_WALK_LENGTH", "BLOCK"]

#: q / f² (m): the position random walk's variance per metre of track per
#: axis, relative to the drift fraction. 10 m makes the walk a tenth of the
#: error after 1 km of a straight leg (sqrt(2·10/1000) ≈ 0.14 of f·ℓ), the
#: share of velocity noise against scale and misalignment errors in
#: DVL-aided INS error budgets (Jalving et al. 2003).
RANDOM_WALK_LENGTH = 10.0
#: Normals drawn at a time for the random walk (two per step).
BLOCK = 1024
_FMI_INT_MAX = 2 ** 31 - 1


@dataclass(frozen=True)
class NavigationParams:
    """Drift of the navigation solution (FMU ``AuvDynamics``)."""

    nav_drift_fraction: float = param(0.0, "1", "1-sigma horizontal dead-reckoning error per "
                                      "distance travelled (scale error, misalignment, random walk)",
                                      "INS/DVL 0.1-1 % of distance (Paull et al. 2014); "
                                      "project default: perfect navigation (0)")
    nav_heading_bias_deg: float = param(0.0, "deg", "constant heading error of the navigation "
                                        "(also rotates the dead reckoning)",
                                        "INS/compass 0.05-1 deg; project default 0")
    nav_seed: int = param(0, "", "seed of the PCG64 generator of the drift",
                          "project default (any seed gives a reproducible run)")

    def __post_init__(self):
        check_range("nav_drift_fraction", self.nav_drift_fraction, 0.0, 0.2, False, False)
        check_finite("nav_heading_bias_deg", self.nav_heading_bias_deg)
        if abs(self.nav_heading_bias_deg) > 180.0:
            raise ParameterError("nav_heading_bias_deg", self.nav_heading_bias_deg,
                                 "must lie in [-180, 180]")
        if (isinstance(self.nav_seed, bool) or not isinstance(self.nav_seed, int)
                or not 0 <= self.nav_seed <= _FMI_INT_MAX):
            raise ParameterError("nav_seed", self.nav_seed, f"must be an integer in [0, {_FMI_INT_MAX}]")

    @property
    def active(self) -> bool:
        """False when the navigation is the truth."""
        return self.nav_drift_fraction > 0.0 or self.nav_heading_bias_deg != 0.0


class Navigation:
    """The navigation error of one mission, advanced with the true track.

    :meth:`update` takes the true position after each vehicle step and
    returns ``(x_nav, y_nav)``; :meth:`heading` adds the bias to ψ.
    """

    def __init__(self, params: NavigationParams, x0: float, y0: float):
        self.params = params
        self._bias = math.radians(params.nav_heading_bias_deg)
        self._q = params.nav_drift_fraction ** 2 * RANDOM_WALK_LENGTH
        self.reset(x0, y0)

    def reset(self, x0: float, y0: float) -> None:
        """Start a mission at the true position (x0, y0) with no error."""
        f = self.params.nav_drift_fraction
        self._rng = np.random.Generator(np.random.PCG64(self.params.nav_seed))
        s, eps = self._rng.standard_normal(2) * (f / math.sqrt(2.0)) if f > 0 else (0.0, 0.0)
        self.scale_error, self.misalignment = float(s), float(eps)
        rot = self._bias + self.misalignment
        # (1 + s) R(rot) - I, R clockwise from north in (north, east)
        self._m = ((1.0 + s) * math.cos(rot) - 1.0, -(1.0 + s) * math.sin(rot),
                   (1.0 + s) * math.sin(rot), (1.0 + s) * math.cos(rot) - 1.0)
        self._last = (x0, y0)
        self.error = (0.0, 0.0)
        self._block = np.empty(0)
        self._k = 0

    def _normals(self) -> tuple[float, float]:
        if self._k >= len(self._block):
            self._block = self._rng.standard_normal(BLOCK)
            self._k = 0
        k = self._k
        self._k = k + 2
        return float(self._block[k]), float(self._block[k + 1])

    def update(self, x: float, y: float) -> tuple[float, float]:
        """Advance the error over the step from the last position to the true
        (x, y) (eq N1); returns the navigation position."""
        dx, dy = x - self._last[0], y - self._last[1]
        self._last = (x, y)
        m = self._m
        ex = self.error[0] + m[0] * dx + m[1] * dy
        ey = self.error[1] + m[2] * dx + m[3] * dy
        if self._q > 0.0:
            sd = math.sqrt(self._q * math.hypot(dx, dy))
            n1, n2 = self._normals()
            ex += sd * n1
            ey += sd * n2
        self.error = (ex, ey)
        return x + ex, y + ey

    def course(self, vn: float, ve: float) -> float:
        """The navigation's course over the ground (rad, clockwise from north)
        for the true ground velocity (vn, ve): the direction of the velocity
        the dead reckoning integrates, ((1 + s) R(b + ε))·v."""
        m = self._m
        return math.atan2(ve + m[2] * vn + m[3] * ve, vn + m[0] * vn + m[1] * ve)

    def heading(self, psi: float) -> float:
        """The navigation heading (rad)."""
        return psi + self._bias

    def snapshot(self) -> list:
        """Everything :meth:`restore` needs, as JSON-able values."""
        return [list(self._last), list(self.error), self._rng.bit_generator.state,
                self._block.tolist(), self._k]

    def restore(self, snap) -> None:
        last, err, rng_state, block, k = snap
        self._last = (float(last[0]), float(last[1]))
        self.error = (float(err[0]), float(err[1]))
        self._rng.bit_generator.state = rng_state
        self._block = np.asarray(block, dtype=float)
        self._k = int(k)
