"""The run report: ``report.html`` in a run's folder (``tfcosim run``), and
one page for several runs side by side and overlaid (``tfcosim report
RUN_DIR...``).

The page holds the summary (status, reason, the metrics of summary.json,
its ``warnings``), the time series, the plan view and the along-track
profile (:mod:`.report_figures`), and links to the run's PNGs. It is a
single file that opens offline (:mod:`.html`).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import List, Mapping, Optional, Sequence

import numpy as np

from ..util.errors import BadInput
from .common import figure_title
from .html import esc, page, write_page
from .report_figures import COLORS, RunView, plan_figure, profile_figure, timeseries_figure

__all__ = ["RunView", "report_html", "write_report", "write_run_report", "load_run", "ReportError",
           "REPORT_NAME", "METRICS"]

REPORT_NAME = "report.html"
#: summary.json keys shown in the summary table: (key, label, format)
METRICS = (("status", "status", "{}"), ("reason", "reason", "{}"),
           ("max_abs_altitude_error_m", "max |error| after settling (m)", "{:.3f}"),
           ("rms_altitude_error_m", "RMS error after settling (m)", "{:.3f}"),
           ("max_error_above_m", "max error above h_d (m)", "{:.3f}"),
           ("max_error_below_m", "max error below h_d (m)", "{:.3f}"),
           ("settle_time_s", "settle time (s)", "{:.2f}"),
           ("min_clearance_m", "min clearance (m)", "{:.3f}"),
           ("contact_events", "seabed contacts", "{}"), ("first_contact_time_s", "first contact (s)", "{:.2f}"),
           ("reached_goal", "reached the goal", "{}"), ("final_goal_distance_m", "final goal distance (m)", "{:.1f}"),
           ("stern_plane_saturation_fraction_settled", "δs saturated after settling", "{:.3f}"),
           ("lost_bottom_lock_events", "bottom-lock losses", "{}"),
           ("sim_time_s", "simulated (s)", "{:.1f}"), ("wall_time_s", "wall clock (s)", "{:.2f}"),
           ("real_time_factor", "real-time factor", "{:.0f}"),
           ("terrain", "terrain", "{}"), ("speed_mps", "speed (m/s)", "{:g}"), ("h_d_m", "h_d (m)", "{:g}"),
           ("engine", "engine", "{}"), ("coupling", "coupling", "{}"))
_PNGS = ("track.png", "profile.png", "timeseries.png")


class ReportError(BadInput):
    """A run folder that cannot be reported (one line naming it; bad input, exit 2)."""


def _fmt(v, f: str) -> str:
    if v is None:
        return "–"
    if isinstance(v, float) and not np.isfinite(v):
        return "–"
    try:
        return f.format(v)
    except (ValueError, TypeError):
        return str(v)


def _status_cell(s: Mapping) -> str:
    st = str(s.get("status", "?"))
    return f'<span class="status-{"ok" if st == "ok" else "bad"}">{esc(st)}</span>'


def _summary_html(runs: Sequence[RunView]) -> str:
    """One column per run: its metrics; then every run's warnings."""
    many = len(runs) > 1
    head = "".join(f'<th style="color:{COLORS[i % len(COLORS)]}">{esc(r.label)}</th>' if many else ""
                   for i, r in enumerate(runs))
    rows = []
    for key, label, f in METRICS:
        if not any(key in r.summary for r in runs):
            continue
        cells = "".join(f"<td>{_status_cell(r.summary) if key == 'status' else esc(_fmt(r.summary.get(key), f))}"
                        "</td>" for r in runs)
        rows.append(f"<tr><td>{esc(label)}</td>{cells}</tr>")
    if many:
        links = "".join(f'<td><a href="{esc(r.href)}">{esc(r.href)}</a></td>' if r.href else "<td></td>"
                        for r in runs)
        rows.append(f"<tr><td>run report</td>{links}</tr>")
    table = f'<table class="kv"><tr><th></th>{head}</tr>{"".join(rows)}</table>' if many else \
        f'<table class="kv">{"".join(rows)}</table>'
    warn = []
    for r in runs:
        for w in r.summary.get("warnings") or ():
            warn.append(f'<div class="warn">⚠ {esc(r.label) + ": " if many else ""}{esc(w)}</div>')
    return table + "".join(warn)


