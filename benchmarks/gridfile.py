"""A large float32 NetCDF survey grid for the memory benchmark (:mod:`benchmarks.memory`).

:func:`write_grid` writes ``n × n`` float32 depths (positive down, a
``depth`` variable on ``north``/``east`` axes, uncompressed and contiguous,
as a survey export is) over a square of ``extent`` metres: smooth hills
plus a deterministic ripple, so the sounders see slopes everywhere. The
mission over it (``tfcosim run --terrain FILE``) flies the diagonal.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_grid", "GRID_EXTENT_M"]

#: side of the square grid (m); the node spacing is extent / (n - 1)
GRID_EXTENT_M = 3000.0


def write_grid(path, n: int, extent: float = GRID_EXTENT_M) -> Path:
    """Write the ``n × n`` grid to ``path`` (written row block by row block,
    so the writer never holds the whole grid in double)."""
    import h5netcdf
    path = Path(path)
    ax = np.linspace(-0.5 * extent, 0.5 * extent, n)
    with h5netcdf.File(path, "w") as f:
        f.dimensions = {"north": n, "east": n}
        for name in ("north", "east"):
            f.create_variable(name, (name,), float)[:] = ax
        v = f.create_variable("depth", ("north", "east"), np.float32)
        v.attrs["positive"] = "down"
        e = ax[None, :]
        for i0 in range(0, n, 512):
            nn = ax[i0:i0 + 512, None]
            d = (100.0 - 12.0 * np.sin(nn / 210.0) * np.cos(e / 170.0)
                 + 1.5 * np.sin(0.11 * nn + 0.07 * e))
            v[i0:i0 + d.shape[0], :] = d.astype(np.float32)
    return path
