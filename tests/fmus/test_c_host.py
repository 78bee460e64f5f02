"""The FMUs in a host that does not run Python, started with an empty environment.

``fmi2_host.c`` (next to this file) is a minimal FMI 2.0 co-simulation host
in C, compiled here with ``cc`` against fmpy's FMI 2 headers. It is run as
``env -i PATH=/usr/bin:/bin fmi2_host ...``: no LD_PRELOAD, no PYTHONHOME, no
venv on PATH. Loading works only through the launcher that ``tfcosim build``
puts in front of pythonfmu's runtime (tfcosim/build/launcher.py,
tfcosim/build/data/fmu_launcher.c); a clean exit shows that the runtime's exit-time
write into freed memory is gone (before the launcher, SounderArray aborted
with ``free(): corrupted unsorted chunks`` in every run of this host).

The C host's outputs are compared with fmpy's (this Python process) for the
same inputs and steps.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy.fmi2 import FMU2Slave

from tfcosim.build import launcher

pytestmark = pytest.mark.skipif(launcher.unavailable() is not None,
                                reason=f"FMU launcher cannot be built here: {launcher.unavailable()}")

HOST_SOURCE = Path(__file__).resolve().parent / "fmi2_host.c"
CLEAN_ENV = ["env", "-i", "PATH=/usr/bin:/bin"]
STEPS, DT = 500, 0.02          # 10 s
HEAP_WORDS = ("free()", "corrupted", "double free", "malloc", "Aborted", "Segmentation")

#: a few inputs per FMU (by name); every Real output is read
INPUTS = {
    "AuvDynamics": {"delta_s": 0.05, "delta_r": -0.02, "tau_u": 200.0},
    "SounderArray": {"x": 10.0, "y": 2.0, "z": 20.0, "theta": 0.01, "psi": 0.1},
    "TerrainExtractor": {"d1": 30.0, "d2": 29.5, "d3": 31.0, "valid1": True, "valid2": True,
                         "valid3": True, "z": 20.0, "theta": 0.01, "u": 1.5},
    "BacksteppingController": {"z_d": 25.0, "z": 20.0, "theta": 0.02, "q": 0.001, "u": 1.5,
                               "w": 0.1, "z_d_rate": 0.05},
}


@pytest.fixture(scope="session")
def c_host(tmp_path_factory):
    from tfcosim.build.launcher import _fmi2_headers
    exe = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    subprocess.run(["cc", "-O1", "-Wall", "-I", str(_fmi2_headers()), "-o", str(exe), str(HOST_SOURCE),
                    "-ldl"], check=True)
    return exe


def spec(unzipdir, md, name):
    """The host's SPEC argument and the output value references."""
    by_name = {v.name: v for v in md.modelVariables}
    ins = []
    for var, value in INPUTS[name].items():
        v = by_name[var]
        ins.append(f"b{v.valueReference}={int(value)}" if v.type == "Boolean"
                   else f"{v.valueReference}={value!r}")
    outs = [v.valueReference for v in md.modelVariables
            if v.causality == "output" and v.type in ("Real", "Float64")]
    text = ";".join([str(unzipdir), md.coSimulation.modelIdentifier, md.guid, ",".join(ins),
                     ",".join(map(str, outs))])
    return text, outs


def run_host(host, *specs, dlclose=False, env=()):
    cmd = [*CLEAN_ENV, *env, str(host), *(["--dlclose"] if dlclose else []), str(STEPS), str(DT), *specs]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    for word in HEAP_WORDS:
        assert word not in r.stderr, r.stderr
    return r


def outputs(stdout, index):
    """{(step, vr): value} of FMU ``index`` from the host's OUT lines."""
    out = {}
    for line in stdout.splitlines():
        if line.startswith("OUT "):
            _, i, k, vr, value = line.split()
            if int(i) == index:
                out[int(k), int(vr)] = float(value)
    return out


