"""Monte Carlo study on dask.distributed: ``tfcosim study montecarlo``.

Each run is the Table 3 mission geometry (start (−400, −400) at 40 m
altitude, goal (400, 400)) over a seeded random seabed of seven Gaussians
(terrain string ``random7:<seed>``, built by the SounderArray FMU itself:
:func:`components.seabed.random_gaussian_seabed`), at a random speed, with
random sensor noise and dropout. Every plan entry is run twice on the same
seeds: with the three sounders (extractor ``mode`` 0) and with the
single-altimeter baseline (``mode`` 1, the SSP parameter set
``baseline_altimeter``'s value), unless ``--no-baseline``.

Plan (:func:`plan`): run ``k`` of master seed ``S`` draws from
``numpy.random.Generator(PCG64([S, k]))``, in this order: the terrain seed
(integer in [0, 2³¹−1)), the speed U(:data:`MC_RANGES` ``speed_mps``), the
range-noise standard deviation U(``noise_std_m``), the per-beam per-ping
dropout probability U(``dropout_prob``) and the sounders' noise seed. So a
run's parameters depend only on (S, k): a larger ``--runs`` extends a plan
without changing its first runs.

Execution (:func:`run_plan`): one dask task per run (engine ``fmpy``: the
four FMUs under our master, in the worker process). The SSP archive is
shipped to the workers as bytes (``client.scatter``), so a remote cluster
needs the ``tfcosim`` package but no shared file system. A task never
raises: an exception becomes a row with ``status = "failed"`` and the
reason; a task lost by dask (a killed worker) is recorded the same way on
the client. Each finished run is written at once to
``OUT/rows/<run_id>.json``; a second invocation with the same ``--out``
skips every run that has a row (``--retry-failed`` reruns the failed ones)
and refuses a folder whose rows come from a different plan. At the end all
rows are collected into ``OUT/montecarlo.csv`` (one row per run),
``OUT/summary.json``, ``OUT/montecarlo.md`` and the plots.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import socket
import tempfile
import time as _time
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence

import numpy as np

from .results import atomic_write, write_json
from .evaluate import summarize_columns
from .tables import StudyContext, StudyError, command_line, markdown_table, write_table

__all__ = ["MC_RANGES", "START", "GOAL", "START_ALTITUDE_M", "plan", "run_one", "run_plan",
           "aggregate", "run_montecarlo_study", "SYSTEMS"]

#: Ranges of the per-run draws (uniform). Speeds: the paper's 1-3 m/s.
#: Noise: a single-beam echo sounder's range accuracy is of order 0.1 % of
#: the range to a few cm; 0-0.25 m at 10-20 m slant range is pessimistic.
#: Dropout: 0-10 % of pings per beam without a return (soft sediment,
#: aeration, steep incidence).
MC_RANGES = {"speed_mps": (1.0, 3.0), "noise_std_m": (0.0, 0.25), "dropout_prob": (0.0, 0.10)}
START = (-400.0, -400.0)
GOAL = (400.0, 400.0)
START_ALTITUDE_M = 40.0
#: --fast: start at h_d and simulate this long (s).
FAST_STOP_TIME = 60.0
FAST_START_ALTITUDE_M = 10.0
#: desired altitude of every run (m): the mission's h_d, not varied
H_D_M = 10.0
#: system name -> (run id prefix, extractor mode)
SYSTEMS = {"three-sounder": ("ts", 0), "altimeter": ("alt", 1)}
_INT31 = 2 ** 31 - 1


def plan(n_runs: int, seed: int = 0, fast: bool = False, baseline: bool = True) -> List[Dict[str, object]]:
    """The run specifications (JSON-serialisable dicts) of a Monte Carlo plan."""
    if not isinstance(n_runs, int) or n_runs < 1:
        raise StudyError(f"--runs {n_runs!r}: must be a positive integer")
    if not isinstance(seed, int) or seed < 0:
        raise StudyError(f"--seed {seed!r}: must be a non-negative integer")
    specs = []
    for k in range(n_runs):
        rng = np.random.Generator(np.random.PCG64([seed, k]))
        terrain_seed = int(rng.integers(0, _INT31))
        speed = float(rng.uniform(*MC_RANGES["speed_mps"]))
        noise = float(rng.uniform(*MC_RANGES["noise_std_m"]))
        dropout = float(rng.uniform(*MC_RANGES["dropout_prob"]))
        sounder_seed = int(rng.integers(0, _INT31))
        for system, (prefix, mode) in SYSTEMS.items():
            if mode == 1 and not baseline:
                continue
            specs.append({
                "run_id": f"{prefix}-{k:04d}", "index": k, "plan_seed": seed, "system": system, "mode": mode,
                "terrain": f"random7:{terrain_seed}", "speed_mps": speed, "noise_std_m": noise,
                "dropout_prob": dropout, "sounder_seed": sounder_seed,
                "start_altitude_m": FAST_START_ALTITUDE_M if fast else START_ALTITUDE_M,
                "stop_time_s": FAST_STOP_TIME if fast else None, "engine": "fmpy",
            })
    return specs


# ---------------------------------------------------------------------------
# one run (executes in a dask worker)
# ---------------------------------------------------------------------------
def _cached_ssp(sha: str, blob: Optional[bytes], path: Optional[str]) -> Path:
    if blob is None:
        return Path(path)
    p = Path(tempfile.gettempdir()) / "tfcosim-ssp-cache" / f"{sha}.ssp"
    if not p.exists():
        atomic_write(p, lambda f: f.write(blob), mode="wb")
    return p


def run_one(spec: Mapping[str, object], ssp_sha: str = "", ssp_blob: Optional[bytes] = None,
            ssp_path: Optional[str] = None) -> Dict[str, object]:
    """Run one Monte Carlo mission; never raises (a failure is a row)."""
    t0 = _time.perf_counter()
    row: Dict[str, object] = dict(spec)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    tmp = None
    try:
        from components.seabed import load_seabed
        from .run import RunConfig, run_mission
        ssp = _cached_ssp(ssp_sha, ssp_blob, ssp_path)
        seabed = load_seabed(str(spec["terrain"]))
        z0 = seabed.depth(*START) - float(spec["start_altitude_m"])
        sets = {("sounders", "terrain"): str(spec["terrain"]),
                ("sounders", "noise_std"): float(spec["noise_std_m"]),
                ("sounders", "dropout_prob"): float(spec["dropout_prob"]),
                ("sounders", "seed"): int(spec["sounder_seed"]),
                ("extractor", "mode"): int(spec["mode"]),
                ("vehicle", "x0"): START[0], ("vehicle", "y0"): START[1], ("vehicle", "z0"): z0,
                ("vehicle", "psi0"): math.atan2(GOAL[1] - START[1], GOAL[0] - START[0]),
                ("controller", "x_goal"): GOAL[0], ("controller", "y_goal"): GOAL[1]}
        cfg = RunConfig(ssp=ssp, speed=float(spec["speed_mps"]), engine=str(spec.get("engine", "fmpy")),
                        stop_time=spec.get("stop_time_s"), sets=sets, progress=False, plots=False,
                        stop_on_contact=False)   # keep flying: contacts are counted (success is False)
        tmp = Path(tempfile.mkdtemp(prefix=f"tfcosim-mc-{spec['run_id']}-"))
        res = run_mission(cfg, tmp)
        data = dict(res.outcome.data)
        data["time"] = res.outcome.time
        if res.outcome.data:
            row.update(summarize_columns(res.outcome.time, data, float(res.summary["h_d_m"]), GOAL))
        ok = res.outcome.status in ("ok", "collided")   # a collided run is a valid sample, not a success
        row.update({"status": "ok" if ok else "failed",
                    "reason": res.outcome.reason if not ok else (res.outcome.reason or ""),
                    "reached_goal": bool(res.summary.get("reached_goal")),
                    "sim_time_s": res.summary.get("sim_time_s"), "z0_m": z0})
    except Exception as e:  # noqa: BLE001 - a failed run is a result, not a lost task
        msg = str(e).strip().splitlines()[0] if str(e).strip() else ""
        row.update({"status": "failed", "reason": f"{type(e).__name__}: {msg}"[:500]})
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    row["wall_time_s"] = round(_time.perf_counter() - t0, 3)
    return row


# ---------------------------------------------------------------------------
# the plan on a cluster
# ---------------------------------------------------------------------------
def _row_path(out: Path, run_id: str) -> Path:
    return out / "rows" / f"{run_id}.json"


def _spec_key(spec: Mapping[str, object]) -> str:
    return json.dumps(spec, sort_keys=True)


def _load_done(out: Path, specs: Sequence[Mapping[str, object]]) -> Dict[str, Dict[str, object]]:
    done = {}
    for s in specs:
        p = _row_path(out, str(s["run_id"]))
        if not p.exists():
            continue
        try:
            rec = json.loads(p.read_text())
        except (OSError, ValueError):
            continue                       # an unreadable row is redone
        if _spec_key(rec.get("spec", {})) != _spec_key(s):
            raise StudyError(f"{p}: holds run {s['run_id']} of a different plan (other --seed, "
                             "--fast or code); use another --out")
        done[str(s["run_id"])] = rec["row"]
    return done


def _write_row(out: Path, spec: Mapping[str, object], row: Mapping[str, object]) -> None:
    write_json(_row_path(out, str(spec["run_id"])), {"spec": dict(spec), "row": dict(row)})


def run_plan(out: Path, specs: Sequence[Mapping[str, object]], ssp: Path, scheduler: Optional[str] = None,
             workers: int = 2, retry_failed: bool = False, quiet: bool = False) -> Dict[str, object]:
    """Run every spec that has no row yet in ``out/rows/``.

    Returns ``{"executed": [run ids], "skipped": [run ids], "rows": {id: row}}``.
    """
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as e:  # pragma: no cover - optional dependency
        raise StudyError(f"the montecarlo study needs dask.distributed ({e}); "
                         "pip install 'tfcosim[studies]'") from None
    out = Path(out)
    (out / "rows").mkdir(parents=True, exist_ok=True)
    ids = [str(s["run_id"]) for s in specs]
    if len(set(ids)) != len(ids):
        raise StudyError("Monte Carlo plan: duplicate run ids")
    done = _load_done(out, specs)
    todo = [s for s in specs if str(s["run_id"]) not in done
            or (retry_failed and done[str(s["run_id"])].get("status") != "ok")]
    skipped = [i for i in ids if i not in {str(s["run_id"]) for s in todo}]
    rows = dict(done)
    if not quiet and skipped:
        print(f"montecarlo: {len(skipped)} run(s) already in {out / 'rows'}, skipped", flush=True)
    if not todo:
        return {"executed": [], "skipped": skipped, "rows": rows}
    if not isinstance(workers, int) or workers < 1:
        raise StudyError(f"--workers {workers!r}: must be a positive integer")
    blob = Path(ssp).read_bytes()
    sha = hashlib.sha256(blob).hexdigest()[:20]
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    executed: List[str] = []
    futures = {}
    try:
        blob_f = client.scatter(blob, broadcast=True)
        token = f"{sha[:8]}-{int(_time.time() * 1e3) % 10 ** 9}"
        for s in todo:
            f = client.submit(run_one, dict(s), sha, blob_f, key=f"tfcosim-mc-{s['run_id']}-{token}",
                              pure=False, retries=0)
            futures[f.key] = (f, s)
        try:
            from tqdm import tqdm
            bar = tqdm(total=len(todo), unit="run", desc="montecarlo", disable=quiet, smoothing=0.1)
        except ImportError:  # pragma: no cover
            bar = None
        n_failed = 0
        for f in as_completed([f for f, _ in futures.values()]):
            _, s = futures[f.key]
            try:
                row = f.result()
            except Exception as e:  # noqa: BLE001 - lost task (killed worker, ...)
                row = dict(s)
                row.update({"status": "failed", "reason": f"dask: {type(e).__name__}: {e}"[:500]})
            _write_row(out, s, row)
            rows[str(s["run_id"])] = row
            executed.append(str(s["run_id"]))
            n_failed += row.get("status") != "ok"
            if bar is not None:
                bar.update(1)
                bar.set_postfix(failed=n_failed, refresh=False)
        if bar is not None:
            bar.close()
    except BaseException:
        for f, _ in futures.values():
            f.cancel()
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return {"executed": executed, "skipped": skipped, "rows": rows}


# ---------------------------------------------------------------------------
# tables and plots
# ---------------------------------------------------------------------------
TABLE_COLUMNS = ["run_id", "index", "system", "mode", "terrain", "speed_mps", "noise_std_m", "dropout_prob",
                 "sounder_seed", "status", "reason", "success", "reached_goal", "collided", "contact_events",
                 "min_clearance_m", "max_abs_altitude_error_m", "max_error_above_m", "max_error_below_m",
                 "rms_altitude_error_m", "settle_time_s", "stern_plane_saturation_fraction_settled",
                 "stern_plane_sign_flips_per_s", "stern_plane_mean_rate_deg_s", "stern_plane_rms_deg",
                 "lost_bottom_lock_events", "lost_bottom_lock_fraction", "sim_time_s", "wall_time_s", "z0_m",
                 "start_altitude_m", "stop_time_s", "plan_seed", "engine", "worker"]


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
        "ds_sat_frac_median": _pct([r.get("stern_plane_saturation_fraction_settled") for r in ok], 50),
    }


def aggregate(out: Path, specs: Sequence[Mapping[str, object]], rows: Mapping[str, Mapping[str, object]],
              quiet: bool = True, command: str = "", extra: Optional[Mapping[str, object]] = None
              ) -> Dict[str, object]:
    """Write montecarlo.csv, summary.json, montecarlo.md and the plots."""
    out = Path(out)
    table = []
    for s in specs:
        r = rows.get(str(s["run_id"]))
        if r is None:
            continue
        r = dict(r)
        r["success"] = _success(r)
        table.append(r)
    table.sort(key=lambda r: (r["system"] != "three-sounder", r["index"]))
    more = [c for c in (table[0].keys() if table else []) if c not in TABLE_COLUMNS]
    write_table(out / "montecarlo.csv", table, TABLE_COLUMNS + more)
    by_sys = {name: [r for r in table if r["system"] == name] for name in SYSTEMS}
    summ: Dict[str, object] = {"command": command, "runs_planned": len(specs), "runs_recorded": len(table),
                               "failed_runs": sum(r.get("status") != "ok" for r in table),
                               "ranges": {k: list(v) for k, v in MC_RANGES.items()},
                               "systems": {k: system_summary(v) for k, v in by_sys.items() if v}}
    # paired comparison on the same seeds
    ts = {r["index"]: r for r in by_sys["three-sounder"] if r.get("status") == "ok"}
    alt = {r["index"]: r for r in by_sys["altimeter"] if r.get("status") == "ok"}
    both = sorted(set(ts) & set(alt))
    if both:
        summ["paired"] = {
            "pairs": len(both),
            "altimeter_contact_three_sounder_none": sum(bool(alt[i].get("collided")) and not ts[i].get("collided")
                                                         for i in both),
            "three_sounder_contact_altimeter_none": sum(bool(ts[i].get("collided")) and not alt[i].get("collided")
                                                         for i in both),
            "three_sounder_lower_max_error": sum(
                (ts[i].get("max_abs_altitude_error_m") or math.inf)
                < (alt[i].get("max_abs_altitude_error_m") or math.inf) for i in both),
            "three_sounder_higher_min_clearance": sum((ts[i].get("min_clearance_m") or -math.inf)
                                                      > (alt[i].get("min_clearance_m") or -math.inf) for i in both),
        }
    failed = [r for r in table if r.get("status") != "ok"]
    summ["failures"] = [{"run_id": r["run_id"], "reason": r.get("reason", "")} for r in failed]
    figs = []
    if any(r.get("status") == "ok" for r in table):
        figs = _plots(out, by_sys)
    summ["figures"] = [p.name for p in figs]
    summ.update(extra or {})
    write_json(out / "summary.json", summ)
    cols = [("runs", "runs"), ("ok", "ok"), ("failed", "failed"), ("success_rate", "success rate"),
            ("contact_runs", "runs with contact"), ("contact_events", "contacts"),
            ("lock_loss_runs", "runs with lock loss"), ("lock_loss_events", "lock losses"),
            ("max_abs_err_median_m", "max err median (m)"), ("max_abs_err_p95_m", "max err p95 (m)"),
            ("max_abs_err_max_m", "max err max (m)"), ("rms_err_median_m", "RMS median (m)"),
            ("max_below_max_m", "max below h_d (m)"), ("max_above_max_m", "max above h_d (m)"),
            ("min_clearance_min_m", "min clearance (m)"), ("runs_below_half_h_d", "runs < h_d/2"),
            ("ds_sat_frac_median", "δs sat median")]
    srows = [{"system": k, **v} for k, v in summ["systems"].items()]
    md = (f"# Study `montecarlo`\n\nCommand: `{command}`\n\n"
          + markdown_table(srows, [("system", "system")] + cols))
    if "paired" in summ:
        p = summ["paired"]
        md += (f"\nSame seeds ({p['pairs']} pairs): altimeter contact where the three sounders had none: "
               f"{p['altimeter_contact_three_sounder_none']}; the reverse: "
               f"{p['three_sounder_contact_altimeter_none']}; three sounders with the smaller max error: "
               f"{p['three_sounder_lower_max_error']}.\n")
    if failed:
        md += "\nFailed runs:\n\n" + "".join(f"- `{r['run_id']}`: {r.get('reason', '')}\n" for r in failed)
    atomic_write(out / "montecarlo.md", lambda f: f.write(md))
    if not quiet:
        print(md)
    return summ


def _plots(out: Path, by_sys, dpi: int = 80) -> List[Path]:
    from .plots import pyplot as _plt
    from .evaluate import HULL_RADIUS_M
    plt = _plt()
    colors = {"three-sounder": "tab:green", "altimeter": "tab:red"}
    paths = []

    keys = (("max_error_below_m", "largest error below h_d, unsafe side (m)"),
            ("max_error_above_m", "largest error above h_d (m)"),
            ("rms_altitude_error_m", "RMS altitude error (m)"))
    fig, axs = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, (key, label) in zip(axs, keys):
        vals = {name: [r[key] for r in rows if r.get("status") == "ok" and r.get(key) is not None]
                for name, rows in by_sys.items()}
        allv = [v for vs in vals.values() for v in vs]
        if not allv:
            continue
        bins = np.linspace(min(0.0, min(allv)), max(allv) + 1e-9, 26)
        for name, v in vals.items():
            if v:
                ax.hist(v, bins=bins, alpha=0.55, color=colors[name], label=f"{name} ({len(v)})")
        ax.set_xlabel(label + ", after settling")
    for ax in axs:
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(out / "mc_error_hist.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for name, rows in by_sys.items():
        ok = [r for r in rows if r.get("status") == "ok" and r.get("min_clearance_m") is not None]
        if ok:
            ax.scatter([r["speed_mps"] for r in ok], [r["min_clearance_m"] for r in ok], s=12,
                       color=colors[name], alpha=0.7, label=name)
    ax.axhline(HULL_RADIUS_M, color="k", ls="--", lw=0.8, label=f"contact ({HULL_RADIUS_M} m)")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("min true altitude (m)")
    ax.set_title("clearance vs speed", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(out / "mc_clearance_vs_speed.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)

    edges = np.linspace(*MC_RANGES["speed_mps"], 5)
    fig, axs = plt.subplots(1, 2, figsize=(12, 3.8))
    width = (edges[1] - edges[0]) * 0.38
    crit = ((_success, "success rate (goal reached, no contact)"),
            (lambda r: _success(r) and (r.get("min_clearance_m") or 0.0) >= H_D_M / 2,
             f"success and min altitude ≥ h_d/2 ({H_D_M / 2:g} m)"))
    for ax, (fn, label) in zip(axs, crit):
        for j, (name, rows) in enumerate(by_sys.items()):
            rate, counts = [], []
            for a, b in zip(edges[:-1], edges[1:]):
                rr = [r for r in rows if a <= r["speed_mps"] < b or (b == edges[-1] and r["speed_mps"] == b)]
                counts.append(len(rr))
                rate.append(np.mean([fn(r) for r in rr]) if rr else np.nan)
            xs = (edges[:-1] + edges[1:]) / 2 + (j - 0.5) * width
            ax.bar(xs, rate, width=width, color=colors[name], alpha=0.8, label=name)
            for x_, r_, n_ in zip(xs, rate, counts):
                if n_:
                    ax.text(x_, (0 if np.isnan(r_) else r_) + 0.01, f"{r_:.2f}\n(n={n_})", ha="center", fontsize=7)
        ax.set_xticks((edges[:-1] + edges[1:]) / 2)
        ax.set_xticklabels([f"{a:.1f}–{b:.1f}" for a, b in zip(edges[:-1], edges[1:])])
        ax.set_xlabel("speed (m/s)")
        ax.set_title(label, fontsize=9)
        ax.set_ylim(0, 1.2)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    paths.append(out / "mc_success_rate.png")
    fig.savefig(paths[-1], dpi=dpi)
    plt.close(fig)
    return paths


def run_montecarlo_study(ctx: StudyContext) -> Dict[str, object]:
    from .run import default_ssp_path, ensure_built
    if ctx.engine != "fmpy":
        raise StudyError("montecarlo runs the FMUs (engine fmpy) in every task; --engine is not supported")
    n = ctx.runs if ctx.runs is not None else (4 if ctx.fast else 200)
    specs = plan(n, ctx.seed, fast=ctx.fast, baseline=ctx.baseline)
    ssp = ensure_built(Path(ctx.ssp) if ctx.ssp else default_ssp_path())
    res = run_plan(ctx.out, specs, ssp, scheduler=ctx.scheduler, workers=ctx.workers,
                   retry_failed=ctx.retry_failed, quiet=ctx.quiet)
    return aggregate(ctx.out, specs, res["rows"], quiet=ctx.quiet, command=command_line(ctx),
                     extra={"executed": len(res["executed"]), "skipped": len(res["skipped"]),
                            "scheduler": ctx.scheduler or f"LocalCluster({ctx.workers} processes)"})
