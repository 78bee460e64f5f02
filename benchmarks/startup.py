"""Where a short ``tfcosim run`` spends its time outside the simulation: ``python -m benchmarks.startup``.

Each run is a whole process: ``tfcosim run --stop-time T --no-plots
--no-report --quiet`` started by a probe (:data:`PROBE`, ``python -c``) that
stamps ``time.monotonic()`` (one clock for every process on Linux) at its
first line and around the mission's steps (:mod:`tfcosim.mission.run`'s
``_resolve``, ``_set_up_system``, ``_load_terrain``, ``_plan``, ``_fly``,
``_evaluate``, ``_write_results`` and the master's ``_instantiate``,
``_initialize``, ``_free``), then leaves through the command's own exit
(:func:`tfcosim.cli.entry`). The parent stamps the clock before it starts the
process and after it has exited, so the breakdown (:func:`phases`) runs from
exec to exit: the interpreter's start, the imports, the build check, the
SSP read and validation, the terrain, the FMUs' load and instantiation and
initialisation, the simulation, and after the last step the FMUs' release,
the evaluation, results.csv and summary.json, and the interpreter's exit.
The wrappers cost a few microseconds each. The processes write and use
bytecode caches (``PYTHONDONTWRITEBYTECODE`` is dropped from their
environment), as an installed package has them.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

__all__ = ["PROBE", "PHASES", "phases", "summarize_phases", "run_startup", "main"]

PROBE = r"""
import time; _t0 = time.monotonic()
import json, os, sys
marks = [["start", _t0]]
def mark(name): marks.append([name, time.monotonic()])
from tfcosim import cli
cli.build_parser("run")
import tfcosim.mission.run as mr
mark("imported")
def wrap(owner, attr, name):
    f = getattr(owner, attr)
    def w(*a, **k):
        mark(name + ":start")
        try:
            return f(*a, **k)
        finally:
            mark(name + ":end")
    setattr(owner, attr, w)
for attr in ("_resolve", "_set_up_system", "_load_terrain", "_plan", "_evaluate", "_write_results"):
    wrap(mr, attr, attr.strip("_"))
_fly = mr._fly
def fly(m):
    from tfcosim.cosim.master import Master
    for attr in ("_instantiate", "_initialize", "_free"):
        if not hasattr(getattr(Master, attr), "__wrapped_by_probe__"):
            wrap(Master, attr, attr.strip("_"))
            getattr(Master, attr).__wrapped_by_probe__ = True
    mark("fly:start")
    try:
        return _fly(m)
    finally:
        mark("fly:end")
mr._fly = fly
_main = cli.main
def main(*a, **k):
    rc = _main(*a, **k)
    mark("main:end")
    with open(os.environ["TFCOSIM_STARTUP_MARKS"], "w") as fh:
        json.dump(marks, fh)
    return rc
