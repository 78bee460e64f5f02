"""libcosim and Ecos run our SSP (docs/interoperability.md).

60 s of simulated time per run keeps the set fast; the whole missions are
measured once for the document (python -m tfcosim.studies compare).
"""
import json

import numpy as np
import pytest

from tfcosim import engines, ssp
from tfcosim.cosim.master import Master

STOP = 60.0

needs_libcosim = pytest.mark.skipif(engines.engine_available("libcosim") is not None,
                                    reason=str(engines.engine_available("libcosim")))
needs_ecos = pytest.mark.skipif(engines.engine_available("ecos") is not None,
                                reason=str(engines.engine_available("ecos")))


@pytest.fixture(scope="module")
def table3(ssp_path, tmp_path_factory):
    return ssp.read_ssp(ssp_path, None, extract_dir=tmp_path_factory.mktemp("t3"))


@pytest.fixture(scope="module")
def profile2d(ssp_path, tmp_path_factory):
    return ssp.read_ssp(ssp_path, ["profile2d"], extract_dir=tmp_path_factory.mktemp("p2d"))


@pytest.fixture(scope="module")
def jacobi_table3(table3):
    out = Master(table3, coupling="jacobi").run(STOP)
    assert out.status == "ok", out.reason
    return out


def _worst(a, b, desc):
    alt = {}
    for name, o in (("a", a), ("b", b)):
        from tfcosim_physics.seabed import load_seabed
        from tfcosim.mission.evaluate import altitude_true
        seabed = load_seabed(str(desc.parameters.get(("sounders", "terrain"), "table3")))
        alt[name] = altitude_true(seabed, o.data["vehicle.x"], o.data["vehicle.y"], o.data["vehicle.z"])
    from tfcosim.studies.compare import max_differences
    return max_differences(a, b, alt["a"], alt["b"])


def _same_format(out, ref):
    assert out.columns == ref.columns
    np.testing.assert_array_equal(out.time, ref.time)
    assert set(out.data) == set(ref.columns)


@needs_libcosim
def test_libcosim_runs_the_ssp_like_our_jacobi_master(table3, jacobi_table3, ssp_path, tmp_path):
    out = engines.run_libcosim(table3, {}, {}, STOP, out_dir=tmp_path, ssp_path=ssp_path)
    assert out.status == "ok", out.reason
    info = out.engine_info
    assert info["system"] == "ssp" and info["source"] == str(ssp_path)
    assert info["rate_issues"] == []                 # ran 50 Hz / 2 Hz as annotated
    assert json.loads((tmp_path / "engine.json").read_text())["engine"] == "libcosim"
    _same_format(out, jacobi_table3)
    for col in out.columns:                           # bit-equal (docs: transfer rule, time arithmetic)
        np.testing.assert_array_equal(out.data[col], jacobi_table3.data[col], err_msg=col)
    gs = Master(table3).run(STOP)
    assert _worst(out, gs, table3)["vehicle.z"] > 1e-3     # the rule matters: not our default coupling


@needs_libcosim
def test_libcosim_runs_the_osp_system_structure(profile2d, tmp_path):
    """An alternative parameter set reaches libcosim only as InitialValues of
    an OspSystemStructure.xml written from the same SSD."""
    kind, why = engines.libcosim_system(profile2d)
    assert kind == "osp" and "differs from the package's component-level bindings" in why
    out = engines.run_libcosim(profile2d, {}, {}, STOP, out_dir=tmp_path)
    assert out.status == "ok", out.reason
    assert out.engine_info["system"] == "osp"
    osp_file = tmp_path / "OspSystemStructure.xml"
    assert ssp.validate_osp_system_structure(osp_file) == []
    text = osp_file.read_text()
    assert 'variable="terrain"' in text and 'value="profile2d"' in text
    assert 'stepSize="0.5"' in text
    ja = Master(profile2d, coupling="jacobi").run(STOP)
    _same_format(out, ja)
    worst = _worst(out, ja, profile2d)
    assert max(worst.values()) <= 1e-6, worst
    assert out.data["sounders.seabed_depth"][0] == pytest.approx(100.0)   # profile2d start, not table3


