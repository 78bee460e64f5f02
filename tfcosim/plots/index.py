"""A study's ``index.html`` (``tfcosim study``): the study's table (click a
header to sort), its figures, and a link into each mission's
``report.html``. For the Monte Carlo study, the distributions of the
metrics as Plotly figures (one colour per system); clicking a point shows
that mission (altitude error, vehicle and seabed over time, from the
decimated trace the run recorded) in a figure on the same page.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, Mapping, Sequence, Tuple

import numpy as np

from .html import array, esc, page, write_page

__all__ = ["write_study_index", "write_montecarlo_index", "montecarlo_figures", "INDEX_NAME"]

INDEX_NAME = "index.html"
#: sorts a table.sortable by the clicked header (numbers as numbers, ascending then descending)
_SORT_JS = """
document.querySelectorAll('table.sortable').forEach(function(t){
  t.querySelectorAll('th').forEach(function(th, i){
    th.classList.add('sort');
    th.addEventListener('click', function(){
      const dir = th.dataset.dir === 'asc' ? -1 : 1;
      t.querySelectorAll('th').forEach(function(o){ delete o.dataset.dir; });
      th.dataset.dir = dir === 1 ? 'asc' : 'desc';
      const body = t.tBodies[0], rows = Array.from(body.rows);
      const key = function(r){ const c = r.cells[i]; return c.dataset.v !== undefined ? c.dataset.v : c.textContent; };
      rows.sort(function(a, b){
        const x = key(a), y = key(b), nx = parseFloat(x), ny = parseFloat(y);
        if (isNaN(nx) && isNaN(ny)) return x.localeCompare(y) * dir;
        if (isNaN(nx)) return 1; if (isNaN(ny)) return -1;
        return (nx - ny) * dir;
      });
      rows.forEach(function(r){ body.appendChild(r); });
    });
  });
});
"""


def _cell(v, nd: int = 3) -> str:
    """A cell showing ``v`` and sorting by its raw value."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '<td data-v="">–</td>'
    if isinstance(v, bool):
        return f'<td data-v="{int(v)}">{"yes" if v else "no"}</td>'
    if isinstance(v, float):
        return f'<td data-v="{v!r}">{v:.{nd}f}</td>'
    return f"<td>{esc(v)}</td>"


def table_html(rows: Sequence[Mapping[str, object]], cols: Sequence[Tuple[str, str]], out: Path,
               link_col: str = "case", table_id: str = "cases") -> str:
    """A sortable table; the ``link_col`` cell links to ``<value>/report.html`` where it exists."""
    head = "".join(f"<th>{esc(h)}</th>" for _, h in cols)
    body = []
    for r in rows:
        cells = []
        for k, _ in cols:
            v = r.get(k)
            if k == link_col and v is not None and (out / str(v) / "report.html").exists():
                cells.append(f'<td><a href="{esc(v)}/report.html">{esc(v)}</a></td>')
            else:
                cells.append(_cell(v))
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f'<table class="sortable" id="{table_id}"><thead><tr>{head}</tr></thead><tbody>{"".join(body)}</tbody></table>'


def write_study_index(out: Path, name: str, rows: Sequence[Mapping[str, object]],
                      cols: Sequence[Tuple[str, str]], figures: Sequence[Path], command: str) -> Path:
    """``out/index.html`` of a paper study: the table, links into each case's
    report, the study's PNG figures."""
    out = Path(out)
    body = [f"<h1>Study {esc(name)}</h1>", f'<div class="sub">{esc(command)}</div>',
            "<h2>Cases</h2>",
            '<div class="note">Click a header to sort; a case name opens that mission\'s report.</div>',
            table_html(rows, [("case", "case")] + [c for c in cols if c[0] != "case"], out)]
    if figures:
        body.append("<h2>Figures</h2>")
        body += [f'<p>{esc(Path(p).name)}<br><img class="fig" src="{esc(Path(p).name)}" '
                 f'alt="{esc(Path(p).name)}"></p>' for p in figures]
    return write_page(out / INDEX_NAME, page(f"study {name}", "\n".join(body), {}, extra_js=_SORT_JS))


#: the Monte Carlo distributions: (row key, axis title)
MC_METRICS = (("max_abs_altitude_error_m", "max |error| after settling (m)"),
              ("max_error_below_m", "max error below h_d (m)"),
              ("min_clearance_m", "min clearance (m)"),
              ("rms_altitude_error_m", "RMS error after settling (m)"))
