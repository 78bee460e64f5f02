"""``tfcosim bench`` / ``python -m benchmarks``: every engine on the Table 3
mission in one process, plus the orchestration micro-benchmark, the batch
(Monte Carlo) set-up costs and a cProfile split of the fmpy-master run.

The Table 3 mission runs to a fixed stop time (566 s: 28 300 vehicle steps,
1 132 sonar ticks), never to the goal, so every engine does the same work.
Runs are interleaved engine by engine (round robin) so a change in machine
load hits every row alike. Each run is checked against the reference loop's
final vehicle position; a row that fails the check is flagged and left out
of the targets.

Results: a table on stdout, everything (with machine info) as JSON in
``--out`` (default ``runs/bench/bench.json``). See ``docs/performance.md``.
"""
from __future__ import annotations

import argparse
import gc
import json
import math
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional

from tfcosim.util.errors import BadInput

from tfcosim.cosim.schedule import BASE_STEP

from tfcosim.mission import scenarios

from .checks import plausibility as _plausibility, verify as _verify
from .report import format_report

__all__ = ["add_arguments", "main", "run_benchmark", "format_report", "TABLE3_STOP", "TINY_STOP", "TARGETS",
           "HELP"]

#: the Table 3 mission's fixed stop time of a run that must do the whole mission's work
TABLE3_STOP = scenarios.SCENARIOS["table3"].full_stop_s
TINY_STOP = 4.0
#: s simulated in the untimed warm-up run of each engine (loads and initialises everything once)
WARMUP_STOP = 20.0
BASE = BASE_STEP
#: targets (docs/performance.md): name -> (description, comparison, value)
TARGETS = {
    "master_over_reference": ("(b) fmpy-master / (a) reference, median wall time", "<=", 1.6),
    "physics_python_over_compiled": ("reference-python / reference: the physics as Python source over compiled",
                                     ">=", 2.0),
    "master_over_reference_python": ("fmpy-master-python / reference-python: the FMI layer over Python physics",
                                     "<=", 1.6),
    "libcosim_over_master": ("libcosim / fmpy-master", ">=", 3.0),
    "ecos_over_master": ("Ecos / fmpy-master", ">=", 3.0),
    "cofmupy_over_master": ("CoFmuPy / fmpy-master", ">=", 3.0),
    "master_real_time_factor": ("Table 3 through the FMUs, simulated s per wall s", ">=", 500.0),
    "process_libcosim_bare_over_ours": ("whole process: libcosim bare run / tfcosim run --no-plots, pair by pair",
                                        ">=", 4.0),
    "process_ecos_bare_over_ours": ("whole process: Ecos bare run / tfcosim run --no-plots, pair by pair", ">=", 3.0),
    "plots_ratio": ("whole process, default mission: tfcosim run with plots / without, pair by pair", "<=", 1.3),
    "import_time_s": ("import of tfcosim run (s, over a bare interpreter)", "<=", 0.3),
    "setup_reuse_ms": ("Monte Carlo set-up of a reused run (ms, one-tick run with the instances kept)", "<=", 5.0),
    "montecarlo_400_min_reference": ("Monte Carlo 200 + 200 missions on 2 workers, --engine reference (min, "
                                     "worker CPU per mission x 400 / 2)", "<=", 4.0),
    "montecarlo_400_min_fmpy": ("Monte Carlo 200 + 200 missions on 2 workers, through the FMUs (min)", "<=", 4.0),
}
#: sections besides the mission rows (each can be left out with --skip)
SECTIONS = ("micro", "components", "batch", "mc-workers", "profile", "csv", "process", "startup", "grid")
EXIT_OURS_FAILED = 3
#: one line for `tfcosim --help` (this module is the `bench` subcommand, registered in
#: pyproject.toml under the entry-point group tfcosim.commands)
HELP = "benchmarks side by side"
#: rows that step every component at the base rate (their physics baseline is reference-single)
SINGLE_RATE_ROWS = ("reference-single", "fmpy-master-single", "cofmupy", "fmpy-simulate-ssp")
#: rows whose physics runs as Python source (their physics baseline is reference-python)
PYTHON_ROWS = ("reference-python", "fmpy-master-python")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=int, default=5, help="timed runs per engine (default 5; --tiny: 1)")
    p.add_argument("--out", default=str(Path("runs") / "bench" / "bench.json"),
                   help="JSON result file (default runs/bench/bench.json)")
    p.add_argument("--tiny", action="store_true",
                   help=f"{TINY_STOP:g} s simulated, 1 run, no warm-up, short micro-benchmarks: "
                        "every section still runs")
    p.add_argument("--ssp", help="SSP file (default build/terrain_following.ssp, built if missing)")
    p.add_argument("--stop-time", type=float, help=f"simulated time (default {TABLE3_STOP:g} s; --tiny {TINY_STOP:g} s)")
    p.add_argument("--engines", help="comma-separated subset of the mission rows (default all)")
    p.add_argument("--skip", default="", help="comma-separated sections to leave out: " + ",".join(SECTIONS))
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def main(args) -> int:
    res = run_benchmark(args)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(res, indent=1, default=_json_default) + "\n")
    tmp.replace(out)
    print(format_report(res))
    print(f"\nJSON: {out}")
    ours = {r["key"]: r for r in res["rows"]}
    for key in ("reference", "fmpy-master"):
        r = ours.get(key)
        if r is not None and not r.get("verified"):
            return EXIT_OURS_FAILED
    return 0