cli.main = main
sys.argv = ["tfcosim", *sys.argv[1:]]
cli.entry()
"""

#: the breakdown, in order: (name, from mark, to mark); "exec" and "exit" are the parent's stamps
PHASES: Tuple[Tuple[str, str, str], ...] = (
    ("interpreter start", "exec", "start"),
    ("imports (cli, tfcosim.mission.run)", "start", "imported"),
    ("options, engine, build check", "resolve:start", "resolve:end"),
    ("SSP read and validation", "set_up_system:start", "set_up_system:end"),
    ("terrain load", "load_terrain:start", "load_terrain:end"),
    ("plan and pre-flight", "plan:start", "plan:end"),
    ("results.csv opened, master set up", "fly:start", "instantiate:start"),
    ("FMUs unpacked, loaded, instantiated", "instantiate:start", "instantiate:end"),
    ("FMUs initialised", "initialize:start", "initialize:end"),
    ("simulation (every step, rows streamed)", "initialize:end", "free:start"),
    ("FMUs freed", "free:start", "free:end"),
    ("rows gathered", "free:end", "fly:end"),
    ("evaluation", "evaluate:start", "evaluate:end"),
    ("results.csv finished, summary.json", "write_results:start", "write_results:end"),
    ("clean-up, return from main", "write_results:end", "main:end"),
    ("interpreter exit", "main:end", "exit"),
)
#: the phase after which the simulation's steps begin / before which they end
FIRST_STEP, LAST_STEP = "initialize:end", "free:start"


def phases(marks: Sequence[Sequence], t_exec: float, t_exit: float) -> Dict[str, float]:
    """Seconds of every phase of :data:`PHASES` from one run's marks (name,
    monotonic time; the first of each name counts) and the parent's stamps,
    plus ``other`` (the total less the phases: the gaps between them),
    ``total``, ``to_first_step`` (exec to the first step) and
    ``after_last_step`` (the last step to exit)."""
    at = {"exec": float(t_exec), "exit": float(t_exit)}
    for name, t in marks:
        at.setdefault(name, float(t))
    missing = sorted({p for _, a, b in PHASES for p in (a, b)} - set(at))
    if missing:
        raise ValueError(f"marks missing: {', '.join(missing)}")
    out = {name: at[b] - at[a] for name, a, b in PHASES}
    total = at["exit"] - at["exec"]
    out["other"] = total - sum(out.values())
    out["total"] = total
    out["to_first_step"] = at[FIRST_STEP] - at["exec"]
    out["after_last_step"] = at["exit"] - at[LAST_STEP]
    return out


def summarize_phases(runs: List[Dict[str, float]]) -> Dict[str, Dict[str, float]]:
    """Median, minimum and maximum of every phase over the runs."""
    keys = list(runs[0]) if runs else []
    return {k: {"median_s": statistics.median(r[k] for r in runs), "min_s": min(r[k] for r in runs),
                "max_s": max(r[k] for r in runs)} for k in keys}


def run_once(stop: float, work: Path, ssp: Optional[str] = None, tree: Optional[str] = None) -> Dict[str, float]:
    """One probed ``tfcosim run`` process; its phases (:func:`phases`).
    ``tree``: a source tree (e.g. an export of an earlier commit) put first
    on the path, whose ``tfcosim`` then runs instead of the installed one."""
    out = work / "run"
    marks_file = work / "marks.json"
    for p in (marks_file,):
        if p.exists():
            p.unlink()
    argv = ["run", "--stop-time", f"{stop:g}", "--no-plots", "--no-report", "--quiet", "--overwrite",
            "--out", str(out)] + (["--ssp", ssp] if ssp else [])
    # bytecode cached as an installed package has it (as benchmarks.process does: with
    # PYTHONDONTWRITEBYTECODE set every module would be compiled from source in every run)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["TFCOSIM_STARTUP_MARKS"] = str(marks_file)
    if tree:
        env["PYTHONPATH"] = os.pathsep.join([tree] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    t_exec = time.monotonic()
    r = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, env=env)
    t_exit = time.monotonic()
    if r.returncode != 0:
        raise RuntimeError(f"tfcosim run failed ({r.returncode}): {r.stderr.strip()[-400:]}")
    return phases(json.loads(marks_file.read_text()), t_exec, t_exit)


def run_startup(stop: float = 120.0, runs: int = 5, ssp: Optional[str] = None, warmup: bool = True) -> Dict:
    """``runs`` probed processes (after one unmeasured, which also builds if
    needed); per phase the median, minimum and maximum, with the load average."""
    with tempfile.TemporaryDirectory(prefix="tfcosim-startup-") as tmp:
        work = Path(tmp)
        if warmup:
            run_once(stop, work, ssp)
        load0 = os.getloadavg()
        per_run = [run_once(stop, work, ssp) for _ in range(runs)]
        load1 = os.getloadavg()
    return {"stop_time_s": stop, "runs": runs, "phases": summarize_phases(per_run), "per_run": per_run,
            "load_avg": {"before": list(load0), "after": list(load1)}}


def compare(tree: str, stop: float = 120.0, pairs: int = 7, ssp: Optional[str] = None) -> Dict:
    """Alternating pairs of probed runs, ``tree`` (before) then this one
    (after); per phase the median over the pairs of after − before, and of the
    totals' ratio, with the load average (a load change between pairs moves
    both runs of a pair alike)."""
    with tempfile.TemporaryDirectory(prefix="tfcosim-startup-") as tmp:
        work = Path(tmp)
        run_once(stop, work, ssp, tree)
        run_once(stop, work, ssp)
        load0 = os.getloadavg()
        before, after = [], []
        for _ in range(pairs):
            before.append(run_once(stop, work, ssp, tree))
            after.append(run_once(stop, work, ssp))
        load1 = os.getloadavg()
    diff = {k: statistics.median(a[k] - b[k] for a, b in zip(after, before)) for k in before[0]}
    ratio = statistics.median(a["total"] / b["total"] for a, b in zip(after, before))
    return {"pairs": pairs, "before": summarize_phases(before), "after": summarize_phases(after),
            "median_difference_s": diff, "median_total_ratio": ratio,
            "load_avg": {"before": list(load0), "after": list(load1)}}


def format_startup(s: Dict) -> List[str]:
    """The breakdown as text lines (median, min–max, share of the median total)."""
    ph = s["phases"]
    total = ph["total"]["median_s"]
    load = s.get("load_avg") or {}
    L = [f"start-up and shutdown of `tfcosim run --no-plots --no-report --stop-time {s['stop_time_s']:g}` "
         f"({s['runs']} runs; load average {(load.get('before') or [0])[0]:.1f} -> "
         f"{(load.get('after') or [0])[0]:.1f}), median s (min-max), share of the median total:"]
    for name, _, _ in PHASES + (("other", "", ""),):
        p = ph[name]
        L.append(f"  {name:<42} {p['median_s']:7.3f} ({p['min_s']:.3f}-{p['max_s']:.3f})"
                 f"  {100.0 * p['median_s'] / total:5.1f} %")
    L.append(f"  {'total (exec to exit)':<42} {total:7.3f} ({ph['total']['min_s']:.3f}-{ph['total']['max_s']:.3f})")
    L.append(f"  exec to the first step {ph['to_first_step']['median_s']:.3f} s, the last step to exit "
             f"{ph['after_last_step']['median_s']:.3f} s (medians)")
    return L


def main(argv=None) -> int:
    import argparse
    p = argparse.ArgumentParser(prog="python -m benchmarks.startup", description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--stop-time", type=float, default=120.0)
    p.add_argument("--ssp")
    p.add_argument("--json", help="also write the result here")
    p.add_argument("--against", metavar="TREE",
                   help="a source tree (e.g. `git archive` of an earlier commit) to compare with, "
                        "in alternating pairs (--runs pairs)")
    a = p.parse_args(argv)
    if a.against:
        c = compare(a.against, a.stop_time, a.runs, a.ssp)
        print(f"{c['pairs']} alternating pairs, load average {c['load_avg']['before'][0]:.1f} -> "
              f"{c['load_avg']['after'][0]:.1f}; per phase: median before, median after, median of after - before (ms)")
        for name in [n for n, _, _ in PHASES] + ["other", "total", "to_first_step", "after_last_step"]:
            print(f"  {name:<42} {1e3 * c['before'][name]['median_s']:8.1f} {1e3 * c['after'][name]['median_s']:8.1f}"
                  f" {1e3 * c['median_difference_s'][name]:+8.1f}")
        print(f"  total after / before, median of the pairs: {c['median_total_ratio']:.3f}")
        if a.json:
            Path(a.json).write_text(json.dumps(c, indent=1) + "\n")
        return 0
    s = run_startup(a.stop_time, a.runs, a.ssp)
    print("\n".join(format_startup(s)))
    if a.json:
        Path(a.json).write_text(json.dumps(s, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
