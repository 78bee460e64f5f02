"""The compiled copy of a physics module, used only if it was built from the
module's exact source.

Seven modules of this package carry the hot loops of every simulation: the
vehicle's equations of motion with their RK4 step
(:mod:`components.vehicle.eom`), the depth controller's law
(:mod:`components.controller.law`), the sum of the paper's Gaussian seabed
features that the sounders' ray cast evaluates
(:mod:`components.seabed.gaussian_sum`), the seabed estimator's memory,
gate, fit and envelope (:mod:`components.extractor.fit`), the fit's
adaptive window (:mod:`components.extractor.window`), its slope-break test
(:mod:`components.extractor.kink`) and the paper
method's memory of hit points (:mod:`components.extractor.memory`). They are
written in Cython's
pure-Python mode: they run as ordinary Python, and ``tfcosim build`` also
compiles them with Cython and the system C compiler
(:mod:`tfcosim.build.compile_physics`) into::

    components/_compiled/<key>/<module><extension suffix>

``<key>`` is the SHA-256 of the module's source and the interpreter's ABI
(:func:`key`), so an edited source never runs a stale binary: it simply finds
no copy until the next build. The compiled code evaluates the same
expressions in the same order in IEEE double precision (compiled with
``-ffp-contract=off``), so both give the same numbers to the last bit
(``tests/components/test_compiled.py``). Inside an FMU the same layout sits in
``resources/tfcosim_components/_compiled``.

``TFCOSIM_PURE_PYTHON=1`` in the environment ignores every compiled copy.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import sys
import sysconfig
from pathlib import Path
from types import ModuleType
from typing import Dict

__all__ = ["COMPILED_MODULES", "key", "compiled_path", "load", "ENV_PURE"]

#: the modules of this package written for Cython's pure-Python mode (dotted, below the package)
COMPILED_MODULES = ("vehicle.eom", "controller.law", "seabed.gaussian_sum", "extractor.fit", "extractor.memory",
                    "extractor.window", "extractor.kink")
#: environment variable: set to 1 to run the Python sources only
ENV_PURE = "TFCOSIM_PURE_PYTHON"
#: bump when the compiler flags change (tfcosim/build/compile_physics.py)
FLAGS_VERSION = "1"

_HERE = Path(__file__).resolve().parent
_loaded: Dict[Path, ModuleType] = {}    # compiled copy -> its module (loaded once per process)


def ext_suffix() -> str:
    """The interpreter's extension-module suffix (``.cpython-311-x86_64-linux-gnu.so``)."""
    return sysconfig.get_config_var("EXT_SUFFIX") or importlib.machinery.EXTENSION_SUFFIXES[0]


def key(source: bytes) -> str:
    """Folder name of the compiled copy of ``source``: its SHA-256, the
    interpreter's ABI and the compiler-flag version (16 hex digits)."""
    h = hashlib.sha256(source)
    h.update(f"\0{ext_suffix()}\0{sys.implementation.cache_tag}\0{FLAGS_VERSION}".encode())
    return h.hexdigest()[:16]


def source_path(name: str, package_dir: Path = _HERE) -> Path:
    """The source of module ``name`` (dotted, below the package)."""
    return package_dir.joinpath(*name.split(".")[:-1], name.split(".")[-1] + ".py")


_paths: Dict[tuple, Path] = {}          # (source, its stat) -> compiled_path: hashed once per version


def compiled_path(name: str, package_dir: Path = _HERE) -> Path:
    """Where the compiled copy of module ``name`` of the package in
    ``package_dir`` is (or would be). The source is read and hashed once per
    process and version of the file (its size, inode, modification and
    change times: any write changes the change time), not on every call (an
    FMU loads its physics at every initialisation)."""
    src_path = source_path(name, package_dir)
    st = os.stat(src_path)
    memo = (str(src_path), st.st_size, st.st_ino, st.st_mtime_ns, st.st_ctime_ns)
    out = _paths.get(memo)
    if out is None:
        src = src_path.read_bytes()
        out = _paths[memo] = package_dir / "_compiled" / key(src) / f"{name.rsplit('.', 1)[-1]}{ext_suffix()}"
    return out


def load(package: str, name: str) -> ModuleType:
    """``<package>.<name>`` (``package``: this package, under whatever name it
    was imported; ``name`` dotted below it): the compiled copy when one exists
    for its current source (and :data:`ENV_PURE` is not set), else the Python
    module."""
    full = f"{package}.{name}"
    # the package's first search folder, not its __file__: inside FMUs the bundled package
    # is imported once per process and pointed at the current FMU's copy
    # (fmus/_base.py prefer_bundled_components); the first copy may be deleted by then
    pkg_dir = _resolved(sys.modules[package].__path__[0])
    if os.environ.get(ENV_PURE, "") not in ("", "0"):
        return _source(full, name, pkg_dir)
    try:
        path = compiled_path(name, pkg_dir)
    except OSError:
        return _source(full, name, pkg_dir)
    mod = _loaded.get(path)
    if mod is not None:
        return mod
    if not path.is_file():
        return _source(full, name, pkg_dir)     # looked for again next time: a build may add it
    spec = importlib.util.spec_from_file_location(full, path)
    prev = sys.modules.get(full)
    before = set(sys.modules)
    mod = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(mod)
    finally:
        # the extension registers itself in sys.modules, under this name and under the
        # name it was compiled as (components.<name>, also inside an FMU's
        # tfcosim_components): take both out again, so ``import <package>.<name>`` (and
        # ENV_PURE) always means the Python source, and an FMU's copy never stands in
        # for the source tree's module
        for k in set(sys.modules) - before:
            if sys.modules.get(k) is mod:
                del sys.modules[k]
        if prev is None:
            sys.modules.pop(full, None)
        else:
            sys.modules[full] = prev
    _loaded[path] = mod
    return mod


_dirs: Dict[str, Path] = {}


def _resolved(folder: str) -> Path:
    """``Path(folder).resolve()``, once per folder name and process."""
    out = _dirs.get(folder)
    if out is None:
        out = _dirs[folder] = Path(folder).resolve()
    return out


def _source(full: str, name: str, pkg_dir: Path) -> ModuleType:
    """The Python module ``full``: imported, or (a subpackage imported from a
    folder that is gone, as in an FMU host) loaded from ``pkg_dir``."""
    mod = sys.modules.get(full)
    if mod is not None:
        return mod
    try:
        return importlib.import_module(full)
    except ImportError:
        spec = importlib.util.spec_from_file_location(full, source_path(name, pkg_dir))
        mod = importlib.util.module_from_spec(spec)
        sys.modules[full] = mod
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            del sys.modules[full]
            raise
        return mod
