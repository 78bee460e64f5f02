"""The master's observers (tfcosim/cosim/observers.py) with the mock FMUs: hooks
acting at a simulated time, the signal guard driven by them (no wall-clock
sleeps), streaming in chunks equal to holding the whole run, and the order in which monitors are asked."""
from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from tfcosim.cosim.master import CHUNK, Master, live_instances

from mock_systems import _system, mock_fmus  # noqa: F401 - mock_fmus is a fixture


def _at(t_hit, action):
    """A monitor that calls ``action()`` once, in the first chunk reaching simulated time ``t_hit``."""
    done = []

    def hook(time, data, k0, k1):
        if not done and time[k1] >= t_hit:
            done.append(float(time[k1]))
            return action()
        return None
    hook.done = done
    return hook


@pytest.mark.parametrize("signame, who", [("SIGINT", "the user"), ("SIGTERM", "SIGTERM")])
def test_signal_at_a_simulated_time_stops_at_the_next_chunk(mock_fmus, signame, who):
    """The hook sends the signal when the chunk ending at 5 s is checked (after
    the non-finite and signal checks of that chunk), so the guard sees it at
    the next check: the chunk ending at 10 s. Rows up to there are complete."""
    dt = 0.02
    sig = getattr(signal, signame)
    hook = _at(5.0, lambda: os.kill(os.getpid(), sig))
    inherited = signal.getsignal(sig)
    if inherited is signal.SIG_IGN:      # a background job ignores SIGINT, and the guard respects that
        signal.signal(sig, signal.default_int_handler)
    before = signal.getsignal(sig)
    try:
        out = Master(_system(mock_fmus, dt)).run(60.0, observers=[hook])
        after = signal.getsignal(sig)
    finally:
        signal.signal(sig, inherited)
    assert hook.done == [pytest.approx(CHUNK * dt)]
    assert out.status == "interrupted" and out.signum == sig
    assert out.reason == f"interrupted by {who} at t=10 s"
    assert out.t_end == pytest.approx(2 * CHUNK * dt)
    assert len(out.time) == 2 * CHUNK + 1
    np.testing.assert_array_equal(out.data["probe.n_steps"], np.arange(2 * CHUNK + 1))
    assert after is before and live_instances() == 0


def test_monitor_and_observers_stop_in_order(mock_fmus):
    """The monitor is asked first; an observer's stop applies when the monitor has none."""
    out = Master(_system(mock_fmus, 0.02)).run(20.0, monitor=lambda *a: None,
                                               observers=[_at(3.0, lambda: (123, "enough", "ok"))])
    assert (out.status, out.reason) == ("ok", "enough")
    assert out.t_end == pytest.approx(123 * 0.02) and len(out.time) == 124
    stop_first = _at(3.0, lambda: (100, "monitor", "stopped"))
    out = Master(_system(mock_fmus, 0.02)).run(20.0, monitor=stop_first,
                                               observers=[_at(3.0, lambda: (50, "observer", "stopped"))])
    assert out.reason == "monitor" and len(out.time) == 101


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_streaming_gives_every_row_once_as_the_whole_run(mock_fmus, coupling):
    """With a sink the master holds one chunk; the rows handed over equal a run
    without one (a stop time that is not a whole number of chunks)."""
    sys_ = _system(mock_fmus, 0.06)
    full = Master(sys_, coupling=coupling).run(13.3)
    got_t, got, cols = [], [], []

    def sink(time, block, columns):
        got_t.append(time.copy())
        got.append(block.copy())
        cols.append(list(columns))
        assert len(time) == len(block) <= CHUNK + 1
    part = Master(sys_, coupling=coupling).run(13.3, sink=sink)
    np.testing.assert_array_equal(np.concatenate(got_t), full.time)     # every row once, in order
    rows = np.concatenate(got)
    assert all(c == cols[0] for c in cols) and sorted(cols[0]) == sorted(full.columns)
    for j, col in enumerate(cols[0]):
        np.testing.assert_array_equal(rows[:, j], full.data[col], err_msg=col)
    assert part.status == full.status == "ok" and part.t_end == full.t_end
    assert len(part.time) < len(full.time)            # only the last window is kept
