"""The FMUs' unpacked copies in the build cache (tfcosim.util.cache.unpacked_fmu,
tfcosim.cosim.fmuload.unpack): once per FMU content, complete when visible, with the
bytecode compiled in, only read by the runs that use it, never deleted by the
master, and never stale after a rebuild; other FMUs (and ours where the cache
cannot be written) still get a temporary folder that is deleted."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tfcosim.util import cache as buildcache
from tfcosim.cosim import fmuload
from tfcosim.cosim.master import Master
from tfcosim.ssp import read_ssp

FMU = "AuvDynamics.fmu"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("TFCOSIM_CACHE", str(d))
    return d


def _tree(d: Path):
    """Every file under ``d`` with its size and modification time."""
    return {str(p.relative_to(d)): (p.stat().st_size, p.stat().st_mtime_ns) for p in d.rglob("*") if p.is_file()}


def _rewrite(src: Path, dst: Path, member: str, edit) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, edit(data) if item.filename == member else data)
    return dst


def test_an_fmu_is_unpacked_once_complete_and_compiled(built, cache):
    fmu = built / "fmus" / FMU
    d = buildcache.unpacked_fmu(fmu)
    digest = buildcache.fmu_digest(fmu.read_bytes())
    assert d == cache / buildcache.UNPACKED_DIR / f"AuvDynamics-{digest}"
    with zipfile.ZipFile(fmu) as z:
        members = {n for n in z.namelist() if not n.endswith("/")}
    files = set(_tree(d))
    assert members <= files
    # every Python source has this interpreter's bytecode beside it
    tag = sys.implementation.cache_tag
    for src in (n for n in members if n.endswith(".py")):
        p = Path(src)
        assert str(p.parent / "__pycache__" / f"{p.stem}.{tag}.pyc") in files, src
    before = _tree(d)
    assert buildcache.unpacked_fmu(fmu) == d            # the second call finds it, changes nothing
    assert _tree(d) == before
    assert [p.name for p in d.parent.iterdir()] == [d.name]   # no temporary folder left


def test_a_rebuilt_fmu_gets_its_own_folder(built, cache, tmp_path):
    fmu = built / "fmus" / FMU
    changed = _rewrite(fmu, tmp_path / FMU, "resources/tfcosim_auv_dynamics.py", lambda b: b + b"\n# rebuilt\n")
    a, b = buildcache.unpacked_fmu(fmu), buildcache.unpacked_fmu(changed)
    assert a != b and a.is_dir() and b.is_dir()
    assert (b / "resources" / "tfcosim_auv_dynamics.py").read_bytes().endswith(b"# rebuilt\n")
    assert not (a / "resources" / "tfcosim_auv_dynamics.py").read_bytes().endswith(b"# rebuilt\n")


def test_losing_the_race_to_a_parallel_process_uses_the_winners_copy(built, cache, monkeypatch):
    """Another process publishes the folder while this one is still unpacking: the rename
    fails, this copy is removed and the other one returned."""
    fmu = built / "fmus" / FMU
    real = buildcache._compile_sources
    calls = []

    def compile_while_another_process_wins(folder, named):
        calls.append(folder)
        if len(calls) == 1:
            monkeypatch.setattr(buildcache, "_compile_sources", real)
            winner = buildcache.unpacked_fmu(fmu)     # the "other process", start to end
            (winner / "winner").write_text("")
        real(folder, named)

    monkeypatch.setattr(buildcache, "_compile_sources", compile_while_another_process_wins)
    d = buildcache.unpacked_fmu(fmu)
    assert (d / "winner").is_file() and (d / "modelDescription.xml").is_file()
    assert [p.name for p in d.parent.iterdir()] == [d.name]


def test_parallel_processes_share_one_copy(built, cache):
    code = ("import sys; from pathlib import Path; from tfcosim.util.cache import unpacked_fmu; "
            "print(unpacked_fmu(Path(sys.argv[1])))")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(built / "fmus" / FMU)], stdout=subprocess.PIPE,
                              text=True, env=dict(os.environ, TFCOSIM_CACHE=str(cache))) for _ in range(4)]
    outs = {p.communicate(timeout=120)[0].strip() for p in procs}
    assert all(p.returncode == 0 for p in procs)
    assert len(outs) == 1
    d = Path(outs.pop())
    assert (d / "modelDescription.xml").is_file() and [p.name for p in d.parent.iterdir()] == [d.name]


def test_the_master_runs_our_fmus_from_the_cache_and_keeps_it(built, cache, tmp_path):
    desc = read_ssp(built / "terrain_following.ssp", extract_dir=tmp_path / "ssp")
    m = Master(desc)
    out = m.run(1.0)
    assert out.status == "ok"
    root = cache / buildcache.UNPACKED_DIR
    dirs = {name: Path(c.fmu.unzipDirectory) for name, c in m.comps.items()}
    assert {d.parent for d in dirs.values()} == {root} and len(set(dirs.values())) == 4
    assert all(d.is_dir() for d in dirs.values())          # freeing the instances did not delete them
    before = _tree(root)
    again = Master(read_ssp(built / "terrain_following.ssp", extract_dir=tmp_path / "ssp2")).run(1.0)
    assert again.status == "ok" and _tree(root) == before  # read only: no new file, no new bytecode
    for c in out.columns:
        assert (again.data[c] == out.data[c]).all(), c


def test_a_rebuilt_fmu_in_the_system_is_the_one_that_runs(built, cache, tmp_path):
    """Same name, other bytes: the master loads the new content, not the old copy."""
    ssp = tmp_path / "rebuilt.ssp"
    member = f"resources/{FMU}"
    with zipfile.ZipFile(built / "terrain_following.ssp") as z:
        z.extract(member, tmp_path / "orig")
    changed = _rewrite(tmp_path / "orig" / member, tmp_path / FMU, "resources/tfcosim_auv_dynamics.py",
                       lambda b: b + b"\n# rebuilt\n")
    with zipfile.ZipFile(built / "terrain_following.ssp") as zin, zipfile.ZipFile(ssp, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, changed.read_bytes() if item.filename == member else zin.read(item.filename))
    m0 = Master(read_ssp(built / "terrain_following.ssp", extract_dir=tmp_path / "a"))
    assert m0.run(0.5).status == "ok"
    m1 = Master(read_ssp(ssp, extract_dir=tmp_path / "b"))
    assert m1.run(0.5).status == "ok"
    old, new = Path(m0.comps["vehicle"].fmu.unzipDirectory), Path(m1.comps["vehicle"].fmu.unzipDirectory)
    assert old != new
    assert new.name == f"AuvDynamics-{buildcache.fmu_digest(changed.read_bytes())}"
    assert Path(m0.comps["controller"].fmu.unzipDirectory) == Path(m1.comps["controller"].fmu.unzipDirectory)


def test_without_a_writable_cache_a_temporary_copy_is_used_and_deleted(built, tmp_path, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    monkeypatch.setenv("TFCOSIM_CACHE", str(blocker))
    assert buildcache.unpacked_fmu(built / "fmus" / FMU) is None
    m = Master(read_ssp(built / "terrain_following.ssp", extract_dir=tmp_path / "ssp"))
    assert m.run(0.5).status == "ok"
    dirs = [Path(c.fmu.unzipDirectory) for c in m.comps.values()]
    assert len(dirs) == 4 and not any(d.exists() for d in dirs)


def test_only_our_fmus_are_cached(built, tmp_path):
    ours = built / "fmus" / FMU
    assert fmuload.is_tfcosim_fmu(ours)
    other = tmp_path / "Other.fmu"
    with zipfile.ZipFile(ours) as zin, zipfile.ZipFile(other, "w") as zout:
        for item in zin.infolist():
            if item.filename != fmuload.TFCOSIM_MARKER:
                zout.writestr(item, zin.read(item.filename))
    assert not fmuload.is_tfcosim_fmu(other)
    assert not fmuload.is_tfcosim_fmu(tmp_path / "missing.fmu")
    c = fmuload.Component("x", other, None, {}, None)
    d, temporary = fmuload.unpack(c)
    try:
        assert temporary and Path(d).is_dir() and Path(d).parent != buildcache.cache_dir() / buildcache.UNPACKED_DIR
    finally:
        shutil.rmtree(d, ignore_errors=True)
