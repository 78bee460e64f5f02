"""Result files: ``results.csv`` and ``summary.json`` written atomically
(temporary name in the same folder, then ``os.replace``), so an interrupted
write never leaves a half file behind."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Dict, Mapping, Sequence

import numpy as np

__all__ = ["write_csv", "read_csv", "write_json", "atomic_write", "CsvStream", "FILE_MODE", "new_run_dir", "make_out_dir"]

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


def write_csv(path: Path, time: np.ndarray, data: Mapping[str, np.ndarray], columns: Sequence[str]) -> None:
    """One row per sample: ``time`` then ``columns``; values with 17
    significant digits so that a CSV round trip is exact (``repr`` of a double)."""
    mat = np.column_stack([np.asarray(time, float)] + [np.asarray(data[c], float) for c in columns]) \
        if len(time) else np.zeros((0, len(columns) + 1))
    header = ",".join(["time", *columns])

    def w(f):
        f.write(header + "\n")
        if len(mat):
            np.savetxt(f, mat, delimiter=",", fmt="%.17g")

    atomic_write(path, w)


def read_csv(path: Path) -> Dict[str, np.ndarray]:
    """Read a results.csv back into ``name -> array``."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    mat = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: mat[:, i] for i, name in enumerate(header)}


def write_json(path: Path, obj) -> None:
    atomic_write(path, lambda f: (json.dump(obj, f, indent=2, sort_keys=True), f.write("\n")))


class CsvStream:
    """``results.csv`` written in chunks while the run goes on.

    Rows go to a temporary file in the destination folder (created on
    construction, so an unwritable folder is found before anything runs);
    :meth:`commit` renames it to ``path``, :meth:`discard` removes it. The
    format is :func:`write_csv`'s: ``time`` then the columns, 17 significant
    digits, one line per row, so a streamed file and a file written in one
    go are byte-identical.
    """

    def __init__(self, path: Path, columns: Sequence[str]):
        self.path = Path(path)
        self.columns = list(columns)
        self.rows = 0
        fd, self._tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        self._f = os.fdopen(fd, "w", newline="")
        self._f.write(",".join(["time", *self.columns]) + "\n")

    def write(self, time: np.ndarray, block: np.ndarray) -> None:
        """Append rows: ``time`` (n,) and ``block`` (n, len(columns))."""
        if len(time):
            np.savetxt(self._f, np.column_stack([np.asarray(time, float), block]), delimiter=",", fmt="%.17g")
            self.rows += len(time)

    @property
    def closed(self) -> bool:
        return self._f.closed

    def commit(self) -> Path:
        self._f.close()
        os.chmod(self._tmp, FILE_MODE)
        os.replace(self._tmp, self.path)
        return self.path

    def discard(self) -> None:
        try:
            self._f.close()
        finally:
            try:
                os.unlink(self._tmp)
            except FileNotFoundError:
                pass
