"""The figures of one run (``tfcosim run``): ``track.png``, ``profile.png``,
``timeseries.png``.

Drawing is split in three: :func:`prepare_run` does the numpy work (decimated
traces, the seabed grid under the plan view, the settled-phase axis limits)
and needs no matplotlib; :func:`new_layout` makes a figure with everything
that does not depend on the run (panels, axis labels, grid, margins);
:func:`render_run` draws the job, a plain picklable dict, onto the layouts.
The background worker (:mod:`tfcosim.plots.worker`) imports matplotlib and
lays the figures out, drawing each once, while the mission runs, so what is
left when the mission ends is the data, the ticks and the PNG.
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Mapping, MutableMapping, Optional, Tuple

import numpy as np

from tfcosim_physics.vehicle import HULL_RADIUS_M
from .common import DPI, decimate, new_figure, save, suptitle

__all__ = ["FEATURE_CASES", "FIGURES", "plot_run", "prepare_run", "render_run", "draw_figure", "layout_key",
           "new_layout", "draw_track", "draw_profile", "draw_timeseries", "PLAN_GRID"]

#: a figure and its axes, laid out before the data is drawn (:func:`new_layout`)
Layout = Tuple[object, List[object]]

#: terrain feature cases of eq (9) as numbered in the paper (extractor.feature_case)
FEATURE_CASES = {0: "< 3 valid beams", 1: "1 steep uphill", 2: "2 small-scale sag", 3: "3 steep downhill",
                 4: "4 small-scale uplift", 5: "5 gentle uphill", 6: "6 gentle downhill / flat"}
#: seabed samples per side of the hill-shaded plan view
PLAN_GRID = 220
#: optional result columns drawn when present
_OPTIONAL = ("extractor.z_d", "extractor.h", "controller.theta_d", "controller.delta_s", "extractor.feature_case")


def prepare_run(time: np.ndarray, data: Mapping[str, np.ndarray], seabed, h_d: float,
                summary: Mapping) -> Dict[str, object]:
    """Everything :func:`render_run` draws, as numpy arrays and numbers."""
    x, y, z = (np.asarray(data[k], float) for k in ("vehicle.x", "vehicle.y", "vehicle.z"))
    alt = np.asarray(data["altitude_true"], float)
    time = np.asarray(time, float)
    n = len(time)
    idx = decimate(n, alt, z)
    s_along = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    seabed_elev = -(z + alt)
    contact_t = summary.get("first_contact_time_s")
    kc = int(np.searchsorted(time, contact_t)) if contact_t is not None else None
    contact = None
    if kc is not None and kc < n:
        contact = {"t": float(contact_t), "x": float(x[kc]), "y": float(y[kc]), "s": float(s_along[kc]),
                   "elev": float(-z[kc])}
    goal = summary.get("goal_xy_m")
    job: Dict[str, object] = {
        "summary": dict(summary), "h_d": float(h_d), "t0": float(time[0]) if n else 0.0,
        "t": time[idx], "x": x[idx], "y": y[idx], "z": z[idx], "alt": alt[idx], "s": s_along[idx],
        "seabed_elev": seabed_elev[idx], "seabed_elev_min": float(seabed_elev.min()),
        "start": (float(x[0]), float(y[0])), "end": (float(x[-1]), float(y[-1])), "goal": goal,
        "contact": contact,
    }
    # the time-series lines, each decimated on its own values: the extremes of every line
    # stay (pitch, its command, the stern plane), not only those of the altitude and depth
    own = {"vehicle.theta": np.asarray(data["vehicle.theta"], float)}
    own.update({c: np.asarray(data[c], float) for c in _OPTIONAL if c in data})
    keep = {c: decimate(n, v) for c, v in own.items()}
    th = keep.pop("vehicle.theta")
    job["theta"], job["t_theta"] = own["vehicle.theta"][th], time[th]
    job["columns"] = {c: own[c][i] for c, i in keep.items()}
    job["t_columns"] = {c: time[i] for c, i in keep.items()}
    job["s_columns"] = {c: s_along[i] for c, i in keep.items()}
    ext_x, ext_y = float(np.ptp(x)), float(np.ptp(y))
    job["thin"] = thin = min(ext_x, ext_y) < 0.25 * max(ext_x, ext_y, 1.0)
    if thin:   # cross-track offset from the straight start -> end (or goal) line
        gx, gy = (goal[0], goal[1]) if goal else (x[-1], y[-1])
        dx, dy = gx - x[0], gy - y[0]
        L = float(np.hypot(dx, dy)) or 1.0
        job["cross"] = (((x - x[0]) * dy - (y - y[0]) * dx) / L)[idx]
    else:
        pad = 0.08 * max(ext_x, ext_y) + 20.0
        x0, x1, y0, y1 = x.min() - pad, x.max() + pad, y.min() - pad, y.max() + pad
        b = getattr(seabed, "bounds", None)
        if b is not None and all(np.isfinite(b)):
            x0, x1, y0, y1 = max(x0, b[0]), min(x1, b[1]), max(y0, b[2]), min(y1, b[3])
        X, Y = np.meshgrid(np.linspace(x0, x1, PLAN_GRID), np.linspace(y0, y1, PLAN_GRID), indexing="ij")
        try:
            D = getattr(seabed, "depth_or_nan", seabed.depth_array)(X.ravel(), Y.ravel()).reshape(X.shape)  # holes: NaN
        except Exception:  # noqa: BLE001 - a grid may not cover every pixel
            D = None
        job["plan"] = {"extent": (float(x0), float(x1), float(y0), float(y1)), "depth": D}
    t_settle = summary.get("settle_time_s")
    if t_settle is not None:   # altitude and error axes scaled to the settled phase
        settled = slice(int(np.searchsorted(time, t_settle)), n)
        lims = []
        for v, extra in ((alt, [h_d]), (alt - h_d, [0.0])):
            vals = np.concatenate([v[settled][np.isfinite(v[settled])], extra])
            lo, hi = float(vals.min()), float(vals.max())
            m = 0.15 * (hi - lo) + 0.2
            lims.append((lo - m, hi + m))
        job["settled_ylim"] = lims
    return job


def plot_run(out_dir: Path, time: np.ndarray, data: Mapping[str, np.ndarray], seabed, h_d: float,
             summary: Mapping, worker=None, meanwhile=None) -> Dict[str, Path]:
    """Write ``track.png``, ``profile.png`` and ``timeseries.png``; returns the
    paths. ``worker``: a :class:`tfcosim.plots.worker.PlotWorker` to draw in
    (matplotlib already imported there), else drawn in this process.
    ``meanwhile()``: other work of this process, done while the worker draws
    (without a worker: after the figures)."""
    job = prepare_run(time, data, seabed, h_d, summary)
    if worker is not None:
        return worker.draw(out_dir, job, meanwhile)
    paths = render_run(out_dir, job)
    if meanwhile is not None:
        meanwhile()
    return paths


def render_run(out_dir: Path, job: Mapping[str, object],
               layouts: Optional[MutableMapping[Tuple, Layout]] = None) -> Dict[str, Path]:
    """Draw the three figures of a job from :func:`prepare_run`. ``layouts``:
    figures laid out in advance (:func:`new_layout`), keyed by
    :func:`layout_key`; one that matches a figure is used (and removed)."""
    out_dir = Path(out_dir)
    return {name: draw_figure(name, out_dir / f"{name}.png", job, layouts) for name in FIGURES}


def draw_figure(name: str, path: Path, job: Mapping[str, object],
                layouts: Optional[MutableMapping[Tuple, Layout]] = None) -> Path:
    """Draw figure ``name`` of :data:`FIGURES` into ``path``, on a layout from
    ``layouts`` if one matches the job, else on a new one."""
    key = layout_key(name, job)
    layout = (layouts or {}).pop(key, None) or new_layout(key)
    return _FILL[name](path, job, layout)


def layout_key(name: str, job: Mapping[str, object]) -> Tuple:
    """What a figure laid out before the data is known must match: the figure
    and, for the track, its layout (plan view or along-track); for the time
    series, whether the feature-case panel has its labels."""
    if name == "track":
        return ("track", bool(job["thin"]))
    if name == "timeseries":
        return ("timeseries", "extractor.feature_case" in job["columns"])
    if name == "profile":
        return ("profile",)
    raise ValueError(f"figure {name!r}: choose one of {', '.join(FIGURES)}")


def new_layout(key: Tuple) -> Layout:
    """The figure of ``key`` (:func:`layout_key`) with its axes and everything
    that does not depend on the run: size, panels, axis labels, grid, margins.
    Made at the figure's PNG resolution, so drawing it once in advance (the
    background worker does, while the mission runs) creates the ticks and
    caches the labels' text layout that the final drawing reuses."""
    name = key[0]
    if name == "track" and not key[1]:
        fig = new_figure(figsize=(8.5, 7.5), dpi=DPI)
        ax = fig.subplots()
        ax.set_aspect("equal")
        ax.set_xlabel("east y (m)")
        ax.set_ylabel("north x (m)")
        fig.subplots_adjust(left=0.1, right=0.97, bottom=0.08, top=0.9)
        return fig, [ax]
    if name == "track":
        fig = new_figure(figsize=(12, 7), dpi=DPI)
        axs = list(fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]}))
        axs[0].set_ylabel("elevation −z (m)")
        axs[1].set_ylabel("cross-track (m)\n(+ left of start→goal)")
        axs[1].set_xlabel("distance along track (m)")
        for a in axs:
            a.grid(alpha=0.3)
        fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.9, hspace=0.08)
        return fig, axs
    if name == "profile":
        fig = new_figure(figsize=(12, 4.8), dpi=DPI)
        ax = fig.subplots()
        ax.set_xlabel("distance along track (m)")
        ax.set_ylabel("elevation −z (m)")
        ax.grid(alpha=0.3)
        fig.subplots_adjust(left=0.07, right=0.98, bottom=0.11, top=0.86)
        return fig, [ax]
    if name == "timeseries":
        fig = new_figure(figsize=(12, 11), dpi=DPI)
        axs = list(fig.subplots(4, 1, sharex=True, gridspec_kw={"height_ratios": [2, 2, 2, 1.3]}))
        axs[0].set_ylabel("altitude (m)")
        axs[1].set_ylabel("altitude error (m)")
        axs[2].set_ylabel("pitch θ, θ_d, stern plane δs (deg)")
        if key[1]:
            axs[3].set_yticks(sorted(FEATURE_CASES))
            axs[3].set_yticklabels([FEATURE_CASES[k] for k in sorted(FEATURE_CASES)], fontsize=7)
            axs[3].set_ylim(-0.5, 6.5)
            axs[3].set_ylabel("terrain feature\ncase (eq 9)")
        axs[3].set_xlabel("time (s)")
        for a in axs:
            a.grid(alpha=0.3)
        fig.subplots_adjust(left=0.17, right=0.98, bottom=0.05, top=0.93, hspace=0.12)
        return fig, axs
    raise ValueError(f"figure layout {key!r}: unknown")


