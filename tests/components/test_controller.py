"""Controller: delta_s equals the paper's eq (21) evaluated independently."""
import math

import numpy as np
import pytest

from tfcosim_physics._params import ParameterError
from tfcosim_physics.controller import BacksteppingController, ControllerParams
from tfcosim_physics.vehicle import VehicleParams

V = VehicleParams()


def eq21(z_d, z, theta, q, u, w, c1=1.5, c2=5.0, c3=2.5, p2=3.0, v=V):
    """Paper eq (21) in the corrected form of docs/conventions.md (D6), written from the paper with its
    own g2 (per unit pitch inertia, eq 4): g2_paper = (z_g W - z_b B) sin(theta) / m5."""
    m1, m3, m5 = v.m - v.X_udot, v.m - v.Z_wdot, v.Iy - v.M_qdot
    b1 = u ** 2 * v.M_ds
    d4 = -(v.M_q + v.M_qq * abs(q))
    g2 = (v.z_g * v.W - v.z_b * v.B) * math.sin(theta) / m5
    z_e = z_d - z
    alpha1 = -c1 * z_e
    theta_e = theta - alpha1
    q_e = q + c2 * theta_e
    p1 = 1 / c1 ** 2
    return ((m5 / b1) * (-c3 * q_e - c2 * (q + c1 * u * math.sin(theta)) - (p1 / p2) * theta_e)
            - (1 / b1) * ((m3 - m1) * u * w - d4 * q - g2 * m5))


def test_delta_s_equals_eq21_on_random_states():
    rng = np.random.default_rng(7)
    ctl = BacksteppingController(ControllerParams(), V)
    n_checked = 0
    for _ in range(2000):
        z = rng.uniform(20, 80)
        z_d = z + rng.uniform(-0.05, 0.05)        # |c1 z_e| < theta_max: unsaturated alpha_1
        theta = rng.uniform(-0.1, 0.1)
        q = rng.uniform(-0.02, 0.02)
        u = rng.uniform(1.0, 3.0)
        w = rng.uniform(-0.1, 0.1)
        ref = eq21(z_d, z, theta, q, u, w)
        if abs(ref) >= V.delta_s_max:
            continue
        out = ctl.update(z_d, z, theta, q, u, w, 0.0, 0.0, 0.0, 0.0)
        assert out.delta_s == pytest.approx(ref, rel=1e-10, abs=1e-12)
        assert out.theta_d == pytest.approx(-1.5 * (z_d - z))
        n_checked += 1
    assert n_checked > 50


def test_saturated_pitch_command_drops_its_derivative():
    p = ControllerParams(c1=1.5, theta_max=0.3)
    ctl = BacksteppingController(p, V)
    z, theta, q, u, w = 50.0, 0.1, 0.01, 2.0, 0.0
    out = ctl.depth_law(z + 5.0, z, theta, q, u, w)   # deep command: alpha_1 = -0.3 (saturated)
    ds, alpha1, _ = out
    assert alpha1 == -0.3
    theta_e = theta - alpha1
    q_e = q + p.c2 * theta_e
    qdot = -p.c3 * q_e - p.c2 * q - (1 / p.c1 ** 2 / p.p2) * theta_e   # alpha_1' = 0
    b1 = u * u * V.M_ds
    expected = (V.m5 * qdot - (V.m3 - V.m1) * u * w + V.d4(q) * q + V.restoring_moment(theta)) / b1
    assert ds == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("z_e,u", [(4.0, 2.0), (-3.0, 1.0), (4.0, 1.5)])
def test_pullout_limit_bounds_the_pitch_command_and_drops_its_derivative(z_e, u):
    # D19: |alpha_1 - theta_ff| <= sqrt(2 k u |z_e|), then the law as when saturated
    k = 0.015
    p = ControllerParams(c1=0.2, theta_max=math.radians(30.0), pullout_curvature_gain=k)
    ctl = BacksteppingController(p, V)
    z, theta, q, w = 50.0, 0.05, 0.01, 0.0
    ds, alpha1, _ = ctl.depth_law(z + z_e, z, theta, q, u, w)
    lim = math.sqrt(2 * k * u * abs(z_e))
    assert lim < abs(p.c1 * z_e) and lim < p.theta_max          # the limit binds in these cases
    assert alpha1 == pytest.approx(-math.copysign(lim, z_e), rel=1e-12)
    theta_e = theta - alpha1
    qdot = -p.c3 * (q + p.c2 * theta_e) - p.c2 * q - (1 / p.c1 ** 2 / p.p2) * theta_e   # alpha_1' = 0
    b1 = u * u * V.M_ds
    assert ds == pytest.approx((V.m5 * qdot - (V.m3 - V.m1) * u * w + V.d4(q) * q
                                + V.restoring_moment(theta)) / b1, rel=1e-12)


