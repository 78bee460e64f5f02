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

Heading: line-of-sight to ``(x_goal, y_goal)`` with a model-based yaw-rate
loop. Speed: model-based surge loop to ``u_ref``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ._params import ParameterError, check_finite, check_positive, param
from .vehicle import VehicleParams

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


def _clip(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


class BacksteppingController:
    """Control law; ``update`` maps the current measurements to the actuator
    commands held until the next call. The state is the age of the held
    depth command (``zd_extrapolate = 1``) and the prefilter state
    (``tau_zd > 0``).

    Every coefficient the law uses per call is computed once here (the
    parameters are frozen), so a call does arithmetic only; each constant is
    written exactly as the law's expression computes it, so the results are
    the same to the last bit as evaluating the expressions per call."""

    def __init__(self, params: ControllerParams = ControllerParams(),
                 vehicle: VehicleParams = VehicleParams()):
        self.params = params
        self.vehicle = vehicle
        p, v = params, vehicle
        # depth law (eq 10-21)
        self._c1, self._c2 = p.c1, p.c2
        self._neg_c3 = -p.c3
        self._p1_over_p2 = (1.0 / (p.c1 * p.c1)) / p.p2     # p1 / p2 with p1 = 1 / c1^2
        self._theta_max = p.theta_max
        self._sin_theta_max = math.sin(p.theta_max)
        self._u_min = p.u_min
        self._ff = bool(p.feedforward)
        self._pull_2k = 2.0 * p.pullout_curvature_gain if p.pullout_curvature_gain > 0.0 else 0.0
        self._m5 = v.m5
        self._m3_m1 = v.m3 - v.m1
        self._M_q, self._M_qq = v.M_q, v.M_qq
        self._g2_coef = v.z_g * v.W - v.z_b * v.B           # g2 = (z_g W - z_b B) sin(theta)
        self._M_ds = v.M_ds
        self._ds_max = v.delta_s_max
        # heading and surge loops
        self._xg, self._yg, self._goal_r = p.x_goal, p.y_goal, p.goal_radius
        self._k_psi, self._r_max = p.k_psi, p.r_max
        self._m6_kr = v.m6 * p.k_r
        self._m1_m2 = v.m1 - v.m2
        self._N_r, self._N_rr, self._N_dr = v.N_r, v.N_rr, v.N_dr
        self._dr_max = v.delta_r_max
        self._m1_ku = v.m1 * p.k_u
        self._u_ref = p.u_ref
        self._X_u, self._X_uu = v.X_u, v.X_uu
        self._m3 = v.m3
        self._tau_max = p.tau_max
        self._w_zd = 1.0 / p.tau_zd if p.tau_zd > 0.0 else 0.0
        self.reset()

    def reset(self) -> None:
        self._held = None       # (z_d, z_d_rate) last seen
        self._age = 0.0         # s since they last changed
        self._ref = None        # prefilter (z_r, z_r', z_c, z_c') after the last call

    def reference_model(self, z_c: float, z_c_rate: float, z: float, dt: float):
        """Advance the depth-command prefilter by ``dt`` (s) with the input of
        the previous call held, then latch ``(z_c, z_c_rate)`` for the next
        interval. Returns ``(z_r, z_r_rate)`` (m, m/s) at the current time."""
        if self._ref is None:
            z_r, v_r = z, 0.0
        else:
            z_r, v_r, zc0, s0 = self._ref
            if dt > 0.0:
                # exact solution of z_r'' = w^2 (z_c - z_r) + 2 w (z_c' - z_r') for a ramp input:
                # e = z_r - z_c decays as (e0 + (e0' + w e0) t) exp(-w t)
                w = self._w_zd
                e0, ev0 = z_r - zc0, v_r - s0
                b = ev0 + w * e0
                ex = math.exp(-w * dt)
                z_r = zc0 + s0 * dt + (e0 + b * dt) * ex
                v_r = s0 + (ev0 - w * b * dt) * ex
        self._ref = (z_r, v_r, z_c, z_c_rate)
        return z_r, v_r

    def effective_command(self, z_d: float, z_d_rate: float, dt: float) -> float:
        """Depth command used by the law: ``z_d`` (paper) or, with
        ``zd_extrapolate``, ``z_d + z_d_rate * age`` (m). Advances the age."""
        p = self.params
        if not p.zd_extrapolate:
            return z_d
        key = (z_d, z_d_rate)
        if key != self._held:
            self._held = key
            self._age = 0.0
        else:
            self._age += dt
        age = self._age if self._age < p.extrapolate_max else p.extrapolate_max
        return z_d + z_d_rate * age

    def depth_law(self, z_d: float, z: float, theta: float, q: float, u: float, w: float,
                  z_d_rate: float = 0.0):
        """Stern-plane command of eq (21) before fin saturation.

        Returns
        -------
        (delta_s, alpha1, z_e) : (float, float, float)
            rad (unsaturated), rad, m.
        """
        c1, c2 = self._c1, self._c2
        theta_max = self._theta_max
        z_e = z_d - z                                   # depth error, z down (m)
        us = u if u > self._u_min else self._u_min      # speed floor of b1 and the feed-forward
        zdr = z_d_rate if self._ff else 0.0
        # feed-forward of the command rate: z' = -u sin(theta) (eq 5) solved for theta
        ff = math.asin(_clip(-zdr / us, self._sin_theta_max)) if zdr else 0.0
        raw = ff - c1 * z_e                             # virtual pitch command alpha_1 (eq 12)
        saturated = False
        if self._pull_2k:
            # pull-out limit (D19): from a path angle gamma the vehicle levels out on an
            # arc of curvature kappa after losing (1 - cos gamma)/kappa ~ gamma^2/(2 kappa)
            pull = math.sqrt(self._pull_2k * us * abs(z_e))
            if raw > ff + pull or raw < ff - pull:
                raw = ff + _clip(raw - ff, pull)
                saturated = True                        # treated as saturated: no derivative term
        if raw > theta_max or raw < -theta_max or saturated:
            alpha1 = _clip(raw, theta_max)
            alpha1_dot = 0.0                            # a saturated command has no derivative term
        else:
            alpha1 = raw
            alpha1_dot = -c1 * (zdr + u * math.sin(theta))   # alpha_1' = -c1 z_e', z_e' = z_d' + u sin(theta)
        theta_e = theta - alpha1                        # eq (13)
        theta_e_dot = q - alpha1_dot
        q_e = q + c2 * theta_e                          # eq (15)
        qdot_des = self._neg_c3 * q_e - c2 * theta_e_dot - self._p1_over_p2 * theta_e   # eq (20)
        b1 = us * us * self._M_ds                       # b1 = u^2 M_ds
        # eq (21); damping d4 = -(M_q + M_qq |q|) >= 0 opposes q, g2 = (z_g W - z_b B) sin(theta)
        delta_s = (self._m5 * qdot_des - self._m3_m1 * u * w + (-(self._M_q + self._M_qq * abs(q))) * q
                   + self._g2_coef * math.sin(theta)) / b1
        return delta_s, alpha1, z_e

    def update(self, z_d: float, z: float, theta: float, q: float, u: float, w: float,
               x: float, y: float, psi: float, r: float, v_sway: float = 0.0,
               z_d_rate: float = 0.0, *, dt: float = 0.02) -> ControllerOutput:
        """All commands for the current measurements (SI, rad); ``dt`` (s) is
        the time since the previous call (used by ``zd_extrapolate`` and the
        ``tau_zd`` prefilter)."""
        # one finiteness test of the sum; only when it fails (a non-finite input, or
        # finite inputs that overflow) are the inputs looked at one by one
        if not math.isfinite(z_d + z + theta + q + u + w + x + y + psi + r + z_d_rate + dt):
            for name, val in (("z_d", z_d), ("z", z), ("theta", theta), ("q", q), ("u", u),
                              ("w", w), ("x", x), ("y", y), ("psi", psi), ("r", r),
                              ("z_d_rate", z_d_rate), ("dt", dt)):
                if not math.isfinite(val):
                    raise ValueError(f"input {name}={val!r} is not finite")
        p = self.params
        rate = z_d_rate
        if p.zd_extrapolate:
            z_cmd = self.effective_command(z_d, z_d_rate, dt)
        else:
            z_cmd = z_d
        if self._w_zd:
            extrapolating = p.zd_extrapolate and self._age < p.extrapolate_max
            slope = z_d_rate if (extrapolating and p.feedforward) else 0.0
            z_cmd, rate = self.reference_model(z_cmd, slope, z, dt)
        ds, alpha1, z_e = self.depth_law(z_cmd, z, theta, q, u, w, rate)
        lim = self._ds_max
        ds = lim if ds > lim else (-lim if ds < -lim else ds)

        # heading: line of sight to the goal, model-based yaw-rate loop
        dx, dy = self._xg - x, self._yg - y
        if math.hypot(dx, dy) > self._goal_r:
            e_psi = (math.atan2(dy, dx) - psi + _PI) % _TWO_PI - _PI     # wrap_angle, inlined
        else:
            e_psi = 0.0
        r_d, lim = self._k_psi * e_psi, self._r_max
        r_d = lim if r_d > lim else (-lim if r_d < -lim else r_d)
        us = u if u > self._u_min else self._u_min
        b2 = us * us * self._N_dr                       # b2 = u^2 N_dr
        # yaw rate: m6 r' = (m1 - m2) u v - d5 r + b2 delta_r set to m6 k_r (r_d - r),
        # d5 = -(N_r + N_rr |r|) >= 0
        dr = (self._m6_kr * (r_d - r) - self._m1_m2 * u * v_sway
              + (-(self._N_r + self._N_rr * abs(r))) * r) / b2
        lim = self._dr_max
        dr = lim if dr > lim else (-lim if dr < -lim else dr)

        # surge: m1 u' = ... - d1 u + tau set to m1 k_u (u_ref - u), d1 = -(X_u + X_uu |u|) >= 0
        tau = self._m1_ku * (self._u_ref - u) + (-(self._X_u + self._X_uu * abs(u))) * u + self._m3 * w * q
        lim = self._tau_max
        tau = lim if tau > lim else (-lim if tau < -lim else tau)
        return ControllerOutput(ds, dr, tau, alpha1, z_e)
