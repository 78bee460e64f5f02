"""The transfer rules of libcosim and Ecos, measured with tiny probe FMUs
(docs/interoperability.md, "Transfer rules").

System: a clock at the base step (0.02 s) feeds a probe at 0.06 s
(decimation 3); that probe's end-of-step time feeds a fast probe (0.02 s)
and a probe at 0.1 s (decimation 5). Each probe records, at every doStep,
its input, the communication point and the step size.
"""
from pathlib import Path

import numpy as np
import pytest

from tfcosim import engines, ssp
from tfcosim.cosim.master import Master

MOCKS = Path(__file__).parent / "mocks"
DT = 0.02

PROBE = '''"""Probe for engine-rule tests: input, step start and step size at each doStep."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class InteropProbe(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.seen = -1.0
        self.t_step = -1.0
        self.h_step = -1.0
        self.t_end = 0.0
        self.n_steps = 0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("seen", causality=Fmi2Causality.output))
        self.register_variable(Real("t_step", causality=Fmi2Causality.output))
        self.register_variable(Real("h_step", causality=Fmi2Causality.output))
        self.register_variable(Real("t_end", causality=Fmi2Causality.output))
        self.register_variable(Integer("n_steps", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete))

    def do_step(self, current_time, step_size):
        self.seen = self.u
        self.t_step = current_time
        self.h_step = step_size
        self.t_end = current_time + step_size
        self.n_steps += 1
        return True
'''

CLOCK = '''"""Clock for engine-rule tests: its own time at the end of each step."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class InteropClock(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t_out = 0.0
        self.register_variable(Real("t_out", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.t_out = current_time + step_size
        return True
'''

_CONNECTORS = {
    "InteropClock": [("t_out", "output", "Real")],
    "InteropProbe": [("u", "input", "Real"), ("seen", "output", "Real"), ("t_step", "output", "Real"),
                     ("h_step", "output", "Real"), ("t_end", "output", "Real"),
                     ("n_steps", "output", "Integer")],
}
COMPONENTS = [("clock", "InteropClock", 0.02), ("slow3", "InteropProbe", 0.06),
              ("fast", "InteropProbe", 0.02), ("slow5", "InteropProbe", 0.1)]
CONNECTIONS = [("clock", "t_out", "slow3", "u"), ("slow3", "t_end", "fast", "u"),
               ("slow3", "t_end", "slow5", "u")]
RATIO = {"clock": 1, "slow3": 3, "fast": 1, "slow5": 5}


def _ssd(components, connections, base=DT) -> str:
    comps = []
    for name, fmu, step in components:
        conns = "\n".join(f'        <ssd:Connector name="{n}" kind="{k}"><ssc:{t}/></ssd:Connector>'
                          for n, k, t in _CONNECTORS[fmu])
        comps.append(f'''    <ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="resources/{fmu}.fmu">
      <ssd:Connectors>
{conns}
      </ssd:Connectors>
      <ssd:Annotations>
        <ssc:Annotation type="com.opensimulationplatform"><osp:StepSizeHint value="{step}"/></ssc:Annotation>
      </ssd:Annotations>
    </ssd:Component>''')
    links = "\n".join(f'    <ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" '
                      f'endConnector="{d}"/>' for a, b, c, d in connections)
    return f'''<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" name="rules" version="1.0">
  <ssd:System name="rules">
  <ssd:Elements>
{chr(10).join(comps)}
  </ssd:Elements>
  <ssd:Connections>
{links}
  </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{base}"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
'''


@pytest.fixture(scope="module")
def rules_ssp(tmp_path_factory):
    from pythonfmu import FmuBuilder
    d = tmp_path_factory.mktemp("rules")
    src = d / "src"
    src.mkdir()
    (src / "interop_probe.py").write_text(PROBE)
    (src / "interop_clock.py").write_text(CLOCK)
    fmus = {name: FmuBuilder.build_FMU(src / f"{name}.py", dest=d) for name in ("interop_probe", "interop_clock")}
    ssd = d / "rules.ssd"
    ssd.write_text(_ssd(COMPONENTS, CONNECTIONS))
    assert ssp.validate_ssd(ssd) == []
    return ssp.pack_ssp(ssd, {"clock": fmus["interop_clock"], "slow3": fmus["interop_probe"],
                              "fast": fmus["interop_probe"], "slow5": fmus["interop_probe"]},
                        [], d / "rules.ssp")


@pytest.fixture(scope="module")
def rules_desc(rules_ssp, tmp_path_factory):
    return ssp.read_ssp(rules_ssp, extract_dir=tmp_path_factory.mktemp("rules_x"))


STOP = 0.6      # 30 ticks: two full lcm(3, 5) = 15 periods


def _rows(out, comp, var):
    return np.asarray(out.data[f"{comp}.{var}"], float)


needs_libcosim = pytest.mark.skipif(engines.engine_available("libcosim") is not None,
                                    reason=str(engines.engine_available("libcosim")))
needs_ecos = pytest.mark.skipif(engines.engine_available("ecos") is not None,
                                reason=str(engines.engine_available("ecos")))


