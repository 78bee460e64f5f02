"""The micro-benchmark of our FMU's raw calls (benchmarks/micro.py,
``ours_raw_calls``): two instances side by side, one whose launcher answers
get/set in C, one with every call in Python; after the same calls both hold
the same state (the function raises otherwise). A fake clock fixes how long
each sample takes, so the figures it reports are known; no timing of this
machine is asserted."""
import types

import pytest

from tfcosim_benchmarks import micro
from tfcosim.build import launcher

pytestmark = pytest.mark.skipif(launcher.unavailable() is not None,
                                reason=f"FMU launcher cannot be built here: {launcher.unavailable()}")


def test_raw_call_figures_are_the_best_sample_per_call(monkeypatch):
    """``ours_raw_calls``: per operation, the best of the samples of each
    instance divided by the calls in a sample, and their ratio. The fake
    clock makes each sample last the time listed (the samples alternate
    shared, python, shared, python, ...), so each figure is known."""
    # per operation (get, set, tick): shared rep 1, python rep 1, shared rep 2, python rep 2 (s)
    samples = [3.0, 8.0, 2.0, 9.0,  4.0, 4.0, 5.0, 2.0,  1.0, 6.0, 1.5, 5.0]
    clock = types.SimpleNamespace(now=0.0, started=False)

    def perf_counter():
        if clock.started:                           # the end of a sample: it lasted the next listed time
            clock.now += samples.pop(0)
        clock.started = not clock.started
        return clock.now

    monkeypatch.setattr(micro, "time", types.SimpleNamespace(perf_counter=perf_counter))
    n = 200
    res = micro.ours_raw_calls(n=n, repeats=2)
    m = max(n // 20, 10)                            # ticks per sample
    assert samples == [] and res["calls_per_sample"] == {"get_set": n, "ticks": m}
    assert res["shared"] == pytest.approx({"fmi2GetReal_10": 2.0 / n * 1e6, "fmi2SetReal_3": 4.0 / n * 1e6,
                                           "tick_set_step_get": 1.0 / m * 1e6})
    assert res["python"] == pytest.approx({"fmi2GetReal_10": 8.0 / n * 1e6, "fmi2SetReal_3": 2.0 / n * 1e6,
                                           "tick_set_step_get": 5.0 / m * 1e6})
    assert res["ratio_shared_to_python"] == pytest.approx({"fmi2GetReal_10": 0.25, "fmi2SetReal_3": 2.0,
                                                           "tick_set_step_get": 0.2})
