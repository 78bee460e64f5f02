"""Writing a grid as ESRI ASCII, the inverse of :func:`components.seabed.readers.read_esri_ascii`."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .grid import regular_grid
from .readers import check_values

__all__ = ["save_esri_ascii"]


def save_esri_ascii(path, x, y, depth, *, values: str = "elevation",
                    nodata: float = -9999.0) -> None:
    """Write a grid as ESRI ASCII (the inverse of ``GridSeabed.from_esri_ascii``).

    Parameters
    ----------
    path : str or path-like
        Output file.
    x, y : array_like
        North (rows) and east (columns) node coordinates (m), regular.
    depth : array_like, shape (len(x), len(y))
        Depth (m, positive down); NaN cells are written as ``nodata``.
    values : {"elevation", "depth"}
        Sign convention of the written values (see ``from_esri_ascii``).
    nodata : float
        NODATA marker.

    Notes
    -----
    Writes ``xllcenter``/``yllcenter`` and ``cellsize`` (``dx``/``dy`` if
    the spacings differ), rows from north to south, 17 significant digits
    so that a round trip is exact.
    """
    check_values(path, values)
    xa, ya, d = regular_grid(x, y, depth, str(path))
    hx = (xa[-1] - xa[0]) / (xa.size - 1)
    hy = (ya[-1] - ya[0]) / (ya.size - 1)
    v = -d if values == "elevation" else d.copy()
    v[~np.isfinite(v)] = nodata
    hx, hy, nodata = float(hx), float(hy), float(nodata)
    lines = [f"ncols {ya.size}", f"nrows {xa.size}",
             f"xllcenter {float(ya[0])!r}", f"yllcenter {float(xa[0])!r}"]
    if abs(hx - hy) <= 1e-12 * max(hx, hy):
        lines.append(f"cellsize {hy!r}")
    else:
        lines += [f"dx {hy!r}", f"dy {hx!r}"]
    lines.append(f"NODATA_value {nodata!r}")
    for row in v[::-1, :]:
        lines.append(" ".join("%.17g" % val for val in row))
    Path(path).write_text("\n".join(lines) + "\n", encoding="ascii")
