"""Whole-process figures of ``tfcosim bench``, each a separate Python process
timed from outside, interleaved round robin so load changes hit all alike:

``ours``           ``python -m tfcosim run --stop-time T --no-plots --no-report --quiet``
                   (the whole command: start-up, SSP read, FMU load, the
                   mission, results.csv, summary.json)
``ours-plots``     the same with the PNGs and report.html (their cost: ``plots_ratio``)
``mission``        ``tfcosim run --no-plots --quiet``: the default mission (Table 3),
                   report.html written (``mission_stop``: cut short, for ``--tiny``)
``mission-plots``  the same with the PNGs: ``plots_ratio_mission_paired``, the
                   plots' cost on the default mission, pair by pair
``libcosim-bare``  libcosimpy on the same SSP, ``simulate_until(T)``, no
                   recording (libcosim's best case)
``ecos-bare``      ecospy on the same SSP, ``step(n)``, final values only
``import-run``     what ``tfcosim run`` does before it reads the SSP: the
                   command line parsed (:func:`tfcosim.cli.build_parser`,
                   ``--version`` included) and ``tfcosim.mission.run`` imported
``python``         ``python -c pass`` (the interpreter's own start-up)

Import time = median(import-run) - median(python). The ratios against
libcosim and Ecos are also given pair by pair (``*_paired``: the median over
the rounds of bare / ours in the same round). The plots' cost is also
given pair by pair (``plots_ratio_paired``: the median over the rounds of
ours-plots / ours in the same round, so a load change between rounds does not
move it) and in processor time (``plots_cpu_ratio``: user + system seconds of
each process and of the processes it waited for, the plot worker included),
with the load average before and after (``load_avg``): on a machine whose
processors are busy the plots cost what they cost in processor time, as the
background worker then overlaps nothing. Every bare run prints
its final vehicle state and every ``ours`` run leaves results.csv; both are
checked against the reference loop at T (:mod:`benchmarks.checks`), so a
process that did nothing cannot look fast.
"""
from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Dict, List, Optional

from .checks import plausibility, verify

__all__ = ["PROCESS_STOP", "TINY_PROCESS_STOP", "commands", "run_processes", "paired_ratio", "BARE_LIBCOSIM",
           "BARE_ECOS", "STARTUP_RUN"]

#: s simulated by each whole-process run (issue target: ours >= 3x faster than the bare runs)
PROCESS_STOP = 120.0
TINY_PROCESS_STOP = 4.0

#: the start-up of ``tfcosim run`` (``import-run``): its parser built, its modules imported
STARTUP_RUN = ("from tfcosim import cli\n"
               "cli.build_parser('run').parse_args(['run', '--no-plots'])\n"
               "import tfcosim.mission.run\n")

BARE_LIBCOSIM = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(sys.argv[1])
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
v = ex.slave_index_from_instance_name("vehicle")
refs = {x.name.decode(): x.reference for x in ex.slave_variables(v)}
if not ex.simulate_until(int(round(float(sys.argv[2]) * 1e9))):
    sys.exit("simulate_until failed")
x, y, z = obs.last_real_values(v, [refs["x"], refs["y"], refs["z"]])
print(ex.status().current_time / 1e9, x, y, z)
"""

BARE_ECOS = """
import sys
from ecospy import EcosSimulation
sim = EcosSimulation(ssp_path=sys.argv[1], step_size=0.02)
if not sim.init(parameter_set="default"):
    sys.exit("init failed")
