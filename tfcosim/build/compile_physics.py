"""Compiles the physics modules written for Cython's pure-Python mode
(:data:`components._compiled.COMPILED_MODULES`, each named there once) into
extension modules in ``components/_compiled/``, where
:func:`components._compiled.load` finds them.

Called by ``tfcosim build`` (so by the first ``tfcosim run`` after a change);
the FMUs bundle the compiled copies (``resources/tfcosim_components/_compiled``).
Needs Cython (a dependency of the package) and the system C compiler
(``$CC``, else ``cc``); without either, or when the package folder is not
writable, the Python sources run (the same numbers, slower) and the build
says so once on stderr. Compiler flags: ``-O2`` without fast-math and with
``-ffp-contract=off``, so every floating-point operation is the one the
Python source performs (no fused multiply-add); no debug information and the
file name fixed during compilation, so the same source gives the same bytes.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import Dict, List, Optional

from tfcosim_physics import _compiled

from ..util.ccompiler import compiler, compiler_name

__all__ = ["unavailable", "compile_module", "ensure_compiled", "compiled_files"]

COMPONENTS_DIR = Path(_compiled.__file__).resolve().parent
_CFLAGS = ("-O2", "-fPIC", "-shared", "-fwrapv", "-fno-strict-aliasing", "-ffp-contract=off",
           "-DNDEBUG", "-g0", "-s")
_warned = False


def unavailable() -> Optional[str]:
    """None if the physics can be compiled here, else why not (one phrase)."""
    try:
        import Cython  # noqa: F401
    except ImportError:
        return "Cython is not installed"
    if compiler() is None:
        return f"no C compiler ({compiler_name()} not found)"
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file():
        return "the Python headers (Python.h) are missing"
    return None


def compile_module(name: str, package_dir: Path = COMPONENTS_DIR) -> Path:
    """Compile module ``name`` (dotted, below the package in ``package_dir``)
    unless its compiled copy exists; returns the copy's path. Raises RuntimeError with the reason when it
    cannot be compiled. The copy appears atomically (written beside its final
    place, then renamed), so parallel builds and runs never see half a file."""
    out = _compiled.compiled_path(name, package_dir)
    if out.is_file():
        return out
    reason = unavailable()
    if reason is not None:
        raise RuntimeError(reason)
    parts = ["components", *name.split(".")]       # compiled as components.<name>
    leaf = parts[-1]
    rel = "/".join(parts) + ".py"
    with tempfile.TemporaryDirectory(prefix="tfcosim-physics-") as tmp:
        pkg = Path(tmp)
        for part in parts[:-1]:
            pkg = pkg / part
            pkg.mkdir()
            (pkg / "__init__.py").write_bytes(b"")
        shutil.copyfile(_compiled.source_path(name, package_dir), Path(tmp, rel))
        _run([sys.executable, "-m", "cython", "-3", "--fast-fail", rel, "-o", f"{leaf}.c"],
             tmp, f"cythonizing {rel}")
        so = f"{leaf}{_compiled.ext_suffix()}"
        _run([*compiler(), *_CFLAGS, "-I", sysconfig.get_paths()["include"], "-o", so, f"{leaf}.c"],
             tmp, f"compiling {leaf}.c")
        out.parent.mkdir(parents=True, exist_ok=True)
        part = out.with_name(f".{out.name}.{os.getpid()}.part")
        shutil.copyfile(Path(tmp, so), part)
        os.replace(part, out)
    return out


def _run(cmd: List[str], cwd: str, what: str) -> None:
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        last = (r.stderr or r.stdout).strip().splitlines()[-1:] or ["no output"]
        raise RuntimeError(f"{what} failed: {last[0]}")


def ensure_compiled(package_dir: Path = COMPONENTS_DIR) -> Dict[str, Path]:
    """Every module of :data:`~components._compiled.COMPILED_MODULES` compiled
    (name -> path); on failure says why once on stderr and returns those that
    exist (possibly none): the Python sources run instead."""
    done: Dict[str, Path] = {}
    for name in _compiled.COMPILED_MODULES:
        try:
            done[name] = compile_module(name, package_dir)
        except (RuntimeError, OSError) as e:
            _warn_once(str(e))
    return done


def compiled_files(prefix: str, package_dir: Path = COMPONENTS_DIR) -> Dict[str, bytes]:
    """The compiled copies as FMU archive members under ``prefix`` (the
    bundled physics package's folder), compiling them first if needed."""
    out = {}
    for path in ensure_compiled(package_dir).values():
        rel = path.relative_to(package_dir).as_posix()
        out[f"{prefix}/{rel}"] = path.read_bytes()
    return out


def _warn_once(reason: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        print(f"tfcosim build: {reason}: the physics runs as Python source (the same numbers, "
              "several times slower); see docs/performance.md", file=sys.stderr)
