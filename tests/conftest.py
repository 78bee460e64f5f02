"""Session fixtures shared by the test folders."""
from __future__ import annotations

from pathlib import Path

import pytest

from helpers import pack_sources

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """The four FMUs and the SSP, built once per session by the same code
    path as ``tfcosim build``. Returns the build folder."""
    from tfcosim.build.builder import build_all
    out = tmp_path_factory.mktemp("build")
    build_all(out, quiet=True)
    return out


@pytest.fixture(scope="session")
def ssp_path(built):
    return built / "terrain_following.ssp"


@pytest.fixture(scope="session")
def sources_archive(tmp_path_factory):
    return pack_sources(tmp_path_factory.mktemp("sources"))
