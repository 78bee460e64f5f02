"""Tiny purpose-built FMUs (tests/tfcosim/mocks/) that record when they are
stepped and what input they saw, and a two-component system of them: shared
by the master's schedule and observer tests."""
from pathlib import Path

import pytest

from tfcosim.ssp import ComponentDesc, ConnectionDesc, SystemDescription

MOCKS = Path(__file__).parent / "mocks"


@pytest.fixture(scope="module")
def mock_fmus(tmp_path_factory):
    from pythonfmu import FmuBuilder
    out = tmp_path_factory.mktemp("mock_fmus")
    return {name: FmuBuilder.build_FMU(MOCKS / f"{name}.py", dest=out)
            for name in ("mock_clock", "mock_probe", "mock_faulty")}


def _system(fmus, probe_step, base=0.02, extra=()):
    d = fmus["mock_clock"].parent
    comps = [ComponentDesc("clock", fmus["mock_clock"].name, "application/x-fmu-sharedlibrary", base, []),
             ComponentDesc("probe", fmus["mock_probe"].name, "application/x-fmu-sharedlibrary", probe_step, [])]
    comps += list(extra)
    conns = [ConnectionDesc("clock", "t_out", "probe", "u")]
    return SystemDescription(name="mock", components=comps, connections=conns, parameters={},
                             base_step=base, start_time=0.0, stop_time=None, extract_dir=d)
