"""The vehicle's physical limits (components/vehicle/limits.py) and the
seabed along a track (components/seabed/track.py) against hand calculations: the stern plane's pitch authority from the Table 2
coefficients, and the seabed climbs along a track on seabeds whose slope is
known in closed form."""
import math

import pytest

from tfcosim_physics.seabed.track import SLOPE_BASELINE_M, steep_climbs, track_slopes
from tfcosim_physics.vehicle.limits import pitch_hold_limit, vertical_limits


def stern_plane_pitch_limit(u, vp):
    return pitch_hold_limit(vp, u)


def climb_limit(u, vp, theta_max):
    return vertical_limits(vp, u, theta_max).gamma_max
from tfcosim_physics.seabed.base import Seabed
from tfcosim_physics.vehicle import VehicleParams


def test_stern_plane_holds_eleven_degrees_at_half_a_metre_per_second():
    # hand calculation, Table 2 + docs/parameters.md: M_ds = -1.75e3 kg, delta_s_max = 25 deg,
    # W = B = 4.9e4 N, z_g = 0.02 m, z_b = 0:  sin(theta) = 0.5^2 * 1750 * 0.43633 / (0.02 * 49000)
    fin = 0.25 * 1750.0 * math.radians(25.0)          # 190.9 N m
    restoring = 0.02 * 49000.0                         # 980 N m
    expected = math.degrees(math.asin(fin / restoring))
    assert expected == pytest.approx(11.23, abs=0.01)
    assert math.degrees(stern_plane_pitch_limit(0.5, VehicleParams())) == pytest.approx(expected, abs=1e-9)


def test_stern_plane_authority_grows_with_speed_squared_and_is_unbounded_above_the_crossover():
    vp = VehicleParams()
    s1 = math.sin(stern_plane_pitch_limit(0.3, vp))
    s2 = math.sin(stern_plane_pitch_limit(0.6, vp))
    assert s2 == pytest.approx(4.0 * s1, rel=1e-12)           # u^2
    crossover = math.sqrt(0.02 * 49000.0 / (1750.0 * math.radians(25.0)))   # fin moment = restoring moment
    assert crossover == pytest.approx(1.133, abs=1e-3)
    assert stern_plane_pitch_limit(crossover * 1.001, vp) == pytest.approx(math.pi / 2)
    assert stern_plane_pitch_limit(2.0, vp) == pytest.approx(math.pi / 2)
    # a larger metacentric height (BG) resists more: a smaller angle
    stiff = VehicleParams(z_g=0.04)
    assert math.sin(stern_plane_pitch_limit(0.5, stiff)) == pytest.approx(0.5 * math.sin(
        stern_plane_pitch_limit(0.5, vp)), rel=1e-12)
    # no restoring moment (BG = 0): nothing to hold against
    assert stern_plane_pitch_limit(0.1, VehicleParams(z_g=0.0)) == pytest.approx(math.pi / 2)


def test_climb_limit_is_the_smaller_of_pitch_limit_and_authority():
    vp = VehicleParams()
    assert climb_limit(2.0, vp, math.radians(30.0)) == pytest.approx(math.radians(30.0))
    assert climb_limit(0.5, vp, math.radians(30.0)) == pytest.approx(stern_plane_pitch_limit(0.5, vp))


class _Ramp(Seabed):
    """depth = 100 m, rising at ``slope`` (elevation per metre) for s in [a, b] along +x."""

    def __init__(self, a, b, slope):
        self.a, self.b, self.k = a, b, slope

    def depth(self, x, y):
        return 100.0 - self.k * (min(max(x, self.a), self.b) - self.a)

    def depth_array(self, x, y):
        import numpy as np
        return 100.0 - self.k * (np.clip(x, self.a, self.b) - self.a)


def test_track_slopes_recover_a_known_ramp():
    sb = _Ramp(100.0, 200.0, math.tan(math.radians(38.0)))
    s, x, y, slope = track_slopes(sb, (0.0, 0.0), (300.0, 0.0))
    inside = (s >= 100.0) & (s <= 200.0 - SLOPE_BASELINE_M)
    assert [math.degrees(v) for v in slope[inside]] == pytest.approx([38.0] * int(inside.sum()), abs=1e-9)
    assert max(abs(v) for v in slope[(s < 100.0 - SLOPE_BASELINE_M) | (s > 200.0)]) == 0.0


def test_steep_climbs_finds_the_stretch_steeper_than_the_limit_only():
    steep = _Ramp(100.0, 200.0, math.tan(math.radians(38.0)))
    climbs = steep_climbs(steep, (0.0, 0.0), (300.0, 0.0), math.radians(30.0))
    assert len(climbs) == 1
    c = climbs[0]
    # the 5 m slope window exceeds 30 deg once (38 - 30) / 38 of it lies on the ramp: from s ~ 96 m
    assert 95.0 <= c.s_start_m <= 100.0 and c.s_end_m == pytest.approx(200.0, abs=1.0)
    assert math.degrees(c.slope_rad) == pytest.approx(38.0, abs=1e-9) and c.y_m == 0.0
    gentle = _Ramp(100.0, 200.0, math.tan(math.radians(19.0)))     # Table 3's steepest flank
    assert steep_climbs(gentle, (0.0, 0.0), (300.0, 0.0), math.radians(30.0)) == []
    # downhill is never a climb
    assert steep_climbs(steep, (300.0, 0.0), (0.0, 0.0), math.radians(30.0)) == []


def test_table3_along_the_mission_track_stays_below_the_pitch_limit():
    from tfcosim_physics.seabed import load_seabed
    s, x, y, slope = track_slopes(load_seabed("table3"), (-400.0, -400.0), (400.0, 400.0))
    # the paper's Table 3 diagonal peaks at about 19 deg (docs/results.md)
    assert 15.0 < math.degrees(float(slope.max())) < 25.0
