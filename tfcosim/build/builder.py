"""Build and validate the four FMUs (FMI 2.0 co-simulation, pythonfmu 0.7 runtime).

The archive is written here rather than by ``pythonfmu build`` so that it is
reproducible (sorted entries, fixed timestamps and permissions, no
generation date, content-derived GUID) and carries a complete
``modelDescription.xml`` (units, dependencies) written by
:mod:`tfcosim.build.modeldesc` from the wrapper's variable table.

Layout of ``<ModelIdentifier>.fmu``::

    modelDescription.xml
    binaries/linux64/<ModelIdentifier>.so     the launcher (tfcosim.build.launcher), or
                                              pythonfmu's C++ FMI runtime without a C compiler
    binaries/linux64/<ModelIdentifier>.pythonfmu.so   pythonfmu's runtime behind the launcher
    binaries/linux64/<ModelIdentifier>.python.cfg     the interpreter the launcher starts
                                              (not part of the GUID: machine paths)
    binaries/win64/<ModelIdentifier>.dll      (when the installed pythonfmu ships it)
    resources/slavemodule.txt                 name of the wrapper module
    resources/<wrapper module>.py             e.g. tfcosim_auv_dynamics.py
    resources/tfcosim_fmu_base.py             fmus/_base.py (TableSlave, the FMU runtime side)
    resources/tfcosim_fmu_vars.py             fmus/_vars.py (Var, the variable-table helpers)
    resources/tfcosim_fmu_share.py            fmus/_share.py (values shared with the launcher)
    resources/tfcosim_fmu_access.py           fmus/_access.py (get/set of the slave, phases)
    resources/tfcosim_components/...          the physics package (``components``)
    resources/tfcosim_components/_compiled/<key>/*.so   its compiled modules (those of
                                              COMPILED_MODULES; tfcosim.build.compile_physics), when
                                              Cython and a C compiler were available
    resources/pythonfmu/*.py                  pythonfmu's Python sources
    resources/<terrain files>                 SounderArray only, if given

The runtime inserts ``resources/`` at the front of ``sys.path`` and imports
the wrapper module, so the FMU does not need the project to be installed;
it needs a Python with numpy (the one the host process runs, or whose
libpython the host loads).
"""
from __future__ import annotations

import importlib
import os
from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Union

from tfcosim.build import compile_physics, launcher, modeldesc
from tfcosim.util.archive import write_zip

__all__ = ["FMU_MODULES", "BASE_MODULE", "VARS_MODULE", "SHARE_MODULE", "ACCESS_MODULE", "BuildError", "wrapper_class", "fmu_files",
           "archive_files", "guid_members", "entry_mode", "write_fmu", "build_fmu", "build_fmus",
           "build_all", "validate_fmus"]

PathLike = Union[str, os.PathLike]

#: model identifier -> wrapper module in ``fmus/`` (unique names: several FMUs
#: share one Python interpreter in a host process)
FMU_MODULES: Dict[str, str] = {
    "AuvDynamics": "tfcosim_auv_dynamics",
    "SounderArray": "tfcosim_sounder_array",
    "TerrainExtractor": "tfcosim_terrain_extractor",
    "BacksteppingController": "tfcosim_backstepping_controller",
}

#: module name of ``fmus/_base.py`` inside the FMU
BASE_MODULE = "tfcosim_fmu_base"
#: module name of ``fmus/_vars.py`` inside the FMU (imported under it by ``fmus/_base.py``)
VARS_MODULE = "tfcosim_fmu_vars"
#: module name of ``fmus/_share.py`` inside the FMU (imported under it by ``fmus/_base.py``)
SHARE_MODULE = "tfcosim_fmu_share"
#: module name of ``fmus/_access.py`` inside the FMU (imported under it by ``fmus/_base.py``)
ACCESS_MODULE = "tfcosim_fmu_access"

_SKIP_DIRS = {"__pycache__", "_compiled"}   # compiled physics: only the current copies, below
_SKIP_SUFFIXES = (".pyc", ".pyo", "~")
_PLATFORMS = (("linux64", ".so"), ("win64", ".dll"), ("darwin64", ".dylib"))


class BuildError(RuntimeError):
    """An FMU cannot be built (missing runtime binary, bad table, ...)."""


