"""The figures of the paper studies (``tfcosim study``): track panels
(paper Figs 4-10), the Table 3 mission's 3-D, plan, error and pitch views
(Figs 11-13) and the controller-rate sweep.

Each function takes the study's case results (objects with ``case.name``,
``case.labels``, ``row`` — the case's metrics under the ``summary.json``
names — ``data``, the result columns, and ``summary``) and writes one PNG;
traces are decimated per line to about the figure's pixel columns, keeping
each column's extremes.
"""
from __future__ import annotations

from pathlib import Path
from typing import List, Sequence

import numpy as np

from ..studies.tables import fmt
from ..plots.common import decimate, new_figure, save

__all__ = ["plot_track_panels", "plot_table3", "plot_rates", "plot_rates_delta_s", "along_track"]

DPI = 80


def along_track(data) -> np.ndarray:
    """Horizontal distance travelled (m) at every sample."""
    x, y = data["vehicle.x"], data["vehicle.y"]
    return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])


def _line(ax, s, v, *args, **kw):
    """``ax.plot`` of ``v`` over ``s``, decimated (extremes kept)."""
    i = decimate(len(v), v)
    return ax.plot(s[i], v[i], *args, **kw)


def plot_track_panels(path: Path, results: Sequence, title: str, xkey: str = "x", h_d: float = 10.0,
                      dpi: int = DPI) -> Path:
    """Seabed, commanded and actual track; altitude error; pitch; delta_s —
    one column of four panels, one line per case (the paper's Figs 4-10)."""
    import matplotlib
    fig = new_figure(figsize=(10, 9.5))
    axs = fig.subplots(4, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1, 1, 1]})
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    tracks = [r.data["vehicle.x"] if xkey == "x" else along_track(r.data) for r in results]
    # the seabed under the run that covers the longest stretch (the cases share
    # one line over one terrain; a short or failed run must not crop it)
    widest = max(range(len(results)), key=lambda i: float(np.ptp(tracks[i])) if len(tracks[i]) else -1.0)
    for i, r in enumerate(results):
        d = r.data
        s = tracks[i]
        z, alt = d["vehicle.z"], d["altitude_true"]
        c = colors[i % len(colors)]
        lab = r.case.name
        if i == widest:
            sea = -(z + alt)
            k = decimate(len(sea), sea)
            axs[0].fill_between(s[k], sea[k], sea.min() - 8, color="sienna", alpha=0.45, label="seabed")
            axs[0].plot(s[k], sea[k] + h_d, color="k", ls="--", lw=0.7, label=f"seabed + h_d ({h_d:g} m)")
        if len(results) == 1:
            zd = -d["extractor.z_d"]
            k = decimate(len(zd), zd)
            axs[0].step(s[k], zd[k], where="post", color="tab:orange", lw=0.8, label="commanded z_d")
        _line(axs[0], s, -z, color=c, lw=1.2, label=f"{lab} track" if len(results) > 1 else "actual track")
        _line(axs[1], s, alt - h_d, color=c, lw=0.9, label=lab)
        _line(axs[2], s, np.degrees(d["vehicle.theta"]), color=c, lw=0.9, label=lab)
        _line(axs[3], s, np.degrees(d["controller.delta_s"]), color=c, lw=0.6, alpha=0.8, label=lab)
    axs[0].set_ylabel("elevation −z (m)")
    axs[0].legend(fontsize=7, loc="lower left", ncol=2)
    axs[0].set_title(title, fontsize=10)
    axs[1].axhline(0, color="k", lw=0.5)
    post = [r.row.get("max_abs_altitude_error_m") for r in results
            if r.row.get("max_abs_altitude_error_m") is not None]
    lim = max(2.0, 1.2 * max(post)) if post else None
    if lim is not None:
        axs[1].set_ylim(-lim, lim)
    axs[1].set_ylabel("altitude error (m)\n(descent clipped)" if lim is not None else "altitude error (m)")
    axs[2].set_ylabel("pitch θ (deg)")
    axs[3].set_ylabel("δs (deg)")
    axs[3].set_xlabel("north x (m)" if xkey == "x" else "distance along track (m)")
    if len(results) > 1:
        axs[1].legend(fontsize=7, ncol=min(4, len(results)))
    for a in axs:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, path, dpi)