def _json_default(o):
    try:
        import numpy as np
        if isinstance(o, np.generic):
            return o.item()
    except ImportError:  # pragma: no cover
        pass
    return str(o)


# ---------------------------------------------------------------- the run
def _log(args, msg):
    if not getattr(args, "quiet", False):
        print(msg, file=sys.stderr, flush=True)


def run_benchmark(args) -> Dict:
    from tfcosim import ssp as sspmod
    from tfcosim.engines.reference_loop import params_from_description
    from tfcosim.build.cache import default_ssp_path, ensure_built

    from .machine import machine_info
    from .mission import make_engines
    from .rowbase import Context, Unavailable, err as _err

    tiny = bool(args.tiny)
    runs = 1 if tiny else int(args.runs)
    if runs < 1:
        raise BadInput(f"--runs {args.runs}: must be at least 1")
    stop = float(args.stop_time) if args.stop_time is not None else (TINY_STOP if tiny else TABLE3_STOP)
    n_ticks = int(round(stop / BASE))
    if not (math.isfinite(stop) and stop > 0 and abs(n_ticks * BASE - stop) < 1e-9 * max(1.0, stop)):
        raise BadInput(f"--stop-time {stop!r}: must be a positive whole number of {BASE:g} s steps")
    keys = [k.strip() for k in args.engines.split(",") if k.strip()] if getattr(args, "engines", None) else None
    skip = {s.strip() for s in (getattr(args, "skip", "") or "").split(",") if s.strip()}
    bad_skip = skip - set(SECTIONS)
    if bad_skip:
        raise BadInput(f"--skip {','.join(sorted(bad_skip))}: choose from {', '.join(SECTIONS)}")
    engines = make_engines(keys)
    ssp_path = ensure_built(Path(args.ssp) if args.ssp else default_ssp_path()).resolve()
    res: Dict = {"schema": 1, "command": " ".join([Path(sys.argv[0]).name] + sys.argv[1:]) if sys.argv else "",
                 "machine": machine_info()}
    work = Path(tempfile.mkdtemp(prefix="tfcosim_bench_"))
    try:
        mocks = None
        if "micro" not in skip:   # first: before any pythonfmu FMU runs in this process (see build_mocks)
            from .micro import MOCKS, build_mocks
            try:
                mocks = build_mocks(work / "mocks") if MOCKS.is_dir() else \
                    f"mock FMU sources not found in {MOCKS} (run from a source checkout)"
            except Exception as x:  # noqa: BLE001
                mocks = f"cannot build the mock FMUs: {_err(x)}"
        # every engine runs one snapshot of the package, even if build/ is rebuilt meanwhile
        snapshot = work / ssp_path.name
        shutil.copy2(ssp_path, snapshot)
        import hashlib
        digest = hashlib.sha256(snapshot.read_bytes()).hexdigest()
        desc = sspmod.read_ssp(snapshot, None, extract_dir=work / "ssp")
        ratios = {c.name: int(round((c.step_size or BASE) / BASE)) for c in desc.components}
        slow = max(ratios.values())
        ctx = Context(ssp_path=snapshot, desc=desc, params=params_from_description(desc), stop=stop,
                      work=work, base=BASE)
        res["mission"] = {"ssp": str(ssp_path), "ssp_sha256": digest, "stop_time_s": stop, "base_step_s": BASE, "base_steps": n_ticks,
                          "slow_ticks": n_ticks // slow, "steps_s": {c.name: c.step_size for c in desc.components},
                          "runs": runs, "warmup": not tiny, "warmup_stop_s": min(stop, WARMUP_STOP), "tiny": tiny,
                          "order": "round robin over engines"}
        rows: List[Dict] = []
        live = []
        for e in engines:
            row = {"key": e.key, "label": e.label, "schedule": e.schedule, "available": False,
                   "unavailable": None, "status": None, "wall_s": []}
            t0 = time.perf_counter()
            try:
                e.prepare(ctx)
                row["available"] = True
                live.append(e)
            except Unavailable as u:
                row["unavailable"], row["status"] = str(u), "unavailable"
            except Exception as x:  # noqa: BLE001 - a broken engine is a row, not a crash
                row["unavailable"], row["status"] = f"prepare failed: {_err(x)}", "failed"
            row["prepare_s"] = time.perf_counter() - t0
            rows.append(row)
            _log(args, f"bench: {e.key}: " + ("ready" if row["available"] else row["unavailable"]))
        by_key = {r["key"]: r for r in rows}
        trials: Dict[str, list] = {e.key: [] for e in live}

        import dataclasses
        warm_ctx = dataclasses.replace(ctx, stop=min(stop, WARMUP_STOP))

        def one(e, c):
            gc.collect()
            c0, t0 = time.process_time(), time.perf_counter()
            trial = e.run(c)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if trial.cleanup is not None:
                trial.cleanup()
            trial.phases["process_cpu_s"] = cpu
            return wall, trial

        def attempt(e, timed):
            row = by_key[e.key]
            if row["status"] == "failed":
                return
            try:
                wall, trial = one(e, ctx if timed else warm_ctx)
            except Exception as x:  # noqa: BLE001
                row["status"], row["unavailable"] = "failed", f"run failed: {_err(x)}"
                _log(args, f"bench: {e.key}: {row['unavailable']}")
                return
            if timed:
                row["wall_s"].append(wall)
                trials[e.key].append(trial)
            else:
                row["warmup_s"] = wall
            _log(args, f"bench: {e.key}: {'run' if timed else 'warm-up'} {wall:.3f} s")

        for rnd in range((0 if tiny else -1), runs):
            for e in live:
                attempt(e, timed=rnd >= 0)
        # verification against the reference loop
        ref_trials = trials.get("reference") or []
        if ref_trials:
            ref_final = ref_trials[0].final
        else:  # no reference row asked for: compute it once, untimed
            from tfcosim.engines.reference_loop import run_reference
            t_, d_, _ = run_reference(ctx.params, stop)
            ref_final = {k: float(d_[k][-1]) for k in ("vehicle.x", "vehicle.y", "vehicle.z")}
        x0 = float(desc.parameters.get(("vehicle", "x0"), 0.0))
        y0 = float(desc.parameters.get(("vehicle", "y0"), 0.0))
        tol = _plausibility(ref_final, x0, y0)
        res["reference_final"], res["plausibility_tolerance"] = ref_final, tol
        for e in engines:
            row = by_key[e.key]
            row["notes"], row["info"] = list(getattr(e, "notes", [])), dict(getattr(e, "info", {}))
            row["label"] = e.label
            ts = trials.get(e.key) or []
            if not ts:
                if row["status"] is None:
                    row["status"], row["unavailable"] = "failed", "no run completed"
                continue
            checks = [_verify(t, ref_final, tol, stop) for t in ts]
            row["verified"] = all(ok for ok, _, _ in checks)
            row["verification"] = "; ".join(sorted({why for ok, why, _ in checks if not ok})) or "ok"
            row["final"], row["delta_to_reference"] = ts[-1].final, checks[-1][2]
            row["t_end_s"], row["n_steps"] = ts[-1].t_end, ts[-1].n_steps
            if ts[-1].n_steps is not None and ts[-1].n_steps != n_ticks:
                row["notes"].append(f"took {ts[-1].n_steps} steps of {BASE:g} s, not {n_ticks}")
            phases = {}
            for k in ts[0].phases:
                vals = [t.phases[k] for t in ts if k in t.phases]
                phases[k] = statistics.median(vals)
            row["phases_median_s"] = phases
            w = row["wall_s"]
            row.update({"status": "ok" if row["verified"] else "implausible", "min_s": min(w),
                        "median_s": statistics.median(w), "rtf_median": stop / statistics.median(w),
                        "rtf_best": stop / min(w)})
            if row["verified"] is False:
                _log(args, f"bench: {e.key}: IMPLAUSIBLE trajectory: {row['verification']}")
        ref_row = by_key.get("reference")
        ref_med = ref_row.get("median_s") if ref_row and ref_row.get("verified") else None
        single = _med(by_key, "reference-single")
        for row in rows:
            if row.get("median_s") is None:
                continue
            if ref_med:
                row["ratio_to_reference"] = row["median_s"] / ref_med
            # the same physics on the same schedule, without FMI
            phys_key = "reference-single" if row["key"] in SINGLE_RATE_ROWS else \
                "reference-python" if row["key"] in PYTHON_ROWS else "reference"
            phys = single if phys_key == "reference-single" else \
                _med(by_key, "reference-python") if phys_key == "reference-python" else ref_med
            if phys:
                row["physics_row"], row["ratio_to_physics"] = phys_key, row["median_s"] / phys
        res["rows"] = rows
        # ------------------------------------------------ other sections
        if "micro" not in skip:
            _log(args, "bench: micro-benchmark (2 trivial FMUs, 50 Hz)")
            from .micro import run_micro
            try:
                res["micro"] = {"unavailable": mocks} if isinstance(mocks, str) else run_micro(mocks, tiny=tiny)
            except Exception as x:  # noqa: BLE001
                res["micro"] = {"unavailable": _err(x)}
        if "batch" not in skip:
            _log(args, "bench: batch-mode set-up costs")
            from .batch import run_batch
            try:
                res["batch"] = run_batch(desc, BASE, tiny=tiny)
                m = by_key.get("fmpy-master", {})
                if m.get("median_s"):
                    b = res["batch"]
                    b["setup_fresh_fraction_of_mission"] = b["setup_fresh"]["median_s"] / m["median_s"]
                    if "saving_per_run_s" in b:
                        b["saving_fraction_of_mission"] = b["saving_per_run_s"] / m["median_s"]
            except Exception as x:  # noqa: BLE001
                res["batch"] = {"unavailable": _err(x)}
            _log(args, "bench: Monte Carlo missions as a worker runs them")
            from .batch import run_montecarlo
            try:
                res["montecarlo"] = run_montecarlo(ctx.ssp_path, tiny=tiny)
            except Exception as x:  # noqa: BLE001
                res["montecarlo"] = {"unavailable": _err(x)}
        if "profile" not in skip:
            _log(args, "bench: cProfile of one fmpy-master run")
            from .profiling import profile_master
            try:
                res["profile"] = profile_master(desc, stop)
                m = by_key.get("fmpy-master", {})
                res["profile"]["unprofiled_master_wall_s"] = m.get("median_s")
                if m.get("median_s") and ref_med:
                    res["profile"]["unprofiled_split_s"] = {
                        "reference_loop_(a)": ref_med, "fmi_and_master_(b)-(a)": m["median_s"] - ref_med}
                raw = (res.get("micro") or {}).get("raw_calls_us") or {}
                if raw.get("raw_ctypes_fmi2DoStep"):
                    # each call costs at least what a call into a trivial pythonfmu FMU costs
                    res["profile"]["estimated_transition_s"] = (res["profile"]["fmi_calls_total"]
                                                                * raw["raw_ctypes_fmi2DoStep"] * 1e-6)
            except Exception as x:  # noqa: BLE001
                res["profile"] = {"unavailable": _err(x)}
        if "components" not in skip:
            _log(args, "bench: physics components, µs per call")
            from . import micro
            try:
                if not hasattr(micro, "run_components"):
                    raise RuntimeError("benchmarks.micro has no component benchmark (run_components)")
                res["components"] = micro.run_components(ctx.params, stop=stop, tiny=tiny)
            except Exception as x:  # noqa: BLE001
                res["components"] = {"unavailable": _err(x)}
        if "csv" not in skip:
            _log(args, "bench: results.csv write time")
            try:
                res["csv"] = _csv_write(ctx, work)
            except Exception as x:  # noqa: BLE001
                res["csv"] = {"unavailable": _err(x)}
        if "process" not in skip:
            from tfcosim.engines import engine_available
            from .process import PROCESS_STOP, TINY_PROCESS_STOP, run_processes
            pstop = TINY_PROCESS_STOP if tiny else min(PROCESS_STOP, stop) if args.stop_time else PROCESS_STOP
            _log(args, f"bench: whole processes, {pstop:g} s simulated")
            try:
                from tfcosim.engines.reference_loop import run_reference
                t_, d_, _ = run_reference(ctx.params, pstop)
                pref = {k: float(d_[k][-1]) for k in ("vehicle.x", "vehicle.y", "vehicle.z")}
                res["process"] = run_processes(snapshot, pstop, runs, work / "process", pref, (x0, y0),
                                               engine_available, log=lambda m: _log(args, m), warmup=not tiny,
                                               mission_stop=TINY_PROCESS_STOP if tiny else None)
            except Exception as x:  # noqa: BLE001
                res["process"] = {"unavailable": _err(x)}
        if "startup" not in skip:
            from .process import PROCESS_STOP, TINY_PROCESS_STOP
            from .startup import run_startup
            sstop = TINY_PROCESS_STOP if tiny else PROCESS_STOP
            _log(args, f"bench: start-up and shutdown of tfcosim run, {sstop:g} s simulated")
            try:
                res["startup"] = run_startup(sstop, runs, str(snapshot), warmup=not tiny)
            except Exception as x:  # noqa: BLE001
                res["startup"] = {"unavailable": _err(x)}
        if "mc-workers" not in skip:
            if tiny:   # whole missions in a cluster of two workers: not a tiny run's business
                res["mc-workers"] = {"unavailable": "tiny run: not measured (python -m benchmarks.mc_workers)"}
            else:
                from .mc_workers import run_mc_workers
                _log(args, "bench: Monte Carlo worker time per mission, 8 missions on 2 workers")
                try:
                    res["mc-workers"] = run_mc_workers(ctx.ssp_path, runs=4, workers=2)
                except Exception as x:  # noqa: BLE001
                    res["mc-workers"] = {"unavailable": _err(x)}
        if "grid" not in skip:
            from .memory import grid_section
            n_grid, gstop = (300, TINY_STOP) if tiny else (3000, 300.0)
            _log(args, f"bench: memory per grid cell, {n_grid} x {n_grid} float32 grid, {gstop:g} s simulated")
            try:
                res["grid"] = grid_section(n_grid, gstop, str(snapshot))
            except Exception as x:  # noqa: BLE001
                res["grid"] = {"unavailable": _err(x)}
        res["targets"] = _targets(by_key, stop, tiny, res.get("process"), res.get("batch"), res.get("montecarlo"))
        from .sidebyside import side_by_side
        res["side_by_side"] = side_by_side(res)
        res["machine_load_at_end"] = machine_info()["load_average_1_5_15"]
    finally:
        for e in engines:
            try:
                e.close()
            except Exception:  # noqa: BLE001
                pass
        shutil.rmtree(work, ignore_errors=True)
    return res


