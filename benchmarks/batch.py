"""Batch mode (Monte Carlo): what a run costs besides stepping.

Measures, for the four Table 3 FMUs and :class:`tfcosim.master.Master`:

* building a ``Master`` (reads the four modelDescriptions);
* a fresh set-up: extract + instantiate + parameters + initialise + free,
  taken as the wall time of a one-tick run;
* the same with instances kept alive and reset between runs
  (``Master.run(..., keep_instances=True)``, if this master has it), and
  whether a reused run reproduces a fresh one exactly;
* a small batch of short missions both ways.
"""
from __future__ import annotations

import inspect
import statistics
import time
from typing import Dict

import numpy as np

from tfcosim.schedule import BASE_STEP

__all__ = ["run_batch"]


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
    from tfcosim.master import Master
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