def plot_table3(out: Path, r, seabed, dpi: int = DPI) -> List[Path]:
    """3-D view, plan view, altitude error and pitch (paper Figs 11-13) of
    the Table 3 case ``r`` over ``seabed``; returns the four paths."""
    d = r.data
    x, y, z, t = d["vehicle.x"], d["vehicle.y"], d["vehicle.z"], d["time"]
    k = decimate(len(t), x, y, z)
    xs = np.linspace(-500, 500, 101)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    D = seabed.depth_array(X, Y)
    out = Path(out)
    paths = []
    fig = new_figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(Y, X, -D, cmap="terrain", alpha=0.55, linewidth=0, rstride=2, cstride=2)
    ax.plot(y[k], x[k], -z[k], "g-", lw=2, label="track (green)")
    ax.plot(y[k], x[k], np.full(len(k), -D.max() - 5), "r:", lw=1.2, label="horizontal projection (red)")
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_zlabel("elevation −z (m)")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"Table 3 mission, u = {r.case.labels.get('speed_mps', 2):g} m/s (cf. paper Fig 11)", fontsize=10)
    fig.tight_layout()
    paths.append(save(fig, out / "table3_3d.png", dpi))

    fig = new_figure(figsize=(6.5, 5.5))
    ax = fig.subplots()
    cs = ax.contourf(Y, X, -D, levels=20, cmap="terrain")
    fig.colorbar(cs, ax=ax, label="seabed elevation −depth (m)")
    ax.plot(y[k], x[k], "k-", lw=1.5, label="track")
    ax.plot([-400, 400], [-400, 400], "w--", lw=0.8, label="start–goal line")
    ax.plot(y[0], x[0], "go", label="start")
    ax.plot(400, 400, "r*", ms=10, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_title("plan view", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    paths.append(save(fig, out / "table3_plan.png", dpi))

    h_d = float(r.summary["h_d_m"])
    fig = new_figure(figsize=(9, 3.6))
    ax = fig.subplots()
    _line(ax, t, d["altitude_true"] - h_d, "r-", lw=1)
    ax.axhline(0, color="k", lw=0.5)
    if r.row.get("settle_time_s") is not None:
        ax.axvline(r.row["settle_time_s"], color="gray", ls=":", lw=0.8, label="settled")
    ax.set_ylim(max(-6.0, ax.get_ylim()[0]), min(6.0, ax.get_ylim()[1]))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("altitude − h_d (m)")
    ax.set_title(f"height error, h_d = {h_d:g} m: max after settling {fmt(r.row.get('max_abs_altitude_error_m'))} m "
                 f"(paper Fig 12: 1.11 m); start at 40 m altitude clipped", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(save(fig, out / "table3_error.png", dpi))

    fig = new_figure(figsize=(9, 3.6))
    ax = fig.subplots()
    _line(ax, t, np.degrees(d["vehicle.theta"]), "g-", lw=1, label="pitch θ")
    _line(ax, t, np.degrees(d["controller.theta_d"]), "k:", lw=0.8, label="θ_d (α1, saturated)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("deg")
    ax.set_title("pitch response (cf. paper Fig 13)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(save(fig, out / "table3_pitch.png", dpi))
    return paths


#: the rate study's panels: metric key, panel title
RATE_PANELS = (("max_abs_altitude_error_m", "max |error| (m)"), ("min_clearance_m", "min clearance (m)"),
               ("stern_plane_saturation_fraction_settled", "δs saturated fraction"),
               ("stern_plane_sign_flips_per_s", "δs sign flips per s"))


def plot_rates(path: Path, results: Sequence, terrain: str, gains: Sequence[str] = ("paper", "mission", "2hz"),
               dpi: int = DPI) -> Path:
    """Metrics against the controller rate, one line per gain set."""
    fig = new_figure(figsize=(13, 3.6))
    axs = fig.subplots(1, 4)
    for gname in gains:
        rr = sorted((r for r in results if r.case.labels["terrain"] == terrain and r.case.labels["gains"] == gname),
                    key=lambda r: r.case.labels["control_hz"])
        if not rr:
            continue
        hz = [r.case.labels["control_hz"] for r in rr]
        for ax, (key, lab) in zip(axs, RATE_PANELS):
            ax.plot(hz, [np.nan if r.row.get(key) is None else r.row[key] for r in rr], "o-", label=gname)
            ax.set_xscale("log")
            ax.set_xticks(hz)
            ax.set_xticklabels([f"{h:g}" for h in hz])
            ax.set_xlabel("controller rate (Hz)")
            ax.set_title(lab, fontsize=9)
            ax.grid(alpha=0.3)
    axs[0].legend(fontsize=8)
    fig.suptitle(f"{terrain}, u = 2 m/s, sonar 2 Hz", fontsize=10)
    fig.tight_layout()
    return save(fig, path, dpi)


def plot_rates_delta_s(path: Path, results: Sequence, dpi: int = DPI) -> Path:
    """delta_s and pitch over 40 s of Table 3 with the 2 Hz controller, one
    panel per gain set."""
    sel = [r for r in results if r.case.labels["terrain"] == "table3" and r.case.labels["control_hz"] == 2]
    fig = new_figure(figsize=(10, 1.9 * len(sel) + 0.6))
    axs = fig.subplots(len(sel), 1, sharex=True, squeeze=False)
    for ax, r in zip(axs[:, 0], sel):
        t = r.data["time"]
        t0 = min(200.0, max(0.0, float(t[-1]) - 40.0))
        m = (t >= t0) & (t <= t0 + 40.0)
        ax.plot(t[m], np.degrees(r.data["controller.delta_s"][m]), "m-", lw=0.9, label="δs")
        ax.plot(t[m], np.degrees(r.data["vehicle.theta"][m]), "g-", lw=0.9, label="θ")
        ax.set_ylabel("deg")
        ax.set_title(f"gains {r.case.labels['gains']}: δs saturated "
                     f"{fmt(r.row.get('stern_plane_saturation_fraction_settled'))}, "
                     f"{fmt(r.row.get('stern_plane_sign_flips_per_tick'))} sign flips per controller tick",
                     fontsize=9)
        ax.grid(alpha=0.3)
    axs[0, 0].legend(fontsize=8, loc="upper right")
    axs[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    return save(fig, path, dpi)
