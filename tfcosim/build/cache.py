"""Where ``tfcosim run`` finds its FMUs and SSP: a per-user build cache keyed
by a hash of every source that goes into them, rebuilt automatically when a
source changed (the same build wherever the command runs).

The cache folder itself and the unpacked FMUs in it are
:mod:`tfcosim.util.cache` (the co-simulation core uses them too).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Dict, List, Optional

from ..util.cache import cache_dir
from ..util.errors import BadInput

__all__ = ["build_sources", "build_key", "default_ssp_path", "ensure_built", "build_info", "git_commit",
           "BuildInputError"]

class BuildInputError(BadInput):
    """The build cannot be made or found (a missing ``--ssp``, an unwritable
    build folder): bad input, one line."""


def _walk(root: Path, suffixes) -> List[Path]:
    """The files under ``root`` ending in one of ``suffixes``, sorted, outside
    ``__pycache__`` (``os.scandir``: 2 ms here where ``Path.rglob`` took 13-18 ms)."""
    out: List[Path] = []
    stack = [str(root)]
    while stack:
        try:
            entries = os.scandir(stack.pop())
        except OSError:
            continue
        with entries:
            for e in entries:
                if e.is_dir():                    # a linked folder too, as ``rglob`` did
                    if e.name != "__pycache__":
                        stack.append(e.path)
                elif e.name.endswith(suffixes) and e.is_file():
                    out.append(Path(e.path))
    return sorted(out)


def build_sources() -> List[Path]:
    """Every file that goes into the FMUs and the SSP (see :func:`build_key`)."""
    from .. import ssp as sspmod
    from ..util.paths import FMU_WRAPPERS, PHYSICS, package_dir
    here = Path(__file__).resolve().parent          # tfcosim/build
    files = []
    for pkg in (package_dir(PHYSICS), package_dir(FMU_WRAPPERS)):
        files += _walk(pkg, (".py", ".asc", ".nc", ".bag"))
    files += _walk(Path(sspmod.SOURCE_DIR), (".ssd", ".ssv", ".py"))
    files += [here / n for n in ("builder.py", "modeldesc.py", "archive.py", "launcher.py") if (here / n).is_file()]
    files += sorted((here.parent / "ssp").glob("*.py"))
    files += _walk(here.parent, (".c", ".h"))
    return files


def _pythonfmu_version() -> Optional[str]:
    """pythonfmu's version string, read from its ``_version.py`` without
    importing the package (its ``__init__`` loads the FMU builder: ~40 ms);
    an import where the file is not found."""
    import importlib.util
    import re
    try:
        spec = importlib.util.find_spec("pythonfmu")
        for where in (spec.submodule_search_locations or []) if spec else []:
            f = Path(where) / "_version.py"
            if f.is_file():
                m = re.search(r"""^__version__\s*=\s*['"]([^'"]+)['"]""", f.read_text(), re.M)
                if m:
                    return m.group(1)
        import pythonfmu
        return pythonfmu.__version__
    except Exception:  # noqa: BLE001 - no pythonfmu: the key leaves it out, as before
        return None


def _key_header() -> bytes:
    """What goes into the key besides the sources: the pythonfmu version and the interpreter."""
    import platform
    v = _pythonfmu_version()
    head = f"pythonfmu {v}\n" if v is not None else ""
    # the interpreter too: an FMU built here names it for non-Python hosts
    return (head + f"python {platform.python_version()} {sys.executable}\n").encode()


def _key_of(header: bytes, files: List[Path]) -> str:
    import hashlib
    h = hashlib.sha256(header)
    for p in files:
        h.update(p.name.encode() + b"\0")
        try:
            h.update(p.read_bytes())
        except OSError:
            h.update(b"<missing>")
    return h.hexdigest()[:16]


#: a source modified less than this long before its stamp was recorded is hashed
#: again at every call (file times have a coarse granularity: an edit in the same
#: tick would otherwise keep size and times; git's "racy" rule)
RACY_S = 2.0


def build_key() -> str:
    """Hash of the build inputs: the sources of :func:`build_sources` (names
    and contents), the pythonfmu version, the Python version and interpreter. A changed
    source gives a new key, hence a fresh build.

    The key is remembered in the cache (``<cache>/keys/``) with a stamp of
    every source's path, size, inode, modification and change time (the
    change time cannot be set back, so any write to a source changes the
    stamp); while the stamp holds, the sources are not read again. A source
    changed within :data:`RACY_S` of the recording is never trusted to its
    stamp."""
    import hashlib
    import json
    import time
    header = _key_header()
    files = build_sources()
    stamp = hashlib.sha256(header)
    newest = 0
    for p in files:
        try:
            st = p.stat()
            stamp.update(f"{p}\0{st.st_size}\0{st.st_ino}\0{st.st_mtime_ns}\0{st.st_ctime_ns}\n".encode())
            newest = max(newest, st.st_mtime_ns, st.st_ctime_ns)
        except OSError:
            stamp.update(f"{p}\0<missing>\n".encode())
    stamp = stamp.hexdigest()
    root = str(Path(__file__).resolve().parents[2])
    # one record per source tree and interpreter (the console script and ``python -m`` may
    # name different executables, hence different keys: they must not evict each other)
    record = hashlib.sha256(root.encode() + b"\0" + header).hexdigest()[:16]
    memo = cache_dir() / "keys" / f"{record}.json"
    try:
        rec = json.loads(memo.read_text())
        if rec.get("stamp") == stamp and isinstance(rec.get("key"), str):
            return rec["key"]
    except (OSError, ValueError, AttributeError):
        pass
    key = _key_of(header, files)
    if newest < (time.time() - RACY_S) * 1e9:      # every source older than the racy window
        try:
            from ..util.files import atomic_write
            atomic_write(memo, lambda f: json.dump({"stamp": stamp, "key": key, "sources": root}, f))
        except OSError:
            pass                                   # a read-only cache: hash every time
    return key


def default_ssp_path() -> Path:
    """The SSP ``tfcosim run`` uses without ``--ssp``: in the per-user cache,
    in a folder named by :func:`build_key` (the same wherever the command
    runs; rebuilt when a source changed)."""
    return cache_dir() / f"build-{build_key()}" / "terrain_following.ssp"


def ensure_built(ssp_path: Path, quiet: bool = True) -> Path:
    """Build the FMUs and the SSP if ``ssp_path`` is the default and missing;
    after a new build, prune the cache to its size bound
    (:func:`tfcosim.build.prune.auto_prune`)."""
    if ssp_path.exists():
        if ssp_path.parent.parent == cache_dir():
            from .prune import touch
            touch(ssp_path.parent)             # last use of a cached build
        return ssp_path
    if ssp_path.resolve() != default_ssp_path().resolve():
        raise BuildInputError(f"--ssp {ssp_path}: no such file")
    from .builder import build_all
    if not quiet:
        print(f"building the FMUs and the SSP into {ssp_path.parent} (sources changed or first run)",
              file=sys.stderr)
    try:
        build_all(ssp_path.parent, quiet=True)
    except OSError as e:
        raise BuildInputError(f"cannot build into {ssp_path.parent} ({e.strerror or e}); "
                       "set TFCOSIM_CACHE to a writable folder") from None
    from .prune import auto_prune
    auto_prune()
    return ssp_path


def build_info(ssp_path: Path) -> Dict[str, Optional[str]]:
    """What the run was built from: the cache key (default SSP) and the git
    commit of the sources when they are a git checkout (:func:`git_commit`)."""
    info: Dict[str, Optional[str]] = {"key": None, "git_commit": None}
    name = Path(ssp_path).parent.name
    if name.startswith("build-"):
        info["key"] = name[len("build-"):]
    root = Path(__file__).resolve().parents[2]
    if (root / ".git").exists():
        info["git_commit"] = git_commit(root)
    return info


#: hex digits of :func:`git_commit` (git's own default abbreviation in a repository this size)
COMMIT_DIGITS = 7


def git_commit(root: Path) -> Optional[str]:
    """The commit checked out in the git work tree ``root``, abbreviated to
    :data:`COMMIT_DIGITS`: read from ``.git`` itself (HEAD, the ref's file or
    ``packed-refs``; a linked work tree's ``gitdir``/``commondir``), which costs
    no process; ``git rev-parse --short HEAD`` where that layout is not found.
    None when neither answers."""
    try:
        sha = _read_head(Path(root) / ".git")
        if sha is not None:
            return sha[:COMMIT_DIGITS]
    except (OSError, ValueError):
        pass
    import subprocess
    try:
        r = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                           text=True, timeout=5)
        return r.stdout.strip() if r.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def _read_head(dot_git: Path) -> Optional[str]:
    """The full commit id HEAD names in ``dot_git`` (a folder, or a linked work
    tree's ``gitdir:`` file), None where the layout is not the plain one."""
    import re
    full = re.compile(r"^[0-9a-f]{40}$")
    gitdir = dot_git
    if dot_git.is_file():
        text = dot_git.read_text().strip()
        if not text.startswith("gitdir:"):
            return None
        gitdir = (dot_git.parent / text[len("gitdir:"):].strip()).resolve()
    common = gitdir
    if (gitdir / "commondir").is_file():
        common = (gitdir / (gitdir / "commondir").read_text().strip()).resolve()
    head = (gitdir / "HEAD").read_text().strip()
    for _ in range(5):                       # a symbolic ref may name another one
        if full.match(head):
            return head
        if not head.startswith("ref:"):
            return None
        ref = head[len("ref:"):].strip()
        if not ref.startswith("refs/") or ".." in ref:
            return None
        for base in (gitdir, common):
            f = base / ref
            if f.is_file():
                head = f.read_text().strip()
                break
        else:
            packed = common / "packed-refs"
            if not packed.is_file():
                return None
            for line in packed.read_text().splitlines():
                parts = line.split()
                if len(parts) == 2 and parts[1] == ref and full.match(parts[0]):
                    return parts[0]
            return None
    return None
