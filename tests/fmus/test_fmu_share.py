"""fmi2GetReal / fmi2SetReal answered by the launcher from the values the Python
slave shares with it (tfcosim/build/data/fmu_launcher_fmi2.c, fmus/_share.py).

Whether a call entered Python is observed by counting the calls of the slave
class's ``get_real`` / ``set_real`` (pythonfmu's runtime looks them up on the
instance for every call it forwards); the values are compared with what the
slave holds in Python and with an instance that does not share
(``TFCOSIM_FMU_NO_SHARE=1``).
"""
from __future__ import annotations

import ctypes
import gc
import math
import sys

import pytest
from fmpy.fmi1 import FMICallException
from pythonfmu.enums import Fmi2Status

from tfcosim.build import launcher
from tfcosim.build.builder import FMU_MODULES

pytestmark = pytest.mark.skipif(launcher.unavailable() is not None,
                                reason=f"FMU launcher cannot be built here: {launcher.unavailable()}")

OUTPUTS = ("x", "y", "z", "theta", "psi", "u", "v", "w", "q", "r")
INPUTS = ("delta_s", "delta_r", "tau_u")


@pytest.fixture
def counted(monkeypatch):
    """``counted(fmu) -> calls``: from now on every get_real/set_real/do_step that
    enters the Python slave of ``fmu`` (its class, its instance name) through
    pythonfmu's runtime, and every ``_shared_step`` the launcher calls directly
    for fmi2DoStep, is appended to ``calls`` as ``(method, slave)``."""
    def install(f):
        mi = f.md.coSimulation.modelIdentifier
        cls = getattr(sys.modules[FMU_MODULES[mi]], mi)
        calls = []
        for name in ("get_real", "set_real", "do_step", "_shared_step"):
            orig = getattr(cls, name)

            def wrapper(self, *args, _orig=orig, _name=name):
                if self.instance_name == f.fmu.instanceName:
                    calls.append((_name, self))
                return _orig(self, *args)
            monkeypatch.setattr(cls, name, wrapper)
        # the live slave handed its bound step to the launcher before the patch: hand the wrapper
        for slave in gc.get_objects():
            if type(slave) is cls and slave.instance_name == f.fmu.instanceName and slave._sh is not None:
                slave._sh.share_step(slave._shared_step)
        return calls
    return install


def _vrs(f, names):
    return [f.vars[n].valueReference for n in names]


def _slave(calls):
    slaves = {id(s): s for _, s in calls}
    assert len(slaves) == 1
    return next(iter(slaves.values()))


def _drive(f, k0, n, h=0.02):
    """n steps with varying commands; the outputs after each step."""
    out = []
    for k in range(k0, k0 + n):
        f.fmu.setReal(_vrs(f, INPUTS), [0.2 * math.sin(0.3 * k), 0.1 * math.cos(0.2 * k), 400.0 + 20 * k])
        f.fmu.doStep(k * h, h)
        out.append(f.fmu.getReal(_vrs(f, OUTPUTS)))
    return out


def test_after_initialisation_get_and_set_stay_in_c_and_match_python(open_fmu, counted):
    f = open_fmu("AuvDynamics")
    calls = counted(f)
    f.init()
    out = _drive(f, 0, 20)
    # no get_real/set_real in Python, and every step called by the launcher directly
    assert [c for c, _ in calls] == ["_shared_step"] * 20
    slave = _slave(calls)
    assert slave._sh is not None and slave._active
    # what Python holds after the last step: the outputs C returned, bit for bit
    assert out[-1] == [slave._v[vr] for vr in _vrs(f, OUTPUTS)]
    # and the inputs the last doStep used are the ones C stored
    assert [slave._v[vr] for vr in _vrs(f, INPUTS)] == [0.2 * math.sin(0.3 * 19), 0.1 * math.cos(0.2 * 19),
                                                       400.0 + 20 * 19]


