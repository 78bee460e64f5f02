"""Progress of a long simulation on stderr: a tqdm bar on a terminal; in a
log file (stderr not a terminal) plain lines instead, each ending in a
newline and none rewritten with carriage returns, so a log reads as text
and the run's summary line starts a line of its own.

Both show nothing for the first :data:`DELAY_S` seconds (a short run prints
no progress). A log line names the planned total, which never changes: a run
that ends before its stop time (the goal) says so in its last line."""
from __future__ import annotations

import sys
import time
from typing import Callable, Optional, TextIO

__all__ = ["make_bar", "LogProgress", "DELAY_S", "LOG_INTERVAL_S"]

#: seconds before anything is shown
DELAY_S = 2.0
#: seconds between two lines in a log file
LOG_INTERVAL_S = 10.0


class LogProgress:
    """tqdm's ``update``/``refresh``/``close`` and ``n``/``total``, as lines."""

    def __init__(self, total: int, desc: str, unit: str = "step", stream: Optional[TextIO] = None,
                 clock: Callable[[], float] = time.monotonic, delay: float = DELAY_S,
                 interval: float = LOG_INTERVAL_S):
        self.total, self.n, self.desc, self.unit = int(total), 0, desc, unit
        self._stream, self._clock, self._delay, self._interval = stream, clock, delay, interval
        self._t0 = clock()
        self._last: Optional[float] = None      # time of the last line; None: none written yet
        self.closed = False

    def _write(self, text: str) -> None:
        s = self._stream or sys.stderr
        s.write(text + "\n")
        s.flush()

    def update(self, n: int = 1) -> None:
        self.n += int(n)
        now = self._clock()
        due = (now - self._t0 >= self._delay) if self._last is None else (now - self._last >= self._interval)
        if due and self.n < self.total:
            self._last = now
            pct = 100.0 * self.n / self.total if self.total else 100.0
            self._write(f"{self.desc}: {pct:3.0f}% ({self.n}/{self.total} {self.unit}s, {now - self._t0:.0f} s)")

    def end_early(self) -> None:
        """The run ended before its stop time: the total stays; the last line says so."""

    def refresh(self) -> None:
        """Nothing to redraw in a log."""

    def close(self) -> None:
        """The last line, only when progress was shown (a short run prints nothing)."""
        if self.closed:
            return
        self.closed = True
        if self._last is not None:
            how = (f"ended at {self.n} of the {self.total} planned {self.unit}s" if self.n < self.total
                   else f"{self.n}/{self.total} {self.unit}s")
            self._write(f"{self.desc}: done, {how}, {self._clock() - self._t0:.1f} s")


def make_bar(total: int, desc: str, unit: str = "step", stream: Optional[TextIO] = None):
    """A tqdm bar where ``stream`` (default stderr) is a terminal, else a
    :class:`LogProgress`; None when tqdm is missing on a terminal."""
    s = stream or sys.stderr
    try:
        tty = s.isatty()
    except (AttributeError, ValueError):
        tty = False
    if not tty:
        return LogProgress(total, desc, unit, stream)
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, unit=unit, delay=DELAY_S, leave=False, desc=desc, mininterval=0.5, file=s)
