"""``tfcosim simulate``: the master as a general FMI 2.0 co-simulation host.

Small pythonfmu FMUs are written and built here, once per session: one with
ports of every type (String and Enumeration included), one that requests
termination, one that bundles its own package named ``components``, one
whose declared dependencies contradict what it computes, and variants with
restrictive capability flags. They run through ``tfcosim simulate`` (the
command's ``main``, or a subprocess where the interpreter must be clean) and
are compared with ``fmpy.simulate_fmu`` on the same FMU, or with values
worked out by hand for chains.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tfcosim.cli import main
from tfcosim.cosim.simulate import read_results_csv

from sspkit import patch_enumeration, patch_model_description

REPO = Path(__file__).resolve().parents[2]

# ---------------------------------------------------------------- test FMUs
TYPED = textwrap.dedent('''
    from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
    from pythonfmu.default_experiment import DefaultExperiment

    C, V = Fmi2Causality, Fmi2Variability


    class SimTyped(Fmi2Slave):
        """Every FMI 2 type in and out. x integrates x_in; i_out = 2 i_in + steps;
        b_out = not b_in; e_out = e_in mod 3 + 1 (an Enumeration low/mid/high);
        s_out = prefix + steps + ':"' + s_in + '",' (quotes and a comma for CSV)."""
        default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=0.1)

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.prefix = "n"
            self.x_in, self.i_in, self.b_in, self.e_in, self.s_in = 0.0, 0, False, 1, ""
            self.x, self.i_out, self.b_out, self.e_out, self.s_out, self.steps = 0.0, 0, True, 2, "", 0
            self.register_variable(String("prefix", causality=C.parameter, variability=V.tunable))
            self.register_variable(Real("x_in", causality=C.input))
            self.register_variable(Integer("i_in", causality=C.input))
            self.register_variable(Boolean("b_in", causality=C.input))
            self.register_variable(Integer("e_in", causality=C.input))
            self.register_variable(String("s_in", causality=C.input))
            self.register_variable(Real("x", causality=C.output))
            self.register_variable(Integer("i_out", causality=C.output))
            self.register_variable(Boolean("b_out", causality=C.output))
            self.register_variable(Integer("e_out", causality=C.output))
            self.register_variable(String("s_out", causality=C.output))
            self.register_variable(Integer("steps", causality=C.output))

        def do_step(self, t, h):
            self.steps += 1
            self.x += h * self.x_in
            self.i_out = 2 * self.i_in + self.steps
            self.b_out = not self.b_in
            self.e_out = self.e_in % 3 + 1
            self.s_out = f'{self.prefix}{self.steps}:"{self.s_in}",'
            return True
''')

STOPPER = textwrap.dedent('''
    from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
    from pythonfmu.default_experiment import DefaultExperiment
    from pythonfmu.enums import Fmi2Status


    class SimStopper(Fmi2Slave):
        """y integrates 1 + u; the step past stop_at is refused: a terminate
        request (pythonfmu: do_step False -> discard + fmi2Terminated), or with
        as_error a failure explained by an error-status message."""
        default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0, step_size=0.1)

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.stop_at, self.as_error, self.u, self.y = 0.55, False, 0.0, 0.0
            self.register_variable(Real("stop_at", causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
            self.register_variable(Boolean("as_error", causality=Fmi2Causality.parameter,
                                           variability=Fmi2Variability.tunable))
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, t, h):
            if t + h > self.stop_at + 1e-9:
                if self.as_error:
                    self.log("SimStopper: broken at the limit", Fmi2Status.error)
                else:
                    self.log("SimStopper: done, please terminate")
                return False
            self.y += h * (1.0 + self.u)
            return True
''')

LAGGER = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


    class SimLagger(Fmi2Slave):
        """y = k u (direct feedthrough), though its modelDescription is patched
        to declare that y depends on the parameter k only."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.k, self.u, self.y = 1.0, 0.0, 0.0
            self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, t, h):
            self.y = self.k * self.u
            return True
''')

CLOCK = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real
    from pythonfmu.default_experiment import DefaultExperiment


    class SimClock(Fmi2Slave):
        """t_out = the time at the end of the last step."""
        default_experiment = DefaultExperiment(start_time=0.0, step_size=0.05)

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.t_out = 0.0
            self.register_variable(Real("t_out", causality=Fmi2Causality.output))

        def do_step(self, t, h):
            self.t_out = t + h
            return True
''')

BUNDLED = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

    from components.gain import gain      # its own package named components


    class SimBundled(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.k, self.u, self.y = 2.0, 1.5, 0.0
            self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, t, h):
            self.y = gain(self.k, self.u)
            return True
