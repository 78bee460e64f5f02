"""The C launcher in front of pythonfmu's runtime (``binaries/linux64``).

pythonfmu's FMI library calls the Python C API without linking libpython,
so a host that does not run Python cannot load it, and its teardown writes
into freed memory at process exit (``tfcosim/build/data/fmu_launcher.c`` explains
both); it also answers ``fmi2GetReal``/``fmi2SetReal`` in C from the values
the Python slave shares with it (``fmus/_share.py``). :func:`apply` turns the
Linux part of an FMU's file table into::

    binaries/linux64/<id>.so             the launcher, compiled here
    binaries/linux64/<id>.pythonfmu.so   pythonfmu's library, unchanged
    binaries/linux64/<id>.python.cfg     the interpreter to start in a host
                                         without Python (machine paths)

FMI 3 builds (:mod:`tfcosim.build.fmi3`, pythonfmu3, whose runtime has the same
two problems) get the same treatment in ``binaries/x86_64-linux/``, with the
launcher compiled with ``-DTFCOSIM_FMI3`` (it then forwards the fmi3*
functions).

The launcher is compiled with the system C compiler (``$CC``, else ``cc``)
against the FMI 2 headers that fmpy ships; it needs no Python headers. The
build is deterministic (no debug info, stripped, compiled under a fixed file
name), so the same sources give the same bytes. The ``.python.cfg`` file
holds the paths of the building interpreter; it is left out of the GUID
(:data:`GUID_EXCLUDED`), so the GUID does not depend on where Python lives.

Without a C compiler, without fmpy's headers or without a shared libpython
the FMU keeps pythonfmu's library as ``<id>.so`` (it then runs in Python
hosts only); :func:`apply` says so once per process on stderr.
"""
from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import Dict, Optional, Tuple

from ..util.ccompiler import compiler, compiler_name

__all__ = ["ENV_PYTHON", "SOURCE", "SOURCES", "GUID_EXCLUDED", "unavailable", "compile_launcher",
           "python_config", "apply"]

#: environment variable that points an FMU at another interpreter at run time
ENV_PYTHON = "TFCOSIM_FMU_PYTHON"
#: the launcher's C source (package data); it includes the FMI 2 or FMI 3 part
SOURCE = Path(__file__).resolve().parent / "data" / "fmu_launcher.c"
#: every file of the launcher's source, compiled as one translation unit
SOURCES = (SOURCE, SOURCE.with_name("fmu_launcher_fmi2.c"), SOURCE.with_name("fmu_launcher_fmi3.c"))
#: suffix of the archive members that hold machine paths and stay out of the GUID
GUID_EXCLUDED = ".python.cfg"

_CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-s")
_warned = False


def _fmi2_headers() -> Optional[Path]:
    try:
        import fmpy
    except ImportError:
        return None
    d = Path(fmpy.__file__).resolve().parent / "c-code"
    return d if (d / "fmi2Functions.h").is_file() else None


def _libpython() -> Optional[Path]:
    """The shared libpython of the running interpreter, if it has one."""
    libdir, name = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    if not libdir or not name or not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        # a static interpreter (Debian's python3) may still have the library installed
        name = name or f"libpython{sysconfig.get_python_version()}.so.1.0"
        multiarch = sysconfig.get_config_var("MULTIARCH") or ""
        for d in filter(None, (libdir, os.path.join(sys.base_prefix, "lib", multiarch),
                               os.path.join(sys.base_prefix, "lib"))):
            if os.path.isfile(os.path.join(d, name)):
                return Path(d, name)
        return None
    p = Path(libdir, name)
    return p if p.is_file() else None


def unavailable() -> Optional[str]:
    """None if launchers can be built here, else why not (one phrase)."""
    if not sys.platform.startswith("linux"):
        return f"the launcher is Linux only (this is {sys.platform})"
    if compiler() is None:
        return f"no C compiler ({compiler_name()} not found)"
    if _fmi2_headers() is None:
        return "fmpy's FMI 2 headers (fmpy/c-code) are missing"
    if _libpython() is None:
        return "this Python has no shared libpython"
    return None


#: FMI version -> (platform folder of the Linux binary, extra compiler flags)
_VARIANTS = {2: ("linux64", ()), 3: ("x86_64-linux", ("-DTFCOSIM_FMI3",))}


@functools.lru_cache(maxsize=None)
def compile_launcher(fmi_version: int = 2) -> bytes:
    """The launcher library for FMI 2 or 3 (compiled once per process)."""
    cc = compiler()
    if cc is None:
        raise RuntimeError(unavailable())
    with tempfile.TemporaryDirectory(prefix="tfcosim-launcher-") as tmp:
        for src in SOURCES:
            shutil.copyfile(src, os.path.join(tmp, src.name))
        cmd = [*cc, *_CFLAGS, *_VARIANTS[fmi_version][1], "-I", str(_fmi2_headers()),
               "-o", "launcher.so", "fmu_launcher.c",
               "-ldl", "-lpthread"]
        r = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"compiling the FMU launcher failed ({' '.join(cmd)}): "
                               f"{(r.stderr or r.stdout).strip().splitlines()[-1:]}")
        return Path(tmp, "launcher.so").read_bytes()


def python_config() -> bytes:
    """Contents of ``<id>.python.cfg``: the interpreter that builds the FMU."""
    return (f"# Python started by the FMU's <id>.so in a host without Python;\n"
            f"# {ENV_PYTHON}=/path/to/bin/python overrides it.\n"
            f"executable={sys.executable}\n"
            f"libpython={_libpython()}\n").encode()


def _warn_once(reason: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        print(f"tfcosim build: {reason}: the FMUs carry pythonfmu's plain runtime and load only in "
              "hosts that run Python (fmpy, libcosimpy, ecospy); see README, "
              "'Use the FMUs in another tool'", file=sys.stderr)


def apply(model_identifier: str, files: Dict[str, bytes],
          fmi_version: int = 2) -> Tuple[Dict[str, bytes], bool]:
    """``files`` with the launcher in front of pythonfmu's (``fmi_version``
    3: pythonfmu3's) Linux library; returns ``(files, used)``. Without the
    means to build it (see :func:`unavailable`) the table is returned
    unchanged and ``used`` is False."""
    platform = _VARIANTS[fmi_version][0]
    so = f"binaries/{platform}/{model_identifier}.so"
    if so not in files:
        return files, False
    reason = unavailable()
    if reason is None:
        try:
            launcher = compile_launcher(fmi_version)
        except (RuntimeError, OSError) as exc:
            reason = str(exc)
    if reason is not None:
        _warn_once(reason)
        return files, False
    out = dict(files)
    out[f"binaries/{platform}/{model_identifier}.pythonfmu.so"] = out.pop(so)
    out[so] = launcher
    out[f"binaries/{platform}/{model_identifier}{GUID_EXCLUDED}"] = python_config()
    return out, True
