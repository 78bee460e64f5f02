"""Session fixtures for the FMU tests: build the four FMUs once into a
temporary folder, extract them once, and open instances through fmpy with a
logger that records every message (see fmu_harness.Fmu)."""
from __future__ import annotations

import pytest
from fmpy import extract, read_model_description

from fmu_harness import Fmu
from tfcosim.build.builder import build_fmus


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory):
    """The four FMUs, built once per session."""
    return build_fmus(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def unzipped(fmu_paths, tmp_path_factory):
    root = tmp_path_factory.mktemp("unzipped")
    out = {}
    for name, path in fmu_paths.items():
        d = extract(str(path), unzipdir=str(root / name))
        out[name] = (d, read_model_description(d))
    return out


@pytest.fixture
def open_fmu(unzipped):
    """Factory ``open_fmu(name, instance_name=..., logging=True) -> Fmu``;
    every instance is terminated and freed at the end of the test."""
    opened = []

    def factory(name, instance_name="instance", logging=True):
        d, md = unzipped[name]
        f = Fmu(d, md, instance_name=instance_name, logging=logging)
        opened.append(f)
        return f

    yield factory
    for f in opened:
        f.close()
