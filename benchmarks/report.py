"""The text report of ``tfcosim bench``: every figure of the JSON result side
by side (mission rows with their ratios, micro-benchmark, components,
batch, profile, results.csv, whole processes, the start-up breakdown, the
headline figures side by side, targets)."""
from __future__ import annotations

from typing import Dict, List

__all__ = ["format_report"]


def _format_extra(res: Dict) -> List[str]:
    """The component, results.csv and whole-process sections of the report."""
    L: List[str] = []
    c = _section(L, res, "components", "components")
    if c:
        L.append(f"physics components on the mission's inputs ({c.get('stop_time_s', 0):g} s simulated), "
                 "µs per call:")
        for key, row in c["rows"].items():
            py = row.get("python_us_per_call")
            L.append(f"  {key:<34} {row['us_per_call']:8.2f} µs x {row.get('calls', 0):>6} calls"
                     + (f" = {row['us_per_simulated_s'] / 1e3:.2f} ms per simulated s"
                        if row.get("us_per_simulated_s") is not None else "")
                     + (f"; as Python source {py:.2f} µs ({py / row['us_per_call']:.1f}x)" if py else ""))
    w = _section(L, res, "csv", "results.csv")
    if w:
        L.append(f"results.csv: {w['rows']} rows x {w['columns']} columns ({w['bytes'] / 1e6:.1f} MB) written "
                 f"in {w['median_s']:.3f} s median ({w['us_per_row']:.1f} µs per row)")
    p = _section(L, res, "process", "whole processes")
    if p:
        L.append(f"whole processes, {p['stop_time_s']:g} s simulated, {p['runs']} run(s) each, round robin:")
        for key, r in p["rows"].items():
            if r.get("median_s") is None:
                why = r.get("unavailable") or r.get("failed") or r.get("verification") or "no run"
                L.append(f"  {key:<14} -: {why}")
            else:
                L.append(f"  {key:<14} min {r['min_s']:7.3f} s  median {r['median_s']:7.3f} s")
        L.append("  ratios (medians): libcosim-bare / ours "
                 f"{_f(p.get('libcosim_bare_over_ours'), '{:.2f}')}, ecos-bare / ours "
                 f"{_f(p.get('ecos_bare_over_ours'), '{:.2f}')}, with plots / without "
                 f"{_f(p.get('plots_ratio'), '{:.2f}')}; import of tfcosim run "
                 f"{_f(p.get('import_time_s'))} s")
        if p.get("plots_ratio_paired") is not None or p.get("plots_cpu_ratio") is not None:
            load = p.get("load_avg") or {}
            L.append(f"  with plots / without, pair by pair {_f(p.get('plots_ratio_paired'), '{:.2f}')}, "
                     f"in processor time {_f(p.get('plots_cpu_ratio'), '{:.2f}')}; load average before "
                     f"{_f((load.get('before') or [None])[0], '{:.2f}')}, after "
                     f"{_f((load.get('after') or [None])[0], '{:.2f}')}")
    g = _section(L, res, "grid", "memory per grid cell")
    if g:
        L.append(f"memory per grid cell: {g['n']} x {g['n']} float32 grid ({g['file_mib']} MiB), "
                 f"{g['stop_time_s']:g} s simulated: peak RSS {g['peak_rss_mib']} MiB (built-in seabed "
                 f"{g['baseline_peak_rss_mib']} MiB), {g['bytes_per_cell_over_baseline']} B per cell over it, "
                 f"{g['bytes_per_cell']} in all; load {g['load_s']} s; <= 0.3 GB + 16 B per cell: "
                 f"{'met' if g['met'] else 'not met'}")
    s = _section(L, res, "startup", "start-up breakdown")
    if s:
        from .startup import format_startup
        L.extend(format_startup(s))
    return L


def _section(L: List[str], res: Dict, key: str, label: str):
    """The section ``res[key]`` of the report, after a blank line; None when
    it is absent, or unavailable (that line is written instead)."""
    sec = res.get(key)
    if not sec:
        return None
    L.append("")
    if "unavailable" in sec:
        L.append(f"{label}: unavailable: {sec['unavailable']}")
        return None
    return sec


def _f(v, fmt="{:.3f}"):
    return "-" if v is None else fmt.format(v)


