"""Sensor faults of the SounderArray exercised against the TerrainExtractor,
and the extractor's outlier rejection (docs/reliability.md).

Everything here is component level (no FMU): a vehicle moving at u = 2 m/s,
level, 10 m above a flat seabed or towards a step, pinged at 2 Hz.
"""
import math

import numpy as np
import pytest

from tfcosim_physics._params import ParameterError
from tfcosim_physics.extractor import ExtractorParams, TerrainExtractor
from tfcosim_physics.seabed import FlatSeabed, GridSeabed
from tfcosim_physics.sounders import SounderArray, SounderParams

DEPTH, Z, U, DT = 100.0, 90.0, 2.0, 0.5          # seabed, vehicle depth, speed, ping period
START = 10                                       # pings before the gate has a basis everywhere
GATE = dict(outlier_gate=3.0)                    # the mission setting (ssp/generate.py)


def flat_ranges(h=DEPTH - Z, theta=0.0, alphas=(30.0, 90.0, 150.0)):
    return tuple(h / math.sin(math.radians(a) - theta) for a in alphas)


def fly(sounder_params, extractor_params, pings=400, seabed=None, z=Z):
    """Level flight along +x at U; returns per-ping (reading, output) lists."""
    sb = seabed or FlatSeabed(DEPTH)
    snd = SounderArray(sounder_params, sb)
    ext = TerrainExtractor(extractor_params)
    readings, outs = [], []
    for k in range(pings):
        x = -200.0 + U * DT * k
        r = snd.measure(x, 0.0, z, 0.0, 0.0)
        o = ext.update(r.d1, r.d2, r.d3, r.valid1, r.valid2, r.valid3, z, 0.0, U, dt=DT if k else 0.0)
        readings.append(r)
        outs.append(o)
    return readings, outs, ext


# ----------------------------------------------------------------- fault model at its limits
@pytest.mark.parametrize("gate", [0.0, 3.0])
def test_noise_half_a_metre_keeps_the_altitude_unbiased(gate):
    _, outs, _ = fly(SounderParams(noise_std=0.5, seed=1), ExtractorParams(outlier_gate=gate))
    h = np.array([o.h for o in outs])
    assert all(o.bottom_lock for o in outs)
    assert abs(h.mean() - 10.0) < 0.1                   # no bias
    assert 0.3 < h.std() < 0.7                          # noise passes, it is not an outlier
    assert all(math.isfinite(o.z_d) for o in outs)


def test_fifty_percent_dropout_degrades_to_fewer_beams_and_holds_when_none():
    readings, outs, _ = fly(SounderParams(dropout_prob=0.5, seed=2), ExtractorParams(**GATE))
    nvalid = np.array([r.valid1 + r.valid2 + r.valid3 for r in readings])
    assert 0.45 < 1 - nvalid.mean() / 3 < 0.55           # about half the returns are missing
    lock = np.array([o.bottom_lock for o in outs])
    assert np.array_equal(lock, nvalid > 0)             # lock as long as any beam answers
    cases = np.array([o.feature_case for o in outs])
    assert np.all(cases[nvalid < 3] == 0)               # eq 9 only with three beams
    # without a return the command climbs at lost_climb_rate from the held one
    lost = np.flatnonzero(~lock[1:]) + 1
    assert lost.size > 20
    z_d = np.array([o.z_d for o in outs])
    rate = ExtractorParams().lost_climb_rate * DT
    for k in lost:
        assert z_d[k] == pytest.approx(min(z_d[k - 1], Z) - rate, abs=1e-12)
    # while locked the altitude is right (memory or a beam): |h - 10| small
    h = np.array([o.h for o in outs])[lock]
    assert np.max(np.abs(h - 10.0)) < 1e-6


def test_out_of_range_returns_are_invalid_and_the_extractor_uses_what_is_left():
    # slanted beams need 20 m at 10 m altitude: a 15 m range window drops them
    readings, outs, _ = fly(SounderParams(range_max=15.0), ExtractorParams(**GATE), pings=20)
    assert all((r.valid1, r.valid2, r.valid3) == (False, True, False) for r in readings)
    assert all(o.bottom_lock and o.h == pytest.approx(10.0) and o.feature_case == 0 for o in outs)
    # and a blanking distance longer than the altitude leaves nothing: hold and climb
    readings, outs, _ = fly(SounderParams(range_min=25.0, range_max=100.0), ExtractorParams(**GATE), pings=5)
    assert not any(r.valid1 or r.valid2 or r.valid3 for r in readings)
    assert not any(o.bottom_lock for o in outs)
    # the first ping holds the current depth; each later one climbs lost_climb_rate * DT
    rate = ExtractorParams().lost_climb_rate
    assert [o.z_d for o in outs] == pytest.approx([Z - rate * DT * k for k in range(5)], abs=1e-12)


