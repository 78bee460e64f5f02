"""The headline figures of one ``tfcosim bench`` run side by side: the
whole-process ratios against libcosim and Ecos (pair by pair), the start-up
breakdown (exec to the first step, the last step to exit, the largest
phases), the plots' ratio on the default mission, the Monte Carlo worker
time per mission against one mission of the same engine in the benchmark's
own process, and the memory per grid cell. Each comes from its section of
the result (:func:`side_by_side`); a section that did not run gives None
with the reason."""
from __future__ import annotations

from typing import Dict, List, Optional

__all__ = ["side_by_side", "format_side_by_side", "MC_ROWS"]

#: the mission row whose processor time per simulated second a Monte Carlo mission is held against
MC_ROWS = {"reference": "reference", "fmpy": "fmpy-master"}


def _why(sec) -> Optional[str]:
    if not sec:
        return "not run"
    return sec.get("unavailable")


def _mission_cpu_per_sim_s(res: Dict, key: str) -> Optional[float]:
    """Processor seconds per simulated second of mission row ``key`` (its
    median processor time, else its median wall time), None if it has none."""
    row = next((r for r in res.get("rows", []) if r.get("key") == key), None)
    stop = (res.get("mission") or {}).get("stop_time_s")
    if not row or not stop or not row.get("verified", True):
        return None
    t = (row.get("phases_median_s") or {}).get("process_cpu_s") or row.get("median_s")
    return t / stop if t else None


def side_by_side(res: Dict) -> Dict:
    """The headline figures from the sections of a bench result ``res``."""
    out: Dict = {}
    p = res.get("process") or {}
    out["process"] = {"why": _why(p), "stop_time_s": p.get("stop_time_s"),
                      "libcosim_over_ours": p.get("libcosim_bare_over_ours_paired"),
                      "ecos_over_ours": p.get("ecos_bare_over_ours_paired"),
                      "plots_mission": p.get("plots_ratio_mission_paired"),
                      "plots_120s": p.get("plots_ratio_paired"), "plots_cpu_120s": p.get("plots_cpu_ratio"),
                      "load_avg": (p.get("load_avg") or {}).get("before")}
    s = res.get("startup") or {}
    ph = s.get("phases") or {}
    named = {k: v["median_s"] for k, v in ph.items()
             if k not in ("total", "to_first_step", "after_last_step", "other")}
    out["startup"] = {"why": _why(s), "total": (ph.get("total") or {}).get("median_s"),
                      "to_first_step": (ph.get("to_first_step") or {}).get("median_s"),
                      "after_last_step": (ph.get("after_last_step") or {}).get("median_s"),
                      "largest": sorted(named.items(), key=lambda kv: -kv[1])[:4]}
    mc = res.get("montecarlo") or {}
    rows = {}
    for eng, key in MC_ROWS.items():
        row = mc.get(eng) or {}
        if "cpu_per_mission_s" not in row:
            rows[eng] = {"why": row.get("unavailable") or _why(mc) or "not run"}
            continue
        per_sim = _mission_cpu_per_sim_s(res, key)
        sim = row.get("simulated_s") or 0.0
        one = per_sim * sim if per_sim and sim else None
        rows[eng] = {"cpu_per_mission_s": row["cpu_per_mission_s"], "simulated_s": sim, "mission_row": key,
                     "one_mission_s": one, "ratio": row["cpu_per_mission_s"] / one if one else None}
    out["montecarlo"] = rows
    w = res.get("mc-workers") or {}
    out["mc_workers"] = {"why": _why(w), "missions": w.get("missions"), "workers": w.get("workers"),
                         "engines": {e: {"wall": (w[e].get("ratio") or {}).get("wall"),
                                         "cpu": (w[e].get("ratio") or {}).get("cpu"),
                                         "same_rows": w[e].get("same_rows")}
                                     for e in ("fmpy", "reference") if isinstance(w.get(e), dict)}}
    g = res.get("grid") or {}
    out["grid"] = {"why": _why(g), "n": g.get("n"), "bytes_per_cell": g.get("bytes_per_cell"),
                   "bytes_per_cell_over_baseline": g.get("bytes_per_cell_over_baseline"),
                   "peak_rss_mib": g.get("peak_rss_mib"), "met": g.get("met")}
    return out


def _f(v, fmt="{:.2f}") -> str:
    return "-" if v is None else fmt.format(v)


def format_side_by_side(d: Dict) -> List[str]:
    """The figures of :func:`side_by_side` as text lines."""
    L = ["side by side (median of pairs where paired; details in the sections above):"]
    p = d["process"]
    if p["why"]:
        L.append(f"  whole processes: {p['why']}")
    else:
        L.append(f"  whole process, {_f(p['stop_time_s'], '{:g}')} s simulated, tfcosim run --no-plots against the "
                 f"bare runs: libcosim {_f(p['libcosim_over_ours'])}x (target >= 4), Ecos "
                 f"{_f(p['ecos_over_ours'])}x (target >= 3); load average {_f(p['load_avg'] and p['load_avg'][0])}")
        L.append(f"  plots: with / without, default mission {_f(p['plots_mission'])}x (target <= 1.3); "
                 f"{_f(p['stop_time_s'], '{:g}')} s run {_f(p['plots_120s'])}x, in processor time "
                 f"{_f(p['plots_cpu_120s'])}x")
    s = d["startup"]
    if s["why"]:
        L.append(f"  start-up: {s['why']}")
    else:
        L.append(f"  start-up: exec to the first step {_f(s['to_first_step'], '{:.3f}')} s, the last step to exit "
                 f"{_f(s['after_last_step'], '{:.3f}')} s, total {_f(s['total'], '{:.3f}')} s; largest phases: "
                 + ", ".join(f"{k} {v:.3f} s" for k, v in s["largest"]))
    parts = []
    for eng, r in d["montecarlo"].items():
        if "why" in r:
            parts.append(f"{eng}: {r['why']}")
        else:
            parts.append(f"--engine {eng} {r['cpu_per_mission_s']:.2f} s of worker CPU per mission "
                         f"({r['simulated_s']:.0f} s simulated), {_f(r['ratio'])}x one mission of the "
                         f"{r['mission_row']} row (target <= 1.2)")
    L.append("  Monte Carlo: " + "; ".join(parts))
    w = d.get("mc_workers") or {"why": "not run"}
    if w.get("why"):
        L.append(f"  Monte Carlo study, worker time per mission: {w['why']}")
    else:
        L.append(f"  Monte Carlo study, {w['missions']} missions on {w['workers']} workers, worker time per mission "
                 "over one in-process mission (target <= 1.2): "
                 + "; ".join(f"--engine {e} {_f(r['wall'])}x wall, {_f(r['cpu'])}x processor time"
                             + ("" if r["same_rows"] else " (rows differ!)") for e, r in w["engines"].items()))
    g = d["grid"]
    if g["why"]:
        L.append(f"  memory per grid cell: {g['why']}")
    else:
        L.append(f"  memory per grid cell ({g['n']} x {g['n']} float32): {g['bytes_per_cell_over_baseline']} B over "
                 f"the built-in seabed's run, {g['bytes_per_cell']} B in all, peak {g['peak_rss_mib']} MiB; "
                 f"<= 0.3 GB + 16 B per cell: {'met' if g['met'] else 'not met'}")
    return L
