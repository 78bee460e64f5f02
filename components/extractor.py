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

Optional outlier rejection (``outlier_gate = k > 0``, off by default; the
full rule and its measured effect are in ``docs/reliability.md``): accepted
hit points ``(S_j, z_j)`` are kept in the same ring buffer (only accepted
ones). A new hit point ``(S_i, z_i)`` of beam i is compared with a Theil-Sen
line through the stored points near it (within ``outlier_window`` of the
stored point nearest to ``S_i``, at most 15, at least 5, else it is accepted
unjudged) and rejected when its range residual

    |z_i - z_line(S_i)| / max(sin(phi_i) - b cos(phi_i), 0.25)
        > k * outlier_sigma + outlier_margin + outlier_slope * extrapolation

(``phi_i = alpha_i - theta``, ``b`` the line's depth slope). A rejected
return is accepted after all when ``outlier_confirm`` (closer returns:
``outlier_confirm_closer``) rejected returns of the same beam in the last 4
pings agree with it: a real change of the seabed repeats, a spike does not;
the stored points near it that contradict it are then forgotten. A range
that repeats bit for bit for ``stuck_pings - 1`` pings while the vehicle's
depth or pitch changed, or another accepted beam's range changed, is
rejected as stuck. Rejected beams degrade the extractor exactly like missing
returns (fewer beams; none: hold and climb, ``bottom_lock`` false); when
only beams more than 30 deg from vertical are left, the altitude is what the
middle beam would measure against the stored seabed around the vehicle.

Degraded modes are documented in ``docs/conventions.md`` (D10).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ._params import ParameterError, check_finite, check_positive, check_range, param
from .robust import CONFIRM_PINGS, GRAZING, theil_sen_line
from .seabed_estimator import SeabedEstimator, hit_points

__all__ = ["ExtractorParams", "ExtractorOutput", "TerrainExtractor", "select_slope",
           "MODE_THREE_SOUNDERS", "MODE_ALTIMETER", "METHOD_PAPER", "METHOD_ESTIMATOR"]

DEG = math.pi / 180.0
MODE_THREE_SOUNDERS = 0
MODE_ALTIMETER = 1
METHOD_PAPER = 0
METHOD_ESTIMATOR = 1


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
    preview_curvature_gain: float = param(0.015, "s/m2",
                                          "estimator's climb envelope: path curvature the vehicle is assumed to "
                                          "reach per m/s of speed (arc radius 1 / (gain u))",
                                          "half the measured 0.031 1/m per m/s (docs/conventions.md D18)")
    outlier_gate: float = param(0.0, "1",
                                "outlier gate k: a return whose range residual against the seabed line fitted "
                                "to earlier accepted hit points exceeds k*outlier_sigma + outlier_margin is "
                                "rejected (0 = off)", "docs/reliability.md; mission value 3")
    outlier_sigma: float = param(0.5, "m",
                                 "range noise standard deviation assumed by the outlier gate",
                                 "docs/reliability.md: the largest sounder noise considered (0.5 m)")
    outlier_margin: float = param(1.0, "m",
                                  "constant allowance of the outlier gate (heave, dead reckoning, "
                                  "interpolation between hit points)", "docs/reliability.md")
    outlier_window: float = param(10.0, "m",
                                  "the gate's prediction is a line fitted to the accepted hit points within "
                                  "this along-track distance of the new point (at least 5 points)",
                                  "docs/reliability.md: about 10 pings of the forward beam at 2 m/s")
    outlier_slope: float = param(0.2, "1",
                                 "gate allowance per metre the new point lies beyond the fitted points "
                                 "(change of seabed slope when extrapolating)", "docs/reliability.md")
    outlier_confirm: int = param(2, "1",
                                 "a return the gate rejects as farther than predicted is accepted when this many "
                                 "rejected returns of the same beam in the last 4 pings agree with it (a real "
                                 "change of the seabed repeats, a multipath spike does not)",
                                 "docs/reliability.md")
    outlier_confirm_closer: int = param(2, "1",
                                        "as outlier_confirm, for a return closer than predicted (a possible "
                                        "obstacle)", "docs/reliability.md")
    method: int = param(METHOD_PAPER, "1",
                        "0 = the paper's slope extractor (eq 6-9), 1 = seabed estimate from remembered hit "
                        "points (components/seabed_estimator.py)", "docs/conventions.md D18")
    fit_behind: float = param(15.0, "m", "estimator: stored hit points up to this far behind the vehicle "
                              "(along track) enter the seabed fit", "docs/conventions.md D18")
    fit_ahead: float = param(25.0, "m", "estimator: stored hit points up to this far ahead enter the fit "
                             "(the forward beam hits 7-33 m ahead at 10 m altitude)", "docs/conventions.md D18")
    fit_memory: float = param(30.0, "s", "estimator: hit points older than this are not used", "docs/conventions.md D18")
    fit_age_tau: float = param(10.0, "s", "estimator: weight exp(-age / fit_age_tau) of a stored hit point",
                               "docs/conventions.md D18")
    fit_cross: float = param(10.0, "m", "estimator: weight exp(-(c / fit_cross)^2) of a hit point c metres "
                             "across the current track", "docs/conventions.md D18")
    fit_margin: float = param(0.15, "m", "estimator: the command keeps the vehicle this much above h_d",
                              "docs/conventions.md D18: safe side of the fit's noise")
    fit_bridge: float = param(10.0, "s", "estimator: a fit whose youngest point is older than this does not "
                              "give a command (lost-lock behaviour instead)", "docs/conventions.md D18")
    fit_extrapolate: float = param(10.0, "m", "estimator: a fit whose points all lie more than this behind "
                                   "the vehicle does not give a command", "docs/conventions.md D18")
    stuck_pings: int = param(6, "1",
                             "with the outlier gate on, a beam whose range repeats exactly for this many "
                             "pings while the vehicle's depth or pitch or another beam's range changes is "
                             "rejected as stuck (0 = no check)",
                             "docs/reliability.md: 3 s at 2 Hz")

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
        check_positive("preview_curvature_gain", self.preview_curvature_gain)
        check_finite("preview_margin", self.preview_margin)
        if not 0.0 <= self.preview_margin < self.h_d:
            raise ParameterError("preview_margin", self.preview_margin, "must lie in [0, h_d)")
        check_positive("outlier_window", self.outlier_window)
        for n in ("outlier_gate", "outlier_sigma", "outlier_margin", "outlier_slope"):
            check_finite(n, getattr(self, n))
            if getattr(self, n) < 0:
                raise ParameterError(n, getattr(self, n), "must be >= 0")
        if isinstance(self.outlier_confirm, bool) or not isinstance(self.outlier_confirm, int) \
                or self.outlier_confirm < 1:
            raise ParameterError("outlier_confirm", self.outlier_confirm, "must be an integer >= 1")
        if isinstance(self.outlier_confirm_closer, bool) or not isinstance(self.outlier_confirm_closer, int) \
                or self.outlier_confirm_closer < 1:
            raise ParameterError("outlier_confirm_closer", self.outlier_confirm_closer, "must be an integer >= 1")
        if isinstance(self.stuck_pings, bool) or not isinstance(self.stuck_pings, int) or self.stuck_pings < 0:
            raise ParameterError("stuck_pings", self.stuck_pings, "must be an integer >= 0")
        if self.method not in (METHOD_PAPER, METHOD_ESTIMATOR):
            raise ParameterError("method", self.method, "must be 0 (paper, eq 6-9) or 1 (seabed estimator)")
        for n in ("fit_behind", "fit_ahead", "fit_memory", "fit_age_tau", "fit_cross", "fit_bridge"):
            check_positive(n, getattr(self, n))
        for n in ("fit_margin", "fit_extrapolate"):
            check_finite(n, getattr(self, n))
            if getattr(self, n) < 0:
                raise ParameterError(n, getattr(self, n), "must be >= 0")
        if self.fit_margin >= self.h_d:
            raise ParameterError("fit_margin", self.fit_margin, "must be < h_d")
        if self.stuck_pings == 1:
            raise ParameterError("stuck_pings", self.stuck_pings, "must be 0 (off) or >= 2")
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
    z_seabed: float     #: seabed depth under the vehicle (m): z + h (paper), the fit (estimator)
    seabed_slope: float  #: seabed elevation slope along track used for the command (1, uphill +)
    seabed_curvature: float  #: seabed elevation curvature along track (1/m; 0 in the paper's method)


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
        self._est = SeabedEstimator(p)
        self.reset()

    def reset(self) -> None:
        self._last_z_d = None
        self._s = 0.0                       # dead-reckoned along-track position (m)
        self._t = 0.0                       # time since the first ping (s)
        self._est.reset()
        self._first = True
        self._buf_s = [0.0] * _PREVIEW_CAPACITY   # ring buffer of hit points: along-track (m)
        self._buf_z = [0.0] * _PREVIEW_CAPACITY   # and seabed depth (m)
        self._buf_n = 0
        self._buf_i = 0
        self._rejected = [None, None, None]   # per beam: [(ping, S, z), ...] rejected recently
        self._ping = 0
        self._last_d = [None, None, None]     # per beam: previous valid range (stuck check)
        self._same = [0, 0, 0]                # per beam: pings with an exactly repeated range
        self._acc_prev = set()                # beams accepted on the previous ping
        self._pose_prev = (None, None)        # (z, theta) at the previous ping
        #: diagnostics (not FMU outputs): beams rejected so far by the gate / as stuck
        self.rejected_outliers = 0
        self.rejected_stuck = 0

    def _store(self, s_abs: float, z_seabed: float) -> None:
        i = self._buf_i
        self._buf_s[i] = s_abs
        self._buf_z[i] = z_seabed
        self._buf_i = (i + 1) % _PREVIEW_CAPACITY
        if self._buf_n < _PREVIEW_CAPACITY:
            self._buf_n += 1

    def predict(self, s_abs: float):
        """Seabed line near along-track position ``s_abs`` (m) fitted to the
        stored accepted hit points within ``outlier_window`` of the stored
        point nearest to ``s_abs`` (none within the window: ``None``).

        A Theil-Sen line (median of pairwise slopes, clipped to ``slope_max``)
        through the (at most 15) points nearest along track, so that a few bad
        points cannot tilt the prediction.

        Returns ``(z0, b, extra)``: the fitted depth at ``s_abs`` (m), the
        depth slope ``dz/dS`` (positive = deeper ahead) and the distance (m)
        from ``s_abs`` to the span of the points used (0 inside it); ``None``
        with fewer than five points (no basis for a judgement)."""
        p = self.params
        w = p.outlier_window
        bs, bz, n = self._buf_s, self._buf_z, self._buf_n
        if n == 0:
            return None
        # the window is centred on the stored point nearest to s_abs, so that a
        # point beyond the seabed seen so far is judged by extrapolating it
        centre = min((bs[j] for j in range(n)), key=lambda sj: abs(sj - s_abs))
        if abs(centre - s_abs) > w:
            return None
        pts = []
        for j in range(n):
            if abs(bs[j] - centre) <= w:
                pts.append((bs[j] - s_abs, bz[j]))
        if len(pts) > _FIT_POINTS:   # the points nearest along track
            pts = sorted(pts, key=lambda q: abs(q[0]))[:_FIT_POINTS]
        fit = theil_sen_line(pts, p.slope_max)
        if fit is None:
            return None
        z0, b = fit
        lo = min(x for x, _ in pts)
        hi = max(x for x, _ in pts)
        extra = lo if lo > 0.0 else (-hi if hi < 0.0 else 0.0)
        return z0, b, extra

    def _forget_near(self, s_abs, z_new, b, den, tol):
        """Drop the stored points within ``outlier_window`` of ``s_abs`` that
        disagree with a confirmed new point (the seabed changed there)."""
        w = self.params.outlier_window
        bs, bz = self._buf_s, self._buf_z
        for j in range(self._buf_n):
            x = bs[j] - s_abs
            if -w <= x <= w and abs(bz[j] - z_new - b * x) / den > tol:
                bs[j] = math.inf   # never selected again (ring buffer slot reused later)

    def _gate(self, d, valid, s_hit, z_hit, phi, z, theta):
        """Outlier and stuck-beam rejection (module docstring); returns the
        accepted beam indices among ``valid``. ``phi[i] = alpha_i - theta``."""
        p = self.params
        base = p.outlier_gate * p.outlier_sigma + p.outlier_margin
        accepted = []
        self._ping += 1
        ping = self._ping
        for i in range(3):
            if not valid[i]:
                continue
            s_abs, zi = self._s + s_hit[i], z_hit[i]
            pred = self.predict(s_abs)
            b = 0.0 if pred is None else pred[1]
            # range change per metre of depth residual along this beam (ray vs line);
            # floored so that a grazing beam is judged by at most 4x its depth residual
            den = math.sin(phi[i]) - b * math.cos(phi[i])
            den = den if den > GRAZING else GRAZING
            ok = pred is None or abs(zi - pred[0]) / den <= base + p.outlier_slope * pred[2]
            history = [h for h in (self._rejected[i] or ()) if ping - h[0] <= CONFIRM_PINGS]
            if not ok:
                # a real change of the seabed repeats, a multipath spike does not: count
                # the rejected returns of this beam in the last pings that agree with this one
                agree = sum(1 for _, sc, zc in history if abs(zi - zc - b * (s_abs - sc)) / den <= base)
                ok = agree >= (p.outlier_confirm_closer if zi < pred[0] else p.outlier_confirm)
                if ok:   # confirmed: the stored points near here that contradict it are stale
                    self._forget_near(s_abs, zi, b, den, base)
            if ok:
                accepted.append(i)
                self._rejected[i] = None
            else:
                self.rejected_outliers += 1
                self._rejected[i] = history + [(ping, s_abs, zi)]
        return self._stuck_filter(d, valid, accepted, z, theta)

    def _stuck_filter(self, d, valid, accepted, z, theta):
        """Removes stuck beams from ``accepted`` (module docstring); ``valid``
        per beam, ``accepted`` the beam indices that passed so far."""
        p = self.params
        # stuck check: a range that repeats bit for bit while the vehicle's depth or
        # pitch changed, or while another beam accepted on both pings changed its range,
        # for stuck_pings - 1 pings in a row
        prev_acc, (pz, pth) = self._acc_prev, self._pose_prev
        moved = pz is not None and (abs(z - pz) > _STUCK_POSE_Z or abs(theta - pth) > _STUCK_POSE_THETA)
        changed = [i in accepted and i in prev_acc and d[i] != self._last_d[i] for i in range(3)]
        for i in range(3):
            if not valid[i]:
                continue
            if self._last_d[i] is not None and d[i] == self._last_d[i] \
                    and (moved or any(changed[j] for j in range(3) if j != i)):
                self._same[i] += 1
            else:
                self._same[i] = 0
            self._last_d[i] = d[i]
        self._acc_prev, self._pose_prev = set(accepted), (z, theta)
        if p.stuck_pings >= 2:
            for i in [i for i in accepted if self._same[i] >= p.stuck_pings - 1]:
                accepted.remove(i)
                self.rejected_stuck += 1
        return accepted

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
               valid3: bool, z: float, theta: float, u: float, *, dt: float = 0.5,
               x: float = 0.0, y: float = 0.0, psi: float = 0.0) -> ExtractorOutput:
        """Process one ping; see the module docstring for the geometry.

        ``dt`` (s) is the time since the previous ping (0 on the first):
        the preview's along-track dead reckoning, the estimator's ages and
        the lost-lock climb use it. ``x``, ``y`` (m) and ``psi`` (rad) place
        the hits in the world frame for the estimator (``method = 1``); the
        paper's method does not use them.
        """
        p = self.params
        for name, val in (("d1", d1), ("d2", d2), ("d3", d3), ("z", z), ("theta", theta), ("u", u),
                          ("dt", dt), ("x", x), ("y", y), ("psi", psi)):
            if not math.isfinite(val):
                raise ValueError(f"input {name}={val!r} is not finite")
        if self._first:
            self._first = False
        else:
            self._s += u * math.cos(theta) * dt
            self._t += dt
        a = self._alpha
        d = (d1, d2, d3)
        valid = [bool(valid1), bool(valid2), bool(valid3)]
        if p.mode == MODE_ALTIMETER:
            valid[0] = valid[2] = False
        idx = [i for i in range(3) if valid[i] and d[i] > 0.0]
        if p.method == METHOD_ESTIMATOR:
            return self._update_estimator(d, idx, z, theta, u, x, y, psi, dt)

        # hit points in the track's vertical plane (eq 7), s forward of the vehicle
        s_hit = [0.0, 0.0, 0.0]
        z_hit = [0.0, 0.0, 0.0]
        for i in idx:
            s_hit[i] = d[i] * math.cos(a[i] - theta)
            z_hit[i] = z + d[i] * math.sin(a[i] - theta)
        gate = p.outlier_gate > 0.0
        if gate:
            idx = self._gate(d, [i in idx for i in range(3)], s_hit, z_hit, [ai - theta for ai in a], z, theta)
            for i in idx:   # accepted points are the gate's reference (and the preview's)
                self._store(self._s + s_hit[i], z_hit[i])

        if not idx:
            return self._lost(z, u, dt)
        # altitude from the beam nearest vertical (eq 6)
        ib = min(idx, key=lambda i: abs(a[i] - theta - 0.5 * math.pi))
        h = d[ib] * math.sin(a[ib] - theta)
        if gate and abs(a[ib] - theta - 0.5 * math.pi) > _SLANTED:
            # only slanted beams left: what the middle beam would have measured,
            # from the line through the accepted hit points around the vehicle
            # (earlier forward-beam hits), if they cover it
            mem = self.predict(self._s)
            if mem is not None and mem[2] <= _MEMORY_EXTRAPOLATION:
                phi2 = a[1] - theta
                den = math.sin(phi2) - mem[1] * math.cos(phi2)
                if den > GRAZING and mem[0] > z:
                    h = (mem[0] - z) / den * math.sin(phi2)

        k_ab, k_bc, k_ac, k, case = self._slopes(idx, s_hit, z_hit)
        if p.mode == MODE_ALTIMETER:
            k = 0.0
        delta_h = u * p.T * k                  # eq (9)
        h_e = p.h_d + delta_h - h
        z_d = z - h_e
        z_d_rate = -u * k
        if p.preview:
            if not gate:
                for i in idx:
                    self._store(self._s + s_hit[i], z_hit[i])
            z_env = self.envelope()
            if z_env is not None and z_env < z_d:
                z_d = z_env
                h_e = z - z_d
                z_d_rate = -u * math.cos(theta) * self._tan_climb
        self._last_z_d = z_d
        return ExtractorOutput(h, k_ab, k_bc, k_ac, delta_h, case, h_e, z_d, True, z_d_rate,
                               z + h, k, 0.0)

    def _slopes(self, idx, s_hit, z_hit):
        """Eq (8)-(9) on the valid hit points: ``(k_ab, k_bc, k_ac, k, case)``."""
        lim = self.params.slope_max

        def slope(i, j):  # elevation slope between hit i (ahead) and j (behind), eq (8)
            ds = s_hit[i] - s_hit[j]
            if abs(ds) < 1e-9:
                return 0.0
            return _clip((z_hit[j] - z_hit[i]) / ds, lim)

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
        return k_ab, k_bc, k_ac, k, case

    def _update_estimator(self, d, idx, z, theta, u, x, y, psi, dt):
        """``method = 1``: command from the seabed fit of
        :mod:`components.seabed_estimator` (eq E1-E4 there)."""
        p, est, a = self.params, self._est, self._alpha
        t = self._t
        valid = [i in idx for i in range(3)]
        if p.outlier_gate > 0.0:
            idx = self._stuck_filter(d, valid, list(idx), z, theta)
        hits = hit_points(d, [i in idx for i in range(3)], a, x, y, z, theta, psi)
        idx = est.gate(hits, t)
        # the paper's slopes of this ping, for the record (not used for the command)
        s_hit = [0.0, 0.0, 0.0]
        z_hit = [0.0, 0.0, 0.0]
        for i in idx:
            s_hit[i] = d[i] * math.cos(a[i] - theta)
            z_hit[i] = z + d[i] * math.sin(a[i] - theta)
        k_ab, k_bc, k_ac, _, case = self._slopes(idx, s_hit, z_hit)
        fit = est.update_fit(x, y, psi, t)
        if fit is None or fit.newest_age > p.fit_bridge or fit.s_max < -p.fit_extrapolate:
            self._est_fit_ok = False
            return self._lost(z, u, dt)
        z_sb = fit.a0                              # seabed depth under the vehicle (E1)
        h = z_sb - z                               # vertical altitude
        v_track = u * math.cos(theta)              # along-track speed
        z_d = z_sb - p.h_d - p.fit_margin
        z_d_rate = v_track * fit.a1                # d(z_sb)/dt along the track
        if p.preview:
            env = est.envelope(t, u, fit.a1)       # (E4)
            if env is not None:
                z_env = env[0] + p.preview_margin - p.h_d
                if z_env < z_d:
                    z_d = z_env
                    z_d_rate = v_track * (fit.a1 - env[1])
        delta_h = z_sb - p.h_d - z_d
        h_e = z - z_d
        self._last_z_d = z_d
        return ExtractorOutput(h, k_ab, k_bc, k_ac, delta_h, case, h_e, z_d, True, z_d_rate,
                               z_sb, -fit.a1, -2.0 * fit.a2)

    def _lost(self, z: float, u: float, dt: float) -> ExtractorOutput:
        """No altitude: hold the last command (the current depth if there is
        none), moving it up by lost_climb_rate times the time since the
        previous ping ``dt``."""
        p = self.params
        last = z if self._last_z_d is None else self._last_z_d
        z_d = min(last, z) - p.lost_climb_rate * dt
        self._last_z_d = z_d
        return ExtractorOutput(0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0, z_d, False, -p.lost_climb_rate,
                               0.0, 0.0, 0.0)


#: Hit points kept for the preview envelope (3 per ping: 64 pings, 32 s at 2 Hz).
_PREVIEW_CAPACITY = 192

#: Points (nearest along track) the gate's line is fitted to.
_FIT_POINTS = 15


#: Stuck check: a change of depth (m) or pitch (rad) between pings after which
#: a real range cannot repeat bit for bit.
_STUCK_POSE_Z = 1e-4
_STUCK_POSE_THETA = 1e-6

#: With the gate on, a beam further than this from vertical (rad) does not give
#: the altitude while the stored hit points cover the seabed under the vehicle.
_SLANTED = math.radians(30.0)
#: ... within this extrapolation distance (m).
_MEMORY_EXTRAPOLATION = 2.0