def draw_track(path: Path, j, layout: Optional[Layout] = None) -> Path:
    """Hill-shaded plan view, or along-track for a long, thin track."""
    fig, axs = layout or new_layout(layout_key("track", j))
    summary, x, y, s, c = j["summary"], j["x"], j["y"], j["s"], j["contact"]
    if not j["thin"]:
        import matplotlib
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import LightSource, Normalize
        ax = axs[0]
        x0, x1, y0, y1 = j["plan"]["extent"]
        D = j["plan"]["depth"]
        if D is not None:
            ny, nx = D.shape[1], D.shape[0]
            E = -D[::-1, :]                                   # elevation, north up in the image
            ls = LightSource(azdeg=315, altdeg=35)
            rgb = ls.shade(E, cmap=matplotlib.colormaps["terrain"], blend_mode="soft", vert_exag=8.0,
                           dx=(y1 - y0) / ny, dy=(x1 - x0) / nx)
            ax.imshow(rgb, extent=(y0, y1, x0, x1), origin="upper", interpolation="bilinear")
            sm = ScalarMappable(cmap="terrain", norm=Normalize(E.min(), E.max()))
            fig.colorbar(sm, ax=ax, shrink=0.8, label="seabed elevation = −depth (m)")
        ax.plot(y, x, "-", color="white", lw=3.2)
        ax.plot(y, x, "-", color="crimson", lw=1.6, label="vehicle track")
        ax.plot(j["start"][1], j["start"][0], "o", color="lime", mec="k", ms=8, label="start")
        ax.plot(j["end"][1], j["end"][0], "s", color="gold", mec="k", ms=8, label="end")
        if j["goal"]:
            ax.plot(j["goal"][1], j["goal"][0], "*", color="white", mec="k", ms=14, label="goal")
        if c is not None:
            ax.plot(c["y"], c["x"], "X", color="red", mec="k", ms=12, label=f"first contact t={c['t']:g} s")
        ax.set_xlim(y0, y1)
        ax.set_ylim(x0, x1)
        ax.legend(fontsize=8, loc="best")
        suptitle(fig, summary, "track over the hill-shaded seabed (plan view, true scale)")
    else:
        axs[0].fill_between(s, j["seabed_elev"], j["seabed_elev_min"] - 10, color="sienna", alpha=0.5,
                            label="seabed under the vehicle")
        axs[0].plot(s, -j["z"], "g-", lw=1.4, label="vehicle")
        if c is not None:
            axs[0].plot(c["s"], c["elev"], "X", color="red", ms=11, label=f"first contact t={c['t']:g} s")
        axs[0].legend(fontsize=8)
        axs[1].plot(s, j["cross"], "k-", lw=1)
        suptitle(fig, summary, "track of a long, thin mission: along-track elevation and cross-track offset")
    return save(fig, path)


