"""One battery case's flight as a figure (``tfcosim study battery --traces``):
where the vehicle lost the seabed, against what any path could have done.

Four panels over the distance along the track:

* the seabed, the seabed + h_d, the seabed the extractor estimated under the
  vehicle + h_d, the commanded depth and the vehicle's track (elevation, up);
* the altitude error with the case's bound as a band (``± bound``, the
  smallest max |error| any path within the vehicle's limits reaches over
  this seabed) and its too-close limit;
* pitch; the stern plane, with its limit.

Long traces are decimated per line to about the figure's pixel columns,
keeping each column's extremes (:func:`tfcosim.plots.common.decimate`).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping, Optional

import numpy as np

from ..plots.common import decimate, new_figure, save
from .figures import along_track

__all__ = ["trace_path", "plot_case"]

DPI = 80


def trace_path(folder: Path, case_name: str) -> Path:
    """``folder/<case>.png``; a seeded case's ``/`` becomes ``_`` (``t-noise-u2/s3`` →
    ``t-noise-u2_s3.png``)."""
    return Path(folder) / (re.sub(r"[^A-Za-z0-9.+-]", "_", case_name) + ".png")


def plot_case(path: Path, case, data: Mapping[str, np.ndarray], altitude: np.ndarray,
              row: Mapping[str, object], delta_s_max: float, dpi: int = DPI) -> Path:
    """Write ``case``'s figure to ``path``: ``data`` the flight's columns (vehicle.x,
    .y, .z, .theta, controller.delta_s and, where present, extractor.z_d and
    extractor.z_seabed), ``altitude`` the true altitude at every sample,
    ``row`` its battery row (bound, verdict), ``delta_s_max`` the stern
    plane's limit (rad)."""
    s = along_track(data)
    z = data["vehicle.z"]
    seabed = z + altitude
    h_d = float(case.h_d)
    fig = new_figure(figsize=(10, 8.5))
    axs = fig.subplots(4, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1.2, 0.8, 0.8]})

    def line(ax, v, *args, **kw):
        k = decimate(len(v), v)
        return ax.plot(s[k], v[k], *args, **kw)

    k = decimate(len(seabed), seabed)
    axs[0].fill_between(s[k], -seabed[k], -seabed.max() - 5.0, color="sienna", alpha=0.45, label="seabed")
    line(axs[0], -(seabed - h_d), color="k", ls="--", lw=0.7, label=f"seabed + h_d ({h_d:g} m)")
    if "extractor.z_seabed" in data and "extractor.bottom_lock" in data:
        est = np.where(data["extractor.bottom_lock"] > 0.5, data["extractor.z_seabed"], np.nan)
        line(axs[0], -(est - h_d), color="tab:green", lw=0.8, label="estimated seabed + h_d")
    if "extractor.z_d" in data:
        line(axs[0], -data["extractor.z_d"], color="tab:orange", lw=0.8, label="commanded depth")
    line(axs[0], -z, color="tab:blue", lw=1.2, label="vehicle")
    axs[0].set_ylabel("elevation −z (m)")
    axs[0].legend(fontsize=7, loc="lower left", ncol=3)
    verdict = str(row.get("verdict", ""))
    axs[0].set_title(f"{case.name}: {verdict}"[:140], fontsize=9)

    err = altitude - h_d
    bound: Optional[float] = row.get("bound_m")  # type: ignore[assignment]
    if bound is not None:
        axs[1].axhspan(-min(float(bound), float(case.too_close)), float(bound), color="tab:green", alpha=0.15,
                       label=f"bound ({float(bound):.2f} m)")
    axs[1].axhline(-float(case.too_close), color="tab:red", lw=0.8, ls=":",
                   label=f"too close limit ({float(case.too_close):g} m)")
    axs[1].axhline(0.0, color="k", lw=0.5)
    line(axs[1], err, color="tab:blue", lw=0.9, label="altitude error")
    worst = row.get("max_abs_altitude_error_m")
    if worst is not None:
        lim = max(1.0, 1.3 * float(worst))
        axs[1].set_ylim(-lim, lim)
    axs[1].set_ylabel("altitude − h_d (m)")
    axs[1].legend(fontsize=7, loc="upper left", ncol=3)
    line(axs[2], np.degrees(data["vehicle.theta"]), color="tab:blue", lw=0.9)
    axs[2].set_ylabel("pitch θ (deg)")
    line(axs[3], np.degrees(data["controller.delta_s"]), color="tab:blue", lw=0.6)
    for sign in (-1.0, 1.0):
        axs[3].axhline(sign * np.degrees(delta_s_max), color="tab:red", lw=0.6, ls=":")
    axs[3].set_ylabel("δs (deg)")
    axs[3].set_xlabel("distance along the track (m)")
    for a in axs:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, path, dpi)
