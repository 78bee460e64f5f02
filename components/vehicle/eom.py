"""The vehicle's equations of motion, paper eq (1)-(2), and their RK4 step:
the innermost loop of every simulation (four evaluations per 50 Hz step).

State ``(x, y, z, theta, psi, u, v, w, q, r)`` and inputs as in
:mod:`components.vehicle`, which holds the parameters and the state and is
what the rest of the code uses. This module is written in Cython's
pure-Python mode: it runs as ordinary Python, and when ``tfcosim build``
could compile it (:mod:`components._compiled`) the compiled copy runs the
same expressions, in the same order, in C doubles, about ten times faster
and to the same last bit. The annotations (``cython.double``) only matter
to the compiler.

Sign conventions (``docs/conventions.md`` D1, D2), applied in
:func:`derivatives`:

* ``theta`` nose-up positive, ``z`` down: ``z' = -u sin(theta) + ...``;
* damping opposes motion: the paper's ``-d_i x`` with
  ``d_i = -(X + X_|x| |x|) >= 0`` for Table 2's negative derivatives, so the
  force is ``+(X + X_|x| |x|) x``;
* restoring: heave force ``+(W - B) cos(theta)``, pitch moment
  ``-(z_g W - z_b B) sin(theta)`` (the paper's ``g1 m3`` and ``g2 m5`` with
  its per-unit-inertia g1, g2);
* fins: ``b1 delta_s = u^2 M_ds delta_s``, ``b2 delta_r = u^2 N_dr delta_r``
  (delta_s, delta_r already saturated).
"""
try:
    import cython
except ImportError:               # no Cython here: the same code as plain Python
    from .. import _cython_shim as cython

if cython.compiled:
    from cython.cimports.libc.math import cos, sin
else:
    from math import cos, sin

COMPILED = cython.compiled
"""True when this is the compiled copy."""

_COEFFICIENTS = ("m1", "m2", "m3", "im1", "im2", "im3", "im5", "im6", "Xu", "Xuu", "Yv", "Yvv",
                 "Zw", "Zww", "Mq", "Mqq", "Nr", "Nrr", "Mds", "Ndr", "WB", "BGW", "m31", "m12")


@cython.cclass
class Coefficients:
    """Every coefficient of eq (2) for one parameter set
    (:class:`components.vehicle.VehicleParams`), bound once."""

    __slots__ = _COEFFICIENTS if not cython.compiled else ()
    m1: cython.double
    m2: cython.double
    m3: cython.double
    im1: cython.double
    im2: cython.double
    im3: cython.double
    im5: cython.double
    im6: cython.double
    Xu: cython.double
    Xuu: cython.double
    Yv: cython.double
    Yvv: cython.double
    Zw: cython.double
    Zww: cython.double
    Mq: cython.double
    Mqq: cython.double
    Nr: cython.double
    Nrr: cython.double
    Mds: cython.double
    Ndr: cython.double
    WB: cython.double
    BGW: cython.double
    m31: cython.double
    m12: cython.double

    def __init__(self, p):
        self.m1, self.m2, self.m3 = p.m1, p.m2, p.m3         # lumped inertias of eq (2)
        self.im1, self.im2, self.im3, self.im5, self.im6 = 1 / p.m1, 1 / p.m2, 1 / p.m3, 1 / p.m5, 1 / p.m6
        self.Xu, self.Xuu, self.Yv, self.Yvv, self.Zw, self.Zww = p.X_u, p.X_uu, p.Y_v, p.Y_vv, p.Z_w, p.Z_ww
        self.Mq, self.Mqq, self.Nr, self.Nrr = p.M_q, p.M_qq, p.N_r, p.N_rr
        self.Mds, self.Ndr = p.M_ds, p.N_dr
        self.WB = p.W - p.B                    # g1 m3 of the paper: (W - B) cos(theta) is a force
        self.BGW = p.z_g * p.W - p.z_b * p.B   # g2 m5 of the paper: (z_g W - z_b B) sin(theta) is a moment
        self.m31, self.m12 = p.m3 - p.m1, p.m1 - p.m2


