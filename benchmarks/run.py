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
from typing import Dict, List, Optional, Tuple

__all__ = ["add_arguments", "main", "run_benchmark", "TABLE3_STOP", "TINY_STOP", "TARGETS"]

TABLE3_STOP = 566.0
TINY_STOP = 4.0
#: s simulated in the untimed warm-up run of each engine (loads and initialises everything once)
WARMUP_STOP = 20.0
BASE = 0.02
#: targets (docs/performance.md): name -> (description, comparison, value)
TARGETS = {
    "master_over_reference": ("(b) fmpy-master / (a) reference, median wall time", "<=", 1.25),
    "libcosim_over_master": ("libcosim / fmpy-master", ">=", 3.0),
    "ecos_over_master": ("Ecos / fmpy-master", ">=", 3.0),
    "cofmupy_over_master": ("CoFmuPy / fmpy-master", ">=", 3.0),
    "master_real_time_factor": ("Table 3 through the FMUs, simulated s per wall s", ">=", 500.0),
}
EXIT_OURS_FAILED = 3
#: rows that step every component at the base rate (their physics baseline is reference-single)
SINGLE_RATE_ROWS = ("reference-single", "fmpy-master-single", "cofmupy", "fmpy-simulate-ssp")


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
    p.add_argument("--skip", default="", help="comma-separated sections to leave out: micro,components,batch,profile")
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


def _plausibility(ref_final: Dict[str, float], ref_x0: float, ref_y0: float):
    """Tolerances scaled by the distance the reference vehicle travelled,
    loose enough for other couplings and rates (jacobi, all at 50 Hz) and
    for engines that start every input at 0 (a depth transient of a few
    metres), far too tight for a run that did not move the vehicle (the
    horizontal check is the one that catches a no-op)."""
    travel = math.hypot(ref_final["vehicle.x"] - ref_x0, ref_final["vehicle.y"] - ref_y0)
    return {"travel_m": travel, "xy_m": 0.5 + 0.03 * travel, "z_m": 3.0 + 0.01 * travel}


def _verify(trial, ref_final, tol, stop) -> Tuple[bool, str, Dict[str, float]]:
    delta = {k: trial.final[k] - ref_final[k] for k in ref_final}
    bad = []
    if not all(math.isfinite(v) for v in trial.final.values()):
        bad.append("non-finite final state")
    for k in ("vehicle.x", "vehicle.y"):
        if not abs(delta[k]) <= tol["xy_m"]:
            bad.append(f"final {k} {trial.final[k]:.3f} m is {delta[k]:+.3f} m from the reference (tolerance {tol['xy_m']:.2f} m)")
    if not abs(delta["vehicle.z"]) <= tol["z_m"]:
        bad.append(f"final vehicle.z {trial.final['vehicle.z']:.3f} m is {delta['vehicle.z']:+.3f} m from the reference "
                   f"(tolerance {tol['z_m']:.2f} m)")
    if not abs(trial.t_end - stop) <= 1.5 * BASE:
        bad.append(f"reached t = {trial.t_end:g} s, not {stop:g} s")
    return (not bad), "; ".join(bad), delta


def run_benchmark(args) -> Dict:
    from tfcosim import ssp as sspmod
    from tfcosim.reference import params_from_description
    from tfcosim.run import default_ssp_path, ensure_built

    from .machine import machine_info
    from .mission import Context, Unavailable, make_engines, _err

    tiny = bool(args.tiny)
    runs = 1 if tiny else int(args.runs)
    if runs < 1:
        raise ValueError(f"--runs {args.runs}: must be at least 1")
    stop = float(args.stop_time) if args.stop_time is not None else (TINY_STOP if tiny else TABLE3_STOP)
    n_ticks = int(round(stop / BASE))
    if not (math.isfinite(stop) and stop > 0 and abs(n_ticks * BASE - stop) < 1e-9 * max(1.0, stop)):
        raise ValueError(f"--stop-time {stop!r}: must be a positive whole number of {BASE:g} s steps")
    keys = [k.strip() for k in args.engines.split(",") if k.strip()] if getattr(args, "engines", None) else None
    skip = {s.strip() for s in (getattr(args, "skip", "") or "").split(",") if s.strip()}
    bad_skip = skip - {"micro", "components", "batch", "profile"}
    if bad_skip:
        raise ValueError(f"--skip {','.join(sorted(bad_skip))}: choose from micro, components, batch, profile")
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
            from tfcosim.reference import run_reference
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
            phys_key = "reference-single" if row["key"] in SINGLE_RATE_ROWS else "reference"
            phys = single if phys_key == "reference-single" else ref_med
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
        if "components" not in skip:
            _log(args, "bench: physics components, µs per call on the mission's inputs")
            from .micro import run_components
            try:
                res["components"] = run_components(ctx.params, stop=stop, tiny=tiny)
            except Exception as x:  # noqa: BLE001
                res["components"] = {"unavailable": _err(x)}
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
        res["targets"] = _targets(by_key, stop, tiny)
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


