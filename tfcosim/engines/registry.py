"""The engines by name: what ``tfcosim run --engine``, the studies, the
Monte Carlo, the engine comparison and the benchmarks run through.

An engine's module is imported when the engine is first asked for
(:func:`get_engine`), so a run loads only the adapter it uses; ``ENGINES``
(every engine) imports them all."""
from __future__ import annotations

import importlib
from typing import Dict, Tuple

from .base import Engine
from ..util.errors import BadInput

__all__ = ["ENGINES", "RUN_ENGINES", "get_engine"]

#: name -> (module of this package, class); one stateless instance each, made on first use
_CLASSES: Dict[str, Tuple[str, str]] = {
    "fmpy": ("fmpy", "FmpyEngine"), "reference": ("reference", "ReferenceEngine"),
    "libcosim": ("libcosim", "LibcosimEngine"), "ecos": ("ecos", "EcosEngine"),
    "ecos-emulator": ("ecos_emulator", "EcosEmulatorEngine"),
}
_instances: Dict[str, Engine] = {}
#: the engines ``tfcosim run --engine`` offers, in the order its help lists them
RUN_ENGINES: Tuple[str, ...] = ("fmpy", "reference", "libcosim", "ecos")


def get_engine(name: str) -> Engine:
    """The engine ``name``; ValueError naming the choices otherwise."""
    engine = _instances.get(name) if isinstance(name, str) else None
    if engine is not None:
        return engine
    try:
        module, cls = _CLASSES[name]
    except (KeyError, TypeError):
        raise BadInput(f"--engine {name!r}: choose one of {', '.join(RUN_ENGINES)}") from None
    engine = getattr(importlib.import_module(f"{__package__}.{module}"), cls)()
    return _instances.setdefault(name, engine)


def __getattr__(attr: str):
    if attr == "ENGINES":    #: name -> engine, every engine (imports every adapter; made once)
        engines = globals()["ENGINES"] = {name: get_engine(name) for name in _CLASSES}
        return engines
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")