# |x| is written as (x if x > 0.0 else -x): the same value as fabs, without a call
@cython.ccall
def derivatives(c: Coefficients, th: cython.double, ps: cython.double, u: cython.double,
                v: cython.double, w: cython.double, q: cython.double, r: cython.double,
                ds: cython.double, dr: cython.double, tu: cython.double
                ) -> tuple[cython.double, cython.double, cython.double, cython.double, cython.double,
                           cython.double, cython.double, cython.double, cython.double, cython.double]:
    """Time derivative of ``(x, y, z, theta, psi, u, v, w, q, r)`` (m/s, rad/s,
    m/s^2, rad/s^2) for the attitude and velocities, the saturated fin angles
    ``ds``, ``dr`` (rad) and the thrust ``tu`` (N). The position does not
    enter the equations."""
    cth: cython.double = cos(th)
    sth: cython.double = sin(th)
    cps: cython.double = cos(ps)
    sps: cython.double = sin(ps)
    uu: cython.double = u * u
    return (u * cps * cth - v * sps + w * cps * sth,          # eq (1) x'
            u * sps * cth + v * cps + w * sps * sth,          # eq (1) y'
            -u * sth + w * cth,                               # eq (1) z' (z down, theta nose-up)
            q,                                                # eq (1) theta'
            r / cth,                                          # eq (1) psi'
            # eq (2) m1 u' = m2 v r - m3 w q - d1 u + tau_u,  -d1 = X_u + X_uu |u|
            (c.m2 * v * r - c.m3 * w * q + (c.Xu + c.Xuu * (u if u > 0.0 else -u)) * u + tu) * c.im1,
            # eq (2) m2 v' = -m1 u r - d2 v,                  -d2 = Y_v + Y_vv |v|
            (-c.m1 * u * r + (c.Yv + c.Yvv * (v if v > 0.0 else -v)) * v) * c.im2,
            # eq (2) m3 w' = m1 u q - d3 w + (W - B) cos(theta),  -d3 = Z_w + Z_ww |w|
            (c.m1 * u * q + (c.Zw + c.Zww * (w if w > 0.0 else -w)) * w + c.WB * cth) * c.im3,
            # eq (2) m5 q' = (m3 - m1) u w - d4 q - (z_g W - z_b B) sin(theta) + u^2 M_ds delta_s
            (c.m31 * u * w + (c.Mq + c.Mqq * (q if q > 0.0 else -q)) * q - c.BGW * sth + uu * c.Mds * ds) * c.im5,
            # eq (2) m6 r' = (m1 - m2) u v - d5 r + u^2 N_dr delta_r
            (c.m12 * u * v + (c.Nr + c.Nrr * (r if r > 0.0 else -r)) * r + uu * c.Ndr * dr) * c.im6)


@cython.ccall
def rk4(c: Coefficients, s: tuple, h: cython.double, ds: cython.double, dr: cython.double,
        tu: cython.double) -> tuple:
    """One classical RK4 step of :func:`derivatives` over ``h`` seconds, inputs
    held, unrolled: stages at ``s``, ``s + h/2 k1``, ``s + h/2 k2``,
    ``s + h k3``; result ``s + h/6 (k1 + 2 (k2 + k3) + k4)``. The position does
    not enter the derivatives, so its stage values are not formed."""
    h2: cython.double = 0.5 * h
    h6: cython.double = h / 6.0
    x: cython.double
    y: cython.double
    z: cython.double
    th: cython.double
    ps: cython.double
    u: cython.double
    v: cython.double
    w: cython.double
    q: cython.double
    r: cython.double
    x, y, z, th, ps, u, v, w, q, r = s
    a0, a1, a2, a3, a4, a5, a6, a7, a8, a9 = derivatives(c, th, ps, u, v, w, q, r, ds, dr, tu)
    b0, b1, b2, b3, b4, b5, b6, b7, b8, b9 = derivatives(
        c, th + h2 * a3, ps + h2 * a4, u + h2 * a5, v + h2 * a6, w + h2 * a7, q + h2 * a8, r + h2 * a9,
        ds, dr, tu)
    c0, c1, c2, c3, c4, c5, c6, c7, c8, c9 = derivatives(
        c, th + h2 * b3, ps + h2 * b4, u + h2 * b5, v + h2 * b6, w + h2 * b7, q + h2 * b8, r + h2 * b9,
        ds, dr, tu)
    d0, d1, d2, d3, d4, d5, d6, d7, d8, d9 = derivatives(
        c, th + h * c3, ps + h * c4, u + h * c5, v + h * c6, w + h * c7, q + h * c8, r + h * c9,
        ds, dr, tu)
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


@cython.ccall
def advance(c: Coefficients, s: tuple, n: cython.int, h: cython.double, ds: cython.double,
            dr: cython.double, tu: cython.double) -> tuple:
    """``n`` RK4 steps of ``h`` seconds from ``s`` (:func:`rk4`), inputs held."""
    i: cython.int
    for i in range(n):
        s = rk4(c, s, h, ds, dr, tu)
    return s