def test_a_set_in_c_is_seen_by_the_next_step(open_fmu, counted):
    a, b = open_fmu("AuvDynamics", "a"), open_fmu("AuvDynamics", "b")
    calls = counted(a)
    a.init()
    b.init()
    for f, thrust in ((a, 900.0), (b, 0.0)):
        f.fmu.setReal(_vrs(f, ["tau_u"]), [thrust])
        f.step(0.0, 0.5)
    assert not [c for c, _ in calls if c != "_shared_step"]
    assert a.get("u") > b.get("u")                              # the thrust acted in a only
    assert _slave(calls)._v[a.vars["tau_u"].valueReference] == 900.0


def test_the_same_numbers_with_and_without_sharing(open_fmu, counted, monkeypatch):
    shared = open_fmu("AuvDynamics", "shared")
    monkeypatch.setenv("TFCOSIM_FMU_NO_SHARE", "1")
    plain = open_fmu("AuvDynamics", "plain")
    calls = counted(plain)
    shared.init()
    plain.init()
    assert _drive(shared, 0, 30) == _drive(plain, 0, 30)
    # the instance made with TFCOSIM_FMU_NO_SHARE=1 answered every get/set in Python
    assert sum(c == "get_real" for c, _ in calls) == 30 and sum(c == "set_real" for c, _ in calls) == 30
    assert _slave(calls)._sh is None


def test_before_initialisation_ends_python_answers(open_fmu, counted):
    f = open_fmu("AuvDynamics")
    calls = counted(f)
    f.set(z0=42.0)
    assert f.get("z") == 42.0                                  # computed in Python from the parameters
    assert [c for c, _ in calls] == ["set_real", "get_real"]


def test_what_is_not_flagged_goes_to_python_with_its_message(open_fmu, counted):
    f = open_fmu("AuvDynamics")
    calls = counted(f)
    f.init()
    n = len(calls)
    with pytest.raises(FMICallException):
        f.fmu.setReal(_vrs(f, ["z"]), [1.0])                    # an output: not settable
    assert [c for c, _ in calls[n:]] == ["set_real"]
    vr = f.vars["z"].valueReference
    assert f"value reference {vr} is not a settable Real (input or parameter)" in f.error_text()


def test_a_parameter_after_initialisation_is_refused_in_python(open_fmu, counted):
    f = open_fmu("AuvDynamics")
    calls = counted(f)
    f.init()
    with pytest.raises(FMICallException):
        f.fmu.setReal(_vrs(f, ["z0"]), [1.0])
    assert [c for c, _ in calls] == ["set_real"]
    assert "parameter z0 has variability fixed" in f.error_text()


def test_an_out_of_range_reference_goes_to_python_and_python_answers_from_then_on(open_fmu, counted):
    f = open_fmu("AuvDynamics")
    calls = counted(f)
    f.init()
    with pytest.raises(FMICallException):
        f.fmu.getReal([f.vars["z"].valueReference, 9999])
    assert [c for c, _ in calls] == ["get_real"]
    assert "value reference(s) [9999] are not Real variables" in f.error_text()
    # the call returned fmi2Fatal: the launcher no longer answers for this instance
    z = f.get("z")
    assert [c for c, _ in calls] == ["get_real", "get_real"]
    assert z == _slave(calls)._v[f.vars["z"].valueReference]


def test_after_terminate_python_answers_with_the_inputs_set_in_c(open_fmu, counted):
    f = open_fmu("AuvDynamics")
    calls = counted(f)
    f.init()
    f.fmu.setReal(_vrs(f, ["delta_s"]), [0.125])
    f.fmu.terminate()
    assert f.get("delta_s") == 0.125
    assert [c for c, _ in calls] == ["get_real"]


def test_fmu_state_restored_in_step_mode_is_answered_in_c(open_fmu, counted):
    f = open_fmu("AuvDynamics")
    calls = counted(f)
    f.init()
    _drive(f, 0, 5)
    f.fmu.setReal(_vrs(f, ["delta_r"]), [0.0625])             # set in C, saved in the state
    state = f.fmu.getFMUstate()
    first = _drive(f, 5, 10)
    f.fmu.setFMUstate(state)
    assert f.get("delta_r") == 0.0625
    assert _drive(f, 5, 10) == first
    assert not [c for c, _ in calls if c != "_shared_step"]
    f.fmu.freeFMUstate(state)