def draw_profile(path: Path, j, layout: Optional[Layout] = None) -> Path:
    """Vehicle, seabed and depth command along the track."""
    fig, (ax,) = layout or new_layout(layout_key("profile", j))
    s, h_d, sea = j["s"], j["h_d"], j["seabed_elev"]
    ax.fill_between(s, sea, j["seabed_elev_min"] - 15, color="sienna", alpha=0.5, label="seabed")
    ax.plot(s, sea + h_d, "b--", lw=1, label=f"seabed + h_d ({h_d:g} m)")
    if "extractor.z_d" in j["columns"]:
        ax.plot(j["s_columns"]["extractor.z_d"], -j["columns"]["extractor.z_d"], "c-", lw=0.8,
                label="depth command −z_d")
    ax.plot(s, -j["z"], "g-", lw=1.5, label="vehicle −z")
    ax.legend(fontsize=8, loc="best")
    suptitle(fig, j["summary"], "vertical profile along the track")
    return save(fig, path)


def draw_timeseries(path: Path, j, layout: Optional[Layout] = None) -> Path:
    """Altitude and error (scaled to the settled phase, the descent shaded),
    pitch with its command and the stern plane, the terrain feature case."""
    fig, axs = layout or new_layout(layout_key("timeseries", j))
    summary, h_d, ti, alt, cols, c = j["summary"], j["h_d"], j["t"], j["alt"], j["columns"], j["contact"]
    t_settle = summary.get("settle_time_s")
    axs[0].plot(ti, alt, "g-", lw=1, label="true altitude")
    tc = j["t_columns"]
    if "extractor.h" in cols:
        axs[0].plot(tc["extractor.h"], cols["extractor.h"], "k:", lw=0.8, label="measured altitude h")
    axs[0].axhline(h_d, color="b", ls="--", lw=0.8, label=f"h_d = {h_d:g} m")
    axs[1].plot(ti, alt - h_d, "r-", lw=1, label="true altitude − h_d")
    axs[1].axhline(0, color="k", lw=0.5)
    mx, rms = summary.get("max_abs_altitude_error_m"), summary.get("rms_altitude_error_m")
    if mx is not None:
        axs[1].set_title(f"after settling: max |error| {mx:.2f} m, RMS {rms:.2f} m", fontsize=9)
    if t_settle is not None:
        for a, lim in zip(axs[:2], j["settled_ylim"]):
            a.set_ylim(*lim)
        for a in axs:
            a.axvspan(j["t0"], t_settle, color="0.85", zorder=0)
            a.axvline(t_settle, color="purple", ls="-.", lw=1)
        axs[0].text(t_settle, axs[0].get_ylim()[1], f" settled t = {t_settle:g} s (descent shaded, off scale)",
                    va="top", ha="left", fontsize=8, color="purple")
    if c is not None:
        for a in axs[:2]:
            a.axvline(c["t"], color="black", ls="--", lw=1.2, label=f"first contact t = {c['t']:g} s")
        axs[0].axhline(HULL_RADIUS_M, color="black", ls=":", lw=1, label=f"hull radius {HULL_RADIUS_M:g} m (contact)")
    axs[0].legend(fontsize=8, loc="lower right")
    axs[1].legend(fontsize=8, loc="lower right")
    axs[2].plot(j["t_theta"], np.degrees(j["theta"]), "g-", lw=1, label="pitch θ")
    if "controller.theta_d" in cols:
        axs[2].plot(tc["controller.theta_d"], np.degrees(cols["controller.theta_d"]), "k:", lw=0.8,
                    label="pitch command θ_d")
    if "controller.delta_s" in cols:
        axs[2].plot(tc["controller.delta_s"], np.degrees(cols["controller.delta_s"]), "m-", lw=0.6, alpha=0.7,
                    label="stern plane δs")
    axs[2].legend(fontsize=8, loc="lower right", ncol=3)
    if "extractor.feature_case" in cols:
        axs[3].step(tc["extractor.feature_case"], cols["extractor.feature_case"], "k-", where="post", lw=0.8)
    suptitle(fig, summary, "altitude, error, pitch and terrain feature case over time")
    return save(fig, path)


#: the figures of a run, in the order they are drawn, and what fills each
FIGURES = ("track", "profile", "timeseries")
_FILL = {"track": draw_track, "profile": draw_profile, "timeseries": draw_timeseries}