def _med(by_key, key, stat="median_s") -> Optional[float]:
    r = by_key.get(key)
    return r.get(stat) if r and r.get("verified") else None


def _ratio(a, b):
    return a / b if (a and b) else None


def _csv_write(ctx, work: Path) -> Dict:
    """Time to write the mission's rows (the reference loop's, every output)
    to results.csv the way a run does: :class:`tfcosim.util.csvfile.CsvStream`
    in chunks of the engines' chunk size."""
    import numpy as np
    from tfcosim.engines import CHUNK
    from tfcosim.engines.reference_loop import run_reference
    from tfcosim.util.csvfile import CsvStream
    t_, d_, _ = run_reference(ctx.params, ctx.stop)
    cols = list(d_)
    mat = np.column_stack([d_[c] for c in cols])
    walls = []
    for _ in range(3):
        s = CsvStream(work / "results.csv", cols)
        t0 = time.perf_counter()
        for a in range(0, len(t_), CHUNK):
            s.write(t_[a:a + CHUNK], mat[a:a + CHUNK])
        path = s.commit()
        walls.append(time.perf_counter() - t0)
    size = path.stat().st_size
    path.unlink()
    return {"rows": int(len(t_)), "columns": len(cols) + 1, "bytes": size, "median_s": statistics.median(walls),
            "min_s": min(walls), "us_per_row": statistics.median(walls) / len(t_) * 1e6}