def _reset_and_init(f, **params):
    f.fmu.reset()
    f.fmu.setupExperiment(startTime=0.0)
    f.fmu.enterInitializationMode()
    f.set(**params)
    f.init()


def test_reset_by_the_launcher_keeps_the_slave_and_gives_a_fresh_instances_numbers(open_fmu, counted):
    f, fresh = open_fmu("AuvDynamics", "reset"), open_fmu("AuvDynamics", "fresh")
    calls = counted(f)
    f.set(z0=30.0, u0=1.5)                                      # not start values: reset drops them
    f.init()
    _drive(f, 0, 10)
    slave = _slave_of(f)
    _reset_and_init(f)
    fresh.init()
    n = len(calls)
    assert _drive(f, 0, 10) == _drive(fresh, 0, 10)            # as a new instance with start values
    assert [c for c, _ in calls[n:]] == ["_shared_step"] * 10  # still answered by the launcher
    assert {id(s) for _, s in calls} == {id(slave)}             # the same slave, reset in place
    assert slave._phase == 2 and slave._active                  # Step Mode again, values shared


def test_reset_through_pythonfmu_shares_the_new_slave(open_fmu, counted):
    """Without the shared reset (a launcher of layout 1) pythonfmu creates a new slave."""
    f = open_fmu("AuvDynamics", "pyreset")
    calls = counted(f)
    f.init()
    first = _drive(f, 0, 10)
    _slave_of(f)._sh.header.reset = None
    _reset_and_init(f)
    n = len(calls)
    assert _drive(f, 0, 10) == first
    assert [c for c, _ in calls[n:]] == ["_shared_step"] * 10
    assert len({id(s) for _, s in calls}) == 2                 # pythonfmu made a new slave


def test_mixed_types_share_only_the_real_inputs(open_fmu, counted):
    """TerrainExtractor: Boolean inputs between the Real ones go through Python."""
    f = open_fmu("TerrainExtractor")
    calls = counted(f)
    f.init()
    real_in = ["d1", "d2", "d3", "z", "theta", "u"]
    f.fmu.setReal(_vrs(f, real_in), [24.0, 12.0, 23.0, 60.0, 0.01, 2.0])
    f.fmu.setBoolean(_vrs(f, ["valid1", "valid2", "valid3"]), [True, True, False])
    f.step(0.0, 0.5)
    slave = _slave(calls)
    assert [c for c, _ in calls] == ["_shared_step"]
    assert [slave._v[vr] for vr in _vrs(f, real_in)] == [24.0, 12.0, 23.0, 60.0, 0.01, 2.0]
    assert [slave._v[vr] for vr in _vrs(f, ["valid1", "valid2", "valid3"])] == [True, True, False]
    assert f.get("h") == slave._v[f.vars["h"].valueReference]


def test_without_the_launcher_the_slave_does_not_share(open_fmu, counted, monkeypatch, tmp_path):
    """A build without a C compiler ships pythonfmu's library as <id>.so: nothing
    to share with, every call in Python, the same numbers."""
    from fmpy import extract, read_model_description
    from fmu_harness import Fmu
    from tfcosim.build.builder import build_fmu
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(launcher, "_warned", True)            # no warning on stderr
    d = extract(str(build_fmu("AuvDynamics", tmp_path)), unzipdir=str(tmp_path / "plain"))
    plain = Fmu(d, read_model_description(d), instance_name="plain")
    try:
        shared = open_fmu("AuvDynamics", "shared")
        calls = counted(plain)
        shared.init()
        plain.init()
        assert _drive(shared, 0, 10) == _drive(plain, 0, 10)
        assert sum(c == "get_real" for c, _ in calls) == 10
        assert _slave(calls)._sh is None
    finally:
        plain.close()


# -- fmi2DoStep called by the launcher directly (the slave's shared step) -----------------

def _status_after(f, fn):
    """fmi2Status of ``fn()`` (fmpy raises on an error status)."""
    try:
        fn()
        return 0
    except FMICallException as e:
        return e.status


