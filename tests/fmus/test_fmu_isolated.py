"""The FMUs are self-contained: copied to a folder outside the repository and
loaded by a fresh interpreter that cannot import the project (``python -I -S``
with only the third-party site-packages on ``sys.path``, no PYTHONPATH, cwd a
temporary folder), all four run together in one process, and the code they
run is the code bundled in their ``resources/``."""
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import fmpy
import lxml
import numpy

_SCRIPT = textwrap.dedent("""
    import json, math, os, sys
    sys.path.extend(json.loads(sys.argv[1]))          # third-party packages only
    import importlib.util
    leaked = [m for m in ("components", "fmus", "tfcosim", "tfcosim_fmu_base", "tfcosim_fmu_vars",
                          "tfcosim_fmu_share", "tfcosim_fmu_access")
              if importlib.util.find_spec(m) is not None]
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    fmus = {}
    for name, path in json.loads(sys.argv[2]).items():
        d = extract(path, unzipdir=os.path.abspath("x_" + name))
        md = read_model_description(d)
        f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=name, instanceName=name)
        f.instantiate(loggingOn=True)
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        fmus[name] = (f, {v.name: v for v in md.modelVariables})

    def get(name, var):
        f, vs = fmus[name]
        v = vs[var]
        return {"Real": f.getReal, "Boolean": f.getBoolean}[v.type]([v.valueReference])[0]

    def put(name, var, value):
        f, vs = fmus[name]
        v = vs[var]
        {"Real": f.setReal, "Boolean": f.setBoolean}[v.type]([v.valueReference], [value])

    LINKS = [("AuvDynamics", "SounderArray", ["x", "y", "z", "theta", "psi"]),
             ("SounderArray", "TerrainExtractor", ["d1", "d2", "d3", "valid1", "valid2", "valid3"]),
             ("AuvDynamics", "TerrainExtractor", ["z", "theta", "u"]),
             ("TerrainExtractor", "BacksteppingController", ["z_d", "z_d_rate"]),
             ("AuvDynamics", "BacksteppingController", ["z", "theta", "q", "u", "w", "x", "y", "psi", "r"]),
             ("BacksteppingController", "AuvDynamics", ["delta_s", "delta_r", "tau_u"])]

    def transfer(src):
        for a, b, names in LINKS:
            if a == src:
                for n in names:
                    put(b, n, get(a, n))

    put("AuvDynamics", "x0", -400.0); put("AuvDynamics", "y0", -400.0)
    put("AuvDynamics", "z0", 60.0); put("AuvDynamics", "psi0", math.pi / 4)
    order = ["AuvDynamics", "SounderArray", "TerrainExtractor", "BacksteppingController"]
    for name in order:                      # initial exchange, in Initialization Mode
        transfer(name)
    for name in order:
        fmus[name][0].exitInitializationMode()
    z_d0 = get("TerrainExtractor", "z_d")
    dt, n = 0.02, 250                       # 5 s, sonar chain at 2 Hz
    for k in range(n):
        for name in order:
            slow = name in ("SounderArray", "TerrainExtractor")
            if slow and (k + 1) % 25:
                continue
            h = 0.5 if slow else dt
            fmus[name][0].doStep((k + 1) * dt - h, h)
            transfer(name)
    import tfcosim_components, pythonfmu, tfcosim_fmu_base, tfcosim_fmu_vars
    print(json.dumps({"leaked": leaked, "components": tfcosim_components.__file__,
                      "host_components": "components" in sys.modules,
                      "base": tfcosim_fmu_base.__file__, "vars": tfcosim_fmu_vars.__file__,
                      "pythonfmu": pythonfmu.__file__,
                      "z_d0": z_d0, "z": get("AuvDynamics", "z"), "x": get("AuvDynamics", "x"),
                      "h": get("TerrainExtractor", "h")}))
    for f, _ in fmus.values():
        f.terminate(); f.freeInstance()
""")


