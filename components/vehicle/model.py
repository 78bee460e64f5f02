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

The equations are written once, labelled, in
:func:`components.vehicle.eom.derivatives` (the signs are stated where they
are applied), next to the unrolled RK4 step that :class:`AuvDynamics` runs;
that module is compiled by ``tfcosim build`` when Cython and a C compiler are
available (:mod:`components._compiled`; the same numbers to the last bit).
Here: the parameters, :func:`derivatives` for a state tuple, :func:`rk4_step`
(the textbook RK4 step of them) and :class:`AuvDynamics`, which holds the
state. Everything is scalar (``math``): one RK4 step of ten states is far
cheaper without numpy's per-call overhead.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple, Tuple

from .. import _compiled
from .._params import ParameterError, check_finite, check_positive, fields_with_meta, param

_TOP = __package__.rsplit(".", 1)[0]     # the physics package, under whatever name it was imported
#: Half the hull diameter (m): with the body origin on the axis, the hull
#: touches a level seabed when the true altitude drops below this.
#: Table 2's 5 t / I_y = 9.5e3 kg m^2 imply L = 4.8 m; a neutrally buoyant
#: 5 t cylinder of that length has a diameter of about 1.1 m.
HULL_RADIUS_M = 0.55

__all__ = ["HULL_RADIUS_M", "VehicleParams", "VehicleInitial", "VehicleOutputs", "STATE_NAMES",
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
    not enter the equations, so ``f`` does not take it. The equations are
    written once, in :func:`components.vehicle.eom.derivatives` (signs
    stated there), with every coefficient bound once
    (:class:`~components.vehicle.eom.Coefficients`); the compiled copy of
    that module is used when one was built (:mod:`components._compiled`).
    """
    eom = _eom()
    return functools.partial(eom.derivatives, eom.Coefficients(p))


def _eom():
    """The equations-of-motion module: compiled when a copy for its source exists."""
    return _compiled.load(_TOP, "vehicle.eom")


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
    scheme unrolled (:func:`components.vehicle.eom.rk4`)."""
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
        self._eom = eom = _eom()
        self._coef = eom.Coefficients(params)
        self._advance = eom.advance
        self._ds_max, self._dr_max = params.delta_s_max, params.delta_r_max
        self._sub = (None, 1, 0.0)   # (dt, n, h) of the last step size

    @property
    def compiled(self) -> bool:
        """True when the compiled equations of motion run (:mod:`components._compiled`)."""
        return self._eom.COMPILED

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
            sub = self._sub = (dt, n, dt / n)
        lim = self._ds_max
        ds = lim if delta_s > lim else (-lim if delta_s < -lim else delta_s)
        lim = self._dr_max
        dr = lim if delta_r > lim else (-lim if delta_r < -lim else delta_r)
        s = self.state = self._advance(self._coef, self.state, sub[1], sub[2], ds, dr, tau_u)
        return _outputs(VehicleOutputs, s)


_outputs = tuple.__new__
