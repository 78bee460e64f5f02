"""`tfcosim cache list|prune` on a temporary TFCOSIM_CACHE: entries with their
size and last use, the least recently used removed first down to the bound,
never the build in use nor an entry used seconds ago, two prunes at once."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tfcosim.build import prune as cp

DAY = 86400.0


def _entry(path: Path, size: int, age_s: float, now: float) -> Path:
    """A folder holding one file of ``size`` bytes, last used ``age_s`` ago."""
    path.mkdir(parents=True)
    (path / "blob").write_bytes(b"x" * size)
    os.utime(path, (now - age_s, now - age_s))
    return path


@pytest.fixture
def cache(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("TFCOSIM_CACHE", str(root))
    now = time.time()
    from tfcosim.build.cache import build_key
    current = _entry(root / f"build-{build_key()}", 5000, 30 * DAY, now)      # the oldest, but in use
    _entry(root / "build-aaaaaaaaaaaaaaaa", 4000, 20 * DAY, now)
    _entry(root / "build-bbbbbbbbbbbbbbbb", 3000, 10 * DAY, now)
    _entry(root / "unpacked" / "AuvDynamics-0123456789abcdef0123", 2000, 5 * DAY, now)
    _entry(root / "build-cccccccccccccccc", 1000, 2.0, now)                    # used 2 s ago: in use elsewhere
    _entry(root / "unpacked" / ".Stale-1.xyz.tmp", 700, 2 * DAY, now)         # an unpacking that died
    _entry(root / "unpacked" / ".Busy-2.xyz.tmp", 600, 60.0, now)             # one in progress
    return root, current, now


def test_list_shows_every_entry_with_size_and_last_use(cache):
    root, current, now = cache
    ents = cp.entries(root)
    by_name = {e.name: e for e in ents}
    assert by_name[current.name].in_use and by_name[current.name].size == 5000
    assert by_name["unpacked/AuvDynamics-0123456789abcdef0123"].kind == "unpacked"
    assert by_name["unpacked/.Stale-1.xyz.tmp"].kind == "temporary"
    assert by_name["build-aaaaaaaaaaaaaaaa"].last_use == pytest.approx(now - 20 * DAY, abs=1.0)
    assert [e.last_use for e in ents] == sorted(e.last_use for e in ents)
    r = subprocess.run([sys.executable, "-m", "tfcosim", "cache", "list"], capture_output=True, text=True,
                       timeout=120, env=os.environ.copy())
    assert r.returncode == 0, r.stderr
    assert any(line.startswith("build ") and current.name in line and "(in use)" in line
               for line in r.stdout.splitlines())
    assert "build-aaaaaaaaaaaaaaaa" in r.stdout and "20 d ago" in r.stdout
    assert f"entries in {root}" in r.stdout.splitlines()[-1]


def test_prune_removes_the_oldest_first_down_to_the_bound_and_keeps_what_is_in_use(cache):
    root, current, now = cache
    total = sum(e.size for e in cp.entries(root))
    removed, kept = cp.prune(total - 4500, root, dry_run=True, now=now)
    # oldest first: 4000 B are not enough, 4000 + 3000 are; the stale temporary folder goes in any case
    assert [e.name for e in removed] == ["build-aaaaaaaaaaaaaaaa", "build-bbbbbbbbbbbbbbbb",
                                         "unpacked/.Stale-1.xyz.tmp"]
    assert (root / "build-aaaaaaaaaaaaaaaa").is_dir()                  # a dry run removes nothing
    removed, kept = cp.prune(0, root, now=now)                         # as small as it gets
    names = {e.name for e in kept}
    assert current.name in names and "build-cccccccccccccccc" in names and "unpacked/.Busy-2.xyz.tmp" in names
    assert not (root / "build-aaaaaaaaaaaaaaaa").exists() and not (root / "unpacked" / ".Stale-1.xyz.tmp").exists()
    assert sorted(p.name for p in root.iterdir() if p.name.startswith(".")) == []     # no graves left
    assert (current / "blob").stat().st_size == 5000


def test_two_prunes_at_once_remove_each_entry_once(cache):
    root, current, now = cache
    procs = [subprocess.Popen([sys.executable, "-m", "tfcosim", "cache", "prune", "--max-size", "0"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
             for _ in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    lines = [ln.split()[1] for out, _ in outs for ln in out.splitlines() if ln.startswith("removed ") and " entries, " not in ln]
    assert sorted(lines) == sorted(set(lines))                                    # never twice
    assert set(lines) == {"build-aaaaaaaaaaaaaaaa", "build-bbbbbbbbbbbbbbbb",
                          "unpacked/AuvDynamics-0123456789abcdef0123", "unpacked/.Stale-1.xyz.tmp"}
    assert current.is_dir() and (root / "build-cccccccccccccccc").is_dir()


def test_a_removal_in_progress_is_left_to_its_prune_and_a_cut_short_one_is_removed(tmp_path):
    # a rename keeps the entry's old time: the owner's process, alive or gone, tells them apart
    now = time.time()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    alive = _entry(tmp_path / f".build-dddddddddddddddd.{os.getppid()}.deleting", 100, 2 * DAY, now)
    cut = _entry(tmp_path / f".build-eeeeeeeeeeeeeeee.{dead.pid}.deleting", 100, 2 * DAY, now)
    removed, kept = cp.prune(0, root=tmp_path, now=now)
    assert [e.path for e in removed] == [cut] and not cut.exists()
    assert alive.exists() and alive in [e.path for e in kept]


@pytest.mark.parametrize("text, n", [("2G", 2 * 1024 ** 3), ("500M", 500 * 1024 ** 2), ("1.5kb", 1536),
                                     ("800000", 800000)])
def test_sizes(text, n):
    assert cp.parse_size(text) == n


def test_a_bad_size_is_one_line_exit_2(cache):
    r = subprocess.run([sys.executable, "-m", "tfcosim", "cache", "prune", "--max-size", "lots"],
                       capture_output=True, text=True, timeout=120, env=os.environ.copy())
    assert r.returncode == 2 and r.stderr.strip() == ("tfcosim cache: --max-size 'lots': expected a size such "
                                                      "as 2G, 500M or 800000 (bytes)")
    assert (cache[0] / "build-aaaaaaaaaaaaaaaa").is_dir()


def test_loading_a_cached_fmu_marks_it_and_its_build_used(tmp_path, monkeypatch):
    from tfcosim.util.cache import fmu_digest, unpacked_fmu
    root = tmp_path / "cache"
    monkeypatch.setenv("TFCOSIM_CACHE", str(root))
    fmu = root / "build-dddddddddddddddd" / "fmus" / "Thing.fmu"
    fmu.parent.mkdir(parents=True)
    fmu.write_bytes(b"not really an archive")
    final = root / "unpacked" / f"Thing-{fmu_digest(fmu.read_bytes())}"
    final.mkdir(parents=True)
    (final / "modelDescription.xml").write_text("<fmiModelDescription/>")
    old = time.time() - 5 * DAY
    for p in (final, fmu.parent.parent):
        os.utime(p, (old, old))
    assert unpacked_fmu(fmu) == final
    assert final.stat().st_mtime > old + DAY and fmu.parent.parent.stat().st_mtime > old + DAY


def test_a_new_build_prunes_the_cache_to_its_bound(tmp_path, monkeypatch):
    from tfcosim.build.cache import default_ssp_path, ensure_built
    root = tmp_path / "cache"
    monkeypatch.setenv("TFCOSIM_CACHE", str(root))
    monkeypatch.setenv(cp.ENV_MAX_SIZE, "1M")
    now = time.time()
    old = _entry(root / "build-eeeeeeeeeeeeeeee", 3 * 1024 ** 2, 3 * DAY, now)
    ssp = ensure_built(default_ssp_path())
    assert ssp.is_file() and not old.exists()
