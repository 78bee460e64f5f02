"""The output folder of a run and the signals around it: a folder that would
mix or lose results is refused before anything runs, ``--overwrite``
removes only an earlier run's files, and SIGTERM/SIGHUP are handled like
Ctrl-C (raised as :class:`Interrupted`, or held until result files are
complete)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

from .runconfig import RunError

__all__ = ["RUN_FILES", "check_out", "clear_old_results", "remove_if_empty", "Interrupted", "signals",
           "signal_exit_code", "interrupt_reason"]


#: result files a run writes into its folder (removed by ``--overwrite``)
RUN_FILES = ("results.csv", "summary.json", "track.png", "profile.png", "timeseries.png",
             "engine.json", "OspSystemStructure.xml")


def check_out(path: Path, overwrite: bool) -> None:
    """Refuse an output folder that would mix or lose results (nothing is created)."""
    if path.exists() and not path.is_dir():
        raise RunError(f"--out {path}: is a file, not a folder")
    if path.is_dir():
        entries = sorted(p.name for p in path.iterdir())
        if entries and not overwrite:
            raise RunError(f"--out {path}: folder exists and is not empty ({len(entries)} entries, "
                           f"e.g. {entries[0]}); give --overwrite to replace its results, or another folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise RunError(f"--out {path}: folder is not writable")


def clear_old_results(path: Path) -> None:
    """``--overwrite``: remove the files an earlier run wrote (nothing else)."""
    for p in path.iterdir():
        if p.name in RUN_FILES or (p.name.startswith(".") and p.name.endswith(".tmp")
                                  and p.name.split(".")[1] in RUN_FILES[:2]):
            try:
                p.unlink()
            except OSError as e:
                raise RunError(f"--out {path}: cannot remove the old {p.name} ({e.strerror or e})") from None


def remove_if_empty(path: Optional[Path]) -> None:
    if path is not None:
        try:
            path.rmdir()
        except OSError:
            pass


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP outside the simulation loop (SIGINT stays KeyboardInterrupt)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


class signals:
    """Within the block: SIGTERM and SIGHUP raise :class:`Interrupted`
    (like Ctrl-C's KeyboardInterrupt); ``hold=True`` instead holds SIGINT,
    SIGTERM and SIGHUP and raises once the block is complete (result files
    written whole). Main thread only; elsewhere a no-op."""

    def __init__(self, hold: bool = False):
        self.hold = hold

    def __enter__(self):
        import signal
        import threading
        self._got, self._prev = None, {}
        if threading.current_thread() is threading.main_thread():
            names = ("SIGINT", "SIGTERM", "SIGHUP") if self.hold else ("SIGTERM", "SIGHUP")
            for n in names:
                sig = getattr(signal, n, None)
                if sig is not None and signal.getsignal(sig) is not signal.SIG_IGN:
                    self._prev[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        import signal
        if self.hold:
            self._got = self._got or signum
            return
        raise KeyboardInterrupt if signum == signal.SIGINT else Interrupted(signum)

    def __exit__(self, *exc):
        import signal
        for sig, prev in self._prev.items():
            signal.signal(sig, prev)
        if self._got and exc[0] is None:
            raise KeyboardInterrupt if self._got == signal.SIGINT else Interrupted(self._got)
        return False


def signal_exit_code(signum: Optional[int]) -> int:
    """128 + the signal number: 130 SIGINT, 143 SIGTERM, 129 SIGHUP."""
    return 128 + int(signum or 2)


def interrupt_reason(signum: Optional[int], where: str) -> str:
    import signal
    who = "the user" if signum in (None, signal.SIGINT) else signal.Signals(signum).name
    return f"interrupted by {who} {where}"
