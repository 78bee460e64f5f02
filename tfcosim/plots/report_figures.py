"""The Plotly figures of the run report (``report.html``), for one run or
several overlaid: the time series (altitude, error, pitch / command / stern
plane, feature case; one figure, its x-axes linked), the plan view (the
track over the hill-shaded seabed with the start, end, goal, the worst
point and the first contact) and the along-track profile.

Each figure is a plain dict for ``Plotly.newPlot`` built with numpy; every
line is decimated on its own values to the extremes of each pixel column
(:func:`tfcosim.plots.html.display_indices`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Sequence

import numpy as np

from tfcosim_physics.vehicle import HULL_RADIUS_M
from .html import COLORS, array, display_indices, typed
from .mission import FEATURE_CASES

__all__ = ["RunView", "timeseries_figure", "plan_figure", "profile_figure", "worst_point", "COLORS",
           "PLAN_CELLS"]

#: seabed samples per side of the plan view's hill-shaded grid
PLAN_CELLS = 200
#: elevation colour scale of the plan view (deep water blue to shallow sand)
_SEABED_SCALE = [[0.0, "#08306b"], [0.35, "#2171b5"], [0.7, "#9ecae1"], [0.9, "#e3d7a8"], [1.0, "#c2a66b"]]
#: the hill shade drawn over it: dark on slopes away from the light, clear on the flat, light facing it
_SHADE_SCALE = [[0.0, "rgba(0,0,0,0.55)"], [0.6, "rgba(0,0,0,0)"], [1.0, "rgba(255,255,255,0.35)"]]
_DEG = 180.0 / np.pi


@dataclass
class RunView:
    """One run as the report draws it: a label (the legend's), its columns
    (``time`` separately), its summary.json and its seabed (None: no map)."""

    label: str
    time: np.ndarray
    data: Mapping[str, np.ndarray]
    summary: Mapping[str, object]
    seabed: object = None
    href: Optional[str] = None
    _cache: Dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def col(self, name: str) -> Optional[np.ndarray]:
        v = self.data.get(name)
        return None if v is None else np.asarray(v, dtype=float)

    @property
    def h_d(self) -> float:
        return float(self.summary.get("h_d_m") or 10.0)

    @property
    def settle_band(self) -> Optional[float]:
        """The half-width of the settle band the run was evaluated with (m;
        None for a summary that does not state it)."""
        v = self.summary.get("settle_band_m")
        return None if v is None else float(v)

    @property
    def s_along(self) -> np.ndarray:
        if "s" not in self._cache:
            x, y = self.col("vehicle.x"), self.col("vehicle.y")
            self._cache["s"] = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
        return self._cache["s"]


def worst_point(run: RunView) -> Optional[int]:
    """Index of the largest |altitude error| after settling (None: never settled)."""
    ts = run.summary.get("settle_time_s")
    alt = run.col("altitude_true")
    if ts is None or alt is None:
        return None
    k0 = int(np.searchsorted(run.time, ts))
    e = np.abs(alt[k0:] - run.h_d)
    if not e.size or not np.isfinite(e).any():
        return None
    return k0 + int(np.nanargmax(e))


def _line(x, y, name, color, axes="", dec=3, **kw) -> Dict[str, object]:
    """A decimated line trace (the extremes of ``y`` in each pixel column kept),
    as float32 typed arrays (time and distance along track to well below a
    millimetre or millisecond over a mission; NaN stays NaN, a gap)."""
    i = display_indices(len(y), y)
    tr = {"type": "scatter", "mode": "lines", "name": name, "x": typed(np.asarray(x)[i]),
          "y": typed(np.round(np.asarray(y, dtype=float)[i], dec)), "line": {"color": color, "width": 1.3}}
    if axes:
        tr["xaxis"], tr["yaxis"] = "x", axes
    tr.update(kw)
    return tr


def _style(run_i: int, signal_color: str, many: bool) -> str:
    return COLORS[run_i % len(COLORS)] if many else signal_color


def _group(tr: Dict[str, object], run: RunView, many: bool) -> Dict[str, object]:
    if many:   # one legend group per run, titled with its label
        tr["legendgroup"] = run.label
        tr["legendgrouptitle"] = {"text": run.label}
    return tr


def timeseries_figure(runs: Sequence[RunView]) -> Dict[str, object]:
    """Four stacked panels on one linked time axis: true (and measured)
    altitude with h_d and the settle band; the error with the band; pitch θ,
    its command θ_d and the stern plane δs (deg); the feature case (eq 9)."""
    many = len(runs) > 1
    data: List[Dict[str, object]] = []
    shapes: List[Dict[str, object]] = []
    for i, r in enumerate(runs):
        t, alt = r.time, r.col("altitude_true")
        dash = {"dash": "dot"}
        specs = [("altitude_true", "true altitude (m)", "y", "#2ca02c", None, 1.0),
                 ("extractor.h", "measured altitude h (m)", "y", "#444444", dash, 1.0),
                 ("vehicle.theta", "pitch θ (deg)", "y3", "#2ca02c", None, _DEG),
                 ("controller.theta_d", "pitch command θ_d (deg)", "y3", "#444444", dash, _DEG),
                 ("controller.delta_s", "stern plane δs (deg)", "y3", "#c71585", {"dash": "dashdot", "width": 0.9},
                  _DEG),
                 ("extractor.feature_case", "feature case (eq 9)", "y4", "#333333", None, 1.0)]
        for col, name, ax, color, d, scale in specs:
            v = r.col(col)
            if v is None:
                continue
            c = _style(i, color, many)
            tr = _line(t, v * scale, name, c, ax)
            if d:
                tr["line"].update(d)
            if col == "extractor.feature_case":
                tr["line"]["shape"] = "hv"
            data.append(_group(tr, r, many))
            if col == "altitude_true":
                data.append(_group(_line(t, alt - r.h_d, "altitude error (m)", _style(i, "#d62728", many),
                                         "y2"), r, many))
        k = worst_point(r)
        if k is not None:
            data.append(_group({"type": "scatter", "mode": "markers", "xaxis": "x", "yaxis": "y2",
                                "name": f"worst |error| {abs(alt[k] - r.h_d):.2f} m", "x": [float(t[k])],
                                "y": [round(float(alt[k] - r.h_d), 3)],
                                "marker": {"symbol": "diamond", "size": 10, "color": _style(i, "#000000", many),
                                           "line": {"color": "white", "width": 1}}}, r, many))
        shapes += _time_shapes(r, single=not many)
    bands = {r.settle_band for r in runs if r.settle_band is not None}
    band = max(bands) if bands else None       # the evaluation's settle band (summary.json)
    for h in sorted({r.h_d for r in runs}):     # the settle band around h_d and around zero error
        if band is not None:
            shapes.append(_band("y", h - band, h + band))
        shapes.append({"type": "line", "xref": "x domain", "yref": "y", "x0": 0, "x1": 1, "y0": h, "y1": h,
                       "line": {"color": "#1f3fbf", "dash": "dash", "width": 1}})
    if band is not None:
        shapes.append(_band("y2", -band, band))
    layout = _ts_layout(runs, shapes)
    return {"data": data, "layout": layout}


def _band(yref: str, lo: float, hi: float) -> Dict[str, object]:
    return {"type": "rect", "xref": f"x domain", "yref": yref, "x0": 0, "x1": 1, "y0": lo, "y1": hi,
            "fillcolor": "rgba(30,144,255,0.15)", "line": {"width": 0}, "layer": "below"}


def _time_shapes(r: RunView, single: bool) -> List[Dict[str, object]]:
    """The descent shaded (one run), the settle time and the first contact marked."""
    out = []
    ts, tc = r.summary.get("settle_time_s"), r.summary.get("first_contact_time_s")
    for ax in ("y", "y2", "y3", "y4"):
        if ts is not None and single and len(r.time):
            out.append({"type": "rect", "xref": "x", "yref": f"{ax} domain", "x0": float(r.time[0]), "x1": ts,
                        "y0": 0, "y1": 1, "fillcolor": "rgba(128,128,128,0.15)", "line": {"width": 0},
                        "layer": "below"})
        if ts is not None:
            out.append({"type": "line", "xref": "x", "yref": f"{ax} domain", "x0": ts, "x1": ts, "y0": 0, "y1": 1,
                        "line": {"color": "purple", "dash": "dashdot", "width": 1}})
        if tc is not None:
            out.append({"type": "line", "xref": "x", "yref": f"{ax} domain", "x0": tc, "x1": tc, "y0": 0, "y1": 1,
                        "line": {"color": "black", "dash": "dash", "width": 1.5}})
    if tc is not None:
        out.append({"type": "line", "xref": "x domain", "yref": "y", "x0": 0, "x1": 1, "y0": HULL_RADIUS_M,
                    "y1": HULL_RADIUS_M, "line": {"color": "black", "dash": "dot", "width": 1}})
    return out


def _settled_range(runs: Sequence[RunView], error: bool) -> Optional[List[float]]:
    """The y range of the settled phase of every run (the descent runs off it)."""
    lo, hi = [], []
    for r in runs:
        ts, alt = r.summary.get("settle_time_s"), r.col("altitude_true")
        if ts is None or alt is None:
            return None
        v = alt[int(np.searchsorted(r.time, ts)):] - (r.h_d if error else 0.0)
        v = v[np.isfinite(v)]
        ref = 0.0 if error else r.h_d
        lo.append(min(float(v.min()) if v.size else ref, ref))
        hi.append(max(float(v.max()) if v.size else ref, ref))
    a, b = min(lo), max(hi)
    m = 0.15 * (b - a) + 0.2
    return [a - m, b + m]


def _ts_layout(runs: Sequence[RunView], shapes) -> Dict[str, object]:
    cases = sorted(FEATURE_CASES)
    layout = {
        "height": 900, "margin": {"l": 150, "r": 20, "t": 30, "b": 45}, "hovermode": "x unified",
        "hoversubplots": "axis", "shapes": shapes, "legend": {"orientation": "v", "x": 1.01, "y": 1},
        "xaxis": {"title": {"text": "time (s)"}, "anchor": "y4", "showspikes": True, "spikemode": "across"},
        "yaxis": {"domain": [0.73, 1.0], "title": {"text": "altitude (m)"}},
        "yaxis2": {"domain": [0.48, 0.70], "title": {"text": "altitude − h_d (m)"}},
        "yaxis3": {"domain": [0.20, 0.45], "title": {"text": "θ, θ_d, δs (deg)"}},
        "yaxis4": {"domain": [0.0, 0.17], "title": {"text": "feature case"}, "range": [-0.5, 6.5],
                   "tickvals": cases, "ticktext": [FEATURE_CASES[k] for k in cases], "tickfont": {"size": 9}},
    }
    for ax, err in (("yaxis", False), ("yaxis2", True)):
        rng = _settled_range(runs, err)
        if rng is not None:
            layout[ax]["range"] = rng
    return layout


def plan_figure(runs: Sequence[RunView]) -> Dict[str, object]:
    """The tracks over the hill-shaded seabed of the first run (plan view,
    east to the right, north up, at true scale unless the track is long and thin)."""
    many = len(runs) > 1
    xs = np.concatenate([r.col("vehicle.x") for r in runs])
    ys = np.concatenate([r.col("vehicle.y") for r in runs])
    ext_x, ext_y = float(np.ptp(xs)), float(np.ptp(ys))
    thin = min(ext_x, ext_y) < 0.25 * max(ext_x, ext_y, 1.0)
    data = _seabed_traces(runs[0].seabed, xs, ys, thin)
    for i, r in enumerate(runs):
        data += _track_traces(i, r, many)
    layout = {"height": 720, "margin": {"l": 70, "r": 20, "t": 30, "b": 50}, "hovermode": "closest",
              "xaxis": {"title": {"text": "east y (m)"}},
              "yaxis": {"title": {"text": "north x (m)"}},
              "legend": {"x": 1.15, "y": 1}}
    if not thin:
        layout["yaxis"].update({"scaleanchor": "x", "scaleratio": 1})
    return {"data": data, "layout": layout}


def _seabed_traces(seabed, xs, ys, thin: bool) -> List[Dict[str, object]]:
    """Elevation heatmap (hover: the elevation) and the hill shade over it."""
    if seabed is None:
        return []
    pad = 0.08 * max(float(np.ptp(xs)), float(np.ptp(ys))) + 20.0
    x0, x1, y0, y1 = xs.min() - pad, xs.max() + pad, ys.min() - pad, ys.max() + pad
    b = getattr(seabed, "bounds", None)
    if b is not None and all(np.isfinite(b)):
        x0, x1, y0, y1 = max(x0, b[0]), min(x1, b[1]), max(y0, b[2]), min(y1, b[3])
    gx, gy = np.linspace(x0, x1, PLAN_CELLS), np.linspace(y0, y1, PLAN_CELLS)
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    try:
        E = -np.asarray(getattr(seabed, "depth_or_nan", seabed.depth_array)(X.ravel(), Y.ravel()),  # holes: NaN
                        dtype=float).reshape(X.shape)
    except Exception:  # noqa: BLE001 - a grid may not cover every cell: no map rather than no report
        return []
    shade = _hillshade(E, gx[1] - gx[0], gy[1] - gy[0], exaggeration=1.0 if thin else 8.0)
    xe, yn = array(gy, 2), array(gx, 2)
    return [{"type": "heatmap", "x": xe, "y": yn, "z": typed(E), "name": "seabed",
             "colorscale": _SEABED_SCALE, "colorbar": {"title": {"text": "seabed elevation (m)"}, "x": 1.0},
             "hovertemplate": "east %{x:.1f} m<br>north %{y:.1f} m<br>seabed %{z:.2f} m<extra></extra>"},
            {"type": "heatmap", "x": xe, "y": yn, "z": typed(shade), "name": "hill shade",
             "colorscale": _SHADE_SCALE, "zmin": 0.0, "zmax": 1.0, "showscale": False, "hoverinfo": "skip"}]


def _hillshade(E: np.ndarray, dn: float, de: float, exaggeration: float) -> np.ndarray:
    """Lambertian shade in [0, 1] of the elevation grid ``E`` (rows north,
    columns east), lit from the north-west 35° above the horizon."""
    az, alt = np.radians(315.0), np.radians(35.0)
    gn, ge = np.gradient(E * exaggeration, dn or 1.0, de or 1.0)
    # the light's direction (east, north, up) and the surface normal (-dE/de, -dE/dn, 1)
    le, ln, lu = np.sin(az) * np.cos(alt), np.cos(az) * np.cos(alt), np.sin(alt)
    shade = (-ge * le - gn * ln + lu) / np.sqrt(ge * ge + gn * gn + 1.0)
    return np.clip(shade, 0.0, 1.0)


def _track_traces(i: int, r: RunView, many: bool) -> List[Dict[str, object]]:
    x, y, t, alt = r.col("vehicle.x"), r.col("vehicle.y"), r.time, r.col("altitude_true")
    k = display_indices(len(t), x, y, alt)
    name = f"{r.label}: track" if many else "vehicle track"
    out = [{"type": "scatter", "mode": "lines", "name": name, "x": array(y[k], 2), "y": array(x[k], 2),
            "customdata": [[a, b] for a, b in zip(array(t[k], 2), array(alt[k], 2))],
            "hovertemplate": "t %{customdata[0]} s<br>east %{x:.1f} m, north %{y:.1f} m"
                             "<br>altitude %{customdata[1]} m<extra></extra>",
            "line": {"color": COLORS[i % len(COLORS)] if many else "crimson", "width": 2.5}}]
    marks = [("start", float(x[0]), float(y[0]), "circle", "lime"),
             ("end", float(x[-1]), float(y[-1]), "square", "gold")]
    goal = r.summary.get("goal_xy_m")
    if goal:
        marks.append(("goal", float(goal[0]), float(goal[1]), "star", "white"))
    kw = worst_point(r)
    if kw is not None:
        marks.append((f"worst |error| {abs(alt[kw] - r.h_d):.2f} m at t {t[kw]:.1f} s", float(x[kw]),
                      float(y[kw]), "diamond", "black"))
    tc = r.summary.get("first_contact_time_s")
    if tc is not None:
        kc = min(int(np.searchsorted(t, tc)), len(t) - 1)
        marks.append((f"first contact t {tc:g} s", float(x[kc]), float(y[kc]), "x", "red"))
    for label, mx, my, sym, col in marks:
        out.append({"type": "scatter", "mode": "markers", "name": f"{r.label}: {label}" if many else label,
                    "x": [round(my, 2)], "y": [round(mx, 2)],
                    "marker": {"symbol": sym, "size": 13 if sym != "star" else 16, "color": col,
                               "line": {"color": "black", "width": 1}}})
    for tr in out:
        _group(tr, r, many)
    return out


def profile_figure(runs: Sequence[RunView]) -> Dict[str, object]:
    """Vehicle, seabed, seabed + h_d and the depth command along the track."""
    many = len(runs) > 1
    data: List[Dict[str, object]] = []
    lows = [float(np.nanmin(-(r.col("vehicle.z") + r.col("altitude_true")))) for r in runs]
    bottom = min(lows) - 10.0 if lows and np.isfinite(min(lows)) else None
    for i, r in enumerate(runs):
        s, z, alt = r.s_along, r.col("vehicle.z"), r.col("altitude_true")
        sea = -(z + alt)
        c = COLORS[i % len(COLORS)]
        pre = f"{r.label}: " if many else ""
        fill = {}
        if i == 0 and bottom is not None:   # the seabed filled down to below its lowest point
            data.append({"type": "scatter", "mode": "lines", "x": [0.0, round(float(s[-1]), 2)],
                         "y": [bottom, bottom], "line": {"width": 0}, "showlegend": False, "hoverinfo": "skip"})
            fill = {"fill": "tonexty", "fillcolor": "rgba(160,82,45,0.35)"}
        data.append(_group(_line(s, sea, pre + "seabed (m)", "sienna", dec=2, **fill), r, many))
        data.append(_group(_line(s, sea + r.h_d, pre + f"seabed + h_d ({r.h_d:g} m)", "#1f3fbf", dec=2,
                                 line={"color": "#1f3fbf", "dash": "dash", "width": 1}), r, many))
        zd = r.col("extractor.z_d")
        if zd is not None:
            data.append(_group(_line(s, -zd, pre + "depth command −z_d (m)", "#17becf", dec=2,
                                     line={"color": "#17becf", "width": 1}), r, many))
        data.append(_group(_line(s, -z, pre + "vehicle −z (m)", c if many else "#2ca02c", dec=2), r, many))
        k = worst_point(r)
        if k is not None:
            data.append(_group({"type": "scatter", "mode": "markers", "name": pre + "worst |error|",
                                "x": [round(float(s[k]), 2)], "y": [round(float(-z[k]), 2)],
                                "marker": {"symbol": "diamond", "size": 10, "color": "black"}}, r, many))
    layout = {"height": 460, "margin": {"l": 70, "r": 20, "t": 30, "b": 50}, "hovermode": "x unified",
              "xaxis": {"title": {"text": "distance along track (m)"}},
              "yaxis": {"title": {"text": "elevation −z (m)"}}, "legend": {"x": 1.01, "y": 1}}
    if bottom is not None:
        top = max(float(np.nanmax(-r.col("vehicle.z"))) for r in runs)
        layout["yaxis"]["range"] = [bottom, top + 5.0]
    return {"data": data, "layout": layout}
