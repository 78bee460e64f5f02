"""Where the project's sibling packages are, in a checkout and in an
installed tree alike: the physics (``components/``, imported as
``tfcosim_physics``), the FMU wrappers (``fmus/``, ``tfcosim_fmus``) and the
SSP sources (``ssp/``, ``tfcosim_ssp_sources``). Found through the import
system without importing them, so a package of the same name that a
third-party FMU put in the module cache is never taken for ours."""
from __future__ import annotations

import importlib.util
from functools import lru_cache
from pathlib import Path

__all__ = ["package_dir", "PHYSICS", "FMU_WRAPPERS", "SSP_SOURCES"]

PHYSICS = "tfcosim_physics"
FMU_WRAPPERS = "tfcosim_fmus"
SSP_SOURCES = "tfcosim_ssp_sources"


@lru_cache(maxsize=None)
def package_dir(name: str) -> Path:
    """The folder of the top-level package ``name`` (resolved)."""
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(f"package {name!r} is not installed (pip install -e .)")
    return Path(list(spec.submodule_search_locations)[0]).resolve()