@needs_libcosim
def test_libcosim_overrides_and_rates_go_through_initial_values(table3, tmp_path):
    overrides = {("controller", "c1"): "0.3", ("vehicle", "u0"): 2.5}
    steps = {"controller": 0.5}
    kind, _ = engines.libcosim_system(table3, overrides, steps)
    assert kind == "osp"
    out = engines.run_libcosim(table3, overrides, steps, 20.0, out_dir=tmp_path)
    assert out.status == "ok", out.reason
    text = (tmp_path / "OspSystemStructure.xml").read_text()
    assert 'variable="c1"' in text and '<Real value="0.3"/>' in text     # typed by the FMU, not a String
    ja = Master(table3, coupling="jacobi", parameters=overrides, step_sizes=steps).run(20.0)
    for col in ("vehicle.z", "vehicle.theta", "controller.delta_s"):
        np.testing.assert_array_equal(out.data[col], ja.data[col], err_msg=col)
    assert out.engine_info["steps_s"]["controller"] == pytest.approx(0.5)
    assert out.engine_info["rate_issues"] == []


@needs_ecos
def test_ecos_runs_the_ssp_multirate_with_its_own_rule(table3, jacobi_table3, ssp_path, tmp_path):
    out = engines.run_ecos(table3, {}, {}, STOP, out_dir=tmp_path, ssp_path=ssp_path)
    assert out.status == "ok", out.reason
    info = out.engine_info
    assert info["system"] == "ssp" and info["parameter_set"] == "default"
    assert info["multirate"] and info["rate_issues"] == []       # sonar outputs change at 2 Hz
    _same_format(out, jacobi_table3)
    assert out.data["vehicle.x"][0] == pytest.approx(-400.0)    # the SSVs were applied
    # same numbers as our implementation of Ecos's rule ...
    em = engines.emulate_ecos(table3, {}, {}, STOP)
    for col in out.columns:
        np.testing.assert_array_equal(out.data[col], em.data[col], err_msg=col)
    # ... which is not our jacobi rule: over 60 s the trajectories differ by
    # metres, not by rounding (docs/interoperability.md: measured numbers;
    # the bound here only guards against nonsense, since the exact value
    # moves with the controller's tuning)
    worst = _worst(out, jacobi_table3, table3)
    assert 1e-3 < worst["vehicle.z"] < 10.0, worst


@needs_ecos
def test_ecos_structure_mode_applies_parameter_sets(profile2d, tmp_path):
    out = engines.run_ecos(profile2d, {}, {}, 10.0, out_dir=tmp_path)
    assert out.status == "ok", out.reason
    assert out.engine_info["system"] == "structure"
    assert out.data["sounders.seabed_depth"][0] == pytest.approx(100.0)
    em = engines.emulate_ecos(profile2d, {}, {}, 10.0)
    for col in ("vehicle.z", "vehicle.theta", "extractor.z_d"):
        np.testing.assert_array_equal(out.data[col], em.data[col], err_msg=col)


def _mangled(ssp_path, tmp_path):
    """The package with the sounders' step hint under another prefix bound to
    the same namespace: valid XML and XSD, read by us, not by libcosim/Ecos."""
    d = tmp_path / "mangled"
    desc = ssp.read_ssp(ssp_path, None, extract_dir=d)
    ssd = d / ssp.SSD_NAME
    text = ssd.read_text()
    i = text.index('name="sounders"')
    j = text.index("osp:StepSizeHint", i)
    text = (text[:j] + f'ospx:StepSizeHint xmlns:ospx="{ssp.OSP_NS}"'
            + text[j + len("osp:StepSizeHint"):])
    ssd.write_text(text)
    assert ssp.validate_ssd(ssd) == []
    return ssd, ssp.read_ssp(d)


@needs_libcosim
def test_wrong_step_size_annotation_is_detected(ssp_path, tmp_path):
    ssd, desc = _mangled(ssp_path, tmp_path)
    assert desc.component("sounders").step_size == 0.5
    issues = ssp.engine_compatibility_issues(ssd)
    assert any("StepSizeHint uses prefix 'ospx'" in p for p in issues), issues
    # run as it is, libcosim steps the sounders at the base step: detected
    out = engines.run_libcosim(desc, {}, {}, 10.0, system="ssp")
    assert out.status == "ok"
    assert [p.split(":")[0] for p in out.engine_info["rate_issues"]] == ["sounders"]
    assert "did not run it at its step size" in out.reason
    # system="auto" sees the problem and runs the OSP form at the right rate
    auto = engines.run_libcosim(desc, {}, {}, 10.0)
    assert auto.engine_info["system"] == "osp" and auto.engine_info["rate_issues"] == []


