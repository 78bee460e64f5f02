"""A child process made with ``os.fork`` behind the part of
:class:`subprocess.Popen`'s interface the plot worker's parent uses
(``stdin``, ``stdout``, ``poll``, ``wait``, ``terminate``, ``kill``,
``returncode``).

Why a fork rather than a new interpreter: the run has numpy and tfcosim
imported already, so a forked worker starts with them, while a new
``python -c`` pays the interpreter's start and those imports again (about
0.15 s of processor time, a tenth of what the plots cost). Forking is safe
only in a process with a single thread (:func:`tfcosim.util.csvworker.can_fork`);
elsewhere the worker is a new interpreter. The child keeps only its two
pipes of the parent's descriptors (stdout and stderr go to ``/dev/null``;
the protocol runs on the pipes), never returns into the parent's code and
leaves with ``os._exit``: the parent's ``finally`` blocks, buffers and
``atexit`` handlers are not run twice.
"""
from __future__ import annotations

import os
import subprocess
import time
from typing import BinaryIO, Callable, Optional

__all__ = ["ForkedProcess"]


class ForkedProcess:
    """``target(inp, out)`` run in a forked child: ``inp`` is what the parent
    writes to :attr:`stdin`, ``out`` what it reads from :attr:`stdout` (binary
    files). The child's exit status is the ``SystemExit`` code ``target``
    raised (0 when it returned, 1 on any other exception)."""

    def __init__(self, target: Callable[[BinaryIO, BinaryIO], None]):
        from ..util.csvworker import close_inherited
        r_job, w_job = os.pipe()
        r_ans, w_ans = os.pipe()
        pid = os.fork()
        if pid == 0:                                     # the child: never returns
            code = 1
            try:
                close_inherited((r_job, w_ans))
                null = os.open(os.devnull, os.O_RDWR)
                os.dup2(null, 1)
                os.dup2(null, 2)
                os.close(null)
                target(os.fdopen(r_job, "rb"), os.fdopen(w_ans, "wb"))
                code = 0
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else 0
            finally:
                os._exit(code)
        os.close(r_job)
        os.close(w_ans)
        self.pid = pid
        self.returncode: Optional[int] = None
        self.stdin = os.fdopen(w_job, "wb")
        self.stdout = os.fdopen(r_ans, "rb")

    def poll(self) -> Optional[int]:
        """The exit status if the child has ended (reaped), else None; as
        Popen: a negative number for the signal that ended it."""
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:        # reaped elsewhere
                self.returncode = 0
                return 0
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: Optional[float] = None) -> int:
        """Wait for the child to end; :class:`subprocess.TimeoutExpired` after ``timeout`` s."""
        if timeout is None:
            while self.returncode is None:
                try:
                    _, status = os.waitpid(self.pid, 0)
                    self.returncode = os.waitstatus_to_exitcode(status)
                except ChildProcessError:
                    self.returncode = 0
            return self.returncode
        deadline = time.monotonic() + timeout
        while self.poll() is None:
            if time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(f"forked process {self.pid}", timeout)
            time.sleep(0.002)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass

    def terminate(self) -> None:
        import signal
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        import signal
        self.send_signal(signal.SIGKILL)
