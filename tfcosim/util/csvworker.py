"""results.csv formatted in a forked child process while the run goes on.

Turning doubles into 17 significant digits is most of what writing
``results.csv`` costs (:func:`tfcosim.util.csvfile.format_rows`, 15-30 µs per
row of 38 columns: 0.4-0.9 s of CPU for the Table 3 mission). On a machine
with a free processor that work can run beside the simulation: the parent
hands each block of rows to a child process as raw doubles through a pipe
(a copy, no formatting), the child formats them and writes the file. At the
end the parent sends "done", the child closes the file and exits 0, and the
parent renames the file (:class:`tfcosim.util.csvfile.CsvStream`).

The child is made with ``os.fork`` (Linux only; nothing to import, nothing
to start), and only from a process with a single thread: forking a
process whose other threads may hold locks is unsafe. It ignores SIGINT,
SIGTERM and SIGHUP (the parent handles them and ends the child), never
returns into the parent's code and leaves with ``os._exit``. The parent
blocks those signals while it writes a block into the pipe, so a signal
cannot cut a message in half. If the parent dies, the child reads the end
of the pipe without "done", removes the temporary file and exits.

The formatting function is the caller's (:func:`tfcosim.util.csvfile.format_rows`),
so this module depends on nothing of tfcosim. Protocol: each message is an 8-byte little-endian row count ``n`` followed
by ``n * ncols`` doubles (C order); ``n == 0`` means done. The child's exit
status is 0 (file written and closed) or the ``errno`` of a failed write.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Callable, Optional

import numpy as np

__all__ = ["CsvWorker", "can_fork", "close_inherited"]

_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))
_EXIT_PARENT_GONE = 254
_EXIT_FAILED = 255


def can_fork() -> bool:
    """Whether a worker can be forked here: Linux, and this process runs a single thread."""
    return sys.platform.startswith("linux") and hasattr(os, "fork") and threading.active_count() == 1


class CsvWorker:
    """The parent's handle on the child that formats rows into ``fd``.

    ``fd`` (an open file descriptor of the temporary file, the header
    already written to it) is handed over: the parent closes its copy.
    ``tmp_path`` is removed by the child if the parent disappears;
    ``format_rows(mat) -> str`` makes the text of a block of rows.
    """

    def __init__(self, fd: int, tmp_path: str, ncols: int, format_rows: Callable[[np.ndarray], str]):
        self.ncols = ncols
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:                                           # the child: never returns
            code = _EXIT_FAILED
            try:
                close_inherited((r, fd))
                code = _serve(r, fd, tmp_path, ncols, format_rows)
            finally:
                os._exit(code)
        os.close(r)
        os.close(fd)
        self.pid: Optional[int] = pid
        self._pipe = os.fdopen(w, "wb")

    def send(self, rows: np.ndarray) -> None:
        """Hand over ``rows`` (n, ncols) float64; returns once they are in the pipe."""
        data = np.ascontiguousarray(rows, dtype=np.float64)
        mask = _block_signals()
        try:
            self._pipe.write(len(data).to_bytes(8, "little"))
            self._pipe.write(memoryview(data).cast("B"))
            self._pipe.flush()
        except BrokenPipeError:     # the child failed (a full disk): its status says why
            self._raise_for(self._wait(), "")
        finally:
            _restore_signals(mask)

    def finish(self, path: str) -> None:
        """Send "done" and wait for the child: raises OSError if the file could not be written."""
        mask = _block_signals()
        try:
            self._pipe.write((0).to_bytes(8, "little"))
            self._pipe.close()
        except OSError:            # the child is gone: its status says why
            pass
        finally:
            _restore_signals(mask)
        self._raise_for(self._wait(), path)

    @staticmethod
    def _raise_for(code: int, path: str) -> None:
        if code != 0:
            err = code if 0 < code < _EXIT_PARENT_GONE else 5       # EIO when the child did not say
            raise OSError(err, os.strerror(err), path)

    def abort(self) -> None:
        """End the child without completing the file (the caller removes it)."""
        if self.pid is None:
            return
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        try:
            self._pipe.close()
        except OSError:
            pass
        self._wait()

    def _wait(self) -> int:
        if self.pid is None:
            return 0
        while True:
            try:
                _, status = os.waitpid(self.pid, 0)
                break
            except InterruptedError:   # pragma: no cover - retried by Python itself (PEP 475)
                continue
            except ChildProcessError:  # already reaped
                status = 0
                break
        self.pid = None
        return os.waitstatus_to_exitcode(status)


def _block_signals():
    try:
        return signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    except (AttributeError, ValueError, OSError):  # pragma: no cover
        return None


def _restore_signals(mask) -> None:
    if mask is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def close_inherited(keep) -> None:
    """Close every descriptor above stderr but ``keep`` (the parent's pipes and
    sockets must not stay open in the child)."""
    lo = 3
    for k in sorted(keep):
        if k >= lo:
            os.closerange(lo, k)
            lo = k + 1
    os.closerange(lo, os.sysconf("SC_OPEN_MAX") if hasattr(os, "sysconf") else 65536)


def _serve(r: int, fd: int, tmp_path: str, ncols: int, format_rows) -> int:
    """The child's loop; returns its exit status."""
    for sig in _SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_SETMASK, set())
    src = os.fdopen(r, "rb")
    out = os.fdopen(fd, "w", newline="")
    try:
        while True:
            head = src.read(8)
            if len(head) < 8:                                  # the parent is gone
                try:
                    os.unlink(tmp_path)
                except OSError:
                    pass
                return _EXIT_PARENT_GONE
            n = int.from_bytes(head, "little")
            if n == 0:
                out.close()
                return 0
            size = n * ncols * 8
            data = src.read(size)
            if len(data) < size:
                continue                                       # the end comes next
            out.write(format_rows(np.frombuffer(data, dtype=np.float64).reshape(n, ncols)))
    except OSError as e:
        return e.errno if e.errno and 0 < e.errno < _EXIT_PARENT_GONE else _EXIT_FAILED
