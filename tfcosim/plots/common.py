"""What every figure of the project shares: a figure on the Agg canvas
without pyplot (no GUI backend, no global figure registry), its title,
decimation of long traces and the atomic PNG write."""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

__all__ = ["new_figure", "save", "write_png", "decimate", "figure_title", "suptitle", "pyplot", "MAX_POINTS", "DPI"]

#: at most about this many points per line (min/max per bucket): a figure is
#: about 1000 pixels wide, so every pixel column keeps its extremes
MAX_POINTS = 3000
DPI = 90


def new_figure(**kw):
    """A :class:`matplotlib.figure.Figure` on an Agg canvas (``figsize`` etc.)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(**kw)
    FigureCanvasAgg(fig)
    return fig


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend, for code written against it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path: Path, dpi: int = DPI) -> Path:
    """Write ``fig`` as a PNG at ``dpi``, atomically (a temporary file renamed)."""
    from ..util.files import atomic_write
    path = Path(path)
    atomic_write(path, lambda f: write_png(fig, f, dpi), mode="wb")
    return path


def write_png(fig, f, dpi: int = DPI) -> None:
    """Draw ``fig`` on its Agg canvas at ``dpi`` and write it to the binary file
    ``f`` as a PNG: the pixels ``savefig`` would write, zlib level 1, and as
    RGB when every pixel is opaque (the figures have an opaque background),
    which encodes in about two thirds of the time of RGBA; the PNG carries
    the resolution and matplotlib's name and version, as ``savefig``'s does."""
    import matplotlib
    from PIL import Image
    from PIL.PngImagePlugin import PngInfo
    if fig.dpi != dpi:
        fig.set_dpi(dpi)
    canvas = fig.canvas
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    pixels = rgba[..., :3] if bool((rgba[..., 3] == 255).all()) else rgba
    info = PngInfo()
    info.add_text("Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/")
    Image.fromarray(np.ascontiguousarray(pixels)).save(f, format="png", compress_level=1, dpi=(dpi, dpi),
                                                       pnginfo=info)


def decimate(n: int, *series) -> np.ndarray:
    """Indices that keep the first and last sample and, in each of about
    MAX_POINTS/2 buckets, the minimum and maximum of every series (so a
    peak, e.g. a seabed contact, stays visible)."""
    if n <= MAX_POINTS:
        return np.arange(n)
    b = max(1, n // (MAX_POINTS // 2))
    m = (n // b) * b
    keep = [np.arange(0, m, b), np.arange(m, n)]
    base = np.arange(0, m, b)
    for s in series:
        s = np.asarray(s, float)[:m].reshape(-1, b)
        with np.errstate(invalid="ignore"):
            keep.append(base + np.nanargmin(np.where(np.isnan(s), np.inf, s), axis=1))
            keep.append(base + np.nanargmax(np.where(np.isnan(s), -np.inf, s), axis=1))
    keep.append(np.array([n - 1]))
    return np.unique(np.concatenate(keep))


def figure_title(summary: Mapping) -> str:
    """``scenario, terrain, u = 2 m/s, engine fmpy (gauss-seidel), sets: ..., build ...``."""
    parts = [f"scenario {summary.get('scenario', '?')}", f"terrain {Path(str(summary.get('terrain', '?'))).name}"]
    if summary.get("speed_mps") is not None:
        parts.append(f"u = {summary['speed_mps']:g} m/s")
    parts.append(f"h_d = {summary.get('h_d_m', float('nan')):g} m")
    parts.append(f"engine {summary.get('engine', '?')} ({summary.get('coupling', '?')})")
    sets = summary.get("parameter_sets") or []
    parts.append("parameter sets: " + (", ".join(map(str, sets)) if sets else "default"))
    build = summary.get("build") or {}
    if build:
        parts.append("build " + (build.get("git_commit") or build.get("key") or "?"))
    status = summary.get("status")
    if status and status != "ok":
        parts.append(f"status {status.upper()}")
    return ", ".join(parts)


def suptitle(fig, summary: Mapping, what: str) -> None:
    fig.suptitle(f"{what}\n{figure_title(summary)}", fontsize=9)
