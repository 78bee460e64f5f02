"""Result files written atomically (a temporary name in the same folder, then
``os.replace``: an interrupted write never leaves a half file behind), and
the output folders of runs and studies."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

__all__ = ["write_json", "atomic_write", "FILE_MODE", "new_run_dir", "make_out_dir"]

_UMASK = os.umask(0)
os.umask(_UMASK)
#: permissions of every result file: an ordinary file (0644 with the usual umask 022)
FILE_MODE = 0o666 & ~_UMASK


def new_run_dir(name: str = "") -> Path:
    """A folder name under ``./runs`` that does not exist yet:
    ``runs/[<name>-]<YYYYmmdd-HHMMSS>[-<i>]`` (the default ``--out`` of
    ``tfcosim run``, ``simulate`` and ``study``)."""
    from datetime import datetime
    stem = (f"{name}-" if name else "") + datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path.cwd() / "runs" / stem
    p, i = base, 1
    while p.exists():
        i += 1
        p = base.with_name(f"{stem}-{i}")
    return p


def make_out_dir(path: Path, error=ValueError):
    """Create the output folder ``path`` (and parents). Returns it if this
    call created it (so a failed run can remove it again), else ``None``;
    raises ``error`` with a one-line ``--out`` message when it cannot."""
    existed = path.exists()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise error(f"--out {path}: cannot create the folder ({e.strerror or e})") from None
    if not path.is_dir():
        raise error(f"--out {path}: not a folder")
    return None if existed else path


def atomic_write(path: Path, writer, mode: str = "w") -> None:
    """Call ``writer(file)`` on a temporary file, then rename it to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, newline="" if "b" not in mode else None) as f:
            writer(f)
        os.chmod(tmp, FILE_MODE)     # mkstemp creates 0600; results are ordinary files
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_json(path: Path, obj) -> None:
    atomic_write(path, lambda f: (json.dump(obj, f, indent=2, sort_keys=True), f.write("\n")))
