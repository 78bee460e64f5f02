"""Monte Carlo study on dask.distributed: ``tfcosim study montecarlo``; this
module holds the study (:func:`run_montecarlo_study`) and its aggregation
(the table, the summary, the report), and re-exports the names of the plan
and the runner, which live in their own modules by concern:

- :mod:`tfcosim.studies.mc_plan` — the plan: what each run draws, from which seed;
- :mod:`tfcosim.studies.mc_run` — one mission, the rows on disk (the resume), the runner;
- :mod:`tfcosim.studies.mc_dask` — the runner's dask driver;
- :mod:`tfcosim.studies.mc_figures` — the figures.

Each run is the Table 3 mission geometry (start (−400, −400) at 40 m
altitude, goal (400, 400)) over a seeded random seabed of seven Gaussians
(terrain string ``random7:<seed>``, built by the SounderArray FMU itself:
:func:`components.seabed.random_gaussian_seabed`), at a random speed, with
random sensor noise and dropout. Every plan entry is run twice on the same
seeds: with the three sounders (extractor ``mode`` 0) and with the
single-altimeter baseline (``mode`` 1, the SSP parameter set
``baseline_altimeter``'s value), unless ``--no-baseline``. Execution
(:func:`run_plan`): one dask task per run (engine ``fmpy``: the four FMUs
under our master, in the worker process), or ``--workers 0`` in this
process; each finished run is written at once to ``OUT/rows/<run_id>.json``
and a second invocation resumes. At the end all rows are collected into
``OUT/montecarlo.csv`` (one row per run), ``OUT/summary.json``,
``OUT/montecarlo.md`` and the plots.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, Mapping, Optional, Sequence

import numpy as np

from ..util.files import atomic_write, write_json
from .mc_plan import (FAST_START_ALTITUDE_M, FAST_STOP_TIME, GOAL, H_D_M, MC_ENGINES, MC_RANGES, START,
                      START_ALTITUDE_M, SYSTEMS, WATER_RANGES, expected_length, plan)
from .mc_run import (RUN_COLUMNS, STOP_TIME_MARGIN, TRACE_COLUMNS, mission_parameters, run_metrics, run_one,
                     run_plan, stop_time)
from .tables import command_line, markdown_table, write_table

__all__ = ["MC_RANGES", "START", "GOAL", "START_ALTITUDE_M", "plan", "run_one", "run_plan",
           "aggregate", "run_montecarlo_study", "SYSTEMS", "MC_ENGINES", "FAST_STOP_TIME",
           "FAST_START_ALTITUDE_M", "H_D_M", "expected_length", "RUN_COLUMNS", "TRACE_COLUMNS",
           "STOP_TIME_MARGIN", "mission_parameters", "stop_time", "run_metrics", "system_summary",
           "TABLE_COLUMNS"]


# ---------------------------------------------------------------------------
# tables and plots
# ---------------------------------------------------------------------------
TABLE_COLUMNS = ["run_id", "index", "system", "mode", "terrain", "speed_mps", "noise_std_m", "dropout_prob",
                 "sounder_seed", "status", "reason", "success", "reached_goal", "collided", "contact_events",
                 "min_clearance_m", "max_abs_altitude_error_m", "max_error_above_m", "max_error_below_m",
                 "rms_altitude_error_m", "settle_time_s", "stern_plane_saturation_fraction",
                 "stern_plane_saturation_fraction_settled", "stern_plane_sign_flips_per_s",
                 "stern_plane_mean_rate_deg_s", "stern_plane_rms_deg", "lost_bottom_lock_events",
                 "lost_bottom_lock_fraction", "first_contact_time_s", "final_goal_distance_m", "sim_time_s",
                 "wall_time_s", "cpu_time_s", "z0_m", "start_altitude_m", "stop_time_s", "plan_seed", "engine",
                 "worker"]


#: interval of the trace each run records for its view in index.html (s)
TRACE_DT_S = 2.0


def _success(r: Mapping[str, object]) -> bool:
    return r.get("status") == "ok" and bool(r.get("reached_goal")) and not r.get("collided")


def _pct(vals, q):
    v = [x for x in vals if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def system_summary(rows: Sequence[Mapping[str, object]]) -> Dict[str, object]:
    ok = [r for r in rows if r.get("status") == "ok"]
    err = [r.get("max_abs_altitude_error_m") for r in ok]
    return {
        "runs": len(rows), "ok": len(ok), "failed": len(rows) - len(ok),
        "success": sum(_success(r) for r in rows),
        "success_rate": (sum(_success(r) for r in rows) / len(rows)) if rows else None,
        "reached_goal": sum(bool(r.get("reached_goal")) for r in ok),
        "contact_runs": sum(bool(r.get("collided")) for r in ok),
        "contact_events": sum(int(r.get("contact_events") or 0) for r in ok),
        "lock_loss_runs": sum(int(r.get("lost_bottom_lock_events") or 0) > 0 for r in ok),
        "lock_loss_events": sum(int(r.get("lost_bottom_lock_events") or 0) for r in ok),
        "max_abs_err_median_m": _pct(err, 50), "max_abs_err_p95_m": _pct(err, 95),
        "max_abs_err_max_m": _pct(err, 100),
        "rms_err_median_m": _pct([r.get("rms_altitude_error_m") for r in ok], 50),
        "min_clearance_min_m": _pct([r.get("min_clearance_m") for r in ok], 0),
        "min_clearance_p5_m": _pct([r.get("min_clearance_m") for r in ok], 5),
        "runs_below_half_h_d": sum((r.get("min_clearance_m") or 0.0) < H_D_M / 2 for r in ok),
        "max_below_median_m": _pct([r.get("max_error_below_m") for r in ok], 50),
        "max_below_max_m": _pct([r.get("max_error_below_m") for r in ok], 100),
        "max_above_max_m": _pct([r.get("max_error_above_m") for r in ok], 100),
        "stern_plane_saturation_median": _pct([r.get("stern_plane_saturation_fraction") for r in ok], 50),
        "stern_plane_saturation_settled_median": _pct([r.get("stern_plane_saturation_fraction_settled") for r in ok], 50),
    }


def aggregate(out: Path, specs: Sequence[Mapping[str, object]], rows: Mapping[str, Mapping[str, object]],
              quiet: bool = True, command: str = "", extra: Optional[Mapping[str, object]] = None
              ) -> Dict[str, object]:
    """Write montecarlo.csv, summary.json, montecarlo.md and the plots."""
    out = Path(out)
    water = any("beam_width_deg" in sp for sp in specs)
    table = _table(specs, rows)
    more = [c for c in (table[0].keys() if table else []) if c not in TABLE_COLUMNS]
    write_table(out / "montecarlo.csv", table, TABLE_COLUMNS + more)
    by_sys = {name: [r for r in table if r["system"] == name] for name in SYSTEMS}
    summ: Dict[str, object] = {"command": command, "runs_planned": len(specs), "runs_recorded": len(table),
                               "failed_runs": sum(r.get("status") != "ok" for r in table),
                               "ranges": {k: list(v) for k, v in MC_RANGES.items()
                                          if not (water and k == "speed_mps")},
                               "systems": {k: system_summary(v) for k, v in by_sys.items() if v}}
    if water:
        summ["water_ranges"] = {k: list(v) for k, v in WATER_RANGES.items()}
    paired = _paired(by_sys)
    if paired:
        summ["paired"] = paired
    ratio = _median_ratio(summ["systems"])
    if ratio is not None:
        summ["max_err_median_ratio"] = ratio
    failed = [r for r in table if r.get("status") != "ok"]
    summ["failures"] = [{"run_id": r["run_id"], "reason": r.get("reason", "")} for r in failed]
    figs = []
    if any(r.get("status") == "ok" for r in table):
        from .mc_figures import plot_montecarlo
        figs = plot_montecarlo(out, by_sys, MC_RANGES["speed_mps"], H_D_M)
    summ["figures"] = [p.name for p in figs]
    summ.update(extra or {})
    write_json(out / "summary.json", summ)
    from ..plots.index import write_montecarlo_index
    write_montecarlo_index(out, table, summ, figs, H_D_M)
    md = _report(summ, command, failed)
    atomic_write(out / "montecarlo.md", lambda f: f.write(md))
    if not quiet:
        print(md)
    return summ


def _table(specs: Sequence[Mapping[str, object]], rows: Mapping[str, Mapping[str, object]]) -> list:
    """The recorded rows in plan order with ``success``, three-sounder runs first."""
    table = []
    for s in specs:
        r = rows.get(str(s["run_id"]))
        if r is None:
            continue
        r = dict(r)
        r["success"] = _success(r)
        table.append(r)
    table.sort(key=lambda r: (r["system"] != "three-sounder", r["index"]))
    return table


def _paired(by_sys: Mapping[str, Sequence[Mapping[str, object]]]) -> Optional[Dict[str, int]]:
    """The paired comparison of the two systems on the same seeds (runs ok
    in both); None without such a pair."""
    ts = {r["index"]: r for r in by_sys["three-sounder"] if r.get("status") == "ok"}
    alt = {r["index"]: r for r in by_sys["altimeter"] if r.get("status") == "ok"}
    both = sorted(set(ts) & set(alt))
    if not both:
        return None
    return {
        "pairs": len(both),
        "altimeter_contact_three_sounder_none": sum(bool(alt[i].get("collided")) and not ts[i].get("collided")
                                                     for i in both),
        "three_sounder_contact_altimeter_none": sum(bool(ts[i].get("collided")) and not alt[i].get("collided")
                                                     for i in both),
        "three_sounder_lower_max_error": sum((ts[i].get("max_abs_altitude_error_m") or math.inf)
                                             < (alt[i].get("max_abs_altitude_error_m") or math.inf) for i in both),
        "max_error_ratio_median": _pct([(ts[i].get("max_abs_altitude_error_m") or math.nan)
                                        / (alt[i].get("max_abs_altitude_error_m") or math.nan) for i in both], 50),
        "three_sounder_higher_min_clearance": sum((ts[i].get("min_clearance_m") or -math.inf)
                                                  > (alt[i].get("min_clearance_m") or -math.inf) for i in both),
    }


def _median_ratio(systems: Mapping[str, Mapping[str, object]]) -> Optional[float]:
    """The three sounders' median max |error| over the altimeter's (None without both)."""
    ts, alt = systems.get("three-sounder", {}), systems.get("altimeter", {})
    a, b = ts.get("max_abs_err_median_m"), alt.get("max_abs_err_median_m")
    return (a / b) if (a is not None and b) else None


#: the columns of montecarlo.md's table: (summary key, heading)
REPORT_COLUMNS = [("runs", "runs"), ("ok", "ok"), ("failed", "failed"), ("success_rate", "success rate"),
                  ("contact_runs", "runs with contact"), ("contact_events", "contacts"),
                  ("lock_loss_runs", "runs with lock loss"), ("lock_loss_events", "lock losses"),
                  ("max_abs_err_median_m", "max err median (m)"), ("max_abs_err_p95_m", "max err p95 (m)"),
                  ("max_abs_err_max_m", "max err max (m)"), ("rms_err_median_m", "RMS median (m)"),
                  ("max_below_max_m", "max below h_d (m)"), ("max_above_max_m", "max above h_d (m)"),
                  ("min_clearance_min_m", "min clearance (m)"), ("runs_below_half_h_d", "runs < h_d/2"),
                  ("stern_plane_saturation_median", "δs sat median")]


def _report(summ: Mapping[str, object], command: str, failed: Sequence[Mapping[str, object]]) -> str:
    """montecarlo.md: the systems' table, the paired comparison, the failed runs."""
    srows = [{"system": k, **v} for k, v in summ["systems"].items()]
    md = (f"# Study `montecarlo`\n\nCommand: `{command}`\n\n"
          + markdown_table(srows, [("system", "system")] + REPORT_COLUMNS))
    if "paired" in summ:
        p = summ["paired"]
        md += (f"\nSame seeds ({p['pairs']} pairs): altimeter contact where the three sounders had none: "
               f"{p['altimeter_contact_three_sounder_none']}; the reverse: "
               f"{p['three_sounder_contact_altimeter_none']}; three sounders with the smaller max error: "
               f"{p['three_sounder_lower_max_error']}.\n")
    if "max_err_median_ratio" in summ:
        md += (f"\nMedian max |error|, three sounders over the altimeter: {summ['max_err_median_ratio']:.3f} "
               "(the medians' ratio)"
               + (f"; median of the paired ratios {summ['paired']['max_error_ratio_median']:.3f}"
                  if summ.get("paired", {}).get("max_error_ratio_median") is not None else "") + ".\n")
    if "water_ranges" in summ:
        md += ("\nWater and sensors drawn per mission (uniform): "
               + ", ".join(f"{k} {a:g}..{b:g}" for k, (a, b) in summ["water_ranges"].items()) + ".\n")
    if summ.get("timing"):
        from .mc_timing import timing_line
        md += "\n" + timing_line(summ["timing"])
    if failed:
        md += "\nFailed runs:\n\n" + "".join(f"- `{r['run_id']}`: {r.get('reason', '')}\n" for r in failed)
    return md


