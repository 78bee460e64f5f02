"""Decimation and coupling checks with tiny purpose-built FMUs that record
when they are stepped and what input they saw (after libcosim's
multi_fixed_step_algorithm_test)."""
from pathlib import Path

import numpy as np
import pytest

from tfcosim.cosim.master import Master, MasterError, live_instances
from tfcosim.ssp import ComponentDesc, ConnectionDesc, SystemDescription

from mock_systems import MOCKS, _system, mock_fmus  # noqa: F401 - mock_fmus is a fixture


@pytest.mark.parametrize("ratio", [1, 3, 25])
def test_gauss_seidel_samples_inputs_at_the_tick(mock_fmus, ratio):
    dt = 0.02
    out = Master(_system(mock_fmus, ratio * dt)).run(3.0)
    assert out.status == "ok", out.reason
    t = out.time
    seen, t_step, n = out.data["probe.seen"], out.data["probe.t_step"], out.data["probe.n_steps"]
    k = np.arange(len(t))
    # the probe steps once per `ratio` ticks ...
    np.testing.assert_array_equal(n, k // ratio)
    ticked = (k % ratio == 0) & (k > 0)
    # ... over [t - ratio dt, t], and sees the clock exactly at its tick end t
    np.testing.assert_allclose(t_step[ticked], t[ticked] - ratio * dt, atol=1e-12)
    np.testing.assert_allclose(seen[ticked], t[ticked], atol=1e-12)
    # between its ticks the outputs are held (zero-order hold)
    last = np.maximum.accumulate(np.where(ticked, k, 0))
    np.testing.assert_allclose(seen[k > ratio - 1], t[last][k > ratio - 1], atol=1e-12)


@pytest.mark.parametrize("ratio", [1, 3, 25])
def test_jacobi_uses_values_transferred_at_the_previous_tick(mock_fmus, ratio):
    dt = 0.02
    out = Master(_system(mock_fmus, ratio * dt), coupling="jacobi").run(3.0)
    assert out.status == "ok", out.reason
    t = out.time
    seen, t_step = out.data["probe.seen"], out.data["probe.t_step"]
    k = np.arange(len(t))
    ended = (k % ratio == 0) & (k > 0)          # a probe step ends at these rows
    # its step started at t - ratio dt, from the clock value transferred then
    np.testing.assert_allclose(t_step[ended], t[ended] - ratio * dt, atol=1e-12)
    np.testing.assert_allclose(seen[ended], t[ended] - ratio * dt, atol=1e-12)


def test_jacobi_transfers_between_slow_components_at_their_lcm(mock_fmus):
    """libcosim's rule (fixed_step_algorithm.cpp, checked against libcosim in
    test_interop_rules.py): a connection between decimations 3 and 5 is
    transferred only every lcm(3, 5) = 15 ticks."""
    dt = 0.02
    p5 = ComponentDesc("probe5", mock_fmus["mock_probe"].name, "application/x-fmu-sharedlibrary", 5 * dt, [])
    desc = _system(mock_fmus, 3 * dt, extra=[p5])
    desc.connections.append(ConnectionDesc("probe", "seen", "probe5", "u"))
    out = Master(desc, coupling="jacobi").run(1.2)
    assert out.status == "ok", out.reason
    k = np.arange(len(out.time))
    ended = (k % 5 == 0) & (k > 0)
    n_start = k[ended] - 5
    # probe (r=3) outputs, at tick m, the clock value it saw at m - 3; probe5
    # steps from n_start on the value transferred at the last multiple of 15
    m = (n_start // 15) * 15
    expect = np.where(m > 0, (m - 3) * dt, -1.0)      # -1: probe's initial 'seen'
    np.testing.assert_allclose(out.data["probe5.seen"][ended], expect, atol=1e-12)


def test_non_integer_ratio_is_refused(mock_fmus):
    with pytest.raises(MasterError, match=r"probe: step size 0\.03 s is not an integer multiple"):
        Master(_system(mock_fmus, 0.03))


@pytest.mark.parametrize("bad", [0.0, -0.5, float("nan"), float("inf")])
def test_bad_step_size_is_refused(mock_fmus, bad):
    with pytest.raises(MasterError, match="step size"):
        Master(_system(mock_fmus, bad))


@pytest.mark.parametrize("stop", [0.0, -1.0, float("nan"), 0.031])
def test_bad_stop_time_is_refused(mock_fmus, stop):
    with pytest.raises(MasterError, match="stop time"):
        Master(_system(mock_fmus, 0.5)).run(stop)


def test_unknown_connector_and_unknown_parameter(mock_fmus):
    desc = _system(mock_fmus, 0.5)
    desc.connections.append(ConnectionDesc("clock", "nope", "probe", "u"))
    with pytest.raises(MasterError, match="component 'clock' has no variable 'nope'"):
        Master(desc)
    with pytest.raises(MasterError, match="component 'probe' has no variable 'gain'"):
        Master(_system(mock_fmus, 0.5), parameters={("probe", "gain"): 1.0})


def _faulty(mock_fmus, **params):
    fc = ComponentDesc("faulty", mock_fmus["mock_faulty"].name, "application/x-fmu-sharedlibrary", 0.02, [])
    desc = _system(mock_fmus, 0.5, extra=[fc])
    return Master(desc, parameters={("faulty", k): v for k, v in params.items()})


def test_fmu_error_mid_run_stops_cleanly_and_frees_instances(mock_fmus):
    before = live_instances()
    out = _faulty(mock_fmus, fail_at=1.0).run(3.0)
    assert out.status == "failed"
    assert "faulty: fmi2DoStep returned discard at t=1 s" in out.reason  # pythonfmu: do_step False -> discard
    assert out.time[-1] == pytest.approx(1.0)      # rows up to the last good tick are kept
    assert live_instances() == before


def test_nan_output_stops_the_run(mock_fmus):
    out = _faulty(mock_fmus, nan_at=2.0).run(5.0)
    assert out.status == "failed"
    assert "non-finite value in faulty.y at t=2.02" in out.reason
    assert np.isfinite(out.data["faulty.y"]).all()
    assert out.time[-1] == pytest.approx(2.0)


def _bare(fmus, probe_step=None, base=None):
    """clock -> probe without any base step in the description."""
    d = fmus["mock_clock"].parent
    comps = [ComponentDesc("clock", fmus["mock_clock"].name, "application/x-fmu-sharedlibrary", None, []),
             ComponentDesc("probe", fmus["mock_probe"].name, "application/x-fmu-sharedlibrary", probe_step, [])]
    return SystemDescription(name="bare", components=comps,
                             connections=[ConnectionDesc("clock", "t_out", "probe", "u")], parameters={},
                             base_step=base, start_time=0.0, stop_time=None, extract_dir=d)


def test_base_step_sources_in_order(mock_fmus):
    # the mocks state no DefaultExperiment: without any step the master asks for one
    with pytest.raises(MasterError, match=r"no base step: .* give one \(tfcosim simulate --step H\)"):
        Master(_bare(mock_fmus))
    m = Master(_bare(mock_fmus, probe_step=0.1))                 # the only component step
    assert (m.base_step, m.base_step_source) == (0.1, "smallest component step size")
    assert m.comps["clock"].ratio == 1 and m.comps["probe"].ratio == 1
    m = Master(_bare(mock_fmus, probe_step=0.1, base=0.05))      # the description's base step
    assert m.base_step == 0.05 and m.comps["probe"].ratio == 2
    m = Master(_bare(mock_fmus, probe_step=0.1, base=0.05), base_step=0.025)   # given
    assert (m.base_step, m.base_step_source, m.comps["probe"].ratio) == (0.025, "given", 4)


def test_input_table_is_refused_for_a_connected_input(mock_fmus):
    from tfcosim.cosim.master import InputTable
    table = InputTable(time=np.array([0.0, 1.0]), columns={("probe", "u"): [0.0, 1.0]}, source="t.csv")
    with pytest.raises(MasterError, match=r"t\.csv: column probe\.u: input is already connected from clock\.t_out"):
        Master(_system(mock_fmus, 0.5), inputs=table)


def test_input_table_drives_an_unconnected_input(mock_fmus):
    """The probe records its input at each step start: a ramp u = 2 t."""
    from tfcosim.cosim.master import InputTable
    desc = _system(mock_fmus, 0.06)
    desc.connections.clear()
    table = InputTable(time=np.array([0.0, 10.0]), columns={("probe", "u"): [0.0, 20.0]})
    out = Master(desc, inputs=table).run(0.6)
    assert out.status == "ok", out.reason
    k = np.arange(len(out.time))
    ended = (k % 3 == 0) & (k > 0)
    np.testing.assert_allclose(out.data["probe.seen"][ended], 2 * (out.time[ended] - 0.06), atol=1e-12)


def test_type_mismatch_in_a_connection_is_refused(mock_fmus):
    desc = _system(mock_fmus, 0.5)
    desc.connections[:] = [ConnectionDesc("probe", "n_steps", "probe", "u")]
    with pytest.raises(MasterError, match="type mismatch Integer -> Real"):
        Master(desc)