def _site_dirs():
    dirs = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    for mod in (numpy, fmpy, lxml):
        dirs.add(str(Path(mod.__file__).resolve().parents[1]))
    return sorted(dirs)


def test_fmus_run_from_outside_the_repository_in_a_clean_interpreter(fmu_paths, tmp_path):
    repo = Path(__file__).resolve().parents[2]
    copies = {}
    for name, p in fmu_paths.items():
        copies[name] = str(shutil.copy(p, tmp_path / p.name))
    (tmp_path / "run.py").write_text(_SCRIPT)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    res = subprocess.run([sys.executable, "-I", "-S", "run.py", json.dumps(_site_dirs()), json.dumps(copies)],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["leaked"] == []                       # the project was not importable
    assert out["host_components"] is False           # the FMUs never import a package named components
    for key in ("components", "base", "vars", "pythonfmu"):
        path = Path(out[key]).resolve()
        assert tmp_path.resolve() in path.parents, (key, path)
        assert repo not in path.parents
    assert 40.0 < out["z_d0"] < 120.0              # calculated initial command, not 0
    assert out["x"] > -400.0 and 0.0 < out["h"] < 100.0


_SEQUENTIAL = textwrap.dedent("""
    import json, sys
    sys.path.extend(json.loads(sys.argv[1]))
    from fmpy import simulate_fmu
    out = {}
    for name, path in json.loads(sys.argv[2]).items():
        # simulate_fmu extracts into a temporary folder and deletes it afterwards
        res = simulate_fmu(path, stop_time=2.0, step_size=0.5)
        out[name] = [float(res[-1][n]) for n in res.dtype.names[1:3]]
    print(json.dumps(out))
""")


def test_fmus_run_one_after_another_in_one_process(fmu_paths, tmp_path):
    """All FMUs share the host's interpreter; the first one's extraction folder
    is gone when the next runs (fmpy.simulate_fmu), which must not matter."""
    (tmp_path / "seq.py").write_text(_SEQUENTIAL)
    order = ["AuvDynamics", "SounderArray", "TerrainExtractor", "BacksteppingController"]
    paths = {n: str(fmu_paths[n]) for n in order}
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    res = subprocess.run([sys.executable, "-I", "-S", "seq.py", json.dumps(_site_dirs()), json.dumps(paths)],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert list(out) == order


_AGAIN = textwrap.dedent("""
    import json, sys
    sys.path.extend(json.loads(sys.argv[1]))
    from fmpy import simulate_fmu
    path = sys.argv[2]
    inputs = {"d1": 23.0, "d2": 10.0, "d3": 20.5, "valid1": True, "valid2": True, "valid3": True,
              "z": 55.0, "u": 2.0}
    first = simulate_fmu(path, stop_time=2.0, step_size=0.5, start_values=inputs)
    # the first folder is gone; this run needs modules the first never imported
    again = simulate_fmu(path, stop_time=4.0, step_size=0.5,
                         start_values={**inputs, "method": 1, "fit_window": 1, "fit_break": 1})
    import tfcosim_components.extractor as ext
    print(json.dumps({"z_d": [float(first["z_d"][-1]), float(again["z_d"][-1])],
                      "loaded": sorted(m for m in sys.modules if m.startswith("tfcosim_components.extractor.")),
                      "search": ext.__path__[0]}))
""")


def test_a_second_fmu_imports_what_the_first_never_did(fmu_paths, tmp_path):
    """The extractor FMU flown twice in one process (fmpy.simulate_fmu deletes
    the first extraction folder): the second run, with the estimator's adaptive
    window and slope break on, imports their modules below the already
    imported ``extractor`` subpackage from its own folder."""
    (tmp_path / "again.py").write_text(_AGAIN)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    res = subprocess.run([sys.executable, "-I", "-S", "again.py", json.dumps(_site_dirs()),
                          str(fmu_paths["TerrainExtractor"])],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert "tfcosim_components.extractor.window" in out["loaded"]     # imported by the second run only
    assert all(40.0 < z < 70.0 for z in out["z_d"])
