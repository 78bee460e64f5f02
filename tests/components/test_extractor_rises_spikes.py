"""The rise guidance (E8) among multipath spikes: what a wall's face has that a run of
spikes on a rising seabed has not (components/extractor/rises.py, docs/conventions.md D28)."""
import math

import pytest

from components.extractor import ExtractorParams
from components.extractor.rises import RiseAhead, rise_ahead, second_shallowest, swept_over
from test_extractor_rises import MISSION, NOISE, T30, _wall_points

# The forward-pointing hits ahead of a vehicle climbing a 15 deg flank of Table 3 with multipath
# spikes (s along track, Z depth, T ping time), as the estimator held them: ping 261.5 returned
# long (1.5 m beyond the flank, 0.45 m deeper), ping 263.5 short (2.5 m nearer, 0.7 m shallower);
# with the flank's hit of ping 262.5 between them they are three ever shallower hits of pings 1 s
# apart within 1 m along track, spanning 2.0 m in depth: a face by count, depth and time alone.
FLANK = [(3.89, 78.56, 258.5), (4.92, 78.33, 259.0), (5.96, 78.11, 259.5), (7.00, 77.89, 260.0),
         (8.02, 77.68, 260.5), (9.03, 77.47, 261.0), (11.23, 77.04, 262.0), (11.63, 77.70, 261.5),
         (11.96, 75.69, 263.5), (12.45, 76.81, 262.5), (13.58, 76.60, 263.0), (15.43, 76.27, 264.0),
         (16.30, 76.13, 264.5), (17.25, 75.97, 265.0), (18.26, 75.81, 265.5), (19.30, 75.65, 266.0),
         (20.35, 75.50, 266.5)]


def test_spikes_on_a_flank_are_no_wall_a_ray_went_over_before_the_top_hit():
    """The ray of ping 263.0, between the run's hits, ended 1.6 m beyond its highest hit (of
    263.5): a forward beam sweeping up a face meets it higher each ping and passes over it only
    after its highest hit. Without that ray the same hits make a three-hit wall."""
    assert rise_ahead(FLANK, NOISE, T30) is None
    assert rise_ahead(FLANK, NOISE, T30, confirm=3) is None
    assert swept_over(FLANK, 263.5, 11.96 + NOISE)
    without = [q for q in FLANK if q[2] != 263.0]
    wall = rise_ahead(without, NOISE, T30, confirm=3)
    assert wall is not None and 11.0 < wall[2] < 12.0


# A gentler flank (hills with spikes): a long return (ping 55.0) and a short one (56.5) around the
# flank's hit of 55.5, the ray of 56.0 ending only 0.7 m beyond: three hits in order, 2.07 m deep.
HILL = [(13.13, 91.33, 54.0), (14.22, 91.07, 54.5), (16.48, 90.56, 55.5), (17.00, 89.42, 56.5),
        (17.44, 91.49, 55.0), (17.73, 90.29, 56.0)]


def test_three_hits_are_no_face_four_are():
    """Three ever shallower hits in order can be two spikes and a flank's hit between them; a
    face spanning the 2 m a wall needs is swept in four pings or more at up to 3 m/s (the
    forward ray climbs it 1.5 m tan 30 deg = 0.87 m a ping): four such hits are a wall."""
    assert rise_ahead(HILL, NOISE, T30, confirm=3) is not None
    assert rise_ahead(HILL, NOISE, T30) is None
    climb = 1.5 * T30
    assert 3 * climb > NOISE + T30 > 2 * climb                 # three steps span it, two do not
    pts = [(float(s), 100.0, -30.0 + s) for s in range(-1, 12)]
    pts += [(12.0, 100.0 - k * climb, 0.5 * k) for k in range(4)]
    pts += [(13.0 + k, 97.0, 2.0 + 0.5 * k) for k in range(3)]
    assert rise_ahead(sorted(pts), NOISE, T30)[:3] == (100.0, 97.0, 12.0)


def test_a_face_is_swept_in_order_and_may_lose_two_pings():
    """A real face: every ray beyond it came after its highest hit (no sweep over), also with
    two pings of the face lost (1.5 s between two of its hits); three lost break it."""
    pts = _wall_points(12.0, 3.0, n_face=6)
    face = [q for q in pts if q[0] == 12.0]
    assert not swept_over(pts, max(q[2] for q in face), 12.0 + NOISE)
    lost2 = [q for q in pts if not (q[0] == 12.0 and q[2] in (1.0, 1.5))]     # pings 1.0, 1.5 lost
    assert rise_ahead(lost2, NOISE, T30)[:3] == (100.0, 97.0, 12.0)
    lost3 = [q for q in pts if not (q[0] == 12.0 and q[2] in (0.5, 1.0, 1.5))]
    assert rise_ahead(lost3, NOISE, T30) is None


def test_one_spike_above_the_top_is_not_the_top_two_hits_are():
    """Z_top beyond the face is the second shallowest hit there: one short return 1.5 m above
    the top is a spike; a higher rise beyond is hit by several pings and counts."""
    pts = _wall_points(12.0, 3.0)
    one = sorted(pts + [(15.5, 95.5, 11.0)])
    assert rise_ahead(one, NOISE, T30)[1] == 97.0
    two = sorted(pts + [(15.5, 95.5, 11.0), (16.5, 95.5, 11.5)])
    assert rise_ahead(two, NOISE, T30)[1] == 95.5
    assert second_shallowest([3.0, 1.0, 2.0]) == 2.0 and second_shallowest([4.0]) == 4.0
    assert second_shallowest([]) == math.inf


class _Ring:
    """Hits ahead of a vehicle at the origin heading north (s = X)."""

    def __init__(self, points):
        self.points = points

    def ahead(self, x, y, psi, t, times=False):
        return [(s - x, z, tt) for s, z, tt in self.points]


def test_an_already_climbing_command_is_not_pulled_down():
    """Where E8 would first replace the command with a deeper one by more than the noise of a
    difference of two hits, the command already climbs (the envelope E4 bound on the wall):
    E8 then only raises it where shallower; by less, E8 takes over."""
    p = ExtractorParams(rise_guidance=1, **MISSION)
    ring = _Ring(_wall_points(40.0, 3.0))
    g = RiseAhead(p)
    z_rise, _ = g.command(200.0, 0.0, ring, 0.0, 0.0, 0.0, 20.0, 2.0, 2.0)    # a deep command: replaced
    assert z_rise == pytest.approx(100.0 - p.h_d - p.fit_margin)             # the wall far: c = 0
    g = RiseAhead(p)
    assert g.command(z_rise - 0.2, 0.0, ring, 0.0, 0.0, 0.0, 20.0, 2.0, 2.0) == (z_rise, 0.0)
    g = RiseAhead(p)
    high = z_rise - 2.0 * NOISE
    assert g.command(high, -0.5, ring, 0.0, 0.0, 0.0, 20.0, 2.0, 2.0) == (high, -0.5)
    assert g.command(high, -0.5, ring, 1.0, 0.0, 0.0, 20.5, 2.0, 2.0) == (high, -0.5)   # decided once
