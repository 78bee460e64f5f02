"""Slope-based terrain-feature extraction (paper eq 6-9, signs of ``docs/conventions.md`` D3-D4).

Inputs are the three slant ranges ``d_i`` (m) with validity flags, the
vehicle depth ``z`` (m, down), pitch ``theta`` (rad, nose-up) and surge
speed ``u`` (m/s). Geometry in the vertical plane of the track, along-track
coordinate ``s`` forward of the vehicle:

* beam i points at ``alpha_i`` from body +x towards body +z; its hit point is
  ``s_i = d_i cos(alpha_i - theta)``, ``z_i = z + d_i sin(alpha_i - theta)``
  (eq 7 with the pitch sign of the kinematics, D3);
* altitude ``h = d sin(alpha - theta)`` from the valid beam with the
  smallest ``|alpha - theta - 90 deg|`` (eq 6);
* slopes of seabed *elevation*, uphill positive, A forward, B middle, C back
  (eq 8 re-signed): ``k_AB = (z_B - z_A)/(s_A - s_B)``, etc.;
* eq (9) selects one slope, ``delta_h = u T k``, ``h_e = h_d + delta_h - h``
  and the depth command ``z_d = z - h_e``.

Optional seabed preview (``preview = 1``, off by default): the valid hit points are stored in along-track
coordinates ``S`` (dead-reckoned, ``S += u cos(theta) dt``; a straight track
assumed) and the command is limited to the safety envelope over those
ahead, ``z_d = min(z_d, min_j (z_j - h_d + preview_margin + tan(gamma) (S_j - S)))``
over ``0 <= S_j - S <= preview_horizon``, ``gamma = preview_climb_deg``
(shallower wins); while it binds the command rate is ``-u cos(theta) tan(gamma)``.

Optional outlier rejection (``outlier_gate = k > 0``, off by default): the
rules (residual against a Theil-Sen line, confirmation, stuck ranges) are in
:mod:`components.extractor.gate`, their effect in ``docs/reliability.md``;
rejected beams degrade the extractor like missing returns (D10).

Where the code is: eq (6)-(9) in :mod:`components.extractor.paper`
(:func:`track_hits`, :func:`altitude`, :func:`slopes`, :func:`select_slope`,
:func:`depth_command`, re-exported here); the hit memory, its line and
envelope in :mod:`components.extractor.memory`, the gate, stuck-beam check and
slanted-beam altitude in :mod:`components.extractor.gate`; ``method = 1`` in
:mod:`components.extractor.estimator` (its code: :mod:`components.extractor.fit`;
guidance: ``guidance``, ``steps``, ``rises``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from .. import _compiled
from .._posehistory import PoseHistory
from .._params import ParameterError, check_finite, check_positive, check_range, param
from . import search as bottom_search
from .paper import altitude, depth_command, select_slope, slopes, track_hits
from .returns import return_angles
from .hits import hit_points
from .gate import OutlierGate, StuckBeamCheck
from .guidance import FreeWater
from .steps import DropAhead
from .rises import RiseAhead, check_rise_params

_TOP = __package__.rsplit(".", 1)[0]     # the physics package, under whatever name it was imported
__all__ = ["ExtractorParams", "ExtractorOutput", "TerrainExtractor", "select_slope",
           "track_hits", "altitude", "slopes", "depth_command",
           "MODE_THREE_SOUNDERS", "MODE_ALTIMETER", "METHOD_PAPER", "METHOD_ESTIMATOR"]

DEG = math.pi / 180.0
MODE_THREE_SOUNDERS = 0
MODE_ALTIMETER = 1
METHOD_PAPER = 0
METHOD_ESTIMATOR = 1


@dataclass(frozen=True)
class ExtractorParams:
    alpha1_deg: float = param(30.0, "deg", "installation angle of the forward beam", "paper §4.2 (same as the sounders)")
    alpha2_deg: float = param(90.0, "deg", "installation angle of the middle beam", "paper §2: straight down (same as the sounders)")
    alpha3_deg: float = param(150.0, "deg", "installation angle of the backward beam", "paper §4.2 (same as the sounders)")
    h_d: float = param(10.0, "m", "desired altitude above the seabed", "paper §4.3")
    T: float = param(0.5, "s", "look-ahead time in delta_h = u T k", "paper: the sampling period")
    mode: int = param(MODE_THREE_SOUNDERS, "1",
                      "0 = three sounders (paper), 1 = single downward altimeter baseline (beam 2 only, delta_h = 0)",
                      "this project: the baseline the paper compares against")
    lost_climb_rate: float = param(0.25, "m/s",
                                   "climb rate of the held command while no altitude is available",
                                   "safe-side choice, docs/conventions.md")
    slope_max: float = param(1.0, "1", "slopes are clipped to +-slope_max before use",
                             "45 deg; steeper estimates come from grazing or outlier returns")
    preview: int = param(0, "1",
                         "1 = limit z_d by the safety envelope over the stored seabed hit points ahead, "
                         "0 = paper's extractor (eq 6-9 only)",
                         "project option: use the forward beam's preview of the seabed, docs/conventions.md D14")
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
    outlier_sigma: float = param(0.5, "m", "range noise standard deviation assumed by the outlier gate",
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
                                 "rejected returns among the same beam's last 4 returns agree with it (a real "
                                 "change of the seabed repeats, a multipath spike does not)",
                                 "docs/reliability.md")
    outlier_confirm_closer: int = param(2, "1",
                                        "as outlier_confirm, for a return closer than predicted (a possible "
                                        "obstacle)", "docs/reliability.md")
    obstacle_confirm: int = param(2, "1",
                                  "estimator: a return closer than the fit counts for the climb envelope once this "
                                  "many closer returns, each among its beam's last 4 returns, agree with it in position "
                                  "(0 = at once)", "docs/conventions.md D20: a spike is not seen twice")
    pitchover: int = param(0, "1",
                           "estimator: 1 = the pitch-over envelope over the free water the beams prove (E5, "
                           "components/extractor/guidance.py), 0 = off", "docs/conventions.md D22")
    pitchover_curvature_gain: float = param(0.015, "s/m2",
                                            "estimator's pitch-over envelope: path curvature per m/s of speed "
                                            "of the arc the command bends down on (radius 1 / (gain u))",
                                            "docs/conventions.md D22")
    pitchover_allowance: float = param(0.3, "m",
                                       "estimator's pitch-over envelope: how far above h_d the path may pass "
                                       "over the seabed the free water proves", "docs/conventions.md D22")
    drop_guidance: int = param(0, "1", "estimator: 1 = at a drop ahead steeper than the vehicle can descend, "
                               "start down before it, balancing too high after the edge against too close "
                               "before it (E7, components/extractor/steps.py), 0 = off", "docs/conventions.md D27")
    drop_allowance: float = param(0.75, "m", "drop guidance (E7): how far below h_d the path may come over "
                                  "the seabed before a drop", "docs/conventions.md D27: the battery's too-close "
                                  "limit off steps (a cliff and a canyon rim look alike ahead)")
    curvature_lead: float = param(0.0, "s",
                                  "estimator: the command rate is the fitted seabed's slope this long ahead "
                                  "along the path, u cos(theta) (a1 + 2 a2 u cos(theta) lead) (0 = the slope "
                                  "under the vehicle)", "docs/conventions.md D22: tau_zd / 2 cancels the steady "
                                  "lag of the controller's command prefilter on a curved command")
    method: int = param(METHOD_PAPER, "1",
                        "0 = the paper's slope extractor (eq 6-9), 1 = seabed estimate from remembered hit "
                        "points (components/extractor/estimator.py)", "docs/conventions.md D18")
    fit_behind: float = param(15.0, "m", "estimator: stored hit points up to this far behind the vehicle "
                              "(along track) enter the seabed fit", "docs/conventions.md D18")
    fit_ahead: float = param(25.0, "m", "estimator: stored hit points up to this far ahead enter the fit "
                             "(the forward beam hits 7-33 m ahead at 10 m altitude)", "docs/conventions.md D18")
    fit_memory: float = param(30.0, "s", "estimator: hit points older than this are not used", "docs/conventions.md D18")
    fit_age_tau: float = param(10.0, "s", "estimator: weight exp(-age / fit_age_tau) of a stored hit point",
                               "docs/conventions.md D18")
    fit_geometry_weight: int = param(1, "1", "estimator: 1 = weight a hit point in the fit by its range "
                                     "sensitivity, 1 / max(sin(alpha - theta) - a1 cos(alpha - theta), 0.25)^2 "
                                     "(a range error moves the hit along its ray; a slanted beam's depth moves "
                                     "less); 0 = every beam alike", "docs/conventions.md D23")
    fit_cross: float = param(10.0, "m", "estimator: weight exp(-(c / fit_cross)^2) of a hit point c metres "
                             "across the current track", "docs/conventions.md D18")
    fit_margin: float = param(0.15, "m", "estimator: the command keeps the vehicle this much above h_d",
                              "docs/conventions.md D18: safe side of the fit's noise")
    fit_bridge: float = param(10.0, "s", "estimator: a fit whose youngest point is older than this does not "
                              "give a command (lost-lock behaviour instead)", "docs/conventions.md D18")
    fit_extrapolate: float = param(10.0, "m", "estimator: a fit whose points all lie more than this behind "
                                   "the vehicle does not give a command", "docs/conventions.md D18")
    search_descent_rate: float = param(0.0, "m/s", "bottom search: descent rate while no beam has seen the "
                                       "seabed since the start (bounded by components/extractor/search.py S1); 0 = off",
                                       "project choice: dive rates of survey AUVs; mission 0.5")
    search_range_max: float = param(100.0, "m", "bottom search: the sounders' range_max (the run copies it)",
                                    "same as the sounders' range_max")
    stuck_pings: int = param(6, "1",
                             "with the outlier gate on, a beam whose range repeats exactly for this many "
                             "pings while the vehicle's depth or pitch or another beam's range changes is "
                             "rejected as stuck (0 = no check)", "docs/reliability.md: 3 s at 2 Hz")
    beam_width_deg: float = param(0.0, "deg", "estimator: full cone angle of the sounders' beams; a "
                                  "return is placed along the cone direction nearest the fitted seabed's "
                                  "normal (0 = along the beam axis)", "same as the sounders")

    fit_window: int = param(0, "1", "estimator: 1 = the depth, slope and curvature under the vehicle from the "
                            "largest of the windows 0.4, 0.6, 1 x (fit_behind, fit_ahead) whose confidence "
                            "intervals intersect those of the smaller ones (E1w, components/extractor/window.py); "
                            "0 = the full window",
                            "docs/conventions.md D26: follows short seabeds closer, works the stern plane harder")
    fit_break: int = param(0, "1", "estimator: 1 = the depth, slope and curvature under the vehicle from the "
                           "fit after a slope break behind the vehicle where an F test finds one (E1k, "
                           "components/extractor/kink.py); 0 = the fit over the whole window",
                           "docs/conventions.md D29: a passed foot, crest or rim is history")
    rise_guidance: int = param(0, "1", "estimator: 1 = climb late and hard at a wall ahead, balancing too high "
                               "before it against too close after it (E8, rises.py)", "docs/conventions.md D28")
    rise_allowance: float = param(0.75, "m", "rise guidance (E8): how far below h_d the path may come just past "
                                  "a wall", "docs/conventions.md D28: the battery's too-close limit off steps")

    def __post_init__(self):
        for n in ("alpha1_deg", "alpha2_deg", "alpha3_deg"):
            check_range(n, getattr(self, n), 0.0, 180.0)
        check_range("beam_width_deg", self.beam_width_deg, 0.0, 90.0, False, True)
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
        check_positive("pitchover_curvature_gain", self.pitchover_curvature_gain)
        check_finite("pitchover_allowance", self.pitchover_allowance)
        if self.pitchover_allowance < 0:
            raise ParameterError("pitchover_allowance", self.pitchover_allowance, "must be >= 0")
        check_finite("drop_allowance", self.drop_allowance)
        if not 0.0 <= self.drop_allowance < self.h_d:
            raise ParameterError("drop_allowance", self.drop_allowance, "must lie in [0, h_d)")
        check_rise_params(self)
        check_finite("curvature_lead", self.curvature_lead)
        if self.curvature_lead < 0:
            raise ParameterError("curvature_lead", self.curvature_lead, "must be >= 0")
        check_finite("preview_margin", self.preview_margin)
        if not 0.0 <= self.preview_margin < self.h_d:
            raise ParameterError("preview_margin", self.preview_margin, "must lie in [0, h_d)")
        check_positive("outlier_window", self.outlier_window)
        for n in ("outlier_gate", "outlier_sigma", "outlier_margin", "outlier_slope"):
            check_finite(n, getattr(self, n))
            if getattr(self, n) < 0:
                raise ParameterError(n, getattr(self, n), "must be >= 0")
        for n, lo in (("outlier_confirm", 1), ("outlier_confirm_closer", 1), ("obstacle_confirm", 0),
                      ("stuck_pings", 0)):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ParameterError(n, v, f"must be an integer >= {lo}")
        for n in ("fit_geometry_weight", "fit_window", "fit_break", "pitchover", "drop_guidance", "rise_guidance"):
            if getattr(self, n) not in (0, 1):
                raise ParameterError(n, getattr(self, n), "must be 0 (off) or 1 (on)")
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
        for n in ("search_descent_rate", "search_range_max"):
            check_finite(n, getattr(self, n))
            if getattr(self, n) < 0:
                raise ParameterError(n, getattr(self, n), "must be >= 0")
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


# ------------------------------------------------------------- the component
class TerrainExtractor:
    """Turns one ping of the three sounders into a depth command."""

    def __init__(self, params: ExtractorParams = ExtractorParams()):
        self.params = params
        p = params
        self._alpha = (p.alpha1_deg * DEG, p.alpha2_deg * DEG, p.alpha3_deg * DEG)
        self._tan_climb = math.tan(p.preview_climb_deg * DEG)
        # method 1's estimator, the hit points along track (gate, preview): compiled copies if built
        self._win = _compiled.load(_TOP, "extractor.window").AdaptiveWindow(p) if p.fit_window else None
        self._brk = _compiled.load(_TOP, "extractor.kink").SlopeBreak() if p.fit_break else None
        self._est = _compiled.load(_TOP, "extractor.fit").SeabedEstimator(p, self._win, self._brk)
        self._memory = _compiled.load(_TOP, "extractor.memory").TrackMemory()
        self._gate = OutlierGate(p, self._memory)
        self._stuck = StuckBeamCheck(p.stuck_pings)
        self._free = FreeWater(p)
        self._drop, self._rise = DropAhead(p), RiseAhead(p)
        self._search = bottom_search.BottomSearch(p.search_descent_rate, p.search_range_max, p.h_d,
                                                  p.preview_curvature_gain)
        self.reset()

    def reset(self) -> None:
        self._last_z_d = None
        self._s = 0.0                       # dead-reckoned along-track position (m)
        self._t = 0.0                       # time since the first ping (s)
        self._poses = PoseHistory()         # the navigation poses of the pings, for late readings
        self._est.reset()
        for part in (self._win, self._brk):
            if part is not None:
                part.reset()
        self._first = True
        for part in (self._memory, self._gate, self._stuck, self._search, self._free, self._drop, self._rise):
            part.reset()

    @property
    def rejected_outliers(self) -> int:
        """Diagnostics (not an FMU output): returns rejected by the paper method's gate so far."""
        return self._gate.rejected

    @property
    def rejected_stuck(self) -> int:
        """Diagnostics (not an FMU output): returns rejected as stuck so far."""
        return self._stuck.rejected

    def envelope(self):
        """Safety envelope over the stored points ahead (D14): ``z_env`` (m),
        or ``None`` when no stored point lies within the horizon."""
        p = self.params
        best = self._memory.envelope(self._s, p.preview_horizon, self._tan_climb)
        return None if best is None else best - p.h_d + p.preview_margin

    def update(self, d1: float, d2: float, d3: float, valid1: bool, valid2: bool,
               valid3: bool, z: float, theta: float, u: float, *, dt: float = 0.5,
               x: float = 0.0, y: float = 0.0, psi: float = 0.0, age: float = 0.0) -> ExtractorOutput:
        """Process one ping; see the module docstring for the geometry.

        ``dt`` (s) is the time since the previous ping (0 on the first):
        the preview's along-track dead reckoning, the estimator's ages and
        the lost-lock climb use it. ``x``, ``y`` (m) and ``psi`` (rad) place
        the hits in the world frame for the estimator (``method = 1``); the
        paper's method does not use them. ``age`` (s) is how long before now
        the ranges were measured (a late reading): the estimator places its
        hits with the pose of that time, interpolated between the poses of
        the previous calls, and fits around the current pose.
        """
        # one finiteness test of the sum; the inputs one by one only when it fails
        if not math.isfinite(d1 + d2 + d3 + z + theta + u + dt + x + y + psi):
            for name, val in (("d1", d1), ("d2", d2), ("d3", d3), ("z", z), ("theta", theta), ("u", u),
                              ("dt", dt), ("x", x), ("y", y), ("psi", psi)):
                if not math.isfinite(val):
                    raise ValueError(f"input {name}={val!r} is not finite")
        p = self.params
        if self._first:
            self._first = False
        else:
            self._s += u * math.cos(theta) * dt
            self._t += dt
        d = (d1, d2, d3)
        valid = [bool(valid1), bool(valid2), bool(valid3)]
        if p.mode == MODE_ALTIMETER:
            valid[0] = valid[2] = False
        idx = [i for i in range(3) if valid[i] and d[i] > 0.0]
        self._search.observe(bool(idx), d, idx, self._alpha, theta)
        if p.method == METHOD_ESTIMATOR:
            ping = (x, y, z, theta, psi)
            self._poses.add(self._t, ping)
            if age > 0.0:
                ping = self._poses.at(self._t - age)
            return self._update_estimator(d, idx, z, theta, u, x, y, psi, dt, ping)
        return self._update_paper(d, idx, z, theta, u, dt)

    def _update_paper(self, d, idx, z, theta, u, dt):
        """``method = 0``: eq 6-9 on this ping's accepted beams, then the
        optional preview limit."""
        p, a = self.params, self._alpha
        s_hit, z_hit = track_hits(d, idx, a, z, theta)                  # eq (7)
        gate = p.outlier_gate > 0.0
        if gate:
            valid = [i in idx for i in range(3)]
            idx = self._gate.judge(valid, [self._s + si for si in s_hit], z_hit, [ai - theta for ai in a])
            idx = self._stuck.filter(d, valid, idx, z, theta)
            for i in idx:   # accepted points are the gate's reference (and the preview's)
                self._memory.store(self._s + s_hit[i], z_hit[i])
        if not idx:
            return self._lost(z, u, dt)
        h, ib = altitude(d, idx, a, theta)                              # eq (6)
        if gate:
            h = self._gate.altitude(self._s, a[ib] - theta, a[1] - theta, z, h)
        k_ab, k_bc, k_ac, k, case = slopes(idx, s_hit, z_hit, p.slope_max)   # eq (8)-(9)
        if p.mode == MODE_ALTIMETER:
            k = 0.0
        delta_h, h_e, z_d, z_d_rate = depth_command(h, k, u, z, p.h_d, p.T)  # eq (9)
        if p.preview:
            if not gate:
                for i in idx:
                    self._memory.store(self._s + s_hit[i], z_hit[i])
            z_env = self.envelope()
            if z_env is not None and z_env < z_d:
                z_d = z_env
                h_e = z - z_d
                z_d_rate = -u * math.cos(theta) * self._tan_climb
        self._last_z_d = z_d
        self._search.lock()
        return ExtractorOutput(h, k_ab, k_bc, k_ac, delta_h, case, h_e, z_d, True, z_d_rate,
                               z + h, k, 0.0)

    def _update_estimator(self, d, idx, z, theta, u, x, y, psi, dt, ping):
        """``method = 1``: command from the seabed fit of
        :mod:`components.extractor.estimator` (eq E1-E4 there); the hits are
        placed with ``ping``, the pose ``(x, y, z, theta, psi)`` of the ping."""
        p, est, a = self.params, self._est, self._alpha
        t = self._t
        valid = [i in idx for i in range(3)]
        if p.outlier_gate > 0.0:
            idx = self._stuck.filter(d, valid, list(idx), z, theta)
        hits = hit_points(d, [i in idx for i in range(3)], self._return_angles(ping[3]), *ping)
        if p.outlier_gate > 0.0:                   # a repeated range waits (StuckBeamCheck.hold)
            hits, late = self._stuck.hold(hits)
            if late:                               # released: stored late, no ray from here to them
                est.gate(late, t)
        prev = est.fit                             # the fit the gate judges against
        idx = est.gate(hits, t, ping[0], ping[1], ping[2])
        if p.pitchover:
            self._free.store(ping[0], ping[1], ping[2], hits, idx, t, ping[4], prev)
        if p.drop_guidance or p.rise_guidance:
            self._drop.store(hits, idx, t)
        # the paper's slopes of this ping, for the record (not used for the command)
        s_hit, z_hit = track_hits(d, idx, a, z, theta)
        k_ab, k_bc, k_ac, _, case = slopes(idx, s_hit, z_hit, p.slope_max)
        if self._win is not None:
            self._win.new_ping()
        fit = est.update_fit(x, y, psi, t)
        if fit is None or fit.newest_age > p.fit_bridge or fit.s_max < -p.fit_extrapolate \
                or (fit.n < bottom_search.ACQUIRE_POINTS and not self._search.locked):
            return self._lost(z, u, dt)
        # seabed depth (E1), slope and half the curvature under the vehicle: the full window's or (E1w)'s
        win = self._win
        z_sb, a1, a2 = (fit.a0, fit.a1, fit.a2) if win is None else (win.a0, win.a1, win.a2)
        a1_path = a1                               # E4's tangent and rate: a path rounds a break (D29)
        if self._brk is not None and self._brk.found:      # (E1k): after a slope break behind
            z_sb, a1, a2 = self._brk.a0, self._brk.a1, self._brk.a2
        h = z_sb - z                               # vertical altitude
        v_track = u * math.cos(theta)              # along-track speed
        z_d = z_sb - p.h_d - p.fit_margin
        z_d_rate = v_track * a1                    # d(z_sb)/dt along the track
        if p.curvature_lead > 0.0:                 # (E6): the fitted curvature fed forward
            z_d_rate += v_track * 2.0 * a2 * v_track * p.curvature_lead
        if p.pitchover:                            # (E5)
            z_d, z_d_rate = self._free.pitch_over(z_d, z_d_rate, x, y, psi, t, u, v_track, a1, dt)
        if p.drop_guidance:                        # (E7)
            z_d, z_d_rate = self._drop.command(z_d, z_d_rate, x, y, psi, t, u, v_track, a1)
        if p.preview:
            env = est.envelope(t, u, a1_path)      # (E4)
            if env is not None:
                z_env = env[0] + p.preview_margin - p.h_d
                if z_env < z_d:
                    z_d = z_env
                    z_d_rate = v_track * (a1_path - env[1])
        if p.rise_guidance:                        # (E8)
            z_d, z_d_rate = self._rise.command(z_d, z_d_rate, self._drop, x, y, psi, t, u, v_track)
        if p.pitchover:
            self._free.remember(z_d, z_d_rate / v_track if v_track > 0.1 else None)
        delta_h = z_sb - p.h_d - z_d
        h_e = z - z_d
        self._last_z_d = z_d
        self._search.lock()
        return ExtractorOutput(h, k_ab, k_bc, k_ac, delta_h, case, h_e, z_d, True, z_d_rate,
                               z_sb, -a1, -2.0 * a2)

    def _return_angles(self, theta: float):
        """The beam axes, or with ``beam_width_deg`` where the cones' returns
        came from (:func:`components.extractor.returns.return_angles`)."""
        half = 0.5 * self.params.beam_width_deg * DEG
        if half == 0.0:
            return self._alpha
        fit = self._est.fit
        return return_angles(self._alpha, theta, half, fit.a1 if fit is not None else 0.0)

    def _lost(self, z: float, u: float, dt: float) -> ExtractorOutput:
        """No altitude: hold the last command (the current depth if there is
        none) and move it up by lost_climb_rate dt. Before the first lock:
        search for the bottom after pings without returns (:mod:`components.extractor.search`),
        else the estimator holds the current depth unless a return is nearer than h_d / 2 (D10)."""
        p = self.params
        self._free.remember(None, None)
        cmd = self._search.command(z, u, dt)
        if cmd is None and p.method == METHOD_ESTIMATOR and not self._search.locked and not self._search.near:
            cmd = (z, 0.0)                  # level at the current depth (not a host's first, zero inputs)
        if cmd is None:
            z_d = min(z if self._last_z_d is None else self._last_z_d, z) - p.lost_climb_rate * dt
            cmd = (z_d, -p.lost_climb_rate)
        self._last_z_d = cmd[0]
        return ExtractorOutput(0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0, cmd[0], False, cmd[1], 0.0, 0.0, 0.0)