@needs_ecos
def test_wrong_step_size_annotation_is_detected_in_ecos(ssp_path, tmp_path):
    ssd, desc = _mangled(ssp_path, tmp_path)
    out = engines.run_ecos(desc, {}, {}, 10.0, system="ssp")
    assert [p.split(":")[0] for p in out.engine_info["rate_issues"]] == ["sounders"]


@needs_libcosim
def test_tfcosim_run_engine_libcosim_writes_our_result_files(ssp_path, tmp_path):
    from tfcosim.util.csvfile import read_csv
    from tfcosim.mission.run import RunConfig, run_mission
    cfg = dict(ssp=ssp_path, stop_time=10.0, plots=False, progress=False)
    ours = run_mission(RunConfig(engine="fmpy", coupling="jacobi", **cfg), tmp_path / "fmpy")
    lc = run_mission(RunConfig(engine="libcosim", **cfg), tmp_path / "libcosim")
    assert lc.summary["status"] == "ok", lc.summary["reason"]
    a, b = read_csv(tmp_path / "fmpy" / "results.csv"), read_csv(tmp_path / "libcosim" / "results.csv")
    assert list(a) == list(b)                      # same header, same order
    for col in a:
        np.testing.assert_array_equal(a[col], b[col], err_msg=col)
    assert (tmp_path / "libcosim" / "engine.json").is_file()


BAD = {("vehicle", "m"): 0.0}


@needs_libcosim
def test_bad_parameter_fails_cleanly_before_libcosim_starts(table3):
    out = engines.run_libcosim(table3, BAD, {}, 2.0)
    assert out.status == "failed" and len(out.time) == 0
    assert "libcosim not started: vehicle: fmi2ExitInitializationMode returned fatal" in out.reason
    assert "parameter m=0.0 is invalid" in out.reason


@needs_libcosim
def test_without_preflight_libcosim_aborts_the_process(ssp_path, tmp_path):
    """Why the preflight exists: libcosim 0.11 lets an FMU's initialisation
    error escape its thread pool (std::terminate, SIGABRT)."""
    import subprocess
    import sys
    code = ("import sys; from tfcosim import ssp, engines\n"
            f"d = ssp.read_ssp({str(ssp_path)!r}, None, extract_dir={str(tmp_path / 'x')!r})\n"
            "engines.run_libcosim(d, {('vehicle', 'm'): 0.0}, {}, 2.0, preflight=False)\n"
            "print('survived')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          cwd=tmp_path)          # a core file, if any, lands in tmp_path
    assert proc.returncode != 0 and "survived" not in proc.stdout
    assert "terminate called" in proc.stderr


@needs_ecos
def test_bad_parameter_fails_cleanly_before_ecos_starts(table3):
    out = engines.run_ecos(table3, BAD, {}, 2.0)
    assert out.status == "failed" and len(out.time) == 0
    assert "ecos not started" in out.reason and "parameter m=0.0 is invalid" in out.reason
    # why: Ecos itself ignores the failed initialisation and runs a dead vehicle
    blind = engines.run_ecos(table3, BAD, {}, 2.0, preflight=False)
    assert blind.status == "ok"
    assert np.ptp(blind.data["vehicle.x"]) == 0.0


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_monitor_stops_an_engine_run_like_the_master(table3, engine):
    if engines.engine_available(engine):
        pytest.skip(engines.engine_available(engine))
    calls = []

    def monitor(time, data, k0, k1):
        calls.append((k0, k1))
        hit = np.flatnonzero(time[k0:k1 + 1] >= 7.0)
        return (k0 + int(hit[0]), "reached 7 s") if hit.size else None

    run = engines.run_libcosim if engine == "libcosim" else engines.run_ecos
    out = run(table3, {}, {}, 20.0, monitor=monitor)
    ref = Master(table3, coupling="jacobi").run(20.0, monitor=monitor)
    assert (out.status, out.reason, len(out.time)) == (ref.status, ref.reason, len(ref.time)) \
        == ("stopped", "reached 7 s", 351)
    assert calls[0] == (0, engines.CHUNK)