def test_pullout_limit_leaves_small_errors_alone():
    # near the command sqrt(2 k u |z_e|) > c1 |z_e|: the law is the unlimited one
    a = BacksteppingController(ControllerParams(c1=0.2, pullout_curvature_gain=0.015), V)
    b = BacksteppingController(ControllerParams(c1=0.2), V)
    for z_e in (0.5, -0.5, 1.0):
        assert a.depth_law(50 + z_e, 50, 0.0, 0.0, 2.0, 0.0) == b.depth_law(50 + z_e, 50, 0.0, 0.0, 2.0, 0.0)


def test_command_below_means_nose_down():
    ctl = BacksteppingController(ControllerParams(), V)
    out = ctl.update(60.0, 50.0, 0.0, 0.0, 2.0, 0.0, 0, 0, 0, 0)
    assert out.theta_d < 0 and out.z_e == 10.0
    # nose-down pitch moment needs b1 delta_s < 0 with b1 = u^2 M_ds < 0 -> delta_s > 0
    assert out.delta_s > 0


def test_feedforward_pitch_follows_command_rate():
    p = ControllerParams(feedforward=1)
    ctl = BacksteppingController(p, V)
    _, alpha1, _ = ctl.depth_law(50.0, 50.0, 0.0, 0.0, 2.0, 0.0, z_d_rate=-0.5)
    assert alpha1 == pytest.approx(math.asin(0.25))   # climb: sin(theta) = -z_d'/u
    ctl0 = BacksteppingController(ControllerParams(feedforward=0), V)
    assert ctl0.depth_law(50.0, 50.0, 0.0, 0.0, 2.0, 0.0, z_d_rate=-0.5)[1] == 0.0


def test_heading_turns_towards_goal_and_speed_loop():
    ctl = BacksteppingController(ControllerParams(x_goal=0.0, y_goal=100.0, u_ref=2.0), V)
    out = ctl.update(50, 50, 0, 0, 2.0, 0, 0.0, 0.0, 0.0, 0.0)   # goal due east, heading north
    # turn right (r > 0) needs b2 delta_r > 0 with b2 = u^2 N_dr < 0 -> delta_r < 0
    assert out.delta_r < 0
    assert out.tau_u == pytest.approx(V.d1(2.0) * 2.0)          # at speed: thrust = drag


@pytest.mark.parametrize("kw,name", [({"c1": 0.0}, "c1"), ({"theta_max": -0.1}, "theta_max"),
                                     ({"theta_max": 2.0}, "theta_max"), ({"c3": float("nan")}, "c3"),
                                     ({"pullout_curvature_gain": -0.01}, "pullout_curvature_gain"),
                                     ({"pullout_curvature_gain": float("inf")}, "pullout_curvature_gain")])
def test_bad_parameters(kw, name):
    with pytest.raises(ParameterError, match=name):
        ControllerParams(**kw)


