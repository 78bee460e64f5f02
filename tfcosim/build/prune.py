"""The per-user cache's entries, their size and last use, and a size bound
that removes the oldest first (``tfcosim cache list|prune``).

Entries (:func:`entries`): the builds ``build-<key>/``, the unpacked FMUs
``unpacked/<stem>-<digest>/``, the compiled tick loops ``tickloop/<digest>/``
and the key records ``keys/<record>.json``. Last use is the entry's
modification time, which the code that uses an entry refreshes
(:func:`touch`: loading a build's FMU touches the build and the unpacked
folder). :func:`prune` never removes what the current sources use (their
build, its unpacked FMUs, the current tick loop) nor anything used within
:data:`GRACE_S`; it renames an entry out of the way before deleting it, so a
parallel run sees an entry whole or not at all, and two prunes never
delete the same thing twice.
"""
from __future__ import annotations

import os
import re
import shutil
import time
from pathlib import Path
from typing import List, NamedTuple, Optional, Set

from ..util.cache import UNPACKED_DIR, cache_dir, fmu_digest
from ..util.errors import BadInput

__all__ = ["Entry", "entries", "prune", "parse_size", "format_size", "auto_prune", "touch", "DEFAULT_MAX_SIZE",
           "GRACE_S", "ENV_MAX_SIZE"]

#: the bound ``tfcosim cache prune`` and the automatic prune after a new build use (bytes)
DEFAULT_MAX_SIZE = 2 * 1024 ** 3
#: entries used less than this long ago (s) are never removed (a parallel run may be using them)
GRACE_S = 10.0
#: temporary folders (an unpacking in progress, a removal that was cut short) older than this are removed
STALE_TMP_S = 3600.0
#: environment variable with the automatic bound (e.g. ``500M``; ``none``: no automatic prune)
ENV_MAX_SIZE = "TFCOSIM_CACHE_MAX_SIZE"

_UNITS = {"": 1, "B": 1, "K": 1024, "KB": 1024, "M": 1024 ** 2, "MB": 1024 ** 2, "G": 1024 ** 3,
          "GB": 1024 ** 3, "T": 1024 ** 4, "TB": 1024 ** 4}


class CacheError(BadInput):
    """A bad size or an unreadable cache: one line, exit 2."""


class Entry(NamedTuple):
    kind: str           #: build, unpacked, tickloop, keys, temporary
    path: Path
    size: int           #: bytes (the files' sizes)
    last_use: float     #: seconds since the epoch
    in_use: bool        #: used by the current sources (never pruned)

    @property
    def name(self) -> str:
        return self.path.name if self.kind == "build" else f"{self.path.parent.name}/{self.path.name}"


def parse_size(text: str, option: str = "--max-size") -> int:
    """``"2G"``, ``"500M"``, ``"1.5GB"``, ``"800000"`` -> bytes (binary units)."""
    m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*([KMGT]?B?)\s*", str(text), re.I)
    if not m:
        raise CacheError(f"{option} {text!r}: expected a size such as 2G, 500M or 800000 (bytes)")
    return int(float(m.group(1)) * _UNITS[m.group(2).upper()])


def format_size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if abs(n) < 1024 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024.0
    return f"{n:.1f} GB"  # pragma: no cover


def touch(path: Path) -> None:
    """Mark a cache entry used now (its modification time); never an error."""
    try:
        os.utime(path)
    except OSError:
        pass


def _size(path: Path) -> int:
    if path.is_file():
        return path.stat().st_size
    total = 0
    for root, _, files in os.walk(path):
        for f in files:
            try:
                total += os.lstat(os.path.join(root, f)).st_size
            except OSError:
                pass
    return total


