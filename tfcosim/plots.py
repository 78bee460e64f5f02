"""PNG plots of a run (matplotlib, Agg backend; never shown interactively)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, Mapping

import numpy as np

__all__ = ["plot_run"]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_run(out_dir: Path, time: np.ndarray, data: Mapping[str, np.ndarray], seabed, h_d: float,
             summary: Mapping) -> Dict[str, Path]:
    """Write ``track.png`` (3-D view and plan view over the seabed),
    ``profile.png`` (depth, seabed and command along track), and
    ``timeseries.png`` (altitude and error, pitch and stern plane, feature
    case). Returns the written paths."""
    plt = _plt()
    out_dir = Path(out_dir)
    x, y, z = data["vehicle.x"], data["vehicle.y"], data["vehicle.z"]
    alt = data["altitude_true"]
    paths = {}

    # --- track over the seabed: 3-D and plan view
    pad = 60.0
    xs = np.linspace(x.min() - pad, x.max() + pad, 120)
    ys = np.linspace(y.min() - pad, y.max() + pad, 120)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    try:
        D = seabed.depth_array(X.ravel(), Y.ravel()).reshape(X.shape)
    except Exception:  # noqa: BLE001 - grid seabeds may not cover the padding
        D = None
    fig = plt.figure(figsize=(13, 5.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    if D is not None:
        ax.plot_surface(Y, X, -D, cmap="terrain", alpha=0.6, linewidth=0, antialiased=True)
    ax.plot(y, x, -z, "g-", lw=2, label="vehicle track")
    ax.plot(y, x, np.full_like(z, (-D.max() if D is not None else -z.max()) - 5), "r:", lw=1,
            label="horizontal projection")
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_zlabel("elevation -z (m)")
    ax.legend(loc="upper left", fontsize=8)
    ax2 = fig.add_subplot(1, 2, 2)
    if D is not None:
        cs = ax2.contourf(Y, X, -D, levels=25, cmap="terrain")
        fig.colorbar(cs, ax=ax2, label="seabed elevation -depth (m)")
    ax2.plot(y, x, "k-", lw=1.5)
    ax2.plot(y[0], x[0], "go", label="start")
    ax2.plot(y[-1], x[-1], "rs", label="end")
    ax2.set_aspect("equal")
    ax2.set_xlabel("east y (m)")
    ax2.set_ylabel("north x (m)")
    ax2.set_title("plan view")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    paths["track"] = out_dir / "track.png"
    fig.savefig(paths["track"], dpi=110)
    plt.close(fig)

    # --- along-track profile
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    fig, ax = plt.subplots(figsize=(12, 4.5))
    ax.fill_between(s, -(z + alt), -(z + alt).max() - 15, color="sienna", alpha=0.5, label="seabed")
    ax.plot(s, -(z + alt) + h_d, "b--", lw=1, label=f"seabed + h_d ({h_d:g} m)")
    if "extractor.z_d" in data:
        ax.plot(s, -data["extractor.z_d"], "c-", lw=0.8, label="depth command z_d")
    ax.plot(s, -z, "g-", lw=1.5, label="vehicle")
    ax.set_xlabel("distance along track (m)")
    ax.set_ylabel("elevation -z (m)")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths["profile"] = out_dir / "profile.png"
    fig.savefig(paths["profile"], dpi=110)
    plt.close(fig)

    # --- time series
    fig, axs = plt.subplots(4, 1, figsize=(12, 10), sharex=True)
    axs[0].plot(time, alt, "g-", lw=1, label="true altitude")
    if "extractor.h" in data:
        axs[0].plot(time, data["extractor.h"], "k:", lw=0.8, label="measured altitude h")
    axs[0].axhline(h_d, color="b", ls="--", lw=0.8, label="h_d")
    axs[0].set_ylabel("altitude (m)")
    axs[0].legend(fontsize=8)
    err = alt - h_d
    axs[1].plot(time, err, "r-", lw=1)
    axs[1].axhline(0, color="k", lw=0.5)
    mx = summary.get("max_abs_altitude_error_m")
    axs[1].set_ylabel("altitude error (m)")
    axs[1].set_title(f"max |error| after settling {mx:.2f} m" if mx is not None else "", fontsize=9)
    axs[2].plot(time, np.degrees(data["vehicle.theta"]), "g-", lw=1, label="pitch θ")
    if "controller.theta_d" in data:
        axs[2].plot(time, np.degrees(data["controller.theta_d"]), "k:", lw=0.8, label="θ_d")
    if "controller.delta_s" in data:
        axs[2].plot(time, np.degrees(data["controller.delta_s"]), "m-", lw=0.6, alpha=0.7, label="δs")
    axs[2].set_ylabel("deg")
    axs[2].legend(fontsize=8)
    if "extractor.feature_case" in data:
        axs[3].step(time, data["extractor.feature_case"], "k-", where="post", lw=0.8)
        axs[3].set_yticks(range(7))
        axs[3].set_ylabel("feature case")
    axs[3].set_xlabel("time (s)")
    for a in axs:
        a.grid(alpha=0.3)
    fig.tight_layout()
    paths["timeseries"] = out_dir / "timeseries.png"
    fig.savefig(paths["timeseries"], dpi=110)
    plt.close(fig)
    return paths