def run_montecarlo_study(ctx) -> Dict[str, object]:
    """The study of the command line; ``ctx``: the study's options (a
    ``StudyContext``: out, fast, engine, ssp, quiet, argv, runs, seed,
    scheduler, workers, retry_failed, baseline, water)."""
    from ..mission.run import default_ssp_path, ensure_built
    n = ctx.runs if ctx.runs is not None else (4 if ctx.fast else 200)
    specs = plan(n, ctx.seed, fast=ctx.fast, baseline=ctx.baseline, engine=ctx.engine,
                 water=bool(getattr(ctx, "water", False)))
    ssp = ensure_built(Path(ctx.ssp) if ctx.ssp else default_ssp_path())
    res = run_plan(ctx.out, specs, ssp, scheduler=ctx.scheduler, workers=ctx.workers,
                   retry_failed=ctx.retry_failed, quiet=ctx.quiet, trace_dt=TRACE_DT_S)
    return aggregate(ctx.out, specs, res["rows"], quiet=ctx.quiet, command=command_line(ctx),
                     extra={"executed": len(res["executed"]), "skipped": len(res["skipped"]),
                            "timing": res["timing"],
                            "scheduler": ctx.scheduler or (f"LocalCluster({ctx.workers} processes)" if ctx.workers
                                                          else "in this process")})
