"""Packing SSP archives: the committed sources plus built FMUs into a reproducible ``.ssp``.

:func:`pack_ssp` validates the SSD and the SSVs, checks that every
component has an FMU and every binding source is packed, and writes the
archive with :func:`tfcosim.util.archive.write_zip` (same inputs, same bytes);
:func:`build_ssp` packs the committed sources (:data:`~tfcosim.ssp.model.SOURCE_DIR`)
with a folder of FMUs, which is what ``tfcosim build`` does.
"""
from __future__ import annotations

import posixpath
from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Tuple
from urllib.parse import unquote

from tfcosim.util.archive import write_zip

from .model import SOURCE_DIR, SOURCE_SSD, SSD_NAME, SSD_NS, SSV_NS, PathLike, SspError
from .schema import load_checked
from .xmltools import local_name, located, qname, read_source, resource_path

__all__ = ["pack_ssp", "source_files", "build_ssp"]

#: zlib level of the SSP's entries
_COMPRESSLEVEL = 9


def pack_ssp(ssd_path: PathLike, fmu_paths: Mapping[str, PathLike],
             ssv_paths: Iterable[PathLike] = (), out_path: PathLike = "system.ssp") -> Path:
    """Write an SSP archive: ``SystemStructure.ssd`` at the root, each FMU at
    its component's ``source`` (``fmu_paths`` keyed by component name or by
    the source file name), each SSV as ``resources/<file name>``.

    The archive is byte-for-byte reproducible (fixed timestamps and modes,
    sorted entries) and replaces ``out_path`` atomically. The SSD and SSVs
    are validated first; every component needs an FMU and every parameter
    binding source must be among the SSVs.
    """
    ssd_data, ssd_label = read_source(Path(ssd_path))
    root = load_checked(ssd_data, ssd_label, SSD_NS, "SystemStructureDescription").getroot()
    entries: Dict[str, bytes] = {SSD_NAME: ssd_data}
    sources: Dict[str, str] = {}
    for el in root.iter(qname(SSD_NS, "Component")):
        name = el.get("name")
        sources[name] = resource_path(el.get("source"), f"{ssd_label}: component {name!r}")
    remaining = dict(fmu_paths)
    for name, rel in sources.items():
        key = name if name in remaining else posixpath.basename(rel)
        if key not in remaining:
            raise SspError(f"{ssd_label}: no FMU given for component {name!r} (source {rel!r})")
        entries[rel] = read_source(Path(remaining.pop(key)))[0]
    if remaining:
        raise SspError(f"{ssd_label}: FMU given for unknown component(s) "
                       f"{', '.join(sorted(map(str, remaining)))}")
    for ssv in ssv_paths:
        ssv = Path(ssv)
        rel = f"resources/{ssv.name}"
        if rel in entries:
            raise SspError(f"{ssv}: a second file would be stored as {rel!r}")
        data = read_source(ssv)[0]
        load_checked(data, str(ssv), SSV_NS, "ParameterSet")
        entries[rel] = data
    for el in root.iter(qname(SSD_NS, "ParameterBinding"), qname(SSD_NS, "ParameterMapping")):
        if el.get("source"):
            rel = resource_path(el.get("source"), f"{located(ssd_label, el)}: binding")
            if rel not in entries:
                raise SspError(f"{located(ssd_label, el)}: {local_name(el)} source "
                               f"{el.get('source')!r} is not among the files packed")

    # the FMUs are zips already: stored, so unpacking the SSP does not inflate them again
    return write_zip(Path(out_path), entries, compresslevel=_COMPRESSLEVEL,
                     stored=lambda name: name.lower().endswith(".fmu"))


def source_files(source_dir: PathLike = SOURCE_DIR) -> Tuple[Path, List[Path]]:
    """The committed SSD and all SSV files (``ssp/parameters/*.ssv``), sorted."""
    base = Path(source_dir)
    ssd = base / SOURCE_SSD
    if not ssd.is_file():
        raise SspError(f"{ssd}: SSD source not found")
    return ssd, sorted((base / "parameters").glob("*.ssv"))


def build_ssp(fmu_dir: PathLike, out_path: PathLike,
              source_dir: PathLike = SOURCE_DIR) -> Path:
    """Pack the committed sources with ``fmu_dir/<source file name>`` as FMUs."""
    ssd, ssvs = source_files(source_dir)
    root = load_checked(ssd.read_bytes(), str(ssd), SSD_NS, "SystemStructureDescription").getroot()
    fmus = {}
    for el in root.iter(qname(SSD_NS, "Component")):
        fmus[el.get("name")] = Path(fmu_dir) / posixpath.basename(unquote(el.get("source")))
    return pack_ssp(ssd, fmus, ssvs, out_path)

