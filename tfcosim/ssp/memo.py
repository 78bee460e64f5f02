"""Documents the SSP schemas accepted before: a memo in the per-user cache.

Validating an SSD against the SSP schemas first compiles the schema set
(about 4 ms here) and then checks the document; a run of an unchanged SSP
(the cached default build, a study's missions) would repeat both in every
process. :func:`validated_before` answers from a marker file named by a
digest of the document's bytes, the root element asked for, and the identity
of the schemas (their folder and the size and modification time of every
XSD file, so an updated pyssp-standard invalidates it) — so only the very
bytes that validated cleanly before skip the check. :func:`remember_valid`
writes the marker; nothing is written for a document that needed a
repair or had errors. Without a writable cache nothing is remembered.
"""
from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path
from typing import Optional

__all__ = ["MEMO_DIR", "memo_path", "validated_before", "remember_valid"]

#: folder of the per-user cache holding the markers
MEMO_DIR = "ssp-validated"
#: changes whenever what "validated" means changes (part of every key)
MEMO_VERSION = b"1"


@functools.lru_cache(maxsize=None)
def _schema_identity() -> bytes:
    from .schema import SCHEMA_DIRS
    parts = []
    for version, folder in sorted(SCHEMA_DIRS.items()):
        try:
            files = sorted(p for p in Path(folder).glob("*.xsd"))
            parts += [f"{version}:{p.name}:{p.stat().st_size}:{p.stat().st_mtime_ns}" for p in files]
        except OSError:
            parts.append(f"{version}:unreadable")
    return "\n".join([str(d) for d in SCHEMA_DIRS.values()] + parts).encode()


def memo_path(data: bytes, root_ns: str, root_tag: str) -> Optional[Path]:
    """The marker of ``data`` validated as ``root_ns:root_tag`` (None without a cache folder)."""
    from ..util.cache import cache_dir
    h = hashlib.blake2b(digest_size=16)
    for part in (MEMO_VERSION, _schema_identity(), root_ns.encode(), root_tag.encode(), data):
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    try:
        return cache_dir() / MEMO_DIR / h.hexdigest()
    except (OSError, RuntimeError):      # no home folder
        return None


def validated_before(data: bytes, root_ns: str, root_tag: str) -> bool:
    """Whether these bytes validated cleanly against these schemas before."""
    p = memo_path(data, root_ns, root_tag)
    return p is not None and p.is_file()


def remember_valid(data: bytes, root_ns: str, root_tag: str) -> None:
    """Mark these bytes as validated cleanly (silently nothing if the cache is not writable)."""
    p = memo_path(data, root_ns, root_tag)
    if p is None or p.is_file():
        return
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
        tmp.write_bytes(b"")
        os.replace(tmp, p)
    except OSError:
        pass