@pytest.mark.parametrize("beam", [1, 2, 3])
def test_stuck_beam_is_rejected_by_the_gate(beam):
    seabed = _ramp()                                    # the stuck reading goes stale on a slope
    sp = SounderParams(stuck_beam=beam, noise_std=0.05, seed=3)
    _, off, _ = fly(sp, ExtractorParams(), pings=200, seabed=seabed)
    _, on, ext = fly(sp, ExtractorParams(**GATE), pings=200, seabed=seabed)
    # rejected on every ping: as stuck once found (stuck_pings), or earlier as an outlier
    assert ext.rejected_stuck > 0
    assert ext.rejected_stuck + ext.rejected_outliers > 180
    assert off[-1] != on[-1]
    true_h = [seabed.depth(-200.0 + U * DT * k, 0.0) - Z for k in range(200)]
    err_on = max(abs(o.h - t) for o, t in zip(on[20:], true_h[20:]))
    assert err_on < 0.5
    if beam == 2:                                        # the stuck vertical beam misleads the paper extractor
        err_off = max(abs(o.h - t) for o, t in zip(off[20:], true_h[20:]))
        assert err_off > 5.0


def test_multipath_spikes_are_rejected():
    sp = SounderParams(spike_prob=0.2, spike_range=10.0, seed=4)
    readings, off, _ = fly(sp, ExtractorParams())
    _, on, ext = fly(sp, ExtractorParams(**GATE))
    h_off = np.array([o.h for o in off])
    assert np.max(np.abs(h_off - 10.0)) > 5.0            # spikes reach the paper extractor
    # ours, once the gate has a basis (five stored points near a hit; the first
    # pings are accepted unjudged): only spikes inside the gate pass ...
    on = on[START:]
    lock = np.array([o.bottom_lock for o in on])
    h_on = np.array([o.h for o in on])[lock]
    gate = 3.0 * 0.5 + 1.0                              # k sigma + margin (defaults)
    assert np.max(np.abs(h_on - 10.0)) <= gate + 1e-9
    assert ext.rejected_outliers > 150
    # ... and the bottom is lost only on the rare pings with all three beams spiked
    assert np.mean(~lock) < 0.02
    z_d = np.array([o.z_d for o in on])
    assert np.max(np.abs(z_d - Z)) < gate + 0.5


def test_everything_at_once_stays_finite_and_safe():
    sp = SounderParams(noise_std=0.5, dropout_prob=0.5, spike_prob=0.1, seed=5)
    _, outs, _ = fly(sp, ExtractorParams(**GATE, preview=1), pings=600)
    z_d = np.array([o.z_d for o in outs[START:]])
    assert np.isfinite(z_d).all()
    assert np.max(z_d) < DEPTH - 7.0                    # never commanded within 7 m of the seabed


# ----------------------------------------------------------------- the outlier rule itself
def _feed(ext, d, z=Z, n=1, start=0):
    """Ping ``n`` times with ranges ``d`` (None = invalid)."""
    out = None
    for k in range(n):
        v = [x is not None for x in d]
        out = ext.update(*(x or 0.0 for x in d), *v, z, 0.0, U, dt=DT if (start + k) else 0.0)
    return out


def test_gate_off_is_the_unchanged_extractor():
    rng = np.random.default_rng(7)
    a, b = TerrainExtractor(ExtractorParams()), TerrainExtractor(ExtractorParams(outlier_gate=0.0,
                                                                                  outlier_sigma=9.0))
    for k in range(200):
        d = tuple(float(x) for x in flat_ranges() + rng.normal(0, 3.0, 3))
        v = tuple(bool(x) for x in rng.random(3) > 0.3)
        assert a.update(*d, *v, Z, 0.0, U, dt=DT) == b.update(*d, *v, Z, 0.0, U, dt=DT)


def test_single_spike_on_the_vertical_beam_is_rejected_and_memory_keeps_the_altitude():
    ext = TerrainExtractor(ExtractorParams(**GATE))
    _feed(ext, flat_ranges(), n=12)
    d1, d2, d3 = flat_ranges()
    out = _feed(ext, (d1, d2 - 6.0, d3), start=12)      # multipath: 6 m short
    assert ext.rejected_outliers == 1
    assert out.bottom_lock and out.h == pytest.approx(10.0, abs=1e-9)
    assert out.z_d == pytest.approx(Z, abs=1e-9)
    out = _feed(ext, flat_ranges(), start=13)           # next ping clean: accepted
    assert ext.rejected_outliers == 1 and out.feature_case != 0


