"""Recording the rows of an engine that is not our master (libcosim, Ecos,
the reference loop), the way the master records its own:

* one row per base step (row 0 = the values after initialisation);
* every :data:`~tfcosim.engines.base.CHUNK` rows: the non-finite check,
  the run's monitor (contact, goal), the rate check, and then the rows
  are handed to the sink and the buffer starts again, so memory stays
  one chunk whatever the stop time;
* without a sink every row is kept and returned in the outcome.

The monitor sees the current window as the master's does
(``monitor(time, data, k0, k1)`` with window-relative indices; a returned
row is relative to the window too).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..cosim.errors import RunOutcome
from .base import CHUNK

__all__ = ["Recorder", "RateCheck", "observed_rate_issues", "OUTPUT_OFFSET", "finish", "write_info"]

#: row (mod r) at which a component with decimation r > 1 changes its
#: outputs: libcosim at the end of its step, Ecos one base step after its
#: step began (measured, tests/tfcosim/test_interop_rules.py)
OUTPUT_OFFSET = {"libcosim": 0, "ecos": 1}


class RateCheck:
    """Counts, chunk by chunk, the rows at which a component's outputs changed
    and those of them off its step grid (``offset`` modulo its decimation):
    an engine that did not run a component at its step size (e.g. a
    step-size annotation it could not read) shows up here."""

    def __init__(self, columns: Sequence[str], ratios: Mapping[str, int], offset: int = 0):
        self.offset = offset
        self.comps = []            # (name, r, column indices)
        for comp, r in ratios.items():
            idx = np.array([i for i, c in enumerate(columns) if c.split(".", 1)[0] == comp], np.intp)
            if r > 1 and idx.size:
                self.comps.append((comp, int(r), idx))
        self.prev = None           # the last row fed, all columns
        self.changes = {c: 0 for c, _, _ in self.comps}
        self.bad = {c: 0 for c, _, _ in self.comps}
        self.first_bad_t: Dict[str, float] = {}
        self.dt: Optional[float] = None

    def feed(self, time: np.ndarray, block: np.ndarray, first_row: int) -> None:
        """Rows ``first_row ..`` (absolute) with their times."""
        if not len(block):
            return
        if len(time) > 1 and self.dt is None:
            self.dt = float(time[1] - time[0])
        mat = block if self.prev is None else np.vstack([self.prev[None, :], block])
        start = first_row if self.prev is None else first_row - 1
        for comp, r, idx in self.comps:
            sub = mat[:, idx]
            changed = np.flatnonzero(np.any(sub[1:] != sub[:-1], axis=1)) + 1 + start
            if not changed.size:
                continue
            self.changes[comp] += int(changed.size)
            off = changed[(changed % r) != (self.offset % r)]
            if off.size:
                self.bad[comp] += int(off.size)
                if comp not in self.first_bad_t:
                    self.first_bad_t[comp] = float(time[int(off[0]) - first_row])
        self.prev = np.array(block[-1], float)

    def issues(self) -> List[str]:
        out = []
        for comp, r, _ in self.comps:
            if self.bad[comp]:
                dt = self.dt or 0.0
                out.append(f"{comp}: outputs changed at {self.bad[comp]} of {self.changes[comp]} change points off "
                           f"its {r * dt:g} s grid (first at t={self.first_bad_t[comp]:g} s): the engine did not "
                           f"run it at its step size")
        return out


def observed_rate_issues(outcome: RunOutcome, ratios: Mapping[str, int], offset: int = 0) -> List[str]:
    """Components whose recorded outputs (the rows of ``outcome``) changed at
    rows other than ``offset`` modulo their decimation ``r``: the engine did
    not run them at their step size (e.g. a step-size annotation it could
    not read)."""
    if len(outcome.time) < 2:
        return []
    cols = [c for c in outcome.columns if c in outcome.data]
    chk = RateCheck(cols, ratios, offset)
    chk.feed(np.asarray(outcome.time), np.column_stack([outcome.data[c] for c in cols]), 0)
    return chk.issues()


class Recorder:
    """Rows on the base grid, checked and delivered chunk by chunk (module
    docstring). The engine writes row ``k`` into :meth:`row` and then calls
    :meth:`tick`; at the end :meth:`flush` and :meth:`outcome`."""

    def __init__(self, columns: Sequence[str], n_ticks: int, base_step: float, start: float,
                 monitor: Optional[Callable] = None, sink: Optional[Callable] = None,
                 rate_check: Optional[RateCheck] = None):
        self.columns = list(columns)
        self.n_ticks = n_ticks
        n_alloc = (n_ticks if sink is None else min(n_ticks, CHUNK)) + 1
        self.buf = np.empty((n_alloc, len(self.columns)))
        self.dt, self.start, self.monitor, self.sink = base_step, start, monitor, sink
        self.rate_check = rate_check
        self.last = -1           #: last row written (absolute)
        self.k0 = 0              #: first row of the chunk not yet checked
        self.off = 0             #: absolute row of buf[0]
        self.delivered = -1      #: last row handed to the sink (and the rate check)

    def row(self, k: int) -> np.ndarray:
        """The buffer row of absolute row ``k`` (written in place by the engine)."""
        return self.buf[k - self.off]

    def tick(self, k: int) -> Optional[Tuple[str, str]]:
        """Row ``k`` is complete. At a chunk end (or the last row): check,
        deliver; returns ``(status, reason)`` when the run must stop there
        (``self.last`` is then the last row kept), else None."""
        self.last = k
        if k - self.k0 < CHUNK and k != self.n_ticks:
            return None
        hit = self._scan(self.k0, k)
        self.k0 = k
        if hit is not None:
            self.last = hit[0]
        self._deliver()
        if hit is not None:
            return hit[1], hit[2]
        if self.sink is not None:      # the next window starts with the last delivered row
            self.buf[0] = self.buf[k - self.off]
            self.off = k
        return None

    def extend(self, block: np.ndarray) -> Optional[Tuple[str, str]]:
        """Rows ``last+1 .. last+len(block)`` at once (an engine that has its
        rows already, e.g. the reference loop), checked and delivered chunk by
        chunk as if written one by one; returns what :meth:`tick` returns."""
        i = 0
        while i < len(block):
            k = self.last + 1
            end = min(self.k0 + CHUNK, self.n_ticks) if k > 0 else min(CHUNK, self.n_ticks)
            m = min(end - k + 1, len(block) - i)
            if m <= 0:
                raise ValueError(f"{len(block)} rows given for {self.n_ticks + 1} rows in all")
            self.buf[k - self.off:k - self.off + m] = block[i:i + m]
            i += m
            hit = self.tick(k + m - 1)
            if hit is not None:
                return hit
        return None

    def _scan(self, k0: int, k1: int):
        block = self.buf[k0 - self.off:k1 - self.off + 1]
        if not np.isfinite(block).all():
            r, c = np.argwhere(~np.isfinite(block))[0]
            row = k0 + int(r)
            return (max(row - 1, 0), "failed",
                    f"non-finite value in {self.columns[int(c)]} at t={self.start + row * self.dt:g} s")
        if self.monitor is not None:
            time = self.start + np.arange(self.off, k1 + 1) * self.dt
            data = {col: self.buf[:k1 - self.off + 1, i] for i, col in enumerate(self.columns)}
            hit = self.monitor(time, data, k0 - self.off, k1 - self.off)
            if hit is not None:
                row, why, *st = hit
                return (row + self.off, st[0] if st else "stopped", why)
        return None

    def _deliver(self) -> None:
        a, b = self.delivered + 1, self.last
        if b < a:
            return
        time = self.start + np.arange(a, b + 1) * self.dt
        block = self.buf[a - self.off:b - self.off + 1]
        if self.rate_check is not None:
            self.rate_check.feed(time, block, a)
        if self.sink is not None:
            self.sink(time, block, self.columns)
        self.delivered = b

    def flush(self) -> None:
        """Deliver the rows written since the last chunk (after an interrupt
        or a failure: unchecked, as the master does)."""
        if self.last >= 0:
            self._deliver()

    def outcome(self, status: str, reason: str, wall: float, signum: Optional[int] = None) -> RunOutcome:
        """The rows still in the buffer (all rows without a sink)."""
        n = self.last + 1
        if n <= 0:
            return RunOutcome(time=np.zeros(0), data={}, status=status, reason=reason, t_end=self.start,
                              wall_time_s=wall, columns=list(self.columns), signum=signum)
        rows = slice(0, n - self.off)
        time = self.start + np.arange(self.off, n) * self.dt
        data = {col: self.buf[rows, i].copy() for i, col in enumerate(self.columns)}
        return RunOutcome(time=time, data=data, status=status, reason=reason, t_end=float(time[-1]),
                          wall_time_s=wall, columns=list(self.columns), signum=signum)


def finish(out: RunOutcome, info: Dict[str, Any], issues: List[str], out_dir) -> None:
    """Attach ``info`` (with the rate issues, which are also appended to the
    reason) to the outcome and write it to ``out_dir/engine.json``."""
    info["rate_issues"] = issues
    if issues:
        out.reason = "; ".join(([out.reason] if out.reason else []) + issues)
    out.engine_info = info
    write_info(out_dir, info)


def write_info(out_dir, info: Dict[str, Any]) -> None:
    """``out_dir/engine.json`` (nothing without an out_dir)."""
    if out_dir is None:
        return
    from ..util.files import write_json
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "engine.json", info)
