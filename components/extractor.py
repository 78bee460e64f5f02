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

Optional seabed preview (``preview = 1``, off by default = the paper's
literal extractor): every valid hit point is stored in a small ring buffer in
along-track coordinates ``S`` (the vehicle's along-track position is dead-
reckoned, ``S += u cos(theta) dt`` with ``dt`` the time since the previous
ping). The command is then limited by a safety envelope over the known seabed
ahead, ``z_env = min_j (z_j - h_d + m + tan(gamma) (S_j - S))`` (``m =
preview_margin``) over the stored
points with ``0 <= S_j - S <= preview_horizon``, and ``z_d = min(z_d, z_env)``
(shallower wins), so the vehicle starts climbing ``preview_horizon`` metres
(at most) before a cliff or flank at the climb slope ``gamma =
preview_climb_deg``. While the envelope is the binding term the command rate
is that of the envelope, ``-u cos(theta) tan(gamma)``. The along-track
coordinate assumes a straight track (the heading changes slowly on the
missions here).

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
    preview: int = param(0, "1",
                         "1 = limit z_d by the safety envelope over the stored seabed hit points ahead, "
                         "0 = paper's extractor (eq 6-9 only)",
                         "SPEC §5 (use the forward beam's preview); docs/conventions.md D14")
    preview_climb_deg: float = param(15.0, "deg",
                                     "climb slope gamma of the preview envelope: the allowed depth below "
                                     "z_seabed - h_d grows by tan(gamma) per metre ahead",
                                     "docs/conventions.md D14")
    preview_horizon: float = param(40.0, "m",
                                   "stored hit points further ahead than this (along track) are ignored "
                                   "by the envelope", "docs/conventions.md D14")
    preview_margin: float = param(0.0, "m",
                                  "the envelope lets the vehicle come this much closer than h_d over a "
                                  "previewed feature (trades the error above before a rise against the "
                                  "error below on it)", "docs/conventions.md D14")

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
        if self.preview not in (0, 1):
            raise ParameterError("preview", self.preview, "must be 0 (off) or 1 (on)")
        check_range("preview_climb_deg", self.preview_climb_deg, 0.0, 90.0)
        check_positive("preview_horizon", self.preview_horizon)
        check_finite("preview_margin", self.preview_margin)
        if not 0.0 <= self.preview_margin < self.h_d:
            raise ParameterError("preview_margin", self.preview_margin, "must lie in [0, h_d)")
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
        self._tan_climb = math.tan(p.preview_climb_deg * DEG)
        self.reset()

    def reset(self) -> None:
        self._last_z_d = None
        self._s = 0.0                       # dead-reckoned along-track position (m)
        self._first = True
        self._buf_s = [0.0] * _PREVIEW_CAPACITY   # ring buffer of hit points: along-track (m)
        self._buf_z = [0.0] * _PREVIEW_CAPACITY   # and seabed depth (m)
        self._buf_n = 0
        self._buf_i = 0

    def _store(self, s_abs: float, z_seabed: float) -> None:
        i = self._buf_i
        self._buf_s[i] = s_abs
        self._buf_z[i] = z_seabed
        self._buf_i = (i + 1) % _PREVIEW_CAPACITY
        if self._buf_n < _PREVIEW_CAPACITY:
            self._buf_n += 1

    def envelope(self):
        """Safety envelope over the stored points ahead (D14): ``z_env`` (m),
        or ``None`` when no stored point lies within the horizon."""
        p = self.params
        s0 = self._s
        horizon = p.preview_horizon
        tg = self._tan_climb
        best = None
        bs, bz = self._buf_s, self._buf_z
        for j in range(self._buf_n):
            rel = bs[j] - s0
            if 0.0 <= rel <= horizon:
                v = bz[j] + tg * rel
                if best is None or v < best:
                    best = v
        return None if best is None else best - p.h_d + p.preview_margin

    def update(self, d1: float, d2: float, d3: float, valid1: bool, valid2: bool,
               valid3: bool, z: float, theta: float, u: float, *, dt: float = 0.5) -> ExtractorOutput:
        """Process one ping; see the module docstring for the geometry.

        ``dt`` (s) is the time since the previous ping; only the preview uses
        it (along-track dead reckoning), and it is ignored on the first ping.
        """
        p = self.params
        for name, val in (("d1", d1), ("d2", d2), ("d3", d3), ("z", z), ("theta", theta), ("u", u),
                          ("dt", dt)):
            if not math.isfinite(val):
                raise ValueError(f"input {name}={val!r} is not finite")
        if self._first:
            self._first = False
        else:
            self._s += u * math.cos(theta) * dt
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
        z_d_rate = -u * k
        if p.preview:
            for i in idx:
                self._store(self._s + s_hit[i], z_hit[i])
            z_env = self.envelope()
            if z_env is not None and z_env < z_d:
                z_d = z_env
                h_e = z - z_d
                z_d_rate = -u * math.cos(theta) * self._tan_climb
        self._last_z_d = z_d
        return ExtractorOutput(h, k_ab, k_bc, k_ac, delta_h, case, h_e, z_d, True, z_d_rate)

    def _lost(self, z: float, u: float) -> ExtractorOutput:
        """No altitude: hold the last command, moving it up at lost_climb_rate
        per ping period T_ping (taken as p.T when T > 0, else 0.5 s)."""
        p = self.params
        last = z if self._last_z_d is None else self._last_z_d
        z_d = min(last, z) - p.lost_climb_rate * _PING_PERIOD
        self._last_z_d = z_d
        return ExtractorOutput(0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0, z_d, False, -p.lost_climb_rate)


#: Hit points kept for the preview envelope (3 per ping: 64 pings, 32 s at 2 Hz).
_PREVIEW_CAPACITY = 192

#: Sonar ping period used to advance the held command while the bottom is lost (s).
_PING_PERIOD = 0.5
