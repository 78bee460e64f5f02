"""Helpers shared by the test folders (imported by name: pytest puts this
folder on the import path for the conftest beside it)."""
from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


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
