"""Confirmation of a closer return before it counts for the climb envelope
(E3b, components/extractor/obstacle_check.py), on its own and in the estimator.

A spike is one random range of one ping; a real obstacle is seen again by
the next pings of the same beam and, where it is, by the other beams.
"""
from __future__ import annotations

import math

import pytest

from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
from tfcosim_physics.extractor.obstacle_check import ObstacleCheck
from tfcosim_physics.extractor.robust import CONFIRM_PINGS
from tfcosim_physics.seabed import PlaneSeabed
from tfcosim_physics.sounders import SounderArray, SounderParams

from test_seabed_estimator import DT, EST, H_D, StepSeabed, straight

TOL = 2.5        # the mission's gate threshold: 3 x 0.5 m + 1 m


def test_one_return_is_held_two_agreeing_ones_pass_it_on():
    oc = ObstacleCheck(2)
    assert oc.observe(10, 0, 20.0, 0.0, 95.0, 0.0, 0.0, TOL) == []
    assert oc.observe(11, 0, 21.0, 0.0, 95.1, 1.0, 0.0, TOL) == []
    # the third sighting of the same beam passes on itself and both held ones
    assert sorted(oc.observe(12, 0, 22.0, 0.0, 94.9, 2.0, 0.0, TOL)) == \
        [(20.0, 0.0, 95.0), (21.0, 0.0, 95.1), (22.0, 0.0, 94.9)]
    # later sightings pass at once (the held ones agree), each point only once
    assert oc.observe(13, 0, 23.0, 0.0, 95.0, 3.0, 0.0, TOL) == [(23.0, 0.0, 95.0)]


def _forward_hit(xv, zv, rng, depression_deg=30.0):
    """(X, Z) of a forward-beam return of range ``rng`` from the vehicle at (xv, zv)."""
    a = math.radians(depression_deg)
    return xv + rng * math.cos(a), zv + rng * math.sin(a)


def test_a_short_return_inside_the_chains_own_rays_is_not_confirmed():
    # two forward returns from a level seabed 10 m down (20 m range), held as closer than
    # a fit that lies 0.5 m too deep; the next ping's return is a multipath spike 6 m short.
    # The earlier rays went by the spike's point (0.5 m and 1.0 m off them, the vehicle
    # moving 1 m a ping) and ended 6 m beyond it: it stands in their free water
    oc = ObstacleCheck(2)
    for k, xv in enumerate((0.0, 1.0)):
        X, Z = _forward_hit(xv, 90.0, 20.0)
        assert oc.observe(10 + k, 0, X, 0.0, Z, xv, 0.0, TOL, -1, 90.0) == []
    X, Z = _forward_hit(2.0, 90.0, 14.0)
    assert oc.observe(12, 0, X, 0.0, Z, 2.0, 0.0, TOL, -1, 90.0) == []
    # without the vehicle's depth (no rays kept) the same chain confirms the spike
    oc = ObstacleCheck(2)
    for k, xv in enumerate((0.0, 1.0)):
        X, Z = _forward_hit(xv, 90.0, 20.0)
        oc.observe(10 + k, 0, X, 0.0, Z, xv, 0.0, TOL)
    X, Z = _forward_hit(2.0, 90.0, 14.0)
    assert len(oc.observe(12, 0, X, 0.0, Z, 2.0, 0.0, TOL)) == 3


def test_a_wall_face_swept_upwards_is_still_confirmed():
    # a vertical face at X = 20 m: each ray, from nearer, meets it higher; every earlier
    # ray ends at the face, below the later hit and less than the gate threshold beyond it
    oc = ObstacleCheck(2)
    out = []
    for k, xv in enumerate((0.0, 1.0, 2.0)):
        rng = (20.0 - xv) / math.cos(math.radians(30.0))
        X, Z = _forward_hit(xv, 90.0, rng)
        out = oc.observe(10 + k, 0, X, 0.0, Z, xv, 0.0, TOL, -1, 90.0)
    assert len(out) == 3


