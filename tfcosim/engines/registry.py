"""The engines by name: what ``tfcosim run --engine``, the studies, the
Monte Carlo, the engine comparison and the benchmarks run through."""
from __future__ import annotations

from typing import Dict, Tuple

from .base import Engine
from .ecos import EcosEngine
from .ecos_emulator import EcosEmulatorEngine
from .fmpy import FmpyEngine
from .libcosim import LibcosimEngine
from .reference import ReferenceEngine

__all__ = ["ENGINES", "RUN_ENGINES", "get_engine"]

#: name -> engine (stateless; one instance each)
ENGINES: Dict[str, Engine] = {e.name: e for e in (FmpyEngine(), ReferenceEngine(), LibcosimEngine(),
                                                  EcosEngine(), EcosEmulatorEngine())}
#: the engines ``tfcosim run --engine`` offers, in the order its help lists them
RUN_ENGINES: Tuple[str, ...] = ("fmpy", "reference", "libcosim", "ecos")


def get_engine(name: str) -> Engine:
    """The engine ``name``; ValueError naming the choices otherwise."""
    try:
        return ENGINES[name]
    except (KeyError, TypeError):
        raise ValueError(f"--engine {name!r}: choose one of {', '.join(RUN_ENGINES)}") from None
