"""PNG plots of a run (matplotlib, Agg backend; never shown interactively).

Three figures, each titled with what it shows (scenario, terrain, speed,
engine, parameter sets, build):

* ``track.png``: hill-shaded plan view of the seabed with the track
  (start, end, goal, the first seabed contact); for a long, thin track
  (its extent in one direction below a quarter of the other) an
  along-track elevation profile and the cross-track offset instead, since a
  plan view at true scale would be a thin strip;
* ``profile.png``: vehicle, seabed and depth command along the track;
* ``timeseries.png``: altitude and altitude error scaled to the settled
  phase (the initial descent is shaded and runs off the scale; the settle
  time is marked), pitch θ with its command θ_d and the stern plane δs,
  and the terrain feature case with its legend.

Line plots are decimated to at most :data:`MAX_POINTS` points per series
(min/max of each bucket kept, so peaks survive); every file is written
atomically.
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, Mapping, Optional

import numpy as np

__all__ = ["plot_run", "FEATURE_CASES", "figure_title"]

#: terrain feature cases of eq (9) as numbered in the paper (extractor.feature_case)
FEATURE_CASES = {0: "< 3 valid beams", 1: "1 steep uphill", 2: "2 small-scale sag", 3: "3 steep downhill",
                 4: "4 small-scale uplift", 5: "5 gentle uphill", 6: "6 gentle downhill / flat"}
#: at most about this many points per line (min/max per bucket)
MAX_POINTS = 3000
DPI = 90


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path) -> Path:
    from .results import atomic_write
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=DPI, pil_kwargs={"compress_level": 1}), mode="wb")
    return path


def _decimate(n: int, *series) -> np.ndarray:
    """Indices that keep the first and last sample and, in each of about
    MAX_POINTS/2 buckets, the minimum and maximum of every series."""
    if n <= MAX_POINTS:
        return np.arange(n)
    b = max(1, n // (MAX_POINTS // 2))
    m = (n // b) * b
    keep = [np.arange(0, m, b), np.arange(m, n)]
    for s in series:
        s = np.asarray(s, float)[:m].reshape(-1, b)
        base = np.arange(0, m, b)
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


def _suptitle(fig, summary, what: str) -> None:
    fig.suptitle(f"{what}\n{figure_title(summary)}", fontsize=9)


def plot_run(out_dir: Path, time: np.ndarray, data: Mapping[str, np.ndarray], seabed, h_d: float,
             summary: Mapping) -> Dict[str, Path]:
    """Write ``track.png``, ``profile.png`` and ``timeseries.png``; returns the paths."""
    plt = _plt()
    out_dir = Path(out_dir)
    x, y, z = (np.asarray(data[k], float) for k in ("vehicle.x", "vehicle.y", "vehicle.z"))
    alt = np.asarray(data["altitude_true"], float)
    time = np.asarray(time, float)
    n = len(time)
    idx = _decimate(n, alt, z)
    paths = {}
    s_along = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    seabed_elev = -(z + alt)
    contact_t = summary.get("first_contact_time_s")
    kc = int(np.searchsorted(time, contact_t)) if contact_t is not None else None
    goal = summary.get("goal_xy_m")

    # --- track: hill-shaded plan view, or along-track for a long thin track
    ext_x, ext_y = float(np.ptp(x)), float(np.ptp(y))
    thin = min(ext_x, ext_y) < 0.25 * max(ext_x, ext_y, 1.0)
    if not thin:
        fig, ax = plt.subplots(figsize=(8.5, 7.5))
        pad = 0.08 * max(ext_x, ext_y) + 20.0
        x0, x1, y0, y1 = x.min() - pad, x.max() + pad, y.min() - pad, y.max() + pad
        b = getattr(seabed, "bounds", None)
        if b is not None and all(np.isfinite(b)):
            x0, x1, y0, y1 = max(x0, b[0]), min(x1, b[1]), max(y0, b[2]), min(y1, b[3])
        nx = ny = 220
        xs, ys = np.linspace(x0, x1, nx), np.linspace(y0, y1, ny)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        try:
            D = seabed.depth_array(X.ravel(), Y.ravel()).reshape(X.shape)
        except Exception:  # noqa: BLE001 - a grid may not cover every pixel
            D = None
        if D is not None:
            from matplotlib.colors import LightSource
            E = -D[::-1, :]                                   # elevation, north up in the image
            ls = LightSource(azdeg=315, altdeg=35)
            rgb = ls.shade(E, cmap=plt.get_cmap("terrain"), blend_mode="soft",
                           vert_exag=8.0,
                           dx=(y1 - y0) / ny, dy=(x1 - x0) / nx)
            ax.imshow(rgb, extent=(y0, y1, x0, x1), origin="upper", interpolation="bilinear")
            sm = plt.cm.ScalarMappable(cmap="terrain", norm=plt.Normalize(E.min(), E.max()))
            fig.colorbar(sm, ax=ax, shrink=0.8, label="seabed elevation = −depth (m)")
        ax.plot(y[idx], x[idx], "-", color="white", lw=3.2)
        ax.plot(y[idx], x[idx], "-", color="crimson", lw=1.6, label="vehicle track")
        ax.plot(y[0], x[0], "o", color="lime", mec="k", ms=8, label="start")
        ax.plot(y[-1], x[-1], "s", color="gold", mec="k", ms=8, label="end")
        if goal:
            ax.plot(goal[1], goal[0], "*", color="white", mec="k", ms=14, label="goal")
        if kc is not None and kc < n:
            ax.plot(y[kc], x[kc], "X", color="red", mec="k", ms=12, label=f"first contact t={contact_t:g} s")
        ax.set_xlim(y0, y1)
        ax.set_ylim(x0, x1)
        ax.set_aspect("equal")
        ax.set_xlabel("east y (m)")
        ax.set_ylabel("north x (m)")
        ax.legend(fontsize=8, loc="best")
        _suptitle(fig, summary, "track over the hill-shaded seabed (plan view, true scale)")
        fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.9)
    else:
        fig, axs = plt.subplots(2, 1, figsize=(12, 7), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
        axs[0].fill_between(s_along[idx], seabed_elev[idx], seabed_elev.min() - 10, color="sienna", alpha=0.5,
                            label="seabed under the vehicle")
        axs[0].plot(s_along[idx], -z[idx], "g-", lw=1.4, label="vehicle")
        if kc is not None and kc < n:
            axs[0].plot(s_along[kc], -z[kc], "X", color="red", ms=11, label=f"first contact t={contact_t:g} s")
        axs[0].set_ylabel("elevation −z (m)")
        axs[0].legend(fontsize=8)
        # cross-track offset from the straight start -> end (or goal) line
        gx, gy = (goal[0], goal[1]) if goal else (x[-1], y[-1])
        dx, dy = gx - x[0], gy - y[0]
        L = float(np.hypot(dx, dy)) or 1.0
        cross = ((x - x[0]) * dy - (y - y[0]) * dx) / L
        axs[1].plot(s_along[idx], cross[idx], "k-", lw=1)
        axs[1].set_ylabel("cross-track (m)\n(+ left of start→goal)")
        axs[1].set_xlabel("distance along track (m)")
        for a in axs:
            a.grid(alpha=0.3)
        _suptitle(fig, summary, "track of a long, thin mission: along-track elevation and cross-track offset")
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.9, hspace=0.08)
    paths["track"] = _save(fig, out_dir / "track.png")
    plt.close(fig)

    # --- along-track profile
    fig, ax = plt.subplots(figsize=(12, 4.8))
    ax.fill_between(s_along[idx], seabed_elev[idx], seabed_elev.min() - 15, color="sienna", alpha=0.5,
                    label="seabed")
    ax.plot(s_along[idx], seabed_elev[idx] + h_d, "b--", lw=1, label=f"seabed + h_d ({h_d:g} m)")
    if "extractor.z_d" in data:
        ax.plot(s_along[idx], -np.asarray(data["extractor.z_d"])[idx], "c-", lw=0.8, label="depth command −z_d")
    ax.plot(s_along[idx], -z[idx], "g-", lw=1.5, label="vehicle −z")
    ax.set_xlabel("distance along track (m)")
    ax.set_ylabel("elevation −z (m)")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    _suptitle(fig, summary, "vertical profile along the track")
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.11, top=0.86)
    paths["profile"] = _save(fig, out_dir / "profile.png")
    plt.close(fig)

    # --- time series
    from .evaluate import HULL_RADIUS_M
    t_settle = summary.get("settle_time_s")
    err = alt - h_d
    fig, axs = plt.subplots(4, 1, figsize=(12, 11), sharex=True,
                            gridspec_kw={"height_ratios": [2, 2, 2, 1.3]})
    ti = time[idx]
    axs[0].plot(ti, alt[idx], "g-", lw=1, label="true altitude")
    if "extractor.h" in data:
        axs[0].plot(ti, np.asarray(data["extractor.h"])[idx], "k:", lw=0.8, label="measured altitude h")
    axs[0].axhline(h_d, color="b", ls="--", lw=0.8, label=f"h_d = {h_d:g} m")
    axs[0].set_ylabel("altitude (m)")
    axs[1].plot(ti, err[idx], "r-", lw=1, label="true altitude − h_d")
    axs[1].axhline(0, color="k", lw=0.5)
    axs[1].set_ylabel("altitude error (m)")
    mx = summary.get("max_abs_altitude_error_m")
    rms = summary.get("rms_altitude_error_m")
    if mx is not None:
        axs[1].set_title(f"after settling: max |error| {mx:.2f} m, RMS {rms:.2f} m", fontsize=9)
    if t_settle is not None:
        k = int(np.searchsorted(time, t_settle))
        settled = slice(k, n)
        for a, v, extra in ((axs[0], alt, [h_d]), (axs[1], err, [0.0])):
            vals = np.concatenate([v[settled][np.isfinite(v[settled])], extra])
            lo, hi = float(vals.min()), float(vals.max())
            m = 0.15 * (hi - lo) + 0.2
            a.set_ylim(lo - m, hi + m)
        for a in axs:
            a.axvspan(time[0], t_settle, color="0.85", zorder=0)
            a.axvline(t_settle, color="purple", ls="-.", lw=1)
        axs[0].text(t_settle, axs[0].get_ylim()[1], f" settled t = {t_settle:g} s (descent shaded, off scale)",
                    va="top", ha="left", fontsize=8, color="purple")
    if kc is not None and kc < n:
        for a in axs[:2]:
            a.axvline(contact_t, color="black", ls="--", lw=1.2, label=f"first contact t = {contact_t:g} s")
    if kc is not None and kc < n:
        axs[0].axhline(HULL_RADIUS_M, color="black", ls=":", lw=1, label=f"hull radius {HULL_RADIUS_M:g} m (contact)")
    axs[0].legend(fontsize=8, loc="lower right")
    axs[1].legend(fontsize=8, loc="lower right")
    axs[2].plot(ti, np.degrees(np.asarray(data["vehicle.theta"]))[idx], "g-", lw=1, label="pitch θ")
    if "controller.theta_d" in data:
        axs[2].plot(ti, np.degrees(np.asarray(data["controller.theta_d"]))[idx], "k:", lw=0.8,
                    label="pitch command θ_d")
    if "controller.delta_s" in data:
        axs[2].plot(ti, np.degrees(np.asarray(data["controller.delta_s"]))[idx], "m-", lw=0.6, alpha=0.7,
                    label="stern plane δs")
    axs[2].set_ylabel("pitch θ, θ_d, stern plane δs (deg)")
    axs[2].legend(fontsize=8, loc="lower right", ncol=3)
    if "extractor.feature_case" in data:
        fc = np.asarray(data["extractor.feature_case"], float)
        axs[3].step(time[idx], fc[idx], "k-", where="post", lw=0.8)
        axs[3].set_yticks(sorted(FEATURE_CASES))
        axs[3].set_yticklabels([FEATURE_CASES[k] for k in sorted(FEATURE_CASES)], fontsize=7)
        axs[3].set_ylim(-0.5, 6.5)
        axs[3].set_ylabel("terrain feature\ncase (eq 9)")
    axs[3].set_xlabel("time (s)")
    for a in axs:
        a.grid(alpha=0.3)
    _suptitle(fig, summary, "altitude, error, pitch and terrain feature case over time")
    fig.subplots_adjust(left=0.17, right=0.98, bottom=0.05, top=0.93, hspace=0.12)
    paths["timeseries"] = _save(fig, out_dir / "timeseries.png")
    plt.close(fig)
    return paths
