"""What the master reads from an FMU file before it instantiates it, read
once: the parsed model description (fmpy's ``ModelDescription``), the
archive's member names and the pythonfmu module name
(``resources/slavemodule.txt``).

Reading them costs a run about 20-40 ms (four FMUs): the archive was opened
four times per FMU (the description, the pythonfmu check, our-FMU check,
the bundled packages), and fmpy's first ``read_model_description`` imports
its validation module and compiles its regular expressions. Now the file
is read once and opened once, and the facts are kept in the FMU's unpacked
copy in the cache (:func:`tfcosim.util.cache.unpacked_fmu`, named by a
digest of the FMU's bytes) as a pickle named by fmpy's version
(``facts-fmpy<version>.pickle``), written into the copy before it gets its
final name (:func:`keep_in`), so the copy never changes afterwards: a later
run of the same bytes unpickles them (a few ms) instead of parsing. A
pickle that cannot be read is ignored and the FMU parsed.
"""
from __future__ import annotations

import io
import os
import pickle
import zipfile
from pathlib import Path
from typing import FrozenSet, NamedTuple, Optional

from ..util.cache import UNPACKED_DIR, cache_dir, fmu_digest

__all__ = ["FmuFacts", "read_fmu", "keep_in", "facts_path", "SLAVE_MODULE"]

#: pythonfmu's file naming the FMU's Python module
SLAVE_MODULE = "resources/slavemodule.txt"


class FmuFacts(NamedTuple):
    md: object                       #: fmpy ModelDescription
    names: FrozenSet[str]            #: the archive's member names
    slavemodule: Optional[str]       #: the text of resources/slavemodule.txt, None without it


def _name() -> str:
    import fmpy
    return f"facts-fmpy{fmpy.__version__}.pickle"


def facts_path(fmu_path: Path, digest: str) -> Path:
    """Where the facts of an FMU with these bytes are kept: in its unpacked
    copy's folder (:func:`tfcosim.util.cache.unpacked_fmu` names it)."""
    stem = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in Path(fmu_path).stem)[:60] or "fmu"
    return cache_dir() / UNPACKED_DIR / f"{stem}-{digest}" / _name()


def read_fmu(path: Path) -> FmuFacts:
    """The facts of the FMU file ``path`` (raises what reading a bad archive
    or model description raises)."""
    data = Path(path).read_bytes()
    keep = facts_path(path, fmu_digest(data))
    try:
        with open(keep, "rb") as f:
            facts = pickle.load(f)
        if isinstance(facts, FmuFacts):
            return facts
    except Exception:  # noqa: BLE001 - missing, half written by an old version, unreadable: parse
        pass
    return _parse(data)


def _parse(data: bytes) -> FmuFacts:
    from fmpy import read_model_description
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        names = frozenset(z.namelist())
        text = z.read(SLAVE_MODULE).decode("utf-8", "replace") if SLAVE_MODULE in names else None
    md = read_model_description(io.BytesIO(data), validate=False)
    return FmuFacts(md, names, text)


def keep_in(folder: Path, facts: FmuFacts) -> None:
    """Write ``facts`` into ``folder``, a new unpacked copy not yet under its
    final name (``unpacked_fmu``'s ``prepare``); never an error (a full disk:
    the next run parses)."""
    try:
        with open(Path(folder) / _name(), "wb") as f:
            pickle.dump(facts, f, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # noqa: BLE001
        try:
            os.unlink(Path(folder) / _name())
        except OSError:
            pass
