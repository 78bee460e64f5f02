"""The seabed estimator on seabeds and seeds it was not designed on: the
validation half of ``benchmarks/estimator_cases.py`` (other flank angles,
wavelengths, step heights, a pinnacle, other seeds), CI-sized here, the
100-seed studies as ``slow``. Targets at 2 m/s: no contact; too close at
most 0.75 m (1.0 m at steps, with spikes among real obstacles); stern plane
saturated at most 5 % after settling; with multipath spikes (5 % per ping
and beam, +-10 m) max |error| at most 1.0 m. A target not met is a strict
xfail with the measured number (docs/results.md, "Seabeds it was not tuned
on").
"""
from __future__ import annotations

import pytest

from tfcosim_benchmarks.estimator_cases import VALIDATION, VALIDATION_SEEDS, run_case

CASES = {c.name: c for c in VALIDATION}
CI_SEEDS = list(VALIDATION_SEEDS[:4])


def _xf(name, reason):
    return pytest.param(name, marks=pytest.mark.xfail(strict=True, reason="not met: " + reason))


def _runs(name, seeds):
    case = CASES[name]
    return [run_case(case, s) for s in (seeds if case.seeded else (0,))]


@pytest.mark.parametrize("name", ["spikes_t3"])
def test_spikes_on_table3(name):
    rows = _runs(name, CI_SEEDS)
    assert not any(r["collided"] for r in rows)
    assert max(r["max_abs_altitude_error_m"] for r in rows) <= 1.0
    assert max(r["sat"] for r in rows) <= 0.05


@pytest.mark.parametrize("name", [_xf("spikes_pinnacle", "the pinnacle alone is passed 1.19 m too close"),
                                  _xf("spikes_step2", "1.22 m too close over 4 seeds (the step alone 1.09 m)")])
def test_a_real_obstacle_among_spikes_is_climbed(name):
    rows = _runs(name, CI_SEEDS)
    assert not any(r["collided"] for r in rows)
    assert max(r["max_error_below_m"] for r in rows) <= CASES[name].limit_close


@pytest.mark.parametrize("name", ["noise_u2", "noise_u3"])
def test_noise_and_dropout(name):
    rows = _runs(name, CI_SEEDS)
    assert not any(r["collided"] for r in rows)
    assert max(r["max_abs_altitude_error_m"] for r in rows) <= 1.0
    assert max(r["max_error_below_m"] for r in rows) <= 0.5
    assert max(r["sat"] for r in rows) <= 0.05


@pytest.mark.parametrize("name", [
    "ridge10", "ridge20", "sin4x80", "rough0.5_7", "h_d3", "h_d30",
    _xf("pinnacle", "1.19 m too close on its far side"),
    _xf("step2", "1.09 m too close after the step down"),
    _xf("step4", "1.54 m too close"),
    _xf("sin3x40", "1.15 m too close, stern plane saturated 56 % (a 25 deg, 40 m sinusoid)")])
def test_no_contact_and_never_much_too_close(name):
    (r,) = _runs(name, [0])
    assert not r["collided"]
    assert r["max_error_below_m"] <= CASES[name].limit_close


@pytest.mark.slow
@pytest.mark.parametrize("name", ["noise_u2", "noise_u3", "spikes_t3"])
def test_hundred_seeds(name):
    rows = _runs(name, list(VALIDATION_SEEDS))
    assert not any(r["collided"] for r in rows)
    assert max(r["max_abs_altitude_error_m"] for r in rows) <= 1.0
    assert max(r["sat"] for r in rows) <= 0.05
    if name.startswith("noise"):
        assert max(r["max_error_below_m"] for r in rows) <= 0.5