# --------------------------------------------------------------------------
# Extrapolation of the held 2 Hz command (docs/conventions.md D15), off by default
# --------------------------------------------------------------------------
def test_extrapolation_between_pings():
    p = ControllerParams(zd_extrapolate=1, extrapolate_max=1.0)
    ctl = BacksteppingController(p, V)
    z, dt, rate = 50.0, 0.02, -0.6
    for n in range(25):                             # one ping period at 50 Hz
        out = ctl.update(52.0, z, 0.0, 0.0, 2.0, 0.0, 0, 0, 0, 0, z_d_rate=rate, dt=dt)
        assert out.z_e == pytest.approx(52.0 + rate * n * dt - z, abs=1e-12)
        ref = ctl.depth_law(52.0 + rate * n * dt, z, 0.0, 0.0, 2.0, 0.0, rate)[0]
        assert out.delta_s == pytest.approx(max(-V.delta_s_max, min(V.delta_s_max, ref)), abs=1e-12)
    # a new ping (changed command) restarts the ramp from its own value
    out = ctl.update(51.7, z, 0.0, 0.0, 2.0, 0.0, 0, 0, 0, 0, z_d_rate=rate, dt=dt)
    assert out.z_e == pytest.approx(51.7 - z, abs=1e-12)
    out = ctl.update(51.7, z, 0.0, 0.0, 2.0, 0.0, 0, 0, 0, 0, z_d_rate=rate, dt=dt)
    assert out.z_e == pytest.approx(51.7 + rate * dt - z, abs=1e-12)


def test_extrapolation_is_capped_and_off_by_default():
    ctl = BacksteppingController(ControllerParams(zd_extrapolate=1, extrapolate_max=0.1), V)
    for _ in range(50):
        out = ctl.update(52.0, 50.0, 0.0, 0.0, 2.0, 0.0, 0, 0, 0, 0, z_d_rate=1.0, dt=0.02)
    assert out.z_e == pytest.approx(2.0 + 0.1)
    ctl0 = BacksteppingController(ControllerParams(), V)
    for _ in range(50):
        out = ctl0.update(52.0, 50.0, 0.0, 0.0, 2.0, 0.0, 0, 0, 0, 0, z_d_rate=1.0, dt=0.02)
    assert out.z_e == 2.0


@pytest.mark.parametrize("kw,name", [({"zd_extrapolate": 2}, "zd_extrapolate"),
                                     ({"extrapolate_max": 0.0}, "extrapolate_max")])
def test_bad_extrapolation_parameters(kw, name):
    with pytest.raises(ParameterError, match=name):
        ControllerParams(**kw)


# --------------------------------------------------------------------------
# Depth-command prefilter (docs/conventions.md D17), off by default
# --------------------------------------------------------------------------
@pytest.mark.parametrize("tau,dt", [(1.0, 0.02), (0.5, 0.5), (2.0, 0.1)])
def test_prefilter_step_response_is_critically_damped(tau, dt):
    """From z = 0 a step command z_d = 1 gives z_r = 1 - (1 + t/tau) exp(-t/tau)
    and z_r' = t exp(-t/tau) / tau^2 at the sample times (exact integration)."""
    ctl = BacksteppingController(ControllerParams(tau_zd=tau, feedforward=0), V)
    w = 1.0 / tau
    for n in range(200):
        t = n * dt
        ctl.update(1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0, 0, 0, 0, dt=0.0 if n == 0 else dt)
        z_r, v_r = ctl.prefilter_state[:2]
        assert z_r == pytest.approx(1.0 - (1.0 + w * t) * math.exp(-w * t), abs=1e-9)
        assert v_r == pytest.approx(w * w * t * math.exp(-w * t), abs=1e-9)


def test_prefilter_rate_output_is_consistent_and_feeds_the_law():
    """z_r' is the derivative of z_r (trapezoid check on a fine grid), follows a
    ramp command without lag in the limit, and the law uses (z_r, z_r') and the
    reference's smoothed acceleration."""
    p = ControllerParams(tau_zd=0.8, zd_extrapolate=1, extrapolate_max=100.0)
    ctl = BacksteppingController(p, V)
    dt, rate, z = 0.001, -0.5, 50.0
    zs, vs = [], []
    for n in range(20000):
        out = ctl.update(52.0, z, 0.05, 0.01, 2.0, 0.1, 0, 0, 0, 0, z_d_rate=rate,
                         dt=0.0 if n == 0 else dt)
        z_r, v_r = ctl.prefilter_state[:2]
        zs.append(z_r)
        vs.append(v_r)
        assert out.z_e == pytest.approx(z_r - z, abs=1e-12)
        ref = ctl.depth_law(z_r, z, 0.05, 0.01, 2.0, 0.1, v_r, ctl.prefilter_acceleration)[0]
        assert out.delta_s == pytest.approx(max(-V.delta_s_max, min(V.delta_s_max, ref)), abs=1e-12)
    zs, vs = np.array(zs), np.array(vs)
    assert np.max(np.abs(np.diff(zs) - 0.5 * dt * (vs[1:] + vs[:-1]))) < 1e-9
    t_end = 19999 * dt
    assert vs[-1] == pytest.approx(rate, abs=1e-6)                 # ramp tracked without lag
    assert zs[-1] == pytest.approx(52.0 + rate * t_end, abs=1e-5)


