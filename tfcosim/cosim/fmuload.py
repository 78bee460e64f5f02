"""Loading FMUs into this process: reading and checking each component's
FMU, refusing pythonfmu FMUs that would crash the host, warning about
bundled packages the host shadows, where an FMU is unpacked (our own FMUs
once per content in the build cache, others in a temporary folder per
instance), the registry of live instances, and unregistering modules
imported from deleted extraction folders."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from ..util.cache import unpacked_fmu
from .errors import MasterError
from .values import EXCHANGED_TYPES

__all__ = ["Component", "load_component", "fmi2_callbacks", "fmu_default_step", "check_pythonfmu", "shadowed_packages",
           "is_tfcosim_fmu", "unpack", "forget_modules_from", "register_instance", "unregister_instance", "guid_alive",
           "fmus_were_loaded", "live_instances"]

_live: Dict[int, str] = {}      # id(Component) -> GUID of every instance not yet freed
#: True once any pythonfmu-style FMU was instantiated in this process (see cli.entry)
_loaded_fmus = False


@dataclass(eq=False)
class Component:
    """One component of the system: its FMU, as read and checked at set-up,
    and (while it runs) its instance. Every attribute is declared here."""

    name: str
    fmu_path: Path
    md: object                                  #: fmpy ModelDescription
    vars: Dict[str, object]                     #: variable name -> fmpy ScalarVariable
    step_decl: Optional[float]                  #: step hint of the system (s), or None
    ratio: int = 1                              #: step / base step
    step: float = 0.0                           #: s
    fmu: object = None                          #: fmpy FMU2Slave while instantiated
    handle: object = None                       #: the fmi2Component (raw ctypes calls)
    alive: bool = False
    #: per storage type: (offset in the value array, output variables) -- see exchange.Exchange
    out: Dict[str, Tuple[int, list]] = field(default_factory=dict)
    sources: set = field(default_factory=set)   #: components feeding this one
    fmi3: bool = False                          #: an FMI 3.0 FMU (tfcosim.cosim.fmi3host)
    model_exchange: bool = False                #: integrated by the master (tfcosim.cosim.mehost)
    me: object = None                           #: model exchange: the integration state (MeStep)
    step_flags: object = None                   #: FMI 3 / model exchange: what the last step reported
    step_label: str = "fmi2DoStep"              #: how errors name the step call
    step_error: str = ""                        #: model exchange: why the last step failed
    experiment: tuple = (0.0, 0.0)              #: (start, stop) time of the run being initialised
    members: frozenset = frozenset()            #: the FMU archive's member names (read at set-up)
    facts: object = None                        #: what was read from the FMU file (fmufacts.FmuFacts)


def load_component(cd, desc, warnings: List[str]) -> Component:
    """Read and check component ``cd`` of ``desc``: the FMU exists, is an
    FMI 2.0 co-simulation FMU, would not crash the host, and has only
    exchangeable input/output types. Appends set-up warnings."""
    from .fmufacts import read_fmu
    path = Path(desc.component_path(cd.name))
    if not path.is_file():
        raise MasterError(f"{cd.name}: FMU {cd.source} is missing")
    try:
        facts = read_fmu(path)       # the archive read once; parsed once per FMU content (cached)
    except Exception as e:  # noqa: BLE001 - report any unreadable FMU in one line
        raise MasterError(f"{cd.name}: cannot read FMU {path.name}: {e}") from None
    md = facts.md
    if md.coSimulation is None and md.modelExchange is None:
        raise MasterError(f"{cd.name}: {path.name} supports neither co-simulation nor model exchange")
    if str(md.fmiVersion) not in ("2.0", "3.0"):
        raise MasterError(f"{cd.name}: {path.name} is an FMI {md.fmiVersion} FMU "
                          "(only FMI 2.0 and 3.0 co-simulation FMUs are supported)")
    fmi3 = str(md.fmiVersion) == "3.0"
    if not fmi3 and check_pythonfmu(cd.name, path, md, facts):
        _import_host_pythonfmu()
    warnings += shadowed_packages(cd.name, path, facts.names)
    for v in md.modelVariables:
        if v.causality not in ("input", "output"):
            continue
        if getattr(v, "dimensions", None):
            raise MasterError(f"{cd.name}.{v.name}: array {v.causality}s are not supported")
        if v.type not in EXCHANGED_TYPES:
            if fmi3 and v.type == "Binary" and v.causality == "output":
                warnings.append(f"{cd.name}.{v.name}: Binary outputs are not recorded")
                continue
            if fmi3 and v.type == "Binary":
                continue                          # an input nothing may connect (wiring refuses it)
            raise MasterError(f"{cd.name}.{v.name}: {v.type} {v.causality}s are not supported "
                              f"(only {', '.join(EXCHANGED_TYPES)})")
    if not fmi3 and any(v.type not in ("Real", "Integer", "Boolean", "String", "Enumeration")
                        for v in md.modelVariables if v.causality in ("input", "output")):
        raise MasterError(f"{cd.name}: {path.name}: FMI 3 types in an FMI 2.0 FMU")
    comp = Component(cd.name, path, md, {v.name: v for v in md.modelVariables}, cd.step_size)
    comp.members, comp.facts = facts.names, facts
    comp.fmi3 = fmi3
    comp.model_exchange = md.coSimulation is None
    comp.step_label = "model-exchange step" if comp.model_exchange else ("fmi3DoStep" if fmi3 else "fmi2DoStep")
    return comp


def fmi2_callbacks(log: List[str], records: List[Tuple[str, int, str]]):
    """The FMI 2 callback functions of the instances: the logger appends
    ``[instance] text`` to ``log`` and ``(instance, status, text)`` to
    ``records`` (printf formatting by fmpy's logger proxy where it loads)."""
    import ctypes
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    def logger(env, instance, status, category, message):
        try:
            text = message.decode("utf-8", "replace") if message else ""
            inst = instance.decode("utf-8", "replace") if instance else "?"
        except Exception:  # noqa: BLE001
            text, inst = str(message), "?"
        log.append(f"[{inst}] {text}")
        records.append((inst, int(status), text))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(ctypes.byref(cb))
    except Exception:  # noqa: BLE001 - plain messages without printf formatting
        pass
    return cb


def fmu_default_step(c: Component) -> Optional[float]:
    """The FMU's DefaultExperiment stepSize (s), if it states a usable one."""
    de = getattr(c.md, "defaultExperiment", None)
    h = getattr(de, "stepSize", None) if de is not None else None
    try:
        h = float(h) if h is not None else None
    except (TypeError, ValueError):
        return None
    return h if h is not None and math.isfinite(h) and h > 0 else None


def check_pythonfmu(comp: str, path: Path, md, facts=None) -> bool:
    """Refuse a pythonfmu FMU whose wrapper module is missing: the pythonfmu
    0.7 runtime crashes the host process (SIGSEGV in fmi2Instantiate) when
    ``resources/slavemodule.txt`` is missing or empty or names a module that
    is not in ``resources/`` (an import error *inside* the module is reported
    properly, as a failed fmi2Instantiate). Returns whether ``path`` is a
    pythonfmu FMU. ``facts``: the archive as already read
    (:class:`tfcosim.cosim.fmufacts.FmuFacts`), else it is opened here."""
    import zipfile
    marker = "resources/slavemodule.txt"
    if facts is not None:
        names = facts.names
        if marker not in names and "pythonfmu" not in (md.generationTool or "").lower():
            return False
        lines = (facts.slavemodule or "").split()
    else:
        try:
            with zipfile.ZipFile(path) as z:
                names = set(z.namelist())
                if marker not in names and "pythonfmu" not in (md.generationTool or "").lower():
                    return False
                lines = z.read(marker).decode("utf-8", "replace").split() if marker in names else []
        except (OSError, zipfile.BadZipFile) as e:
            raise MasterError(f"{comp}: cannot read FMU {path.name}: {e}") from None
    if not lines:
        raise MasterError(f"{comp}: {path.name} is a pythonfmu FMU without a module name in {marker}")
    module = lines[0]
    if f"resources/{module}.py" not in names and f"resources/{module}/__init__.py" not in names:
        raise MasterError(f"{comp}: {path.name}: {marker} names module {module!r}, "
                          f"but resources/{module}.py is missing")
    return True


def _import_host_pythonfmu() -> None:
    """Import this process's installed pythonfmu before a pythonfmu FMU runs
    its module here: the FMU's ``from pythonfmu import ...`` then gets the
    installed package (the same version: it is part of the build key), not
    the copy bundled in the FMU's resources, which would otherwise stay
    registered as ``pythonfmu`` for the rest of the process (and a later
    ``tfcosim build`` in it would use that copy). Nothing when it is not
    installed (the FMUs bring their own)."""
    try:
        import pythonfmu  # noqa: F401
    except ImportError:
        pass


#: the member that marks an FMU built by ``tfcosim build`` (the FMU side of our base class)
TFCOSIM_MARKER = "resources/tfcosim_fmu_base.py"


def is_tfcosim_fmu(path: Path) -> bool:
    """Whether ``path`` is one of our FMUs (built by ``tfcosim build``): it
    bundles our FMU base module, and its resources are only read."""
    import zipfile
    try:
        with zipfile.ZipFile(path) as z:
            return TFCOSIM_MARKER in z.NameToInfo
    except (OSError, zipfile.BadZipFile):
        return False


def unpack(c: Component) -> Tuple[str, bool]:
    """``(folder, temporary)``: where the FMU of ``c`` is unpacked for an
    instance. Our FMUs come from the build cache
    (:func:`tfcosim.util.cache.unpacked_fmu`: once per FMU content, the
    bytecode kept, never deleted by the host); any other FMU, or ours when
    the cache is not writable, is extracted into a new temporary folder,
    which the caller deletes after freeing the instance."""
    if (TFCOSIM_MARKER in c.members) if c.members else is_tfcosim_fmu(c.fmu_path):
        from .fmufacts import keep_in
        keep = (lambda folder: keep_in(folder, c.facts)) if c.facts is not None else None
        d = unpacked_fmu(c.fmu_path, keep)      # a new copy gets the parsed description
        if d is not None:
            return str(d), False
    from fmpy import extract
    return extract(str(c.fmu_path)), True


def forget_modules_from(dirs) -> None:
    """Unregister Python modules imported from FMU extraction folders that were
    just deleted. Python FMUs (pythonfmu) import their bundled packages into
    this process's interpreter; once the folder is gone, a later ``import``
    of the same name (by the host, e.g. ``pythonfmu``'s builder, or by the
    next FMU, e.g. another FMU's own ``components``) would otherwise get the
    stale module. Objects still referring to those modules keep them alive.

    Our own FMUs' modules (``tfcosim_*``: wrappers, ``tfcosim_fmu_base``,
    ``tfcosim_components``) stay registered: they are meant to be shared by
    every instance of the same build, keep working from memory (the wrappers
    re-point the package path at each new FMU's folder), and importing them
    afresh for every run would cost a recompilation each time."""
    import os
    import sys
    roots = set()
    for d in dirs:
        d = str(d).rstrip("/\\")
        roots.add(d + os.sep)
        roots.add(os.path.realpath(d) + os.sep)
    roots = tuple(roots)
    if not roots:
        return
    for name, mod in list(sys.modules.items()):
        if name.startswith("tfcosim_"):
            continue
        f = getattr(mod, "__file__", None)
        if f and f.startswith(roots):
            sys.modules.pop(name, None)


def shadowed_packages(comp: str, path: Path, names=None) -> List[str]:
    """Warnings for Python packages an FMU bundles in ``resources/`` under a
    name this process has already imported from elsewhere (the host's own
    packages, not another FMU's): the FMU would get the host's module. The
    pythonfmu runtime package itself is the same API everywhere and is
    skipped. ``names``: the archive's member names, if already read."""
    import sys
    import zipfile
    if names is None:
        try:
            with zipfile.ZipFile(path) as z:
                names = z.namelist()
        except (OSError, zipfile.BadZipFile):
            return []
    tops = set()
    for n in names:
        parts = n.split("/")
        if len(parts) >= 3 and parts[0] == "resources" and parts[2] == "__init__.py":
            tops.add(parts[1])
    out = []
    for top in sorted(tops - {"pythonfmu"}):
        mod = sys.modules.get(top)
        where = getattr(mod, "__file__", None) if mod is not None else None
        if where and "/resources/" not in where.replace("\\", "/"):
            out.append(f"{comp}: {path.name} bundles a Python package {top!r}, but this process has already "
                       f"imported a package of that name from {Path(where).parent}; the FMU will use that one "
                       "(run it in a process that does not import it, e.g. tfcosim simulate)")
    return out


def register_instance(c: Component) -> None:
    """Record a new live instance of ``c``."""
    global _loaded_fmus
    _live[id(c)] = c.md.guid
    _loaded_fmus = True


def unregister_instance(c: Component) -> None:
    _live.pop(id(c), None)


def guid_alive(guid: str) -> bool:
    """Whether an instance of the FMU with this GUID is alive."""
    return guid in _live.values()


def fmus_were_loaded() -> bool:
    """Whether this process has instantiated an FMU (its runtime may still be loaded)."""
    return _loaded_fmus


def live_instances() -> int:
    """Number of FMU instances created by any Master and not yet freed."""
    return len(_live)