def report_html(runs: Sequence[RunView], pngs: Sequence[str] = ()) -> str:
    """The page for ``runs`` (one: its report; several: overlaid, a legend
    group and a colour per run)."""
    if not runs:
        raise ReportError("no run to report")
    many = len(runs) > 1
    title = (f"{len(runs)} runs compared" if many else f"run {runs[0].label}")
    sub = "<br>".join(f'<span style="color:{COLORS[i % len(COLORS)]}">■</span> {esc(r.label)}: '
                      f"{esc(figure_title(r.summary))}" if many else esc(figure_title(r.summary))
                      for i, r in enumerate(runs))
    figs = {"timeseries": timeseries_figure(runs), "plan": plan_figure(runs), "profile": profile_figure(runs)}
    body = [f"<h1>{esc(title)}</h1>", f'<div class="sub">{sub}</div>', "<h2>Summary</h2>", _summary_html(runs),
            "<h2>Time series</h2>",
            '<div class="note">Drag to zoom (the four panels share the time axis), double-click to reset, '
            "hover for values; the shaded blue band is the settle band (±0.25 m about h_d), the grey span "
            "the initial descent, the purple line the settle time.</div>",
            '<div id="timeseries" class="plot"></div>',
            "<h2>Track over the seabed</h2>",
            '<div class="note">Plan view: east to the right, north up; hill-shaded seabed elevation '
            "(hover for the depth), the worst point after settling and any seabed contact marked.</div>",
            '<div id="plan" class="plot"></div>',
            "<h2>Profile along the track</h2>", '<div id="profile" class="plot"></div>']
    if pngs:
        body.append("<h2>Figures</h2>" + "".join(f'<p><a href="{esc(p)}">{esc(p)}</a></p>' for p in pngs))
    return page(title, "\n".join(body), figs)


def write_report(out_dir: Path, time: np.ndarray, data: Mapping[str, np.ndarray], seabed,
                 summary: Mapping, pngs: Optional[Sequence[str]] = None) -> Path:
    """Write ``report.html`` of the run in ``out_dir`` (what ``tfcosim run``
    calls), with links to ``pngs`` (default: the run's PNGs that exist;
    ``tfcosim run`` writes the page while the PNGs are drawn and names them)."""
    out_dir = Path(out_dir)
    run = RunView(out_dir.name, np.asarray(time, float), data, summary, seabed)
    if pngs is None:
        pngs = [p for p in _PNGS if (out_dir / p).exists()]
    return write_page(out_dir / REPORT_NAME, report_html([run], pngs))


def load_run(run_dir: Path, label: Optional[str] = None, seabed_loader=None) -> RunView:
    """A run folder's ``results.csv`` and ``summary.json`` as a :class:`RunView`
    (its seabed loaded from the summary's ``terrain``; None if that fails)."""
    from ..util.csvfile import read_csv
    run_dir = Path(run_dir)
    csv, sj = run_dir / "results.csv", run_dir / "summary.json"
    if not run_dir.is_dir():
        raise ReportError(f"{run_dir}: no such run folder")
    for p in (csv, sj):
        if not p.is_file():
            raise ReportError(f"{run_dir}: no {p.name} (not a tfcosim run folder)")
    try:
        summary = json.loads(sj.read_text())
        cols = read_csv(csv)
    except (OSError, ValueError) as e:
        raise ReportError(f"{run_dir}: unreadable results ({e})") from None
    missing = [c for c in ("time", "vehicle.x", "vehicle.y", "vehicle.z", "altitude_true") if c not in cols]
    if missing or not len(cols.get("time", ())):
        raise ReportError(f"{run_dir}: results.csv has no rows" if not missing else
                          f"{run_dir}: results.csv lacks {', '.join(missing)} (not a mission run; "
                          "tfcosim simulate writes its own report.html)")
    seabed = None
    try:
        from tfcosim_physics.seabed import load_seabed
        seabed = (seabed_loader or load_seabed)(str(summary.get("terrain", "table3")))
    except Exception:  # noqa: BLE001 - the report shows the track without the map
        seabed = None
    return RunView(label or run_dir.name, cols["time"], cols, summary, seabed)


def write_run_report(out: Path, run_dirs: Sequence[Path]) -> Path:
    """One page for several run folders (``tfcosim report``); each run is
    labelled by its folder name (made unique) and linked to its own report."""
    out = Path(out)
    labels: List[str] = []
    runs = []
    for d in run_dirs:
        d = Path(d)
        name = d.resolve().name
        lab, k = name, 2
        while lab in labels:
            lab, k = f"{name} ({k})", k + 1
        labels.append(lab)
        r = load_run(d, lab)
        own = d / REPORT_NAME
        if own.exists():
            import os
            r.href = os.path.relpath(own.resolve(), out.resolve().parent)
        runs.append(r)
    return write_page(out, report_html(runs))