def format_report(res: Dict) -> str:
    mi, ms = res["machine"], res["mission"]
    L = []
    pk = mi["packages"]
    L.append(f"machine: {mi['cpu_model']}, {mi['cores']} cores ({mi['cores_usable']} usable), "
             f"load {mi['load_average_1_5_15']}, Python {mi['python']}, "
             + ", ".join(f"{k} {v}" for k, v in pk.items() if v))
    L.append(f"mission: {ms['stop_time_s']:g} s simulated, {ms['base_steps']} base steps of {ms['base_step_s']:g} s, "
             f"{ms['slow_ticks']} slow ticks; {ms['runs']} timed run(s) per engine"
             + (f", after one {ms['warmup_stop_s']:g} s warm-up" if ms["warmup"] else "") + ", round robin")
    L.append("")
    hdr = (f"{'engine':<20} {'min s':>8} {'median s':>9} {'cpu s':>7} {'RTF':>6} {'x ref':>6} {'x phys':>6} "
           f"{'final x m':>10} {'dx m':>7}  schedule")
    L.append(hdr)
    L.append("-" * len(hdr))
    for r in res["rows"]:
        if r.get("median_s") is None:
            L.append(f"{r['key']:<20} {r['status']}: {r['unavailable']}")
            continue
        flag = "" if r.get("verified") else "  [IMPLAUSIBLE]"
        cpu = r.get("phases_median_s", {}).get("process_cpu_s")
        L.append(f"{r['key']:<20} {r['min_s']:>8.3f} {r['median_s']:>9.3f} {_f(cpu):>7} {r['rtf_median']:>6.0f} "
                 f"{_f(r.get('ratio_to_reference'), '{:.2f}'):>6} {_f(r.get('ratio_to_physics'), '{:.2f}'):>6} "
                 f"{r['final']['vehicle.x']:>10.2f} "
                 f"{r['delta_to_reference']['vehicle.x']:>+7.2f}  {r['schedule']}{flag}")
    L.append("RTF: simulated s / median wall s; cpu: median process CPU time (all threads); x ref: median / "
             "median of reference; x phys: median / median of the reference loop on the same rates "
             "(reference or reference-single)")
    L.append("")
    for r in res["rows"]:
        for n in r.get("notes", []):
            L.append(f"  {r['key']}: {n}")
        probe = r.get("info", {}).get("multirate_probe")
        if probe:
            L.append(f"  {r['key']}: multirate probe: sounders.d2 changed at steps "
                     f"{probe['sounders.d2_changed_at_steps_1_to_30']} of 1..30 -> "
                     f"{'decimated (2 Hz)' if probe['multirate'] else 'NOT decimated'}")
    mc = _section(L, res, "micro", "micro-benchmark")
    if mc:
        L.append("micro-benchmark, 2 trivial pythonfmu FMUs at 50 Hz (µs per tick, slope of two run lengths):")
        for k, v in mc["per_tick"].items():
            L.append(f"  {k:<14} " + (f"{v['us_per_tick']:.1f} µs/tick" if "us_per_tick" in v
                                      else f"unavailable: {v['unavailable']}"))
        raw = mc["raw_calls_us"]
        L.append("  raw calls (µs): " + ", ".join(f"{k} {v:.2f}" for k, v in raw.items() if k != "calls_per_sample"))
        ours = mc.get("ours_calls_us") or {}
        if "shared" in ours:
            L.append("  our AuvDynamics FMU, raw calls (µs), get/set answered by the launcher in C vs in Python: "
                     + ", ".join(f"{op} {ours['shared'][op]:.2f} vs {ours['python'][op]:.2f}" for op in ours["shared"]))
        elif ours:
            L.append(f"  our AuvDynamics FMU, raw calls: unavailable: {ours.get('unavailable')}")
        sp = mc.get("fmpy_master_split_us_per_tick")
        if sp:
            py_loop = sp.get("master_own_python_loop")
            L.append(f"  fmpy-master tick: 7 FMI calls = {sp['fmi_calls_as_raw_ctypes']:.1f} µs through ctypes "
                     f"(ctypes {sp['of_which_ctypes_ffi']:.1f}, pythonfmu + FMU body "
                     f"{sp['of_which_pythonfmu_and_fmu_body']:.1f}); the master's own cost per tick "
                     f"{sp['master_own']:.1f} µs ({sp.get('tick_loop')} loop)"
                     + (f", {py_loop:.1f} µs with its Python loop (ctypes calls included)" if py_loop is not None
                        else ""))
    b = _section(L, res, "batch", "batch")
    if b:
        L.append(f"batch: Master() {b['construct_master']['median_s'] * 1e3:.1f} ms, fresh set-up "
                 f"{b['setup_fresh']['median_s'] * 1e3:.1f} ms"
                 + (f" ({b['setup_fresh_fraction_of_mission'] * 100:.1f} % of a mission)"
                    if "setup_fresh_fraction_of_mission" in b else ""))
        if b.get("keep_instances_available"):
            ident = b["reuse_reproduces_fresh_run"]["identical"]
            L.append(f"       keep_instances set-up {b['setup_reuse']['median_s'] * 1e3:.1f} ms, saves "
                     f"{b['saving_per_run_s'] * 1e3:.1f} ms per run; reused run identical to fresh: {ident}; "
                     f"{b['batch']['missions']} x {b['batch']['mission_s']:g} s missions: "
                     f"{b['batch']['fresh_total_s']:.3f} s fresh vs {b['batch']['reuse_total_s']:.3f} s reused "
                     f"({b['batch']['saving_fraction'] * 100:.0f} % saved)")
        else:
            L.append(f"       {b.get('note', '')}")
    mc = _section(L, res, "montecarlo", "Monte Carlo")
    if mc:
        parts = []
        for eng in ("reference", "fmpy"):
            row = mc.get(eng) or {}
            if "unavailable" in row:
                parts.append(f"{eng}: unavailable: {row['unavailable']}")
            elif row:
                parts.append(f"--engine {eng} {row['cpu_per_mission_s']:.2f} s of worker CPU per mission "
                             f"({row['cpu_min_s']:.2f}-{row['cpu_max_s']:.2f}; {row['simulated_s']:.0f} s simulated) "
                             f"-> {mc['study_missions']} missions on {mc['workers']} workers "
                             f"{row['projected_min']:.1f} min")
        L.append(f"Monte Carlo, {mc['missions']} missions of the study's plan run as a worker runs them: "
                 + "; ".join(parts))
    p = _section(L, res, "profile", "profile")
    if p:
        fr = p["bins_fraction"]
        L.append(f"profile of fmpy-master ({p['profiled_total_s']:.2f} s under cProfile): "
                 + ", ".join(f"{k} {v * 100:.0f} %" for k, v in fr.items()))
        if "estimated_transition_s" in p:
            L.append(f"  {p['fmi_calls_total']} FMI calls into Python x trivial-FMU call cost = "
                     f"{p['estimated_transition_s']:.3f} s of pure transition (unprofiled)")
        if "unprofiled_split_s" in p:
            u = p["unprofiled_split_s"]
            L.append(f"  unprofiled: reference loop {u['reference_loop_(a)']:.3f} s, FMI + master on top "
                     f"{u['fmi_and_master_(b)-(a)']:.3f} s")
        for row in p["top_by_tottime"][:8]:
            L.append(f"  {row['tottime_s']:7.3f} s {row['ncalls']:>8}  [{row['bin']}] {row['function']}")
    L += _format_extra(res)
    if res.get("side_by_side"):
        from .sidebyside import format_side_by_side
        L.append("")
        L.extend(format_side_by_side(res["side_by_side"]))
    t = res.get("targets")
    if t:
        L.append("")
        L.append("targets:")
        for name, v in t.items():
            met = {True: "met", False: "NOT met", None: "n/a"}[v["met"]]
            if v.get("note"):
                met += f" ({v['note']})"
            extra = ""
            if v.get("like_for_like") is not None:
                extra = f" (like for like vs {v['like_for_like_row']}: {v['like_for_like']:.2f}"
                if v.get("bare_over_master") is not None:
                    extra += f"; its bare row / fmpy-master: {v['bare_over_master']:.2f}"
                    if v.get("met_against_bare") is not None:
                        extra += ", met" if v["met_against_bare"] else ", NOT met"
                extra += ")"
            elif v.get("unavailable") and v["measured"] is None:
                extra = f" ({v['unavailable']})"
            L.append(f"  {v['what']:<52} {v['target']:>7}  median {_f(v['measured'], '{:.2f}'):>8}  "
                     f"best {_f(v['measured_min'], '{:.2f}'):>8}  {met}{extra}")
    return "\n".join(L)
