"""A package's public names imported on first use (PEP 562 module ``__getattr__``).

``tfcosim.engines`` and ``tfcosim.ssp`` list each public name with the
submodule that defines it; ``from package import name`` and
``package.name`` import that submodule only when the name is first asked
for, so importing the package stays cheap (``tfcosim run`` loads only what
it runs)."""
from __future__ import annotations

import importlib
from typing import Callable, Dict, Iterable, List, Mapping, Tuple

__all__ = ["lazy_attributes"]


def lazy_attributes(package: str, where: Mapping[str, str], namespace: Dict[str, object],
                    listed: Iterable[str]) -> Tuple[Callable[[str], object], Callable[[], List[str]]]:
    """``(__getattr__, __dir__)`` for the package ``package`` whose module
    dictionary is ``namespace``: ``where`` maps a public name to the
    submodule (below the package) that defines it; a name imported once is
    kept in ``namespace``; ``__dir__`` lists ``namespace`` and ``listed``."""
    listed = tuple(listed)

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted(set(namespace) | set(listed))

    return __getattr__, __dir__