@pytest.mark.parametrize("shift", [-4.0, 4.0])
@pytest.mark.parametrize("confirm", [1, 2])
def test_a_real_change_is_accepted_after_confirmation(shift, confirm):
    # the whole seabed 4 m higher (closer) or lower (farther) from now on
    p = ExtractorParams(**GATE, outlier_confirm=confirm, outlier_confirm_closer=confirm)
    pings_rejected = confirm
    if True:
        ext = TerrainExtractor(p)
        _feed(ext, flat_ranges(), n=12)
        new = flat_ranges(h=DEPTH - Z + shift)
        rejected = []
        for k in range(4):
            out = _feed(ext, new, start=12 + k)
            rejected.append(ext.rejected_outliers)
        # all three beams are rejected on the first pings, then accepted together,
        # and the stale points are forgotten (no second rejection)
        assert rejected[pings_rejected - 1] == 3 * pings_rejected
        assert rejected[-1] == 3 * pings_rejected
        assert out.h == pytest.approx(10.0 + shift, abs=1e-9)


def test_real_step_ahead_reaches_the_command_one_ping_late():
    """The forward beam sees a 5 m rise; the gate delays it by two pings at most
    (it needs outlier_confirm_closer = 2 agreeing returns), the command still rises."""
    seabed = _step(x_step=-150.0, rise=5.0)
    _, off, _ = fly(SounderParams(), ExtractorParams(preview=1), pings=60, seabed=seabed)
    _, on, ext = fly(SounderParams(), ExtractorParams(preview=1, **GATE), pings=60, seabed=seabed)
    k_off = next(k for k, o in enumerate(off) if o.z_d < Z - 1.0)
    k_on = next(k for k, o in enumerate(on) if o.z_d < Z - 1.0)
    assert k_off <= k_on <= k_off + 2
    assert ext.rejected_outliers >= 1


@pytest.mark.parametrize("method", [0, 1])
def test_no_accepted_return_holds_and_climbs_with_bottom_lock_false(method):
    p = ExtractorParams(**GATE, method=method, fit_bridge=1.0)
    ext = TerrainExtractor(p)
    held = _feed(ext, flat_ranges(), n=12).z_d
    # at 10 m over flat ground the command is the current depth (the estimator keeps fit_margin more)
    assert held == pytest.approx(Z - (p.fit_margin if method else 0.0), abs=1e-9)
    # the estimator bridges the gap from its fit while the youngest point is <= fit_bridge old
    bridged = [_feed(ext, (None, None, None), start=12 + k) for k in range(2 if method else 0)]
    assert all(o.bottom_lock and o.z_d == pytest.approx(held, abs=1e-9) for o in bridged)
    for k in range(1, 4):
        out = _feed(ext, (None, None, None), start=20 + k)
        # D10: held, moved up by lost_climb_rate times the ping period at every ping
        assert not out.bottom_lock and out.h == 0.0
        assert out.z_d == pytest.approx(min(held, Z) - p.lost_climb_rate * DT * k, abs=1e-12)
        assert out.z_d_rate == -p.lost_climb_rate


@pytest.mark.parametrize("kw,name", [
    ({"outlier_gate": -1.0}, "outlier_gate"), ({"outlier_gate": math.nan}, "outlier_gate"),
    ({"outlier_sigma": -0.1}, "outlier_sigma"), ({"outlier_margin": math.inf}, "outlier_margin"),
    ({"outlier_window": 0.0}, "outlier_window"), ({"outlier_slope": -0.2}, "outlier_slope"),
    ({"outlier_confirm": 0}, "outlier_confirm"), ({"outlier_confirm_closer": 0}, "outlier_confirm_closer"),
    ({"stuck_pings": 1}, "stuck_pings"),
    ({"stuck_pings": -2}, "stuck_pings"),
])
def test_bad_outlier_parameters(kw, name):
    with pytest.raises(ParameterError, match=f"parameter {name}="):
        ExtractorParams(**kw)


# ----------------------------------------------------------------- seabeds
def _ramp():
    x = np.linspace(-250.0, 250.0, 51)
    y = np.linspace(-50.0, 50.0, 3)
    depth = np.repeat((DEPTH - 0.04 * (x + 200.0))[:, None], 3, axis=1)   # rises 1 m per 25 m
    return GridSeabed(x, y, depth, name="ramp")


