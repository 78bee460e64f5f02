"""Where ``tfcosim run`` finds its FMUs and SSP: a per-user build cache keyed
by a hash of every source that goes into them, rebuilt automatically when a
source changed (the same build wherever the command runs).

The same cache holds our FMUs unpacked (:func:`unpacked_fmu`): each FMU
file once, in a folder named by a hash of its bytes, with the bytecode of
its Python sources compiled in. Loading an FMU from there costs no
extraction and no compilation, in every run and every Monte Carlo worker;
a rebuilt FMU has other bytes, hence another folder.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Dict, List, Optional

from .runconfig import RunError

__all__ = ["build_sources", "build_key", "cache_dir", "default_ssp_path", "ensure_built", "build_info",
           "UNPACKED_DIR", "fmu_digest", "unpacked_fmu"]

#: folder of :func:`cache_dir` holding the unpacked FMUs (``<stem>-<digest>/``)
UNPACKED_DIR = "unpacked"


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
    try:     # the module's own version string: the FMUs import it in this process anyway
        import pythonfmu
        h.update(f"pythonfmu {pythonfmu.__version__}\n".encode())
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


def fmu_digest(data: bytes) -> str:
    """The key of an FMU's unpacked folder: an 80-bit BLAKE2b digest (20 hex
    digits) of the FMU file's bytes (the content, not its name or date;
    BLAKE2b: about 1 ms for one of our FMUs here, SHA-256 1.5 ms)."""
    import hashlib
    return hashlib.blake2b(data, digest_size=10).hexdigest()


def unpacked_fmu(fmu_path: Path) -> Optional[Path]:
    """The FMU ``fmu_path`` unpacked in the cache (``<cache>/unpacked/<stem>-<digest>/``),
    made at the first call for these bytes; None when the cache cannot be
    written (the caller then unpacks a temporary copy).

    Made atomically: the archive is unpacked into a temporary folder beside
    the final one, its Python sources compiled (``compileall``: the
    bytecode persists even where ``PYTHONDONTWRITEBYTECODE`` is set), then
    the folder is renamed; a process that loses the race to a parallel one
    (another run, another dask worker) removes its copy and uses the
    winner's. A folder under its final name is complete, and it is only
    read afterwards: nothing deletes it when an instance is freed.
    """
    import shutil
    import tempfile
    fmu_path = Path(fmu_path)
    try:
        data = fmu_path.read_bytes()
    except OSError:
        return None
    stem = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in fmu_path.stem)[:60] or "fmu"
    root = cache_dir() / UNPACKED_DIR
    final = root / f"{stem}-{fmu_digest(data)}"
    if (final / "modelDescription.xml").is_file():
        return final
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=root))
    except OSError:
        return None
    try:
        from fmpy import extract
        extract(str(fmu_path), tmp)
        _compile_sources(tmp / "resources", final / "resources")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)      # mkdtemp made it 0700; an ordinary folder like the builds
        os.rename(tmp, final)
    except Exception:  # noqa: BLE001 - lost the race, disk full, unreadable archive: no cached copy
        shutil.rmtree(tmp, ignore_errors=True)
        return final if (final / "modelDescription.xml").is_file() else None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def _compile_sources(folder: Path, named: Path) -> None:
    """Bytecode of every ``.py`` file under ``folder`` (this interpreter's
    ``__pycache__`` names and optimisation level), its code objects naming
    the files as they will be found: under ``named``."""
    import compileall
    if folder.is_dir():
        compileall.compile_dir(str(folder), ddir=str(named), quiet=2, workers=1)
