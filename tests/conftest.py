"""Session fixtures shared by the test folders."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """The four FMUs and the SSP, built once per session by the same code
    path as ``tfcosim build``. Returns the build folder."""
    from tfcosim.build import build_all
    out = tmp_path_factory.mktemp("build")
    build_all(out, quiet=True)
    return out


@pytest.fixture(scope="session")
def ssp_path(built):
    return built / "terrain_following.ssp"