def _targets(by_key, stop, tiny=False, process=None, batch=None, montecarlo=None) -> Dict:
    """Each target on median wall times (``measured``) and on the best run
    (``measured_min``, less sensitive to other load on the machine)."""
    out = {}

    def put(name, value, value_min, extra=None):
        desc, op, goal = TARGETS[name]
        met = None if value is None else (value <= goal if op == "<=" else value >= goal)
        out[name] = {"what": desc, "target": f"{op} {goal:g}", "measured": value, "measured_min": value_min,
                     "met": None if tiny else met}
        if tiny:
            out[name]["note"] = "tiny run: set-up dominates, not judged"
        if extra:
            out[name].update(extra)

    m, m_min = _med(by_key, "fmpy-master"), _med(by_key, "fmpy-master", "min_s")
    put("master_over_reference", _ratio(m, _med(by_key, "reference")),
        _ratio(m_min, _med(by_key, "reference", "min_s")))
    put("physics_python_over_compiled", _ratio(_med(by_key, "reference-python"), _med(by_key, "reference")),
        _ratio(_med(by_key, "reference-python", "min_s"), _med(by_key, "reference", "min_s")))
    put("master_over_reference_python", _ratio(_med(by_key, "fmpy-master-python"), _med(by_key, "reference-python")),
        _ratio(_med(by_key, "fmpy-master-python", "min_s"), _med(by_key, "reference-python", "min_s")))
    like = {"libcosim": "fmpy-master-jacobi", "ecos": "fmpy-master-jacobi", "cofmupy": "fmpy-master-single"}
    for eng in ("libcosim", "ecos", "cofmupy"):
        e = _med(by_key, eng)
        extra = {"like_for_like": _ratio(e, _med(by_key, like[eng])), "like_for_like_row": like[eng],
                 "unavailable": None if e else (by_key.get(eng, {}).get("unavailable") or "not run")}
        if eng in ("libcosim", "ecos"):
            bare = _ratio(_med(by_key, f"{eng}-bare"), m)
            extra["bare_over_master"] = bare
            extra["met_against_bare"] = None if (bare is None or tiny) else bare >= TARGETS[f"{eng}_over_master"][2]
        put(f"{eng}_over_master", _ratio(e, m), _ratio(_med(by_key, eng, "min_s"), m_min), extra)
    put("master_real_time_factor", _ratio(stop, m), _ratio(stop, m_min))
    p = process if isinstance(process, dict) and "rows" in process else {}
    prow = p.get("rows", {})

    def pmin(key):
        return (prow.get(key) or {}).get("min_s")
    put("process_libcosim_bare_over_ours", p.get("libcosim_bare_over_ours_paired"),
        _ratio(pmin("libcosim-bare"), pmin("ours")), {"unavailable": (prow.get("libcosim-bare") or {}).get("unavailable")})
    put("process_ecos_bare_over_ours", p.get("ecos_bare_over_ours_paired"), _ratio(pmin("ecos-bare"), pmin("ours")),
        {"unavailable": (prow.get("ecos-bare") or {}).get("unavailable")})
    put("plots_ratio", p.get("plots_ratio_mission_paired"), _ratio(pmin("mission-plots"), pmin("mission")))
    imp_min = (pmin("import-run") - pmin("python")) if (pmin("import-run") and pmin("python")) else None
    put("import_time_s", p.get("import_time_s"), imp_min)
    reuse = (batch or {}).get("setup_reuse") or {}
    put("setup_reuse_ms", reuse["median_s"] * 1e3 if "median_s" in reuse else None,
        reuse["min_s"] * 1e3 if "min_s" in reuse else None)
    mc = montecarlo or {}
    for eng in ("reference", "fmpy"):
        row = mc.get(eng) or {}
        proj = row.get("projected_min")
        best = row["cpu_min_s"] * mc["study_missions"] / mc["workers"] / 60.0 if "cpu_min_s" in row else None
        put(f"montecarlo_400_min_{eng}", proj, best, {"unavailable": row.get("unavailable")})
    return out
