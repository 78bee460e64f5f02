"""The seabed estimator on seabeds and seeds it was not designed on: the
validation half of ``benchmarks/estimator_cases.py`` (other flank angles,
wavelengths, step heights, a pinnacle, other seeds), CI-sized here, the
100-seed studies as ``slow``. Targets at 2 m/s: no contact; too close at
most 0.75 m (1.0 m at steps, with spikes among real obstacles); stern plane
saturated at most 5 % after settling; with multipath spikes (5 % per ping
and beam, +-10 m) max |error| at most 1.0 m; with 0.5 m range noise and
50 % dropout at 2 and 3 m/s max |error| at most 1.0 m and at most 0.5 m too
close. A target not met is a strict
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


@pytest.mark.parametrize("name", ["spikes_pinnacle", "spikes_step2"])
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
    "pinnacle",
    "step2",
    "step4",
    _xf("sin3x40", "3.54 m too close, stern plane saturated 57 % (a 25 deg, 40 m sinusoid)")])
def test_no_contact_and_never_much_too_close(name):
    (r,) = _runs(name, [0])
    assert not r["collided"]
    assert r["max_error_below_m"] <= CASES[name].limit_close


#: the 100-seed targets (validation seeds 1000-1099) not met: (case, target) -> measured
HUNDRED_MEASURED = {
    ("noise_u3", "error"): "max |err| 2.51 m (seed 1057: a fit slope of 0.19 on a level stretch)",
    ("noise_u3", "too_close"): "0.61 m too close (seed 1044)",
    ("spikes_step2", "too_close"): "1.42 m too close (seed 1064)",
}
HUNDRED = [(n, t) for n in ("noise_u2", "noise_u3", "spikes_t3") for t in ("contact", "error", "saturation")] \
    + [(n, "too_close") for n in ("noise_u2", "noise_u3", "spikes_pinnacle", "spikes_step2")] \
    + [(n, "contact") for n in ("spikes_pinnacle", "spikes_step2")]


@pytest.fixture(scope="module")
def hundred():
    cache = {}

    def rows(name):
        if name not in cache:
            cache[name] = _runs(name, list(VALIDATION_SEEDS))
        return cache[name]
    return rows


@pytest.mark.slow
@pytest.mark.parametrize("name,target", [
    pytest.param(n, t, id=f"{n}-{t}", marks=[pytest.mark.xfail(strict=True, reason="not met: "
                                                               + HUNDRED_MEASURED[(n, t)])]
                 if (n, t) in HUNDRED_MEASURED else []) for n, t in HUNDRED])
def test_hundred_seeds(hundred, name, target):
    """Over the 100 validation seeds, the worst seed: no contact; max |err| <= 1.0 m;
    stern plane saturated <= 5 %; too close <= 0.5 m with noise, <= 1.0 m at a real
    obstacle among spikes. ``pytest -m slow tests/tfcosim/test_estimator_generalises.py``
    (about 10 min on one core), or the distribution with
    ``python -m tfcosim_benchmarks.estimator_cases validation --seeds 100``."""
    rows = hundred(name)
    if target == "contact":
        assert not any(r["collided"] for r in rows)
    elif target == "error":
        assert max(r["max_abs_altitude_error_m"] for r in rows) <= 1.0
    elif target == "saturation":
        assert max(r["sat"] for r in rows) <= 0.05
    else:
        limit = 0.5 if name.startswith("noise") else CASES[name].limit_close
        assert max(r["max_error_below_m"] or 0.0 for r in rows) <= limit
