"""Vehicle model checks against analytic results."""
import math

import numpy as np
import pytest

from tfcosim_physics._params import ParameterError
from tfcosim_physics.vehicle import (
    AuvDynamics, VehicleInitial, VehicleParams, derivatives, make_derivatives, rk4_step)

P = VehicleParams()


def test_rest_stays_at_rest():
    veh = AuvDynamics(P, VehicleInitial(x0=1.0, y0=2.0, z0=30.0, u0=0.0))
    for _ in range(500):
        veh.step(0.02, 0.0, 0.0, 0.0)
    assert veh.state == (1.0, 2.0, 30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_constant_thrust_reaches_drag_balance():
    tau = 900.0
    # steady state: tau = -(X_u + X_uu u) u  ->  -X_uu u^2 - X_u u - tau = 0
    a, b, c = -P.X_uu, -P.X_u, -tau
    u_ss = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    veh = AuvDynamics(P, VehicleInitial(u0=0.0))
    for _ in range(int(600 / 0.02)):
        veh.step(0.02, 0.0, 0.0, tau)
    assert veh.state[5] == pytest.approx(u_ss, rel=1e-6)
    # pure surge: no pitch, no sway, no heave
    assert veh.state[3] == 0.0 and veh.state[6] == 0.0 and veh.state[7] == 0.0


def _eq1_eq2(s, ds, dr, tu, p=P):
    """Eq (1)-(2) as printed in the paper, with the sign and unit fixes of
    docs/conventions.md D1-D2 (damping d_i >= 0 used as -d_i x, restoring
    terms a force and a moment), written independently of the component."""
    x, y, z, th, ps, u, v, w, q, r = s
    m1, m2, m3, m5, m6 = p.m - p.X_udot, p.m - p.Y_vdot, p.m - p.Z_wdot, p.Iy - p.M_qdot, p.Iz - p.N_rdot
    d1, d2 = -(p.X_u + p.X_uu * abs(u)), -(p.Y_v + p.Y_vv * abs(v))
    d3, d4, d5 = -(p.Z_w + p.Z_ww * abs(w)), -(p.M_q + p.M_qq * abs(q)), -(p.N_r + p.N_rr * abs(r))
    g1 = (p.W - p.B) * math.cos(th)
    g2 = (p.z_g * p.W - p.z_b * p.B) * math.sin(th)
    b1, b2 = u ** 2 * p.M_ds, u ** 2 * p.N_dr
    return (u * math.cos(ps) * math.cos(th) - v * math.sin(ps) + w * math.cos(ps) * math.sin(th),
            u * math.sin(ps) * math.cos(th) + v * math.cos(ps) + w * math.sin(ps) * math.sin(th),
            -u * math.sin(th) + w * math.cos(th),
            q,
            r / math.cos(th),
            (m2 * v * r - m3 * w * q - d1 * u + tu) / m1,
            (-m1 * u * r - d2 * v) / m2,
            (m1 * u * q - d3 * w + g1) / m3,
            ((m3 - m1) * u * w - d4 * q - g2 + b1 * ds) / m5,
            ((m1 - m2) * u * v - d5 * r + b2 * dr) / m6)


@pytest.mark.parametrize("p", [P, VehicleParams(B=5.0e4, z_b=0.01, X_u=-50.0, M_q=-1.0e4)])
def test_derivatives_are_the_papers_equations(p):
    rng = np.random.default_rng(1)
    f = make_derivatives(p)
    for _ in range(50):
        s = tuple(rng.normal(size=10) * [10, 10, 10, 0.3, 1, 2, 0.3, 0.3, 0.1, 0.1])
        ds, dr, tu = rng.normal(size=3) * [0.2, 0.2, 500]
        want = _eq1_eq2(s, ds, dr, tu, p)
        np.testing.assert_allclose(derivatives(s, ds, dr, tu, p), want, rtol=1e-12, atol=1e-14)
        assert f(*s[3:], ds, dr, tu) == derivatives(s, ds, dr, tu, p)


def test_derivative_signs_at_a_glance():
    """Nose-up pitch climbs (z decreases), a nose-down fin moment needs a
    negative stern plane with M_ds < 0, damping decelerates."""
    s = (0.0, 0.0, 50.0, 0.1, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0)
    d = derivatives(s, 0.0, 0.0, 0.0, P)
    assert d[2] == pytest.approx(-2.0 * math.sin(0.1))
    assert d[5] < 0.0                                  # drag, no thrust
    assert d[8] < 0.0                                  # restoring moment against nose-up pitch
    level = (0.0, 0.0, 50.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0)
    assert derivatives(level, 0.1, 0.0, 0.0, P)[8] == pytest.approx(4.0 * P.M_ds * 0.1 / P.m5)


def test_step_matches_plain_rk4():
    veh = AuvDynamics(P, VehicleInitial(u0=2.0, theta0=0.05))
    s = veh.state
    for _ in range(20):
        s = rk4_step(s, 0.02, 0.1, -0.05, 700.0, P)
        veh.step(0.02, 0.1, -0.05, 700.0)
    np.testing.assert_allclose(veh.state, s, rtol=1e-12, atol=1e-12)


def _manoeuvre(h, t_end=10.0):
    s = VehicleInitial(u0=2.0).state()
    for _ in range(int(round(t_end / h))):
        s = rk4_step(s, h, 0.15, 0.1, 800.0, P)
    return np.array(s)


def test_rk4_fourth_order_convergence():
    ref = _manoeuvre(0.00125)
    e1 = np.max(np.abs(_manoeuvre(0.04) - ref))
    e2 = np.max(np.abs(_manoeuvre(0.02) - ref))
    e3 = np.max(np.abs(_manoeuvre(0.01) - ref))
    order12 = math.log2(e1 / e2)
    order23 = math.log2(e2 / e3)
    assert 3.7 < order12 < 4.3, (e1, e2, order12)
    assert 3.7 < order23 < 4.3, (e2, e3, order23)


def test_pitch_free_response_matches_linear_restoring_solution():
    """u = 0: m5 theta'' - M_q theta' + (z_g W - z_b B) theta = 0 (small angle,
    quadratic damping negligible). Overdamped with the chosen coefficients."""
    th0 = 0.005
    m5, c, k = P.m5, -P.M_q, P.z_g * P.W - P.z_b * P.B
    disc = c * c - 4 * m5 * k
    assert disc > 0
    r1 = (-c + math.sqrt(disc)) / (2 * m5)
    r2 = (-c - math.sqrt(disc)) / (2 * m5)
    A = th0 * r2 / (r2 - r1)
    B = th0 - A
    veh = AuvDynamics(P, VehicleInitial(u0=0.0, theta0=th0))
    errs = []
    for n in range(1, 3001):
        veh.step(0.02, 0.0, 0.0, 0.0)
        t = n * 0.02
        errs.append(veh.state[3] - (A * math.exp(r1 * t) + B * math.exp(r2 * t)))
    assert max(abs(e) for e in errs) < 2e-3 * th0
    assert abs(veh.state[3]) < 0.05 * th0  # decays within 60 s (slow root ~ -0.05 1/s)


def test_long_step_is_split_and_short_step_exact():
    a = AuvDynamics(P, VehicleInitial(u0=2.0))
    b = AuvDynamics(P, VehicleInitial(u0=2.0))
    a.step(0.1, 0.1, 0.0, 600.0)
    for _ in range(5):
        b.step(0.02, 0.1, 0.0, 600.0)
    np.testing.assert_allclose(a.state, b.state, rtol=0, atol=1e-13)
    c = AuvDynamics(P, VehicleInitial(u0=2.0))
    c.step(0.005, 0.1, 0.0, 600.0)
    np.testing.assert_allclose(c.state, rk4_step(VehicleInitial(u0=2.0).state(), 0.005, 0.1, 0.0, 600.0, P))


def test_fins_saturate():
    a = AuvDynamics(P, VehicleInitial(u0=2.0))
    b = AuvDynamics(P, VehicleInitial(u0=2.0))
    a.step(0.02, 10.0, -10.0, 600.0)
    b.step(0.02, P.delta_s_max, -P.delta_r_max, 600.0)
    assert a.state == b.state


def test_heave_stays_small_in_a_pitch_manoeuvre():
    """Linear heave damping keeps w/u small (the m1 u q coupling)."""
    veh = AuvDynamics(P, VehicleInitial(u0=3.0))
    wmax = 0.0
    for n in range(3000):
        ds = P.delta_s_max if (n // 500) % 2 == 0 else -P.delta_s_max
        veh.step(0.02, ds, 0.0, 1500.0)
        wmax = max(wmax, abs(veh.state[7]))
    assert wmax / 3.0 < 0.1, wmax


@pytest.mark.parametrize("name,value", [("m", 0.0), ("m", -5.0), ("Iy", -1.0),
                                        ("X_uu", 5.0), ("delta_s_max", 0.0), ("W", float("nan"))])
def test_bad_parameters_name_the_variable(name, value):
    with pytest.raises(ParameterError, match=name):
        VehicleParams(**{name: value})