def fmpy_outputs(unzipdir, md, name, out_vrs):
    """The same inputs and steps as the C host, through fmpy in this process."""
    by_name = {v.name: v for v in md.modelVariables}
    reals = [(by_name[k].valueReference, float(v)) for k, v in INPUTS[name].items()
             if by_name[k].type == "Real"]
    bools = [(by_name[k].valueReference, bool(v)) for k, v in INPUTS[name].items()
             if by_name[k].type == "Boolean"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fmpy")
    fmu.instantiate()

    def set_inputs():
        fmu.setReal([vr for vr, _ in reals], [v for _, v in reals])
        fmu.setBoolean([vr for vr, _ in bools], [v for _, v in bools])

    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    set_inputs()
    fmu.exitInitializationMode()
    out = {}
    for k in range(STEPS):
        set_inputs()
        fmu.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
        for vr, value in zip(out_vrs, fmu.getReal(out_vrs)):
            out[k + 1, vr] = value
    fmu.terminate()
    fmu.freeInstance()
    return out


def assert_same(got, want):
    assert set(got) == set(want) and len(got) == STEPS * len({vr for _, vr in want})
    worst = max(abs(got[key] - want[key]) for key in want)
    assert worst <= 1e-12, worst


@pytest.fixture(scope="session")
def reference(unzipped):
    """fmpy's outputs per FMU (computed once)."""
    cache = {}

    def get(name):
        if name not in cache:
            d, md = unzipped[name]
            _, outs = spec(d, md, name)
            cache[name] = fmpy_outputs(d, md, name, outs)
        return cache[name]
    return get


def pythonfmu_runtime() -> bytes:
    import pythonfmu
    from tfcosim.build.builder import _installed_pythonfmu_dir
    d = _installed_pythonfmu_dir(pythonfmu) / "resources" / "binaries" / "linux64"
    return next(d.glob("*.so")).read_bytes()


def test_build_puts_the_launcher_in_front_of_pythonfmu(unzipped):
    runtime = pythonfmu_runtime()
    for name, (d, _) in unzipped.items():
        b = Path(d, "binaries", "linux64")
        assert (b / f"{name}.pythonfmu.so").read_bytes() == runtime
        assert (b / f"{name}.so").read_bytes() == launcher.compile_launcher() != runtime
        cfg = (b / f"{name}.python.cfg").read_text()
        assert f"executable={sys.executable}\n" in cfg


@pytest.mark.parametrize("name", list(INPUTS))
def test_each_fmu_runs_in_a_clean_c_host_like_in_fmpy(c_host, unzipped, reference, name):
    d, md = unzipped[name]
    text, outs = spec(d, md, name)
    r = run_host(c_host, text)
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr)
    assert r.stderr == ""
    assert r.stdout.rstrip().endswith("DONE 0")
    assert_same(outputs(r.stdout, 0), reference(name))


def test_sounder_array_exits_cleanly_five_times_in_a_row(c_host, unzipped, reference):
    d, md = unzipped["SounderArray"]
    text, _ = spec(d, md, "SounderArray")
    for _ in range(5):
        r = run_host(c_host, text)
        assert (r.returncode, r.stderr) == (0, "")
        assert_same(outputs(r.stdout, 0), reference("SounderArray"))


def test_sounder_array_exits_cleanly_when_the_host_unloads_it(c_host, unzipped, reference):
    d, md = unzipped["SounderArray"]
    r = run_host(c_host, spec(d, md, "SounderArray")[0], dlclose=True)
    assert (r.returncode, r.stderr) == (0, "")
    assert_same(outputs(r.stdout, 0), reference("SounderArray"))


def test_two_different_fmus_in_one_process(c_host, unzipped, reference):
    names = ("AuvDynamics", "SounderArray")
    r = run_host(c_host, *(spec(*unzipped[n], n)[0] for n in names))
    assert (r.returncode, r.stderr) == (0, "")
    for i, n in enumerate(names):
        assert_same(outputs(r.stdout, i), reference(n))


def test_the_same_fmu_twice_in_one_process(c_host, unzipped, reference, tmp_path):
    """Two instances from one extraction (one library), and a second
    extraction of the same FMU (a second copy of the launcher and runtime)."""
    d, md = unzipped["SounderArray"]
    copy = shutil.copytree(d, tmp_path / "SounderArray-copy")
    r = run_host(c_host, spec(d, md, "SounderArray")[0], spec(d, md, "SounderArray")[0],
                 spec(copy, md, "SounderArray")[0])
    assert (r.returncode, r.stderr) == (0, "")
    for i in range(3):
        assert_same(outputs(r.stdout, i), reference("SounderArray"))


def _broken_copy(unzipped, tmp_path):
    d, md = unzipped["AuvDynamics"]
    bad = Path(shutil.copytree(d, tmp_path / "Broken"))
    (bad / "resources" / "tfcosim_auv_dynamics.py").write_text(
        "import sys\nraise ImportError('broken on purpose; prefix=' + sys.prefix)\n")
    return bad, md


def test_a_module_that_fails_to_import_reports_fatal_and_the_host_exits_normally(c_host, unzipped,
                                                                                 tmp_path):
    bad, md = _broken_copy(unzipped, tmp_path)
    good, _ = unzipped["AuvDynamics"]
    good_spec, good_outs = spec(good, md, "AuvDynamics")
    r = run_host(c_host, spec(bad, md, "AuvDynamics")[0], good_spec)
    assert r.returncode == 3, (r.stdout[-2000:], r.stderr)       # the host's own failure status
    fatal = [line for line in r.stdout.splitlines() if line.startswith("LOG fmu0 4 ")]
    assert fatal and "broken on purpose" in r.stdout
    # the launcher started the building environment's interpreter (venv included)
    assert f"prefix={sys.prefix}'" in r.stdout
    assert "INSTANTIATE-FAILED fmu0" in r.stdout
    assert len(outputs(r.stdout, 1)) == STEPS * len(good_outs)   # the second FMU still ran: every output, every step
    assert r.stdout.rstrip().endswith("DONE 3")


