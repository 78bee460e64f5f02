"""``report.html`` of ``tfcosim simulate``: every recorded numeric signal of
any SSP, one panel per component on one linked time axis, each panel with
its own legend (click an entry to hide or show the signal, double-click to
show it alone). Strings are listed, not plotted. Self-contained, offline
(:mod:`.html`)."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Mapping, Sequence

import numpy as np

from .html import COLORS, array, display_indices, esc, page, summary_table, write_page

__all__ = ["simulate_figure", "write_simulate_report", "NUMERIC_TYPES"]

NUMERIC_TYPES = ("Real", "Integer", "Boolean", "Enumeration")
#: height of one component's panel (px)
PANEL_PX = 230


def _component(col: str, components: Sequence[str]) -> str:
    best = ""
    for c in components:
        if col.startswith(c + ".") and len(c) > len(best):
            best = c
    return best or col.split(".", 1)[0]


def simulate_figure(time: np.ndarray, data: Mapping[str, Sequence], types: Mapping[str, str],
                    components: Sequence[str]) -> Dict[str, object]:
    """One panel per component, a line per numeric output (Integers, Booleans
    and Enumerations as steps), all on the x-axis ``x``."""
    cols = [c for c in data if types.get(c, "Real") in NUMERIC_TYPES]
    groups: Dict[str, List[str]] = {}
    for c in cols:
        groups.setdefault(_component(c, components), []).append(c)
    n_panels = max(1, len(groups))
    # each panel tall enough for its legend (about 19 px an entry)
    px = [max(PANEL_PX, 19 * len(m) + 40) for m in groups.values()] or [PANEL_PX]
    gap_px = 30
    total = sum(px) + gap_px * (n_panels - 1)
    t = np.asarray(time, dtype=float)
    data_out: List[Dict[str, object]] = []
    layout: Dict[str, object] = {"height": 65 + total, "hovermode": "x unified",
                                 "margin": {"l": 70, "r": 20, "t": 20, "b": 45},
                                 "xaxis": {"title": {"text": "time (s)"}, "anchor": f"y{n_panels}"
                                           if n_panels > 1 else "y"}}
    top = 1.0
    for p, (comp, members) in enumerate(groups.items(), start=1):
        h = px[p - 1] / total
        yname = "yaxis" if p == 1 else f"yaxis{p}"
        layout[yname] = {"domain": [max(0.0, top - h), top], "title": {"text": comp}}
        lname = "legend" if p == 1 else f"legend{p}"
        layout[lname] = {"x": 1.01, "y": top, "yanchor": "top", "title": {"text": comp}}
        for j, c in enumerate(members):
            v = np.asarray(data[c], dtype=float)
            k = display_indices(len(v), v)
            tr = {"type": "scatter", "mode": "lines", "name": c[len(comp) + 1:] or c, "x": array(t[k]),
                  "y": array(v[k]), "xaxis": "x", "yaxis": "y" if p == 1 else f"y{p}",
                  "legend": lname, "meta": c, "line": {"color": COLORS[j % len(COLORS)], "width": 1.3},
                  "hovertemplate": "%{y}"}
            if types.get(c, "Real") != "Real":
                tr["line"]["shape"] = "hv"
            data_out.append(tr)
        top -= h + gap_px / total
    return {"data": data_out, "layout": layout}


def write_simulate_report(out_dir: Path, time: np.ndarray, data: Mapping[str, Sequence],
                          types: Mapping[str, str], components: Sequence[str], summary: Mapping) -> Path:
    """Write ``out_dir/report.html`` for a ``tfcosim simulate`` run."""
    out_dir = Path(out_dir)
    fig = simulate_figure(time, data, types, components)
    strings = [c for c in data if types.get(c, "Real") not in NUMERIC_TYPES]
    sched = summary.get("schedule") or {}
    rows = [("system", summary.get("system") or ""), ("SSP", summary.get("ssp", "")),
            ("status", summary.get("status", "")), ("reason", summary.get("reason") or "–"),
            ("simulated", f"{summary.get('start_time', 0):g} .. {summary.get('t_end', 0):g} s"),
            ("wall clock", f"{summary.get('wall_time_s', 0):.2f} s"),
            ("base step", f"{sched.get('base_step_s', '?')} s"),
            ("signals", f"{len(data) - len(strings)} plotted" + (f", {len(strings)} strings listed below"
                                                                 if strings else ""))]
    body = [f"<h1>{esc(summary.get('system') or out_dir.name)}: tfcosim simulate</h1>",
            '<div class="sub">every recorded output of every component</div>', "<h2>Summary</h2>",
            summary_table(rows)]
    body += [f'<div class="warn">⚠ {esc(w)}</div>' for w in summary.get("warnings") or ()]
    body += ["<h2>Signals</h2>",
             '<div class="note">One panel per component on one time axis: drag to zoom, double-click to '
             "reset, hover for values; click a legend entry to hide or show a signal, double-click it to "
             "show it alone.</div>", '<div id="signals" class="plot"></div>']
    if strings:
        body.append("<h2>String outputs (not plotted)</h2><p>" + ", ".join(esc(s) for s in strings) + "</p>")
    return write_page(out_dir / "report.html", page(f"simulate {summary.get('system') or ''}", "\n".join(body),
                                                    {"signals": fig}))