''')

def _var_index(xml: str, name: str) -> int:
    names = re.findall(r'<ScalarVariable[^>]*name="([^"]+)"', xml)
    return names.index(name) + 1


def _declare_y_on_k(xml: str) -> str:
    k = _var_index(xml, "k")
    y = _var_index(xml, "y")
    new, n = re.subn(rf'<Unknown index="{y}"\s*/>', f'<Unknown index="{y}" dependencies="{k}"/>', xml)
    assert n == 1
    return new


@pytest.fixture(scope="session")
def test_fmus(tmp_path_factory):
    from pythonfmu import FmuBuilder
    src = tmp_path_factory.mktemp("sim_src")
    out = tmp_path_factory.mktemp("sim_fmus")
    for name, text in (("sim_typed", TYPED), ("sim_stopper", STOPPER), ("sim_lagger", LAGGER),
                       ("sim_clock", CLOCK), ("sim_bundled", BUNDLED)):
        (src / f"{name}.py").write_text(text)
    pkg = src / "components"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "gain.py").write_text("def gain(k, u):\n    return k * u\n")
    fmus = {}
    for name, cls in (("sim_typed", "SimTyped"), ("sim_stopper", "SimStopper"), ("sim_lagger", "SimLagger"),
                      ("sim_clock", "SimClock")):
        fmus[cls] = Path(FmuBuilder.build_FMU(src / f"{name}.py", dest=out))
    # pythonfmu's builder imports the script, so its own `components` must be importable
    # meanwhile, and the host's module cache is restored afterwards
    saved = {n: m for n, m in sys.modules.items() if n == "components" or n.startswith("components.")}
    for n in saved:
        del sys.modules[n]
    try:
        fmus["SimBundled"] = Path(FmuBuilder.build_FMU(src / "sim_bundled.py", dest=out, project_files=[pkg]))
    finally:
        for n in [n for n in sys.modules if n == "components" or n.startswith("components.")]:
            del sys.modules[n]
        sys.modules.update(saved)
    for fmu in fmus.values():
        assert any(n.startswith("binaries/") for n in zipfile.ZipFile(fmu).namelist()), fmu
    patch_enumeration(fmus["SimTyped"], ("e_in", "e_out"))     # e_in and e_out: Enumerations of type Mode
    patch_model_description(fmus["SimLagger"], _declare_y_on_k)
    # capability variants: fixed step only; one instance per process
    fixed = out / "fixed"
    fixed.mkdir()
    fmus["SimFixed"] = Path(FmuBuilder.build_FMU(src / "sim_stopper.py", dest=fixed,
                                                 canHandleVariableCommunicationStepSize=False))
    once = out / "once"
    once.mkdir()
    fmus["SimOnce"] = Path(FmuBuilder.build_FMU(src / "sim_clock.py", dest=once,
                                                canBeInstantiatedOnlyOncePerProcess=True))
    return fmus


# ---------------------------------------------------------------- SSP helper
def make_ssp(path: Path, components, connections=(), base_step=None, start=None, stop=None,
             bindings=()) -> Path:
    """A minimal SSP 1.0 archive. ``components``: (name, fmu, step hint or None,
    [(connector, kind)]); ``connections``: (a, x, b, y); ``bindings``:
    (component.var, type, value) as an inline system-level parameter set."""
    from tfcosim.ssp import pack_ssp
    comp_xml = []
    for name, fmu, hint, connectors in components:
        conns = "".join(f'<ssd:Connector name="{c}" kind="{k}"/>' for c, k in connectors)
        ann = (f'<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">'
               f'<osp:StepSizeHint value="{hint!r}"/></ssc:Annotation></ssd:Annotations>') if hint else ""
        comp_xml.append(f'<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" '
                        f'source="resources/{Path(fmu).name}">'
                        + (f"<ssd:Connectors>{conns}</ssd:Connectors>" if conns else "") + ann + "</ssd:Component>")
    conn_xml = "".join(f'<ssd:Connection startElement="{a}" startConnector="{x}" endElement="{b}" '
                       f'endConnector="{y}"/>' for a, x, b, y in connections)
    params = ""
    if bindings:
        ps = "".join(f'<ssv:Parameter name="{n}"><ssv:{t} value="{v}"/></ssv:Parameter>' for n, t, v in bindings)
        params = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
                  '<ssv:ParameterSet version="1.0" name="inline"><ssv:Parameters>' + ps +
                  '</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>'
                  '</ssd:ParameterBindings>')
    exp_attrs = (f' startTime="{start!r}"' if start is not None else "") + \
                (f' stopTime="{stop!r}"' if stop is not None else "")
    exp_ann = (f'<ssd:Annotations><ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
               f'<osp:FixedStepAlgorithm baseStepSize="{base_step!r}"/></osp:Algorithm></ssc:Annotation>'
               f'</ssd:Annotations>') if base_step else ""
    ssd = (f'<?xml version="1.0" encoding="UTF-8"?>\n'
           f'<ssd:SystemStructureDescription version="1.0" name="{path.stem}" '
           f'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
           f'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
           f'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
           f'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">'
           f'<ssd:System name="{path.stem}">{params}<ssd:Elements>{"".join(comp_xml)}</ssd:Elements>'
           + (f"<ssd:Connections>{conn_xml}</ssd:Connections>" if conn_xml else "") +
           f'</ssd:System>'
           + (f"<ssd:DefaultExperiment{exp_attrs}>{exp_ann}</ssd:DefaultExperiment>"
              if (exp_attrs or exp_ann) else "") +
           '</ssd:SystemStructureDescription>\n')
    ssd_path = path.with_suffix(".ssd")
    ssd_path.write_text(ssd)
    fmus = {}
    for name, fmu, hint, connectors in components:
        fmus[name] = fmu
    return pack_ssp(ssd_path, fmus, out_path=path)


def _simulate(capsys, *args):
    """``tfcosim simulate ARGS`` in this process: (exit code, stdout, stderr)."""
    capsys.readouterr()
    code = main(["simulate", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def _floats(col):
    return np.array([float(v) for v in col])


TYPED_PORTS = [("x_in", "input"), ("i_in", "input"), ("b_in", "input"), ("e_in", "input"), ("s_in", "input"),
               ("x", "output"), ("i_out", "output"), ("b_out", "output"), ("e_out", "output"),
               ("s_out", "output"), ("steps", "output")]


# ---------------------------------------------------------------- single FMU vs fmpy
def _typed_input_rows():
    # time, x_in (linear), i_in, b_in, e_in (piecewise constant); steps at 0.3 and 0.7 (double rows)
    return [(0.0, 1.0, 0, 0, 1), (0.3, 2.5, 0, 0, 1), (0.3, -1.0, 4, 1, 3),
            (0.7, 0.5, 4, 1, 3), (0.7, 0.5, -2, 0, 2), (1.0, 3.0, -2, 0, 2)]


def test_single_fmu_with_every_type_equals_fmpy(test_fmus, tmp_path, capsys):
    from fmpy import simulate_fmu
    ssp = make_ssp(tmp_path / "typed.ssp", [("typed", test_fmus["SimTyped"], None, TYPED_PORTS)])
    rows = _typed_input_rows()
    csv = tmp_path / "in.csv"
    csv.write_text("time,typed.x_in,typed.i_in,typed.b_in,typed.e_in\n"
                   + "".join(f"{t},{x},{i},{'true' if b else 'false'},{'high' if e == 3 else e}\n"
                             for t, x, i, b, e in rows))
    out = tmp_path / "run"
    code, stdout, err = _simulate(capsys, ssp, "--stop-time", 1.0, "--input", csv, "--out", out,
                                  "--set", "typed.prefix=p", "--quiet")
    assert code == 0, err
    assert stdout == "" and err == ""
    res = read_results_csv(out / "results.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["t_end"] == pytest.approx(1.0)
    # no step anywhere in the SSP: the FMU's DefaultExperiment stepSize
    assert summary["schedule"]["base_step_s"] == 0.1
    assert summary["schedule"]["base_step_source"] == "FMUs' DefaultExperiment stepSize"
    assert list(res) == ["time", "typed.x", "typed.i_out", "typed.b_out", "typed.e_out", "typed.s_out",
                         "typed.steps"]
    assert summary["column_types"]["typed.e_out"] == "Enumeration"

    signals = np.array(rows, dtype=[("time", float), ("x_in", float), ("i_in", np.int32),
                                    ("b_in", np.bool_), ("e_in", np.int32)])
    ref = simulate_fmu(str(test_fmus["SimTyped"]), start_time=0.0, stop_time=1.0, output_interval=0.1,
                       input=signals, start_values={"prefix": "p"}, validate=False,
                       output=["x", "i_out", "b_out", "e_out", "steps"])
    assert len(ref) == len(res["time"]) == 11
    np.testing.assert_allclose(_floats(res["time"]), ref["time"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(_floats(res["typed.x"]), ref["x"], rtol=0, atol=1e-12)
    for col in ("i_out", "e_out", "steps"):
        np.testing.assert_array_equal([int(v) for v in res[f"typed.{col}"]], ref[col], err_msg=col)
    np.testing.assert_array_equal([int(v) for v in res["typed.b_out"]], ref["b_out"].astype(int))
    # Strings (fmpy records none): prefix + steps + the empty s_in, quoted in the file
    assert res["typed.s_out"][0] == ""
    assert res["typed.s_out"][1:] == [f'p{k}:"",' for k in range(1, 11)]
    raw = (out / "results.csv").read_text().splitlines()
    assert raw[1].endswith(',""') or ',"",' in raw[1]
    assert '"p1:"""",",1' in raw[2]
    # the step at t = 0.3 s was taken with the value after it (double-row convention)
    assert int(res["typed.i_out"][4]) == 2 * 4 + 4           # step from 0.3 s, the 4th
    assert int(res["typed.e_out"][4]) == 3 % 3 + 1


def test_terminate_request_ends_the_run_normally_like_fmpy(test_fmus, tmp_path, capsys):
    from fmpy import simulate_fmu
    ssp = make_ssp(tmp_path / "stop.ssp", [("stopper", test_fmus["SimStopper"], None, [])], stop=2.0)
    out = tmp_path / "run"
    code, stdout, err = _simulate(capsys, ssp, "--out", out)
    assert code == 0, err
    assert "terminated (stopper requested termination at t=0.5 s)" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "terminated"
    assert summary["reason"] == "stopper requested termination at t=0.5 s"
    assert summary["t_end"] == pytest.approx(0.5) and summary["sim_time_s"] == pytest.approx(0.5)
    res = read_results_csv(out / "results.csv")
    ref = simulate_fmu(str(test_fmus["SimStopper"]), start_time=0.0, stop_time=2.0, output_interval=0.1,
                       validate=False)
    t_ref, keep = np.unique(ref["time"], return_index=True)     # fmpy samples the last time twice
    assert t_ref[-1] == pytest.approx(0.5)
    np.testing.assert_allclose(_floats(res["time"]), t_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(_floats(res["stopper.y"]), ref["y"][keep], rtol=0, atol=1e-12)


def test_a_discard_explained_by_an_error_is_a_failure(test_fmus, tmp_path, capsys):
    ssp = make_ssp(tmp_path / "stop.ssp", [("stopper", test_fmus["SimStopper"], None, [])], stop=2.0)
    out = tmp_path / "run"
    code, stdout, err = _simulate(capsys, ssp, "--out", out, "--set", "stopper.as_error=true", "--quiet")
    assert code == 3
    assert err.strip().splitlines() == [
        f"tfcosim simulate: stopper: fmi2DoStep returned discard at t=0.5 s: SimStopper: broken at the limit; "
        f"partial results in {out}"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["t_end"] == pytest.approx(0.5)


def test_terminate_in_a_multirate_chain_keeps_consistent_rows(test_fmus, tmp_path, capsys):
    """A slow component (5 base steps) asks to stop in its step from 0.5 s:
    the rows end at 0.5 s, the time it asked, although the clock ran on."""
    ssp = make_ssp(tmp_path / "chain.ssp",
                   [("clock", test_fmus["SimClock"], None, [("t_out", "output")]),
                    ("stopper", test_fmus["SimStopper"], 0.5, [("u", "input")])],
                   [("clock", "t_out", "stopper", "u")], base_step=0.1, stop=3.0)
    out = tmp_path / "run"
    code, stdout, err = _simulate(capsys, ssp, "--out", out, "--set", "stopper.stop_at=0.7", "--quiet")
    assert code == 0, err
    res = read_results_csv(out / "results.csv")
    t = _floats(res["time"])
    assert t[-1] == pytest.approx(0.5)
    # stopper's one step [0, 0.5] saw the clock at 0.5 (gauss-seidel): y = 0.5 (1 + 0.5)
    assert float(res["stopper.y"][-1]) == pytest.approx(0.75, abs=1e-12)
    np.testing.assert_allclose(_floats(res["clock.t_out"]), t, atol=1e-12)


# ---------------------------------------------------------------- chains of two
def test_chain_of_two_exchanges_every_type(test_fmus, tmp_path, capsys):
    """a -> b over every type; b sees in its step from t_k the value a produced
    at t_(k+1) (gauss-seidel: a steps first in the tick)."""
    ssp = make_ssp(tmp_path / "chain.ssp",
                   [("b", test_fmus["SimTyped"], None, TYPED_PORTS), ("a", test_fmus["SimTyped"], None, TYPED_PORTS)],
                   [("a", "x", "b", "x_in"), ("a", "i_out", "b", "i_in"), ("a", "b_out", "b", "b_in"),
                    ("a", "e_out", "b", "e_in"), ("a", "s_out", "b", "s_in")],
                   base_step=0.1, stop=0.5)
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp, "--out", out, "--set", "a.prefix=A", "--set", 'b.prefix=B',
                             "--set", "a.x_in=1", "--set", "a.e_in=mid", "--quiet")
    assert code == 0, err
    res = read_results_csv(out / "results.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["schedule"]["order"] == ["a", "b"]          # data flow, not SSP order
    k = np.arange(6)
    h = 0.1
    a_x = k * h                                                 # a integrates x_in = 1
    np.testing.assert_allclose(_floats(res["a.x"]), a_x, atol=1e-12)
    # b integrates a.x sampled after a's step: b.x_k = h * sum_{j=1..k} a.x_j
    np.testing.assert_allclose(_floats(res["b.x"]), h * np.cumsum(a_x), atol=1e-12)
    a_i = k.copy()                                              # 2*0 + steps
    assert [int(v) for v in res["a.i_out"]] == list(a_i)
    assert [int(v) for v in res["b.i_out"]][1:] == [2 * a_i[j] + j for j in range(1, 6)]
    assert res["a.b_out"][1:] == ["1"] * 5 and res["b.b_out"][1:] == ["0"] * 5
    assert res["a.e_out"][1:] == ["3"] * 5 and res["b.e_out"][1:] == ["1"] * 5   # mid -> high -> low
    assert res["a.s_out"][1:] == [f'A{j}:"",' for j in range(1, 6)]
    assert res["b.s_out"][1:] == [f'B{j}:"A{j}:"",",' for j in range(1, 6)]


def test_jacobi_chain_delays_by_one_step(test_fmus, tmp_path, capsys):
    ssp = make_ssp(tmp_path / "chain.ssp",
                   [("a", test_fmus["SimTyped"], None, TYPED_PORTS), ("b", test_fmus["SimTyped"], None, TYPED_PORTS)],
                   [("a", "s_out", "b", "s_in"), ("a", "i_out", "b", "i_in")], base_step=0.1, stop=0.3)
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp, "--out", out, "--coupling", "jacobi", "--quiet")
    assert code == 0, err
    res = read_results_csv(out / "results.csv")
    # b's step from t_k uses what a had at t_k: the initial "" then n1, n2
    assert res["b.s_out"][1:] == ['n1:"",', 'n2:"n1:"",",', 'n3:"n2:"",",']
    assert [int(v) for v in res["b.i_out"]][1:] == [0 + 1, 2 * 1 + 2, 2 * 2 + 3]


# ---------------------------------------------------------------- execution order
def test_contradicting_dependency_is_warned_and_an_order_fixes_the_lag(test_fmus, tmp_path, capsys):
    ssp = make_ssp(tmp_path / "lag.ssp",
                   [("lagger", test_fmus["SimLagger"], None, [("u", "input"), ("y", "output")]),
                    ("clock", test_fmus["SimClock"], None, [("t_out", "output")])],
                   [("clock", "t_out", "lagger", "u")], base_step=0.1, stop=0.5)
    out = tmp_path / "derived"
    code, stdout, err = _simulate(capsys, ssp, "--out", out)
    assert code == 0, err
    assert "warning: lagger.y declares dependencies on k (not inputs" in err
    assert "--order" in err
    res = read_results_csv(out / "results.csv")
    t = _floats(res["time"])
    # declared order: lagger (no declared feedthrough) first -> one step behind the clock
    np.testing.assert_allclose(_floats(res["lagger.y"])[1:], t[:-1], atol=1e-12)
    fixed = tmp_path / "fixed"
    code, _, err = _simulate(capsys, ssp, "--out", fixed, "--order", "clock,lagger", "--quiet")
    assert code == 0, err
    res = read_results_csv(fixed / "results.csv")
    np.testing.assert_allclose(_floats(res["lagger.y"])[1:], t[1:], atol=1e-12)
    assert json.loads((fixed / "summary.json").read_text())["schedule"]["order_source"] == "given"


def test_an_order_against_declared_feedthrough_is_warned(test_fmus, tmp_path):
    from tfcosim.cosim.master import Master
    from tfcosim.ssp import read_ssp
    ssp = make_ssp(tmp_path / "chain.ssp",
                   [("a", test_fmus["SimTyped"], None, TYPED_PORTS), ("b", test_fmus["SimTyped"], None, TYPED_PORTS)],
                   [("a", "x", "b", "x_in")], base_step=0.1)
    desc = read_ssp(ssp, extract_dir=tmp_path / "x")
    m = Master(desc, order=["b", "a"])
    assert m.order == ["b", "a"]
    assert any("b runs before a although it has a direct feedthrough" in w for w in m.warnings)
    with pytest.raises(ValueError, match="order: must name every component once \\(missing a\\)"):
        Master(desc, order=["b"])


# ---------------------------------------------------------------- capability flags
def test_fixed_step_fmu_refuses_another_step(test_fmus, tmp_path, capsys):
    ssp = make_ssp(tmp_path / "fixed.ssp", [("f", test_fmus["SimFixed"], None, [])], stop=1.0)
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp, "--step", 0.05, "--out", out)
    assert code == 2
    assert err.strip() == ("tfcosim simulate: f: SimStopper.fmu cannot handle a variable communication step "
                           "size (canHandleVariableCommunicationStepSize=false) and runs at its default step "
                           "0.1 s only; this schedule steps it every 0.05 s")
    assert not out.exists()
    code, _, err = _simulate(capsys, ssp, "--step", 0.1, "--out", out, "--quiet")   # its own step: fine
    assert code == 0, err


def test_once_per_process_fmu_refuses_two_instances(test_fmus, tmp_path, capsys):
    ssp = make_ssp(tmp_path / "once.ssp", [("c1", test_fmus["SimOnce"], None, []),
                                            ("c2", test_fmus["SimOnce"], None, [])], base_step=0.1, stop=1.0)
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp, "--out", out)
    assert code == 2
    assert err.strip() == ("tfcosim simulate: c1, c2 are instances of SimClock.fmu, which can be instantiated "
                           "only once per process (canBeInstantiatedOnlyOncePerProcess=true)")
    assert not out.exists()


# ---------------------------------------------------------------- module shadowing
def test_fmu_bundling_a_components_package_runs_beside_ours(test_fmus, built, tmp_path):
    """A third-party Python FMU with its own ``components`` package, next to
    our AuvDynamics (which bundles its physics as tfcosim_components), in the
    command's own process."""
    ssp = make_ssp(tmp_path / "mixed.ssp", [("third", test_fmus["SimBundled"], None, []),
                                            ("vehicle", built / "fmus" / "AuvDynamics.fmu", None, [])],
                   base_step=0.02, stop=0.1)
    out = tmp_path / "run"
    res = subprocess.run([sys.executable, "-m", "tfcosim", "simulate", str(ssp), "--out", str(out), "--quiet"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120,
                         env={**os.environ, "PYTHONPATH": str(REPO)})
    assert res.returncode == 0, res.stderr
    data = read_results_csv(out / "results.csv")
    assert [float(v) for v in data["third.y"]][1:] == [3.0] * 5          # 2 * 1.5 from its own gain()
    assert float(data["vehicle.x"][-1]) > float(data["vehicle.x"][0])     # u0 = 2 m/s north


def test_host_package_shadowing_an_fmu_package_is_warned(test_fmus, tmp_path, monkeypatch):
    """An FMU that bundles a package the host has already imported from
    elsewhere would get the host's: warned. The project's own physics is
    imported as ``tfcosim_physics``, so it never shadows an FMU's ``components``."""
    import tfcosim_physics  # noqa: F401 - the project's physics alone shadows nothing
    from tfcosim.cosim.master import Master
    from tfcosim.ssp import read_ssp
    ssp = make_ssp(tmp_path / "third.ssp", [("third", test_fmus["SimBundled"], None, [])], base_step=0.1)
    saved = {n: m for n, m in sys.modules.items() if n == "components" or n.startswith("components.")}
    for n in saved:
        monkeypatch.delitem(sys.modules, n)
    assert not [w for w in Master(read_ssp(ssp, extract_dir=tmp_path / "x")).warnings if "bundles" in w]
    host = tmp_path / "host" / "components"
    host.mkdir(parents=True)
    (host / "__init__.py").write_text("")
    monkeypatch.syspath_prepend(str(host.parent))
    __import__("components")
    try:
        m = Master(read_ssp(ssp, extract_dir=tmp_path / "y"))
    finally:
        sys.modules.pop("components", None)
    assert any("third: SimBundled.fmu bundles a Python package 'components'" in w for w in m.warnings)


# ---------------------------------------------------------------- bad input
@pytest.fixture
def typed_ssp(test_fmus, tmp_path):
    return make_ssp(tmp_path / "typed.ssp", [("typed", test_fmus["SimTyped"], 0.2, TYPED_PORTS)],
                    base_step=0.1, stop=1.0)


def _bad(capsys, tmp_path, *args):
    out = tmp_path / "out"
    code, stdout, err = _simulate(capsys, *args, "--out", out)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tfcosim simulate: "), err
    assert not out.exists()
    return lines[0][len("tfcosim simulate: "):]


def test_bad_input_missing_ssp(capsys, tmp_path):
    assert _bad(capsys, tmp_path, tmp_path / "none.ssp") == f"SSP {tmp_path / 'none.ssp'}: no such file"


def test_bad_input_no_step_anywhere(test_fmus, capsys, tmp_path):
    ssp = make_ssp(tmp_path / "nostep.ssp", [("lagger", test_fmus["SimLagger"], None, [])], stop=1.0)
    msg = _bad(capsys, tmp_path, ssp)
    assert msg == ("no base step: the system gives none (osp:FixedStepAlgorithm baseStepSize) and the FMUs "
                   "state no default step size; give one (tfcosim simulate --step H)")


def test_bad_input_fmu_default_steps_disagree(test_fmus, capsys, tmp_path):
    ssp = make_ssp(tmp_path / "two.ssp", [("typed", test_fmus["SimTyped"], None, []),
                                          ("clock", test_fmus["SimClock"], None, [])], stop=1.0)
    assert _bad(capsys, tmp_path, ssp) == (
        "no base step: the system gives none and the FMUs' default step sizes differ (typed 0.1 s, "
        "clock 0.05 s); give one (tfcosim simulate --step H)")


@pytest.mark.parametrize("text, expected", [
    ("time,typed.x_in,typed.nope\n0,1,2\n", "column typed.nope: component 'typed' has no variable 'nope'"),
    ("time,other.x_in\n0,1\n", "column 'other.x_in' names no component"),
    ("time,typed.x_in\n0,1\n0.5,2\n0.4,3\n", "row 4: time 0.4 is smaller than the previous 0.5"),
    ("time,typed.x_in\n0,1\n0.5,abc\n", "column typed.x_in row 3: value='abc' is not a valid Real"),
    ("time,typed.x\n0,1\n", "column typed.x: variable has causality 'output', not input"),
    ("time,typed.e_in\n0,extreme\n", "column typed.e_in row 2: value='extreme' is not a valid Enumeration"),
])
def test_bad_input_table(typed_ssp, capsys, tmp_path, text, expected):
    csv = tmp_path / "in.csv"
    csv.write_text(text)
    msg = _bad(capsys, tmp_path, typed_ssp, "--input", csv)
    assert expected in msg and str(csv) in msg


def test_bad_input_set_type_mismatch(typed_ssp, test_fmus, capsys, tmp_path):
    assert _bad(capsys, tmp_path, typed_ssp, "--set", "typed.x_in=fast") == \
        "typed.x_in='fast' is not a valid Real"
    assert _bad(capsys, tmp_path, typed_ssp, "--set", "typed.nope=1") == \
        "parameter typed.nope: component 'typed' has no variable 'nope'"
    # a String bound to a Real value in the SSP itself
    ssp = make_ssp(tmp_path / "bound.ssp", [("typed", test_fmus["SimTyped"], None, [])], base_step=0.1,
                   stop=1.0, bindings=[("typed.prefix", "Real", "2.5")])
    assert _bad(capsys, tmp_path, ssp) == "typed.prefix=2.5 is not a valid String"


def test_bad_input_step_not_a_multiple_of_the_base(typed_ssp, capsys, tmp_path):
    # the component's step hint 0.2 s is not a multiple of --step 0.15
    assert _bad(capsys, tmp_path, typed_ssp, "--step", 0.15) == (
        "typed: step size 0.2 s is not an integer multiple of the base step 0.15 s (ratio 1.33333)")
    assert "is not a whole number of base steps" in _bad(capsys, tmp_path, typed_ssp, "--stop-time", 1.05)


# ---------------------------------------------------------------- input tables
@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_slow_component_reads_the_table_at_its_step_start(test_fmus, tmp_path, capsys, coupling):
    """stopper (0.5 s steps on a 0.1 s base) integrates 1 + u with u held over
    each step at its start value: u = t gives y(0.5) = 0.5 (1 + 0) and
    y(1.0) = y(0.5) + 0.5 (1 + 0.5)."""
    ssp = make_ssp(tmp_path / "slow.ssp", [("stopper", test_fmus["SimStopper"], 0.5, [])],
                   base_step=0.1, stop=1.0)
    csv = tmp_path / "u.csv"
    csv.write_text("time,stopper.u\n0,0\n10,10\n")
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp, "--input", csv, "--out", out, "--coupling", coupling,
                             "--set", "stopper.stop_at=5", "--quiet")
    assert code == 0, err
    y = _floats(read_results_csv(out / "results.csv")["stopper.y"])
    np.testing.assert_allclose(y[[0, 4, 5, 9, 10]], [0.0, 0.0, 0.5, 0.5, 1.25], rtol=0, atol=1e-12)


def test_interpolation_equals_fmpys_input_rules():
    """The master's table lookup against fmpy.simulation.Input.interpolate,
    value for value: linear and piecewise constant, at, between, before and
    after rows and at double rows, before and after the event."""
    from fmpy.simulation import Input
    from tfcosim.cosim.master import _interpolate
    rng = np.random.default_rng(3)
    t = np.array([0.0, 0.2, 0.2, 0.5, 0.9, 0.9, 1.3])
    v = rng.normal(size=len(t))
    times = np.concatenate([np.linspace(-0.1, 1.5, 33), t])
    for continuous in (True, False):
        for after in (True, False):
            got = _interpolate(t, v, times, continuous=continuous, after_event=after)
            ref = [float(Input.interpolate(x, t, v[None, :], discrete=not continuous, after_event=after)[0][0])
                   for x in times]
            np.testing.assert_array_equal(got, ref, err_msg=f"continuous={continuous} after={after}")


def test_our_mission_ssp_through_simulate_equals_the_master(ssp_path, tmp_path, capsys):
    """`tfcosim simulate` on the mission's SSP: the same Master, the same
    numbers as the mission command's engine (exact: 17-digit CSV)."""
    from tfcosim.cosim.master import Master
    from tfcosim.ssp import read_ssp
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp_path, "--stop-time", 2.0, "--out", out, "--quiet")
    assert code == 0, err
    res = read_results_csv(out / "results.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["schedule"]["order"] == ["vehicle", "sounders", "extractor", "controller"]
    assert summary["schedule"]["components"]["sounders"]["ratio"] == 25 and summary["warnings"] == []
    ref = Master(read_ssp(ssp_path, extract_dir=tmp_path / "x")).run(2.0)
    assert list(res)[1:] == ref.columns
    for col in ref.columns:
        np.testing.assert_array_equal(_floats(res[col]), ref.data[col], err_msg=col)


# ---------------------------------------------------------------- a C FMU (not pythonfmu)
CSTAIR_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="CStair" guid="{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
  generationTool="tfcosim tests" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="CStair" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output" variability="discrete" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="1" causality="parameter" variability="fixed"><Real start="9"/></ScalarVariable>
    <ScalarVariable name="counter" valueReference="2" causality="output" variability="discrete" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="3" causality="parameter" variability="fixed"><Integer start="0"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1" dependencies=""/><Unknown index="3" dependencies=""/></Outputs></ModelStructure>
</fmiModelDescription>
"""


@pytest.fixture(scope="session")
def cstair_fmu(tmp_path_factory):
    """tests/tfcosim/cfmu/cstair.c compiled with the FMI 2 headers fmpy ships:
    a terminate request with genuine semantics (fmi2Terminated only when it
    asks to stop), unlike pythonfmu's runtime."""
    import shutil
    import fmpy
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("cstair")
    so = d / "CStair.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([cc, "-shared", "-fPIC", "-O1", f"-I{headers}", str(Path(__file__).parent / "cfmu" / "cstair.c"),
                    "-o", str(so)], check=True, capture_output=True, timeout=120)
    fmu = d / "CStair.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", CSTAIR_MD)
        z.write(so, "binaries/linux64/CStair.so")
    return fmu


def test_c_fmu_terminate_request_like_fmpy(cstair_fmu, tmp_path, capsys):
    from fmpy import simulate_fmu
    ssp = make_ssp(tmp_path / "c.ssp", [("stair", cstair_fmu, None, [])], stop=2.0)
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp, "--out", out, "--set", "stair.stop_at=0.95", "--quiet")
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "terminated" and summary["t_end"] == pytest.approx(0.9)
    assert summary["schedule"]["components"]["stair"]["canGetAndSetFMUstate"] is False
    res = read_results_csv(out / "results.csv")
    ref = simulate_fmu(str(cstair_fmu), stop_time=2.0, output_interval=0.1, start_values={"stop_at": 0.95})
    t_ref, keep = np.unique(ref["time"], return_index=True)
    np.testing.assert_allclose(_floats(res["time"]), t_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(_floats(res["stair.y"]), ref["y"][keep], rtol=0, atol=1e-12)
    np.testing.assert_array_equal([int(v) for v in res["stair.counter"]], ref["counter"][keep])


def test_c_fmu_plain_discard_is_a_failure_with_its_message(cstair_fmu, tmp_path, capsys):
    ssp = make_ssp(tmp_path / "c.ssp", [("stair", cstair_fmu, None, [])], stop=2.0)
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp, "--out", out, "--set", "stair.stop_at=0.95", "--set", "stair.mode=1",
                             "--quiet")
    assert code == 3
    assert err.strip() == (f"tfcosim simulate: stair: fmi2DoStep returned discard at t=0.9 s: CStair: cannot step "
                           f"past stop_at; partial results in {out}")
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"


def test_set_values_keep_text_for_every_type():
    from tfcosim.cosim.simulate import SimulateError, parse_sets
    assert parse_sets(["a.k=2.5", 'b.s=" padded, with = "', "c.d.e=x=y", " m.mode = high "]) == {
        ("a", "k"): "2.5", ("b", "s"): " padded, with = ", ("c", "d.e"): "x=y", ("m", "mode"): "high"}
    for bad in ("a=1", ".k=1", "a.=1", "a.k"):
        with pytest.raises(SimulateError, match="expected Component.variable=value"):
            parse_sets([bad])


def test_string_input_table_with_quoted_text(test_fmus, tmp_path, capsys):
    """A String column, piecewise constant, CSV-quoted text with a comma and quotes."""
    ssp = make_ssp(tmp_path / "typed.ssp", [("typed", test_fmus["SimTyped"], None, TYPED_PORTS)],
                   base_step=0.1, stop=0.4)
    csv = tmp_path / "s.csv"
    csv.write_text('time,typed.s_in\n0,"a, ""b"""\n0.2,"c"\n0.2,plain\n')
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp, "--input", csv, "--out", out, "--quiet")
    assert code == 0, err
    s = read_results_csv(out / "results.csv")["typed.s_out"]
    # steps from 0 and 0.1 see the first row; from 0.2 on the value after the step
    assert s[1:] == ['n1:"a, "b"",', 'n2:"a, "b"",', 'n3:"plain",', 'n4:"plain",']


@pytest.mark.parametrize("coupling", ["gauss-seidel", "jacobi"])
def test_c_fmu_completed_step_then_terminate_records_its_end_like_fmpy(cstair_fmu, test_fmus, tmp_path, capsys,
                                                                       coupling):
    """mode 2: the step to stop_at = 1 s completes, then the FMU asks to stop:
    the row at 1 s is recorded (fmpy samples the last successful time), and
    a component after it in the same tick still steps to 1 s."""
    from fmpy import simulate_fmu
    ssp = make_ssp(tmp_path / "c.ssp", [("stair", cstair_fmu, None, []),
                                        ("clock", test_fmus["SimClock"], None, [("t_out", "output")])],
                   base_step=0.1, stop=2.0)
    out = tmp_path / "run"
    code, _, err = _simulate(capsys, ssp, "--out", out, "--set", "stair.stop_at=1", "--set", "stair.mode=2",
                             "--order", "stair,clock", "--coupling", coupling, "--quiet")
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "terminated" and summary["t_end"] == pytest.approx(1.0)
    res = read_results_csv(out / "results.csv")
    ref = simulate_fmu(str(cstair_fmu), stop_time=2.0, output_interval=0.1,
                       start_values={"stop_at": 1.0, "mode": 2})
    t_ref, keep = np.unique(ref["time"], return_index=True)
    assert t_ref[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(_floats(res["time"]), t_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(_floats(res["stair.y"]), ref["y"][keep], rtol=0, atol=1e-12)
    np.testing.assert_array_equal([int(v) for v in res["stair.counter"]], ref["counter"][keep])
    np.testing.assert_allclose(_floats(res["clock.t_out"]), t_ref, atol=1e-12)
