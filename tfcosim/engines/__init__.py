"""Co-simulation engines behind one interface (:class:`Engine`): our master
(``fmpy``), the in-process reference loop (``reference``), libcosim
(``libcosim``), Ecos (``ecos``) and our emulation of Ecos's transfer rule
(``ecos-emulator``); plus fmpy's own single-rate SSP runner
(:func:`run_fmpy_ssp`) and the comparison of all of them
(``python -m tfcosim.engines compare``).

Every engine takes the same inputs (system description, overrides, step
overrides, stop time, monitor, sink) and returns a
:class:`tfcosim.master.RunOutcome` in our result format, streaming its rows
to the sink in chunks (:mod:`tfcosim.engines.base`). The external engines
run the system in the form that expresses the run exactly ("auto"): the SSP
itself when the package's own bindings and step hints describe it, a
generated ``OspSystemStructure.xml`` (libcosim) or
``EcosSimulationStructure`` (Ecos) otherwise; the choice, the engine
version, the stepping time and a check of the rates the engine actually ran
(a component whose outputs change off its step grid was not run at its step
size) are returned in ``outcome.engine_info`` and written to
``out_dir/engine.json``; rate problems are also appended to
``outcome.reason``. Their transfer rules are in :mod:`.libcosim` and
:mod:`.ecos` (docs/interoperability.md).

Modules: ``base`` the interface, ``plan`` resolving a run for an external
engine, ``recorder`` chunked recording, ``registry`` the engines by name,
one module per adapter, ``compare`` the comparison.
"""
from __future__ import annotations

from .base import CHUNK, ECOS_RULE, LIBCOSIM_RULE, Engine, EngineError, engine_available
from .compare import COMPARED, compare_engines, max_differences
from .ecos import EcosEngine, ecos_system, run_ecos
from .ecos_emulator import EcosEmulatorEngine, emulate_ecos
from .fmpy import FmpyEngine
from .fmpy_ssp import run_fmpy_ssp
from .libcosim import LibcosimEngine, libcosim_system, run_libcosim, write_libcosim_config
from .plan import effective_description
from .recorder import OUTPUT_OFFSET, observed_rate_issues
from .reference import ReferenceEngine
from .registry import ENGINES, RUN_ENGINES, get_engine

__all__ = ["Engine", "EngineError", "engine_available", "get_engine", "ENGINES", "RUN_ENGINES", "CHUNK",
           "FmpyEngine", "ReferenceEngine", "LibcosimEngine", "EcosEngine", "EcosEmulatorEngine",
           "effective_description", "libcosim_system", "write_libcosim_config", "run_libcosim",
           "ecos_system", "run_ecos", "emulate_ecos", "run_fmpy_ssp", "observed_rate_issues", "OUTPUT_OFFSET",
           "LIBCOSIM_RULE", "ECOS_RULE", "COMPARED", "max_differences", "compare_engines"]
