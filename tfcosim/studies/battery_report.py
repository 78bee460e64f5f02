"""``tfcosim study battery``: run the scenario battery (:mod:`tfcosim.studies.battery`),
write its table and figure.

Writes into ``--out``: ``battery.csv`` (one row per case, every metric),
``battery.md`` (the table: case, set, bound, ours, gap, too close, min
clearance, saturation, status, verdict, warnings; then the distributions per
set), ``battery.png`` (ours against the bound per case) and ``summary.json``
(the command, the distributions, the cases that miss a target). Cases run in
``--workers`` processes (0: in this one), longest first, with a progress bar.
"""
from __future__ import annotations

import math
import time as _time
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence

import numpy as np

from .battery import SETS, BatteryCase, cases as select_cases, error_limit, run_case
from ..util.files import atomic_write, write_json
from .tables import StudyError, command_line, markdown_table, write_table

__all__ = ["load_mission", "run_battery", "distribution", "write_report", "run_battery_study"]

TABLE = [("case", "case"), ("set", "set"), ("bound_m", "bound (m)"), ("max_abs_altitude_error_m", "ours (m)"),
         ("gap_m", "gap (m)"), ("max_error_below_m", "too close (m)"), ("min_clearance_m", "min clearance (m)"),
         ("stern_plane_saturation_fraction_settled", "sat"), ("status", "status"), ("verdict", "verdict"),
         ("warnings", "warnings")]
CSV_FIRST = ["case", "set", "family", "geometry", "speed_mps", "h_d_m", "faults", "heading_deg", "seed",
             "bound_m", "max_abs_altitude_error_m", "gap_m", "max_error_below_m", "too_close_limit_m",
             "min_clearance_m", "stern_plane_saturation_fraction_settled", "status", "verdict", "warnings",
             "followable", "exceeds_slope", "seabed_max_slope_deg", "gamma_max_deg", "turn_radius_m",
             "bound_below_m", "reason"]


def load_mission(ssp_path: Path, parameter_sets: Sequence[str] = (), work: Optional[Path] = None):
    """The mission's parameters (per component) and schedule from an SSP
    (its default bindings plus ``parameter_sets``)."""
    import tempfile
    from .. import ssp as sspmod
    from ..engines.reference_loop import params_from_description, prepare_reference
    with tempfile.TemporaryDirectory(dir=work) as d:
        desc = sspmod.read_ssp(Path(ssp_path), list(parameter_sets) or None, extract_dir=Path(d) / "ssp")
        base = params_from_description(desc)
        _, schedule = prepare_reference(desc, {}, None)
    return base, schedule


def _expected(c: BatteryCase) -> float:
    return c.length / c.speed


def run_battery(todo: Sequence[BatteryCase], base, schedule, workers: int = 2,
                quiet: bool = False, traces: Optional[Path] = None) -> List[Dict[str, object]]:
    """Rows of ``todo`` (in its order), run in ``workers`` processes (0: here);
    ``traces``: a folder for each case's figure (``--traces``)."""
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 0:
        raise StudyError(f"--workers {workers!r}: must be a non-negative integer (0: in this process)")
    try:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), unit="case", desc="battery", disable=quiet)
    except ImportError:  # pragma: no cover
        bar = None
    rows: Dict[str, Dict[str, object]] = {}

    def record(r):
        rows[str(r["case"])] = r
        if bar is not None:
            bar.update(1)
            bar.set_postfix(case=r["case"], refresh=False)

    try:
        order = sorted(todo, key=_expected, reverse=True)
        if workers == 0:
            for c in order:
                record(run_case(c, base, schedule, traces))
        else:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor, as_completed
            with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork")) as ex:
                futs = [ex.submit(run_case, c, base, schedule, traces) for c in order]
                for f in as_completed(futs):
                    record(f.result())
    finally:
        if bar is not None:
            bar.close()
    return [rows[c.name] for c in todo]


def _pct(vals, q):
    v = [float(x) for x in vals if x is not None and math.isfinite(float(x))]
    return float(np.percentile(v, q)) if v else None


def distribution(rows: Sequence[Mapping[str, object]]) -> Dict[str, object]:
    """Median, 95th percentile and worst of the metrics over the followable cases of ``rows``."""
    fol = [r for r in rows if r.get("followable")]
    out: Dict[str, object] = {"cases": len(rows), "followable": len(fol),
                              "pass": sum(r.get("verdict") == "pass" for r in fol),
                              "contact": sum(bool(r.get("collided")) for r in rows)}
    for key, name in (("max_abs_altitude_error_m", "max_err"), ("gap_m", "gap"),
                      ("max_error_below_m", "too_close"), ("stern_plane_saturation_fraction_settled", "sat")):
        vals = [r.get(key) for r in fol]
        out[name] = {"median": _pct(vals, 50), "p95": _pct(vals, 95), "worst": _pct(vals, 100)}
    out["min_clearance_fraction_worst"] = _pct([r["min_clearance_m"] / r["h_d_m"] for r in rows
                                                if r.get("min_clearance_m") is not None], 0)
    return out


def _dist_md(dists: Mapping[str, Mapping[str, object]]) -> str:
    lines = ["| set | cases | followable | pass | max err median / p95 / worst (m) | gap median / p95 / worst (m) "
             "| too close worst (m) | sat worst | min clearance / h_d |", "|" + "---|" * 9]
    f = lambda v: "n/a" if v is None else f"{v:.2f}"            # noqa: E731
    for name, d in dists.items():
        me, gp = d["max_err"], d["gap"]
        lines.append(f"| {name} | {d['cases']} | {d['followable']} | {d['pass']} | {f(me['median'])} / "
                     f"{f(me['p95'])} / {f(me['worst'])} | {f(gp['median'])} / {f(gp['p95'])} / {f(gp['worst'])} | "
                     f"{f(d['too_close']['worst'])} | {f(d['sat']['worst'])} | {f(d['min_clearance_fraction_worst'])} |")
    return "\n".join(lines) + "\n"


