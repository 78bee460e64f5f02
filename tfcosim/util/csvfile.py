"""``results.csv``: written whole (:func:`write_csv`) or streamed in chunks
(:class:`CsvStream`), through temporary names in the same folder, so an
interrupted write never leaves a half file behind.

``results.csv`` holds every value with 17 significant digits (``"%.17g"``, the
bytes ``numpy.savetxt(..., fmt="%.17g")`` writes), so a round trip is exact.
:func:`format_rows` writes those bytes without savetxt's per-row Python work:
the cost is turning doubles into digits (about 1 µs per value here), so each
run of equal values in a column -- the outputs of the 2 Hz components are
held for 25 rows of the 50 Hz grid -- is formatted once and repeated, each
block of adjacent held columns is joined once per run of the block, and a
row is one ``%`` formatting call (its changing values and its held blocks).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Dict, List, Mapping, Sequence

import numpy as np

from .csvworker import CsvWorker, can_fork
from .files import FILE_MODE, atomic_write

__all__ = ["format_rows", "write_csv", "read_csv", "CsvStream"]

_FMT = "%.17g"
#: rows formatted at a time by :func:`write_csv`
_CHUNK_ROWS = 8192
#: rows of a block of :class:`CsvStream` (10 s simulated at 50 Hz, two of a run's chunks):
#: the rows still to format when the run ends are at most one block, which the
#: run waits for; per row a block of 500 costs what one of 2048 does (9.7 against
#: 9.9 µs a row of the Table 3 mission), and its tail is a quarter
_STREAM_ROWS = 500
_fmt = _FMT.__mod__


def format_rows(mat: np.ndarray) -> str:
    """The CSV lines of the rows of ``mat`` (2-D), each value ``"%.17g"``, comma
    separated, every line ending in a newline: byte for byte what
    ``numpy.savetxt(f, mat, delimiter=",", fmt="%.17g")`` writes.

    A column's runs of identical values (same bits: ``-0.0`` and ``0.0`` differ)
    are formatted once each; adjacent columns with few runs ("held") form a
    block whose text is joined once per run of the block; each row is then one
    ``%`` call on a row format of ``%.17g`` (a changing value) and ``%s`` (a
    held block) fields.
    """
    mat = np.asarray(mat, dtype=float)
    n, m = mat.shape
    if n == 0 or m == 0:
        return "\n" * n
    bits = np.ascontiguousarray(mat.T).view(np.int64)        # one row per column
    change = np.empty((m, n), bool)                           # value differs from the row before
    change[:, 0] = True
    np.not_equal(bits[:, 1:], bits[:, :-1], out=change[:, 1:])
    held = 2 * np.count_nonzero(change, axis=1) <= n          # few runs: format each run once
    fields: List[list] = []
    spec: List[str] = []
    a = 0
    for b in range(1, m + 1):
        if b < m and held[b] == held[a]:
            continue
        if not held[a]:
            for j in range(a, b):
                fields.append(mat[:, j].tolist())
                spec.append(_FMT)
        else:
            fields.append(_held_block(mat, change, a, b))
            spec.append("%s")
        a = b
    return "".join(map((",".join(spec) + "\n").__mod__, zip(*fields)))


def _held_block(mat: np.ndarray, change: np.ndarray, a: int, b: int) -> list:
    """The text of columns ``a:b`` (comma joined) of every row: each column's
    runs formatted once, the block joined once per run of any of its columns."""
    n = len(mat)
    starts = np.flatnonzero(change[a:b].any(axis=0))         # a new block text
    cols = []
    for j in range(a, b):
        own = np.flatnonzero(change[j])
        text = np.array(list(map(_fmt, mat[own, j].tolist())), dtype=object)
        cols.append(text[np.searchsorted(own, starts, "right") - 1] if len(own) != len(starts) else text)
    block = cols[0] if b - a == 1 else np.array(list(map(",".join, zip(*cols))), dtype=object)
    return np.repeat(block, np.diff(starts, append=n)).tolist()


def write_csv(path: Path, time: np.ndarray, data: Mapping[str, np.ndarray], columns: Sequence[str]) -> None:
    """One row per sample: ``time`` then ``columns``; values with 17
    significant digits so that a CSV round trip is exact (``repr`` of a double)."""
    mat = np.column_stack([np.asarray(time, float)] + [np.asarray(data[c], float) for c in columns]) \
        if len(time) else np.zeros((0, len(columns) + 1))
    header = ",".join(["time", *columns])

    def w(f):
        f.write(header + "\n")
        for a in range(0, len(mat), _CHUNK_ROWS):       # bounded memory for the text
            f.write(format_rows(mat[a:a + _CHUNK_ROWS]))

    atomic_write(path, w)


def read_csv(path: Path) -> Dict[str, np.ndarray]:
    """Read a results.csv back into ``name -> array``."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    mat = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: mat[:, i] for i, name in enumerate(header)}