def _current(root: Path) -> Set[Path]:
    """What the current sources use: their build, its unpacked FMUs, the tick loop."""
    out: Set[Path] = set()
    try:
        from .cache import build_key
        build = root / f"build-{build_key()}"
        out.add(build)
        for fmu in sorted((build / "fmus").glob("*.fmu")):
            stem = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in fmu.stem)[:60] or "fmu"
            out.add(root / UNPACKED_DIR / f"{stem}-{fmu_digest(fmu.read_bytes())}")
    except OSError:
        pass
    try:
        from ..cosim.tickloop import _digest
        out.add(root / "tickloop" / _digest())
    except Exception:  # noqa: BLE001 - no compiler, no tick loop: nothing to keep
        pass
    return out


def entries(root: Optional[Path] = None) -> List[Entry]:
    """Every entry of the cache, oldest use first."""
    root = Path(root) if root is not None else cache_dir()
    if not root.is_dir():
        return []
    current = _current(root)
    found = []
    for p in root.iterdir():
        if p.is_dir() and p.name.startswith("build-"):
            found.append(("build", p))
        elif p.is_dir() and p.name in (UNPACKED_DIR, "tickloop", "keys"):
            for q in p.iterdir():
                found.append(("temporary" if q.name.startswith(".") else p.name, q))
        elif p.name.startswith(".") and p.name.endswith((".tmp", ".deleting")):
            found.append(("temporary", p))
    out = []
    for kind, p in found:
        try:
            out.append(Entry(kind, p, _size(p), p.stat().st_mtime, p in current))
        except OSError:            # removed meanwhile by a parallel prune
            continue
    return sorted(out, key=lambda e: (e.last_use, str(e.path)))


def prune(max_size: int = DEFAULT_MAX_SIZE, root: Optional[Path] = None, dry_run: bool = False,
          now: Optional[float] = None) -> tuple:
    """Remove the least recently used entries until the cache holds at most
    ``max_size`` bytes; never those in use, nor any used within
    :data:`GRACE_S`; temporary folders older than :data:`STALE_TMP_S` always.
    Returns ``(removed entries, entries kept)``."""
    now = time.time() if now is None else now
    ents = entries(root)
    total = sum(e.size for e in ents)
    removed = []
    for e in ents:                                   # oldest first
        stale_tmp = e.kind == "temporary" and now - e.last_use > STALE_TMP_S
        if not stale_tmp and (total <= max_size or e.kind == "temporary"):
            continue
        if e.in_use or now - e.last_use < GRACE_S or _removal_in_progress(e.path):
            continue
        if dry_run or _remove(e.path):
            removed.append(e)
            total -= e.size
    kept = [e for e in ents if e not in removed]
    return removed, kept


_GRAVE = re.compile(r"^\..+\.(\d+)\.deleting$")


def _removal_in_progress(path: Path) -> bool:
    """An entry another prune renamed out of the way and is deleting right now
    (its process is alive): the rename keeps the entry's old time, so only the
    owner's process tells a removal in progress from one that was cut short."""
    m = _GRAVE.match(path.name)
    if m is None:
        return False
    pid = int(m.group(1))
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:                  # alive, another user's
        return True
    return True


def _remove(path: Path) -> bool:
    """Rename the entry out of the way (atomic: a parallel run finds it whole or
    missing), then delete it. False when a parallel prune or run got there first."""
    grave = path.with_name(f".{path.name}.{os.getpid()}.deleting")
    try:
        os.rename(path, grave)
    except OSError:
        return False
    if grave.is_dir():
        shutil.rmtree(grave, ignore_errors=True)
    else:
        try:
            grave.unlink()
        except OSError:
            pass
    return True


def auto_prune() -> None:
    """After a new build: the bound of ``$TFCOSIM_CACHE_MAX_SIZE`` (default
    :data:`DEFAULT_MAX_SIZE`; ``none`` turns it off). Never an error."""
    text = os.environ.get(ENV_MAX_SIZE, "").strip()
    if text.lower() in ("none", "off"):
        return
    try:
        prune(parse_size(text, ENV_MAX_SIZE) if text else DEFAULT_MAX_SIZE)
    except (OSError, CacheError):
        pass
