"""What a run's plots or its report cost: ``python -m benchmarks.output_cost
plots|report [--pairs 6] [--ssp FILE] [--stop-time S] [--no-report]``.

Whole ``tfcosim run`` processes of the default mission in alternating pairs
(the order flips every pair, so a load change hits both alike): ``plots``
times the PNGs against ``--no-plots`` (both writing ``report.html`` unless
``--no-report`` is given here); ``report`` times ``report.html`` against
``--no-report`` (both with ``--no-plots``, so the PNGs' background worker
does not blur the difference). Prints, over the pairs, the median, 95th
percentile and worst of the ratio of wall-clock times, of the wall-clock
and processor-time differences (user + system of the process and its
children, the plot worker included) and, for the report, its own
``report_time_s``; with the load average before and after. The processes
write and use bytecode caches (``PYTHONDONTWRITEBYTECODE`` is dropped), as
an installed package has them.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["distribution", "main"]

#: what is timed: the option that turns it off, and the options both runs share
OUTPUTS = {"plots": ("--no-plots", []), "report": ("--no-report", ["--no-plots"])}


def _run(extra, out: Path, ssp, stop):
    """(wall-clock s, processor s: user + system of the process and its children)."""
    argv = [sys.executable, "-m", "tfcosim", "run", "--quiet", "--overwrite", "--out", str(out)]
    argv += (["--ssp", ssp] if ssp else []) + (["--stop-time", f"{stop:g}"] if stop else []) + extra
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(argv, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        sys.exit(f"output_cost: {' '.join(argv)} failed: {r.stderr.strip()}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def distribution(values) -> dict:
    """Median, 95th percentile (nearest rank) and worst of the values."""
    v = sorted(values)
    return {"median": statistics.median(v), "p95": v[min(len(v) - 1, round(0.95 * (len(v) - 1)))],
            "worst": v[-1], "best": v[0]}


def _pairs(what: str, shared, pairs: int, ssp, stop, tmp: Path):
    """The alternating pairs: ``{True: [(wall, cpu), ...], False: [...]}`` and
    the report's own times (``report`` only)."""
    off_flag, _ = OUTPUTS[what]
    on, off = tmp / "with", tmp / "without"
    _run(shared, on, ssp, stop)                 # warm-up: build cache, bytecode, unpacked FMUs
    runs, own = {True: [], False: []}, []
    for k in range(pairs):
        for with_it in ((True, False) if k % 2 == 0 else (False, True)):
            runs[with_it].append(_run(shared + ([] if with_it else [off_flag]), on if with_it else off, ssp, stop))
        if what == "report":
            own.append(json.loads((on / "summary.json").read_text())["report_time_s"])
        (w1, c1), (w0, c0) = runs[True][-1], runs[False][-1]
        print(f"pair {k + 1}: with {w1:.3f} s ({c1:.3f} s cpu), without {w0:.3f} s ({c0:.3f} s cpu), "
              f"ratio {w1 / w0:.3f}", flush=True)
    return runs, own


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.output_cost")
    ap.add_argument("what", choices=sorted(OUTPUTS), help="the output whose cost is measured")
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--ssp")
    ap.add_argument("--stop-time", type=float)
    ap.add_argument("--no-report", action="store_true", help="plots: both runs without report.html")
    a = ap.parse_args(argv)
    shared = list(OUTPUTS[a.what][1]) + (["--no-report"] if a.no_report and a.what == "plots" else [])
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="tfcosim-output-cost-") as tmp:
        runs, own = _pairs(a.what, shared, a.pairs, a.ssp, a.stop_time, Path(tmp))
        size = (Path(tmp) / "with" / "report.html").stat().st_size if a.what == "report" else None
    on, off = runs[True], runs[False]
    fmt = lambda d: ", ".join(f"{k} {v:.3f}" for k, v in d.items())   # noqa: E731
    print(f"with {a.what} / without, wall:     {fmt(distribution([x[0] / y[0] for x, y in zip(on, off)]))}")
    print(f"with {a.what} / without, cpu:      {fmt(distribution([x[1] / y[1] for x, y in zip(on, off)]))}")
    print(f"with {a.what} - without, wall (s): {fmt(distribution([x[0] - y[0] for x, y in zip(on, off)]))}")
    print(f"with {a.what} - without, cpu (s):  {fmt(distribution([x[1] - y[1] for x, y in zip(on, off)]))}")
    if own:
        print(f"report_time_s in the run:         {fmt(distribution(own))}; report.html {size / 1e6:.2f} MB")
    print(f"load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
