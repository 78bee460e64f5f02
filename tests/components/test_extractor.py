"""Extractor checks: eq (6)-(9) from hand-built hit points."""
import math

import numpy as np
import pytest

from tfcosim_physics._params import ParameterError
from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor, select_slope

DEG = math.pi / 180
P = ExtractorParams()


def ranges_for_slopes(k_ab, k_bc, z=50.0, theta=0.0, h=10.0, p=P):
    """Ranges whose hit points have the given elevation slopes.

    B (middle beam) hits at altitude-defined depth z + h / ... ; A and C are
    placed on their beams so that the lines A-B and B-C have the requested
    slopes (uphill positive, z down)."""
    a1, a2, a3 = p.alpha1_deg * DEG, p.alpha2_deg * DEG, p.alpha3_deg * DEG
    dB = h / math.sin(a2 - theta)
    sB, zB = dB * math.cos(a2 - theta), z + h
    # A ahead: zA = zB - k_ab (sA - sB), on beam: sA = d cos a, zA = z + d sin a
    ca, sa = math.cos(a1 - theta), math.sin(a1 - theta)
    dA = (zB - z + k_ab * sB) / (sa + k_ab * ca)
    # C behind: zC = zB + k_bc (sB - sC)
    cc, sc = math.cos(a3 - theta), math.sin(a3 - theta)
    dC = (zB - z + k_bc * sB) / (sc + k_bc * cc)
    pts = [(d * math.cos(a - theta), z + d * math.sin(a - theta))
           for d, a in ((dA, a1), (dB, a2), (dC, a3))]
    return (dA, dB, dC), pts


CASES = [  # (k_ab, k_bc, expected case, slope used)
    (0.30, 0.10, 1, "ab"),    # steep uphill
    (0.20, -0.15, 2, "ac"),   # small-scale sag
    (-0.30, -0.10, 3, "bc"),  # steep downhill
    (-0.20, 0.15, 4, "ac"),   # small-scale uplift
    (0.10, 0.30, 5, "bc"),    # gentle uphill
    (-0.10, -0.30, 6, "ab"),  # gentle downhill
]


@pytest.mark.parametrize("theta", [0.0, 0.08, -0.12])
@pytest.mark.parametrize("k_ab,k_bc,case,which", CASES)
def test_six_cases(k_ab, k_bc, case, which, theta):
    (dA, dB, dC), pts = ranges_for_slopes(k_ab, k_bc, theta=theta)
    (sA, zA), (sB, zB), (sC, zC) = pts
    k_ac = (zC - zA) / (sA - sC)
    u, z = 2.0, 50.0
    out = TerrainExtractor(P).update(dA, dB, dC, True, True, True, z, theta, u)
    assert out.k_ab == pytest.approx(k_ab, abs=1e-12)
    assert out.k_bc == pytest.approx(k_bc, abs=1e-12)
    assert out.k_ac == pytest.approx(k_ac, abs=1e-12)
    assert out.feature_case == case
    k = {"ab": k_ab, "bc": k_bc, "ac": k_ac}[which]
    assert out.delta_h == pytest.approx(u * P.T * k, abs=1e-12)
    # h from the beam nearest vertical: beam 2 for these pitches
    assert out.h == pytest.approx(10.0, abs=1e-12)
    assert out.h_e == pytest.approx(P.h_d + out.delta_h - out.h, abs=1e-12)
    assert out.z_d == pytest.approx(z - out.h_e, abs=1e-12)
    assert out.bottom_lock


@pytest.mark.parametrize("k_ab,k_bc,case", [
    (0.2, 0.0, 1),     # k_AB > k_BC >= 0
    (0.0, -0.2, 6),    # 0 >= k_AB > k_BC  (first row of eq 9 wins over k_AB >= 0 > k_BC)
    (-0.2, 0.0, 4),    # k_BC >= 0 > k_AB  (wins over 0 >= k_BC > k_AB)
    (0.2, 0.2, 5),     # k_BC >= k_AB > 0
    (0.0, 0.0, 6),     # flat: not covered by eq 9 -> documented default
    (-0.2, -0.2, 6),   # uniform downhill: not covered by eq 9 -> documented default
])
def test_eq9_boundaries(k_ab, k_bc, case):
    k, c = select_slope(k_ab, k_bc, 0.5 * (k_ab + k_bc))
    assert c == case
    expected = {1: k_ab, 6: k_ab, 4: 0.5 * (k_ab + k_bc), 5: k_bc}[case]
    assert k == expected


