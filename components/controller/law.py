"""The backstepping depth law (paper eq 10-21, eq 21 in the corrected form of
``docs/conventions.md`` D6) with its command prefilter and extrapolation, and
the heading and surge loops: one call per 50 Hz step.

:mod:`components.controller` documents the law, holds the parameters and is
what the rest of the code uses (:class:`~components.controller.BacksteppingController`
runs a :class:`Law`). This module is written in Cython's pure-Python mode: it
runs as ordinary Python, and when ``tfcosim build`` could compile it
(:mod:`components._compiled`) the compiled copy runs the same expressions, in
the same order, in C doubles, to the same last bit. The annotations
(``cython.double``) only matter to the compiler. ``math.hypot`` is Python's
in both (its rounding differs from the C library's).
"""
import math

try:
    import cython
except ImportError:               # no Cython here: the same code as plain Python
    from .. import _cython_shim as cython

if cython.compiled:
    from cython.cimports.libc.math import asin, atan2, cos, exp, isfinite, sin, sqrt
else:
    from math import asin, atan2, cos, exp, isfinite, sin, sqrt

COMPILED = cython.compiled
"""True when this is the compiled copy."""

_PI = cython.declare(cython.double, math.pi)
_TWO_PI = cython.declare(cython.double, 2.0 * math.pi)
_INPUTS = ("z_d", "z", "theta", "q", "u", "w", "x", "y", "psi", "r", "z_d_rate", "dt")


@cython.cfunc
def _clip(v: cython.double, lim: cython.double) -> cython.double:
    return lim if v > lim else (-lim if v < -lim else v)


