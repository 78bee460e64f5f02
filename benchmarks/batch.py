"""Batch mode (Monte Carlo): what a run costs besides stepping.

Measures, for the four Table 3 FMUs and :class:`tfcosim.cosim.master.Master`:

* building a ``Master`` (reads the four modelDescriptions);
* a fresh set-up: extract + instantiate + parameters + initialise + free,
  taken as the wall time of a one-tick run;
* the same with instances kept alive and reset between runs
  (``Master.run(..., keep_instances=True)``, if this master has it), and
  whether a reused run reproduces a fresh one exactly;
* a small batch of short missions both ways;
* Monte Carlo missions as a worker runs them (:func:`run_montecarlo`:
  ``tfcosim.studies.montecarlo.run_one`` in this process, no cluster), per engine:
  the worker CPU per mission and what it makes of 200 + 200 missions on two
  workers.
"""
from __future__ import annotations

import inspect
import statistics
import time
from typing import Dict

import numpy as np

from tfcosim.cosim.schedule import BASE_STEP

__all__ = ["run_batch", "run_montecarlo"]


def _times(fn, n):
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def _summary(ts):
    return {"min_s": min(ts), "median_s": statistics.median(ts), "n": len(ts)}


def _ok(out):
    if out.status != "ok":
        raise RuntimeError(f"batch run failed: {out.status}: {out.reason}")
    return out


def run_batch(desc, base: float = BASE_STEP, tiny: bool = False) -> Dict:
    from tfcosim.cosim.master import Master
    reps = 2 if tiny else 10
    mission = 1.0 if tiny else 40.0          # s, one short mission of the batch
    n_missions = 2 if tiny else 5
    res: Dict = {"repeats": reps}
    res["construct_master"] = _summary(_times(lambda: Master(desc), reps))
    m = Master(desc)
    res["setup_fresh"] = _summary(_times(lambda: _ok(m.run(base)), reps))
    res["setup_fresh"]["what"] = "Master.run(one tick): extract, instantiate, set parameters, initialise, free"
    has_keep = "keep_instances" in inspect.signature(Master.run).parameters
    res["keep_instances_available"] = has_keep
    if not has_keep:
        res["note"] = "this Master has no keep_instances: only the fresh set-up is measured"
        return res
    r = Master(desc)
    try:
        _ok(r.run(base, keep_instances=True))           # instantiates; later runs reuse
        res["setup_reuse"] = _summary(_times(lambda: _ok(r.run(base, keep_instances=True)), reps))
        res["setup_reuse"]["what"] = "Master.run(one tick, keep_instances=True) after a first run: " \
                                     "fmi2Reset, set parameters, initialise"
        # a reused run must give exactly the fresh run's numbers
        fresh = _ok(Master(desc).run(mission if tiny else 4.0))
        again = _ok(r.run(mission if tiny else 4.0, keep_instances=True))
        diff = max(float(np.max(np.abs(fresh.data[k] - again.data[k]))) for k in fresh.data)
        res["reuse_reproduces_fresh_run"] = {"max_abs_difference": diff, "identical": diff == 0.0}
    finally:
        r.close()
    res["saving_per_run_s"] = res["setup_fresh"]["median_s"] - res["setup_reuse"]["median_s"]

    def batch(keep):
        mm = Master(desc)
        try:
            for _ in range(n_missions):
                _ok(mm.run(mission, keep_instances=keep))
        finally:
            mm.close()
    fresh_b = min(_times(lambda: batch(False), 1 if tiny else 2))
    reuse_b = min(_times(lambda: batch(True), 1 if tiny else 2))
    res["batch"] = {"missions": n_missions, "mission_s": mission, "fresh_total_s": fresh_b,
                    "reuse_total_s": reuse_b, "saving_fraction": 1 - reuse_b / fresh_b}
    return res


def run_montecarlo(ssp_path, tiny: bool = False, engines=("reference", "fmpy"), workers: int = 2,
                   study_missions: int = 400) -> Dict:
    """Worker CPU per Monte Carlo mission, per engine, from missions of the
    study's own plan (``tfcosim study montecarlo``: random terrain, speed,
    noise and dropout, each with its baseline run) run one after the other
    the way a worker runs them (instances kept), after one untimed mission;
    ``projected_min``: ``study_missions`` missions on ``workers`` workers,
    ignoring the cluster's start (about a second) and the scheduling."""
    from pathlib import Path
    from tfcosim.cosim.batch import archive_sha, close_sessions
    from tfcosim.studies.montecarlo import plan, run_one
    n_runs = 1 if tiny else 4
    blob = Path(ssp_path).read_bytes()
    sha = archive_sha(blob)
    out: Dict = {"missions": 2 * n_runs, "fast_plan": tiny, "workers": workers, "study_missions": study_missions}
    for engine in engines:
        specs = plan(n_runs, seed=0, fast=tiny, engine=engine)
        try:
            warm = run_one(specs[0], sha, ssp_path=str(ssp_path))
            if warm.get("status") != "ok":
                raise RuntimeError(f"{warm.get('run_id')}: {warm.get('reason')}")
            rows = [run_one(spec, sha, ssp_path=str(ssp_path)) for spec in specs]
            bad = [r for r in rows if r.get("status") != "ok"]
            if bad:
                raise RuntimeError(f"{bad[0].get('run_id')}: {bad[0].get('reason')}")
            cpu = [float(r["cpu_time_s"]) for r in rows]
            per = statistics.mean(cpu)
            out[engine] = {"cpu_per_mission_s": per, "cpu_min_s": min(cpu), "cpu_max_s": max(cpu),
                           "simulated_s": statistics.mean(float(r.get("sim_time_s") or 0.0)
                                                          for r in rows),
                           "projected_min": study_missions * per / workers / 60.0}
        except Exception as e:  # noqa: BLE001 - report, never abort the whole benchmark
            out[engine] = {"unavailable": f"{type(e).__name__}: {e}"}
        finally:
            close_sessions()
    return out