def test_uphill_ahead_commands_shallower():
    (dA, dB, dC), _ = ranges_for_slopes(0.3, 0.1)
    out = TerrainExtractor(P).update(dA, dB, dC, True, True, True, 50.0, 0.0, 2.0)
    # case 1 (k_AB > k_BC >= 0): k = k_AB; eq (9) delta_h = u T k = 2 * 0.5 * 0.3
    assert out.feature_case == 1 and out.seabed_slope == pytest.approx(0.3, abs=1e-12)
    assert out.delta_h == pytest.approx(0.3, abs=1e-12)
    assert out.h == pytest.approx(10.0, abs=1e-12) and out.z_seabed == pytest.approx(60.0, abs=1e-12)
    # z_d = z - (h_d + delta_h - h) = 50 - 0.3: 0.3 m shallower than plain altitude keeping
    assert out.z_d == pytest.approx(49.7, abs=1e-12)
    assert out.z_d_rate == pytest.approx(-0.6, abs=1e-12)   # -u k: the command rises at 0.6 m/s


def test_altitude_uses_beam_nearest_vertical():
    # pitch 55 deg nose-down: alpha - theta - 90 = -5 deg for beam 1 (30 deg)
    theta = -55 * DEG
    ext = TerrainExtractor(P)
    out = ext.update(12.0, 20.0, 30.0, True, True, True, 40.0, theta, 1.0)
    assert out.h == pytest.approx(12.0 * math.sin(30 * DEG - theta))


def test_two_beams_degrade_to_one_slope():
    (dA, dB, dC), pts = ranges_for_slopes(0.2, 0.1)
    out = TerrainExtractor(P).update(dA, dB, dC, True, True, False, 50.0, 0.0, 2.0)
    assert out.feature_case == 0 and out.bottom_lock
    assert out.k_ab == pytest.approx(0.2)
    assert out.delta_h == pytest.approx(2.0 * P.T * 0.2)


def test_one_beam_gives_altitude_only():
    (dA, dB, dC), _ = ranges_for_slopes(0.2, 0.1)
    out = TerrainExtractor(P).update(dA, dB, dC, False, True, False, 50.0, 0.0, 2.0)
    assert out.delta_h == 0.0 and out.h == pytest.approx(10.0) and out.bottom_lock


@pytest.mark.parametrize("ping_period", [0.5, 0.2, 1.0])
def test_no_beam_holds_and_climbs_at_the_lost_climb_rate(ping_period):
    # the held command rises lost_climb_rate per second of the actual ping period
    # (the first round used a constant 0.5 s: at a 5 Hz sonar it climbed 2.5x too fast)
    ext = TerrainExtractor(P)
    (dA, dB, dC), _ = ranges_for_slopes(0.0, 0.0)
    good = ext.update(dA, dB, dC, True, True, True, 50.0, 0.0, 2.0, dt=0.0)
    lost = [ext.update(0.0, 0.0, 0.0, False, False, False, 50.0, 0.0, 2.0, dt=ping_period)
            for _ in range(4)]
    assert not any(o.bottom_lock for o in lost)
    for k, o in enumerate(lost, start=1):
        # the command never goes below the current depth (50 m), then climbs
        assert o.z_d == pytest.approx(min(good.z_d, 50.0) - P.lost_climb_rate * ping_period * k, abs=1e-12)
        assert o.z_d_rate == -P.lost_climb_rate
    assert all(math.isfinite(v) for v in lost[-1])


def test_altimeter_mode_uses_middle_beam_only():
    (dA, dB, dC), _ = ranges_for_slopes(0.3, 0.1)
    out = TerrainExtractor(ExtractorParams(mode=1)).update(dA, dB, dC, True, True, True, 50.0, 0.0, 2.0)
    assert out.delta_h == 0.0 and out.h == pytest.approx(10.0) and out.feature_case == 0


