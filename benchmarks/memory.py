"""Peak memory of a long mission: ``python -m benchmarks.memory [STOP_S ...]``,
and of a mission over a large grid: ``python -m benchmarks.memory --grid N [N ...]``.

Runs ``tfcosim run`` in a child process with a goal it cannot reach (so the
run lasts the whole stop time; the default Table 3 seabed is defined
everywhere), without plots, and reports the child's peak resident set size
(``getrusage(RUSAGE_CHILDREN).ru_maxrss``, one child per measurement), the
wall time and the size of ``results.csv``. Each stop time runs in its own
child, so the peaks do not mix. Not part of ``tfcosim bench`` (a 10 000 s
mission takes 2-5 minutes); the numbers are in docs/performance.md. The
bench's ``grid`` section runs :func:`grid_section` on one grid.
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
#: s simulated over a large grid
GRID_STOP = 300.0
#: the grid-size target: peak <= GRID_BASE_BYTES + GRID_BYTES_PER_CELL * cells
GRID_BASE_BYTES, GRID_BYTES_PER_CELL = 0.3e9, 16.0

_LOAD = ("import sys, time; t0 = time.perf_counter(); from tfcosim_physics.seabed import load_seabed; "
         "t1 = time.perf_counter(); load_seabed(sys.argv[1]); print(time.perf_counter() - t1)")


def measure(stop: float, ssp: str | None = None, terrain: str | None = None, goal: str | None = FAR_GOAL) -> dict:
    """One child ``tfcosim run`` of ``stop`` simulated seconds."""
    code = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss); sys.exit(r.returncode)")
    with tempfile.TemporaryDirectory(prefix="tfcosim-mem-") as tmp:
        out = Path(tmp) / "run"
        argv = [sys.executable, "-m", "tfcosim", "run", "--stop-time", f"{stop:g}",
                "--no-plots", "--no-report", "--quiet", "--out", str(out)] + (["--ssp", ssp] if ssp else []) \
            + (["--goal", goal] if goal else []) + (["--terrain", terrain] if terrain else [])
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


def load_time(path: str, repeats: int = 3) -> float:
    """Median seconds of ``load_seabed(path)`` in a fresh child (imports excluded)."""
    times = []
    for _ in range(repeats):
        r = subprocess.run([sys.executable, "-c", _LOAD, path], capture_output=True, text=True, check=True)
        times.append(float(r.stdout.strip().splitlines()[-1]))
    return sorted(times)[len(times) // 2]


def per_cell(peak_mib: float, base_mib: float, cells: int) -> dict:
    """Bytes per grid cell of a peak, over the baseline run and in all, and the target's verdict."""
    peak, base = peak_mib * 2 ** 20, base_mib * 2 ** 20
    limit = GRID_BASE_BYTES + GRID_BYTES_PER_CELL * cells
    return {"bytes_per_cell_over_baseline": round((peak - base) / cells, 2),
            "bytes_per_cell": round(peak / cells, 2), "target_bytes": limit, "met": peak <= limit}


def measure_grid(n: int, tmp: Path, baseline_mib: float, stop: float = GRID_STOP, ssp: str | None = None) -> dict:
    """A mission over an ``n × n`` float32 grid (written to ``tmp``) and its load time."""
    from .gridfile import write_grid
    path = str(write_grid(tmp / f"grid{n}.nc", n))
    m = measure(stop, ssp, terrain=path, goal=None)
    m.update(n=n, cells=n * n, file_mib=round(Path(path).stat().st_size / 2 ** 20, 1),
             load_s=round(load_time(path), 3), **per_cell(m["peak_rss_mib"], baseline_mib, n * n))
    return m


def grid_section(n: int, stop: float = GRID_STOP, ssp: str | None = None) -> dict:
    """``tfcosim bench``'s memory per grid cell: a baseline run over the
    built-in seabed and one over an ``n × n`` float32 grid, ``stop`` s each."""
    base = measure(stop, ssp, goal=None)
    with tempfile.TemporaryDirectory(prefix="tfcosim-grid-") as tmp:
        m = measure_grid(n, Path(tmp), base["peak_rss_mib"], stop, ssp)
    return {"stop_time_s": stop, "baseline_peak_rss_mib": base["peak_rss_mib"], **m}


def main_grid(sizes) -> int:
    """The ``--grid`` table: one row per grid size, after a baseline run over the built-in seabed."""
    base = measure(GRID_STOP, goal=None)
    print(f"baseline (built-in seabed, {GRID_STOP:g} s): peak RSS {base['peak_rss_mib']} MiB, "
          f"wall {base['wall_s']} s")
    print("| grid | file (MiB) | load (s) | peak RSS (MiB) | B/cell over baseline | B/cell | wall (s) | "
          "status, t_end (s) | <= 0.3 GB + 16 B/cell |")
    print("|---|---:|---:|---:|---:|---:|---:|---|---|")
    with tempfile.TemporaryDirectory(prefix="tfcosim-grid-") as tmp:
        for n in sizes:
            m = measure_grid(n, Path(tmp), base["peak_rss_mib"])
            print(f"| {n} x {n} | {m['file_mib']} | {m['load_s']} | {m['peak_rss_mib']} | "
                  f"{m['bytes_per_cell_over_baseline']} | {m['bytes_per_cell']} | {m['wall_s']} | "
                  f"{m['status']}, {m['t_end_s']:g} | {'yes' if m['met'] else 'no'} |", flush=True)
            (Path(tmp) / f"grid{n}.nc").unlink()
    return 0


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "--grid":
        return main_grid([int(a) for a in args[1:]] or [1500, 3000, 6000])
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