#: the columns of the runs' table: (key, header)
MC_RUN_COLUMNS = (("run_id", "run"), ("system", "system"), ("speed_mps", "u (m/s)"), ("noise_std_m", "noise (m)"),
                  ("dropout_prob", "dropout"), ("status", "status"), ("success", "success"),
                  ("max_abs_altitude_error_m", "max (m)"), ("max_error_below_m", "below (m)"),
                  ("rms_altitude_error_m", "RMS (m)"), ("min_clearance_m", "clr (m)"),
                  ("contact_events", "contacts"), ("lost_bottom_lock_events", "lock losses"))
_SYS_COLORS = {"three-sounder": "#2ca02c", "altimeter": "#d62728"}


def montecarlo_figures(rows: Sequence[Mapping[str, object]]) -> Dict[str, Dict[str, object]]:
    """Per metric, a strip of every run against its speed (one trace per
    system, ``customdata`` the run id), and a box per system with its points."""
    figs: Dict[str, Dict[str, object]] = {}
    systems = sorted({str(r.get("system")) for r in rows}, key=lambda s: s != "three-sounder")
    for key, title in MC_METRICS:
        data = []
        for s in systems:
            pts = [r for r in rows if r.get("system") == s and r.get("status") == "ok"
                   and isinstance(r.get(key), (int, float)) and math.isfinite(r[key])]
            if not pts:
                continue
            color = _SYS_COLORS.get(s, "#1f77b4")
            data.append({"type": "scatter", "mode": "markers", "name": s, "legendgroup": s,
                         "x": array([float(r.get("speed_mps") or 0.0) for r in pts], 3),
                         "y": array([float(r[key]) for r in pts], 3), "xaxis": "x", "yaxis": "y",
                         "customdata": [str(r["run_id"]) for r in pts],
                         "marker": {"color": color, "size": 7, "opacity": 0.75,
                                    "symbol": ["x" if r.get("collided") else "circle" for r in pts]},
                         "hovertemplate": "%{customdata}<br>u %{x:.2f} m/s<br>%{y:.3f}<extra></extra>"})
            data.append({"type": "box", "name": s, "legendgroup": s, "showlegend": False,
                         "y": array([float(r[key]) for r in pts], 3), "xaxis": "x2", "yaxis": "y",
                         "customdata": [str(r["run_id"]) for r in pts], "boxpoints": "all", "jitter": 0.4,
                         "pointpos": 0, "marker": {"color": color, "size": 5}, "line": {"color": color}})
        figs[f"mc_{key}"] = {"data": data, "layout": {
            "height": 380, "margin": {"l": 70, "r": 20, "t": 30, "b": 50}, "hovermode": "closest",
            "title": {"text": title, "font": {"size": 14}},
            "xaxis": {"domain": [0.0, 0.68], "title": {"text": "speed (m/s)"}},
            "xaxis2": {"domain": [0.75, 1.0], "anchor": "y"}, "yaxis": {"title": {"text": title}}}}
    return figs


def _mission_traces(out: Path, rows: Sequence[Mapping[str, object]], h_d: float, every_s: float
                    ) -> Dict[str, Dict[str, list]]:
    """Each run's recorded trace (``out/traces/<run_id>.npz``), about one
    sample every ``every_s`` seconds: time, error, vehicle and seabed elevation."""
    traces = {}
    for r in rows:
        p = out / "traces" / f"{r['run_id']}.npz"
        if not p.exists():
            continue
        try:
            with np.load(p) as z:
                t, alt, zz = z["time"], z["altitude_true"], z["vehicle.z"]
        except (OSError, KeyError, ValueError):
            continue
        step = max(1, int(round(every_s / max(float(np.median(np.diff(t))) if len(t) > 1 else every_s, 1e-9))))
        k = np.unique(np.concatenate([np.arange(0, len(t), step), [len(t) - 1]])) if len(t) else np.arange(0)
        traces[str(r["run_id"])] = {"t": array(t[k], 2), "err": array(alt[k] - h_d, 2),
                                    "veh": array(-zz[k], 2), "sea": array(-(zz[k] + alt[k]), 2)}
    return traces


