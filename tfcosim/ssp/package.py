"""Where an SSP's files are: an archive (unpacked safely), a folder or a bare ``.ssd``.

:func:`open_package` gives a :class:`Package`: the SSD and its resources in a
directory on disk. An archive is unpacked into a fresh directory (entries
pointing outside the archive are refused; a directory that a previous call
filled is emptied first, any other non-empty one is refused).
"""
from __future__ import annotations

import posixpath
import re
import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import List, Optional

from .model import SSD_NAME, PathLike, SspError

__all__ = ["Package", "safe_members", "EXTRACT_MARKER", "fresh_extract_dir", "open_package"]


class Package:
    """Where the SSD and its resources live (a directory on disk)."""

    def __init__(self, root_dir: Path, ssd_file: Path, label: str, kind: str):
        self.root_dir = root_dir
        self.ssd_file = ssd_file
        self.label = label          # for messages: the archive / directory / file given
        self.kind = kind            # "archive", "directory" or "file"

    def label_for(self, rel: str) -> str:
        """How messages name a file of the package."""
        if self.kind == "archive":
            return f"{self.label}!{rel}"
        return str(self.path(rel))

    def path(self, rel: str) -> Path:
        return self.root_dir.joinpath(*rel.split("/"))

    def exists(self, rel: str) -> bool:
        return self.path(rel).is_file()

    def read(self, rel: str, what: str) -> bytes:
        if not self.exists(rel):
            raise SspError(f"{what}: {rel!r} not found in {self.kind} {self.label}")
        return self.path(rel).read_bytes()

    def resource_files(self) -> List[str]:
        base = self.root_dir
        out = []
        for p in sorted(base.rglob("*.ssv")):
            out.append(p.relative_to(base).as_posix())
        return out


def safe_members(zf: zipfile.ZipFile, label: str) -> List[zipfile.ZipInfo]:
    members = []
    for info in zf.infolist():
        name = info.filename
        norm = posixpath.normpath(name)
        if name.startswith("/") or re.match(r"^[A-Za-z]:", name) or norm == ".." \
                or norm.startswith("../") or "\\" in name:
            raise SspError(f"{label}: archive entry {name!r} points outside the archive")
        members.append(info)
    return members


EXTRACT_MARKER = ".tfcosim-ssp-extract"


def fresh_extract_dir(extract_dir: Optional[PathLike]) -> Path:
    """An empty directory to unpack into. A directory that a previous call
    filled (it holds the marker file) is emptied; any other non-empty
    directory is refused rather than mixed with stale files."""
    if extract_dir is None:
        out = Path(tempfile.mkdtemp(prefix="tfcosim_ssp_"))
    else:
        out = Path(extract_dir)
        if out.exists():
            if not out.is_dir():
                raise SspError(f"{out}: extract_dir is not a directory")
            if any(out.iterdir()):
                if not (out / EXTRACT_MARKER).is_file():
                    raise SspError(f"{out}: extract_dir is not empty (and was not "
                                   "made by read_ssp)")
                shutil.rmtree(out)
        out.mkdir(parents=True, exist_ok=True)
    (out / EXTRACT_MARKER).write_text("unpacked by tfcosim.ssp.read_ssp\n")
    return out


def open_package(path: PathLike, extract_dir: Optional[PathLike]) -> Package:
    src = Path(path)
    if src.is_dir():
        ssd = src / SSD_NAME
        if not ssd.is_file():
            raise SspError(f"{src}: directory has no {SSD_NAME}")
        return Package(src, ssd, str(src), "directory")
    if not src.exists():
        raise SspError(f"{src}: no such file or directory")
    if src.suffix.lower() == ".ssd":
        return Package(src.parent, src, str(src.parent), "directory")
    try:
        zf = zipfile.ZipFile(src)
    except zipfile.BadZipFile:
        raise SspError(f"{src}: not an SSP archive (not a zip file)") from None
    except OSError as exc:
        raise SspError(f"{src}: cannot read archive ({exc.strerror or exc})") from None
    with zf:
        members = safe_members(zf, str(src))
        if SSD_NAME not in {m.filename for m in members}:
            raise SspError(f"{src}: archive has no {SSD_NAME} at its root")
        out = fresh_extract_dir(extract_dir)
        try:
            for m in members:
                if m.is_dir():
                    continue
                target = out.joinpath(*m.filename.split("/"))
                target.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(m) as fin, open(target, "wb") as fout:
                    shutil.copyfileobj(fin, fout)
        except (zipfile.BadZipFile, OSError, EOFError) as exc:
            raise SspError(f"{src}: cannot extract archive ({exc})") from None
    return Package(out, out / SSD_NAME, str(src), "archive")

