"""Grid files loaded once per process: what every copy of this package shares.

A mission holds one seabed in several places: the run's own (the
evaluation's true altitude, the plots, the report) and the SounderArray
FMU's, which runs in the same process but imports its bundled copy of these
components under another package name. :func:`shared_grid` keeps each grid
file's checked arrays (axes, depths, maximum slope) in a registry that lives
in ``sys.modules`` under one fixed name, so every copy of the package finds
it, and builds each further grid from them without reading, checking or
copying again. Entries are held weakly (through the depth array): a grid
nobody uses any more is freed, and a file changed on disk (size, mtime or
inode) is read anew.
"""
from __future__ import annotations

import os
import sys
import types
import weakref
from pathlib import Path
from typing import Callable

__all__ = ["shared_grid", "REGISTRY_MODULE"]

#: the module in ``sys.modules`` whose ``grids`` dict every copy of this package uses
REGISTRY_MODULE = "_tfcosim_shared_grids"


def _registry() -> dict:
    mod = sys.modules.get(REGISTRY_MODULE)
    if mod is None:
        mod = types.ModuleType(REGISTRY_MODULE, "grid files loaded in this process (components.seabed.shared)")
        mod.grids = {}
        sys.modules[REGISTRY_MODULE] = mod
    return mod.grids


def file_key(path: Path, *options) -> tuple:
    """What identifies a file's content for the registry: its real path,
    size, modification time and inode, and the reader's options."""
    st = os.stat(path)
    return (os.path.realpath(path), st.st_size, st.st_mtime_ns, st.st_ino, st.st_dev) + tuple(options)


def shared_grid(path: Path, options: tuple, load: Callable[[], object], grid_cls):
    """The grid of ``path`` read with ``options``: built from the registry's
    arrays when this process has it already, else ``load()`` (a
    ``GridSeabed``) and registered."""
    grids = _registry()
    key = file_key(path, *options)
    entry = grids.get(key)
    depth = entry["depth"]() if entry is not None else None
    if depth is not None:
        grid = grid_cls.from_checked(entry["x"], entry["y"], depth, entry["max_slope"], entry["name"],
                                     entry["source"], entry["valid"], entry["nodata_nodes"])
        if entry["origin"] is not None:
            grid.geographic_origin = entry["origin"]
        grid.nodata_fill = entry["fill"]
        return grid
    grid = load()
    grids[key] = {"depth": weakref.ref(grid.depth_grid, lambda _r, k=key: grids.pop(k, None)),
                  "x": grid.x, "y": grid.y, "max_slope": grid.max_slope, "name": grid.name,
                  "source": grid.source, "origin": getattr(grid, "geographic_origin", None),
                  "valid": grid.valid_cells, "nodata_nodes": grid.nodata_nodes,
                  "fill": getattr(grid, "nodata_fill", None)}
    return grid
