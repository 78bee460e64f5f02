"""What ``report.html`` costs a run: ``python -m benchmarks.report_cost
[--pairs 6] [--ssp FILE] [--stop-time S]``.

Whole ``tfcosim run`` processes of the default mission (``--no-plots``, so
the PNGs' background worker does not blur the difference), with and without
``--no-report``, in alternating pairs (the order flips every pair, so a
load change hits both alike). Prints, over the pairs, the median, 95th
percentile and worst of the wall-clock difference (s), of the ratio and of
the processor-time difference (user + system, s: what a loaded machine pays),
and the report's own ``report_time_s`` from summary.json, with the load
average before and after."""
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


def _run(extra, out: Path, ssp, stop):
    """(wall-clock s, processor s: user + system of the process and its children)."""
    argv = [sys.executable, "-m", "tfcosim", "run", "--no-plots", "--quiet", "--overwrite", "--out", str(out)]
    argv += (["--ssp", ssp] if ssp else []) + (["--stop-time", f"{stop:g}"] if stop else []) + extra
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(argv, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        sys.exit(f"report_cost: {' '.join(argv)} failed: {r.stderr.strip()}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def _dist(v):
    v = sorted(v)
    p95 = v[min(len(v) - 1, round(0.95 * (len(v) - 1)))]
    return f"median {statistics.median(v):.3f}, p95 {p95:.3f}, worst {v[-1]:.3f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.report_cost")
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--ssp")
    ap.add_argument("--stop-time", type=float)
    a = ap.parse_args(argv)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="tfcosim-report-cost-") as tmp:
        on, off = Path(tmp) / "with", Path(tmp) / "without"
        _run([], on, a.ssp, a.stop_time)                    # warm-up: build cache, bytecode, unpacked FMUs
        diffs, ratios, cpu_diffs, own = [], [], [], []
        for k in range(a.pairs):
            order = ((True, False) if k % 2 == 0 else (False, True))
            t = {}
            for with_report in order:
                t[with_report] = _run([] if with_report else ["--no-report"], on if with_report else off,
                                      a.ssp, a.stop_time)
            diffs.append(t[True][0] - t[False][0])
            ratios.append(t[True][0] / t[False][0])
            cpu_diffs.append(t[True][1] - t[False][1])
            own.append(json.loads((on / "summary.json").read_text())["report_time_s"])
            print(f"pair {k + 1}: with {t[True][0]:.3f} s ({t[True][1]:.3f} s cpu), "
                  f"without {t[False][0]:.3f} s ({t[False][1]:.3f} s cpu)", flush=True)
        size = (on / "report.html").stat().st_size
    print(f"with report - without, wall (s): {_dist(diffs)}")
    print(f"with report / without, wall:     {_dist(ratios)}")
    print(f"with report - without, cpu (s):  {_dist(cpu_diffs)}")
    print(f"report_time_s in the run:        {_dist(own)}")
    print(f"report.html {size / 1e6:.2f} MB; load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
