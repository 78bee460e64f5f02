"""What the plots cost a run: ``python -m benchmarks.plots_cost [--pairs 6] [--ssp FILE] [--stop-time S]``.

Whole ``tfcosim run`` processes of the default mission in alternating pairs
(the order flips every pair, so a load change hits both alike): with the
PNGs against ``--no-plots``, both writing ``report.html`` unless
``--no-report`` is given here. Prints, over the pairs,
the median, 95th percentile and worst of the ratio of wall-clock times and of
processor time (user + system of the process and its children, the plot
worker included), with the load average before and after. The processes
write and use bytecode caches (``PYTHONDONTWRITEBYTECODE`` is dropped), as an
installed package has them.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["distribution", "main"]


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
        sys.exit(f"plots_cost: {' '.join(argv)} failed: {r.stderr.strip()}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def distribution(values) -> dict:
    """Median, 95th percentile (nearest rank) and worst of the values."""
    v = sorted(values)
    return {"median": statistics.median(v), "p95": v[min(len(v) - 1, round(0.95 * (len(v) - 1)))],
            "worst": v[-1], "best": v[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.plots_cost")
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--ssp")
    ap.add_argument("--stop-time", type=float)
    ap.add_argument("--no-report", action="store_true", help="both runs without report.html (the PNGs alone)")
    a = ap.parse_args(argv)
    rep = ["--no-report"] if a.no_report else []
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="tfcosim-plots-cost-") as tmp:
        on, off = Path(tmp) / "with", Path(tmp) / "without"
        _run(rep, on, a.ssp, a.stop_time)                    # warm-up: build cache, bytecode, unpacked FMUs
        ratios, cpu = [], []
        for k in range(a.pairs):
            t = {}
            for plots in ((True, False) if k % 2 == 0 else (False, True)):
                t[plots] = _run(rep + ([] if plots else ["--no-plots"]), on if plots else off, a.ssp, a.stop_time)
            ratios.append(t[True][0] / t[False][0])
            cpu.append(t[True][1] / t[False][1])
            print(f"pair {k + 1}: with {t[True][0]:.3f} s ({t[True][1]:.3f} s cpu), "
                  f"without {t[False][0]:.3f} s ({t[False][1]:.3f} s cpu), ratio {ratios[-1]:.3f}", flush=True)
    fmt = lambda d: ", ".join(f"{k} {v:.3f}" for k, v in d.items())   # noqa: E731
    print(f"with plots / without, wall: {fmt(distribution(ratios))}")
    print(f"with plots / without, cpu:  {fmt(distribution(cpu))}")
    print(f"load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