@needs_libcosim
def test_libcosim_rule(rules_desc, rules_ssp):
    out = engines.run_libcosim(rules_desc, stop=STOP, system="ssp", ssp_path=rules_ssp)
    assert out.status == "ok", out.reason
    assert out.engine_info["rate_issues"] == []
    k = np.arange(len(out.time))
    t = out.time
    # a slow component steps doStep(t_n, r dt) when n % r == 0; the step's
    # outputs are observed (and transferred) when it ends, (n + 1) % r == 0
    for comp in ("slow3", "slow5"):
        r = RATIO[comp]
        ended = (k % r == 0) & (k > 0)
        np.testing.assert_allclose(_rows(out, comp, "t_step")[ended], t[ended] - r * DT, atol=1e-12)
        np.testing.assert_allclose(_rows(out, comp, "h_step")[ended], r * DT, atol=1e-12)
        np.testing.assert_array_equal(_rows(out, comp, "n_steps"), k // r)
    # its input is the value transferred at its start: the clock at t_n
    ended3 = (k % 3 == 0) & (k > 0)
    np.testing.assert_allclose(_rows(out, "slow3", "seen")[ended3], t[ended3] - 3 * DT, atol=1e-12)
    # slow -> fast: visible to the fast probe from the tick after the slow step ends
    fast_seen = _rows(out, "fast", "seen")
    start = t - DT                                 # the fast step recorded at row k began at t_{k-1}
    expect = np.floor(np.round(start / DT, 9) / 3) * 3 * DT
    np.testing.assert_allclose(fast_seen[1:], expect[1:], atol=1e-12)
    # slow3 (r=3) -> slow5 (r=5): transferred only every lcm(3, 5) = 15 ticks
    slow5_seen = _rows(out, "slow5", "seen")
    ended5 = (k % 5 == 0) & (k > 0)
    n_start = k[ended5] - 5
    np.testing.assert_allclose(slow5_seen[ended5], (n_start // 15) * 15 * DT, atol=1e-12)
    assert slow5_seen[10] == 0.0          # not 0.06: the step from t = 0.1 still sees t = 0


@needs_libcosim
def test_master_jacobi_reproduces_libcosim(rules_desc, rules_ssp):
    lc = engines.run_libcosim(rules_desc, stop=STOP, system="ssp", ssp_path=rules_ssp)
    ja = Master(rules_desc, coupling="jacobi").run(STOP)
    assert lc.status == ja.status == "ok"
    assert lc.columns == ja.columns
    for col in ja.columns:
        # bit-equal, including libcosim's time arithmetic (integer nanoseconds;
        # h = t_(n+r) - t_n, which is 0.02 +- 1 ulp)
        np.testing.assert_array_equal(lc.data[col], ja.data[col], err_msg=col)
    h = lc.data["fast.h_step"][1:]
    assert h.min() < 0.02 < h.max()


@needs_ecos
def test_ecos_rule(rules_desc, rules_ssp):
    out = engines.run_ecos(rules_desc, stop=STOP, system="ssp", ssp_path=rules_ssp)
    assert out.status == "ok", out.reason
    assert out.engine_info["rate_issues"] == []
    k = np.arange(len(out.time))
    t = out.time
    for comp in ("slow3", "slow5"):
        r = RATIO[comp]
        # Ecos 0.7.2 reads the step-size hints (multirate) and steps doStep(t_n, r dt) ...
        np.testing.assert_array_equal(_rows(out, comp, "n_steps")[1:], (k[1:] - 1) // r + 1)
        began = (k % r == 1)
        np.testing.assert_allclose(_rows(out, comp, "t_step")[began], t[began] - DT, atol=1e-12)
        np.testing.assert_allclose(_rows(out, comp, "h_step")[began], r * DT, atol=1e-12)
    # ... but its end-of-step outputs are visible one base step after the step began
    assert _rows(out, "slow3", "t_end")[1] == pytest.approx(3 * DT)
    # and every connection is transferred after every tick (no lcm rule)
    slow5_seen = _rows(out, "slow5", "seen")
    assert slow5_seen[6] == pytest.approx(0.12)    # step from t = 0.1 saw slow3's t_end = 0.12


@needs_ecos
def test_emulation_reproduces_ecos(rules_desc, rules_ssp):
    ec = engines.run_ecos(rules_desc, stop=STOP, system="ssp", ssp_path=rules_ssp)
    em = engines.emulate_ecos(rules_desc, stop=STOP)
    assert em.status == "ok", em.reason
    for col in ec.columns:
        np.testing.assert_allclose(ec.data[col], em.data[col], rtol=0, atol=1e-12, err_msg=col)


@pytest.fixture(scope="module")
def faulty_desc(tmp_path_factory):
    from pythonfmu import FmuBuilder
    from tfcosim.ssp import ComponentDesc, SystemDescription
    d = tmp_path_factory.mktemp("faulty")
    fmu = FmuBuilder.build_FMU(MOCKS / "mock_faulty.py", dest=d)
    comps = [ComponentDesc("faulty", fmu.name, "application/x-fmu-sharedlibrary", DT, [])]
    return SystemDescription(name="f", components=comps, connections=[],
                             parameters={("faulty", "fail_at"): 1.0}, base_step=DT, start_time=0.0,
                             stop_time=None, extract_dir=d)


@needs_libcosim
def test_libcosim_reports_a_refused_step(faulty_desc, tmp_path):
    out = engines.run_libcosim(faulty_desc, stop=2.0, out_dir=tmp_path)
    assert out.status == "failed"
    assert "libcosim: step to t=1.02 s failed" in out.reason and "faulty: Step not complete" in out.reason
    assert out.time[-1] == pytest.approx(1.0)          # rows up to the last good step, as our master


@needs_ecos
def test_ecos_does_not_notice_a_refused_step(faulty_desc, tmp_path):
    """A documented limit (docs/interoperability.md): Ecos 0.7.2 ignores
    fmi2Discard and runs on; the FMU's outputs just stop changing."""
    out = engines.run_ecos(faulty_desc, stop=2.0, out_dir=tmp_path)
    assert out.status == "ok" and len(out.time) == 101
    y = out.data["faulty.y"]
    assert np.ptp(y[-50:]) == 0.0 and y[-1] == pytest.approx(0.98)
