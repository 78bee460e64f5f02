"""5-DOF AUV dynamics (paper eq 1-2, SNAME/NED conventions of ``docs/conventions.md``).

State ``s = (x, y, z, theta, psi, u, v, w, q, r)``:

* ``x, y, z`` -- earth-frame position, north/east/down (m); ``z`` is depth.
* ``theta`` -- pitch, positive nose-up (rad); ``psi`` -- yaw, clockwise
  from north (rad).
* ``u, v, w`` -- body-frame surge/sway/heave velocity (m/s).
* ``q, r`` -- body-frame pitch/yaw rate (rad/s).

Inputs: stern plane ``delta_s`` (rad), rudder ``delta_r`` (rad), surge
thrust ``tau_u`` (N).

The equations are the paper's eq (1)-(2) with the sign and unit fixes of
``docs/conventions.md``: damping opposes motion (``d = -(X_u + X_uu|u|)``),
the restoring terms are a force ``(W - B) cos(theta)`` and a moment
``(z_g W - z_b B) sin(theta)`` (the paper multiplies both by an inertia), and
the fins enter as ``u^2 M_ds delta_s`` and ``u^2 N_dr delta_r``.

The equations are written once, labelled, in :func:`make_derivatives`
(the signs are stated where they are applied); :func:`derivatives` evaluates
them for a state tuple, :func:`rk4_step` is the textbook RK4 step of them and
:class:`AuvDynamics` holds the state and steps it with the same RK4 unrolled.
Everything is scalar Python (``math``) because one RK4 step of ten states is
far cheaper without numpy's per-call overhead.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple, Tuple

from ._params import (ParameterError, check_finite, check_positive, fields_with_meta,
                      param)

__all__ = ["VehicleParams", "VehicleInitial", "VehicleOutputs", "STATE_NAMES",
           "make_derivatives", "derivatives", "rk4_step", "AuvDynamics", "DEG"]

DEG = math.pi / 180.0
STATE_NAMES = ("x", "y", "z", "theta", "psi", "u", "v", "w", "q", "r")

#: Length scale implied by Table 2: I_y = m L^2 / 12 gives L = 4.77 m. Used to
#: scale the heave/sway added masses to pitch/yaw added inertias (strip theory:
#: M_qdot = Z_wdot L^2/12 = Z_wdot I_y / m), see docs/parameters.md.
_TABLE2_M = 5.0e3
_TABLE2_IY = 9.5e3
_TABLE2_IZ = 1.0e4


@dataclass(frozen=True)
class VehicleParams:
    """Vehicle coefficients (SI). Table 2 values as printed; the rest chosen in
    ``docs/parameters.md`` for a 5 t neutrally buoyant vehicle."""

    m: float = param(5.0e3, "kg", "vehicle mass", "paper Table 2")
    W: float = param(4.9e4, "N", "weight", "paper Table 2")
    B: float = param(4.9e4, "N", "buoyancy", "neutral buoyancy (B = W); paper omits")
    Iy: float = param(9.5e3, "kg.m2", "moment of inertia about body y", "paper Table 2")
    Iz: float = param(1.0e4, "kg.m2", "moment of inertia about body z", "paper Table 2")
    X_udot: float = param(-350.0, "kg", "surge added mass", "paper Table 2")
    Y_vdot: float = param(-2.5e4, "kg", "sway added mass", "paper Table 2")
    Z_wdot: float = param(-1.0e4, "kg", "heave added mass", "paper Table 2")
    M_qdot: float = param(-1.0e4 * _TABLE2_IY / _TABLE2_M, "kg.m2", "pitch added inertia",
                          "strip theory Z_wdot*L^2/12 with L^2/12 = Iy/m (paper omits)")
    N_rdot: float = param(-2.5e4 * _TABLE2_IZ / _TABLE2_M, "kg.m2", "yaw added inertia",
                          "strip theory Y_vdot*L^2/12 with L^2/12 = Iz/m (paper omits)")
    X_u: float = param(-100.0, "kg/s", "linear surge damping",
                       "skin friction at low speed, ~25 % of quadratic drag at 2 m/s (paper omits)")
    Y_v: float = param(-3.0e4, "kg/s", "linear sway damping (hull lift)",
                       "same as Z_w by hull symmetry (paper omits)")
    Z_w: float = param(-3.0e4, "kg/s", "linear heave damping (hull lift)",
                       "-2e4..-5e4 kept two independent simulations controllable; keeps w/u small (paper omits)")
    M_q: float = param(-2.0e4, "kg.m2/s", "linear pitch damping",
                       "keeps open-loop pitch-heave stable up to 3 m/s against the Munk moment (paper omits)")
    N_r: float = param(-2.0e4, "kg.m2/s", "linear yaw damping", "same as M_q by symmetry (paper omits)")
    X_uu: float = param(-100.0, "kg/m", "quadratic surge drag", "paper Table 2 (X_u|u|)")
    Y_vv: float = param(-450.0, "kg/m", "quadratic sway drag", "paper Table 2 (Y_v|v|)")
    Z_ww: float = param(-677.0, "kg/m", "quadratic heave drag", "paper Table 2 (Z_w|w|)")
    M_qq: float = param(-6.0e4, "kg.m2", "quadratic pitch damping", "paper Table 2 (M_q|q|)")
    N_rr: float = param(-1.9e3, "kg.m2", "quadratic yaw damping", "paper Table 2 (N_r|r|)")
    M_ds: float = param(-1.75e3, "kg", "stern-plane moment coefficient (b1 = u^2 M_ds)",
                        "paper Table 2 (M_delta_s)")
    N_dr: float = param(-1.85e3, "kg", "rudder moment coefficient (b2 = u^2 N_dr)",
                        "paper Table 2 (N_delta_r)")
    z_g: float = param(0.02, "m", "centre of gravity below the body origin",
                       "BG = 2 cm, typical of large survey AUVs (paper omits)")
    z_b: float = param(0.0, "m", "centre of buoyancy below the body origin",
                       "body origin at the centre of buoyancy")
    delta_s_max: float = param(25.0 * DEG, "rad", "stern-plane deflection limit",
                               "+-25 deg, typical of AUV control fins (paper omits)")
    delta_r_max: float = param(25.0 * DEG, "rad", "rudder deflection limit",
                               "+-25 deg, typical of AUV control fins (paper omits)")
    dt_internal: float = param(0.02, "s", "largest internal RK4 step",
                               "paper: dynamics integrated at 50 Hz")

    def __post_init__(self):
        for f in fields_with_meta(self):
            check_finite(f.name, getattr(self, f.name))
        for name in ("m", "W", "B", "Iy", "Iz", "delta_s_max", "delta_r_max", "dt_internal"):
            check_positive(name, getattr(self, name))
        for name in ("m1", "m2", "m3", "m5", "m6"):
            if getattr(self, name) <= 0:
                raise ParameterError(name, getattr(self, name),
                                     "mass plus added mass must be > 0 (check the *dot coefficients)")
        for name in ("X_u", "Y_v", "Z_w", "M_q", "N_r", "X_uu", "Y_vv", "Z_ww", "M_qq", "N_rr"):
            if getattr(self, name) > 0:
                raise ParameterError(name, getattr(self, name),
                                     "damping derivatives must be <= 0 (damping opposes motion)")

    # Paper's lumped inertias (eq 2)
    @property
    def m1(self) -> float:
        return self.m - self.X_udot

    @property
    def m2(self) -> float:
        return self.m - self.Y_vdot

    @property
    def m3(self) -> float:
        return self.m - self.Z_wdot

    @property
    def m5(self) -> float:
        return self.Iy - self.M_qdot

    @property
    def m6(self) -> float:
        return self.Iz - self.N_rdot

    def d1(self, u: float) -> float:
        """Surge damping coefficient (kg/s), >= 0."""
        return -(self.X_u + self.X_uu * abs(u))

    def d3(self, w: float) -> float:
        """Heave damping coefficient (kg/s), >= 0."""
        return -(self.Z_w + self.Z_ww * abs(w))

    def d4(self, q: float) -> float:
        """Pitch damping coefficient (kg m^2/s), >= 0."""
        return -(self.M_q + self.M_qq * abs(q))

    def d5(self, r: float) -> float:
        """Yaw damping coefficient (kg m^2/s), >= 0."""
        return -(self.N_r + self.N_rr * abs(r))

    def restoring_moment(self, theta: float) -> float:
        """Hydrostatic pitch moment term g2 = (z_g W - z_b B) sin(theta) (N m)."""
        return (self.z_g * self.W - self.z_b * self.B) * math.sin(theta)


@dataclass(frozen=True)
class VehicleInitial:
    """Initial state; velocities other than surge start at zero."""

    x0: float = param(0.0, "m", "initial north position", "")
    y0: float = param(0.0, "m", "initial east position", "")
    z0: float = param(60.0, "m", "initial depth", "")
    theta0: float = param(0.0, "rad", "initial pitch", "")
    psi0: float = param(0.0, "rad", "initial yaw", "")
    u0: float = param(2.0, "m/s", "initial surge speed", "paper: 2 m/s mission speed")

    def __post_init__(self):
        for f in fields_with_meta(self):
            check_finite(f.name, getattr(self, f.name))
        if abs(self.theta0) >= math.pi / 2:
            raise ParameterError("theta0", self.theta0, "must lie in (-pi/2, pi/2)")

    def state(self) -> Tuple[float, ...]:
        return (self.x0, self.y0, self.z0, self.theta0, self.psi0, self.u0, 0.0, 0.0, 0.0, 0.0)


class VehicleOutputs(NamedTuple):
    x: float
    y: float
    z: float
    theta: float
    psi: float
    u: float
    v: float
    w: float
    q: float
    r: float


def make_derivatives(p: VehicleParams):
    """The vehicle's equations of motion, eq (1)-(2), for one parameter set.

    Returns ``f(theta, psi, u, v, w, q, r, delta_s, delta_r, tau_u)`` giving
    the time derivative of the state ``(x, y, z, theta, psi, u, v, w, q, r)``
    as a tuple of 10 floats (m/s, rad/s, m/s^2, rad/s^2). The position does
    not enter the equations, so ``f`` does not take it. Every coefficient is
    bound once as a local constant (the parameters are frozen); this is the
    one form of the equations, used by :meth:`AuvDynamics.step`,
    :func:`rk4_step` and :func:`derivatives`.

    Sign conventions (``docs/conventions.md`` D1, D2), applied below:

    * ``theta`` nose-up positive, ``z`` down: ``z' = -u sin(theta) + ...``;
    * damping opposes motion: the paper's ``-d_i x`` with
      ``d_i = -(X + X_|x| |x|) >= 0`` for Table 2's negative derivatives, so
      the force is ``+(X + X_|x| |x|) x``;
    * restoring: heave force ``+(W - B) cos(theta)``, pitch moment
      ``-(z_g W - z_b B) sin(theta)`` (the paper's ``g1 m3`` and ``g2 m5``
      with its per-unit-inertia g1, g2);
    * fins: ``b1 delta_s = u^2 M_ds delta_s``, ``b2 delta_r = u^2 N_dr delta_r``
      (delta_s, delta_r already saturated).
    """
    m1, m2, m3, m5, m6 = p.m1, p.m2, p.m3, p.m5, p.m6       # lumped inertias of eq (2)
    im1, im2, im3, im5, im6 = 1 / m1, 1 / m2, 1 / m3, 1 / m5, 1 / m6
    Xu, Xuu, Yv, Yvv, Zw, Zww = p.X_u, p.X_uu, p.Y_v, p.Y_vv, p.Z_w, p.Z_ww
    Mq, Mqq, Nr, Nrr = p.M_q, p.M_qq, p.N_r, p.N_rr
    Mds, Ndr = p.M_ds, p.N_dr
    WB = p.W - p.B                      # g1 m3 of the paper: (W - B) cos(theta) is a force
    BGW = p.z_g * p.W - p.z_b * p.B     # g2 m5 of the paper: (z_g W - z_b B) sin(theta) is a moment
    m31, m12 = m3 - m1, m1 - m2
    cos, sin = math.cos, math.sin

    # |x| is written as (x if x > 0.0 else -x): the same value as math.fabs, without a call
    def f(th, ps, u, v, w, q, r, ds, dr, tu):
        cth, sth = cos(th), sin(th)
        cps, sps = cos(ps), sin(ps)
        uu = u * u
        return (u * cps * cth - v * sps + w * cps * sth,          # eq (1) x'
                u * sps * cth + v * cps + w * sps * sth,          # eq (1) y'
                -u * sth + w * cth,                               # eq (1) z' (z down, theta nose-up)
                q,                                                # eq (1) theta'
                r / cth,                                          # eq (1) psi'
                # eq (2) m1 u' = m2 v r - m3 w q - d1 u + tau_u,  -d1 = X_u + X_uu |u|
                (m2 * v * r - m3 * w * q + (Xu + Xuu * (u if u > 0.0 else -u)) * u + tu) * im1,
                # eq (2) m2 v' = -m1 u r - d2 v,                  -d2 = Y_v + Y_vv |v|
                (-m1 * u * r + (Yv + Yvv * (v if v > 0.0 else -v)) * v) * im2,
                # eq (2) m3 w' = m1 u q - d3 w + (W - B) cos(theta),  -d3 = Z_w + Z_ww |w|
                (m1 * u * q + (Zw + Zww * (w if w > 0.0 else -w)) * w + WB * cth) * im3,
                # eq (2) m5 q' = (m3 - m1) u w - d4 q - (z_g W - z_b B) sin(theta) + u^2 M_ds delta_s
                (m31 * u * w + (Mq + Mqq * (q if q > 0.0 else -q)) * q - BGW * sth + uu * Mds * ds) * im5,
                # eq (2) m6 r' = (m1 - m2) u v - d5 r + u^2 N_dr delta_r
                (m12 * u * v + (Nr + Nrr * (r if r > 0.0 else -r)) * r + uu * Ndr * dr) * im6)

    return f


@functools.lru_cache(maxsize=16)
def _derivatives_for(p: VehicleParams):
    return make_derivatives(p)


def derivatives(s, delta_s: float, delta_r: float, tau_u: float, p: VehicleParams):
    """Time derivative of the state ``s = (x, y, z, theta, psi, u, v, w, q, r)``
    (eq 1-2, :func:`make_derivatives`) for the saturated fin angles
    ``delta_s``, ``delta_r`` (rad) and the thrust ``tau_u`` (N); a tuple of
    10 floats in the order of ``s``, units per second."""
    return _derivatives_for(p)(*s[3:], delta_s, delta_r, tau_u)


def rk4_step(s, h: float, delta_s: float, delta_r: float, tau_u: float, p: VehicleParams):
    """One classical Runge-Kutta step of :func:`derivatives` (inputs held),
    written as the textbook scheme; :meth:`AuvDynamics.step` runs the same
    scheme unrolled (:func:`_rk4`)."""
    k1 = derivatives(s, delta_s, delta_r, tau_u, p)
    s2 = tuple(a + 0.5 * h * b for a, b in zip(s, k1))
    k2 = derivatives(s2, delta_s, delta_r, tau_u, p)
    s3 = tuple(a + 0.5 * h * b for a, b in zip(s, k2))
    k3 = derivatives(s3, delta_s, delta_r, tau_u, p)
    s4 = tuple(a + h * b for a, b in zip(s, k3))
    k4 = derivatives(s4, delta_s, delta_r, tau_u, p)
    h6 = h / 6.0
    return tuple(a + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                 for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4))


def _clip(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


class AuvDynamics:
    """Holds the vehicle state and advances it with RK4.

    ``step(dt, ...)`` integrates ``dt`` seconds in ``ceil(dt / dt_internal)``
    equal RK4 sub-steps; a ``dt`` shorter than ``dt_internal`` is one step of
    exactly ``dt``. Fin commands are clipped to their limits (rate-free
    saturation).
    """

    def __init__(self, params: VehicleParams = VehicleParams(),
                 initial: VehicleInitial = VehicleInitial()):
        self.params = params
        self.initial = initial
        self.state = initial.state()
        self._f = make_derivatives(params)
        self._ds_max, self._dr_max = params.delta_s_max, params.delta_r_max
        self._sub = (None, 1, 0.0, 0.0, 0.0)   # (dt, n, h, h/2, h/6) of the last step size

    def reset(self, initial: VehicleInitial | None = None) -> None:
        if initial is not None:
            self.initial = initial
        self.state = self.initial.state()

    def outputs(self) -> VehicleOutputs:
        return VehicleOutputs(*self.state)

    def step(self, dt: float, delta_s: float, delta_r: float, tau_u: float) -> VehicleOutputs:
        """Advance the state by ``dt`` seconds; returns the new outputs."""
        sub = self._sub
        if dt != sub[0]:
            if not dt > 0:
                raise ValueError(f"step size dt={dt!r} must be > 0")
            n = max(1, math.ceil(dt / self.params.dt_internal - 1e-9))
            h = dt / n
            sub = self._sub = (dt, n, h, 0.5 * h, h / 6.0)
        _, n, h, h2, h6 = sub
        lim = self._ds_max
        ds = lim if delta_s > lim else (-lim if delta_s < -lim else delta_s)
        lim = self._dr_max
        dr = lim if delta_r > lim else (-lim if delta_r < -lim else delta_r)
        s = self.state
        f = self._f
        for _ in range(n):
            s = _rk4(f, s, h, h2, h6, ds, dr, tau_u)
        self.state = s
        return _outputs(VehicleOutputs, s)


_outputs = tuple.__new__


def _rk4(f, s, h, h2, h6, ds, dr, tu):
    """One classical RK4 step of ``f`` (:func:`make_derivatives`), unrolled:
    stages at ``s``, ``s + h/2 k1``, ``s + h/2 k2``, ``s + h k3``; result
    ``s + h/6 (k1 + 2 (k2 + k3) + k4)``. The position does not enter ``f``,
    so its stage values are not formed."""
    x, y, z, th, ps, u, v, w, q, r = s
    a0, a1, a2, a3, a4, a5, a6, a7, a8, a9 = f(th, ps, u, v, w, q, r, ds, dr, tu)
    b0, b1, b2, b3, b4, b5, b6, b7, b8, b9 = f(th + h2 * a3, ps + h2 * a4, u + h2 * a5, v + h2 * a6,
                                               w + h2 * a7, q + h2 * a8, r + h2 * a9, ds, dr, tu)
    c0, c1, c2, c3, c4, c5, c6, c7, c8, c9 = f(th + h2 * b3, ps + h2 * b4, u + h2 * b5, v + h2 * b6,
                                               w + h2 * b7, q + h2 * b8, r + h2 * b9, ds, dr, tu)
    d0, d1, d2, d3, d4, d5, d6, d7, d8, d9 = f(th + h * c3, ps + h * c4, u + h * c5, v + h * c6,
                                               w + h * c7, q + h * c8, r + h * c9, ds, dr, tu)
    return (x + h6 * (a0 + 2.0 * (b0 + c0) + d0),
            y + h6 * (a1 + 2.0 * (b1 + c1) + d1),
            z + h6 * (a2 + 2.0 * (b2 + c2) + d2),
            th + h6 * (a3 + 2.0 * (b3 + c3) + d3),
            ps + h6 * (a4 + 2.0 * (b4 + c4) + d4),
            u + h6 * (a5 + 2.0 * (b5 + c5) + d5),
            v + h6 * (a6 + 2.0 * (b6 + c6) + d6),
            w + h6 * (a7 + 2.0 * (b7 + c7) + d7),
            q + h6 * (a8 + 2.0 * (b8 + c8) + d8),
            r + h6 * (a9 + 2.0 * (b9 + c9) + d9))
