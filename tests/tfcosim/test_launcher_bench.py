"""The micro-benchmark of our FMU's raw calls (benchmarks/micro.py,
``ours_raw_calls``): two instances side by side, one whose launcher answers
get/set in C, one with every call in Python; after the same calls both hold
the same state (the function raises otherwise). No timing is asserted."""
import pytest

from tfcosim_benchmarks.micro import ours_raw_calls
from tfcosim.build import launcher

pytestmark = pytest.mark.skipif(launcher.unavailable() is not None,
                                reason=f"FMU launcher cannot be built here: {launcher.unavailable()}")

OPS = ["fmi2GetReal_10", "fmi2SetReal_3", "tick_set_step_get"]


def test_shared_and_python_instances_are_timed_side_by_side():
    res = ours_raw_calls(n=200, repeats=1)
    for key in ("shared", "python"):
        assert sorted(res[key]) == sorted(OPS)
        assert all(v > 0 for v in res[key].values())
    for op in OPS:
        assert res["ratio_shared_to_python"][op] == res["shared"][op] / res["python"][op]
    assert res["calls_per_sample"] == {"get_set": 200, "ticks": 10}

