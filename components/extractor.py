"""Slope-based terrain-feature extraction (paper eq 6-9, SPEC §1 signs).

Inputs are the three slant ranges ``d_i`` (m) with validity flags, the
vehicle depth ``z`` (m, down), pitch ``theta`` (rad, nose-up) and surge
speed ``u`` (m/s). Geometry in the vertical plane of the track, along-track
coordinate ``s`` forward of the vehicle:

* beam i points at ``alpha_i`` from body +x towards body +z; its hit point is
  ``s_i = d_i cos(alpha_i - theta)``, ``z_i = z + d_i sin(alpha_i - theta)``
  (eq 7 with the pitch sign of the kinematics, SPEC §1);
* altitude ``h = d sin(alpha - theta)`` from the valid beam with the
  smallest ``|alpha - theta - 90 deg|`` (eq 6);
* slopes of seabed *elevation*, uphill positive, A forward, B middle, C back
  (eq 8 re-signed): ``k_AB = (z_B - z_A)/(s_A - s_B)``, etc.;
* eq (9) selects one slope, ``delta_h = u T k``, ``h_e = h_d + delta_h - h``
  and the depth command ``z_d = z - h_e``.

Degraded modes and outlier rejection are documented in ``docs/conventions.md``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ._params import ParameterError, check_finite, check_positive, check_range, param

__all__ = ["ExtractorParams", "ExtractorOutput", "TerrainExtractor", "select_slope",
           "MODE_THREE_SOUNDERS", "MODE_ALTIMETER"]

DEG = math.pi / 180.0
MODE_THREE_SOUNDERS = 0
MODE_ALTIMETER = 1


@dataclass(frozen=True)
class ExtractorParams:
    alpha1_deg: float = param(30.0, "deg", "installation angle of the forward beam", "SPEC §2 default")
    alpha2_deg: float = param(90.0, "deg", "installation angle of the middle beam", "SPEC §2 default")
    alpha3_deg: float = param(150.0, "deg", "installation angle of the backward beam", "SPEC §2 default")
    h_d: float = param(10.0, "m", "desired altitude above the seabed", "paper §4.3")
    T: float = param(0.5, "s", "look-ahead time in delta_h = u T k", "paper: the sampling period")
    mode: int = param(MODE_THREE_SOUNDERS, "1",
                      "0 = three sounders (paper), 1 = single downward altimeter baseline (beam 2 only, delta_h = 0)",
                      "issue 5 baseline")
    lost_climb_rate: float = param(0.25, "m/s",
                                   "climb rate of the held command while no altitude is available",
                                   "safe-side choice, docs/conventions.md")
    slope_max: float = param(1.0, "1", "slopes are clipped to +-slope_max before use",
                             "45 deg; steeper estimates come from grazing or outlier returns")

    def __post_init__(self):
        for n in ("alpha1_deg", "alpha2_deg", "alpha3_deg"):
            check_range(n, getattr(self, n), 0.0, 180.0)
        check_positive("h_d", self.h_d)
        check_finite("T", self.T)
        if self.T < 0:
            raise ParameterError("T", self.T, "must be >= 0")
        if self.mode not in (MODE_THREE_SOUNDERS, MODE_ALTIMETER):
            raise ParameterError("mode", self.mode, "must be 0 (three sounders) or 1 (altimeter)")
        check_finite("lost_climb_rate", self.lost_climb_rate)
        if self.lost_climb_rate < 0:
            raise ParameterError("lost_climb_rate", self.lost_climb_rate, "must be >= 0")
        check_positive("slope_max", self.slope_max)
        if not self.alpha1_deg < self.alpha2_deg < self.alpha3_deg:
            raise ParameterError("alpha2_deg", self.alpha2_deg,
                                 "beams must be ordered alpha1 < alpha2 < alpha3 (forward, middle, back)")


class ExtractorOutput(NamedTuple):
    h: float            #: measured altitude (m)
    k_ab: float         #: elevation slope A-B (1)
    k_bc: float         #: elevation slope B-C (1)
    k_ac: float         #: elevation slope A-C (1)
    delta_h: float      #: altitude correction u T k (m)
    feature_case: int   #: 1..6 as in the paper's text, 0 with fewer than three beams
    h_e: float          #: altitude error h_d + delta_h - h (m)
    z_d: float          #: depth command (m)
    bottom_lock: bool   #: an altitude could be formed from this ping
    z_d_rate: float     #: estimated rate of the depth command (m/s), -u k


def select_slope(k_ab: float, k_bc: float, k_ac: float):
    """Eq (9): the slope used for delta_h and the paper's case number.

    The conditions are tested in the order eq (9) writes them, with its
    boundaries (``>=``) exactly as printed; the first that holds wins. Eq (9)
    leaves ``k_ab == k_bc <= 0`` uncovered; there all slopes are equal and we
    return ``(k_ab, 6)`` (gentle downhill / flat).

    Returns
    -------
    (k, case) : (float, int)
    """
    if k_ab > k_bc >= 0.0:
        return k_ab, 1          # steep uphill
    if 0.0 >= k_ab > k_bc:
        return k_ab, 6          # gentle downhill
    if k_ab >= 0.0 > k_bc:
        return k_ac, 2          # small-scale sag
    if k_bc >= 0.0 > k_ab:
        return k_ac, 4          # small-scale uplift
    if 0.0 >= k_bc > k_ab:
        return k_bc, 3          # steep downhill
    if k_bc >= k_ab > 0.0:
        return k_bc, 5          # gentle uphill
    return k_ab, 6              # k_ab == k_bc <= 0, not covered by eq (9)


def _clip(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


class TerrainExtractor:
    """Turns one ping of the three sounders into a depth command."""

    def __init__(self, params: ExtractorParams = ExtractorParams()):
        self.params = params
        p = params
        self._alpha = (p.alpha1_deg * DEG, p.alpha2_deg * DEG, p.alpha3_deg * DEG)
        self.reset()

    def reset(self) -> None:
        self._last_z_d = None

    def update(self, d1: float, d2: float, d3: float, valid1: bool, valid2: bool,
               valid3: bool, z: float, theta: float, u: float) -> ExtractorOutput:
        """Process one ping; see the module docstring for the geometry."""
        p = self.params
        for name, val in (("d1", d1), ("d2", d2), ("d3", d3), ("z", z), ("theta", theta), ("u", u)):
            if not math.isfinite(val):
                raise ValueError(f"input {name}={val!r} is not finite")
        a = self._alpha
        d = (d1, d2, d3)
        valid = [bool(valid1), bool(valid2), bool(valid3)]
        if p.mode == MODE_ALTIMETER:
            valid[0] = valid[2] = False
        idx = [i for i in range(3) if valid[i] and d[i] > 0.0]

        if not idx:
            return self._lost(z, u)

        # hit points in the track's vertical plane (eq 7), s forward of the vehicle
        s_hit = [0.0, 0.0, 0.0]
        z_hit = [0.0, 0.0, 0.0]
        for i in idx:
            s_hit[i] = d[i] * math.cos(a[i] - theta)
            z_hit[i] = z + d[i] * math.sin(a[i] - theta)
        # altitude from the beam nearest vertical (eq 6)
        ib = min(idx, key=lambda i: abs(a[i] - theta - 0.5 * math.pi))
        h = d[ib] * math.sin(a[ib] - theta)

        def slope(i, j):  # elevation slope between hit i (ahead) and j (behind)
            ds = s_hit[i] - s_hit[j]
            if abs(ds) < 1e-9:
                return 0.0
            return _clip((z_hit[j] - z_hit[i]) / ds, p.slope_max)

        k_ab = k_bc = k_ac = 0.0
        case = 0
        if len(idx) == 3:
            k_ab, k_bc, k_ac = slope(0, 1), slope(1, 2), slope(0, 2)
            k, case = select_slope(k_ab, k_bc, k_ac)
        elif len(idx) == 2:
            i, j = idx
            k = slope(i, j)
            if (i, j) == (0, 1):
                k_ab = k
            elif (i, j) == (1, 2):
                k_bc = k
            else:
                k_ac = k
        else:
            k = 0.0
        if p.mode == MODE_ALTIMETER:
            k = 0.0
        delta_h = u * p.T * k
        h_e = p.h_d + delta_h - h
        z_d = z - h_e
        self._last_z_d = z_d
        return ExtractorOutput(h, k_ab, k_bc, k_ac, delta_h, case, h_e, z_d, True, -u * k)

    def _lost(self, z: float, u: float) -> ExtractorOutput:
        """No altitude: hold the last command, moving it up at lost_climb_rate
        per ping period T_ping (taken as p.T when T > 0, else 0.5 s)."""
        p = self.params
        last = z if self._last_z_d is None else self._last_z_d
        z_d = min(last, z) - p.lost_climb_rate * _PING_PERIOD
        self._last_z_d = z_d
        return ExtractorOutput(0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0, z_d, False, -p.lost_climb_rate)


#: Sonar ping period used to advance the held command while the bottom is lost (s).
_PING_PERIOD = 0.5
