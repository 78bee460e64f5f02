"""Reproducible zip archives (the FMUs and the SSP), written atomically.

:func:`write_zip` writes sorted entries with the earliest DOS date, Unix
permissions chosen per entry and no other metadata, so the same members give
the same bytes; the file replaces its target atomically
(:func:`tfcosim.util.files.atomic_write`).
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Callable, Mapping, Optional

from tfcosim.util.files import atomic_write

__all__ = ["ZIP_DATE", "write_zip"]

#: the timestamp of every entry: the earliest the zip format can store
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def write_zip(path: Path, members: Mapping[str, bytes], mode: Callable[[str], int] = lambda name: 0o644,
              compresslevel: Optional[int] = None, stored: Callable[[str], bool] = lambda name: False) -> Path:
    """Write ``members`` (arcname -> bytes) as a deflated zip at ``path``.

    ``mode(name)`` gives each entry's permission bits (a regular file on a
    Unix host); ``compresslevel`` is zlib's level (None: zlib's default);
    ``stored(name)``: keep that entry uncompressed (e.g. an FMU, itself a
    deflated zip: deflating it again saves ~1 % and costs its inflation at
    every unpack). Returns ``path``.
    """
    def write(fh):
        with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name in sorted(members):
                info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
                info.compress_type = zipfile.ZIP_STORED if stored(name) else zipfile.ZIP_DEFLATED
                info.create_system = 3   # unix, so the permissions are meaningful
                info.external_attr = (0o100000 | mode(name)) << 16
                zf.writestr(info, members[name], compresslevel=compresslevel)

    atomic_write(Path(path), write, mode="wb")
    return Path(path)
