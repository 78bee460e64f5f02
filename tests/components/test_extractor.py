"""Extractor checks: eq (6)-(9) from hand-built hit points (issue 2)."""
import math

import numpy as np
import pytest

from components._params import ParameterError
from components.extractor import ExtractorParams, TerrainExtractor, select_slope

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
    assert out.delta_h > 0
    seabed_below = 50.0 + out.h
    assert out.z_d < seabed_below - P.h_d  # shallower than plain altitude keeping
    assert out.z_d_rate < 0                # command is rising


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


def test_no_beam_holds_and_climbs():
    ext = TerrainExtractor(P)
    (dA, dB, dC), _ = ranges_for_slopes(0.0, 0.0)
    good = ext.update(dA, dB, dC, True, True, True, 50.0, 0.0, 2.0)
    lost1 = ext.update(0.0, 0.0, 0.0, False, False, False, 50.0, 0.0, 2.0)
    lost2 = ext.update(0.0, 0.0, 0.0, False, False, False, 50.0, 0.0, 2.0)
    assert not lost1.bottom_lock and not lost2.bottom_lock
    assert lost1.z_d < good.z_d and lost2.z_d < lost1.z_d   # climbing (shallower)
    assert all(math.isfinite(v) for v in lost2[:8])


def test_altimeter_mode_uses_middle_beam_only():
    (dA, dB, dC), _ = ranges_for_slopes(0.3, 0.1)
    out = TerrainExtractor(ExtractorParams(mode=1)).update(dA, dB, dC, True, True, True, 50.0, 0.0, 2.0)
    assert out.delta_h == 0.0 and out.h == pytest.approx(10.0) and out.feature_case == 0


@pytest.mark.parametrize("kw,name", [({"alpha1_deg": 0.0}, "alpha1_deg"), ({"alpha3_deg": 180.0}, "alpha3_deg"),
                                     ({"h_d": 0.0}, "h_d"), ({"h_d": -3.0}, "h_d"), ({"T": float("inf")}, "T"),
                                     ({"mode": 3}, "mode")])
def test_bad_parameters(kw, name):
    with pytest.raises(ParameterError, match=name):
        ExtractorParams(**kw)


def test_non_finite_input_is_refused():
    with pytest.raises(ValueError, match="d2"):
        TerrainExtractor(P).update(10.0, float("nan"), 10.0, True, True, True, 50.0, 0.0, 2.0)
