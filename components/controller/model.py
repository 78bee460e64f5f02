"""Backstepping depth controller (paper eq 10-21; eq 21 in the corrected form of ``docs/conventions.md`` D6)
with pitch-command saturation, plus simple heading and speed loops.

Depth loop (vertical plane, eq 5 kinematics ``z' = -u sin(theta)``):

* ``z_e = z_d - z`` (m), virtual pitch command
  ``alpha_1 = sat(theta_ff - c1 z_e, theta_max)`` (rad), where
  ``theta_ff = asin(-z_d_rate / u)`` is an optional feed-forward of the
  command rate (0 in the paper);
* optional pull-out limit (``pullout_curvature_gain = k > 0``):
  ``alpha_1 - theta_ff`` is limited to ``+-sqrt(2 k u |z_e|)`` before the
  pitch limit, so that a vehicle diving or climbing towards its command can
  still level out on a path of curvature ``k u`` (D19);
* ``theta_e = theta - alpha_1``, ``q_e = q + c2 theta_e``,
  ``p1 = 1 / c1^2``;
* ``theta_e' = q - alpha_1'`` with ``alpha_1' = -c1 (z_d_rate + u sin theta)``
  while alpha_1 is not saturated and 0 while it is (D7: keeping the
  derivative of a saturated command biases the vehicle on long slopes);
* eq (21): ``delta_s = (m5 q'_des - (m3 - m1) u w + d4 q + g2) / b1`` with
  ``q'_des = -c3 q_e - c2 theta_e' - (p1/p2) theta_e`` and ``b1 = u^2 M_ds``.
  For the paper's literal law (``z_d_rate = 0``, unsaturated) this is
  exactly ``(m5/b1)(-c3 q_e - c2 (q + c1 u sin theta) - (p1/p2) theta_e)
  - (1/b1)((m3 - m1) u w - d4 q - g2 m5)`` with the paper's g2 per unit
  inertia.

Optional command extrapolation (``zd_extrapolate = 1``, off by default): the
extractor's 2 Hz command is held between pings; the controller then uses
``z_d + z_d_rate (t - t_ping)`` instead, with ``t - t_ping`` the time since the
command inputs last changed (accumulated from the ``dt`` of each call, capped
at ``extrapolate_max``), which turns the staircase of a slope into a ramp.

Optional depth-command prefilter (``tau_zd > 0``, off by default = paper):
a critically damped second-order reference model

    z_r'' = w^2 (z_c - z_r) + 2 w (z_c' - z_r'),   w = 1 / tau_zd,

driven by the command the law would otherwise use (``z_c`` = held ``z_d``
or, with ``zd_extrapolate``, the extrapolated ramp, slope ``z_c'`` =
``z_d_rate`` while extrapolating below ``extrapolate_max``, else 0). It is
integrated exactly over each call's ``dt`` with the input of the previous
call held (zero-order hold of the ramp): relative to the ramp the error
``e = z_r - z_c`` decays as ``(e0 + (e0' + w e0) t) exp(-w t)``. The law
then uses ``z_r`` as the depth command and ``z_r'`` as its rate
(feed-forward and ``alpha_1'``). The state starts at the measured depth at
the first call after ``reset`` (``z_r = z``, ``z_r' = 0``), so a step of the
command gives ``z_r = z + (z_d - z)(1 - (1 + w t) exp(-w t))``.
With the feed-forward on, ``alpha_1'`` also carries the feed-forward pitch's
own rate, ``-z_r''/(u cos(asin(-z_r'/u)))`` (``docs/conventions.md`` D25):
``z_r''`` is the reference's acceleration at the latched input, which steps
at every command update, smoothed by a first-order lag of time constant
``tau_zd`` (zero at the first call: the reference starts at rest).

Heading: line-of-sight to ``(x_goal, y_goal)`` with a model-based yaw-rate
loop. Speed: model-based surge loop to ``u_ref``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from .. import _compiled
from .._params import ParameterError, check_finite, check_positive, param
from ..vehicle.model import VehicleParams

_TOP = __package__.rsplit(".", 1)[0]     # the physics package, under whatever name it was imported
__all__ = ["ControllerParams", "ControllerOutput", "BacksteppingController", "wrap_angle"]

DEG = math.pi / 180.0


@dataclass(frozen=True)
class ControllerParams:
    c1: float = param(1.5, "1/m", "depth-error gain of the virtual pitch command", "paper §4")
    c2: float = param(5.0, "1/s", "pitch-error gain", "paper §4")
    c3: float = param(2.5, "1/s", "pitch-rate-error gain", "paper §4")
    p2: float = param(3.0, "1", "Lyapunov weight of the pitch-rate error", "paper §4")
    theta_max: float = param(25.0 * DEG, "rad", "limit of the virtual pitch command alpha_1",
                             "project choice (docs/conventions.md D7): without a limit the loop diverges; above the 19 deg Table 3 slope")
    feedforward: int = param(1, "1", "1 = use z_d_rate as pitch feed-forward, 0 = paper's law (z_d' = 0)",
                             "docs/conventions.md")
    zd_extrapolate: int = param(0, "1",
                                "1 = extrapolate the held 2 Hz command, z_d + z_d_rate (t - t_ping); "
                                "0 = use z_d as held (paper)", "project option against the 2 Hz command steps, docs/conventions.md D15")
    extrapolate_max: float = param(1.0, "s", "longest time a held command is extrapolated",
                                   "two ping periods; bounds the ramp if pings stop changing")
    tau_zd: float = param(0.0, "s",
                          "time constant of the critically damped 2nd-order depth-command prefilter "
                          "(reference model z_r, z_r' fed by z_d / the extrapolated ramp); 0 = off (paper)",
                          "docs/conventions.md D17")
    pullout_curvature_gain: float = param(0.0, "s/m2",
                                          "pull-out limit of the virtual pitch command: |alpha_1 - theta_ff| <= "
                                          "sqrt(2 k u |z_e|), the pitch from which the vehicle can level out within "
                                          "the depth error on a path of curvature k u; 0 = off (paper)",
                                          "docs/conventions.md D19; half the measured 0.031 1/m per m/s")
    u_min: float = param(0.5, "m/s", "speed floor used in b1 = u^2 M_ds and the feed-forward",
                         "avoids division by ~0 at standstill")
    u_ref: float = param(2.0, "m/s", "surge speed reference", "paper §4.3")
    x_goal: float = param(400.0, "m", "goal north position", "paper §4.3")
    y_goal: float = param(400.0, "m", "goal east position", "paper §4.3")
    goal_radius: float = param(5.0, "m", "inside this distance the heading is held", "")
    k_psi: float = param(0.2, "1/s", "heading-error to yaw-rate gain", "line-of-sight guidance")
    course_hold: int = param(0, "1", "1 = steer the course over the ground (input chi) to the goal, "
                             "holding the track against a current; 0 = steer the heading (as without current)",
                             "course control with the DVL's ground velocity (Fossen 2011, 10.3)")
    r_max: float = param(0.1, "rad/s", "yaw-rate command limit", "")
    k_r: float = param(1.0, "1/s", "yaw-rate loop bandwidth", "")
    k_u: float = param(0.5, "1/s", "surge-speed loop bandwidth", "")
    tau_max: float = param(2000.0, "N", "thrust limit", "about 3x the drag at 2 m/s")

    def __post_init__(self):
        for n in ("c1", "c2", "c3", "p2", "theta_max", "u_min", "k_psi", "r_max", "k_r", "k_u",
                  "tau_max", "goal_radius", "extrapolate_max"):
            check_positive(n, getattr(self, n))
        for n in ("u_ref", "x_goal", "y_goal"):
            check_finite(n, getattr(self, n))
        check_finite("tau_zd", self.tau_zd)
        if self.course_hold not in (0, 1):
            raise ParameterError("course_hold", self.course_hold, "must be 0 or 1")
        check_finite("pullout_curvature_gain", self.pullout_curvature_gain)
        if self.pullout_curvature_gain < 0:
            raise ParameterError("pullout_curvature_gain", self.pullout_curvature_gain, "must be >= 0 (0 = off)")
        if self.tau_zd < 0:
            raise ParameterError("tau_zd", self.tau_zd, "must be >= 0 (0 = prefilter off)")
        if self.theta_max >= math.pi / 2:
            raise ParameterError("theta_max", self.theta_max, "must be < pi/2")
        if self.feedforward not in (0, 1):
            raise ParameterError("feedforward", self.feedforward, "must be 0 or 1")
        if self.zd_extrapolate not in (0, 1):
            raise ParameterError("zd_extrapolate", self.zd_extrapolate, "must be 0 or 1")


class ControllerOutput(NamedTuple):
    delta_s: float   #: stern-plane command after saturation (rad)
    delta_r: float   #: rudder command after saturation (rad)
    tau_u: float     #: surge thrust (N)
    theta_d: float   #: virtual pitch command alpha_1 after saturation (rad)
    z_e: float       #: depth error z_d - z (m)


_PI = math.pi
_TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi) (rad)."""
    return (a + _PI) % _TWO_PI - _PI


