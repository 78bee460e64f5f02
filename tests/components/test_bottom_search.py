"""The bottom search (components/extractor/search.py): the safe rate of its
equation S1 evaluated independently, and the extractor's depth command while
the seabed is beyond the sounders' range (component level; the closed-loop
mission is in tests/tfcosim/test_honest_runs.py)."""
import math

import pytest

from tfcosim_physics.extractor import search as bs
from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
from tfcosim_physics.seabed import FlatSeabed
from tfcosim_physics.sounders import SounderArray, SounderParams

U, DT = 2.0, 0.5


def s1_margin(w, u, R, h_d, T, k):
    """Equation S1 written out again: lock altitude after the worst-case
    detection delay minus the pull-out height, minus h_d / 2."""
    gamma = math.asin(w / u)
    return R * math.cos(gamma) - w * T * 3 - (1 - math.cos(gamma)) / (k * u) - h_d / 2


@pytest.mark.parametrize("u,R,h_d", [(2.0, 25.0, 10.0), (2.0, 7.0, 10.0), (0.5, 9.0, 10.0), (1.0, 9.0, 12.0)])
def test_safe_rate_is_the_largest_rate_that_satisfies_s1(u, R, h_d):
    w = bs.safe_search_rate(u, R, h_d, DT, 0.015)
    if w < u:
        assert s1_margin(w, u, R, h_d, DT, 0.015) == pytest.approx(0.0, abs=1e-9)   # on the bound
        assert s1_margin(w * 1.001, u, R, h_d, DT, 0.015) < 0.0
    assert s1_margin(w * 0.999, u, R, h_d, DT, 0.015) > 0.0


def test_safe_rate_is_zero_when_the_range_cannot_cover_half_the_altitude():
    assert bs.safe_search_rate(2.0, 4.9, 10.0, DT, 0.015) == 0.0
    assert bs.search_rate(0.5, 2.0, 4.9, 10.0, DT, 0.015) == 0.0


def test_search_rate_is_the_nominal_rate_bounded_by_the_path_angle_and_s1():
    assert bs.search_rate(0.5, 2.0, 25.0, 10.0, DT, 0.015) == 0.5                # the nominal binds
    assert bs.search_rate(0.5, 0.5, 25.0, 10.0, DT, 0.015) == pytest.approx(0.5 * math.sin(math.radians(15)))
    w = bs.search_rate(0.5, 0.5, 9.0, 10.0, DT, 0.015)                            # S1 binds at low speed
    assert 0.0 < w < 0.5 * math.sin(math.radians(15)) and s1_margin(w, 0.5, 9.0, 10.0, DT, 0.015) >= -1e-9
    assert bs.search_rate(0.0, 2.0, 25.0, 10.0, DT, 0.015) == 0.0                 # off


def _pings(ext, snd, z_of, n):
    out = []
    for k in range(n):
        z = z_of(k)
        r = snd.measure(-200.0 + U * DT * k, 0.0, z, 0.0, 0.0)
        out.append(ext.update(r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, z, 0.0, U,
                              dt=DT if k else 0.0, x=-200.0 + U * DT * k))
    return out


@pytest.mark.parametrize("method", [0, 1])
def test_extractor_descends_at_the_search_rate_until_it_sees_the_bottom(method):
    sb = FlatSeabed(100.0)                                   # 40 m below the start, range 25 m
    snd = SounderArray(SounderParams(range_max=25.0), sb)
    ext = TerrainExtractor(ExtractorParams(method=method, search_descent_rate=0.5, search_range_max=25.0))
    # the vehicle descends at the commanded rate while searching (a kinematic stand-in for the controller)
    zs, outs = [60.0], []
    for k in range(120):
        r = snd.measure(-200.0 + U * DT * k, 0.0, zs[-1], 0.0, 0.0)
        o = ext.update(r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, zs[-1], 0.0, U,
                       dt=DT if k else 0.0, x=-200.0 + U * DT * k)
        outs.append(o)
        zs.append(zs[-1] + (max(o.z_d_rate, 0.0) * DT if not o.bottom_lock else 0.0))
    lock = [o.bottom_lock for o in outs]
    first = lock.index(True)
    # two blind pings (the paper's method climbs, the estimator holds level before its first lock),
    # then the search: z_d one ping's descent below the vehicle, rate 0.5 m/s
    held = -ExtractorParams().lost_climb_rate if method == 0 else 0.0
    assert [o.z_d_rate for o in outs[:bs.SEARCH_CONFIRM_PINGS - 1]] == [held]
    searching = [o for o in outs[bs.SEARCH_CONFIRM_PINGS - 1:first] if o.z_d_rate > 0]
    assert len(searching) > 20 and all(o.z_d_rate == 0.5 for o in searching)
    # lock once the middle beam reaches the seabed: the altitude came below 25 m, above h_d / 2
    alt_at_lock = 100.0 - zs[first]
    assert 5.0 < alt_at_lock <= 25.0
    assert all(lock[first:])