#: draws the clicked run's mission into the figure "mission"
_CLICK_JS = """
(function(){
const T = JSON.parse(document.getElementById('tfcosim-traces').textContent);
const R = JSON.parse(document.getElementById('tfcosim-runs').textContent);
function show(id){
  const tr = T[id], info = R[id] || '';
  document.getElementById('mission-title').textContent = id + ': ' + info;
  if (!tr) { document.getElementById('mission-title').textContent += ' (no trace recorded)'; return; }
  Plotly.react('mission', [
    {type:'scatter', mode:'lines', name:'altitude error (m)', x:tr.t, y:tr.err, yaxis:'y', line:{color:'#d62728'}},
    {type:'scatter', mode:'lines', name:'seabed (m)', x:tr.t, y:tr.sea, yaxis:'y2', line:{color:'sienna'}},
    {type:'scatter', mode:'lines', name:'vehicle −z (m)', x:tr.t, y:tr.veh, yaxis:'y2', line:{color:'#2ca02c'}}
  ], {height:520, hovermode:'x unified', margin:{l:70, r:20, t:20, b:45},
      xaxis:{title:{text:'time (s)'}, anchor:'y2'}, yaxis:{domain:[0.55, 1], title:{text:'altitude − h_d (m)'}},
      yaxis2:{domain:[0, 0.45], title:{text:'elevation (m)'}}}, {displaylogo:false, responsive:true});
  document.getElementById('mission').setAttribute('data-run', id);
}
window.tfcosimShowRun = show;
const first = Object.keys(T)[0];
if (first !== undefined) show(first);
for (const id of Object.keys(window.tfcosimFigures)) {
  if (!id.startsWith('mc_')) continue;
  document.getElementById(id).on('plotly_click', function(ev){
    if (ev.points.length) show(ev.points[0].customdata);
  });
}
})();
"""


def write_montecarlo_index(out: Path, rows: Sequence[Mapping[str, object]], summary: Mapping[str, object],
                           figures: Sequence[Path], h_d: float,
                           cols: Sequence[Tuple[str, str]] = MC_RUN_COLUMNS, trace_every_s: float = 2.0) -> Path:
    """``out/index.html`` of the Monte Carlo study."""
    out = Path(out)
    figs = montecarlo_figures(rows)
    traces = _mission_traces(out, rows, h_d, trace_every_s)
    info = {str(r["run_id"]): f"{r.get('system')}, {r.get('terrain')}, u {float(r.get('speed_mps') or 0):.2f} m/s, "
                              f"noise {float(r.get('noise_std_m') or 0):.2f} m, dropout "
                              f"{float(r.get('dropout_prob') or 0):.2f}, {r.get('status')}"
            for r in rows}
    systems = summary.get("systems") or {}
    srows = [{"system": k, **v} for k, v in systems.items()]
    scols = [("system", "system"), ("runs", "runs"), ("success_rate", "success rate"),
             ("contact_runs", "runs with contact"), ("max_abs_err_median_m", "max err median (m)"),
             ("max_abs_err_p95_m", "max err p95 (m)"), ("max_abs_err_max_m", "max err max (m)"),
             ("min_clearance_min_m", "min clearance (m)")]
    body = [f"<h1>Study montecarlo: {len(rows)} runs</h1>", f'<div class="sub">{esc(summary.get("command", ""))}</div>',
            "<h2>By system</h2>", table_html(srows, scols, out, link_col="", table_id="systems"), "<h2>Distributions</h2>",
            '<div class="note">Each point is one mission (× a seabed contact); click one to show that mission '
            "below.</div>"]
    body += [f'<div id="{k}" class="plot"></div>' for k in figs]
    body += ['<h2 id="mission-title">click a point above to show its mission</h2>',
             '<div id="mission" class="plot"></div>', "<h2>Runs</h2>",
             '<div class="note">Click a header to sort; a run id shows its mission above.</div>',
             _runs_table(rows, cols)]
    if figures:
        body.append("<h2>Figures</h2>")
        body += [f'<p><img class="fig" src="{esc(Path(p).name)}" alt="{esc(Path(p).name)}"></p>' for p in figures]
    blocks = (f'<script type="application/json" id="tfcosim-traces">{_dump(traces)}</script>'
              f'<script type="application/json" id="tfcosim-runs">{_dump(info)}</script>')
    body.append(blocks)
    return write_page(out / INDEX_NAME, page("study montecarlo", "\n".join(body), figs,
                                             extra_js=_SORT_JS + _CLICK_JS))


def _dump(obj) -> str:
    import json
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")


def _runs_table(rows: Sequence[Mapping[str, object]], cols: Sequence[Tuple[str, str]]) -> str:
    head = "".join(f"<th>{esc(h)}</th>" for _, h in cols)
    body = []
    for r in rows:
        cells = []
        for k, _ in cols:
            if k == "run_id":
                rid = esc(r.get("run_id"))
                cells.append(f'<td><a href="#mission-title" onclick="tfcosimShowRun(\'{rid}\')">{rid}</a></td>')
            else:
                cells.append(_cell(r.get(k)))
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f'<table class="sortable" id="runs"><thead><tr>{head}</tr></thead><tbody>{"".join(body)}</tbody></table>'
