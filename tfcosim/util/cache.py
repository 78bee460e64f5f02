"""The per-user cache folder and the FMUs unpacked in it.

Each FMU file is unpacked once, in a folder named by a hash of its bytes,
with the bytecode of its Python sources compiled in. Loading an FMU from
there costs no extraction and no compilation, in every run and every Monte
Carlo worker; a rebuilt FMU has other bytes, hence another folder.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Optional

__all__ = ["cache_dir", "UNPACKED_DIR", "fmu_digest", "unpacked_fmu"]

#: folder of :func:`cache_dir` holding the unpacked FMUs (``<stem>-<digest>/``)
UNPACKED_DIR = "unpacked"


def cache_dir() -> Path:
    """Per-user build cache: ``$TFCOSIM_CACHE``, else ``$XDG_CACHE_HOME/tfcosim``,
    else ``~/.cache/tfcosim``."""
    env = os.environ.get("TFCOSIM_CACHE")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tfcosim"


def fmu_digest(data: bytes) -> str:
    """The key of an FMU's unpacked folder: an 80-bit BLAKE2b digest (20 hex
    digits) of the FMU file's bytes (the content, not its name or date;
    BLAKE2b: about 1 ms for one of our FMUs here, SHA-256 1.5 ms)."""
    import hashlib
    return hashlib.blake2b(data, digest_size=10).hexdigest()


def unpacked_fmu(fmu_path: Path, prepare: Optional[Callable[[Path], None]] = None) -> Optional[Path]:
    """The FMU ``fmu_path`` unpacked in the cache (``<cache>/unpacked/<stem>-<digest>/``),
    made at the first call for these bytes; None when the cache cannot be
    written (the caller then unpacks a temporary copy). ``prepare(folder)``
    adds files to a new copy before it gets its final name (the parsed
    model description, :mod:`tfcosim.cosim.fmufacts`).

    Made atomically: the archive is unpacked into a temporary folder beside
    the final one, its Python sources compiled (``compileall``: the
    bytecode persists even where ``PYTHONDONTWRITEBYTECODE`` is set), then
    the folder is renamed; a process that loses the race to a parallel one
    (another run, another dask worker) removes its copy and uses the
    winner's. A folder under its final name is complete, and it is only
    read afterwards: nothing deletes it when an instance is freed.
    """
    import shutil
    import tempfile
    fmu_path = Path(fmu_path)
    try:
        data = fmu_path.read_bytes()
    except OSError:
        return None
    stem = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in fmu_path.stem)[:60] or "fmu"
    root = cache_dir() / UNPACKED_DIR
    final = root / f"{stem}-{fmu_digest(data)}"
    if (final / "modelDescription.xml").is_file():
        _used(final, fmu_path)
        return final
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=root))
    except OSError:
        return None
    try:
        from fmpy import extract
        extract(str(fmu_path), tmp)
        _compile_sources(tmp / "resources", final / "resources")
        if prepare is not None:
            prepare(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)      # mkdtemp made it 0700; an ordinary folder like the builds
        os.rename(tmp, final)
    except Exception:  # noqa: BLE001 - lost the race, disk full, unreadable archive: no cached copy
        shutil.rmtree(tmp, ignore_errors=True)
        return final if (final / "modelDescription.xml").is_file() else None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def _used(unpacked: Path, fmu_path: Path) -> None:
    """Last use of the unpacked folder, and of the cached build the FMU came
    from, is now (their modification times: ``tfcosim cache prune`` removes
    the least recently used entries first)."""
    build = fmu_path.resolve().parent.parent
    for p in (unpacked, build) if build.parent == cache_dir().resolve() else (unpacked,):
        try:
            os.utime(p)
        except OSError:
            pass


def _compile_sources(folder: Path, named: Path) -> None:
    """Bytecode of every ``.py`` file under ``folder`` (this interpreter's
    ``__pycache__`` names and optimisation level), its code objects naming
    the files as they will be found: under ``named``."""
    import compileall
    if folder.is_dir():
        compileall.compile_dir(str(folder), ddir=str(named), quiet=2, workers=1)