def test_need_zero_passes_every_return_at_once():
    assert ObstacleCheck(0).observe(1, 1, 5.0, 6.0, 7.0, 0.0, 0.0, TOL) == [(5.0, 6.0, 7.0)]


def test_an_accepted_return_of_the_beam_breaks_its_persistence():
    oc = ObstacleCheck(2)
    oc.observe(10, 0, 20.0, 0.0, 95.0, 0.0, 0.0, TOL)
    oc.accepted(11, 0)                        # the beam returned from the fitted seabed
    oc.observe(12, 0, 60.0, 0.0, 80.0, 2.0, 0.0, TOL)
    # far from both held returns (3-D) and the chain is broken: still held
    assert oc.observe(13, 0, 90.0, 0.0, 70.0, 3.0, 0.0, TOL) == []


def test_other_beams_agree_by_position_within_tol_plus_travel():
    oc = ObstacleCheck(2)
    oc.observe(10, 0, 30.0, 0.0, 95.0, 0.0, 0.0, TOL)       # forward beam, 30 m ahead
    oc.observe(11, 0, 31.0, 0.0, 95.0, 1.0, 0.0, TOL)
    # the middle beam over the same place 28 m later: 3-D distance 0.5 m <= 2.5 + 28
    out = oc.observe(12, 1, 30.5, 0.0, 95.0, 29.0, 0.0, TOL)
    assert len(out) == 3
    # a middle-beam return 4 m from any held one, the vehicle not having moved: held
    oc2 = ObstacleCheck(2)
    oc2.observe(10, 0, 30.0, 0.0, 95.0, 0.0, 0.0, TOL)
    oc2.observe(10, 2, 34.0, 0.0, 95.0, 0.0, 0.0, TOL)
    assert oc2.observe(10, 1, 30.0, 4.0, 95.0, 0.0, 0.0, TOL) == []


def test_held_returns_older_than_the_window_do_not_count():
    oc = ObstacleCheck(2)
    oc.observe(10, 0, 20.0, 0.0, 95.0, 0.0, 0.0, TOL)
    oc.observe(11, 0, 20.5, 0.0, 95.0, 0.0, 0.0, TOL)
    assert oc.observe(11 + CONFIRM_PINGS + 1, 0, 21.0, 0.0, 95.0, 0.0, 0.0, TOL) == []


def test_the_window_counts_the_beams_returns_not_pings():
    # CONFIRM_PINGS more returns of the beam (from the seabed) end a held return's window
    oc = ObstacleCheck(2)
    oc.observe(oc.returned(0), 0, 20.0, 0.0, 95.0, 0.0, 0.0, TOL)
    oc.observe(oc.returned(0), 0, 20.5, 0.0, 95.0, 0.0, 0.0, TOL)
    for _ in range(CONFIRM_PINGS):
        oc.returned(0)
    assert oc.observe(oc.returned(0), 0, 21.0, 0.0, 95.0, 0.0, 0.0, TOL) == []


def _fly_with(seabed, poses, inject=None, **params):
    """Ping at the poses; ``inject = (ping, beam, range)`` replaces one range,
    ``inject = (first_ping, beam, None, shorten)`` shortens that beam's ranges
    by ``shorten`` from ``first_ping`` on."""
    ext = TerrainExtractor(ExtractorParams(**dict(EST, **params)))
    snd = SounderArray(SounderParams(), seabed)
    outs = []
    for k, (x, y, z, th, psi) in enumerate(poses):
        r = snd.measure(x, y, z, th, psi)
        d = [r.d1, r.d2, r.d3]
        if inject and len(inject) == 3 and inject[0] == k:
            d[inject[1]] = inject[2]
        elif inject and len(inject) == 4 and k >= inject[0]:
            d[inject[1]] -= inject[3]
        outs.append(ext.update(*d, r.valid1, r.valid2, r.valid3, z, th, 2.0, dt=DT if k else 0.0,
                               x=x, y=y, psi=psi))
    return outs