class BacksteppingController:
    """Control law; ``update`` maps the current measurements to the actuator
    commands held until the next call. The state is the age of the held
    depth command (``zd_extrapolate = 1``) and the prefilter state
    (``tau_zd > 0``).

    The law itself is :class:`components.controller.law.Law` (compiled when a
    copy for its source was built, :mod:`components._compiled`); its methods
    are this object's ``update``, ``depth_law``, ``reference_model``,
    ``effective_command`` and ``reset``, bound once (no extra call layer).

    ``update(z_d, z, theta, q, u, w, x, y, psi, r, v_sway=0.0, z_d_rate=0.0, *, dt=0.02, chi=0.0)``
    returns a :class:`ControllerOutput` for the current measurements (SI,
    rad); ``dt`` (s) is the time since the previous call (used by
    ``zd_extrapolate`` and the ``tau_zd`` prefilter). ``depth_law(z_d, z,
    theta, q, u, w, z_d_rate=0.0)`` is the stern-plane command of eq (21)
    before fin saturation, ``(delta_s, alpha1, z_e)`` (rad unsaturated, rad,
    m).
    """

    def __init__(self, params: ControllerParams = ControllerParams(),
                 vehicle: VehicleParams = VehicleParams()):
        self.params = params
        self.vehicle = vehicle
        mod = _compiled.load(_TOP, "controller.law")
        self.compiled = bool(mod.COMPILED)   # True when the compiled law runs (components._compiled)
        law = self._law = mod.Law(params, vehicle, ControllerOutput)
        self.update = law.update
        self.depth_law = law.depth_law
        self.reference_model = law.reference_model
        self.effective_command = law.effective_command
        self.reset = law.reset

    @property
    def prefilter_state(self):
        """``(z_r, z_r', z_c, z_c')`` of the ``tau_zd`` prefilter after the last call, or None."""
        return self._law.prefilter_state()

    @property
    def prefilter_acceleration(self) -> float:
        """The smoothed acceleration of the prefilter's reference (m/s^2) the law used last."""
        return self._law.prefilter_acceleration()