@pytest.mark.parametrize("kw,name", [({"alpha1_deg": 0.0}, "alpha1_deg"), ({"alpha3_deg": 180.0}, "alpha3_deg"),
                                     ({"h_d": 0.0}, "h_d"), ({"h_d": -3.0}, "h_d"), ({"T": float("inf")}, "T"),
                                     ({"mode": 3}, "mode"), ({"method": 2}, "method"),
                                     ({"fit_behind": 0.0}, "fit_behind"), ({"fit_ahead": -5.0}, "fit_ahead"),
                                     ({"fit_memory": 0.0}, "fit_memory"), ({"fit_age_tau": -1.0}, "fit_age_tau"),
                                     ({"fit_cross": 0.0}, "fit_cross"), ({"fit_bridge": 0.0}, "fit_bridge"),
                                     ({"fit_margin": -0.1}, "fit_margin"), ({"fit_margin": 10.0}, "fit_margin"),
                                     ({"fit_extrapolate": -1.0}, "fit_extrapolate"),
                                     ({"fit_behind": float("nan")}, "fit_behind"),
                                     ({"preview_curvature_gain": 0.0}, "preview_curvature_gain")])
def test_bad_parameters(kw, name):
    with pytest.raises(ParameterError, match=name):
        ExtractorParams(**kw)


def test_non_finite_input_is_refused():
    with pytest.raises(ValueError, match="d2"):
        TerrainExtractor(P).update(10.0, float("nan"), 10.0, True, True, True, 50.0, 0.0, 2.0)


# --------------------------------------------------------------------------
# Seabed preview envelope (docs/conventions.md D14), off by default
# --------------------------------------------------------------------------
GAMMA = 20.0
PV = ExtractorParams(T=0.0, preview=1, preview_climb_deg=GAMMA, preview_horizon=40.0)


def cliff_ranges(S, x_cliff=30.0, z=90.0, deep=100.0, top=94.0, p=P):
    """Exact slant ranges over a vertical cliff (flat ``deep`` before
    ``x_cliff``, flat ``top`` after), vehicle level at depth ``z``, along-track
    position ``S``: the three beams at 30/90/150 deg, theta = 0."""
    out = []
    for a in (p.alpha1_deg * DEG, p.alpha2_deg * DEG, p.alpha3_deg * DEG):
        c, s = math.cos(a), math.sin(a)
        cands = []
        for depth, lo, hi in ((deep, -math.inf, x_cliff), (top, x_cliff, math.inf)):
            d = (depth - z) / s
            if lo <= S + d * c <= hi:
                cands.append(d)
        if c > 0 and x_cliff >= S:                  # vertical face at x_cliff
            d = (x_cliff - S) / c
            if top <= z + d * s <= deep:
                cands.append(d)
        out.append(min(cands))
    return out


def test_preview_off_is_the_paper_extractor():
    a, b = TerrainExtractor(P), TerrainExtractor(ExtractorParams(preview=0, preview_climb_deg=5.0))
    for k in range(30):
        d = cliff_ranges(float(k))
        assert a.update(*d, True, True, True, 90.0, 0.0, 2.0) == b.update(*d, True, True, True, 90.0, 0.0, 2.0, dt=0.5)