def _targets(by_key, stop, tiny=False) -> Dict:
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
    return out


# ---------------------------------------------------------------- report
def _f(v, fmt="{:.3f}"):
    return "-" if v is None else fmt.format(v)


def format_report(res: Dict) -> str:
    mi, ms = res["machine"], res["mission"]
    L = []
    pk = mi["packages"]
    L.append(f"machine: {mi['cpu_model']}, {mi['cores']} cores ({mi['cores_usable']} usable), "
             f"load {mi['load_average_1_5_15']}, Python {mi['python']}, "
             + ", ".join(f"{k} {v}" for k, v in pk.items() if v))
    L.append(f"mission: {ms['stop_time_s']:g} s simulated, {ms['base_steps']} base steps of {ms['base_step_s']:g} s, "
             f"{ms['slow_ticks']} slow ticks; {ms['runs']} timed run(s) per engine"
             + (f", after one {ms['warmup_stop_s']:g} s warm-up" if ms["warmup"] else "") + ", round robin")
    L.append("")
    hdr = (f"{'engine':<20} {'min s':>8} {'median s':>9} {'cpu s':>7} {'RTF':>6} {'x ref':>6} {'x phys':>6} "
           f"{'final x m':>10} {'dx m':>7}  schedule")
    L.append(hdr)
    L.append("-" * len(hdr))
    for r in res["rows"]:
        if r.get("median_s") is None:
            L.append(f"{r['key']:<20} {r['status']}: {r['unavailable']}")
            continue
        flag = "" if r.get("verified") else "  [IMPLAUSIBLE]"
        cpu = r.get("phases_median_s", {}).get("process_cpu_s")
        L.append(f"{r['key']:<20} {r['min_s']:>8.3f} {r['median_s']:>9.3f} {_f(cpu):>7} {r['rtf_median']:>6.0f} "
                 f"{_f(r.get('ratio_to_reference'), '{:.2f}'):>6} {_f(r.get('ratio_to_physics'), '{:.2f}'):>6} "
                 f"{r['final']['vehicle.x']:>10.2f} "
                 f"{r['delta_to_reference']['vehicle.x']:>+7.2f}  {r['schedule']}{flag}")
    L.append("RTF: simulated s / median wall s; cpu: median process CPU time (all threads); x ref: median / "
             "median of reference; x phys: median / median of the reference loop on the same rates "
             "(reference or reference-single)")
    L.append("")
    for r in res["rows"]:
        for n in r.get("notes", []):
            L.append(f"  {r['key']}: {n}")
        probe = r.get("info", {}).get("multirate_probe")
        if probe:
            L.append(f"  {r['key']}: multirate probe: sounders.d2 changed at steps "
                     f"{probe['sounders.d2_changed_at_steps_1_to_30']} of 1..30 -> "
                     f"{'decimated (2 Hz)' if probe['multirate'] else 'NOT decimated'}")
    mc = res.get("micro")
    if mc:
        L.append("")
        if "unavailable" in mc:
            L.append(f"micro-benchmark: unavailable: {mc['unavailable']}")
        else:
            L.append("micro-benchmark, 2 trivial pythonfmu FMUs at 50 Hz (µs per tick, slope of two run lengths):")
            for k, v in mc["per_tick"].items():
                L.append(f"  {k:<14} " + (f"{v['us_per_tick']:.1f} µs/tick" if "us_per_tick" in v
                                          else f"unavailable: {v['unavailable']}"))
            raw = mc["raw_calls_us"]
            L.append("  raw calls (µs): " + ", ".join(f"{k} {v:.2f}" for k, v in raw.items() if k != "calls_per_sample"))
            sp = mc.get("fmpy_master_split_us_per_tick")
            if sp:
                L.append(f"  fmpy-master tick: {sp['fmi_calls_as_raw_ctypes']:.1f} µs in 7 FMI calls "
                         f"(ctypes {sp['of_which_ctypes_ffi']:.1f}, pythonfmu + FMU body "
                         f"{sp['of_which_pythonfmu_and_fmu_body']:.1f}), master Python {sp['master_python']:.1f} µs")
    cp = res.get("components")
    if cp:
        L.append("")
        if "unavailable" in cp:
            L.append(f"components: unavailable: {cp['unavailable']}")
        else:
            L.append(f"physics components, µs per call replaying the inputs of {cp['stop_time_s']:g} s of the mission "
                     f"(best of {cp['repeats']}):")
            for k, v in cp["rows"].items():
                L.append(f"  {k:<28} {v['us_per_call']:8.1f} µs x {v['calls']:6d} calls = "
                         f"{v['us_per_call'] * v['calls'] * 1e-6:.3f} s  {v['label']}")
    b = res.get("batch")
    if b:
        L.append("")
        if "unavailable" in b:
            L.append(f"batch: unavailable: {b['unavailable']}")
        else:
            L.append(f"batch: Master() {b['construct_master']['median_s'] * 1e3:.1f} ms, fresh set-up "
                     f"{b['setup_fresh']['median_s'] * 1e3:.1f} ms"
                     + (f" ({b['setup_fresh_fraction_of_mission'] * 100:.1f} % of a mission)"
                        if "setup_fresh_fraction_of_mission" in b else ""))
            if b.get("keep_instances_available"):
                ident = b["reuse_reproduces_fresh_run"]["identical"]
                L.append(f"       keep_instances set-up {b['setup_reuse']['median_s'] * 1e3:.1f} ms, saves "
                         f"{b['saving_per_run_s'] * 1e3:.1f} ms per run; reused run identical to fresh: {ident}; "
                         f"{b['batch']['missions']} x {b['batch']['mission_s']:g} s missions: "
                         f"{b['batch']['fresh_total_s']:.3f} s fresh vs {b['batch']['reuse_total_s']:.3f} s reused "
                         f"({b['batch']['saving_fraction'] * 100:.0f} % saved)")
            else:
                L.append(f"       {b.get('note', '')}")
    p = res.get("profile")
    if p:
        L.append("")
        if "unavailable" in p:
            L.append(f"profile: unavailable: {p['unavailable']}")
        else:
            fr = p["bins_fraction"]
            L.append(f"profile of fmpy-master ({p['profiled_total_s']:.2f} s under cProfile): "
                     + ", ".join(f"{k} {v * 100:.0f} %" for k, v in fr.items()))
            if "estimated_transition_s" in p:
                L.append(f"  {p['fmi_calls_total']} FMI calls into Python x trivial-FMU call cost = "
                         f"{p['estimated_transition_s']:.3f} s of pure transition (unprofiled)")
            if "unprofiled_split_s" in p:
                u = p["unprofiled_split_s"]
                L.append(f"  unprofiled: reference loop {u['reference_loop_(a)']:.3f} s, FMI + master on top "
                         f"{u['fmi_and_master_(b)-(a)']:.3f} s")
            for row in p["top_by_tottime"][:8]:
                L.append(f"  {row['tottime_s']:7.3f} s {row['ncalls']:>8}  [{row['bin']}] {row['function']}")
    t = res.get("targets")
    if t:
        L.append("")
        L.append("targets:")
        for name, v in t.items():
            met = {True: "met", False: "NOT met", None: "n/a"}[v["met"]]
            if v.get("note"):
                met += f" ({v['note']})"
            extra = ""
            if v.get("like_for_like") is not None:
                extra = f" (like for like vs {v['like_for_like_row']}: {v['like_for_like']:.2f}"
                if v.get("bare_over_master") is not None:
                    extra += f"; its bare row / fmpy-master: {v['bare_over_master']:.2f}"
                    if v.get("met_against_bare") is not None:
                        extra += ", met" if v["met_against_bare"] else ", NOT met"
                extra += ")"
            elif v.get("unavailable") and v["measured"] is None:
                extra = f" ({v['unavailable']})"
            L.append(f"  {v['what']:<52} {v['target']:>7}  median {_f(v['measured'], '{:.2f}'):>8}  "
                     f"best {_f(v['measured_min'], '{:.2f}'):>8}  {met}{extra}")
    return "\n".join(L)
