"""The wheel works outside the checkout: built from a copy of the sources,
installed (not editable) into a fresh virtual environment, `tfcosim run`
builds its FMUs and SSP from the installed package data in an empty folder.

The fresh environment takes the third-party dependencies (numpy, fmpy,
pythonfmu, ...) from the environment running the tests through a ``.pth``
file, so the test needs no download beyond pip's build backend (setuptools
and wheel, fetched by pip's build isolation); the project itself comes only
from the wheel. About 15 s.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = {".git", ".venv", "build", "runs", "dist", "__pycache__", ".pytest_cache"}


def _copy_sources(dst: Path) -> None:
    def ignore(folder, names):
        top = Path(folder).resolve() == ROOT.resolve()      # build/ and runs/ are artefacts at the root only
        return [n for n in names if (n in SKIP and (top or n not in ("build", "runs")))
                or n.endswith(".egg-info") or n.endswith((".fmu", ".ssp", ".pyc"))]
    shutil.copytree(ROOT, dst, ignore=ignore)


def test_wheel_installs_into_a_fresh_venv_and_runs_a_mission(tmp_path):
    src, dist, venv, work = tmp_path / "src", tmp_path / "dist", tmp_path / "venv", tmp_path / "empty"
    _copy_sources(src)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(dist), str(src)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    wheels = list(dist.glob("tfcosim-*.whl"))
    assert len(wheels) == 1
    # only tfcosim* names go into site-packages (the wheel's RECORD lists every file it installs)
    with zipfile.ZipFile(wheels[0]) as z:
        record = next(n for n in z.namelist() if n.endswith(".dist-info/RECORD"))
        tops = {line.split(",")[0].split("/")[0] for line in z.read(record).decode().splitlines() if line}
    assert tops and all(t.startswith("tfcosim") for t in tops), sorted(tops)
    assert {"tfcosim", "tfcosim_physics", "tfcosim_fmus", "tfcosim_ssp_sources"} <= tops, sorted(tops)
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    (Path(purelib) / "deps-of-the-test-env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    r = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
                        str(wheels[0])], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["TFCOSIM_CACHE"] = str(tmp_path / "cache")
    r = subprocess.run([str(venv / "bin" / "tfcosim"), "run", "--stop-time", "2", "--no-plots", "--quiet",
                        "--out", "r"], capture_output=True, text=True, cwd=work, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((work / "r" / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["t_end_s"] == 2.0
    assert summary["ssp"].startswith(str(tmp_path / "cache"))
    # the code that ran is the installed copy, not the checkout
    where = subprocess.run([str(py), "-c", "import tfcosim, tfcosim_physics, tfcosim_ssp_sources.generate as g; "
                            "print(tfcosim.__file__, tfcosim_physics.__file__, g.__file__)"],
                           capture_output=True, text=True, cwd=work, env=env, check=True).stdout.split()
    assert all(w.startswith(purelib) for w in where), where
    assert sorted(os.listdir(work)) == ["r"]