@cython.cclass
class Law:
    """The control law for one parameter set; the state is the age of the
    held depth command (``zd_extrapolate = 1``) and the prefilter state
    (``tau_zd > 0``).

    Every coefficient the law uses per call is computed once here (the
    parameters are frozen), so a call does arithmetic only; each constant is
    written exactly as the law's expression computes it, so the results are
    the same to the last bit as evaluating the expressions per call.
    ``output`` is the type :meth:`update` returns (a named tuple of five
    floats, :class:`components.controller.ControllerOutput`).
    """

    __slots__ = ("c1", "c2", "neg_c3", "p1_over_p2", "theta_max", "sin_theta_max", "u_min", "ff",
                 "pull_2k", "m5", "m3_m1", "M_q", "M_qq", "g2_coef", "M_ds", "ds_max", "xg", "yg",
                 "goal_r", "k_psi", "r_max", "m6_kr", "m1_m2", "N_r", "N_rr", "N_dr", "dr_max",
                 "m1_ku", "u_ref", "X_u", "X_uu", "m3", "tau_max", "w_zd", "extrapolate",
                 "extrapolate_max", "held", "age", "ref", "output", "course", "acc") if not cython.compiled else ()
    c1: cython.double
    c2: cython.double
    neg_c3: cython.double
    p1_over_p2: cython.double
    theta_max: cython.double
    sin_theta_max: cython.double
    u_min: cython.double
    ff: cython.bint
    pull_2k: cython.double
    m5: cython.double
    m3_m1: cython.double
    M_q: cython.double
    M_qq: cython.double
    g2_coef: cython.double
    M_ds: cython.double
    ds_max: cython.double
    xg: cython.double
    yg: cython.double
    goal_r: cython.double
    k_psi: cython.double
    r_max: cython.double
    m6_kr: cython.double
    m1_m2: cython.double
    N_r: cython.double
    N_rr: cython.double
    N_dr: cython.double
    dr_max: cython.double
    m1_ku: cython.double
    u_ref: cython.double
    X_u: cython.double
    X_uu: cython.double
    m3: cython.double
    tau_max: cython.double
    w_zd: cython.double
    extrapolate: cython.bint
    extrapolate_max: cython.double
    held: object             # (z_d, z_d_rate) last seen, or None
    age: cython.double       # s since they last changed
    ref: object              # prefilter (z_r, z_r', z_c, z_c') after the last call, or None
    acc: cython.double       # the smoothed acceleration of the prefilter's reference (m/s^2)
    output: object
    course: cython.bint      # steer the course over the ground (input chi), not the heading

    def __init__(self, p, v, output):
        # depth law (eq 10-21)
        self.c1, self.c2 = p.c1, p.c2
        self.neg_c3 = -p.c3
        self.p1_over_p2 = (1.0 / (p.c1 * p.c1)) / p.p2     # p1 / p2 with p1 = 1 / c1^2
        self.theta_max = p.theta_max
        self.sin_theta_max = math.sin(p.theta_max)
        self.u_min = p.u_min
        self.ff = bool(p.feedforward)
        self.pull_2k = 2.0 * p.pullout_curvature_gain if p.pullout_curvature_gain > 0.0 else 0.0
        self.m5 = v.m5
        self.m3_m1 = v.m3 - v.m1
        self.M_q, self.M_qq = v.M_q, v.M_qq
        self.g2_coef = v.z_g * v.W - v.z_b * v.B           # g2 = (z_g W - z_b B) sin(theta)
        self.M_ds = v.M_ds
        self.ds_max = v.delta_s_max
        # heading and surge loops
        self.xg, self.yg, self.goal_r = p.x_goal, p.y_goal, p.goal_radius
        self.k_psi, self.r_max = p.k_psi, p.r_max
        self.m6_kr = v.m6 * p.k_r
        self.m1_m2 = v.m1 - v.m2
        self.N_r, self.N_rr, self.N_dr = v.N_r, v.N_rr, v.N_dr
        self.dr_max = v.delta_r_max
        self.m1_ku = v.m1 * p.k_u
        self.u_ref = p.u_ref
        self.X_u, self.X_uu = v.X_u, v.X_uu
        self.m3 = v.m3
        self.tau_max = p.tau_max
        self.w_zd = 1.0 / p.tau_zd if p.tau_zd > 0.0 else 0.0
        self.extrapolate = bool(p.zd_extrapolate)
        self.extrapolate_max = p.extrapolate_max
        self.output = output
        self.course = bool(p.course_hold)
        self.reset()

    def reset(self) -> None:
        self.held = None
        self.age = 0.0
        self.ref = None
        self.acc = 0.0

    def prefilter_state(self):
        """``(z_r, z_r', z_c, z_c')`` of the prefilter after the last call, or None."""
        return self.ref

    def prefilter_acceleration(self) -> float:
        """The smoothed acceleration of the prefilter's reference after the last call (m/s^2)."""
        return self.acc

    @cython.ccall
    def reference_model(self, z_c: cython.double, z_c_rate: cython.double, z: cython.double,
                        dt: cython.double) -> tuple[cython.double, cython.double]:
        """Advance the depth-command prefilter by ``dt`` (s) with the input of
        the previous call held, then latch ``(z_c, z_c_rate)`` for the next
        interval. Returns ``(z_r, z_r_rate)`` (m, m/s) at the current time; the smoothed
        acceleration is :meth:`prefilter_acceleration`."""
        z_r: cython.double
        v_r: cython.double
        zc0: cython.double
        s0: cython.double
        if self.ref is None:
            z_r, v_r = z, 0.0
        else:
            z_r, v_r, zc0, s0 = self.ref
            if dt > 0.0:
                # exact solution of z_r'' = w^2 (z_c - z_r) + 2 w (z_c' - z_r') for a ramp input:
                # e = z_r - z_c decays as (e0 + (e0' + w e0) t) exp(-w t)
                w: cython.double = self.w_zd
                e0: cython.double = z_r - zc0
                ev0: cython.double = v_r - s0
                b: cython.double = ev0 + w * e0
                ex: cython.double = exp(-w * dt)
                z_r = zc0 + s0 * dt + (e0 + b * dt) * ex
                v_r = s0 + (ev0 - w * b * dt) * ex
                # the reference's acceleration at the new input, which steps at every command
                # update, smoothed over the prefilter's time constant (a third-order reference,
                # D25); it starts at rest with the reference
                a: cython.double = w * (w * (z_c - z_r) + 2.0 * (z_c_rate - v_r))
                self.acc += (a - self.acc) * (1.0 - ex)
        self.ref = (z_r, v_r, z_c, z_c_rate)
        return z_r, v_r

    @cython.ccall
    def effective_command(self, z_d: cython.double, z_d_rate: cython.double,
                          dt: cython.double) -> cython.double:
        """Depth command used by the law: ``z_d`` (paper) or, with
        ``zd_extrapolate``, ``z_d + z_d_rate * age`` (m). Advances the age."""
        if not self.extrapolate:
            return z_d
        key = (z_d, z_d_rate)
        if key != self.held:
            self.held = key
            self.age = 0.0
        else:
            self.age += dt
        age: cython.double = self.age if self.age < self.extrapolate_max else self.extrapolate_max
        return z_d + z_d_rate * age

    @cython.ccall
    def depth_law(self, z_d: cython.double, z: cython.double, theta: cython.double,
                  q: cython.double, u: cython.double, w: cython.double,
                  z_d_rate: cython.double = 0.0, z_d_acc: cython.double = 0.0
                  ) -> tuple[cython.double, cython.double, cython.double]:
        """Stern-plane command of eq (21) before fin saturation:
        ``(delta_s, alpha1, z_e)`` (rad unsaturated, rad, m); ``z_d_acc``
        (m/s^2) the command's acceleration (the prefilter's), whose share of
        alpha_1' is the feed-forward pitch's own rate."""
        c1: cython.double = self.c1
        c2: cython.double = self.c2
        theta_max: cython.double = self.theta_max
        z_e: cython.double = z_d - z                                # depth error, z down (m)
        us: cython.double = u if u > self.u_min else self.u_min      # speed floor of b1 and the feed-forward
        zdr: cython.double = z_d_rate if self.ff else 0.0
        # feed-forward of the command rate: z' = -u sin(theta) (eq 5) solved for theta
        ff: cython.double = asin(_clip(-zdr / us, self.sin_theta_max)) if zdr else 0.0
        raw: cython.double = ff - c1 * z_e                          # virtual pitch command alpha_1 (eq 12)
        saturated: cython.bint = False
        if self.pull_2k:
            # pull-out limit (D19): from a path angle gamma the vehicle levels out on an
            # arc of curvature kappa after losing (1 - cos gamma)/kappa ~ gamma^2/(2 kappa)
            pull: cython.double = sqrt(self.pull_2k * us * abs(z_e))
            if raw > ff + pull or raw < ff - pull:
                raw = ff + _clip(raw - ff, pull)
                saturated = True                        # treated as saturated: no derivative term
        alpha1: cython.double
        alpha1_dot: cython.double
        if raw > theta_max or raw < -theta_max or saturated:
            alpha1 = _clip(raw, theta_max)
            alpha1_dot = 0.0                            # a saturated command has no derivative term
        else:
            alpha1 = raw
            alpha1_dot = -c1 * (zdr + u * sin(theta))   # alpha_1' = ff' - c1 z_e', z_e' = z_d' + u sin(theta)
            if z_d_acc and -self.sin_theta_max < -zdr / us < self.sin_theta_max:
                alpha1_dot -= z_d_acc / (us * cos(ff))  # ff' = d/dt asin(-z_d'/u) at constant u
        theta_e: cython.double = theta - alpha1                     # eq (13)
        theta_e_dot: cython.double = q - alpha1_dot
        q_e: cython.double = q + c2 * theta_e                       # eq (15)
        qdot_des: cython.double = self.neg_c3 * q_e - c2 * theta_e_dot - self.p1_over_p2 * theta_e   # eq (20)
        b1: cython.double = us * us * self.M_ds                     # b1 = u^2 M_ds
        # eq (21); damping d4 = -(M_q + M_qq |q|) >= 0 opposes q, g2 = (z_g W - z_b B) sin(theta)
        delta_s: cython.double = (self.m5 * qdot_des - self.m3_m1 * u * w
                                  + (-(self.M_q + self.M_qq * abs(q))) * q
                                  + self.g2_coef * sin(theta)) / b1
        return delta_s, alpha1, z_e

    def update(self, z_d: cython.double, z: cython.double, theta: cython.double, q: cython.double,
               u: cython.double, w: cython.double, x: cython.double, y: cython.double,
               psi: cython.double, r: cython.double, v_sway: cython.double = 0.0,
               z_d_rate: cython.double = 0.0, *, dt: cython.double = 0.02, chi: cython.double = 0.0):
        """All commands for the current measurements (SI, rad), as ``output``;
        ``dt`` (s) is the time since the previous call (used by
        ``zd_extrapolate`` and the ``tau_zd`` prefilter); ``chi`` (rad) is the
        course over the ground, steered instead of ``psi`` with ``course_hold``."""
        # one finiteness test of the sum; only when it fails (a non-finite input, or
        # finite inputs that overflow) are the inputs looked at one by one
        if not isfinite(z_d + z + theta + q + u + w + x + y + psi + r + z_d_rate + dt):
            for name, val in zip(_INPUTS, (z_d, z, theta, q, u, w, x, y, psi, r, z_d_rate, dt)):
                if not math.isfinite(val):
                    raise ValueError(f"input {name}={val!r} is not finite")
        rate: cython.double = z_d_rate
        acc: cython.double = 0.0
        z_cmd: cython.double
        if self.extrapolate:
            z_cmd = self.effective_command(z_d, z_d_rate, dt)
        else:
            z_cmd = z_d
        if self.w_zd:
            extrapolating: cython.bint = self.extrapolate and self.age < self.extrapolate_max
            slope: cython.double = z_d_rate if (extrapolating and self.ff) else 0.0
            z_cmd, rate = self.reference_model(z_cmd, slope, z, dt)
            if self.ff:
                acc = self.acc
        ds: cython.double
        alpha1: cython.double
        z_e: cython.double
        ds, alpha1, z_e = self.depth_law(z_cmd, z, theta, q, u, w, rate, acc)
        lim: cython.double = self.ds_max
        ds = lim if ds > lim else (-lim if ds < -lim else ds)

        # heading: line of sight to the goal, model-based yaw-rate loop; with course_hold
        # the course over the ground is steered to it (the crab angle against a current)
        dx: cython.double = self.xg - x
        dy: cython.double = self.yg - y
        e_psi: cython.double
        steered: cython.double = chi if self.course else psi
        if math.hypot(dx, dy) > self.goal_r:
            e_psi = (atan2(dy, dx) - steered + _PI) % _TWO_PI - _PI     # wrap_angle, inlined
        else:
            e_psi = 0.0
        r_d: cython.double = self.k_psi * e_psi
        lim = self.r_max
        r_d = lim if r_d > lim else (-lim if r_d < -lim else r_d)
        us: cython.double = u if u > self.u_min else self.u_min
        b2: cython.double = us * us * self.N_dr                     # b2 = u^2 N_dr
        # yaw rate: m6 r' = (m1 - m2) u v - d5 r + b2 delta_r set to m6 k_r (r_d - r),
        # d5 = -(N_r + N_rr |r|) >= 0
        dr: cython.double = (self.m6_kr * (r_d - r) - self.m1_m2 * u * v_sway
                             + (-(self.N_r + self.N_rr * abs(r))) * r) / b2
        lim = self.dr_max
        dr = lim if dr > lim else (-lim if dr < -lim else dr)

        # surge: m1 u' = ... - d1 u + tau set to m1 k_u (u_ref - u), d1 = -(X_u + X_uu |u|) >= 0
        tau: cython.double = (self.m1_ku * (self.u_ref - u) + (-(self.X_u + self.X_uu * abs(u))) * u
                              + self.m3 * w * q)
        lim = self.tau_max
        tau = lim if tau > lim else (-lim if tau < -lim else tau)
        return _new(self.output, (ds, dr, tau, alpha1, z_e))


_new = tuple.__new__