class CsvStream:
    """``results.csv`` written in chunks while the run goes on.

    Rows go to a temporary file in the destination folder (created on
    construction, so an unwritable folder is found before anything runs);
    :meth:`commit` renames it to ``path``, :meth:`discard` removes it. The
    format is :func:`write_csv`'s: ``time`` then the columns, 17 significant
    digits, one line per row, so a streamed file and a file written in one
    go are byte-identical.

    Rows are collected into blocks of :data:`_STREAM_ROWS` and formatted
    block by block, in a forked child process beside the run where that is
    possible (:mod:`tfcosim.util.csvworker`: Linux, a single-threaded process;
    ``background=False`` never), else here.
    """

    def __init__(self, path: Path, columns: Sequence[str], background: bool = True):
        self.path = Path(path)
        self.columns = list(columns)
        self.rows = 0
        fd, self._tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        header = (",".join(["time", *self.columns]) + "\n").encode()
        self._f = self._worker = None
        self._closed = False
        try:
            if background and can_fork():
                os.write(fd, header)
                self._worker = CsvWorker(fd, self._tmp, len(self.columns) + 1, format_rows)
            else:
                self._f = os.fdopen(fd, "w", newline="")
                self._f.write(header.decode())
        except BaseException:
            if self._worker is None and self._f is None:
                os.close(fd)
            os.unlink(self._tmp)
            raise
        #: rows not formatted yet (a run hands over 250 at a time; a block saves
        #: the per-call work, repeats more values and is one message to the worker)
        self._buf = np.empty((0, len(self.columns) + 1))
        self._n = 0

    def write(self, time: np.ndarray, block: np.ndarray) -> None:
        """Append rows: ``time`` (n,) and ``block`` (n, len(columns)); the
        arrays may be reused after the call."""
        k = len(time)
        if not k:
            return
        if self._n + k > len(self._buf):
            self._flush()
            if k > len(self._buf):
                self._buf = np.empty((max(k, _STREAM_ROWS), len(self.columns) + 1))
        rows = self._buf[self._n:self._n + k]
        rows[:, 0] = time
        rows[:, 1:] = block
        self._n += k
        self.rows += k

    def _flush(self) -> None:
        if self._n:
            if self._worker is not None:
                self._worker.send(self._buf[:self._n])
            else:
                self._f.write(format_rows(self._buf[:self._n]))
            self._n = 0

    @property
    def closed(self) -> bool:
        return self._closed

    def commit(self) -> Path:
        self._flush()
        if self._worker is not None:
            self._worker.finish(self._tmp)
        else:
            self._f.close()
        self._closed = True
        os.chmod(self._tmp, FILE_MODE)
        os.replace(self._tmp, self.path)
        return self.path

    def discard(self) -> None:
        self._closed = True
        try:
            if self._worker is not None:
                self._worker.abort()
            else:
                self._f.close()
        finally:
            try:
                os.unlink(self._tmp)
            except FileNotFoundError:
                pass