def plot_battery(path: Path, rows: Sequence[Mapping[str, object]]) -> Path:
    """Ours against the bound per case (log scale), one panel per set."""
    from ..plots.common import new_figure, save
    sets = [s for s in SETS if any(r["set"] == s for r in rows)]
    fig = new_figure(figsize=(max(8.0, 0.28 * len(rows)), 3.6 * len(sets)))
    axes = np.atleast_1d(fig.subplots(len(sets), 1))
    for ax, s in zip(axes, sets):
        rs = [r for r in rows if r["set"] == s]
        x = np.arange(len(rs))
        fl = np.array([bool(r.get("followable")) for r in rs])
        bnd = np.array([r.get("bound_m") if r.get("bound_m") is not None else np.nan for r in rs], float)
        ours = np.array([r.get("max_abs_altitude_error_m") if r.get("max_abs_altitude_error_m") is not None
                         else np.nan for r in rs], float)
        floor = 0.01
        ax.bar(x, np.maximum(bnd, floor), color="0.8", label="bound")
        lim = np.array([error_limit(r) if r.get("bound_m") is not None else np.nan for r in rs], float)
        ax.plot(x, lim, "_", color="k", ms=10, mew=1.5, label="target: bound + 0.5 m (altitude cases 0.05 h_d + 0.3 m)")
        ok = np.array([r.get("verdict") == "pass" for r in rs])
        ax.plot(x[ok], np.maximum(ours, floor)[ok], "o", color="tab:green", label="ours, targets met")
        bad = fl & ~ok
        ax.plot(x[bad], np.maximum(ours, floor)[bad], "o", color="tab:red", label="ours, target missed")
        ax.plot(x[~fl], np.maximum(ours, floor)[~fl], "x", color="tab:gray", label="ours, not followable")
        ax.set_yscale("log")
        ax.set_ylim(floor * 0.8, 100.0)          # room for the legend above the points
        ax.set_xticks(x)
        ax.set_xticklabels([r["case"] for r in rs], rotation=70, ha="right", fontsize=7)
        ax.set_ylabel("max |altitude error| (m)")
        ax.set_title(f"{s} set: max |err| after settling vs the physical bound (bars at 0.01 m: bound 0)")
        ax.grid(True, axis="y", which="both", alpha=0.3)
        ax.legend(fontsize=7, ncol=5, loc="upper left")
    fig.tight_layout()
    return save(fig, path)


def write_report(out: Path, rows: Sequence[Mapping[str, object]], command: str = "",
                 quiet: bool = True) -> Dict[str, object]:
    """battery.csv, battery.md, battery.png and summary.json in ``out``."""
    out = Path(out)
    more = sorted({k for r in rows for k in r} - set(CSV_FIRST))
    write_table(out / "battery.csv", rows, CSV_FIRST + more)
    dists = {s: distribution([r for r in rows if r["set"] == s]) for s in SETS if any(r["set"] == s for r in rows)}
    missed = [{"case": r["case"], "verdict": r["verdict"]} for r in rows if str(r["verdict"]).startswith("fail")]
    fig = plot_battery(out / "battery.png", rows) if any(r.get("bound_m") is not None for r in rows) else None
    summ = {"command": command, "cases": len(rows), "distributions": dists, "missed": missed,
            "not_followable": [r["case"] for r in rows if r.get("followable") is False],
            "failed": [r["case"] for r in rows if r.get("status") != "ok"],
            "figures": [fig.name] if fig else []}
    write_json(out / "summary.json", summ)
    md = (f"# Study `battery`\n\nCommand: `{command}`\n\nDistributions over the followable cases:\n\n"
          + _dist_md(dists) + "\n" + markdown_table(rows, TABLE))
    atomic_write(out / "battery.md", lambda f: f.write(md))
    if not quiet:
        print(md)
    return summ


def run_battery_study(ctx) -> Dict[str, object]:
    """The study of the command line (``ctx``: a StudyContext with set_name, case_names, workers)."""
    from ..mission.run import default_ssp_path
    if ctx.engine not in ("fmpy", "reference"):
        raise StudyError("the battery runs the components in-process (the reference loop); --engine does not apply")
    try:
        import scipy.optimize  # noqa: F401 - the bound's linear programmes
    except ImportError:  # pragma: no cover
        raise StudyError("the battery's bound needs scipy; pip install 'tfcosim[studies]'") from None
    try:
        todo = select_cases(ctx.set_name, list(ctx.case_names) or None, ctx.seeds)
    except ValueError as e:
        raise StudyError(str(e)) from None
    ctx.out.mkdir(parents=True, exist_ok=True)
    t0 = _time.perf_counter()
    base, schedule = load_mission(ctx.ssp or default_ssp_path(), ctx.parameter_sets, ctx.out)
    traces = None
    if ctx.traces:
        traces = ctx.out / "traces"
        traces.mkdir(exist_ok=True)
    rows = run_battery(todo, base, schedule, ctx.workers, ctx.quiet, traces)
    summ = write_report(ctx.out, rows, command_line(ctx), quiet=ctx.quiet)
    summ["wall_time_s"] = round(_time.perf_counter() - t0, 1)
    write_json(ctx.out / "summary.json", summ)
    return summ
