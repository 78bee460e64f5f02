"""The pitch-over envelope over the free water the beams prove (E5,
components/extractor/guidance.py) and the curvature lead of the command
rate (E6), against closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
from tfcosim_physics.extractor.guidance import (CONFIRM_RAYS, FreeWater, MIN_DIVE_LEFT, RAY_CAPACITY,
                                                 SPAN_MARGIN, dive_profile)
from tfcosim_physics._params import ParameterError
from tfcosim_physics.extractor.robust import CONFIRM_PINGS

P = ExtractorParams(method=1, outlier_gate=3.0, preview=1, preview_climb_deg=30.0, pitchover=1,
                    pitchover_curvature_gain=0.015, pitchover_allowance=0.3)
SHORTEN = P.outlier_gate * P.outlier_sigma + P.outlier_margin       # 2.5 m


def g_of(s, radius, gam):
    """The descent below the tangent of (E5): arc of ``radius`` through ``gam``, then a line."""
    s_arc, g_arc, tg = dive_profile(radius, gam)
    return radius - math.sqrt(radius ** 2 - s ** 2) if s < s_arc else g_arc + (s - s_arc) * tg


def one_ray(z0, angle, d, t=0.0):
    """A FreeWater holding one ray from (0, 0, z0), heading north, ``angle``
    below the horizontal, range ``d``: the same accepted return CONFIRM_RAYS + 1
    times (the later ones confirm the first and wait for their own confirmation)."""
    fw = FreeWater(P)
    hit = (0, d * math.cos(angle), 0.0, z0 + d * math.sin(angle), angle)
    for _ in range(CONFIRM_RAYS + 1):
        fw.store(0.0, 0.0, z0, [hit], [0], t, 0.0)
    assert fw._n == 1
    return fw


@pytest.mark.parametrize("a1", [-0.27, 0.0, 0.2])
@pytest.mark.parametrize("angle_deg", [5.0, 15.0, 40.0])
def test_envelope_of_one_ray_is_its_maximum_over_the_shortened_ray(a1, angle_deg):
    u, z0, d = 2.0, 80.0, 60.0
    ang = math.radians(angle_deg)
    fw = one_ray(z0, ang, d)
    best, gp = fw.envelope(0.0, 0.0, 0.0, 0.0, u, a1)
    radius = 1.0 / (P.pitchover_curvature_gain * u)
    gam = max(math.radians(P.preview_climb_deg) - math.atan(a1), MIN_DIVE_LEFT)
    s_end = (d - SHORTEN) * math.cos(ang)                 # the ray claims no rock: shortened
    s = np.linspace(0.0, s_end, 200001)
    k = math.tan(ang)
    vals = [z0 + k * si - a1 * si - g_of(si, radius, gam) for si in s]
    i = int(np.argmax(vals))
    assert best == pytest.approx(vals[i], abs=1e-6)
    slope = k - a1                                          # g'(s*) = k - a1 at an interior maximum
    if 0.0 < slope < math.tan(gam):
        s_star = radius * slope / math.sqrt(1.0 + slope ** 2)
        assert s[i] == pytest.approx(s_star, abs=1e-3)
        assert gp == pytest.approx(slope, rel=1e-9)


def test_crest_grazing_ray_closed_form():
    # on the near flank of a ridge of flank angle phi, nose-up at phi, the forward beam
    # (30 deg below the body) grazes the crest and descends at 30 - phi = phi beyond:
    # F = z_v + R (sqrt(1 + (2 tan phi)^2) - 1) above the tangent of the near flank
    u, phi, z_v = 2.0, math.radians(15.0), 80.0
    fw = one_ray(z_v, math.radians(30.0) - phi, 80.0)
    a1 = -math.tan(phi)
    best, gp = fw.envelope(0.0, 0.0, 0.0, 0.0, u, a1)
    radius = 1.0 / (P.pitchover_curvature_gain * u)
    t = 2.0 * math.tan(phi)
    assert best == pytest.approx(z_v + radius * (math.sqrt(1.0 + t * t) - 1.0), rel=1e-12)
    assert gp == pytest.approx(t, rel=1e-12)


def test_rays_behind_across_or_old_do_not_count():
    fw = one_ray(80.0, math.radians(20.0), 30.0, t=0.0)
    assert fw.envelope(40.0, 0.0, 0.0, 1.0, 2.0, 0.0) is None        # the vehicle past its end
    assert fw.envelope(0.0, 5.0, 0.0, 1.0, 2.0, 0.0) is None         # 5 m across the track
    assert fw.envelope(0.0, 0.0, 0.0, P.fit_memory + 1.0, 2.0, 0.0) is None   # older than fit_memory
    assert fw.envelope(0.0, 0.0, 0.0, 1.0, 2.0, 0.0) is not None


def test_a_ray_counts_only_when_the_next_returns_confirm_it():
    ang = math.radians(15.0)

    def hit(x, z, d, a=ang):
        return (0, x + d * math.cos(a), 0.0, z + d * math.sin(a), a)
    # a lone long return (a multipath spike), then the beam back on the near seabed: not kept
    fw = FreeWater(P)
    fw.store(0.0, 0.0, 80.0, [hit(0.0, 80.0, 70.0)], [0], 0.0, 0.0)
    for k in range(1, 4):
        fw.store(k, 0.0, 80.0, [hit(k, 80.0, 20.0)], [0], 0.5 * k, 0.0)
    assert fw._n == 1                       # only the first near return, confirmed by the next two
    assert fw._R[3 * RAY_CAPACITY] == pytest.approx(1.0 + (20.0 - SHORTEN) * math.cos(ang), rel=1e-12)
    # far returns on a level surface (the plain beyond a crest), CONFIRM_RAYS + 1 in a row: the first kept
    fw = FreeWater(P)
    for k in range(CONFIRM_RAYS + 1):
        fw.store(k, 0.0, 80.0, [hit(k, 80.0, 70.0)], [0], 0.5 * k, 0.0)
    assert fw._n == 1
    # a long return of a steep beam: its end 3 m deeper than the next return 1 m on, a seabed
    # steeper than slope_max between them (within 2 sigma): the chain breaks
    steep = math.radians(78.0)
    fw = FreeWater(P)
    fw.store(0.0, 0.0, 80.0, [hit(0.0, 80.0, 10.0 / math.sin(steep) + 3.0, steep)], [0], 0.0, 0.0)
    for k in range(1, 3):
        fw.store(k, 0.0, 80.0, [hit(k, 80.0, 10.0 / math.sin(steep), steep)], [0], 0.5 * k, 0.0)
    assert fw._n == 0
    # a return confirmed by shorter later ones counts no further along track than the nearest
    fw = FreeWater(P)
    for k, d in enumerate((30.0, 28.0, 29.0)):
        fw.store(0.0, 0.0, 80.0, [hit(0.0, 80.0, d)], [0], 0.5 * k, 0.0)
    assert fw._n == 1
    assert fw._R[3 * RAY_CAPACITY] == pytest.approx((28.0 - SHORTEN) * math.cos(ang), rel=1e-12)


def test_a_dropout_does_not_break_a_chain_but_a_long_silence_does():
    ang = math.radians(15.0)

    def hit(x, d=70.0):
        return (0, x + d * math.cos(ang), 0.0, 80.0 + d * math.sin(ang), ang)
    # far returns at pings 0, 2, 4 (silent pings between: dropouts): the first is kept
    fw = FreeWater(P)
    for k in range(5):
        fw.store(k, 0.0, 80.0, [hit(k)] if k % 2 == 0 else [], [0], 0.5 * k, 0.0)
    assert fw._n == 1
    # the same returns CONFIRM_PINGS + 1 silent pings apart: each chain broken, nothing kept
    fw = FreeWater(P)
    gap = CONFIRM_PINGS + 2
    for k in range(2 * gap + 1):
        fw.store(k, 0.0, 80.0, [hit(k)] if k % gap == 0 else [], [0], 0.5 * k, 0.0)
    assert fw._n == 0


def test_a_return_the_gate_rejected_counts_only_far_beyond_the_fit():
    """Rejected by the gate and ending within SPAN_MARGIN of the fit's points: a
    spike until the gate takes it (three agreeing spikes in a row do happen);
    far beyond them (the crest's grazing ray): kept once confirmed."""
    from tfcosim_physics.extractor.estimator import SeabedFit
    ang = math.radians(15.0)
    fit = SeabedFit(0.0, 0.0, 1.0, 0.0, 90.0, 0.0, 0.0, 0.0, -15.0, 18.0, 30, 0.0)

    def run(d):
        fw = FreeWater(P)
        for k in range(CONFIRM_RAYS + 1):
            h = (0, k + d * math.cos(ang), 0.0, 80.0 + d * math.sin(ang), ang)
            fw.store(k, 0.0, 80.0, [h], [], 0.5 * k, 0.0, fit)
        return fw._n
    assert run(25.0) == 0                   # ends 24 m ahead: within 18 + SPAN_MARGIN
    assert run(75.0) == 1                   # ends 72 m ahead
    assert 18.0 + SPAN_MARGIN < 75.0 * math.cos(ang)


def test_successive_commands_trace_the_arc_then_the_ray():
    """Fly the command itself: each ping the vehicle is where the last command
    was; the commands bend down with curvature 1/R from the near-flank slope
    until they run parallel to the ray, h_d + allowance above it."""
    u, phi, dt = 2.0, math.radians(15.0), 0.5
    radius = 1.0 / (P.pitchover_curvature_gain * u)
    fw = one_ray(80.0, math.radians(30.0) - phi, 120.0)
    k = math.tan(math.radians(30.0) - phi)
    a1 = -math.tan(phi)
    x, z = 0.0, 80.0                # the vehicle, on its command, where the ray starts
    xs, zs, bound = [], [], []
    for n in range(60):
        z_nom = z + a1 * u * dt if n else z             # the near flank's command, slope a1
        zc, rate = fw.pitch_over(z_nom, u * a1, x, 0.0, 0.0, 0.0, u, u, a1, dt)
        fw.remember(zc, rate / u)
        xs.append(x)
        zs.append(zc)
        bound.append(zc > z_nom)
        x += u * dt
        z = zc
    zs, xs = np.array(zs), np.array(xs)
    ray = 80.0 + k * xs
    assert not bound[0] and sum(bound) > 40                 # the envelope takes over, then holds
    # curvature of the command path while the envelope binds (from its second ping: the
    # arc begins between two pings) never beyond 1/R; second differences, step u dt
    h = u * dt
    sl = np.diff(zs) / h
    curv = np.abs(np.diff(sl)) / h / (1.0 + sl[1:] ** 2) ** 1.5
    on = np.array(bound)
    inside = on[:-2] & on[1:-1] & on[2:]
    assert curv[inside].max() <= 1.0 / radius * 1.05
    assert curv[inside].max() >= 1.0 / radius * 0.9           # it does bend at the arc's curvature
    # it ends parallel to the ray, h_d + allowance above it (the ray is the shallowest seabed)
    assert sl[-1] == pytest.approx(k, abs=1e-6)
    assert zs[-1] == pytest.approx(ray[-1] - P.h_d - P.pitchover_allowance, abs=1e-6)
    # the arc (convex in depth) lies below its tangent line: never more than h_d + allowance
    # above the shallowest seabed the ray allows
    assert np.all(zs[on] >= ray[on] - P.h_d - P.pitchover_allowance - 1e-9)


@pytest.mark.parametrize("kw", [{"pitchover": 2}, {"pitchover_curvature_gain": 0.0},
                                {"pitchover_allowance": -0.1}, {"curvature_lead": -1.0},
                                {"curvature_lead": math.nan}])
def test_bad_parameters(kw):
    with pytest.raises(ParameterError):
        ExtractorParams(**kw)


def test_curvature_lead_feeds_the_fitted_curvature_forward():
    """E6: the rate is the fitted slope ``lead`` seconds ahead along the path,
    ``v (a1 + 2 a2 v lead)``, on a seabed of constant curvature."""
    from tfcosim_physics.seabed import Seabed
    from tfcosim_physics.sounders import SounderArray, SounderParams

    class Parabola(Seabed):
        name = "parabola"
        max_slope = 1.0
        max_curvature = 0.008

        def depth_and_gradient(self, x, y):
            return 100.0 + 0.004 * (x - 60.0) ** 2, 0.008 * (x - 60.0), 0.0
    u, lead = 2.0, 1.0
    outs = {}
    for L in (0.0, lead):
        ext = TerrainExtractor(ExtractorParams(method=1, outlier_gate=3.0, curvature_lead=L))
        snd = SounderArray(SounderParams(), Parabola())
        for n in range(40):
            x = n * u * 0.5
            z = 100.0 + 0.004 * (x - 60.0) ** 2 - 10.0
            r = snd.measure(x, 0.0, z, 0.0, 0.0)
            out = ext.update(r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, z, 0.0, u,
                             dt=0.5 if n else 0.0, x=x, psi=0.0)
        outs[L] = (out, ext._est.fit)
    (o0, f0), (o1, f1) = outs[0.0], outs[lead]
    assert f0.a2 == f1.a2 and f0.a2 == pytest.approx(0.004, rel=0.2)
    assert o1.z_d_rate - o0.z_d_rate == pytest.approx(u * 2.0 * f0.a2 * u * lead, rel=1e-9)
    assert o1.z_d == o0.z_d                                  # the depth command itself is unchanged



@pytest.mark.parametrize("lead_fraction,lag_factor", [(0.5, 0.0), (0.0, 1.0)])
def test_half_the_prefilter_time_constant_cancels_its_lag_on_a_curved_command(lead_fraction, lag_factor):
    """The controller's command prefilter z_r'' = w^2 (z_c - z_r) + 2 w (r - z_r')
    (w = 1 / tau_zd) fed z_c = a t^2 / 2 with the rate r = z_c' + a lead settles
    at z_r - z_c = (2 w a lead - a) / w^2: no lag for lead = tau_zd / 2 (E6's
    mission value), a tau_zd^2 behind without the lead. (The prefilter holds a
    ramp between calls: the rate given is the chord's, the slope mid-step.)"""
    from tfcosim_physics.controller import BacksteppingController, ControllerParams
    tau, a, dt = 1.0, 0.2, 0.02
    ctl = BacksteppingController(ControllerParams(tau_zd=tau))
    lead = lead_fraction * tau
    t = 0.0
    for _ in range(int(20 * tau / dt)):
        z_r, _ = ctl.reference_model(0.5 * a * t * t, a * (t + 0.5 * dt) + a * lead, 0.0, dt)
        t += dt
    z_r, _ = ctl.reference_model(0.5 * a * t * t, a * (t + 0.5 * dt) + a * lead, 0.0, dt)
    assert z_r - 0.5 * a * t * t == pytest.approx(-lag_factor * a * tau * tau, abs=a * dt)   # O(dt) of the hold