def test_no_search_when_the_bottom_is_in_view_or_after_a_lock():
    # in range from the first ping: the estimator's first pings without a fit hold as before
    snd = SounderArray(SounderParams(), FlatSeabed(100.0))
    ext = TerrainExtractor(ExtractorParams(method=1, search_descent_rate=0.5))
    outs = _pings(ext, snd, lambda k: 60.0, 10)
    assert all(o.z_d_rate <= 0.0 for o in outs if not o.bottom_lock) and outs[-1].bottom_lock
    # then the sounders go blind (seabed drops out of range): hold and climb, never search
    ext2 = TerrainExtractor(ExtractorParams(method=0, search_descent_rate=0.5))
    near = SounderArray(SounderParams(range_max=25.0), FlatSeabed(100.0))
    far = SounderArray(SounderParams(range_max=25.0), FlatSeabed(200.0))
    _pings(ext2, near, lambda k: 90.0, 3)
    lost = _pings(ext2, far, lambda k: 90.0, 10)
    assert not any(o.bottom_lock for o in lost)
    assert all(o.z_d_rate == -ExtractorParams().lost_climb_rate for o in lost)


def test_search_off_by_default_keeps_the_paper_behaviour():
    snd = SounderArray(SounderParams(range_max=25.0), FlatSeabed(100.0))
    outs = _pings(TerrainExtractor(ExtractorParams()), snd, lambda k: 60.0, 10)
    rate = ExtractorParams().lost_climb_rate
    assert [o.z_d for o in outs] == pytest.approx([60.0 - rate * DT * k for k in range(10)], abs=1e-12)


def _acquire(altitude, dropout=0.0, seed=0):
    """The estimator's pings from a level start ``altitude`` above a flat seabed."""
    snd = SounderArray(SounderParams(dropout_prob=dropout, seed=seed), FlatSeabed(100.0))
    ext = TerrainExtractor(ExtractorParams(method=1))
    return _pings(ext, snd, lambda k: 100.0 - altitude, 12)


def test_the_estimator_holds_level_until_its_first_lock_and_locks_on_eight_points():
    from tfcosim_physics.extractor.search import ACQUIRE_POINTS
    # the seabed at h_d: no reason to climb; the start depth is held until the fit has
    # ACQUIRE_POINTS points, then the command is the fit's. Level at 10 m the backward
    # beam hits 10 / tan(30 deg) = 17.3 m behind, outside fit_behind (15 m): two points a ping
    outs = _acquire(10.0)
    first = [o.bottom_lock for o in outs].index(True)
    assert 10.0 / math.tan(math.radians(30.0)) > ExtractorParams().fit_behind
    assert first == math.ceil(ACQUIRE_POINTS / 2) - 1
    assert all(o.z_d == 90.0 and o.z_d_rate == 0.0 for o in outs[:first])
    assert outs[first].z_seabed == pytest.approx(100.0, abs=1e-6)
    # with dropout the lock waits for the points, still holding level
    late = _acquire(10.0, dropout=0.5, seed=3)
    first_late = [o.bottom_lock for o in late].index(True)
    assert first_late > first and all(o.z_d == 90.0 for o in late[:first_late])


def test_the_estimator_climbs_before_its_first_lock_when_the_seabed_is_nearer_than_half_h_d():
    outs = _acquire(4.0)                       # below h_d / 2 = 5 m: climb at once, as when lock is lost
    rate = ExtractorParams().lost_climb_rate
    assert outs[0].z_d == 96.0 and outs[1].z_d == pytest.approx(96.0 - rate * DT)
    assert outs[1].z_d_rate == -rate
