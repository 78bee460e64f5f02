"""Co-simulation engines behind one interface (:class:`Engine`): our master
(``fmpy``), the in-process reference loop (``reference``), libcosim
(``libcosim``), Ecos (``ecos``) and our emulation of Ecos's transfer rule
(``ecos-emulator``); plus fmpy's own single-rate SSP runner
(:func:`run_fmpy_ssp`). Their comparison is :mod:`tfcosim.studies.compare`
(``python -m tfcosim.studies compare``).

Every engine takes the same inputs (system description, overrides, step
overrides, stop time, monitor, sink) and returns a
:class:`tfcosim.cosim.master.RunOutcome` in our result format, streaming its rows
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
one module per adapter, ``reference_loop`` the in-process loop of the physics.
Each is imported when one of
its names is first used.
"""
from __future__ import annotations

from ..util.lazy import lazy_attributes


#: public name -> the submodule defining it. Imported on first use (PEP 562),
#: so ``tfcosim run`` loads only the engine it runs, not the adapters of the
#: others or the comparison (``from tfcosim.engines import X`` works as before)
_WHERE = {
    **dict.fromkeys(("CHUNK", "ECOS_RULE", "LIBCOSIM_RULE", "Engine", "EngineError", "engine_available"), "base"),
    **dict.fromkeys(("EcosEngine", "ecos_system", "run_ecos"), "ecos"),
    **dict.fromkeys(("EcosEmulatorEngine", "emulate_ecos"), "ecos_emulator"),
    "FmpyEngine": "fmpy",
    "run_fmpy_ssp": "fmpy_ssp",
    **dict.fromkeys(("LibcosimEngine", "libcosim_system", "run_libcosim", "write_libcosim_config"), "libcosim"),
    "effective_description": "plan",
    **dict.fromkeys(("OUTPUT_OFFSET", "observed_rate_issues"), "recorder"),
    "ReferenceEngine": "reference",
    **dict.fromkeys(("ENGINES", "RUN_ENGINES", "get_engine"), "registry"),
}

__all__ = ["Engine", "EngineError", "engine_available", "get_engine", "ENGINES", "RUN_ENGINES", "CHUNK",
           "FmpyEngine", "ReferenceEngine", "LibcosimEngine", "EcosEngine", "EcosEmulatorEngine",
           "effective_description", "libcosim_system", "write_libcosim_config", "run_libcosim",
           "ecos_system", "run_ecos", "emulate_ecos", "run_fmpy_ssp", "observed_rate_issues", "OUTPUT_OFFSET",
           "LIBCOSIM_RULE", "ECOS_RULE"]


__getattr__, __dir__ = lazy_attributes(__name__, _WHERE, globals(), __all__)