def test_prefilter_off_is_unchanged_and_reset_clears_it():
    args = (52.0, 50.0, 0.02, 0.01, 2.0, 0.1, 1.0, 2.0, 0.3, 0.01)
    a = BacksteppingController(ControllerParams(zd_extrapolate=1), V)
    b = BacksteppingController(ControllerParams(zd_extrapolate=1, tau_zd=0.0), V)
    for _ in range(30):
        assert a.update(*args, z_d_rate=-0.3, dt=0.02) == b.update(*args, z_d_rate=-0.3, dt=0.02)
    assert b.prefilter_state is None
    c = BacksteppingController(ControllerParams(tau_zd=1.0), V)
    first = c.update(*args, dt=0.0)
    for _ in range(10):
        c.update(*args, dt=0.02)
    c.reset()
    assert c.prefilter_state is None and c.update(*args, dt=0.0) == first


@pytest.mark.parametrize("value", [-1.0, float("nan"), float("inf")])
def test_bad_prefilter_parameter(value):
    with pytest.raises(ParameterError, match="tau_zd"):
        ControllerParams(tau_zd=value)


@pytest.mark.parametrize("rate,acc,u", [(-0.4, 0.2, 2.0), (0.3, -0.15, 3.0), (0.0, 0.1, 1.0)])
def test_the_command_acceleration_enters_alpha1_dot_as_the_feedforward_pitch_rate(rate, acc, u):
    # alpha_1 = asin(-z_d'/u) - c1 z_e; its derivative has, besides -c1 z_e', the
    # feed-forward pitch's own rate -z_d''/(u cos(asin(-z_d'/u))). In eq (21) it
    # enters through -c2 theta_e' (theta_e' = q - alpha_1'), so delta_s moves by
    # m5 c2 (-z_d'' / (u cos ff)) / (u^2 M_ds)
    p = ControllerParams()
    ctl = BacksteppingController(p, V)
    args = (50.02, 50.0, 0.05, 0.01, u, 0.05)
    ds0 = ctl.depth_law(*args, rate, 0.0)[0]
    ds1 = ctl.depth_law(*args, rate, acc)[0]
    ff = math.asin(-rate / u)
    m5 = V.Iy - V.M_qdot
    expected = m5 * p.c2 * (-acc / (u * math.cos(ff))) / (u * u * V.M_ds)
    assert ds1 - ds0 == pytest.approx(expected, rel=1e-9)


def test_the_smoothed_prefilter_acceleration_is_the_reference_acceleration_on_a_parabola():
    # a command of constant acceleration a (z_c = a t^2 / 2, z_c' = a t, updated at
    # 2 Hz and extrapolated along its rate in between, as in the mission): once the
    # transients have died the prefilter's reference accelerates at a on average, and
    # so does its smoothed acceleration
    a, dt = 0.08, 0.02
    ctl = BacksteppingController(ControllerParams(tau_zd=1.0, zd_extrapolate=1, extrapolate_max=1.0), V)
    acc = []
    for n in range(2000):
        t = n * dt
        t_c = math.floor(t / 0.5) * 0.5                       # the 2 Hz command
        ctl.update(0.5 * a * t_c * t_c, 50.0, 0.0, 0.0, 2.0, 0.0, 0, 0, 0, 0, z_d_rate=a * t_c,
                   dt=0.0 if n == 0 else dt)
        acc.append(ctl.prefilter_acceleration)
    # (sampled at the start of each 50 Hz step, after the reference's acceleration stepped
    # by 2 w a 0.5 s at an update and decays: the mean lies dt/2 2 w a above, 2 %)
    assert np.mean(acc[1000:]) == pytest.approx(a, rel=0.04)
    assert np.ptp(acc[1000:]) < 0.5 * a                      # smooth: no step at each update
