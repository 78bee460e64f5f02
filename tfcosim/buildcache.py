"""Where ``tfcosim run`` finds its FMUs and SSP: a per-user build cache keyed
by a hash of every source that goes into them, rebuilt automatically when a
source changed (the same build wherever the command runs)."""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Dict, List, Optional

from .runconfig import RunError

__all__ = ["build_sources", "build_key", "cache_dir", "default_ssp_path", "ensure_built", "build_info"]


def build_sources() -> List[Path]:
    """Every file that goes into the FMUs and the SSP (see :func:`build_key`)."""
    from . import ssp as sspmod
    here = Path(__file__).resolve().parent
    files = []
    # the sibling packages of this one (a checkout and an installed tree alike), not
    # whatever ``import components`` finds now: a third-party FMU run in this process
    # may have put its own bundled ``components`` package in the module cache
    for pkg in (here.parent / "components", here.parent / "fmus"):
        files += sorted(p for p in pkg.rglob("*") if p.is_file() and p.suffix in (".py", ".asc", ".nc", ".bag")
                        and "__pycache__" not in p.parts)
    src = Path(sspmod.SOURCE_DIR)
    files += sorted(p for p in src.rglob("*") if p.is_file() and p.suffix in (".ssd", ".ssv", ".py")
                    and "__pycache__" not in p.parts)
    files += [here / n for n in ("build.py", "modeldesc.py", "archive.py", "launcher.py") if (here / n).is_file()]
    files += sorted((here / "ssp").glob("*.py"))
    files += sorted(p for p in here.rglob("*") if p.suffix in (".c", ".h") and p.is_file())
    return files


def build_key() -> str:
    """Hash of the build inputs: the sources of :func:`build_sources` (names
    and contents), the pythonfmu version, the Python version and interpreter. A changed
    source gives a new key, hence a fresh build."""
    import hashlib
    import platform
    h = hashlib.sha256()
    try:
        from importlib.metadata import version
        h.update(f"pythonfmu {version('pythonfmu')}\n".encode())
    except Exception:  # noqa: BLE001
        pass
    # the interpreter too: an FMU built here names it for non-Python hosts
    h.update(f"python {platform.python_version()} {sys.executable}\n".encode())
    for p in build_sources():
        h.update(p.name.encode() + b"\0")
        try:
            h.update(p.read_bytes())
        except OSError:
            h.update(b"<missing>")
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Per-user build cache: ``$TFCOSIM_CACHE``, else ``$XDG_CACHE_HOME/tfcosim``,
    else ``~/.cache/tfcosim``."""
    env = os.environ.get("TFCOSIM_CACHE")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tfcosim"


def default_ssp_path() -> Path:
    """The SSP ``tfcosim run`` uses without ``--ssp``: in the per-user cache,
    in a folder named by :func:`build_key` (the same wherever the command
    runs; rebuilt when a source changed)."""
    return cache_dir() / f"build-{build_key()}" / "terrain_following.ssp"


def ensure_built(ssp_path: Path, quiet: bool = True) -> Path:
    """Build the FMUs and the SSP if ``ssp_path`` is the default and missing."""
    if ssp_path.exists():
        return ssp_path
    if ssp_path.resolve() != default_ssp_path().resolve():
        raise RunError(f"--ssp {ssp_path}: no such file")
    from .build import build_all
    if not quiet:
        print(f"building the FMUs and the SSP into {ssp_path.parent} (sources changed or first run)",
              file=sys.stderr)
    try:
        build_all(ssp_path.parent, quiet=True)
    except OSError as e:
        raise RunError(f"cannot build into {ssp_path.parent} ({e.strerror or e}); "
                       "set TFCOSIM_CACHE to a writable folder") from None
    return ssp_path


def build_info(ssp_path: Path) -> Dict[str, Optional[str]]:
    """What the run was built from: the cache key (default SSP) and the git
    commit of the sources when they are a git checkout."""
    import subprocess
    info: Dict[str, Optional[str]] = {"key": None, "git_commit": None}
    name = Path(ssp_path).parent.name
    if name.startswith("build-"):
        info["key"] = name[len("build-"):]
    root = Path(__file__).resolve().parent.parent
    if (root / ".git").exists():
        try:
            r = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                               text=True, timeout=5)
            if r.returncode == 0:
                info["git_commit"] = r.stdout.strip()
        except (OSError, subprocess.SubprocessError):
            pass
    return info