def test_a_declined_step_is_refused_by_pythonfmu_with_its_message(open_fmu, counted):
    f = open_fmu("AuvDynamics", "declined")
    calls = counted(f)
    f.init()
    f.fmu.setReal(_vrs(f, ["tau_u"]), [math.nan])             # stored in C; the shared step declines
    assert _status_after(f, lambda: f.fmu.doStep(0.0, 0.02)) == 2   # fmi2Discard
    assert [c for c, _ in calls] == ["_shared_step", "do_step"]
    assert "input tau_u=nan is not finite" in f.error_text()
    # a bad step size: declined as well, refused by do_step with its own message
    f.fmu.setReal(_vrs(f, ["tau_u"]), [100.0])
    assert _status_after(f, lambda: f.fmu.doStep(0.0, -0.02)) == 2
    assert "communication step size -0.02 must be finite and > 0" in f.error_text()
    # and the instance goes on stepping through the launcher afterwards
    n = len(calls)
    f.step(0.0, 0.02)
    assert [c for c, _ in calls[n:]] == ["_shared_step"]


def test_a_component_error_is_refused_once_with_the_components_message(open_fmu, counted, monkeypatch):
    f = open_fmu("AuvDynamics", "component-error")
    calls = counted(f)
    f.init()
    cls = type(_slave_of(f))
    tries = []

    def broken(self, component, t, h, *inputs):
        tries.append(t)
        raise ValueError("broken on purpose")
    monkeypatch.setattr(cls, "_step", broken)
    before = f.get("x")
    assert _status_after(f, lambda: f.fmu.doStep(0.0, 0.02)) == 2
    assert tries == [0.0]                                       # not run a second time by do_step
    assert "step at t=0.0 failed: broken on purpose" in f.error_text()
    assert [c for c, _ in calls] == ["_shared_step", "do_step"]
    assert f.get("x") == before                                 # nothing changed


def test_last_successful_time_after_steps_taken_by_the_launcher(open_fmu):
    f = open_fmu("AuvDynamics", "last-time")
    f.init()
    for k in range(3):
        f.step(0.25 * k, 0.25)
    t = ctypes.c_double(-1.0)
    assert f.fmu.dll.fmi2GetRealStatus(f.fmu.component, 2, ctypes.byref(t)) == 0   # fmi2LastSuccessfulTime
    assert t.value == 0.75


def test_messages_logged_by_a_successful_step_reach_the_host(open_fmu, monkeypatch):
    f = open_fmu("AuvDynamics", "chatty")
    f.init()
    cls = type(_slave_of(f))
    orig = cls._step

    def chatty(self, component, t, h, *inputs):
        self.log(f"stepping at {t}", Fmi2Status.warning)
        return orig(self, component, t, h, *inputs)
    monkeypatch.setattr(cls, "_step", chatty)
    f.step(0.0, 0.02)
    assert any(s == 1 and "stepping at 0.0" in m for s, _, m in f.messages)   # fmi2Warning
    assert _slave_of(f).log_queue == []                         # drained by the launcher


def test_an_exception_out_of_the_shared_step_is_fatal_and_ends_the_binding(open_fmu, counted, monkeypatch):
    f = open_fmu("AuvDynamics", "interrupted")
    f.init()
    slave = _slave_of(f)

    def interrupted(t, h):
        raise KeyboardInterrupt
    slave._sh.share_step(interrupted)
    assert _status_after(f, lambda: f.fmu.doStep(0.0, 0.02)) == 4   # fmi2Fatal
    assert any(s == 4 and "fmi2DoStep: KeyboardInterrupt" in m for s, _, m in f.messages)
    calls = counted(f)
    f.get("x")                                                  # no binding any more: Python answers
    assert [c for c, _ in calls] == ["get_real"]


def _slave_of(f):
    mi = f.md.coSimulation.modelIdentifier
    cls = getattr(sys.modules[FMU_MODULES[mi]], mi)
    found = [o for o in gc.get_objects() if type(o) is cls and o.instance_name == f.fmu.instanceName]
    assert len(found) == 1
    return found[0]