sim.step(int(round(float(sys.argv[2]) / 0.02)))
print(sim.get_time(), *(sim.get_real("vehicle::" + k) for k in ("x", "y", "z")))
sim.terminate()
sim.free()
"""


def commands(ssp_path: Path, stop: float, work: Path, mission_stop: Optional[float] = None) -> Dict[str, List[str]]:
    """The command of every row (module docstring); ``mission_stop``: the
    default mission's rows end there (None: at the mission's own end)."""
    py = sys.executable
    mission = [py, "-m", "tfcosim", "run", "--ssp", str(ssp_path), "--quiet", "--overwrite"]
    mission += ["--stop-time", f"{mission_stop:g}"] if mission_stop else []
    run = [py, "-m", "tfcosim", "run", "--ssp", str(ssp_path), "--stop-time", f"{stop:g}", "--quiet", "--overwrite"]
    return {
        "ours": run + ["--no-plots", "--no-report", "--out", str(work / "ours")],
        "ours-plots": run + ["--out", str(work / "ours-plots")],
        "mission": mission + ["--no-plots", "--out", str(work / "mission")],
        "mission-plots": mission + ["--out", str(work / "mission-plots")],
        "libcosim-bare": [py, "-c", BARE_LIBCOSIM, str(ssp_path), f"{stop:g}"],
        "ecos-bare": [py, "-c", BARE_ECOS, str(ssp_path), f"{stop:g}"],
        "import-run": [py, "-c", STARTUP_RUN],
        "python": [py, "-c", "pass"],
    }


def _final_of(key: str, proc: subprocess.CompletedProcess, work: Path):
    """(t_end, {vehicle.x, .y, .z}) the process reports, or None (no trajectory to check)."""
    if key in ("libcosim-bare", "ecos-bare"):
        t, x, y, z = (float(v) for v in proc.stdout.split()[-4:])
        return t, {"vehicle.x": x, "vehicle.y": y, "vehicle.z": z}
    if key in ("ours", "ours-plots"):
        from tfcosim.util.csvfile import read_csv
        rows = read_csv(work / key / "results.csv")
        return float(rows["time"][-1]), {k: float(rows[k][-1]) for k in ("vehicle.x", "vehicle.y", "vehicle.z")}
    return None


class _Trial:
    def __init__(self, t_end, final):
        self.t_end, self.final = t_end, final


def run_processes(ssp_path: Path, stop: float, runs: int, work: Path, ref_final: Dict[str, float],
                  start_xy, available: Callable[[str], Optional[str]], log=lambda msg: None,
                  timeout: float = 600.0, warmup: bool = True, cmds: Optional[Dict[str, List[str]]] = None,
                  mission_stop: Optional[float] = None) -> Dict:
    """Every row ``runs`` times, round robin after one untimed warm-up round
    (which also fills the FMUs' unpack caches and the interpreter's
    bytecode caches; ``warmup=False``: none). ``available(engine)``: None
    or why ``libcosim`` / ``ecos`` cannot run (their rows are then left out
    with the reason). ``cmds``: the rows' commands (default
    :func:`commands`, the default mission's rows ending at ``mission_stop``)."""
    work.mkdir(parents=True, exist_ok=True)
    cmds = cmds if cmds is not None else commands(ssp_path, stop, work, mission_stop)
    rows: Dict[str, Dict] = {k: {"command": " ".join(v[:3]) + (" ..." if len(v) > 3 else ""), "wall_s": [],
                                 "cpu_s": []} for k, v in cmds.items()}
    by_round: Dict[str, Dict[int, float]] = {k: {} for k in cmds}
    load0 = os.getloadavg()
    for key, engine in (("libcosim-bare", "libcosim"), ("ecos-bare", "ecos")):
        why = available(engine)
        if why:
            rows[key]["unavailable"] = why
    tol = plausibility(ref_final, *start_xy)
    # the processes run as a user's do: with the interpreter's bytecode caches (an environment
    # with PYTHONDONTWRITEBYTECODE set would recompile every module in every run)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    live = [k for k in cmds if "unavailable" not in rows[k]]
    for rnd in range(-1 if warmup else 0, runs):
        for key in live:
            if rows[key].get("failed"):
                continue
            ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            proc = subprocess.run(cmds[key], capture_output=True, text=True, timeout=timeout, env=env)
            wall = time.perf_counter() - t0
            ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
            if proc.returncode != 0:
                rows[key]["failed"] = f"exit {proc.returncode}: {(proc.stderr.strip().splitlines() or [''])[-1]}"
                log(f"bench: process {key}: {rows[key]['failed']}")
                continue
            if rnd < 0:
                rows[key]["warmup_s"] = wall
                continue
            rows[key]["wall_s"].append(wall)
            rows[key]["cpu_s"].append(cpu)
            try:
                got = _final_of(key, proc, work)
            except (ValueError, OSError, KeyError, IndexError) as e:
                got = None
                rows[key]["verified"], rows[key]["verification"] = False, f"no final state: {e}"
            if got is not None:
                ok, why, _ = verify(_Trial(*got), ref_final, tol, stop)
                rows[key]["verified"] = rows[key].get("verified", True) and ok
                if not ok:
                    rows[key]["verification"] = why
                    log(f"bench: process {key}: IMPLAUSIBLE trajectory: {why}")
            if rows[key].get("verified", True):
                by_round[key][rnd] = wall
            log(f"bench: process {key}: {wall:.3f} s")
    for key, r in rows.items():
        w = r["wall_s"]
        if w and r.get("verified", True) and not r.get("failed"):
            r["median_s"], r["min_s"] = statistics.median(w), min(w)
            r["median_cpu_s"] = statistics.median(r["cpu_s"])
    med = {k: r.get("median_s") for k, r in rows.items()}
    cpu = {k: r.get("median_cpu_s") for k, r in rows.items()}

    def ratio(a, b):
        return med[a] / med[b] if (med.get(a) and med.get(b)) else None
    def paired(a, b):
        return paired_ratio(by_round.get(a, {}), by_round.get(b, {}))
    out = {"stop_time_s": stop, "runs": runs, "rows": rows,
           "libcosim_bare_over_ours": ratio("libcosim-bare", "ours"),
           "ecos_bare_over_ours": ratio("ecos-bare", "ours"),
           "libcosim_bare_over_ours_paired": paired("libcosim-bare", "ours"),
           "ecos_bare_over_ours_paired": paired("ecos-bare", "ours"),
           "plots_ratio": ratio("ours-plots", "ours"),
           "plots_ratio_paired": paired("ours-plots", "ours"),
           "plots_ratio_mission_paired": paired("mission-plots", "mission"),
           "plots_cpu_ratio": (cpu["ours-plots"] / cpu["ours"]) if (cpu.get("ours-plots") and cpu.get("ours"))
           else None,
           "load_avg": {"before": list(load0), "after": list(os.getloadavg())},
           "import_time_s": (med["import-run"] - med["python"]) if (med.get("import-run") and med.get("python"))
           else None}
    return out


def paired_ratio(a: Dict[int, float], b: Dict[int, float]) -> Optional[float]:
    """The median over the rounds both ran of ``a[round] / b[round]`` (None
    without a common round)."""
    common = sorted(set(a) & set(b))
    return statistics.median(a[r] / b[r] for r in common) if common else None