def test_preview_envelope_rises_at_climb_slope_before_cliff():
    u, dt, z, x_cliff = 2.0, 0.5, 90.0, 30.0
    tg = math.tan(GAMMA * DEG)
    ext, paper = TerrainExtractor(PV), TerrainExtractor(ExtractorParams(T=0.0))
    zd, zp, pts = [], [], []
    for k in range(int(x_cliff)):
        S = k * u * dt
        d = cliff_ranges(S, x_cliff, z)
        o = ext.update(*d, True, True, True, z, 0.0, u, dt=dt)
        zp.append(paper.update(*d, True, True, True, z, 0.0, u, dt=dt).z_d)
        # independent envelope: every hit point seen so far, ahead within the horizon
        for di, a in zip(d, (30.0, 90.0, 150.0)):
            pts.append((S + di * math.cos(a * DEG), z + di * math.sin(a * DEG)))
        env = min([zj - 10.0 + tg * (sj - S) for sj, zj in pts if 0.0 <= sj - S <= 40.0])
        assert o.z_d == pytest.approx(min(zp[-1], env), abs=1e-9)
        zd.append((S, o.z_d, o.z_d_rate, env < zp[-1]))
    assert all(v == pytest.approx(90.0) for v in zp)      # paper (T = 0): level until over the cliff
    binding = [(S, c, r) for S, c, r, b in zd if b and S < x_cliff]
    assert binding, "the envelope never acted before the cliff"
    first = binding[0][0]
    assert first >= x_cliff - 6.0 / tg - 1.0            # it acts no earlier than the geometry allows
    # once the forward beam has seen the cliff top (4 m above the vehicle's
    # beam origin: 4 / tan 30 deg ahead) the nearest top point binds and the
    # command rises by tan(gamma) per metre travelled
    seen_top = [b for b in binding if b[0] >= x_cliff - 4.0 / math.tan(30 * DEG)]
    assert len(seen_top) >= 5
    for (S0, c0, _), (S1, c1, r1) in zip(seen_top, seen_top[1:]):
        assert c1 - c0 == pytest.approx(-tg * (S1 - S0), abs=1e-9)   # climb slope tan(gamma)
        assert r1 == pytest.approx(-u * tg)
    # just before the cliff the command has risen to within tan(gamma) * 1 m of the cliff-top level
    S_last, c_last, _ = binding[-1]
    assert c_last == pytest.approx(94.0 - 10.0 + tg * (x_cliff - S_last), abs=0.5)
    assert c_last < 90.0 - 4.0


def test_preview_ignores_points_behind_and_beyond_horizon():
    ext = TerrainExtractor(ExtractorParams(T=0.0, preview=1, preview_climb_deg=GAMMA, preview_horizon=5.0))
    # forward hit 6.93 m ahead at the cliff top, beyond a 5 m horizon
    d = cliff_ranges(30.0 - 6.0)
    o = ext.update(*d, True, True, True, 90.0, 0.0, 2.0)
    assert o.z_d == pytest.approx(90.0)
    ext2 = TerrainExtractor(PV)
    ext2.update(*cliff_ranges(24.0), True, True, True, 90.0, 0.0, 2.0)
    # travel 50 m: every stored point is behind, only the new (flat) ping counts
    flat = cliff_ranges(0.0, x_cliff=1e6)
    o = ext2.update(*flat, True, True, True, 90.0, 0.0, 2.0, dt=25.0)
    assert o.z_d == pytest.approx(90.0)


def test_preview_dead_reckons_along_track_with_pitch():
    th, u, dt = 0.1, 2.0, 0.5
    ext = TerrainExtractor(PV)
    ext.update(0.0, 10.0 / math.cos(th), 0.0, False, True, False, 90.0, th, u)
    ext.update(0.0, 10.0 / math.cos(th), 0.0, False, True, False, 90.0, th, u, dt=dt)
    assert ext._s == pytest.approx(u * math.cos(th) * dt)


def test_preview_margin_lets_vehicle_closer():
    d = cliff_ranges(30.0 - 7.0)
    a = TerrainExtractor(PV).update(*d, True, True, True, 90.0, 0.0, 2.0)
    b = TerrainExtractor(ExtractorParams(T=0.0, preview=1, preview_climb_deg=GAMMA,
                                         preview_margin=1.5)).update(*d, True, True, True, 90.0, 0.0, 2.0)
    assert b.z_d == pytest.approx(a.z_d + 1.5)


@pytest.mark.parametrize("kw,name", [({"preview": 2}, "preview"), ({"preview_climb_deg": 90.0}, "preview_climb_deg"),
                                     ({"preview_horizon": 0.0}, "preview_horizon"),
                                     ({"preview_margin": 10.0}, "preview_margin"),
                                     ({"preview_margin": -1.0}, "preview_margin")])
def test_bad_preview_parameters(kw, name):
    with pytest.raises(ParameterError, match=name):
        ExtractorParams(**kw)
