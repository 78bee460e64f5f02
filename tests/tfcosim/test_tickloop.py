"""The master's gauss-seidel ticks in C (tfcosim/cosim/tickloop.py) give exactly
what its Python loop gives: the same rows bit for bit, the same status,
reason and last row when a call fails, the same input-table values; and
the C loop is left out where it cannot make a call (String values)."""
import types
from pathlib import Path

import numpy as np
import pytest

from tfcosim import ssp
from tfcosim.cosim import tickloop
from tfcosim.cosim.master import InputTable, Master, live_instances
from tfcosim.ssp import ComponentDesc, ConnectionDesc, SystemDescription

MOCKS = Path(__file__).parent / "mocks"

pytestmark = pytest.mark.skipif(tickloop.unavailable() is not None,
                                reason=f"C tick loop unavailable: {tickloop.unavailable()}")


@pytest.fixture(scope="module")
def mock_fmus(tmp_path_factory):
    from pythonfmu import FmuBuilder
    out = tmp_path_factory.mktemp("mock_fmus")
    return {name: FmuBuilder.build_FMU(MOCKS / f"{name}.py", dest=out)
            for name in ("mock_clock", "mock_probe", "mock_faulty")}


def _system(fmus, probe_step, faulty=False):
    d = fmus["mock_clock"].parent
    lib = "application/x-fmu-sharedlibrary"
    comps = [ComponentDesc("clock", fmus["mock_clock"].name, lib, 0.02, []),
             ComponentDesc("probe", fmus["mock_probe"].name, lib, probe_step, [])]
    if faulty:
        comps.append(ComponentDesc("faulty", fmus["mock_faulty"].name, lib, 0.02, []))
    return SystemDescription(name="mock", components=comps,
                             connections=[ConnectionDesc("clock", "t_out", "probe", "u")], parameters={},
                             base_step=0.02, start_time=0.0, stop_time=None, extract_dir=d)


def _both(make, stop, **run):
    """Run the master made by ``make()`` with the C loop and with the Python loop."""
    out = {}
    for loop in ("c", "python"):
        m = make()
        m.tick_loop = loop
        out[loop] = m.run(stop, **run)
        assert m.tick_loop_used == loop
    return out["c"], out["python"]


def _same(a, b):
    assert (a.status, a.reason, a.t_end) == (b.status, b.reason, b.t_end)
    np.testing.assert_array_equal(a.time, b.time)
    assert a.columns == b.columns
    for col in a.columns:
        np.testing.assert_array_equal(a.data[col], b.data[col], err_msg=col)


@pytest.mark.parametrize("ratio", [1, 3, 25])
def test_c_loop_equals_python_loop_on_a_multirate_chain(mock_fmus, ratio):
    c, py = _both(lambda: Master(_system(mock_fmus, ratio * 0.02)), 3.0)
    assert c.status == "ok", c.reason
    _same(c, py)
    # and what the schedule says (independently of either loop): one probe step per `ratio` ticks
    np.testing.assert_array_equal(c.data["probe.n_steps"], np.arange(len(c.time)) // ratio)


@pytest.mark.parametrize("fail_at", [0.02, 1.0, 4.98])   # first tick, mid-chunk, at a chunk boundary (250 ticks)
def test_a_failed_step_stops_both_loops_at_the_same_row_with_the_same_message(mock_fmus, fail_at):
    before = live_instances()
    make = lambda: Master(_system(mock_fmus, 0.5, faulty=True),  # noqa: E731
                          parameters={("faulty", "fail_at"): fail_at})
    c, py = _both(make, 6.0)
    assert c.status == "failed"
    assert "faulty: fmi2DoStep returned discard" in c.reason and "MockFaulty: deliberate failure" in c.reason
    assert c.time[-1] == pytest.approx(fail_at)            # rows up to the last good tick are kept
    _same(c, py)
    assert live_instances() == before


def test_streamed_rows_are_the_same(mock_fmus):
    got = {}
    for loop in ("c", "python"):
        blocks = []
        m = Master(_system(mock_fmus, 0.06))
        m.tick_loop = loop
        m.run(7.0, sink=lambda t, block, cols: blocks.append((t.copy(), block.copy())))
        got[loop] = (np.concatenate([t for t, b in blocks]), np.concatenate([b for t, b in blocks]))
    np.testing.assert_array_equal(got["c"][0], got["python"][0])
    np.testing.assert_array_equal(got["c"][1], got["python"][1])
    assert len(got["c"][0]) == 351


def test_input_table_values_are_the_same(mock_fmus):
    def make():
        desc = _system(mock_fmus, 0.06)
        desc.connections.clear()
        table = InputTable(time=np.array([0.0, 10.0]), columns={("probe", "u"): [0.0, 20.0]})
        return Master(desc, inputs=table)
    c, py = _both(make, 6.0)
    _same(c, py)
    k = np.arange(len(c.time))
    ended = (k % 3 == 0) & (k > 0)        # the probe saw the ramp u = 2 t at its step start
    np.testing.assert_allclose(c.data["probe.seen"][ended], 2 * (c.time[ended] - 0.06), atol=1e-12)


def test_mission_through_the_fmus_is_the_same_in_both_loops(ssp_path, tmp_path):
    desc = ssp.read_ssp(ssp_path, extract_dir=tmp_path / "x")
    c, py = _both(lambda: Master(desc), 30.0)
    assert c.status == "ok", c.reason
    _same(c, py)


def test_environment_variable_keeps_the_python_loop(mock_fmus, monkeypatch):
    monkeypatch.setenv(tickloop.ENV_PYTHON_TICKS, "1")
    assert tickloop.unavailable() == "TFCOSIM_PYTHON_TICKS=1" and tickloop.library() is None
    m = Master(_system(mock_fmus, 0.06))
    assert m.run(1.0).status == "ok" and m.tick_loop_used == "python"


def test_a_call_that_is_not_a_plain_c_call_is_refused():
    """A String get is a Python function (text conversion): the C loop is not built."""
    plan = types.SimpleNamespace(name="s", gathers=(), sets=(), gets=(lambda: 0,), do_step=None)
    with pytest.raises(tickloop.NotCompilable, match="String values"):
        tickloop.CompiledTicks(tickloop.library(), [(plan,)], 0.0, 0.02, (), ())


def test_runs_with_kept_instances_reuse_the_prepared_calls_and_give_the_same_rows(mock_fmus):
    m = Master(_system(mock_fmus, 0.06))
    first = m.run(2.0, keep_instances=True)
    ticks, bound = m._ticks, m._bound
    second = m.run(3.0, keep_instances=True)              # longer: new staging rows, same calls
    assert m._ticks is ticks and m._bound is bound
    m.close()
    assert m._ticks is None and m._bound is None          # freed: nothing kept that points at them
    fresh = Master(_system(mock_fmus, 0.06)).run(3.0)
    _same(second, fresh)
    np.testing.assert_array_equal(first.data["probe.seen"], fresh.data["probe.seen"][:len(first.time)])


def test_a_failed_compilation_gives_the_python_loop_and_is_not_tried_again(monkeypatch, tmp_path):
    monkeypatch.setenv("TFCOSIM_CACHE", str(tmp_path))         # no compiled copy there
    monkeypatch.setattr(tickloop, "_LIBRARY", None)
    tries = []

    def broken(dest):
        tries.append(dest)
        raise RuntimeError("compiling the C tick loop failed (test)")
    monkeypatch.setattr(tickloop, "_compile", broken)
    assert tickloop.library() is None and tickloop.library() is None
    assert len(tries) == 1