def _step(x_step, rise):
    x = np.linspace(-250.0, 250.0, 501)
    y = np.linspace(-50.0, 50.0, 3)
    prof = DEPTH - rise * (x >= x_step)
    return GridSeabed(x, y, np.repeat(prof[:, None], 3, axis=1), name="step")


# ----------------------------------------------------------------- the gate's memory
def _line_by_definition(S, Z, s_abs, window, slope_max):
    """TrackMemory.line written as a scan over the slots (the first round's code)."""
    from tfcosim_physics.extractor.memory import theil_sen_line
    if not S:
        return None
    centre = min(S, key=lambda sj: abs(sj - s_abs))
    if abs(centre - s_abs) > window:
        return None
    pts = [(sj - s_abs, zj) for sj, zj in zip(S, Z) if abs(sj - centre) <= window]
    if len(pts) > 15:
        pts = sorted(pts, key=lambda q: abs(q[0]))[:15]
    fit = theil_sen_line([x for x, _ in pts], [z for _, z in pts], slope_max)
    if fit is None:
        return None
    lo, hi = min(x for x, _ in pts), max(x for x, _ in pts)
    return fit[0], fit[1], lo if lo > 0.0 else (-hi if hi < 0.0 else 0.0)


def test_track_memory_line_and_envelope_are_the_scalar_rule():
    from tfcosim_physics.extractor.memory import CAPACITY, TrackMemory
    rng = np.random.default_rng(11)
    mem = TrackMemory()
    S, Z = [], []
    for k in range(CAPACITY + 40):                    # wraps around the ring
        s = round(rng.uniform(0.0, 0.5 * k + 5.0), 1)  # rounded: ties and repeats happen
        z = 90.0 - 0.1 * s + rng.normal(0.0, 0.5)
        mem.store(s, z)
        if len(S) < CAPACITY:
            S.append(s), Z.append(z)
        else:
            S[k % CAPACITY], Z[k % CAPACITY] = s, z
        if k % 7 == 0:
            q = round(rng.uniform(-5.0, 0.5 * k + 10.0), 1)
            assert mem.line(q, 10.0, 1.0) == _line_by_definition(S, Z, q, 10.0, 1.0)
            env = [zj + 0.3 * (sj - q) for sj, zj in zip(S, Z) if 0.0 <= sj - q <= 40.0]
            assert mem.envelope(q, 40.0, 0.3) == (min(env) if env else None)
        if k % 50 == 49:                               # a confirmed change forgets contradicting points
            q, zq = S[-1], Z[-1] - 3.0
            mem.forget_near(q, zq, 0.0, 1.0, 1.0, 10.0)
            S = [math.inf if -10.0 <= sj - q <= 10.0 and abs(zj - zq) > 1.0 else sj for sj, zj in zip(S, Z)]
    assert mem.slots()[0] == S and math.inf in S


def test_a_stuck_beams_repeated_hits_never_reach_the_seabed_fit():
    # the forward beam freezes at its first reading while the vehicle pitches: placed
    # with the later poses its hits lie up to a metre off the flat seabed. They are
    # held back while the range repeats and dropped once the beam is found stuck, so
    # the estimator's outputs are those of a run whose forward beam went silent after
    # its first return (bit for bit)
    sb = FlatSeabed(DEPTH)
    params = ExtractorParams(method=1, **GATE)
    pitch = [0.03 * math.sin(0.3 * k) for k in range(60)]

    def run(stuck):
        snd = SounderArray(SounderParams(stuck_beam=1 if stuck else 0), sb)
        ext = TerrainExtractor(params)
        outs = []
        for k, th in enumerate(pitch):
            x = -200.0 + U * DT * k
            r = snd.measure(x, 0.0, Z, th, 0.0)
            v1 = r.valid1 if stuck or k == 0 else False
            outs.append(ext.update(r.d1, r.d2, r.d3, v1, r.valid2, r.valid3, Z, th, U,
                                   dt=DT if k else 0.0, x=x))
        return outs, ext

    stuck, ext = run(True)
    silent, _ = run(False)
    assert ext.rejected_stuck > 0
    assert [(o.z_seabed, o.z_d, o.seabed_slope) for o in stuck] == [(o.z_seabed, o.z_d, o.seabed_slope) for o in silent]
    # what the held-back hits would have done: a frozen 20 m range at 1.7 deg of pitch
    # places its hit 0.5 m above the seabed
    d = 10.0 / math.sin(math.radians(30.0))
    assert DEPTH - (Z + d * math.sin(math.radians(30.0) - max(pitch))) > 0.4