def wrapper_class(model_identifier: str):
    """The wrapper class of an FMU, imported from the source tree."""
    try:
        module = importlib.import_module(f"tfcosim_fmus.{FMU_MODULES[model_identifier]}")
    except KeyError:
        raise BuildError(f"unknown FMU {model_identifier!r}; known: {', '.join(FMU_MODULES)}") from None
    cls = getattr(module, model_identifier)
    if cls.MODEL_IDENTIFIER != model_identifier:
        raise BuildError(f"{module.__name__}.{model_identifier}.MODEL_IDENTIFIER is "
                         f"{cls.MODEL_IDENTIFIER!r}")
    return cls


def _tree_files(root: Path, prefix: str) -> Dict[str, bytes]:
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root)
        if any(part in _SKIP_DIRS or part.startswith(".") for part in rel.parts):
            continue
        if p.is_file() and not p.name.endswith(_SKIP_SUFFIXES):
            out[f"{prefix}/{rel.as_posix()}"] = p.read_bytes()
    return out


def _installed_pythonfmu_dir(module) -> Path:
    """The installed pythonfmu package folder. Once a pythonfmu FMU has run in
    this process, ``sys.modules["pythonfmu"]`` may be the copy bundled in that
    FMU's (since deleted) resources, so prefer the distribution's own files."""
    try:
        from importlib.metadata import distribution
        d = Path(distribution("pythonfmu").locate_file("pythonfmu"))
        if (d / "__init__.py").is_file():
            return d.resolve()
    except Exception:  # noqa: BLE001 - fall back to the imported module
        pass
    return Path(module.__file__).resolve().parent


def _components_dir(module) -> Path:
    """The project's physics package folder (``components/``, imported as ``tfcosim_physics``)."""
    from ..util.paths import PHYSICS, package_dir
    return package_dir(PHYSICS)


def fmu_files(model_identifier: str, terrain_files: Iterable[PathLike] = ()) -> Dict[str, bytes]:
    """Every archive member except ``modelDescription.xml`` (arcname -> bytes)."""
    import tfcosim_physics as components
    import tfcosim_fmus as fmus
    import pythonfmu

    module = FMU_MODULES[model_identifier]
    fmus_dir = Path(fmus.__file__).resolve().parent
    files: Dict[str, bytes] = {
        f"resources/{module}.py": (fmus_dir / f"{module}.py").read_bytes(),
        f"resources/{BASE_MODULE}.py": (fmus_dir / "_base.py").read_bytes(),
        f"resources/{VARS_MODULE}.py": (fmus_dir / "_vars.py").read_bytes(),
        f"resources/{SHARE_MODULE}.py": (fmus_dir / "_share.py").read_bytes(),
        f"resources/{ACCESS_MODULE}.py": (fmus_dir / "_access.py").read_bytes(),
        "resources/slavemodule.txt": module.encode(),
    }
    # bundled under a name of its own (fmus/_base.py BUNDLED_PACKAGE): a host or another
    # FMU may have a different package called ``components`` in the same interpreter
    # (located beside this package, not through the module cache, which a Python FMU run in
    # this process may have filled with a package of the same name)
    files.update(_tree_files(_components_dir(components), "resources/tfcosim_components"))
    # the compiled copies of the pure-Python-mode physics modules for these sources
    # (compiled here if needed; none without Cython or a C compiler: the sources run)
    files.update(compile_physics.compiled_files("resources/tfcosim_components", _components_dir(components)))
    pyfmu_dir = _installed_pythonfmu_dir(pythonfmu)
    for p in sorted(pyfmu_dir.glob("*.py")):
        files[f"resources/pythonfmu/{p.name}"] = p.read_bytes()
    bin_dir = pyfmu_dir / "resources" / "binaries"
    for platform, suffix in _PLATFORMS:
        libs = sorted((bin_dir / platform).glob(f"*{suffix}"))
        if len(libs) > 1:
            raise BuildError(f"several pythonfmu runtimes in {bin_dir / platform}: {libs}")
        if libs:
            files[f"binaries/{platform}/{model_identifier}{suffix}"] = libs[0].read_bytes()
    if "binaries/linux64/" + model_identifier + ".so" not in files:
        raise BuildError(f"pythonfmu ships no linux64 runtime in {bin_dir}")
    for t in terrain_files:
        t = Path(t)
        name = f"resources/{t.name}"
        if name in files:
            raise BuildError(f"terrain file name {t.name!r} clashes with a bundled file")
        files[name] = t.read_bytes()
    return files


