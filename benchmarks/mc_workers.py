"""Monte Carlo worker time per mission against one in-process mission.

The same plan (``tfcosim study montecarlo``'s: ``runs`` random missions,
each with its altimeter baseline) is run twice per engine:

1. in this process, one mission after the other, instances kept, after one
   untimed mission: the mean wall and CPU time of one in-process mission;
2. as the study runs it (:func:`tfcosim.studies.montecarlo.run_plan` on a
   LocalCluster of ``workers`` processes, traces written, warm-up included):
   the worker time per mission (:func:`tfcosim.studies.mc_timing.worker_time`:
   each worker's span from its first mission's start to its last one's end,
   summed over the workers, over the missions) and the plan's wall time.

The ratio (:func:`tfcosim.studies.mc_timing.overhead_ratio`) is what running
on workers adds per mission; the rows of the two are checked to be the same
numbers. Run: ``python -m tfcosim_benchmarks.mc_workers --runs 8`` (from a
checkout: ``python -m benchmarks.mc_workers``). Not a test: nothing here is
asserted.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Dict, Sequence

__all__ = ["run_mc_workers", "main"]

#: keys of a row that depend on where and how fast it ran
PLACE = ("worker", "wall_time_s", "cpu_time_s")


def _in_process(specs, ssp: Path, trace_dt: float, keep_rows: bool = True) -> Dict:
    """The plan's missions one after the other in this process, after one untimed mission."""
    from tfcosim.cosim.batch import archive_sha, close_sessions
    from tfcosim.studies.mc_timing import stamped
    from tfcosim.studies.montecarlo import run_one
    sha = archive_sha(Path(ssp).read_bytes())
    try:
        run_one(dict(specs[0]), sha, None, str(ssp))
        res = [stamped(run_one, dict(s), sha, None, str(ssp), trace_dt) for s in specs]
    finally:
        close_sessions()
    walls = [st["t1"] - st["t0"] for _, st in res]
    cpus = [st["c1"] - st["c0"] for _, st in res]
    if not keep_rows:
        return {"walls": walls, "cpus": cpus}
    return {"rows": {r["run_id"]: r for r, _ in res}, "wall_mean_s": statistics.mean(walls),
            "cpu_mean_s": statistics.mean(cpus), "wall_median_s": statistics.median(walls),
            "cpu_median_s": statistics.median(cpus)}


def _in_processes(specs, ssp: Path, trace_dt: float, n: int) -> Dict:
    """The same missions split over ``n`` plain processes running at the same
    time (no dask, each warmed by one untimed mission): one in-process
    mission when ``n`` run side by side, as the workers do."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn")) as ex:
        parts = [f.result() for f in [ex.submit(_child, list(specs[i::n]), str(ssp), trace_dt) for i in range(n)]]
    walls = [w for p in parts for w in p[0]]
    cpus = [c for p in parts for c in p[1]]
    return {"wall_mean_s": statistics.mean(walls), "cpu_mean_s": statistics.mean(cpus), "processes": n}


def _child(specs, ssp: str, trace_dt: float):
    r = _in_process(specs, Path(ssp), trace_dt, keep_rows=False)
    return r["walls"], r["cpus"]


def _same_numbers(a: Dict, b: Dict) -> bool:
    def num(r):
        return {k: v for k, v in r.items() if k not in PLACE and k != "trace"}
    return sorted(a) == sorted(b) and all(num(a[k]) == num(b[k]) for k in a)


def run_mc_workers(ssp_path, runs: int = 8, workers: int = 2, engines: Sequence[str] = ("fmpy", "reference"),
                   seed: int = 0, trace_dt: float = 2.0) -> Dict:
    """Per engine: one in-process mission, the worker time per mission, their
    ratio, the plan's wall time, and whether the rows are the same numbers."""
    from tfcosim.studies.mc_timing import overhead_ratio
    from tfcosim.studies.montecarlo import plan, run_plan
    out: Dict = {"runs": runs, "missions": 2 * runs, "workers": workers, "seed": seed,
                 "load_start": os.getloadavg()}
    for engine in engines:
        specs = plan(runs, seed=seed, engine=engine)
        t0 = time.perf_counter()
        ip = _in_process(specs, Path(ssp_path), trace_dt)
        t_ip = time.perf_counter() - t0
        with tempfile.TemporaryDirectory(prefix="tfcosim-mcw-") as d:
            res = run_plan(Path(d) / "mc", specs, Path(ssp_path), workers=workers, quiet=True, trace_dt=trace_dt)
        side = _in_processes(specs, Path(ssp_path), trace_dt, workers) if workers > 1 else None
        timing = res["timing"]
        rows = {k: v for k, v in res["rows"].items()}
        out[engine] = {"in_process": {k: v for k, v in ip.items() if k != "rows"}, "in_process_total_s": t_ip,
                       "workers": timing, "ratio": overhead_ratio(timing, ip["wall_mean_s"], ip["cpu_mean_s"]),
                       "same_rows": _same_numbers(ip["rows"], rows), "side_by_side": side,
                       "ratio_side_by_side": (overhead_ratio(timing, side["wall_mean_s"], side["cpu_mean_s"])
                                              if side else None),
                       "failed": sum(r.get("status") != "ok" for r in rows.values()),
                       "load_end": os.getloadavg()}
    return out


def _print(res: Dict) -> None:
    print(f"Monte Carlo worker time per mission: {res['missions']} missions on {res['workers']} workers "
          f"(load {res['load_start'][0]:.1f} at the start)")
    print("| engine | in-process wall / CPU (s) | worker wall / CPU per mission (s) | ratio wall / CPU | "
          f"ratio against {res['workers']} plain processes side by side | warm-up max (s) | plan wall (s) | "
          "same rows |")
    print("|---|---|---|---|---|---|---|---|")
    for engine in ("fmpy", "reference"):
        r = res.get(engine)
        if not r:
            continue
        ip, w, q = r["in_process"], r["workers"], r["ratio"]
        print(f"| {engine} | {ip['wall_mean_s']:.3f} / {ip['cpu_mean_s']:.3f} | {w['wall_per_mission_s']:.3f} / "
              f"{w['cpu_per_mission_s']:.3f} | {q['wall']:.2f} / {q['cpu']:.2f} | "
              + (f"{r['ratio_side_by_side']['wall']:.2f} / {r['ratio_side_by_side']['cpu']:.2f} | "
                 if r.get("ratio_side_by_side") else "- | ")
              + f"{w['warmup_wall_s']['max'] or 0:.2f} | {w['plan_wall_s']:.1f} | {r['same_rows']} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8, help="plan entries (each with its baseline; default 8)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--engines", default="fmpy,reference")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/bench/mc_workers.json")
    a = ap.parse_args(argv)
    from tfcosim.mission.run import default_ssp_path, ensure_built
    res = run_mc_workers(ensure_built(default_ssp_path()), a.runs, a.workers, a.engines.split(","), a.seed)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))
    _print(res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