def test_a_persistent_obstacle_seen_through_dropouts_binds_at_its_third_return():
    # the block of the test below, but the forward beam returns only at every third ping from
    # ping 25 on (pings 25, 28, 31, ...; dropouts between). Counted in pings, the return of
    # ping 25 is 6 pings old at ping 31 and no longer confirms; counted in the beam's returns
    # it is two returns old, and the third return, at ping 31, passes all three (D30)
    sb = PlaneSeabed(100.0, 0.0, 0.0)
    poses = straight(40, z=90.0)
    flat = sb.depth(0.0, 0.0) - H_D - 0.15
    ext = TerrainExtractor(ExtractorParams(**EST))
    snd = SounderArray(SounderParams(), sb)
    lift = None
    for k, (x, y, z, th, psi) in enumerate(poses):
        r = snd.measure(x, y, z, th, psi)
        v1 = r.valid1 and (k < 25 or (k - 25) % 3 == 0)
        o = ext.update(r.d1 - (6.0 if k >= 25 else 0.0), r.d2, r.d3, v1, r.valid2, r.valid3, z, th, 2.0,
                       dt=DT if k else 0.0, x=x, y=y, psi=psi)
        if lift is None and o.z_d < flat - 0.05:
            lift = k
    assert lift == 31


@pytest.mark.parametrize("beam", [0, 1])
def test_a_spike_seen_by_one_ping_only_does_not_lift_the_command(beam):
    sb = PlaneSeabed(100.0, 0.0, 0.0)
    poses = straight(40, z=90.0)
    clean = _fly_with(sb, poses)
    # 6 m closer than the seabed: 20 m -> 14 m forward, 10 m -> 4 m straight down
    true = 10.0 / math.sin(math.radians(30.0 if beam == 0 else 90.0))
    spiky = _fly_with(sb, poses, inject=(25, beam, true - 6.0))
    # the spike is neither in the fit nor in the envelope: one point fewer in the fit's
    # sums changes the command in its last bits only
    assert [o.z_d for o in spiky] == pytest.approx([o.z_d for o in clean], abs=1e-9)
    if beam != 0:
        return          # straight down (s = 0) is not ahead: the envelope never took it
    # the previous rule (obstacle_confirm = 0) lifted the command at once through E4
    at_once = _fly_with(sb, poses, inject=(25, beam, true - 6.0), obstacle_confirm=0)
    assert min(o.z_d for o in at_once[25:]) < clean[25].z_d - 1.0


def test_a_persistent_obstacle_binds_the_envelope_two_pings_after_it_is_first_seen():
    # from ping 25 on the forward beam returns 6 m short, as from the top of a block
    # rising into its ray: 6 m x sin 30 deg = 3 m above the seabed, 20 m x cos 30 deg
    # - 6 m x cos 30 deg = 12 m ahead. Every such return is closer than the fit by more
    # than the gate (2.5 m of range); with obstacle_confirm = 2 the third one, at ping
    # 27, passes all three to the climb envelope (1 s, 2 m at 2 m/s, after the rule
    # that takes them at once)
    sb = PlaneSeabed(100.0, 0.0, 0.0)
    poses = straight(40, z=90.0)
    flat = sb.depth(0.0, 0.0) - H_D - 0.15

    def first_lift(**kw):
        outs = _fly_with(sb, poses, inject=(25, 0, None, 6.0), **kw)
        return next(k for k, o in enumerate(outs) if o.z_d < flat - 0.05), outs
    k0, _ = first_lift(obstacle_confirm=0)
    k2, outs = first_lift()
    assert (k0, k2) == (25, 27)
    # until then the command is the fit's over the flat seabed, afterwards it climbs
    assert [o.z_d for o in outs[20:27]] == pytest.approx([flat] * 7, abs=1e-9)
    zd = [o.z_d for o in outs[27:33]]
    assert all(b < a for a, b in zip(zd, zd[1:]))