def archive_files(model_identifier: str, terrain_files: Iterable[PathLike] = ()) -> Dict[str, bytes]:
    """:func:`fmu_files` with the launcher of :mod:`tfcosim.build.launcher` in front
    of pythonfmu's linux64 runtime (unchanged when no C compiler is found)."""
    return launcher.apply(model_identifier, fmu_files(model_identifier, terrain_files))[0]


def guid_members(files: Mapping[str, bytes]) -> Dict[str, bytes]:
    """The archive members the GUID is computed from: all but the launcher's
    interpreter configuration, which holds machine paths."""
    return {k: v for k, v in files.items() if not k.endswith(launcher.GUID_EXCLUDED)}


def entry_mode(name: str) -> int:
    """Permission bits of an FMU archive member: binaries executable, the
    interpreter configuration and everything else ordinary files."""
    return 0o755 if name.startswith("binaries/") and not name.endswith(".cfg") else 0o644


def write_fmu(path: PathLike, members: Mapping[str, bytes]) -> Path:
    """An FMU archive (FMI 2 or 3): :func:`tfcosim.util.archive.write_zip` with
    :func:`entry_mode` and zlib's default compression level."""
    return write_zip(Path(path), members, mode=entry_mode)


def build_fmu(model_identifier: str, out_dir: PathLike = "build/fmus",
              terrain_files: Iterable[PathLike] = ()) -> Path:
    """Build one FMU into ``out_dir/<model_identifier>.fmu``; returns its path.

    ``terrain_files`` (SounderArray only) are copied into ``resources/`` so a
    ``terrain`` parameter naming them by file name works wherever the FMU runs.
    """
    cls = wrapper_class(model_identifier)
    terrain_files = tuple(terrain_files)
    if terrain_files and model_identifier != "SounderArray":
        raise BuildError("terrain files can only be shipped with SounderArray")
    files = archive_files(model_identifier, terrain_files)
    guid = modeldesc.fmu_guid(cls, guid_members(files))
    try:
        xml = modeldesc.model_description_xml(cls, guid)
    except ValueError as exc:
        raise BuildError(f"{model_identifier}: {exc}") from exc
    files["modelDescription.xml"] = xml
    return write_fmu(Path(out_dir) / f"{model_identifier}.fmu", files)


def build_fmus(out_dir: PathLike = "build/fmus", terrain_files: Iterable[PathLike] = ()) -> Dict[str, Path]:
    """Build the four FMUs; returns ``{model_identifier: path}``.

    Same sources and pythonfmu runtime give byte-identical files.
    ``terrain_files`` are shipped inside the SounderArray FMU.
    """
    terrain_files = tuple(terrain_files)
    return {mi: build_fmu(mi, out_dir, terrain_files if mi == "SounderArray" else ())
            for mi in FMU_MODULES}


def build_all(out_dir: PathLike = "build", quiet: bool = True,
              terrain_files: Iterable[PathLike] = ()) -> List[Path]:
    """``tfcosim build``: the four FMUs into ``out_dir/fmus`` and the SSP
    (``tfcosim.ssp.build_ssp``) into ``out_dir/terrain_following.ssp``.

    Returns the written paths (FMUs in :data:`FMU_MODULES` order, then the
    SSP). ``quiet`` is accepted for the command line; nothing is printed here.
    """
    from tfcosim.ssp import build_ssp

    out = Path(out_dir)
    fmus = build_fmus(out / "fmus", terrain_files=terrain_files)
    ssp = build_ssp(out / "fmus", out / "terrain_following.ssp")
    return [*fmus.values(), Path(ssp)]


def validate_fmus(paths: Union[Mapping[str, PathLike], Iterable[PathLike]]) -> Dict[str, List[str]]:
    """Problems per FMU (empty list = valid): ``fmpy.validation.validate_fmu``
    (XML schema, variable names, model structure, start values, units) plus
    :func:`tfcosim.build.modeldesc.check_model_description` (descriptions, units,
    declared dependencies). Keys are the mapping's keys or the file stems."""
    from fmpy.validation import validate_fmu

    items = paths.items() if isinstance(paths, Mapping) else ((Path(p).stem, p) for p in paths)
    result: Dict[str, List[str]] = {}
    for name, path in items:
        path = str(path)
        problems = list(validate_fmu(path))
        try:
            problems += modeldesc.check_model_description(modeldesc.read_model_description_bytes(path))
        except Exception as exc:  # noqa: BLE001 - unreadable archive or XML
            problems.append(f"cannot read modelDescription.xml: {exc}")
        result[name] = problems
    return result