def test_interpreter_override_and_missing_interpreter(c_host, unzipped, tmp_path, reference):
    d, md = unzipped["AuvDynamics"]
    copy = Path(shutil.copytree(d, tmp_path / "Auv"))
    (copy / "binaries" / "linux64" / "AuvDynamics.python.cfg").unlink()
    text = spec(copy, md, "AuvDynamics")[0]
    r = run_host(c_host, text)
    assert r.returncode == 3 and "LOG fmu0 4 " in r.stdout
    assert "AuvDynamics.python.cfg is missing" in r.stdout and launcher.ENV_PYTHON in r.stdout
    r = run_host(c_host, text, env=[f"{launcher.ENV_PYTHON}={sys.executable}"])
    assert (r.returncode, r.stderr) == (0, "")
    assert_same(outputs(r.stdout, 0), reference("AuvDynamics"))
    nowhere = tmp_path / "venv"
    (nowhere / "bin").mkdir(parents=True)
    (nowhere / "pyvenv.cfg").write_text(f"home = {tmp_path}/no/bin\nversion = 3.99.0\n")
    r = run_host(c_host, text, env=[f"{launcher.ENV_PYTHON}={nowhere}/bin/python"])
    assert r.returncode == 3 and "cannot load the Python library libpython3.99" in r.stdout


def test_guid_ignores_the_interpreter_paths(monkeypatch, tmp_path):
    from fmpy import read_model_description
    from tfcosim.build.builder import build_fmu
    a = build_fmu("TerrainExtractor", tmp_path / "a")
    monkeypatch.setattr(launcher, "python_config", lambda: b"executable=/elsewhere/bin/python\n")
    b = build_fmu("TerrainExtractor", tmp_path / "b")
    assert a.read_bytes() != b.read_bytes()
    assert read_model_description(str(a)).guid == read_model_description(str(b)).guid


def test_without_a_c_compiler_the_build_says_what_that_means(monkeypatch, tmp_path, capsys):
    import zipfile
    from tfcosim.build.builder import build_fmu
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(launcher, "_warned", False)
    paths = [build_fmu(n, tmp_path) for n in ("AuvDynamics", "TerrainExtractor")]
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no C compiler" in err[0] and "hosts that run Python" in err[0]
    runtime = pythonfmu_runtime()
    for p in paths:
        with zipfile.ZipFile(p) as z:
            linux = sorted(n for n in z.namelist() if n.startswith("binaries/linux64/"))
            assert linux == [f"binaries/linux64/{p.stem}.so"]
            assert z.read(linux[0]) == runtime


def test_the_launcher_compiles_to_the_same_bytes_every_time():
    first = launcher.compile_launcher()
    launcher.compile_launcher.cache_clear()
    assert launcher.compile_launcher() == first


# -- FMI 3 builds (pythonfmu3 runtime behind the same launcher) --------------------------------

@pytest.fixture(scope="session")
def unzipped3(tmp_path_factory):
    from fmpy import extract, read_model_description
    from tfcosim.build import fmi3
    if fmi3.available():
        pytest.skip(fmi3.available())
    paths = fmi3.build_fmus3(tmp_path_factory.mktemp("fmus3"))
    root = tmp_path_factory.mktemp("unzipped3")
    return {n: (d := extract(str(p), unzipdir=str(root / n)), read_model_description(d))
            for n, p in paths.items()}


@pytest.fixture(scope="session")
def c_host3(tmp_path_factory):
    from tfcosim.build.launcher import _fmi2_headers
    exe = tmp_path_factory.mktemp("c_host3") / "fmi3_host"
    subprocess.run(["cc", "-O1", "-Wall", "-I", str(_fmi2_headers()), "-o", str(exe),
                    str(HOST_SOURCE.with_name("fmi3_host.c")), "-ldl"], check=True)
    return exe


@pytest.mark.parametrize("name", list(INPUTS))
def test_each_fmi3_fmu_runs_in_a_clean_c_host_like_the_fmi2_one_in_fmpy(c_host3, unzipped3, unzipped,
                                                                       reference, name):
    d, md = unzipped3[name]
    assert Path(d, "binaries", "x86_64-linux", f"{name}.so").read_bytes() == launcher.compile_launcher(3)
    # the FMI 3 build's value references (time is 0) translated to the FMI 2 build's, by name
    vr2 = {v.name: v.valueReference for v in unzipped[name][1].modelVariables}
    to2 = {v.valueReference: vr2[v.name] for v in md.modelVariables if v.name in vr2}
    text = spec(d, md, name)[0]
    runs = 3 if name == "SounderArray" else 1
    for _ in range(runs):
        r = run_host(c_host3, text)
        assert (r.returncode, r.stderr) == (0, ""), r.stdout[-2000:]
        assert_same({(k, to2[vr]): v for (k, vr), v in outputs(r.stdout, 0).items()}, reference(name))
