"""Peak memory of a long mission: ``python -m benchmarks.memory [STOP_S ...]``.

Runs ``tfcosim run`` in a child process with a goal it cannot reach (so the
run lasts the whole stop time; the default Table 3 seabed is defined
everywhere), without plots, and reports the child's peak resident set size
(``getrusage(RUSAGE_CHILDREN).ru_maxrss``, one child per measurement), the
wall time and the size of ``results.csv``. Each stop time runs in its own
child, so the peaks do not mix. Not part of ``tfcosim bench`` (a 10 000 s
mission takes 2-5 minutes); the numbers are in docs/performance.md.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_STOPS = (20.0, 1000.0, 10000.0)
FAR_GOAL = "20000,20000"


def measure(stop: float, ssp: str | None = None) -> dict:
    """One child ``tfcosim run`` of ``stop`` simulated seconds."""
    code = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(r.returncode)")
    with tempfile.TemporaryDirectory(prefix="tfcosim-mem-") as tmp:
        out = Path(tmp) / "run"
        argv = [sys.executable, "-m", "tfcosim", "run", "--stop-time", f"{stop:g}", "--goal", FAR_GOAL,
                "--no-plots", "--no-report", "--quiet", "--out", str(out)] + (["--ssp", ssp] if ssp else [])
        t0 = time.perf_counter()
        # a wrapper process per measurement: RUSAGE_CHILDREN then holds this run only
        r = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            raise RuntimeError(f"tfcosim run --stop-time {stop:g} failed: {r.stderr.strip()}")
        peak_kib = int(r.stdout.strip().splitlines()[-1])
        summary = json.loads((out / "summary.json").read_text())
        return {"stop_time_s": stop, "t_end_s": summary["t_end_s"], "status": summary["status"],
                "peak_rss_mib": round(peak_kib / 1024.0, 1), "wall_s": round(wall, 1),
                "results_csv_mib": round((out / "results.csv").stat().st_size / 2 ** 20, 1)}


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    stops = [float(a) for a in args] or list(DEFAULT_STOPS)
    print("| stop time (s) | status | peak RSS (MiB) | wall (s) | results.csv (MiB) |")
    print("|---:|---|---:|---:|---:|")
    for s in stops:
        m = measure(s)
        print(f"| {m['stop_time_s']:g} | {m['status']} | {m['peak_rss_mib']} | {m['wall_s']} | "
              f"{m['results_csv_mib']} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
