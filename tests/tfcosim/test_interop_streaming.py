"""Every engine streams its rows to the run's sink in chunks and keeps the
rows it has when interrupted (tfcosim.engines.base): the recorder on its own
(bounded memory, every row once, the monitor's stop), and each available
engine through ``run_mission`` with a SIGTERM raised at a simulated time."""
from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from tfcosim import engines
from tfcosim.engines.base import CHUNK
from tfcosim.engines.recorder import RateCheck, Recorder, observed_rate_issues
from tfcosim.cosim.master import RunOutcome


class _Sink:
    def __init__(self):
        self.times, self.blocks = [], []

    def __call__(self, time, block, columns):
        self.times.append(np.array(time))
        self.blocks.append(np.array(block))


def _fill(n_ticks, sink=None, monitor=None, stop_at=None):
    rec = Recorder(["a.x", "a.y"], n_ticks, 0.02, 0.0, monitor, sink)
    hit = None
    for k in range(n_ticks + 1):
        rec.row(k)[:] = (k, -k)
        hit = rec.tick(k)
        if hit is not None or k == stop_at:
            break
    rec.flush()
    return rec, hit


def test_recorder_with_a_sink_holds_one_chunk_and_delivers_every_row_once():
    sink = _Sink()
    rec, hit = _fill(10 * CHUNK + 7, sink)
    assert hit is None and rec.buf.shape[0] == CHUNK + 1        # bounded, whatever the stop time
    rows = np.concatenate(sink.blocks)
    np.testing.assert_array_equal(rows[:, 0], np.arange(10 * CHUNK + 8))   # in order, none twice
    np.testing.assert_allclose(np.concatenate(sink.times), np.arange(10 * CHUNK + 8) * 0.02)
    out = rec.outcome("ok", "", 0.0)
    assert out.t_end == pytest.approx((10 * CHUNK + 7) * 0.02) and out.data["a.x"][-1] == 10 * CHUNK + 7


def test_recorder_stops_where_the_monitor_says_with_window_relative_rows():
    seen = []

    def monitor(time, data, k0, k1):
        seen.append((float(time[0]), k0, k1))
        hits = np.flatnonzero(data["a.x"][k0:k1 + 1] >= 600)
        return (k0 + int(hits[0]), "reached 600", "ok") if hits.size else None

    sink = _Sink()
    rec, hit = _fill(4 * CHUNK, sink, monitor)
    assert hit == ("ok", "reached 600")
    rows = np.concatenate(sink.blocks)[:, 0]
    assert rows[-1] == 600 and len(rows) == 601                # delivered up to the stop row, not beyond
    assert seen[1] == (CHUNK * 0.02, 0, CHUNK)                 # the second window starts at row CHUNK


def test_recorder_flags_a_non_finite_value_and_keeps_the_rows_before_it():
    sink = _Sink()
    rec = Recorder(["a.x"], 600, 0.02, 0.0, None, sink)
    hit = None
    for k in range(601):
        rec.row(k)[0] = np.nan if k == 300 else k
        hit = rec.tick(k)
        if hit:
            break
    assert hit[0] == "failed" and "non-finite value in a.x at t=6 s" in hit[1]
    assert np.concatenate(sink.blocks)[-1, 0] == 299


def test_recorder_interrupted_mid_chunk_delivers_the_rows_written():
    sink = _Sink()
    rec, _ = _fill(1000, sink, stop_at=CHUNK + 17)      # as if Ctrl-C came after row CHUNK + 17
    assert np.concatenate(sink.blocks)[-1, 0] == CHUNK + 17


def test_extend_equals_row_by_row():
    block = np.column_stack([np.arange(700.0), -np.arange(700.0)])
    a, b = _Sink(), _Sink()
    r1 = Recorder(["a.x", "a.y"], 699, 0.02, 0.0, None, a)
    assert r1.extend(block) is None
    r1.flush()
    _fill(699, b)
    np.testing.assert_array_equal(np.concatenate(a.blocks), np.concatenate(b.blocks))
    assert [len(x) for x in a.blocks] == [len(x) for x in b.blocks]


def test_rate_check_by_chunks_equals_the_whole_run():
    n = 1000
    t = np.arange(n + 1) * 0.02
    slow = np.floor(np.arange(n + 1) / 25.0)            # changes at rows 25, 50, ... (on the grid)
    slow[613] += 0.5                                    # one change off the grid (and back at 614)
    out = RunOutcome(time=t, data={"s.v": slow, "f.v": t.copy()}, columns=["s.v", "f.v"])
    whole = observed_rate_issues(out, {"s": 25, "f": 1})
    assert len(whole) == 1 and whole[0].startswith("s: outputs changed at 2 of")
    assert "first at t=12.26 s" in whole[0]
    chk = RateCheck(out.columns, {"s": 25, "f": 1})
    mat = np.column_stack([slow, t])
    for a in range(0, n + 1, 137):                      # chunks that do not line up with the grid
        chk.feed(t[a:a + 137], mat[a:a + 137], a)
    assert chk.issues() == whole


ENGINES = ["fmpy", "reference", "libcosim", "ecos"]


@pytest.mark.parametrize("engine", ENGINES)
def test_sigterm_during_the_run_keeps_partial_results(engine, ssp_path, tmp_path):
    why = engines.engine_available(engine)
    if why:
        pytest.skip(why)
    from tfcosim.util.csvfile import read_csv
    from tfcosim.mission.run import RunConfig, run_mission
    fired = []

    def at(t):                     # a SIGTERM once 10 s are simulated (the run's own handler raises it)
        if t >= 10.0 and not fired:
            fired.append(t)
            os.kill(os.getpid(), signal.SIGTERM)

    cfg = RunConfig(ssp=ssp_path, engine=engine, stop_time=40.0, plots=False, progress=False, on_progress=at)
    res = run_mission(cfg, tmp_path / engine)
    assert fired
    assert res.outcome.status == "interrupted" and res.summary["status"] == "interrupted"
    assert res.summary["signal"] == signal.SIGTERM
    assert "SIGTERM" in res.outcome.reason
    rows = read_csv(tmp_path / engine / "results.csv")
    t = rows["time"]
    assert 10.0 <= t[-1] < 40.0 and t[-1] == pytest.approx(res.summary["t_end_s"])
    np.testing.assert_allclose(t, np.arange(len(t)) * 0.02, atol=1e-9)    # every row, once, in order
    assert np.isfinite(rows["vehicle.z"]).all()
