"""Session fixtures shared by the test folders."""
from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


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


def pack_sources(tmp: Path) -> Path:
    """The committed SSP sources (``ssp/``) packed with dummy FMU files (the
    reader only checks that they are there): enough for the in-process
    reference loop, no build needed."""
    from tfcosim import ssp
    fmus = {}
    for comp, model in (("vehicle", "AuvDynamics"), ("sounders", "SounderArray"),
                        ("extractor", "TerrainExtractor"), ("controller", "BacksteppingController")):
        p = tmp / f"{model}.fmu"
        p.write_bytes(b"dummy FMU " + model.encode())
        fmus[comp] = p
    ssv = sorted((REPO / "ssp" / "parameters").glob("*.ssv"))
    return ssp.pack_ssp(REPO / "ssp" / "terrain_following.ssd", fmus, ssv, tmp / "tf.ssp")


@pytest.fixture(scope="session")
def sources_archive(tmp_path_factory):
    return pack_sources(tmp_path_factory.mktemp("sources"))
