"""SSP 1.0 and 2.0 documents, each validated against its own version's
schemas (pyssp-standard ships both), and the exporters' deviations the
reader accepts with a warning."""
from __future__ import annotations

import json

import numpy as np
import pytest

from tests.tfcosim.sspkit import component, connection, connector, ssd, write_ssp
from tfcosim import ssp
from tfcosim.cli import main
from tfcosim.cosim.simulate import read_results_csv

EXPERIMENT = '<ssd:DefaultExperiment startTime="0" stopTime="1"/>'


def _inline_set(params: str, version: str) -> str:
    return ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
            f'<ssv:ParameterSet version="{version}" name="p"><ssv:Parameters>{params}</ssv:Parameters>'
            '</ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>')


def _system(version: str, real: str = "Float64") -> str:
    """Ramp -> Lin over a ``real`` connection; Lin.k and Lin.c from an inline set."""
    lin = component("lin", "Lin", connector("u", "input", real) + connector("y", "output", real)
                    + connector("k", "parameter", real),
                    _inline_set(f'<ssv:Parameter name="k"><ssv:{real} value="2.5"/></ssv:Parameter>'
                                '<ssv:Parameter name="c"><ssv:Real value="-1"/></ssv:Parameter>', version))
    ramp = component("ramp", "Ramp", connector("t_out", "output", real))
    return ssd(f"<ssd:Elements>{ramp}{lin}</ssd:Elements><ssd:Connections>"
               + connection("ramp", "t_out", "lin", "u") + "</ssd:Connections>",
               version=version, experiment=EXPERIMENT)


def _files(fmus):
    return {f"resources/{n}.fmu": fmus[n] for n in ("Lin", "Ramp")}


def test_the_sized_types_of_ssp_2_0_validate_only_as_2_0():
    """Float64 connectors and parameter values are SSP 2.0 (its schema's
    GTypeChoice); declared as 1.0 the same document fails the 1.0 schema."""
    assert ssp.validate_ssd(_system("2.0").encode()) == []
    errors = ssp.validate_ssd(_system("1.0").encode())
    assert errors and "Float64" in errors[0]
    assert ssp.validate_ssd(_system("1.0", real="Real").encode()) == []


def test_errors_name_the_version_validated_against(tmp_path, small_fmus):
    bad2 = _system("2.0").replace('kind="input"', 'kind="sideways"')
    with pytest.raises(ssp.SspError, match=r"does not validate against the SSP 2\.0 schema: .*sideways"):
        ssp.read_ssp(write_ssp(tmp_path / "a.ssp", bad2, _files(small_fmus)), extract_dir=tmp_path / "x")
    with pytest.raises(ssp.SspError, match=r"does not validate against the SSP 1\.0 schema: .*Float64"):
        ssp.read_ssp(write_ssp(tmp_path / "b.ssp", _system("1.0"), _files(small_fmus)), extract_dir=tmp_path / "y")
    v3 = _system("2.0").replace('SystemStructureDescription version="2.0"', 'SystemStructureDescription version="3.0"')
    with pytest.raises(ssp.SspError, match=r"SSP 1\.0 schema: .*'3\.0'"):
        ssp.read_ssp(write_ssp(tmp_path / "c.ssp", v3, _files(small_fmus)), extract_dir=tmp_path / "z")


def test_an_ssp_2_0_system_runs_with_its_float64_values(tmp_path, small_fmus, capsys):
    """Closed form: gauss-seidel, the ramp steps first, so lin's step from
    t_k sees t_out = t_(k+1) and gives y = 2.5 t_(k+1) - 1."""
    path = write_ssp(tmp_path / "v2.ssp", _system("2.0"), _files(small_fmus))
    out = tmp_path / "run"
    assert main(["simulate", str(path), "--step", "0.1", "--out", str(out), "--quiet"]) == 0
    res = read_results_csv(out / "results.csv")
    t = np.array([float(v) for v in res["time"]])
    y = np.array([float(v) for v in res["lin.y"]])
    np.testing.assert_allclose(y[1:], 2.5 * t[1:] - 1.0, rtol=0, atol=1e-12)
    assert y[0] == 0.0                      # before any step: the FMU's start value
    assert json.loads((out / "summary.json").read_text())["warnings"] == []


def test_system_annotations_first_are_accepted_with_a_warning(tmp_path, small_fmus, capsys):
    """OMSimulator before 2.1.1 wrote a system's ssd:Annotations first; the
    schema puts them last. The reader accepts it and says so; validation
    (and packing) still report it."""
    ann = ('<ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations '
           'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"/>'
           '</ssc:Annotation></ssd:Annotations>')
    text = _system("1.0", real="Real").replace('<ssd:System name="sys">', '<ssd:System name="sys">' + ann)
    assert ssp.validate_ssd(text.encode())          # not valid as written
    path = write_ssp(tmp_path / "oms.ssp", text, _files(small_fmus))
    out = tmp_path / "run"
    assert main(["simulate", str(path), "--step", "0.1", "--out", str(out), "--quiet"]) == 0
    warnings = json.loads((out / "summary.json").read_text())["warnings"]
    assert len(warnings) == 1
    assert "ssd:Annotations of system 'sys' come before its other content" in warnings[0]
    assert warnings[0].endswith("accepted")
    res = read_results_csv(out / "results.csv")
    np.testing.assert_allclose([float(v) for v in res["lin.y"][1:]],
                               [2.5 * float(t) - 1.0 for t in res["time"][1:]], rtol=0, atol=1e-12)


def test_a_parameter_set_file_is_checked_against_its_own_version(tmp_path, small_fmus):
    """A standalone SSV chosen with --parameter-set: version="2.0" with a
    Float64 value validates against the 2.0 schema and applies (y = 4 t - 1);
    the same file declared 1.0 fails the 1.0 schema."""
    def ssv(version):
        return (f'<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet version="{version}" name="fast" '
                'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"><ssv:Parameters>'
                '<ssv:Parameter name="lin.k"><ssv:Float64 value="4"/></ssv:Parameter></ssv:Parameters>'
                '</ssv:ParameterSet>\n')
    assert ssp.validate_ssv(ssv("2.0").encode()) == []
    assert "Float64" in ssp.validate_ssv(ssv("1.0").encode())[0]
    path = write_ssp(tmp_path / "v2.ssp", _system("2.0"), _files(small_fmus))
    good, bad = tmp_path / "fast.ssv", tmp_path / "old.ssv"
    good.write_text(ssv("2.0"))
    bad.write_text(ssv("1.0"))
    out = tmp_path / "run"
    assert main(["simulate", str(path), "--step", "0.1", "--parameter-set", str(good), "--out", str(out),
                 "--quiet"]) == 0
    res = read_results_csv(out / "results.csv")
    np.testing.assert_allclose([float(v) for v in res["lin.y"][1:]], [4 * float(t) - 1 for t in res["time"][1:]],
                               rtol=0, atol=1e-12)
    with pytest.raises(ssp.SspError, match=r"old\.ssv: does not validate against the SSP 1\.0 schema: .*Float64"):
        ssp.read_ssp(path, str(bad), extract_dir=tmp_path / "x")
