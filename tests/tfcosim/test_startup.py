"""What ``tfcosim run`` loads and computes before its first step: only the
modules the run uses (checked in a fresh interpreter's ``sys.modules``),
the engines looked up lazily, the build key remembered by the sources'
stamps (and recomputed on any change), the git commit read without a
process."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tfcosim.build import cache as buildcache

REPO = Path(__file__).resolve().parents[2]

#: never needed by ``tfcosim run --no-plots`` (any engine)
NEVER = ("matplotlib", "tfcosim.plots", "tfcosim.studies.compare", "tfcosim.engines.libcosim",
         "tfcosim.engines.ecos", "tfcosim.engines.ecos_emulator", "tfcosim.engines.fmpy_ssp",
         "tfcosim.engines.plan", "tfcosim.build.builder", "tfcosim.studies", "tfcosim.studies.montecarlo", "dask", "scipy",
         "pandas", "xmlschema", "libcosimpy", "ecospy", "h5py", "h5netcdf", "importlib.metadata")


def _modules_after(code: str, env=None) -> set:
    """The module names a fresh interpreter holds after ``code`` (which may
    set ``rc``, the exit status the check expects to be 0)."""
    probe = code + "\nimport sys, json\nprint('MODULES=' + json.dumps(sorted(sys.modules)))\n"
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300,
                       cwd=REPO, env=dict(os.environ, **(env or {})))
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("MODULES="))
    return set(json.loads(line[len("MODULES="):]))


def _loaded(mods: set, prefix: str) -> bool:
    return any(m == prefix or m.startswith(prefix + ".") for m in mods)


def test_the_import_of_tfcosim_run_loads_no_engine_no_fmi_no_xml():
    """What benchmarks/process.py times as the import of ``tfcosim run``."""
    mods = _modules_after("from tfcosim import cli\n"
                          "cli.build_parser('run').parse_args(['run', '--no-plots'])\n"
                          "import tfcosim.mission.run\n")
    assert "tfcosim.mission.run" in mods and "numpy" in mods
    for name in NEVER + ("fmpy", "pythonfmu", "lxml", "tfcosim.cosim.master", "tfcosim.cosim.fmuload",
                         "tfcosim.engines.fmpy", "tfcosim.engines.reference", "tfcosim.engines.reference_loop",
                         "tfcosim_physics.vehicle", "subprocess", "tfcosim.cosim.algorithms", "tfcosim.cosim.exchange"):
        assert not _loaded(mods, name), name


def test_a_reference_run_without_plots_loads_neither_plots_nor_fmi(sources_archive, tmp_path):
    mods = _modules_after(
        "from tfcosim.cli import main\n"
        f"rc = main(['run', '--engine', 'reference', '--ssp', {str(sources_archive)!r}, '--no-plots',"
        f" '--quiet', '--stop-time', '2', '--out', {str(tmp_path / 'r')!r}])\n"
        "assert rc == 0, rc\n")
    assert "tfcosim.engines.reference" in mods and "tfcosim.engines.reference_loop" in mods
    for name in NEVER + ("fmpy", "pythonfmu", "tfcosim.cosim.master", "tfcosim.cosim.fmuload", "tfcosim.engines.fmpy"):
        assert not _loaded(mods, name), name
    assert (tmp_path / "r" / "results.csv").is_file()


def test_an_fmu_run_without_plots_loads_only_its_engine(ssp_path, tmp_path):
    """... and the FMUs run on the installed pythonfmu (not the copy each FMU
    bundles, which would then be this process's ``pythonfmu``)."""
    mods = _modules_after(
        "import importlib.util\n"
        "installed = importlib.util.find_spec('pythonfmu').origin\n"
        "from tfcosim.cli import main\n"
        f"rc = main(['run', '--ssp', {str(ssp_path)!r}, '--no-plots', '--quiet', '--stop-time', '2',"
        f" '--out', {str(tmp_path / 'r')!r}])\n"
        "assert rc == 0, rc\n"
        "import pythonfmu\n"
        "assert pythonfmu.__file__ == installed, (pythonfmu.__file__, installed)\n")
    assert "tfcosim.engines.fmpy" in mods and "tfcosim.cosim.master" in mods and "fmpy" in mods
    for name in NEVER + ("tfcosim.engines.reference", "tfcosim.engines.reference_loop"):
        assert not _loaded(mods, name), name


def test_the_engines_package_resolves_every_name_from_its_module():
    import importlib
    from tfcosim import engines
    from tfcosim.engines import registry
    for name in engines.__all__:
        value = getattr(engines, name)
        assert value is getattr(importlib.import_module(f"tfcosim.engines.{engines._WHERE[name]}"), name)
    assert set(engines.__all__) <= set(dir(engines))
    with pytest.raises(AttributeError):
        engines.no_such_engine  # noqa: B018
    everything = registry.ENGINES
    assert set(everything) == {"fmpy", "reference", "libcosim", "ecos", "ecos-emulator"}
    for name, engine in everything.items():
        assert engine.name == name and registry.get_engine(name) is engine   # one instance each
    assert set(registry.RUN_ENGINES) <= set(everything)
    with pytest.raises(ValueError, match="--engine 'warp': choose one of fmpy, reference, libcosim, ecos"):
        registry.get_engine("warp")


# ------------------------------------------------------------------ build key
@pytest.fixture
def one_source(tmp_path, monkeypatch):
    """The build key over one source file, the cache in tmp_path. The file was
    just written (its change time is now, and cannot be set back): the racy
    window is moved so that it counts as old enough to be remembered."""
    monkeypatch.setenv("TFCOSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(buildcache, "RACY_S", -60.0)
    src = tmp_path / "seabed.py"
    src.write_text("A = 1\n")
    old = time.time() - 100
    os.utime(src, (old, old))
    monkeypatch.setattr(buildcache, "build_sources", lambda: [src])
    return src


def _memo_files(tmp_path):
    return sorted((tmp_path / "cache" / "keys").glob("*.json"))


def test_the_build_key_is_the_hash_of_the_sources_and_is_remembered(one_source, tmp_path, monkeypatch):
    key = buildcache.build_key()
    assert key == buildcache._key_of(buildcache._key_header(), [one_source])
    [memo] = _memo_files(tmp_path)
    assert json.loads(memo.read_text())["key"] == key
    # remembered: the sources are not read again while their stamps hold
    monkeypatch.setattr(buildcache, "_key_of", lambda *a: pytest.fail("sources hashed again"))
    assert buildcache.build_key() == key


def test_each_interpreter_keeps_its_own_record(one_source, tmp_path, monkeypatch):
    """The console script and ``python -m`` can name different executables (other keys):
    alternating between them hashes nothing after the first call of each."""
    keys = {}
    for exe in ("/venv/bin/python3", "/venv/bin/python", "/venv/bin/python3"):
        monkeypatch.setattr(sys, "executable", exe)
        keys.setdefault(exe, buildcache.build_key())
        assert buildcache.build_key() == keys[exe]
    assert len(set(keys.values())) == 2 and len(_memo_files(tmp_path)) == 2
    monkeypatch.setattr(buildcache, "_key_of", lambda *a: pytest.fail("sources hashed again"))
    for exe, key in keys.items():
        monkeypatch.setattr(sys, "executable", exe)
        assert buildcache.build_key() == key


def test_a_changed_source_changes_the_key_even_with_its_old_size_and_time(one_source, tmp_path):
    key = buildcache.build_key()
    st = one_source.stat()
    one_source.write_text("A = 2\n")                       # same size
    os.utime(one_source, ns=(st.st_atime_ns, st.st_mtime_ns))   # and the same modification time
    assert one_source.stat().st_size == st.st_size and one_source.stat().st_mtime_ns == st.st_mtime_ns
    new = buildcache.build_key()
    assert new != key
    assert new == buildcache._key_of(buildcache._key_header(), [one_source])


def test_a_source_edited_just_now_is_hashed_every_time(one_source, tmp_path, monkeypatch):
    monkeypatch.setattr(buildcache, "RACY_S", 2.0)
    one_source.write_text("A = 3\n")                       # changed now: inside the racy window
    key = buildcache.build_key()
    assert _memo_files(tmp_path) == []                     # not remembered
    calls = []
    real = buildcache._key_of
    monkeypatch.setattr(buildcache, "_key_of", lambda *a: calls.append(1) or real(*a))
    assert buildcache.build_key() == key and calls == [1]


def test_an_unwritable_cache_still_gives_the_key(one_source, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("TFCOSIM_CACHE", str(blocker / "cache"))   # below a file: cannot be created
    assert buildcache.build_key() == buildcache._key_of(buildcache._key_header(), [one_source])


def test_the_pythonfmu_version_is_read_without_importing_it():
    code = ("import sys\nfrom tfcosim.build.cache import _pythonfmu_version\n"
            "v = _pythonfmu_version()\nassert 'pythonfmu' not in sys.modules\n"
            "import pythonfmu\nassert v == pythonfmu.__version__, (v, pythonfmu.__version__)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=REPO)
    assert r.returncode == 0, r.stderr


# ------------------------------------------------------------------ git commit
def _git(root: Path, *args) -> str:
    return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, check=True,
                          env=dict(os.environ, GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@t",
                                   GIT_COMMITTER_NAME="t", GIT_COMMITTER_EMAIL="t@t")).stdout.strip()


@pytest.fixture
def repo(tmp_path):
    try:
        subprocess.run(["git", "--version"], capture_output=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("git is not installed")
    root = tmp_path / "repo"
    root.mkdir()
    _git(root, "init", "-q", "-b", "main")
    (root / "f").write_text("1\n")
    _git(root, "add", "f")
    _git(root, "commit", "-q", "-m", "one")
    return root


def _commit_without_git(root: Path, monkeypatch):
    """:func:`buildcache.git_commit` with every process start failing the test."""
    with monkeypatch.context() as m:
        m.setattr(subprocess, "run", lambda *a, **k: pytest.fail("a git process was started"))
        return buildcache.git_commit(root)


def test_the_git_commit_is_read_from_dot_git_as_git_reports_it(repo, tmp_path, monkeypatch):
    first = _git(repo, "rev-parse", "--short", "HEAD")
    assert _commit_without_git(repo, monkeypatch) == first
    # the same through packed refs, after a new commit, on a detached HEAD, in a linked work tree
    _git(repo, "pack-refs", "--all")
    assert not (repo / ".git" / "refs" / "heads" / "main").exists()
    assert _commit_without_git(repo, monkeypatch) == first
    (repo / "f").write_text("2\n")
    _git(repo, "commit", "-q", "-am", "two")
    second = _git(repo, "rev-parse", "--short", "HEAD")
    assert second != first and _commit_without_git(repo, monkeypatch) == second
    _git(repo, "checkout", "-q", "--detach", "HEAD~1")
    assert _commit_without_git(repo, monkeypatch) == first
    wt = tmp_path / "wt"
    _git(repo, "worktree", "add", "-q", "-b", "side", str(wt), "main")
    assert (wt / ".git").is_file()
    assert _commit_without_git(wt, monkeypatch) == second
    assert buildcache.build_info(Path("x") / "build-abc" / "t.ssp")["key"] == "abc"


def test_an_unusual_dot_git_falls_back_to_git_itself(repo, monkeypatch):
    expected = _git(repo, "rev-parse", "--short", "HEAD")
    head = repo / ".git" / "HEAD"
    monkeypatch.setattr(buildcache, "_read_head", lambda d: None)    # e.g. a reftable repository
    assert buildcache.git_commit(repo) == expected
    assert head.is_file()
